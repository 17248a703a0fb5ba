//! The `geoswim` binary end to end: JSON contract, files, errors and exit codes.
use crate::common;

use std::path::PathBuf;

use common::{args, args_with, fails_with, geoswim, json, stderr, write_file};

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("geoswim-cli-test", name, false)
}

#[test]
fn connection_json_follows_the_interface_contract() {
    let o = geoswim(&args("connection --system purcell --at 0.5,-0.3 --json"));
    let v = json(&o);
    assert_eq!(v["system"], "purcell");
    assert_eq!(v["coords"], "body");
    assert_eq!(v["convention"], "xi = -A alpha_dot");
    assert_eq!(v["shape"], serde_json::json!([0.5, -0.3]));
    let a = &v["local_connection"];
    let expected = [
        [0.0309951, 0.0258181],
        [0.0499102, 0.0504971],
        [-0.2595984, 0.2683278],
    ];
    for r in 0..3 {
        for c in 0..2 {
            let x = a[r][c].as_f64().expect("number");
            assert!((x - expected[r][c]).abs() < 6e-8, "A[{r}][{c}] = {x}");
            let j = v["body_velocity_jacobian"][r][c].as_f64().expect("number");
            assert_eq!(j, -x);
        }
    }
    let m = &v["metric"];
    assert_eq!(m[0][1], m[1][0]);
    assert_eq!(v["ccf"].as_array().expect("array").len(), 3);
    assert_eq!(v["kink"], false, "purcell has no kink planes");
}

/// docs/physics.md §8.1: on a kink plane of `absolute` elongation the JSON says so, and A is
/// the symmetric mean of the one-sided limits (A_x1 = A_x2 = 0 at α = 0 by symmetry).
#[test]
fn connection_json_flags_shapes_on_a_kink_plane() {
    let at = |shape: &str| -> serde_json::Value {
        let o = geoswim(&args_with(
            "connection --system piecewise --elongation absolute:0.2 {} --json",
            &[&format!("--at={shape}")],
        ));
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_slice(&o.stdout).expect("JSON")
    };
    let origin = at("0,0");
    assert_eq!(origin["kink"], true);
    for c in 0..2 {
        let x = origin["local_connection"][0][c].as_f64().expect("number");
        assert!(x.abs() < 1e-15, "A_x{} = {x}", c + 1);
    }
    assert_eq!(at("0,0.7")["kink"], true);
    assert_eq!(at("-0.3,0")["kink"], true);
    assert_eq!(at("0.5,0.7")["kink"], false);
    // quadratic elongation is smooth: no kink planes
    let o = geoswim(&args(
        "connection --system piecewise --elongation quadratic:0.2 --at 0,0 --json",
    ));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON");
    assert_eq!(v["kink"], false);
}

#[test]
fn overrides_change_the_system() {
    let base = geoswim(&args("connection --system piecewise --at 1,0.5 --json"));
    let soft = geoswim(&args(
        "connection --system piecewise --at 1,0.5 --json --elongation quadratic:0.05 --drag-ratio 1.8 --base-frame com-mean --length 2",
    ));
    assert!(
        base.status.success() && soft.status.success(),
        "{}",
        stderr(&soft)
    );
    let b: serde_json::Value = serde_json::from_slice(&base.stdout).expect("json");
    let s: serde_json::Value = serde_json::from_slice(&soft.stdout).expect("json");
    assert_eq!(s["base_frame"], "com-mean");
    let lb = b["total_length"].as_f64().expect("number");
    let ls = s["total_length"].as_f64().expect("number");
    assert!((lb - 1.0).abs() < 1e-14);
    assert!(
        (ls - 2.0 * (0.5 * (1.0 + 0.05) + 0.5 * (1.0 + 0.05 * 0.25))).abs() < 1e-13,
        "{ls}"
    );
}

