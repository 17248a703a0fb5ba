//! The empirical local connection (thesis §4.2, docs/physics.md §5).
//!
//! At a grid node α₀, every sample p near it (offset δ = α_p − α₀, shape
//! velocity α̇_p, measured body velocity ξ_p in body lengths per second and
//! rad/s) gives, for each body component i ∈ {x, y, θ}, one row of
//!
//!   ξ_p,i = J_i1 α̇₁ + J_i2 α̇₂ + ∂J_i1/∂α₁ α̇₁δ₁ + ∂J_i1/∂α₂ α̇₁δ₂ + ∂J_i2/∂α₁ α̇₂δ₁ + ∂J_i2/∂α₂ α̇₂δ₂,
//!
//! solved by least squares; A = −J at the node (ξ = −A α̇).
//!
//! **Neighbourhood (rcond-adaptive kNN).** Take the `k_min` (default 6, the
//! number of unknowns) nearest samples and grow k until the Gram matrix of
//! their shape velocities G = Σ α̇_p α̇_pᵀ has rcond(G) = 1/(‖G‖₁‖G⁻¹‖₁) ≥ τ
//! (default 0.7). Growth stops at `max_radius` (default: the grid spacing) or
//! `k_max`; a node that cannot meet τ there, or whose design matrix is
//! singular, is **unsupported**: masked with its reason, never a number.
//!
//! **Second method.** The reference program's fixed square window: all
//! samples with |δᵢ| ≤ 0.9 hᵢ (hᵢ the grid spacing), the same regression, no
//! rcond test.
//!
//! **Grid compression.** By default the grid spans the bounding box of the
//! samples (the thesis found the worst errors at the edges of the support).
//!
//! **Any number of shape variables.** [`fit_empirical_nd`] (`empirical/knn_nd.rs`) is the same
//! rcond-adaptive regression for m ≥ 1 shape variables, with m + m² unknowns per component (the
//! neighbours needed grow as m + m²; the types here are the 2-D ones).

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix6, Vector6};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::motion::Motion;

mod advice;
mod field;
mod holdout;
mod holdout_nd;
mod knn_nd;
#[cfg(test)]
mod knn_pinned_tests;
mod optimal;
mod smooth;
mod smooth_nd;
pub use advice::{POOR_SUPPORT, excitation_advice};
pub use field::{EmpiricalField, EmpiricalValue};
pub use holdout::{
    HoldoutPrediction, HoldoutSettings, HoldoutSummary, predict_holdout, predict_holdout_field,
};
pub use holdout_nd::{ND_NO_TRAJECTORY, predict_holdout_nd};
pub use knn_nd::{
    EmpiricalConnectionNd, ModelComparisonNd, NodeFitNd, SamplesNd, fit_empirical_nd, unknowns,
};
pub use optimal::{EmpiricalOptimal, OptimalSettings, optimal_with_uncertainty};
pub use smooth::{
    Domain, MIN_WINDOWS, SmoothConnection, SmoothParts, SmoothSettings, SmoothValue,
    fit_empirical_smooth, fit_smooth,
};
pub use smooth_nd::{
    DEFAULT_UNKNOWNS, MAX_UNKNOWNS, SmoothConnectionNd, SmoothValueNd, default_segments,
    fit_smooth_nd, smooth_unknowns,
};

/// Shape-space samples of (α, α̇, ξ), ξ in body lengths per second and rad/s.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Samples {
    /// Shapes α.
    pub alpha: Vec<[f64; 2]>,
    /// Shape velocities α̇ (per second).
    pub alpha_dot: Vec<[f64; 2]>,
    /// Body velocities (v_x/L, v_y/L, ω).
    pub xi: Vec<[f64; 3]>,
    /// Contiguous run of each sample: consecutive samples with the same run id are
    /// consecutive frames of one log (serially correlated). Empty: one run.
    pub segment: Vec<u32>,
    /// Smoothed body pose of each sample (x/L, y/L, θ unwrapped), for the position-domain fit
    /// ([`SmoothSettings::domain`]); empty (or shorter than the samples): not recorded.
    pub pose: Vec<[f64; 3]>,
    /// Time of each sample, seconds (any origin); recorded with `pose`.
    pub time: Vec<f64>,
    /// Whether the next [`Samples::push`] starts a new run.
    new_run: bool,
}

