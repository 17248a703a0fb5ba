//! `geoswim connection` (docs/interfaces.md §2).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use geoswim_core::{
    ConnectionField, FieldContents, OptimalCoordinates, OptimalCoordinatesNd, Parallelism,
    ShapeGrid, System, constraint_curvature,
};
use nalgebra::{DMatrix, Matrix3xX, Vector3};
use rayon::prelude::*;
use serde_json::{Value, json};

use crate::atomic::write_atomic;
use crate::commands::{create_out_dir, write_json};
use crate::coords_args::CoordsArgs;
use crate::npz::NpzWriter;
use crate::plot;
use crate::progress;
use crate::system_args::{SystemArgs, parse_list};

/// Coordinates in which the connection is expressed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Coords {
    /// The system's base frame.
    Body,
    /// Minimum-perturbation coordinates.
    Optimal,
}

/// Local connection A, power metric M and constraint curvature function.
///
/// Convention: xi = -A(alpha) alpha_dot; `body_velocity_jacobian` is J = -A.
#[derive(Debug, Args)]
#[command(group(
    clap::ArgGroup::new("point_or_grid")
        .args(["at", "grid"])
        .required(true)
))]
pub struct ConnectionCommand {
    #[command(flatten)]
    system: SystemArgs,
    /// Evaluate at one shape, e.g. --at 0.5,-0.3.
    #[arg(long, value_name = "A1,A2", conflicts_with = "grid")]
    at: Option<String>,
    /// Evaluate on an N×N grid (with --out DIR).
    #[arg(long, value_name = "N", value_parser = grid_size)]
    grid: Option<usize>,
    /// Grid range for every shape variable (default: the system's).
    #[arg(
        long,
        value_name = "LO,HI",
        requires = "grid",
        allow_hyphen_values = true
    )]
    range: Option<String>,
    /// body (the system's base frame) or optimal (minimum-perturbation coordinates).
    #[arg(long, value_enum, default_value_t = Coords::Body)]
    coords: Coords,
    #[command(flatten)]
    coords_grid: CoordsArgs,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Directory for connection.npz, connection.csv, plots (PNG, SVG) and system.toml.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Also draw the fields, CCFs and metric ellipses in the metric-stretched shape space
    /// (*_stretched.png/svg; docs/stretch.md) and write its node positions (stretch.csv, the
    /// `stretch` array of connection.npz).
    #[arg(long, requires = "grid")]
    stretch: bool,
    /// Arrows per axis in the quiver figures: an evenly spaced sub-grid of the nodes
    /// (ends included; every node if the grid is smaller). The data files keep every node.
    #[arg(long, value_name = "N", default_value_t = 21, value_parser = clap::value_parser!(u32).range(2..))]
    arrows: u32,
    /// Figure formats to write with --grid: png, svg, all (both) or none.
    #[arg(long, value_enum, default_value_t = PlotFormats::All)]
    plots: PlotFormats,
    /// With --grid and 3 or more shape variables: evaluate only the 2-D slice over shape
    /// variables I and J (1-based, I < J), the others held (--at-fixed).
    #[arg(long, value_name = "I,J", requires = "grid")]
    slice: Option<String>,
    /// With --slice: the held values, e.g. a2=0.3,a4=-1 (default: the full grid's middle node).
    #[arg(
        long,
        value_name = "aK=V,...",
        requires = "slice",
        allow_hyphen_values = true
    )]
    at_fixed: Option<String>,
    /// With --system empirical.npz (a data-defined system, written by `geoswim empirical`):
    /// the system (NAME|FILE.toml) whose power metric is M; default the identity. The grid's
    /// range defaults to the largest rectangle of the data's support.
    #[arg(long, value_name = "NAME|FILE.toml")]
    metric: Option<String>,
}

mod empirical;

/// Which figure files a grid command writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum PlotFormats {
    /// PNG only.
    Png,
    /// SVG only.
    Svg,
    /// PNG and SVG.
    All,
    /// No figures (data files only).
    None,
}

impl PlotFormats {
    /// The file extensions to write.
    pub fn extensions(self) -> &'static [&'static str] {
        match self {
            PlotFormats::Png => &["png"],
            PlotFormats::Svg => &["svg"],
            PlotFormats::All => &["png", "svg"],
            PlotFormats::None => &[],
        }
    }
}

