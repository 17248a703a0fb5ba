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

mod assign;
mod label;
#[cfg(test)]
mod tests;
mod track;

use assign::*;
use label::*;
use track::*;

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
