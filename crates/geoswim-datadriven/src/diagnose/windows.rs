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
    /// The pose smoother's stencil at the start and at the end (None: not modelled).
    pub ends: [Option<Stencil>; 2],
}

/// What the pose smoother does at one end of a window: the measured pose there is
/// Σⱼ wⱼ g(tⱼ) over the frames of its window (Savitzky–Golay applied to x, y and θ: linear in
/// them), not g(t_end). Where the body velocity changes fast — the kink of the absolute stretch
/// law at κ = 0 makes ξ jump — that is a bias of the measured pose (0.7 mrad at the crossing on
/// a circle gait with b = 0.1); the prediction passes the model's poses along the same shape
/// path through the same weights, so both sides carry the same filter.
#[derive(Debug, Clone, PartialEq)]
pub struct Stencil {
    /// The smoothed shape at every frame of the stencil, flat (frames × m).
    pub path: Vec<f64>,
    /// Index of the end frame within the stencil.
    pub centre: usize,
    /// The smoother's weight of each frame (0 for frames it skipped).
    pub weights: Vec<f64>,
}

impl Stencil {
    /// b = Σⱼ wⱼ pⱼ: the weighted local poses pⱼ = (x/L, y/L, θ) of the stencil's frames seen
    /// from the end frame (p = 0 there), from the model's steps along the path. Since the
    /// weights sum to 1, the smoothed pose is g_end ∘ b to first order in b.
    pub fn bias(
        &self,
        model: &dyn StepModel,
        kinks: &[(usize, f64)],
        m: usize,
    ) -> Result<[f64; 3]> {
        let n = self.path.len() / m;
        let frame = |k: usize| &self.path[k * m..(k + 1) * m];
        let mut acc = [0.0; 3];
        // forward: p_{k+1} = p_k ∘ step(k → k+1); backward: p_{k−1} = p_k ∘ step(k−1 → k)⁻¹
        let mut p = [0.0; 3];
        for k in self.centre..n.saturating_sub(1) {
            p = compose(p, &shape_step(model, kinks, frame(k), frame(k + 1))?);
            for c in 0..3 {
                acc[c] += self.weights[k + 1] * p[c];
            }
        }
        let mut p = [0.0; 3];
        for k in (1..=self.centre).rev() {
            p = compose(
                p,
                &shape_step(model, kinks, frame(k - 1), frame(k))?.inverse(),
            );
            for c in 0..3 {
                acc[c] += self.weights[k - 1] * p[c];
            }
        }
        Ok(acc)
    }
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

    /// The planes αᵢ = v (index, value) on which A jumps (a kink of the stretch law); a step
    /// that crosses one is split there. None by default.
    fn kinks(&self) -> Vec<(usize, f64)> {
        Vec::new()
    }
}

impl StepModel for crate::diagnose::effects::Augmented {
    fn step(&self, alpha: &[f64], delta: &[f64]) -> Result<[f64; 3]> {
        self.predict(alpha, delta)
    }

    fn kinks(&self) -> Vec<(usize, f64)> {
        self.system.kink_planes()
    }
}

