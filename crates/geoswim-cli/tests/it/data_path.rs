//! The data-path commands end to end: synth → empirical and diagnose, their files and errors.
use crate::common;

use std::path::PathBuf;

use common::{args, args_with, geoswim, ok};

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("geoswim-data-test", name, true)
}

#[test]
fn synth_empirical_and_diagnose_write_what_the_interfaces_promise() {
    let d = temp_dir("pipeline");
    let (lm, circle) = (d.join("lm.mcap"), d.join("circle.mcap"));
    let s = |x: &PathBuf| x.display().to_string();
    ok(&geoswim(&args_with(
        "synth --system piecewise --elongation quadratic:0.04 --gait lawnmower \
         --extent 4 --lanes 9 --period 16 --periods 1 --noise-mm 0.3 --out {}",
        &[&s(&lm)],
    )));
    ok(&geoswim(&args_with(
        "synth --system piecewise --elongation quadratic:0.04 --gait circle \
         --radius 2.5 --periods 6 --noise-mm 0.3 --seed 2 --out {} --truth {}",
        &[&s(&circle), &s(&d.join("truth.csv"))],
    )));
    assert!(d.join("truth.csv").exists());
    // empirical: docs/interfaces.md §6 arrays and the plots
    let emp = d.join("emp");
    let o = geoswim(&args_with(
        "empirical --data {} --grid 9 --range -3.5,3.5 --system piecewise \
         --holdout {} --out {} --json",
        &[&s(&lm), &s(&circle), &s(&emp)],
    ));
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert!(v["supported"].as_u64().unwrap_or(0) > 40, "{v}");
    assert!(
        v["holdout"]["rmse_relative"][1].as_f64().unwrap_or(1.0) < 0.2,
        "{v}"
    );
    let names = geoswim_tests_npz_names(&emp.join("empirical.npz"));
    for key in [
        "alpha1",
        "alpha2",
        "A",
        "supported",
        "k",
        "radius",
        "rcond",
        "stderr",
        "A_opt",
        "A_opt_stderr",
        "ccf_opt",
        "ccf_opt_stderr",
        "A_opt_model",
        "ccf_opt_model",
        "opt_inside",
    ] {
        assert!(
            names.iter().any(|n| n == key),
            "empirical.npz lacks {key}: {names:?}"
        );
    }
    for f in [
        "empirical_A_x.png",
        "model_A_x.png",
        "support.png",
        "holdout_velocity_y.png",
        "holdout_pose_x.png",
        "holdout_trajectory.png",
        "holdout.npz",
        "compare_A_x.png",
        "compare_ccf_theta.png",
    ] {
        assert!(emp.join(f).exists(), "{f}");
    }
    // Optimal coordinates of the data with bootstrap standard errors, against the model's.
    assert!(
        v["optimal"]["nodes_inside"].as_u64().unwrap_or(0) > 9,
        "{v}"
    );
    assert!(
        v["optimal"]["median_A_opt_stderr"][0]
            .as_f64()
            .unwrap_or(0.0)
            > 0.0,
        "{v}"
    );
    for key in [
        "coverage_2se",
        "ccf_coverage_2se",
        "median_error_relative_to_row_max",
    ] {
        assert_eq!(
            v["model_comparison_optimal"][key].as_array().map(Vec::len),
            Some(3),
            "{key}: {v}"
        );
    }
    for key in ["trajectory_rmse", "trajectory_coverage_2sigma", "runs"] {
        assert!(!v["holdout"][key].is_null(), "holdout.{key}: {v}");
    }
    // empirical.json is the library's typed summary serialised: its keys sorted at every
    // level (as the file has always had them), the same document as --json printed
    let text = std::fs::read_to_string(emp.join("empirical.json")).expect("empirical.json");
    let file: serde_json::Value = serde_json::from_str(&text).expect("JSON");
    assert_eq!(file, v);
    assert_eq!(
        text,
        serde_json::to_string_pretty(&file).expect("JSON"),
        "empirical.json's keys are not in sorted order"
    );
    // diagnose: docs/interfaces.md §7 keys, diagnosis.json, report.html with inline figures
    let diag = d.join("diag");
    let o = geoswim(&args_with(
        "diagnose --system piecewise --data {} {} --out {} --json --optimize-gait \
         efficiency:x",
        &[&s(&lm), &s(&circle), &s(&diag)],
    ));
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    for key in [
        "effect",
        "parameters",
        "confidence",
        "ranking",
        "where",
        "gap",
    ] {
        assert!(!v[key].is_null(), "missing {key}");
    }
    assert_eq!(v["effect"], "elongation", "{}", v["ranking"]);
    assert!(
        (v["parameters"]["b"].as_f64().unwrap_or(0.0) - 0.04).abs() < 0.006,
        "{}",
        v["parameters"]
    );
    assert!(v["gap"]["shrink"].as_f64().unwrap_or(0.0) > 0.5);
    // one estimate without each log, each finding the withheld b on the other logs alone
    let folds = v["parameters"]["b_folds"].as_array().expect("b_folds");
    assert_eq!(
        folds.len(),
        v["evidence"]["folds"].as_array().map_or(0, Vec::len)
    );
    for b in folds {
        assert!(
            (b.as_f64().unwrap_or(0.0) - 0.04).abs() < 0.006,
            "{folds:?}"
        );
    }
    assert!(
        html_has_folds(&diag),
        "the report states the estimates without each log"
    );
    assert!(v["where"]["component"].is_string() && v["where"]["shape_cells"].is_array());
    let html = std::fs::read_to_string(diag.join("report.html")).expect("report");
    assert!(
        html.contains("id=\"verdict\"") && html.contains("<svg") && html.contains("elongation")
    );
    let saved: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(diag.join("diagnosis.json")).expect("json"))
            .expect("parse");
    assert_eq!(saved, v);
    // --optimize-gait: both gaits as gait files; the corrected-optimal gait simulated by
    // `geoswim simulate` on corrected_system.toml (a second code path) moves as reported, and
    // re-planning on the corrected model is no worse than the nominal plan on it.
    let r = &v["replan"];
    assert_eq!(r["objective"], "efficiency", "{r}");
    let o = geoswim(&args_with(
        "simulate --system {} --gait {} --coords-nodes 31 --json",
        &[
            &s(&diag.join("corrected_system.toml")),
            &s(&diag.join("gait_corrected_optimal.toml")),
        ],
    ));
    ok(&o);
    let sim: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let reported = r["corrected_optimal"]["on_corrected"]["efficiency"][0]
        .as_f64()
        .expect("efficiency");
    let simulated = sim["efficiency"]["x"]
        .as_f64()
        .expect("simulated efficiency");
    assert!(
        (reported - simulated).abs() < 1e-6 * reported.abs() && reported.abs() > 0.05,
        "{reported} vs {simulated}"
    );
    let before = r["nominal_optimal"]["on_corrected"]["efficiency"][0]
        .as_f64()
        .expect("efficiency");
    assert!(
        reported.abs() >= before.abs() - 1e-9,
        "{reported} vs {before}"
    );
    let gain = r["gain"].as_f64().expect("gain");
    assert!((gain - (reported / before - 1.0)).abs() < 1e-12, "{gain}");
    assert!(diag.join("gait_nominal_optimal.toml").exists());
    // every separating gait the report names is a gait file the CLI can simulate
    for x in v["evidence"]["separating_gaits"].as_array().expect("array") {
        let file = diag.join(x["file"].as_str().expect("file"));
        let o = geoswim(&args_with(
            "simulate --system piecewise --gait {} --json",
            &[&s(&file)],
        ));
        ok(&o);
    }
    assert!(html.contains("id=\"replan\"") && html.contains("replan_gaits"));
    // bad input: a nominal model with three shape variables, and a missing log
    let o = geoswim(&args_with(
        "diagnose --system piecewise --data {} --out {}",
        &[&s(&d.join("missing.mcap")), &s(&diag)],
    ));
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing.mcap"));
    let _ = std::fs::remove_dir_all(&d);
}

