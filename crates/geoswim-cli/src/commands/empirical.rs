//! `geoswim empirical` (docs/interfaces.md §6): the local connection regressed from motion capture.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_core::OptimalCoordinates;
use geoswim_core::System;
use geoswim_datadriven::empirical::{
    EmpiricalConnection, EmpiricalField, EmpiricalOptimal, EmpiricalSettings, HoldoutSettings,
    Neighbourhood, OptimalSettings, Samples, SmoothConnection, SmoothSettings, Support,
    fit_empirical, fit_empirical_smooth, optimal_with_uncertainty, predict_holdout,
};
use geoswim_datadriven::import::ImportOptions;
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::trial::{Trial, TrialOptions, load_trial};
use serde_json::{Value, json};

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
    let samples = Samples::from_motions(trials.iter().map(|t| &t.motion))?;
    let local = fit_empirical(&samples, settings)?;
    let smooth_fit = if smooth {
        Some(fit_empirical_smooth(
            &samples,
            settings,
            &SmoothSettings::default(),
        )?)
    } else {
        None
    };
    let (fit, knn, model) = match &smooth_fit {
        Some((grid, model)) => (grid, Some(&local), Some(model)),
        None => (&local, None, None),
    };
    std::fs::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    let mut summary = summary_json(fit, &trials);
    summary["estimator"] = json!(if smooth {
        "smooth"
    } else {
        summary["settings"]["method"].as_str().unwrap_or("knn")
    });
    if let (Some(k), Some(m)) = (knn, model) {
        summary["smooth"] = json!({
            "segments": m.settings.segments, "folds": m.settings.folds,
            "block_frames": m.settings.block_frames, "blocks": m.n_blocks,
            "lambda": m.lambda, "cv_mse": m.cv_mse, "residual_rms": m.residual_rms,
            "variance_inflation": m.inflation,
            "domain": m.domain.as_str(), "windows": m.n_windows,
            "window_s": m.settings.window_s, "fit_residual_rms": m.fit_residual_rms,
        });
        summary["knn"] =
            json!({"supported": k.n_supported(), "min_effective": k.settings.min_effective});
    }
    // The data's optimal coordinates with bootstrap standard errors (smooth fit only), and the
    // model's on the same rectangle.
    let field = model
        .map(|m| EmpiricalField::new(m.clone(), fit, None))
        .transpose()?;
    if let Some(f) = &field {
        // The fit's own support (EmpiricalField::fit_support): the domain of the data-defined
        // system and of the optimal coordinates.
        summary["smooth"]["supported"] = json!(f.n_supported());
        summary["smooth"]["support"] = json!(f.describe_support());
    }
    let optimal = match &field {
        Some(f) => {
            let made = optimal_with_uncertainty(f, &OptimalSettings::default());
            match made {
                Ok(o) => Some(o),
                Err(e) => {
                    summary["optimal"] = json!({"error": e.to_string()});
                    None
                }
            }
        }
        None => None,
    };
    let model_optimal = match (&optimal, system) {
        (Some(o), Some(s)) => Some(model_optimal_fields(o, s)?),
        _ => None,
    };
    if let Some(o) = &optimal {
        summary["optimal"] = optimal_json(o);
    }
    write_npz(
        fit,
        knn,
        model,
        field.as_ref().map(|f| f.supported_mask()),
        system,
        optimal.as_ref(),
        model_optimal.as_ref(),
        &out.join("empirical.npz"),
    )?;
    let mut files = vec!["empirical.npz".to_string(), "empirical.json".to_string()];
    files.extend(draw(fit, &samples, system, out)?);
    if let Some(s) = system {
        summary["model_comparison"] = compare(fit, s)?;
        if let Some(k) = knn {
            summary["model_comparison_knn"] = compare(k, s)?;
        }
        if let (Some(o), Some(mo)) = (&optimal, &model_optimal) {
            summary["model_comparison_optimal"] = compare_optimal(o, mo, s);
        }
        files.extend(draw_comparison(
            fit,
            s,
            optimal.as_ref(),
            model_optimal.as_ref(),
            out,
        )?);
    }
    if let Some((advice, gait)) = geoswim_datadriven::empirical::excitation_advice(fit) {
        eprintln!("{}", advice["message"].as_str().unwrap_or_default());
        write_atomic(
            &out.join("excitation_gait.toml"),
            crate::commands::optimize::gait_toml(&gait)?.as_bytes(),
        )?;
        files.push("excitation_gait.toml".to_string());
        summary["advice"] = advice;
    }
    if let Some(h) = holdout_log {
        let trial = load_trial(h, &options)
            .with_context(|| format!("loading the held-out log {}", h.display()))?;
        let p = predict_holdout(fit, model, &trial.motion, &HoldoutSettings::default())
            .with_context(|| format!("predicting the held-out log {}", h.display()))?;
        let mut value = serde_json::to_value(&p.summary)?;
        value["path"] = json!(trial.path);
        value["draws"] = json!(p.settings.draws);
        summary["holdout"] = value;
        write_holdout_npz(&p, &out.join("holdout.npz"))?;
        files.push("holdout.npz".into());
        files.extend(plot::holdout_figures(&p, out, "png")?);
    }
    summary["files"] = json!(files);
    write_atomic(
        &out.join("empirical.json"),
        serde_json::to_string_pretty(&summary)?.as_bytes(),
    )?;
    Ok(summary)
}

