//! The kNN's position-domain regression and its serial-correlation sandwich (issue 13).
//!
//! **Estimate.** The rcond-adaptive neighbourhood is chosen on the frames as before (module
//! `knn_nd.rs`); its frames are then cut into *chains* (consecutive frames of one run, all in the
//! neighbourhood) and each chain into windows w of about [`KNN_WINDOW_S`] (equal numbers of
//! frames, at least two steps). Over a window the measured pose change
//! z_w = z(g(t₀)⁻¹ g(t₁)) = (R(θ₀)ᵀ(p₁ − p₀), θ₁ − θ₀) is regressed on the local model integrated
//! along the shape path by the midpoint rule,
//!
//!   z_w,i − c_w,i = Σ_k Σ_j (J_ij Δα_k,j + Σ_l ∂J_ij/∂α_l Δα_k,j δ_k,l),   δ_k = ᾱ_k − α₀,
//!
//! the same m + m² unknowns per component as the per-frame rows (A = −J), with c_w = z(Π_k exp ζ_k)
//! − Σ_k ζ_k (ζ_k the step's predicted body displacement; the exp-map and Lie-bracket terms,
//! second order in the window) evaluated at the previous solve (two solves). No velocity is
//! differentiated: the shape noise telescopes and enters only at a window's two ends, so the
//! regressor has no errors-in-variables attenuation of its own (the per-frame x row's was a
//! slope of −0.3 to −0.5 on the noisy logs).
//!
//! **Standard errors.** The window residuals e_w of the true model are the endpoint noise
//! differences, correlated between nearby windows of a chain (adjacent windows share an
//! endpoint: ρ(1) < 0) and independent across chains. Their autocorrelation ρ(L) by window lag L
//! is estimated **globally**, pooling every supported node's residual pairs per component
//! ([`global_rho`], cut at the first lag where |ρ̂| < 2/√pairs). With R_wv = ρ(|L_wv|) inside a
//! chain (R = I across chains), each node's covariance is the sandwich
//!
//!   Cov β̂_i = σ_i² (XᵀX)⁻¹ XᵀRX (XᵀX)⁻¹,   σ_i² = RSS_i / (n − tr((XᵀX)⁻¹ XᵀRX)),
//!
//! the denominator making σ² unbiased for correlated errors (E RSS = σ² tr((I − H)R)), times
//! (t₀.₉₇₅,ν / z₀.₉₇₅)² for ν = n − tr(…) degrees of freedom.

use nalgebra::{DMatrix, Vector3};

use super::knn_jackknife::t975;
use super::knn_nd::{SamplesNd, unknowns};

/// The target duration of a position-domain window, seconds (the smooth fit's default).
pub const KNN_WINDOW_S: f64 = 0.2;

/// Window lengths tried: [`KNN_WINDOW_S`] / 2^level, level < LEVELS (down to 50 ms).
pub(super) const LEVELS: usize = 3;

/// Largest window lag of the residual autocorrelation.
pub(super) const MAX_LAG: usize = 6;

/// The two-sided 95 % normal quantile.
const Z975: f64 = 1.959_963_984_540_054;

/// One node's position-domain regression, before its covariance (which needs the global ρ).
#[derive(Debug, Clone)]
pub(super) struct PositionFit {
    /// Coefficients per component (the per-frame rows' layout).
    pub betas: Vec<Vec<f64>>,
    /// (XᵀX)⁻¹.
    inv: DMatrix<f64>,
    /// XᵀX.
    xtx: DMatrix<f64>,
    /// M_L = Σ_{pairs at lag L} (x_w x_vᵀ + x_v x_wᵀ), L = 1..=MAX_LAG.
    lag_xx: Vec<DMatrix<f64>>,
    /// Residual sum of squares per component.
    rss: [f64; 3],
    /// Σ e_w e_v over pairs at lag L per component, and the pair counts.
    pub lag_ee: [[f64; MAX_LAG]; 3],
    pub lag_pairs: [usize; MAX_LAG],
    /// Windows.
    pub n: usize,
    /// The window-length bias of each coefficient, (β̂(W) − β̂(W/2))/3 (zero if W/2 has no fit).
    pub bias: [Vec<f64>; 3],
    /// The window length's level: windows of about [`KNN_WINDOW_S`] / 2^level.
    pub level: usize,
}

