//! The noise floor: how large a body-velocity residual marker noise alone makes.
//!
//! 1. Marker noise σ: each marker coordinate is smoothed by the pipeline's own
//!    Savitzky–Golay filter; the residual variance, divided by 1 − w₀ (w₀ the
//!    filter's weight on the centre sample, which the residual lacks), estimates σ².
//! 2. Parametric bootstrap: the smoothed markers stand in for the truth; σ-noise
//!    is added (same gaps) and the whole extraction (circle fits, pose,
//!    differentiation) re-run. What noise does to the *residual* of a model,
//!    e = ξ − ξ̂(α, α̇), is the floor: the RMS over frames of
//!    e(noisy copy) − e(clean copy), per component, with ξ̂ the nominal model's
//!    prediction (noise in α̇ enters ξ̂ and ξ alike, so it partly cancels: the
//!    floor of the residual is smaller than the noise of ξ alone). Its
//!    autocorrelation time τ (frames) sets the effective sample size n/τ.
//!
//! A trial read from `/geoswim/state` (no markers) falls back to the RMS of the
//! body velocity's high-pass part (velocity minus its smoothed self).

use rand::RngExt;
use rand::SeedableRng;
use rand::rngs::StdRng;

use crate::differentiate::SavitzkyGolay;
use crate::error::Result;
use crate::markers::MarkerTrajectories;
use crate::motion::{Motion, MotionSettings, extract_motion};
use crate::rig::Rig;
use geoswim_core::System;

/// The noise floor of one trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NoiseFloor {
    /// Estimated marker noise, metres (NaN without markers).
    pub marker_sigma_m: f64,
    /// RMS body-velocity error from noise alone per component (v_x/L, v_y/L, ω).
    pub xi: [f64; 3],
    /// Autocorrelation time of that error, frames.
    pub tau_frames: f64,
}

/// The smoother's weight w₀ on the centre sample.
pub(crate) fn centre_weight(sg: &SavitzkyGolay) -> f64 {
    let n = 2 * sg.half_window + 1;
    let t: Vec<f64> = (0..n).map(|k| k as f64).collect();
    let mut delta = vec![0.0; n];
    delta[sg.half_window] = 1.0;
    sg.apply(&t, &delta)[sg.half_window].value
}