fn summary_json(fit: &EmpiricalConnection, trials: &[Trial]) -> Value {
    let count = |s: Support| fit.nodes.iter().filter(|n| n.support == s).count();
    json!({
        "convention": "xi = -A alpha_dot",
        "units": "body lengths per second and rad/s; alpha in rad per body length",
        "logs": trials.iter().map(|t| json!({
            "path": t.path, "frames": t.motion.len(), "usable_frames": t.motion.n_usable(),
            "axis_map": t.clean_report.axis_map, "filled": t.clean_report.filled,
        })).collect::<Vec<_>>(),
        "samples": fit.n_samples,
        "grid": {"alpha1": [fit.alpha1[0], fit.alpha1[fit.alpha1.len() - 1]],
                 "alpha2": [fit.alpha2[0], fit.alpha2[fit.alpha2.len() - 1]], "nodes": fit.alpha1.len()},
        "settings": {"rcond": fit.settings.rcond, "k_min": fit.settings.k_min, "k_max": fit.settings.k_max,
                     "max_radius": fit.settings.max_radius, "max_condition": fit.settings.max_condition,
                     "method": match fit.settings.neighbourhood { Neighbourhood::AdaptiveKnn => "knn", Neighbourhood::SquareWindow { .. } => "window" }},
        "supported": count(Support::Supported),
        "unsupported": {"too_few_samples": count(Support::TooFewSamples), "low_rcond": count(Support::LowRcond), "singular": count(Support::Singular)},
    })
}

