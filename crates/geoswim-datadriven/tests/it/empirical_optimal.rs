//! Issue 13 items 3 and 5: the empirical connection's optimal coordinates with bootstrap
//! standard errors, checked against the TRUE model's optimal coordinates on the same rectangle
//! (geoswim's synthetic logs and the independent generator's null logs), and the held-out
//! trajectory with its Monte Carlo interval (a gap in the support is a gap).

use std::path::PathBuf;

use geoswim_core::{Gait, OptimalCoordinates, ShapeField, System};
use geoswim_datadriven::empirical::{
    EmpiricalConnection, EmpiricalField, EmpiricalOptimal, EmpiricalSettings, HoldoutSettings,
    HoldoutSummary, OptimalSettings, Samples, SmoothConnection, SmoothSettings, fit_empirical,
    fit_empirical_smooth, optimal_with_uncertainty, predict_holdout, predict_holdout_field,
};
use geoswim_datadriven::motion::{Motion, MotionSettings, extract_motion};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::synth::{SynthSettings, synthesize};
use geoswim_datadriven::trial::{TrialOptions, load_trial};

/// The true model: the nominal `piecewise` preset with drag ratio 2 (also the truth of the
/// independent generator's null scenarios).
fn truth() -> System {
    System::preset("piecewise")
        .and_then(|s| s.modified(|spec| spec.drag_ratio = 2.0))
        .expect("piecewise preset")
}

fn synth_motion(system: &System, gait: &Gait, period_s: f64, periods: f64, seed: u64) -> Motion {
    let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
    settings.period_s = period_s;
    settings.periods = periods;
    settings.noise_m = 2e-4;
    settings.seed = seed;
    let out = synthesize(system, gait, &settings).expect("synth");
    let ms = MotionSettings {
        base_frame: system.spec().base_frame,
        ..Default::default()
    };
    extract_motion(&out.markers, &settings.rig, &ms).expect("motion")
}

/// One 60 s period of a lawnmower over ±4² with `lanes` lanes each way.
fn lawnmower(system: &System, lanes: usize, seed: u64) -> Motion {
    synth_motion(
        system,
        &Gait::lawnmower([-4.0, -4.0], [4.0, 4.0], lanes),
        60.0,
        1.0,
        seed,
    )
}

fn fit(motions: &[&Motion]) -> (EmpiricalConnection, SmoothConnection) {
    fit_on(motions, None, 13)
}

fn fit_on(
    motions: &[&Motion],
    range: Option<[(f64, f64); 2]>,
    nodes: usize,
) -> (EmpiricalConnection, SmoothConnection) {
    let samples = Samples::from_motions(motions.iter().copied()).expect("samples");
    let grid = EmpiricalSettings {
        grid: nodes,
        range,
        ..Default::default()
    };
    fit_empirical_smooth(&samples, &grid, &SmoothSettings::default()).expect("fit")
}

/// The true A_opt, DA_opt per inside node (same rectangle, same finite-element grid).
/// A_opt and DA_opt at one node.
type OptimalValue = ([[f64; 2]; 3], [f64; 3]);

fn true_optimal(system: &System, opt: &EmpiricalOptimal) -> Vec<Option<OptimalValue>> {
    let oc = OptimalCoordinates::new(system, opt.settings.fe_nodes, &opt.domain).expect("true β");
    let n2 = opt.alpha2.len();
    (0..opt.inside.len())
        .map(|q| {
            if !opt.inside[q] {
                return None;
            }
            let alpha = [opt.alpha1[q / n2], opt.alpha2[q % n2]];
            let a = oc.connection(&alpha).expect("A_opt");
            let d = oc.ccf(&alpha).expect("DA_opt");
            let mut am = [[0.0; 2]; 3];
            for (r, row) in am.iter_mut().enumerate() {
                for (c, v) in row.iter_mut().enumerate() {
                    *v = a[(r, c)];
                }
            }
            Some((am, [d[0], d[1], d[2]]))
        })
        .collect()
}

