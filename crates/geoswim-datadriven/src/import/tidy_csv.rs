//! geoswim's tidy CSV: one row per (time, marker).
//!
//! ```text
//! # units: mm            (optional; default metres)
//! # up_axis: z           (optional; default unknown)
//! time,marker,x,y,z,valid,frame
//! 0.00,head,1.0,2.0,3.0,1,0
//! 0.00,tail,NaN,NaN,NaN,0,0
//! ```
//!
//! * Columns are found by name (case-insensitive) in any order; `time`,
//!   `marker`, `x`, `y`, `z` are required, `valid` (`1/0`, `true/false`) and
//!   `frame` (integer) optional; other columns are ignored.
//! * Rows may come in any order; frames are the distinct times, sorted.
//!   Markers are ordered by first appearance. A (time, marker) pair with no
//!   row is NaN (not seen).
//! * Empty or `NaN` coordinates mean "not seen" and must be so in all three
//!   coordinates (a partly missing point is an error); `valid = 0` makes the
//!   point NaN whatever its coordinates.
//! * A duplicate (time, marker) is an error naming both lines.
//! * Units: metres unless a `# units: <unit>` comment before the header says
//!   otherwise, or [`ImportOptions::units`] overrides it.
//! * Comment lines start with `#`; a units comment after the header is an error.

use std::collections::{BTreeMap, HashMap};
use std::io::Read;

use super::{
    ImportOptions, LengthUnit, flexible_csv, line_of, next_record, parse_cell, seconds_to_ns,
    show_cell,
};
use crate::error::{Error, Result};
use crate::markers::{MarkerTrajectories, Provenance};

/// Parse a whole tidy CSV held in memory. For fuzzing and tests.
pub fn parse_tidy_csv(bytes: &[u8], name: &str) -> Result<MarkerTrajectories> {
    read_tidy_csv_from(bytes, name, &ImportOptions::default())
}

struct Cols {
    time: usize,
    marker: usize,
    xyz: [usize; 3],
    valid: Option<usize>,
    frame: Option<usize>,
}

struct FrameRows {
    frame: Option<(u64, u64)>,
    points: Vec<(usize, [f64; 3])>,
}

