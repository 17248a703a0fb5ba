//! Scores of candidate models in the position domain: fit, ΔBIC, cross-validation over logs,
//! and honest standard errors.
//!
//! - **ΔBIC** = N ln(χ²₁/χ²₀) + p ln N with N = 3 × (number of windows): the windows are
//!   independent draws (their ends are separated by the smoother's width), so N is an honest
//!   sample size — not the many thousand correlated frames — and the ratio form does not depend
//!   on the absolute noise scale.
//! - **Cross-validation**: leave one log out (a single log: its two halves); the held-out χ² of
//!   each fold with the parameters fitted on the others.
//! - **Standard errors**: the larger of a block bootstrap (blocks of consecutive windows of one
//!   log, so that a residual correlated over a cycle is resampled whole) and the leave-one-log-out
//!   jackknife, √((L − 1)/L Σ (θ₍ᵢ₎ − θ̄)²), whose spread also holds what differs between gaits
//!   (extraction bias that depends on the gait).

use rand::RngExt;
use rand::SeedableRng;
use rand::rngs::StdRng;

use super::effects::Effect;
use super::position::{PositionFit, Surrogate, chi2, combined_prediction, fit_effects};
use super::windows::Window;
use crate::error::Result;

/// Windows per bootstrap block.
pub const BLOCK_WINDOWS: usize = 6;

/// A scored model.
#[derive(Debug, Clone)]
pub struct Candidate {
    /// The effects, in order.
    pub effects: Vec<Effect>,
    /// Their parameters fitted on every window.
    pub params: Vec<f64>,
    /// In-sample χ².
    pub chi2: f64,
    /// ΔBIC against the nominal model (negative: better).
    pub delta_bic: f64,
    /// Held-out χ² pooled over the folds.
    pub cv_chi2: f64,
    /// Held-out χ² per fold.
    pub cv_chi2_per_fold: Vec<f64>,
    /// Parameters fitted without each fold.
    pub fold_params: Vec<Vec<f64>>,
    /// Standard error of each parameter (the larger of bootstrap and jackknife).
    pub stderr: Vec<f64>,
    /// Block-bootstrap standard errors.
    pub stderr_bootstrap: Vec<f64>,
    /// Leave-one-log-out jackknife standard errors.
    pub stderr_jackknife: Vec<f64>,
    /// Whether a parameter sits at a bound of its fit range.
    pub at_bound: Vec<bool>,
    /// The fit bounds.
    pub bounds: Vec<(f64, f64)>,
}

/// What every score needs.
pub struct Scorer<'a> {
    /// All windows.
    pub windows: &'a [Window],
    /// The nominal model's prediction of every window.
    pub base: &'a [[f64; 3]],
    /// Fold of each window.
    pub fold: Vec<usize>,
    /// Number of folds.
    pub n_folds: usize,
    /// Bootstrap block of each window.
    pub block: Vec<usize>,
    /// Number of blocks.
    pub n_blocks: usize,
    /// Bootstrap replicates.
    pub replicates: usize,
    /// Seed.
    pub seed: u64,
    /// LM iterations.
    pub max_iterations: usize,
}

impl<'a> Scorer<'a> {
    /// Folds by trial (or, with one trial, by the halves of its time span) and blocks of
    /// [`BLOCK_WINDOWS`] consecutive windows within a fold.
    pub fn new(windows: &'a [Window], base: &'a [[f64; 3]], n_trials: usize) -> Self {
        let fold: Vec<usize> = if n_trials >= 2 {
            windows.iter().map(|w| w.trial).collect()
        } else {
            let t_end = windows.iter().map(|w| w.t[1]).fold(0.0, f64::max);
            windows
                .iter()
                .map(|w| usize::from(w.t[0] >= 0.5 * t_end))
                .collect()
        };
        let n_folds = fold.iter().copied().max().map_or(1, |m| m + 1);
        let mut block = Vec::with_capacity(windows.len());
        let mut b = 0usize;
        let mut count = 0usize;
        for i in 0..windows.len() {
            if i > 0 && (fold[i] != fold[i - 1] || count == BLOCK_WINDOWS) {
                b += 1;
                count = 0;
            }
            block.push(b);
            count += 1;
        }
        Scorer {
            windows,
            base,
            fold,
            n_folds,
            block,
            n_blocks: b + 1,
            replicates: 200,
            seed: 7,
            max_iterations: 30,
        }
    }

    /// Number of residual components (3 per window).
    pub fn n(&self) -> f64 {
        3.0 * self.windows.len() as f64
    }

    /// χ² of a prediction over the windows of `keep`.
    pub fn chi2_of(&self, pred: &[[f64; 3]], keep: &dyn Fn(usize) -> bool) -> f64 {
        chi2(self.windows, pred, keep).0.iter().sum()
    }

    /// Nominal χ² over all windows and per fold.
    pub fn nominal(&self) -> (f64, Vec<f64>) {
        let all = self.chi2_of(self.base, &|_| true);
        let per = (0..self.n_folds)
            .map(|f| self.chi2_of(self.base, &|i| self.fold[i] == f))
            .collect();
        (all, per)
    }

