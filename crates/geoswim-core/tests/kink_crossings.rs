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
