//! Optimal gaits (docs/physics.md §4; Ramasamy & Hatton's "soap-bubble" optimiser):
//! maximise a gait's efficiency, or its displacement, along x, y or θ over
//! the Fourier coefficients of the gait, in minimum-perturbation coordinates.
//!
//! # Parameters
//!
//! A gait of order K (default 4, as the reference program) is
//! αᵢ(t) = mᵢ + Σₙ₌₁ᴷ aᵢₙ cos 2πnt + bᵢₙ sin 2πnt, i = 1, 2, t ∈ [0, 1).
//! The parameter vector p (length 2(2K+1)) holds, for each shape variable in
//! turn, [mᵢ, aᵢ₁ … aᵢK, bᵢ₁ … bᵢK] (see [`fourier_parameters`] and
//! [`fourier_gait`]). A Fourier series is closed by construction, so closure
//! needs no constraint.
//!
//! # Objective (the surrogate the optimiser works on)
//!
//! * displacement: the corrected BVI D = ∬ DA_opt dα over the enclosed region
//!   (winding-number weighted), evaluated by Green's theorem as
//!   D = ∮ F(α) α̇₂ dt with F(α₁, α₂) = ∫_{lo₁}^{α₁} DA_opt(s, α₂) ds, where
//!   DA_opt is the natural bicubic spline through [`OptimalCoordinates::ccf`]
//!   at the finite-element nodes of the coordinates and F its exact integral —
//!   the same field as [`OptimalCoordinates::corrected_bvi`];
//! * cost: C = ∫₀¹ √(α̇ᵀ M(α) α̇) dt, with M the natural bicubic spline of the
//!   exact power metric at the same nodes;
//! * `efficiency`: J = D_dir / C (scale-free: small gaits move little,
//!   large ones pay more than they gain);
//! * `displacement` with a budget ([`CostBudget::Seed`], the default, or
//!   [`CostBudget::Length`]): J = D_dir subject to a metric-length budget
//!   C ≤ L (the seed's cost, or L) and the domain bound below. The budget is
//!   kept by the linearised constraint ∇Cᵀd ≤ L − C in the step and restored
//!   after it by scaling the harmonics about the mean (f ← f·L/C(f)), so
//!   every iterate is feasible;
//! * `displacement` without a budget ([`CostBudget::Unconstrained`], the
//!   thesis's maximum-displacement gait, Remaley 2018 fig. 2.4): J = D_dir
//!   over simple closed curves inside the domain bound. Over all closed
//!   curves the problem has no answer inside the domain — the
//!   winding-number weighted cBVI of a loop run n times is n times that of
//!   the loop, so the optimiser would fill the amplitude bound with the
//!   highest harmonic — so a trial gait whose path crosses itself is refused
//!   like a step outside the trust region (its polygon of
//!   [`SIMPLE_CHECK_SAMPLES`] points is tested for crossings of
//!   non-adjacent edges), and the seed must be simple. For a simple
//!   counter-clockwise curve D_dir = ∬_inside DA_opt dα, whose first
//!   variation ∮ DA_opt (α̇₂ δα₁ − α̇₁ δα₂) dt (below) vanishes for every
//!   normal displacement only where DA_opt = 0 on the curve: the optimum
//!   follows the zero contour of DA_opt that encloses the largest signed
//!   integral (to the truncation of the curve to K harmonics), unless the
//!   domain bound cuts it.
//!
//! All integrals over t use composite Gauss–Legendre quadrature (`panels`
//! panels × 4 points).
//!
//! # Analytic gradients
//!
//! For a perturbation δα(t) of the gait (for a Fourier parameter, δα is its
//! basis function 1, cos 2πnt or sin 2πnt in the shape variable it belongs to,
//! δα̇ its time derivative):
//!
//! * soap bubble: the first variation of the area integral of DA_opt is
//!   δD = ∮ DA_opt(α) (α̇₂ δα₁ − α̇₁ δα₂) dt
//!   (exact for any closed curve): DA_opt times the outward normal
//!   displacement (α̇₂, −α̇₁)·δα of a counter-clockwise curve, so the CCF
//!   pushes the gait outward where it has the sign of the motion. (The
//!   form (α̇₁ δα₂ − α̇₂ δα₁) has the wrong sign: the tests check this one
//!   against differences of [`OptimalCoordinates::corrected_bvi`].) It comes
//!   from δ∮ F α̇₂ dt = ∮ [(DA_opt δα₁ + ∂F/∂α₂ δα₂) α̇₂ + F δα̇₂] dt by an
//!   integration by parts; the optimiser uses this form before the
//!   integration by parts, which is the exact derivative of the quadrature it
//!   evaluates. Both are reported ([`SurrogateEvaluation`]); they agree to the
//!   quadrature error of the integration by parts (F is a C² spline, so that
//!   error falls only like panels⁻³: ~10⁻⁷ at 64 panels, enough to stall a
//!   tight optimisation, which is why the optimiser does not use it);
//! * metric length: δC = ∫ [α̇ᵀ M δα̇ + ½ α̇ᵀ (Σₖ ∂M/∂αₖ δαₖ) α̇] / √(α̇ᵀ M α̇) dt
//!   (∂M/∂αₖ the exact derivative of the metric's spline): the metric pulls
//!   the gait inward;
//! * efficiency: ∇J = (∇D_dir − J ∇C) / C.
//!
//! # Constraints
//!
//! With cᵢ the centre and Wᵢ the half-width of the domain along αᵢ (times
//! `amplitude_fraction`), the gait stays inside the domain if
//!
//! |mᵢ − cᵢ| + Σₙ √(aᵢₙ² + bᵢₙ²) ≤ Wᵢ, i = 1, 2
//!
//! (the triangle inequality; exact for order 1). This convex bound is imposed
//! exactly, with auxiliary variables uᵢ ≥ |mᵢ − cᵢ| and second-order cones
//! sᵢₙ ≥ ‖(aᵢₙ, bᵢₙ)‖.
//!
//! # Step
//!
//! A trust-region sequential quadratic method on f = −σJ (σ = ±1, below): at
//! p with gradient g = ∇f and a positive definite model Hessian B, clarabel
//! solves
//!
//! min_d gᵀd + ½ dᵀ B d  subject to |dⱼ| ≤ r (box trust region) and the
//! amplitude bound at p + d
//!
//! (in the scaled step d/r, with the objective normalised, so that the
//! solver's tolerances are relative to the step). The step is accepted when
//! ρ = (f(p) − f(p + d)) / (−gᵀd − ½dᵀBd) > 10⁻⁴; r shrinks to ¼‖d‖∞ when
//! ρ < ¼ and doubles (up to W̄) when ρ > ¾ with the step on the boundary.
//!
//! The model ([`HessianModel`]): by default the Hessian H of f by central
//! differences of the analytic gradient (in parallel) — of the Lagrangian
//! f + λ(C − L) with the cost budget, plus a large curvature κ n nᵀ across
//! the budget's level set (n = ∇C/‖∇C‖) — made positive definite by replacing
//! its eigenvalues λᵢ with max(|λᵢ|, 10⁻⁸ max|λ|). This is the choice the
//! evidence demanded: efficiency is invariant under re-timing of a gait (both
//! D and C are geometric), so the objective has a nearly flat valley of
//! re-parametrisations (exactly flat but for the truncation to K harmonics),
//! in which damped BFGS ([`HessianModel::Bfgs`], also available) creeps for
//! hundreds of steps; the difference Hessian converges in tens. At a
//! first-order point the same Hessian is checked for a direction of negative
//! curvature of f (a saddle of J), and the optimiser steps along it when that
//! improves J.
//!
//! # Stopping (a status, never an error)
//!
//! * [`OptimizationStatus::Converged`]: the projected gradient
//!   χ = ‖P_Ω(p + σ∇J) − p‖₂ (P_Ω the Euclidean projection on the amplitude
//!   bound, by the same QP without trust region; χ = ‖∇J‖ when the bound
//!   cannot be reached) satisfies χ · W̄ ≤ `gradient_tolerance` · |J|, W̄ the
//!   mean half-width (unit-free: the relative change of J over a step of the
//!   domain's size; 10⁻⁵ by default, about the level at which the
//!   quadrature stops being invariant under a shift of the start time);
//! * [`OptimizationStatus::Stalled`]: the trust radius fell below
//!   `min_radius` · W̄, or the model can predict no improvement above rounding;
//! * [`OptimizationStatus::IterationLimit`]: `max_iterations` trust-region
//!   steps were taken.
//!
//! # Seed and sense of motion
//!
//! The seed is a caller's gait (converted with [`Gait::to_fourier`] and padded
//! with zero harmonics to order K) or, by default, the counter-clockwise circle
//! of radius W_min/4 around the reference shape of the coordinates (α = 0 in
//! the presets; the domain's centre when that circle would not fit). The
//! optimiser keeps the seed's sense of traversal: σ = sign D_dir(seed) (+1 if
//! it is zero), and it maximises σJ, so the magnitude of the motion grows in
//! the direction the seed already moves. To move the other way, pass the
//! reversed seed or run the result backwards ([`Gait::reversed`]). A seed
//! with a symmetry of the problem keeps it along the way unless the saddle
//! check finds a way out.
//!
//! # Start phase
//!
//! Shifting the start time, α(t) → α(t + t₀), changes neither the path, nor
//! its cost, nor the surrogate; but the exact net displacement of a period
//! that starts at t₀ is g₀ = h(t₀)⁻¹ g h(t₀) (h the pose reached at t₀), so
//! for x and y the split between the two components depends on t₀. Once the
//! optimiser has converged, it picks the t₀ among the exact simulation's
//! trajectory samples that maximises σ·D_dir, shifts the coefficients
//! (aₙ' = aₙ cos 2πnt₀ + bₙ sin 2πnt₀, bₙ' = bₙ cos 2πnt₀ − aₙ sin 2πnt₀) and
//! polishes to convergence again.
//!
//! # Reported values
//!
//! The final gait is simulated exactly in optimal coordinates
//! ([`simulate_with`], tolerance 10⁻⁸ by default): [`OptimalGait`] reports this
//! displacement, the exact cost and efficiency (displacement / cost per
//! component, as [`crate::GaitReport`]) next to the surrogate values the
//! optimiser used. The cBVI approximates the displacement in optimal
//! coordinates to higher order in the gait's size but not exactly (≈ 2 % for
//! the Purcell optimum), so the exact efficiency of the returned gait is close
//! to, not exactly at, its own maximum.

