//! The data path end to end on simulated recordings: synth → shape and motion →
//! empirical connection, checked against the model that made the data
//! (thesis §4.2's theoretical validation) and on held-out gaits.

use geoswim_core::{Elongation, Gait, System};
use geoswim_datadriven::empirical::{EmpiricalSettings, Samples, Support, fit_empirical};
use geoswim_datadriven::motion::{MotionSettings, extract_motion};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::synth::{SynthSettings, synthesize};

fn piecewise_b005() -> System {
    System::preset("piecewise")
        .and_then(|s| s.modified(|spec| spec.elongation = Elongation::Quadratic { b: 0.05 }))
        .expect("piecewise preset")
}

/// Lanes 0.25 apart: half the grid spacing of the fits below, so every
/// neighbourhood holds both lane directions (rcond of the α̇ Gram matrix near 1).
fn lawnmower() -> Gait {
    Gait::lawnmower([-4.0, -4.0], [4.0, 4.0], 33)
}

#[test]
fn noise_free_markers_give_back_the_true_shape_stretch_pose_and_velocity() {
    let system = piecewise_b005();
    let gait = Gait::Ellipse {
        center: [0.5, -0.3],
        axes: [3.0, 2.0],
        tilt: 0.4,
    };
    let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
    settings.periods = 2.0;
    let out = synthesize(&system, &gait, &settings).expect("synth");
    let motion =
        extract_motion(&out.markers, &settings.rig, &MotionSettings::default()).expect("motion");
    let n = motion.len();
    assert_eq!(n, out.truth.len());
    let (mut worst_alpha, mut worst_pose, mut worst_v, mut worst_w, mut worst_da, mut worst_arc) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64, 0.0f64);
    let vmax = out
        .truth
        .iter()
        .map(|s| s.body_velocity[0].hypot(s.body_velocity[1]))
        .fold(0.0, f64::max);
    for k in 10..n - 10 {
        let t = &out.truth[k];
        for i in 0..2 {
            worst_alpha = worst_alpha.max((motion.alpha_at(k)[i] - t.shape[i]).abs());
            worst_da = worst_da.max((motion.alpha_dot_at(k)[i] - t.shape_velocity[i]).abs());
            worst_arc = worst_arc.max((motion.arc_length[2 * k + i] - t.arc_length[i]).abs());
        }
        for i in 0..2 {
            worst_pose = worst_pose.max((motion.pose[k][i] - t.pose[i]).abs());
            worst_v = worst_v.max((motion.body_velocity[k][i] - t.body_velocity[i]).abs());
        }
        worst_pose = worst_pose.max((motion.pose[k][2] - t.pose[2]).abs() * 0.22);
        worst_w = worst_w.max((motion.body_velocity[k][2] - t.body_velocity[2]).abs());
        assert!(motion.usable(k));
    }
    // α and arc length are measured exactly by the circle fit, then smoothed by a cubic filter.
    assert!(worst_alpha < 2e-4, "alpha error {worst_alpha}");
    assert!(worst_arc < 1e-6, "arc error {worst_arc} m");
    // The smoothed pose carries the cubic filter's bias (±50 ms window): well under 0.1 mm.
    assert!(worst_pose < 1e-4, "pose error {worst_pose} m");
    // The raw per-frame pose is exact.
    let extractor = geoswim_datadriven::shape::ShapeExtractor::new(
        &settings.rig,
        &out.markers,
        geoswim_core::BaseFrame::Center,
    )
    .expect("extractor");
    for k in (0..n).step_by(17) {
        let f = extractor.frame(&out.markers, k);
        let t = &out.truth[k];
        assert!(
            (f.pose[0] - t.pose[0]).abs() < 1e-12 && (f.pose[1] - t.pose[1]).abs() < 1e-12,
            "frame {k}: {:?} vs {:?}",
            f.pose,
            t.pose
        );
        let dth = (f.pose[2] - t.pose[2]).rem_euclid(std::f64::consts::TAU);
        assert!(
            dth.min(std::f64::consts::TAU - dth) < 1e-11,
            "frame {k}: θ {} vs {}",
            f.pose[2],
            t.pose[2]
        );
        for i in 0..2 {
            assert!(
                (f.alpha[i] - t.shape[i]).abs() < 1e-10,
                "frame {k}: α {:?} vs {:?}",
                f.alpha,
                t.shape
            );
            assert!(
                (f.stretch[i] - (1.0 + 0.05 * t.shape[i] * t.shape[i])).abs() < 1e-10,
                "frame {k}: λ {:?}",
                f.stretch
            );
        }
    }
    // Rates carry the smoother's bias only: well under 1 % of the signal.
    assert!(
        worst_da < 5e-3 * 2.0 * std::f64::consts::PI * 3.0,
        "alpha_dot error {worst_da}"
    );
    assert!(worst_v < 5e-3 * vmax, "velocity error {worst_v} of {vmax}");
    assert!(worst_w < 5e-3, "omega error {worst_w}");
}

