//! The planar (m = 2) empirical analysis of `geoswim empirical` and `geoswim.empirical(...)`
//! ([`analyse`]): the primary estimate on the grid (the smooth fit's, or the kNN's / square
//! window's alone), the kNN beside the smooth fit, the data-defined field and its optimal
//! coordinates with bootstrap standard errors, the model's fields and the comparisons, the
//! excitation advice, the arrays of `empirical.npz` ([`EmpiricalAnalysis::arrays`]) and the
//! summary of `empirical.json` ([`EmpiricalSummary`]).

use geoswim_core::{Gait, System};
use serde_json::Value;

use super::{
    EmpiricalSummary, GridSummary, KnnSummary, LogSummary, ModelComparison, ModelFields, NpzArray,
    OptimalComparison, OptimalReport, OptimalSummary, SettingsSummary, SmoothSummary,
    UnsupportedSummary, method_name,
};
use crate::empirical::{
    EmpiricalConnection, EmpiricalField, EmpiricalOptimal, EmpiricalSettings, NodeFit,
    OptimalSettings, Samples, SmoothConnection, SmoothSettings, Support, excitation_advice,
    fit_empirical, fit_empirical_smooth, optimal_with_uncertainty,
};
use crate::error::Result;
use crate::trial::Trial;

/// The planar analysis of [`analyse`].
#[derive(Debug, Clone)]
pub struct EmpiricalAnalysis {
    /// The summary of `empirical.json` (without `files` and `holdout`).
    pub summary: EmpiricalSummary,
    /// The primary estimate on the grid: the smooth fit's, else the kNN's (or window's).
    pub fit: EmpiricalConnection,
    /// With poor support: the advice (the summary's `advice`) and the gait that would cover
    /// it ([`excitation_advice`]).
    pub advice: Option<(Value, Gait)>,
    /// The smooth fit and what is made of it.
    pub smooth: Option<SmoothAnalysis>,
    /// The model's A and DA on the grid's nodes.
    pub model: Option<ModelFields>,
    /// The samples fitted.
    pub samples: Samples,
}

/// The smooth fit of [`EmpiricalAnalysis`] and what is made of it.
#[derive(Debug, Clone)]
pub struct SmoothAnalysis {
    /// The spline fit.
    pub fit: SmoothConnection,
    /// The kNN estimate beside it.
    pub knn: EmpiricalConnection,
    /// The fit as a data-defined field (its own support).
    pub field: EmpiricalField,
    /// The data's optimal coordinates with bootstrap standard errors (None: they could not
    /// be made, `optimal.error` of the summary) and the model's A_opt and DA_opt on their
    /// nodes ([`ModelFields::optimal`]).
    pub optimal: Option<(EmpiricalOptimal, Option<ModelFields>)>,
}

