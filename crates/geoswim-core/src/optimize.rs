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

// ---------------------------------------------------------------------------
// Bicubic fields with exact derivatives and exact integrals along α₁
// ---------------------------------------------------------------------------

/// A uniform knot axis x₀ + k h, k < n, with the linear map values → natural
/// second derivatives (`second[k * n + j]` = ∂m_k/∂v_j).
#[derive(Debug, Clone)]
struct Axis {
    x0: f64,
    h: f64,
    n: usize,
    second: Vec<f64>,
}

impl Axis {
    fn new(x0: f64, h: f64, n: usize) -> Self {
        let mut second = vec![0.0; n * n];
        for j in 0..n {
            let mut e = vec![0.0; n];
            e[j] = 1.0;
            let m = crate::spline::natural_second_derivatives(&e, h);
            for k in 0..n {
                second[k * n + j] = m[k];
            }
        }
        Self { x0, h, n, second }
    }

    /// Cell index k and the local coordinates (ta, tb) = ((x_{k+1} − x)/h, (x − x_k)/h);
    /// outside the knots the end cell is continued.
    fn locate(&self, x: f64) -> (usize, f64, f64) {
        let s = (x - self.x0) / self.h;
        let k = (s.floor().max(0.0) as usize).min(self.n - 2);
        let tb = s - k as f64;
        (k, 1.0 - tb, tb)
    }

    /// Weights of value and slope of the natural spline at y on the knot values.
    fn weights(&self, y: f64, value: &mut [f64], slope: &mut [f64]) {
        let (k, ta, tb) = self.locate(y);
        let (h, n) = (self.h, self.n);
        let (ca, cb) = (
            (ta * ta * ta - ta) * h * h / 6.0,
            (tb * tb * tb - tb) * h * h / 6.0,
        );
        let (da, db) = (
            (1.0 - 3.0 * ta * ta) * h / 6.0,
            (3.0 * tb * tb - 1.0) * h / 6.0,
        );
        let (ra, rb) = (
            &self.second[k * n..(k + 1) * n],
            &self.second[(k + 1) * n..(k + 2) * n],
        );
        for j in 0..n {
            value[j] = ca * ra[j] + cb * rb[j];
            slope[j] = da * ra[j] + db * rb[j];
        }
        value[k] += ta;
        value[k + 1] += tb;
        slope[k] -= 1.0 / h;
        slope[k + 1] += 1.0 / h;
    }
}

/// One column (fixed α₂ = y_j) of a field: the natural spline along α₁.
#[derive(Debug, Clone)]
struct Column {
    values: Vec<f64>,
    second: Vec<f64>,
    /// ∫_{x₀}^{x_k} of the spline.
    cumulative: Vec<f64>,
}

/// Value, ∂/∂α₁, ∂/∂α₂ and ∫_{lo₁}^{α₁} (· ) dα₁ of a tensor-product natural
/// bicubic spline — the same interpolant as [`crate::spline::Spline2`].
#[derive(Debug, Clone, Copy, Default)]
struct FieldSample {
    value: f64,
    dx: f64,
    dy: f64,
    integral: f64,
    integral_dy: f64,
}

/// DA_opt (x, y, θ) and M (11, 12, 22) as bicubic splines on the finite-element nodes.
#[derive(Debug, Clone)]
struct Fields {
    ax: Axis,
    ay: Axis,
    /// fields[f][j]: column j of field f (0..3 DA, 3..6 M₁₁, M₁₂, M₂₂).
    fields: Vec<Vec<Column>>,
}

const N_FIELDS: usize = 6;

impl Fields {
    fn build(coords: &OptimalCoordinates) -> Result<Self> {
        let n = coords.nodes();
        let dom = coords.domain();
        let h = [
            (dom[0].1 - dom[0].0) / (n - 1) as f64,
            (dom[1].1 - dom[1].0) / (n - 1) as f64,
        ];
        let samples: Vec<Result<[f64; N_FIELDS]>> = (0..n * n)
            .into_par_iter()
            .map(|k| {
                let alpha = [
                    dom[0].0 + (k / n) as f64 * h[0],
                    dom[1].0 + (k % n) as f64 * h[1],
                ];
                let da = coords.ccf(&alpha)?;
                let m = coords.field().metric(&alpha)?;
                Ok([
                    da[0],
                    da[1],
                    da[2],
                    m[(0, 0)],
                    0.5 * (m[(0, 1)] + m[(1, 0)]),
                    m[(1, 1)],
                ])
            })
            .collect();
        let mut values = vec![vec![0.0; n * n]; N_FIELDS];
        for (k, s) in samples.into_iter().enumerate() {
            let s = s?;
            for f in 0..N_FIELDS {
                values[f][k] = s[f];
            }
        }
        let ax = Axis::new(dom[0].0, h[0], n);
        let ay = Axis::new(dom[1].0, h[1], n);
        let fields = values
            .iter()
            .map(|v| {
                (0..n)
                    .map(|j| {
                        let col: Vec<f64> = (0..n).map(|i| v[i * n + j]).collect();
                        let second = crate::spline::natural_second_derivatives(&col, h[0]);
                        let mut cumulative = vec![0.0; n];
                        for k in 0..n - 1 {
                            cumulative[k + 1] = cumulative[k] + 0.5 * h[0] * (col[k] + col[k + 1])
                                - h[0].powi(3) / 24.0 * (second[k] + second[k + 1]);
                        }
                        Column {
                            values: col,
                            second,
                            cumulative,
                        }
                    })
                    .collect()
            })
            .collect();
        Ok(Self { ax, ay, fields })
    }

