//! The metric-stretched shape space (thesis fig. 5.2b; the reference program's "stretch"
//! option): a map s = Φ(α) of a 2-D shape window into the plane under which the power metric
//! M(α) becomes nearly Euclidean, so that its ellipses turn into near-circles and a gait's
//! drawn length is its cost.
//!
//! # Equations
//!
//! A map Φ is an isometry of (window, M) onto its image when its pulled-back metric equals M:
//! ∂Φᵀ∂Φ = M(α). Such a Φ exists only where M is flat (Gaussian curvature K(M) = 0); the power
//! metrics of swimmers are curved, so Φ is the plane embedding of least distortion of a graph:
//!
//! * **Nodes**: a uniform n₁ × n₂ grid αᵢ over the window, unknown positions pᵢ ∈ ℝ².
//! * **Edges**: every node to its 8 neighbours (axial and diagonal: the diagonals keep cells
//!   from shearing freely), with the midpoint metric length
//!   ℓᵢⱼ = √(Δαᵀ M(ᾱ) Δα), Δα = αⱼ − αᵢ, ᾱ = (αᵢ + αⱼ)/2 (second order in the spacing).
//! * **Distortion** (weighted stress, relative edge errors): σ(p) = Σ wᵢⱼ (‖pᵢ − pⱼ‖ − ℓᵢⱼ)²,
//!   wᵢⱼ = ℓᵢⱼ⁻².
//! * **Minimiser**: stress majorisation (SMACOF; de Leeuw 1977, Gansner–Koren–North 2004).
//!   With the weighted Laplacian V = Σ wᵢⱼ (eᵢ − eⱼ)(eᵢ − eⱼ)ᵀ and B(p) with
//!   bᵢⱼ = −wᵢⱼ ℓᵢⱼ / ‖pᵢ − pⱼ‖ (i ≠ j), bᵢᵢ = −Σⱼ bᵢⱼ, the Guttman transform
//!   p⁺ = V⁺ B(p) p never increases σ. V is factored once (sparse Cholesky, node 0 held
//!   fixed, which removes the translation null space); each iteration is one
//!   back-substitution. It stops when σ falls by less than `tolerance` · σ in an iteration.
//! * **Start**: the linear map p⁰ᵢ = M(α_c)^{1/2} (αᵢ − α_c) of the metric at the window
//!   centre α_c (exact when M is constant).
//! * **Normal form**: the rigid motion that best matches p⁰ (orthogonal Procrustes, proper
//!   rotation), then Φ(α_c) = 0; so the stretched axes stay close to the shape axes.
//! * **Map of any shape**: Φ(α) is the natural bicubic spline of the node positions
//!   ([`crate::spline::Spline2`]), its Jacobian ∂Φ the exact derivative of that spline;
//!   outside the window the end cubics continue.
//!
//! # How close to isometric
//!
//! [`StretchQuality`] reports the relative edge-length errors |‖pᵢ − pⱼ‖ − ℓᵢⱼ| / ℓᵢⱼ
//! (median, max) and, at each cell centre, the principal stretches of Φ against M: the
//! square roots σ₁ ≥ σ₂ of the eigenvalues of M⁻¹ ∂Φᵀ∂Φ (1, 1 for an isometry); the
//! anisotropy σ₁/σ₂ is how far the image of a metric circle is from a circle (an ellipse
//! with axis ratio σ₁/σ₂). Measured values for the presets are in docs/stretch.md.

use faer::Mat;
use faer::linalg::solvers::Solve;
use faer::sparse::{SparseColMat, Triplet};
use rayon::prelude::*;

use crate::error::{Error, Result};
use crate::spline::Spline2;
use crate::system::System;

/// A symmetric 2 × 2 metric [[m₁₁, m₁₂], [m₁₂, m₂₂]].
pub type Metric2 = [[f64; 2]; 2];

/// Where the iteration starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum StretchStart {
    /// p⁰ = M(α_c)^{1/2} (α − α_c) (the default).
    #[default]
    CentreMetric,
    /// p⁰ = α − α_c (the shape coordinates themselves; for tests of the iteration).
    Identity,
}

/// Settings of [`stretch_embedding`].
#[derive(Debug, Clone, PartialEq)]
pub struct StretchSettings {
    /// Nodes per axis (≥ 3).
    pub nodes: usize,
    /// Largest number of majorisation steps.
    pub max_iterations: usize,
    /// Stop when the stress falls by less than `tolerance` · stress in one step.
    pub tolerance: f64,
    /// Start of the iteration.
    pub start: StretchStart,
}

impl Default for StretchSettings {
    fn default() -> Self {
        Self {
            nodes: 31,
            max_iterations: 20_000,
            tolerance: 1e-9,
            start: StretchStart::CentreMetric,
        }
    }
}

