//! The optimiser's surrogate of a gait's objective: bicubic fields of the optimal-coordinate
//! connection and metric with exact derivatives and exact integrals along α₁, and the
//! evaluation of displacement, cost and their parameter derivatives for a Fourier gait.

use super::*;

// ---------------------------------------------------------------------------
// Bicubic fields with exact derivatives and exact integrals along α₁
// ---------------------------------------------------------------------------

/// A uniform knot axis x₀ + k h, k < n, with the linear map values → natural
/// second derivatives (`second[k * n + j]` = ∂m_k/∂v_j).
#[derive(Debug, Clone)]
pub(super) struct Axis {
    pub(super) x0: f64,
    pub(super) h: f64,
    pub(super) n: usize,
    pub(super) second: Vec<f64>,
}

impl Axis {
    pub(super) fn new(x0: f64, h: f64, n: usize) -> Self {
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
    pub(super) fn locate(&self, x: f64) -> (usize, f64, f64) {
        let s = (x - self.x0) / self.h;
        let k = (s.floor().max(0.0) as usize).min(self.n - 2);
        let tb = s - k as f64;
        (k, 1.0 - tb, tb)
    }

    /// Weights of value and slope of the natural spline at y on the knot values.
    pub(super) fn weights(&self, y: f64, value: &mut [f64], slope: &mut [f64]) {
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
pub(super) struct Column {
    pub(super) values: Vec<f64>,
    pub(super) second: Vec<f64>,
    /// ∫_{x₀}^{x_k} of the spline.
    pub(super) cumulative: Vec<f64>,
}

/// Value, ∂/∂α₁, ∂/∂α₂ and ∫_{lo₁}^{α₁} (· ) dα₁ of a tensor-product natural
/// bicubic spline — the same interpolant as [`crate::spline::Spline2`].
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct FieldSample {
    pub(super) value: f64,
    pub(super) dx: f64,
    pub(super) dy: f64,
    pub(super) integral: f64,
    pub(super) integral_dy: f64,
}

/// DA_opt (x, y, θ) and M (11, 12, 22) as bicubic splines on the finite-element nodes.
#[derive(Debug, Clone)]
pub(super) struct Fields {
    pub(super) ax: Axis,
    pub(super) ay: Axis,
    /// fields[f][j]: column j of field f (0..3 DA, 3..6 M₁₁, M₁₂, M₂₂).
    pub(super) fields: Vec<Vec<Column>>,
}

pub(super) const N_FIELDS: usize = 6;

impl Fields {
    pub(super) fn build(coords: &OptimalCoordinates) -> Result<Self> {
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

    pub(super) fn eval(
        &self,
        x: f64,
        y: f64,
        scratch: &mut Scratch,
        out: &mut [FieldSample; N_FIELDS],
    ) {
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

pub(super) struct Scratch {
    pub(super) wv: Vec<f64>,
    pub(super) wd: Vec<f64>,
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
    pub(super) coords: &'a OptimalCoordinates,
    pub(super) objective: Objective,
    pub(super) direction: Direction,
    pub(super) settings: OptimizeSettings,
    pub(super) fields: Fields,
    /// Quadrature nodes t_q and weights w_q on [0, 1).
    pub(super) nodes: Vec<f64>,
    pub(super) weights: Vec<f64>,
    /// cos 2πnt_q, sin 2πnt_q for n = 1..K: `[q * K + n − 1]`.
    pub(super) cos: Vec<f64>,
    pub(super) sin: Vec<f64>,
    /// Domain centre cᵢ and allowed half-width Wᵢ.
    pub(super) center: [f64; 2],
    pub(super) half_width: [f64; 2],
    /// The domain itself.
    pub(super) domain: [(f64, f64); 2],
}

/// Value and gradient of f = −σJ at p, with the evaluation.
pub(super) struct Point {
    pub(super) params: Vec<f64>,
    pub(super) eval: SurrogateEvaluation,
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

    pub(super) fn scale(&self) -> f64 {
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
    pub(super) fn evaluate_inner(
        &self,
        params: &[f64],
        check: bool,
    ) -> Result<SurrogateEvaluation> {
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
    pub(super) fn hessian(&self, params: &[f64]) -> Result<(DMatrix<f64>, DMatrix<f64>)> {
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
    pub(super) fn seed_parameters(&self, seed: &Gait) -> Result<Vec<f64>> {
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
}
