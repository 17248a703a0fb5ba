//! Marker identity repair: unlabelled, hopping or swapped columns → the rig's labels.
//!
//! Many recorders give no stable marker identities: the MOCAP4ROS2 OptiTrack
//! driver lists unlabelled markers by their index in each frame's array
//! (`idx:0..`), point clouds give `p0..` in arbitrary order, Motive's
//! `Unlabeled NNNN` columns hop (one physical marker under many columns, each
//! filled for a stretch), and labelled takes can swap two neighbours for a
//! while. [`repair_identities`] ignores the column names and rebuilds the
//! identities from geometry and motion (research notes §B.4 item 6, §A.6):
//!
//! 1. **Labelling a reference frame.** The first frame that shows exactly the
//!    rig's number of points n (failing that, n + 1 … n + 4: strays) and in which
//!    n of them are spaced like the rig is labelled from geometry alone. The
//!    rigid distances are those between consecutive markers and between any two
//!    markers of one actuator, with reference lengths e = |Δs|·L (`marker_s`,
//!    `body_length_m`); the labelling (tail to head) minimises Σ ((d − e)/e)² by
//!    exact depth-first branch and bound. Because every label's position along
//!    the rig is part of the search, a strongly curled body (≈ 2.5 rad per
//!    actuator: chords within 16 % of arcs) is ordered correctly where a
//!    nearest-neighbour chain would cut across. Accepted if the RMS relative
//!    misfit is below 0.25.
//! 2. **Head and tail.** The labelling and its reverse are both scored. If the
//!    rig's spacing pattern (and actuator layout) is asymmetric the lower score
//!    wins. If it is symmetric (e.g. [`crate::rig::Rig::piecewise_default`],
//!    markers at 1/10, 1/2, 9/10 of equal actuators) geometry cannot decide and
//!    [`TieBreak`] does, from the net displacement of the marker centroid along
//!    the tail→head axis: by default the head leads ([`TieBreak::HeadLeads`]).
//!    The report says which rule decided and gives the evidence.
//! 3. **Tracking, forward and backward from the reference frame.** Every rig
//!    label is a track. Its predicted position is constant velocity (last two
//!    observations, real time stamps) when it was seen in the previous frame.
//!    After a gap it is the **rigid motion** (2-D Procrustes in the swimming
//!    plane x–y) of the up to three nearest markers along the rig — its
//!    actuator mates, and across an actuator boundary its neighbour — from the
//!    frame where the label was last seen to their predictions now; within
//!    [`IdentitySettings::max_coast_frames`] its own constant-velocity
//!    extrapolation is a second candidate. All predicted labels and all points
//!    of the frame are matched at once by minimum-cost assignment (Hungarian
//!    method with potentials, O(n³), on squared distances), pairs beyond the
//!    gate rejected; labels still without a point then get one of the points
//!    nobody took within the wider re-acquisition gate (½ of the smallest rig
//!    spacing).
//! 4. **Geometric re-acquisition.** Labels still missing are given free points
//!    (or none) jointly by exhaustive search so that every rigid distance
//!    involved agrees with its last measured value (within the swap tolerance
//!    plus three times its typical rate of change times the value's age), each
//!    label given supported by two distances, or by one and a motion
//!    prediction within the smallest rig spacing. This brings a marker back
//!    after any occlusion, however long, as long as two neighbours are seen.
//! 5. **Swap check.** A rigid distance that jumps away from its last value by
//!    more than that tolerance marks its labels; their assignment, with the
//!    missing labels', is re-solved against the rigid distances as in 4, and an
//!    equally complete consistent alternative replaces it (a repaired swap).
//!    The last value with a bending-rate allowance is used rather than a running
//!    median: at 2.5 rad per actuator the outer-marker distance of an actuator
//!    changes by ~1 mm per frame at 120 Hz, so a median over a window lags by
//!    more than the spacing of neighbouring markers allows.
//! 6. If every label is lost at once, labelling restarts at the next frame that
//!    can be labelled as in 1, oriented like the last labelled frame.
//!
//! Points that get no label are strays (counted in the report).
//!
//! **Gate** (the largest accepted distance between a prediction and a point):
//! [`IdentitySettings::max_jump_m`] if given, else
//! [`IdentitySettings::gate_step_factor`] × the median frame-to-frame step
//! (median nearest-neighbour distance between the points of consecutive
//! frames), clamped to [¼, ½] of the smallest reference spacing between
//! neighbouring markers, so that a gate never reaches a neighbour. The swap
//! tolerance is half the gate unless set.
//!
//! **Flags.** [`IdentityReport::frame_flags`] has
//! [`QUALITY_LABEL_REPAIRED`] on every frame in which some output label differs
//! from the input column it came from (for per-frame indices or hopping
//! columns: every frame; for a labelled take with a swap: the swapped frames).
//!
//! Positions are copied bit for bit; nothing is interpolated. The recording
//! must be in geoswim's convention (z up, swimming plane x–y).

use std::collections::VecDeque;

use crate::error::{Error, Result};
use crate::markers::MarkerTrajectories;
use crate::rig::Rig;
use crate::state::QUALITY_LABEL_REPAIRED;

/// How a symmetric rig decides which end is the head.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TieBreak {
    /// The head is the end the body moves towards on average (net displacement
    /// of the marker centroid along the tail→head axis is positive).
    #[default]
    HeadLeads,
    /// The tail is the end the body moves towards on average (a swimmer that
    /// backs up, e.g. a travelling wave running tail to head).
    TailLeads,
}

impl TieBreak {
    fn describe(self) -> &'static str {
        match self {
            TieBreak::HeadLeads => "head leads the net motion",
            TieBreak::TailLeads => "tail leads the net motion",
        }
    }
}

/// Settings of [`repair_identities`].
#[derive(Debug, Clone, PartialEq)]
pub struct IdentitySettings {
    /// Largest accepted distance between a predicted and a measured position,
    /// metres. None: derived from the data (see the module docs).
    pub max_jump_m: Option<f64>,
    /// Gate = this × the median frame-to-frame step (clamped), when `max_jump_m` is None.
    pub gate_step_factor: f64,
    /// A label unseen for more than this many frames, with no rigid prediction
    /// from its actuator mates, ends its constant-velocity coasting.
    pub max_coast_frames: usize,
    /// A rigid distance (consecutive markers, or two of one actuator) that moves
    /// farther than this (plus the bending allowance) from its last value triggers
    /// the swap check; also the tolerance of geometric re-acquisition, metres.
    /// None: half the gate.
    pub swap_tolerance_m: Option<f64>,
    /// Number of past values per rigid distance kept to estimate its rate of
    /// change (the bending allowance), frames with both markers seen; at least 10.
    pub swap_window: usize,
    /// Head/tail rule for rigs whose spacing pattern is symmetric.
    pub tie_break: TieBreak,
}