/// Fits the empirical connection to a lawnmower recording; returns (max error / max |A| on
/// supported nodes, supported fraction, RMS CCF error over supported nodes / max |DA|).
fn lawnmower_validation(
    noise_m: f64,
    seed: u64,
    k_min: usize,
) -> (
    f64,
    f64,
    f64,
    geoswim_datadriven::empirical::EmpiricalConnection,
) {
    let system = piecewise_b005();
    let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
    settings.period_s = 60.0;
    settings.periods = 1.0;
    settings.noise_m = noise_m;
    settings.seed = seed;
    let out = synthesize(&system, &lawnmower(), &settings).expect("synth");
    let motion =
        extract_motion(&out.markers, &settings.rig, &MotionSettings::default()).expect("motion");
    let samples = Samples::from_motions([&motion]).expect("samples");
    let fit = fit_empirical(
        &samples,
        &EmpiricalSettings {
            // The query grid compressed to the inside of the support (thesis §4.2):
            // spacing 0.5 over [−3.5, 3.5] for a gait that covers [−4, 4].
            grid: 15,
            range: Some([(-3.5, 3.5), (-3.5, 3.5)]),
            k_min,
            ..Default::default()
        },
    )
    .expect("fit");
    let (mut max_a, mut max_err, mut max_ccf, mut ccf_se, mut ccf_n) =
        (0.0f64, 0.0f64, 0.0f64, 0.0f64, 0usize);
    for (i, &a1) in fit.alpha1.iter().enumerate() {
        for (j, &a2) in fit.alpha2.iter().enumerate() {
            let exact = system.connection(&[a1, a2]).expect("model");
            let dexact = geoswim_core::constraint_curvature(&system, &[a1, a2]).expect("ccf")[0];
            for r in 0..3 {
                for c in 0..2 {
                    max_a = max_a.max(exact[(r, c)].abs());
                }
                max_ccf = max_ccf.max(dexact[r].abs());
            }
            let node = fit.node(i, j);
            if node.support != Support::Supported {
                continue;
            }
            let d = node.ccf();
            for r in 0..3 {
                for c in 0..2 {
                    max_err = max_err.max((node.a[r][c] - exact[(r, c)]).abs());
                }
                ccf_se += (d[r] - dexact[r]).powi(2);
                ccf_n += 1;
            }
        }
    }
    let frac = fit.n_supported() as f64 / fit.nodes.len() as f64;
    (
        (max_err / max_a),
        frac,
        (ccf_se / ccf_n as f64).sqrt() / max_ccf,
        fit,
    )
}

#[test]
fn thesis_validation_noise_free_lawnmower_matches_the_model_within_two_percent() {
    let (rel, frac, ccf_rel, _) = lawnmower_validation(0.0, 1, 6);
    eprintln!(
        "noise-free: max |A_emp − A| = {:.3} % of max |A|, CCF {:.2} %, supported {:.0} %",
        100.0 * rel,
        100.0 * ccf_rel,
        100.0 * frac
    );
    assert!(rel <= 0.02, "max error {:.3} % of max |A|", 100.0 * rel);
    assert!(
        frac >= 0.8,
        "only {:.0} % of the nodes supported",
        100.0 * frac
    );
    assert!(
        ccf_rel <= 0.10,
        "CCF error {:.2} % of max |DA|",
        100.0 * ccf_rel
    );
}

