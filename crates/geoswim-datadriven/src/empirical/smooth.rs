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
    /// the fit falls back to [`Domain::Velocity`] and says so in [`SmoothConnection::domain`].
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

/// Uniform cubic B-spline basis on [lo, hi] with `segments` segments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct Basis {
    pub(super) lo: f64,
    pub(super) h: f64,
    pub(super) segments: usize,
}

impl Basis {
    pub(super) fn n(&self) -> usize {
        self.segments + 3
    }

    /// First basis index and the values of the four non-zero functions at x (the end segments
    /// are extended polynomially outside [lo, hi]).
    pub(super) fn values(&self, x: f64) -> (usize, [f64; 4]) {
        let (s, u) = self.locate(x);
        (s, cubic(u))
    }

    /// [`Basis::values`] and the derivatives of the four functions at x.
    pub(super) fn eval(&self, x: f64) -> (usize, [f64; 4], [f64; 4]) {
        let (s, u) = self.locate(x);
        let v = 1.0 - u;
        let d = [
            -0.5 * v * v / self.h,
            (1.5 * u * u - 2.0 * u) / self.h,
            (-1.5 * u * u + u + 0.5) / self.h,
            0.5 * u * u / self.h,
        ];
        (s, cubic(u), d)
    }

    /// The segment of x and the position u in it (outside [lo, hi]: the end segment's).
    fn locate(&self, x: f64) -> (usize, f64) {
        let t = (x - self.lo) / self.h;
        let s = (t.floor().max(0.0) as usize).min(self.segments - 1);
        (s, t - s as f64)
    }
}

/// The four uniform cubic B-spline pieces at u ∈ [0, 1) of a segment.
fn cubic(u: f64) -> [f64; 4] {
    let v = 1.0 - u;
    [
        v * v * v / 6.0,
        (3.0 * u * u * u - 6.0 * u * u + 4.0) / 6.0,
        (-3.0 * u * u * u + 3.0 * u * u + 3.0 * u + 1.0) / 6.0,
        u * u * u / 6.0,
    ]
}

/// The smooth fit: coefficients, their covariance and the chosen penalties.
#[derive(Debug, Clone)]
pub struct SmoothConnection {
    basis: [Basis; 2],
    /// Coefficients per component, `(j, a, b)` flattened as j·n² + a·n + b.
    coef: [DVector<f64>; 3],
    /// Block-sandwich covariance of the coefficients per component.
    cov: [DMatrix<f64>; 3],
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
    /// Per cell of the basis (segments × segments, `[c₁ · segments + c₂]`): the number of
    /// samples and the Gram sums (Σ Δα₁², Σ Δα₁Δα₂, Σ Δα₂²) of the chords Δα of the shape path
    /// over one window (`window_s`) whose midpoints lie in the cell; empty for a fit
    /// read back from its parts. Where the data are and which way they move, for the fit's own
    /// support ([`super::EmpiricalField::fit_support`]).
    pub cell_data: Vec<[f64; 4]>,
    /// RMS chord component per axis over the whole log (s₁, s₂; NaN for a fit read back from
    /// its parts): the direction test of [`SmoothConnection::data_near`] scales each axis by it.
    pub chord_scale: [f64; 2],
    /// Scale of each row of A over the data, S_i = √(mean_p ‖Â_i·(α_p)‖²) (NaN for a fit read
    /// back from its parts).
    pub scale: [f64; 3],
    /// Settings used.
    pub settings: SmoothSettings,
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

/// Per-fold normal equations.
pub(super) struct Normal {
    pub(super) xtx: Vec<f64>,
    xty: [Vec<f64>; 3],
    yty: [f64; 3],
    count: usize,
}

impl Normal {
    fn new(p: usize) -> Self {
        Self::with_xtx(p, true)
    }

    /// With `xtx` false XᵀX is left empty (a pass that only forms Xᵀy).
    fn with_xtx(p: usize, xtx: bool) -> Self {
        Normal {
            xtx: if xtx { vec![0.0; p * p] } else { Vec::new() },
            xty: [vec![0.0; p], vec![0.0; p], vec![0.0; p]],
            yty: [0.0; 3],
            count: 0,
        }
    }

