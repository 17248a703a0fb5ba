//! The empirical connection as a data-defined system: a [`geoswim_core::ShapeField`] that
//! gaits, optimal coordinates, the CCF and the gait optimiser run on.
//!
//! A(α) is the smooth fit ([`SmoothConnection`]), defined only **inside the support**: α lies
//! in a cell of the fit's grid whose four corner nodes are supported (within 5 % of a cell of a
//! supported cell, room for the CCF's difference stencils at the support's edge). Elsewhere
//! every evaluation is [`geoswim_core::Error::OutsideSupport`], naming the shape and the support.
//!
//! **The fit's own support** ([`EmpiricalField::fit_support`]). A node is supported when the data reach it and
//! the fit determines A there:
//!
//!   n(α) ≥ k_min   and   2 se(Â_ij(α)) ≤ ½ S_i  for every entry (i, j),
//!
//! n(α) the samples within two spline segments of α along each axis (the half-width of a cubic
//! B-spline's support: the data that touch the coefficients of α's basis functions), moving in
//! both directions there (rcond of D⁻¹ Σ Δα Δαᵀ D⁻¹ ≥ ½ over the chords Δα of the path over one
//! window, D = diag of the RMS chord per axis over the log: independent of the gait's speed
//! ratio between the axes, [`SmoothConnection::data_near`]), se the fit's
//! block-sandwich standard error (serial correlation and smoothing bias included) and
//! S_i = √(mean_p ‖Â_i·(α_p)‖²) the row's scale over the samples: the ±2 se interval is narrower
//! than half the field's own scale, so the estimate resolves A. This replaces the kNN's rule
//! (shape velocities in two directions, rcond ≥ τ, within one grid spacing), which asks every
//! node's neighbourhood to identify A on its own: a spline is identified by the data of its
//! whole support and its penalty, so a lawnmower whose lanes lie several grid spacings apart
//! determines it between the lanes too — its standard error says how well.
//!
//! **Cost metric.** The data define the connection, not the power a gait costs. The metric M of
//! `cost = ∫ √(α̇ᵀ M α̇) dt` is the metric of a physical model when one is given (the nominal
//! model's power metric: the data correct A, the model prices the shape changes), else the
//! identity (cost = shape-space path length, efficiency = displacement per radian of
//! curvature change).

use geoswim_core::{
    ConnectionSource, Error as CoreError, Result as CoreResult, ShapeField, System,
};
use nalgebra::{DMatrix, Matrix3xX};

use super::{EmpiricalConnection, SmoothConnection, Support};
use crate::error::{Error, Result};

/// Fraction of a cell by which the support extends past its supported cells.
const EDGE_TOLERANCE: f64 = 0.05;

/// A, the CCF and their standard errors at one shape inside the support
/// ([`EmpiricalField::value`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EmpiricalValue {
    /// A (3 × 2), ξ = −A α̇.
    pub a: [[f64; 2]; 3],
    /// Standard errors of A (the fit's block sandwich).
    pub a_stderr: [[f64; 2]; 3],
    /// DA = −(∂A₂/∂α₁ − ∂A₁/∂α₂) + [A₁, A₂] from the fitted derivatives.
    pub ccf: [f64; 3],
    /// Standard error of DA: the curl's exactly, the bracket's by the delta method.
    pub ccf_stderr: [f64; 3],
}

/// A data-defined system: the smooth empirical connection inside its support, and a cost metric.
#[derive(Debug, Clone)]
pub struct EmpiricalField {
    smooth: SmoothConnection,
    alpha1: Vec<f64>,
    alpha2: Vec<f64>,
    supported: Vec<bool>,
    metric: Option<System>,
    name: String,
}

impl EmpiricalField {
    /// Largest ±2 se half-width of an entry of A at a supported node, as a fraction of its row's
    /// scale S_i ([`EmpiricalField::fit_support`]).
    pub const MAX_RELATIVE_HALF_WIDTH: f64 = 0.5;

    /// Smallest rcond of the shape-velocity Gram matrix of the samples within a node's spline
    /// reach ([`EmpiricalField::fit_support`]): the weaker direction carries at least a quarter
    /// of the stronger one's information, so the two columns of A are determined to within a
    /// factor 2 of each other's precision (se ∝ information^−½).
    pub const MIN_REACH_RCOND: f64 = 0.5;

