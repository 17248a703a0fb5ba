//! Shape spaces of more than two dimensions (issue 18): N-link chains against the
//! independent lumped-link model of `lumped_chain.rs`, simulated along m-D Fourier gaits.
use crate::common::{Rng, assert_matches_independent, lumped_purcell_a_and_m, preset_with};
use crate::lumped_chain::{fourier_path, lumped_chain_a_and_m, lumped_chain_rk4};
use geoswim_core::{CurvatureSpec, Gait, Simulation, SimulationSettings, System};

/// A chain of `n` equal links, drag ratio 2, base frame at the backbone's midpoint.
pub fn chain(n: usize) -> System {
    preset_with("purcell", |sp| {
        sp.curvature = CurvatureSpec::Links {
            lengths: vec![1.0; n],
        }
    })
}

/// The repository's example files (examples/systems/).
pub fn example(name: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/systems")
        .join(name)
}

/// The 3-D Fourier gait of examples/systems/four_link_gait.toml, as (mean, cos, sin).
pub fn four_link_gait() -> (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>) {
    (
        vec![0.0, 0.0, 0.0],
        vec![vec![0.8, 0.0], vec![0.0, 0.1], vec![-0.8, 0.0]],
        vec![vec![0.0, 0.1], vec![0.8, 0.0], vec![0.0, 0.0]],
    )
}

#[test]
fn lumped_chain_of_three_links_is_the_lumped_purcell_model() {
    let mut rng = Rng(5);
    for _ in 0..20 {
        let alpha = [rng.uniform(-2.0, 2.0), rng.uniform(-2.0, 2.0)];
        let (a, m) = lumped_chain_a_and_m(&alpha, 2.0);
        let (ap, mp) = lumped_purcell_a_and_m(alpha, 2.0);
        for r in 0..3 {
            for c in 0..2 {
                assert!((a[(r, c)] - ap[(r, c)]).abs() < 1e-14, "A {alpha:?}");
            }
        }
        for r in 0..2 {
            for c in 0..2 {
                assert!((m[(r, c)] - mp[(r, c)]).abs() < 1e-14, "M {alpha:?}");
            }
        }
    }
}

#[test]
fn n_link_chains_match_the_lumped_links() {
    let mut rng = Rng(18);
    for n in [4, 5, 6] {
        let s = chain(n);
        assert_eq!(s.n_shapes(), n - 1);
        for _ in 0..25 {
            let alpha: Vec<f64> = (0..n - 1).map(|_| rng.uniform(-2.0, 2.0)).collect();
            let p = s.evaluate(&alpha).expect("A, M");
            let (a, m) = lumped_chain_a_and_m(&alpha, 2.0);
            let da = (&p.connection - &a).abs().max();
            let dm = (&p.metric - &m).abs().max();
            assert!(da < 1e-12, "{n} links at {alpha:?}: |ΔA| = {da}");
            assert!(dm < 1e-12, "{n} links at {alpha:?}: |ΔM| = {dm}");
        }
    }
    // the example files are the same chains
    for (file, n) in [("four_link.toml", 4), ("five_link.toml", 5)] {
        let s = System::from_toml_file(&example(file)).expect("example system");
        let alpha: Vec<f64> = (0..n - 1).map(|i| 0.3 - 0.2 * i as f64).collect();
        let d = (s.connection(&alpha).expect("A") - chain(n).connection(&alpha).expect("A"))
            .abs()
            .max();
        assert!(d < 1e-15, "{file}: {d}");
    }
}

/// The Fourier gait (`mean`, `cos`, `sin`), its simulation by geoswim on `s` (tolerance
/// 1e-11) and the lumped chain of drag ratio 2 integrated by RK4 (2000 steps) along it.
fn simulated_and_lumped(
    s: &System,
    mean: Vec<f64>,
    cos: Vec<Vec<f64>>,
    sin: Vec<Vec<f64>>,
) -> (Gait, Simulation, ([f64; 3], f64)) {
    let lumped = lumped_chain_rk4(&|t| fourier_path(&mean, &cos, &sin, t), 2.0, 2000);
    let gait = Gait::Fourier { mean, cos, sin };
    let settings = SimulationSettings {
        tolerance: 1e-11,
        ..SimulationSettings::default()
    };
    let r = s.simulate(&gait, &settings).expect("simulate");
    (gait, r, lumped)
}

