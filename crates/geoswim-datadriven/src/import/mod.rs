//! Importers: motion-capture files in, [`MarkerTrajectories`] out.
//!
//! | format | module | detected by |
//! |---|---|---|
//! | OptiTrack Motive CSV (1.21–1.27, with or without `Parent`/`ActiveID` rows) | [`motive`] | first cell `Format Version` |
//! | Vicon Nexus CSV (`Trajectories` section) | [`vicon_csv`] | first cell `Trajectories` (or another Nexus section name) |
//! | C3D (Intel, DEC, SGI/MIPS; int or float) | [`c3d`] | byte 1 is `0x50` and the name ends in `.c3d` |
//! | OpenSim / Motion Analysis TRC | [`trc`] | first cell `PathFileType` |
//! | tidy CSV (`time,marker,x,y,z[,valid][,frame]`) | [`tidy_csv`] | a header row holding `time` and `marker` |
//! | wide CSV (`Time,<m>_X,<m>_Y,<m>_Z,…`) | [`wide_csv`] | a header row with a time column and an `_X,_Y,_Z` triple |
//!
//! MCAP logs are read by [`crate::mcap_log`] (detected by their magic bytes before these).
//!
//! Common rules of every importer:
//!
//! * positions are converted to **metres**; the source unit is kept in
//!   [`Provenance::source_units`](crate::Provenance);
//! * the **source axes are kept** (no rotation here): what the source says
//!   about its vertical axis goes to `provenance.up_axis` (`y` for Motive,
//!   `z` for Vicon and C3D lab frames, `unknown` otherwise);
//! * a marker not seen in a frame is NaN in all three coordinates, never zero;
//! * `stamps_ns` is the time since the first frame of the *capture* (not of the
//!   export), derived from the frame number and the stated rate whenever the
//!   file states one: Motive frame `n` is at `n / rate` (its frames count from
//!   0), Vicon and C3D frame `n` at `(n − 1) / rate` (they count from 1);
//! * a malformed file is an [`Error::Format`] naming the line (text formats) or
//!   the byte offset (C3D); a valid file holding nothing usable is an
//!   [`Error::Unsupported`]. No importer panics on bad input.
//!
//! The byte-level entry points ([`motive::parse_motive_csv`],
//! [`vicon_csv::parse_vicon_csv`], [`c3d::parse_c3d`], [`tidy_csv::parse_tidy_csv`])
//! take the whole file in memory and are meant for fuzzing; the `read_*_from`
//! functions stream any [`std::io::Read`] row by row.

pub mod c3d;
pub mod motive;
pub mod tidy_csv;
pub mod trc;
pub mod vicon_csv;
pub mod wide_csv;

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::Path;

use crate::error::{Error, Result};
use crate::markers::MarkerTrajectories;

/// A file format [`read_recording_with`] can read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// OptiTrack Motive CSV export.
    MotiveCsv,
    /// Vicon Nexus CSV export (its `Trajectories` section).
    ViconCsv,
    /// C3D binary file.
    C3d,
    /// geoswim's tidy CSV: one row per (time, marker).
    TidyCsv,
    /// OpenSim / Motion Analysis TRC.
    Trc,
    /// Wide CSV: `Time` and `<marker>_X/_Y/_Z` columns, one row per frame.
    WideCsv,
}

