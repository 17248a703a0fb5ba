//! Exact derivatives of the connection and the metric with respect to the physical
//! parameters of the model: the drag ratio r, the head point drag c_head and the coefficient
//! b of the quadratic or absolute stretch law (docs/physics.md §2, §3, §6), in the same pass
//! as A and M.
//!
//! With 𝓜 = [[ω_ξ, ω_α], [ω_αᵀ, M_αα]] the dissipation matrix of [`crate::connection`],
//! A = ω_ξ⁻¹ ω_α and M = M_αα − ω_αᵀ A, a parameter p moves them by
//!
//!   ∂A = ω_ξ⁻¹ (∂ω_α − ∂ω_ξ A),     ∂M = ∂M_αα − ∂ω_αᵀ A − ω_αᵀ ∂A,
//!
//! so only ∂𝓜/∂p is needed:
//!
//! * **drag ratio r**: D = c R diag(1, r) Rᵀ is linear in r, ∂D/∂r = c n nᵀ with n = (−sin θ,
//!   cos θ) the normal, so ∂𝓜/∂r = Σⱼ wⱼ λⱼ L c (nᵀJⱼ)ᵀ(nᵀJⱼ) — the normal part of the drag;
//! * **head drag c_head**: ∂𝓜/∂c_head = c L J_headᵀ J_head (the head term per unit c_head);
//! * **stretch coefficient b** of λ = 1 + b f(κ) (f = κ² or |κ|): θ does not depend on b,
//!   and P, ∂P/∂α are linear in (λ, λ′), so their b-derivatives are the same cumulative
//!   integrals with (λ, λ′) replaced by (f, f′):
//!   ∂_b P = L ∫ f (cos θ, sin θ), ∂_b ∂P/∂αᵢ = L ∫ [f Kᵢ (−sin θ, cos θ) + f′ κᵢ (cos θ, sin θ)];
//!   then ∂𝓜/∂b = Σⱼ [wⱼ fⱼ L c JᵀDJ + wⱼ λⱼ L c (∂_bJᵀ D J + Jᵀ D ∂_bJ)] plus the head
//!   term's c_head c L (∂_bJ_headᵀ J_head + J_headᵀ ∂_bJ_head).
//!
//! The base frame F = (x, y, θ_F) moves with b only through its position (θ_F is a mean or end
//! value of θ): A_F = Ad_{F⁻¹} A − J_F gives ∂A_F = Ad_{F⁻¹} ∂A + (∂Ad_{F⁻¹}) A − ∂J_F, where
//! Ad_{F⁻¹} = [[Rᵀ, (t_y, −t_x)ᵀ], [0, 1]] with t = −Rᵀ p, and ∂J_F the b-derivative of the frame's
//! position gradient rotated into F. For r and c_head the frame does not move.

use nalgebra::{DMatrix, Matrix3, Matrix3xX};

use crate::backbone::{Kinematics, position_integrand_row, split_positions};
use crate::connection::{ConnectionPoint, Drag};
use crate::elongation::Elongation;
use crate::error::{Error, Result};
use crate::frame::BaseFrame;
use crate::system::System;

/// A physical parameter of the model that [`System::parameter_derivatives`] differentiates by.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Parameter {
    /// Lateral : longitudinal drag ratio r (`drag_ratio`).
    DragRatio,
    /// Head point drag c_head (`head_drag`).
    HeadDrag,
    /// b of λ = 1 + b κ² (the system's law must be quadratic or none, i.e. b = 0).
    ElongationQuadratic,
    /// b of λ = 1 + b |κ| (the system's law must be absolute or none, i.e. b = 0).
    ElongationAbsolute,
}

/// ∂A/∂p (base frame, 3×m) and ∂M/∂p (m×m) of one parameter.
#[derive(Debug, Clone)]
pub struct ParameterDerivative {
    /// The parameter p.
    pub parameter: Parameter,
    /// ∂A/∂p in the system's base frame.
    pub connection: Matrix3xX<f64>,
    /// ∂M/∂p (symmetric).
    pub metric: DMatrix<f64>,
}