impl Default for IdentitySettings {
    fn default() -> Self {
        IdentitySettings {
            max_jump_m: None,
            gate_step_factor: 5.0,
            max_coast_frames: 5,
            swap_tolerance_m: None,
            swap_window: 31,
            tie_break: TieBreak::HeadLeads,
        }
    }
}

impl IdentitySettings {
    fn validate(&self) -> Result<()> {
        if let Some(g) = self.max_jump_m
            && !(g.is_finite() && g > 0.0)
        {
            return Err(Error::invalid(
                "max_jump_m",
                format!("must be a positive length in metres, got {g}"),
            ));
        }
        if !(self.gate_step_factor.is_finite() && self.gate_step_factor > 0.0) {
            return Err(Error::invalid(
                "gate_step_factor",
                format!("must be positive, got {}", self.gate_step_factor),
            ));
        }
        if let Some(t) = self.swap_tolerance_m
            && !(t.is_finite() && t > 0.0)
        {
            return Err(Error::invalid(
                "swap_tolerance_m",
                format!("must be a positive length in metres, got {t}"),
            ));
        }
        if self.swap_window < RATE_BASELINE + 2 {
            return Err(Error::invalid(
                "swap_window",
                format!(
                    "must be at least {} frames, got {}",
                    RATE_BASELINE + 2,
                    self.swap_window
                ),
            ));
        }
        Ok(())
    }
}

/// How head and tail were told apart.
#[derive(Debug, Clone, PartialEq)]
pub struct HeadTailDecision {
    /// Whether the rig's spacing pattern reads the same from both ends (geometry cannot decide).
    pub symmetric_rig: bool,
    /// The rule that decided: `spacing pattern` or `tie-break: …`.
    pub rule: String,
    /// Spacing misfit Σ((d−e)/e)² of the chosen labelling in the reference frame.
    pub spacing_cost_chosen: f64,
    /// The same for the reversed labelling.
    pub spacing_cost_reversed: f64,
    /// Net displacement of the marker centroid along the tail→head axis over
    /// the frames where every marker was seen, metres (positive: head first).
    pub net_motion_towards_head_m: f64,
}

/// What [`repair_identities`] did.
#[derive(Debug, Clone, PartialEq)]
pub struct IdentityReport {
    /// The recording (its source file, or its format).
    pub recording: String,
    /// True if the recording already had the rig's stable labels and was returned unchanged.
    pub passthrough: bool,
    /// Frames in which at least one observation got a label other than its column name.
    pub frames_relabelled: usize,
    /// Swaps inside an actuator found by the distance check and repaired.
    pub swaps_repaired: usize,
    /// Labels given back to a re-appearing marker after a gap (by the motion
    /// predictions or the geometric re-acquisition).
    pub reidentified: usize,
    /// Labelled tracks in the output: runs of consecutive frames in which a label is seen.
    pub tracks: usize,
    /// Visible points that got no label (strays, or points outside every gate).
    pub unassigned_points: usize,
    /// Frames where the assignment was ambiguous: a prediction with a second point
    /// inside its gate, a point inside two predictions' gates, or a distance jump
    /// that no equally complete consistent alternative explained.
    pub ambiguous_frames: Vec<usize>,
    /// Frames where labelling started from geometry alone (the reference frame first).
    pub starts: Vec<usize>,
    /// The gate used, metres.
    pub gate_m: f64,
    /// Median frame-to-frame step of the points, metres.
    pub median_step_m: f64,
    /// Head/tail decision and its evidence (None for a passthrough).
    pub head_tail: Option<HeadTailDecision>,
    /// Per-frame quality bits: [`QUALITY_LABEL_REPAIRED`] where a label was re-identified or repaired.
    pub frame_flags: Vec<u8>,
}