/// Issue 18's "done when": the four-link chain on a 3-D Fourier gait, simulated by geoswim
/// (Magnus steps on the spectral quadrature), against the lumped links integrated by RK4.
#[test]
fn four_link_chain_on_a_3d_fourier_gait_matches_the_lumped_model() {
    let (mean, cos, sin) = four_link_gait();
    let (gait, r, (g, cost)) = simulated_and_lumped(&chain(4), mean, cos, sin);
    assert!(r.converged);
    let d = r.displacement;
    eprintln!(
        "geoswim {:?} cost {}; lumped + RK4 {g:?} cost {cost}",
        [d.x, d.y, d.z],
        r.cost
    );
    assert_matches_independent(d.as_slice(), r.cost, (g, cost), 1e-6);
    // the gait moves the chain: not a vacuous agreement of zeros
    assert!(d.x.abs() > 1e-2, "{d:?}");
    // the example gait file is this gait
    let text = std::fs::read_to_string(example("four_link_gait.toml")).expect("gait file");
    let table: toml::Table = toml::from_str(&text).expect("TOML");
    let file: Gait = table["gait"].clone().try_into().expect("gait");
    assert_eq!(file, gait);
}

/// A circle of radius `r` in the plane (αᵢ, αⱼ) started at phase `phi`, sense `sense` = ±1.
fn plane_circle(m: usize, i: usize, j: usize, r: f64, phi: f64, sense: f64) -> Gait {
    let mut cos = vec![vec![0.0]; m];
    let mut sin = vec![vec![0.0]; m];
    // αᵢ = r cos(2πt + φ), αⱼ = sense · r sin(2πt + φ)
    cos[i][0] = r * phi.cos();
    sin[i][0] = -r * phi.sin();
    cos[j][0] = sense * r * phi.sin();
    sin[j][0] = sense * r * phi.cos();
    Gait::Fourier {
        mean: vec![0.0; m],
        cos,
        sin,
    }
}

fn exact_efficiency_x(s: &System, g: &Gait) -> f64 {
    let settings = SimulationSettings {
        tolerance: 1e-10,
        ..SimulationSettings::default()
    };
    let r = s.simulate(g, &settings).expect("simulate");
    r.displacement.x / r.cost
}

/// `optimize` for m = 3 (issue 18): the body-frame optimiser's optimum on the four-link chain
/// is a first-order point of the exact efficiency (checked by the adaptive simulator along
/// random directions, not by the optimiser's own fixed-step differences), beats the best
/// circle of every size and start phase in each coordinate plane, and its displacement is the
/// lumped model's.
#[test]
fn four_link_body_frame_optimum_beats_plane_circles_and_is_first_order() {
    use geoswim_core::{
        Direction, Objective, OptimizationStatus, OptimizeSettings, optimize_gait_body,
    };
    let s = chain(4);
    let ranges = vec![(-3.0, 3.0); 3];
    let settings = OptimizeSettings {
        order: 1,
        panels: 32,
        max_iterations: 100,
        gradient_tolerance: 1e-6,
        ..OptimizeSettings::default()
    };
    let best = optimize_gait_body(
        &s,
        &ranges,
        Objective::Efficiency,
        Direction::X,
        &settings,
        None,
    )
    .expect("optimise");
    eprintln!(
        "status {} after {} steps ({} evaluations), efficiency x {:.9} (fixed steps {:.9}), \
         relative gradient {:.2e}, bound active {}\ngait {:?}",
        best.status,
        best.iterations,
        best.evaluations,
        best.efficiency.x,
        best.objective_fixed_steps,
        best.relative_gradient,
        best.bound_active,
        best.gait
    );
    assert_eq!(best.status, OptimizationStatus::Converged);
    assert!(!best.bound_active);
    let e = best.efficiency.x;
    let sigma = best.sense;
    assert!(
        (e - best.objective_fixed_steps).abs() < 1e-6 * e.abs(),
        "fixed-step objective is exact to 1e-6"
    );
    assert!(
        best.history
            .windows(2)
            .all(|w| sigma * w[1] >= sigma * w[0] - 1e-15),
        "monotone"
    );
    // the seed (a travelling wave) is beaten
    assert!(
        sigma * e > sigma * best.history[0] + 1e-3,
        "{e} vs seed {}",
        best.history[0]
    );
    // first-order optimality of the exact efficiency, by central differences of the adaptive
    // simulation along random unit directions of the coefficients
    let p = geoswim_core::optimize_body::body_parameters(&best.gait, 3, 1).expect("params");
    let mut rng = Rng(7);
    let eps = 1e-3;
    for _ in 0..4 {
        let v: Vec<f64> = (0..p.len()).map(|_| rng.uniform(-1.0, 1.0)).collect();
        let norm = v.iter().map(|x| x * x).sum::<f64>().sqrt();
        let at = |t: f64| {
            let q: Vec<f64> = p.iter().zip(&v).map(|(a, b)| a + t * b / norm).collect();
            exact_efficiency_x(
                &s,
                &geoswim_core::optimize_body::body_gait(&q, 3, 1).expect("gait"),
            )
        };
        let slope = (at(eps) - at(-eps)) / (2.0 * eps);
        // relative to |J| per radian: a non-optimal point has slopes of order |J|
        assert!(
            slope.abs() < 1e-4 * e.abs(),
            "directional derivative {slope} (J = {e})"
        );
    }
    // beats the best circle of each coordinate plane (radius, start phase, sense)
    let mut best_circle = f64::NEG_INFINITY;
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        for r in [0.25, 0.5, 0.75, 1.0, 1.25, 1.5, 2.0, 2.5, 3.0] {
            for k in 0..8 {
                for sense in [1.0, -1.0] {
                    let phi = k as f64 * std::f64::consts::PI / 4.0;
                    let c = exact_efficiency_x(&s, &plane_circle(3, i, j, r, phi, sense));
                    best_circle = best_circle.max(sigma * c);
                }
            }
        }
    }
    eprintln!("best plane circle: efficiency x {best_circle:.9}");
    assert!(
        sigma * e > best_circle * 1.05,
        "{e} vs the best plane circle {best_circle}"
    );
    // the optimum's motion is the lumped model's
    let Gait::Fourier { mean, cos, sin } = best.gait.clone() else {
        panic!("Fourier gait")
    };
    let (g, cost) = lumped_chain_rk4(&|t| fourier_path(&mean, &cos, &sin, t), 2.0, 2000);
    assert_matches_independent(best.displacement.as_slice(), best.cost, (g, cost), 1e-6);
}

