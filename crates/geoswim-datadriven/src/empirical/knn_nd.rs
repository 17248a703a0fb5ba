//! The rcond-adaptive kNN empirical connection for any number m ≥ 1 of shape variables
//! (issue 18): the regression of [`super::fit_empirical`] in m dimensions.
//!
//! At a node α₀ every sample p (offset δ = α_p − α₀, shape velocity α̇_p, body velocity ξ_p)
//! gives, per body component i ∈ {x, y, θ}, one row of
//!
//!   ξ_p,i = Σ_j J_ij α̇_j + Σ_j Σ_l ∂J_ij/∂α_l α̇_j δ_l,
//!
//! **m + m² unknowns per component** (6 for m = 2, 12 for m = 3, 20 for m = 4), solved by least
//! squares; A = −J. The neighbourhood starts at k = max(k_min, m + m²) nearest samples and grows
//! until the shape-velocity Gram matrix G = Σ α̇ α̇ᵀ (m × m) has rcond(G) = 1/(‖G‖₁‖G⁻¹‖₁) ≥ τ,
//! the normal matrix (α̇ scaled by its RMS, δ by the radius) has condition ≤ `max_condition`
//! and every component has n_eff ≥ `min_effective` — as in 2-D — and, with the default
//! [`KnnErrors::PassJackknife`], until it holds G > m + m² passes, whose delete-one-pass
//! jackknife gives the standard errors (`knn_jackknife.rs`; else least squares × √f).
//!
//! **The cost of dimension.** The samples needed per node grow as m + m² (the unknowns), and a
//! neighbourhood of fixed radius r holds a fraction ~ rᵐ of the samples spread over the box, so
//! at a fixed number of frames the support shrinks with m: the regression identifies ∂J only
//! where the recorded gaits pass through a node in m independent directions *and* spread around
//! it in all m directions. The grid has n^m nodes (at most [`MAX_NODES`]).
//!
//! **Neighbour search.** A uniform bucket grid of cell size r_max over the samples' box: a
//! radius query visits the 3^m buckets around the node and sorts by (distance², index).
//!
//! **The planar kNN is this module's m = 2 case**: [`super::fit_empirical`] converts its samples
//! ([`SamplesNd::from_planar`]) and fits its nodes with [`fit_centers`] (the square window too);
//! `knn_pinned_tests.rs` pins its output to the former separate planar implementation to 1e-9.

use std::collections::HashMap;

use geoswim_core::System;
use nalgebra::DMatrix;
use rayon::prelude::*;
use serde::Serialize;

use super::knn_position::{self, PositionFit};
use super::{
    Domain, EmpiricalSettings, HAC_LAG, KnnErrors, Neighbourhood, Samples, Support, sort_prefix,
};
use crate::error::{Error, Result};
use crate::motion::Motion;

/// Largest number of grid nodes n^m.
pub const MAX_NODES: usize = 1_000_000;

/// The unknowns of one component's regression, m + m² (A and its first derivatives).
pub fn unknowns(m: usize) -> usize {
    m + m * m
}

/// Shape-space samples of any dimension m (flat, sample-major).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SamplesNd {
    /// Shape variables m.
    pub m: usize,
    /// α, samples × m.
    pub alpha: Vec<f64>,
    /// α̇ per second, samples × m.
    pub alpha_dot: Vec<f64>,
    /// Body velocities (v_x/L, v_y/L, ω).
    pub xi: Vec<[f64; 3]>,
    /// Run id of each sample (consecutive frames of one log share it).
    pub segment: Vec<u32>,
    /// Smoothed body pose of each sample (x/L, y/L, θ unwrapped), for the position-domain smooth
    /// fit; empty (or shorter than the samples): not recorded (see [`Samples::pose`]).
    pub pose: Vec<[f64; 3]>,
    /// Time of each sample, seconds (recorded with `pose`).
    pub time: Vec<f64>,
    new_run: bool,
}

impl SamplesNd {
    /// Empty samples of `m` shape variables.
    pub fn new(m: usize) -> Self {
        SamplesNd {
            m,
            ..Default::default()
        }
    }

