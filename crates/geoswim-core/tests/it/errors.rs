//! Bad input: a clear error naming the field or shape, never a panic.
use geoswim_core::{Error, System, SystemSpec};
use std::path::Path;

#[test]
fn unknown_preset_names_the_known_ones() {
    let e = System::preset("purcel").expect_err("unknown");
    assert!(matches!(e, Error::UnknownPreset { .. }));
    let msg = e.to_string();
    assert!(
        msg.contains("purcel") && msg.contains("purcell, serpenoid, piecewise"),
        "{msg}"
    );
}

#[test]
fn unknown_toml_key_is_refused_with_its_name() {
    let text = "version = 1\ndrag_raito = 2.0\n[curvature]\ntype = \"serpenoid\"\n";
    let e = SystemSpec::from_toml_str(text, Path::new("snake.toml")).expect_err("typo");
    let msg = e.to_string();
    assert!(
        msg.contains("snake.toml") && msg.contains("drag_raito"),
        "{msg}"
    );
    // (file text, the word its error names)
    let cases = [
        (
            "version = 1\n[curvature]\ntype = \"piecewise\"\nsegmnts = 3\n",
            "segmnts",
        ),
        ("version = 1\n[curvature]\ntype = \"spiral\"\n", "spiral"),
        (
            "version = 2\n[curvature]\ntype = \"serpenoid\"\n",
            "version 2",
        ),
        (
            "version = 1\nelongation = \"quadratc:0.1\"\n[curvature]\ntype = \"serpenoid\"\n",
            "quadratc:0.1",
        ),
    ];
    for (text, word) in cases {
        let msg = SystemSpec::from_toml_str(text, Path::new("s.toml"))
            .expect_err(text)
            .to_string();
        assert!(msg.contains(word), "{text}: {msg}");
    }
}

#[test]
fn a_full_system_file_parses_and_round_trips() {
    let text = r#"
version = 1
name = "soft_snake"
length = 0.5
drag_ratio = 1.8
base_frame = "com-mean"
elongation = { type = "tabulated", curvature = [-6.0, 0.0, 6.0], stretch = [1.4, 1.0, 1.4] }
[curvature]
type = "piecewise"
segments = 3
[grid]
range = [-4.0, 4.0]
"#;
    let spec = SystemSpec::from_toml_str(text, Path::new("soft.toml")).expect("parses");
    let s = System::new(spec.clone()).expect("valid");
    assert_eq!(s.n_shapes(), 3);
    assert_eq!(s.default_range(), vec![(-4.0, 4.0); 3]);
    let again =
        SystemSpec::from_toml_str(&spec.to_toml(), Path::new("again.toml")).expect("round trip");
    assert_eq!(again, spec);
}

#[test]
fn invalid_values_name_their_field() {
    for (f, field) in [
        (
            Box::new(|s: &mut SystemSpec| s.drag_ratio = -1.0) as Box<dyn Fn(&mut SystemSpec)>,
            "drag_ratio",
        ),
        (Box::new(|s: &mut SystemSpec| s.length = 0.0), "length"),
        (
            Box::new(|s: &mut SystemSpec| s.drag_coefficient = f64::NAN),
            "drag_coefficient",
        ),
        (
            Box::new(|s: &mut SystemSpec| s.quadrature.nodes = 1),
            "quadrature.nodes",
        ),
    ] {
        let mut spec = SystemSpec::preset("piecewise").expect("preset");
        f(&mut spec);
        let msg = System::new(spec).expect_err("invalid").to_string();
        assert!(msg.contains(field), "{msg}");
    }
    let mut spec = SystemSpec::preset("purcell").expect("preset");
    spec.elongation = geoswim_core::Elongation::Quadratic { b: 0.1 };
    assert!(
        System::new(spec)
            .expect_err("links cannot stretch")
            .to_string()
            .contains("elongation")
    );
}

#[test]
fn bad_shapes_are_refused() {
    let s = System::preset("serpenoid").expect("preset");
    let e = s.connection(&[f64::NAN, 1.0]).expect_err("nan");
    assert!(matches!(e, Error::NonFiniteShape { .. }) && e.to_string().contains("NaN"));
    let e = s.connection(&[1.0]).expect_err("dimension");
    assert!(matches!(
        e,
        Error::ShapeDimension {
            expected: 2,
            got: 1
        }
    ));
}

#[test]
fn singular_drag_block_is_an_error_not_a_number() {
    // Without lateral drag a straight body cannot resist sideways motion.
    let mut spec = SystemSpec::preset("piecewise").expect("preset");
    spec.drag_ratio = 0.0;
    let s = System::new(spec).expect("valid");
    let e = s.connection(&[0.0, 0.0]).expect_err("singular");
    assert!(matches!(e, Error::SingularPfaffian { .. }), "{e}");
    assert!(e.to_string().contains("[0.0, 0.0]"));
}

#[test]
fn stretch_that_collapses_is_an_error() {
    let mut spec = SystemSpec::preset("piecewise").expect("preset");
    spec.elongation = geoswim_core::Elongation::Quadratic { b: -0.1 };
    let s = System::new(spec).expect("valid");
    assert!(s.connection(&[1.0, 0.0]).is_ok());
    let e = s.connection(&[4.0, 0.0]).expect_err("λ < 0");
    assert!(matches!(e, Error::NonPositiveStretch { .. }), "{e}");
}

#[test]
fn overrides_name_a_bad_field_and_change_only_what_is_given() {
    use geoswim_core::{BaseFrame, Elongation, SystemOverrides};
    let msg = SystemOverrides::parse(Some("quadratik:0.1"), None, None, None, None, None)
        .expect_err("bad elongation")
        .to_string();
    assert!(
        msg.contains("elongation") && msg.contains("quadratik"),
        "{msg}"
    );
    let msg = SystemOverrides::parse(None, None, None, Some("middle"), None, None)
        .expect_err("bad frame")
        .to_string();
    assert!(msg.contains("middle"), "{msg}");

    let nominal = SystemSpec::preset("piecewise").expect("preset");
    let none = SystemOverrides::parse(None, None, None, None, None, None).expect("empty");
    assert!(none.is_empty());
    let mut same = nominal.clone();
    none.apply(&mut same);
    assert_eq!(same, nominal);

    let o = SystemOverrides::parse(
        Some("absolute:0.2"),
        Some(3.0),
        None,
        Some("head"),
        Some(2.0),
        Some(0.5),
    )
    .expect("valid");
    let mut spec = nominal.clone();
    o.apply(&mut spec);
    assert_eq!(
        spec.elongation,
        "absolute:0.2".parse::<Elongation>().expect("law")
    );
    assert_eq!(spec.base_frame, BaseFrame::Head);
    assert_eq!(
        (spec.drag_ratio, spec.length, spec.head_drag),
        (3.0, 2.0, 0.5)
    );
    // untouched: the drag coefficient and the curvature model
    assert_eq!(spec.drag_coefficient, nominal.drag_coefficient);
    assert_eq!(spec.curvature, nominal.curvature);
    // a value outside its domain is refused when the system is built, naming the field
    let mut bad = nominal;
    SystemOverrides {
        drag_ratio: Some(-1.0),
        ..Default::default()
    }
    .apply(&mut bad);
    let msg = System::new(bad).expect_err("negative r").to_string();
    assert!(msg.contains("drag_ratio"), "{msg}");
}
