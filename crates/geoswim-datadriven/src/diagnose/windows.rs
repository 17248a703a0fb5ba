//! Position-domain evidence: the model integrated along the measured shape path over short
//! windows, compared with the measured change of body pose over the same window.
//!
//! Comparing velocities, ξ_meas against −A(α) α̇, puts the differentiated shape α̇ — noisy and
//! filtered — inside the prediction: an error in a regressor biases the fitted parameters
//! (errors in variables), and an effect that changes ξ by a few percent of the per-frame noise
//! is invisible frame by frame. Over a window [t₀, t₁] both problems shrink:
//!
//!   Δg_meas = g(t₀)⁻¹ g(t₁),     Δĝ(θ) = Π_k exp(Ad_{h⁻¹} (−A(ᾱ_k; θ) Δα_k))
//!
//! with Δα_k = α_{k+1} − α_k and ᾱ_k = ½(α_k + α_{k+1}) along the (smoothed) measured path at
//! a stride of a few frames: the midpoint rule is unbiased for white shape noise (the noise
//! terms telescope), the shape noise enters only at the window's ends, and the signal of an
//! effect grows with the window while the noise does not. The residual compares the
//! coordinates (x/L, y/L, θ) of Δg_meas and Δĝ in the window's start frame.
//!
//! **Noise of a window.** With d_k the difference of the raw (unsmoothed) and smoothed pose and
//! shape at frame k, the combination c_k = d_g,k − A(α_k) d_α,k (body frame, the pose noise
//! less what the shape noise does to the prediction; their correlation is included) has
//! variance (1 − w₀) v, where v is the variance of the same combination of the *smoothed*
//! values divided by w₀ (w₀ the smoother's weight on the centre sample). A window's two ends
//! are independent (windows are separated by the smoother's width), so its residual variance
//! is 2 w₀ v_c per component, plus, for x and y, the start orientation's noise times the
//! displacement. A robust scale (median absolute deviation) keeps stray markers out.

use geoswim_core::System;
use nalgebra::Vector3;
use rayon::prelude::*;

use crate::differentiate::SavitzkyGolay;
use crate::error::Result;
use crate::shape::ShapeExtractor;
use crate::state::QUALITY_EXCLUDED;
use crate::trial::Trial;

/// How windows are cut.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WindowSettings {
    /// Window length, seconds.
    pub duration_s: f64,
    /// Integration stride, frames.
    pub stride: usize,
    /// Frames skipped between consecutive windows (≥ the smoother's width: independent ends).
    pub separation: usize,
}

impl Default for WindowSettings {
    fn default() -> Self {
        WindowSettings {
            duration_s: 0.5,
            stride: 4,
            separation: 2 * SavitzkyGolay::default().half_window + 1,
        }
    }
}

/// One window of one trial.
#[derive(Debug, Clone, PartialEq)]
pub struct Window {
    /// Index of the trial.
    pub trial: usize,
    /// Start and end time, seconds from the trial's first frame.
    pub t: [f64; 2],
    /// The shape path at the stride, flat (points × m).
    pub path: Vec<f64>,
    /// Measured pose change in the start frame: (x/L, y/L, θ).
    pub measured: [f64; 3],
    /// Standard deviation of the measured change from noise, per component.
    pub sigma: [f64; 3],
    /// Gait phase at the window's middle (fraction of a turn of α about its centroid).
    pub phase: f64,
}

impl Window {
    /// Number of shape points on the path.
    pub fn points(&self, m: usize) -> usize {
        self.path.len() / m
    }
}

/// Anything that predicts a body twist for a shape step: ξ Δt = P(ᾱ, Δα).
pub trait StepModel: Sync {
    /// The body twist (x/L, y/L, θ) of the shape step Δα at the midpoint ᾱ.
    fn step(&self, alpha: &[f64], delta: &[f64]) -> Result<[f64; 3]>;
}

impl StepModel for crate::diagnose::effects::Augmented {
    fn step(&self, alpha: &[f64], delta: &[f64]) -> Result<[f64; 3]> {
        self.predict(alpha, delta)
    }
}