mod surrogate;
#[cfg(test)]
mod tests;
mod trust_region;

pub use surrogate::GaitOptimizer;
use surrogate::*;
pub use trust_region::self_crossing;

use std::f64::consts::PI;
use std::fmt;
use std::str::FromStr;

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};
use nalgebra::{DMatrix, DVector, Vector3};
use rayon::prelude::*;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::{Error, Result};
use crate::gait::Gait;
use crate::observe::{Observer, Silent, Watch};
use crate::optimal::OptimalCoordinates;
use crate::quadrature::GaussLegendre;
use crate::simulate::{Simulation, SimulationSettings, simulate_with};

/// What the optimiser maximises.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Objective {
    /// J = D_dir / C: displacement per unit metric cost.
    Efficiency,
    /// J = D_dir, inside the shape domain.
    Displacement,
}

impl Objective {
    /// The names accepted by [`str::parse`].
    pub const NAMES: [&'static str; 2] = ["efficiency", "displacement"];

    /// The name of the objective (`efficiency` or `displacement`).
    pub fn name(&self) -> &'static str {
        match self {
            Objective::Efficiency => "efficiency",
            Objective::Displacement => "displacement",
        }
    }
}

impl fmt::Display for Objective {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for Objective {
    /// As its [`Objective::name`].
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl TryFrom<&str> for Objective {
    type Error = Error;
    /// [`str::parse`].
    fn try_from(s: &str) -> Result<Self> {
        s.parse()
    }
}

impl FromStr for Objective {
    type Err = Error;
    /// `efficiency` or `displacement`; anything else is
    /// [`Error::InvalidParameter`] for the field `objective`.
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_ascii_lowercase().as_str() {
            "efficiency" => Ok(Objective::Efficiency),
            "displacement" => Ok(Objective::Displacement),
            _ => Err(Error::invalid(
                "objective",
                format!(
                    "unknown objective '{s}' (known: {})",
                    Objective::NAMES.join(", ")
                ),
            )),
        }
    }
}

/// The component of the net displacement (x, y, θ) in optimal coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Forward, along the body frame's x axis.
    X,
    /// Sideways, along y.
    Y,
    /// Rotation θ.
    Theta,
}

