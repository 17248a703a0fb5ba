//! OptiTrack Motive CSV export (Format Version 1.21 to 1.27).
//!
//! Layout (1-based lines):
//!
//! 1. metadata as `key,value` pairs, parsed as pairs in any order
//!    (`Format Version,1.23,Take Name,…,Length Units,Millimeters,…`);
//! 2. blank;
//! 3. to 6. the column model: **type** (`Marker`, `Rigid Body`, `Rigid Body Marker`,
//!    `Bone`, `Bone Marker`), **name**, **id**, **component** (`Position`,
//!    `Rotation`, `Marker Quality`, …). Format 1.23+ labels the first three rows
//!    `,Type` / `,Name` / `,ID`; format 1.21 has no labels (the rows start with `,,`);
//!    Motive 2.x/3.x (format 1.25 and later) add labelled rows after `ID`, `,Parent,…`
//!    (the parent asset of a rigid-body or skeleton marker) and, with active markers,
//!    `,ActiveID,…`. Any labelled row other than Type/Name/ID is kept in
//!    `details["extra_header_rows"]` and otherwise ignored; the component row is the one
//!    unlabelled row (`,,Position,…`);
//! 7. the axis row `Frame,Time (Seconds),X,Y,Z,…` (1.21: `Frame,Time,…`);
//! 8. on: data. Occluded markers are empty cells.
//!
//! Choices made here:
//!
//! * **Markers** are the `Position` X/Y/Z columns of `Marker`, `Rigid Body Marker`
//!   and `Bone Marker` columns, named as the file names them (`Asset:Marker`,
//!   `Unlabeled 1036`, `Rigid Body 1_1`). A name used twice gets ` (<type>)`
//!   appended, then ` #<id>` if still not unique. Unlabelled markers
//!   (names starting with `Unlabeled`) are kept; if any is present
//!   `labels_stable` is false, because Motive reassigns unlabelled ids freely
//!   and one physical marker can hop across columns.
//! * A marker with any of its three cells empty is NaN in all three.
//! * **Rigid-body poses** are parsed into [`RigidBodyTrack`]s, returned by
//!   [`read_motive_take`]; [`parse_motive_csv`] returns the markers only.
//! * **Time**: frame `n` is at `n / rate` with `rate` = `Export Frame Rate`
//!   (else `Capture Frame Rate`). The file's time column is only checked: it
//!   must agree within 0.5 ms (Motive 1.23 rounds it to 1 ms), else the row is an
//!   error. Without a stated rate the time column itself is used.
//! * **Units**: `Length Units` Meters / Centimeters / Millimeters (also Inches);
//!   a file without the key is taken as metres and recorded as `unknown (assumed m)`.
//! * A file with no marker columns (e.g. a rigid-body-only export of a take with
//!   no rigid bodies) is an [`Error::Unsupported`] from [`parse_motive_csv`];
//!   [`read_motive_take`] returns it with zero markers.
//! * `Capture Start Time` is parsed leniently (`2023-11-28 10.27.58.765 DU.`,
//!   `… 下午`): the raw string is kept in `details["capture_start_time"]` and a
//!   local ISO form, when it can be made, in `details["capture_start_time_iso"]`.
//!   Stamps stay relative to the take start because the file gives no time zone.
//! * `provenance.up_axis` is `y` (Motive's default global frame is Y-up,
//!   right-handed; the file does not record a custom axis convention).

use std::collections::BTreeMap;
use std::io::Read;

use super::{
    ImportOptions, LengthUnit, flexible_csv, frame_number, line_of, next_record, parse_cell,
    seconds_to_ns, show_cell,
};
use crate::error::{Error, Result};
use crate::markers::{MarkerTrajectories, Provenance};

/// Allowed disagreement between the time column and `frame / rate`, in seconds.
const TIME_TOLERANCE_S: f64 = 0.5e-3 + 1e-6;