    fn eval(&self, x: f64, y: f64, scratch: &mut Scratch, out: &mut [FieldSample; N_FIELDS]) {
        let ny = self.ay.n;
        self.ay.weights(y, &mut scratch.wv, &mut scratch.wd);
        let (k, ta, tb) = self.ax.locate(x);
        let h = self.ax.h;
        let h2 = h * h / 6.0;
        let (ca, cb) = ((ta * ta * ta - ta) * h2, (tb * tb * tb - tb) * h2);
        let (da, db) = (
            (1.0 - 3.0 * ta * ta) * h / 6.0,
            (3.0 * tb * tb - 1.0) * h / 6.0,
        );
        // ∫₀^{tb} of the cubic's basis functions, times h
        let ia = h * (tb - 0.5 * tb * tb);
        let ib = h * 0.5 * tb * tb;
        let ica = h * h2 * ((1.0 - ta.powi(4)) / 4.0 - tb + 0.5 * tb * tb);
        let icb = h * h2 * (tb.powi(4) / 4.0 - 0.5 * tb * tb);
        for (f, cols) in self.fields.iter().enumerate() {
            let mut s = FieldSample::default();
            for j in 0..ny {
                let c = &cols[j];
                let (v0, v1, m0, m1) = (c.values[k], c.values[k + 1], c.second[k], c.second[k + 1]);
                let value = ta * v0 + tb * v1 + ca * m0 + cb * m1;
                let slope = (v1 - v0) / h + da * m0 + db * m1;
                let integral = c.cumulative[k] + ia * v0 + ib * v1 + ica * m0 + icb * m1;
                let (wv, wd) = (scratch.wv[j], scratch.wd[j]);
                s.value += wv * value;
                s.dx += wv * slope;
                s.dy += wd * value;
                s.integral += wv * integral;
                s.integral_dy += wd * integral;
            }
            out[f] = s;
        }
    }
}

struct Scratch {
    wv: Vec<f64>,
    wd: Vec<f64>,
}

// ---------------------------------------------------------------------------
// The optimiser
// ---------------------------------------------------------------------------

/// The gait optimiser for one set of optimal coordinates, objective and
/// direction: it holds the sampled fields (DA_opt and M at the nodes, computed
/// once in parallel) and evaluates the surrogate objective with its analytic
/// gradient (module docs).
#[derive(Debug, Clone)]
pub struct GaitOptimizer<'a> {
    coords: &'a OptimalCoordinates,
    objective: Objective,
    direction: Direction,
    settings: OptimizeSettings,
    fields: Fields,
    /// Quadrature nodes t_q and weights w_q on [0, 1).
    nodes: Vec<f64>,
    weights: Vec<f64>,
    /// cos 2πnt_q, sin 2πnt_q for n = 1..K: `[q * K + n − 1]`.
    cos: Vec<f64>,
    sin: Vec<f64>,
    /// Domain centre cᵢ and allowed half-width Wᵢ.
    center: [f64; 2],
    half_width: [f64; 2],
    /// The domain itself.
    domain: [(f64, f64); 2],
}

/// Value and gradient of f = −σJ at p, with the evaluation.
struct Point {
    params: Vec<f64>,
    eval: SurrogateEvaluation,
}

impl<'a> GaitOptimizer<'a> {
    /// Samples DA_opt ([`OptimalCoordinates::ccf`]) and the exact metric at
    /// the coordinates' finite-element nodes (in parallel) and prepares the
    /// quadrature.
    pub fn new(
        coords: &'a OptimalCoordinates,
        objective: Objective,
        direction: Direction,
        settings: &OptimizeSettings,
    ) -> Result<Self> {
        settings.validate()?;
        let fields = Fields::build(coords)?;
        let gauss = GaussLegendre::new(4);
        let p = settings.panels;
        let k_max = settings.order;
        let mut nodes = Vec::with_capacity(4 * p);
        let mut weights = Vec::with_capacity(4 * p);
        for panel in 0..p {
            for (x, w) in gauss.nodes.iter().zip(&gauss.weights) {
                nodes.push((panel as f64 + x) / p as f64);
                weights.push(w / p as f64);
            }
        }
        let mut cos = Vec::with_capacity(nodes.len() * k_max);
        let mut sin = Vec::with_capacity(nodes.len() * k_max);
        for &t in &nodes {
            for n in 1..=k_max {
                let (s, c) = (2.0 * PI * n as f64 * t).sin_cos();
                cos.push(c);
                sin.push(s);
            }
        }
        let domain = coords.domain();
        let center = [0, 1].map(|d| 0.5 * (domain[d].0 + domain[d].1));
        let half_width =
            [0, 1].map(|d| 0.5 * (domain[d].1 - domain[d].0) * settings.amplitude_fraction);
        Ok(Self {
            coords,
            objective,
            direction,
            settings: *settings,
            fields,
            nodes,
            weights,
            cos,
            sin,
            center,
            half_width,
            domain,
        })
    }

    /// The optimiser's settings.
    pub fn settings(&self) -> &OptimizeSettings {
        &self.settings
    }

    /// The amplitude bound of p per shape variable: |mᵢ − cᵢ| + Σₙ √(aᵢₙ² + bᵢₙ²).
    pub fn amplitude(&self, params: &[f64]) -> [f64; 2] {
        let k = self.settings.order;
        let block = 2 * k + 1;
        [0, 1].map(|i| {
            let b = &params[i * block..(i + 1) * block];
            (b[0] - self.center[i]).abs()
                + (0..k).map(|n| b[1 + n].hypot(b[1 + k + n])).sum::<f64>()
        })
    }

    /// The bound the amplitude must keep, Wᵢ = `amplitude_fraction` × half-width of the domain.
    pub fn amplitude_limit(&self) -> [f64; 2] {
        self.half_width
    }

    fn scale(&self) -> f64 {
        0.5 * (self.half_width[0] + self.half_width[1])
    }

    /// The surrogate objective J, cBVI D, cost C and their gradients at a gait
    /// of order ≤ K (gradients with respect to the order-K parameters).
    pub fn evaluate(&self, gait: &Gait) -> Result<SurrogateEvaluation> {
        let p = fourier_parameters(gait, self.settings.order)?;
        self.evaluate_parameters(&p)
    }

    /// As [`GaitOptimizer::evaluate`], at a parameter vector (layout of
    /// [`fourier_parameters`]). Every quadrature point must lie in the domain.
    pub fn evaluate_parameters(&self, params: &[f64]) -> Result<SurrogateEvaluation> {
        self.evaluate_inner(params, true)
    }