/// How close to an isometry an embedding is (see the module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StretchQuality {
    /// Number of edges.
    pub edges: usize,
    /// Median of |‖pᵢ − pⱼ‖ − ℓᵢⱼ| / ℓᵢⱼ over the edges.
    pub edge_error_median: f64,
    /// Largest |‖pᵢ − pⱼ‖ − ℓᵢⱼ| / ℓᵢⱼ.
    pub edge_error_max: f64,
    /// Median over the cells of the anisotropy σ₁/σ₂ of the pulled-back metric.
    pub anisotropy_median: f64,
    /// Largest anisotropy σ₁/σ₂ over the cells.
    pub anisotropy_max: f64,
    /// Smallest principal stretch σ₂ over the cells.
    pub stretch_min: f64,
    /// Largest principal stretch σ₁ over the cells.
    pub stretch_max: f64,
    /// Final weighted stress σ = Σ wᵢⱼ (‖pᵢ − pⱼ‖ − ℓᵢⱼ)².
    pub stress: f64,
    /// Majorisation steps taken.
    pub iterations: usize,
}

/// The stretched shape space: node positions and the map Φ(α).
#[derive(Debug, Clone)]
pub struct StretchEmbedding {
    ranges: [(f64, f64); 2],
    nodes: [usize; 2],
    /// Node positions pᵢ, row-major: node (i, j) at α = (α₁ᵢ, α₂ⱼ) is `positions[i * n₂ + j]`.
    pub positions: Vec<[f64; 2]>,
    /// The metric at each cell centre, row-major over the (n₁ − 1) × (n₂ − 1) cells.
    pub cell_metrics: Vec<Metric2>,
    /// Isometry numbers.
    pub quality: StretchQuality,
    sx: Spline2,
    sy: Spline2,
}

fn sqrtm(m: &Metric2) -> Result<Metric2> {
    // symmetric square root of a 2×2 SPD matrix: (M + √det I) / √(tr M + 2√det)
    let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    let tr = m[0][0] + m[1][1];
    if !(det > 0.0 && tr > 0.0 && det.is_finite() && tr.is_finite()) {
        return Err(Error::invalid(
            "stretch",
            format!("the metric {m:?} is not positive definite"),
        ));
    }
    let s = det.sqrt();
    let t = (tr + 2.0 * s).sqrt();
    Ok([
        [(m[0][0] + s) / t, m[0][1] / t],
        [m[1][0] / t, (m[1][1] + s) / t],
    ])
}

fn quad(m: &Metric2, d: [f64; 2]) -> f64 {
    m[0][0] * d[0] * d[0] + 2.0 * m[0][1] * d[0] * d[1] + m[1][1] * d[1] * d[1]
}