    /// The usable frames of measured motions (all of one dimension m).
    pub fn from_motions<'a>(motions: impl IntoIterator<Item = &'a Motion>) -> Result<Self> {
        let mut s: Option<SamplesNd> = None;
        for mo in motions {
            let s = s.get_or_insert_with(|| SamplesNd::new(mo.n_shape));
            if mo.n_shape != s.m {
                return Err(Error::invalid(
                    "shape",
                    format!(
                        "the recordings have {} and {} shape variables; fit one shape space at a time",
                        s.m, mo.n_shape
                    ),
                ));
            }
            s.break_run();
            let times = mo.times_s();
            let l = mo.body_length_m;
            for k in 0..mo.len() {
                let pose = mo.pose.get(k).copied().unwrap_or([f64::NAN; 3]);
                if mo.usable(k) && pose.iter().all(|v| v.is_finite()) {
                    s.push_with_pose(
                        mo.alpha_at(k),
                        mo.alpha_dot_at(k),
                        mo.body_velocity_model(k),
                        [pose[0] / l, pose[1] / l, pose[2]],
                        times[k],
                    );
                } else {
                    s.break_run();
                }
            }
        }
        s.ok_or_else(|| Error::data("samples", "no recordings"))
    }

    /// The 2-D samples as m = 2 samples (the same runs, poses and times).
    pub fn from_planar(s: &Samples) -> Self {
        let mut out = SamplesNd::new(2);
        let poses = s.has_poses();
        out.alpha.reserve(2 * s.len());
        out.alpha_dot.reserve(2 * s.len());
        out.xi.reserve(s.len());
        out.segment.reserve(s.len());
        if poses {
            out.pose.reserve(s.len());
            out.time.reserve(s.len());
        }
        for p in 0..s.len() {
            if p > 0 && s.run_of(p) != s.run_of(p - 1) {
                out.break_run();
            }
            if poses {
                out.push_with_pose(&s.alpha[p], &s.alpha_dot[p], s.xi[p], s.pose[p], s.time[p]);
            } else {
                out.push(&s.alpha[p], &s.alpha_dot[p], s.xi[p]);
            }
        }
        out
    }

    /// Adds one sample with its smoothed body pose (x/L, y/L, θ) and time (seconds), which the
    /// position-domain smooth fit needs (all samples must have them, or none).
    pub fn push_with_pose(
        &mut self,
        alpha: &[f64],
        alpha_dot: &[f64],
        xi: [f64; 3],
        pose: [f64; 3],
        time: f64,
    ) {
        self.pose.resize(self.len(), [f64::NAN; 3]);
        self.time.resize(self.len(), f64::NAN);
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

    /// Whether samples `p` and `p + 1` are consecutive frames of one run.
    pub fn consecutive(&self, p: usize) -> bool {
        p + 1 < self.len() && self.run_of(p) == self.run_of(p + 1)
    }

    /// Adds one sample (the frame after the previous one unless [`SamplesNd::break_run`]).
    pub fn push(&mut self, alpha: &[f64], alpha_dot: &[f64], xi: [f64; 3]) {
        let id = match self.segment.last() {
            None => 0,
            Some(&l) if self.new_run => l + 1,
            Some(&l) => l,
        };
        self.new_run = false;
        self.alpha.extend_from_slice(alpha);
        self.alpha_dot.extend_from_slice(alpha_dot);
        self.xi.push(xi);
        self.segment.push(id);
    }

    /// Ends the current run.
    pub fn break_run(&mut self) {
        self.new_run = true;
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.xi.len()
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.xi.is_empty()
    }

    /// α of sample p.
    pub fn alpha_of(&self, p: usize) -> &[f64] {
        &self.alpha[p * self.m..(p + 1) * self.m]
    }

    /// α̇ of sample p.
    pub fn alpha_dot_of(&self, p: usize) -> &[f64] {
        &self.alpha_dot[p * self.m..(p + 1) * self.m]
    }

    pub(super) fn run_of(&self, p: usize) -> u32 {
        self.segment.get(p).copied().unwrap_or(0)
    }

    pub(super) fn check(&self) -> Result<()> {
        let m = self.m;
        if m == 0 {
            return Err(Error::invalid("shape", "no shape variables"));
        }
        if self.alpha.len() != m * self.len()
            || self.alpha_dot.len() != m * self.len()
            || self.segment.len() != self.len()
        {
            return Err(Error::data(
                "samples",
                "alpha, alpha_dot, xi and segment differ in length",
            ));
        }
        for p in 0..self.len() {
            if !self
                .alpha_of(p)
                .iter()
                .chain(self.alpha_dot_of(p))
                .chain(&self.xi[p])
                .all(|v| v.is_finite())
            {
                return Err(Error::data(
                    format!("sample {p}"),
                    "is not finite (NaN or infinite value)",
                ));
            }
        }
        if self.len() < unknowns(m) {
            return Err(Error::data(
                "samples",
                format!(
                    "{} usable samples; the regression in {m} shape variables needs at least {}",
                    self.len(),
                    unknowns(m)
                ),
            ));
        }
        Ok(())
    }
}

