//! `geoswim convert` round trips: a real Motive CSV and a real C3D → MCAP → markers equal to the
//! importer's (after the documented axis map) to 1e-9 m, and the rig record kept.

use std::path::{Path, PathBuf};

use clap::Parser;
use geoswim_cli::cli::Cli;
use geoswim_datadriven::clean::{CleanSettings, clean};
use geoswim_datadriven::import::read_recording;
use geoswim_datadriven::mcap_log::read_log;

fn real(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/real")
        .join(rel)
}

fn convert(input: &Path, out: &Path, extra: &[&str]) {
    let mut args = vec![
        "geoswim".to_string(),
        "convert".into(),
        input.display().to_string(),
        out.display().to_string(),
    ];
    args.extend(extra.iter().map(|s| s.to_string()));
    let cli = Cli::try_parse_from(&args).unwrap_or_else(|e| panic!("{e}"));
    cli.command
        .run()
        .unwrap_or_else(|e| panic!("convert {}: {e:#}", input.display()));
}

fn round_trip(rel: &str, expect_map: &str) {
    let input = real(rel);
    let dir = std::env::temp_dir().join(format!(
        "geoswim-convert-{}-{}",
        std::process::id(),
        rel.replace('/', "_")
    ));
    std::fs::create_dir_all(&dir).expect("dir");
    let out = dir.join("out.mcap");
    let before = std::fs::read(&input).expect("input");
    convert(&input, &out, &[]);
    assert_eq!(
        std::fs::read(&input).expect("input"),
        before,
        "the input was modified"
    );
    let direct = read_recording(&input).expect("import");
    let (expected, report) = clean(
        &direct,
        &CleanSettings {
            max_gap_frames: 0,
            ..Default::default()
        },
    )
    .expect("clean");
    assert_eq!(report.axis_map, expect_map);
    let log = read_log(&out).expect("read back");
    let got = log.markers.expect("markers");
    assert_eq!(got.labels, expected.labels);
    assert_eq!(got.stamps_ns, expected.stamps_ns);
    assert_eq!(got.n_frames(), expected.n_frames());
    let mut worst = 0.0f64;
    for (a, b) in got.positions.iter().zip(&expected.positions) {
        for k in 0..3 {
            if a[k].is_nan() || b[k].is_nan() {
                assert!(
                    a[k].is_nan() && b[k].is_nan(),
                    "NaN pattern differs: {a:?} vs {b:?}"
                );
            } else {
                worst = worst.max((a[k] - b[k]).abs());
            }
        }
    }
    assert!(worst <= 1e-9, "{rel}: worst difference {worst} m");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn motive_csv_to_mcap_to_markers_within_a_nanometre() {
    // Motive's frame is Y-up: the log is z-up by (x, y, z) ↦ (x, −z, y).
    round_trip(
        "motive_csv/hmv-s16_sample_optitrack_take_fmt1.21.csv",
        "x,-z,y",
    );
    round_trip(
        "motive_csv/ha5dzs_test_markers_enabled_fmt1.23.csv",
        "x,-z,y",
    );
}

#[test]
fn c3d_and_vicon_csv_to_mcap_to_markers_within_a_nanometre() {
    round_trip("c3d/pyomeca_markers_analogs.c3d", "x,y,z");
    round_trip("vicon_csv/pyomeca_markers.csv", "x,y,z");
}

#[test]
fn converting_a_file_without_markers_is_a_clear_error() {
    let dir = std::env::temp_dir().join(format!("geoswim-convert-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let args = [
        "geoswim",
        "convert",
        &real("motive_csv/ha5dzs_test_default_fmt1.23_nodata.csv")
            .display()
            .to_string(),
        &dir.join("x.mcap").display().to_string(),
    ]
    .map(String::from);
    let cli = Cli::try_parse_from(&args).expect("parse");
    let e = format!("{:#}", cli.command.run().expect_err("no markers"));
    assert!(e.contains("nodata.csv") && e.contains("marker"), "{e}");
    assert!(
        !dir.join("x.mcap").exists(),
        "a partial output was left behind"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
