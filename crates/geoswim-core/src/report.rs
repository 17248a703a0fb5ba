//! Typed results of `simulate` and `optimize` as they are written out (docs/interfaces.md §3,
//! §4 and §9): the CLI's `--json` is their serialisation (`serde_json::to_value`, keys sorted),
//! and the Python objects are built from the same serialisation, so the two cannot drift.
//!
//! Every vector is (x, y, θ) of SE(2) in body lengths and radians, ξ = −A(α) α̇
//! ([`CONVENTION`]); `efficiency` = displacement / cost per component, with the displacement
//! in minimum-perturbation coordinates (m = 2) or in the base frame ("efficiency_frame":
//! "body", m ≠ 2).

use nalgebra::Vector3;
use serde::{Serialize, Serializer};

use crate::gait::Gait;
use crate::optimal::{OptimalCoordinates, optimal_coordinates_note};
use crate::optimize::{Direction, Objective, OptimalGait, OptimizationStatus};
use crate::optimize_body::BodyOptimalGait;
use crate::simulate::{GaitReport, Simulation};

/// The sign convention every result states: ξ = −A(α) α̇ (docs/physics.md §1).
pub const CONVENTION: &str = "xi = -A alpha_dot";

/// Serialised as [`CONVENTION`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Convention;

impl Serialize for Convention {
    fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
        serializer.serialize_str(CONVENTION)
    }
}

/// A value that does not exist for this result (e.g. the optimal-coordinate values of a shape
/// space of m ≠ 2 dimensions): serialised as `null`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct Null;

/// The frame of the values of an m ≠ 2 result: the system's base frame (`"body"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Frame {
    /// The system's base frame.
    #[default]
    Body,
}

/// (x, y, θ) as the object `{"x": …, "y": …, "theta": …}` (the JSON form of `efficiency`).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize)]
pub struct Components {
    /// Along the body frame's x axis.
    pub x: f64,
    /// Along y.
    pub y: f64,
    /// Rotation θ.
    pub theta: f64,
}

impl From<Vector3<f64>> for Components {
    fn from(v: Vector3<f64>) -> Self {
        Self {
            x: v.x,
            y: v.y,
            theta: v.z,
        }
    }
}

/// (x, y, θ) of a vector as an array (the JSON form of displacements, BVIs, cBVIs).
pub fn xyz(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

/// How the simulation's integration ended (`"integration"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Integration {
    /// Magnus steps per period of the accepted pass.
    pub steps_per_period: usize,
    /// Richardson estimate of the remaining error (the larger of body and optimal coordinates).
    pub error_estimate: f64,
    /// Whether every simulation met its tolerance.
    pub converged: bool,
}

/// The minimum-perturbation coordinates a result was computed in (`"coords"`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CoordsSummary {
    /// Finite-element nodes per axis.
    pub nodes: usize,
    /// The window, one (lo, hi) per shape variable.
    pub domain: Vec<(f64, f64)>,
    /// The shape where β = identity (simulate only; the optimiser's JSON has no key).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub reference: Option<Vec<f64>>,
}

impl CoordsSummary {
    /// Nodes, domain and reference of `coords`.
    pub fn of(coords: &OptimalCoordinates) -> Self {
        Self {
            nodes: coords.nodes(),
            domain: coords.domain().to_vec(),
            reference: Some(coords.reference().to_vec()),
        }
    }

    /// Nodes and domain of `coords` (no reference: the optimiser's form).
    pub fn without_reference(coords: &OptimalCoordinates) -> Self {
        Self {
            reference: None,
            ..Self::of(coords)
        }
    }
}