    /// The smooth fit's own support on the nodes of `grid` (module documentation),
    /// `q = i·n₂ + j`: at least `grid.settings.k_min` (≥ 6) samples within two spline segments
    /// along each axis, moving in two directions (rcond of their chords' Σ Δα Δαᵀ, per-axis
    /// scaled, ≥
    /// [`EmpiricalField::MIN_REACH_RCOND`]), and 2 se(Â_ij) ≤
    /// [`EmpiricalField::MAX_RELATIVE_HALF_WIDTH`] · S_i for every entry. For a fit read back
    /// from its parts (no record of where the data are) the grid's own node support.
    pub fn fit_support(smooth: &SmoothConnection, grid: &EmpiricalConnection) -> Vec<bool> {
        let n2 = grid.alpha2.len();
        let k_min = grid.settings.k_min.max(6) as f64;
        let scaled = smooth.scale.iter().all(|s| s.is_finite() && *s > 0.0);
        (0..grid.nodes.len())
            .map(|q| {
                let alpha = [grid.alpha1[q / n2], grid.alpha2[q % n2]];
                let Some((near, rcond)) = smooth.data_near(alpha) else {
                    return grid.nodes[q].support == Support::Supported;
                };
                if near < k_min || rcond < Self::MIN_REACH_RCOND || !scaled {
                    return false;
                }
                let v = smooth.eval(alpha);
                (0..3).all(|i| {
                    (0..2).all(|j| {
                        2.0 * v.stderr[i][j] <= Self::MAX_RELATIVE_HALF_WIDTH * smooth.scale[i]
                    })
                })
            })
            .collect()
    }

    /// The smooth fit `smooth` on the nodes of its grid `grid` ([`super::fit_empirical_smooth`]
    /// returns both) with the fit's own support ([`EmpiricalField::fit_support`]); `metric`: the physical model
    /// whose power metric prices the gaits (None: the identity).
    pub fn new(
        smooth: SmoothConnection,
        grid: &EmpiricalConnection,
        metric: Option<System>,
    ) -> Result<Self> {
        let supported = Self::fit_support(&smooth, grid);
        Self::from_parts(
            smooth,
            grid.alpha1.clone(),
            grid.alpha2.clone(),
            supported,
            metric,
        )
    }

    /// From a support mask on the grid `alpha1` × `alpha2` (`supported[i * alpha2.len() + j]`).
    pub fn from_parts(
        smooth: SmoothConnection,
        alpha1: Vec<f64>,
        alpha2: Vec<f64>,
        supported: Vec<bool>,
        metric: Option<System>,
    ) -> Result<Self> {
        if alpha1.len() < 2 || alpha2.len() < 2 || supported.len() != alpha1.len() * alpha2.len() {
            return Err(Error::data(
                "support",
                format!(
                    "the support mask has {} entries for a {} × {} grid (need at least 2 × 2)",
                    supported.len(),
                    alpha1.len(),
                    alpha2.len()
                ),
            ));
        }
        if let Some(m) = &metric
            && m.n_shapes() != 2
        {
            return Err(Error::invalid(
                "metric",
                format!(
                    "the metric's system has {} shape variables, the empirical connection 2",
                    m.n_shapes()
                ),
            ));
        }
        let name = match &metric {
            Some(m) => format!("empirical (metric of {})", m.name()),
            None => "empirical (identity metric)".to_string(),
        };
        Ok(EmpiricalField {
            smooth,
            alpha1,
            alpha2,
            supported,
            metric,
            name,
        })
    }

    /// The smooth fit.
    pub fn smooth(&self) -> &SmoothConnection {
        &self.smooth
    }

    /// The metric's system, if any.
    pub fn metric_system(&self) -> Option<&System> {
        self.metric.as_ref()
    }

    /// Number of supported nodes.
    pub fn n_supported(&self) -> usize {
        self.supported.iter().filter(|s| **s).count()
    }

    fn node(&self, i: usize, j: usize) -> bool {
        self.supported[i * self.alpha2.len() + j]
    }

    /// The support mask on the grid, `[i · n₂ + j]`.
    pub fn supported_mask(&self) -> &[bool] {
        &self.supported
    }

    /// Whether grid node (i, j) is supported.
    pub fn node_supported(&self, i: usize, j: usize) -> bool {
        self.node(i, j)
    }

