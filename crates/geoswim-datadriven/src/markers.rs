//! Marker trajectories: what every importer produces and every analysis reads.
//!
//! One recording is a table of frames × markers. Positions are in metres in
//! the file's world frame (after [`crate::clean`] normalisation: z up, the
//! swimming plane x–y). A marker that was not seen in a frame is NaN in all
//! three coordinates; [`MarkerTrajectories::visible`] is the mask. Gaps are
//! never zero-filled.

use std::collections::BTreeMap;

use crate::error::{Error, Result};

/// Where a recording came from, carried into the MCAP `geoswim` metadata record.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Provenance {
    /// `motive-csv`, `vicon-csv`, `c3d`, `tidy-csv`, `mcap`, `synth`.
    pub source_format: String,
    /// The file read (as given on the command line).
    pub source_file: String,
    /// Length unit of the source file (`m`, `mm`, …) before conversion to metres.
    pub source_units: String,
    /// Which axis of the source was up, when known (`y`, `z`, or `unknown`).
    pub up_axis: String,
    /// Everything else the file said about itself (format version, take name, rates, …).
    pub details: BTreeMap<String, String>,
}

/// A recording of marker positions, frame by frame.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerTrajectories {
    /// Marker names, one per column. Unique.
    pub labels: Vec<String>,
    /// Capture time of each frame in nanoseconds (absolute if the source gives
    /// an epoch, else from the start of the take). Strictly increasing after cleaning.
    pub stamps_ns: Vec<i64>,
    /// The source's frame number of each frame.
    pub frame_numbers: Vec<u64>,
    /// Positions, frame-major: `positions[frame * labels.len() + marker]`, metres; NaN = not seen.
    pub positions: Vec<[f64; 3]>,
    /// Whether the labels are stable identities (a marker keeps its name across frames).
    /// False for recorders that give per-frame indices or unlabelled points.
    pub labels_stable: bool,
    /// Nominal frame rate in Hz, when the source states one.
    pub nominal_rate_hz: Option<f64>,
    /// Where the data came from.
    pub provenance: Provenance,
}

impl MarkerTrajectories {
    /// An empty recording with the given marker names.
    pub fn new(labels: Vec<String>) -> Self {
        MarkerTrajectories {
            labels,
            stamps_ns: Vec::new(),
            frame_numbers: Vec::new(),
            positions: Vec::new(),
            labels_stable: true,
            nominal_rate_hz: None,
            provenance: Provenance::default(),
        }
    }

    /// Number of frames.
    pub fn n_frames(&self) -> usize {
        self.stamps_ns.len()
    }

    /// Number of markers (columns).
    pub fn n_markers(&self) -> usize {
        self.labels.len()
    }

    /// Append one frame; `positions` must have one entry per marker (NaN = not seen).
    pub fn push_frame(
        &mut self,
        stamp_ns: i64,
        frame_number: u64,
        positions: &[[f64; 3]],
    ) -> Result<()> {
        if positions.len() != self.labels.len() {
            return Err(Error::data(
                format!("frame {frame_number} (stamp {stamp_ns} ns)"),
                format!(
                    "{} positions for {} markers",
                    positions.len(),
                    self.labels.len()
                ),
            ));
        }
        self.stamps_ns.push(stamp_ns);
        self.frame_numbers.push(frame_number);
        self.positions.extend_from_slice(positions);
        Ok(())
    }

    /// Position of `marker` in `frame` (NaN if not seen).
    pub fn position(&self, frame: usize, marker: usize) -> [f64; 3] {
        self.positions[frame * self.labels.len() + marker]
    }

    /// All positions of one frame.
    pub fn frame(&self, frame: usize) -> &[[f64; 3]] {
        let n = self.labels.len();
        &self.positions[frame * n..(frame + 1) * n]
    }

    /// Whether `marker` was seen in `frame` (all three coordinates finite).
    pub fn visible(&self, frame: usize, marker: usize) -> bool {
        self.position(frame, marker).iter().all(|c| c.is_finite())
    }

    /// Column index of a marker name.
    pub fn marker_index(&self, label: &str) -> Option<usize> {
        self.labels.iter().position(|l| l == label)
    }

    /// Frame times in seconds from the first frame.
    pub fn times_s(&self) -> Vec<f64> {
        let t0 = self.stamps_ns.first().copied().unwrap_or(0);
        self.stamps_ns
            .iter()
            .map(|&t| (t - t0) as f64 * 1e-9)
            .collect()
    }

    /// Number of visible marker observations.
    pub fn n_visible(&self) -> usize {
        self.positions
            .iter()
            .filter(|p| p.iter().all(|c| c.is_finite()))
            .count()
    }

    /// Check the invariants: sizes agree, labels unique, no infinite coordinate,
    /// a point is either fully finite or fully NaN.
    pub fn validate(&self, context: &str) -> Result<()> {
        let n = self.labels.len();
        if self.frame_numbers.len() != self.stamps_ns.len()
            || self.positions.len() != self.stamps_ns.len() * n
        {
            return Err(Error::data(context, "inconsistent table sizes"));
        }
        let mut seen = std::collections::BTreeSet::new();
        for l in &self.labels {
            if !seen.insert(l.as_str()) {
                return Err(Error::data(
                    context,
                    format!("marker name '{l}' appears twice"),
                ));
            }
        }
        for (i, p) in self.positions.iter().enumerate() {
            let finite = p.iter().filter(|c| c.is_finite()).count();
            let nan = p.iter().filter(|c| c.is_nan()).count();
            if finite != 3 && nan != 3 {
                let (f, m) = (i / n.max(1), i % n.max(1));
                return Err(Error::data(
                    format!(
                        "{context}: frame {f} (stamp {} ns), marker '{}'",
                        self.stamps_ns[f], self.labels[m]
                    ),
                    format!("position {p:?} is partly missing or infinite"),
                ));
            }
        }
        Ok(())
    }
}
