//! `geoswim demo`: the whole story on built-in data, in one folder with an `index.html`.
//!
//! 1. the three presets: connection fields, CCFs, metric ellipses, shape space;
//! 2. the most efficient x gait of the piecewise swimmer: CCF in optimal coordinates with the
//!    gait, trajectory over a few periods, displacement traces, animation and a race;
//! 3. a synthetic soft-snake robot (the piecewise swimmer with a withheld elongation
//!    λ = 1 + bκ²) filmed on three gaits and written as MCAP logs;
//! 4. its empirical connection;
//! 5. the diagnosis against the inextensible nominal model, which must find the elongation.
//!
//! Every step calls the function behind the matching subcommand (no processes are spawned).

mod page;
#[cfg(test)]
mod tests;

use page::*;

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_core::{
    Direction, Elongation, Gait, Objective, OptimalCoordinates, OptimizeSettings, PRESETS,
    SimulationSettings, System, analyze_gait, body_backbone, optimize_gait,
};
use geoswim_datadriven::diagnose::DiagnoseSettings;
use geoswim_datadriven::diagnose::replan::ReplanSettings;
use geoswim_datadriven::diagnose::report::{DiagnosisReport, Parameters};
use geoswim_datadriven::empirical::EmpiricalSettings;
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::synth::{TrialSetSize, standard_trials};
use serde_json::{Value, json};

use crate::atomic::write_atomic;
use crate::commands::animate::{animation_tracks, write_animation};
use crate::commands::connection::write_field;
use crate::commands::diagnose::diagnose_to_dir;
use crate::commands::empirical::empirical_to_dir;
use crate::commands::optimize::{optimize_json, write_optimize};
use crate::commands::simulate::{report_json, write_simulation};
use crate::commands::synth::synth_log;
use crate::commands::{create_out_dir, write_json};
use crate::plot;
use geoswim_output::html::esc;

/// The withheld elongation coefficient of the synthetic robot, λ = 1 + bκ².
pub const WITHHELD_B: f64 = 0.05;
/// The diagnosis counts as finding the elongation when b is within this relative error.
pub const B_TOLERANCE: f64 = 0.3;

/// Run the whole story on built-in data and write a folder with an index.html.
#[derive(Debug, Args)]
pub struct DemoCommand {
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "geoswim-demo")]
    out: PathBuf,
    /// Grid points per shape axis of the presets' fields.
    #[arg(long, value_name = "N", default_value_t = 31)]
    grid: usize,
    /// Print the summary (demo.json) on stdout.
    #[arg(long)]
    json: bool,
    /// Small grids, short logs and few frames (for tests of the command itself).
    #[arg(long, hide = true)]
    quick: bool,
}

/// The sizes of one demo run.
#[derive(Debug, Clone, Copy)]
struct Sizes {
    shape_space: usize,
    coords_nodes: usize,
    max_iterations: usize,
    periods_shown: usize,
    frames: usize,
    frame_delay_ms: u32,
    frame_size: (u32, u32),
    trials: TrialSetSize,
    empirical_grid: usize,
}

const FULL: Sizes = Sizes {
    shape_space: 7,
    coords_nodes: 31,
    max_iterations: 200,
    periods_shown: 4,
    frames: 121,
    frame_delay_ms: 50,
    frame_size: (840, 660),
    trials: TrialSetSize::FULL,
    empirical_grid: 15,
};

const QUICK: Sizes = Sizes {
    shape_space: 4,
    coords_nodes: 13,
    max_iterations: 15,
    periods_shown: 2,
    frames: 5,
    frame_delay_ms: 80,
    frame_size: (420, 330),
    trials: TrialSetSize::QUICK,
    empirical_grid: 9,
};

/// Step counter and timer printed on stderr.
struct Steps {
    total: usize,
    done: usize,
    start: Instant,
    times: Vec<(String, f64)>,
}

impl Steps {
    fn run<T>(&mut self, what: &str, f: impl FnOnce() -> Result<T>) -> Result<T> {
        self.done += 1;
        eprintln!("[{}/{}] {what} …", self.done, self.total);
        let t0 = Instant::now();
        let value = f().with_context(|| format!("demo step {}: {what}", self.done))?;
        let dt = t0.elapsed().as_secs_f64();
        eprintln!(
            "      done in {dt:.1} s ({:.1} s so far)",
            self.start.elapsed().as_secs_f64()
        );
        self.times.push((what.to_string(), dt));
        Ok(value)
    }
}

