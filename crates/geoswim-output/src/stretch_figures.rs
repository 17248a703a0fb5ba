//! `--stretch`: the figures of a field in the metric-stretched shape space
//! ([`geoswim_core::stretch`], docs/stretch.md) and the files of the embedding.

use std::path::Path;

use anyhow::{Context, Result, bail};
use geoswim_core::{StretchEmbedding, StretchSettings, System, stretch_system};
use serde_json::{Value, json};

use crate::atomic::write_atomic;
use crate::plot::{self, Curve, StretchedFigure};

/// The embedding of `system`'s shape window `ranges` on an `nodes` × `nodes` grid.
pub fn embedding(system: &System, ranges: &[(f64, f64)], nodes: usize) -> Result<StretchEmbedding> {
    if ranges.len() != 2 {
        bail!(
            "--stretch draws two shape variables; '{}' has {}",
            system.name(),
            ranges.len()
        );
    }
    if nodes < 3 {
        bail!("--stretch needs a grid of at least 3 nodes per axis (got {nodes})");
    }
    let settings = StretchSettings {
        nodes,
        ..Default::default()
    };
    stretch_system(system, [ranges[0], ranges[1]], &settings)
        .with_context(|| format!("computing the stretched shape space of '{}'", system.name()))
}

/// The isometry numbers of `e` (docs/stretch.md) as JSON.
pub fn quality_json(e: &StretchEmbedding) -> Value {
    let q = e.quality;
    json!({
        "nodes": e.nodes(),
        "range": e.ranges().iter().map(|(a, b)| vec![*a, *b]).collect::<Vec<_>>(),
        "edges": q.edges,
        "edge_error_median": q.edge_error_median,
        "edge_error_max": q.edge_error_max,
        "anisotropy_median": q.anisotropy_median,
        "anisotropy_max": q.anisotropy_max,
        "stretch_min": q.stretch_min,
        "stretch_max": q.stretch_max,
        "stress": q.stress,
        "iterations": q.iterations,
        "file": "stretch.csv",
    })
}

/// Writes `stretch.csv` (columns i, j, alpha1, alpha2, s1, s2: node (i, j) at shape
/// (alpha1, alpha2) has stretched position (s1, s2)).
pub fn write_csv(e: &StretchEmbedding, dir: &Path) -> Result<String> {
    let [n1, n2] = e.nodes();
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(["i", "j", "alpha1", "alpha2", "s1", "s2"])?;
    for i in 0..n1 {
        for j in 0..n2 {
            let a = e.node_shape(i, j);
            let p = e.positions[i * n2 + j];
            csv.write_record([
                i.to_string(),
                j.to_string(),
                format!("{:.17e}", a[0]),
                format!("{:.17e}", a[1]),
                format!("{:.17e}", p[0]),
                format!("{:.17e}", p[1]),
            ])?;
        }
    }
    let bytes = csv
        .into_inner()
        .context("cannot finish the stretch table")?;
    write_atomic(&dir.join("stretch.csv"), &bytes)?;
    Ok("stretch.csv".into())
}

/// Per cell of `e`'s grid, the mean of the four corner values of a node field (`values`,
/// row-major like the grid) divided by det ∂Φ at the cell centre: the density per unit
/// stretched area (so that ∬ DA dα₁dα₂ over a region is ∬ of this over its image).
pub fn cell_density(e: &StretchEmbedding, values: &[f64]) -> Vec<f64> {
    let [n1, n2] = e.nodes();
    let mut out = Vec::with_capacity((n1 - 1) * (n2 - 1));
    for i in 0..n1 - 1 {
        for j in 0..n2 - 1 {
            let v = 0.25
                * (values[i * n2 + j]
                    + values[(i + 1) * n2 + j]
                    + values[i * n2 + j + 1]
                    + values[(i + 1) * n2 + j + 1]);
            let (a, b) = (e.node_shape(i, j), e.node_shape(i + 1, j + 1));
            let jac = e.jacobian([0.5 * (a[0] + b[0]), 0.5 * (a[1] + b[1])]);
            let det = jac[0][0] * jac[1][1] - jac[0][1] * jac[1][0];
            out.push(if det.abs() > 0.0 { v / det } else { f64::NAN });
        }
    }
    out
}

