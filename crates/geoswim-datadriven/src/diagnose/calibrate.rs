//! Self-calibration of the rig's marker spans from the measured stretch.
//!
//! The circle fit measures, per actuator i, the turning Δθ and the arc length ℓ between the
//! outermost markers; the shape is κ = Δθ / Δsᵢ and the stretch λ = ℓ / (Δsᵢ L), with Δsᵢ the
//! reference span between those markers that the rig file gives (`marker_s`). Every stretch law
//! of the library has λ(0) = 1 (the reference length is the rest length). If the markers really
//! sit a few millimetres away from their `marker_s` (a rig calibration error), the true span is
//! Δsᵢ (1 + cᵢ), and both measurements are off by the same factor:
//!
//!   λ_meas = (1 + cᵢ) λ_true,     κ_meas = κ_true / (1 + cᵢ).
//!
//! Each actuator's own regression λ − 1 = cᵢ + b₁ᵢ |κ| + b₂ᵢ κ² (both library laws at once, a
//! slope per actuator: the miscalibration scales each actuator's slope differently, and a
//! shared slope would bias the intercepts) estimates cᵢ. The rig is then corrected by scaling each actuator's `marker_s`
//! about the centre of its outermost markers by 1 + cᵢ, so that the span becomes Δsᵢ (1 + cᵢ),
//! and the motion is measured again from the same cleaned markers. The correction is exact to
//! first order for any stretch law with λ(0) = 1; when no marker is off it changes nothing
//! (cᵢ ≈ 0 within the regression's noise).
//!
//! The spans fix the shape; where each marker sits *within* the body still moves the measured
//! pose (the rigid fit of the rebuilt backbone to the markers). The rebuilt backbone passes
//! through the outermost markers of an actuator whatever their spacing, so the remaining
//! calibration is: a shift δᵢ of each actuator's marker set along the body (its span kept) and
//! an offset εᵢⱼ of each interior marker. They are found by minimising the markers' distance
//! to the rebuilt backbone over a sample of frames,
//!
//!   min Σₖ rmsₖ²(δ, ε),
//!
//! over about 600 frames, by cyclic golden-section searches over ±5 mm per parameter (three
//! sweeps). A common shift of every marker slides each actuator's markers along its own arc: a
//! rigid motion for a body of one curvature, so only weakly observable through the differences
//! of curvature between actuators (on a circle gait with 0.1 mm noise, freeing it drifts by
//! 1.4 mm). It is held: the mean marker position stays at the rig file's, and what is left of
//! a common shift acts on the data as a small frame offset along the body.

use serde::Serialize;

use geoswim_core::BaseFrame;

use crate::error::Result;
use crate::markers::MarkerTrajectories;
use crate::motion::{MotionSettings, extract_motion};
use crate::rig::{Rig, ShapeModel};
use crate::shape::ShapeExtractor;
use crate::trial::Trial;

/// What the self-calibration found and did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RigCalibration {
    /// 1 + cᵢ per actuator: the true marker span over the rig file's.
    pub span_scale: Vec<f64>,
    /// The corrected `marker_s` per actuator (reference arc length, body lengths).
    pub marker_s: Vec<Vec<f64>>,
    /// RMS distance of the markers to the rebuilt backbone over the sample frames, metres,
    /// with the rig file's positions and with the corrected ones.
    pub fit_rms_m: [f64; 2],
    /// Whether the motion was measured again with the corrected rig.
    pub applied: bool,
    /// Why not, when it was not applied.
    pub why_not: Option<String>,
}

/// Trials measured again with the corrected rig, and the calibration.
#[derive(Debug, Clone)]
pub struct Calibrated {
    /// The trials (the input's when the correction was not applied).
    pub trials: Vec<Trial>,
    /// What was found.
    pub calibration: RigCalibration,
}

/// The rig with each actuator's `marker_s` scaled about the centre of its outermost markers by
/// `scale[i]`; None when a marker would leave [−½, ½] or the order would change.
pub fn scaled_rig(rig: &Rig, scale: &[f64]) -> Option<Rig> {
    let mut out = rig.clone();
    for (a, &k) in out.actuators.iter_mut().zip(scale) {
        if !(k.is_finite() && k > 0.5 && k < 2.0) {
            return None;
        }
        let (first, last) = (*a.marker_s.first()?, *a.marker_s.last()?);
        let mid = 0.5 * (first + last);
        for s in a.marker_s.iter_mut() {
            *s = mid + (*s - mid) * k;
        }
        if a.marker_s.iter().any(|s| !(-0.5..=0.5).contains(s)) {
            return None;
        }
    }
    out.validate("self-calibrated rig").ok()?;
    Some(out)
}

