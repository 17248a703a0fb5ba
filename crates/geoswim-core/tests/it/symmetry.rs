//! Symmetries of the Purcell swimmer and of the continuous presets.
use crate::common;
use common::*;
use geoswim_core::System;
use nalgebra::Matrix3xX;

/// The head–tail exchange: `a` = A(α₁, α₂) and `swap` = A(−α₂, −α₁) have A_x1 = A_x2,
/// A_y1 = A_y2 and A_θ1 = −A_θ2.
fn assert_head_tail_exchange(a: &Matrix3xX<f64>, swap: &Matrix3xX<f64>) {
    assert!(
        (a[(0, 0)] - swap[(0, 1)]).abs() < 1e-10,
        "A_x1(α1,α2) = A_x2(−α2,−α1)"
    );
    assert!(
        (a[(1, 0)] - swap[(1, 1)]).abs() < 1e-10,
        "A_y1(α1,α2) = A_y2(−α2,−α1)"
    );
    assert!(
        (a[(2, 0)] + swap[(2, 1)]).abs() < 1e-10,
        "A_θ1(α1,α2) = −A_θ2(−α2,−α1)"
    );
}

#[test]
fn purcell_symmetries_at_random_shapes() {
    let s = System::preset("purcell").expect("preset");
    let mut rng = Rng(7);
    for _ in 0..200 {
        let (a1, a2) = (rng.uniform(-2.5, 2.5), rng.uniform(-2.5, 2.5));
        let a = s.connection(&[a1, a2]).expect("A");
        let neg = s.connection(&[-a1, -a2]).expect("A");
        let swap = s.connection(&[-a2, -a1]).expect("A");
        for c in 0..2 {
            // A_x is odd under α → −α (A_y and A_θ are even)
            assert!(
                (a[(0, c)] + neg[(0, c)]).abs() < 1e-10,
                "A_x odd at ({a1}, {a2})"
            );
            assert!((a[(1, c)] - neg[(1, c)]).abs() < 1e-10);
            assert!((a[(2, c)] - neg[(2, c)]).abs() < 1e-10);
        }
        assert_head_tail_exchange(&a, &swap);
    }
}

#[test]
fn piecewise_has_the_same_symmetries() {
    let s = System::preset("piecewise").expect("preset");
    let mut rng = Rng(11);
    for _ in 0..100 {
        let (a1, a2) = (rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0));
        let a = s.connection(&[a1, a2]).expect("A");
        let swap = s.connection(&[-a2, -a1]).expect("A");
        assert_head_tail_exchange(&a, &swap);
    }
}

#[test]
fn metric_is_symmetric_positive_definite() {
    let mut rng = Rng(3);
    for name in ["purcell", "serpenoid", "piecewise"] {
        let s = System::preset(name).expect("preset");
        let (lo, hi) = s.default_range()[0];
        for _ in 0..50 {
            let alpha = [rng.uniform(lo, hi), rng.uniform(lo, hi)];
            let m = s.metric(&alpha).expect("M");
            assert_eq!(m, m.transpose());
            let eig = m.clone().symmetric_eigenvalues();
            assert!(
                eig.min() > 0.0,
                "{name} M not positive definite at {alpha:?}: {m}"
            );
        }
    }
}
