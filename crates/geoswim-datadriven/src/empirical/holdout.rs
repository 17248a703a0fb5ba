//! Held-out prediction (issue 13 item 5, thesis fig 4.14): the body velocity and the trajectory
//! of a log that was not fitted, predicted from the empirical connection, with intervals.
//!
//! **Velocity.** Frame k inside the support: ξ̂_k = −Â(α_k) α̇_k with the predictive standard
//! deviation σ_k,i² = x_kᵀ Cov(ĉ_i) x_k + (residual RMS_i)² ([`SmoothConnection::predict`]; the
//! kNN fit alone: the residual RMS of the nearest node).
//!
//! **Trajectory.** Over each run of consecutive predicted frames, the predicted pose starts at
//! the measured one and follows the predicted body velocity through SE(2),
//!
//!   ĝ_{k+1} = ĝ_k exp(½(ξ̂_k + ξ̂_{k+1}) Δt_k),   ĝ_{k₀} = g_{k₀} (measured),
//!
//! poses as (x/L, y/L, θ). A frame without a prediction (unusable, or outside the support) ends
//! the run; the next predicted frame starts a new one from its measured pose, so a gap in the
//! support is a gap in the predicted trajectory (NaN), never a straight line across it.
//!
//! **Trajectory interval (Monte Carlo).** Two error sources, sampled together in B draws:
//! the connection's (one coefficient draw c⁽ᵇ⁾ = ĉ + S z per draw, [`SmoothConnection::covariance_root`],
//! the same for the whole log: errors of A are systematic) and the unexplained motion, a random
//! walk in the body frame whose variance per second is q_i = (window residual RMS_i)² / window
//! length in the position domain (the window residual *is* the integrated prediction error over
//! one window), or (frame residual RMS_i)² Δt · inflation_i in the velocity domain:
//!
//!   g⁽ᵇ⁾_{k+1} = g⁽ᵇ⁾_k exp((½(ξ̂_k + ξ̂_{k+1}) + δξ⁽ᵇ⁾_k) Δt_k + η_k),   η_k,i ~ N(0, q_i Δt_k),
//!
//! δξ⁽ᵇ⁾ = x_kᵀ S z⁽ᵇ⁾ (the prediction is linear in the coefficients). The interval of each pose
//! component is the prediction ± 2 standard deviations of the draws.

use nalgebra::{DVector, Vector3};
use rand::SeedableRng;
use rand::rngs::StdRng;
use serde::Serialize;

use super::optimal::standard_normal;
use super::{Domain, EmpiricalConnection, EmpiricalField, SmoothConnection};
use crate::error::{Error, Result};
use crate::motion::Motion;

/// Settings of [`predict_holdout`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct HoldoutSettings {
    /// Monte Carlo draws of the trajectory interval.
    pub draws: usize,
    /// Seed of the draws.
    pub seed: u64,
}

impl Default for HoldoutSettings {
    /// 200 draws, seed 14.
    fn default() -> Self {
        HoldoutSettings {
            draws: 200,
            seed: 14,
        }
    }
}

/// Scores of a held-out prediction, per component (x, y, θ).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HoldoutSummary {
    /// Frames of the log.
    pub frames: usize,
    /// Frames with a prediction.
    pub frames_predicted: usize,
    /// Runs of consecutive predicted frames (pieces of the predicted trajectory).
    pub runs: usize,
    /// RMS error of the predicted body velocity.
    pub rmse: [f64; 3],
    /// RMS error over the RMS of the measured body velocity.
    pub rmse_relative: [f64; 3],
    /// Fraction of predicted frames whose measured velocity is within ±2σ.
    pub interval_coverage_2sigma: [f64; 3],
    /// RMS error of the predicted pose (x/L, y/L, θ) over the predicted frames.
    pub trajectory_rmse: [f64; 3],
    /// The largest |predicted − measured| pose error.
    pub trajectory_max_error: [f64; 3],
    /// Fraction of predicted frames whose measured pose is within ±2σ of the prediction.
    pub trajectory_coverage_2sigma: [f64; 3],
    /// Measured pose change over the predicted runs (√ of the summed squared end-to-start
    /// distance in x/L, y/L; θ in rad): the scale the trajectory error compares with.
    pub measured_travel: [f64; 3],
}

