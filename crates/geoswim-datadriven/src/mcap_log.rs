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

use std::collections::{BTreeMap, HashMap};
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::cdr::{self, CompiledType, FieldKind, Plan, Sink, Value};
use crate::error::{Error, Result};
use crate::markers::{MarkerTrajectories, Provenance};
use crate::rig::{RIG_METADATA_NAME, Rig};
use crate::ros2msg::{self, Primitive};
use crate::state::{SWIMMER_STATE_MSG, SwimmerState};

/// MCAP magic bytes.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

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

// ---------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------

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

/// Read an MCAP file. See the [module documentation](self).
pub fn read_log(path: &Path) -> Result<Recording> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    read_log_bytes(&bytes, path)
}

/// Read an MCAP file already in memory; `name` is used in error messages and provenance.
pub fn read_log_bytes(bytes: &[u8], name: &Path) -> Result<Recording> {
    let mut scan = Scan::new(name);
    scan.run(bytes)?;
    scan.finish()
}

struct SchemaRec {
    name: String,
    encoding: String,
    data: Vec<u8>,
}

struct ChanState {
    topic: String,
    schema_id: u16,
    message_encoding: String,
    count: u64,
    decoder: Option<Decoder>,
}

enum Decoder {
    Ignore,
    Markers(Box<MarkersDec>),
    RigidBodies(Box<RigidBodiesDec>),
    Cloud(Arc<CompiledType>, Box<MarkerAcc>),
    PoseStamped(Arc<CompiledType>, PoseTrack),
    Tf(Arc<CompiledType>),
    State(Arc<CompiledType>),
}

struct Scan<'p> {
    path: &'p Path,
    schemas: HashMap<u16, SchemaRec>,
    channels: HashMap<u16, ChanState>,
    order: Vec<u16>,
    metadata: BTreeMap<String, BTreeMap<String, String>>,
    tf: BTreeMap<String, PoseTrack>,
    states: Vec<SwimmerState>,
}

fn le_u64(b: &[u8]) -> u64 {
    let mut a = [0u8; 8];
    a.copy_from_slice(&b[..8]);
    u64::from_le_bytes(a)
}

/// The top-level records the reader parses; every other record is skipped unparsed.
const USED_OPCODES: [u8; 6] = [
    mcap::records::op::FOOTER,
    mcap::records::op::SCHEMA,
    mcap::records::op::CHANNEL,
    mcap::records::op::MESSAGE,
    mcap::records::op::CHUNK,
    mcap::records::op::METADATA,
];

/// Largest chunk (uncompressed) the reader accepts: guards against absurd sizes in damaged files.
fn chunk_limit(compressed: u64) -> u64 {
    compressed.saturating_mul(4096).clamp(64 << 20, 16 << 30)
}

impl<'p> Scan<'p> {
    fn new(path: &'p Path) -> Self {
        Scan {
            path,
            schemas: HashMap::new(),
            channels: HashMap::new(),
            order: Vec::new(),
            metadata: BTreeMap::new(),
            tf: BTreeMap::new(),
            states: Vec::new(),
        }
    }

    fn fmt_err(&self, position: impl Into<String>, message: impl Into<String>) -> Error {
        Error::format(self.path, position, message)
    }

