//! The fuzz targets of `fuzz/` replayed as ordinary tests: every input in
//! `fuzz/regressions/<target>/` (inputs that once hung or made the two CDR decoders
//! disagree, see `fuzz/README.md`) and every seed in `fuzz/seeds/<target>/` goes through
//! the same code as the libFuzzer target, so `cargo test` fails if one of the fixed bugs
//! comes back. The CDR target's checks are shared with the fuzz crate itself
//! (`fuzz/fuzz_targets/common.rs`, included below), so the two cannot drift apart.
//! An empty or missing folder is a failure, not a skip.
#![allow(missing_docs)]

use std::path::{Path, PathBuf};
use std::sync::Arc;

use geoswim_datadriven::cdr::CompiledType;
use geoswim_datadriven::import::ImportOptions;
use geoswim_datadriven::import::motive::{parse_motive_csv, read_motive_take};
use geoswim_datadriven::import::tidy_csv::parse_tidy_csv;
use geoswim_datadriven::mcap_log::MARKERS_SCHEMA_TEXT;
use geoswim_datadriven::ros2msg::parse_schema;

#[path = "../../fuzz/fuzz_targets/common.rs"]
#[allow(dead_code)]
mod common;

fn inputs(kind: &str, target: &str) -> Vec<(String, Vec<u8>)> {
    let dir: PathBuf = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fuzz")
        .join(kind)
        .join(target);
    let mut out: Vec<(String, Vec<u8>)> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e} (part of the repository)", dir.display()))
        .map(|e| {
            let p = e.expect("directory entry").path();
            let bytes = std::fs::read(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            (
                p.file_name().expect("name").to_string_lossy().into_owned(),
                bytes,
            )
        })
        .collect();
    out.sort();
    assert!(!out.is_empty(), "{}: no inputs", dir.display());
    out
}

/// What the `cdr` fuzz target did with one input.
#[derive(Debug, PartialEq)]
enum CdrOutcome {
    /// Shorter than the two length bytes.
    TooShort,
    /// The schema part did not parse (the message was still decoded with Markers).
    SchemaRefused(String),
    /// The schema parsed but did not compile.
    CompileRefused(String),
    /// Parsed, compiled and decoded by every path.
    Decoded,
}

/// The body of `fuzz/fuzz_targets/cdr.rs`: `[u16 LE n][n bytes schema][message]`.
fn replay_cdr(data: &[u8]) -> CdrOutcome {
    if data.len() < 2 {
        return CdrOutcome::TooShort;
    }
    let n = (u16::from_le_bytes([data[0], data[1]]) as usize).min(data.len() - 2);
    let (schema, msg) = data[2..].split_at(n);
    let markers = CompiledType::compile(
        &parse_schema("mocap4r2_msgs/msg/Markers", MARKERS_SCHEMA_TEXT).expect("Markers parses"),
    )
    .expect("Markers compiles");
    common::decode_all(&markers, msg);
    let text = String::from_utf8_lossy(schema);
    let (root, text) = match text.strip_prefix('@').and_then(|t| t.split_once('\n')) {
        Some((root, rest)) => (root.to_string(), rest.to_string()),
        None => ("pkg/msg/T".to_string(), text.into_owned()),
    };
    let schema = match parse_schema(&root, &text) {
        Ok(s) => s,
        Err(e) => return CdrOutcome::SchemaRefused(e.to_string()),
    };
    let ty: Arc<CompiledType> = match CompiledType::compile(&schema) {
        Ok(t) => t,
        Err(e) => return CdrOutcome::CompileRefused(e.to_string()),
    };
    common::decode_all(&ty, msg);
    CdrOutcome::Decoded
}

#[test]
fn cdr_regressions_replay_with_their_fixed_outcome() {
    let all = inputs("regressions", "cdr");
    let names: Vec<&str> = all.iter().map(|(n, _)| n.as_str()).collect();
    assert_eq!(
        names,
        ["schema_check_exponential.bin", "zero_size_fixed_array.bin"],
        "a new regression input needs its expected outcome here"
    );
    for (name, data) in &all {
        let got = replay_cdr(data);
        match name.as_str() {
            // 31 types each using the next 4 times: the memoised check walks each type once
            // (it used to walk 4^30 paths and hang); the schema is valid and compiles.
            "schema_check_exponential.bin" => {
                assert_eq!(got, CdrOutcome::Decoded, "{name}")
            }
            // `uint8[0] x` is refused (by the parser, or when the nested type is compiled; it
            // once made the plan refuse what decode_value accepted); the refusal names the
            // zero-size array.
            "zero_size_fixed_array.bin" => match &got {
                CdrOutcome::SchemaRefused(m) | CdrOutcome::CompileRefused(m) => {
                    assert!(
                        m.contains("[0]") && m.contains("positive size"),
                        "{name}: {m}"
                    )
                }
                other => panic!("{name}: expected the parser to refuse T[0], got {other:?}"),
            },
            _ => unreachable!(),
        }
    }
}

#[test]
fn cdr_seeds_replay_and_decode() {
    let seeds = inputs("seeds", "cdr");
    let mut decoded = 0;
    for (name, data) in &seeds {
        // seeds with a schema part decode with it; `*_msg0.bin` have an empty schema part
        // (`00 00` + message) and exercise the fixed Markers path only
        match replay_cdr(data) {
            CdrOutcome::Decoded => decoded += 1,
            _ if name.contains("_msg0") => {}
            other => panic!("{name}: {other:?}"),
        }
    }
    assert!(decoded >= 10, "{decoded} of {} seeds decoded", seeds.len());
}

#[test]
fn motive_csv_seeds_replay_without_panicking() {
    let seeds = inputs("seeds", "motive_csv");
    let mut accepted = 0;
    for (name, data) in &seeds {
        let a = parse_motive_csv(data, name);
        let _ = read_motive_take(data.as_slice(), name, &ImportOptions::default());
        let _ = parse_tidy_csv(data, name);
        if a.is_ok() {
            accepted += 1;
        }
    }
    // the real Motive exports among the seeds are valid files
    assert!(
        accepted >= 4,
        "{accepted} of {} Motive seeds accepted",
        seeds.len()
    );
}
