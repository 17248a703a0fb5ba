//! Optimal gaits in the system's base frame, for shape spaces of any dimension m ≥ 2
//! (issue 18). The optimiser of [`crate::optimize`] works on the corrected BVI in
//! minimum-perturbation coordinates, which are implemented for m = 2 only; this one
//! maximises the exact net displacement of one period in the base frame.
//!
//! # Parameters
//!
//! A gait of order K is αᵢ(t) = mᵢ + Σₙ₌₁ᴷ aᵢₙ cos 2πnt + bᵢₙ sin 2πnt, i = 1 … m; the
//! parameter vector p (length m(2K+1)) holds, per shape variable, [mᵢ, aᵢ₁ … aᵢK, bᵢ₁ … bᵢK]
//! ([`body_parameters`], [`body_gait`]; for m = 2 the layout of
//! [`crate::optimize::fourier_parameters`]).
//!
//! # Objective
//!
//! g(1) of ġ = g ξ̂, ξ = −A(α) α̇, g(0) = e, and C = ∫₀¹ √(α̇ᵀ M α̇) dt, both by the same
//! fourth-order Magnus steps as [`crate::simulate_with`] but with a fixed number of steps
//! (`2 · panels`, at least 64 K), so that the objective is a smooth function of p:
//!
//! * `efficiency`: J = g(1)_dir / C (dir = x, y or θ of the base frame);
//! * `displacement`: J = g(1)_dir of the gait N(p) whose harmonics are scaled about its mean
//!   until C = L (the seed's cost, or `--cost-budget L`): N(p) = (mᵢ, s aᵢₙ, s bᵢₙ), s by the
//!   fixed point s ← s L / C(s), which converges because C is nearly homogeneous of degree one
//!   in the harmonics. The unconstrained problem is refused (its supremum over curves run
//!   several times is unbounded, [`crate::optimize`] module docs).
//!
//! The net displacement of a closed gait depends on its start phase through a conjugation
//! (g₀ = h(t₀)⁻¹ g h(t₀)), and a phase shift is a rotation of each (aᵢₙ, bᵢₙ) pair, so the
//! optimiser picks the best start phase along with the path. Unlike the cBVI of 2-D, this
//! objective is exact: the reported optimum is a first-order point of the quantity reported.
//!
//! # Method
//!
//! Quasi-Newton (BFGS on the inverse Hessian, Nocedal & Wright §6.1) on f = −σJ, σ = sign
//! J(seed): ∇J by central differences (step 10⁻⁵ W̄, in parallel), Armijo backtracking
//! f(p + s) ≤ f(p) + 10⁻⁴ ∇fᵀs. Every iterate keeps the amplitude bound of
//! [`crate::optimize`], |mᵢ − cᵢ| + Σₙ √(aᵢₙ² + bᵢₙ²) ≤ f_A Wᵢ: a trial point outside it is
//! pulled back by scaling (mᵢ − cᵢ, aᵢₙ, bᵢₙ) of the offending shape variables onto the bound.
//!
//! # Stopping (a status, never an error)
//!
//! * converged: ‖∇J‖₂ · W̄ ≤ `gradient_tolerance` · |J| (the relative change of J over a step
//!   of the domain's size, as in 2-D);
//! * stalled: the line search finds no decrease (e.g. on the amplitude bound, reported in
//!   `bound_active`);
//! * iteration-limit: `max_iterations` steps.
//!
//! The final gait is simulated with [`crate::simulate_with`] (step doubling to
//! `settings.simulation.tolerance`), and its exact displacement, cost and efficiency are
//! reported next to the optimiser's fixed-step values.

