//! Conversion of any supported recording to the geoswim log (docs/interfaces.md §5):
//! the one implementation behind `geoswim convert` and `geoswim.convert`.
//!
//! input (MCAP with markers, Motive/Vicon CSV, C3D, tidy CSV) → [`crate::clean`]
//! (sorted, exact duplicates dropped, z up; gaps stay gaps) → the log, with the
//! rig's `geoswim.rig` record and, when a rig is known, `/geoswim/state`
//! (pose, body velocity, shape and shape velocity per frame). The input is
//! never modified; the output is written atomically.

use std::collections::BTreeMap;
use std::path::Path;

use crate::clean::{CleanReport, CleanSettings, UpAxis, clean};
use crate::error::{Error, Result};
use crate::import::{ImportOptions, read_recording_with};
use crate::markers::MarkerTrajectories;
use crate::mcap_log::{GeoswimLogOut, LogCompression, LogWriteOptions, read_log, write_log};
use crate::rig::Rig;
use crate::trial::{TrialOptions, trial_from_markers};

/// How to convert.
#[derive(Debug, Clone, Default)]
pub struct ConvertOptions {
    /// Importer options (format, unit override, leniency); `format: None` detects it.
    pub import: ImportOptions,
    /// Read the input as MCAP even if its first bytes say otherwise.
    pub force_mcap: bool,
    /// Up axis of the input.
    pub up: UpAxis,
    /// The rig to store (overrides an input log's record).
    pub rig: Option<Rig>,
    /// Chunk compression of the output.
    pub compression: LogCompression,
}

/// What a conversion wrote.
#[derive(Debug, Clone)]
pub struct Converted {
    /// The markers written (cleaned).
    pub markers: MarkerTrajectories,
    /// What cleaning did.
    pub report: CleanReport,
    /// The rig stored, if any.
    pub rig: Option<Rig>,
    /// Number of `/geoswim/state` messages written.
    pub states: usize,
}

fn looks_like_mcap(path: &Path) -> Result<bool> {
    use std::io::Read;
    let mut head = [0u8; 5];
    let mut f = std::fs::File::open(path).map_err(|e| Error::io(path, e))?;
    let n = f.read(&mut head).map_err(|e| Error::io(path, e))?;
    Ok(n == 5 && &head == b"\x89MCAP")
}

/// Converts `input` to the geoswim log `output`.
pub fn convert(input: &Path, output: &Path, options: &ConvertOptions) -> Result<Converted> {
    let (raw, log_rig) =
        if options.force_mcap || (options.import.format.is_none() && looks_like_mcap(input)?) {
            let log = read_log(input)?;
            let why = log.why_no_markers();
            let markers = log.markers.ok_or_else(|| Error::Unsupported {
                path: input.to_path_buf(),
                message: why,
            })?;
            (markers, log.rig)
        } else {
            (read_recording_with(input, &options.import)?, None)
        };
    let (markers, report) = clean(
        &raw,
        &CleanSettings {
            up: options.up,
            max_gap_frames: 0,
            ..Default::default()
        },
    )?;
    let rig = options.rig.clone().or(log_rig);
    if let Some(r) = &rig
        && markers.labels_stable
    {
        for l in r.marker_labels() {
            if markers.marker_index(&l).is_none() {
                return Err(Error::Rig {
                    origin: input.display().to_string(),
                    field: "actuators".into(),
                    message: format!(
                        "the rig names marker '{l}', which the recording does not have"
                    ),
                });
            }
        }
    }
    let states = match &rig {
        Some(r) => trial_from_markers(input, &markers, r, &TrialOptions::default())?
            .motion
            .to_states(),
        None => Vec::new(),
    };
    let mut meta = BTreeMap::new();
    meta.insert(
        "source_format".to_string(),
        markers.provenance.source_format.clone(),
    );
    meta.insert("source_file".to_string(), input.display().to_string());
    meta.insert("axis_map".to_string(), report.axis_map.clone());
    meta.insert("up_axis_source".to_string(), report.up_axis_source.clone());
    meta.insert("units".to_string(), "SI".to_string());
    write_log(
        output,
        &GeoswimLogOut {
            markers: &markers,
            states: &states,
            rig: rig.as_ref(),
            metadata: Some(&meta),
        },
        &LogWriteOptions {
            compression: options.compression,
            ..Default::default()
        },
    )?;
    Ok(Converted {
        markers,
        report,
        rig,
        states: states.len(),
    })
}

impl Converted {
    /// The `--json` summary of `geoswim convert` (and the dict of `geoswim.convert`).
    pub fn summary(&self, input: &Path, output: &Path) -> serde_json::Value {
        let (m, r) = (&self.markers, &self.report);
        serde_json::json!({
            "input": input,
            "output": output,
            "format": m.provenance.source_format,
            "frames": m.n_frames(),
            "markers": m.n_markers(),
            "labels_stable": m.labels_stable,
            "rate_hz": m.nominal_rate_hz,
            "source_units": m.provenance.source_units,
            "axis_map": r.axis_map,
            "up_axis_source": r.up_axis_source,
            "planarity": r.planarity,
            "duplicates_dropped": r.duplicates_dropped,
            "reordered": r.reordered,
            "warnings": r.warnings,
            "states": self.states,
        })
    }
}
