//! The empirical connection of m ≠ 2 shape variables as the front ends report it (issue 18):
//! `geoswim empirical` on an m-D recording and `geoswim.empirical(...)` in Python fit, name and
//! summarise through [`fit_nd`], [`EmpiricalFitNd::arrays`] and [`EmpiricalFitNd::summary`], so
//! the CLI's `empirical.npz` / `empirical.json` and Python's result hold the same numbers.
//!
//! Estimators: the rcond-adaptive kNN regression in m dimensions ([`fit_empirical_nd`]: at each
//! node ξ_r ≈ −Σ_j (A_rj + ∇A_rj·δ) α̇_j, m + m² unknowns per component) always; with `smooth`
//! also the tensor-product spline fit ([`fit_smooth_nd`]: 3·m·(segments + 3)^m unknowns,
//! segments [`default_segments`]`(m)`), which is then the primary estimate (`A`, `ccf`, …; the
//! kNN's arrays carry `_knn`).
//!
//! Arrays (C order over the n^m nodes, the first shape variable slowest): `alpha` (P × m); the
//! smooth fit's `A` (n, …, n, 3, m), `A_stderr`, `gradient` (n, …, n, 3, m, m), `ccf` (n, …, n,
//! pairs, 3), `ccf_stderr`, `k`, `rcond`, `supported`, `smooth_supported`, `smooth_basis` (2m + 1),
//! `smooth_coef` (3 × p), `smooth_cov` (3 × p × p), `smooth_residual_rms` (3); the kNN's `A_knn`,
//! `A_knn_stderr`, `ccf_knn`, `ccf_knn_stderr`, `k_knn` (0 where unsupported), `supported_knn`;
//! with a model, `A_model` (3 × m at every node).

use crate::empirical::{
    EmpiricalConnectionNd, EmpiricalSettings, MAX_UNKNOWNS, Neighbourhood, NodeFitNd, SamplesNd,
    SmoothConnectionNd, SmoothSettings, Support, default_segments, fit_empirical_nd, fit_smooth_nd,
    smooth_unknowns, unknowns,
};
use crate::empirical_report::{
    CostOfDimension, EmpiricalSummary, GridSummary, KnnSummary, LogSummary, SettingsSummary,
    SmoothSummary, UnsupportedSummary,
};
use crate::error::{Error, Result};
use crate::trial::Trial;
use geoswim_core::System;

pub use crate::empirical::NamedArray;

/// The smooth m-D fit and its values on the grid of the kNN fit.
#[derive(Debug, Clone)]
pub struct SmoothFitNd {
    /// The spline fit.
    pub fit: SmoothConnectionNd,
    /// Its values and own support on the n^m grid.
    pub grid: EmpiricalConnectionNd,
}

/// The m-D empirical connection: the kNN regression and, when asked for, the smooth fit.
#[derive(Debug, Clone)]
pub struct EmpiricalFitNd {
    /// Shape variables m.
    pub m: usize,
    /// The rcond-adaptive kNN regression on the n^m grid.
    pub knn: EmpiricalConnectionNd,
    /// The smooth fit (the primary estimate when present).
    pub smooth: Option<SmoothFitNd>,
}

/// The grid ranges of `range` for m shape variables: none (the samples' bounding box), one
/// (lo, hi) for every axis, or one per axis; any other count is an error naming both.
pub fn ranges_for(range: Option<&[(f64, f64)]>, m: usize) -> Result<Option<Vec<(f64, f64)>>> {
    match range {
        None => Ok(None),
        Some([r]) => Ok(Some(vec![*r; m])),
        Some(r) if r.len() == m => Ok(Some(r.to_vec())),
        Some(r) => Err(Error::invalid(
            "range",
            format!(
                "{} (lo, hi) pairs for {m} shape variables: give one pair for every axis, or one \
                 for all",
                r.len()
            ),
        )),
    }
}

/// Fits the m-D empirical connection of `samples` (module docs) on the n^m grid of
/// `settings.grid` nodes per axis over `range` (per axis; None: the samples' bounding box);
/// with `smooth` also the spline fit. `settings.range` is ignored (it is 2-D).
pub fn fit_nd(
    samples: &SamplesNd,
    settings: &EmpiricalSettings,
    smooth: bool,
    range: Option<&[(f64, f64)]>,
) -> Result<EmpiricalFitNd> {
    let m = samples.m;
    if settings.neighbourhood != Neighbourhood::AdaptiveKnn {
        return Err(Error::invalid(
            "method",
            format!(
                "the square window is implemented for 2 shape variables; the recording has {m}: \
                 use knn"
            ),
        ));
    }
    let knn = fit_empirical_nd(samples, settings, range)?;
    let smooth = if smooth {
        let s = SmoothSettings {
            segments: default_segments(m),
            ..Default::default()
        };
        let fit = fit_smooth_nd(samples, &s, None)?;
        let grid = fit.to_grid(samples, settings, range)?;
        Some(SmoothFitNd { fit, grid })
    } else {
        None
    };
    Ok(EmpiricalFitNd { m, knn, smooth })
}

