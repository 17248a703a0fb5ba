//! The penalised least squares of the smooth fits, shared by the planar and the m-D fit:
//! per-fold normal equations, the blocked K-fold cross-validation of λ, the penalised solve and
//! the block-sandwich residual sums (the equations are in [`super`]'s documentation).
//!
//!   ĉ_i = (XᵀX + λ_i P + ρ I)⁻¹ Xᵀy_i,   CV_i(λ) = Σ_f ‖y_f,i − X_f ĉ_i^(−f)(λ)‖² / n,
//!   Ω_i = Σ_b s_b s_bᵀ,   s_b = Σ_{q∈b} x_q e_q,i.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use crate::error::{Error, Result};

/// Per-fold normal equations.
pub(in crate::empirical) struct Normal {
    pub(in crate::empirical) xtx: Vec<f64>,
    xty: [Vec<f64>; 3],
    yty: [f64; 3],
    count: usize,
}

impl Normal {
    fn new(p: usize) -> Self {
        Self::with_xtx(p, true)
    }

    /// With `xtx` false XᵀX is left empty (a pass that only forms Xᵀy).
    fn with_xtx(p: usize, xtx: bool) -> Self {
        Normal {
            xtx: if xtx { vec![0.0; p * p] } else { Vec::new() },
            xty: [vec![0.0; p], vec![0.0; p], vec![0.0; p]],
            yty: [0.0; 3],
            count: 0,
        }
    }

    fn add(&mut self, other: &Normal) {
        for (a, b) in self.xtx.iter_mut().zip(&other.xtx) {
            *a += b;
        }
        for i in 0..3 {
            for (a, b) in self.xty[i].iter_mut().zip(&other.xty[i]) {
                *a += b;
            }
            self.yty[i] += other.yty[i];
        }
        self.count += other.count;
    }
}

fn to_matrix(v: &[f64], p: usize) -> DMatrix<f64> {
    // Only the upper triangle was accumulated.
    let mut m = DMatrix::<f64>::from_row_slice(p, p, v);
    for r in 0..p {
        for c in 0..r {
            m[(r, c)] = m[(c, r)];
        }
    }
    m
}

/// Cholesky factor of a symmetric positive definite matrix (faer's blocked LLᵀ; None if not
/// positive definite).
struct Chol(faer::linalg::solvers::Llt<f64>);

impl Chol {
    fn new(h: &DMatrix<f64>) -> Option<Self> {
        Self::of(&faer::Mat::<f64>::from_fn(h.nrows(), h.ncols(), |i, j| {
            h[(i, j)]
        }))
    }

    fn of(h: &faer::Mat<f64>) -> Option<Self> {
        h.llt(faer::Side::Lower).ok().map(Chol)
    }

    fn solve(&self, rhs: &DVector<f64>) -> DVector<f64> {
        use faer::linalg::solvers::Solve;
        let mut x = faer::Mat::<f64>::from_fn(rhs.len(), 1, |i, _| rhs[i]);
        self.0.solve_in_place(x.as_mut());
        DVector::from_fn(rhs.len(), |i, _| x[(i, 0)])
    }

    fn inverse(&self) -> DMatrix<f64> {
        use faer::linalg::solvers::DenseSolveCore;
        let inv = self.0.inverse();
        DMatrix::from_fn(inv.nrows(), inv.ncols(), |i, j| inv[(i, j)])
    }
}

/// The observations of a linear regression y_q = x_q · c_i + e_q,i shared by the three
/// components: a sparse design row (indices strictly ascending) and the three responses.
pub(in crate::empirical) trait Observations: Sync {
    /// Writes the design row of observation q into `row` (cleared first) and returns y_q.
    fn row(&self, q: usize, row: &mut Vec<(usize, f64)>) -> [f64; 3];
}

