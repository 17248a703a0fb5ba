//! Unit tests of the planar empirical connection (`empirical.rs`).

use super::*;

/// A known linear-in-α connection, sampled with α̇ in all directions.
fn synthetic(n: usize) -> (Samples, impl Fn([f64; 2]) -> [[f64; 2]; 3]) {
    let a_of = |a: [f64; 2]| -> [[f64; 2]; 3] {
        [
            [0.3 + 0.1 * a[0], -0.2 * a[1]],
            [0.05 * a[0] * a[1], 1.0 - 0.3 * a[0]],
            [0.7, 0.2 * a[0] + 0.1 * a[1]],
        ]
    };
    let mut s = Samples::default();
    let mut x: u64 = 12345;
    let mut rnd = || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    for _ in 0..n {
        let a = [4.0 * rnd() - 2.0, 4.0 * rnd() - 2.0];
        let ang = std::f64::consts::TAU * rnd();
        let d = [ang.cos() * 3.0, ang.sin() * 3.0];
        let am = a_of(a);
        let xi = [0, 1, 2].map(|r| -(am[r][0] * d[0] + am[r][1] * d[1]));
        s.push(a, d, xi);
    }
    (s, a_of)
}

#[test]
fn recovers_a_smooth_connection_and_its_derivatives() {
    let (s, a_of) = synthetic(20_000);
    let fit = fit_empirical(
        &s,
        &EmpiricalSettings {
            grid: 9,
            ..Default::default()
        },
    )
    .expect("fit");
    assert!(fit.n_supported() >= 70, "{}", fit.n_supported());
    for (q, node) in fit.nodes.iter().enumerate() {
        if node.support != Support::Supported {
            continue;
        }
        let c = [fit.alpha1[q / 9], fit.alpha2[q % 9]];
        let exact = a_of(c);
        for r in 0..3 {
            for k in 0..2 {
                // The model is exact up to the α₁α₂ term, which is quadratic in δ.
                assert!(
                    (node.a[r][k] - exact[r][k]).abs() < 5e-3,
                    "node {q} A[{r}][{k}] {} vs {}",
                    node.a[r][k],
                    exact[r][k]
                );
            }
        }
        // ∂A_x1/∂α₁ = 0.1, ∂A_θ2/∂α₁ = 0.2, ∂A_θ2/∂α₂ = 0.1 (rows x and θ are exactly linear)
        assert!(
            (node.gradient[0][0][0] - 0.1).abs() < 1e-6,
            "{:?}",
            node.gradient
        );
        assert!(
            (node.gradient[2][1][0] - 0.2).abs() < 1e-6
                && (node.gradient[2][1][1] - 0.1).abs() < 1e-6
        );
        assert!(node.rcond >= 0.7 && node.k >= 6);
    }
}

#[test]
fn square_window_agrees_on_exact_data() {
    let (s, a_of) = synthetic(20_000);
    let fit = fit_empirical(
        &s,
        &EmpiricalSettings {
            grid: 9,
            neighbourhood: Neighbourhood::SquareWindow { factor: 0.9 },
            ..Default::default()
        },
    )
    .expect("fit");
    let node = fit.node(4, 4);
    let exact = a_of([0.0, 0.0]);
    assert_eq!(node.support, Support::Supported);
    for r in 0..3 {
        for k in 0..2 {
            assert!((node.a[r][k] - exact[r][k]).abs() < 1e-3);
        }
    }
}

#[test]
fn parallel_shape_velocities_are_unsupported_not_invented() {
    // Every sample moves along α₁ only: G is singular, rcond = 0.
    let mut s = Samples::default();
    for i in 0..500 {
        let a = [(i % 50) as f64 * 0.1 - 2.5, (i / 50) as f64 * 0.1];
        s.push(a, [1.0, 0.0], [0.1, 0.0, 0.2]);
    }
    let fit = fit_empirical(
        &s,
        &EmpiricalSettings {
            grid: 5,
            ..Default::default()
        },
    )
    .expect("fit");
    assert_eq!(fit.n_supported(), 0);
    assert!(
        fit.nodes
            .iter()
            .all(|n| n.a[0][0].is_nan() && n.support == Support::LowRcond)
    );
}

