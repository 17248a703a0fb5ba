//! C3D files: 3-D point data (markers).
//!
//! geoswim reads C3D with its own point reader rather than through `c3dio`
//! 0.8.0, because on the real sample files `c3dio` (checked 2026-12-14):
//!
//! * rejects the Vicon Nexus 2.4 file (`InvalidParameterData`) and the SIMI
//!   file (`ParameterNotFound("POINT","UNITS")`);
//! * decides validity from the residual's low byte only, so a valid point with
//!   a residual byte ≥ 128 reads as invalid (60 false gaps in the Qualisys file,
//!   which has none);
//! * accepts the malformed NaturalPoint file that ezc3d and py-c3d reject.
//!
//! `c3dio` stays the independent oracle of the tests. This reader handles what
//! markers need: the header, the parameter section (groups and parameters,
//! any processor), and the point part of the data section, for the Intel
//! (little-endian IEEE), DEC (little-endian words, VAX F floats) and
//! SGI/MIPS (big-endian IEEE) processors, integer or float data. Analog data
//! are skipped.
//!
//! Rules:
//!
//! * parameters override the header (`POINT:USED`, `POINT:SCALE`, `POINT:RATE`,
//!   `POINT:DATA_START`); a header/parameter disagreement is noted in `details`;
//!   `POINT:DATA_START = 0` beside a valid header value (OptiTrack Motive exports) takes
//!   the header's block, with a warning;
//! * a point whose fourth word (residual and camera mask) is negative is
//!   invalid → NaN; non-finite float coordinates → NaN;
//! * `POINT:UNITS` `mm`/`cm`/`m`, also written once per point (`mm` × N, or one string
//!   `mmmm…`, as NDI Optotrak writes it; a warning); if missing, metres are assumed and
//!   recorded as `unknown (assumed m)` (the SIMI file's values look like metres) unless
//!   [`ImportOptions::units`] says otherwise;
//! * labels are trimmed; an empty label becomes `P<n>`; a duplicate gets `#2`, `#3`…
//!   (a warning per rename);
//! * `frame_numbers` start at the header's first frame (Qualisys: 389); frame
//!   `n` is at `(n − 1) / rate`, or at `n / rate` when the first frame is 0 (stamps never
//!   negative);
//! * `up_axis` is the axis named by `POINT:Y_SCREEN` (the screen's vertical,
//!   `+Z` in Vicon files, `+Y` in BTS files) when present (`up_axis_source` =
//!   `POINT:Y_SCREEN`), else `z`, recorded as `assumed (C3D lab frame)`;
//! * the parameter section must be well formed: every record must fit in the
//!   section and the chain of records must end with a zero offset or an
//!   end-of-section; the `POINT` group must exist. A file breaking that is an
//!   [`Error::Format`] naming the byte offset. A missing `ANALOG` group (Motive, the
//!   NaturalPoint ARENA sample; ezc3d and py-c3d reject those files) is a warning: the
//!   header's analog word then sizes the frames;
//! * a data section shorter than the header's frame count is read up to its last whole
//!   frame, with a warning; a file with no points (`POINT:USED = 0`) is an
//!   [`Error::Unsupported`];
//! * warnings are `details["warning_*"]`, which cleaning passes on to the conversion
//!   report. Any panic inside the reader is caught and reported as an error.

use std::collections::BTreeMap;

use super::{ImportOptions, LengthUnit, seconds_to_ns};
use crate::error::{Error, Result};
use crate::markers::{MarkerTrajectories, Provenance};

/// Parse a C3D file held in memory.
pub fn parse_c3d(bytes: &[u8], name: &str) -> Result<MarkerTrajectories> {
    parse_c3d_with(bytes, name, &ImportOptions::default())
}

/// Parse a C3D file held in memory, with options (unit override).
pub fn parse_c3d_with(
    bytes: &[u8],
    name: &str,
    options: &ImportOptions,
) -> Result<MarkerTrajectories> {
    match std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        parse_inner(bytes, name, options)
    })) {
        Ok(r) => r,
        Err(_) => Err(Error::format(
            name,
            "unknown position",
            "the C3D reader panicked on this file (a bug: please report it)",
        )),
    }
}

