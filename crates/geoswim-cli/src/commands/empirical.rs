//! `geoswim empirical` (docs/interfaces.md §6): the local connection regressed from motion capture.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_core::System;
use geoswim_datadriven::empirical::{
    EmpiricalConnection, EmpiricalOptimal, EmpiricalSettings, HoldoutSettings, Neighbourhood,
    Samples, Support, predict_holdout,
};
use geoswim_datadriven::empirical_report::{
    ArrayData, EmpiricalSummary, HoldoutReport, ModelFields, analyse,
};
use geoswim_datadriven::import::ImportOptions;
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::trial::{Trial, TrialOptions, load_trial};
use serde_json::Value;

use crate::atomic::write_atomic;
use crate::npz::NpzWriter;
use crate::plot;
use crate::system_args::{SystemArgs, parse_list};

/// Regress the local connection from motion-capture logs (docs/physics.md §5, docs/empirical.md).
///
/// The default estimator (smooth) fits A(α) as tensor-product cubic splines with a roughness
/// penalty chosen by blocked cross-validation; the rcond-adaptive kNN six-term regression is
/// reported beside it (`*_knn` arrays). Nodes without enough independent samples are masked.
/// Standard errors include the serial correlation of neighbouring frames. With --system the
/// model's A and CCF are drawn beside the empirical ones; with --holdout the fit predicts
/// another log's body velocity with ±2σ prediction intervals.
#[derive(Debug, Args)]
pub struct EmpiricalCommand {
    /// Logs to fit (geoswim MCAP, or any format `geoswim convert` reads).
    #[arg(long = "data", value_name = "LOG.mcap", required = true, num_args = 1..)]
    data: Vec<PathBuf>,
    /// Grid nodes per axis.
    #[arg(long, default_value_t = 21)]
    grid: usize,
    /// Grid range LO,HI (both axes) or LO1,HI1,LO2,HI2; default: the samples' bounding box.
    #[arg(long, value_name = "LO,HI", allow_hyphen_values = true)]
    range: Option<String>,
    /// rcond threshold τ of the shape-velocity Gram matrix.
    #[arg(long, default_value_t = 0.7)]
    rcond: f64,
    /// Smallest neighbourhood.
    #[arg(long, default_value_t = 6)]
    k_min: usize,
    /// Largest neighbourhood radius (default: the grid spacing).
    #[arg(long)]
    max_radius: Option<f64>,
    /// smooth (penalised splines, default; kNN reported beside it), knn (rcond-adaptive) or
    /// window (the reference program's fixed square window).
    #[arg(long, default_value = "smooth")]
    method: String,
    /// Rig file overriding the logs' `geoswim.rig` records.
    #[arg(long, value_name = "FILE.toml")]
    rig: Option<PathBuf>,
    /// Accept known, harmless deviations of a recording from its format, as
    /// `geoswim convert --lenient` does (a Motive CSV whose time column disagrees with
    /// frame / rate: the frame numbers decide, with a warning).
    #[arg(long)]
    lenient: bool,
    /// A model to compare with (its base frame is the body frame measured).
    #[arg(long, value_name = "NAME|FILE.toml")]
    system: Option<String>,
    /// A log held out of the fit whose body velocity the fit predicts.
    #[arg(long, value_name = "LOG.mcap")]
    holdout: Option<PathBuf>,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
}

const ROWS: [&str; 3] = ["x", "y", "theta"];
const SYMBOLS: [&str; 3] = ["x", "y", "θ"];

impl EmpiricalCommand {
    fn settings(&self) -> Result<EmpiricalSettings> {
        let range = match &self.range {
            None => None,
            Some(text) => {
                let v = parse_list(text, "--range")?;
                match v.len() {
                    2 => Some([(v[0], v[1]), (v[0], v[1])]),
                    4 => Some([(v[0], v[1]), (v[2], v[3])]),
                    n => bail!("--range expects LO,HI or LO1,HI1,LO2,HI2, got {n} numbers"),
                }
            }
        };
        let neighbourhood = match self.method.as_str() {
            "knn" | "smooth" => Neighbourhood::AdaptiveKnn,
            "window" => Neighbourhood::SquareWindow { factor: 0.9 },
            other => bail!("--method takes smooth, knn or window, not '{other}'"),
        };
        Ok(EmpiricalSettings {
            grid: self.grid,
            range,
            rcond: self.rcond,
            k_min: self.k_min,
            max_radius: self.max_radius,
            neighbourhood,
            ..Default::default()
        })
    }

