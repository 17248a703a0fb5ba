//! Frame-to-frame tracking of the rig labels (assignment, gap bridging by rigid motion),
//! geometric re-acquisition and the swap check (steps 3–5 of the module documentation).

use std::collections::VecDeque;

use super::*;

/// Frame-to-frame tracking of the rig labels in one direction from the reference frame.
pub(super) struct Tracker<'a> {
    pub(super) rec: &'a MarkerTrajectories,
    pub(super) geo: &'a RigGeometry,
    pub(super) points: &'a [Vec<(usize, [f64; 3])>],
    pub(super) gate: f64,
    pub(super) swap_tol: f64,
    pub(super) settings: &'a IdentitySettings,
    pub(super) assign: &'a mut Vec<Vec<Option<usize>>>,
    pub(super) report: &'a mut IdentityReport,
}

/// Per-label history in tracking order.
#[derive(Clone, Default)]
pub(super) struct LabelHistory {
    /// Last two observations (frame, position), newest last.
    pub(super) last: Option<(usize, [f64; 3])>,
    pub(super) prev: Option<(usize, [f64; 3])>,
}

impl Tracker<'_> {
    pub(super) fn pos(&self, f: usize, j: usize) -> Option<[f64; 3]> {
        self.assign[f][j].map(|p| self.points[f][p].1)
    }

    pub(super) fn time(&self, f: usize) -> f64 {
        self.rec.stamps_ns[f] as f64 * 1e-9
    }

    /// Tracks from `start` (labelled) to the end (`forward`) or to frame 0.
    pub(super) fn run(&mut self, start: usize, forward: bool) {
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
    pub(super) fn axis(&self, f: usize) -> Option<[f64; 2]> {
        let (t, h) = (self.pos(f, 0)?, self.pos(f, self.geo.n - 1)?);
        Some([h[0] - t[0], h[1] - t[1]])
    }

    /// Constant-velocity prediction of label j at frame f, if it was seen at an adjacent frame
    /// or within the coasting limit.
    pub(super) fn cv_prediction(
        &self,
        f: usize,
        h: &LabelHistory,
        coast: bool,
    ) -> Option<[f64; 3]> {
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
    pub(super) fn predict(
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

    pub(super) fn match_frame(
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

    pub(super) fn push_distances(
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
    pub(super) fn reacquire(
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
    pub(super) fn solve_subset(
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
    pub(super) fn swap_check(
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
    pub(super) fn restart(&mut self, f: usize, axis: Option<[f64; 2]>) -> bool {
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
pub(super) const RATE_BASELINE: usize = 8;

/// Running statistics of one rigid distance.
pub(super) struct PairStats {
    /// Last measured (frame, distance).
    pub(super) last: Option<(usize, f64)>,
    /// Median rate of change, metres per frame.
    pub(super) rate: f64,
}

impl PairStats {
    pub(super) fn of(w: &VecDeque<(usize, f64)>) -> Self {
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
pub(super) struct Reacquire<'a> {
    pub(super) pts: &'a [(usize, [f64; 3])],
    pub(super) free_labels: &'a [usize],
    pub(super) free_pts: &'a [usize],
    /// Whether free point i lies within the smallest rig spacing of a prediction of free label k.
    pub(super) near: &'a [Vec<bool>],
    /// Positions of the labels already given in this frame (by label).
    pub(super) fixed: Vec<Option<[f64; 3]>>,
    pub(super) pairs: &'a [(usize, usize)],
    pub(super) expect: &'a [(f64, f64)],
    /// Choice so far: index into `free_pts` or None, per free label.
    pub(super) choice: Vec<Option<usize>>,
    pub(super) used: Vec<bool>,
    /// (labels given, misfit, choice).
    pub(super) best: (usize, f64, Vec<Option<usize>>),
}

impl Reacquire<'_> {
    pub(super) fn dfs(&mut self) {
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

    pub(super) fn score(&mut self) {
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
