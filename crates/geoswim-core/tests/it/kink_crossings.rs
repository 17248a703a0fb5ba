//! Simulation across the planes where the connection jumps: the piecewise
//! swimmer with `absolute` elongation (λ = 1 + b|αᵢ| on segment i, so
//! λ′ = b sign αᵢ and A jumps across αᵢ = 0). The integrator splits every step
//! at the gait's crossings; these tests fail when it does not (a jump costs
//! O(h) per crossing: the step doubling then ends at `max_steps` with an error
//! of ~1e-6 instead of converging to 1e-10).
use std::f64::consts::PI;

use geoswim_core::se2::{coordinates, pose};
use geoswim_core::{
    Elongation, Gait, OptimalCoordinates, SimulationSettings, System, SystemSpec, simulate_with,
};

fn kinked() -> System {
    let mut spec = SystemSpec::preset("piecewise").expect("preset");
    spec.elongation = Elongation::Absolute { b: 0.3 };
    System::new(spec).expect("system")
}

/// The circle of `center`, `radius` started at phase t₀: α(t + t₀).
fn shifted_circle(center: [f64; 2], radius: f64, t0: f64) -> Gait {
    let (s, c) = (2.0 * PI * t0).sin_cos();
    Gait::Fourier {
        mean: center.to_vec(),
        cos: vec![vec![radius * c], vec![radius * s]],
        sin: vec![vec![-radius * s], vec![radius * c]],
    }
}

#[test]
fn the_system_reports_its_jump_planes() {
    let planes = kinked().kink_planes();
    assert_eq!(planes, vec![(0, 0.0), (1, 0.0)]);
}

#[test]
fn crossing_a_jump_plane_converges_and_a_phase_shift_only_conjugates() {
    let system = kinked();
    // crosses α₁ = 0 and α₂ = 0 at times that are no step boundary
    let (center, radius) = ([0.7, -0.4], 2.0);
    let settings = SimulationSettings {
        tolerance: 1e-10,
        trajectory_samples: 8,
        ..SimulationSettings::default()
    };
    let base = system
        .simulate(&shifted_circle(center, radius, 0.0), &settings)
        .expect("sim");
    assert!(
        base.converged && base.steps_per_period <= 8192,
        "steps {} error {:e}",
        base.steps_per_period,
        base.error_estimate
    );
    // α(t + t₀), t₀ = 3/8: the same path, so the same cost and BVI (∫ξ dt of a
    // periodic ξ), and the net motion conjugated by the pose h(t₀) reached at t₀
    let t0 = 0.375;
    let shifted = system
        .simulate(&shifted_circle(center, radius, t0), &settings)
        .expect("sim");
    assert!(shifted.converged);
    assert!((shifted.cost - base.cost).abs() < 1e-9, "cost");
    assert!((shifted.bvi - base.bvi).norm() < 1e-9, "bvi");
    let s = base.trajectory[3];
    assert!((s[0] - t0).abs() < 1e-15);
    let h = pose(s[1], s[2], s[3]);
    let expected = coordinates(&(h.inverse() * base.pose * h));
    let got = shifted.displacement;
    assert!(
        (got - expected).norm() < 1e-9,
        "{got:?} vs {expected:?} (|g| = {:e})",
        base.displacement.norm()
    );
}

#[test]
fn optimal_coordinates_split_at_the_same_planes() {
    let system = kinked();
    let coords = OptimalCoordinates::new(&system, 21, &system.default_range()).expect("coords");
    let settings = SimulationSettings {
        tolerance: 1e-10,
        ..SimulationSettings::default()
    };
    let gait = shifted_circle([0.3, 0.2], 2.5, 0.1);
    let sim = simulate_with(&coords, &gait, &settings).expect("sim");
    assert!(
        sim.converged,
        "steps {} error {:e}",
        sim.steps_per_period, sim.error_estimate
    );
    // same path in body coordinates: same cost (the metric does not depend on the frame)
    let body = system.simulate(&gait, &settings).expect("sim");
    assert!((sim.cost - body.cost).abs() < 1e-9);
}

/// The kink convention (docs/physics.md §8.1): λ'(0) = b·sign(0) = 0, so on a kink plane A is
/// the mean of its one-sided limits, and at α = 0 of the piecewise swimmer A_x1 = A_x2 = 0 by
/// the head–tail symmetry (the one-sided limits are ±0.025 for b = 0.2).
#[test]
fn on_a_kink_plane_a_and_the_ccf_are_the_means_of_their_one_sided_limits() {
    use geoswim_core::ccf::beside;
    let mut spec = SystemSpec::preset("piecewise").expect("preset");
    spec.elongation = Elongation::Absolute { b: 0.2 };
    let s = System::new(spec).expect("system");
    let a0 = s.connection(&[0.0, 0.0]).expect("A");
    assert!(a0[(0, 0)].abs() < 1e-15 && a0[(0, 1)].abs() < 1e-15, "{a0}");
    let mut mean = a0.clone() * 0.0;
    for (s1, s2) in [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)] {
        let side = s
            .connection(&[beside(0.0, s1), beside(0.0, s2)])
            .expect("A");
        // a one-sided limit: the value just off the plane, far from the mean in A_x
        let near = s.connection(&[s1 * 1e-9, s2 * 1e-9]).expect("A");
        assert!((&side - &near).abs().max() < 1e-9, "{side}{near}");
        assert!(
            (side[(0, 0)].abs() - 0.025).abs() < 1e-3,
            "one-sided A_x1 = {}",
            side[(0, 0)]
        );
        mean += side * 0.25;
    }
    assert!((&mean - &a0).abs().max() < 1e-15, "{mean}{a0}");
    // the −0.0 of a grid line is the same plane
    assert_eq!(s.connection(&[-0.0, 0.0]).expect("A"), a0);
    // one plane (α₁ = 0) at α₂ = 0.7: A and the CCF are the two-sided means
    let on = s.connection(&[0.0, 0.7]).expect("A");
    let plus = s.connection(&[beside(0.0, 1.0), 0.7]).expect("A");
    let minus = s.connection(&[beside(0.0, -1.0), 0.7]).expect("A");
    assert!((&on - (&plus + &minus) * 0.5).abs().max() < 1e-15);
    assert!(
        (&plus - &minus).abs().max() > 1e-3,
        "A jumps across the plane"
    );
    let ccf = |a: [f64; 2]| geoswim_core::constraint_curvature(&s, &a).expect("ccf")[0];
    let (c_on, c_plus, c_minus) = (
        ccf([0.0, 0.7]),
        ccf([beside(0.0, 1.0), 0.7]),
        ccf([beside(0.0, -1.0), 0.7]),
    );
    assert!(
        (c_on - (c_plus + c_minus) * 0.5).norm() < 1e-12,
        "{c_on} {c_plus} {c_minus}"
    );
    // the one-sided CCFs are those of shapes a little way off the plane (one-sided stencils)
    let c_near = ccf([1e-6, 0.7]);
    assert!(
        (c_plus - c_near).norm() < 1e-4 * c_near.norm().max(1.0),
        "{c_plus} {c_near}"
    );
    // the symmetric field: head–tail symmetry A_x1(α₁, α₂) = A_x2(−α₂, −α₁) holds on the planes too
    for (a1, a2) in [(0.0, 0.7), (0.0, -1.3), (0.0, 0.0)] {
        let p = s.connection(&[a1, a2]).expect("A");
        let q = s.connection(&[-a2, -a1]).expect("A");
        assert!(
            (p[(0, 0)] - q[(0, 1)]).abs() < 1e-13,
            "({a1}, {a2}): {p}{q}"
        );
    }
}
