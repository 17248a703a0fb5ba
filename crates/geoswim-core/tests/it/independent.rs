//! The spectral quadrature against independent computations of the same physics.
use crate::common;
use common::*;
use geoswim_core::{BaseFrame, Elongation, QuadratureSettings, System};
use nalgebra::{DMatrix, Matrix2, Matrix3xX, Vector2};

/// A of the lumped three-link model ([`lumped_purcell_a_and_m`]), as the reference program
/// computes it: each link drags at its midpoint with diag(l, r l, r l³/12).
fn lumped_purcell(alpha: [f64; 2], r: f64) -> Matrix3xX<f64> {
    let (a, _) = lumped_purcell_a_and_m(alpha, r);
    Matrix3xX::from_fn(2, |r, c| a[(r, c)])
}

#[test]
fn purcell_continuous_integral_equals_lumped_links() {
    let s = System::preset("purcell").expect("preset");
    let mut rng = Rng(23);
    for r in [2.0, 1.5, 4.0] {
        let s = s.modified(|sp| sp.drag_ratio = r).expect("system");
        for _ in 0..50 {
            let alpha = [rng.uniform(-3.0, 3.0), rng.uniform(-3.0, 3.0)];
            let d = max_abs_diff(&s.connection(&alpha).expect("A"), &lumped_purcell(alpha, r));
            assert!(d < 1e-13, "r={r} {alpha:?}: {d}");
        }
    }
}

/// Independent fine fixed-step discretisation: RK4 in u of the backbone ODE
/// together with the drag integrals, with ∂P/∂α taken by finite differences
/// of whole backbones (so the analytic gradient formula is not reused).
fn rk4_connection(system: &System, alpha: &[f64], steps_per_unit: usize) -> Matrix3xX<f64> {
    let spec = system.spec();
    let basis = system.basis();
    let m = alpha.len();
    let (r, c, len) = (spec.drag_ratio, spec.drag_coefficient, spec.length);
    let origin = basis.origin();
    let mut breaks = basis.breakpoints();
    breaks.extend([-0.5, 0.5, origin]);
    breaks.sort_by(f64::total_cmp);
    // backbone positions on a fine grid for shape a, piece by piece from the origin
    let stretch = |k: f64| spec.elongation.stretch(k).expect("in range").0;
    // evaluate the modes strictly inside the piece [lo, hi]
    let inside = |u: f64, lo: f64, hi: f64| u.clamp(lo + 1e-13, hi - 1e-13);
    let sample = |a: &[f64], us: &[f64], lo: f64, hi: f64| -> Vec<(f64, f64, f64, f64)> {
        // returns (u, x, y, θ) — RK4 on (x, y) with θ analytic
        let theta = |u: f64| {
            (0..m)
                .map(|i| a[i] * basis.mode_integral(i, inside(u, lo, hi)))
                .sum::<f64>()
        };
        let kappa = |u: f64| {
            (0..m)
                .map(|i| a[i] * basis.mode(i, inside(u, lo, hi)))
                .sum::<f64>()
        };
        let f = |u: f64| {
            let (s, co) = theta(u).sin_cos();
            let l = stretch(kappa(u));
            (len * l * co, len * l * s)
        };
        let mut out = vec![(us[0], 0.0, 0.0, theta(us[0]))];
        let (mut x, mut y) = (0.0, 0.0);
        for w in us.windows(2) {
            let (u0, h) = (w[0], w[1] - w[0]);
            let k1 = f(u0);
            let k2 = f(u0 + h / 2.0);
            let k4 = f(u0 + h);
            x += h / 6.0 * (k1.0 + 4.0 * k2.0 + k4.0);
            y += h / 6.0 * (k1.1 + 4.0 * k2.1 + k4.1);
            out.push((w[1], x, y, theta(w[1])));
        }
        out
    };
    let mut full = DMatrix::<f64>::zeros(3 + m, 3 + m);
    // sweep each piece; positions must be continuous across pieces
    for dir in [1.0f64, -1.0] {
        let mut start = (0.0, 0.0);
        let mut start_shifted = vec![(0.0, 0.0); 2 * m];
        let mut u0 = origin;
        let ends: Vec<f64> = if dir > 0.0 {
            breaks
                .iter()
                .copied()
                .filter(|b| *b > origin + 1e-12)
                .collect()
        } else {
            breaks
                .iter()
                .rev()
                .copied()
                .filter(|b| *b < origin - 1e-12)
                .collect()
        };
        for u1 in ends {
            let n = (((u1 - u0).abs() * steps_per_unit as f64).ceil() as usize).max(2) & !1;
            let us: Vec<f64> = (0..=n)
                .map(|k| u0 + (u1 - u0) * k as f64 / n as f64)
                .collect();
            let (lo, hi) = (u0.min(u1), u0.max(u1));
            let eps = 1e-5;
            let main = sample(alpha, &us, lo, hi);
            let shifted: Vec<Vec<(f64, f64, f64, f64)>> = (0..2 * m)
                .map(|q| {
                    let mut a = alpha.to_vec();
                    a[q / 2] += if q % 2 == 0 { eps } else { -eps };
                    sample(&a, &us, lo, hi)
                })
                .collect();
            // Simpson weights on the uniform piece grid
            let h = (u1 - u0).abs() / n as f64;
            for k in 0..=n {
                let wk = h / 3.0
                    * if k == 0 || k == n {
                        1.0
                    } else if k % 2 == 1 {
                        4.0
                    } else {
                        2.0
                    };
                let (u, x, y, th) = main[k];
                let (x, y) = (x + start.0, y + start.1);
                let l = stretch(
                    (0..m)
                        .map(|i| alpha[i] * basis.mode(i, inside(u, lo, hi)))
                        .sum(),
                );
                let mut jac = DMatrix::<f64>::zeros(2, 3 + m);
                jac[(0, 0)] = 1.0;
                jac[(0, 2)] = -y;
                jac[(1, 1)] = 1.0;
                jac[(1, 2)] = x;
                for i in 0..m {
                    let (p, q) = (&shifted[2 * i][k], &shifted[2 * i + 1][k]);
                    let (sp, sq) = (start_shifted[2 * i], start_shifted[2 * i + 1]);
                    jac[(0, 3 + i)] = ((p.1 + sp.0) - (q.1 + sq.0)) / (2.0 * eps);
                    jac[(1, 3 + i)] = ((p.2 + sp.1) - (q.2 + sq.1)) / (2.0 * eps);
                }
                let (s, co) = th.sin_cos();
                let rot = Matrix2::new(co, -s, s, co);
                let d = rot * Matrix2::new(1.0, 0.0, 0.0, r) * rot.transpose() * c;
                full += jac.transpose() * d * &jac * (wk * l * len);
            }
            let last = main[n];
            start = (start.0 + last.1, start.1 + last.2);
            for q in 0..2 * m {
                let e = shifted[q][n];
                start_shifted[q] = (start_shifted[q].0 + e.1, start_shifted[q].1 + e.2);
            }
            u0 = u1;
        }
    }
    let w_xi = full.view((0, 0), (3, 3)).into_owned();
    let w_a = full.view((0, 3), (3, m)).into_owned();
    let a = w_xi.lu().solve(&w_a).expect("invertible");
    Matrix3xX::from_fn(m, |r, c| a[(r, c)])
}