/// Fits the planar empirical connection of `trials` (all m = 2) with `settings`: with `smooth`
/// the spline fit ([`fit_empirical_smooth`], [`SmoothSettings::default`]) is the primary
/// estimate and the kNN ([`fit_empirical`]) is reported beside it, and the data's optimal
/// coordinates are made ([`optimal_with_uncertainty`], [`OptimalSettings::default`]; a failure
/// is reported in `optimal.error`); with `system` the model's fields on the same nodes and the
/// comparisons ([`ModelComparison`], [`OptimalComparison`]).
pub fn analyse(
    trials: &[Trial],
    settings: &EmpiricalSettings,
    smooth: bool,
    system: Option<&System>,
) -> Result<EmpiricalAnalysis> {
    let samples = Samples::from_motions(trials.iter().map(|t| &t.motion))?;
    let local = fit_empirical(&samples, settings)?;
    let (fit, smooth_parts) = if smooth {
        let (grid, spline) = fit_empirical_smooth(&samples, settings, &SmoothSettings::default())?;
        (grid, Some((spline, local)))
    } else {
        (local, None)
    };
    let model = system.map(|s| ModelFields::body(&fit, s)).transpose()?;
    let mut optimal_error = None;
    let smooth_analysis = match smooth_parts {
        None => None,
        Some((spline, knn)) => {
            let field = EmpiricalField::new(spline.clone(), &fit, None)?;
            let optimal = match optimal_with_uncertainty(&field, &OptimalSettings::default()) {
                Ok(o) => {
                    let m = system.map(|s| ModelFields::optimal(&o, s)).transpose()?;
                    Some((o, m))
                }
                Err(e) => {
                    optimal_error = Some(e.to_string());
                    None
                }
            };
            Some(SmoothAnalysis {
                fit: spline,
                knn,
                field,
                optimal,
            })
        }
    };
    let advice = excitation_advice(&fit);
    let count = |s: Support| fit.nodes.iter().filter(|n| n.support == s).count();
    let first_last = |v: &[f64]| [v[0], v[v.len() - 1]];
    let method = method_name(fit.settings.neighbourhood);
    let compare = |f: &EmpiricalConnection| {
        system
            .zip(model.as_ref())
            .map(|(s, m)| ModelComparison::new(f, m, s))
    };
    let sa = smooth_analysis.as_ref();
    let optimal = sa.and_then(|a| a.optimal.as_ref());
    let summary = EmpiricalSummary {
        advice: advice.as_ref().map(|(a, _)| a.clone()),
        arrays: None,
        comparison: None,
        convention: "xi = -A alpha_dot",
        cost_of_dimension: None,
        estimator: if smooth { "smooth" } else { method },
        files: Vec::new(),
        grid: GridSummary {
            alpha1: Some(first_last(&fit.alpha1)),
            alpha2: Some(first_last(&fit.alpha2)),
            indexing: None,
            nodes: fit.alpha1.len(),
            points: None,
            range: None,
        },
        holdout: None,
        knn: sa.map(|a| KnnSummary {
            comparison: None,
            min_effective: a.knn.settings.min_effective,
            supported: a.knn.n_supported(),
        }),
        logs: trials.iter().map(|t| LogSummary::of(t, true)).collect(),
        model_comparison: compare(&fit),
        model_comparison_knn: sa.and_then(|a| compare(&a.knn)),
        model_comparison_optimal: match (optimal, system) {
            (Some((o, Some(m))), Some(s)) => Some(OptimalComparison::new(o, m, s)),
            _ => None,
        },
        optimal: match (optimal, optimal_error) {
            (Some((o, _)), _) => Some(OptimalReport::Made(OptimalSummary::new(o))),
            (None, Some(error)) => Some(OptimalReport::Failed { error }),
            (None, None) => None,
        },
        samples: fit.n_samples,
        settings: SettingsSummary::new(&fit.settings, fit.settings.k_min, method),
        shape_variables: None,
        smooth: sa.map(|a| {
            let f = &a.field;
            let mut s = SmoothSummary::new(&a.fit, a.fit.settings.segments, f.n_supported());
            s.support = Some(f.describe_support());
            s
        }),
        supported: count(Support::Supported),
        units: "body lengths per second and rad/s; alpha in rad per body length",
        unsupported: UnsupportedSummary::count(fit.nodes.iter().map(|n| n.support), false),
    };
    Ok(EmpiricalAnalysis {
        summary,
        fit,
        advice,
        smooth: smooth_analysis,
        model,
        samples,
    })
}

