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
    let table = &kin.table;
    let m = table.m;
    let n = table.rule.len();
    let dim = 3 + m;
    let mut full = DMatrix::<f64>::zeros(dim, dim);
    let mut jac = vec![0.0; 2 * dim];
    let mut djac = vec![0.0; 2 * dim];
    let r = drag.ratio;
    for j in 0..n {
        let weight = table.rule.w[j] * kin.stretch[j] * kin.length * drag.coefficient;
        let (s, c) = (kin.sin_cos[2 * j], kin.sin_cos[2 * j + 1]);
        let d11 = c * c + r * s * s;
        let d22 = s * s + r * c * c;
        let d12 = (1.0 - r) * c * s;
        let (px, py) = (kin.position[2 * j], kin.position[2 * j + 1]);
        // row 0 = x-velocity, row 1 = y-velocity of the point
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
        }
        for a in 0..dim {
            for b in a..dim {
                full[(a, b)] += jac[a] * djac[b] + jac[dim + a] * djac[dim + b];
            }
        }
    }
    if drag.head != 0.0 {
        // v_tip = J_ξ(P_head) ξ + ∂P_head/∂α α̇; isotropic: 𝓜 += c_head c L Jᵀ J.
        let weight = drag.head * drag.coefficient * kin.length;
        let (px, py) = (kin.head[0], kin.head[1]);
        jac.iter_mut().for_each(|v| *v = 0.0);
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
                full[(a, b)] += weight * (jac[a] * jac[b] + jac[dim + a] * jac[dim + b]);
            }
        }
    }
    for a in 0..dim {
        for b in 0..a {
            full[(a, b)] = full[(b, a)];
        }
    }
    full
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
