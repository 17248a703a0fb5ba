//! The summary of `empirical.json` as typed results (docs/interfaces.md §6): one
//! [`EmpiricalSummary`] for planar and m-D fits and its parts. Fields are declared in
//! alphabetical order, the order of the file's keys.

use std::collections::BTreeMap;
use std::path::PathBuf;

use serde::Serialize;
use serde_json::Value;

use super::{ModelComparison, OptimalComparison, median_finite, sorted};
use crate::empirical::{
    EmpiricalOptimal, EmpiricalSettings, HoldoutPrediction, HoldoutSummary, ModelComparisonNd,
    Neighbourhood, SmoothConnectionNd, Support,
};
use crate::trial::Trial;

/// The grid (`grid`): planar, each axis's first and last node; m-D, the node order, the
/// node count n^m and the ranges; both the nodes per axis.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GridSummary {
    /// Planar: [α₁ first, α₁ last].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha1: Option<[f64; 2]>,
    /// Planar: [α₂ first, α₂ last].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub alpha2: Option<[f64; 2]>,
    /// m-D: how the nodes are ordered.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub indexing: Option<&'static str>,
    /// Nodes per axis n (planar: of α₁).
    pub nodes: usize,
    /// m-D: nodes n^m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub points: Option<usize>,
    /// m-D: per axis [first node, last node].
    #[serde(skip_serializing_if = "Option::is_none")]
    pub range: Option<Vec<[f64; 2]>>,
}

/// The data's optimal coordinates (`optimal`, [`crate::empirical::optimal_with_uncertainty`]). The medians run
/// over the nodes inside the coordinates' rectangle (finite values only, upper median, per row
/// r of (x, y, θ)).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptimalSummary {
    /// `optimal`.
    pub coords: &'static str,
    /// The rectangle [[lo₁, hi₁], [lo₂, hi₂]].
    pub domain: [[f64; 2]; 2],
    /// Bootstrap draws asked for.
    pub draws: usize,
    /// Bootstrap draws used.
    pub draws_used: usize,
    /// Finite-element nodes per axis.
    pub fe_nodes: usize,
    /// Per row: median of |se(A_opt,r)| = √(se(A_opt,r1)² + se(A_opt,r2)²).
    #[serde(rename = "median_A_opt_stderr")]
    pub median_a_opt_stderr: [f64; 3],
    /// Per row: median of |DA_opt,r|.
    pub median_abs_ccf_opt: [f64; 3],
    /// Per row: median of se(DA_opt,r).
    pub median_ccf_opt_stderr: [f64; 3],
    /// Grid nodes inside the rectangle.
    pub nodes_inside: usize,
    /// The shape where β = 0.
    pub reference: [f64; 2],
    /// The bootstrap's seed.
    pub seed: u64,
}

impl OptimalSummary {
    /// The summary of `o`.
    pub fn new(o: &EmpiricalOptimal) -> Self {
        let inside: Vec<usize> = (0..o.inside.len()).filter(|&q| o.inside[q]).collect();
        let per_row = |f: &dyn Fn(usize, usize) -> f64| -> [f64; 3] {
            std::array::from_fn(|r| median_finite(inside.iter().map(|&q| f(q, r)).collect()))
        };
        let [(l1, h1), (l2, h2)] = o.domain;
        OptimalSummary {
            coords: "optimal",
            domain: [[l1, h1], [l2, h2]],
            draws: o.settings.draws,
            draws_used: o.draws_used,
            fe_nodes: o.settings.fe_nodes,
            median_a_opt_stderr: per_row(&|q, r| o.a_stderr[q][r][0].hypot(o.a_stderr[q][r][1])),
            median_abs_ccf_opt: per_row(&|q, r| o.ccf[q][r].abs()),
            median_ccf_opt_stderr: per_row(&|q, r| o.ccf_stderr[q][r]),
            nodes_inside: inside.len(),
            reference: o.reference,
            seed: o.settings.seed,
        }
    }
}

/// `optimal`: the summary, or why the optimal coordinates could not be made.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum OptimalReport {
    /// They were made.
    Made(OptimalSummary),
    /// They were not: the error.
    Failed {
        /// The error's message.
        error: String,
    },
}