/// A held-out log predicted from an empirical fit (module documentation). Per frame; NaN
/// where a quantity does not exist (unusable frame, no prediction).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct HoldoutPrediction {
    /// Frame times, s from the first frame.
    pub time: Vec<f64>,
    /// Measured body velocity (body lengths / s, rad / s).
    pub measured_velocity: Vec<[f64; 3]>,
    /// Predicted body velocity −Â(α) α̇.
    pub predicted_velocity: Vec<[f64; 3]>,
    /// Predictive standard deviation of one frame's velocity.
    pub velocity_sd: Vec<[f64; 3]>,
    /// Measured pose (x/L, y/L, θ) in the world frame.
    pub measured_pose: Vec<[f64; 3]>,
    /// Predicted pose, restarted from the measured one at the start of each run.
    pub predicted_pose: Vec<[f64; 3]>,
    /// Standard deviation of the predicted pose (Monte Carlo).
    pub pose_sd: Vec<[f64; 3]>,
    /// Run index of each frame (−1: no prediction).
    pub run: Vec<i64>,
    /// Scores.
    pub summary: HoldoutSummary,
    /// Settings used.
    pub settings: HoldoutSettings,
}

/// The residual RMS of the grid node nearest to α.
fn nearest_residual(fit: &EmpiricalConnection, alpha: [f64; 2]) -> [f64; 3] {
    let near = |axis: &[f64], x: f64| -> usize {
        (0..axis.len())
            .min_by(|&i, &j| (axis[i] - x).abs().total_cmp(&(axis[j] - x).abs()))
            .unwrap_or(0)
    };
    fit.node(near(&fit.alpha1, alpha[0]), near(&fit.alpha2, alpha[1]))
        .residual_rms
}

fn step(g: &[f64; 3], xi: [f64; 3], dt: f64) -> [f64; 3] {
    let pose = geoswim_core::se2::pose(g[0], g[1], g[2])
        * geoswim_core::se2::exp(&Vector3::new(xi[0] * dt, xi[1] * dt, xi[2] * dt));
    // θ accumulates without wrapping (the measured θ is unwrapped).
    let dth = xi[2] * dt;
    [
        pose.translation.vector[0],
        pose.translation.vector[1],
        g[2] + dth,
    ]
}

/// Predicts the held-out `motion` from the grid fit `fit` (its support decides which frames
/// are predicted) and, when given, the smooth fit `smooth` (the values and intervals; without
/// it the kNN fit's). Err when no frame lies inside the support.
pub fn predict_holdout(
    fit: &EmpiricalConnection,
    smooth: Option<&SmoothConnection>,
    motion: &Motion,
    settings: &HoldoutSettings,
) -> Result<HoldoutPrediction> {
    let frame = |a: [f64; 2], d: [f64; 2]| -> Option<([f64; 3], [f64; 3])> {
        let local = fit.predict(a, d)?;
        Some(match smooth {
            Some(s) => s.predict(a, d),
            None => (local, nearest_residual(fit, a)),
        })
    };
    predict_with(&frame, smooth, motion, settings)
}

/// [`predict_holdout`] from a data-defined system: the frames inside `field`'s support
/// ([`EmpiricalField::inside`]) are predicted by its smooth fit.
pub fn predict_holdout_field(
    field: &EmpiricalField,
    motion: &Motion,
    settings: &HoldoutSettings,
) -> Result<HoldoutPrediction> {
    let smooth = field.smooth();
    let frame = |a: [f64; 2], d: [f64; 2]| field.inside(a).then(|| smooth.predict(a, d));
    predict_with(&frame, Some(smooth), motion, settings)
}

/// One frame's prediction and its standard deviation (None: no prediction).
type FramePrediction<'a> = dyn Fn([f64; 2], [f64; 2]) -> Option<([f64; 3], [f64; 3])> + 'a;

