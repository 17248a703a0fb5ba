//! `geoswim empirical` on recordings of m ≠ 2 shape variables (issue 18): the smooth estimator
//! in m dimensions (the default `--method smooth`: tensor-product splines, 3·m·(segments + 3)^m
//! unknowns) with the rcond-adaptive kNN regression beside it (m + m² unknowns per component),
//! or the kNN alone (`--method knn`); the fits, the arrays and the summary are
//! [`geoswim_datadriven::empirical_nd`]'s (shared with Python). The square window is 2-D and
//! refuses, naming the dimension; `--holdout` predicts the held-out log's body velocity from the
//! smooth fit ([`predict_holdout_nd`], `holdout.npz` as in 2-D with NaN predicted poses;
//! `"holdout"` in the JSON).
//!
//! Files in DIR: `empirical.npz` with `alpha` (P × m, the n^m nodes in C order); the smooth
//! fit's `A` (n, …, n, 3, m), `A_stderr`, `gradient` (n, …, n, 3, m, m), `ccf` (n, …, n, pairs,
//! 3), `ccf_stderr`, `k` (samples within the spline's reach), `rcond` (the direction test's),
//! `supported` and `smooth_supported` (both the fit's own support, 1 or 0), `smooth_basis` (2m +
//! 1: lo₁, h₁, …, lo_m, h_m, segments), `smooth_coef` (3 × p, p = m (segments + 3)^m),
//! `smooth_cov` (3 × p × p), `smooth_residual_rms` (3); the kNN's `A_knn`, `A_knn_stderr`,
//! `ccf_knn`, `ccf_knn_stderr`, `k_knn` (0 where unsupported), `supported_knn`; with `--system`
//! `A_model`; `empirical.json` (the summary below).

use std::path::Path;

use anyhow::{Context, Result, bail};
use geoswim_core::System;
use geoswim_datadriven::empirical::{
    EmpiricalSettings, HoldoutSettings, Neighbourhood, SamplesNd, predict_holdout_nd,
};
use geoswim_datadriven::empirical_nd::fit_nd;
use geoswim_datadriven::empirical_report::HoldoutReport;
use geoswim_datadriven::trial::{Trial, TrialOptions, load_trial};
use serde_json::Value;

use crate::commands::empirical;
use crate::npz::NpzWriter;

/// Fits and writes the m-D empirical connection of `trials` (all of `m` shape variables).
pub fn write(
    trials: &[Trial],
    m: usize,
    settings: &EmpiricalSettings,
    smooth: bool,
    system: Option<&System>,
    holdout: Option<(&Path, &TrialOptions)>,
    out: &Path,
) -> Result<Value> {
    if settings.neighbourhood != Neighbourhood::AdaptiveKnn {
        bail!(
            "--method window is implemented for 2 shape variables; the recording has {m}: use \
             --method knn"
        );
    }
    if holdout.is_some() && !smooth {
        bail!(
            "--holdout in {m} shape variables predicts from the smooth estimator; drop --method \
             knn"
        );
    }
    let range: Option<Vec<(f64, f64)>> = match settings.range {
        None => None,
        Some([a, b]) if a == b => Some(vec![a; m]),
        Some(_) => bail!(
            "--range LO1,HI1,LO2,HI2 names 2 shape variables; the recording has {m}: give LO,HI \
             for every axis"
        ),
    };
    let samples = SamplesNd::from_motions(trials.iter().map(|t| &t.motion))?;
    let fit = fit_nd(&samples, settings, smooth, range.as_deref())
        .with_context(|| format!("fitting the empirical connection in {m} shape variables"))?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    let mut npz = NpzWriter::new();
    for (name, shape, data) in fit.arrays(system)? {
        npz.add(name, &shape, &data)?;
    }
    npz.write(&out.join("empirical.npz"))?;
    let mut summary = fit
        .summary(trials, settings, system)
        .with_context(|| match system {
            Some(s) => format!("comparing the empirical connection with '{}'", s.name()),
            None => "summarising the empirical connection".into(),
        })?;
    let mut files = vec!["empirical.npz".to_string(), "empirical.json".to_string()];
    if let (Some((h, options)), Some(sf)) = (holdout, &fit.smooth) {
        let (f, g) = (&sf.fit, &sf.grid);
        let trial = load_trial(h, options)
            .with_context(|| format!("loading the held-out log {}", h.display()))?;
        let p = predict_holdout_nd(f, g, &trial.motion, &HoldoutSettings::default())
            .with_context(|| format!("predicting the held-out log {}", h.display()))?;
        summary.holdout = Some(HoldoutReport::new(&trial.path, &p, None));
        empirical::write_holdout_npz(&p, &out.join("holdout.npz"))?;
        files.push("holdout.npz".into());
    }
    empirical::write_summary(summary, files, out)
}
