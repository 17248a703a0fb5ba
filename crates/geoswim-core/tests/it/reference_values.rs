//! Closed forms at the straight shape and values from the reference program.
use crate::common;
use common::*;
use geoswim_core::{BaseFrame, System};
use nalgebra::Matrix3xX;

/// A of the preset `name` at `alpha`.
fn preset_connection(name: &str, alpha: &[f64]) -> Matrix3xX<f64> {
    System::preset(name)
        .expect("preset")
        .connection(alpha)
        .expect("A")
}

#[test]
fn straight_shape_closed_forms() {
    let cases = [
        (
            "piecewise",
            [
                [0.0, 0.0],
                [1.0 / 48.0, 1.0 / 48.0],
                [-3.0 / 32.0, 3.0 / 32.0],
            ],
        ),
        (
            "purcell",
            [
                [0.0, 0.0],
                [1.0 / 18.0, 1.0 / 18.0],
                [-7.0 / 27.0, 7.0 / 27.0],
            ],
        ),
    ];
    for (name, expected) in cases {
        let a = preset_connection(name, &[0.0, 0.0]);
        assert_close(&a, &expected, 1e-13, &format!("{name} A(0)"));
    }
}

#[test]
fn connections_match_the_reference_program() {
    let center = preset_with("serpenoid", |s| s.base_frame = BaseFrame::Center);
    let cases = [
        (
            "purcell A(0.5, -0.3)",
            preset_connection("purcell", &[0.5, -0.3]),
            [
                [0.0309951, 0.0258181],
                [0.0499102, 0.0504971],
                [-0.2595984, 0.2683278],
            ],
        ),
        (
            "serpenoid center A(1, 0.5)",
            center.connection(&[1.0, 0.5]).expect("A"),
            [
                [-0.00249549, 0.00056516],
                [0.0251299, 0.0000177],
                [-0.0000415, 0.1110305],
            ],
        ),
        (
            "piecewise A(1, 0.5)",
            preset_connection("piecewise", &[1.0, 0.5]),
            [
                [0.00293754, 0.00098361],
                [0.0204257, 0.0205517],
                [-0.0925106, 0.0942875],
            ],
        ),
    ];
    for (what, a, expected) in cases {
        assert_close(&a, &expected, 6e-8, what);
    }
}

#[test]
fn serpenoid_com_mean_straight_shape_is_symmetric() {
    // At α = 0 the com-mean frame coincides with the midpoint frame up to a
    // shape-dependent velocity; exact means give A_y,1 = 0 (the reference
    // program's 100-sample mean gives −2.53e-4).
    let a = preset_connection("serpenoid", &[0.0, 0.0]);
    assert!(a[(1, 0)].abs() < 1e-14, "A_y1 = {}", a[(1, 0)]);
    assert!(a[(0, 0)].abs() < 1e-14 && a[(0, 1)].abs() < 1e-14);
}

#[test]
fn constraint_curvature_at_the_straight_shape() {
    use geoswim_core::constraint_curvature;
    // reference program: Purcell DA(0,0) = (−0.0205761, 0, 0); piecewise (−1/384, 0, 0)
    let p = constraint_curvature(&System::preset("purcell").expect("preset"), &[0.0, 0.0])
        .expect("ccf")[0];
    assert!(
        (p.x + 0.0205761).abs() < 1e-7 && p.y.abs() < 1e-12 && p.z.abs() < 1e-12,
        "{p:?}"
    );
    // exactly −5/243 for the three-link swimmer
    assert!((p.x + 5.0 / 243.0).abs() < 1e-11, "{p:?}");
    let q = constraint_curvature(&System::preset("piecewise").expect("preset"), &[0.0, 0.0])
        .expect("ccf")[0];
    assert!(
        (q.x + 1.0 / 384.0).abs() < 1e-11 && q.y.abs() < 1e-12 && q.z.abs() < 1e-12,
        "{q:?}"
    );
}