    /// Runs the command.
    pub fn run(&self) -> Result<()> {
        let settings = self.settings()?;
        let system = match &self.system {
            Some(name) => Some(SystemArgs::named(name).system()?),
            None => None,
        };
        let rig = match &self.rig {
            Some(p) => Some(Rig::from_toml_file(p)?),
            None => None,
        };
        let spinner = crate::progress::spinner("loading the logs and fitting the connection");
        let import = ImportOptions {
            lenient: self.lenient,
            ..Default::default()
        };
        let summary = empirical_to_dir_with(
            &self.data,
            &settings,
            self.method == "smooth",
            rig,
            &import,
            system.as_ref(),
            self.holdout.as_deref(),
            &self.out,
        );
        spinner.finish_and_clear();
        let summary = summary?;
        if self.json {
            crate::print_json(&summary)?;
        } else {
            eprintln!(
                "{} samples, {} of {} nodes supported; wrote {}",
                summary["samples"],
                summary["supported"],
                summary["grid"]["points"]
                    .as_u64()
                    .unwrap_or_else(|| summary["grid"]["nodes"].as_u64().unwrap_or(0).pow(2)),
                self.out.display()
            );
        }
        Ok(())
    }
}

/// Fits the empirical connection to the logs `data` with `settings` and writes
/// `empirical.npz`, `empirical.json` and the plots into `out`; with `system`, the model's
/// fields and a comparison; with `holdout`, the prediction of that log's body velocity.
/// `rig` overrides the logs' rig records. The smooth estimator gives the fields, the kNN one
/// (`settings`) is reported beside it. Returns the summary (`empirical.json`).
pub fn empirical_to_dir(
    data: &[PathBuf],
    settings: &EmpiricalSettings,
    rig: Option<Rig>,
    system: Option<&System>,
    holdout_log: Option<&Path>,
    out: &Path,
) -> Result<Value> {
    let import = ImportOptions::default();
    empirical_to_dir_with(data, settings, true, rig, &import, system, holdout_log, out)
}

/// [`empirical_to_dir`], with the smooth estimator (`smooth`) or only the local one of
/// `settings`, reading non-MCAP recordings with `import` (e.g. `lenient`).
#[allow(clippy::too_many_arguments)]
pub fn empirical_to_dir_with(
    data: &[PathBuf],
    settings: &EmpiricalSettings,
    smooth: bool,
    rig: Option<Rig>,
    import: &ImportOptions,
    system: Option<&System>,
    holdout_log: Option<&Path>,
    out: &Path,
) -> Result<Value> {
    let mut options = TrialOptions {
        rig,
        import: import.clone(),
        ..Default::default()
    };
    if let Some(s) = system {
        options.motion.base_frame = s.spec().base_frame;
    }
    let trials: Vec<Trial> = data
        .iter()
        .map(|p| load_trial(p, &options).with_context(|| format!("loading {}", p.display())))
        .collect::<Result<_>>()?;
    if let Some(m) = trials.first().map(|t| t.motion.n_shape).filter(|&m| m != 2) {
        // m ≠ 2: the kNN regression in m dimensions (commands/empirical_nd.rs)
        return crate::commands::empirical_nd::write(
            &trials,
            m,
            settings,
            smooth,
            system,
            holdout_log.map(|h| (h, &options)),
            out,
        );
    }
    let analysis = analyse(&trials, settings, smooth, system)?;
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    let mut npz = NpzWriter::new();
    for a in analysis.arrays() {
        match &a.data {
            ArrayData::F64(v) => npz.add(&a.name, &a.shape, v)?,
            ArrayData::Bool(v) => npz.add_bool(&a.name, &a.shape, v)?,
        }
    }
    npz.write(&out.join("empirical.npz"))?;
    let (fit, mut summary) = (&analysis.fit, analysis.summary.clone());
    let mut files = vec!["empirical.npz".to_string(), "empirical.json".to_string()];
    files.extend(draw(
        fit,
        &analysis.samples,
        system.zip(analysis.model.as_ref()),
        out,
    )?);
    if let (Some(s), Some(model)) = (system, &analysis.model) {
        let optimal = (analysis.smooth.as_ref())
            .and_then(|a| a.optimal.as_ref())
            .and_then(|(o, m)| Some(o).zip(m.as_ref()));
        files.extend(draw_comparison(fit, s, model, optimal, out)?);
    }
    if let Some((advice, gait)) = &analysis.advice {
        eprintln!("{}", advice["message"].as_str().unwrap_or_default());
        write_atomic(
            &out.join("excitation_gait.toml"),
            crate::commands::optimize::gait_toml(gait)?.as_bytes(),
        )?;
        files.push("excitation_gait.toml".to_string());
    }
    if let Some(h) = holdout_log {
        let trial = load_trial(h, &options)
            .with_context(|| format!("loading the held-out log {}", h.display()))?;
        let smooth_fit = analysis.smooth.as_ref().map(|a| &a.fit);
        let p = predict_holdout(fit, smooth_fit, &trial.motion, &HoldoutSettings::default())
            .with_context(|| format!("predicting the held-out log {}", h.display()))?;
        let draws = Some(p.settings.draws);
        summary.holdout = Some(HoldoutReport::new(&trial.path, &p, draws));
        write_holdout_npz(&p, &out.join("holdout.npz"))?;
        files.push("holdout.npz".into());
        files.extend(plot::holdout_figures(&p, out, "png")?);
    }
    write_summary(summary, files, out)
}