    fn add(&mut self, other: &Normal) {
        for (a, b) in self.xtx.iter_mut().zip(&other.xtx) {
            *a += b;
        }
        for i in 0..3 {
            for (a, b) in self.xty[i].iter_mut().zip(&other.xty[i]) {
                *a += b;
            }
            self.yty[i] += other.yty[i];
        }
        self.count += other.count;
    }
}

fn to_matrix(v: &[f64], p: usize) -> DMatrix<f64> {
    // Only the upper triangle was accumulated.
    let mut m = DMatrix::<f64>::from_row_slice(p, p, v);
    for r in 0..p {
        for c in 0..r {
            m[(r, c)] = m[(c, r)];
        }
    }
    m
}

/// Cholesky factor of a symmetric positive definite matrix (faer's blocked LLᵀ; None if not
/// positive definite).
pub(super) struct Chol(faer::linalg::solvers::Llt<f64>);

impl Chol {
    fn new(h: &DMatrix<f64>) -> Option<Self> {
        Self::of(&faer::Mat::<f64>::from_fn(h.nrows(), h.ncols(), |i, j| {
            h[(i, j)]
        }))
    }

    fn of(h: &faer::Mat<f64>) -> Option<Self> {
        h.llt(faer::Side::Lower).ok().map(Chol)
    }

    fn solve(&self, rhs: &DVector<f64>) -> DVector<f64> {
        use faer::linalg::solvers::Solve;
        let mut x = faer::Mat::<f64>::from_fn(rhs.len(), 1, |i, _| rhs[i]);
        self.0.solve_in_place(x.as_mut());
        DVector::from_fn(rhs.len(), |i, _| x[(i, 0)])
    }

    fn inverse(&self) -> DMatrix<f64> {
        use faer::linalg::solvers::DenseSolveCore;
        let inv = self.0.inverse();
        DMatrix::from_fn(inv.nrows(), inv.ncols(), |i, j| inv[(i, j)])
    }
}

/// The observations of a linear regression y_q = x_q · c_i + e_q,i shared by the three
/// components: a sparse design row (indices strictly ascending) and the three responses.
pub(super) trait Observations: Sync {
    /// Writes the design row of observation q into `row` (cleared first) and returns y_q.
    fn row(&self, q: usize, row: &mut Vec<(usize, f64)>) -> [f64; 3];
}

/// Per-fold normal equations of the observations, block b in fold b mod k (in parallel).
/// With `xtx` false only Xᵀy and yᵀy are accumulated (XᵀX left zero: the design of a later
/// pass of the position domain is the same, only its responses change).
pub(super) fn accumulate(
    obs: &dyn Observations,
    blk: &[(usize, usize)],
    p: usize,
    k: usize,
    xtx: bool,
) -> Vec<Normal> {
    let chunk = blk
        .len()
        .div_ceil(rayon::current_num_threads().max(1) * 4)
        .max(1);
    blk.par_chunks(chunk)
        .enumerate()
        .map(|(ci, bs)| {
            let mut acc: Vec<Normal> = (0..k).map(|_| Normal::with_xtx(p, xtx)).collect();
            let mut row = Vec::with_capacity(64);
            for (bi, &(s, e)) in bs.iter().enumerate() {
                let f = &mut acc[(ci * chunk + bi) % k];
                for q in s..e {
                    let y = obs.row(q, &mut row);
                    if xtx {
                        for (a, &(ia, va)) in row.iter().enumerate() {
                            let out = &mut f.xtx[ia * p..(ia + 1) * p];
                            for &(ib, vb) in &row[a..] {
                                out[ib] += va * vb;
                            }
                        }
                    }
                    for i in 0..3 {
                        for &(ia, va) in &row {
                            f.xty[i][ia] += va * y[i];
                        }
                        f.yty[i] += y[i] * y[i];
                    }
                    f.count += 1;
                }
            }
            acc
        })
        .reduce(
            || (0..k).map(|_| Normal::with_xtx(p, xtx)).collect(),
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(&b) {
                    x.add(y);
                }
                a
            },
        )
}

