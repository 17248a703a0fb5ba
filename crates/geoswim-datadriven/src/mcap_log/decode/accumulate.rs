//! Marker accumulation shared by the marker-bearing decoders (Markers, RigidBodies,
//! PointCloud2): labels → columns (`id_type`, `marker_index`, `marker_name`), frames by
//! stamp, and the final [`MarkerTrajectories`] with its column order and provenance.

use std::collections::{BTreeMap, HashMap};
use std::io::Write as _;
use std::path::Path;

use super::MarkerFields;
use crate::error::{Error, Result};
use crate::markers::{MarkerTrajectories, Provenance};
use crate::mcap_log::MARKERS_TOPIC;

pub(crate) struct FrameAcc {
    pub(crate) stamp: i64,
    pub(crate) frame_number: u64,
    pub(crate) points: Vec<(usize, [f64; 3])>,
}

pub(crate) struct MarkerAcc {
    pub(crate) layout: &'static str,
    pub(crate) labels: Vec<String>,
    pub(crate) index: HashMap<Vec<u8>, usize>,
    /// For USE_BOTH markers: the marker_index each column was given (None if not consistent).
    pub(crate) col_index: Vec<Option<i64>>,
    pub(crate) all_use_both: bool,
    pub(crate) labels_stable: bool,
    pub(crate) frames: Vec<FrameAcc>,
    pub(crate) scratch: Vec<u8>,
}

pub(crate) const USE_NAME: i64 = 0;
pub(crate) const USE_BOTH: i64 = 2;

impl MarkerAcc {
    pub(crate) fn new(layout: &'static str) -> Self {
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

    pub(crate) fn column(&mut self, label: &[u8]) -> usize {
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
    pub(crate) fn marker(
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

    pub(crate) fn build(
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