/// The fit at one node of an m-D grid.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeFitNd {
    /// A (3 × m, row-major), NaN if unsupported.
    pub a: Vec<f64>,
    /// ∂A_rj/∂α_l at `gradient[(r * m + j) * m + l]`.
    pub gradient: Vec<f64>,
    /// Standard errors of A (3 × m, row-major), with the serial correlation of the residuals.
    pub stderr: Vec<f64>,
    /// DA of every pair (i, j), i < j, lexicographic: −(∂A_j/∂α_i − ∂A_i/∂α_j) + [A_i, A_j].
    pub ccf: Vec<[f64; 3]>,
    /// Their standard errors (delta method).
    pub ccf_stderr: Vec<[f64; 3]>,
    /// Residual RMS per component.
    pub residual_rms: [f64; 3],
    /// Effective number of independent samples per component.
    pub n_eff: [f64; 3],
    /// Neighbourhood size.
    pub k: usize,
    /// Neighbourhood radius.
    pub radius: f64,
    /// rcond of the shape-velocity Gram matrix.
    pub rcond: f64,
    /// Support status.
    pub support: Support,
    /// Whether the standard errors are the delete-one-pass jackknife's (`knn_jackknife.rs`).
    pub(crate) jackknifed: bool,
}

impl NodeFitNd {
    pub(super) fn unsupported(
        m: usize,
        support: Support,
        k: usize,
        radius: f64,
        rcond: f64,
    ) -> Self {
        let pairs = m * m.saturating_sub(1) / 2;
        NodeFitNd {
            a: vec![f64::NAN; 3 * m],
            gradient: vec![f64::NAN; 3 * m * m],
            stderr: vec![f64::NAN; 3 * m],
            ccf: vec![[f64::NAN; 3]; pairs],
            ccf_stderr: vec![[f64::NAN; 3]; pairs],
            residual_rms: [f64::NAN; 3],
            n_eff: [f64::NAN; 3],
            k,
            radius,
            rcond,
            support,
            jackknifed: false,
        }
    }
}

/// The m-D empirical connection on an n^m grid (C order: the first shape variable slowest).
#[derive(Debug, Clone, PartialEq)]
pub struct EmpiricalConnectionNd {
    /// Shape variables m.
    pub m: usize,
    /// The grid's axes.
    pub axes: Vec<Vec<f64>>,
    /// Fits, one per node in C order.
    pub nodes: Vec<NodeFitNd>,
    /// Settings used (their `range` is unused; see `axes`).
    pub settings: EmpiricalSettings,
    /// The smallest neighbourhood used, max(k_min, m + m²).
    pub k_min: usize,
    /// Number of samples fitted.
    pub n_samples: usize,
}

/// How well the empirical A agrees with a model's at the supported nodes.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelComparisonNd {
    /// Supported nodes compared.
    pub nodes: usize,
    /// Entries of A compared (3 m per node).
    pub entries: usize,
    /// Fraction of entries with |A_emp − A_model| ≤ se (≈ 0.68 when the standard errors hold).
    pub within_1se: f64,
    /// Fraction with |A_emp − A_model| ≤ 2 se (≈ 0.95).
    pub within_2se: f64,
    /// RMS of z = (A_emp − A_model)/se (≈ 1).
    pub rms_z: f64,
    /// Largest |A_emp − A_model|.
    pub max_abs_error: f64,
    /// RMS of A_model over the compared entries (the scale of the errors).
    pub rms_model: f64,
}

impl EmpiricalConnectionNd {
    /// The shape of node `q`.
    pub fn point(&self, q: usize) -> Vec<f64> {
        let mut p = vec![0.0; self.m];
        let mut idx = q;
        for d in (0..self.m).rev() {
            let n = self.axes[d].len();
            p[d] = self.axes[d][idx % n];
            idx /= n;
        }
        p
    }

    /// Number of supported nodes.
    pub fn n_supported(&self) -> usize {
        self.nodes
            .iter()
            .filter(|n| n.support == Support::Supported)
            .count()
    }

    /// The empirical A against `model`'s (its base frame must be the one measured) at every
    /// supported node ([`ModelComparisonNd`]).
    pub fn compare_with(&self, model: &System) -> Result<ModelComparisonNd> {
        if model.n_shapes() != self.m {
            return Err(Error::invalid(
                "system",
                format!(
                    "the model has {} shape variables, the data {}",
                    model.n_shapes(),
                    self.m
                ),
            ));
        }
        let mut c = ModelComparisonNd {
            nodes: 0,
            entries: 0,
            within_1se: 0.0,
            within_2se: 0.0,
            rms_z: 0.0,
            max_abs_error: 0.0,
            rms_model: 0.0,
        };
        for (q, node) in self.nodes.iter().enumerate() {
            if node.support != Support::Supported {
                continue;
            }
            let a = model.connection(&self.point(q))?;
            c.nodes += 1;
            for r in 0..3 {
                for j in 0..self.m {
                    let e = node.a[r * self.m + j] - a[(r, j)];
                    let z = e / node.stderr[r * self.m + j];
                    c.entries += 1;
                    c.within_1se += f64::from(u8::from(z.abs() <= 1.0));
                    c.within_2se += f64::from(u8::from(z.abs() <= 2.0));
                    c.rms_z += z * z;
                    c.max_abs_error = c.max_abs_error.max(e.abs());
                    c.rms_model += a[(r, j)] * a[(r, j)];
                }
            }
        }
        if c.entries > 0 {
            let n = c.entries as f64;
            c.within_1se /= n;
            c.within_2se /= n;
            c.rms_z = (c.rms_z / n).sqrt();
            c.rms_model = (c.rms_model / n).sqrt();
        }
        Ok(c)
    }
}