/// The unit of a `POINT:UNITS` value: one entry (`mm`), several equal entries (one per
/// point, `["mm", "mm", …]`), or one string repeating a unit (`"mmmmmm"`). Returns the
/// unit and how many times it was written; `None` if the entries are not one known unit.
fn one_unit(entries: &[String]) -> Option<(String, usize)> {
    let first = entries.first()?;
    if entries.iter().all(|e| e == first) && LengthUnit::parse(first).is_some() {
        return Some((first.clone(), entries.len()));
    }
    if entries.len() == 1 {
        for unit in ["mm", "cm", "m"] {
            let n = first.len() / unit.len();
            if n > 1 && first.len() % unit.len() == 0 && *first == unit.repeat(n) {
                return Some((unit.to_string(), n));
            }
        }
    }
    None
}

/// Processor type of a C3D file: byte order and float format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Processor {
    /// Intel: little-endian, IEEE floats (type 84).
    Intel,
    /// DEC (VAX): little-endian words, VAX F floats (type 85).
    Dec,
    /// SGI/MIPS: big-endian, IEEE floats (type 86).
    Mips,
}

impl Processor {
    fn u16(self, b: [u8; 2]) -> u16 {
        match self {
            Processor::Mips => u16::from_be_bytes(b),
            _ => u16::from_le_bytes(b),
        }
    }
    fn i16(self, b: [u8; 2]) -> i16 {
        self.u16(b) as i16
    }
    fn f32(self, b: [u8; 4]) -> f32 {
        match self {
            Processor::Intel => f32::from_le_bytes(b),
            Processor::Mips => f32::from_be_bytes(b),
            // VAX F: word 1 = sign, exponent (bias 128), high fraction; word 2 =
            // low fraction; hidden bit at 0.1 → the IEEE reading of the same
            // bits is 4 × the value.
            Processor::Dec => f32::from_le_bytes([b[2], b[3], b[0], b[1]]) / 4.0,
        }
    }
    fn name(self) -> &'static str {
        match self {
            Processor::Intel => "Intel",
            Processor::Dec => "DEC",
            Processor::Mips => "SGI/MIPS",
        }
    }
}

struct Param {
    ptype: i8,
    dims: Vec<usize>,
    data: Vec<u8>,
    offset: usize,
}

struct Reader<'a> {
    bytes: &'a [u8],
    name: &'a str,
    proc: Processor,
}

impl Reader<'_> {
    fn err(&self, pos: usize, msg: impl Into<String>) -> Error {
        Error::format(self.name, format!("byte {pos}"), msg)
    }
    fn slice(&self, pos: usize, len: usize) -> Result<&[u8]> {
        pos.checked_add(len)
            .and_then(|end| self.bytes.get(pos..end))
            .ok_or_else(|| {
                self.err(
                    pos,
                    format!(
                        "file ends ({} bytes) before the {len} bytes needed here",
                        self.bytes.len()
                    ),
                )
            })
    }
    fn u8(&self, pos: usize) -> Result<u8> {
        Ok(self.slice(pos, 1)?[0])
    }
    fn u16(&self, pos: usize) -> Result<u16> {
        let s = self.slice(pos, 2)?;
        Ok(self.proc.u16([s[0], s[1]]))
    }
    fn i16(&self, pos: usize) -> Result<i16> {
        let s = self.slice(pos, 2)?;
        Ok(self.proc.i16([s[0], s[1]]))
    }
    fn f32(&self, pos: usize) -> Result<f32> {
        let s = self.slice(pos, 4)?;
        Ok(self.proc.f32([s[0], s[1], s[2], s[3]]))
    }
}

impl Param {
    fn n_elems(&self) -> usize {
        self.dims.iter().fold(1usize, |a, &d| a.saturating_mul(d))
    }
    fn ints(&self, proc: Processor) -> Vec<i64> {
        match self.ptype {
            1 => self.data.iter().map(|&b| i64::from(b)).collect(),
            2 => self
                .data
                .chunks_exact(2)
                .map(|c| i64::from(proc.i16([c[0], c[1]])))
                .collect(),
            4 => self
                .data
                .chunks_exact(4)
                .map(|c| proc.f32([c[0], c[1], c[2], c[3]]) as i64)
                .collect(),
            _ => Vec::new(),
        }
    }
    fn floats(&self, proc: Processor) -> Vec<f64> {
        match self.ptype {
            4 => self
                .data
                .chunks_exact(4)
                .map(|c| f64::from(proc.f32([c[0], c[1], c[2], c[3]])))
                .collect(),
            _ => self.ints(proc).into_iter().map(|v| v as f64).collect(),
        }
    }
    /// Character data as trimmed strings (one per column of a 2-D array).
    fn strings(&self) -> Vec<String> {
        if self.ptype != -1 {
            return Vec::new();
        }
        let width = self.dims.first().copied().unwrap_or(self.data.len()).max(1);
        self.data
            .chunks(width)
            .map(|c| {
                String::from_utf8_lossy(c)
                    .trim_matches(|ch: char| ch.is_whitespace() || ch == '\0')
                    .to_string()
            })
            .collect()
    }
}