/// Read a tidy CSV from any reader.
pub fn read_tidy_csv_from<R: Read>(
    reader: R,
    name: &str,
    options: &ImportOptions,
) -> Result<MarkerTrajectories> {
    let mut rdr = flexible_csv(reader);
    let mut rec = csv::ByteRecord::new();
    let mut unit: Option<LengthUnit> = None;
    let mut up_axis = "unknown".to_string();
    let mut details = BTreeMap::new();

    // --- comments and header
    let cols = loop {
        if !next_record(&mut rdr, &mut rec, name)? {
            return Err(Error::format(
                name,
                "end of file",
                "no header row 'time,marker,x,y,z'",
            ));
        }
        let line = line_of(&rec);
        let joined = comment_text(&rec);
        if let Some(text) = joined {
            if let Some((key, value)) = directive(&text) {
                match key.as_str() {
                    "units" | "unit" => {
                        unit = Some(LengthUnit::parse(&value).ok_or_else(|| {
                            Error::format(
                                name,
                                format!("line {line}"),
                                format!("unknown unit '{value}' in the units comment"),
                            )
                        })?);
                    }
                    "up_axis" | "up" => up_axis = value.to_ascii_lowercase(),
                    _ => {
                        details.insert(format!("comment_{key}"), value);
                    }
                }
            }
            continue;
        }
        let names: Vec<String> = rec
            .iter()
            .enumerate()
            .map(|(i, c)| {
                let s = String::from_utf8_lossy(c).trim().to_ascii_lowercase();
                if i == 0 {
                    s.trim_start_matches('\u{feff}').to_string()
                } else {
                    s
                }
            })
            .collect();
        let find = |n: &str| names.iter().position(|c| c == n);
        let need = |n: &str| {
            find(n).ok_or_else(|| {
                Error::format(
                    name,
                    format!("line {line}"),
                    format!("header has no '{n}' column (need time,marker,x,y,z)"),
                )
            })
        };
        break Cols {
            time: need("time")?,
            marker: need("marker")?,
            xyz: [need("x")?, need("y")?, need("z")?],
            valid: find("valid"),
            frame: find("frame"),
        };
    };
    let (factor, units_text) = match (options.units, unit) {
        (Some(u), _) => {
            details.insert("units_override".into(), u.symbol().into());
            (u.to_metres(), u.symbol().to_string())
        }
        (None, Some(u)) => (u.to_metres(), u.symbol().to_string()),
        (None, None) => (1.0, "m".to_string()),
    };

    // --- rows
    let mut labels: Vec<String> = Vec::new();
    let mut index: HashMap<String, usize> = HashMap::new();
    let mut frames: BTreeMap<i64, FrameRows> = BTreeMap::new();
    let mut seen: HashMap<(i64, usize), u64> = HashMap::new();
    while next_record(&mut rdr, &mut rec, name)? {
        let line = line_of(&rec);
        if let Some(text) = comment_text(&rec) {
            if directive(&text).is_some_and(|(k, _)| k == "units" || k == "unit") {
                return Err(Error::format(
                    name,
                    format!("line {line}"),
                    "a units comment must come before the header row",
                ));
            }
            continue;
        }
        let cell = |i: usize| rec.get(i).unwrap_or(b"");
        let t = match parse_cell(cell(cols.time), false) {
            Ok(Some(t)) => t,
            _ => {
                return Err(Error::format(
                    name,
                    format!("line {line}, column {} (time)", cols.time + 1),
                    format!("'{}' is not a time in seconds", show_cell(cell(cols.time))),
                ));
            }
        };
        let marker = std::str::from_utf8(cell(cols.marker))
            .map(str::trim)
            .map_err(|_| {
                Error::format(
                    name,
                    format!("line {line}, column {} (marker)", cols.marker + 1),
                    "marker name is not valid UTF-8",
                )
            })?;
        if marker.is_empty() {
            return Err(Error::format(
                name,
                format!("line {line}, column {} (marker)", cols.marker + 1),
                "empty marker name",
            ));
        }
        let mut xyz = [f64::NAN; 3];
        let mut n_missing = 0;
        for (a, v) in xyz.iter_mut().enumerate() {
            let col = cols.xyz[a];
            match parse_cell(cell(col), false) {
                Ok(Some(x)) => *v = x * factor,
                Ok(None) => n_missing += 1,
                Err(()) => {
                    return Err(Error::format(
                        name,
                        format!("line {line}, column {} ({})", col + 1, ["x", "y", "z"][a]),
                        format!("'{}' is not a number", show_cell(cell(col))),
                    ));
                }
            }
        }
        if n_missing != 0 && n_missing != 3 {
            return Err(Error::format(
                name,
                format!("line {line}"),
                "position is partly missing (some of x,y,z empty or NaN)",
            ));
        }
        if let Some(vc) = cols.valid {
            let v = String::from_utf8_lossy(cell(vc))
                .trim()
                .to_ascii_lowercase();
            match v.as_str() {
                "" | "1" | "true" | "yes" => {}
                "0" | "false" | "no" => xyz = [f64::NAN; 3],
                _ => {
                    return Err(Error::format(
                        name,
                        format!("line {line}, column {} (valid)", vc + 1),
                        format!("'{v}' is not 0/1/true/false"),
                    ));
                }
            }
        }
        let frame_no = match cols.frame {
            None => None,
            Some(fc) => Some(
                std::str::from_utf8(cell(fc))
                    .ok()
                    .and_then(|s| s.trim().parse::<u64>().ok())
                    .ok_or_else(|| {
                        Error::format(
                            name,
                            format!("line {line}, column {} (frame)", fc + 1),
                            format!("'{}' is not a frame number", show_cell(cell(fc))),
                        )
                    })?,
            ),
        };
        let m = match index.get(marker) {
            Some(&m) => m,
            None => {
                labels.push(marker.to_string());
                index.insert(marker.to_string(), labels.len() - 1);
                labels.len() - 1
            }
        };
        let key = seconds_to_ns(t);
        if let Some(prev) = seen.insert((key, m), line) {
            return Err(Error::format(
                name,
                format!("line {line}"),
                format!("duplicate row for marker '{marker}' at time {t} s (first at line {prev})"),
            ));
        }
        let entry = frames.entry(key).or_insert(FrameRows {
            frame: None,
            points: Vec::new(),
        });
        if let Some(f) = frame_no {
            match entry.frame {
                None => entry.frame = Some((f, line)),
                Some((g, gl)) if g != f => {
                    return Err(Error::format(
                        name,
                        format!("line {line}"),
                        format!("frame {f} at time {t} s, but line {gl} gives frame {g}"),
                    ));
                }
                Some(_) => {}
            }
        }
        entry.points.push((m, xyz));
    }
    if labels.is_empty() {
        return Err(Error::Unsupported {
            path: name.into(),
            message: "the tidy CSV has a header but no data rows".into(),
        });
    }

    let mut out = MarkerTrajectories::new(labels);
    let n = out.n_markers();
    let mut buf = vec![[f64::NAN; 3]; n];
    let mut last_frame: Option<u64> = None;
    for (i, (stamp, rows)) in frames.into_iter().enumerate() {
        buf.iter_mut().for_each(|p| *p = [f64::NAN; 3]);
        for (m, p) in rows.points {
            buf[m] = p;
        }
        let frame = match (cols.frame, rows.frame) {
            (Some(_), Some((f, line))) => {
                if last_frame.is_some_and(|l| f <= l) {
                    return Err(Error::format(
                        name,
                        format!("line {line}"),
                        format!("frame {f} is not after the frame of the previous time"),
                    ));
                }
                f
            }
            _ => i as u64,
        };
        last_frame = Some(frame);
        out.push_frame(stamp, frame, &buf)?;
    }
    details.insert(
        "frame_source".into(),
        if cols.frame.is_some() {
            "frame column".into()
        } else {
            "index of the sorted distinct times".into()
        },
    );
    out.labels_stable = true;
    out.nominal_rate_hz = None;
    out.provenance = Provenance {
        source_format: "tidy-csv".into(),
        source_file: name.to_string(),
        source_units: units_text,
        up_axis,
        details,
    };
    Ok(out)
}

/// The text of a comment row (first cell starts with `#`), cells re-joined.
fn comment_text(rec: &csv::ByteRecord) -> Option<String> {
    let first = rec.get(0)?;
    let first = String::from_utf8_lossy(first);
    let first = first.trim_start_matches('\u{feff}').trim_start();
    if !first.starts_with('#') {
        return None;
    }
    let rest: Vec<String> = rec
        .iter()
        .skip(1)
        .map(|c| String::from_utf8_lossy(c).into_owned())
        .collect();
    let mut s = first.trim_start_matches('#').to_string();
    for r in rest {
        s.push(',');
        s.push_str(&r);
    }
    Some(s)
}

/// `key: value` or `key = value` in a comment.
fn directive(text: &str) -> Option<(String, String)> {
    let (k, v) = text.split_once([':', '='])?;
    let k = k.trim().to_ascii_lowercase();
    if k.is_empty() || k.contains(' ') {
        return None;
    }
    Some((k, v.trim().trim_end_matches(',').trim().to_string()))
}
