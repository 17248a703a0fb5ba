//! Minimum-perturbation coordinates for any number m ≥ 1 of shape variables (issue 18): the
//! construction of [`crate::optimal`] on an m-dimensional box.
//!
//! The body-frame change β(α) = (β_x, β_y, β_θ) minimises ∫_Ω |A_opt|² dα, A_opt = Ad_{β⁻¹}A − J_β,
//! in two least-squares problems with natural boundary conditions, as for m = 2:
//!
//! 1. rotation: min ∫ |A_θ − ∇β_θ|² — the Hodge–Helmholtz split of the row A_θ ∈ ℝᵐ: ∇β_θ is
//!    its gradient part, and what is left, A_opt,θ, is (weakly) divergence-free with zero normal
//!    flux on ∂Ω, in every dimension (a Neumann Poisson problem ∇²β_θ = ∇·A_θ);
//! 2. translation: min ∫ |A_x − ∇β_x − β_y A_θ|² + |A_y − ∇β_y + β_x A_θ|², the gradients and
//!    A_θ now m-vectors.
//!
//! Discretisation: multilinear (Q1) elements on the uniform n^m grid of the box (nodes in C
//! order, the first shape variable slowest), 2^m Gauss points per cell with the field's exact A
//! at each, sparse Cholesky; β(α_ref) = identity (α_ref = 0 when the box holds it, else its
//! centre) exactly, by shifting the rotation's constant and by Lagrange multipliers.
//!
//! What is exact and what is approximate:
//! - exact: A_opt(α) = Ad_{β⁻¹}A − J_β is a true change of body frame for the β this module
//!   interpolates (multilinear between the nodes, J_β its exact derivative inside each cell):
//!   a closed gait's net displacement in these coordinates is β(α₀)⁻¹ g β(α₀), and the constraint
//!   curvature transforms as DA_opt = Ad_{β⁻¹} DA (the bracket included), in every coordinate
//!   plane. β(α_ref) = identity holds to rounding.
//! - approximate: β is the Q1 minimiser (nodal values converge as h²); the multilinear
//!   interpolant is only continuous, so J_β and A_opt jump across cell faces (the m = 2 module
//!   uses bicubic splines instead, whose A_opt is smooth). For m = 2 the nodal values are those
//!   of [`crate::OptimalCoordinates`] (the same elements and quadrature; 2·10⁻¹⁵ apart for
//!   Purcell on 11² nodes, where α_ref = 0 is a node).
//!
//! - the constraint curvature in these coordinates is reported as DA_opt = Ad_{β(α)⁻¹} DA(α)
//!   ([`OptimalCoordinatesNd::ccf`]): the gauge identity, exact inside every cell and continuous
//!   across faces (β is), which is what a small loop inside one cell measures. Differences of the
//!   jumping A_opt across a face would not be.
//! - not reported for m ≠ 2: the BVI in these coordinates (A_opt jumps across faces, so the
//!   integrator's error estimate does not hold) and the cBVI (in m ≥ 3 a closed gait bounds no
//!   unique surface).
//!
//! The CLI's `simulate`, `coords` and `ccf --coords optimal` and Python's
//! `geoswim.OptimalCoordinates` use this module for m ≠ 2 ([`OptimalFrameMotion`],
//! [`optimal_nd_note`], [`nodes_within_budget`]).

use std::sync::Arc;

use faer::sparse::Triplet;
use nalgebra::{Isometry2, Matrix3xX, Vector3};
use rayon::prelude::*;
use serde::Serialize;

use crate::error::{Error, Result};
use crate::field::ShapeField;
use crate::gait::Gait;
use crate::optimal::{solve_held_at_node0, solve_pinned_pair};
use crate::se2;
use crate::simulate::Simulation;
use crate::system::System;

const GAUSS2: [f64; 2] = [0.211_324_865_405_187_1, 0.788_675_134_594_812_9];

/// Largest number of nodes n^m.
pub const MAX_NODES: usize = 250_000;

