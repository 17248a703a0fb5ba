//! The per-shape coarse quadrature rules: accurate against an independent,
//! finer rule (more Gauss nodes per panel, so none of its rules coincide),
//! fewer nodes where the body is nearly straight, the system's own rule
//! beyond the tested curvature.
use crate::common;
use common::*;
use geoswim_core::{Elongation, QuadratureSettings, System, constraint_curvature};

/// Checks A and M (to 1e-12 of their largest entry) and the CCF (1e-11) of `s` at `alpha`
/// against the finer independent rule `fine`; returns the nodes `s` used there.
fn agrees_with_finer_rule(s: &System, fine: &System, alpha: &[f64; 2], label: &str) -> usize {
    let (a, b) = (
        s.evaluate(alpha).expect("A"),
        fine.evaluate(alpha).expect("A"),
    );
    let ea = max_abs_diff(&a.connection, &b.connection) / b.connection.abs().max();
    let em = (&a.metric - &b.metric).abs().max() / b.metric.abs().max();
    assert!(
        ea < 1e-12 && em < 1e-12,
        "{label} {alpha:?}: A {ea:e}, M {em:e}"
    );
    let (c, d) = (
        constraint_curvature(s, alpha).expect("ccf")[0],
        constraint_curvature(fine, alpha).expect("ccf")[0],
    );
    assert!(
        (c - d).amax() < 1e-11 * d.amax().max(1e-3),
        "{label} {alpha:?}: CCF {c:?} vs {d:?}"
    );
    s.quadrature_nodes(alpha).expect("nodes")
}

/// [`agrees_with_finer_rule`] at 60 shapes: the corners (±`corner`, ±`corner`), then random
/// shapes of `rng` in [−`half`, `half`]²; returns the nodes `s` used over all of them.
fn nodes_where_rules_agree(
    s: &System,
    fine: &System,
    mut rng: Rng,
    corner: f64,
    half: f64,
    label: &str,
) -> usize {
    (0..60)
        .map(|k| {
            let alpha = if k < 4 {
                [corner * [1.0, -1.0][k % 2], corner * [1.0, -1.0][k / 2]]
            } else {
                [rng.uniform(-half, half), rng.uniform(-half, half)]
            };
            agrees_with_finer_rule(s, fine, &alpha, label)
        })
        .sum()
}

#[test]
fn coarse_rules_agree_with_a_finer_independent_rule_over_the_window() {
    for e in [Elongation::None, Elongation::Quadratic { b: 0.02 }] {
        let s = preset_with("serpenoid", |s| s.elongation = e.clone());
        let fine = preset_with("serpenoid", |s| {
            s.elongation = e.clone();
            s.quadrature = QuadratureSettings {
                nodes: 20,
                panels_per_length: 16,
            };
        });
        let levels = s.quadrature_levels();
        assert!(!levels.is_empty(), "{e:?}: no coarse rules");
        let nodes = nodes_where_rules_agree(&s, &fine, Rng(7), 12.0, 12.0, &format!("{e:?}"));
        let own = s.quadrature_nodes(&[1e3, 1e3]).expect("nodes");
        assert_eq!(
            own, 112,
            "far outside the tested curvature: the system's rule"
        );
        assert!(nodes < 60 * own * 3 / 4, "{e:?}: mean {} nodes", nodes / 60);
    }
}

/// Piecewise-constant curvature is smooth on each piece (θ linear, λ constant there), so the
/// pieces' coarse panels converge as the serpenoid's do: A, M and the CCF against a finer
/// independent rule over the window and a little beyond, for every stretch law of the library
/// (the absolute law's kink at κ = 0 is a jump of A across αᵢ = 0, not within a piece).
#[test]
fn piecewise_constant_curvature_gets_coarse_rules_that_agree_with_a_finer_rule() {
    for e in [
        Elongation::None,
        Elongation::Quadratic { b: 0.05 },
        Elongation::Absolute { b: 0.2 },
    ] {
        let s = preset_with("piecewise", |s| {
            s.elongation = e.clone();
            s.head_drag = 0.3;
        });
        let fine = preset_with("piecewise", |s| {
            s.elongation = e.clone();
            s.head_drag = 0.3;
            s.quadrature = QuadratureSettings {
                nodes: 20,
                panels_per_length: 16,
            };
        });
        assert!(!s.quadrature_levels().is_empty(), "{e:?}: no coarse rules");
        let nodes = nodes_where_rules_agree(&s, &fine, Rng(11), 5.0, 7.0, &format!("{e:?}"));
        let own = s.quadrature_nodes(&[1e3, 1e3]).expect("nodes");
        assert!(
            nodes < 60 * own / 2,
            "{e:?}: mean {} of {own} nodes",
            nodes / 60
        );
    }
}

#[test]
fn rigid_links_keep_their_rule() {
    let s = System::preset("purcell").expect("preset");
    assert!(s.quadrature_levels().is_empty());
}
