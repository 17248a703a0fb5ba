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
//!
//! With `--slice I,J` ([`Slice`]) only the 2-D slice is evaluated: the N × N grid over
//! (α_I, α_J) (the same nodes as the full grid's axes) with every other shape variable held at
//! `--at-fixed aK=V,…` (default: the full grid's middle node). Its arrays drop the held axes —
//! `alpha` (N² × m), `A` (N, N, 3, m), `metric` (N, N, m, m), `ccf` (N, N, P, 3), every pair's
//! CCF — and its figures are the pair (I, J)'s CCF heat maps `ccf_<row>_<I><J>`. Every value
//! equals the full grid's at the same point, bit for bit, when the held values are nodes of it.

use std::path::Path;

use anyhow::{Context, Result, bail};
use geoswim_core::{FieldContents, OptimalCoordinatesNd, Parallelism, ShapeGrid, System};
use serde_json::{Value, json};

use crate::atomic::write_atomic;
use crate::commands::connection::{FigureOptions, HEAT_PNG, HEAT_SVG};
use crate::commands::{create_out_dir, write_json};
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

/// A 2-D slice of an m-D grid: the plane of shape variables `pair` (0-based, i < j), every
/// other variable k held at `fixed[k]` (`fixed[i]`, `fixed[j]` unused).
#[derive(Debug, Clone, PartialEq)]
pub struct Slice {
    /// The plane's two shape variables, 0-based, i < j.
    pub pair: (usize, usize),
    /// The held value of every shape variable (those of the pair are ignored).
    pub fixed: Vec<f64>,
}

impl Slice {
    /// `--slice I,J` (1-based, I < J) and `--at-fixed aK=V,…` (`aK` or `alphaK`, 1-based K not in
    /// the pair; each at most once) for `m` shape variables; a variable not given is held at the
    /// middle node (index ⌊N/2⌋) of the full N-point grid over `ranges`.
    pub fn parse(
        slice: &str,
        at_fixed: Option<&str>,
        m: usize,
        n: usize,
        ranges: &[(f64, f64)],
    ) -> Result<Self> {
        if m < 3 {
            bail!(
                "--slice cuts a 2-D plane out of a grid of 3 or more shape variables; this system has {m} (its --grid is already the whole plane)"
            );
        }
        let idx: Vec<usize> = slice
            .split(',')
            .map(|t| t.trim().parse::<usize>())
            .collect::<std::result::Result<_, _>>()
            .map_err(|_| {
                anyhow::anyhow!(
                    "--slice expects I,J (two shape-variable numbers, 1-based), got '{slice}'"
                )
            })?;
        let [i, j] = idx[..] else {
            bail!("--slice expects I,J (two shape-variable numbers), got '{slice}'");
        };
        if !(1 <= i && i < j && j <= m) {
            bail!("--slice I,J needs 1 ≤ I < J ≤ {m}, got '{slice}'");
        }
        let full = ShapeGrid::uniform_ranges(n, ranges)?;
        let mut fixed: Vec<f64> = full.axes().iter().map(|a| a[n / 2]).collect();
        let mut seen = vec![false; m];
        for item in at_fixed.into_iter().flat_map(|s| s.split(',')) {
            let Some((name, value)) = item.split_once('=') else {
                bail!("--at-fixed expects aK=V items separated by commas, got '{item}'");
            };
            let name = name.trim();
            let number = name
                .strip_prefix("alpha")
                .or_else(|| name.strip_prefix('a'))
                .and_then(|k| k.parse::<usize>().ok())
                .filter(|k| (1..=m).contains(k));
            let Some(k) = number else {
                bail!("--at-fixed: '{name}' is not a shape variable a1 … a{m}");
            };
            if k == i || k == j {
                bail!("--at-fixed: a{k} is an axis of the slice --slice {i},{j}, not held");
            }
            if std::mem::replace(&mut seen[k - 1], true) {
                bail!("--at-fixed gives a{k} twice");
            }
            let v: f64 = value
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .ok_or_else(|| anyhow::anyhow!("--at-fixed: a{k} = '{value}' is not a number"))?;
            fixed[k - 1] = v;
        }
        Ok(Slice {
            pair: (i - 1, j - 1),
            fixed,
        })
    }

    /// The slice's grid: the full grid's axes i and j, a single node elsewhere
    /// ([`ShapeGrid::plane_slice`]).
    pub fn grid(&self, n: usize, ranges: &[(f64, f64)]) -> Result<ShapeGrid> {
        Ok(ShapeGrid::plane_slice(n, ranges, self.pair, &self.fixed)?)
    }
}

/// Evaluates the N^m grid of `system` (body coordinates) over `ranges` — or only its 2-D
/// `slice` — and writes its files.
pub fn write_field_nd(
    system: &System,
    n: usize,
    ranges: &[(f64, f64)],
    dir: &Path,
    figures: FigureOptions,
) -> Result<Value> {
    write_grid_nd(system, n, ranges, dir, figures, None, None)
}