/// Minimum-perturbation coordinates of a field of m shape variables over a box.
#[derive(Debug, Clone)]
pub struct OptimalCoordinatesNd {
    field: Arc<dyn ShapeField>,
    /// The physical system, when built on one (exact DA for [`OptimalCoordinatesNd::ccf`]).
    system: Option<System>,
    m: usize,
    n: usize,
    /// The nodes per axis asked for ([`OptimalCoordinatesNd::within_budget`]; else n).
    requested: usize,
    lo: Vec<f64>,
    h: Vec<f64>,
    reference: Vec<f64>,
    /// Nodal β_x, β_y, β_θ (C order).
    nodal: [Vec<f64>; 3],
}

/// The 2^m corners of a cell: bit d of the corner number is the offset along axis d.
fn corner_offset(n: usize, m: usize, corner: usize) -> usize {
    (0..m)
        .map(|d| ((corner >> d) & 1) * n.pow((m - 1 - d) as u32))
        .sum()
}

/// Q1 shape functions of the 2^m corners at local ξ ∈ [0, 1]^m of a cell of sides h, and their
/// gradients: N_c = Π_d (b_d ? ξ_d : 1 − ξ_d).
fn q1(xi: &[f64], h: &[f64]) -> Vec<(f64, Vec<f64>)> {
    let m = xi.len();
    let f = |b: usize, d: usize| if b == 1 { xi[d] } else { 1.0 - xi[d] };
    (0..1usize << m)
        .map(|c| {
            let bits: Vec<usize> = (0..m).map(|d| (c >> d) & 1).collect();
            let value: f64 = (0..m).map(|d| f(bits[d], d)).product();
            let grad = (0..m)
                .map(|d| {
                    let sign = if bits[d] == 1 { 1.0 } else { -1.0 };
                    sign / h[d]
                        * (0..m)
                            .filter(|&e| e != d)
                            .map(|e| f(bits[e], e))
                            .product::<f64>()
                })
                .collect();
            (value, grad)
        })
        .collect()
}

fn dot(u: &[f64], v: &[f64]) -> f64 {
    u.iter().zip(v).map(|(a, b)| a * b).sum()
}

impl OptimalCoordinatesNd {
    /// Solves for β on the n^m grid over `ranges` (one (lo, hi) per shape variable, n ≥ 3,
    /// n^m ≤ [`MAX_NODES`]).
    pub fn new(field: Arc<dyn ShapeField>, n: usize, ranges: &[(f64, f64)]) -> Result<Self> {
        let m = field.n_shapes();
        if ranges.len() != m || m == 0 {
            return Err(Error::invalid(
                "coords.range",
                format!("{} ranges for {m} shape variables", ranges.len()),
            ));
        }
        if n < 3 {
            return Err(Error::invalid(
                "coords.nodes",
                format!("need at least 3 nodes per axis, got {n}"),
            ));
        }
        let nodes = (0..m)
            .try_fold(1usize, |a, _| a.checked_mul(n))
            .filter(|&p| p <= MAX_NODES)
            .ok_or_else(|| {
                Error::invalid(
                    "coords.nodes",
                    format!("{n}^{m} nodes is more than {MAX_NODES}; use fewer nodes per axis"),
                )
            })?;
        for (lo, hi) in ranges {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(Error::invalid(
                    "coords.range",
                    format!("need finite lo < hi, got {ranges:?}"),
                ));
            }
        }
        let lo: Vec<f64> = ranges.iter().map(|r| r.0).collect();
        let h: Vec<f64> = ranges
            .iter()
            .map(|r| (r.1 - r.0) / (n - 1) as f64)
            .collect();
        let reference: Vec<f64> = ranges
            .iter()
            .map(|&(a, b)| {
                if a <= 0.0 && 0.0 <= b {
                    0.0
                } else {
                    0.5 * (a + b)
                }
            })
            .collect();
        let cells = (n - 1).pow(m as u32);
        let gp = 1usize << m;
        // the cell's first node, and the Gauss point's coordinates
        let cell_index = |cell: usize| -> Vec<usize> {
            (0..m)
                .map(|d| (cell / (n - 1).pow((m - 1 - d) as u32)) % (n - 1))
                .collect()
        };
        let gauss_local = |q: usize| -> Vec<f64> { (0..m).map(|d| GAUSS2[(q >> d) & 1]).collect() };
        let samples: Vec<Result<Matrix3xX<f64>>> = (0..cells * gp)
            .into_par_iter()
            .map(|k| {
                let (cell, q) = (k / gp, k % gp);
                let ci = cell_index(cell);
                let xi = gauss_local(q);
                let alpha: Vec<f64> = (0..m)
                    .map(|d| lo[d] + (ci[d] as f64 + xi[d]) * h[d])
                    .collect();
                field.connection(&alpha)
            })
            .collect();
        let mut a_q = Vec::with_capacity(samples.len());
        for s in samples {
            a_q.push(s?);
        }
        let base_node =
            |ci: &[usize]| -> usize { (0..m).map(|d| ci[d] * n.pow((m - 1 - d) as u32)).sum() };
        // shape functions at the Gauss points (the same in every cell)
        let shapes: Vec<Vec<(f64, Vec<f64>)>> = (0..gp).map(|q| q1(&gauss_local(q), &h)).collect();
        let offsets: Vec<usize> = (0..gp).map(|c| corner_offset(n, m, c)).collect();
        let w = h.iter().product::<f64>() / gp as f64;
        let row =
            |a: &Matrix3xX<f64>, r: usize| -> Vec<f64> { (0..m).map(|c| a[(r, c)]).collect() };