/// rcond(G) = 1/(‖G‖₁‖G⁻¹‖₁) of a symmetric m × m matrix (0 if singular).
pub(super) fn rcond(g: &DMatrix<f64>) -> f64 {
    let norm1 = |a: &DMatrix<f64>| -> f64 {
        (0..a.ncols())
            .map(|c| a.column(c).iter().map(|v| v.abs()).sum::<f64>())
            .fold(0.0, f64::max)
    };
    let n = norm1(g);
    if !(n > 0.0) {
        return 0.0;
    }
    match g.clone().try_inverse() {
        Some(inv) => (1.0 / (n * norm1(&inv))).min(1.0),
        None => 0.0,
    }
}

/// The serial-correlation inflation of [`super::NodeFit::n_eff`] for m-D samples.
pub(super) fn hac_inflation(samples: &SamplesNd, order: &[usize], e: &[[f64; 3]]) -> [f64; 3] {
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
            for i in 0..3 {
                s1[i] += 2.0 * e[a][i] * e[b][i];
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

/// Delta-method variance of [a, b] = (a_y b_θ − b_y a_θ, b_x a_θ − a_x b_θ, 0) from independent
/// entry variances.
pub(super) fn bracket_variance(a: [f64; 3], b: [f64; 3], va: [f64; 3], vb: [f64; 3]) -> [f64; 3] {
    [
        b[2] * b[2] * va[1] + a[1] * a[1] * vb[2] + a[2] * a[2] * vb[1] + b[1] * b[1] * va[2],
        a[2] * a[2] * vb[0] + b[0] * b[0] * va[2] + b[2] * b[2] * va[0] + a[0] * a[0] * vb[2],
        0.0,
    ]
}

/// (XᵀX)⁻¹ of a local fit with every column scaled by one `common` scale: with
/// S = XᵀX / common² = V Λ Vᵀ, None when λ_min · `max_condition` ≤ λ_max (or not finite), else
/// V Λ⁻¹ Vᵀ / common².
pub(super) fn conditioned_inverse(
    xtx: &DMatrix<f64>,
    common: f64,
    max_condition: f64,
) -> Option<DMatrix<f64>> {
    let u = xtx.nrows();
    let eig = (xtx / (common * common)).symmetric_eigen();
    let (lo, hi) = eig
        .eigenvalues
        .iter()
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), &e| {
            (lo.min(e), hi.max(e))
        });
    if !(lo * max_condition > hi) {
        return None;
    }
    let mut inv = DMatrix::<f64>::zeros(u, u);
    for q in 0..u {
        let v = eig.eigenvectors.column(q);
        inv += v * v.transpose() / eig.eigenvalues[q];
    }
    inv /= common * common;
    Some(inv)
}