#[test]
fn spectral_quadrature_agrees_with_fine_rk4_and_simpson() {
    let cases: Vec<(&str, Elongation, [f64; 2])> = vec![
        ("serpenoid", Elongation::None, [1.0, 0.5]),
        ("serpenoid", Elongation::None, [-9.0, 6.5]),
        ("serpenoid", Elongation::Quadratic { b: 0.05 }, [4.0, -3.0]),
        ("piecewise", Elongation::None, [1.0, 0.5]),
        ("piecewise", Elongation::Quadratic { b: 0.08 }, [-4.0, 2.5]),
        ("piecewise", Elongation::Absolute { b: 0.3 }, [3.0, -4.5]),
        ("purcell", Elongation::None, [0.5, -0.3]),
    ];
    for (name, e, alpha) in cases {
        let s = preset_with(name, |s| {
            s.elongation = e.clone();
            s.base_frame = BaseFrame::Center;
        });
        let fast = s.connection(&alpha).expect("A");
        let slow = rk4_connection(&s, &alpha, 4000);
        let d = max_abs_diff(&fast, &slow);
        assert!(
            d < 1e-9,
            "{name} {e} {alpha:?}: differ by {d}\n{fast}{slow}"
        );
        // the reference program's values at these points (docs/references.md) against the
        // independent discretisation itself, not only against geoswim
        let at_reference_point = e == Elongation::None && alpha == [1.0, 0.5];
        let reference = match name {
            "serpenoid" if at_reference_point => Some([
                [-0.00249549, 0.00056516],
                [0.0251299, 0.0000177],
                [-0.0000415, 0.1110305],
            ]),
            "piecewise" if at_reference_point => Some([
                [0.00293754, 0.00098361],
                [0.0204257, 0.0205517],
                [-0.0925106, 0.0942875],
            ]),
            _ => None,
        };
        if let Some(r) = reference {
            assert_close(&slow, &r, 6e-8, &format!("RK4 {name} A(1, 0.5)"));
        }
    }
}

