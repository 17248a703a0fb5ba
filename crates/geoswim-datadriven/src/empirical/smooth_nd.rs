//! The smooth global estimator in any number m ≥ 1 of shape variables (issue 18); the planar
//! [`super::fit_smooth`] is its m = 2 case (it fits through this module and keeps only the
//! fixed-size evaluation).
//!
//! Every entry of A is a tensor-product cubic B-spline on the box of the samples,
//!
//!   A_ij(α) = Σ_{a₁…a_m} c_ij,a₁…a_m B_a₁(α₁) ⋯ B_a_m(α_m),   ξ_p,i = −Σ_j A_ij(α_p) α̇_p,j + e_p,i,
//!
//! coefficient (j, a₁, …, a_m) at j·nᵐ + Σ_l a_l n^{m−1−l} (C order, n = segments + 3 basis
//! functions per axis), and the penalty is the second difference along each axis of each
//! coefficient grid, P = Σ_j Σ_l I ⊗ … ⊗ D₂ᵀD₂ (axis l) ⊗ … ⊗ I. Everything else — the position
//! domain (windows of `window_s` over which the smoothed pose change is compared with
//! −Σ_k A(ᾱ_k) Δα_k plus the iterated exp-map/bracket correction), the blocked K-fold
//! cross-validation of λ per component, and the block-sandwich covariance with the Bayesian
//! smoothing-bias term — is the planar module's, unchanged (see [`super::smooth`]).
//!
//! **The cost of dimension.** The unknowns are 3 · m · nᵐ (three body components, m columns of
//! A, nᵐ tensor-product coefficients each): 1,350 for m = 2 and 12 segments, 4,608 for m = 3 and
//! 5 segments, 3,072 for m = 4 and a single segment (cubic polynomials). The normal matrices
//! are dense, p × p with p = m nᵐ per component, so memory grows as p² and each Cholesky
//! factorisation of the cross-validation as p³. Fits above [`MAX_UNKNOWNS`] are refused (the
//! error names m, the segments and the count); [`default_segments`] picks the finest basis
//! (≤ 12 segments) within [`DEFAULT_UNKNOWNS`]. Data needs grow the same way: a spline cell is
//! determined only where the recorded path passes through its neighbourhood in all m
//! directions.
//!
//! **Support** ([`SmoothConnectionNd::node_support`]), the planar
//! [`super::EmpiricalField::fit_support`] rule in m dimensions: at a node α,
//!
//!   n(α) ≥ max(k_min, m + m²),   rcond(D⁻¹ G(α) D⁻¹) ≥ ½,   2 se(Â_ij(α)) ≤ ½ S_i,
//!
//! n(α) the samples within two segments of α along every axis (the half-width of a cubic
//! B-spline's support), G(α) = Σ Δα Δαᵀ over the chords of the shape path over one window
//! (`window_s`) whose midpoints lie there, D = diag(s_l) the RMS chord component per axis over
//! the whole log (so the direction test does not depend on how fast the gait moves along one
//! axis relative to another: it asks that, near α, the path moves in every direction about as
//! much as it does on average), se the block-sandwich standard error and S_i =
//! √(mean_p ‖Â_i·(α_p)‖²) the row's scale over the samples.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::knn_nd::{
    EmpiricalConnectionNd, NodeFitNd, SamplesNd, bracket_variance, ranges_of, rcond, unknowns,
};
use super::smooth::basis::{AxesAt, Basis, MAX_M, Tensor, penalty};
use super::smooth::pls::{
    Normal, Observations, Solution, accumulate, cross_validate, residual_stats, solve_all,
    sum_folds,
};
use super::{Domain, EmpiricalSettings, MIN_WINDOWS, SmoothSettings, Support};
use crate::error::{Error, Result};

/// Largest number of unknowns 3 · m · (segments + 3)ᵐ of a smooth fit (the planar limit of 60
/// segments, 23,814; dense normal matrices of (m nᵐ)² entries per component and fold).
pub const MAX_UNKNOWNS: usize = 24_000;

/// Largest number of unknowns of the default basis ([`default_segments`]).
pub const DEFAULT_UNKNOWNS: usize = 5_000;

/// The unknowns 3 · m · (segments + 3)ᵐ of a smooth fit in m shape variables (None: overflow).
pub fn smooth_unknowns(m: usize, segments: usize) -> Option<usize> {
    let n = segments.checked_add(3)?;
    (0..m)
        .try_fold(3usize.checked_mul(m)?, |a, _| a.checked_mul(n))
        .filter(|_| m > 0)
}

/// The finest basis of at most 12 segments per axis whose unknowns are at most
/// [`DEFAULT_UNKNOWNS`] (12 for m ≤ 2, 5 for m = 3, 1 for m ≥ 4).
pub fn default_segments(m: usize) -> usize {
    (1..=12)
        .rev()
        .find(|&s| smooth_unknowns(m, s).is_some_and(|u| u <= DEFAULT_UNKNOWNS))
        .unwrap_or(1)
}

