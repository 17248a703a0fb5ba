//! `geoswim sweep`: the extensibility study (thesis §3.3–3.4).

use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use geoswim_core::{SweepConfig, SweepOptimum, SweepTable, run_sweep};
use serde_json::json;

use crate::atomic::write_atomic;
use crate::plot::{self, LinePlot, Series};

/// Sweep the elongation coefficient b and optimise the most efficient gait at each b.
///
/// For each curvature model (piecewise, serpenoid) and elongation kind
/// (quadratic λ = 1 + bκ², absolute λ = 1 + b|κ|), b runs from 0 to b_max; at
/// each b the gait of maximum efficiency is optimised, seeded from the previous
/// b's optimum. Each row also holds the RMS-length inextensible twin: the
/// inextensible body whose length is the RMS length of the stretching body
/// along its optimal gait. Writes sweep.csv, sweep.json and the figures
/// efficiency_vs_b and displacement_vs_cost (.png, .svg) to --out.
#[derive(Debug, Args)]
pub struct SweepCommand {
    /// A sweep file (version = 1; keys systems, elongations, b_max.quadratic,
    /// b_max.absolute, steps, coords_nodes, direction, order); default: the full sweep.
    #[arg(long, value_name = "FILE.toml")]
    config: Option<PathBuf>,
    /// Number of b values from 0 to b_max inclusive (overrides the file's).
    #[arg(long, value_name = "N")]
    steps: Option<usize>,
    /// Directory for sweep.csv, sweep.json and the figures.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Print sweep.json on stdout too.
    #[arg(long)]
    json: bool,
}

fn optimum_json(o: &SweepOptimum) -> serde_json::Value {
    json!({
        "displacement": o.displacement,
        "cost": o.cost,
        "efficiency": o.efficiency,
        "status": o.status.name(),
        "iterations": o.iterations,
        "gait": o.gait,
    })
}

fn table_json(table: &SweepTable) -> serde_json::Value {
    let rows: Vec<serde_json::Value> = table
        .rows
        .iter()
        .map(|r| {
            json!({
                "system": r.system,
                "elongation": r.elongation,
                "b": r.b,
                "extensible": optimum_json(&r.extensible),
                "twin": {
                    "length_rms": r.twin_length,
                    "optimum": optimum_json(&r.twin),
                },
            })
        })
        .collect();
    json!({
        "config": table.config,
        "convention": "xi = -A alpha_dot",
        "rows": rows,
    })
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
    ])?;
    for r in &table.rows {
        let (e, t) = (&r.extensible, &r.twin);
        csv.write_record([
            r.system.clone(),
            r.elongation.clone(),
            format!("{:.17e}", r.b),
            format!("{:.17e}", e.displacement),
            format!("{:.17e}", e.cost),
            format!("{:.17e}", e.efficiency),
            e.status.name().to_string(),
            format!("{:.17e}", r.twin_length),
            format!("{:.17e}", t.displacement),
            format!("{:.17e}", t.cost),
            format!("{:.17e}", t.efficiency),
            t.status.name().to_string(),
        ])?;
    }
    csv.into_inner().context("cannot finish the CSV table")
}

fn figures(table: &SweepTable, dir: &std::path::Path) -> Result<()> {
    let dir_name = &table.config.direction;
    let mut efficiency = Vec::new();
    let mut displacement = Vec::new();
    for system in &table.config.systems {
        for kind in &table.config.elongations {
            let rows: Vec<_> = table
                .rows
                .iter()
                .filter(|r| &r.system == system && &r.elongation == kind)
                .collect();
            let label = format!("{system}, {kind}");
            let twin_label = format!("{system}, {kind}: RMS-length twin");
            efficiency.push(Series {
                points: rows
                    .iter()
                    .map(|r| [r.b, r.extensible.efficiency.abs()])
                    .collect(),
                label: label.clone(),
                markers: false,
            });
            efficiency.push(Series {
                points: rows
                    .iter()
                    .map(|r| [r.b, r.twin.efficiency.abs()])
                    .collect(),
                label: twin_label.clone(),
                markers: true,
            });
            displacement.push(Series {
                points: rows
                    .iter()
                    .map(|r| [r.extensible.cost, r.extensible.displacement.abs()])
                    .collect(),
                label,
                markers: false,
            });
            displacement.push(Series {
                points: rows
                    .iter()
                    .map(|r| [r.twin.cost, r.twin.displacement.abs()])
                    .collect(),
                label: twin_label,
                markers: true,
            });
        }
    }
    let efficiency = LinePlot {
        series: efficiency,
        title: format!("most efficient gait along {dir_name} vs elongation coefficient b"),
        x_label: "b".to_string(),
        y_label: format!("efficiency |D_{dir_name}| / C"),
        equal_aspect: false,
    };
    let displacement = LinePlot {
        series: displacement,
        title: format!("optimal gaits along {dir_name}: displacement vs cost (b increasing)"),
        x_label: "cost C".to_string(),
        y_label: format!("|D_{dir_name}| (optimal coordinates)"),
        equal_aspect: false,
    };
    for ext in ["png", "svg"] {
        plot::line_plot(&efficiency, &dir.join(format!("efficiency_vs_b.{ext}")))?;
        plot::line_plot(
            &displacement,
            &dir.join(format!("displacement_vs_cost.{ext}")),
        )?;
    }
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
        config.validate().context("checking the sweep")?;
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create output directory {}", self.out.display()))?;
        let bar = crate::progress::bar(
            config.optimisation_count() as u64,
            "optimising gaits over b",
        );
        let tick = || bar.inc(1);
        let table = run_sweep(&config, Some(&tick)).context("running the extensibility sweep")?;
        bar.finish_and_clear();
        let value = table_json(&table);
        write_atomic(&self.out.join("sweep.csv"), &table_csv(&table)?)?;
        write_atomic(
            &self.out.join("sweep.json"),
            serde_json::to_string_pretty(&value)?.as_bytes(),
        )?;
        figures(&table, &self.out)?;
        if self.json {
            crate::print_json(&value)?;
        }
        eprintln!("wrote {}", self.out.display());
        Ok(())
    }
}
