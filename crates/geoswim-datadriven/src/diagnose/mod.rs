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

mod estimates;
mod select;
mod velocity;
mod verdict;
mod where_map;

use geoswim_core::{Event, Flow, Observer, SystemSpec, Watch};

use crate::error::{Error, Result};
use crate::trial::Trial;
use effects::{ALL_EFFECTS, Augmented};
use floor::NoiseFloor;
pub use report::DiagnosisReport;
use report::*;
use velocity::VelocityDomain;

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
    let m = geoswim_core::System::new(nominal.clone())?.n_shapes();
    if m != 2 && diagnosis.corrected.is_some() {
        diagnosis.report.replan = Some(ReplanReport::Skipped {
            skipped: format!(
                "re-planning optimises in the minimum-perturbation coordinates of 2 shape \
                 variables; this system has {m} (optimise corrected_system.toml with \
                 `geoswim optimize`, which works in the body frame for any m)"
            ),
        });
        return Ok(None);
    }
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
    let observer = |e: Event<'_>| {
        if let Event::Stage(step) = e {
            progress(step);
        }
        Flow::Continue
    };
    diagnose_observed(nominal, trials, settings, &observer)
}

/// As [`diagnose`], reporting each step to `observer` as an [`Event::Stage`]; a
/// [`Flow::Stop`] ends it at the next step with [`geoswim_core::Error::Cancelled`]. The steps of the
/// module documentation, in order: `check_trials`, rig calibration, `noise_floors`, the
/// velocity domain (`velocity::VelocityDomain`), the position-domain windows, the fits and
/// the selection (`select::select`), identifiability and the verdict (`verdict`), where
/// (`where_map::localise`) and how far (the held-out velocities before and after).
pub fn diagnose_observed(
    nominal: &SystemSpec,
    trials: &[Trial],
    settings: &DiagnoseSettings,
    observer: &dyn Observer,
) -> Result<Diagnosis> {
    let watch = Watch::new(observer, 0);
    let progress = |step: &str| watch.stage(step);
    let system0 = check_trials(nominal, trials)?;
    // The rig's marker spans, calibrated so that the stretch at zero curvature is 1.
    progress("rig calibration")?;
    let calibrated = calibrate::self_calibrate(trials, nominal.base_frame)?;
    let rig_calibration = calibrated.calibration;
    let trials: &[Trial] = &calibrated.trials;
    progress("noise floor")?;
    let floors = noise_floors(trials, &system0, settings)?;
    let velocity = VelocityDomain::new(nominal, trials, &floors, settings)?;

    // The position domain: windows, the nominal prediction, the direct stretch evidence.
    progress("windows")?;
    let m = system0.n_shapes();
    let (windows, window_counts) = position_windows(trials, &system0, settings)?;
    let base = windows::predict_all(&Augmented::new(nominal, &[], &[])?, &windows, m)?;
    let scorer = select::scorer(&windows, &base, trials.len(), settings);
    let (chi0, chi0_per) = scorer.nominal();
    let n_res = scorer.n();
    let stretch = direct::stretch_evidence(trials, settings.seed);
    let ctx = select::Context {
        nominal,
        settings,
        scorer: &scorer,
        chi0,
        chi0_per: &chi0_per,
        n_res,
        stretch: &stretch,
        m,
    };

    // Fits of every effect that applies to the system, and the model chosen from them.
    let (surrogates, skipped) = select::surrogates(nominal, &system0.name(), &windows, m, &watch)?;
    let selection = select::select(&ctx, &surrogates, &windows, &base, trials.len(), &watch)?;
    let singles = &selection.singles;
    let chosen = selection.chosen.as_ref();
    let mimicry = verdict::identifiability(nominal, &windows, &base, &surrogates, singles, &|e| {
        ctx.start_for(e)
    })?;

    // Verdict. The floor of χ²: one per residual component when the noise model is right.
    let g0 = velocity.ratio(&velocity.cv0);
    let verdict::Verdict {
        effect: effect_name,
        why,
        explained,
        confidence,
        disputed,
    } = verdict::verdict(settings, &selection, g0, &chi0_per, n_res, n_res);

    let single_cv_rmse: Vec<[f64; 3]> = singles
        .iter()
        .map(|s| {
            selection
                .held_out_velocity(nominal, &velocity, s)
                .map(|p| velocity.pooled(&p))
        })
        .collect::<Result<_>>()?;
    let ranking: Vec<RankedEffect> = selection
        .order
        .iter()
        .map(|&i| {
            let s = &singles[i];
            RankedEffect {
                effect: s.effects[0].name(),
                label: s.effects[0].label(),
                parameters: selection.parameters_of(s),
                cv_rmse: single_cv_rmse[i],
                cv_rmse_combined: velocity::combined(&single_cv_rmse[i]),
                delta_bic: s.delta_bic,
                chi2: s.chi2,
                cv_chi2: s.cv_chi2,
                folds_improved: ctx.folds_improved(s, &chi0_per),
                candidate: selection.single_ok[i],
                direct_evidence: selection.checks[i],
            }
        })
        .collect();

    progress("where")?;
    let where_map = where_map::localise(
        nominal,
        &velocity.frames,
        &velocity::nominal_predictions(nominal, &velocity.frames)?,
        velocity.worst_component(),
        settings,
        trials,
    )?;

    // How far: the held-out velocities of the verdict's model against the nominal's.
    let after_model = chosen.filter(|_| effect_name != "none" && effect_name != "unknown");
    let after_preds: Vec<Vec<[f64; 3]>> = match after_model {
        Some(s) => selection.held_out_velocity(nominal, &velocity, s)?,
        None => velocity.pred0.clone(),
    };
    let cv0 = velocity.cv0;
    let cv_after = velocity.pooled(&after_preds);
    let measured = velocity.measured_displacements();
    let before_d = velocity.displacements(&velocity.pred0);
    let after_d = velocity.displacements(&after_preds);
    let shrink = 1.0 - velocity::combined(&cv_after) / velocity::combined(&cv0);
    let trajectories = velocity.trajectories(&after_preds);

    let parameters = match (after_model, effect_name.as_str()) {
        (Some(s), name) if name != "unknown" => selection.parameters_of(s),
        _ => Parameters::default(),
    };
    let mut skipped_steps = Vec::new();
    if m != 2 && where_map.identifiable_cells == 0 {
        skipped_steps.push(SkippedStep {
            step: "where (shape cells)",
            why: format!(
                "no node of the {}^{m} grid is identifiable: near no node do the shape paths span \
                 all {m} directions (the smooth fit's support: rcond of the nearby 0.2 s chords \
                 ≥ ½); the recorded gaits pass each region of shape space in too few \
                 directions, so only the phase and the component say where the gap lies",
                where_map.nd.as_ref().map_or(0, |n| n.nodes_per_axis)
            ),
        });
    }
    let separating = match after_model.filter(|s| s.effects.len() == 1) {
        Some(_) if m < 2 => {
            skipped_steps.push(SkippedStep {
                step: "separating gaits",
                why: "one shape variable has no loop: every gait is reciprocal, so no gait \
                      separates two effects by its net motion"
                    .into(),
            });
            Vec::new()
        }
        Some(s) => separating_gaits(nominal, &system0, &selection, s, &mimicry)?,
        None => Vec::new(),
    };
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
    let folds_frames = &velocity.folds;
    let pred0 = &velocity.pred0;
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
                displacement_per_cycle: velocity::displacement_error(&before_d, &measured),
                gap_ratio: g0,
            },
            after: GapSide {
                rmse: cv_after,
                displacement_per_cycle: velocity::displacement_error(&after_d, &measured),
                gap_ratio: velocity.ratio(&cv_after),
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
                        rmse: velocity::rmse(f, &pred0[i]),
                    },
                    after: Rmse {
                        rmse: velocity::rmse(f, &after_preds[i]),
                    },
                })
                .collect(),
        },
        partial: match (chosen, effect_name.as_str()) {
            (Some(s), "unknown") => Some(Partial {
                effects: s.effects.iter().map(|e| e.label()).collect(),
                parameters: selection.parameters_of(s),
                cv_chi2: s.cv_chi2,
                explained_fraction_of_excess: explained,
            }),
            _ => None,
        },
        noise_floor: NoiseFloorReport {
            rmse: velocity.floor_mean,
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
            n_frames: velocity.total,
            position_domain: PositionDomain {
                windows: windows.len(),
                window_s: settings.windows.duration_s,
                windows_per_log: window_counts,
                residual_components: n_res,
                nominal_chi2: chi0,
                nominal_chi2_per_fold: chi0_per.clone(),
                nominal_chi2_per_component: chi0 / n_res,
                verdict_cv_chi2: chosen.map(|c| c.cv_chi2),
            },
            skipped_effects: skipped,
            skipped_steps,
            rig_calibration,
            identifiability: mimicry,
            separating_gaits,
            disputed,
            frames_per_log: trials
                .iter()
                .zip(&velocity.frames)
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
            let (p, _, _) = selection.reported_params(s);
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

/// The position-domain windows of every log ([`windows::windows_of`]) and their number per
/// log. Err when there are fewer than 10 in all.
fn position_windows(
    trials: &[Trial],
    system0: &geoswim_core::System,
    settings: &DiagnoseSettings,
) -> Result<(Vec<windows::Window>, Vec<usize>)> {
    let mut all = Vec::new();
    let mut counts = Vec::new();
    for (i, t) in trials.iter().enumerate() {
        let w = windows::windows_of(t, i, system0, &settings.windows)?;
        counts.push(w.len());
        all.extend(w);
    }
    if all.len() < 10 {
        return Err(Error::data(
            "logs",
            format!(
                "{} windows of {} s without a marker gap in all: too few to fit effects (need 10)",
                all.len(),
                settings.windows.duration_s
            ),
        ));
    }
    Ok((all, counts))
}

/// Rivals of a single-effect verdict `s` (a share ≥ [`RIVAL_SHARE`] of its signal on the
/// recorded gaits, from the identifiability step) and the gait that would separate each
/// ([`separate::separating_gait`]).
fn separating_gaits(
    nominal: &SystemSpec,
    system0: &geoswim_core::System,
    selection: &select::Selection,
    s: &score::Candidate,
    mimicry: &[Mimicry],
) -> Result<Vec<separate::Separation>> {
    let mut separating = Vec::new();
    let verdict_effect = s.effects[0];
    let (p, _, _) = selection.reported_params(s);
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
    Ok(separating)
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
