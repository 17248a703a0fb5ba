//! The gait optimiser: gradients against differences, optimality of the
//! returned gaits, a coarse search over circles and ellipses, and its errors.
use std::f64::consts::{FRAC_PI_4, PI};
use std::sync::OnceLock;

use geoswim_core::optimize::{fourier_gait, fourier_parameters};
use geoswim_core::{
    Direction, Error, Gait, GaitOptimizer, HessianModel, Objective, OptimalCoordinates,
    OptimizationStatus, OptimizeSettings, SimulationSettings, System, optimize_gait, simulate_with,
};
use rayon::prelude::*;

use crate::common;

/// Purcell over [−2π, 2π]² on 31 nodes, shared by the tests of this file.
fn purcell() -> &'static OptimalCoordinates {
    static C: OnceLock<OptimalCoordinates> = OnceLock::new();
    C.get_or_init(|| {
        let s = System::preset("purcell").expect("preset");
        OptimalCoordinates::new(&s, 31, &[(-2.0 * PI, 2.0 * PI); 2]).expect("coords")
    })
}

/// The serpenoid over [−12, 12]² on 25 nodes.
fn serpenoid() -> &'static OptimalCoordinates {
    static C: OnceLock<OptimalCoordinates> = OnceLock::new();
    C.get_or_init(|| {
        let s = System::preset("serpenoid").expect("preset");
        OptimalCoordinates::new(&s, 25, &[(-12.0, 12.0); 2]).expect("coords")
    })
}

fn optimizer(
    coords: &OptimalCoordinates,
    objective: Objective,
    direction: Direction,
    panels: usize,
) -> GaitOptimizer<'_> {
    let settings = OptimizeSettings {
        panels,
        ..OptimizeSettings::default()
    };
    GaitOptimizer::new(coords, objective, direction, &settings).expect("optimizer")
}

/// A lopsided order-3 gait well inside the Purcell window (scaled by `s`).
fn test_gait(s: f64) -> Gait {
    Gait::Fourier {
        mean: vec![0.15 * s, -0.1 * s],
        cos: vec![
            vec![1.1 * s, 0.12 * s, 0.05 * s],
            vec![0.2 * s, -0.1 * s, 0.0],
        ],
        sin: vec![
            vec![0.1 * s, 0.0, -0.07 * s],
            vec![0.9 * s, 0.08 * s, 0.04 * s],
        ],
    }
}

fn max_abs(v: &[f64]) -> f64 {
    v.iter().fold(0.0, |m, x| m.max(x.abs()))
}

/// Central differences of a scalar function of the parameters.
fn central(f: &dyn Fn(&[f64]) -> f64, p: &[f64], h: f64) -> Vec<f64> {
    (0..p.len())
        .map(|j| {
            let mut a = p.to_vec();
            a[j] += h;
            let fp = f(&a);
            a[j] -= 2.0 * h;
            (fp - f(&a)) / (2.0 * h)
        })
        .collect()
}

fn loose_simulation() -> SimulationSettings {
    SimulationSettings {
        tolerance: 1e-7,
        ..SimulationSettings::default()
    }
}