/// Per component: (coverage of A_opt within ±2 se, coverage of DA_opt, median |error| of A_opt
/// over the row maximum of the true |A_opt|).
fn coverage(system: &System, opt: &EmpiricalOptimal) -> ([f64; 3], [f64; 3], [f64; 3]) {
    let truth = true_optimal(system, opt);
    let mut row_max = [0.0f64; 3];
    for (a, _) in truth.iter().flatten() {
        for r in 0..3 {
            row_max[r] = row_max[r].max(a[r][0].hypot(a[r][1]));
        }
    }
    let (mut ca, mut cd, mut na, mut nd) = ([0usize; 3], [0usize; 3], 0usize, 0usize);
    let mut rel: [Vec<f64>; 3] = Default::default();
    for (q, t) in truth.iter().enumerate() {
        let Some((a, d)) = t else { continue };
        for r in 0..3 {
            for c in 0..2 {
                let e = opt.a[q][r][c] - a[r][c];
                assert!(opt.a_stderr[q][r][c] > 0.0, "se of A_opt at node {q}");
                ca[r] += usize::from(e.abs() <= 2.0 * opt.a_stderr[q][r][c]);
                rel[r].push(e.abs() / row_max[r]);
            }
            cd[r] += usize::from((opt.ccf[q][r] - d[r]).abs() <= 2.0 * opt.ccf_stderr[q][r]);
        }
        na += 2;
        nd += 1;
    }
    assert!(
        nd >= 9,
        "only {nd} nodes inside the rectangle {:?}",
        opt.domain
    );
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (
        ca.map(|c| c as f64 / na as f64),
        cd.map(|c| c as f64 / nd as f64),
        [0, 1, 2].map(|r| median(&mut rel[r])),
    )
}

#[test]
fn optimal_coordinates_of_a_synthetic_log_cover_the_true_ones() {
    let system = truth();
    let m = lawnmower(&system, 9, 5);
    let (grid, smooth) = fit(&[&m]);
    let field = EmpiricalField::new(smooth, &grid, None).expect("field");
    let opt = optimal_with_uncertainty(&field, &OptimalSettings::default()).expect("optimal");
    let (ca, cd, med) = coverage(&system, &opt);
    eprintln!(
        "synthetic 9 lanes: domain {:?}, {} nodes, A_opt coverage {ca:?}, DA_opt coverage {cd:?}, median rel. error {med:?}",
        opt.domain,
        opt.n_inside()
    );
    for r in 0..3 {
        assert!(ca[r] >= 0.9, "A_opt coverage {ca:?}");
        assert!(cd[r] >= 0.9, "DA_opt coverage {cd:?}");
        assert!(med[r] < 0.05, "A_opt median relative error {med:?}");
    }
    // The body CCF's bootstrap se against the delta method's (EmpiricalField::value).
    let mut ratios = Vec::new();
    let n2 = opt.alpha2.len();
    for q in (0..opt.inside.len()).filter(|&q| opt.inside[q]) {
        let v = field
            .value([opt.alpha1[q / n2], opt.alpha2[q % n2]])
            .expect("inside");
        for r in 0..3 {
            ratios.push(opt.ccf_body_stderr_bootstrap[q][r] / v.ccf_stderr[r]);
        }
    }
    ratios.sort_by(f64::total_cmp);
    let med = ratios[ratios.len() / 2];
    eprintln!("bootstrap / delta-method se of the body CCF: median {med:.3}");
    assert!((0.8..1.25).contains(&med), "median ratio {med}");
}

#[test]
fn the_bootstrap_se_is_not_optimistic_over_independent_logs() {
    // Monte Carlo: four logs of the same robot, each with its own marker noise, give four
    // estimates of A_opt; their spread at each node against the mean bootstrap se.
    let system = truth();
    // One grid and one rectangle for all four (their bounding boxes and supports differ).
    let fields: Vec<EmpiricalField> = (0..4)
        .map(|seed| {
            let m = lawnmower(&system, 9, 100 + seed);
            let (grid, smooth) = fit_on(&[&m], Some([(-3.6, 3.6); 2]), 13);
            whole(smooth, &grid)
        })
        .collect();
    let settings = OptimalSettings {
        draws: 24,
        domain: Some([(-3.0, 3.0); 2]),
        ..Default::default()
    };
    let runs: Vec<EmpiricalOptimal> = fields
        .iter()
        .map(|f| optimal_with_uncertainty(f, &settings).expect("optimal"))
        .collect();
    let mut ratios = Vec::new();
    let total = runs[0].inside.len();
    for q in 0..total {
        if !runs.iter().all(|r| r.inside[q]) {
            continue;
        }
        for r in 0..3 {
            for c in 0..2 {
                let v: Vec<f64> = runs.iter().map(|o| o.a[q][r][c]).collect();
                let mean = v.iter().sum::<f64>() / 4.0;
                let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / 3.0).sqrt();
                let se = runs.iter().map(|o| o.a_stderr[q][r][c]).sum::<f64>() / 4.0;
                ratios.push(sd / se);
            }
        }
    }
    assert!(ratios.len() >= 60, "{} common entries", ratios.len());
    // The se is not optimistic: the spread of four estimates (noise only; for a χ with 3
    // degrees of freedom the median of s/σ is 0.89) stays below it. It is conservative by
    // design: the smooth fit's covariance carries the smoothing-bias term (Wahba/Nychka),
    // which is common to all four logs and so absent from their spread.
    ratios.sort_by(f64::total_cmp);
    let med = ratios[ratios.len() / 2];
    // Pooled over the four logs: the truth within ±2 se.
    let mut pooled = [0.0; 6];
    for o in &runs {
        let (ca, cd, _) = coverage(&system, o);
        for r in 0..3 {
            pooled[r] += ca[r] / 4.0;
            pooled[3 + r] += cd[r] / 4.0;
        }
    }
    eprintln!(
        "spread over 4 logs / bootstrap se of A_opt: median {med:.3}; pooled coverage (A_opt x, y, θ, DA_opt x, y, θ) {pooled:?}"
    );
    assert!(med < 1.3, "median ratio {med}");
    assert!(pooled.iter().all(|c| *c >= 0.9), "{pooled:?}");
}