impl Direction {
    /// The names accepted by [`str::parse`] (`θ` is accepted for `theta`).
    pub const NAMES: [&'static str; 3] = ["x", "y", "theta"];

    /// Index of the component in (x, y, θ).
    pub fn index(&self) -> usize {
        match self {
            Direction::X => 0,
            Direction::Y => 1,
            Direction::Theta => 2,
        }
    }

    /// The name (`x`, `y` or `theta`).
    pub fn name(&self) -> &'static str {
        Self::NAMES[self.index()]
    }
}

impl fmt::Display for Direction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl Serialize for Direction {
    /// As its [`Direction::name`] (`x`, `y`, `theta`).
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

/// A name accepted by [`str::parse`] (`x`, `y`, `theta` or `θ`); other names are errors
/// naming the field `direction` and the known names.
impl<'de> Deserialize<'de> for Direction {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        let name = String::deserialize(deserializer)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

impl TryFrom<&str> for Direction {
    type Error = Error;
    /// [`str::parse`].
    fn try_from(s: &str) -> Result<Self> {
        s.parse()
    }
}

impl FromStr for Direction {
    type Err = Error;
    /// `x`, `y`, `theta` (or `θ`); anything else is
    /// [`Error::InvalidParameter`] for the field `direction`.
    fn from_str(s: &str) -> Result<Self> {
        match s.trim().to_lowercase().as_str() {
            "x" => Ok(Direction::X),
            "y" => Ok(Direction::Y),
            "theta" | "θ" => Ok(Direction::Theta),
            _ => Err(Error::invalid(
                "direction",
                format!(
                    "unknown direction '{s}' (known: {})",
                    Direction::NAMES.join(", ")
                ),
            )),
        }
    }
}

/// How an optimisation ended. None of these is an error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum OptimizationStatus {
    /// First-order optimal: χ · W̄ ≤ `gradient_tolerance` · |J| (module docs).
    Converged,
    /// No further progress: the trust radius fell below `min_radius` · W̄, or
    /// the predicted improvement is below rounding.
    Stalled,
    /// `max_iterations` trust-region steps were taken.
    IterationLimit,
}

impl OptimizationStatus {
    /// `converged`, `stalled` or `iteration-limit`.
    pub fn name(&self) -> &'static str {
        match self {
            OptimizationStatus::Converged => "converged",
            OptimizationStatus::Stalled => "stalled",
            OptimizationStatus::IterationLimit => "iteration-limit",
        }
    }
}

