//! The sim-to-real diagnosis (`geoswim diagnose`, docs/interfaces.md §7).
//!
//! Given a nominal model and trials (markers → measured α, pose, stretch), it answers
//! **where** the gap lies, **which** library effect causes it, and **how far** it shrinks.
//!
//! 0. **Noise floor** per trial ([`floor`]): marker σ from the smoother's residual and a
//!    parametric bootstrap of the extraction → the per-frame RMS body-velocity error noise alone
//!    makes; the velocity-domain gap ratio G = RMSE₀ / floor.
//! 1. **Position domain** ([`windows`]): the model integrated along the measured shape path over
//!    short windows against the measured pose change, Δĝ = Π exp(−A(ᾱ) Δα) vs g(t₀)⁻¹g(t₁),
//!    weighted by each window's noise. Differentiated shapes never enter a fit, so noise in α̇
//!    biases nothing (errors in variables), and an effect below the per-frame floor that moves
//!    the displacement per cycle accumulates over the window.
//! 2. **Fits** ([`position`], [`score`]): each effect's window predictions at Chebyshev nodes of
//!    its parameter, interpolated; bounded Levenberg–Marquardt; ΔBIC with N = 3 × windows (the
//!    windows are independent, the frames are not); leave-one-log-out cross-validation;
//!    standard errors = max(block bootstrap over consecutive windows, jackknife over logs).
//! 3. **Direct evidence** ([`direct`]): the stretch the markers show against curvature. An
//!    elongation is reported only when the model with the *direct* b changes the held-out
//!    predictions beyond the threshold and the dynamic b agrees with it (|z| ≤ `agreement_z`);
//!    the better-determined estimate is reported. Otherwise the dispute is listed.
//! 4. **Verdict**: a candidate beats its base by ΔBIC < −`bic_threshold`, improves the pooled
//!    held-out χ² by at least `bic_threshold` and improves at least half of the folds. The best
//!    candidate by held-out χ²; a second effect joins when the pair beats the single the same way
//!    and removes `pair_min_share` of what the single left. No candidate → `none` if G <
//!    `none_ratio` and nothing is disputed, else `unknown`. A chosen model that explains less than
//!    `explained_min` of the excess, leaves a held-out window RMS above `lack_of_fit_max` times
//!    the noise, or needs a parameter at the end of its range → `unknown` (partial explanation
//!    reported).
//! 5. **Where** and **how far**: component ratios, the empirical connection against the nominal
//!    one, residual by gait phase; held-out body velocities before and after (the verdict's
//!    parameters fitted without each log), `gap.shrink` = 1 − RMSE_after / RMSE_before.

pub mod calibrate;
pub mod direct;
pub mod effects;
pub mod fit;
pub mod floor;
pub mod position;
pub mod replan;
pub mod report;
pub mod score;
pub mod separate;
pub mod windows;

use rayon::prelude::*;

use geoswim_core::{SystemSpec, se2};

use crate::empirical::{EmpiricalSettings, Samples, Support, fit_empirical};
use crate::error::{Error, Result};
use crate::trial::Trial;
use effects::{ALL_EFFECTS, Augmented, Effect};
use floor::NoiseFloor;
use position::Surrogate;
pub use report::DiagnosisReport;
use report::*;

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
    /// How the position-domain windows are cut.
    pub windows: windows::WindowSettings,
    /// Block-bootstrap replicates of the parameter intervals.
    pub interval_replicates: usize,
    /// Largest |z| at which the direct and the dynamic estimate of a directly observable
    /// effect count as agreeing.
    pub agreement_z: f64,
    /// Largest RMS of the verdict model's held-out weighted window residual, √(χ²_cv / N),
    /// for the verdict to name an effect (above it, the effect explains part of a gap that
    /// stays far above the noise: `unknown`).
    pub lack_of_fit_max: f64,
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
            windows: windows::WindowSettings::default(),
            interval_replicates: 200,
            agreement_z: 3.0,
            lack_of_fit_max: 3.0,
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

/// Σ of the per-fold χ².
fn chi0_cv_total(per: &[f64]) -> f64 {
    per.iter().sum()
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
    /// The report of docs/interfaces.md §7, with the evidence behind it (its JSON:
    /// [`DiagnosisReport::to_json`]).
    pub report: DiagnosisReport,
    /// The nominal model with the verdict's system effects at their reported parameters
    /// (None for `none` and `unknown`). A frame offset is not a property of the system and is
    /// not in it.
    pub corrected: Option<SystemSpec>,
    /// The body velocities behind `gap`, one per fold (for before/after figures).
    pub held_out: Vec<HeldOutVelocity>,
    /// For a single-effect verdict, a gait per rival effect that mimics it on the recorded
    /// gaits (share ≥ [`RIVAL_SHARE`]): the excitation that would separate them.
    pub separating: Vec<separate::Separation>,
}

