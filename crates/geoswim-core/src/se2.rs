//! The planar rigid-motion group SE(2) and its Lie algebra se(2).
//!
//! Poses are [`Isometry2`]; twists (body velocities) are `Vector3` (x, y, θ).
//! Conventions: g = (R(θ), t); the adjoint is
//! Ad_g (v, ω) = (R v + ω (t_y, −t_x), ω); the bracket is the commutator of
//! hat matrices, [a, b] = (a_y b_θ − b_y a_θ, b_x a_θ − a_x b_θ, 0).

use nalgebra::{Isometry2, Matrix3, Vector2, Vector3};

/// The pose with position (x, y) and heading θ.
pub fn pose(x: f64, y: f64, theta: f64) -> Isometry2<f64> {
    Isometry2::new(Vector2::new(x, y), theta)
}

/// (x, y, θ) of a pose, θ in (−π, π].
pub fn coordinates(g: &Isometry2<f64>) -> Vector3<f64> {
    Vector3::new(g.translation.x, g.translation.y, g.rotation.angle())
}

/// The 3×3 adjoint matrix Ad_g acting on twists (x, y, θ).
pub fn adjoint(g: &Isometry2<f64>) -> Matrix3<f64> {
    let (s, c) = g.rotation.angle().sin_cos();
    let (tx, ty) = (g.translation.x, g.translation.y);
    Matrix3::new(c, -s, ty, s, c, -tx, 0.0, 0.0, 1.0)
}

/// The se(2) bracket [a, b] (commutator of the hat matrices).
pub fn bracket(a: &Vector3<f64>, b: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(a.y * b.z - b.y * a.z, b.x * a.z - a.x * b.z, 0.0)
}

/// The group exponential: the pose reached from the identity by moving with
/// constant body velocity `xi` for unit time.
pub fn exp(xi: &Vector3<f64>) -> Isometry2<f64> {
    let w = xi.z;
    // V = [[sin w / w, -(1 - cos w)/w], [(1 - cos w)/w, sin w / w]]
    let (a, b) = if w.abs() < 1e-6 {
        let w2 = w * w;
        (1.0 - w2 / 6.0 + w2 * w2 / 120.0, w / 2.0 - w * w2 / 24.0)
    } else {
        (w.sin() / w, (1.0 - w.cos()) / w)
    };
    pose(a * xi.x - b * xi.y, b * xi.x + a * xi.y, w)
}

/// The group logarithm, inverse of [`exp`] for |θ| < π.
pub fn log(g: &Isometry2<f64>) -> Vector3<f64> {
    let w = g.rotation.angle();
    let (a, b) = if w.abs() < 1e-6 {
        let w2 = w * w;
        (1.0 - w2 / 6.0 + w2 * w2 / 120.0, w / 2.0 - w * w2 / 24.0)
    } else {
        (w.sin() / w, (1.0 - w.cos()) / w)
    };
    let det = a * a + b * b;
    let (x, y) = (g.translation.x, g.translation.y);
    Vector3::new((a * x + b * y) / det, (-b * x + a * y) / det, w)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exp_log_round_trip_and_adjoint_conjugation() {
        let xi = Vector3::new(0.3, -0.7, 1.1);
        assert!((log(&exp(&xi)) - xi).norm() < 1e-14);
        let small = Vector3::new(0.3, -0.7, 1e-9);
        assert!((log(&exp(&small)) - small).norm() < 1e-14);
        // g exp(ξ) g⁻¹ = exp(Ad_g ξ)
        let g = pose(0.4, -1.2, 0.9);
        let lhs = g * exp(&xi) * g.inverse();
        let rhs = exp(&(adjoint(&g) * xi));
        assert!((coordinates(&lhs) - coordinates(&rhs)).norm() < 1e-14);
    }

    #[test]
    fn bracket_is_the_hat_commutator() {
        let hat = |v: &Vector3<f64>| Matrix3::new(0.0, -v.z, v.x, v.z, 0.0, v.y, 0.0, 0.0, 0.0);
        let a = Vector3::new(0.2, -0.5, 0.7);
        let b = Vector3::new(-1.1, 0.4, 0.3);
        let c = hat(&a) * hat(&b) - hat(&b) * hat(&a);
        let br = bracket(&a, &b);
        assert!((Vector3::new(c[(0, 2)], c[(1, 2)], c[(1, 0)]) - br).norm() < 1e-15);
    }
}
