//! The sim-to-real diagnosis (`geoswim diagnose`, INTERFACES.md §7).
//!
//! Given a nominal model and trials (measured α, α̇, ξ), it answers
//! **where** the gap lies, **which** library effect causes it, and **how far**
//! it shrinks. The design follows research note formats_and_diagnosis.md §D.3,
//! simplified as follows (and so documented):
//!
//! 0. **Noise floor** per trial ([`floor`]): marker σ from the smoother's
//!    residual, then a parametric bootstrap of the extraction → the RMS
//!    body-velocity error that noise alone makes, per component, and its
//!    autocorrelation time τ. Every residual is weighted by the floor, and
//!    every gap is reported as a ratio to it.
//! 1. **Fits**: each effect ([`effects`]) is fitted by bounded
//!    Levenberg–Marquardt ([`fit`]) on the floor-weighted residual
//!    e = (ξ_meas − ξ̂(θ)) / floor over all training frames, ξ̂ = −A(α; θ) α̇
//!    from the *measured* shape path. Elongation starts from its direct
//!    kinematic estimate (measured stretch λ − 1 regressed on κ² or |κ|).
//! 2. **Scores**: leave-one-trial-out cross-validated RMSE (a single trial is
//!    split into halves), and ΔBIC = n_eff ln(RSS_j / RSS₀) + p_j ln n_eff
//!    with n_eff = n / τ. An effect is a candidate when ΔBIC < −`bic_threshold`
//!    and its CV RMSE beats the nominal's.
//! 3. **Verdict**: no candidate → `none` if the gap ratio G = RMSE₀ / floor is
//!    below `none_ratio`, else `unknown`. Otherwise the candidate with the best
//!    CV RMSE; a second effect joins if the pair passes the same test against
//!    the single. If the chosen model explains less than `explained_min` of
//!    the excess over the floor, the verdict is `unknown` (a structured gap no
//!    library effect explains) and the partial explanation is still reported.
//! 4. **Where**: component ratios, the empirical connection against the
//!    nominal one on a grid (per-cell gap and identifiability), residual by
//!    gait phase (32 bins, harmonics 1f–3f).

pub mod effects;
pub mod fit;
pub mod floor;

use rayon::prelude::*;
use serde_json::{Value, json};

use geoswim_core::{SystemSpec, se2};

use crate::empirical::{EmpiricalSettings, Samples, Support, fit_empirical};
use crate::error::{Error, Result};
use crate::rig::ShapeModel;
use crate::trial::Trial;
use effects::{ALL_EFFECTS, Augmented, Effect};
use floor::NoiseFloor;

/// Settings of the diagnosis.
#[derive(Debug, Clone, PartialEq)]
pub struct DiagnoseSettings {
    /// Largest number of frames per trial used in fits (evenly thinned).
    pub max_frames_per_trial: usize,
    /// Bootstrap replicates of the noise floor.
    pub bootstrap: usize,
    /// Seed of the bootstrap.
    pub seed: u64,
    /// ΔBIC an effect must beat (negative is better): −`bic_threshold`.
    pub bic_threshold: f64,
    /// Gap ratio below which an unexplained gap counts as noise.
    pub none_ratio: f64,
    /// Fraction of the excess over the floor a verdict must explain.
    pub explained_min: f64,
    /// Least excess over the floor (Σ over components of (RMSE/floor)² − 1) an
    /// effect must remove to count at all.
    pub min_explained_excess: f64,
    /// Least share of the remaining excess a second effect must remove.
    pub pair_min_share: f64,
    /// Up to this many effects together (1 or 2).
    pub max_effects: usize,
    /// Grid of the where-map.
    pub grid: usize,
    /// Levenberg–Marquardt iterations.
    pub max_iterations: usize,
}

impl Default for DiagnoseSettings {
    fn default() -> Self {
        DiagnoseSettings {
            max_frames_per_trial: 1000,
            bootstrap: 2,
            seed: 1,
            bic_threshold: 10.0,
            none_ratio: 1.3,
            explained_min: 0.5,
            min_explained_excess: 0.05,
            pair_min_share: 0.25,
            max_effects: 2,
            grid: 11,
            max_iterations: 30,
        }
    }
}

