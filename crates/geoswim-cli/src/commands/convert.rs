//! `geoswim convert IN OUT.mcap`: any supported recording to the geoswim log of docs/interfaces.md §5.

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_datadriven::convert::{ConvertOptions, Converted, convert};
use geoswim_datadriven::import::{Format, ImportOptions, LengthUnit};
use geoswim_datadriven::mcap_log::LogCompression;
use geoswim_datadriven::rig::Rig;

/// Convert a recording (Motive CSV, Vicon CSV, C3D, TRC, tidy or wide CSV, foreign MCAP) to a geoswim log.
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
    /// Input format: motive-csv, vicon-csv, c3d, trc, tidy-csv, wide-csv or mcap (default: detected from content).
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
        crate::atomic::require_mcap_output(&self.output, "OUT")?;
        let compression = match self.compression.as_str() {
            "zstd" => LogCompression::Zstd,
            "lz4" => LogCompression::Lz4,
            "none" => LogCompression::None,
            other => bail!("--compression takes zstd, lz4 or none, not '{other}'"),
        };
        let force_mcap = self.format.as_deref() == Some("mcap");
        let options = ConvertOptions {
            import: ImportOptions {
                format: match self.format.as_deref() {
                    Some("mcap") | None => None,
                    Some(f) => Some(Format::from_name(f)?),
                },
                units: match &self.units {
                    Some(u) => Some(
                        LengthUnit::parse(u)
                            .with_context(|| format!("--units: '{u}' is not m, cm, mm or in"))?,
                    ),
                    None => None,
                },
                lenient: self.lenient,
            },
            force_mcap,
            up: self.up.parse()?,
            rig: self.rig.as_deref().map(Rig::from_toml_file).transpose()?,
            compression,
        };
        crate::atomic::create_parent(&self.output)?;
        let spinner = crate::progress::spinner(&format!("converting {}", self.input.display()));
        let converted = convert(&self.input, &self.output, &options);
        spinner.finish_and_clear();
        let converted = converted?;
        let Converted {
            markers, report, ..
        } = &converted;
        for w in &report.warnings {
            eprintln!("warning: {w}");
        }
        let summary = converted.summary(&self.input, &self.output);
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
