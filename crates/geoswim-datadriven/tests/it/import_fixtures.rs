//! The importers against the small fixtures of `tests/fixtures/import/`,
//! written by `make_import_fixtures.py`. Ground truth (from the generator):
//! marker `m`, frame `f` is at `P(m, f) = (100m + f, −50m + 0.25f, 1000 + 0.5f)` mm.
#![allow(missing_docs)]

use std::path::PathBuf;

use geoswim_datadriven::Error;
use geoswim_datadriven::MarkerTrajectories;
use geoswim_datadriven::import::{
    Format, ImportOptions, LengthUnit, read_recording, read_recording_with, tidy_csv,
};

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/import")
        .join(name)
}

/// The generators' ground truth P(m, f) in metres (here and in `import_vendor_layouts`).
pub(crate) fn p_m(m: usize, f: usize) -> [f64; 3] {
    let (m, f) = (m as f64, f as f64);
    [
        (100.0 * m + f) * 1e-3,
        (-50.0 * m + 0.25 * f) * 1e-3,
        (1000.0 + 0.5 * f) * 1e-3,
    ]
}

/// Asserts that `marker` at frame `f` of `r` is within `tol_m` metres of the ground truth of
/// marker `truth`.
pub(crate) fn assert_is_truth(
    r: &MarkerTrajectories,
    f: usize,
    marker: usize,
    truth: usize,
    tol_m: f64,
) {
    let (a, b) = (r.position(f, marker), p_m(truth, f));
    for k in 0..3 {
        assert!(
            (a[k] - b[k]).abs() <= tol_m,
            "frame {f} marker {marker} axis {k}: {} vs {}",
            a[k],
            b[k]
        );
    }
}

/// Asserts that every marker of the first `frames` frames of `r` (`(frames, markers)`) is its
/// ground truth within `tol_m` metres, except marker `absent.0` at frame `absent.1`, which is
/// not visible.
fn assert_truth_but(
    r: &MarkerTrajectories,
    (frames, markers): (usize, usize),
    absent: (usize, usize),
    tol_m: f64,
    what: &str,
) {
    for f in 0..frames {
        for m in 0..markers {
            if (m, f) == absent {
                assert!(!r.visible(f, m), "{what}: marker {m} frame {f} is absent");
            } else {
                assert_at(r, f, m, tol_m);
            }
        }
    }
}

fn assert_at(r: &MarkerTrajectories, f: usize, m: usize, tol_m: f64) {
    assert_is_truth(r, f, m, m, tol_m);
}

