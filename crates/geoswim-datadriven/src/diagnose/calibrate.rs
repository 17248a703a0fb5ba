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
//! by Levenberg–Marquardt on the per-frame residuals rmsₖ (central differences, ±5 mm at most),
//! over about 3000 frames. Where an actuator's curvature begins and ends belongs to the robot,
//! not to its markers: the corrected rig writes the rig file's extents out (`extent`), so a
//! shift of the markers cannot move a boundary. (Before the extents were pinned, a common
//! shift of every marker moved the boundaries with it — an exact gauge of this fit for a body
//! of one curvature — and what the fit could not see of it was left in the data as a small
//! head drag: c = 0.0055 on a null robot with ±2 mm errors.) Tested against synth's true
//! marker positions (to 0.05 mm).

use serde::Serialize;

use geoswim_core::BaseFrame;

use crate::error::Result;
use crate::markers::MarkerTrajectories;
use crate::motion::{MotionSettings, extract_motion};
use crate::rig::{Rig, ShapeModel};
use crate::shape::ShapeExtractor;
use crate::trial::Trial;

/// Frames sampled (evenly over all logs) for the placement of the markers.
const SAMPLE_FRAMES: usize = 3000;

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
    let mut out = pinned_extents(rig);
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

/// The rig with every actuator's extent written out (the rig file's, or the midpoint rule's):
/// where a curvature begins and ends is the robot's, so moving markers must not move it.
pub fn pinned_extents(rig: &Rig) -> Rig {
    let mut out = rig.clone();
    for (a, (lo, hi)) in out.actuators.iter_mut().zip(rig.actuator_extents()) {
        a.extent = Some([lo, hi]);
    }
    out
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
        let stride = (total / SAMPLE_FRAMES).max(1);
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
    let r = sample_residuals(rig, samples, base_frame)?;
    let (sum, n) = r
        .iter()
        .filter(|v| v.is_finite())
        .fold((0.0, 0usize), |(s, n), v| (s + v * v, n + 1));
    Ok(if n == 0 {
        f64::NAN
    } else {
        (sum / n as f64).sqrt()
    })
}

/// Per sample frame, the RMS distance of its markers to the rebuilt backbone, metres (NaN
/// where the frame cannot be measured).
fn sample_residuals(
    rig: &Rig,
    samples: &[(&MarkerTrajectories, Vec<usize>)],
    base_frame: BaseFrame,
) -> Result<Vec<f64>> {
    use rayon::prelude::*;
    let mut out = Vec::new();
    for (markers, ks) in samples {
        let ex = ShapeExtractor::new(rig, markers, base_frame)?;
        let r: Vec<f64> = ks
            .par_iter()
            .map(|&k| {
                let f = ex.frame(markers, k);
                if f.valid { f.fit_rms_m } else { f64::NAN }
            })
            .collect();
        out.extend(r);
    }
    Ok(out)
}

