//! The extensibility sweep: ordering, the b = 0 limit, the RMS-length twin, config errors,
//! the shape window (preset, thesis, fixed).
use geoswim_core::{
    Gait, OptimalCoordinates, OptimizeSettings, SweepConfig, SweepElongation, SweepWindow, System,
    optimize_gait, run_sweep,
};
use std::sync::atomic::{AtomicUsize, Ordering};

fn small() -> SweepConfig {
    SweepConfig::from_toml_str(
        r#"
version = 1
systems = ["piecewise"]
elongations = ["quadratic"]
steps = 3
coords_nodes = 21
[b_max]
quadratic = 0.05
"#,
    )
    .expect("valid config")
}

#[test]
fn small_sweep_rows_b0_limit_and_twin() {
    let config = small();
    let calls = AtomicUsize::new(0);
    let tick = || {
        calls.fetch_add(1, Ordering::Relaxed);
    };
    let table = run_sweep(&config, Some(&tick)).expect("sweep");
    assert_eq!(calls.load(Ordering::Relaxed), config.optimisation_count());
    assert_eq!(table.rows.len(), 3);
    let bs: Vec<f64> = table.rows.iter().map(|r| r.b).collect();
    assert_eq!(bs, vec![0.0, 0.025, 0.05]);
    for r in &table.rows {
        assert_eq!(r.system, "piecewise");
        assert_eq!(r.elongation, SweepElongation::Quadratic);
        for o in [&r.extensible, &r.twin.optimum] {
            assert!(o.efficiency.is_finite() && o.displacement.is_finite() && o.cost > 0.0);
            assert!(!o.status.name().is_empty());
        }
        assert!(r.twin.length_rms.is_finite() && r.twin.length_rms >= 1.0 - 1e-12);
    }
    // b = 0 is the inextensible preset optimised from the default seed
    let system = System::preset("piecewise").expect("preset");
    let coords = OptimalCoordinates::new(&system, 21, &system.default_range()).expect("coords");
    let settings = OptimizeSettings {
        order: 4,
        ..Default::default()
    };
    let direct = optimize_gait(&coords, "efficiency", "x", None, &settings).expect("optimum");
    let first = &table.rows[0];
    assert!(
        (first.extensible.efficiency - direct.efficiency[0]).abs() < 1e-6,
        "{} vs {}",
        first.extensible.efficiency,
        direct.efficiency[0]
    );
    assert!(
        (first.twin.length_rms - 1.0).abs() < 1e-12,
        "{}",
        first.twin.length_rms
    );
    assert!((first.twin.optimum.efficiency - first.extensible.efficiency).abs() < 1e-6);
    // a stretching body is longer than 1 along its gait
    assert!(table.rows[2].twin.length_rms > 1.0);
    // Closed form (docs/references.md): an inextensible body of length L has A_x,y ∝ L,
    // A_θ and the optimal gait unchanged and M ∝ L³, so its efficiency is the b = 0 one
    // times L^−½ — with the same sign.
    for r in &table.rows {
        let expected = first.extensible.efficiency / r.twin.length_rms.sqrt();
        assert!(
            (r.twin.optimum.efficiency - expected).abs() < 1e-4 * expected.abs(),
            "b = {}: twin {} vs {expected} (L_rms {})",
            r.b,
            r.twin.optimum.efficiency,
            r.twin.length_rms
        );
        assert!(
            (r.extensible.efficiency - r.extensible.displacement / r.extensible.cost).abs() < 1e-15
        );
        // every optimum of the chain moves the way the b = 0 optimum does
        assert_eq!(
            r.extensible.efficiency.signum(),
            direct.efficiency[0].signum()
        );
        // the row rebuilds the systems it optimised
        assert_eq!(r.drag_ratio, 2.0);
        assert_eq!(
            r.twin_system().expect("twin").spec().length,
            r.twin.length_rms
        );
    }
}

