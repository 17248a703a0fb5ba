//! `geoswim convert IN OUT.mcap`: any supported recording to the geoswim log of INTERFACES.md §5.

use std::collections::BTreeMap;
use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_datadriven::clean::{CleanSettings, UpAxis, clean};
use geoswim_datadriven::import::{Format, ImportOptions, LengthUnit, read_recording_with};
use geoswim_datadriven::mcap_log::{
    GeoswimLogOut, LogCompression, LogWriteOptions, read_log, write_log,
};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::trial::{TrialOptions, trial_from_markers};
use serde_json::json;

/// Convert a recording (Motive CSV, Vicon CSV, C3D, tidy CSV or a foreign MCAP) to a geoswim log.
///
/// Units become metres and the world z axis up (declared axis checked against the
/// principal plane of the markers); frames are sorted, exact duplicates dropped; gaps stay
/// gaps (the log lists only visible markers). With a rig (--rig, or the input log's record)
/// the log also gets `/geoswim/state`: pose, body velocity, shape and shape velocity per
/// frame. The input is never modified; the output is written atomically.
#[derive(Debug, Args)]
pub struct ConvertCommand {
    /// Input recording.
    #[arg(value_name = "IN")]
    input: PathBuf,
    /// Output log.
    #[arg(value_name = "OUT.mcap")]
    output: PathBuf,
    /// Input format: motive-csv, vicon-csv, c3d, tidy-csv or mcap (default: detected from content).
    #[arg(long)]
    format: Option<String>,
    /// Length unit of the input, overriding what it declares: m, cm, mm or in.
    #[arg(long)]
    units: Option<String>,
    /// Up axis of the input: auto, x, y or z.
    #[arg(long, default_value = "auto")]
    up: String,
    /// Rig file (TOML) to store as the `geoswim.rig` record.
    #[arg(long, value_name = "FILE.toml")]
    rig: Option<PathBuf>,
    /// Chunk compression: zstd, lz4 or none.
    #[arg(long, default_value = "zstd")]
    compression: String,
    /// Read files that break the format's rules in known, harmless ways.
    #[arg(long)]
    lenient: bool,
    /// Print a summary as JSON on stdout.
    #[arg(long)]
    json: bool,
}

impl ConvertCommand {
    /// Runs the command.
    pub fn run(&self) -> Result<()> {
        let compression = match self.compression.as_str() {
            "zstd" => LogCompression::Zstd,
            "lz4" => LogCompression::Lz4,
            "none" => LogCompression::None,
            other => bail!("--compression takes zstd, lz4 or none, not '{other}'"),
        };
        let up: UpAxis = self.up.parse()?;
        let (raw, log_rig) = if self.format.as_deref() == Some("mcap")
            || (self.format.is_none() && looks_like_mcap(&self.input)?)
        {
            let log = read_log(&self.input)?;
            let markers = log.markers.with_context(|| {
                format!(
                    "{}: no marker channel (channels: {})",
                    self.input.display(),
                    log.channels
                        .iter()
                        .map(|c| format!("{} [{}]", c.topic, c.schema_name))
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })?;
            (markers, log.rig)
        } else {
            let options = ImportOptions {
                format: self.format.as_deref().map(Format::from_name).transpose()?,
                units: match &self.units {
                    Some(u) => Some(
                        LengthUnit::parse(u)
                            .with_context(|| format!("--units: '{u}' is not m, cm, mm or in"))?,
                    ),
                    None => None,
                },
                lenient: self.lenient,
            };
            (read_recording_with(&self.input, &options)?, None)
        };
        let (markers, report) = clean(
            &raw,
            &CleanSettings {
                up,
                max_gap_frames: 0,
                ..Default::default()
            },
        )?;
        let rig = match &self.rig {
            Some(p) => Some(Rig::from_toml_file(p)?),
            None => log_rig,
        };
        if let Some(r) = &rig {
            for l in r.marker_labels() {
                if markers.marker_index(&l).is_none() && markers.labels_stable {
                    bail!(
                        "the rig names marker '{l}', which {} does not have",
                        self.input.display()
                    );
                }
            }
        }
        let mut meta = BTreeMap::new();
        meta.insert(
            "source_format".to_string(),
            markers.provenance.source_format.clone(),
        );
        meta.insert("source_file".to_string(), self.input.display().to_string());
        meta.insert("axis_map".to_string(), report.axis_map.clone());
        meta.insert("up_axis_source".to_string(), report.up_axis_source.clone());
        meta.insert("units".to_string(), "SI".to_string());
        for w in &report.warnings {
            eprintln!("warning: {w}");
        }
        // With a rig, the log also carries the measured state of every frame (/geoswim/state).
        let states = match &rig {
            Some(r) => {
                let trial = trial_from_markers(&self.input, &markers, r, &TrialOptions::default())
                    .with_context(|| {
                        format!("measuring shape and motion of {}", self.input.display())
                    })?;
                trial.motion.to_states()
            }
            None => Vec::new(),
        };
        write_log(
            &self.output,
            &GeoswimLogOut {
                markers: &markers,
                states: &states,
                rig: rig.as_ref(),
                metadata: Some(&meta),
            },
            &LogWriteOptions {
                compression,
                ..Default::default()
            },
        )?;
        let summary = json!({
            "input": self.input,
            "output": self.output,
            "format": markers.provenance.source_format,
            "frames": markers.n_frames(),
            "markers": markers.n_markers(),
            "labels_stable": markers.labels_stable,
            "rate_hz": markers.nominal_rate_hz,
            "source_units": markers.provenance.source_units,
            "axis_map": report.axis_map,
            "up_axis_source": report.up_axis_source,
            "planarity": report.planarity,
            "duplicates_dropped": report.duplicates_dropped,
            "reordered": report.reordered,
            "warnings": report.warnings,
        });
        if self.json {
            crate::print_json(&summary)?;
        } else {
            eprintln!(
                "{} → {}: {} frames × {} markers, axes {}",
                self.input.display(),
                self.output.display(),
                markers.n_frames(),
                markers.n_markers(),
                report.axis_map
            );
        }
        Ok(())
    }
}

fn looks_like_mcap(path: &std::path::Path) -> Result<bool> {
    use std::io::Read;
    let mut head = [0u8; 5];
    let mut f =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let n = f
        .read(&mut head)
        .with_context(|| format!("cannot read {}", path.display()))?;
    Ok(n == 5 && &head == b"\x89MCAP")
}