fn write_npz(
    fit: &EmpiricalConnection,
    knn: Option<&EmpiricalConnection>,
    model: Option<&SmoothConnection>,
    model_support: Option<&[bool]>,
    system: Option<&System>,
    optimal: Option<&EmpiricalOptimal>,
    model_optimal: Option<&ModelOptimal>,
    path: &Path,
) -> Result<()> {
    let n1 = fit.alpha1.len();
    let n2 = fit.alpha2.len();
    let mut npz = NpzWriter::new();
    npz.add("alpha1", &[n1], &fit.alpha1)?;
    npz.add("alpha2", &[n2], &fit.alpha2)?;
    add_fields(&mut npz, fit, "")?;
    if let Some(k) = knn {
        add_fields(&mut npz, k, "_knn")?;
    }
    if let Some(m) = model {
        // The smooth fit itself: `--system empirical.npz` evaluates it (empirical_system.rs).
        for (name, shape, data) in crate::empirical_system::smooth_arrays(m) {
            npz.add(name, &shape, &data)?;
        }
    }
    if let Some(mask) = model_support {
        // The data-defined system's support (the fit's own rule; `supported` is the grid's).
        npz.add_bool("smooth_supported", &[n1, n2], mask)?;
    }
    if let Some(s) = system {
        let (a, d) = model_fields(fit, s)?;
        npz.add("A_model", &[n1, n2, 3, 2], &a)?;
        npz.add("ccf_model", &[n1, n2, 3], &d)?;
    }
    if let Some(o) = optimal {
        let a2 =
            |v: &[[[f64; 2]; 3]]| -> Vec<f64> { v.iter().flatten().flatten().copied().collect() };
        let a3 = |v: &[[f64; 3]]| -> Vec<f64> { v.iter().flatten().copied().collect() };
        npz.add("A_opt", &[n1, n2, 3, 2], &a2(&o.a))?;
        npz.add("A_opt_stderr", &[n1, n2, 3, 2], &a2(&o.a_stderr))?;
        npz.add("ccf_opt", &[n1, n2, 3], &a3(&o.ccf))?;
        npz.add("ccf_opt_stderr", &[n1, n2, 3], &a3(&o.ccf_stderr))?;
        npz.add("beta_opt", &[n1, n2, 3], &a3(&o.beta))?;
        npz.add("beta_opt_stderr", &[n1, n2, 3], &a3(&o.beta_stderr))?;
        npz.add(
            "ccf_stderr_bootstrap",
            &[n1, n2, 3],
            &a3(&o.ccf_body_stderr_bootstrap),
        )?;
        npz.add_bool("opt_inside", &[n1, n2], &o.inside)?;
        npz.add(
            "opt_domain",
            &[2, 2],
            &[o.domain[0].0, o.domain[0].1, o.domain[1].0, o.domain[1].1],
        )?;
        if let Some(m) = model_optimal {
            npz.add("A_opt_model", &[n1, n2, 3, 2], &a2(&m.a))?;
            npz.add("ccf_opt_model", &[n1, n2, 3], &a3(&m.ccf))?;
        }
    }
    npz.write(path)
}

/// The model's A_opt and DA_opt on the nodes of `o` (NaN outside its rectangle), in the
/// model's own optimal coordinates over the same rectangle and finite-element grid.
struct ModelOptimal {
    a: Vec<[[f64; 2]; 3]>,
    ccf: Vec<[f64; 3]>,
}

fn model_optimal_fields(o: &EmpiricalOptimal, system: &System) -> Result<ModelOptimal> {
    let oc = OptimalCoordinates::new(system, o.settings.fe_nodes, &o.domain)?;
    let n2 = o.alpha2.len();
    let mut out = ModelOptimal {
        a: vec![[[f64::NAN; 2]; 3]; o.inside.len()],
        ccf: vec![[f64::NAN; 3]; o.inside.len()],
    };
    for (q, inside) in o.inside.iter().enumerate() {
        if !inside {
            continue;
        }
        let alpha = [o.alpha1[q / n2], o.alpha2[q % n2]];
        let a = oc.connection(&alpha)?;
        let d = oc.ccf(&alpha)?;
        for r in 0..3 {
            for c in 0..2 {
                out.a[q][r][c] = a[(r, c)];
            }
            out.ccf[q][r] = d[r];
        }
    }
    Ok(out)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    v.sort_by(f64::total_cmp);
    if v.is_empty() {
        f64::NAN
    } else {
        v[v.len() / 2]
    }
}

