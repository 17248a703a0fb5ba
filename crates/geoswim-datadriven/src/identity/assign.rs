//! Geometric helpers of the identity repair: distances, median frame step, net motion
//! towards the head, planar Procrustes, and the Hungarian minimum-cost assignment.

pub(super) fn dist(a: [f64; 3], b: [f64; 3]) -> f64 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

/// Median over frames of the nearest-neighbour distance from each point to the previous frame's points.
pub(super) fn median_step(points: &[Vec<(usize, [f64; 3])>]) -> f64 {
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

pub(super) fn median(v: &mut [f64]) -> Option<f64> {
    if v.is_empty() {
        return None;
    }
    v.sort_by(|a, b| a.total_cmp(b));
    Some(v[v.len() / 2])
}

/// Net centroid displacement along the tail→head axis over consecutive frames where every label is seen.
pub(super) fn net_motion_towards_head(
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
pub(super) fn procrustes_apply(src: &[[f64; 3]], dst: &[[f64; 3]], x: [f64; 3]) -> [f64; 3] {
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
