//! `geoswim sweep`: the extensibility study (thesis §3.3–3.4).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use geoswim_core::{
    OptimalCoordinates, SweepConfig, SweepElongation, SweepOptimum, SweepRow, SweepTable,
    SweepWindow, run_sweep,
};
use rayon::prelude::*;

use crate::atomic::write_atomic;
use crate::commands::{create_out_dir, write_json};
use crate::plot::{self, Curve, HeatmapField, StyledLinePlot, StyledSeries};

/// Sweep the elongation coefficient b and optimise the most efficient gait at each b.
///
/// For each curvature model (piecewise, serpenoid) and elongation kind
/// (quadratic λ = 1 + bκ², absolute λ = 1 + b|κ|), b runs from 0 to b_max; at
/// each b the gait of maximum efficiency is optimised, seeded from the previous
/// b's optimum. Each row also holds the RMS-length inextensible twin: the
/// inextensible body whose length is the RMS length of the stretching body
/// along its optimal gait. Writes sweep.csv, sweep.json and the figures (.png,
/// .svg) to --out: displacement_vs_cost (thesis fig. 3.11), efficiency_vs_b
/// and `efficiency_vs_b_<system>` (fig. 3.12, twins dashed) and
/// `ccf_<system>_<kind>_b<index>` (fig. 3.10: the CCF in optimal coordinates
/// with the optimal gait, at five evenly spaced b from the first to the last).
/// Every row records its shape window (sweep.csv: window_lo, window_hi;
/// sweep.json: "window").
#[derive(Debug, Args)]
pub struct SweepCommand {
    /// A sweep file (version = 1; keys systems, elongations, b_max.quadratic,
    /// b_max.absolute, steps, coords_nodes, direction, order, window, drag_ratio; see
    /// docs/formats/sweep-toml.md); default: the full sweep.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// Number of b values from 0 to b_max inclusive (overrides the file's).
    #[arg(long, value_name = "N")]
    steps: Option<usize>,
    /// Shape window of the optimisations (overrides the file's): `preset` (each
    /// preset's: piecewise ±5, serpenoid ±12), `thesis` (the thesis's system
    /// files: piecewise quadratic ±⌈30b + 12⌉, absolute ±⌈(6/0.318)b + 12⌉,
    /// serpenoid ±20) or `LO,HI` (one window for all, e.g. --window=-16,16).
    #[arg(long, value_name = "preset|thesis|LO,HI", allow_hyphen_values = true)]
    window: Option<String>,
    /// Directory for sweep.csv, sweep.json and the figures.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Print sweep.json on stdout too.
    #[arg(long)]
    json: bool,
}

fn table_csv(table: &SweepTable) -> Result<Vec<u8>> {
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record([
        "system",
        "elongation",
        "b",
        "displacement",
        "cost",
        "efficiency",
        "status",
        "twin_length_rms",
        "twin_displacement",
        "twin_cost",
        "twin_efficiency",
        "twin_status",
        "window_lo",
        "window_hi",
    ])?;
    for r in &table.rows {
        let (e, t) = (&r.extensible, &r.twin.optimum);
        csv.write_record([
            r.system.clone(),
            r.elongation.to_string(),
            format!("{:.17e}", r.b),
            format!("{:.17e}", e.displacement),
            format!("{:.17e}", e.cost),
            format!("{:.17e}", e.efficiency),
            e.status.name().to_string(),
            format!("{:.17e}", r.twin.length_rms),
            format!("{:.17e}", t.displacement),
            format!("{:.17e}", t.cost),
            format!("{:.17e}", t.efficiency),
            t.status.name().to_string(),
            format!("{:.17e}", r.window.0),
            format!("{:.17e}", r.window.1),
        ])?;
    }
    csv.into_inner().context("cannot finish the CSV table")
}

/// Nodes per axis of the CCF maps of the figures (exact DA_opt at each node).
const CCF_MAP_NODES: usize = 41;
/// Samples of a gait drawn over a CCF map.
const GAIT_SAMPLES: usize = 240;

/// The rows of one (system, kind) chain, b increasing.
fn chain<'a>(table: &'a SweepTable, system: &str, kind: SweepElongation) -> Vec<&'a SweepRow> {
    table
        .rows
        .iter()
        .filter(|r| r.system == system && r.elongation == kind)
        .collect()
}

/// CCF maps drawn per (system, elongation kind): thesis fig. 3.10 shows five b.
const CCF_MAPS: usize = 5;

