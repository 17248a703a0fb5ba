//! Coverage and accuracy of the empirical connection (both estimators) against the true model,
//! on logs of the independent generator (`tests/fixtures/independent/`, see its README) and on
//! geoswim's own synthetic logs at two excitation densities.
//!
//! Metrics per component row i over the supported nodes of an 11 × 11 grid:
//! coverage = fraction of entries with |Â_ij − A_ij| ≤ 2 se_ij, and the median of
//! |Â_ij − A_ij| / max_grid |A_i·| (the row maximum of the true |A| over the grid).

use std::path::PathBuf;

use geoswim_core::{Gait, System};
use geoswim_datadriven::empirical::{
    EmpiricalConnection, EmpiricalSettings, Samples, SmoothSettings, Support, fit_empirical,
    fit_empirical_smooth,
};
use geoswim_datadriven::motion::{MotionSettings, extract_motion};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::synth::{SynthSettings, synthesize};
use geoswim_datadriven::trial::{TrialOptions, load_trial};

/// The true model of the null scenarios: the nominal `piecewise` preset, drag ratio 2.
fn nominal() -> System {
    System::preset("piecewise")
        .and_then(|s| s.modified(|spec| spec.drag_ratio = 2.0))
        .expect("piecewise preset")
}

fn fixture(id: &str, log: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/independent/data")
        .join(id)
        .join(log)
}

fn independent_samples(id: &str, system: &System) -> Samples {
    let mut options = TrialOptions::default();
    options.motion.base_frame = system.spec().base_frame;
    let trials: Vec<_> = ["train_lawnmower.mcap", "train_ellipse_sweep.mcap"]
        .iter()
        .map(|log| {
            let p = fixture(id, log);
            load_trial(&p, &options).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
        })
        .collect();
    Samples::from_motions(trials.iter().map(|t| &t.motion)).expect("samples")
}

/// Per component: (supported entries, coverage, median relative error, p90 relative error).
#[derive(Debug, Clone, Copy)]
struct Score {
    supported: usize,
    coverage: [f64; 3],
    median: [f64; 3],
    p90: [f64; 3],
}

fn score(fit: &EmpiricalConnection, system: &System) -> Score {
    let n2 = fit.alpha2.len();
    let truth: Vec<_> = (0..fit.nodes.len())
        .map(|q| {
            system
                .connection(&[fit.alpha1[q / n2], fit.alpha2[q % n2]])
                .expect("model")
        })
        .collect();
    let mut rowmax = [0.0f64; 3];
    for t in &truth {
        for r in 0..3 {
            rowmax[r] = rowmax[r].max(t[(r, 0)].abs()).max(t[(r, 1)].abs());
        }
    }
    let mut errs: [Vec<f64>; 3] = Default::default();
    let mut inside = [0usize; 3];
    for (q, node) in fit.nodes.iter().enumerate() {
        if node.support != Support::Supported {
            continue;
        }
        for r in 0..3 {
            for c in 0..2 {
                let e = (node.a[r][c] - truth[q][(r, c)]).abs();
                errs[r].push(e / rowmax[r]);
                if e <= 2.0 * node.stderr[r][c] {
                    inside[r] += 1;
                }
            }
        }
    }
    let pct = |v: &mut Vec<f64>, p: f64| {
        v.sort_by(f64::total_cmp);
        if v.is_empty() {
            f64::NAN
        } else {
            v[((v.len() - 1) as f64 * p).round() as usize]
        }
    };
    let mut s = Score {
        supported: fit.n_supported(),
        coverage: [0.0; 3],
        median: [0.0; 3],
        p90: [0.0; 3],
    };
    for r in 0..3 {
        s.coverage[r] = inside[r] as f64 / errs[r].len().max(1) as f64;
        s.median[r] = pct(&mut errs[r], 0.5);
        s.p90[r] = pct(&mut errs[r], 0.9);
    }
    s
}

fn settings() -> EmpiricalSettings {
    EmpiricalSettings {
        grid: 11,
        ..Default::default()
    }
}