impl Serialize for OptimizationStatus {
    /// As its [`OptimizationStatus::name`].
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl fmt::Display for OptimizationStatus {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Settings of the gait optimiser.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OptimizeSettings {
    /// Fourier order K per shape variable (≥ 1).
    pub order: usize,
    /// Largest number of trust-region steps.
    pub max_iterations: usize,
    /// Converged when χ · W̄ ≤ `gradient_tolerance` · |J| (χ the projected gradient norm).
    pub gradient_tolerance: f64,
    /// Initial trust radius r₀ (box half-width on every coefficient), as a fraction of W̄.
    pub initial_radius: f64,
    /// Stalled when the trust radius falls below this fraction of W̄.
    pub min_radius: f64,
    /// Gauss–Legendre panels (4 points each) of the t integrals.
    pub panels: usize,
    /// Fraction of the domain's half-width the amplitude bound allows (0 < f ≤ 1).
    pub amplitude_fraction: f64,
    /// The Hessian model of the trust-region step.
    pub hessian: HessianModel,
    /// `displacement` only: the metric length C the gait may use
    /// ([`CostBudget::Seed`] by default), or none (the maximum-displacement
    /// gait over simple closed curves).
    pub cost_budget: CostBudget,
    /// Simulation of the final gait in optimal coordinates.
    pub simulation: SimulationSettings,
}

/// The metric-length constraint of the `displacement` objective (ignored by
/// `efficiency`, which is scale-free).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum CostBudget {
    /// C ≤ C(seed): the seed's metric length.
    #[default]
    Seed,
    /// C ≤ L for the given L > 0.
    Length(f64),
    /// No cost constraint: maximise D_dir over simple closed curves inside
    /// the domain bound (module docs); the optimum follows the zero contour
    /// of DA_opt.
    Unconstrained,
}

impl CostBudget {
    /// `seed`, `none`, or the length as a number.
    pub fn describe(&self) -> String {
        match self {
            CostBudget::Seed => "seed".into(),
            CostBudget::Length(l) => format!("{l}"),
            CostBudget::Unconstrained => "none".into(),
        }
    }
}

/// Points of the polygon on which an unconstrained `displacement` gait is
/// checked for self-crossings.
pub const SIMPLE_CHECK_SAMPLES: usize = 512;

/// The Hessian model of the trust-region quadratic programme.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum HessianModel {
    /// Central differences of the analytic gradient (2 × 2(2K+1) gradient
    /// evaluations per accepted step, in parallel), made positive definite
    /// by replacing each eigenvalue λᵢ with max(|λᵢ|, 10⁻⁸ max|λ|).
    Differences,
    /// Damped (Powell) BFGS updates from the analytic gradient only.
    Bfgs,
}

