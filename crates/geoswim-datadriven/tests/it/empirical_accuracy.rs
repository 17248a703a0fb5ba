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
    Domain, EmpiricalConnection, EmpiricalSettings, KnnErrors, Samples, SmoothSettings, Support,
    fit_empirical, fit_empirical_smooth,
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

/// The CCF per component: (coverage of ±2 ccf_stderr, median |DA − DA_true| / max |DA_true|).
fn ccf_score(fit: &EmpiricalConnection, system: &System) -> ([f64; 3], [f64; 3]) {
    let n2 = fit.alpha2.len();
    let truth: Vec<_> = (0..fit.nodes.len())
        .map(|q| {
            geoswim_core::constraint_curvature(system, &[fit.alpha1[q / n2], fit.alpha2[q % n2]])
                .expect("model ccf")[0]
        })
        .collect();
    let mut max = [0.0f64; 3];
    for t in &truth {
        for r in 0..3 {
            max[r] = max[r].max(t[r].abs());
        }
    }
    let mut errs: [Vec<f64>; 3] = Default::default();
    let mut inside = [0usize; 3];
    for (q, node) in fit.nodes.iter().enumerate() {
        if node.support != Support::Supported {
            continue;
        }
        let d = node.ccf();
        for r in 0..3 {
            let e = (d[r] - truth[q][r]).abs();
            errs[r].push(e / max[r]);
            if e <= 2.0 * node.ccf_stderr[r] {
                inside[r] += 1;
            }
        }
    }
    let mut cov = [0.0; 3];
    let mut med = [0.0; 3];
    for r in 0..3 {
        cov[r] = inside[r] as f64 / errs[r].len().max(1) as f64;
        errs[r].sort_by(f64::total_cmp);
        med[r] = errs[r].get(errs[r].len() / 2).copied().unwrap_or(f64::NAN);
    }
    (cov, med)
}

/// The kNN's error budget (printed): per component the RMS of z = (Â − A)/se, the attenuation
/// slope Σ (Â − A) A / Σ A² (errors-in-variables bias would make it negative) and the medians of
/// k, n_eff and the radius.
fn budget(fit: &EmpiricalConnection, system: &System, what: &str) {
    let n2 = fit.alpha2.len();
    let (mut z2, mut ea, mut aa, mut cnt) = ([0.0; 3], [0.0; 3], [0.0; 3], 0usize);
    let (mut ks, mut ne, mut rad) = (Vec::new(), Vec::new(), Vec::new());
    for (q, node) in fit.nodes.iter().enumerate() {
        if node.support != Support::Supported {
            continue;
        }
        let t = system
            .connection(&[fit.alpha1[q / n2], fit.alpha2[q % n2]])
            .expect("model");
        cnt += 1;
        ks.push(node.k as f64);
        ne.push(node.n_eff.iter().fold(f64::INFINITY, |a, &b| a.min(b)));
        rad.push(node.radius);
        for r in 0..3 {
            for c in 0..2 {
                let e = node.a[r][c] - t[(r, c)];
                z2[r] += (e / node.stderr[r][c]).powi(2) / 2.0;
                ea[r] += e * t[(r, c)];
                aa[r] += t[(r, c)] * t[(r, c)];
            }
        }
    }
    let med = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
    };
    let n = cnt.max(1) as f64;
    eprintln!(
        "  budget {what}: rms z {:.2?}, attenuation slope {:.3?}, median k {}, n_eff {:.0}, radius {:.2}",
        z2.map(|v| (v / n).sqrt()),
        [0, 1, 2].map(|r| ea[r] / aa[r]),
        med(&mut ks),
        med(&mut ne),
        med(&mut rad)
    );
}

fn settings() -> EmpiricalSettings {
    EmpiricalSettings {
        grid: 11,
        ..Default::default()
    }
}

