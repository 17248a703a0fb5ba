//! The unconstrained maximum-displacement gait (Remaley 2018, fig. 2.4): it
//! follows the zero contour of DA_opt — checked against the CCF at the gait's
//! points and against a zero contour traced independently by marching squares
//! on a fine grid — it beats the budgeted optimum, the efficiency optimum and
//! every nearby gait, its gradient vanishes (against central differences), and
//! the exact simulation of the gait confirms the corrected BVI.
use std::f64::consts::PI;
use std::sync::OnceLock;

use geoswim_core::optimize::{fourier_parameters, self_crossing};
use geoswim_core::{
    CostBudget, Direction, Error, Gait, GaitOptimizer, Objective, OptimalCoordinates, OptimalGait,
    OptimizationStatus, OptimizeSettings, SimulationSettings, System, simulate_with,
};

/// Purcell over [−2π, 2π]² on 31 nodes (the CLI's defaults).
fn purcell() -> &'static OptimalCoordinates {
    static C: OnceLock<OptimalCoordinates> = OnceLock::new();
    C.get_or_init(|| {
        let s = System::preset("purcell").expect("preset");
        OptimalCoordinates::new(&s, 31, &[(-2.0 * PI, 2.0 * PI); 2]).expect("coords")
    })
}

fn settings(budget: CostBudget) -> OptimizeSettings {
    OptimizeSettings {
        cost_budget: budget,
        ..OptimizeSettings::default()
    }
}

/// The three Purcell optima along x: unconstrained displacement and
/// efficiency from the default seed, and displacement at the efficiency
/// optimum's metric length, seeded with that optimum.
fn optima() -> &'static (OptimalGait, OptimalGait, OptimalGait) {
    static R: OnceLock<(OptimalGait, OptimalGait, OptimalGait)> = OnceLock::new();
    R.get_or_init(|| {
        let run = |objective, budget, seed: Option<&Gait>| {
            GaitOptimizer::new(purcell(), objective, Direction::X, &settings(budget))
                .expect("optimizer")
                .run(seed)
                .expect("optimise")
        };
        let free = run(Objective::Displacement, CostBudget::Unconstrained, None);
        let efficient = run(Objective::Efficiency, CostBudget::Seed, None);
        let budgeted = run(
            Objective::Displacement,
            CostBudget::Length(efficient.surrogate.cost),
            Some(&efficient.gait),
        );
        for r in [&free, &budgeted, &efficient] {
            eprintln!(
                "{} {:?}: {} after {} steps, D = {:.6} (cBVI {:.6}), C = {:.6}, E = {:.6}",
                r.objective,
                r.cost_budget,
                r.status,
                r.iterations,
                r.displacement_optimal[0],
                r.surrogate.displacement[0],
                r.cost,
                r.efficiency[0]
            );
        }
        (free, budgeted, efficient)
    })
}

/// Marching squares on `values[i * ny + j]` at (x[i], y[j]): the segments of the
/// zero level set, linear interpolation along the cell edges.
fn marching_squares(x: &[f64], y: &[f64], values: &[f64]) -> Vec<[[f64; 2]; 2]> {
    let ny = y.len();
    let v = |i: usize, j: usize| values[i * ny + j];
    let mut out = Vec::new();
    for i in 0..x.len() - 1 {
        for j in 0..ny - 1 {
            let c = [
                ([x[i], y[j]], v(i, j)),
                ([x[i + 1], y[j]], v(i + 1, j)),
                ([x[i + 1], y[j + 1]], v(i + 1, j + 1)),
                ([x[i], y[j + 1]], v(i, j + 1)),
            ];
            let mut hits = Vec::new();
            for e in 0..4 {
                let ((pa, fa), (pb, fb)) = (c[e], c[(e + 1) % 4]);
                if (fa < 0.0) != (fb < 0.0) {
                    let t = fa / (fa - fb);
                    hits.push([pa[0] + t * (pb[0] - pa[0]), pa[1] + t * (pb[1] - pa[1])]);
                }
            }
            // saddles (4 hits) pair either way: both pairs lie on the level set's
            // neighbourhood at this grid size, which is all the distance test needs
            for pair in hits.chunks(2) {
                if let [a, b] = pair {
                    out.push([*a, *b]);
                }
            }
        }
    }
    out
}

