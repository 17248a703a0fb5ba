//! Closing the loop: what re-planning the gait on the corrected model gains.
//!
//! Given the nominal model N and the corrected model C (the nominal plus the diagnosed
//! effect), the optimiser of [`geoswim_core::optimize`] finds the gait γ_N that maximises the
//! objective J (efficiency D_dir / C or displacement D_dir, in each model's own
//! minimum-perturbation coordinates) on N, and γ_C on C (started from γ_N and from the default
//! seed; the better of the two is kept). Each gait is then simulated exactly on C:
//!
//! - J_C(γ_N): what the robot really does with the gait planned on the nominal model;
//! - J_C(γ_C): what it does with the gait re-planned on the corrected model;
//!
//! and the gain of re-planning is J_C(γ_C) / J_C(γ_N) − 1. J_N(γ_N) is reported beside them:
//! J_N(γ_N) − J_C(γ_N) is what the nominal model promised and the robot did not deliver.

use geoswim_core::{
    Direction, Gait, Objective, OptimalCoordinates, OptimalGait, OptimizeSettings,
    SimulationSettings, System, SystemSpec, simulate_with,
};
use nalgebra::Vector3;

use super::report::{CorrectedOptimal, GaitOutcome, NominalOptimal, OptimizerStatus, Replanned};
use crate::error::{Error, Result};

/// How the gaits are optimised and evaluated.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplanSettings {
    /// What is maximised.
    pub objective: Objective,
    /// Along which component.
    pub direction: Direction,
    /// Finite-element nodes per axis of each model's optimal coordinates.
    pub coords_nodes: usize,
    /// The optimiser's settings.
    pub optimize: OptimizeSettings,
}

impl Default for ReplanSettings {
    /// Efficiency along x, 31 nodes, the optimiser's defaults.
    fn default() -> Self {
        ReplanSettings {
            objective: Objective::Efficiency,
            direction: Direction::X,
            coords_nodes: 31,
            optimize: OptimizeSettings::default(),
        }
    }
}

/// A gait's exact net motion on one model, in that model's optimal coordinates.
#[derive(Debug, Clone, PartialEq)]
pub struct GaitPerformance {
    /// Net displacement per cycle (x, y, θ), body lengths and radians.
    pub displacement: Vector3<f64>,
    /// Metric cost ∫ √(α̇ᵀ M α̇) dt.
    pub cost: f64,
    /// displacement / cost per component.
    pub efficiency: Vector3<f64>,
}

impl GaitPerformance {
    /// The objective's value along `direction`.
    pub fn objective(&self, objective: Objective, direction: Direction) -> f64 {
        let d = direction.index();
        match objective {
            Objective::Efficiency => self.efficiency[d],
            Objective::Displacement => self.displacement[d],
        }
    }
}

/// What re-planning on the corrected model gains.
#[derive(Debug, Clone)]
pub struct Replan {
    /// The settings used.
    pub settings: ReplanSettings,
    /// γ_N, optimised on the nominal model.
    pub nominal_optimal: OptimalGait,
    /// γ_C, optimised on the corrected model.
    pub corrected_optimal: OptimalGait,
    /// γ_N on the nominal model (what the plan promised).
    pub nominal_gait_on_nominal: GaitPerformance,
    /// γ_N on the corrected model (what the robot does with it).
    pub nominal_gait_on_corrected: GaitPerformance,
    /// γ_C on the corrected model.
    pub corrected_gait_on_corrected: GaitPerformance,
}

impl Replan {
    /// J_C(γ_C) / J_C(γ_N) − 1 (NaN when J_C(γ_N) is 0).
    pub fn gain(&self) -> f64 {
        let (o, d) = (self.settings.objective, self.settings.direction);
        let before = self.nominal_gait_on_corrected.objective(o, d);
        let after = self.corrected_gait_on_corrected.objective(o, d);
        if before == 0.0 {
            f64::NAN
        } else {
            after / before - 1.0
        }
    }
}

impl GaitPerformance {
    fn outcome(&self) -> GaitOutcome {
        let (d, e) = (self.displacement, self.efficiency);
        GaitOutcome {
            displacement: [d.x, d.y, d.z],
            cost: self.cost,
            efficiency: [e.x, e.y, e.z],
        }
    }
}

impl Replan {
    /// The `replan` object of diagnosis.json: the objective, both gaits (gait-file tables),
    /// their performance on each model, and the gain.
    pub fn to_report(&self) -> Replanned {
        let status = |g: &OptimalGait| OptimizerStatus {
            status: g.status.name(),
            iterations: g.iterations,
        };
        Replanned {
            objective: self.settings.objective.name(),
            direction: self.settings.direction.name(),
            coordinates: "minimum-perturbation coordinates of each model",
            nominal_optimal: NominalOptimal {
                gait: self.nominal_optimal.gait.clone(),
                optimizer: status(&self.nominal_optimal),
                on_nominal: self.nominal_gait_on_nominal.outcome(),
                on_corrected: self.nominal_gait_on_corrected.outcome(),
            },
            corrected_optimal: CorrectedOptimal {
                gait: self.corrected_optimal.gait.clone(),
                optimizer: status(&self.corrected_optimal),
                on_corrected: self.corrected_gait_on_corrected.outcome(),
            },
            gain: self.gain(),
        }
    }
}

