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

use super::{EmpiricalConnection, EmpiricalSettings, NodeFit, Samples, Support, rcond_2x2};
use crate::error::{Error, Result};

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
}

impl Default for SmoothSettings {
    /// 12 segments, 5 folds, blocks of 240 frames, λ over 10⁻⁶…10⁴ × tr(XᵀX)/tr(P) in 21 steps.
    fn default() -> Self {
        SmoothSettings {
            segments: 12,
            folds: 5,
            block_frames: 240,
            log_lambda: (-6.0, 4.0),
            n_lambda: 21,
            range: None,
        }
    }
}

impl SmoothSettings {
    fn validate(&self) -> Result<()> {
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
struct Basis {
    lo: f64,
    h: f64,
    segments: usize,
}

impl Basis {
    fn n(&self) -> usize {
        self.segments + 3
    }

    /// First basis index and the values and derivatives of the four non-zero functions at x
    /// (the end segments are extended polynomially outside [lo, hi]).
    fn eval(&self, x: f64) -> (usize, [f64; 4], [f64; 4]) {
        let t = (x - self.lo) / self.h;
        let s = (t.floor().max(0.0) as usize).min(self.segments - 1);
        let u = t - s as f64;
        let v = 1.0 - u;
        let b = [
            v * v * v / 6.0,
            (3.0 * u * u * u - 6.0 * u * u + 4.0) / 6.0,
            (-3.0 * u * u * u + 3.0 * u * u + 3.0 * u + 1.0) / 6.0,
            u * u * u / 6.0,
        ];
        let d = [
            -0.5 * v * v / self.h,
            (1.5 * u * u - 2.0 * u) / self.h,
            (-1.5 * u * u + u + 0.5) / self.h,
            0.5 * u * u / self.h,
        ];
        (s, b, d)
    }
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
    /// Residual RMS per component of the final fit.
    pub residual_rms: [f64; 3],
    /// Variance inflation of the serially correlated residuals, f = Σ_blocks (Σ e)² / Σ e².
    pub inflation: [f64; 3],
    /// Number of covariance blocks.
    pub n_blocks: usize,
    /// Number of samples fitted.
    pub n_samples: usize,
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
struct Normal {
    xtx: Vec<f64>,
    xty: [Vec<f64>; 3],
    yty: [f64; 3],
    count: usize,
}

impl Normal {
    fn new(p: usize) -> Self {
        Normal {
            xtx: vec![0.0; p * p],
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

/// Contiguous blocks of at most `len` samples of one run: (start, end) pairs.
fn blocks(samples: &Samples, len: usize) -> Vec<(usize, usize)> {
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

/// The second-difference penalty P (p × p) over both coefficient grids.
fn penalty(n: usize) -> DMatrix<f64> {
    let p = 2 * n * n;
    let mut m = DMatrix::<f64>::zeros(p, p);
    let d2 = [1.0, -2.0, 1.0];
    for j in 0..2 {
        let id = |a: usize, b: usize| j * n * n + a * n + b;
        for fixed in 0..n {
            for start in 0..n.saturating_sub(2) {
                // Along α₁ (a varies) and along α₂ (b varies).
                for along in 0..2 {
                    let ix: Vec<usize> = (0..3)
                        .map(|t| {
                            if along == 0 {
                                id(start + t, fixed)
                            } else {
                                id(fixed, start + t)
                            }
                        })
                        .collect();
                    for r in 0..3 {
                        for c in 0..3 {
                            m[(ix[r], ix[c])] += d2[r] * d2[c];
                        }
                    }
                }
            }
        }
    }
    m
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

/// Fits the smooth empirical connection (see the module documentation).
pub fn fit_smooth(samples: &Samples, settings: &SmoothSettings) -> Result<SmoothConnection> {
    settings.validate()?;
    samples.check()?;
    let range = match settings.range {
        Some(r) => r,
        None => super::bounding_box(samples)?,
    };
    let basis = [0, 1].map(|i| Basis {
        lo: range[i].0,
        h: (range[i].1 - range[i].0) / settings.segments as f64,
        segments: settings.segments,
    });
    let n = basis[0].n();
    let p = 2 * n * n;
    let k = settings.folds;
    let blk = blocks(samples, settings.block_frames);
    // Per-fold normal equations, accumulated in parallel over chunks of blocks.
    let chunk = blk
        .len()
        .div_ceil(rayon::current_num_threads().max(1) * 4)
        .max(1);
    let folds: Vec<Normal> = blk
        .par_chunks(chunk)
        .enumerate()
        .map(|(ci, bs)| {
            let mut acc: Vec<Normal> = (0..k).map(|_| Normal::new(p)).collect();
            for (bi, &(s, e)) in bs.iter().enumerate() {
                let f = &mut acc[(ci * chunk + bi) % k];
                for q in s..e {
                    let (idx, val) = design_row(&basis, samples.alpha[q], samples.alpha_dot[q]);
                    for a in 0..32 {
                        let row = idx[a] * p;
                        let va = val[a];
                        for b in a..32 {
                            f.xtx[row + idx[b]] += va * val[b];
                        }
                    }
                    for i in 0..3 {
                        let y = samples.xi[q][i];
                        for a in 0..32 {
                            f.xty[i][idx[a]] += val[a] * y;
                        }
                        f.yty[i] += y * y;
                    }
                    f.count += 1;
                }
            }
            acc
        })
        .reduce(
            || (0..k).map(|_| Normal::new(p)).collect(),
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(&b) {
                    x.add(y);
                }
                a
            },
        );
    let mut total = Normal::new(p);
    for f in &folds {
        total.add(f);
    }
    let xtx_fold: Vec<DMatrix<f64>> = folds.iter().map(|f| to_matrix(&f.xtx, p)).collect();
    let xtx = to_matrix(&total.xtx, p);
    let pen = penalty(n);
    let scale = xtx.trace() / pen.trace();
    // A tiny ridge keeps coefficients without data (outside the support) determined.
    let ridge = 1e-9 * xtx.trace() / p as f64;
    let lambdas: Vec<f64> = (0..settings.n_lambda)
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
    let solve = |h: &DMatrix<f64>, rhs: &[DVector<f64>]| -> Option<Vec<DVector<f64>>> {
        let ch = h.clone().cholesky()?;
        Some(rhs.iter().map(|r| ch.solve(r)).collect())
    };
    // Cross-validation error per (λ, component), in parallel over (λ, fold).
    let jobs: Vec<(usize, usize)> = (0..lambdas.len())
        .flat_map(|l| (0..k).map(move |f| (l, f)))
        .collect();
    let errs: Vec<Option<[f64; 3]>> = jobs
        .par_iter()
        .map(|&(l, f)| {
            let mut h = &xtx - &xtx_fold[f] + &pen * lambdas[l];
            for d in 0..p {
                h[(d, d)] += ridge;
            }
            let rhs: Vec<DVector<f64>> = (0..3)
                .map(|i| {
                    DVector::from_iterator(
                        p,
                        total.xty[i]
                            .iter()
                            .zip(&folds[f].xty[i])
                            .map(|(a, b)| a - b),
                    )
                })
                .collect();
            let c = solve(&h, &rhs)?;
            let g = &xtx_fold[f];
            Some([0, 1, 2].map(|i| {
                let xy = DVector::from_column_slice(&folds[f].xty[i]);
                folds[f].yty[i] - 2.0 * c[i].dot(&xy) + (g * &c[i]).dot(&c[i])
            }))
        })
        .collect();
    let mut best = [(f64::INFINITY, 0usize); 3];
    let mut cv_curve = Vec::new();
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
        cv_curve.push((lambdas[l], sse.map(|e| e / total.count as f64)));
        for i in 0..3 {
            let mse = sse[i] / total.count as f64;
            if mse < best[i].0 {
                best[i] = (mse, l);
            }
        }
    }
    if best.iter().any(|b| !b.0.is_finite()) {
        return Err(Error::data(
            "samples",
            "the smooth fit's normal equations are singular for every penalty",
        ));
    }
    // Final fits and their inverse Hessians.
    let mut coef: Vec<DVector<f64>> = Vec::new();
    let mut hinv: Vec<DMatrix<f64>> = Vec::new();
    for i in 0..3 {
        let mut h = &xtx + &pen * lambdas[best[i].1];
        for d in 0..p {
            h[(d, d)] += ridge;
        }
        let ch = h.cholesky().ok_or_else(|| {
            Error::data("samples", "the smooth fit's normal equations are singular")
        })?;
        coef.push(ch.solve(&DVector::from_column_slice(&total.xty[i])));
        hinv.push(ch.inverse());
    }
    // Residual block scores s_b = Σ x_p e_p, their outer products (sparse), and f.
    let acc = blk
        .par_chunks(chunk)
        .map(|bs| {
            let mut omega: [Vec<f64>; 3] = [vec![0.0; p * p], vec![0.0; p * p], vec![0.0; p * p]];
            let mut ee = [0.0; 3];
            let mut be = [0.0; 3];
            let mut score = vec![[0.0; 3]; p];
            let mut touched: Vec<usize> = Vec::new();
            let mut mark = vec![false; p];
            for &(s, e) in bs {
                let mut bsum = [0.0; 3];
                for q in s..e {
                    let (idx, val) = design_row(&basis, samples.alpha[q], samples.alpha_dot[q]);
                    let mut r = samples.xi[q];
                    for a in 0..32 {
                        for (i, ri) in r.iter_mut().enumerate() {
                            *ri -= val[a] * coef[i][idx[a]];
                        }
                    }
                    for i in 0..3 {
                        ee[i] += r[i] * r[i];
                        bsum[i] += r[i];
                    }
                    for a in 0..32 {
                        if !mark[idx[a]] {
                            mark[idx[a]] = true;
                            touched.push(idx[a]);
                        }
                        for i in 0..3 {
                            score[idx[a]][i] += val[a] * r[i];
                        }
                    }
                }
                for i in 0..3 {
                    be[i] += bsum[i] * bsum[i];
                }
                for &u in &touched {
                    for &v in &touched {
                        for i in 0..3 {
                            omega[i][u * p + v] += score[u][i] * score[v][i];
                        }
                    }
                }
                for &u in &touched {
                    score[u] = [0.0; 3];
                    mark[u] = false;
                }
                touched.clear();
            }
            (omega, ee, be)
        })
        .reduce(
            || {
                (
                    [vec![0.0; p * p], vec![0.0; p * p], vec![0.0; p * p]],
                    [0.0; 3],
                    [0.0; 3],
                )
            },
            |mut a, b| {
                for i in 0..3 {
                    for (x, y) in a.0[i].iter_mut().zip(&b.0[i]) {
                        *x += y;
                    }
                    a.1[i] += b.1[i];
                    a.2[i] += b.2[i];
                }
                a
            },
        );
    let g = blk.len() as f64;
    let small = if g > 1.0 { g / (g - 1.0) } else { 1.0 };
    let nn = samples.len() as f64;
    let inflation = [0, 1, 2].map(|i| {
        if acc.1[i] > 0.0 {
            (acc.2[i] / acc.1[i]).max(1.0)
        } else {
            1.0
        }
    });
    let cov: Vec<DMatrix<f64>> = (0..3)
        .map(|i| {
            // Noise (block sandwich) plus the smoothing bias in the Bayesian sense (Wahba,
            // Nychka): the prior variance f σ² (λP)⁻ of the penalised directions.
            let sigma2 = acc.1[i] / nn;
            let omega = DMatrix::from_row_slice(p, p, &acc.0[i]) * small
                + &pen * (lambdas[best[i].1] * inflation[i] * sigma2);
            &hinv[i] * omega * &hinv[i]
        })
        .collect();
    Ok(SmoothConnection {
        basis,
        coef: [coef[0].clone(), coef[1].clone(), coef[2].clone()],
        cov: [cov[0].clone(), cov[1].clone(), cov[2].clone()],
        lambda: [0, 1, 2].map(|i| lambdas[best[i].1]),
        cv_mse: [0, 1, 2].map(|i| best[i].0),
        cv_curve,
        residual_rms: [0, 1, 2].map(|i| (acc.1[i] / nn).sqrt()),
        inflation,
        n_blocks: blk.len(),
        n_samples: samples.len(),
        settings: *settings,
    })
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
                near.sort_by(|a, b| a.0.total_cmp(&b.0));
                let k_min = settings.k_min.max(6);
                let mut g = [0.0; 3];
                let mut best = (0.0f64, 0usize, 0.0f64);
                for (n, &(d2, p)) in near.iter().enumerate() {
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