/// f(κ) and f′(κ) of the stretch law λ = 1 + b f(κ) of `p` (an elongation parameter).
fn law(p: Parameter, kappa: f64) -> (f64, f64) {
    match p {
        Parameter::ElongationQuadratic => (kappa * kappa, 2.0 * kappa),
        // f′ = sign κ, 0 at the kink (as `Elongation::stretch` takes λ′ there)
        Parameter::ElongationAbsolute => {
            let sign = if kappa > 0.0 {
                1.0
            } else if kappa < 0.0 {
                -1.0
            } else {
                0.0
            };
            (kappa.abs(), sign)
        }
        _ => (0.0, 0.0),
    }
}

/// The b-derivatives of the sampled backbone: ∂_bP and ∂_b∂P/∂α at the nodes (interleaved as
/// in [`Kinematics`]), ∂_bλ at the nodes, and the same at the head and tail ends.
struct StretchDerivative {
    position: Vec<f64>,
    position_gradient: Vec<f64>,
    stretch: Vec<f64>,
    head: Vec<f64>,
    tail: Vec<f64>,
}

fn stretch_derivative(kin: &Kinematics, p: Parameter) -> StretchDerivative {
    let table = &kin.table;
    let m = table.m;
    let n = table.rule.len();
    let l = kin.length;
    let dim = 2 + 2 * m;
    let mut integrand = vec![0.0; n * dim];
    let mut stretch = vec![0.0; n];
    for j in 0..n {
        let k_int = &table.mode_integrals[j * m..(j + 1) * m];
        let modes = &table.modes[j * m..(j + 1) * m];
        let kappa: f64 = kin.alpha.iter().zip(modes).map(|(a, k)| a * k).sum();
        let (f, df) = law(p, kappa);
        stretch[j] = f;
        let (s, c) = (kin.sin_cos[2 * j], kin.sin_cos[2 * j + 1]);
        position_integrand_row(
            &mut integrand[j * dim..(j + 1) * dim],
            l,
            (f, df),
            (s, c),
            k_int,
            modes,
        );
    }
    let mut cumulative = vec![0.0; n * dim];
    let (head, tail) = table.rule.cumulative(&integrand, dim, &mut cumulative);
    let (position, position_gradient) = split_positions(&cumulative, n, m);
    StretchDerivative {
        position,
        position_gradient,
        stretch,
        head,
        tail,
    }
}

/// The rows (J₀, J₁) of the velocity Jacobian [J_ξ J_α] of a point at `p` with shape gradient
/// `grad` (interleaved x, y per shape variable).
fn jacobian_rows(p: [f64; 2], grad: &[f64], dim: usize) -> (Vec<f64>, Vec<f64>) {
    let mut j0 = vec![0.0; dim];
    let mut j1 = vec![0.0; dim];
    j0[0] = 1.0;
    j0[2] = -p[1];
    j1[1] = 1.0;
    j1[2] = p[0];
    for i in 0..dim - 3 {
        j0[3 + i] = grad[2 * i];
        j1[3 + i] = grad[2 * i + 1];
    }
    (j0, j1)
}

