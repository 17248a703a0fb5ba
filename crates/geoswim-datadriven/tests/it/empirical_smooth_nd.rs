//! The smooth empirical connection in m shape variables (issue 18) against the independent
//! lumped-link chain (`geoswim-core/tests/it/lumped_chain.rs`, shared by `#[path]`): recordings
//! of m = 2 and m = 3 chains on Lissajous paths, with noise on the shape, the body velocity and
//! the pose; the truth is the lumped model's A. For m = 2 the m-D fit is the planar fit.

#[path = "../../../geoswim-core/tests/it/lumped_chain.rs"]
#[allow(dead_code)]
mod lumped_chain;

use geoswim_datadriven::empirical::{
    EmpiricalSettings, Samples, SamplesNd, SmoothSettings, Support, fit_smooth, fit_smooth_nd,
};

/// Drag ratio of the chain.
const R: f64 = 2.0;

fn rng(seed: u64) -> impl FnMut() -> f64 {
    let mut x = seed.wrapping_mul(0x9E37_79B9_7F4A_7C15) | 1;
    let mut spare: Option<f64> = None;
    move || {
        if let Some(s) = spare.take() {
            return s;
        }
        let mut u = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            ((x >> 11) as f64 + 0.5) / (1u64 << 53) as f64
        };
        let (a, b) = (u(), u());
        let r = (-2.0 * a.ln()).sqrt();
        let t = std::f64::consts::TAU * b;
        spare = Some(r * t.sin());
        r * t.cos()
    }
}

/// Lumped-chain A (3 × m) at α.
fn truth(alpha: &[f64]) -> Vec<f64> {
    let (a, _) = lumped_chain::lumped_chain_a_and_m(alpha, R);
    let m = alpha.len();
    (0..3)
        .flat_map(|r| (0..m).map(move |j| (r, j)))
        .map(|(r, j)| a[(r, j)])
        .collect()
}

/// A recording of the m-joint chain: `runs` runs of `seconds` at `rate` Hz on the Lissajous
/// path α_j = amp sin(2π f_j t + φ_j) (frequencies `freq`), body velocity −A α̇ integrated to
/// the pose (midpoint exp-map, 8 substeps per frame); measured with white noise of sd
/// `noise` (shape, rad), 10 × `noise` (ξ, relative to its RMS scale) and `noise`/10 (pose,
/// body lengths and rad).
fn record(m: usize, freq: &[f64], runs: usize, seconds: f64, noise: f64, seed: u64) -> SamplesNd {
    let rate = 60.0;
    let amp = 0.9;
    let mut g = rng(seed);
    let mut s = SamplesNd::new(m);
    let path = |t: f64, phase: &[f64]| -> (Vec<f64>, Vec<f64>) {
        let w = std::f64::consts::TAU;
        let a = (0..m)
            .map(|j| amp * (w * freq[j] * t + phase[j]).sin())
            .collect();
        let d = (0..m)
            .map(|j| amp * w * freq[j] * (w * freq[j] * t + phase[j]).cos())
            .collect();
        (a, d)
    };
    let xi_at = |t: f64, phase: &[f64]| -> [f64; 3] {
        let (a, d) = path(t, phase);
        let am = truth(&a);
        [0, 1, 2].map(|r| -(0..m).map(|j| am[r * m + j] * d[j]).sum::<f64>())
    };
    for run in 0..runs {
        s.break_run();
        let phase: Vec<f64> = (0..m).map(|j| 0.7 * (run * m + j) as f64).collect();
        let frames = (seconds * rate) as usize;
        let mut pose = [0.0f64; 3];
        let sub = 8;
        let h = 1.0 / (rate * sub as f64);
        for k in 0..frames {
            let t = k as f64 / rate;
            if k > 0 {
                for q in 0..sub {
                    let tm = t - 1.0 / rate + (q as f64 + 0.5) * h;
                    let z = xi_at(tm, &phase).map(|v| v * h);
                    let step = geoswim_core::se2::exp(&nalgebra::Vector3::new(z[0], z[1], z[2]));
                    let (sn, cs) = pose[2].sin_cos();
                    pose[0] += cs * step.translation.x - sn * step.translation.y;
                    pose[1] += sn * step.translation.x + cs * step.translation.y;
                    pose[2] += z[2];
                }
            }
            let (a, d) = path(t, &phase);
            let xi = xi_at(t, &phase);
            let a_meas: Vec<f64> = a.iter().map(|v| v + noise * g()).collect();
            let xi_meas = xi.map(|v| v + 10.0 * noise * g());
            let p_meas = pose.map(|v| v + 0.1 * noise * g());
            s.push_with_pose(&a_meas, &d, xi_meas, p_meas, t);
        }
    }
    s
}