/// What the grid figures show and in which formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FigureOptions {
    /// Quiver arrows per axis (a sub-grid of the nodes).
    pub arrows: usize,
    /// Formats.
    pub plots: PlotFormats,
}

impl Default for FigureOptions {
    fn default() -> Self {
        Self {
            arrows: 21,
            plots: PlotFormats::All,
        }
    }
}

/// Points per axis of the CCF heat maps' bilinear shading in PNG figures.
pub const HEAT_PNG: usize = 241;
/// The same for SVG figures (one rectangle per point, plus the labelled contour
/// levels: 170–180 kB at 39²; 43² without the levels was ~190 kB).
pub const HEAT_SVG: usize = 39;

/// At most `max` evenly spaced indices of `0..n`, both ends included
/// (index k·(n−1)/(max−1), rounded); all of them when n ≤ max.
pub fn arrow_indices(n: usize, max: usize) -> Vec<usize> {
    if n <= max || max < 2 {
        return (0..n).collect();
    }
    let mut picks: Vec<usize> = (0..max)
        .map(|k| ((k * (n - 1)) as f64 / (max - 1) as f64).round() as usize)
        .collect();
    picks.dedup();
    picks
}

/// Parses `--grid N`: an integer of at least 2 (a grid needs two nodes per axis).
pub fn grid_size(text: &str) -> std::result::Result<usize, String> {
    match text.trim().parse::<i64>() {
        Ok(n) if n >= 2 => usize::try_from(n).map_err(|e| e.to_string()),
        Ok(n) => Err(format!(
            "{n} grid nodes per axis: the grid needs at least 2 (e.g. --grid 21)"
        )),
        Err(_) => Err(format!("'{text}' is not a whole number of grid nodes")),
    }
}

/// The columns of `connection.csv` (a data-defined field adds its standard errors after them).
pub const GRID_CSV_COLUMNS: [&str; 15] = [
    "alpha1",
    "alpha2",
    "A_x1",
    "A_x2",
    "A_y1",
    "A_y2",
    "A_theta1",
    "A_theta2",
    "M11",
    "M12",
    "M21",
    "M22",
    "ccf_x",
    "ccf_y",
    "ccf_theta",
];

/// What `--grid`, `--out` and `--range` ask for.
struct GridArgs<'a> {
    n: usize,
    dir: &'a Path,
    range: Option<(f64, f64)>,
}

impl ConnectionCommand {
    /// Runs the command.
    pub fn run(&self) -> Result<()> {
        self.run_with(false)
    }

    /// Runs `geoswim ccf`: the same evaluation, reporting only the CCF at a point.
    pub fn run_ccf(&self) -> Result<()> {
        self.run_with(true)
    }

    /// A point's JSON (`--at`): printed (`--json` on stdout, else on stderr) and, with `--out`,
    /// written as `connection.json`.
    fn emit_point(&self, value: &Value) -> Result<()> {
        if self.json {
            crate::print_json(value)?;
        } else {
            eprintln!("{}", serde_json::to_string_pretty(value)?);
        }
        if let Some(dir) = &self.out {
            create_out_dir(dir)?;
            write_json(&dir.join("connection.json"), value)?;
        }
        Ok(())
    }