/// Array names of an npz (a zip of `.npy` files).
fn geoswim_tests_npz_names(path: &std::path::Path) -> Vec<String> {
    let bytes = std::fs::read(path).expect("npz");
    // Local file headers: "PK\x03\x04", name length at offset 26, name at 30.
    let mut names = Vec::new();
    let mut i = 0;
    while i + 30 <= bytes.len() {
        if &bytes[i..i + 4] == b"PK\x03\x04" {
            let n = u16::from_le_bytes([bytes[i + 26], bytes[i + 27]]) as usize;
            let name = String::from_utf8_lossy(&bytes[i + 30..i + 30 + n]).into_owned();
            names.push(name.trim_end_matches(".npy").to_string());
            i += 30 + n;
        } else {
            i += 1;
        }
    }
    names
}

#[test]
fn head_drag_override_changes_the_connection() {
    let at = |extra: &[&str]| -> serde_json::Value {
        let mut args = vec![
            "connection",
            "--system",
            "piecewise",
            "--at",
            "1,0.5",
            "--json",
        ];
        args.extend_from_slice(extra);
        let o = geoswim(&args);
        ok(&o);
        serde_json::from_slice(&o.stdout).expect("JSON")
    };
    let (plain, head) = (at(&[]), at(&["--head-drag", "0.4"]));
    assert_ne!(plain["local_connection"], head["local_connection"]);
    let o = geoswim(&args(
        "connection --system piecewise --at 1,0.5 --head-drag=-1",
    ));
    assert_eq!(o.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&o.stderr).contains("head_drag"));
}