#[test]
fn bad_settings_and_samples_are_errors() {
    let (s, _) = synthetic(100);
    assert!(
        fit_empirical(
            &s,
            &EmpiricalSettings {
                rcond: 0.0,
                ..Default::default()
            }
        )
        .is_err()
    );
    assert!(
        fit_empirical(
            &s,
            &EmpiricalSettings {
                k_min: 3,
                ..Default::default()
            }
        )
        .is_err()
    );
    let mut bad = s.clone();
    bad.xi[7][1] = f64::NAN;
    let e = fit_empirical(&bad, &EmpiricalSettings::default())
        .expect_err("nan")
        .to_string();
    assert!(e.contains("sample 7"), "{e}");
}

#[test]
fn smooth_fit_recovers_a_polynomial_connection_exactly() {
    // Cubic splines hold A's bilinear entries exactly: the fit is exact up to the tiny ridge.
    let (s, a_of) = synthetic(20_000);
    let (fit, model) = fit_empirical_smooth(
        &s,
        &EmpiricalSettings {
            grid: 9,
            ..Default::default()
        },
        &SmoothSettings::default(),
    )
    .expect("fit");
    assert!(fit.n_supported() >= 70, "{}", fit.n_supported());
    for (q, node) in fit.nodes.iter().enumerate() {
        if node.support != Support::Supported {
            continue;
        }
        let exact = a_of([fit.alpha1[q / 9], fit.alpha2[q % 9]]);
        for r in 0..3 {
            for k in 0..2 {
                assert!(
                    (node.a[r][k] - exact[r][k]).abs() < 1e-6,
                    "node {q} A[{r}][{k}] {} vs {}",
                    node.a[r][k],
                    exact[r][k]
                );
            }
        }
        assert!(
            (node.gradient[2][1][0] - 0.2).abs() < 1e-5,
            "{:?}",
            node.gradient
        );
    }
    // The prediction is −A α̇ at any supported shape.
    let (xi, sd) = model.predict([0.5, -0.3], [1.0, 2.0]);
    let a = a_of([0.5, -0.3]);
    for r in 0..3 {
        assert!((xi[r] + a[r][0] + 2.0 * a[r][1]).abs() < 1e-6);
        assert!(sd[r] < 1e-6);
    }
}

#[test]
fn samples_record_runs() {
    let mut s = Samples::default();
    s.push([0.0; 2], [1.0, 0.0], [0.0; 3]);
    s.push([0.1, 0.0], [1.0, 0.0], [0.0; 3]);
    s.break_run();
    s.push([0.2, 0.0], [1.0, 0.0], [0.0; 3]);
    assert_eq!(s.segment, vec![0, 0, 1]);
    assert!(s.consecutive(0) && !s.consecutive(1) && !s.consecutive(2));
}

#[test]
fn serially_correlated_residuals_inflate_the_variance() {
    // Residuals constant over runs of 10 (perfectly correlated): f = 10; alternating: f = 1.
    let mut s = Samples::default();
    for i in 0..100 {
        if i % 10 == 0 {
            s.break_run();
        }
        s.push([i as f64, 0.0], [1.0, 0.0], [0.0; 3]);
    }
    let order: Vec<usize> = (0..100).collect();
    let e: Vec<[f64; 3]> = (0..100)
        .map(|i| {
            let c = if (i / 10) % 2 == 0 { 1.0 } else { -1.0 };
            let alt = if i % 2 == 0 { 1.0 } else { -1.0 };
            [c, alt, 0.0]
        })
        .collect();
    let f = knn_nd::hac_inflation(&SamplesNd::from_planar(&s), &order, &e);
    assert!((f[0] - 10.0).abs() < 1e-12, "{f:?}");
    assert_eq!(f[1], 1.0);
    assert_eq!(f[2], 1.0);
}

