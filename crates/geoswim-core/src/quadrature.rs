//! Composite Gauss–Legendre quadrature with spectral cumulative integration.
//!
//! The backbone integrals of docs/physics.md §2–3 are nested: the position
//! $p(u) = \int_{u_0}^{u} R(\theta)\,\lambda\,e_1\,dv$ must be known at every
//! node of the outer drag integral $\int_{-1/2}^{1/2} J^\top D J\,\lambda\,du$.
//! Each smooth piece of $[-\tfrac12, \tfrac12]$ is cut into panels; on each panel
//! the $q$ Gauss–Legendre nodes serve both integrals:
//!
//! * the outer integral uses the Gauss weights $w_k$ (exact to degree $2q-1$);
//! * the inner, cumulative integral to node $j$ uses the spectral integration
//!   matrix $S_{jk} = \int_0^{x_j} \ell_k(t)\,dt$ of the Lagrange basis
//!   $\ell_k$ through the nodes (exact to degree $q-1$).
//!
//! Both converge spectrally on smooth pieces, so the pieces are split at every
//! curvature discontinuity, joint and (for non-smooth elongation) every point
//! where the curvature crosses a kink of $\lambda(\kappa)$.

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Resolution of the backbone quadrature.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct QuadratureSettings {
    /// Gauss–Legendre nodes per panel (2 ..= 40).
    pub nodes: usize,
    /// Panels per unit of reference arc length (each piece gets at least one).
    pub panels_per_length: usize,
}

impl Default for QuadratureSettings {
    /// 14 nodes and 8 panels per body length: A and M converge to better than
    /// 1e-12 relative on the presets' default grids (see the convergence tests).
    fn default() -> Self {
        Self {
            nodes: 14,
            panels_per_length: 8,
        }
    }
}

impl QuadratureSettings {
    /// Checks the settings, naming the offending field.
    pub fn validate(&self) -> Result<()> {
        if !(2..=40).contains(&self.nodes) {
            return Err(Error::invalid(
                "quadrature.nodes",
                format!("must be between 2 and 40, got {}", self.nodes),
            ));
        }
        if !(1..=10_000).contains(&self.panels_per_length) {
            return Err(Error::invalid(
                "quadrature.panels_per_length",
                format!(
                    "must be between 1 and 10000, got {}",
                    self.panels_per_length
                ),
            ));
        }
        Ok(())
    }

    /// The same rule with every panel split in `factor` (for convergence checks).
    pub fn refined(&self, factor: usize) -> Self {
        Self {
            nodes: self.nodes,
            panels_per_length: self.panels_per_length * factor,
        }
    }
}

/// Gauss–Legendre rule on the unit interval [0, 1], with its integration matrix.
#[derive(Debug, Clone)]
pub struct GaussLegendre {
    /// Nodes in (0, 1), ascending.
    pub nodes: Vec<f64>,
    /// Weights, summing to 1.
    pub weights: Vec<f64>,
    /// Row-major q×q matrix: `cumulative[j*q + k]` = ∫₀^{x_j} ℓ_k(t) dt.
    pub cumulative: Vec<f64>,
}

