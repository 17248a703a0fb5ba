//! From markers to shape and body pose (docs/physics.md §2 and §5, "Shape and motion measured from markers").
//!
//! Per frame and actuator:
//! - `piecewise-circle-fit`: a circle through the actuator's markers (Pratt's
//!   algebraic fit, whose parameters stay finite in the straight-line limit).
//!   The tangent turns by Δθ between the outermost markers; the shape is
//!   α = Δθ / Δs (radians per body length of *reference* arc, Δs the
//!   difference of `marker_s`), independent of stretch, and the stretch is
//!   λ = arc / (Δs L) with arc = chord · (Δθ/2) / sin(Δθ/2).
//! - `link-angles`: a straight line through each link's markers; the shape is
//!   the joint angles αⱼ = θⱼ₊₁ − θⱼ, tail to head.
//! - `link-modes`: the joint angles φⱼ as for `link-angles`, projected by least squares onto
//!   the rig's curvature modes ([`crate::modal`]); the shape is the mode amplitudes α̂ and
//!   [`FrameShape::mode_residual_rad`] the RMS joint residual ‖φ − Bα̂‖/√(N − 1).
//!
//! For links, the midpoint frame's heading is that of the link holding u = 0, or, when
//! u = 0 is a joint (an even number of equal links), the mean of the two links' headings
//! (the core's [`geoswim_core::LinkChain`] convention).
//!
//! The body pose: the model backbone rebuilt from the measured (α, λ) — arcs
//! (or links) tiling [−½, ½] at [`Rig::actuator_extents`] — placed on the
//! markers by a least-squares rigid fit (2-D Procrustes). That is the
//! midpoint frame h(0); the `com-mean` frame adds the centroid and mean
//! tangent angle of the rebuilt backbone (means over reference arc length).

use geoswim_core::BaseFrame;

use crate::error::{Error, Result};
use crate::markers::MarkerTrajectories;
use crate::modal::ModeProjection;
use crate::rig::{Rig, ShapeModel};

/// The shape and pose measured in one frame.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameShape {
    /// Shape α (model units); NaN if the frame could not be measured.
    pub alpha: Vec<f64>,
    /// Stretch λ per actuator (1 for links).
    pub stretch: Vec<f64>,
    /// Physical arc length of each actuator over its whole extent, metres.
    pub arc_length: Vec<f64>,
    /// World pose (x, y \[m\], θ \[rad\], wrapped to (−π, π]) of the chosen base frame.
    pub pose: [f64; 3],
    /// RMS distance between the markers and the rebuilt backbone, metres.
    pub fit_rms_m: f64,
    /// Whether every actuator had enough visible markers.
    pub valid: bool,
    /// `link-modes`: RMS over the joints of the measured joint angles minus their projection
    /// onto the modes, radians (how far the robot left the mode space); NaN otherwise.
    pub mode_residual_rad: f64,
}

/// Shape extraction for a whole recording.
#[derive(Debug, Clone)]
pub struct ShapeExtractor {
    rig: Rig,
    frame: BaseFrame,
    columns: Vec<Vec<usize>>,
    projection: Option<ModeProjection>,
}

/// One fitted circle (or line) in Pratt's form A(x² + y²) + Bx + Cy + D = 0,
/// normalised so that B² + C² − 4AD = 1: then ∇F = (2Ax + B, 2Ay + C) is the
/// unit normal on the curve, for circles and lines alike.
#[derive(Debug, Clone, Copy)]
struct PrattCircle {
    a: f64,
    b: f64,
    c: f64,
    /// Kept for completeness of the circle; only the normal is used.
    #[allow(dead_code)]
    d: f64,
}

impl PrattCircle {
    fn normal(&self, p: [f64; 2]) -> [f64; 2] {
        [2.0 * self.a * p[0] + self.b, 2.0 * self.a * p[1] + self.c]
    }
}

