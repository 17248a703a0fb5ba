//! Fits of library effects in the position domain ([`super::windows`]).
//!
//! Each window's predicted pose change is a smooth function of an effect's parameter. A system
//! effect with one parameter θ ∈ [lo, hi] is evaluated exactly at K Chebyshev points of the
//! second kind, θ_j = ½(lo + hi) + ½(hi − lo) cos(jπ/(K − 1)), and interpolated between them by
//! the barycentric formula P(θ) = Σ_j w_j P_j/(θ − θ_j) / Σ_j w_j/(θ − θ_j), w_j = (−1)^j (halved
//! at the ends) — spectrally accurate for the analytic dependence of A on b, r and c_head, so
//! fits, folds and bootstrap replicates cost no further connection evaluations. Effects combine
//! additively about the nominal prediction (their cross terms are second order in the
//! deviations); a frame offset h acts exactly, Δĝ ↦ h⁻¹ Δĝ h.
//!
//! The weighted residual of window w is e_w = (Δg_meas − Δĝ(θ)) / σ_w (per component, see
//! [`super::windows`]); the fit minimises Σ |e_w|² by bounded Levenberg–Marquardt
//! ([`super::fit`]).

use geoswim_core::{SystemSpec, se2};

use super::effects::{Augmented, Effect};
use super::fit;
use super::windows::{Window, predict_all};
use crate::error::Result;

/// Chebyshev nodes per one-parameter effect.
pub const NODES: usize = 9;

/// The search range of each effect's parameter for the surrogate (must include the nominal).
pub fn search_range(effect: Effect, nominal: &SystemSpec) -> Vec<(f64, f64)> {
    let p0 = effect.nominal(nominal);
    match effect {
        Effect::ElongationQuadratic => vec![(p0[0] - 0.01, p0[0] + 0.1)],
        Effect::ElongationAbsolute => vec![(p0[0] - 0.05, p0[0] + 0.4)],
        Effect::DragRatio => vec![(0.5 * p0[0].max(1.0), 2.5 * p0[0].max(1.0))],
        Effect::HeadDrag => vec![(p0[0], p0[0] + 1.0)],
        Effect::FrameOffset => vec![(-0.3, 0.3), (-0.3, 0.3), (-0.6, 0.6)],
    }
}

/// Window predictions as a function of one effect's parameters.
#[derive(Debug, Clone)]
pub enum Surrogate {
    /// A one-parameter system effect: predictions at the Chebyshev nodes of [lo, hi].
    Chebyshev {
        /// The effect.
        effect: Effect,
        /// Range.
        lo: f64,
        /// Range.
        hi: f64,
        /// Nodes θ_j.
        nodes: Vec<f64>,
        /// Predictions at each node, per window.
        values: Vec<Vec<[f64; 3]>>,
    },
    /// The frame offset (exact conjugation of whatever the system effects predict).
    FrameOffset,
}

fn cheb_nodes(lo: f64, hi: f64, k: usize) -> Vec<f64> {
    (0..k)
        .map(|j| {
            0.5 * (lo + hi)
                + 0.5 * (hi - lo) * (std::f64::consts::PI * j as f64 / (k - 1) as f64).cos()
        })
        .collect()
}

impl Surrogate {
    /// Builds the surrogate of `effect` (None when the effect does not apply to the system).
    pub fn build(
        effect: Effect,
        nominal: &SystemSpec,
        windows: &[Window],
        m: usize,
    ) -> Result<Option<Surrogate>> {
        if effect == Effect::FrameOffset {
            return Ok(Some(Surrogate::FrameOffset));
        }
        let (lo, hi) = search_range(effect, nominal)[0];
        let nodes = cheb_nodes(lo, hi, NODES);
        let mut values = Vec::with_capacity(nodes.len());
        for &p in &nodes {
            let aug = match Augmented::new(nominal, &[effect], &[p]) {
                Ok(a) => a,
                Err(_) => return Ok(None),
            };
            values.push(predict_all(&aug, windows, m)?);
        }
        Ok(Some(Surrogate::Chebyshev {
            effect,
            lo,
            hi,
            nodes,
            values,
        }))
    }

