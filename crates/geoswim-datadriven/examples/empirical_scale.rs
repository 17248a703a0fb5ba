//! One timed run of the empirical connection from 10⁶ samples (issue 13: ≤ 2 s with the smooth
//! fit): the same position-domain run as `benches/empirical.rs`, each phase timed once.
//!
//! `cargo run --release -p geoswim-datadriven --example empirical_scale`
#![allow(missing_docs)]

use std::time::Instant;

use geoswim_datadriven::empirical::{
    EmpiricalSettings, Samples, SmoothSettings, fit_empirical, fit_smooth,
};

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

fn main() {
    let n = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(1_000_000usize);
    let t = Instant::now();
    let run = run_samples(n);
    eprintln!("{n} samples made in {:.2} s", t.elapsed().as_secs_f64());
    let grid = EmpiricalSettings {
        grid: 51,
        ..Default::default()
    };
    let t = Instant::now();
    let smooth = fit_smooth(&run, &SmoothSettings::default()).expect("smooth fit");
    let t_fit = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let g = smooth.to_grid(&run, &grid).expect("grid");
    let t_grid = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let k = fit_empirical(&run, &grid).expect("knn");
    let t_knn = t.elapsed().as_secs_f64();
    println!(
        "smooth fit ({} domain, {} windows) {t_fit:.3} s, on the 51 × 51 grid {t_grid:.3} s \
         ({} supported), kNN {t_knn:.3} s ({} supported); smooth total {:.3} s, both {:.3} s",
        smooth.domain.as_str(),
        smooth.n_windows,
        g.n_supported(),
        k.n_supported(),
        t_fit + t_grid,
        t_fit + t_grid + t_knn
    );
}
