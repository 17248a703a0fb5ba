//! The geoswim side of `scripts/peer-sysplotter`: the serpenoid preset in the
//! center frame (the script sets `sysf_serpenoid_lowRe` to it too), A at one
//! shape and on an n×n grid over [−12, 12]², timed on one thread.
//!
//! Usage: `peer_timing A1 A2 N` → lines `point_seconds`, `grid_seconds`, `A` (row-major 3×2),
//! `grid_A` (n² × 6, row-major per point, first axis slowest).
use geoswim_core::{BaseFrame, System};
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() != 3 {
        return Err("usage: peer_timing A1 A2 N".into());
    }
    let alpha = [args[0].parse::<f64>()?, args[1].parse::<f64>()?];
    let n: usize = args[2].parse()?;
    let system = System::preset("serpenoid")?.modified(|s| s.base_frame = BaseFrame::Center)?;
    let _ = system.connection(&alpha)?; // build the lazy rule ladder outside the timing
    let reps = 2000;
    let t = Instant::now();
    let mut a = system.connection(&alpha)?;
    for _ in 1..reps {
        a = system.connection(std::hint::black_box(&alpha))?;
    }
    println!(
        "point_seconds {:e}",
        t.elapsed().as_secs_f64() / reps as f64
    );
    let axis: Vec<f64> = (0..n)
        .map(|i| {
            if n == 1 {
                0.0
            } else {
                -12.0 + 24.0 * i as f64 / (n - 1) as f64
            }
        })
        .collect();
    let t = Instant::now();
    let mut grid = Vec::new();
    for &x in &axis {
        for &y in &axis {
            grid.push(system.connection(&[x, y])?);
        }
    }
    println!("grid_seconds {:e}", t.elapsed().as_secs_f64());
    let row = |a: &nalgebra::Matrix3xX<f64>| {
        (0..3)
            .flat_map(|r| (0..2).map(move |c| (r, c)))
            .map(|(r, c)| format!("{:.12e}", a[(r, c)]))
            .collect::<Vec<_>>()
            .join(" ")
    };
    println!("A {}", row(&a));
    for g in &grid {
        println!("grid_A {}", row(g));
    }
    Ok(())
}
