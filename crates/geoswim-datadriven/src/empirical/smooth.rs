//! The smooth global estimator of the empirical connection.
//!
//! Every entry of A is a tensor-product cubic B-spline on the samples' bounding box,
//!
//!   A_ij(α) = Σ_{a,b} c_ijab B_a(α₁) B_b(α₂),   ξ_p,i = −Σ_j A_ij(α_p) α̇_p,j + e_p,i,
//!
//! linear in the coefficients c, so each component i is the penalised least-squares problem
//!
//!   ĉ_i = argmin ‖y_i − X c‖² + λ_i cᵀ P c,   (XᵀX + λ_i P) ĉ_i = Xᵀ y_i,
//!
//! with X_p,(j,a,b) = −α̇_p,j B_a(α_p,1) B_b(α_p,2) and P the second-difference (P-spline)
//! roughness penalty along each axis of each coefficient grid, P = Σ_j (D₂ᵀD₂ ⊗ I + I ⊗ D₂ᵀD₂).
//! λ_i is chosen per component by **blocked K-fold cross-validation**: the samples are cut
//! into contiguous blocks (longer than the serial correlation), block b goes to fold b mod K,
//! and the prediction error of each fold is computed from the normal equations of the others
//! (per-fold XᵀX, Xᵀy, yᵀy are accumulated once).
//!
//! **Position domain (default).** Per-frame velocities put the differentiated, filtered α̇ in
//! the regressor (errors in variables: the estimate is attenuated and shaped by the filter, a
//! bias that grows with the noise). Over consecutive windows [t₀, t₁] of one run (0.2 s by
//! default, the end of one the start of the next) the smoothed pose change is compared with the
//! connection integrated along the smoothed shape path at a stride of a few frames instead,
//!
//!   z(g(t₀)⁻¹g(t₁)) = Σ_k ζ_k + c_w,   ζ_k = −A(ᾱ_k) Δα_k,   c_w = z(Π_k exp ζ_k) − Σ_k ζ_k,
//!
//! z = (x/L, y/L, θ) of a pose, ᾱ_k, Δα_k the midpoint and step of the path (midpoint rule: the
//! shape noise telescopes and enters only at the window's ends). Σ_k ζ_k is linear in the
//! coefficients, x_w = Σ_k x(ᾱ_k, Δα_k), so the same penalised least squares applies to
//! y_w = z_w − c_w, with c_w (the exp-map and Lie-bracket terms, second order in the window)
//! evaluated at the previous pass's estimate: a fixed point, converged in 2–3 passes (the
//! true A is a fixed point exactly). Blocks for the cross-validation and the sandwich are
//! consecutive windows spanning `block_frames` frames.
//!
//! **Uncertainty.** The coefficient covariance is the block sandwich
//!
//!   Cov ĉ_i = H⁻¹ (G/(G−1) Σ_blocks s_b s_bᵀ + f_i σ_i² λ_i P) H⁻¹,   H = XᵀX + λ_i P,
//!   s_b = Σ_{p∈b} x_p e_p,i,   σ_i² = mean e_i²,   f_i = Σ_b (Σ_{p∈b} e_p,i)² / Σ_p e_p,i²,
//!
//! over contiguous blocks of `block_frames` frames of one run (residuals correlated
//! within a block, independent between blocks), so the standard errors include the serial
//! correlation. The second term is the smoothing bias in the Bayesian sense of Wahba and
//! Nychka (with independent errors the whole reduces to the Bayesian σ² H⁻¹, whose intervals
//! cover the truth at about their nominal rate on average over the function): without it, a
//! strongly penalised fit has intervals that ignore its own bias.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

pub(super) mod basis;
pub(super) mod pls;

use basis::{Basis, Tensor};

use super::smooth_nd::SmoothConnectionNd;
use super::{
    EmpiricalConnection, EmpiricalSettings, NodeFit, Samples, SamplesNd, Support, rcond_2x2,
};
use crate::error::{Error, Result};

