//! Benchmark: minimum-perturbation coordinates (exact A at the 2×2 Gauss
//! points of every cell, the two sparse least-squares solves, β splines) of the
//! Purcell and serpenoid presets on 51×51 finite-element nodes, and 101×101 for
//! the serpenoid.
use std::f64::consts::PI;

use criterion::{Criterion, criterion_group, criterion_main};
use geoswim_core::{OptimalCoordinates, System};

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("optimal_coordinates");
    group.sample_size(10);
    for (name, half, n) in [
        ("purcell", 2.0 * PI, 51),
        ("serpenoid", 12.0, 51),
        ("serpenoid", 12.0, 101),
    ] {
        let system = System::preset(name).expect("preset");
        let ranges = [(-half, half); 2];
        group.bench_function(format!("{name}_{n}x{n}"), |b| {
            b.iter(|| OptimalCoordinates::new(&system, n, &ranges).expect("coords"))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
