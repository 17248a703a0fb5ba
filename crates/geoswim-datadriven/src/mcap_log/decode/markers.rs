//! Fast decoder of `mocap4r2_msgs/msg/Markers` (all three historical `Marker` layouts):
//! a compiled [`Plan`] streams the fields into a [`Sink`], without building a [`crate::cdr::Value`].

use super::accumulate::{FrameAcc, MarkerAcc};
use super::{MarkerFields, S_FRAME, S_MARKERS, S_NAME, S_NSEC, S_SEC, marker_plan};
use crate::cdr::{CompiledType, Plan, Sink};

/// Fast decoder of `mocap4r2_msgs/msg/Markers`.
pub(crate) struct MarkersDec {
    plan: Plan,
    pub(crate) acc: MarkerAcc,
    frames_seen: u64,
}

pub(crate) struct MarkersSink<'a, 'b> {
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
            _ => {
                self.cur.int(slot, value);
            }
        }
    }
    #[inline]
    fn float(&mut self, slot: u16, value: f64) {
        self.cur.float(slot, value);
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
    pub(crate) fn new(ty: &CompiledType) -> Self {
        let (plan, layout) = marker_plan(ty, &[("markers[]", S_MARKERS)], "markers[].");
        MarkersDec {
            plan,
            acc: MarkerAcc::new(layout),
            frames_seen: 0,
        }
    }

    pub(crate) fn decode(&mut self, data: &[u8]) -> std::result::Result<(), String> {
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
