//! Gaits: closed, periodic shape paths α(t), t ∈ [0, 1) (PHYSICS.md §4).
//!
//! * circle: α = c + R (cos 2πt, sin 2πt), counter-clockwise from angle 0;
//! * ellipse: α = c + Rot(φ) (a cos 2πt, b sin 2πt);
//! * Fourier series: αᵢ(t) = aᵢ₀ + Σₙ aᵢₙ cos 2πnt + bᵢₙ sin 2πnt (period 1);
//!   sysplotter's optimiser uses order 4.
//!
//! Each gait gives α(t) and its exact rate α̇(t).

use std::f64::consts::PI;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A periodic shape path with period 1.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Gait {
    /// A circle in the (α₁, α₂) plane.
    Circle {
        /// Centre.
        center: [f64; 2],
        /// Radius.
        radius: f64,
    },
    /// An ellipse with semi-axes `axes` along directions turned by `tilt` (radians).
    Ellipse {
        /// Centre.
        center: [f64; 2],
        /// Semi-axes (a, b).
        axes: [f64; 2],
        /// Tilt of the first axis from the α₁ axis, radians.
        #[serde(default)]
        tilt: f64,
    },
    /// A Fourier series per shape variable.
    Fourier {
        /// Mean aᵢ₀ per shape variable.
        mean: Vec<f64>,
        /// `cos[i][n-1]` = aᵢₙ.
        cos: Vec<Vec<f64>>,
        /// `sin[i][n-1]` = bᵢₙ.
        sin: Vec<Vec<f64>>,
    },
}

impl Gait {
    /// The counter-clockwise circle of INTERFACES.md §3.
    pub fn circle(center: [f64; 2], radius: f64) -> Self {
        Gait::Circle { center, radius }
    }

    /// Number of shape variables the gait moves.
    pub fn dim(&self) -> usize {
        match self {
            Gait::Circle { .. } | Gait::Ellipse { .. } => 2,
            Gait::Fourier { mean, .. } => mean.len(),
        }
    }

    /// Checks the parameters, naming the field.
    pub fn validate(&self) -> Result<()> {
        let finite = |field: &str, v: &[f64]| {
            if v.iter().all(|x| x.is_finite()) {
                Ok(())
            } else {
                Err(Error::invalid(
                    field,
                    format!("values must be finite, got {v:?}"),
                ))
            }
        };
        match self {
            Gait::Circle { center, radius } => {
                finite("gait.center", center)?;
                finite("gait.radius", &[*radius])
            }
            Gait::Ellipse { center, axes, tilt } => {
                finite("gait.center", center)?;
                finite("gait.axes", axes)?;
                finite("gait.tilt", &[*tilt])
            }
            Gait::Fourier { mean, cos, sin } => {
                finite("gait.mean", mean)?;
                if cos.len() != mean.len() || sin.len() != mean.len() {
                    return Err(Error::invalid(
                        "gait.cos",
                        format!(
                            "need one coefficient list per shape variable ({}), got {} cos and {} sin",
                            mean.len(),
                            cos.len(),
                            sin.len()
                        ),
                    ));
                }
                for c in cos.iter().chain(sin) {
                    finite("gait.cos/sin", c)?;
                }
                Ok(())
            }
        }
    }

    /// The gait as a Fourier series (circles and ellipses are order 1).
    pub fn to_fourier(&self) -> Gait {
        match self {
            Gait::Circle { center, radius } => Gait::Fourier {
                mean: center.to_vec(),
                cos: vec![vec![*radius], vec![0.0]],
                sin: vec![vec![0.0], vec![*radius]],
            },
            Gait::Ellipse { center, axes, tilt } => {
                let (s, c) = tilt.sin_cos();
                Gait::Fourier {
                    mean: center.to_vec(),
                    cos: vec![vec![c * axes[0]], vec![s * axes[0]]],
                    sin: vec![vec![-s * axes[1]], vec![c * axes[1]]],
                }
            }
            f @ Gait::Fourier { .. } => f.clone(),
        }
    }

    /// α(t) and α̇(t).
    pub fn sample(&self, t: f64) -> (Vec<f64>, Vec<f64>) {
        let w = 2.0 * PI;
        match self {
            Gait::Circle { center, radius } => {
                let (s, c) = (w * t).sin_cos();
                (
                    vec![center[0] + radius * c, center[1] + radius * s],
                    vec![-w * radius * s, w * radius * c],
                )
            }
            Gait::Ellipse { center, axes, tilt } => {
                let (s, c) = (w * t).sin_cos();
                let (st, ct) = tilt.sin_cos();
                let (u, v) = (axes[0] * c, axes[1] * s);
                let (du, dv) = (-w * axes[0] * s, w * axes[1] * c);
                (
                    vec![center[0] + ct * u - st * v, center[1] + st * u + ct * v],
                    vec![ct * du - st * dv, st * du + ct * dv],
                )
            }
            Gait::Fourier { mean, cos, sin } => {
                let mut a = mean.clone();
                let mut d = vec![0.0; mean.len()];
                for i in 0..mean.len() {
                    for (n, c) in cos[i].iter().enumerate() {
                        let k = w * (n + 1) as f64;
                        let (sn, cs) = (k * t).sin_cos();
                        a[i] += c * cs;
                        d[i] -= c * k * sn;
                    }
                    for (n, b) in sin[i].iter().enumerate() {
                        let k = w * (n + 1) as f64;
                        let (sn, cs) = (k * t).sin_cos();
                        a[i] += b * sn;
                        d[i] += b * k * cs;
                    }
                }
                (a, d)
            }
        }
    }

    /// The same path run backwards: α'(t) = α(−t).
    pub fn reversed(&self) -> Gait {
        match self.to_fourier() {
            Gait::Fourier { mean, cos, sin } => Gait::Fourier {
                mean,
                cos,
                sin: sin
                    .into_iter()
                    .map(|s| s.into_iter().map(|b| -b).collect())
                    .collect(),
            },
            other => other,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rates_are_derivatives_and_forms_agree() {
        let gaits = [
            Gait::circle([0.3, -0.2], 1.5),
            Gait::Ellipse {
                center: [1.0, 2.0],
                axes: [2.0, 0.5],
                tilt: 0.7,
            },
            Gait::Fourier {
                mean: vec![0.1, 0.2],
                cos: vec![vec![1.0, 0.3], vec![0.0, -0.2]],
                sin: vec![vec![0.0, 0.1], vec![1.0, 0.4]],
            },
        ];
        for g in &gaits {
            let f = g.to_fourier();
            for k in 0..17 {
                let t = k as f64 / 17.0;
                let (a, d) = g.sample(t);
                let (af, df) = f.sample(t);
                let h = 1e-6;
                let (ap, _) = g.sample(t + h);
                let (am, _) = g.sample(t - h);
                for i in 0..2 {
                    assert!((a[i] - af[i]).abs() < 1e-13 && (d[i] - df[i]).abs() < 1e-12);
                    assert!(((ap[i] - am[i]) / (2.0 * h) - d[i]).abs() < 1e-6);
                }
                let (ar, _) = g.reversed().sample(t);
                let (ab, _) = g.sample(-t);
                assert!((ar[0] - ab[0]).abs() < 1e-13 && (ar[1] - ab[1]).abs() < 1e-13);
            }
        }
    }
}