/// What the smooth fit regresses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Domain {
    /// Per frame: ξ_p = −A(α_p) α̇_p, with α̇ and ξ differentiated from noisy, smoothed
    /// positions. The differentiated α̇ is a regressor with errors (errors in variables):
    /// biased towards zero and towards the smoother's shape, the more the noisier the log.
    Velocity,
    /// Over short windows of one run: the measured pose change g(t₀)⁻¹g(t₁) against the
    /// connection integrated along the measured shape path (midpoint rule at `stride` frames),
    /// log Δg ≈ −Σ_k A(ᾱ_k) Δα_k + c, c the Lie-bracket (and exp-map) correction evaluated at
    /// the current estimate and iterated (see the module documentation). No differentiation:
    /// the shape noise telescopes and enters only at the window's two ends.
    Position,
}

impl Domain {
    /// A short name for files.
    pub fn as_str(self) -> &'static str {
        match self {
            Domain::Velocity => "velocity",
            Domain::Position => "position",
        }
    }
}

/// Settings of the smooth fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothSettings {
    /// Spline segments per axis (basis functions per axis = segments + 3).
    pub segments: usize,
    /// Folds of the blocked cross-validation.
    pub folds: usize,
    /// Frames per cross-validation and covariance block.
    pub block_frames: usize,
    /// Candidate penalties, as log₁₀ of λ relative to tr(XᵀX)/tr(P).
    pub log_lambda: (f64, f64),
    /// Number of candidate penalties (log-spaced over `log_lambda`).
    pub n_lambda: usize,
    /// Bounding-box range of the basis; None: the samples' bounding box.
    pub range: Option<[(f64, f64); 2]>,
    /// The regression's domain. [`Domain::Position`] needs the samples' poses
    /// ([`Samples::has_poses`]); without them (or with fewer than [`MIN_WINDOWS`] windows)
    /// the fit falls back to [`Domain::Velocity`] and says so in [`SmoothConnectionNd::domain`]
    /// (read through [`SmoothConnection`]).
    pub domain: Domain,
    /// Window length of the position domain, seconds.
    pub window_s: f64,
    /// Integration stride of the position domain, frames.
    pub stride: usize,
    /// Passes of the position-domain fit (the bracket correction recomputed from the previous
    /// pass; the first and the last choose λ by cross-validation).
    pub passes: usize,
}

/// Fewest windows for a position-domain fit.
pub const MIN_WINDOWS: usize = 40;

impl Default for SmoothSettings {
    /// 12 segments, 5 folds, blocks of 240 frames, λ over 10⁻⁶…10⁴ × tr(XᵀX)/tr(P) in 21 steps,
    /// position domain with 0.2 s windows at a stride of 2 frames, 3 passes.
    fn default() -> Self {
        SmoothSettings {
            segments: 12,
            folds: 5,
            block_frames: 240,
            log_lambda: (-6.0, 4.0),
            n_lambda: 21,
            range: None,
            domain: Domain::Position,
            window_s: 0.2,
            stride: 2,
            passes: 3,
        }
    }
}

impl SmoothSettings {
    pub(super) fn validate(&self) -> Result<()> {
        if self.segments < 1 || self.segments > 60 {
            return Err(Error::invalid(
                "segments",
                format!(
                    "need 1 to 60 spline segments per axis, got {}",
                    self.segments
                ),
            ));
        }
        if self.folds < 2 {
            return Err(Error::invalid(
                "folds",
                format!("need at least 2 folds, got {}", self.folds),
            ));
        }
        if self.block_frames < 1 {
            return Err(Error::invalid("block_frames", "must be at least 1"));
        }
        if !(self.window_s.is_finite() && self.window_s > 0.0) {
            return Err(Error::invalid(
                "window_s",
                format!("must be a positive duration, got {}", self.window_s),
            ));
        }
        if self.stride < 1 || self.passes < 1 {
            return Err(Error::invalid(
                "stride",
                format!(
                    "need stride ≥ 1 and passes ≥ 1, got {} and {}",
                    self.stride, self.passes
                ),
            ));
        }
        if self.n_lambda < 1
            || !(self.log_lambda.0.is_finite()
                && self.log_lambda.1.is_finite()
                && self.log_lambda.1 >= self.log_lambda.0)
        {
            return Err(Error::invalid(
                "log_lambda",
                format!(
                    "need a finite range lo ≤ hi and n_lambda ≥ 1, got {:?} and {}",
                    self.log_lambda, self.n_lambda
                ),
            ));
        }
        Ok(())
    }
}