/// Pratt's fit (Chernov's SVD formulation) to points already centred and scaled to O(1).
/// Three points have an exact circle: [`circle_through_three`].
fn pratt_fit(points: &[[f64; 2]]) -> Option<PrattCircle> {
    use nalgebra::{DMatrix, Matrix4, Vector4};
    let n = points.len();
    if n < 3 {
        return None;
    }
    if n == 3 {
        return normalised(circle_through_three(points));
    }
    // At least four rows (zero rows change nothing) so that V is 4×4.
    let mut z = DMatrix::<f64>::zeros(n.max(4), 4);
    for (i, p) in points.iter().enumerate() {
        z[(i, 0)] = p[0] * p[0] + p[1] * p[1];
        z[(i, 1)] = p[0];
        z[(i, 2)] = p[1];
        z[(i, 3)] = 1.0;
    }
    let svd = z.svd(false, true);
    let v_t = svd.v_t?;
    let s = svd.singular_values;
    // nalgebra does not sort singular values: find the order.
    let mut order: Vec<usize> = (0..s.len()).collect();
    order.sort_by(|&i, &j| s[j].total_cmp(&s[i]));
    let smax = s[order[0]];
    let v = |k: usize| -> Vector4<f64> {
        Vector4::new(v_t[(k, 0)], v_t[(k, 1)], v_t[(k, 2)], v_t[(k, 3)])
    };
    let raw = if n == 3 || s[order[3]] < 1e-12 * smax {
        // Exact fit: the null vector of Z.
        v(order[3])
    } else {
        // Y = V S Vᵀ; the eigenvector of Y B⁻¹ Y with the smallest positive eigenvalue, then a = Y⁻¹ a*.
        let mut vm = Matrix4::zeros();
        let mut sm = Matrix4::zeros();
        for (col, &k) in order.iter().enumerate() {
            vm.set_column(col, &v(k));
            sm[(col, col)] = s[k];
        }
        let y = vm * sm * vm.transpose();
        let b_inv = Matrix4::new(
            0.0, 0.0, 0.0, -0.5, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, -0.5, 0.0, 0.0, 0.0,
        );
        let eig = (y * b_inv * y).symmetric_eigen();
        let mut best: Option<(f64, usize)> = None;
        for k in 0..4 {
            let e = eig.eigenvalues[k];
            if e > 0.0 && best.is_none_or(|(b, _)| e < b) {
                best = Some((e, k));
            }
        }
        let (_, k) = best?;
        let a_star: Vector4<f64> = eig.eigenvectors.column(k).into_owned();
        let vm_inv_s = {
            let mut si = Matrix4::zeros();
            for c in 0..4 {
                si[(c, c)] = 1.0 / sm[(c, c)];
            }
            vm * si * vm.transpose()
        };
        vm_inv_s * a_star
    };
    normalised([raw[0], raw[1], raw[2], raw[3]])
}

/// The circle (or line) A(x² + y²) + Bx + Cy + D = 0 through three points: the null vector of
/// the 3×4 matrix Z with rows (xᵢ² + yᵢ², xᵢ, yᵢ, 1) — the vector of its signed 3×3 minors,
///
///   (A, B, C, D) = (det Z₁₂₃, −det Z₀₂₃, det Z₀₁₃, −det Z₀₁₂),
///
/// Z_jkl the columns j, k, l of Z (Z·(A, B, C, D) = 0 row by row: each row's product is the
/// determinant of a 4×4 matrix with that row twice). It is the exact fit that the SVD of Z
/// gives for three points (its null vector), up to scale and sign, at a fraction of the cost.
fn circle_through_three(p: &[[f64; 2]]) -> [f64; 4] {
    let r: [[f64; 4]; 3] =
        [0, 1, 2].map(|i| [p[i][0] * p[i][0] + p[i][1] * p[i][1], p[i][0], p[i][1], 1.0]);
    let det3 = |c: [usize; 3]| -> f64 {
        let m = |i: usize, j: usize| r[i][c[j]];
        m(0, 0) * (m(1, 1) * m(2, 2) - m(1, 2) * m(2, 1))
            - m(0, 1) * (m(1, 0) * m(2, 2) - m(1, 2) * m(2, 0))
            + m(0, 2) * (m(1, 0) * m(2, 1) - m(1, 1) * m(2, 0))
    };
    [
        det3([1, 2, 3]),
        -det3([0, 2, 3]),
        det3([0, 1, 3]),
        -det3([0, 1, 2]),
    ]
}

/// Pratt's normalisation B² + C² − 4AD = 1 (None when the circle is degenerate).
fn normalised(raw: [f64; 4]) -> Option<PrattCircle> {
    let norm2 = raw[1] * raw[1] + raw[2] * raw[2] - 4.0 * raw[0] * raw[3];
    if !(norm2.is_finite() && norm2 > 0.0) {
        return None;
    }
    let k = 1.0 / norm2.sqrt();
    Some(PrattCircle {
        a: raw[0] * k,
        b: raw[1] * k,
        c: raw[2] * k,
        d: raw[3] * k,
    })
}