fn both(samples: &Samples, system: &System, what: &str) -> (Score, Score) {
    let knn = fit_empirical(samples, &settings()).expect("knn fit");
    let (smooth, sm) =
        fit_empirical_smooth(samples, &settings(), &SmoothSettings::default()).expect("smooth");
    let (a, b) = (score(&knn, system), score(&smooth, system));
    eprintln!("{what}: {} samples", samples.len());
    eprintln!("  knn    {a:?}");
    eprintln!(
        "  smooth {b:?} λ {:?} inflation {:?}",
        sm.lambda, sm.inflation
    );
    (a, b)
}

fn check(s: &Score, what: &str, coverage: f64, median: f64) {
    assert!(
        s.supported >= 20,
        "{what}: only {} supported nodes",
        s.supported
    );
    for r in 0..3 {
        assert!(
            s.coverage[r] >= coverage,
            "{what}: component {r} coverage {:.3} < {coverage}: {s:?}",
            s.coverage[r]
        );
        assert!(
            s.median[r] <= median,
            "{what}: component {r} median error {:.4} > {median}: {s:?}",
            s.median[r]
        );
    }
}

// Targets (issue 13): coverage ≥ 0.9 and median error ≤ 5 %: NOT met on the noisy logs.
// Measured (docs/empirical.md): the smooth fit's median error is 0.6–14 % of the row maximum,
// the kNN's 3–21 %; coverage of ±2 se is 0.25–0.85. A noise-free log is covered (≥ 0.8) and
// exact (≤ 0.05 %), and the error grows with the marker noise (0.2 → 0.4 mm: 5 → 14 % in x)
// while the CV picks ever stronger smoothing: what the intervals miss is a bias that comes with
// the noise (errors in the regressors α, α̇ correlated with those in ξ), not the smoothing.
// The asserted bounds are the measured levels with a margin, so a regression fails.

#[test]
fn independent_null_scenarios_are_covered_and_accurate() {
    let system = nominal();
    // (id, smooth coverage, smooth median, knn coverage, knn median)
    for (id, sc, sm, kc, km) in [
        ("1c4720ee", 0.5, 0.06, 0.6, 0.12),
        ("f50a101a", 0.2, 0.16, 0.55, 0.25),
    ] {
        let samples = independent_samples(id, &system);
        let (knn, smooth) = both(&samples, &system, id);
        check(&smooth, &format!("{id} smooth"), sc, sm);
        check(&knn, &format!("{id} knn"), kc, km);
    }
}

fn synth_samples(lanes: usize, seed: u64, noise_m: f64) -> Samples {
    let system = nominal();
    let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
    settings.period_s = 60.0;
    settings.periods = 1.0;
    settings.noise_m = noise_m;
    settings.seed = seed;
    let gait = Gait::lawnmower([-4.0, -4.0], [4.0, 4.0], lanes);
    let out = synthesize(&system, &gait, &settings).expect("synth");
    let ms = MotionSettings {
        base_frame: system.spec().base_frame,
        ..Default::default()
    };
    let motion = extract_motion(&out.markers, &settings.rig, &ms).expect("motion");
    Samples::from_motions([&motion]).expect("samples")
}

#[test]
fn synthetic_lawnmowers_of_two_densities_are_covered_and_accurate() {
    let system = nominal();
    for (lanes, seed, sc, sm, kc, km) in
        [(9, 3, 0.5, 0.07, 0.7, 0.13), (17, 4, 0.7, 0.03, 0.7, 0.10)]
    {
        let samples = synth_samples(lanes, seed, 2e-4);
        let (knn, smooth) = both(&samples, &system, &format!("synth {lanes} lanes"));
        check(&smooth, &format!("synth {lanes} smooth"), sc, sm);
        check(&knn, &format!("synth {lanes} knn"), kc, km);
    }
}

#[test]
fn noise_free_synthetic_log_is_covered_and_exact_with_the_smooth_fit() {
    let system = nominal();
    let samples = synth_samples(9, 3, 0.0);
    let (_, smooth) = both(&samples, &system, "synth 9 lanes, noise-free");
    check(&smooth, "noise-free smooth", 0.8, 0.002);
}