/// The smooth fit in the plane: the m = 2 fit of [`super::fit_smooth_nd`] (coefficients,
/// covariances, the chosen penalties and the record of where the data are, all read through
/// `Deref`: `fit.lambda`, `fit.domain`, `fit.cell_data`, …) with the fixed-size evaluation,
/// prediction and the grid of the kNN's support rule.
#[derive(Debug, Clone)]
pub struct SmoothConnection {
    nd: SmoothConnectionNd,
}

impl std::ops::Deref for SmoothConnection {
    type Target = SmoothConnectionNd;

    fn deref(&self) -> &SmoothConnectionNd {
        &self.nd
    }
}

/// One row of X: 32 (index, value) pairs, indices ascending.
fn design_row(
    basis: &[Basis; 2],
    alpha: [f64; 2],
    alpha_dot: [f64; 2],
) -> ([usize; 32], [f64; 32]) {
    let n = basis[0].n();
    let (s1, b1, _) = basis[0].eval(alpha[0]);
    let (s2, b2, _) = basis[1].eval(alpha[1]);
    let mut idx = [0usize; 32];
    let mut val = [0.0; 32];
    let mut q = 0;
    for (j, &ad) in alpha_dot.iter().enumerate() {
        for (a, &ba) in b1.iter().enumerate() {
            for (b, &bb) in b2.iter().enumerate() {
                idx[q] = j * n * n + (s1 + a) * n + s2 + b;
                val[q] = -ad * ba * bb;
                q += 1;
            }
        }
    }
    (idx, val)
}

/// Fits the smooth empirical connection (see the module documentation): the m = 2 case of
/// [`super::fit_smooth_nd`] (one implementation; this type keeps the fixed-size evaluation).
pub fn fit_smooth(samples: &Samples, settings: &SmoothSettings) -> Result<SmoothConnection> {
    settings.validate()?;
    samples.check()?;
    let range = match settings.range {
        Some(r) => r,
        None => super::bounding_box(samples)?,
    };
    let nd = super::fit_smooth_nd(&SamplesNd::from_planar(samples), settings, Some(&range))?;
    Ok(SmoothConnection::from_nd(nd))
}

impl SmoothConnection {
    /// The planar view of an m = 2 fit of [`super::fit_smooth_nd`].
    fn from_nd(nd: SmoothConnectionNd) -> Self {
        SmoothConnection { nd }
    }

    /// The two axes' bases.
    fn axes(&self) -> [Basis; 2] {
        [self.nd.tensor.axes[0], self.nd.tensor.axes[1]]
    }

    /// The coefficients of component i.
    fn coef(&self, i: usize) -> &DVector<f64> {
        &self.nd.coef[i]
    }

    /// The coefficient covariance of component i.
    fn cov(&self, i: usize) -> &DMatrix<f64> {
        &self.nd.cov[i]
    }
}

/// Value and gradient of the smooth A at one shape, with standard errors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothValue {
    /// A (3 × 2).
    pub a: [[f64; 2]; 3],
    /// ∂A_ij/∂α_l as `gradient[i][j][l]`.
    pub gradient: [[[f64; 2]; 2]; 3],
    /// Standard errors of A (block sandwich).
    pub stderr: [[f64; 2]; 3],
    /// Standard error of −(∂A_i2/∂α₁ − ∂A_i1/∂α₂), the linear part of the CCF.
    pub curl_stderr: [f64; 3],
}

/// The stored form of a smooth fit (e.g. the `smooth_*` arrays of `empirical.npz`).
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothParts {
    /// Lower end of the basis range per axis.
    pub lo: [f64; 2],
    /// Segment width per axis.
    pub h: [f64; 2],
    /// Segments per axis.
    pub segments: usize,
    /// Coefficients per component (p = 2 (segments + 3)² each, `(j, a, b)` flattened).
    pub coef: [Vec<f64>; 3],
    /// Coefficient covariance per component (p × p, row-major).
    pub cov: [Vec<f64>; 3],
    /// Per-frame velocity residual RMS per component.
    pub residual_rms: [f64; 3],
}

