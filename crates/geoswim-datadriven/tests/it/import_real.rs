//! The importers against the real third-party files vendored in
//! `tests/fixtures/real/` at the repository root (a byte-for-byte copy of the
//! project's shared fixtures, SHA256SUMS included; override with `GEOSWIM_REAL_FIXTURES`).
//! Expected values come from that folder's README (checked there with ezc3d
//! and py-c3d), not from this reader's output.
#![allow(missing_docs)]

use std::path::{Path, PathBuf};

use geoswim_datadriven::Error;
use geoswim_datadriven::MarkerTrajectories;
use geoswim_datadriven::import::{
    Format, ImportOptions, detect_format, motive, read_recording, read_recording_with,
};

fn root() -> Option<PathBuf> {
    let p = std::env::var("GEOSWIM_REAL_FIXTURES")
        .map(PathBuf::from)
        .unwrap_or_else(|_| {
            Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/real")
        });
    // The fixtures are part of the repository: their absence is a failure, not a skip.
    assert!(p.is_dir(), "real fixtures not found at {}", p.display());
    Some(p)
}

fn load(rel: &str) -> Option<MarkerTrajectories> {
    let p = root()?.join(rel);
    let r = read_recording(&p).unwrap_or_else(|e| panic!("{rel}: {e}"));
    r.validate(rel).expect("invariants hold");
    Some(r)
}

fn close(a: [f64; 3], b_mm: [f64; 3], tol_mm: f64) -> bool {
    (0..3).all(|k| (a[k] * 1e3 - b_mm[k]).abs() <= tol_mm)
}

fn nan_fraction(r: &MarkerTrajectories) -> f64 {
    1.0 - r.n_visible() as f64 / r.positions.len() as f64
}

// ---------------------------------------------------------------- Motive

#[test]
fn motive_121_hmv_s16() {
    let Some(r) = load("motive_csv/hmv-s16_sample_optitrack_take_fmt1.21.csv") else {
        return;
    };
    assert_eq!(r.n_frames(), 250);
    assert_eq!(r.nominal_rate_hz, Some(120.0));
    assert_eq!(r.frame_numbers.first(), Some(&0));
    assert_eq!(r.frame_numbers.last(), Some(&249));
    // 3 rigid-body markers + 6 unlabeled + 3 labeled
    assert_eq!(r.n_markers(), 12);
    let rb = r
        .labels
        .iter()
        .filter(|l| l.starts_with("Rigid Body 1_"))
        .count();
    let unl = r
        .labels
        .iter()
        .filter(|l| l.starts_with("Unlabeled:"))
        .count();
    let lab = r
        .labels
        .iter()
        .filter(|l| l.starts_with("Rigid Body 1:Marker"))
        .count();
    assert_eq!((rb, unl, lab), (3, 6, 3));
    assert!(!r.labels_stable, "unlabelled markers present");
    assert_eq!(r.provenance.source_format, "motive-csv");
    assert_eq!(r.provenance.source_units, "m");
    assert_eq!(r.provenance.up_axis, "y");
    assert_eq!(r.provenance.details["format_version"], "1.21");
    assert_eq!(
        r.provenance.details["take_name"],
        "Take 2016-01-05 03.49.50 PM"
    );
    assert_eq!(
        r.provenance.details["capture_start_time"],
        "2016-01-05 03.49.50.755 PM"
    );
    // time from the frame index, not from the 1 µs-rounded column
    for (i, &s) in r.stamps_ns.iter().enumerate() {
        assert_eq!(s, (i as f64 / 120.0 * 1e9).round() as i64);
    }
    assert_eq!(r.stamps_ns[249], 2_075_000_000);
    // frame 0, first rigid-body marker (README line 8)
    let m = r.marker_index("Rigid Body 1_1").expect("label");
    assert!(close(r.position(0, m), [9.986, 19.136, 9.807], 1e-9));
    // last row: Marker1 present, the last three unlabeled markers occluded (empty cells)
    let m1 = r.marker_index("Rigid Body 1:Marker1").expect("label");
    assert!(close(r.position(249, m1), [10.251, 19.163, 9.644], 1e-9));
    for l in ["Unlabeled:105", "Unlabeled:107", "Unlabeled:106"] {
        let k = r.marker_index(l).expect("label");
        assert!(!r.visible(249, k), "{l} is empty in the last row");
        assert!(r.position(249, k).iter().all(|c| c.is_nan()));
    }
}

