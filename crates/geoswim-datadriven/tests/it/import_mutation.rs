//! Byte-mutation tests: the importers return `Ok` or `Err` on mutated input,
//! never panic (and the C3D reader never needs its panic guard).
#![allow(missing_docs)]

use std::path::PathBuf;

use geoswim_datadriven::Error;
use geoswim_datadriven::import::{c3d, motive, tidy_csv, vicon_csv};
use proptest::prelude::*;

fn seed(name: &str) -> Vec<u8> {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/import")
        .join(name);
    std::fs::read(&p).expect("fixture")
}

#[derive(Debug, Clone)]
enum Edit {
    Set(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    Truncate(usize),
}

fn edits() -> impl Strategy<Value = Vec<Edit>> {
    let interesting = prop_oneof![
        any::<u8>(),
        Just(b','),
        Just(b';'),
        Just(b'\n'),
        Just(b'\r'),
        Just(b'"'),
        Just(b'-'),
        Just(b'.'),
        Just(0u8),
        Just(0xff),
    ];
    let edit = prop_oneof![
        (any::<usize>(), interesting.clone()).prop_map(|(i, b)| Edit::Set(i, b)),
        (any::<usize>(), interesting).prop_map(|(i, b)| Edit::Insert(i, b)),
        any::<usize>().prop_map(Edit::Delete),
        any::<usize>().prop_map(Edit::Truncate),
    ];
    prop::collection::vec(edit, 1..8)
}

fn apply(mut v: Vec<u8>, es: &[Edit]) -> Vec<u8> {
    for e in es {
        let n = v.len().max(1);
        match *e {
            Edit::Set(i, b) => {
                if !v.is_empty() {
                    let k = i % v.len();
                    v[k] = b;
                }
            }
            Edit::Insert(i, b) => v.insert(i % (v.len() + 1), b),
            Edit::Delete(i) => {
                if !v.is_empty() {
                    v.remove(i % n);
                }
            }
            Edit::Truncate(i) => {
                // rarely: most edits keep the length
                if i % 5 == 0 {
                    v.truncate(i % n)
                }
            }
        }
    }
    v
}

fn check(r: geoswim_datadriven::Result<geoswim_datadriven::MarkerTrajectories>) {
    match r {
        Ok(t) => t
            .validate("mutated")
            .expect("an accepted recording keeps the invariants"),
        Err(Error::Format { message, .. }) => assert!(!message.contains("panicked"), "{message}"),
        Err(_) => {}
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    #[test]
    fn motive_never_panics(es in edits()) {
        check(motive::parse_motive_csv(&apply(seed("motive_tiny_fmt1.23.csv"), &es), "m"));
    }

    #[test]
    fn tidy_never_panics(es in edits()) {
        check(tidy_csv::parse_tidy_csv(&apply(seed("tidy_shuffled_mm.csv"), &es), "t"));
    }

    #[test]
    fn vicon_never_panics(es in edits()) {
        check(vicon_csv::parse_vicon_csv(&apply(seed("vicon_semicolon.csv"), &es), "v"));
    }

    #[test]
    fn c3d_never_panics(es in edits()) {
        check(c3d::parse_c3d(&apply(seed("handmade_mips_int.c3d"), &es), "c"));
        check(c3d::parse_c3d(&apply(seed("ezc3d_intel_float.c3d"), &es), "c"));
    }
}
