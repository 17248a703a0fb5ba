//! Backbone kinematics at the quadrature nodes (docs/physics.md §2, thesis §2.2, eq. 3.4).
//!
//! For shape α, at reference position u (body lengths, origin u₀):
//!
//! * tangent angle θ(u) = Σᵢ αᵢ Kᵢ(u), with Kᵢ = ∫_{u₀}^{u} κᵢ;
//! * stretch λ(u) = λ(κ(α, u)), κ = Σᵢ αᵢ κᵢ(u);
//! * position P(u) = L ∫_{u₀}^{u} λ (cos θ, sin θ) dv;
//! * its shape gradient
//!   ∂P/∂αᵢ = L ∫_{u₀}^{u} [λ Kᵢ (−sin θ, cos θ) + λ′(κ) κᵢ (cos θ, sin θ)] dv.
//!
//! The inner integrals are spectral cumulative integrals on the panels of a
//! [`CompositeRule`], so P and ∂P/∂α are known at exactly the nodes of the
//! outer drag integral.

use std::sync::Arc;

use crate::curvature::{CurvatureBasis, curvature_level_crossings};
use crate::elongation::Elongation;
use crate::error::{Error, Result};
use crate::quadrature::{CompositeRule, GaussLegendre, QuadratureSettings};

/// Shape-independent data at the nodes of a composite rule.
#[derive(Debug, Clone)]
pub struct NodeTable {
    /// The rule.
    pub rule: CompositeRule,
    /// Number of shape variables m.
    pub m: usize,
    /// κᵢ(u_j), row-major n×m.
    pub modes: Vec<f64>,
    /// Kᵢ(u_j), row-major n×m.
    pub mode_integrals: Vec<f64>,
    /// Kᵢ(½): the head end's tangent angle per unit αᵢ.
    pub head_integrals: Vec<f64>,
    /// Kᵢ(−½).
    pub tail_integrals: Vec<f64>,
}

impl NodeTable {
    /// Tabulates the basis on the rule split at `extra` breakpoints as well as its own.
    pub fn new(
        basis: &dyn CurvatureBasis,
        extra: &[f64],
        settings: &QuadratureSettings,
        gauss: Arc<GaussLegendre>,
    ) -> Self {
        let mut breaks = basis.breakpoints();
        breaks.extend_from_slice(extra);
        let rule = CompositeRule::new(basis.origin(), &breaks, settings, gauss);
        let m = basis.n_shapes();
        let n = rule.len();
        let mut modes = vec![0.0; n * m];
        let mut mode_integrals = vec![0.0; n * m];
        for j in 0..n {
            for i in 0..m {
                modes[j * m + i] = basis.mode(i, rule.u[j]);
                mode_integrals[j * m + i] = basis.mode_integral(i, rule.u[j]);
            }
        }
        let head_integrals = (0..m).map(|i| basis.mode_integral(i, 0.5)).collect();
        let tail_integrals = (0..m).map(|i| basis.mode_integral(i, -0.5)).collect();
        Self {
            rule,
            m,
            modes,
            mode_integrals,
            head_integrals,
            tail_integrals,
        }
    }
}

/// The node table of one evaluation: the system's shared table (borrowed, so
/// that parallel evaluations touch no shared reference count) or one built
/// for this shape.
#[derive(Debug, Clone)]
pub enum TableRef<'a> {
    /// The system's shape-independent table.
    Shared(&'a NodeTable),
    /// A table for this shape (moving breakpoints).
    Own(Arc<NodeTable>),
}

impl std::ops::Deref for TableRef<'_> {
    type Target = NodeTable;
    fn deref(&self) -> &NodeTable {
        match self {
            TableRef::Shared(t) => t,
            TableRef::Own(t) => t,
        }
    }
}

