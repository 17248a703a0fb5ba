//! The empirical connection as a data-defined system (issue 13 item 4): the gait optimised on
//! a synthetic robot's own data, scored on its TRUE model, against the true optimum; and the
//! support's errors.

use std::sync::Arc;

use geoswim_core::{
    ConnectionSource, Error as CoreError, Gait, OptimalCoordinates, OptimizeSettings, ShapeField,
    SimulationSettings, System, analyze_gait, optimize_gait,
};
use geoswim_datadriven::empirical::{
    EmpiricalField, EmpiricalSettings, Samples, SmoothSettings, fit_empirical_smooth,
};
use geoswim_datadriven::motion::{MotionSettings, extract_motion};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::synth::{SynthSettings, synthesize};

fn truth() -> System {
    System::preset("piecewise")
        .and_then(|s| s.modified(|spec| spec.drag_ratio = 2.0))
        .expect("piecewise preset")
}

/// A 17-lane lawnmower over [−4, 4]², 0.2 mm marker noise, fitted by the default smooth fit.
fn field(system: &System) -> EmpiricalField {
    let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
    settings.period_s = 60.0;
    settings.periods = 1.0;
    settings.noise_m = 2e-4;
    settings.seed = 11;
    let out = synthesize(
        system,
        &Gait::lawnmower([-4.0, -4.0], [4.0, 4.0], 17),
        &settings,
    )
    .expect("synth");
    let ms = MotionSettings {
        base_frame: system.spec().base_frame,
        ..Default::default()
    };
    let motion = extract_motion(&out.markers, &settings.rig, &ms).expect("motion");
    let samples = Samples::from_motions([&motion]).expect("samples");
    let grid = EmpiricalSettings {
        grid: 21,
        ..Default::default()
    };
    let (g, smooth) =
        fit_empirical_smooth(&samples, &grid, &SmoothSettings::default()).expect("fit");
    EmpiricalField::new(smooth, &g, Some(system.clone())).expect("field")
}

#[test]
fn the_gait_optimised_on_the_data_is_nearly_optimal_on_the_true_model() {
    let system = truth();
    let field = field(&system);
    let rect = field.supported_rectangle().expect("a supported rectangle");
    eprintln!("support: {}", field.describe_support());
    assert!(
        rect[0].1 - rect[0].0 > 4.0 && rect[1].1 - rect[1].0 > 4.0,
        "the dense lawnmower supports a large rectangle: {rect:?}"
    );
    let ranges = [rect[0], rect[1]];
    let data_coords =
        OptimalCoordinates::from_field(Arc::new(field.clone()), 21, &ranges).expect("coords");
    let true_coords = OptimalCoordinates::new(&system, 21, &ranges).expect("true coords");
    let settings = OptimizeSettings::default();
    let from_data =
        optimize_gait(&data_coords, "efficiency", "x", None, &settings).expect("optimise on data");
    let best =
        optimize_gait(&true_coords, "efficiency", "x", None, &settings).expect("optimise on truth");
    let sim = SimulationSettings::default();
    let e_data = analyze_gait(&system, &true_coords, &from_data.gait, &sim)
        .expect("data gait on the true model")
        .efficiency[0];
    let e_best = analyze_gait(&system, &true_coords, &best.gait, &sim)
        .expect("true optimum")
        .efficiency[0];
    // What the data say the gait does, on the data.
    let e_claimed = from_data.objective_value();
    eprintln!(
        "efficiency x: data-optimal gait on the true model {e_data:.5}, true optimum {e_best:.5}, \
         claimed on the data {e_claimed:.5}"
    );
    assert!(e_best.abs() > 1e-3, "the true optimum moves: {e_best}");
    assert!(
        e_data / e_best > 0.97,
        "the data-optimal gait reaches {:.2} % of the true optimum's efficiency",
        100.0 * e_data / e_best
    );
}