    /// The surrogate at p; `check` refuses quadrature points outside the
    /// domain (the difference Hessian steps just outside at the bound, where
    /// the splines' end cubics continue smoothly).
    fn evaluate_inner(&self, params: &[f64], check: bool) -> Result<SurrogateEvaluation> {
        let k_max = self.settings.order;
        let np = parameter_count(k_max);
        if params.len() != np {
            return Err(Error::invalid(
                "parameters",
                format!("order {k_max} needs {np} parameters, got {}", params.len()),
            ));
        }
        if params.iter().any(|v| !v.is_finite()) {
            return Err(Error::invalid("parameters", "values must be finite"));
        }
        let block = 2 * k_max + 1;
        let dir = self.direction.index();
        let mut scratch = Scratch {
            wv: vec![0.0; self.fields.ay.n],
            wd: vec![0.0; self.fields.ay.n],
        };
        let mut samples = [FieldSample::default(); N_FIELDS];
        let mut disp = Vector3::zeros();
        let mut cost = 0.0;
        let mut g_d = vec![0.0; np];
        let mut g_sb = vec![0.0; np];
        let mut g_c = vec![0.0; np];
        let slack = [0, 1].map(|d| 1e-9 * (self.domain[d].1 - self.domain[d].0));
        for (q, (&t, &w)) in self.nodes.iter().zip(&self.weights).enumerate() {
            let cq = &self.cos[q * k_max..(q + 1) * k_max];
            let sq = &self.sin[q * k_max..(q + 1) * k_max];
            let mut alpha = [0.0; 2];
            let mut rate = [0.0; 2];
            for i in 0..2 {
                let b = &params[i * block..(i + 1) * block];
                alpha[i] = b[0];
                for n in 0..k_max {
                    let om = 2.0 * PI * (n + 1) as f64;
                    let (a, bb) = (b[1 + n], b[1 + k_max + n]);
                    alpha[i] += a * cq[n] + bb * sq[n];
                    rate[i] += om * (bb * cq[n] - a * sq[n]);
                }
                if check
                    && (alpha[i] < self.domain[i].0 - slack[i]
                        || alpha[i] > self.domain[i].1 + slack[i])
                {
                    return Err(Error::AlongGait {
                        t,
                        source: Box::new(Error::OutsideDomain {
                            shape: alpha.to_vec(),
                            domain: self.domain.to_vec(),
                        }),
                    });
                }
            }
            self.fields
                .eval(alpha[0], alpha[1], &mut scratch, &mut samples);
            // D = ∮ F α̇₂ dt
            for c in 0..3 {
                disp[c] += w * samples[c].integral * rate[1];
            }
            let f = samples[dir];
            // exact variation of the quadrature: (∂₁F δα₁ + ∂₂F δα₂) α̇₂ + F δα̇₂, ∂₁F = DA
            let coef_d = [w * f.value * rate[1], w * f.integral_dy * rate[1]];
            let coef_ddot = [0.0, w * f.integral];
            // soap bubble: DA (α̇₂ δα₁ − α̇₁ δα₂)
            let coef_sb = [w * f.value * rate[1], -w * f.value * rate[0]];
            // metric length: [α̇ᵀM δα̇ + ½ α̇ᵀ ∂M[δα] α̇] / √(α̇ᵀMα̇)
            let (m11, m12, m22) = (samples[3], samples[4], samples[5]);
            let mr = [
                m11.value * rate[0] + m12.value * rate[1],
                m12.value * rate[0] + m22.value * rate[1],
            ];
            let power = rate[0] * mr[0] + rate[1] * mr[1];
            let speed = power.max(0.0).sqrt();
            cost += w * speed;
            let (mut coef_c, mut coef_cdot) = ([0.0; 2], [0.0; 2]);
            if speed > 0.0 {
                let half_quad = |d11: f64, d12: f64, d22: f64| {
                    0.5 * (rate[0] * rate[0] * d11
                        + 2.0 * rate[0] * rate[1] * d12
                        + rate[1] * rate[1] * d22)
                };
                coef_c = [
                    w * half_quad(m11.dx, m12.dx, m22.dx) / speed,
                    w * half_quad(m11.dy, m12.dy, m22.dy) / speed,
                ];
                coef_cdot = [w * mr[0] / speed, w * mr[1] / speed];
            }
            for i in 0..2 {
                let o = i * block;
                g_d[o] += coef_d[i];
                g_sb[o] += coef_sb[i];
                g_c[o] += coef_c[i];
                for n in 0..k_max {
                    let om = 2.0 * PI * (n + 1) as f64;
                    // cos basis: δα = cos, δα̇ = −ω sin; sin basis: δα = sin, δα̇ = ω cos
                    let (ic, is) = (o + 1 + n, o + 1 + k_max + n);
                    g_d[ic] += coef_d[i] * cq[n] - coef_ddot[i] * om * sq[n];
                    g_d[is] += coef_d[i] * sq[n] + coef_ddot[i] * om * cq[n];
                    g_sb[ic] += coef_sb[i] * cq[n];
                    g_sb[is] += coef_sb[i] * sq[n];
                    g_c[ic] += coef_c[i] * cq[n] - coef_cdot[i] * om * sq[n];
                    g_c[is] += coef_c[i] * sq[n] + coef_cdot[i] * om * cq[n];
                }
            }
        }
        let (objective, gradient) = match self.objective {
            Objective::Displacement => (disp[dir], g_d.clone()),
            Objective::Efficiency => {
                if cost <= 0.0 {
                    return Err(Error::invalid(
                        "gait",
                        "the gait does not move (zero metric cost): efficiency is undefined",
                    ));
                }
                let j = disp[dir] / cost;
                let g = g_d
                    .iter()
                    .zip(&g_c)
                    .map(|(d, c)| (d - j * c) / cost)
                    .collect();
                (j, g)
            }
        };
        Ok(SurrogateEvaluation {
            objective,
            displacement: disp,
            cost,
            gradient,
            displacement_gradient: g_d,
            soap_bubble_gradient: g_sb,
            cost_gradient: g_c,
        })
    }

