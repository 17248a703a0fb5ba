//! The Rust side of `bench/connection_grid_overhead.py`: times the call that
//! `System.connection_grid(n)` makes from Python — A, M and the CCF of a
//! preset on its default n×n window, in parallel — and prints the median.
//!
//! `cargo run --release -p geoswim-py --example connection_grid_timing -- [PRESET] [N] [REPEATS]`
use std::time::Instant;

use geoswim_core::{FieldContents, Parallelism, ShapeGrid, System};

fn main() -> Result<(), geoswim_core::Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let preset = args.first().map_or("serpenoid", String::as_str);
    let n: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(101);
    let repeats: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(7);
    let system = System::preset(preset)?;
    let grid = ShapeGrid::uniform_ranges(n, &system.default_range())?;
    let contents = FieldContents {
        metric: true,
        ccf: true,
    };
    // one warm-up call (thread pool, caches), then the timed ones
    system.field(&grid, contents, Parallelism::Rayon, None)?;
    let mut times = Vec::with_capacity(repeats);
    for _ in 0..repeats {
        let t = Instant::now();
        let field = system.field(&grid, contents, Parallelism::Rayon, None)?;
        times.push(t.elapsed().as_secs_f64());
        std::hint::black_box(field);
    }
    times.sort_by(f64::total_cmp);
    let median = times[times.len() / 2];
    println!(
        "{{\"preset\": \"{preset}\", \"n\": {n}, \"repeats\": {repeats}, \"median_s\": {median:e}, \"min_s\": {:e}}}",
        times[0]
    );
    Ok(())
}
