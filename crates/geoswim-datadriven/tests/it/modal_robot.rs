//! Robots measured in a mode space (issue 18; thesis §4.3.2, figs 4.9–4.14): the CMU modular
//! snake, a chain of servo links driven with serpenoid curvature and tracked by markers on
//! stilts, analysed in the 2-D serpenoid shape space.
//!
//! The synthetic robot is a 12-link chain whose joints turn by φ = Bα (α the serpenoid
//! amplitudes, `geoswim_datadriven::modal`). Its model, the same chain in the core
//! (`modal_robot`), is what the empirical connection must agree with; the continuous
//! `serpenoid` is the thesis's "closest theoretical equivalent", which it approximates.

use geoswim_core::{BaseFrame, Gait, System};
use geoswim_datadriven::empirical::{
    EmpiricalField, EmpiricalSettings, Samples, SmoothSettings, fit_empirical_smooth,
};
use geoswim_datadriven::modal::{ModeProjection, modal_robot};
use geoswim_datadriven::motion::{MotionSettings, extract_motion};
use geoswim_datadriven::rig::{Rig, RigModes, ShapeModel};
use geoswim_datadriven::shape::ShapeExtractor;
use geoswim_datadriven::state::QUALITY_EXCLUDED;
use geoswim_datadriven::synth::{SynthSettings, synthesize};

const LINKS: usize = 12;

fn serpenoid() -> System {
    System::preset("serpenoid").expect("serpenoid preset")
}

fn snake_rig() -> Rig {
    Rig::link_modes(LINKS, 0.9, RigModes::serpenoid())
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    a - t * ((a + std::f64::consts::PI) / t).floor()
}

#[test]
fn noise_free_markers_give_back_the_amplitudes_and_pose_and_off_mode_frames_are_masked() {
    for frame in [BaseFrame::ComMean, BaseFrame::Center] {
        let system = serpenoid()
            .modified(|s| s.base_frame = frame)
            .expect("frame");
        let mut settings = SynthSettings::new(snake_rig());
        settings.periods = 1.0;
        settings.rate_hz = 60.0;
        settings.marker_height_m = 0.05;
        let gait = Gait::Ellipse {
            center: [1.0, -0.5],
            axes: [7.0, 4.0],
            tilt: 0.4,
        };
        let out = synthesize(&system, &gait, &settings).expect("synth");
        let ex = ShapeExtractor::new(&settings.rig, &out.markers, frame).expect("extractor");
        assert_eq!(ex.n_shape(), 2);
        let mut worst = [0.0_f64; 3];
        for (k, truth) in out.truth.iter().enumerate() {
            let f = ex.frame(&out.markers, k);
            assert!(f.valid, "frame {k}");
            for i in 0..2 {
                worst[0] = worst[0].max((f.alpha[i] - truth.shape[i]).abs());
            }
            worst[1] = worst[1].max(f.mode_residual_rad);
            let dp = (f.pose[0] - truth.pose[0]).hypot(f.pose[1] - truth.pose[1]);
            worst[2] = worst[2].max(dp).max(wrap(f.pose[2] - truth.pose[2]).abs());
        }
        eprintln!(
            "{frame}: |α̂ − α| ≤ {:.1e}, residual ≤ {:.1e} rad, pose error ≤ {:.1e}",
            worst[0], worst[1], worst[2]
        );
        assert!(
            worst[0] < 1e-9,
            "amplitudes recovered exactly: {:.3e}",
            worst[0]
        );
        assert!(
            worst[1] < 1e-10,
            "a pure-mode shape has no residual: {:.3e}",
            worst[1]
        );
        assert!(
            worst[2] < 1e-9,
            "the pose is the model's base frame: {:.3e}",
            worst[2]
        );
        // Bend one link off the mode space in frames 10..20: turn link 5's markers by 0.4 rad
        // about their midpoint. The residual is large there and those frames are excluded.
        let mut markers = out.markers.clone();
        let (c0, c1) = (
            markers.marker_index("l5:0").expect("l5:0"),
            markers.marker_index("l5:1").expect("l5:1"),
        );
        let nm = markers.n_markers();
        for k in 10..20 {
            let (p, q) = (
                markers.positions[k * nm + c0],
                markers.positions[k * nm + c1],
            );
            let mid = [(p[0] + q[0]) / 2.0, (p[1] + q[1]) / 2.0];
            let (s, c) = 0.4_f64.sin_cos();
            for col in [c0, c1] {
                let r = markers.positions[k * nm + col];
                let (dx, dy) = (r[0] - mid[0], r[1] - mid[1]);
                markers.positions[k * nm + col] =
                    [mid[0] + c * dx - s * dy, mid[1] + s * dx + c * dy, r[2]];
            }
        }
        let off = ex.frame(&markers, 15);
        assert!(
            off.mode_residual_rad > 0.15,
            "one link bent by 0.4 rad: residual {}",
            off.mode_residual_rad
        );
        let motion = extract_motion(
            &markers,
            &settings.rig,
            &MotionSettings {
                base_frame: frame,
                ..Default::default()
            },
        )
        .expect("motion");
        for k in 0..motion.len() {
            let excluded = motion.quality[k] & QUALITY_EXCLUDED != 0;
            assert_eq!(
                excluded,
                (10..20).contains(&k),
                "frame {k}: residual {} rad, limit {} rad",
                motion.mode_residual_rad[k],
                settings.rig.modes.as_ref().expect("modes").max_residual_rad
            );
        }
    }
}

