//! Shape spaces of more than two dimensions from the command line (issue 18): the four-link
//! chain (3 shape variables) of examples/systems/ through every command, against the
//! independent lumped-link model of geoswim-core's tests (the same file, included).
use crate::common;

use std::path::{Path, PathBuf};

use common::{args, args_with, example, fails_with, geoswim, json, ok, stderr, vec3};

#[path = "../../../geoswim-core/tests/it/lumped_chain.rs"]
mod lumped_chain;

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("geoswim-cli-ndim", name, false)
}

/// The gait of examples/systems/four_link_gait.toml.
fn four_link_path(t: f64) -> (Vec<f64>, Vec<f64>) {
    lumped_chain::fourier_path(
        &[0.0, 0.0, 0.0],
        &[vec![0.8, 0.0], vec![0.0, 0.1], vec![-0.8, 0.0]],
        &[vec![0.0, 0.1], vec![0.8, 0.0], vec![0.0, 0.0]],
        t,
    )
}

/// Issue 18's "done when", from the CLI: `simulate` of the four-link chain on a 3-D Fourier
/// gait file agrees with the lumped links integrated by RK4 to 1e-6, in the base frame, and the
/// JSON has the displacement in the m-D optimal coordinates (31³ nodes over the system's range)
/// and says what is exact there (tests/it/optimal_nd.rs checks those values).
#[test]
fn simulate_four_link_chain_matches_the_lumped_model() {
    let dir = temp_dir("simulate");
    let d = dir.to_string_lossy().into_owned();
    let o = geoswim(&args_with(
        "simulate --system {} --gait {} --json --out {}",
        &[
            &example("four_link.toml"),
            &example("four_link_gait.toml"),
            &d,
        ],
    ));
    let v = json(&o);
    let (g, cost) = lumped_chain::lumped_chain_rk4(&four_link_path, 2.0, 2000);
    let disp = vec3(&v["displacement"]);
    eprintln!(
        "CLI {disp:?} cost {}; lumped + RK4 {g:?} cost {cost}",
        v["cost"]
    );
    for i in 0..3 {
        assert!(
            (disp[i] - g[i]).abs() < 1e-6,
            "component {i}: {} vs {}",
            disp[i],
            g[i]
        );
    }
    let c = v["cost"].as_f64().expect("cost");
    assert!((c - cost).abs() < 1e-6 * cost);
    assert_eq!(v["shape_variables"], 3);
    assert!(v["displacement_optimal"].is_array());
    assert!(v["cbvi"].is_null() && v["bvi_optimal"].is_null() && v["optimal"].is_null());
    assert_eq!(v["coords"]["nodes"], 31);
    // 31³ = 29,791 nodes: within the budget of 32,768, so not capped
    assert_eq!(v["coords"]["nodes_requested"], 31);
    assert_eq!(v["coords"]["capped"], false);
    assert_eq!(
        v["coords"]["domain"],
        serde_json::json!([[-3.0, 3.0], [-3.0, 3.0], [-3.0, 3.0]])
    );
    assert_eq!(v["efficiency_frame"], "body");
    let note = v["optimal_note"].as_str().expect("note");
    assert!(note.contains("for 3 shape variables"), "{note}");
    let ex = v["efficiency"]["x"].as_f64().expect("efficiency");
    assert!((ex - disp[0] / c).abs() < 1e-15);
    assert_eq!(v["integration"]["converged"], true);
    // files
    let csv = std::fs::read_to_string(dir.join("trajectory.csv")).expect("trajectory.csv");
    assert!(
        csv.starts_with(
            "t,x,y,theta,xi_x,xi_y,xi_theta,alpha1,alpha2,alpha3,x_optimal,y_optimal,theta_optimal\n"
        ),
        "{}",
        &csv[..100]
    );
    assert_eq!(csv.lines().count(), 1 + 101);
    // the optimal-coordinate pose β(α₀)⁻¹ g(t) β(α(t)) starts at the identity and ends at
    // displacement_optimal (the gait is closed), and it is not the base frame's pose
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().expect("number")).collect())
        .collect();
    let (first, last) = (&rows[0], &rows[rows.len() - 1]);
    let opt = vec3(&v["displacement_optimal"]);
    for i in 0..3 {
        assert!(first[10 + i].abs() < 1e-12, "{first:?}");
        assert!((last[10 + i] - opt[i]).abs() < 1e-12, "{last:?} vs {opt:?}");
    }
    assert!((last[11] - last[2]).abs() > 1e-3, "{last:?}");
    for f in [
        "simulation.json",
        "system.toml",
        "trajectory.png",
        "gait_alpha12.png",
        "gait_alpha13.svg",
        "gait_alpha23.png",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    // --stretch is 2-D only, and says so
    let o = geoswim(&args_with(
        "simulate --system {} --gait {} --out {} --stretch",
        &[
            &example("four_link.toml"),
            &example("four_link_gait.toml"),
            &d,
        ],
    ));
    fails_with(&o, 1, &["has 3"]);
}