pub(super) fn sum_folds(folds: &[Normal], p: usize) -> Normal {
    let mut total = Normal::new(p);
    for f in folds {
        total.add(f);
    }
    total
}

/// Blocked cross-validation over `lambdas`: the best index per component and the curve.
#[allow(clippy::type_complexity)]
pub(super) fn cross_validate(
    folds: &[Normal],
    total: &Normal,
    pen: &DMatrix<f64>,
    lambdas: &[f64],
    ridge: f64,
) -> Result<([(f64, usize); 3], Vec<(f64, [f64; 3])>)> {
    let p = pen.nrows();
    let k = folds.len();
    let xtx = to_matrix(&total.xtx, p);
    let xtx_fold: Vec<DMatrix<f64>> = folds.iter().map(|f| to_matrix(&f.xtx, p)).collect();
    // XᵀX of the other folds, formed once per fold; each job adds its λ P + ridge I.
    let rest: Vec<faer::Mat<f64>> = xtx_fold
        .par_iter()
        .map(|g| faer::Mat::from_fn(p, p, |r, c| xtx[(r, c)] - g[(r, c)]))
        .collect();
    let jobs: Vec<(usize, usize)> = (0..lambdas.len())
        .flat_map(|l| (0..k).map(move |f| (l, f)))
        .collect();
    let errs: Vec<Option<[f64; 3]>> = jobs
        .par_iter()
        .map(|&(l, f)| {
            let (base, lam) = (&rest[f], lambdas[l]);
            let h = faer::Mat::from_fn(p, p, |r, c| {
                let v = base[(r, c)] + pen[(r, c)] * lam;
                if r == c { v + ridge } else { v }
            });
            let ch = Chol::of(&h)?;
            let g = &xtx_fold[f];
            Some([0, 1, 2].map(|i| {
                let rhs = DVector::from_iterator(
                    p,
                    total.xty[i]
                        .iter()
                        .zip(&folds[f].xty[i])
                        .map(|(a, b)| a - b),
                );
                let c = ch.solve(&rhs);
                let xy = DVector::from_column_slice(&folds[f].xty[i]);
                folds[f].yty[i] - 2.0 * c.dot(&xy) + (g * &c).dot(&c)
            }))
        })
        .collect();
    let mut best = [(f64::INFINITY, 0usize); 3];
    let mut curve = Vec::new();
    for l in 0..lambdas.len() {
        let mut sse = [0.0; 3];
        let mut ok = true;
        for f in 0..k {
            match errs[l * k + f] {
                Some(e) => (0..3).for_each(|i| sse[i] += e[i]),
                None => ok = false,
            }
        }
        if !ok {
            continue;
        }
        let mse = sse.map(|e| e / total.count as f64);
        curve.push((lambdas[l], mse));
        for i in 0..3 {
            if mse[i] < best[i].0 {
                best[i] = (mse[i], l);
            }
        }
    }
    if best.iter().any(|b| !b.0.is_finite()) {
        return Err(Error::data(
            "samples",
            "the smooth fit's normal equations are singular for every penalty",
        ));
    }
    Ok((best, curve))
}

/// Coefficients per component and (if asked) the inverse Hessians.
pub(super) type Solution = (Vec<DVector<f64>>, Vec<DMatrix<f64>>);

