//! The MCAP reader against files it did not write: the Python-written fixtures of
//! `tests/fixtures/make_mcap_fixtures.py` (values compared with the generator's JSON) and the
//! real rosbag2 files vendored in `tests/fixtures/real/mcap/` at the repository root
//! (channel and message counts from `tests/fixtures/real/README.md`, and a few decoded
//! values checked with mcap-ros2-support). A missing fixture is a failure, not a skip.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use geoswim_datadriven::Error;
use geoswim_datadriven::cdr::{self, CompiledType, Value};
use geoswim_datadriven::mcap_log::{Recording, read_log};
use geoswim_datadriven::ros2msg;
use serde_json::Value as Json;

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/mcap")
        .join(name)
}

fn expected(name: &str) -> Json {
    let text = std::fs::read_to_string(fixture(&format!("{name}.expected.json")))
        .expect("expected JSON next to the fixture");
    serde_json::from_str(&text).expect("valid JSON")
}

/// The JSON array `v` as a `Vec<T>` (a panic naming `what` if it is not one).
fn list<T: serde::de::DeserializeOwned>(v: &Json, what: &str) -> Vec<T> {
    serde_json::from_value(v.clone()).unwrap_or_else(|e| panic!("{what}: {e}"))
}

fn check_channels(rec: &Recording, exp: &Json, name: &str) {
    let exp_ch = exp["channels"].as_array().expect("channels");
    assert_eq!(rec.channels.len(), exp_ch.len(), "{name}: channels");
    for e in exp_ch {
        let topic = e["topic"].as_str().expect("topic");
        let c = rec
            .channels
            .iter()
            .find(|c| c.topic == topic)
            .unwrap_or_else(|| panic!("{name}: channel {topic} missing"));
        assert_eq!(c.schema_name, e["schema_name"].as_str().expect("schema"));
        assert_eq!(c.message_count, e["message_count"].as_u64().expect("count"));
        assert_eq!(c.schema_encoding, "ros2msg");
        assert_eq!(c.message_encoding, "cdr");
    }
}

fn check_markers(rec: &Recording, exp: &Json, name: &str) {
    let e = &exp["markers"];
    if e.is_null() {
        assert!(rec.markers.is_none(), "{name}: no markers expected");
        return;
    }
    let m = rec.markers.as_ref().expect("markers");
    let labels: Vec<String> = list(&e["labels"], "labels");
    assert_eq!(m.labels, labels, "{name}: labels");
    let stamps: Vec<i64> = list(&e["stamps_ns"], "stamps");
    assert_eq!(m.stamps_ns, stamps, "{name}: header.stamp, not log_time");
    let fns: Vec<u64> = list(&e["frame_numbers"], "fns");
    assert_eq!(m.frame_numbers, fns, "{name}: frame numbers");
    assert_eq!(
        m.labels_stable,
        e["labels_stable"].as_bool().expect("bool"),
        "{name}: labels_stable"
    );
    let rows = e["positions"].as_array().expect("positions");
    assert_eq!(rows.len(), m.n_frames());
    for (fi, row) in rows.iter().enumerate() {
        for (k, p) in row.as_array().expect("row").iter().enumerate() {
            let got = m.position(fi, k);
            if p.is_null() {
                assert!(
                    got.iter().all(|c| c.is_nan()),
                    "{name}: frame {fi} marker {k} should be absent, got {got:?}"
                );
            } else {
                let want: Vec<f64> = list(p, "xyz");
                for a in 0..3 {
                    assert_eq!(
                        got[a].to_bits(),
                        want[a].to_bits(),
                        "{name}: frame {fi} marker {k} axis {a}: {} vs {}",
                        got[a],
                        want[a]
                    );
                }
            }
        }
    }
    assert_eq!(m.provenance.source_format, "mcap");
    if let Some(layout) = e.get("layout").and_then(Json::as_str) {
        let got = &m.provenance.details["mcap.marker_layout"];
        assert!(got.starts_with(layout), "{name}: layout {got} vs {layout}");
    }
}

fn check_poses(rec: &Recording, exp: &Json, name: &str) {
    let exp_p = exp["poses"].as_array().expect("poses");
    assert_eq!(rec.poses.len(), exp_p.len(), "{name}: pose tracks");
    for e in exp_p {
        let tname = e["name"].as_str().expect("name");
        let t = rec
            .poses
            .iter()
            .find(|t| t.name == tname)
            .unwrap_or_else(|| panic!("{name}: track {tname} missing"));
        let stamps: Vec<i64> = list(&e["stamps_ns"], "stamps");
        assert_eq!(t.stamps_ns, stamps, "{name}/{tname}");
        for (i, p) in e["positions"].as_array().expect("pos").iter().enumerate() {
            let want: Vec<f64> = list(p, "xyz");
            assert_eq!(t.positions[i].to_vec(), want, "{name}/{tname} position {i}");
        }
        for (i, q) in e["orientations_xyzw"]
            .as_array()
            .expect("q")
            .iter()
            .enumerate()
        {
            let want: Vec<f64> = list(q, "xyzw");
            assert_eq!(
                t.orientations_xyzw[i].to_vec(),
                want,
                "{name}/{tname} q {i}"
            );
        }
    }
}

