//! `geoswim synth`: a simulated robot filmed by a simulated recorder, written as a geoswim log.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_core::{Gait, System};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::synth::{SynthSettings, UpAxis, synthesize};
use serde_json::Value;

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
    /// Dropout lengths uniform between LO and HI frames (instead of geometric).
    #[arg(long, value_name = "LO,HI")]
    dropout_lengths: Option<String>,
    /// Probability per frame that the recorder loses whole frames (frame numbers then skip).
    #[arg(long, default_value_t = 0.0)]
    frame_loss_rate: f64,
    /// Mean length of a whole-frame loss, frames.
    #[arg(long, default_value_t = 2.0)]
    frame_loss_frames: f64,
    /// Time-stamp jitter (standard deviation), milliseconds.
    #[arg(long, default_value_t = 0.0)]
    jitter_ms: f64,
    /// Store positions as float32, as most capture software does.
    #[arg(long)]
    float32: bool,
    /// Height of the markers above the backbone, millimetres.
    #[arg(long, default_value_t = 20.0)]
    marker_height_mm: f64,
    /// Rig calibration errors: each marker really sits this far (mm, one value per marker,
    /// tail to head) from its marker_s along the backbone; the log's rig keeps marker_s.
    #[arg(long, value_name = "MM,MM,...", allow_hyphen_values = true)]
    marker_s_error_mm: Option<String>,
    /// Seconds at rest before the gait starts and after it ends.
    #[arg(long, default_value_t = 0.0)]
    rest: f64,
    /// Seconds over which the gait speeds up from rest and slows down to it (cosine ramps).
    #[arg(long, default_value_t = 0.0)]
    ramp: f64,
    /// Relative variation of the gait speed within the recording (0 ≤ ε < 1).
    #[arg(long, default_value_t = 0.0)]
    speed_variation: f64,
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
        settings.frame_loss_rate = self.frame_loss_rate;
        settings.frame_loss_mean_frames = self.frame_loss_frames;
        settings.float32 = self.float32;
        settings.marker_height_m = self.marker_height_mm * 1e-3;
        settings.rest_s = self.rest;
        settings.ramp_s = self.ramp;
        settings.speed_variation = self.speed_variation;
        if let Some(l) = &self.dropout_lengths {
            let v = crate::system_args::parse_list(l, "--dropout-lengths")?;
            let whole = |x: f64| x >= 1.0 && x.fract() == 0.0 && x < 1e6;
            if v.len() != 2 || !whole(v[0]) || !whole(v[1]) || v[1] < v[0] {
                bail!("--dropout-lengths expects LO,HI whole frames with 1 ≤ LO ≤ HI, got '{l}'");
            }
            settings.dropout_lengths = Some((v[0] as usize, v[1] as usize));
        }
        if let Some(e) = &self.marker_s_error_mm {
            let v = crate::system_args::parse_list(e, "--marker-s-error-mm")?;
            let n: usize = settings
                .rig
                .actuators
                .iter()
                .map(|a| a.marker_s.len())
                .sum();
            if v.len() != n {
                bail!(
                    "--marker-s-error-mm has {} values; the rig has {n} markers (one value each, tail to head)",
                    v.len()
                );
            }
            settings.marker_s_error_m = v.iter().map(|x| x * 1e-3).collect();
        }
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
    crate::atomic::create_parent(log)?;
    let summary = out.write_log(log, system, gait, settings)?;
    if let Some(path) = truth {
        let mut csv = csv::Writer::from_writer(Vec::new());
        let m = system.n_shapes();
        let mut header: Vec<String> = ["stamp_ns", "x", "y", "theta", "vx", "vy", "omega"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        header.extend((1..=m).map(|i| format!("alpha{i}")));
        header.extend((1..=m).map(|i| format!("alpha_dot{i}")));
        // Arc lengths per actuator (none for link chains, whose links do not stretch).
        let n_arc = out.truth.first().map_or(0, |s| s.arc_length.len());
        header.extend((1..=n_arc).map(|i| format!("arc_length{i}")));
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
    Ok(serde_json::to_value(summary)?)
}
