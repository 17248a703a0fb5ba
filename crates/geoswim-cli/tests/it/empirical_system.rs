//! `--system empirical.npz` for `connection`, `ccf`, `coords` and `animate` (issue 13 item 4):
//! the data-defined field of a synthetic robot, checked against its true model (the preset
//! that made the log), and the error outside the support.
use crate::common;

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use common::{geoswim, json, stderr};
use geoswim_output::npz::read_npz;
use serde_json::Value;

/// A dense 17-lane lawnmower of `piecewise` over [−4, 4]², 0.2 mm noise, fitted once for
/// all tests of this module: the archive's path.
fn archive() -> &'static Path {
    static ARCHIVE: OnceLock<PathBuf> = OnceLock::new();
    ARCHIVE.get_or_init(|| {
        let d = common::fresh_dir("geoswim-empirical-system", "archive", true);
        let lm = d.join("lm.mcap");
        let s = |x: &Path| x.display().to_string();
        common::ok(&geoswim(&[
            "synth",
            "--system",
            "piecewise",
            "--gait",
            "lawnmower",
            "--extent",
            "4",
            "--lanes",
            "17",
            "--period",
            "60",
            "--periods",
            "1",
            "--noise-mm",
            "0.2",
            "--out",
            &s(&lm),
        ]));
        let emp = d.join("emp");
        common::ok(&geoswim(&[
            "empirical",
            "--data",
            &s(&lm),
            "--grid",
            "21",
            "--out",
            &s(&emp),
        ]));
        emp.join("empirical.npz")
    })
}

fn npz() -> String {
    archive().display().to_string()
}

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("geoswim-empirical-system", name, true)
}