/// One shape step a → b of the midpoint rule, as a pose change (x/L, y/L, θ).
///
/// The midpoint rule is exact to second order where A is smooth. Where A jumps — on a kink
/// plane of the model (the absolute stretch law at κ = 0) — its error is first order in the
/// step (one side's A used over the whole step: 0.006 body lengths per half-second window on a
/// circle gait with b = 0.1), so a step that crosses a kink plane is split at the crossing of
/// the straight segment a → b, and each part uses its own midpoint.
fn shape_step(
    model: &dyn StepModel,
    kinks: &[(usize, f64)],
    a: &[f64],
    b: &[f64],
) -> Result<nalgebra::Isometry2<f64>> {
    let m = a.len();
    let mut cuts: Vec<f64> = vec![0.0];
    for &(i, v) in kinks {
        if (a[i] - v) * (b[i] - v) < 0.0 {
            cuts.push((v - a[i]) / (b[i] - a[i]));
        }
    }
    cuts.push(1.0);
    if cuts.len() > 3 {
        cuts.sort_by(f64::total_cmp);
    }
    let mut g = nalgebra::Isometry2::identity();
    let (mut mid, mut d) = (vec![0.0; m], vec![0.0; m]);
    for part in cuts.windows(2) {
        let (f0, f1) = (part[0], part[1]);
        for i in 0..m {
            let (p0, p1) = (a[i] + f0 * (b[i] - a[i]), a[i] + f1 * (b[i] - a[i]));
            mid[i] = 0.5 * (p0 + p1);
            d[i] = p1 - p0;
        }
        let tw = model.step(&mid, &d)?;
        g *= geoswim_core::se2::exp(&Vector3::new(tw[0], tw[1], tw[2]));
    }
    Ok(g)
}

/// (x, y, θ) of a pose with θ carried on unwrapped: θ₀ + the step's rotation angle.
fn compose(acc: [f64; 3], step: &nalgebra::Isometry2<f64>) -> [f64; 3] {
    let (s, c) = acc[2].sin_cos();
    let (x, y) = (step.translation.x, step.translation.y);
    [
        acc[0] + c * x - s * y,
        acc[1] + s * x + c * y,
        acc[2] + step.rotation.angle(),
    ]
}

