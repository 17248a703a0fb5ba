//! The exact shape derivatives of A and M (crate::exact) against independent
//! references: fourth-order differences of the exact A and M, the closed-form
//! CCF of Purcell's and the piecewise swimmer's straight shape, the gauge
//! covariance of the curvature and the small-loop identity.
use crate::common;
use common::*;
use geoswim_core::ccf::connection_derivatives_by_differences;
use geoswim_core::se2::{adjoint, log};
use geoswim_core::{
    BaseFrame, ConnectionJet, Elongation, Gait, SimulationSettings, System, constraint_curvature,
    constraint_curvature_by_differences,
};
use nalgebra::DMatrix;
use std::f64::consts::PI;

fn systems() -> Vec<(String, System)> {
    let mut out = Vec::new();
    let frames = [
        BaseFrame::Center,
        BaseFrame::ComMean,
        BaseFrame::Head,
        BaseFrame::Tail,
    ];
    let cases: [(&str, Elongation, f64); 6] = [
        ("purcell", Elongation::None, 0.0),
        ("serpenoid", Elongation::None, 0.0),
        ("serpenoid", Elongation::Quadratic { b: 0.02 }, 0.0),
        ("serpenoid", Elongation::Quadratic { b: 0.01 }, 0.3),
        ("piecewise", Elongation::Quadratic { b: 0.1 }, 0.0),
        ("piecewise", Elongation::Absolute { b: 0.3 }, 0.2),
    ];
    for (name, e, head) in cases {
        for f in frames {
            let s = preset_with(name, |s| {
                s.elongation = e.clone();
                s.base_frame = f;
                s.head_drag = head;
            });
            assert!(s.exact_derivatives_supported());
            out.push((format!("{name} {e:?} head {head} {f}"), s));
        }
    }
    out
}

fn shapes(s: &System, rng: &mut Rng) -> Vec<Vec<f64>> {
    let range = s.default_range();
    (0..4)
        .map(|_| {
            range
                .iter()
                .map(|&(lo, hi)| rng.uniform(0.8 * lo, 0.8 * hi))
                .collect()
        })
        .collect()
}

/// [`shapes`] more than 0.05 from every kink plane of `s`: there the difference oracles are
/// one-sided (lower order).
fn shapes_off_kinks(s: &System, rng: &mut Rng) -> Vec<Vec<f64>> {
    let mut out = shapes(s, rng);
    out.retain(|alpha| {
        !s.kink_planes()
            .iter()
            .any(|&(k, v)| (alpha[k] - v).abs() < 0.05)
    });
    out
}

/// The exact jet of `s` at `alpha` (every system of [`systems`] supports it).
fn jet(s: &System, alpha: &[f64]) -> ConnectionJet {
    s.evaluate_with_derivatives(alpha)
        .expect("jet")
        .expect("supported")
}

#[test]
fn exact_connection_derivatives_match_fourth_order_differences() {
    let mut rng = Rng(15);
    for (what, s) in systems() {
        for alpha in shapes_off_kinks(&s, &mut rng) {
            let jet = jet(&s, &alpha);
            let plain = s.evaluate(&alpha).expect("A");
            // the value path is unchanged, bit for bit
            assert_eq!(jet.point.connection, plain.connection, "{what}");
            assert_eq!(jet.point.metric, plain.metric, "{what}");
            let fd = connection_derivatives_by_differences(&s, &alpha).expect("fd");
            let scale = plain.connection.abs().max().max(1e-3);
            for k in 0..alpha.len() {
                let err = max_abs_diff(&jet.connection_derivatives[k], &fd[k]);
                assert!(
                    err < 1e-8 * scale,
                    "{what} at {alpha:?}, ∂A/∂α{k}: exact\n{}differences\n{} (err {err:e})",
                    jet.connection_derivatives[k],
                    fd[k]
                );
            }
        }
    }
}

#[test]
fn exact_metric_derivatives_match_fourth_order_differences() {
    let mut rng = Rng(16);
    for (what, s) in systems() {
        for alpha in shapes_off_kinks(&s, &mut rng) {
            let jet = jet(&s, &alpha);
            let scale = jet.point.metric.abs().max();
            for k in 0..alpha.len() {
                let h = 1e-3 * alpha[k].abs().max(1.0);
                let at = |o: f64| -> DMatrix<f64> {
                    let mut a = alpha.clone();
                    a[k] += o * h;
                    s.metric(&a).expect("M")
                };
                let fd = (at(-2.0) - at(2.0) + (at(1.0) - at(-1.0)) * 8.0) / (12.0 * h);
                let err = (&jet.metric_derivatives[k] - &fd).abs().max();
                assert!(
                    err < 1e-8 * scale,
                    "{what} at {alpha:?}, ∂M/∂α{k}: exact\n{}differences\n{fd} (err {err:e})",
                    jet.metric_derivatives[k]
                );
            }
        }
    }
}