#[test]
fn drag_ratio_key_applies_to_every_system_of_the_sweep() {
    let config = SweepConfig::from_toml_str(
        "version = 1\nsystems = [\"piecewise\"]\nelongations = [\"quadratic\"]\nsteps = 1\ncoords_nodes = 11\norder = 1\ndrag_ratio = 1.8\n",
    )
    .expect("valid");
    assert_eq!(config.drag_ratio, Some(1.8));
    let table = run_sweep(&config, None).expect("sweep");
    let row = &table.rows[0];
    assert_eq!(row.drag_ratio, 1.8);
    assert_eq!(
        row.extensible_system().expect("system").spec().drag_ratio,
        1.8
    );
    assert_eq!(row.twin_system().expect("twin").spec().drag_ratio, 1.8);
    // the b = 0 row is the preset at r = 1.8 optimised directly
    let mut spec = geoswim_core::SystemSpec::preset("piecewise").expect("preset");
    spec.drag_ratio = 1.8;
    let system = System::new(spec).expect("system");
    let coords = OptimalCoordinates::new(&system, 11, &system.default_range()).expect("coords");
    let settings = OptimizeSettings {
        order: 1,
        ..Default::default()
    };
    let direct = optimize_gait(&coords, "efficiency", "x", None, &settings).expect("optimum");
    assert!(
        (row.extensible.efficiency - direct.efficiency[0]).abs() < 1e-6,
        "{} vs {}",
        row.extensible.efficiency,
        direct.efficiency[0]
    );
    // and differs from r = 2
    let two = run_sweep(
        &SweepConfig {
            drag_ratio: None,
            ..config.clone()
        },
        None,
    )
    .expect("sweep");
    assert!((two.rows[0].extensible.efficiency - row.extensible.efficiency).abs() > 1e-3);
    // a bad ratio names the key
    for bad in ["0.0", "-1.0", "nan"] {
        let e = SweepConfig::from_toml_str(&format!("version = 1\ndrag_ratio = {bad}\n"))
            .expect_err(bad)
            .to_string();
        assert!(e.contains("drag_ratio"), "{bad}: {e}");
    }
}

#[test]
fn bad_configs_are_errors_naming_the_field() {
    let e = SweepConfig::from_toml_str("version = 1\nsystems = [\"purcell\"]\n")
        .expect_err("unknown system");
    let m = e.to_string();
    assert!(m.contains("systems") && m.contains("purcell"), "{m}");
    let e = SweepConfig::from_toml_str("version = 1\nstpes = 3\n").expect_err("typo key");
    assert!(e.to_string().contains("stpes"), "{e}");
    let e = SweepConfig::from_toml_str("version = 1\nelongations = [\"cubic\"]\n")
        .expect_err("unknown kind");
    assert!(e.to_string().contains("cubic"), "{e}");
    let e = SweepConfig::from_toml_str("version = 1\n[b_max]\nquadratic = -1.0\n")
        .expect_err("negative b");
    assert!(e.to_string().contains("b_max.quadratic"), "{e}");
    let d = SweepConfig::default();
    assert!(d.validate().is_ok());
    assert_eq!(d.b_values(SweepElongation::Absolute).len(), 20);
    assert_eq!(d.b_values(SweepElongation::Absolute)[19], d.b_max.absolute);
    assert!((d.b_max.absolute - 1.0 / std::f64::consts::PI).abs() < 1e-3);
}

