//! Rust write → Python read: the geoswim log decodes with `mcap` + `mcap_ros2` (no ROS
//! install) to exactly the values geoswim meant to write.
//!
//! Python: `$GEOSWIM_PYTHON`, else `python3`. If `GEOSWIM_PYTHON` is unset and `python3`
//! cannot import `mcap_ros2`, the test prints "skipped: set GEOSWIM_PYTHON" and passes
//! (except under `CI=true`, which `.ci/run` exports: there it fails); if `GEOSWIM_PYTHON`
//! is set and the import fails, the test fails. (`scripts/test` sets `GEOSWIM_PYTHON`.)

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

use geoswim_datadriven::mcap_log::{GeoswimLogOut, LogCompression, LogWriteOptions, write_log};
use geoswim_datadriven::{MarkerTrajectories, Rig, SwimmerState};
use serde_json::{Value as Json, json};

fn python() -> Option<String> {
    let (py, explicit) = match std::env::var("GEOSWIM_PYTHON") {
        Ok(p) if !p.is_empty() => (p, true),
        _ => ("python3".to_string(), false),
    };
    let ok = Command::new(&py)
        .args(["-c", "import mcap.reader, mcap_ros2.decoder"])
        .status()
        .map(|s| s.success())
        .unwrap_or(false);
    if ok {
        Some(py)
    } else if explicit {
        panic!("GEOSWIM_PYTHON={py} cannot import mcap and mcap_ros2");
    } else if std::env::var("CI").as_deref() == Ok("true") {
        panic!("CI=true: set GEOSWIM_PYTHON to a python with mcap + mcap-ros2-support");
    } else {
        eprintln!("skipped: set GEOSWIM_PYTHON to a python with mcap + mcap-ros2-support");
        None
    }
}

fn num(x: f64) -> Json {
    if x.is_nan() { Json::Null } else { json!(x) }
}

fn markers() -> MarkerTrajectories {
    let mut m = MarkerTrajectories::new(vec!["a1:0".into(), "a1:1".into(), "é:2".into()]);
    for f in 0..25 {
        let row: Vec<[f64; 3]> = (0..3)
            .map(|k| {
                if (f + k) % 5 == 0 {
                    [f64::NAN; 3]
                } else {
                    let t = f as f64 / 120.0;
                    [
                        (t * 3.0 + k as f64).sin(),
                        (t + 0.1).cos() / 7.0,
                        1e-12 * k as f64,
                    ]
                }
            })
            .collect();
        m.push_frame(
            1_765_000_000_123_456_789 + f * 8_333_333,
            40 + f as u64,
            &row,
        )
        .expect("frame");
    }
    m
}

fn states() -> Vec<SwimmerState> {
    (0..5)
        .map(|i| SwimmerState {
            stamp_ns: 1_765_000_000_123_456_789 + i * 8_333_333,
            frame_number: 40 + i as u32,
            pose: [0.1 * i as f64, -0.2, 3.0_f64.sqrt()],
            body_velocity: [1.0 / 3.0, f64::NAN, -0.0],
            shape: vec![0.25, -1.5],
            shape_velocity: vec![],
            arc_length: vec![0.05; i as usize],
            gait_phase: if i == 2 { f32::NAN } else { 0.1 * i as f32 },
            gait_id: 7,
            quality: i as u8,
        })
        .collect()
}

/// The expected decoded values, built from the inputs (not from the Rust reader).
fn expected(m: &MarkerTrajectories, s: &[SwimmerState], rig: &Rig) -> Json {
    let mut msgs = Vec::new();
    let mut states_json = Vec::new();
    for f in 0..m.n_frames() {
        let stamp = m.stamps_ns[f];
        let visible: Vec<Json> = (0..m.n_markers())
            .filter(|&k| m.visible(f, k))
            .map(|k| {
                let p = m.position(f, k);
                json!({"id_type": 2, "marker_index": k, "marker_name": m.labels[k],
                       "x": p[0], "y": p[1], "z": p[2]})
            })
            .collect();
        msgs.push(
            json!({"log_time": stamp, "stamp_sec": stamp / 1_000_000_000,
            "stamp_nanosec": stamp % 1_000_000_000, "frame_id": "mocap",
            "frame_number": m.frame_numbers[f], "markers": visible}),
        );
    }
    for st in s {
        let arr = |v: &[f64]| Json::Array(v.iter().map(|x| num(*x)).collect());
        states_json.push(
            json!({"log_time": st.stamp_ns, "stamp_sec": st.stamp_ns / 1_000_000_000,
            "stamp_nanosec": st.stamp_ns % 1_000_000_000, "frame_number": st.frame_number,
            "pose": arr(&st.pose), "body_velocity": arr(&st.body_velocity), "shape": arr(&st.shape),
            "shape_velocity": arr(&st.shape_velocity), "arc_length": arr(&st.arc_length),
            "gait_phase": num(st.gait_phase as f64), "gait_id": st.gait_id, "quality": st.quality}),
        );
    }
    let rig_meta: BTreeMap<String, String> = rig.to_metadata();
    json!({"profile": "ros2", "markers": msgs, "states": states_json,
           "metadata": {"geoswim.rig": rig_meta, "geoswim": {"units": "SI", "take_name": "interop"}}})
}

#[test]
fn python_mcap_ros2_decodes_what_rust_wrote() {
    let Some(py) = python() else {
        return;
    };
    let dir = std::env::temp_dir().join(format!("geoswim-interop-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let m = markers();
    let s = states();
    let rig = Rig::piecewise_default(1, 0.3);
    let mut extra = BTreeMap::new();
    extra.insert("take_name".to_string(), "interop".to_string());
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/check_geoswim_log.py");
    for compression in [
        LogCompression::Zstd,
        LogCompression::Lz4,
        LogCompression::None,
    ] {
        let log = dir.join(format!("interop-{compression:?}.mcap"));
        write_log(
            &log,
            &GeoswimLogOut {
                markers: &m,
                states: &s,
                rig: Some(&rig),
                metadata: Some(&extra),
            },
            &LogWriteOptions {
                compression,
                chunk_size: 4096,
            },
        )
        .expect("writes");
        let exp = dir.join("expected.json");
        std::fs::write(
            &exp,
            serde_json::to_string_pretty(&expected(&m, &s, &rig)).expect("json"),
        )
        .expect("write json");
        let out = Command::new(&py)
            .arg(&script)
            .arg(&log)
            .arg(&exp)
            .output()
            .expect("runs python");
        let stdout = String::from_utf8_lossy(&out.stdout);
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(
            out.status.success(),
            "{compression:?}: python check failed:\n{stdout}\n{stderr}"
        );
        assert!(
            stdout.contains("OK: 25 marker and 5 state messages"),
            "{stdout}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
