//! Scaling laws of drag coefficient and body length.
use crate::common;
use common::*;
use geoswim_core::System;

#[test]
fn drag_coefficient_scales_metric_not_connection() {
    let mut rng = Rng(5);
    for name in ["purcell", "serpenoid", "piecewise"] {
        let base = System::preset(name).expect("preset");
        let scaled = preset_with(name, |s| s.drag_coefficient = 3.7);
        for _ in 0..20 {
            let alpha = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
            let (p, q) = (
                base.evaluate(&alpha).expect("eval"),
                scaled.evaluate(&alpha).expect("eval"),
            );
            assert!(max_abs_diff(&p.connection, &q.connection) < 1e-13);
            assert!((p.metric * 3.7 - q.metric).abs().max() < 1e-13 * 3.7);
        }
    }
}

#[test]
fn length_scales_translation_rows_and_metric() {
    let k = 2.3;
    let mut rng = Rng(9);
    for name in ["purcell", "serpenoid", "piecewise"] {
        let base = System::preset(name).expect("preset");
        let long = preset_with(name, |s| s.length = k);
        for _ in 0..20 {
            let alpha = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
            let (p, q) = (
                base.evaluate(&alpha).expect("eval"),
                long.evaluate(&alpha).expect("eval"),
            );
            for c in 0..2 {
                assert!((p.connection[(0, c)] * k - q.connection[(0, c)]).abs() < 1e-13 * k);
                assert!((p.connection[(1, c)] * k - q.connection[(1, c)]).abs() < 1e-13 * k);
                assert!((p.connection[(2, c)] - q.connection[(2, c)]).abs() < 1e-13);
            }
            assert!((p.metric * k.powi(3) - q.metric).abs().max() < 1e-13 * k.powi(3));
        }
    }
}

#[test]
fn isotropic_drag_keeps_the_centroid_still() {
    // r = 1: zero net force means zero mean velocity, so the centroid frame
    // never translates (translation rows of A vanish in the com-mean frame).
    use geoswim_core::BaseFrame;
    let mut rng = Rng(13);
    for name in ["purcell", "serpenoid", "piecewise"] {
        let s = preset_with(name, |s| {
            s.drag_ratio = 1.0;
            s.base_frame = BaseFrame::ComMean;
        });
        for _ in 0..20 {
            let alpha = [rng.uniform(-4.0, 4.0), rng.uniform(-4.0, 4.0)];
            let a = s.connection(&alpha).expect("A");
            for c in 0..2 {
                assert!(
                    a[(0, c)].abs() < 1e-13 && a[(1, c)].abs() < 1e-13,
                    "{name} {alpha:?}: {a}"
                );
            }
            // and the drag ratio matters otherwise
            let mid = preset_with(name, |s| {
                s.drag_ratio = 1.0;
                s.base_frame = BaseFrame::Center;
            })
            .connection(&alpha)
            .expect("A");
            assert!(mid.row(0).abs().max() + mid.row(1).abs().max() > 1e-6);
        }
    }
}
