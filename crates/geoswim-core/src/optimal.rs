//! Minimum-perturbation ("optimal") coordinates (docs/physics.md §4; Hatton &
//! Choset; the reference program's `optimize_coordinate_choice`).
//!
//! A shape-dependent change of body frame β(α) = (β_x, β_y, β_θ) ∈ SE(2),
//! g_opt = g β(α), gives the exact connection
//!
//! A_opt = Ad_{β⁻¹} A − J_β,  J_β column i = β⁻¹ ∂β/∂αᵢ, i.e.
//! A_opt,θ = A_θ − ∇β_θ and
//! A_opt,xy = R(β_θ)ᵀ [A_x − ∇β_x − β_y A_θ ; A_y − ∇β_y + β_x A_θ].
//!
//! Rotations keep lengths, so ∫|A_opt|² dα splits into two least-squares
//! problems solved one after the other over the shape domain Ω with natural
//! boundary conditions:
//!
//! 1. rotation: min ∫ |A_θ − ∇β_θ|² (a Neumann Poisson problem);
//! 2. translation: min ∫ |A_x − ∇β_x − β_y A_θ|² + |A_y − ∇β_y + β_x A_θ|².
//!
//! Both are discretised with bilinear (Q1) finite elements on a uniform grid
//! (2×2 Gauss points per cell, the exact A at each), assembled as sparse
//! symmetric positive definite systems and solved by faer's sparse Cholesky.
//! The normalisation β(α_ref) = identity (α_ref = 0 when 0 lies in the domain,
//! else its centre) is exact: the rotation's free constant is shifted, and
//! the translation is minimised under the two linear constraints by Lagrange
//! multipliers.
//!
//! Between the nodes β is the natural bicubic spline through the nodal values
//! and J_β uses the spline's exact derivative, so A_opt is a true change of
//! frame: a closed gait's displacement in optimal coordinates equals
//! β(α₀)⁻¹ g β(α₀) up to integration error. (The reference program
//! interpolates linearly and differentiates by finite differences.)

use faer::Mat;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use nalgebra::{DMatrix, Isometry2, Matrix3xX, Vector3};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::field::{ConnectionSource, ShapeField};
use crate::gait::Gait;
use crate::se2;
use crate::spline::Spline2;
use crate::system::System;

/// Optimal coordinates of a system (or of any [`ShapeField`], e.g. a data-defined
/// connection) over a rectangular shape domain.
#[derive(Debug, Clone)]
pub struct OptimalCoordinates {
    field: std::sync::Arc<dyn ShapeField>,
    system: Option<System>,
    nodes: usize,
    lo: [f64; 2],
    h: [f64; 2],
    reference: [f64; 2],
    /// β_x, β_y, β_θ.
    beta: [Spline2; 3],
    /// Nodal values of β (x, y, θ), row-major over (i along α₁, j along α₂).
    nodal: [Vec<f64>; 3],
    /// DA_opt at the nodes, computed on first use.
    ccf_splines: std::sync::OnceLock<[Spline2; 3]>,
}

/// Why a base-frame result of `m` ≠ 2 shape variables has no optimal-coordinate values (the
/// text the CLI's and Python's m ≠ 2 results carry as `optimal_note` where the m-D coordinates
/// were not solved: `optimize`, `simulate_body`): the construction of this module (two
/// Poisson-type problems on a rectangle of the plane) and the cBVI need m = 2; the m-D
/// coordinates of [`crate::OptimalCoordinatesNd`] are solved by `simulate` for its
/// `displacement_optimal`, which then carries [`crate::optimal_nd_note`] instead.
pub fn optimal_coordinates_note(m: usize) -> String {
    format!(
        "this result is in the system's base frame (displacement, BVI, cost and efficiency); \
         this system has {m} shape variables, so its values in minimum-perturbation \
         coordinates (displacement_optimal, bvi_optimal, cbvi) are null here: the cBVI and the \
         2-D optimal coordinates need 2, while `geoswim simulate` / `geoswim.simulate` solve the \
         m-D coordinates for displacement_optimal (physics.md §8.5)"
    )
}

const GAUSS2: [f64; 2] = [0.211_324_865_405_187_1, 0.788_675_134_594_812_9];

