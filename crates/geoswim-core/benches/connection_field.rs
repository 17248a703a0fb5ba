//! Benchmark: 101×101 serpenoid field at the default quadrature (1e-10), A + M
//! and A + M + CCF (exact derivatives), sequential and on the rayon pool.
//! `scripts/bench` turns the means into points/s/core and the speed-up.
use criterion::{Criterion, criterion_group, criterion_main};
use geoswim_core::{FieldContents, Parallelism, ShapeGrid, System};

fn bench(c: &mut Criterion) {
    let serpenoid = System::preset("serpenoid").expect("preset");
    let grid = ShapeGrid::uniform(2, 101, -12.0, 12.0).expect("grid");
    for (group_name, ccf) in [
        ("serpenoid_101x101_connection_metric", false),
        ("serpenoid_101x101_connection_metric_ccf", true),
    ] {
        let contents = FieldContents { metric: true, ccf };
        let mut group = c.benchmark_group(group_name);
        group.sample_size(10);
        for (name, par) in [
            ("sequential", Parallelism::Sequential),
            ("parallel", Parallelism::Rayon),
        ] {
            group.bench_function(name, |b| {
                b.iter(|| serpenoid.field(&grid, contents, par, None).expect("field"))
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