/// The penalised solutions ĉ_i = (XᵀX + λ_i P + ridge)⁻¹ Xᵀy_i and, if asked, the inverses.
pub(super) fn solve_all(
    total: &Normal,
    pen: &DMatrix<f64>,
    lambda: [f64; 3],
    ridge: f64,
    inverse: bool,
) -> Result<Solution> {
    let p = pen.nrows();
    let xtx = to_matrix(&total.xtx, p);
    let mut coef = Vec::new();
    let mut hinv = Vec::new();
    for i in 0..3 {
        let mut h = &xtx + pen * lambda[i];
        for d in 0..p {
            h[(d, d)] += ridge;
        }
        let ch = Chol::new(&h).ok_or_else(|| {
            Error::data("samples", "the smooth fit's normal equations are singular")
        })?;
        coef.push(ch.solve(&DVector::from_column_slice(&total.xty[i])));
        if inverse {
            hinv.push(ch.inverse());
        }
    }
    Ok((coef, hinv))
}

/// Residual statistics of the observations at `coef`: the block-score outer products
/// Σ_b s_b s_bᵀ (if `scores`), Σ e² and Σ_b (Σ_{q∈b} e_q)², per component.
///
/// The outer products are accumulated on the upper triangle only, the three components of an
/// entry side by side (one cache line, not three p × p matrices), over the coefficients a block
/// touches in ascending order; the lower triangle is the mirror (s_u s_v = s_v s_u exactly).
#[allow(clippy::type_complexity)]
pub(super) fn residual_stats(
    obs: &dyn Observations,
    blk: &[(usize, usize)],
    coef: &[DVector<f64>],
    p: usize,
    scores: bool,
) -> ([Vec<f64>; 3], [f64; 3], [f64; 3]) {
    let chunk = blk
        .len()
        .div_ceil(rayon::current_num_threads().max(1) * 4)
        .max(1);
    let pp = if scores { p * p } else { 0 };
    let (upper, ee, be) = blk
        .par_chunks(chunk)
        .map(|bs| {
            let mut omega = vec![[0.0; 3]; pp];
            let mut ee = [0.0; 3];
            let mut be = [0.0; 3];
            let mut score = vec![[0.0; 3]; if scores { p } else { 0 }];
            let mut touched: Vec<usize> = Vec::new();
            let mut mark = vec![false; if scores { p } else { 0 }];
            let mut row = Vec::with_capacity(64);
            for &(s, e) in bs {
                let mut bsum = [0.0; 3];
                for q in s..e {
                    let mut r = obs.row(q, &mut row);
                    for &(ia, va) in &row {
                        for (i, ri) in r.iter_mut().enumerate() {
                            *ri -= va * coef[i][ia];
                        }
                    }
                    for i in 0..3 {
                        ee[i] += r[i] * r[i];
                        bsum[i] += r[i];
                    }
                    if scores {
                        for &(ia, va) in &row {
                            if !mark[ia] {
                                mark[ia] = true;
                                touched.push(ia);
                            }
                            for i in 0..3 {
                                score[ia][i] += va * r[i];
                            }
                        }
                    }
                }
                for i in 0..3 {
                    be[i] += bsum[i] * bsum[i];
                }
                if scores {
                    touched.sort_unstable();
                    for (t, &u) in touched.iter().enumerate() {
                        let su = score[u];
                        let out = &mut omega[u * p..(u + 1) * p];
                        for &v in &touched[t..] {
                            let sv = score[v];
                            for i in 0..3 {
                                out[v][i] += su[i] * sv[i];
                            }
                        }
                    }
                    for &u in &touched {
                        score[u] = [0.0; 3];
                        mark[u] = false;
                    }
                    touched.clear();
                }
            }
            (omega, ee, be)
        })
        .reduce(
            || (vec![[0.0; 3]; pp], [0.0; 3], [0.0; 3]),
            |mut a, b| {
                for (x, y) in a.0.iter_mut().zip(&b.0) {
                    for i in 0..3 {
                        x[i] += y[i];
                    }
                }
                for i in 0..3 {
                    a.1[i] += b.1[i];
                    a.2[i] += b.2[i];
                }
                a
            },
        );
    let mut omega = [vec![0.0; pp], vec![0.0; pp], vec![0.0; pp]];
    if scores {
        for u in 0..p {
            for v in u..p {
                for (i, o) in omega.iter_mut().enumerate() {
                    o[u * p + v] = upper[u * p + v][i];
                    o[v * p + u] = upper[u * p + v][i];
                }
            }
        }
    }
    (omega, ee, be)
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
    /// The planar view of an m = 2 fit of [`super::fit_smooth_nd`] (the same coefficients,
    /// covariances and record of where the data are).
    fn from_nd(nd: SmoothConnectionNd) -> Self {
        let cell_data = nd
            .cell_data
            .chunks_exact(4)
            .map(|c| [c[0], c[1], c[2], c[3]])
            .collect();
        let basis = [nd.tensor.axes[0], nd.tensor.axes[1]];
        SmoothConnection {
            basis,
            coef: nd.coef,
            cov: nd.cov,
            lambda: nd.lambda,
            cv_mse: nd.cv_mse,
            cv_curve: nd.cv_curve,
            residual_rms: nd.residual_rms,
            inflation: nd.inflation,
            domain: nd.domain,
            n_windows: nd.n_windows,
            fit_residual_rms: nd.fit_residual_rms,
            n_blocks: nd.n_blocks,
            n_samples: nd.n_samples,
            cell_data,
            chord_scale: [nd.chord_scale[0], nd.chord_scale[1]],
            scale: nd.scale,
            settings: nd.settings,
        }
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
            lo: [self.basis[0].lo, self.basis[1].lo],
            h: [self.basis[0].h, self.basis[1].h],
            segments: self.basis[0].segments,
            coef: [0, 1, 2].map(|i| self.coef[i].as_slice().to_vec()),
            cov: [0, 1, 2].map(|i| self.cov[i].transpose().as_slice().to_vec()),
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
        let basis = [0, 1].map(|i| Basis {
            lo: parts.lo[i],
            h: parts.h[i],
            segments: seg,
        });
        Ok(SmoothConnection {
            basis,
            coef: [0, 1, 2].map(|i| DVector::from_column_slice(&parts.coef[i])),
            cov: [0, 1, 2].map(|i| DMatrix::from_row_slice(p, p, &parts.cov[i])),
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
            chord_scale: [f64::NAN; 2],
            scale: [f64::NAN; 3],
            settings: SmoothSettings {
                segments: seg,
                ..Default::default()
            },
        })
    }
}