fn to_planar(s: &SamplesNd) -> Samples {
    let mut out = Samples::default();
    for p in 0..s.len() {
        if p > 0 && s.segment[p] != s.segment[p - 1] {
            out.break_run();
        }
        let a = s.alpha_of(p);
        let d = s.alpha_dot_of(p);
        out.push_with_pose([a[0], a[1]], [d[0], d[1]], s.xi[p], s.pose[p], s.time[p]);
    }
    out
}

#[test]
fn for_two_shape_variables_the_m_d_fit_is_the_planar_fit() {
    let nd = record(2, &[0.23, 0.37], 3, 40.0, 0.003, 5);
    let planar = to_planar(&nd);
    for domain in ["position", "velocity"] {
        let settings = SmoothSettings {
            segments: 8,
            domain: if domain == "position" {
                geoswim_datadriven::empirical::Domain::Position
            } else {
                geoswim_datadriven::empirical::Domain::Velocity
            },
            ..Default::default()
        };
        let a = fit_smooth(&planar, &settings).expect("planar");
        let b = fit_smooth_nd(&nd, &settings, None).expect("m-D");
        assert_eq!(a.domain, b.domain, "{domain}");
        assert_eq!(a.lambda, b.lambda, "{domain}");
        let parts = a.to_parts();
        let mut worst = 0.0_f64;
        let mut size = 0.0_f64;
        for i in 0..3 {
            for (x, y) in parts.coef[i].iter().zip(b.coefficients(i)) {
                worst = worst.max((x - y).abs());
                size = size.max(x.abs());
            }
            let cov = b.covariance(i);
            let p = cov.nrows();
            for (k, x) in parts.cov[i].iter().enumerate() {
                worst = worst.max((x - cov[(k / p, k % p)]).abs());
            }
        }
        assert!(size > 0.1 && worst < 1e-9 * size, "{domain}: {worst} of {size}");
        for (x, y) in a.residual_rms.iter().zip(&b.residual_rms) {
            assert!((x - y).abs() < 1e-12, "{domain}");
        }
        let cells: Vec<f64> = a.cell_data.iter().flatten().copied().collect();
        assert_eq!(cells.len(), b.cell_data.len());
        for (x, y) in cells.iter().zip(&b.cell_data) {
            assert!((x - y).abs() <= 1e-12 * x.abs().max(1.0), "{domain}");
        }
        // A, its standard errors and the CCF at a shape: the planar evaluation and the m-D one
        let (va, vb) = (a.eval([0.2, -0.3]), b.eval(&[0.2, -0.3]));
        // DA = −(∂A₂/∂α₁ − ∂A₁/∂α₂) + [A₁, A₂] from the planar value
        let col = |c: usize| [va.a[0][c], va.a[1][c], va.a[2][c]];
        let (a1, a2) = (col(0), col(1));
        let br = [a1[1] * a2[2] - a2[1] * a1[2], a2[0] * a1[2] - a1[0] * a2[2], 0.0];
        let da: Vec<f64> = (0..3)
            .map(|r| -(va.gradient[r][1][0] - va.gradient[r][0][1]) + br[r])
            .collect();
        for r in 0..3 {
            for j in 0..2 {
                assert!((va.a[r][j] - vb.a[r * 2 + j]).abs() < 1e-9);
                assert!((va.stderr[r][j] - vb.stderr[r * 2 + j]).abs() < 1e-9);
            }
            assert!((da[r] - vb.ccf[0][r]).abs() < 1e-9, "{domain} {da:?} {:?}", vb.ccf);
            assert!((va.curl_stderr[r] - vb.ccf_stderr[0][r]).abs() <= va.curl_stderr[r] + 1e-9);
        }
    }
}

