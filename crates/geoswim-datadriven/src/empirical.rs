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
//! (default 0.7), every component has n_eff ≥ `min_effective` and (with the default
//! [`KnnErrors::PassJackknife`]) the neighbourhood holds G > 6 passes. Growth stops at
//! `max_radius` (default: the grid spacing) or `k_max`; a node that cannot meet τ there, or whose
//! design matrix is singular, is **unsupported**: masked with its reason, never a number.
//!
//! **Standard errors.** The delete-one-pass jackknife over the G passes (chains of one run at
//! most [`HAC_LAG`] frames apart): Cov(β) = (G − 1)/G · (t₀.₉₇₅,G−1/z₀.₉₇₅)² ·
//! Σ_c (β₍₋c₎ − β̂)(β₍₋c₎ − β̂)ᵀ with β₍₋c₎ the fit without pass c (`empirical/knn_jackknife.rs`);
//! where G ≤ 6 (or a refit is singular), the least-squares errors times √f ([`NodeFit::n_eff`]).
//! That is the per-frame fit ([`Domain::Velocity`]). **By default** ([`Domain::Position`]) the
//! node's estimate and standard errors come instead from the pose change over short windows of
//! the neighbourhood's frames, with the serial-correlation sandwich of the window residuals'
//! autocorrelation pooled over all nodes (`empirical/knn_position.rs`).
//!
//! **One implementation for any m.** [`fit_empirical`] is the m = 2 case of the m-D kNN
//! (`empirical/knn_nd.rs`, `fit_centers`), its output pinned to the former planar code.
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

use kiddo::ImmutableKdTree;

use crate::error::{Error, Result};
use crate::motion::Motion;

mod advice;
mod archive;
mod field;
mod holdout;
mod holdout_nd;
mod knn_jackknife;
mod knn_nd;
#[cfg(test)]
mod knn_pinned_tests;
mod knn_position;
mod optimal;
mod smooth;
mod smooth_nd;
pub use advice::{POOR_SUPPORT, excitation_advice};
pub use archive::NamedArray;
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
    /// inflation of serially correlated residuals, see [`NodeFit::n_eff`]): once rcond ≥ τ,
    /// the neighbourhood keeps growing until every component has n_eff ≥ this (or a limit is hit;
    /// the standard errors then say how little the node knows).
    pub min_effective: f64,
    /// How the kNN's per-frame standard errors are computed (and when its neighbourhood stops
    /// growing).
    pub errors: KnnErrors,
    /// The kNN's regression on the chosen neighbourhood: [`Domain::Position`] (the default)
    /// regresses the pose change over short windows of its frames, with the serial-correlation
    /// sandwich standard errors (`empirical/knn_position.rs`; samples without poses, or a
    /// neighbourhood with too few windows, fall back to the per-frame fit); [`Domain::Velocity`]
    /// is the thesis's per-frame regression with the `errors` rule.
    pub domain: Domain,
}

/// The kNN's standard errors (docs/empirical.md, "How the kNN's standard errors are computed").
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KnnErrors {
    /// The delete-one-pass jackknife over the passes through the neighbourhood, widened by the
    /// Student-t quantile of its G − 1 degrees of freedom (`knn_jackknife.rs`); the neighbourhood
    /// also grows until it holds more passes than unknowns. The default.
    PassJackknife,
    /// The least-squares standard errors times √f ([`NodeFit::n_eff`]), the neighbourhood grown
    /// until n_eff ≥ `min_effective` only: the former method, which under-covers (kept to compare).
    Inflated,
}

impl Default for EmpiricalSettings {
    /// 21 × 21 nodes on the samples' bounding box, τ = 0.7, k from 6 to 4096, radius ≤ grid spacing,
    /// condition ≤ 1e4, n_eff ≥ 24, the position-domain estimate (pass-jackknife growth).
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
            errors: KnnErrors::PassJackknife,
            domain: Domain::Position,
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
    /// Standard errors of A: the delete-one-pass jackknife (module docs) where the neighbourhood
    /// holds more passes than unknowns, else the least-squares standard error times √f
    /// (f = k / n_eff); [`KnnErrors::Inflated`]: always the latter.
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

    /// The planar view of an m = 2 fit of `knn_nd.rs` (the same numbers, 2-D arrays).
    fn from_nd(n: &NodeFitNd) -> Self {
        let mut f = NodeFit::unsupported(n.support, n.k, n.radius, n.rcond);
        for i in 0..3 {
            for j in 0..2 {
                f.a[i][j] = n.a[i * 2 + j];
                f.stderr[i][j] = n.stderr[i * 2 + j];
                for l in 0..2 {
                    f.gradient[i][j][l] = n.gradient[(i * 2 + j) * 2 + l];
                }
            }
            f.ccf_stderr[i] = n.ccf_stderr[0][i];
        }
        f.residual_rms = n.residual_rms;
        f.n_eff = n.n_eff;
        f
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
    /// Fits, `nodes[i * alpha2.len() + j]` at (`alpha1[i]`, `alpha2[j]`).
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

/// Largest lag (frames) of the serial-correlation sums.
pub const HAC_LAG: usize = 60;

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
/// in parallel over nodes: the m = 2 case of [`fit_empirical_nd`] (one regression, neighbourhood
/// growth and serial-correlation inflation for any m; `knn_nd.rs`), on the planar grid.
/// See [`fit_empirical_smooth`] for the smooth global estimator.
pub fn fit_empirical(
    samples: &Samples,
    settings: &EmpiricalSettings,
) -> Result<EmpiricalConnection> {
    settings.validate()?;
    samples.check()?;
    let grid = Grid::new(samples, settings)?;
    let centers: Vec<Vec<f64>> = (0..grid.n * grid.n)
        .map(|q| grid.center(q).to_vec())
        .collect();
    let nd = SamplesNd::from_planar(samples);
    let nds = knn_nd::fit_centers(&nd, &centers, &grid.h, grid.max_radius, settings);
    let nodes = nds.iter().map(NodeFit::from_nd).collect();
    Ok(EmpiricalConnection {
        alpha1: grid.alpha1,
        alpha2: grid.alpha2,
        nodes,
        settings: *settings,
        n_samples: samples.len(),
    })
}

#[cfg(test)]
mod tests;