/// Whether the diagnosis report gives the range of the estimates without each log.
fn html_has_folds(diag: &std::path::Path) -> bool {
    std::fs::read_to_string(diag.join("report.html"))
        .map(|h| h.contains("without each log"))
        .unwrap_or(false)
}

#[test]
fn synth_records_with_every_artefact_and_refuses_bad_ones() {
    let d = temp_dir("artefacts");
    let s = |x: &PathBuf| x.display().to_string();
    let run = |extra: &[&str], out: &PathBuf| {
        let mut args = vec![
            "synth",
            "--system",
            "piecewise",
            "--gait",
            "circle",
            "--radius",
            "2",
            "--periods",
            "3",
            "--noise-mm",
            "0.2",
            "--json",
            "--out",
        ];
        let o = s(out);
        args.push(&o);
        args.extend_from_slice(extra);
        geoswim(&args)
    };
    let plain = run(&[], &d.join("plain.mcap"));
    ok(&plain);
    let plain: serde_json::Value = serde_json::from_slice(&plain.stdout).expect("JSON");
    let o = run(
        &[
            "--dropout-rate",
            "0.01",
            "--dropout-lengths",
            "1,30",
            "--frame-loss-rate",
            "0.02",
            "--float32",
            "--marker-height-mm",
            "10",
            "--marker-s-error-mm",
            "-2,0,1.5,1,0,2",
            "--rest",
            "1",
            "--ramp",
            "0.5",
            "--speed-variation",
            "0.3",
        ],
        &d.join("spoilt.mcap"),
    );
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    // 3 s of gait + 2 × 1 s rest + 0.5 s of ramps at 120 Hz is 661 frames before the losses
    let (n0, n1) = (
        plain["frames"].as_u64().expect("frames"),
        v["frames"].as_u64().expect("frames"),
    );
    assert_eq!(n0, 361, "{plain}");
    assert!((560..661).contains(&n1), "{v}");
    // the log reads back through the importer
    ok(&geoswim(&[
        "convert",
        &s(&d.join("spoilt.mcap")),
        &s(&d.join("again.mcap")),
    ]));
    for (bad, needle) in [
        (vec!["--dropout-lengths", "0,3"], "--dropout-lengths"),
        (vec!["--speed-variation", "1.2"], "speed_variation"),
        (vec!["--marker-s-error-mm", "1,2"], "the rig has 6 markers"),
    ] {
        let o = run(&bad, &d.join("bad.mcap"));
        assert_ne!(o.status.code(), Some(0), "{bad:?}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains(needle), "{bad:?}: {e}");
        assert!(!d.join("bad.mcap").exists(), "{bad:?} wrote a file");
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn an_empirical_npz_is_a_system_for_optimize() {
    // A robot recorded on a dense lawnmower: the optimiser runs on its empirical connection
    // (docs/empirical.md, "The empirical connection as a system"); the gait it finds, simulated
    // on the true model, moves as the data promised; outside the support is a clear error.
    let d = temp_dir("emp-system");
    let lm = d.join("lm.mcap");
    let s = |x: &PathBuf| x.display().to_string();
    ok(&geoswim(&args_with(
        "synth --system piecewise --gait lawnmower --extent 4 --lanes 17 --period \
         60 --periods 1 --noise-mm 0.2 --out {}",
        &[&s(&lm)],
    )));
    let emp = d.join("emp");
    ok(&geoswim(&args_with(
        "empirical --data {} --grid 21 --out {}",
        &[&s(&lm), &s(&emp)],
    )));
    let npz = s(&emp.join("empirical.npz"));
    let opt = d.join("opt");
    let o = geoswim(&args_with(
        "optimize --system {} --metric piecewise --objective efficiency \
         --direction x --json --out {}",
        &[&npz, &s(&opt)],
    ));
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert!(
        v["system"].as_str().unwrap_or("").starts_with("empirical"),
        "{v}"
    );
    assert!(
        v["support"].as_str().unwrap_or("").contains("supported"),
        "{v}"
    );
    let claimed = v["efficiency"]["x"].as_f64().expect("efficiency");
    assert!(opt.join("gait.toml").exists() && opt.join("ccf.png").exists());
    // The same gait on the true model (the preset that made the log).
    let o = geoswim(&args_with(
        "simulate --system piecewise --gait {} --json",
        &[&s(&opt.join("gait.toml"))],
    ));
    ok(&o);
    let t: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let actual = t["efficiency"]["x"].as_f64().expect("efficiency");
    assert!(
        claimed.abs() > 1e-3 && (actual / claimed - 1.0).abs() < 0.05,
        "claimed {claimed}, on the true model {actual}"
    );
    // simulate on the archive: the gait's efficiency on the data, as the optimiser reported.
    let o = geoswim(&args_with(
        "simulate --system {} --metric piecewise --gait {} --json",
        &[&npz, &s(&opt.join("gait.toml"))],
    ));
    ok(&o);
    let e: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let on_data = e["efficiency"]["x"].as_f64().expect("efficiency");
    assert!(
        (on_data / claimed - 1.0).abs() < 0.01,
        "{on_data} vs {claimed}"
    );
    assert!(e["support"].as_str().is_some(), "{e}");
    // Outside the support: an error naming the shape and the support.
    let o = geoswim(&args_with(
        "optimize --system {} --coords-range -9,9 --json",
        &[&npz],
    ));
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("outside the support") && err.contains("largest supported rectangle"),
        "{err}"
    );
    // Overrides of a physical system do not apply.
    let o = geoswim(&args_with("optimize --system {} --drag-ratio 3", &[&npz]));
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("data-defined"));
}

#[test]
fn a_poorly_excited_log_gets_advice_and_a_gait_that_covers_the_gap() {
    // A circle of radius 1 over a 9 × 9 grid of [−3, 3]²: most nodes see no samples at all.
    let d = temp_dir("advice");
    let log = d.join("circle.mcap");
    let s = |x: &PathBuf| x.display().to_string();
    ok(&geoswim(&args_with(
        "synth --system piecewise --gait circle --radius 1 --periods 8 --noise-mm \
         0.2 --out {}",
        &[&s(&log)],
    )));
    let out = d.join("emp");
    let o = geoswim(&args_with(
        "empirical --data {} --grid 9 --range -3,3 --out {} --json",
        &[&s(&log), &s(&out)],
    ));
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    let advice = &v["advice"];
    let message = advice["message"].as_str().unwrap_or("");
    assert!(message.contains("too few samples"), "{v}");
    assert!(
        advice["unsupported"]["too_few_samples"]
            .as_u64()
            .unwrap_or(0)
            > 40,
        "{v}"
    );
    let region = &advice["missing_region"];
    assert!(
        region[0][0].as_f64() == Some(-3.0) && region[1][1].as_f64() == Some(3.0),
        "{v}"
    );
    // The advised gait is a gait file the other commands read: a lawnmower over the region.
    let gait = out.join("excitation_gait.toml");
    let text = std::fs::read_to_string(&gait).expect("excitation_gait.toml");
    assert!(text.contains("polygon"), "{text}");
    ok(&geoswim(&args_with(
        "simulate --system piecewise --gait {} --coords-range -3.5,3.5 --json",
        &[&s(&gait)],
    )));
}

/// A `link-modes` rig (examples/rigs/cmu_snake.toml, issue 18): `synth` films the 12-link chain
/// driven along the serpenoid's modes; the truth table has the two amplitudes and no arc-length
/// columns; `empirical` reads the log's rig (its `modes` metadata) and fits the 2-D connection.
#[test]
fn a_modal_snake_is_synthesised_and_fitted_from_its_log() {
    let dir = temp_dir("modal-snake");
    let rig = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/rigs/cmu_snake.toml")
        .to_string_lossy()
        .into_owned();
    let log = dir.join("snake.mcap").to_string_lossy().into_owned();
    let truth = dir.join("truth.csv");
    ok(&geoswim(&args_with(
        "synth --system serpenoid --rig {} --gait lawnmower --extent 5 --lanes 7 \
         --period 20 --periods 1 --noise-mm 0.2 --marker-height-mm 50 --out {} \
         --truth {}",
        &[&rig, &log, &truth.to_string_lossy()],
    )));
    let text = std::fs::read_to_string(&truth).expect("truth");
    let header = text.lines().next().expect("header");
    assert_eq!(
        header,
        "stamp_ns,x,y,theta,vx,vy,omega,alpha1,alpha2,alpha_dot1,alpha_dot2"
    );
    let out = dir.join("emp").to_string_lossy().into_owned();
    let o = geoswim(&args_with(
        "empirical --data {} --system serpenoid --grid 11 --json --out {}",
        &[&log, &out],
    ));
    ok(&o);
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert!(
        v["supported"].as_u64().expect("supported") > 60,
        "{}",
        v["supported"]
    );
    assert_eq!(v["model_comparison"]["system"], "serpenoid");
}
