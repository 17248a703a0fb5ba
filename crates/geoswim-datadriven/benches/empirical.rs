//! The empirical connection at scale: 10⁶ samples on a 51 × 51 grid, kNN, smooth, and both
//! (issue target ≤ 2 s on 2 cores for both). The velocity-domain samples are i.i.d. draws left
//! in one run (the serial-correlation sums then see neighbours in index order, the worst case
//! for their cost); the position-domain samples (the default smooth fit) are one 8333 s run at
//! 120 Hz along a Lissajous path over [−4, 4]², with the pose integrated exactly.
//!
//! The last two time the optimal coordinates' bootstrap on the position-domain fit, and the
//! whole smooth path of `geoswim empirical` (fit, grid, own support, optimal coordinates).
//!
//! `cargo bench -p geoswim-datadriven --bench empirical`
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use geoswim_datadriven::empirical::{
    EmpiricalField, EmpiricalSettings, OptimalSettings, Samples, SmoothSettings, fit_empirical,
    fit_empirical_smooth, fit_smooth, optimal_with_uncertainty,
};

/// 10⁶ samples of a smooth known connection, α̇ in random directions.
fn samples(n: usize) -> Samples {
    let mut s = Samples::default();
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut rnd = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..n {
        let a = [8.0 * rnd() - 4.0, 8.0 * rnd() - 4.0];
        let ang = std::f64::consts::TAU * rnd();
        let d = [3.0 * ang.cos(), 3.0 * ang.sin()];
        let conn = [
            [0.3 + 0.1 * a[0].sin(), -0.2 * a[1]],
            [0.05 * a[0] * a[1], 1.0 - 0.3 * a[0]],
            [0.7, 0.2 * a[0].cos()],
        ];
        let xi = [0, 1, 2].map(|r| -(conn[r][0] * d[0] + conn[r][1] * d[1]) + 1e-3 * (rnd() - 0.5));
        s.push(a, d, xi);
    }
    s
}

#[path = "support/scale_samples.rs"]
mod scale_samples;
use scale_samples::run_samples;

fn bench(c: &mut Criterion) {
    let s = samples(1_000_000);
    let run = run_samples(1_000_000);
    let settings = EmpiricalSettings {
        grid: 51,
        ..Default::default()
    };
    let mut g = c.benchmark_group("empirical");
    g.sample_size(10);
    g.bench_function("knn_1e6_samples_51x51", |b| {
        b.iter(|| fit_empirical(&s, &settings).expect("fit"))
    });
    g.bench_function("smooth_position_1e6_samples_51x51", |b| {
        b.iter(|| fit_empirical_smooth(&run, &settings, &SmoothSettings::default()).expect("fit"))
    });
    g.bench_function("knn_and_smooth_position_1e6_samples_51x51", |b| {
        b.iter(|| {
            let k = fit_empirical(&run, &settings).expect("fit");
            let m = fit_empirical_smooth(&run, &settings, &SmoothSettings::default()).expect("fit");
            (k, m)
        })
    });
    g.bench_function("smooth_velocity_1e6_samples_51x51", |b| {
        b.iter(|| fit_empirical_smooth(&s, &settings, &SmoothSettings::default()).expect("fit"))
    });
    g.bench_function("knn_and_smooth_1e6_samples_51x51", |b| {
        b.iter(|| {
            let k = fit_empirical(&s, &settings).expect("fit");
            let m = fit_empirical_smooth(&s, &settings, &SmoothSettings::default()).expect("fit");
            (k, m)
        })
    });
    // The data's optimal coordinates with their bootstrap (48 draws, 21 finite-element nodes;
    // `geoswim empirical` runs it by default) on the position-domain fit's 51 × 51 grid inset by
    // one cell (2401 nodes), as `examples/empirical_scale.rs` times it once.
    let smooth = fit_smooth(&run, &SmoothSettings::default()).expect("smooth fit");
    let grid = smooth.to_grid(&run, &settings).expect("grid");
    let (a1, a2) = (grid.alpha1.clone(), grid.alpha2.clone());
    let inset = |a: &[f64]| {
        let h = (a[a.len() - 1] - a[0]) / (a.len() - 1) as f64;
        (a[0] + h, a[a.len() - 1] - h)
    };
    let optimal = OptimalSettings {
        domain: Some([inset(&a1), inset(&a2)]),
        ..Default::default()
    };
    let nodes = a1.len() * a2.len();
    let field = EmpiricalField::from_parts(smooth, a1, a2, vec![true; nodes], None).expect("field");
    g.bench_function("optimal_bootstrap_48_draws_2401_nodes", |b| {
        b.iter(|| optimal_with_uncertainty(&field, &optimal).expect("optimal"))
    });
    // What `geoswim empirical` runs for its smooth estimate (the kNN beside it is benched
    // above): the fit with its grid, the fit's own support and the optimal coordinates with
    // their bootstrap on the largest supported rectangle.
    g.bench_function("smooth_support_optimal_1e6_samples_51x51", |b| {
        b.iter(|| {
            let (grid, smooth) =
                fit_empirical_smooth(&run, &settings, &SmoothSettings::default()).expect("fit");
            let own = EmpiricalField::new(smooth, &grid, None).expect("field");
            optimal_with_uncertainty(&own, &OptimalSettings::default()).expect("optimal")
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