/// ∂𝓜/∂p ((3+m)², full symmetric) of one parameter at the sampled backbone.
fn dissipation_derivative(
    kin: &Kinematics,
    drag: &Drag,
    p: Parameter,
    dk: Option<&StretchDerivative>,
) -> DMatrix<f64> {
    let table = &kin.table;
    let m = table.m;
    let dim = 3 + m;
    let n = table.rule.len();
    let r = drag.ratio;
    let mut out = DMatrix::<f64>::zeros(dim, dim);
    let add_sym = |out: &mut DMatrix<f64>, u: &[f64], v: &[f64], w: f64| {
        // out += w (u vᵀ + v uᵀ)
        for a in 0..dim {
            for b in 0..dim {
                out[(a, b)] += w * (u[a] * v[b] + v[a] * u[b]);
            }
        }
    };
    match p {
        Parameter::DragRatio => {
            for j in 0..n {
                let weight = table.rule.w[j] * kin.stretch[j] * kin.length * drag.coefficient;
                let (s, c) = (kin.sin_cos[2 * j], kin.sin_cos[2 * j + 1]);
                let (j0, j1) = jacobian_rows(
                    [kin.position[2 * j], kin.position[2 * j + 1]],
                    &kin.position_gradient[2 * m * j..2 * m * (j + 1)],
                    dim,
                );
                let nj: Vec<f64> = (0..dim).map(|k| -s * j0[k] + c * j1[k]).collect();
                add_sym(&mut out, &nj, &nj, 0.5 * weight);
            }
        }
        Parameter::HeadDrag => {
            let (h0, h1) = jacobian_rows([kin.head[0], kin.head[1]], &kin.head[2..], dim);
            let w = drag.coefficient * kin.length;
            add_sym(&mut out, &h0, &h0, 0.5 * w);
            add_sym(&mut out, &h1, &h1, 0.5 * w);
        }
        Parameter::ElongationQuadratic | Parameter::ElongationAbsolute => {
            let dk = dk.expect("stretch derivative computed for an elongation parameter");
            for j in 0..n {
                let base = table.rule.w[j] * kin.length * drag.coefficient;
                let weight = base * kin.stretch[j];
                let dweight = base * dk.stretch[j];
                let (s, c) = (kin.sin_cos[2 * j], kin.sin_cos[2 * j + 1]);
                let d11 = c * c + r * s * s;
                let d22 = s * s + r * c * c;
                let d12 = (1.0 - r) * c * s;
                let (j0, j1) = jacobian_rows(
                    [kin.position[2 * j], kin.position[2 * j + 1]],
                    &kin.position_gradient[2 * m * j..2 * m * (j + 1)],
                    dim,
                );
                // ∂_bJ: the translation columns do not move
                let (mut e0, mut e1) = jacobian_rows(
                    [dk.position[2 * j], dk.position[2 * j + 1]],
                    &dk.position_gradient[2 * m * j..2 * m * (j + 1)],
                    dim,
                );
                e0[0] = 0.0;
                e1[1] = 0.0;
                // D J rows
                let dj0: Vec<f64> = (0..dim).map(|k| d11 * j0[k] + d12 * j1[k]).collect();
                let dj1: Vec<f64> = (0..dim).map(|k| d12 * j0[k] + d22 * j1[k]).collect();
                for a in 0..dim {
                    for b in 0..dim {
                        out[(a, b)] += dweight * (j0[a] * dj0[b] + j1[a] * dj1[b])
                            + weight
                                * (e0[a] * dj0[b]
                                    + e1[a] * dj1[b]
                                    + dj0[a] * e0[b]
                                    + dj1[a] * e1[b]);
                    }
                }
            }
            if drag.head != 0.0 {
                let (h0, h1) = jacobian_rows([kin.head[0], kin.head[1]], &kin.head[2..], dim);
                let (mut e0, mut e1) = jacobian_rows([dk.head[0], dk.head[1]], &dk.head[2..], dim);
                e0[0] = 0.0;
                e1[1] = 0.0;
                let w = drag.head * drag.coefficient * kin.length;
                add_sym(&mut out, &e0, &h0, w);
                add_sym(&mut out, &e1, &h1, w);
            }
        }
    }
    out
}

