//! Held-out prediction (issue 13 item 5, thesis fig 4.14): the body velocity and the trajectory
//! of a log that was not fitted, predicted from the empirical connection, with intervals.
//!
//! **Velocity.** Frame k inside the support: ξ̂_k = −Â(α_k) α̇_k with the predictive standard
//! deviation σ_k,i² = x_kᵀ Cov(ĉ_i) x_k + (residual RMS_i)² ([`SmoothConnection::predict`]; the
//! kNN fit alone: see below).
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
//!
//! **The kNN grid alone** (no smooth fit): one frame's velocity interval carries the nodes'
//! standard errors (with the serial correlation, [`super::NodeFit::stderr`]) and the serially
//! correlated residual, σ_i² = Σ_c w_c² Σ_j se_c,ij² α̇_j² + f_i r_i² (w_c the bilinear weights
//! of the frame's cell, r_i and f_i = k / n_eff,i the residual RMS and variance inflation of the
//! nearest corner). The **trajectory interval is not offered** (`pose_sd` and the trajectory
//! coverage NaN, [`HoldoutSummary::trajectory_interval`] says why): the same Monte Carlo from
//! the kNN's node errors — a systematic draw per node plus the correlated residual as a random
//! walk — covered a held-out circle's pose in only 80–88 % of the frames (y, θ), because the
//! kNN's standard errors under-cover A itself (its linear model across the neighbourhood is
//! biased where A curves), and the integrated trajectory accumulates that bias.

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
    /// How the trajectory interval was made: `monte-carlo` (the smooth fit), or why there is
    /// none (the kNN grid alone: `pose_sd` and `trajectory_coverage_2sigma` are NaN).
    pub trajectory_interval: String,
    /// Measured pose change over the predicted runs (√ of the summed squared end-to-start
    /// distance in x/L, y/L; θ in rad): the scale the trajectory error compares with.
    pub measured_travel: [f64; 3],
}

impl HoldoutSummary {
    /// [`HoldoutSummary::trajectory_interval`] of a prediction from the kNN grid alone.
    pub const KNN_NO_INTERVAL: &'static str = "not offered by the kNN estimator: its node standard errors \
     under-cover A itself (the local linear model's bias), so no interval of the integrated \
     trajectory from them would be honest; fit the smooth estimator (the default) for one";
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

impl HoldoutPrediction {
    /// A prediction of `frames` frames at `time` with nothing predicted yet: every per-frame
    /// value NaN, every run −1, the scores NaN, and `trajectory_interval` the interval's method
    /// or why there is none.
    pub(super) fn unpredicted(
        time: Vec<f64>,
        trajectory_interval: String,
        settings: HoldoutSettings,
    ) -> Self {
        let n = time.len();
        let nan = [f64::NAN; 3];
        HoldoutPrediction {
            time,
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
                trajectory_interval,
                measured_travel: nan,
            },
            settings,
        }
    }
}