/// The windows of the neighbourhood `order` (sorted sample indices): frame index lists, the
/// windows of one chain consecutive, with their chain id.
fn windows(samples: &SamplesNd, order: &[usize], window_s: f64) -> Vec<(usize, Vec<usize>)> {
    let mut out = Vec::new();
    let mut start = 0;
    let mut chain = 0;
    for q in 1..=order.len() {
        let split =
            q == order.len() || order[q] != order[q - 1] + 1 || !samples.consecutive(order[q - 1]);
        if !split {
            continue;
        }
        let frames = &order[start..q];
        start = q;
        let n = frames.len();
        if n < 3 {
            continue;
        }
        let duration = samples.time[frames[n - 1]] - samples.time[frames[0]];
        let nw = ((duration / window_s).round() as usize).clamp(1, (n - 1) / 2);
        for w in 0..nw {
            let (a, b) = (w * (n - 1) / nw, (w + 1) * (n - 1) / nw);
            out.push((chain, frames[a..=b].to_vec()));
        }
        chain += 1;
    }
    out
}

/// The step row of the local model for the step from frame p to q (midpoint rule).
fn step_row(samples: &SamplesNd, p: usize, q: usize, center: &[f64], scale: f64, x: &mut [f64]) {
    let m = samples.m;
    let (a, b) = (samples.alpha_of(p), samples.alpha_of(q));
    for j in 0..m {
        let d = b[j] - a[j];
        x[j] = d;
        for l in 0..m {
            x[m + j * m + l] = d * ((0.5 * (a[l] + b[l]) - center[l]) / scale);
        }
    }
}

/// The correction c_w = z(Π_k exp ζ_k) − Σ_k ζ_k of a window's steps at `betas` (`steps`: the
/// step rows one after the other, as many values each as a β has).
fn correction(steps: &[f64], betas: &[Vec<f64>]) -> [f64; 3] {
    let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
    let mut sum = [0.0; 3];
    for row in steps.chunks_exact(betas[0].len()) {
        let z = [0, 1, 2].map(|i| betas[i].iter().zip(row).map(|(b, v)| b * v).sum::<f64>());
        for i in 0..3 {
            sum[i] += z[i];
        }
        let step = geoswim_core::se2::exp(&Vector3::new(z[0], z[1], z[2]));
        let (s, c) = th.sin_cos();
        x += c * step.translation.x - s * step.translation.y;
        y += s * step.translation.x + c * step.translation.y;
        th += z[2];
    }
    [x - sum[0], y - sum[1], th - sum[2]]
}

/// The position-domain fit of the neighbourhood `idx` around `center` (module docs), with the
/// longest window of [`KNN_WINDOW_S`] / 2^level, level < [`LEVELS`], that gives at least
/// 2 (m + m²) windows (else the longest that gives a fit at all); None where no level does.
pub(super) fn fit(
    samples: &SamplesNd,
    idx: &[usize],
    center: &[f64],
    scale: f64,
    max_condition: f64,
) -> Option<PositionFit> {
    let u = unknowns(samples.m);
    let mut order = idx.to_vec();
    order.sort_unstable();
    // The levels are fitted on demand, each at most once: usually the first and, for the
    // bias, the second.
    let compute = |level: usize| {
        let window_s = KNN_WINDOW_S / f64::from(1u32 << level);
        fit_level(samples, &order, center, scale, max_condition, window_s)
            .map(|f| PositionFit { level, ..f })
    };
    let mut fits: Vec<Option<Option<PositionFit>>> = vec![None; LEVELS + 1];
    let chosen = (0..LEVELS)
        .find(|&l| {
            fits[l]
                .get_or_insert_with(|| compute(l))
                .as_ref()
                .is_some_and(|f| f.n >= 2 * u)
        })
        .or_else(|| (0..LEVELS).find(|&l| fits[l].get_or_insert_with(|| compute(l)).is_some()))?;
    let half = fits[chosen + 1]
        .get_or_insert_with(|| compute(chosen + 1))
        .take();
    let mut f = fits[chosen].take().flatten()?;
    if let Some(half) = &half {
        for i in 0..3 {
            f.bias[i] = f.betas[i]
                .iter()
                .zip(&half.betas[i])
                .map(|(a, b)| (a - b) / 3.0)
                .collect();
        }
    }
    Some(f)
}