/// The exact performance of `gait` in the optimal coordinates `coords`.
pub fn performance(coords: &OptimalCoordinates, gait: &Gait) -> Result<GaitPerformance> {
    let sim = simulate_with(
        coords,
        gait,
        &SimulationSettings {
            tolerance: 1e-8,
            ..SimulationSettings::default()
        },
    )?;
    Ok(GaitPerformance {
        displacement: sim.displacement,
        cost: sim.cost,
        efficiency: sim.displacement / sim.cost,
    })
}

/// Optimises on the nominal and on the corrected model and evaluates both gaits on the
/// corrected one (module docs).
pub fn replan(
    nominal: &SystemSpec,
    corrected: &SystemSpec,
    settings: &ReplanSettings,
) -> Result<Replan> {
    if nominal.curvature != corrected.curvature {
        return Err(Error::invalid(
            "corrected",
            "the corrected model must have the nominal model's shape space",
        ));
    }
    let coords_of = |spec: &SystemSpec| -> Result<OptimalCoordinates> {
        let system = System::new(spec.clone())?;
        let ranges = system.default_range();
        Ok(OptimalCoordinates::new(
            &system,
            settings.coords_nodes,
            &ranges,
        )?)
    };
    let (cn, cc) = rayon::join(|| coords_of(nominal), || coords_of(corrected));
    let (cn, cc) = (cn?, cc?);
    let optimise = |coords: &OptimalCoordinates, seed: Option<&Gait>| -> Result<OptimalGait> {
        Ok(geoswim_core::GaitOptimizer::new(
            coords,
            settings.objective,
            settings.direction,
            &settings.optimize,
        )?
        .run(seed)?)
    };
    let nominal_optimal = optimise(&cn, None)?;
    let (warm, cold) = rayon::join(
        || optimise(&cc, Some(&nominal_optimal.gait)),
        || optimise(&cc, None),
    );
    // The better of the warm start (γ_N) and the default seed, by the exact objective; one
    // failing start is not fatal while the other succeeds.
    let corrected_optimal = match (warm, cold) {
        (Ok(a), Ok(b)) => {
            if a.sense * a.objective_value() >= b.sense * b.objective_value() {
                a
            } else {
                b
            }
        }
        (Ok(a), Err(_)) | (Err(_), Ok(a)) => a,
        (Err(e), Err(_)) => return Err(e),
    };
    Ok(Replan {
        settings: settings.clone(),
        nominal_gait_on_nominal: performance(&cn, &nominal_optimal.gait)?,
        nominal_gait_on_corrected: performance(&cc, &nominal_optimal.gait)?,
        corrected_gait_on_corrected: performance(&cc, &corrected_optimal.gait)?,
        nominal_optimal,
        corrected_optimal,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use geoswim_core::Elongation;

    #[test]
    fn replanning_on_the_same_model_gains_nothing_and_on_an_extensible_one_gains() {
        let nominal = SystemSpec::preset("piecewise").expect("preset");
        let settings = ReplanSettings {
            optimize: OptimizeSettings {
                order: 2,
                ..Default::default()
            },
            ..Default::default()
        };
        // Same model: γ_C is γ_N (up to the optimiser's tolerance) and the performance on both
        // models is the same simulation.
        let same = replan(&nominal, &nominal, &settings).expect("replan");
        assert_eq!(same.nominal_gait_on_nominal, same.nominal_gait_on_corrected);
        assert!(same.gain().abs() < 1e-3, "gain {}", same.gain());
        // The performance is the optimiser's own exact evaluation (a second code path).
        let e = same.nominal_optimal.efficiency.x;
        assert!((same.nominal_gait_on_nominal.efficiency.x - e).abs() < 1e-6 * e.abs());
        // A strongly extensible robot: the re-planned gait is at least as good on it, and the
        // nominal promise differs from what the robot does.
        let mut soft = nominal.clone();
        soft.elongation = Elongation::Quadratic { b: 0.1 };
        let r = replan(&nominal, &soft, &settings).expect("replan");
        let o = |p: &GaitPerformance| p.objective(Objective::Efficiency, Direction::X);
        // (the optimiser keeps the seed's sense of motion σ and maximises σJ)
        let sense = r.nominal_optimal.sense;
        assert_eq!(sense, r.corrected_optimal.sense);
        assert!(
            sense * o(&r.corrected_gait_on_corrected)
                >= sense * o(&r.nominal_gait_on_corrected) - 1e-9
        );
        assert!(r.gain() >= -1e-9, "gain {}", r.gain());
        assert!((o(&r.nominal_gait_on_nominal) - o(&r.nominal_gait_on_corrected)).abs() > 1e-4);
        // Other shape spaces are refused.
        let mut three = nominal.clone();
        three.curvature = geoswim_core::CurvatureSpec::Piecewise {
            segments: Some(3),
            lengths: None,
        };
        assert!(replan(&nominal, &three, &settings).is_err());
    }
}