#[test]
fn the_rig_round_trips_and_bad_mode_spaces_name_the_field() {
    let rig = snake_rig();
    let back = Rig::from_metadata(&rig.to_metadata()).expect("metadata");
    assert_eq!(back, rig);
    assert_eq!(back.shape_model, ShapeModel::LinkModes);
    let dir = std::env::temp_dir().join(format!("geoswim-modal-rig-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("tmp");
    let path = dir.join("rig.toml");
    let mut text = String::from(
        "version = 1\nshape_model = \"link-modes\"\nbody_length_m = 0.9\n\
         [modes]\nmax_residual_rad = 0.08\n\
         [[modes.curvature]]\ntype = \"fourier\"\ncos = [0, 1]\n\
         [[modes.curvature]]\ntype = \"fourier\"\nsin = [1]\n",
    );
    for i in 0..6 {
        let s0 = -0.5 + i as f64 / 6.0;
        text.push_str(&format!(
            "[[actuators]]\nname = \"l{i}\"\nmarkers = [\"l{i}:0\", \"l{i}:1\"]\nmarker_s = [{}, {}]\n",
            s0 + 0.25 / 6.0,
            s0 + 0.75 / 6.0
        ));
    }
    std::fs::write(&path, &text).expect("write");
    let r = Rig::from_toml_file(&path).expect("a link-modes rig file");
    assert_eq!(r.n_shape(), 2);
    assert_eq!(r.modes.as_ref().expect("modes").max_residual_rad, 0.08);
    let p = ModeProjection::for_rig(&r).expect("projection");
    assert_eq!(p.n_joints(), 5);
    // without its [modes] table
    let cut = text.replace("[modes]\nmax_residual_rad = 0.08\n", "");
    let cut: String = cut
        .split("[[actuators]]")
        .enumerate()
        .map(|(i, part)| {
            if i == 0 {
                part.split("[[modes.curvature]]")
                    .next()
                    .unwrap_or("")
                    .into()
            } else {
                format!("[[actuators]]{part}")
            }
        })
        .collect();
    std::fs::write(&path, &cut).expect("write");
    let e = Rig::from_toml_file(&path)
        .expect_err("no modes")
        .to_string();
    assert!(e.contains("modes") && e.contains("link-modes"), "{e}");
    // a negative limit
    std::fs::write(&path, text.replace("0.08", "-1")).expect("write");
    let e = Rig::from_toml_file(&path).expect_err("limit").to_string();
    assert!(e.contains("modes.max_residual_rad"), "{e}");
    // modes on a circle-fit rig
    let mut bad = Rig::piecewise_default(2, 0.3);
    bad.modes = Some(RigModes::serpenoid());
    let e = bad.validate("x").expect_err("modes").to_string();
    assert!(e.contains("only link-modes"), "{e}");
    std::fs::remove_dir_all(&dir).ok();
}

/// Thesis figs 4.10–4.13 from synthetic data: boustrophedon runs of the modal snake (0.2 mm
/// marker noise, markers on 5 cm stilts), the smooth empirical connection, compared with the
/// modal chain model it was generated from (agreement within the fit's standard errors) and
/// with the continuous serpenoid (the thesis's comparison: close, not equal). Fig 4.14: a
/// circle held out of the fit, its body velocity predicted.
#[test]
fn the_empirical_connection_of_the_modal_snake_agrees_with_its_chain_model() {
    let system = serpenoid();
    let rig = snake_rig();
    let chain = modal_robot(&system, &rig).expect("modal chain");
    assert_eq!(chain.n_shapes(), 2);
    // Second method: the core's plain 12-link chain (11 joint angles) at φ = Bα, A_chain·B.
    let links = System::new({
        let mut spec = system.spec().clone();
        spec.curvature = geoswim_core::CurvatureSpec::Links {
            lengths: vec![1.0; LINKS],
        };
        spec
    })
    .expect("12 links");
    let projection = ModeProjection::for_rig(&rig).expect("projection");
    for alpha in [[3.0, -2.0], [-5.5, 4.0]] {
        let phi = projection.joints(&alpha);
        let pulled = links.connection(&phi).expect("A_chain") * projection.joint_matrix();
        let direct = chain.connection(&alpha).expect("A");
        let gap = (&pulled - &direct).abs().max();
        assert!(
            gap < 1e-10 * direct.abs().max(),
            "{gap}: {pulled} vs {direct}"
        );
    }
    let record = |gait: &Gait, period: f64, seed: u64| {
        let mut s = SynthSettings::new(rig.clone());
        s.period_s = period;
        s.periods = 1.0;
        s.noise_m = 2e-4;
        s.marker_height_m = 0.05;
        s.seed = seed;
        let out = synthesize(&system, gait, &s).expect("synth");
        extract_motion(
            &out.markers,
            &rig,
            &MotionSettings {
                base_frame: system.spec().base_frame,
                ..Default::default()
            },
        )
        .expect("motion")
    };
    let runs: Vec<_> = (0..2)
        .map(|r| record(&Gait::lawnmower([-6.0, -6.0], [6.0, 6.0], 13), 50.0, 3 + r))
        .collect();
    let worst_residual = runs
        .iter()
        .flat_map(|m| m.mode_residual_rad.iter().copied())
        .fold(0.0_f64, f64::max);
    eprintln!("noisy runs: largest mode residual {worst_residual:.4} rad");
    assert!(worst_residual < 0.1, "noise alone stays in the mode space");
    let samples = Samples::from_motions(runs.iter()).expect("samples");
    let grid = EmpiricalSettings {
        grid: 21,
        ..Default::default()
    };
    let (g, smooth) =
        fit_empirical_smooth(&samples, &grid, &SmoothSettings::default()).expect("fit");
    let field = EmpiricalField::new(smooth, &g, Some(chain.clone())).expect("field");
    let (mut covered, mut total) = (0, 0);
    let (mut err_chain, mut err_serp, mut scale) = (0.0_f64, 0.0_f64, 0.0_f64);
    for a1 in [-4.0, -2.0, 0.0, 2.0, 4.0] {
        for a2 in [-4.0, -2.0, 0.0, 2.0, 4.0] {
            let alpha = [a1, a2];
            let v = field.value(alpha).expect("inside the support");
            let t = chain.connection(&alpha).expect("chain A");
            let c = system.connection(&alpha).expect("serpenoid A");
            for i in 0..3 {
                for j in 0..2 {
                    total += 1;
                    covered += usize::from((v.a[i][j] - t[(i, j)]).abs() <= 2.0 * v.a_stderr[i][j]);
                    err_chain = err_chain.max((v.a[i][j] - t[(i, j)]).abs());
                    err_serp = err_serp.max((c[(i, j)] - t[(i, j)]).abs());
                    scale = scale.max(t[(i, j)].abs());
                }
            }
        }
    }
    eprintln!(
        "empirical vs 12-link chain model: {covered}/{total} entries within ±2 se, largest \
         error {:.2} % of max |A|; chain model vs continuous serpenoid: {:.2} %",
        100.0 * err_chain / scale,
        100.0 * err_serp / scale
    );
    assert!(
        covered as f64 >= 0.85 * total as f64,
        "{covered} of {total} within ±2 se"
    );
    assert!(err_chain < 0.05 * scale, "{err_chain} vs max |A| {scale}");
    // Fig 4.14: a circle not in the fit; the fit predicts its body velocity.
    let circle = record(&Gait::circle([0.5, 0.0], 3.5), 6.0, 99);
    let (mut ss_res, mut ss_tot, mut n) = (0.0, 0.0, 0);
    for k in (0..circle.len()).filter(|&k| circle.usable(k)) {
        let a = circle.alpha_at(k);
        let da = circle.alpha_dot_at(k);
        let (pred, _) = field.smooth().predict([a[0], a[1]], [da[0], da[1]]);
        let meas = circle.body_velocity_model(k);
        for i in 0..3 {
            ss_res += (pred[i] - meas[i]).powi(2);
            ss_tot += meas[i].powi(2);
        }
        n += 1;
    }
    let r2 = 1.0 - ss_res / ss_tot;
    eprintln!("held-out circle: {n} frames, 1 − SS_res/SS = {r2:.4}");
    assert!(
        r2 > 0.95,
        "the held-out circle's velocity is predicted: {r2}"
    );
}

/// The diagnosis against the continuous serpenoid (the thesis's model of the CMU snake) on the
/// modal snake's logs (1 lawnmower, 1 circle, 1 ellipse): at 1 mm marker noise a robot whose
/// drag ratio is 1.6 instead of the nominal 2 is named with r within 0.05 (a head drag may
/// join it, absorbing the chain's discretisation); at 0.2 mm the chain's own difference from
/// the serpenoid is resolved and, with the nominal drag, called `unknown`.
#[test]
fn the_modal_snake_is_diagnosed_against_the_serpenoid() {
    use geoswim_datadriven::diagnose::{DiagnoseSettings, diagnose};
    use geoswim_datadriven::trial::{TrialOptions, trial_from_markers};
    let nominal = serpenoid().spec().clone();
    let rig = snake_rig();
    let options = TrialOptions {
        motion: MotionSettings {
            base_frame: nominal.base_frame,
            ..Default::default()
        },
        ..Default::default()
    };
    let trials_of = |drag_ratio: f64, noise_m: f64| -> Vec<_> {
        let system = serpenoid()
            .modified(|s| s.drag_ratio = drag_ratio)
            .expect("truth");
        let gaits = [
            (Gait::lawnmower([-6.0, -6.0], [6.0, 6.0], 9), 30.0, 1.0),
            (Gait::circle([0.0, 0.0], 4.0), 2.0, 8.0),
            (
                Gait::Ellipse {
                    center: [0.5, 0.0],
                    axes: [5.0, 2.5],
                    tilt: 0.5,
                },
                2.0,
                8.0,
            ),
        ];
        gaits
            .iter()
            .enumerate()
            .map(|(i, (gait, period, periods))| {
                let mut s = SynthSettings::new(rig.clone());
                s.period_s = *period;
                s.periods = *periods;
                s.noise_m = noise_m;
                s.marker_height_m = 0.05;
                s.seed = 70 + i as u64;
                let out = synthesize(&system, gait, &s).expect("synth");
                trial_from_markers(
                    std::path::Path::new(&format!("cmu-snake-{i}.mcap")),
                    &out.markers,
                    &rig,
                    &options,
                )
                .expect("trial")
            })
            .collect()
    };
    let report = diagnose(
        &nominal,
        &trials_of(1.6, 1e-3),
        &DiagnoseSettings::default(),
    )
    .expect("diagnosis")
    .report;
    let r = report.parameters.value("r");
    eprintln!(
        "drag ratio 1.6, 1 mm noise: verdict {} (r = {r:?}); why: {}",
        report.effect, report.why
    );
    let effect = &report.effect;
    assert!(effect.contains("drag-ratio"), "{effect}: {}", report.why);
    let r = r.expect("r");
    assert!((r - 1.6).abs() < 0.05, "r = {r}");
    // The nominal drag ratio at 0.2 mm: the 12-link chain is not the continuous serpenoid
    // (1.4 % of max |A|), a gap far above the noise that no library effect explains. The
    // diagnosis says so instead of blaming one.
    let report = diagnose(
        &nominal,
        &trials_of(2.0, 2e-4),
        &DiagnoseSettings::default(),
    )
    .expect("diagnosis")
    .report;
    eprintln!(
        "nominal drag, 0.2 mm noise: verdict {}; why: {}",
        report.effect, report.why
    );
    assert_eq!(report.effect, "unknown", "{}", report.why);
}