/// Per-frame velocity observations.
struct VelocityObs<'a> {
    tensor: &'a Tensor,
    samples: &'a SamplesNd,
}

impl Observations for VelocityObs<'_> {
    fn row(&self, q: usize, row: &mut Vec<(usize, f64)>) -> [f64; 3] {
        row.clear();
        self.tensor
            .design_row(self.samples.alpha_of(q), self.samples.alpha_dot_of(q), row);
        self.samples.xi[q]
    }
}

/// One position-domain window: its path's sample indices and the measured pose change.
#[derive(Debug, Clone)]
struct Window {
    frames: Vec<usize>,
    measured: [f64; 3],
}

/// Position-domain observations, x_w = Σ_k design_row(ᾱ_k, Δα_k), y_w = z_w − c_w: the
/// design rows are those of [`window_rows`] (the same in every pass), the responses change
/// with the correction.
struct PositionObs<'a> {
    rows: &'a [Vec<(usize, f64)>],
    windows: &'a [Window],
    correction: &'a [[f64; 3]],
}

impl Observations for PositionObs<'_> {
    fn row(&self, q: usize, row: &mut Vec<(usize, f64)>) -> [f64; 3] {
        row.clear();
        row.extend_from_slice(&self.rows[q]);
        let (w, c) = (&self.windows[q].measured, self.correction[q]);
        [0, 1, 2].map(|i| w[i] - c[i])
    }
}

/// The design rows of all windows (in parallel), computed once for every pass of the fit.
fn window_rows(tensor: &Tensor, samples: &SamplesNd, windows: &[Window]) -> Vec<Vec<(usize, f64)>> {
    windows
        .par_iter()
        .map(|w| {
            let mut row = Vec::new();
            window_row(tensor, samples, w, &mut row);
            row
        })
        .collect()
}

/// x_w = Σ_k design_row(ᾱ_k, Δα_k) of one window, summed on the dense patch of coefficients
/// the window's steps touch (their 4ᵐ supports), emitted in ascending index order.
fn window_row(t: &Tensor, samples: &SamplesNd, w: &Window, row: &mut Vec<(usize, f64)>) {
    row.clear();
    let m = t.m();
    let mut steps: Vec<(AxesAt, [f64; MAX_M])> = Vec::with_capacity(w.frames.len());
    let (mut lo, mut hi) = ([usize::MAX; MAX_M], [0usize; MAX_M]);
    for k in w.frames.windows(2) {
        let (p, r) = (samples.alpha_of(k[0]), samples.alpha_of(k[1]));
        let mut mid = [0.0; MAX_M];
        let mut d = [0.0; MAX_M];
        for l in 0..m {
            mid[l] = 0.5 * (p[l] + r[l]);
            d[l] = r[l] - p[l];
        }
        let parts = t.axes_at(&mid[..m]);
        for l in 0..m {
            lo[l] = lo[l].min(parts[l].0);
            hi[l] = hi[l].max(parts[l].0);
        }
        steps.push((parts, d));
    }
    if steps.is_empty() {
        return;
    }
    let mut dims = [0usize; MAX_M];
    let mut pstride = [0usize; MAX_M];
    let mut size = 1;
    for l in (0..m).rev() {
        dims[l] = hi[l] - lo[l] + 4;
        pstride[l] = size;
        size *= dims[l];
    }
    let mut patch = vec![0.0; m * size];
    let mut touched = vec![false; m * size];
    let combos = 1usize << (2 * m);
    for (parts, d) in &steps {
        for (j, &dj) in d.iter().enumerate().take(m) {
            for cb in 0..combos {
                let (mut e, mut v) = (j * size, -dj);
                for (l, (s, b)) in parts.iter().enumerate().take(m) {
                    let a = (cb >> (2 * (m - 1 - l))) & 3;
                    e += (s - lo[l] + a) * pstride[l];
                    v *= b[a];
                }
                patch[e] += v;
                touched[e] = true;
            }
        }
    }
    for j in 0..m {
        for e in 0..size {
            if touched[j * size + e] {
                let mut global = j * t.block;
                for l in 0..m {
                    global += (lo[l] + (e / pstride[l]) % dims[l]) * t.strides[l];
                }
                row.push((global, patch[j * size + e]));
            }
        }
    }
}

/// Contiguous blocks of at most `len` samples of one run.
fn blocks(samples: &SamplesNd, len: usize) -> Vec<(usize, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for p in 0..samples.len() {
        let last = p + 1 == samples.len() || !samples.consecutive(p);
        if last || p + 1 - start >= len {
            out.push((start, p + 1));
            start = p + 1;
        }
    }
    out
}

