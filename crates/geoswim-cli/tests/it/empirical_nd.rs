//! The empirical connection of m ≠ 2 shape variables from the command line (issue 18): `geoswim
//! synth` films the four-link chain (examples/rigs/four_link.toml, link angles) on six
//! volume-filling Fourier gaits, `geoswim empirical --method knn` regresses A with m + m² = 12
//! unknowns per component, the default smooth estimator fits it with 3·3·8³ spline unknowns, and
//! both are compared with the model's A at their supported nodes.
use crate::common;

use std::path::{Path, PathBuf};

use common::{geoswim, json, ok, stderr};

fn example(path: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples")
        .join(path)
        .to_string_lossy()
        .into_owned()
}

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("geoswim-cli-empirical-nd", name, true)
}

/// Harmonics 3…11 spread over the three joints, one permutation of the rows per log.
fn gait_file(dir: &Path, k: usize) -> String {
    let cos = [
        "[0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
        "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3]",
        "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.4, 0.0, 0.0, 0.0, 0.0]",
    ];
    let sin = [
        "[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0]",
        "[0.0, 0.0, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
        "[0.0, 0.0, 0.0, 0.3, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]",
    ];
    let perms = [
        [0, 1, 2],
        [0, 2, 1],
        [1, 0, 2],
        [1, 2, 0],
        [2, 0, 1],
        [2, 1, 0],
    ];
    let p = perms[k];
    let rows = |r: &[&str; 3]| p.iter().map(|&i| r[i]).collect::<Vec<_>>().join(", ");
    let text = format!(
        "version = 1\n[gait]\ntype = \"fourier\"\nmean = [0.0, 0.0, 0.0]\ncos = [{}]\nsin = [{}]\n",
        rows(&cos),
        rows(&sin)
    );
    let path = dir.join(format!("gait{k}.toml"));
    std::fs::write(&path, text).expect("gait file");
    path.to_string_lossy().into_owned()
}

#[test]
fn knn_recovers_the_four_link_chains_connection_from_synthetic_logs() {
    let dir = temp_dir("knn");
    let system = example("systems/four_link.toml");
    let rig = example("rigs/four_link.toml");
    let mut logs = Vec::new();
    for k in 0..6 {
        let gait = gait_file(&dir, k);
        let log = dir
            .join(format!("log{k}.mcap"))
            .to_string_lossy()
            .into_owned();
        let seed = (10 + k).to_string();
        ok(&geoswim(&[
            "synth",
            "--system",
            &system,
            "--rig",
            &rig,
            "--gait",
            &gait,
            "--period",
            "120",
            "--periods",
            "1",
            "--noise-mm",
            "0.1",
            "--seed",
            &seed,
            "--out",
            &log,
        ]));
        logs.push(log);
    }
    let out = dir.join("emp").to_string_lossy().into_owned();
    let mut args: Vec<&str> = vec!["empirical", "--data"];
    args.extend(logs.iter().map(String::as_str));
    args.extend([
        "--method", "knn", "--grid", "5", "--rcond", "0.5", "--system", &system, "--json", "--out",
        &out,
    ]);
    let v = json(&geoswim(&args));
    assert_eq!(v["shape_variables"], 3);
    assert_eq!(v["settings"]["k_min"], 12);
    assert_eq!(v["cost_of_dimension"]["unknowns_per_component"], 12);
    assert_eq!(v["grid"]["points"], 125);
    let c = &v["comparison"];
    let f = |k: &str| c[k].as_f64().expect("number");
    eprintln!("supported {} of 125; comparison {c}", v["supported"]);
    assert!(v["supported"].as_u64().expect("count") >= 10, "{v}");
    // A agrees with the model's: the largest error is well below A's own size
    assert!(f("max_abs_error") < 0.5 * f("rms_model"), "{c}");
    // the standard errors: nominal coverage of ±2σ is 0.95; measured 0.74 here (the 3-D
    // standard errors are too small by a factor ~1.9, docs/empirical.md), so only a floor
    assert!(f("within_2se") > 0.5 && f("rms_z") < 3.0, "{c}");
    assert!(Path::new(&out).join("empirical.npz").is_file());
    // the default estimator: the smooth fit in 3-D, the kNN beside it
    let out_smooth = dir.join("smooth").to_string_lossy().into_owned();
    // a held-out log: gait 5 filmed again with another seed
    let held = dir.join("held.mcap").to_string_lossy().into_owned();
    let gait = gait_file(&dir, 5);
    ok(&geoswim(&[
        "synth",
        "--system",
        &system,
        "--rig",
        &rig,
        "--gait",
        &gait,
        "--period",
        "60",
        "--periods",
        "1",
        "--noise-mm",
        "0.1",
        "--seed",
        "77",
        "--out",
        &held,
    ]));
    let mut args: Vec<&str> = vec!["empirical", "--data"];
    args.extend(logs.iter().map(String::as_str));
    args.extend([
        "--grid",
        "5",
        "--system",
        &system,
        "--holdout",
        &held,
        "--json",
        "--out",
        &out_smooth,
    ]);
    let v = json(&geoswim(&args));
    assert_eq!(v["estimator"], "smooth");
    assert_eq!(v["shape_variables"], 3);
    let cost = &v["cost_of_dimension"];
    // 5 segments per axis: 3 · 3 · 8³ unknowns
    assert_eq!(v["smooth"]["segments"], 5);
    assert_eq!(cost["smooth_unknowns"], 4608, "{cost}");
    let c = &v["comparison"];
    let f = |k: &str| c[k].as_f64().expect("number");
    eprintln!(
        "smooth: supported {} of 125; comparison {c}; knn {}",
        v["supported"], v["knn"]
    );
    assert!(v["supported"].as_u64().expect("count") >= 10, "{v}");
    assert!(f("within_2se") >= 0.9, "{c}");
    assert!(f("max_abs_error") < 0.5 * f("rms_model"), "{c}");
    assert!(v["knn"]["comparison"]["nodes"].as_u64().is_some(), "{v}");
    for key in [
        "A",
        "A_stderr",
        "ccf",
        "supported",
        "smooth_coef",
        "A_knn",
        "A_model",
    ] {
        assert!(v["arrays"][key].is_array(), "{key}: {}", v["arrays"]);
    }
    assert_eq!(v["arrays"]["smooth_basis"], serde_json::json!([7]));
    // the held-out log's body velocity, predicted inside the support with ±2σ intervals
    let h = &v["holdout"];
    eprintln!("holdout {h}");
    assert!(h["frames_predicted"].as_u64().expect("count") > 100, "{h}");
    for c in 0..3 {
        let cov = h["interval_coverage_2sigma"][c].as_f64().expect("coverage");
        assert!(cov >= 0.85, "{h}");
    }
    assert!(Path::new(&out_smooth).join("holdout.npz").is_file());
    // the square window is 2-D, and says so
    let o = geoswim(&[
        "empirical",
        "--data",
        &logs[0],
        "--method",
        "window",
        "--grid",
        "5",
        "--out",
        &out,
    ]);
    assert_eq!(o.status.code(), Some(1), "window");
    let e = stderr(&o);
    assert!(e.contains("has 3") && e.contains("--method knn"), "{e}");
}