/// Signed angle from u to v.
fn angle_between(u: [f64; 2], v: [f64; 2]) -> f64 {
    (u[0] * v[1] - u[1] * v[0]).atan2(u[0] * v[0] + u[1] * v[1])
}

/// sin(x)/x, stable at 0.
fn sinc(x: f64) -> f64 {
    if x.abs() < 1e-4 {
        1.0 - x * x / 6.0
    } else {
        x.sin() / x
    }
}

/// The circle through an actuator's markers (tail to head, ≥ 3, metres):
/// (turning angle Δθ between the outermost markers, arc length between them).
pub fn arc_through(points: &[[f64; 2]]) -> Option<(f64, f64)> {
    let n = points.len();
    let cx = points.iter().map(|p| p[0]).sum::<f64>() / n as f64;
    let cy = points.iter().map(|p| p[1]).sum::<f64>() / n as f64;
    let scale = (points
        .iter()
        .map(|p| (p[0] - cx).powi(2) + (p[1] - cy).powi(2))
        .sum::<f64>()
        / n as f64)
        .sqrt();
    if !(scale.is_finite() && scale > 0.0) {
        return None;
    }
    let local: Vec<[f64; 2]> = points
        .iter()
        .map(|p| [(p[0] - cx) / scale, (p[1] - cy) / scale])
        .collect();
    let circle = pratt_fit(&local)?;
    // Sum the turning between consecutive markers (each well below π) so arcs beyond π unwrap.
    let mut turning = 0.0;
    for w in local.windows(2) {
        turning += angle_between(circle.normal(w[0]), circle.normal(w[1]));
    }
    // The normal's sign is arbitrary; the tangent turns the way the chords do.
    let mut chord_turn = 0.0;
    for w in local.windows(3) {
        let u = [w[1][0] - w[0][0], w[1][1] - w[0][1]];
        let v = [w[2][0] - w[1][0], w[2][1] - w[1][1]];
        chord_turn += angle_between(u, v);
    }
    if turning * chord_turn < 0.0 {
        turning = -turning;
    }
    let (first, last) = (points[0], points[n - 1]);
    let chord = ((last[0] - first[0]).powi(2) + (last[1] - first[1]).powi(2)).sqrt();
    let arc = chord / sinc(0.5 * turning);
    Some((turning, arc))
}

/// Direction angle of the least-squares line through points (tail to head).
fn line_angle(points: &[[f64; 2]]) -> Option<f64> {
    let n = points.len() as f64;
    let cx = points.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = points.iter().map(|p| p[1]).sum::<f64>() / n;
    let (mut sxx, mut sxy, mut syy) = (0.0, 0.0, 0.0);
    for p in points {
        let (dx, dy) = (p[0] - cx, p[1] - cy);
        sxx += dx * dx;
        sxy += dx * dy;
        syy += dy * dy;
    }
    if sxx + syy <= 0.0 {
        return None;
    }
    let mut th = 0.5 * (2.0 * sxy).atan2(sxx - syy);
    let (first, last) = (points[0], points[points.len() - 1]);
    let along = (last[0] - first[0]) * th.cos() + (last[1] - first[1]) * th.sin();
    if along < 0.0 {
        th += std::f64::consts::PI;
    }
    Some(th)
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    a - t * ((a + std::f64::consts::PI) / t).floor()
}

impl ShapeExtractor {
    /// Extraction for `markers` with `rig`, reporting the pose of `frame` (`center` or `com-mean`).
    /// Every rig marker must be a column of the recording.
    pub fn new(rig: &Rig, markers: &MarkerTrajectories, frame: BaseFrame) -> Result<Self> {
        rig.validate("rig")?;
        if !matches!(frame, BaseFrame::Center | BaseFrame::ComMean) {
            return Err(Error::invalid(
                "base_frame",
                format!("'{frame}' is not measured from markers (use center or com-mean)"),
            ));
        }
        let mut columns = Vec::new();
        for a in &rig.actuators {
            let mut cols = Vec::new();
            for m in &a.markers {
                let c = markers.marker_index(m).ok_or_else(|| {
                    Error::data(
                        format!("recording {}", markers.provenance.source_file),
                        format!(
                            "the rig's marker '{m}' (actuator {}) is not in the recording (it has {} markers: {})",
                            a.name,
                            markers.n_markers(),
                            preview(&markers.labels)
                        ),
                    )
                })?;
                cols.push(c);
            }
            columns.push(cols);
        }
        let projection = match rig.shape_model {
            ShapeModel::LinkModes => Some(ModeProjection::for_rig(rig)?),
            _ => None,
        };
        Ok(ShapeExtractor {
            rig: rig.clone(),
            frame,
            columns,
            projection,
        })
    }

