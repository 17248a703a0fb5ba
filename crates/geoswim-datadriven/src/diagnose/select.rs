//! Steps 2–4 of the diagnosis: the fits of every effect in the position domain, their direct
//! evidence, and the selection of the model (a single effect, or a pair).
//!
//! A candidate c **beats** its base b when all three hold:
//!
//!   ΔBIC_c − ΔBIC_b < −τ,   χ²_cv,b − χ²_cv,c ≥ τ,   #{folds f: χ²_cv,c,f < χ²_cv,b,f} ≥ F/2,
//!
//! with τ = `bic_threshold` and F folds. A single effect is eligible when it beats the nominal
//! model and, for an elongation law, its direct evidence is relevant, agrees and follows the same
//! law. The best eligible single by held-out χ² is chosen; a second effect joins when the pair
//! beats the single the same way, removes `pair_min_share` of the excess the single left over the
//! floor, and its elongation parameter agrees with the direct estimate.

use geoswim_core::{SystemSpec, Watch};

use super::DiagnoseSettings;
use super::direct::StretchEvidence;
use super::effects::{ALL_EFFECTS, Augmented, Effect};
use super::position::{self, Surrogate};
use super::report::{ElongationCheck, SkippedEffect};
use super::score::{Candidate, Scorer};
use super::windows::{self, Window};
use crate::error::Result;

/// A scorer of the windows against the base prediction with the settings' replicates, seed and
/// iteration limit.
pub(super) fn scorer<'a>(
    windows: &'a [Window],
    base: &'a [[f64; 3]],
    n_trials: usize,
    settings: &DiagnoseSettings,
) -> Scorer<'a> {
    let mut scorer = Scorer::new(windows, base, n_trials);
    scorer.replicates = settings.interval_replicates;
    scorer.seed = settings.seed;
    scorer.max_iterations = settings.max_iterations;
    scorer
}

/// What the selection works on: the nominal model, the position-domain scorer and its
/// nominal χ² (pooled and per fold), and the direct stretch evidence.
pub(super) struct Context<'a> {
    /// The nominal model.
    pub(super) nominal: &'a SystemSpec,
    /// The settings of the diagnosis.
    pub(super) settings: &'a DiagnoseSettings,
    /// The windows and their nominal prediction.
    pub(super) scorer: &'a Scorer<'a>,
    /// The nominal model's χ² on every window.
    pub(super) chi0: f64,
    /// Its held-out χ² per fold.
    pub(super) chi0_per: &'a [f64],
    /// Number of residual components N = 3 × windows.
    pub(super) n_res: f64,
    /// The stretch the markers show against curvature (None without markers).
    pub(super) stretch: &'a Option<StretchEvidence>,
    /// Number of shape variables.
    pub(super) m: usize,
}

impl Context<'_> {
    /// The start of an effect's fit: the direct estimate of b for an elongation law, else the
    /// nominal value, clamped to the search range.
    pub(super) fn start_for(&self, e: Effect) -> Vec<f64> {
        let p = match (e, self.stretch) {
            (Effect::ElongationQuadratic, Some(s)) => vec![s.quadratic.b],
            (Effect::ElongationAbsolute, Some(s)) => vec![s.absolute.b],
            _ => e.nominal(self.nominal),
        };
        p.iter()
            .zip(position::search_range(e, self.nominal))
            .map(|(v, (lo, hi))| v.clamp(lo, hi))
            .collect()
    }

    /// Folds on which `c` has a lower held-out χ² than its base (`base_per`).
    pub(super) fn folds_improved(&self, c: &Candidate, base_per: &[f64]) -> usize {
        c.cv_chi2_per_fold
            .iter()
            .zip(base_per)
            .filter(|(a, b)| a < b)
            .count()
    }

    /// Whether `c` beats a base of ΔBIC `base_bic`, held-out χ² `base_cv` and per-fold χ²
    /// `base_per` (module documentation).
    pub(super) fn beats(
        &self,
        c: &Candidate,
        base_bic: f64,
        base_cv: f64,
        base_per: &[f64],
    ) -> bool {
        let tau = self.settings.bic_threshold;
        c.delta_bic - base_bic < -tau
            && base_cv - c.cv_chi2 >= tau
            && 2 * self.folds_improved(c, base_per) >= base_per.len()
    }

    /// Whether `c` beats the nominal model.
    pub(super) fn beats_nominal(&self, c: &Candidate) -> bool {
        self.beats(c, 0.0, self.chi0, self.chi0_per)
    }
}