/// The pose change Π exp(twist_k) along a window's path (x, y in the start frame, θ summed),
/// step by step (`shape_step`), then passed through the pose smoother's stencils at both ends
/// ([`Stencil`]) as the measured change was.
pub fn predict_window(model: &dyn StepModel, w: &Window, m: usize) -> Result<[f64; 3]> {
    let n = w.points(m);
    let kinks = model.kinks();
    let mut acc = [0.0f64; 3];
    for k in 0..n.saturating_sub(1) {
        let (a, b) = (
            &w.path[k * m..(k + 1) * m],
            &w.path[(k + 1) * m..(k + 2) * m],
        );
        acc = compose(acc, &shape_step(model, &kinks, a, b)?);
    }
    let [x, y, th] = acc;
    if w.ends.iter().all(Option::is_none) {
        return Ok(acc);
    }
    let bias = |e: &Option<Stencil>| -> Result<[f64; 3]> {
        match e {
            Some(st) => st.bias(model, &kinks, m),
            None => Ok([0.0; 3]),
        }
    };
    let (b0, b1) = (bias(&w.ends[0])?, bias(&w.ends[1])?);
    // smoothed start S₀ = b₀ and end S₁ = (x, y, θ) ∘ b₁ in the true start frame; the measured
    // change is S₁ seen from S₀
    let (s, c) = th.sin_cos();
    let e = [
        x + c * b1[0] - s * b1[1],
        y + s * b1[0] + c * b1[1],
        th + b1[2],
    ];
    let (dx, dy) = (e[0] - b0[0], e[1] - b0[1]);
    let (s0, c0) = b0[2].sin_cos();
    Ok([c0 * dx + s0 * dy, -s0 * dx + c0 * dy, e[2] - b0[2]])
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
fn noise_of(
    trial: &Trial,
    nominal: &System,
    raw: &[crate::shape::FrameShape],
    sg: &SavitzkyGolay,
) -> Result<([f64; 3], f64)> {
    let m = &trial.motion;
    let w0 = super::floor::centre_weight(sg);
    if trial.markers.is_none() || raw.len() != m.len() {
        // A state log has no raw samples: no estimate of the noise of its poses (taken small).
        return Ok(([1e-8; 3], 1e-8));
    }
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
    let raw: Vec<crate::shape::FrameShape> = match &trial.markers {
        Some(markers) => {
            ShapeExtractor::new(&trial.rig, markers, nominal.spec().base_frame)?.all_frames(markers)
        }
        None => Vec::new(),
    };
    let (var, var_th) = noise_of(trial, nominal, &raw, &SavitzkyGolay::default())?;
    let ok = |k: usize| {
        m.quality[k] & QUALITY_EXCLUDED == 0
            && m.alpha_at(k).iter().all(|v| v.is_finite())
            && m.pose[k].iter().all(|v| v.is_finite())
    };
    // The pose smoother's weights at a frame (over the samples it used: extracted, not excluded).
    let sg = SavitzkyGolay::default();
    let pose_valid: Vec<bool> = (0..m.len())
        .map(|k| m.quality[k] & QUALITY_EXCLUDED == 0 && raw.get(k).is_some_and(|f| f.valid))
        .collect();
    let stencil = |e: usize| -> Option<Stencil> {
        if raw.is_empty() {
            // a state log: its poses are the recorder's, not smoothed here
            return None;
        }
        let w = sg.value_weights(&times, &pose_valid, e)?;
        let (lo, hi) = (w.first()?.0, w.last()?.0);
        let mut path = Vec::with_capacity((hi - lo + 1) * ns);
        for k in lo..=hi {
            let a = m.alpha_at(k);
            if !a.iter().all(|v| v.is_finite()) {
                return None;
            }
            path.extend_from_slice(a);
        }
        let mut weights = vec![0.0; hi - lo + 1];
        for (k, wk) in w {
            weights[k - lo] = wk;
        }
        Some(Stencil {
            path,
            centre: e - lo,
            weights,
        })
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
                ends: [stencil(start), stencil(j)],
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

    /// The absolute stretch law has a kink at κ = 0: A jumps there, the body velocity jumps as
    /// a curvature crosses zero, and the pose smoother rounds the corner. A noise-free
    /// recording of such a robot must still match the model that made it as closely as a
    /// smooth one does: before the steps were split at kink planes and the smoother's stencil
    /// was applied to the prediction, the worst window was off by 0.006 body lengths (40× the
    /// smooth robot's).
    #[test]
    fn a_kinked_stretch_law_matches_as_well_as_a_smooth_one() {
        let spec = SystemSpec::preset("piecewise").expect("preset");
        let nominal = System::new(spec.clone()).expect("system");
        let mut worst_of = Vec::new();
        for b in [0.0, 0.1] {
            let mut truth = spec.clone();
            truth.elongation = geoswim_core::Elongation::Absolute { b };
            let system = System::new(truth).expect("system");
            let mut s = SynthSettings::new(Rig::piecewise_default(2, 0.22));
            s.noise_m = 0.0;
            s.dropout_rate = 0.0;
            s.period_s = 1.0;
            s.periods = 10.0;
            let out = synthesize(&system, &Gait::circle([0.0, 0.0], 2.5), &s).expect("synth");
            let trial = trial_from_markers(
                std::path::Path::new("kinked.mcap"),
                &out.markers,
                &s.rig,
                &TrialOptions::default(),
            )
            .expect("trial");
            let w = windows_of(&trial, 0, &nominal, &WindowSettings::default()).expect("windows");
            assert!(w.len() > 10 && w.iter().all(|w| w.ends.iter().all(Option::is_some)));
            let aug = Augmented::new(
                &spec,
                &[crate::diagnose::effects::Effect::ElongationAbsolute],
                &[b],
            )
            .expect("aug");
            let pred = predict_all(&aug, &w, 2).expect("predict");
            let worst = w
                .iter()
                .zip(&pred)
                .flat_map(|(win, p)| (0..3).map(move |c| (win.measured[c] - p[c]).abs()))
                .fold(0.0f64, f64::max);
            worst_of.push(worst);
        }
        assert!(worst_of[0] < 3e-4, "smooth: {worst_of:?}");
        assert!(
            worst_of[1] < 2.0 * worst_of[0],
            "kinked vs smooth: {worst_of:?}"
        );
    }
}
