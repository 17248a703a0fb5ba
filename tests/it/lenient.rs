//! `--lenient` wherever a recording is read (issue 16): a Motive CSV export whose time column
//! disagrees with frame / rate by more than 0.5 ms in one row is refused by `geoswim empirical`
//! and `geoswim diagnose` with an error naming the line and a hint naming the CLI flag, and is
//! read with `--lenient` (the frame numbers decide) as `geoswim convert --lenient` reads it.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use clap::Parser;
use geoswim_cli::cli::Cli;
use geoswim_datadriven::mcap_log::read_log;
use geoswim_datadriven::rig::Rig;

fn run(args: &[String]) -> anyhow::Result<()> {
    let mut all = vec!["geoswim".to_string()];
    all.extend(args.iter().cloned());
    let cli = Cli::try_parse_from(&all).unwrap_or_else(|e| panic!("{e}"));
    cli.command.run()
}

fn s(p: &Path) -> String {
    p.display().to_string()
}

fn args(a: &[&str]) -> Vec<String> {
    a.iter().map(|x| x.to_string()).collect()
}

/// The rig as a rig TOML file (docs/formats/rig.md).
fn rig_toml(rig: &Rig) -> String {
    let mut t = format!(
        "version = 1\nshape_model = \"{}\"\nbody_length_m = {}\n",
        rig.shape_model.as_str(),
        rig.body_length_m
    );
    for a in &rig.actuators {
        let labels: Vec<String> = a.markers.iter().map(|m| format!("\"{m}\"")).collect();
        let s: Vec<String> = a.marker_s.iter().map(|v| format!("{v:?}")).collect();
        let _ = write!(
            t,
            "\n[[actuators]]\nname = \"{}\"\nmarkers = [{}]\nmarker_s = [{}]\n",
            a.name,
            labels.join(", "),
            s.join(", ")
        );
    }
    t
}

/// The markers of a geoswim log written as Motive 1.23 writes a marker export (Y-up, metres:
/// Motive X, Y, Z = x, z, −y), `frames` rows at most; row `bad_row`'s time is 2 ms late.
fn motive_csv(log: &Path, frames: usize, bad_row: usize) -> (String, Rig) {
    let rec = read_log(log).expect("synth log");
    let m = rec.markers.expect("markers");
    let rig = rec.rig.expect("rig");
    let rate = m.nominal_rate_hz.expect("rate");
    let n = m.n_frames().min(frames);
    let nm = m.labels.len();
    let mut t = format!(
        "Format Version,1.23,Take Name,lenient,Capture Frame Rate,{rate:.6},Export Frame Rate,\
         {rate:.6},Capture Start Frame,0,Total Frames in Take,{n},Total Exported Frames,{n},\
         Rotation Type,Quaternion,Length Units,Meters,Coordinate Space,Global\n\n"
    );
    let row = |head: &str, cell: &dyn Fn(usize, usize) -> String| {
        let mut r = head.to_string();
        for k in 0..nm {
            for c in 0..3 {
                r.push(',');
                r.push_str(&cell(k, c));
            }
        }
        r.push('\n');
        r
    };
    t.push_str(&row(",Type", &|_, _| "Marker".into()));
    t.push_str(&row(",Name", &|k, _| m.labels[k].clone()));
    t.push_str(&row(",ID", &|k, _| (k + 1).to_string()));
    t.push_str(&row(",", &|_, _| "Position".into()));
    t.push_str(&row("Frame,Time (Seconds)", &|_, c| {
        ["X", "Y", "Z"][c].into()
    }));
    for f in 0..n {
        let time = f as f64 / rate + if f == bad_row { 0.002 } else { 0.0 };
        let mut r = format!("{f},{time:.6}");
        for k in 0..nm {
            let p = m.positions[f * nm + k];
            let _ = write!(r, ",{:.6},{:.6},{:.6}", p[0], p[2], -p[1]);
        }
        t.push_str(&r);
        t.push('\n');
    }
    (t, rig)
}

fn synth(dir: &Path, name: &str, extra: &[&str]) -> PathBuf {
    let out = dir.join(name);
    let mut a = args(&["synth", "--system", "piecewise", "--noise-mm", "0.2"]);
    a.extend(args(extra));
    a.extend([String::from("--out"), s(&out)]);
    run(&a).unwrap_or_else(|e| panic!("synth: {e:#}"));
    out
}