/// The `optimal` object of empirical.json.
fn optimal_json(o: &EmpiricalOptimal) -> Value {
    let inside: Vec<usize> = (0..o.inside.len()).filter(|&q| o.inside[q]).collect();
    let per_row = |f: &dyn Fn(usize, usize) -> f64| -> Vec<f64> {
        (0..3)
            .map(|r| median(inside.iter().map(|&q| f(q, r)).collect()))
            .collect()
    };
    json!({
        "coords": "optimal",
        "domain": [[o.domain[0].0, o.domain[0].1], [o.domain[1].0, o.domain[1].1]],
        "reference": o.reference,
        "fe_nodes": o.settings.fe_nodes,
        "draws": o.settings.draws,
        "draws_used": o.draws_used,
        "seed": o.settings.seed,
        "nodes_inside": inside.len(),
        "median_A_opt_stderr": per_row(&|q, r| o.a_stderr[q][r][0].hypot(o.a_stderr[q][r][1])),
        "median_ccf_opt_stderr": per_row(&|q, r| o.ccf_stderr[q][r]),
        "median_abs_ccf_opt": per_row(&|q, r| o.ccf[q][r].abs()),
    })
}

/// The data's optimal-coordinate fields against the model's: median |error| over the row
/// maximum of the model's |A_opt|, and the fraction of entries within ±2 bootstrap se.
fn compare_optimal(o: &EmpiricalOptimal, m: &ModelOptimal, system: &System) -> Value {
    let inside: Vec<usize> = (0..o.inside.len()).filter(|&q| o.inside[q]).collect();
    let mut row_max = [0.0f64; 3];
    for &q in &inside {
        for r in 0..3 {
            row_max[r] = row_max[r].max(m.a[q][r][0].hypot(m.a[q][r][1]));
        }
    }
    let mut rel: [Vec<f64>; 3] = Default::default();
    let (mut ca, mut cd) = ([0usize; 3], [0usize; 3]);
    for &q in &inside {
        for r in 0..3 {
            for c in 0..2 {
                let e = (o.a[q][r][c] - m.a[q][r][c]).abs();
                rel[r].push(e / row_max[r]);
                ca[r] += usize::from(e <= 2.0 * o.a_stderr[q][r][c]);
            }
            cd[r] += usize::from((o.ccf[q][r] - m.ccf[q][r]).abs() <= 2.0 * o.ccf_stderr[q][r]);
        }
    }
    let n = inside.len().max(1) as f64;
    json!({
        "system": system.name(),
        "median_error_relative_to_row_max": rel.into_iter().map(median).collect::<Vec<_>>(),
        "coverage_2se": ca.iter().map(|&c| c as f64 / (2.0 * n)).collect::<Vec<_>>(),
        "ccf_coverage_2se": cd.iter().map(|&c| c as f64 / n).collect::<Vec<_>>(),
    })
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
    optimal: Option<&EmpiricalOptimal>,
    model_optimal: Option<&ModelOptimal>,
    dir: &Path,
) -> Result<Vec<String>> {
    let (a_model, d_model) = model_fields(fit, system)?;
    let n = fit.nodes.len();
    let name = system.name();
    let xl = "α₁ (rad / body length)";
    let yl = "α₂ (rad / body length)";
    let mut files = Vec::new();
    for (r, (row, sym)) in ROWS.iter().zip(SYMBOLS).enumerate() {
        let col = |c: usize| -> (Vec<f64>, Vec<f64>) {
            (
                fit.nodes.iter().map(|nd| -nd.a[r][c]).collect(),
                (0..n).map(|q| -a_model[6 * q + 2 * r + c]).collect(),
            )
        };
        let ((eu, mu), (ev, mv)) = (col(0), col(1));
        let opt_cols = optimal.zip(model_optimal).map(|(o, m)| {
            (
                o.a.iter().map(|a| -a[r][0]).collect::<Vec<f64>>(),
                o.a.iter().map(|a| -a[r][1]).collect::<Vec<f64>>(),
                m.a.iter().map(|a| -a[r][0]).collect::<Vec<f64>>(),
                m.a.iter().map(|a| -a[r][1]).collect::<Vec<f64>>(),
            )
        });
        let t_eb = format!(
            "data, body coordinates ({} supported nodes)",
            fit.n_supported()
        );
        let t_mb = format!("model {name}, body coordinates");
        let t_eo = "data, optimal coordinates".to_string();
        let t_mo = format!("model {name}, optimal coordinates");
        let mut panels = vec![
            plot::VectorPanel {
                title: &t_eb,
                u: &eu,
                v: &ev,
            },
            plot::VectorPanel {
                title: &t_mb,
                u: &mu,
                v: &mv,
            },
        ];
        if let Some((a, b, c, d)) = &opt_cols {
            panels.push(plot::VectorPanel {
                title: &t_eo,
                u: a,
                v: b,
            });
            panels.push(plot::VectorPanel {
                title: &t_mo,
                u: c,
                v: d,
            });
        }
        let title = format!("−A_{sym} row: data and model on one colour scale");
        let file = format!("compare_A_{row}.png");
        plot::quiver_panels(
            &plot::Panels {
                x: &fit.alpha1,
                y: &fit.alpha2,
                panels,
                columns: 2,
                title: &title,
                x_label: xl,
                y_label: yl,
                colour_label: "|A row|",
            },
            &dir.join(&file),
        )?;
        files.push(file);
        let eb: Vec<f64> = fit.nodes.iter().map(|nd| nd.ccf()[r]).collect();
        let mb: Vec<f64> = (0..n).map(|q| d_model[3 * q + r]).collect();
        let opt_ccf = optimal.zip(model_optimal).map(|(o, m)| {
            (
                o.ccf.iter().map(|d| d[r]).collect::<Vec<f64>>(),
                m.ccf.iter().map(|d| d[r]).collect::<Vec<f64>>(),
            )
        });
        let mut panels = vec![
            plot::ScalarPanel {
                title: &t_eb,
                values: &eb,
            },
            plot::ScalarPanel {
                title: &t_mb,
                values: &mb,
            },
        ];
        if let Some((a, b)) = &opt_ccf {
            panels.push(plot::ScalarPanel {
                title: &t_eo,
                values: a,
            });
            panels.push(plot::ScalarPanel {
                title: &t_mo,
                values: b,
            });
        }
        let title = format!("constraint curvature DA_{sym}: data and model on one colour scale");
        let file = format!("compare_ccf_{row}.png");
        let colour_label = format!("DA_{sym}");
        plot::heatmap_panels(
            &plot::Panels {
                x: &fit.alpha1,
                y: &fit.alpha2,
                panels,
                columns: 2,
                title: &title,
                x_label: xl,
                y_label: yl,
                colour_label: &colour_label,
            },
            &dir.join(&file),
        )?;
        files.push(file);
    }
    Ok(files)
}

