//! Exact parameter derivatives ∂A/∂p, ∂M/∂p (drag ratio r, head drag c_head, stretch
//! coefficient b of the quadratic and absolute laws) against 4th-order central differences
//! of the model itself, in every base frame, and where they vanish exactly.
use crate::common;
use common::*;
use geoswim_core::{BaseFrame, Elongation, Parameter, SystemSpec};

/// ∂A/∂p and ∂M/∂p by the 5-point central difference of System::evaluate with the spec's
/// parameter moved by ±h, ±2h.
fn differences(
    name: &str,
    edit: &dyn Fn(&mut SystemSpec),
    p: Parameter,
    value: f64,
    alpha: &[f64],
) -> (nalgebra::Matrix3xX<f64>, nalgebra::DMatrix<f64>) {
    let h = 1e-3 * value.abs().max(0.1);
    let at = |v: f64| {
        let s = preset_with(name, |s| {
            edit(s);
            match p {
                Parameter::DragRatio => s.drag_ratio = v,
                Parameter::HeadDrag => s.head_drag = v,
                Parameter::ElongationQuadratic => s.elongation = Elongation::Quadratic { b: v },
                Parameter::ElongationAbsolute => s.elongation = Elongation::Absolute { b: v },
            }
        });
        s.evaluate(alpha).expect("evaluate")
    };
    let (p2, p1, m1, m2) = (
        at(value + 2.0 * h),
        at(value + h),
        at(value - h),
        at(value - 2.0 * h),
    );
    let da = (-&p2.connection + 8.0 * &p1.connection - 8.0 * &m1.connection + &m2.connection)
        / (12.0 * h);
    let dm = (-&p2.metric + 8.0 * &p1.metric - 8.0 * &m1.metric + &m2.metric) / (12.0 * h);
    (da, dm)
}

#[test]
fn parameter_derivatives_match_central_differences_in_every_frame() {
    let cases: [(&str, BaseFrame, Parameter, f64); 8] = [
        ("piecewise", BaseFrame::Center, Parameter::DragRatio, 2.0),
        ("piecewise", BaseFrame::Center, Parameter::HeadDrag, 0.3),
        (
            "piecewise",
            BaseFrame::Center,
            Parameter::ElongationQuadratic,
            0.05,
        ),
        (
            "piecewise",
            BaseFrame::Head,
            Parameter::ElongationAbsolute,
            0.2,
        ),
        (
            "piecewise",
            BaseFrame::ComMean,
            Parameter::ElongationQuadratic,
            0.05,
        ),
        (
            "serpenoid",
            BaseFrame::ComMean,
            Parameter::ElongationQuadratic,
            0.02,
        ),
        ("serpenoid", BaseFrame::Tail, Parameter::DragRatio, 2.0),
        ("purcell", BaseFrame::Center, Parameter::HeadDrag, 0.5),
    ];
    let mut rng = Rng(5);
    for (name, frame, p, value) in cases {
        let edit = move |s: &mut SystemSpec| {
            s.base_frame = frame;
            s.head_drag = 0.3;
            if name != "purcell" {
                s.elongation = match p {
                    Parameter::ElongationAbsolute => Elongation::Absolute { b: value },
                    _ => Elongation::Quadratic { b: 0.05 },
                };
            }
            match p {
                Parameter::DragRatio => s.drag_ratio = value,
                Parameter::HeadDrag => s.head_drag = value,
                Parameter::ElongationQuadratic => s.elongation = Elongation::Quadratic { b: value },
                Parameter::ElongationAbsolute => s.elongation = Elongation::Absolute { b: value },
            }
        };
        let system = preset_with(name, edit);
        let scale = if name == "serpenoid" { 8.0 } else { 3.0 };
        for _ in 0..4 {
            let alpha = [rng.uniform(-scale, scale), rng.uniform(-scale, scale)];
            let (point, d) = system
                .parameter_derivatives(&alpha, &[p])
                .expect("derivatives");
            assert_eq!(
                point.connection,
                system.evaluate(&alpha).expect("A").connection,
                "the same A as evaluate"
            );
            let (da, dm) = differences(name, &edit, p, value, &alpha);
            let ea = max_abs_diff(&d[0].connection, &da)
                / da.abs().max().max(1e-3 * point.connection.abs().max());
            let em = (&d[0].metric - &dm).abs().max()
                / dm.abs().max().max(1e-3 * point.metric.abs().max());
            assert!(
                ea < 1e-8 && em < 1e-8,
                "{name} {frame:?} {p:?} at {alpha:?}: ∂A {ea:e}, ∂M {em:e}\nexact {}\ndiff {da}",
                d[0].connection
            );
            assert!(
                da.abs().max() > 1e-6,
                "{name} {p:?}: the parameter must matter here"
            );
        }
    }
}

#[test]
fn stretch_coefficients_do_not_act_on_a_straight_body_and_head_drag_is_affine() {
    // λ = 1 + b f(κ) with f(0) = f′(0) = 0 (quadratic): at α = 0, ∂A/∂b = ∂M/∂b = 0 exactly.
    let s = preset_with("serpenoid", |s| {
        s.elongation = Elongation::Quadratic { b: 0.1 }
    });
    let (_, d) = s
        .parameter_derivatives(&[0.0, 0.0], &[Parameter::ElongationQuadratic])
        .expect("derivatives");
    assert!(d[0].connection.abs().max() == 0.0 && d[0].metric.abs().max() == 0.0);
    // At c_head = 0 (no head term yet) the exact derivative is the slope of A as the head
    // drag is switched on (a one-sided difference of 1e-6).
    let alpha = [1.2, -0.7];
    let at = |c: f64| preset_with("piecewise", |s| s.head_drag = c);
    let (_, d0) = at(0.0)
        .parameter_derivatives(&alpha, &[Parameter::HeadDrag, Parameter::DragRatio])
        .expect("derivatives");
    let (a0, a1) = (
        at(0.0).evaluate(&alpha).expect("A"),
        at(1e-6).evaluate(&alpha).expect("A"),
    );
    let slope = (&a1.connection - &a0.connection) / 1e-6;
    assert!(
        max_abs_diff(&slope, &d0[0].connection) < 1e-5 * d0[0].connection.abs().max(),
        "{slope} vs {}",
        d0[0].connection
    );
    // an unsuitable coefficient is refused, naming the law
    let err = preset_with("piecewise", |s| {
        s.elongation = Elongation::Absolute { b: 0.1 }
    })
    .parameter_derivatives(&alpha, &[Parameter::ElongationQuadratic])
    .expect_err("quadratic b of an absolute law");
    assert!(err.to_string().contains("absolute"), "{err}");
}