impl DemoCommand {
    /// Runs the demo.
    pub fn run(&self) -> Result<()> {
        let sizes = if self.quick { QUICK } else { FULL };
        if self.grid < 3 {
            bail!("--grid must be at least 3, got {}", self.grid);
        }
        let out = &self.out;
        create_out_dir(out)?;
        let mut steps = Steps {
            total: 7,
            done: 0,
            start: Instant::now(),
            times: Vec::new(),
        };
        let mut html = String::new();
        let mut summary = json!({
            "convention": "xi = -A alpha_dot",
            "index": "index.html",
            "quick": self.quick,
        });

        // 1. the presets
        let presets = steps.run("the presets' connection fields, CCFs and metrics", || {
            let mut all = serde_json::Map::new();
            for name in PRESETS {
                let system = System::preset(name)?;
                let dir = out.join(name);
                let field = write_field(&system, self.grid, &system.default_range(), &dir)?;
                all.insert(name.to_string(), json!({"dir": name, "field": field}));
            }
            Ok(all)
        })?;
        steps.run("the presets' shape spaces", || {
            for name in PRESETS {
                let system = System::preset(name)?;
                write_shape_space(&system, sizes.shape_space, &out.join(name))?;
            }
            Ok(())
        })?;
        html_presets(&mut html, &presets, self.grid)?;
        summary["presets"] = Value::Object(presets);

        // 2. the optimal gait of the piecewise swimmer
        let optimal = steps.run("the most efficient x gait of the piecewise swimmer", || {
            optimal_gait(&out.join("optimal"), &sizes)
        })?;
        steps.run(
            "animations of the optimal gait (and a race with a circle)",
            || animate_optimal(&out.join("optimal"), &optimal, &sizes),
        )?;
        html_optimal(&mut html, &optimal.summary);
        summary["optimal_gait"] = optimal.summary.clone();

        // 3. the synthetic soft-snake robot
        let robot_dir = out.join("robot");
        let logs = steps.run("a synthetic soft-snake robot recorded as MCAP logs", || {
            synth_robot(&robot_dir, &sizes)
        })?;
        let nominal = System::preset("piecewise")?;
        write_atomic(
            &robot_dir.join("nominal.toml"),
            nominal.spec().to_toml().as_bytes(),
        )?;
        let log_paths: Vec<PathBuf> = logs.iter().map(|(_, p, _)| p.clone()).collect();

        // 4. its empirical connection
        let empirical = steps.run("the robot's empirical connection", || {
            let settings = EmpiricalSettings {
                grid: sizes.empirical_grid,
                range: Some([(-3.5, 3.5), (-3.5, 3.5)]),
                ..Default::default()
            };
            empirical_to_dir(
                &log_paths[..1],
                &settings,
                None,
                Some(&nominal),
                Some(&log_paths[1]),
                &out.join("empirical"),
            )
        })?;

        // 5. the diagnosis
        let report = steps.run("the diagnosis against the inextensible model", || {
            diagnose_to_dir(
                nominal.spec(),
                &log_paths,
                None,
                &Default::default(),
                &DiagnoseSettings::default(),
                Some(&ReplanSettings::default()),
                &out.join("diagnosis"),
            )
        })?;
        let effect = report.effect.clone();
        let b = report.parameters.value("b");
        let b_error = b.map(|b| (b - WITHHELD_B).abs() / WITHHELD_B);
        let found = effect == "elongation" && b_error.is_some_and(|e| e <= B_TOLERANCE);
        let verdict = match (found, b) {
            (true, Some(b)) => format!(
                "the diagnosis found the withheld elongation: b = {b:.4} (withheld {WITHHELD_B}, error {:.0} %)",
                100.0 * b_error.unwrap_or(0.0)
            ),
            _ => format!(
                "the diagnosis did NOT find the withheld elongation (b = {WITHHELD_B}): verdict '{effect}', parameters {}",
                report.to_json()["parameters"]
            ),
        };
        summary["robot"] = json!({
            "withheld": {"effect": "elongation", "law": "quadratic", "b": WITHHELD_B},
            "nominal": "robot/nominal.toml",
            "logs": logs.iter().map(|(name, p, s)| json!({
                "gait": name, "log": rel(p, out), "frames": s["frames"], "markers": s["markers"],
            })).collect::<Vec<_>>(),
        });
        summary["empirical"] = json!({
            "dir": "empirical",
            "samples": empirical["samples"],
            "supported": empirical["supported"],
            "model_comparison": empirical["model_comparison"],
            "holdout_rmse_relative": empirical["holdout"]["rmse_relative"],
        });
        summary["diagnosis"] = json!({
            "report": "diagnosis/report.html",
            "effect": effect,
            "b": b,
            "b_relative_error": b_error,
            "confidence": report.confidence,
            "shrink": report.gap.shrink,
            "found_withheld": found,
            "verdict": verdict,
        });
        html_robot(&mut html, &summary, &empirical, &report, found, &verdict);

        // index and summary
        summary["timing_s"] = json!(
            steps
                .times
                .iter()
                .map(|(k, v)| json!({"step": k, "seconds": v}))
                .collect::<Vec<_>>()
        );
        summary["total_seconds"] = json!(steps.start.elapsed().as_secs_f64());
        let page = page(&html, &verdict, found);
        let index = out.join("index.html");
        write_atomic(&index, page.as_bytes())?;
        write_json(&out.join("demo.json"), &summary)?;
        if self.json {
            crate::print_json(&summary)?;
        }
        eprintln!("{verdict}");
        eprintln!(
            "finished in {:.1} s; open {}",
            steps.start.elapsed().as_secs_f64(),
            index.display()
        );
        if !found {
            bail!(
                "{verdict} (see {})",
                out.join("diagnosis/report.html").display()
            );
        }
        Ok(())
    }
}