    /// The surrogate of a resampled window set: window i repeated `mult[block[i]]` times.
    pub fn resampled(&self, block: &[usize], mult: &[usize]) -> Surrogate {
        match self {
            Surrogate::Chebyshev {
                effect,
                lo,
                hi,
                nodes,
                values,
            } => Surrogate::Chebyshev {
                effect: *effect,
                lo: *lo,
                hi: *hi,
                nodes: nodes.clone(),
                values: values
                    .iter()
                    .map(|v| {
                        v.iter()
                            .enumerate()
                            .flat_map(|(i, p)| std::iter::repeat_n(*p, mult[block[i]]))
                            .collect()
                    })
                    .collect(),
            },
            Surrogate::FrameOffset => Surrogate::FrameOffset,
        }
    }

    /// The effect.
    pub fn effect(&self) -> Effect {
        match self {
            Surrogate::Chebyshev { effect, .. } => *effect,
            Surrogate::FrameOffset => Effect::FrameOffset,
        }
    }

    /// Interpolated predictions at parameter θ (clamped to the range).
    fn eval(&self, theta: f64) -> Vec<[f64; 3]> {
        let Surrogate::Chebyshev {
            lo,
            hi,
            nodes,
            values,
            ..
        } = self
        else {
            return Vec::new();
        };
        let t = theta.clamp(*lo, *hi);
        let k = nodes.len();
        if let Some(j) = nodes
            .iter()
            .position(|&x| (x - t).abs() < 1e-14 * (hi - lo))
        {
            return values[j].clone();
        }
        let wts: Vec<f64> = (0..k)
            .map(|j| {
                let s = if j % 2 == 0 { 1.0 } else { -1.0 };
                let h = if j == 0 || j == k - 1 { 0.5 } else { 1.0 };
                s * h / (t - nodes[j])
            })
            .collect();
        let den: f64 = wts.iter().sum();
        let nw = values[0].len();
        (0..nw)
            .map(|w| {
                let mut acc = [0.0; 3];
                for j in 0..k {
                    for c in 0..3 {
                        acc[c] += wts[j] * values[j][w][c];
                    }
                }
                [acc[0] / den, acc[1] / den, acc[2] / den]
            })
            .collect()
    }
}

/// h⁻¹ Δg h for Δg = (x, y, θ) and h = (dx, dy, dθ).
fn conjugate(g: [f64; 3], h: [f64; 3]) -> [f64; 3] {
    let hh = se2::pose(h[0], h[1], h[2]);
    let gg = se2::pose(g[0], g[1], g[2]);
    let c = hh.inverse() * gg * hh;
    [c.translation.x, c.translation.y, g[2]]
}

/// The predictions of every window under the effects `effects` with parameters `params`
/// (concatenated), from the nominal prediction `base` and the effects' surrogates.
pub fn combined_prediction(
    base: &[[f64; 3]],
    surrogates: &[&Surrogate],
    params: &[f64],
) -> Vec<[f64; 3]> {
    let mut out = base.to_vec();
    let mut k = 0;
    let mut offset = None;
    for s in surrogates {
        match s {
            Surrogate::Chebyshev { .. } => {
                let p = s.eval(params[k]);
                for (o, (q, b)) in out.iter_mut().zip(p.iter().zip(base)) {
                    for c in 0..3 {
                        o[c] += q[c] - b[c];
                    }
                }
                k += 1;
            }
            Surrogate::FrameOffset => {
                offset = Some([params[k], params[k + 1], params[k + 2]]);
                k += 3;
            }
        }
    }
    if let Some(h) = offset {
        for o in out.iter_mut() {
            *o = conjugate(*o, h);
        }
    }
    out
}

/// Weighted residuals e_w (3 per window) of the windows selected by `keep`.
pub fn residuals(windows: &[Window], pred: &[[f64; 3]], keep: &dyn Fn(usize) -> bool) -> Vec<f64> {
    let mut r = Vec::with_capacity(windows.len() * 3);
    for (i, (w, p)) in windows.iter().zip(pred).enumerate() {
        if !keep(i) {
            continue;
        }
        for c in 0..3 {
            r.push((w.measured[c] - p[c]) / w.sigma[c]);
        }
    }
    r
}

/// Per-component sums of e² over the windows selected by `keep`, and their count.
pub fn chi2(
    windows: &[Window],
    pred: &[[f64; 3]],
    keep: &dyn Fn(usize) -> bool,
) -> ([f64; 3], usize) {
    let mut s = [0.0; 3];
    let mut n = 0;
    for (i, (w, p)) in windows.iter().zip(pred).enumerate() {
        if !keep(i) {
            continue;
        }
        n += 1;
        for c in 0..3 {
            s[c] += ((w.measured[c] - p[c]) / w.sigma[c]).powi(2);
        }
    }
    (s, n)
}