/// The rig with the shifts δᵢ and interior offsets εᵢⱼ that minimise [`sample_rms`] (module
/// docs), by Levenberg–Marquardt on the per-frame fit residuals (central-difference Jacobian;
/// the actuators' extents are pinned, so a common shift is a real parameter, not a gauge).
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
    let apply = |x: &[f64]| -> Option<Rig> {
        let mut r = rig.clone();
        for (&(i, j), &v) in params.iter().zip(x) {
            match j {
                None => r.actuators[i].marker_s.iter_mut().for_each(|s| *s += v),
                Some(j) => r.actuators[i].marker_s[j] += v,
            }
        }
        r.validate("self-calibrated rig").ok().map(|_| r)
    };
    let base = sample_residuals(rig, samples, base_frame)?;
    let keep: Vec<usize> = (0..base.len()).filter(|&k| base[k].is_finite()).collect();
    if keep.len() < 4 * params.len() {
        return Ok(rig.clone());
    }
    let residuals = |x: &[f64]| -> Result<Option<nalgebra::DVector<f64>>> {
        let Some(r) = apply(x) else {
            return Ok(None);
        };
        let v = sample_residuals(&r, samples, base_frame)?;
        let out: Vec<f64> = keep.iter().map(|&k| v[k]).collect();
        Ok(out
            .iter()
            .all(|v| v.is_finite())
            .then(|| nalgebra::DVector::from_vec(out)))
    };
    let cost = |r: &nalgebra::DVector<f64>| r.norm_squared();
    let limit = 5e-3 / rig.body_length_m;
    let h = 2e-5 / rig.body_length_m;
    let p = params.len();
    let mut x = vec![0.0; p];
    let Some(mut r) = residuals(&x)? else {
        return Ok(rig.clone());
    };
    let mut mu = 1e-3;
    for _iter in 0..20 {
        let mut jac = nalgebra::DMatrix::<f64>::zeros(r.len(), p);
        for q in 0..p {
            let (mut xp, mut xm) = (x.clone(), x.clone());
            xp[q] += h;
            xm[q] -= h;
            let (Some(rp), Some(rm)) = (residuals(&xp)?, residuals(&xm)?) else {
                return Ok(apply(&x).unwrap_or_else(|| rig.clone()));
            };
            jac.set_column(q, &((rp - rm) / (2.0 * h)));
        }
        let jtj = jac.transpose() * &jac;
        let jtr = jac.transpose() * &r;
        let mut improved = false;
        for _ in 0..8 {
            let mut a = jtj.clone();
            for q in 0..p {
                a[(q, q)] += mu * jtj[(q, q)].max(1e-30);
            }
            let Some(step) = a.lu().solve(&(-&jtr)) else {
                mu *= 10.0;
                continue;
            };
            let trial: Vec<f64> = x
                .iter()
                .zip(step.iter())
                .map(|(a, d)| (a + d).clamp(-limit, limit))
                .collect();
            match residuals(&trial)? {
                Some(rt) if cost(&rt) < cost(&r) => {
                    let small = step.amax() < 1e-7 / rig.body_length_m;
                    x = trial;
                    r = rt;
                    mu = (mu * 0.3).max(1e-9);
                    improved = true;
                    if small {
                        return Ok(apply(&x).unwrap_or_else(|| rig.clone()));
                    }
                    break;
                }
                _ => mu *= 10.0,
            }
        }
        if !improved {
            break;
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
        // Every marker where it really is (the extents pinned, a common shift is measured too;
        // the errors' mean is 2.5/6 mm).
        let nominal: Vec<f64> = rig
            .actuators
            .iter()
            .flat_map(|a| a.marker_s.iter().copied())
            .collect();
        let found: Vec<f64> = cal.calibration.marker_s.iter().flatten().copied().collect();
        for ((n, f), e) in nominal.iter().zip(&found).zip(&s.marker_s_error_m) {
            let want = n + e / 0.22;
            assert!((f - want).abs() * 0.22 < 3e-4, "{found:?}: {f} vs {want}");
        }
        let [rms0, rms1] = cal.calibration.fit_rms_m;
        // The fit is as close as with the true marker positions (the noise and the extraction
        // set that floor), and much closer than with the rig file's.
        let mut true_rig = pinned_extents(&rig);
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

#[cfg(test)]
mod extents {
    use super::*;

    /// With the true marker positions and the actuators' extents pinned, the extraction is
    /// exact whatever the markers' placement: before the extents were pinned, markers off the
    /// rig file moved the kink (the boundary was the midpoint of the neighbouring markers) and
    /// the pose came out 0.2 mm and 4 mrad off, even for a common shift of 0.5 mm.
    #[test]
    fn markers_off_their_nominal_places_do_not_move_the_kink() {
        use crate::synth::{SynthSettings, synthesize};
        use crate::trial::{TrialOptions, trial_from_markers};
        use geoswim_core::{Gait, System, SystemSpec};
        let system = System::new(SystemSpec::preset("piecewise").expect("preset")).expect("system");
        let rig = Rig::piecewise_default(2, 0.22);
        let patterns = [
            vec![0.0; 6],
            vec![-0.57e-3, 1.09e-3, -1.26e-3, 0.4e-3, -1.94e-3, -0.29e-3],
            vec![0.5e-3; 6],
        ];
        for errs in patterns {
            let mut s = SynthSettings::new(rig.clone());
            s.period_s = 2.0;
            s.periods = 2.0;
            s.noise_m = 0.0;
            s.dropout_rate = 0.0;
            s.marker_s_error_m = errs.clone();
            let out = synthesize(&system, &Gait::circle([0.0, 0.0], 2.5), &s).expect("synth");
            let mut true_rig = pinned_extents(&rig);
            for (a, e) in true_rig
                .actuators
                .iter_mut()
                .flat_map(|a| a.marker_s.iter_mut())
                .zip(&errs)
            {
                *a += e / 0.22;
            }
            let trial = trial_from_markers(
                std::path::Path::new("offset-markers.mcap"),
                &out.markers,
                &true_rig,
                &TrialOptions::default(),
            )
            .expect("trial");
            let m = &trial.motion;
            let (mut pose_err, mut shape_err, mut n) = ([0.0f64; 3], 0.0f64, 0);
            for k in (0..m.len()).filter(|&k| m.usable(k)) {
                let t = &out.truth[m.frame_numbers[k] as usize];
                for c in 0..3 {
                    pose_err[c] = pose_err[c].max((m.pose[k][c] - t.pose[c]).abs());
                }
                for (a, b) in m.alpha_at(k).iter().zip(&t.shape) {
                    shape_err = shape_err.max((a - b).abs());
                }
                n += 1;
            }
            assert!(n > 400, "{n} usable frames");
            assert!(
                pose_err[0] < 1e-6 && pose_err[1] < 1e-6 && pose_err[2] < 1e-5 && shape_err < 1e-4,
                "{errs:?}: pose {pose_err:?}, shape {shape_err}"
            );
        }
    }
}
