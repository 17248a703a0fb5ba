// Shared by the cdr target (`mod common;` in fuzz_targets/cdr.rs).
use geoswim_datadriven::cdr::{self, CompiledType, FieldKind, Plan, Sink};
use geoswim_datadriven::ros2msg::ArrayKind;

/// Cap on the number of field paths handed to `Plan::compile`: a schema of nested
/// messages can name exponentially many paths.
const MAX_PATHS: usize = 256;

/// Every extractable path of `ty` (primitives, `uint8[]`s, `seq[]`s and their element
/// fields), as `Plan::compile` names them.
pub fn all_paths(ty: &CompiledType) -> Vec<String> {
    let mut out = Vec::new();
    walk(ty, "", &mut out, 0);
    out
}

fn walk(ty: &CompiledType, prefix: &str, out: &mut Vec<String>, depth: usize) {
    if depth > 70 {
        return;
    }
    for f in &ty.fields {
        if out.len() >= MAX_PATHS {
            return;
        }
        let p = format!("{prefix}{}", f.name);
        match (&f.kind, f.array) {
            (FieldKind::Primitive(_), _) => out.push(p),
            (FieldKind::Message(m), ArrayKind::Single) => walk(m, &format!("{p}."), out, depth + 1),
            (FieldKind::Message(m), _) => {
                let sp = format!("{p}[]");
                out.push(sp.clone());
                walk(m, &format!("{sp}."), out, depth + 1);
            }
        }
    }
}

/// A sink that only counts, so the optimiser cannot drop the calls.
#[derive(Default)]
pub struct Count(pub u64);

impl<'a> Sink<'a> for Count {
    fn int(&mut self, slot: u16, value: i64) {
        self.0 = self.0.wrapping_add(slot as u64 ^ value as u64);
    }
    fn float(&mut self, slot: u16, value: f64) {
        self.0 = self.0.wrapping_add(slot as u64 ^ value.to_bits());
    }
    fn string(&mut self, slot: u16, value: &'a [u8]) {
        self.0 = self.0.wrapping_add(slot as u64 + value.len() as u64);
    }
    fn bytes(&mut self, slot: u16, value: &'a [u8]) {
        self.0 = self.0.wrapping_add(slot as u64 + value.len() as u64);
    }
    fn begin_seq(&mut self, slot: u16, count: usize) {
        self.0 = self.0.wrapping_add(slot as u64 + count as u64);
    }
    fn end_element(&mut self, slot: u16) {
        self.0 = self.0.wrapping_add(slot as u64);
    }
}

/// Decode `msg` with the generic path and with three plans (everything, every other
/// path, nothing). None may panic. Decoding is checked against the plans: a message the
/// generic decoder accepts must be accepted by every plan (the plans check less).
pub fn decode_all(ty: &CompiledType, msg: &[u8]) {
    let generic = cdr::decode_value(ty, msg);
    let paths = all_paths(ty);
    let all: Vec<(&str, u16)> = paths
        .iter()
        .enumerate()
        .map(|(i, p)| (p.as_str(), i as u16))
        .collect();
    let half: Vec<(&str, u16)> = all.iter().copied().step_by(2).collect();
    for wants in [&all[..], &half[..], &[][..]] {
        let plan = Plan::compile(ty, wants);
        let mut sink = Count::default();
        let r = plan.run(msg, &mut sink);
        std::hint::black_box(sink.0);
        if let (Ok(_), Err(e)) = (&generic, &r) {
            panic!("decode_value accepts the message but a plan refuses it: {e}");
        }
    }
    std::hint::black_box(&generic);
}