    /// The Hessians of J and C by central differences of their analytic
    /// gradients, H[:, j] = (∇(p + h eⱼ) − ∇(p − h eⱼ)) / 2h, h = 10⁻⁴ W̄,
    /// columns in parallel, symmetrised.
    fn hessian(&self, params: &[f64]) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
        let np = params.len();
        let h = 1e-4 * self.scale();
        type Column = (Vec<f64>, Vec<f64>);
        let cols: Vec<Result<Column>> = (0..np)
            .into_par_iter()
            .map(|j| {
                let mut p = params.to_vec();
                p[j] = params[j] + h;
                let plus = self.evaluate_inner(&p, false)?;
                p[j] = params[j] - h;
                let minus = self.evaluate_inner(&p, false)?;
                let diff = |a: &[f64], b: &[f64]| -> Vec<f64> {
                    a.iter().zip(b).map(|(x, y)| (x - y) / (2.0 * h)).collect()
                };
                Ok((
                    diff(&plus.gradient, &minus.gradient),
                    diff(&plus.cost_gradient, &minus.cost_gradient),
                ))
            })
            .collect();
        let mut hj = DMatrix::zeros(np, np);
        let mut hc = DMatrix::zeros(np, np);
        for (j, c) in cols.into_iter().enumerate() {
            let (cj, cc) = c?;
            for i in 0..np {
                hj[(i, j)] = cj[i];
                hc[(i, j)] = cc[i];
            }
        }
        Ok(((&hj + hj.transpose()) * 0.5, (&hc + hc.transpose()) * 0.5))
    }

    /// The default seed: the counter-clockwise circle of radius W_min/4 around
    /// the coordinates' reference shape, or around the domain's centre when that
    /// circle would break the amplitude bound.
    pub fn default_seed(&self) -> Gait {
        let radius = 0.25 * self.half_width[0].min(self.half_width[1]);
        let reference = self.coords.reference();
        let fits =
            (0..2).all(|i| (reference[i] - self.center[i]).abs() + radius <= self.half_width[i]);
        let center = if fits { reference } else { self.center };
        Gait::circle(center, radius)
    }

    /// Checks a seed: order ≤ K, inside the domain, within the amplitude bound.
    fn seed_parameters(&self, seed: &Gait) -> Result<Vec<f64>> {
        let p = fourier_parameters(seed, self.settings.order).map_err(|e| match e {
            Error::InvalidParameter { message, .. } => Error::invalid("seed", message),
            other => other,
        })?;
        let samples = 1024;
        for s in 0..samples {
            let t = s as f64 / samples as f64;
            let (alpha, _) = seed.sample(t);
            for d in 0..2 {
                if alpha[d] < self.domain[d].0 || alpha[d] > self.domain[d].1 {
                    return Err(Error::invalid(
                        "seed",
                        format!(
                            "the seed leaves the domain {:?} of the optimal coordinates at t = {t:.4} (shape {alpha:?})",
                            self.domain
                        ),
                    ));
                }
            }
        }
        let amp = self.amplitude(&p);
        for i in 0..2 {
            if amp[i] > self.half_width[i] * (1.0 + 1e-12) {
                return Err(Error::invalid(
                    "seed",
                    format!(
                        "amplitude bound |m − c| + Σ √(a² + b²) = {:.6} of shape variable {} exceeds \
                         the allowed half-width {:.6} (domain {:?}, amplitude_fraction {})",
                        amp[i],
                        i + 1,
                        self.half_width[i],
                        self.domain,
                        self.settings.amplitude_fraction
                    ),
                ));
            }
        }
        Ok(p)
    }

    /// Runs the optimisation from `seed` (default: [`GaitOptimizer::default_seed`]).
    /// Not converging is a status of the result, not an error; a seed that
    /// leaves the domain or the amplitude bound is an error for the field `seed`.
    pub fn run(&self, seed: Option<&Gait>) -> Result<OptimalGait> {
        let seed = seed.cloned().unwrap_or_else(|| self.default_seed());
        let p0 = self.seed_parameters(&seed)?;
        let first = self.evaluate_parameters(&p0)?;
        let budget = match (self.objective, self.settings.cost_budget) {
            (Objective::Displacement, CostBudget::Seed) => Some(first.cost),
            (Objective::Displacement, CostBudget::Length(l)) => Some(l),
            (Objective::Displacement, CostBudget::Unconstrained) | (Objective::Efficiency, _) => {
                None
            }
        };
        if self.simple_only()
            && let Some((a, b)) = self_crossing(&seed, SIMPLE_CHECK_SAMPLES)
        {
            return Err(Error::invalid(
                "seed",
                format!(
                    "the unconstrained displacement objective needs a simple closed seed; \
                     the seed's path crosses itself between t = {a:.4} and t = {b:.4}"
                ),
            ));
        }
        let Point {
            params: p0,
            eval: first,
        } = self.feasible(p0, budget)?;
        let sigma = if first.displacement[self.direction.index()] < 0.0 {
            -1.0
        } else {
            1.0
        };
        let np = p0.len();
        let scale = self.scale();
        let tol = self.settings.gradient_tolerance;
        let r_min = self.settings.min_radius * scale;
        let r_max = scale;
        let mut radius = self.settings.initial_radius * scale;
        let mut current = Point {
            params: p0,
            eval: first,
        };
        let mut evaluations = 1;
        let mut history = vec![current.eval.objective];
        // the model Hessian of f = −σJ; `fresh`: it belongs to the current point
        let mut model: Option<DMatrix<f64>> = None;
        let mut fresh = false;
        let mut first_update = true;
        let mut status = OptimizationStatus::IterationLimit;
        let mut iterations = 0;
        let mut phased = false;
        let mut chi;
        loop {
            let g = DVector::from_iterator(np, current.eval.gradient.iter().map(|v| -sigma * v));
            chi = self.criticality(&current, &g, budget);
            let j_abs = current.eval.objective.abs().max(f64::MIN_POSITIVE);
            if chi * scale <= tol * j_abs {
                // second order: leave a saddle along its direction of negative curvature
                if self.settings.hessian == HessianModel::Differences
                    && let Some(better) = self.escape_saddle(&current, sigma, radius, budget)?
                {
                    evaluations += 2 * np + 2;
                    current = better;
                    history.push(current.eval.objective);
                    fresh = false;
                    continue;
                }
                // once: the start phase that maximises the exact displacement, then polish
                if !phased {
                    phased = true;
                    if let Some(p) = self.best_phase(&current.params, sigma)? {
                        current = Point {
                            eval: self.evaluate_parameters(&p)?,
                            params: p,
                        };
                        history.push(current.eval.objective);
                        evaluations += 1;
                        fresh = false;
                        continue;
                    }
                }
                status = OptimizationStatus::Converged;
                break;
            }
            if iterations >= self.settings.max_iterations {
                break;
            }
            if radius < r_min {
                status = OptimizationStatus::Stalled;
                break;
            }
            iterations += 1;
            let b = match self.settings.hessian {
                HessianModel::Differences => {
                    if !fresh {
                        let h = self.lagrangian_hessian(&current, sigma, budget)?;
                        evaluations += 2 * np;
                        model = Some(convexify(h));
                        fresh = true;
                    }
                    model.clone()
                }
                HessianModel::Bfgs => Some(
                    model
                        .get_or_insert_with(|| {
                            DMatrix::identity(np, np) * (g.norm() / radius).max(1e-300)
                        })
                        .clone(),
                ),
            }
            .ok_or_else(|| Error::invalid("optimize", "no Hessian model"))?;
            let row = self.cost_row(&current, budget);
            let Some(step) = self.solve_step(&current.params, &g, &b, Some(radius), row) else {
                radius *= 0.25;
                continue;
            };
            let trial_params = self.restore_bound(
                current
                    .params
                    .iter()
                    .zip(&step)
                    .map(|(p, d)| p + d)
                    .collect(),
            );
            let d = DVector::from_iterator(
                np,
                trial_params.iter().zip(&current.params).map(|(a, b)| a - b),
            );
            let step_inf = d.amax();
            let predicted = -(g.dot(&d) + 0.5 * d.dot(&(&b * &d)));
            let f_now = -sigma * current.eval.objective;
            if predicted.is_nan() || predicted <= 1e-15 * f_now.abs().max(f64::MIN_POSITIVE) {
                if step_inf < 0.5 * radius {
                    // the model's optimum lies inside the region and predicts nothing
                    status = OptimizationStatus::Stalled;
                    break;
                }
                radius = 0.25 * step_inf.max(radius * 0.25);
                continue;
            }
            let Ok(Point {
                params: trial_params,
                eval: trial,
            }) = self.feasible(trial_params, budget)
            else {
                radius = 0.25 * step_inf;
                continue;
            };
            evaluations += 1;
            let f_trial = -sigma * trial.objective;
            let rho = (f_now - f_trial) / predicted;
            if self.settings.hessian == HessianModel::Bfgs
                && let Some(bm) = model.as_mut()
            {
                let g_trial = DVector::from_iterator(np, trial.gradient.iter().map(|v| -sigma * v));
                bfgs_update(bm, &d, &(g_trial - &g), &mut first_update);
            }
            if rho > 1e-4 {
                current = Point {
                    params: trial_params,
                    eval: trial,
                };
                history.push(current.eval.objective);
                fresh = false;
            }
            if rho < 0.25 {
                radius = 0.25 * step_inf;
            } else if rho > 0.75 && step_inf >= 0.99 * radius {
                radius = (2.0 * radius).min(r_max);
            }
        }
        if !phased && let Some(p) = self.best_phase(&current.params, sigma)? {
            let e = self.evaluate_parameters(&p)?;
            let g = DVector::from_iterator(np, e.gradient.iter().map(|v| -sigma * v));
            current = Point { params: p, eval: e };
            chi = self.criticality(&current, &g, budget);
            evaluations += 1;
        }
        let gait = fourier_gait(&current.params, self.settings.order)?;
        let simulation = simulate_with(self.coords, &gait, &self.settings.simulation)?;
        let displacement_optimal = simulation.displacement;
        let cost = simulation.cost;
        let efficiency = if cost > 0.0 {
            displacement_optimal / cost
        } else {
            Vector3::zeros()
        };
        Ok(OptimalGait {
            gait,
            objective: self.objective,
            direction: self.direction,
            sense: sigma,
            cost_budget: budget,
            unconstrained: self.simple_only(),
            status,
            iterations,
            evaluations,
            gradient_norm: chi,
            history,
            surrogate: current.eval,
            displacement_optimal,
            cost,
            efficiency,
            simulation,
        })
    }

    /// At a first-order point: when the difference Hessian of J has a
    /// direction v of positive curvature (negative for f = −σJ) beyond
    /// 10⁻⁶ max|H|, tries p ± τv (‖τv‖∞ = r, then r/4, r/16) and returns the
    /// better point if it improves σJ.
    fn escape_saddle(
        &self,
        at: &Point,
        sigma: f64,
        radius: f64,
        budget: Option<f64>,
    ) -> Result<Option<Point>> {
        let h = self.lagrangian_hessian(at, sigma, budget)?;
        let size = h.amax();
        let eig = h.symmetric_eigen();
        let (imin, lmin) =
            eig.eigenvalues
                .iter()
                .enumerate()
                .fold(
                    (0, f64::INFINITY),
                    |acc, (i, &l)| if l < acc.1 { (i, l) } else { acc },
                );
        if lmin.is_nan() || lmin >= -1e-6 * size {
            return Ok(None);
        }
        let v = eig.eigenvectors.column(imin).into_owned();
        let vmax = v.amax();
        if vmax.is_nan() || vmax <= 0.0 {
            return Ok(None);
        }
        let f_now = -sigma * at.eval.objective;
        for shrink in [1.0, 0.25, 0.0625] {
            let tau = radius * shrink / vmax;
            let mut best: Option<Point> = None;
            for sign in [1.0, -1.0] {
                let Ok(Point { params: p, eval: e }) = self.feasible(
                    at.params
                        .iter()
                        .zip(v.iter())
                        .map(|(a, d)| a + sign * tau * d)
                        .collect(),
                    budget,
                ) else {
                    continue;
                };
                let better_than_best = best
                    .as_ref()
                    .is_none_or(|b| sigma * e.objective > sigma * b.eval.objective);
                if -sigma * e.objective < f_now && better_than_best {
                    best = Some(Point { params: p, eval: e });
                }
            }
            if best.is_some() {
                return Ok(best);
            }
        }
        Ok(None)
    }

    /// The start phase t₀ among the exact simulation's trajectory samples
    /// that maximises σ·D_dir: starting at t₀ conjugates the net displacement
    /// g of one period by the pose h(t₀) reached there, g₀ = h(t₀)⁻¹ g h(t₀),
    /// while the path, its cost and the surrogate stay the same. Returns the
    /// parameters of α(t + t₀) (aₙ' = aₙ cos 2πnt₀ + bₙ sin 2πnt₀,
    /// bₙ' = bₙ cos 2πnt₀ − aₙ sin 2πnt₀) when that is better than t₀ = 0;
    /// `None` for θ (conjugation keeps the rotation).
    fn best_phase(&self, params: &[f64], sigma: f64) -> Result<Option<Vec<f64>>> {
        let dir = self.direction.index();
        if dir == 2 {
            return Ok(None);
        }
        let gait = fourier_gait(params, self.settings.order)?;
        let one = SimulationSettings {
            periods: 1,
            ..self.settings.simulation
        };
        let sim = simulate_with(self.coords, &gait, &one)?;
        let mut best = (sigma * sim.displacement[dir], 0.0);
        for s in &sim.trajectory {
            if s[0] <= 0.0 || s[0] >= 1.0 {
                continue;
            }
            let h = crate::se2::pose(s[1], s[2], s[3]);
            let g0 = crate::se2::coordinates(&(h.inverse() * sim.pose * h));
            if sigma * g0[dir] > best.0 + 1e-9 * g0.norm() {
                best = (sigma * g0[dir], s[0]);
            }
        }
        if best.1 == 0.0 {
            return Ok(None);
        }
        let k = self.settings.order;
        let block = 2 * k + 1;
        let mut p = params.to_vec();
        for i in 0..2 {
            for n in 0..k {
                let (sn, cs) = (2.0 * PI * (n + 1) as f64 * best.1).sin_cos();
                let (ia, ib) = (i * block + 1 + n, i * block + 1 + k + n);
                let (a, b) = (params[ia], params[ib]);
                p[ia] = a * cs + b * sn;
                p[ib] = b * cs - a * sn;
            }
        }
        Ok(Some(p))
    }

    /// The feasible point nearest to p along the optimiser's restorations: the
    /// amplitude bound by [`Self::restore_bound`], then (with a cost budget L)
    /// the harmonics scaled about the mean by f, f ← f·L/C(f), until C ≤ L.
    fn feasible(&self, p: Vec<f64>, budget: Option<f64>) -> Result<Point> {
        let p = self.restore_bound(p);
        if self.simple_only()
            && let Some((a, b)) = self_crossing(
                &fourier_gait(&p, self.settings.order)?,
                SIMPLE_CHECK_SAMPLES,
            )
        {
            return Err(Error::invalid(
                "gait",
                format!("the trial gait crosses itself between t = {a:.4} and t = {b:.4}"),
            ));
        }
        let mut eval = self.evaluate_parameters(&p)?;
        let Some(limit) = budget else {
            return Ok(Point { params: p, eval });
        };
        let block = 2 * self.settings.order + 1;
        let mut f = 1.0;
        let mut q = p.clone();
        for _ in 0..20 {
            if eval.cost <= limit * (1.0 + 1e-12) {
                return Ok(Point { params: q, eval });
            }
            f *= limit / eval.cost * (1.0 - 1e-13);
            q = p.clone();
            for i in 0..2 {
                q[i * block + 1..(i + 1) * block]
                    .iter_mut()
                    .for_each(|v| *v *= f);
            }
            eval = self.evaluate_parameters(&q)?;
        }
        Err(Error::invalid(
            "optimize.cost_budget",
            format!(
                "cannot bring the gait's cost {} down to the budget {limit}",
                eval.cost
            ),
        ))
    }

    /// Whether iterates must be simple closed curves: the unconstrained
    /// `displacement` objective.
    fn simple_only(&self) -> bool {
        self.objective == Objective::Displacement
            && self.settings.cost_budget == CostBudget::Unconstrained
    }

    /// Scales each shape variable's offset and harmonics so that its amplitude
    /// bound holds exactly (the QP solution can exceed it by the solver's tolerance).
    fn restore_bound(&self, mut p: Vec<f64>) -> Vec<f64> {
        let amp = self.amplitude(&p);
        let block = 2 * self.settings.order + 1;
        for i in 0..2 {
            if amp[i] > self.half_width[i] {
                let f = self.half_width[i] / amp[i];
                let b = &mut p[i * block..(i + 1) * block];
                b[0] = self.center[i] + f * (b[0] - self.center[i]);
                b[1..].iter_mut().for_each(|v| *v *= f);
            }
        }
        p
    }

    /// The linearised cost budget at p, ∇Cᵀd ≤ L − C(p), when there is a budget.
    fn cost_row<'p>(&self, at: &'p Point, budget: Option<f64>) -> Option<(f64, &'p [f64])> {
        budget.map(|l| (l - at.eval.cost, at.eval.cost_gradient.as_slice()))
    }

    /// The Hessian of the Lagrangian of min f = −σJ s.t. C ≤ L:
    /// H_f + λ H_C + κ n nᵀ, λ = max(0, −∇f·∇C / ‖∇C‖²), n = ∇C/‖∇C‖,
    /// κ = 10 max|H_f + λH_C| when the budget is active (C ≥ (1 − 10⁻⁶) L),
    /// else H_f. (The Lagrangian needs to be convex only along the budget's
    /// level set; the κ term makes it so across it without touching the
    /// directions along it.)
    fn lagrangian_hessian(
        &self,
        at: &Point,
        sigma: f64,
        budget: Option<f64>,
    ) -> Result<DMatrix<f64>> {
        let (hj, hc) = self.hessian(&at.params)?;
        let mut h = hj * (-sigma);
        if let Some(l) = budget
            && at.eval.cost >= (1.0 - 1e-6) * l
        {
            let gc = DVector::from_column_slice(&at.eval.cost_gradient);
            let gf = DVector::from_iterator(gc.len(), at.eval.gradient.iter().map(|v| -sigma * v));
            let lambda = (-gf.dot(&gc) / gc.norm_squared().max(1e-300)).max(0.0);
            h += hc * lambda;
            let n = &gc / gc.norm().max(1e-300);
            let kappa = 10.0 * h.amax();
            h += &n * n.transpose() * kappa;
        }
        Ok(h)
    }

    /// χ = ‖P_Ω(p − g) − p‖₂ for g = ∇f, Ω the amplitude bound and the
    /// linearised cost budget: ‖g‖ when p − g keeps the amplitude bound
    /// (checked through the bound's Lipschitz constant √(K+1)) and there is
    /// no budget, else by the projection QP.
    fn criticality(&self, at: &Point, g: &DVector<f64>, budget: Option<f64>) -> f64 {
        let params = &at.params;
        let k = self.settings.order;
        let block = 2 * k + 1;
        let amp = self.amplitude(params);
        let lip = ((k + 1) as f64).sqrt();
        let free = budget.is_none()
            && (0..2).all(|i| {
                let gi = g.rows(i * block, block).norm();
                self.half_width[i] - amp[i] >= lip * gi
            });
        if free {
            return g.norm();
        }
        let np = params.len();
        let row = self.cost_row(at, budget);
        match self.solve_step(params, g, &DMatrix::identity(np, np), None, row) {
            Some(d) => d.iter().map(|v| v * v).sum::<f64>().sqrt(),
            None => g.norm(),
        }
    }

    /// Solves min gᵀd + ½dᵀBd s.t. |dⱼ| ≤ r (if given) and the amplitude bound
    /// at p + d, with clarabel. The problem is solved in the scaled step
    /// z = d/ℓ (ℓ = r, or ‖g‖∞ for the projection) with the objective divided
    /// by max(ℓ‖g‖∞, ℓ² max|B|), so that the solver's tolerances are relative to
    /// the step and not to the (possibly tiny) predicted change. The bound of a
    /// shape variable enters only when the trust region can reach it
    /// (Wᵢ − boundᵢ(p) < (1 + √2 K) r); it is then written with auxiliary
    /// variables uᵢ ≥ |mᵢ + dₘ − cᵢ| and cones sᵢₙ ≥ ‖(aᵢₙ + d, bᵢₙ + d)‖.
    fn solve_step(
        &self,
        params: &[f64],
        g: &DVector<f64>,
        b: &DMatrix<f64>,
        radius: Option<f64>,
        cost_row: Option<(f64, &[f64])>,
    ) -> Option<Vec<f64>> {
        let k = self.settings.order;
        let block = 2 * k + 1;
        let np = params.len();
        let ell = match radius {
            Some(r) => r,
            None => g.amax(),
        };
        if !(ell > 0.0 && ell.is_finite()) {
            return None;
        }
        let amp = self.amplitude(params);
        let reach = (1.0 + std::f64::consts::SQRT_2 * k as f64) * 1.01;
        let active: Vec<usize> = (0..2)
            .filter(|&i| radius.is_none_or(|r| self.half_width[i] - amp[i] < reach * r))
            .collect();
        // variables: z (np), then per active shape: u, s₁ … s_K
        let nv = np + active.len() * (k + 1);
        let u = |a: usize| np + a * (k + 1);
        let s = |a: usize, n: usize| np + a * (k + 1) + 1 + n;
        let kappa = (ell * g.amax()).max(ell * ell * b.amax()).max(1e-300);
        // P: upper triangle of ℓ²B/κ
        let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
        for c in 0..np {
            for r in 0..=c {
                let v = 0.5 * (b[(r, c)] + b[(c, r)]) * ell * ell / kappa;
                if v != 0.0 {
                    pi.push(r);
                    pj.push(c);
                    pv.push(v);
                }
            }
        }
        let p_mat = CscMatrix::new_from_triplets(nv, nv, pi, pj, pv);
        let mut q = vec![0.0; nv];
        for j in 0..np {
            q[j] = g[j] * ell / kappa;
        }
        let (mut ai, mut aj, mut av, mut rhs) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
        let mut row = 0;
        // one row Σ v x ≤ bval (all rows and right-hand sides in units of ℓ)
        let mut push = |entries: &[(usize, f64)], bval: f64, row: &mut usize| {
            for &(col, v) in entries {
                ai.push(*row);
                aj.push(col);
                av.push(v);
            }
            rhs.push(bval);
            *row += 1;
        };
        if radius.is_some() {
            for j in 0..np {
                push(&[(j, 1.0)], 1.0, &mut row);
                push(&[(j, -1.0)], 1.0, &mut row);
            }
        }
        for (a, &i) in active.iter().enumerate() {
            let off = (params[i * block] - self.center[i]) / ell;
            let m = i * block;
            push(&[(m, 1.0), (u(a), -1.0)], -off, &mut row);
            push(&[(m, -1.0), (u(a), -1.0)], off, &mut row);
            let mut e = vec![(u(a), 1.0)];
            e.extend((0..k).map(|n| (s(a, n), 1.0)));
            push(&e, self.half_width[i] / ell, &mut row);
        }
        if let Some((slack, grad)) = cost_row {
            // ∇Cᵀd ≤ L − C, normalised by ‖∇C‖∞
            let norm = max_abs(grad).max(1e-300);
            let entries: Vec<(usize, f64)> = grad
                .iter()
                .enumerate()
                .filter(|(_, v)| **v != 0.0)
                .map(|(j, v)| (j, v / norm))
                .collect();
            push(&entries, slack.max(0.0) / (norm * ell), &mut row);
        }
        let n_nonneg = row;
        for (a, &i) in active.iter().enumerate() {
            for n in 0..k {
                let (ca, cb) = (i * block + 1 + n, i * block + 1 + k + n);
                push(&[(s(a, n), -1.0)], 0.0, &mut row);
                push(&[(ca, -1.0)], params[ca] / ell, &mut row);
                push(&[(cb, -1.0)], params[cb] / ell, &mut row);
            }
        }
        let a_mat = CscMatrix::new_from_triplets(row, nv, ai, aj, av);
        let mut cones = Vec::new();
        if n_nonneg > 0 {
            cones.push(SupportedConeT::NonnegativeConeT(n_nonneg));
        }
        cones.extend((0..active.len() * k).map(|_| SupportedConeT::SecondOrderConeT(3)));
        let settings = DefaultSettings::<f64> {
            verbose: false,
            max_threads: 1,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
            ..DefaultSettings::default()
        };
        let mut solver = DefaultSolver::new(&p_mat, &q, &a_mat, &rhs, &cones, settings).ok()?;
        solver.solve();
        match solver.solution.status {
            SolverStatus::Solved | SolverStatus::AlmostSolved => {
                let d: Vec<f64> = solver.solution.x[..np].iter().map(|z| z * ell).collect();
                d.iter().all(|v| v.is_finite()).then_some(d)
            }
            _ => None,
        }
    }
}

