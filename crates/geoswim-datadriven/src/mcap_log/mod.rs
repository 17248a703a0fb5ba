//! Reading ROS 2 MCAP motion-capture logs, and writing the geoswim log (docs/interfaces.md §5).
//!
//! [`read_log`] reads any MCAP file (chunks compressed with zstd, lz4 or not at all, with
//! or without a summary) by a linear scan of its records, and decodes the channels whose
//! schema encoding is `ros2msg` and message encoding `cdr`:
//!
//! | schema | goes to |
//! |---|---|
//! | `mocap4r2_msgs/msg/Markers` (all three historical `Marker` layouts) | [`Recording::markers`] |
//! | `mocap4r2_msgs/msg/RigidBodies` | markers `<body>:<marker>`, and [`Recording::poses`] |
//! | `sensor_msgs/msg/PointCloud2` (x, y, z as FLOAT32 or FLOAT64) | markers `p0…`, unlabelled |
//! | `geometry_msgs/msg/PoseStamped` (track = topic), `tf2_msgs/msg/TFMessage` (track = child frame) | [`Recording::poses`] |
//! | `geoswim_msgs/msg/SwimmerState` | [`Recording::states`] |
//!
//! Every other channel is listed in [`Recording::channels`] and otherwise ignored. Time is
//! always the message's `header.stamp`, not the MCAP log time.
//!
//! A file that ends early (no footer, a record cut short) is an error naming the file
//! and byte offset, even when the records before the cut are intact.
//!
//! [`write_log`] writes the geoswim log: profile `ros2`, `/mocap/markers`
//! (`mocap4r2_msgs/msg/Markers`, current layout, `id_type = USE_BOTH`, `marker_index` = column,
//! `marker_name` = label, only visible markers), `/geoswim/state`, and the metadata
//! records `geoswim.rig` and `geoswim`. NaN policy: a point that is NaN in all three
//! coordinates is "not seen" and is left out of its frame; a point that is partly NaN or
//! infinite is refused with an error.
//!
//! Layout (one idea per file): this module holds the public types and re-exports;
//! `read.rs` is the record scan (chunks, schemas, channels, dispatch to a decoder per
//! channel, the final [`Recording`]); `decode/` holds one file per message decoder
//! (`markers`, `rigid_bodies`, `point_cloud`, `pose_stamped`, `tf`, `state`) plus the
//! marker accumulator shared by the marker-bearing ones (`decode/accumulate.rs`);
//! `write.rs` is the geoswim log writer.

use std::collections::BTreeMap;

use crate::markers::MarkerTrajectories;
use crate::rig::Rig;
use crate::state::SwimmerState;

mod decode;
mod read;
mod write;

pub use read::{read_log, read_log_bytes};
pub use write::{
    GeoswimLogOut, LogCompression, LogWriteOptions, MARKERS_SCHEMA_TEXT, OFFERED_QOS_PROFILES,
    swimmer_state_schema_text, write_log, write_log_bytes,
};

/// Name of the free-form metadata record geoswim writes (provenance, units, …).
pub const GEOSWIM_METADATA_NAME: &str = "geoswim";

/// The topic geoswim writes markers to, and prefers when reading.
pub const MARKERS_TOPIC: &str = "/mocap/markers";

/// The topic geoswim writes swimmer states to.
pub const STATE_TOPIC: &str = "/geoswim/state";

/// A rigid-body pose track (one per PoseStamped topic, TF child frame or rigid body).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PoseTrack {
    /// Track name: the topic (PoseStamped), the child frame (TF) or the rigid body name.
    pub name: String,
    /// `header.stamp` of each sample, nanoseconds.
    pub stamps_ns: Vec<i64>,
    /// Position of each sample, metres.
    pub positions: Vec<[f64; 3]>,
    /// Orientation quaternion of each sample, `[x, y, z, w]`.
    pub orientations_xyzw: Vec<[f64; 4]>,
}

/// One channel of the file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ChannelSummary {
    /// Topic.
    pub topic: String,
    /// Schema name as written (`pkg/msg/Type`), empty when the channel has no schema.
    pub schema_name: String,
    /// Schema encoding (`ros2msg`, …).
    pub schema_encoding: String,
    /// Message encoding (`cdr`, …).
    pub message_encoding: String,
    /// Number of messages actually found in the data section.
    pub message_count: u64,
}

/// Everything geoswim reads from one MCAP file.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Recording {
    /// Marker trajectories from the preferred marker channel (`/mocap/markers`, else the
    /// first channel with markers); `None` when the file has no markers.
    pub markers: Option<MarkerTrajectories>,
    /// Pose tracks (PoseStamped, TFMessage, RigidBodies).
    pub poses: Vec<PoseTrack>,
    /// The `geoswim.rig` metadata record, when present.
    pub rig: Option<Rig>,
    /// `/geoswim/state` messages (any `geoswim_msgs/msg/SwimmerState` channel).
    pub states: Vec<SwimmerState>,
    /// Every metadata record, by name (a later record of the same name adds to / replaces keys).
    pub metadata: BTreeMap<String, BTreeMap<String, String>>,
    /// Every channel, in the order of their first Channel record.
    pub channels: Vec<ChannelSummary>,
}

impl Recording {
    /// Why this recording gives no markers, for an error message: a ROS 1 file
    /// (`ros1` message encoding: not supported), a bag of TF transforms or poses only
    /// (`geoswim` builds shape from markers), or simply no marker channel; the
    /// channels are listed.
    pub fn why_no_markers(&self) -> String {
        let channels: Vec<String> = self
            .channels
            .iter()
            .map(|c| format!("{} [{}]", c.topic, c.schema_name))
            .collect();
        let listing = if channels.is_empty() {
            "no channels".to_string()
        } else {
            format!("channels: {}", channels.join(", "))
        };
        if self
            .channels
            .iter()
            .any(|c| c.message_encoding == "ros1" || c.schema_encoding == "ros1msg")
        {
            return format!(
                "ROS 1 encoding is not supported: this MCAP holds ROS 1 messages \
                 (message encoding ros1); geoswim reads ROS 2 CDR — convert the bag to ROS 2 \
                 first ({listing})"
            );
        }
        let pose_schema = |c: &ChannelSummary| {
            c.schema_name.ends_with("TFMessage") || c.schema_name.ends_with("PoseStamped")
        };
        if !self.poses.is_empty() {
            let tf_only = self
                .channels
                .iter()
                .filter(|c| c.message_count > 0 && pose_schema(c))
                .all(|c| c.schema_name.ends_with("TFMessage"));
            return format!(
                "this bag holds only {} ({} tracks: {}) and no marker channel: geoswim \
                 measures shape from markers (mocap4r2_msgs/msg/Markers, RigidBodies or \
                 sensor_msgs/msg/PointCloud2); pose-only import is not supported yet \
                 ({listing})",
                if tf_only { "TF transforms" } else { "poses" },
                self.poses.len(),
                self.poses
                    .iter()
                    .take(6)
                    .map(|p| p.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
        }
        format!("no marker channel ({listing})")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cdr::CompiledType;
    use crate::ros2msg;

    #[test]
    fn schema_texts_parse() {
        for (name, text) in [
            ("mocap4r2_msgs/msg/Markers", MARKERS_SCHEMA_TEXT.to_string()),
            ("geoswim_msgs/msg/SwimmerState", swimmer_state_schema_text()),
        ] {
            let s = ros2msg::parse_schema(name, &text).expect("parses");
            CompiledType::compile(&s).expect("compiles");
        }
    }
}