#[test]
fn rcond_matches_its_definition() {
    // G = [[2, 1], [1, 3]]: ‖G‖₁ = 4, G⁻¹ = [[3, −1], [−1, 2]]/5, ‖G⁻¹‖₁ = 4/5.
    assert!((rcond_2x2([2.0, 1.0, 3.0]) - 1.0 / (4.0 * 0.8)).abs() < 1e-15);
    assert!((rcond_2x2([1.0, 0.0, 1.0]) - 1.0).abs() < 1e-15);
}

/// Two crossing lanes give α̇ in both directions (rcond 1) but no spread of α
/// across either lane: the cross derivatives are not identifiable.
#[test]
fn crossing_lanes_do_not_identify_cross_derivatives() {
    let mut s = Samples::default();
    for k in -3..=3 {
        let x = k as f64 * 0.05;
        s.push([x, 0.0], [1.0, 0.0], [0.3, 0.1, 0.2]);
        s.push([0.0, x + 0.01], [0.0, 1.0], [0.3, 0.1, 0.2]);
    }
    let idx: Vec<usize> = (0..s.len()).collect();
    let f = knn_nd::fit_node(
        &SamplesNd::from_planar(&s),
        &idx,
        &[0.0, 0.0],
        0.2,
        1.0,
        1e6,
        KnnErrors::PassJackknife,
    );
    assert_eq!(f.support, Support::Singular, "{f:?}");
}