/// The pose track of one rigid body (or bone) of a Motive take.
#[derive(Debug, Clone, PartialEq)]
pub struct RigidBodyTrack {
    /// Asset name (`Rigid Body 1`).
    pub name: String,
    /// Motive's id cell.
    pub id: String,
    /// `Rigid Body` or `Bone`.
    pub kind: String,
    /// Axis labels of the rotation columns, e.g. `["X","Y","Z","W"]` for
    /// quaternions; empty if the file has no rotation columns for it.
    pub rotation_axes: Vec<String>,
    /// Rotation values, frame-major with stride `rotation_axes.len()`; NaN = not tracked.
    pub rotation: Vec<f64>,
    /// Position per frame in metres; NaN = not tracked (all NaN if the file has no position columns).
    pub position: Vec<[f64; 3]>,
}

/// Everything a Motive CSV holds that geoswim reads.
#[derive(Debug, Clone, PartialEq)]
pub struct MotiveTake {
    /// The marker trajectories.
    pub markers: MarkerTrajectories,
    /// Rigid-body pose tracks, one per asset, in file order; frames as in `markers`.
    pub rigid_bodies: Vec<RigidBodyTrack>,
}

/// Parse a whole Motive CSV held in memory (markers only). For fuzzing and tests.
pub fn parse_motive_csv(bytes: &[u8], name: &str) -> Result<MarkerTrajectories> {
    read_motive_csv_from(bytes, name, &ImportOptions::default())
}

/// Read the markers of a Motive CSV from any reader, row by row.
///
/// A file without marker columns is an [`Error::Unsupported`].
pub fn read_motive_csv_from<R: Read>(
    reader: R,
    name: &str,
    options: &ImportOptions,
) -> Result<MarkerTrajectories> {
    Ok(read_take(reader, name, options, true)?.markers)
}

/// Read markers and rigid-body tracks of a Motive CSV. A file with no marker
/// columns gives a take with zero markers (not an error).
pub fn read_motive_take<R: Read>(
    reader: R,
    name: &str,
    options: &ImportOptions,
) -> Result<MotiveTake> {
    read_take(reader, name, options, false)
}

/// Marker-like column types.
const MARKER_TYPES: [&str; 3] = ["Marker", "Rigid Body Marker", "Bone Marker"];
/// Pose column types.
const BODY_TYPES: [&str; 2] = ["Rigid Body", "Bone"];

struct HeaderRow {
    line: u64,
    cells: Vec<String>,
}

struct BodyCols {
    track: RigidBodyTrack,
    pos_cols: Option<[usize; 3]>,
    rot_cols: Vec<usize>,
}

