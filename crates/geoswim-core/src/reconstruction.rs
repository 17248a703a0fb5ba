//! The reconstruction equation ġ = g ξ̂ on SE(2) (docs/physics.md §4).
//!
//! ξ(t) depends only on time along a prescribed shape path, so a Magnus
//! integrator is exact in its group structure: each step multiplies by
//! exp(Ω) with the fourth-order Magnus term for right multiplication,
//!
//! Ω = h/2 (ξ₁ + ξ₂) + (√3/12) h² [ξ₁, ξ₂],
//!
//! ξ₁, ξ₂ at the two Gauss points t + (½ ∓ √3/6) h.

use nalgebra::{DVector, Isometry2, Vector3};

use crate::error::Result;
use crate::se2::{bracket, exp};
use crate::system::System;

/// Integrates ġ = g ξ̂(t) from g(t0) = identity with `steps` fourth-order
/// Magnus steps.
pub fn integrate_body_velocity<F>(
    mut xi: F,
    t0: f64,
    t1: f64,
    steps: usize,
) -> Result<Isometry2<f64>>
where
    F: FnMut(f64) -> Result<Vector3<f64>>,
{
    let steps = steps.max(1);
    let h = (t1 - t0) / steps as f64;
    let c = 3f64.sqrt() / 6.0;
    let mut g = Isometry2::identity();
    for k in 0..steps {
        let t = t0 + k as f64 * h;
        let x1 = xi(t + (0.5 - c) * h)?;
        let x2 = xi(t + (0.5 + c) * h)?;
        let omega = (x1 + x2) * (0.5 * h) + bracket(&x1, &x2) * (3f64.sqrt() / 12.0 * h * h);
        g *= exp(&omega);
    }
    Ok(g)
}

impl System {
    /// Net motion g(t1) of the base frame along a shape path, where
    /// `path(t)` returns (α(t), α̇(t)); ξ = −A(α) α̇ with the exact A.
    pub fn displacement_along<P>(
        &self,
        mut path: P,
        t0: f64,
        t1: f64,
        steps: usize,
    ) -> Result<Isometry2<f64>>
    where
        P: FnMut(f64) -> (Vec<f64>, Vec<f64>),
    {
        integrate_body_velocity(
            |t| {
                let (alpha, rate) = path(t);
                let a = self.connection(&alpha)?;
                let v: Vector3<f64> = -(a * DVector::from_vec(rate));
                Ok(v)
            },
            t0,
            t1,
            steps,
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::se2::{coordinates, log};

    #[test]
    fn magnus_is_fourth_order_and_exact_for_constant_velocity() {
        let constant = Vector3::new(0.3, -0.2, 1.3);
        let g = integrate_body_velocity(|_| Ok(constant), 0.0, 1.0, 3).expect("finite");
        assert!((log(&g) - constant).norm() < 1e-14);
        // a non-commuting, time-varying body velocity
        let xi = |t: f64| Ok(Vector3::new((3.0 * t).cos(), t * t, 2.0 * (2.0 * t).sin()));
        let fine = coordinates(&integrate_body_velocity(xi, 0.0, 1.0, 4096).expect("finite"));
        let e1 =
            (coordinates(&integrate_body_velocity(xi, 0.0, 1.0, 16).expect("f")) - fine).norm();
        let e2 =
            (coordinates(&integrate_body_velocity(xi, 0.0, 1.0, 32).expect("f")) - fine).norm();
        let order = (e1 / e2).log2();
        assert!(
            order > 3.7 && order < 4.5,
            "observed order {order} ({e1}, {e2})"
        );
    }
}