#[test]
fn window_key_parses_and_bad_windows_are_errors_naming_it() {
    let parse = |w: &str| SweepConfig::from_toml_str(&format!("version = 1\nwindow = {w}\n"));
    assert_eq!(SweepConfig::default().window, SweepWindow::Preset);
    assert_eq!(
        parse("\"preset\"").expect("preset").window,
        SweepWindow::Preset
    );
    assert_eq!(
        parse("\"thesis\"").expect("thesis").window,
        SweepWindow::Thesis
    );
    // integers are numbers too
    assert_eq!(
        parse("[-8, 8.5]").expect("fixed").window,
        SweepWindow::Fixed { lo: -8.0, hi: 8.5 }
    );
    for (bad, needle) in [
        ("\"thesys\"", "thesys"),
        ("[3, -3]", "lo < hi"),
        ("[2, 2]", "lo < hi"),
        ("[1, 2, 3]", "2 numbers"),
        ("[\"a\", \"b\"]", "window"),
        ("7", "window"),
    ] {
        let e = parse(bad).expect_err(bad).to_string();
        assert!(e.contains("window"), "{bad}: {e}");
        assert!(e.contains(needle), "{bad}: {e}");
    }
    // the command line's form
    assert_eq!(
        "thesis".parse::<SweepWindow>().expect("t"),
        SweepWindow::Thesis
    );
    assert_eq!(
        "-16,16".parse::<SweepWindow>().expect("f"),
        SweepWindow::Fixed {
            lo: -16.0,
            hi: 16.0
        }
    );
    for bad in ["5,5", "6,-6", "abc", "1", "1,x", "inf,2"] {
        let e = bad.parse::<SweepWindow>().expect_err(bad).to_string();
        assert!(e.contains("window"), "{bad}: {e}");
    }
    // written and read back (sweep.json's config, a saved sweep file)
    for w in [
        SweepWindow::Preset,
        SweepWindow::Thesis,
        SweepWindow::Fixed { lo: -7.5, hi: 9.0 },
    ] {
        let config = SweepConfig {
            window: w,
            ..SweepConfig::default()
        };
        let text = toml::to_string(&config).expect("toml");
        assert_eq!(SweepConfig::from_toml_str(&text).expect(&text), config);
        let display = w.to_string().parse::<SweepWindow>().expect("display");
        assert_eq!(display, w);
    }
}

#[test]
fn window_ranges_follow_the_presets_and_the_thesis_system_files() {
    // preset windows (system-toml.md: piecewise ±5, serpenoid ±12);
    // sysf_piecewise_const_stretch_b_0 / _b_101: ±12 and ±⌈30·0.101 + 12⌉ = ±16;
    // _abs_b_318: ±⌈6 + 12⌉ = ±18; sysf_serpenoid_extendable_*: ±20
    let (p, t) = (SweepWindow::Preset, SweepWindow::Thesis);
    let (q, a) = (SweepElongation::Quadratic, SweepElongation::Absolute);
    let cases = [
        (p, "piecewise", q, 0.07, 5.0),
        (p, "serpenoid", a, 0.2, 12.0),
        (t, "piecewise", q, 0.0, 12.0),
        (t, "piecewise", q, 0.101, 16.0),
        (t, "piecewise", q, 0.05, 14.0),
        (
            t,
            "piecewise",
            a,
            geoswim_core::BMax::default().absolute,
            18.0,
        ),
        (t, "piecewise", a, 0.1, 14.0),
        (t, "serpenoid", q, 0.101, 20.0),
    ];
    for (window, name, elongation, b, half) in cases {
        let what = format!("{window:?} {name} {elongation:?} b = {b}");
        assert_eq!(
            window.range(name, elongation, b).expect(&what),
            (-half, half),
            "{what}"
        );
    }
    let e = t
        .range("purcell", SweepElongation::Quadratic, 0.0)
        .expect_err("no thesis window");
    assert!(e.to_string().contains("window"), "{e}");
    let f = SweepWindow::Fixed { lo: -3.0, hi: 4.0 };
    assert_eq!(
        f.range("serpenoid", SweepElongation::Quadratic, 0.05)
            .expect("f"),
        (-3.0, 4.0)
    );
}

/// Largest |αᵢ| along a gait (400 phases).
fn reach(gait: &Gait) -> f64 {
    (0..400)
        .map(|k| gait.sample(k as f64 / 400.0).0)
        .map(|a| a[0].abs().max(a[1].abs()))
        .fold(0.0, f64::max)
}

fn piecewise_quadratic(window: &str) -> SweepConfig {
    SweepConfig::from_toml_str(&format!(
        r#"
version = 1
systems = ["piecewise"]
elongations = ["quadratic"]
steps = 2
coords_nodes = 15
window = {window}
[b_max]
quadratic = 0.05
"#
    ))
    .expect("valid config")
}