/// The m = 2 contract is unchanged: no m-D keys in the JSON of a two-variable system.
#[test]
fn two_dimensional_simulate_json_is_unchanged() {
    let v = json(&geoswim(&args(
        "simulate --system purcell --gait circle --radius 1 --json",
    )));
    for key in [
        "optimal_note",
        "efficiency_frame",
        "shape_variables",
        "optimal",
    ] {
        assert!(v.get(key).is_none(), "{key}");
    }
    assert!(v["displacement_optimal"].is_array() && v["coords"]["nodes"] == 31);
}

/// `optimize` for m = 3: the base-frame optimiser beats its seed, converges, says which frame
/// it used, and its gait file simulates to the reported displacement; the motion is the lumped
/// model's.
#[test]
fn optimize_four_link_chain_in_the_base_frame() {
    let dir = temp_dir("optimize");
    let d = dir.to_string_lossy().into_owned();
    let v = json(&geoswim(&args_with(
        "optimize --system {} --coords-range=-3,3 --order 1 --json --out {}",
        &[&example("four_link.toml"), &d],
    )));
    assert_eq!(v["frame"], "body");
    assert_eq!(v["shape_variables"], 3);
    assert!(v["displacement_optimal"].is_null() && v["surrogate"].is_null());
    assert_eq!(v["convergence"]["status"], "converged", "{v}");
    let history = v["convergence"]["objective_history"]
        .as_array()
        .expect("history");
    let (first, last) = (
        history[0].as_f64().expect("J"),
        history.last().expect("J").as_f64().expect("J"),
    );
    let e = v["efficiency"]["x"].as_f64().expect("efficiency");
    assert!(
        e.abs() > first.abs() + 1e-3 && (e - last).abs() < 1e-6 * e.abs(),
        "{first} → {last}, exact {e}"
    );
    for f in [
        "optimize.json",
        "gait.toml",
        "gait_alpha12.png",
        "gait_alpha23.svg",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    let gait = dir.join("gait.toml").to_string_lossy().into_owned();
    let s = json(&geoswim(&args_with(
        "simulate --system {} --gait {} --json",
        &[&example("four_link.toml"), &gait],
    )));
    let (a, b) = (vec3(&v["displacement"]), vec3(&s["displacement"]));
    for i in 0..3 {
        assert!(
            (a[i] - b[i]).abs() < 1e-8,
            "component {i}: {} vs {}",
            a[i],
            b[i]
        );
    }
    // the optimum against the lumped model
    let g = &v["gait"];
    let coeffs = |key: &str| -> Vec<Vec<f64>> {
        g[key]
            .as_array()
            .expect("coefficients")
            .iter()
            .map(|r| {
                r.as_array()
                    .expect("row")
                    .iter()
                    .map(|x| x.as_f64().expect("x"))
                    .collect()
            })
            .collect()
    };
    let mean: Vec<f64> = g["mean"]
        .as_array()
        .expect("mean")
        .iter()
        .map(|x| x.as_f64().expect("x"))
        .collect();
    let (cos, sin) = (coeffs("cos"), coeffs("sin"));
    let (lumped, _) = lumped_chain::lumped_chain_rk4(
        &|t| lumped_chain::fourier_path(&mean, &cos, &sin, t),
        2.0,
        2000,
    );
    for i in 0..3 {
        assert!((a[i] - lumped[i]).abs() < 1e-6, "component {i}");
    }
    // what is 2-D only says so
    let o = geoswim(&args_with(
        "optimize --system {} --objective displacement --unconstrained",
        &[&example("four_link.toml")],
    ));
    fails_with(&o, 1, &["has 3"]);
}

/// `connection --at` and `ccf --at` for m = 3: A is 3 × 3, M 3 × 3, and the CCF has one twist
/// per pair, named; A is the lumped model's.
#[test]
fn connection_and_ccf_at_a_point_name_every_pair() {
    let v = json(&geoswim(&args_with(
        "connection --system {} --at=0.3,-0.2,0.5 --json",
        &[&example("four_link.toml")],
    )));
    let (a, m) = lumped_chain::lumped_chain_a_and_m(&[0.3, -0.2, 0.5], 2.0);
    for r in 0..3 {
        for c in 0..3 {
            let x = v["local_connection"][r][c].as_f64().expect("A");
            assert!((x - a[(r, c)]).abs() < 1e-12, "A[{r}][{c}]");
            let y = v["metric"][r][c].as_f64().expect("M");
            assert!((y - m[(r, c)]).abs() < 1e-12, "M[{r}][{c}]");
        }
    }
    let c = json(&geoswim(&args_with(
        "ccf --system {} --at=0.3,-0.2,0.5 --json",
        &[&example("four_link.toml")],
    )));
    let pairs = c["ccf_pairs"].as_array().expect("pairs");
    assert_eq!(pairs.len(), 3);
    for (k, p) in [[1, 2], [1, 3], [2, 3]].iter().enumerate() {
        assert_eq!(pairs[k]["pair"], serde_json::json!(p));
        assert_eq!(pairs[k]["ccf"], c["ccf"][k]);
        assert_eq!(pairs[k]["ccf"], v["ccf_pairs"][k]["ccf"]);
    }
    // in optimal coordinates: every pair too (tests/it/optimal_nd.rs checks the values)
    let o = json(&geoswim(&args_with(
        "ccf --system {} --at=0.3,-0.2,0.5 --coords optimal --coords-nodes 9 \
         --json",
        &[&example("four_link.toml")],
    )));
    assert_eq!(o["coords"], "optimal");
    assert_eq!(o["ccf_pairs"].as_array().expect("pairs").len(), 3);
    assert_eq!(o["optimal_coords"]["nodes"], 9);
    assert_eq!(o["optimal_coords"]["capped"], false);
}

/// The m-D optimal coordinates have at most 32,768 nodes: asked for 33 per axis in 3-D (35,937
/// nodes) they get 32 (32³ = 32,768), and the JSON says so (`capped`, `nodes_requested`).
#[test]
fn the_coordinates_node_budget_says_when_it_applied() {
    let o = json(&geoswim(&args_with(
        "ccf --system {} --at=0.3,-0.2,0.5 --coords optimal --coords-nodes 33 --json",
        &[&example("four_link.toml")],
    )));
    let c = &o["optimal_coords"];
    assert_eq!(c["nodes"], 32, "{c}");
    assert_eq!(c["nodes_requested"], 33, "{c}");
    assert_eq!(c["capped"], true, "{c}");
}

/// `connection --grid N` for m = 3: the N³ grid (NPZ arrays of the documented shapes, CSV, JSON)
/// and the CCF slice figures per pair; its values are the point evaluation's.
#[test]
fn connection_grid_of_three_shape_variables() {
    let dir = temp_dir("grid");
    let d = dir.to_string_lossy().into_owned();
    let v = json(&geoswim(&args_with(
        "connection --system {} --grid 5 --range=-1,1 --plots png --json --out {}",
        &[&example("four_link.toml"), &d],
    )));
    assert_eq!(v["shape_variables"], 3);
    assert_eq!(v["grid"]["points"], 125);
    assert_eq!(v["arrays"]["A"], serde_json::json!([5, 5, 5, 3, 3]));
    assert_eq!(v["arrays"]["ccf"], serde_json::json!([5, 5, 5, 3, 3]));
    assert_eq!(v["ccf_pairs"], serde_json::json!([[1, 2], [1, 3], [2, 3]]));
    for f in [
        "connection.npz",
        "connection.csv",
        "connection.json",
        "system.toml",
        "ccf_x_12.png",
        "ccf_theta_23.png",
    ] {
        assert!(dir.join(f).is_file(), "{f}");
    }
    // a row of the CSV against `connection --at` at its point (C order: point 1·25 + 3·5 + 2)
    let csv = std::fs::read_to_string(dir.join("connection.csv")).expect("csv");
    let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    assert_eq!(header.len(), 3 + 9 + 9 + 9);
    assert_eq!(header[3], "A_x1");
    assert_eq!(header[21], "ccf_x_12");
    let row: Vec<f64> = csv
        .lines()
        .nth(1 + 25 + 3 * 5 + 2)
        .expect("row")
        .split(',')
        .map(|x| x.parse().expect("number"))
        .collect();
    assert_eq!(&row[..3], &[-0.5, 0.5, 0.0]);
    let p = json(&geoswim(&args_with(
        "connection --system {} --at=-0.5,0.5,0 --json",
        &[&example("four_link.toml")],
    )));
    for r in 0..3 {
        for c in 0..3 {
            assert_eq!(
                row[3 + 3 * r + c],
                p["local_connection"][r][c].as_f64().expect("A")
            );
        }
    }
    for k in 0..3 {
        for r in 0..3 {
            assert_eq!(row[21 + 3 * k + r], p["ccf"][k][r].as_f64().expect("ccf"));
        }
    }
}

/// The other commands for m = 3: `animate` works (the backbone and its trace need no shape
/// plane; `coords` too, tests/it/optimal_nd.rs); `shape-space` refuses with an error naming the
/// dimension.
#[test]
fn other_commands_work_or_name_the_dimension() {
    let dir = temp_dir("others");
    std::fs::create_dir_all(&dir).expect("dir");
    let gif = dir.join("swim.gif").to_string_lossy().into_owned();
    ok(&geoswim(&args_with(
        "animate --system {} --gait {} --frames 6 --size 160,120 --out {}",
        &[
            &example("four_link.toml"),
            &example("four_link_gait.toml"),
            &gif,
        ],
    )));
    assert!(Path::new(&gif).is_file());
    let out = dir.join("c").to_string_lossy().into_owned();
    let args = [
        "shape-space",
        "--system",
        &example("four_link.toml"),
        "--out",
        &out,
    ];
    let o = geoswim(&args);
    assert_eq!(o.status.code(), Some(1), "{args:?}");
    let e = stderr(&o);
    assert!(
        e.contains("2 shape variables") && e.contains('3'),
        "{args:?}: {e}"
    );
}

/// The data path for m = 3: `synth` records the four-link chain (link-angle rig); the
/// empirical connection fits it (empirical_nd.rs has the accuracy), the diagnosis is
/// two-dimensional and refuses it, naming the dimension.
#[test]
fn synth_records_three_shape_variables_and_the_data_path_names_the_dimension() {
    let dir = temp_dir("data");
    std::fs::create_dir_all(&dir).expect("dir");
    let log = dir.join("four.mcap").to_string_lossy().into_owned();
    ok(&geoswim(&args_with(
        "synth --system {} --gait {} --period 5 --periods 1 --out {}",
        &[
            &example("four_link.toml"),
            &example("four_link_gait.toml"),
            &log,
        ],
    )));
    let out = dir.join("emp").to_string_lossy().into_owned();
    // the empirical connection fits m = 3 (the smooth estimator by default, issue 18)
    let o = geoswim(&args_with(
        "empirical --data {} --grid 5 --json --out {}",
        &[&log, &out],
    ));
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("json");
    assert_eq!(
        (v["shape_variables"].as_u64(), v["estimator"].as_str()),
        (Some(3), Some("smooth"))
    );
    let o = geoswim(&args_with(
        "diagnose --system {} --data {} --out {}",
        &[&example("four_link.toml"), &log, &out],
    ));
    // the diagnosis works in 3 shape variables (tests/it/diagnosis_nd.rs at the repository
    // root); one 5 s period is too short for it, and the error says so, not the dimension
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("windows") && e.contains("too few") && !e.contains("2 shape variables"),
        "{e}"
    );
}