impl System {
    /// A and M at α (as [`System::evaluate`]) and their exact derivatives ∂A/∂p, ∂M/∂p with
    /// respect to each parameter of `parameters` (module docs of [`crate::parameters`]), from
    /// the same sampled backbone and dissipation matrix.
    ///
    /// An elongation parameter must match the system's stretch law (quadratic b for
    /// `elongation = quadratic` or none, absolute b for `absolute` or none); a tabulated law
    /// has no coefficient to differentiate by.
    pub fn parameter_derivatives(
        &self,
        alpha: &[f64],
        parameters: &[Parameter],
    ) -> Result<(ConnectionPoint, Vec<ParameterDerivative>)> {
        let elongation = &self.spec().elongation;
        for &p in parameters {
            let fits = match p {
                Parameter::DragRatio | Parameter::HeadDrag => true,
                Parameter::ElongationQuadratic => {
                    matches!(elongation, Elongation::None | Elongation::Quadratic { .. })
                }
                Parameter::ElongationAbsolute => {
                    matches!(elongation, Elongation::None | Elongation::Absolute { .. })
                }
            };
            if !fits {
                return Err(Error::invalid(
                    "parameter",
                    format!(
                        "{p:?} is not a coefficient of the system's stretch law ({})",
                        match elongation {
                            Elongation::None => "none",
                            Elongation::Quadratic { .. } => "quadratic",
                            Elongation::Absolute { .. } => "absolute",
                            Elongation::Tabulated(_) => "tabulated",
                        }
                    ),
                ));
            }
        }
        let kin = self.kinematics(alpha)?;
        let frame_kind = self.spec().base_frame;
        let frame = frame_kind.pose(&kin);
        let drag = self.drag();
        let point = crate::connection::evaluate(&kin, &drag, frame.clone())?;
        let full = crate::connection::dissipation_matrix(&kin, &drag);
        let m = kin.table.m;
        let omega_xi: Matrix3<f64> = full.fixed_view::<3, 3>(0, 0).into_owned();
        let omega_alpha: Matrix3xX<f64> = full
            .generic_view((0, 3), (nalgebra::Const::<3>, nalgebra::Dyn(m)))
            .into_owned();
        let chol = omega_xi.cholesky().ok_or(Error::SingularPfaffian {
            shape: alpha.to_vec(),
            rcond: 0.0,
        })?;
        let a_mid = &point.connection_computation_frame;
        let ad = crate::se2::adjoint(&frame.pose.inverse());
        let mut out = Vec::with_capacity(parameters.len());
        for &p in parameters {
            let is_stretch = matches!(
                p,
                Parameter::ElongationQuadratic | Parameter::ElongationAbsolute
            );
            let dk = is_stretch.then(|| stretch_derivative(&kin, p));
            let dfull = dissipation_derivative(&kin, &drag, p, dk.as_ref());
            let d_xi: Matrix3<f64> = dfull.fixed_view::<3, 3>(0, 0).into_owned();
            let d_alpha: Matrix3xX<f64> = dfull
                .generic_view((0, 3), (nalgebra::Const::<3>, nalgebra::Dyn(m)))
                .into_owned();
            let d_aa = dfull.view((3, 3), (m, m)).into_owned();
            let da_mid = chol.solve(&(&d_alpha - d_xi * a_mid));
            let mut dmetric =
                d_aa - d_alpha.transpose() * a_mid - omega_alpha.transpose() * &da_mid;
            let sym = 0.5 * (&dmetric + dmetric.transpose());
            dmetric.copy_from(&sym);
            let mut da = ad * &da_mid;
            if let Some(dk) = &dk {
                frame_stretch_terms(&kin, dk, frame_kind, &frame, a_mid, &mut da);
            }
            out.push(ParameterDerivative {
                parameter: p,
                connection: da,
                metric: dmetric,
            });
        }
        Ok((point, out))
    }
}

/// Adds (∂Ad_{F⁻¹}) A − ∂J_F to `da` for a stretch coefficient (module docs).
fn frame_stretch_terms(
    kin: &Kinematics,
    dk: &StretchDerivative,
    kind: BaseFrame,
    frame: &crate::frame::FramePose,
    a_mid: &Matrix3xX<f64>,
    da: &mut Matrix3xX<f64>,
) {
    let m = kin.table.m;
    // ∂_b of the frame's position and of its shape gradient (x, y per shape variable)
    let (dpos, dgrad): ([f64; 2], Vec<[f64; 2]>) = match kind {
        BaseFrame::Center => return,
        BaseFrame::ComMean => {
            let w = &kin.table.rule.w;
            let mut p = [0.0; 2];
            let mut g = vec![[0.0; 2]; m];
            for j in 0..w.len() {
                p[0] += w[j] * dk.position[2 * j];
                p[1] += w[j] * dk.position[2 * j + 1];
                for i in 0..m {
                    g[i][0] += w[j] * dk.position_gradient[2 * (j * m + i)];
                    g[i][1] += w[j] * dk.position_gradient[2 * (j * m + i) + 1];
                }
            }
            (p, g)
        }
        BaseFrame::Head | BaseFrame::Tail => {
            let end = if kind == BaseFrame::Head {
                &dk.head
            } else {
                &dk.tail
            };
            (
                [end[0], end[1]],
                (0..m).map(|i| [end[2 + 2 * i], end[3 + 2 * i]]).collect(),
            )
        }
    };
    let (s, c) = frame.pose.rotation.angle().sin_cos();
    // t = −Rᵀ p, so ∂t = −Rᵀ ∂p; Ad_{F⁻¹}'s third column is (t_y, −t_x, 1)
    let dtx = -(c * dpos[0] + s * dpos[1]);
    let dty = -(-s * dpos[0] + c * dpos[1]);
    for i in 0..m {
        let w = a_mid[(2, i)];
        da[(0, i)] += dty * w - (c * dgrad[i][0] + s * dgrad[i][1]);
        da[(1, i)] += -dtx * w - (-s * dgrad[i][0] + c * dgrad[i][1]);
    }
}