#[test]
fn soap_bubble_variation_has_the_outward_sign_and_matches_the_corrected_bvi() {
    let coords = purcell();
    // 256 panels: the same quadrature as corrected_bvi
    let opt = optimizer(coords, Objective::Displacement, Direction::X, 256);
    let gait = test_gait(1.0);
    let p = fourier_parameters(&gait, 4).expect("params");
    let e = opt.evaluate_parameters(&p).expect("evaluate");
    let cbvi = |q: &[f64]| {
        coords
            .corrected_bvi(&fourier_gait(q, 4).expect("gait"))
            .expect("cbvi")[0]
    };
    let fd = central(&cbvi, &p, 1e-5);
    let scale = max_abs(&fd);
    assert!(scale > 1e-3, "a non-trivial gradient: {fd:?}");
    for j in 0..p.len() {
        let (sb, exact) = (e.soap_bubble_gradient[j], e.displacement_gradient[j]);
        assert!(
            (sb - fd[j]).abs() < 1e-6 * scale,
            "soap bubble, parameter {j}: {sb} vs differences of the cBVI {}",
            fd[j]
        );
        assert!(
            (exact - fd[j]).abs() < 1e-6 * scale,
            "exact variation, parameter {j}: {exact} vs {}",
            fd[j]
        );
    }
    // the opposite sign, ∮ DA (α̇₁ δα₂ − α̇₂ δα₁) dt, is wrong
    let err_opposite: f64 = e
        .soap_bubble_gradient
        .iter()
        .zip(&fd)
        .map(|(a, b)| (a + b).abs())
        .sum();
    assert!(err_opposite > 0.1 * scale);
    // a small counter-clockwise circle grows its displacement by dD/dR = 2πR·DA(α₀)
    let (center, r) = ([0.7, -0.4], 0.05);
    let opt_theta = optimizer(coords, Objective::Displacement, Direction::Theta, 256);
    let da = coords.ccf(&center).expect("ccf");
    for (o, c) in [(&opt, 0), (&opt_theta, 2)] {
        let e = o.evaluate(&Gait::circle(center, r)).expect("evaluate");
        // radial growth: δa₁₁ = δb₂₁ = δR (layout [m, a₁..a₄, b₁..b₄] per shape)
        let d_dr = e.soap_bubble_gradient[1] + e.soap_bubble_gradient[9 + 5];
        let expected = 2.0 * PI * r * da[c];
        assert!(
            (d_dr - expected).abs() < 0.02 * expected.abs(),
            "component {c}: dD/dR = {d_dr}, 2πR·DA = {expected}"
        );
    }
}

#[test]
fn surrogate_is_the_corrected_bvi_and_the_metric_length() {
    let coords = purcell();
    let opt = optimizer(coords, Objective::Efficiency, Direction::X, 64);
    // corrected_bvi's quadrature: the same field, the same number
    let opt256 = optimizer(coords, Objective::Efficiency, Direction::X, 256);
    for s in [0.5, 1.0, 2.0] {
        let gait = test_gait(s);
        let e = opt.evaluate(&gait).expect("evaluate");
        let cbvi = coords.corrected_bvi(&gait).expect("cbvi");
        let e256 = opt256.evaluate(&gait).expect("evaluate");
        assert!(
            (e256.displacement - cbvi).norm() < 1e-10 * cbvi.norm(),
            "{:?} vs {cbvi:?}",
            e256.displacement
        );
        assert!(
            (e.displacement - cbvi).norm() < 1e-5 * cbvi.norm(),
            "64 panels: {:?} vs {cbvi:?}",
            e.displacement
        );
        let exact = simulate_with(coords, &gait, &loose_simulation()).expect("simulate");
        assert!(
            (e.cost - exact.cost).abs() < 1e-4 * exact.cost,
            "spline cost {} vs exact {}",
            e.cost,
            exact.cost
        );
        assert!((e.objective - e.displacement[0] / e.cost).abs() < 1e-15);
    }
}

#[test]
fn analytic_gradients_match_central_differences() {
    let cases: [(&OptimalCoordinates, f64); 2] = [(purcell(), 1.0), (serpenoid(), 3.0)];
    for (coords, s) in cases {
        let gait = test_gait(s);
        for objective in [Objective::Efficiency, Objective::Displacement] {
            for direction in [Direction::X, Direction::Y, Direction::Theta] {
                let opt = optimizer(coords, objective, direction, 64);
                let p = fourier_parameters(&gait, 4).expect("params");
                let e = opt.evaluate_parameters(&p).expect("evaluate");
                let f = |q: &[f64]| opt.evaluate_parameters(q).expect("evaluate").objective;
                let fd = central(&f, &p, 1e-5 * s);
                let cost = |q: &[f64]| opt.evaluate_parameters(q).expect("evaluate").cost;
                let fd_cost = central(&cost, &p, 1e-5 * s);
                let scale = max_abs(&fd);
                for j in 0..p.len() {
                    assert!(
                        (e.gradient[j] - fd[j]).abs() < 1e-6 * scale,
                        "{objective} {direction}, parameter {j}: {} vs {}",
                        e.gradient[j],
                        fd[j]
                    );
                    assert!(
                        (e.cost_gradient[j] - fd_cost[j]).abs() < 1e-7 * max_abs(&fd_cost),
                        "cost, parameter {j}: {} vs {}",
                        e.cost_gradient[j],
                        fd_cost[j]
                    );
                }
            }
        }
    }
}