/// A fitted model.
#[derive(Debug, Clone)]
pub struct PositionFit {
    /// Parameters.
    pub params: Vec<f64>,
    /// Σ e² at the parameters.
    pub chi2: f64,
    /// Gauss–Newton covariance (row-major), scaled by χ²/(n − p).
    pub covariance: Vec<f64>,
}

/// Fits the effects of `surrogates` to the windows selected by `keep`, from `start`.
pub fn fit_effects(
    windows: &[Window],
    base: &[[f64; 3]],
    surrogates: &[&Surrogate],
    bounds: &[(f64, f64)],
    start: &[f64],
    keep: &dyn Fn(usize) -> bool,
    max_iterations: usize,
) -> Result<PositionFit> {
    let eval = |p: &[f64]| -> Result<Vec<f64>> {
        let pred = combined_prediction(base, surrogates, p);
        Ok(residuals(windows, &pred, keep))
    };
    let f = fit::levenberg_marquardt(eval, start, bounds, max_iterations)?;
    Ok(PositionFit {
        params: f.params,
        chi2: f.rss,
        covariance: f.covariance,
    })
}

/// The bounds of the effects' parameters for fitting: the search range of the surrogate.
pub fn fit_bounds(surrogates: &[&Surrogate], nominal: &SystemSpec) -> Vec<(f64, f64)> {
    surrogates
        .iter()
        .flat_map(|s| search_range(s.effect(), nominal))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::windows::predict_all;

    fn ellipse_windows(n: usize) -> Vec<Window> {
        (0..n)
            .map(|j| {
                let mut path = Vec::new();
                for k in 0..=40 {
                    let t = std::f64::consts::TAU * (k as f64 / 40.0 + j as f64 / n as f64);
                    path.push(0.3 * j as f64 + 2.0 * t.cos());
                    path.push(-0.5 + 1.5 * t.sin());
                }
                Window {
                    trial: 0,
                    t: [0.0, 1.0],
                    path,
                    measured: [0.0; 3],
                    sigma: [1e-3; 3],
                    phase: 0.0,
                    ends: [None, None],
                }
            })
            .collect()
    }

    #[test]
    fn surrogates_interpolate_the_exact_predictions_and_the_offset_is_exact() {
        let spec = SystemSpec::preset("piecewise").expect("preset");
        let w = ellipse_windows(4);
        let base = predict_all(&Augmented::new(&spec, &[], &[]).expect("a"), &w, 2).expect("p");
        for (e, p) in [
            (Effect::DragRatio, 1.77),
            (Effect::HeadDrag, 0.13),
            (Effect::ElongationQuadratic, 0.031),
            (Effect::ElongationAbsolute, 0.17),
        ] {
            let s = Surrogate::build(e, &spec, &w, 2)
                .expect("build")
                .expect("applies");
            let approx = combined_prediction(&base, &[&s], &[p]);
            let exact =
                predict_all(&Augmented::new(&spec, &[e], &[p]).expect("a"), &w, 2).expect("exact");
            let scale = exact
                .iter()
                .flat_map(|v| v.iter())
                .fold(0.0f64, |m, v| m.max(v.abs()));
            let worst = approx
                .iter()
                .zip(&exact)
                .flat_map(|(a, b)| (0..3).map(move |c| (a[c] - b[c]).abs()))
                .fold(0.0f64, f64::max);
            // 9 nodes over the whole search range: ~1e-4 of the displacement at worst, a
            // hundredth of a window's noise on the development logs.
            assert!(worst < 5e-4 * scale, "{e:?}: {worst} vs {scale}");
        }
        // The frame offset acts exactly: h⁻¹ Δĝ h equals the step-by-step Ad_{h⁻¹} model.
        let h = [0.02, -0.01, 0.1];
        let approx = combined_prediction(&base, &[&Surrogate::FrameOffset], &h);
        let exact = predict_all(
            &Augmented::new(&spec, &[Effect::FrameOffset], &h).expect("a"),
            &w,
            2,
        )
        .expect("exact");
        for (a, b) in approx.iter().zip(&exact) {
            for c in 0..3 {
                assert!((a[c] - b[c]).abs() < 1e-12, "{a:?} vs {b:?}");
            }
        }
        // A chain of rigid links cannot stretch: no elongation surrogate for Purcell.
        let purcell = SystemSpec::preset("purcell").expect("purcell");
        assert!(
            Surrogate::build(Effect::ElongationQuadratic, &purcell, &w, 2)
                .expect("build")
                .is_none()
        );
    }
}