fn read(name: &str) -> MarkerTrajectories {
    let r = read_recording(&fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    r.validate(name).expect("invariants");
    r
}

fn format_error(name: &str) -> (String, String) {
    match read_recording(&fixture(name)) {
        Err(Error::Format {
            position, message, ..
        }) => (position, message),
        other => panic!("{name}: expected a Format error, got {other:?}"),
    }
}

// ---------------------------------------------------------------- C3D

#[test]
fn c3d_written_by_ezc3d() {
    let r = read("ezc3d_intel_float.c3d");
    assert_eq!((r.n_markers(), r.n_frames()), (3, 5));
    assert_eq!(r.labels, ["m0", "m1", "m2"]);
    assert_eq!(r.nominal_rate_hz, Some(100.0));
    assert_eq!(r.provenance.source_units, "mm");
    assert_eq!(r.frame_numbers, [1, 2, 3, 4, 5]);
    assert_eq!(
        r.stamps_ns,
        [0, 10_000_000, 20_000_000, 30_000_000, 40_000_000]
    );
    // the NaN point is invalid, not zero
    assert_truth_but(&r, (5, 3), (1, 2), 1e-7, "ezc3d_intel_float.c3d");
}

#[test]
fn c3d_big_endian_and_int_variants() {
    for name in [
        "handmade_mips_float.c3d",
        "handmade_mips_int.c3d",
        "handmade_intel_int.c3d",
    ] {
        let r = read(name);
        assert_eq!(r.labels, ["LEFT", "RGHT"], "{name}");
        assert_eq!(r.frame_numbers, [10, 11, 12, 13], "{name}: first frame 10");
        assert_eq!(r.stamps_ns[0], 180_000_000, "{name}: (10 − 1) / 50 Hz");
        assert_eq!(r.nominal_rate_hz, Some(50.0));
        assert_eq!(r.provenance.source_units, "mm");
        // int scale 0.25 mm: every value is an exact multiple
        assert_truth_but(&r, (4, 2), (1, 1), 1e-9, name);
    }
}

#[test]
fn c3d_truncated_and_garbage_are_errors() {
    let bytes = std::fs::read(fixture("handmade_mips_float.c3d")).expect("read");
    // data from byte 1024, 32-byte frames: a cut before the first whole frame fails
    for cut in [0, 1, 100, 511, 600, 1024, 1050] {
        let r = geoswim_datadriven::import::c3d::parse_c3d(&bytes[..cut], "cut");
        assert!(r.is_err(), "cut at {cut} must fail");
    }
    // a cut inside the data section keeps the whole frames before it, with a warning
    let r = geoswim_datadriven::import::c3d::parse_c3d(&bytes[..1100], "cut").expect("2 frames");
    assert_eq!(r.n_frames(), 2);
    assert!(r.provenance.details["warning_frames"].contains("only 2 whole frames"));
    let mut bad = bytes.clone();
    bad[512 + 3] = 99; // processor type
    match geoswim_datadriven::import::c3d::parse_c3d(&bad, "bad") {
        Err(Error::Format { position, .. }) => assert_eq!(position, "byte 515"),
        other => panic!("{other:?}"),
    }
}

#[test]
fn c3d_units_override() {
    let opts = ImportOptions {
        units: Some(LengthUnit::Metres),
        ..ImportOptions::default()
    };
    let r = read_recording_with(&fixture("handmade_intel_int.c3d"), &opts).expect("read");
    assert!(
        (r.position(0, 0)[2] - 1000.0).abs() < 1e-9,
        "taken as metres"
    );
}

// ---------------------------------------------------------------- Motive

#[test]
fn motive_tiny_centimetres_crlf() {
    let r = read("motive_tiny_fmt1.23.csv");
    assert_eq!(r.labels, ["Body:M1", "Body:M2"]);
    assert!(r.labels_stable, "no unlabelled marker");
    assert_eq!(r.frame_numbers, [0, 1, 2, 3]);
    assert_eq!(r.stamps_ns, [0, 10_000_000, 20_000_000, 30_000_000]);
    assert_eq!(r.provenance.source_units, "cm");
    assert_eq!(
        r.provenance.details["capture_start_time_iso"],
        "2023-03-29T18:23:40.123"
    );
    for f in 0..4 {
        for m in 0..2 {
            if (m, f) == (1, 2) {
                assert!(
                    r.position(f, m).iter().all(|c| c.is_nan()),
                    "empty cells → NaN"
                );
            } else {
                assert_at(&r, f, m, 1e-9);
            }
        }
    }
}

#[test]
fn motive_missing_header_row_names_the_line() {
    let (position, message) = format_error("motive_missing_name_row.csv");
    assert_eq!(position, "line 6");
    assert!(message.contains("'Name' is missing"), "{message}");
}

#[test]
fn motive_non_numeric_cell_names_line_and_column() {
    let (position, message) = format_error("motive_bad_cell.csv");
    assert!(position.starts_with("line 9, column 5"), "{position}");
    assert!(message.contains("12.x4"), "{message}");
}

#[test]
fn motive_time_column_disagreeing_names_the_line() {
    let (position, message) = format_error("motive_bad_time.csv");
    assert!(position.starts_with("line 11"), "{position}");
    assert!(message.contains("0.5 ms"), "{message}");
}

// ---------------------------------------------------------------- Vicon

#[test]
fn vicon_semicolon_decimal_comma_sections() {
    let r = read("vicon_semicolon.csv");
    assert_eq!(r.labels, ["Sub:A", "Sub:B"]);
    assert_eq!(r.frame_numbers, [1, 2, 3]);
    assert_eq!(r.stamps_ns, [0, 5_000_000, 10_000_000]);
    assert_eq!(r.nominal_rate_hz, Some(200.0));
    assert_eq!(r.provenance.details["delimiter"], ";");
    assert_eq!(r.provenance.details["skipped_sections"], "Devices");
    for f in 0..3 {
        for m in 0..2 {
            if (m, f) == (1, 1) {
                assert!(!r.visible(f, m));
            } else {
                assert_at(&r, f, m, 1e-9);
            }
        }
    }
}

// ---------------------------------------------------------------- tidy

#[test]
fn tidy_shuffled_rows_mm_comment() {
    let r = read("tidy_shuffled_mm.csv");
    assert_eq!(r.provenance.source_units, "mm");
    assert_eq!(r.n_frames(), 4);
    assert_eq!(r.stamps_ns, [0, 10_000_000, 20_000_000, 30_000_000]);
    let m0 = r.marker_index("mk0").expect("mk0");
    let m1 = r.marker_index("mk1").expect("mk1");
    for f in 0..3 {
        let a = r.position(f, m0);
        let b = p_m(0, f);
        assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-12));
    }
    assert!(!r.visible(2, m1), "valid = 0");
    assert!(!r.visible(3, m1), "no row");
    assert!(!r.visible(3, m0), "NaN cells");
    let a = r.position(1, m1);
    let b = p_m(1, 1);
    assert!((0..3).all(|k| (a[k] - b[k]).abs() < 1e-12));
}

#[test]
fn tidy_duplicate_names_both_lines() {
    let (position, message) = format_error("tidy_duplicate.csv");
    assert_eq!(position, "line 4");
    assert!(message.contains("line 2"), "{message}");
}