#[test]
fn motive_121_rigid_body_pose() {
    let Some(root) = root() else { return };
    let f = std::fs::File::open(root.join("motive_csv/hmv-s16_sample_optitrack_take_fmt1.21.csv"))
        .expect("open");
    let take = motive::read_motive_take(f, "hmv", &ImportOptions::default()).expect("read");
    assert_eq!(take.rigid_bodies.len(), 1);
    let b = &take.rigid_bodies[0];
    assert_eq!(b.name, "Rigid Body 1");
    assert_eq!(b.rotation_axes, ["X", "Y", "Z", "W"]);
    assert_eq!(b.position.len(), 250);
    assert_eq!(&b.rotation[0..4], &[0.000035, 0.000016, -0.000030, -1.0]);
    assert!(close(b.position[0], [60.002, 19.150, 76.611], 1e-9));
}

#[test]
fn motive_123_ha5dzs_markers() {
    let Some(r) = load("motive_csv/ha5dzs_test_markers_enabled_fmt1.23.csv") else {
        return;
    };
    assert_eq!(r.n_frames(), 1353);
    assert_eq!(r.frame_numbers.last(), Some(&1352));
    assert_eq!(r.nominal_rate_hz, Some(360.0));
    assert_eq!(r.n_markers(), 18);
    assert!(r.labels.iter().all(|l| l.starts_with("Unlabeled ")));
    assert_eq!(r.labels[0], "Unlabeled 1036");
    assert!(!r.labels_stable);
    assert_eq!(r.provenance.source_units, "mm");
    assert_eq!(r.provenance.details["format_version"], "1.23");
    assert_eq!(r.provenance.details["take_name"], "test");
    // the Hungarian PM marker does not fail the import; the raw string is kept
    assert_eq!(
        r.provenance.details["capture_start_time"],
        "2023-11-28 10.27.58.765 DU."
    );
    // mm -> m, README line 8
    assert!(close(
        r.position(0, 0),
        [2659.741943, -830.793884, -2862.191650],
        1e-9
    ));
    // the time column is rounded to 1 ms (frame 1 = 0.003); stamps come from frame/rate
    assert_eq!(r.stamps_ns[1], (1e9_f64 / 360.0).round() as i64);
    assert_eq!(r.stamps_ns[1352], (1352.0 / 360.0 * 1e9_f64).round() as i64);
}

#[test]
fn motive_123_nodata_is_unsupported() {
    let Some(root) = root() else { return };
    let p = root.join("motive_csv/ha5dzs_test_default_fmt1.23_nodata.csv");
    match read_recording(&p) {
        Err(Error::Unsupported { message, .. }) => {
            assert!(message.contains("no marker"), "{message}")
        }
        other => panic!("expected Unsupported, got {other:?}"),
    }
    // the take-level reader accepts it with zero markers and 1353 frames
    let f = std::fs::File::open(&p).expect("open");
    let take = motive::read_motive_take(f, "nodata", &ImportOptions::default()).expect("read");
    assert_eq!(take.markers.n_markers(), 0);
    assert_eq!(take.markers.n_frames(), 1353);
}

// ---------------------------------------------------------------- Vicon