impl OptimalCoordinates {
    /// Solves for β on an n×n finite-element grid over `ranges` (two shape variables).
    pub fn new(system: &System, n: usize, ranges: &[(f64, f64)]) -> Result<Self> {
        let mut oc = Self::from_field(std::sync::Arc::new(system.clone()), n, ranges)?;
        oc.system = Some(system.clone());
        Ok(oc)
    }

    /// Solves for β of any shape field (its A at the Gauss points of the elements; every one
    /// must lie where the field is defined, e.g. inside an empirical connection's support).
    pub fn from_field(
        field: std::sync::Arc<dyn ShapeField>,
        n: usize,
        ranges: &[(f64, f64)],
    ) -> Result<Self> {
        if field.n_shapes() != 2 || ranges.len() != 2 {
            return Err(Error::invalid(
                "coords",
                format!(
                    "optimal coordinates need 2 shape variables, the system has {}",
                    field.n_shapes()
                ),
            ));
        }
        let elements = FiniteElements::new(n, ranges)?;
        Self::from_field_on(field, &elements)
    }

    /// [`OptimalCoordinates::from_field`] on prepared finite elements (the same result bit for
    /// bit): many fields on one grid, e.g. the draws of a bootstrap, share the parts of the
    /// solve that do not depend on A.
    pub fn from_field_on(
        field: std::sync::Arc<dyn ShapeField>,
        elements: &FiniteElements,
    ) -> Result<Self> {
        let (n, ranges) = (elements.n, &elements.ranges[..]);
        let system = &*field;
        // n ≥ 3 and the ranges were checked by `FiniteElements::new`.
        if system.n_shapes() != 2 {
            return Err(Error::invalid(
                "coords",
                format!(
                    "optimal coordinates need 2 shape variables, the system has {}",
                    system.n_shapes()
                ),
            ));
        }
        let lo = [ranges[0].0, ranges[1].0];
        let h = [
            (ranges[0].1 - lo[0]) / (n - 1) as f64,
            (ranges[1].1 - lo[1]) / (n - 1) as f64,
        ];
        let reference = [0, 1].map(|d| {
            let (a, b) = ranges[d];
            if a <= 0.0 && 0.0 <= b {
                0.0
            } else {
                0.5 * (a + b)
            }
        });
        // exact A at the 2×2 Gauss points of every cell, in parallel
        let cells = (n - 1) * (n - 1);
        let samples: Vec<Result<Matrix3xX<f64>>> = (0..cells * 4)
            .into_par_iter()
            .map(|k| {
                let (cell, q) = (k / 4, k % 4);
                let (ci, cj) = (cell / (n - 1), cell % (n - 1));
                let x = lo[0] + (ci as f64 + GAUSS2[q / 2]) * h[0];
                let y = lo[1] + (cj as f64 + GAUSS2[q % 2]) * h[1];
                ShapeField::connection(system, &[x, y])
            })
            .collect();
        let mut a_q = Vec::with_capacity(samples.len());
        for s in samples {
            a_q.push(s?);
        }
        let theta = solve_rotation(n, h, &a_q, elements)?;
        let spline = |v: &[f64]| Spline2::new(lo[0], h[0], n, lo[1], h[1], n, v);
        let mut theta_nodes = theta;
        let shift = spline(&theta_nodes).eval(reference[0], reference[1]).0;
        theta_nodes.iter_mut().for_each(|t| *t -= shift);
        let theta_spline = spline(&theta_nodes);
        let weights = theta_spline.cardinal_weights(reference[0], reference[1]);
        let (bx, by) = solve_translation(n, h, &a_q, &weights, elements)?;
        let beta = [spline(&bx), spline(&by), theta_spline];
        Ok(Self {
            field: field.clone(),
            system: None,
            nodes: n,
            lo,
            h,
            reference,
            beta,
            nodal: [bx, by, theta_nodes],
            ccf_splines: std::sync::OnceLock::new(),
        })
    }

    /// The physical system, if the coordinates were built on one ([`OptimalCoordinates::new`]).
    pub fn system(&self) -> Option<&System> {
        self.system.as_ref()
    }

    /// The field the coordinates were built on (the system, or a data-defined connection).
    pub fn field(&self) -> &dyn ShapeField {
        &*self.field
    }

    /// Nodes per axis of the finite-element grid.
    pub fn nodes(&self) -> usize {
        self.nodes
    }