#[test]
fn grid_writes_npz_csv_plots_and_the_effective_system() {
    let dir = temp_dir("grid");
    let out = dir.to_string_lossy().to_string();
    let o = geoswim(&args_with(
        "connection --system serpenoid --grid 9 --out {} --json",
        &[&out],
    ));
    let summary = json(&o);
    assert_eq!(summary["arrays"]["A"], serde_json::json!([9, 9, 3, 2]));
    for f in summary["files"].as_array().expect("files") {
        let p = dir.join(f.as_str().expect("name"));
        let len = std::fs::metadata(&p).expect("file exists").len();
        assert!(len > 100, "{} is too small", p.display());
    }
    let csv = std::fs::read_to_string(dir.join("connection.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 82);
    assert!(csv.starts_with("alpha1,alpha2,A_x1"));
    // the effective system file reads back as a system
    let toml = dir.join("system.toml").to_string_lossy().to_string();
    let again = geoswim(&args_with(
        "connection --system {} --at 1,0.5 --json",
        &[&toml],
    ));
    assert!(again.status.success(), "{}", stderr(&again));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_input_gives_a_clear_error_and_a_failing_exit_code() {
    let cases: Vec<(Vec<&str>, &str)> = vec![
        (
            vec!["connection", "--system", "purcel", "--at", "0,0", "--json"],
            "unknown system preset 'purcel'",
        ),
        (
            vec![
                "connection",
                "--system",
                "purcell",
                "--at",
                "nan,0",
                "--json",
            ],
            "not finite",
        ),
        (
            vec!["connection", "--system", "purcell", "--at", "1,x", "--json"],
            "'x' is not a number",
        ),
        (
            vec![
                "connection",
                "--system",
                "purcell",
                "--at",
                "1,2,3",
                "--json",
            ],
            "3 coordinates",
        ),
        (
            vec![
                "connection",
                "--system",
                "piecewise",
                "--drag-ratio",
                "0",
                "--at",
                "0,0",
            ],
            "singular",
        ),
        (
            vec![
                "connection",
                "--system",
                "piecewise",
                "--elongation",
                "cubic:1",
                "--at",
                "0,0",
            ],
            "cubic:1",
        ),
        (
            vec!["connection", "--system", "missing.toml", "--at", "0,0"],
            "missing.toml",
        ),
        (
            vec!["connection", "--system", "purcell", "--grid", "5"],
            "--out",
        ),
    ];
    for (args, needle) in cases {
        let o = geoswim(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", stderr(&o));
        let e = stderr(&o);
        assert!(e.contains(needle), "{args:?}: expected '{needle}' in:\n{e}");
        assert!(
            !e.contains("panicked") && !e.contains("stack backtrace"),
            "{e}"
        );
        assert!(o.stdout.is_empty(), "nothing on stdout for a failure");
    }
    // a typo in a system file names the key and the file
    let dir = temp_dir("typo");
    let f = write_file(
        &dir,
        "snake.toml",
        "version = 1\ndrag_raito = 2\n[curvature]\ntype = \"piecewise\"\n",
    );
    let o = geoswim(&args_with(
        "connection --system {} --at 0,0",
        &[&f.to_string_lossy()],
    ));
    fails_with(&o, 1, &["drag_raito", "snake.toml"]);
    // usage errors are exit code 2
    assert_eq!(
        geoswim(&["connection", "--at", "0,0"]).status.code(),
        Some(2)
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn demo_writes_every_preset_and_an_index() {
    let dir = temp_dir("demo");
    let out = dir.to_string_lossy().to_string();
    let o = geoswim(&args_with("demo --out {} --grid 7 --quick", &[&out]));
    assert!(o.status.success(), "{}", stderr(&o));
    let index = std::fs::read_to_string(dir.join("index.html")).expect("index");
    for p in ["purcell", "serpenoid", "piecewise"] {
        for kind in ["connection", "ccf"] {
            for row in ["x", "y", "theta"] {
                let rel = format!("{p}/{kind}_{row}.png");
                assert!(index.contains(&rel), "index links {rel}");
                let bytes = std::fs::read(dir.join(&rel)).expect("png exists");
                assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn simulate_json_follows_the_interface_contract() {
    let o = geoswim(&args(
        "simulate --system purcell --gait circle --radius 1 --json",
    ));
    let v = json(&o);
    for key in [
        "displacement",
        "displacement_optimal",
        "bvi",
        "bvi_optimal",
        "cbvi",
    ] {
        assert_eq!(v[key].as_array().map(Vec::len), Some(3), "{key}");
    }
    let d: Vec<f64> = v["displacement"]
        .as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("f"))
        .collect();
    let dopt: Vec<f64> = v["displacement_optimal"]
        .as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("f"))
        .collect();
    // The radius-1 Purcell circle, with signs: x = −0.0494990, y = +0.0134004, θ = 0 per
    // cycle, from the lumped-link model + RK4 (crates/geoswim-core/tests/it/headline.rs,
    // docs/references.md); |g| = 0.051281 is the reference program's (docs/physics.md §4).
    assert!((d[0] + 0.049_499_0).abs() < 2e-7, "x {d:?}");
    assert!((d[1] - 0.013_400_4).abs() < 2e-7, "y {d:?}");
    assert!(d[2].abs() < 1e-12, "θ {d:?}");
    assert!(
        ((d[0] * d[0] + d[1] * d[1]).sqrt() - 0.051281).abs() < 2e-6,
        "{d:?}"
    );
    assert!((v["cost"].as_f64().expect("cost") - 0.512_235_4).abs() < 2e-7);
    let cost = v["cost"].as_f64().expect("cost");
    let ex = v["efficiency"]["x"].as_f64().expect("efficiency");
    assert!((ex - dopt[0] / cost).abs() < 1e-15);
    assert_eq!(v["integration"]["converged"], true);
    // ellipse and gait-file forms
    let dir = temp_dir("gaitfile");
    let f = write_file(
        &dir,
        "gait.toml",
        "version = 1\n[gait]\ntype = \"circle\"\ncenter = [0.0, 0.0]\nradius = 1.0\n",
    );
    let o2 = geoswim(&args_with(
        "simulate --system purcell --gait {} --json",
        &[&f.to_string_lossy()],
    ));
    let v2 = json(&o2);
    assert_eq!(v2["displacement"], v["displacement"]);
    let e = geoswim(&args(
        "simulate --system purcell --gait ellipse --axes 1,0.5 --tilt 45 --json",
    ));
    assert!(e.status.success(), "{}", stderr(&e));
    let bad = geoswim(&args(
        "simulate --system purcell --gait circle --radius 9 --json",
    ));
    fails_with(&bad, 1, &["outside the domain"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn optimal_coordinates_from_the_command_line() {
    let o = geoswim(&args(
        "connection --system purcell --at 0.5,-0.3 --coords optimal --json",
    ));
    let v = json(&o);
    assert_eq!(v["coords"], "optimal");
    // the rotational CCF does not depend on the frame
    let body = geoswim(&args("ccf --system purcell --at 0.5,-0.3 --json"));
    let b: serde_json::Value = serde_json::from_slice(&body.stdout).expect("json");
    let (t_opt, t_body) = (
        v["ccf"][2].as_f64().expect("f"),
        b["ccf"][2].as_f64().expect("f"),
    );
    assert!(
        (t_opt - t_body).abs() < 1e-6 * t_body.abs().max(1e-3),
        "{t_opt} vs {t_body}"
    );
    assert!(
        b.get("local_connection").is_none(),
        "ccf prints only the CCF"
    );
    let dir = temp_dir("coords");
    let out = dir.to_string_lossy().to_string();
    let c = geoswim(&args_with(
        "coords --system piecewise --coords-nodes 15 --out {} --json",
        &[&out],
    ));
    let s = json(&c);
    for row in ["x", "y", "theta"] {
        let (b, o) = (
            s["mean_square_connection"]["body"][row]
                .as_f64()
                .expect("f"),
            s["mean_square_connection"]["optimal"][row]
                .as_f64()
                .expect("f"),
        );
        assert!(o < b, "row {row}: optimal {o} ≥ body {b}");
    }
    assert!(dir.join("coords.npz").is_file() && dir.join("beta_theta.png").is_file());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn optimize_finds_a_converged_gait_that_beats_circles() {
    let dir = temp_dir("optimize");
    let out = dir.to_string_lossy().to_string();
    let o = geoswim(&args_with(
        "optimize --system purcell --objective efficiency --direction x --json \
         --out {}",
        &[&out],
    ));
    let v = json(&o);
    assert_eq!(v["convergence"]["status"], "converged");
    let best = v["efficiency"]["x"].as_f64().expect("f").abs();
    for r in ["0.75", "1.25", "1.75"] {
        let c = geoswim(&args_with(
            "simulate --system purcell --gait circle --radius {} --json",
            &[r],
        ));
        let cv: serde_json::Value = serde_json::from_slice(&c.stdout).expect("json");
        let e = cv["efficiency"]["x"].as_f64().expect("f").abs();
        assert!(best > e, "optimum {best} vs circle r={r} {e}");
    }
    // the written gait file simulates to the same efficiency
    let gait = dir.join("gait.toml").to_string_lossy().to_string();
    let s = geoswim(&args_with(
        "simulate --system purcell --gait {} --json",
        &[&gait],
    ));
    let sv: serde_json::Value = serde_json::from_slice(&s.stdout).expect("json");
    assert!((sv["efficiency"]["x"].as_f64().expect("f").abs() - best).abs() < 1e-6);
    let bad = geoswim(&args("optimize --system purcell --objective speed --json"));
    fails_with(&bad, 1, &["objective"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn optimize_unconstrained_displacement_beats_the_efficient_gait_and_draws_both() {
    let dir = temp_dir("optimize-unconstrained");
    let eff = dir.join("eff");
    let free = dir.join("free");
    let (eff_s, free_s) = (
        eff.to_string_lossy().to_string(),
        free.to_string_lossy().to_string(),
    );
    let o = geoswim(&args_with(
        "optimize --system purcell --order 2 --json --out {}",
        &[&eff_s],
    ));
    let ev = json(&o);
    assert_eq!(ev["unconstrained"], false);
    assert!(ev["cost_budget"].is_null());
    let compare = format!("maximum efficiency={}", eff.join("gait.toml").display());
    let o = geoswim(&args_with(
        "optimize --system purcell --order 2 --objective displacement \
         --unconstrained --json --out {} --compare {}",
        &[&free_s, &compare],
    ));
    let fv = json(&o);
    assert_eq!(fv["objective"], "displacement");
    assert_eq!(fv["unconstrained"], true);
    assert!(fv["cost_budget"].is_null());
    assert_eq!(fv["convergence"]["status"], "converged");
    let dx = |v: &serde_json::Value| v["displacement_optimal"][0].as_f64().expect("f");
    let cost = |v: &serde_json::Value| v["cost"].as_f64().expect("f");
    // same sense; farther but dearer, and less efficient (thesis fig. 2.4)
    assert!(dx(&fv) * dx(&ev) > 0.0);
    assert!(
        dx(&fv).abs() > 1.1 * dx(&ev).abs(),
        "{} vs {}",
        dx(&fv),
        dx(&ev)
    );
    assert!(cost(&fv) > cost(&ev));
    assert!(dx(&fv).abs() / cost(&fv) < dx(&ev).abs() / cost(&ev));
    for f in ["ccf.png", "ccf.svg", "gait.toml", "optimize.json"] {
        assert!(free.join(f).is_file(), "missing {f}");
    }
    let svg = std::fs::read_to_string(free.join("ccf.svg")).expect("svg");
    assert!(svg.contains("maximum efficiency") && svg.contains("no cost constraint"));
    // the budget flags belong to the displacement objective
    let bad = geoswim(&args("optimize --system purcell --unconstrained"));
    fails_with(&bad, 1, &["--objective displacement"]);
    let bad = geoswim(&args(
        "optimize --system purcell --objective displacement --unconstrained --cost-budget 1",
    ));
    assert_ne!(bad.status.code(), Some(0));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A fresh directory for a sweep test with `sweep.toml` holding `toml`: (dir, config, out).
fn sweep_setup(name: &str, toml: &str) -> (PathBuf, PathBuf, PathBuf) {
    let dir = temp_dir(name);
    let config = write_file(&dir, "sweep.toml", toml);
    let out = dir.join("out");
    (dir, config, out)
}

fn text(p: &std::path::Path) -> String {
    p.to_string_lossy().to_string()
}

#[test]
fn sweep_writes_the_table_and_figures() {
    let (dir, config, out) = sweep_setup(
        "sweep",
        "version = 1\nsystems = [\"piecewise\"]\nelongations = [\"absolute\"]\ncoords_nodes = 15\n",
    );
    let (config_s, out_s) = (text(&config), text(&out));
    let o = geoswim(&args_with(
        "sweep --config {} --steps 2 --out {} --json",
        &[&config_s, &out_s],
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    for f in [
        "sweep.csv",
        "sweep.json",
        "efficiency_vs_b.png",
        "efficiency_vs_b.svg",
        "displacement_vs_cost.png",
        "displacement_vs_cost.svg",
    ] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    let text = std::fs::read_to_string(out.join("sweep.json")).expect("sweep.json");
    let v: serde_json::Value = serde_json::from_str(&text).expect("json");
    let rows = v["rows"].as_array().expect("rows");
    assert_eq!(rows.len(), 2);
    assert_eq!(rows[0]["b"].as_f64(), Some(0.0));
    assert!(rows[1]["b"].as_f64().expect("b") > 0.0);
    for r in rows {
        assert_eq!(r["system"], "piecewise");
        assert_eq!(r["elongation"], "absolute");
        assert!(
            r["extensible"]["efficiency"]
                .as_f64()
                .expect("f")
                .is_finite()
        );
        assert!(r["twin"]["length_rms"].as_f64().expect("f") >= 1.0 - 1e-12);
        assert!(r["extensible"]["status"].is_string());
    }
    assert_eq!(v["config"]["steps"], 2);
    let stdout: serde_json::Value = serde_json::from_slice(&o.stdout).expect("stdout json");
    assert_eq!(stdout["rows"].as_array().map(Vec::len), Some(2));
    let csv = std::fs::read_to_string(out.join("sweep.csv")).expect("csv");
    assert_eq!(csv.lines().count(), 3);
    // the default window is the preset's, recorded per row
    assert_eq!(v["config"]["window"], "preset");
    for r in rows {
        assert_eq!(r["window"], serde_json::json!([-5.0, 5.0]));
    }
    let header: Vec<&str> = csv.lines().next().expect("header").split(',').collect();
    assert_eq!(header[..3], ["system", "elongation", "b"]);
    assert_eq!(header[header.len() - 2..], ["window_lo", "window_hi"]);
    std::fs::write(&config, "version = 1\nsytems = [\"piecewise\"]\n").expect("bad file");
    let bad = geoswim(&args_with(
        "sweep --config {} --out {}",
        &[&config_s, &out_s],
    ));
    fails_with(&bad, 1, &["sytems"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn sweep_window_flag_sets_and_records_the_window() {
    let (dir, config, out) = sweep_setup(
        "sweep_window",
        "version = 1\nsystems = [\"piecewise\"]\nelongations = [\"quadratic\"]\ncoords_nodes = 11\nwindow = [-7, 7]\n",
    );
    let (config_s, out_s) = (text(&config), text(&out));
    let windows = |args: &[&str]| -> Vec<(f64, f64)> {
        let mut all = vec![
            "sweep", "--config", &config_s, "--steps", "2", "--out", &out_s,
        ];
        all.extend_from_slice(args);
        let o = geoswim(&all);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        let csv = std::fs::read_to_string(out.join("sweep.csv")).expect("csv");
        let mut lines = csv.lines();
        let header: Vec<&str> = lines.next().expect("header").split(',').collect();
        let col = |name: &str| header.iter().position(|h| *h == name).expect(name);
        let (lo, hi) = (col("window_lo"), col("window_hi"));
        lines
            .map(|l| {
                let f: Vec<&str> = l.split(',').collect();
                (f[lo].parse().expect("lo"), f[hi].parse().expect("hi"))
            })
            .collect()
    };
    // the file's window, then the flag over it: thesis ±⌈30b + 12⌉ at b = 0 and 0.101
    assert_eq!(windows(&[]), vec![(-7.0, 7.0); 2]);
    assert_eq!(
        windows(&["--window", "thesis"]),
        vec![(-12.0, 12.0), (-16.0, 16.0)]
    );
    assert_eq!(windows(&["--window", "-6,6.5"]), vec![(-6.0, 6.5); 2]);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("sweep.json")).expect("json"))
            .expect("json");
    assert_eq!(json["config"]["window"], serde_json::json!([-6.0, 6.5]));
    for bad in ["5,5", "sysplotter"] {
        let o = geoswim(&args_with("sweep --window {} --out {}", &[bad, &out_s]));
        assert_eq!(o.status.code(), Some(1), "{bad}");
        assert!(stderr(&o).contains("window"), "{bad}: {}", stderr(&o));
    }
    std::fs::write(&config, "version = 1\nwindow = [4, -4]\n").expect("bad file");
    let o = geoswim(&args_with(
        "sweep --config {} --out {}",
        &[&config_s, &out_s],
    ));
    fails_with(&o, 1, &["window"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Decodes a PNG file and returns its size and the number of distinct colours
/// among its pixels (capped at 64).
fn png_colours(path: &std::path::Path) -> (u32, u32, usize) {
    let file = std::fs::File::open(path).expect("png file");
    let mut reader = png::Decoder::new(std::io::BufReader::new(file))
        .read_info()
        .expect("png header");
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).expect("png data");
    let bytes = &buf[..info.buffer_size()];
    let px = info.color_type.samples()
        * if info.bit_depth == png::BitDepth::Sixteen {
            2
        } else {
            1
        };
    let mut colours: Vec<&[u8]> = Vec::new();
    for p in bytes.chunks(px) {
        if !colours.contains(&p) {
            colours.push(p);
            if colours.len() >= 64 {
                break;
            }
        }
    }
    (info.width, info.height, colours.len())
}

#[test]
fn sweep_draws_the_thesis_figures() {
    let (dir, config, out) = sweep_setup(
        "sweep_figures",
        "version = 1\nsystems = [\"piecewise\", \"serpenoid\"]\nelongations = [\"quadratic\"]\ncoords_nodes = 11\n",
    );
    let (config_s, out_s) = (
        config.to_string_lossy().to_string(),
        out.to_string_lossy().to_string(),
    );
    let o = geoswim(&args_with(
        "sweep --config {} --steps 3 --out {}",
        &[&config_s, &out_s],
    ));
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names = vec![
        "displacement_vs_cost".to_string(),
        "efficiency_vs_b".to_string(),
    ];
    for system in ["piecewise", "serpenoid"] {
        names.push(format!("efficiency_vs_b_{system}"));
        // fig. 3.10: first, middle and last b of each chain
        for k in ["00", "01", "02"] {
            names.push(format!("ccf_{system}_quadratic_b{k}"));
        }
    }
    for name in &names {
        let svg = std::fs::read_to_string(out.join(format!("{name}.svg"))).expect("svg");
        assert!(svg.contains("<svg") && svg.contains("</svg>"), "{name}.svg");
        let (w, h, colours) = png_colours(&out.join(format!("{name}.png")));
        assert!(w >= 400 && h >= 400, "{name}.png is {w}×{h}");
        // axes, text, lines or a colour map: far more than a blank canvas
        assert!(colours >= 8, "{name}.png has only {colours} colours");
    }
    let _ = std::fs::remove_dir_all(&dir);
}
