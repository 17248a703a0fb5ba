//! The tensor-product cubic B-spline basis of the smooth fits ([`super::super::fit_smooth`],
//! [`super::super::fit_smooth_nd`]) and its roughness penalty.
//!
//! One uniform cubic B-spline basis per axis, n = segments + 3 functions, four non-zero at any
//! point (the end segments extended polynomially outside the box); column j of A has the nᵐ
//! products B_a₁(α₁) ⋯ B_a_m(α_m), coefficient (j, a₁, …, a_m) at j·nᵐ + Σ_l a_l n^{m−1−l}. The
//! design row of an observation (α, α̇) holds −α̇_j Π_l B_{a_l}(α_l) (4ᵐ entries per column);
//! the penalty is the second difference along each axis of each coefficient grid,
//! P = Σ_j Σ_l I ⊗ … ⊗ D₂ᵀD₂ (axis l) ⊗ … ⊗ I.

use nalgebra::DMatrix;

/// Uniform cubic B-spline basis on [lo, hi] with `segments` segments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(in crate::empirical) struct Basis {
    pub(in crate::empirical) lo: f64,
    pub(in crate::empirical) h: f64,
    pub(in crate::empirical) segments: usize,
}

impl Basis {
    pub(in crate::empirical) fn n(&self) -> usize {
        self.segments + 3
    }

    /// First basis index and the values of the four non-zero functions at x (the end segments
    /// are extended polynomially outside [lo, hi]).
    pub(in crate::empirical) fn values(&self, x: f64) -> (usize, [f64; 4]) {
        let (s, u) = self.locate(x);
        (s, cubic(u))
    }

    /// [`Basis::values`] and the derivatives of the four functions at x.
    pub(in crate::empirical) fn eval(&self, x: f64) -> (usize, [f64; 4], [f64; 4]) {
        let (s, u) = self.locate(x);
        let v = 1.0 - u;
        let d = [
            -0.5 * v * v / self.h,
            (1.5 * u * u - 2.0 * u) / self.h,
            (-1.5 * u * u + u + 0.5) / self.h,
            0.5 * u * u / self.h,
        ];
        (s, cubic(u), d)
    }

    /// The segment of x and the position u in it (outside [lo, hi]: the end segment's).
    fn locate(&self, x: f64) -> (usize, f64) {
        let t = (x - self.lo) / self.h;
        let s = (t.floor().max(0.0) as usize).min(self.segments - 1);
        (s, t - s as f64)
    }
}

/// The four uniform cubic B-spline pieces at u ∈ [0, 1) of a segment.
fn cubic(u: f64) -> [f64; 4] {
    let v = 1.0 - u;
    [
        v * v * v / 6.0,
        (3.0 * u * u * u - 6.0 * u * u + 4.0) / 6.0,
        (-3.0 * u * u * u + 3.0 * u * u + 3.0 * u + 1.0) / 6.0,
        u * u * u / 6.0,
    ]
}

/// The tensor-product basis: one uniform cubic B-spline basis per axis.
#[derive(Debug, Clone, PartialEq)]
pub(in crate::empirical) struct Tensor {
    pub(in crate::empirical) axes: Vec<Basis>,
    /// Basis functions per axis.
    pub(in crate::empirical) n: usize,
    /// Coefficient strides per axis, n^{m−1−l}.
    pub(in crate::empirical) strides: Vec<usize>,
    /// Coefficients per column of A, nᵐ.
    pub(in crate::empirical) block: usize,
}

/// The non-zero basis products at one shape: offsets (relative to a column's block) and
/// weights of the 4ᵐ functions, and with derivatives their ∂/∂α_l (`deriv[l][c]`).
pub(in crate::empirical) struct Local {
    pub(in crate::empirical) off: Vec<usize>,
    pub(in crate::empirical) w: Vec<f64>,
    pub(in crate::empirical) deriv: Vec<Vec<f64>>,
}

