//! The CI subset of the withheld-effect benchmark, with the issue's targets asserted on it,
//! and the diagnosis's bad-input errors.

use geoswim_core::SystemSpec;
use geoswim_datadriven::diagnose::{DiagnoseSettings, diagnose};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::trial::{TrialOptions, load_trial, trial_from_markers};
use geoswim_tests::diagnosis_benchmark::{
    Artefact, Scenario, Truth, ci_scenarios, generate, hard_scenarios, run, scorecard,
};

#[test]
fn withheld_effect_benchmark_ci_subset_meets_the_targets() {
    let work = std::env::temp_dir().join(format!("geoswim-diag-ci-{}", std::process::id()));
    let outcomes: Vec<_> = ci_scenarios()
        .iter()
        .map(|s| run(s, &work).unwrap_or_else(|e| panic!("{}: {e}", s.name)))
        .collect();
    let _ = std::fs::remove_dir_all(&work);
    let (card, table) = scorecard(&outcomes);
    eprintln!("{table}\n{card:#}");
    for o in &outcomes {
        assert!(
            o.correct,
            "{}: verdict {} ({})",
            o.scenario.name, o.verdict, o.report["parameters"]
        );
    }
    assert_eq!(card["false_positive_rate_null"].as_f64(), Some(0.0));
    assert!(
        card["accuracy_single_effects_at_1x_floor"]
            .as_f64()
            .unwrap_or(0.0)
            >= 0.9,
        "{card}"
    );
    assert!(
        card["median_parameter_error_at_3x_floor"]
            .as_f64()
            .unwrap_or(1.0)
            <= 0.10,
        "{card}"
    );
    assert!(
        card["median_shrink_over_oracle_shrink"]
            .as_f64()
            .unwrap_or(0.0)
            >= 0.8,
        "{card}"
    );
    assert_eq!(card["decoys_reported_unknown"].as_f64(), Some(1.0));
}

#[test]
fn the_hard_cases_never_name_a_wrong_effect() {
    let work = std::env::temp_dir().join(format!("geoswim-diag-hard-{}", std::process::id()));
    for (s, allowed) in hard_scenarios() {
        let o = run(&s, &work).unwrap_or_else(|e| panic!("{}: {e}", s.name));
        eprintln!("{}: {} ({})", s.name, o.verdict, o.report["why"]);
        assert!(
            allowed.contains(&o.verdict.as_str()),
            "{}: verdict {} not in {allowed:?} ({})",
            s.name,
            o.verdict,
            o.report["parameters"]
        );
    }
    let _ = std::fs::remove_dir_all(&work);
}

fn two_logs(noise_mm: f64) -> (Vec<std::path::PathBuf>, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!(
        "geoswim-diag-bad-{}-{noise_mm}",
        std::process::id()
    ));
    let s = Scenario {
        name: "null".into(),
        truth: Truth::Null,
        noise_mm,
        seed: 3,
        artefact: Artefact::None,
    };
    (
        generate(&s, &dir).unwrap_or_else(|e| panic!("generate: {e}")),
        dir,
    )
}

