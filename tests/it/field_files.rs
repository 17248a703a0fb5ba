//! The connection field files written by geoswim-cli equal geoswim-core's
//! point evaluations bit for bit.
use geoswim_core::{System, constraint_curvature};
use geoswim_tests::read_npz;

#[test]
fn npz_field_equals_point_evaluations() {
    let dir = std::env::temp_dir().join(format!("geoswim-it-field-{}", std::process::id()));
    let system = System::preset("piecewise").expect("preset");
    let n = 7;
    geoswim_cli::commands::connection::write_field(&system, n, &[(-5.0, 5.0), (-4.0, 3.0)], &dir)
        .expect("field written");
    let arrays = read_npz(&dir.join("connection.npz"));
    let get = |name: &str| {
        arrays
            .iter()
            .find(|(n, _, _)| n == name)
            .unwrap_or_else(|| panic!("{name}"))
    };
    let (_, shape, a) = get("A");
    assert_eq!(shape, &vec![n, n, 3, 2]);
    let (_, _, alpha1) = get("alpha1");
    let (_, _, alpha2) = get("alpha2");
    let (_, _, metric) = get("metric");
    let (_, _, ccf) = get("ccf");
    assert_eq!(alpha1[0], -5.0);
    assert_eq!(alpha2[n - 1], 3.0);
    for i in 0..n {
        for j in 0..n {
            let p = i * n + j;
            let alpha = [alpha1[p], alpha2[p]];
            assert_eq!(
                alpha,
                [-5.0 + 10.0 * i as f64 / 6.0, -4.0 + 7.0 * j as f64 / 6.0]
            );
            let point = system.evaluate(&alpha).expect("point");
            let d = constraint_curvature(&system, &alpha).expect("ccf")[0];
            for r in 0..3 {
                for c in 0..2 {
                    assert_eq!(
                        a[p * 6 + r * 2 + c].to_bits(),
                        point.connection[(r, c)].to_bits()
                    );
                    if r < 2 {
                        assert_eq!(
                            metric[p * 4 + r * 2 + c].to_bits(),
                            point.metric[(r, c)].to_bits()
                        );
                    }
                }
                assert_eq!(ccf[p * 3 + r].to_bits(), d[r].to_bits());
            }
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}
