//! Times one max-efficiency gait optimisation of the Purcell and the serpenoid
//! swimmer: `cargo run --release -p geoswim-core --example optimize_timing`.
//! An optional argument selects the direction (`x`, `y`, `theta`).
use std::f64::consts::PI;
use std::time::Instant;

use geoswim_core::{
    Direction, GaitOptimizer, Objective, OptimalCoordinates, OptimizeSettings, System,
};

fn main() -> Result<(), geoswim_core::Error> {
    let direction: Direction = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "x".to_string())
        .parse()?;
    for (name, half) in [("purcell", 2.0 * PI), ("serpenoid", 12.0)] {
        let system = System::preset(name)?;
        let t0 = Instant::now();
        let coords = OptimalCoordinates::new(&system, 31, &[(-half, half); 2])?;
        let t_coords = t0.elapsed();
        let t1 = Instant::now();
        let settings = OptimizeSettings::default();
        let optimizer = GaitOptimizer::new(&coords, Objective::Efficiency, direction, &settings)?;
        let t_fields = t1.elapsed();
        let result = optimizer.run(None)?;
        let t_total = t1.elapsed();
        println!(
            "{name}: coordinates {:.3} s; optimisation {:.3} s (fields {:.3} s), {} after {} steps, {} evaluations",
            t_coords.as_secs_f64(),
            t_total.as_secs_f64(),
            t_fields.as_secs_f64(),
            result.status,
            result.iterations,
            result.evaluations,
        );
        println!(
            "  surrogate efficiency {:.6}, exact efficiency {:?} (cost {:.5}, displacement {:?}), χ = {:.2e}",
            result.surrogate.objective,
            result.efficiency.as_slice(),
            result.cost,
            result.displacement_optimal.as_slice(),
            result.gradient_norm
        );
        println!("  gait {:?}", result.gait);
    }
    Ok(())
}
