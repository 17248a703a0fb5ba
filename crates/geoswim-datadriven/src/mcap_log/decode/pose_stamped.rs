//! Decoder of `geometry_msgs/msg/PoseStamped`: one pose track per topic.

use super::{pose_of, stamp_of};
use crate::cdr::{self, CompiledType};
use crate::mcap_log::PoseTrack;

/// Decode one PoseStamped message and append its sample to `track`.
pub(crate) fn decode(
    ty: &CompiledType,
    data: &[u8],
    track: &mut PoseTrack,
) -> std::result::Result<(), String> {
    let v = cdr::decode_value(ty, data).map_err(|e| e.to_string())?;
    let (p, q) = pose_of(&v, "pose.position", "pose.orientation");
    track.stamps_ns.push(stamp_of(&v, "header.stamp"));
    track.positions.push(p);
    track.orientations_xyzw.push(q);
    Ok(())
}