/// The fit with windows of about `window_s` (None: ≤ unknowns + 1 windows, or their normal
/// matrix, columns scaled by their common RMS, has condition above `max_condition`).
fn fit_level(
    samples: &SamplesNd,
    order: &[usize],
    center: &[f64],
    scale: f64,
    max_condition: f64,
    window_s: f64,
) -> Option<PositionFit> {
    let m = samples.m;
    let u = unknowns(m);
    let wins = windows(samples, order, window_s);
    let n = wins.len();
    if n <= u + 1 {
        return None;
    }
    // each window's step rows, u values per step, one after the other
    let mut steps: Vec<Vec<f64>> = Vec::with_capacity(n);
    let mut xs: Vec<Vec<f64>> = Vec::with_capacity(n);
    let mut zs: Vec<[f64; 3]> = Vec::with_capacity(n);
    for (_, frames) in &wins {
        let mut st = vec![0.0; u * (frames.len() - 1)];
        let mut x = vec![0.0; u];
        for (k, r) in frames.windows(2).zip(st.chunks_exact_mut(u)) {
            step_row(samples, k[0], k[1], center, scale, r);
            for (a, b) in x.iter_mut().zip(r.iter()) {
                *a += b;
            }
        }
        let (p0, p1) = (
            samples.pose[frames[0]],
            samples.pose[frames[frames.len() - 1]],
        );
        let (s, c) = p0[2].sin_cos();
        let (dx, dy) = (p1[0] - p0[0], p1[1] - p0[1]);
        zs.push([c * dx + s * dy, -s * dx + c * dy, p1[2] - p0[2]]);
        steps.push(st);
        xs.push(x);
    }
    let mut xtx = DMatrix::<f64>::zeros(u, u);
    for x in &xs {
        for r in 0..u {
            for c in 0..u {
                xtx[(r, c)] += x[r] * x[c];
            }
        }
    }
    let common = ((0..m).map(|j| xtx[(j, j)]).sum::<f64>() / m as f64).sqrt();
    if !(common > 0.0) {
        return None;
    }
    let inv = super::knn_nd::conditioned_inverse(&xtx, common, max_condition)?;
    let solve = |corr: &[[f64; 3]]| -> Vec<Vec<f64>> {
        (0..3)
            .map(|i| {
                let mut xty = vec![0.0; u];
                for (w, x) in xs.iter().enumerate() {
                    let y = zs[w][i] - corr[w][i];
                    for r in 0..u {
                        xty[r] += x[r] * y;
                    }
                }
                (0..u)
                    .map(|r| (0..u).map(|c| inv[(r, c)] * xty[c]).sum())
                    .collect()
            })
            .collect()
    };
    let mut betas = solve(&vec![[0.0; 3]; n]);
    let corr: Vec<[f64; 3]> = steps.iter().map(|st| correction(st, &betas)).collect();
    betas = solve(&corr);
    let e: Vec<[f64; 3]> = (0..n)
        .map(|w| {
            [0, 1, 2].map(|i| {
                zs[w][i] - corr[w][i] - betas[i].iter().zip(&xs[w]).map(|(b, v)| b * v).sum::<f64>()
            })
        })
        .collect();
    let mut fit = PositionFit {
        betas,
        inv,
        xtx,
        lag_xx: vec![DMatrix::zeros(u, u); MAX_LAG],
        rss: [0.0; 3],
        lag_ee: [[0.0; MAX_LAG]; 3],
        lag_pairs: [0; MAX_LAG],
        n,
        level: 0,
        bias: [vec![0.0; u], vec![0.0; u], vec![0.0; u]],
    };
    for w in 0..n {
        for i in 0..3 {
            fit.rss[i] += e[w][i] * e[w][i];
        }
        for l in 1..=MAX_LAG {
            let v = w + l;
            if v >= n || wins[v].0 != wins[w].0 {
                break;
            }
            fit.lag_pairs[l - 1] += 1;
            for i in 0..3 {
                fit.lag_ee[i][l - 1] += e[w][i] * e[v][i];
            }
            let mm = &mut fit.lag_xx[l - 1];
            for r in 0..u {
                for c in 0..u {
                    mm[(r, c)] += xs[w][r] * xs[v][c] + xs[v][r] * xs[w][c];
                }
            }
        }
    }
    Some(fit)
}