fn read_take<R: Read>(
    reader: R,
    name: &str,
    options: &ImportOptions,
    require_markers: bool,
) -> Result<MotiveTake> {
    let mut rdr = flexible_csv(reader);
    let mut rec = csv::ByteRecord::new();

    // --- line 1: metadata pairs
    if !next_record(&mut rdr, &mut rec, name)? {
        return Err(Error::format(name, "line 1", "empty file"));
    }
    let meta_line = line_of(&rec);
    let cells = utf8_cells(&rec, name)?;
    if cells.first().map(String::as_str) != Some("Format Version") {
        return Err(Error::format(
            name,
            format!("line {meta_line}"),
            "not a Motive CSV: the first cell is not 'Format Version'",
        ));
    }
    let mut meta: BTreeMap<String, String> = BTreeMap::new();
    for pair in cells.chunks(2) {
        let key = pair[0].trim();
        if key.is_empty() {
            continue;
        }
        let value = pair
            .get(1)
            .map(|v| v.trim().to_string())
            .unwrap_or_default();
        meta.insert(key.to_string(), value);
    }

    // --- header rows up to the `Frame,Time` axis row
    let mut header_rows: Vec<HeaderRow> = Vec::new();
    let axis_row = loop {
        if !next_record(&mut rdr, &mut rec, name)? {
            return Err(Error::format(
                name,
                format!("line {}", meta_line + header_rows.len() as u64 + 2),
                "end of file before the 'Frame,Time' column header row",
            ));
        }
        let line = line_of(&rec);
        let cells = utf8_cells(&rec, name)?;
        if cells.first().map(String::as_str) == Some("Frame") {
            break HeaderRow { line, cells };
        }
        if cells
            .first()
            .is_some_and(|c| !c.is_empty() && c.parse::<f64>().is_ok())
        {
            return Err(Error::format(
                name,
                format!("line {line}"),
                "data row before the 'Frame,Time' column header row (header row missing?)",
            ));
        }
        if header_rows.len() >= 8 {
            return Err(Error::format(
                name,
                format!("line {line}"),
                "more than 8 header rows without a 'Frame,Time' column header row",
            ));
        }
        header_rows.push(HeaderRow { line, cells });
    };
    if !axis_row.cells.get(1).is_some_and(|c| c.starts_with("Time")) {
        return Err(Error::format(
            name,
            format!("line {}, column 2", axis_row.line),
            "expected the time column header 'Time' or 'Time (Seconds)'",
        ));
    }
    let [type_row, name_row, id_row, comp_row] =
        classify_header_rows(name, &header_rows, &axis_row)?;
    let n_cols = header_rows
        .iter()
        .map(|r| r.cells.len())
        .chain(std::iter::once(axis_row.cells.len()))
        .max()
        .unwrap_or(2);
    let cell = |row: &HeaderRow, c: usize| row.cells.get(c).cloned().unwrap_or_default();

    // --- column model
    let mut marker_cols: Vec<[usize; 3]> = Vec::new();
    let mut labels: Vec<String> = Vec::new();
    let mut bodies: Vec<BodyCols> = Vec::new();
    let mut any_unlabelled = false;
    let mut renamed: Vec<String> = Vec::new();
    let mut c = 2;
    while c < n_cols {
        let kind = cell(type_row, c);
        let asset = cell(name_row, c);
        let id = cell(id_row, c);
        let comp = cell(comp_row, c);
        let axis = cell(&axis_row, c);
        let same = |k: usize| {
            cell(type_row, k) == kind
                && cell(name_row, k) == asset
                && cell(id_row, k) == id
                && cell(comp_row, k) == comp
        };
        if MARKER_TYPES.contains(&kind.as_str()) && comp == "Position" {
            let ok = axis == "X"
                && c + 2 < n_cols
                && same(c + 1)
                && same(c + 2)
                && cell(&axis_row, c + 1) == "Y"
                && cell(&axis_row, c + 2) == "Z";
            if !ok {
                return Err(Error::format(
                    name,
                    format!("line {}, column {}", axis_row.line, c + 1),
                    format!("{kind} '{asset}' position columns are not an X,Y,Z triple"),
                ));
            }
            if asset.to_ascii_lowercase().starts_with("unlabeled")
                || asset.to_ascii_lowercase().starts_with("unlabelled")
            {
                any_unlabelled = true;
            }
            let mut label = asset.clone();
            if labels.contains(&label) {
                label = format!("{asset} ({kind})");
            }
            if labels.contains(&label) {
                label = format!("{asset} ({kind}) #{id}");
            }
            let mut k = 2;
            while labels.contains(&label) {
                label = format!("{asset} ({kind}) #{id}.{k}");
                k += 1;
            }
            if label != asset {
                renamed.push(format!("'{asset}' ({kind}, column {}) → '{label}'", c + 1));
            }
            labels.push(label);
            marker_cols.push([c, c + 1, c + 2]);
            c += 3;
            continue;
        }
        if BODY_TYPES.contains(&kind.as_str()) && (comp == "Position" || comp == "Rotation") {
            let idx = match bodies
                .iter()
                .position(|b| b.track.name == asset && b.track.id == id && b.track.kind == kind)
            {
                Some(i) => i,
                None => {
                    bodies.push(BodyCols {
                        track: RigidBodyTrack {
                            name: asset.clone(),
                            id: id.clone(),
                            kind: kind.clone(),
                            rotation_axes: Vec::new(),
                            rotation: Vec::new(),
                            position: Vec::new(),
                        },
                        pos_cols: None,
                        rot_cols: Vec::new(),
                    });
                    bodies.len() - 1
                }
            };
            let body = &mut bodies[idx];
            if comp == "Position" {
                let ok = axis == "X"
                    && c + 2 < n_cols
                    && same(c + 1)
                    && same(c + 2)
                    && cell(&axis_row, c + 1) == "Y"
                    && cell(&axis_row, c + 2) == "Z"
                    && body.pos_cols.is_none();
                if !ok {
                    return Err(Error::format(
                        name,
                        format!("line {}, column {}", axis_row.line, c + 1),
                        format!("{kind} '{asset}' position columns are not one X,Y,Z triple"),
                    ));
                }
                body.pos_cols = Some([c, c + 1, c + 2]);
                c += 3;
            } else {
                body.rot_cols.push(c);
                body.track.rotation_axes.push(axis);
                c += 1;
            }
            continue;
        }
        c += 1;
    }
    if require_markers && marker_cols.is_empty() {
        let what = if bodies.is_empty() {
            "no marker and no rigid-body columns (only Frame and Time)".to_string()
        } else {
            format!(
                "no marker columns (only {} rigid-body/bone pose tracks)",
                bodies.len()
            )
        };
        return Err(Error::Unsupported {
            path: name.into(),
            message: format!("the Motive CSV holds {what}: nothing to import as markers"),
        });
    }

    // --- units, rate, details
    let (unit_factor, units_text) = match (options.units, meta.get("Length Units")) {
        (Some(u), _) => (u.to_metres(), u.symbol().to_string()),
        (None, Some(s)) => match LengthUnit::parse(s) {
            Some(u) => (u.to_metres(), u.symbol().to_string()),
            None => {
                return Err(Error::Unsupported {
                    path: name.into(),
                    message: format!("line {meta_line}: unknown Length Units '{s}'"),
                });
            }
        },
        (None, None) => (1.0, "unknown (assumed m)".to_string()),
    };
    let rate_of = |key: &str| -> Result<Option<f64>> {
        match meta.get(key) {
            None => Ok(None),
            Some(s) if s.is_empty() => Ok(None),
            Some(s) => match s.parse::<f64>() {
                Ok(v) if v.is_finite() && v > 0.0 => Ok(Some(v)),
                _ => Err(Error::format(
                    name,
                    format!("line {meta_line}"),
                    format!("'{key}' is '{s}', not a positive number"),
                )),
            },
        }
    };
    let capture_rate = rate_of("Capture Frame Rate")?;
    let export_rate = rate_of("Export Frame Rate")?;
    let rate = export_rate.or(capture_rate);

    let mut details: BTreeMap<String, String> = BTreeMap::new();
    for (k, v) in &meta {
        details.insert(k.to_ascii_lowercase().replace(' ', "_"), v.clone());
    }
    if let (Some(c), Some(e)) = (capture_rate, export_rate)
        && (c - e).abs() > 1e-9 * c.max(e)
    {
        details.insert(
            "warning_rate".into(),
            format!(
                "export rate {e} Hz differs from capture rate {c} Hz: the export was resampled"
            ),
        );
    }
    if let Some(raw) = meta.get("Capture Start Time") {
        match parse_start_time(raw) {
            Some((iso, note)) => {
                details.insert("capture_start_time_iso".into(), iso);
                if let Some(n) = note {
                    details.insert("capture_start_time_note".into(), n);
                }
            }
            None => {
                details.insert(
                    "capture_start_time_note".into(),
                    "not parsed; kept raw".into(),
                );
            }
        }
    }
    let extra: Vec<String> = header_rows
        .iter()
        .filter_map(|r| {
            let l = if r.cells.first().is_some_and(|c| c.is_empty()) {
                r.cells.get(1).cloned().unwrap_or_default()
            } else {
                r.cells.first().cloned().unwrap_or_default()
            };
            (!l.is_empty() && !matches!(l.as_str(), "Type" | "Name" | "ID")).then_some(l)
        })
        .collect();
    if !renamed.is_empty() {
        details.insert(
            "warning_duplicate_labels".into(),
            format!(
                "marker names used twice were renamed: {}",
                renamed.join(", ")
            ),
        );
    }
    if !extra.is_empty() {
        details.insert("extra_header_rows".into(), extra.join(","));
    }
    details.insert(
        "layout".into(),
        if header_rows
            .iter()
            .any(|r| r.cells.get(1).is_some_and(|c| c == "Type"))
        {
            "labelled header rows (Type/Name/ID)".into()
        } else {
            "unlabelled header rows (1.21 style)".into()
        },
    );
    details.insert(
        "time_source".into(),
        if rate.is_some() {
            "frame / rate (time column checked within 0.5 ms)".into()
        } else {
            "time column (no rate stated)".into()
        },
    );
    details.insert("rigid_bodies".into(), bodies.len().to_string());
    if units_text.starts_with("unknown") {
        details.insert(
            "units_note".into(),
            "no Length Units key: assumed metres".into(),
        );
    }
    if options.units.is_some() {
        details.insert(
            "units_override".into(),
            format!(
                "file says {:?}; overridden to {units_text}",
                meta.get("Length Units")
            ),
        );
    }

    // --- data rows
    let mut out = MarkerTrajectories::new(labels);
    out.labels_stable = !any_unlabelled;
    out.nominal_rate_hz = rate;
    let mut frame_buf: Vec<[f64; 3]> = vec![[f64::NAN; 3]; marker_cols.len()];
    let mut time_offset: Option<f64> = None;
    let mut time_disagreements = 0usize;
    while next_record(&mut rdr, &mut rec, name)? {
        let line = line_of(&rec);
        let frame = frame_number(name, &rec)?;
        let tcell = rec.get(1).unwrap_or(b"");
        let t_file = match parse_cell(tcell, false) {
            Ok(Some(t)) => t,
            _ => {
                return Err(Error::format(
                    name,
                    format!("line {line}, column 2 (Time)"),
                    format!("'{}' is not a time in seconds", show_cell(tcell)),
                ));
            }
        };
        // every cell must be a number or empty
        let mut values: Vec<Option<f64>> = Vec::with_capacity(n_cols);
        for (i, cellv) in rec.iter().enumerate().skip(2) {
            if i >= n_cols {
                if !cellv.iter().all(|b| b.is_ascii_whitespace()) {
                    return Err(Error::format(
                        name,
                        format!("line {line}, column {}", i + 1),
                        format!(
                            "value '{}' beyond the {n_cols} columns of the header",
                            show_cell(cellv)
                        ),
                    ));
                }
                continue;
            }
            match parse_cell(cellv, false) {
                Ok(v) => values.push(v),
                Err(()) => {
                    return Err(Error::format(
                        name,
                        format!(
                            "line {line}, column {} ({} {} {})",
                            i + 1,
                            cell(name_row, i),
                            cell(comp_row, i),
                            cell(&axis_row, i)
                        ),
                        format!("'{}' is not a number", show_cell(cellv)),
                    ));
                }
            }
        }
        let get = |col: usize| values.get(col - 2).copied().flatten();
        let stamp_s = match rate {
            Some(r) => {
                let nominal = frame as f64 / r;
                let off = *time_offset.get_or_insert_with(|| {
                    let d = t_file - nominal;
                    if d.abs() <= TIME_TOLERANCE_S { 0.0 } else { d }
                });
                let expected = nominal + off;
                if (t_file - expected).abs() > TIME_TOLERANCE_S && options.lenient {
                    time_disagreements += 1;
                } else if (t_file - expected).abs() > TIME_TOLERANCE_S {
                    return Err(Error::format(
                        name,
                        format!("line {line}, column 2 (Time)"),
                        format!(
                            "time {t_file} s disagrees with frame {frame} at {r} Hz \
                             ({expected:.6} s) by more than 0.5 ms (--lenient: trust the \
                             frame numbers)"
                        ),
                    ));
                }
                expected
            }
            None => t_file,
        };
        for (m, cols) in marker_cols.iter().enumerate() {
            frame_buf[m] = match (get(cols[0]), get(cols[1]), get(cols[2])) {
                (Some(x), Some(y), Some(z)) => [x * unit_factor, y * unit_factor, z * unit_factor],
                _ => [f64::NAN; 3],
            };
        }
        for b in &mut bodies {
            let p = match b.pos_cols {
                Some(cols) => match (get(cols[0]), get(cols[1]), get(cols[2])) {
                    (Some(x), Some(y), Some(z)) => {
                        [x * unit_factor, y * unit_factor, z * unit_factor]
                    }
                    _ => [f64::NAN; 3],
                },
                None => [f64::NAN; 3],
            };
            b.track.position.push(p);
            for &rc in &b.rot_cols {
                b.track.rotation.push(get(rc).unwrap_or(f64::NAN));
            }
        }
        out.push_frame(seconds_to_ns(stamp_s), frame, &frame_buf)?;
    }
    if time_disagreements > 0 {
        details.insert(
            "warning_time".into(),
            format!(
                "--lenient: the time column disagrees with frame / rate by more than 0.5 ms in \
                 {time_disagreements} rows; the frame numbers were used"
            ),
        );
    }
    if let Some(total) = meta.get("Total Exported Frames")
        && total.parse::<usize>().ok() != Some(out.n_frames())
    {
        details.insert(
            "warning_frames".into(),
            format!(
                "header says {total} exported frames, the file holds {}",
                out.n_frames()
            ),
        );
    }
    out.provenance = Provenance {
        source_format: "motive-csv".into(),
        source_file: name.to_string(),
        source_units: units_text,
        up_axis: "y".into(),
        details,
    };
    Ok(MotiveTake {
        markers: out,
        rigid_bodies: bodies.into_iter().map(|b| b.track).collect(),
    })
}