impl SmoothConnection {
    /// The basis, coefficients, covariances and residual RMS.
    pub fn to_parts(&self) -> SmoothParts {
        SmoothParts {
            lo: self.axes().map(|b| b.lo),
            h: self.axes().map(|b| b.h),
            segments: self.segments(),
            coef: [0, 1, 2].map(|i| self.coef(i).as_slice().to_vec()),
            cov: [0, 1, 2].map(|i| self.cov(i).transpose().as_slice().to_vec()),
            residual_rms: self.residual_rms,
        }
    }

    /// A fit from its stored parts (evaluation and prediction only: the cross-validation
    /// record is empty). Checks the sizes and that everything is finite.
    pub fn from_parts(parts: &SmoothParts) -> Result<Self> {
        let seg = parts.segments;
        if !(1..=60).contains(&seg) {
            return Err(Error::invalid(
                "smooth segments",
                format!("need 1 to 60, got {seg}"),
            ));
        }
        let n = seg + 3;
        let p = 2 * n * n;
        for i in 0..2 {
            if !(parts.lo[i].is_finite() && parts.h[i].is_finite() && parts.h[i] > 0.0) {
                return Err(Error::invalid(
                    "smooth basis",
                    format!(
                        "axis {}: need a finite lo and h > 0, got {} and {}",
                        i + 1,
                        parts.lo[i],
                        parts.h[i]
                    ),
                ));
            }
        }
        for i in 0..3 {
            if parts.coef[i].len() != p || parts.cov[i].len() != p * p {
                return Err(Error::invalid(
                    "smooth coefficients",
                    format!(
                        "component {i}: {} coefficients and {} covariance entries, need {p} and {} for {seg} segments",
                        parts.coef[i].len(),
                        parts.cov[i].len(),
                        p * p
                    ),
                ));
            }
            if !parts.coef[i]
                .iter()
                .chain(&parts.cov[i])
                .all(|v| v.is_finite())
            {
                return Err(Error::invalid(
                    "smooth coefficients",
                    format!("component {i} has a value that is not finite"),
                ));
            }
        }
        let axes = (0..2)
            .map(|i| Basis {
                lo: parts.lo[i],
                h: parts.h[i],
                segments: seg,
            })
            .collect();
        Ok(SmoothConnection::from_nd(SmoothConnectionNd {
            tensor: Tensor::new(axes),
            coef: [0, 1, 2].map(|i| DVector::from_column_slice(&parts.coef[i])),
            cov: std::sync::Arc::new(
                [0, 1, 2].map(|i| DMatrix::from_row_slice(p, p, &parts.cov[i])),
            ),
            lambda: [f64::NAN; 3],
            cv_mse: [f64::NAN; 3],
            cv_curve: Vec::new(),
            residual_rms: parts.residual_rms,
            inflation: [1.0; 3],
            domain: Domain::Position,
            n_windows: 0,
            fit_residual_rms: [f64::NAN; 3],
            n_blocks: 0,
            n_samples: 0,
            cell_data: Vec::new(),
            chord_scale: vec![f64::NAN; 2],
            scale: [f64::NAN; 3],
            settings: SmoothSettings {
                segments: seg,
                ..Default::default()
            },
        }))
    }
}

