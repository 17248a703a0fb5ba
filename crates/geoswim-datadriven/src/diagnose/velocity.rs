//! The velocity domain of the diagnosis (steps 1 and 5): the frames of each log that enter it,
//! the folds (leave one log out, or the two halves of a single log), body-velocity predictions
//! ξ̂ = −A(α; θ) α̇ of a model along the measured shape path, their RMSE pooled over the folds,
//! the gap ratio against the noise floor, and the displacement per cycle and path integrated
//! from ξ by exp steps (how far the gap shrinks).

use geoswim_core::{SystemSpec, se2};
use rayon::prelude::*;

use super::DiagnoseSettings;
use super::effects::{Augmented, Effect};
use super::floor::NoiseFloor;
use super::report::Trajectory;
use crate::error::{Error, Result};
use crate::trial::Trial;

/// The frames of one trial that enter the diagnosis.
#[derive(Debug, Clone)]
pub(super) struct Frames {
    pub(super) name: String,
    pub(super) t: Vec<f64>,
    /// The shape of each frame (m values).
    pub(super) alpha: Vec<Vec<f64>>,
    /// Its rate per second (m values).
    pub(super) alpha_dot: Vec<Vec<f64>>,
    pub(super) xi: Vec<[f64; 3]>,
    pub(super) phase: Vec<f64>,
    pub(super) cycles: f64,
}

impl Frames {
    pub(super) fn len(&self) -> usize {
        self.t.len()
    }
}

pub(super) fn frames_of(trial: &Trial, max_frames: usize) -> Frames {
    let m = &trial.motion;
    let usable: Vec<usize> = (0..m.len()).filter(|&k| m.usable(k)).collect();
    let stride = usable.len().div_ceil(max_frames.max(1)).max(1);
    let times = m.times_s();
    let mut f = Frames {
        name: trial.path.display().to_string(),
        t: Vec::new(),
        alpha: Vec::new(),
        alpha_dot: Vec::new(),
        xi: Vec::new(),
        phase: Vec::new(),
        cycles: 0.0,
    };
    for &k in usable.iter().step_by(stride) {
        let a = m.alpha_at(k);
        let d = m.alpha_dot_at(k);
        f.t.push(times[k]);
        f.alpha.push(a.to_vec());
        f.alpha_dot.push(d.to_vec());
        f.xi.push(m.body_velocity_model(k));
    }
    // Gait phase: the angle of (α₁, α₂) about the centroid of the path, as a fraction of a
    // turn (in m > 2 shape variables the projection on the first coordinate plane; in one,
    // the angle of (α − ᾱ, α̇ / (2π · cycles per second)) in the phase plane).
    let n = f.len().max(1) as f64;
    let c = f.alpha.iter().fold([0.0, 0.0], |s, a| {
        [s[0] + a[0] / n, s[1] + a.get(1).copied().unwrap_or(0.0) / n]
    });
    let rate_scale = one_d_rate_scale(&f);
    let mut unwrapped = 0.0;
    let mut prev: Option<f64> = None;
    for (a, d) in f.alpha.iter().zip(&f.alpha_dot) {
        let second = match a.get(1) {
            Some(&a1) => a1 - c[1],
            None => -d[0] * rate_scale,
        };
        let ang = second.atan2(a[0] - c[0]);
        if let Some(p) = prev {
            let mut d = ang - p;
            d -= std::f64::consts::TAU
                * ((d + std::f64::consts::PI) / std::f64::consts::TAU).floor();
            unwrapped += d;
        }
        prev = Some(ang);
        f.phase
            .push(ang.rem_euclid(std::f64::consts::TAU) / std::f64::consts::TAU);
    }
    f.cycles = (unwrapped / std::f64::consts::TAU).abs().max(1.0);
    f
}

/// For one shape variable: the factor that turns α̇ into a length comparable with α − ᾱ,
/// RMS(α − ᾱ) / RMS(α̇) (= 1/ω for a sinusoid of angular frequency ω); 0 otherwise.
fn one_d_rate_scale(f: &Frames) -> f64 {
    if f.alpha.first().is_none_or(|a| a.len() != 1) {
        return 0.0;
    }
    let n = f.len().max(1) as f64;
    let mean = f.alpha.iter().map(|a| a[0]).sum::<f64>() / n;
    let var_a = f.alpha.iter().map(|a| (a[0] - mean).powi(2)).sum::<f64>() / n;
    let var_d = f.alpha_dot.iter().map(|d| d[0].powi(2)).sum::<f64>() / n;
    if var_d > 0.0 {
        (var_a / var_d).sqrt()
    } else {
        0.0
    }
}