#[test]
fn the_optimiser_refuses_one_shape_variable_and_unconstrained_m_d() {
    use geoswim_core::{CostBudget, Direction, Objective, OptimizeSettings, optimize_gait_body};
    let two = chain(2);
    let e = optimize_gait_body(
        &two,
        &[(-1.0, 1.0)],
        Objective::Efficiency,
        Direction::X,
        &OptimizeSettings::default(),
        None,
    )
    .expect_err("m = 1");
    assert!(e.to_string().contains("scallop"), "{e}");
    let e = optimize_gait_body(
        &chain(4),
        &[(-1.0, 1.0); 3],
        Objective::Displacement,
        Direction::X,
        &OptimizeSettings {
            cost_budget: CostBudget::Unconstrained,
            ..OptimizeSettings::default()
        },
        None,
    )
    .expect_err("unconstrained");
    assert!(
        e.to_string().contains("2 shape variables") && e.to_string().contains("has 3"),
        "{e}"
    );
}

/// The CCF of an m-D shape space, one twist per pair (i, j), i < j, in lexicographic order,
/// is the small-loop limit in that coordinate plane: a counter-clockwise circle of radius ε
/// about α₀ in the plane (αᵢ, αⱼ) moves the body by π ε² DA_ij(α₀) + O(ε³) (docs/physics.md §4).
#[test]
fn small_loop_identity_holds_in_every_coordinate_plane_of_the_four_link_chain() {
    let s = chain(4);
    let a0 = [0.3, -0.2, 0.4];
    let ccf = geoswim_core::constraint_curvature(&s, &a0).expect("CCF");
    assert_eq!(ccf.len(), 3);
    let settings = SimulationSettings {
        tolerance: 1e-14,
        ..SimulationSettings::default()
    };
    for (k, (i, j)) in [(0, 1), (0, 2), (1, 2)].into_iter().enumerate() {
        let mut errors = Vec::new();
        for eps in [2e-2, 1e-2] {
            let mut cos = vec![vec![0.0]; 3];
            let mut sin = vec![vec![0.0]; 3];
            cos[i][0] = eps;
            sin[j][0] = eps;
            let gait = Gait::Fourier {
                mean: a0.to_vec(),
                cos,
                sin,
            };
            let d = s.simulate(&gait, &settings).expect("simulate").displacement;
            let area = std::f64::consts::PI * eps * eps;
            let err = (d / area - ccf[k]).abs().max();
            errors.push(err);
        }
        eprintln!(
            "pair ({}, {}): DA = {:?}, errors {errors:?}",
            i + 1,
            j + 1,
            ccf[k]
        );
        // the error of g/(π ε²) is O(ε): it halves with ε and is small against DA
        assert!(
            errors[1] < 0.6 * errors[0] + 1e-9,
            "pair ({i}, {j}): {errors:?}"
        );
        assert!(
            errors[1] < 2e-2 * ccf[k].abs().max(),
            "pair ({i}, {j}): {errors:?} vs {:?}",
            ccf[k]
        );
    }
}

