//! The local connection and the power metric of a drag-dominated backbone
//! (docs/physics.md §3, thesis §2.3–2.4).
//!
//! Resistive-force drag: a point with velocity v (body frame) and tangent
//! angle θ feels, per unit physical length, f = −D v with
//! D = c R(θ) diag(1, r) R(θ)ᵀ. Its velocity is v = J_ξ ξ + J_α α̇ with
//! J_ξ = [[1, 0, −P_y], [0, 1, P_x]] and J_α = ∂P/∂α. Integrating over the
//! physical length element λ L du gives the dissipation matrix
//!
//! 𝓜 = ∫ [J_ξ J_α]ᵀ D [J_ξ J_α] λ L du = [[ω_ξ, ω_α], [ω_αᵀ, M_αα]],
//!
//! whose first block row is the Pfaffian of zero net force and torque,
//! ω_ξ ξ + ω_α α̇ = 0. Hence ξ = −A α̇ with **A = ω_ξ⁻¹ ω_α**, and the power
//! metric is the Schur complement **M = M_αα − ω_αᵀ ω_ξ⁻¹ ω_α**
//! (dissipated power α̇ᵀ M α̇ of the constrained motion). A straight link of
//! length l integrates exactly to the lumped drag diag(l, r l, r l³/12).

use nalgebra::{DMatrix, Isometry2, Matrix3, Matrix3xX, SymmetricEigen};

use crate::backbone::Kinematics;
use crate::error::{Error, Result};
use crate::frame::{FramePose, change_frame};

/// Drag parameters of resistive-force theory.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drag {
    /// Longitudinal drag coefficient c (force per unit length per unit speed).
    pub coefficient: f64,
    /// Lateral : longitudinal drag ratio r.
    pub ratio: f64,
    /// Isotropic point drag at the head tip (docs/physics.md §6), F = −c_head · c · L · v_tip;
    /// `head` = c_head (dimensionless, 0 for none).
    pub head: f64,
}

/// The connection, the metric and what they were computed from, at one shape.
#[derive(Debug, Clone)]
pub struct ConnectionPoint {
    /// The shape α.
    pub shape: Vec<f64>,
    /// A (3×m) in the system's base frame; ξ = −A α̇.
    pub connection: Matrix3xX<f64>,
    /// A (3×m) in the computation frame.
    pub connection_computation_frame: Matrix3xX<f64>,
    /// M (m×m), symmetric positive semi-definite.
    pub metric: DMatrix<f64>,
    /// The base frame's pose in the computation frame and its Jacobian.
    pub frame: FramePose,
    /// Total physical length L ∫ λ du.
    pub total_length: f64,
}

impl ConnectionPoint {
    /// The body-velocity Jacobian J = −A (ξ = J α̇).
    pub fn body_velocity_jacobian(&self) -> Matrix3xX<f64> {
        -&self.connection
    }

    /// F(α), the base frame in the computation frame.
    pub fn frame_pose(&self) -> Isometry2<f64> {
        self.frame.pose
    }
}

/// The full dissipation matrix 𝓜 ((3+m)×(3+m)) of the sampled backbone.
pub fn dissipation_matrix(kin: &Kinematics, drag: &Drag) -> DMatrix<f64> {
    let dim = 3 + kin.table.m;
    let mut full_u = vec![0.0; dim * dim];
    node_sums(kin, drag, None, &mut full_u, &mut []);
    head_drag(kin, drag, &mut full_u);
    DMatrix::from_fn(dim, dim, |a, b| full_u[a.min(b) * dim + a.max(b)])
}

/// The head point's term 𝓜 += c_head c L Jᵀ J (v_tip = J_ξ(P_head) ξ + ∂P_head/∂α α̇,
/// isotropic drag) on the upper triangle `full_u` (row-major (3+m)²).
pub(crate) fn head_drag(kin: &Kinematics, drag: &Drag, full_u: &mut [f64]) {
    if drag.head == 0.0 {
        return;
    }
    let m = kin.table.m;
    let dim = 3 + m;
    let weight = drag.head * drag.coefficient * kin.length;
    let (px, py) = (kin.head[0], kin.head[1]);
    let mut jac = vec![0.0; 2 * dim];
    jac[0] = 1.0;
    jac[2] = -py;
    jac[dim + 1] = 1.0;
    jac[dim + 2] = px;
    for i in 0..m {
        jac[3 + i] = kin.head[2 + 2 * i];
        jac[dim + 3 + i] = kin.head[3 + 2 * i];
    }
    for a in 0..dim {
        for b in a..dim {
            full_u[a * dim + b] += weight * (jac[a] * jac[b] + jac[dim + a] * jac[dim + b]);
        }
    }
}

