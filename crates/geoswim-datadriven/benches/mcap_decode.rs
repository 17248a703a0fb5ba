//! Marker decode throughput of the MCAP reader: a log of 20 000 frames × 12 markers
//! (current `Marker` layout, as geoswim writes it) decoded from memory by `read_log_bytes`.
//! Criterion reports the throughput in markers (elements) per second.
//!
//! Run: `cargo bench -p geoswim-datadriven --bench mcap_decode`

use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use geoswim_datadriven::MarkerTrajectories;
use geoswim_datadriven::mcap_log::{
    GeoswimLogOut, LogCompression, LogWriteOptions, read_log_bytes, write_log_bytes,
};

const FRAMES: usize = 20_000;
const MARKERS: usize = 12;

fn log(compression: LogCompression) -> Vec<u8> {
    let labels = (0..MARKERS)
        .map(|k| format!("a{}:{}", k / 3 + 1, k % 3))
        .collect();
    let mut m = MarkerTrajectories::new(labels);
    let mut row = vec![[0.0; 3]; MARKERS];
    for f in 0..FRAMES {
        let t = f as f64 / 120.0;
        for (k, p) in row.iter_mut().enumerate() {
            *p = [t.sin() + k as f64 * 0.02, t.cos() * 0.1, 0.01 * k as f64];
        }
        m.push_frame(f as i64 * 8_333_333, f as u64, &row)
            .expect("frame");
    }
    write_log_bytes(
        &GeoswimLogOut::markers_only(&m),
        &LogWriteOptions {
            compression,
            ..LogWriteOptions::default()
        },
    )
    .expect("encodes")
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("mcap_decode");
    g.sample_size(10);
    g.throughput(Throughput::Elements((FRAMES * MARKERS) as u64));
    for (name, compression) in [
        ("uncompressed", LogCompression::None),
        ("zstd", LogCompression::Zstd),
    ] {
        let bytes = log(compression);
        g.bench_function(format!("markers_20000x12_{name}"), |b| {
            b.iter(|| {
                let rec = read_log_bytes(&bytes, Path::new("bench.mcap")).expect("reads");
                assert_eq!(rec.markers.expect("markers").n_frames(), FRAMES);
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