impl Samples {
    /// The usable frames of measured motions (two shape variables).
    pub fn from_motions<'a>(motions: impl IntoIterator<Item = &'a Motion>) -> Result<Self> {
        let mut s = Samples::default();
        for m in motions {
            s.break_run();
            if m.n_shape != 2 {
                return Err(Error::invalid(
                    "shape",
                    format!(
                        "the empirical connection is fitted on 2 shape variables; this recording has {}",
                        m.n_shape
                    ),
                ));
            }
            let times = m.times_s();
            let l = m.body_length_m;
            for k in 0..m.len() {
                let pose = m.pose[k];
                if m.usable(k) && pose.iter().all(|v| v.is_finite()) {
                    let a = m.alpha_at(k);
                    let d = m.alpha_dot_at(k);
                    s.push_with_pose(
                        [a[0], a[1]],
                        [d[0], d[1]],
                        m.body_velocity_model(k),
                        [pose[0] / l, pose[1] / l, pose[2]],
                        times[k],
                    );
                } else {
                    s.break_run();
                }
            }
        }
        Ok(s)
    }

    /// Adds one sample, the frame after the previous one unless [`Samples::break_run`]
    /// was called since.
    pub fn push(&mut self, alpha: [f64; 2], alpha_dot: [f64; 2], xi: [f64; 3]) {
        if self.segment.len() != self.alpha.len() {
            // Filled through the public fields: one run so far.
            self.segment.resize(self.alpha.len(), 0);
        }
        let last = self.segment.last().copied();
        let id = match last {
            None => 0,
            Some(l) if self.new_run => l + 1,
            Some(l) => l,
        };
        self.new_run = false;
        self.alpha.push(alpha);
        self.alpha_dot.push(alpha_dot);
        self.xi.push(xi);
        self.segment.push(id);
    }

    /// Adds one sample with its smoothed body pose (x/L, y/L, θ) and time (seconds), which the
    /// position-domain smooth fit needs (all samples must have them, or none).
    pub fn push_with_pose(
        &mut self,
        alpha: [f64; 2],
        alpha_dot: [f64; 2],
        xi: [f64; 3],
        pose: [f64; 3],
        time: f64,
    ) {
        self.pose.resize(self.alpha.len(), [f64::NAN; 3]);
        self.time.resize(self.alpha.len(), f64::NAN);
        self.push(alpha, alpha_dot, xi);
        self.pose.push(pose);
        self.time.push(time);
    }

    /// Whether every sample has a finite pose and time (the position-domain fit is possible).
    pub fn has_poses(&self) -> bool {
        self.pose.len() == self.len()
            && self.time.len() == self.len()
            && self.pose.iter().all(|p| p.iter().all(|v| v.is_finite()))
            && self.time.iter().all(|t| t.is_finite())
    }

    /// Ends the current run: the next sample is not the frame after the last one
    /// (a gap, an unusable frame, another log).
    pub fn break_run(&mut self) {
        self.new_run = true;
    }

    /// The run id of sample `p` (0 if the runs were never recorded).
    pub fn run_of(&self, p: usize) -> u32 {
        self.segment.get(p).copied().unwrap_or(0)
    }

    /// Whether samples `p` and `p + 1` are consecutive frames of one run.
    pub fn consecutive(&self, p: usize) -> bool {
        p + 1 < self.len() && self.run_of(p) == self.run_of(p + 1)
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.alpha.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.alpha.is_empty()
    }

    pub(crate) fn check(&self) -> Result<()> {
        if self.alpha_dot.len() != self.len()
            || self.xi.len() != self.len()
            || !(self.segment.is_empty() || self.segment.len() == self.len())
        {
            return Err(Error::data(
                "samples",
                "alpha, alpha_dot, xi and segment differ in length",
            ));
        }
        for i in 0..self.len() {
            let finite = self.alpha[i]
                .iter()
                .chain(&self.alpha_dot[i])
                .chain(&self.xi[i])
                .all(|v| v.is_finite());
            if !finite {
                return Err(Error::data(
                    format!("sample {i}"),
                    "is not finite (NaN or infinite value)",
                ));
            }
        }
        if self.len() < 6 {
            return Err(Error::data(
                "samples",
                format!(
                    "{} usable samples; the regression needs at least 6",
                    self.len()
                ),
            ));
        }
        Ok(())
    }
}

/// How neighbourhoods are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Neighbourhood {
    /// rcond-adaptive k nearest neighbours (this project's method, from the thesis).
    AdaptiveKnn,
    /// The reference program's fixed square window of half-width `factor` × grid spacing.
    SquareWindow {
        /// Half-width in grid spacings (sysplotter: 0.9).
        factor: f64,
    },
}

/// Settings of the fit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmpiricalSettings {
    /// Nodes per axis.
    pub grid: usize,
    /// Grid range per axis; None: the bounding box of the samples.
    pub range: Option<[(f64, f64); 2]>,
    /// rcond threshold τ.
    pub rcond: f64,
    /// Smallest neighbourhood (≥ 6).
    pub k_min: usize,
    /// Largest neighbourhood.
    pub k_max: usize,
    /// Largest neighbourhood radius; None: the grid spacing (the larger of the two axes').
    pub max_radius: Option<f64>,
    /// The neighbourhood rule.
    pub neighbourhood: Neighbourhood,
    /// Largest condition number of the normal matrix XᵀX of the six-term
    /// regression, with α̇ scaled by its RMS and δ by the neighbourhood radius;
    /// a worse neighbourhood keeps growing (or, at its limits, is unsupported as singular).
    pub max_condition: f64,
    /// Smallest effective number of independent samples n_eff = k / f (f the variance
    /// inflation of serially correlated residuals, see [`NodeFit::inflation`]): once rcond ≥ τ,
    /// the neighbourhood keeps growing until every component has n_eff ≥ this (or a limit is hit;
    /// the standard errors then say how little the node knows).
    pub min_effective: f64,
}

impl Default for EmpiricalSettings {
    /// 21 × 21 nodes on the samples' bounding box, τ = 0.7, k from 6 to 4096, radius ≤ grid spacing,
    /// condition ≤ 1e4, n_eff ≥ 24.
    fn default() -> Self {
        EmpiricalSettings {
            grid: 21,
            range: None,
            rcond: 0.7,
            k_min: 6,
            k_max: 4096,
            max_radius: None,
            neighbourhood: Neighbourhood::AdaptiveKnn,
            max_condition: 1e4,
            min_effective: 24.0,
        }
    }
}