/// The regression of the module docs on the samples `idx` around `center`.
pub(super) fn fit_node(
    samples: &SamplesNd,
    idx: &[usize],
    center: &[f64],
    radius: f64,
    rc: f64,
    max_condition: f64,
    errors: KnnErrors,
) -> NodeFitNd {
    let m = samples.m;
    let u = unknowns(m);
    let k = idx.len();
    let scale = if radius > 0.0 { radius } else { 1.0 };
    let row = |p: usize| -> Vec<f64> {
        let a = samples.alpha_of(p);
        let v = samples.alpha_dot_of(p);
        let mut x = Vec::with_capacity(u);
        x.extend_from_slice(v);
        for &vj in v {
            for l in 0..m {
                x.push(vj * ((a[l] - center[l]) / scale));
            }
        }
        x
    };
    let mut xtx = DMatrix::<f64>::zeros(u, u);
    let mut xty = [vec![0.0; u], vec![0.0; u], vec![0.0; u]];
    let mut yty = [0.0; 3];
    for &p in idx {
        let x = row(p);
        for r in 0..u {
            for c in 0..u {
                xtx[(r, c)] += x[r] * x[c];
            }
            for i in 0..3 {
                xty[i][r] += x[r] * samples.xi[p][i];
            }
        }
        for i in 0..3 {
            yty[i] += samples.xi[p][i] * samples.xi[p][i];
        }
    }
    // one common scale (the RMS shape speed) for every column, as in 2-D
    let common = ((0..m).map(|j| xtx[(j, j)]).sum::<f64>() / m as f64).sqrt();
    if !(common > 0.0) {
        return NodeFitNd::unsupported(m, Support::Singular, k, radius, rc);
    }
    let Some(cov) = conditioned_inverse(&xtx, common, max_condition) else {
        return NodeFitNd::unsupported(m, Support::Singular, k, radius, rc);
    };
    let betas: Vec<Vec<f64>> = (0..3)
        .map(|i| {
            (0..u)
                .map(|r| (0..u).map(|c| cov[(r, c)] * xty[i][c]).sum())
                .collect()
        })
        .collect();
    let dot = |a: &[f64], b: &[f64]| -> f64 { a.iter().zip(b).map(|(x, y)| x * y).sum() };
    let mut order: Vec<usize> = idx.to_vec();
    order.sort_unstable();
    let rows: Vec<Vec<f64>> = order.iter().map(|&p| row(p)).collect();
    let e: Vec<[f64; 3]> = order
        .iter()
        .zip(&rows)
        .map(|(&p, x)| [0, 1, 2].map(|i| samples.xi[p][i] - dot(&betas[i], x)))
        .collect();
    let inflation = hac_inflation(samples, &order, &e);
    let jack = match errors {
        KnnErrors::PassJackknife => super::knn_jackknife::jackknife(
            samples,
            &order,
            &rows,
            &xtx,
            &xty,
            &betas,
            common,
            max_condition,
        ),
        KnnErrors::Inflated => None,
    };
    let dof = k as f64 - u as f64;
    let mut fit = NodeFitNd::unsupported(m, Support::Supported, k, radius, rc);
    let mut covs: Vec<DMatrix<f64>> = Vec::new();
    fit.jackknifed = jack.is_some();
    for i in 0..3 {
        let beta = &betas[i];
        let xtx_beta: Vec<f64> = (0..u)
            .map(|r| (0..u).map(|c| xtx[(r, c)] * beta[c]).sum())
            .collect();
        let rss = (yty[i] - 2.0 * dot(beta, &xty[i]) + dot(&xtx_beta, beta)).max(0.0);
        fit.residual_rms[i] = (rss / k as f64).sqrt();
        let sigma2 = if dof > 0.0 { rss / dof } else { f64::NAN } * inflation[i];
        fit.n_eff[i] = k as f64 / inflation[i];
        covs.push(match &jack {
            Some(jk) => jk[i].clone(),
            None => &cov * sigma2,
        });
    }
    fill(&mut fit, &betas, &covs, scale);
    fit
}

/// Sets A = −J, its gradient, standard errors and the CCF (with its delta-method standard
/// error) of `fit` from the coefficients `betas` and their covariances `covs` (per component,
/// the regression's layout: J, then ∂J/∂α scaled by `scale`).
pub(super) fn fill(fit: &mut NodeFitNd, betas: &[Vec<f64>], covs: &[DMatrix<f64>], scale: f64) {
    let m = fit.a.len() / 3;
    let mut var = vec![0.0; 3 * m];
    for i in 0..3 {
        let (beta, cv) = (&betas[i], &covs[i]);
        for j in 0..m {
            fit.a[i * m + j] = -beta[j];
            var[i * m + j] = cv[(j, j)];
            fit.stderr[i * m + j] = var[i * m + j].sqrt();
            for l in 0..m {
                fit.gradient[(i * m + j) * m + l] = -beta[m + j * m + l] / scale;
            }
        }
    }
    let mut p = 0;
    for i in 0..m {
        for j in i + 1..m {
            let col = |v: &[f64], c: usize| [v[c], v[m + c], v[2 * m + c]];
            let (ai, aj) = (col(&fit.a, i), col(&fit.a, j));
            let br = [
                ai[1] * aj[2] - aj[1] * ai[2],
                aj[0] * ai[2] - ai[0] * aj[2],
                0.0,
            ];
            let bv = bracket_variance(ai, aj, col(&var, i), col(&var, j));
            // −(∂A_j/∂α_i − ∂A_i/∂α_j) = (β_{m+jm+i} − β_{m+im+j}) / scale
            let (bj, bi) = (m + j * m + i, m + i * m + j);
            for r in 0..3 {
                let beta = &betas[r];
                fit.ccf[p][r] = (beta[bj] - beta[bi]) / scale + br[r];
                let cv = &covs[r];
                let curl_var = (cv[(bj, bj)] + cv[(bi, bi)] - 2.0 * cv[(bi, bj)]) / (scale * scale);
                fit.ccf_stderr[p][r] = (curl_var + bv[r]).sqrt();
            }
            p += 1;
        }
    }
}

/// Samples bucketed into cubes of side `cell` for radius queries in m dimensions.
struct Buckets {
    m: usize,
    lo: Vec<f64>,
    cell: f64,
    map: HashMap<Vec<i64>, Vec<usize>>,
}