/// The pose change Π exp(twist_k) along a window's path (x, y in the start frame, θ summed).
pub fn predict_window(model: &dyn StepModel, w: &Window, m: usize) -> Result<[f64; 3]> {
    let n = w.points(m);
    let (mut x, mut y, mut th) = (0.0f64, 0.0f64, 0.0f64);
    let mut mid = vec![0.0; m];
    let mut d = vec![0.0; m];
    for k in 0..n.saturating_sub(1) {
        for i in 0..m {
            let (a, b) = (w.path[k * m + i], w.path[(k + 1) * m + i]);
            mid[i] = 0.5 * (a + b);
            d[i] = b - a;
        }
        let tw = model.step(&mid, &d)?;
        let step = geoswim_core::se2::exp(&Vector3::new(tw[0], tw[1], tw[2]));
        let (s, c) = th.sin_cos();
        x += c * step.translation.x - s * step.translation.y;
        y += s * step.translation.x + c * step.translation.y;
        th += tw[2];
    }
    Ok([x, y, th])
}

/// Predictions of every window (in parallel).
pub fn predict_all(model: &dyn StepModel, windows: &[Window], m: usize) -> Result<Vec<[f64; 3]>> {
    windows
        .par_iter()
        .map(|w| predict_window(model, w, m))
        .collect()
}

fn robust_var(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    let med = v[v.len() / 2];
    let mut dev: Vec<f64> = v.iter().map(|x| (x - med).abs()).collect();
    dev.sort_by(|a, b| a.total_cmp(b));
    (1.4826 * dev[dev.len() / 2]).powi(2)
}

/// Noise variance of the smoothed pose-less-prediction combination per component (model units),
/// and of the smoothed orientation alone.
fn noise_of(trial: &Trial, nominal: &System, sg: &SavitzkyGolay) -> Result<([f64; 3], f64)> {
    let m = &trial.motion;
    let w0 = super::floor::centre_weight(sg);
    let Some(markers) = &trial.markers else {
        // A state log has no raw samples: no estimate of the noise of its poses (taken small).
        return Ok(([1e-8; 3], 1e-8));
    };
    let extractor = ShapeExtractor::new(&trial.rig, markers, nominal.spec().base_frame)?;
    let raw = extractor.all_frames(markers);
    let l = m.body_length_m;
    let ns = m.n_shape;
    let idx: Vec<usize> = (0..m.len())
        .step_by(3)
        .filter(|&k| {
            m.quality[k] & QUALITY_EXCLUDED == 0
                && raw[k].valid
                && m.alpha_at(k).iter().all(|v| v.is_finite())
                && m.pose[k].iter().all(|v| v.is_finite())
        })
        .collect();
    let comb: Vec<[f64; 4]> = idx
        .par_iter()
        .map(|&k| {
            let (s, c) = m.pose[k][2].sin_cos();
            let dx = (raw[k].pose[0] - m.pose[k][0]) / l;
            let dy = (raw[k].pose[1] - m.pose[k][1]) / l;
            let mut dth = raw[k].pose[2] - m.pose[k][2];
            dth -= std::f64::consts::TAU * (dth / std::f64::consts::TAU).round();
            let mut e = [c * dx + s * dy, -s * dx + c * dy, dth];
            if let Ok(a) = nominal.connection(m.alpha_at(k)) {
                for i in 0..ns {
                    let da = raw[k].alpha[i] - m.alpha_at(k)[i];
                    for r in 0..3 {
                        e[r] += a[(r, i)] * da;
                    }
                }
            }
            [e[0], e[1], e[2], dth]
        })
        .collect();
    let scale = w0 / (1.0 - w0).max(1e-6);
    let var = |c: usize| {
        let mut v: Vec<f64> = comb
            .iter()
            .map(|e| e[c])
            .filter(|v| v.is_finite())
            .collect();
        robust_var(&mut v) * scale
    };
    Ok(([var(0), var(1), var(2)], var(3)))
}