/// The window residuals' autocorrelation per component and lag 1..=[`MAX_LAG`], pooled over
/// `fits` (module docs): ρ̂(L) = (Σ e_w e_{w+L} / pairs_L) / (Σ e² / n), 0 from the first lag
/// where |ρ̂| < 2/√pairs_L (or no pairs) on.
pub(super) fn global_rho<'a>(fits: impl Iterator<Item = &'a PositionFit>) -> [[f64; MAX_LAG]; 3] {
    let mut ee = [[0.0; MAX_LAG]; 3];
    let mut pairs = [0usize; MAX_LAG];
    let mut e2 = [0.0; 3];
    let mut n = 0usize;
    for f in fits {
        for i in 0..3 {
            e2[i] += f.rss[i];
            for l in 0..MAX_LAG {
                ee[i][l] += f.lag_ee[i][l];
            }
        }
        for l in 0..MAX_LAG {
            pairs[l] += f.lag_pairs[l];
        }
        n += f.n;
    }
    let mut rho = [[0.0; MAX_LAG]; 3];
    for i in 0..3 {
        if !(e2[i] > 0.0) {
            continue;
        }
        let var = e2[i] / n as f64;
        for l in 0..MAX_LAG {
            if pairs[l] == 0 {
                break;
            }
            let r = ee[i][l] / pairs[l] as f64 / var;
            if r.abs() < 2.0 / (pairs[l] as f64).sqrt() {
                break;
            }
            rho[i][l] = r.clamp(-1.0, 1.0);
        }
    }
    rho
}

impl PositionFit {
    /// The sandwich covariance of component i's coefficients for the autocorrelation `rho`
    /// (module docs), in the coefficients' units.
    pub(super) fn covariance(&self, i: usize, rho: &[f64; MAX_LAG]) -> DMatrix<f64> {
        let mut meat = self.xtx.clone();
        for (l, r) in rho.iter().enumerate() {
            if *r != 0.0 {
                meat += &self.lag_xx[l] * *r;
            }
        }
        let bread = &self.inv * &meat;
        let used = bread.trace();
        let n = self.n as f64;
        // the sandwich's meat can lose positive definiteness for a sample ρ: never below the
        // independent-error covariance's scale of a quarter
        let dof = (n - used).max(1.0);
        let sigma2 = self.rss[i] / dof;
        let t = t975(dof) / Z975;
        let mut cov = &bread * &self.inv * (sigma2 * t * t);
        for d in 0..cov.nrows() {
            let floor = 0.25 * sigma2 * self.inv[(d, d)];
            if !(cov[(d, d)] >= floor) {
                cov[(d, d)] = floor;
            }
        }
        for d in 0..cov.nrows() {
            cov[(d, d)] += self.bias[i][d] * self.bias[i][d];
        }
        cov
    }
}