/// Rebuilds the rig's marker identities of a recording whose column names are not
/// (trustworthy) identities; see the module docs for the method.
///
/// Returns a new recording whose columns are `rig.marker_labels()` in that
/// order, `labels_stable = true`, the same stamps and frame numbers, positions
/// copied bit for bit from the input (NaN where a rig marker was not seen),
/// and a report. A recording with stable labels equal to the rig's (same names,
/// same order, `labels_stable`) comes back unchanged (`report.passthrough`);
/// set `labels_stable = false` to have recorder labels checked and repaired.
/// Errors ([`Error::Data`], naming the recording): fewer points in every frame
/// than the rig has markers; no frame with n … n + 4 points in which n are
/// spaced like the rig. Invalid rig or settings: [`Error::Rig`] / [`Error::InvalidParameter`].
pub fn repair_identities(
    rec: &MarkerTrajectories,
    rig: &Rig,
    settings: &IdentitySettings,
) -> Result<(MarkerTrajectories, IdentityReport)> {
    settings.validate()?;
    let name = if rec.provenance.source_file.is_empty() {
        format!("recording ({})", rec.provenance.source_format)
    } else {
        format!("recording {}", rec.provenance.source_file)
    };
    rig.validate(&format!("rig of {name}"))?;
    rec.validate(&name)?;
    let labels = rig.marker_labels();
    let n = labels.len();
    let n_frames = rec.n_frames();
    let mut report = IdentityReport {
        recording: name.clone(),
        passthrough: false,
        frames_relabelled: 0,
        swaps_repaired: 0,
        reidentified: 0,
        tracks: 0,
        unassigned_points: 0,
        ambiguous_frames: Vec::new(),
        starts: Vec::new(),
        gate_m: 0.0,
        median_step_m: 0.0,
        head_tail: None,
        frame_flags: vec![0; n_frames],
    };
    if rec.labels_stable && rec.labels == labels {
        report.passthrough = true;
        return Ok((rec.clone(), report));
    }

    // Visible points per frame: (column, position).
    let points: Vec<Vec<(usize, [f64; 3])>> = (0..n_frames)
        .map(|f| {
            rec.frame(f)
                .iter()
                .enumerate()
                .filter(|(_, p)| p.iter().all(|c| c.is_finite()))
                .map(|(c, p)| (c, *p))
                .collect()
        })
        .collect();
    let most = points.iter().map(Vec::len).max().unwrap_or(0);
    if most < n {
        return Err(Error::data(
            name,
            format!(
                "at most {most} points in any of {n_frames} frames; the rig has {n} markers, \
                 so no frame can be labelled"
            ),
        ));
    }

    let geo = RigGeometry::new(rig);
    let median_step = median_step(&points);
    let gate = settings.max_jump_m.unwrap_or_else(|| {
        (settings.gate_step_factor * median_step)
            .clamp(0.25 * geo.min_spacing, 0.5 * geo.min_spacing)
    });
    report.gate_m = gate;
    report.median_step_m = median_step;
    let swap_tol = settings.swap_tolerance_m.unwrap_or(0.5 * gate);

    // Reference frame: the first frame with exactly n points whose spacing fits the rig;
    // failing that, the first with a few more points (strays), the rig found among them.
    let n_terms = geo.n_terms() as f64;
    let mut reference = None;
    let mut best_rms = f64::INFINITY;
    let mut tried = 0usize;
    'extra: for extra in 0..=MAX_EXTRA_POINTS {
        for (f, pts) in points.iter().enumerate() {
            if pts.len() != n + extra {
                continue;
            }
            if tried == MAX_REFERENCE_TRIES {
                break 'extra;
            }
            tried += 1;
            let pos: Vec<[f64; 3]> = pts.iter().map(|p| p.1).collect();
            let (order, cost) = geo.label_points(&pos);
            let rms = (cost / n_terms).sqrt();
            best_rms = best_rms.min(rms);
            if rms < MAX_SPACING_RMS {
                reference = Some((f, order, cost));
                break 'extra;
            }
        }
    }
    let Some((ref_frame, ref_order, ref_cost)) = reference else {
        return Err(Error::data(
            name,
            if tried == 0 {
                format!(
                    "no frame shows between {n} and {} points (the rig has {n} markers;                      at least {} points in every frame, at most {most}), so no frame can be labelled",
                    n + MAX_EXTRA_POINTS,
                    points.iter().map(Vec::len).min().unwrap_or(0),
                )
            } else {
                format!(
                    "{tried} frames with {n} to {} points tried, but in none are {n} of them \
                     spaced like the rig (best RMS relative misfit of the rigid distances {best_rms:.2}, \
                     accepted < {MAX_SPACING_RMS}); is body_length_m right?",
                    n + MAX_EXTRA_POINTS
                )
            },
        ));
    };
    let reversed: Vec<usize> = ref_order.iter().rev().copied().collect();
    let ref_pos: Vec<[f64; 3]> = points[ref_frame].iter().map(|p| p.1).collect();
    let rev_cost = geo.cost_of(&ref_pos, &reversed);
    let mut order = ref_order;
    let (mut chosen_cost, mut other_cost) = (ref_cost, rev_cost);
    if rev_cost < ref_cost {
        order = reversed;
        std::mem::swap(&mut chosen_cost, &mut other_cost);
    }

    // assign[f][j]: index into points[f] of label j.
    let mut assign: Vec<Vec<Option<usize>>> = vec![vec![None; n]; n_frames];
    for (j, &p) in order.iter().enumerate() {
        assign[ref_frame][j] = Some(p);
    }
    report.starts.push(ref_frame);
    let mut tracker = Tracker {
        rec,
        geo: &geo,
        points: &points,
        gate,
        swap_tol,
        settings,
        assign: &mut assign,
        report: &mut report,
    };
    tracker.run(ref_frame, true);
    tracker.run(ref_frame, false);

    // Head and tail.
    let net = net_motion_towards_head(&points, &assign);
    let mut rule = "spacing pattern".to_string();
    if geo.symmetric {
        let flip = match settings.tie_break {
            TieBreak::HeadLeads => net < 0.0,
            TieBreak::TailLeads => net > 0.0,
        };
        rule = format!(
            "tie-break: {} (the rig's spacing reads the same from both ends)",
            settings.tie_break.describe()
        );
        if flip {
            for row in assign.iter_mut() {
                row.reverse();
            }
        }
    }
    let net_after = net_motion_towards_head(&points, &assign);
    report.head_tail = Some(HeadTailDecision {
        symmetric_rig: geo.symmetric,
        rule,
        spacing_cost_chosen: chosen_cost,
        spacing_cost_reversed: other_cost,
        net_motion_towards_head_m: net_after,
    });

    // The output.
    let mut out = MarkerTrajectories {
        labels: labels.clone(),
        stamps_ns: rec.stamps_ns.clone(),
        frame_numbers: rec.frame_numbers.clone(),
        positions: vec![[f64::NAN; 3]; n_frames * n],
        labels_stable: true,
        nominal_rate_hz: rec.nominal_rate_hz,
        provenance: rec.provenance.clone(),
    };
    out.provenance
        .details
        .insert("identity_repair".into(), "repair_identities".into());
    let mut seen_before = vec![false; n];
    for f in 0..n_frames {
        let mut relabelled = false;
        for j in 0..n {
            let seen = assign[f][j].is_some();
            if let Some(p) = assign[f][j] {
                let (col, pos) = points[f][p];
                out.positions[f * n + j] = pos;
                relabelled |= rec.labels[col] != labels[j];
                if !seen_before[j] {
                    report.tracks += 1;
                }
            }
            seen_before[j] = seen;
        }
        let used = assign[f].iter().filter(|a| a.is_some()).count();
        report.unassigned_points += points[f].len() - used;
        if relabelled {
            report.frames_relabelled += 1;
            report.frame_flags[f] |= QUALITY_LABEL_REPAIRED;
        }
    }
    report.ambiguous_frames.sort_unstable();
    report.ambiguous_frames.dedup();
    report.starts.sort_unstable();
    Ok((out, report))
}

/// Largest accepted RMS relative spacing misfit of a reference frame.
const MAX_SPACING_RMS: f64 = 0.25;

/// Frames tried as the reference before giving up (each costs a branch-and-bound search).
const MAX_REFERENCE_TRIES: usize = 1000;

/// Stray points beyond the rig's markers a frame may show and still be labelled from geometry.
const MAX_EXTRA_POINTS: usize = 4;

/// Reference spacings of the rig.
struct RigGeometry {
    /// Number of markers.
    n: usize,
    /// Actuator index of each marker (rig order).
    actuator: Vec<usize>,
    /// Reference arc position of each marker, metres.
    s_m: Vec<f64>,
    /// Smallest of them.
    min_spacing: f64,
    /// Whether the spacing pattern reads the same from both ends.
    symmetric: bool,
}

