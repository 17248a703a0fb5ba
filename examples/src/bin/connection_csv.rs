//! The local connection A(α) and the constraint curvature DA(α) of a preset over a shape
//! grid, as CSV (one row per shape): `cargo run -p geoswim-examples --bin connection_csv --
//! serpenoid 11 > serpenoid.csv`.
//!
//! Uses `System::field`, which evaluates the grid in parallel (rayon) and returns flat arrays.

use std::io::Write;

use geoswim_core::{FieldContents, Parallelism, ShapeGrid, System};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let name = args.next().unwrap_or_else(|| "purcell".to_string());
    let n: usize = args.next().map(|s| s.parse()).transpose()?.unwrap_or(11);

    let system = System::preset(&name)?;
    let grid = ShapeGrid::uniform_ranges(n, &system.default_range())?;
    let contents = FieldContents {
        metric: false,
        ccf: true,
    };
    let field = system.field(&grid, contents, Parallelism::Rayon, None)?;

    let mut out = std::io::BufWriter::new(std::io::stdout().lock());
    writeln!(out, "alpha1,alpha2,Ax1,Ax2,Ay1,Ay2,Ath1,Ath2,DAx,DAy,DAth")?;
    let m = field.m; // 2 shape variables: A is 3 × 2, one CCF (x, y, θ) per point
    for idx in 0..grid.len() {
        let alpha = grid.point(idx);
        let a = &field.connection[idx * 3 * m..(idx + 1) * 3 * m];
        let d = &field.ccf[idx * 3..idx * 3 + 3];
        let row: Vec<String> = alpha
            .iter()
            .chain(a)
            .chain(d)
            .map(|v| format!("{v:.12e}"))
            .collect();
        writeln!(out, "{}", row.join(","))?;
    }
    out.flush()?;
    Ok(())
}
