//! Held-out prediction in m shape variables (issue 18): the body velocity of a log that was
//! not fitted, predicted from the m-D smooth fit with its ±2σ prediction interval.
//!
//! Frame k is predicted when α_k lies in a cell of the fit's grid whose 2ᵐ corner nodes are all
//! supported ([`EmpiricalConnectionNd::inside`], within 5 % of a cell of such a cell): ξ̂_k =
//! −Â(α_k) α̇_k, σ_k,i² = x_kᵀ Cov(ĉ_i) x_k + (residual RMS_i)² ([`SmoothConnectionNd::predict`]).
//! Every other frame is a gap (NaN, `run` −1): runs of consecutive predicted frames are numbered,
//! never joined. The trajectory (and its Monte Carlo interval) is planar only so far: the pose
//! arrays are the measured pose and NaN predictions, and
//! [`super::HoldoutSummary::trajectory_interval`] says so.

use super::knn_nd::EmpiricalConnectionNd;
use super::smooth_nd::SmoothConnectionNd;
use super::{HoldoutPrediction, HoldoutSettings, Support};
use crate::error::{Error, Result};
use crate::motion::Motion;

/// Fraction of a cell by which the support extends past its supported cells.
const EDGE_TOLERANCE: f64 = 0.05;

impl EmpiricalConnectionNd {
    /// Whether α lies in a grid cell whose 2ᵐ corners are supported (within 5 % of a cell of
    /// one).
    pub fn inside(&self, alpha: &[f64]) -> bool {
        let m = self.m;
        if alpha.len() != m {
            return false;
        }
        // candidate cells per axis (two near a grid line)
        let mut cands: Vec<Vec<usize>> = Vec::with_capacity(m);
        for (axis, &x) in self.axes.iter().zip(alpha) {
            let n = axis.len();
            let h = (axis[n - 1] - axis[0]) / (n - 1) as f64;
            let t = (x - axis[0]) / h;
            if !(t >= -EDGE_TOLERANCE && t <= (n - 1) as f64 + EDGE_TOLERANCE) {
                return false;
            }
            let c = (t.floor().max(0.0) as usize).min(n - 2);
            let f = t - c as f64;
            let mut v = vec![c];
            if f < EDGE_TOLERANCE && c > 0 {
                v.push(c - 1);
            }
            if f > 1.0 - EDGE_TOLERANCE && c + 2 < n {
                v.push(c + 1);
            }
            cands.push(v);
        }
        let supported = |idx: &[usize]| -> bool {
            let q = idx
                .iter()
                .zip(&self.axes)
                .fold(0, |acc, (&i, a)| acc * a.len() + i);
            self.nodes[q].support == Support::Supported
        };
        let cell_supported = |cell: &[usize]| -> bool {
            (0..1usize << m).all(|corner| {
                let idx: Vec<usize> = (0..m).map(|l| cell[l] + ((corner >> l) & 1)).collect();
                supported(&idx)
            })
        };
        // every combination of the candidates
        let total: usize = cands.iter().map(Vec::len).product();
        (0..total).any(|mut code| {
            let cell: Vec<usize> = cands
                .iter()
                .map(|c| {
                    let v = c[code % c.len()];
                    code /= c.len();
                    v
                })
                .collect();
            cell_supported(&cell)
        })
    }
}

/// The trajectory_interval of an m-D prediction.
pub const ND_NO_TRAJECTORY: &str = "not offered in m shape variables yet: the m-D held-out \
     prediction is the body velocity with its interval; the trajectory is planar only";

/// Predicts the body velocity of the held-out `motion` (m shape variables) from the smooth fit
/// `smooth` inside the support of its grid `grid` (module documentation). Err when the
/// dimensions differ or no frame lies inside the support.
pub fn predict_holdout_nd(
    smooth: &SmoothConnectionNd,
    grid: &EmpiricalConnectionNd,
    motion: &Motion,
    settings: &HoldoutSettings,
) -> Result<HoldoutPrediction> {
    let m = smooth.m();
    if motion.n_shape != m || grid.m != m {
        return Err(Error::invalid(
            "shape",
            format!(
                "the held-out log has {} shape variables, the empirical connection {m}",
                motion.n_shape
            ),
        ));
    }
    let n = motion.len();
    let l = motion.body_length_m;
    let mut out =
        HoldoutPrediction::unpredicted(motion.times_s(), ND_NO_TRAJECTORY.to_string(), *settings);
    let (mut se, mut ss, mut covered, mut count) = ([0.0; 3], [0.0; 3], [0usize; 3], 0usize);
    let (mut runs, mut previous) = (0i64, false);
    for k in 0..n {
        let p = motion.pose[k];
        if p.iter().all(|v| v.is_finite()) {
            out.measured_pose[k] = [p[0] / l, p[1] / l, p[2]];
        }
        let usable = motion.usable(k);
        if usable {
            out.measured_velocity[k] = motion.body_velocity_model(k);
        }
        let a = motion.alpha_at(k);
        if !(usable && grid.inside(a)) {
            previous = false;
            continue;
        }
        let (xi, sd) = smooth.predict(a, motion.alpha_dot_at(k));
        out.predicted_velocity[k] = xi;
        out.velocity_sd[k] = sd;
        if !previous {
            runs += 1;
        }
        previous = true;
        out.run[k] = runs - 1;
        let y = out.measured_velocity[k];
        count += 1;
        for c in 0..3 {
            se[c] += (xi[c] - y[c]).powi(2);
            ss[c] += y[c] * y[c];
            covered[c] += usize::from((xi[c] - y[c]).abs() <= 2.0 * sd[c]);
        }
    }
    if count == 0 {
        return Err(Error::data(
            "held-out log",
            "no frame of the held-out log lies inside the fitted support",
        ));
    }
    let c = count as f64;
    out.summary.frames_predicted = count;
    out.summary.runs = runs as usize;
    out.summary.rmse = se.map(|s| (s / c).sqrt());
    out.summary.rmse_relative = [0, 1, 2].map(|i| (se[i] / ss[i]).sqrt());
    out.summary.interval_coverage_2sigma = covered.map(|v| v as f64 / c);
    Ok(out)
}