impl Tensor {
    pub(in crate::empirical) fn new(axes: Vec<Basis>) -> Self {
        let m = axes.len();
        let n = axes[0].n();
        let strides: Vec<usize> = (0..m).map(|l| n.pow((m - 1 - l) as u32)).collect();
        Tensor {
            axes,
            n,
            strides,
            block: n.pow(m as u32),
        }
    }

    pub(in crate::empirical) fn m(&self) -> usize {
        self.axes.len()
    }

    /// Coefficients per component, p = m nᵐ.
    pub(in crate::empirical) fn p(&self) -> usize {
        self.m() * self.block
    }

    pub(in crate::empirical) fn local(&self, alpha: &[f64], deriv: bool) -> Local {
        let m = self.m();
        let mut off = vec![0usize];
        let mut w = vec![1.0];
        let mut d: Vec<Vec<f64>> = if deriv { vec![vec![1.0]; m] } else { vec![] };
        for (l, b) in self.axes.iter().enumerate() {
            let (s, v, dv) = b.eval(alpha[l]);
            let stride = self.strides[l];
            off = off
                .iter()
                .flat_map(|&o| (0..4).map(move |a| o + (s + a) * stride))
                .collect();
            w = w
                .iter()
                .flat_map(|&x| v.iter().map(move |&y| x * y))
                .collect();
            for (k, dk) in d.iter_mut().enumerate() {
                let f = if k == l { dv } else { v };
                *dk = dk
                    .iter()
                    .flat_map(|&x| f.iter().map(move |&y| x * y))
                    .collect();
            }
        }
        Local { off, w, deriv: d }
    }

    /// The first basis index and the four values per axis at α.
    pub(in crate::empirical) fn axes_at(&self, alpha: &[f64]) -> AxesAt {
        let mut out = [(0usize, [0.0; 4]); MAX_M];
        for (l, b) in self.axes.iter().enumerate() {
            out[l] = b.values(alpha[l]);
        }
        out
    }

    /// Appends the design row of (α, α̇): (j·nᵐ + offset, −α̇_j Π_l B_{a_l}(α_l)), ascending
    /// (the products in the planar module's order, ((−α̇_j · B_a₁) · B_a₂) ⋯). Dispatches to
    /// the fixed-size [`Tensor::design_row_m`] (every fit has m ≤ 5: [`MAX_UNKNOWNS`]).
    pub(in crate::empirical) fn design_row(
        &self,
        alpha: &[f64],
        alpha_dot: &[f64],
        row: &mut Vec<(usize, f64)>,
    ) {
        match self.m() {
            1 => self.design_row_m::<1>(alpha, alpha_dot, row),
            2 => self.design_row_m::<2>(alpha, alpha_dot, row),
            3 => self.design_row_m::<3>(alpha, alpha_dot, row),
            4 => self.design_row_m::<4>(alpha, alpha_dot, row),
            5 => self.design_row_m::<5>(alpha, alpha_dot, row),
            _ => self.design_row_any(alpha, alpha_dot, row),
        }
    }

    /// [`Tensor::design_row`] for M shape variables known at compile time (no heap, the
    /// 4ᴹ products unrolled; the same products in the same order as the general loop).
    fn design_row_m<const M: usize>(
        &self,
        alpha: &[f64],
        alpha_dot: &[f64],
        row: &mut Vec<(usize, f64)>,
    ) {
        let mut parts = [(0usize, [0.0; 4]); M];
        let mut strides = [0usize; M];
        for l in 0..M {
            parts[l] = self.axes[l].values(alpha[l]);
            strides[l] = self.strides[l];
        }
        row.reserve(M << (2 * M));
        for (j, &ad) in alpha_dot.iter().enumerate().take(M) {
            let base = j * self.block;
            for c in 0..1usize << (2 * M) {
                let (mut off, mut w) = (base, -ad);
                for l in 0..M {
                    let a = (c >> (2 * (M - 1 - l))) & 3;
                    off += (parts[l].0 + a) * strides[l];
                    w *= parts[l].1[a];
                }
                row.push((off, w));
            }
        }
    }