/// A model: effects and parameters on the nominal spec.
#[derive(Debug, Clone, PartialEq)]
pub(super) struct ModelChoice {
    pub(super) effects: Vec<Effect>,
    pub(super) params: Vec<f64>,
}

pub(super) fn predict(
    nominal: &SystemSpec,
    model: &ModelChoice,
    frames: &Frames,
) -> Result<Vec<[f64; 3]>> {
    let aug = Augmented::new(nominal, &model.effects, &model.params)?;
    (0..frames.len())
        .into_par_iter()
        .map(|k| aug.predict(&frames.alpha[k], &frames.alpha_dot[k]))
        .collect()
}

/// Per-component RMSE of a prediction (model units).
pub(super) fn rmse(frames: &Frames, pred: &[[f64; 3]]) -> [f64; 3] {
    let n = frames.len().max(1) as f64;
    [0, 1, 2].map(|c| {
        (frames
            .xi
            .iter()
            .zip(pred)
            .map(|(x, p)| (x[c] - p[c]).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    })
}

pub(super) fn combined(r: &[f64; 3]) -> f64 {
    ((r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) / 3.0).sqrt()
}

/// Net displacement over the frames from ξ, integrated by exp steps, divided by the cycles.
pub(super) fn displacement_per_cycle(frames: &Frames, xi: &[[f64; 3]]) -> [f64; 3] {
    let mut g = nalgebra::Isometry2::identity();
    for k in 1..frames.len() {
        let dt = frames.t[k] - frames.t[k - 1];
        let v = xi[k - 1];
        let w = [
            0.5 * (v[0] + xi[k][0]),
            0.5 * (v[1] + xi[k][1]),
            0.5 * (v[2] + xi[k][2]),
        ];
        g *= se2::exp(&nalgebra::Vector3::new(w[0] * dt, w[1] * dt, w[2] * dt));
    }
    let c = se2::coordinates(&g);
    [
        c.x / frames.cycles,
        c.y / frames.cycles,
        c.z / frames.cycles,
    ]
}

/// Σ of the per-fold χ².
pub(super) fn chi0_cv_total(per: &[f64]) -> f64 {
    per.iter().sum()
}

/// The folds: leave one trial out, or the two halves of a single trial.
pub(super) fn folds(frames: &[Frames]) -> Vec<Frames> {
    if frames.len() >= 2 {
        return frames.to_vec();
    }
    let f = &frames[0];
    let h = f.len() / 2;
    let part = |lo: usize, hi: usize, tag: &str| Frames {
        name: format!("{} ({tag})", f.name),
        t: f.t[lo..hi].to_vec(),
        alpha: f.alpha[lo..hi].to_vec(),
        alpha_dot: f.alpha_dot[lo..hi].to_vec(),
        xi: f.xi[lo..hi].to_vec(),
        phase: f.phase[lo..hi].to_vec(),
        cycles: (f.cycles * (hi - lo) as f64 / f.len() as f64).max(1.0),
    };
    vec![part(0, h, "first half"), part(h, f.len(), "second half")]
}

/// The nominal model's prediction on each of `frames`.
pub(super) fn nominal_predictions(
    nominal: &SystemSpec,
    frames: &[Frames],
) -> Result<Vec<Vec<[f64; 3]>>> {
    frames
        .iter()
        .map(|f| {
            predict(
                nominal,
                &ModelChoice {
                    effects: vec![],
                    params: vec![],
                },
                f,
            )
        })
        .collect()
}

/// The velocity-domain evidence of every fold: the frames, the nominal model's predictions and
/// their pooled RMSE, and the noise floor it is measured against.
pub(super) struct VelocityDomain {
    /// The frames of each log.
    pub(super) frames: Vec<Frames>,
    /// The folds (the logs, or the two halves of a single log).
    pub(super) folds: Vec<Frames>,
    /// The nominal model's prediction on each fold.
    pub(super) pred0: Vec<Vec<[f64; 3]>>,
    /// Its pooled RMSE per component (RMSE₀).
    pub(super) cv0: [f64; 3],
    /// The frame-weighted RMS noise floor per component.
    pub(super) floor_mean: [f64; 3],
    /// Usable frames in all.
    pub(super) total: usize,
}

impl VelocityDomain {
    /// The frames of `trials` (thinned to `max_frames_per_trial`), the folds and the nominal
    /// predictions. Err when the logs are too short for cross-validation (fewer than 100
    /// frames in all, or fewer than 50 in every log).
    pub(super) fn new(
        nominal: &SystemSpec,
        trials: &[Trial],
        floors: &[NoiseFloor],
        settings: &DiagnoseSettings,
    ) -> Result<Self> {
        let frames: Vec<Frames> = trials
            .iter()
            .map(|t| frames_of(t, settings.max_frames_per_trial))
            .collect();
        let total: usize = frames.iter().map(Frames::len).sum();
        if total < 100 || frames.iter().all(|f| f.len() < 50) {
            return Err(Error::data(
                "logs",
                format!(
                    "{total} usable frames in all: too short for cross-validation (need at least 100, and 50 in one log)"
                ),
            ));
        }
        let folds = folds(&frames);
        let pred0 = nominal_predictions(nominal, &folds)?;
        let n: f64 = frames.iter().map(|f| f.len() as f64).sum();
        let floor_mean = [0, 1, 2].map(|c| {
            (frames
                .iter()
                .zip(floors)
                .map(|(f, fl)| fl.xi[c].powi(2) * f.len() as f64)
                .sum::<f64>()
                / n)
                .sqrt()
        });
        let mut domain = VelocityDomain {
            frames,
            folds,
            pred0,
            cv0: [0.0; 3],
            floor_mean,
            total,
        };
        domain.cv0 = domain.pooled(&domain.pred0);
        Ok(domain)
    }

    /// RMSE per component of predictions on every fold, pooled by frames:
    /// √(Σ_f n_f RMSE_f² / Σ_f n_f).
    pub(super) fn pooled(&self, preds: &[Vec<[f64; 3]>]) -> [f64; 3] {
        let mut se = [0.0; 3];
        let mut n = 0.0;
        for (f, p) in self.folds.iter().zip(preds) {
            let r = rmse(f, p);
            for c in 0..3 {
                se[c] += r[c] * r[c] * f.len() as f64;
            }
            n += f.len() as f64;
        }
        [0, 1, 2].map(|c| (se[c] / n).sqrt())
    }

    /// The gap ratio of an RMSE: √(mean over components of (RMSE_c / floor_c)²).
    pub(super) fn ratio(&self, r: &[f64; 3]) -> f64 {
        ((0..3)
            .map(|c| (r[c] / self.floor_mean[c]).powi(2))
            .sum::<f64>()
            / 3.0)
            .sqrt()
    }

    /// The component whose nominal RMSE is largest against its floor.
    pub(super) fn worst_component(&self) -> usize {
        (0..3)
            .max_by(|&a, &b| {
                (self.cv0[a] / self.floor_mean[a]).total_cmp(&(self.cv0[b] / self.floor_mean[b]))
            })
            .unwrap_or(0)
    }

    /// Displacement per cycle of each fold under predictions `preds`.
    pub(super) fn displacements(&self, preds: &[Vec<[f64; 3]>]) -> Vec<[f64; 3]> {
        self.folds
            .iter()
            .zip(preds)
            .map(|(f, p)| displacement_per_cycle(f, p))
            .collect()
    }

    /// Displacement per cycle of each fold from the measured body velocity.
    pub(super) fn measured_displacements(&self) -> Vec<[f64; 3]> {
        self.folds
            .iter()
            .map(|f| displacement_per_cycle(f, &f.xi))
            .collect()
    }

    /// The paths of each fold integrated from the measured, nominal and `after` velocities.
    pub(super) fn trajectories(&self, after: &[Vec<[f64; 3]>]) -> Vec<Trajectory> {
        self.folds
            .iter()
            .enumerate()
            .map(|(i, f)| Trajectory {
                name: f.name.clone(),
                measured: path_of(f, &f.xi),
                nominal: path_of(f, &self.pred0[i]),
                after: path_of(f, &after[i]),
            })
            .collect()
    }
}

/// RMS over folds of the difference of displacements per cycle: √(mean_f (d_f − m_f)²) per
/// component.
pub(super) fn displacement_error(d: &[[f64; 3]], measured: &[[f64; 3]]) -> [f64; 3] {
    let n = d.len().max(1) as f64;
    [0, 1, 2].map(|c| {
        (d.iter()
            .zip(measured)
            .map(|(a, b)| (a[c] - b[c]).powi(2))
            .sum::<f64>()
            / n)
            .sqrt()
    })
}

/// The planar path (x, y) of a fold integrated from ξ by exp steps of the trapezoidal twist.
fn path_of(f: &Frames, xi: &[[f64; 3]]) -> Vec<[f64; 2]> {
    let mut g = nalgebra::Isometry2::identity();
    let mut out = vec![[0.0, 0.0]];
    for k in 1..f.len() {
        let dt = f.t[k] - f.t[k - 1];
        let w = [0, 1, 2].map(|c| 0.5 * (xi[k - 1][c] + xi[k][c]) * dt);
        g *= se2::exp(&nalgebra::Vector3::new(w[0], w[1], w[2]));
        out.push([g.translation.x, g.translation.y]);
    }
    out
}