impl RigGeometry {
    fn new(rig: &Rig) -> Self {
        let mut actuator = Vec::new();
        let mut s_m = Vec::new();
        for (i, a) in rig.actuators.iter().enumerate() {
            for &s in &a.marker_s {
                actuator.push(i);
                s_m.push(s * rig.body_length_m);
            }
        }
        let spacing: Vec<f64> = s_m.windows(2).map(|w| w[1] - w[0]).collect();
        let min_spacing = spacing.iter().copied().fold(f64::INFINITY, f64::min);
        let k = spacing.len();
        // Whether markers i and i+1 share an actuator, read from both ends.
        let joined: Vec<bool> = actuator.windows(2).map(|w| w[0] == w[1]).collect();
        let same_actuators = joined.iter().eq(joined.iter().rev());
        let symmetric = same_actuators
            && (0..k).all(|i| (spacing[i] - spacing[k - 1 - i]).abs() <= 1e-9 * min_spacing);
        RigGeometry {
            n: s_m.len(),
            actuator,
            s_m,
            min_spacing,
            symmetric,
        }
    }

    /// The rigid constraints: (i, k, reference distance) for consecutive markers and for
    /// every pair on one actuator, grouped by the later marker k.
    fn constraints(&self) -> Vec<Vec<(usize, f64)>> {
        (0..self.n)
            .map(|k| {
                (0..k)
                    .filter(|&i| i + 1 == k || self.actuator[i] == self.actuator[k])
                    .map(|i| (i, self.s_m[k] - self.s_m[i]))
                    .collect()
            })
            .collect()
    }

    /// Misfit of a labelling: `order[j]` is the point of label j; Σ ((d − e)/e)² over the constraints.
    fn cost_of(&self, pos: &[[f64; 3]], order: &[usize]) -> f64 {
        self.constraints()
            .iter()
            .enumerate()
            .flat_map(|(k, c)| c.iter().map(move |&(i, e)| (i, k, e)))
            .map(|(i, k, e)| ((dist(pos[order[i]], pos[order[k]]) - e) / e).powi(2))
            .sum()
    }

    /// Number of constraint terms (for the RMS misfit).
    fn n_terms(&self) -> usize {
        self.constraints().iter().map(Vec::len).sum()
    }

    /// The labelling of least misfit of `pos` (at least n points; the others are left
    /// out), by depth-first branch and bound over labels tail to head, and its misfit.
    fn label_points(&self, pos: &[[f64; 3]]) -> (Vec<usize>, f64) {
        let cons = self.constraints();
        let mut search = LabelSearch {
            pos,
            cons: &cons,
            order: Vec::with_capacity(self.n),
            used: vec![false; pos.len()],
            best: (Vec::new(), f64::INFINITY),
            budget: 2_000_000,
        };
        search.dfs(0.0);
        search.best
    }
}

/// Branch and bound over labellings (see [`RigGeometry::label_points`]).
struct LabelSearch<'a> {
    pos: &'a [[f64; 3]],
    cons: &'a [Vec<(usize, f64)>],
    order: Vec<usize>,
    used: Vec<bool>,
    best: (Vec<usize>, f64),
    budget: usize,
}

impl LabelSearch<'_> {
    fn dfs(&mut self, cost: f64) {
        let k = self.order.len();
        if k == self.cons.len() {
            if cost < self.best.1 {
                self.best = (self.order.clone(), cost);
            }
            return;
        }
        if self.budget == 0 {
            return;
        }
        self.budget -= 1;
        let mut cands: Vec<(f64, usize)> = (0..self.pos.len())
            .filter(|&q| !self.used[q])
            .map(|q| {
                let add: f64 = self.cons[k]
                    .iter()
                    .map(|&(i, e)| ((dist(self.pos[self.order[i]], self.pos[q]) - e) / e).powi(2))
                    .sum();
                (add, q)
            })
            .collect();
        cands.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (add, q) in cands {
            if cost + add >= self.best.1 {
                break;
            }
            self.used[q] = true;
            self.order.push(q);
            self.dfs(cost + add);
            self.order.pop();
            self.used[q] = false;
        }
    }
}

fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Median over frames of the nearest-neighbour distance from each point to the previous frame's points.
fn median_step(points: &[Vec<(usize, [f64; 3])>]) -> f64 {
    let mut steps = Vec::new();
    for w in points.windows(2) {
        for (_, p) in &w[1] {
            let d = w[0]
                .iter()
                .map(|(_, q)| dist(*p, *q))
                .fold(f64::INFINITY, f64::min);
            if d.is_finite() {
                steps.push(d);
            }
        }
    }
    median(&mut steps).unwrap_or(0.0)
}

fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(v[v.len() / 2])
}

/// Net centroid displacement along the tail→head axis over consecutive frames where every label is seen.
fn net_motion_towards_head(
    points: &[Vec<(usize, [f64; 3])>],
    assign: &[Vec<Option<usize>>],
) -> f64 {
    let full = |f: usize| -> Option<Vec<[f64; 3]>> {
        assign[f]
            .iter()
            .map(|a| a.map(|p| points[f][p].1))
            .collect()
    };
    let centroid = |ps: &[[f64; 3]]| {
        let k = ps.len() as f64;
        [
            ps.iter().map(|p| p[0]).sum::<f64>() / k,
            ps.iter().map(|p| p[1]).sum::<f64>() / k,
        ]
    };
    let mut net = 0.0;
    for f in 1..assign.len() {
        let (Some(a), Some(b)) = (full(f - 1), full(f)) else {
            continue;
        };
        let (Some(tail), Some(head)) = (a.first(), a.last()) else {
            continue;
        };
        let axis = [head[0] - tail[0], head[1] - tail[1]];
        let len = axis[0].hypot(axis[1]);
        if !(len > 0.0) {
            continue;
        }
        let (ca, cb) = (centroid(&a), centroid(&b));
        net += ((cb[0] - ca[0]) * axis[0] + (cb[1] - ca[1]) * axis[1]) / len;
    }
    net
}

/// Rigid motion in the plane (rotation + translation, least squares) taking `src` to `dst`;
/// applied to `x`. z follows the mean z change.
fn procrustes_apply(src: &[[f64; 3]], dst: &[[f64; 3]], x: [f64; 3]) -> [f64; 3] {
    let k = src.len() as f64;
    let mean = |ps: &[[f64; 3]], i: usize| ps.iter().map(|p| p[i]).sum::<f64>() / k;
    let (sa, sb, sz) = (
        [mean(src, 0), mean(src, 1)],
        [mean(dst, 0), mean(dst, 1)],
        mean(dst, 2) - mean(src, 2),
    );
    let (mut sin, mut cos) = (0.0, 0.0);
    for (a, b) in src.iter().zip(dst) {
        let (ax, ay) = (a[0] - sa[0], a[1] - sa[1]);
        let (bx, by) = (b[0] - sb[0], b[1] - sb[1]);
        cos += ax * bx + ay * by;
        sin += ax * by - ay * bx;
    }
    let th = sin.atan2(cos);
    let (s, c) = th.sin_cos();
    let (dx, dy) = (x[0] - sa[0], x[1] - sa[1]);
    [sb[0] + c * dx - s * dy, sb[1] + s * dx + c * dy, x[2] + sz]
}