        // 1. rotation
        let mut trip = Vec::new();
        let mut rhs = vec![0.0; nodes];
        for cell in 0..cells {
            let b0 = base_node(&cell_index(cell));
            for q in 0..gp {
                let at = row(&a_q[cell * gp + q], 2);
                for (li, oi) in offsets.iter().enumerate() {
                    let ni = b0 + oi;
                    let gi = &shapes[q][li].1;
                    rhs[ni] += w * dot(gi, &at);
                    for (lj, oj) in offsets.iter().enumerate() {
                        trip.push((ni, b0 + oj, w * dot(gi, &shapes[q][lj].1)));
                    }
                }
            }
        }
        let theta = solve_held_at_node0(nodes, &trip, &rhs)?;
        let mut oc = OptimalCoordinatesNd {
            field: field.clone(),
            system: None,
            m,
            n,
            requested: n,
            lo,
            h,
            reference,
            nodal: [vec![0.0; nodes], vec![0.0; nodes], theta],
        };
        let weights = oc.cardinal_weights(&oc.reference.clone());
        let shift: f64 = weights.iter().map(|&(k, c)| c * oc.nodal[2][k]).sum();
        oc.nodal[2].iter_mut().for_each(|t| *t -= shift);

        // 2. translation
        let dofs = 2 * nodes;
        let mut trip = Vec::new();
        let mut rhs = vec![0.0; dofs];
        for cell in 0..cells {
            let b0 = base_node(&cell_index(cell));
            for q in 0..gp {
                let a = &a_q[cell * gp + q];
                let (ax, ay, at) = (row(a, 0), row(a, 1), row(a, 2));
                let at2 = dot(&at, &at);
                for (li, oi) in offsets.iter().enumerate() {
                    let ni = b0 + oi;
                    let (ni_v, gi) = (&shapes[q][li].0, &shapes[q][li].1);
                    rhs[ni] += w * (dot(gi, &ax) - ni_v * dot(&at, &ay));
                    rhs[nodes + ni] += w * (ni_v * dot(&at, &ax) + dot(gi, &ay));
                    for (lj, oj) in offsets.iter().enumerate() {
                        let nj = b0 + oj;
                        let (nj_v, gj) = (&shapes[q][lj].0, &shapes[q][lj].1);
                        let diag = dot(gi, gj) + ni_v * nj_v * at2;
                        let xy = dot(gi, &at) * nj_v - ni_v * dot(&at, gj);
                        trip.push(Triplet::new(ni, nj, w * diag));
                        trip.push(Triplet::new(nodes + ni, nodes + nj, w * diag));
                        trip.push(Triplet::new(ni, nodes + nj, w * xy));
                        trip.push(Triplet::new(nodes + nj, ni, w * xy));
                    }
                }
            }
        }
        let mut cw = vec![0.0; nodes];
        for &(k, c) in &weights {
            cw[k] += c;
        }
        let sol = solve_pinned_pair(&trip, &rhs, &cw)?;
        for (i, v) in sol.into_iter().enumerate() {
            oc.nodal[i / nodes][i % nodes] = v;
        }
        Ok(oc)
    }

    /// [`OptimalCoordinatesNd::new`] on a physical system, keeping it for the exact CCF.
    pub fn from_system(system: &System, n: usize, ranges: &[(f64, f64)]) -> Result<Self> {
        let mut oc = Self::new(Arc::new(system.clone()), n, ranges)?;
        oc.system = Some(system.clone());
        Ok(oc)
    }

    /// [`OptimalCoordinatesNd::from_system`] with [`nodes_within_budget`]`(requested, m)` nodes
    /// per axis (the front ends' coordinates), remembering `requested`
    /// ([`OptimalCoordinatesNd::capped`]).
    pub fn within_budget(system: &System, requested: usize, ranges: &[(f64, f64)]) -> Result<Self> {
        let n = nodes_within_budget(requested, system.n_shapes());
        let mut oc = Self::from_system(system, n, ranges)?;
        oc.requested = requested;
        Ok(oc)
    }

    /// The nodes per axis asked for (n unless built by [`OptimalCoordinatesNd::within_budget`]).
    pub fn requested_nodes(&self) -> usize {
        self.requested
    }

    /// True when [`NODE_BUDGET`] lowered the nodes per axis below the ones asked for.
    pub fn capped(&self) -> bool {
        self.n < self.requested
    }

    /// The physical system, if the coordinates were built on one.
    pub fn system(&self) -> Option<&System> {
        self.system.as_ref()
    }

    /// The field the coordinates were built on.
    pub fn field(&self) -> &dyn ShapeField {
        &*self.field
    }

    /// Number of shape variables m.
    pub fn n_shapes(&self) -> usize {
        self.m
    }

    /// Nodes per axis.
    pub fn nodes(&self) -> usize {
        self.n
    }

    /// The box, one (lo, hi) per shape variable.
    pub fn domain(&self) -> Vec<(f64, f64)> {
        (0..self.m)
            .map(|d| (self.lo[d], self.lo[d] + self.h[d] * (self.n - 1) as f64))
            .collect()
    }

    /// The shape where β is the identity.
    pub fn reference(&self) -> &[f64] {
        &self.reference
    }

    /// Nodal β_x, β_y, β_θ, C order over the grid (the first shape variable slowest).
    pub fn nodal_beta(&self) -> &[Vec<f64>; 3] {
        &self.nodal
    }

    /// The cell holding α and the local coordinates in it.
    fn locate(&self, alpha: &[f64]) -> Result<(usize, Vec<f64>)> {
        if alpha.len() != self.m || alpha.iter().any(|a| !a.is_finite()) {
            return Err(Error::invalid(
                "shape",
                format!("need {} finite shape variables, got {alpha:?}", self.m),
            ));
        }
        let mut base = 0;
        let mut xi = Vec::with_capacity(self.m);
        for d in 0..self.m {
            let (a, b) = (self.lo[d], self.lo[d] + self.h[d] * (self.n - 1) as f64);
            let slack = 1e-9 * (b - a);
            if alpha[d] < a - slack || alpha[d] > b + slack {
                return Err(Error::OutsideDomain {
                    shape: alpha.to_vec(),
                    domain: self.domain(),
                });
            }
            let t = (alpha[d] - a) / self.h[d];
            let c = (t.floor().max(0.0) as usize).min(self.n - 2);
            base += c * self.n.pow((self.m - 1 - d) as u32);
            xi.push(t - c as f64);
        }
        Ok((base, xi))
    }

    /// (node, weight) of the multilinear interpolant at α.
    fn cardinal_weights(&self, alpha: &[f64]) -> Vec<(usize, f64)> {
        match self.locate(alpha) {
            Ok((base, xi)) => q1(&xi, &self.h)
                .into_iter()
                .enumerate()
                .map(|(c, (v, _))| (base + corner_offset(self.n, self.m, c), v))
                .collect(),
            Err(_) => Vec::new(),
        }
    }

    /// β(α) (multilinear between the nodes) and J_β (column i = β⁻¹ ∂β/∂αᵢ, the interpolant's
    /// exact derivative inside the cell).
    pub fn beta(&self, alpha: &[f64]) -> Result<(Isometry2<f64>, Matrix3xX<f64>)> {
        let (base, xi) = self.locate(alpha)?;
        let shapes = q1(&xi, &self.h);
        let mut v = [0.0; 3];
        let mut g = [vec![0.0; self.m], vec![0.0; self.m], vec![0.0; self.m]];
        for (c, (value, grad)) in shapes.iter().enumerate() {
            let node = base + corner_offset(self.n, self.m, c);
            for k in 0..3 {
                v[k] += value * self.nodal[k][node];
                for d in 0..self.m {
                    g[k][d] += grad[d] * self.nodal[k][node];
                }
            }
        }
        let pose = se2::pose(v[0], v[1], v[2]);
        let (s, c) = v[2].sin_cos();
        let mut j = Matrix3xX::zeros(self.m);
        for i in 0..self.m {
            j[(0, i)] = c * g[0][i] + s * g[1][i];
            j[(1, i)] = -s * g[0][i] + c * g[1][i];
            j[(2, i)] = g[2][i];
        }
        Ok((pose, j))
    }

    /// β(α) as its interpolated components (β_x, β_y, β_θ), β_θ not wrapped: at a node exactly
    /// the nodal values of [`OptimalCoordinatesNd::nodal_beta`].
    pub fn beta_components(&self, alpha: &[f64]) -> Result<[f64; 3]> {
        let (base, xi) = self.locate(alpha)?;
        let mut v = [0.0; 3];
        for (c, (value, _)) in q1(&xi, &self.h).iter().enumerate() {
            let node = base + corner_offset(self.n, self.m, c);
            for (k, vk) in v.iter_mut().enumerate() {
                *vk += value * self.nodal[k][node];
            }
        }
        Ok(v)
    }

    /// A_opt(α) = Ad_{β⁻¹} A − J_β, with the field's exact A.
    pub fn connection(&self, alpha: &[f64]) -> Result<Matrix3xX<f64>> {
        let (pose, j) = self.beta(alpha)?;
        let a = self.field.connection(alpha)?;
        Ok(se2::adjoint(&pose.inverse()) * a - j)
    }
}

