//! `geoswim simulate` (docs/interfaces.md §3).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_core::{
    BodySimulationReport, GaitReport, GaitValues, SimulationReport, SimulationSettings, System,
    analyze_gait,
};
use serde_json::{Value, json};

use rayon::prelude::*;

use crate::atomic::write_atomic;
use crate::commands::{create_out_dir, write_json};
use crate::coords_args::CoordsArgs;
use crate::gait_args::GaitArgs;
use crate::plot;
use crate::system_args::SystemArgs;

/// Simulate a gait: net displacement, BVI, corrected BVI, cost and efficiency.
///
/// A circle is alpha(t) = c + R (cos 2 pi t, sin 2 pi t), t in [0, 1):
/// counter-clockwise from angle 0. `displacement` is g(1) from g(0) = identity in
/// the system's base frame; `displacement_optimal` the same in minimum-perturbation
/// coordinates, which `efficiency` (displacement per metric path length) uses.
#[derive(Debug, Args)]
pub struct SimulateCommand {
    #[command(flatten)]
    system: SystemArgs,
    #[command(flatten)]
    gait: GaitArgs,
    #[command(flatten)]
    coords: CoordsArgs,
    /// Number of periods to simulate.
    #[arg(long, default_value_t = 1)]
    periods: usize,
    /// Absolute tolerance of displacement, BVI and cost.
    #[arg(long, default_value_t = 1e-10)]
    tolerance: f64,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Directory for simulation.json and trajectory.csv.
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// Also draw the gait on the CCFs and metric ellipses in the metric-stretched shape space
    /// (*_stretched.png/svg; docs/stretch.md) and write its node positions (stretch.csv).
    #[arg(long, requires = "out")]
    stretch: bool,
    /// With --system empirical.npz (a data-defined system, written by `geoswim empirical`):
    /// the system (NAME|FILE.toml) whose power metric gives the cost; default the identity.
    /// The coordinates' domain defaults to the largest rectangle of the data's support; the
    /// archive's run writes simulation.json only.
    #[arg(long, value_name = "NAME|FILE.toml")]
    metric: Option<String>,
}

/// The JSON object of docs/interfaces.md §3 for a report, without `coords` and `periods`: the
/// serialisation of [`GaitValues`] (a whole simulation is a [`SimulationReport`]).
pub fn report_json(system_name: &str, gait: &geoswim_core::Gait, r: &GaitReport) -> Value {
    json!(GaitValues::new(system_name, gait, r))
}

impl SimulateCommand {
    /// Runs the command.
    pub fn run(&self) -> Result<()> {
        if crate::empirical_system::is_empirical(&self.system.system) {
            return self.run_empirical();
        }
        if self.metric.is_some() {
            bail!("--metric applies to a data-defined system (--system empirical.npz) only");
        }
        let system = self.system.system()?;
        let gait = self.gait.gait()?;
        let settings = SimulationSettings {
            tolerance: self.tolerance,
            periods: self.periods,
            ..Default::default()
        };
        if system.n_shapes() != 2 {
            return self.run_body_frame(&system, &gait, &settings);
        }
        let coords = self.coords.build(&system)?;
        let report = analyze_gait(&system, &coords, &gait, &settings)
            .with_context(|| format!("simulating the gait on '{}'", system.name()))?;
        let value = serde_json::to_value(SimulationReport::new(
            system.name(),
            &gait,
            &report,
            &coords,
            self.periods,
        ))?;
        if self.json {
            crate::print_json(&value)?;
        } else {
            let d = &report.body.displacement;
            eprintln!(
                "{}: displacement ({:.6}, {:.6}, {:.6}), cost {:.6}, efficiency x {:.6}",
                system.name(),
                d.x,
                d.y,
                d.z,
                report.body.cost,
                report.efficiency.x
            );
        }
        if let Some(dir) = &self.out {
            write_simulation_with(&system, &coords, &gait, &report, &value, dir, self.stretch)?;
            eprintln!("wrote {}", dir.display());
        }
        Ok(())
    }
}