/// `empirical.json` (docs/interfaces.md §6; keys alphabetical) of a planar fit
/// ([`super::analyse`]) or of an m-D one ([`crate::empirical_nd::EmpiricalFitNd::summary`]:
/// `arrays`, `comparison`, `cost_of_dimension`, `shape_variables`). `files` and `holdout` are
/// the writer's (the CLI's); empty / None they are left out.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EmpiricalSummary {
    /// Planar, where support is poor: where and why, and the gait written
    /// ([`crate::empirical::excitation_advice`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub advice: Option<Value>,
    /// m-D: the shape of every array of `empirical.npz` by name.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub arrays: Option<BTreeMap<String, Vec<usize>>>,
    /// m-D: the primary estimate against the model (null without one).
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "sorted")]
    pub comparison: Option<Option<ModelComparisonNd>>,
    /// `xi = -A alpha_dot`.
    pub convention: &'static str,
    /// m-D: the unknowns of the estimators.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub cost_of_dimension: Option<CostOfDimension>,
    /// `smooth`, `knn` or `window`: the estimator of the primary arrays.
    pub estimator: &'static str,
    /// The files written.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub files: Vec<String>,
    /// The grid.
    pub grid: GridSummary,
    /// The held-out prediction.
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "sorted")]
    pub holdout: Option<HoldoutReport>,
    /// The kNN beside the smooth fit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub knn: Option<KnnSummary>,
    /// The logs fitted.
    pub logs: Vec<LogSummary>,
    /// Planar: the primary estimate against the model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_comparison: Option<ModelComparison>,
    /// Planar: the kNN beside the smooth fit against the model.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_comparison_knn: Option<ModelComparison>,
    /// Planar: the data's optimal coordinates against the model's.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub model_comparison_optimal: Option<OptimalComparison>,
    /// Planar: the data's optimal coordinates (smooth fit).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub optimal: Option<OptimalReport>,
    /// Samples fitted.
    pub samples: usize,
    /// The kNN's (or window's) settings.
    pub settings: SettingsSummary,
    /// m-D: shape variables m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shape_variables: Option<usize>,
    /// The smooth fit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smooth: Option<SmoothSummary>,
    /// Supported nodes of the primary estimate.
    pub supported: usize,
    /// The units of A.
    pub units: &'static str,
    /// Unsupported nodes of the primary estimate by reason.
    pub unsupported: UnsupportedSummary,
}

/// The cost of the dimension (`cost_of_dimension`): the unknowns of each estimator.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CostOfDimension {
    /// The kNN's unknowns in words.
    pub note: String,
    /// The most smooth-fit unknowns accepted.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smooth_max_unknowns: Option<usize>,
    /// The smooth fit's unknowns in words.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smooth_note: Option<String>,
    /// The smooth fit's unknowns 3·m·(segments + 3)^m.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub smooth_unknowns: Option<usize>,
    /// The kNN's unknowns per body component, m + m².
    pub unknowns_per_component: usize,
}

/// One fitted log (`logs[]`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LogSummary {
    /// How the log's axes were mapped to the plane (planar logs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub axis_map: Option<String>,
    /// Marker samples filled by the cleaner (planar logs).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub filled: Option<usize>,
    /// Frames of the log.
    pub frames: usize,
    /// The log's path.
    pub path: PathBuf,
    /// Frames usable as samples.
    pub usable_frames: usize,
}

impl LogSummary {
    /// The summary of `t`; `cleaning`: with the cleaner's axis map and fills (planar).
    pub fn of(t: &Trial, cleaning: bool) -> Self {
        LogSummary {
            axis_map: cleaning.then(|| t.clean_report.axis_map.clone()),
            filled: cleaning.then_some(t.clean_report.filled),
            frames: t.motion.len(),
            path: t.path.clone(),
            usable_frames: t.motion.n_usable(),
        }
    }
}

/// The kNN estimator's settings (`settings`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SettingsSummary {
    /// Largest neighbourhood.
    pub k_max: usize,
    /// Smallest neighbourhood (in m-D the effective max(k_min, m + m²)).
    pub k_min: usize,
    /// Largest condition number of the design.
    pub max_condition: f64,
    /// Largest neighbourhood radius (null: the grid spacing).
    pub max_radius: Option<f64>,
    /// `knn`, `window` or (m-D) `smooth`.
    pub method: String,
    /// Smallest effective sample size (m-D).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub min_effective: Option<f64>,
    /// rcond threshold τ.
    pub rcond: f64,
}

impl SettingsSummary {
    /// The kNN's `settings` with `k_min` and the method's name.
    pub(crate) fn new(s: &EmpiricalSettings, k_min: usize, method: &str) -> Self {
        SettingsSummary {
            k_max: s.k_max,
            k_min,
            max_condition: s.max_condition,
            max_radius: s.max_radius,
            method: method.to_string(),
            min_effective: None,
            rcond: s.rcond,
        }
    }
}