/// Cuts a trial's usable stretches into windows.
pub fn windows_of(
    trial: &Trial,
    index: usize,
    nominal: &System,
    settings: &WindowSettings,
) -> Result<Vec<Window>> {
    let m = &trial.motion;
    let ns = m.n_shape;
    let times = m.times_s();
    let l = m.body_length_m;
    let (var, var_th) = noise_of(trial, nominal, &SavitzkyGolay::default())?;
    let ok = |k: usize| {
        m.quality[k] & QUALITY_EXCLUDED == 0
            && m.alpha_at(k).iter().all(|v| v.is_finite())
            && m.pose[k].iter().all(|v| v.is_finite())
    };
    // Gait phase: angle of α about its centroid.
    let good: Vec<usize> = (0..m.len()).filter(|&k| ok(k)).collect();
    let mut centre = vec![0.0; ns];
    for &k in &good {
        for i in 0..ns {
            centre[i] += m.alpha_at(k)[i] / good.len().max(1) as f64;
        }
    }
    let phase_of = |k: usize| -> f64 {
        if ns < 2 {
            return 0.0;
        }
        let a = m.alpha_at(k);
        let ang = (a[1] - centre[1]).atan2(a[0] - centre[0]);
        ang.rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU
    };
    let mut out = Vec::new();
    let mut k = 0;
    let n = m.len();
    while k < n {
        if !ok(k) {
            k += 1;
            continue;
        }
        // Walk forward at the stride while the frames stay usable and within the duration.
        let start = k;
        let mut frames = vec![start];
        let mut j = start;
        loop {
            let next = j + settings.stride;
            if next >= n || (j + 1..=next).any(|q| !ok(q)) {
                break;
            }
            if times[next] - times[start] > settings.duration_s + 1e-9 {
                break;
            }
            j = next;
            frames.push(j);
        }
        let complete = times[j] - times[start] >= 0.75 * settings.duration_s;
        if complete && frames.len() >= 3 {
            let p0 = m.pose[start];
            let p1 = m.pose[j];
            let (s, c) = p0[2].sin_cos();
            let (dx, dy) = ((p1[0] - p0[0]) / l, (p1[1] - p0[1]) / l);
            let measured = [c * dx + s * dy, -s * dx + c * dy, p1[2] - p0[2]];
            // (a noise-free recording still gets a positive scale: 1e-9 body lengths)
            let sigma = [
                (2.0 * var[0] + var_th * measured[1].powi(2))
                    .sqrt()
                    .max(1e-9),
                (2.0 * var[1] + var_th * measured[0].powi(2))
                    .sqrt()
                    .max(1e-9),
                (2.0 * var[2]).sqrt().max(1e-9),
            ];
            let mut path = Vec::with_capacity(frames.len() * ns);
            for &f in &frames {
                path.extend_from_slice(m.alpha_at(f));
            }
            out.push(Window {
                trial: index,
                t: [times[start], times[j]],
                path,
                measured,
                sigma,
                phase: phase_of(frames[frames.len() / 2]),
            });
            k = j + settings.separation.max(1);
        } else {
            k = j + 1;
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::diagnose::effects::Augmented;
    use crate::rig::Rig;
    use crate::synth::{SynthSettings, synthesize};
    use crate::trial::{TrialOptions, trial_from_markers};
    use geoswim_core::{Gait, SystemSpec};

    #[test]
    fn windows_of_a_noise_free_recording_match_the_model_that_made_it() {
        // synth integrates ġ = g ξ̂ with the core's Magnus steps on the exact gait; the windows
        // integrate the midpoint rule along the extracted (smoothed) shape path at a stride of 4:
        // two different integrations of the same model must agree.
        let spec = SystemSpec::preset("piecewise").expect("preset");
        let system = System::new(spec.clone()).expect("system");
        let mut s = SynthSettings::new(Rig::piecewise_default(2, 0.22));
        s.noise_m = 0.0;
        s.dropout_rate = 0.0;
        s.period_s = 4.0;
        s.periods = 5.0;
        let out = synthesize(&system, &Gait::circle([0.5, -0.5], 2.0), &s).expect("synth");
        let trial = trial_from_markers(
            std::path::Path::new("circle.mcap"),
            &out.markers,
            &s.rig,
            &TrialOptions::default(),
        )
        .expect("trial");
        let w = windows_of(&trial, 0, &system, &WindowSettings::default()).expect("windows");
        assert!(w.len() > 20, "{} windows", w.len());
        let aug = Augmented::new(&spec, &[], &[]).expect("aug");
        let pred = predict_all(&aug, &w, 2).expect("predict");
        let (mut worst, mut largest) = (0.0f64, 0.0f64);
        for (win, p) in w.iter().zip(&pred) {
            for c in 0..3 {
                worst = worst.max((win.measured[c] - p[c]).abs());
                largest = largest.max(win.measured[c].abs());
            }
        }
        assert!(largest > 0.01, "the windows must move: {largest}");
        assert!(worst < 2e-3 * largest, "{worst} vs {largest}");
        // A wrong model is far off on the same windows.
        let wrong = Augmented::new(
            &spec,
            &[crate::diagnose::effects::Effect::DragRatio],
            &[1.6],
        )
        .expect("wrong");
        let pw = predict_all(&wrong, &w, 2).expect("predict");
        let off = w
            .iter()
            .zip(&pw)
            .map(|(win, p)| (win.measured[0] - p[0]).abs())
            .fold(0.0f64, f64::max);
        assert!(off > 20.0 * worst, "{off} vs {worst}");
    }
}