    fn run(&mut self, bytes: &[u8]) -> Result<()> {
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(self.fmt_err(
                "byte 0",
                "not an MCAP file (the 8 magic bytes \\x89MCAP0\\r\\n are missing)",
            ));
        }
        let mut off = MAGIC.len();
        loop {
            let left = bytes.len() - off;
            if left == 0 {
                return Err(self.fmt_err(
                    format!("byte {off}"),
                    "the file ends without a footer record (truncated?)",
                ));
            }
            if left < 9 {
                return Err(self.fmt_err(
                    format!("byte {off}"),
                    format!("truncated: a record header needs 9 bytes, the file has {left} left"),
                ));
            }
            let op = bytes[off];
            let len = le_u64(&bytes[off + 1..off + 9]);
            let start = off + 9;
            if len > (bytes.len() - start) as u64 {
                return Err(self.fmt_err(
                    format!("byte {off}"),
                    format!(
                        "truncated: the record (opcode 0x{op:02x}) declares {len} bytes, the file has {} left",
                        bytes.len() - start
                    ),
                ));
            }
            let end = start + len as usize;
            let body = &bytes[start..end];
            if !USED_OPCODES.contains(&op) {
                off = end;
                continue;
            }
            let record = mcap::parse_record(op, body).map_err(|e| {
                self.fmt_err(
                    format!("byte {off}"),
                    format!("bad record (opcode 0x{op:02x}): {e}"),
                )
            })?;
            match record {
                mcap::records::Record::Footer(_) => {
                    if &bytes[end..] != MAGIC {
                        return Err(self.fmt_err(
                            format!("byte {end}"),
                            "the footer is not followed by the closing magic bytes (truncated or trailing data)",
                        ));
                    }
                    return Ok(());
                }
                mcap::records::Record::Chunk { header, .. } => {
                    let pos = format!("chunk at byte {off}");
                    let limit = chunk_limit(header.compressed_size);
                    if header.uncompressed_size > limit
                        || (header.compression.is_empty()
                            && header.uncompressed_size != header.compressed_size)
                    {
                        return Err(self.fmt_err(
                            pos,
                            format!(
                                "implausible chunk sizes ({} bytes compressed with '{}', {} uncompressed)",
                                header.compressed_size,
                                header.compression,
                                header.uncompressed_size
                            ),
                        ));
                    }
                    self.chunk(&bytes[off..end], limit as usize, &pos)?;
                }
                rec => self.handle(rec, &|| format!("byte {off}"))?,
            }
            off = end;
        }
    }

    /// Read the records of one chunk (`record` = opcode, length and body of the Chunk
    /// record). The chunk is decompressed and its CRC checked before any record is used.
    fn chunk(&mut self, record: &[u8], limit: usize, pos: &str) -> Result<()> {
        use mcap::sans_io::{LinearReadEvent, LinearReader, LinearReaderOptions};
        let mut reader = LinearReader::new_with_options(
            LinearReaderOptions::default()
                .with_skip_start_magic(true)
                .with_skip_end_magic(true)
                .with_prevalidate_chunk_crcs(true)
                .with_record_length_limit(limit),
        );
        let mut input = record;
        let mut k = 0usize;
        while let Some(event) = reader.next_event() {
            match event {
                Ok(LinearReadEvent::ReadRequest(need)) => {
                    let n = need.min(input.len());
                    reader.insert(n).copy_from_slice(&input[..n]);
                    reader.notify_read(n);
                    input = &input[n..];
                }
                Ok(LinearReadEvent::Record { data, opcode }) => {
                    let here = || format!("record {k} of the {pos}");
                    if matches!(
                        opcode,
                        mcap::records::op::SCHEMA
                            | mcap::records::op::CHANNEL
                            | mcap::records::op::MESSAGE
                    ) {
                        let rec = mcap::parse_record(opcode, data).map_err(|e| {
                            self.fmt_err(here(), format!("bad record (opcode 0x{opcode:02x}): {e}"))
                        })?;
                        self.handle(rec, &here)?;
                    }
                    k += 1;
                }
                Err(e) => {
                    return Err(self.fmt_err(format!("record {k} of the {pos}"), e.to_string()));
                }
            }
        }
        Ok(())
    }

    fn handle(&mut self, rec: mcap::records::Record<'_>, pos: &dyn Fn() -> String) -> Result<()> {
        use mcap::records::Record;
        match rec {
            Record::Schema { header, data } => {
                self.schemas.entry(header.id).or_insert(SchemaRec {
                    name: header.name,
                    encoding: header.encoding,
                    data: data.into_owned(),
                });
            }
            Record::Channel(c) => {
                if c.schema_id != 0 && !self.schemas.contains_key(&c.schema_id) {
                    return Err(self.fmt_err(
                        pos(),
                        format!(
                            "channel '{}' refers to schema {} which has no Schema record before it",
                            c.topic, c.schema_id
                        ),
                    ));
                }
                if !self.channels.contains_key(&c.id) {
                    self.order.push(c.id);
                    self.channels.insert(
                        c.id,
                        ChanState {
                            topic: c.topic,
                            schema_id: c.schema_id,
                            message_encoding: c.message_encoding,
                            count: 0,
                            decoder: None,
                        },
                    );
                }
            }
            Record::Message { header, data } => self.message(header, &data, pos)?,
            Record::Metadata(m) => {
                self.metadata.entry(m.name).or_default().extend(m.metadata);
            }
            _ => {}
        }
        Ok(())
    }

    fn make_decoder(&self, ch: &ChanState) -> Result<Decoder> {
        let Some(schema) = self.schemas.get(&ch.schema_id) else {
            return Ok(Decoder::Ignore);
        };
        let serr = |message: String| Error::Schema {
            path: self.path.to_path_buf(),
            channel: ch.topic.clone(),
            schema: schema.name.clone(),
            message,
        };
        if schema.encoding != "ros2msg" || ch.message_encoding != "cdr" {
            return Ok(Decoder::Ignore);
        }
        let norm = ros2msg::normalize_type_name(schema.name.trim(), "");
        let known = [
            "mocap4r2_msgs/Markers",
            "mocap4r2_msgs/RigidBodies",
            "sensor_msgs/PointCloud2",
            "geometry_msgs/PoseStamped",
            "tf2_msgs/TFMessage",
            "geoswim_msgs/SwimmerState",
        ];
        if !known.contains(&norm.as_str()) {
            return Ok(Decoder::Ignore);
        }
        let text = String::from_utf8_lossy(&schema.data);
        let parsed = ros2msg::parse_schema(&schema.name, &text).map_err(|e| serr(e.message))?;
        let ty = CompiledType::compile(&parsed).map_err(|e| serr(e.message))?;
        let need = |paths: &[&str]| -> Result<()> {
            for p in paths {
                match ty.field_at(p) {
                    Some(f) if !matches!(f.kind, FieldKind::Primitive(Primitive::WString)) => {}
                    _ => {
                        return Err(serr(format!(
                            "the schema has no field '{p}', which geoswim needs"
                        )));
                    }
                }
            }
            Ok(())
        };
        Ok(match norm.as_str() {
            "mocap4r2_msgs/Markers" => {
                need(&[
                    "header.stamp.sec",
                    "header.stamp.nanosec",
                    "markers",
                    "markers[].translation.x",
                    "markers[].translation.y",
                    "markers[].translation.z",
                ])?;
                Decoder::Markers(Box::new(MarkersDec::new(&ty)))
            }
            "mocap4r2_msgs/RigidBodies" => {
                need(&[
                    "header.stamp.sec",
                    "header.stamp.nanosec",
                    "rigidbodies",
                    "rigidbodies[].rigid_body_name",
                    "rigidbodies[].markers",
                    "rigidbodies[].markers[].translation.x",
                    "rigidbodies[].markers[].translation.y",
                    "rigidbodies[].markers[].translation.z",
                    "rigidbodies[].pose.position.x",
                    "rigidbodies[].pose.orientation.w",
                ])?;
                Decoder::RigidBodies(Box::new(RigidBodiesDec::new(&ty)))
            }
            "sensor_msgs/PointCloud2" => {
                need(&[
                    "header.stamp.sec",
                    "header.stamp.nanosec",
                    "height",
                    "width",
                    "fields[].name",
                    "fields[].offset",
                    "fields[].datatype",
                    "is_bigendian",
                    "point_step",
                    "row_step",
                    "data",
                ])?;
                let mut acc = MarkerAcc::new("PointCloud2");
                acc.labels_stable = false;
                Decoder::Cloud(ty, Box::new(acc))
            }
            "geometry_msgs/PoseStamped" => {
                need(&[
                    "header.stamp.sec",
                    "header.stamp.nanosec",
                    "pose.position.x",
                    "pose.position.y",
                    "pose.position.z",
                    "pose.orientation.x",
                    "pose.orientation.y",
                    "pose.orientation.z",
                    "pose.orientation.w",
                ])?;
                Decoder::PoseStamped(
                    ty,
                    PoseTrack {
                        name: ch.topic.clone(),
                        ..Default::default()
                    },
                )
            }
            "tf2_msgs/TFMessage" => {
                need(&[
                    "transforms[].header.stamp.sec",
                    "transforms[].header.stamp.nanosec",
                    "transforms[].child_frame_id",
                    "transforms[].transform.translation.x",
                    "transforms[].transform.rotation.w",
                ])?;
                Decoder::Tf(ty)
            }
            _ => {
                need(&[
                    "header.stamp.sec",
                    "header.stamp.nanosec",
                    "frame_number",
                    "pose",
                    "body_velocity",
                    "shape",
                    "shape_velocity",
                    "arc_length",
                    "gait_phase",
                    "gait_id",
                    "quality",
                ])?;
                Decoder::State(ty)
            }
        })
    }

    fn message(
        &mut self,
        header: mcap::records::MessageHeader,
        data: &[u8],
        pos: &dyn Fn() -> String,
    ) -> Result<()> {
        let Some(ch) = self.channels.get(&header.channel_id) else {
            return Err(self.fmt_err(
                pos(),
                format!(
                    "a message refers to channel {} which has no Channel record before it",
                    header.channel_id
                ),
            ));
        };
        let decoder = match ch.decoder {
            Some(_) => None,
            None => Some(self.make_decoder(ch)?),
        };
        let path = self.path;
        let Some(ch) = self.channels.get_mut(&header.channel_id) else {
            return Ok(());
        };
        if let Some(d) = decoder {
            ch.decoder = Some(d);
        }
        ch.count += 1;
        let topic = &ch.topic;
        let msg_err = |e: String| {
            Error::format(
                path,
                format!(
                    "{}, message on '{topic}' (log_time {} ns)",
                    pos(),
                    header.log_time
                ),
                e,
            )
        };
        let tf = &mut self.tf;
        let states = &mut self.states;
        match ch.decoder.as_mut() {
            None | Some(Decoder::Ignore) => {}
            Some(Decoder::Markers(d)) => d.decode(data).map_err(msg_err)?,
            Some(Decoder::RigidBodies(d)) => d.decode(data).map_err(msg_err)?,
            Some(Decoder::Cloud(ty, acc)) => {
                decode_cloud(ty, data, acc).map_err(msg_err)?;
            }
            Some(Decoder::PoseStamped(ty, track)) => {
                let v = cdr::decode_value(ty, data).map_err(|e| msg_err(e.to_string()))?;
                let (p, q) = pose_of(&v, "pose.position", "pose.orientation");
                track.stamps_ns.push(stamp_of(&v, "header.stamp"));
                track.positions.push(p);
                track.orientations_xyzw.push(q);
            }
            Some(Decoder::Tf(ty)) => {
                let v = cdr::decode_value(ty, data).map_err(|e| msg_err(e.to_string()))?;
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
            }
            Some(Decoder::State(ty)) => {
                let v = cdr::decode_value(ty, data).map_err(|e| msg_err(e.to_string()))?;
                states.push(state_of(&v).map_err(msg_err)?);
            }
        }
        Ok(())
    }

    fn finish(mut self) -> Result<Recording> {
        let mut rec = Recording {
            metadata: std::mem::take(&mut self.metadata),
            ..Default::default()
        };
        if let Some(m) = rec.metadata.get(RIG_METADATA_NAME) {
            rec.rig = Some(Rig::from_metadata(m)?);
        }
        let geoswim_meta = rec
            .metadata
            .get(GEOSWIM_METADATA_NAME)
            .cloned()
            .unwrap_or_default();
        // Marker-bearing channels with data, in channel order.
        let mut candidates: Vec<(String, String, MarkerAcc)> = Vec::new();
        for id in &self.order {
            let Some(ch) = self.channels.get_mut(id) else {
                continue;
            };
            let schema = self.schemas.get(&ch.schema_id);
            rec.channels.push(ChannelSummary {
                topic: ch.topic.clone(),
                schema_name: schema.map(|s| s.name.clone()).unwrap_or_default(),
                schema_encoding: schema.map(|s| s.encoding.clone()).unwrap_or_default(),
                message_encoding: ch.message_encoding.clone(),
                message_count: ch.count,
            });
            let schema_name = schema.map(|s| s.name.clone()).unwrap_or_default();
            match ch.decoder.take() {
                Some(Decoder::Markers(d)) => {
                    candidates.push((ch.topic.clone(), schema_name, d.acc))
                }
                Some(Decoder::RigidBodies(d)) => {
                    let d = *d;
                    rec.poses.extend(d.poses.into_values());
                    candidates.push((ch.topic.clone(), schema_name, d.acc));
                }
                Some(Decoder::Cloud(_, acc)) => {
                    candidates.push((ch.topic.clone(), schema_name, *acc))
                }
                Some(Decoder::PoseStamped(_, track)) => rec.poses.push(track),
                _ => {}
            }
        }
        rec.poses.extend(std::mem::take(&mut self.tf).into_values());
        rec.states = std::mem::take(&mut self.states);
        candidates.retain(|c| !c.2.frames.is_empty());
        let chosen = candidates
            .iter()
            .position(|c| c.0 == MARKERS_TOPIC)
            .or(if candidates.is_empty() { None } else { Some(0) });
        if let Some(i) = chosen {
            let (topic, schema, acc) = candidates.swap_remove(i);
            rec.markers = Some(acc.build(self.path, &topic, &schema, &geoswim_meta)?);
        }
        Ok(rec)
    }
}

