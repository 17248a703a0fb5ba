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

/// The three-link (Purcell) swimmer as lumped links, independent of geoswim's
/// quadrature and frames: each link of length l = 1/3 drags at its midpoint with
/// diag(l, r l, r l³/12) (docs/physics.md §3). Returns (A, M) in the middle-link frame:
/// with D = Σ Tᵀ drag T the 5×5 dissipation matrix of (ξ, α̇) (T the link's body
/// velocity), A = D_ξξ⁻¹ D_ξα and M = D_αα − D_αξ D_ξξ⁻¹ D_ξα.
pub fn lumped_purcell_a_and_m(
    alpha: [f64; 2],
    r: f64,
) -> (nalgebra::Matrix3x2<f64>, nalgebra::Matrix2<f64>) {
    use nalgebra::{Matrix2, Matrix3, Matrix3x2, Matrix3x5, Matrix5, Vector2};
    let l = 1.0 / 3.0;
    let (a1, a2) = (alpha[0], alpha[1]);
    // link midpoints and angles in the middle-link frame, and their shape derivatives
    let links = [
        (
            (-l / 2.0 - l / 2.0 * a1.cos(), l / 2.0 * a1.sin()),
            -a1,
            [(l / 2.0 * a1.sin(), l / 2.0 * a1.cos()), (0.0, 0.0)],
            [-1.0, 0.0],
        ),
        ((0.0, 0.0), 0.0, [(0.0, 0.0), (0.0, 0.0)], [0.0, 0.0]),
        (
            (l / 2.0 + l / 2.0 * a2.cos(), l / 2.0 * a2.sin()),
            a2,
            [(0.0, 0.0), (-l / 2.0 * a2.sin(), l / 2.0 * a2.cos())],
            [0.0, 1.0],
        ),
    ];
    let mut d = Matrix5::<f64>::zeros();
    for ((x, y), th, dpos, dth) in links {
        let (s, c) = f64::sin_cos(th);
        let rot_t = Matrix2::new(c, s, -s, c);
        let mut t = Matrix3x5::<f64>::zeros();
        // translation: Rᵀ (v + ω × p + ∂p/∂α α̇); rotation: ω + ∂θ/∂α α̇
        let base = rot_t * nalgebra::Matrix2x3::new(1.0, 0.0, -y, 0.0, 1.0, x);
        for i in 0..2 {
            for k in 0..3 {
                t[(i, k)] = base[(i, k)];
            }
            for k in 0..2 {
                t[(i, 3 + k)] = (rot_t * Vector2::new(dpos[k].0, dpos[k].1))[i];
            }
        }
        t[(2, 2)] = 1.0;
        t[(2, 3)] = dth[0];
        t[(2, 4)] = dth[1];
        let drag = Matrix3::from_diagonal(&nalgebra::Vector3::new(l, r * l, r * l.powi(3) / 12.0));
        d += t.transpose() * drag * t;
    }
    let d_xx: Matrix3<f64> = d.fixed_view::<3, 3>(0, 0).into_owned();
    let d_xa: Matrix3x2<f64> = d.fixed_view::<3, 2>(0, 3).into_owned();
    let d_aa: Matrix2<f64> = d.fixed_view::<2, 2>(3, 3).into_owned();
    let inv = d_xx.try_inverse().expect("invertible drag");
    let a = inv * d_xa;
    let m = d_aa - d_xa.transpose() * inv * d_xa;
    (a, m)
}

/// Net displacement (x, y, θ) and metric cost of one period of the gait
/// `alpha(t)` (with its rate `rate(t)`), t ∈ [0, 1], for the connection and
/// metric `field`: classic RK4 on the pose (ẋ = cos θ ξx − sin θ ξy,
/// ẏ = sin θ ξx + cos θ ξy, θ̇ = ξθ, ξ = −A α̇) and Simpson's rule for
/// ∫√(α̇ᵀMα̇) dt, `steps` fixed steps — a second integrator, independent of
/// geoswim's Magnus scheme.
pub fn rk4_period(
    field: &dyn Fn([f64; 2]) -> (nalgebra::Matrix3x2<f64>, nalgebra::Matrix2<f64>),
    alpha: &dyn Fn(f64) -> [f64; 2],
    rate: &dyn Fn(f64) -> [f64; 2],
    steps: usize,
) -> ([f64; 3], f64) {
    crate::lumped_chain::rk4_pose_and_cost(
        &|t| {
            let (a, m) = field(alpha(t));
            let r = nalgebra::Vector2::from(rate(t));
            let v = -(a * r);
            (
                [v.x, v.y, v.z],
                (r.transpose() * m * r)[(0, 0)].max(0.0).sqrt(),
            )
        },
        steps,
    )
}

/// Asserts that geoswim's net displacement `d` (x, y, θ) and `cost` agree with an independent
/// integration's `(g, g_cost)`: each component within `tol`, the cost within `tol` relative.
pub fn assert_matches_independent(d: &[f64], cost: f64, (g, g_cost): ([f64; 3], f64), tol: f64) {
    for i in 0..3 {
        assert!(
            (d[i] - g[i]).abs() < tol,
            "component {i}: geoswim {} vs independent {}",
            d[i],
            g[i]
        );
    }
    assert!(
        (cost - g_cost).abs() < tol * g_cost,
        "cost: geoswim {cost} vs independent {g_cost}"
    );
}