#[test]
fn mixed_rigs_short_logs_and_mismatched_models_are_clear_errors() {
    let (paths, dir) = two_logs(0.3);
    let options = TrialOptions::default();
    let mut trials: Vec<_> = paths
        .iter()
        .map(|p| load_trial(p, &options).expect("trial"))
        .collect();
    let nominal = SystemSpec::preset("piecewise").expect("preset");
    // Logs of different rigs.
    let mut other = trials[1].clone();
    other.rig = Rig::piecewise_default(2, 0.30);
    let e = diagnose(
        &nominal,
        &[trials[0].clone(), other],
        &DiagnoseSettings::default(),
    )
    .expect_err("rigs")
    .to_string();
    assert!(e.contains("rig differs"), "{e}");
    // A nominal model whose shape space does not match the rig (three segments, two actuators).
    let mut three = nominal.clone();
    three.curvature = geoswim_core::CurvatureSpec::Piecewise {
        segments: Some(3),
        lengths: None,
    };
    let e = diagnose(&three, &trials, &DiagnoseSettings::default())
        .expect_err("shape")
        .to_string();
    assert!(
        e.contains("2 shape variables") && e.contains("has 3"),
        "{e}"
    );
    // A log too short for cross-validation.
    let markers = trials[1].markers.clone().expect("markers");
    let mut short = markers.clone();
    let keep = 40;
    short.stamps_ns.truncate(keep);
    short.frame_numbers.truncate(keep);
    short.positions.truncate(keep * markers.n_markers());
    let t = trial_from_markers(
        std::path::Path::new("short.mcap"),
        &short,
        &trials[1].rig,
        &options,
    )
    .expect("short trial");
    let e = diagnose(&nominal, &[t], &DiagnoseSettings::default())
        .expect_err("short")
        .to_string();
    assert!(e.contains("too short for cross-validation"), "{e}");
    trials.clear();
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every rig (issue 12, item 9): a Purcell swimmer filmed by a link-angle rig (two markers per
/// link) with a drag ratio of 1.6 instead of the nominal 2. The stretch laws do not apply to a
/// chain of rigid links: they are skipped and listed, and the diagnosis names the drag ratio.
#[test]
fn a_link_angle_rig_is_diagnosed_with_the_effects_that_apply() {
    use geoswim_core::{Gait, System};
    use geoswim_datadriven::rig::{Actuator, ShapeModel};
    use geoswim_datadriven::synth::{SynthSettings, synthesize};
    let nominal = SystemSpec::preset("purcell").expect("preset");
    let mut truth = nominal.clone();
    truth.drag_ratio = 1.6;
    let system = System::new(truth).expect("system");
    let third = 1.0 / 3.0;
    let rig = Rig {
        version: "1".into(),
        shape_model: ShapeModel::LinkAngles,
        body_length_m: 0.3,
        actuators: (0..3)
            .map(|i| {
                let s0 = -0.5 + i as f64 * third;
                Actuator {
                    name: format!("l{i}"),
                    markers: vec![format!("l{i}:0"), format!("l{i}:1")],
                    marker_s: vec![s0 + 0.2 * third, s0 + 0.8 * third],
                    extent: None,
                }
            })
            .collect(),
        modes: None,
    };
    let gaits = [
        (Gait::lawnmower([-1.0, -1.0], [1.0, 1.0], 9), 20.0, 1.0),
        (Gait::circle([0.0, 0.0], 0.8), 1.0, 12.0),
        (
            Gait::Ellipse {
                center: [0.1, 0.0],
                axes: [1.0, 0.5],
                tilt: 0.5,
            },
            1.2,
            10.0,
        ),
    ];
    let trials: Vec<_> = gaits
        .iter()
        .enumerate()
        .map(|(i, (gait, period, periods))| {
            let mut s = SynthSettings::new(rig.clone());
            s.period_s = *period;
            s.periods = *periods;
            s.noise_m = 2e-4;
            s.seed = 40 + i as u64;
            let out = synthesize(&system, gait, &s).expect("synth");
            trial_from_markers(
                std::path::Path::new(&format!("purcell-{i}.mcap")),
                &out.markers,
                &rig,
                &TrialOptions::default(),
            )
            .expect("trial")
        })
        .collect();
    let report = diagnose(&nominal, &trials, &DiagnoseSettings::default())
        .expect("a link-angle rig is diagnosed")
        .report
        .to_json();
    let skipped: Vec<&str> = report["evidence"]["skipped_effects"]
        .as_array()
        .expect("skipped list")
        .iter()
        .filter_map(|e| e["effect"].as_str())
        .collect();
    assert!(
        skipped.iter().any(|e| e.contains("elongation")),
        "{skipped:?}"
    );
    assert_eq!(report["effect"], "drag-ratio", "{}", report["why"]);
    let r = report["parameters"]["r"].as_f64().expect("r");
    assert!((r - 1.6).abs() < 0.05, "r = {r}");
}
