//! Benchmark: 101×101 serpenoid connection + metric field, sequential and parallel.
use criterion::{Criterion, criterion_group, criterion_main};
use geoswim_core::{FieldContents, Parallelism, ShapeGrid, System};

fn bench(c: &mut Criterion) {
    let serpenoid = System::preset("serpenoid").expect("preset");
    let grid = ShapeGrid::uniform(2, 101, -12.0, 12.0).expect("grid");
    let contents = FieldContents {
        metric: true,
        ccf: false,
    };
    let mut group = c.benchmark_group("serpenoid_101x101_connection_metric");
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

criterion_group!(benches, bench);
criterion_main!(benches);