#[test]
fn tidy_units_option_and_forced_format() {
    let opts = ImportOptions {
        format: Some(Format::TidyCsv),
        units: Some(LengthUnit::Centimetres),
        ..ImportOptions::default()
    };
    let r = read_recording_with(&fixture("tidy_shuffled_mm.csv"), &opts).expect("read");
    assert_eq!(r.provenance.source_units, "cm");
    let m0 = r.marker_index("mk0").expect("mk0");
    assert!((r.position(0, m0)[2] - 10.0).abs() < 1e-12);
    let r = tidy_csv::parse_tidy_csv(b"marker,z,y,x,time\na,3,2,1,0.5\n", "inline")
        .expect("any column order");
    assert_eq!(r.position(0, 0), [1.0, 2.0, 3.0]);
    assert!(matches!(
        tidy_csv::parse_tidy_csv(b"time,marker,x,y,z\n0,a,1,,3\n", "partial"),
        Err(Error::Format { .. })
    ));
}

#[test]
fn unknown_text_is_unsupported() {
    let dir = std::env::temp_dir().join(format!("geoswim-import-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let p = dir.join("x.csv");
    std::fs::write(&p, "hello,world\n1,2\n").expect("write");
    assert!(matches!(read_recording(&p), Err(Error::Unsupported { .. })));
    let p = dir.join("y.c3d");
    std::fs::write(&p, "not a c3d").expect("write");
    assert!(matches!(read_recording(&p), Err(Error::Unsupported { .. })));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn motive_start_time_is_lenient() {
    use geoswim_datadriven::import::motive::parse_start_time;
    let iso = |s: &str| parse_start_time(s).map(|(i, _)| i);
    assert_eq!(
        iso("2023-11-28 10.27.58.765 DU.").as_deref(),
        Some("2023-11-28T22:27:58.765")
    );
    assert_eq!(
        iso("2023-03-29 06.23.40 下午").as_deref(),
        Some("2023-03-29T18:23:40")
    );
    assert_eq!(
        iso("2016-01-05 12.49.50.755 AM").as_deref(),
        Some("2016-01-05T00:49:50.755")
    );
    let (i, note) = parse_start_time("2016-01-05 03.49.50.755 XYZ").expect("parsed");
    assert_eq!(i, "2016-01-05T03:49:50.755");
    assert!(note.is_some(), "unknown marker noted");
    assert_eq!(iso("yesterday"), None);
}

/// A long Motive take (2·10⁵ rows, 6 MB) streams through the reader. (It was a 10⁶-row
/// `#[ignore]`d test that never ran; this size runs in about a second in the default test
/// profile and exercises the same streaming path.)
#[test]
fn motive_long_take_streams() {
    use std::io::Write;
    const ROWS: u64 = 200_000;
    let p = std::env::temp_dir().join(format!("geoswim-big-{}.csv", std::process::id()));
    {
        let mut w = std::io::BufWriter::new(std::fs::File::create(&p).expect("create"));
        let text = std::fs::read_to_string(fixture("motive_tiny_fmt1.23.csv")).expect("read");
        for l in text.lines().take(7) {
            writeln!(w, "{l}").expect("write");
        }
        for f in 0..ROWS {
            let t = f as f64 / 100.0;
            writeln!(w, "{f},{t:.6},1.0,2.0,3.0,,,").expect("write");
        }
    }
    let r = read_recording(&p).expect("read");
    assert_eq!(r.n_frames(), ROWS as usize);
    assert!(r.visible(ROWS as usize - 1, 0) && !r.visible(ROWS as usize - 1, 1));
    // 100 Hz rows: the last stamp is (ROWS − 1) · 10 ms after the first
    assert_eq!(
        r.stamps_ns[ROWS as usize - 1] - r.stamps_ns[0],
        (ROWS - 1) as i64 * 10_000_000
    );
    std::fs::remove_file(&p).ok();
}

#[test]
fn motive_export_rate_differs_from_capture_rate() {
    use geoswim_datadriven::import::motive::parse_motive_csv;
    let mut text = String::from(
        "Format Version,1.23,Capture Frame Rate,100.000000,Export Frame Rate,200.000000,\
         Length Units,Meters\n\n,Type,Marker,Marker,Marker\n,Name,a,a,a\n,ID,1,1,1\n\
         ,,Position,Position,Position\nFrame,Time (Seconds),X,Y,Z\n",
    );
    for f in 0..4 {
        text.push_str(&format!("{f},{:.3},1,2,3\n", f as f64 / 200.0));
    }
    let r = parse_motive_csv(text.as_bytes(), "rates").expect("read");
    assert_eq!(
        r.nominal_rate_hz,
        Some(200.0),
        "data are at the export rate"
    );
    assert_eq!(r.stamps_ns[3], 15_000_000);
    assert!(r.provenance.details["warning_rate"].contains("resampled"));
    // the same file without Length Units: metres assumed, and said so
    let text = text.replace("Length Units,Meters", "Other,x");
    let r = parse_motive_csv(text.as_bytes(), "nounits").expect("read");
    assert_eq!(r.provenance.source_units, "unknown (assumed m)");
}
