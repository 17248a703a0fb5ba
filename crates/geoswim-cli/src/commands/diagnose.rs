//! `geoswim diagnose` (INTERFACES.md §7): where the sim-to-real gap lies, which effect causes it.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use geoswim_core::SystemSpec;
use geoswim_datadriven::diagnose::{DiagnoseSettings, diagnose_with_progress};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::trial::{Trial, TrialOptions, load_trial};
use serde_json::Value;

use crate::atomic::write_atomic;
use crate::plot;
use crate::system_args::SystemArgs;

/// Diagnose the gap between a nominal model and what the robot did.
///
/// The system given is the nominal model; the logs are the robot's trials (one gait each;
/// each is held out in turn). Prints the JSON of INTERFACES.md §7; DIR gets diagnosis.json,
/// report.html (self-contained) and the figures as PNG and SVG.
#[derive(Debug, Args)]
pub struct DiagnoseCommand {
    #[command(flatten)]
    system: SystemArgs,
    /// The logs (geoswim MCAP, or any format `geoswim convert` reads).
    #[arg(long = "data", value_name = "LOG.mcap", required = true, num_args = 1..)]
    data: Vec<PathBuf>,
    /// Rig file overriding the logs' `geoswim.rig` records.
    #[arg(long, value_name = "FILE.toml")]
    rig: Option<PathBuf>,
    /// Bootstrap replicates of the noise floor.
    #[arg(long, default_value_t = 2)]
    bootstrap: usize,
    /// Largest number of effects combined (1 or 2).
    #[arg(long, default_value_t = 2)]
    max_effects: usize,
    /// Seed of the bootstrap.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Print the diagnosis as JSON on stdout.
    #[arg(long)]
    json: bool,
}

impl DiagnoseCommand {
    /// Runs the command.
    pub fn run(&self) -> Result<()> {
        let spec = self.system.spec()?;
        let rig = match &self.rig {
            Some(p) => Some(Rig::from_toml_file(p)?),
            None => None,
        };
        let settings = DiagnoseSettings {
            bootstrap: self.bootstrap,
            max_effects: self.max_effects,
            seed: self.seed,
            ..Default::default()
        };
        let report = diagnose_to_dir(&spec, &self.data, rig, &settings, &self.out)?;
        if self.json {
            crate::print_json(&report)?;
        } else {
            eprintln!(
                "verdict: {} (confidence {:.2}); gap shrinks by {:.0} % on held-out gaits; wrote {}",
                report["effect"].as_str().unwrap_or("?"),
                report["confidence"].as_f64().unwrap_or(f64::NAN),
                100.0 * report["gap"]["shrink"].as_f64().unwrap_or(0.0),
                self.out.join("report.html").display()
            );
        }
        Ok(())
    }
}

/// Diagnoses the logs `data` against the nominal model `spec` with `settings` and writes
/// `diagnosis.json`, `report.html` and its figures into `out`; `rig` overrides the logs' rig
/// records. Returns the report (INTERFACES.md §7).
pub fn diagnose_to_dir(
    spec: &SystemSpec,
    data: &[PathBuf],
    rig: Option<Rig>,
    settings: &DiagnoseSettings,
    out: &Path,
) -> Result<Value> {
    let system = geoswim_core::System::new(spec.clone())?;
    let mut options = TrialOptions {
        rig,
        ..Default::default()
    };
    options.motion.base_frame = spec.base_frame;
    let trials: Vec<Trial> = data
        .iter()
        .map(|p| load_trial(p, &options).with_context(|| format!("loading {}", p.display())))
        .collect::<Result<_>>()?;
    let bar = crate::progress::bar(9, "diagnosing");
    let progress = |step: &str| {
        bar.set_message(format!("diagnosing: {step}"));
        bar.inc(1);
    };
    let diagnosis = diagnose_with_progress(spec, &trials, settings, &progress)
        .with_context(|| format!("diagnosing against '{}'", system.name()))?;
    bar.finish_and_clear();
    let report = diagnosis.report;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    write_atomic(
        &out.join("diagnosis.json"),
        serde_json::to_string_pretty(&report)?.as_bytes(),
    )?;
    let figures = draw(&report, out)?;
    let html = crate::report::diagnosis_html(&report, out, &figures)?;
    write_atomic(&out.join("report.html"), html.as_bytes())?;
    Ok(report)
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
        .unwrap_or_default()
}