impl EmpiricalAnalysis {
    /// The arrays of `empirical.npz` (docs/interfaces.md §6), N₁ × N₂ nodes: `alpha1`,
    /// `alpha2`; the primary estimate's `A` (N₁, N₂, 3, 2), `supported` (bool), `k`, `radius`,
    /// `rcond`, `stderr`, `residual_rms` (…, 3), `gradient` (…, 3, 2, 2), `ccf`, `ccf_stderr`,
    /// `n_eff` (…, 3); the kNN's beside the smooth fit with the suffix `_knn`; the smooth fit
    /// (`smooth_basis` [lo₁, h₁, lo₂, h₂, segments], `smooth_coef` 3 × p, `smooth_cov`
    /// 3 × p × p, `smooth_residual_rms`) and its own support `smooth_supported`; with a model
    /// `A_model`, `ccf_model`; with optimal coordinates `A_opt`, `A_opt_stderr`, `ccf_opt`,
    /// `ccf_opt_stderr`, `beta_opt`, `beta_opt_stderr`, `ccf_stderr_bootstrap`, `opt_inside`
    /// (bool), `opt_domain` (2 × 2) and with a model `A_opt_model`, `ccf_opt_model`.
    pub fn arrays(&self) -> Vec<NpzArray> {
        let fit = &self.fit;
        let (n1, n2) = (fit.alpha1.len(), fit.alpha2.len());
        let a32 =
            |v: &[[[f64; 2]; 3]]| -> Vec<f64> { v.iter().flatten().flatten().copied().collect() };
        let a3 = |v: &[[f64; 3]]| -> Vec<f64> { v.iter().flatten().copied().collect() };
        let mut out = vec![
            NpzArray::f64("alpha1", &[n1], fit.alpha1.clone()),
            NpzArray::f64("alpha2", &[n2], fit.alpha2.clone()),
        ];
        out.extend(node_arrays(fit, ""));
        let sa = self.smooth.as_ref();
        if let Some(a) = sa {
            out.extend(node_arrays(&a.knn, "_knn"));
        }
        if let Some(m) = sa.map(|a| &a.fit) {
            // The smooth fit itself: `--system empirical.npz` evaluates it.
            for (name, shape, data) in m.to_parts().to_arrays() {
                out.push(NpzArray::f64(name, &shape, data));
            }
        }
        if let Some(f) = sa.map(|a| &a.field) {
            // The data-defined system's support (the fit's own rule; `supported` is the grid's).
            out.push(NpzArray::bool(
                "smooth_supported",
                &[n1, n2],
                f.supported_mask().to_vec(),
            ));
        }
        if let Some(m) = &self.model {
            out.push(NpzArray::f64("A_model", &[n1, n2, 3, 2], a32(&m.a)));
            out.push(NpzArray::f64("ccf_model", &[n1, n2, 3], a3(&m.ccf)));
        }
        if let Some((o, model_optimal)) = sa.and_then(|a| a.optimal.as_ref()) {
            let [(l1, h1), (l2, h2)] = o.domain;
            out.extend([
                NpzArray::f64("A_opt", &[n1, n2, 3, 2], a32(&o.a)),
                NpzArray::f64("A_opt_stderr", &[n1, n2, 3, 2], a32(&o.a_stderr)),
                NpzArray::f64("ccf_opt", &[n1, n2, 3], a3(&o.ccf)),
                NpzArray::f64("ccf_opt_stderr", &[n1, n2, 3], a3(&o.ccf_stderr)),
                NpzArray::f64("beta_opt", &[n1, n2, 3], a3(&o.beta)),
                NpzArray::f64("beta_opt_stderr", &[n1, n2, 3], a3(&o.beta_stderr)),
                NpzArray::f64(
                    "ccf_stderr_bootstrap",
                    &[n1, n2, 3],
                    a3(&o.ccf_body_stderr_bootstrap),
                ),
                NpzArray::bool("opt_inside", &[n1, n2], o.inside.clone()),
                NpzArray::f64("opt_domain", &[2, 2], vec![l1, h1, l2, h2]),
            ]);
            if let Some(m) = model_optimal {
                out.push(NpzArray::f64("A_opt_model", &[n1, n2, 3, 2], a32(&m.a)));
                out.push(NpzArray::f64("ccf_opt_model", &[n1, n2, 3], a3(&m.ccf)));
            }
        }
        out
    }
}

/// The per-node arrays of one estimator, names ending in `suffix`.
fn node_arrays(fit: &EmpiricalConnection, suffix: &str) -> Vec<NpzArray> {
    let (n1, n2) = (fit.alpha1.len(), fit.alpha2.len());
    let name = |s: &str| format!("{s}{suffix}");
    let flat =
        |f: &dyn Fn(&NodeFit) -> Vec<f64>| -> Vec<f64> { fit.nodes.iter().flat_map(f).collect() };
    let supported = fit.nodes.iter().map(|n| n.support == Support::Supported);
    vec![
        NpzArray::f64(
            name("A"),
            &[n1, n2, 3, 2],
            flat(&|n| n.a.iter().flatten().copied().collect()),
        ),
        NpzArray::bool(name("supported"), &[n1, n2], supported.collect()),
        NpzArray::f64(name("k"), &[n1, n2], flat(&|n| vec![n.k as f64])),
        NpzArray::f64(name("radius"), &[n1, n2], flat(&|n| vec![n.radius])),
        NpzArray::f64(name("rcond"), &[n1, n2], flat(&|n| vec![n.rcond])),
        NpzArray::f64(
            name("stderr"),
            &[n1, n2, 3, 2],
            flat(&|n| n.stderr.iter().flatten().copied().collect()),
        ),
        NpzArray::f64(
            name("residual_rms"),
            &[n1, n2, 3],
            flat(&|n| n.residual_rms.to_vec()),
        ),
        NpzArray::f64(
            name("gradient"),
            &[n1, n2, 3, 2, 2],
            flat(&|n| n.gradient.iter().flatten().flatten().copied().collect()),
        ),
        NpzArray::f64(name("ccf"), &[n1, n2, 3], flat(&|n| n.ccf().to_vec())),
        NpzArray::f64(
            name("ccf_stderr"),
            &[n1, n2, 3],
            flat(&|n| n.ccf_stderr.to_vec()),
        ),
        NpzArray::f64(name("n_eff"), &[n1, n2, 3], flat(&|n| n.n_eff.to_vec())),
    ]
}
