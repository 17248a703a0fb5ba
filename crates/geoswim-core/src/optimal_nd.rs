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
//! The CLI and Python still report m ≠ 2 results in the base frame
//! ([`crate::optimal_coordinates_note`]); this is the library construction they can build on.

use std::sync::Arc;

use faer::Mat;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use nalgebra::{Isometry2, Matrix3xX};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::field::ShapeField;
use crate::se2;

const GAUSS2: [f64; 2] = [0.211_324_865_405_187_1, 0.788_675_134_594_812_9];

/// Largest number of nodes n^m.
pub const MAX_NODES: usize = 250_000;

/// Minimum-perturbation coordinates of a field of m shape variables over a box.
#[derive(Debug, Clone)]
pub struct OptimalCoordinatesNd {
    field: Arc<dyn ShapeField>,
    m: usize,
    n: usize,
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

fn sparse(dim: usize, triplets: &[Triplet<usize, usize, f64>]) -> Result<SparseColMat<usize, f64>> {
    SparseColMat::try_new_from_triplets(dim, dim, triplets).map_err(|e| {
        Error::invalid(
            "coords",
            format!("cannot assemble the finite-element system: {e:?}"),
        )
    })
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
        let reduced: Vec<Triplet<usize, usize, f64>> = trip
            .iter()
            .filter(|(i, j, _)| *i != 0 && *j != 0)
            .map(|&(i, j, v)| Triplet::new(i - 1, j - 1, v))
            .collect();
        let llt = sparse(nodes - 1, &reduced)?
            .sp_cholesky(faer::Side::Lower)
            .map_err(|e| {
                Error::invalid(
                    "coords",
                    format!("rotation system is not positive definite: {e:?}"),
                )
            })?;
        let x = llt.solve(&Mat::from_fn(nodes - 1, 1, |i, _| rhs[i + 1]));
        let mut theta = vec![0.0; nodes];
        for i in 1..nodes {
            theta[i] = x[(i - 1, 0)];
        }
        let mut oc = OptimalCoordinatesNd {
            field: field.clone(),
            m,
            n,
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
        let llt = sparse(dofs, &trip)?
            .sp_cholesky(faer::Side::Lower)
            .map_err(|e| {
                Error::invalid(
                    "coords",
                    format!(
                        "the translation part of the optimal coordinates is singular ({e:?}): \
                         A_θ vanishes on the whole domain"
                    ),
                )
            })?;
        let mut cw = vec![0.0; nodes];
        for &(k, c) in &weights {
            cw[k] += c;
        }
        let b = Mat::from_fn(dofs, 3, |i, c| match c {
            0 => rhs[i],
            1 if i < nodes => cw[i],
            2 if i >= nodes => cw[i - nodes],
            _ => 0.0,
        });
        let x = llt.solve(&b);
        // Schur complement S = C K⁻¹ Cᵀ (2×2), λ = S⁻¹ C z, β = z − K⁻¹Cᵀ λ
        let c_dot = |col: usize, part: usize| -> f64 {
            (0..nodes).map(|i| cw[i] * x[(part * nodes + i, col)]).sum()
        };
        let s = nalgebra::Matrix2::new(c_dot(1, 0), c_dot(2, 0), c_dot(1, 1), c_dot(2, 1));
        let cz = nalgebra::Vector2::new(c_dot(0, 0), c_dot(0, 1));
        let lambda = s
            .try_inverse()
            .ok_or_else(|| Error::invalid("coords", "cannot pin β at the reference shape"))?
            * cz;
        for i in 0..dofs {
            let v = x[(i, 0)] - x[(i, 1)] * lambda[0] - x[(i, 2)] * lambda[1];
            oc.nodal[i / nodes][i % nodes] = v;
        }
        Ok(oc)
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

    /// A_opt(α) = Ad_{β⁻¹} A − J_β, with the field's exact A.
    pub fn connection(&self, alpha: &[f64]) -> Result<Matrix3xX<f64>> {
        let (pose, j) = self.beta(alpha)?;
        let a = self.field.connection(alpha)?;
        Ok(se2::adjoint(&pose.inverse()) * a - j)
    }
}