    /// Number of shape variables measured.
    pub fn n_shape(&self) -> usize {
        self.rig.n_shape()
    }

    /// Shape and pose of one frame (x–y projection of the markers; z up).
    pub fn frame(&self, markers: &MarkerTrajectories, k: usize) -> FrameShape {
        let m = self.n_shape();
        let n_act = self.rig.actuators.len();
        let invalid = FrameShape {
            alpha: vec![f64::NAN; m],
            stretch: vec![f64::NAN; n_act],
            arc_length: vec![f64::NAN; n_act],
            pose: [f64::NAN; 3],
            fit_rms_m: f64::NAN,
            valid: false,
            mode_residual_rad: f64::NAN,
        };
        let mut pts: Vec<Vec<[f64; 2]>> = Vec::with_capacity(n_act);
        for cols in &self.columns {
            let mut v = Vec::with_capacity(cols.len());
            for &c in cols {
                let p = markers.position(k, c);
                if !(p[0].is_finite() && p[1].is_finite()) {
                    return invalid;
                }
                v.push([p[0], p[1]]);
            }
            pts.push(v);
        }
        let length = self.rig.body_length_m;
        let extents = self.rig.actuator_extents();
        // Per-actuator curvature and stretch; for links, the link angles.
        let mut kappa = vec![0.0; n_act];
        let mut stretch = vec![1.0; n_act];
        let mut link_theta = vec![0.0; n_act];
        for (i, a) in self.rig.actuators.iter().enumerate() {
            let ds = a.marker_s[a.marker_s.len() - 1] - a.marker_s[0];
            match self.rig.shape_model {
                ShapeModel::PiecewiseCircleFit => {
                    let Some((turn, arc)) = arc_through(&pts[i]) else {
                        return invalid;
                    };
                    kappa[i] = turn / ds;
                    stretch[i] = arc / (ds * length);
                }
                ShapeModel::LinkAngles | ShapeModel::LinkModes => {
                    let Some(th) = line_angle(&pts[i]) else {
                        return invalid;
                    };
                    link_theta[i] = th;
                }
            }
        }
        let joints: Vec<f64> = link_theta.windows(2).map(|w| wrap(w[1] - w[0])).collect();
        let mut mode_residual_rad = f64::NAN;
        let alpha: Vec<f64> = match (self.rig.shape_model, &self.projection) {
            (ShapeModel::PiecewiseCircleFit, _) => kappa.clone(),
            (ShapeModel::LinkModes, Some(p)) => {
                let fit = p.project(&joints);
                mode_residual_rad = fit.residual_rad;
                fit.alpha
            }
            _ => joints.clone(),
        };
        // Rebuild the backbone in the midpoint frame (θ(0) = 0, p(0) = 0), in metres, from
        // the measured joint angles (not their projection: the pose is the robot's own).
        let backbone = Backbone::new(&self.rig, &extents, &kappa, &stretch, &joints);
        let mut model = Vec::new();
        let mut measured = Vec::new();
        for (i, a) in self.rig.actuators.iter().enumerate() {
            for (j, &s) in a.marker_s.iter().enumerate() {
                let (x, y, _) = backbone.point(s);
                model.push([length * x, length * y]);
                measured.push(pts[i][j]);
            }
        }
        let (rot, tx, ty, rms) = procrustes(&model, &measured);
        // The base frame in the midpoint frame.
        let (fx, fy, fth) = match self.frame {
            BaseFrame::ComMean => {
                let (cx, cy, cth) = backbone.means();
                (length * cx, length * cy, cth)
            }
            _ => (0.0, 0.0, 0.0),
        };
        let (s, c) = rot.sin_cos();
        let pose = [tx + c * fx - s * fy, ty + s * fx + c * fy, wrap(rot + fth)];
        let arc_length = extents
            .iter()
            .zip(&stretch)
            .map(|(&(lo, hi), l)| l * (hi - lo) * length)
            .collect();
        FrameShape {
            alpha,
            stretch,
            arc_length,
            pose,
            fit_rms_m: rms,
            valid: true,
            mode_residual_rad,
        }
    }