/// Per-fold normal equations of the observations, block b in fold b mod k (in parallel).
/// With `xtx` false only Xᵀy and yᵀy are accumulated (XᵀX left zero: the design of a later
/// pass of the position domain is the same, only its responses change).
pub(in crate::empirical) fn accumulate(
    obs: &dyn Observations,
    blk: &[(usize, usize)],
    p: usize,
    k: usize,
    xtx: bool,
) -> Vec<Normal> {
    let chunk = blk
        .len()
        .div_ceil(rayon::current_num_threads().max(1) * 4)
        .max(1);
    blk.par_chunks(chunk)
        .enumerate()
        .map(|(ci, bs)| {
            let mut acc: Vec<Normal> = (0..k).map(|_| Normal::with_xtx(p, xtx)).collect();
            let mut row = Vec::with_capacity(64);
            for (bi, &(s, e)) in bs.iter().enumerate() {
                let f = &mut acc[(ci * chunk + bi) % k];
                for q in s..e {
                    let y = obs.row(q, &mut row);
                    if xtx {
                        for (a, &(ia, va)) in row.iter().enumerate() {
                            let out = &mut f.xtx[ia * p..(ia + 1) * p];
                            for &(ib, vb) in &row[a..] {
                                out[ib] += va * vb;
                            }
                        }
                    }
                    for i in 0..3 {
                        for &(ia, va) in &row {
                            f.xty[i][ia] += va * y[i];
                        }
                        f.yty[i] += y[i] * y[i];
                    }
                    f.count += 1;
                }
            }
            acc
        })
        .reduce(
            || (0..k).map(|_| Normal::with_xtx(p, xtx)).collect(),
            |mut a, b| {
                for (x, y) in a.iter_mut().zip(&b) {
                    x.add(y);
                }
                a
            },
        )
}

pub(in crate::empirical) fn sum_folds(folds: &[Normal], p: usize) -> Normal {
    let mut total = Normal::new(p);
    for f in folds {
        total.add(f);
    }
    total
}

/// Blocked cross-validation over `lambdas`: the best index per component and the curve.
#[allow(clippy::type_complexity)]
pub(in crate::empirical) fn cross_validate(
    folds: &[Normal],
    total: &Normal,
    pen: &DMatrix<f64>,
    lambdas: &[f64],
    ridge: f64,
) -> Result<([(f64, usize); 3], Vec<(f64, [f64; 3])>)> {
    let p = pen.nrows();
    let k = folds.len();
    let xtx = to_matrix(&total.xtx, p);
    let xtx_fold: Vec<DMatrix<f64>> = folds.iter().map(|f| to_matrix(&f.xtx, p)).collect();
    // XᵀX of the other folds, formed once per fold; each job adds its λ P + ridge I.
    let rest: Vec<faer::Mat<f64>> = xtx_fold
        .par_iter()
        .map(|g| faer::Mat::from_fn(p, p, |r, c| xtx[(r, c)] - g[(r, c)]))
        .collect();
    let jobs: Vec<(usize, usize)> = (0..lambdas.len())
        .flat_map(|l| (0..k).map(move |f| (l, f)))
        .collect();
    let errs: Vec<Option<[f64; 3]>> = jobs
        .par_iter()
        .map(|&(l, f)| {
            let (base, lam) = (&rest[f], lambdas[l]);
            let h = faer::Mat::from_fn(p, p, |r, c| {
                let v = base[(r, c)] + pen[(r, c)] * lam;
                if r == c { v + ridge } else { v }
            });
            let ch = Chol::of(&h)?;
            let g = &xtx_fold[f];
            Some([0, 1, 2].map(|i| {
                let rhs = DVector::from_iterator(
                    p,
                    total.xty[i]
                        .iter()
                        .zip(&folds[f].xty[i])
                        .map(|(a, b)| a - b),
                );
                let c = ch.solve(&rhs);
                let xy = DVector::from_column_slice(&folds[f].xty[i]);
                folds[f].yty[i] - 2.0 * c.dot(&xy) + (g * &c).dot(&c)
            }))
        })
        .collect();
    let mut best = [(f64::INFINITY, 0usize); 3];
    let mut curve = Vec::new();
    for l in 0..lambdas.len() {
        let mut sse = [0.0; 3];
        let mut ok = true;
        for f in 0..k {
            match errs[l * k + f] {
                Some(e) => (0..3).for_each(|i| sse[i] += e[i]),
                None => ok = false,
            }
        }
        if !ok {
            continue;
        }
        let mse = sse.map(|e| e / total.count as f64);
        curve.push((lambdas[l], mse));
        for i in 0..3 {
            if mse[i] < best[i].0 {
                best[i] = (mse[i], l);
            }
        }
    }
    if best.iter().any(|b| !b.0.is_finite()) {
        return Err(Error::data(
            "samples",
            "the smooth fit's normal equations are singular for every penalty",
        ));
    }
    Ok((best, curve))
}

/// Coefficients per component and (if asked) the inverse Hessians.
pub(in crate::empirical) type Solution = (Vec<DVector<f64>>, Vec<DMatrix<f64>>);