impl EmpiricalSettings {
    pub(crate) fn validate(&self) -> Result<()> {
        if self.grid < 2 {
            return Err(Error::invalid(
                "grid",
                format!("need at least 2 nodes per axis, got {}", self.grid),
            ));
        }
        if !(self.rcond > 0.0 && self.rcond <= 1.0) {
            return Err(Error::invalid(
                "rcond",
                format!("must be in (0, 1], got {}", self.rcond),
            ));
        }
        if self.k_min < 6 || self.k_max < self.k_min {
            return Err(Error::invalid(
                "k",
                format!(
                    "need 6 ≤ k_min ≤ k_max, got {} and {}",
                    self.k_min, self.k_max
                ),
            ));
        }
        if !(self.max_condition >= 1.0) {
            return Err(Error::invalid(
                "max_condition",
                format!("must be ≥ 1, got {}", self.max_condition),
            ));
        }
        if !(self.min_effective.is_finite() && self.min_effective >= 0.0) {
            return Err(Error::invalid(
                "min_effective",
                format!("must be ≥ 0, got {}", self.min_effective),
            ));
        }
        if let Some(r) = self.max_radius
            && !(r.is_finite() && r > 0.0)
        {
            return Err(Error::invalid(
                "max_radius",
                format!("must be positive, got {r}"),
            ));
        }
        if let Some(r) = self.range {
            for (i, (lo, hi)) in r.iter().enumerate() {
                if !(lo.is_finite() && hi.is_finite() && hi > lo) {
                    return Err(Error::invalid(
                        format!("range[{i}]"),
                        format!("need lo < hi, got ({lo}, {hi})"),
                    ));
                }
            }
        }
        if let Neighbourhood::SquareWindow { factor } = self.neighbourhood
            && !(factor.is_finite() && factor > 0.0)
        {
            return Err(Error::invalid(
                "window factor",
                format!("must be positive, got {factor}"),
            ));
        }
        Ok(())
    }
}

/// Why a node has no estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Support {
    /// Estimated.
    Supported,
    /// Fewer than 6 samples within the largest radius.
    TooFewSamples,
    /// The shape velocities never reached rcond ≥ τ within the largest radius.
    LowRcond,
    /// The design matrix is singular (samples without spread in α).
    Singular,
    /// The smooth fit's ±2 se interval of an entry of A is wider than half its row's scale
    /// (the fit's own support, [`EmpiricalField::fit_support`], [`SmoothConnectionNd::node_support`]).
    Imprecise,
}

impl Support {
    /// A short name for files.
    pub fn as_str(self) -> &'static str {
        match self {
            Support::Supported => "supported",
            Support::TooFewSamples => "too-few-samples",
            Support::LowRcond => "low-rcond",
            Support::Singular => "singular",
            Support::Imprecise => "imprecise",
        }
    }
}

/// The fit at one node.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NodeFit {
    /// Local connection A (3 × 2), NaN if unsupported.
    pub a: [[f64; 2]; 3],
    /// ∂A_ij/∂α_l as `gradient[i][j][l]`.
    pub gradient: [[[f64; 2]; 2]; 3],
    /// Standard errors of A, with the serial correlation of the residuals:
    /// the least-squares standard error times √f (see `inflation`).
    pub stderr: [[f64; 2]; 3],
    /// Residual RMS per component.
    pub residual_rms: [f64; 3],
    /// Effective number of independent samples per component, n_eff = k / f with
    /// f = Σ_p Σ_q w(|p − q|) e_p e_q / Σ_p e_p² over pairs of residuals e of the same run
    /// at most [`HAC_LAG`] frames apart (w = 1), f ≥ 1.
    pub n_eff: [f64; 3],
    /// Standard error of the constraint curvature [`NodeFit::ccf`] (delta method).
    pub ccf_stderr: [f64; 3],
    /// Neighbourhood size.
    pub k: usize,
    /// Neighbourhood radius (distance of the farthest sample used).
    pub radius: f64,
    /// rcond of the shape-velocity Gram matrix.
    pub rcond: f64,
    /// Support status.
    pub support: Support,
}

impl NodeFit {
    fn unsupported(support: Support, k: usize, radius: f64, rcond: f64) -> Self {
        NodeFit {
            a: [[f64::NAN; 2]; 3],
            gradient: [[[f64::NAN; 2]; 2]; 3],
            stderr: [[f64::NAN; 2]; 3],
            residual_rms: [f64::NAN; 3],
            n_eff: [f64::NAN; 3],
            ccf_stderr: [f64::NAN; 3],
            k,
            radius,
            rcond,
            support,
        }
    }

    /// The constraint curvature from the fitted derivatives:
    /// DA = −(∂A₂/∂α₁ − ∂A₁/∂α₂) + [A₁, A₂], [a, b] = (a_y b_θ − b_y a_θ, b_x a_θ − a_x b_θ, 0).
    pub fn ccf(&self) -> [f64; 3] {
        let a1 = [self.a[0][0], self.a[1][0], self.a[2][0]];
        let a2 = [self.a[0][1], self.a[1][1], self.a[2][1]];
        let br = [
            a1[1] * a2[2] - a2[1] * a1[2],
            a2[0] * a1[2] - a1[0] * a2[2],
            0.0,
        ];
        let mut d = [0.0; 3];
        for i in 0..3 {
            d[i] = -(self.gradient[i][1][0] - self.gradient[i][0][1]) + br[i];
        }
        d
    }
}

/// The empirical connection on a grid.
#[derive(Debug, Clone, PartialEq)]
pub struct EmpiricalConnection {
    /// Node coordinates along α₁.
    pub alpha1: Vec<f64>,
    /// Node coordinates along α₂.
    pub alpha2: Vec<f64>,
    /// Fits, `nodes[i * alpha2.len() + j]` at (alpha1[i], alpha2[j]).
    pub nodes: Vec<NodeFit>,
    /// Settings used.
    pub settings: EmpiricalSettings,
    /// Number of samples fitted.
    pub n_samples: usize,
}

