//! The optimiser's iteration: trust-region steps of a convex QP (clarabel) on the surrogate,
//! saddle escape, phase search, the amplitude bound and the simple-curve check.

use super::*;

impl<'a> GaitOptimizer<'a> {
    /// Runs the optimisation from `seed` (default: [`GaitOptimizer::default_seed`]).
    /// Not converging is a status of the result, not an error; a seed that
    /// leaves the domain or the amplitude bound is an error for the field `seed`.
    pub fn run(&self, seed: Option<&Gait>) -> Result<OptimalGait> {
        self.run_observed(seed, &Silent)
    }

    /// As [`GaitOptimizer::run`], reporting each trust-region iteration to `observer` as
    /// [`Event::Progress`](crate::Event::Progress) { done: iterations so far, total: the iteration limit }. When the
    /// observer answers [`Flow::Stop`](crate::Flow::Stop) the iteration in hand ends and the
    /// result is [`Error::Cancelled`] (never a partial optimum).
    pub fn run_observed(
        &self,
        seed: Option<&Gait>,
        observer: &dyn Observer,
    ) -> Result<OptimalGait> {
        let watch = Watch::new(observer, self.settings.max_iterations as u64);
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
            watch.check()?;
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
            watch.tick()?;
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
    pub(super) fn escape_saddle(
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
    pub(super) fn best_phase(&self, params: &[f64], sigma: f64) -> Result<Option<Vec<f64>>> {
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
    pub(super) fn feasible(&self, p: Vec<f64>, budget: Option<f64>) -> Result<Point> {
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
    pub(super) fn simple_only(&self) -> bool {
        self.objective == Objective::Displacement
            && self.settings.cost_budget == CostBudget::Unconstrained
    }

    /// Scales each shape variable's offset and harmonics so that its amplitude
    /// bound holds exactly (the QP solution can exceed it by the solver's tolerance).
    pub(super) fn restore_bound(&self, mut p: Vec<f64>) -> Vec<f64> {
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
    pub(super) fn cost_row<'p>(
        &self,
        at: &'p Point,
        budget: Option<f64>,
    ) -> Option<(f64, &'p [f64])> {
        budget.map(|l| (l - at.eval.cost, at.eval.cost_gradient.as_slice()))
    }

    /// The Hessian of the Lagrangian of min f = −σJ s.t. C ≤ L:
    /// H_f + λ H_C + κ n nᵀ, λ = max(0, −∇f·∇C / ‖∇C‖²), n = ∇C/‖∇C‖,
    /// κ = 10 max|H_f + λH_C| when the budget is active (C ≥ (1 − 10⁻⁶) L),
    /// else H_f. (The Lagrangian needs to be convex only along the budget's
    /// level set; the κ term makes it so across it without touching the
    /// directions along it.)
    pub(super) fn lagrangian_hessian(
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
    pub(super) fn criticality(&self, at: &Point, g: &DVector<f64>, budget: Option<f64>) -> f64 {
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
    pub(super) fn solve_step(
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

pub(super) fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// The positive definite model of a symmetric H: its eigenvalues λᵢ replaced
/// by max(|λᵢ|, 10⁻⁸ max|λ|) (directions of negative curvature keep their
/// scale, those of positive curvature are left alone).
pub(super) fn convexify(h: DMatrix<f64>) -> DMatrix<f64> {
    let eig = h.symmetric_eigen();
    let size = eig.eigenvalues.amax().max(1e-300);
    let lambda = eig.eigenvalues.map(|l| l.abs().max(1e-8 * size));
    &eig.eigenvectors * DMatrix::from_diagonal(&lambda) * eig.eigenvectors.transpose()
}

/// Damped (Powell) BFGS: with sᵀy < 0.2 sᵀBs, y ← θy + (1 − θ)Bs,
/// θ = 0.8 sᵀBs / (sᵀBs − sᵀy); then B ← B + yyᵀ/sᵀy − Bs sᵀB / sᵀBs. Before the
/// first update B is rescaled to (yᵀy / sᵀy) I when sᵀy > 0.
pub(super) fn bfgs_update(
    b: &mut DMatrix<f64>,
    s: &DVector<f64>,
    y: &DVector<f64>,
    first: &mut bool,
) {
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