#[test]
fn python_written_fixtures_decode_to_the_generator_values() {
    for name in [
        "markers_current_zstd",
        "markers_current_lz4",
        "markers_current_none",
        "markers_old",
        "markers_oldest",
        "rigid_bodies",
        "pointcloud_f32",
        "pointcloud_f32_be",
        "pointcloud_f64",
        "pointcloud_f64_rows",
        "poses_tf",
    ] {
        let rec =
            read_log(&fixture(&format!("{name}.mcap"))).unwrap_or_else(|e| panic!("{name}: {e}"));
        let exp = expected(name);
        check_channels(&rec, &exp, name);
        check_markers(&rec, &exp, name);
        check_poses(&rec, &exp, name);
    }
}

#[test]
fn compressions_give_identical_recordings() {
    let a = read_log(&fixture("markers_current_zstd.mcap")).expect("zstd");
    let b = read_log(&fixture("markers_current_lz4.mcap")).expect("lz4");
    let c = read_log(&fixture("markers_current_none.mcap")).expect("none");
    let strip = |r: &Recording| {
        let mut m = r.markers.clone().expect("markers");
        m.provenance.source_file.clear();
        m
    };
    assert_eq!(strip(&a).labels, strip(&b).labels);
    assert_eq!(strip(&a).stamps_ns, strip(&c).stamps_ns);
    let bits = |r: &Recording| -> Vec<u64> {
        strip(r)
            .positions
            .iter()
            .flat_map(|p| p.iter().map(|c| c.to_bits()))
            .collect()
    };
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(bits(&a), bits(&c));
}

#[test]
fn markers_without_translation_is_a_schema_error_naming_channel_and_field() {
    let path = fixture("markers_no_translation.mcap");
    let e = read_log(&path).expect_err("schema lacks translation");
    match &e {
        Error::Schema {
            path: p,
            channel,
            schema,
            message,
        } => {
            assert_eq!(p, &path);
            assert_eq!(channel, "/mocap/markers");
            assert_eq!(schema, "mocap4r2_msgs/msg/Markers");
            assert!(message.contains("markers[].translation"), "{message}");
        }
        other => panic!("expected a schema error, got {other}"),
    }
    let text = e.to_string();
    assert!(text.contains("markers_no_translation.mcap"), "{text}");
}

// ----- real rosbag2 files ------------------------------------------------------------

/// The vendored rosbag2 files (part of the repository, so their absence fails the test).
fn real_dir() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../tests/fixtures/real/mcap");
    assert!(
        p.is_dir(),
        "real rosbag2 fixtures not found at {} (they are part of the repository)",
        p.display()
    );
    p
}

/// (file, [(topic, schema, messages)]) from the fixtures README.
/// (topic, schema name, message count).
type ChannelRow = (&'static str, &'static str, u64);

fn real_table() -> Vec<(&'static str, Vec<ChannelRow>)> {
    vec![
        (
            "rosbag2__talker.mcap",
            vec![
                ("/rosout", "rcl_interfaces/msg/Log", 10),
                ("/parameter_events", "rcl_interfaces/msg/ParameterEvent", 0),
                ("/topic", "std_msgs/msg/String", 10),
            ],
        ),
        (
            "rosbag2__cdr_test_0.mcap",
            vec![
                ("/test_topic", "test_msgs/msg/BasicTypes", 3),
                ("/array_topic", "test_msgs/msg/Arrays", 4),
            ],
        ),
        (
            "rosbag2__only_topics.mcap",
            vec![
                ("/rosout", "rcl_interfaces/msg/Log", 0),
                ("/parameter_events", "rcl_interfaces/msg/ParameterEvent", 7),
                (
                    "/events/write_split",
                    "rosbag2_interfaces/msg/WriteSplitEvent",
                    0,
                ),
            ],
        ),
        (
            "rosbag2__bag_with_topics_and_service_events.mcap",
            vec![
                ("/test_topic1", "test_msgs/msg/Strings", 1),
                ("/test_topic2", "test_msgs/msg/Strings", 1),
                (
                    "/test_service1/_service_event",
                    "test_msgs/srv/BasicTypes_Event",
                    4,
                ),
                (
                    "/test_service2/_service_event",
                    "test_msgs/srv/BasicTypes_Event",
                    4,
                ),
                (
                    "/events/write_split",
                    "rosbag2_interfaces/msg/WriteSplitEvent",
                    0,
                ),
            ],
        ),
        (
            "rosbag2__rewriter_b_0.mcap",
            vec![
                ("c_strings", "test_msgs/msg/Strings", 50),
                ("a_empty", "test_msgs/msg/Empty", 25),
            ],
        ),
        (
            "rosbag2__test_bag_for_seek_0.mcap",
            vec![("topic1", "test_msgs/BasicTypes", 5)],
        ),
    ]
}