impl EmpiricalConnection {
    /// The fit at node (i, j).
    pub fn node(&self, i: usize, j: usize) -> &NodeFit {
        &self.nodes[i * self.alpha2.len() + j]
    }

    /// Number of supported nodes.
    pub fn n_supported(&self) -> usize {
        self.nodes
            .iter()
            .filter(|n| n.support == Support::Supported)
            .count()
    }

    /// A at α by bilinear interpolation between the four nodes of its cell;
    /// None outside the grid or if a corner is unsupported.
    pub fn connection_at(&self, alpha: [f64; 2]) -> Option<[[f64; 2]; 3]> {
        let locate = |axis: &[f64], x: f64| -> Option<(usize, f64)> {
            let n = axis.len();
            let (lo, hi) = (axis[0], axis[n - 1]);
            if !(x >= lo && x <= hi) {
                return None;
            }
            let h = (hi - lo) / (n - 1) as f64;
            let i = (((x - lo) / h).floor() as usize).min(n - 2);
            Some((i, (x - axis[i]) / h))
        };
        let (i, u) = locate(&self.alpha1, alpha[0])?;
        let (j, v) = locate(&self.alpha2, alpha[1])?;
        let corners = [
            (i, j, (1.0 - u) * (1.0 - v)),
            (i + 1, j, u * (1.0 - v)),
            (i, j + 1, (1.0 - u) * v),
            (i + 1, j + 1, u * v),
        ];
        let mut a = [[0.0; 2]; 3];
        for (ci, cj, w) in corners {
            let n = self.node(ci, cj);
            if n.support != Support::Supported {
                return None;
            }
            for r in 0..3 {
                for c in 0..2 {
                    a[r][c] += w * n.a[r][c];
                }
            }
        }
        Some(a)
    }

    /// The predicted body velocity ξ = −A(α) α̇, or None outside the support.
    pub fn predict(&self, alpha: [f64; 2], alpha_dot: [f64; 2]) -> Option<[f64; 3]> {
        let a = self.connection_at(alpha)?;
        Some([0, 1, 2].map(|r| -(a[r][0] * alpha_dot[0] + a[r][1] * alpha_dot[1])))
    }
}

fn rcond_2x2(g: [f64; 3]) -> f64 {
    // G = [[a, b], [b, c]]: ‖G‖₁ = max(|a| + |b|, |b| + |c|) and ‖G⁻¹‖₁ = ‖G‖₁ / |det G|.
    let [a, b, c] = g;
    let n1 = (a.abs() + b.abs()).max(b.abs() + c.abs());
    if n1 <= 0.0 {
        return 0.0;
    }
    ((a * c - b * b).abs() / (n1 * n1)).min(1.0)
}

/// Orders `v` by (squared distance, index) far enough that `v[..end]` holds its `end` smallest
/// entries sorted, given that `v[..done]` already does; returns the new sorted length
/// min(end, len). (A selection of the next part and a sort of it only: the neighbourhoods
/// grow from the nearest sample and most stop long before the radius.)
pub(crate) fn sort_prefix(v: &mut [(f64, usize)], done: usize, end: usize) -> usize {
    let end = end.min(v.len());
    if end <= done {
        return done.min(v.len());
    }
    let by = |a: &(f64, usize), b: &(f64, usize)| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1));
    let rest = &mut v[done..];
    let k = end - done;
    if k < rest.len() {
        rest.select_nth_unstable_by(k - 1, by);
    }
    rest[..k].sort_unstable_by(by);
    end
}

