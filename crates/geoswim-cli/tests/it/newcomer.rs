//! A newcomer's first hour (issue 16): negative numbers, typos, wrong file names and the
//! real vendors' layouts, through the `geoswim` binary.
use crate::common;

use std::path::{Path, PathBuf};

use common::{args, args_with, fails_with, geoswim, geoswim_in, json, stderr};

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("geoswim-newcomer", name, true)
}

fn vendor(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../geoswim-datadriven/tests/fixtures/import/vendor")
        .join(name)
        .display()
        .to_string()
}

#[test]
fn numeric_flags_take_a_leading_minus() {
    let spaced = json(&geoswim(&args(
        "connection --system piecewise --at -0.5,0.3 --json",
    )));
    let joined = json(&geoswim(&args(
        "connection --system piecewise --at=-0.5,0.3 --json",
    )));
    assert_eq!(spaced, joined);
    assert_eq!(spaced["shape"], serde_json::json!([-0.5, 0.3]));
    let ccf = json(&geoswim(&args("ccf --system piecewise --at -1,0 --json")));
    assert_eq!(ccf["shape"], serde_json::json!([-1.0, 0.0]));
    let sim = json(&geoswim(&args(
        "simulate --system purcell --gait ellipse --axes 1,0.5 --tilt -30 --center -0.2,0.1 --json",
    )));
    assert!(sim["displacement"][0].is_number());
    // a negative radius reaches the gait's own range check (exit 1), not a usage error
    let o = geoswim(&args("simulate --system purcell --gait circle --radius -1"));
    fails_with(&o, 1, &["radius"]);
    // a negative grid size: a usage error that says what a grid needs
    let o = geoswim(&args("connection --system purcell --grid -5 --out x"));
    fails_with(&o, 2, &["at least 2"]);
    // a flag where a value belongs is still a usage error
    let o = geoswim(&args("connection --system purcell --grid 5 --out --json"));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
}

#[test]
fn connection_without_at_or_grid_names_both() {
    let o = geoswim(&["connection", "--system", "purcell"]);
    fails_with(&o, 2, &["--at", "--grid"]);
}

#[test]
fn gait_typos_and_degrees_in_a_gait_file() {
    let o = geoswim(&args("simulate --system purcell --gait cirlce --radius 1"));
    fails_with(&o, 1, &["did you mean 'circle'"]);
    let dir = temp_dir("tilt");
    let gait = dir.join("tilted.toml");
    std::fs::write(
        &gait,
        "version = 1\n[gait]\ntype = \"ellipse\"\ncenter = [0.0, 0.0]\naxes = [1.0, 0.5]\ntilt = 45\n",
    )
    .expect("write");
    let o = geoswim(&args_with(
        "simulate --system purcell --gait {}",
        &[&gait.display().to_string()],
    ));
    fails_with(&o, 1, &["radians", "0.785398"]);
}

#[test]
fn logs_are_not_written_under_a_csv_name() {
    let dir = temp_dir("csvname");
    let out = dir.join("o.csv");
    let o = geoswim(&args_with(
        "synth --system piecewise --gait circle --radius 1 --out {}",
        &[&out.display().to_string()],
    ));
    fails_with(&o, 1, &["o.mcap"]);
    assert!(!out.exists());
    let o = geoswim(&[
        "convert",
        &vendor("opensim_walk.trc"),
        &out.display().to_string(),
    ]);
    assert_eq!(o.status.code(), Some(1));
    assert!(!out.exists());
}

#[test]
fn man_outside_a_checkout_asks_for_out() {
    let dir = temp_dir("man");
    let o = geoswim_in(&["man"], Some(&dir));
    fails_with(&o, 1, &["--out FILE"]);
    assert!(!dir.join("docs").exists(), "nothing written");
    let o = geoswim_in(&["man", "--out", "cli.md"], Some(&dir));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(dir.join("cli.md").is_file());
}

