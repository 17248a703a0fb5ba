//! Gait simulation: net displacement, body-velocity integral and cost
//! (docs/physics.md §4, thesis eq. 2.25–2.28).
//!
//! Over the gait's periods T:
//!
//! * displacement g(T) from ġ = g ξ̂, ξ = −A(α) α̇, g(0) = e, integrated with
//!   the fourth-order Magnus step of [`crate::reconstruction`];
//! * BVI = ∫ ξ dt = −∮ A dα;
//! * cost = ∫ √(α̇ᵀ M(α) α̇) dt (metric path length).
//!
//! All three use the same two Gauss points per step, with the exact A and M
//! there. The step count is doubled until successive results agree to the
//! tolerance (the Richardson estimate of the error is reported).
//!
//! Where the connection jumps or kinks across a plane αᵢ = c of the shape
//! space ([`ConnectionSource::kink_planes`], e.g. the piecewise swimmer with
//! `absolute` elongation, whose A jumps across αᵢ = 0 because λ′ = b sign κ
//! does), the times at which the gait crosses the plane are found once
//! (sampling and bisection) and every step that contains one is split there
//! into two Magnus steps. The integrand is smooth on each piece, so the
//! fourth order (and the Richardson estimate) holds; without the split a jump
//! would cost O(h) per crossing.

use nalgebra::{DVector, Isometry2, Vector3};

use crate::error::{Error, Result};
use crate::field::{ConnectionSource, ShapeField};
use crate::gait::Gait;
use crate::se2::{bracket, coordinates, exp};
use crate::system::System;

/// Accuracy and extent of a simulation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimulationSettings {
    /// Target absolute accuracy of displacement, BVI and cost.
    pub tolerance: f64,
    /// Steps per period of the first pass.
    pub min_steps: usize,
    /// Largest step count per period tried.
    pub max_steps: usize,
    /// Number of periods.
    pub periods: usize,
    /// Poses recorded per period for the trajectory.
    pub trajectory_samples: usize,
}

impl Default for SimulationSettings {
    /// Tolerance 1e-10, 32 to 65536 steps per period, one period, 100 trajectory samples.
    fn default() -> Self {
        Self {
            tolerance: 1e-10,
            min_steps: 32,
            max_steps: 1 << 16,
            periods: 1,
            trajectory_samples: 100,
        }
    }
}

/// What a simulation found.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// Net pose g(T).
    pub pose: Isometry2<f64>,
    /// (x, y, θ) of g(T).
    pub displacement: Vector3<f64>,
    /// ∫ ξ dt.
    pub bvi: Vector3<f64>,
    /// ∫ √(α̇ᵀ M α̇) dt.
    pub cost: f64,
    /// Steps per period of the accepted pass.
    pub steps_per_period: usize,
    /// Richardson estimate of the remaining error (max over all outputs).
    pub error_estimate: f64,
    /// Whether the tolerance was met within `max_steps`.
    pub converged: bool,
    /// (t, x, y, θ) of g(t) at `trajectory_samples` points per period, t = 0 included.
    pub trajectory: Vec<[f64; 4]>,
}

impl Simulation {
    /// `displacement / cost` per component (x, y, θ): the displacement of this simulation's
    /// frame per unit metric cost; zero for a gait of zero cost.
    pub fn efficiency(&self) -> Vector3<f64> {
        if self.cost > 0.0 {
            self.displacement / self.cost
        } else {
            Vector3::zeros()
        }
    }
}

/// Samples per period of the search for plane crossings.
const CROSSING_SAMPLES: usize = 4096;