/// The windows of the position domain and their blocks (see the planar module).
fn cut_windows(
    samples: &SamplesNd,
    settings: &SmoothSettings,
) -> (Vec<Window>, Vec<(usize, usize)>) {
    let mut windows = Vec::new();
    let mut blk = Vec::new();
    let n = samples.len();
    let mut run_start = 0;
    while run_start < n {
        let mut run_end = run_start;
        while samples.consecutive(run_end) {
            run_end += 1;
        }
        let mut block_start = windows.len();
        let mut block_frames = 0usize;
        let mut k = run_start;
        loop {
            let mut frames = vec![k];
            let mut j = k;
            while j + settings.stride <= run_end
                && samples.time[j + settings.stride] - samples.time[k] <= settings.window_s + 1e-9
            {
                j += settings.stride;
                frames.push(j);
            }
            if frames.len() < 3 || samples.time[j] - samples.time[k] < 0.75 * settings.window_s {
                break;
            }
            let (p0, p1) = (samples.pose[k], samples.pose[j]);
            let (s, c) = p0[2].sin_cos();
            let (dx, dy) = (p1[0] - p0[0], p1[1] - p0[1]);
            windows.push(Window {
                frames,
                measured: [c * dx + s * dy, -s * dx + c * dy, p1[2] - p0[2]],
            });
            block_frames += j - k;
            if block_frames >= settings.block_frames {
                blk.push((block_start, windows.len()));
                block_start = windows.len();
                block_frames = 0;
            }
            k = j;
        }
        if windows.len() > block_start {
            blk.push((block_start, windows.len()));
        }
        run_start = run_end + 1;
    }
    (windows, blk)
}

/// The correction c_w = z(Π_k exp ζ_k) − Σ_k ζ_k of every window at `coef`.
fn corrections(
    tensor: &Tensor,
    samples: &SamplesNd,
    windows: &[Window],
    coef: &[DVector<f64>; 3],
) -> Vec<[f64; 3]> {
    windows
        .par_iter()
        .map(|w| {
            let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
            let mut sum = [0.0; 3];
            let m = tensor.m();
            let mut row = Vec::with_capacity(m << (2 * m));
            let (mut mid, mut d) = ([0.0; MAX_M], [0.0; MAX_M]);
            for k in w.frames.windows(2) {
                let (p, q) = (samples.alpha_of(k[0]), samples.alpha_of(k[1]));
                for l in 0..m {
                    mid[l] = 0.5 * (p[l] + q[l]);
                    d[l] = q[l] - p[l];
                }
                row.clear();
                tensor.design_row(&mid[..m], &d[..m], &mut row);
                let z = [0, 1, 2].map(|i| row.iter().map(|&(a, v)| v * coef[i][a]).sum::<f64>());
                for i in 0..3 {
                    sum[i] += z[i];
                }
                let step = geoswim_core::se2::exp(&nalgebra::Vector3::new(z[0], z[1], z[2]));
                let (s, c) = th.sin_cos();
                x += c * step.translation.x - s * step.translation.y;
                y += s * step.translation.x + c * step.translation.y;
                th += z[2];
            }
            [x - sum[0], y - sum[1], th - sum[2]]
        })
        .collect()
}

/// The smooth fit in m shape variables: coefficients, their covariance and the chosen
/// penalties (see the module documentation).
#[derive(Debug, Clone)]
pub struct SmoothConnectionNd {
    pub(super) tensor: Tensor,
    /// Coefficients per component, `(j, a₁, …, a_m)` at j·nᵐ + Σ_l a_l n^{m−1−l}.
    pub(super) coef: [DVector<f64>; 3],
    /// Block-sandwich covariance of the coefficients per component (shared: the bootstrap's
    /// perturbed copies of a fit keep it, 3 p² numbers).
    pub(super) cov: std::sync::Arc<[DMatrix<f64>; 3]>,
    /// The penalties chosen by cross-validation, λ_i (absolute).
    pub lambda: [f64; 3],
    /// Cross-validated mean squared prediction error per component at the chosen λ.
    pub cv_mse: [f64; 3],
    /// The cross-validation curve: (λ, mean squared prediction error per component).
    pub cv_curve: Vec<(f64, [f64; 3])>,
    /// Per-frame velocity residual RMS per component of the final fit, e_p = ξ_p + A(α_p) α̇_p
    /// (the noise of one predicted frame).
    pub residual_rms: [f64; 3],
    /// Variance inflation of the serially correlated per-frame residuals,
    /// f = Σ_blocks (Σ e)² / Σ e² (n_eff of a node = samples / f).
    pub inflation: [f64; 3],
    /// The domain actually fitted (see [`SmoothSettings::domain`]).
    pub domain: Domain,
    /// Number of position-domain windows (0 in the velocity domain).
    pub n_windows: usize,
    /// RMS of the regression's own residuals per component (windows: body lengths and rad per
    /// window; velocity: the same as `residual_rms`).
    pub fit_residual_rms: [f64; 3],
    /// Number of covariance blocks.
    pub n_blocks: usize,
    /// Number of samples fitted.
    pub n_samples: usize,
    /// Per cell of the basis (segmentsᵐ, C order): the number of samples and the upper
    /// triangle (row-major) of Σ Δα Δαᵀ of the window chords whose midpoints lie in the cell,
    /// 1 + m(m + 1)/2 numbers per cell, flat (for m = 2: n, Σ Δα₁², Σ Δα₁Δα₂, Σ Δα₂² at
    /// `[4 (c₁ · segments + c₂)…]`); empty for a fit read back from its parts. Where the data
    /// are and which way they move, for the fit's own support
    /// ([`super::EmpiricalField::fit_support`], [`SmoothConnectionNd::node_support`]).
    pub cell_data: Vec<f64>,
    /// RMS chord component per axis over the whole log, s_l (the direction test's scale; NaN
    /// for a fit read back from its parts).
    pub chord_scale: Vec<f64>,
    /// Scale of each row of A over the data, S_i = √(mean_p ‖Â_i·(α_p)‖²) (NaN for a fit read
    /// back from its parts).
    pub scale: [f64; 3],
    /// Settings used.
    pub settings: SmoothSettings,
}