/// The fraction of supported entries of A whose truth lies within ±2 se, the median error
/// relative to the row's largest |A| on the supported nodes, and the supported node count.
fn score(fit: &geoswim_datadriven::empirical::EmpiricalConnectionNd) -> (f64, f64, usize) {
    let m = fit.m;
    let mut row_max = [0.0_f64; 3];
    let nodes: Vec<usize> = (0..fit.nodes.len())
        .filter(|&q| fit.nodes[q].support == Support::Supported)
        .collect();
    let truths: Vec<Vec<f64>> = nodes.iter().map(|&q| truth(&fit.point(q))).collect();
    for t in &truths {
        for r in 0..3 {
            for j in 0..m {
                row_max[r] = row_max[r].max(t[r * m + j].abs());
            }
        }
    }
    let (mut inside, mut n) = (0usize, 0usize);
    let mut rel = Vec::new();
    for (&q, t) in nodes.iter().zip(&truths) {
        let node = &fit.nodes[q];
        for r in 0..3 {
            for j in 0..m {
                let e = (node.a[r * m + j] - t[r * m + j]).abs();
                inside += usize::from(e <= 2.0 * node.stderr[r * m + j]);
                n += 1;
                rel.push(e / row_max[r]);
            }
        }
    }
    rel.sort_by(f64::total_cmp);
    (
        inside as f64 / n.max(1) as f64,
        rel.get(rel.len() / 2).copied().unwrap_or(f64::NAN),
        nodes.len(),
    )
}

#[test]
fn in_three_shape_variables_the_fit_covers_the_lumped_chains_connection() {
    // Frequencies without a resonance (0.23, 0.37, 0.51 has 0.23 + 0.51 = 2 · 0.37: that path
    // lies on a surface and moves in two directions only)
    let s = record(3, &[0.13, 0.19, 0.27], 4, 60.0, 0.003, 11);
    let smooth = SmoothSettings {
        segments: geoswim_datadriven::empirical::default_segments(3),
        ..Default::default()
    };
    assert_eq!(smooth.segments, 5);
    let fit = fit_smooth_nd(&s, &smooth, None).expect("fit");
    let grid = fit
        .to_grid(
            &s,
            &EmpiricalSettings {
                grid: 7,
                ..Default::default()
            },
            None,
        )
        .expect("grid");
    let (coverage, median, supported) = score(&grid);
    eprintln!(
        "m = 3 smooth: {supported} of 343 nodes supported, coverage {coverage:.3}, median error \
         {median:.4} of the row max, λ {:?}",
        fit.lambda
    );
    // measured: 330 of 343, coverage 0.974, median error 0.46 % of the row max
    assert!(supported >= 250, "{supported}");
    assert!(coverage >= 0.9, "{coverage}");
    assert!(median <= 0.02, "{median}");
}

#[test]
fn the_cost_of_dimension_is_refused_above_the_cap_naming_m_and_the_count() {
    let s = record(3, &[0.13, 0.19, 0.27], 1, 4.0, 0.003, 3);
    let e = fit_smooth_nd(
        &s,
        &SmoothSettings {
            segments: 12,
            ..Default::default()
        },
        None,
    )
    .expect_err("too many unknowns")
    .to_string();
    assert!(
        e.contains("3 shape variables") && e.contains("30375"),
        "{e}"
    );
}