    fn cell_supported(&self, i: usize, j: usize) -> bool {
        i + 1 < self.alpha1.len()
            && j + 1 < self.alpha2.len()
            && self.node(i, j)
            && self.node(i + 1, j)
            && self.node(i, j + 1)
            && self.node(i + 1, j + 1)
    }

    /// Candidate cells along one axis for coordinate x (two near a grid line): the cells and
    /// how many of them (no heap: this runs at every evaluation of the field).
    fn cells_of(axis: &[f64], x: f64) -> ([usize; 3], usize) {
        let n = axis.len();
        let h = (axis[n - 1] - axis[0]) / (n - 1) as f64;
        let t = (x - axis[0]) / h;
        if !(t >= -EDGE_TOLERANCE && t <= (n - 1) as f64 + EDGE_TOLERANCE) {
            return ([0; 3], 0);
        }
        let c = (t.floor().max(0.0) as usize).min(n - 2);
        let f = t - c as f64;
        let mut out = ([c, 0, 0], 1);
        if f < EDGE_TOLERANCE && c > 0 {
            out.0[out.1] = c - 1;
            out.1 += 1;
        }
        if f > 1.0 - EDGE_TOLERANCE && c + 2 < n {
            out.0[out.1] = c + 1;
            out.1 += 1;
        }
        out
    }

    /// Whether α is inside the support (see the module documentation).
    pub fn inside(&self, alpha: [f64; 2]) -> bool {
        let (ci, ni) = Self::cells_of(&self.alpha1, alpha[0]);
        let (cj, nj) = Self::cells_of(&self.alpha2, alpha[1]);
        ci[..ni]
            .iter()
            .any(|&i| cj[..nj].iter().any(|&j| self.cell_supported(i, j)))
    }

    /// The largest rectangle of supported cells, [(lo₁, hi₁), (lo₂, hi₂)] (None: no cell is
    /// supported): the natural domain of optimal coordinates and gaits on the data.
    pub fn supported_rectangle(&self) -> Option<[(f64, f64); 2]> {
        let (n1, n2) = (self.alpha1.len() - 1, self.alpha2.len() - 1);
        // prefix[i][j]: supported cells in [0, i) × [0, j).
        let mut prefix = vec![vec![0usize; n2 + 1]; n1 + 1];
        for i in 0..n1 {
            for j in 0..n2 {
                prefix[i + 1][j + 1] = prefix[i][j + 1] + prefix[i + 1][j] - prefix[i][j]
                    + usize::from(self.cell_supported(i, j));
            }
        }
        let mut best: Option<(usize, [usize; 4])> = None;
        for i0 in 0..n1 {
            for i1 in i0 + 1..=n1 {
                for j0 in 0..n2 {
                    for j1 in j0 + 1..=n2 {
                        let area = (i1 - i0) * (j1 - j0);
                        let count =
                            prefix[i1][j1] + prefix[i0][j0] - prefix[i0][j1] - prefix[i1][j0];
                        if count == area && best.is_none_or(|b| area > b.0) {
                            best = Some((area, [i0, i1, j0, j1]));
                        }
                    }
                }
            }
        }
        best.map(|(_, [i0, i1, j0, j1])| {
            [
                (self.alpha1[i0], self.alpha1[i1]),
                (self.alpha2[j0], self.alpha2[j1]),
            ]
        })
    }

    /// The support in words: supported nodes of the grid, their bounding box and the largest
    /// supported rectangle.
    pub fn describe_support(&self) -> String {
        let (n1, n2) = (self.alpha1.len(), self.alpha2.len());
        let grid = format!(
            "{} of {} nodes of the {n1} × {n2} grid over [{:.3}, {:.3}] × [{:.3}, {:.3}] supported",
            self.n_supported(),
            n1 * n2,
            self.alpha1[0],
            self.alpha1[n1 - 1],
            self.alpha2[0],
            self.alpha2[n2 - 1]
        );
        let mut bb = [(f64::INFINITY, f64::NEG_INFINITY); 2];
        for i in 0..n1 {
            for j in 0..n2 {
                if self.node(i, j) {
                    bb[0] = (bb[0].0.min(self.alpha1[i]), bb[0].1.max(self.alpha1[i]));
                    bb[1] = (bb[1].0.min(self.alpha2[j]), bb[1].1.max(self.alpha2[j]));
                }
            }
        }
        match self.supported_rectangle() {
            Some(r) => format!(
                "{grid}, spanning [{:.3}, {:.3}] × [{:.3}, {:.3}]; largest supported rectangle \
                 [{:.3}, {:.3}] × [{:.3}, {:.3}]",
                bb[0].0, bb[0].1, bb[1].0, bb[1].1, r[0].0, r[0].1, r[1].0, r[1].1
            ),
            None => format!("{grid}; no grid cell has four supported corners"),
        }
    }

