//! The reported parameters of a chosen model and its held-out body velocities (step 5, how
//! far the gap shrinks).
//!
//! For an elongation law the reported b is the better-determined of the direct estimate (the
//! markers' stretch against curvature) and the dynamic one (the position-domain fit): they
//! agree, or the law would not be chosen. The interval is value ± 1.96 se, clamped to the
//! parameter's domain; `folds` are the estimates without each log.

use geoswim_core::SystemSpec;

use super::effects::Effect;
use super::report::{Estimate, ParameterEstimate, ParameterSource, Parameters};
use super::score::Candidate;
use super::select::Selection;
use super::velocity::{ModelChoice, VelocityDomain, predict};
use crate::error::Result;

impl Selection {
    /// The reported value, standard error and source of each parameter of `s`.
    pub(super) fn reported_params(
        &self,
        s: &Candidate,
    ) -> (Vec<f64>, Vec<f64>, Vec<ParameterSource>) {
        let mut p = s.params.clone();
        let mut se = s.stderr.clone();
        let mut src = vec![ParameterSource::Dynamic; p.len()];
        let mut k = 0;
        for e in &s.effects {
            if let Some(c) = self.check_of(*e)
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
    }

    /// The parameters of `s` as reported (module documentation).
    pub(super) fn parameters_of(&self, s: &Candidate) -> Parameters {
        let (p, se, src) = self.reported_params(s);
        let mut out = Parameters::default();
        let mut k = 0;
        for e in &s.effects {
            match e {
                Effect::ElongationQuadratic => out.kind = Some("quadratic"),
                Effect::ElongationAbsolute => out.kind = Some("absolute"),
                _ => {}
            }
            let domain = e.bounds();
            let check = self.check_of(*e);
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
    }

    /// Velocity-domain held-out predictions of `s` on every fold: its parameters fitted
    /// without the fold (the direct elongation estimate where that is reported),
    /// ξ̂ = −A(α; θ₋f) α̇.
    pub(super) fn held_out_velocity(
        &self,
        nominal: &SystemSpec,
        velocity: &VelocityDomain,
        s: &Candidate,
    ) -> Result<Vec<Vec<[f64; 3]>>> {
        let (p_rep, _, src) = self.reported_params(s);
        velocity
            .folds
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
    }
}