/// Value, gradient and standard errors of the smooth A at one shape (m shape variables).
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothValueNd {
    /// A (3 × m, row-major).
    pub a: Vec<f64>,
    /// ∂A_rj/∂α_l at `gradient[(r * m + j) * m + l]`.
    pub gradient: Vec<f64>,
    /// Standard errors of A (3 × m, row-major).
    pub stderr: Vec<f64>,
    /// DA of every pair (i, j), i < j, lexicographic: −(∂A_j/∂α_i − ∂A_i/∂α_j) + [A_i, A_j].
    pub ccf: Vec<[f64; 3]>,
    /// Standard errors of DA: the curl's exactly, the bracket's by the delta method.
    pub ccf_stderr: Vec<[f64; 3]>,
}

impl SmoothConnectionNd {
    /// Shape variables m.
    pub fn m(&self) -> usize {
        self.tensor.m()
    }

    /// Segments per axis.
    pub fn segments(&self) -> usize {
        self.tensor.axes[0].segments
    }

    /// Coefficients per component, p = m (segments + 3)ᵐ.
    pub fn n_coefficients(&self) -> usize {
        self.tensor.p()
    }

    /// (lo, h) of the basis per axis.
    pub fn basis(&self) -> Vec<(f64, f64)> {
        self.tensor.axes.iter().map(|b| (b.lo, b.h)).collect()
    }

    /// The coefficients of component i.
    pub fn coefficients(&self, i: usize) -> &[f64] {
        self.coef[i].as_slice()
    }

    /// The coefficient covariance of component i (p × p).
    pub fn covariance(&self, i: usize) -> &DMatrix<f64> {
        &self.cov[i]
    }

    /// A without standard errors: `a` (3 × m, row-major).
    pub fn eval_a(&self, alpha: &[f64]) -> Vec<f64> {
        let m = self.m();
        // The design row of α̇ = (−1, …, −1) holds the basis products Π_l B_{a_l}(α_l)
        // themselves, column j's 4ᵐ of them at j·4ᵐ…
        let mut row = Vec::with_capacity(m << (2 * m));
        self.tensor.design_row(alpha, &[-1.0; MAX_M][..m], &mut row);
        let mut a = vec![0.0; 3 * m];
        for i in 0..3 {
            for (j, col) in row.chunks_exact(1 << (2 * m)).enumerate() {
                a[i * m + j] = col.iter().map(|&(o, w)| w * self.coef[i][o]).sum();
            }
        }
        a
    }

    /// A, its gradient, DA of every pair and their standard errors at α.
    pub fn eval(&self, alpha: &[f64]) -> SmoothValueNd {
        let m = self.m();
        let loc = self.tensor.local(alpha, true);
        let nb = loc.off.len();
        let block = self.tensor.block;
        let mut v = SmoothValueNd {
            a: vec![0.0; 3 * m],
            gradient: vec![0.0; 3 * m * m],
            stderr: vec![0.0; 3 * m],
            ccf: Vec::new(),
            ccf_stderr: Vec::new(),
        };
        let quad = |cov: &DMatrix<f64>, ix: &[usize], w: &[f64]| -> f64 {
            let mut s = 0.0;
            for (q, &wq) in w.iter().enumerate() {
                for (r, &wr) in w.iter().enumerate() {
                    s += wq * wr * cov[(ix[q], ix[r])];
                }
            }
            s.max(0.0)
        };
        let mut var = vec![0.0; 3 * m];
        for i in 0..3 {
            let c = &self.coef[i];
            for j in 0..m {
                let ix: Vec<usize> = loc.off.iter().map(|&o| j * block + o).collect();
                v.a[i * m + j] = (0..nb).map(|q| loc.w[q] * c[ix[q]]).sum();
                for l in 0..m {
                    v.gradient[(i * m + j) * m + l] =
                        (0..nb).map(|q| loc.deriv[l][q] * c[ix[q]]).sum();
                }
                var[i * m + j] = quad(&self.cov[i], &ix, &loc.w);
                v.stderr[i * m + j] = var[i * m + j].sqrt();
            }
        }
        let col = |x: &[f64], c: usize| [x[c], x[m + c], x[2 * m + c]];
        for a in 0..m {
            for b in a + 1..m {
                let (ca, cb) = (col(&v.a, a), col(&v.a, b));
                let br = [
                    ca[1] * cb[2] - cb[1] * ca[2],
                    cb[0] * ca[2] - ca[0] * cb[2],
                    0.0,
                ];
                let bv = bracket_variance(ca, cb, col(&var, a), col(&var, b));
                let mut d = [0.0; 3];
                let mut se = [0.0; 3];
                // curl weights: −∂A_b/∂α_a on column b, +∂A_a/∂α_b on column a
                let mut ix: Vec<usize> = loc.off.iter().map(|&o| b * block + o).collect();
                ix.extend(loc.off.iter().map(|&o| a * block + o));
                let mut w: Vec<f64> = loc.deriv[a].iter().map(|x| -x).collect();
                w.extend(loc.deriv[b].iter().copied());
                for r in 0..3 {
                    let g = |j: usize, l: usize| v.gradient[(r * m + j) * m + l];
                    d[r] = -(g(b, a) - g(a, b)) + br[r];
                    se[r] = (quad(&self.cov[r], &ix, &w) + bv[r]).sqrt();
                }
                v.ccf.push(d);
                v.ccf_stderr.push(se);
            }
        }
        v
    }