/// The backbone of one shape, sampled at the nodes of its rule.
#[derive(Debug, Clone)]
pub struct Kinematics<'a> {
    /// The node table used.
    pub table: TableRef<'a>,
    /// The shape α.
    pub alpha: Vec<f64>,
    /// Tangent angle θ(u_j).
    pub theta: Vec<f64>,
    /// Stretch λ(u_j).
    pub stretch: Vec<f64>,
    /// dλ/dκ at u_j.
    pub stretch_slope: Vec<f64>,
    /// (sin θ, cos θ) at u_j, interleaved.
    pub sin_cos: Vec<f64>,
    /// Position P(u_j) in the computation frame (physical units), interleaved x, y.
    pub position: Vec<f64>,
    /// ∂P/∂αᵢ at u_j, row-major n×m×2.
    pub position_gradient: Vec<f64>,
    /// P and ∂P/∂α at the head end u = ½: [x, y, ∂x/∂α₁, ∂y/∂α₁, …].
    pub head: Vec<f64>,
    /// The same at the tail end u = −½.
    pub tail: Vec<f64>,
    /// Body length L.
    pub length: f64,
}

/// Everything the kinematics need to know about a system.
pub struct BackboneModel<'a> {
    /// Curvature basis.
    pub basis: &'a dyn CurvatureBasis,
    /// Stretch law.
    pub elongation: &'a Elongation,
    /// Body length L.
    pub length: f64,
    /// The shape-independent node table (used when no breakpoint moves with α).
    pub static_table: &'a NodeTable,
    /// Quadrature settings (for shape-dependent tables).
    pub settings: &'a QuadratureSettings,
    /// Coarser static tables with the largest curvature scale at which each
    /// was tested to reproduce the static table ([`CoarseRules`]).
    pub coarse: &'a CoarseRules,
}

/// A ladder of coarser static rules for smooth bases, chosen per shape by
/// the curvature scale κ̂(α) = max_j |κ(α, u_j)| over the nodes of the
/// system's own rule (the largest curvature of the body at α), with
/// thresholds set by a convergence test against the system's own rule
/// ([`crate::System`] builds it lazily, on first use).
#[derive(Debug, Clone, Default)]
pub struct CoarseRules {
    /// Shape variables m.
    pub m: usize,
    /// κᵢ(u_j) at the nodes of the system's own rule, row-major n×m.
    pub modes: Vec<f64>,
    /// (largest κ̂ tested, table), coarsest first.
    pub levels: Vec<(f64, NodeTable)>,
}

impl CoarseRules {
    /// κ̂(α) = max_j |Σᵢ αᵢ κᵢ(u_j)|.
    pub fn scale(&self, alpha: &[f64]) -> f64 {
        self.modes
            .chunks_exact(self.m.max(1))
            .map(|row| row.iter().zip(alpha).map(|(k, a)| k * a).sum::<f64>().abs())
            .fold(0.0, f64::max)
    }
}

impl<'a> BackboneModel<'a> {
    /// True when the pieces of the rule depend on the shape (a kink of λ(κ)
    /// crossed by a smoothly varying curvature).
    pub fn has_moving_breakpoints(&self) -> bool {
        !self.basis.is_piecewise_constant() && !self.elongation.kink_levels().is_empty()
    }