/// Minimum-cost assignment of rows to columns (Hungarian method with potentials,
/// shortest augmenting paths; O(r²c)). Returns the column of each row; every row
/// gets one when rows ≤ columns, else every column gets one row.
pub(crate) fn min_cost_assignment(cost: &[Vec<f64>]) -> Vec<Option<usize>> {
    let rows = cost.len();
    let cols = cost.first().map_or(0, Vec::len);
    if rows == 0 || cols == 0 {
        return vec![None; rows];
    }
    if rows > cols {
        let t: Vec<Vec<f64>> = (0..cols)
            .map(|c| (0..rows).map(|r| cost[r][c]).collect())
            .collect();
        let by_col = min_cost_assignment(&t);
        let mut out = vec![None; rows];
        for (c, r) in by_col.into_iter().enumerate() {
            if let Some(r) = r {
                out[r] = Some(c);
            }
        }
        return out;
    }
    // 1-based e-maxx formulation: p[col] = row matched to col.
    let (n, m) = (rows, cols);
    let mut u = vec![0.0; n + 1];
    let mut v = vec![0.0; m + 1];
    let mut p = vec![0usize; m + 1];
    let mut way = vec![0usize; m + 1];
    for i in 1..=n {
        p[0] = i;
        let mut j0 = 0;
        let mut minv = vec![f64::INFINITY; m + 1];
        let mut used = vec![false; m + 1];
        loop {
            used[j0] = true;
            let i0 = p[j0];
            let mut delta = f64::INFINITY;
            let mut j1 = 0;
            for j in 1..=m {
                if !used[j] {
                    let cur = cost[i0 - 1][j - 1] - u[i0] - v[j];
                    if cur < minv[j] {
                        minv[j] = cur;
                        way[j] = j0;
                    }
                    if minv[j] < delta {
                        delta = minv[j];
                        j1 = j;
                    }
                }
            }
            if j1 == 0 {
                break;
            }
            for j in 0..=m {
                if used[j] {
                    u[p[j]] += delta;
                    v[j] -= delta;
                } else {
                    minv[j] -= delta;
                }
            }
            j0 = j1;
            if p[j0] == 0 {
                break;
            }
        }
        loop {
            let j1 = way[j0];
            p[j0] = p[j1];
            j0 = j1;
            if j0 == 0 {
                break;
            }
        }
    }
    let mut out = vec![None; n];
    for j in 1..=m {
        if p[j] != 0 {
            out[p[j] - 1] = Some(j - 1);
        }
    }
    out
}

/// Frame-to-frame tracking of the rig labels in one direction from the reference frame.
struct Tracker<'a> {
    rec: &'a MarkerTrajectories,
    geo: &'a RigGeometry,
    points: &'a [Vec<(usize, [f64; 3])>],
    gate: f64,
    swap_tol: f64,
    settings: &'a IdentitySettings,
    assign: &'a mut Vec<Vec<Option<usize>>>,
    report: &'a mut IdentityReport,
}

/// Per-label history in tracking order.
#[derive(Clone, Default)]
struct LabelHistory {
    /// Last two observations (frame, position), newest last.
    last: Option<(usize, [f64; 3])>,
    prev: Option<(usize, [f64; 3])>,
}