/// The name of a neighbourhood rule: `knn` or `window`.
pub fn method_name(n: Neighbourhood) -> &'static str {
    match n {
        Neighbourhood::AdaptiveKnn => "knn",
        Neighbourhood::SquareWindow { .. } => "window",
    }
}

/// Unsupported nodes by reason (`unsupported`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct UnsupportedSummary {
    /// Nodes whose estimate is too imprecise (m-D smooth fit's own support).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub imprecise: Option<usize>,
    /// Nodes whose shape velocities span one direction only.
    pub low_rcond: usize,
    /// Nodes with a singular design.
    pub singular: usize,
    /// Nodes with too few samples within the radius.
    pub too_few_samples: usize,
}

impl UnsupportedSummary {
    /// Counts the reasons in `support`; with `imprecise` also [`Support::Imprecise`].
    pub(crate) fn count(support: impl Iterator<Item = Support> + Clone, imprecise: bool) -> Self {
        let count = |s: Support| support.clone().filter(|&n| n == s).count();
        UnsupportedSummary {
            imprecise: imprecise.then(|| count(Support::Imprecise)),
            low_rcond: count(Support::LowRcond),
            singular: count(Support::Singular),
            too_few_samples: count(Support::TooFewSamples),
        }
    }
}

/// The smooth fit (`smooth`): its settings, penalties and fit statistics
/// ([`crate::empirical::SmoothConnectionNd`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SmoothSummary {
    /// Frames per cross-validation block.
    pub block_frames: usize,
    /// Cross-validation blocks.
    pub blocks: usize,
    /// Per axis: the chord scale of the m-D fit.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub chord_scale: Option<Vec<f64>>,
    /// Per component: the cross-validated mean squared error at the chosen λ.
    pub cv_mse: [f64; 3],
    /// `velocity` or `position`.
    pub domain: &'static str,
    /// Per component: the residual RMS of the fit on its own data.
    pub fit_residual_rms: [f64; 3],
    /// Cross-validation folds.
    pub folds: usize,
    /// Per component: the roughness penalty λ chosen.
    pub lambda: [f64; 3],
    /// Per component: the residual RMS.
    pub residual_rms: [f64; 3],
    /// Spline segments per axis.
    pub segments: usize,
    /// The fit's own support in words (planar: [`crate::empirical::EmpiricalField::describe_support`]).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub support: Option<String>,
    /// Nodes in the fit's own support.
    pub supported: usize,
    /// Per component: the variance inflation for serial correlation.
    pub variance_inflation: [f64; 3],
    /// Window length (s) of the position-domain fit.
    pub window_s: f64,
    /// Windows of the position-domain fit.
    pub windows: usize,
}

impl SmoothSummary {
    /// The summary of `f` with `segments` per axis and `supported` nodes.
    pub(crate) fn new(f: &SmoothConnectionNd, segments: usize, supported: usize) -> Self {
        SmoothSummary {
            block_frames: f.settings.block_frames,
            blocks: f.n_blocks,
            chord_scale: None,
            cv_mse: f.cv_mse,
            domain: f.domain.as_str(),
            fit_residual_rms: f.fit_residual_rms,
            folds: f.settings.folds,
            lambda: f.lambda,
            residual_rms: f.residual_rms,
            segments,
            support: None,
            supported,
            variance_inflation: f.inflation,
            window_s: f.settings.window_s,
            windows: f.n_windows,
        }
    }
}

/// The kNN estimator beside the smooth one (`knn`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct KnnSummary {
    /// m-D: the kNN's comparison with the model (null without one); planar: absent (see
    /// `model_comparison_knn`).
    #[serde(skip_serializing_if = "Option::is_none", serialize_with = "sorted")]
    pub comparison: Option<Option<ModelComparisonNd>>,
    /// Smallest effective sample size of a supported node.
    pub min_effective: f64,
    /// Nodes the kNN supports.
    pub supported: usize,
}

/// The held-out prediction (`holdout`): the log's path and the prediction's summary.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HoldoutReport {
    /// Draws of the trajectory's prediction interval (planar).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub draws: Option<usize>,
    /// The held-out log.
    pub path: PathBuf,
    /// The prediction's summary.
    #[serde(flatten)]
    pub summary: HoldoutSummary,
}

impl HoldoutReport {
    /// The report of the prediction `p` of the log at `path`; `draws`: the trajectory
    /// interval's draws (planar).
    pub fn new(path: &std::path::Path, p: &HoldoutPrediction, draws: Option<usize>) -> Self {
        HoldoutReport {
            draws,
            path: path.to_path_buf(),
            summary: p.summary.clone(),
        }
    }
}