/// Fits the regression to the samples `idx` around `center`.
fn fit_node(
    samples: &Samples,
    idx: &[usize],
    center: [f64; 2],
    radius: f64,
    rcond: f64,
    max_condition: f64,
) -> NodeFit {
    let k = idx.len();
    // Offsets scaled by the radius keep the normal equations well scaled.
    let scale = if radius > 0.0 { radius } else { 1.0 };
    let mut xtx = Matrix6::<f64>::zeros();
    let mut xty = [Vector6::<f64>::zeros(); 3];
    let mut yty = [0.0; 3];
    let row = |p: usize| -> Vector6<f64> {
        let d1 = (samples.alpha[p][0] - center[0]) / scale;
        let d2 = (samples.alpha[p][1] - center[1]) / scale;
        let [v1, v2] = samples.alpha_dot[p];
        Vector6::new(v1, v2, v1 * d1, v1 * d2, v2 * d1, v2 * d2)
    };
    for &p in idx {
        let x = row(p);
        xtx += x * x.transpose();
        for i in 0..3 {
            xty[i] += x * samples.xi[p][i];
            yty[i] += samples.xi[p][i] * samples.xi[p][i];
        }
    }
    // One common scale (the RMS shape speed) for every column, *not* per-column
    // equilibration: a column that is small because the samples do not spread
    // in α (a lone lane) must look small, so that its derivative is not invented.
    let common = (0.5 * (xtx[(0, 0)] + xtx[(1, 1)])).sqrt();
    let d = [common; 6];
    if d.iter().any(|&v| !(v > 0.0)) {
        return NodeFit::unsupported(Support::Singular, k, radius, rcond);
    }
    let mut s = xtx;
    for r in 0..6 {
        for c in 0..6 {
            s[(r, c)] /= d[r] * d[c];
        }
    }
    let eig = s.symmetric_eigen();
    let (emin, emax) = eig
        .eigenvalues
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| {
            (lo.min(e), hi.max(e))
        });
    if !(emin * max_condition > emax) {
        return NodeFit::unsupported(Support::Singular, k, radius, rcond);
    }
    let mut inv_s = Matrix6::zeros();
    for q in 0..6 {
        let v = eig.eigenvectors.column(q);
        inv_s += v * v.transpose() / eig.eigenvalues[q];
    }
    let mut cov = inv_s;
    for r in 0..6 {
        for c in 0..6 {
            cov[(r, c)] /= d[r] * d[c];
        }
    }
    let dof = k as f64 - 6.0;
    let mut fit = NodeFit::unsupported(Support::Supported, k, radius, rcond);
    let betas: [Vector6<f64>; 3] = [0, 1, 2].map(|i| cov * xty[i]);
    // Residuals in sample order, for the serial correlation within runs.
    let mut order: Vec<usize> = idx.to_vec();
    order.sort_unstable();
    let mut e = vec![[0.0; 3]; k];
    for (q, &p) in order.iter().enumerate() {
        let x = row(p);
        for i in 0..3 {
            e[q][i] = samples.xi[p][i] - betas[i].dot(&x);
        }
    }
    let inflation = hac_inflation(samples, &order, &e);
    let mut var = [[0.0; 2]; 3];
    for i in 0..3 {
        let beta = betas[i];
        let rss = (yty[i] - 2.0 * beta.dot(&xty[i]) + (xtx * beta).dot(&beta)).max(0.0);
        fit.residual_rms[i] = (rss / k as f64).sqrt();
        let sigma2 = if dof > 0.0 { rss / dof } else { f64::NAN } * inflation[i];
        fit.n_eff[i] = k as f64 / inflation[i];
        // A = −J; the δ columns carry derivatives per unit scaled offset.
        for j in 0..2 {
            fit.a[i][j] = -beta[j];
            var[i][j] = sigma2 * cov[(j, j)];
            fit.stderr[i][j] = var[i][j].sqrt();
        }
        fit.gradient[i][0][0] = -beta[2] / scale;
        fit.gradient[i][0][1] = -beta[3] / scale;
        fit.gradient[i][1][0] = -beta[4] / scale;
        fit.gradient[i][1][1] = -beta[5] / scale;
        // −(∂A_i2/∂α₁ − ∂A_i1/∂α₂) = (β₄ − β₃)/scale.
        let curl_var = sigma2 * (cov[(4, 4)] + cov[(3, 3)] - 2.0 * cov[(3, 4)]) / (scale * scale);
        fit.ccf_stderr[i] = curl_var;
    }
    let bracket = bracket_variance(&fit.a, &var);
    for i in 0..3 {
        fit.ccf_stderr[i] = (fit.ccf_stderr[i] + bracket[i]).sqrt();
    }
    fit
}

/// Largest lag (frames) of the serial-correlation sums.
pub const HAC_LAG: usize = 60;

/// The variance inflation f_i = Σ_p Σ_q w(|p − q|) e_p e_q / Σ_p e_p² per component, over
/// pairs of the same run at most [`HAC_LAG`] apart (uniform weights), floored at 1.
/// `order` is sorted by sample index, `e[q]` the residual of sample `order[q]`.
fn hac_inflation(samples: &Samples, order: &[usize], e: &[[f64; 3]]) -> [f64; 3] {
    let mut s0 = [0.0; 3];
    let mut s1 = [0.0; 3];
    for a in 0..order.len() {
        for i in 0..3 {
            s0[i] += e[a][i] * e[a][i];
        }
        let run = samples.run_of(order[a]);
        for b in a + 1..order.len() {
            let lag = order[b] - order[a];
            if lag > HAC_LAG || samples.run_of(order[b]) != run {
                break;
            }
            // Uniform weights: the smoother's correlation is strong over its whole window,
            // where Bartlett weights would undercount it.
            let w = 1.0;
            for i in 0..3 {
                s1[i] += 2.0 * w * e[a][i] * e[b][i];
            }
        }
    }
    [0, 1, 2].map(|i| {
        if s0[i] > 0.0 {
            ((s0[i] + s1[i]) / s0[i]).max(1.0)
        } else {
            1.0
        }
    })
}

/// Delta-method variance of the bracket [A₁, A₂] = (a1y a2θ − a2y a1θ, a2x a1θ − a1x a2θ, 0)
/// from independent entry variances `var[i][j]` of A.
fn bracket_variance(a: &[[f64; 2]; 3], var: &[[f64; 2]; 3]) -> [f64; 3] {
    let (a1, a2) = ([a[0][0], a[1][0], a[2][0]], [a[0][1], a[1][1], a[2][1]]);
    let (v1, v2) = (
        [var[0][0], var[1][0], var[2][0]],
        [var[0][1], var[1][1], var[2][1]],
    );
    [
        a2[2] * a2[2] * v1[1]
            + a1[1] * a1[1] * v2[2]
            + a1[2] * a1[2] * v2[1]
            + a2[1] * a2[1] * v1[2],
        a1[2] * a1[2] * v2[0]
            + a2[0] * a2[0] * v1[2]
            + a2[2] * a2[2] * v1[0]
            + a1[0] * a1[0] * v2[2],
        0.0,
    ]
}

fn linspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

/// The samples' bounding box, an error if a shape variable does not vary.
pub(crate) fn bounding_box(samples: &Samples) -> Result<[(f64, f64); 2]> {
    let mut r = [(f64::INFINITY, f64::NEG_INFINITY); 2];
    for a in &samples.alpha {
        for i in 0..2 {
            r[i].0 = r[i].0.min(a[i]);
            r[i].1 = r[i].1.max(a[i]);
        }
    }
    for (i, (lo, hi)) in r.iter().enumerate() {
        if !(hi > lo) {
            return Err(Error::data(
                "samples",
                format!(
                    "shape variable {} does not vary (all samples at {lo}): no grid to fit",
                    i + 1
                ),
            ));
        }
    }
    Ok(r)
}

