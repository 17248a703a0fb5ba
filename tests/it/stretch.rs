//! `--stretch` (issue 16): the stretched figures and the embedding's files, checked against
//! the core embedding they come from.

use std::path::Path;

use clap::Parser;
use geoswim_cli::cli::Cli;
use geoswim_core::{StretchSettings, System, stretch_system};

fn run(args: &[&str]) {
    let mut all = vec!["geoswim"];
    all.extend_from_slice(args);
    let cli = Cli::try_parse_from(&all).unwrap_or_else(|e| panic!("{e}"));
    cli.command
        .run()
        .unwrap_or_else(|e| panic!("{args:?}: {e:#}"));
}

fn is_png(path: &Path) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    assert!(
        bytes.len() > 10_000 && bytes.starts_with(b"\x89PNG\r\n\x1a\n"),
        "{} is not a drawn PNG",
        path.display()
    );
}

#[test]
fn stretch_writes_figures_and_the_embedding_of_the_core() {
    let dir = std::env::temp_dir().join(format!("geoswim-stretch-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let s = |p: &Path| p.display().to_string();
    let conn = dir.join("conn");
    run(&[
        "connection",
        "--system",
        "piecewise",
        "--grid",
        "9",
        "--stretch",
        "--out",
        &s(&conn),
    ]);
    for f in [
        "connection_x_stretched.png",
        "ccf_theta_stretched.png",
        "metric_stretched.png",
    ] {
        is_png(&conn.join(f));
    }
    assert!(conn.join("metric_stretched.svg").exists());
    // stretch.csv holds the core embedding's node positions
    let system = System::preset("piecewise").expect("preset");
    let r = system.default_range();
    let e = stretch_system(
        &system,
        [r[0], r[1]],
        &StretchSettings {
            nodes: 9,
            ..Default::default()
        },
    )
    .expect("embedding");
    let text = std::fs::read_to_string(conn.join("stretch.csv")).expect("stretch.csv");
    let mut lines = text.lines();
    assert_eq!(lines.next(), Some("i,j,alpha1,alpha2,s1,s2"));
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|c| c.parse().expect("number")).collect())
        .collect();
    assert_eq!(rows.len(), 81);
    for row in &rows {
        let (i, j) = (row[0] as usize, row[1] as usize);
        let a = e.node_shape(i, j);
        let p = e.positions[i * 9 + j];
        assert!((row[2] - a[0]).abs() < 1e-12 && (row[3] - a[1]).abs() < 1e-12);
        assert!((row[4] - p[0]).abs() < 1e-12 && (row[5] - p[1]).abs() < 1e-12);
    }
    let summary: serde_json::Value =
        serde_json::from_slice(&std::fs::read(conn.join("connection.json")).expect("json"))
            .expect("JSON");
    let q = &summary["stretch"];
    assert_eq!(q["edge_error_max"].as_f64(), Some(e.quality.edge_error_max));
    assert!(q["anisotropy_max"].as_f64().unwrap_or(9.0) < 1.5, "{q}");
    assert_eq!(summary["arrays"]["stretch"], serde_json::json!([9, 9, 2]));

    // simulate: the gait on the stretched CCF and ellipses
    let sim = dir.join("sim");
    run(&[
        "simulate",
        "--system",
        "piecewise",
        "--gait",
        "circle",
        "--radius",
        "2",
        "--coords-nodes",
        "11",
        "--stretch",
        "--out",
        &s(&sim),
    ]);
    is_png(&sim.join("ccf_optimal_x_stretched.png"));
    is_png(&sim.join("metric_stretched.png"));
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(sim.join("simulation.json")).expect("json"))
            .expect("JSON");
    assert!(
        v["stretch"]["edge_error_median"].as_f64().unwrap_or(1.0) < 0.1,
        "{v}"
    );

    // shape-space: the bodies in the stretched space
    let ss = dir.join("ss");
    run(&[
        "shape-space",
        "--system",
        "purcell",
        "--bodies",
        "5",
        "--stretch",
        "--out",
        &s(&ss),
    ]);
    is_png(&ss.join("shape_space_stretched.png"));
    assert!(ss.join("stretch.csv").exists() && ss.join("stretch.json").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
