//! Fast decoder of `mocap4r2_msgs/msg/RigidBodies`: markers `<body>:<marker>` and one
//! pose track per rigid body.

use std::collections::BTreeMap;

use super::accumulate::{FrameAcc, MarkerAcc};
use super::{
    MarkerFields, S_BODIES, S_BODY_NAME, S_FRAME, S_MARKERS, S_NAME, S_NSEC, S_PX, S_PY, S_PZ,
    S_QW, S_QX, S_QY, S_QZ, S_SEC, marker_plan,
};
use crate::cdr::{CompiledType, Plan, Sink};
use crate::mcap_log::PoseTrack;

/// Fast decoder of `mocap4r2_msgs/msg/RigidBodies`.
pub(crate) struct RigidBodiesDec {
    plan: Plan,
    pub(crate) acc: MarkerAcc,
    pub(crate) poses: BTreeMap<String, PoseTrack>,
    frames_seen: u64,
}

/// One rigid body of a message: name, markers (with their array position), pose.
pub(crate) type BodyRow<'a> = (&'a [u8], Vec<(MarkerFields<'a>, usize)>, [f64; 7]);

pub(crate) struct BodiesSink<'a> {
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
            _ => {
                if !self.cur.int(slot, value) {
                    self.float(slot, value as f64);
                }
            }
        }
    }
    fn float(&mut self, slot: u16, value: f64) {
        if !self.cur.float(slot, value) && (S_PX..=S_QW).contains(&slot) {
            self.pose[(slot - S_PX) as usize] = value;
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
    pub(crate) fn new(ty: &CompiledType) -> Self {
        let (plan, layout) = marker_plan(
            ty,
            &[
                ("rigidbodies[]", S_BODIES),
                ("rigidbodies[].rigid_body_name", S_BODY_NAME),
                ("rigidbodies[].markers[]", S_MARKERS),
                ("rigidbodies[].pose.position.x", S_PX),
                ("rigidbodies[].pose.position.y", S_PY),
                ("rigidbodies[].pose.position.z", S_PZ),
                ("rigidbodies[].pose.orientation.x", S_QX),
                ("rigidbodies[].pose.orientation.y", S_QY),
                ("rigidbodies[].pose.orientation.z", S_QZ),
                ("rigidbodies[].pose.orientation.w", S_QW),
            ],
            "rigidbodies[].markers[].",
        );
        RigidBodiesDec {
            plan,
            acc: MarkerAcc::new(layout),
            poses: BTreeMap::new(),
            frames_seen: 0,
        }
    }

    pub(crate) fn decode(&mut self, data: &[u8]) -> std::result::Result<(), String> {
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
