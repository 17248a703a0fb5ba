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

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_core::{
    Elongation, Gait, OptimalCoordinates, OptimizeSettings, PRESETS, SimulationSettings, System,
    analyze_gait, body_backbone, optimize_gait,
};
use geoswim_datadriven::diagnose::DiagnoseSettings;
use geoswim_datadriven::diagnose::replan::ReplanSettings;
use geoswim_datadriven::diagnose::report::{DiagnosisReport, Parameters};
use geoswim_datadriven::empirical::EmpiricalSettings;
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::synth::SynthSettings;
use serde_json::{Value, json};

use crate::atomic::write_atomic;
use crate::commands::animate::{animation_tracks, write_animation};
use crate::commands::connection::write_field;
use crate::commands::diagnose::diagnose_to_dir;
use crate::commands::empirical::empirical_to_dir;
use crate::commands::optimize::{optimize_json, write_optimize};
use crate::commands::simulate::{report_json, write_simulation};
use crate::commands::synth::synth_log;
use crate::plot;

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
    lanes: usize,
    lawnmower_period_s: f64,
    circle_periods: f64,
    ellipse_periods: f64,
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
    lanes: 17,
    lawnmower_period_s: 30.0,
    circle_periods: 10.0,
    ellipse_periods: 8.0,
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
    lanes: 9,
    lawnmower_period_s: 16.0,
    circle_periods: 6.0,
    ellipse_periods: 5.0,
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

fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// A figure of the index: a linked image with alt text and a caption.
fn figure(src: &str, alt: &str, caption: &str) -> String {
    format!(
        "<figure><a href=\"{s}\"><img src=\"{s}\" alt=\"{a}\" loading=\"lazy\"></a>\
         <figcaption>{c}</figcaption></figure>",
        s = esc(src),
        a = esc(alt),
        c = caption
    )
}

/// "α₁ ∈ [lo, hi], α₂ ∈ [lo, hi]" of a field's `grid.range` (three significant digits).
fn range_text(range: &Value) -> String {
    let r = |k: usize| -> String {
        let v = |i: usize| {
            range[k][i]
                .as_f64()
                .map_or("?".into(), |x| format!("{x:.3}"))
        };
        format!("[{}, {}]", v(0), v(1))
    };
    format!("α₁ ∈ {}, α₂ ∈ {}", r(0), r(1))
}

fn link(href: &str, text: &str) -> String {
    format!("<a href=\"{}\">{}</a>", esc(href), esc(text))
}

fn rel(path: &Path, root: &Path) -> String {
    path.strip_prefix(root)
        .unwrap_or(path)
        .to_string_lossy()
        .replace('\\', "/")
}