    /// All frames, in parallel.
    pub fn all_frames(&self, markers: &MarkerTrajectories) -> Vec<FrameShape> {
        use rayon::prelude::*;
        (0..markers.n_frames())
            .into_par_iter()
            .map(|k| self.frame(markers, k))
            .collect()
    }
}

fn preview(labels: &[String]) -> String {
    let mut s: Vec<&str> = labels.iter().take(8).map(String::as_str).collect();
    if labels.len() > 8 {
        s.push("…");
    }
    s.join(", ")
}

/// The rebuilt backbone: pieces of constant curvature κᵢ and stretch λᵢ (arcs),
/// or straight links with the turning concentrated at the joints.
struct Backbone {
    /// (u₀, u₁, θ(u₀), x(u₀), y(u₀), κ, λ) per piece, body lengths.
    pieces: Vec<[f64; 7]>,
}

impl Backbone {
    fn new(
        rig: &Rig,
        extents: &[(f64, f64)],
        kappa: &[f64],
        stretch: &[f64],
        alpha: &[f64],
    ) -> Self {
        let n = extents.len();
        let links = rig.shape_model.is_links();
        // Piece containing u = 0 and the tangent angle at the start of each piece, relative.
        let mut theta_start = vec![0.0; n];
        for i in 1..n {
            let (lo, hi) = extents[i - 1];
            theta_start[i] = theta_start[i - 1]
                + if links {
                    alpha[i - 1]
                } else {
                    kappa[i - 1] * (hi - lo)
                };
        }
        let origin_piece = extents
            .iter()
            .position(|&(lo, hi)| (lo..=hi).contains(&0.0))
            .unwrap_or(0);
        let (lo0, _) = extents[origin_piece];
        // θ(0) = 0 and p(0) = 0: shift angles, then positions.
        let k0 = if links { 0.0 } else { kappa[origin_piece] };
        // On a joint (u = 0 ends the origin link), the heading is the mean of both links'.
        // (u = 0 may end up a rounding error inside either link.)
        let half_joint = if !links {
            0.0
        } else if origin_piece + 1 < n && extents[origin_piece].1.abs() < 1e-12 {
            0.5 * alpha[origin_piece]
        } else if origin_piece > 0 && extents[origin_piece].0.abs() < 1e-12 {
            -0.5 * alpha[origin_piece - 1]
        } else {
            0.0
        };
        let shift = theta_start[origin_piece] + k0 * (0.0 - lo0) + half_joint;
        let mut pieces: Vec<[f64; 7]> = (0..n)
            .map(|i| {
                let (lo, hi) = extents[i];
                let k = if links { 0.0 } else { kappa[i] };
                [lo, hi, theta_start[i] - shift, 0.0, 0.0, k, stretch[i]]
            })
            .collect();
        // Positions at piece starts, integrating from the origin both ways.
        let seg = |p: &[f64; 7], a: f64, b: f64| -> (f64, f64) {
            // ∫_a^b λ (cos θ, sin θ) du with θ linear.
            let th_a = p[2] + p[5] * (a - p[0]);
            let d = p[5] * (b - a);
            let mid = th_a + 0.5 * d;
            let f = p[6] * (b - a) * sinc(0.5 * d);
            (f * mid.cos(), f * mid.sin())
        };
        // piece containing 0: its start is at −∫_lo^0
        let (dx, dy) = seg(&pieces[origin_piece], lo0, 0.0);
        pieces[origin_piece][3] = -dx;
        pieces[origin_piece][4] = -dy;
        for i in origin_piece + 1..n {
            let prev = pieces[i - 1];
            let (dx, dy) = seg(&prev, prev[0], prev[1]);
            pieces[i][3] = prev[3] + dx;
            pieces[i][4] = prev[4] + dy;
        }
        for i in (0..origin_piece).rev() {
            let (dx, dy) = seg(&pieces[i], pieces[i][0], pieces[i][1]);
            pieces[i][3] = pieces[i + 1][3] - dx;
            pieces[i][4] = pieces[i + 1][4] - dy;
        }
        Backbone { pieces }
    }

    fn piece(&self, u: f64) -> &[f64; 7] {
        self.pieces
            .iter()
            .find(|p| u <= p[1])
            .unwrap_or(&self.pieces[self.pieces.len() - 1])
    }