/// Writes `summary` with `files` as `out/empirical.json` and returns it as JSON.
pub(crate) fn write_summary(
    mut summary: EmpiricalSummary,
    files: Vec<String>,
    out: &Path,
) -> Result<Value> {
    summary.files = files;
    let text = serde_json::to_string_pretty(&summary)?;
    write_atomic(&out.join("empirical.json"), text.as_bytes())?;
    Ok(serde_json::to_value(&summary)?)
}

/// holdout.npz: the per-frame arrays of a held-out prediction (NaN: none).
pub(crate) fn write_holdout_npz(
    p: &geoswim_datadriven::empirical::HoldoutPrediction,
    path: &Path,
) -> Result<()> {
    let n = p.time.len();
    let a3 = |v: &[[f64; 3]]| -> Vec<f64> { v.iter().flatten().copied().collect() };
    let mut npz = NpzWriter::new();
    npz.add("time", &[n], &p.time)?;
    npz.add("measured_velocity", &[n, 3], &a3(&p.measured_velocity))?;
    npz.add("predicted_velocity", &[n, 3], &a3(&p.predicted_velocity))?;
    npz.add("velocity_sd", &[n, 3], &a3(&p.velocity_sd))?;
    npz.add("measured_pose", &[n, 3], &a3(&p.measured_pose))?;
    npz.add("predicted_pose", &[n, 3], &a3(&p.predicted_pose))?;
    npz.add("pose_sd", &[n, 3], &a3(&p.pose_sd))?;
    npz.add(
        "run",
        &[n],
        &p.run.iter().map(|&r| r as f64).collect::<Vec<_>>(),
    )?;
    npz.write(path)
}

