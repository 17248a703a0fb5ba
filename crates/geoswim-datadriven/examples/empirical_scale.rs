//! One timed run of the empirical connection from 10⁶ samples (issue 13: ≤ 2 s with the smooth
//! fit): the same position-domain run as `benches/empirical.rs`, each phase timed once.
//!
//! `cargo run --release -p geoswim-datadriven --example empirical_scale`
#![allow(missing_docs)]

use std::time::Instant;

use geoswim_datadriven::empirical::{EmpiricalSettings, SmoothSettings, fit_empirical, fit_smooth};

#[path = "../benches/support/scale_samples.rs"]
mod scale_samples;
use scale_samples::run_samples;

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