impl DemoCommand {
    /// Runs the demo.
    pub fn run(&self) -> Result<()> {
        let sizes = if self.quick { QUICK } else { FULL };
        if self.grid < 3 {
            bail!("--grid must be at least 3, got {}", self.grid);
        }
        let out = &self.out;
        std::fs::create_dir_all(out)
            .with_context(|| format!("cannot create output directory {}", out.display()))?;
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
        write_atomic(
            &out.join("demo.json"),
            serde_json::to_string_pretty(&summary)?.as_bytes(),
        )?;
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
    let result = optimize_gait(&coords, "efficiency", "x", None, &settings)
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
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    let robot = System::preset("piecewise")?.modified(|s| {
        s.elongation = Elongation::Quadratic { b: WITHHELD_B };
    })?;
    let gaits = [
        (
            "lawnmower",
            Gait::lawnmower([-4.0, -4.0], [4.0, 4.0], sizes.lanes),
            sizes.lawnmower_period_s,
            1.0,
        ),
        (
            "circle",
            Gait::circle([0.0, 0.0], 2.5),
            1.0,
            sizes.circle_periods,
        ),
        (
            "ellipse",
            Gait::Ellipse {
                center: [0.5, 0.0],
                axes: [3.0, 1.5],
                tilt: 0.7,
            },
            1.2,
            sizes.ellipse_periods,
        ),
    ];
    let bar = crate::progress::bar(gaits.len() as u64, "recording the robot");
    let mut logs = Vec::new();
    for (i, (name, gait, period, periods)) in gaits.into_iter().enumerate() {
        let mut s = SynthSettings::new(Rig::piecewise_default(2, 0.22));
        s.period_s = period;
        s.periods = periods;
        s.noise_m = 0.3e-3;
        s.dropout_rate = 0.002;
        s.seed = 10 + i as u64;
        let path = dir.join(format!("{name}.mcap"));
        let truth = dir.join(format!("{name}_truth.csv"));
        let summary = synth_log(&robot, &gait, &s, &path, Some(&truth))?;
        logs.push((name.to_string(), path, summary));
        bar.inc(1);
    }
    bar.finish_and_clear();
    Ok(logs)
}

fn html_presets(
    html: &mut String,
    presets: &serde_json::Map<String, Value>,
    n: usize,
) -> Result<()> {
    let _ = write!(
        html,
        "<section id=\"presets\"><h2>1. Three swimmers, their connections and curvatures</h2>\
         <p>For each preset the <em>local connection</em> A(α) maps shape velocities to body \
         velocities, <strong>ξ = −A(α) α̇</strong> (rows x, y, θ; columns the two shape \
         variables). The quiver plots show each row of −A as a vector field over the \
         {n}×{n} shape grid: moving the shape along an arrow pushes the body along that \
         component, and the colour is how strongly. The <em>constraint curvature</em> \
         DA = −(∂A₂/∂α₁ − ∂A₁/∂α₂) + [A₁, A₂] (diverging map, blue negative, red positive, \
         black line = zero level) is how much a small loop around a shape moves the body: a \
         gait gains displacement where it encloses DA of one sign. The metric ellipses are \
         the shape changes of unit power cost; the shape-space plot draws the body at a few \
         shapes. All maps are colour-blind safe (viridis, RdBu).</p>"
    );
    for name in PRESETS {
        let field = &presets[name]["field"];
        let _ = write!(
            html,
            "<h3 id=\"preset-{name}\">{name}</h3><p>Base frame {}, grid {}×{} over {}. Data: {}, {}, {}, {}.</p><div class=\"grid\">",
            esc(field["base_frame"].as_str().unwrap_or("?")),
            n,
            n,
            range_text(&field["grid"]["range"]),
            link(&format!("{name}/connection.npz"), "connection.npz"),
            link(&format!("{name}/connection.csv"), "connection.csv"),
            link(&format!("{name}/connection.json"), "connection.json"),
            link(&format!("{name}/shape_space.csv"), "shape_space.csv"),
        );
        html.push_str(&figure(
            &format!("{name}/shape_space.png"),
            &format!(
                "{name}: small drawings of the body at a grid of shapes, coloured by curvature"
            ),
            "<b>Shape space.</b> The body at each shape, in its base frame (head = black dot), \
             coloured by curvature. Move right to change α₁, up to change α₂.",
        ));
        html.push_str(&figure(
            &format!("{name}/metric.png"),
            &format!("{name}: unit-cost ellipses of the power metric over the shape plane"),
            "<b>Power metric M(α).</b> Each ellipse holds the shape changes of unit cost: \
             small ellipses mark expensive shapes, long axes the cheap directions.",
        ));
        html.push_str(&figure(
            &format!("{name}/connection_x.png"),
            &format!("{name}: quiver plot of the x row of minus A over the shape plane"),
            "<b>−A<sub>x</sub>.</b> The shape direction that pushes the body forward; look for \
             where the arrows are long (bright) and how they turn: a loop that runs along \
             them on one side and against them on the other gains net x.",
        ));
        html.push_str(&figure(
            &format!("{name}/ccf_x.png"),
            &format!("{name}: heat map of the x constraint curvature with its zero contour"),
            "<b>DA<sub>x</sub>.</b> Forward motion per enclosed shape area. The best forward \
             gaits enclose one colour and follow the black zero line.",
        ));
        for (row, sym, what) in [("y", "y", "sideways"), ("theta", "θ", "turning")] {
            html.push_str(&figure(
                &format!("{name}/connection_{row}.png"),
                &format!("{name}: quiver plot of the {row} row of minus A over the shape plane"),
                &format!("<b>−A<sub>{sym}</sub>.</b> The shape direction of {what} motion."),
            ));
            html.push_str(&figure(
                &format!("{name}/ccf_{row}.png"),
                &format!(
                    "{name}: heat map of the {row} constraint curvature with its zero contour"
                ),
                &format!(
                    "<b>DA<sub>{sym}</sub>.</b> Net {what} motion per enclosed area; a forward \
                     gait should enclose as little net DA<sub>{sym}</sub> as it can."
                ),
            ));
        }
        html.push_str("</div>");
    }
    html.push_str("</section>");
    Ok(())
}

/// The verdict's parameters for reading: "b = 0.0485 (95 % CI 0.0483 to 0.0488); kind
/// quadratic" (HTML-escaped).
fn params_text(v: &Parameters) -> String {
    geoswim_output::report::parameters_text(v, " ", |p| {
        let folds = geoswim_output::report::fold_range(&p.folds)
            .map(|(lo, hi)| {
                format!(
                    "; without each log {} to {}",
                    num(&lo.into()),
                    num(&hi.into())
                )
            })
            .unwrap_or_default();
        format!(
            "{} = {} (95 % CI {} to {}{folds})",
            esc(p.name),
            num(&p.value.into()),
            num(&p.ci95[0].into()),
            num(&p.ci95[1].into())
        )
    })
}

fn num(v: &Value) -> String {
    match v.as_f64() {
        Some(x) if x.is_finite() => format!("{x:.4}"),
        _ => "–".into(),
    }
}

/// Words for the sign of the x displacement: (`+x`/`−x`, `grows`/`falls`).
pub fn travel_words(efficiency_x: f64) -> (&'static str, &'static str) {
    if efficiency_x < 0.0 {
        ("−x", "falls")
    } else {
        ("+x", "grows")
    }
}

fn html_optimal(html: &mut String, s: &Value) {
    let (toward, x_moves) = travel_words(s["efficiency_x"].as_f64().unwrap_or(f64::NAN));
    let _ = write!(
        html,
        "<section id=\"optimal\"><h2>2. The most efficient gait of the piecewise swimmer</h2>\
         <p>The optimiser moves the Fourier coefficients (order 4) of a closed shape loop to \
         maximise the <em>efficiency</em> along x: net displacement in minimum-perturbation \
         (optimal) coordinates per unit metric path length. Result: efficiency x = \
         <strong>{}</strong> body lengths per unit cost, net displacement per period \
         (optimal coordinates) ({}, {}, {}), cost {} ({}, {} iterations): the swimmer \
         travels towards {toward}. In optimal \
         coordinates the constraint curvature DA<sub>x</sub> is what the loop encloses: it \
         hugs the region of one sign. Over a few periods the swimmer advances along a \
         wiggly path; the traces show the wiggle in the base frame and how the optimal \
         coordinates remove most of it. Data: {}, {}, {}, {}.</p><div class=\"grid\">",
        num(&s["efficiency_x"]),
        num(&s["displacement_optimal"][0]),
        num(&s["displacement_optimal"][1]),
        num(&s["displacement_optimal"][2]),
        num(&s["cost"]),
        esc(s["status"].as_str().unwrap_or("?")),
        s["iterations"],
        link("optimal/gait.toml", "gait.toml"),
        link("optimal/optimize.json", "optimize.json"),
        link("optimal/simulation.json", "simulation.json"),
        link("optimal/trajectory_periods.csv", "trajectory_periods.csv"),
    );
    html.push_str(&figure(
        "optimal/ccf_optimal_x.png",
        "heat map of the x constraint curvature in optimal coordinates with the optimal gait drawn over it",
        "<b>The gait on DA<sub>x</sub></b> in optimal coordinates (arrow: direction of travel). \
         Look for the loop hugging the zero contour: it encloses as much DA<sub>x</sub> of one \
         sign as its cost allows.",
    ));
    html.push_str(&figure(
        "optimal/ccf_optimal_y.png",
        "heat map of the y constraint curvature in optimal coordinates with the gait",
        "<b>The gait on DA<sub>y</sub>.</b> The same loop encloses red and blue about equally: \
         little net sideways motion.",
    ));
    html.push_str(&figure(
        "optimal/swim.gif",
        "animation of the piecewise swimmer executing the optimal gait, body coloured by curvature",
        "<b>The swimmer executing the gait</b>, body coloured by curvature, with the trace of \
         its base frame and a grey ghost after each period (frame data: \
         <a href=\"optimal/swim.csv\">swim.csv</a>).",
    ));
    html.push_str(&figure(
        "optimal/race.gif",
        "animation racing the optimal gait against a circle gait in two lanes",
        "<b>A race</b> against a circle of similar amplitude: compare how far each gets per \
         period for its cost (efficiencies in the legend; \
         <a href=\"optimal/race.csv\">race.csv</a>).",
    ));
    html.push_str(&figure(
        "optimal/xy_trajectory.png",
        "x-y trajectory of the base frame over a few periods with the body drawn after each period",
        "<b>x–y trajectory</b> of the base frame over a few periods, with the body after each \
         period: a steady advance along x under a figure-eight wiggle.",
    ).replace("along x", &format!("towards {toward}")));
    html.push_str(
        &figure(
            "optimal/displacement.png",
            "x, y and theta of the body over time in the base frame and in optimal coordinates",
            "<b>Displacement traces</b> x(t), y(t), θ(t). In the base frame (black) y and θ swing \
         within each period; in optimal coordinates (orange) they stay near zero and x X_MOVES \
         almost linearly, which is why DA in these coordinates predicts the net motion.",
        )
        .replace("X_MOVES", x_moves),
    );
    html.push_str("</div></section>");
}

fn html_robot(
    html: &mut String,
    summary: &Value,
    empirical: &Value,
    report: &DiagnosisReport,
    found: bool,
    verdict: &str,
) {
    let logs = summary["robot"]["logs"]
        .as_array()
        .cloned()
        .unwrap_or_default();
    let mut list = String::new();
    for l in &logs {
        let log = l["log"].as_str().unwrap_or("");
        let gait = l["gait"].as_str().unwrap_or("");
        let _ = write!(
            list,
            "<li>{} ({} frames × {} markers; truth: {})</li>",
            link(log, &format!("{gait}.mcap")),
            l["frames"],
            l["markers"],
            link(
                &format!("robot/{gait}_truth.csv"),
                &format!("{gait}_truth.csv")
            ),
        );
    }
    let _ = write!(
        html,
        "<section id=\"robot\"><h2>3. A synthetic soft-snake robot</h2>\
         <p>The robot is the piecewise swimmer with an elongation the model does not know: \
         each segment stretches with its curvature, λ = 1 + bκ² with b = {WITHHELD_B} \
         (withheld from everything below). A simulated motion-capture system films it \
         (0.22 m body, 3 markers per actuator, 120 Hz, 0.3 mm marker noise, rare dropouts) on \
         three gaits and writes geoswim MCAP logs: a lawnmower that sweeps the shape plane \
         (for the regression), a circle and an ellipse (held out). The nominal model is the \
         inextensible piecewise swimmer ({}).</p><ul>{list}</ul></section>",
        link("robot/nominal.toml", "nominal.toml"),
    );
    let _ = write!(
        html,
        "<section id=\"empirical\"><h2>4. Its empirical connection</h2>\
         <p>At each node of a grid the body velocity is regressed on the shape velocity over \
         the nearest samples of the lawnmower log (rcond-adaptive neighbourhoods, six-term \
         model ξ = J α̇ + ∂J (α̇ ⊗ δ), A = −J); nodes without enough independent samples are \
         hatched. {} of the nodes are supported, from {} samples; the largest relative \
         difference from the nominal model's A is {}. The fit predicts the held-out circle's \
         body velocity with relative RMS errors (x, y, θ) {}. Data: {}, {}.</p><div class=\"grid\">",
        empirical["supported"],
        empirical["samples"],
        num(&empirical["model_comparison"]["max_error_relative"]),
        empirical["holdout"]["rmse_relative"]
            .as_array()
            .map(|a| a.iter().map(num).collect::<Vec<_>>().join(", "))
            .unwrap_or_else(|| "–".into()),
        link("empirical/empirical.npz", "empirical.npz"),
        link("empirical/empirical.json", "empirical.json"),
    );
    for (f, alt, cap) in [
        (
            "empirical/empirical_A_x.png",
            "quiver plot of the empirical minus A x row",
            "<b>Empirical −A<sub>x</sub></b> from the lawnmower log; compare with the nominal \
             model's beside it: differences are what the robot does that the model does not.",
        ),
        (
            "empirical/model_A_x.png",
            "quiver plot of the nominal model's minus A x row",
            "<b>Nominal model −A<sub>x</sub></b> on the same grid.",
        ),
        (
            "empirical/empirical_ccf_x.png",
            "heat map of the empirical x constraint curvature",
            "<b>Empirical DA<sub>x</sub></b> (hatched: nodes without enough independent samples).",
        ),
        (
            "empirical/support.png",
            "sequential heat map of the neighbourhood size with the sampled shape path",
            "<b>Support:</b> neighbourhood size k over the sampled shapes, with the lawnmower's \
             shape path; the fit is trustworthy where the path is dense.",
        ),
        (
            "empirical/holdout_velocity_x.png",
            "measured and predicted body velocity x of the held-out circle log over time",
            "<b>Held-out circle:</b> measured ξ<sub>x</sub> and the empirical connection's \
             prediction.",
        ),
        (
            "empirical/stderr_x.png",
            "sequential heat map of the standard error of the x row",
            "<b>Standard error of A<sub>x</sub></b>: small where the data pin A down.",
        ),
    ] {
        html.push_str(&figure(f, alt, cap));
    }
    html.push_str("</div></section>");
    let class = if found { "ok" } else { "bad" };
    let _ = write!(
        html,
        "<section id=\"diagnosis\"><h2>5. The diagnosis</h2>\
         <p>The diagnosis compares the robot's logs with the nominal model: it estimates the \
         noise floor, fits each candidate effect of its library (elongation laws, drag ratio, \
         head drag, marker offset) by Levenberg–Marquardt, holds each gait out in turn, and \
         ranks the effects by held-out error and BIC. Verdict: <strong>{}</strong>, \
         parameters {}, confidence {}; on held-out gaits the gap shrinks by {} %.</p>\
         <p class=\"{class}\" id=\"check\">{}</p>\
         <p>The full report: {} (data: {}).</p><div class=\"grid\">",
        esc(&report.effect),
        params_text(&report.parameters),
        num(&report.confidence.into()),
        if report.gap.shrink.is_finite() {
            format!("{:.0}", 100.0 * report.gap.shrink)
        } else {
            "–".into()
        },
        esc(verdict),
        link("diagnosis/report.html", "diagnosis/report.html"),
        link("diagnosis/diagnosis.json", "diagnosis.json"),
    );
    let held = held_out_index(report, "circle.mcap");
    let velocity = format!("diagnosis/velocity_{held}.png");
    let trajectory = format!("diagnosis/trajectory_{held}.png");
    for (f, alt, cap) in [
        (
            velocity.as_str(),
            "body velocity components of the held-out circle log over time: measured, nominal model and with the effect found",
            "<b>Before/after body velocities</b> of the held-out circle: v<sub>x</sub>, \
             v<sub>y</sub>, ω measured (black), predicted by the nominal model (orange, before) \
             and by the model with the elongation fitted without this log (blue, after). Look \
             at v<sub>x</sub>: the nominal model gets the forward velocity wrong, the found \
             effect lies on the measurement.",
        ),
        (
            trajectory.as_str(),
            "held-out trajectory measured, predicted by the nominal model and with the fitted effect",
            "<b>The held-out circle's path</b>, integrated from the measured and predicted body \
             velocities: the nominal model falls behind, the found effect keeps up.",
        ),
        (
            "diagnosis/where_connection.png",
            "sequential heat map of where the empirical and nominal connections differ, unidentifiable cells hatched",
            "<b>Where the gap lies:</b> |A<sub>emp</sub> − A<sub>nominal</sub>| over the shape \
             plane (hatched: not identifiable). The gap grows with the curvature, away from the \
             straight shape at the centre, as an elongation λ = 1 + bκ² predicts.",
        ),
        (
            "diagnosis/where_phase.png",
            "residual of the nominal model binned by gait phase",
            "<b>The nominal model's residual by gait phase:</b> a smooth, periodic curve, so the \
             error is systematic, not noise.",
        ),
    ] {
        html.push_str(&figure(f, alt, cap));
    }
    html.push_str("</div></section>");
}

/// The 1-based number of the held-out fold whose log is named `file` (as in the diagnosis'
/// figure names), or 1.
fn held_out_index(report: &DiagnosisReport, file: &str) -> usize {
    report
        .gap
        .per_log
        .iter()
        .position(|l| geoswim_output::diagnosis::short_name(&l.name) == file)
        .map_or(1, |i| i + 1)
}

fn page(body: &str, verdict: &str, found: bool) -> String {
    let class = if found { "ok" } else { "bad" };
    format!(
        "<!doctype html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">\
         <meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\
         <title>geoswim demo</title><style>\
         body{{font-family:'DejaVu Sans',sans-serif;max-width:1280px;margin:auto;padding:0 1.2em 3em;line-height:1.5;color:#222}}\
         h1{{margin-bottom:0.2em}} h2{{margin-top:2.2em;border-bottom:1px solid #ccc}}\
         .grid{{display:grid;grid-template-columns:repeat(auto-fill,minmax(520px,1fr));gap:1.4em 1.2em;align-items:start}}\
         figure{{margin:0}} img{{width:100%;height:auto;border:1px solid #ddd;display:block}}\
         figcaption{{font-size:0.92em;color:#333;margin-top:0.3em}} code{{background:#f3f3f3;padding:0 0.2em}}\
         nav.toc{{background:#f7f7f7;border:1px solid #ddd;padding:0.4em 1.2em;margin:1em 0}}\
         nav.toc ol{{margin:0.3em 0;padding-left:1.4em}} nav.toc li{{margin:0.15em 0}}\
         .ok{{background:#e6f4ea;padding:0.6em;border-left:4px solid #1b7f3b}}\
         .bad{{background:#fdecea;padding:0.6em;border-left:4px solid #b3261e}}\
         </style></head><body>\
         <h1>geoswim demo</h1>\
         <p>Geometric mechanics of drag-dominated swimmers, from built-in data, in one run of \
         <code>geoswim demo</code>. Convention throughout: <strong>ξ = −A(α) α̇</strong>, body \
         velocity ξ = (x, y, θ) in the base frame, shape α in rad per body length, lengths in \
         body lengths. Summary of the run: <a href=\"demo.json\">demo.json</a>.</p>\
         <p class=\"{class}\">{}</p>\
         <nav class=\"toc\"><b>Contents</b><ol>\
         <li><a href=\"#presets\">Three swimmers: connections, curvatures, metrics, shape spaces</a> \
         (<a href=\"#preset-purcell\">purcell</a>, <a href=\"#preset-serpenoid\">serpenoid</a>, \
         <a href=\"#preset-piecewise\">piecewise</a>)</li>\
         <li><a href=\"#optimal\">The most efficient gait of the piecewise swimmer</a>: the loop \
         on DA, the animation, a race, trajectories</li>\
         <li><a href=\"#robot\">A synthetic soft-snake robot</a> with a withheld elongation</li>\
         <li><a href=\"#empirical\">Its empirical connection</a> from the logs</li>\
         <li><a href=\"#diagnosis\">The diagnosis</a>: before/after body velocities, where the gap \
         lies, <a href=\"diagnosis/report.html\">the full report</a></li></ol></nav>\
         {body}</body></html>\n",
        esc(verdict)
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn optimal_text_follows_the_sign_of_the_travel() {
        for (e, toward, moves, not) in [
            (-0.15, "−x", "x falls", "x grows"),
            (0.15, "+x", "x grows", "x falls"),
        ] {
            let s = json!({"efficiency_x": e, "displacement_optimal": [e, 0.0, 0.0],
                           "cost": 1.0, "status": "converged", "iterations": 3});
            let mut html = String::new();
            html_optimal(&mut html, &s);
            assert!(html.contains(&format!("towards {toward}")), "{html}");
            assert!(html.contains(moves) && !html.contains(not), "{e}: {html}");
        }
    }
}