    /// The node table for shape α.
    pub fn table_for(&self, alpha: &[f64]) -> TableRef<'a> {
        if !self.has_moving_breakpoints() {
            if !self.coarse.levels.is_empty() {
                let k = self.coarse.scale(alpha);
                if let Some((_, t)) = self.coarse.levels.iter().find(|(top, _)| k <= *top) {
                    return TableRef::Shared(t);
                }
            }
            return TableRef::Shared(self.static_table);
        }
        let mut extra = Vec::new();
        for level in self.elongation.kink_levels() {
            extra.extend(curvature_level_crossings(self.basis, alpha, level, 256));
        }
        TableRef::Own(Arc::new(NodeTable::new(
            self.basis,
            &extra,
            self.settings,
            self.static_table.rule.rule.clone(),
        )))
    }

    /// Samples the backbone at shape α (already checked finite and of length m).
    pub fn kinematics(&self, alpha: &[f64]) -> Result<Kinematics<'a>> {
        let table = self.table_for(alpha);
        let m = table.m;
        let n = table.rule.len();
        let l = self.length;
        let mut theta = vec![0.0; n];
        let mut stretch = vec![0.0; n];
        let mut stretch_slope = vec![0.0; n];
        let mut sin_cos = vec![0.0; 2 * n];
        let dim = 2 + 2 * m;
        let mut integrand = vec![0.0; n * dim];
        for j in 0..n {
            let k_int = &table.mode_integrals[j * m..(j + 1) * m];
            let modes = &table.modes[j * m..(j + 1) * m];
            let th: f64 = alpha.iter().zip(k_int).map(|(a, k)| a * k).sum();
            let kappa: f64 = alpha.iter().zip(modes).map(|(a, k)| a * k).sum();
            let (lam, dlam) =
                self.elongation
                    .stretch(kappa)
                    .map_err(|o| Error::ElongationOutOfRange {
                        shape: alpha.to_vec(),
                        kappa,
                        lo: o.lo,
                        hi: o.hi,
                    })?;
            if lam.is_nan() || lam <= 0.0 {
                return Err(Error::NonPositiveStretch {
                    shape: alpha.to_vec(),
                    kappa,
                    lambda: lam,
                });
            }
            theta[j] = th;
            stretch[j] = lam;
            stretch_slope[j] = dlam;
            let (s, c) = th.sin_cos();
            sin_cos[2 * j] = s;
            sin_cos[2 * j + 1] = c;
            position_integrand_row(
                &mut integrand[j * dim..(j + 1) * dim],
                l,
                (lam, dlam),
                (s, c),
                k_int,
                modes,
            );
        }
        let mut cumulative = vec![0.0; n * dim];
        let (head, tail) = table.rule.cumulative(&integrand, dim, &mut cumulative);
        let (position, position_gradient) = split_positions(&cumulative, n, m);
        Ok(Kinematics {
            table,
            alpha: alpha.to_vec(),
            theta,
            stretch,
            stretch_slope,
            sin_cos,
            position,
            position_gradient,
            head,
            tail,
            length: l,
        })
    }
}

impl Kinematics<'_> {
    /// Total physical length L ∫ λ du.
    pub fn total_length(&self) -> f64 {
        self.length
            * self
                .table
                .rule
                .w
                .iter()
                .zip(&self.stretch)
                .map(|(w, l)| w * l)
                .sum::<f64>()
    }
}

/// One node's row of the position integrand, d/du of (P, ∂P/∂αᵢ):
/// L λ (cos θ, sin θ), then per shape variable
/// L (−λ Kᵢ sin θ + λ' κᵢ cos θ, λ Kᵢ cos θ + λ' κᵢ sin θ), with Kᵢ = ∫κᵢ (`k_int`),
/// κᵢ the mode (`modes`) and λ' = dλ/dκ. Shared by the kinematics and the parameter
/// derivatives (which pass ∂λ/∂p for λ).
#[inline]
pub(crate) fn position_integrand_row(
    row: &mut [f64],
    l: f64,
    (lam, dlam): (f64, f64),
    (s, c): (f64, f64),
    k_int: &[f64],
    modes: &[f64],
) {
    row[0] = l * lam * c;
    row[1] = l * lam * s;
    for i in 0..modes.len() {
        row[2 + 2 * i] = l * (-lam * k_int[i] * s + dlam * modes[i] * c);
        row[3 + 2 * i] = l * (lam * k_int[i] * c + dlam * modes[i] * s);
    }
}

/// The cumulative integrals of [`position_integrand_row`] (`n` rows of 2 + 2m) split into
/// the positions P(u_j) (2n) and their shape gradients ∂P/∂α (2mn).
pub(crate) fn split_positions(cumulative: &[f64], n: usize, m: usize) -> (Vec<f64>, Vec<f64>) {
    let dim = 2 + 2 * m;
    let mut position = vec![0.0; 2 * n];
    let mut position_gradient = vec![0.0; 2 * m * n];
    for j in 0..n {
        position[2 * j] = cumulative[j * dim];
        position[2 * j + 1] = cumulative[j * dim + 1];
        position_gradient[2 * m * j..2 * m * (j + 1)]
            .copy_from_slice(&cumulative[j * dim + 2..(j + 1) * dim]);
    }
    (position, position_gradient)
}