/// The times t ∈ (0, 1) at which `gait` crosses one of `planes`
/// (αᵢ(t) = c with a change of sign of αᵢ − c), sorted: sign changes between
/// `CROSSING_SAMPLES` equally spaced samples, refined by bisection to
/// rounding. A crossing exactly at t = 0 needs no split (it is a step
/// boundary of every pass); two crossings between neighbouring samples are
/// not seen (the step containing them then converges at a lower order).
fn crossing_times(gait: &Gait, planes: &[(usize, f64)]) -> Vec<f64> {
    let mut times = Vec::new();
    if planes.is_empty() {
        return times;
    }
    let n = CROSSING_SAMPLES;
    let values: Vec<Vec<f64>> = (0..=n)
        .map(|k| gait.sample(k as f64 / n as f64).0)
        .collect();
    for &(i, c) in planes {
        if i >= gait.dim() {
            continue;
        }
        let side = |a: &[f64]| a[i] - c;
        for k in 0..n {
            let (f0, f1) = (side(&values[k]), side(&values[k + 1]));
            if f0 == 0.0 {
                if k > 0 {
                    times.push(k as f64 / n as f64);
                }
                continue;
            }
            if f0 * f1 >= 0.0 {
                continue;
            }
            let (mut lo, mut hi) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                let fm = side(&gait.sample(mid).0);
                if fm == 0.0 {
                    lo = mid;
                    hi = mid;
                    break;
                }
                if (fm < 0.0) == (f0 < 0.0) {
                    lo = mid;
                } else {
                    hi = mid;
                }
            }
            times.push(0.5 * (lo + hi));
        }
    }
    times.sort_by(f64::total_cmp);
    times.dedup();
    times.retain(|t| *t > 0.0 && *t < 1.0);
    times
}

struct Pass {
    pose: Isometry2<f64>,
    bvi: Vector3<f64>,
    cost: f64,
    poses: Vec<Isometry2<f64>>,
}

fn one_pass(
    source: &dyn ConnectionSource,
    gait: &Gait,
    steps: usize,
    periods: usize,
    crossings: &[f64],
) -> Result<Pass> {
    let total = steps * periods;
    let h = 1.0 / steps as f64;
    let c = 3f64.sqrt() / 6.0;
    let mut g = Isometry2::identity();
    let mut bvi = Vector3::zeros();
    let mut cost = 0.0;
    let mut poses = Vec::with_capacity(total + 1);
    poses.push(g);
    // the next crossing (index into `crossings`) within the current period
    let mut next = 0;
    let mut pieces = Vec::with_capacity(4);
    for k in 0..total {
        let (period, j) = (k / steps, k % steps);
        if j == 0 {
            next = 0;
        }
        let (t0, t1) = (j as f64 * h, (j + 1) as f64 * h);
        // the step [t0, t1] of this period, split at the crossings inside it
        pieces.clear();
        let mut a = t0;
        while next < crossings.len() && crossings[next] < t1 {
            if crossings[next] > a {
                pieces.push((a, crossings[next]));
                a = crossings[next];
            }
            next += 1;
        }
        pieces.push((a, t1));
        for &(a, b) in &pieces {
            let hs = b - a;
            let offset = period as f64;
            let mut xis = [Vector3::zeros(); 2];
            for (q, tq) in [offset + a + (0.5 - c) * hs, offset + a + (0.5 + c) * hs]
                .into_iter()
                .enumerate()
            {
                let (alpha, rate) = gait.sample(tq);
                let (am, m) =
                    source
                        .connection_and_metric(&alpha)
                        .map_err(|e| Error::AlongGait {
                            t: tq,
                            source: Box::new(e),
                        })?;
                let r = DVector::from_vec(rate);
                xis[q] = -(am * &r);
                let power = (r.transpose() * m * &r)[(0, 0)];
                cost += 0.5 * hs * power.max(0.0).sqrt();
            }
            bvi += (xis[0] + xis[1]) * (0.5 * hs);
            let omega = (xis[0] + xis[1]) * (0.5 * hs)
                + bracket(&xis[0], &xis[1]) * (3f64.sqrt() / 12.0 * hs * hs);
            g *= exp(&omega);
        }
        poses.push(g);
    }
    Ok(Pass {
        pose: g,
        bvi,
        cost,
        poses,
    })
}

/// One period of `gait` on `source` with exactly `steps` fourth-order Magnus steps (split at
/// the kink-plane crossings, as [`simulate_with`]), no step doubling: (g(1), BVI, cost). A
/// smooth function of the gait's coefficients (fixed nodes), which the body-frame optimiser
/// ([`crate::optimize_body`]) differentiates by differences.
pub(crate) fn fixed_steps(
    source: &dyn ConnectionSource,
    gait: &Gait,
    steps: usize,
) -> Result<(Isometry2<f64>, Vector3<f64>, f64)> {
    let crossings = crossing_times(gait, &source.kink_planes());
    let p = one_pass(source, gait, steps.max(1), 1, &crossings)?;
    Ok((p.pose, p.bvi, p.cost))
}