    /// `--grid N` (default 21), its required `--out DIR` and `--range LO,HI` if given.
    fn grid_args(&self) -> Result<GridArgs<'_>> {
        let n = self.grid.unwrap_or(21);
        let Some(dir) = &self.out else {
            bail!("--grid needs --out DIR for its files (connection.npz, CSV, plots)");
        };
        let range = match &self.range {
            Some(r) => {
                let v = parse_list(r, "--range")?;
                if v.len() != 2 {
                    bail!("--range expects LO,HI, got {} numbers", v.len());
                }
                Some((v[0], v[1]))
            }
            None => None,
        };
        Ok(GridArgs {
            n,
            dir: dir.as_path(),
            range,
        })
    }

    /// `--grid N --slice I,J [--at-fixed aK=V,…]`: the 2-D slice of an m-D grid
    /// (commands/connection_nd.rs).
    fn run_slice(
        &self,
        fields: &Fields,
        text: &str,
        n: usize,
        ranges: &[(f64, f64)],
        dir: &Path,
        figures: FigureOptions,
    ) -> Result<()> {
        use crate::commands::connection_nd::{Slice, write_grid_nd};
        if self.stretch {
            bail!("--slice and --stretch do not combine");
        }
        let system = fields.system();
        let slice = Slice::parse(text, self.at_fixed.as_deref(), system.n_shapes(), n, ranges)?;
        let summary = write_grid_nd(
            system,
            n,
            ranges,
            dir,
            figures,
            Some(&slice),
            fields.optimal_nd(),
        )?;
        if self.json {
            crate::print_json(&summary)?;
        }
        eprintln!(
            "wrote {} ({n}×{n} slice over (α{}, α{}) of {})",
            dir.display(),
            slice.pair.0 + 1,
            slice.pair.1 + 1,
            system.name()
        );
        Ok(())
    }

    /// `--arrows` and `--plots`.
    fn figure_options(&self) -> FigureOptions {
        FigureOptions {
            arrows: self.arrows as usize,
            plots: self.plots,
        }
    }

    fn run_with(&self, ccf_only: bool) -> Result<()> {
        if crate::empirical_system::is_empirical(&self.system.system) {
            if self.slice.is_some() {
                bail!("--slice applies to a model's m-D grid, not to a data-defined system");
            }
            return self.run_empirical(ccf_only);
        }
        if self.metric.is_some() {
            bail!("--metric applies to a data-defined system (--system empirical.npz) only");
        }
        let system = self.system.system()?;
        // m ≠ 2: the m-D coordinates of commands/coords_nd.rs
        let nd = self.coords == Coords::Optimal && system.n_shapes() != 2;
        let optimal_nd = match nd {
            true => Some(crate::commands::coords_nd::build(
                &system,
                &self.coords_grid,
            )?),
            false => None,
        };
        let optimal = match self.coords {
            Coords::Optimal if !nd => Some(self.coords_grid.build(&system)?),
            _ => None,
        };
        let fields = match (&optimal, &optimal_nd) {
            (Some(oc), _) => Fields::Optimal(&system, oc),
            (None, Some(oc)) => Fields::OptimalNd(&system, oc),
            (None, None) => Fields::Body(&system),
        };
        if let Some(at) = &self.at {
            let alpha = parse_list(at, "--at")?;
            let mut value = point_json(&fields, &alpha)?;
            if ccf_only {
                let keep = [
                    "system",
                    "shape",
                    "coords",
                    "base_frame",
                    "convention",
                    "ccf",
                    "ccf_pairs",
                    "optimal_coords",
                    "optimal_note",
                ];
                if let Value::Object(map) = &mut value {
                    map.retain(|k, _| keep.contains(&k.as_str()));
                }
            }
            return self.emit_point(&value);
        }
        let GridArgs { n, dir, range } = self.grid_args()?;
        let ranges = match range {
            Some(r) => vec![r; system.n_shapes()],
            None => system.default_range(),
        };
        let figures = self.figure_options();
        if let Some(text) = &self.slice {
            return self.run_slice(&fields, text, n, &ranges, dir, figures);
        }
        let summary = write_field_of_with(&fields, n, &ranges, dir, self.stretch, figures)?;
        if self.json {
            crate::print_json(&summary)?;
        }
        eprintln!(
            "wrote {} ({}×{} grid of {})",
            dir.display(),
            n,
            n,
            system.name()
        );
        Ok(())
    }
}

fn matrix_rows(m: &nalgebra::Matrix3xX<f64>) -> Value {
    json!(
        (0..3)
            .map(|r| m.row(r).iter().copied().collect::<Vec<f64>>())
            .collect::<Vec<_>>()
    )
}

/// A, M, the CCFs (one per pair) and the total length at one shape.
type PointValues = (Matrix3xX<f64>, DMatrix<f64>, Vec<Vector3<f64>>, f64);

/// Where the connection comes from: the system's base frame, or optimal coordinates.
#[derive(Clone, Copy)]
pub enum Fields<'a> {
    /// Body coordinates (the system's base frame).
    Body(&'a System),
    /// Minimum-perturbation coordinates.
    Optimal(&'a System, &'a OptimalCoordinates),
    /// Minimum-perturbation coordinates of m ≠ 2 shape variables (commands/coords_nd.rs).
    OptimalNd(&'a System, &'a OptimalCoordinatesNd),
}