/// Index of the symmetric pair (i, k) in row-major upper-triangular order.
pub(crate) fn pair(m: usize, i: usize, k: usize) -> usize {
    let (i, k) = if i <= k { (i, k) } else { (k, i) };
    i * m - i * (i + 1) / 2 + k
}

/// The node sums of the dissipation matrix, 𝓜 = Σ_j Jⱼᵀ Wⱼ Jⱼ with
/// Wⱼ = wⱼ λⱼ L c D(θⱼ), into the upper triangle `full_u` (row-major (3+m)²,
/// zeroed by the caller), and with `hess` (∂²P/∂αᵢ∂αₖ at the nodes, n × pairs × 2)
/// their shape derivatives (crate::exact)
///
/// ∂ₖ𝓜 = Σ_j [λ′κₖ/λ · JᵀWJ + Kₖ JᵀW′J + ∂ₖJᵀWJ + JᵀW∂ₖJ]
///
/// into `dfull_u` (m blocks like `full_u`). Fixed-size, unrolled code for m ≤ 4,
/// the same operations in the same order as the general loop (so A and M do
/// not depend on which one ran).
pub(crate) fn node_sums(
    kin: &Kinematics,
    drag: &Drag,
    hess: Option<&[f64]>,
    full_u: &mut [f64],
    dfull_u: &mut [f64],
) {
    match kin.table.m {
        1 => node_sums_fixed::<1, 4>(kin, drag, hess, full_u, dfull_u),
        2 => node_sums_fixed::<2, 5>(kin, drag, hess, full_u, dfull_u),
        3 => node_sums_fixed::<3, 6>(kin, drag, hess, full_u, dfull_u),
        4 => node_sums_fixed::<4, 7>(kin, drag, hess, full_u, dfull_u),
        _ => node_sums_general(kin, drag, hess, full_u, dfull_u),
    }
}

/// [`node_sums`] for m = M shape variables, D = 3 + M.
fn node_sums_fixed<const M: usize, const D: usize>(
    kin: &Kinematics,
    drag: &Drag,
    hess: Option<&[f64]>,
    full_u: &mut [f64],
    dfull_u: &mut [f64],
) {
    debug_assert_eq!(D, 3 + M);
    let table = &kin.table;
    let n = table.rule.len();
    let np = M * (M + 1) / 2;
    let r = drag.ratio;
    let mut full = [[0.0; D]; D];
    let mut dfull = [[[0.0; D]; D]; M];
    for j in 0..n {
        let weight = table.rule.w[j] * kin.stretch[j] * kin.length * drag.coefficient;
        let (s, c) = (kin.sin_cos[2 * j], kin.sin_cos[2 * j + 1]);
        let d11 = c * c + r * s * s;
        let d22 = s * s + r * c * c;
        let d12 = (1.0 - r) * c * s;
        let (px, py) = (kin.position[2 * j], kin.position[2 * j + 1]);
        let grad = &kin.position_gradient[2 * M * j..2 * M * (j + 1)];
        let mut j0 = [0.0; D];
        let mut j1 = [0.0; D];
        j0[0] = 1.0;
        j0[2] = -py;
        j1[1] = 1.0;
        j1[2] = px;
        for i in 0..M {
            j0[3 + i] = grad[2 * i];
            j1[3 + i] = grad[2 * i + 1];
        }
        let mut w0 = [0.0; D];
        let mut w1 = [0.0; D];
        for k in 0..D {
            w0[k] = weight * (d11 * j0[k] + d12 * j1[k]);
            w1[k] = weight * (d12 * j0[k] + d22 * j1[k]);
        }
        let Some(hess) = hess else {
            for a in 0..D {
                for b in a..D {
                    full[a][b] += j0[a] * w0[b] + j1[a] * w1[b];
                }
            }
            continue;
        };
        let (s2, c2) = (2.0 * s * c, c * c - s * s);
        let e11 = -(1.0 - r) * s2 * weight;
        let e12 = (1.0 - r) * c2 * weight;
        let e22 = (1.0 - r) * s2 * weight;
        let mut p0 = [0.0; D];
        let mut p1 = [0.0; D];
        for k in 0..D {
            p0[k] = e11 * j0[k] + e12 * j1[k];
            p1[k] = e12 * j0[k] + e22 * j1[k];
        }
        let modes = &table.modes[j * M..(j + 1) * M];
        let k_int = &table.mode_integrals[j * M..(j + 1) * M];
        let slope = kin.stretch_slope[j] / kin.stretch[j];
        let h = &hess[j * 2 * np..(j + 1) * 2 * np];
        // ∂ₖJ: rows (0, 0, −∂ₖP_y, ∂ₖ∂P_x/∂α), (0, 0, ∂ₖP_x, ∂ₖ∂P_y/∂α)
        let mut k0 = [[0.0; D]; M];
        let mut k1 = [[0.0; D]; M];
        let mut fa = [0.0; M];
        for k in 0..M {
            k0[k][2] = -grad[2 * k + 1];
            k1[k][2] = grad[2 * k];
            for i in 0..M {
                let p = pair(M, i, k);
                k0[k][3 + i] = h[2 * p];
                k1[k][3 + i] = h[2 * p + 1];
            }
            fa[k] = slope * modes[k];
        }
        for a in 0..D {
            for b in a..D {
                let x = j0[a] * w0[b] + j1[a] * w1[b];
                full[a][b] += x;
                let y = j0[a] * p0[b] + j1[a] * p1[b];
                for k in 0..M {
                    // ∂ₖJ vanishes in columns 0, 1, so these terms need b ≥ 2
                    // (with a ≤ b); they are computed anyway (zeros), branch-free
                    dfull[k][a][b] += fa[k] * x
                        + k_int[k] * y
                        + (k0[k][a] * w0[b]
                            + k1[k][a] * w1[b]
                            + w0[a] * k0[k][b]
                            + w1[a] * k1[k][b]);
                }
            }
        }
    }
    for a in 0..D {
        full_u[a * D..(a + 1) * D].copy_from_slice(&full[a]);
    }
    if hess.is_some() {
        for k in 0..M {
            for a in 0..D {
                dfull_u[(k * D + a) * D..(k * D + a + 1) * D].copy_from_slice(&dfull[k][a]);
            }
        }
    }
}