fn parse_inner(bytes: &[u8], name: &str, options: &ImportOptions) -> Result<MarkerTrajectories> {
    if bytes.len() < 512 {
        return Err(Error::format(
            name,
            "byte 0",
            format!(
                "{} bytes: shorter than the 512-byte C3D header",
                bytes.len()
            ),
        ));
    }
    if bytes[1] != 0x50 {
        return Err(Error::format(
            name,
            "byte 1",
            format!("{:#04x} is not the C3D key 0x50", bytes[1]),
        ));
    }
    let param_block = bytes[0] as usize;
    if param_block == 0 {
        return Err(Error::format(name, "byte 0", "parameter block number is 0"));
    }
    let param_off = (param_block - 1) * 512;
    let proc_byte = *bytes.get(param_off + 3).ok_or_else(|| {
        Error::format(
            name,
            format!("byte {}", param_off + 3),
            "file ends before the parameter section",
        )
    })?;
    let proc = match proc_byte {
        84 => Processor::Intel,
        85 => Processor::Dec,
        86 => Processor::Mips,
        p => {
            return Err(Error::format(
                name,
                format!("byte {}", param_off + 3),
                format!("processor type {p} is not 84 (Intel), 85 (DEC) or 86 (SGI/MIPS)"),
            ));
        }
    };
    let r = Reader { bytes, name, proc };
    let n_param_blocks = r.u8(param_off + 2)? as usize;
    let section_end = if n_param_blocks == 0 {
        bytes.len()
    } else {
        (param_off + n_param_blocks * 512).min(bytes.len())
    };

    // --- header
    let hdr_points = r.u16(2)? as usize;
    let hdr_analog_per_frame = r.u16(4)? as usize;
    let hdr_first = r.u16(6)?;
    let hdr_last = r.u16(8)?;
    let hdr_scale = r.f32(12)?;
    let hdr_data_start = r.u16(16)? as usize;
    let hdr_rate = r.f32(20)?;

    // --- parameter section
    let mut groups: BTreeMap<i8, String> = BTreeMap::new();
    let mut raw_params: Vec<(i8, String, Param)> = Vec::new();
    let mut pos = param_off + 4;
    loop {
        if pos + 2 > section_end {
            break;
        }
        let nchar = r.u8(pos)? as i8;
        let id = r.u8(pos + 1)? as i8;
        if nchar == 0 || id == 0 {
            break;
        }
        let len = nchar.unsigned_abs() as usize;
        let pname = String::from_utf8_lossy(r.slice(pos + 2, len)?)
            .trim()
            .to_ascii_uppercase();
        let off_pos = pos + 2 + len;
        if off_pos + 2 > section_end {
            return Err(r.err(
                pos,
                format!("parameter record '{pname}' runs past the end of the parameter section"),
            ));
        }
        let next = r.i16(off_pos)?;
        let body = off_pos + 2;
        if id < 0 {
            groups.insert(-id, pname);
        } else {
            let ptype = r.u8(body)? as i8;
            if !matches!(ptype, -1 | 1 | 2 | 4) {
                return Err(r.err(
                    body,
                    format!("parameter '{pname}' has data type {ptype}, not -1, 1, 2 or 4"),
                ));
            }
            let ndims = r.u8(body + 1)? as usize;
            let dims: Vec<usize> = r
                .slice(body + 2, ndims)?
                .iter()
                .map(|&d| d as usize)
                .collect();
            let mut p = Param {
                ptype,
                dims,
                data: Vec::new(),
                offset: pos,
            };
            let n_bytes = p.n_elems().saturating_mul(ptype.unsigned_abs() as usize);
            let data_pos = body + 2 + ndims;
            if data_pos.saturating_add(n_bytes) > section_end {
                return Err(r.err(
                    pos,
                    format!(
                        "parameter '{pname}' ({n_bytes} data bytes) runs past the end of the \
                         parameter section at byte {section_end}"
                    ),
                ));
            }
            p.data = r.slice(data_pos, n_bytes)?.to_vec();
            raw_params.push((id, pname, p));
        }
        if next == 0 {
            break;
        }
        if next < 0 {
            return Err(r.err(
                off_pos,
                format!("negative offset {next} to the next parameter"),
            ));
        }
        let np = off_pos + next as usize;
        if np <= pos {
            return Err(r.err(off_pos, "parameter chain does not advance"));
        }
        pos = np;
    }
    let mut params: BTreeMap<(String, String), Param> = BTreeMap::new();
    for (gid, pname, p) in raw_params {
        let Some(g) = groups.get(&gid) else {
            return Err(r.err(
                p.offset,
                format!("parameter '{pname}' belongs to group {gid}, which is not defined"),
            ));
        };
        params.insert((g.clone(), pname), p);
    }
    let group_list = groups.values().cloned().collect::<Vec<_>>().join(",");
    if !groups.values().any(|g| g == "POINT") {
        return Err(Error::format(
            name,
            format!("byte {param_off}"),
            format!(
                "the parameter section has no POINT group, which the C3D standard requires \
                 (groups: {group_list}): there are no 3-D points to read"
            ),
        ));
    }
    let get = |g: &str, p: &str| params.get(&(g.to_string(), p.to_string()));
    let mut details: BTreeMap<String, String> = BTreeMap::new();
    if !groups.values().any(|g| g == "ANALOG") {
        // Motive and NaturalPoint ARENA write no ANALOG group when nothing analog was
        // recorded; the header's analog word (byte 4) then sizes the frames.
        details.insert(
            "warning_analog".into(),
            format!(
                "no ANALOG group, which the C3D standard requires (groups: {group_list}; \
                 written so by OptiTrack Motive and ARENA): the header's {hdr_analog_per_frame} \
                 analog samples per frame were used to size the frames"
            ),
        );
    }
    details.insert("processor".into(), proc.name().into());
    details.insert(
        "groups".into(),
        groups.values().cloned().collect::<Vec<_>>().join(","),
    );

    let used = match get("POINT", "USED").and_then(|p| p.ints(proc).first().copied()) {
        Some(u) => {
            let u = (u as u16) as usize;
            if u != hdr_points {
                details.insert(
                    "note_used".into(),
                    format!("header says {hdr_points} points, POINT:USED {u}: used the parameter"),
                );
            }
            u
        }
        None => hdr_points,
    };
    if used == 0 {
        return Err(Error::Unsupported {
            path: name.into(),
            message: format!(
                "the C3D file holds no 3-D points (POINT:USED = 0, header {hdr_points}): \
                 nothing to import as markers (it may hold analog data only)"
            ),
        });
    }
    let scale = get("POINT", "SCALE")
        .and_then(|p| p.floats(proc).first().copied())
        .unwrap_or(f64::from(hdr_scale));
    let rate = get("POINT", "RATE")
        .and_then(|p| p.floats(proc).first().copied())
        .unwrap_or(f64::from(hdr_rate));
    if !(rate.is_finite() && rate > 0.0) {
        return Err(Error::format(
            name,
            "byte 20",
            format!("point rate {rate} is not a positive number"),
        ));
    }
    let is_float = scale < 0.0;
    let data_start = match get("POINT", "DATA_START")
        .and_then(|p| p.ints(proc).first().copied())
        .map(|v| (v as u16) as usize)
    {
        Some(0) if hdr_data_start > param_block => {
            details.insert(
                "warning_data_start".into(),
                format!(
                    "POINT:DATA_START is 0 (an OptiTrack Motive export): used the header's \
                     data start block {hdr_data_start}"
                ),
            );
            hdr_data_start
        }
        Some(v) => {
            if v != hdr_data_start {
                details.insert(
                    "note_data_start".into(),
                    format!(
                        "header data start block {hdr_data_start}, POINT:DATA_START {v}: used \
                         the parameter"
                    ),
                );
            }
            v
        }
        None => hdr_data_start,
    };
    if data_start == 0 {
        return Err(Error::format(name, "byte 16", "data start block is 0"));
    }
    let data_off = (data_start - 1) * 512;

    // frames: header first/last (u16), POINT:FRAMES (u16), or TRIAL fields for long trials
    let mut first_frame = u64::from(hdr_first);
    let hdr_count = if hdr_last >= hdr_first {
        usize::from(hdr_last - hdr_first) + 1
    } else {
        0
    };
    let mut n_frames = get("POINT", "FRAMES")
        .and_then(|p| match p.ptype {
            4 => p.floats(proc).first().map(|&f| f as usize),
            _ => p.ints(proc).first().map(|&i| (i as u16) as usize),
        })
        .unwrap_or(hdr_count);
    let field = |p: &str| -> Option<u64> {
        let v = get("TRIAL", p)?.ints(proc);
        (v.len() == 2).then(|| u64::from(v[0] as u16) + 65536 * u64::from(v[1] as u16))
    };
    if let (Some(s), Some(e)) = (field("ACTUAL_START_FIELD"), field("ACTUAL_END_FIELD"))
        && e >= s
        && (e - s + 1) as usize > n_frames
    {
        n_frames = (e - s + 1) as usize;
        first_frame = s;
    }
    if let Some(lf) = get("POINT", "LONG_FRAMES").and_then(|p| p.floats(proc).first().copied())
        && lf as usize > n_frames
    {
        n_frames = lf as usize;
    }

    // units
    let file_units = get("POINT", "UNITS").map(|p| {
        let entries: Vec<String> = p.strings().into_iter().filter(|u| !u.is_empty()).collect();
        match one_unit(&entries) {
            Some((unit, n)) if n > 1 => {
                details.insert(
                    "warning_units".into(),
                    format!(
                        "POINT:UNITS holds {n} entries (one per point, as Optotrak writes it), \
                         all '{unit}': read as {unit}"
                    ),
                );
                unit
            }
            Some((unit, _)) => unit,
            None => entries.join(""),
        }
    });
    let (factor, units_text) = match (options.units, &file_units) {
        (Some(u), _) => {
            details.insert("units_override".into(), format!("file says {file_units:?}"));
            (u.to_metres(), u.symbol().to_string())
        }
        (None, Some(s)) => match LengthUnit::parse(s) {
            Some(u) => (u.to_metres(), u.symbol().to_string()),
            None => {
                return Err(Error::Unsupported {
                    path: name.into(),
                    message: format!("POINT:UNITS '{s}' is not a length unit (mm, cm, m)"),
                });
            }
        },
        (None, None) => (1.0, "unknown (assumed m)".to_string()),
    };

    // labels
    let mut labels: Vec<String> = Vec::new();
    for key in ["LABELS", "LABELS2", "LABELS3", "LABELS4"] {
        if let Some(p) = get("POINT", key) {
            labels.extend(p.strings());
        }
    }
    labels.truncate(used);
    if labels.len() < used {
        details.insert(
            "note_labels".into(),
            format!(
                "{} labels for {used} points: the rest named P<n>",
                labels.len()
            ),
        );
    }
    while labels.len() < used {
        labels.push(String::new());
    }
    let mut unique: Vec<String> = Vec::with_capacity(used);
    for (i, l) in labels.into_iter().enumerate() {
        let base = if l.is_empty() {
            format!("P{}", i + 1)
        } else {
            l
        };
        let mut cand = base.clone();
        let mut k = 2;
        while unique.contains(&cand) {
            cand = format!("{base}#{k}");
            k += 1;
        }
        if cand != base {
            details.insert(
                format!("warning_label_{:04}", i + 1),
                format!("point {}: duplicate label '{base}' renamed '{cand}'", i + 1),
            );
        }
        unique.push(cand);
    }

    // data
    let word = if is_float { 4 } else { 2 };
    let point_bytes = used * 4 * word;
    let frame_bytes = point_bytes + hdr_analog_per_frame * word;
    let need = n_frames
        .checked_mul(frame_bytes)
        .and_then(|b| b.checked_add(data_off));
    match need {
        Some(end) if end <= bytes.len() => {}
        _ => {
            let whole = bytes.len().saturating_sub(data_off) / frame_bytes.max(1);
            if whole == 0 || data_off >= bytes.len() {
                return Err(Error::format(
                    name,
                    format!("byte {data_off}"),
                    format!(
                        "data section too short: {n_frames} frames of {frame_bytes} bytes from \
                         byte {data_off} need more than the file's {} bytes, and not one whole \
                         frame is there",
                        bytes.len()
                    ),
                ));
            }
            details.insert(
                "warning_frames".into(),
                format!(
                    "the header announces {n_frames} frames but the data section holds only \
                     {whole} whole frames of {frame_bytes} bytes: read those {whole}"
                ),
            );
            n_frames = whole;
        }
    }
    let mut out = MarkerTrajectories::new(unique);
    out.labels_stable = !out.labels.iter().any(|l| {
        let l = l.rsplit(':').next().unwrap_or(l);
        l.starts_with('*') || l.to_ascii_lowercase().starts_with("unlabel")
    });
    // C3D counts frames from 1; a file whose first frame is 0 counts from 0 (stamps ≥ 0)
    let frame_origin = first_frame.min(1);
    if first_frame == 0 {
        details.insert(
            "note_first_frame".into(),
            "first frame 0: frames counted from 0 (frame n at n / rate)".into(),
        );
    }
    let mut buf = vec![[f64::NAN; 3]; used];
    let mut n_invalid = 0usize;
    let mut n_nonfinite = 0usize;
    for f in 0..n_frames {
        let base = data_off + f * frame_bytes;
        for (m, slot) in buf.iter_mut().enumerate() {
            let p = base + m * 4 * word;
            let (xyz, w) = if is_float {
                (
                    [
                        f64::from(r.f32(p)?),
                        f64::from(r.f32(p + 4)?),
                        f64::from(r.f32(p + 8)?),
                    ],
                    f64::from(r.f32(p + 12)?),
                )
            } else {
                (
                    [
                        f64::from(r.i16(p)?) * scale,
                        f64::from(r.i16(p + 2)?) * scale,
                        f64::from(r.i16(p + 4)?) * scale,
                    ],
                    f64::from(r.i16(p + 6)?),
                )
            };
            *slot = if w < 0.0 {
                n_invalid += 1;
                [f64::NAN; 3]
            } else if xyz.iter().all(|c| c.is_finite()) {
                [xyz[0] * factor, xyz[1] * factor, xyz[2] * factor]
            } else {
                n_nonfinite += 1;
                [f64::NAN; 3]
            };
        }
        let frame_number = first_frame + f as u64;
        let stamp = seconds_to_ns((frame_number - frame_origin) as f64 / rate);
        out.push_frame(stamp, frame_number, &buf)?;
    }

    // details and provenance
    details.insert(
        "data_format".into(),
        if is_float { "float" } else { "integer" }.into(),
    );
    details.insert("point_scale".into(), scale.to_string());
    details.insert("rate_hz".into(), rate.to_string());
    details.insert("first_frame".into(), first_frame.to_string());
    details.insert("invalid_points".into(), n_invalid.to_string());
    if n_nonfinite > 0 {
        details.insert("nonfinite_points".into(), n_nonfinite.to_string());
    }
    details.insert(
        "analog_samples_per_frame".into(),
        hdr_analog_per_frame.to_string(),
    );
    if let Some(u) = &file_units {
        details.insert("point_units".into(), u.clone());
    }
    for (k, key) in [
        ("COMPANY", "manufacturer_company"),
        ("SOFTWARE", "manufacturer_software"),
        ("VERSION_LABEL", "manufacturer_version"),
    ] {
        if let Some(p) = get("MANUFACTURER", k) {
            details.insert(key.into(), p.strings().join(" "));
        }
    }
    let mut up_axis = "z".to_string();
    match get("POINT", "Y_SCREEN").map(|p| p.strings().join("")) {
        Some(ys) => {
            details.insert("y_screen".into(), ys.clone());
            let axis = ys.trim_start_matches(['+', '-']).to_ascii_lowercase();
            if matches!(axis.as_str(), "x" | "y" | "z") {
                up_axis = axis;
                details.insert("up_axis_source".into(), "POINT:Y_SCREEN".into());
            } else {
                details.insert("up_axis_source".into(), "assumed (C3D lab frame)".into());
            }
        }
        None => {
            details.insert("up_axis_source".into(), "assumed (C3D lab frame)".into());
        }
    }
    if let Some(x) = get("POINT", "X_SCREEN") {
        details.insert("x_screen".into(), x.strings().join(""));
    }
    out.nominal_rate_hz = Some(rate);
    out.provenance = Provenance {
        source_format: "c3d".into(),
        source_file: name.to_string(),
        source_units: units_text,
        up_axis,
        details,
    };
    Ok(out)
}