/// The fields of one grid (the embedding's), for [`draw_fields`].
pub struct GridFields<'a> {
    /// −A rows' source: A at the nodes, 6 values per node (rows x, y, θ; columns α₁, α₂);
    /// empty to draw no connection figures.
    pub connection: &'a [f64],
    /// M at the nodes, 4 values per node; empty to draw no ellipse figure.
    pub metric: &'a [f64],
    /// CCF at the nodes, 3 values per node (x, y, θ).
    pub ccf: &'a [f64],
    /// What the CCF is (e.g. "DA" or "DA_opt").
    pub ccf_name: &'a str,
    /// File name stem of the CCF figures (e.g. "ccf" or "ccf_optimal").
    pub ccf_stem: &'a str,
}

/// Draws the stretched figures (PNG and SVG) into `dir`: `connection_{x,y,theta}_stretched`
/// (the −A rows as 1-forms in stretched coordinates, ∂Φ⁻ᵀ(−A row)ᵀ), `{ccf_stem}_{x,y,theta}_stretched` (the CCF per unit
/// stretched area, with `curves`) and `metric_stretched` (the mapped unit-cost ellipses, with
/// `curves`). Returns the file names.
pub fn draw_fields(
    system: &System,
    e: &StretchEmbedding,
    f: &GridFields,
    curves: &[Curve],
    dir: &Path,
) -> Result<Vec<String>> {
    let [n1, n2] = e.nodes();
    let nn = n1 * n2;
    let name = system.name();
    let mut files = Vec::new();
    let rows = [("x", "x"), ("y", "y"), ("theta", "θ")];
    if f.connection.len() == 6 * nn {
        for (r, (row, sym)) in rows.iter().enumerate() {
            let arrows: Vec<([f64; 2], [f64; 2])> = (0..nn)
                .map(|p| {
                    (
                        e.node_shape(p / n2, p % n2),
                        [
                            -f.connection[6 * p + 2 * r],
                            -f.connection[6 * p + 2 * r + 1],
                        ],
                    )
                })
                .collect();
            let title = format!("{name}: −A_{sym} row, stretched shape space");
            let fig = StretchedFigure {
                embedding: e,
                title: &title,
                cells: None,
                arrows: Some((&arrows, "|∂Φ⁻ᵀ (−A row)|")),
                ellipses: &[],
                curves: &[],
                bodies: &[],
            };
            for ext in ["png", "svg"] {
                let file = format!("connection_{row}_stretched.{ext}");
                plot::stretched(&fig, &dir.join(&file))?;
                files.push(file);
            }
        }
    }
    if f.ccf.len() == 3 * nn {
        for (r, (row, sym)) in rows.iter().enumerate() {
            let values: Vec<f64> = (0..nn).map(|p| f.ccf[3 * p + r]).collect();
            let cells = cell_density(e, &values);
            let title = format!("{name}: {}_{sym} per stretched area", f.ccf_name);
            let label = format!("{}_{sym} / det ∂Φ", f.ccf_name);
            let fig = StretchedFigure {
                embedding: e,
                title: &title,
                cells: Some((&cells, &label)),
                arrows: None,
                ellipses: &[],
                curves,
                bodies: &[],
            };
            for ext in ["png", "svg"] {
                let file = format!("{}_{row}_stretched.{ext}", f.ccf_stem);
                plot::stretched(&fig, &dir.join(&file))?;
                files.push(file);
            }
        }
    }
    if f.metric.len() == 4 * nn {
        let step = |n: usize| (n - 1).div_ceil(8).max(1);
        let (s1, s2) = (step(n1), step(n2));
        let ellipses: Vec<([f64; 2], [f64; 4])> = (0..n1)
            .filter(|i| i % s1 == 0)
            .flat_map(|i| (0..n2).filter(move |j| j % s2 == 0).map(move |j| (i, j)))
            .map(|(i, j)| {
                let p = i * n2 + j;
                (
                    e.node_shape(i, j),
                    [
                        f.metric[4 * p],
                        f.metric[4 * p + 1],
                        f.metric[4 * p + 2],
                        f.metric[4 * p + 3],
                    ],
                )
            })
            .collect();
        let q = e.quality;
        let title = format!(
            "{name}: power metric, stretched (anisotropy median {:.3}, max {:.3})",
            q.anisotropy_median, q.anisotropy_max
        );
        let fig = StretchedFigure {
            embedding: e,
            title: &title,
            cells: None,
            arrows: None,
            ellipses: &ellipses,
            curves,
            bodies: &[],
        };
        for ext in ["png", "svg"] {
            let file = format!("metric_stretched.{ext}");
            plot::stretched(&fig, &dir.join(&file))?;
            files.push(file);
        }
    }
    Ok(files)
}
