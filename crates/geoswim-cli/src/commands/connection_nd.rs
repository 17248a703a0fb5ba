//! `geoswim connection --grid N` for a shape space of m ≠ 2 dimensions (issue 18): the
//! m-dimensional tensor grid N^m of A, M and the CCF of every pair, and 2-D slice figures.
//!
//! Files in DIR: `connection.npz` with `alpha` (N^m × m, the grid points, C order: the first
//! shape variable varies slowest), `A` (N, …, N, 3, m), `metric` (N, …, N, m, m), `ccf`
//! (N, …, N, P, 3) with P = m(m−1)/2 pairs (i, j), i < j, in lexicographic order, and
//! `ccf_pairs` (P × 2, 1-based); `connection.csv` (one row per point: `alpha1 … alpham`, `A_x1
//! … A_thetam`, `M11 … Mmm`, then `ccf_x_12, ccf_y_12, ccf_theta_12, …`); `connection.json`;
//! `system.toml`; and per pair (i, j) the heat maps `ccf_<row>_<i><j>.png/svg` of its CCF on
//! the slice through the grid's middle node (index ⌊N/2⌋) of every other shape variable.

use std::path::Path;

use anyhow::{Context, Result, bail};
use geoswim_core::{FieldContents, Parallelism, ShapeGrid, System};
use serde_json::{Value, json};

use crate::atomic::write_atomic;
use crate::commands::connection::{FigureOptions, HEAT_PNG, HEAT_SVG};
use crate::npz::NpzWriter;
use crate::plot;
use crate::progress;

/// Largest number of grid points of an m-D grid.
pub const MAX_POINTS: usize = 4_000_000;

/// The pairs (i, j), i < j, of `m` shape variables, 0-based, in the CCF's order.
pub fn pairs(m: usize) -> Vec<(usize, usize)> {
    (0..m)
        .flat_map(|i| (i + 1..m).map(move |j| (i, j)))
        .collect()
}