/// Indices of the rows shown as CCF maps: [`CCF_MAPS`] evenly spaced b from the
/// first to the last, k (n − 1) / 4 for k = 0…4 (fewer when there are fewer rows).
fn map_rows(n: usize) -> Vec<usize> {
    let mut picks: Vec<usize> = (0..CCF_MAPS)
        .map(|k| k * (n - 1) / (CCF_MAPS - 1))
        .collect();
    picks.dedup();
    picks
}

fn ext(r: &SweepRow) -> &SweepOptimum {
    &r.extensible
}

fn twin(r: &SweepRow) -> &SweepOptimum {
    &r.twin.optimum
}

/// A CCF map: file stem, grid axes and values (`i * ny + j` at `(x[i], y[j])`).
type CcfMap = (String, Vec<f64>, Vec<f64>, Vec<f64>);

/// Fig. 3.10: DA_opt (the optimised direction's component) of the extensible
/// system at a few b, with its max-efficiency gait drawn over it.
fn ccf_figures(table: &SweepTable, dir: &std::path::Path) -> Result<Vec<String>> {
    let d = table.config.direction;
    let component = d.index();
    let dir_name = d.name();
    let mut jobs = Vec::new();
    for system in &table.config.systems {
        for &kind in &table.config.elongations {
            let rows = chain(table, system, kind);
            for k in map_rows(rows.len()) {
                jobs.push((system.clone(), kind, k, rows[k]));
            }
        }
    }
    let maps: Vec<Result<CcfMap>> = jobs
        .par_iter()
        .map(|(system, kind, k, row)| {
            let model = row.extensible_system()?;
            let ranges = vec![row.window; model.n_shapes()];
            let coords = OptimalCoordinates::new(&model, table.config.coords_nodes, &ranges)?;
            let axis = |(lo, hi): (f64, f64)| -> Vec<f64> {
                (0..CCF_MAP_NODES)
                    .map(|i| lo + (hi - lo) * i as f64 / (CCF_MAP_NODES - 1) as f64)
                    .collect()
            };
            let (x, y) = (axis(ranges[0]), axis(ranges[1]));
            let mut values = Vec::with_capacity(x.len() * y.len());
            for &a in &x {
                for &b in &y {
                    values.push(coords.ccf(&[a, b])?[component]);
                }
            }
            Ok((format!("ccf_{system}_{kind}_b{k:02}"), x, y, values))
        })
        .collect();
    let mut names = Vec::new();
    for ((system, kind, _, row), map) in jobs.iter().zip(maps) {
        let (name, x, y, values) =
            map.with_context(|| format!("CCF map of {system}, {kind}, b = {}", row.b))?;
        let gait = Curve {
            points: (0..GAIT_SAMPLES)
                .map(|s| {
                    let (a, _) = row.extensible.gait.sample(s as f64 / GAIT_SAMPLES as f64);
                    [a[0], a[1]]
                })
                .collect(),
            label: format!(
                "max-efficiency gait (efficiency {:.4})",
                row.extensible.efficiency.abs()
            ),
            closed: true,
        };
        let title = format!(
            "{system}, {kind} λ, b = {:.4}: DA_{dir_name} in optimal coordinates",
            row.b
        );
        let colour_label = format!("DA_{dir_name} (body lengths per unit α₁α₂ area)");
        let field = HeatmapField {
            x: &x,
            y: &y,
            values: &values,
            title: &title,
            x_label: "α₁ (rad per body length)",
            y_label: "α₂ (rad per body length)",
            colour_label: &colour_label,
        };
        for ext in ["png", "svg"] {
            plot::heatmap_with_paths(
                &field,
                std::slice::from_ref(&gait),
                &dir.join(format!("{name}.{ext}")),
            )?;
        }
        names.push(name);
    }
    Ok(names)
}