#[test]
fn vicon_csv_pyomeca() {
    let Some(r) = load("vicon_csv/pyomeca_markers.csv") else {
        return;
    };
    assert_eq!(r.n_markers(), 51);
    assert_eq!(r.n_frames(), 580);
    assert_eq!(r.frame_numbers.first(), Some(&1));
    assert_eq!(r.frame_numbers.last(), Some(&580));
    assert_eq!(r.nominal_rate_hz, Some(100.0));
    assert_eq!(r.provenance.source_units, "mm");
    assert_eq!(r.provenance.up_axis, "z");
    assert_eq!(r.labels[0], "boite:gauche_ext");
    assert!(r.labels.iter().any(|l| l == "Daphnee:ASISr"));
    assert!(close(r.position(0, 0), [44.163, -276.862, 675.697], 5e-4));
    assert!(close(
        r.position(579, 0),
        [99.2596, -259.171, 903.981],
        1e-9
    ));
    assert_eq!(r.stamps_ns[579], 5_790_000_000);
    assert!(
        nan_fraction(&r) > 0.0 && nan_fraction(&r) < 0.02,
        "about 1 % gaps"
    );
}

// ---------------------------------------------------------------- C3D

#[test]
fn c3d_pyomeca_vicon_nexus() {
    let Some(r) = load("c3d/pyomeca_markers_analogs.c3d") else {
        return;
    };
    assert_eq!((r.n_markers(), r.n_frames()), (51, 580));
    assert_eq!(r.nominal_rate_hz, Some(100.0));
    assert_eq!(r.provenance.source_units, "mm");
    assert_eq!(r.provenance.up_axis, "z");
    assert_eq!(r.provenance.details["manufacturer_software"], "Vicon Nexus");
    assert_eq!(r.provenance.details["manufacturer_version"], "2.4.0.91647h");
    assert!(r.labels[0..8].iter().all(|l| l.starts_with("boite:")));
    assert!(close(r.position(0, 0), [44.163, -276.862, 675.697], 5e-4));
    assert!(close(
        r.position(579, 0),
        [99.2596, -259.171, 903.981],
        5e-4
    ));
    let nf = nan_fraction(&r);
    assert!((0.005..0.015).contains(&nf), "1 % NaN, got {nf}");
}

#[test]
fn c3d_vs_vicon_csv_same_trial() {
    let (Some(c), Some(v)) = (
        load("c3d/pyomeca_markers_analogs.c3d"),
        load("vicon_csv/pyomeca_markers.csv"),
    ) else {
        return;
    };
    assert_eq!(c.labels, v.labels);
    assert_eq!(c.frame_numbers, v.frame_numbers);
    assert_eq!(c.stamps_ns, v.stamps_ns);
    let mut compared = 0;
    for f in 0..c.n_frames() {
        for m in 0..c.n_markers() {
            assert_eq!(
                c.visible(f, m),
                v.visible(f, m),
                "NaN pattern differs at frame {f} marker {}",
                c.labels[m]
            );
            if c.visible(f, m) {
                let (a, b) = (c.position(f, m), v.position(f, m));
                for k in 0..3 {
                    // the CSV prints 6 significant digits; the C3D holds float32
                    let tol = 6e-6 * b[k].abs() + 1e-9;
                    assert!(
                        (a[k] - b[k]).abs() <= tol,
                        "frame {f} {} axis {k}: c3d {} vs csv {}",
                        c.labels[m],
                        a[k],
                        b[k]
                    );
                }
                compared += 1;
            }
        }
    }
    assert!(compared > 29_000);
}