/// Small backbones at an n×n grid over the system's range: `shape_space.csv`, PNG, SVG.
pub fn write_shape_space(system: &System, n: usize, dir: &Path) -> Result<()> {
    let range = system.default_range();
    let axis = |(lo, hi): (f64, f64)| -> Vec<f64> {
        // inset by half a cell so the drawings stay inside the range
        let h = (hi - lo) / n as f64;
        (0..n).map(|k| lo + h * (k as f64 + 0.5)).collect()
    };
    let (x, y) = (axis(range[0]), axis(range[1]));
    let mut bodies = Vec::with_capacity(n * n);
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(["alpha1", "alpha2", "u", "x", "y", "curvature"])?;
    for &a in &x {
        for &b in &y {
            let body = body_backbone(system, &[a, b])
                .with_context(|| format!("the backbone of '{}' at ({a}, {b})", system.name()))?;
            for ((u, p), k) in body.u.iter().zip(&body.points).zip(&body.curvature) {
                csv.write_record(
                    [a, b, *u, p[0], p[1], *k]
                        .iter()
                        .map(|v| format!("{v:.12e}")),
                )?;
            }
            bodies.push(body);
        }
    }
    write_atomic(
        &dir.join("shape_space.csv"),
        &csv.into_inner()
            .context("cannot finish the shape-space table")?,
    )?;
    let title = format!("{}: the shape space", system.name());
    let field = plot::ShapeSpaceField {
        x: &x,
        y: &y,
        backbones: &bodies,
        title: &title,
        x_label: plot::shape_axis_labels(system)[0],
        y_label: plot::shape_axis_labels(system)[1],
        colour_label: "curvature κ (rad / body length)",
    };
    for ext in ["png", "svg"] {
        plot::shape_space(&field, &dir.join(format!("shape_space.{ext}")))?;
    }
    Ok(())
}

/// What step 2 found.
struct Optimal {
    system: System,
    gait: Gait,
    summary: Value,
}