fn standard_normal(rng: &mut StdRng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Smooths every marker coordinate; returns the smoothed copy and σ.
fn smooth_markers(markers: &MarkerTrajectories, sg: &SavitzkyGolay) -> (MarkerTrajectories, f64) {
    let t = markers.times_s();
    let nm = markers.n_markers();
    let mut out = markers.clone();
    let (mut ss, mut n) = (0.0, 0usize);
    for m in 0..nm {
        for c in 0..3 {
            let v: Vec<f64> = (0..markers.n_frames())
                .map(|k| markers.position(k, m)[c])
                .collect();
            let s = sg.apply(&t, &v);
            for (k, sm) in s.iter().enumerate() {
                if v[k].is_finite() {
                    if sm.value.is_finite() && !sm.edge {
                        ss += (v[k] - sm.value).powi(2);
                        n += 1;
                    }
                    out.positions[k * nm + m][c] =
                        if sm.value.is_finite() { sm.value } else { v[k] };
                }
            }
        }
    }
    let w0 = centre_weight(sg);
    let sigma = if n > 0 {
        (ss / n as f64 / (1.0 - w0).max(1e-6)).sqrt()
    } else {
        f64::NAN
    };
    (out, sigma)
}

/// The nominal model's residual ξ − ξ̂ at frame k (None if unusable).
fn residual(m: &Motion, k: usize, model: Option<&System>) -> Option<[f64; 3]> {
    if !m.usable(k) {
        return None;
    }
    let x = m.body_velocity_model(k);
    let Some(system) = model else { return Some(x) };
    let a = system.connection(m.alpha_at(k)).ok()?;
    let d = m.alpha_dot_at(k);
    Some([0, 1, 2].map(|r| x[r] + (0..d.len()).map(|i| a[(r, i)] * d[i]).sum::<f64>()))
}

fn rms_difference(
    a: &Motion,
    b: &Motion,
    model: Option<&System>,
    stride: usize,
) -> ([f64; 3], Vec<[f64; 3]>) {
    let mut se = [0.0; 3];
    let mut diffs = Vec::new();
    for k in (0..a.len()).step_by(stride.max(1)) {
        let (Some(x), Some(y)) = (residual(a, k, model), residual(b, k, model)) else {
            continue;
        };
        let d = [x[0] - y[0], x[1] - y[1], x[2] - y[2]];
        for c in 0..3 {
            se[c] += d[c] * d[c];
        }
        diffs.push(d);
    }
    let n = diffs.len().max(1) as f64;
    ([0, 1, 2].map(|c| (se[c] / n).sqrt()), diffs)
}

/// Autocorrelation time 1 + 2 Σ ρ_k (summed while ρ_k > 0.05), averaged over components.
fn autocorrelation_time(d: &[[f64; 3]]) -> f64 {
    let n = d.len();
    if n < 10 {
        return 1.0;
    }
    let mut taus = Vec::new();
    for c in 0..3 {
        let var: f64 = d.iter().map(|v| v[c] * v[c]).sum::<f64>() / n as f64;
        if var <= 0.0 {
            continue;
        }
        let mut tau = 1.0;
        for lag in 1..(n / 4).min(200) {
            let rho = (0..n - lag).map(|k| d[k][c] * d[k + lag][c]).sum::<f64>()
                / ((n - lag) as f64 * var);
            if rho < 0.05 {
                break;
            }
            tau += 2.0 * rho;
        }
        taus.push(tau);
    }
    if taus.is_empty() {
        1.0
    } else {
        taus.iter().sum::<f64>() / taus.len() as f64
    }
}

/// The floor of a trial with markers, by `replicates` bootstrap copies, for the residual of
/// `model` (None: of the body velocity itself).
pub fn noise_floor(
    markers: &MarkerTrajectories,
    rig: &Rig,
    settings: &MotionSettings,
    model: Option<&System>,
    replicates: usize,
    seed: u64,
) -> Result<NoiseFloor> {
    let sg = settings.smoothing;
    let (clean, sigma) = smooth_markers(markers, &sg);
    let truth = extract_motion(&clean, rig, settings)?;
    let mut rng = StdRng::seed_from_u64(seed);
    let mut se = [0.0; 3];
    let mut all = Vec::new();
    for _ in 0..replicates.max(1) {
        let mut noisy = clean.clone();
        for p in noisy.positions.iter_mut() {
            if p[0].is_finite() {
                for c in p.iter_mut() {
                    *c += sigma * standard_normal(&mut rng);
                }
            }
        }
        let m = extract_motion(&noisy, rig, settings)?;
        // Every frame for τ; the model residual on every second frame is plenty for the RMS.
        let (r, d) = rms_difference(&m, &truth, model, 1);
        for c in 0..3 {
            se[c] += r[c] * r[c];
        }
        all.extend(d);
    }
    let b = replicates.max(1) as f64;
    Ok(NoiseFloor {
        marker_sigma_m: sigma,
        xi: [0, 1, 2].map(|c| (se[c] / b).sqrt()),
        tau_frames: autocorrelation_time(&all),
    })
}

/// The fallback floor of a trial without markers.
pub fn floor_from_velocity(motion: &Motion) -> NoiseFloor {
    let sg = SavitzkyGolay {
        half_window: 12,
        degree: 3,
    };
    let t = motion.times_s();
    let mut se = [0.0; 3];
    let mut diffs = Vec::new();
    let comps: Vec<Vec<f64>> = (0..3)
        .map(|c| {
            (0..motion.len())
                .map(|k| {
                    if motion.usable(k) {
                        motion.body_velocity_model(k)[c]
                    } else {
                        f64::NAN
                    }
                })
                .collect()
        })
        .collect();
    let smooth: Vec<_> = comps.iter().map(|v| sg.apply(&t, v)).collect();
    for k in 0..motion.len() {
        let d = [0, 1, 2].map(|c| comps[c][k] - smooth[c][k].value);
        if d.iter().all(|v| v.is_finite()) {
            for c in 0..3 {
                se[c] += d[c] * d[c];
            }
            diffs.push(d);
        }
    }
    let n = diffs.len().max(1) as f64;
    NoiseFloor {
        marker_sigma_m: f64::NAN,
        xi: [0, 1, 2].map(|c| (se[c] / n).sqrt()),
        tau_frames: autocorrelation_time(&diffs),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::synth::{SynthSettings, synthesize};
    use geoswim_core::{Gait, System};

    #[test]
    fn marker_noise_is_estimated_and_the_floor_grows_with_it() {
        let system = System::preset("piecewise").expect("preset");
        let gait = Gait::circle([0.0, 0.0], 2.0);
        let mut floors = Vec::new();
        for noise in [2e-4, 5e-4] {
            let mut s = SynthSettings::new(Rig::piecewise_default(2, 0.22));
            s.noise_m = noise;
            s.periods = 4.0;
            let out = synthesize(&system, &gait, &s).expect("synth");
            let f = noise_floor(&out.markers, &s.rig, &MotionSettings::default(), None, 2, 3)
                .expect("floor");
            // With the true model, the residual floor matches the residual of the noisy recording.
            let fm = noise_floor(
                &out.markers,
                &s.rig,
                &MotionSettings::default(),
                Some(&system),
                2,
                3,
            )
            .expect("floor");
            let noisy =
                extract_motion(&out.markers, &s.rig, &MotionSettings::default()).expect("motion");
            let mut sr = [0.0; 3];
            let mut nr = 0.0;
            for k in 0..noisy.len() {
                if let Some(e) = residual(&noisy, k, Some(&system)) {
                    for c in 0..3 {
                        sr[c] += e[c] * e[c];
                    }
                    nr += 1.0;
                }
            }
            for c in 0..3 {
                let actual = (sr[c] / nr).sqrt();
                assert!(
                    (fm.xi[c] / actual - 1.0).abs() < 0.25,
                    "residual component {c}: floor {} vs actual {actual}",
                    fm.xi[c]
                );
            }
            assert!(
                (f.marker_sigma_m / noise - 1.0).abs() < 0.1,
                "σ {} for {noise}",
                f.marker_sigma_m
            );
            // The bootstrap floor matches the actual error of the noisy extraction against the truth.
            let motion =
                extract_motion(&out.markers, &s.rig, &MotionSettings::default()).expect("motion");
            let mut se = [0.0; 3];
            let mut n = 0.0;
            for k in 0..motion.len() {
                if motion.usable(k) {
                    let v = motion.body_velocity_model(k);
                    let t = &out.truth[k];
                    let tv = [
                        t.body_velocity[0] / 0.22,
                        t.body_velocity[1] / 0.22,
                        t.body_velocity[2],
                    ];
                    for c in 0..3 {
                        se[c] += (v[c] - tv[c]).powi(2);
                    }
                    n += 1.0;
                }
            }
            for c in 0..3 {
                let actual = (se[c] / n).sqrt();
                assert!(
                    (f.xi[c] / actual - 1.0).abs() < 0.35,
                    "component {c}: floor {} vs actual {actual}",
                    f.xi[c]
                );
            }
            assert!(f.tau_frames > 1.0);
            floors.push(f.xi[0]);
        }
        assert!(floors[1] > 2.0 * floors[0]);
    }
}
