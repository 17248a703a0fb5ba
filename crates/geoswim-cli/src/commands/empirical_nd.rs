//! `geoswim empirical` on recordings of m ≠ 2 shape variables (issue 18): the rcond-adaptive
//! kNN regression in m dimensions ([`geoswim_datadriven::empirical::fit_empirical_nd`]; m + m²
//! unknowns per component). The smooth estimator, the square window and `--holdout` are 2-D
//! and refuse, naming the dimension.
//!
//! Files in DIR: `empirical.npz` with `alpha` (P × m, the n^m nodes in C order), `A_knn` (n, …,
//! n, 3, m), `A_knn_stderr`, `ccf_knn` (n, …, n, pairs, 3), `ccf_knn_stderr`, `k_knn` (n, …, n;
//! 0 where unsupported), `supported_knn` (n, …, n; 1 or 0), and with `--system` `A_model`;
//! `empirical.json` (the summary below).

use std::path::Path;

use anyhow::{Context, Result, bail};
use geoswim_core::System;
use geoswim_datadriven::empirical::{
    EmpiricalSettings, Neighbourhood, SamplesNd, Support, fit_empirical_nd, unknowns,
};
use geoswim_datadriven::trial::Trial;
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
    holdout: Option<&Path>,
    out: &Path,
) -> Result<Value> {
    if smooth {
        bail!(
            "the smooth estimator (the default --method) is implemented for 2 shape variables; \
             the recording has {m}: use --method knn (the rcond-adaptive kNN regression, any \
             dimension)"
        );
    }
    if settings.neighbourhood != Neighbourhood::AdaptiveKnn {
        bail!(
            "--method window is implemented for 2 shape variables; the recording has {m}: use \
             --method knn"
        );
    }
    if holdout.is_some() {
        bail!("--holdout is implemented for 2 shape variables; the recording has {m}");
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
    let comparison =
        match system {
            Some(s) => Some(fit.compare_with(s).with_context(|| {
                format!("comparing the empirical connection with '{}'", s.name())
            })?),
            None => None,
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
    let flat = |f: &dyn Fn(&geoswim_datadriven::empirical::NodeFitNd) -> Vec<f64>| -> Vec<f64> {
        fit.nodes.iter().flat_map(f).collect()
    };
    let mut npz = NpzWriter::new();
    npz.add("alpha", &[points, m], &alpha)?;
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
    let count = |s: Support| fit.nodes.iter().filter(|n| n.support == s).count();
    let summary = json!({
        "convention": "xi = -A alpha_dot",
        "units": "body lengths per second and rad/s",
        "estimator": "knn",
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
                     "min_effective": settings.min_effective, "method": "knn"},
        "cost_of_dimension": {
            "unknowns_per_component": unknowns(m),
            "note": format!("each node regresses A and its first derivatives: m + m^2 = {} unknowns per body component, so at least that many neighbours (k_min = max(--k-min, m + m^2)) spread in all {m} directions", unknowns(m)),
        },
        "supported": count(Support::Supported),
        "unsupported": {"too_few_samples": count(Support::TooFewSamples), "low_rcond": count(Support::LowRcond), "singular": count(Support::Singular)},
        "comparison": comparison,
        "arrays": arrays,
        "files": ["empirical.npz", "empirical.json"],
    });
    write_atomic(
        &out.join("empirical.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(summary)
}