/// The intercepts cᵢ of λ − 1 = cᵢ + b₁ᵢ |κ| + b₂ᵢ κ², per actuator, by least squares over the
/// usable frames of all trials (None for an actuator with fewer than 30 samples or a singular
/// system).
pub fn span_intercepts(trials: &[Trial]) -> Vec<Option<f64>> {
    let Some(first) = trials.first() else {
        return Vec::new();
    };
    let n_act = first.motion.n_actuators.min(first.motion.n_shape);
    (0..n_act)
        .map(|i| {
            // normal equations of [1, |κ|, κ²]
            let mut ata = nalgebra::Matrix3::<f64>::zeros();
            let mut atb = nalgebra::Vector3::<f64>::zeros();
            let mut n = 0usize;
            for t in trials {
                let m = &t.motion;
                for k in 0..m.len() {
                    if !m.usable(k) {
                        continue;
                    }
                    let (kappa, lam) = (m.alpha_at(k)[i], m.stretch[k * m.n_actuators + i]);
                    if !(kappa.is_finite() && lam.is_finite()) {
                        continue;
                    }
                    let row = nalgebra::Vector3::new(1.0, kappa.abs(), kappa * kappa);
                    ata += row * row.transpose();
                    atb += row * (lam - 1.0);
                    n += 1;
                }
            }
            if n < 30 {
                return None;
            }
            ata.lu().solve(&atb).map(|x| x[0]).filter(|c| c.is_finite())
        })
        .collect()
}

/// Corrects the rig of `trials` from [`span_intercepts`] (module docs) and measures their
/// motion again in `base_frame`. Trials without markers, link-angle rigs and too few stretch
/// samples leave everything as it was (`applied: false`, with the reason).
pub fn self_calibrate(trials: &[Trial], base_frame: BaseFrame) -> Result<Calibrated> {
    let unchanged = |why: &str, scale: Vec<f64>| Calibrated {
        trials: trials.to_vec(),
        calibration: RigCalibration {
            span_scale: scale,
            marker_s: Vec::new(),
            fit_rms_m: [f64::NAN; 2],
            applied: false,
            why_not: Some(why.to_string()),
        },
    };
    let Some(first) = trials.first() else {
        return Ok(unchanged("no trials", Vec::new()));
    };
    if first.rig.shape_model != ShapeModel::PiecewiseCircleFit {
        return Ok(unchanged(
            "the rig measures link angles, not arcs: there is no stretch to calibrate against",
            Vec::new(),
        ));
    }
    let Some(intercepts) = span_intercepts(trials)
        .into_iter()
        .collect::<Option<Vec<f64>>>()
    else {
        return Ok(unchanged(
            "too few stretch samples for an actuator",
            Vec::new(),
        ));
    };
    let scale: Vec<f64> = intercepts.iter().map(|c| 1.0 + c).collect();
    if scale.len() != first.rig.actuators.len() {
        return Ok(unchanged(
            "the stretch regression does not cover every actuator",
            scale,
        ));
    }
    if trials.iter().any(|t| t.markers.is_none()) {
        return Ok(unchanged(
            "a log holds states, not markers: its motion cannot be measured again",
            scale,
        ));
    }
    let Some(rig) = scaled_rig(&first.rig, &scale) else {
        return Ok(unchanged(
            "the corrected marker positions would leave the body",
            scale,
        ));
    };
    let samples: Vec<(&MarkerTrajectories, Vec<usize>)> = {
        let total: usize = trials.iter().map(|t| t.motion.n_usable()).sum();
        let stride = (total / 600).max(1);
        trials
            .iter()
            .map(|t| {
                let m = &t.motion;
                let ks = (0..m.len())
                    .filter(|&k| m.usable(k))
                    .step_by(stride)
                    .collect();
                (t.markers.as_ref().expect("checked above"), ks)
            })
            .collect()
    };
    let before = sample_rms(&rig, &samples, base_frame)?;
    let rig = refine_positions(&rig, &samples, base_frame)?;
    let after = sample_rms(&rig, &samples, base_frame)?;
    let settings = MotionSettings {
        base_frame,
        ..Default::default()
    };
    let mut out = Vec::with_capacity(trials.len());
    for t in trials {
        let markers = t.markers.as_ref().expect("checked above");
        let mut motion = extract_motion(markers, &rig, &settings)?;
        // the flags of cleaning and identity repair carry over (frames are the same)
        motion.add_quality_flags(&t.motion.quality)?;
        out.push(Trial {
            path: t.path.clone(),
            rig: rig.clone(),
            markers: t.markers.clone(),
            clean_report: t.clean_report.clone(),
            motion,
        });
    }
    Ok(Calibrated {
        trials: out,
        calibration: RigCalibration {
            span_scale: scale,
            marker_s: rig.actuators.iter().map(|a| a.marker_s.clone()).collect(),
            fit_rms_m: [before, after],
            applied: true,
            why_not: None,
        },
    })
}