    /// The domain, one (lo, hi) per shape variable.
    pub fn domain(&self) -> [(f64, f64); 2] {
        [0, 1].map(|d| (self.lo[d], self.lo[d] + self.h[d] * (self.nodes - 1) as f64))
    }

    /// The shape where β is the identity.
    pub fn reference(&self) -> [f64; 2] {
        self.reference
    }

    /// Nodal values of β_x, β_y, β_θ (n×n, row-major, α₁ slowest).
    pub fn nodal_beta(&self) -> &[Vec<f64>; 3] {
        &self.nodal
    }

    fn check_domain(&self, alpha: &[f64]) -> Result<()> {
        self.field.check_shape(alpha)?;
        for d in 0..2 {
            let (a, b) = self.domain()[d];
            // room for the difference stencils of the CCF at the boundary
            let slack = (0.05 * self.h[d])
                .max(4.0 * crate::ccf::DIFFERENCE_STEP * b.abs().max(a.abs()).max(1.0));
            if alpha[d] < a - slack || alpha[d] > b + slack {
                return Err(Error::OutsideDomain {
                    shape: alpha.to_vec(),
                    domain: self.domain().to_vec(),
                });
            }
        }
        Ok(())
    }

    /// β(α) and its body-velocity Jacobian J_β (column i = β⁻¹ ∂β/∂αᵢ).
    pub fn beta(&self, alpha: &[f64]) -> Result<(Isometry2<f64>, Matrix3xX<f64>)> {
        self.check_domain(alpha)?;
        let [bx, by, bt] = [0, 1, 2].map(|k| self.beta[k].eval(alpha[0], alpha[1]));
        let pose = se2::pose(bx.0, by.0, bt.0);
        let (s, c) = bt.0.sin_cos();
        let mut j = Matrix3xX::zeros(2);
        for i in 0..2 {
            j[(0, i)] = c * bx.1[i] + s * by.1[i];
            j[(1, i)] = -s * bx.1[i] + c * by.1[i];
            j[(2, i)] = bt.1[i];
        }
        Ok((pose, j))
    }

    /// A_opt(α) = Ad_{β⁻¹} A − J_β, with the exact A.
    pub fn connection(&self, alpha: &[f64]) -> Result<Matrix3xX<f64>> {
        let (pose, j) = self.beta(alpha)?;
        let a = self.field.connection(alpha)?;
        Ok(se2::adjoint(&pose.inverse()) * a - j)
    }
}

impl OptimalCoordinates {
    /// The CCF in optimal coordinates, DA_opt = −(∂A_opt,2/∂α₁ − ∂A_opt,1/∂α₂) + [A_opt,1, A_opt,2].
    /// On a kink plane of the system, the mean of the one-sided limits
    /// ([`crate::ccf::symmetric_mean`]).
    pub fn ccf(&self, alpha: &[f64]) -> Result<Vector3<f64>> {
        let kinks = self.field.kink_planes();
        let one = |x: &[f64]| -> Result<Vector3<f64>> {
            let a = self.connection(x)?;
            let d = crate::ccf::derivatives_of(&|y: &[f64]| self.connection(y), x, &kinks)?;
            Ok(crate::ccf::curvature_from(&a, &d)[0])
        };
        crate::ccf::symmetric_mean(
            alpha,
            &crate::ccf::kinks_at(alpha, &kinks),
            &one,
            |a, b| a + b,
            |a, s| a * s,
        )
    }

    /// DA_opt at the finite-element nodes (computed once, in parallel), as splines.
    fn ccf_field(&self) -> Result<&[Spline2; 3]> {
        if let Some(f) = self.ccf_splines.get() {
            return Ok(f);
        }
        let n = self.nodes;
        let values: Vec<Result<Vector3<f64>>> = (0..n * n)
            .into_par_iter()
            .map(|k| {
                self.ccf(&[
                    self.lo[0] + (k / n) as f64 * self.h[0],
                    self.lo[1] + (k % n) as f64 * self.h[1],
                ])
            })
            .collect();
        let mut comps = [vec![0.0; n * n], vec![0.0; n * n], vec![0.0; n * n]];
        for (k, v) in values.into_iter().enumerate() {
            let v = v?;
            for c in 0..3 {
                comps[c][k] = v[c];
            }
        }
        let splines =
            comps.map(|v| Spline2::new(self.lo[0], self.h[0], n, self.lo[1], self.h[1], n, &v));
        Ok(self.ccf_splines.get_or_init(|| splines))
    }

