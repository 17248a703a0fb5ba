//! The constraint curvature function (docs/physics.md §4, thesis eq. 2.26).
//!
//! For each pair of shape variables (i, j), i < j:
//!
//! DA_ij = −(∂A_j/∂α_i − ∂A_i/∂α_j) + [A_i, A_j],
//!
//! with the se(2) bracket of [`crate::se2::bracket`]. Sign: a small
//! counter-clockwise circle of radius ε around α₀ in the (αᵢ, αⱼ) plane moves
//! the body by πε² DA_ij(α₀) + o(ε²). The derivatives are exact, from the
//! differentiated quadrature of [`crate::exact`], where the elongation law
//! allows ([`System::exact_derivatives_supported`]); otherwise, and as the
//! test oracle ([`constraint_curvature_by_differences`]), fourth-order
//! differences of the exact A (not of a grid), one-sided where a kink of the
//! elongation law crosses the stencil.

use nalgebra::{Matrix3xX, Vector3};

use crate::error::Result;
use crate::se2::bracket;
use crate::system::System;

/// Step of the difference stencils, relative to max(1, |αₖ|).
pub const DIFFERENCE_STEP: f64 = 1e-3;

/// A value just beside the kink level `v` on the side `side` (±1): v ± 10⁻³⁰⁰
/// for v = 0 (a normal number, so κ = α·mode keeps its sign), else v moved by
/// four ulps. A evaluated there is its one-sided limit to rounding.
pub fn beside(v: f64, side: f64) -> f64 {
    if v == 0.0 {
        side * 1e-300
    } else {
        v + side * 4.0 * f64::EPSILON * v.abs()
    }
}

/// The kink planes (shape index, value) on which α lies exactly.
pub fn kinks_at(alpha: &[f64], kinks: &[(usize, f64)]) -> Vec<(usize, f64)> {
    let mut on: Vec<(usize, f64)> = kinks
        .iter()
        .copied()
        .filter(|&(k, v)| alpha.get(k) == Some(&v))
        .collect();
    on.dedup_by_key(|p| p.0);
    on
}

/// The value of a quantity `f` at α under the kink convention: off every kink
/// plane, f(α); on the planes αₖ = vₖ (k in `on`, from [`kinks_at`]), the mean
/// of the one-sided limits, f evaluated at the 2^|on| points nudged to either
/// side of each plane ([`beside`]), which is the one-sided value (A is
/// continuous up to each plane from either side).
pub fn symmetric_mean<T>(
    alpha: &[f64],
    on: &[(usize, f64)],
    f: &dyn Fn(&[f64]) -> Result<T>,
    add: fn(T, T) -> T,
    scale: fn(T, f64) -> T,
) -> Result<T> {
    if on.is_empty() {
        return f(alpha);
    }
    let sides = 1usize << on.len();
    let mut total: Option<T> = None;
    for mask in 0..sides {
        let mut a = alpha.to_vec();
        for (bit, &(k, v)) in on.iter().enumerate() {
            a[k] = beside(v, if mask & (1 << bit) != 0 { 1.0 } else { -1.0 });
        }
        let value = f(&a)?;
        total = Some(match total {
            None => value,
            Some(t) => add(t, value),
        });
    }
    Ok(scale(total.expect("at least one side"), 1.0 / sides as f64))
}

/// ∂A/∂αₖ at α for every k: exact ([`System::evaluate_with_derivatives`])
/// where available, else [`connection_derivatives_by_differences`].
pub fn connection_derivatives(system: &System, alpha: &[f64]) -> Result<Vec<Matrix3xX<f64>>> {
    match system.evaluate_with_derivatives(alpha)? {
        Some(jet) => Ok(jet.connection_derivatives),
        None => connection_derivatives_by_differences(system, alpha),
    }
}

/// ∂A/∂αₖ at α for every k, by fourth-order differences of the exact A.
/// On a kink plane αₖ = v the derivative is the forward one-sided one.
pub fn connection_derivatives_by_differences(
    system: &System,
    alpha: &[f64],
) -> Result<Vec<Matrix3xX<f64>>> {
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
                // one-sided, on the side of α (forward at the kink itself, where
                // the base value is the forward limit, not the kink's mean value)
                let s = if alpha[k] >= v { 1.0 } else { -1.0 };
                let base = if alpha[k] == v {
                    let mut a = alpha.to_vec();
                    a[k] = beside(v, 1.0);
                    f(&a)?
                } else {
                    at(0.0)?
                };
                (base * -25.0 + at(s)? * 48.0 - at(2.0 * s)? * 36.0 + at(3.0 * s)? * 16.0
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
/// (a single entry for two shape variables), from the exact derivatives of A
/// where available ([`System::exact_derivatives_supported`]), else from
/// differences ([`constraint_curvature_by_differences`]).
///
/// On a kink plane (α exactly on one, [`System::kink_planes`]) the CCF is the
/// mean of its one-sided limits, as A is there (the kink convention of
/// [`crate::Elongation::stretch`]).
pub fn constraint_curvature(system: &System, alpha: &[f64]) -> Result<Vec<Vector3<f64>>> {
    Ok(connection_and_curvature(system, alpha)?.1)
}

/// [`System::evaluate`] at α (off kink planes) and the CCF there, sharing
/// one pass of the quadrature when the derivatives are exact.
pub fn connection_and_curvature(
    system: &System,
    alpha: &[f64],
) -> Result<(Option<crate::ConnectionPoint>, Vec<Vector3<f64>>)> {
    system.check_shape(alpha)?;
    let kinks = system.kink_planes();
    let on = kinks_at(alpha, &kinks);
    if on.is_empty()
        && let Some(jet) = system.evaluate_with_derivatives(alpha)?
    {
        let d = curvature_from(&jet.point.connection, &jet.connection_derivatives);
        return Ok((Some(jet.point), d));
    }
    let one = |a: &[f64]| -> Result<Vec<Vector3<f64>>> {
        if let Some(jet) = system.evaluate_with_derivatives(a)? {
            return Ok(curvature_from(
                &jet.point.connection,
                &jet.connection_derivatives,
            ));
        }
        let c = system.connection(a)?;
        let d = derivatives_of(&|x: &[f64]| system.connection(x), a, &kinks)?;
        Ok(curvature_from(&c, &d))
    };
    let d = symmetric_mean(
        alpha,
        &on,
        &one,
        |a, b| a.into_iter().zip(b).map(|(x, y)| x + y).collect(),
        |a, s| a.into_iter().map(|x| x * s).collect(),
    )?;
    Ok((None, d))
}

/// The CCF at α from fourth-order differences of the exact A (the previous
/// method, kept as the test oracle of the exact one).
pub fn constraint_curvature_by_differences(
    system: &System,
    alpha: &[f64],
) -> Result<Vec<Vector3<f64>>> {
    system.check_shape(alpha)?;
    let kinks = system.kink_planes();
    let one = |a: &[f64]| -> Result<Vec<Vector3<f64>>> {
        let c = system.connection(a)?;
        let d = derivatives_of(&|x: &[f64]| system.connection(x), a, &kinks)?;
        Ok(curvature_from(&c, &d))
    };
    symmetric_mean(
        alpha,
        &kinks_at(alpha, &kinks),
        &one,
        |a, b| a.into_iter().zip(b).map(|(x, y)| x + y).collect(),
        |a, s| a.into_iter().map(|x| x * s).collect(),
    )
}
