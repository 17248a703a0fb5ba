//! Labelling a reference frame from the rig's geometry alone: its reference spacings
//! and the branch-and-bound search of the labelling of least misfit Σ ((d − e)/e)².

use super::*;

/// Largest accepted RMS relative spacing misfit of a reference frame.
pub(super) const MAX_SPACING_RMS: f64 = 0.25;

/// Frames tried as the reference before giving up (each costs a branch-and-bound search).
pub(super) const MAX_REFERENCE_TRIES: usize = 1000;

/// Stray points beyond the rig's markers a frame may show and still be labelled from geometry.
pub(super) const MAX_EXTRA_POINTS: usize = 4;

/// Reference spacings of the rig.
pub(super) struct RigGeometry {
    /// Number of markers.
    pub(super) n: usize,
    /// Actuator index of each marker (rig order).
    pub(super) actuator: Vec<usize>,
    /// Reference arc position of each marker, metres.
    pub(super) s_m: Vec<f64>,
    /// Smallest of them.
    pub(super) min_spacing: f64,
    /// Whether the spacing pattern reads the same from both ends.
    pub(super) symmetric: bool,
}

impl RigGeometry {
    pub(super) fn new(rig: &Rig) -> Self {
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
    pub(super) fn constraints(&self) -> Vec<Vec<(usize, f64)>> {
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
    pub(super) fn cost_of(&self, pos: &[[f64; 3]], order: &[usize]) -> f64 {
        self.constraints()
            .iter()
            .enumerate()
            .flat_map(|(k, c)| c.iter().map(move |&(i, e)| (i, k, e)))
            .map(|(i, k, e)| ((dist(pos[order[i]], pos[order[k]]) - e) / e).powi(2))
            .sum()
    }

    /// Number of constraint terms (for the RMS misfit).
    pub(super) fn n_terms(&self) -> usize {
        self.constraints().iter().map(Vec::len).sum()
    }

    /// The labelling of least misfit of `pos` (at least n points; the others are left
    /// out), by depth-first branch and bound over labels tail to head, and its misfit.
    pub(super) fn label_points(&self, pos: &[[f64; 3]]) -> (Vec<usize>, f64) {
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
pub(super) struct LabelSearch<'a> {
    pub(super) pos: &'a [[f64; 3]],
    pub(super) cons: &'a [Vec<(usize, f64)>],
    pub(super) order: Vec<usize>,
    pub(super) used: Vec<bool>,
    pub(super) best: (Vec<usize>, f64),
    pub(super) budget: usize,
}

impl LabelSearch<'_> {
    pub(super) fn dfs(&mut self, cost: f64) {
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
