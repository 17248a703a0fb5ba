//! Shape grids and fields of connection, metric and CCF, evaluated in parallel.
//!
//! Every grid point is computed independently by the same deterministic code,
//! so a field is bit-identical whether it is computed on one thread or many.

use rayon::prelude::*;

use crate::ccf::connection_and_curvature;
use crate::error::{Error, Result};
use crate::observe::{Event, Flow, Observer, Watch};
use crate::system::System;

/// A tensor grid over the shape space: one axis of values per shape variable.
/// Points are ordered C-style: the first shape variable varies slowest.
#[derive(Debug, Clone, PartialEq)]
pub struct ShapeGrid {
    axes: Vec<Vec<f64>>,
}

impl ShapeGrid {
    /// A grid from explicit axes (each non-empty and finite).
    pub fn new(axes: Vec<Vec<f64>>) -> Result<Self> {
        if axes.is_empty() || axes.iter().any(|a| a.is_empty()) {
            return Err(Error::invalid(
                "grid",
                "every axis needs at least one point",
            ));
        }
        if axes.iter().flatten().any(|v| !v.is_finite()) {
            return Err(Error::invalid("grid", "axis values must be finite"));
        }
        Ok(Self { axes })
    }

    /// `n` evenly spaced points over [lo, hi] on every one of `m` axes.
    pub fn uniform(m: usize, n: usize, lo: f64, hi: f64) -> Result<Self> {
        Self::uniform_ranges(n, &vec![(lo, hi); m])
    }

    /// `n` evenly spaced points on each axis over the given ranges.
    pub fn uniform_ranges(n: usize, ranges: &[(f64, f64)]) -> Result<Self> {
        if n < 2 {
            return Err(Error::invalid(
                "grid",
                format!("need at least 2 points per axis, got {n}"),
            ));
        }
        if ranges
            .iter()
            .any(|(lo, hi)| !(lo.is_finite() && hi.is_finite() && lo < hi))
        {
            return Err(Error::invalid(
                "range",
                format!("need finite lo < hi, got {ranges:?}"),
            ));
        }
        let axes = ranges
            .iter()
            .map(|&(lo, hi)| {
                (0..n)
                    .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
                    .collect()
            })
            .collect();
        Self::new(axes)
    }

    /// The 2-D slice of the uniform n-point grid over `ranges`: its axes `pair` = (i, j)
    /// (0-based, i < j), every other shape variable k held at the single value `fixed[k]`
    /// (`fixed[i]`, `fixed[j]` unused). Its points are the full grid's wherever the held
    /// values are nodes of it (the CLI's `--slice I,J --at-fixed`, Python's `slice=`).
    pub fn plane_slice(
        n: usize,
        ranges: &[(f64, f64)],
        pair: (usize, usize),
        fixed: &[f64],
    ) -> Result<Self> {
        let full = Self::uniform_ranges(n, ranges)?;
        let m = full.dim();
        let (i, j) = pair;
        if !(i < j && j < m) || fixed.len() != m {
            return Err(Error::invalid(
                "grid.slice",
                format!(
                    "a slice needs a pair i < j < {m} and {m} held values, got ({i}, {j}) and {}",
                    fixed.len()
                ),
            ));
        }
        let axes = (0..m)
            .map(|k| {
                if k == i || k == j {
                    full.axes[k].clone()
                } else {
                    vec![fixed[k]]
                }
            })
            .collect();
        Self::new(axes)
    }

    /// The axes.
    pub fn axes(&self) -> &[Vec<f64>] {
        &self.axes
    }

    /// Number of shape variables.
    pub fn dim(&self) -> usize {
        self.axes.len()
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.axes.iter().map(Vec::len).product()
    }

    /// Whether the grid has no points (never, for a constructed grid).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The shape at flat index `idx`.
    pub fn point(&self, mut idx: usize) -> Vec<f64> {
        let mut p = vec![0.0; self.axes.len()];
        for d in (0..self.axes.len()).rev() {
            let n = self.axes[d].len();
            p[d] = self.axes[d][idx % n];
            idx /= n;
        }
        p
    }
}

/// How to spread a grid over threads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Parallelism {
    /// One thread, in order.
    Sequential,
    /// The current rayon pool.
    #[default]
    Rayon,
}

/// What to compute at each grid point.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldContents {
    /// The power metric.
    pub metric: bool,
    /// The constraint curvature function.
    pub ccf: bool,
}

