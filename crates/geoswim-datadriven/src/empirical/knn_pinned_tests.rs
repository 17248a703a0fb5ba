//! The planar kNN's output pinned to the values of its former own implementation (before it
//! became a view of the m-D fit, `knn_nd.rs`): every node's A, gradient, n_eff, support, k,
//! radius, rcond, CCF and standard errors on a fixed, serially correlated synthetic data set, to
//! 1e-9 (relative), with the former standard errors ([`KnnErrors::Inflated`]; the default
//! pass jackknife changes the se and grows larger neighbourhoods, tested in `tests.rs`). The values were recorded from the old
//! code with `GEOSWIM_RECORD_PINNED=1 cargo test -p geoswim-datadriven --lib knn_pinned`.

use super::*;

/// A curved connection sampled along smooth random paths (runs of 250 frames) with AR(1) noise on
/// ξ, so that both the serial-correlation inflation and the curvature of A matter.
fn data() -> Samples {
    let a_of = |a: [f64; 2]| -> [[f64; 2]; 3] {
        [
            [0.3 + 0.2 * a[0].sin(), -0.2 * a[1] + 0.05 * a[0] * a[0]],
            [0.1 * (a[0] * a[1]).cos(), 1.0 - 0.3 * a[0]],
            [0.7 - 0.1 * a[1] * a[1], 0.2 * a[0] + 0.1 * a[1].sin()],
        ]
    };
    let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut rnd = move || {
        x ^= x << 13;
        x ^= x >> 7;
        x ^= x << 17;
        (x >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut s = Samples::default();
    for _run in 0..24 {
        s.break_run();
        let mut a = [4.0 * rnd() - 2.0, 4.0 * rnd() - 2.0];
        let mut heading = std::f64::consts::TAU * rnd();
        let mut ar = [0.0; 3];
        for _ in 0..250 {
            heading += 1.5 * (rnd() - 0.5);
            let d = [heading.cos() * 2.0, heading.sin() * 2.0];
            let am = a_of(a);
            for v in &mut ar {
                *v = 0.9 * *v + 0.01 * (rnd() - 0.5);
            }
            let xi = [0, 1, 2].map(|r| -(am[r][0] * d[0] + am[r][1] * d[1]) + ar[r]);
            s.push(a, d, xi);
            a = [
                (a[0] + d[0] / 60.0).clamp(-2.0, 2.0),
                (a[1] + d[1] / 60.0).clamp(-2.0, 2.0),
            ];
        }
    }
    s
}

fn cases() -> Vec<(&'static str, EmpiricalSettings)> {
    vec![
        (
            "default",
            EmpiricalSettings {
                grid: 6,
                errors: KnnErrors::Inflated,
                ..Default::default()
            },
        ),
        (
            "no-neff",
            EmpiricalSettings {
                grid: 5,
                k_min: 9,
                min_effective: 0.0,
                rcond: 0.5,
                errors: KnnErrors::Inflated,
                ..Default::default()
            },
        ),
        (
            "small-radius",
            EmpiricalSettings {
                grid: 7,
                rcond: 0.9,
                max_radius: Some(0.12),
                errors: KnnErrors::Inflated,
                ..Default::default()
            },
        ),
        (
            "window",
            EmpiricalSettings {
                grid: 5,
                neighbourhood: Neighbourhood::SquareWindow { factor: 0.9 },
                errors: KnnErrors::Inflated,
                ..Default::default()
            },
        ),
    ]
}

/// One node's pinned values (NaN as None).
type Pinned = (String, usize, Vec<Option<f64>>);

/// The pinned numbers of one node: support, k, then radius, rcond, A, gradient, se, n_eff,
/// residual RMS, CCF, CCF se.
fn values(n: &NodeFit) -> Pinned {
    let mut v = vec![n.radius, n.rcond];
    v.extend(n.a.iter().flatten());
    v.extend(n.gradient.iter().flatten().flatten());
    v.extend(n.stderr.iter().flatten());
    v.extend(n.n_eff);
    v.extend(n.residual_rms);
    v.extend(n.ccf());
    v.extend(n.ccf_stderr);
    // NaN (an unsupported node) as null.
    let v = v.into_iter().map(|x| (!x.is_nan()).then_some(x)).collect();
    (n.support.as_str().to_string(), n.k, v)
}

fn path() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/knn_pinned/planar_knn.json")
}

#[test]
fn knn_pinned_planar_output_equals_the_former_planar_implementation() {
    let s = data();
    let mut all = Vec::new();
    for (name, settings) in cases() {
        let fit = fit_empirical(&s, &settings).expect("fit");
        let nodes: Vec<_> = fit.nodes.iter().map(values).collect();
        all.push((name.to_string(), nodes));
    }
    if std::env::var_os("GEOSWIM_RECORD_PINNED").is_some() {
        let json = serde_json::to_string(&all).expect("json");
        std::fs::write(path(), json).expect("write pinned values");
        return;
    }
    let text = std::fs::read_to_string(path()).expect("pinned values");
    let want: Vec<(String, Vec<Pinned>)> = serde_json::from_str(&text).expect("pinned json");
    assert_eq!(want.len(), all.len());
    let mut supported = 0;
    for ((wn, wnodes), (gn, gnodes)) in want.iter().zip(&all) {
        assert_eq!(wn, gn);
        assert_eq!(wnodes.len(), gnodes.len(), "{wn}");
        for (q, (w, g)) in wnodes.iter().zip(gnodes).enumerate() {
            assert_eq!((&w.0, w.1), (&g.0, g.1), "{wn} node {q}");
            supported += usize::from(w.0 == "supported");
            assert_eq!(w.2.len(), g.2.len());
            for (t, (a, b)) in w.2.iter().zip(&g.2).enumerate() {
                let same = match (a, b) {
                    (None, None) => true,
                    (Some(a), Some(b)) => (a - b).abs() <= 1e-9 * (1.0 + a.abs()),
                    _ => false,
                };
                assert!(same, "{wn} node {q} value {t}: pinned {a:?}, now {b:?}");
            }
        }
    }
    // The data set exercises supported nodes in every case (and unsupported ones).
    assert!(supported > 40, "{supported}");
}