/// Simulates `gait` with the connection and metric of `source`.
pub fn simulate_with(
    source: &dyn ConnectionSource,
    gait: &Gait,
    settings: &SimulationSettings,
) -> Result<Simulation> {
    gait.validate()?;
    if gait.dim() != source.n_shapes() {
        return Err(Error::ShapeDimension {
            expected: source.n_shapes(),
            got: gait.dim(),
        });
    }
    if settings.periods == 0 || settings.min_steps == 0 || settings.max_steps < settings.min_steps {
        return Err(Error::invalid(
            "simulation",
            "need periods ≥ 1 and 1 ≤ min_steps ≤ max_steps",
        ));
    }
    let crossings = crossing_times(gait, &source.kink_planes());
    let mut steps = settings.min_steps;
    let mut prev = one_pass(source, gait, steps, settings.periods, &crossings)?;
    loop {
        let next = one_pass(source, gait, 2 * steps, settings.periods, &crossings)?;
        let d = (coordinates(&next.pose) - coordinates(&prev.pose))
            .abs()
            .max()
            .max((next.bvi - prev.bvi).abs().max())
            .max((next.cost - prev.cost).abs());
        steps *= 2;
        let converged = d / 15.0 <= settings.tolerance;
        if converged || 2 * steps > settings.max_steps {
            let per = settings.trajectory_samples.max(1);
            let total = steps * settings.periods;
            let n_samples = per * settings.periods;
            let trajectory = (0..=n_samples)
                .map(|s| {
                    let k = (s * total) / n_samples;
                    let c = coordinates(&next.poses[k]);
                    [k as f64 / steps as f64, c.x, c.y, c.z]
                })
                .collect();
            return Ok(Simulation {
                pose: next.pose,
                displacement: coordinates(&next.pose),
                bvi: next.bvi,
                cost: next.cost,
                steps_per_period: steps,
                error_estimate: d / 15.0,
                converged,
                trajectory,
            });
        }
        prev = next;
    }
}

impl System {
    /// Simulates a gait in the system's base frame.
    pub fn simulate(&self, gait: &Gait, settings: &SimulationSettings) -> Result<Simulation> {
        simulate_with(self, gait, settings)
    }
}

/// Everything docs/interfaces.md §3 reports about one gait.
#[derive(Debug, Clone)]
pub struct GaitReport {
    /// In the system's base frame.
    pub body: Simulation,
    /// In minimum-perturbation coordinates.
    pub optimal: Simulation,
    /// Corrected BVI: ∬ DA_opt over the enclosed region.
    pub cbvi: Vector3<f64>,
    /// Optimal-coordinate displacement per unit cost, per component (x, y, θ).
    pub efficiency: Vector3<f64>,
}

/// Simulates a gait in body and optimal coordinates, with its cBVI and efficiency.
pub fn analyze_gait(
    system: &System,
    coords: &crate::optimal::OptimalCoordinates,
    gait: &Gait,
    settings: &SimulationSettings,
) -> Result<GaitReport> {
    analyze_gait_with(system, coords, gait, settings)
}

/// [`analyze_gait`] on any field (the physical [`System`] or a data-defined one): the gait in
/// the field's body coordinates and in its optimal coordinates `coords`, the cBVI
/// ∬ DA_opt dα, and efficiency = displacement_optimal / cost (cost of the field's metric;
/// zero for a gait of zero cost).
pub fn analyze_gait_with(
    field: &dyn ShapeField,
    coords: &crate::optimal::OptimalCoordinates,
    gait: &Gait,
    settings: &SimulationSettings,
) -> Result<GaitReport> {
    let body = simulate_with(field, gait, settings)?;
    let optimal = simulate_with(coords, gait, settings)?;
    let cbvi = coords.corrected_bvi(gait)?;
    let efficiency = if body.cost > 0.0 {
        optimal.displacement / body.cost
    } else {
        Vector3::zeros()
    };
    Ok(GaitReport {
        body,
        optimal,
        cbvi,
        efficiency,
    })
}
