//! Direct kinematic evidence of elongation: the stretch the markers show, against curvature.
//!
//! Per usable frame k and actuator i the shape extraction measures the stretch λ_ki (fitted arc
//! between the outermost markers over their reference span) and the curvature κ_ki = α_ki. The
//! elongation laws of the library predict λ − 1 = b f(κ) with f(κ) = κ² (quadratic) or |κ|
//! (absolute). A rig calibration error (a marker 2 mm off its `marker_s`) shifts every λ of an
//! actuator by a constant, so each actuator gets its own intercept:
//!
//!   λ_ki − 1 = c_i + b f(κ_ki) + ε_ki,     b̂ = Σ f̃ ỹ / Σ f̃²
//!
//! (f̃, ỹ centred per actuator). The samples are serially correlated (a curvature excursion lasts
//! many frames), so the standard error comes from a block bootstrap over contiguous one-second
//! blocks of frames, not from the frame count; it is widened to the leave-one-group-out
//! jackknife over (log, actuator) groups where that is larger (a bias that differs between
//! gaits or actuators). The kind is the law with the smaller residual.

use rand::RngExt;
use rand::SeedableRng;
use rand::rngs::StdRng;
use serde::Serialize;

use crate::rig::ShapeModel;
use crate::trial::Trial;

/// The direct estimate of one elongation law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StretchLaw {
    /// The slope b.
    pub b: f64,
    /// Its standard error (block bootstrap).
    pub stderr: f64,
    /// Fraction of the stretch variance (about the per-actuator means) the law explains.
    pub r2: f64,
    /// Residual RMS of λ, dimensionless.
    pub residual_rms: f64,
}

/// Direct evidence of elongation from the measured stretch.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StretchEvidence {
    /// Frame–actuator samples used.
    pub samples: usize,
    /// Contiguous blocks the bootstrap resampled.
    pub blocks: usize,
    /// λ − 1 = c_i + b κ².
    pub quadratic: StretchLaw,
    /// λ − 1 = c_i + b |κ|.
    pub absolute: StretchLaw,
    /// The per-actuator intercepts c_i of the better law (calibration offsets).
    pub intercepts: Vec<f64>,
    /// "quadratic" or "absolute": the law with the smaller residual.
    pub kind: &'static str,
}

impl StretchEvidence {
    /// The better law.
    pub fn best(&self) -> &StretchLaw {
        if self.kind == "quadratic" {
            &self.quadratic
        } else {
            &self.absolute
        }
    }
}

struct Sample {
    block: usize,
    group: usize,
    actuator: usize,
    kappa: f64,
    y: f64,
}