    /// (x, y, θ) at reference arc length u, body lengths.
    fn point(&self, u: f64) -> (f64, f64, f64) {
        let p = self.piece(u);
        let d = p[5] * (u - p[0]);
        let mid = p[2] + 0.5 * d;
        let f = p[6] * (u - p[0]) * sinc(0.5 * d);
        (p[3] + f * mid.cos(), p[4] + f * mid.sin(), p[2] + d)
    }

    /// Centroid and mean tangent angle over reference arc length (Gauss–Legendre per piece).
    fn means(&self) -> (f64, f64, f64) {
        const X: [f64; 5] = [
            -0.906_179_845_938_664,
            -0.538_469_310_105_683,
            0.0,
            0.538_469_310_105_683,
            0.906_179_845_938_664,
        ];
        const W: [f64; 5] = [
            0.236_926_885_056_189,
            0.478_628_670_499_366,
            0.568_888_888_888_889,
            0.478_628_670_499_366,
            0.236_926_885_056_189,
        ];
        let (mut x, mut y, mut th) = (0.0, 0.0, 0.0);
        for p in &self.pieces {
            let panels = 8;
            let h = (p[1] - p[0]) / panels as f64;
            for q in 0..panels {
                let c = p[0] + (q as f64 + 0.5) * h;
                for (xi, wi) in X.iter().zip(W) {
                    let (px, py, pt) = self.point(c + 0.5 * h * xi);
                    x += 0.5 * h * wi * px;
                    y += 0.5 * h * wi * py;
                    th += 0.5 * h * wi * pt;
                }
            }
        }
        (x, y, th)
    }
}