#[test]
fn c3d_sample02_six_variants_agree() {
    let Some(_) = root() else { return };
    let names = [
        "pc_int", "pc_real", "dec_int", "dec_real", "sgi_int", "sgi_real",
    ];
    let recs: Vec<MarkerTrajectories> = names
        .iter()
        .map(|n| load(&format!("c3d/c3dorg_sample02_{n}.c3d")).expect("root exists"))
        .collect();
    let reference = &recs[0];
    assert_eq!((reference.n_markers(), reference.n_frames()), (36, 89));
    assert_eq!(reference.nominal_rate_hz, Some(50.0));
    assert_eq!(reference.provenance.source_units, "mm");
    assert_eq!(&reference.labels[0..3], ["RFT1", "RFT2", "RFT3"]);
    assert!(!reference.visible(0, 0), "first point invalid in frame 0");
    let nf = nan_fraction(reference);
    assert!((0.065..0.078).contains(&nf), "7 % invalid, got {nf}");
    // integer scale 0.28118 mm: int and float variants agree within one step.
    // (Not half a step: 59 of 8928 coordinates differ by exactly one step, the
    // same with ezc3d, so the tool that wrote the int files did not round to nearest.)
    let step_m = 0.281_181_87e-3 + 1e-9;
    for (n, r) in names.iter().zip(&recs) {
        assert_eq!(r.labels, reference.labels, "{n}");
        assert_eq!(r.frame_numbers, reference.frame_numbers, "{n}");
        for f in 0..r.n_frames() {
            for m in 0..r.n_markers() {
                assert_eq!(r.visible(f, m), reference.visible(f, m), "{n} f{f} m{m}");
                if r.visible(f, m) {
                    let (a, b) = (r.position(f, m), reference.position(f, m));
                    for k in 0..3 {
                        assert!((a[k] - b[k]).abs() <= step_m, "{n} f{f} m{m}");
                    }
                }
            }
        }
    }
    // the float variants: equal to float32 precision whatever the processor
    // (the int variants also differ among themselves by one step on a few
    // coordinates: ezc3d gives the same for pc_int vs dec_int)
    for (a, b) in [(1, 3), (1, 5)] {
        for (p, q) in recs[a].positions.iter().zip(&recs[b].positions) {
            for k in 0..3 {
                assert!(
                    (p[k].is_nan() && q[k].is_nan()) || (p[k] - q[k]).abs() <= 1e-6 * p[k].abs(),
                    "{} vs {}",
                    names[a],
                    names[b]
                );
            }
        }
    }
}

#[test]
fn c3d_motion_analysis_walk1() {
    let Some(r) = load("c3d/c3dorg_sample00_motionanalysis_Walk1.c3d") else {
        return;
    };
    assert_eq!((r.n_markers(), r.n_frames()), (49, 151));
    assert_eq!(r.nominal_rate_hz, Some(60.0));
    assert_eq!(&r.labels[0..4], ["THEA", "FHEA", "RHEA", "RSHO"]);
    assert!(close(r.position(0, 0), [-892.662, 251.449, 1772.658], 5e-4));
    let nf = nan_fraction(&r);
    assert!((0.155..0.17).contains(&nf), "16 % gaps, got {nf}");
}

#[test]
fn c3d_qualisys_first_frame_389() {
    let Some(r) = load("c3d/c3dorg_sample26_qualisys_Capture0004.c3d") else {
        return;
    };
    assert_eq!((r.n_markers(), r.n_frames()), (18, 453));
    assert_eq!(r.nominal_rate_hz, Some(240.0));
    assert_eq!(r.frame_numbers.first(), Some(&389));
    assert_eq!(r.frame_numbers.last(), Some(&841));
    assert_eq!(r.stamps_ns[0], (388.0 / 240.0 * 1e9_f64).round() as i64);
    assert_eq!(r.labels[0], "r_shoulder");
    assert!(close(
        r.position(0, 0),
        [-1061.732, -25.088, 1133.072],
        5e-4
    ));
    assert_eq!(r.n_visible(), r.positions.len(), "no gaps");
}

#[test]
fn c3d_simi_all_invalid_units_missing() {
    let Some(r) = load("c3d/c3dorg_sample16_simi_basketball.c3d") else {
        return;
    };
    assert_eq!((r.n_markers(), r.n_frames()), (22, 34));
    let rate = r.nominal_rate_hz.expect("rate");
    assert!((rate - 25.000002).abs() < 1e-5 && rate != 25.0, "{rate}");
    assert_eq!(r.labels[0], "2000");
    assert_eq!(r.n_visible(), 0, "100 % NaN");
    assert_eq!(r.provenance.source_units, "unknown (assumed m)");
}