/// The smooth fit as a field supported on its whole grid (the checks of the standard errors
/// need one rectangle for several logs, or a rectangle where the kNN support rule is patchy).
fn whole(smooth: SmoothConnection, grid: &EmpiricalConnection) -> EmpiricalField {
    let n = grid.nodes.len();
    EmpiricalField::from_parts(
        smooth,
        grid.alpha1.clone(),
        grid.alpha2.clone(),
        vec![true; n],
        None,
    )
    .expect("field")
}

fn fixture(id: &str, log: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("../../tests/fixtures/independent/data")
        .join(id)
        .join(log)
}

fn independent(id: &str, logs: &[&str], system: &System) -> Vec<Motion> {
    let mut options = TrialOptions::default();
    options.motion.base_frame = system.spec().base_frame;
    logs.iter()
        .map(|log| {
            let p = fixture(id, log);
            load_trial(&p, &options)
                .unwrap_or_else(|e| panic!("{}: {e}", p.display()))
                .motion
        })
        .collect()
}

/// The fit's own support (`EmpiricalField::new`) on an 11 × 11 grid of the logs' bounding box,
/// and the data's optimal coordinates on its largest supported rectangle.
fn supported_optimal(motions: &[&Motion]) -> (EmpiricalField, Result<EmpiricalOptimal, String>) {
    let (grid, smooth) = fit_on(motions, None, 11);
    let field = EmpiricalField::new(smooth, &grid, None).expect("field");
    let opt =
        optimal_with_uncertainty(&field, &OptimalSettings::default()).map_err(|e| e.to_string());
    (field, opt)
}

fn assert_covers(label: &str, system: &System, field: &EmpiricalField, opt: &EmpiricalOptimal) {
    let (ca, cd, med) = coverage(system, opt);
    eprintln!(
        "{label}: {} of 121 nodes supported, rectangle {:?} ({} nodes), A_opt coverage {ca:?}, \
         DA_opt coverage {cd:?}, median error / row max {med:?}",
        field.n_supported(),
        opt.domain,
        opt.n_inside()
    );
    // Outside the rectangle every entry is NaN.
    for q in (0..opt.inside.len()).filter(|&q| !opt.inside[q]) {
        assert!(
            opt.a[q][0][0].is_nan() && opt.a_stderr[q][2][1].is_nan(),
            "{label}: node {q}"
        );
    }
    for r in 0..3 {
        assert!(ca[r] >= 0.9, "{label}: A_opt coverage {ca:?}");
        assert!(cd[r] >= 0.9, "{label}: DA_opt coverage {cd:?}");
        assert!(
            med[r] <= 0.1,
            "{label}: A_opt median relative error {med:?}"
        );
    }
}

#[test]
fn a_partially_supported_synthetic_log_has_optimal_coordinates_on_its_supported_rectangle() {
    // Five lanes each way over ±4 (lanes 2 apart, about 3 spline segments): the kNN's rule
    // (two directions within one grid spacing) holds only near crossings, the fit's own rule
    // (two directions within the spline's reach, a precise estimate) over most of the square —
    // not all of it: the outer band, where only the turnarounds run one way, is left out.
    let system = truth();
    let m = lawnmower(&system, 5, 5);
    let (field, opt) = supported_optimal(&[&m]);
    let n = field.n_supported();
    assert!(
        (9..121).contains(&n),
        "{n} of 121 nodes supported: not partial"
    );
    let opt = opt.expect("optimal coordinates on the supported rectangle");
    assert!(opt.n_inside() >= 9, "{} nodes inside", opt.n_inside());
    assert_covers("synthetic 5 lanes", &system, &field, &opt);
}