/// Principal stretches (σ₁ ≥ σ₂) of a map with Jacobian `j` (rows: the two image
/// coordinates; columns: ∂/∂α₁, ∂/∂α₂) against the metric `m`: σ² are the eigenvalues of
/// M⁻¹ JᵀJ.
pub fn principal_stretches(j: &Metric2, m: &Metric2) -> [f64; 2] {
    let g = [
        [
            j[0][0] * j[0][0] + j[1][0] * j[1][0],
            j[0][0] * j[0][1] + j[1][0] * j[1][1],
        ],
        [
            j[0][0] * j[0][1] + j[1][0] * j[1][1],
            j[0][1] * j[0][1] + j[1][1] * j[1][1],
        ],
    ];
    let det_m = m[0][0] * m[1][1] - m[0][1] * m[1][0];
    // tr(M⁻¹G) with M⁻¹ = adj(M)/det
    let tr = (m[1][1] * g[0][0] - 2.0 * m[0][1] * g[0][1] + m[0][0] * g[1][1]) / det_m;
    let det = (g[0][0] * g[1][1] - g[0][1] * g[1][0]) / det_m;
    let disc = (tr * tr - 4.0 * det).max(0.0).sqrt();
    let l1 = 0.5 * (tr + disc);
    let l2 = (0.5 * (tr - disc)).max(0.0);
    [l1.sqrt(), l2.sqrt()]
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

impl StretchEmbedding {
    /// The window `[(lo₁, hi₁), (lo₂, hi₂)]`.
    pub fn ranges(&self) -> [(f64, f64); 2] {
        self.ranges
    }

    /// Nodes per axis (n₁, n₂).
    pub fn nodes(&self) -> [usize; 2] {
        self.nodes
    }

    /// The shape of node (i, j).
    pub fn node_shape(&self, i: usize, j: usize) -> [f64; 2] {
        let h = self.spacing();
        [
            self.ranges[0].0 + i as f64 * h[0],
            self.ranges[1].0 + j as f64 * h[1],
        ]
    }

    /// Grid spacing (h₁, h₂).
    pub fn spacing(&self) -> [f64; 2] {
        [
            (self.ranges[0].1 - self.ranges[0].0) / (self.nodes[0] - 1) as f64,
            (self.ranges[1].1 - self.ranges[1].0) / (self.nodes[1] - 1) as f64,
        ]
    }

    /// Stretched coordinates Φ(α) (bicubic spline of the node positions).
    pub fn map(&self, alpha: [f64; 2]) -> [f64; 2] {
        [
            self.sx.eval(alpha[0], alpha[1]).0,
            self.sy.eval(alpha[0], alpha[1]).0,
        ]
    }

    /// The Jacobian ∂Φ/∂α: rows the stretched coordinates, columns α₁, α₂.
    pub fn jacobian(&self, alpha: [f64; 2]) -> Metric2 {
        let (_, gx) = self.sx.eval(alpha[0], alpha[1]);
        let (_, gy) = self.sy.eval(alpha[0], alpha[1]);
        [gx, gy]
    }

    /// Maps a tangent vector v at α: ∂Φ(α) v (a shape velocity α̇ ↦ ṡ).
    pub fn push_forward(&self, alpha: [f64; 2], v: [f64; 2]) -> [f64; 2] {
        let j = self.jacobian(alpha);
        [
            j[0][0] * v[0] + j[0][1] * v[1],
            j[1][0] * v[0] + j[1][1] * v[1],
        ]
    }

    /// The components in stretched coordinates of a 1-form w·dα at α (a row of the local
    /// connection): w̃ = ∂Φ(α)⁻ᵀ w, so that w̃ · ṡ = w · α̇. Where Φ is an isometry, |w̃| is
    /// the dual metric norm √(w M⁻¹ wᵀ): the body velocity per unit cost of the best
    /// shape change. `None` where ∂Φ is singular.
    pub fn covector(&self, alpha: [f64; 2], w: [f64; 2]) -> Option<[f64; 2]> {
        let j = self.jacobian(alpha);
        let det = j[0][0] * j[1][1] - j[0][1] * j[1][0];
        if det.abs() <= 0.0 || !det.is_finite() {
            return None;
        }
        // J⁻ᵀ = adj(J)ᵀ / det = [[j11, −j10], [−j01, j00]] / det
        Some([
            (j[1][1] * w[0] - j[1][0] * w[1]) / det,
            (-j[0][1] * w[0] + j[0][0] * w[1]) / det,
        ])
    }
}

/// The 8-neighbour edges of an n₁ × n₂ grid, each once: (node a, node b).
fn grid_edges(n1: usize, n2: usize) -> Vec<(usize, usize)> {
    let id = |i: usize, j: usize| i * n2 + j;
    let mut e = Vec::new();
    for i in 0..n1 {
        for j in 0..n2 {
            if i + 1 < n1 {
                e.push((id(i, j), id(i + 1, j)));
            }
            if j + 1 < n2 {
                e.push((id(i, j), id(i, j + 1)));
            }
            if i + 1 < n1 && j + 1 < n2 {
                e.push((id(i, j), id(i + 1, j + 1)));
                e.push((id(i + 1, j), id(i, j + 1)));
            }
        }
    }
    e
}

/// The stretched embedding of the window `ranges` for the metric `metric(α)` (any SPD 2 × 2
/// field: a system's power metric, or a test metric), by the method of the module docs.
///
/// Errors: fewer than 3 nodes per axis, an empty or non-finite window, a metric that is not
/// positive definite (naming the shape), or a factorisation failure.
pub fn stretch_embedding<F>(
    metric: F,
    ranges: [(f64, f64); 2],
    settings: &StretchSettings,
) -> Result<StretchEmbedding>
where
    F: Fn([f64; 2]) -> Result<Metric2> + Sync,
{
    let n = settings.nodes;
    if n < 3 {
        return Err(Error::invalid(
            "stretch.nodes",
            format!("needs at least 3 nodes per axis, got {n}"),
        ));
    }
    for (k, &(lo, hi)) in ranges.iter().enumerate() {
        if !(lo.is_finite() && hi.is_finite() && hi > lo) {
            return Err(Error::invalid(
                "stretch.range",
                format!("axis {} range ({lo}, {hi}) is not LO < HI", k + 1),
            ));
        }
    }
    Error::check_positive("stretch.tolerance", settings.tolerance)?;
    let (n1, n2) = (n, n);
    let h = [
        (ranges[0].1 - ranges[0].0) / (n1 - 1) as f64,
        (ranges[1].1 - ranges[1].0) / (n2 - 1) as f64,
    ];
    let shape = |id: usize| {
        [
            ranges[0].0 + (id / n2) as f64 * h[0],
            ranges[1].0 + (id % n2) as f64 * h[1],
        ]
    };
    let checked = |a: [f64; 2]| -> Result<Metric2> {
        let m = metric(a)?;
        let sym = [[m[0][0], 0.5 * (m[0][1] + m[1][0])], [0.0, m[1][1]]];
        let m = [[sym[0][0], sym[0][1]], [sym[0][1], sym[1][1]]];
        sqrtm(&m).map_err(|_| {
            Error::invalid(
                "stretch",
                format!(
                    "the metric at α = ({:.6}, {:.6}) is not positive definite: {m:?}",
                    a[0], a[1]
                ),
            )
        })?;
        Ok(m)
    };
    // Metrics: edge midpoints (the two diagonals of a cell share its centre).
    let edges = grid_edges(n1, n2);
    let mids: Vec<[f64; 2]> = edges
        .iter()
        .map(|&(a, b)| {
            let (pa, pb) = (shape(a), shape(b));
            [0.5 * (pa[0] + pb[0]), 0.5 * (pa[1] + pb[1])]
        })
        .collect();
    let centres: Vec<[f64; 2]> = (0..(n1 - 1) * (n2 - 1))
        .map(|c| {
            let (i, j) = (c / (n2 - 1), c % (n2 - 1));
            [
                ranges[0].0 + (i as f64 + 0.5) * h[0],
                ranges[1].0 + (j as f64 + 0.5) * h[1],
            ]
        })
        .collect();
    let cell_metrics: Vec<Metric2> = centres
        .par_iter()
        .map(|&a| checked(a))
        .collect::<Result<_>>()?;
    let cell_of = |a: usize, b: usize| -> Option<usize> {
        let (ia, ja, ib, jb) = (a / n2, a % n2, b / n2, b % n2);
        (ia != ib && ja != jb).then(|| ia.min(ib) * (n2 - 1) + ja.min(jb))
    };
    let axial: Vec<usize> = (0..edges.len())
        .filter(|&e| cell_of(edges[e].0, edges[e].1).is_none())
        .collect();
    let axial_metrics: Vec<Metric2> = axial
        .par_iter()
        .map(|&e| checked(mids[e]))
        .collect::<Result<_>>()?;
    let mut edge_metric: Vec<Option<Metric2>> = vec![None; edges.len()];
    for (k, &e) in axial.iter().enumerate() {
        edge_metric[e] = Some(axial_metrics[k]);
    }
    let lengths: Vec<f64> = edges
        .iter()
        .enumerate()
        .map(|(e, &(a, b))| {
            let m = edge_metric[e]
                .or_else(|| cell_of(a, b).map(|c| cell_metrics[c]))
                .unwrap_or(cell_metrics[0]);
            let (pa, pb) = (shape(a), shape(b));
            quad(&m, [pb[0] - pa[0], pb[1] - pa[1]]).sqrt()
        })
        .collect();
    let weights: Vec<f64> = lengths.iter().map(|l| 1.0 / (l * l)).collect();

    // Start.
    let centre = [
        0.5 * (ranges[0].0 + ranges[0].1),
        0.5 * (ranges[1].0 + ranges[1].1),
    ];
    let root_c = sqrtm(&checked(centre)?)?;
    let linear = |a: [f64; 2]| {
        let d = [a[0] - centre[0], a[1] - centre[1]];
        [
            root_c[0][0] * d[0] + root_c[0][1] * d[1],
            root_c[1][0] * d[0] + root_c[1][1] * d[1],
        ]
    };
    let nn = n1 * n2;
    let reference: Vec<[f64; 2]> = (0..nn).map(|i| linear(shape(i))).collect();
    let mut p: Vec<[f64; 2]> = match settings.start {
        StretchStart::CentreMetric => reference.clone(),
        StretchStart::Identity => (0..nn)
            .map(|i| {
                let a = shape(i);
                [a[0] - centre[0], a[1] - centre[1]]
            })
            .collect(),
    };

    // V with node 0 held: the reduced Laplacian (nodes 1..nn) is positive definite.
    let mut trip = Vec::with_capacity(4 * edges.len());
    let mut v0 = vec![0.0; nn]; // V[i][0]
    for (&(a, b), &w) in edges.iter().zip(&weights) {
        for &(i, j, val) in &[(a, a, w), (b, b, w), (a, b, -w), (b, a, -w)] {
            if i != 0 && j != 0 {
                trip.push(Triplet::new(i - 1, j - 1, val));
            } else if j == 0 && i != 0 {
                v0[i] += val;
            }
        }
    }
    let v = SparseColMat::try_new_from_triplets(nn - 1, nn - 1, &trip)
        .map_err(|e| Error::invalid("stretch", format!("cannot assemble the Laplacian: {e:?}")))?;
    let llt = v.sp_cholesky(faer::Side::Lower).map_err(|e| {
        Error::invalid(
            "stretch",
            format!("the weighted Laplacian is not positive definite: {e:?}"),
        )
    })?;
    let stress_of = |p: &[[f64; 2]]| -> f64 {
        edges
            .iter()
            .zip(lengths.iter().zip(&weights))
            .map(|(&(a, b), (&l, &w))| {
                let d = ((p[a][0] - p[b][0]).powi(2) + (p[a][1] - p[b][1]).powi(2)).sqrt();
                w * (d - l).powi(2)
            })
            .sum()
    };
    let mut stress = stress_of(&p);
    let mut iterations = 0;
    let floor = 1e-26 * edges.len() as f64;
    while iterations < settings.max_iterations && stress > floor {
        // B(p) p
        let mut bp = vec![[0.0; 2]; nn];
        for (&(a, b), (&l, &w)) in edges.iter().zip(lengths.iter().zip(&weights)) {
            let dx = [p[a][0] - p[b][0], p[a][1] - p[b][1]];
            let d = (dx[0] * dx[0] + dx[1] * dx[1]).sqrt();
            if d <= 0.0 {
                continue;
            }
            let c = w * l / d;
            for k in 0..2 {
                bp[a][k] += c * dx[k];
                bp[b][k] -= c * dx[k];
            }
        }
        let rhs = Mat::from_fn(nn - 1, 2, |r, k| bp[r + 1][k] - v0[r + 1] * p[0][k]);
        let x = llt.solve(&rhs);
        let mut next = p.clone();
        for (r, q) in next.iter_mut().enumerate().skip(1) {
            *q = [x[(r - 1, 0)], x[(r - 1, 1)]];
        }
        let s_next = stress_of(&next);
        iterations += 1;
        let drop = stress - s_next;
        p = next;
        let done = drop <= settings.tolerance * stress;
        stress = s_next;
        if done {
            break;
        }
    }
    if p.iter().any(|q| !(q[0].is_finite() && q[1].is_finite())) {
        return Err(Error::invalid(
            "stretch",
            "the embedding diverged (non-finite node positions)",
        ));
    }

    // Normal form: proper rotation R and shift t minimising Σ |R pᵢ + t − p⁰ᵢ|².
    let mean = |v: &[[f64; 2]]| {
        let s = v.iter().fold([0.0, 0.0], |a, q| [a[0] + q[0], a[1] + q[1]]);
        [s[0] / v.len() as f64, s[1] / v.len() as f64]
    };
    let (mp, mr) = (mean(&p), mean(&reference));
    let (mut sxx, mut sxy) = (0.0, 0.0);
    for (q, r) in p.iter().zip(&reference) {
        let a = [q[0] - mp[0], q[1] - mp[1]];
        let b = [r[0] - mr[0], r[1] - mr[1]];
        sxx += a[0] * b[0] + a[1] * b[1];
        sxy += a[0] * b[1] - a[1] * b[0];
    }
    let phi = sxy.atan2(sxx);
    let (c, s) = (phi.cos(), phi.sin());
    let mut positions: Vec<[f64; 2]> = p
        .iter()
        .map(|q| {
            let a = [q[0] - mp[0], q[1] - mp[1]];
            [c * a[0] - s * a[1], s * a[0] + c * a[1]]
        })
        .collect();
    let spline = |pos: &[[f64; 2]], k: usize| {
        let vals: Vec<f64> = pos.iter().map(|q| q[k]).collect();
        Spline2::new(ranges[0].0, h[0], n1, ranges[1].0, h[1], n2, &vals)
    };
    let shift = [
        spline(&positions, 0).eval(centre[0], centre[1]).0,
        spline(&positions, 1).eval(centre[0], centre[1]).0,
    ];
    for q in &mut positions {
        q[0] -= shift[0];
        q[1] -= shift[1];
    }
    let (sx, sy) = (spline(&positions, 0), spline(&positions, 1));

    // Quality.
    let mut errors: Vec<f64> = edges
        .iter()
        .zip(&lengths)
        .map(|(&(a, b), &l)| {
            let d = ((positions[a][0] - positions[b][0]).powi(2)
                + (positions[a][1] - positions[b][1]).powi(2))
            .sqrt();
            (d - l).abs() / l
        })
        .collect();
    let edge_error_max = errors.iter().copied().fold(0.0, f64::max);
    let edge_error_median = median(&mut errors);
    let mut aniso = Vec::with_capacity(centres.len());
    let (mut smin, mut smax) = (f64::INFINITY, 0.0f64);
    for (a, m) in centres.iter().zip(&cell_metrics) {
        let (_, gx) = sx.eval(a[0], a[1]);
        let (_, gy) = sy.eval(a[0], a[1]);
        let [s1, s2] = principal_stretches(&[gx, gy], m);
        aniso.push(s1 / s2);
        smin = smin.min(s2);
        smax = smax.max(s1);
    }
    let anisotropy_max = aniso.iter().copied().fold(0.0, f64::max);
    let anisotropy_median = median(&mut aniso);
    Ok(StretchEmbedding {
        ranges,
        nodes: [n1, n2],
        positions,
        cell_metrics,
        quality: StretchQuality {
            edges: edges.len(),
            edge_error_median,
            edge_error_max,
            anisotropy_median,
            anisotropy_max,
            stretch_min: smin,
            stretch_max: smax,
            stress,
            iterations,
        },
        sx,
        sy,
    })
}

/// The stretched shape space of a two-shape-variable `system` over `ranges`, for its power
/// metric M(α) ([`System::metric`]).
pub fn stretch_system(
    system: &System,
    ranges: [(f64, f64); 2],
    settings: &StretchSettings,
) -> Result<StretchEmbedding> {
    if system.n_shapes() != 2 {
        return Err(Error::invalid(
            "stretch",
            format!(
                "the stretched shape space is drawn for two shape variables; '{}' has {}",
                system.name(),
                system.n_shapes()
            ),
        ));
    }
    stretch_embedding(
        |a| {
            let m = system.metric(&a)?;
            Ok([[m[(0, 0)], m[(0, 1)]], [m[(1, 0)], m[(1, 1)]]])
        },
        ranges,
        settings,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Best proper rigid fit of `a` onto `b`: RMS residual.
    fn procrustes_rms(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
        let n = a.len() as f64;
        let ma = a
            .iter()
            .fold([0.0, 0.0], |s, q| [s[0] + q[0] / n, s[1] + q[1] / n]);
        let mb = b
            .iter()
            .fold([0.0, 0.0], |s, q| [s[0] + q[0] / n, s[1] + q[1] / n]);
        let (mut sxx, mut sxy) = (0.0, 0.0);
        for (p, q) in a.iter().zip(b) {
            let u = [p[0] - ma[0], p[1] - ma[1]];
            let v = [q[0] - mb[0], q[1] - mb[1]];
            sxx += u[0] * v[0] + u[1] * v[1];
            sxy += u[0] * v[1] - u[1] * v[0];
        }
        let phi = sxy.atan2(sxx);
        let (c, s) = (phi.cos(), phi.sin());
        let ss: f64 = a
            .iter()
            .zip(b)
            .map(|(p, q)| {
                let u = [p[0] - ma[0], p[1] - ma[1]];
                let r = [c * u[0] - s * u[1], s * u[0] + c * u[1]];
                (r[0] - (q[0] - mb[0])).powi(2) + (r[1] - (q[1] - mb[1])).powi(2)
            })
            .sum();
        (ss / n).sqrt()
    }

    fn node_shapes(e: &StretchEmbedding) -> Vec<[f64; 2]> {
        let [n1, n2] = e.nodes();
        (0..n1 * n2).map(|k| e.node_shape(k / n2, k % n2)).collect()
    }

    #[test]
    fn constant_metric_gives_its_square_root_exactly() {
        // M = [[4, 1], [1, 2]]: M^{1/2} by the closed form of a 2×2 SPD root, checked below.
        let m = [[4.0, 1.0], [1.0, 2.0]];
        let r = sqrtm(&m).expect("SPD");
        let rr = [
            [
                r[0][0] * r[0][0] + r[0][1] * r[1][0],
                r[0][0] * r[0][1] + r[0][1] * r[1][1],
            ],
            [
                r[1][0] * r[0][0] + r[1][1] * r[1][0],
                r[1][0] * r[0][1] + r[1][1] * r[1][1],
            ],
        ];
        for i in 0..2 {
            for j in 0..2 {
                assert!((rr[i][j] - m[i][j]).abs() < 1e-14);
            }
        }
        let ranges = [(-1.0, 2.0), (-0.5, 0.5)];
        for start in [StretchStart::CentreMetric, StretchStart::Identity] {
            let settings = StretchSettings {
                nodes: 11,
                tolerance: 1e-14,
                start,
                ..Default::default()
            };
            let e = stretch_embedding(|_| Ok(m), ranges, &settings).expect("embedding");
            let want: Vec<[f64; 2]> = node_shapes(&e)
                .iter()
                .map(|a| {
                    [
                        r[0][0] * a[0] + r[0][1] * a[1],
                        r[1][0] * a[0] + r[1][1] * a[1],
                    ]
                })
                .collect();
            let rms = procrustes_rms(&e.positions, &want);
            let q = e.quality;
            assert!(rms < 1e-7, "{start:?}: rms {rms}, {q:?}");
            assert!(q.edge_error_max < 1e-7, "{start:?}: {q:?}");
            assert!((q.anisotropy_max - 1.0).abs() < 1e-6, "{start:?}: {q:?}");
            assert!((q.stretch_min - 1.0).abs() < 1e-6 && (q.stretch_max - 1.0).abs() < 1e-6);
            // Φ(centre) = 0 and the map interpolates the nodes
            let c = e.map([0.5, 0.0]);
            assert!(c[0].abs() < 1e-12 && c[1].abs() < 1e-12);
            let p = e.map(e.node_shape(3, 7));
            let k = 3 * 11 + 7;
            assert!((p[0] - e.positions[k][0]).abs() < 1e-12);
            // a 1-form keeps its pairing with velocities: w̃ · (∂Φ v) = w · v, and for the
            // constant metric |w̃| = √(w M⁻¹ wᵀ)
            let (w, v) = ([0.3, -1.2], [0.7, 0.4]);
            let wt = e.covector([0.1, 0.2], w).expect("regular");
            let sv = e.push_forward([0.1, 0.2], v);
            let pairing = wt[0] * sv[0] + wt[1] * sv[1];
            assert!((pairing - (w[0] * v[0] + w[1] * v[1])).abs() < 1e-9);
            let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
            let dual =
                (m[1][1] * w[0] * w[0] - 2.0 * m[0][1] * w[0] * w[1] + m[0][0] * w[1] * w[1]) / det;
            assert!((wt[0].hypot(wt[1]) - dual.sqrt()).abs() < 1e-6);
        }
    }

    /// The polar map Φ(α) = (r cos θ, r sin θ), r = 3 + α₁, θ = α₂, and its pull-back
    /// M = diag(1, r²) (flat): the embedding recovers Φ up to a rigid motion, to the
    /// second-order error of midpoint lengths (chord 2r sin(h/2) against arc r h).
    #[test]
    fn pulled_back_polar_metric_recovers_the_polar_map() {
        let ranges = [(-1.0, 1.0), (-1.0, 1.0)];
        let polar = |a: [f64; 2]| {
            let r = 3.0 + a[0];
            [r * a[1].cos(), r * a[1].sin()]
        };
        let mut last = f64::INFINITY;
        for nodes in [11, 21] {
            let settings = StretchSettings {
                nodes,
                tolerance: 1e-13,
                ..Default::default()
            };
            let e = stretch_embedding(
                |a| Ok([[1.0, 0.0], [0.0, (3.0 + a[0]).powi(2)]]),
                ranges,
                &settings,
            )
            .expect("embedding");
            let want: Vec<[f64; 2]> = node_shapes(&e).into_iter().map(polar).collect();
            let rms = procrustes_rms(&e.positions, &want);
            let h = 2.0 / (nodes - 1) as f64;
            assert!(rms < 0.15 * h * h, "nodes {nodes}: rms {rms}");
            assert!(e.quality.edge_error_max < 0.1 * h * h, "{:?}", e.quality);
            assert!(e.quality.anisotropy_max < 1.0 + 0.1 * h, "{:?}", e.quality);
            assert!(rms < last / 3.0, "second order: {rms} after {last}");
            last = rms;
        }
    }

    /// A smooth non-conformal map Φ(α) = (α₁ + 0.3 sin α₂, α₂ + 0.2 α₁²) pulled back:
    /// M = JᵀJ; the embedding recovers Φ's node positions.
    #[test]
    fn pulled_back_smooth_map_is_recovered() {
        let ranges = [(-1.0, 1.0), (-1.5, 1.5)];
        let phi = |a: [f64; 2]| [a[0] + 0.3 * a[1].sin(), a[1] + 0.2 * a[0] * a[0]];
        let metric = |a: [f64; 2]| {
            let j = [[1.0, 0.3 * a[1].cos()], [0.4 * a[0], 1.0]];
            Ok([
                [
                    j[0][0] * j[0][0] + j[1][0] * j[1][0],
                    j[0][0] * j[0][1] + j[1][0] * j[1][1],
                ],
                [
                    j[0][0] * j[0][1] + j[1][0] * j[1][1],
                    j[0][1] * j[0][1] + j[1][1] * j[1][1],
                ],
            ])
        };
        let settings = StretchSettings {
            nodes: 21,
            tolerance: 1e-13,
            ..Default::default()
        };
        let e = stretch_embedding(metric, ranges, &settings).expect("embedding");
        let want: Vec<[f64; 2]> = node_shapes(&e).into_iter().map(phi).collect();
        let rms = procrustes_rms(&e.positions, &want);
        assert!(rms < 2e-4, "rms {rms}, {:?}", e.quality);
        assert!(e.quality.edge_error_max < 2e-3, "{:?}", e.quality);
        // and the map between nodes (spline) follows Φ too: midpoint of a cell
        let a = [0.05, 0.075];
        let j = e.jacobian(a);
        let s = principal_stretches(&j, &metric(a).expect("metric"));
        assert!(
            (s[0] - 1.0).abs() < 1e-2 && (s[1] - 1.0).abs() < 1e-2,
            "{s:?}"
        );
    }

    #[test]
    fn bad_input_is_a_clear_error() {
        let r = [(-1.0, 1.0), (-1.0, 1.0)];
        let few = StretchSettings {
            nodes: 2,
            ..Default::default()
        };
        let e = stretch_embedding(|_| Ok([[1.0, 0.0], [0.0, 1.0]]), r, &few).expect_err("2");
        assert!(e.to_string().contains("at least 3"), "{e}");
        let e = stretch_embedding(
            |a| Ok([[a[0], 0.0], [0.0, 1.0]]),
            r,
            &StretchSettings::default(),
        )
        .expect_err("indefinite");
        assert!(e.to_string().contains("not positive definite"), "{e}");
        let e = stretch_embedding(
            |_| Ok([[1.0, 0.0], [0.0, 1.0]]),
            [(1.0, 1.0), (0.0, 1.0)],
            &StretchSettings::default(),
        )
        .expect_err("empty");
        assert!(e.to_string().contains("LO < HI"), "{e}");
    }
}

#[cfg(test)]
mod preset_tests {
    use super::*;

    /// The presets over their default windows, 21 × 21 nodes: how close to isometric
    /// (docs/stretch.md gives the numbers; the bounds are those numbers with a margin, so a
    /// change of the method or of the metric that distorts more fails here). Bounds: largest
    /// relative edge error, median relative edge error, largest anisotropy σ₁/σ₂.
    #[test]
    fn presets_are_nearly_isometric() {
        for (name, edge_max, edge_median, aniso_max) in [
            ("purcell", 0.25, 0.04, 1.5),
            ("serpenoid", 0.9, 0.2, 2.5),
            ("piecewise", 0.25, 0.04, 1.4),
        ] {
            let system = System::preset(name).expect("preset");
            let r = system.default_range();
            let settings = StretchSettings {
                nodes: 21,
                ..Default::default()
            };
            let e = stretch_system(&system, [r[0], r[1]], &settings).expect("embedding");
            let q = e.quality;
            eprintln!("{name} {r:?}: {q:?}");
            assert!(q.edge_error_max < edge_max, "{name}: {q:?}");
            assert!(q.edge_error_median < edge_median, "{name}: {q:?}");
            assert!(q.anisotropy_max < aniso_max, "{name}: {q:?}");
            assert!(
                q.anisotropy_median >= 1.0 && q.stretch_min > 0.5,
                "{name}: {q:?}"
            );
        }
    }
}

#[cfg(test)]
mod gait_length_tests {
    use super::*;
    use crate::{Gait, SimulationSettings};

    /// In the stretched space a gait's drawn length is its cost: the perimeter of Φ(α(t))
    /// against `simulate`'s cost ∫√(α̇ᵀMα̇) dt (an independent quadrature of the metric
    /// along the gait), to the embedding's distortion.
    #[test]
    fn a_gait_drawn_in_the_stretched_space_is_as_long_as_its_cost() {
        let system = System::preset("piecewise").expect("preset");
        let e = stretch_system(
            &system,
            [(-5.0, 5.0), (-5.0, 5.0)],
            &StretchSettings {
                nodes: 21,
                ..Default::default()
            },
        )
        .expect("embedding");
        for (centre, radius) in [([0.0, 0.0], 2.0), ([1.0, -1.0], 1.5)] {
            let gait = Gait::circle(centre, radius);
            let cost = system
                .simulate(&gait, &SimulationSettings::default())
                .expect("simulate")
                .cost;
            let n = 2000;
            let pts: Vec<[f64; 2]> = (0..=n)
                .map(|k| {
                    let a = gait.sample(k as f64 / n as f64).0;
                    e.map([a[0], a[1]])
                })
                .collect();
            let length: f64 = pts
                .windows(2)
                .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
                .sum();
            let rel = (length - cost).abs() / cost;
            eprintln!(
                "circle {centre:?} r {radius}: stretched length {length:.6}, cost {cost:.6}, rel {rel:.2e}"
            );
            assert!(
                rel < 0.05,
                "circle {centre:?} r {radius}: length {length}, cost {cost}"
            );
        }
    }
}