/// Straight passes through [−2, 2]² in random directions, each with its own constant error
/// (fully correlated within the pass, independent between passes) on top of white noise; A is the
/// linear-in-α connection of [`synthetic`] in rows x and θ, so the local model is exact there.
fn passes_with_offsets(seed: u64) -> Samples {
    let mut x = seed;
    let mut rnd = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut gauss = move || {
        let (u, v) = (rnd().max(1e-300), rnd());
        let g = (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos();
        (g, rnd())
    };
    let a_of = |a: [f64; 2]| -> [[f64; 2]; 3] {
        [
            [0.3 + 0.1 * a[0], -0.2 * a[1]],
            [0.05 * a[0] * a[1], 1.0 - 0.3 * a[0]],
            [0.7, 0.2 * a[0] + 0.1 * a[1]],
        ]
    };
    let mut s = Samples::default();
    for _ in 0..80 {
        s.break_run();
        let (g0, u0) = gauss();
        let (g1, u1) = gauss();
        let (g2, u2) = gauss();
        let offset = [0.05 * g0, 0.05 * g1, 0.05 * g2];
        let ang = std::f64::consts::TAU * u0;
        let d = [ang.cos(), ang.sin()];
        // A chord through a random point of the box, 4 units long at 1 unit/s, 60 frames/s.
        let mid = [4.0 * u1 - 2.0, 4.0 * u2 - 2.0];
        for f in 0..240 {
            let t = (f as f64 - 120.0) / 60.0;
            let a = [mid[0] + d[0] * t, mid[1] + d[1] * t];
            let am = a_of(a);
            let (w, _) = gauss();
            let xi = [0, 1, 2].map(|r| -(am[r][0] * d[0] + am[r][1] * d[1]) + offset[r] + 0.01 * w);
            s.push(a, d, xi);
        }
    }
    s
}

#[test]
fn the_pass_jackknife_covers_errors_that_are_correlated_over_whole_passes() {
    // Rows x and θ (exact local model): the fraction of entries within ±2 se of the truth over
    // four data sets. The residual-based inflation cannot see an error that is constant over a
    // pass (the regression absorbs part of it and the rest looks like signal); the jackknife can.
    let truth = |a: [f64; 2]| {
        [
            [0.3 + 0.1 * a[0], -0.2 * a[1]],
            [0.7, 0.2 * a[0] + 0.1 * a[1]],
        ]
    };
    let mut inside = [0usize; 2];
    let mut total = [0usize; 2];
    let mut jackknifed = 0;
    for seed in [11, 12, 13, 14] {
        let s = passes_with_offsets(seed);
        for (e, errors) in [KnnErrors::PassJackknife, KnnErrors::Inflated]
            .into_iter()
            .enumerate()
        {
            let settings = EmpiricalSettings {
                grid: 5,
                range: Some([(-1.5, 1.5); 2]),
                errors,
                ..Default::default()
            };
            let nd = SamplesNd::from_planar(&s);
            let fit = fit_empirical_nd(&nd, &settings, Some(&[(-1.5, 1.5); 2])).expect("fit");
            for (q, n) in fit.nodes.iter().enumerate() {
                // the jackknife where it is defined (more passes than unknowns), the inflated
                // least-squares errors at all their supported nodes
                if n.support != Support::Supported || !(e == 1 || n.jackknifed) {
                    continue;
                }
                let p = fit.point(q);
                let t = truth([p[0], p[1]]);
                for (row, r) in [(0, 0), (2, 1)] {
                    for c in 0..2 {
                        total[e] += 1;
                        let err = (n.a[row * 2 + c] - t[r][c]).abs();
                        inside[e] += usize::from(err <= 2.0 * n.stderr[row * 2 + c]);
                    }
                }
                jackknifed += usize::from(e == 0);
            }
        }
    }
    let cov = [0, 1].map(|e| inside[e] as f64 / total[e].max(1) as f64);
    eprintln!("coverage (jackknife, inflated) {cov:?} of {total:?} entries");
    assert!(jackknifed >= 50, "{jackknifed} supported nodes");
    assert!(
        cov[0] >= 0.9,
        "jackknife coverage {cov:?} ({total:?} entries)"
    );
    assert!(
        cov[1] < 0.8,
        "inflated coverage {cov:?}: the test no longer discriminates"
    );
}

/// Lawnmower-like passes over [−2, 2]² at 120 Hz through a linear connection (the local model is
/// exact), the pose integrated exactly on SE(2); AR(1) noise (φ = 0.9) on the recorded shape and
/// pose, the velocities their central differences over ±6 frames — noise correlated along each pass, in both
/// the regressor and the response, as in an extracted log.
fn passes_with_ar1_noise(seed: u64) -> (Samples, impl Fn([f64; 2]) -> [[f64; 2]; 3]) {
    let a_of = |a: [f64; 2]| -> [[f64; 2]; 3] {
        [
            [0.3 + 0.1 * a[0], -0.2 + 0.05 * a[1]],
            [0.1 - 0.05 * a[1], 0.5 + 0.1 * a[0]],
            [0.4 + 0.1 * a[1], 0.2 * a[0] - 0.1],
        ]
    };
    let mut x = seed;
    let mut rnd = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5
    };
    let dt = 1.0 / 120.0;
    let mut s = Samples::default();
    let mut t = 0.0;
    for pass in 0..80 {
        s.break_run();
        // straight passes in alternating directions, each at its own offset and slope
        let dir = if pass % 2 == 0 { 1.0 } else { -1.0 };
        let horizontal = pass % 4 < 2;
        let offset = 3.6 * (rnd() + 0.5) - 1.8;
        let slope = 0.6 * rnd();
        let n = 400;
        let path: Vec<[f64; 2]> = (0..n)
            .map(|k| {
                let u = dir * (-2.0 + 4.0 * k as f64 / (n - 1) as f64);
                let v = (offset + slope * u).clamp(-2.0, 2.0);
                if horizontal { [u, v] } else { [v, u] }
            })
            .collect();
        let mut g = [4.0 * rnd(), 4.0 * rnd(), rnd()];
        let mut poses = vec![g];
        for k in 0..n - 1 {
            let (p, q) = (path[k], path[k + 1]);
            let am = a_of([0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]);
            let d = [q[0] - p[0], q[1] - p[1]];
            let z = [0, 1, 2].map(|r| -(am[r][0] * d[0] + am[r][1] * d[1]));
            let step = geoswim_core::se2::exp(&nalgebra::Vector3::new(z[0], z[1], z[2]));
            let (sn, cs) = g[2].sin_cos();
            g = [
                g[0] + cs * step.translation.x - sn * step.translation.y,
                g[1] + sn * step.translation.x + cs * step.translation.y,
                g[2] + z[2],
            ];
            poses.push(g);
        }
        let mut ar = [0.0; 5];
        let noisy: Vec<([f64; 2], [f64; 3])> = (0..n)
            .map(|k| {
                for v in &mut ar {
                    *v = 0.9 * *v + 4e-3 * rnd();
                }
                let p = poses[k];
                (
                    [path[k][0] + ar[0], path[k][1] + ar[1]],
                    [p[0] + ar[2], p[1] + ar[3], p[2] + ar[4]],
                )
            })
            .collect();
        // differences over ±6 frames (a smoothing differentiator's span): the velocity noise is
        // correlated over 12 frames
        let h = 6;
        let dt = h as f64 * dt;
        for k in h..n - h {
            let (a0, a1) = (noisy[k - h].0, noisy[k + h].0);
            let (p0, p1) = (noisy[k - h].1, noisy[k + h].1);
            let th = noisy[k].1[2];
            let (sn, cs) = th.sin_cos();
            let (vx, vy) = ((p1[0] - p0[0]) / (2.0 * dt), (p1[1] - p0[1]) / (2.0 * dt));
            let xi = [
                cs * vx + sn * vy,
                -sn * vx + cs * vy,
                (p1[2] - p0[2]) / (2.0 * dt),
            ];
            let ad = [(a1[0] - a0[0]) / (2.0 * dt), (a1[1] - a0[1]) / (2.0 * dt)];
            s.push_with_pose(noisy[k].0, ad, xi, noisy[k].1, t);
            t += 1.0 / 120.0;
        }
        t += 1.0;
    }
    (s, a_of)
}