/// The per-node arrays of one estimator, names ending in `suffix`.
fn add_fields(npz: &mut NpzWriter, fit: &EmpiricalConnection, suffix: &str) -> Result<()> {
    let n1 = fit.alpha1.len();
    let n2 = fit.alpha2.len();
    let name = |s: &str| format!("{s}{suffix}");
    let flat = |f: &dyn Fn(&geoswim_datadriven::empirical::NodeFit) -> Vec<f64>| -> Vec<f64> {
        fit.nodes.iter().flat_map(f).collect()
    };
    npz.add(
        &name("A"),
        &[n1, n2, 3, 2],
        &flat(&|n| n.a.iter().flatten().copied().collect()),
    )?;
    npz.add_bool(
        &name("supported"),
        &[n1, n2],
        &fit.nodes
            .iter()
            .map(|n| n.support == Support::Supported)
            .collect::<Vec<_>>(),
    )?;
    npz.add(&name("k"), &[n1, n2], &flat(&|n| vec![n.k as f64]))?;
    npz.add(&name("radius"), &[n1, n2], &flat(&|n| vec![n.radius]))?;
    npz.add(&name("rcond"), &[n1, n2], &flat(&|n| vec![n.rcond]))?;
    npz.add(
        &name("stderr"),
        &[n1, n2, 3, 2],
        &flat(&|n| n.stderr.iter().flatten().copied().collect()),
    )?;
    npz.add(
        &name("residual_rms"),
        &[n1, n2, 3],
        &flat(&|n| n.residual_rms.to_vec()),
    )?;
    npz.add(
        &name("gradient"),
        &[n1, n2, 3, 2, 2],
        &flat(&|n| n.gradient.iter().flatten().flatten().copied().collect()),
    )?;
    npz.add(&name("ccf"), &[n1, n2, 3], &flat(&|n| n.ccf().to_vec()))?;
    npz.add(
        &name("ccf_stderr"),
        &[n1, n2, 3],
        &flat(&|n| n.ccf_stderr.to_vec()),
    )?;
    npz.add(&name("n_eff"), &[n1, n2, 3], &flat(&|n| n.n_eff.to_vec()))?;
    Ok(())
}

