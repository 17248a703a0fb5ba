//! One decoder per message layout, and what they share: `header.stamp` and pose lookups
//! on a decoded [`Value`], and the field slots of the Markers and RigidBodies plans.

use crate::cdr::{CompiledType, Plan, Value};

pub(crate) mod accumulate;
pub(crate) mod markers;
pub(crate) mod point_cloud;
pub(crate) mod pose_stamped;
pub(crate) mod rigid_bodies;
pub(crate) mod state;
pub(crate) mod tf;

pub(crate) fn stamp_of(v: &Value, path: &str) -> i64 {
    let sec = v
        .get(&format!("{path}.sec"))
        .and_then(Value::as_i64)
        .unwrap_or(0);
    let nsec = v
        .get(&format!("{path}.nanosec"))
        .and_then(Value::as_i64)
        .unwrap_or(0);
    sec * 1_000_000_000 + nsec
}

pub(crate) fn pose_of(v: &Value, pos: &str, rot: &str) -> ([f64; 3], [f64; 4]) {
    let g = |p: String| v.get(&p).and_then(Value::as_f64).unwrap_or(f64::NAN);
    (
        [
            g(format!("{pos}.x")),
            g(format!("{pos}.y")),
            g(format!("{pos}.z")),
        ],
        [
            g(format!("{rot}.x")),
            g(format!("{rot}.y")),
            g(format!("{rot}.z")),
            g(format!("{rot}.w")),
        ],
    )
}

pub(crate) fn floats(v: &Value, path: &str) -> Vec<f64> {
    v.get(path)
        .and_then(Value::as_array)
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default()
}

#[derive(Default, Clone, Copy)]
pub(crate) struct MarkerFields<'a> {
    pub(crate) id_type: Option<i64>,
    pub(crate) index: Option<i64>,
    pub(crate) name: &'a [u8],
    pub(crate) xyz: [f64; 3],
}

impl MarkerFields<'_> {
    /// Store an integer field of the marker (`id_type`, `marker_index` or `index`, or an
    /// integer coordinate); false when `slot` is not a marker field.
    #[inline]
    pub(crate) fn int(&mut self, slot: u16, value: i64) -> bool {
        match slot {
            S_ID_TYPE => self.id_type = Some(value),
            S_MARKER_INDEX | S_INDEX => self.index = Some(value),
            _ => return self.float(slot, value as f64),
        }
        true
    }

    /// Store a coordinate of the marker (`translation.x/y/z`); false when `slot` is none.
    #[inline]
    pub(crate) fn float(&mut self, slot: u16, value: f64) -> bool {
        match slot {
            S_X => self.xyz[0] = value,
            S_Y => self.xyz[1] = value,
            S_Z => self.xyz[2] = value,
            _ => return false,
        }
        true
    }
}

// Slots shared by the Markers and RigidBodies plans.
pub(crate) const S_SEC: u16 = 0;
pub(crate) const S_NSEC: u16 = 1;
pub(crate) const S_FRAME: u16 = 2;
pub(crate) const S_MARKERS: u16 = 3;
pub(crate) const S_ID_TYPE: u16 = 4;
pub(crate) const S_MARKER_INDEX: u16 = 5;
pub(crate) const S_NAME: u16 = 6;
pub(crate) const S_INDEX: u16 = 7;
pub(crate) const S_X: u16 = 8;
pub(crate) const S_Y: u16 = 9;
pub(crate) const S_Z: u16 = 10;
pub(crate) const S_BODIES: u16 = 11;
pub(crate) const S_BODY_NAME: u16 = 12;
pub(crate) const S_PX: u16 = 13;
pub(crate) const S_PY: u16 = 14;
pub(crate) const S_PZ: u16 = 15;
pub(crate) const S_QX: u16 = 16;
pub(crate) const S_QY: u16 = 17;
pub(crate) const S_QZ: u16 = 18;
pub(crate) const S_QW: u16 = 19;

pub(crate) fn marker_wants(prefix: &str) -> Vec<(String, u16)> {
    [
        ("id_type", S_ID_TYPE),
        ("marker_index", S_MARKER_INDEX),
        ("marker_name", S_NAME),
        ("index", S_INDEX),
        ("translation.x", S_X),
        ("translation.y", S_Y),
        ("translation.z", S_Z),
    ]
    .iter()
    .map(|(p, s)| (format!("{prefix}{p}"), *s))
    .collect()
}

pub(crate) fn layout_of(plan: &Plan, prefix: &str) -> &'static str {
    let has = |p: &str| plan.has(&format!("{prefix}{p}"));
    if has("marker_name") && has("marker_index") {
        "current"
    } else if has("index") {
        "old (int64 index)"
    } else {
        "oldest (translation only)"
    }
}

/// Compile the plan of a marker-bearing message: `header.stamp`, `frame_number`, the
/// message's own `fields`, then the marker fields under `markers` (e.g. `markers[].`);
/// returns the plan and the `Marker` layout it found.
pub(crate) fn marker_plan(
    ty: &CompiledType,
    fields: &[(&str, u16)],
    markers: &str,
) -> (Plan, &'static str) {
    let mut wants: Vec<(String, u16)> = [
        ("header.stamp.sec", S_SEC),
        ("header.stamp.nanosec", S_NSEC),
        ("frame_number", S_FRAME),
    ]
    .iter()
    .chain(fields)
    .map(|(p, s)| (p.to_string(), *s))
    .collect();
    wants.extend(marker_wants(markers));
    let w: Vec<(&str, u16)> = wants.iter().map(|(p, s)| (p.as_str(), *s)).collect();
    let plan = Plan::compile(ty, &w);
    let layout = layout_of(&plan, markers);
    (plan, layout)
}