impl Format {
    /// The name used in [`Provenance::source_format`](crate::Provenance):
    /// `motive-csv`, `vicon-csv`, `c3d`, `tidy-csv`, `trc`, `wide-csv`.
    pub fn name(self) -> &'static str {
        match self {
            Format::MotiveCsv => "motive-csv",
            Format::ViconCsv => "vicon-csv",
            Format::C3d => "c3d",
            Format::TidyCsv => "tidy-csv",
            Format::Trc => "trc",
            Format::WideCsv => "wide-csv",
        }
    }

    /// Parse a format name as accepted by [`Format::name`] (also `motive`, `vicon`, `tidy`).
    pub fn from_name(name: &str) -> Result<Format> {
        match name.trim().to_ascii_lowercase().as_str() {
            "motive-csv" | "motive" | "optitrack" => Ok(Format::MotiveCsv),
            "vicon-csv" | "vicon" | "nexus" => Ok(Format::ViconCsv),
            "c3d" => Ok(Format::C3d),
            "tidy-csv" | "tidy" | "csv" => Ok(Format::TidyCsv),
            "trc" | "opensim" => Ok(Format::Trc),
            "wide-csv" | "wide" => Ok(Format::WideCsv),
            other => Err(Error::invalid(
                "format",
                format!(
                    "'{other}' is not one of motive-csv, vicon-csv, c3d, tidy-csv, trc, \
                     wide-csv, mcap"
                ),
            )),
        }
    }
}

/// A length unit of a source file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LengthUnit {
    /// Metres (factor 1).
    Metres,
    /// Centimetres (factor 0.01).
    Centimetres,
    /// Millimetres (factor 0.001).
    Millimetres,
    /// Inches (factor 0.0254).
    Inches,
}

impl LengthUnit {
    /// Metres per unit.
    pub fn to_metres(self) -> f64 {
        match self {
            LengthUnit::Metres => 1.0,
            LengthUnit::Centimetres => 0.01,
            LengthUnit::Millimetres => 0.001,
            LengthUnit::Inches => 0.0254,
        }
    }

    /// The short symbol (`m`, `cm`, `mm`, `in`).
    pub fn symbol(self) -> &'static str {
        match self {
            LengthUnit::Metres => "m",
            LengthUnit::Centimetres => "cm",
            LengthUnit::Millimetres => "mm",
            LengthUnit::Inches => "in",
        }
    }

    /// Parse a unit as files write it: `m`, `mm`, `cm`, `in`, `Meters`,
    /// `Millimeters`, `Centimeters`, `metres`, … (case-insensitive). `None` if unknown.
    pub fn parse(s: &str) -> Option<LengthUnit> {
        match s.trim().to_ascii_lowercase().as_str() {
            "m" | "meter" | "meters" | "metre" | "metres" => Some(LengthUnit::Metres),
            "cm" | "centimeter" | "centimeters" | "centimetre" | "centimetres" => {
                Some(LengthUnit::Centimetres)
            }
            "mm" | "millimeter" | "millimeters" | "millimetre" | "millimetres" => {
                Some(LengthUnit::Millimetres)
            }
            "in" | "inch" | "inches" => Some(LengthUnit::Inches),
            _ => None,
        }
    }
}

/// Overrides for an import; `Default` means "trust the file".
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ImportOptions {
    /// Read the file as this format instead of detecting it.
    pub format: Option<Format>,
    /// Length unit of the file's coordinates, overriding what the file says
    /// (or assumes). Recorded in `provenance.details["units_override"]`.
    pub units: Option<LengthUnit>,
    /// Accept files with known, harmless deviations from their standard that are
    /// refused by default (today: a Motive CSV whose time column disagrees with
    /// frame / rate by more than 0.5 ms; the frame number then decides, with a warning).
    /// Deviations common in real exports (a C3D without `ANALOG` group, `DATA_START = 0`,
    /// one `POINT:UNITS` per point, a short data section) are read without it, with warnings.
    pub lenient: bool,
}

/// Read a recording, detecting its format from its content ([`detect_format`]).
pub fn read_recording(path: &Path) -> Result<MarkerTrajectories> {
    read_recording_with(path, &ImportOptions::default())
}

