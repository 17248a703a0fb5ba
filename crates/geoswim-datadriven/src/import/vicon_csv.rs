//! Vicon Nexus CSV export: its `Trajectories` section.
//!
//! A Nexus CSV is a series of sections (`Devices`, `Joints`, `Model Outputs`,
//! `Segments`, `Trajectories`). Each section is: the section name line, a rate
//! line (`100`), a names line (`Subject:Marker` in every third column), the
//! `Frame,Sub Frame,X,Y,Z,…` line, a units line (`mm`), then data rows until
//! the next section or the end of the file. Rows may be padded with trailing
//! delimiters; gaps are empty cells.
//!
//! Choices made here:
//!
//! * only the first `Trajectories` section is read; other sections are skipped
//!   (their names go to `details["skipped_sections"]`);
//! * the delimiter is sniffed from the first lines (`,` or `;`); with `;` a
//!   decimal comma is accepted in numbers;
//! * a missing units line means millimetres (Nexus's default) and is recorded as
//!   `unknown (assumed mm)`;
//! * a `Sub Frame` other than 0 in the Trajectories section is an error (it only
//!   happens in device sections);
//! * frame `n` is at `(n − 1) / rate`; `up_axis` is `z` (Vicon lab frame);
//! * `labels_stable` is false if any trajectory is unlabelled (`*12`, `Unlabeled…`).

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Read};

use super::{
    ImportOptions, LengthUnit, csv_error, frame_number, line_of, parse_cell, seconds_to_ns,
    show_cell, text_cell,
};
use crate::error::{Error, Result};
use crate::markers::{MarkerTrajectories, Provenance};

/// Section names of a Nexus CSV export.
pub const SECTION_NAMES: [&str; 6] = [
    "Trajectories",
    "Devices",
    "Joints",
    "Model Outputs",
    "Segments",
    "Trajectory",
];

/// Parse a whole Vicon Nexus CSV held in memory. For fuzzing and tests.
pub fn parse_vicon_csv(bytes: &[u8], name: &str) -> Result<MarkerTrajectories> {
    read_vicon_csv_from(bytes, name, &ImportOptions::default())
}

/// Sniff the delimiter (`,` or `;`) from the start of a file.
pub fn sniff_delimiter(head: &[u8]) -> u8 {
    let mut commas = 0usize;
    let mut semis = 0usize;
    for line in head.split(|&b| b == b'\n').take(5) {
        commas += line.iter().filter(|&&b| b == b',').count();
        semis += line.iter().filter(|&&b| b == b';').count();
    }
    if semis > commas { b';' } else { b',' }
}

fn is_section_row(rec: &csv::ByteRecord) -> Option<String> {
    let first = text_cell(rec, 0);
    let first = first.trim_start_matches('\u{feff}');
    if SECTION_NAMES.contains(&first)
        && rec
            .iter()
            .skip(1)
            .all(|c| c.iter().all(|b| b.is_ascii_whitespace()))
    {
        Some(first.to_string())
    } else {
        None
    }
}