/// The penalised solutions ĉ_i = (XᵀX + λ_i P + ridge)⁻¹ Xᵀy_i and, if asked, the inverses.
pub(in crate::empirical) fn solve_all(
    total: &Normal,
    pen: &DMatrix<f64>,
    lambda: [f64; 3],
    ridge: f64,
    inverse: bool,
) -> Result<Solution> {
    let p = pen.nrows();
    let xtx = to_matrix(&total.xtx, p);
    // The three components in parallel (each its own factorisation).
    let parts: Vec<(DVector<f64>, Option<DMatrix<f64>>)> = (0..3)
        .into_par_iter()
        .map(|i| {
            let mut h = &xtx + pen * lambda[i];
            for d in 0..p {
                h[(d, d)] += ridge;
            }
            let ch = Chol::new(&h).ok_or_else(|| {
                Error::data("samples", "the smooth fit's normal equations are singular")
            })?;
            let c = ch.solve(&DVector::from_column_slice(&total.xty[i]));
            Ok((c, inverse.then(|| ch.inverse())))
        })
        .collect::<Result<_>>()?;
    let mut coef = Vec::new();
    let mut hinv = Vec::new();
    for (c, h) in parts {
        coef.push(c);
        hinv.extend(h);
    }
    Ok((coef, hinv))
}

/// Residual statistics of the observations at `coef`: the block-score outer products
/// Σ_b s_b s_bᵀ (if `scores`), Σ e² and Σ_b (Σ_{q∈b} e_q)², per component.
///
/// The outer products are accumulated on the upper triangle only, the three components of an
/// entry side by side (one cache line, not three p × p matrices), over the coefficients a block
/// touches in ascending order; the lower triangle is the mirror (s_u s_v = s_v s_u exactly).
#[allow(clippy::type_complexity)]
pub(in crate::empirical) fn residual_stats(
    obs: &dyn Observations,
    blk: &[(usize, usize)],
    coef: &[DVector<f64>],
    p: usize,
    scores: bool,
) -> ([Vec<f64>; 3], [f64; 3], [f64; 3]) {
    let chunk = blk
        .len()
        .div_ceil(rayon::current_num_threads().max(1) * 4)
        .max(1);
    let pp = if scores { p * p } else { 0 };
    let (upper, ee, be) = blk
        .par_chunks(chunk)
        .map(|bs| {
            let mut omega = vec![[0.0; 3]; pp];
            let mut ee = [0.0; 3];
            let mut be = [0.0; 3];
            let mut score = vec![[0.0; 3]; if scores { p } else { 0 }];
            let mut touched: Vec<usize> = Vec::new();
            let mut mark = vec![false; if scores { p } else { 0 }];
            let mut row = Vec::with_capacity(64);
            for &(s, e) in bs {
                let mut bsum = [0.0; 3];
                for q in s..e {
                    let mut r = obs.row(q, &mut row);
                    for &(ia, va) in &row {
                        for (i, ri) in r.iter_mut().enumerate() {
                            *ri -= va * coef[i][ia];
                        }
                    }
                    for i in 0..3 {
                        ee[i] += r[i] * r[i];
                        bsum[i] += r[i];
                    }
                    if scores {
                        for &(ia, va) in &row {
                            if !mark[ia] {
                                mark[ia] = true;
                                touched.push(ia);
                            }
                            for i in 0..3 {
                                score[ia][i] += va * r[i];
                            }
                        }
                    }
                }
                for i in 0..3 {
                    be[i] += bsum[i] * bsum[i];
                }
                if scores {
                    touched.sort_unstable();
                    for (t, &u) in touched.iter().enumerate() {
                        let su = score[u];
                        let out = &mut omega[u * p..(u + 1) * p];
                        for &v in &touched[t..] {
                            let sv = score[v];
                            for i in 0..3 {
                                out[v][i] += su[i] * sv[i];
                            }
                        }
                    }
                    for &u in &touched {
                        score[u] = [0.0; 3];
                        mark[u] = false;
                    }
                    touched.clear();
                }
            }
            (omega, ee, be)
        })
        .reduce(
            || (vec![[0.0; 3]; pp], [0.0; 3], [0.0; 3]),
            |mut a, b| {
                for (x, y) in a.0.iter_mut().zip(&b.0) {
                    for i in 0..3 {
                        x[i] += y[i];
                    }
                }
                for i in 0..3 {
                    a.1[i] += b.1[i];
                    a.2[i] += b.2[i];
                }
                a
            },
        );
    let mut omega = [vec![0.0; pp], vec![0.0; pp], vec![0.0; pp]];
    if scores {
        for u in 0..p {
            for v in u..p {
                for (i, o) in omega.iter_mut().enumerate() {
                    o[u * p + v] = upper[u * p + v][i];
                    o[v * p + u] = upper[u * p + v][i];
                }
            }
        }
    }
    (omega, ee, be)
}