fn matrix(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("rows")
        .iter()
        .flat_map(|r| {
            r.as_array()
                .expect("row")
                .iter()
                .map(|x| x.as_f64().expect("number"))
        })
        .collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

/// The error of a command that must fail outside the support.
fn outside_error(args: &[&str]) -> String {
    let o = geoswim(args);
    assert!(
        !o.status.success(),
        "{args:?} succeeded outside the support"
    );
    let err = stderr(&o);
    assert!(
        err.contains("outside the support") && err.contains("largest supported rectangle"),
        "{args:?}: {err}"
    );
    err
}

#[test]
fn connection_and_ccf_at_a_point_match_the_true_model_within_their_errors() {
    let npz = npz();
    for alpha in ["0.5,-0.5", "-1.5,1", "2,2.5"] {
        let e = json(&geoswim(&[
            "connection",
            "--system",
            &npz,
            "--metric",
            "piecewise",
            "--at",
            alpha,
            "--json",
        ]));
        let t = json(&geoswim(&[
            "connection",
            "--system",
            "piecewise",
            "--at",
            alpha,
            "--json",
        ]));
        assert!(
            e["system"].as_str().unwrap_or("").starts_with("empirical"),
            "{e}"
        );
        assert!(
            e["support"].as_str().unwrap_or("").contains("supported"),
            "{e}"
        );
        let (a, at) = (
            matrix(&e["local_connection"]),
            matrix(&t["local_connection"]),
        );
        let se = matrix(&e["local_connection_stderr"]);
        let scale = at.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for k in 0..6 {
            assert!(se[k] > 0.0, "{e}");
            assert!(
                (a[k] - at[k]).abs() < 0.05 * scale,
                "at {alpha}, entry {k}: data {} vs true {} (scale {scale})",
                a[k],
                at[k]
            );
        }
        // the cost metric is the model's
        assert_eq!(e["metric"], t["metric"]);
        // the CCF: within 3 se of the truth, and `ccf` reports the same numbers
        let (d, dt, dse) = (
            floats(&e["ccf"]),
            floats(&t["ccf"]),
            floats(&e["ccf_stderr"]),
        );
        for i in 0..3 {
            assert!(
                (d[i] - dt[i]).abs() <= 3.0 * dse[i] + 0.02 * dt[i].abs(),
                "at {alpha}, DA_{i}: data {} ± {} vs true {}",
                d[i],
                dse[i],
                dt[i]
            );
        }
        let c = json(&geoswim(&[
            "ccf", "--system", &npz, "--at", alpha, "--json",
        ]));
        assert_eq!(c["ccf"], e["ccf"]);
        assert!(c.get("local_connection").is_none(), "{c}");
    }
    // Without --metric the cost metric is the identity.
    let e = json(&geoswim(&[
        "connection",
        "--system",
        &npz,
        "--at",
        "0,0",
        "--json",
    ]));
    assert_eq!(matrix(&e["metric"]), vec![1.0, 0.0, 0.0, 1.0]);
    let err = outside_error(&["connection", "--system", &npz, "--at", "9,0", "--json"]);
    assert!(err.contains("[9.0, 0.0]"), "{err}");
    outside_error(&["ccf", "--system", &npz, "--at", "0,-7"]);
    // --metric is for archives only
    let o = geoswim(&[
        "connection",
        "--system",
        "piecewise",
        "--metric",
        "piecewise",
        "--at",
        "0,0",
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("data-defined"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn connection_on_a_grid_is_the_smooth_fit_inside_the_support() {
    let npz = npz();
    let d = temp_dir("grid");
    let out = d.join("grid");
    let v = json(&geoswim(&[
        "connection",
        "--system",
        &npz,
        "--grid",
        "9",
        "--range",
        "-1,3",
        "--plots",
        "png",
        "--out",
        &out.display().to_string(),
        "--json",
    ]));
    assert_eq!(
        v["arrays"]["A_stderr"],
        serde_json::json!([9, 9, 3, 2]),
        "{v}"
    );
    for f in [
        "connection_x.png",
        "ccf_theta.png",
        "ccf_stderr_x.png",
        "metric.png",
    ] {
        assert!(out.join(f).exists(), "{f}");
    }
    let arrays = read_npz(&out.join("connection.npz")).expect("connection.npz");
    let (shape, a) = &arrays["A"];
    assert_eq!(shape, &vec![9, 9, 3, 2]);
    let (_, a1) = &arrays["alpha1"];
    let (_, a2) = &arrays["alpha2"];
    let (_, se) = &arrays["A_stderr"];
    // Against the true model at the same nodes: median error ≤ 5 % of the row maximum, and
    // the truth within ±3 se for most entries.
    let mut err = [Vec::new(), Vec::new(), Vec::new()];
    let mut row_max = [0.0f64; 3];
    let mut covered = 0;
    let t = geoswim_core::System::preset("piecewise").expect("preset");
    for p in 0..81 {
        let at = t.connection(&[a1[p], a2[p]]).expect("true A");
        for r in 0..3 {
            for c in 0..2 {
                let k = 6 * p + 2 * r + c;
                assert!(a[k].is_finite() && se[k] > 0.0);
                row_max[r] = row_max[r].max(at[(r, c)].abs());
                err[r].push((a[k] - at[(r, c)]).abs());
                covered += usize::from((a[k] - at[(r, c)]).abs() <= 3.0 * se[k]);
            }
        }
    }
    for r in 0..3 {
        err[r].sort_by(f64::total_cmp);
        let median = err[r][err[r].len() / 2] / row_max[r];
        assert!(median < 0.05, "row {r}: median error {median}");
    }
    assert!(
        covered as f64 >= 0.85 * 486.0,
        "{covered} of 486 within 3 se"
    );
    // A grid reaching outside the support is an error naming a shape and the support.
    outside_error(&[
        "connection",
        "--system",
        &npz,
        "--grid",
        "9",
        "--range",
        "-9,9",
        "--plots",
        "none",
        "--out",
        &d.join("outside").display().to_string(),
    ]);
    // Default range: the largest supported rectangle, inside the support by construction.
    let v = json(&geoswim(&[
        "ccf",
        "--system",
        &npz,
        "--grid",
        "5",
        "--plots",
        "none",
        "--out",
        &d.join("default").display().to_string(),
        "--json",
    ]));
    let range = &v["grid"]["range"];
    assert!(
        range[0][1].as_f64().expect("hi") - range[0][0].as_f64().expect("lo") > 4.0,
        "{v}"
    );
}

#[test]
fn optimal_coordinates_of_the_data_match_those_of_the_true_model() {
    let npz = npz();
    let d = temp_dir("coords");
    let s = |x: &Path| x.display().to_string();
    let e = json(&geoswim(&[
        "coords",
        "--system",
        &npz,
        "--metric",
        "piecewise",
        "--coords-range",
        "-1,3",
        "--coords-nodes",
        "15",
        "--out",
        &s(&d.join("data")),
        "--json",
    ]));
    let t = json(&geoswim(&[
        "coords",
        "--system",
        "piecewise",
        "--coords-range",
        "-1,3",
        "--coords-nodes",
        "15",
        "--out",
        &s(&d.join("true")),
        "--json",
    ]));
    assert!(e["support"].as_str().is_some(), "{e}");
    let msq = |v: &Value, which: &str, c: &str| {
        v["mean_square_connection"][which][c].as_f64().expect("msq")
    };
    // the optimal frame shrinks the data's connection as it shrinks the model's
    for c in ["x", "theta"] {
        assert!(msq(&e, "optimal", c) < msq(&e, "body", c), "{e}");
        let (de, dt) = (msq(&e, "optimal", c), msq(&t, "optimal", c));
        assert!((de / dt - 1.0).abs() < 0.1, "{c}: {de} vs {dt}");
    }
    let be = &read_npz(&d.join("data").join("coords.npz")).expect("npz")["beta"].1;
    let bt = &read_npz(&d.join("true").join("coords.npz")).expect("npz")["beta"].1;
    let scale = bt.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    let worst = be
        .iter()
        .zip(bt)
        .fold(0.0f64, |m, (a, b)| m.max((a - b).abs()));
    assert!(worst < 0.05 * scale, "β differs by {worst} (scale {scale})");
    // connection --coords optimal at a point: A_opt of the data against the model's
    let args = |sys: &str| {
        vec![
            "connection".to_string(),
            "--system".into(),
            sys.into(),
            "--coords".into(),
            "optimal".into(),
            "--coords-range".into(),
            "-1,3".into(),
            "--coords-nodes".into(),
            "15".into(),
            "--at".into(),
            "1,0.5".into(),
            "--json".into(),
        ]
    };
    let run = |a: Vec<String>| json(&geoswim(&a.iter().map(String::as_str).collect::<Vec<_>>()));
    let (ae, at) = (run(args(&npz)), run(args("piecewise")));
    assert_eq!(ae["coords"], "optimal");
    let (x, y) = (
        matrix(&ae["local_connection"]),
        matrix(&at["local_connection"]),
    );
    let scale = y.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for k in 0..6 {
        assert!(
            (x[k] - y[k]).abs() < 0.05 * scale,
            "A_opt entry {k}: {} vs {}",
            x[k],
            y[k]
        );
    }
    outside_error(&[
        "coords",
        "--system",
        &npz,
        "--coords-range",
        "-9,9",
        "--out",
        &s(&d.join("outside")),
    ]);
}

#[test]
fn animate_draws_the_model_body_moving_as_the_data_say() {
    let npz = npz();
    let d = temp_dir("animate");
    let s = |x: &Path| x.display().to_string();
    let common_args = [
        "--gait",
        "circle",
        "--radius",
        "1.5",
        "--periods",
        "1",
        "--frames",
        "4",
        "--size",
        "200,160",
        "--json",
    ];
    let mut a = vec!["animate", "--system", &npz, "--metric", "piecewise"];
    let gif = s(&d.join("data.gif"));
    a.extend(common_args);
    a.extend(["--out", &gif]);
    let e = json(&geoswim(&a));
    let mut b = vec!["animate", "--system", "piecewise"];
    let gif_t = s(&d.join("true.gif"));
    b.extend(common_args);
    b.extend(["--out", &gif_t]);
    let t = json(&geoswim(&b));
    assert!(d.join("data.gif").exists() && d.join("data.csv").exists());
    let pe = floats(&e["swimmers"][0]["final_pose"]);
    let pt = floats(&t["swimmers"][0]["final_pose"]);
    let step = (pt[0].powi(2) + pt[1].powi(2)).sqrt();
    assert!(step > 1e-3, "the circle moves: {pt:?}");
    assert!(
        ((pe[0] - pt[0]).powi(2) + (pe[1] - pt[1]).powi(2)).sqrt() < 0.05 * step
            && (pe[2] - pt[2]).abs() < 0.05 * pt[2].abs().max(0.01),
        "data {pe:?} vs true {pt:?}"
    );
    // no body without --metric; a gait leaving the support fails naming it
    let o = geoswim(&[
        "animate",
        "--system",
        &npz,
        "--gait",
        "circle",
        "--radius",
        "1",
        "--out",
        &s(&d.join("x.gif")),
    ]);
    assert!(
        !o.status.success() && stderr(&o).contains("--metric"),
        "{}",
        stderr(&o)
    );
    outside_error(&[
        "animate",
        "--system",
        &npz,
        "--metric",
        "piecewise",
        "--gait",
        "circle",
        "--radius",
        "8",
        "--frames",
        "3",
        "--out",
        &s(&d.join("y.gif")),
    ]);
}