impl Buckets {
    fn new(samples: &SamplesNd, cell: f64) -> Self {
        let m = samples.m;
        let mut lo = vec![f64::INFINITY; m];
        for p in 0..samples.len() {
            for (d, l) in lo.iter_mut().enumerate() {
                *l = l.min(samples.alpha_of(p)[d]);
            }
        }
        let mut b = Buckets {
            m,
            lo,
            cell,
            map: HashMap::new(),
        };
        for p in 0..samples.len() {
            let key = b.key(samples.alpha_of(p));
            b.map.entry(key).or_default().push(p);
        }
        b
    }

    fn key(&self, a: &[f64]) -> Vec<i64> {
        (0..self.m)
            .map(|d| ((a[d] - self.lo[d]) / self.cell).floor() as i64)
            .collect()
    }

    /// (distance², index) of every sample within `r` (≤ the cell side) of `center`.
    fn within(&self, samples: &SamplesNd, center: &[f64], r: f64) -> Vec<(f64, usize)> {
        let base = self.key(center);
        let mut out = Vec::new();
        for code in 0..3usize.pow(self.m as u32) {
            let mut key = base.clone();
            let mut c = code;
            for k in key.iter_mut() {
                *k += (c % 3) as i64 - 1;
                c /= 3;
            }
            if let Some(ps) = self.map.get(&key) {
                for &p in ps {
                    let a = samples.alpha_of(p);
                    let d2: f64 = (0..self.m).map(|d| (a[d] - center[d]).powi(2)).sum();
                    if d2.sqrt() <= r {
                        out.push((d2, p));
                    }
                }
            }
        }
        out
    }
}

fn adaptive_node(
    buckets: &Buckets,
    samples: &SamplesNd,
    center: &[f64],
    max_radius: f64,
    settings: &EmpiricalSettings,
    k_min: usize,
) -> (NodeFitNd, Option<PositionFit>) {
    let m = samples.m;
    let mut want = (4 * k_min).min(settings.k_max.max(k_min));
    let mut next_try = k_min;
    let mut singular = false;
    let mut best: Option<(NodeFitNd, Vec<usize>)> = None;
    // the position domain is used for m ≤ 2 (in 3-D its worst nodes, with few windows for 12
    // unknowns, were measured worse than the per-frame fit's; not yet validated there)
    let position = settings.domain == Domain::Position && samples.m <= 2 && samples.has_poses();
    let finish = |fit: NodeFitNd, idx: &[usize]| -> (NodeFitNd, Option<PositionFit>) {
        let pf = if position {
            let scale = if fit.radius > 0.0 { fit.radius } else { 1.0 };
            knn_position::fit(samples, idx, center, scale, settings.max_condition)
        } else {
            None
        };
        (fit, pf)
    };
    let mut near = buckets.within(samples, center, max_radius);
    let mut sorted = 0;
    loop {
        next_try = next_try.max(k_min);
        sorted = sort_prefix(&mut near, sorted, want);
        let within: Vec<(usize, f64)> = near
            .iter()
            .take(want)
            .map(|&(d2, p)| (p, d2.sqrt()))
            .collect();
        let exhausted = within.len() < want || want >= settings.k_max;
        let mut g = DMatrix::<f64>::zeros(m, m);
        let mut last_rcond = 0.0;
        for (kk0, &(p, _)) in within.iter().enumerate() {
            let v = samples.alpha_dot_of(p);
            for r in 0..m {
                for c in 0..m {
                    g[(r, c)] += v[r] * v[c];
                }
            }
            let kk = kk0 + 1;
            if kk < k_min {
                continue;
            }
            last_rcond = rcond(&g);
            if last_rcond >= settings.rcond && kk >= next_try {
                let idx: Vec<usize> = within[..kk].iter().map(|&(p, _)| p).collect();
                let fit = fit_node(
                    samples,
                    &idx,
                    center,
                    within[kk0].1,
                    last_rcond,
                    settings.max_condition,
                    settings.errors,
                );
                if fit.support == Support::Supported {
                    let n_eff = fit.n_eff.iter().fold(f64::INFINITY, |a, &v| a.min(v));
                    let passes = fit.jackknifed || settings.errors == KnnErrors::Inflated;
                    if n_eff >= settings.min_effective && passes {
                        return finish(fit, &idx);
                    }
                    let grow = (settings.min_effective / n_eff.max(1.0)).clamp(1.25, 4.0);
                    next_try = ((kk as f64 * grow).ceil() as usize).max(kk + 1);
                    best = Some((fit, idx));
                    continue;
                }
                singular = true;
                next_try = kk + kk.div_ceil(4);
            }
        }
        if exhausted {
            if let Some((fit, idx)) = best {
                return finish(fit, &idx);
            }
            let radius = within.last().map_or(f64::NAN, |w| w.1);
            let support = if within.len() < k_min {
                Support::TooFewSamples
            } else if singular {
                Support::Singular
            } else {
                Support::LowRcond
            };
            let fit = NodeFitNd::unsupported(m, support, within.len(), radius, last_rcond);
            return (fit, None);
        }
        want = (want * 4).min(settings.k_max);
    }
}

