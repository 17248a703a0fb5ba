//! Natural cubic splines on uniform knots, in one and two dimensions.
//!
//! Used to interpolate fields given at grid nodes (the optimal-coordinate
//! potentials β, the CCF) with continuous first and second derivatives, and
//! to differentiate the interpolant exactly. Outside the knots the end
//! cubic is continued.

/// A natural cubic spline through values at uniform knots x₀ + k h.
#[derive(Debug, Clone)]
pub struct Spline1 {
    x0: f64,
    h: f64,
    values: Vec<f64>,
    second: Vec<f64>,
}

/// Second derivatives of the natural spline through `v` (uniform spacing `h`):
/// m₀ = m_{n−1} = 0, m_{k−1} + 4m_k + m_{k+1} = 6(v_{k−1} − 2v_k + v_{k+1})/h².
pub(crate) fn natural_second_derivatives(v: &[f64], h: f64) -> Vec<f64> {
    let n = v.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    // interior equations: m[k-1] + 4 m[k] + m[k+1] = 6 (v[k-1] - 2 v[k] + v[k+1]) / h²
    let k_int = n - 2;
    let mut c = vec![0.0; k_int];
    let mut d = vec![0.0; k_int];
    for k in 0..k_int {
        let rhs = 6.0 * (v[k] - 2.0 * v[k + 1] + v[k + 2]) / (h * h);
        let denom = if k == 0 { 4.0 } else { 4.0 - c[k - 1] };
        c[k] = 1.0 / denom;
        d[k] = if k == 0 {
            rhs / denom
        } else {
            (rhs - d[k - 1]) / denom
        };
    }
    for k in (0..k_int).rev() {
        let next = if k + 1 < k_int { m[k + 2] } else { 0.0 };
        m[k + 1] = d[k] - c[k] * next;
    }
    m
}

impl Spline1 {
    /// The spline through `values` at knots x₀, x₀ + h, … (at least two).
    pub fn new(x0: f64, h: f64, values: Vec<f64>) -> Self {
        let second = natural_second_derivatives(&values, h);
        Self {
            x0,
            h,
            values,
            second,
        }
    }

    /// Value and first derivative at x.
    pub fn eval(&self, x: f64) -> (f64, f64) {
        eval_segment(self.x0, self.h, &self.values, &self.second, x)
    }
}

fn eval_segment(x0: f64, h: f64, v: &[f64], m: &[f64], x: f64) -> (f64, f64) {
    let n = v.len();
    if n == 1 {
        return (v[0], 0.0);
    }
    let s = (x - x0) / h;
    let k = (s.floor().max(0.0) as usize).min(n - 2);
    let a = x0 + k as f64 * h;
    let b = a + h;
    let (ta, tb) = ((b - x) / h, (x - a) / h);
    let value = ta * v[k]
        + tb * v[k + 1]
        + ((ta * ta * ta - ta) * m[k] + (tb * tb * tb - tb) * m[k + 1]) * h * h / 6.0;
    let slope = (v[k + 1] - v[k]) / h
        + ((1.0 - 3.0 * ta * ta) * m[k] + (3.0 * tb * tb - 1.0) * m[k + 1]) * h / 6.0;
    (value, slope)
}

/// A tensor-product natural cubic spline over a uniform grid:
/// `values[i * ny + j]` is at (x₀ + i hx, y₀ + j hy).
///
/// S(x, y) = Σᵢⱼ vᵢⱼ cᵢ(x) dⱼ(y) with cᵢ, dⱼ the cardinal natural splines of the two axes. Built
/// once: the second derivatives along x (mₓ, each column's natural spline), along y (m_y, each
/// row's) and the mixed ones m_xy (the y-spline's second derivatives of mₓ). On the cell
/// [xₖ, xₖ₊₁] × [y_l, y_l₊₁], with the 1-D weights w(t) = (t_a, t_b, (t_a³ − t_a)h²/6,
/// (t_b³ − t_b)h²/6), t_a = (xₖ₊₁ − x)/h, t_b = 1 − t_a,
///
///   uⱼ = w_x · (vₖⱼ, vₖ₊₁ⱼ, mₓₖⱼ, mₓₖ₊₁ⱼ),  (m_y u)ⱼ = w_x · (m_yₖⱼ, m_yₖ₊₁ⱼ, m_xyₖⱼ, m_xyₖ₊₁ⱼ),
///   S = w_y · (u_l, u_l₊₁, (m_y u)_l, (m_y u)_l₊₁),
///
/// which is the y-spline through the x-splines' values at x (the second derivatives are linear
/// in the values), evaluated in O(1) rather than by a tridiagonal solve per point.
#[derive(Debug, Clone)]
pub struct Spline2 {
    x0: f64,
    hx: f64,
    nx: usize,
    y0: f64,
    hy: f64,
    ny: usize,
    /// Per node (row-major like the values): value, m_x, m_y, m_xy.
    nodes: Vec<[f64; 4]>,
}

