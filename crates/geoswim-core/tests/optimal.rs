//! Minimum-perturbation coordinates.
mod common;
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
