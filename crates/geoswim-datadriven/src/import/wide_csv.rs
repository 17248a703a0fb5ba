//! Wide CSV: one row per frame, three columns per marker.
//!
//! ```text
//! Time,head_X,head_Y,head_Z,tail_X,tail_Y,tail_Z
//! 0.00,0.10,0.02,0.00,-0.10,0.01,0.00
//! ```
//!
//! The layout pandas and MATLAB users export (`df.to_csv`, `writetable`), and what
//! several tracking tools write (DeepLabCut-3D and Theia exports flattened to CSV,
//! Vicon device CSVs reduced to markers): a `Time` column (`time`, `Time (s)`,
//! `timestamp`), an optional `Frame` column, and `<marker>_X`, `<marker>_Y`,
//! `<marker>_Z` triples (any case; `.` or a space instead of `_` too). Other columns
//! are ignored and listed in `details["ignored_columns"]`.
//!
//! * Time in seconds (`Time (ms)` in milliseconds); frames count rows from 0 without a
//!   `Frame` column.
//! * Units: metres unless a `# units: <unit>` comment line before the header says
//!   otherwise or [`ImportOptions::units`] overrides it; without either a warning says
//!   metres were assumed.
//! * Empty or `NaN` cells: not seen (NaN in all three coordinates).
//! * The up axis is unknown (decided from the data when cleaning).

use std::collections::BTreeMap;
use std::io::Read;

use super::{
    ImportOptions, LengthUnit, flexible_csv, line_of, next_record, parse_cell, seconds_to_ns,
    show_cell,
};
use crate::error::{Error, Result};
use crate::markers::{MarkerTrajectories, Provenance};

/// Parse a whole wide CSV held in memory. For fuzzing and tests.
pub fn parse_wide_csv(bytes: &[u8], name: &str) -> Result<MarkerTrajectories> {
    read_wide_csv_from(bytes, name, &ImportOptions::default())
}

/// The marker name and axis (0, 1, 2) of a column `<marker>_X` (also `.X`, ` X`).
pub(crate) fn marker_axis(column: &str) -> Option<(&str, usize)> {
    let c = column.trim();
    let (cut, _) = c.char_indices().last()?;
    let (stem, last) = c.split_at(cut);
    let axis = match last {
        "X" | "x" => 0,
        "Y" | "y" => 1,
        "Z" | "z" => 2,
        _ => return None,
    };
    let stem = stem.strip_suffix(['_', '.', ' '])?;
    (!stem.trim().is_empty()).then_some((stem.trim(), axis))
}

/// Time-column scale to seconds: `time`, `time (s)`, `timestamp` → 1; `time (ms)` → 1e-3.
pub(crate) fn time_scale(column: &str) -> Option<f64> {
    let c = column.trim().to_ascii_lowercase();
    match c.as_str() {
        "time" | "t" | "time (s)" | "time(s)" | "time_s" | "time (seconds)" | "timestamp"
        | "seconds" => Some(1.0),
        "time (ms)" | "time(ms)" | "time_ms" => Some(1e-3),
        _ => None,
    }
}

/// Whether a header row is a wide CSV header: a time column and at least one X/Y/Z triple.
pub(crate) fn is_wide_header(cells: &[String]) -> bool {
    cells.iter().any(|c| time_scale(c).is_some())
        && cells.windows(3).any(|w| {
            matches!(
                (marker_axis(&w[0]), marker_axis(&w[1]), marker_axis(&w[2])),
                (Some((a, 0)), Some((b, 1)), Some((c, 2))) if a == b && b == c
            )
        })
}