impl SmoothConnection {
    /// A, its gradient and standard errors at α (defined everywhere; trust it only
    /// inside the support, see [`SmoothConnection::to_grid`]).
    pub fn eval(&self, alpha: [f64; 2]) -> SmoothValue {
        let basis = self.axes();
        let n = basis[0].n();
        let (s1, b1, d1) = basis[0].eval(alpha[0]);
        let (s2, b2, d2) = basis[1].eval(alpha[1]);
        // Weights of A_j, ∂A_j/∂α₁, ∂A_j/∂α₂ over the 16 coefficients of column j.
        let mut idx = [[0usize; 16]; 2];
        let mut w = [[[0.0; 16]; 3]; 2];
        for j in 0..2 {
            let mut q = 0;
            for a in 0..4 {
                for b in 0..4 {
                    idx[j][q] = j * n * n + (s1 + a) * n + s2 + b;
                    w[j][0][q] = b1[a] * b2[b];
                    w[j][1][q] = d1[a] * b2[b];
                    w[j][2][q] = b1[a] * d2[b];
                    q += 1;
                }
            }
        }
        let mut v = SmoothValue {
            a: [[0.0; 2]; 3],
            gradient: [[[0.0; 2]; 2]; 3],
            stderr: [[0.0; 2]; 3],
            curl_stderr: [0.0; 3],
        };
        for i in 0..3 {
            let (c, cov) = (self.coef(i), self.cov(i));
            for j in 0..2 {
                let dot = |k: usize| (0..16).map(|q| w[j][k][q] * c[idx[j][q]]).sum::<f64>();
                v.a[i][j] = dot(0);
                v.gradient[i][j] = [dot(1), dot(2)];
                let mut var = 0.0;
                for q in 0..16 {
                    for r in 0..16 {
                        var += w[j][0][q] * w[j][0][r] * cov[(idx[j][q], idx[j][r])];
                    }
                }
                v.stderr[i][j] = var.max(0.0).sqrt();
            }
            // curl = −∂A_2/∂α₁ + ∂A_1/∂α₂: weights over 32 coefficients.
            let mut ci = [0usize; 32];
            let mut cw = [0.0; 32];
            for q in 0..16 {
                ci[q] = idx[1][q];
                cw[q] = -w[1][1][q];
                ci[16 + q] = idx[0][q];
                cw[16 + q] = w[0][2][q];
            }
            let mut var = 0.0;
            for q in 0..32 {
                for r in 0..32 {
                    var += cw[q] * cw[r] * cov[(ci[q], ci[r])];
                }
            }
            v.curl_stderr[i] = var.max(0.0).sqrt();
        }
        v
    }

    /// A and its gradient at α without the standard errors (the cheap part of
    /// [`SmoothConnection::eval`], for the bootstrap's many evaluations): `(a, gradient)`.
    pub fn eval_value(&self, alpha: [f64; 2]) -> ([[f64; 2]; 3], [[[f64; 2]; 2]; 3]) {
        let basis = self.axes();
        let n = basis[0].n();
        let (s1, b1, d1) = basis[0].eval(alpha[0]);
        let (s2, b2, d2) = basis[1].eval(alpha[1]);
        let mut a = [[0.0; 2]; 3];
        let mut g = [[[0.0; 2]; 2]; 3];
        for j in 0..2 {
            for p in 0..4 {
                for q in 0..4 {
                    let idx = j * n * n + (s1 + p) * n + s2 + q;
                    let (w, w1, w2) = (b1[p] * b2[q], d1[p] * b2[q], b1[p] * d2[q]);
                    for i in 0..3 {
                        let c = self.coef(i)[idx];
                        a[i][j] += w * c;
                        g[i][j][0] += w1 * c;
                        g[i][j][1] += w2 * c;
                    }
                }
            }
        }
        (a, g)
    }

    /// The smooth fit on the grid of `settings` (the same nodes and the same support rule
    /// as [`super::fit_empirical`]: a node is supported where the samples within the largest
    /// radius number at least `k_min` and their shape velocities have rcond ≥ τ). `k`,
    /// `radius` and `rcond` describe that disc; `n_eff` is the number of samples in it over
    /// the global variance inflation.
    pub fn to_grid(
        &self,
        samples: &Samples,
        settings: &EmpiricalSettings,
    ) -> Result<EmpiricalConnection> {
        let (grid, tree) = grid_and_tree(samples, settings)?;
        self.to_grid_on(samples, settings, grid, &tree)
    }