/// Cell index, weights w(t) and their derivatives d w/dx on a uniform axis (module formulas).
fn axis_weights(x0: f64, h: f64, n: usize, x: f64) -> (usize, [f64; 4], [f64; 4]) {
    let s = (x - x0) / h;
    let k = (s.floor().max(0.0) as usize).min(n - 2);
    let a = x0 + k as f64 * h;
    let (ta, tb) = ((a + h - x) / h, (x - a) / h);
    let c = h * h / 6.0;
    (
        k,
        [ta, tb, (ta * ta * ta - ta) * c, (tb * tb * tb - tb) * c],
        [
            -1.0 / h,
            1.0 / h,
            (1.0 - 3.0 * ta * ta) * h / 6.0,
            (3.0 * tb * tb - 1.0) * h / 6.0,
        ],
    )
}

impl Spline2 {
    /// The spline through grid values (nx, ny ≥ 2).
    pub fn new(x0: f64, hx: f64, nx: usize, y0: f64, hy: f64, ny: usize, values: &[f64]) -> Self {
        let mut nodes = vec![[0.0; 4]; nx * ny];
        for (q, v) in values.iter().enumerate().take(nx * ny) {
            nodes[q][0] = *v;
        }
        // m_x: along x for each column j
        for j in 0..ny {
            let col: Vec<f64> = (0..nx).map(|i| nodes[i * ny + j][0]).collect();
            for (i, m) in natural_second_derivatives(&col, hx).into_iter().enumerate() {
                nodes[i * ny + j][1] = m;
            }
        }
        // m_y of the values and m_xy of m_x: along y for each row i
        for i in 0..nx {
            for (src, dst) in [(0, 2), (1, 3)] {
                let row: Vec<f64> = (0..ny).map(|j| nodes[i * ny + j][src]).collect();
                for (j, m) in natural_second_derivatives(&row, hy).into_iter().enumerate() {
                    nodes[i * ny + j][dst] = m;
                }
            }
        }
        Self {
            x0,
            hx,
            nx,
            y0,
            hy,
            ny,
            nodes,
        }
    }

    /// Value and gradient (∂/∂x, ∂/∂y) at (x, y).
    pub fn eval(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let dot = |w: &[f64; 4], v: [f64; 4]| w[0] * v[0] + w[1] * v[1] + w[2] * v[2] + w[3] * v[3];
        if self.nx < 2 || self.ny < 2 {
            return (self.nodes.first().map_or(f64::NAN, |n| n[0]), [0.0, 0.0]);
        }
        let (k, wx, dwx) = axis_weights(self.x0, self.hx, self.nx, x);
        let (l, wy, dwy) = axis_weights(self.y0, self.hy, self.ny, y);
        // along x at the cell's two y knots: u, m_y u (value), and their x-derivatives
        let (mut u, mut du) = ([0.0; 4], [0.0; 4]);
        for (c, j) in [l, l + 1].into_iter().enumerate() {
            let (p, q) = (
                &self.nodes[k * self.ny + j],
                &self.nodes[(k + 1) * self.ny + j],
            );
            let vals = [p[0], q[0], p[1], q[1]];
            let my = [p[2], q[2], p[3], q[3]];
            u[c] = dot(&wx, vals);
            u[2 + c] = dot(&wx, my);
            du[c] = dot(&dwx, vals);
            du[2 + c] = dot(&dwx, my);
        }
        (dot(&wy, u), [dot(&wy, du), dot(&dwy, u)])
    }

    /// The linear weights wᵢⱼ with value(x, y) = Σ wᵢⱼ valuesᵢⱼ (row-major like `values`).
    pub fn cardinal_weights(&self, x: f64, y: f64) -> Vec<f64> {
        let wx = cardinal(self.x0, self.hx, self.nx, x);
        let wy = cardinal(self.y0, self.hy, self.ny, y);
        let mut w = vec![0.0; self.nx * self.ny];
        for i in 0..self.nx {
            for j in 0..self.ny {
                w[i * self.ny + j] = wx[i] * wy[j];
            }
        }
        w
    }
}