impl Default for OptimizeSettings {
    /// Order 4, 200 steps, tolerance 10⁻⁶, r₀ = 0.1 W̄, r_min = 10⁻¹⁰ W̄,
    /// 64 panels, the whole domain, final simulation to 10⁻⁸.
    fn default() -> Self {
        Self {
            order: 4,
            max_iterations: 200,
            gradient_tolerance: 1e-5,
            initial_radius: 0.1,
            min_radius: 1e-10,
            panels: 64,
            amplitude_fraction: 1.0,
            hessian: HessianModel::Differences,
            cost_budget: CostBudget::Seed,
            simulation: SimulationSettings {
                tolerance: 1e-8,
                ..SimulationSettings::default()
            },
        }
    }
}

impl OptimizeSettings {
    /// Checks every setting, naming the field.
    pub fn validate(&self) -> Result<()> {
        if !(1..=64).contains(&self.order) {
            return Err(Error::invalid(
                "optimize.order",
                format!("must be between 1 and 64, got {}", self.order),
            ));
        }
        if !(1..=100_000).contains(&self.panels) {
            return Err(Error::invalid(
                "optimize.panels",
                format!("must be between 1 and 100000, got {}", self.panels),
            ));
        }
        let positive = Error::check_positive;
        positive("optimize.gradient_tolerance", self.gradient_tolerance)?;
        positive("optimize.initial_radius", self.initial_radius)?;
        positive("optimize.min_radius", self.min_radius)?;
        if let CostBudget::Length(b) = self.cost_budget {
            positive("optimize.cost_budget", b)?;
        }
        if !(self.amplitude_fraction > 0.0 && self.amplitude_fraction <= 1.0) {
            return Err(Error::invalid(
                "optimize.amplitude_fraction",
                format!("must be in (0, 1], got {}", self.amplitude_fraction),
            ));
        }
        Ok(())
    }
}

