//! Decoder of `tf2_msgs/msg/TFMessage`: one pose track per child frame.

use std::collections::BTreeMap;

use super::{pose_of, stamp_of};
use crate::cdr::{self, CompiledType, Value};
use crate::mcap_log::PoseTrack;

/// Decode one TFMessage and append each transform to the track of its child frame.
pub(crate) fn decode(
    ty: &CompiledType,
    data: &[u8],
    tf: &mut BTreeMap<String, PoseTrack>,
) -> std::result::Result<(), String> {
    let v = cdr::decode_value(ty, data).map_err(|e| e.to_string())?;
    for t in v
        .get("transforms")
        .and_then(Value::as_array)
        .unwrap_or_default()
    {
        let name = t
            .get("child_frame_id")
            .and_then(Value::as_str)
            .unwrap_or("")
            .to_string();
        let (p, q) = pose_of(t, "transform.translation", "transform.rotation");
        let track = tf.entry(name.clone()).or_insert_with(|| PoseTrack {
            name,
            ..Default::default()
        });
        track.stamps_ns.push(stamp_of(t, "header.stamp"));
        track.positions.push(p);
        track.orientations_xyzw.push(q);
    }
    Ok(())
}