/// The query grid of a fit.
pub(crate) struct Grid {
    pub(crate) alpha1: Vec<f64>,
    pub(crate) alpha2: Vec<f64>,
    pub(crate) n: usize,
    pub(crate) h: [f64; 2],
    pub(crate) max_radius: f64,
}

impl Grid {
    pub(crate) fn new(samples: &Samples, settings: &EmpiricalSettings) -> Result<Self> {
        let range = match settings.range {
            Some(r) => r,
            None => bounding_box(samples)?,
        };
        let n = settings.grid;
        let h = [
            (range[0].1 - range[0].0) / (n - 1) as f64,
            (range[1].1 - range[1].0) / (n - 1) as f64,
        ];
        Ok(Grid {
            alpha1: linspace(range[0].0, range[0].1, n),
            alpha2: linspace(range[1].0, range[1].1, n),
            n,
            h,
            max_radius: settings.max_radius.unwrap_or(h[0].max(h[1])),
        })
    }

    pub(crate) fn center(&self, q: usize) -> [f64; 2] {
        [self.alpha1[q / self.n], self.alpha2[q % self.n]]
    }

    pub(crate) fn tree(&self, samples: &Samples) -> Result<ImmutableKdTree<f64, 2>> {
        ImmutableKdTree::new_from_slice(&samples.alpha)
            .map_err(|e| Error::data("samples", format!("cannot build the k-d tree: {e:?}")))
    }
}

