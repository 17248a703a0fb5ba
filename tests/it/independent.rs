//! The diagnosis on logs that geoswim did not generate: the eight development scenarios of
//! `tests/fixtures/independent/` (an independent simulator and marker model; PROVENANCE.md),
//! scored by the rules of their README — the same rules as its `score.py`:
//! null → `none`; decoy → `unknown`; a single effect → the right effect (and elongation kind),
//! its parameter within 25 % of the truth measured on the deviation from the nominal model, and
//! `gap.shrink` ≥ the oracle band's lower bound. On top of the rules: the parameter error within
//! the issue's 10 % target and the 95 % intervals covering the truth in ≥ 90 % of the
//! single-effect scenarios (here: all but at most one of five).
//!
//! **The where-map** (issue 13, item 7: only cells where the empirical and the nominal
//! connection differ by more than their combined uncertainty) on the same logs: on the two
//! recordings of the nominal robot every flagged cell is a false alarm, and a 2-se test claims
//! at most ~5 % of the cells where the errors are calibrated (asserted: ≤ 10 %); with a single
//! effect the map flags cells, and at the flagged cells it reports the true gap
//! ‖A_true,r − A_nominal,r‖ (A_true: the nominal model with the truth's effect) within 3 se.

use std::path::{Path, PathBuf};

use geoswim_core::{Elongation, System, SystemSpec};
use geoswim_datadriven::diagnose::report::WhereMap;
use geoswim_datadriven::diagnose::{DiagnoseSettings, diagnose};
use geoswim_datadriven::trial::{TrialOptions, load_trial};
use serde_json::Value;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/independent")
}

/// The nominal model of `nominal.txt`: exactly `--system piecewise --drag-ratio R`.
fn nominal_of(dir: &Path) -> SystemSpec {
    let text = std::fs::read_to_string(dir.join("nominal.txt")).expect("nominal.txt");
    let words: Vec<&str> = text.split_whitespace().collect();
    assert_eq!(
        words.len(),
        4,
        "{}: unexpected nominal flags {text:?}",
        dir.display()
    );
    assert_eq!(
        &words[..3],
        &["--system", "piecewise", "--drag-ratio"],
        "{text:?}"
    );
    let mut spec = SystemSpec::preset("piecewise").expect("preset");
    spec.drag_ratio = words[3].parse().expect("drag ratio");
    spec
}

struct Outcome {
    id: String,
    label: String,
    ok: bool,
    why: String,
    param_error: Option<f64>,
    covered: Option<bool>,
    /// The where-map: (significant cells, identifiable cells).
    flagged: (usize, usize),
    /// At the flagged cells (top ten): (cells whose gap is within 3 se of the true gap, cells).
    gap_agrees: Option<(usize, usize)>,
}

/// The nominal model with the effect of the truth file (None for null and the decoy).
fn truth_model(spec: &SystemSpec, truth: &Value) -> Option<SystemSpec> {
    let p = &truth["expected"]["parameters"];
    let mut t = spec.clone();
    match truth["expected"]["effect"].as_str()? {
        "elongation" => {
            let b = p["b"].as_f64()?;
            t.elongation = match p["kind"].as_str()? {
                "quadratic" => Elongation::Quadratic { b },
                "absolute" => Elongation::Absolute { b },
                _ => return None,
            };
        }
        "drag-ratio" => t.drag_ratio = p["r"].as_f64()?,
        "head-drag" => t.head_drag = p["c_head"].as_f64()?,
        _ => return None,
    }
    Some(t)
}

/// The where-map's gap at its flagged cells against the true gap (see the module docs).
fn gap_agreement(spec: &SystemSpec, truth: &SystemSpec, w: &WhereMap) -> (usize, usize) {
    let nominal = System::new(spec.clone()).expect("nominal");
    let truth = System::new(truth.clone()).expect("truth model");
    let row = ["x", "y", "theta"]
        .iter()
        .position(|c| *c == w.component)
        .expect("component");
    let agree = w
        .shape_cells_detail
        .iter()
        .filter(|c| {
            let an = nominal.connection(&c.alpha).expect("A nominal");
            let at = truth.connection(&c.alpha).expect("A truth");
            let g = ((at[(row, 0)] - an[(row, 0)]).powi(2) + (at[(row, 1)] - an[(row, 1)]).powi(2))
                .sqrt();
            (c.gap - g).abs() <= 3.0 * c.stderr
        })
        .count();
    (agree, w.shape_cells_detail.len())
}

