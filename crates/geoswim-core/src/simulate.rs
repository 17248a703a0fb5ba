//! Gait simulation: net displacement, body-velocity integral and cost
//! (PHYSICS.md §4, thesis eq. 2.25–2.28).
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

use nalgebra::{DMatrix, DVector, Isometry2, Matrix3xX, Vector3};

use crate::error::{Error, Result};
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

/// A connection and metric provider: the system's body coordinates, or any
/// other coordinates (optimal coordinates supply their own).
pub trait ConnectionSource: Sync {
    /// A and M at α.
    fn connection_and_metric(&self, alpha: &[f64]) -> Result<(Matrix3xX<f64>, DMatrix<f64>)>;
    /// Shape variables.
    fn n_shapes(&self) -> usize;
}

impl ConnectionSource for System {
    fn connection_and_metric(&self, alpha: &[f64]) -> Result<(Matrix3xX<f64>, DMatrix<f64>)> {
        let p = self.evaluate(alpha)?;
        Ok((p.connection, p.metric))
    }
    fn n_shapes(&self) -> usize {
        System::n_shapes(self)
    }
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
) -> Result<Pass> {
    let total = steps * periods;
    let h = 1.0 / steps as f64;
    let c = 3f64.sqrt() / 6.0;
    let mut g = Isometry2::identity();
    let mut bvi = Vector3::zeros();
    let mut cost = 0.0;
    let mut poses = Vec::with_capacity(total + 1);
    poses.push(g);
    for k in 0..total {
        let t = k as f64 * h;
        let mut xis = [Vector3::zeros(); 2];
        for (q, tq) in [t + (0.5 - c) * h, t + (0.5 + c) * h]
            .into_iter()
            .enumerate()
        {
            let (alpha, rate) = gait.sample(tq);
            let (a, m) = source
                .connection_and_metric(&alpha)
                .map_err(|e| Error::AlongGait {
                    t: tq,
                    source: Box::new(e),
                })?;
            let r = DVector::from_vec(rate);
            xis[q] = -(a * &r);
            let power = (r.transpose() * m * &r)[(0, 0)];
            cost += 0.5 * h * power.max(0.0).sqrt();
        }
        bvi += (xis[0] + xis[1]) * (0.5 * h);
        let omega = (xis[0] + xis[1]) * (0.5 * h)
            + bracket(&xis[0], &xis[1]) * (3f64.sqrt() / 12.0 * h * h);
        g *= exp(&omega);
        poses.push(g);
    }
    Ok(Pass {
        pose: g,
        bvi,
        cost,
        poses,
    })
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
    let mut steps = settings.min_steps;
    let mut prev = one_pass(source, gait, steps, settings.periods)?;
    loop {
        let next = one_pass(source, gait, 2 * steps, settings.periods)?;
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

/// Everything INTERFACES.md §3 reports about one gait.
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
    let body = system.simulate(gait, settings)?;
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