fn points(v: &Value) -> Vec<[f64; 2]> {
    v.as_array()
        .map(|a| {
            a.iter()
                .map(|p| {
                    [
                        p[0].as_f64().unwrap_or(f64::NAN),
                        p[1].as_f64().unwrap_or(f64::NAN),
                    ]
                })
                .collect()
        })
        .unwrap_or_default()
}

/// The report's figures, each as PNG and SVG; returns their stems.
fn draw(report: &Value, dir: &Path) -> Result<Vec<(String, String)>> {
    let mut out = Vec::new();
    let w = &report["where"];
    let comp = w["component"].as_str().unwrap_or("x").to_string();
    let sym = match comp.as_str() {
        "theta" => "θ",
        other => other,
    }
    .to_string();
    let (a1, a2) = (floats(&w["map"]["alpha1"]), floats(&w["map"]["alpha2"]));
    if a1.len() >= 2 && a2.len() >= 2 {
        for (key, stem, title, label) in [
            (
                "connection_gap",
                "where_connection",
                format!("|A_emp − A_nominal| in the {sym} row (grey: not identifiable)"),
                "|ΔA|",
            ),
            (
                "ccf_gap",
                "where_ccf",
                format!("DA_emp − DA_nominal, component {sym}"),
                "ΔDA",
            ),
        ] {
            let values = floats(&w["map"][key]);
            if values.len() != a1.len() * a2.len() {
                continue;
            }
            let heat = plot::HeatmapField {
                x: &a1,
                y: &a2,
                values: &values,
                title: &title,
                x_label: "α₁ (rad / body length)",
                y_label: "α₂ (rad / body length)",
                colour_label: label,
            };
            for ext in ["png", "svg"] {
                let file = dir.join(format!("{stem}.{ext}"));
                if key == "connection_gap" {
                    // a distance: no sign, so a sequential map
                    plot::heatmap_sequential(&heat, &file)?;
                } else {
                    plot::heatmap(&heat, &file)?;
                }
            }
            out.push((stem.to_string(), title));
        }
    }
    let bins = floats(&w["phase_bins"]);
    if !bins.is_empty() {
        let n = bins.len() as f64;
        let lp = plot::LinePlot {
            series: vec![plot::Series {
                points: bins
                    .iter()
                    .enumerate()
                    .filter(|(_, v)| v.is_finite())
                    .map(|(i, v)| [(i as f64 + 0.5) / n, *v])
                    .collect(),
                label: format!("mean residual ξ_{sym} (nominal)"),
                markers: true,
            }],
            title: format!("residual of the nominal model by gait phase, component {sym}"),
            x_label: "gait phase (cycles)".into(),
            y_label: format!("ξ_{sym} measured − predicted"),
            equal_aspect: false,
        };
        for ext in ["png", "svg"] {
            plot::line_plot(&lp, &dir.join(format!("where_phase.{ext}")))?;
        }
        out.push(("where_phase".into(), lp.title.clone()));
    }
    if let Some(trajs) = report["trajectories"].as_array() {
        for (i, t) in trajs.iter().enumerate().take(3) {
            let lp = plot::LinePlot {
                series: vec![
                    plot::Series {
                        points: points(&t["measured"]),
                        label: "measured".into(),
                        markers: false,
                    },
                    plot::Series {
                        points: points(&t["nominal"]),
                        label: "nominal model".into(),
                        markers: false,
                    },
                    plot::Series {
                        points: points(&t["after"]),
                        label: format!("with {}", report["effect"].as_str().unwrap_or("effect")),
                        markers: false,
                    },
                ],
                title: format!("held-out trajectory: {}", t["name"].as_str().unwrap_or("")),
                x_label: "x (body lengths)".into(),
                y_label: "y (body lengths)".into(),
                equal_aspect: true,
            };
            let stem = format!("trajectory_{}", i + 1);
            for ext in ["png", "svg"] {
                plot::line_plot(&lp, &dir.join(format!("{stem}.{ext}")))?;
            }
            out.push((stem, lp.title.clone()));
        }
    }
    Ok(out)
}