    /// The predicted body velocity ξ = −A(α) α̇ and its predictive standard deviation per
    /// component, σ_i² = xᵀ Cov(ĉ_i) x + (residual RMS_i)² (x the design row of (α, α̇)).
    pub fn predict(&self, alpha: &[f64], alpha_dot: &[f64]) -> ([f64; 3], [f64; 3]) {
        let mut row = Vec::new();
        self.tensor.design_row(alpha, alpha_dot, &mut row);
        let mut xi = [0.0; 3];
        let mut sd = [0.0; 3];
        for i in 0..3 {
            let mut var = 0.0;
            for &(a, va) in &row {
                xi[i] += va * self.coef[i][a];
                for &(b, vb) in &row {
                    var += va * vb * self.cov[i][(a, b)];
                }
            }
            sd[i] = (var.max(0.0) + self.residual_rms[i].powi(2)).sqrt();
        }
        (xi, sd)
    }

    fn cell_of(&self, alpha: &[f64]) -> usize {
        let seg = self.segments();
        self.tensor.axes.iter().zip(alpha).fold(0, |acc, (b, &x)| {
            acc * seg + (((x - b.lo) / b.h).floor().max(0.0) as usize).min(seg - 1)
        })
    }

    /// Fills `cell_data`, `chord_scale` and `scale` from the samples.
    fn locate_data(&mut self, samples: &SamplesNd) {
        let m = self.m();
        let seg = self.segments();
        let width = 1 + m * (m + 1) / 2;
        let mut dts: Vec<f64> = samples
            .time
            .windows(2)
            .map(|w| w[1] - w[0])
            .filter(|d| d.is_finite() && *d > 0.0)
            .collect();
        let mid = dts.len() / 2;
        let dt = if dts.is_empty() {
            1.0 / 120.0
        } else {
            *dts.select_nth_unstable_by(mid, f64::total_cmp).1
        };
        let lag = ((self.settings.window_s / dt).round() as usize).max(1);
        // Cells, Σ Δα_l² and the chord count over fixed chunks of samples in parallel, summed
        // in chunk order (the same sums on any number of threads).
        const CHUNK: usize = 1 << 16;
        let n = samples.len();
        let parts: Vec<(Vec<f64>, Vec<f64>, f64)> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|c| {
                let mut cells = vec![0.0; seg.pow(m as u32) * width];
                let mut chord2 = vec![0.0; m];
                let mut chords = 0.0;
                for p in c * CHUNK..((c + 1) * CHUNK).min(n) {
                    let a = samples.alpha_of(p);
                    cells[self.cell_of(a) * width] += 1.0;
                    let q = p + lag;
                    if q < n && samples.run_of(q) == samples.run_of(p) {
                        let b = samples.alpha_of(q);
                        let (mut mid, mut d) = ([0.0; MAX_M], [0.0; MAX_M]);
                        for l in 0..m {
                            mid[l] = 0.5 * (a[l] + b[l]);
                            d[l] = b[l] - a[l];
                        }
                        let base = self.cell_of(&mid[..m]) * width + 1;
                        let mut t = 0;
                        for r in 0..m {
                            for c in r..m {
                                cells[base + t] += d[r] * d[c];
                                t += 1;
                            }
                            chord2[r] += d[r] * d[r];
                        }
                        chords += 1.0;
                    }
                }
                (cells, chord2, chords)
            })
            .collect();
        let mut cells = vec![0.0; seg.pow(m as u32) * width];
        let mut chord2 = vec![0.0; m];
        let mut chords = 0.0;
        for (c, g, k) in &parts {
            cells.iter_mut().zip(c).for_each(|(a, b)| *a += b);
            chord2.iter_mut().zip(g).for_each(|(a, b)| *a += b);
            chords += k;
        }
        let stride = (n / 20_000).max(1);
        let picked: Vec<usize> = (0..n).step_by(stride).collect();
        let rows: Vec<[f64; 3]> = picked
            .par_iter()
            .map(|&p| {
                let a = self.eval_a(samples.alpha_of(p));
                [0, 1, 2].map(|i| a[i * m..(i + 1) * m].iter().map(|x| x * x).sum::<f64>())
            })
            .collect();
        let (mut sum, mut count) = ([0.0; 3], 0.0);
        for r in &rows {
            for (s, v) in sum.iter_mut().zip(r) {
                *s += v;
            }
            count += 1.0;
        }
        self.cell_data = cells;
        self.chord_scale = chord2
            .iter()
            .map(|s| {
                if chords > 0.0 {
                    (s / chords).sqrt()
                } else {
                    f64::NAN
                }
            })
            .collect();
        self.scale = sum.map(|s| {
            if count > 0.0 {
                (s / count).sqrt()
            } else {
                f64::NAN
            }
        });
    }

    /// The samples within two segments of α along every axis and their chords' Gram matrix
    /// Σ Δα Δαᵀ (m × m), from `cell_data` (None for a fit without that record).
    pub fn data_near(&self, alpha: &[f64]) -> Option<(f64, DMatrix<f64>)> {
        let m = self.m();
        let seg = self.segments();
        let width = 1 + m * (m + 1) / 2;
        if self.cell_data.len() != seg.pow(m as u32) * width {
            return None;
        }
        let mut spans = Vec::with_capacity(m);
        for (b, &x) in self.tensor.axes.iter().zip(alpha) {
            let lo = ((x - 2.0 * b.h - b.lo) / b.h).floor().max(0.0);
            let hi = (((x + 2.0 * b.h - b.lo) / b.h).ceil() - 1.0).min(seg as f64 - 1.0);
            if lo > hi {
                return Some((0.0, DMatrix::zeros(m, m)));
            }
            spans.push((lo as usize, hi as usize));
        }
        let mut sum = vec![0.0; width];
        let mut idx: Vec<usize> = spans.iter().map(|s| s.0).collect();
        loop {
            let cell = idx.iter().fold(0, |acc, &c| acc * seg + c);
            for (s, v) in sum
                .iter_mut()
                .zip(&self.cell_data[cell * width..(cell + 1) * width])
            {
                *s += v;
            }
            // next multi-index (last axis fastest)
            let mut l = m;
            loop {
                if l == 0 {
                    let mut g = DMatrix::zeros(m, m);
                    let mut t = 1;
                    for r in 0..m {
                        for c in r..m {
                            g[(r, c)] = sum[t];
                            g[(c, r)] = sum[t];
                            t += 1;
                        }
                    }
                    return Some((sum[0], g));
                }
                l -= 1;
                if idx[l] < spans[l].1 {
                    idx[l] += 1;
                    break;
                }
                idx[l] = spans[l].0;
            }
        }
    }

    /// The direction test's rcond at α: rcond(D⁻¹ G D⁻¹), G the chords' Gram matrix near α and
    /// D = diag(`chord_scale`), with the number of samples near α (None without the record).
    pub fn reach(&self, alpha: &[f64]) -> Option<(f64, f64)> {
        let (near, mut g) = self.data_near(alpha)?;
        let m = self.m();
        for r in 0..m {
            for c in 0..m {
                let s = self.chord_scale[r] * self.chord_scale[c];
                g[(r, c)] = if s > 0.0 { g[(r, c)] / s } else { 0.0 };
            }
        }
        Some((near, rcond(&g)))
    }

    /// The fit's own support at α (module documentation): `Supported`, `TooFewSamples`,
    /// `LowRcond` (the path does not move in every direction there) or `Imprecise` (a ±2 se
    /// interval wider than half its row's scale); with the samples near α and the rcond.
    pub fn node_support(&self, alpha: &[f64], k_min: usize) -> (Support, f64, f64) {
        let Some((near, rc)) = self.reach(alpha) else {
            return (Support::TooFewSamples, 0.0, 0.0);
        };
        if near < k_min.max(unknowns(self.m())) as f64 {
            return (Support::TooFewSamples, near, rc);
        }
        if rc < super::EmpiricalField::MIN_REACH_RCOND {
            return (Support::LowRcond, near, rc);
        }
        let v = self.eval(alpha);
        let m = self.m();
        let precise = self.scale.iter().all(|s| s.is_finite() && *s > 0.0)
            && (0..3).all(|i| {
                (0..m).all(|j| {
                    2.0 * v.stderr[i * m + j]
                        <= super::EmpiricalField::MAX_RELATIVE_HALF_WIDTH * self.scale[i]
                })
            });
        if precise {
            (Support::Supported, near, rc)
        } else {
            (Support::Imprecise, near, rc)
        }
    }

    /// The smooth fit on the n^m grid of `settings.grid` nodes per axis over `range` (None:
    /// the samples' bounding box), with the fit's own support ([`Self::node_support`]); `k`
    /// is the number of samples near the node, `radius` two segments (the reach), `n_eff`
    /// k over the global variance inflation.
    pub fn to_grid(
        &self,
        samples: &SamplesNd,
        settings: &EmpiricalSettings,
        range: Option<&[(f64, f64)]>,
    ) -> Result<EmpiricalConnectionNd> {
        settings.validate()?;
        let m = self.m();
        if samples.m != m {
            return Err(Error::invalid(
                "samples",
                format!("{} shape variables for a fit of {m}", samples.m),
            ));
        }
        let n = settings.grid;
        let points = (0..m)
            .try_fold(1usize, |a, _| a.checked_mul(n))
            .filter(|&p| p <= super::knn_nd::MAX_NODES)
            .ok_or_else(|| {
                Error::invalid(
                    "grid",
                    format!(
                        "{n}^{m} nodes is more than {}; use fewer nodes per axis",
                        super::knn_nd::MAX_NODES
                    ),
                )
            })?;
        let ranges = ranges_of(samples, range)?;
        let axes = geoswim_core::ShapeGrid::uniform_ranges(n, &ranges)?
            .axes()
            .to_vec();
        let k_min = settings.k_min.max(unknowns(m));
        let reach = 2.0 * self.tensor.axes.iter().map(|b| b.h).fold(0.0, f64::max);
        let mut out = EmpiricalConnectionNd {
            m,
            axes,
            nodes: Vec::new(),
            settings: *settings,
            k_min,
            n_samples: samples.len(),
        };
        out.nodes = (0..points)
            .into_par_iter()
            .map(|q| {
                let alpha = out.point(q);
                let (support, near, rc) = self.node_support(&alpha, k_min);
                let k = near as usize;
                if support != Support::Supported {
                    return NodeFitNd::unsupported(m, support, k, reach, rc);
                }
                let v = self.eval(&alpha);
                let mut fit = NodeFitNd::unsupported(m, Support::Supported, k, reach, rc);
                fit.a = v.a;
                fit.gradient = v.gradient;
                fit.stderr = v.stderr;
                fit.ccf = v.ccf;
                fit.ccf_stderr = v.ccf_stderr;
                fit.residual_rms = self.residual_rms;
                fit.n_eff = [0, 1, 2].map(|i| near / self.inflation[i]);
                fit
            })
            .collect();
        Ok(out)
    }
}

