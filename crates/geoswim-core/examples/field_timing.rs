//! CPU-time probe for `scripts/bench cpu`: the 101×101 serpenoid field on one
//! thread, `reps` times. Run under `/usr/bin/time` (user seconds ÷ points is
//! insensitive to other processes on a loaded machine, unlike wall time).
//!
//! Usage: `field_timing am|am-ccf|am-ccf-differences REPS`.
use geoswim_core::{
    FieldContents, Parallelism, ShapeGrid, System, constraint_curvature_by_differences,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (mode, reps) = match args.as_slice() {
        [m, r] => (m.as_str(), r.parse::<usize>()?),
        _ => return Err("usage: field_timing am|am-ccf|am-ccf-differences REPS".into()),
    };
    let system = System::preset("serpenoid")?;
    let grid = ShapeGrid::uniform(2, 101, -12.0, 12.0)?;
    let mut checksum = 0.0;
    for _ in 0..reps {
        match mode {
            "am" | "am-ccf" => {
                let contents = FieldContents {
                    metric: true,
                    ccf: mode == "am-ccf",
                };
                let f = system.field(&grid, contents, Parallelism::Sequential, None)?;
                checksum += f.connection[0] + f.ccf.first().copied().unwrap_or(0.0);
            }
            "am-ccf-differences" => {
                for i in 0..grid.len() {
                    let a = grid.point(i);
                    let p = system.evaluate(&a)?;
                    checksum +=
                        p.metric[(0, 0)] + constraint_curvature_by_differences(&system, &a)?[0].x;
                }
            }
            _ => return Err(format!("unknown mode '{mode}'").into()),
        }
    }
    println!("points {} checksum {checksum:e}", grid.len() * reps);
    Ok(())
}
