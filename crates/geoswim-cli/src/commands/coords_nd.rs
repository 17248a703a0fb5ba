//! Minimum-perturbation coordinates for m ≠ 2 shape variables in the CLI (issue 18): `coords`
//! on the n^m grid or a 2-D slice, and the coordinates that `simulate` and `connection`/`ccf
//! --coords optimal` use ([`geoswim_core::OptimalCoordinatesNd`]).
//!
//! The finite-element grid has [`geoswim_core::nodes_within_budget`]`(--coords-nodes, m)`
//! nodes per axis (31 stays 31 for m = 3; 13 for m = 4) over `--coords-range` (default the
//! system's range). `coords --out DIR` writes `coords.npz` with `alpha` (P × m, the points, C
//! order: the first shape variable slowest) and `beta` (n, …, n, 3) — with `--slice I,J
//! [--at-fixed aK=V,…]` (the convention of `connection --slice`) the n × n plane, `beta` (n, n,
//! 3), β interpolated there — `coords.json`, and the heat maps `beta_<x|y|theta>_<i><j>.png/svg`
//! per pair on the slice through the middle node of the other variables (or the slice's pair).

use std::path::Path;

use anyhow::{Context, Result, bail};
use geoswim_core::{OptimalCoordinatesNd, ShapeGrid, System, nodes_within_budget};
use rayon::prelude::*;
use serde_json::{Value, json};

use crate::commands::connection_nd::{Slice, pairs};
use crate::commands::{create_out_dir, write_json};
use crate::coords_args::CoordsArgs;
use crate::npz::NpzWriter;
use crate::plot;

/// The m-D optimal coordinates of `system` for `args` (nodes within the budget).
pub fn build(system: &System, args: &CoordsArgs) -> Result<OptimalCoordinatesNd> {
    let ranges = args.ranges(system)?;
    let m = system.n_shapes();
    let n = nodes_within_budget(args.coords_nodes, m);
    OptimalCoordinatesNd::within_budget(system, args.coords_nodes, &ranges).with_context(|| {
        format!(
            "computing optimal coordinates of '{}' ({n}^{m} nodes over {ranges:?})",
            system.name()
        )
    })
}

/// `{"nodes", "domain", "reference"}` of the coordinates (as the 2-D `coords` key), with
/// `nodes_requested` (`--coords-nodes`) and `capped` (true when the budget of
/// [`geoswim_core::NODE_BUDGET`] nodes lowered `nodes` below it).
pub fn coords_json(oc: &OptimalCoordinatesNd) -> Value {
    json!({"nodes": oc.nodes(), "domain": oc.domain(), "reference": oc.reference(),
           "nodes_requested": oc.requested_nodes(), "capped": oc.capped()})
}

