//! The extensibility sweep: ordering, the b = 0 limit, the RMS-length twin, config errors.
use geoswim_core::{
    OptimalCoordinates, OptimizeSettings, SweepConfig, System, optimize_gait, run_sweep,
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
        assert_eq!(r.elongation, "quadratic");
        for o in [&r.extensible, &r.twin] {
            assert!(o.efficiency.is_finite() && o.displacement.is_finite() && o.cost > 0.0);
            assert!(!o.status.name().is_empty());
        }
        assert!(r.twin_length.is_finite() && r.twin_length >= 1.0 - 1e-12);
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
        (first.twin_length - 1.0).abs() < 1e-12,
        "{}",
        first.twin_length
    );
    assert!((first.twin.efficiency - first.extensible.efficiency).abs() < 1e-6);
    // a stretching body is longer than 1 along its gait
    assert!(table.rows[2].twin_length > 1.0);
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
    assert_eq!(d.b_values("absolute").expect("b").len(), 20);
    assert_eq!(d.b_values("absolute").expect("b")[19], d.b_max.absolute);
    assert!((d.b_max.absolute - 1.0 / std::f64::consts::PI).abs() < 1e-3);
}
