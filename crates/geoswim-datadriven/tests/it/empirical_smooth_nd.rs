//! The smooth empirical connection in m shape variables (issue 18) against the independent
//! lumped-link chain (`geoswim-core/tests/it/lumped_chain.rs`, shared by `#[path]`): recordings
//! of m = 2 and m = 3 chains on Lissajous paths, with noise on the shape, the body velocity and
//! the pose; the truth is the lumped model's A. For m = 2 the m-D fit is the planar fit.

#[path = "../../../geoswim-core/tests/it/lumped_chain.rs"]
mod lumped_chain;

use geoswim_datadriven::empirical::{
    Domain, EmpiricalSettings, Samples, SamplesNd, SmoothSettings, Support, fit_smooth,
    fit_smooth_nd,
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

/// The planar smooth fit of the recording below as its own implementation (commit 811c6ae,
/// before it became the m = 2 case of the m-D fit) computed it: per domain, λ, the per-frame
/// residual RMS, and A with its standard errors at three shapes.
struct Pin {
    lambda: [f64; 3],
    rms: [f64; 3],
    at: [PinAt; 3],
}

/// A shape, A and its standard errors there.
type PinAt = ([f64; 2], [[f64; 2]; 3], [[f64; 2]; 3]);

fn pins() -> [Pin; 2] {
    [
        Pin {
            lambda: [
                0.05319826377370945,
                0.01682276810913462,
                0.05319826377370945,
            ],
            rms: [
                0.03026533012882542,
                0.029931859973980412,
                0.02989438676035901,
            ],
            at: [
                (
                    [0.2, -0.3],
                    [
                        [0.017129572498673737, 0.019385972111593618],
                        [0.053715373708950576, 0.05347172494864784],
                        [-0.26189963183260645, 0.2595074758529245],
                    ],
                    [
                        [0.0003897941689777669, 0.0003384072852621251],
                        [0.0005249663301990967, 0.0004391775528235471],
                        [0.001434197962388896, 0.0012444788713043243],
                    ],
                ),
                (
                    [-0.6, 0.5],
                    [
                        [-0.038235715012457455, -0.036317339498645004],
                        [0.0455598063223173, 0.04656050124798434],
                        [-0.26346840030013957, 0.2709330962592013],
                    ],
                    [
                        [0.000415697414046103, 0.0003108608055020637],
                        [0.0005111649348929893, 0.00035906874971373064],
                        [0.00152340370280423, 0.0011086394982926715],
                    ],
                ),
                (
                    [0.7, 0.7],
                    [
                        [0.01732323735843757, -0.017135811172852757],
                        [0.04942460619586452, 0.049079985979993315],
                        [-0.2517134143296781, 0.2501065155224085],
                    ],
                    [
                        [0.0003608700694086718, 0.0003147397428514446],
                        [0.0005186390525701229, 0.00042455298808524554],
                        [0.001441545130219875, 0.001245227392595986],
                    ],
                ),
            ],
        },
        Pin {
            lambda: [211.7297671671796, 66.95483127054244, 21.17297671671796],
            rms: [
                0.030200783911971396,
                0.029863862834419323,
                0.029708932796741385,
            ],
            at: [
                (
                    [0.2, -0.3],
                    [
                        [0.015302686089988783, 0.0183934955663587],
                        [0.0531961210377058, 0.052729429609616366],
                        [-0.2630124438328109, 0.2590030384992035],
                    ],
                    [
                        [0.0008269420411435343, 0.0006782305706843508],
                        [0.0009544060488166649, 0.0007255397650388852],
                        [0.0012316673427361109, 0.0009502320868679766],
                    ],
                ),
                (
                    [-0.6, 0.5],
                    [
                        [-0.039644760247673855, -0.03563768206308389],
                        [0.04690853840577137, 0.04561579658295606],
                        [-0.2651687152177059, 0.2705637133025986],
                    ],
                    [
                        [0.0009732808435517356, 0.0006484472388440346],
                        [0.0011605671133150146, 0.0008564458706443261],
                        [0.0015211409587447952, 0.0009267146117941084],
                    ],
                ),
                (
                    [0.7, 0.7],
                    [
                        [0.016397036925519425, -0.01653155362978319],
                        [0.04878002925583021, 0.04959854213863505],
                        [-0.24850248565526362, 0.25152770276952735],
                    ],
                    [
                        [0.0013824534948452367, 0.0007753791347639241],
                        [0.0014071348667571923, 0.001008719367245706],
                        [0.0017588341348358585, 0.0012013688499782566],
                    ],
                ),
            ],
        },
    ]
}

#[test]
fn for_two_shape_variables_the_m_d_fit_is_the_planar_fit() {
    let nd = record(2, &[0.23, 0.37], 3, 40.0, 0.003, 5);
    let planar = to_planar(&nd);
    let close = |x: f64, y: f64| (x - y).abs() <= 1e-9 * x.abs().max(1.0);
    for (domain, pin) in [Domain::Position, Domain::Velocity].into_iter().zip(pins()) {
        let settings = SmoothSettings {
            segments: 8,
            domain,
            ..Default::default()
        };
        let a = fit_smooth(&planar, &settings).expect("planar");
        let b = fit_smooth_nd(&nd, &settings, None).expect("m-D");
        assert_eq!((a.domain, b.domain), (domain, domain));
        for i in 0..3 {
            assert!(close(a.lambda[i], pin.lambda[i]) && close(b.lambda[i], pin.lambda[i]));
            assert!(close(a.residual_rms[i], pin.rms[i]) && close(b.residual_rms[i], pin.rms[i]));
        }
        for (alpha, a_pin, se_pin) in pin.at {
            // the planar evaluation (fixed-size code) and the m-D one, against the pins
            let (va, vb) = (a.eval(alpha), b.eval(&alpha));
            for r in 0..3 {
                for j in 0..2 {
                    assert!(close(va.a[r][j], a_pin[r][j]), "{domain:?} {alpha:?}");
                    assert!(close(vb.a[r * 2 + j], a_pin[r][j]), "{domain:?} {alpha:?}");
                    assert!(close(va.stderr[r][j], se_pin[r][j]), "{domain:?} {alpha:?}");
                    assert!(
                        close(vb.stderr[r * 2 + j], se_pin[r][j]),
                        "{domain:?} {alpha:?}"
                    );
                }
            }
            // DA = −(∂A₂/∂α₁ − ∂A₁/∂α₂) + [A₁, A₂] from the planar value, and the curl's se
            let col = |c: usize| [va.a[0][c], va.a[1][c], va.a[2][c]];
            let (a1, a2) = (col(0), col(1));
            let br = [
                a1[1] * a2[2] - a2[1] * a1[2],
                a2[0] * a1[2] - a1[0] * a2[2],
                0.0,
            ];
            for r in 0..3 {
                let da = -(va.gradient[r][1][0] - va.gradient[r][0][1]) + br[r];
                assert!(close(da, vb.ccf[0][r]), "{domain:?} {da} {:?}", vb.ccf);
                assert!(vb.ccf_stderr[0][r] >= va.curl_stderr[r] - 1e-12);
            }
        }
        // the record of where the data are, for the fit's own support
        assert_eq!(a.cell_data.len(), 4 * 8 * 8);
        assert_eq!(a.cell_data, b.cell_data);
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

/// The planar fit's own support on a 15 × 15 grid and the truth's ±2 se coverage there:
/// (supported nodes, coverage).
fn planar_support(s: &SamplesNd) -> (usize, f64) {
    use geoswim_datadriven::empirical::{EmpiricalField, fit_empirical_smooth};
    let planar = to_planar(s);
    let settings = EmpiricalSettings {
        grid: 15,
        ..Default::default()
    };
    let (grid, fit) =
        fit_empirical_smooth(&planar, &settings, &SmoothSettings::default()).expect("fit");
    let field = EmpiricalField::new(fit, &grid, None).expect("field");
    let n2 = grid.alpha2.len();
    let (mut inside, mut n) = (0usize, 0usize);
    for (q, &sup) in field.supported_mask().iter().enumerate() {
        if !sup {
            continue;
        }
        let alpha = [grid.alpha1[q / n2], grid.alpha2[q % n2]];
        let v = field.smooth().eval(alpha);
        let t = truth(&alpha);
        for r in 0..3 {
            for j in 0..2 {
                inside += usize::from((v.a[r][j] - t[r * 2 + j]).abs() <= 2.0 * v.stderr[r][j]);
                n += 1;
            }
        }
    }
    (field.n_supported(), inside as f64 / n.max(1) as f64)
}

#[test]
fn the_direction_test_does_not_depend_on_the_gaits_speed_ratio() {
    // The same Lissajous figure traced with the axes' speeds in the ratio 1.2 and 2.5 (the
    // bench's `empirical_scale` path): the fit's own support and its truth coverage
    let even = record(2, &[0.131, 0.109], 4, 60.0, 0.003, 21);
    let uneven = record(2, &[0.131, 0.0517], 4, 60.0, 0.003, 21);
    let (n_even, c_even) = planar_support(&even);
    let (n_uneven, c_uneven) = planar_support(&uneven);
    eprintln!(
        "speed ratio 1.2: {n_even} of 225 supported, coverage {c_even:.3}; ratio 2.5: \
         {n_uneven}, coverage {c_uneven:.3}"
    );
    // measured: 80 (coverage 1.000) and 128 (0.993); with the unscaled chords (before issue
    // 18's change) 59 and 0: the slow axis's chords fell below half the fast one's everywhere
    assert!(c_even >= 0.9 && c_uneven >= 0.9, "{c_even} {c_uneven}");
    assert!(n_even >= 60 && n_uneven >= 60, "{n_even} {n_uneven}");
    assert!(
        n_uneven as f64 >= 0.8 * n_even as f64,
        "{n_uneven} vs {n_even}"
    );
}