/// The nodes with a position-domain fit take its estimate and sandwich standard errors, with
/// the residual autocorrelation pooled over all of them (`knn_position.rs`); the others keep
/// the per-frame fit.
fn position_estimates(fits: Vec<(NodeFitNd, Option<PositionFit>)>) -> Vec<NodeFitNd> {
    let rho: Vec<_> = (0..knn_position::LEVELS)
        .map(|level| {
            knn_position::global_rho(
                fits.iter()
                    .filter_map(|(_, p)| p.as_ref())
                    .filter(|p| p.level == level),
            )
        })
        .collect();
    fits.into_par_iter()
        .map(|(mut fit, pf)| {
            if let Some(pf) = pf {
                let scale = if fit.radius > 0.0 { fit.radius } else { 1.0 };
                let covs: Vec<DMatrix<f64>> = (0..3)
                    .map(|i| pf.covariance(i, &rho[pf.level][i]))
                    .collect();
                fill(&mut fit, &pf.betas, &covs, scale);
                fit.jackknifed = false;
            }
            fit
        })
        .collect()
}

/// The reference program's fixed window around `center`: every sample with |δ_l| ≤ `half[l]`
/// (queried from `buckets` of side ≥ |half|), the same regression, no rcond test.
fn window_node(
    buckets: &Buckets,
    samples: &SamplesNd,
    center: &[f64],
    half: &[f64],
    max_condition: f64,
    errors: KnnErrors,
) -> NodeFitNd {
    let m = samples.m;
    let reach = half.iter().map(|h| h * h).sum::<f64>().sqrt();
    let mut found = buckets.within(samples, center, reach);
    found.retain(|&(_, p)| {
        let a = samples.alpha_of(p);
        (0..m).all(|l| (a[l] - center[l]).abs() <= half[l])
    });
    found.sort_unstable_by_key(|&(_, p)| p);
    let idx: Vec<usize> = found.iter().map(|&(_, p)| p).collect();
    let mut g = DMatrix::<f64>::zeros(m, m);
    for &p in &idx {
        let v = samples.alpha_dot_of(p);
        g += DMatrix::from_fn(m, m, |r, c| v[r] * v[c]);
    }
    let rc = rcond(&g);
    let radius = found.iter().map(|&(d2, _)| d2.sqrt()).fold(0.0, f64::max);
    if idx.len() < unknowns(m) {
        return NodeFitNd::unsupported(m, Support::TooFewSamples, idx.len(), radius, rc);
    }
    fit_node(samples, &idx, center, radius, rc, max_condition, errors)
}

/// The fits at `centers` by the neighbourhood rule of `settings` (the kNN within `max_radius`,
/// or the square window of half-width factor × `spacing` per axis), in parallel: the planar
/// [`super::fit_empirical`] and [`fit_empirical_nd`] both fit their nodes here.
pub(super) fn fit_centers(
    samples: &SamplesNd,
    centers: &[Vec<f64>],
    spacing: &[f64],
    max_radius: f64,
    settings: &EmpiricalSettings,
) -> Vec<NodeFitNd> {
    let k_min = settings.k_min.max(unknowns(samples.m));
    match settings.neighbourhood {
        Neighbourhood::AdaptiveKnn => {
            let buckets = Buckets::new(samples, max_radius);
            let fits: Vec<(NodeFitNd, Option<PositionFit>)> = centers
                .par_iter()
                .map(|c| adaptive_node(&buckets, samples, c, max_radius, settings, k_min))
                .collect();
            position_estimates(fits)
        }
        Neighbourhood::SquareWindow { factor } => {
            let half: Vec<f64> = spacing.iter().map(|h| factor * h).collect();
            let buckets = Buckets::new(samples, half.iter().map(|h| h * h).sum::<f64>().sqrt());
            centers
                .par_iter()
                .map(|c| {
                    window_node(
                        &buckets,
                        samples,
                        c,
                        &half,
                        settings.max_condition,
                        settings.errors,
                    )
                })
                .collect()
        }
    }
}