/// What one gait does in body and minimum-perturbation coordinates (the keys of
/// docs/interfaces.md §3 that depend on the gait only; [`SimulationReport`] adds where and how
/// long it was simulated).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GaitValues {
    /// The system's (or data-defined field's) name.
    pub system: String,
    /// The gait simulated.
    pub gait: Gait,
    /// [`CONVENTION`].
    pub convention: Convention,
    /// Net g(T) from g(0) = e in the base frame.
    pub displacement: [f64; 3],
    /// The same in minimum-perturbation coordinates.
    pub displacement_optimal: [f64; 3],
    /// BVI = ∫ ξ dt in the base frame.
    pub bvi: [f64; 3],
    /// BVI with A_opt.
    pub bvi_optimal: [f64; 3],
    /// Corrected BVI ∬ DA_opt dα over the enclosed region.
    pub cbvi: [f64; 3],
    /// Metric cost ∫ √(α̇ᵀ M α̇) dt.
    pub cost: f64,
    /// `displacement_optimal / cost` per component.
    pub efficiency: Components,
    /// The integration.
    pub integration: Integration,
}

impl GaitValues {
    /// The values of `report` (a simulation of `gait` on the system or field `name`).
    pub fn new(name: impl Into<String>, gait: &Gait, report: &GaitReport) -> Self {
        let (b, o) = (&report.body, &report.optimal);
        Self {
            system: name.into(),
            gait: gait.clone(),
            convention: Convention,
            displacement: xyz(&b.displacement),
            displacement_optimal: xyz(&o.displacement),
            bvi: xyz(&b.bvi),
            bvi_optimal: xyz(&o.bvi),
            cbvi: xyz(&report.cbvi),
            cost: b.cost,
            efficiency: report.efficiency.into(),
            integration: Integration {
                steps_per_period: b.steps_per_period,
                error_estimate: b.error_estimate.max(o.error_estimate),
                converged: b.converged && o.converged,
            },
        }
    }
}

/// The result of `geoswim simulate` for two shape variables (docs/interfaces.md §3): its
/// serialisation is the `--json` object.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimulationReport {
    /// What the gait does.
    #[serde(flatten)]
    pub values: GaitValues,
    /// The optimal coordinates of `displacement_optimal`, `bvi_optimal` and `cbvi`.
    pub coords: CoordsSummary,
    /// Periods simulated.
    pub periods: usize,
    /// A data-defined system's support in words (`--system empirical.npz`), else absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub support: Option<String>,
}

impl SimulationReport {
    /// The report of `report` (from [`crate::analyze_gait`] or [`crate::analyze_gait_with`]),
    /// simulated over `periods` periods in `coords`.
    pub fn new(
        name: impl Into<String>,
        gait: &Gait,
        report: &GaitReport,
        coords: &OptimalCoordinates,
        periods: usize,
    ) -> Self {
        Self {
            values: GaitValues::new(name, gait, report),
            coords: CoordsSummary::of(coords),
            periods,
            support: None,
        }
    }

    /// With a data-defined system's support in words.
    pub fn with_support(mut self, support: impl Into<String>) -> Self {
        self.support = Some(support.into());
        self
    }
}

/// The result of `geoswim simulate` for m ≠ 2 shape variables (docs/interfaces.md §9): every
/// value in the system's base frame, the optimal-coordinate keys `null`, `optimal_note` says
/// why, `efficiency` = `displacement / cost`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodySimulationReport {
    /// The system's name.
    pub system: String,
    /// The gait simulated.
    pub gait: Gait,
    /// [`CONVENTION`].
    pub convention: Convention,
    /// m.
    pub shape_variables: usize,
    /// Net g(T) from g(0) = e in the base frame.
    pub displacement: [f64; 3],
    /// `null`.
    pub displacement_optimal: Null,
    /// BVI = ∫ ξ dt in the base frame.
    pub bvi: [f64; 3],
    /// `null`.
    pub bvi_optimal: Null,
    /// `null`.
    pub cbvi: Null,
    /// Metric cost ∫ √(α̇ᵀ M α̇) dt.
    pub cost: f64,
    /// `displacement / cost` per component (zero for a gait of zero cost).
    pub efficiency: Components,
    /// `"body"`.
    pub efficiency_frame: Frame,
    /// `null`.
    pub optimal: Null,
    /// Why there are no optimal-coordinate values ([`optimal_coordinates_note`]).
    pub optimal_note: String,
    /// The integration.
    pub integration: Integration,
    /// `null`.
    pub coords: Null,
    /// Periods simulated.
    pub periods: usize,
}