use nalgebra::{DMatrix, DVector, Vector3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::field::ShapeField;
use crate::gait::Gait;
use crate::optimize::{CostBudget, Direction, Objective, OptimizationStatus, OptimizeSettings};
use crate::se2::coordinates;
use crate::simulate::{Simulation, fixed_steps, simulate_with};

/// An optimised gait in the base frame, with the optimiser's record.
#[derive(Debug, Clone)]
pub struct BodyOptimalGait {
    /// The gait, a [`Gait::Fourier`] of the optimiser's order in m shape variables.
    pub gait: Gait,
    /// What was maximised.
    pub objective: Objective,
    /// Along which component of the base frame's net displacement.
    pub direction: Direction,
    /// σ = ±1: the optimiser maximised σJ (the seed's sense of motion).
    pub sense: f64,
    /// `displacement`: the metric length the gait was held to; `None` for `efficiency`.
    pub cost_budget: Option<f64>,
    /// How it ended.
    pub status: OptimizationStatus,
    /// Quasi-Newton steps taken.
    pub iterations: usize,
    /// Evaluations of the fixed-step objective (gradients included).
    pub evaluations: usize,
    /// ‖∇J‖₂ at the final gait (units of J per unit of α).
    pub gradient_norm: f64,
    /// ‖∇J‖₂ · W̄ / |J|, the quantity of the convergence test.
    pub relative_gradient: f64,
    /// Whether the amplitude bound holds with equality for some shape variable at the end.
    pub bound_active: bool,
    /// Fixed-step J of the seed and after every accepted step.
    pub history: Vec<f64>,
    /// Fixed-step J at the final gait.
    pub objective_fixed_steps: f64,
    /// Magnus steps per period of the fixed-step objective.
    pub steps: usize,
    /// Exact net displacement (x, y, θ) of one period in the base frame (simulated).
    pub displacement: Vector3<f64>,
    /// Exact metric cost ∫ √(α̇ᵀ M α̇) dt.
    pub cost: f64,
    /// `displacement / cost`, per component.
    pub efficiency: Vector3<f64>,
    /// The exact simulation of the final gait.
    pub simulation: Simulation,
}

impl BodyOptimalGait {
    /// The exact objective: `efficiency[dir]` or `displacement[dir]`.
    pub fn objective_value(&self) -> f64 {
        let d = self.direction.index();
        match self.objective {
            Objective::Efficiency => self.efficiency[d],
            Objective::Displacement => self.displacement[d],
        }
    }
}

/// The parameter vector of `gait` in `m` shape variables at order `order` (per shape variable
/// [mᵢ, aᵢ₁ … aᵢK, bᵢ₁ … bᵢK], missing harmonics zero); a gait of higher order, or of
/// another dimension, is an error for the field `gait`.
pub fn body_parameters(gait: &Gait, m: usize, order: usize) -> Result<Vec<f64>> {
    gait.validate()?;
    if gait.dim() != m {
        return Err(Error::invalid(
            "gait",
            format!(
                "the gait has {} shape variables, the system {m}",
                gait.dim()
            ),
        ));
    }
    let Gait::Fourier { mean, cos, sin } = gait.to_fourier() else {
        return Err(Error::invalid("gait", "cannot convert to a Fourier series"));
    };
    let block = 2 * order + 1;
    let mut p = vec![0.0; m * block];
    for i in 0..m {
        let (c, s) = (&cos[i], &sin[i]);
        if c.len().max(s.len()) > order
            && c[order.min(c.len())..]
                .iter()
                .chain(&s[order.min(s.len())..])
                .any(|v| *v != 0.0)
        {
            return Err(Error::invalid(
                "gait",
                format!(
                    "shape variable {} has harmonics above the optimiser's order {order}",
                    i + 1
                ),
            ));
        }
        p[i * block] = mean[i];
        for n in 0..order {
            p[i * block + 1 + n] = c.get(n).copied().unwrap_or(0.0);
            p[i * block + 1 + order + n] = s.get(n).copied().unwrap_or(0.0);
        }
    }
    Ok(p)
}

/// The [`Gait::Fourier`] of a parameter vector (inverse of [`body_parameters`]).
pub fn body_gait(params: &[f64], m: usize, order: usize) -> Result<Gait> {
    let block = 2 * order + 1;
    if params.len() != m * block {
        return Err(Error::invalid(
            "parameters",
            format!(
                "{m} shape variables at order {order} need {} parameters, got {}",
                m * block,
                params.len()
            ),
        ));
    }
    Ok(Gait::Fourier {
        mean: (0..m).map(|i| params[i * block]).collect(),
        cos: (0..m)
            .map(|i| params[i * block + 1..i * block + 1 + order].to_vec())
            .collect(),
        sin: (0..m)
            .map(|i| params[i * block + 1 + order..(i + 1) * block].to_vec())
            .collect(),
    })
}

/// The base-frame gait optimiser over a box of shape space (module docs).
#[derive(Debug)]
pub struct BodyGaitOptimizer<'a> {
    field: &'a dyn ShapeField,
    m: usize,
    centre: Vec<f64>,
    half: Vec<f64>,
    objective: Objective,
    direction: Direction,
    settings: OptimizeSettings,
    steps: usize,
}