/// Exact x efficiency (optimal coordinates) of the circles and ±45° ellipses
/// of a coarse grid: (best efficiency by magnitude, its gait).
fn best_circle_or_ellipse(coords: &OptimalCoordinates, sizes: &[f64]) -> (f64, f64, Gait) {
    let mut gaits: Vec<Gait> = sizes.iter().map(|&r| Gait::circle([0.0, 0.0], r)).collect();
    for tilt in [FRAC_PI_4, -FRAC_PI_4] {
        for &a in sizes {
            for &b in sizes {
                gaits.push(Gait::Ellipse {
                    center: [0.0, 0.0],
                    axes: [a, b],
                    tilt,
                });
            }
        }
    }
    let effs: Vec<(f64, f64)> = gaits
        .par_iter()
        .map(|g| {
            let sim = simulate_with(coords, g, &loose_simulation()).expect("simulate");
            (sim.displacement[0] / sim.cost, sim.displacement[0])
        })
        .collect();
    let best_circle = effs[..sizes.len()]
        .iter()
        .fold(0.0f64, |m, e| if e.0.abs() > m.abs() { e.0 } else { m });
    let (k, best) = effs
        .iter()
        .enumerate()
        .fold((0, 0.0f64), |(kb, m), (k, e)| {
            if e.0.abs() > m.abs() {
                (k, e.0)
            } else {
                (kb, m)
            }
        });
    (best, best_circle, gaits[k].clone())
}

