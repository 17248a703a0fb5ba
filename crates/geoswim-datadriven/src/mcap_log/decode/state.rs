//! Decoder of `geoswim_msgs/msg/SwimmerState`.

use super::{floats, stamp_of};
use crate::cdr::{self, CompiledType, Value};
use crate::state::SwimmerState;

/// Decode one SwimmerState message.
pub(crate) fn decode(ty: &CompiledType, data: &[u8]) -> std::result::Result<SwimmerState, String> {
    let v = cdr::decode_value(ty, data).map_err(|e| e.to_string())?;
    state_of(&v)
}

fn state_of(v: &Value) -> std::result::Result<SwimmerState, String> {
    let three = |p: &str| -> std::result::Result<[f64; 3], String> {
        let f = floats(v, p);
        <[f64; 3]>::try_from(f.as_slice())
            .map_err(|_| format!("'{p}' has {} values, not 3", f.len()))
    };
    let int = |p: &str| v.get(p).and_then(Value::as_i64).unwrap_or(0);
    Ok(SwimmerState {
        stamp_ns: stamp_of(v, "header.stamp"),
        frame_number: int("frame_number") as u32,
        pose: three("pose")?,
        body_velocity: three("body_velocity")?,
        shape: floats(v, "shape"),
        shape_velocity: floats(v, "shape_velocity"),
        arc_length: floats(v, "arc_length"),
        gait_phase: v
            .get("gait_phase")
            .and_then(Value::as_f64)
            .unwrap_or(f64::NAN) as f32,
        gait_id: int("gait_id") as u16,
        quality: int("quality") as u8,
    })
}