#[test]
fn c3d_naturalpoint_without_analog_group_reads_with_a_warning() {
    let Some(root) = root() else { return };
    let p = root.join("c3d/c3dorg_sample29_naturalpoint_Facial-Sing.c3d");
    // no ANALOG group (ezc3d and py-c3d refuse the file): read without flags, the
    // header sizing the frames (38 × 3000 @ 100 Hz), and the departure is a warning
    let r = read_recording(&p).expect("read");
    assert_eq!((r.n_markers(), r.n_frames()), (38, 3000));
    let w = &r.provenance.details["warning_analog"];
    assert!(w.contains("no ANALOG group"), "{w}");
    // --lenient changes nothing here
    let opts = ImportOptions {
        lenient: true,
        ..ImportOptions::default()
    };
    let lenient = read_recording_with(&p, &opts).expect("lenient read");
    assert_eq!(
        (&lenient.labels, &lenient.stamps_ns, &lenient.provenance),
        (&r.labels, &r.stamps_ns, &r.provenance)
    );
}

#[test]
fn detection_of_every_real_file() {
    let Some(root) = root() else { return };
    let cases = [
        (
            "motive_csv/hmv-s16_sample_optitrack_take_fmt1.21.csv",
            Format::MotiveCsv,
        ),
        (
            "motive_csv/ha5dzs_test_markers_enabled_fmt1.23.csv",
            Format::MotiveCsv,
        ),
        ("vicon_csv/pyomeca_markers.csv", Format::ViconCsv),
        ("c3d/pyomeca_markers_analogs.c3d", Format::C3d),
        ("c3d/c3dorg_sample02_sgi_real.c3d", Format::C3d),
    ];
    for (rel, want) in cases {
        let p = root.join(rel);
        let head = std::fs::read(&p).expect("read");
        assert_eq!(
            detect_format(&p, &head[..head.len().min(4096)]).expect(rel),
            want
        );
    }
    // an MCAP is not a mocap export this module reads
    let p = root.join("mcap/rosbag2__talker.mcap");
    let head = std::fs::read(&p).expect("read");
    assert!(matches!(
        detect_format(&p, &head),
        Err(Error::Unsupported { .. })
    ));
}

/// c3dio 0.8.0 as an independent oracle on the files it can read: where both
/// readers see a point, they agree; every point this reader drops, c3dio
/// also flags (c3dio flags more: it reads the residual's low byte as signed).
#[test]
fn c3d_agrees_with_c3dio_where_it_reads() {
    let Some(root) = root() else { return };
    for rel in [
        "c3d/c3dorg_sample02_pc_int.c3d",
        "c3d/c3dorg_sample02_dec_real.c3d",
        "c3d/c3dorg_sample02_sgi_int.c3d",
        "c3d/c3dorg_sample00_motionanalysis_Walk1.c3d",
        "c3d/c3dorg_sample26_qualisys_Capture0004.c3d",
    ] {
        let p: &Path = &root.join(rel);
        let ours = read_recording(p).expect(rel);
        let theirs = c3dio::C3d::load_path(p.to_path_buf()).expect("c3dio reads it");
        let pts = &theirs.points.points;
        assert_eq!(pts.rows(), ours.n_frames(), "{rel}");
        assert_eq!(pts.cols(), ours.n_markers(), "{rel}");
        for (a, b) in ours.labels.iter().zip(&theirs.points.labels) {
            // duplicate labels are made unique here (`RKNE#2`)
            assert!(
                a == b || a.starts_with(&format!("{b}#")),
                "{rel}: {a} vs {b}"
            );
        }
        for f in 0..ours.n_frames() {
            for m in 0..ours.n_markers() {
                let mp = pts[(f, m)];
                if !ours.visible(f, m) {
                    assert!(
                        mp.residual < 0.0,
                        "{rel} f{f} m{m}: dropped but c3dio valid"
                    );
                } else if mp.residual >= 0.0 {
                    let a = ours.position(f, m);
                    for k in 0..3 {
                        let b = f64::from(mp.point[k]) * 1e-3;
                        assert!((a[k] - b).abs() <= 1e-6 * b.abs() + 1e-9, "{rel} f{f} m{m}");
                    }
                }
            }
        }
    }
}
