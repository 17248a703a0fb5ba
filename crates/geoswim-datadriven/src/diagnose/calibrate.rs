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

use serde::Serialize;

use geoswim_core::BaseFrame;

use crate::error::Result;
use crate::motion::{MotionSettings, extract_motion};
use crate::rig::{Rig, ShapeModel};
use crate::trial::Trial;

/// What the self-calibration found and did.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RigCalibration {
    /// 1 + cᵢ per actuator: the true marker span over the rig file's.
    pub span_scale: Vec<f64>,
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
            applied: true,
            why_not: None,
        },
    })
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
        // The slope of the stretch law is then unbiased (the truth is 0.03).
        let again = super::super::direct::stretch_evidence(&cal.trials, 1).expect("stretch");
        assert!(
            (again.quadratic.b - 0.03).abs() < 1.5e-3,
            "{:?}",
            again.quadratic
        );
    }
}
