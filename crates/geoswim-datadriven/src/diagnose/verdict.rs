//! Steps 5 and 6 of the diagnosis: identifiability (how much of each effect's signal another
//! effect reproduces on the recorded gaits) and the verdict.

use geoswim_core::SystemSpec;

use super::DiagnoseSettings;
use super::effects::Effect;
use super::position::{self, Surrogate};
use super::report::{Disputed, Mimic, Mimicry};
use super::score::Candidate;
use super::select::Selection;
use super::velocity::chi0_cv_total;
use super::windows;
use crate::error::Result;

/// The verdict of step 6.
pub(super) struct Verdict {
    /// `none`, `unknown` or the effect names joined by `+`.
    pub(super) effect: String,
    pub(super) why: String,
    /// Share of the held-out χ² excess over the floor the chosen candidate removes.
    pub(super) explained: f64,
    pub(super) confidence: f64,
    pub(super) disputed: Vec<Disputed>,
}

/// Step 6, the verdict: the chosen candidate is reported when it explains at least
/// `explained_min` of the excess χ²_cv,0 − χ²_floor, leaves a held-out gap below
/// `lack_of_fit_max` noise units and has no parameter at a bound; otherwise `unknown`, or
/// `none` when nothing was chosen and the gap ratio is below `none_ratio`. Confidence is the
/// BIC weight w = 1 / Σ_k exp(−(ΔBIC_k − ΔBIC_verdict)/2) over the eligible singles and the
/// nominal.
pub(super) fn verdict(
    settings: &DiagnoseSettings,
    selection: &Selection,
    g0: f64,
    chi0_per: &[f64],
    floor_chi: f64,
    n_res: f64,
) -> Verdict {
    let (singles, checks) = (&selection.singles, &selection.checks);
    let (single_ok, beats_nominal) = (&selection.single_ok, &selection.beats_nominal);
    let chosen = selection.chosen.as_ref();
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
pub(super) fn identifiability(
    nominal: &SystemSpec,
    windows: &[windows::Window],
    base: &[[f64; 3]],
    surrogates: &[Surrogate],
    singles: &[Candidate],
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