/// The surrogates of every effect that applies to the nominal system, and the effects that do
/// not apply with the reason.
pub(super) fn surrogates(
    nominal: &SystemSpec,
    system_name: &str,
    windows: &[Window],
    m: usize,
    watch: &Watch<'_>,
) -> Result<(Vec<Surrogate>, Vec<SkippedEffect>)> {
    let mut surrogates = Vec::new();
    let mut skipped = Vec::new();
    for e in ALL_EFFECTS {
        watch.stage(e.label())?;
        match Surrogate::build(e, nominal, windows, m)? {
            Some(s) => surrogates.push(s),
            None => skipped.push(SkippedEffect {
                effect: e.label(),
                why: format!("does not apply to the nominal system '{system_name}'"),
            }),
        }
    }
    Ok((surrogates, skipped))
}

/// Step 2: every effect fitted alone, in the order of `surrogates`.
pub(super) fn fit_singles(ctx: &Context<'_>, surrogates: &[Surrogate]) -> Result<Vec<Candidate>> {
    surrogates
        .iter()
        .map(|s| {
            let b = position::fit_bounds(&[s], ctx.nominal);
            ctx.scorer.score(&[s], &b, &ctx.start_for(s.effect()))
        })
        .collect()
}

/// Step 3: the direct evidence against the dynamic fit `c` of an elongation law (None for
/// other effects or without markers): the model with the direct b scored on the windows
/// (relevant when it beats the nominal by ΔBIC and χ² and on half of the folds), and
/// z = (b_dyn − b_dir) / √(se_dyn² + se_dir²).
pub(super) fn elongation_check(
    ctx: &Context<'_>,
    surrogates: &[Surrogate],
    c: &Candidate,
) -> Option<ElongationCheck> {
    let e = c.effects[0];
    let s = ctx.stretch.as_ref()?;
    let law = match e {
        Effect::ElongationQuadratic => &s.quadratic,
        Effect::ElongationAbsolute => &s.absolute,
        _ => return None,
    };
    let sur = surrogates.iter().find(|q| q.effect() == e)?;
    let (chi_fixed, per_fixed) = ctx.scorer.fixed(&[sur], &[law.b]);
    let n_res = ctx.n_res;
    let bic_fixed = n_res * (chi_fixed.max(1e-300) / ctx.chi0.max(1e-300)).ln() + n_res.ln();
    let folds_better = per_fixed
        .iter()
        .zip(ctx.chi0_per)
        .filter(|(a, b)| a < b)
        .count();
    let tau = ctx.settings.bic_threshold;
    let relevant =
        bic_fixed < -tau && ctx.chi0 - chi_fixed >= tau && 2 * folds_better >= per_fixed.len();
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
        agree: z.abs() <= ctx.settings.agreement_z,
        relevant,
        same_kind,
        delta_bic_direct: bic_fixed,
    })
}

/// The fitted singles and what the selection made of them.
pub(super) struct Selection {
    /// Every effect fitted alone (order of the surrogates).
    pub(super) singles: Vec<Candidate>,
    /// The direct evidence of each single (elongation laws with markers).
    pub(super) checks: Vec<Option<ElongationCheck>>,
    /// Whether each single is eligible (beats the nominal, direct evidence consistent).
    pub(super) single_ok: Vec<bool>,
    /// Whether each single beats the nominal model.
    pub(super) beats_nominal: Vec<bool>,
    /// Indices of the singles by held-out χ², best first.
    pub(super) order: Vec<usize>,
    /// The chosen model: the best eligible single, or a pair that beats it.
    pub(super) chosen: Option<Candidate>,
}

impl Selection {
    /// The direct evidence of effect `e`'s single fit.
    pub(super) fn check_of(&self, e: Effect) -> Option<&ElongationCheck> {
        self.singles
            .iter()
            .position(|c| c.effects[0] == e)
            .and_then(|i| self.checks[i].as_ref())
    }
}

/// Steps 2–4: fits every single, checks it against the direct evidence and chooses the model
/// (module documentation). `base` is the nominal window prediction.
pub(super) fn select(
    ctx: &Context<'_>,
    surrogates: &[Surrogate],
    windows: &[Window],
    base: &[[f64; 3]],
    n_trials: usize,
    watch: &Watch<'_>,
) -> Result<Selection> {
    let singles = fit_singles(ctx, surrogates)?;
    let checks: Vec<Option<ElongationCheck>> = singles
        .iter()
        .map(|c| elongation_check(ctx, surrogates, c))
        .collect();
    let beats_nominal: Vec<bool> = singles.iter().map(|c| ctx.beats_nominal(c)).collect();
    let single_ok: Vec<bool> = beats_nominal
        .iter()
        .zip(&checks)
        .map(|(&beats, chk)| {
            beats
                && chk
                    .as_ref()
                    .is_none_or(|k| k.relevant && k.agree && k.same_kind)
        })
        .collect();
    let mut order: Vec<usize> = (0..singles.len()).collect();
    order.sort_by(|&a, &b| singles[a].cv_chi2.total_cmp(&singles[b].cv_chi2));
    let best_single = order.iter().copied().find(|&i| single_ok[i]);
    let mut selection = Selection {
        chosen: best_single.map(|i| singles[i].clone()),
        singles,
        checks,
        single_ok,
        beats_nominal,
        order,
    };
    if let (Some(i), true) = (best_single, ctx.settings.max_effects >= 2)
        && let Some(pair) = best_pair(
            ctx, surrogates, windows, base, n_trials, &selection, i, watch,
        )?
    {
        selection.chosen = Some(pair);
    }
    Ok(selection)
}