fn stamp_of(v: &Value, path: &str) -> i64 {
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

fn pose_of(v: &Value, pos: &str, rot: &str) -> ([f64; 3], [f64; 4]) {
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

fn floats(v: &Value, path: &str) -> Vec<f64> {
    v.get(path)
        .and_then(Value::as_array)
        .map(|a| a.iter().filter_map(Value::as_f64).collect())
        .unwrap_or_default()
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

// ----- marker accumulation ------------------------------------------------------------

struct FrameAcc {
    stamp: i64,
    frame_number: u64,
    points: Vec<(usize, [f64; 3])>,
}

struct MarkerAcc {
    layout: &'static str,
    labels: Vec<String>,
    index: HashMap<Vec<u8>, usize>,
    /// For USE_BOTH markers: the marker_index each column was given (None if not consistent).
    col_index: Vec<Option<i64>>,
    all_use_both: bool,
    labels_stable: bool,
    frames: Vec<FrameAcc>,
    scratch: Vec<u8>,
}

const USE_NAME: i64 = 0;
const USE_BOTH: i64 = 2;

impl MarkerAcc {
    fn new(layout: &'static str) -> Self {
        MarkerAcc {
            layout,
            labels: Vec::new(),
            index: HashMap::new(),
            col_index: Vec::new(),
            all_use_both: true,
            labels_stable: true,
            frames: Vec::new(),
            scratch: Vec::new(),
        }
    }

    fn column(&mut self, label: &[u8]) -> usize {
        if let Some(&c) = self.index.get(label) {
            return c;
        }
        let c = self.labels.len();
        self.labels
            .push(String::from_utf8_lossy(label).into_owned());
        self.index.insert(label.to_vec(), c);
        self.col_index.push(None);
        c
    }

    /// Resolve one marker's label (with an optional `<prefix>:`) to its column.
    fn marker(
        &mut self,
        prefix: Option<&[u8]>,
        m: &MarkerFields<'_>,
        position_in_array: usize,
    ) -> usize {
        let named = !m.name.is_empty()
            && match m.id_type {
                Some(t) => t == USE_NAME || t == USE_BOTH,
                None => true,
            };
        let mut label = std::mem::take(&mut self.scratch);
        label.clear();
        if let Some(p) = prefix {
            label.extend_from_slice(p);
            label.push(b':');
        }
        if named {
            label.extend_from_slice(m.name);
        } else {
            self.labels_stable = false;
            let n = m.index.unwrap_or(position_in_array as i64);
            let _ = write!(&mut label, "idx:{n}");
        }
        let c = self.column(&label);
        self.scratch = label;
        if m.id_type == Some(USE_BOTH) && named {
            match (self.col_index[c], m.index) {
                (None, Some(i)) => self.col_index[c] = Some(i),
                (Some(a), Some(b)) if a == b => {}
                _ => self.all_use_both = false,
            }
        } else {
            self.all_use_both = false;
        }
        c
    }

    fn build(
        mut self,
        path: &Path,
        topic: &str,
        schema: &str,
        geoswim_meta: &BTreeMap<String, String>,
    ) -> Result<MarkerTrajectories> {
        let n_seen = self.labels.len();
        // Column order: the geoswim writer's label list, else USE_BOTH indices, else first seen.
        let mut order: Vec<usize> = (0..n_seen).collect();
        let mut labels = self.labels.clone();
        let listed: Option<Vec<String>> = if topic == MARKERS_TOPIC {
            geoswim_meta
                .get("marker_labels")
                .and_then(|s| serde_json::from_str(s).ok())
        } else {
            None
        };
        let mut remap: Vec<usize> = (0..n_seen).collect();
        if let Some(list) = listed.filter(|l: &Vec<String>| {
            let set: std::collections::HashSet<&String> = l.iter().collect();
            set.len() == l.len() && self.labels.iter().all(|x| set.contains(x))
        }) {
            for (c, l) in self.labels.iter().enumerate() {
                remap[c] = list.iter().position(|x| x == l).unwrap_or(c);
            }
            labels = list;
        } else if self.all_use_both && self.col_index.iter().all(Option::is_some) {
            let mut idx: Vec<i64> = self.col_index.iter().map(|i| i.unwrap_or(0)).collect();
            order.sort_by_key(|&c| idx[c]);
            idx.dedup();
            for (new, &old) in order.iter().enumerate() {
                remap[old] = new;
            }
            labels = order.iter().map(|&c| self.labels[c].clone()).collect();
        }
        let n = labels.len();
        self.frames.sort_by_key(|f| f.stamp);
        let mut out = MarkerTrajectories::new(labels);
        out.labels_stable = self.labels_stable;
        let mut i = 0;
        while i < self.frames.len() {
            let stamp = self.frames[i].stamp;
            let frame_number = self.frames[i].frame_number;
            let mut row = vec![[f64::NAN; 3]; n];
            let mut filled = vec![false; n];
            while i < self.frames.len() && self.frames[i].stamp == stamp {
                for &(c, p) in &self.frames[i].points {
                    let c = remap[c];
                    if filled[c] {
                        return Err(Error::format(
                            path,
                            format!("channel '{topic}', stamp {stamp} ns"),
                            format!("marker '{}' appears twice in the same frame", out.labels[c]),
                        ));
                    }
                    filled[c] = true;
                    row[c] = p;
                }
                i += 1;
            }
            out.push_frame(stamp, frame_number, &row)?;
        }
        out.nominal_rate_hz = geoswim_meta
            .get("capture_rate_hz")
            .and_then(|s| s.parse::<f64>().ok())
            .filter(|r| r.is_finite() && *r > 0.0);
        let mut details = BTreeMap::new();
        details.insert("mcap.topic".to_string(), topic.to_string());
        details.insert("mcap.schema".to_string(), schema.to_string());
        details.insert("mcap.marker_layout".to_string(), self.layout.to_string());
        for (k, v) in geoswim_meta {
            details.insert(format!("geoswim.{k}"), v.clone());
        }
        out.provenance = Provenance {
            source_format: "mcap".into(),
            source_file: path.display().to_string(),
            source_units: "m".into(),
            up_axis: geoswim_meta
                .get("up_axis_source")
                .cloned()
                .unwrap_or_else(|| "unknown".into()),
            details,
        };
        Ok(out)
    }
}

#[derive(Default, Clone, Copy)]
struct MarkerFields<'a> {
    id_type: Option<i64>,
    index: Option<i64>,
    name: &'a [u8],
    xyz: [f64; 3],
}

// Slots shared by the Markers and RigidBodies plans.
const S_SEC: u16 = 0;
const S_NSEC: u16 = 1;
const S_FRAME: u16 = 2;
const S_MARKERS: u16 = 3;
const S_ID_TYPE: u16 = 4;
const S_MARKER_INDEX: u16 = 5;
const S_NAME: u16 = 6;
const S_INDEX: u16 = 7;
const S_X: u16 = 8;
const S_Y: u16 = 9;
const S_Z: u16 = 10;
const S_BODIES: u16 = 11;
const S_BODY_NAME: u16 = 12;
const S_PX: u16 = 13;
const S_PY: u16 = 14;
const S_PZ: u16 = 15;
const S_QX: u16 = 16;
const S_QY: u16 = 17;
const S_QZ: u16 = 18;
const S_QW: u16 = 19;

fn marker_wants(prefix: &str) -> Vec<(String, u16)> {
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

fn layout_of(plan: &Plan, prefix: &str) -> &'static str {
    let has = |p: &str| plan.has(&format!("{prefix}{p}"));
    if has("marker_name") && has("marker_index") {
        "current"
    } else if has("index") {
        "old (int64 index)"
    } else {
        "oldest (translation only)"
    }
}

/// Fast decoder of `mocap4r2_msgs/msg/Markers`.
struct MarkersDec {
    plan: Plan,
    acc: MarkerAcc,
    frames_seen: u64,
}

struct MarkersSink<'a, 'b> {
    acc: &'b mut MarkerAcc,
    sec: i64,
    nsec: i64,
    frame: Option<i64>,
    cur: MarkerFields<'a>,
    k: usize,
    points: Vec<(usize, [f64; 3])>,
}

impl<'a> Sink<'a> for MarkersSink<'a, '_> {
    #[inline]
    fn int(&mut self, slot: u16, value: i64) {
        match slot {
            S_SEC => self.sec = value,
            S_NSEC => self.nsec = value,
            S_FRAME => self.frame = Some(value),
            S_ID_TYPE => self.cur.id_type = Some(value),
            S_MARKER_INDEX | S_INDEX => self.cur.index = Some(value),
            S_X => self.cur.xyz[0] = value as f64,
            S_Y => self.cur.xyz[1] = value as f64,
            S_Z => self.cur.xyz[2] = value as f64,
            _ => {}
        }
    }
    #[inline]
    fn float(&mut self, slot: u16, value: f64) {
        match slot {
            S_X => self.cur.xyz[0] = value,
            S_Y => self.cur.xyz[1] = value,
            S_Z => self.cur.xyz[2] = value,
            _ => {}
        }
    }
    #[inline]
    fn string(&mut self, slot: u16, value: &'a [u8]) {
        if slot == S_NAME {
            self.cur.name = value;
        }
    }
    fn bytes(&mut self, _slot: u16, _value: &'a [u8]) {}
    fn begin_seq(&mut self, _slot: u16, count: usize) {
        self.points.reserve(count);
        self.k = 0;
        self.cur = MarkerFields::default();
    }
    #[inline]
    fn end_element(&mut self, _slot: u16) {
        let c = self.acc.marker(None, &self.cur, self.k);
        let p = self.cur.xyz;
        if p.iter().all(|v| v.is_finite()) {
            self.points.push((c, p));
        }
        self.k += 1;
        self.cur = MarkerFields::default();
    }
}

impl MarkersDec {
    fn new(ty: &CompiledType) -> Self {
        let mut wants: Vec<(String, u16)> = vec![
            ("header.stamp.sec".into(), S_SEC),
            ("header.stamp.nanosec".into(), S_NSEC),
            ("frame_number".into(), S_FRAME),
            ("markers[]".into(), S_MARKERS),
        ];
        wants.extend(marker_wants("markers[]."));
        let w: Vec<(&str, u16)> = wants.iter().map(|(p, s)| (p.as_str(), *s)).collect();
        let plan = Plan::compile(ty, &w);
        let layout = layout_of(&plan, "markers[].");
        MarkersDec {
            plan,
            acc: MarkerAcc::new(layout),
            frames_seen: 0,
        }
    }

    fn decode(&mut self, data: &[u8]) -> std::result::Result<(), String> {
        let mut sink = MarkersSink {
            acc: &mut self.acc,
            sec: 0,
            nsec: 0,
            frame: None,
            cur: MarkerFields::default(),
            k: 0,
            points: Vec::new(),
        };
        self.plan.run(data, &mut sink).map_err(|e| e.to_string())?;
        let frame = FrameAcc {
            stamp: sink.sec * 1_000_000_000 + sink.nsec,
            frame_number: sink.frame.map(|f| f as u64).unwrap_or(self.frames_seen),
            points: sink.points,
        };
        self.acc.frames.push(frame);
        self.frames_seen += 1;
        Ok(())
    }
}

/// Fast decoder of `mocap4r2_msgs/msg/RigidBodies`.
struct RigidBodiesDec {
    plan: Plan,
    acc: MarkerAcc,
    poses: BTreeMap<String, PoseTrack>,
    frames_seen: u64,
}

/// One rigid body of a message: name, markers (with their array position), pose.
type BodyRow<'a> = (&'a [u8], Vec<(MarkerFields<'a>, usize)>, [f64; 7]);

struct BodiesSink<'a> {
    sec: i64,
    nsec: i64,
    frame: Option<i64>,
    body: &'a [u8],
    cur: MarkerFields<'a>,
    k: usize,
    body_markers: Vec<(MarkerFields<'a>, usize)>,
    pose: [f64; 7],
    /// (body name, markers, pose) per rigid body.
    bodies: Vec<BodyRow<'a>>,
}

impl<'a> Sink<'a> for BodiesSink<'a> {
    fn int(&mut self, slot: u16, value: i64) {
        match slot {
            S_SEC => self.sec = value,
            S_NSEC => self.nsec = value,
            S_FRAME => self.frame = Some(value),
            S_ID_TYPE => self.cur.id_type = Some(value),
            S_MARKER_INDEX | S_INDEX => self.cur.index = Some(value),
            _ => self.float(slot, value as f64),
        }
    }
    fn float(&mut self, slot: u16, value: f64) {
        match slot {
            S_X => self.cur.xyz[0] = value,
            S_Y => self.cur.xyz[1] = value,
            S_Z => self.cur.xyz[2] = value,
            S_PX..=S_QW => self.pose[(slot - S_PX) as usize] = value,
            _ => {}
        }
    }
    fn string(&mut self, slot: u16, value: &'a [u8]) {
        match slot {
            S_NAME => self.cur.name = value,
            S_BODY_NAME => self.body = value,
            _ => {}
        }
    }
    fn bytes(&mut self, _slot: u16, _value: &'a [u8]) {}
    fn begin_seq(&mut self, slot: u16, _count: usize) {
        if slot == S_MARKERS {
            self.k = 0;
            self.cur = MarkerFields::default();
        }
    }
    fn end_element(&mut self, slot: u16) {
        if slot == S_MARKERS {
            self.body_markers.push((self.cur, self.k));
            self.k += 1;
            self.cur = MarkerFields::default();
        } else if slot == S_BODIES {
            let markers = std::mem::take(&mut self.body_markers);
            self.bodies.push((self.body, markers, self.pose));
            self.body = b"";
            self.pose = [f64::NAN; 7];
        }
    }
}

impl RigidBodiesDec {
    fn new(ty: &CompiledType) -> Self {
        let mut wants: Vec<(String, u16)> = vec![
            ("header.stamp.sec".into(), S_SEC),
            ("header.stamp.nanosec".into(), S_NSEC),
            ("frame_number".into(), S_FRAME),
            ("rigidbodies[]".into(), S_BODIES),
            ("rigidbodies[].rigid_body_name".into(), S_BODY_NAME),
            ("rigidbodies[].markers[]".into(), S_MARKERS),
            ("rigidbodies[].pose.position.x".into(), S_PX),
            ("rigidbodies[].pose.position.y".into(), S_PY),
            ("rigidbodies[].pose.position.z".into(), S_PZ),
            ("rigidbodies[].pose.orientation.x".into(), S_QX),
            ("rigidbodies[].pose.orientation.y".into(), S_QY),
            ("rigidbodies[].pose.orientation.z".into(), S_QZ),
            ("rigidbodies[].pose.orientation.w".into(), S_QW),
        ];
        wants.extend(marker_wants("rigidbodies[].markers[]."));
        let w: Vec<(&str, u16)> = wants.iter().map(|(p, s)| (p.as_str(), *s)).collect();
        let plan = Plan::compile(ty, &w);
        let layout = layout_of(&plan, "rigidbodies[].markers[].");
        RigidBodiesDec {
            plan,
            acc: MarkerAcc::new(layout),
            poses: BTreeMap::new(),
            frames_seen: 0,
        }
    }

    fn decode(&mut self, data: &[u8]) -> std::result::Result<(), String> {
        let mut sink = BodiesSink {
            sec: 0,
            nsec: 0,
            frame: None,
            body: b"",
            cur: MarkerFields::default(),
            k: 0,
            body_markers: Vec::new(),
            pose: [f64::NAN; 7],
            bodies: Vec::new(),
        };
        self.plan.run(data, &mut sink).map_err(|e| e.to_string())?;
        let stamp = sink.sec * 1_000_000_000 + sink.nsec;
        let mut points = Vec::new();
        for (body, markers, pose) in &sink.bodies {
            for (m, k) in markers {
                let c = self.acc.marker(Some(body), m, *k);
                if m.xyz.iter().all(|v| v.is_finite()) {
                    points.push((c, m.xyz));
                }
            }
            let name = String::from_utf8_lossy(body).into_owned();
            let t = self.poses.entry(name.clone()).or_insert_with(|| PoseTrack {
                name,
                ..Default::default()
            });
            t.stamps_ns.push(stamp);
            t.positions.push([pose[0], pose[1], pose[2]]);
            t.orientations_xyzw
                .push([pose[3], pose[4], pose[5], pose[6]]);
        }
        self.acc.frames.push(FrameAcc {
            stamp,
            frame_number: sink.frame.map(|f| f as u64).unwrap_or(self.frames_seen),
            points,
        });
        self.frames_seen += 1;
        Ok(())
    }
}

fn decode_cloud(
    ty: &CompiledType,
    data: &[u8],
    acc: &mut MarkerAcc,
) -> std::result::Result<(), String> {
    let v = cdr::decode_value(ty, data).map_err(|e| e.to_string())?;
    let int = |p: &str| v.get(p).and_then(Value::as_i64).unwrap_or(0);
    let height = int("height").max(0) as usize;
    let width = int("width").max(0) as usize;
    let point_step = int("point_step").max(0) as usize;
    let row_step = int("row_step").max(0) as usize;
    let big = int("is_bigendian") != 0;
    let bytes: &[u8] = match v.get("data") {
        Some(Value::Bytes(b)) => b,
        _ => &[],
    };
    let mut offs = [None; 3];
    for f in v
        .get("fields")
        .and_then(Value::as_array)
        .unwrap_or_default()
    {
        let name = f.get("name").and_then(Value::as_str).unwrap_or("");
        let k = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => continue,
        };
        let off = f.get("offset").and_then(Value::as_i64).unwrap_or(0).max(0) as usize;
        let size = match f.get("datatype").and_then(Value::as_i64) {
            Some(7) => 4,
            Some(8) => 8,
            d => {
                return Err(format!(
                    "PointCloud2 field '{name}' has datatype {d:?}; geoswim reads FLOAT32 (7) or FLOAT64 (8)"
                ));
            }
        };
        offs[k] = Some((off, size));
    }
    let [Some(fx), Some(fy), Some(fz)] = offs else {
        return Err("PointCloud2 message lacks one of the fields x, y, z".into());
    };
    let read = |at: usize, (off, size): (usize, usize)| -> Option<f64> {
        let s = bytes.get(at.checked_add(off)?..at.checked_add(off)?.checked_add(size)?)?;
        Some(if size == 4 {
            let a = [s[0], s[1], s[2], s[3]];
            (if big {
                f32::from_be_bytes(a)
            } else {
                f32::from_le_bytes(a)
            }) as f64
        } else {
            let a = [s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7]];
            if big {
                f64::from_be_bytes(a)
            } else {
                f64::from_le_bytes(a)
            }
        })
    };
    let need = [fx, fy, fz].iter().map(|(o, s)| o + s).max().unwrap_or(0);
    if height > 0 && width > 0 {
        let fits = point_step >= need
            && width
                .checked_mul(point_step)
                .is_some_and(|w| w <= row_step || height == 1)
            && (height - 1)
                .checked_mul(row_step)
                .and_then(|r| r.checked_add(width.checked_mul(point_step)?))
                .is_some_and(|end| end <= bytes.len());
        if !fits {
            return Err(format!(
                "PointCloud2 layout does not fit: height {height}, width {width}, point_step {point_step}, row_step {row_step}, data {} bytes, fields x/y/z need {need} bytes per point",
                bytes.len()
            ));
        }
    }
    let mut points = Vec::new();
    let mut k = 0usize;
    for row in 0..height {
        for col in 0..width {
            let at = row
                .checked_mul(row_step)
                .and_then(|r| col.checked_mul(point_step).and_then(|c| r.checked_add(c)))
                .ok_or("PointCloud2 point offset overflows")?;
            let (Some(x), Some(y), Some(z)) = (read(at, fx), read(at, fy), read(at, fz)) else {
                return Err(format!(
                    "PointCloud2 point (row {row}, column {col}) at data byte {at} lies past the end of data ({} bytes)",
                    bytes.len()
                ));
            };
            if [x, y, z].iter().all(|c| c.is_finite()) {
                let label = format!("p{k}");
                let c = acc.column(label.as_bytes());
                points.push((c, [x, y, z]));
                k += 1;
            }
        }
    }
    acc.all_use_both = false;
    acc.frames.push(FrameAcc {
        stamp: stamp_of(&v, "header.stamp"),
        frame_number: acc.frames.len() as u64,
        points,
    });
    Ok(())
}

// ---------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------

/// The full ros2msg schema text geoswim writes for `mocap4r2_msgs/msg/Markers`.
pub const MARKERS_SCHEMA_TEXT: &str = "std_msgs/Header header
uint32 frame_number
mocap4r2_msgs/Marker[] markers
================================================================================
MSG: mocap4r2_msgs/Marker
int8 USE_NAME=0
int8 USE_INDEX=1
int8 USE_BOTH=2
int8 id_type
int32 marker_index
string marker_name
geometry_msgs/Point translation
================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
================================================================================
MSG: geometry_msgs/Point
float64 x
float64 y
float64 z
";

const HEADER_TIME_BLOCKS: &str =
    "================================================================================
MSG: std_msgs/Header
builtin_interfaces/Time stamp
string frame_id
================================================================================
MSG: builtin_interfaces/Time
int32 sec
uint32 nanosec
";

/// The full ros2msg schema text geoswim writes for `geoswim_msgs/msg/SwimmerState`.
pub fn swimmer_state_schema_text() -> String {
    format!("{SWIMMER_STATE_MSG}{HEADER_TIME_BLOCKS}")
}

/// The `offered_qos_profiles` channel metadata (one reliable, volatile, keep-last profile),
/// in the YAML form rosbag2 writes.
pub const OFFERED_QOS_PROFILES: &str = "- history: 1
  depth: 10
  reliability: 1
  durability: 2
  deadline:
    sec: 9223372036
    nsec: 854775807
  lifespan:
    sec: 9223372036
    nsec: 854775807
  liveliness: 1
  liveliness_lease_duration:
    sec: 9223372036
    nsec: 854775807
  avoid_ros_namespace_conventions: false";

/// Chunk compression of a written log.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LogCompression {
    /// Uncompressed chunks.
    None,
    /// zstd (the default; what Python `mcap` and rosbag2 write).
    #[default]
    Zstd,
    /// lz4.
    Lz4,
}

/// Options of [`write_log`].
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogWriteOptions {
    /// Chunk compression.
    pub compression: LogCompression,
    /// Target chunk size in bytes (uncompressed).
    pub chunk_size: u64,
}

impl Default for LogWriteOptions {
    fn default() -> Self {
        LogWriteOptions {
            compression: LogCompression::Zstd,
            chunk_size: 1 << 20,
        }
    }
}

/// What [`write_log`] writes.
#[derive(Debug, Clone, Copy)]
pub struct GeoswimLogOut<'a> {
    /// The markers (→ `/mocap/markers`; provenance and labels → metadata `geoswim`).
    pub markers: &'a MarkerTrajectories,
    /// Swimmer states (→ `/geoswim/state`; the channel is written only when non-empty).
    pub states: &'a [SwimmerState],
    /// The rig (→ metadata `geoswim.rig`).
    pub rig: Option<&'a Rig>,
    /// Extra keys for the `geoswim` metadata record (they override the generated ones).
    pub metadata: Option<&'a BTreeMap<String, String>>,
}