fn utf8_cells(rec: &csv::ByteRecord, name: &str) -> Result<Vec<String>> {
    let line = line_of(rec);
    rec.iter()
        .enumerate()
        .map(|(i, c)| {
            let s = std::str::from_utf8(c).map_err(|_| {
                Error::format(
                    name,
                    format!("line {line}, column {}", i + 1),
                    "header cell is not valid UTF-8",
                )
            })?;
            let s = if i == 0 {
                s.trim_start_matches('\u{feff}')
            } else {
                s
            };
            Ok(s.trim().to_string())
        })
        .collect()
}

/// Pick the type, name, id and component rows from the rows between the
/// metadata and the axis row.
fn classify_header_rows<'a>(
    name: &str,
    rows: &'a [HeaderRow],
    axis_row: &HeaderRow,
) -> Result<[&'a HeaderRow; 4]> {
    let label = |r: &HeaderRow| -> String {
        if r.cells.first().is_some_and(|c| c.is_empty()) {
            r.cells.get(1).cloned().unwrap_or_default()
        } else {
            r.cells.first().cloned().unwrap_or_default()
        }
    };
    let labelled = rows
        .iter()
        .any(|r| matches!(label(r).as_str(), "Type" | "Name" | "ID"));
    let found = || {
        rows.iter()
            .map(|r| {
                let l = label(r);
                format!(
                    "'{}' at line {}",
                    if l.is_empty() { "(component)" } else { &l },
                    r.line
                )
            })
            .collect::<Vec<_>>()
            .join(", ")
    };
    if labelled {
        let pick = |want: &str| rows.iter().find(|r| label(r) == want);
        let mut out: Vec<&HeaderRow> = Vec::new();
        for want in ["Type", "Name", "ID"] {
            match pick(want) {
                Some(r) => out.push(r),
                None => {
                    return Err(Error::format(
                        name,
                        format!("line {}", axis_row.line),
                        format!(
                            "header row '{want}' is missing before the column header row \
                             (found {})",
                            found()
                        ),
                    ));
                }
            }
        }
        // Motive 1.25+ adds labelled rows (`,Parent,…`, `,ActiveID,…`): any labelled row
        // other than Type/Name/ID is extra; the component row is the one without a label.
        let comps: Vec<&HeaderRow> = rows.iter().filter(|r| label(r).is_empty()).collect();
        if comps.len() != 1 {
            return Err(Error::format(
                name,
                format!("line {}", axis_row.line),
                format!(
                    "expected one unlabelled component row (Position/Rotation…) before the \
                     column header row, found {} (rows: {})",
                    comps.len(),
                    found()
                ),
            ));
        }
        Ok([out[0], out[1], out[2], comps[0]])
    } else {
        if rows.len() != 4 {
            return Err(Error::format(
                name,
                format!("line {}", axis_row.line),
                format!(
                    "expected 4 header rows (type, name, id, component) before the column header \
                     row, found {} (a header row is missing or extra)",
                    rows.len()
                ),
            ));
        }
        Ok([&rows[0], &rows[1], &rows[2], &rows[3]])
    }
}