impl SimulateCommand {
    /// A system with m ≠ 2 shape variables: the body frame ([`BodySimulationReport`]) and the
    /// m-D optimal coordinates (commands/simulate_nd.rs); `--out` writes simulation.json,
    /// trajectory.csv (`t, x, y, theta, xi_x, xi_y, xi_theta, alpha1 … alpham, x_optimal,
    /// y_optimal, theta_optimal`), system.toml, the x–y trajectory and the gait's projection
    /// on every coordinate plane (`gait_alpha<i><j>.png/svg`).
    fn run_body_frame(
        &self,
        system: &System,
        gait: &geoswim_core::Gait,
        settings: &SimulationSettings,
    ) -> Result<()> {
        if self.stretch {
            bail!(
                "--stretch draws two shape variables; '{}' has {}",
                system.name(),
                system.n_shapes()
            );
        }
        let body = system
            .simulate(gait, settings)
            .with_context(|| format!("simulating the gait on '{}'", system.name()))?;
        let report =
            BodySimulationReport::new(system.name(), system.n_shapes(), gait, &body, self.periods);
        let mut value = serde_json::to_value(&report)?;
        let motion = crate::commands::simulate_nd::add_optimal(
            &mut value,
            system,
            &self.coords,
            gait,
            &body,
        )?;
        if self.json {
            crate::print_json(&value)?;
        } else {
            let d = &body.displacement;
            eprintln!(
                "{} ({} shape variables, base frame): displacement ({:.6}, {:.6}, {:.6}), cost {:.6}, efficiency x {:.6}",
                system.name(),
                system.n_shapes(),
                d.x,
                d.y,
                d.z,
                body.cost,
                report.efficiency.x
            );
        }
        if let Some(dir) = &self.out {
            write_body_simulation(system, gait, &body, Some(&motion.trajectory), &value, dir)?;
            eprintln!("wrote {}", dir.display());
        }
        Ok(())
    }
}