impl BodySimulationReport {
    /// The report of the base-frame simulation `body` of `gait` on the system `name` of
    /// `shape_variables` shape variables over `periods` periods.
    pub fn new(
        name: impl Into<String>,
        shape_variables: usize,
        gait: &Gait,
        body: &Simulation,
        periods: usize,
    ) -> Self {
        Self {
            system: name.into(),
            gait: gait.clone(),
            convention: Convention,
            shape_variables,
            displacement: xyz(&body.displacement),
            displacement_optimal: Null,
            bvi: xyz(&body.bvi),
            bvi_optimal: Null,
            cbvi: Null,
            cost: body.cost,
            efficiency: body.efficiency().into(),
            efficiency_frame: Frame::Body,
            optimal: Null,
            optimal_note: optimal_coordinates_note(shape_variables),
            integration: Integration {
                steps_per_period: body.steps_per_period,
                error_estimate: body.error_estimate,
                converged: body.converged,
            },
            coords: Null,
            periods,
        }
    }
}

/// How the optimiser ended (`"convergence"` of docs/interfaces.md §4).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Convergence {
    /// `converged`, `stalled` or `iteration-limit`.
    pub status: OptimizationStatus,
    /// Trust-region steps taken.
    pub iterations: usize,
    /// Surrogate evaluations.
    pub evaluations: usize,
    /// Final projected gradient norm χ.
    pub gradient_norm: f64,
    /// Surrogate J of the seed and after every accepted step.
    pub objective_history: Vec<f64>,
}

/// The soap-bubble surrogate at the optimum (`"surrogate"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SurrogateSummary {
    /// Corrected BVI ∬ DA_opt dα.
    pub cbvi: [f64; 3],
    /// C on the metric's spline.
    pub cost: f64,
    /// J.
    pub objective: f64,
}

/// The result of `geoswim optimize` for two shape variables (docs/interfaces.md §4, §9): its
/// serialisation is the `--json` object (and `optimize.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptimizationReport {
    /// The system's (or data-defined field's) name.
    pub system: String,
    /// What was maximised.
    pub objective: Objective,
    /// Along which component.
    pub direction: Direction,
    /// `displacement`: the metric length allowed; `null` for `efficiency` and unconstrained.
    pub cost_budget: Option<f64>,
    /// The maximum-displacement problem without a cost constraint.
    pub unconstrained: bool,
    /// [`CONVENTION`].
    pub convention: Convention,
    /// The optimal gait (Fourier series).
    pub gait: Gait,
    /// Exact net displacement in optimal coordinates (simulated).
    pub displacement_optimal: [f64; 3],
    /// Exact metric cost.
    pub cost: f64,
    /// `displacement_optimal / cost` per component.
    pub efficiency: Components,
    /// How the optimiser ended.
    pub convergence: Convergence,
    /// The surrogate at the optimum.
    pub surrogate: SurrogateSummary,
    /// The optimal coordinates (nodes, domain).
    pub coords: CoordsSummary,
    /// A data-defined system's support in words (`--system empirical.npz`), else absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub support: Option<String>,
}

impl OptimizationReport {
    /// The report of `result`, optimised in `coords` of the system or field `name`.
    pub fn new(name: impl Into<String>, coords: &OptimalCoordinates, result: &OptimalGait) -> Self {
        Self {
            system: name.into(),
            objective: result.objective,
            direction: result.direction,
            cost_budget: result.cost_budget,
            unconstrained: result.unconstrained,
            convention: Convention,
            gait: result.gait.clone(),
            displacement_optimal: xyz(&result.displacement_optimal),
            cost: result.cost,
            efficiency: result.efficiency.into(),
            convergence: Convergence {
                status: result.status,
                iterations: result.iterations,
                evaluations: result.evaluations,
                gradient_norm: result.gradient_norm,
                objective_history: result.history.clone(),
            },
            surrogate: SurrogateSummary {
                cbvi: xyz(&result.surrogate.displacement),
                cost: result.surrogate.cost,
                objective: result.surrogate.objective,
            },
            coords: CoordsSummary::without_reference(coords),
            support: None,
        }
    }

