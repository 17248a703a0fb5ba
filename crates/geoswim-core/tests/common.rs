//! Helpers shared by the physics tests.
#![allow(dead_code, missing_docs)]

use geoswim_core::{System, SystemSpec};
use nalgebra::Matrix3xX;

/// A deterministic pseudo-random stream (SplitMix64) for reproducible shapes.
pub struct Rng(pub u64);

impl Rng {
    pub fn uniform(&mut self, lo: f64, hi: f64) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        lo + (hi - lo) * (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

pub fn preset_with(name: &str, f: impl FnOnce(&mut SystemSpec)) -> System {
    let mut spec = SystemSpec::preset(name).expect("preset");
    f(&mut spec);
    System::new(spec).expect("valid system")
}

pub fn max_abs_diff(a: &Matrix3xX<f64>, b: &Matrix3xX<f64>) -> f64 {
    (a - b).abs().max()
}

pub fn assert_close(a: &Matrix3xX<f64>, b: &[[f64; 2]; 3], tol: f64, what: &str) {
    for r in 0..3 {
        for c in 0..2 {
            assert!(
                (a[(r, c)] - b[r][c]).abs() <= tol,
                "{what}: A[{r}][{c}] = {} but expected {} (tol {tol})\nA = {a}",
                a[(r, c)],
                b[r][c]
            );
        }
    }
}