    /// [`SmoothConnection::to_grid`] on the grid and k-d tree of [`grid_and_tree`].
    fn to_grid_on(
        &self,
        samples: &Samples,
        settings: &EmpiricalSettings,
        grid: super::Grid,
        tree: &kiddo::ImmutableKdTree<f64, 2>,
    ) -> Result<EmpiricalConnection> {
        let nodes: Vec<NodeFit> = (0..grid.n * grid.n)
            .into_par_iter()
            .map(|q| {
                let center = grid.center(q);
                let found = tree
                    .query(&center)
                    .within::<kiddo::SquaredEuclidean<f64>>(grid.max_radius * grid.max_radius)
                    .execute();
                // The rcond rule of the kNN: growing from the nearest sample, some k ≥ k_min
                // within the radius reaches rcond ≥ τ.
                let mut near: Vec<(f64, usize)> = found
                    .iter()
                    .map(|r| (r.distance, r.item as usize))
                    .collect();
                let k_min = settings.k_min.max(6);
                let mut g = [0.0; 3];
                let mut best = (0.0f64, 0usize, 0.0f64);
                // Nearest first, sorted in growing chunks (most nodes stop early).
                let mut sorted = 0;
                for n in 0..near.len() {
                    if n == sorted {
                        sorted = super::sort_prefix(&mut near, sorted, (2 * sorted).max(64));
                    }
                    let (d2, p) = near[n];
                    let [v1, v2] = samples.alpha_dot[p];
                    g[0] += v1 * v1;
                    g[1] += v1 * v2;
                    g[2] += v2 * v2;
                    if n + 1 >= k_min {
                        let rc = rcond_2x2(g);
                        if rc > best.0 {
                            best = (rc, n + 1, d2.sqrt());
                        }
                        if rc >= settings.rcond {
                            best = (rc, n + 1, d2.sqrt());
                            break;
                        }
                    }
                }
                let (rc, _, radius) = best;
                let k = near.len();
                if k < k_min {
                    return NodeFit::unsupported(Support::TooFewSamples, k, radius, rc);
                }
                if rc < settings.rcond {
                    return NodeFit::unsupported(Support::LowRcond, k, radius, rc);
                }
                self.node_fit(center, k, radius, rc)
            })
            .collect();
        Ok(EmpiricalConnection {
            alpha1: grid.alpha1,
            alpha2: grid.alpha2,
            nodes,
            settings: *settings,
            n_samples: samples.len(),
        })
    }

    /// The predicted body velocity ξ = −A(α) α̇ and its predictive standard deviation per
    /// component, σ_i² = xᵀ Cov(ĉ_i) x + (residual RMS_i)² (x the design row of (α, α̇)):
    /// ξ_i ± 2σ_i is the ±2σ prediction interval of one frame.
    pub fn predict(&self, alpha: [f64; 2], alpha_dot: [f64; 2]) -> ([f64; 3], [f64; 3]) {
        let (idx, val) = design_row(&self.axes(), alpha, alpha_dot);
        let mut xi = [0.0; 3];
        let mut sd = [0.0; 3];
        for i in 0..3 {
            let mut var = 0.0;
            for a in 0..32 {
                xi[i] += val[a] * self.coef(i)[idx[a]];
                for b in 0..32 {
                    var += val[a] * val[b] * self.cov(i)[(idx[a], idx[b])];
                }
            }
            sd[i] = (var.max(0.0) + self.residual_rms[i].powi(2)).sqrt();
        }
        (xi, sd)
    }

    fn node_fit(&self, center: [f64; 2], k: usize, radius: f64, rcond: f64) -> NodeFit {
        let v = self.eval(center);
        let mut fit = NodeFit::unsupported(Support::Supported, k, radius, rcond);
        fit.a = v.a;
        fit.gradient = v.gradient;
        fit.stderr = v.stderr;
        fit.residual_rms = self.residual_rms;
        fit.n_eff = [0, 1, 2].map(|i| k as f64 / self.inflation[i]);
        let var = v.stderr.map(|r| r.map(|s| s * s));
        let br = super::bracket_variance(&v.a, &var);
        fit.ccf_stderr = [0, 1, 2].map(|i| (v.curl_stderr[i].powi(2) + br[i]).sqrt());
        fit
    }
}

/// The grid of `settings` and the k-d tree of the samples' shapes (the support rule's
/// neighbourhoods of [`SmoothConnection::to_grid`]).
fn grid_and_tree(
    samples: &Samples,
    settings: &EmpiricalSettings,
) -> Result<(super::Grid, kiddo::ImmutableKdTree<f64, 2>)> {
    settings.validate()?;
    samples.check()?;
    let grid = super::Grid::new(samples, settings)?;
    let tree = grid.tree(samples)?;
    Ok((grid, tree))
}

