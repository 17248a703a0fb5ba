//! One timed run of the empirical connection from 10⁶ samples (issue 13: ≤ 2 s with the smooth
//! fit): the same position-domain run as `benches/empirical.rs`, each phase timed once.
//!
//! `cargo run --release -p geoswim-datadriven --example empirical_scale`
#![allow(missing_docs)]

use std::time::Instant;

use geoswim_datadriven::empirical::{
    EmpiricalField, EmpiricalSettings, OptimalSettings, SmoothSettings, fit_empirical,
    fit_empirical_smooth, fit_smooth, optimal_with_uncertainty,
};

#[path = "../benches/support/scale_samples.rs"]
mod scale_samples;
use scale_samples::run_samples;

/// CPU seconds (user + system, all threads) of this process so far: /proc/self/stat fields
/// 14–15 in USER_HZ = 100 ticks per second (NaN where /proc is unavailable). CPU time is what
/// a loaded machine does not inflate; wall time is.
fn cpu_seconds() -> f64 {
    std::fs::read_to_string("/proc/self/stat")
        .ok()
        .and_then(|s| {
            // the command name (field 2) may hold spaces: count from its closing parenthesis
            let rest = &s[s.rfind(')')? + 2..];
            let f: Vec<&str> = rest.split_whitespace().collect();
            let ticks = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
            Some(ticks / 100.0)
        })
        .unwrap_or(f64::NAN)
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
    let (t, c0) = (Instant::now(), cpu_seconds());
    let smooth = fit_smooth(&run, &SmoothSettings::default()).expect("smooth fit");
    let (t_fit, c1) = (t.elapsed().as_secs_f64(), cpu_seconds());
    let t = Instant::now();
    let g = smooth.to_grid(&run, &grid).expect("grid");
    let (t_grid, c2) = (t.elapsed().as_secs_f64(), cpu_seconds());
    let t = Instant::now();
    let k = fit_empirical(&run, &grid).expect("knn");
    let (t_knn, c3) = (t.elapsed().as_secs_f64(), cpu_seconds());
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
    println!(
        "CPU seconds (all threads): smooth fit {:.2}, grid {:.2}, kNN {:.2}; smooth total {:.2}, \
         both {:.2}; wall on an idle 2-core machine ≳ CPU / 2",
        c1 - c0,
        c2 - c1,
        c3 - c2,
        c2 - c0,
        c3 - c0
    );
    // The data's optimal coordinates with the bootstrap (`geoswim empirical` runs it by default).
    let t = Instant::now();
    // The fit's own support (EmpiricalField::fit_support; its direction test scales each axis
    // by its RMS chord, so this Lissajous path, 2.5 times faster along α₁ than α₂, is not
    // penalised for its speed ratio; before that scaling no rectangle of its cells was supported).
    let own = EmpiricalField::new(smooth.clone(), &g, None).expect("field");
    println!(
        "the fit's own support: {} of {} nodes",
        own.n_supported(),
        g.nodes.len()
    );
    // The bootstrap's cost depends on the grid and the finite-element nodes, not on the support:
    // time it on the whole grid (one cell inside it: room for the difference stencils).
    let mut settings = OptimalSettings::default();
    let field = {
        let (a1, a2) = (g.alpha1.clone(), g.alpha2.clone());
        let n = a1.len() * a2.len();
        let h = (a1[n.isqrt() - 1] - a1[0]) / (a1.len() - 1) as f64;
        settings.domain = Some([
            (a1[0] + h, a1[a1.len() - 1] - h),
            (a2[0] + h, a2[a2.len() - 1] - h),
        ]);
        EmpiricalField::from_parts(smooth, a1, a2, vec![true; n], None).expect("field")
    };
    let opt = optimal_with_uncertainty(&field, &settings);
    let (t_opt, c4) = (t.elapsed().as_secs_f64(), cpu_seconds());
    println!(
        "optimal coordinates with {} bootstrap draws: {t_opt:.3} s wall, {:.2} s CPU ({}); \
         smooth fit + grid + optimal {:.3} s wall",
        OptimalSettings::default().draws,
        c4 - c3,
        match &opt {
            Ok(o) => format!("{} nodes inside {:?}", o.n_inside(), o.domain),
            Err(e) => format!("error: {e}"),
        },
        t_fit + t_grid + t_opt
    );
    // What `geoswim empirical` runs for its smooth estimate, end to end: the fit and its grid
    // (the grid's k-d tree built beside the fit), the fit's own support, and the optimal
    // coordinates with their bootstrap on the largest supported rectangle (the kNN it runs
    // beside is timed above).
    let (t, c5) = (Instant::now(), cpu_seconds());
    let (g, smooth) =
        fit_empirical_smooth(&run, &grid, &SmoothSettings::default()).expect("smooth fit");
    let own = EmpiricalField::new(smooth, &g, None).expect("field");
    let opt = optimal_with_uncertainty(&own, &OptimalSettings::default());
    let (t_cli, c6) = (t.elapsed().as_secs_f64(), cpu_seconds());
    println!(
        "as `geoswim empirical` runs it (fit + grid + own support + optimal on its rectangle, {}): \
         {t_cli:.3} s wall, {:.2} s CPU",
        match &opt {
            Ok(o) => format!("{} nodes", o.n_inside()),
            Err(e) => format!("error: {e}"),
        },
        c6 - c5
    );
}