/// The model's A (N×N×3×2) and CCF (N×N×3) on the fit's nodes.
fn model_fields(fit: &EmpiricalConnection, system: &System) -> Result<(Vec<f64>, Vec<f64>)> {
    let mut a = Vec::new();
    let mut d = Vec::new();
    for &a1 in &fit.alpha1 {
        for &a2 in &fit.alpha2 {
            let m = system.connection(&[a1, a2])?;
            for r in 0..3 {
                for c in 0..2 {
                    a.push(m[(r, c)]);
                }
            }
            let dd = geoswim_core::constraint_curvature(system, &[a1, a2])?;
            d.extend_from_slice(dd[0].as_slice());
        }
    }
    Ok((a, d))
}

fn compare(fit: &EmpiricalConnection, system: &System) -> Result<Value> {
    let (a, _) = model_fields(fit, system)?;
    let max_a = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let mut row_max = [0.0f64; 3];
    for (q, v) in a.iter().enumerate() {
        let r = (q % 6) / 2;
        row_max[r] = row_max[r].max(v.abs());
    }
    let (mut max_err, mut se, mut n) = (0.0f64, 0.0, 0usize);
    let mut rel: [Vec<f64>; 3] = Default::default();
    let mut inside = [0usize; 3];
    for (q, node) in fit.nodes.iter().enumerate() {
        if node.support != Support::Supported {
            continue;
        }
        for r in 0..3 {
            for c in 0..2 {
                let e = node.a[r][c] - a[6 * q + 2 * r + c];
                max_err = max_err.max(e.abs());
                se += e * e;
                n += 1;
                rel[r].push(e.abs() / row_max[r]);
                if e.abs() <= 2.0 * node.stderr[r][c] {
                    inside[r] += 1;
                }
            }
        }
    }
    let median = |v: &mut Vec<f64>| -> f64 {
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            f64::NAN
        } else {
            v[v.len() / 2]
        }
    };
    let medians: Vec<f64> = rel.iter_mut().map(median).collect();
    let coverage: Vec<f64> = (0..3)
        .map(|r| inside[r] as f64 / rel[r].len().max(1) as f64)
        .collect();
    Ok(json!({
        "system": system.name(),
        "max_abs_A_model": max_a,
        "max_error": max_err,
        "rms_error": if n > 0 { (se / n as f64).sqrt() } else { f64::NAN },
        "max_error_relative": max_err / max_a,
        "median_error_relative_to_row_max": medians,
        "coverage_2se": coverage,
    }))
}

