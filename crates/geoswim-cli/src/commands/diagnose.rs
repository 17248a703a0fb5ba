//! `geoswim diagnose` (docs/interfaces.md §7): where the sim-to-real gap lies, which effect causes it.

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use geoswim_core::SystemSpec;
use geoswim_datadriven::diagnose::replan::ReplanSettings;
use geoswim_datadriven::diagnose::report::{DiagnosisReport, ReplanReport};
use geoswim_datadriven::diagnose::{DiagnoseSettings, attach_replan, diagnose_with_progress};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::trial::{Trial, TrialOptions, load_trial};

use crate::system_args::SystemArgs;

/// Diagnose the gap between a nominal model and what the robot did.
///
/// The system given is the nominal model; the logs are the robot's trials (one gait each;
/// each is held out in turn). Prints the JSON of docs/interfaces.md §7; DIR gets diagnosis.json,
/// report.html (self-contained), the figures as PNG and SVG, and the body velocities behind
/// the before/after figures (velocity_N.csv).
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
    /// Accept known, harmless deviations of a recording from its format, as
    /// `geoswim convert --lenient` does (a Motive CSV whose time column disagrees with
    /// frame / rate: the frame numbers decide, with a warning).
    #[arg(long)]
    lenient: bool,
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
    /// Close the loop: optimise the gait on the nominal and on the corrected model (as
    /// `geoswim optimize`) and report what re-planning gains; OBJECTIVE is efficiency or
    /// displacement, DIRECTION x, y or theta. Writes gait_nominal_optimal.toml and
    /// gait_corrected_optimal.toml.
    #[arg(
        long,
        value_name = "OBJECTIVE:DIRECTION",
        num_args = 0..=1,
        default_missing_value = "efficiency:x"
    )]
    optimize_gait: Option<String>,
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
        let import = geoswim_datadriven::import::ImportOptions {
            lenient: self.lenient,
            ..Default::default()
        };
        let replan = match &self.optimize_gait {
            Some(s) => Some(parse_replan(s)?),
            None => None,
        };
        let report = diagnose_to_dir(
            &spec,
            &self.data,
            rig,
            &import,
            &settings,
            replan.as_ref(),
            &self.out,
        )?;
        if self.json {
            crate::print_json(&report.to_json())?;
        } else {
            eprintln!(
                "verdict: {} (confidence {:.2}); gap shrinks by {:.0} % on held-out gaits; wrote {}",
                report.effect,
                report.confidence,
                100.0 * report.gap.shrink,
                self.out.join("report.html").display()
            );
            if let Some(ReplanReport::Done(r)) = &report.replan
                && r.gain.is_finite()
            {
                eprintln!(
                    "re-planning the gait on the corrected model changes its {} by {:+.1} %",
                    r.objective,
                    100.0 * r.gain
                );
            }
        }
        Ok(())
    }
}

/// `OBJECTIVE[:DIRECTION]` of `--optimize-gait`.
fn parse_replan(s: &str) -> Result<ReplanSettings> {
    let (objective, direction) = s.split_once(':').unwrap_or((s, "x"));
    let objective = objective
        .trim()
        .parse()
        .with_context(|| format!("--optimize-gait {s}"))?;
    let direction = direction
        .trim()
        .parse()
        .with_context(|| format!("--optimize-gait {s}"))?;
    Ok(ReplanSettings {
        objective,
        direction,
        ..Default::default()
    })
}

/// Diagnoses the logs `data` against the nominal model `spec` with `settings` and writes
/// `diagnosis.json`, `report.html` and its figures into `out`; `rig` overrides the logs' rig
/// records; `import` reads non-MCAP recordings (e.g. `lenient`). With `replan`, the gait is
/// re-optimised on the corrected model ([`geoswim_datadriven::diagnose::replan`]) and both
/// gaits are written as gait files. Returns the report (docs/interfaces.md §7).
pub fn diagnose_to_dir(
    spec: &SystemSpec,
    data: &[PathBuf],
    rig: Option<Rig>,
    import: &geoswim_datadriven::import::ImportOptions,
    settings: &DiagnoseSettings,
    replan: Option<&ReplanSettings>,
    out: &Path,
) -> Result<DiagnosisReport> {
    let system = geoswim_core::System::new(spec.clone())?;
    let mut options = TrialOptions {
        rig,
        import: import.clone(),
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
    let mut diagnosis = diagnosis;
    let replanned = match replan {
        Some(r) => {
            let bar = crate::progress::bar(1, "re-planning the gait on the corrected model");
            let done = attach_replan(spec, &mut diagnosis, r)
                .context("re-planning the gait on the corrected model")?;
            bar.finish_and_clear();
            done
        }
        None => None,
    };
    geoswim_output::diagnosis::write_diagnosis(&diagnosis, replanned.as_ref(), out)?;
    Ok(diagnosis.report)
}
