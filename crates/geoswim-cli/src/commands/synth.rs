//! `geoswim synth`: a simulated robot filmed by a simulated recorder, written as a geoswim log.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_core::{Gait, System};
use geoswim_datadriven::mcap_log::{GeoswimLogOut, LogWriteOptions, write_log};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::synth::{SynthSettings, UpAxis, synthesize};
use serde_json::{Value, json};

use crate::gait_args::GaitArgs;
use crate::system_args::SystemArgs;

/// Simulate a system executing a gait and write the markers a mocap system would record.
///
/// The log holds `/mocap/markers` (3 markers per actuator, stable names `a1:0`, …) and the
/// `geoswim.rig` record (docs/interfaces.md §5); never the truth. `--truth FILE.csv` writes the
/// true state per frame elsewhere, for scoring.
#[derive(Debug, Args)]
pub struct SynthCommand {
    #[command(flatten)]
    system: SystemArgs,
    #[command(flatten)]
    gait: GaitArgs,
    /// Rig file (TOML, the fields of docs/interfaces.md §5); default: 3 markers per actuator.
    #[arg(long, value_name = "FILE.toml")]
    rig: Option<PathBuf>,
    /// Body length of the robot, metres (with the default rig).
    #[arg(long, default_value_t = 0.22)]
    body_length: f64,
    /// Seconds per gait period.
    #[arg(long, default_value_t = 1.0)]
    period: f64,
    /// Number of gait periods recorded.
    #[arg(long, default_value_t = 4.0)]
    periods: f64,
    /// Capture rate, Hz.
    #[arg(long, default_value_t = 120.0)]
    rate: f64,
    /// Marker noise (standard deviation per coordinate), millimetres.
    #[arg(long, default_value_t = 0.0)]
    noise_mm: f64,
    /// Probability per marker and frame that a dropout starts.
    #[arg(long, default_value_t = 0.0)]
    dropout_rate: f64,
    /// Mean dropout length, frames.
    #[arg(long, default_value_t = 3.0)]
    dropout_frames: f64,
    /// Time-stamp jitter (standard deviation), milliseconds.
    #[arg(long, default_value_t = 0.0)]
    jitter_ms: f64,
    /// Up axis of the written markers: z (geoswim) or y (as Motive would record).
    #[arg(long, default_value = "z")]
    up: String,
    /// Random seed: the same seed gives the same file.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Output log.
    #[arg(long, value_name = "LOG.mcap")]
    out: PathBuf,
    /// Also write the true state of every frame to this CSV.
    #[arg(long, value_name = "FILE.csv")]
    truth: Option<PathBuf>,
    /// Print a summary as JSON on stdout.
    #[arg(long)]
    json: bool,
}

impl SynthCommand {
    /// Runs the command.
    pub fn run(&self) -> Result<()> {
        crate::atomic::require_mcap_output(&self.out, "--out")?;
        let system = self.system.system()?;
        let gait = self.gait.gait()?;
        let rig = match &self.rig {
            Some(p) => Rig::from_toml_file(p)?,
            None => Rig::piecewise_default(system.n_shapes(), self.body_length),
        };
        let mut settings = SynthSettings::new(rig);
        settings.period_s = self.period;
        settings.periods = self.periods;
        settings.rate_hz = self.rate;
        settings.noise_m = self.noise_mm * 1e-3;
        settings.dropout_rate = self.dropout_rate;
        settings.dropout_mean_frames = self.dropout_frames;
        settings.jitter_s = self.jitter_ms * 1e-3;
        settings.seed = self.seed;
        settings.up_axis = match self.up.as_str() {
            "z" => UpAxis::Z,
            "y" => UpAxis::Y,
            other => bail!("--up takes z or y, not '{other}'"),
        };
        let spinner = crate::progress::spinner("simulating the robot and its recorder");
        let summary = synth_log(&system, &gait, &settings, &self.out, self.truth.as_deref());
        spinner.finish_and_clear();
        let summary = summary?;
        if self.json {
            crate::print_json(&summary)?;
        } else {
            eprintln!(
                "wrote {} ({} frames × {} markers)",
                self.out.display(),
                summary["frames"],
                summary["markers"]
            );
        }
        Ok(())
    }
}

/// Simulates `system` executing `gait` as filmed with `settings`, writes the geoswim log
/// `log` (and the true state per frame to `truth`, if given) and returns the JSON summary.
pub fn synth_log(
    system: &System,
    gait: &Gait,
    settings: &SynthSettings,
    log: &Path,
    truth: Option<&Path>,
) -> Result<Value> {
    let mut out = synthesize(system, gait, settings)
        .with_context(|| format!("simulating '{}'", system.name()))?;
    out.markers.provenance.source_file = log.display().to_string();
    let mut meta = std::collections::BTreeMap::new();
    meta.insert("source_format".to_string(), "synth".to_string());
    meta.insert("synth_system".to_string(), system.spec().to_toml());
    meta.insert("synth_gait".to_string(), serde_json::to_string(gait)?);
    crate::atomic::create_parent(log)?;
    write_log(
        log,
        &GeoswimLogOut {
            markers: &out.markers,
            states: &[],
            rig: Some(&settings.rig),
            metadata: Some(&meta),
        },
        &LogWriteOptions::default(),
    )?;
    if let Some(path) = truth {
        let mut csv = csv::Writer::from_writer(Vec::new());
        let m = system.n_shapes();
        let mut header: Vec<String> = ["stamp_ns", "x", "y", "theta", "vx", "vy", "omega"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        header.extend((1..=m).map(|i| format!("alpha{i}")));
        header.extend((1..=m).map(|i| format!("alpha_dot{i}")));
        header.extend((1..=settings.rig.actuators.len()).map(|i| format!("arc_length{i}")));
        csv.write_record(&header)?;
        for s in &out.truth {
            let mut row = vec![s.stamp_ns.to_string()];
            row.extend(
                s.pose
                    .iter()
                    .chain(&s.body_velocity)
                    .chain(&s.shape)
                    .chain(&s.shape_velocity)
                    .chain(&s.arc_length)
                    .map(|v| format!("{v:.17e}")),
            );
            csv.write_record(&row)?;
        }
        let bytes = csv.into_inner().context("cannot finish the truth table")?;
        crate::atomic::write_atomic(path, &bytes)?;
    }
    Ok(json!({
        "log": log,
        "system": system.name(),
        "frames": out.markers.n_frames(),
        "markers": out.markers.n_markers(),
        "visible_fraction": out.markers.n_visible() as f64 / out.markers.positions.len().max(1) as f64,
        "rate_hz": settings.rate_hz,
        "seed": settings.seed,
    }))
}