fn draw(
    fit: &EmpiricalConnection,
    samples: &Samples,
    system: Option<&System>,
    dir: &Path,
) -> Result<Vec<String>> {
    let (ax1, ax2) = (&fit.alpha1, &fit.alpha2);
    let mut files = Vec::new();
    let model = match system {
        Some(s) => Some(model_fields(fit, s)?),
        None => None,
    };
    let xl = "α₁ (rad / body length)";
    let yl = "α₂ (rad / body length)";
    for (r, (row, sym)) in ROWS.iter().zip(SYMBOLS).enumerate() {
        let u: Vec<f64> = fit.nodes.iter().map(|n| -n.a[r][0]).collect();
        let v: Vec<f64> = fit.nodes.iter().map(|n| -n.a[r][1]).collect();
        let title = format!("empirical −A_{sym} row ({} samples)", fit.n_samples);
        let field = plot::QuiverField {
            x: ax1,
            y: ax2,
            u: &u,
            v: &v,
            title: &title,
            x_label: xl,
            y_label: yl,
            colour_label: "|A row|",
        };
        let name = format!("empirical_A_{row}.png");
        plot::quiver(&field, &dir.join(&name))?;
        files.push(name);
        let ccf: Vec<f64> = fit.nodes.iter().map(|n| n.ccf()[r]).collect();
        let title = format!("empirical constraint curvature DA_{sym}");
        let heat = plot::HeatmapField {
            x: ax1,
            y: ax2,
            values: &ccf,
            title: &title,
            x_label: xl,
            y_label: yl,
            colour_label: &format!("DA_{sym}"),
        };
        let name = format!("empirical_ccf_{row}.png");
        plot::heatmap(&heat, &dir.join(&name))?;
        files.push(name);
        let se: Vec<f64> = fit
            .nodes
            .iter()
            .map(|n| n.stderr[r][0].hypot(n.stderr[r][1]))
            .collect();
        let title = format!("standard error of A_{sym} (hatched: unsupported)");
        let heat = plot::HeatmapField {
            x: ax1,
            y: ax2,
            values: &se,
            title: &title,
            x_label: xl,
            y_label: yl,
            colour_label: "stderr",
        };
        let name = format!("stderr_{row}.png");
        plot::heatmap_sequential(&heat, &dir.join(&name))?;
        files.push(name);
        if let Some((a, d)) = &model {
            let n = fit.nodes.len();
            let u: Vec<f64> = (0..n).map(|q| -a[6 * q + 2 * r]).collect();
            let v: Vec<f64> = (0..n).map(|q| -a[6 * q + 2 * r + 1]).collect();
            let title = format!(
                "model −A_{sym} row ({})",
                system.map(|s| s.name()).unwrap_or_default()
            );
            let field = plot::QuiverField {
                x: ax1,
                y: ax2,
                u: &u,
                v: &v,
                title: &title,
                x_label: xl,
                y_label: yl,
                colour_label: "|A row|",
            };
            let name = format!("model_A_{row}.png");
            plot::quiver(&field, &dir.join(&name))?;
            files.push(name);
            let dm: Vec<f64> = (0..n).map(|q| d[3 * q + r]).collect();
            let title = format!("model constraint curvature DA_{sym}");
            let heat = plot::HeatmapField {
                x: ax1,
                y: ax2,
                values: &dm,
                title: &title,
                x_label: xl,
                y_label: yl,
                colour_label: &format!("DA_{sym}"),
            };
            let name = format!("model_ccf_{row}.png");
            plot::heatmap(&heat, &dir.join(&name))?;
            files.push(name);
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
        x_label: xl,
        y_label: yl,
        colour_label: "k",
    };
    plot::heatmap_sequential_with_paths(&heat, &curves, &dir.join("support.png"))?;
    files.push("support.png".into());
    let rc: Vec<f64> = fit.nodes.iter().map(|n| n.rcond).collect();
    let heat = plot::HeatmapField {
        x: ax1,
        y: ax2,
        values: &rc,
        title: "rcond of the shape-velocity Gram matrix",
        x_label: xl,
        y_label: yl,
        colour_label: "rcond",
    };
    plot::heatmap_sequential(&heat, &dir.join("rcond.png"))?;
    files.push("rcond.png".into());
    Ok(files)
}