/// Fits the smooth empirical connection in m = `samples.m` shape variables (module
/// documentation) on the box `range` (one (lo, hi) per variable; None: `settings.range` for
/// m = 2, else the samples' bounding box). Refuses a basis of more than [`MAX_UNKNOWNS`]
/// unknowns, naming m, the segments and the count.
pub fn fit_smooth_nd(
    samples: &SamplesNd,
    settings: &SmoothSettings,
    range: Option<&[(f64, f64)]>,
) -> Result<SmoothConnectionNd> {
    settings.validate()?;
    samples.check()?;
    let m = samples.m;
    let count = smooth_unknowns(m, settings.segments);
    if count.is_none_or(|c| c > MAX_UNKNOWNS) {
        let count = count.map_or("more than usize::MAX".to_string(), |c| c.to_string());
        return Err(Error::invalid(
            "segments",
            format!(
                "a smooth fit in {m} shape variables with {} segments per axis has 3·m·(segments \
                 + 3)^m = {count} unknowns, more than {MAX_UNKNOWNS}; use fewer segments (the \
                 default for m = {m} is {}) or --method knn",
                settings.segments,
                default_segments(m)
            ),
        ));
    }
    let range: Vec<(f64, f64)> = match (range, settings.range) {
        (Some(r), _) => r.to_vec(),
        (None, Some(r)) if m == 2 => r.to_vec(),
        (None, _) => ranges_of(samples, None)?,
    };
    if range.len() != m {
        return Err(Error::invalid(
            "range",
            format!("{} ranges for {m} shape variables", range.len()),
        ));
    }
    let tensor = Tensor::new(
        range
            .iter()
            .map(|&(lo, hi)| Basis {
                lo,
                h: (hi - lo) / settings.segments as f64,
                segments: settings.segments,
            })
            .collect(),
    );
    let p = tensor.p();
    let k = settings.folds;
    let pen = penalty(&tensor);
    let frame_blocks = blocks(samples, settings.block_frames);
    let velocity = VelocityObs {
        tensor: &tensor,
        samples,
    };
    let (windows, window_blocks) = if settings.domain == Domain::Position && samples.has_poses() {
        cut_windows(samples, settings)
    } else {
        (Vec::new(), Vec::new())
    };
    let position = windows.len() >= MIN_WINDOWS && window_blocks.len() >= k;
    let rows = if position {
        window_rows(&tensor, samples, &windows)
    } else {
        Vec::new()
    };
    let lambdas_for = |total: &Normal| -> (Vec<f64>, f64) {
        let xtx_trace: f64 = (0..p).map(|d| total.xtx[d * p + d]).sum();
        let scale = xtx_trace / pen.trace();
        let ridge = 1e-9 * xtx_trace / p as f64;
        let lambdas = (0..settings.n_lambda)
            .map(|t| {
                let (lo, hi) = settings.log_lambda;
                let x = if settings.n_lambda == 1 {
                    hi
                } else {
                    lo + (hi - lo) * t as f64 / (settings.n_lambda - 1) as f64
                };
                10f64.powf(x) * scale
            })
            .collect();
        (lambdas, ridge)
    };
    let mut correction = vec![[0.0; 3]; windows.len()];
    let mut design: Option<Vec<Vec<f64>>> = None;
    let passes = if position { settings.passes } else { 1 };
    let mut lambda = [0.0; 3];
    type Curve = Vec<(f64, [f64; 3])>;
    type Stats = ([Vec<f64>; 3], [f64; 3], [f64; 3]);
    let mut fitted: Option<(Solution, [f64; 3], Curve, Stats)> = None;
    for pass in 0..passes {
        let pos = PositionObs {
            rows: &rows,
            windows: &windows,
            correction: &correction,
        };
        let (obs, blk): (&dyn Observations, &[(usize, usize)]) = if position {
            (&pos, &window_blocks)
        } else {
            (&velocity, &frame_blocks)
        };
        let mut folds = accumulate(obs, blk, p, k, design.is_none());
        match &design {
            Some(d) => {
                for (f, x) in folds.iter_mut().zip(d) {
                    f.xtx.clone_from(x);
                }
            }
            None => design = Some(folds.iter().map(|f| f.xtx.clone()).collect()),
        }
        let total = sum_folds(&folds, p);
        let (lambdas, ridge) = lambdas_for(&total);
        let last = pass + 1 == passes;
        let mut cv_mse = [0.0; 3];
        let mut curve = Vec::new();
        if pass == 0 || last {
            let candidates: Vec<f64> = if last {
                lambdas
            } else {
                lambdas.iter().copied().step_by(4).collect()
            };
            let (best, c) = cross_validate(&folds, &total, &pen, &candidates, ridge)?;
            lambda = best.map(|b| candidates[b.1]);
            cv_mse = best.map(|b| b.0);
            curve = c;
        }
        let (coef, hinv) = solve_all(&total, &pen, lambda, ridge, last)?;
        if last {
            // The covariance from the regression's own residuals at the final correction.
            let stats = residual_stats(obs, blk, &coef, p, true);
            fitted = Some(((coef, hinv), cv_mse, curve, stats));
        } else {
            let c3 = [coef[0].clone(), coef[1].clone(), coef[2].clone()];
            correction = corrections(&tensor, samples, &windows, &c3);
        }
    }
    let Some(((coef, hinv), cv_mse, cv_curve, (omega, ee, be))) = fitted else {
        return Err(Error::data("samples", "the smooth fit made no pass"));
    };
    let blk = if position {
        &window_blocks
    } else {
        &frame_blocks
    };
    let n_obs = if position {
        windows.len()
    } else {
        samples.len()
    } as f64;
    let g = blk.len() as f64;
    let small = if g > 1.0 { g / (g - 1.0) } else { 1.0 };
    let infl = |ee: [f64; 3], be: [f64; 3]| {
        [0, 1, 2].map(|i| {
            if ee[i] > 0.0 {
                (be[i] / ee[i]).max(1.0)
            } else {
                1.0
            }
        })
    };
    let fit_inflation = infl(ee, be);
    let cov: Vec<DMatrix<f64>> = (0..3)
        .into_par_iter()
        .map(|i| {
            let sigma2 = ee[i] / n_obs;
            let omega = DMatrix::from_row_slice(p, p, &omega[i]) * small
                + &pen * (lambda[i] * fit_inflation[i] * sigma2);
            &hinv[i] * omega * &hinv[i]
        })
        .collect();
    let fit_residual_rms = ee.map(|e| (e / n_obs).sqrt());
    let (residual_rms, inflation) = if position {
        let (_, ve, vb) = residual_stats(&velocity, &frame_blocks, &coef, p, false);
        (ve.map(|e| (e / samples.len() as f64).sqrt()), infl(ve, vb))
    } else {
        (fit_residual_rms, fit_inflation)
    };
    let mut fit = SmoothConnectionNd {
        tensor,
        coef: [coef[0].clone(), coef[1].clone(), coef[2].clone()],
        cov: std::sync::Arc::new(
            <[DMatrix<f64>; 3]>::try_from(cov)
                .map_err(|_| Error::data("samples", "the smooth fit made no covariance"))?,
        ),
        lambda,
        cv_mse,
        cv_curve,
        residual_rms,
        inflation,
        domain: if position {
            Domain::Position
        } else {
            Domain::Velocity
        },
        n_windows: if position { windows.len() } else { 0 },
        fit_residual_rms,
        n_blocks: blk.len(),
        n_samples: samples.len(),
        cell_data: Vec::new(),
        chord_scale: Vec::new(),
        scale: [f64::NAN; 3],
        settings: *settings,
    };
    fit.locate_data(samples);
    Ok(fit)
}
