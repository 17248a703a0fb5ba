//! Closed forms at the straight shape and values from the reference program.
use crate::common;
use common::*;
use geoswim_core::{BaseFrame, System};

#[test]
fn piecewise_straight_shape_closed_form() {
    let a = System::preset("piecewise")
        .expect("preset")
        .connection(&[0.0, 0.0])
        .expect("A");
    assert_close(
        &a,
        &[
            [0.0, 0.0],
            [1.0 / 48.0, 1.0 / 48.0],
            [-3.0 / 32.0, 3.0 / 32.0],
        ],
        1e-13,
        "piecewise A(0)",
    );
}

#[test]
fn purcell_straight_shape_closed_form() {
    let a = System::preset("purcell")
        .expect("preset")
        .connection(&[0.0, 0.0])
        .expect("A");
    assert_close(
        &a,
        &[
            [0.0, 0.0],
            [1.0 / 18.0, 1.0 / 18.0],
            [-7.0 / 27.0, 7.0 / 27.0],
        ],
        1e-13,
        "purcell A(0)",
    );
}

#[test]
fn purcell_matches_reference_program() {
    let a = System::preset("purcell")
        .expect("preset")
        .connection(&[0.5, -0.3])
        .expect("A");
    let expected = [
        [0.0309951, 0.0258181],
        [0.0499102, 0.0504971],
        [-0.2595984, 0.2683278],
    ];
    assert_close(&a, &expected, 6e-8, "purcell A(0.5, -0.3)");
}

#[test]
fn serpenoid_center_frame_matches_reference_program() {
    let s = preset_with("serpenoid", |s| s.base_frame = BaseFrame::Center);
    let a = s.connection(&[1.0, 0.5]).expect("A");
    let expected = [
        [-0.00249549, 0.00056516],
        [0.0251299, 0.0000177],
        [-0.0000415, 0.1110305],
    ];
    assert_close(&a, &expected, 6e-8, "serpenoid center A(1, 0.5)");
}

#[test]
fn piecewise_matches_reference_program() {
    let a = System::preset("piecewise")
        .expect("preset")
        .connection(&[1.0, 0.5])
        .expect("A");
    let expected = [
        [0.00293754, 0.00098361],
        [0.0204257, 0.0205517],
        [-0.0925106, 0.0942875],
    ];
    assert_close(&a, &expected, 6e-8, "piecewise A(1, 0.5)");
}

#[test]
fn serpenoid_com_mean_straight_shape_is_symmetric() {
    // At α = 0 the com-mean frame coincides with the midpoint frame up to a
    // shape-dependent velocity; exact means give A_y,1 = 0 (the reference
    // program's 100-sample mean gives −2.53e-4).
    let a = System::preset("serpenoid")
        .expect("preset")
        .connection(&[0.0, 0.0])
        .expect("A");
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