/// The surrogate objective and its analytic gradients at one gait.
#[derive(Debug, Clone)]
pub struct SurrogateEvaluation {
    /// J (efficiency D_dir / C, or displacement D_dir), with its sign.
    pub objective: f64,
    /// D: the corrected BVI ∬ DA_opt dα, all three components (x, y, θ).
    pub displacement: Vector3<f64>,
    /// C = ∫ √(α̇ᵀ M α̇) dt on the metric's spline.
    pub cost: f64,
    /// ∂J/∂p (layout of [`fourier_parameters`]).
    pub gradient: Vec<f64>,
    /// ∂D_dir/∂p, the exact derivative of the quadrature of ∮ F α̇₂ dt:
    /// ∮ [(DA_opt δα₁ + ∂F/∂α₂ δα₂) α̇₂ + F δα̇₂] dt (∂F/∂α₁ = DA_opt).
    pub displacement_gradient: Vec<f64>,
    /// ∂D_dir/∂p by the soap-bubble variation ∮ DA_opt (α̇₂ δα₁ − α̇₁ δα₂) dt
    /// (the same variation after an integration by parts, so equal to
    /// `displacement_gradient` up to the quadrature error of that step).
    pub soap_bubble_gradient: Vec<f64>,
    /// ∂C/∂p = ∫ (α̇ᵀ M δα̇ + ½ α̇ᵀ (Σₖ ∂M/∂αₖ δαₖ) α̇) / √(α̇ᵀ M α̇) dt.
    pub cost_gradient: Vec<f64>,
}

/// An optimised gait with the optimiser's record.
#[derive(Debug, Clone)]
pub struct OptimalGait {
    /// The gait, a [`Gait::Fourier`] of the optimiser's order.
    pub gait: Gait,
    /// What was maximised.
    pub objective: Objective,
    /// Along which component.
    pub direction: Direction,
    /// σ = ±1: the optimiser maximised σJ (the seed's sense of motion).
    pub sense: f64,
    /// `displacement`: the metric length the gait was allowed (the seed's by
    /// default); `None` for `efficiency` and for [`CostBudget::Unconstrained`].
    pub cost_budget: Option<f64>,
    /// Whether this was the unconstrained maximum-displacement problem
    /// ([`CostBudget::Unconstrained`]).
    pub unconstrained: bool,
    /// How it ended.
    pub status: OptimizationStatus,
    /// Trust-region steps taken (accepted or not).
    pub iterations: usize,
    /// Evaluations of the surrogate objective and gradient.
    pub evaluations: usize,
    /// Final projected gradient norm χ = ‖P_Ω(p + σ∇J) − p‖₂ (units of J per unit of α).
    pub gradient_norm: f64,
    /// Surrogate J of the seed and after every accepted step (σJ is
    /// non-decreasing, but for the start-phase shift, which changes J only by
    /// the quadrature's error).
    pub history: Vec<f64>,
    /// The surrogate at the final gait (J, cBVI, cost and gradients).
    pub surrogate: SurrogateEvaluation,
    /// Net displacement (x, y, θ) in optimal coordinates, exact (simulated).
    pub displacement_optimal: Vector3<f64>,
    /// Exact metric cost ∫ √(α̇ᵀ M α̇) dt.
    pub cost: f64,
    /// `displacement_optimal / cost`, per component.
    pub efficiency: Vector3<f64>,
    /// The exact simulation in optimal coordinates.
    pub simulation: Simulation,
}