/// The direct estimate over all trials, or None when the rig does not measure stretch
/// (link-angle rigs) or fewer than 50 samples exist.
pub fn stretch_evidence(trials: &[Trial], seed: u64) -> Option<StretchEvidence> {
    let mut samples = Vec::new();
    let mut block_base = 0usize;
    let mut n_act = 0usize;
    for (ti, t) in trials.iter().enumerate() {
        if t.rig.shape_model != ShapeModel::PiecewiseCircleFit {
            return None;
        }
        let m = &t.motion;
        let times = m.times_s();
        n_act = n_act.max(m.n_actuators.min(m.n_shape));
        let mut max_block = 0;
        for k in 0..m.len() {
            if !m.usable(k) {
                continue;
            }
            let block = block_base + times[k].max(0.0) as usize;
            max_block = max_block.max(block);
            for i in 0..m.n_actuators.min(m.n_shape) {
                let (kappa, lam) = (m.alpha_at(k)[i], m.stretch[k * m.n_actuators + i]);
                if kappa.is_finite() && lam.is_finite() {
                    samples.push(Sample {
                        block,
                        group: ti * 16 + i.min(15),
                        actuator: i,
                        kappa,
                        y: lam - 1.0,
                    });
                }
            }
        }
        block_base = max_block + 1;
    }
    if samples.len() < 50 || n_act == 0 {
        return None;
    }
    let n_blocks = block_base;
    let fit = |f: &dyn Fn(f64) -> f64| -> (StretchLaw, Vec<f64>) {
        // Per-actuator means of f and y.
        let mut mf = vec![0.0; n_act];
        let mut my = vec![0.0; n_act];
        let mut cnt = vec![0.0f64; n_act];
        for s in &samples {
            mf[s.actuator] += f(s.kappa);
            my[s.actuator] += s.y;
            cnt[s.actuator] += 1.0;
        }
        for i in 0..n_act {
            mf[i] /= cnt[i].max(1.0);
            my[i] /= cnt[i].max(1.0);
        }
        // Per-block sums of f̃², f̃ỹ.
        let mut sxx = vec![0.0; n_blocks];
        let mut sxy = vec![0.0; n_blocks];
        let n_groups = trials.len() * 16;
        let mut gxx = vec![0.0; n_groups];
        let mut gxy = vec![0.0; n_groups];
        let mut syy = 0.0;
        for s in &samples {
            let x = f(s.kappa) - mf[s.actuator];
            let y = s.y - my[s.actuator];
            sxx[s.block] += x * x;
            sxy[s.block] += x * y;
            gxx[s.group] += x * x;
            gxy[s.group] += x * y;
            syy += y * y;
        }
        let (tx, txy): (f64, f64) = (sxx.iter().sum(), sxy.iter().sum());
        let b = if tx > 0.0 { txy / tx } else { 0.0 };
        let rss = (syy - b * txy).max(0.0);
        let used: Vec<usize> = (0..n_blocks).filter(|&j| sxx[j] > 0.0).collect();
        let mut rng = StdRng::seed_from_u64(seed);
        let reps = 300;
        let mut bs = Vec::with_capacity(reps);
        for _ in 0..reps {
            let (mut a, mut c) = (0.0, 0.0);
            for _ in 0..used.len() {
                let j = used[rng.random_range(0..used.len())];
                a += sxx[j];
                c += sxy[j];
            }
            if a > 0.0 {
                bs.push(c / a);
            }
        }
        let mean = bs.iter().sum::<f64>() / bs.len().max(1) as f64;
        let var = bs.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (bs.len().max(2) - 1) as f64;
        // Jackknife over (log, actuator) groups: what differs between logs and actuators
        // (gait- or marker-dependent extraction bias) widens the interval too.
        let groups: Vec<usize> = (0..n_groups).filter(|&g| gxx[g] > 0.0).collect();
        let jack = if groups.len() >= 2 {
            let loo: Vec<f64> = groups
                .iter()
                .map(|&g| (txy - gxy[g]) / (tx - gxx[g]).max(1e-300))
                .collect();
            let gl = loo.len() as f64;
            let mean = loo.iter().sum::<f64>() / gl;
            ((gl - 1.0) / gl * loo.iter().map(|v| (v - mean).powi(2)).sum::<f64>()).sqrt()
        } else {
            0.0
        };
        let intercepts: Vec<f64> = (0..n_act).map(|i| my[i] - b * mf[i]).collect();
        (
            StretchLaw {
                b,
                stderr: var.sqrt().max(jack),
                r2: if syy > 0.0 { 1.0 - rss / syy } else { 0.0 },
                residual_rms: (rss / samples.len() as f64).sqrt(),
            },
            intercepts,
        )
    };
    let (quadratic, iq) = fit(&|k| k * k);
    let (absolute, ia) = fit(&|k: f64| k.abs());
    let quad_better = quadratic.residual_rms <= absolute.residual_rms;
    Some(StretchEvidence {
        samples: samples.len(),
        blocks: n_blocks,
        quadratic,
        absolute,
        intercepts: if quad_better { iq } else { ia },
        kind: if quad_better { "quadratic" } else { "absolute" },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::Rig;
    use crate::synth::{SynthSettings, synthesize};
    use crate::trial::{TrialOptions, trial_from_markers};
    use geoswim_core::{Elongation, Gait, System, SystemSpec};

    fn trial(b: f64, seed: u64) -> Trial {
        let mut spec = SystemSpec::preset("piecewise").expect("preset");
        spec.elongation = Elongation::Quadratic { b };
        let system = System::new(spec).expect("system");
        let mut s = SynthSettings::new(Rig::piecewise_default(2, 0.22));
        s.noise_m = 3e-4;
        // a 4 s gait (at 1 Hz the smoother's ±50 ms window shaves κ's peaks: b ~0.5 % low)
        s.period_s = 4.0;
        s.periods = 4.0;
        s.seed = seed;
        let out = synthesize(&system, &Gait::circle([0.5, -0.5], 2.5), &s).expect("synth");
        trial_from_markers(
            std::path::Path::new("circle.mcap"),
            &out.markers,
            &s.rig,
            &TrialOptions::default(),
        )
        .expect("trial")
    }

    #[test]
    fn the_markers_stretch_gives_b_and_the_law_and_nothing_on_an_inextensible_robot() {
        let e = stretch_evidence(&[trial(0.04, 5)], 1).expect("evidence");
        assert_eq!(e.kind, "quadratic");
        let q = e.quadratic;
        assert!((q.b - 0.04).abs() < 0.01 * 0.04, "{q:?}");
        assert!(
            q.stderr > 0.0 && (q.b - 0.04).abs() < 4.0 * q.stderr,
            "{q:?}"
        );
        let none = stretch_evidence(&[trial(0.0, 6)], 1).expect("evidence");
        let q = none.quadratic;
        assert!(
            q.b.abs() < 1e-3 && q.b.abs() < 4.0 * q.stderr.max(1e-6),
            "{q:?}"
        );
    }
}