    /// Corrected body-velocity integral: the signed area integral of DA_opt over
    /// the region the gait encloses, ∬ w(α) DA_opt dα with w the winding number
    /// (non-convex and self-crossing gaits included). Computed by Green's
    /// theorem as ∮ F dα₂ with F(α₁, α₂) = ∫_{lo₁}^{α₁} DA_opt(s, α₂) ds, on the
    /// bicubic spline of DA_opt at the finite-element nodes (exact on each
    /// spline piece with two Gauss points per cell).
    pub fn corrected_bvi(&self, gait: &Gait) -> Result<Vector3<f64>> {
        gait.validate()?;
        if gait.dim() != 2 {
            return Err(Error::ShapeDimension {
                expected: 2,
                got: gait.dim(),
            });
        }
        let field = self.ccf_field()?;
        let panels = 256;
        let gauss = crate::quadrature::GaussLegendre::new(4);
        let mut total = Vector3::zeros();
        for p in 0..panels {
            for (x, w) in gauss.nodes.iter().zip(&gauss.weights) {
                let t = (p as f64 + x) / panels as f64;
                let (alpha, rate) = gait.sample(t);
                self.check_domain(&alpha).map_err(|e| Error::AlongGait {
                    t,
                    source: Box::new(e),
                })?;
                let big_f = self.strip_integral(field, alpha[0], alpha[1]);
                total += big_f * (rate[1] * w / panels as f64);
            }
        }
        Ok(total)
    }

    /// ∫_{lo₁}^{x} DA_opt(s, y) ds on the spline, two Gauss points per cell.
    fn strip_integral(&self, field: &[Spline2; 3], x: f64, y: f64) -> Vector3<f64> {
        let mut acc = Vector3::zeros();
        let mut a = self.lo[0];
        while a < x {
            let b = (a + self.h[0]).min(x);
            for g in GAUSS2 {
                let s = a + g * (b - a);
                for c in 0..3 {
                    acc[c] += 0.5 * (b - a) * field[c].eval(s, y).0;
                }
            }
            a = b;
        }
        acc
    }
}

impl ConnectionSource for OptimalCoordinates {
    fn connection_and_metric(&self, alpha: &[f64]) -> Result<(Matrix3xX<f64>, DMatrix<f64>)> {
        let (pose, j) = self.beta(alpha)?;
        let (a, m) = self.field.connection_and_metric(alpha)?;
        Ok((se2::adjoint(&pose.inverse()) * a - j, m))
    }
    fn n_shapes(&self) -> usize {
        2
    }
    /// β is smooth, so A_opt jumps or kinks where the system's A does.
    fn kink_planes(&self) -> Vec<(usize, f64)> {
        self.field.kink_planes()
    }
}

/// Q1 shape functions and their gradients at local (ξ, η) of a cell of size h.
fn q1(xi: f64, eta: f64, h: [f64; 2]) -> [(f64, [f64; 2]); 4] {
    // corners in order (0,0), (1,0), (0,1), (1,1) in (ξ, η)
    [
        (
            (1.0 - xi) * (1.0 - eta),
            [-(1.0 - eta) / h[0], -(1.0 - xi) / h[1]],
        ),
        (xi * (1.0 - eta), [(1.0 - eta) / h[0], -xi / h[1]]),
        ((1.0 - xi) * eta, [-eta / h[0], (1.0 - xi) / h[1]]),
        (xi * eta, [eta / h[0], xi / h[1]]),
    ]
}

fn corner_nodes(n: usize, ci: usize, cj: usize) -> [usize; 4] {
    [
        ci * n + cj,
        (ci + 1) * n + cj,
        ci * n + cj + 1,
        (ci + 1) * n + cj + 1,
    ]
}

fn sparse(dim: usize, triplets: &[Triplet<usize, usize, f64>]) -> Result<SparseColMat<usize, f64>> {
    SparseColMat::try_new_from_triplets(dim, dim, triplets).map_err(|e| {
        Error::invalid(
            "coords",
            format!("cannot assemble the finite-element system: {e:?}"),
        )
    })
}

