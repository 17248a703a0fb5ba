//! Minimum-perturbation coordinates for m ≠ 2 from the command line (issue 18): `simulate`'s
//! `displacement_optimal`, `ccf --coords optimal` and `coords` on the four-link chain of
//! examples/systems/, checked by the small-loop identity in every coordinate plane (a small
//! loop's displacement in optimal coordinates, simulated, against its area × DA_opt from `ccf`),
//! and the slice conventions against the full grid.
use crate::common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::{args_with, example, fails_with, geoswim, json, vec3};
use geoswim_output::npz::read_npz;

fn four_link() -> String {
    example("four_link.toml")
}

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("geoswim-cli-optimal-nd", name, true)
}

fn norm(v: [f64; 3]) -> f64 {
    v.iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// The coordinates every run here shares: 9³ nodes over [−2, 2]³ (cells of 0.5).
const COORDS: [&str; 3] = ["--coords-nodes", "9", "--coords-range=-2,2"];

/// [`geoswim`] with the arguments [`args_with`]`(cmd, values)` and then [`COORDS`].
fn with_coords(cmd: &str, values: &[&str]) -> Output {
    geoswim(&[args_with(cmd, values), COORDS.to_vec()].concat())
}

/// A counter-clockwise circle of radius r about c in the plane (αᵢ, αⱼ), as a gait file.
fn loop_file(dir: &Path, c: [f64; 3], (i, j): (usize, usize), r: f64) -> String {
    let mut cos = [0.0; 3];
    let mut sin = [0.0; 3];
    cos[i] = r;
    sin[j] = r;
    let text = format!(
        "version = 1\n[gait]\ntype = \"fourier\"\nmean = [{}, {}, {}]\ncos = [[{}], [{}], [{}]]\nsin = [[{}], [{}], [{}]]\n",
        c[0], c[1], c[2], cos[0], cos[1], cos[2], sin[0], sin[1], sin[2]
    );
    let path = dir.join(format!("loop_{i}{j}_{r}.toml"));
    std::fs::write(&path, text).expect("gait file");
    path.to_string_lossy().into_owned()
}

#[test]
fn small_loops_move_the_body_by_area_times_da_opt_in_every_plane() {
    let dir = temp_dir("loops");
    let c = [0.25, -0.25, 0.75];
    let at = "--at=0.25,-0.25,0.75";
    let system = four_link();
    let opt = json(&with_coords(
        "ccf --system {} {} --coords optimal --json",
        &[&system, at],
    ));
    let body = json(&geoswim(&args_with(
        "ccf --system {} {} --json",
        &[&system, at],
    )));
    assert_eq!(opt["coords"], "optimal");
    assert_eq!(opt["optimal_coords"]["nodes"], 9);
    for (p, (i, j)) in [(0, 1), (0, 2), (1, 2)].into_iter().enumerate() {
        assert_eq!(
            opt["ccf_pairs"][p]["pair"],
            serde_json::json!([i + 1, j + 1])
        );
        let da_opt = vec3(&opt["ccf"][p]);
        let da_body = vec3(&body["ccf"][p]);
        let mut rel = Vec::new();
        for r in [0.04, 0.02] {
            let gait = loop_file(&dir, c, (i, j), r);
            let s = json(&with_coords(
                "simulate --system {} --gait {} --json",
                &[&system, &gait],
            ));
            let got = vec3(&s["displacement_optimal"]);
            let area = std::f64::consts::PI * r * r;
            let err = [0, 1, 2].map(|k| got[k] - area * da_opt[k]);
            rel.push(norm(err) / (area * norm(da_opt)));
            // the base frame's displacement is area × DA, not area × DA_opt
            let b = vec3(&s["displacement"]);
            let off = [0, 1, 2].map(|k| b[k] - area * da_body[k]);
            assert!(
                norm(off) < 0.05 * area * norm(da_body),
                "body, plane ({i}, {j})"
            );
        }
        let gap = norm([0, 1, 2].map(|k| da_opt[k] - da_body[k])) / norm(da_opt);
        eprintln!(
            "plane ({}, {}): |DA_opt| {:.4e}, |DA_opt − DA|/|DA_opt| {gap:.2}; relative error \
             {:.2e} (R = 0.04), {:.2e} (R = 0.02)",
            i + 1,
            j + 1,
            norm(da_opt),
            rel[0],
            rel[1]
        );
        assert!(
            gap > 10.0 * rel[1],
            "the frames differ in plane ({i}, {j}): {gap}"
        );
        assert!(rel[1] < 0.05 && rel[1] < 0.7 * rel[0], "{rel:?}");
    }
}

#[test]
fn coords_on_the_cube_and_on_a_slice_agree_at_the_nodes() {
    let dir = temp_dir("coords");
    let system = four_link();
    let full = dir.join("full").to_string_lossy().into_owned();
    let v = json(&with_coords(
        "coords --system {} --json --out {}",
        &[&system, &full],
    ));
    assert_eq!(v["shape_variables"], 3);
    assert_eq!(v["nodes"], 9);
    assert_eq!(v["arrays"]["beta"], serde_json::json!([9, 9, 9, 3]));
    // the minimiser can only lower the functional it minimises (β = identity is admissible)
    let ms = &v["mean_square_connection"];
    let f = |w: &str, r: &str| ms[w][r].as_f64().expect("number");
    assert!(f("optimal", "theta") <= f("body", "theta"));
    assert!(f("optimal", "x") + f("optimal", "y") <= f("body", "x") + f("body", "y"));
    eprintln!(
        "mean square A: body {}, optimal {}",
        ms["body"], ms["optimal"]
    );
    for file in [
        "coords.npz",
        "coords.json",
        "beta_theta_12.png",
        "beta_x_23.svg",
    ] {
        assert!(Path::new(&full).join(file).is_file(), "{file}");
    }
    let sliced = dir.join("slice").to_string_lossy().into_owned();
    let s = json(&with_coords(
        "coords --system {} --slice 1,3 --at-fixed a2=0.5 --json --out {}",
        &[&system, &sliced],
    ));
    assert_eq!(s["slice"]["pair"], serde_json::json!([1, 3]));
    assert_eq!(s["arrays"]["beta"], serde_json::json!([9, 9, 3]));
    assert!(Path::new(&sliced).join("beta_y_13.png").is_file());
    // a2 = 0.5 is node 5 of the 9 over [−2, 2]: the slice's β are the cube's, bit for bit
    let a = read_npz(&Path::new(&full).join("coords.npz")).expect("npz");
    let b = read_npz(&Path::new(&sliced).join("coords.npz")).expect("npz");
    let (cube, plane) = (&a["beta"].1, &b["beta"].1);
    for i in 0..9 {
        for k in 0..9 {
            for c in 0..3 {
                assert_eq!(
                    plane[3 * (9 * i + k) + c],
                    cube[3 * (81 * i + 9 * 5 + k) + c]
                );
            }
        }
    }
    // what does not apply says so
    let o = geoswim(&args_with(
        "coords --system purcell --slice 1,2 --out {}",
        &[&sliced],
    ));
    fails_with(&o, 1, &["has 2"]);
}

#[test]
fn the_optimal_grid_and_its_slice_are_the_point_values() {
    let dir = temp_dir("grid");
    let system = four_link();
    let out = dir.join("slice").to_string_lossy().into_owned();
    let v = json(&with_coords(
        "ccf --system {} --coords optimal --grid 5 --range=-1,1 --slice 2,3 \
                               --at-fixed a1=0.3 --plots none --json --out {}",
        &[&system, &out],
    ));
    assert_eq!(v["coords"], "optimal");
    assert_eq!(v["optimal_coords"]["nodes"], 9);
    let csv = std::fs::read_to_string(Path::new(&out).join("connection.csv")).expect("csv");
    // row 1 + 2·5 + 4: α = (0.3, 0, 1)
    let row: Vec<f64> = csv
        .lines()
        .nth(1 + 2 * 5 + 4)
        .expect("row")
        .split(',')
        .map(|x| x.parse().expect("number"))
        .collect();
    assert_eq!(&row[..3], &[0.3, 0.0, 1.0]);
    let p = json(&with_coords(
        "connection --system {} --at=0.3,0,1 --coords optimal --json",
        &[&system],
    ));
    for r in 0..3 {
        for c in 0..3 {
            let a = p["local_connection"][r][c].as_f64().expect("A");
            assert_eq!(row[3 + 3 * r + c], a);
        }
    }
    for k in 0..3 {
        for r in 0..3 {
            assert_eq!(row[21 + 3 * k + r], p["ccf"][k][r].as_f64().expect("ccf"));
        }
    }
}