impl Fields<'_> {
    fn system(&self) -> &System {
        match self {
            Fields::Body(s) => s,
            Fields::Optimal(s, _) | Fields::OptimalNd(s, _) => s,
        }
    }
    /// The m-D optimal coordinates, if these are they.
    fn optimal_nd(&self) -> Option<&OptimalCoordinatesNd> {
        match self {
            Fields::OptimalNd(_, oc) => Some(*oc),
            _ => None,
        }
    }
    fn coords_name(&self) -> &'static str {
        match self {
            Fields::Body(_) => "body",
            Fields::Optimal(..) | Fields::OptimalNd(..) => "optimal",
        }
    }
    /// A, M and the CCFs (one per pair) at α.
    fn at(&self, alpha: &[f64]) -> geoswim_core::Result<PointValues> {
        match self {
            Fields::Body(s) => {
                let p = s.evaluate(alpha)?;
                let ccf = constraint_curvature(s, alpha)?;
                Ok((p.connection, p.metric, ccf, p.total_length))
            }
            Fields::Optimal(s, oc) => {
                let a = oc.connection(alpha)?;
                let p = s.evaluate(alpha)?;
                Ok((a, p.metric, vec![oc.ccf(alpha)?], p.total_length))
            }
            Fields::OptimalNd(s, oc) => {
                let a = oc.connection(alpha)?;
                let p = s.evaluate(alpha)?;
                Ok((a, p.metric, oc.ccf(alpha)?, p.total_length))
            }
        }
    }
}

/// The JSON object of one shape (docs/interfaces.md §2).
pub fn point_json(fields: &Fields, alpha: &[f64]) -> Result<Value> {
    let system = fields.system();
    let (a, metric_m, ccf, total_length) = fields
        .at(alpha)
        .with_context(|| format!("at shape {alpha:?}"))?;
    let ccf_json = if ccf.len() == 1 {
        json!([ccf[0].x, ccf[0].y, ccf[0].z])
    } else {
        json!(ccf.iter().map(|v| vec![v.x, v.y, v.z]).collect::<Vec<_>>())
    };
    // m ≠ 2: every pair's CCF named by its (1-based) shape variables
    let ccf_pairs = (ccf.len() != 1).then(|| {
        let pairs = crate::commands::connection_nd::pairs(alpha.len());
        json!(
            pairs
                .iter()
                .zip(&ccf)
                .map(|(&(i, j), v)| json!({"pair": [i + 1, j + 1], "ccf": [v.x, v.y, v.z]}))
                .collect::<Vec<_>>()
        )
    });
    let m = metric_m.nrows();
    let metric: Vec<Vec<f64>> = (0..m)
        .map(|r| (0..m).map(|c| metric_m[(r, c)]).collect())
        .collect();
    let mut value = json!({
        "system": system.name(),
        "shape": alpha,
        "coords": fields.coords_name(),
        "base_frame": system.spec().base_frame.to_string(),
        "convention": "xi = -A alpha_dot",
        "local_connection": matrix_rows(&a),
        "body_velocity_jacobian": matrix_rows(&(-&a)),
        "metric": metric,
        "ccf": ccf_json,
        "total_length": total_length,
        // on a kink plane of the elongation law: A, M and the CCF there are the
        // symmetric values (the mean of the one-sided limits; docs/physics.md §2)
        "kink": !geoswim_core::ccf::kinks_at(alpha, &system.kink_planes()).is_empty(),
    });
    if let Some(pairs) = ccf_pairs {
        value["ccf_pairs"] = pairs;
    }
    if let Some(oc) = fields.optimal_nd() {
        value["optimal_coords"] = crate::commands::coords_nd::coords_json(oc);
        value["optimal_note"] = json!(geoswim_core::optimal_nd_note(alpha.len()));
    }
    Ok(value)
}

/// Evaluates the N×N field of the system's body connection and writes its files.
pub fn write_field(system: &System, n: usize, ranges: &[(f64, f64)], dir: &Path) -> Result<Value> {
    write_field_of(&Fields::Body(system), n, ranges, dir)
}

