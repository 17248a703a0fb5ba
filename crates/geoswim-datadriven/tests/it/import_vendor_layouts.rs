//! The importers on small files in real vendors' layouts (`tests/fixtures/import/vendor/`,
//! written by `make_vendor_fixtures.py`; the layouts' sources are in the README there):
//! Motive CSV 1.25/1.27 with `Parent`/`ActiveID` rows, Motive/Optotrak/BTS C3D quirks,
//! OpenSim TRC and wide CSV. Ground truth, from the generator: marker `m`, frame `f` is at
//! `P(m, f) = (100m + f, −50m + 0.25f, 1000 + 0.5f)` mm.
#![allow(missing_docs)]

use std::path::PathBuf;

use geoswim_datadriven::Error;
use geoswim_datadriven::MarkerTrajectories;
use geoswim_datadriven::clean::{CleanSettings, clean};
use geoswim_datadriven::import::{Format, detect_format, read_recording};

use crate::import_fixtures::assert_is_truth;

fn fixture(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/import/vendor")
        .join(name)
}

fn read(name: &str) -> MarkerTrajectories {
    let r = read_recording(&fixture(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
    r.validate(name).expect("invariants");
    r
}

fn assert_at(r: &MarkerTrajectories, f: usize, marker: usize, truth: usize) {
    assert_is_truth(r, f, marker, truth, 1e-7);
}

fn warnings(r: &MarkerTrajectories) -> Vec<String> {
    clean(r, &CleanSettings::default())
        .expect("clean")
        .1
        .warnings
}

#[test]
fn motive_1_25_and_1_27_with_parent_and_active_id_rows() {
    for (name, extra) in [
        ("motive_fmt1.25_parent.csv", "Parent"),
        ("motive_fmt1.27_parent_activeid.csv", "Parent,ActiveID"),
    ] {
        let r = read(name);
        assert_eq!(r.provenance.source_format, "motive-csv");
        assert_eq!(r.provenance.details["extra_header_rows"], extra, "{name}");
        // the solved rigid-body marker, the raw marker of the same name, an unlabelled one
        assert_eq!(
            r.labels,
            ["RB1:Marker1", "RB1:Marker1 (Marker)", "Unlabeled 1000"],
            "{name}"
        );
        assert_eq!((r.n_frames(), r.nominal_rate_hz), (4, Some(120.0)));
        for f in 0..4 {
            assert_at(&r, f, 0, 0);
            assert_at(&r, f, 1, 1);
        }
        assert!(r.position(2, 2)[0].is_nan(), "occluded: empty cells");
        assert_at(&r, 3, 2, 2);
        assert_eq!(r.stamps_ns[3], (3.0e9_f64 / 120.0).round() as i64);
        // the rename is a warning of the conversion report (and so of --json)
        let w = warnings(&r);
        assert!(
            w.iter()
                .any(|w| w.contains("renamed") && w.contains("RB1:Marker1 (Marker)")),
            "{w:?}"
        );
    }
}

#[test]
fn motive_c3d_without_analog_group_and_data_start_0_reads_with_warnings() {
    let r = read("motive_noanalog_datastart0.c3d");
    assert_eq!((r.n_markers(), r.n_frames()), (2, 4));
    for f in 0..4 {
        assert_at(&r, f, 0, 0);
        assert_at(&r, f, 1, 1);
    }
    let w = warnings(&r);
    assert!(w.iter().any(|w| w.contains("no ANALOG group")), "{w:?}");
    assert!(w.iter().any(|w| w.contains("DATA_START is 0")), "{w:?}");
}

#[test]
fn optotrak_units_per_point_and_a_short_data_section() {
    let r = read("optotrak_units_per_point_short.c3d");
    assert_eq!(r.provenance.source_units, "mm");
    assert_eq!(
        r.n_frames(),
        3,
        "the 3 whole frames the file holds (header says 4)"
    );
    for f in 0..3 {
        assert_at(&r, f, 0, 0);
        assert_at(&r, f, 1, 1);
    }
    let w = warnings(&r);
    assert!(w.iter().any(|w| w.contains("one per point")), "{w:?}");
    assert!(
        w.iter()
            .any(|w| w.contains("announces 4 frames") && w.contains("only 3")),
        "{w:?}"
    );
}

#[test]
fn a_c3d_without_points_is_refused() {
    match read_recording(&fixture("no_points.c3d")) {
        Err(Error::Unsupported { message, .. }) => {
            assert!(message.contains("no 3-D points"), "{message}")
        }
        other => panic!("expected Unsupported, got {other:?}"),
    }
}

#[test]
fn c3d_first_frame_0_has_non_negative_stamps_and_renames_are_warnings() {
    let r = read("first_frame0_duplicate_labels.c3d");
    assert_eq!(r.frame_numbers, [0, 1, 2, 3]);
    let expect: Vec<i64> = (0..4).map(|f| f * 10_000_000).collect();
    assert_eq!(r.stamps_ns, expect, "frame n at n / 100 Hz");
    assert_eq!(r.labels, ["LEFT", "LEFT#2"]);
    let w = warnings(&r);
    assert!(
        w.iter().any(|w| w.contains("'LEFT' renamed 'LEFT#2'")),
        "{w:?}"
    );
}

#[test]
fn bts_y_up_file_stays_y_up() {
    let r = read("bts_yup_walker.c3d");
    assert_eq!(r.provenance.up_axis, "y");
    let (out, rep) = clean(&r, &CleanSettings::default()).expect("clean");
    assert_eq!(rep.axis_map, "x,-z,y", "Y_SCREEN = +Y kept: {rep:?}");
    assert_eq!(rep.up_axis_source, "declared");
    // the head (marker 0) is ~1.7 m up after the turn to z up
    assert!(
        (out.position(0, 0)[2] - 1.7).abs() < 0.05,
        "{:?}",
        out.position(0, 0)
    );
}

#[test]
fn c3d_without_y_screen_is_assumed_not_declared() {
    let r = read("motive_noanalog_datastart0.c3d");
    let (_, rep) = clean(&r, &CleanSettings::default()).expect("clean");
    assert_ne!(rep.up_axis_source, "declared", "{rep:?}");
}

#[test]
fn opensim_trc() {
    let p = fixture("opensim_walk.trc");
    let head = std::fs::read(&p).expect("read");
    assert_eq!(detect_format(&p, &head).expect("detect"), Format::Trc);
    let r = read("opensim_walk.trc");
    assert_eq!(r.labels, ["RASI", "LASI", "SACR"]);
    assert_eq!((r.n_frames(), r.nominal_rate_hz), (4, Some(100.0)));
    assert_eq!(r.frame_numbers, [1, 2, 3, 4]);
    assert_eq!(r.stamps_ns[2], 20_000_000);
    for f in 0..4 {
        for m in 0..3 {
            if (m, f) == (1, 2) {
                assert!(r.position(f, m)[0].is_nan());
            } else {
                assert_at(&r, f, m, m);
            }
        }
    }
    assert_eq!(r.provenance.up_axis, "y", "OpenSim is Y up");
}

#[test]
fn wide_csv_time_and_xyz_columns() {
    let p = fixture("wide_time_xyz.csv");
    let head = std::fs::read(&p).expect("read");
    assert_eq!(detect_format(&p, &head).expect("detect"), Format::WideCsv);
    let r = read("wide_time_xyz.csv");
    assert_eq!(r.labels, ["head", "tail"]);
    assert_eq!(r.n_frames(), 5);
    assert_eq!(r.stamps_ns[4], 80_000_000);
    assert!((r.nominal_rate_hz.expect("rate") - 50.0).abs() < 1e-6);
    for f in 0..5 {
        if f == 3 {
            assert!(r.position(f, 0)[0].is_nan());
        } else {
            assert_at(&r, f, 0, 0);
        }
        assert_at(&r, f, 1, 1);
    }
    assert_eq!(r.provenance.details["ignored_columns"], "note");
    assert!(warnings(&r).iter().any(|w| w.contains("metres assumed")));
}

#[test]
fn unrecognised_files_list_every_format_and_ros1_bags_are_named() {
    let dir = std::env::temp_dir().join(format!("geoswim-vendor-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let junk = dir.join("x.txt");
    std::fs::write(&junk, "hello,world\n1,2\n").expect("write");
    let e = read_recording(&junk).expect_err("junk").to_string();
    for f in ["MCAP", "Motive", "Vicon", "C3D", "TRC", "tidy", "wide"] {
        assert!(e.contains(f), "{f}: {e}");
    }
    let bag = dir.join("run.bag");
    std::fs::write(&bag, "#ROSBAG V2.0\n\0\0\0").expect("write");
    let e = read_recording(&bag).expect_err("bag").to_string();
    assert!(e.contains("ROS 1 encoding is not supported"), "{e}");
    let bad = dir.join("cut.mcap");
    std::fs::write(&bad, "not really").expect("write");
    let e = read_recording(&bad).expect_err("mcap").to_string();
    assert!(e.contains("MCAP"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// An MCAP holding ROS 1 messages (profile `ros1`, `ros1msg` schema, `ros1` encoding), as
/// `mcap convert` makes from a ROS 1 bag (e.g. the `nav2_turtlebot` conversions).
fn ros1_mcap(path: &std::path::Path) {
    let f = std::io::BufWriter::new(std::fs::File::create(path).expect("create"));
    let mut w = mcap::WriteOptions::new()
        .profile("ros1")
        .create(f)
        .expect("writer");
    let s = w
        .add_schema(
            "tf2_msgs/TFMessage",
            "ros1msg",
            b"geometry_msgs/TransformStamped[] transforms\n",
        )
        .expect("schema");
    let c = w
        .add_channel(s, "/tf", "ros1", &std::collections::BTreeMap::new())
        .expect("channel");
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: c,
            sequence: 1,
            log_time: 1,
            publish_time: 1,
        },
        &[0, 0, 0, 0],
    )
    .expect("message");
    w.finish().expect("finish");
}

#[test]
fn ros1_and_pose_only_bags_say_why_they_give_no_markers() {
    use geoswim_datadriven::convert::{ConvertOptions, convert};
    let dir = std::env::temp_dir().join(format!("geoswim-bags-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let bag = dir.join("ros1.mcap");
    ros1_mcap(&bag);
    let e = convert(&bag, &dir.join("o.mcap"), &ConvertOptions::default())
        .expect_err("ros1")
        .to_string();
    assert!(e.contains("ROS 1 encoding is not supported"), "{e}");
    // TF transforms and PoseStamped tracks, no markers (tests/fixtures/mcap/poses_tf.mcap)
    let poses = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/mcap/poses_tf.mcap");
    let e = convert(&poses, &dir.join("p.mcap"), &ConvertOptions::default())
        .expect_err("poses only")
        .to_string();
    assert!(
        e.contains("holds only poses") && e.contains("link_a"),
        "{e}"
    );
    assert!(!dir.join("p.mcap").exists(), "nothing written");
    std::fs::remove_dir_all(&dir).ok();
}
