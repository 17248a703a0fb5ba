use super::*;
use crate::spline::Spline2;

#[test]
fn bicubic_matches_spline2_and_integrates_exactly() {
    let g = |x: f64, y: f64| (x * 0.7).cos() * (0.4 * y).sin() + x * y * 0.1;
    let n = 13;
    let (x0, hx, y0, hy) = (-2.0, 0.3, -1.0, 0.25);
    let vals: Vec<f64> = (0..n)
        .flat_map(|i| (0..n).map(move |j| g(x0 + hx * i as f64, y0 + hy * j as f64)))
        .collect();
    let s2 = Spline2::new(x0, hx, n, y0, hy, n, &vals);
    let cols: Vec<Column> = (0..n)
        .map(|j| {
            let col: Vec<f64> = (0..n).map(|i| vals[i * n + j]).collect();
            let second = crate::spline::natural_second_derivatives(&col, hx);
            let mut cumulative = vec![0.0; n];
            for k in 0..n - 1 {
                cumulative[k + 1] = cumulative[k] + 0.5 * hx * (col[k] + col[k + 1])
                    - hx.powi(3) / 24.0 * (second[k] + second[k + 1]);
            }
            Column {
                values: col,
                second,
                cumulative,
            }
        })
        .collect();
    let fields = Fields {
        ax: Axis::new(x0, hx, n),
        ay: Axis::new(y0, hy, n),
        fields: vec![cols; N_FIELDS],
    };
    let mut scratch = Scratch {
        wv: vec![0.0; n],
        wd: vec![0.0; n],
    };
    let mut out = [FieldSample::default(); N_FIELDS];
    for (x, y) in [(0.33, 1.71), (-1.99, -0.6), (1.5, 0.0), (0.9, 1.99)] {
        fields.eval(x, y, &mut scratch, &mut out);
        let (v, grad) = s2.eval(x, y);
        assert!((out[0].value - v).abs() < 1e-13, "{} vs {v}", out[0].value);
        assert!((out[0].dx - grad[0]).abs() < 1e-12);
        assert!((out[0].dy - grad[1]).abs() < 1e-12);
        // integral along x of the spline: fine Gauss–Legendre reference
        let gl = GaussLegendre::new(8);
        let cells = 400;
        let mut reference = 0.0;
        for c in 0..cells {
            let (a, b) = (
                x0 + (x - x0) * c as f64 / cells as f64,
                x0 + (x - x0) * (c + 1) as f64 / cells as f64,
            );
            for (t, w) in gl.nodes.iter().zip(&gl.weights) {
                reference += (b - a) * w * s2.eval(a + t * (b - a), y).0;
            }
        }
        assert!(
            (out[0].integral - reference).abs() < 1e-10,
            "{} vs {reference}",
            out[0].integral
        );
    }
}

#[test]
fn parameters_round_trip() {
    let g = Gait::Fourier {
        mean: vec![0.1, -0.2],
        cos: vec![vec![1.0, 0.5], vec![0.0]],
        sin: vec![vec![0.0, 0.2], vec![0.7]],
    };
    let p = fourier_parameters(&g, 3).expect("params");
    assert_eq!(p.len(), 14);
    let back = fourier_gait(&p, 3).expect("gait");
    for k in 0..11 {
        let t = k as f64 / 11.0;
        let (a, _) = g.sample(t);
        let (b, _) = back.sample(t);
        assert!((a[0] - b[0]).abs() < 1e-15 && (a[1] - b[1]).abs() < 1e-15);
    }
    assert!(fourier_parameters(&g, 1).is_err());
}