impl Tracker<'_> {
    fn pos(&self, f: usize, j: usize) -> Option<[f64; 3]> {
        self.assign[f][j].map(|p| self.points[f][p].1)
    }

    fn time(&self, f: usize) -> f64 {
        self.rec.stamps_ns[f] as f64 * 1e-9
    }

    /// Tracks from `start` (labelled) to the end (`forward`) or to frame 0.
    fn run(&mut self, start: usize, forward: bool) {
        let n = self.geo.n;
        let n_frames = self.points.len();
        let mut hist = vec![LabelHistory::default(); n];
        for (j, h) in hist.iter_mut().enumerate() {
            h.last = self.pos(start, j).map(|p| (start, p));
        }
        // Recent values of the rigid distances: consecutive markers, and markers of one actuator.
        let pairs: Vec<(usize, usize)> = (0..n)
            .flat_map(|a| (a + 1..n).map(move |b| (a, b)))
            .filter(|&(a, b)| b == a + 1 || self.geo.actuator[a] == self.geo.actuator[b])
            .collect();
        let mut windows: Vec<VecDeque<(usize, f64)>> = vec![VecDeque::new(); pairs.len()];
        self.push_distances(start, &pairs, &mut windows);
        let mut last_full_axis: Option<[f64; 2]> = self.axis(start);
        let frames: Vec<usize> = if forward {
            (start + 1..n_frames).collect()
        } else {
            (0..start).rev().collect()
        };
        for f in frames {
            let adjacent = |g: usize| g.abs_diff(f) == 1;
            let preds = self.predict(f, &hist, &adjacent);
            let any = preds.iter().any(|p| !p.is_empty());
            if !any {
                if self.restart(f, last_full_axis) {
                    for (j, h) in hist.iter_mut().enumerate() {
                        h.prev = None;
                        h.last = self.pos(f, j).map(|p| (f, p));
                    }
                    for w in windows.iter_mut() {
                        w.clear();
                    }
                    self.push_distances(f, &pairs, &mut windows);
                    last_full_axis = self.axis(f).or(last_full_axis);
                }
                continue;
            }
            let stats: Vec<PairStats> = windows.iter().map(PairStats::of).collect();
            self.match_frame(f, &preds, &hist, &adjacent);
            self.reacquire(f, &pairs, &stats, &preds);
            self.swap_check(f, &pairs, &stats, &preds);
            self.push_distances(f, &pairs, &mut windows);
            for (j, h) in hist.iter_mut().enumerate() {
                if let Some(p) = self.assign[f][j].map(|p| self.points[f][p].1) {
                    h.prev = h.last;
                    h.last = Some((f, p));
                }
            }
            if let Some(a) = self.axis(f) {
                last_full_axis = Some(a);
            }
        }
    }

    /// Tail→head direction in frame f, if the first and last labels are seen.
    fn axis(&self, f: usize) -> Option<[f64; 2]> {
        let (t, h) = (self.pos(f, 0)?, self.pos(f, self.geo.n - 1)?);
        Some([h[0] - t[0], h[1] - t[1]])
    }

    /// Constant-velocity prediction of label j at frame f, if it was seen at an adjacent frame
    /// or within the coasting limit.
    fn cv_prediction(&self, f: usize, h: &LabelHistory, coast: bool) -> Option<[f64; 3]> {
        let (fl, pl) = h.last?;
        let gap = fl.abs_diff(f);
        if gap != 1 && !(coast && gap <= self.settings.max_coast_frames + 1) {
            return None;
        }
        let Some((fp, pp)) = h.prev else {
            return Some(pl);
        };
        if fl.abs_diff(fp) > 2 {
            return Some(pl);
        }
        let dt = self.time(fl) - self.time(fp);
        if dt == 0.0 {
            return Some(pl);
        }
        let s = (self.time(f) - self.time(fl)) / dt;
        Some([
            pl[0] + s * (pl[0] - pp[0]),
            pl[1] + s * (pl[1] - pp[1]),
            pl[2] + s * (pl[2] - pp[2]),
        ])
    }

    /// Candidate positions of every label in frame f: constant velocity for labels seen in the
    /// previous frame; else the rigid prediction from the nearest markers along the rig
    /// and, within the coasting limit, the label's own constant-velocity extrapolation.
    fn predict(
        &self,
        f: usize,
        hist: &[LabelHistory],
        adjacent: &dyn Fn(usize) -> bool,
    ) -> Vec<Vec<[f64; 3]>> {
        let n = self.geo.n;
        // Continuing labels: constant velocity.
        let cv: Vec<Option<[f64; 3]>> = hist
            .iter()
            .map(|h| {
                h.last
                    .filter(|(g, _)| adjacent(*g))
                    .and_then(|_| self.cv_prediction(f, h, false))
            })
            .collect();
        let mut out: Vec<Vec<[f64; 3]>> = cv.iter().map(|p| p.iter().copied().collect()).collect();
        for j in 0..n {
            if !out[j].is_empty() {
                continue;
            }
            let Some((fj, pj)) = hist[j].last else {
                continue;
            };
            // Rigid motion of the (up to three) nearest markers along the rig seen at fj and
            // predicted now: the actuator mates, and across a boundary the neighbour, whose
            // interpolation is far less sensitive to bending than extrapolation.
            let mut mates: Vec<usize> = (0..n)
                .filter(|&k| k != j && cv[k].is_some() && self.assign[fj][k].is_some())
                .collect();
            mates.sort_by(|&a, &b| {
                let key = |k: usize| (self.geo.s_m[k] - self.geo.s_m[j]).abs();
                key(a).total_cmp(&key(b))
            });
            mates.truncate(3);
            if mates.len() >= 2 {
                let src: Vec<[f64; 3]> = mates.iter().filter_map(|&k| self.pos(fj, k)).collect();
                let dst: Vec<[f64; 3]> = mates.iter().filter_map(|&k| cv[k]).collect();
                out[j].push(procrustes_apply(&src, &dst, pj));
            }
            // Within the coasting limit the label's own constant-velocity extrapolation is
            // a second candidate (better than the rigid one when the mates are far along the rig).
            out[j].extend(self.cv_prediction(f, &hist[j], true));
        }
        out
    }

    fn match_frame(
        &mut self,
        f: usize,
        preds: &[Vec<[f64; 3]>],
        hist: &[LabelHistory],
        adjacent: &dyn Fn(usize) -> bool,
    ) {
        let pts = &self.points[f];
        let rows: Vec<usize> = (0..preds.len()).filter(|&j| !preds[j].is_empty()).collect();
        if pts.is_empty() || rows.is_empty() {
            return;
        }
        let g2 = self.gate * self.gate;
        let big = 1e6 * g2.max(f64::MIN_POSITIVE);
        let d: Vec<Vec<f64>> = rows
            .iter()
            .map(|&j| {
                pts.iter()
                    .map(|(_, q)| {
                        preds[j]
                            .iter()
                            .map(|p| dist(*p, *q))
                            .fold(f64::INFINITY, f64::min)
                    })
                    .collect()
            })
            .collect();
        let cost: Vec<Vec<f64>> = d
            .iter()
            .map(|r| {
                r.iter()
                    .map(|&x| if x <= self.gate { x * x } else { big })
                    .collect()
            })
            .collect();
        let sol = min_cost_assignment(&cost);
        let mut ambiguous = false;
        for (r, &j) in rows.iter().enumerate() {
            let within = d[r].iter().filter(|&&x| x <= self.gate).count();
            if within > 1 {
                ambiguous = true;
            }
            if let Some(c) = sol[r]
                && d[r][c] <= self.gate
            {
                self.assign[f][j] = Some(c);
                if !hist[j].last.is_some_and(|(g, _)| adjacent(g)) {
                    self.report.reidentified += 1;
                }
            }
        }
        for c in 0..pts.len() {
            if d.iter().filter(|r| r[c] <= self.gate).count() > 1 {
                ambiguous = true;
            }
        }
        // Second stage: labels still without a point against points nobody took,
        // with the wider re-acquisition gate.
        let wide = self.gate.max(0.5 * self.geo.min_spacing);
        let taken: Vec<usize> = self.assign[f].iter().flatten().copied().collect();
        let free_pts: Vec<usize> = (0..pts.len()).filter(|c| !taken.contains(c)).collect();
        let free_rows: Vec<usize> = (0..rows.len())
            .filter(|&r| self.assign[f][rows[r]].is_none())
            .collect();
        if !free_pts.is_empty() && !free_rows.is_empty() {
            let big = 1e6 * wide * wide;
            let cost: Vec<Vec<f64>> = free_rows
                .iter()
                .map(|&r| {
                    free_pts
                        .iter()
                        .map(|&c| {
                            if d[r][c] <= wide {
                                d[r][c].powi(2)
                            } else {
                                big
                            }
                        })
                        .collect()
                })
                .collect();
            let sol = min_cost_assignment(&cost);
            for (k, &r) in free_rows.iter().enumerate() {
                let within = free_pts.iter().filter(|&&c| d[r][c] <= wide).count();
                if within > 1 {
                    ambiguous = true;
                }
                if let Some(i) = sol[k]
                    && d[r][free_pts[i]] <= wide
                {
                    let j = rows[r];
                    self.assign[f][j] = Some(free_pts[i]);
                    self.report.reidentified += 1;
                }
            }
        }
        if ambiguous {
            self.report.ambiguous_frames.push(f);
        }
    }

    fn push_distances(
        &self,
        f: usize,
        pairs: &[(usize, usize)],
        windows: &mut [VecDeque<(usize, f64)>],
    ) {
        for (w, &(a, b)) in windows.iter_mut().zip(pairs) {
            if let (Some(pa), Some(pb)) = (self.pos(f, a), self.pos(f, b)) {
                w.push_back((f, dist(pa, pb)));
                if w.len() > self.settings.swap_window {
                    w.pop_front();
                }
            }
        }
    }

    /// Geometric re-acquisition of labels still missing in frame f, independent of how
    /// long they were gone: [`Tracker::solve_subset`] over the missing labels and the
    /// points nobody took.
    fn reacquire(
        &mut self,
        f: usize,
        pairs: &[(usize, usize)],
        stats: &[PairStats],
        preds: &[Vec<[f64; 3]>],
    ) {
        let n = self.geo.n;
        let taken: Vec<usize> = self.assign[f].iter().flatten().copied().collect();
        let free_pts: Vec<usize> = (0..self.points[f].len())
            .filter(|c| !taken.contains(c))
            .collect();
        let free_labels: Vec<usize> = (0..n).filter(|&j| self.assign[f][j].is_none()).collect();
        let Some((count, choice)) =
            self.solve_subset(f, &free_labels, &free_pts, pairs, stats, preds)
        else {
            return;
        };
        if count == 0 {
            return;
        }
        for (&j, c) in free_labels.iter().zip(choice) {
            if let Some(p) = c {
                self.assign[f][j] = Some(p);
                self.report.reidentified += 1;
            }
        }
    }

    /// Gives the labels `labels` points among `cands` (or none) jointly, by exhaustive
    /// search, the other labels of frame f held fixed: every rigid distance involved
    /// (consecutive markers, markers of one actuator) must agree with its last
    /// measured value within the swap tolerance plus three times its typical rate of
    /// change times the age of that value (the reference spacing ±25 % where none is
    /// known yet), and every label given needs two such distances, or one and a
    /// motion prediction within the smallest rig spacing. Most labels given wins,
    /// then the least squared misfit. Returns (labels given, point of each label), or
    /// None when the search would be too large.
    fn solve_subset(
        &self,
        f: usize,
        labels: &[usize],
        cands: &[usize],
        pairs: &[(usize, usize)],
        stats: &[PairStats],
        preds: &[Vec<[f64; 3]>],
    ) -> Option<(usize, Vec<Option<usize>>)> {
        if cands.is_empty()
            || labels.is_empty()
            || labels.len() > 6
            || cands.len() > 8
            || (cands.len() + 1).pow(labels.len() as u32) > 100_000
        {
            return None;
        }
        let pts = &self.points[f];
        let expect: Vec<(f64, f64)> = pairs
            .iter()
            .zip(stats)
            .map(|(&(a, b), m)| match m.last {
                Some((g, d)) => (d, self.swap_tol + 3.0 * m.rate * g.abs_diff(f) as f64),
                None => {
                    let e = (self.geo.s_m[b] - self.geo.s_m[a]).abs();
                    (e, 0.25 * e)
                }
            })
            .collect();
        let near: Vec<Vec<bool>> = labels
            .iter()
            .map(|&j| {
                cands
                    .iter()
                    .map(|&c| {
                        preds[j]
                            .iter()
                            .any(|p| dist(*p, pts[c].1) <= self.geo.min_spacing)
                    })
                    .collect()
            })
            .collect();
        let mut fixed: Vec<Option<[f64; 3]>> =
            self.assign[f].iter().map(|a| a.map(|p| pts[p].1)).collect();
        for &j in labels {
            fixed[j] = None;
        }
        let mut search = Reacquire {
            near: &near,
            pts,
            free_labels: labels,
            free_pts: cands,
            fixed,
            pairs,
            expect: &expect,
            choice: Vec::new(),
            used: vec![false; cands.len()],
            best: (0, f64::INFINITY, Vec::new()),
        };
        search.dfs();
        let (count, _, choice) = search.best;
        let choice = if count == 0 {
            vec![None; labels.len()]
        } else {
            choice.into_iter().map(|c| c.map(|i| cands[i])).collect()
        };
        Some((count, choice))
    }

    /// Label-swap check of frame f: a rigid distance (consecutive markers, or two
    /// markers of one actuator) that jumps away from its last value by more than
    /// the tolerance of [`Tracker::solve_subset`] marks its two labels; those labels'
    /// and the missing labels' assignment is re-solved against the rigid distances over their points and the
    /// points nobody took. An equally complete, consistent alternative replaces the
    /// tracker's assignment and counts as a repaired swap.
    fn swap_check(
        &mut self,
        f: usize,
        pairs: &[(usize, usize)],
        stats: &[PairStats],
        preds: &[Vec<[f64; 3]>],
    ) {
        let mut suspects: Vec<usize> = Vec::new();
        for (&(a, b), m) in pairs.iter().zip(stats) {
            let (Some(pa), Some(pb), Some((g, d))) = (self.pos(f, a), self.pos(f, b), m.last)
            else {
                continue;
            };
            let tol = self.swap_tol + 3.0 * m.rate * g.abs_diff(f) as f64;
            if (dist(pa, pb) - d).abs() > tol {
                suspects.extend([a, b]);
            }
        }
        if suspects.is_empty() {
            return;
        }
        // A label that lost its point to a neighbour is missing now: it takes part too.
        suspects.extend((0..self.geo.n).filter(|&j| self.assign[f][j].is_none()));
        suspects.sort_unstable();
        suspects.dedup();
        let taken: Vec<usize> = self.assign[f].iter().flatten().copied().collect();
        let mut cands: Vec<usize> = suspects.iter().filter_map(|&j| self.assign[f][j]).collect();
        cands.extend((0..self.points[f].len()).filter(|c| !taken.contains(c)));
        let current: Vec<Option<usize>> = suspects.iter().map(|&j| self.assign[f][j]).collect();
        let have = current.iter().filter(|c| c.is_some()).count();
        let Some((count, choice)) = self.solve_subset(f, &suspects, &cands, pairs, stats, preds)
        else {
            return;
        };
        if count >= have && choice != current {
            for (&j, c) in suspects.iter().zip(&choice) {
                self.assign[f][j] = *c;
            }
            self.report.swaps_repaired += 1;
        } else if count < have {
            self.report.ambiguous_frames.push(f);
        }
    }

    /// Starts labelling afresh at frame f from geometry; oriented like `axis` when given.
    fn restart(&mut self, f: usize, axis: Option<[f64; 2]>) -> bool {
        let n = self.geo.n;
        if !(n..=n + MAX_EXTRA_POINTS).contains(&self.points[f].len()) {
            return false;
        }
        let pos: Vec<[f64; 3]> = self.points[f].iter().map(|p| p.1).collect();
        let (mut order, cost) = self.geo.label_points(&pos);
        if (cost / self.geo.n_terms() as f64).sqrt() >= MAX_SPACING_RMS {
            return false;
        }
        let rev: Vec<usize> = order.iter().rev().copied().collect();
        let rev_cost = self.geo.cost_of(&pos, &rev);
        let dir = |o: &[usize]| {
            [
                pos[o[n - 1]][0] - pos[o[0]][0],
                pos[o[n - 1]][1] - pos[o[0]][1],
            ]
        };
        let flip = match axis {
            Some(a) if self.geo.symmetric => {
                let d = dir(&order);
                d[0] * a[0] + d[1] * a[1] < 0.0
            }
            _ => rev_cost < cost,
        };
        if flip {
            order = rev;
        }
        for (j, &p) in order.iter().enumerate() {
            self.assign[f][j] = Some(p);
        }
        self.report.starts.push(f);
        true
    }
}

