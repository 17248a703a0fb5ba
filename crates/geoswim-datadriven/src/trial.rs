//! A trial: one recording taken from its file to measured motion.
//!
//! file → markers (MCAP via [`crate::mcap_log`], or any [`crate::import`]
//! format) → [`crate::clean`] (sorted, z up, short gaps filled) →
//! identities ([`crate::identity`], when the recorder gave no stable labels)
//! → [`crate::motion`]. The rig comes from
//! an explicit override, else the log's `geoswim.rig` record.
//!
//! A log with no markers but `/geoswim/state` messages (a log geoswim wrote
//! after analysis) is read from its states.

use std::path::{Path, PathBuf};

use crate::clean::{CleanReport, CleanSettings, clean};
use crate::error::{Error, Result};
use crate::identity::{IdentitySettings, repair_identities};
use crate::import::{ImportOptions, read_recording_with};
use crate::markers::MarkerTrajectories;
use crate::mcap_log::read_log;
use crate::motion::{Motion, MotionSettings, extract_motion};
use crate::rig::Rig;

/// How a trial is loaded.
#[derive(Debug, Clone, Default)]
pub struct TrialOptions {
    /// Rig to use instead of the log's `geoswim.rig` record.
    pub rig: Option<Rig>,
    /// Cleaning settings.
    pub clean: CleanSettings,
    /// Motion measurement settings.
    pub motion: MotionSettings,
    /// Importer options for non-MCAP files.
    pub import: ImportOptions,
    /// Identity repair, for recorders without stable labels.
    pub identity: IdentitySettings,
}

/// A loaded trial.
#[derive(Debug, Clone)]
pub struct Trial {
    /// The file.
    pub path: PathBuf,
    /// The rig used.
    pub rig: Rig,
    /// The cleaned markers (None when the trial was read from `/geoswim/state`).
    pub markers: Option<MarkerTrajectories>,
    /// What cleaning did.
    pub clean_report: CleanReport,
    /// The measured motion.
    pub motion: Motion,
}

fn is_mcap(path: &Path) -> Result<bool> {
    use std::io::Read;
    let mut head = [0u8; 8];
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let n = f.read(&mut head).map_err(|e| Error::io(path, e))?;
    Ok(n == 8 && &head[..5] == b"\x89MCAP")
}

/// Loads one trial.
pub fn load_trial(path: &Path, options: &TrialOptions) -> Result<Trial> {
    let (markers, log_rig, states) = if is_mcap(path)? {
        let log = read_log(path)?;
        if log.markers.is_none() && log.states.is_empty() {
            return Err(Error::Unsupported {
                path: path.to_path_buf(),
                message: log.why_no_markers(),
            });
        }
        (log.markers, log.rig, log.states)
    } else {
        (
            Some(read_recording_with(path, &options.import)?),
            None,
            Vec::new(),
        )
    };
    let rig = choose_rig(path, options.rig.as_ref(), log_rig, "--rig FILE.toml")?;
    rig.validate(&path.display().to_string())?;
    match markers {
        Some(raw) => trial_from_markers(path, &raw, &rig, options),
        None if !states.is_empty() => {
            let motion = Motion::from_states(&states, rig.body_length_m)?;
            Ok(Trial {
                path: path.to_path_buf(),
                rig,
                markers: None,
                clean_report: CleanReport::default(),
                motion,
            })
        }
        None => Err(Error::Unsupported {
            path: path.to_path_buf(),
            message: "holds neither marker messages nor /geoswim/state messages".into(),
        }),
    }
}

/// A trial from a recording already in memory (`path` names it in messages).
pub fn trial_from_markers(
    path: &Path,
    raw: &MarkerTrajectories,
    rig: &Rig,
    options: &TrialOptions,
) -> Result<Trial> {
    rig.validate(&path.display().to_string())?;
    let (mut cleaned, clean_report) = clean(raw, &options.clean)?;
    let mut flags = clean_report.frame_flags.clone();
    if !(cleaned.labels_stable
        && rig
            .marker_labels()
            .iter()
            .all(|l| cleaned.marker_index(l).is_some()))
    {
        let (fixed, report) = repair_identities(&cleaned, rig, &options.identity)?;
        for (f, g) in flags.iter_mut().zip(&report.frame_flags) {
            *f |= g;
        }
        cleaned = fixed;
    }
    let mut motion = extract_motion(&cleaned, rig, &options.motion)?;
    motion.add_quality_flags(&flags)?;
    Ok(Trial {
        path: path.to_path_buf(),
        rig: rig.clone(),
        markers: Some(cleaned),
        clean_report,
        motion,
    })
}

/// The rig of a trial: the one given, else the one the log records; `hint` tells the user
/// how to give one (`--rig FILE.toml`, `rig=...`).
pub fn choose_rig(
    path: &Path,
    given: Option<&Rig>,
    recorded: Option<Rig>,
    hint: &str,
) -> Result<Rig> {
    match (given, recorded) {
        (Some(r), _) => Ok(r.clone()),
        (None, Some(r)) => Ok(r),
        (None, None) => Err(Error::Rig {
            origin: path.display().to_string(),
            field: "(all)".into(),
            message: format!(
                "the file has no geoswim.rig metadata record; give the rig with {hint}"
            ),
        }),
    }
}
