//! Gaits: closed, periodic shape paths α(t), t ∈ [0, 1) (docs/physics.md §4).
//!
//! * circle: α = c + R (cos 2πt, sin 2πt), counter-clockwise from angle 0;
//! * ellipse: α = c + Rot(φ) (a cos 2πt, b sin 2πt);
//! * Fourier series: αᵢ(t) = aᵢ₀ + Σₙ aᵢₙ cos 2πnt + bᵢₙ sin 2πnt (period 1);
//!   sysplotter's optimiser uses order 4.
//!
//! * polygon: waypoints joined at constant speed (`order` absent), or the
//!   Fourier series of that closed polyline truncated at `order` harmonics
//!   (a smoothed polygon; coefficients computed in closed form);
//! * ellipse sweep (thesis §4.1): an ellipse turned once through 2π over the
//!   period while it runs `loops` times round, its axes stretched towards the
//!   diagonals α₁ = ±α₂: a(φ) = ā − Δa cos 4φ, b(φ) = b̄ + Δb cos 4φ;
//! * lawnmower (boustrophedon, thesis §4.1): a polygon of alternating
//!   horizontal and vertical lanes over a rectangle ([`Gait::lawnmower`]).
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
    /// A closed polygon through `points`, optionally smoothed to `order` harmonics.
    Polygon {
        /// Waypoints (at least three), visited in order and closed back to the first.
        points: Vec<[f64; 2]>,
        /// Harmonics kept per shape variable; absent: the exact polyline at constant speed.
        #[serde(default)]
        order: Option<usize>,
    },
    /// The ellipse sweep of thesis §4.1.
    EllipseSweep {
        /// Centre.
        center: [f64; 2],
        /// Semi-axes (a, b) when the first axis lies along α₁.
        axes: [f64; 2],
        /// Semi-axes when the first axis lies along a diagonal α₁ = ±α₂.
        diagonal_axes: [f64; 2],
        /// Loops round the ellipse per period (the ellipse turns once per period).
        loops: usize,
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
    /// The counter-clockwise circle of docs/interfaces.md §3.
    pub fn circle(center: [f64; 2], radius: f64) -> Self {
        Gait::Circle { center, radius }
    }

    /// A boustrophedon over [lo₁, hi₁] × [lo₂, hi₂]: `lanes` horizontal lanes
    /// climbing in α₂, then `lanes` vertical lanes back across α₁, closed.
    pub fn lawnmower(lo: [f64; 2], hi: [f64; 2], lanes: usize) -> Self {
        let lanes = lanes.max(2);
        let mut points = Vec::new();
        for k in 0..lanes {
            let y = lo[1] + (hi[1] - lo[1]) * k as f64 / (lanes - 1) as f64;
            let (a, b) = if k % 2 == 0 {
                (lo[0], hi[0])
            } else {
                (hi[0], lo[0])
            };
            points.push([a, y]);
            points.push([b, y]);
        }
        // the vertical lanes start where the horizontal ones ended
        let end_x = points.last().map_or(hi[0], |p| p[0]);
        let from_right = end_x > 0.5 * (lo[0] + hi[0]);
        for k in 0..lanes {
            let x = if from_right {
                hi[0] - (hi[0] - lo[0]) * k as f64 / (lanes - 1) as f64
            } else {
                lo[0] + (hi[0] - lo[0]) * k as f64 / (lanes - 1) as f64
            };
            let (a, b) = if k % 2 == 0 {
                (hi[1], lo[1])
            } else {
                (lo[1], hi[1])
            };
            points.push([x, a]);
            points.push([x, b]);
        }
        points.dedup();
        Gait::Polygon {
            points,
            order: None,
        }
    }

    /// Number of shape variables the gait moves.
    pub fn dim(&self) -> usize {
        match self {
            Gait::Circle { .. }
            | Gait::Ellipse { .. }
            | Gait::Polygon { .. }
            | Gait::EllipseSweep { .. } => 2,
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
            Gait::Polygon { points, order } => {
                if points.len() < 3 {
                    return Err(Error::invalid(
                        "gait.points",
                        format!("a polygon needs at least 3 points, got {}", points.len()),
                    ));
                }
                finite(
                    "gait.points",
                    &points.iter().flatten().copied().collect::<Vec<_>>(),
                )?;
                if polygon_length(points) <= 0.0 {
                    return Err(Error::invalid("gait.points", "the polygon has zero length"));
                }
                if *order == Some(0) {
                    return Err(Error::invalid("gait.order", "keep at least one harmonic"));
                }
                Ok(())
            }
            Gait::EllipseSweep {
                center,
                axes,
                diagonal_axes,
                loops,
            } => {
                finite("gait.center", center)?;
                finite("gait.axes", axes)?;
                finite("gait.diagonal_axes", diagonal_axes)?;
                if *loops == 0 {
                    return Err(Error::invalid("gait.loops", "need at least one loop"));
                }
                Ok(())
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

    /// The gait as a Fourier series: exact for circles, ellipses, Fourier
    /// series and smoothed polygons; the first 32 harmonics otherwise.
    pub fn to_fourier(&self) -> Gait {
        match self {
            Gait::Polygon { points, order } => polygon_fourier(points, order.unwrap_or(32)),
            Gait::EllipseSweep { .. } => {
                // quadrature of the exact path (64 points per harmonic)
                let order = 32;
                let n = 64 * order;
                let mut mean = vec![0.0; 2];
                let mut cos = vec![vec![0.0; order]; 2];
                let mut sin = vec![vec![0.0; order]; 2];
                for k in 0..n {
                    let t = k as f64 / n as f64;
                    let (a, _) = self.sample(t);
                    for i in 0..2 {
                        mean[i] += a[i] / n as f64;
                        for h in 0..order {
                            let (s, c) = (2.0 * PI * (h + 1) as f64 * t).sin_cos();
                            cos[i][h] += 2.0 * a[i] * c / n as f64;
                            sin[i][h] += 2.0 * a[i] * s / n as f64;
                        }
                    }
                }
                Gait::Fourier { mean, cos, sin }
            }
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
            Gait::Polygon {
                points,
                order: None,
            } => polyline_sample(points, t),
            Gait::Polygon { .. } => self.to_fourier().sample(t),
            Gait::EllipseSweep {
                center,
                axes,
                diagonal_axes,
                loops,
            } => {
                let phi = w * t;
                let dphi = w;
                let (a_bar, da) = (
                    0.5 * (axes[0] + diagonal_axes[0]),
                    0.5 * (diagonal_axes[0] - axes[0]),
                );
                let (b_bar, db) = (
                    0.5 * (axes[1] + diagonal_axes[1]),
                    0.5 * (diagonal_axes[1] - axes[1]),
                );
                let (s4, c4) = (4.0 * phi).sin_cos();
                let (a, b) = (a_bar - da * c4, b_bar - db * c4);
                let (da_dt, db_dt) = (4.0 * da * s4 * dphi, 4.0 * db * s4 * dphi);
                let psi = w * *loops as f64 * t;
                let dpsi = w * *loops as f64;
                let (sp, cp) = psi.sin_cos();
                let (u, v) = (a * cp, b * sp);
                let (du, dv) = (da_dt * cp - a * sp * dpsi, db_dt * sp + b * cp * dpsi);
                let (sr, cr) = phi.sin_cos();
                (
                    vec![center[0] + cr * u - sr * v, center[1] + sr * u + cr * v],
                    vec![
                        cr * du - sr * dv - dphi * (sr * u + cr * v),
                        sr * du + cr * dv + dphi * (cr * u - sr * v),
                    ],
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

fn polygon_length(points: &[[f64; 2]]) -> f64 {
    (0..points.len())
        .map(|k| {
            let (a, b) = (points[k], points[(k + 1) % points.len()]);
            ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt()
        })
        .sum()
}

/// Vertex phases of the closed polyline at constant speed: t_k ∈ [0, 1], t_0 = 0, t_n = 1.
fn vertex_phases(points: &[[f64; 2]]) -> Vec<f64> {
    let total = polygon_length(points);
    let mut t = vec![0.0];
    let mut acc = 0.0;
    for k in 0..points.len() {
        let (a, b) = (points[k], points[(k + 1) % points.len()]);
        acc += ((b[0] - a[0]).powi(2) + (b[1] - a[1]).powi(2)).sqrt();
        t.push(acc / total);
    }
    t
}

fn polyline_sample(points: &[[f64; 2]], t: f64) -> (Vec<f64>, Vec<f64>) {
    let phases = vertex_phases(points);
    let t = t.rem_euclid(1.0);
    let n = points.len();
    let k = (phases.partition_point(|&p| p <= t).max(1) - 1).min(n - 1);
    let (a, b) = (points[k], points[(k + 1) % n]);
    let span = phases[k + 1] - phases[k];
    let s = if span > 0.0 {
        (t - phases[k]) / span
    } else {
        0.0
    };
    let rate = if span > 0.0 { 1.0 / span } else { 0.0 };
    (
        vec![a[0] + s * (b[0] - a[0]), a[1] + s * (b[1] - a[1])],
        vec![(b[0] - a[0]) * rate, (b[1] - a[1]) * rate],
    )
}

/// Fourier coefficients of the constant-speed closed polyline, in closed form:
/// on a segment p(t) = p_a + (t − t_a) v, ∫ p cos(ωt) and ∫ p sin(ωt) integrate exactly.
fn polygon_fourier(points: &[[f64; 2]], order: usize) -> Gait {
    let phases = vertex_phases(points);
    let n = points.len();
    let mut mean = vec![0.0; 2];
    let mut cos = vec![vec![0.0; order]; 2];
    let mut sin = vec![vec![0.0; order]; 2];
    for k in 0..n {
        let (ta, tb) = (phases[k], phases[k + 1]);
        if tb <= ta {
            continue;
        }
        let (a, b) = (points[k], points[(k + 1) % n]);
        for i in 0..2 {
            let v = (b[i] - a[i]) / (tb - ta);
            let c0 = a[i] - v * ta; // p(t) = c0 + v t on the segment
            mean[i] += c0 * (tb - ta) + 0.5 * v * (tb * tb - ta * ta);
            for h in 0..order {
                let om = 2.0 * PI * (h + 1) as f64;
                // ∫ (c0 + v t) cos(ωt) dt = (c0 + v t) sin(ωt)/ω + v cos(ωt)/ω²
                let fc =
                    |t: f64| (c0 + v * t) * (om * t).sin() / om + v * (om * t).cos() / (om * om);
                // ∫ (c0 + v t) sin(ωt) dt = −(c0 + v t) cos(ωt)/ω + v sin(ωt)/ω²
                let fs =
                    |t: f64| -(c0 + v * t) * (om * t).cos() / om + v * (om * t).sin() / (om * om);
                cos[i][h] += 2.0 * (fc(tb) - fc(ta));
                sin[i][h] += 2.0 * (fs(tb) - fs(ta));
            }
        }
    }
    Gait::Fourier { mean, cos, sin }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweeps_polygons_and_lawnmowers() {
        let sweep = Gait::EllipseSweep {
            center: [0.5, -0.5],
            axes: [3.0, 1.0],
            diagonal_axes: [4.0, 0.5],
            loops: 8,
        };
        sweep.validate().expect("valid");
        let h = 1e-6;
        for k in 0..37 {
            let t = k as f64 / 37.0 + 0.003;
            let (_, d) = sweep.sample(t);
            let (p, m) = (sweep.sample(t + h).0, sweep.sample(t - h).0);
            for i in 0..2 {
                assert!(((p[i] - m[i]) / (2.0 * h) - d[i]).abs() < 1e-5 * d[i].abs().max(1.0));
            }
        }
        // at t = 0 the ellipse is at angle 0 with its first axis along α₁
        assert!((sweep.sample(0.0).0[0] - 3.5).abs() < 1e-14);
        // the exact polyline passes its vertices at constant speed
        let tri = Gait::Polygon {
            points: vec![[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]],
            order: None,
        };
        let (a, d) = tri.sample(0.25);
        assert!((a[0] - 3.0).abs() < 1e-14 && a[1].abs() < 1e-14);
        assert!(((d[0] * d[0] + d[1] * d[1]).sqrt() - 12.0).abs() < 1e-12);
        // its Fourier series converges to it (closed-form coefficients)
        let smooth = Gait::Polygon {
            points: vec![[0.0, 0.0], [3.0, 0.0], [3.0, 4.0]],
            order: Some(400),
        };
        let (b, _) = smooth.sample(0.4);
        let (c, _) = tri.sample(0.4);
        assert!(
            (b[0] - c[0]).abs() < 1e-2 && (b[1] - c[1]).abs() < 1e-2,
            "{b:?} vs {c:?}"
        );
        let mower = Gait::lawnmower([-1.0, -1.0], [1.0, 1.0], 5);
        mower.validate().expect("valid");
        let Gait::Polygon { points, .. } = &mower else {
            panic!("a polygon")
        };
        assert!(
            points
                .iter()
                .all(|p| p[0].abs() <= 1.0 && p[1].abs() <= 1.0)
        );
        assert!(points.len() >= 18);
        // consecutive waypoints differ in one coordinate only (axis-aligned lanes)
        for w in points.windows(2) {
            assert!(w[0][0] == w[1][0] || w[0][1] == w[1][1], "{w:?}");
        }
        assert!(
            Gait::Polygon {
                points: vec![[0.0, 0.0], [1.0, 1.0]],
                order: None
            }
            .validate()
            .is_err()
        );
    }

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
