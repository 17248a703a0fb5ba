//! Minimum-perturbation (optimal) coordinates of the empirical connection, with standard errors
//! (issue 13 item 3; thesis figs 4.6–4.7).
//!
//! The optimal coordinates β(α) of a connection A are the minimisers of ∫|A_opt|² dα over a
//! rectangle, A_opt = Ad_{β⁻¹} A − J_β ([`geoswim_core::OptimalCoordinates`]); their CCF is
//! DA_opt = −(∂A_opt,2/∂α₁ − ∂A_opt,1/∂α₂) + [A_opt,1, A_opt,2]. Here A is the smooth fit on the
//! largest rectangle of supported cells ([`EmpiricalField::supported_rectangle`]).
//!
//! **Uncertainty (parametric bootstrap).** The construction is not linear in A (the translation
//! problem couples β_x, β_y through A_θ, and A_opt rotates by β_θ), so the standard errors come
//! from B draws of the coefficients from their block-sandwich sampling distribution,
//!
//!   c⁽ᵇ⁾_i = ĉ_i + S_i z⁽ᵇ⁾_i,   S_i S_iᵀ = Cov ĉ_i,   z ~ N(0, I),
//!
//! each giving a connection A⁽ᵇ⁾, its own optimal coordinates β⁽ᵇ⁾ on the same rectangle and
//! the same finite-element grid, and A_opt⁽ᵇ⁾, DA_opt⁽ᵇ⁾, β⁽ᵇ⁾ at the grid nodes; the standard
//! error of each entry is the sample standard deviation over the draws,
//! se = √(Σ_b (v⁽ᵇ⁾ − v̄)² / (B − 1)). The central values are those of the fit itself (ĉ). The
//! body-coordinate CCF's bootstrap standard error is computed from the same draws
//! (`ccf_body_stderr_bootstrap`): a check of the delta-method standard error of
//! [`EmpiricalField::value`], which it must agree with where the bracket is small.

use std::sync::Arc;

use geoswim_core::optimal::FiniteElements;
use geoswim_core::{OptimalCoordinates, ShapeField};
use nalgebra::DVector;
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use serde::Serialize;

use super::EmpiricalField;
use crate::error::{Error, Result};

/// Settings of [`optimal_with_uncertainty`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OptimalSettings {
    /// Nodes per axis of the finite-element grid of β.
    pub fe_nodes: usize,
    /// Bootstrap draws B.
    pub draws: usize,
    /// Seed of the draws (the result is reproducible).
    pub seed: u64,
    /// The rectangle β is solved on (None: the largest rectangle of supported cells). It must
    /// lie inside the support.
    pub domain: Option<[(f64, f64); 2]>,
}

impl Default for OptimalSettings {
    /// 21 finite-element nodes per axis, 48 draws, seed 13, the largest supported rectangle.
    fn default() -> Self {
        OptimalSettings {
            fe_nodes: 21,
            draws: 48,
            seed: 13,
            domain: None,
        }
    }
}

/// The empirical connection and its CCF in optimal coordinates on the nodes of a grid, with
/// bootstrap standard errors (entries outside the rectangle are NaN).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EmpiricalOptimal {
    /// Grid nodes along α₁.
    pub alpha1: Vec<f64>,
    /// Grid nodes along α₂.
    pub alpha2: Vec<f64>,
    /// The rectangle β is solved on: the largest one of supported cells.
    pub domain: [(f64, f64); 2],
    /// The shape where β is the identity.
    pub reference: [f64; 2],
    /// Settings used.
    pub settings: OptimalSettings,
    /// Draws that entered the standard errors (a draw whose β cannot be solved is left out).
    pub draws_used: usize,
    /// Whether node q = i·n₂ + j lies in the rectangle (and inside the support).
    pub inside: Vec<bool>,
    /// A_opt (3 × 2) per node.
    pub a: Vec<[[f64; 2]; 3]>,
    /// Bootstrap standard error of A_opt.
    pub a_stderr: Vec<[[f64; 2]; 3]>,
    /// DA_opt per node.
    pub ccf: Vec<[f64; 3]>,
    /// Bootstrap standard error of DA_opt.
    pub ccf_stderr: Vec<[f64; 3]>,
    /// β = (β_x, β_y, β_θ) per node.
    pub beta: Vec<[f64; 3]>,
    /// Bootstrap standard error of β.
    pub beta_stderr: Vec<[f64; 3]>,
    /// Bootstrap standard error of the body-coordinate DA (a check of the delta method).
    pub ccf_body_stderr_bootstrap: Vec<[f64; 3]>,
}