/// Separation (in stored values) of the differences that estimate a distance's rate of change.
const RATE_BASELINE: usize = 8;

/// Running statistics of one rigid distance.
struct PairStats {
    /// Last measured (frame, distance).
    last: Option<(usize, f64)>,
    /// Median rate of change, metres per frame.
    rate: f64,
}

impl PairStats {
    fn of(w: &VecDeque<(usize, f64)>) -> Self {
        // Over RATE_BASELINE values, so that the noise of single frames averages out.
        let mut rates: Vec<f64> = w
            .iter()
            .zip(w.iter().skip(RATE_BASELINE))
            .map(|(a, b)| (b.1 - a.1).abs() / (a.0.abs_diff(b.0).max(1)) as f64)
            .collect();
        PairStats {
            last: w.back().copied(),
            rate: median(&mut rates).unwrap_or(0.0),
        }
    }
}

/// The exhaustive search of [`Tracker::solve_subset`].
struct Reacquire<'a> {
    pts: &'a [(usize, [f64; 3])],
    free_labels: &'a [usize],
    free_pts: &'a [usize],
    /// Whether free point i lies within the smallest rig spacing of a prediction of free label k.
    near: &'a [Vec<bool>],
    /// Positions of the labels already given in this frame (by label).
    fixed: Vec<Option<[f64; 3]>>,
    pairs: &'a [(usize, usize)],
    expect: &'a [(f64, f64)],
    /// Choice so far: index into `free_pts` or None, per free label.
    choice: Vec<Option<usize>>,
    used: Vec<bool>,
    /// (labels given, misfit, choice).
    best: (usize, f64, Vec<Option<usize>>),
}