impl<'a> BodyGaitOptimizer<'a> {
    /// An optimiser on `field` over the box `ranges` (one (lo, hi) per shape variable).
    pub fn new(
        field: &'a dyn ShapeField,
        ranges: &[(f64, f64)],
        objective: Objective,
        direction: Direction,
        settings: &OptimizeSettings,
    ) -> Result<Self> {
        settings.validate()?;
        let m = field.n_shapes();
        if m < 2 {
            return Err(Error::invalid(
                "optimize",
                format!(
                    "'{}' has {m} shape variable: a closed gait in one shape variable encloses \
                     no area and returns the body to where it started (the scallop theorem), \
                     so there is nothing to optimise; the optimiser needs at least 2",
                    field.field_name()
                ),
            ));
        }
        if ranges.len() != m {
            return Err(Error::invalid(
                "optimize.range",
                format!("{} ranges for {m} shape variables", ranges.len()),
            ));
        }
        for (lo, hi) in ranges {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(Error::invalid(
                    "optimize.range",
                    format!("need finite lo < hi, got {ranges:?}"),
                ));
            }
        }
        if settings.cost_budget == CostBudget::Unconstrained {
            return Err(Error::invalid(
                "optimize.cost_budget",
                format!(
                    "the unconstrained maximum-displacement problem is solved in \
                     minimum-perturbation coordinates, for 2 shape variables; '{}' has {m} \
                     (use a cost budget or the efficiency objective)",
                    field.field_name()
                ),
            ));
        }
        Ok(Self {
            field,
            m,
            centre: ranges.iter().map(|(a, b)| 0.5 * (a + b)).collect(),
            half: ranges.iter().map(|(a, b)| 0.5 * (b - a)).collect(),
            objective,
            direction,
            settings: *settings,
            steps: (2 * settings.panels).max(64 * settings.order),
        })
    }

    /// Magnus steps per period of the fixed-step objective.
    pub fn steps(&self) -> usize {
        self.steps
    }

    fn mean_half(&self) -> f64 {
        self.half.iter().sum::<f64>() / self.m as f64
    }

    fn block(&self) -> usize {
        2 * self.settings.order + 1
    }

    /// Per shape variable, |mᵢ − cᵢ| + Σₙ √(aᵢₙ² + bᵢₙ²).
    pub fn amplitude(&self, p: &[f64]) -> Vec<f64> {
        let (k, b) = (self.settings.order, self.block());
        (0..self.m)
            .map(|i| {
                let q = &p[i * b..(i + 1) * b];
                (q[0] - self.centre[i]).abs()
                    + (0..k).map(|n| q[1 + n].hypot(q[1 + k + n])).sum::<f64>()
            })
            .collect()
    }

    /// fᴬ Wᵢ per shape variable.
    pub fn amplitude_limit(&self) -> Vec<f64> {
        self.half
            .iter()
            .map(|w| w * self.settings.amplitude_fraction)
            .collect()
    }

    /// p pulled onto the amplitude bound where it is outside.
    fn retract(&self, mut p: Vec<f64>) -> Vec<f64> {
        let (amp, lim, b) = (self.amplitude(&p), self.amplitude_limit(), self.block());
        for i in 0..self.m {
            if amp[i] > lim[i] {
                let s = lim[i] / amp[i] * (1.0 - 1e-12);
                p[i * b] = self.centre[i] + s * (p[i * b] - self.centre[i]);
                for v in &mut p[i * b + 1..(i + 1) * b] {
                    *v *= s;
                }
            }
        }
        p
    }

    /// p with its harmonics scaled by `s` about the mean.
    fn scaled(&self, p: &[f64], s: f64) -> Vec<f64> {
        let b = self.block();
        let mut q = p.to_vec();
        for i in 0..self.m {
            for v in &mut q[i * b + 1..(i + 1) * b] {
                *v *= s;
            }
        }
        q
    }

    /// Fixed-step (g(1) as (x, y, θ), cost) of a parameter vector.
    pub fn fixed_step_motion(&self, p: &[f64]) -> Result<(Vector3<f64>, f64)> {
        let gait = body_gait(p, self.m, self.settings.order)?;
        let (pose, _, cost) = fixed_steps(self.field, &gait, self.steps)?;
        Ok((coordinates(&pose), cost))
    }

    /// The gait the objective is evaluated on: p itself (`efficiency`), or p scaled to the
    /// cost `budget` (`displacement`).
    pub fn normalised(&self, p: &[f64], budget: Option<f64>) -> Result<Vec<f64>> {
        let Some(l) = budget else {
            return Ok(p.to_vec());
        };
        let mut s = 1.0;
        for _ in 0..50 {
            let (_, c) = self.fixed_step_motion(&self.scaled(p, s))?;
            if c.is_nan() || c <= 0.0 {
                return Err(Error::invalid(
                    "optimize",
                    "a gait of zero cost cannot be scaled to the cost budget",
                ));
            }
            let next = s * l / c;
            let done = (next - s).abs() <= 1e-13 * s;
            s = next;
            if done {
                break;
            }
        }
        Ok(self.scaled(p, s))
    }

    /// The fixed-step objective J at p (module docs).
    pub fn objective_at(&self, p: &[f64], budget: Option<f64>) -> Result<f64> {
        let q = self.normalised(p, budget)?;
        let (d, c) = self.fixed_step_motion(&q)?;
        let dir = self.direction.index();
        Ok(match self.objective {
            Objective::Efficiency => {
                if c > 0.0 {
                    d[dir] / c
                } else {
                    0.0
                }
            }
            Objective::Displacement => d[dir],
        })
    }

    /// ∇J at p by central differences (step 10⁻⁵ W̄), in parallel.
    pub fn gradient(&self, p: &[f64], budget: Option<f64>) -> Result<Vec<f64>> {
        let h = 1e-5 * self.mean_half();
        (0..p.len())
            .into_par_iter()
            .map(|j| {
                let mut a = p.to_vec();
                let mut b = p.to_vec();
                a[j] += h;
                b[j] -= h;
                Ok((self.objective_at(&a, budget)? - self.objective_at(&b, budget)?) / (2.0 * h))
            })
            .collect()
    }

    /// The default seed: a travelling wave of amplitude W/4 about the box's centre,
    /// αᵢ(t) = cᵢ + (Wᵢ/4) cos(2πt − 2π(i − 1)/m) (for m = 2 the counter-clockwise circle).
    pub fn default_seed(&self) -> Gait {
        let m = self.m;
        let k = self.settings.order;
        let mut cos = vec![vec![0.0; k]; m];
        let mut sin = vec![vec![0.0; k]; m];
        for i in 0..m {
            let r = self.half[i] / 4.0 * self.settings.amplitude_fraction;
            let phase = 2.0 * std::f64::consts::PI * i as f64 / m as f64;
            // cos(2πt − φ) = cos φ cos 2πt + sin φ sin 2πt
            cos[i][0] = r * phase.cos();
            sin[i][0] = r * phase.sin();
        }
        Gait::Fourier {
            mean: self.centre.clone(),
            cos,
            sin,
        }
    }

    /// Optimises from `seed` (default [`Self::default_seed`]).
    pub fn run(&self, seed: Option<&Gait>) -> Result<BodyOptimalGait> {
        self.run_observed(seed, &crate::Silent)
    }

    /// As [`Self::run`], reporting each quasi-Newton iteration to `observer` as
    /// [`Event::Progress`](crate::Event::Progress) { done: iterations so far, total: the
    /// iteration limit }; a [`Flow::Stop`](crate::Flow::Stop) ends the run with
    /// [`Error::Cancelled`].
    pub fn run_observed(
        &self,
        seed: Option<&Gait>,
        observer: &dyn crate::Observer,
    ) -> Result<BodyOptimalGait> {
        let watch = crate::Watch::new(observer, self.settings.max_iterations as u64);
        let order = self.settings.order;
        let seed = seed.cloned().unwrap_or_else(|| self.default_seed());
        let p0 = body_parameters(&seed, self.m, order)?;
        let amp = self.amplitude(&p0);
        let lim = self.amplitude_limit();
        if let Some(i) = (0..self.m).find(|&i| amp[i] > lim[i] * (1.0 + 1e-9)) {
            return Err(Error::invalid(
                "optimize.seed",
                format!(
                    "the seed leaves the domain: shape variable {} reaches {:.6} from the \
                     centre, the bound is {:.6}",
                    i + 1,
                    amp[i],
                    lim[i]
                ),
            ));
        }
        let budget = match (self.objective, self.settings.cost_budget) {
            (Objective::Efficiency, _) => None,
            (Objective::Displacement, CostBudget::Length(l)) => Some(l),
            (Objective::Displacement, _) => Some(self.fixed_step_motion(&p0)?.1),
        };
        let n = p0.len();
        let evals_per_gradient = 2 * n;
        let mut evaluations = 0usize;
        let mut p = p0;
        let j0 = self.objective_at(&p, budget)?;
        evaluations += 1;
        let sigma = if j0 < 0.0 { -1.0 } else { 1.0 };
        let mut f = -sigma * j0;
        let mut g: DVector<f64> = -sigma * DVector::from_vec(self.gradient(&p, budget)?);
        evaluations += evals_per_gradient;
        let w = self.mean_half();
        let mut history = vec![j0];
        // inverse Hessian: the first step moves at most initial_radius · W̄ per coefficient
        let mut hinv = DMatrix::<f64>::identity(n, n)
            * (self.settings.initial_radius * w / g.amax().max(1e-300));
        let mut first = true;
        let mut status = OptimizationStatus::IterationLimit;
        let mut iterations = 0;
        let relative = |g: &DVector<f64>, f: f64| g.norm() * w / f.abs().max(1e-300);
        while iterations < self.settings.max_iterations {
            if relative(&g, f) <= self.settings.gradient_tolerance {
                status = OptimizationStatus::Converged;
                break;
            }
            iterations += 1;
            watch.tick()?;
            let mut d = -(&hinv * &g);
            if g.dot(&d) >= 0.0 {
                hinv = DMatrix::identity(n, n)
                    * (self.settings.initial_radius * w / g.amax().max(1e-300));
                d = -(&hinv * &g);
            }
            // at most W̄ per coefficient in one step
            let big = d.amax();
            if big > w {
                d *= w / big;
            }
            let mut t = 1.0;
            let mut accepted = None;
            for _ in 0..40 {
                let trial: Vec<f64> = p.iter().zip(d.iter()).map(|(a, b)| a + t * b).collect();
                let q = self.retract(trial);
                let s = DVector::from_iterator(n, q.iter().zip(&p).map(|(a, b)| a - b));
                let slope = g.dot(&s);
                if slope < 0.0 {
                    let fq = -sigma * self.objective_at(&q, budget)?;
                    evaluations += 1;
                    if fq <= f + 1e-4 * slope {
                        accepted = Some((q, s, fq));
                        break;
                    }
                }
                t *= 0.5;
            }
            let Some((q, s, fq)) = accepted else {
                status = OptimizationStatus::Stalled;
                break;
            };
            let gq = -sigma * DVector::from_vec(self.gradient(&q, budget)?);
            evaluations += evals_per_gradient;
            let y = &gq - &g;
            let sy = s.dot(&y);
            if sy > 1e-12 * s.norm() * y.norm() {
                if first {
                    hinv = DMatrix::identity(n, n) * (sy / y.dot(&y));
                    first = false;
                }
                // H ← (I − ρ s yᵀ) H (I − ρ y sᵀ) + ρ s sᵀ
                let rho = 1.0 / sy;
                let hy = &hinv * &y;
                let yhy = y.dot(&hy);
                hinv += (&s * s.transpose()) * (rho * rho * yhy + rho)
                    - (&hy * s.transpose() + &s * hy.transpose()) * rho;
            }
            p = q;
            f = fq;
            g = gq;
            history.push(-sigma * f);
        }
        let final_params = self.normalised(&p, budget)?;
        let gait = body_gait(&final_params, self.m, order)?;
        let simulation = simulate_with(self.field, &gait, &self.settings.simulation)?;
        let efficiency = if simulation.cost > 0.0 {
            simulation.displacement / simulation.cost
        } else {
            Vector3::zeros()
        };
        let amp = self.amplitude(&final_params);
        let bound_active = (0..self.m).any(|i| amp[i] >= lim[i] * (1.0 - 1e-6));
        Ok(BodyOptimalGait {
            gait,
            objective: self.objective,
            direction: self.direction,
            sense: sigma,
            cost_budget: budget,
            status,
            iterations,
            evaluations,
            gradient_norm: g.norm(),
            relative_gradient: relative(&g, f),
            bound_active,
            history,
            objective_fixed_steps: -sigma * f,
            steps: self.steps,
            displacement: simulation.displacement,
            cost: simulation.cost,
            efficiency,
            simulation,
        })
    }
}