/// Optimal coordinates, the optimiser, the simulation of the result (one period and a few),
/// and their files and figures in `dir`.
fn optimal_gait(dir: &Path, sizes: &Sizes) -> Result<Optimal> {
    let system = System::preset("piecewise")?;
    let coords = OptimalCoordinates::new(&system, sizes.coords_nodes, &system.default_range())
        .context("computing the optimal coordinates of the piecewise swimmer")?;
    let settings = OptimizeSettings {
        max_iterations: sizes.max_iterations,
        ..Default::default()
    };
    let bar = crate::progress::bar(1, "optimising the x gait of piecewise");
    let result = optimize_gait(
        &coords,
        Objective::Efficiency,
        Direction::X,
        None,
        &settings,
    )
    .context("optimising the x gait of the piecewise swimmer")?;
    bar.finish_and_clear();
    let value = optimize_json(&system, &coords, &result);
    write_optimize(dir, &value, &result.gait)?;
    let gait = result.gait.clone();
    // one period: simulation.json, trajectory.csv, the CCFs in optimal coordinates with the gait
    let sim_settings = SimulationSettings::default();
    let report = analyze_gait(&system, &coords, &gait, &sim_settings)?;
    let mut sim = report_json(&system.name(), &gait, &report);
    sim["coords"] = json!({"nodes": coords.nodes(), "domain": coords.domain(), "reference": coords.reference()});
    sim["periods"] = json!(1);
    write_simulation(&system, &coords, &gait, &report, &sim, dir)?;
    // a few periods, in body and optimal coordinates
    let periods = sizes.periods_shown;
    let many = SimulationSettings {
        periods,
        trajectory_samples: 100,
        ..Default::default()
    };
    let body = system.simulate(&gait, &many)?;
    let opt = geoswim_core::simulate_with(&coords, &gait, &many)?;
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(crate::commands::simulate::TRAJECTORY_COLUMNS)?;
    let (theta_b, theta_o) = (
        unwrap(body.trajectory.iter().map(|p| p[3])),
        unwrap(opt.trajectory.iter().map(|p| p[3])),
    );
    for (k, (b, o)) in body.trajectory.iter().zip(&opt.trajectory).enumerate() {
        let xi = crate::commands::simulate::body_velocity(&system, &gait, b[0])?;
        csv.write_record(
            [
                b[0], b[1], b[2], theta_b[k], o[1], o[2], theta_o[k], xi[0], xi[1], xi[2],
            ]
            .iter()
            .map(|v| format!("{v:.17e}")),
        )?;
    }
    write_atomic(
        &dir.join("trajectory_periods.csv"),
        &csv.into_inner()
            .context("cannot finish the trajectory table")?,
    )?;
    draw_periods(
        &system,
        &gait,
        &body.trajectory,
        &theta_b,
        &opt.trajectory,
        &theta_o,
        periods,
        dir,
    )?;
    let e = result.efficiency;
    let summary = json!({
        "system": system.name(),
        "objective": "efficiency",
        "direction": "x",
        "status": result.status.name(),
        "iterations": result.iterations,
        "efficiency_x": e.x,
        "efficiency": e.x,
        "travel": if e.x < 0.0 { "-x" } else { "+x" },
        "displacement_optimal": [result.displacement_optimal.x, result.displacement_optimal.y, result.displacement_optimal.z],
        "displacement": [report.body.displacement.x, report.body.displacement.y, report.body.displacement.z],
        "cost": result.cost,
        "periods_shown": periods,
        "dir": "optimal",
        "files": {
            "gait": "optimal/gait.toml",
            "optimize": "optimal/optimize.json",
            "simulation": "optimal/simulation.json",
            "trajectory": "optimal/trajectory_periods.csv",
        },
    });
    Ok(Optimal {
        system,
        gait,
        summary,
    })
}

/// Unwraps a sequence of angles in (−π, π] into a continuous one.
fn unwrap(angles: impl Iterator<Item = f64>) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for a in angles {
        let v = match out.last() {
            None => a,
            Some(&prev) => {
                let tau = std::f64::consts::TAU;
                prev + (a - prev + std::f64::consts::PI).rem_euclid(tau) - std::f64::consts::PI
            }
        };
        out.push(v);
    }
    out
}

/// The x–y trajectory of a few periods with the body at each whole period, and the
/// displacement traces x(t), y(t), θ(t) in body and optimal coordinates.
#[allow(clippy::too_many_arguments)]
fn draw_periods(
    system: &System,
    gait: &Gait,
    body: &[[f64; 4]],
    theta_b: &[f64],
    opt: &[[f64; 4]],
    theta_o: &[f64],
    periods: usize,
    dir: &Path,
) -> Result<()> {
    let name = system.name();
    let mut bodies = Vec::new();
    let per = (body.len() - 1) / periods.max(1);
    for k in 0..=periods {
        let p = body[(k * per).min(body.len() - 1)];
        let (alpha, _) = gait.sample(p[0]);
        let b = body_backbone(system, &alpha)?;
        let g = geoswim_core::se2::pose(p[1], p[2], p[3]);
        let placed = geoswim_core::animation::place(&b, &g);
        bodies.extend(placed.points);
        bodies.push([f64::NAN, f64::NAN]);
    }
    bodies.pop();
    let xy = plot::LinePlot {
        series: vec![
            plot::Series {
                points: body.iter().map(|p| [p[1], p[2]]).collect(),
                label: "base-frame origin".into(),
                markers: false,
            },
            plot::Series {
                points: bodies,
                label: "body at t = 0, 1, 2, … periods".into(),
                markers: false,
            },
        ],
        title: format!("{name}: {periods} periods of the optimal gait"),
        x_label: "x (body lengths)".into(),
        y_label: "y (body lengths)".into(),
        equal_aspect: true,
    };
    for ext in ["png", "svg"] {
        plot::line_plot(&xy, &dir.join(format!("xy_trajectory.{ext}")))?;
    }
    let panel = |c: usize, label: &str, unit: &str, tb: Option<&[f64]>, to: Option<&[f64]>| {
        let pick = |traj: &[[f64; 4]], th: Option<&[f64]>| -> Vec<[f64; 2]> {
            traj.iter()
                .enumerate()
                .map(|(k, p)| [p[0], th.map_or(p[c], |t| t[k])])
                .collect()
        };
        plot::LinePlot {
            series: vec![
                plot::Series {
                    points: pick(body, tb),
                    label: "base frame".into(),
                    markers: false,
                },
                plot::Series {
                    points: pick(opt, to),
                    label: "optimal coordinates".into(),
                    markers: false,
                },
            ],
            title: format!("{label}(t)"),
            x_label: "t (periods)".into(),
            y_label: format!("{label} ({unit})"),
            equal_aspect: false,
        }
    };
    let traces = [
        panel(1, "x", "body lengths", None, None),
        panel(2, "y", "body lengths", None, None),
        panel(3, "θ", "rad", Some(theta_b), Some(theta_o)),
    ];
    for ext in ["png", "svg"] {
        plot::stacked_line_plots(&traces, &dir.join(format!("displacement.{ext}")))?;
    }
    Ok(())
}