fn stamp_parts(stamp: i64) -> Option<(i32, u32)> {
    let sec = i32::try_from(stamp.div_euclid(1_000_000_000)).ok()?;
    Some((sec, stamp.rem_euclid(1_000_000_000) as u32))
}

/// Encode one `/mocap/markers` message (current Marker layout).
fn encode_markers_frame(m: &MarkerTrajectories, frame: usize) -> Result<Vec<u8>> {
    let stamp = m.stamps_ns[frame];
    let ctx = || format!("frame {frame} (stamp {stamp} ns)");
    let (sec, nsec) = stamp_parts(stamp)
        .ok_or_else(|| Error::data(ctx(), "stamp does not fit a ROS 2 Time (int32 seconds)"))?;
    let frame_number = u32::try_from(m.frame_numbers[frame]).map_err(|_| {
        Error::data(
            ctx(),
            format!(
                "frame number {} does not fit uint32",
                m.frame_numbers[frame]
            ),
        )
    })?;
    let row = m.frame(frame);
    let mut visible = Vec::with_capacity(row.len());
    for (c, p) in row.iter().enumerate() {
        let nan = p.iter().filter(|v| v.is_nan()).count();
        if nan == 3 {
            continue;
        }
        if nan != 0 || p.iter().any(|v| v.is_infinite()) {
            return Err(Error::data(
                format!("{}, marker '{}'", ctx(), m.labels[c]),
                format!(
                    "position {p:?} is partly missing or infinite; geoswim writes a marker either fully or not at all"
                ),
            ));
        }
        visible.push(c);
    }
    let mut w = cdr::Writer::new();
    w.i32(sec);
    w.u32(nsec);
    w.string("mocap");
    w.u32(frame_number);
    w.u32(visible.len() as u32);
    for c in visible {
        let index =
            i32::try_from(c).map_err(|_| Error::data(ctx(), "more than 2^31 marker columns"))?;
        w.u8(USE_BOTH as u8);
        w.i32(index);
        w.string(&m.labels[c]);
        for v in row[c] {
            w.f64(v);
        }
    }
    Ok(w.finish())
}

