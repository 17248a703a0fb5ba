//! Headline numbers, with their signs, against independent derivations
//! (docs/references.md lists where every value in the tests comes from):
//!
//! * the radius-1 Purcell circle's net displacement (x, y, θ) and cost against the
//!   lumped three-link model integrated by a fixed-step RK4 (`common.rs`), which
//!   shares no code with geoswim's quadrature, frames or Magnus integrator;
//! * the sign of the x motion of small circles against the closed form
//!   DA_x(0) = −5/243 (small-loop identity, docs/physics.md §4).
use crate::common;
use std::f64::consts::PI;

use common::*;
use geoswim_core::se2::coordinates;
use geoswim_core::{Gait, SimulationSettings, System};

fn tight() -> SimulationSettings {
    SimulationSettings {
        tolerance: 1e-11,
        ..SimulationSettings::default()
    }
}

/// The counter-clockwise circle of docs/interfaces.md §3: α = c + R(cos 2πt, sin 2πt).
fn circle_paths(c: [f64; 2], radius: f64) -> (impl Fn(f64) -> [f64; 2], impl Fn(f64) -> [f64; 2]) {
    let w = 2.0 * PI;
    (
        move |t: f64| [c[0] + radius * (w * t).cos(), c[1] + radius * (w * t).sin()],
        move |t: f64| [-radius * w * (w * t).sin(), radius * w * (w * t).cos()],
    )
}

/// The radius-1 Purcell circle's net displacement (x, y, θ) and cost, pinned with their
/// signs (crates/geoswim-cli/tests/it/cli.rs uses them too): the lumped-link model + RK4 of
/// this file (2000 steps), docs/references.md. √(x² + y²) = 0.0512808, the reference
/// program's 0.051281 (docs/physics.md §4).
const PURCELL_R1_DISPLACEMENT: [f64; 3] = [-0.049_499_02, 0.013_400_37, 0.0];
const PURCELL_R1_COST: f64 = 0.512_235_41;

#[test]
fn purcell_radius_one_circle_matches_the_lumped_model_with_sign() {
    let s = System::preset("purcell").expect("preset");
    let r = s
        .simulate(&Gait::circle([0.0, 0.0], 1.0), &tight())
        .expect("simulate");
    let (alpha, rate) = circle_paths([0.0, 0.0], 1.0);
    let (g, cost) = rk4_period(&|a| lumped_purcell_a_and_m(a, 2.0), &alpha, &rate, 4000);
    let d = coordinates(&r.pose);
    eprintln!(
        "geoswim {d:?} cost {}; lumped+RK4 {g:?} cost {cost}",
        r.cost
    );
    assert_matches_independent(d.as_slice(), r.cost, (g, cost), 1e-9);
    for i in 0..3 {
        assert!(
            (g[i] - PURCELL_R1_DISPLACEMENT[i]).abs() < 2e-8,
            "pinned component {i}: {} vs {}",
            g[i],
            PURCELL_R1_DISPLACEMENT[i]
        );
    }
    assert!((cost - PURCELL_R1_COST).abs() < 2e-8, "{cost}");
    assert!(
        (d.xy().norm() - 0.051281).abs() < 1e-6,
        "the reference program's |g|"
    );
}

#[test]
fn purcell_reference_point_is_the_lumped_model() {
    // the reference program's A(0.5, −0.3) (docs/references.md), reproduced by the lumped links
    let (a, _) = lumped_purcell_a_and_m([0.5, -0.3], 2.0);
    let expected = [
        [0.0309951, 0.0258181],
        [0.0499102, 0.0504971],
        [-0.2595984, 0.2683278],
    ];
    for r in 0..3 {
        for c in 0..2 {
            assert!(
                (a[(r, c)] - expected[r][c]).abs() < 6e-8,
                "A[{r}][{c}] = {} vs {}",
                a[(r, c)],
                expected[r][c]
            );
        }
    }
    // and the straight shape's closed form
    let (a0, _) = lumped_purcell_a_and_m([0.0, 0.0], 2.0);
    let closed = [
        [0.0, 0.0],
        [1.0 / 18.0, 1.0 / 18.0],
        [-7.0 / 27.0, 7.0 / 27.0],
    ];
    for r in 0..3 {
        for c in 0..2 {
            assert!((a0[(r, c)] - closed[r][c]).abs() < 1e-15, "A0[{r}][{c}]");
        }
    }
}

/// DA = −(∂A₂/∂α₁ − ∂A₁/∂α₂) + [A₁, A₂] of the lumped model, by central differences.
fn lumped_ccf(alpha: [f64; 2]) -> [f64; 3] {
    let h = 1e-4;
    let col = |a: [f64; 2], j: usize| {
        let (m, _) = lumped_purcell_a_and_m(a, 2.0);
        [m[(0, j)], m[(1, j)], m[(2, j)]]
    };
    let d = |j: usize, k: usize| -> [f64; 3] {
        let (mut p, mut q) = (alpha, alpha);
        p[k] += h;
        q[k] -= h;
        let (a, b) = (col(p, j), col(q, j));
        [0, 1, 2].map(|i| (a[i] - b[i]) / (2.0 * h))
    };
    let (d21, d12) = (d(1, 0), d(0, 1));
    let (a1, a2) = (col(alpha, 0), col(alpha, 1));
    // se(2) bracket [a, b] = (a_y b_θ − b_y a_θ, b_x a_θ − a_x b_θ, 0)
    let br = [
        a1[1] * a2[2] - a2[1] * a1[2],
        a2[0] * a1[2] - a1[0] * a2[2],
        0.0,
    ];
    [0, 1, 2].map(|i| -(d21[i] - d12[i]) + br[i])
}

#[test]
fn purcell_ccf_at_the_straight_shape_is_minus_5_over_243_by_the_lumped_model() {
    let c = lumped_ccf([0.0, 0.0]);
    assert!((c[0] + 5.0 / 243.0).abs() < 1e-8, "{c:?}");
    assert!(c[1].abs() < 1e-10 && c[2].abs() < 1e-10, "{c:?}");
    let s = System::preset("purcell").expect("preset");
    let g = geoswim_core::constraint_curvature(&s, &[0.3, -0.7]).expect("ccf")[0];
    let l = lumped_ccf([0.3, -0.7]);
    for i in 0..3 {
        assert!((g[i] - l[i]).abs() < 1e-7, "DA[{i}] {} vs {}", g[i], l[i]);
    }
}

#[test]
fn small_counter_clockwise_circles_move_purcell_backwards() {
    // small-loop identity: g ≈ πε² DA(0), DA_x(0) = −5/243 < 0 (closed form)
    let s = System::preset("purcell").expect("preset");
    let eps = 0.05;
    let r = s
        .simulate(&Gait::circle([0.0, 0.0], eps), &tight())
        .expect("simulate");
    let expected = PI * eps * eps * (-5.0 / 243.0);
    let x = r.displacement.x;
    assert!(x < 0.0, "{x}");
    assert!(
        (x - expected).abs() < 1e-2 * expected.abs(),
        "{x} vs {expected}"
    );
}