#[test]
fn a_circle_supports_no_optimal_coordinates_and_says_so() {
    // A circle moves the shape in one direction at every point: A is identified along the
    // circle only, and the fit's support is empty — an error that names the support.
    let system = truth();
    let m = synth_motion(&system, &Gait::circle([0.0, 0.0], 3.0), 60.0, 1.0, 5);
    let (field, opt) = supported_optimal(&[&m]);
    let e = opt.expect_err("no optimal coordinates from a circle");
    assert!(
        e.contains("no rectangle of the grid is supported")
            && e.contains("nodes of the 11 × 11 grid"),
        "{e}"
    );
    assert!(
        field.supported_rectangle().is_none(),
        "{}",
        field.describe_support()
    );
    assert!(field.check_shape(&[0.0, 0.0]).is_err());
}

#[test]
fn optimal_coordinates_of_the_independent_null_logs_cover_the_true_ones() {
    // 1c4720ee: null-0.2mm, f50a101a: null-0.4mm (tests/fixtures/independent/truth). The
    // 5-lane lawnmower (lanes ~2.2 apart) and the ellipse sweep: the kNN's rule holds only where
    // lanes cross (no rectangle of cells with four such corners); the fit's own support gives
    // a rectangle, and the truth must lie within its bootstrap intervals.
    let system = truth();
    for id in ["1c4720ee", "f50a101a"] {
        let motions = independent(
            id,
            &["train_lawnmower.mcap", "train_ellipse_sweep.mcap"],
            &system,
        );
        let (field, opt) = supported_optimal(&motions.iter().collect::<Vec<_>>());
        let opt = opt.unwrap_or_else(|e| panic!("{id}: {e}"));
        assert!(
            opt.n_inside() >= 16,
            "{id}: {} nodes inside",
            opt.n_inside()
        );
        assert_covers(id, &system, &field, &opt);
    }
}

#[test]
fn the_bootstrap_se_covers_the_truth_where_the_support_rule_is_patchy() {
    // The smooth fit over the square the independent lanes span, trusted on all of it: a check
    // of the standard errors themselves, beyond the support rule.
    let system = truth();
    let motions = independent(
        "1c4720ee",
        &["train_lawnmower.mcap", "train_ellipse_sweep.mcap"],
        &system,
    );
    let (grid, smooth) = fit_on(
        &motions.iter().collect::<Vec<_>>(),
        Some([(-4.0, 4.0); 2]),
        9,
    );
    let field = whole(smooth, &grid);
    let settings = OptimalSettings {
        domain: Some([(-3.0, 3.0); 2]),
        ..Default::default()
    };
    let opt = optimal_with_uncertainty(&field, &settings).expect("optimal");
    let (ca, cd, _) = coverage(&system, &opt);
    for r in 0..3 {
        assert!(ca[r] >= 0.9, "A_opt coverage {ca:?}");
        assert!(cd[r] >= 0.9, "DA_opt coverage {cd:?}");
    }
}

#[test]
fn the_held_out_trajectory_matches_the_measured_one_within_its_interval() {
    let system = truth();
    let train = lawnmower(&system, 9, 7);
    let (grid, smooth) = fit(&[&train]);
    let held = synth_motion(&system, &Gait::circle([0.5, -0.5], 2.5), 4.0, 3.0, 8);
    let p = predict_holdout(&grid, Some(&smooth), &held, &HoldoutSettings::default())
        .expect("prediction");
    let s = &p.summary;
    eprintln!("{s:?}");
    assert_eq!(s.runs, 1, "one run: the circle stays inside the support");
    assert!(s.frames_predicted as f64 > 0.9 * s.frames as f64);
    for c in 0..3 {
        assert!(
            s.trajectory_coverage_2sigma[c] >= 0.9,
            "trajectory coverage {:?}",
            s.trajectory_coverage_2sigma
        );
        assert!(s.interval_coverage_2sigma[c] >= 0.9, "{s:?}");
    }
    // The prediction is informative: its error is small against the distance swum.
    assert!(s.measured_travel[0] > 0.1, "{s:?}");
    assert!(
        s.trajectory_max_error[0] < 0.2 * s.measured_travel[0],
        "{s:?}"
    );
    // The data-defined system's prediction (support: cells with four supported corners).
    let field = EmpiricalField::new(smooth.clone(), &grid, None).expect("field");
    let q = predict_holdout_field(&field, &held, &HoldoutSettings::default())
        .expect("field prediction");
    for c in 0..3 {
        assert!(
            q.summary.trajectory_coverage_2sigma[c] >= 0.9,
            "{:?}",
            q.summary
        );
    }
    // And the interval is not vacuous: narrower than the travel.
    let last = p
        .pose_sd
        .iter()
        .rev()
        .find(|v| v[0].is_finite())
        .expect("sd");
    assert!(last[0] < 0.2 * s.measured_travel[0], "final sd {last:?}");
}