/// Least-squares rigid motion (rotation φ, translation t) taking `model` onto `measured`; also the RMS residual.
fn procrustes(model: &[[f64; 2]], measured: &[[f64; 2]]) -> (f64, f64, f64, f64) {
    let n = model.len() as f64;
    let mean = |v: &[[f64; 2]]| {
        let (sx, sy) = v.iter().fold((0.0, 0.0), |(a, b), p| (a + p[0], b + p[1]));
        (sx / n, sy / n)
    };
    let (mx, my) = mean(model);
    let (qx, qy) = mean(measured);
    let (mut dot, mut cross) = (0.0, 0.0);
    for (p, q) in model.iter().zip(measured) {
        let (ax, ay) = (p[0] - mx, p[1] - my);
        let (bx, by) = (q[0] - qx, q[1] - qy);
        dot += ax * bx + ay * by;
        cross += ax * by - ay * bx;
    }
    let phi = cross.atan2(dot);
    let (s, c) = phi.sin_cos();
    let tx = qx - (c * mx - s * my);
    let ty = qy - (s * mx + c * my);
    let mut ss = 0.0;
    for (p, q) in model.iter().zip(measured) {
        let (x, y) = (c * p[0] - s * p[1] + tx, s * p[0] + c * p[1] + ty);
        ss += (x - q[0]).powi(2) + (y - q[1]).powi(2);
    }
    (phi, tx, ty, (ss / n).sqrt())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arc_points(kappa: f64, r: f64, s: &[f64], th0: f64, origin: [f64; 2]) -> Vec<[f64; 2]> {
        // points at arc length s of a circle of curvature kappa starting at origin with heading th0
        s.iter()
            .map(|&u| {
                let d = kappa * u;
                let f = u * sinc(0.5 * d);
                let _ = r;
                [
                    origin[0] + f * (th0 + 0.5 * d).cos(),
                    origin[1] + f * (th0 + 0.5 * d).sin(),
                ]
            })
            .collect()
    }

    #[test]
    fn circle_fit_recovers_turning_and_arc_for_all_curvatures_including_straight() {
        for kappa in [-40.0, -3.0, -1e-6, 0.0, 1e-7, 0.5, 12.0, 60.0] {
            for th0 in [0.0, 1.0, -2.5, 3.1] {
                let s = [0.0, 0.04, 0.09];
                let pts = arc_points(kappa, 0.0, &s, th0, [0.3, -1.2]);
                let (turn, arc) = arc_through(&pts).expect("fit");
                assert!(
                    (turn - kappa * 0.09).abs() < 1e-9,
                    "κ {kappa} θ0 {th0}: turn {turn}"
                );
                assert!((arc - 0.09).abs() < 1e-10, "κ {kappa}: arc {arc}");
                let pts5 = arc_points(kappa, 0.0, &[0.0, 0.02, 0.05, 0.07, 0.09], th0, [0.0, 0.0]);
                let (turn5, arc5) = arc_through(&pts5).expect("fit5");
                assert!(
                    (turn5 - kappa * 0.09).abs() < 1e-8 && (arc5 - 0.09).abs() < 1e-9,
                    "5 points κ {kappa}: {turn5} {arc5}"
                );
            }
        }
    }

    /// The closed-form circle through three points is the SVD's null vector (the general
    /// path, run here on the same three points): the same turning and arc, and the points lie
    /// on it.
    #[test]
    fn three_point_circle_is_the_svd_null_vector() {
        let mut seed = 11u64;
        let mut uniform = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        for case in 0..200 {
            let kappa = if case % 10 == 0 {
                0.0
            } else {
                40.0 * uniform()
            };
            let th0 = 3.0 * uniform();
            let s = [0.0, 0.03 + 0.02 * uniform().abs(), 0.09];
            let mut pts = arc_points(kappa, 0.0, &s, th0, [uniform(), uniform()]);
            for p in pts.iter_mut() {
                p[0] += 1e-4 * uniform();
                p[1] += 1e-4 * uniform();
            }
            let cx = pts.iter().map(|p| p[0]).sum::<f64>() / 3.0;
            let cy = pts.iter().map(|p| p[1]).sum::<f64>() / 3.0;
            let local: Vec<[f64; 2]> = pts
                .iter()
                .map(|p| [(p[0] - cx) * 20.0, (p[1] - cy) * 20.0])
                .collect();
            let closed = normalised(circle_through_three(&local)).expect("closed");
            // the general SVD path on four rows (the zero row changes nothing)
            let mut z = nalgebra::DMatrix::<f64>::zeros(4, 4);
            for (i, p) in local.iter().enumerate() {
                z[(i, 0)] = p[0] * p[0] + p[1] * p[1];
                z[(i, 1)] = p[0];
                z[(i, 2)] = p[1];
                z[(i, 3)] = 1.0;
            }
            let svd = z.svd(false, true);
            let v_t = svd.v_t.expect("v");
            let k = (0..4)
                .min_by(|&i, &j| svd.singular_values[i].total_cmp(&svd.singular_values[j]))
                .expect("min");
            let general =
                normalised([v_t[(k, 0)], v_t[(k, 1)], v_t[(k, 2)], v_t[(k, 3)]]).expect("general");
            let sign = if closed.b * general.b + closed.c * general.c < 0.0 {
                -1.0
            } else {
                1.0
            };
            for (u, v) in [
                (closed.a, general.a),
                (closed.b, general.b),
                (closed.c, general.c),
                (closed.d, general.d),
            ] {
                assert!((u - sign * v).abs() < 1e-11, "case {case}: {u} vs {v}");
            }
            for p in &local {
                let f = closed.a * (p[0] * p[0] + p[1] * p[1])
                    + closed.b * p[0]
                    + closed.c * p[1]
                    + closed.d;
                assert!(f.abs() < 1e-13, "case {case}: F = {f}");
            }
        }
        // coincident points have no circle
        assert!(normalised(circle_through_three(&[[0.0, 0.0], [0.0, 0.0], [1.0, 0.0]])).is_none());
    }

    #[test]
    fn arcs_beyond_half_a_turn_unwrap() {
        let s = [0.0, 0.5, 1.0, 1.5, 2.0];
        let pts = arc_points(2.5, 0.0, &s, 0.3, [0.0, 0.0]);
        let (turn, _) = arc_through(&pts).expect("fit");
        assert!((turn - 5.0).abs() < 1e-8, "{turn}");
    }

    #[test]
    fn procrustes_recovers_a_rigid_motion() {
        let model = [[0.0, 0.0], [1.0, 0.2], [0.3, -0.7], [2.0, 1.0]];
        let (phi, tx, ty) = (0.7_f64, 0.3, -2.0);
        let meas: Vec<[f64; 2]> = model
            .iter()
            .map(|p| {
                [
                    phi.cos() * p[0] - phi.sin() * p[1] + tx,
                    phi.sin() * p[0] + phi.cos() * p[1] + ty,
                ]
            })
            .collect();
        let (a, x, y, rms) = procrustes(&model, &meas);
        assert!(
            (a - phi).abs() < 1e-14
                && (x - tx).abs() < 1e-14
                && (y - ty).abs() < 1e-14
                && rms < 1e-14
        );
    }
}
