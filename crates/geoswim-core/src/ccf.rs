//! The constraint curvature function (PHYSICS.md §4, thesis eq. 2.26).
//!
//! For each pair of shape variables (i, j), i < j:
//!
//! DA_ij = −(∂A_j/∂α_i − ∂A_i/∂α_j) + [A_i, A_j],
//!
//! with the se(2) bracket of [`crate::se2::bracket`]. Sign: a small
//! counter-clockwise circle of radius ε around α₀ in the (αᵢ, αⱼ) plane moves
//! the body by πε² DA_ij(α₀) + o(ε²). The derivatives are fourth-order
//! differences of the exact A (not of a grid), one-sided where a kink of the
//! elongation law crosses the stencil.

use nalgebra::{Matrix3xX, Vector3};

use crate::error::Result;
use crate::se2::bracket;
use crate::system::System;

/// Step of the difference stencils, relative to max(1, |αₖ|).
pub const DIFFERENCE_STEP: f64 = 1e-3;

/// ∂A/∂αₖ at α for every k, by fourth-order differences of the exact A.
pub fn connection_derivatives(system: &System, alpha: &[f64]) -> Result<Vec<Matrix3xX<f64>>> {
    system.check_shape(alpha)?;
    derivatives_of(
        &|a: &[f64]| system.connection(a),
        alpha,
        &system.kink_planes(),
    )
}

/// ∂A/∂αₖ of any connection `f` by fourth-order central differences, one-sided
/// where one of the `kinks` (shape index, value) falls inside the stencil.
pub fn derivatives_of(
    f: &dyn Fn(&[f64]) -> Result<Matrix3xX<f64>>,
    alpha: &[f64],
    kinks: &[(usize, f64)],
) -> Result<Vec<Matrix3xX<f64>>> {
    let m = alpha.len();
    let mut out = Vec::with_capacity(m);
    for k in 0..m {
        let h = DIFFERENCE_STEP * alpha[k].abs().max(1.0);
        let at = |offset: f64| -> Result<Matrix3xX<f64>> {
            let mut a = alpha.to_vec();
            a[k] += offset * h;
            f(&a)
        };
        let crossing = kinks
            .iter()
            .filter(|(dim, _)| *dim == k)
            .map(|(_, v)| *v)
            .find(|v| (alpha[k] - v).abs() < 2.0 * h + 1e-15);
        let d = match crossing {
            None => (at(-2.0)? - at(2.0)? + (at(1.0)? - at(-1.0)?) * 8.0) / (12.0 * h),
            Some(v) => {
                // one-sided, on the side of α (forward at the kink itself)
                let s = if alpha[k] >= v { 1.0 } else { -1.0 };
                (at(0.0)? * -25.0 + at(s)? * 48.0 - at(2.0 * s)? * 36.0 + at(3.0 * s)? * 16.0
                    - at(4.0 * s)? * 3.0)
                    * (s / (12.0 * h))
            }
        };
        out.push(d);
    }
    Ok(out)
}

/// DA for every pair (i, j), i < j, from A and its derivatives.
pub fn curvature_from(a: &Matrix3xX<f64>, d: &[Matrix3xX<f64>]) -> Vec<Vector3<f64>> {
    let m = a.ncols();
    let mut out = Vec::new();
    for i in 0..m {
        for j in (i + 1)..m {
            let curl: Vector3<f64> = d[i].column(j) - d[j].column(i);
            let ai: Vector3<f64> = a.column(i).into_owned();
            let aj: Vector3<f64> = a.column(j).into_owned();
            out.push(-curl + bracket(&ai, &aj));
        }
    }
    out
}

/// The CCF at α: one twist per pair (i, j), i < j, in lexicographic order
/// (a single entry for two shape variables).
pub fn constraint_curvature(system: &System, alpha: &[f64]) -> Result<Vec<Vector3<f64>>> {
    let a = system.connection(alpha)?;
    let d = connection_derivatives(system, alpha)?;
    Ok(curvature_from(&a, &d))
}