/// The kNN grid's prediction at one frame: ξ̂ = −Â(α) α̇ (A bilinear between the four
/// corners of α's cell, all supported) and its standard deviation
/// σ_i² = Σ_c w_c² Σ_j se_c,ij² α̇_j² + f_i r_i² (independent node errors, w_c the bilinear
/// weights; r_i, f_i the residual RMS and the variance inflation k / n_eff,i of the nearest
/// corner: the serial correlation of the unexplained motion). None outside the grid or when a
/// corner is unsupported.
fn knn_frame(
    fit: &EmpiricalConnection,
    alpha: [f64; 2],
    alpha_dot: [f64; 2],
) -> Option<([f64; 3], [f64; 3])> {
    let xi = fit.predict(alpha, alpha_dot)?;
    let locate = |axis: &[f64], x: f64| -> (usize, f64) {
        let n = axis.len();
        let h = (axis[n - 1] - axis[0]) / (n - 1) as f64;
        let i = (((x - axis[0]) / h).floor().max(0.0) as usize).min(n - 2);
        (i, ((x - axis[i]) / h).clamp(0.0, 1.0))
    };
    let (i, u) = locate(&fit.alpha1, alpha[0]);
    let (j, v) = locate(&fit.alpha2, alpha[1]);
    let n2 = fit.alpha2.len();
    let corners = [
        (i * n2 + j, (1.0 - u) * (1.0 - v)),
        ((i + 1) * n2 + j, u * (1.0 - v)),
        (i * n2 + j + 1, (1.0 - u) * v),
        ((i + 1) * n2 + j + 1, u * v),
    ];
    let nearest = corners
        .iter()
        .max_by(|a, b| a.1.total_cmp(&b.1))
        .map_or(corners[0].0, |c| c.0);
    let near = &fit.nodes[nearest];
    let mut var = [0.0; 3];
    for &(q, w) in &corners {
        let node = &fit.nodes[q];
        for (r, v) in var.iter_mut().enumerate() {
            for (c, d) in alpha_dot.iter().enumerate() {
                *v += (w * node.stderr[r][c] * d).powi(2);
            }
        }
    }
    let sd = [0, 1, 2].map(|r| {
        let f = if near.n_eff[r] > 0.0 {
            (near.k as f64 / near.n_eff[r]).max(1.0)
        } else {
            1.0
        };
        (var[r] + f * near.residual_rms[r].powi(2)).sqrt()
    });
    sd.iter().all(|v| v.is_finite()).then_some((xi, sd))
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
/// it the kNN fit's, see the module documentation). Err when no frame lies inside the support.
pub fn predict_holdout(
    fit: &EmpiricalConnection,
    smooth: Option<&SmoothConnection>,
    motion: &Motion,
    settings: &HoldoutSettings,
) -> Result<HoldoutPrediction> {
    match smooth {
        Some(s) => {
            let frame = |a: [f64; 2], d: [f64; 2]| {
                fit.predict(a, d)?;
                Some(s.predict(a, d))
            };
            predict_with(&frame, Errors::Smooth(s), motion, settings)
        }
        None => {
            let frame = |a: [f64; 2], d: [f64; 2]| knn_frame(fit, a, d);
            predict_with(&frame, Errors::Knn, motion, settings)
        }
    }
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
    predict_with(&frame, Errors::Smooth(smooth), motion, settings)
}

/// One frame's prediction and its standard deviation (None: no prediction).
type FramePrediction<'a> = dyn Fn([f64; 2], [f64; 2]) -> Option<([f64; 3], [f64; 3])> + 'a;

/// Where the trajectory interval's errors come from.
#[derive(Clone, Copy)]
enum Errors<'a> {
    /// The smooth fit's coefficient covariance and window residuals.
    Smooth(&'a SmoothConnection),
    /// The kNN grid alone: a per-frame velocity interval, no trajectory interval.
    Knn,
}

fn predict_with(
    frame: &FramePrediction<'_>,
    errors: Errors<'_>,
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
    let mut out = HoldoutPrediction::unpredicted(
        time.clone(),
        match errors {
            Errors::Smooth(_) => "monte-carlo".to_string(),
            Errors::Knn => HoldoutSummary::KNN_NO_INTERVAL.to_string(),
        },
        *settings,
    );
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
    // The trajectory interval needs the smooth fit: its coefficient covariance and window
    // residuals (the kNN grid's own standard errors under-cover A itself, module documentation).
    let smooth = match errors {
        Errors::Smooth(s) => Some(s),
        Errors::Knn => None,
    };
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
    let mut rng = StdRng::seed_from_u64(settings.seed);
    let b = if smooth.is_some() { settings.draws } else { 0 };
    // The connection's error, one coefficient draw per Monte Carlo draw for the whole log.
    let deltas: Vec<[DVector<f64>; 3]> = match smooth {
        Some(s) => {
            let roots = s.covariance_root();
            (0..b)
                .map(|_| {
                    [0, 1, 2].map(|i| {
                        let z =
                            DVector::from_fn(s.n_coefficients(), |_, _| standard_normal(&mut rng));
                        &roots[i] * z
                    })
                })
                .collect()
        }
        None => Vec::new(),
    };
    for (r, &(start, end)) in runs.iter().enumerate() {
        let g0 = out.measured_pose[start];
        let mut g = g0;
        let mut draws = vec![g0; b];
        out.predicted_pose[start] = g0;
        if smooth.is_some() {
            out.pose_sd[start] = [0.0; 3];
        }
        out.run[start] = r as i64;
        for k in start + 1..end {
            let dt = time[k] - time[k - 1];
            let (x0, x1) = (out.predicted_velocity[k - 1], out.predicted_velocity[k]);
            let xi = [0, 1, 2].map(|c| 0.5 * (x0[c] + x1[c]));
            g = step(&g, xi, dt);
            out.predicted_pose[k] = g;
            out.run[k] = r as i64;
            let Some(s) = smooth else { continue };
            let mut sum = [0.0; 3];
            let mut sum2 = [0.0; 3];
            let ws = q.map(|v| (v / dt.max(1e-12)).sqrt());
            for (d, gd) in draws.iter_mut().enumerate() {
                let e0 = s.predict_delta(alpha[k - 1], alpha_dot[k - 1], &deltas[d]);
                let e1 = s.predict_delta(alpha[k], alpha_dot[k], &deltas[d]);
                let mut xd = [0.0; 3];
                for c in 0..3 {
                    let walk = ws[c] * standard_normal(&mut rng);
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
        if smooth.is_some() {
            out.summary.trajectory_coverage_2sigma = covered.map(|c| c as f64 / count as f64);
        }
        out.summary.measured_travel = [travel[0].sqrt(), travel[0].sqrt(), travel[2].sqrt()];
    }
    Ok(out)
}
