//! Benchmark: one max-efficiency gait optimisation along x (Purcell and
//! serpenoid presets, default settings: order 4, from the default circle seed),
//! with and without building its 31-node optimal coordinates. Each iteration
//! includes sampling the CCF and metric fields, the trust-region iterations and
//! the exact simulation of the optimum.
use std::f64::consts::PI;

use criterion::{Criterion, criterion_group, criterion_main};
use geoswim_core::{
    Direction, GaitOptimizer, Objective, OptimalCoordinates, OptimizeSettings, System,
};

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("max_efficiency_x");
    group.sample_size(10);
    let settings = OptimizeSettings::default();
    for (name, half) in [("purcell", 2.0 * PI), ("serpenoid", 12.0)] {
        let system = System::preset(name).expect("preset");
        let ranges = [(-half, half); 2];
        let coords = OptimalCoordinates::new(&system, 31, &ranges).expect("coords");
        group.bench_function(format!("{name}_optimisation"), |b| {
            b.iter(|| {
                GaitOptimizer::new(&coords, Objective::Efficiency, Direction::X, &settings)
                    .expect("optimiser")
                    .run(None)
                    .expect("optimum")
            })
        });
        group.bench_function(format!("{name}_coordinates_and_optimisation"), |b| {
            b.iter(|| {
                let coords = OptimalCoordinates::new(&system, 31, &ranges).expect("coords");
                GaitOptimizer::new(&coords, Objective::Efficiency, Direction::X, &settings)
                    .expect("optimiser")
                    .run(None)
                    .expect("optimum")
                    .efficiency
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