impl SmoothConnection {
    /// A, its gradient and standard errors at α (defined everywhere; trust it only
    /// inside the support, see [`SmoothConnection::to_grid`]).
    pub fn eval(&self, alpha: [f64; 2]) -> SmoothValue {
        let n = self.basis[0].n();
        let (s1, b1, d1) = self.basis[0].eval(alpha[0]);
        let (s2, b2, d2) = self.basis[1].eval(alpha[1]);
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
            let c = &self.coef[i];
            let cov = &self.cov[i];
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
        let n = self.basis[0].n();
        let (s1, b1, d1) = self.basis[0].eval(alpha[0]);
        let (s2, b2, d2) = self.basis[1].eval(alpha[1]);
        let mut a = [[0.0; 2]; 3];
        let mut g = [[[0.0; 2]; 2]; 3];
        for j in 0..2 {
            for p in 0..4 {
                for q in 0..4 {
                    let idx = j * n * n + (s1 + p) * n + s2 + q;
                    let (w, w1, w2) = (b1[p] * b2[q], d1[p] * b2[q], b1[p] * d2[q]);
                    for i in 0..3 {
                        let c = self.coef[i][idx];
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
        settings.validate()?;
        samples.check()?;
        let grid = super::Grid::new(samples, settings)?;
        let tree = grid.tree(samples)?;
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
        let (idx, val) = design_row(&self.basis, alpha, alpha_dot);
        let mut xi = [0.0; 3];
        let mut sd = [0.0; 3];
        for i in 0..3 {
            let mut var = 0.0;
            for a in 0..32 {
                xi[i] += val[a] * self.coef[i][idx[a]];
                for b in 0..32 {
                    var += val[a] * val[b] * self.cov[i][(idx[a], idx[b])];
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

/// The smooth fit on the grid of `settings` (see [`SmoothConnection::to_grid`]), and the fit itself.
pub fn fit_empirical_smooth(
    samples: &Samples,
    settings: &EmpiricalSettings,
    smooth: &SmoothSettings,
) -> Result<(EmpiricalConnection, SmoothConnection)> {
    let fit = fit_smooth(samples, smooth)?;
    let grid = fit.to_grid(samples, settings)?;
    Ok((grid, fit))
}

/// Parametric bootstrap and linear propagation of the coefficient uncertainty
/// ([`super::optimal`], [`super::holdout`]).
impl SmoothConnection {
    /// Number of coefficients per component, p = 2 (segments + 3)².
    pub fn n_coefficients(&self) -> usize {
        self.coef[0].len()
    }

    /// A square root S_i of each coefficient covariance, S_i S_iᵀ = Cov ĉ_i: the Cholesky factor
    /// of Cov + ε I (ε = 10⁻¹² tr Cov / p, far below any variance that matters), or where that
    /// fails the symmetric eigendecomposition Cov = V Λ Vᵀ, S = V Λ^{1/2} (negative rounding
    /// eigenvalues set to 0): ĉ_i + S_i z, z ~ N(0, I), is one draw of the fit's sampling
    /// distribution.
    pub fn covariance_root(&self) -> [DMatrix<f64>; 3] {
        [0, 1, 2].map(|i| {
            let sym = (&self.cov[i] + self.cov[i].transpose()) * 0.5;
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
    /// along each axis, from [`SmoothConnection::cell_data`] (the cells overlapping that
    /// square): their number and the rcond of D⁻¹ (Σ Δα Δαᵀ) D⁻¹, D = diag(`chord_scale`), the
    /// Gram matrix of the path's chords, each axis scaled by its RMS chord over the log
    /// there (the directions the shape moves in). None
    /// for a fit read back from its parts.
    pub fn data_near(&self, alpha: [f64; 2]) -> Option<(f64, f64)> {
        let seg = self.basis[0].segments;
        if self.cell_data.len() != seg * seg {
            return None;
        }
        let span = |b: &Basis, x: f64| -> Option<(usize, usize)> {
            let lo = ((x - 2.0 * b.h - b.lo) / b.h).floor().max(0.0);
            let hi = (((x + 2.0 * b.h - b.lo) / b.h).ceil() - 1.0).min(seg as f64 - 1.0);
            (lo <= hi).then_some((lo as usize, hi as usize))
        };
        let (Some((a0, a1)), Some((b0, b1))) = (
            span(&self.basis[0], alpha[0]),
            span(&self.basis[1], alpha[1]),
        ) else {
            return Some((0.0, 0.0));
        };
        let mut sum = [0.0; 4];
        for a in a0..=a1 {
            for b in b0..=b1 {
                for (s, v) in sum.iter_mut().zip(&self.cell_data[a * seg + b]) {
                    *s += v;
                }
            }
        }
        // Each axis scaled by its RMS chord over the log, D⁻¹ G D⁻¹: the test asks that the
        // path move in both directions near α about as much as it does on average, whatever the
        // gait's speed ratio between the axes.
        let [s1, s2] = self.chord_scale;
        let g = if s1 > 0.0 && s2 > 0.0 {
            [sum[1] / (s1 * s1), sum[2] / (s1 * s2), sum[3] / (s2 * s2)]
        } else {
            [sum[1], sum[2], sum[3]]
        };
        Some((sum[0], rcond_2x2(g)))
    }

    /// The same fit with coefficients ĉ_i + δ_i (covariance, penalties and residuals kept).
    pub fn perturbed(&self, delta: &[DVector<f64>; 3]) -> SmoothConnection {
        let mut out = self.clone();
        for i in 0..3 {
            out.coef[i] += &delta[i];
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
        let (idx, val) = design_row(&self.basis, alpha, alpha_dot);
        [0, 1, 2].map(|i| (0..32).map(|a| val[a] * delta[i][idx[a]]).sum())
    }
}