/// The grid's range per shape variable: `range` (one (lo, hi) per variable) or the samples'
/// bounding box; an error if a variable does not vary or the count is wrong.
pub(super) fn ranges_of(
    samples: &SamplesNd,
    range: Option<&[(f64, f64)]>,
) -> Result<Vec<(f64, f64)>> {
    let m = samples.m;
    let ranges: Vec<(f64, f64)> = match range {
        Some(r) if r.len() == m => r.to_vec(),
        Some(r) => {
            return Err(Error::invalid(
                "range",
                format!("{} ranges for {m} shape variables", r.len()),
            ));
        }
        None => (0..m)
            .map(|d| {
                (0..samples.len())
                    .map(|p| samples.alpha_of(p)[d])
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                        (lo.min(v), hi.max(v))
                    })
            })
            .collect(),
    };
    for (d, (lo, hi)) in ranges.iter().enumerate() {
        if !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return Err(Error::data(
                "samples",
                format!(
                    "shape variable {} spans ({lo}, {hi}): no grid to fit (it must vary)",
                    d + 1
                ),
            ));
        }
    }
    Ok(ranges)
}

/// Fits the m-D empirical connection (module docs) on the n^m grid over `range` (one (lo, hi)
/// per shape variable; None: the samples' bounding box), in parallel over nodes. Only the
/// rcond-adaptive kNN neighbourhood ([`Neighbourhood::AdaptiveKnn`]) is implemented in m-D.
pub fn fit_empirical_nd(
    samples: &SamplesNd,
    settings: &EmpiricalSettings,
    range: Option<&[(f64, f64)]>,
) -> Result<EmpiricalConnectionNd> {
    settings.validate()?;
    samples.check()?;
    let m = samples.m;
    if settings.neighbourhood != Neighbourhood::AdaptiveKnn {
        return Err(Error::invalid(
            "method",
            format!(
                "the square window is implemented for 2 shape variables; these samples have {m} \
                 (use the rcond-adaptive kNN)"
            ),
        ));
    }
    let n = settings.grid;
    let nodes = (0..m)
        .try_fold(1usize, |a, _| a.checked_mul(n))
        .filter(|&p| p <= MAX_NODES)
        .ok_or_else(|| {
            Error::invalid(
                "grid",
                format!("{n}^{m} nodes is more than {MAX_NODES}; use fewer nodes per axis"),
            )
        })?;
    let ranges = ranges_of(samples, range)?;
    let axes: Vec<Vec<f64>> = ranges
        .iter()
        .map(|&(lo, hi)| {
            (0..n)
                .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
                .collect()
        })
        .collect();
    let h = ranges
        .iter()
        .map(|(lo, hi)| (hi - lo) / (n - 1) as f64)
        .fold(0.0, f64::max);
    let max_radius = settings.max_radius.unwrap_or(h);
    let mut out = EmpiricalConnectionNd {
        m,
        axes,
        nodes: Vec::new(),
        settings: *settings,
        k_min: settings.k_min.max(unknowns(m)),
        n_samples: samples.len(),
    };
    let centers: Vec<Vec<f64>> = (0..nodes).map(|q| out.point(q)).collect();
    out.nodes = fit_centers(samples, &centers, &vec![h; m], max_radius, settings);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rng(seed: u64) -> impl FnMut() -> f64 {
        let mut x = seed;
        move || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            (x >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    #[test]
    fn recovers_a_linear_connection_in_three_dimensions() {
        // A_rj(α) = c_rj + Σ_l g_rjl α_l: the regression is exact (no noise), derivatives too.
        let c = |r: usize, j: usize| 0.1 * (r as f64 + 1.0) - 0.05 * j as f64;
        let g = |r: usize, j: usize, l: usize| 0.02 * ((r + 2 * j + 3 * l) % 5) as f64 - 0.04;
        let mut rnd = rng(99);
        let mut s = SamplesNd::new(3);
        for _ in 0..30_000 {
            let a: Vec<f64> = (0..3).map(|_| 2.0 * rnd() - 1.0).collect();
            let v: Vec<f64> = (0..3).map(|_| 2.0 * rnd() - 1.0).collect();
            let xi = [0, 1, 2].map(|r| {
                -(0..3)
                    .map(|j| (c(r, j) + (0..3).map(|l| g(r, j, l) * a[l]).sum::<f64>()) * v[j])
                    .sum::<f64>()
            });
            s.push(&a, &v, xi);
        }
        let fit = fit_empirical_nd(
            &s,
            &EmpiricalSettings {
                grid: 5,
                ..Default::default()
            },
            None,
        )
        .expect("fit");
        assert_eq!(fit.k_min, 12);
        assert!(fit.n_supported() >= 100, "{}", fit.n_supported());
        for (q, node) in fit.nodes.iter().enumerate() {
            if node.support != Support::Supported {
                continue;
            }
            let p = fit.point(q);
            for r in 0..3 {
                for j in 0..3 {
                    let exact = c(r, j) + (0..3).map(|l| g(r, j, l) * p[l]).sum::<f64>();
                    assert!((node.a[r * 3 + j] - exact).abs() < 1e-9, "node {q}");
                    for l in 0..3 {
                        assert!((node.gradient[(r * 3 + j) * 3 + l] - g(r, j, l)).abs() < 1e-8);
                    }
                }
            }
        }
    }
}
