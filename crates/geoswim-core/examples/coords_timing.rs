//! Times the minimum-perturbation coordinates on 31², 51² and 101² element
//! grids: `cargo run --release -p geoswim-core --example coords_timing`.
use std::f64::consts::PI;
use std::time::Instant;

use geoswim_core::{OptimalCoordinates, System};

fn main() -> Result<(), geoswim_core::Error> {
    for (name, half) in [("purcell", 2.0 * PI), ("serpenoid", 12.0)] {
        let system = System::preset(name)?;
        for n in [31, 51, 101] {
            let t = Instant::now();
            let coords = OptimalCoordinates::new(&system, n, &[(-half, half); 2])?;
            let elapsed = t.elapsed().as_secs_f64();
            let beta = coords.beta(&[0.5, -0.5])?.0;
            println!(
                "{name}: {n}×{n} nodes in {elapsed:.3} s (β(0.5, −0.5) = ({:.5}, {:.5}, {:.5}))",
                beta.translation.x,
                beta.translation.y,
                beta.rotation.angle()
            );
        }
    }
    Ok(())
}