/// `connection --grid N --slice I,J --at-fixed aK=V` (issue 18): the N×N slice of the m-D grid.
/// Its rows are the full grid's rows at the same points, bit for bit; its arrays drop the held
/// axis; bad slices name the flag; m = 2 refuses a slice and its grid is unchanged.
#[test]
fn connection_grid_slice_is_the_full_grids_plane() {
    let full = temp_dir("slice-full");
    let cut = temp_dir("slice-cut");
    let (f, c) = (
        full.to_string_lossy().into_owned(),
        cut.to_string_lossy().into_owned(),
    );
    let system = example("four_link.toml");
    // `connection --grid 5` over [−1, 1]³ with the further arguments `more`
    let grid = |more: Vec<&str>| {
        let base = args_with("connection --system {} --grid 5 --range=-1,1", &[&system]);
        geoswim(&[base, more].concat())
    };
    let _ = json(&grid(args_with("--plots none --json --out {}", &[&f])));
    // held a2 = 0.5, the node of index 3 of the full grid's axis (−1, −0.5, 0, 0.5, 1)
    let v = json(&grid(args_with(
        "--slice 1,3 --at-fixed a2=0.5 --plots png --json --out {}",
        &[&c],
    )));
    assert_eq!(v["grid"]["points"], 25);
    assert_eq!(v["arrays"]["A"], serde_json::json!([5, 5, 3, 3]));
    assert_eq!(v["arrays"]["ccf"], serde_json::json!([5, 5, 3, 3]));
    assert_eq!(v["slice"]["pair"], serde_json::json!([1, 3]));
    assert_eq!(v["slice"]["fixed"]["alpha2"], 0.5);
    for fig in ["ccf_x_13.png", "ccf_y_13.png", "ccf_theta_13.png"] {
        assert!(cut.join(fig).is_file(), "{fig}");
    }
    assert!(!cut.join("ccf_x_12.png").exists());
    let rows = |dir: &Path| -> Vec<String> {
        std::fs::read_to_string(dir.join("connection.csv"))
            .expect("csv")
            .lines()
            .map(String::from)
            .collect()
    };
    let (rf, rc) = (rows(&full), rows(&cut));
    assert_eq!(rf[0], rc[0], "the same columns");
    assert_eq!(rc.len(), 1 + 25);
    for p in 0..5 {
        for q in 0..5 {
            // full grid, C order: point p·25 + 3·5 + q
            assert_eq!(
                rc[1 + 5 * p + q],
                rf[1 + 25 * p + 15 + q],
                "slice node ({p}, {q})"
            );
        }
    }
    // the default held value is the middle node
    let v = json(&grid(args_with(
        "--slice 2,3 --plots none --json --out {}",
        &[&c],
    )));
    assert_eq!(v["slice"]["fixed"]["alpha1"], 0.0);
    let rc = rows(&cut);
    for p in 0..5 {
        for q in 0..5 {
            assert_eq!(rc[1 + 5 * p + q], rf[1 + 50 + 5 * p + q], "({p}, {q})");
        }
    }
    // bad slices name the flag
    for (args, says) in [
        (vec!["--slice", "3,1"], "--slice I,J needs 1 ≤ I < J ≤ 3"),
        (vec!["--slice", "1,4"], "--slice I,J needs"),
        (vec!["--slice", "1"], "--slice expects I,J"),
        (
            vec!["--slice", "1,2", "--at-fixed", "a2=0.1"],
            "is an axis of the slice",
        ),
        (
            vec!["--slice", "1,2", "--at-fixed", "a7=0.1"],
            "not a shape variable",
        ),
        (vec!["--slice", "1,2", "--at-fixed", "a3=x"], "not a number"),
    ] {
        let o = grid([&args[..], &["--out", &c]].concat());
        assert!(!o.status.success(), "{args:?}");
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
    // m = 2: a slice is refused; the plane's grid is written as before (no "slice" key)
    let two = temp_dir("slice-two");
    let t = two.to_string_lossy().into_owned();
    let o = geoswim(&args_with(
        "connection --system purcell --grid 5 --slice 1,2 --out {}",
        &[&t],
    ));
    assert!(!o.status.success());
    assert!(
        stderr(&o).contains("3 or more shape variables"),
        "{}",
        stderr(&o)
    );
    let v = json(&geoswim(&args_with(
        "connection --system purcell --grid 5 --plots none --json --out {}",
        &[&t],
    )));
    assert!(v.get("slice").is_none(), "{v}");
}