impl GaussLegendre {
    /// The q-point rule, nodes by Newton iteration on the Legendre polynomial P_q.
    pub fn new(q: usize) -> Self {
        assert!(q >= 1, "a Gauss rule needs at least one node");
        let mut x = vec![0.0; q];
        let mut w = vec![0.0; q];
        for i in 0..q {
            // Chebyshev-like initial guess for the i-th root of P_q on [-1, 1].
            let mut z = (std::f64::consts::PI * (i as f64 + 0.75) / (q as f64 + 0.5)).cos();
            let mut dp = 1.0;
            for _ in 0..100 {
                let (p, d) = legendre_and_derivative(q, z);
                dp = d;
                let dz = p / d;
                z -= dz;
                if dz.abs() < 1e-16 {
                    break;
                }
            }
            let (_, d) = legendre_and_derivative(q, z);
            dp = if d.is_finite() { d } else { dp };
            // map [-1, 1] -> [0, 1]
            x[q - 1 - i] = 0.5 * (z + 1.0);
            w[q - 1 - i] = 1.0 / ((1.0 - z * z) * dp * dp);
        }
        let mut cumulative = vec![0.0; q * q];
        for j in 0..q {
            for k in 0..q {
                // ∫₀^{x_j} ℓ_k = x_j Σ_m w_m ℓ_k(x_j t_m): exact, ℓ_k has degree q-1.
                let mut s = 0.0;
                for m in 0..q {
                    s += w[m] * lagrange(&x, k, x[j] * x[m]);
                }
                cumulative[j * q + k] = x[j] * s;
            }
        }
        Self {
            nodes: x,
            weights: w,
            cumulative,
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.nodes.len()
    }

    /// Whether the rule has no nodes (never, for a constructed rule).
    pub fn is_empty(&self) -> bool {
        self.nodes.is_empty()
    }
}

/// P_n(z) and P_n'(z) by the three-term recurrence.
fn legendre_and_derivative(n: usize, z: f64) -> (f64, f64) {
    let mut p0 = 1.0;
    let mut p1 = z;
    if n == 0 {
        return (1.0, 0.0);
    }
    for k in 2..=n {
        let kf = k as f64;
        let p2 = ((2.0 * kf - 1.0) * z * p1 - (kf - 1.0) * p0) / kf;
        p0 = p1;
        p1 = p2;
    }
    let d = n as f64 * (z * p1 - p0) / (z * z - 1.0);
    (p1, d)
}

/// The k-th Lagrange basis polynomial through `nodes`, at t.
fn lagrange(nodes: &[f64], k: usize, t: f64) -> f64 {
    let mut v = 1.0;
    for (l, &xl) in nodes.iter().enumerate() {
        if l != k {
            v *= (t - xl) / (nodes[k] - xl);
        }
    }
    v
}

/// One panel [a, b] of the composite rule, and the direction in which the
/// cumulative integral from the origin sweeps it.
#[derive(Debug, Clone, Copy)]
pub struct Panel {
    /// Left end.
    pub a: f64,
    /// Right end.
    pub b: f64,
    /// Index of the panel's first node in the node arrays.
    pub first_node: usize,
    /// True when the panel lies left of the origin (integrated towards −½).
    pub leftward: bool,
}

/// Composite rule over [−½, ½] split at the origin and at given breakpoints.
///
/// Panels are stored in integration order: first outward from the origin to
/// +½, then outward from the origin to −½, so that a cumulative integral can
/// be swept panel by panel.
#[derive(Debug, Clone)]
pub struct CompositeRule {
    /// Node positions u (reference arc length, body lengths).
    pub u: Vec<f64>,
    /// Node weights in u (sum to 1).
    pub w: Vec<f64>,
    /// The panels, in sweep order.
    pub panels: Vec<Panel>,
    /// Index of the first leftward panel in `panels`.
    pub first_left_panel: usize,
    /// The unit-interval rule used on every panel.
    pub rule: std::sync::Arc<GaussLegendre>,
}

impl CompositeRule {
    /// Builds the rule. `breakpoints` may contain the ends, the origin or
    /// duplicates; they are sorted and merged.
    pub fn new(
        origin: f64,
        breakpoints: &[f64],
        settings: &QuadratureSettings,
        rule: std::sync::Arc<GaussLegendre>,
    ) -> Self {
        let q = rule.len();
        let mut right: Vec<f64> = vec![origin, 0.5];
        let mut left: Vec<f64> = vec![origin, -0.5];
        for &b in breakpoints {
            if b > origin + 1e-14 && b < 0.5 - 1e-14 {
                right.push(b);
            } else if b < origin - 1e-14 && b > -0.5 + 1e-14 {
                left.push(b);
            }
        }
        right.sort_by(f64::total_cmp);
        right.dedup_by(|a, b| (*a - *b).abs() < 1e-14);
        left.sort_by(|a, b| b.total_cmp(a));
        left.dedup_by(|a, b| (*a - *b).abs() < 1e-14);

        let mut u = Vec::new();
        let mut w = Vec::new();
        let mut panels = Vec::new();
        let h_max = 1.0 / settings.panels_per_length as f64;
        let mut push_piece = |a: f64, b: f64, leftward: bool, panels: &mut Vec<Panel>| {
            let n = ((b - a).abs() / h_max).ceil().max(1.0) as usize;
            for p in 0..n {
                // sweep outward from the origin
                let (pa, pb) = if leftward {
                    (
                        b - (p + 1) as f64 * (b - a) / n as f64,
                        b - p as f64 * (b - a) / n as f64,
                    )
                } else {
                    (
                        a + p as f64 * (b - a) / n as f64,
                        a + (p + 1) as f64 * (b - a) / n as f64,
                    )
                };
                let h = pb - pa;
                let first_node = u.len();
                for k in 0..q {
                    u.push(pa + h * rule.nodes[k]);
                    w.push(h * rule.weights[k]);
                }
                panels.push(Panel {
                    a: pa,
                    b: pb,
                    first_node,
                    leftward,
                });
            }
        };
        for win in right.windows(2) {
            push_piece(win[0], win[1], false, &mut panels);
        }
        let first_left_panel = panels.len();
        for win in left.windows(2) {
            // win[0] is nearer the origin
            push_piece(win[1], win[0], true, &mut panels);
        }
        Self {
            u,
            w,
            panels,
            first_left_panel,
            rule,
        }
    }