    fn fit(
        &self,
        surrogates: &[&Surrogate],
        bounds: &[(f64, f64)],
        start: &[f64],
        keep: &dyn Fn(usize) -> bool,
        iterations: usize,
    ) -> Result<PositionFit> {
        fit_effects(
            self.windows,
            self.base,
            surrogates,
            bounds,
            start,
            keep,
            iterations,
        )
    }

    /// Fits, cross-validates and bootstraps the model made of `surrogates`.
    pub fn score(
        &self,
        surrogates: &[&Surrogate],
        bounds: &[(f64, f64)],
        start: &[f64],
    ) -> Result<Candidate> {
        let (chi0, _) = self.nominal();
        let full = self.fit(surrogates, bounds, start, &|_| true, self.max_iterations)?;
        let p = full.params.len();
        let n = self.n();
        let delta_bic = n * (full.chi2.max(1e-300) / chi0.max(1e-300)).ln() + p as f64 * n.ln();
        let mut cv_per = Vec::with_capacity(self.n_folds);
        let mut fold_params = Vec::with_capacity(self.n_folds);
        for f in 0..self.n_folds {
            let train = |i: usize| self.fold[i] != f;
            let held = |i: usize| self.fold[i] == f;
            let ff = self.fit(surrogates, bounds, &full.params, &train, 15)?;
            let pred = combined_prediction(self.base, surrogates, &ff.params);
            cv_per.push(self.chi2_of(&pred, &held));
            fold_params.push(ff.params);
        }
        // Jackknife over folds.
        let l = self.n_folds as f64;
        let jack: Vec<f64> = (0..p)
            .map(|j| {
                if self.n_folds < 2 {
                    return 0.0;
                }
                let mean = fold_params.iter().map(|q| q[j]).sum::<f64>() / l;
                ((l - 1.0) / l
                    * fold_params
                        .iter()
                        .map(|q| (q[j] - mean).powi(2))
                        .sum::<f64>())
                .sqrt()
            })
            .collect();
        // Block bootstrap: window weights = multiplicity of their block.
        let mut rng = StdRng::seed_from_u64(self.seed);
        let mut reps: Vec<Vec<f64>> = Vec::with_capacity(self.replicates);
        for _ in 0..self.replicates {
            let mut mult = vec![0usize; self.n_blocks];
            for _ in 0..self.n_blocks {
                mult[rng.random_range(0..self.n_blocks)] += 1;
            }
            // Replicate windows by multiplicity: refit on the weighted set.
            let weighted: Vec<Window> = self
                .windows
                .iter()
                .enumerate()
                .flat_map(|(i, w)| std::iter::repeat_n(w.clone(), mult[self.block[i]]))
                .collect();
            let base: Vec<[f64; 3]> = self
                .windows
                .iter()
                .enumerate()
                .flat_map(|(i, _)| std::iter::repeat_n(self.base[i], mult[self.block[i]]))
                .collect();
            let subs: Vec<Surrogate> = surrogates
                .iter()
                .map(|s| s.resampled(&self.block, &mult))
                .collect();
            let sref: Vec<&Surrogate> = subs.iter().collect();
            let r = fit_effects(&weighted, &base, &sref, bounds, &full.params, &|_| true, 12)?;
            reps.push(r.params);
        }
        let boot: Vec<f64> = (0..p)
            .map(|j| {
                let m = reps.iter().map(|q| q[j]).sum::<f64>() / reps.len().max(1) as f64;
                (reps.iter().map(|q| (q[j] - m).powi(2)).sum::<f64>()
                    / (reps.len().max(2) - 1) as f64)
                    .sqrt()
            })
            .collect();
        let stderr: Vec<f64> = (0..p).map(|j| boot[j].max(jack[j])).collect();
        let at_bound: Vec<bool> = (0..p)
            .map(|j| {
                let (lo, hi) = bounds[j];
                let tol = 1e-3 * (hi - lo);
                full.params[j] <= lo + tol || full.params[j] >= hi - tol
            })
            .collect();
        Ok(Candidate {
            effects: surrogates.iter().map(|s| s.effect()).collect(),
            params: full.params,
            chi2: full.chi2,
            delta_bic,
            cv_chi2: cv_per.iter().sum(),
            cv_chi2_per_fold: cv_per,
            fold_params,
            stderr,
            stderr_bootstrap: boot,
            stderr_jackknife: jack,
            at_bound,
            bounds: bounds.to_vec(),
        })
    }

    /// χ² of the model `surrogates` at fixed parameters (no fit), over all windows and per fold.
    pub fn fixed(&self, surrogates: &[&Surrogate], params: &[f64]) -> (f64, Vec<f64>) {
        let pred = combined_prediction(self.base, surrogates, params);
        let all = self.chi2_of(&pred, &|_| true);
        let per = (0..self.n_folds)
            .map(|f| self.chi2_of(&pred, &|i| self.fold[i] == f))
            .collect();
        (all, per)
    }
}
