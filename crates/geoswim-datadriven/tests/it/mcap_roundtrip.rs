//! Rust write → Rust read of the geoswim log: positions bit-identical, stamps identical,
//! states, rig and metadata preserved, with every compression; the NaN policy; atomic writes.

use std::collections::BTreeMap;
use std::path::PathBuf;

use geoswim_datadriven::mcap_log::{
    GeoswimLogOut, LogCompression, LogWriteOptions, read_log, read_log_bytes, write_log,
    write_log_bytes,
};
use geoswim_datadriven::{Error, MarkerTrajectories, Rig, SwimmerState};

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("geoswim-mcap-{tag}-{}", std::process::id()));
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// A recording with awkward values: gaps (including a marker absent in frame 0 and one never
/// seen), negative zero, subnormals, huge and tiny numbers, non-ASCII labels.
fn sample_markers(n_frames: usize) -> MarkerTrajectories {
    let labels: Vec<String> = ["a2:1", "a1:0", "a1:1", "ä1:2", "never"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    let mut m = MarkerTrajectories::new(labels);
    for f in 0..n_frames {
        let mut row = Vec::new();
        for k in 0..5 {
            let t = f as f64 * 0.01;
            let p = match (f, k) {
                (0, 0) | (_, 4) => [f64::NAN; 3],
                (3, 2) => [f64::NAN; 3],
                (1, 1) => [-0.0, f64::MIN_POSITIVE / 4.0, 1e300],
                _ => [
                    (t * (k as f64 + 1.0)).sin() / 3.0,
                    (t + k as f64).cos() * 1e-7,
                    0.1 * k as f64 + t,
                ],
            };
            row.push(p);
        }
        m.push_frame(
            1_700_000_000_000_000_000 + f as i64 * 8_333_333,
            500 + f as u64,
            &row,
        )
        .expect("frame");
    }
    m.nominal_rate_hz = Some(120.0);
    m.provenance.source_format = "synth".into();
    m.provenance.source_file = "sample".into();
    m.provenance.up_axis = "z".into();
    m
}

fn sample_states(n: usize) -> Vec<SwimmerState> {
    (0..n)
        .map(|i| SwimmerState {
            stamp_ns: 1_700_000_000_000_000_000 + i as i64 * 8_333_333,
            frame_number: 500 + i as u32,
            pose: [i as f64 * 0.1, -0.5, 1.0 / 3.0],
            body_velocity: [0.25, f64::NAN, -1e-9],
            shape: vec![0.5, -0.25 * i as f64],
            shape_velocity: vec![1.0, 2.0],
            arc_length: if i % 2 == 0 { vec![0.1, 0.1] } else { vec![] },
            gait_phase: if i == 1 { f32::NAN } else { 0.5 * i as f32 },
            gait_id: 3,
            quality: (i % 16) as u8,
        })
        .collect()
}

fn bits(m: &MarkerTrajectories) -> Vec<u64> {
    m.positions
        .iter()
        .flat_map(|p| p.iter().map(|c| c.to_bits()))
        .collect()
}

#[test]
fn round_trip_is_bit_identical_for_every_compression() {
    let markers = sample_markers(40);
    let states = sample_states(7);
    let rig = Rig::piecewise_default(2, 0.22);
    let mut extra = BTreeMap::new();
    extra.insert("take_name".to_string(), "run 7".to_string());
    let log = GeoswimLogOut {
        markers: &markers,
        states: &states,
        rig: Some(&rig),
        metadata: Some(&extra),
    };
    let dir = temp_dir("rt");
    for compression in [
        LogCompression::Zstd,
        LogCompression::Lz4,
        LogCompression::None,
    ] {
        let path = dir.join(format!("log-{compression:?}.mcap"));
        let options = LogWriteOptions {
            compression,
            chunk_size: 4096,
        };
        write_log(&path, &log, &options).expect("writes");
        let rec = read_log(&path).expect("reads back");
        let m = rec.markers.expect("markers");
        assert_eq!(
            m.labels, markers.labels,
            "column order and never-seen columns kept"
        );
        assert_eq!(m.stamps_ns, markers.stamps_ns);
        assert_eq!(m.frame_numbers, markers.frame_numbers);
        // NaN bit patterns: every absent point reads back as the canonical NaN the writer
        // left out, so compare finite bits and NaN-ness.
        let (a, b) = (bits(&m), bits(&markers));
        for (i, (x, y)) in a.iter().zip(&b).enumerate() {
            let (fx, fy) = (f64::from_bits(*x), f64::from_bits(*y));
            if fy.is_nan() {
                assert!(fx.is_nan(), "coordinate {i}");
            } else {
                assert_eq!(x, y, "coordinate {i}: {fx} vs {fy}");
            }
        }
        assert!(m.labels_stable);
        assert_eq!(m.nominal_rate_hz, Some(120.0));
        assert_eq!(m.provenance.details["mcap.topic"], "/mocap/markers");
        assert_eq!(m.provenance.up_axis, "z");
        assert_eq!(rec.rig.as_ref(), Some(&rig));
        assert_eq!(rec.metadata["geoswim"]["take_name"], "run 7");
        assert_eq!(rec.metadata["geoswim"]["source_format"], "synth");
        assert_eq!(rec.states.len(), states.len());
        for (g, w) in rec.states.iter().zip(&states) {
            assert_eq!(g.stamp_ns, w.stamp_ns);
            assert_eq!(g.frame_number, w.frame_number);
            assert_eq!(g.pose, w.pose);
            assert_eq!(g.body_velocity[0], w.body_velocity[0]);
            assert!(g.body_velocity[1].is_nan());
            assert_eq!(g.shape, w.shape);
            assert_eq!(g.shape_velocity, w.shape_velocity);
            assert_eq!(g.arc_length, w.arc_length);
            assert_eq!(g.gait_phase.to_bits(), w.gait_phase.to_bits());
            assert_eq!((g.gait_id, g.quality), (w.gait_id, w.quality));
        }
        let topics: Vec<(&str, u64)> = rec
            .channels
            .iter()
            .map(|c| (c.topic.as_str(), c.message_count))
            .collect();
        assert_eq!(topics, [("/mocap/markers", 40), ("/geoswim/state", 7)]);
        // Nothing but the final file is left in the directory.
        let left: Vec<_> = std::fs::read_dir(&dir)
            .expect("dir")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
            .filter(|n| n.starts_with('.'))
            .collect();
        assert!(left.is_empty(), "temporary files left: {left:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn written_file_has_ros2_profile_schemas_and_qos() {
    let markers = sample_markers(3);
    let bytes = write_log_bytes(
        &GeoswimLogOut::markers_only(&markers),
        &LogWriteOptions::default(),
    )
    .expect("encodes");
    let summary = mcap::Summary::read(&bytes)
        .expect("summary")
        .expect("has summary");
    assert_eq!(summary.channels.len(), 1);
    let ch = summary.channels.values().next().expect("channel");
    assert_eq!(ch.topic, "/mocap/markers");
    assert_eq!(ch.message_encoding, "cdr");
    let qos = &ch.metadata["offered_qos_profiles"];
    assert!(qos.starts_with("- history: "), "{qos}");
    assert!(qos.contains("\n  reliability: 1\n"), "{qos}");
    let schema = ch.schema.as_ref().expect("schema");
    assert_eq!(schema.name, "mocap4r2_msgs/msg/Markers");
    assert_eq!(schema.encoding, "ros2msg");
    let text = String::from_utf8_lossy(&schema.data);
    for block in [
        "MSG: mocap4r2_msgs/Marker",
        "MSG: std_msgs/Header",
        "MSG: builtin_interfaces/Time",
        "MSG: geometry_msgs/Point",
    ] {
        assert!(text.contains(block), "{block}");
    }
    // Zstd chunks by default.
    assert!(
        summary
            .chunk_indexes
            .iter()
            .all(|c| c.compression == "zstd")
    );
    // Header profile.
    let header = mcap::read::LinearReader::new(&bytes)
        .expect("reader")
        .next()
        .expect("first record")
        .expect("ok");
    match header {
        mcap::records::Record::Header(h) => assert_eq!(h.profile, "ros2"),
        other => panic!("first record is {other:?}"),
    }
    // Only visible markers are listed: frame 0 has 3 of 5.
    let first = mcap::MessageStream::new(&bytes)
        .expect("stream")
        .next()
        .expect("one")
        .expect("ok");
    assert_eq!(first.log_time, markers.stamps_ns[0] as u64);
    assert_eq!(first.publish_time, first.log_time);
    let count = u32::from_le_bytes(first.data[28..32].try_into().expect("4 bytes"));
    assert_eq!(count, 3);
}

#[test]
fn partly_nan_points_are_refused_and_nothing_is_written() {
    let mut markers = sample_markers(5);
    let n = markers.n_markers();
    markers.positions[2 * n + 1][1] = f64::NAN;
    let dir = temp_dir("nan");
    let path = dir.join("bad.mcap");
    let e = write_log(
        &path,
        &GeoswimLogOut::markers_only(&markers),
        &LogWriteOptions::default(),
    )
    .expect_err("partly NaN");
    let text = e.to_string();
    assert!(matches!(e, Error::Data { .. }), "{text}");
    assert!(text.contains("frame 2") && text.contains("a1:0"), "{text}");
    assert!(!path.exists(), "no partial file under the final name");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn existing_file_is_replaced_only_when_complete() {
    let dir = temp_dir("atomic");
    let path = dir.join("log.mcap");
    std::fs::write(&path, b"old content").expect("seed");
    let mut markers = sample_markers(4);
    markers.positions[0][0] = f64::INFINITY;
    let log = GeoswimLogOut::markers_only(&markers);
    write_log(&path, &log, &LogWriteOptions::default()).expect_err("infinite");
    assert_eq!(std::fs::read(&path).expect("old file"), b"old content");
    let markers = sample_markers(4);
    let log = GeoswimLogOut {
        markers: &markers,
        ..log
    };
    write_log(&path, &log, &LogWriteOptions::default()).expect("good");
    let rec = read_log_bytes(&std::fs::read(&path).expect("new"), &path).expect("reads");
    assert_eq!(rec.markers.expect("m").n_frames(), 4);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Files other writers produce: no chunks, no summary, both; the linear scan reads all.
#[test]
fn files_without_chunks_or_summary_read() {
    use geoswim_datadriven::mcap_log::MARKERS_SCHEMA_TEXT;
    for (chunks, summary) in [(false, true), (true, false), (false, false)] {
        let mut w = mcap::WriteOptions::new()
            .profile("ros2")
            .use_chunks(chunks)
            .emit_summary_records(summary)
            .emit_summary_offsets(summary)
            .emit_statistics(summary)
            .emit_chunk_indexes(summary)
            .emit_message_indexes(summary)
            .create(std::io::Cursor::new(Vec::new()))
            .expect("writer");
        let s = w
            .add_schema(
                "mocap4r2_msgs/Markers",
                "ros2msg",
                MARKERS_SCHEMA_TEXT.as_bytes(),
            )
            .expect("schema");
        let c = w
            .add_channel(s, "/markers", "cdr", &BTreeMap::new())
            .expect("channel");
        for f in 0..4u32 {
            let mut m = geoswim_datadriven::cdr::Writer::new();
            m.i32(10);
            m.u32(f * 1000);
            m.string("");
            m.u32(f);
            m.u32(1);
            m.u8(1); // USE_INDEX: the name is not trusted
            m.i32(3);
            m.string("ignored");
            m.f64(f as f64);
            m.f64(0.5);
            m.f64(-0.5);
            w.write_to_known_channel(
                &mcap::records::MessageHeader {
                    channel_id: c,
                    sequence: f,
                    log_time: 99 - f as u64, // log times disagree with stamps on purpose
                    publish_time: 0,
                },
                &m.finish(),
            )
            .expect("message");
        }
        w.finish().expect("finish");
        let bytes = w.into_inner().into_inner();
        let rec = read_log_bytes(&bytes, std::path::Path::new("x.mcap"))
            .unwrap_or_else(|e| panic!("chunks {chunks}, summary {summary}: {e}"));
        let m = rec.markers.expect("markers from the only marker channel");
        assert_eq!(m.labels, ["idx:3"]);
        assert!(!m.labels_stable);
        assert_eq!(
            m.stamps_ns,
            [
                10_000_000_000,
                10_000_001_000,
                10_000_002_000,
                10_000_003_000
            ]
        );
        assert_eq!(m.position(2, 0), [2.0, 0.5, -0.5]);
        assert_eq!(m.provenance.details["mcap.topic"], "/markers");
        assert_eq!(rec.channels[0].message_count, 4);
    }
}

fn markers_msg(sec: i32, names: &[&str], x: f64) -> Vec<u8> {
    let mut m = geoswim_datadriven::cdr::Writer::new();
    m.i32(sec);
    m.u32(0);
    m.string("mocap");
    m.u32(sec as u32);
    m.u32(names.len() as u32);
    for (k, n) in names.iter().enumerate() {
        m.u8(0);
        m.i32(k as i32);
        m.string(n);
        m.f64(x);
        m.f64(0.0);
        m.f64(0.0);
    }
    m.finish()
}

fn multi_channel_file(topics: &[&str], messages: &[(usize, Vec<u8>)]) -> Vec<u8> {
    use geoswim_datadriven::mcap_log::MARKERS_SCHEMA_TEXT;
    let mut w = mcap::WriteOptions::new()
        .compression(None)
        .create(std::io::Cursor::new(Vec::new()))
        .expect("writer");
    let s = w
        .add_schema(
            "mocap4r2_msgs/msg/Markers",
            "ros2msg",
            MARKERS_SCHEMA_TEXT.as_bytes(),
        )
        .expect("schema");
    let ids: Vec<u16> = topics
        .iter()
        .map(|t| {
            w.add_channel(s, t, "cdr", &BTreeMap::new())
                .expect("channel")
        })
        .collect();
    for (i, (ch, data)) in messages.iter().enumerate() {
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: ids[*ch],
                sequence: i as u32,
                log_time: i as u64,
                publish_time: i as u64,
            },
            data,
        )
        .expect("message");
    }
    w.finish().expect("finish");
    w.into_inner().into_inner()
}

#[test]
fn preferred_marker_channel_and_duplicate_markers() {
    let name = std::path::Path::new("multi.mcap");
    // /mocap/markers wins even when another marker channel comes first.
    let bytes = multi_channel_file(
        &["/other", "/mocap/markers"],
        &[
            (0, markers_msg(1, &["o"], 1.0)),
            (1, markers_msg(1, &["p"], 2.0)),
        ],
    );
    let rec = read_log_bytes(&bytes, name).expect("reads");
    let m = rec.markers.expect("markers");
    assert_eq!(m.labels, ["p"]);
    assert_eq!(m.provenance.details["mcap.topic"], "/mocap/markers");
    // Otherwise the first channel with markers (an empty channel does not count).
    let bytes = multi_channel_file(
        &["/empty", "/b", "/a"],
        &[
            (1, markers_msg(1, &["b"], 1.0)),
            (2, markers_msg(1, &["a"], 2.0)),
        ],
    );
    let rec = read_log_bytes(&bytes, name).expect("reads");
    assert_eq!(rec.markers.expect("markers").labels, ["b"]);
    // Two messages with the same stamp merge into one frame; a label seen twice in one
    // frame is an error, not a silent overwrite.
    let bytes = multi_channel_file(
        &["/mocap/markers"],
        &[
            (0, markers_msg(1, &["a"], 1.0)),
            (0, markers_msg(1, &["b"], 2.0)),
            (0, markers_msg(2, &["a", "b"], 3.0)),
        ],
    );
    let m = read_log_bytes(&bytes, name)
        .expect("reads")
        .markers
        .expect("markers");
    assert_eq!(m.n_frames(), 2);
    assert_eq!(m.frame(0), [[1.0, 0.0, 0.0], [2.0, 0.0, 0.0]]);
    let bytes = multi_channel_file(
        &["/mocap/markers"],
        &[
            (0, markers_msg(1, &["a"], 1.0)),
            (0, markers_msg(1, &["a"], 2.0)),
        ],
    );
    let e = read_log_bytes(&bytes, name).expect_err("duplicate");
    assert!(e.to_string().contains("appears twice"), "{e}");
}