/// Read a recording with explicit options (forced format, unit override).
pub fn read_recording_with(path: &Path, options: &ImportOptions) -> Result<MarkerTrajectories> {
    let format = match options.format {
        Some(f) => f,
        None => {
            let mut head = Vec::with_capacity(4096);
            let file = File::open(path).map_err(|e| Error::io(path, e))?;
            file.take(4096)
                .read_to_end(&mut head)
                .map_err(|e| Error::io(path, e))?;
            detect_format(path, &head)?
        }
    };
    let name = path.display().to_string();
    let open = || -> Result<BufReader<File>> {
        let f = File::open(path).map_err(|e| Error::io(path, e))?;
        Ok(BufReader::with_capacity(1 << 16, f))
    };
    match format {
        Format::MotiveCsv => motive::read_motive_csv_from(open()?, &name, options),
        Format::ViconCsv => vicon_csv::read_vicon_csv_from(open()?, &name, options),
        Format::TidyCsv => tidy_csv::read_tidy_csv_from(open()?, &name, options),
        Format::Trc => trc::read_trc_from(open()?, &name, options),
        Format::WideCsv => wide_csv::read_wide_csv_from(open()?, &name, options),
        Format::C3d => {
            let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
            c3d::parse_c3d_with(&bytes, &name, options)
        }
    }
}

/// Guess the format of a file from its first bytes (`head`, a few kB suffice)
/// and, for C3D, its extension.
///
/// Rules: C3D if byte 1 is `0x50` and the name ends in `.c3d` (any case);
/// Motive if the first cell is `Format Version`; Vicon if the first cell is
/// `Trajectories` (or another Nexus section: `Devices`, `Joints`, `Model Outputs`,
/// `Segments`); TRC if the first cell is `PathFileType`; tidy CSV if the first
/// non-comment row holds the comma-separated columns `time` and `marker`; wide CSV if it
/// holds a time column and a `<marker>_X,_Y,_Z` triple. A ROS 1 bag (`#ROSBAG`, `.bag`)
/// and a `.mcap` without the MCAP magic get their own messages; anything else is an
/// [`Error::Unsupported`] listing the formats.
pub fn detect_format(path: &Path, head: &[u8]) -> Result<Format> {
    let is_c3d_ext = path
        .extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case("c3d"));
    if head.len() >= 2 && head[1] == 0x50 && is_c3d_ext {
        return Ok(Format::C3d);
    }
    let text = String::from_utf8_lossy(head);
    let text = text.strip_prefix('\u{feff}').unwrap_or(&text);
    let first_line = text.lines().next().unwrap_or("");
    let first_cell = first_line
        .split([',', ';', '\t'])
        .next()
        .unwrap_or("")
        .trim()
        .trim_matches('"');
    if first_cell == "Format Version" {
        return Ok(Format::MotiveCsv);
    }
    if vicon_csv::SECTION_NAMES.contains(&first_cell) {
        return Ok(Format::ViconCsv);
    }
    if first_line.split('\t').next().map(str::trim) == Some("PathFileType") {
        return Ok(Format::Trc);
    }
    for line in text.lines() {
        let t = line.trim();
        if t.is_empty() || t.starts_with('#') {
            continue;
        }
        let cells: Vec<String> = t
            .split(',')
            .map(|c| c.trim().trim_matches('"').to_ascii_lowercase())
            .collect();
        if cells.iter().any(|c| c == "time") && cells.iter().any(|c| c == "marker") {
            return Ok(Format::TidyCsv);
        }
        let raw: Vec<String> = t
            .split(',')
            .map(|c| c.trim().trim_matches('"').to_string())
            .collect();
        if wide_csv::is_wide_header(&raw) {
            return Ok(Format::WideCsv);
        }
        break;
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase)
        .unwrap_or_default();
    if head.starts_with(b"#ROSBAG") || ext == "bag" {
        return Err(Error::Unsupported {
            path: path.into(),
            message: "a ROS 1 bag: ROS 1 encoding is not supported (geoswim reads ROS 2 CDR \
                      in MCAP; convert the bag to a ROS 2 MCAP first, e.g. with \
                      `rosbags-convert`)"
                .into(),
        });
    }
    if ext == "mcap" {
        return Err(Error::Unsupported {
            path: path.into(),
            message: "named .mcap but it does not start with the MCAP magic bytes \
                      (0x89 'MCAP0' CR LF): not an MCAP log, or a damaged one"
                .into(),
        });
    }
    if is_c3d_ext {
        return Err(Error::Unsupported {
            path: path.into(),
            message: format!(
                "named .c3d but byte 1 is {:#04x}, not the C3D key 0x50",
                head.get(1).copied().unwrap_or(0)
            ),
        });
    }
    Err(Error::Unsupported {
        path: path.into(),
        message: format!(
            "unrecognised format (first cell '{}'): expected an MCAP log, a Motive CSV \
             ('Format Version'), a Vicon CSV ('Trajectories'), a C3D file, an OpenSim TRC \
             ('PathFileType'), a tidy CSV (header time,marker,x,y,z) or a wide CSV (header \
             Time,<marker>_X,<marker>_Y,<marker>_Z)",
            first_cell.chars().take(40).collect::<String>()
        ),
    })
}