/// `geoswim coords` for m ≠ 2 (the module docs); returns the summary (coords.json).
pub fn run(
    system: &System,
    args: &CoordsArgs,
    dir: &Path,
    slice: Option<(&str, Option<&str>)>,
) -> Result<Value> {
    let m = system.n_shapes();
    let oc = build(system, args)?;
    let n = oc.nodes();
    let ranges = oc.domain();
    let slice = match slice {
        Some((text, fixed)) => Some(Slice::parse(text, fixed, m, n, &ranges)?),
        None => None,
    };
    let grid = match &slice {
        Some(s) => s.grid(n, &ranges)?,
        None => ShapeGrid::uniform_ranges(n, &ranges)?,
    };
    let points = grid.len();
    let values: Vec<geoswim_core::Result<[f64; 3]>> = (0..points)
        .into_par_iter()
        .map(|p| oc.beta_components(&grid.point(p)))
        .collect();
    let mut beta = Vec::with_capacity(3 * points);
    for v in values {
        beta.extend(v.with_context(|| format!("β of '{}'", system.name()))?);
    }
    let (body, opt) = oc
        .mean_square_connection()
        .with_context(|| format!("the mean square connection of '{}'", system.name()))?;
    create_out_dir(dir)?;
    let dims: Vec<usize> = match &slice {
        Some(_) => vec![n, n],
        None => vec![n; m],
    };
    let beta_dims: Vec<usize> = dims.iter().copied().chain([3]).collect();
    let mut alpha = Vec::with_capacity(points * m);
    for p in 0..points {
        alpha.extend(grid.point(p));
    }
    let mut npz = NpzWriter::new();
    npz.add("alpha", &[points, m], &alpha)?;
    npz.add("beta", &beta_dims, &beta)?;
    npz.write(&dir.join("coords.npz"))?;
    let mut files = vec!["coords.npz".to_string()];

    // heat maps of β per pair on the middle slice (or the slice's own plane)
    let axes = grid.axes();
    let sizes: Vec<usize> = axes.iter().map(Vec::len).collect();
    let stride = |k: usize| -> usize { sizes[k + 1..].iter().product() };
    let mid = n / 2;
    let fixed_at: Vec<f64> = match &slice {
        Some(s) => s.fixed.clone(),
        None => axes.iter().map(|a| a[mid]).collect(),
    };
    let unit = if plot::joint_angles(system) {
        "rad"
    } else {
        "rad / body length"
    };
    for (i, j) in pairs(m) {
        if slice.as_ref().is_some_and(|s| s.pair != (i, j)) {
            continue;
        }
        let base: usize = (0..m)
            .filter(|k| *k != i && *k != j)
            .map(|k| if slice.is_some() { 0 } else { mid * stride(k) })
            .sum();
        let others: Vec<String> = (0..m)
            .filter(|k| *k != i && *k != j)
            .map(|k| format!("α{} = {:.3}", k + 1, fixed_at[k]))
            .collect();
        let (xl, yl) = (
            format!("α{} ({unit})", i + 1),
            format!("α{} ({unit})", j + 1),
        );
        for (c, (row, sym)) in [("x", "β_x"), ("y", "β_y"), ("theta", "β_θ")]
            .iter()
            .enumerate()
        {
            let values: Vec<f64> = (0..n * n)
                .map(|q| beta[3 * (base + (q / n) * stride(i) + (q % n) * stride(j)) + c])
                .collect();
            let title = format!(
                "{}: optimal-coordinate frame {sym} over (α{}, α{}) at {}",
                system.name(),
                i + 1,
                j + 1,
                others.join(", ")
            );
            let heat = plot::HeatmapField {
                x: &axes[i],
                y: &axes[j],
                values: &values,
                title: &title,
                x_label: &xl,
                y_label: &yl,
                colour_label: sym,
            };
            for ext in ["png", "svg"] {
                let f = format!("beta_{row}_{}{}.{ext}", i + 1, j + 1);
                plot::heatmap(&heat, &dir.join(&f))?;
                files.push(f);
            }
        }
    }
    let summary = json!({
        "system": system.name(),
        "shape_variables": m,
        "nodes": n,
        "nodes_requested": oc.requested_nodes(),
        "capped": oc.capped(),
        "domain": oc.domain(),
        "reference": oc.reference(),
        "convention": "g_opt = g beta(alpha); A_opt = Ad_{beta^-1} A - J_beta; xi = -A alpha_dot",
        "mean_square_connection": {
            "body": {"x": body[0], "y": body[1], "theta": body[2]},
            "optimal": {"x": opt[0], "y": opt[1], "theta": opt[2]},
            "where": "mean over the 2^m Gauss points of every cell (the minimised functional / volume)",
        },
        "arrays": {"alpha": [points, m], "beta": beta_dims},
        "indexing": "C order: the first shape variable varies slowest; alpha[k] is point k",
        "slice": match &slice {
            None => Value::Null,
            Some(s) => json!({
                "pair": [s.pair.0 + 1, s.pair.1 + 1],
                "fixed": (0..m)
                    .filter(|k| *k != s.pair.0 && *k != s.pair.1)
                    .map(|k| (format!("alpha{}", k + 1), json!(s.fixed[k])))
                    .collect::<serde_json::Map<String, Value>>(),
            }),
        },
        "optimal_note": geoswim_core::optimal_nd_note(m),
        "files": files,
    });
    write_json(&dir.join("coords.json"), &summary)?;
    Ok(summary)
}

/// Refuses `--slice` where it does not apply (m = 2, data-defined systems).
pub fn refuse_slice(slice: Option<&str>, what: &str) -> Result<()> {
    if slice.is_some() {
        bail!("--slice cuts a plane out of 3 or more shape variables; {what}");
    }
    Ok(())
}
