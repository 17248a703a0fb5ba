//! The kNN's standard errors: a delete-one-pass jackknife over the passes of the recording
//! through a node's neighbourhood (issue 13).
//!
//! A neighbourhood of k samples is made of G *passes*: chains of samples of one run, each
//! within [`HAC_LAG`] frames of the previous one. The noise of the extracted velocities is
//! strongly correlated within a pass and independent between passes, and with a handful of
//! passes and m + m² unknowns the regression absorbs much of each pass's common error, so any
//! variance estimated from the *residuals* (least squares times the serial-correlation
//! inflation √f) is too small. The jackknife re-fits the regression without each pass c,
//!
//!   β₍₋c₎ = (XᵀX − X_cᵀX_c)⁻¹ (Xᵀy − X_cᵀy_c),
//!   Cov_J(β) = (G − 1)/G · Σ_c (β₍₋c₎ − β̂)(β₍₋c₎ − β̂)ᵀ,
//!
//! (the CR3 cluster-robust covariance, conservative for few clusters) and is used where all G
//! refits are defined and G > m + m²; elsewhere the inflated least-squares covariance stands.

use nalgebra::DMatrix;

use super::HAC_LAG;
use super::knn_nd::SamplesNd;

/// The passes of the neighbourhood `order` (sample indices, sorted): index ranges into `order`.
pub(super) fn passes(samples: &SamplesNd, order: &[usize]) -> Vec<std::ops::Range<usize>> {
    let mut out = Vec::new();
    let mut start = 0;
    for q in 1..=order.len() {
        let split = q == order.len()
            || order[q] - order[q - 1] > HAC_LAG
            || samples.run_of(order[q]) != samples.run_of(order[q - 1]);
        if split {
            out.push(start..q);
            start = q;
        }
    }
    out
}

/// The delete-one-pass jackknife covariance of the three components' coefficients (module
/// docs), in the coefficients' own units; None where it is not defined (G ≤ unknowns, or a refit
/// without some pass has condition above `max_condition`).
///
/// `rows[q]` is the design row of sample `order[q]`, `y[q]` its body velocity, `xtx`/`xty` the
/// full normal equations, `betas` their solution and `common` the column scale.
pub(super) fn jackknife(
    samples: &SamplesNd,
    order: &[usize],
    rows: &[Vec<f64>],
    xtx: &DMatrix<f64>,
    xty: &[Vec<f64>; 3],
    betas: &[Vec<f64>],
    common: f64,
    max_condition: f64,
) -> Option<[DMatrix<f64>; 3]> {
    let u = xtx.nrows();
    let groups = passes(samples, order);
    let g = groups.len();
    if g <= u {
        return None;
    }
    let mut cov = [0, 1, 2].map(|_| DMatrix::<f64>::zeros(u, u));
    for range in groups {
        let mut a = xtx.clone();
        let mut b = xty.clone();
        for q in range {
            let x = &rows[q];
            let p = order[q];
            for r in 0..u {
                for c in 0..u {
                    a[(r, c)] -= x[r] * x[c];
                }
                for i in 0..3 {
                    b[i][r] -= x[r] * samples.xi[p][i];
                }
            }
        }
        let inv = super::knn_nd::conditioned_inverse(&a, common, max_condition)?;
        for i in 0..3 {
            let d: Vec<f64> = (0..u)
                .map(|r| (0..u).map(|c| inv[(r, c)] * b[i][c]).sum::<f64>() - betas[i][r])
                .collect();
            for r in 0..u {
                for c in 0..u {
                    cov[i][(r, c)] += d[r] * d[c];
                }
            }
        }
    }
    // (G − 1)/G, and the t quantile of G − 1 degrees of freedom over the normal one, so that
    // ±z se (z = 1.96 ≈ 2) is the t interval.
    let t = t975(g as f64 - 1.0) / Z975;
    let f = (g as f64 - 1.0) / g as f64 * t * t;
    for c in &mut cov {
        *c *= f;
    }
    Some(cov)
}

/// The two-sided 95 % normal quantile.
const Z975: f64 = 1.959_963_984_540_054;

/// The 97.5 % quantile of Student's t with ν degrees of freedom, by the Cornish–Fisher expansion
/// in 1/ν (Abramowitz & Stegun 26.7.5; error < 2·10⁻³ for ν ≥ 3, exact as ν → ∞).
pub(super) fn t975(nu: f64) -> f64 {
    let z = Z975;
    let (z3, z5, z7, z9) = (z.powi(3), z.powi(5), z.powi(7), z.powi(9));
    let g1 = (z3 + z) / 4.0;
    let g2 = (5.0 * z5 + 16.0 * z3 + 3.0 * z) / 96.0;
    let g3 = (3.0 * z7 + 19.0 * z5 + 17.0 * z3 - 15.0 * z) / 384.0;
    let g4 = (79.0 * z9 + 776.0 * z7 + 1482.0 * z5 - 1920.0 * z3 - 945.0 * z) / 92160.0;
    z + g1 / nu + g2 / nu.powi(2) + g3 / nu.powi(3) + g4 / nu.powi(4)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn t_quantiles_match_the_tables() {
        // t_0.975 for ν = 3, 6, 10, 30 (statistical tables) and the normal limit.
        for (nu, t) in [(3.0, 3.182), (6.0, 2.447), (10.0, 2.228), (30.0, 2.042)] {
            assert!(
                (t975(nu) - t).abs() < 3e-3 * t,
                "ν {nu}: {} vs {t}",
                t975(nu)
            );
        }
        assert!((t975(1e12) - 1.959_964).abs() < 1e-6);
    }

    #[test]
    fn passes_split_at_gaps_and_runs() {
        let mut s = SamplesNd::new(1);
        for p in 0..300 {
            if p == 200 {
                s.break_run();
            }
            s.push(&[p as f64], &[1.0], [0.0; 3]);
        }
        // 0..10, then 100..110 (a gap of 90 > HAC_LAG frames), then 195..205 across the run break.
        let order: Vec<usize> = (0..10).chain(100..110).chain(195..205).collect();
        let p = passes(&s, &order);
        assert_eq!(p, vec![0..10, 10..20, 20..25, 25..30]);
    }
}