/// A rival effect that reproduces at least this share of the verdict's signal on the recorded
/// gaits is reported with a separating gait.
pub const RIVAL_SHARE: f64 = 0.25;

/// Closes the loop (issue: diagnosis, "close the loop"): when the diagnosis names a system
/// effect, re-optimises the gait on its corrected model ([`replan::replan`]) and adds the
/// result to the report as `replan`; for `none`, `unknown` or a frame offset alone (no
/// corrected system) the report gets `replan: {"skipped": why}` and None is returned.
pub fn attach_replan(
    nominal: &SystemSpec,
    diagnosis: &mut Diagnosis,
    settings: &replan::ReplanSettings,
) -> Result<Option<replan::Replan>> {
    let Some(corrected) = &diagnosis.corrected else {
        diagnosis.report.replan = Some(ReplanReport::Skipped {
            skipped: "no corrected system: the verdict names no effect of the system's physics"
                .into(),
        });
        return Ok(None);
    };
    let r = replan::replan(nominal, corrected, settings)?;
    diagnosis.report.replan = Some(ReplanReport::Done(Box::new(r.to_report())));
    Ok(Some(r))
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
    let system0 = check_trials(nominal, trials)?;
    // The rig's marker spans, calibrated so that the stretch at zero curvature is 1.
    progress("rig calibration");
    let calibrated = calibrate::self_calibrate(trials, nominal.base_frame)?;
    let rig_calibration = calibrated.calibration;
    let trials: &[Trial] = &calibrated.trials;
    progress("noise floor");
    let floors = noise_floors(trials, &system0, settings)?;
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
    let nominal_model = ModelChoice {
        effects: vec![],
        params: vec![],
    };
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

    // The position domain: windows, the nominal prediction, the direct stretch evidence.
    progress("windows");
    let m = system0.n_shapes();
    let mut windows = Vec::new();
    let mut window_counts = Vec::new();
    for (i, t) in trials.iter().enumerate() {
        let w = windows::windows_of(t, i, &system0, &settings.windows)?;
        window_counts.push(w.len());
        windows.extend(w);
    }
    if windows.len() < 10 {
        return Err(Error::data(
            "logs",
            format!(
                "{} windows of {} s without a marker gap in all: too few to fit effects (need 10)",
                windows.len(),
                settings.windows.duration_s
            ),
        ));
    }
    let base = windows::predict_all(&Augmented::new(nominal, &[], &[])?, &windows, m)?;
    let mut scorer = score::Scorer::new(&windows, &base, trials.len());
    scorer.replicates = settings.interval_replicates;
    scorer.seed = settings.seed;
    scorer.max_iterations = settings.max_iterations;
    let (chi0, chi0_per) = scorer.nominal();
    let n_res = scorer.n();
    let stretch = direct::stretch_evidence(trials, settings.seed);

    // Surrogates of every effect that applies to the system.
    let mut surrogates: Vec<Surrogate> = Vec::new();
    let mut skipped: Vec<SkippedEffect> = Vec::new();
    for e in ALL_EFFECTS {
        progress(e.label());
        match Surrogate::build(e, nominal, &windows, m)? {
            Some(s) => surrogates.push(s),
            None => skipped.push(SkippedEffect {
                effect: e.label(),
                why: format!("does not apply to the nominal system '{}'", system0.name()),
            }),
        }
    }
    let start_for = |e: Effect| -> Vec<f64> {
        let p = match (e, &stretch) {
            (Effect::ElongationQuadratic, Some(s)) => vec![s.quadratic.b],
            (Effect::ElongationAbsolute, Some(s)) => vec![s.absolute.b],
            _ => e.nominal(nominal),
        };
        p.iter()
            .zip(position::search_range(e, nominal))
            .map(|(v, (lo, hi))| v.clamp(lo, hi))
            .collect()
    };
    let singles: Vec<score::Candidate> = surrogates
        .iter()
        .map(|s| {
            let b = position::fit_bounds(&[s], nominal);
            scorer.score(&[s], &b, &start_for(s.effect()))
        })
        .collect::<Result<_>>()?;

    // Direct evidence against the dynamic fit, for the elongation laws.
    let elongation_check = |c: &score::Candidate| -> Option<ElongationCheck> {
        let e = c.effects[0];
        let s = stretch.as_ref()?;
        let law = match e {
            Effect::ElongationQuadratic => &s.quadratic,
            Effect::ElongationAbsolute => &s.absolute,
            _ => return None,
        };
        let sur = surrogates.iter().find(|q| q.effect() == e)?;
        let (chi_fixed, per_fixed) = scorer.fixed(&[sur], &[law.b]);
        let bic_fixed = n_res * (chi_fixed.max(1e-300) / chi0.max(1e-300)).ln() + n_res.ln();
        let folds_better = per_fixed
            .iter()
            .zip(&chi0_per)
            .filter(|(a, b)| a < b)
            .count();
        let relevant = bic_fixed < -settings.bic_threshold
            && chi0 - chi_fixed >= settings.bic_threshold
            && 2 * folds_better >= per_fixed.len();
        let z = (c.params[0] - law.b)
            / (c.stderr[0].powi(2) + law.stderr.powi(2))
                .sqrt()
                .max(1e-300);
        let same_kind = s.kind
            == if e == Effect::ElongationQuadratic {
                "quadratic"
            } else {
                "absolute"
            };
        Some(ElongationCheck {
            direct_b: law.b,
            direct_stderr: law.stderr,
            dynamic_b: c.params[0],
            dynamic_stderr: c.stderr[0],
            z,
            agree: z.abs() <= settings.agreement_z,
            relevant,
            same_kind,
            delta_bic_direct: bic_fixed,
        })
    };
    let checks: Vec<Option<ElongationCheck>> = singles.iter().map(elongation_check).collect();

    let folds_improved = |c: &score::Candidate, base_per: &[f64]| {
        c.cv_chi2_per_fold
            .iter()
            .zip(base_per)
            .filter(|(a, b)| a < b)
            .count()
    };
    // A candidate beats its base by ΔBIC, improves the held-out χ² by more than the threshold
    // (a change of predictions beyond their noise) and on at least half of the folds.
    let beats = |c: &score::Candidate, base_bic: f64, base_cv: f64, base_per: &[f64]| {
        c.delta_bic - base_bic < -settings.bic_threshold
            && base_cv - c.cv_chi2 >= settings.bic_threshold
            && 2 * folds_improved(c, base_per) >= base_per.len()
    };
    let single_ok: Vec<bool> = singles
        .iter()
        .zip(&checks)
        .map(|(c, chk)| {
            beats(c, 0.0, chi0, &chi0_per)
                && chk
                    .as_ref()
                    .is_none_or(|k| k.relevant && k.agree && k.same_kind)
        })
        .collect();
    // A partner in a pair need not beat the nominal alone (a frame offset can be hidden by a
    // large head drag until the head drag is modelled): the pair must beat the single. An
    // elongation partner needs direct stretch evidence that changes the predictions with the
    // same law, and the pair's b must agree with the direct estimate (alone, a fitted b also
    // absorbs part of the other effect).
    let partner_ok: Vec<bool> = checks
        .iter()
        .map(|chk| chk.as_ref().is_none_or(|k| k.relevant && k.same_kind))
        .collect();
    let pair_agrees = |pair: &score::Candidate| -> bool {
        let mut k = 0;
        for e in &pair.effects {
            if let Some(c) = singles
                .iter()
                .position(|c| c.effects[0] == *e)
                .and_then(|i| checks[i].as_ref())
            {
                let z = (pair.params[k] - c.direct_b)
                    / (pair.stderr[k].powi(2) + c.direct_stderr.powi(2))
                        .sqrt()
                        .max(1e-300);
                if z.abs() > settings.agreement_z {
                    return false;
                }
            }
            k += e.n_params();
        }
        true
    };
    let mut order: Vec<usize> = (0..singles.len()).collect();
    order.sort_by(|&a, &b| singles[a].cv_chi2.total_cmp(&singles[b].cv_chi2));
    let best_single = order.iter().copied().find(|&i| single_ok[i]);
    // The floor of χ²: one per residual component when the noise model is right.
    let floor_chi = n_res;
    let mut chosen: Option<score::Candidate> = best_single.map(|i| singles[i].clone());
    if let (Some(i), true) = (best_single, settings.max_effects >= 2) {
        let mut best_pair: Option<score::Candidate> = None;
        for &j in &order {
            let (ei, ej) = (singles[i].effects[0], singles[j].effects[0]);
            if j == i || ei.name() == ej.name() || !partner_ok[j] {
                continue;
            }
            progress("pair");
            let (si, sj) = (&surrogates[i], &surrogates[j]);
            let mut start = singles[i].params.clone();
            start.extend(&singles[j].params);
            let b = position::fit_bounds(&[si, sj], nominal);
            let mut pair = scorer.score(&[si, sj], &b, &start)?;
            // Two system effects act together, not additively: the interaction
            // δ = exact(p) − additive(p), evaluated with the exact model at the fitted
            // parameters, is moved to the data side (the residual is linear in the
            // prediction) and the pair refitted, to a fixed point (three passes).
            if ei.edits_system() && ej.edits_system() {
                for _ in 0..3 {
                    let exact = windows::predict_all(
                        &Augmented::new(nominal, &pair.effects, &pair.params)?,
                        &windows,
                        m,
                    )?;
                    let additive = position::combined_prediction(&base, &[si, sj], &pair.params);
                    let shifted: Vec<windows::Window> = windows
                        .iter()
                        .zip(exact.iter().zip(&additive))
                        .map(|(w, (e, a))| windows::Window {
                            measured: [0, 1, 2].map(|c| w.measured[c] - (e[c] - a[c])),
                            ..w.clone()
                        })
                        .collect();
                    let mut sc = score::Scorer::new(&shifted, &base, trials.len());
                    sc.replicates = settings.interval_replicates;
                    sc.seed = settings.seed;
                    sc.max_iterations = settings.max_iterations;
                    let mut refit = sc.score(&[si, sj], &b, &pair.params)?;
                    // ΔBIC against the nominal on the real data
                    refit.delta_bic = n_res * (refit.chi2.max(1e-300) / chi0.max(1e-300)).ln()
                        + refit.params.len() as f64 * n_res.ln();
                    pair = refit;
                }
            }
            let base = &singles[i];
            let left = (base.cv_chi2 - floor_chi).max(0.0);
            let further = base.cv_chi2 - pair.cv_chi2;
            if beats(&pair, base.delta_bic, base.cv_chi2, &base.cv_chi2_per_fold)
                && further >= settings.pair_min_share * left
                && pair_agrees(&pair)
                && best_pair.as_ref().is_none_or(|b| pair.cv_chi2 < b.cv_chi2)
            {
                best_pair = Some(pair);
            }
        }
        if best_pair.is_some() {
            chosen = best_pair;
        }
    }

    let mimicry = identifiability(nominal, &windows, &base, &surrogates, &singles, &start_for)?;

    // Verdict.
    let g0 = ratio(&cv0);
    let beats_nominal: Vec<bool> = singles
        .iter()
        .map(|c| beats(c, 0.0, chi0, &chi0_per))
        .collect();
    let Verdict {
        effect: effect_name,
        why,
        explained,
        confidence,
        disputed,
    } = verdict(
        settings,
        &singles,
        &checks,
        &single_ok,
        &beats_nominal,
        chosen.as_ref(),
        g0,
        &chi0_per,
        floor_chi,
        n_res,
    );

    // Reported parameters: for elongation the better-determined of the direct and dynamic
    // estimates (they agree, or elongation would not be reported).
    let check_of = |e: Effect| -> Option<&ElongationCheck> {
        singles
            .iter()
            .position(|c| c.effects[0] == e)
            .and_then(|i| checks[i].as_ref())
    };
    let reported_params = |s: &score::Candidate| -> (Vec<f64>, Vec<f64>, Vec<ParameterSource>) {
        let mut p = s.params.clone();
        let mut se = s.stderr.clone();
        let mut src = vec![ParameterSource::Dynamic; p.len()];
        let mut k = 0;
        for e in &s.effects {
            if let Some(c) = check_of(*e)
                && c.agree
                && c.direct_stderr < se[k]
            {
                p[k] = c.direct_b;
                se[k] = c.direct_stderr;
                src[k] = ParameterSource::Direct;
            }
            k += e.n_params();
        }
        (p, se, src)
    };
    let params_of = |s: &score::Candidate| -> Parameters {
        let (p, se, src) = reported_params(s);
        let mut out = Parameters::default();
        let mut k = 0;
        for e in &s.effects {
            match e {
                Effect::ElongationQuadratic => out.kind = Some("quadratic"),
                Effect::ElongationAbsolute => out.kind = Some("absolute"),
                _ => {}
            }
            let domain = e.bounds();
            let check = check_of(*e);
            for (q, name) in e.parameter_names().iter().enumerate() {
                let (lo, hi) = domain[q];
                out.estimates.push(ParameterEstimate {
                    name,
                    value: p[k],
                    ci95: [
                        (p[k] - 1.96 * se[k]).clamp(lo, hi),
                        (p[k] + 1.96 * se[k]).clamp(lo, hi),
                    ],
                    stderr: se[k],
                    source: src[k],
                    at_bound: s.at_bound[k],
                    // the estimate without each log: their spread shows what differs between
                    // logs (gait-dependent bias)
                    folds: s.fold_params.iter().map(|f| f[k]).collect(),
                    direct: check.map(|c| Estimate {
                        value: c.direct_b,
                        stderr: c.direct_stderr,
                    }),
                    dynamic: check.map(|c| Estimate {
                        value: c.dynamic_b,
                        stderr: c.dynamic_stderr,
                    }),
                    agreement_z: check.map(|c| c.z),
                });
                k += 1;
            }
        }
        out
    };
    // Velocity-domain held-out predictions of a candidate: its parameters fitted without
    // each fold (the direct elongation estimate where it is reported).
    let cv_velocity = |s: &score::Candidate| -> Result<Vec<Vec<[f64; 3]>>> {
        let (p_rep, _, src) = reported_params(s);
        folds_frames
            .iter()
            .enumerate()
            .map(|(i, f)| {
                let mut q = s
                    .fold_params
                    .get(i)
                    .cloned()
                    .unwrap_or_else(|| s.params.clone());
                for j in 0..q.len() {
                    if src[j] == ParameterSource::Direct {
                        q[j] = p_rep[j];
                    }
                }
                predict(
                    nominal,
                    &ModelChoice {
                        effects: s.effects.clone(),
                        params: q,
                    },
                    f,
                )
            })
            .collect()
    };
    let single_cv_rmse: Vec<[f64; 3]> = singles
        .iter()
        .map(|s| cv_velocity(s).map(|p| pooled(&p)))
        .collect::<Result<_>>()?;
    let ranking: Vec<RankedEffect> = order
        .iter()
        .map(|&i| {
            let s = &singles[i];
            RankedEffect {
                effect: s.effects[0].name(),
                label: s.effects[0].label(),
                parameters: params_of(s),
                cv_rmse: single_cv_rmse[i],
                cv_rmse_combined: combined(&single_cv_rmse[i]),
                delta_bic: s.delta_bic,
                chi2: s.chi2,
                cv_chi2: s.cv_chi2,
                folds_improved: folds_improved(s, &chi0_per),
                candidate: single_ok[i],
                direct_evidence: checks[i],
            }
        })
        .collect();

    progress("where");
    let worst = (0..3)
        .max_by(|&a, &b| (cv0[a] / floor_mean[a]).total_cmp(&(cv0[b] / floor_mean[b])))
        .unwrap_or(0);
    let where_map = localise(
        nominal,
        &frames,
        &pred0_full(nominal, &frames)?,
        worst,
        settings,
        trials,
    )?;

    let after_model = chosen
        .as_ref()
        .filter(|_| effect_name != "none" && effect_name != "unknown");
    let after_preds: Vec<Vec<[f64; 3]>> = match after_model {
        Some(s) => cv_velocity(s)?,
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
    let trajectories: Vec<Trajectory> = folds_frames
        .iter()
        .enumerate()
        .map(|(i, f)| Trajectory {
            name: f.name.clone(),
            measured: path_of(f, &f.xi),
            nominal: path_of(f, &pred0[i]),
            after: path_of(f, &after_preds[i]),
        })
        .collect();

    let parameters = match (after_model, effect_name.as_str()) {
        (Some(s), name) if name != "unknown" => params_of(s),
        _ => Parameters::default(),
    };
    // Rivals of a single-effect verdict and the gaits that would separate them.
    let mut separating = Vec::new();
    if let Some(s) = after_model.filter(|s| s.effects.len() == 1) {
        let verdict_effect = s.effects[0];
        let (p, _, _) = reported_params(s);
        let verdict_model = Augmented::new(nominal, &[verdict_effect], &p)?;
        let entry = mimicry.iter().find(|e| e.effect == verdict_effect.label());
        for by in entry.into_iter().flat_map(|e| &e.mimicked_by) {
            let share = by.share;
            let params = by.parameters.clone();
            let Some(rival) = ALL_EFFECTS.into_iter().find(|e| by.effect == e.label()) else {
                continue;
            };
            if share < RIVAL_SHARE || params.len() != rival.n_params() {
                continue;
            }
            let rival_model = Augmented::new(nominal, &[rival], &params)?;
            let (gait, difference, separation) =
                separate::separating_gait(&verdict_model, &rival_model, &system0.default_range())?;
            separating.push(separate::Separation {
                effect: verdict_effect,
                rival,
                share,
                gait,
                difference,
                separation,
            });
        }
    }
    let separating_gaits: Vec<SeparatingGait> = separating
        .iter()
        .map(|x| SeparatingGait {
            effect: x.effect.label(),
            rival: x.rival.label(),
            share: x.share,
            gait: x.gait.clone(),
            displacement_difference_per_cycle: [x.difference.x, x.difference.y, x.difference.z],
            separation: x.separation,
            file: format!("separating_gait_{}.toml", x.rival.label()),
        })
        .collect();
    let report = DiagnosisReport {
        effect: effect_name.clone(),
        why,
        parameters,
        confidence,
        ranking,
        where_: where_map,
        gap: Gap {
            before: GapSide {
                rmse: cv0,
                displacement_per_cycle: err(&before_d),
                gap_ratio: g0,
            },
            after: GapSide {
                rmse: cv_after,
                displacement_per_cycle: err(&after_d),
                gap_ratio: ratio(&cv_after),
            },
            shrink,
            explained_fraction_of_excess: explained,
            per_log: folds_frames
                .iter()
                .enumerate()
                .map(|(i, f)| FoldGap {
                    name: f.name.clone(),
                    frames: f.len(),
                    before: Rmse {
                        rmse: rmse(f, &pred0[i]),
                    },
                    after: Rmse {
                        rmse: rmse(f, &after_preds[i]),
                    },
                })
                .collect(),
        },
        partial: match (&chosen, effect_name.as_str()) {
            (Some(s), "unknown") => Some(Partial {
                effects: s.effects.iter().map(|e| e.label()).collect(),
                parameters: params_of(s),
                cv_chi2: s.cv_chi2,
                explained_fraction_of_excess: explained,
            }),
            _ => None,
        },
        noise_floor: NoiseFloorReport {
            rmse: floor_mean,
            per_log: trials
                .iter()
                .zip(&floors)
                .map(|(t, f)| LogNoiseFloor {
                    path: t.path.clone(),
                    marker_sigma_mm: f.marker_sigma_m * 1e3,
                    rmse: f.xi,
                    tau_frames: f.tau_frames,
                })
                .collect(),
        },
        evidence: Evidence {
            stretch_vs_curvature: stretch,
            n_frames: total,
            position_domain: PositionDomain {
                windows: windows.len(),
                window_s: settings.windows.duration_s,
                windows_per_log: window_counts,
                residual_components: n_res,
                nominal_chi2: chi0,
                nominal_chi2_per_fold: chi0_per,
                nominal_chi2_per_component: chi0 / n_res,
                verdict_cv_chi2: chosen.as_ref().map(|c| c.cv_chi2),
            },
            skipped_effects: skipped,
            rig_calibration,
            identifiability: mimicry,
            separating_gaits,
            disputed,
            frames_per_log: trials
                .iter()
                .zip(&frames)
                .map(|(t, f)| LogFrames {
                    path: t.path.clone(),
                    frames_in_log: t.motion.len(),
                    usable_frames: t.motion.n_usable(),
                    frames_in_velocity_fits: f.len(),
                })
                .collect(),
            folds: folds_frames
                .iter()
                .map(|f| FoldInfo {
                    name: f.name.clone(),
                    frames: f.len(),
                    cycles: f.cycles,
                })
                .collect(),
            displacement_per_cycle: DisplacementPerCycle {
                measured,
                nominal: before_d,
                after: after_d,
            },
        },
        nominal: NominalModel {
            system: system0.name().to_string(),
            spec: nominal.clone(),
        },
        trajectories,
        units: "rmse in body lengths/s (v_x/L, v_y/L) and rad/s; displacement per cycle in body lengths and rad",
        settings: SettingsEcho {
            bic_threshold: settings.bic_threshold,
            none_ratio: settings.none_ratio,
            explained_min: settings.explained_min,
            bootstrap: settings.bootstrap,
        },
        replan: None,
    };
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
    let corrected = match after_model {
        Some(s) => {
            let (p, _, _) = reported_params(s);
            Some(effects::apply(nominal, &s.effects, &p)?.0)
        }
        None => None,
    };
    Ok(Diagnosis {
        report,
        corrected,
        held_out,
        separating,
    })
}

/// The verdict of step 6.
struct Verdict {
    /// `none`, `unknown` or the effect names joined by `+`.
    effect: String,
    why: String,
    /// Share of the held-out χ² excess over the floor the chosen candidate removes.
    explained: f64,
    confidence: f64,
    disputed: Vec<Disputed>,
}

/// Step 6, the verdict: the chosen candidate is reported when it explains at least
/// `explained_min` of the excess χ²_cv,0 − χ²_floor, leaves a held-out gap below
/// `lack_of_fit_max` noise units and has no parameter at a bound; otherwise `unknown`, or
/// `none` when nothing was chosen and the gap ratio is below `none_ratio`. Confidence is the
/// BIC weight w = 1 / Σ_k exp(−(ΔBIC_k − ΔBIC_verdict)/2) over the eligible singles and the
/// nominal.
#[allow(clippy::too_many_arguments)]
fn verdict(
    settings: &DiagnoseSettings,
    singles: &[score::Candidate],
    checks: &[Option<ElongationCheck>],
    single_ok: &[bool],
    beats_nominal: &[bool],
    chosen: Option<&score::Candidate>,
    g0: f64,
    chi0_per: &[f64],
    floor_chi: f64,
    n_res: f64,
) -> Verdict {
    let excess0 = (chi0_cv_total(chi0_per) - floor_chi).max(0.0);
    let disputed: Vec<Disputed> = singles
    .iter()
    .zip(checks)
    .enumerate()
    .filter_map(|(i, (c, chk))| {
        let k = chk.as_ref()?;
        (beats_nominal[i] && !(k.relevant && k.agree && k.same_kind)).then(|| {
            Disputed {
                effect: c.effects[0].label(),
                why: if !k.relevant {
                    "the dynamic fit finds it, but the stretch the markers show does not change the predictions"
                } else if !k.same_kind {
                    "the markers' stretch follows the other elongation law"
                } else {
                    "the stretch the markers show disagrees with the dynamic fit beyond their uncertainties"
                },
                direct_b: k.direct_b,
                dynamic_b: k.dynamic_b,
                z: k.z,
            }
        })
    })
    .collect();
    let mut why = String::new();
    let (effect_name, explained) = match chosen {
        None => (
            if g0 < settings.none_ratio && disputed.is_empty() {
                "none".to_string()
            } else {
                "unknown".to_string()
            },
            0.0,
        ),
        Some(s) => {
            let explained = if excess0 > 0.0 {
                ((chi0_cv_total(chi0_per) - s.cv_chi2) / excess0).min(1.0)
            } else {
                1.0
            };
            // A credible explanation leaves the held-out windows near the noise (not a
            // fraction of a large gap), with no parameter pinned at the end of its range.
            let left_rms = (s.cv_chi2 / n_res).sqrt();
            if explained < settings.explained_min
                || left_rms > settings.lack_of_fit_max
                || s.at_bound.iter().any(|b| *b)
            {
                why = if s.at_bound.iter().any(|b| *b) {
                    "the best library effect needs a parameter at the end of its range".into()
                } else if left_rms > settings.lack_of_fit_max {
                    format!(
                        "the best library effect leaves a held-out gap of {left_rms:.1}× the noise"
                    )
                } else {
                    format!(
                        "the best library effect explains only {:.0} % of the gap",
                        100.0 * explained
                    )
                };
                ("unknown".to_string(), explained)
            } else {
                (
                    s.effects
                        .iter()
                        .map(|e| e.name())
                        .collect::<Vec<_>>()
                        .join("+"),
                    explained,
                )
            }
        }
    };
    if why.is_empty() {
        why = match (effect_name.as_str(), chosen) {
        ("none", _) => "no library effect changes the held-out predictions beyond their noise, and the gap is at the noise floor".into(),
        ("unknown", None) if !disputed.is_empty() => "a fit finds an effect that the markers' direct evidence contradicts".into(),
        ("unknown", None) => "no library effect explains the gap, which is above the noise floor".into(),
        (name, _) => format!("{name} improves the held-out predictions beyond their noise (ΔBIC and leave-one-log-out cross-validation in the position domain) and agrees with the direct evidence where there is one"),
    };
    }
    // Confidence: the BIC weight of the verdict among the eligible alternatives and the nominal.
    let eligible: Vec<f64> = singles
        .iter()
        .zip(single_ok)
        .filter(|(_, ok)| **ok)
        .map(|(t, _)| t.delta_bic)
        .collect();
    let confidence = match (chosen, effect_name.as_str()) {
        (Some(s), name) if name != "unknown" => {
            let w: f64 = eligible
                .iter()
                .chain([&0.0])
                .map(|t| (-(t - s.delta_bic) / 2.0).clamp(-700.0, 700.0).exp())
                .sum();
            1.0 / w.max(1.0)
        }
        (_, "none") => {
            let w: f64 = eligible
                .iter()
                .map(|t| (-t / 2.0).clamp(-700.0, 700.0).exp())
                .sum();
            1.0 / (1.0 + w)
        }
        _ => (1.0 - explained).clamp(0.0, 1.0),
    };
    Verdict {
        effect: effect_name,
        why,
        explained,
        confidence,
        disputed,
    }
}

/// Step 5, identifiability: for each fitted effect whose change of the window predictions
/// is a signal (χ² ≥ 1 in noise units), how much of that signal each other effect reproduces
/// when fitted to the effect's predictions on these gaits: share = 1 − χ²_rival / χ²_signal.
fn identifiability(
    nominal: &SystemSpec,
    windows: &[windows::Window],
    base: &[[f64; 3]],
    surrogates: &[Surrogate],
    singles: &[score::Candidate],
    start_for: &dyn Fn(Effect) -> Vec<f64>,
) -> Result<Vec<Mimicry>> {
    let mut out = Vec::new();
    for (i, si) in singles.iter().enumerate() {
        let pi = position::combined_prediction(base, &[&surrogates[i]], &si.params);
        let signal: f64 = windows
            .iter()
            .zip(pi.iter().zip(base))
            .map(|(w, (a, b))| {
                (0..3)
                    .map(|c| ((a[c] - b[c]) / w.sigma[c]).powi(2))
                    .sum::<f64>()
            })
            .sum();
        if signal < 1.0 {
            continue;
        }
        let pseudo: Vec<windows::Window> = windows
            .iter()
            .zip(&pi)
            .map(|(w, p)| windows::Window {
                measured: *p,
                ..w.clone()
            })
            .collect();
        let mut by = Vec::new();
        for (j, sj) in surrogates.iter().enumerate() {
            if j == i || sj.effect().name() == si.effects[0].name() {
                continue;
            }
            let b = position::fit_bounds(&[sj], nominal);
            let f = position::fit_effects(
                &pseudo,
                base,
                &[sj],
                &b,
                &start_for(sj.effect()),
                &|_| true,
                20,
            )?;
            by.push(Mimic {
                effect: sj.effect().label(),
                share: (1.0 - f.chi2 / signal).max(0.0),
                parameters: f.params,
            });
        }
        out.push(Mimicry {
            effect: si.effects[0].label(),
            signal_chi2: signal,
            mimicked_by: by,
        });
    }
    Ok(out)
}

/// Step 0: the logs can be diagnosed together against `nominal` (one rig, as many shape
/// variables as the model). Returns the nominal system.
fn check_trials(nominal: &SystemSpec, trials: &[Trial]) -> Result<geoswim_core::System> {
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
    Ok(system0)
}

/// Step 1: the noise floor of each log — from its markers (bootstrap of the pose smoother's
/// residual) or, without markers, from its velocities.
fn noise_floors(
    trials: &[Trial],
    system0: &geoswim_core::System,
    settings: &DiagnoseSettings,
) -> Result<Vec<NoiseFloor>> {
    trials
        .iter()
        .enumerate()
        .map(|(i, t)| match &t.markers {
            Some(m) => floor::noise_floor(
                m,
                &t.rig,
                &Default::default(),
                Some(system0),
                settings.bootstrap,
                settings.seed + i as u64,
            ),
            None => Ok(floor::floor_from_velocity(&t.motion)),
        })
        .collect::<Result<_>>()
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
) -> Result<WhereMap> {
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
            // Only a difference beyond the estimate's uncertainty (2 se; the model is exact)
            // is a place where the gap lies.
            if gap > 2.0 * se {
                cells.push((a1, a2, gap, se, node.rcond));
                gap_map[i * emp.alpha2.len() + j] = gap;
            }
            let dm = geoswim_core::constraint_curvature(&system, &[a1, a2])?;
            ccf_map[i * emp.alpha2.len() + j] = node.ccf()[worst] - dm[0][worst];
        }
    }
    cells.sort_by(|a, b| b.2.total_cmp(&a.2));
    Ok(WhereMap {
        component: names[worst],
        shape_cells: cells.iter().take(10).map(|c| [c.0, c.1, c.2]).collect(),
        shape_cells_detail: cells
            .iter()
            .take(10)
            .map(|c| GapCell {
                alpha: [c.0, c.1],
                gap: c.2,
                stderr: c.3,
                rcond: c.4,
            })
            .collect(),
        identifiable_cells: identifiable,
        significant_cells: cells.len(),
        cells: emp.nodes.len(),
        phase: peak.map(|b| (b as f64 + 0.5) / bins as f64),
        phase_bins: means,
        harmonics: Harmonics {
            f1: harmonics[0],
            f2: harmonics[1],
            f3: harmonics[2],
        },
        map: GapMap {
            alpha1: emp.alpha1.clone(),
            alpha2: emp.alpha2.clone(),
            connection_gap: gap_map,
            ccf_gap: ccf_map,
        },
    })
}