    /// Number of nodes.
    pub fn len(&self) -> usize {
        self.u.len()
    }

    /// Whether the rule has no nodes.
    pub fn is_empty(&self) -> bool {
        self.u.is_empty()
    }

    /// Cumulative integral F(u_j) = ∫_{origin}^{u_j} f for `dim` interleaved
    /// components: `f[j*dim + c]` is component c of the integrand at node j.
    /// Returns the values at the nodes and the values at the two ends (+½, −½).
    ///
    /// On each panel of width h, F(x_j) = F(a) + h Σ_k S_jk f_k (rightward) or
    /// F(b) − (h Σ_k w_k f_k − h Σ_k S_jk f_k) (leftward). The components are
    /// swept in blocks of 4, 2 and 1 of fixed width (unrolled, vectorised);
    /// per component the sums run over k in order, so the result does not
    /// depend on the blocking.
    pub fn cumulative(&self, f: &[f64], dim: usize, out: &mut [f64]) -> (Vec<f64>, Vec<f64>) {
        let mut head = vec![0.0; dim];
        let mut tail = vec![0.0; dim];
        let mut c0 = 0;
        while c0 < dim {
            let left = dim - c0;
            let width = if left >= 4 {
                self.sweep::<4>(f, dim, c0, out, &mut head, &mut tail);
                4
            } else if left >= 2 {
                self.sweep::<2>(f, dim, c0, out, &mut head, &mut tail);
                2
            } else {
                self.sweep::<1>(f, dim, c0, out, &mut head, &mut tail);
                1
            };
            c0 += width;
        }
        (head, tail)
    }

