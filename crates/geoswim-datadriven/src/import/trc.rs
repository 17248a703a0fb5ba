//! OpenSim / Motion Analysis TRC files (`.trc`, "track row column").
//!
//! Layout (tab-separated; 1-based lines), as OpenSim writes it and reads it
//! (`TRCFileAdapter`; the format began with Motion Analysis EVaRT/Cortex):
//!
//! ```text
//! PathFileType  4  (X/Y/Z)  walk.trc
//! DataRate  CameraRate  NumFrames  NumMarkers  Units  OrigDataRate  OrigDataStartFrame  OrigNumFrames
//! 100.00    100.00      3          2           mm     100.00        1                   3
//! Frame#  Time   RASI              LASI
//!                X1    Y1    Z1    X2    Y2    Z2
//!                                                         (optional blank line)
//! 1       0.000  10.0  950.0 120.0 12.0  951.0 -120.0
//! ```
//!
//! * Line 2 names the fields of line 3 and is matched by name (`DataRate`, `Units`,
//!   `NumMarkers`, …), not by position.
//! * Marker names are every non-empty cell of line 4 from column 3 on, each owning
//!   three columns; `NumMarkers` must agree with them.
//! * A marker not seen is empty cells or `NaN` (a row may also stop early: the missing
//!   markers are NaN); a marker with only some of its three cells is NaN.
//! * **Time** is the file's `Time` column (OpenSim uses it as is); frames keep `Frame#`.
//! * **Units**: `Units` (`mm`, `m`, `cm`), overridable with [`ImportOptions::units`].
//! * `provenance.up_axis` is `y`, OpenSim's convention (Y up, X forward), recorded as
//!   `up_axis_source = convention (OpenSim: Y up)`: clear planarity of the data overrides it.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};

use super::{ImportOptions, LengthUnit, seconds_to_ns};
use crate::error::{Error, Result};
use crate::markers::{MarkerTrajectories, Provenance};

/// Parse a whole TRC file held in memory. For fuzzing and tests.
pub fn parse_trc(bytes: &[u8], name: &str) -> Result<MarkerTrajectories> {
    read_trc_from(bytes, name, &ImportOptions::default())
}

fn cells(line: &str) -> Vec<&str> {
    line.trim_end_matches(['\r', '\n'])
        .split('\t')
        .map(str::trim)
        .collect()
}