fn judge(id: &str) -> Outcome {
    let dir = root().join("data").join(id);
    let truth: Value = serde_json::from_str(
        &std::fs::read_to_string(root().join("truth").join(format!("{id}.json"))).expect("truth"),
    )
    .expect("truth json");
    let spec = nominal_of(&dir);
    let mut options = TrialOptions::default();
    options.motion.base_frame = spec.base_frame;
    let mut logs: Vec<PathBuf> = std::fs::read_dir(&dir)
        .expect("scenario dir")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    logs.sort();
    assert_eq!(logs.len(), 5, "{id}: five logs expected");
    let trials: Vec<_> = logs
        .iter()
        .map(|p| load_trial(p, &options).unwrap_or_else(|e| panic!("{}: {e}", p.display())))
        .collect();
    let d = diagnose(&spec, &trials, &DiagnoseSettings::default())
        .unwrap_or_else(|e| panic!("{id}: {e}"));
    let rep = &d.report.to_json();
    let w = &d.report.where_;
    let flagged = (w.significant_cells, w.identifiable_cells);
    let gap_agrees = truth_model(&spec, &truth).map(|t| gap_agreement(&spec, &t, w));
    let label = truth["label"].as_str().unwrap_or("?").to_string();
    let want = truth["expected"]["effect"]
        .as_str()
        .expect("expected effect");
    let got = rep["effect"].as_str().unwrap_or("?");
    let mut out = Outcome {
        id: id.into(),
        label,
        ok: false,
        why: String::new(),
        param_error: None,
        covered: None,
        flagged,
        gap_agrees,
    };
    if got != want {
        out.why = format!("effect {got:?} != {want:?} ({})", rep["why"]);
        return out;
    }
    if want == "none" || want == "unknown" {
        out.ok = true;
        return out;
    }
    let p = &truth["expected"]["parameters"];
    let params = &rep["parameters"];
    let (name, truth_v, nominal_v) = match want {
        "elongation" => {
            if params["kind"] != p["kind"] {
                out.why = format!("kind {} != {}", params["kind"], p["kind"]);
                return out;
            }
            ("b", p["b"].as_f64().expect("b"), 0.0)
        }
        "drag-ratio" => ("r", p["r"].as_f64().expect("r"), spec.drag_ratio),
        "head-drag" => ("c_head", p["c_head"].as_f64().expect("c_head"), 0.0),
        other => panic!("unexpected effect {other}"),
    };
    let v = params[name].as_f64().expect("parameter");
    let err = ((v - nominal_v) - (truth_v - nominal_v)).abs() / (truth_v - nominal_v).abs();
    out.param_error = Some(err);
    let ci = &params[format!("{name}_ci95")];
    let (lo, hi) = (ci[0].as_f64().expect("ci"), ci[1].as_f64().expect("ci"));
    out.covered = Some(lo <= truth_v && truth_v <= hi);
    let shrink = rep["gap"]["shrink"].as_f64().expect("shrink");
    let shrink_lo = truth["oracle"]["shrink_band"]["lo"]["combined"]
        .as_f64()
        .expect("band");
    if err > 0.25 {
        out.why = format!("{name} = {v} against {truth_v}: {:.0} % off", 100.0 * err);
    } else if shrink < shrink_lo {
        out.why = format!("shrink {shrink:.3} < band {shrink_lo:.3}");
    } else {
        out.ok = true;
    }
    out
}

#[test]
fn diagnosis_is_right_on_all_eight_independent_development_scenarios() {
    let mut ids: Vec<String> = std::fs::read_dir(root().join("data"))
        .expect("tests/fixtures/independent/data is missing")
        .map(|e| e.expect("entry").file_name().to_string_lossy().into_owned())
        .collect();
    ids.sort();
    assert_eq!(ids.len(), 8, "eight development scenarios expected");
    let outcomes: Vec<Outcome> = ids.iter().map(|id| judge(id)).collect();
    for o in &outcomes {
        eprintln!(
            "{} {:<18} {:<5} err {:>8} covered {:?} where {}/{} gap agrees {:?} {}",
            o.id,
            o.label,
            if o.ok { "ok" } else { "WRONG" },
            o.param_error
                .map_or("-".into(), |e| format!("{:.1} %", 100.0 * e)),
            o.covered,
            o.flagged.0,
            o.flagged.1,
            o.gap_agrees,
            o.why
        );
    }
    let wrong: Vec<String> = outcomes
        .iter()
        .filter(|o| !o.ok)
        .map(|o| format!("{} {}: {}", o.id, o.label, o.why))
        .collect();
    assert!(wrong.is_empty(), "{wrong:#?}");
    for o in &outcomes {
        if let Some(e) = o.param_error {
            assert!(e <= 0.10, "{} {}: parameter error {e}", o.id, o.label);
        }
    }
    let singles: Vec<&Outcome> = outcomes.iter().filter(|o| o.covered.is_some()).collect();
    assert_eq!(singles.len(), 5, "five single-effect scenarios expected");
    let covered = singles.iter().filter(|o| o.covered == Some(true)).count();
    assert!(
        covered >= 4,
        "95 % intervals cover the truth in {covered} of 5"
    );
    for o in &outcomes {
        let (flagged, identifiable) = o.flagged;
        assert!(
            identifiable >= 20,
            "{} {}: {identifiable} identifiable cells",
            o.id,
            o.label
        );
        if o.label.starts_with("null") {
            assert!(
                flagged as f64 <= 0.10 * identifiable as f64,
                "{} {}: the where-map flags {flagged} of {identifiable} cells of the nominal robot",
                o.id,
                o.label
            );
        }
        if let Some((agree, n)) = o.gap_agrees {
            assert!(n > 0, "{} {}: the where-map flags no cell", o.id, o.label);
            assert!(
                agree as f64 >= 0.8 * n as f64,
                "{} {}: the gap agrees with the truth's at {agree} of {n} flagged cells",
                o.id,
                o.label
            );
        }
    }
}