/// Per component, the fraction of supported entries with |Â − A| ≤ 2 se.
fn coverage(fit: &EmpiricalConnection, truth: &impl Fn([f64; 2]) -> [[f64; 2]; 3]) -> [f64; 3] {
    let mut inside = [0.0; 3];
    let mut n = 0.0;
    for (i, &a1) in fit.alpha1.iter().enumerate() {
        for (j, &a2) in fit.alpha2.iter().enumerate() {
            let node = fit.node(i, j);
            if node.support != Support::Supported {
                continue;
            }
            n += 2.0;
            let t = truth([a1, a2]);
            for r in 0..3 {
                for c in 0..2 {
                    let e = (node.a[r][c] - t[r][c]).abs();
                    inside[r] += f64::from(u8::from(e <= 2.0 * node.stderr[r][c]));
                }
            }
        }
    }
    inside.map(|v| v / n)
}

#[test]
fn the_position_domain_sandwich_covers_serially_correlated_errors() {
    // The default kNN (position-domain windows, sandwich errors with the pooled residual
    // autocorrelation) covers the truth at ≥ 0.9 per component over three seeds; the former
    // per-frame rule (least squares × √f) under-covers on the same data.
    let (mut new, mut old) = ([0.0; 3], [0.0; 3]);
    for seed in [11u64, 12, 13] {
        let (s, truth) = passes_with_ar1_noise(seed);
        let grid = EmpiricalSettings {
            grid: 6,
            ..Default::default()
        };
        let former = EmpiricalSettings {
            errors: KnnErrors::Inflated,
            domain: Domain::Velocity,
            ..grid
        };
        let a = fit_empirical(&s, &grid).expect("position fit");
        let b = fit_empirical(&s, &former).expect("velocity fit");
        assert!(a.n_supported() >= 10, "{}", a.n_supported());
        let (ca, cb) = (coverage(&a, &truth), coverage(&b, &truth));
        eprintln!("seed {seed}: position {ca:.3?}, former {cb:.3?}");
        for r in 0..3 {
            new[r] += ca[r] / 3.0;
            old[r] += cb[r] / 3.0;
        }
    }
    for r in 0..3 {
        assert!(new[r] >= 0.9, "component {r}: {new:?}");
    }
    assert!(old.iter().sum::<f64>() / 3.0 < 0.85, "{old:?}");
}