#[test]
fn real_rosbag2_files_read_with_readme_counts() {
    let real = real_dir();
    for (file, channels) in real_table() {
        let rec = read_log(&real.join(file)).unwrap_or_else(|e| panic!("{file}: {e}"));
        assert!(rec.markers.is_none(), "{file}: no markers");
        assert!(rec.poses.is_empty() && rec.states.is_empty() && rec.rig.is_none());
        assert_eq!(
            rec.channels.len(),
            channels.len(),
            "{file}: {:?}",
            rec.channels
        );
        for (topic, schema, n) in channels {
            let c = rec
                .channels
                .iter()
                .find(|c| c.topic == topic)
                .unwrap_or_else(|| panic!("{file}: {topic} missing"));
            assert_eq!(c.schema_name, schema, "{file}: {topic}");
            assert_eq!(c.message_count, n, "{file}: {topic}");
        }
        if file == "rosbag2__only_topics.mcap" {
            assert!(
                rec.metadata["rosbag2"].contains_key("serialized_metadata"),
                "{file}: rosbag2 metadata record"
            );
        }
    }
}

/// Every message of every real file through the generic decoder: schemas that parse must
/// decode every message; the `.srv` event schemas must fail clearly, not crash.
#[test]
fn real_rosbag2_messages_decode_with_the_dynamic_decoder() {
    let real = real_dir();
    let mut decoded = BTreeMap::<String, usize>::new();
    let mut strings = Vec::new();
    let mut int32s = Vec::new();
    for (file, _) in real_table() {
        let bytes = std::fs::read(real.join(file)).expect("read");
        let mut types: BTreeMap<u16, Result<std::sync::Arc<CompiledType>, String>> =
            BTreeMap::new();
        for m in mcap::MessageStream::new(&bytes).expect("stream") {
            let m = m.expect("message");
            let schema = m.channel.schema.as_ref().expect("schema");
            let ty = types.entry(m.channel.id).or_insert_with(|| {
                let text = String::from_utf8_lossy(&schema.data);
                ros2msg::parse_schema(&schema.name, &text)
                    .and_then(|s| CompiledType::compile(&s))
                    .map_err(|e| e.message)
            });
            match ty {
                Ok(ty) => {
                    let v = cdr::decode_value(ty, &m.data)
                        .unwrap_or_else(|e| panic!("{file} {}: {e}", m.channel.topic));
                    *decoded
                        .entry(format!("{file} {}", m.channel.topic))
                        .or_default() += 1;
                    if m.channel.topic == "/topic" {
                        strings.push(
                            v.get("data")
                                .and_then(Value::as_str)
                                .expect("data")
                                .to_string(),
                        );
                    }
                    if m.channel.topic == "/test_topic" {
                        int32s.push(v.get("int32_value").and_then(Value::as_i64).expect("i32"));
                    }
                    if m.channel.topic == "/rosout" {
                        let msg = v.get("msg").and_then(Value::as_str).expect("msg");
                        assert!(msg.starts_with("Publishing: 'Hello, world! "), "{msg}");
                    }
                }
                Err(e) => {
                    assert!(
                        schema.name.contains("/srv/"),
                        "{file}: only service events may fail, {}: {e}",
                        schema.name
                    );
                    assert!(e.contains("---"), "{e}");
                }
            }
        }
    }
    // Values checked with mcap-ros2-support 0.6.0.
    let want: Vec<String> = (0..10).map(|i| format!("Hello, world! {i}")).collect();
    assert_eq!(strings, want);
    assert_eq!(int32s, [123, 123, 123]);
    assert_eq!(decoded["rosbag2__rewriter_b_0.mcap a_empty"], 25);
    assert_eq!(decoded["rosbag2__rewriter_b_0.mcap c_strings"], 50);
    assert_eq!(decoded["rosbag2__test_bag_for_seek_0.mcap topic1"], 5);
    assert_eq!(decoded["rosbag2__cdr_test_0.mcap /array_topic"], 4);
    assert_eq!(decoded["rosbag2__only_topics.mcap /parameter_events"], 7);
}