fn distance_to_segment(p: [f64; 2], [a, b]: [[f64; 2]; 2]) -> f64 {
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len2 = dx * dx + dy * dy;
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (p[0] - a[0] - t * dx).hypot(p[1] - a[1] - t * dy)
}

fn gait_points(gait: &Gait, n: usize) -> Vec<[f64; 2]> {
    (0..n)
        .map(|k| {
            let (a, _) = gait.sample(k as f64 / n as f64);
            [a[0], a[1]]
        })
        .collect()
}

#[test]
fn unconstrained_optimum_lies_on_the_zero_contour_of_the_ccf() {
    let coords = purcell();
    let (free, _, _) = optima();
    assert_eq!(free.status, OptimizationStatus::Converged, "{free:?}");
    assert!(free.unconstrained && free.cost_budget.is_none());
    assert!(self_crossing(&free.gait, 4096).is_none(), "a simple curve");
    // the field's scale: max |DA_opt,x| over the domain
    let n = 121;
    let axis: Vec<f64> = (0..n)
        .map(|k| -2.0 * PI + 4.0 * PI * k as f64 / (n - 1) as f64)
        .collect();
    let field_max = axis
        .iter()
        .flat_map(|a| axis.iter().map(move |b| [*a, *b]))
        .map(|a| coords.ccf(&a).expect("ccf")[0].abs())
        .fold(0.0, f64::max);
    let points = gait_points(&free.gait, 400);
    let on_gait = points
        .iter()
        .map(|a| coords.ccf(a).expect("ccf")[0].abs())
        .fold(0.0, f64::max);
    eprintln!("max |DA_opt,x| on the gait / over the domain = {on_gait:.3e} / {field_max:.3e}");
    assert!(
        on_gait < 0.01 * field_max,
        "max |DA_opt,x| on the gait {on_gait} vs the field's max {field_max}"
    );
    // the same gait against the zero contour traced independently: marching
    // squares on a fine grid of DA_opt,x around the gait
    let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
    for p in &points {
        for d in 0..2 {
            lo[d] = lo[d].min(p[d]);
            hi[d] = hi[d].max(p[d]);
        }
    }
    let margin = 0.3;
    let m = 161;
    let grid = |d: usize| -> Vec<f64> {
        (0..m)
            .map(|k| lo[d] - margin + (hi[d] - lo[d] + 2.0 * margin) * k as f64 / (m - 1) as f64)
            .collect()
    };
    let (gx, gy) = (grid(0), grid(1));
    let values: Vec<f64> = gx
        .iter()
        .flat_map(|a| gy.iter().map(move |b| [*a, *b]))
        .map(|a| coords.ccf(&a).expect("ccf")[0])
        .collect();
    let contour = marching_squares(&gx, &gy, &values);
    assert!(contour.len() > 100, "{} segments", contour.len());
    let gait_to_contour = points
        .iter()
        .map(|p| {
            contour
                .iter()
                .map(|s| distance_to_segment(*p, *s))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    let dense = gait_points(&free.gait, 2000);
    let contour_to_gait = contour
        .iter()
        .map(|s| {
            let mid = [0.5 * (s[0][0] + s[1][0]), 0.5 * (s[0][1] + s[1][1])];
            dense
                .iter()
                .map(|q| (q[0] - mid[0]).hypot(q[1] - mid[1]))
                .fold(f64::INFINITY, f64::min)
        })
        .fold(0.0, f64::max);
    let size = (hi[0] - lo[0]).max(hi[1] - lo[1]);
    eprintln!(
        "gait→contour {gait_to_contour:.3e}, contour→gait {contour_to_gait:.3e}, size {size:.3}"
    );
    // both ways: the gait is the closed zero contour in the box, and nothing else is there
    assert!(
        gait_to_contour < 0.005 * size && contour_to_gait < 0.005 * size,
        "Hausdorff distance gait↔contour: {gait_to_contour}, {contour_to_gait} (gait size {size})"
    );
    // inside the contour DA_opt,x has one sign: the sign of the motion
    let centre = coords.ccf(&[0.0, 0.0]).expect("ccf")[0];
    assert!(centre * free.displacement_optimal[0] > 0.0);
}

#[test]
fn unconstrained_optimum_beats_the_budgeted_and_efficient_gaits_and_its_neighbours() {
    let coords = purcell();
    let (free, budgeted, efficient) = optima();
    let s = free.sense;
    assert_eq!(budgeted.status, OptimizationStatus::Converged);
    assert_eq!(efficient.status, OptimizationStatus::Converged);
    assert_eq!(budgeted.sense, s);
    // at the efficient gait's cost, the budgeted optimum moves at least as far
    // (it started there); the unconstrained one beats both, surrogate and exact
    assert!(s * budgeted.surrogate.displacement[0] >= s * efficient.surrogate.displacement[0]);
    // (and no further: the efficiency optimum is the displacement optimum at its own
    // cost, since ∇D = J ∇C there is the budget's KKT condition)
    assert!(
        (budgeted.surrogate.displacement[0] - efficient.surrogate.displacement[0]).abs()
            < 1e-6 * efficient.surrogate.displacement[0].abs()
    );
    for other in [budgeted, efficient] {
        assert!(s * free.surrogate.displacement[0] > s * other.surrogate.displacement[0] * 1.05);
        assert!(s * free.displacement_optimal[0] > s * other.displacement_optimal[0] * 1.05);
    }
    // fig. 2.4: the efficient gait is shorter (cheaper) and more efficient
    assert!(
        efficient.cost < 0.8 * free.cost,
        "{} vs {}",
        efficient.cost,
        free.cost
    );
    assert!(s * efficient.efficiency[0] > 1.1 * s * free.efficiency[0]);
    // first-order optimal: the analytic gradient and central differences of the
    // surrogate both vanish relative to |D| / W̄
    let opt = GaitOptimizer::new(
        coords,
        Objective::Displacement,
        Direction::X,
        &settings(CostBudget::Unconstrained),
    )
    .expect("optimizer");
    let p = fourier_parameters(&free.gait, 4).expect("params");
    let e = opt.evaluate_parameters(&p).expect("evaluate");
    let d = e.objective;
    let w = 2.0 * PI;
    let h = 1e-4;
    let mut fd_max: f64 = 0.0;
    for j in 0..p.len() {
        let mut q = p.clone();
        q[j] += h;
        let plus = opt.evaluate_parameters(&q).expect("plus").objective;
        q[j] -= 2.0 * h;
        let minus = opt.evaluate_parameters(&q).expect("minus").objective;
        let fd = (plus - minus) / (2.0 * h);
        assert!(
            (fd - e.gradient[j]).abs() < 1e-6 * d.abs() / w + 1e-7 * e.gradient[j].abs(),
            "parameter {j}: analytic {} vs differences {fd}",
            e.gradient[j]
        );
        fd_max = fd_max.max(fd.abs());
    }
    assert!(
        fd_max * w < 1e-4 * d.abs(),
        "‖∇D‖∞ W̄ = {} vs |D| = {d}",
        fd_max * w
    );
    // a local maximum: pseudo-random perturbations of ‖δp‖∞ = 0.02 all lose
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    for trial in 0..24 {
        let v: Vec<f64> = (0..p.len()).map(|_| next()).collect();
        let scale = 0.02 / v.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let q: Vec<f64> = p.iter().zip(&v).map(|(a, b)| a + scale * b).collect();
        let dq = opt.evaluate_parameters(&q).expect("perturbed").objective;
        assert!(
            s * dq < s * d,
            "perturbation {trial}: D = {dq} vs the optimum's {d}"
        );
    }
    // growing or shrinking the whole loop about its mean loses as well
    for f in [0.97, 1.03] {
        let mut q = p.clone();
        for i in 0..2 {
            q[i * 9 + 1..(i + 1) * 9].iter_mut().for_each(|v| *v *= f);
        }
        let dq = opt.evaluate_parameters(&q).expect("scaled").objective;
        assert!(s * dq < s * d, "scale {f}: {dq} vs {d}");
    }
}

#[test]
fn exact_simulation_confirms_the_corrected_bvi_of_the_unconstrained_optimum() {
    let coords = purcell();
    let (free, _, _) = optima();
    let tight = SimulationSettings {
        tolerance: 1e-11,
        ..SimulationSettings::default()
    };
    let exact = simulate_with(coords, &free.gait, &tight).expect("simulate");
    // the reported displacement is the exact one
    assert!((exact.displacement - free.displacement_optimal).norm() < 1e-7);
    assert!((exact.cost - free.cost).abs() < 1e-7 * free.cost);
    // the cBVI approximates it to a few per cent in optimal coordinates, same sign
    let (cbvi, dx) = (free.surrogate.displacement[0], exact.displacement[0]);
    assert!(cbvi * dx > 0.0);
    assert!(
        (cbvi - dx).abs() < 0.04 * dx.abs(),
        "cBVI {cbvi} vs exact {dx}"
    );
    // and y, θ of a gait symmetric about α₁ = α₂ stay small next to x
    assert!(exact.displacement[1].abs() < 0.05 * dx.abs());
    assert!(exact.displacement[2].abs() < 0.05 * dx.abs());
}

#[test]
fn self_crossing_seeds_are_refused_and_crossings_are_found() {
    // a figure eight crosses itself at its centre; a circle and an ellipse do not
    let eight = Gait::Fourier {
        mean: vec![0.0, 0.0],
        cos: vec![vec![0.0, 0.0], vec![0.0, 0.0]],
        sin: vec![vec![1.0, 0.0], vec![0.0, 0.5]],
    };
    let (a, b) = self_crossing(&eight, 256).expect("a figure eight crosses");
    assert!(
        (b - a - 0.5).abs() < 0.02,
        "the two passes through the centre: {a}, {b}"
    );
    assert!(self_crossing(&Gait::circle([0.3, -0.2], 1.0), 256).is_none());
    let twice = Gait::Fourier {
        mean: vec![0.0, 0.0],
        cos: vec![vec![0.0, 1.0], vec![0.0, 0.0]],
        sin: vec![vec![0.0, 0.0], vec![0.0, 1.0]],
    };
    assert!(self_crossing(&twice, 256).is_some(), "a circle run twice");
    let opt = GaitOptimizer::new(
        purcell(),
        Objective::Displacement,
        Direction::X,
        &settings(CostBudget::Unconstrained),
    )
    .expect("optimizer");
    match opt.run(Some(&eight)).expect_err("a crossing seed") {
        Error::InvalidParameter { field, message } => {
            assert_eq!(field, "seed");
            assert!(message.contains("crosses itself"), "{message}");
        }
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
    // the budgeted problem takes the same seed (its winding-weighted cBVI is defined)
    let budgeted = GaitOptimizer::new(
        purcell(),
        Objective::Displacement,
        Direction::X,
        &settings(CostBudget::Seed),
    )
    .expect("optimizer");
    assert!(budgeted.evaluate(&eight).is_ok());
    let bad = settings(CostBudget::Length(-1.0));
    match GaitOptimizer::new(purcell(), Objective::Displacement, Direction::X, &bad)
        .expect_err("negative budget")
    {
        Error::InvalidParameter { field, .. } => assert_eq!(field, "optimize.cost_budget"),
        other => panic!("expected InvalidParameter, got {other:?}"),
    }
}