/// Read the `Trajectories` section of a Vicon Nexus CSV from any reader, row by row.
pub fn read_vicon_csv_from<R: Read>(
    reader: R,
    name: &str,
    options: &ImportOptions,
) -> Result<MarkerTrajectories> {
    let mut buf = BufReader::with_capacity(1 << 16, reader);
    let head = buf.fill_buf().map_err(|e| Error::io(name, e))?;
    let delimiter = sniff_delimiter(head);
    let decimal_comma = delimiter == b';';
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .delimiter(delimiter)
        .from_reader(buf);
    let mut rec = csv::ByteRecord::new();
    let mut skipped: Vec<String> = Vec::new();
    let next = |rdr: &mut csv::Reader<BufReader<R>>, rec: &mut csv::ByteRecord| -> Result<bool> {
        rdr.read_byte_record(rec).map_err(|e| csv_error(name, e))
    };

    // --- find the Trajectories section
    let mut first = true;
    loop {
        if !next(&mut rdr, &mut rec)? {
            return Err(Error::Unsupported {
                path: name.into(),
                message: format!(
                    "no Trajectories section (sections found: {})",
                    if skipped.is_empty() {
                        "none".to_string()
                    } else {
                        skipped.join(", ")
                    }
                ),
            });
        }
        match is_section_row(&rec) {
            Some(s) if s == "Trajectories" || s == "Trajectory" => break,
            Some(s) => skipped.push(s),
            None if first => {
                return Err(Error::format(
                    name,
                    format!("line {}", line_of(&rec)),
                    format!(
                        "not a Vicon Nexus CSV: the first line is '{}', not a section name \
                         (Trajectories, Devices, …)",
                        show_cell(rec.get(0).unwrap_or(b""))
                    ),
                ));
            }
            None => {}
        }
        first = false;
    }

    // --- rate line
    if !next(&mut rdr, &mut rec)? {
        return Err(Error::format(
            name,
            "end of file",
            "Trajectories section without a rate line",
        ));
    }
    let rate_line = line_of(&rec);
    let rate = match parse_cell(rec.get(0).unwrap_or(b""), decimal_comma) {
        Ok(Some(r)) if r > 0.0 => r,
        _ => {
            return Err(Error::format(
                name,
                format!("line {rate_line}"),
                format!(
                    "expected the frame rate, found '{}'",
                    show_cell(rec.get(0).unwrap_or(b""))
                ),
            ));
        }
    };

    // --- names line
    if !next(&mut rdr, &mut rec)? {
        return Err(Error::format(
            name,
            "end of file",
            "Trajectories section without a names line",
        ));
    }
    let names_rec = rec.clone();
    let names_line = line_of(&names_rec);

    // --- Frame,Sub Frame,X,Y,Z line
    if !next(&mut rdr, &mut rec)? {
        return Err(Error::format(
            name,
            "end of file",
            "Trajectories section without a Frame line",
        ));
    }
    let axis_line = line_of(&rec);
    if text_cell(&rec, 0) != "Frame" || text_cell(&rec, 1) != "Sub Frame" {
        return Err(Error::format(
            name,
            format!("line {axis_line}"),
            "expected the column header 'Frame,Sub Frame,X,Y,Z,…'",
        ));
    }
    let mut labels: Vec<String> = Vec::new();
    let mut c = 2;
    let width = rec.len();
    while c < width {
        let a = text_cell(&rec, c);
        if a.is_empty() {
            break;
        }
        if a != "X" || text_cell(&rec, c + 1) != "Y" || text_cell(&rec, c + 2) != "Z" {
            return Err(Error::format(
                name,
                format!("line {axis_line}, column {}", c + 1),
                format!("expected an X,Y,Z triple, found '{a}'"),
            ));
        }
        let label = text_cell(&names_rec, c);
        if label.is_empty() {
            return Err(Error::format(
                name,
                format!("line {names_line}, column {}", c + 1),
                "no trajectory name above this X,Y,Z triple",
            ));
        }
        if labels.contains(&label) {
            return Err(Error::format(
                name,
                format!("line {names_line}, column {}", c + 1),
                format!("trajectory name '{label}' appears twice"),
            ));
        }
        labels.push(label);
        c += 3;
    }
    for k in c..width {
        if !text_cell(&rec, k).is_empty() {
            return Err(Error::format(
                name,
                format!("line {axis_line}, column {}", k + 1),
                "column header after the last X,Y,Z triple is not empty",
            ));
        }
    }
    if labels.is_empty() {
        return Err(Error::Unsupported {
            path: name.into(),
            message: format!("line {axis_line}: the Trajectories section has no trajectories"),
        });
    }
    let n = labels.len();

    // --- units line (optional)
    let mut have_row = next(&mut rdr, &mut rec)?;
    let mut units_text = "unknown (assumed mm)".to_string();
    let mut factor = 1e-3;
    if have_row && text_cell(&rec, 0).is_empty() {
        let units_line = line_of(&rec);
        let mut unit: Option<String> = None;
        for k in 2..2 + 3 * n {
            let u = text_cell(&rec, k);
            match &unit {
                None => unit = Some(u),
                Some(prev) if *prev == u => {}
                Some(prev) => {
                    return Err(Error::Unsupported {
                        path: name.into(),
                        message: format!(
                            "line {units_line}, column {}: mixed units '{prev}' and '{u}'",
                            k + 1
                        ),
                    });
                }
            }
        }
        let u = unit.unwrap_or_default();
        match LengthUnit::parse(&u) {
            Some(lu) => {
                factor = lu.to_metres();
                units_text = lu.symbol().to_string();
            }
            None => {
                return Err(Error::Unsupported {
                    path: name.into(),
                    message: format!("line {units_line}: unknown length unit '{u}'"),
                });
            }
        }
        have_row = next(&mut rdr, &mut rec)?;
    }
    if let Some(u) = options.units {
        factor = u.to_metres();
        units_text = u.symbol().to_string();
    }

    // --- data rows
    let mut out = MarkerTrajectories::new(labels);
    let mut frame_buf = vec![[f64::NAN; 3]; n];
    while have_row {
        if let Some(s) = is_section_row(&rec) {
            skipped.push(s);
            break;
        }
        let line = line_of(&rec);
        let frame = frame_number(name, &rec)?;
        let c1 = rec.get(1).unwrap_or(b"");
        match std::str::from_utf8(c1).ok().map(str::trim) {
            Some("0") | Some("") => {}
            _ => {
                return Err(Error::format(
                    name,
                    format!("line {line}, column 2 (Sub Frame)"),
                    format!(
                        "Sub Frame '{}' in the Trajectories section (expected 0)",
                        show_cell(c1)
                    ),
                ));
            }
        }
        let mut vals = [None; 3];
        for m in 0..n {
            for (a, v) in vals.iter_mut().enumerate() {
                let col = 2 + 3 * m + a;
                let cell = rec.get(col).unwrap_or(b"");
                *v = parse_cell(cell, decimal_comma).map_err(|()| {
                    Error::format(
                        name,
                        format!(
                            "line {line}, column {} ({} {})",
                            col + 1,
                            out.labels[m],
                            ["X", "Y", "Z"][a]
                        ),
                        format!("'{}' is not a number", show_cell(cell)),
                    )
                })?;
            }
            frame_buf[m] = match vals {
                [Some(x), Some(y), Some(z)] => [x * factor, y * factor, z * factor],
                _ => [f64::NAN; 3],
            };
        }
        for col in 2 + 3 * n..rec.len() {
            let cell = rec.get(col).unwrap_or(b"");
            if !cell.iter().all(|b| b.is_ascii_whitespace()) {
                return Err(Error::format(
                    name,
                    format!("line {line}, column {}", col + 1),
                    format!("value '{}' beyond the last trajectory", show_cell(cell)),
                ));
            }
        }
        let stamp = seconds_to_ns((frame as f64 - 1.0) / rate);
        out.push_frame(stamp, frame, &frame_buf)?;
        have_row = next(&mut rdr, &mut rec)?;
    }

    let mut details = BTreeMap::new();
    details.insert("section".into(), "Trajectories".into());
    details.insert("rate_hz".into(), rate.to_string());
    details.insert(
        "delimiter".into(),
        if delimiter == b';' {
            ";".into()
        } else {
            ",".into()
        },
    );
    if !skipped.is_empty() {
        details.insert("skipped_sections".into(), skipped.join(", "));
    }
    if options.units.is_some() {
        details.insert("units_override".into(), units_text.clone());
    }
    out.labels_stable = !out.labels.iter().any(|l| {
        let l = l.rsplit(':').next().unwrap_or(l);
        l.starts_with('*') || l.to_ascii_lowercase().starts_with("unlabel")
    });
    out.nominal_rate_hz = Some(rate);
    out.provenance = Provenance {
        source_format: "vicon-csv".into(),
        source_file: name.to_string(),
        source_units: units_text,
        up_axis: "z".into(),
        details,
    };
    Ok(out)
}
