//! Minimum-perturbation coordinates.
use geoswim_core::se2::coordinates;
use geoswim_core::{Gait, OptimalCoordinates, SimulationSettings, System, simulate_with};
use std::f64::consts::PI;

fn purcell_coords(n: usize) -> (System, OptimalCoordinates) {
    let s = System::preset("purcell").expect("preset");
    let oc = OptimalCoordinates::new(&s, n, &[(-2.0, 2.0), (-2.0, 2.0)]).expect("coords");
    (s, oc)
}

#[test]
fn beta_is_the_identity_at_the_reference_shape() {
    let (_, oc) = purcell_coords(21);
    let (pose, _) = oc.beta(&[0.0, 0.0]).expect("beta");
    assert!(
        coordinates(&pose).norm() < 1e-13,
        "{:?}",
        coordinates(&pose)
    );
}

#[test]
fn optimal_displacement_is_the_conjugated_body_displacement() {
    let (s, oc) = purcell_coords(25);
    let settings = SimulationSettings::default();
    for (center, radius) in [([0.0, 0.0], 1.0), ([0.3, -0.4], 0.7), ([-0.5, 0.5], 1.2)] {
        let gait = Gait::circle(center, radius);
        let body = s.simulate(&gait, &settings).expect("body");
        let opt = simulate_with(&oc, &gait, &settings).expect("optimal");
        let (b0, _) = oc.beta(&gait.sample(0.0).0).expect("beta");
        let expected = coordinates(&(b0.inverse() * body.pose * b0));
        let d = (opt.displacement - expected).norm();
        assert!(
            d < 1e-9,
            "{center:?} r={radius}: {:?} vs {expected:?} ({d:e})",
            opt.displacement
        );
        assert!(
            (opt.cost - body.cost).abs() < 1e-10,
            "the metric does not depend on the frame"
        );
    }
}

#[test]
fn optimal_coordinates_shrink_every_row_of_the_connection() {
    for (name, range) in [("purcell", 2.5), ("piecewise", 4.0), ("serpenoid", 10.0)] {
        let s = System::preset(name).expect("preset");
        let oc =
            OptimalCoordinates::new(&s, 21, &[(-range, range), (-range, range)]).expect("coords");
        let mut norm_body = [0.0; 3];
        let mut norm_opt = [0.0; 3];
        let k = 30;
        for i in 0..k {
            for j in 0..k {
                let a = [
                    -range + 2.0 * range * (i as f64 + 0.5) / k as f64,
                    -range + 2.0 * range * (j as f64 + 0.5) / k as f64,
                ];
                let body = s.connection(&a).expect("A");
                let opt = oc.connection(&a).expect("A_opt");
                for r in 0..3 {
                    norm_body[r] += body.row(r).norm_squared();
                    norm_opt[r] += opt.row(r).norm_squared();
                }
            }
        }
        for r in 0..3 {
            assert!(
                norm_opt[r] < norm_body[r],
                "{name} row {r}: {} ≥ {}",
                norm_opt[r],
                norm_body[r]
            );
        }
        // the whole connection gets smaller by a clear margin
        let (sb, so): (f64, f64) = (norm_body.iter().sum(), norm_opt.iter().sum());
        assert!(so < 0.8 * sb, "{name}: {so} vs {sb}");
    }
}

#[test]
fn shapes_outside_the_domain_are_refused() {
    let (_, oc) = purcell_coords(11);
    let e = oc.connection(&[2.5, 0.0]).expect_err("outside");
    assert!(e.to_string().contains("outside the domain"), "{e}");
    let s = System::preset("purcell").expect("preset");
    assert!(OptimalCoordinates::new(&s, 2, &[(-1.0, 1.0), (-1.0, 1.0)]).is_err());
    assert!(OptimalCoordinates::new(&s, 11, &[(1.0, -1.0), (-1.0, 1.0)]).is_err());
    let _ = PI;
}