/// compare_A_{x,y,theta}.png and compare_ccf_{x,y,theta}.png: the data beside the model on
/// one colour scale, body coordinates on top, optimal coordinates below (thesis figs 4.6–4.7).
fn draw_comparison(
    fit: &EmpiricalConnection,
    system: &System,
    model: &ModelFields,
    optimal: Option<(&EmpiricalOptimal, &ModelFields)>,
    dir: &Path,
) -> Result<Vec<String>> {
    let name = system.name();
    let titles = [
        format!(
            "data, body coordinates ({} supported nodes)",
            fit.n_supported()
        ),
        format!("model {name}, body coordinates"),
        "data, optimal coordinates".to_string(),
        format!("model {name}, optimal coordinates"),
    ];
    // A (3 × 2) and DA (3) per node of each panel
    let fit_a: Vec<[[f64; 2]; 3]> = fit.nodes.iter().map(|n| n.a).collect();
    let fit_ccf: Vec<[f64; 3]> = fit.nodes.iter().map(|n| n.ccf()).collect();
    let mut sources = vec![(&fit_a[..], &fit_ccf[..]), (&model.a[..], &model.ccf[..])];
    if let Some((o, m)) = optimal {
        sources.extend([(&o.a[..], &o.ccf[..]), (&m.a[..], &m.ccf[..])]);
    }
    let mut files = Vec::new();
    for (r, (row, sym)) in ROWS.iter().zip(SYMBOLS).enumerate() {
        let arrows: Vec<[Vec<f64>; 2]> = sources
            .iter()
            .map(|(a, _)| [0, 1].map(|c| a.iter().map(|a| -a[r][c]).collect()))
            .collect();
        let panels = (arrows.iter().zip(&titles))
            .map(|([u, v], title)| plot::VectorPanel { title, u, v })
            .collect();
        let title = format!("−A_{sym} row: data and model on one colour scale");
        let file = format!("compare_A_{row}.png");
        plot::quiver_panels(&panels_of(fit, panels, &title, "|A row|"), &dir.join(&file))?;
        files.push(file);
        let ccf: Vec<Vec<f64>> = sources
            .iter()
            .map(|(_, d)| d.iter().map(|d| d[r]).collect())
            .collect();
        let panels = (ccf.iter().zip(&titles))
            .map(|(values, title)| plot::ScalarPanel { title, values })
            .collect();
        let title = format!("constraint curvature DA_{sym}: data and model on one colour scale");
        let file = format!("compare_ccf_{row}.png");
        let colour = format!("DA_{sym}");
        plot::heatmap_panels(&panels_of(fit, panels, &title, &colour), &dir.join(&file))?;
        files.push(file);
    }
    Ok(files)
}

/// The panels `panels` over the nodes of `fit`, two per row.
fn panels_of<'a, P>(
    fit: &'a EmpiricalConnection,
    panels: Vec<P>,
    title: &'a str,
    colour_label: &'a str,
) -> plot::Panels<'a, P> {
    plot::Panels {
        x: &fit.alpha1,
        y: &fit.alpha2,
        panels,
        columns: 2,
        title,
        x_label: XL,
        y_label: YL,
        colour_label,
    }
}

