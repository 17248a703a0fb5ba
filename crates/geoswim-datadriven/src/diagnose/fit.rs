//! Bounded Levenberg–Marquardt on a weighted residual vector, with finite-difference Jacobians.
//!
//! Minimises ½‖r(p)‖² over the box lo ≤ p ≤ hi: steps solve (JᵀJ + μ diag(JᵀJ)) δ = −Jᵀr,
//! are projected onto the box, and are accepted when they lower the cost (μ shrinks) or
//! rejected (μ grows). The parameter covariance is (JᵀJ)⁻¹ s², s² = ‖r‖²/(n − p).

use nalgebra::{DMatrix, DVector};

use crate::error::Result;

/// The outcome of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct FitResult {
    /// Best parameters.
    pub params: Vec<f64>,
    /// ‖r‖² at the best parameters.
    pub rss: f64,
    /// Covariance of the parameters (row-major p×p), from the Gauss–Newton approximation.
    pub covariance: Vec<f64>,
    /// Cost evaluations used.
    pub evaluations: usize,
}

/// Fits `residual` starting from `start` within `bounds`.
pub fn levenberg_marquardt<F>(
    residual: F,
    start: &[f64],
    bounds: &[(f64, f64)],
    max_iterations: usize,
) -> Result<FitResult>
where
    F: Fn(&[f64]) -> Result<Vec<f64>>,
{
    let p = start.len();
    let clamp = |x: &mut [f64]| {
        for (v, (lo, hi)) in x.iter_mut().zip(bounds) {
            *v = v.clamp(*lo, *hi);
        }
    };
    let mut x = start.to_vec();
    clamp(&mut x);
    let mut r = residual(&x)?;
    let mut cost: f64 = r.iter().map(|v| v * v).sum();
    let mut evaluations = 1;
    let mut mu = 1e-3;
    let mut jac = DMatrix::<f64>::zeros(r.len(), p);
    for _ in 0..max_iterations {
        // Forward differences, stepping inward at an upper bound.
        for j in 0..p {
            let h = 1e-5 * x[j].abs().max(1e-2);
            let mut xp = x.clone();
            let step = if xp[j] + h > bounds[j].1 { -h } else { h };
            xp[j] += step;
            let rp = residual(&xp)?;
            evaluations += 1;
            for i in 0..r.len() {
                jac[(i, j)] = (rp[i] - r[i]) / step;
            }
        }
        let jt = jac.transpose();
        let jtj = &jt * &jac;
        let g = &jt * DVector::from_vec(r.clone());
        let mut improved = false;
        for _ in 0..12 {
            let mut a = jtj.clone();
            for j in 0..p {
                a[(j, j)] += mu * jtj[(j, j)].max(1e-12);
            }
            let Some(chol) = a.cholesky() else {
                mu *= 10.0;
                continue;
            };
            let delta = chol.solve(&(-&g));
            let mut xn: Vec<f64> = x.iter().zip(delta.iter()).map(|(a, d)| a + d).collect();
            clamp(&mut xn);
            let rn = residual(&xn)?;
            evaluations += 1;
            let cn: f64 = rn.iter().map(|v| v * v).sum();
            if cn < cost {
                let rel = (cost - cn) / cost.max(1e-300);
                x = xn;
                r = rn;
                cost = cn;
                mu = (mu * 0.3).max(1e-9);
                improved = rel > 1e-7;
                break;
            }
            mu *= 10.0;
        }
        if !improved {
            break;
        }
    }
    // Covariance at the optimum.
    let n = r.len();
    let dof = (n as f64 - p as f64).max(1.0);
    let jtj = jac.transpose() * &jac;
    let covariance = match jtj.clone().try_inverse() {
        Some(inv) => (inv * (cost / dof)).iter().copied().collect::<Vec<f64>>(),
        None => vec![f64::NAN; p * p],
    };
    // nalgebra iterates column-major; the matrix is symmetric, so the order does not matter.
    Ok(FitResult {
        params: x,
        rss: cost,
        covariance,
        evaluations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fits_a_nonlinear_model_and_respects_bounds() {
        let xs: Vec<f64> = (0..50).map(|i| i as f64 * 0.1).collect();
        let data: Vec<f64> = xs.iter().map(|x| 2.0 * (-0.7 * x).exp() + 0.3).collect();
        let res = |p: &[f64]| -> Result<Vec<f64>> {
            Ok(xs
                .iter()
                .zip(&data)
                .map(|(x, y)| p[0] * (-p[1] * x).exp() + p[2] - y)
                .collect())
        };
        let f = levenberg_marquardt(
            res,
            &[1.0, 0.2, 0.0],
            &[(0.0, 10.0), (0.0, 5.0), (-1.0, 1.0)],
            100,
        )
        .expect("fit");
        assert!(
            (f.params[0] - 2.0).abs() < 1e-6
                && (f.params[1] - 0.7).abs() < 1e-6
                && (f.params[2] - 0.3).abs() < 1e-6,
            "{:?}",
            f.params
        );
        let bounded = levenberg_marquardt(
            res,
            &[1.0, 0.2, 0.0],
            &[(0.0, 1.5), (0.0, 5.0), (-1.0, 1.0)],
            100,
        )
        .expect("fit");
        assert!(bounded.params[0] <= 1.5 + 1e-15);
    }
}
