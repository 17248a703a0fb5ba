//! Exact shape derivatives of the connection and the metric, in the same pass
//! as A and M (docs/physics.md §3–4).
//!
//! Forward differentiation of the quadrature by hand. At every node the
//! backbone's second shape derivatives are integrated alongside P and ∂P/∂α
//! (same spectral cumulative rule):
//!
//! ∂²P/∂αᵢ∂αₖ = L ∫_{u₀}^{u} [(λ′κₖKᵢ + λ′κᵢKₖ) R(θ)e₂ − λKᵢKₖ R(θ)e₁ + λ″κᵢκₖ R(θ)e₁] dv.
//!
//! The dissipation matrix 𝓜 = ∫ Jᵀ D J λ L c du then has
//!
//! ∂ₖ𝓜 = ∫ [λ′κₖ JᵀDJ + λ (∂ₖJᵀ D J + Jᵀ D ∂ₖJ + Kₖ Jᵀ D′ J)] L c du (+ head point term),
//!
//! with D′ = dD/dθ = (1 − r)[[−sin 2θ, cos 2θ], [cos 2θ, sin 2θ]] and ∂ₖJ the
//! rows (0, 0, −∂ₖP_y, ∂ₖ∂P_x/∂α) and (0, 0, ∂ₖP_x, ∂ₖ∂P_y/∂α). From A = ω_ξ⁻¹ω_α
//! and M = M_αα − ω_αᵀA:
//!
//! ∂ₖA = ω_ξ⁻¹(∂ₖω_α − ∂ₖω_ξ A),   ∂ₖM = ∂ₖM_αα − ∂ₖω_αᵀA − ω_αᵀ∂ₖA,
//!
//! and in the base frame F(α), A_F = Ad_{F⁻¹}A − J_F with ζₖ = F⁻¹∂ₖF (column k of J_F):
//!
//! ∂ₖA_F = −ad_{ζₖ} Ad_{F⁻¹} A + Ad_{F⁻¹} ∂ₖA − ∂ₖJ_F,
//!
//! ∂ₖ(J_F)ᵢ = (R(θ_F)ᵀ ∂ₖ∂ᵢp_F + ∂ₖθ_F (dR(θ_F)ᵀ/dθ) ∂ᵢp_F, 0).
//!
//! Exact (to rounding and the quadrature's own error) wherever λ is twice
//! differentiable along the body: no elongation, quadratic elongation, and
//! `absolute` elongation on piecewise-constant bases off the kink planes.
//! For the other laws [`crate::System::exact_derivatives_supported`] is false and
//! [`crate::ccf`] uses fourth-order differences of the exact A.

use nalgebra::{DMatrix, Matrix3, Matrix3xX, Vector3};

use crate::backbone::{BackboneModel, Kinematics};
use crate::connection::{ConnectionPoint, Drag, connection_and_metric, head_drag, node_sums, pair};
use crate::error::{Error, Result};
use crate::frame::BaseFrame;
use crate::se2;

/// A, M and their exact shape derivatives at one shape.
#[derive(Debug, Clone)]
pub struct ConnectionJet {
    /// A, M, frame, as [`crate::System::evaluate`] gives them (bit-identical).
    pub point: ConnectionPoint,
    /// ∂A/∂αₖ (3×m, base frame), k = 0..m.
    pub connection_derivatives: Vec<Matrix3xX<f64>>,
    /// ∂M/∂αₖ (m×m), k = 0..m.
    pub metric_derivatives: Vec<DMatrix<f64>>,
}

/// The ad matrix of a twist ζ: ad_ζ η = [ζ, η].
fn ad(z: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::from_columns(&[
        se2::bracket(z, &Vector3::x()),
        se2::bracket(z, &Vector3::y()),
        se2::bracket(z, &Vector3::z()),
    ])
}