#[test]
fn exact_ccf_matches_the_difference_ccf() {
    let mut rng = Rng(17);
    for (what, s) in systems() {
        for alpha in shapes_off_kinks(&s, &mut rng) {
            let exact = constraint_curvature(&s, &alpha).expect("ccf")[0];
            let fd = constraint_curvature_by_differences(&s, &alpha).expect("ccf")[0];
            let scale = s.connection(&alpha).expect("A").abs().max().max(1e-3);
            assert!(
                (exact - fd).amax() < 1e-8 * scale,
                "{what} at {alpha:?}: {exact:?} vs {fd:?}"
            );
        }
    }
}

#[test]
fn exact_ccf_of_the_straight_shapes_is_the_closed_form() {
    // three equal links: DA_x(0) = −5/243; the piecewise swimmer: −1/384
    // (lumped-link closed forms, docs/physics.md §4)
    let p = constraint_curvature(&System::preset("purcell").expect("preset"), &[0.0, 0.0])
        .expect("ccf")[0];
    assert!((p.x + 5.0 / 243.0).abs() < 1e-13, "{p:?}");
    assert!(p.y.abs() < 1e-14 && p.z.abs() < 1e-14, "{p:?}");
    let q = constraint_curvature(&System::preset("piecewise").expect("preset"), &[0.0, 0.0])
        .expect("ccf")[0];
    assert!((q.x + 1.0 / 384.0).abs() < 1e-13, "{q:?}");
    assert!(q.y.abs() < 1e-14 && q.z.abs() < 1e-14, "{q:?}");
}

#[test]
fn curvature_is_gauge_covariant_between_base_frames() {
    // A_F = Ad_{F⁻¹}A − J_F  ⇒  DA_F = Ad_{F⁻¹} DA (a property of the
    // curvature, not used by the code, which differentiates A_F directly)
    for name in ["serpenoid", "purcell"] {
        let center = preset_with(name, |s| s.base_frame = BaseFrame::Center);
        for f in [BaseFrame::ComMean, BaseFrame::Head, BaseFrame::Tail] {
            let other = center.modified(|s| s.base_frame = f).expect("system");
            for alpha in [[0.4, -0.7], [1.1, 0.3]] {
                let alpha = if name == "serpenoid" {
                    [alpha[0] * 8.0, alpha[1] * 8.0]
                } else {
                    alpha
                };
                let dc = constraint_curvature(&center, &alpha).expect("ccf")[0];
                let df = constraint_curvature(&other, &alpha).expect("ccf")[0];
                let pose = other.evaluate(&alpha).expect("A").frame_pose();
                let moved = adjoint(&pose.inverse()) * dc;
                assert!(
                    (moved - df).amax() < 1e-12 * dc.amax().max(1e-3),
                    "{name} {f} {alpha:?}: {moved:?} vs {df:?}"
                );
            }
        }
    }
}

#[test]
fn small_loops_move_the_body_by_area_times_the_exact_ccf() {
    // log g(ε)/(πε²) = DA + O(ε); Richardson over ε, ε/2 leaves O(ε²)
    let tight = SimulationSettings {
        tolerance: 1e-13,
        ..SimulationSettings::default()
    };
    for (name, alpha0) in [("serpenoid", [3.0, -2.0]), ("piecewise", [1.0, 0.4])] {
        let s = preset_with(name, |s| s.elongation = Elongation::Quadratic { b: 0.01 });
        let exact = constraint_curvature(&s, &alpha0).expect("ccf")[0];
        let z = |eps: f64| {
            let g = s
                .simulate(&Gait::circle(alpha0, eps), &tight)
                .expect("simulate")
                .displacement;
            let pose = geoswim_core::se2::pose(g.x, g.y, g.z);
            log(&pose) / (PI * eps * eps)
        };
        let eps = 0.02;
        let rich = z(eps / 2.0) * 2.0 - z(eps);
        let err = (rich - exact).amax() / exact.amax();
        assert!(err < 1e-3, "{name}: {rich:?} vs {exact:?} (rel {err:e})");
    }
}