/// Read a wide CSV from any reader, row by row.
pub fn read_wide_csv_from<R: Read>(
    reader: R,
    name: &str,
    options: &ImportOptions,
) -> Result<MarkerTrajectories> {
    let mut rdr = flexible_csv(reader);
    let mut rec = csv::ByteRecord::new();
    let mut file_unit: Option<LengthUnit> = None;
    let header = loop {
        if !next_record(&mut rdr, &mut rec, name)? {
            return Err(Error::format(
                name,
                "end of file",
                "no header row 'Time,<marker>_X,<marker>_Y,<marker>_Z,…'",
            ));
        }
        let cells: Vec<String> = rec
            .iter()
            .map(|c| {
                String::from_utf8_lossy(c)
                    .trim()
                    .trim_start_matches('\u{feff}')
                    .to_string()
            })
            .collect();
        if let Some(first) = cells.first()
            && first.starts_with('#')
        {
            let text = cells.join(",");
            let body = text.trim_start_matches('#').trim();
            if let Some((k, v)) = body.split_once(':')
                && k.trim().eq_ignore_ascii_case("units")
            {
                file_unit = Some(LengthUnit::parse(v).ok_or_else(|| {
                    Error::format(
                        name,
                        format!("line {}", line_of(&rec)),
                        format!("'{}' is not a length unit (m, cm, mm, in)", v.trim()),
                    )
                })?);
            }
            continue;
        }
        break (line_of(&rec), cells);
    };
    let (header_line, cells) = header;
    let time_col = cells
        .iter()
        .position(|c| time_scale(c).is_some())
        .ok_or_else(|| Error::format(name, format!("line {header_line}"), "no Time column"))?;
    let t_scale = time_scale(&cells[time_col]).unwrap_or(1.0);
    let frame_col = cells.iter().position(|c| {
        matches!(
            c.to_ascii_lowercase().as_str(),
            "frame" | "frame#" | "frames"
        )
    });
    let mut labels: Vec<String> = Vec::new();
    let mut cols: Vec<[usize; 3]> = Vec::new();
    let mut ignored: Vec<String> = Vec::new();
    let mut c = 0;
    while c < cells.len() {
        if c == time_col || Some(c) == frame_col {
            c += 1;
            continue;
        }
        let triple = (
            marker_axis(&cells[c]),
            cells.get(c + 1).and_then(|s| marker_axis(s)),
            cells.get(c + 2).and_then(|s| marker_axis(s)),
        );
        if let (Some((a, 0)), Some((b, 1)), Some((d, 2))) = triple
            && a == b
            && b == d
        {
            if labels.iter().any(|l| l == a) {
                return Err(Error::format(
                    name,
                    format!("line {header_line}, column {}", c + 1),
                    format!("marker '{a}' has two X/Y/Z triples"),
                ));
            }
            labels.push(a.to_string());
            cols.push([c, c + 1, c + 2]);
            c += 3;
            continue;
        }
        if !cells[c].is_empty() {
            ignored.push(cells[c].clone());
        }
        c += 1;
    }
    if labels.is_empty() {
        return Err(Error::Unsupported {
            path: name.into(),
            message: format!(
                "line {header_line}: no <marker>_X,<marker>_Y,<marker>_Z column triple"
            ),
        });
    }
    let mut details: BTreeMap<String, String> = BTreeMap::new();
    let (factor, units_text) = match (options.units, file_unit) {
        (Some(u), _) => {
            details.insert(
                "units_override".into(),
                format!(
                    "file says {:?}; overridden to {}",
                    file_unit.map(|u| u.symbol()),
                    u.symbol()
                ),
            );
            (u.to_metres(), u.symbol().to_string())
        }
        (None, Some(u)) => (u.to_metres(), u.symbol().to_string()),
        (None, None) => {
            details.insert(
                "warning_units".into(),
                "the wide CSV states no unit: metres assumed (give --units mm if the values \
                 are millimetres)"
                    .into(),
            );
            (1.0, "unknown (assumed m)".to_string())
        }
    };
    if !ignored.is_empty() {
        details.insert("ignored_columns".into(), ignored.join(","));
    }
    let mut out = MarkerTrajectories::new(labels);
    let mut buf = vec![[f64::NAN; 3]; cols.len()];
    let mut row = 0u64;
    while next_record(&mut rdr, &mut rec, name)? {
        let line = line_of(&rec);
        let num = |i: usize| -> Result<Option<f64>> {
            let cell = rec.get(i).unwrap_or(b"");
            parse_cell(cell, false).map_err(|()| {
                Error::format(
                    name,
                    format!("line {line}, column {} ({})", i + 1, cells[i]),
                    format!("'{}' is not a number", show_cell(cell)),
                )
            })
        };
        let t = num(time_col)?.ok_or_else(|| {
            Error::format(
                name,
                format!("line {line}, column {} ({})", time_col + 1, cells[time_col]),
                "empty time",
            )
        })? * t_scale;
        let frame = match frame_col {
            Some(fc) => match num(fc)? {
                Some(f) if f >= 0.0 && f.fract() == 0.0 => f as u64,
                _ => {
                    return Err(Error::format(
                        name,
                        format!("line {line}, column {} (Frame)", fc + 1),
                        "not a frame number",
                    ));
                }
            },
            None => row,
        };
        for (m, c) in cols.iter().enumerate() {
            buf[m] = match (num(c[0])?, num(c[1])?, num(c[2])?) {
                (Some(x), Some(y), Some(z)) => [x * factor, y * factor, z * factor],
                _ => [f64::NAN; 3],
            };
        }
        out.push_frame(seconds_to_ns(t), frame, &buf)?;
        row += 1;
    }
    if out.n_frames() >= 2 {
        let span = (out.stamps_ns[out.n_frames() - 1] - out.stamps_ns[0]) as f64 * 1e-9;
        if span > 0.0 {
            out.nominal_rate_hz = Some((out.n_frames() - 1) as f64 / span);
        }
    }
    out.provenance = Provenance {
        source_format: "wide-csv".into(),
        source_file: name.to_string(),
        source_units: units_text,
        up_axis: "unknown".into(),
        details,
    };
    Ok(out)
}