/// Evaluates the N^m grid of `system` (body coordinates) over `ranges` and writes its files.
pub fn write_field_nd(
    system: &System,
    n: usize,
    ranges: &[(f64, f64)],
    dir: &Path,
    figures: FigureOptions,
) -> Result<Value> {
    let m = system.n_shapes();
    let points = (0..m).try_fold(1usize, |acc, _| acc.checked_mul(n));
    let Some(points) = points.filter(|p| *p <= MAX_POINTS) else {
        bail!(
            "--grid {n} on '{}' with {m} shape variables is {n}^{m} points, more than \
             {MAX_POINTS}; use a smaller N",
            system.name()
        );
    };
    let grid = ShapeGrid::uniform_ranges(n, ranges)?;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    let bar = progress::bar(points as u64, &format!("{} field ({m}-D)", system.name()));
    let tick = || bar.inc(1);
    let field = system
        .field(
            &grid,
            FieldContents {
                metric: true,
                ccf: true,
            },
            Parallelism::Rayon,
            Some(&tick),
        )
        .with_context(|| {
            format!(
                "evaluating the {n}^{m} grid of '{}' ({points} points)",
                system.name()
            )
        })?;
    bar.finish_and_clear();
    let pairs = pairs(m);
    let np = pairs.len();
    let mut alpha = Vec::with_capacity(points * m);
    for p in 0..points {
        alpha.extend(grid.point(p));
    }
    let dims = vec![n; m];
    let with = |tail: &[usize]| -> Vec<usize> { dims.iter().chain(tail).copied().collect() };
    let mut npz = NpzWriter::new();
    npz.add("alpha", &[points, m], &alpha)?;
    npz.add("A", &with(&[3, m]), &field.connection)?;
    npz.add("metric", &with(&[m, m]), &field.metric)?;
    npz.add("ccf", &with(&[np, 3]), &field.ccf)?;
    let pair_numbers: Vec<f64> = pairs
        .iter()
        .flat_map(|&(i, j)| [(i + 1) as f64, (j + 1) as f64])
        .collect();
    npz.add("ccf_pairs", &[np, 2], &pair_numbers)?;
    npz.write(&dir.join("connection.npz"))?;

    let mut header: Vec<String> = (1..=m).map(|i| format!("alpha{i}")).collect();
    for row in ["x", "y", "theta"] {
        header.extend((1..=m).map(|c| format!("A_{row}{c}")));
    }
    for r in 1..=m {
        header.extend((1..=m).map(|c| format!("M{r}{c}")));
    }
    for &(i, j) in &pairs {
        for row in ["x", "y", "theta"] {
            header.push(format!("ccf_{row}_{}{}", i + 1, j + 1));
        }
    }
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(&header)?;
    let (na, nm, nc) = (3 * m, m * m, 3 * np);
    for p in 0..points {
        let row = alpha[m * p..m * (p + 1)]
            .iter()
            .chain(&field.connection[na * p..na * (p + 1)])
            .chain(&field.metric[nm * p..nm * (p + 1)])
            .chain(&field.ccf[nc * p..nc * (p + 1)]);
        csv.write_record(row.map(|v| format!("{v:.17e}")))?;
    }
    write_atomic(
        &dir.join("connection.csv"),
        &csv.into_inner().context("cannot finish the CSV table")?,
    )?;
    write_atomic(&dir.join("system.toml"), system.spec().to_toml().as_bytes())?;
    let mut files = vec![
        "connection.npz".to_string(),
        "connection.csv".into(),
        "system.toml".into(),
    ];

    // slice figures: the CCF of pair (i, j) over (αᵢ, αⱼ), the others at their middle node
    let mid = n / 2;
    let axes = grid.axes();
    let stride = |k: usize| -> usize { n.pow((m - 1 - k) as u32) };
    let unit = if plot::joint_angles(system) {
        "rad"
    } else {
        "rad / body length"
    };
    let fixed_at: Vec<f64> = axes.iter().map(|a| a[mid]).collect();
    for (pi, &(i, j)) in pairs.iter().enumerate() {
        let base: usize = (0..m)
            .filter(|k| *k != i && *k != j)
            .map(|k| mid * stride(k))
            .sum();
        let others: Vec<String> = (0..m)
            .filter(|k| *k != i && *k != j)
            .map(|k| format!("α{} = {:.3}", k + 1, fixed_at[k]))
            .collect();
        let (xl, yl) = (
            format!("α{} ({unit})", i + 1),
            format!("α{} ({unit})", j + 1),
        );
        for (r, (row, sym)) in [("x", "x"), ("y", "y"), ("theta", "θ")].iter().enumerate() {
            let values: Vec<f64> = (0..n * n)
                .map(|q| {
                    let p = base + (q / n) * stride(i) + (q % n) * stride(j);
                    field.ccf[nc * p + 3 * pi + r]
                })
                .collect();
            let title = format!(
                "{}: DA_{sym} of (α{}, α{}) at {}",
                system.name(),
                i + 1,
                j + 1,
                others.join(", ")
            );
            for ext in figures.plots.extensions() {
                let shade = if *ext == "svg" { HEAT_SVG } else { HEAT_PNG };
                let (sx, sy, sv) = plot::resample::bilinear(&axes[i], &axes[j], &values, shade);
                let heat = plot::HeatmapField {
                    x: &sx,
                    y: &sy,
                    values: &sv,
                    title: &title,
                    x_label: &xl,
                    y_label: &yl,
                    colour_label: &format!("DA_{sym}"),
                };
                let name = format!("ccf_{row}_{}{}.{ext}", i + 1, j + 1);
                plot::heatmap(&heat, &dir.join(&name))?;
                files.push(name);
            }
        }
    }
    let summary = json!({
        "system": system.name(),
        "coords": "body",
        "base_frame": system.spec().base_frame.to_string(),
        "convention": "xi = -A alpha_dot",
        "shape_variables": m,
        "grid": {"n": n, "points": points,
                 "range": ranges.iter().map(|(a, b)| vec![*a, *b]).collect::<Vec<_>>(),
                 "indexing": "C order: the first shape variable varies slowest; alpha[k] is point k"},
        "arrays": {"alpha": [points, m], "A": with(&[3, m]), "metric": with(&[m, m]),
                   "ccf": with(&[np, 3]), "ccf_pairs": [np, 2]},
        "ccf_pairs": pairs.iter().map(|&(i, j)| [i + 1, j + 1]).collect::<Vec<_>>(),
        "slices": {"index": mid, "at": fixed_at},
        "files": files,
    });
    write_atomic(
        &dir.join("connection.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(summary)
}