/// The Cholesky factor of K (`dofs` × `dofs`, triplets `trip`) with node 0's row and column
/// removed; Err when it is not positive definite.
fn held_at_node0_factor(
    dofs: usize,
    trip: &[(usize, usize, f64)],
) -> Result<faer::sparse::linalg::solvers::Llt<usize, f64>> {
    let reduced: Vec<Triplet<usize, usize, f64>> = trip
        .iter()
        .filter(|(i, j, _)| *i != 0 && *j != 0)
        .map(|&(i, j, v)| Triplet::new(i - 1, j - 1, v))
        .collect();
    sparse(dofs - 1, &reduced)?
        .sp_cholesky(faer::Side::Lower)
        .map_err(|e| {
            Error::invalid(
                "coords",
                format!("rotation system is not positive definite: {e:?}"),
            )
        })
}

/// The rotation problem's solve, for any m: K φ = b with the node 0 held at φ₀ = 0 (its row
/// and column removed, which leaves K symmetric positive definite on a connected mesh).
pub(crate) fn solve_held_at_node0(
    dofs: usize,
    trip: &[(usize, usize, f64)],
    rhs: &[f64],
) -> Result<Vec<f64>> {
    let llt = held_at_node0_factor(dofs, trip)?;
    let x = llt.solve(&Mat::from_fn(dofs - 1, 1, |i, _| rhs[i + 1]));
    let mut phi = vec![0.0; dofs];
    for i in 1..dofs {
        phi[i] = x[(i - 1, 0)];
    }
    Ok(phi)
}

/// The translation problem's solve, for any m: z = (β_x nodes, β_y nodes) minimising
/// ½ zᵀK z − bᵀz subject to C z = 0, C = [wᵀ 0; 0 wᵀ] (β_x(α_ref) = β_y(α_ref) = 0 through the
/// interpolation weights w of the reference shape), by Lagrange multipliers:
/// S = C K⁻¹ Cᵀ (2×2), λ = S⁻¹ C K⁻¹ b, z = K⁻¹ b − K⁻¹ Cᵀ λ.
pub(crate) fn solve_pinned_pair(
    trip: &[Triplet<usize, usize, f64>],
    rhs: &[f64],
    weights: &[f64],
) -> Result<Vec<f64>> {
    let nn = weights.len();
    let dofs = 2 * nn;
    let llt = sparse(dofs, trip)?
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
    pinned_pair_solution(&llt, rhs, weights)
}

/// [`solve_pinned_pair`] with the factor of K.
fn pinned_pair_solution(
    llt: &faer::sparse::linalg::solvers::Llt<usize, f64>,
    rhs: &[f64],
    weights: &[f64],
) -> Result<Vec<f64>> {
    let nn = weights.len();
    let dofs = 2 * nn;
    // columns: b, Cᵀ's column for β_x, Cᵀ's column for β_y
    let b = Mat::from_fn(dofs, 3, |i, c| match c {
        0 => rhs[i],
        1 if i < nn => weights[i],
        2 if i >= nn => weights[i - nn],
        _ => 0.0,
    });
    let x = llt.solve(&b);
    let c_dot = |col: usize, part: usize| -> f64 {
        (0..nn).map(|i| weights[i] * x[(part * nn + i, col)]).sum()
    };
    let s = nalgebra::Matrix2::new(c_dot(1, 0), c_dot(2, 0), c_dot(1, 1), c_dot(2, 1));
    let cz = nalgebra::Vector2::new(c_dot(0, 0), c_dot(0, 1));
    let lambda = s
        .try_inverse()
        .ok_or_else(|| Error::invalid("coords", "cannot pin β at the reference shape"))?
        * cz;
    Ok((0..dofs)
        .map(|i| x[(i, 0)] - x[(i, 1)] * lambda[0] - x[(i, 2)] * lambda[1])
        .collect())
}

/// The grid-only parts of the finite-element solve of [`OptimalCoordinates`]: the rotation
/// problem's stiffness matrix K_ij = ∫∇Nᵢ·∇Nⱼ (node 0 held) and its Cholesky factor, and the
/// translation problem's sparsity pattern and symbolic factorisation (its values depend on
/// A_θ). Prepared once, it serves every field on the same grid
/// ([`OptimalCoordinates::from_field_on`]).
#[derive(Debug, Clone)]
pub struct FiniteElements {
    n: usize,
    ranges: [(f64, f64); 2],
    rotation: faer::sparse::linalg::solvers::Llt<usize, f64>,
    translation: (
        faer::sparse::SymbolicSparseColMat<usize>,
        faer::sparse::Argsort<usize>,
        faer::sparse::linalg::solvers::SymbolicLlt<usize>,
    ),
}