/// Lenient parse of Motive's `Capture Start Time` (`2016-01-05 03.49.50.755 PM`,
/// `2023-11-28 10.27.58.765 DU.`). Returns a local ISO-8601 string and an
/// optional note; `None` if the date and time cannot be read at all.
pub fn parse_start_time(raw: &str) -> Option<(String, Option<String>)> {
    let mut tokens = raw.split_whitespace();
    let date = tokens.next()?;
    let time = tokens.next()?;
    let suffix: String = tokens.collect::<Vec<_>>().join(" ");
    let d: Vec<u32> = date
        .split(['-', '/', '.'])
        .map(|p| p.parse().ok())
        .collect::<Option<_>>()?;
    if d.len() != 3 || d[0] < 1000 || !(1..=12).contains(&d[1]) || !(1..=31).contains(&d[2]) {
        return None;
    }
    let t: Vec<&str> = time.split(['.', ':']).collect();
    if t.len() < 3 {
        return None;
    }
    let mut hour: u32 = t[0].parse().ok()?;
    let minute: u32 = t[1].parse().ok()?;
    let second: u32 = t[2].parse().ok()?;
    let frac = t.get(3).copied().unwrap_or("");
    if !frac.chars().all(|c| c.is_ascii_digit()) || hour > 23 || minute > 59 || second > 60 {
        return None;
    }
    let s = suffix.to_lowercase().replace([' ', '.'], "");
    const PM: [&str; 5] = ["pm", "du", "下午", "오후", "午後"];
    const AM: [&str; 5] = ["am", "de", "上午", "오전", "午前"];
    let mut note = None;
    if PM.contains(&s.as_str()) {
        if hour < 12 {
            hour += 12;
        }
    } else if AM.contains(&s.as_str()) {
        if hour == 12 {
            hour = 0;
        }
    } else if !s.is_empty() {
        note = Some(format!(
            "AM/PM marker '{suffix}' not recognised: hour kept as written"
        ));
    }
    let frac = if frac.is_empty() {
        String::new()
    } else {
        format!(".{frac}")
    };
    Some((
        format!(
            "{:04}-{:02}-{:02}T{hour:02}:{minute:02}:{second:02}{frac}",
            d[0], d[1], d[2]
        ),
        note,
    ))
}