/// The swimming animation of the optimal gait and a race against a circle.
fn animate_optimal(dir: &Path, optimal: &Optimal, sizes: &Sizes) -> Result<()> {
    let periods = sizes.periods_shown as f64;
    let e = optimal.summary["efficiency_x"].as_f64().unwrap_or(f64::NAN);
    let label = format!("optimal gait (efficiency x {e:.3})");
    let tracks = animation_tracks(
        &optimal.system,
        &[(label.clone(), optimal.gait.clone())],
        periods,
        sizes.frames,
    )?;
    write_animation(
        &tracks,
        "piecewise swimmer: the most efficient x gait",
        sizes.frame_size,
        sizes.frame_delay_ms,
        &dir.join("swim.gif"),
        None,
    )?;
    // a circle of the optimal gait's mean amplitude, centred on its mean shape
    let (center, radius) = match &optimal.gait {
        Gait::Fourier { mean, cos, sin } => {
            let amp = |i: usize| {
                cos[i]
                    .first()
                    .copied()
                    .unwrap_or(0.0)
                    .hypot(sin[i].first().copied().unwrap_or(0.0))
            };
            ([mean[0], mean[1]], 0.5 * (amp(0) + amp(1)))
        }
        _ => ([0.0, 0.0], 1.0),
    };
    let circle = Gait::circle(center, (radius * 1000.0).round() / 1000.0);
    let coords = OptimalCoordinates::new(
        &optimal.system,
        sizes.coords_nodes,
        &optimal.system.default_range(),
    )?;
    let report = analyze_gait(
        &optimal.system,
        &coords,
        &circle,
        &SimulationSettings::default(),
    )?;
    let race = animation_tracks(
        &optimal.system,
        &[
            (label, optimal.gait.clone()),
            (
                format!(
                    "circle r = {:.2} (efficiency x {:.3})",
                    radius, report.efficiency.x
                ),
                circle,
            ),
        ],
        periods,
        sizes.frames,
    )?;
    write_animation(
        &race,
        "race: the optimal gait against a circle",
        sizes.frame_size,
        sizes.frame_delay_ms,
        &dir.join("race.gif"),
        None,
    )?;
    Ok(())
}

/// The robot's three logs: (gait name, path, synth summary).
fn synth_robot(dir: &Path, sizes: &Sizes) -> Result<Vec<(String, PathBuf, Value)>> {
    create_out_dir(dir)?;
    let robot = System::preset("piecewise")?.modified(|s| {
        s.elongation = Elongation::Quadratic { b: WITHHELD_B };
    })?;
    let trials = standard_trials(&Rig::piecewise_default(2, 0.22), &sizes.trials);
    let bar = crate::progress::bar(trials.len() as u64, "recording the robot");
    let mut logs = Vec::new();
    for t in &trials {
        let path = dir.join(format!("{}.mcap", t.name));
        let truth = dir.join(format!("{}_truth.csv", t.name));
        let summary = synth_log(&robot, &t.gait, &t.settings, &path, Some(&truth))?;
        logs.push((t.name.to_string(), path, summary));
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(logs)
}