/// Nodes of the finite-element grid of the front ends' m-D optimal coordinates (`simulate`,
/// `coords`, `ccf --coords optimal` for m ≠ 2): the cost of the solve grows as n^m (2^m Gauss
/// points per cell, a sparse Cholesky in m dimensions), so there are at most
/// [`NODE_BUDGET`] nodes.
pub const NODE_BUDGET: usize = 32_768;

/// min(requested, ⌊[`NODE_BUDGET`]^{1/m}⌋) nodes per axis (at least 3): 31 stays 31 for m ≤ 3
/// (31³ = 29,791), and becomes 13 for m = 4 and 8 for m = 5.
pub fn nodes_within_budget(requested: usize, m: usize) -> usize {
    let mut n = requested.max(3);
    while n > 3
        && (0..m)
            .try_fold(1usize, |a, _| a.checked_mul(n))
            .is_none_or(|p| p > NODE_BUDGET)
    {
        n -= 1;
    }
    n
}

/// What the m ≠ 2 results say about their optimal-coordinate values (`optimal_note`).
pub fn optimal_nd_note(m: usize) -> String {
    format!(
        "minimum-perturbation coordinates for {m} shape variables: beta is the Q1 least-squares \
         minimiser on the n^{m} grid of `coords` (multilinear between the nodes; docs/physics.md \
         §8.5). Exact for that beta: displacement_optimal = beta(alpha0)^-1 g beta(alpha0) and \
         DA_opt = Ad_{{beta^-1}} DA in every coordinate plane; approximate: beta itself (nodal \
         values converge as h^2; A_opt jumps across cell faces). bvi_optimal and cbvi are null \
         (A_opt is discontinuous across faces; in 3 or more dimensions a closed gait bounds no \
         unique surface); displacement, bvi, cost and efficiency are in the system's base frame"
    )
}