/// Figs. 3.11 and 3.12: displacement against cost of every optimum, and
/// efficiency against b (all systems; and per curvature model against b / b_max),
/// the RMS-length twins dashed in the colour of their system.
fn line_figures(table: &SweepTable, dir: &std::path::Path) -> Result<()> {
    let dir_name = table.config.direction.name();
    let mut efficiency = Vec::new();
    let mut displacement = Vec::new();
    let mut colour = 0;
    for system in &table.config.systems {
        let mut per_system = Vec::new();
        for &kind in &table.config.elongations {
            let rows = chain(table, system, kind);
            let b_max = rows.last().map_or(1.0, |r| r.b).max(f64::MIN_POSITIVE);
            let label = format!("{system}, {kind} λ");
            let twin_label = format!("{system}, {kind} λ: RMS-length twin");
            let series = |points: Vec<[f64; 2]>, label: &str, dashed: bool| StyledSeries {
                points,
                label: label.to_string(),
                colour,
                dashed,
                markers: true,
            };
            let eff = |o: fn(&SweepRow) -> &SweepOptimum, scale: f64| -> Vec<[f64; 2]> {
                rows.iter()
                    .map(|r| [r.b / scale, o(r).efficiency.abs()])
                    .collect()
            };
            efficiency.push(series(eff(ext, 1.0), &label, false));
            efficiency.push(series(eff(twin, 1.0), &twin_label, true));
            per_system.push(series(eff(ext, b_max), &label, false));
            per_system.push(series(eff(twin, b_max), &twin_label, true));
            let dc = |o: fn(&SweepRow) -> &SweepOptimum| -> Vec<[f64; 2]> {
                rows.iter()
                    .map(|r| [o(r).cost, o(r).displacement.abs()])
                    .collect()
            };
            displacement.push(series(dc(ext), &label, false));
            displacement.push(series(dc(twin), &twin_label, true));
            colour += 1;
        }
        let plot = StyledLinePlot {
            series: per_system,
            title: format!("{system}: efficiency of the optimal gait along {dir_name} vs b"),
            x_label: "b / b_max (b_max: 0.101 quadratic, 0.318 absolute: λ = 2 at |κ| = π)"
                .to_string(),
            y_label: format!("efficiency |D_{dir_name}| / C (body lengths per unit cost)"),
            y_from_zero: false,
            x_from_zero: true,
        };
        for ext in ["png", "svg"] {
            plot::styled_line_plot(&plot, &dir.join(format!("efficiency_vs_b_{system}.{ext}")))?;
        }
    }
    let efficiency = StyledLinePlot {
        series: efficiency,
        title: format!("most efficient gait along {dir_name} vs elongation coefficient b"),
        x_label: "elongation coefficient b (λ = 1 + bκ² or 1 + b|κ|)".to_string(),
        y_label: format!("efficiency |D_{dir_name}| / C (body lengths per unit cost)"),
        y_from_zero: false,
        x_from_zero: true,
    };
    let displacement = StyledLinePlot {
        series: displacement,
        title: format!("optimal gaits along {dir_name}: displacement vs cost (b increasing)"),
        x_label: "metric cost C of one cycle (√(c·L³)·rad, c = L = 1)".to_string(),
        y_label: format!("|D_{dir_name}| per cycle (body lengths, optimal coordinates)"),
        y_from_zero: true,
        x_from_zero: true,
    };
    for ext in ["png", "svg"] {
        plot::styled_line_plot(&efficiency, &dir.join(format!("efficiency_vs_b.{ext}")))?;
        plot::styled_line_plot(
            &displacement,
            &dir.join(format!("displacement_vs_cost.{ext}")),
        )?;
    }
    Ok(())
}

fn figures(table: &SweepTable, dir: &std::path::Path) -> Result<()> {
    line_figures(table, dir)?;
    ccf_figures(table, dir)?;
    Ok(())
}

impl SweepCommand {
    /// Runs the command.
    pub fn run(&self) -> Result<()> {
        let mut config = match &self.config {
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .with_context(|| format!("cannot read sweep file {}", path.display()))?;
                SweepConfig::from_toml_str(&text)
                    .with_context(|| format!("in sweep file {}", path.display()))?
            }
            None => SweepConfig::default(),
        };
        if let Some(steps) = self.steps {
            config.steps = steps;
        }
        if let Some(window) = &self.window {
            config.window = window.parse::<SweepWindow>().context("in --window")?;
        }
        config.validate().context("checking the sweep")?;
        create_out_dir(&self.out)?;
        let bar = crate::progress::bar(
            config.optimisation_count() as u64,
            "optimising gaits over b",
        );
        let tick = || bar.inc(1);
        let table = run_sweep(&config, Some(&tick)).context("running the extensibility sweep")?;
        bar.finish_and_clear();
        let value = serde_json::to_value(&table)?;
        write_atomic(&self.out.join("sweep.csv"), &table_csv(&table)?)?;
        write_json(&self.out.join("sweep.json"), &value)?;
        figures(&table, &self.out)?;
        if self.json {
            crate::print_json(&value)?;
        }
        eprintln!("wrote {}", self.out.display());
        Ok(())
    }
}