/// [`write_field_nd`], or with `slice` the N × N slice of the module docs; with `optimal`, A
/// and the CCFs in those minimum-perturbation coordinates (A_opt, DA_opt = Ad_{β⁻¹} DA; M is
/// unchanged), `"coords": "optimal"` and the coordinates' `optimal_coords` {nodes, domain,
/// reference} and `optimal_note` in connection.json.
pub fn write_grid_nd(
    system: &System,
    n: usize,
    ranges: &[(f64, f64)],
    dir: &Path,
    figures: FigureOptions,
    slice: Option<&Slice>,
    optimal: Option<&OptimalCoordinatesNd>,
) -> Result<Value> {
    let m = system.n_shapes();
    let grid = match slice {
        Some(s) => s.grid(n, ranges)?,
        None => {
            let points = (0..m).try_fold(1usize, |acc, _| acc.checked_mul(n));
            if points.is_none_or(|p| p > MAX_POINTS) {
                bail!(
                    "--grid {n} on '{}' with {m} shape variables is {n}^{m} points, more than \
                     {MAX_POINTS}; use a smaller N (or --slice I,J for one plane)",
                    system.name()
                );
            }
            ShapeGrid::uniform_ranges(n, ranges)?
        }
    };
    let points = grid.len();
    create_out_dir(dir)?;
    let bar = progress::bar(points as u64, &format!("{} field ({m}-D)", system.name()));
    let tick = || bar.inc(1);
    let field = match optimal {
        None => system.field(
            &grid,
            FieldContents {
                metric: true,
                ccf: true,
            },
            Parallelism::Rayon,
            Some(&tick),
        ),
        Some(oc) => oc.field_on(&grid, Some(&tick)),
    }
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
    // the array shape: every axis of the grid, or the slice's two
    let dims: Vec<usize> = match slice {
        Some(_) => vec![n, n],
        None => vec![n; m],
    };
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
    // (or the slice's own plane and held values)
    let mid = n / 2;
    let axes = grid.axes();
    let sizes: Vec<usize> = axes.iter().map(Vec::len).collect();
    let stride = |k: usize| -> usize { sizes[k + 1..].iter().product() };
    let unit = if plot::joint_angles(system) {
        "rad"
    } else {
        "rad / body length"
    };
    let fixed_at: Vec<f64> = match slice {
        Some(s) => s.fixed.clone(),
        None => axes.iter().map(|a| a[mid]).collect(),
    };
    for (pi, &(i, j)) in pairs.iter().enumerate() {
        if slice.is_some_and(|s| s.pair != (i, j)) {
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
        for (r, (row, sym)) in [("x", "x"), ("y", "y"), ("theta", "θ")].iter().enumerate() {
            let values: Vec<f64> = (0..n * n)
                .map(|q| {
                    let p = base + (q / n) * stride(i) + (q % n) * stride(j);
                    field.ccf[nc * p + 3 * pi + r]
                })
                .collect();
            let title = format!(
                "{}: DA{}_{sym} of (α{}, α{}) at {}",
                system.name(),
                if optimal.is_some() { "_opt" } else { "" },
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
    let mut summary = json!({
        "system": system.name(),
        "coords": if optimal.is_some() { "optimal" } else { "body" },
        "base_frame": system.spec().base_frame.to_string(),
        "convention": "xi = -A alpha_dot",
        "shape_variables": m,
        "grid": {"n": n, "points": points,
                 "range": ranges.iter().map(|(a, b)| vec![*a, *b]).collect::<Vec<_>>(),
                 "indexing": "C order: the first shape variable varies slowest; alpha[k] is point k"},
        "arrays": {"alpha": [points, m], "A": with(&[3, m]), "metric": with(&[m, m]),
                   "ccf": with(&[np, 3]), "ccf_pairs": [np, 2]},
        "ccf_pairs": pairs.iter().map(|&(i, j)| [i + 1, j + 1]).collect::<Vec<_>>(),
        "slices": match slice {
            None => json!({"index": mid, "at": fixed_at}),
            Some(_) => Value::Null,
        },
        "slice": match slice {
            None => Value::Null,
            Some(s) => json!({
                "pair": [s.pair.0 + 1, s.pair.1 + 1],
                "fixed": (0..m)
                    .filter(|k| *k != s.pair.0 && *k != s.pair.1)
                    .map(|k| (format!("alpha{}", k + 1), json!(s.fixed[k])))
                    .collect::<serde_json::Map<String, Value>>(),
            }),
        },
        "files": files,
    });
    if let Some(oc) = optimal {
        summary["optimal_coords"] = crate::commands::coords_nd::coords_json(oc);
        summary["optimal_note"] = json!(geoswim_core::optimal_nd_note(m));
    }
    write_json(&dir.join("connection.json"), &summary)?;
    Ok(summary)
}