/// The smooth fit on the grid of `settings` (see [`SmoothConnection::to_grid`]), and the fit
/// itself. The grid's k-d tree (a sequential build over all samples) is made beside the fit.
pub fn fit_empirical_smooth(
    samples: &Samples,
    settings: &EmpiricalSettings,
    smooth: &SmoothSettings,
) -> Result<(EmpiricalConnection, SmoothConnection)> {
    let (fit, prepared) = rayon::join(
        || fit_smooth(samples, smooth),
        || grid_and_tree(samples, settings),
    );
    let fit = fit?;
    let (grid, tree) = prepared?;
    let grid = fit.to_grid_on(samples, settings, grid, &tree)?;
    Ok((grid, fit))
}

/// Parametric bootstrap and linear propagation of the coefficient uncertainty
/// (modules `empirical::optimal` and `empirical::holdout`).
impl SmoothConnection {
    /// Number of coefficients per component, p = 2 (segments + 3)².
    pub fn n_coefficients(&self) -> usize {
        self.nd.n_coefficients()
    }

    /// A square root S_i of each coefficient covariance, S_i S_iᵀ = Cov ĉ_i: the Cholesky factor
    /// of Cov + ε I (ε = 10⁻¹² tr Cov / p, far below any variance that matters), or where that
    /// fails the symmetric eigendecomposition Cov = V Λ Vᵀ, S = V Λ^{1/2} (negative rounding
    /// eigenvalues set to 0): ĉ_i + S_i z, z ~ N(0, I), is one draw of the fit's sampling
    /// distribution.
    pub fn covariance_root(&self) -> [DMatrix<f64>; 3] {
        [0, 1, 2].map(|i| {
            let sym = (self.cov(i) + self.cov(i).transpose()) * 0.5;
            let p = sym.nrows();
            let eps = 1e-12 * sym.trace().max(0.0) / p.max(1) as f64;
            let mut jittered = sym.clone();
            for d in 0..p {
                jittered[(d, d)] += eps;
            }
            if let Some(ch) = nalgebra::Cholesky::new(jittered) {
                return ch.unpack();
            }
            let eig = nalgebra::SymmetricEigen::new(sym);
            let mut s = eig.eigenvectors;
            for (c, l) in eig.eigenvalues.iter().enumerate() {
                let r = l.max(0.0).sqrt();
                s.column_mut(c).scale_mut(r);
            }
            s
        })
    }

    /// The samples within two segments (the half-width of a cubic B-spline's support) of α
    /// along each axis ([`SmoothConnectionNd::data_near`]): their number and the rcond of
    /// D⁻¹ (Σ Δα Δαᵀ) D⁻¹, D = diag(`chord_scale`), the Gram matrix of the path's chords there
    /// (the directions the shape moves in), each axis scaled by its RMS chord over the log: the
    /// test asks that the path move in both directions near α about as much as it does on
    /// average, whatever the gait's speed ratio between the axes. None for a fit read back from
    /// its parts.
    pub fn data_near(&self, alpha: [f64; 2]) -> Option<(f64, f64)> {
        let (near, sum) = self.nd.data_near(&alpha)?;
        let (s1, s2) = (self.chord_scale[0], self.chord_scale[1]);
        let g = [sum[(0, 0)], sum[(0, 1)], sum[(1, 1)]];
        let g = if s1 > 0.0 && s2 > 0.0 {
            [g[0] / (s1 * s1), g[1] / (s1 * s2), g[2] / (s2 * s2)]
        } else {
            g
        };
        Some((near, rcond_2x2(g)))
    }

    /// The same fit with coefficients ĉ_i + δ_i (covariance, penalties and residuals kept).
    pub fn perturbed(&self, delta: &[DVector<f64>; 3]) -> SmoothConnection {
        let mut out = self.clone();
        for (c, d) in out.nd.coef.iter_mut().zip(delta) {
            *c += d;
        }
        out
    }

    /// The change of the predicted body velocity −A(α) α̇ when the coefficients change by δ:
    /// δξ_i = x(α, α̇)ᵀ δ_i (exact: the prediction is linear in the coefficients).
    pub fn predict_delta(
        &self,
        alpha: [f64; 2],
        alpha_dot: [f64; 2],
        delta: &[DVector<f64>; 3],
    ) -> [f64; 3] {
        let (idx, val) = design_row(&self.axes(), alpha, alpha_dot);
        [0, 1, 2].map(|i| (0..32).map(|a| val[a] * delta[i][idx[a]]).sum())
    }
}