    /// A, DA and their standard errors at α (Err [`CoreError::OutsideSupport`] outside the
    /// support): DA = −(∂A₂/∂α₁ − ∂A₁/∂α₂) + [A₁, A₂], [a, b] = (a_y b_θ − b_y a_θ,
    /// b_x a_θ − a_x b_θ, 0), with the spline's exact derivatives; se(DA)² = se(curl)² +
    /// Σ (∂[A₁, A₂]/∂A_ij)² se(A_ij)².
    pub fn value(&self, alpha: [f64; 2]) -> CoreResult<EmpiricalValue> {
        self.check_shape(&alpha)?;
        let v = self.smooth.eval(alpha);
        let mut fit = super::NodeFit::unsupported(super::Support::Supported, 0, 0.0, 0.0);
        fit.a = v.a;
        fit.gradient = v.gradient;
        let var = v.stderr.map(|r| r.map(|s| s * s));
        let br = super::bracket_variance(&v.a, &var);
        Ok(EmpiricalValue {
            a: v.a,
            a_stderr: v.stderr,
            ccf: fit.ccf(),
            ccf_stderr: [0, 1, 2].map(|i| (v.curl_stderr[i].powi(2) + br[i]).sqrt()),
        })
    }

    /// The grid of the support mask, (α₁ nodes, α₂ nodes).
    pub fn grid(&self) -> (&[f64], &[f64]) {
        (&self.alpha1, &self.alpha2)
    }

    /// DA at α without its standard error (the bootstrap's many evaluations; Err outside the
    /// support): the same as [`EmpiricalField::value`]'s `ccf`.
    pub fn ccf_value(&self, alpha: [f64; 2]) -> CoreResult<[f64; 3]> {
        self.check_shape(&alpha)?;
        let (a, gradient) = self.smooth.eval_value(alpha);
        let mut fit = super::NodeFit::unsupported(super::Support::Supported, 0, 0.0, 0.0);
        fit.a = a;
        fit.gradient = gradient;
        Ok(fit.ccf())
    }

    fn a_at(&self, alpha: &[f64]) -> CoreResult<Matrix3xX<f64>> {
        self.check_shape(alpha)?;
        let (v, _) = self.smooth.eval_value([alpha[0], alpha[1]]);
        let mut a = Matrix3xX::zeros(2);
        for i in 0..3 {
            for j in 0..2 {
                a[(i, j)] = v[i][j];
            }
        }
        Ok(a)
    }
}

impl ConnectionSource for EmpiricalField {
    fn connection_and_metric(&self, alpha: &[f64]) -> CoreResult<(Matrix3xX<f64>, DMatrix<f64>)> {
        let a = self.a_at(alpha)?;
        let m = match &self.metric {
            Some(s) => s.metric(alpha)?,
            None => DMatrix::identity(2, 2),
        };
        Ok((a, m))
    }

    fn n_shapes(&self) -> usize {
        2
    }
}

impl ShapeField for EmpiricalField {
    fn connection(&self, alpha: &[f64]) -> CoreResult<Matrix3xX<f64>> {
        self.a_at(alpha)
    }

    fn check_shape(&self, alpha: &[f64]) -> CoreResult<()> {
        if alpha.len() != 2 {
            return Err(CoreError::ShapeDimension {
                expected: 2,
                got: alpha.len(),
            });
        }
        if !alpha.iter().all(|v| v.is_finite()) {
            return Err(CoreError::NonFiniteShape {
                shape: alpha.to_vec(),
            });
        }
        if !self.inside([alpha[0], alpha[1]]) {
            return Err(CoreError::OutsideSupport {
                shape: alpha.to_vec(),
                support: self.describe_support(),
            });
        }
        Ok(())
    }

    fn field_name(&self) -> String {
        self.name.clone()
    }
}
