//! The diagnosis in one shape variable (issue 18): a two-link chain (one joint, the scallop of
//! Purcell's theorem: its loops go nowhere, but every stroke moves it) filmed by the
//! independent lumped-link recorder of `diagnosis_nd.rs` — not by geoswim's `synth` — and
//! diagnosed against geoswim's nominal model of the same chain (drag ratio 2, written here).
//! A robot whose drag ratio is 3 must be named `drag-ratio` with r within a few percent of 3;
//! a robot that is the nominal model must get the verdict `none`.

use std::path::{Path, PathBuf};

use geoswim_core::SystemSpec;
use geoswim_datadriven::diagnose::{DiagnoseSettings, diagnose};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::trial::{Trial, TrialOptions, trial_from_markers};

use crate::diagnosis_nd::{Fourier, record};

/// The two-link chain: equal links of total length 1, base frame the joint turned by half its
/// angle (as examples/systems/four_link.toml for four links).
const SYSTEM: &str = "version = 1\nname = \"two_link\"\ndrag_ratio = 2.0\nbase_frame = \
                      \"center\"\n[curvature]\ntype = \"links\"\nlengths = [1, 1]\n[grid]\nrange \
                      = [-3.0, 3.0]\n";

/// Two markers per link on stilts, as examples/rigs/four_link.toml.
const RIG: &str = "version = 1\nshape_model = \"link-angles\"\nbody_length_m = 0.4\n\
                   [[actuators]]\nname = \"l1\"\nmarkers = [\"l1:0\", \"l1:1\"]\nmarker_s = \
                   [-0.4, -0.15]\n[[actuators]]\nname = \"l2\"\nmarkers = [\"l2:0\", \"l2:1\"]\n\
                   marker_s = [0.15, 0.4]\n";

/// The system and rig files, written once per test process (the tests run in parallel).
fn files() -> &'static (PathBuf, PathBuf) {
    static FILES: std::sync::OnceLock<(PathBuf, PathBuf)> = std::sync::OnceLock::new();
    FILES.get_or_init(|| {
        let dir = std::env::temp_dir().join(format!("geoswim-diagnosis-1d-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let (system, rig) = (dir.join("two_link.toml"), dir.join("two_link_rig.toml"));
        std::fs::write(&system, SYSTEM).expect("system file");
        std::fs::write(&rig, RIG).expect("rig file");
        (system, rig)
    })
}

fn nominal() -> SystemSpec {
    SystemSpec::from_toml_file(&files().0).expect("system")
}

/// Two strokes: a wide one about the straight shape with a second harmonic (the stroke speeds
/// differ between opening and closing), and a narrower one about a bent shape.
fn gaits() -> [Fourier; 2] {
    [
        (vec![0.0], vec![vec![1.0, 0.0]], vec![vec![0.0, 0.25]]),
        (vec![0.5], vec![vec![0.0, 0.2]], vec![vec![0.7, 0.0]]),
    ]
}

/// Two logs of the lumped two-link chain of drag ratio `r` (0.3 mm marker noise, 100 Hz).
fn trials(r: f64) -> Vec<Trial> {
    let rig = Rig::from_toml_file(&files().1).expect("rig");
    let mut options = TrialOptions::default();
    options.motion.base_frame = nominal().base_frame;
    gaits()
        .iter()
        .enumerate()
        .map(|(i, gait)| {
            let (raw, _) = record(&rig, r, gait, 2.0, 6.0, 100.0, 3e-4, 21 + i as u64);
            let path = format!("lumped_two_link_r{r}_{i}.mcap");
            trial_from_markers(Path::new(&path), &raw, &rig, &options).expect("trial")
        })
        .collect()
}

#[test]
fn a_withheld_drag_ratio_in_one_shape_variable_is_named_and_estimated() {
    let trials = trials(3.0);
    assert_eq!(trials[0].motion.n_shape, 1);
    let d = diagnose(&nominal(), &trials, &DiagnoseSettings::default()).expect("diagnose");
    let report = d.report.to_json();
    eprintln!(
        "verdict {} ({}); parameters {}; gap {}",
        report["effect"], report["why"], report["parameters"], report["gap"]
    );
    assert_eq!(d.report.effect, "drag-ratio", "{}", report["why"]);
    let r = report["parameters"]["r"].as_f64().expect("r");
    assert!((r - 3.0).abs() < 0.05 * 3.0, "r = {r}");
    let ci = report["parameters"]["r_ci95"].as_array().expect("ci");
    let (lo, hi) = (ci[0].as_f64().expect("lo"), ci[1].as_f64().expect("hi"));
    assert!(lo <= 3.0 && 3.0 <= hi, "r_ci95 [{lo}, {hi}]");
    // one joint moves the body little beyond the marker noise (the gap is in y only), but the
    // verdict's held-out predictions close it to the noise floor
    let (before, after) = (d.report.gap.before.gap_ratio, d.report.gap.after.gap_ratio);
    assert!(
        after < before && after < 1.3,
        "gap ratio {before} -> {after}"
    );
    let y = |k: &str| report["gap"][k]["rmse"][1].as_f64().expect("rmse y");
    assert!(
        y("after") < 0.9 * y("before"),
        "y rmse {} -> {}",
        y("before"),
        y("after")
    );
}

#[test]
fn the_nominal_chain_in_one_shape_variable_gets_the_verdict_none() {
    let d = diagnose(&nominal(), &trials(2.0), &DiagnoseSettings::default()).expect("diagnose");
    let report = d.report.to_json();
    eprintln!("verdict {} ({})", report["effect"], report["why"]);
    assert_eq!(d.report.effect, "none", "{}", report["why"]);
}