impl EmpiricalFitNd {
    /// The primary estimate on the grid: the smooth fit's when present, else the kNN's.
    pub fn primary(&self) -> &EmpiricalConnectionNd {
        self.smooth.as_ref().map_or(&self.knn, |s| &s.grid)
    }

    /// Nodes per axis n.
    pub fn nodes_per_axis(&self) -> usize {
        self.knn.axes.first().map_or(0, Vec::len)
    }

    /// The arrays of `empirical.npz` (module docs), `A_model` with `system`.
    pub fn arrays(&self, system: Option<&System>) -> Result<Vec<NamedArray>> {
        let m = self.m;
        let fit = &self.knn;
        let points = fit.nodes.len();
        let pairs = m * m.saturating_sub(1) / 2;
        let dims = vec![self.nodes_per_axis(); m];
        let with = |tail: &[usize]| -> Vec<usize> { dims.iter().chain(tail).copied().collect() };
        let flat = |f: &dyn Fn(&NodeFitNd) -> Vec<f64>| -> Vec<f64> {
            fit.nodes.iter().flat_map(f).collect()
        };
        let mut alpha = Vec::with_capacity(points * m);
        for q in 0..points {
            alpha.extend(fit.point(q));
        }
        let mut out: Vec<NamedArray> = vec![("alpha", vec![points, m], alpha)];
        if let Some(s) = &self.smooth {
            out.extend(smooth_arrays(&s.fit, &s.grid, &dims));
        }
        let supported = |f: &NodeFitNd| f.support == Support::Supported;
        out.push(("A_knn", with(&[3, m]), flat(&|f| f.a.clone())));
        out.push(("A_knn_stderr", with(&[3, m]), flat(&|f| f.stderr.clone())));
        out.push((
            "ccf_knn",
            with(&[pairs, 3]),
            flat(&|f| f.ccf.iter().flatten().copied().collect()),
        ));
        out.push((
            "ccf_knn_stderr",
            with(&[pairs, 3]),
            flat(&|f| f.ccf_stderr.iter().flatten().copied().collect()),
        ));
        out.push((
            "k_knn",
            dims.clone(),
            flat(&|f| vec![if supported(f) { f.k as f64 } else { 0.0 }]),
        ));
        out.push((
            "supported_knn",
            dims.clone(),
            flat(&|f| vec![f64::from(u8::from(supported(f)))]),
        ));
        if let Some(s) = system {
            let mut model = Vec::with_capacity(points * 3 * m);
            for q in 0..points {
                let p = fit.point(q);
                let a = s.connection(&p).map_err(|e| {
                    Error::data(format!("the model's A at node {p:?}"), e.to_string())
                })?;
                for r in 0..3 {
                    model.extend((0..m).map(|c| a[(r, c)]));
                }
            }
            out.push(("A_model", with(&[3, m]), model));
        }
        Ok(out)
    }