fn check_optimum(
    coords: &OptimalCoordinates,
    sizes: &[f64],
    name: &str,
) -> geoswim_core::OptimalGait {
    let settings = OptimizeSettings::default();
    let result = optimize_gait(coords, "efficiency", "x", None, &settings).expect("optimise");
    assert_eq!(
        result.status,
        OptimizationStatus::Converged,
        "{name}: {result:?}"
    );
    assert!(matches!(result.gait, Gait::Fourier { .. }));
    let opt = optimizer(coords, Objective::Efficiency, Direction::X, settings.panels);
    let p = fourier_parameters(&result.gait, 4).expect("params");
    let j = result.surrogate.objective;
    let w = {
        let d = coords.domain();
        0.25 * (d[0].1 - d[0].0 + d[1].1 - d[1].0)
    };
    // first order: the gradient of the efficiency, by differences of the
    // surrogate itself (not the analytic gradient), vanishes
    let f = |q: &[f64]| opt.evaluate_parameters(q).expect("evaluate").objective;
    let fd = central(&f, &p, 1e-5 * w);
    let norm = fd.iter().map(|v| v * v).sum::<f64>().sqrt();
    assert!(
        norm * w < 1e-4 * j.abs(),
        "{name}: |∇J| = {norm:e} at J = {j}: {fd:?}"
    );
    assert!(result.gradient_norm * w <= settings.gradient_tolerance * j.abs());
    // within the bounds, and strictly inside the domain
    let amp = opt.amplitude(&p);
    let lim = opt.amplitude_limit();
    assert!(amp[0] < lim[0] && amp[1] < lim[1], "{amp:?} vs {lim:?}");
    // σJ never decreased (but for the quadrature's noise at the phase shift)
    for pair in result.history.windows(2) {
        assert!(result.sense * (pair[1] - pair[0]) >= -1e-7 * j.abs());
    }
    // and a local maximum: J drops along random directions
    let mut seed = 0x2545_f491_4f6c_dd1d_u64;
    for _ in 0..8 {
        let dir: Vec<f64> = (0..p.len())
            .map(|_| {
                seed ^= seed << 13;
                seed ^= seed >> 7;
                seed ^= seed << 17;
                (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
            })
            .collect();
        for step in [1e-2 * w, -1e-2 * w] {
            let q: Vec<f64> = p.iter().zip(&dir).map(|(a, d)| a + step * d).collect();
            assert!(
                result.sense * f(&q) <= result.sense * j,
                "{name}: not a maximum"
            );
        }
    }
    // beats every circle and ellipse of the coarse search, exactly as on the surrogate
    let (best, best_circle, best_gait) = best_circle_or_ellipse(coords, sizes);
    let eff = result.efficiency[0];
    assert!(
        eff.abs() > best.abs(),
        "{name}: optimum {eff} vs best circle/ellipse {best} ({best_gait:?})"
    );
    assert_eq!(
        result.displacement_optimal[0].signum(),
        best_circle.signum(),
        "{name}: the optimum moves the way the best circle does"
    );
    let sur_best = opt.evaluate(&best_gait).expect("evaluate").objective;
    assert!(j.abs() > sur_best.abs());
    // the exact efficiency agrees with the surrogate to the cBVI's accuracy
    assert!((eff - j).abs() < 0.05 * j.abs(), "{eff} vs {j}");
    result
}

#[test]
fn purcell_optimum_is_first_order_optimal_and_beats_circles_and_ellipses() {
    let sizes: Vec<f64> = (1..=12).map(|k| 0.25 * k as f64).collect();
    let result = check_optimum(purcell(), &sizes, "purcell");
    let eff = result.efficiency[0];
    // Second method (docs/references.md): the returned gait through the lumped three-link
    // model (A and M) by fixed-step RK4 and Simpson (tests/it/common.rs), conjugated into
    // optimal coordinates by β(α₀): g_opt = β(α₀)⁻¹ g β(α₀) (docs/physics.md §4).
    let gait = &result.gait;
    let (g, cost) = common::rk4_period(
        &|a| common::lumped_purcell_a_and_m(a, 2.0),
        &|t| {
            let a = gait.sample(t).0;
            [a[0], a[1]]
        },
        &|t| {
            let r = gait.sample(t).1;
            [r[0], r[1]]
        },
        4000,
    );
    let (beta, _) = purcell().beta(&gait.sample(0.0).0).expect("beta");
    let body = geoswim_core::se2::pose(g[0], g[1], g[2]);
    let opt = geoswim_core::se2::coordinates(&(beta.inverse() * body * beta));
    let independent = opt.x / cost;
    eprintln!("purcell optimum: efficiency {eff}, lumped + RK4 {independent}");
    assert!(
        (eff - independent).abs() < 1e-6 * independent.abs(),
        "{eff} vs {independent}"
    );
    assert!(
        (result.cost - cost).abs() < 1e-7 * cost,
        "{} vs {cost}",
        result.cost
    );
    // the sign: the default seed (a counter-clockwise circle about 0) moves Purcell in −x
    // (DA_x(0) = −5/243 < 0, tests/it/headline.rs) and the optimiser keeps the seed's sense
    assert!(eff < 0.0 && result.sense < 0.0, "{eff}");
    assert!(eff > -0.12 && eff < -0.105, "{eff}");
}

#[test]
fn serpenoid_optimum_is_first_order_optimal_and_beats_circles_and_ellipses() {
    let sizes: Vec<f64> = (1..=10).map(|k| 1.0 * k as f64).collect();
    let eff = check_optimum(serpenoid(), &sizes, "serpenoid").efficiency[0];
    assert!(eff.abs() > 0.2, "{eff}");
}

#[test]
fn displacement_objective_keeps_the_cost_budget_and_the_domain() {
    let coords = purcell();
    let settings = OptimizeSettings {
        amplitude_fraction: 0.3,
        ..OptimizeSettings::default()
    };
    let opt = GaitOptimizer::new(coords, Objective::Displacement, Direction::X, &settings)
        .expect("optimizer");
    let seed = Gait::circle([0.0, 0.0], 0.8);
    let before = opt.evaluate(&seed).expect("seed");
    let result = opt.run(Some(&seed)).expect("optimise");
    assert_eq!(result.status, OptimizationStatus::Converged, "{result:?}");
    // the budget defaults to the seed's metric length, and it is what stops the growth
    let budget = result.cost_budget.expect("a budget");
    assert!((budget - before.cost).abs() < 1e-12 * budget);
    assert!(result.surrogate.cost <= budget * (1.0 + 1e-9));
    assert!(result.surrogate.cost >= budget * (1.0 - 1e-6));
    assert!(
        result.sense * result.surrogate.objective > 1.05 * result.sense * before.objective,
        "{} vs the seed's {}",
        result.surrogate.objective,
        before.objective
    );
    let w = 0.5 * (opt.amplitude_limit()[0] + opt.amplitude_limit()[1]);
    assert!(result.gradient_norm * w <= 1e-5 * result.surrogate.objective.abs());
    // within the amplitude bound, so the path stays inside ±lim
    let p = fourier_parameters(&result.gait, 4).expect("params");
    let (amp, lim) = (opt.amplitude(&p), opt.amplitude_limit());
    assert!(amp[0] <= lim[0] * (1.0 + 1e-9) && amp[1] <= lim[1] * (1.0 + 1e-9));
    for k in 0..400 {
        let (a, _) = result.gait.sample(k as f64 / 400.0);
        assert!(a[0].abs() <= lim[0] * (1.0 + 1e-9) && a[1].abs() <= lim[1] * (1.0 + 1e-9));
    }
    // the exact displacement grew as well
    let seed_exact = simulate_with(coords, &seed, &loose_simulation()).expect("simulate");
    assert!(result.displacement_optimal[0].abs() > seed_exact.displacement[0].abs());
}

#[test]
fn unknown_names_and_bad_settings_are_invalid_parameters() {
    let coords = purcell();
    let s = OptimizeSettings::default();
    let field_of = |e: Error| match e {
        Error::InvalidParameter { field, message } => (field, message),
        other => panic!("expected InvalidParameter, got {other:?}"),
    };
    let (field, message) =
        field_of(optimize_gait(coords, "speed", "x", None, &s).expect_err("unknown objective"));
    assert_eq!(field, "objective");
    assert!(message.contains("speed") && message.contains("efficiency"));
    let (field, message) = field_of(
        optimize_gait(coords, "efficiency", "z", None, &s).expect_err("unknown direction"),
    );
    assert_eq!(field, "direction");
    assert!(message.contains("'z'") && message.contains("theta"));
    assert_eq!("θ".parse::<Direction>().expect("theta"), Direction::Theta);
    let bad = OptimizeSettings {
        order: 0,
        ..OptimizeSettings::default()
    };
    let (field, _) = field_of(
        GaitOptimizer::new(coords, Objective::Efficiency, Direction::X, &bad).expect_err("order 0"),
    );
    assert_eq!(field, "optimize.order");
}

#[test]
fn seeds_outside_the_domain_or_the_order_are_errors() {
    let coords = purcell();
    let opt = optimizer(coords, Objective::Efficiency, Direction::X, 64);
    let field_of = |e: Error| match e {
        Error::InvalidParameter { field, message } => (field, message),
        other => panic!("expected InvalidParameter, got {other:?}"),
    };
    let (field, message) = field_of(
        opt.run(Some(&Gait::circle([0.0, 0.0], 7.0)))
            .expect_err("too big"),
    );
    assert_eq!(field, "seed");
    assert!(message.contains("domain"), "{message}");
    let high = Gait::Fourier {
        mean: vec![0.0, 0.0],
        cos: vec![vec![1.0, 0.0, 0.0, 0.0, 0.1], vec![0.0]],
        sin: vec![vec![0.0], vec![1.0]],
    };
    let (field, message) = field_of(opt.run(Some(&high)).expect_err("order 5"));
    assert_eq!(field, "seed");
    assert!(message.contains("order"), "{message}");
}

#[test]
fn limits_are_statuses_and_the_seed_sets_the_sense_of_motion() {
    let coords = purcell();
    let settings = OptimizeSettings {
        max_iterations: 1,
        ..OptimizeSettings::default()
    };
    let opt = GaitOptimizer::new(coords, Objective::Efficiency, Direction::X, &settings)
        .expect("optimizer");
    let forward = opt.run(None).expect("iteration limit is not an error");
    assert_eq!(forward.status, OptimizationStatus::IterationLimit);
    assert_eq!(forward.iterations, 1);
    let backward = opt
        .run(Some(&opt.default_seed().reversed()))
        .expect("reversed seed");
    assert_eq!(backward.sense, -forward.sense);
    assert!(forward.surrogate.objective * backward.surrogate.objective < 0.0);
    assert!(forward.displacement_optimal[0] * backward.displacement_optimal[0] < 0.0);
    // the BFGS model improves on the seed as well
    let bfgs = OptimizeSettings {
        hessian: HessianModel::Bfgs,
        max_iterations: 40,
        ..OptimizeSettings::default()
    };
    let opt =
        GaitOptimizer::new(coords, Objective::Efficiency, Direction::X, &bfgs).expect("optimizer");
    let r = opt.run(None).expect("bfgs");
    assert!(r.sense * r.history[r.history.len() - 1] > r.sense * r.history[0]);
    assert!(
        r.surrogate.objective.abs() > 0.11,
        "{}",
        r.surrogate.objective
    );
}