/// A, M and the CCF sampled on a grid.
#[derive(Debug, Clone)]
pub struct ConnectionField {
    /// The grid.
    pub grid: ShapeGrid,
    /// Shape variables m.
    pub m: usize,
    /// A at each point, flat: point-major, then row (x, y, θ), then column: len × 3 × m.
    pub connection: Vec<f64>,
    /// M at each point, point-major, row-major: len × m × m (empty if not asked for).
    pub metric: Vec<f64>,
    /// CCF at each point: len × pairs × 3 (empty if not asked for).
    pub ccf: Vec<f64>,
}

impl System {
    /// Evaluates A (and optionally M and the CCF) on every grid point.
    ///
    /// `progress` is called once per finished point (from any thread). The
    /// first failing point, in grid order, is reported.
    pub fn field(
        &self,
        grid: &ShapeGrid,
        contents: FieldContents,
        parallelism: Parallelism,
        progress: Option<&(dyn Fn() + Sync)>,
    ) -> Result<ConnectionField> {
        let observer = |e: Event<'_>| {
            if let (Event::Progress { .. }, Some(p)) = (e, progress) {
                p();
            }
            Flow::Continue
        };
        self.field_observed(grid, contents, parallelism, &observer)
    }

    /// [`System::field`] reporting to `observer`: one [`Event::Progress`] per finished point
    /// (from any thread, `total` = the grid's points). When the observer answers
    /// [`Flow::Stop`], points not yet started are skipped and the result is
    /// Err([`Error::Cancelled`]); a failing point is reported before a stop.
    pub fn field_observed(
        &self,
        grid: &ShapeGrid,
        contents: FieldContents,
        parallelism: Parallelism,
        observer: &dyn Observer,
    ) -> Result<ConnectionField> {
        let watch = Watch::new(observer, grid.len() as u64);
        if grid.dim() != self.n_shapes() {
            return Err(Error::ShapeDimension {
                expected: self.n_shapes(),
                got: grid.dim(),
            });
        }
        let m = self.n_shapes();
        let pairs = m * (m - 1) / 2;
        let n_a = 3 * m;
        let n_m = if contents.metric { m * m } else { 0 };
        let n_c = if contents.ccf { 3 * pairs } else { 0 };
        let stride = n_a + n_m + n_c;
        // each point writes its own slice of one buffer: no per-point allocation
        // crosses threads, and the order of the output is the grid's
        let one = |idx: usize, out: &mut [f64]| -> Result<()> {
            watch.check()?;
            let alpha = grid.point(idx);
            // with the CCF, one differentiated pass gives A, M and ∂A together
            let (point, ccf) = if contents.ccf {
                let (point, ccf) = connection_and_curvature(self, &alpha)?;
                let point = match point {
                    Some(p) => p,
                    None => self.evaluate(&alpha)?,
                };
                (point, ccf)
            } else {
                (self.evaluate(&alpha)?, Vec::new())
            };
            for r in 0..3 {
                for c in 0..m {
                    out[r * m + c] = point.connection[(r, c)];
                }
            }
            if contents.metric {
                for k in 0..m * m {
                    out[n_a + k] = point.metric[(k / m, k % m)];
                }
            }
            if contents.ccf {
                for (p, v) in ccf.iter().enumerate() {
                    out[n_a + n_m + 3 * p..n_a + n_m + 3 * p + 3].copy_from_slice(&[v.x, v.y, v.z]);
                }
            }
            watch.tick()
        };
        let mut values = vec![0.0; grid.len() * stride];
        // the first failing point in grid order; a stop only when no point failed
        let failure = |idx: usize, out: &mut [f64]| match one(idx, out) {
            Err(Error::Cancelled) | Ok(()) => None,
            Err(e) => Some((idx, e)),
        };
        let first_error = match parallelism {
            Parallelism::Sequential => values
                .chunks_mut(stride)
                .enumerate()
                .find_map(|(idx, out)| failure(idx, out)),
            Parallelism::Rayon => values
                .par_chunks_mut(stride)
                .enumerate()
                .filter_map(|(idx, out)| failure(idx, out))
                .min_by_key(|(idx, _)| *idx),
        };
        if let Some((_, e)) = first_error {
            return Err(e);
        }
        watch.check()?;
        let mut field = ConnectionField {
            grid: grid.clone(),
            m,
            connection: Vec::with_capacity(grid.len() * n_a),
            metric: Vec::with_capacity(grid.len() * n_m),
            ccf: Vec::with_capacity(grid.len() * n_c),
        };
        for chunk in values.chunks(stride) {
            field.connection.extend_from_slice(&chunk[..n_a]);
            field.metric.extend_from_slice(&chunk[n_a..n_a + n_m]);
            field.ccf.extend_from_slice(&chunk[n_a + n_m..]);
        }
        Ok(field)
    }
}