impl Reacquire<'_> {
    fn dfs(&mut self) {
        let k = self.choice.len();
        if k == self.free_labels.len() {
            self.score();
            return;
        }
        for c in 0..self.free_pts.len() {
            if self.used[c] {
                continue;
            }
            self.used[c] = true;
            self.choice.push(Some(c));
            self.dfs();
            self.choice.pop();
            self.used[c] = false;
        }
        self.choice.push(None);
        self.dfs();
        self.choice.pop();
    }

    fn score(&mut self) {
        let mut pos = self.fixed.clone();
        for (&j, c) in self.free_labels.iter().zip(&self.choice) {
            pos[j] = c.map(|i| self.pts[self.free_pts[i]].1);
        }
        let mut support = vec![0usize; pos.len()];
        let mut misfit = 0.0;
        for (&(a, b), &(e, tol)) in self.pairs.iter().zip(self.expect) {
            let (Some(pa), Some(pb)) = (pos[a], pos[b]) else {
                continue;
            };
            let new_a = self.fixed[a].is_none();
            let new_b = self.fixed[b].is_none();
            if !(new_a || new_b) {
                continue;
            }
            let dd = (dist(pa, pb) - e).abs();
            if dd > tol {
                return;
            }
            misfit += dd * dd;
            support[a] += 1;
            support[b] += 1;
        }
        let mut count = 0;
        for (k, (&j, c)) in self.free_labels.iter().zip(&self.choice).enumerate() {
            if let Some(i) = c {
                // One rigid distance leaves a circle of positions: then the point must also
                // be near a motion prediction.
                if support[j] < 2 && !(support[j] == 1 && self.near[k][*i]) {
                    return;
                }
                count += 1;
            }
        }
        if count > self.best.0 || (count == self.best.0 && count > 0 && misfit < self.best.1) {
            self.best = (count, misfit, self.choice.clone());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn assignment_is_optimal_on_small_cases() {
        let cost = vec![
            vec![4.0, 1.0, 3.0],
            vec![2.0, 0.0, 5.0],
            vec![3.0, 2.0, 2.0],
        ];
        let sol = min_cost_assignment(&cost);
        let total: f64 = sol
            .iter()
            .enumerate()
            .map(|(r, c)| cost[r][c.expect("assigned")])
            .sum();
        assert_eq!(total, 5.0);
        // Rectangular both ways.
        let wide = vec![vec![9.0, 1.0, 8.0, 7.0], vec![1.0, 9.0, 8.0, 7.0]];
        assert_eq!(min_cost_assignment(&wide), vec![Some(1), Some(0)]);
        let tall: Vec<Vec<f64>> = (0..4)
            .map(|c| wide.iter().map(|r| r[c]).collect())
            .collect();
        assert_eq!(
            min_cost_assignment(&tall),
            vec![Some(1), Some(0), None, None]
        );
    }

    #[test]
    fn procrustes_recovers_a_rotation() {
        let src = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]];
        let (s, c) = 0.7f64.sin_cos();
        let rot = |p: [f64; 3]| {
            [
                3.0 + c * p[0] - s * p[1],
                -1.0 + s * p[0] + c * p[1],
                p[2] + 0.5,
            ]
        };
        let dst: Vec<[f64; 3]> = src.iter().map(|&p| rot(p)).collect();
        let x = [0.3, -0.4, 0.0];
        let got = procrustes_apply(&src, &dst, x);
        let want = rot(x);
        for k in 0..3 {
            assert!((got[k] - want[k]).abs() < 1e-12, "{got:?} vs {want:?}");
        }
    }
}