impl OptimalGait {
    /// The exact objective: `efficiency[dir]` or `displacement_optimal[dir]`.
    pub fn objective_value(&self) -> f64 {
        let d = self.direction.index();
        match self.objective {
            Objective::Efficiency => self.efficiency[d],
            Objective::Displacement => self.displacement_optimal[d],
        }
    }
}

/// Number of parameters of an order-K gait in two shape variables: 2(2K + 1).
pub fn parameter_count(order: usize) -> usize {
    2 * (2 * order + 1)
}

/// The parameter vector p of `gait` at Fourier order `order`: per shape
/// variable i, [mᵢ, aᵢ₁ … aᵢK, bᵢ₁ … bᵢK], missing harmonics zero. A gait of
/// higher order than `order`, or not in two shape variables, is an error for
/// the field `gait`.
pub fn fourier_parameters(gait: &Gait, order: usize) -> Result<Vec<f64>> {
    gait.validate()?;
    let Gait::Fourier { mean, cos, sin } = gait.to_fourier() else {
        return Err(Error::invalid("gait", "cannot convert to a Fourier series"));
    };
    if mean.len() != 2 {
        return Err(Error::invalid(
            "gait",
            format!(
                "the optimiser needs 2 shape variables, the gait has {}",
                mean.len()
            ),
        ));
    }
    let block = 2 * order + 1;
    let mut p = vec![0.0; 2 * block];
    for i in 0..2 {
        let given = cos[i].len().max(sin[i].len());
        // trailing zero harmonics do not count
        let used = (0..given)
            .rev()
            .find(|&n| {
                cos[i].get(n).copied().unwrap_or(0.0) != 0.0
                    || sin[i].get(n).copied().unwrap_or(0.0) != 0.0
            })
            .map_or(0, |n| n + 1);
        if used > order {
            return Err(Error::invalid(
                "gait",
                format!(
                    "has harmonics up to order {used} in shape variable {}, more than the optimiser's order {order}",
                    i + 1
                ),
            ));
        }
        p[i * block] = mean[i];
        for n in 0..used {
            p[i * block + 1 + n] = cos[i].get(n).copied().unwrap_or(0.0);
            p[i * block + 1 + order + n] = sin[i].get(n).copied().unwrap_or(0.0);
        }
    }
    Ok(p)
}

/// The [`Gait::Fourier`] of a parameter vector (inverse of [`fourier_parameters`]).
pub fn fourier_gait(params: &[f64], order: usize) -> Result<Gait> {
    if params.len() != parameter_count(order) {
        return Err(Error::invalid(
            "parameters",
            format!(
                "order {order} needs {} parameters, got {}",
                parameter_count(order),
                params.len()
            ),
        ));
    }
    let block = 2 * order + 1;
    let mean = (0..2).map(|i| params[i * block]).collect();
    let cos = (0..2)
        .map(|i| params[i * block + 1..i * block + 1 + order].to_vec())
        .collect();
    let sin = (0..2)
        .map(|i| params[i * block + 1 + order..(i + 1) * block].to_vec())
        .collect();
    Ok(Gait::Fourier { mean, cos, sin })
}
/// Optimises a gait: builds a [`GaitOptimizer`] for `coords` and runs it from `seed` (default
/// circle when `None`). `objective` and `direction` are the enums ([`Objective`],
/// [`Direction`]); a caller at an edge that still holds their text (`"efficiency"`, `"x"`)
/// may pass it, parsed once here: other names are [`Error::InvalidParameter`] for the fields
/// `objective` and `direction`.
pub fn optimize_gait<O, D>(
    coords: &OptimalCoordinates,
    objective: O,
    direction: D,
    seed: Option<&Gait>,
    settings: &OptimizeSettings,
) -> Result<OptimalGait>
where
    O: TryInto<Objective>,
    Error: From<O::Error>,
    D: TryInto<Direction>,
    Error: From<D::Error>,
{
    let objective: Objective = objective.try_into()?;
    let direction: Direction = direction.try_into()?;
    GaitOptimizer::new(coords, objective, direction, settings)?.run(seed)
}