#[test]
fn corrected_bvi_predicts_displacement_better_than_the_plain_bvi() {
    let s = System::preset("purcell").expect("preset");
    let oc = OptimalCoordinates::new(&s, 31, &[(-2.0 * PI, 2.0 * PI), (-2.0 * PI, 2.0 * PI)])
        .expect("coords");
    let settings = SimulationSettings::default();
    for radius in [0.25, 0.5, 0.75, 1.0] {
        let gait = Gait::circle([0.0, 0.0], radius);
        let r = geoswim_core::analyze_gait(&s, &oc, &gait, &settings).expect("report");
        let err_cbvi = (r.cbvi - r.optimal.displacement).norm();
        let err_bvi = (r.body.bvi - r.body.displacement).norm();
        assert!(
            err_cbvi < err_bvi,
            "r={radius}: cBVI error {err_cbvi:e} vs BVI error {err_bvi:e}"
        );
        assert!(
            err_cbvi < 0.1 * r.optimal.displacement.norm(),
            "r={radius}: {:?} vs {:?}",
            r.cbvi,
            r.optimal.displacement
        );
        assert!((r.efficiency - r.optimal.displacement / r.body.cost).norm() < 1e-15);
    }
}

#[test]
fn corrected_bvi_of_a_small_loop_is_area_times_ccf() {
    let (_, oc) = purcell_coords(31);
    let (c, eps) = ([0.4, -0.3], 0.05);
    let cbvi = oc.corrected_bvi(&Gait::circle(c, eps)).expect("cbvi");
    let expected = oc.ccf(&c).expect("ccf") * (PI * eps * eps);
    assert!(
        (cbvi - expected).norm() < 1e-3 * expected.norm() + 1e-9,
        "{cbvi:?} vs {expected:?}"
    );
    // clockwise: the sign flips; a retraced path encloses nothing
    let back = oc
        .corrected_bvi(&Gait::circle(c, eps).reversed())
        .expect("cbvi");
    assert!((back + cbvi).norm() < 1e-12);
    let line = Gait::Fourier {
        mean: vec![0.0, 0.0],
        cos: vec![vec![1.0], vec![0.5]],
        sin: vec![vec![0.0], vec![0.0]],
    };
    assert!(oc.corrected_bvi(&line).expect("cbvi").norm() < 1e-12);
    // a gait leaving the domain is an error naming the phase
    let e = oc
        .corrected_bvi(&Gait::circle([0.0, 0.0], 3.0))
        .expect_err("outside");
    assert!(e.to_string().contains("along the gait at t ="), "{e}");
}

/// Winding number of a closed polygon around p.
fn winding(poly: &[[f64; 2]], p: [f64; 2]) -> f64 {
    let mut total = 0.0;
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let (ua, ub) = (
            (a[1] - p[1]).atan2(a[0] - p[0]),
            (b[1] - p[1]).atan2(b[0] - p[0]),
        );
        let mut d = ub - ua;
        if d > PI {
            d -= 2.0 * PI;
        } else if d < -PI {
            d += 2.0 * PI;
        }
        total += d;
    }
    (total / (2.0 * PI)).round()
}

#[test]
fn corrected_bvi_of_non_convex_and_self_crossing_gaits_matches_a_winding_number_sum() {
    let (_, oc) = purcell_coords(31);
    let gaits = [
        // figure eight: two lobes of opposite orientation
        Gait::Fourier {
            mean: vec![0.2, 0.1],
            cos: vec![vec![0.0, 0.0], vec![0.0, 0.0]],
            sin: vec![vec![1.2, 0.0], vec![0.0, 0.6]],
        },
        // a bean (non-convex, counter-clockwise)
        Gait::Fourier {
            mean: vec![0.0, 0.0],
            cos: vec![vec![1.0, 0.3], vec![0.0, 0.0]],
            sin: vec![vec![0.0, 0.0], vec![1.0, 0.4]],
        },
    ];
    for gait in &gaits {
        let cbvi = oc.corrected_bvi(gait).expect("cbvi");
        let poly: Vec<[f64; 2]> = (0..2000)
            .map(|k| {
                let a = gait.sample(k as f64 / 2000.0).0;
                [a[0], a[1]]
            })
            .collect();
        let (lo, hi, k) = (-1.99, 1.99, 100);
        let h = (hi - lo) / k as f64;
        let mut brute = nalgebra::Vector3::zeros();
        for i in 0..k {
            for j in 0..k {
                let p = [lo + (i as f64 + 0.5) * h, lo + (j as f64 + 0.5) * h];
                let w = winding(&poly, p);
                if w != 0.0 {
                    brute += oc.ccf(&p).expect("ccf") * (w * h * h);
                }
            }
        }
        let d = (cbvi - brute).norm();
        assert!(
            d < 0.03 * brute.norm().max(cbvi.norm()),
            "{cbvi:?} vs {brute:?}"
        );
    }
}