    /// With a data-defined system's support in words.
    pub fn with_support(mut self, support: impl Into<String>) -> Self {
        self.support = Some(support.into());
        self
    }
}

/// How the base-frame optimiser ended (`"convergence"` for m ≠ 2).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodyConvergence {
    /// `converged`, `stalled` or `iteration-limit`.
    pub status: OptimizationStatus,
    /// Quasi-Newton steps taken.
    pub iterations: usize,
    /// Objective evaluations.
    pub evaluations: usize,
    /// Final ‖∇J‖₂.
    pub gradient_norm: f64,
    /// ‖∇J‖ · W̄ / |J|, the quantity of the convergence test.
    pub relative_gradient: f64,
    /// Whether the amplitude bound holds with equality at the end.
    pub bound_active: bool,
    /// J of the seed and after every step.
    pub objective_history: Vec<f64>,
}

/// The optimiser's fixed-step objective (`"fixed_steps"`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FixedSteps {
    /// Magnus steps per period.
    pub steps: usize,
    /// J on those steps at the optimum.
    pub objective: f64,
}

/// The result of `geoswim optimize` for m ≠ 2 shape variables (docs/interfaces.md §9): the
/// keys of §4 where they apply, every value in the base frame, the optimal-coordinate keys
/// `null` with `optimal_note`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BodyOptimizationReport {
    /// The system's name.
    pub system: String,
    /// What was maximised.
    pub objective: Objective,
    /// Along which component.
    pub direction: Direction,
    /// `displacement`: the metric length allowed; `null` for `efficiency`.
    pub cost_budget: Option<f64>,
    /// Always `false` (the unconstrained problem is refused for m ≠ 2).
    pub unconstrained: bool,
    /// [`CONVENTION`].
    pub convention: Convention,
    /// `"body"`.
    pub frame: Frame,
    /// m.
    pub shape_variables: usize,
    /// The optimal gait (Fourier series in m variables).
    pub gait: Gait,
    /// Exact net displacement in the base frame (simulated).
    pub displacement: [f64; 3],
    /// `null`.
    pub displacement_optimal: Null,
    /// Exact metric cost.
    pub cost: f64,
    /// `displacement / cost` per component.
    pub efficiency: Components,
    /// How the optimiser ended.
    pub convergence: BodyConvergence,
    /// The optimiser's fixed-step objective.
    pub fixed_steps: FixedSteps,
    /// `null`.
    pub surrogate: Null,
    /// `null`.
    pub optimal: Null,
    /// Why there are no optimal-coordinate values.
    pub optimal_note: String,
    /// The box the gait was kept in, one (lo, hi) per shape variable.
    pub domain: Vec<(f64, f64)>,
    /// `null`.
    pub coords: Null,
}

