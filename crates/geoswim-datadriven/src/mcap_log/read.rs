//! The MCAP record scan: magic, records, chunks (decompressed and CRC-checked), schemas,
//! channels and metadata; each message goes to the decoder of its channel (`decode/`), and
//! `Scan::finish` assembles the [`Recording`].

use std::collections::{BTreeMap, HashMap};
use std::path::Path;
use std::sync::Arc;

use super::decode::accumulate::MarkerAcc;
use super::decode::markers::MarkersDec;
use super::decode::rigid_bodies::RigidBodiesDec;
use super::decode::{point_cloud, pose_stamped, state, tf};
use super::{ChannelSummary, GEOSWIM_METADATA_NAME, MARKERS_TOPIC, PoseTrack, Recording};
use crate::cdr::{CompiledType, FieldKind};
use crate::error::{Error, Result};
use crate::rig::{RIG_METADATA_NAME, Rig};
use crate::ros2msg::{self, Primitive};
use crate::state::SwimmerState;

/// MCAP magic bytes.
const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

/// Read an MCAP file. See the module documentation of `mcap_log::read`.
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
            Some(Decoder::Cloud(ty, acc)) => point_cloud::decode(ty, data, acc).map_err(msg_err)?,
            Some(Decoder::PoseStamped(ty, track)) => {
                pose_stamped::decode(ty, data, track).map_err(msg_err)?;
            }
            Some(Decoder::Tf(ty)) => tf::decode(ty, data, tf).map_err(msg_err)?,
            Some(Decoder::State(ty)) => states.push(state::decode(ty, data).map_err(msg_err)?),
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
