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
#[derive(Debug, Clone)]
pub struct Spline2 {
    x0: f64,
    hx: f64,
    nx: usize,
    y0: f64,
    hy: f64,
    ny: usize,
    /// Column j (fixed y): values along x and their second derivatives.
    columns: Vec<(Vec<f64>, Vec<f64>)>,
}

impl Spline2 {
    /// The spline through grid values (nx, ny ≥ 2).
    pub fn new(x0: f64, hx: f64, nx: usize, y0: f64, hy: f64, ny: usize, values: &[f64]) -> Self {
        let columns = (0..ny)
            .map(|j| {
                let col: Vec<f64> = (0..nx).map(|i| values[i * ny + j]).collect();
                let m = natural_second_derivatives(&col, hx);
                (col, m)
            })
            .collect();
        Self {
            x0,
            hx,
            nx,
            y0,
            hy,
            ny,
            columns,
        }
    }

    /// Value and gradient (∂/∂x, ∂/∂y) at (x, y).
    pub fn eval(&self, x: f64, y: f64) -> (f64, [f64; 2]) {
        let mut along = Vec::with_capacity(self.ny);
        let mut along_dx = Vec::with_capacity(self.ny);
        for (col, m) in &self.columns {
            let (v, d) = eval_segment(self.x0, self.hx, col, m, x);
            along.push(v);
            along_dx.push(d);
        }
        let m = natural_second_derivatives(&along, self.hy);
        let (value, dy) = eval_segment(self.y0, self.hy, &along, &m, y);
        let mdx = natural_second_derivatives(&along_dx, self.hy);
        let (dx, _) = eval_segment(self.y0, self.hy, &along_dx, &mdx, y);
        (value, [dx, dy])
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
}