/// Fits the empirical connection to `samples` by the local (kNN or window) regression,
/// in parallel over nodes. See [`fit_empirical_smooth`] for the smooth global estimator.
pub fn fit_empirical(
    samples: &Samples,
    settings: &EmpiricalSettings,
) -> Result<EmpiricalConnection> {
    settings.validate()?;
    samples.check()?;
    let grid = Grid::new(samples, settings)?;
    let tree = grid.tree(samples)?;
    let h = grid.h;
    let nodes: Vec<NodeFit> = (0..grid.n * grid.n)
        .into_par_iter()
        .map(|q| {
            let center = grid.center(q);
            match settings.neighbourhood {
                Neighbourhood::AdaptiveKnn => {
                    adaptive_node(&tree, samples, center, grid.max_radius, settings)
                }
                Neighbourhood::SquareWindow { factor } => window_node(
                    &tree,
                    samples,
                    center,
                    [factor * h[0], factor * h[1]],
                    settings.max_condition,
                ),
            }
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

fn adaptive_node(
    tree: &ImmutableKdTree<f64, 2>,
    samples: &Samples,
    center: [f64; 2],
    max_radius: f64,
    settings: &EmpiricalSettings,
) -> NodeFit {
    let mut want = (4 * settings.k_min).min(settings.k_max);
    let mut next_try = settings.k_min;
    let mut singular = false;
    let mut best: Option<NodeFit> = None;
    // The samples within the radius, nearest first (ties by index), at most k_max of them: one
    // radius query instead of growing nearest-n queries (the same neighbourhoods).
    let mut near: Vec<(f64, usize)> = tree
        .query(&center)
        .within::<SquaredEuclidean<f64>>(max_radius * max_radius)
        .execute()
        .iter()
        .map(|r| (r.distance, r.item as usize))
        .filter(|&(d2, _)| d2.sqrt() <= max_radius)
        .collect();
    let mut sorted = 0;
    loop {
        next_try = next_try.max(settings.k_min);
        if want == 0 {
            return NodeFit::unsupported(Support::TooFewSamples, 0, f64::NAN, f64::NAN);
        }
        // The batch of the `want` nearest samples, those within the radius.
        sorted = sort_prefix(&mut near, sorted, want);
        let within: Vec<(usize, f64)> = near
            .iter()
            .take(want)
            .map(|&(d2, p)| (p, d2.sqrt()))
            .collect();
        let exhausted = within.len() < want || want >= settings.k_max;
        // Grow k one sample at a time through this batch (the batch restarts from the nearest).
        let mut g = [0.0; 3];
        let mut last_rcond = 0.0;
        for (k, &(p, _)) in within.iter().enumerate() {
            let [v1, v2] = samples.alpha_dot[p];
            g[0] += v1 * v1;
            g[1] += v1 * v2;
            g[2] += v2 * v2;
            let kk = k + 1;
            if kk >= settings.k_min {
                last_rcond = rcond_2x2(g);
                if last_rcond >= settings.rcond && kk >= next_try {
                    let idx: Vec<usize> = within[..kk].iter().map(|&(p, _)| p).collect();
                    let fit = fit_node(
                        samples,
                        &idx,
                        center,
                        within[k].1,
                        last_rcond,
                        settings.max_condition,
                    );
                    if fit.support == Support::Supported {
                        let n_eff = fit.n_eff.iter().fold(f64::INFINITY, |m, &v| m.min(v));
                        if n_eff >= settings.min_effective {
                            return fit;
                        }
                        // Conditioned but too few independent samples: grow towards the target.
                        let grow = (settings.min_effective / n_eff.max(1.0)).clamp(1.25, 4.0);
                        next_try = ((kk as f64 * grow).ceil() as usize).max(kk + 1);
                        best = Some(fit);
                        continue;
                    }
                    // Enough directions of α̇ but not enough spread in α: grow by a quarter.
                    singular = true;
                    next_try = kk + kk.div_ceil(4);
                }
            }
        }
        if exhausted {
            if let Some(fit) = best {
                return fit;
            }
            let radius = within.last().map_or(f64::NAN, |w| w.1);
            let support = if within.len() < settings.k_min {
                Support::TooFewSamples
            } else if singular {
                Support::Singular
            } else {
                Support::LowRcond
            };
            return NodeFit::unsupported(support, within.len(), radius, last_rcond);
        }
        want = (want * 4).min(settings.k_max);
    }
}

fn window_node(
    tree: &ImmutableKdTree<f64, 2>,
    samples: &Samples,
    center: [f64; 2],
    half: [f64; 2],
    max_condition: f64,
) -> NodeFit {
    let r2 = half[0] * half[0] + half[1] * half[1];
    let found = tree
        .query(&center)
        .within::<SquaredEuclidean<f64>>(r2)
        .execute();
    let idx: Vec<usize> = found
        .iter()
        .map(|r| r.item as usize)
        .filter(|&p| {
            (samples.alpha[p][0] - center[0]).abs() <= half[0]
                && (samples.alpha[p][1] - center[1]).abs() <= half[1]
        })
        .collect();
    let mut g = [0.0; 3];
    for &p in &idx {
        let [v1, v2] = samples.alpha_dot[p];
        g[0] += v1 * v1;
        g[1] += v1 * v2;
        g[2] += v2 * v2;
    }
    let rcond = rcond_2x2(g);
    let radius = idx
        .iter()
        .map(|&p| {
            ((samples.alpha[p][0] - center[0]).powi(2) + (samples.alpha[p][1] - center[1]).powi(2))
                .sqrt()
        })
        .fold(0.0, f64::max);
    if idx.len() < 6 {
        return NodeFit::unsupported(Support::TooFewSamples, idx.len(), radius, rcond);
    }
    fit_node(samples, &idx, center, radius, rcond, max_condition)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A known linear-in-α connection, sampled with α̇ in all directions.
    fn synthetic(n: usize) -> (Samples, impl Fn([f64; 2]) -> [[f64; 2]; 3]) {
        let a_of = |a: [f64; 2]| -> [[f64; 2]; 3] {
            [
                [0.3 + 0.1 * a[0], -0.2 * a[1]],
                [0.05 * a[0] * a[1], 1.0 - 0.3 * a[0]],
                [0.7, 0.2 * a[0] + 0.1 * a[1]],
            ]
        };
        let mut s = Samples::default();
        let mut x: u64 = 12345;
        let mut rnd = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..n {
            let a = [4.0 * rnd() - 2.0, 4.0 * rnd() - 2.0];
            let ang = std::f64::consts::TAU * rnd();
            let d = [ang.cos() * 3.0, ang.sin() * 3.0];
            let am = a_of(a);
            let xi = [0, 1, 2].map(|r| -(am[r][0] * d[0] + am[r][1] * d[1]));
            s.push(a, d, xi);
        }
        (s, a_of)
    }

    #[test]
    fn recovers_a_smooth_connection_and_its_derivatives() {
        let (s, a_of) = synthetic(20_000);
        let fit = fit_empirical(
            &s,
            &EmpiricalSettings {
                grid: 9,
                ..Default::default()
            },
        )
        .expect("fit");
        assert!(fit.n_supported() >= 70, "{}", fit.n_supported());
        for (q, node) in fit.nodes.iter().enumerate() {
            if node.support != Support::Supported {
                continue;
            }
            let c = [fit.alpha1[q / 9], fit.alpha2[q % 9]];
            let exact = a_of(c);
            for r in 0..3 {
                for k in 0..2 {
                    // The model is exact up to the α₁α₂ term, which is quadratic in δ.
                    assert!(
                        (node.a[r][k] - exact[r][k]).abs() < 5e-3,
                        "node {q} A[{r}][{k}] {} vs {}",
                        node.a[r][k],
                        exact[r][k]
                    );
                }
            }
            // ∂A_x1/∂α₁ = 0.1, ∂A_θ2/∂α₁ = 0.2, ∂A_θ2/∂α₂ = 0.1 (rows x and θ are exactly linear)
            assert!(
                (node.gradient[0][0][0] - 0.1).abs() < 1e-6,
                "{:?}",
                node.gradient
            );
            assert!(
                (node.gradient[2][1][0] - 0.2).abs() < 1e-6
                    && (node.gradient[2][1][1] - 0.1).abs() < 1e-6
            );
            assert!(node.rcond >= 0.7 && node.k >= 6);
        }
    }

    #[test]
    fn square_window_agrees_on_exact_data() {
        let (s, a_of) = synthetic(20_000);
        let fit = fit_empirical(
            &s,
            &EmpiricalSettings {
                grid: 9,
                neighbourhood: Neighbourhood::SquareWindow { factor: 0.9 },
                ..Default::default()
            },
        )
        .expect("fit");
        let node = fit.node(4, 4);
        let exact = a_of([0.0, 0.0]);
        assert_eq!(node.support, Support::Supported);
        for r in 0..3 {
            for k in 0..2 {
                assert!((node.a[r][k] - exact[r][k]).abs() < 1e-3);
            }
        }
    }

    #[test]
    fn parallel_shape_velocities_are_unsupported_not_invented() {
        // Every sample moves along α₁ only: G is singular, rcond = 0.
        let mut s = Samples::default();
        for i in 0..500 {
            let a = [(i % 50) as f64 * 0.1 - 2.5, (i / 50) as f64 * 0.1];
            s.push(a, [1.0, 0.0], [0.1, 0.0, 0.2]);
        }
        let fit = fit_empirical(
            &s,
            &EmpiricalSettings {
                grid: 5,
                ..Default::default()
            },
        )
        .expect("fit");
        assert_eq!(fit.n_supported(), 0);
        assert!(
            fit.nodes
                .iter()
                .all(|n| n.a[0][0].is_nan() && n.support == Support::LowRcond)
        );
    }

    #[test]
    fn bad_settings_and_samples_are_errors() {
        let (s, _) = synthetic(100);
        assert!(
            fit_empirical(
                &s,
                &EmpiricalSettings {
                    rcond: 0.0,
                    ..Default::default()
                }
            )
            .is_err()
        );
        assert!(
            fit_empirical(
                &s,
                &EmpiricalSettings {
                    k_min: 3,
                    ..Default::default()
                }
            )
            .is_err()
        );
        let mut bad = s.clone();
        bad.xi[7][1] = f64::NAN;
        let e = fit_empirical(&bad, &EmpiricalSettings::default())
            .expect_err("nan")
            .to_string();
        assert!(e.contains("sample 7"), "{e}");
    }

    #[test]
    fn smooth_fit_recovers_a_polynomial_connection_exactly() {
        // Cubic splines hold A's bilinear entries exactly: the fit is exact up to the tiny ridge.
        let (s, a_of) = synthetic(20_000);
        let (fit, model) = fit_empirical_smooth(
            &s,
            &EmpiricalSettings {
                grid: 9,
                ..Default::default()
            },
            &SmoothSettings::default(),
        )
        .expect("fit");
        assert!(fit.n_supported() >= 70, "{}", fit.n_supported());
        for (q, node) in fit.nodes.iter().enumerate() {
            if node.support != Support::Supported {
                continue;
            }
            let exact = a_of([fit.alpha1[q / 9], fit.alpha2[q % 9]]);
            for r in 0..3 {
                for k in 0..2 {
                    assert!(
                        (node.a[r][k] - exact[r][k]).abs() < 1e-6,
                        "node {q} A[{r}][{k}] {} vs {}",
                        node.a[r][k],
                        exact[r][k]
                    );
                }
            }
            assert!(
                (node.gradient[2][1][0] - 0.2).abs() < 1e-5,
                "{:?}",
                node.gradient
            );
        }
        // The prediction is −A α̇ at any supported shape.
        let (xi, sd) = model.predict([0.5, -0.3], [1.0, 2.0]);
        let a = a_of([0.5, -0.3]);
        for r in 0..3 {
            assert!((xi[r] + a[r][0] + 2.0 * a[r][1]).abs() < 1e-6);
            assert!(sd[r] < 1e-6);
        }
    }

    #[test]
    fn samples_record_runs() {
        let mut s = Samples::default();
        s.push([0.0; 2], [1.0, 0.0], [0.0; 3]);
        s.push([0.1, 0.0], [1.0, 0.0], [0.0; 3]);
        s.break_run();
        s.push([0.2, 0.0], [1.0, 0.0], [0.0; 3]);
        assert_eq!(s.segment, vec![0, 0, 1]);
        assert!(s.consecutive(0) && !s.consecutive(1) && !s.consecutive(2));
    }

    #[test]
    fn serially_correlated_residuals_inflate_the_variance() {
        // Residuals constant over runs of 10 (perfectly correlated): f = 10; alternating: f = 1.
        let mut s = Samples::default();
        for i in 0..100 {
            if i % 10 == 0 {
                s.break_run();
            }
            s.push([i as f64, 0.0], [1.0, 0.0], [0.0; 3]);
        }
        let order: Vec<usize> = (0..100).collect();
        let e: Vec<[f64; 3]> = (0..100)
            .map(|i| {
                let c = if (i / 10) % 2 == 0 { 1.0 } else { -1.0 };
                let alt = if i % 2 == 0 { 1.0 } else { -1.0 };
                [c, alt, 0.0]
            })
            .collect();
        let f = hac_inflation(&s, &order, &e);
        assert!((f[0] - 10.0).abs() < 1e-12, "{f:?}");
        assert_eq!(f[1], 1.0);
        assert_eq!(f[2], 1.0);
    }

    #[test]
    fn rcond_matches_its_definition() {
        // G = [[2, 1], [1, 3]]: ‖G‖₁ = 4, G⁻¹ = [[3, −1], [−1, 2]]/5, ‖G⁻¹‖₁ = 4/5.
        assert!((rcond_2x2([2.0, 1.0, 3.0]) - 1.0 / (4.0 * 0.8)).abs() < 1e-15);
        assert!((rcond_2x2([1.0, 0.0, 1.0]) - 1.0).abs() < 1e-15);
    }
}
#[cfg(test)]
mod neighbourhood_tests {
    use super::*;

    /// Two crossing lanes give α̇ in both directions (rcond 1) but no spread of α
    /// across either lane: the cross derivatives are not identifiable.
    #[test]
    fn crossing_lanes_do_not_identify_cross_derivatives() {
        let mut s = Samples::default();
        for k in -3..=3 {
            let x = k as f64 * 0.05;
            s.push([x, 0.0], [1.0, 0.0], [0.3, 0.1, 0.2]);
            s.push([0.0, x + 0.01], [0.0, 1.0], [0.3, 0.1, 0.2]);
        }
        let idx: Vec<usize> = (0..s.len()).collect();
        let f = fit_node(&s, &idx, [0.0, 0.0], 0.2, 1.0, 1e6);
        assert_eq!(f.support, Support::Singular, "{f:?}");
    }
}