impl BodyOptimizationReport {
    /// The report of `result`, optimised inside `ranges` on the system `name` of
    /// `shape_variables` shape variables.
    pub fn new(
        name: impl Into<String>,
        shape_variables: usize,
        ranges: &[(f64, f64)],
        result: &BodyOptimalGait,
    ) -> Self {
        Self {
            system: name.into(),
            objective: result.objective,
            direction: result.direction,
            cost_budget: result.cost_budget,
            unconstrained: false,
            convention: Convention,
            frame: Frame::Body,
            shape_variables,
            gait: result.gait.clone(),
            displacement: xyz(&result.displacement),
            displacement_optimal: Null,
            cost: result.cost,
            efficiency: result.efficiency.into(),
            convergence: BodyConvergence {
                status: result.status,
                iterations: result.iterations,
                evaluations: result.evaluations,
                gradient_norm: result.gradient_norm,
                relative_gradient: result.relative_gradient,
                bound_active: result.bound_active,
                objective_history: result.history.clone(),
            },
            fixed_steps: FixedSteps {
                steps: result.steps,
                objective: result.objective_fixed_steps,
            },
            surrogate: Null,
            optimal: Null,
            optimal_note: optimal_coordinates_note(shape_variables),
            domain: ranges.to_vec(),
            coords: Null,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Isometry2;

    fn simulation(displacement: Vector3<f64>, cost: f64) -> Simulation {
        Simulation {
            pose: Isometry2::identity(),
            displacement,
            bvi: Vector3::new(0.5, -0.25, 0.125),
            cost,
            steps_per_period: 64,
            error_estimate: 1e-12,
            converged: true,
            trajectory: vec![[0.0; 4]],
        }
    }

    #[test]
    fn body_report_is_the_documented_m_ne_2_json() {
        let gait = Gait::circle([0.0, 0.0], 1.0);
        let body = simulation(Vector3::new(0.3, -0.6, 0.9), 3.0);
        let v = serde_json::to_value(BodySimulationReport::new("four", 3, &gait, &body, 2))
            .expect("json");
        for key in [
            "displacement_optimal",
            "bvi_optimal",
            "cbvi",
            "optimal",
            "coords",
        ] {
            assert!(v[key].is_null(), "{key}: {}", v[key]);
        }
        assert_eq!(v["convention"], CONVENTION);
        assert_eq!(v["efficiency_frame"], "body");
        assert_eq!(v["shape_variables"], 3);
        assert_eq!(v["periods"], 2);
        // displacement / cost, per component, as the object {x, y, theta}
        assert_eq!(v["efficiency"]["x"], 0.3 / 3.0);
        assert_eq!(v["efficiency"]["y"], -0.6 / 3.0);
        assert_eq!(v["efficiency"]["theta"], 0.9 / 3.0);
        assert_eq!(v["displacement"], serde_json::json!([0.3, -0.6, 0.9]));
        assert_eq!(v["integration"]["steps_per_period"], 64);
        assert_eq!(v["gait"]["type"], "circle");
        assert!(v["optimal_note"].as_str().expect("note").contains("has 3"));
        // a gait of zero cost has zero efficiency, not NaN
        let still = simulation(Vector3::zeros(), 0.0);
        let v = serde_json::to_value(BodySimulationReport::new("four", 3, &gait, &still, 1))
            .expect("json");
        assert_eq!(v["efficiency"]["x"], 0.0);
    }

    #[test]
    fn gait_values_take_the_worse_integration_and_the_optimal_efficiency() {
        let gait = Gait::circle([0.0, 0.0], 1.0);
        let mut optimal = simulation(Vector3::new(0.2, 0.0, 0.0), 2.5);
        optimal.error_estimate = 3e-11;
        optimal.converged = false;
        let report = GaitReport {
            body: simulation(Vector3::new(0.1, 0.0, 0.0), 2.0),
            optimal,
            cbvi: Vector3::new(0.19, 0.01, 0.0),
            efficiency: Vector3::new(0.1, 0.0, 0.0),
        };
        let v = serde_json::to_value(GaitValues::new("s", &gait, &report)).expect("json");
        assert_eq!(v["integration"]["error_estimate"], 3e-11);
        assert_eq!(v["integration"]["converged"], false);
        assert_eq!(v["cost"], 2.0); // the body's (the metric path length)
        assert_eq!(
            v["displacement_optimal"],
            serde_json::json!([0.2, 0.0, 0.0])
        );
        assert_eq!(v["efficiency"]["x"], 0.1);
    }

    #[test]
    fn enums_serialise_by_their_names() {
        let names = serde_json::to_value((
            Objective::Displacement,
            Direction::Theta,
            OptimizationStatus::IterationLimit,
            Frame::Body,
            Null,
        ))
        .expect("json");
        assert_eq!(
            names,
            serde_json::json!(["displacement", "theta", "iteration-limit", "body", null])
        );
    }
}