/// Evaluates the N×N field and writes NPZ, CSV, plots and the effective system.
pub fn write_field_of(
    fields: &Fields,
    n: usize,
    ranges: &[(f64, f64)],
    dir: &Path,
) -> Result<Value> {
    write_field_of_with(fields, n, ranges, dir, false, FigureOptions::default())
}

/// [`write_field_of`], with the stretched figures and embedding when `stretch`,
/// and the figures of `figures`.
pub fn write_field_of_with(
    fields: &Fields,
    n: usize,
    ranges: &[(f64, f64)],
    dir: &Path,
    stretch: bool,
    figures: FigureOptions,
) -> Result<Value> {
    let system = fields.system();
    let m = system.n_shapes();
    if m != 2 {
        // an m-D grid in body coordinates (issue 18; commands/connection_nd.rs)
        if stretch {
            bail!(
                "--stretch draws two shape variables; '{}' has {m}",
                system.name()
            );
        }
        return crate::commands::connection_nd::write_grid_nd(
            system,
            n,
            ranges,
            dir,
            figures,
            None,
            fields.optimal_nd(),
        );
    }
    let grid = ShapeGrid::uniform_ranges(n, ranges)?;
    create_out_dir(dir)?;
    let bar = progress::bar(grid.len() as u64, &format!("{} field", system.name()));
    let tick = || bar.inc(1);
    let field = match fields {
        Fields::Body(s) => s.field(
            &grid,
            FieldContents {
                metric: true,
                ccf: true,
            },
            Parallelism::Rayon,
            Some(&tick),
        ),
        Fields::Optimal(..) | Fields::OptimalNd(..) => {
            let values: Vec<geoswim_core::Result<_>> = (0..grid.len())
                .into_par_iter()
                .map(|p| {
                    let r = fields.at(&grid.point(p));
                    tick();
                    r
                })
                .collect();
            let mut out = ConnectionField {
                grid: grid.clone(),
                m,
                connection: vec![],
                metric: vec![],
                ccf: vec![],
            };
            let mut first_error = None;
            for v in values {
                match v {
                    Ok((a, mm, ccf, _)) => {
                        for r in 0..3 {
                            for c in 0..2 {
                                out.connection.push(a[(r, c)]);
                            }
                        }
                        for r in 0..2 {
                            for c in 0..2 {
                                out.metric.push(mm[(r, c)]);
                            }
                        }
                        out.ccf.extend([ccf[0].x, ccf[0].y, ccf[0].z]);
                    }
                    Err(e) => {
                        first_error = Some(e);
                        break;
                    }
                }
            }
            match first_error {
                Some(e) => Err(e),
                None => Ok(out),
            }
        }
    }
    .with_context(|| format!("evaluating the {}×{} grid of '{}'", n, n, system.name()))?;
    bar.finish_and_clear();

    let (ax1, ax2) = (&grid.axes()[0], &grid.axes()[1]);
    let mut alpha1 = Vec::with_capacity(n * n);
    let mut alpha2 = Vec::with_capacity(n * n);
    for a1 in ax1 {
        for a2 in ax2 {
            alpha1.push(*a1);
            alpha2.push(*a2);
        }
    }
    let mut npz = NpzWriter::new();
    npz.add("alpha1", &[n, n], &alpha1)?;
    npz.add("alpha2", &[n, n], &alpha2)?;
    npz.add("A", &[n, n, 3, 2], &field.connection)?;
    npz.add("metric", &[n, n, 2, 2], &field.metric)?;
    npz.add("ccf", &[n, n, 3], &field.ccf)?;
    let embedding = if stretch {
        let e = crate::stretch_figures::embedding(system, ranges, n)?;
        let flat: Vec<f64> = e.positions.iter().flat_map(|p| [p[0], p[1]]).collect();
        npz.add("stretch", &[n, n, 2], &flat)?;
        Some(e)
    } else {
        None
    };
    // the data files (exact CSV formatting, and the fsync of every file) are
    // written on their own thread while the figures are drawn
    let write_csv = || -> Result<()> {
        let mut csv = csv::Writer::from_writer(Vec::new());
        csv.write_record(GRID_CSV_COLUMNS)?;
        let mut bytes = csv.into_inner().context("cannot finish the CSV table")?;
        // the rows formatted in parallel blocks (exact 17-digit formatting is the
        // costly part), joined in grid order: the same bytes as one sequential writer
        let blocks: Vec<Result<Vec<u8>>> = (0..grid.len())
            .collect::<Vec<_>>()
            .par_chunks(1024)
            .map(|points| -> Result<Vec<u8>> {
                let mut csv = csv::Writer::from_writer(Vec::new());
                for &p in points {
                    let mut row = vec![alpha1[p], alpha2[p]];
                    row.extend_from_slice(&field.connection[6 * p..6 * p + 6]);
                    row.extend_from_slice(&field.metric[4 * p..4 * p + 4]);
                    row.extend_from_slice(&field.ccf[3 * p..3 * p + 3]);
                    csv.write_record(row.iter().map(|v| format!("{v:.17e}")))?;
                }
                csv.into_inner().context("cannot finish the CSV table")
            })
            .collect();
        for block in blocks {
            bytes.extend_from_slice(&block?);
        }
        write_atomic(&dir.join("connection.csv"), &bytes)
    };
    let write_data = || -> Result<()> {
        // the NPZ (its CRC and fsync) and system.toml on threads of their own beside the
        // CSV's formatting: with `--plots none` nothing else overlaps them
        std::thread::scope(|scope| -> Result<()> {
            let npz_job = scope.spawn(|| npz.write(&dir.join("connection.npz")));
            let toml_job = scope.spawn(|| {
                write_atomic(&dir.join("system.toml"), system.spec().to_toml().as_bytes())
            });
            let csv_result = write_csv();
            npz_job
                .join()
                .map_err(|_| anyhow::anyhow!("the thread writing connection.npz panicked"))??;
            toml_job
                .join()
                .map_err(|_| anyhow::anyhow!("the thread writing system.toml panicked"))??;
            csv_result
        })
    };

    let mut files = vec![
        "connection.npz".to_string(),
        "connection.csv".into(),
        "system.toml".into(),
    ];
    let rows = ["x", "y", "theta"];
    let symbols = ["x", "y", "θ"];
    let exts = figures.plots.extensions();
    // the quiver's sub-grid (the data files above keep every node)
    let (pick1, pick2) = (
        arrow_indices(ax1.len(), figures.arrows),
        arrow_indices(ax2.len(), figures.arrows),
    );
    let sub1: Vec<f64> = pick1.iter().map(|&i| ax1[i]).collect();
    let sub2: Vec<f64> = pick2.iter().map(|&j| ax2[j]).collect();
    let sub_points: Vec<usize> = pick1
        .iter()
        .flat_map(|&i| pick2.iter().map(move |&j| i * ax2.len() + j))
        .collect();
    // every figure file is independent: drawn in parallel (PNG encoding
    // dominates), listed in the fixed order below
    #[derive(Clone, Copy)]
    enum Figure {
        Quiver(usize),
        Ccf(usize),
        Metric,
    }
    let mut figure_jobs = Vec::new();
    for r in 0..3 {
        figure_jobs.extend(exts.iter().map(|ext| (Figure::Quiver(r), *ext)));
        figure_jobs.extend(exts.iter().map(|ext| (Figure::Ccf(r), *ext)));
    }
    figure_jobs.extend(exts.iter().map(|ext| (Figure::Metric, *ext)));
    let labels = plot::shape_axis_labels(system);
    let draw = |(figure, ext): (Figure, &str)| -> Result<String> {
        match figure {
            Figure::Quiver(r) => {
                let (row, sym) = (rows[r], symbols[r]);
                let u: Vec<f64> = sub_points
                    .iter()
                    .map(|&p| -field.connection[6 * p + 2 * r])
                    .collect();
                let v: Vec<f64> = sub_points
                    .iter()
                    .map(|&p| -field.connection[6 * p + 2 * r + 1])
                    .collect();
                let title = format!(
                    "{}: −A_{sym} row (ξ_{sym} = −A_{sym} · dα/dt)",
                    system.name()
                );
                let quiver = plot::QuiverField {
                    x: &sub1,
                    y: &sub2,
                    u: &u,
                    v: &v,
                    title: &title,
                    x_label: labels[0],
                    y_label: labels[1],
                    colour_label: "|A row|",
                };
                let name = format!("connection_{row}.{ext}");
                plot::quiver(&quiver, &dir.join(&name))?;
                Ok(name)
            }
            Figure::Ccf(r) => {
                let (row, sym) = (rows[r], symbols[r]);
                let values: Vec<f64> = (0..grid.len()).map(|p| field.ccf[3 * p + r]).collect();
                let title = format!("{}: constraint curvature DA_{sym}", system.name());
                // interpolated shading: bilinear on HEAT_PNG² points for PNG (smooth at
                // the figure's pixel scale), HEAT_SVG² for SVG (file size); the data
                // files keep the nodes
                let shade = if ext == "svg" { HEAT_SVG } else { HEAT_PNG };
                let (sx, sy, sv) = plot::resample::bilinear(ax1, ax2, &values, shade);
                let heat = plot::HeatmapField {
                    x: &sx,
                    y: &sy,
                    values: &sv,
                    title: &title,
                    x_label: labels[0],
                    y_label: labels[1],
                    colour_label: &format!("DA_{sym}"),
                };
                let name = format!("ccf_{row}.{ext}");
                plot::heatmap(&heat, &dir.join(&name))?;
                Ok(name)
            }
            Figure::Metric => {
                let ellipses = plot::EllipseField {
                    x: ax1,
                    y: ax2,
                    metric: &field.metric,
                    title: &format!("{}: power metric (unit-cost shape changes)", system.name()),
                    x_label: labels[0],
                    y_label: labels[1],
                };
                let name = format!("metric.{ext}");
                plot::metric_ellipses(&ellipses, &dir.join(&name))?;
                Ok(name)
            }
        }
    };
    let (data, drawn) = std::thread::scope(|scope| {
        let data = scope.spawn(write_data);
        let drawn: Vec<Result<String>> = figure_jobs.into_par_iter().map(draw).collect();
        (data.join(), drawn)
    });
    data.map_err(|_| anyhow::anyhow!("the thread writing the data files panicked"))??;
    for name in drawn {
        files.push(name?);
    }
    let mut stretch_json = Value::Null;
    if let Some(e) = &embedding {
        files.push(crate::stretch_figures::write_csv(e, dir)?);
        let grid_fields = crate::stretch_figures::GridFields {
            connection: &field.connection,
            metric: &field.metric,
            ccf: &field.ccf,
            ccf_name: "DA",
            ccf_stem: "ccf",
        };
        files.extend(crate::stretch_figures::draw_fields(
            system,
            e,
            &grid_fields,
            &[],
            dir,
        )?);
        stretch_json = crate::stretch_figures::quality_json(e);
    }
    let mut summary = json!({
        "system": system.name(),
        "coords": fields.coords_name(),
        "base_frame": system.spec().base_frame.to_string(),
        "convention": "xi = -A alpha_dot",
        "grid": {"n": n, "range": ranges.iter().map(|(a, b)| vec![*a, *b]).collect::<Vec<_>>(),
                 "indexing": "ij: A[i, j] is at (alpha1[i, j], alpha2[i, j])"},
        "arrays": {"alpha1": [n, n], "alpha2": [n, n], "A": [n, n, 3, 2], "metric": [n, n, 2, 2], "ccf": [n, n, 3]},
        "files": files,
    });
    if embedding.is_some() {
        summary["stretch"] = stretch_json;
        summary["arrays"]["stretch"] = json!([n, n, 2]);
    }
    write_json(&dir.join("connection.json"), &summary)?;
    Ok(summary)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn arrow_sub_grid_is_evenly_spaced_with_both_ends() {
        let p = arrow_indices(101, 21);
        assert_eq!(p, (0..21).map(|k| 5 * k).collect::<Vec<_>>());
        let q = arrow_indices(100, 21);
        assert_eq!((q.len(), q[0], q[20]), (21, 0, 99));
        assert!(
            q.windows(2).all(|w| (4..=5).contains(&(w[1] - w[0]))),
            "{q:?}"
        );
        assert_eq!(arrow_indices(15, 21), (0..15).collect::<Vec<_>>());
        assert_eq!(PlotFormats::None.extensions(), &[] as &[&str]);
        assert_eq!(PlotFormats::All.extensions(), &["png", "svg"]);
    }
}
