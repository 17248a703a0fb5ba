//! The empirical connection at scale: 10⁶ samples on a 51 × 51 grid, kNN, smooth, and both
//! (issue target ≤ 2 s on 2 cores for both). The velocity-domain samples are i.i.d. draws left
//! in one run (the serial-correlation sums then see neighbours in index order, the worst case
//! for their cost); the position-domain samples (the default smooth fit) are one 8333 s run at
//! 120 Hz along a Lissajous path over [−4, 4]², with the pose integrated exactly.
//!
//! `cargo bench -p geoswim-datadriven --bench empirical`
#![allow(missing_docs)]

use criterion::{Criterion, criterion_group, criterion_main};
use geoswim_datadriven::empirical::{
    EmpiricalSettings, Samples, SmoothSettings, fit_empirical, fit_empirical_smooth,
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

fn conn(a: [f64; 2]) -> [[f64; 2]; 3] {
    [
        [0.3 + 0.1 * a[0].sin(), -0.2 * a[1]],
        [0.05 * a[0] * a[1], 1.0 - 0.3 * a[0]],
        [0.7, 0.2 * a[0].cos()],
    ]
}

/// One run of n frames at 120 Hz with poses: α = 4 (sin 2π f₁t, sin(2π f₂t + 1)), ξ = −A α̇,
/// g integrated by exp steps of the midpoint twist.
fn run_samples(n: usize) -> Samples {
    use std::f64::consts::TAU;
    let mut s = Samples::default();
    let (f1, f2, dt) = (0.131, 0.0517, 1.0 / 120.0);
    let shape = |t: f64| {
        (
            [4.0 * (TAU * f1 * t).sin(), 4.0 * (TAU * f2 * t + 1.0).sin()],
            [
                4.0 * TAU * f1 * (TAU * f1 * t).cos(),
                4.0 * TAU * f2 * (TAU * f2 * t + 1.0).cos(),
            ],
        )
    };
    let twist = |a: [f64; 2], d: [f64; 2]| {
        let c = conn(a);
        [0, 1, 2].map(|r| -(c[r][0] * d[0] + c[r][1] * d[1]))
    };
    let mut pose = [0.0f64; 3];
    for k in 0..n {
        let t = k as f64 * dt;
        let (a, d) = shape(t);
        s.push_with_pose(a, d, twist(a, d), pose, t);
        // Exact-enough step to the next frame: exp of the midpoint twist times dt.
        let (am, dm) = shape(t + 0.5 * dt);
        let z = twist(am, dm).map(|v| v * dt);
        let g = geoswim_core::se2::exp(&nalgebra::Vector3::new(z[0], z[1], z[2]));
        let (sn, cs) = pose[2].sin_cos();
        pose[0] += cs * g.translation.x - sn * g.translation.y;
        pose[1] += sn * g.translation.x + cs * g.translation.y;
        pose[2] += z[2];
    }
    s
}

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
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