#[test]
fn a_gap_in_the_held_out_log_is_a_gap_in_the_predicted_trajectory() {
    let system = truth();
    let train = lawnmower(&system, 9, 7);
    let (grid, smooth) = fit(&[&train]);
    let mut held = synth_motion(&system, &Gait::circle([0.5, -0.5], 2.5), 4.0, 3.0, 9);
    let n = held.len();
    let (g0, g1) = (n / 3, n / 3 + 120);
    for k in g0..g1 {
        held.quality[k] |= geoswim_datadriven::state::QUALITY_EXCLUDED;
    }
    let p = predict_holdout(&grid, Some(&smooth), &held, &HoldoutSettings::default())
        .expect("prediction");
    assert_eq!(p.summary.runs, 2, "{:?}", p.summary);
    for k in g0..g1 {
        assert!(p.predicted_pose[k].iter().all(|v| v.is_nan()), "frame {k}");
        assert_eq!(p.run[k], -1);
    }
    // The second run starts afresh at the measured pose after the gap.
    let start = (g1..n).find(|&k| p.run[k] == 1).expect("second run");
    assert_eq!(p.predicted_pose[start], p.measured_pose[start]);
    assert_eq!(p.pose_sd[start], [0.0; 3]);
    assert!(p.run[..g0].iter().all(|&r| r <= 0));
    for c in 0..3 {
        assert!(
            p.summary.trajectory_coverage_2sigma[c] >= 0.9,
            "{:?}",
            p.summary
        );
    }
}

#[test]
fn the_knn_estimator_predicts_a_held_out_trajectory_but_offers_no_interval_for_it() {
    // The kNN grid alone (no smooth fit): the predicted velocity with a per-frame interval
    // (node standard errors and the serially correlated residual), the predicted trajectory,
    // and no trajectory interval — it says so instead of drawing one that is too narrow.
    let system = truth();
    for (lanes, seed) in [(9usize, 7u64), (17, 11)] {
        let train = lawnmower(&system, lanes, seed);
        let samples = Samples::from_motions([&train]).expect("samples");
        let knn = fit_empirical(
            &samples,
            &EmpiricalSettings {
                grid: 13,
                ..Default::default()
            },
        )
        .expect("kNN fit");
        let held = synth_motion(&system, &Gait::circle([0.5, -0.5], 2.5), 4.0, 3.0, seed + 1);
        let p =
            predict_holdout(&knn, None, &held, &HoldoutSettings::default()).expect("prediction");
        let s = &p.summary;
        eprintln!("kNN, {lanes} lanes: {s:?}");
        assert!(s.frames_predicted as f64 > 0.5 * s.frames as f64, "{s:?}");
        assert_eq!(s.trajectory_interval, HoldoutSummary::KNN_NO_INTERVAL);
        assert!(
            s.trajectory_coverage_2sigma.iter().all(|c| c.is_nan()),
            "{s:?}"
        );
        assert!(p.pose_sd.iter().all(|v| v.iter().all(|x| x.is_nan())));
        // The trajectory itself is predicted, and informative.
        assert!(
            s.trajectory_max_error[0] < 0.5 * s.measured_travel[0],
            "{s:?}"
        );
        // The per-frame velocity interval includes A's error and the correlated residual; it
        // still covers less than its nominal 95 % (0.80–0.88 here: the same bias), which
        // docs/empirical.md states — a floor, not a calibration claim.
        for c in 0..3 {
            assert!(
                s.interval_coverage_2sigma[c] >= 0.75,
                "{lanes} lanes: {s:?}"
            );
        }
    }
}