/// docs/extensibility-study.md: on the preset's ±5 window the piecewise
/// optimum at b > 0 sits on the window's edge (a boundary optimum); on the
/// thesis's window ±⌈30b + 12⌉ it is interior.
#[test]
fn thesis_window_keeps_the_optimum_inside_and_the_preset_window_does_not() {
    let thesis = run_sweep(&piecewise_quadratic("\"thesis\""), None).expect("thesis sweep");
    assert_eq!(thesis.rows.len(), 2);
    for r in &thesis.rows {
        let expected = (30.0 * r.b + 12.0).ceil();
        assert_eq!(r.window, (-expected, expected));
        for o in [&r.extensible, &r.twin.optimum] {
            let m = reach(&o.gait);
            assert!(
                m < 0.9 * expected,
                "b = {}: max|α| = {m} on ±{expected}",
                r.b
            );
        }
    }
    let preset = run_sweep(&piecewise_quadratic("\"preset\""), None).expect("preset sweep");
    let r = &preset.rows[1];
    assert!(r.b > 0.0);
    assert_eq!(r.window, (-5.0, 5.0));
    let m = reach(&r.extensible.gait);
    assert!(
        m > 5.0 - 1e-3 && m <= 5.0 + 1e-9,
        "b = {}: max|α| = {m}",
        r.b
    );
    // the bound costs efficiency: the interior optimum is better
    assert!(
        thesis.rows[1].extensible.efficiency.abs() > r.extensible.efficiency.abs(),
        "{} vs {}",
        thesis.rows[1].extensible.efficiency,
        r.extensible.efficiency
    );
}

#[test]
fn an_observer_sees_every_optimisation_and_can_stop_the_sweep_and_the_optimiser() {
    use geoswim_core::{CancelFlag, Error, Event, Flow, GaitOptimizer, run_sweep_observed};
    use std::sync::atomic::AtomicU64;
    let config = small();
    let total = config.optimisation_count() as u64;
    // never stops: the finished count reaches the total, every event carries the total, and
    // the table is the one run_sweep gives
    let largest = AtomicU64::new(0);
    let count = |e: Event<'_>| {
        if let Event::Progress { done, total: t } = e {
            assert_eq!(t, total);
            largest.fetch_max(done, Ordering::Relaxed);
        }
        Flow::Continue
    };
    let observed = run_sweep_observed(&config, &count).expect("sweep");
    assert_eq!(largest.into_inner(), total);
    let plain = run_sweep(&config, None).expect("sweep");
    assert_eq!(
        serde_json::to_string(&observed).expect("json"),
        serde_json::to_string(&plain).expect("json")
    );
    // a stop during the first optimisation (its polls repeat done = 0) ends the sweep with
    // Cancelled, not a context-wrapped error and not a partial table
    let polls = AtomicU64::new(0);
    let stop = |e: Event<'_>| match e {
        Event::Progress { done: 0, .. } if polls.fetch_add(1, Ordering::Relaxed) >= 2 => Flow::Stop,
        _ => Flow::Continue,
    };
    let r = run_sweep_observed(&config, &stop);
    assert!(matches!(r, Err(Error::Cancelled)), "{r:?}");
    // the optimiser alone: iterations are reported against the limit; a raised flag stops it
    let system = System::preset("purcell").expect("preset");
    let coords = OptimalCoordinates::new(&system, 15, &system.default_range()).expect("coords");
    let settings = OptimizeSettings::default();
    let optimizer = GaitOptimizer::new(
        &coords,
        "efficiency".try_into().expect("objective"),
        "x".try_into().expect("direction"),
        &settings,
    )
    .expect("optimizer");
    let iterations = AtomicU64::new(0);
    let watch_iterations = |e: Event<'_>| {
        if let Event::Progress { done, total } = e {
            assert_eq!(total, settings.max_iterations as u64);
            iterations.fetch_max(done, Ordering::Relaxed);
        }
        Flow::Continue
    };
    let optimum = optimizer
        .run_observed(None, &watch_iterations)
        .expect("optimum");
    assert_eq!(iterations.into_inner(), optimum.iterations as u64);
    assert!(optimum.iterations > 0);
    let plain = optimizer.run(None).expect("optimum");
    assert_eq!(optimum.gait, plain.gait);
    let flag = CancelFlag::new();
    flag.cancel();
    let r = optimizer.run_observed(None, &flag);
    assert!(matches!(r, Err(Error::Cancelled)), "{r:?}");
}