/// Step 4, the second effect: the pair of single `i` with a partner that beats the single
/// (module documentation) with the lowest held-out χ², if any.
///
/// A partner need not beat the nominal alone (a frame offset can be hidden by a large head
/// drag until the head drag is modelled). An elongation partner needs direct stretch evidence
/// that changes the predictions with the same law, and the pair's b must agree with the direct
/// estimate (alone, a fitted b also absorbs part of the other effect). Two system effects act
/// together, not additively: the interaction δ = exact(p) − additive(p), evaluated with the
/// exact model at the fitted parameters, is moved to the data side (the residual is linear in
/// the prediction) and the pair refitted, to a fixed point (three passes).
#[allow(clippy::too_many_arguments)]
fn best_pair(
    ctx: &Context<'_>,
    surrogates: &[Surrogate],
    windows: &[Window],
    base: &[[f64; 3]],
    n_trials: usize,
    sel: &Selection,
    i: usize,
    watch: &Watch<'_>,
) -> Result<Option<Candidate>> {
    let singles = &sel.singles;
    let partner_ok: Vec<bool> = sel
        .checks
        .iter()
        .map(|chk| chk.as_ref().is_none_or(|k| k.relevant && k.same_kind))
        .collect();
    let pair_agrees = |pair: &Candidate| -> bool {
        let mut k = 0;
        for e in &pair.effects {
            if let Some(c) = sel.check_of(*e) {
                let z = (pair.params[k] - c.direct_b)
                    / (pair.stderr[k].powi(2) + c.direct_stderr.powi(2))
                        .sqrt()
                        .max(1e-300);
                if z.abs() > ctx.settings.agreement_z {
                    return false;
                }
            }
            k += e.n_params();
        }
        true
    };
    let m = ctx.m;
    let n_res = ctx.n_res;
    // The floor of χ²: one per residual component when the noise model is right.
    let floor_chi = n_res;
    let mut best: Option<Candidate> = None;
    for &j in &sel.order {
        let (ei, ej) = (singles[i].effects[0], singles[j].effects[0]);
        if j == i || ei.name() == ej.name() || !partner_ok[j] {
            continue;
        }
        watch.stage("pair")?;
        let (si, sj) = (&surrogates[i], &surrogates[j]);
        let mut start = singles[i].params.clone();
        start.extend(&singles[j].params);
        let b = position::fit_bounds(&[si, sj], ctx.nominal);
        let mut pair = ctx.scorer.score(&[si, sj], &b, &start)?;
        if ei.edits_system() && ej.edits_system() {
            for _ in 0..3 {
                let exact = windows::predict_all(
                    &Augmented::new(ctx.nominal, &pair.effects, &pair.params)?,
                    windows,
                    m,
                )?;
                let additive = position::combined_prediction(base, &[si, sj], &pair.params);
                let shifted: Vec<Window> = windows
                    .iter()
                    .zip(exact.iter().zip(&additive))
                    .map(|(w, (e, a))| Window {
                        measured: [0, 1, 2].map(|c| w.measured[c] - (e[c] - a[c])),
                        ..w.clone()
                    })
                    .collect();
                let sc = scorer(&shifted, base, n_trials, ctx.settings);
                let mut refit = sc.score(&[si, sj], &b, &pair.params)?;
                // ΔBIC against the nominal on the real data
                refit.delta_bic = n_res * (refit.chi2.max(1e-300) / ctx.chi0.max(1e-300)).ln()
                    + refit.params.len() as f64 * n_res.ln();
                pair = refit;
            }
        }
        let single = &singles[i];
        let left = (single.cv_chi2 - floor_chi).max(0.0);
        let further = single.cv_chi2 - pair.cv_chi2;
        if ctx.beats(
            &pair,
            single.delta_bic,
            single.cv_chi2,
            &single.cv_chi2_per_fold,
        ) && further >= ctx.settings.pair_min_share * left
            && pair_agrees(&pair)
            && best.as_ref().is_none_or(|b| pair.cv_chi2 < b.cv_chi2)
        {
            best = Some(pair);
        }
    }
    Ok(best)
}