/// Read a TRC file from any reader, row by row.
pub fn read_trc_from<R: Read>(
    reader: R,
    name: &str,
    options: &ImportOptions,
) -> Result<MarkerTrajectories> {
    let mut lines = BufReader::new(reader).lines();
    let mut line_no = 0u64;
    let mut next = |what: &str| -> Result<(u64, String)> {
        line_no += 1;
        match lines.next() {
            Some(Ok(l)) => Ok((line_no, l)),
            Some(Err(e)) => Err(Error::io(name, e)),
            None => Err(Error::format(
                name,
                format!("line {line_no}"),
                format!("end of file before {what}"),
            )),
        }
    };
    let (_, l1) = next("the PathFileType line")?;
    let l1 = l1.trim_start_matches('\u{feff}');
    if cells(l1).first().copied() != Some("PathFileType") {
        return Err(Error::format(
            name,
            "line 1",
            "not a TRC file: the first cell is not 'PathFileType'",
        ));
    }
    let (n2, keys) = next("the DataRate header line")?;
    let (n3, values) = next("the DataRate values line")?;
    let keys: Vec<String> = cells(&keys).iter().map(|s| s.to_string()).collect();
    let values: Vec<String> = cells(&values).iter().map(|s| s.to_string()).collect();
    if !keys.iter().any(|k| k == "DataRate") {
        return Err(Error::format(
            name,
            format!("line {n2}"),
            "expected the header 'DataRate CameraRate NumFrames NumMarkers Units …'",
        ));
    }
    let meta: BTreeMap<String, String> = keys
        .iter()
        .zip(values.iter().chain(std::iter::repeat(&String::new())))
        .filter(|(k, _)| !k.is_empty())
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let number = |key: &str| -> Result<Option<f64>> {
        match meta.get(key).map(String::as_str) {
            None | Some("") => Ok(None),
            Some(v) => v.parse::<f64>().map(Some).map_err(|_| {
                Error::format(
                    name,
                    format!("line {n3}"),
                    format!("{key} '{v}' is not a number"),
                )
            }),
        }
    };
    let rate = number("DataRate")?.filter(|r| r.is_finite() && *r > 0.0);
    let n_markers_declared = number("NumMarkers")?;
    let n_frames_declared = number("NumFrames")?;
    let file_units = meta.get("Units").cloned().unwrap_or_default();
    let (factor, units_text) = match (options.units, LengthUnit::parse(&file_units)) {
        (Some(u), _) => (u.to_metres(), u.symbol().to_string()),
        (None, Some(u)) => (u.to_metres(), u.symbol().to_string()),
        (None, None) if file_units.is_empty() => (1.0, "unknown (assumed m)".to_string()),
        (None, None) => {
            return Err(Error::Unsupported {
                path: name.into(),
                message: format!("line {n3}: Units '{file_units}' is not mm, cm or m"),
            });
        }
    };

    // marker names (line 4) and the X1/Y1/Z1 row (line 5)
    let (n4, names_line) = next("the Frame#/Time marker-name line")?;
    let names = cells(&names_line);
    if names.first().copied() != Some("Frame#") || names.get(1).copied() != Some("Time") {
        return Err(Error::format(
            name,
            format!("line {n4}"),
            "expected the marker-name line 'Frame#<TAB>Time<TAB><marker>…'",
        ));
    }
    let mut labels: Vec<String> = Vec::new();
    let mut starts: Vec<usize> = Vec::new();
    for (c, cell) in names.iter().enumerate().skip(2) {
        if !cell.is_empty() {
            if (c - 2) % 3 != 0 {
                return Err(Error::format(
                    name,
                    format!("line {n4}, column {}", c + 1),
                    format!("marker '{cell}' does not start a group of three X/Y/Z columns"),
                ));
            }
            labels.push(cell.to_string());
            starts.push(c);
        }
    }
    if labels.is_empty() {
        return Err(Error::Unsupported {
            path: name.into(),
            message: format!("line {n4}: the TRC file names no markers"),
        });
    }
    let mut details: BTreeMap<String, String> = BTreeMap::new();
    if let Some(n) = n_markers_declared
        && n as usize != labels.len()
    {
        details.insert(
            "warning_markers".into(),
            format!(
                "NumMarkers says {n}, the marker-name line names {}: used the names",
                labels.len()
            ),
        );
    }
    let mut unique: Vec<String> = Vec::with_capacity(labels.len());
    for l in labels {
        let mut cand = l.clone();
        let mut k = 2;
        while unique.contains(&cand) {
            cand = format!("{l}#{k}");
            k += 1;
        }
        if cand != l {
            details.insert(
                format!("warning_label_{:04}", unique.len() + 1),
                format!("duplicate marker name '{l}' renamed '{cand}'"),
            );
        }
        unique.push(cand);
    }
    let (n5, axes) = next("the X1/Y1/Z1 axis line")?;
    let axes = cells(&axes);
    for (m, &c) in starts.iter().enumerate() {
        for (k, a) in ["X", "Y", "Z"].iter().enumerate() {
            let cell = axes.get(c + k).copied().unwrap_or("");
            if !cell.to_ascii_uppercase().starts_with(a) {
                return Err(Error::format(
                    name,
                    format!("line {n5}, column {}", c + k + 1),
                    format!(
                        "expected {a}{} for marker '{}', found '{cell}'",
                        m + 1,
                        unique[m]
                    ),
                ));
            }
        }
    }

    // data
    let mut out = MarkerTrajectories::new(unique);
    let mut buf = vec![[f64::NAN; 3]; starts.len()];
    for line in lines {
        line_no += 1;
        let line = line.map_err(|e| Error::io(name, e))?;
        if line.trim().is_empty() {
            continue;
        }
        let row = cells(&line);
        let frame: u64 = row[0].parse().map_err(|_| {
            Error::format(
                name,
                format!("line {line_no}, column 1 (Frame#)"),
                format!("'{}' is not a frame number", row[0]),
            )
        })?;
        let t: f64 = row
            .get(1)
            .and_then(|s| s.parse().ok())
            .filter(|t: &f64| t.is_finite())
            .ok_or_else(|| {
                Error::format(
                    name,
                    format!("line {line_no}, column 2 (Time)"),
                    format!("'{}' is not a time in seconds", row.get(1).unwrap_or(&"")),
                )
            })?;
        for (m, &c) in starts.iter().enumerate() {
            let mut p = [f64::NAN; 3];
            for (k, slot) in p.iter_mut().enumerate() {
                let cell = row.get(c + k).copied().unwrap_or("");
                if cell.is_empty() {
                    continue;
                }
                let v: f64 = cell.parse().map_err(|_| {
                    Error::format(
                        name,
                        format!("line {line_no}, column {}", c + k + 1),
                        format!("'{cell}' is not a number"),
                    )
                })?;
                *slot = v * factor;
            }
            buf[m] = if p.iter().all(|v| v.is_finite()) {
                p
            } else {
                [f64::NAN; 3]
            };
        }
        out.push_frame(seconds_to_ns(t), frame, &buf)?;
    }
    if let Some(n) = n_frames_declared
        && n as usize != out.n_frames()
    {
        details.insert(
            "warning_frames".into(),
            format!(
                "NumFrames says {n}, the file holds {} frames",
                out.n_frames()
            ),
        );
    }
    for (k, v) in &meta {
        details.insert(format!("trc_{}", k.to_ascii_lowercase()), v.clone());
    }
    details.insert("up_axis_source".into(), "convention (OpenSim: Y up)".into());
    if options.units.is_some() {
        details.insert(
            "units_override".into(),
            format!("file says '{file_units}'; overridden to {units_text}"),
        );
    }
    out.nominal_rate_hz = rate;
    out.provenance = Provenance {
        source_format: "trc".into(),
        source_file: name.to_string(),
        source_units: units_text,
        up_axis: "y".into(),
        details,
    };
    Ok(out)
}