/// Both estimators' scores; the smooth fit's CCF score is checked here (coverage ≥ 0.9, median
/// error ≤ 10 % of the largest |DA| in x and θ, ≤ 20 % in y).
fn both(samples: &Samples, system: &System, what: &str) -> (Score, Score) {
    let knn = fit_empirical(samples, &settings()).expect("knn fit");
    let (smooth, sm) =
        fit_empirical_smooth(samples, &settings(), &SmoothSettings::default()).expect("smooth");
    let (a, b) = (score(&knn, system), score(&smooth, system));
    eprintln!("{what}: {} samples", samples.len());
    eprintln!("  knn    {a:?}");
    budget(&knn, system, "knn");
    eprintln!(
        "  smooth {b:?} λ {:?} inflation {:?}",
        sm.lambda, sm.inflation
    );
    let (kc, km) = ccf_score(&knn, system);
    let (sc, smd) = ccf_score(&smooth, system);
    eprintln!("  ccf coverage / median error: knn {kc:.2?} {km:.3?}, smooth {sc:.2?} {smd:.3?}");
    for (r, lim) in [0.1, 0.2, 0.1].into_iter().enumerate() {
        assert!(
            sc[r] >= 0.9 && smd[r] <= lim,
            "{what}: smooth CCF component {r}: coverage {:.2}, median error {:.3}",
            sc[r],
            smd[r]
        );
    }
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

// Targets (issue 13): coverage of ±2 se ≥ 0.9 per component and median error ≤ 5 % of the row
// maximum, on the development logs, for the default (smooth, position-domain) estimator. The kNN
// (thesis neighbourhoods, position-domain windows and sandwich errors by default) is asserted at
// ≥ 0.9 where it reaches it and otherwise at its measured level with a margin, so a regression
// fails; docs/empirical.md has both side by side.

#[test]
fn independent_null_scenarios_are_covered_and_accurate() {
    let system = nominal();
    // (id, knn coverage, knn median)
    for (id, kc, km) in [("1c4720ee", 0.9, 0.06), ("f50a101a", 0.85, 0.13)] {
        let samples = independent_samples(id, &system);
        let (knn, smooth) = both(&samples, &system, id);
        check(&smooth, &format!("{id} smooth"), 0.9, 0.05);
        check(&knn, &format!("{id} knn"), kc, km);
        // the per-frame (velocity-domain) kNN on the same neighbourhoods: less accurate and
        // under-covering (its x row attenuated by the noise of the differentiated α̇)
        let velocity = EmpiricalSettings {
            domain: Domain::Velocity,
            ..settings()
        };
        let v = score(&fit_empirical(&samples, &velocity).expect("knn"), &system);
        eprintln!("  knn, velocity domain {v:?}");
        for r in 0..3 {
            assert!(
                knn.median[r] < 0.8 * v.median[r],
                "{id} {r}: {knn:?} vs {v:?}"
            );
            assert!(
                knn.coverage[r] > v.coverage[r],
                "{id} {r}: {knn:?} vs {v:?}"
            );
        }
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
fn synthetic_lawnmowers_of_three_densities_are_covered_and_accurate() {
    let system = nominal();
    // (lanes, seed, knn coverage, knn median): the smooth fit meets the targets on all three.
    for (lanes, seed, kc, km) in [(5, 2, 0.9, 0.27), (9, 3, 0.83, 0.03), (17, 4, 0.65, 0.012)] {
        let samples = synth_samples(lanes, seed, 2e-4);
        let (knn, smooth) = both(&samples, &system, &format!("synth {lanes} lanes"));
        check(&smooth, &format!("synth {lanes} smooth"), 0.9, 0.05);
        check(&knn, &format!("synth {lanes} knn"), kc, km);
    }
}

#[test]
fn the_knn_grown_by_passes_is_more_accurate_than_the_inflated_one_on_synthetic_logs() {
    // The per-frame kNN's default errors (pass jackknife; neighbourhoods grown until they hold
    // more passes than unknowns) against the former rule (n_eff ≥ 24 only) on geoswim's own
    // lawnmowers: the larger neighbourhoods lower the median error in every component and the
    // coverage of ±2 se does not fall (docs/empirical.md has the numbers).
    let system = nominal();
    let velocity = EmpiricalSettings {
        domain: Domain::Velocity,
        ..settings()
    };
    for (lanes, seed) in [(9, 3), (17, 4)] {
        let samples = synth_samples(lanes, seed, 2e-4);
        let new = score(&fit_empirical(&samples, &velocity).expect("knn"), &system);
        let old_settings = EmpiricalSettings {
            errors: KnnErrors::Inflated,
            ..velocity
        };
        let old = score(
            &fit_empirical(&samples, &old_settings).expect("knn"),
            &system,
        );
        eprintln!("synth {lanes} lanes: jackknife {new:?}\n  inflated {old:?}");
        for r in 0..3 {
            assert!(
                new.median[r] < 0.8 * old.median[r],
                "{lanes} lanes {r}: {new:?} vs {old:?}"
            );
            assert!(
                new.coverage[r] >= old.coverage[r] - 0.02,
                "{lanes} lanes {r}"
            );
        }
    }
}

#[test]
fn noise_free_synthetic_log_is_covered_and_exact_with_the_smooth_fit() {
    let system = nominal();
    let samples = synth_samples(9, 3, 0.0);
    let (_, smooth) = both(&samples, &system, "synth 9 lanes, noise-free");
    check(&smooth, "noise-free smooth", 0.8, 0.001);
}

#[test]
fn the_velocity_domain_is_still_available_and_biased_on_noisy_logs() {
    // The errors-in-variables bias of the per-frame regression (docs/empirical.md): on the
    // 0.4 mm log its x error is several times the position domain's.
    let system = nominal();
    let samples = independent_samples("f50a101a", &system);
    let velocity = SmoothSettings {
        domain: Domain::Velocity,
        ..Default::default()
    };
    let (v, vm) = fit_empirical_smooth(&samples, &settings(), &velocity).expect("velocity");
    let (p, pm) =
        fit_empirical_smooth(&samples, &settings(), &SmoothSettings::default()).expect("position");
    assert_eq!(vm.domain, Domain::Velocity);
    assert_eq!(pm.domain, Domain::Position);
    assert!(pm.n_windows > 300, "{} windows", pm.n_windows);
    let (sv, sp) = (score(&v, &system), score(&p, &system));
    eprintln!("velocity domain {sv:?}\nposition domain {sp:?}");
    assert!(sv.median[0] > 3.0 * sp.median[0], "{sv:?} vs {sp:?}");
    // Without poses the position domain falls back to the velocity domain, and says so.
    let mut bare = Samples::default();
    for q in 0..samples.len() {
        if q > 0 && !samples.consecutive(q - 1) {
            bare.break_run();
        }
        bare.push(samples.alpha[q], samples.alpha_dot[q], samples.xi[q]);
    }
    let (_, bm) =
        fit_empirical_smooth(&bare, &settings(), &SmoothSettings::default()).expect("bare");
    assert_eq!(bm.domain, Domain::Velocity);
    assert_eq!(bm.n_windows, 0);
}