impl FiniteElements {
    /// The finite elements of an n×n grid over `ranges` (two shape variables).
    pub fn new(n: usize, ranges: &[(f64, f64)]) -> Result<Self> {
        if ranges.len() != 2 {
            return Err(Error::invalid(
                "coords",
                format!(
                    "optimal coordinates need 2 shape variables, got {} ranges",
                    ranges.len()
                ),
            ));
        }
        if n < 3 {
            return Err(Error::invalid(
                "coords.nodes",
                format!("need at least 3 nodes per axis, got {n}"),
            ));
        }
        for (lo, hi) in ranges {
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(Error::invalid(
                    "coords.range",
                    format!("need finite lo < hi, got {ranges:?}"),
                ));
            }
        }
        let h = [
            (ranges[0].1 - ranges[0].0) / (n - 1) as f64,
            (ranges[1].1 - ranges[1].0) / (n - 1) as f64,
        ];
        // rotation: K with node 0's row and column removed
        let dofs = n * n;
        let mut trip = Vec::new();
        each_gauss_point(n, h, |_, nodes, f, w| {
            for (li, &ni) in nodes.iter().enumerate() {
                let gi = f[li].1;
                for (lj, &nj) in nodes.iter().enumerate() {
                    let gj = f[lj].1;
                    trip.push((ni, nj, w * (gi[0] * gj[0] + gi[1] * gj[1])));
                }
            }
        });
        let rotation = held_at_node0_factor(dofs, &trip)?;
        // translation: the pattern of translation_values' entries
        let mut idx = Vec::new();
        translation_entries(n, h, None, |i, j, _| {
            idx.push(faer::sparse::Pair { row: i, col: j })
        });
        let (symbolic, argsort) =
            faer::sparse::SymbolicSparseColMat::try_new_from_indices(2 * dofs, 2 * dofs, &idx)
                .map_err(|e| {
                    Error::invalid(
                        "coords",
                        format!("cannot assemble the finite-element system: {e:?}"),
                    )
                })?;
        let llt = faer::sparse::linalg::solvers::SymbolicLlt::try_new(
            symbolic.as_ref(),
            faer::Side::Lower,
        )
        .map_err(|e| {
            Error::invalid(
                "coords",
                format!("cannot factor the finite-element system: {e:?}"),
            )
        })?;
        Ok(FiniteElements {
            n,
            ranges: [ranges[0], ranges[1]],
            rotation,
            translation: (symbolic, argsort, llt),
        })
    }

    /// Nodes per axis.
    pub fn nodes(&self) -> usize {
        self.n
    }
}

/// Visits every 2×2 Gauss point of every cell of the n×n grid of spacing `h`, in cell order:
/// `visit(point, corner nodes, (Nᵢ, ∇Nᵢ) of the four corners there, weight)`, `point` the
/// index of A at that point (cell · 4 + q) and the weight ¼ h₁h₂ (the cell's area over its four
/// points), so that Σ visit ≈ ∫ over the grid.
fn each_gauss_point(
    n: usize,
    h: [f64; 2],
    mut visit: impl FnMut(usize, &[usize; 4], &[(f64, [f64; 2]); 4], f64),
) {
    let w = 0.25 * h[0] * h[1];
    for ci in 0..n - 1 {
        for cj in 0..n - 1 {
            let nodes = corner_nodes(n, ci, cj);
            for q in 0..4 {
                let f = q1(GAUSS2[q / 2], GAUSS2[q % 2], h);
                visit((ci * (n - 1) + cj) * 4 + q, &nodes, &f, w);
            }
        }
    }
}