// ---------------------------------------------------------------------------
// Helpers shared by the text importers.

/// Parse a numeric cell: `Ok(None)` for an empty cell or a NaN, an error for
/// anything else that is not a finite number.
pub(crate) fn parse_cell(cell: &[u8], decimal_comma: bool) -> std::result::Result<Option<f64>, ()> {
    let s = std::str::from_utf8(cell).map_err(|_| ())?.trim();
    if s.is_empty() {
        return Ok(None);
    }
    let v: f64 = if decimal_comma && s.contains(',') {
        s.replace(',', ".").parse().map_err(|_| ())?
    } else {
        s.parse().map_err(|_| ())?
    };
    if v.is_nan() {
        Ok(None)
    } else if v.is_finite() {
        Ok(Some(v))
    } else {
        Err(())
    }
}

/// Show a cell in an error message (lossy, cut to 40 characters).
pub(crate) fn show_cell(cell: &[u8]) -> String {
    String::from_utf8_lossy(cell).chars().take(40).collect()
}

/// The frame number in the first cell of a data row; an error names the line.
pub(crate) fn frame_number(name: &str, rec: &csv::ByteRecord) -> Result<u64> {
    let cell = rec.get(0).unwrap_or(b"");
    std::str::from_utf8(cell)
        .ok()
        .and_then(|s| s.trim().parse().ok())
        .ok_or_else(|| {
            Error::format(
                name,
                format!("line {}, column 1 (Frame)", line_of(rec)),
                format!("'{}' is not a frame number", show_cell(cell)),
            )
        })
}

/// The 1-based line of the record the reader returned last.
pub(crate) fn line_of(rec: &csv::ByteRecord) -> u64 {
    rec.position().map_or(0, |p| p.line())
}

/// A CSV reader of `reader` that takes no row as the header and rows of any length (each
/// format's parser reads its own header rows).
pub(crate) fn flexible_csv<R: std::io::Read>(reader: R) -> csv::Reader<R> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .from_reader(reader)
}

/// Reads the next record of `rdr` into `rec`: false at the end of the file (errors by
/// [`csv_error`]).
pub(crate) fn next_record<R: std::io::Read>(
    rdr: &mut csv::Reader<R>,
    rec: &mut csv::ByteRecord,
    name: &str,
) -> Result<bool> {
    rdr.read_byte_record(rec).map_err(|e| csv_error(name, e))
}

/// Convert a csv-crate error into a [`Error::Format`] naming the line.
pub(crate) fn csv_error(name: &str, e: csv::Error) -> Error {
    let position = match e.position() {
        Some(p) => format!("line {}", p.line()),
        None => "unknown position".to_string(),
    };
    match e.into_kind() {
        csv::ErrorKind::Io(io) => Error::io(name, io),
        kind => Error::format(name, position, format!("CSV error: {kind:?}")),
    }
}

/// Cell `i` of a record as trimmed UTF-8 text (empty if absent or not UTF-8).
pub(crate) fn text_cell(rec: &csv::ByteRecord, i: usize) -> String {
    rec.get(i)
        .map(|c| String::from_utf8_lossy(c).trim().to_string())
        .unwrap_or_default()
}

/// Stamp in ns of a time in seconds.
pub(crate) fn seconds_to_ns(t: f64) -> i64 {
    (t * 1e9).round() as i64
}