/// [`node_sums`] for any m.
fn node_sums_general(
    kin: &Kinematics,
    drag: &Drag,
    hess: Option<&[f64]>,
    full_u: &mut [f64],
    dfull_u: &mut [f64],
) {
    let table = &kin.table;
    let m = table.m;
    let n = table.rule.len();
    let np = m * (m + 1) / 2;
    let dim = 3 + m;
    let r = drag.ratio;
    let mut xs = vec![0.0; dim * dim];
    let mut ys = vec![0.0; dim * dim];
    let mut jac = vec![0.0; 2 * dim];
    let mut djac = vec![0.0; 2 * dim]; // weight · D J
    let mut dpj = vec![0.0; 2 * dim]; // weight · D′ J
    let mut djk = vec![0.0; 2 * dim]; // ∂ₖJ
    for j in 0..n {
        let weight = table.rule.w[j] * kin.stretch[j] * kin.length * drag.coefficient;
        let (s, c) = (kin.sin_cos[2 * j], kin.sin_cos[2 * j + 1]);
        let d11 = c * c + r * s * s;
        let d22 = s * s + r * c * c;
        let d12 = (1.0 - r) * c * s;
        let (s2, c2) = (2.0 * s * c, c * c - s * s);
        let e11 = -(1.0 - r) * s2 * weight;
        let e12 = (1.0 - r) * c2 * weight;
        let e22 = (1.0 - r) * s2 * weight;
        let (px, py) = (kin.position[2 * j], kin.position[2 * j + 1]);
        jac[0] = 1.0;
        jac[1] = 0.0;
        jac[2] = -py;
        jac[dim] = 0.0;
        jac[dim + 1] = 1.0;
        jac[dim + 2] = px;
        for i in 0..m {
            jac[3 + i] = kin.position_gradient[2 * (j * m + i)];
            jac[dim + 3 + i] = kin.position_gradient[2 * (j * m + i) + 1];
        }
        for k in 0..dim {
            djac[k] = weight * (d11 * jac[k] + d12 * jac[dim + k]);
            djac[dim + k] = weight * (d12 * jac[k] + d22 * jac[dim + k]);
            dpj[k] = e11 * jac[k] + e12 * jac[dim + k];
            dpj[dim + k] = e12 * jac[k] + e22 * jac[dim + k];
        }
        {
            let (j0, j1) = jac.split_at(dim);
            let (w0, w1) = djac.split_at(dim);
            let (p0, p1) = dpj.split_at(dim);
            for a in 0..dim {
                let (ja0, ja1) = (j0[a], j1[a]);
                let row = a * dim;
                let (fr, xr, yr) = (
                    &mut full_u[row + a..row + dim],
                    &mut xs[row + a..row + dim],
                    &mut ys[row + a..row + dim],
                );
                for (b, ((fv, xv), yv)) in fr.iter_mut().zip(xr).zip(yr).enumerate() {
                    let b = a + b;
                    let x = ja0 * w0[b] + ja1 * w1[b];
                    *fv += x;
                    *xv = x;
                    *yv = ja0 * p0[b] + ja1 * p1[b];
                }
            }
        }
        let Some(hess) = hess else { continue };
        let modes = &table.modes[j * m..(j + 1) * m];
        let k_int = &table.mode_integrals[j * m..(j + 1) * m];
        let slope = kin.stretch_slope[j] / kin.stretch[j];
        for k in 0..m {
            djk[2] = -kin.position_gradient[2 * (j * m + k) + 1];
            djk[dim + 2] = kin.position_gradient[2 * (j * m + k)];
            for i in 0..m {
                let p = pair(m, i, k);
                djk[3 + i] = hess[j * 2 * np + 2 * p];
                djk[dim + 3 + i] = hess[j * 2 * np + 2 * p + 1];
            }
            let fa = slope * modes[k];
            let kk = k_int[k];
            let target = &mut dfull_u[k * dim * dim..(k + 1) * dim * dim];
            let (k0, k1) = djk.split_at(dim);
            let (w0, w1) = djac.split_at(dim);
            for a in 0..dim {
                let (ka0, ka1, wa0, wa1) = (k0[a], k1[a], w0[a], w1[a]);
                let row = a * dim;
                let (tr, xr, yr) = (
                    &mut target[row + a..row + dim],
                    &xs[row + a..row + dim],
                    &ys[row + a..row + dim],
                );
                for (b, ((tv, xv), yv)) in tr.iter_mut().zip(xr).zip(yr).enumerate() {
                    let b = a + b;
                    // ∂ₖJ vanishes in columns 0, 1 (see node_sums_fixed)
                    *tv +=
                        fa * xv + kk * yv + (ka0 * w0[b] + ka1 * w1[b] + wa0 * k0[b] + wa1 * k1[b]);
                }
            }
        }
    }
}