/// Rotation: K φ = b with K_ij = ∫∇Nᵢ·∇Nⱼ (factored in `elements`), bᵢ = ∫∇Nᵢ·A_θ; node 0
/// held at 0.
fn solve_rotation(
    n: usize,
    h: [f64; 2],
    a_q: &[Matrix3xX<f64>],
    elements: &FiniteElements,
) -> Result<Vec<f64>> {
    let dofs = n * n;
    let mut rhs = vec![0.0; dofs];
    each_gauss_point(n, h, |point, nodes, f, w| {
        let a = &a_q[point];
        let at = [a[(2, 0)], a[(2, 1)]];
        for (li, &ni) in nodes.iter().enumerate() {
            let gi = f[li].1;
            rhs[ni] += w * (gi[0] * at[0] + gi[1] * at[1]);
        }
    });
    // node 0 held; the constant is shifted later
    let x = elements
        .rotation
        .solve(&Mat::from_fn(dofs - 1, 1, |i, _| rhs[i + 1]));
    let mut phi = vec![0.0; dofs];
    for i in 1..dofs {
        phi[i] = x[(i - 1, 0)];
    }
    Ok(phi)
}

/// The translation problem's matrix entries (row, column, value) in assembly order, and with
/// A at the Gauss points its right-hand side (None: the pattern only, values 0).
fn translation_entries(
    n: usize,
    h: [f64; 2],
    a_q: Option<(&[Matrix3xX<f64>], &mut [f64])>,
    mut emit: impl FnMut(usize, usize, f64),
) {
    let nn = n * n;
    let mut a_q = a_q;
    let dot = |u: [f64; 2], v: [f64; 2]| u[0] * v[0] + u[1] * v[1];
    each_gauss_point(n, h, |point, nodes, f, w| {
        let Some((aq, rhs)) = a_q.as_mut() else {
            for &ni in nodes {
                for &nj in nodes {
                    emit(ni, nj, 0.0);
                    emit(nn + ni, nn + nj, 0.0);
                    emit(ni, nn + nj, 0.0);
                    emit(nn + nj, ni, 0.0);
                }
            }
            return;
        };
        let a = &aq[point];
        let ax = [a[(0, 0)], a[(0, 1)]];
        let ay = [a[(1, 0)], a[(1, 1)]];
        let at = [a[(2, 0)], a[(2, 1)]];
        let at2 = at[0] * at[0] + at[1] * at[1];
        for (li, &ni) in nodes.iter().enumerate() {
            let (ni_v, gi) = f[li];
            rhs[ni] += w * (dot(gi, ax) - ni_v * dot(at, ay));
            rhs[nn + ni] += w * (ni_v * dot(at, ax) + dot(gi, ay));
            for (lj, &nj) in nodes.iter().enumerate() {
                let (nj_v, gj) = f[lj];
                let diag = dot(gi, gj) + ni_v * nj_v * at2;
                let xy = dot(gi, at) * nj_v - ni_v * dot(at, gj);
                emit(ni, nj, w * diag);
                emit(nn + ni, nn + nj, w * diag);
                emit(ni, nn + nj, w * xy);
                emit(nn + nj, ni, w * xy);
            }
        }
    });
}

/// Translation: the normal equations of
/// ∫ |∇β_x + β_y a_θ − a_x|² + |∇β_y − β_x a_θ − a_y|², with β_x(α_ref) = β_y(α_ref) = 0
/// imposed through the spline weights `w` by Lagrange multipliers (the pattern and symbolic
/// factorisation from `elements`).
fn solve_translation(
    n: usize,
    h: [f64; 2],
    a_q: &[Matrix3xX<f64>],
    weights: &[f64],
    elements: &FiniteElements,
) -> Result<(Vec<f64>, Vec<f64>)> {
    let nn = n * n;
    let dofs = 2 * nn;
    let mut rhs = vec![0.0; dofs];
    let mut values = Vec::with_capacity(256 * (n - 1) * (n - 1));
    translation_entries(n, h, Some((a_q, &mut rhs)), |_, _, v| values.push(v));
    let (symbolic, argsort, llt) = &elements.translation;
    let mat = SparseColMat::new_from_argsort(symbolic.clone(), argsort, &values).map_err(|e| {
        Error::invalid(
            "coords",
            format!("cannot assemble the finite-element system: {e:?}"),
        )
    })?;
    let llt = faer::sparse::linalg::solvers::Llt::try_new_with_symbolic(
        llt.clone(),
        mat.as_ref(),
        faer::Side::Lower,
    )
    .map_err(|e| {
        Error::invalid(
            "coords",
            format!(
                "the translation part of the optimal coordinates is singular ({e:?}): \
                 A_θ vanishes on the whole domain"
            ),
        )
    })?;
    let sol = pinned_pair_solution(&llt, &rhs, weights)?;
    Ok((sol[..nn].to_vec(), sol[nn..].to_vec()))
}