/// The first crossing of two non-adjacent edges of the closed polygon through
/// `gait` at t = k/n, k < n, as the start times (t_a, t_b) of the two edges;
/// `None` when the polygon is simple. Edges touching only at a shared vertex
/// do not count; collinear overlaps do.
pub fn self_crossing(gait: &Gait, n: usize) -> Option<(f64, f64)> {
    let n = n.max(3);
    let pts: Vec<[f64; 2]> = (0..n)
        .map(|k| {
            let (a, _) = gait.sample(k as f64 / n as f64);
            [a[0], a.get(1).copied().unwrap_or(0.0)]
        })
        .collect();
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    // bounding boxes first: cheap rejection
    for i in 0..n {
        let (p1, p2) = (pts[i], pts[(i + 1) % n]);
        for j in i + 2..n {
            if i == 0 && j == n - 1 {
                continue; // adjacent through the closing edge
            }
            let (q1, q2) = (pts[j], pts[(j + 1) % n]);
            if p1[0].max(p2[0]) < q1[0].min(q2[0])
                || q1[0].max(q2[0]) < p1[0].min(p2[0])
                || p1[1].max(p2[1]) < q1[1].min(q2[1])
                || q1[1].max(q2[1]) < p1[1].min(p2[1])
            {
                continue;
            }
            let (d1, d2) = (cross(q1, q2, p1), cross(q1, q2, p2));
            let (d3, d4) = (cross(p1, p2, q1), cross(p1, p2, q2));
            let proper = (d1 > 0.0) != (d2 > 0.0)
                && (d3 > 0.0) != (d4 > 0.0)
                && d1 != 0.0
                && d2 != 0.0
                && d3 != 0.0
                && d4 != 0.0;
            let collinear = d1 == 0.0 && d2 == 0.0;
            if proper || collinear {
                return Some((i as f64 / n as f64, j as f64 / n as f64));
            }
        }
    }
    None
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// The positive definite model of a symmetric H: its eigenvalues λᵢ replaced
/// by max(|λᵢ|, 10⁻⁸ max|λ|) (directions of negative curvature keep their
/// scale, those of positive curvature are left alone).
fn convexify(h: DMatrix<f64>) -> DMatrix<f64> {
    let eig = h.symmetric_eigen();
    let size = eig.eigenvalues.amax().max(1e-300);
    let lambda = eig.eigenvalues.map(|l| l.abs().max(1e-8 * size));
    &eig.eigenvectors * DMatrix::from_diagonal(&lambda) * eig.eigenvectors.transpose()
}

/// Damped (Powell) BFGS: with sᵀy < 0.2 sᵀBs, y ← θy + (1 − θ)Bs,
/// θ = 0.8 sᵀBs / (sᵀBs − sᵀy); then B ← B + yyᵀ/sᵀy − Bs sᵀB / sᵀBs. Before the
/// first update B is rescaled to (yᵀy / sᵀy) I when sᵀy > 0.
fn bfgs_update(b: &mut DMatrix<f64>, s: &DVector<f64>, y: &DVector<f64>, first: &mut bool) {
    let n = s.len();
    let sy = s.dot(y);
    if *first && sy > 0.0 {
        *b = DMatrix::identity(n, n) * (y.dot(y) / sy);
        *first = false;
    }
    let bs = &*b * s;
    let sbs = s.dot(&bs);
    if !sbs.is_finite() || sbs <= 0.0 {
        return;
    }
    let (y, sy) = if sy < 0.2 * sbs {
        let theta = 0.8 * sbs / (sbs - sy);
        let yd = y * theta + &bs * (1.0 - theta);
        let syd = s.dot(&yd);
        (yd, syd)
    } else {
        (y.clone(), sy)
    };
    if !sy.is_finite() || sy <= 0.0 {
        return;
    }
    *b += &y * y.transpose() / sy - &bs * bs.transpose() / sbs;
    // keep it exactly symmetric
    let sym = (&*b + b.transpose()) * 0.5;
    *b = sym;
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spline::Spline2;

    #[test]
    fn bicubic_matches_spline2_and_integrates_exactly() {
        let g = |x: f64, y: f64| (x * 0.7).cos() * (0.4 * y).sin() + x * y * 0.1;
        let n = 13;
        let (x0, hx, y0, hy) = (-2.0, 0.3, -1.0, 0.25);
        let vals: Vec<f64> = (0..n)
            .flat_map(|i| (0..n).map(move |j| g(x0 + hx * i as f64, y0 + hy * j as f64)))
            .collect();
        let s2 = Spline2::new(x0, hx, n, y0, hy, n, &vals);
        let cols: Vec<Column> = (0..n)
            .map(|j| {
                let col: Vec<f64> = (0..n).map(|i| vals[i * n + j]).collect();
                let second = crate::spline::natural_second_derivatives(&col, hx);
                let mut cumulative = vec![0.0; n];
                for k in 0..n - 1 {
                    cumulative[k + 1] = cumulative[k] + 0.5 * hx * (col[k] + col[k + 1])
                        - hx.powi(3) / 24.0 * (second[k] + second[k + 1]);
                }
                Column {
                    values: col,
                    second,
                    cumulative,
                }
            })
            .collect();
        let fields = Fields {
            ax: Axis::new(x0, hx, n),
            ay: Axis::new(y0, hy, n),
            fields: vec![cols; N_FIELDS],
        };
        let mut scratch = Scratch {
            wv: vec![0.0; n],
            wd: vec![0.0; n],
        };
        let mut out = [FieldSample::default(); N_FIELDS];
        for (x, y) in [(0.33, 1.71), (-1.99, -0.6), (1.5, 0.0), (0.9, 1.99)] {
            fields.eval(x, y, &mut scratch, &mut out);
            let (v, grad) = s2.eval(x, y);
            assert!((out[0].value - v).abs() < 1e-13, "{} vs {v}", out[0].value);
            assert!((out[0].dx - grad[0]).abs() < 1e-12);
            assert!((out[0].dy - grad[1]).abs() < 1e-12);
            // integral along x of the spline: fine Gauss–Legendre reference
            let gl = GaussLegendre::new(8);
            let cells = 400;
            let mut reference = 0.0;
            for c in 0..cells {
                let (a, b) = (
                    x0 + (x - x0) * c as f64 / cells as f64,
                    x0 + (x - x0) * (c + 1) as f64 / cells as f64,
                );
                for (t, w) in gl.nodes.iter().zip(&gl.weights) {
                    reference += (b - a) * w * s2.eval(a + t * (b - a), y).0;
                }
            }
            assert!(
                (out[0].integral - reference).abs() < 1e-10,
                "{} vs {reference}",
                out[0].integral
            );
        }
    }

    #[test]
    fn parameters_round_trip() {
        let g = Gait::Fourier {
            mean: vec![0.1, -0.2],
            cos: vec![vec![1.0, 0.5], vec![0.0]],
            sin: vec![vec![0.0, 0.2], vec![0.7]],
        };
        let p = fourier_parameters(&g, 3).expect("params");
        assert_eq!(p.len(), 14);
        let back = fourier_gait(&p, 3).expect("gait");
        for k in 0..11 {
            let t = k as f64 / 11.0;
            let (a, _) = g.sample(t);
            let (b, _) = back.sample(t);
            assert!((a[0] - b[0]).abs() < 1e-15 && (a[1] - b[1]).abs() < 1e-15);
        }
        assert!(fourier_parameters(&g, 1).is_err());
    }
}