#[test]
fn purcell_plots_label_joint_angles_in_radians() {
    let dir = temp_dir("purcell");
    let o = geoswim(&args_with(
        "connection --system purcell --grid 5 --out {}",
        &[&dir.display().to_string()],
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(dir.join("metric.svg")).expect("svg");
    assert!(
        svg.contains("α₁ (rad)") && !svg.contains("rad / body length"),
        "purcell axes"
    );
    let dir = temp_dir("piecewise");
    let o = geoswim(&args_with(
        "connection --system piecewise --grid 5 --out {}",
        &[&dir.display().to_string()],
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = std::fs::read_to_string(dir.join("metric.svg")).expect("svg");
    assert!(svg.contains("rad / body length"), "curvature axes");
}

#[test]
fn convert_reads_every_vendor_layout_or_says_why_not() {
    let dir = temp_dir("vendors");
    let run = |name: &str| {
        let out = dir.join(format!("{name}.mcap"));
        geoswim(&args_with(
            "convert {} {} --json",
            &[&vendor(name), &out.display().to_string()],
        ))
    };
    let v = json(&run("motive_fmt1.27_parent_activeid.csv"));
    assert_eq!(
        (v["format"].as_str(), v["markers"].as_u64()),
        (Some("motive-csv"), Some(3))
    );
    let w = v["warnings"].to_string();
    assert!(w.contains("renamed"), "{w}");
    let v = json(&run("motive_noanalog_datastart0.c3d"));
    assert!(v["warnings"].to_string().contains("ANALOG"), "{v}");
    assert_ne!(v["up_axis_source"], "declared");
    let v = json(&run("optotrak_units_per_point_short.c3d"));
    assert_eq!(v["frames"], 3);
    let v = json(&run("bts_yup_walker.c3d"));
    assert_eq!(v["axis_map"], "x,-z,y");
    let v = json(&run("first_frame0_duplicate_labels.c3d"));
    assert!(v["warnings"].to_string().contains("LEFT#2"), "{v}");
    let v = json(&run("opensim_walk.trc"));
    assert_eq!(
        (v["format"].as_str(), v["frames"].as_u64()),
        (Some("trc"), Some(4))
    );
    let v = json(&run("wide_time_xyz.csv"));
    assert_eq!(v["format"], "wide-csv");
    let o = run("no_points.c3d");
    fails_with(&o, 1, &["no 3-D points"]);
    // a damaged MCAP: the error names MCAP
    let bad = dir.join("damaged.mcap");
    std::fs::write(&bad, b"\x89MCAX garbage").expect("write");
    let o = geoswim(&[
        "convert",
        &bad.display().to_string(),
        &dir.join("d.mcap").display().to_string(),
    ]);
    fails_with(&o, 1, &["MCAP"]);
}

#[test]
fn simulate_writes_the_body_velocity_and_it_moves_the_pose() {
    let dir = temp_dir("xi");
    let o = geoswim(&args_with(
        "simulate --system piecewise --gait circle --radius 2 --out {}",
        &[&dir.display().to_string()],
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(dir.join("trajectory.csv")).expect("csv");
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().expect("header").split(',').collect();
    assert_eq!(&header[7..], ["xi_x", "xi_y", "xi_theta"]);
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|c| c.parse().expect("number")).collect())
        .collect();
    assert!(rows.len() > 20);
    // independent check: the pose change over each step [t_k, t_{k+1}] (the samples are the
    // Magnus step points, not uniform) against the trapezoid rule on the world velocity
    // R(θ) ξ (ẋ = cos θ ξ_x − sin θ ξ_y, ẏ = sin θ ξ_x + cos θ ξ_y, θ̇ = ξ_θ). A wrong sign
    // or frame is off by the whole step; the trapezoid's own error is O(h³).
    let world = |r: &[f64]| {
        let (s, c) = r[3].sin_cos();
        [c * r[7] - s * r[8], s * r[7] + c * r[8], r[9]]
    };
    let scale = rows
        .iter()
        .map(|r| r[7].abs().max(r[9].abs()))
        .fold(0.0, f64::max);
    assert!(scale > 0.0);
    for k in 0..rows.len() - 1 {
        let (a, b) = (&rows[k], &rows[k + 1]);
        let h = b[0] - a[0];
        let (fa, fb) = (world(a), world(b));
        for i in 0..3 {
            let moved = b[i + 1] - a[i + 1];
            let trapezoid = h / 2.0 * (fa[i] + fb[i]);
            assert!(
                (moved - trapezoid).abs() < 2e-2 * scale * h,
                "rows {k}..{} component {i}: moved {moved} vs ∫R(θ)ξ {trapezoid}",
                k + 1
            );
        }
    }
}

#[test]
fn shape_space_draws_the_icon_figure_of_any_system() {
    let dir = temp_dir("shapes");
    let o = geoswim(&args_with(
        "shape-space --system serpenoid --bodies 3 --out {}",
        &[&dir.display().to_string()],
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["shape_space.png", "shape_space.svg"] {
        assert!(dir.join(f).metadata().expect(f).len() > 1000, "{f}");
    }
    // 3 × 3 bodies, each its backbone points at its own shape
    let csv = std::fs::read_to_string(dir.join("shape_space.csv")).expect("csv");
    let shapes: std::collections::BTreeSet<String> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').take(2).collect::<Vec<_>>().join(","))
        .collect();
    assert_eq!(shapes.len(), 9);
}