/// A simulated gait seen in the optimal coordinates of [`OptimalCoordinatesNd`]: g_opt(t) =
/// β(α(0))⁻¹ g(t) β(α(t)) from g_opt(0) = identity (exact for the interpolated β, no second
/// integration).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptimalFrameMotion {
    /// (x, y, θ) of β(α₀)⁻¹ g(T) β(α₀) (the gait is closed: α(T) = α₀).
    pub displacement: [f64; 3],
    /// (t, x, y, θ) of g_opt(t) at the body simulation's trajectory times.
    pub trajectory: Vec<[f64; 4]>,
    /// β(α₀) as (x, y, θ).
    pub beta_start: [f64; 3],
    /// Nodes per axis of the coordinates.
    pub nodes: usize,
    /// Their box, one [lo, hi] per shape variable.
    pub domain: Vec<[f64; 2]>,
    /// The shape where β is the identity.
    pub reference: Vec<f64>,
}

/// A_opt, M and the DA_opt pairs at one grid point.
type GridPoint = (Matrix3xX<f64>, nalgebra::DMatrix<f64>, Vec<Vector3<f64>>);

fn xyz(v: &Vector3<f64>) -> [f64; 3] {
    [v.x, v.y, v.z]
}

impl OptimalCoordinatesNd {
    /// DA_opt for every pair (i, j), i < j, lexicographic: Ad_{β(α)⁻¹} DA_ij(α) (see the module
    /// docs), DA from [`crate::constraint_curvature`] on a physical system, else from fourth-order
    /// differences of the field's A ([`crate::ccf::derivatives_of`]).
    pub fn ccf(&self, alpha: &[f64]) -> Result<Vec<Vector3<f64>>> {
        let (pose, _) = self.beta(alpha)?;
        let body = match &self.system {
            Some(s) => crate::ccf::constraint_curvature(s, alpha)?,
            None => {
                let a = self.field.connection(alpha)?;
                let d = crate::ccf::derivatives_of(
                    &|y: &[f64]| self.field.connection(y),
                    alpha,
                    &self.field.kink_planes(),
                )?;
                crate::ccf::curvature_from(&a, &d)
            }
        };
        let ad = se2::adjoint(&pose.inverse());
        Ok(body.iter().map(|v| ad * v).collect())
    }