/// The other example systems: the five-link chain on a 4-D Fourier gait against the lumped
/// links, and the three-mode serpenoid, whose first two modes are the serpenoid preset.
#[test]
fn five_link_and_three_mode_examples() {
    let s = System::from_toml_file(&example("five_link.toml")).expect("five-link");
    assert_eq!(s.n_shapes(), 4);
    let mean = vec![0.1, 0.0, -0.1, 0.0];
    let cos = vec![vec![0.7], vec![0.0], vec![-0.7], vec![0.0]];
    let sin = vec![vec![0.0], vec![0.7], vec![0.0], vec![-0.7]];
    let (_, r, (g, cost)) = simulated_and_lumped(&s, mean, cos, sin);
    eprintln!("five links: geoswim {:?}, lumped {g:?}", r.displacement);
    assert_matches_independent(r.displacement.as_slice(), r.cost, (g, cost), 1e-6);
    assert!(r.displacement.xy().norm() > 1e-2);
    let s3 = System::from_toml_file(&example("serpenoid3.toml")).expect("serpenoid3");
    assert_eq!(s3.n_shapes(), 3);
    let a3 = s3.connection(&[1.0, 0.5, 0.0]).expect("A");
    let a2 = System::preset("serpenoid")
        .expect("preset")
        .connection(&[1.0, 0.5])
        .expect("A");
    assert!((a3.columns(0, 2).into_owned() - a2).abs().max() < 1e-13);
    // three constant-curvature segments bent alike are the two-segment preset bent alike: the
    // same arc, moving the same way along the diagonal (A₃·(1, 1, 1) = A₂·(1, 1))
    let p3 = System::from_toml_file(&example("piecewise3.toml")).expect("piecewise3");
    assert_eq!(p3.n_shapes(), 3);
    let p2 = System::preset("piecewise").expect("preset");
    for k in [0.5, -1.5, 3.0] {
        let v3 = p3.connection(&[k, k, k]).expect("A") * nalgebra::DVector::from_vec(vec![1.0; 3]);
        let v2 = p2.connection(&[k, k]).expect("A") * nalgebra::DVector::from_vec(vec![1.0; 2]);
        assert!((v3 - v2).abs().max() < 1e-12, "κ = {k}: {v3} vs {v2}");
    }
}

/// `displacement` for m = 3: the gait is held to the seed's metric length and moves further
/// than the seed along x.
#[test]
fn four_link_displacement_at_the_seed_cost() {
    use geoswim_core::{BodyGaitOptimizer, Direction, Objective, OptimizeSettings};
    let s = chain(4);
    let settings = OptimizeSettings {
        order: 1,
        panels: 32,
        max_iterations: 40,
        ..OptimizeSettings::default()
    };
    let opt = BodyGaitOptimizer::new(
        &s,
        &[(-3.0, 3.0); 3],
        Objective::Displacement,
        Direction::X,
        &settings,
    )
    .expect("optimiser");
    let seed = opt.default_seed();
    let seed_run = s
        .simulate(&seed, &SimulationSettings::default())
        .expect("seed");
    let best = opt.run(None).expect("optimise");
    eprintln!(
        "seed x {} cost {}; optimum x {} cost {} ({}, {} steps)",
        seed_run.displacement.x,
        seed_run.cost,
        best.displacement.x,
        best.cost,
        best.status,
        best.iterations
    );
    let budget = best.cost_budget.expect("budget");
    assert!(
        (budget - seed_run.cost).abs() < 1e-6 * budget,
        "the seed's cost"
    );
    assert!(
        (best.cost - budget).abs() < 1e-6 * budget,
        "{} vs {budget}",
        best.cost
    );
    assert!(
        best.sense * best.displacement.x > best.sense * seed_run.displacement.x * 1.2,
        "{} vs seed {}",
        best.displacement.x,
        seed_run.displacement.x
    );
}
