//! Curvature-coupled elongation (thesis §3.2).
use crate::common;
use common::*;
use geoswim_core::{BaseFrame, Elongation, System, TabulatedStretch};

#[test]
fn zero_coefficient_reproduces_the_inextensible_system_exactly() {
    let mut rng = Rng(17);
    for name in ["serpenoid", "piecewise"] {
        let plain = System::preset(name).expect("preset");
        for e in [
            Elongation::Quadratic { b: 0.0 },
            Elongation::Absolute { b: 0.0 },
        ] {
            let s = preset_with(name, |s| s.elongation = e.clone());
            for _ in 0..10 {
                let alpha = [rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0)];
                let (p, q) = (
                    plain.evaluate(&alpha).expect("A"),
                    s.evaluate(&alpha).expect("A"),
                );
                assert_eq!(p.connection, q.connection, "{name} {e}");
                assert_eq!(p.metric, q.metric);
            }
        }
    }
}

#[test]
fn piecewise_total_length_is_the_sum_of_stretched_halves() {
    let mut rng = Rng(19);
    for b in [0.01, 0.05, 0.101] {
        let s = preset_with("piecewise", |s| s.elongation = Elongation::Quadratic { b });
        for _ in 0..10 {
            let (a1, a2) = (rng.uniform(-5.0, 5.0), rng.uniform(-5.0, 5.0));
            let l = s.total_length(&[a1, a2]).expect("length");
            let expected = 0.5 * (1.0 + b * a1 * a1) + 0.5 * (1.0 + b * a2 * a2);
            assert!((l - expected).abs() < 1e-14, "b={b}: {l} vs {expected}");
        }
    }
    let s = preset_with("piecewise", |s| {
        s.elongation = Elongation::Absolute { b: 0.3 }
    });
    let l = s.total_length(&[-2.0, 3.0]).expect("length");
    assert!((l - (0.5 * (1.0 + 0.3 * 2.0) + 0.5 * (1.0 + 0.3 * 3.0))).abs() < 1e-14);
}

#[test]
fn serpenoid_total_length_matches_an_independent_integral() {
    // ∫ (1 + b κ²) du with κ = a cos 2πu + c sin 2πu is 1 + b (a² + c²) / 2.
    let b = 0.07;
    let s = preset_with("serpenoid", |s| s.elongation = Elongation::Quadratic { b });
    let l = s.total_length(&[3.0, -4.0]).expect("length");
    assert!((l - (1.0 + b * 25.0 / 2.0)).abs() < 1e-13);
}

#[test]
fn stretching_changes_the_connection() {
    // A non-trivial elongation must change A (guards against λ being ignored).
    let plain = System::preset("piecewise")
        .expect("preset")
        .connection(&[2.0, -1.0])
        .expect("A");
    let soft = preset_with("piecewise", |s| {
        s.elongation = Elongation::Quadratic { b: 0.05 }
    })
    .connection(&[2.0, -1.0])
    .expect("A");
    assert!(max_abs_diff(&plain, &soft) > 1e-3);
}

#[test]
fn tabulated_curve_reproduces_the_quadratic_law_it_samples() {
    // A dense table of 1 + bκ² should give A close to the analytic quadratic law.
    let b = 0.05;
    let knots: Vec<f64> = (0..=400).map(|i| -6.0 + 12.0 * i as f64 / 400.0).collect();
    let stretch: Vec<f64> = knots.iter().map(|k| 1.0 + b * k * k).collect();
    let tab = TabulatedStretch::new(knots, stretch).expect("table");
    for name in ["piecewise", "serpenoid"] {
        let exact = preset_with(name, |s| s.elongation = Elongation::Quadratic { b });
        let table = preset_with(name, |s| s.elongation = Elongation::Tabulated(tab.clone()));
        let alpha = [2.5, -1.5];
        let d = max_abs_diff(
            &exact.connection(&alpha).expect("A"),
            &table.connection(&alpha).expect("A"),
        );
        assert!(d < 1e-5, "{name}: {d}");
    }
    // outside the table: a clear error naming the curvature
    let table = preset_with("piecewise", |s| {
        s.elongation = Elongation::Tabulated(tab.clone())
    });
    let err = table
        .connection(&[7.0, 0.0])
        .expect_err("outside the table")
        .to_string();
    assert!(err.contains("κ = 7") && err.contains("tabulated"), "{err}");
}

#[test]
fn frame_change_preserves_displacement_up_to_conjugation() {
    // A closed gait from α₀: g_F = F(α₀)⁻¹ g F(α₀).
    use geoswim_core::se2::coordinates;
    use std::f64::consts::PI;
    let systems = [
        ("serpenoid", Elongation::None, 6.0, [0.3, -0.2]),
        (
            "serpenoid",
            Elongation::Quadratic { b: 0.03 },
            4.0,
            [0.3, -0.2],
        ),
        // away from the kinks of |κ| at α₁ = 0 and α₂ = 0
        (
            "piecewise",
            Elongation::Absolute { b: 0.2 },
            2.0,
            [2.5, 2.5],
        ),
        (
            "piecewise",
            Elongation::Quadratic { b: 0.05 },
            3.0,
            [0.3, -0.2],
        ),
        ("purcell", Elongation::None, 1.0, [0.3, -0.2]),
    ];
    for (name, e, radius, c0) in systems {
        let center = preset_with(name, |s| {
            s.elongation = e.clone();
            s.base_frame = BaseFrame::Center;
        });
        let circle = |t: f64| {
            let (s, c) = (2.0 * PI * t).sin_cos();
            (
                vec![c0[0] + radius * c, c0[1] + radius * s],
                vec![-2.0 * PI * radius * s, 2.0 * PI * radius * c],
            )
        };
        let g = center
            .displacement_along(circle, 0.0, 1.0, 400)
            .expect("gait");
        for frame in [BaseFrame::ComMean, BaseFrame::Head, BaseFrame::Tail] {
            let other = center.modified(|s| s.base_frame = frame).expect("system");
            let g_f = other
                .displacement_along(circle, 0.0, 1.0, 400)
                .expect("gait");
            let f0 = center
                .evaluate_in(&circle(0.0).0, frame)
                .expect("frame")
                .frame_pose();
            let expected = f0.inverse() * g * f0;
            let d = (coordinates(&g_f) - coordinates(&expected)).norm();
            assert!(
                d < 1e-9,
                "{name} {e} {frame}: {:?} vs {:?}",
                coordinates(&g_f),
                coordinates(&expected)
            );
            // the length of the net translation is frame independent only up to the lever arm;
            // the rotation is frame independent
            assert!((g_f.rotation.angle() - g.rotation.angle()).abs() < 1e-9);
        }
    }
}