    /// The optimal-coordinate view of a body-frame simulation `body` of `gait`
    /// ([`OptimalFrameMotion`]); Err (naming t) where the gait leaves the box.
    pub fn motion(&self, gait: &Gait, body: &Simulation) -> Result<OptimalFrameMotion> {
        let (a0, _) = gait.sample(0.0);
        let (b0, _) = self.beta(&a0).map_err(|e| Error::AlongGait {
            t: 0.0,
            source: Box::new(e),
        })?;
        let b0_inv = b0.inverse();
        let mut trajectory = Vec::with_capacity(body.trajectory.len());
        for p in &body.trajectory {
            let (alpha, _) = gait.sample(p[0]);
            let (b, _) = self.beta(&alpha).map_err(|e| Error::AlongGait {
                t: p[0],
                source: Box::new(e),
            })?;
            let g = b0_inv * se2::pose(p[1], p[2], p[3]) * b;
            let c = se2::coordinates(&g);
            trajectory.push([p[0], c.x, c.y, c.z]);
        }
        let d = se2::coordinates(&(b0_inv * body.pose * b0));
        Ok(OptimalFrameMotion {
            displacement: xyz(&d),
            trajectory,
            beta_start: xyz(&se2::coordinates(&b0)),
            nodes: self.n,
            domain: self.domain().iter().map(|&(a, b)| [a, b]).collect(),
            reference: self.reference.clone(),
        })
    }