    /// [`CompositeRule::cumulative`] of the components c0..c0+W.
    fn sweep<const W: usize>(
        &self,
        f: &[f64],
        dim: usize,
        c0: usize,
        out: &mut [f64],
        head: &mut [f64],
        tail: &mut [f64],
    ) {
        let q = self.rule.len();
        let s = &self.rule.cumulative;
        let gw = &self.rule.weights;
        let mut block = vec![[0.0; W]; q];
        let mut start = [0.0; W];
        let mut head_v = [0.0; W];
        for (pi, panel) in self.panels.iter().enumerate() {
            if pi == self.first_left_panel {
                head_v = start;
                start = [0.0; W];
            }
            let h = panel.b - panel.a;
            let base = panel.first_node;
            for (k, b) in block.iter_mut().enumerate() {
                b.copy_from_slice(&f[(base + k) * dim + c0..(base + k) * dim + c0 + W]);
            }
            let mut total = [0.0; W];
            for (b, &wk) in block.iter().zip(gw) {
                for c in 0..W {
                    total[c] += wk * b[c];
                }
            }
            for t in &mut total {
                *t *= h;
            }
            let mut put = |j: usize, acc: &[f64; W]| {
                let target = &mut out[(base + j) * dim + c0..(base + j) * dim + c0 + W];
                if panel.leftward {
                    // start holds F(b); F(x_j) = F(b) - ∫_{x_j}^{b} f
                    for c in 0..W {
                        target[c] = start[c] - (total[c] - acc[c] * h);
                    }
                } else {
                    for c in 0..W {
                        target[c] = start[c] + acc[c] * h;
                    }
                }
            };
            // two nodes at a time (each block row loaded once for both)
            let mut j = 0;
            while j + 1 < q {
                let (mut acc0, mut acc1) = ([0.0; W], [0.0; W]);
                let (s0, s1) = (&s[j * q..(j + 1) * q], &s[(j + 1) * q..(j + 2) * q]);
                for ((b, &a0), &a1) in block.iter().zip(s0).zip(s1) {
                    for c in 0..W {
                        acc0[c] += a0 * b[c];
                        acc1[c] += a1 * b[c];
                    }
                }
                put(j, &acc0);
                put(j + 1, &acc1);
                j += 2;
            }
            if j < q {
                let mut acc = [0.0; W];
                for (b, &sjk) in block.iter().zip(&s[j * q..(j + 1) * q]) {
                    for c in 0..W {
                        acc[c] += sjk * b[c];
                    }
                }
                put(j, &acc);
            }
            for c in 0..W {
                if panel.leftward {
                    start[c] -= total[c];
                } else {
                    start[c] += total[c];
                }
            }
        }
        if self.first_left_panel == self.panels.len() {
            head_v = start;
            start = [0.0; W];
        }
        head[c0..c0 + W].copy_from_slice(&head_v);
        tail[c0..c0 + W].copy_from_slice(&start);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::Arc;

    #[test]
    fn gauss_rule_is_exact_to_degree_2q_minus_1() {
        for q in [2, 5, 12, 20] {
            let g = GaussLegendre::new(q);
            for d in 0..(2 * q) {
                let s: f64 = g
                    .nodes
                    .iter()
                    .zip(&g.weights)
                    .map(|(x, w)| w * x.powi(d as i32))
                    .sum();
                let exact = 1.0 / (d as f64 + 1.0);
                assert!((s - exact).abs() < 1e-13, "q={q} d={d}: {s} vs {exact}");
            }
        }
    }

    #[test]
    fn integration_matrix_is_exact_to_degree_q_minus_1() {
        let q = 9;
        let g = GaussLegendre::new(q);
        for d in 0..q {
            for j in 0..q {
                let s: f64 = (0..q)
                    .map(|k| g.cumulative[j * q + k] * g.nodes[k].powi(d as i32))
                    .sum();
                let exact = g.nodes[j].powi(d as i32 + 1) / (d as f64 + 1.0);
                assert!((s - exact).abs() < 1e-13);
            }
        }
    }

    #[test]
    fn cumulative_integral_of_cosine_matches_sine() {
        let settings = QuadratureSettings::default();
        let rule = CompositeRule::new(
            0.1,
            &[-0.2, 0.3],
            &settings,
            Arc::new(GaussLegendre::new(14)),
        );
        let k = 7.3;
        let f: Vec<f64> = rule.u.iter().flat_map(|&u| [(k * u).cos(), 1.0]).collect();
        let mut out = vec![0.0; f.len()];
        let (head, tail) = rule.cumulative(&f, 2, &mut out);
        for (j, &u) in rule.u.iter().enumerate() {
            let exact = ((k * u).sin() - (k * 0.1).sin()) / k;
            assert!((out[2 * j] - exact).abs() < 1e-13, "u={u}");
            assert!((out[2 * j + 1] - (u - 0.1)).abs() < 1e-14);
        }
        assert!((head[1] - 0.4).abs() < 1e-14 && (tail[1] + 0.6).abs() < 1e-14);
        assert!((head[0] - ((k * 0.5).sin() - (k * 0.1).sin()) / k).abs() < 1e-13);
        let total: f64 = rule.w.iter().sum();
        assert!((total - 1.0).abs() < 1e-14);
    }
}