fn draw(
    fit: &EmpiricalConnection,
    samples: &Samples,
    model: Option<(&System, &ModelFields)>,
    dir: &Path,
) -> Result<Vec<String>> {
    let (ax1, ax2) = (&fit.alpha1, &fit.alpha2);
    let mut files = Vec::new();
    // −A's rows and DA of the data and of the model
    let fit_a: Vec<[[f64; 2]; 3]> = fit.nodes.iter().map(|n| n.a).collect();
    let fit_ccf: Vec<[f64; 3]> = fit.nodes.iter().map(|n| n.ccf()).collect();
    let what = format!("{} samples", fit.n_samples);
    let mut sources = vec![("empirical", what, &fit_a[..], &fit_ccf[..])];
    if let Some((system, m)) = model {
        sources.push(("model", system.name(), &m.a[..], &m.ccf[..]));
    }
    for (r, (row, sym)) in ROWS.iter().zip(SYMBOLS).enumerate() {
        for (kind, what, a, d) in &sources {
            let [u, v] = [0, 1].map(|c| a.iter().map(|a| -a[r][c]).collect::<Vec<f64>>());
            let title = format!("{kind} −A_{sym} row ({what})");
            let name = format!("{kind}_A_{row}.png");
            let arrows = Figure::Arrows(&u, &v);
            files.push(figure(fit, arrows, [&title, "|A row|"], dir, name)?);
            let values: Vec<f64> = d.iter().map(|d| d[r]).collect();
            let labels = [
                &format!("{kind} constraint curvature DA_{sym}"),
                &format!("DA_{sym}"),
            ];
            let name = format!("{kind}_ccf_{row}.png");
            let heat = Figure::Heat(&values, false);
            files.push(figure(fit, heat, labels.map(String::as_str), dir, name)?);
            if *kind == "empirical" {
                let se: Vec<f64> = fit
                    .nodes
                    .iter()
                    .map(|n| n.stderr[r][0].hypot(n.stderr[r][1]))
                    .collect();
                let title = format!("standard error of A_{sym} (hatched: unsupported)");
                let name = format!("stderr_{row}.png");
                let heat = Figure::Heat(&se, true);
                files.push(figure(fit, heat, [&title, "stderr"], dir, name)?);
            }
        }
    }
    // Support: the neighbourhood size, with the sampled shapes and a few neighbourhoods drawn over it.
    let k: Vec<f64> = fit
        .nodes
        .iter()
        .map(|n| {
            if n.support == Support::Supported {
                n.k as f64
            } else {
                f64::NAN
            }
        })
        .collect();
    let step = (samples.len() / 4000).max(1);
    let mut curves = vec![plot::Curve {
        points: samples.alpha.iter().step_by(step).copied().collect(),
        label: "samples (shape path)".into(),
        closed: false,
    }];
    let n2 = fit.alpha2.len();
    for (i, j) in [
        (fit.alpha1.len() / 4, n2 / 4),
        (fit.alpha1.len() / 2, n2 / 2),
        (3 * fit.alpha1.len() / 4, 3 * n2 / 4),
    ] {
        let node = fit.node(i, j);
        if node.support == Support::Supported {
            let c = [fit.alpha1[i], fit.alpha2[j]];
            curves.push(plot::Curve {
                points: (0..48)
                    .map(|t| {
                        let a = std::f64::consts::TAU * t as f64 / 48.0;
                        [c[0] + node.radius * a.cos(), c[1] + node.radius * a.sin()]
                    })
                    .collect(),
                label: format!("neighbourhood k = {}", node.k),
                closed: true,
            });
        }
    }
    let heat = plot::HeatmapField {
        x: ax1,
        y: ax2,
        values: &k,
        title: "support: neighbourhood size k (hatched: unsupported)",
        x_label: XL,
        y_label: YL,
        colour_label: "k",
    };
    plot::heatmap_sequential_with_paths(&heat, &curves, &dir.join("support.png"))?;
    files.push("support.png".into());
    let rc: Vec<f64> = fit.nodes.iter().map(|n| n.rcond).collect();
    let title = "rcond of the shape-velocity Gram matrix";
    let heat = Figure::Heat(&rc, true);
    files.push(figure(
        fit,
        heat,
        [title, "rcond"],
        dir,
        "rcond.png".into(),
    )?);
    Ok(files)
}

/// The axis labels of the figures.
const XL: &str = "α₁ (rad / body length)";
const YL: &str = "α₂ (rad / body length)";

/// A figure at the nodes of an estimate: arrows (u, v), or a heat map on a signed
/// (`false`) or sequential (`true`) colour scale.
enum Figure<'a> {
    Arrows(&'a [f64], &'a [f64]),
    Heat(&'a [f64], bool),
}

/// `name` in `dir`: `figure` at the nodes of `fit`, titled `labels[0]`, colour bar
/// `labels[1]`; returns `name`.
fn figure(
    fit: &EmpiricalConnection,
    figure: Figure<'_>,
    labels: [&str; 2],
    dir: &Path,
    name: String,
) -> Result<String> {
    let path = dir.join(&name);
    let (x, y) = (&fit.alpha1[..], &fit.alpha2[..]);
    let [title, colour_label] = labels;
    match figure {
        Figure::Arrows(u, v) => {
            let field = plot::QuiverField {
                x,
                y,
                u,
                v,
                title,
                x_label: XL,
                y_label: YL,
                colour_label,
            };
            plot::quiver(&field, &path)?;
        }
        Figure::Heat(values, sequential) => {
            let heat = plot::HeatmapField {
                x,
                y,
                values,
                title,
                x_label: XL,
                y_label: YL,
                colour_label,
            };
            if sequential {
                plot::heatmap_sequential(&heat, &path)?;
            } else {
                plot::heatmap(&heat, &path)?;
            }
        }
    }
    Ok(name)
}