    /// The summary of `empirical.json` for the fit of `trials` (every key but `files` and
    /// `holdout`; docs/interfaces.md §6): `comparison` against `system` when given (else null;
    /// [`EmpiricalConnectionNd::compare_with`]), `arrays` the shapes of [`Self::arrays`].
    pub fn summary(
        &self,
        trials: &[Trial],
        settings: &EmpiricalSettings,
        system: Option<&System>,
    ) -> Result<EmpiricalSummary> {
        let m = self.m;
        let fit = &self.knn;
        let compare = |f: &EmpiricalConnectionNd| system.map(|s| f.compare_with(s)).transpose();
        let comparison_knn = compare(fit)?;
        let comparison = match &self.smooth {
            Some(s) => compare(&s.grid)?,
            None => comparison_knn.clone(),
        };
        let arrays = self
            .arrays(system)?
            .into_iter()
            .map(|(name, shape, _)| (name.to_string(), shape))
            .collect();
        let primary = self.primary();
        let supported = primary.n_supported();
        let estimator = if self.smooth.is_some() {
            "smooth"
        } else {
            "knn"
        };
        let mut cost = CostOfDimension {
            note: format!(
                "each kNN node regresses A and its first derivatives: m + m^2 = {} unknowns per \
                 body component, so at least that many neighbours (k_min = max(--k-min, m + \
                 m^2)) spread in all {m} directions",
                unknowns(m)
            ),
            smooth_max_unknowns: None,
            smooth_note: None,
            smooth_unknowns: None,
            unknowns_per_component: unknowns(m),
        };
        let mut smooth = None;
        if let Some(s) = &self.smooth {
            let f = &s.fit;
            let segments = f.segments();
            let total = smooth_unknowns(m, segments).unwrap_or(usize::MAX);
            cost.smooth_unknowns = Some(total);
            cost.smooth_max_unknowns = Some(MAX_UNKNOWNS);
            cost.smooth_note = Some(format!(
                "the smooth fit has 3·m·(segments + 3)^m = 3·{m}·{}^{m} = {total} unknowns \
                 ({segments} segments per axis, the finest within the default budget); dense \
                 normal matrices of (m (segments + 3)^m)² entries; more than {MAX_UNKNOWNS} are \
                 refused",
                segments + 3
            ));
            let mut summary = SmoothSummary::new(f, segments, supported);
            summary.chord_scale = Some(f.chord_scale.clone());
            smooth = Some(summary);
        }
        let mut knn_settings = SettingsSummary::new(settings, fit.k_min, estimator);
        knn_settings.min_effective = Some(settings.min_effective);
        Ok(EmpiricalSummary {
            advice: None,
            arrays: Some(arrays),
            comparison: Some(comparison),
            convention: "xi = -A alpha_dot",
            cost_of_dimension: Some(cost),
            estimator,
            files: Vec::new(),
            grid: GridSummary {
                alpha1: None,
                alpha2: None,
                indexing: Some(
                    "C order: the first shape variable varies slowest; alpha[k] is node k",
                ),
                nodes: self.nodes_per_axis(),
                points: Some(fit.nodes.len()),
                range: Some(fit.axes.iter().map(|a| [a[0], a[a.len() - 1]]).collect()),
            },
            holdout: None,
            knn: self.smooth.as_ref().map(|_| KnnSummary {
                comparison: Some(comparison_knn),
                min_effective: settings.min_effective,
                supported: fit.n_supported(),
            }),
            logs: trials.iter().map(|t| LogSummary::of(t, false)).collect(),
            model_comparison: None,
            model_comparison_knn: None,
            model_comparison_optimal: None,
            optimal: None,
            samples: fit.n_samples,
            settings: knn_settings,
            shape_variables: Some(m),
            smooth,
            supported,
            units: "body lengths per second and rad/s",
            unsupported: UnsupportedSummary::count(primary.nodes.iter().map(|n| n.support), true),
        })
    }
}

/// The smooth fit's arrays (module docs).
fn smooth_arrays(
    f: &SmoothConnectionNd,
    g: &EmpiricalConnectionNd,
    dims: &[usize],
) -> Vec<NamedArray> {
    let m = f.m();
    let pairs = m * m.saturating_sub(1) / 2;
    let with = |tail: &[usize]| -> Vec<usize> { dims.iter().chain(tail).copied().collect() };
    let flat =
        |h: &dyn Fn(&NodeFitNd) -> Vec<f64>| -> Vec<f64> { g.nodes.iter().flat_map(h).collect() };
    let supported = flat(&|n| vec![f64::from(u8::from(n.support == Support::Supported))]);
    let p = f.n_coefficients();
    let mut basis: Vec<f64> = f.basis().iter().flat_map(|&(lo, h)| [lo, h]).collect();
    basis.push(f.segments() as f64);
    let mut cov = Vec::with_capacity(3 * p * p);
    for i in 0..3 {
        // row-major p × p (symmetric up to rounding)
        cov.extend(f.covariance(i).transpose().iter().copied());
    }
    vec![
        ("A", with(&[3, m]), flat(&|n| n.a.clone())),
        ("A_stderr", with(&[3, m]), flat(&|n| n.stderr.clone())),
        ("gradient", with(&[3, m, m]), flat(&|n| n.gradient.clone())),
        (
            "ccf",
            with(&[pairs, 3]),
            flat(&|n| n.ccf.iter().flatten().copied().collect()),
        ),
        (
            "ccf_stderr",
            with(&[pairs, 3]),
            flat(&|n| n.ccf_stderr.iter().flatten().copied().collect()),
        ),
        ("k", dims.to_vec(), flat(&|n| vec![n.k as f64])),
        ("rcond", dims.to_vec(), flat(&|n| vec![n.rcond])),
        ("supported", dims.to_vec(), supported.clone()),
        ("smooth_supported", dims.to_vec(), supported),
        ("smooth_basis", vec![2 * m + 1], basis),
        (
            "smooth_coef",
            vec![3, p],
            (0..3).flat_map(|i| f.coefficients(i).to_vec()).collect(),
        ),
        ("smooth_cov", vec![3, p, p], cov),
        ("smooth_residual_rms", vec![3], f.residual_rms.to_vec()),
    ]
}