    /// A_opt, M and DA_opt (every pair, [`OptimalCoordinatesNd::ccf`]) on every point of `grid`
    /// (in parallel; `progress` once per finished point), in the layout of
    /// [`crate::ConnectionField`]. The first failing point, in grid order, is reported.
    pub fn field_on(
        &self,
        grid: &crate::ShapeGrid,
        progress: Option<&(dyn Fn() + Sync)>,
    ) -> Result<crate::ConnectionField> {
        let m = self.m;
        let values: Vec<Result<GridPoint>> = (0..grid.len())
            .into_par_iter()
            .map(|p| {
                let alpha = grid.point(p);
                let r = self
                    .connection(&alpha)
                    .and_then(|a| Ok((a, self.field.metric(&alpha)?, self.ccf(&alpha)?)));
                if let Some(tick) = progress {
                    tick();
                }
                r
            })
            .collect();
        let mut out = crate::ConnectionField {
            grid: grid.clone(),
            m,
            connection: Vec::with_capacity(grid.len() * 3 * m),
            metric: Vec::with_capacity(grid.len() * m * m),
            ccf: Vec::new(),
        };
        for v in values {
            let (a, metric, ccf) = v?;
            for r in 0..3 {
                for c in 0..m {
                    out.connection.push(a[(r, c)]);
                }
            }
            for r in 0..m {
                for c in 0..m {
                    out.metric.push(metric[(r, c)]);
                }
            }
            out.ccf.extend(ccf.iter().flat_map(|v| [v.x, v.y, v.z]));
        }
        Ok(out)
    }

    /// Mean over the box of |row r of A|² in the body and in the optimal coordinates, the
    /// functional the construction minimises, ∫_Ω |A_r|² dα / |Ω| (2^m Gauss points per cell,
    /// where A_opt is smooth): `([body x, y, θ], [optimal x, y, θ])`.
    pub fn mean_square_connection(&self) -> Result<([f64; 3], [f64; 3])> {
        let m = self.m;
        let cells = (self.n - 1).pow(m as u32);
        let gp = 1usize << m;
        let rows: Vec<Result<[f64; 6]>> = (0..cells * gp)
            .into_par_iter()
            .map(|k| {
                let (cell, q) = (k / gp, k % gp);
                let alpha: Vec<f64> = (0..m)
                    .map(|d| {
                        let c = (cell / (self.n - 1).pow((m - 1 - d) as u32)) % (self.n - 1);
                        self.lo[d] + (c as f64 + GAUSS2[(q >> d) & 1]) * self.h[d]
                    })
                    .collect();
                let b = self.field.connection(&alpha)?;
                let o = self.connection(&alpha)?;
                Ok([0, 1, 2, 3, 4, 5].map(|i| {
                    if i < 3 {
                        b.row(i).norm_squared()
                    } else {
                        o.row(i - 3).norm_squared()
                    }
                }))
            })
            .collect();
        let mut sum = [0.0; 6];
        for r in rows {
            let r = r?;
            for i in 0..6 {
                sum[i] += r[i];
            }
        }
        let k = (cells * gp) as f64;
        Ok((
            [sum[0] / k, sum[1] / k, sum[2] / k],
            [sum[3] / k, sum[4] / k, sum[5] / k],
        ))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_node_budget_keeps_three_dimensions_and_shrinks_four() {
        assert_eq!(nodes_within_budget(31, 1), 31);
        assert_eq!(nodes_within_budget(31, 3), 31);
        assert_eq!(nodes_within_budget(41, 3), 32);
        assert_eq!(nodes_within_budget(31, 4), 13);
        assert_eq!(nodes_within_budget(31, 5), 8);
        assert_eq!(nodes_within_budget(2, 3), 3);
    }
}