/// The frames of one trial that enter the diagnosis.
#[derive(Debug, Clone)]
struct Frames {
    name: String,
    t: Vec<f64>,
    alpha: Vec<[f64; 2]>,
    alpha_dot: Vec<[f64; 2]>,
    xi: Vec<[f64; 3]>,
    phase: Vec<f64>,
    cycles: f64,
}

impl Frames {
    fn len(&self) -> usize {
        self.t.len()
    }
}

fn frames_of(trial: &Trial, max_frames: usize) -> Frames {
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
        f.alpha.push([a[0], a[1]]);
        f.alpha_dot.push([d[0], d[1]]);
        f.xi.push(m.body_velocity_model(k));
    }
    // Gait phase: the angle of α about the centroid of the path, as a fraction of a turn.
    let n = f.len().max(1) as f64;
    let c = f
        .alpha
        .iter()
        .fold([0.0, 0.0], |s, a| [s[0] + a[0] / n, s[1] + a[1] / n]);
    let mut unwrapped = 0.0;
    let mut prev: Option<f64> = None;
    for a in &f.alpha {
        let ang = (a[1] - c[1]).atan2(a[0] - c[0]);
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

/// A model: effects and parameters on the nominal spec.
#[derive(Debug, Clone, PartialEq)]
struct ModelChoice {
    effects: Vec<Effect>,
    params: Vec<f64>,
}

fn predict(nominal: &SystemSpec, model: &ModelChoice, frames: &Frames) -> Result<Vec<[f64; 3]>> {
    let aug = Augmented::new(nominal, &model.effects, &model.params)?;
    (0..frames.len())
        .into_par_iter()
        .map(|k| aug.predict(&frames.alpha[k], &frames.alpha_dot[k]))
        .collect()
}

fn weighted_residual(
    nominal: &SystemSpec,
    model: &ModelChoice,
    data: &[(&Frames, NoiseFloor)],
) -> Result<Vec<f64>> {
    let mut r = Vec::new();
    for (f, floor) in data {
        let p = predict(nominal, model, f)?;
        for (k, xi) in f.xi.iter().enumerate() {
            for c in 0..3 {
                r.push((xi[c] - p[k][c]) / floor.xi[c].max(1e-12));
            }
        }
    }
    Ok(r)
}

/// Per-component RMSE of a prediction (model units).
fn rmse(frames: &Frames, pred: &[[f64; 3]]) -> [f64; 3] {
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

fn combined(r: &[f64; 3]) -> f64 {
    ((r[0] * r[0] + r[1] * r[1] + r[2] * r[2]) / 3.0).sqrt()
}

/// Net displacement over the frames from ξ, integrated by exp steps, divided by the cycles.
fn displacement_per_cycle(frames: &Frames, xi: &[[f64; 3]]) -> [f64; 3] {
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

/// What the diagnosis found about one candidate model.
#[derive(Debug, Clone)]
struct Scored {
    model: ModelChoice,
    fit_rss: f64,
    covariance: Vec<f64>,
    delta_bic: f64,
    cv_rmse: [f64; 3],
    cv_pred: Vec<Vec<[f64; 3]>>,
    /// The parameters fitted without each fold (in the order of the folds).
    fold_params: Vec<Vec<f64>>,
}

/// The folds: leave one trial out, or the two halves of a single trial.
fn folds(frames: &[Frames]) -> Vec<Frames> {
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

/// Direct kinematic evidence of elongation: λ − 1 = b κ² (or b |κ|) through the origin.
fn stretch_regression(trials: &[Trial]) -> Option<Value> {
    let mut pts = Vec::new();
    for t in trials {
        if t.rig.shape_model != ShapeModel::PiecewiseCircleFit {
            return None;
        }
        let m = &t.motion;
        for k in 0..m.len() {
            if !m.usable(k) {
                continue;
            }
            for i in 0..m.n_actuators.min(m.n_shape) {
                let (kappa, lam) = (m.alpha_at(k)[i], m.stretch[k * m.n_actuators + i]);
                if kappa.is_finite() && lam.is_finite() {
                    pts.push((kappa, lam - 1.0));
                }
            }
        }
    }
    if pts.len() < 10 {
        return None;
    }
    let fit = |f: &dyn Fn(f64) -> f64| {
        let sxx: f64 = pts.iter().map(|(k, _)| f(*k).powi(2)).sum();
        let sxy: f64 = pts.iter().map(|(k, y)| f(*k) * y).sum();
        let b = sxy / sxx;
        let rss: f64 = pts.iter().map(|(k, y)| (y - b * f(*k)).powi(2)).sum();
        let tss: f64 = pts.iter().map(|(_, y)| y * y).sum();
        let se = (rss / (pts.len() as f64 - 1.0) / sxx).sqrt();
        (b, se, 1.0 - rss / tss.max(1e-300))
    };
    let (bq, sq, r2q) = fit(&|k| k * k);
    let (ba, sa, r2a) = fit(&|k: f64| k.abs());
    Some(json!({
        "samples": pts.len(),
        "quadratic": {"b": bq, "stderr": sq, "r2": r2q},
        "absolute": {"b": ba, "stderr": sa, "r2": r2a},
    }))
}

/// The body velocity of one held-out fold: measured, and predicted by the nominal model
/// ("before") and by the verdict's model fitted without this fold ("after"), at the frames
/// the diagnosis used (ξ̂ = −A(α; θ) α̇ from the measured shape path).
#[derive(Debug, Clone, PartialEq)]
pub struct HeldOutVelocity {
    /// The fold's name (the log's path, or the log and a half of it).
    pub name: String,
    /// Frame times, seconds.
    pub t: Vec<f64>,
    /// Gait phase of each frame, fractions of a cycle in [0, 1).
    pub phase: Vec<f64>,
    /// Measured ξ = (v_x/L, v_y/L, ω): body lengths per second and rad/s.
    pub measured: Vec<[f64; 3]>,
    /// The nominal model's prediction, same units.
    pub nominal: Vec<[f64; 3]>,
    /// The verdict's model's held-out prediction (the nominal one when the verdict is
    /// `none`), same units. Its RMSE against `measured` is `gap.per_log[i].after.rmse`.
    pub after: Vec<[f64; 3]>,
}

/// The diagnosis.
#[derive(Debug, Clone)]
pub struct Diagnosis {
    /// The JSON of INTERFACES.md §7, with the evidence behind it.
    pub report: Value,
    /// The body velocities behind `gap`, one per fold (for before/after figures).
    pub held_out: Vec<HeldOutVelocity>,
}

/// Runs the diagnosis of `trials` against the nominal model `nominal`.
pub fn diagnose(
    nominal: &SystemSpec,
    trials: &[Trial],
    settings: &DiagnoseSettings,
) -> Result<Diagnosis> {
    diagnose_with_progress(nominal, trials, settings, &|_| {})
}

/// As [`diagnose`], calling `progress(step)` as it goes (for progress bars).
pub fn diagnose_with_progress(
    nominal: &SystemSpec,
    trials: &[Trial],
    settings: &DiagnoseSettings,
    progress: &(dyn Fn(&str) + Sync),
) -> Result<Diagnosis> {
    if trials.is_empty() {
        return Err(Error::invalid("logs", "no trials to diagnose"));
    }
    let system0 = geoswim_core::System::new(nominal.clone())?;
    let rig0 = &trials[0].rig;
    for t in trials {
        if t.rig != *rig0 {
            return Err(Error::data(
                t.path.display().to_string(),
                format!(
                    "its rig differs from that of {} (logs of different rigs cannot be diagnosed together)",
                    trials[0].path.display()
                ),
            ));
        }
        if t.motion.n_shape != system0.n_shapes() {
            return Err(Error::data(
                t.path.display().to_string(),
                format!(
                    "the rig measures {} shape variables but the nominal model '{}' has {}",
                    t.motion.n_shape,
                    system0.name(),
                    system0.n_shapes()
                ),
            ));
        }
    }
    progress("noise floor");
    let floors: Vec<NoiseFloor> = trials
        .iter()
        .enumerate()
        .map(|(i, t)| match &t.markers {
            Some(m) => floor::noise_floor(
                m,
                &t.rig,
                &Default::default(),
                Some(&system0),
                settings.bootstrap,
                settings.seed + i as u64,
            ),
            None => Ok(floor::floor_from_velocity(&t.motion)),
        })
        .collect::<Result<_>>()?;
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
    let folds_frames = folds(&frames);
    // Floors of the folds (halves share their trial's floor).
    let fold_floor = |i: usize| {
        if frames.len() >= 2 {
            floors[i]
        } else {
            floors[0]
        }
    };
    // Autocorrelation in thinned frames.
    let stride_of =
        |i: usize| (trials[i].motion.n_usable() as f64 / frames[i].len().max(1) as f64).max(1.0);
    let tau = (0..frames.len())
        .map(|i| (floors[i].tau_frames / stride_of(i)).max(1.0))
        .sum::<f64>()
        / frames.len() as f64;
    let n_eff = 3.0 * total as f64 / tau;
    let all: Vec<(&Frames, NoiseFloor)> = frames.iter().zip(floors.iter().copied()).collect();
    let stretch = stretch_regression(trials);

    let nominal_model = ModelChoice {
        effects: vec![],
        params: vec![],
    };
    let rss0: f64 = weighted_residual(nominal, &nominal_model, &all)?
        .iter()
        .map(|v| v * v)
        .sum();
    let pred0: Vec<Vec<[f64; 3]>> = folds_frames
        .iter()
        .map(|f| predict(nominal, &nominal_model, f))
        .collect::<Result<_>>()?;
    let pooled = |preds: &[Vec<[f64; 3]>]| -> [f64; 3] {
        let mut se = [0.0; 3];
        let mut n = 0.0;
        for (f, p) in folds_frames.iter().zip(preds) {
            let r = rmse(f, p);
            for c in 0..3 {
                se[c] += r[c] * r[c] * f.len() as f64;
            }
            n += f.len() as f64;
        }
        [0, 1, 2].map(|c| (se[c] / n).sqrt())
    };
    let cv0 = pooled(&pred0);

    // Fit a model on all data and by folds.
    let start_for = |e: Effect| -> Vec<f64> {
        match (e, &stretch) {
            (Effect::ElongationQuadratic, Some(s)) => {
                vec![s["quadratic"]["b"].as_f64().unwrap_or(0.0).clamp(0.0, 0.4)]
            }
            (Effect::ElongationAbsolute, Some(s)) => {
                vec![s["absolute"]["b"].as_f64().unwrap_or(0.0).clamp(0.0, 0.9)]
            }
            _ => e.nominal(nominal),
        }
    };
    let score = |effects: Vec<Effect>, start: Vec<f64>| -> Result<Scored> {
        let bounds: Vec<(f64, f64)> = effects.iter().flat_map(|e| e.bounds()).collect();
        let eval = |p: &[f64]| {
            weighted_residual(
                nominal,
                &ModelChoice {
                    effects: effects.clone(),
                    params: p.to_vec(),
                },
                &all,
            )
        };
        let full = fit::levenberg_marquardt(eval, &start, &bounds, settings.max_iterations)?;
        let p = full.params.len() as f64;
        let delta_bic = n_eff * (full.rss / rss0).ln() + p * n_eff.ln();
        let mut cv_pred = Vec::new();
        let mut fold_params = Vec::new();
        for (i, held) in folds_frames.iter().enumerate() {
            let train: Vec<(&Frames, NoiseFloor)> = folds_frames
                .iter()
                .enumerate()
                .filter(|(j, _)| *j != i)
                .map(|(j, f)| (f, fold_floor(j)))
                .collect();
            let eval = |q: &[f64]| {
                weighted_residual(
                    nominal,
                    &ModelChoice {
                        effects: effects.clone(),
                        params: q.to_vec(),
                    },
                    &train,
                )
            };
            let fold_fit = fit::levenberg_marquardt(
                eval,
                &full.params,
                &bounds,
                settings.max_iterations.min(6),
            )?;
            cv_pred.push(predict(
                nominal,
                &ModelChoice {
                    effects: effects.clone(),
                    params: fold_fit.params.clone(),
                },
                held,
            )?);
            fold_params.push(fold_fit.params);
        }
        let cv_rmse = pooled(&cv_pred);
        Ok(Scored {
            model: ModelChoice {
                effects,
                params: full.params,
            },
            fit_rss: full.rss,
            covariance: full.covariance,
            delta_bic,
            cv_rmse,
            cv_pred,
            fold_params,
        })
    };
    let mut singles = Vec::new();
    for e in ALL_EFFECTS {
        progress(e.label());
        singles.push(score(vec![e], start_for(e))?);
    }
    let floor_mean = {
        let n: f64 = frames.iter().map(|f| f.len() as f64).sum();
        [0, 1, 2].map(|c| {
            (frames
                .iter()
                .zip(&floors)
                .map(|(f, fl)| fl.xi[c].powi(2) * f.len() as f64)
                .sum::<f64>()
                / n)
                .sqrt()
        })
    };
    let ratio =
        |r: &[f64; 3]| ((0..3).map(|c| (r[c] / floor_mean[c]).powi(2)).sum::<f64>() / 3.0).sqrt();
    let excess = |r: &[f64; 3]| {
        (0..3)
            .map(|c| ((r[c] / floor_mean[c]).powi(2) - 1.0).max(0.0))
            .sum::<f64>()
    };
    // A candidate must beat the base by ΔBIC and by CV RMSE, and explain a relevant part of
    // the excess over the floor (so that a negligible parameter change is not "found").
    let explained_of = |s: &Scored, base: &[f64; 3]| -> f64 { excess(base) - excess(&s.cv_rmse) };
    let is_candidate = |s: &Scored, base_bic: f64, base_cv: &[f64; 3]| {
        s.delta_bic - base_bic < -settings.bic_threshold
            && combined(&s.cv_rmse) < combined(base_cv)
            && explained_of(s, base_cv) >= settings.min_explained_excess
    };
    let mut order: Vec<usize> = (0..singles.len()).collect();
    order.sort_by(|&a, &b| combined(&singles[a].cv_rmse).total_cmp(&combined(&singles[b].cv_rmse)));
    let best_single = order
        .iter()
        .copied()
        .find(|&i| is_candidate(&singles[i], 0.0, &cv0));
    let mut chosen: Option<Scored> = best_single.map(|i| singles[i].clone());
    if let (Some(i), true) = (best_single, settings.max_effects >= 2) {
        let mut best_pair: Option<Scored> = None;
        for &j in &order {
            let (ei, ej) = (singles[i].model.effects[0], singles[j].model.effects[0]);
            if j == i || ei.name() == ej.name() || !is_candidate(&singles[j], 0.0, &cv0) {
                continue;
            }
            progress("pair");
            let mut start = singles[i].model.params.clone();
            start.extend(&singles[j].model.params);
            let pair = score(vec![ei, ej], start)?;
            let base = &singles[i];
            // The second effect must explain a further share of what the first left.
            let left = excess(&base.cv_rmse);
            let further = explained_of(&pair, &base.cv_rmse);
            if is_candidate(&pair, base.delta_bic, &base.cv_rmse)
                && further >= settings.pair_min_share * left
                && best_pair
                    .as_ref()
                    .is_none_or(|b| combined(&pair.cv_rmse) < combined(&b.cv_rmse))
            {
                best_pair = Some(pair);
            }
        }
        if best_pair.is_some() {
            chosen = best_pair;
        }
    }

    // Verdict.
    let g0 = ratio(&cv0);
    let (effect_name, explained) = match &chosen {
        None => (
            if g0 < settings.none_ratio {
                "none".to_string()
            } else {
                "unknown".to_string()
            },
            0.0,
        ),
        Some(s) => {
            let e0 = excess(&cv0);
            let explained = if e0 > 0.0 {
                1.0 - excess(&s.cv_rmse) / e0
            } else {
                1.0
            };
            if explained < settings.explained_min {
                ("unknown".to_string(), explained)
            } else {
                (
                    s.model
                        .effects
                        .iter()
                        .map(|e| e.name())
                        .collect::<Vec<_>>()
                        .join("+"),
                    explained,
                )
            }
        }
    };
    // Confidence: the BIC weight of the verdict among the relevant alternatives.
    let relevant: Vec<f64> = singles
        .iter()
        .filter(|t| explained_of(t, &cv0) >= settings.min_explained_excess)
        .map(|t| t.delta_bic)
        .collect();
    let confidence = match (&chosen, effect_name.as_str()) {
        (Some(s), name) if name != "unknown" => {
            let w: f64 = relevant
                .iter()
                .chain([&0.0])
                .map(|t| (-(t - s.delta_bic) / 2.0).clamp(-700.0, 700.0).exp())
                .sum();
            1.0 / w.max(1.0)
        }
        (_, "none") => {
            let w: f64 = relevant
                .iter()
                .map(|t| (-t / 2.0).clamp(-700.0, 700.0).exp())
                .sum();
            1.0 / (1.0 + w)
        }
        _ => (1.0 - explained).clamp(0.0, 1.0),
    };

    let params_json = |s: &Scored| -> Value {
        let mut obj = serde_json::Map::new();
        let mut k = 0;
        for e in &s.model.effects {
            if matches!(e, Effect::ElongationQuadratic | Effect::ElongationAbsolute) {
                obj.insert(
                    "kind".into(),
                    json!(if *e == Effect::ElongationQuadratic {
                        "quadratic"
                    } else {
                        "absolute"
                    }),
                );
            }
            for name in e.parameter_names() {
                let p = s.model.params.len();
                let var = s.covariance.get(k * p + k).copied().unwrap_or(f64::NAN) * (tau).max(1.0);
                let sd = var.max(0.0).sqrt();
                obj.insert((*name).into(), json!(s.model.params[k]));
                obj.insert(
                    format!("{name}_ci95"),
                    json!([s.model.params[k] - 1.96 * sd, s.model.params[k] + 1.96 * sd]),
                );
                // the estimate without each log: their spread shows what differs between
                // logs (gait-dependent bias), which the statistical interval above does not
                obj.insert(
                    format!("{name}_folds"),
                    json!(s.fold_params.iter().map(|q| q[k]).collect::<Vec<_>>()),
                );
                k += 1;
            }
        }
        Value::Object(obj)
    };
    let ranking: Vec<Value> = order
        .iter()
        .map(|&i| {
            let s = &singles[i];
            json!({
                "effect": s.model.effects[0].name(),
                "label": s.model.effects[0].label(),
                "parameters": params_json(s),
                "cv_rmse": s.cv_rmse,
                "cv_rmse_combined": combined(&s.cv_rmse),
                "delta_bic": s.delta_bic,
                "weighted_rss": s.fit_rss,
                "candidate": is_candidate(s, 0.0, &cv0),
            })
        })
        .collect();

    progress("where");
    let worst = (0..3)
        .max_by(|&a, &b| (cv0[a] / floor_mean[a]).total_cmp(&(cv0[b] / floor_mean[b])))
        .unwrap_or(0);
    let where_json = localise(
        nominal,
        &frames,
        &pred0_full(nominal, &frames)?,
        worst,
        settings,
        trials,
    )?;

    let after_model = chosen.as_ref().filter(|_| effect_name != "none");
    let after_preds: Vec<Vec<[f64; 3]>> = match after_model {
        Some(s) => s.cv_pred.clone(),
        None => pred0.clone(),
    };
    let cv_after = pooled(&after_preds);
    let disp = |preds: &[Vec<[f64; 3]>]| -> Vec<[f64; 3]> {
        folds_frames
            .iter()
            .zip(preds)
            .map(|(f, p)| displacement_per_cycle(f, p))
            .collect()
    };
    let measured: Vec<[f64; 3]> = folds_frames
        .iter()
        .map(|f| displacement_per_cycle(f, &f.xi))
        .collect();
    let err = |d: &[[f64; 3]]| -> [f64; 3] {
        let n = d.len().max(1) as f64;
        [0, 1, 2].map(|c| {
            (d.iter()
                .zip(&measured)
                .map(|(a, b)| (a[c] - b[c]).powi(2))
                .sum::<f64>()
                / n)
                .sqrt()
        })
    };
    let before_d = disp(&pred0);
    let after_d = disp(&after_preds);
    let shrink = 1.0 - combined(&cv_after) / combined(&cv0);
    let path_of = |f: &Frames, xi: &[[f64; 3]]| -> Vec<[f64; 2]> {
        let mut g = nalgebra::Isometry2::identity();
        let mut out = vec![[0.0, 0.0]];
        for k in 1..f.len() {
            let dt = f.t[k] - f.t[k - 1];
            let w = [0, 1, 2].map(|c| 0.5 * (xi[k - 1][c] + xi[k][c]) * dt);
            g *= se2::exp(&nalgebra::Vector3::new(w[0], w[1], w[2]));
            out.push([g.translation.x, g.translation.y]);
        }
        out
    };
    let trajectories: Vec<Value> = folds_frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            json!({"name": f.name, "measured": path_of(f, &f.xi), "nominal": path_of(f, &pred0[i]), "after": path_of(f, &after_preds[i])})
        })
        .collect();

    let parameters = match (after_model, effect_name.as_str()) {
        (Some(s), name) if name != "unknown" => params_json(s),
        _ => json!({}),
    };
    let report = json!({
        "effect": effect_name,
        "parameters": parameters,
        "confidence": confidence,
        "ranking": ranking,
        "where": where_json,
        "gap": {
            "before": {"rmse": cv0, "displacement_per_cycle": err(&before_d), "gap_ratio": g0},
            "after": {"rmse": cv_after, "displacement_per_cycle": err(&after_d), "gap_ratio": ratio(&cv_after)},
            "shrink": shrink,
            "explained_fraction_of_excess": explained,
            "per_log": folds_frames.iter().enumerate().map(|(i, f)| json!({
                "name": f.name,
                "frames": f.len(),
                "before": {"rmse": rmse(f, &pred0[i])},
                "after": {"rmse": rmse(f, &after_preds[i])},
            })).collect::<Vec<_>>(),
        },
        "partial": match (&chosen, effect_name.as_str()) {
            (Some(s), "unknown") => json!({"effects": s.model.effects.iter().map(|e| e.label()).collect::<Vec<_>>(), "parameters": params_json(s), "cv_rmse": s.cv_rmse}),
            _ => Value::Null,
        },
        "noise_floor": {
            "rmse": floor_mean,
            "per_log": trials.iter().zip(&floors).map(|(t, f)| json!({"path": t.path, "marker_sigma_mm": f.marker_sigma_m * 1e3, "rmse": f.xi, "tau_frames": f.tau_frames})).collect::<Vec<_>>(),
        },
        "evidence": {
            "stretch_vs_curvature": stretch,
            "n_frames": total,
            "n_effective": n_eff,
            "folds": folds_frames.iter().map(|f| json!({"name": f.name, "frames": f.len(), "cycles": f.cycles})).collect::<Vec<_>>(),
            "displacement_per_cycle": {
                "measured": measured,
                "nominal": before_d,
                "after": after_d,
            },
        },
        "nominal": {"system": system0.name(), "spec": nominal},
        "trajectories": trajectories,
        "units": "rmse in body lengths/s (v_x/L, v_y/L) and rad/s; displacement per cycle in body lengths and rad",
        "settings": {"bic_threshold": settings.bic_threshold, "none_ratio": settings.none_ratio, "explained_min": settings.explained_min, "bootstrap": settings.bootstrap},
    });
    let held_out = folds_frames
        .iter()
        .enumerate()
        .map(|(i, f)| HeldOutVelocity {
            name: f.name.clone(),
            t: f.t.clone(),
            phase: f.phase.clone(),
            measured: f.xi.clone(),
            nominal: pred0[i].clone(),
            after: after_preds[i].clone(),
        })
        .collect();
    Ok(Diagnosis { report, held_out })
}

fn pred0_full(nominal: &SystemSpec, frames: &[Frames]) -> Result<Vec<Vec<[f64; 3]>>> {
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

/// Where the gap lies: per component, per shape cell (empirical vs nominal connection), per phase.
fn localise(
    nominal: &SystemSpec,
    frames: &[Frames],
    pred0: &[Vec<[f64; 3]>],
    worst: usize,
    settings: &DiagnoseSettings,
    trials: &[Trial],
) -> Result<Value> {
    let names = ["x", "y", "theta"];
    // Phase bins of the residual of the worst component.
    let bins = 32;
    let (mut sum, mut cnt) = (vec![0.0; bins], vec![0usize; bins]);
    let mut harm = [[0.0f64; 2]; 3];
    let mut n: f64 = 0.0;
    for (f, p) in frames.iter().zip(pred0) {
        for k in 0..f.len() {
            let e = f.xi[k][worst] - p[k][worst];
            let b = ((f.phase[k] * bins as f64) as usize).min(bins - 1);
            sum[b] += e;
            cnt[b] += 1;
            for (h, hv) in harm.iter_mut().enumerate() {
                let a = std::f64::consts::TAU * (h + 1) as f64 * f.phase[k];
                hv[0] += e * a.cos();
                hv[1] += e * a.sin();
            }
            n += 1.0;
        }
    }
    let means: Vec<f64> = sum
        .iter()
        .zip(&cnt)
        .map(|(s, c)| if *c > 0 { s / *c as f64 } else { f64::NAN })
        .collect();
    let peak = means
        .iter()
        .enumerate()
        .filter(|(_, v)| v.is_finite())
        .max_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
        .map(|(i, _)| i);
    let harmonics: Vec<f64> = harm
        .iter()
        .map(|h| 2.0 * (h[0] * h[0] + h[1] * h[1]).sqrt() / n.max(1.0))
        .collect();
    // Shape cells: the empirical connection against the nominal.
    let samples = Samples::from_motions(trials.iter().map(|t| &t.motion))?;
    let emp = fit_empirical(
        &samples,
        &EmpiricalSettings {
            grid: settings.grid,
            k_min: 20,
            ..Default::default()
        },
    )?;
    let system = geoswim_core::System::new(nominal.clone())?;
    let mut cells = Vec::new();
    let mut identifiable = 0;
    let mut gap_map = vec![f64::NAN; emp.nodes.len()];
    let mut ccf_map = vec![f64::NAN; emp.nodes.len()];
    for (i, &a1) in emp.alpha1.iter().enumerate() {
        for (j, &a2) in emp.alpha2.iter().enumerate() {
            let node = emp.node(i, j);
            if node.support != Support::Supported {
                continue;
            }
            identifiable += 1;
            let a = system.connection(&[a1, a2])?;
            let gap = ((node.a[worst][0] - a[(worst, 0)]).powi(2)
                + (node.a[worst][1] - a[(worst, 1)]).powi(2))
            .sqrt();
            let se = node.stderr[worst][0].hypot(node.stderr[worst][1]);
            cells.push((a1, a2, gap, se, node.rcond));
            gap_map[i * emp.alpha2.len() + j] = gap;
            let dm = geoswim_core::constraint_curvature(&system, &[a1, a2])?;
            ccf_map[i * emp.alpha2.len() + j] = node.ccf()[worst] - dm[0][worst];
        }
    }
    cells.sort_by(|a, b| b.2.total_cmp(&a.2));
    Ok(json!({
        "component": names[worst],
        "shape_cells": cells.iter().take(10).map(|c| json!([c.0, c.1, c.2])).collect::<Vec<_>>(),
        "shape_cells_detail": cells.iter().take(10).map(|c| json!({"alpha": [c.0, c.1], "gap": c.2, "stderr": c.3, "rcond": c.4})).collect::<Vec<_>>(),
        "identifiable_cells": identifiable,
        "cells": emp.nodes.len(),
        "phase": peak.map(|b| (b as f64 + 0.5) / bins as f64),
        "phase_bins": means,
        "harmonics": {"1f": harmonics[0], "2f": harmonics[1], "3f": harmonics[2]},
        "map": {"alpha1": emp.alpha1, "alpha2": emp.alpha2, "connection_gap": gap_map, "ccf_gap": ccf_map},
    }))
}
