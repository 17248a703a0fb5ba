//! Fuzz the ros2msg schema parser and the CDR decoder.
//!
//! Input: `[u16 LE n][n bytes of schema text][message bytes]`.
//! 1. The schema text is read as UTF-8 (lossily); if its first line is `@pkg/msg/Type`
//!    that names the root type, else the root is `pkg/msg/T`. If the schema parses and
//!    compiles, the message is decoded by `decode_value` and by three `Plan`s.
//! 2. Whatever the schema part holds, the message bytes are also decoded with the real
//!    `mocap4r2_msgs/msg/Markers` schema (`mcap_log::MARKERS_SCHEMA_TEXT`).
#![no_main]

use std::sync::{Arc, OnceLock};

use geoswim_datadriven::cdr::CompiledType;
use geoswim_datadriven::mcap_log::MARKERS_SCHEMA_TEXT;
use geoswim_datadriven::ros2msg::parse_schema;
use libfuzzer_sys::fuzz_target;

mod common;

fn markers() -> &'static Arc<CompiledType> {
    static TY: OnceLock<Arc<CompiledType>> = OnceLock::new();
    TY.get_or_init(|| {
        let s = parse_schema("mocap4r2_msgs/msg/Markers", MARKERS_SCHEMA_TEXT)
            .expect("Markers schema parses");
        CompiledType::compile(&s).expect("Markers schema compiles")
    })
}

fuzz_target!(|data: &[u8]| {
    if data.len() < 2 {
        return;
    }
    let n = (u16::from_le_bytes([data[0], data[1]]) as usize).min(data.len() - 2);
    let (schema, msg) = data[2..].split_at(n);

    // 2. Fixed real schema, arbitrary message.
    common::decode_all(markers(), msg);

    // 1. Arbitrary schema, arbitrary message.
    let text = String::from_utf8_lossy(schema);
    let (root, text) = match text.strip_prefix('@').and_then(|t| t.split_once('\n')) {
        Some((root, rest)) => (root.to_string(), rest.to_string()),
        None => ("pkg/msg/T".to_string(), text.into_owned()),
    };
    let Ok(schema) = parse_schema(&root, &text) else {
        return;
    };
    let Ok(ty) = CompiledType::compile(&schema) else {
        return;
    };
    common::decode_all(&ty, msg);
});