fn refused_with_lenient_hint(err: &anyhow::Error, csv: &Path) {
    let text = geoswim_cli::errors::render(err);
    assert!(text.contains(&s(csv)), "names the file: {text}");
    assert!(text.contains("line 18"), "names the line: {text}");
    assert!(text.contains("0.5 ms"), "{text}");
    let hint = text
        .lines()
        .find(|l| l.starts_with("hint:"))
        .unwrap_or_else(|| panic!("a hint: {text}"));
    assert!(hint.contains("--lenient"), "{hint}");
    assert!(
        !text.contains("ImportOptions"),
        "names the Rust API: {text}"
    );
}

#[test]
fn empirical_and_diagnose_take_lenient_for_a_motive_export() {
    let dir = std::env::temp_dir().join(format!("geoswim-lenient-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    let log = synth(
        &dir,
        "lm.mcap",
        &[
            "--gait",
            "lawnmower",
            "--extent",
            "4",
            "--lanes",
            "7",
            "--period",
            "10",
            "--periods",
            "1",
        ],
    );
    // Row 10 of the data (file line 8 + 10 = 18) is 2 ms late.
    let (text, rig) = motive_csv(&log, usize::MAX, 10);
    let csv = dir.join("take.csv");
    std::fs::write(&csv, text).expect("csv");
    let rig_path = dir.join("rig.toml");
    std::fs::write(&rig_path, rig_toml(&rig)).expect("rig");

    // empirical: refused without the flag, fitted with it
    let emp = |extra: &[&str], out: &str| {
        let mut a = args(&["empirical", "--data"]);
        a.extend([s(&csv), "--rig".into(), s(&rig_path)]);
        a.extend(args(&["--grid", "7", "--range", "-3,3", "--method", "knn"]));
        a.extend(args(extra));
        a.extend(["--out".into(), s(&dir.join(out))]);
        run(&a)
    };
    let err = emp(&[], "emp_strict").expect_err("refused without --lenient");
    refused_with_lenient_hint(&err, &csv);
    emp(&["--lenient"], "emp").unwrap_or_else(|e| panic!("empirical --lenient: {e:#}"));
    let summary: serde_json::Value = serde_json::from_slice(
        &std::fs::read(dir.join("emp/empirical.json")).expect("empirical.json"),
    )
    .expect("JSON");
    assert!(summary["supported"].as_u64().unwrap_or(0) > 10, "{summary}");
    // The same fit as from the geoswim log itself (the time glitch is the only difference
    // and --lenient puts that frame back at frame / rate).
    let mut a = args(&["empirical", "--data"]);
    a.push(s(&log));
    a.extend(args(&["--grid", "7", "--range", "-3,3", "--method", "knn"]));
    a.extend(["--out".into(), s(&dir.join("emp_log"))]);
    run(&a).unwrap_or_else(|e| panic!("empirical on the log: {e:#}"));
    let from_log: serde_json::Value = serde_json::from_slice(
        &std::fs::read(dir.join("emp_log/empirical.json")).expect("empirical.json"),
    )
    .expect("JSON");
    assert_eq!(summary["supported"], from_log["supported"]);
    assert_eq!(summary["samples"], from_log["samples"]);

    // diagnose: a short export (too short to diagnose) is refused for its time column
    // without the flag; with it, loading passes and the diagnosis says what it lacks.
    let (short, _) = motive_csv(&log, 60, 10);
    let short_csv = dir.join("short.csv");
    std::fs::write(&short_csv, short).expect("csv");
    let diag = |extra: &[&str]| {
        let mut a = args(&["diagnose", "--system", "piecewise", "--data"]);
        a.extend([s(&short_csv), "--rig".into(), s(&rig_path)]);
        a.extend(args(extra));
        a.extend(["--out".into(), s(&dir.join("diag"))]);
        run(&a)
    };
    let err = diag(&[]).expect_err("refused without --lenient");
    refused_with_lenient_hint(&err, &short_csv);
    let err = diag(&["--lenient"]).expect_err("too short to diagnose");
    let text = geoswim_cli::errors::render(&err);
    assert!(!text.contains("0.5 ms"), "{text}");
    assert!(text.contains("too short"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