#[test]
fn outside_the_support_is_an_error_naming_the_shape_and_the_support() {
    let system = truth();
    let field = field(&system);
    let err = field
        .connection_and_metric(&[9.0, 0.0])
        .expect_err("outside the data");
    assert!(matches!(err, CoreError::OutsideSupport { .. }), "{err}");
    let text = err.to_string();
    assert!(
        text.contains("[9.0, 0.0]") && text.contains("supported"),
        "{text}"
    );
    assert!(text.contains("largest supported rectangle"), "{text}");
    // Inside: the smooth fit, close to the truth; the cost metric is the model's.
    let (a, m) = field.connection_and_metric(&[0.5, -0.5]).expect("inside");
    let t = system.connection(&[0.5, -0.5]).expect("truth");
    assert!((&a - &t).abs().max() < 0.05 * t.abs().max(), "{a} vs {t}");
    assert_eq!(m, system.metric(&[0.5, -0.5]).expect("metric"));
    // A gait leaving the support fails along the gait, naming the support.
    let coords =
        OptimalCoordinates::from_field(Arc::new(field.clone()), 11, &[(-9.0, 9.0), (-1.0, 1.0)]);
    let e = coords.expect_err("coords beyond the support");
    assert!(e.to_string().contains("outside the support"), "{e}");
    assert!(field.check_shape(&[f64::NAN, 0.0]).is_err());
    assert!(field.check_shape(&[0.0]).is_err());
}

#[test]
fn a_stored_smooth_fit_evaluates_and_predicts_as_the_original() {
    let system = truth();
    let field = field(&system);
    let parts = field.smooth().to_parts();
    let copy = geoswim_datadriven::empirical::SmoothConnection::from_parts(&parts).expect("parts");
    for alpha in [[0.3, -0.7], [-2.0, 1.5], [3.1, 3.0]] {
        assert_eq!(copy.eval(alpha), field.smooth().eval(alpha));
        assert_eq!(
            copy.predict(alpha, [0.4, -1.0]),
            field.smooth().predict(alpha, [0.4, -1.0])
        );
    }
    let mut bad = parts.clone();
    bad.coef[1].pop();
    let e = geoswim_datadriven::empirical::SmoothConnection::from_parts(&bad).expect_err("short");
    assert!(e.to_string().contains("component 1"), "{e}");
}

#[test]
fn the_fields_ccf_is_the_curvature_of_its_connection_and_covers_the_truth() {
    // EmpiricalField::value's DA (the spline's exact derivatives) against a second method:
    // fourth-order central differences of the field's own A, assembled by core's
    // curvature_from; and against the true model's CCF within its standard errors.
    let system = truth();
    let field = field(&system);
    let mut covered = 0;
    let shapes = [
        [0.5, -0.5],
        [-1.5, 1.0],
        [2.0, 2.5],
        [-2.5, -2.0],
        [1.0, 0.0],
    ];
    for alpha in shapes {
        let v = field.value(alpha).expect("inside");
        let a = field.connection(&alpha).expect("A");
        let d = geoswim_core::ccf::derivatives_of(&|x: &[f64]| field.connection(x), &alpha, &[])
            .expect("differences");
        let by_differences = geoswim_core::ccf::curvature_from(&a, &d)[0];
        let truth = geoswim_core::constraint_curvature(&system, &alpha).expect("true CCF")[0];
        for i in 0..3 {
            assert!(
                (v.ccf[i] - by_differences[i]).abs() < 1e-6 * (1.0 + v.ccf[i].abs()),
                "at {alpha:?}, component {i}: {} vs differences {}",
                v.ccf[i],
                by_differences[i]
            );
            assert!(v.ccf_stderr[i].is_finite() && v.ccf_stderr[i] >= 0.0);
            covered += usize::from((v.ccf[i] - truth[i]).abs() <= 2.0 * v.ccf_stderr[i]);
            for j in 0..2 {
                assert_eq!(v.a[i][j], a[(i, j)]);
                assert!(v.a_stderr[i][j] > 0.0);
            }
        }
    }
    // θ's DA has no bracket term and y's is small: most of the 15 entries cover the truth.
    assert!(covered >= 12, "{covered} of 15 CCF entries within ±2 se");
    let e = field.value([9.0, 0.0]).expect_err("outside");
    assert!(e.to_string().contains("outside the support"), "{e}");
}