/// `simulate --out DIR` for m ≠ 2 ([`SimulateCommand`]'s body-frame run); `optimal`, the
/// pose g_opt(t) = β(α₀)⁻¹ g(t) β(α(t)) as (t, x, y, θ) at the trajectory's times
/// ([`geoswim_core::OptimalFrameMotion::trajectory`]), adds the columns `x_optimal,
/// y_optimal, theta_optimal` after the shape.
pub fn write_body_simulation(
    system: &System,
    gait: &geoswim_core::Gait,
    body: &geoswim_core::Simulation,
    optimal: Option<&[[f64; 4]]>,
    value: &Value,
    dir: &std::path::Path,
) -> Result<()> {
    create_out_dir(dir)?;
    write_json(&dir.join("simulation.json"), value)?;
    let m = system.n_shapes();
    let mut header: Vec<String> = ["t", "x", "y", "theta", "xi_x", "xi_y", "xi_theta"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    header.extend((1..=m).map(|i| format!("alpha{i}")));
    if let Some(opt) = optimal {
        if opt.len() != body.trajectory.len() {
            anyhow::bail!(
                "the optimal-coordinate trajectory has {} samples, the simulation {}",
                opt.len(),
                body.trajectory.len()
            );
        }
        header.extend(["x_optimal", "y_optimal", "theta_optimal"].map(String::from));
    }
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(&header)?;
    for (k, b) in body.trajectory.iter().enumerate() {
        let xi = body_velocity(system, gait, b[0])?;
        let (alpha, _) = gait.sample(b[0]);
        let row: Vec<f64> = [b[0], b[1], b[2], b[3], xi[0], xi[1], xi[2]]
            .into_iter()
            .chain(alpha)
            .chain(optimal.into_iter().flat_map(|o| o[k][1..].to_vec()))
            .collect();
        csv.write_record(row.iter().map(|v| format!("{v:.17e}")))?;
    }
    write_atomic(
        &dir.join("trajectory.csv"),
        &csv.into_inner().context("cannot finish the CSV table")?,
    )?;
    write_atomic(&dir.join("system.toml"), system.spec().to_toml().as_bytes())?;
    write_trajectory_plot(&system.name(), &[(&body.trajectory, "base frame")], dir)?;
    write_gait_projections(system, gait, dir)?;
    Ok(())
}

/// `trajectory.png` and `.svg`: the (x, y) path of each (trajectory of (t, x, y, θ) rows,
/// label) in `tracks`, at equal scales.
fn write_trajectory_plot(
    name: &str,
    tracks: &[(&[[f64; 4]], &str)],
    dir: &std::path::Path,
) -> Result<()> {
    let trajectory = plot::LinePlot {
        series: tracks
            .iter()
            .map(|(traj, label)| plot::Series {
                points: traj.iter().map(|p| [p[1], p[2]]).collect(),
                label: label.to_string(),
                markers: false,
            })
            .collect(),
        title: format!("{name}: body-frame position over the gait"),
        x_label: "x (body lengths)".into(),
        y_label: "y (body lengths)".into(),
        equal_aspect: true,
    };
    for ext in ["png", "svg"] {
        plot::line_plot(&trajectory, &dir.join(format!("trajectory.{ext}")))?;
    }
    Ok(())
}

/// The gait's projection on every coordinate plane (αᵢ, αⱼ), i < j, as
/// `gait_alpha<i><j>.png/svg` (1-based indices).
pub fn write_gait_projections(
    system: &System,
    gait: &geoswim_core::Gait,
    dir: &std::path::Path,
) -> Result<()> {
    let m = system.n_shapes();
    let unit = if plot::joint_angles(system) {
        "rad"
    } else {
        "rad / body length"
    };
    let samples: Vec<Vec<f64>> = (0..=400).map(|k| gait.sample(k as f64 / 400.0).0).collect();
    for i in 0..m {
        for j in i + 1..m {
            let p = plot::LinePlot {
                series: vec![plot::Series {
                    points: samples.iter().map(|a| [a[i], a[j]]).collect(),
                    label: "gait".into(),
                    markers: false,
                }],
                title: format!(
                    "{}: the gait projected on (α{}, α{})",
                    system.name(),
                    i + 1,
                    j + 1
                ),
                x_label: format!("α{} ({unit})", i + 1),
                y_label: format!("α{} ({unit})", j + 1),
                equal_aspect: true,
            };
            for ext in ["png", "svg"] {
                plot::line_plot(&p, &dir.join(format!("gait_alpha{}{}.{ext}", i + 1, j + 1)))?;
            }
        }
    }
    Ok(())
}

impl SimulateCommand {
    /// `--system empirical.npz`: the gait on the data-defined system (body and optimal
    /// coordinates, cBVI, cost of `--metric`), simulation.json only.
    fn run_empirical(&self) -> Result<()> {
        if self.stretch {
            bail!("--stretch needs a physical system, not an empirical archive");
        }
        let (model, coords) = crate::empirical_system::model_and_coords(
            &self.system,
            &self.coords,
            self.metric.as_deref(),
        )?;
        let crate::empirical_system::Model::Empirical(field) = &model else {
            bail!(
                "--system {} is not an empirical archive",
                self.system.system
            );
        };
        let gait = self.gait.gait()?;
        let settings = SimulationSettings {
            tolerance: self.tolerance,
            periods: self.periods,
            ..Default::default()
        };
        let name = model.name();
        let report = geoswim_core::analyze_gait_with(field, &coords, &gait, &settings)
            .with_context(|| format!("simulating the gait on '{name}' ({})", self.system.system))?;
        let value = serde_json::to_value(
            SimulationReport::new(name.clone(), &gait, &report, &coords, self.periods)
                .with_support(field.describe_support()),
        )?;
        if self.json {
            crate::print_json(&value)?;
        } else {
            let d = &report.body.displacement;
            eprintln!(
                "{name}: displacement ({:.6}, {:.6}, {:.6}), cost {:.6}, efficiency x {:.6}",
                d.x, d.y, d.z, report.body.cost, report.efficiency.x
            );
        }
        if let Some(dir) = &self.out {
            create_out_dir(dir)?;
            write_json(&dir.join("simulation.json"), &value)?;
            eprintln!("wrote {}", dir.display());
        }
        Ok(())
    }
}

/// Columns of the trajectory CSVs (body and optimal coordinates, per sample time), then
/// the body velocity ξ(t) = −A(α(t)) α̇(t) in the base frame ([`body_velocity`]; body
/// lengths and radians per period, t in periods).
pub const TRAJECTORY_COLUMNS: [&str; 10] = [
    "t",
    "x",
    "y",
    "theta",
    "x_optimal",
    "y_optimal",
    "theta_optimal",
    "xi_x",
    "xi_y",
    "xi_theta",
];

/// The body velocity ξ(t) = −A(α(t)) α̇(t) of `gait` at time `t` (periods), in the base
/// frame of `system`: the rates of the pose g(t) = (x, y, θ) seen from the body,
/// ẋ = cos θ ξ_x − sin θ ξ_y, ẏ = sin θ ξ_x + cos θ ξ_y, θ̇ = ξ_θ.
pub fn body_velocity(
    system: &geoswim_core::System,
    gait: &geoswim_core::Gait,
    t: f64,
) -> Result<[f64; 3]> {
    let (alpha, rate) = gait.sample(t);
    let a = system
        .connection(&alpha)
        .with_context(|| format!("the local connection at t = {t} (α = {alpha:?})"))?;
    let xi = -(a * nalgebra::DVector::from_vec(rate));
    Ok([xi[0], xi[1], xi[2]])
}

/// Writes `simulation.json` (`value`), `trajectory.csv`, `system.toml` and the plots (x–y
/// trajectory, optimal-coordinate CCFs with the gait) of a simulated gait into `dir`.
pub fn write_simulation(
    system: &geoswim_core::System,
    coords: &geoswim_core::OptimalCoordinates,
    gait: &geoswim_core::Gait,
    report: &GaitReport,
    value: &Value,
    dir: &std::path::Path,
) -> Result<()> {
    write_simulation_with(system, coords, gait, report, value, dir, false)
}

/// [`write_simulation`], with the stretched figures and `stretch.csv` when `stretch`
/// (`simulation.json` then also holds the embedding's isometry numbers under `stretch`).
pub fn write_simulation_with(
    system: &geoswim_core::System,
    coords: &geoswim_core::OptimalCoordinates,
    gait: &geoswim_core::Gait,
    report: &GaitReport,
    value: &Value,
    dir: &std::path::Path,
    stretch: bool,
) -> Result<()> {
    create_out_dir(dir)?;
    write_json(&dir.join("simulation.json"), value)?;
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record(TRAJECTORY_COLUMNS)?;
    for (b, o) in report
        .body
        .trajectory
        .iter()
        .zip(&report.optimal.trajectory)
    {
        let xi = body_velocity(system, gait, b[0])?;
        csv.write_record(
            [
                b[0], b[1], b[2], b[3], o[1], o[2], o[3], xi[0], xi[1], xi[2],
            ]
            .iter()
            .map(|v| format!("{v:.17e}")),
        )?;
    }
    write_atomic(
        &dir.join("trajectory.csv"),
        &csv.into_inner().context("cannot finish the CSV table")?,
    )?;
    write_atomic(&dir.join("system.toml"), system.spec().to_toml().as_bytes())?;
    let stretch_json = write_plots(system, coords, gait, report, dir, stretch)?;
    if let Some(s) = stretch_json {
        let mut value = value.clone();
        value["stretch"] = s;
        write_json(&dir.join("simulation.json"), &value)?;
    }
    Ok(())
}

/// The x–y trajectory and the optimal-coordinate CCF with the gait drawn on it; with
/// `stretch`, also in the stretched shape space (returns its isometry numbers).
fn write_plots(
    system: &System,
    coords: &geoswim_core::OptimalCoordinates,
    gait: &geoswim_core::Gait,
    report: &GaitReport,
    dir: &std::path::Path,
    stretch: bool,
) -> Result<Option<Value>> {
    let name = system.name();
    write_trajectory_plot(
        &name,
        &[
            (&report.body.trajectory, "base frame"),
            (&report.optimal.trajectory, "optimal coordinates"),
        ],
        dir,
    )?;
    // DA_opt on a grid over the coordinates' domain, with the gait on top
    let n = 41;
    let grid = geoswim_core::ShapeGrid::uniform_ranges(n, &coords.domain())?;
    let (ax1, ax2) = (grid.axes()[0].clone(), grid.axes()[1].clone());
    let values: Vec<geoswim_core::Result<nalgebra::Vector3<f64>>> = (0..n * n)
        .into_par_iter()
        .map(|k| coords.ccf(&[ax1[k / n], ax2[k % n]]))
        .collect();
    let mut ccf = Vec::with_capacity(n * n);
    for v in values {
        ccf.push(v?);
    }
    let path = plot::Curve {
        points: plot::gait_points(gait, 400),
        label: "gait".into(),
        closed: true,
    };
    for (c, (row, sym)) in [("x", "x"), ("y", "y"), ("theta", "θ")].iter().enumerate() {
        let vals: Vec<f64> = ccf.iter().map(|v| v[c]).collect();
        let title = format!("{name}: DA_{sym} in optimal coordinates, with the gait");
        let heat = plot::HeatmapField {
            x: &ax1,
            y: &ax2,
            values: &vals,
            title: &title,
            x_label: plot::shape_axis_labels(system)[0],
            y_label: plot::shape_axis_labels(system)[1],
            colour_label: &format!("DA_{sym}"),
        };
        for ext in ["png", "svg"] {
            plot::heatmap_with_paths(
                &heat,
                std::slice::from_ref(&path),
                &dir.join(format!("ccf_optimal_{row}.{ext}")),
            )?;
        }
    }
    if !stretch {
        return Ok(None);
    }
    let e = crate::stretch_figures::embedding(system, &coords.domain(), n)?;
    crate::stretch_figures::write_csv(&e, dir)?;
    let metrics: Vec<geoswim_core::Result<nalgebra::DMatrix<f64>>> = (0..n * n)
        .into_par_iter()
        .map(|k| system.metric(&[ax1[k / n], ax2[k % n]]))
        .collect();
    let mut metric = Vec::with_capacity(4 * n * n);
    for m in metrics {
        let m = m?;
        metric.extend([m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]]);
    }
    let flat_ccf: Vec<f64> = ccf.iter().flat_map(|v| [v.x, v.y, v.z]).collect();
    let fields = crate::stretch_figures::GridFields {
        connection: &[],
        metric: &metric,
        ccf: &flat_ccf,
        ccf_name: "DA_opt",
        ccf_stem: "ccf_optimal",
    };
    crate::stretch_figures::draw_fields(system, &e, &fields, std::slice::from_ref(&path), dir)?;
    Ok(Some(crate::stretch_figures::quality_json(&e)))
}