/// Weights of the 1-D natural spline's value at x on its knot values.
fn cardinal(x0: f64, h: f64, n: usize, x: f64) -> Vec<f64> {
    (0..n)
        .map(|k| {
            let mut e = vec![0.0; n];
            e[k] = 1.0;
            let m = natural_second_derivatives(&e, h);
            eval_segment(x0, h, &e, &m, x).0
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reproduces_cubics_inside_and_interpolates() {
        // a natural spline reproduces linear functions exactly, and interpolates knots
        let s = Spline1::new(
            -1.0,
            0.25,
            (0..9)
                .map(|k| 2.0 * (-1.0 + 0.25 * k as f64) + 1.0)
                .collect(),
        );
        for x in [-0.93, 0.1, 0.77] {
            let (v, d) = s.eval(x);
            assert!((v - (2.0 * x + 1.0)).abs() < 1e-14 && (d - 2.0).abs() < 1e-13);
        }
        // smooth function: O(h^4) accuracy in the interior
        let f = |x: f64| (1.3 * x).sin();
        let s = Spline1::new(0.0, 0.05, (0..=100).map(|k| f(0.05 * k as f64)).collect());
        let (v, d) = s.eval(2.512);
        assert!((v - f(2.512)).abs() < 1e-7 && (d - 1.3 * (1.3f64 * 2.512).cos()).abs() < 1e-5);
        // 2-D: gradient matches differences of the interpolant, weights reproduce values
        let g = |x: f64, y: f64| (x * 0.7).cos() * (0.4 * y).sin() + x * y;
        let (nx, ny) = (21, 17);
        let vals: Vec<f64> = (0..nx)
            .flat_map(|i| (0..ny).map(move |j| g(-2.0 + 0.2 * i as f64, -1.0 + 0.25 * j as f64)))
            .collect();
        let s2 = Spline2::new(-2.0, 0.2, nx, -1.0, 0.25, ny, &vals);
        let (x, y) = (0.33, 1.71);
        let (v, grad) = s2.eval(x, y);
        assert!((v - g(x, y)).abs() < 1e-4);
        let e = 1e-6;
        let fdx = (s2.eval(x + e, y).0 - s2.eval(x - e, y).0) / (2.0 * e);
        let fdy = (s2.eval(x, y + e).0 - s2.eval(x, y - e).0) / (2.0 * e);
        assert!((fdx - grad[0]).abs() < 1e-8 && (fdy - grad[1]).abs() < 1e-8);
        let w = s2.cardinal_weights(x, y);
        let wv: f64 = w.iter().zip(&vals).map(|(a, b)| a * b).sum();
        assert!((wv - v).abs() < 1e-13);
        let (v0, _) = s2.eval(-2.0 + 0.2 * 3.0, -1.0 + 0.25 * 5.0);
        assert!((v0 - vals[3 * ny + 5]).abs() < 1e-14);
    }

    /// The second method: the y-spline through the x-splines' values (and x-slopes) at x,
    /// one tridiagonal solve per point, as the tensor product is defined.
    fn nested(
        (x0, hx, nx): (f64, f64, usize),
        (y0, hy, ny): (f64, f64, usize),
        vals: &[f64],
        x: f64,
        y: f64,
    ) -> (f64, [f64; 2]) {
        let (mut along, mut along_dx) = (vec![], vec![]);
        for j in 0..ny {
            let col: Vec<f64> = (0..nx).map(|i| vals[i * ny + j]).collect();
            let s = Spline1::new(x0, hx, col);
            let (v, d) = s.eval(x);
            along.push(v);
            along_dx.push(d);
        }
        let (v, dy) = Spline1::new(y0, hy, along).eval(y);
        let (dx, _) = Spline1::new(y0, hy, along_dx).eval(y);
        (v, [dx, dy])
    }

    #[test]
    fn the_precomputed_tensor_spline_equals_the_nested_one_inside_and_outside() {
        let g = |x: f64, y: f64| (1.9 * x).sin() * (0.8 * y).cos() + 0.3 * x * x * y;
        for (nx, ny) in [(2, 2), (3, 7), (21, 17)] {
            let (hx, hy) = (3.0 / (nx - 1) as f64, 2.0 / (ny - 1) as f64);
            let vals: Vec<f64> = (0..nx)
                .flat_map(|i| (0..ny).map(move |j| g(-1.0 + hx * i as f64, 0.5 + hy * j as f64)))
                .collect();
            let s2 = Spline2::new(-1.0, hx, nx, 0.5, hy, ny, &vals);
            for (x, y) in [
                (-1.4, 0.2),
                (-1.0, 0.5),
                (0.123, 1.37),
                (2.0, 2.5),
                (2.3, 2.9),
            ] {
                let (v, g2) = s2.eval(x, y);
                let (w, h2) = nested((-1.0, hx, nx), (0.5, hy, ny), &vals, x, y);
                let tol = 1e-12 * (1.0 + w.abs());
                assert!(
                    (v - w).abs() < tol,
                    "value at ({x}, {y}) on {nx}×{ny}: {v} vs {w}"
                );
                for c in 0..2 {
                    assert!(
                        (g2[c] - h2[c]).abs() < 1e-11 * (1.0 + h2[c].abs()),
                        "gradient {c} at ({x}, {y}) on {nx}×{ny}: {} vs {}",
                        g2[c],
                        h2[c]
                    );
                }
            }
        }
    }
}