/// A (computation frame) and M from the dissipation matrix.
///
/// Fails with [`Error::SingularPfaffian`] when ω_ξ, scaled to be
/// dimensionless (rotation rows by 1/L), has a reciprocal condition below 1e-12.
pub fn connection_and_metric(
    full: &DMatrix<f64>,
    length: f64,
    shape: &[f64],
) -> Result<(Matrix3xX<f64>, DMatrix<f64>)> {
    let m = full.nrows() - 3;
    let omega_xi: Matrix3<f64> = full.fixed_view::<3, 3>(0, 0).into_owned();
    let omega_alpha: Matrix3xX<f64> = full
        .generic_view((0, 3), (nalgebra::Const::<3>, nalgebra::Dyn(m)))
        .into_owned();
    let m_aa = full.view((3, 3), (m, m)).into_owned();
    let scale = Matrix3::from_diagonal(&nalgebra::Vector3::new(1.0, 1.0, 1.0 / length));
    let scaled = scale * omega_xi * scale;
    let eig = SymmetricEigen::new(scaled).eigenvalues;
    let (lo, hi) = (eig.min(), eig.max());
    let rcond = if hi > 0.0 { lo / hi } else { 0.0 };
    let singular = || Error::SingularPfaffian {
        shape: shape.to_vec(),
        rcond,
    };
    if rcond.is_nan() || rcond < 1e-12 {
        return Err(singular());
    }
    let chol = omega_xi.cholesky().ok_or_else(singular)?;
    let a = chol.solve(&omega_alpha);
    let mut metric = m_aa - omega_alpha.transpose() * &a;
    let sym = 0.5 * (&metric + metric.transpose());
    metric.copy_from(&sym);
    Ok((a, metric))
}

/// Connection and metric at one sampled backbone, in the given frame.
pub fn evaluate(kin: &Kinematics, drag: &Drag, frame: FramePose) -> Result<ConnectionPoint> {
    let full = dissipation_matrix(kin, drag);
    let (a_mid, metric) = connection_and_metric(&full, kin.length, &kin.alpha)?;
    let connection = change_frame(&a_mid, &frame);
    Ok(ConnectionPoint {
        shape: kin.alpha.clone(),
        connection,
        connection_computation_frame: a_mid,
        metric,
        frame,
        total_length: kin.total_length(),
    })
}