impl EmpiricalOptimal {
    /// Number of nodes inside the rectangle.
    pub fn n_inside(&self) -> usize {
        self.inside.iter().filter(|b| **b).count()
    }
}

/// One standard normal number (Box–Muller; 1 − U keeps the logarithm finite).
pub(crate) fn standard_normal(rng: &mut StdRng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Values of one connection at the nodes inside: (A_opt, DA_opt, β, DA body).
type NodeValues = Vec<([[f64; 2]; 3], [f64; 3], [f64; 3], [f64; 3])>;

/// One node's (A_opt, DA_opt, β as (x, y, θ), body DA).
fn node_value(
    a: impl Fn(usize, usize) -> f64,
    d: [f64; 3],
    beta: &nalgebra::Isometry2<f64>,
    body: [f64; 3],
) -> ([[f64; 2]; 3], [f64; 3], [f64; 3], [f64; 3]) {
    let v = beta.translation.vector;
    (
        [0, 1, 2].map(|r| [a(r, 0), a(r, 1)]),
        d,
        [v[0], v[1], beta.rotation.angle()],
        body,
    )
}

fn node_values(
    field: &EmpiricalField,
    oc: &OptimalCoordinates,
    nodes: &[[f64; 2]],
) -> Result<NodeValues> {
    nodes
        .iter()
        .map(|&alpha| {
            let a = oc.connection(&alpha)?;
            let d = oc.ccf(&alpha)?;
            let (pose, _) = oc.beta(&alpha)?;
            let body = field.ccf_value(alpha)?;
            Ok(node_value(
                |r, c| a[(r, c)],
                [d[0], d[1], d[2]],
                &pose,
                body,
            ))
        })
        .collect()
}

/// [`node_values`] of one bootstrap draw, with DA_opt from the gauge covariance of the CCF,
///
///   DA_opt(α) = Ad_{β(α)⁻¹} DA(α),
///
/// exact for A_opt = Ad_{β⁻¹} A − J_β with J_β the spline's exact Jacobian (the flat part J_β
/// has no curvature), instead of [`OptimalCoordinates::ccf`]'s fourth-order differences of
/// A_opt (eight more evaluations of A and β per node; the two agree to the differences'
/// truncation error, `draw_ccf_is_the_covariant_ccf`). A_opt, β and DA are
/// [`node_values`]'s, bit for bit.
fn draw_values(
    field: &EmpiricalField,
    oc: &OptimalCoordinates,
    nodes: &[[f64; 2]],
) -> Result<NodeValues> {
    nodes
        .iter()
        .map(|&alpha| {
            let (pose, j) = oc.beta(&alpha)?;
            let ad = geoswim_core::se2::adjoint(&pose.inverse());
            let a = ad * field.connection(&alpha)? - j;
            let body = field.ccf_value(alpha)?;
            let d = ad * nalgebra::Vector3::new(body[0], body[1], body[2]);
            Ok(node_value(
                |r, c| a[(r, c)],
                [d[0], d[1], d[2]],
                &pose,
                body,
            ))
        })
        .collect()
}

/// A_opt, DA_opt and β of the empirical field `field` on the nodes `alpha1` × `alpha2`, with
/// bootstrap standard errors (module documentation). Err when no rectangle of the grid is
/// supported or the settings are out of range.
pub fn optimal_with_uncertainty(
    field: &EmpiricalField,
    settings: &OptimalSettings,
) -> Result<EmpiricalOptimal> {
    if settings.draws < 8 || settings.fe_nodes < 3 {
        return Err(Error::invalid(
            "optimal settings",
            format!(
                "need at least 8 draws and 3 finite-element nodes, got {} and {}",
                settings.draws, settings.fe_nodes
            ),
        ));
    }
    let Some(domain) = settings.domain.or_else(|| field.supported_rectangle()) else {
        return Err(Error::data(
            "support",
            format!(
                "no rectangle of the grid is supported, so the data have no optimal coordinates: {}",
                field.describe_support()
            ),
        ));
    };
    let (alpha1, alpha2) = field.grid();
    let (alpha1, alpha2) = (alpha1.to_vec(), alpha2.to_vec());
    let tol = 1e-9 * (1.0 + domain[0].1.abs().max(domain[1].1.abs()));
    let within = |x: f64, (lo, hi): (f64, f64)| x >= lo - tol && x <= hi + tol;
    let mut inside = Vec::with_capacity(alpha1.len() * alpha2.len());
    let mut nodes = Vec::new();
    for &a1 in &alpha1 {
        for &a2 in &alpha2 {
            let ok = within(a1, domain[0]) && within(a2, domain[1]) && field.inside([a1, a2]);
            inside.push(ok);
            if ok {
                nodes.push([a1, a2]);
            }
        }
    }
    let ranges = [domain[0], domain[1]];
    // One copy of each draw's field, shared with its coordinates (a field holds its fit's
    // covariances: 3 p² numbers).
    // The finite elements' grid-only parts (the rotation's factor, the translation's pattern),
    // shared by the centre and every draw.
    let elements = FiniteElements::new(settings.fe_nodes, &ranges)?;
    let build = |f: EmpiricalField| -> Result<(Arc<EmpiricalField>, OptimalCoordinates)> {
        let f = Arc::new(f);
        let shared: Arc<dyn ShapeField> = f.clone();
        let oc = OptimalCoordinates::from_field_on(shared, &elements)?;
        Ok((f, oc))
    };
    let (f0, oc0) = build(field.clone())?;
    let centre = node_values(&f0, &oc0, &nodes)?;
    let smooth = field.smooth();
    let roots = smooth.covariance_root();
    let p = smooth.n_coefficients();
    let (g1, g2) = field.grid();
    let supported: Vec<bool> = (0..g1.len())
        .flat_map(|i| (0..g2.len()).map(move |j| (i, j)))
        .map(|(i, j)| field.node_supported(i, j))
        .collect();
    let draws: Vec<Option<NodeValues>> = (0..settings.draws)
        .into_par_iter()
        .map(|b| {
            let mut rng = StdRng::seed_from_u64(settings.seed.wrapping_add(b as u64 * 7919));
            let delta = [0, 1, 2].map(|i| {
                let z = DVector::from_fn(p, |_, _| standard_normal(&mut rng));
                &roots[i] * z
            });
            let f = EmpiricalField::from_parts(
                smooth.perturbed(&delta),
                g1.to_vec(),
                g2.to_vec(),
                supported.clone(),
                None,
            )
            .ok()?;
            let (f, oc) = build(f).ok()?;
            draw_values(&f, &oc, &nodes).ok()
        })
        .collect();
    let draws: Vec<NodeValues> = draws.into_iter().flatten().collect();
    if draws.len() < settings.draws.div_ceil(2) {
        return Err(Error::data(
            "optimal coordinates",
            format!(
                "only {} of {} bootstrap draws gave optimal coordinates",
                draws.len(),
                settings.draws
            ),
        ));
    }
    let sd = |get: &dyn Fn(usize, usize) -> f64, q: usize| -> f64 {
        let b = draws.len() as f64;
        let mean = (0..draws.len()).map(|d| get(d, q)).sum::<f64>() / b;
        let ss = (0..draws.len())
            .map(|d| (get(d, q) - mean).powi(2))
            .sum::<f64>();
        (ss / (b - 1.0)).sqrt()
    };
    let nan2 = [[f64::NAN; 2]; 3];
    let nan3 = [f64::NAN; 3];
    let total = inside.len();
    let mut out = EmpiricalOptimal {
        alpha1,
        alpha2,
        domain,
        reference: oc0.reference(),
        settings: *settings,
        draws_used: draws.len(),
        inside: inside.clone(),
        a: vec![nan2; total],
        a_stderr: vec![nan2; total],
        ccf: vec![nan3; total],
        ccf_stderr: vec![nan3; total],
        beta: vec![nan3; total],
        beta_stderr: vec![nan3; total],
        ccf_body_stderr_bootstrap: vec![nan3; total],
    };
    let mut q = 0;
    for (k, ok) in inside.iter().enumerate() {
        if !ok {
            continue;
        }
        let (a, d, beta, _) = centre[q];
        out.a[k] = a;
        out.ccf[k] = d;
        out.beta[k] = beta;
        for r in 0..3 {
            for c in 0..2 {
                out.a_stderr[k][r][c] = sd(&|b, q| draws[b][q].0[r][c], q);
            }
            out.ccf_stderr[k][r] = sd(&|b, q| draws[b][q].1[r], q);
            out.beta_stderr[k][r] = sd(&|b, q| draws[b][q].2[r], q);
            out.ccf_body_stderr_bootstrap[k][r] = sd(&|b, q| draws[b][q].3[r], q);
        }
        q += 1;
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::empirical::{EmpiricalSettings, Samples, SmoothSettings, fit_empirical_smooth};

    /// The bootstrap's DA_opt = Ad_{β⁻¹} DA is the differentiated DA_opt of
    /// [`OptimalCoordinates::ccf`] (fourth-order differences of A_opt), and its A_opt, β and
    /// body DA are [`node_values`]'s bit for bit.
    #[test]
    fn draw_ccf_is_the_covariant_ccf() {
        // A noiseless run along a Lissajous path of a curved connection.
        let conn = |a: [f64; 2]| {
            [
                [0.3 + 0.1 * a[0].sin(), -0.2 * a[1]],
                [0.05 * a[0] * a[1], 1.0 - 0.3 * a[0]],
                [0.7 + 0.1 * a[1], 0.2 * a[0].cos()],
            ]
        };
        let mut s = Samples::default();
        let dt = 1.0 / 120.0;
        let mut pose = [0.0f64; 3];
        for k in 0..40_000 {
            let t = k as f64 * dt;
            let w = std::f64::consts::TAU;
            let a = [
                2.0 * (w * 0.131 * t).sin(),
                2.0 * (w * 0.0517 * t + 1.0).sin(),
            ];
            let d = [
                2.0 * w * 0.131 * (w * 0.131 * t).cos(),
                2.0 * w * 0.0517 * (w * 0.0517 * t + 1.0).cos(),
            ];
            let c = conn(a);
            let xi = [0, 1, 2].map(|r| -(c[r][0] * d[0] + c[r][1] * d[1]));
            s.push_with_pose(a, d, xi, pose, t);
            let (sn, cs) = pose[2].sin_cos();
            pose[0] += (cs * xi[0] - sn * xi[1]) * dt;
            pose[1] += (sn * xi[0] + cs * xi[1]) * dt;
            pose[2] += xi[2] * dt;
        }
        let grid = EmpiricalSettings {
            grid: 11,
            ..Default::default()
        };
        let (g, smooth) = fit_empirical_smooth(&s, &grid, &SmoothSettings::default()).expect("fit");
        let n = g.nodes.len();
        let field = EmpiricalField::from_parts(
            smooth,
            g.alpha1.clone(),
            g.alpha2.clone(),
            vec![true; n],
            None,
        )
        .expect("field");
        let h = g.alpha1[1] - g.alpha1[0];
        let domain = [(g.alpha1[1], g.alpha1[9]), (g.alpha2[1], g.alpha2[9])];
        let f = Arc::new(field.clone());
        let shared: Arc<dyn ShapeField> = f.clone();
        let oc = OptimalCoordinates::from_field(shared, 21, &domain).expect("β");
        // grid nodes, finite-element nodes (knots of β) and points between them
        let nodes: Vec<[f64; 2]> = (0..=16)
            .flat_map(|i| (0..=16).map(move |j| (i, j)))
            .map(|(i, j)| {
                [
                    domain[0].0 + (domain[0].1 - domain[0].0) * i as f64 / 16.0 + 0.01 * h,
                    domain[1].0 + (domain[1].1 - domain[1].0) * j as f64 / 16.0,
                ]
            })
            .filter(|a| a[0] <= domain[0].1)
            .collect();
        let old = node_values(&f, &oc, &nodes).expect("values");
        let new = draw_values(&f, &oc, &nodes).expect("values");
        let scale = old
            .iter()
            .flat_map(|v| v.1)
            .fold(0.0f64, |m, x| m.max(x.abs()));
        assert!(scale > 0.05, "a curved connection: max |DA_opt| {scale}");
        for (o, n) in old.iter().zip(&new) {
            assert_eq!(o.0, n.0);
            assert_eq!(o.2, n.2);
            assert_eq!(o.3, n.3);
            for r in 0..3 {
                assert!(
                    (o.1[r] - n.1[r]).abs() <= 1e-6 * scale,
                    "DA_opt {:?} by differences, {:?} covariant",
                    o.1,
                    n.1
                );
            }
        }
    }
}
