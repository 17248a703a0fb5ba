//! `geoswim empirical` on recordings of m ≠ 2 shape variables (issue 18): the smooth estimator
//! in m dimensions (the default `--method smooth`, [`fit_smooth_nd`]: tensor-product splines,
//! 3·m·(segments + 3)^m unknowns, segments [`default_segments`]) with the rcond-adaptive kNN
//! regression beside it ([`fit_empirical_nd`]; m + m² unknowns per component), or the kNN alone
//! (`--method knn`). The square window is 2-D and refuses, naming the dimension; `--holdout`
//! predicts the held-out log's body velocity from the smooth fit ([`predict_holdout_nd`],
//! `holdout.npz` as in 2-D with NaN predicted poses; `"holdout"` in the JSON).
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
    EmpiricalConnectionNd, EmpiricalSettings, HoldoutSettings, MAX_UNKNOWNS, Neighbourhood,
    NodeFitNd, SamplesNd, SmoothConnectionNd, SmoothSettings, Support, default_segments,
    fit_empirical_nd, fit_smooth_nd, predict_holdout_nd, smooth_unknowns, unknowns,
};
use geoswim_datadriven::trial::{Trial, TrialOptions, load_trial};
use serde_json::{Value, json};

use crate::atomic::write_atomic;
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
    let fit = fit_empirical_nd(&samples, settings, range.as_deref())
        .with_context(|| format!("fitting the empirical connection in {m} shape variables"))?;
    let smooth_fit = if smooth {
        let s = SmoothSettings {
            segments: default_segments(m),
            ..Default::default()
        };
        let f = fit_smooth_nd(&samples, &s, None).with_context(|| {
            format!("fitting the smooth empirical connection in {m} shape variables")
        })?;
        let g = f.to_grid(&samples, settings, range.as_deref())?;
        Some((f, g))
    } else {
        None
    };
    let compare = |f: &EmpiricalConnectionNd| -> Result<Option<Value>> {
        match system {
            Some(s) => Ok(Some(serde_json::to_value(
                f.compare_with(s).with_context(|| {
                    format!("comparing the empirical connection with '{}'", s.name())
                })?,
            )?)),
            None => Ok(None),
        }
    };
    let comparison_knn = compare(&fit)?;
    let comparison = match &smooth_fit {
        Some((_, g)) => compare(g)?,
        None => comparison_knn.clone(),
    };
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    let n = settings.grid;
    let points = fit.nodes.len();
    let pairs = m * m.saturating_sub(1) / 2;
    let dims = vec![n; m];
    let with = |tail: &[usize]| -> Vec<usize> { dims.iter().chain(tail).copied().collect() };
    let mut alpha = Vec::with_capacity(points * m);
    for q in 0..points {
        alpha.extend(fit.point(q));
    }
    let flat =
        |f: &dyn Fn(&NodeFitNd) -> Vec<f64>| -> Vec<f64> { fit.nodes.iter().flat_map(f).collect() };
    let mut npz = NpzWriter::new();
    npz.add("alpha", &[points, m], &alpha)?;
    let mut smooth_arrays = serde_json::Map::new();
    if let Some((f, g)) = &smooth_fit {
        for (name, shape, data) in smooth_npz(f, g, &dims) {
            npz.add(name, &shape, &data)?;
            smooth_arrays.insert(name.to_string(), json!(shape));
        }
    }
    npz.add("A_knn", &with(&[3, m]), &flat(&|f| f.a.clone()))?;
    npz.add("A_knn_stderr", &with(&[3, m]), &flat(&|f| f.stderr.clone()))?;
    let ccf = flat(&|f| f.ccf.iter().flatten().copied().collect());
    npz.add("ccf_knn", &with(&[pairs, 3]), &ccf)?;
    let ccf_se = flat(&|f| f.ccf_stderr.iter().flatten().copied().collect());
    npz.add("ccf_knn_stderr", &with(&[pairs, 3]), &ccf_se)?;
    let supported = |f: &geoswim_datadriven::empirical::NodeFitNd| f.support == Support::Supported;
    npz.add(
        "k_knn",
        &dims,
        &flat(&|f| vec![if supported(f) { f.k as f64 } else { 0.0 }]),
    )?;
    npz.add(
        "supported_knn",
        &dims,
        &flat(&|f| vec![f64::from(u8::from(supported(f)))]),
    )?;
    let mut arrays = json!({"alpha": [points, m], "A_knn": with(&[3, m]),
        "A_knn_stderr": with(&[3, m]), "ccf_knn": with(&[pairs, 3]),
        "ccf_knn_stderr": with(&[pairs, 3]), "k_knn": dims, "supported_knn": dims});
    for (k, v) in smooth_arrays {
        arrays[k] = v;
    }
    if let Some(s) = system {
        let mut model = Vec::with_capacity(points * 3 * m);
        for q in 0..points {
            let p = fit.point(q);
            let a = s
                .connection(&p)
                .with_context(|| format!("the model's A at node {p:?}"))?;
            for r in 0..3 {
                model.extend((0..m).map(|c| a[(r, c)]));
            }
        }
        npz.add("A_model", &with(&[3, m]), &model)?;
        arrays["A_model"] = json!(with(&[3, m]));
    }
    npz.write(&out.join("empirical.npz"))?;
    let primary = smooth_fit.as_ref().map_or(&fit, |(_, g)| g);
    let count = |s: Support| primary.nodes.iter().filter(|n| n.support == s).count();
    let mut summary = json!({
        "convention": "xi = -A alpha_dot",
        "units": "body lengths per second and rad/s",
        "estimator": if smooth { "smooth" } else { "knn" },
        "shape_variables": m,
        "logs": trials.iter().map(|t| json!({
            "path": t.path, "frames": t.motion.len(), "usable_frames": t.motion.n_usable(),
        })).collect::<Vec<_>>(),
        "samples": fit.n_samples,
        "grid": {"nodes": n, "points": points,
                 "range": fit.axes.iter().map(|a| [a[0], a[a.len() - 1]]).collect::<Vec<_>>(),
                 "indexing": "C order: the first shape variable varies slowest; alpha[k] is node k"},
        "settings": {"rcond": settings.rcond, "k_min": fit.k_min, "k_max": settings.k_max,
                     "max_radius": settings.max_radius, "max_condition": settings.max_condition,
                     "min_effective": settings.min_effective,
                     "method": if smooth { "smooth" } else { "knn" }},
        "cost_of_dimension": {
            "unknowns_per_component": unknowns(m),
            "note": format!("each kNN node regresses A and its first derivatives: m + m^2 = {} unknowns per body component, so at least that many neighbours (k_min = max(--k-min, m + m^2)) spread in all {m} directions", unknowns(m)),
        },
        "supported": count(Support::Supported),
        "unsupported": {"too_few_samples": count(Support::TooFewSamples), "low_rcond": count(Support::LowRcond), "singular": count(Support::Singular), "imprecise": count(Support::Imprecise)},
        "comparison": comparison,
        "arrays": arrays,
    });
    if let Some((f, _)) = &smooth_fit {
        let segments = f.segments();
        let total = smooth_unknowns(m, segments).unwrap_or(usize::MAX);
        summary["cost_of_dimension"]["smooth_unknowns"] = json!(total);
        summary["cost_of_dimension"]["smooth_max_unknowns"] = json!(MAX_UNKNOWNS);
        summary["cost_of_dimension"]["smooth_note"] = json!(format!(
            "the smooth fit has 3·m·(segments + 3)^m = 3·{m}·{}^{m} = {total} unknowns ({segments} \
             segments per axis, the finest within the default budget); dense normal matrices of \
             (m (segments + 3)^m)² entries; more than {MAX_UNKNOWNS} are refused",
            segments + 3
        ));
        summary["smooth"] = json!({
            "segments": segments, "folds": f.settings.folds,
            "block_frames": f.settings.block_frames, "blocks": f.n_blocks,
            "lambda": f.lambda, "cv_mse": f.cv_mse, "residual_rms": f.residual_rms,
            "variance_inflation": f.inflation, "domain": f.domain.as_str(),
            "windows": f.n_windows, "window_s": f.settings.window_s,
            "fit_residual_rms": f.fit_residual_rms, "supported": count(Support::Supported),
            "chord_scale": f.chord_scale,
        });
        summary["knn"] = json!({"supported": fit.n_supported(),
            "min_effective": settings.min_effective, "comparison": comparison_knn});
    }
    let mut files = vec!["empirical.npz".to_string(), "empirical.json".to_string()];
    if let (Some((h, options)), Some((f, g))) = (holdout, &smooth_fit) {
        let trial = load_trial(h, options)
            .with_context(|| format!("loading the held-out log {}", h.display()))?;
        let p = predict_holdout_nd(f, g, &trial.motion, &HoldoutSettings::default())
            .with_context(|| format!("predicting the held-out log {}", h.display()))?;
        let mut value = serde_json::to_value(&p.summary)?;
        value["path"] = json!(trial.path);
        summary["holdout"] = value;
        crate::commands::empirical::write_holdout_npz(&p, &out.join("holdout.npz"))?;
        files.push("holdout.npz".into());
    }
    summary["files"] = json!(files);
    write_atomic(
        &out.join("empirical.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(summary)
}

/// The smooth fit's arrays of `empirical.npz` (module documentation): (name, shape, data).
fn smooth_npz(
    f: &SmoothConnectionNd,
    g: &EmpiricalConnectionNd,
    dims: &[usize],
) -> Vec<(&'static str, Vec<usize>, Vec<f64>)> {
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