    /// [`Tensor::design_row`] for any m (the reference the fixed-size rows are tested against).
    fn design_row_any(&self, alpha: &[f64], alpha_dot: &[f64], row: &mut Vec<(usize, f64)>) {
        let m = self.m();
        let parts: Vec<(usize, [f64; 4])> = self
            .axes
            .iter()
            .zip(alpha)
            .map(|(b, &x)| b.values(x))
            .collect();
        for (j, &ad) in alpha_dot.iter().enumerate() {
            let base = j * self.block;
            for c in 0..1usize << (2 * m) {
                let (mut off, mut w) = (base, -ad);
                for (l, (s, v)) in parts.iter().enumerate() {
                    let a = (c >> (2 * (m - 1 - l))) & 3;
                    off += (s + a) * self.strides[l];
                    w *= v[a];
                }
                row.push((off, w));
            }
        }
    }
}

/// Largest number of shape variables of a tensor (the unknowns' cap admits m ≤ 5).
pub(in crate::empirical) const MAX_M: usize = 8;

/// The first basis index and the four values of each axis at one shape.
pub(in crate::empirical) type AxesAt = [(usize, [f64; 4]); MAX_M];

/// The second-difference penalty along every axis of every column's coefficient grid.
pub(in crate::empirical) fn penalty(tensor: &Tensor) -> DMatrix<f64> {
    let (m, n, block) = (tensor.m(), tensor.n, tensor.block);
    let p = tensor.p();
    let mut out = DMatrix::<f64>::zeros(p, p);
    let d2 = [1.0, -2.0, 1.0];
    for j in 0..m {
        for l in 0..m {
            let stride = tensor.strides[l];
            for base in 0..block {
                // `base` runs over the coefficients whose index along axis l is a start.
                let a = (base / stride) % n;
                if a + 2 >= n {
                    continue;
                }
                let ix = [0, 1, 2].map(|t| j * block + base + t * stride);
                for r in 0..3 {
                    for c in 0..3 {
                        out[(ix[r], ix[c])] += d2[r] * d2[c];
                    }
                }
            }
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The fixed-size design rows are the general loop's, bit for bit, for every m a fit admits
    /// (and the basis products of `eval_a` are the tensor's `local` weights).
    #[test]
    fn fixed_size_design_rows_are_the_general_rows() {
        for m in 1..=5 {
            let axes = (0..m)
                .map(|l| Basis {
                    lo: -1.0 - 0.3 * l as f64,
                    h: 0.37 + 0.05 * l as f64,
                    segments: 4,
                })
                .collect();
            let t = Tensor::new(axes);
            for k in 0..7 {
                // inside, on knots and outside the box (the end segments' extension)
                let alpha: Vec<f64> = (0..m)
                    .map(|l| -2.0 + 0.61 * k as f64 + 0.13 * l as f64)
                    .collect();
                let dot: Vec<f64> = (0..m)
                    .map(|l| 0.7 - 0.4 * l as f64 + 0.1 * k as f64)
                    .collect();
                let (mut fast, mut any) = (Vec::new(), Vec::new());
                t.design_row(&alpha, &dot, &mut fast);
                t.design_row_any(&alpha, &dot, &mut any);
                assert_eq!(fast.len(), m << (2 * m));
                assert_eq!(fast, any, "m = {m}, α = {alpha:?}");
                let loc = t.local(&alpha, false);
                let mut ones = Vec::new();
                t.design_row(&alpha, &vec![-1.0; m], &mut ones);
                for (j, col) in ones.chunks_exact(1 << (2 * m)).enumerate() {
                    for (q, &(o, w)) in col.iter().enumerate() {
                        assert_eq!(o, j * t.block + loc.off[q]);
                        assert_eq!(w, loc.w[q]);
                    }
                }
            }
        }
    }
}