/// Optimises a gait of `field` in its base frame over the box `ranges` (module docs).
pub fn optimize_gait_body(
    field: &dyn ShapeField,
    ranges: &[(f64, f64)],
    objective: Objective,
    direction: Direction,
    settings: &OptimizeSettings,
    seed: Option<&Gait>,
) -> Result<BodyOptimalGait> {
    BodyGaitOptimizer::new(field, ranges, objective, direction, settings)?.run(seed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parameters_round_trip_in_three_dimensions() {
        let g = Gait::Fourier {
            mean: vec![0.1, -0.2, 0.3],
            cos: vec![vec![1.0, 0.5], vec![0.0, 0.2], vec![-1.0, 0.0]],
            sin: vec![vec![0.0, 0.1], vec![1.0, 0.0], vec![0.3, -0.4]],
        };
        let p = body_parameters(&g, 3, 2).expect("parameters");
        assert_eq!(p.len(), 15);
        assert_eq!(body_gait(&p, 3, 2).expect("gait"), g);
        let padded = body_gait(&body_parameters(&g, 3, 3).expect("p"), 3, 3).expect("gait");
        assert_eq!(padded.sample(0.3), g.sample(0.3));
        assert!(
            body_parameters(&g, 3, 1).is_err(),
            "harmonic 2 is lost at order 1"
        );
        assert!(body_parameters(&g, 2, 2).is_err(), "dimension");
    }
}