fn encode_state(s: &SwimmerState, k: usize) -> Result<Vec<u8>> {
    let (sec, nsec) = stamp_parts(s.stamp_ns).ok_or_else(|| {
        Error::data(
            format!("state {k} (stamp {} ns)", s.stamp_ns),
            "stamp does not fit a ROS 2 Time (int32 seconds)",
        )
    })?;
    let mut w = cdr::Writer::new();
    w.i32(sec);
    w.u32(nsec);
    w.string("mocap");
    w.u32(s.frame_number);
    for v in s.pose.iter().chain(s.body_velocity.iter()) {
        w.f64(*v);
    }
    for seq in [&s.shape, &s.shape_velocity, &s.arc_length] {
        w.u32(seq.len() as u32);
        for v in seq.iter() {
            w.f64(*v);
        }
    }
    w.f32(s.gait_phase);
    w.u16(s.gait_id);
    w.u8(s.quality);
    Ok(w.finish())
}

fn mcap_err(path: &Path, e: mcap::McapError) -> Error {
    Error::format(path, "writing", e.to_string())
}

/// Encode the geoswim log into bytes (what [`write_log`] writes to disk).
pub fn write_log_bytes(log: &GeoswimLogOut<'_>, options: &LogWriteOptions) -> Result<Vec<u8>> {
    let m = log.markers;
    m.validate("markers to write")?;
    let name = Path::new("<memory>");
    let compression = match options.compression {
        LogCompression::None => None,
        #[cfg(feature = "zstd")]
        LogCompression::Zstd => Some(mcap::Compression::Zstd),
        #[cfg(feature = "lz4")]
        LogCompression::Lz4 => Some(mcap::Compression::Lz4),
        #[allow(unreachable_patterns)]
        other => {
            return Err(Error::invalid(
                "compression",
                format!("{other:?} needs geoswim-datadriven built with that feature"),
            ));
        }
    };
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .library(concat!("geoswim-datadriven ", env!("CARGO_PKG_VERSION")))
        .compression(compression)
        .chunk_size(Some(options.chunk_size.max(1024)))
        .create(std::io::Cursor::new(Vec::new()))
        .map_err(|e| mcap_err(name, e))?;
    let mut chan_meta = BTreeMap::new();
    chan_meta.insert(
        "offered_qos_profiles".to_string(),
        OFFERED_QOS_PROFILES.to_string(),
    );
    let ms = w
        .add_schema(
            "mocap4r2_msgs/msg/Markers",
            "ros2msg",
            MARKERS_SCHEMA_TEXT.as_bytes(),
        )
        .map_err(|e| mcap_err(name, e))?;
    let mc = w
        .add_channel(ms, MARKERS_TOPIC, "cdr", &chan_meta)
        .map_err(|e| mcap_err(name, e))?;
    let sc = if log.states.is_empty() {
        None
    } else {
        let ss = w
            .add_schema(
                "geoswim_msgs/msg/SwimmerState",
                "ros2msg",
                swimmer_state_schema_text().as_bytes(),
            )
            .map_err(|e| mcap_err(name, e))?;
        Some(
            w.add_channel(ss, STATE_TOPIC, "cdr", &chan_meta)
                .map_err(|e| mcap_err(name, e))?,
        )
    };
    // Interleave markers and states by stamp.
    let (mut i, mut j) = (0usize, 0usize);
    let (mut seq_m, mut seq_s) = (0u32, 0u32);
    while i < m.n_frames() || j < log.states.len() {
        let take_marker =
            j >= log.states.len() || (i < m.n_frames() && m.stamps_ns[i] <= log.states[j].stamp_ns);
        let (channel_id, stamp, data, seq) = if take_marker {
            let d = encode_markers_frame(m, i)?;
            i += 1;
            seq_m += 1;
            (mc, m.stamps_ns[i - 1], d, seq_m)
        } else {
            let d = encode_state(&log.states[j], j)?;
            j += 1;
            seq_s += 1;
            (sc.unwrap_or(mc), log.states[j - 1].stamp_ns, d, seq_s)
        };
        let t = stamp.max(0) as u64;
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id,
                sequence: seq,
                log_time: t,
                publish_time: t,
            },
            &data,
        )
        .map_err(|e| mcap_err(name, e))?;
    }
    if let Some(rig) = log.rig {
        w.write_metadata(&mcap::records::Metadata {
            name: RIG_METADATA_NAME.to_string(),
            metadata: rig.to_metadata(),
        })
        .map_err(|e| mcap_err(name, e))?;
    }
    let p = &m.provenance;
    let mut meta = BTreeMap::new();
    meta.insert("schema_version".to_string(), "1".to_string());
    meta.insert("units".to_string(), "SI".to_string());
    meta.insert("source_format".to_string(), p.source_format.clone());
    meta.insert("source_file".to_string(), p.source_file.clone());
    meta.insert("source_units".to_string(), p.source_units.clone());
    meta.insert("up_axis_source".to_string(), p.up_axis.clone());
    meta.insert("labels_stable".to_string(), m.labels_stable.to_string());
    meta.insert(
        "marker_labels".to_string(),
        serde_json::to_string(&m.labels).unwrap_or_else(|_| "[]".into()),
    );
    if let Some(r) = m.nominal_rate_hz {
        meta.insert("capture_rate_hz".to_string(), format!("{r}"));
    }
    for (k, v) in &p.details {
        meta.insert(format!("provenance.{k}"), v.clone());
    }
    if let Some(extra) = log.metadata {
        meta.extend(extra.iter().map(|(k, v)| (k.clone(), v.clone())));
    }
    w.write_metadata(&mcap::records::Metadata {
        name: GEOSWIM_METADATA_NAME.to_string(),
        metadata: meta,
    })
    .map_err(|e| mcap_err(name, e))?;
    w.finish().map_err(|e| mcap_err(name, e))?;
    Ok(w.into_inner().into_inner())
}

/// Write the geoswim log to `path`, atomically: the bytes go to a temporary file in the
/// same directory, which is renamed over `path` only once complete.
pub fn write_log(path: &Path, log: &GeoswimLogOut<'_>, options: &LogWriteOptions) -> Result<()> {
    let bytes = write_log_bytes(log, options).map_err(|e| match e {
        Error::Format {
            position, message, ..
        } => Error::Format {
            path: path.to_path_buf(),
            position,
            message,
        },
        e => e,
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let file_name = path
        .file_name()
        .map(|f| f.to_string_lossy().into_owned())
        .unwrap_or_else(|| "log.mcap".into());
    let tmp = dir.join(format!(".{file_name}.tmp-{}", std::process::id()));
    let result = (|| -> std::io::Result<()> {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(&bytes)?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