#[test]
fn thesis_validation_with_realistic_marker_noise() {
    // 0.3 mm per coordinate on a 0.22 m robot, 120 Hz.
    let (rel, frac, ccf_rel, _) = lawnmower_validation(3e-4, 7, 60);
    eprintln!(
        "0.3 mm noise: max |A_emp − A| = {:.2} % of max |A|, CCF {:.1} %, supported {:.0} %",
        100.0 * rel,
        100.0 * ccf_rel,
        100.0 * frac
    );
    assert!(rel <= 0.10, "max error {:.2} % of max |A|", 100.0 * rel);
    assert!(frac >= 0.8);
}

#[test]
fn connection_fitted_on_the_excitation_gait_predicts_held_out_gaits() {
    let (_, _, _, fit) = lawnmower_validation(0.0, 1, 6);
    let system = piecewise_b005();
    for gait in [
        Gait::circle([0.0, 0.0], 2.5),
        Gait::Ellipse {
            center: [0.5, 0.0],
            axes: [3.0, 1.5],
            tilt: 0.7,
        },
    ] {
        let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
        settings.periods = 3.0;
        settings.seed = 11;
        let out = synthesize(&system, &gait, &settings).expect("synth");
        let motion = extract_motion(&out.markers, &settings.rig, &MotionSettings::default())
            .expect("motion");
        let (mut se, mut ss, mut n) = ([0.0; 3], [0.0; 3], 0usize);
        for k in 0..motion.len() {
            if !motion.usable(k) {
                continue;
            }
            let a = motion.alpha_at(k);
            let d = motion.alpha_dot_at(k);
            let Some(pred) = fit.predict([a[0], a[1]], [d[0], d[1]]) else {
                continue;
            };
            let meas = motion.body_velocity_model(k);
            for c in 0..3 {
                se[c] += (pred[c] - meas[c]).powi(2);
                ss[c] += meas[c].powi(2);
            }
            n += 1;
        }
        assert!(
            n as f64 > 0.9 * motion.len() as f64,
            "prediction covered {n} of {} frames",
            motion.len()
        );
        let rel: Vec<f64> = (0..3).map(|c| (se[c] / ss[c]).sqrt()).collect();
        eprintln!("held-out {gait:?}: RMSE / RMS signal = {rel:.4?}");
        for (c, r) in rel.iter().enumerate() {
            assert!(*r < 0.05, "component {c}: relative RMSE {r}");
        }
    }
}

#[test]
fn a_recording_without_a_rig_marker_is_a_clear_error() {
    let system = piecewise_b005();
    let settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
    let mut out = synthesize(&system, &Gait::circle([0.0, 0.0], 1.0), &settings).expect("synth");
    out.markers.labels[4] = "stray".into();
    let e = extract_motion(&out.markers, &settings.rig, &MotionSettings::default())
        .expect_err("missing")
        .to_string();
    assert!(
        e.contains("a2:1") && e.contains("not in the recording"),
        "{e}"
    );
    let mut dup = synthesize(&system, &Gait::circle([0.0, 0.0], 1.0), &settings).expect("synth");
    dup.markers.stamps_ns[10] = dup.markers.stamps_ns[9];
    let e = extract_motion(&dup.markers, &settings.rig, &MotionSettings::default())
        .expect_err("dup")
        .to_string();
    assert!(
        e.contains("frame 10") && e.contains("increase strictly"),
        "{e}"
    );
}

#[test]
fn a_missing_marker_excludes_its_frame_without_inventing_values() {
    let system = piecewise_b005();
    let settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
    let mut out = synthesize(&system, &Gait::circle([0.0, 0.0], 1.0), &settings).expect("synth");
    let n_m = out.markers.n_markers();
    out.markers.positions[100 * n_m + 2] = [f64::NAN; 3];
    let motion =
        extract_motion(&out.markers, &settings.rig, &MotionSettings::default()).expect("motion");
    assert!(!motion.usable(100));
    assert!(motion.usable(99) && motion.usable(101));
}
