//! Writing the geoswim log: profile `ros2`, `/mocap/markers` (current Marker layout),
//! `/geoswim/state`, metadata `geoswim.rig` and `geoswim` (see the [module documentation](super)).

use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use super::decode::accumulate::USE_BOTH;
use super::{GEOSWIM_METADATA_NAME, MARKERS_TOPIC, STATE_TOPIC};
use crate::cdr;
use crate::error::{Error, Result};
use crate::markers::MarkerTrajectories;
use crate::rig::{RIG_METADATA_NAME, Rig};
use crate::state::{SWIMMER_STATE_MSG, SwimmerState};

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

impl<'a> GeoswimLogOut<'a> {
    /// The markers alone: no states, no rig, no extra metadata.
    pub fn markers_only(markers: &'a MarkerTrajectories) -> Self {
        Self {
            markers,
            states: &[],
            rig: None,
            metadata: None,
        }
    }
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
