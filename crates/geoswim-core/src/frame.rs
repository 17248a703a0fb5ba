//! Base frames and the exact change of frame (docs/physics.md §2).
//!
//! The connection is first computed in the computation frame h(u₀) (the
//! midpoint tangent frame of a continuous backbone, the middle link of a
//! chain). A base frame F(α) is a pose in that frame; with J_F the body
//! velocity Jacobian of F itself (column i = F⁻¹ ∂F/∂αᵢ),
//!
//! A_F = Ad_{F⁻¹} A − J_F,
//!
//! which is what ξ_F = Ad_{F⁻¹} ξ + F⁻¹Ḟ gives for ξ = −A α̇: a closed gait's
//! net displacement changes only by conjugation with F(α₀).

use nalgebra::{Isometry2, Matrix3xX};
use serde::{Deserialize, Serialize};

use crate::backbone::Kinematics;
use crate::se2;

/// Which body frame the connection is expressed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum BaseFrame {
    /// Midpoint tangent frame (continuous) or middle link (chains).
    #[default]
    Center,
    /// Centroid of the backbone and mean tangent angle, means over reference arc length.
    ComMean,
    /// Tangent frame at the tail end u = −½.
    Tail,
    /// Tangent frame at the head end u = ½.
    Head,
}

impl std::str::FromStr for BaseFrame {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Self> {
        match s {
            "center" => Ok(Self::Center),
            "com-mean" => Ok(Self::ComMean),
            "tail" => Ok(Self::Tail),
            "head" => Ok(Self::Head),
            _ => Err(crate::Error::invalid(
                "base_frame",
                format!("'{s}' is not one of center, com-mean, tail, head"),
            )),
        }
    }
}

impl std::fmt::Display for BaseFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Center => "center",
            Self::ComMean => "com-mean",
            Self::Tail => "tail",
            Self::Head => "head",
        })
    }
}

/// A base frame's pose F in the computation frame and its Jacobian J_F.
#[derive(Debug, Clone)]
pub struct FramePose {
    /// F(α): the base frame seen from the computation frame.
    pub pose: Isometry2<f64>,
    /// J_F, column i = F⁻¹ ∂F/∂αᵢ (a twist).
    pub jacobian: Matrix3xX<f64>,
}

impl BaseFrame {
    /// F(α) and J_F from the sampled backbone.
    pub fn pose(&self, kin: &Kinematics) -> FramePose {
        let table = &kin.table;
        let m = table.m;
        // (x, y, θ) of F and their shape gradients
        let (x, y, th, grad): (f64, f64, f64, Vec<[f64; 3]>) = match self {
            BaseFrame::Center => (0.0, 0.0, 0.0, vec![[0.0; 3]; m]),
            BaseFrame::ComMean => {
                let w = &table.rule.w;
                let (mut x, mut y, mut th) = (0.0, 0.0, 0.0);
                let mut grad = vec![[0.0; 3]; m];
                for j in 0..w.len() {
                    x += w[j] * kin.position[2 * j];
                    y += w[j] * kin.position[2 * j + 1];
                    th += w[j] * kin.theta[j];
                    for i in 0..m {
                        grad[i][0] += w[j] * kin.position_gradient[2 * (j * m + i)];
                        grad[i][1] += w[j] * kin.position_gradient[2 * (j * m + i) + 1];
                        grad[i][2] += w[j] * table.mode_integrals[j * m + i];
                    }
                }
                (x, y, th, grad)
            }
            BaseFrame::Tail | BaseFrame::Head => {
                let (end, k_end) = if *self == BaseFrame::Head {
                    (&kin.head, &table.head_integrals)
                } else {
                    (&kin.tail, &table.tail_integrals)
                };
                let th: f64 = kin.alpha.iter().zip(k_end).map(|(a, k)| a * k).sum();
                let grad = (0..m)
                    .map(|i| [end[2 + 2 * i], end[3 + 2 * i], k_end[i]])
                    .collect();
                (end[0], end[1], th, grad)
            }
        };
        let pose = se2::pose(x, y, th);
        let (s, c) = th.sin_cos();
        let mut jacobian = Matrix3xX::zeros(m);
        for i in 0..m {
            let [dx, dy, dth] = grad[i];
            jacobian[(0, i)] = c * dx + s * dy;
            jacobian[(1, i)] = -s * dx + c * dy;
            jacobian[(2, i)] = dth;
        }
        FramePose { pose, jacobian }
    }
}

/// A_F = Ad_{F⁻¹} A − J_F.
pub fn change_frame(a_mid: &Matrix3xX<f64>, frame: &FramePose) -> Matrix3xX<f64> {
    se2::adjoint(&frame.pose.inverse()) * a_mid - &frame.jacobian
}
