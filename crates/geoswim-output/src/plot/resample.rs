//! Bilinear resampling of a tensor-grid scalar field, for heat maps drawn as
//! interpolated shading rather than one block per grid node.
//!
//! On the cell [x_i, x_{i+1}] × [y_j, y_{j+1}] with t = (x − x_i)/(x_{i+1} − x_i),
//! s = (y − y_j)/(y_{j+1} − y_j):
//! f(x, y) = (1−t)(1−s) f_ij + t(1−s) f_{i+1,j} + (1−t)s f_{i,j+1} + ts f_{i+1,j+1}.
//! A non-finite corner makes the value non-finite (drawn as missing).

/// `n` evenly spaced points from the first to the last value of `axis`.
fn spread(axis: &[f64], n: usize) -> Vec<f64> {
    let (a, b) = (axis[0], axis[axis.len() - 1]);
    if n < 2 || axis.len() < 2 {
        return axis.to_vec();
    }
    (0..n)
        .map(|k| a + (b - a) * k as f64 / (n - 1) as f64)
        .collect()
}

/// The cell index i with axis[i] ≤ v ≤ axis[i+1] and the fraction t in it.
fn locate(axis: &[f64], v: f64) -> (usize, f64) {
    let n = axis.len();
    let i = match axis.partition_point(|&a| a <= v) {
        0 => 0,
        k => (k - 1).min(n - 2),
    };
    let h = axis[i + 1] - axis[i];
    (
        i,
        if h > 0.0 {
            ((v - axis[i]) / h).clamp(0.0, 1.0)
        } else {
            0.0
        },
    )
}

/// The field (`values[i * ny + j]` at `(x[i], y[j])`) resampled bilinearly on
/// `n × n` evenly spaced points spanning the same ranges. Axes with fewer than
/// two points are returned unchanged.
pub fn bilinear(x: &[f64], y: &[f64], values: &[f64], n: usize) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    if x.len() < 2 || y.len() < 2 || n < 2 {
        return (x.to_vec(), y.to_vec(), values.to_vec());
    }
    let (xs, ys) = (spread(x, n), spread(y, n));
    let ny = y.len();
    let cells_y: Vec<(usize, f64)> = ys.iter().map(|&v| locate(y, v)).collect();
    let mut out = Vec::with_capacity(xs.len() * ys.len());
    for &xv in &xs {
        let (i, t) = locate(x, xv);
        for &(j, s) in &cells_y {
            let f = |a: usize, b: usize| values[a * ny + b];
            out.push(
                (1.0 - t) * (1.0 - s) * f(i, j)
                    + t * (1.0 - s) * f(i + 1, j)
                    + (1.0 - t) * s * f(i, j + 1)
                    + t * s * f(i + 1, j + 1),
            );
        }
    }
    (xs, ys, out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bilinear_resampling_is_exact_for_bilinear_fields_and_keeps_the_nodes() {
        let x = [-1.0, 0.0, 0.5, 2.0];
        let y = [0.0, 1.0, 3.0];
        let f = |a: f64, b: f64| 2.0 + 3.0 * a - b + 0.5 * a * b;
        let values: Vec<f64> = x
            .iter()
            .flat_map(|&a| y.iter().map(move |&b| f(a, b)))
            .collect();
        let (xs, ys, v) = bilinear(&x, &y, &values, 13);
        assert_eq!((xs.len(), ys.len(), v.len()), (13, 13, 169));
        assert_eq!((xs[0], xs[12], ys[0], ys[12]), (-1.0, 2.0, 0.0, 3.0));
        for (i, &a) in xs.iter().enumerate() {
            for (j, &b) in ys.iter().enumerate() {
                assert!((v[i * 13 + j] - f(a, b)).abs() < 1e-12, "({a}, {b})");
            }
        }
        let bad: Vec<f64> = values
            .iter()
            .enumerate()
            .map(|(k, &v)| if k == 0 { f64::NAN } else { v })
            .collect();
        let (_, _, w) = bilinear(&x, &y, &bad, 13);
        assert!(w[0].is_nan() && w[168].is_finite());
    }
}