#[test]
fn quadrature_converges_to_1e10_relative() {
    // Refining every panel 4× changes A and M by less than 1e-10 relative to
    // their size, over the presets' whole default windows, for every
    // elongation kind (absolute: the pieces split where κ changes sign).
    let mut rng = Rng(29);
    let kinds = [
        Elongation::None,
        Elongation::Quadratic { b: 0.101 },
        Elongation::Absolute {
            b: 1.0 / std::f64::consts::PI,
        },
    ];
    for name in ["serpenoid", "piecewise", "purcell"] {
        for e in kinds.iter().filter(|e| name != "purcell" || e.is_none()) {
            let s = preset_with(name, |s| s.elongation = e.clone());
            let fine = s
                .modified(|sp| sp.quadrature = QuadratureSettings::default().refined(4))
                .expect("system");
            let (lo, hi) = s.default_range()[0];
            for _ in 0..25 {
                let alpha = [rng.uniform(lo, hi), rng.uniform(lo, hi)];
                let (p, q) = (
                    s.evaluate(&alpha).expect("A"),
                    fine.evaluate(&alpha).expect("A"),
                );
                let scale_a = q.connection.abs().max();
                let scale_m = q.metric.abs().max();
                let da = max_abs_diff(&p.connection, &q.connection) / scale_a;
                let dm = (p.metric - q.metric).abs().max() / scale_m;
                assert!(
                    da < 1e-10 && dm < 1e-10,
                    "{name} {e} {alpha:?}: dA {da:e}, dM {dm:e}"
                );
            }
        }
    }
}

#[test]
fn position_gradient_matches_finite_differences() {
    let mut rng = Rng(31);
    for (name, e) in [
        ("serpenoid", Elongation::Quadratic { b: 0.04 }),
        ("piecewise", Elongation::Absolute { b: 0.2 }),
        ("purcell", Elongation::None),
    ] {
        let s = preset_with(name, |s| s.elongation = e.clone());
        for _ in 0..5 {
            let alpha = vec![rng.uniform(0.5, 4.0), rng.uniform(-4.0, -0.5)];
            let kin = s.kinematics(&alpha).expect("kin");
            for i in 0..2 {
                let h = 1e-6;
                let mut ap = alpha.clone();
                ap[i] += h;
                let mut am = alpha.clone();
                am[i] -= h;
                let (kp, km) = (
                    s.kinematics(&ap).expect("kin"),
                    s.kinematics(&am).expect("kin"),
                );
                for j in 0..kin.theta.len() {
                    for c in 0..2 {
                        let fd = (kp.position[2 * j + c] - km.position[2 * j + c]) / (2.0 * h);
                        let an = kin.position_gradient[2 * (j * 2 + i) + c];
                        assert!(
                            (fd - an).abs() < 1e-7,
                            "{name} node {j} dP/dα{i}: {an} vs {fd}"
                        );
                    }
                }
            }
        }
    }
}

#[test]
fn metric_is_the_dissipated_power_of_the_constrained_motion() {
    // α̇ᵀ M α̇ equals ∫ vᵀ D v λ L du with the body moving at ξ = −A α̇,
    // computed from the sampled backbone directly.
    let s = preset_with("serpenoid", |s| {
        s.elongation = Elongation::Quadratic { b: 0.03 }
    });
    let alpha = [3.0, -2.0];
    let rate = [0.7, -1.3];
    let p = s.evaluate_in(&alpha, BaseFrame::Center).expect("eval");
    let kin = s.kinematics(&alpha).expect("kin");
    let xi = -(&p.connection * nalgebra::DVector::from_column_slice(&rate));
    let mut power = 0.0;
    for j in 0..kin.theta.len() {
        let (x, y) = (kin.position[2 * j], kin.position[2 * j + 1]);
        let mut v = Vector2::new(xi[0] - xi[2] * y, xi[1] + xi[2] * x);
        for i in 0..2 {
            v += Vector2::new(
                kin.position_gradient[2 * (2 * j + i)],
                kin.position_gradient[2 * (2 * j + i) + 1],
            ) * rate[i];
        }
        let (sn, cs) = kin.theta[j].sin_cos();
        let local = Vector2::new(cs * v.x + sn * v.y, -sn * v.x + cs * v.y);
        power +=
            kin.table.rule.w[j] * kin.stretch[j] * (local.x * local.x + 2.0 * local.y * local.y);
    }
    let r = nalgebra::DVector::from_column_slice(&rate);
    let from_metric = (r.transpose() * &p.metric * &r)[(0, 0)];
    assert!(
        (power - from_metric).abs() < 1e-14 * power.abs().max(1.0),
        "{power} vs {from_metric}"
    );
}