/// RMS over the sample frames of the markers' distance to the rebuilt backbone, metres.
fn sample_rms(
    rig: &Rig,
    samples: &[(&MarkerTrajectories, Vec<usize>)],
    base_frame: BaseFrame,
) -> Result<f64> {
    use rayon::prelude::*;
    let (mut sum, mut n) = (0.0, 0usize);
    for (markers, ks) in samples {
        let ex = ShapeExtractor::new(rig, markers, base_frame)?;
        let (s, c) = ks
            .par_iter()
            .map(|&k| {
                let f = ex.frame(markers, k);
                if f.valid && f.fit_rms_m.is_finite() {
                    (f.fit_rms_m * f.fit_rms_m, 1usize)
                } else {
                    (0.0, 0)
                }
            })
            .reduce(|| (0.0, 0), |a, b| (a.0 + b.0, a.1 + b.1));
        sum += s;
        n += c;
    }
    Ok(if n == 0 {
        f64::NAN
    } else {
        (sum / n as f64).sqrt()
    })
}

/// The rig with the shifts δᵢ and interior offsets εᵢⱼ that minimise [`sample_rms`] (module
/// docs); the mean marker position is kept.
fn refine_positions(
    rig: &Rig,
    samples: &[(&MarkerTrajectories, Vec<usize>)],
    base_frame: BaseFrame,
) -> Result<Rig> {
    // Parameters: one shift per actuator, one offset per interior marker.
    let mut params: Vec<(usize, Option<usize>)> = Vec::new();
    for (i, a) in rig.actuators.iter().enumerate() {
        params.push((i, None));
        for j in 1..a.marker_s.len().saturating_sub(1) {
            params.push((i, Some(j)));
        }
    }
    let n_markers: usize = rig.actuators.iter().map(|a| a.marker_s.len()).sum();
    let apply = |x: &[f64]| -> Option<Rig> {
        let mut r = rig.clone();
        for (&(i, j), &v) in params.iter().zip(x) {
            match j {
                None => r.actuators[i].marker_s.iter_mut().for_each(|s| *s += v),
                Some(j) => r.actuators[i].marker_s[j] += v,
            }
        }
        // hold the mean marker position
        let mean: f64 = r
            .actuators
            .iter()
            .flat_map(|a| a.marker_s.iter())
            .zip(rig.actuators.iter().flat_map(|a| a.marker_s.iter()))
            .map(|(a, b)| a - b)
            .sum::<f64>()
            / n_markers as f64;
        for a in r.actuators.iter_mut() {
            a.marker_s.iter_mut().for_each(|s| *s -= mean);
        }
        r.validate("self-calibrated rig").ok().map(|_| r)
    };
    let cost = |x: &[f64]| -> Result<f64> {
        match apply(x) {
            Some(r) => sample_rms(&r, samples, base_frame),
            None => Ok(f64::INFINITY),
        }
    };
    let half = 5e-3 / rig.body_length_m;
    let mut x = vec![0.0; params.len()];
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    for _sweep in 0..3 {
        for p in 0..x.len() {
            let (mut a, mut b) = (-half, half);
            let at = |x: &mut Vec<f64>, v: f64| -> Result<f64> {
                x[p] = v;
                cost(x)
            };
            let mut c = b - phi * (b - a);
            let mut d = a + phi * (b - a);
            let mut fc = at(&mut x, c)?;
            let mut fd = at(&mut x, d)?;
            for _ in 0..24 {
                if fc < fd {
                    b = d;
                    d = c;
                    fd = fc;
                    c = b - phi * (b - a);
                    fc = at(&mut x, c)?;
                } else {
                    a = c;
                    c = d;
                    fc = fd;
                    d = a + phi * (b - a);
                    fd = at(&mut x, d)?;
                }
            }
            x[p] = 0.5 * (a + b);
        }
    }
    Ok(apply(&x).unwrap_or_else(|| rig.clone()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn scaling_keeps_the_centre_and_refuses_markers_off_the_body() {
        let rig = Rig::piecewise_default(2, 0.22);
        let scaled = scaled_rig(&rig, &[1.02, 0.98]).expect("scaled");
        for (a, b) in rig.actuators.iter().zip(&scaled.actuators) {
            let (f0, l0) = (a.marker_s[0], *a.marker_s.last().expect("markers"));
            let (f1, l1) = (b.marker_s[0], *b.marker_s.last().expect("markers"));
            assert!(((f0 + l0) - (f1 + l1)).abs() < 1e-15);
            let k = (l1 - f1) / (l0 - f0);
            assert!((k - 1.02).abs() < 1e-12 || (k - 0.98).abs() < 1e-12, "{k}");
        }
        assert!(scaled_rig(&rig, &[1.5, 1.0]).is_none());
        assert!(scaled_rig(&rig, &[f64::NAN, 1.0]).is_none());
    }

    /// Mean |α_measured − α_true| over the usable frames (truth joined by frame number).
    fn shape_error(trial: &Trial, truth: &[crate::state::SwimmerState]) -> f64 {
        let m = &trial.motion;
        let (mut sum, mut n) = (0.0, 0.0);
        for k in 0..m.len() {
            if !m.usable(k) {
                continue;
            }
            let t = &truth[m.frame_numbers[k] as usize];
            for (a, b) in m.alpha_at(k).iter().zip(&t.shape) {
                sum += (a - b).abs();
                n += 1.0;
            }
        }
        sum / n
    }

    #[test]
    fn a_miscalibrated_rig_is_recovered_from_the_stretch_and_the_shapes_come_right() {
        use crate::synth::{SynthSettings, synthesize};
        use crate::trial::{TrialOptions, trial_from_markers};
        use geoswim_core::{Elongation, Gait, System, SystemSpec};
        // An extensible robot (b = 0.03) whose outer markers sit up to 2 mm off the rig file.
        let mut spec = SystemSpec::preset("piecewise").expect("preset");
        spec.elongation = Elongation::Quadratic { b: 0.03 };
        let system = System::new(spec.clone()).expect("system");
        let rig = Rig::piecewise_default(2, 0.22);
        let mut s = SynthSettings::new(rig.clone());
        s.period_s = 2.0;
        s.periods = 3.0;
        s.noise_m = 1e-4;
        s.marker_s_error_m = vec![-2e-3, 0.0, 1.5e-3, 1e-3, 0.0, 2e-3];
        let out = synthesize(&system, &Gait::circle([0.0, 0.0], 3.0), &s).expect("synth");
        let trial = trial_from_markers(
            std::path::Path::new("miscalibrated.mcap"),
            &out.markers,
            &rig,
            &TrialOptions::default(),
        )
        .expect("trial");
        let before = shape_error(&trial, &out.truth);
        let trials = [trial];
        let cal = self_calibrate(&trials, BaseFrame::Center).expect("calibrate");
        assert!(cal.calibration.applied, "{:?}", cal.calibration);
        // The true span scales: (Δs L + e_last − e_first) / (Δs L), Δs = 0.4 of 0.22 m.
        let span = 0.4 * 0.22;
        let expect = [(span + 3.5e-3) / span, (span + 1e-3) / span];
        for (k, e) in cal.calibration.span_scale.iter().zip(expect) {
            assert!((k - e).abs() < 5e-4, "{k} vs {e}");
        }
        let after = shape_error(&cal.trials[0], &out.truth);
        assert!(after < 0.3 * before, "mean |Δα| {before} → {after}");
        // The interior marker and the relative placement: the true positions relative to the
        // mean marker position (which the calibration holds; the errors' mean is 2.5/6 mm).
        let mean_err = s.marker_s_error_m.iter().sum::<f64>() / 6.0;
        let nominal: Vec<f64> = rig
            .actuators
            .iter()
            .flat_map(|a| a.marker_s.iter().copied())
            .collect();
        let found: Vec<f64> = cal.calibration.marker_s.iter().flatten().copied().collect();
        for ((n, f), e) in nominal.iter().zip(&found).zip(&s.marker_s_error_m) {
            let want = n + (e - mean_err) / 0.22;
            assert!((f - want).abs() * 0.22 < 3e-4, "{found:?}: {f} vs {want}");
        }
        let [rms0, rms1] = cal.calibration.fit_rms_m;
        // The fit is as close as with the true marker positions (the noise and the extraction
        // set that floor), and much closer than with the rig file's.
        let mut true_rig = rig.clone();
        for (a, e) in true_rig
            .actuators
            .iter_mut()
            .flat_map(|a| a.marker_s.iter_mut())
            .zip(&s.marker_s_error_m)
        {
            *a += e / 0.22;
        }
        let m = cal.trials[0].markers.as_ref().expect("markers");
        let ks: Vec<usize> = (0..m.n_frames()).collect();
        let rms_true = sample_rms(&true_rig, &[(m, ks)], BaseFrame::Center).expect("rms");
        assert!(
            rms1 < 0.6 * rms0 && rms1 < 1.05 * rms_true,
            "{rms0} → {rms1} (true positions: {rms_true})"
        );
        // The slope of the stretch law is then unbiased (the truth is 0.03).
        let again = super::super::direct::stretch_evidence(&cal.trials, 1).expect("stretch");
        assert!(
            (again.quadratic.b - 0.03).abs() < 1.5e-3,
            "{:?}",
            again.quadratic
        );
    }
}
