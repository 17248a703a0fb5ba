//! The position-domain sample run shared by `benches/empirical.rs` and
//! `examples/empirical_scale.rs` (included by `#[path]`).

use geoswim_datadriven::empirical::Samples;

/// The connection the run is made with (a smooth made-up field).
pub fn conn(a: [f64; 2]) -> [[f64; 2]; 3] {
    [
        [0.3 + 0.1 * a[0].sin(), -0.2 * a[1]],
        [0.05 * a[0] * a[1], 1.0 - 0.3 * a[0]],
        [0.7, 0.2 * a[0].cos()],
    ]
}

/// One run of n frames at 120 Hz with poses: α = 4 (sin 2π f₁t, sin(2π f₂t + 1)), ξ = −A α̇,
/// g integrated by exp steps of the midpoint twist.
pub fn run_samples(n: usize) -> Samples {
    use std::f64::consts::TAU;
    let mut s = Samples::default();
    let (f1, f2, dt) = (0.131, 0.0517, 1.0 / 120.0);
    let shape = |t: f64| {
        (
            [4.0 * (TAU * f1 * t).sin(), 4.0 * (TAU * f2 * t + 1.0).sin()],
            [
                4.0 * TAU * f1 * (TAU * f1 * t).cos(),
                4.0 * TAU * f2 * (TAU * f2 * t + 1.0).cos(),
            ],
        )
    };
    let twist = |a: [f64; 2], d: [f64; 2]| {
        let c = conn(a);
        [0, 1, 2].map(|r| -(c[r][0] * d[0] + c[r][1] * d[1]))
    };
    let mut pose = [0.0f64; 3];
    for k in 0..n {
        let t = k as f64 * dt;
        let (a, d) = shape(t);
        s.push_with_pose(a, d, twist(a, d), pose, t);
        // Exact-enough step to the next frame: exp of the midpoint twist times dt.
        let (am, dm) = shape(t + 0.5 * dt);
        let z = twist(am, dm).map(|v| v * dt);
        let g = geoswim_core::se2::exp(&nalgebra::Vector3::new(z[0], z[1], z[2]));
        let (sn, cs) = pose[2].sin_cos();
        pose[0] += cs * g.translation.x - sn * g.translation.y;
        pose[1] += sn * g.translation.x + cs * g.translation.y;
        pose[2] += z[2];
    }
    s
}