fn predict_with(
    frame: &FramePrediction<'_>,
    smooth: Option<&SmoothConnection>,
    motion: &Motion,
    settings: &HoldoutSettings,
) -> Result<HoldoutPrediction> {
    if motion.n_shape != 2 {
        return Err(Error::invalid(
            "shape",
            format!(
                "the held-out log has {} shape variables, the empirical connection 2",
                motion.n_shape
            ),
        ));
    }
    if settings.draws < 2 {
        return Err(Error::invalid(
            "holdout draws",
            format!("need at least 2, got {}", settings.draws),
        ));
    }
    let n = motion.len();
    let time = motion.times_s();
    let l = motion.body_length_m;
    let nan = [f64::NAN; 3];
    let mut out = HoldoutPrediction {
        time: time.clone(),
        measured_velocity: vec![nan; n],
        predicted_velocity: vec![nan; n],
        velocity_sd: vec![nan; n],
        measured_pose: vec![nan; n],
        predicted_pose: vec![nan; n],
        pose_sd: vec![nan; n],
        run: vec![-1; n],
        summary: HoldoutSummary {
            frames: n,
            frames_predicted: 0,
            runs: 0,
            rmse: nan,
            rmse_relative: nan,
            interval_coverage_2sigma: nan,
            trajectory_rmse: nan,
            trajectory_max_error: nan,
            trajectory_coverage_2sigma: nan,
            measured_travel: nan,
        },
        settings: *settings,
    };
    let mut alpha = vec![[f64::NAN; 2]; n];
    let mut alpha_dot = vec![[f64::NAN; 2]; n];
    let mut predicted = vec![false; n];
    for k in 0..n {
        let p = motion.pose[k];
        if p.iter().all(|v| v.is_finite()) {
            out.measured_pose[k] = [p[0] / l, p[1] / l, p[2]];
        }
        if !motion.usable(k) {
            continue;
        }
        let a = motion.alpha_at(k);
        let d = motion.alpha_dot_at(k);
        let (a, d) = ([a[0], a[1]], [d[0], d[1]]);
        out.measured_velocity[k] = motion.body_velocity_model(k);
        let Some((xi, sd)) = frame(a, d) else {
            continue;
        };
        out.predicted_velocity[k] = xi;
        out.velocity_sd[k] = sd;
        alpha[k] = a;
        alpha_dot[k] = d;
        predicted[k] = out.measured_pose[k].iter().all(|v| v.is_finite());
    }
    let velocity_frames = (0..n)
        .filter(|&k| out.predicted_velocity[k][0].is_finite())
        .count();
    if velocity_frames == 0 {
        return Err(Error::data(
            "held-out log",
            "no frame of the held-out log lies inside the fitted support",
        ));
    }
    // Velocity scores.
    let (mut se, mut ss, mut covered) = ([0.0; 3], [0.0; 3], [0usize; 3]);
    for k in 0..n {
        let (p, y, s) = (
            out.predicted_velocity[k],
            out.measured_velocity[k],
            out.velocity_sd[k],
        );
        if !p[0].is_finite() {
            continue;
        }
        for c in 0..3 {
            se[c] += (p[c] - y[c]).powi(2);
            ss[c] += y[c] * y[c];
            covered[c] += usize::from((p[c] - y[c]).abs() <= 2.0 * s[c]);
        }
    }
    let m = velocity_frames as f64;
    out.summary.frames_predicted = velocity_frames;
    out.summary.rmse = se.map(|s| (s / m).sqrt());
    out.summary.rmse_relative = [0, 1, 2].map(|c| (se[c] / ss[c]).sqrt());
    out.summary.interval_coverage_2sigma = covered.map(|c| c as f64 / m);

    // Runs of consecutive predicted frames.
    let mut runs: Vec<(usize, usize)> = Vec::new();
    let mut k = 0;
    while k < n {
        if predicted[k] {
            let start = k;
            while k + 1 < n && predicted[k + 1] {
                k += 1;
            }
            runs.push((start, k + 1));
        }
        k += 1;
    }
    // Random-walk variance per second of the unexplained motion.
    let q: [f64; 3] = match smooth {
        Some(s) if s.domain == Domain::Position && s.fit_residual_rms[0].is_finite() => {
            s.fit_residual_rms.map(|r| r * r / s.settings.window_s)
        }
        Some(s) => {
            // σ² Δt² per frame, f frames' worth of correlation, 1/Δt frames per second.
            let mut dts: Vec<f64> = time.windows(2).map(|w| w[1] - w[0]).collect();
            dts.sort_by(f64::total_cmp);
            let dt = dts.get(dts.len() / 2).copied().unwrap_or(0.0);
            [0, 1, 2].map(|i| s.residual_rms[i].powi(2) * s.inflation[i] * dt)
        }
        None => [0.0; 3],
    };
    let roots = smooth.map(|s| s.covariance_root());
    let mut rng = StdRng::seed_from_u64(settings.seed);
    let b = settings.draws;
    let deltas: Vec<[DVector<f64>; 3]> = match (&roots, smooth) {
        (Some(r), Some(s)) => (0..b)
            .map(|_| {
                [0, 1, 2].map(|i| {
                    let z = DVector::from_fn(s.n_coefficients(), |_, _| standard_normal(&mut rng));
                    &r[i] * z
                })
            })
            .collect(),
        _ => Vec::new(),
    };
    for (r, &(start, end)) in runs.iter().enumerate() {
        let g0 = out.measured_pose[start];
        let mut g = g0;
        let mut draws = vec![g0; b];
        out.predicted_pose[start] = g0;
        out.pose_sd[start] = [0.0; 3];
        out.run[start] = r as i64;
        let dxi = |k: usize, d: usize| -> [f64; 3] {
            match (smooth, deltas.get(d)) {
                (Some(s), Some(delta)) => s.predict_delta(alpha[k], alpha_dot[k], delta),
                // The kNN fit alone: the per-frame spread as independent velocity errors.
                _ => [0.0; 3],
            }
        };
        for k in start + 1..end {
            let dt = time[k] - time[k - 1];
            let (x0, x1) = (out.predicted_velocity[k - 1], out.predicted_velocity[k]);
            let xi = [0, 1, 2].map(|c| 0.5 * (x0[c] + x1[c]));
            g = step(&g, xi, dt);
            out.predicted_pose[k] = g;
            out.run[k] = r as i64;
            let mut sum = [0.0; 3];
            let mut sum2 = [0.0; 3];
            for (d, gd) in draws.iter_mut().enumerate() {
                let (e0, e1) = (dxi(k - 1, d), dxi(k, d));
                let mut xd = [0.0; 3];
                for c in 0..3 {
                    let walk = if smooth.is_some() {
                        (q[c] / dt.max(1e-12)).sqrt() * standard_normal(&mut rng)
                    } else {
                        // kNN alone: independent frame errors of the nearest node's spread.
                        let s = 0.5 * (out.velocity_sd[k - 1][c] + out.velocity_sd[k][c]);
                        s * standard_normal(&mut rng)
                    };
                    xd[c] = xi[c] + 0.5 * (e0[c] + e1[c]) + walk;
                }
                *gd = step(gd, xd, dt);
                for c in 0..3 {
                    let e = gd[c] - g[c];
                    sum[c] += e;
                    sum2[c] += e * e;
                }
            }
            let bf = b as f64;
            out.pose_sd[k] = [0, 1, 2].map(|c| {
                ((sum2[c] - sum[c] * sum[c] / bf) / (bf - 1.0))
                    .max(0.0)
                    .sqrt()
            });
        }
    }
    // Trajectory scores.
    let (mut se, mut max, mut covered, mut count) = ([0.0; 3], [0.0f64; 3], [0usize; 3], 0usize);
    let mut travel = [0.0; 3];
    for &(start, end) in &runs {
        let (a, z) = (out.measured_pose[start], out.measured_pose[end - 1]);
        travel[0] += (z[0] - a[0]).powi(2) + (z[1] - a[1]).powi(2);
        travel[2] += (z[2] - a[2]).powi(2);
        for k in start..end {
            count += 1;
            for c in 0..3 {
                let e = out.predicted_pose[k][c] - out.measured_pose[k][c];
                se[c] += e * e;
                max[c] = max[c].max(e.abs());
                covered[c] += usize::from(e.abs() <= 2.0 * out.pose_sd[k][c] || k == start);
            }
        }
    }
    if count > 0 {
        out.summary.runs = runs.len();
        out.summary.trajectory_rmse = se.map(|s| (s / count as f64).sqrt());
        out.summary.trajectory_max_error = max;
        out.summary.trajectory_coverage_2sigma = covered.map(|c| c as f64 / count as f64);
        out.summary.measured_travel = [travel[0].sqrt(), travel[0].sqrt(), travel[2].sqrt()];
    }
    Ok(out)
}