/// The jet at α: `Ok(None)` when λ″ is not available at some node (a
/// tabulated law, or a node exactly on the kink of `absolute`).
pub(crate) fn jet(
    model: &BackboneModel<'_>,
    alpha: &[f64],
    drag: &Drag,
    frame: BaseFrame,
) -> Result<Option<ConnectionJet>> {
    let kin: Kinematics = model.kinematics(alpha)?;
    let table = &kin.table;
    let m = table.m;
    let n = table.rule.len();
    let l = kin.length;
    let np = m * (m + 1) / 2;
    // second derivatives of P at the nodes: n × np × 2
    let mut integrand = vec![0.0; n * 2 * np];
    for j in 0..n {
        let modes = &table.modes[j * m..(j + 1) * m];
        let k_int = &table.mode_integrals[j * m..(j + 1) * m];
        let kappa: f64 = alpha.iter().zip(modes).map(|(a, k)| a * k).sum();
        let Some(d2) = model.elongation.stretch_second_derivative(kappa) else {
            return Ok(None);
        };
        let d1 = kin.stretch_slope[j];
        let lam = kin.stretch[j];
        let (s, c) = (kin.sin_cos[2 * j], kin.sin_cos[2 * j + 1]);
        let row = &mut integrand[j * 2 * np..(j + 1) * 2 * np];
        for i in 0..m {
            for k in i..m {
                let t = d1 * (modes[k] * k_int[i] + modes[i] * k_int[k]);
                let r = d2 * modes[i] * modes[k] - lam * k_int[i] * k_int[k];
                let p = pair(m, i, k);
                row[2 * p] = l * (-t * s + r * c);
                row[2 * p + 1] = l * (t * c + r * s);
            }
        }
    }
    let mut hess = vec![0.0; n * 2 * np];
    let (hess_head, hess_tail) = table.rule.cumulative(&integrand, 2 * np, &mut hess);

    // 𝓜 by exactly the operations of the value path (bit-identical A, M),
    // fused with its derivatives; upper triangles, row-major dim×dim
    let dim = 3 + m;
    let mut full_u = vec![0.0; dim * dim];
    let mut dfull_u = vec![0.0; m * dim * dim];
    node_sums(&kin, drag, Some(&hess), &mut full_u, &mut dfull_u);
    head_drag(&kin, drag, &mut full_u);
    if drag.head != 0.0 {
        // ∂ₖ of the head point's c_head c L Jᵀ J
        let weight = drag.head * drag.coefficient * l;
        let mut jac = vec![0.0; 2 * dim];
        let mut djk = vec![0.0; 2 * dim];
        jac[0] = 1.0;
        jac[2] = -kin.head[1];
        jac[dim + 1] = 1.0;
        jac[dim + 2] = kin.head[0];
        for i in 0..m {
            jac[3 + i] = kin.head[2 + 2 * i];
            jac[dim + 3 + i] = kin.head[3 + 2 * i];
        }
        for k in 0..m {
            djk.iter_mut().for_each(|v| *v = 0.0);
            djk[2] = -kin.head[3 + 2 * k];
            djk[dim + 2] = kin.head[2 + 2 * k];
            for i in 0..m {
                let p = pair(m, i, k);
                djk[3 + i] = hess_head[2 * p];
                djk[dim + 3 + i] = hess_head[2 * p + 1];
            }
            let target = &mut dfull_u[k * dim * dim..(k + 1) * dim * dim];
            for a in 0..dim {
                for b in a..dim {
                    target[a * dim + b] += weight
                        * (djk[a] * jac[b]
                            + djk[dim + a] * jac[dim + b]
                            + jac[a] * djk[b]
                            + jac[dim + a] * djk[dim + b]);
                }
            }
        }
    }
    let symmetric = |u: &[f64]| DMatrix::from_fn(dim, dim, |a, b| u[a.min(b) * dim + a.max(b)]);
    let full = symmetric(&full_u);
    let dfull: Vec<DMatrix<f64>> = (0..m)
        .map(|k| symmetric(&dfull_u[k * dim * dim..(k + 1) * dim * dim]))
        .collect();

    let (a_mid, metric) = connection_and_metric(&full, l, alpha)?;
    let omega_xi: Matrix3<f64> = full.fixed_view::<3, 3>(0, 0).into_owned();
    let omega_alpha = full.view((0, 3), (3, m)).into_owned();
    let chol = omega_xi.cholesky().ok_or_else(|| Error::SingularPfaffian {
        shape: alpha.to_vec(),
        rcond: 0.0,
    })?;
    let pose = frame.pose(&kin);
    let ad_inv = se2::adjoint(&pose.pose.inverse());
    // base-frame position gradient and its derivatives, for ∂J_F
    let (th_f, grad_f, hess_f): (f64, Vec<[f64; 3]>, Vec<[f64; 2]>) = match frame {
        BaseFrame::Center => (0.0, vec![[0.0; 3]; m], vec![[0.0; 2]; np]),
        BaseFrame::ComMean => {
            let w = &table.rule.w;
            let mut th = 0.0;
            let mut grad = vec![[0.0; 3]; m];
            let mut h = vec![[0.0; 2]; np];
            for j in 0..n {
                th += w[j] * kin.theta[j];
                for i in 0..m {
                    grad[i][0] += w[j] * kin.position_gradient[2 * (j * m + i)];
                    grad[i][1] += w[j] * kin.position_gradient[2 * (j * m + i) + 1];
                    grad[i][2] += w[j] * table.mode_integrals[j * m + i];
                }
                for (p, hp) in h.iter_mut().enumerate() {
                    hp[0] += w[j] * hess[j * 2 * np + 2 * p];
                    hp[1] += w[j] * hess[j * 2 * np + 2 * p + 1];
                }
            }
            (th, grad, h)
        }
        BaseFrame::Tail | BaseFrame::Head => {
            let (end, k_end, h_end) = if frame == BaseFrame::Head {
                (&kin.head, &table.head_integrals, &hess_head)
            } else {
                (&kin.tail, &table.tail_integrals, &hess_tail)
            };
            let th: f64 = alpha.iter().zip(k_end).map(|(a, k)| a * k).sum();
            let grad = (0..m)
                .map(|i| [end[2 + 2 * i], end[3 + 2 * i], k_end[i]])
                .collect();
            let h = (0..np).map(|p| [h_end[2 * p], h_end[2 * p + 1]]).collect();
            (th, grad, h)
        }
    };
    let (sf, cf) = th_f.sin_cos();
    let mut connection_derivatives = Vec::with_capacity(m);
    let mut metric_derivatives = Vec::with_capacity(m);
    for (k, d) in dfull.iter().enumerate() {
        let d_xi: Matrix3<f64> = d.fixed_view::<3, 3>(0, 0).into_owned();
        let d_alpha = d.view((0, 3), (3, m)).into_owned();
        let da_mid = chol.solve(&(&d_alpha - d_xi * &a_mid));
        let mut dm = d.view((3, 3), (m, m))
            - d_alpha.transpose() * &a_mid
            - omega_alpha.transpose() * &da_mid;
        let sym = 0.5 * (&dm + dm.transpose());
        dm.copy_from(&sym);
        metric_derivatives.push(dm);
        let zeta: Vector3<f64> = pose.jacobian.column(k).into_owned();
        let mut dj_f = Matrix3xX::zeros(m);
        for i in 0..m {
            let [hx, hy] = hess_f[pair(m, i, k)];
            let [gx, gy, _] = grad_f[i];
            let dth = grad_f[k][2];
            dj_f[(0, i)] = cf * hx + sf * hy + dth * (-sf * gx + cf * gy);
            dj_f[(1, i)] = -sf * hx + cf * hy + dth * (-cf * gx - sf * gy);
        }
        connection_derivatives.push(-ad(&zeta) * ad_inv * &a_mid + ad_inv * da_mid - dj_f);
    }
    let connection = crate::frame::change_frame(&a_mid, &pose);
    Ok(Some(ConnectionJet {
        point: ConnectionPoint {
            shape: alpha.to_vec(),
            connection,
            connection_computation_frame: a_mid,
            metric,
            frame: pose,
            total_length: kin.total_length(),
        },
        connection_derivatives,
        metric_derivatives,
    }))
}
