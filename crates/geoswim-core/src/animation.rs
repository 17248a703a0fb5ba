//! The geometry of a swimmer executing a gait, frame by frame: where its
//! backbone is in the world and how curved it is (for animations, thesis §5.2.3).
//!
//! At time t (in periods) the shape is α(t) from the gait and the base frame's
//! world pose g(t) solves ġ = g ξ̂, ξ = −A(α) α̇, g(0) = e (docs/physics.md §4),
//! integrated with the fourth-order Magnus steps of [`crate::reconstruction`].
//! A backbone point at reference arc length u is, in the world,
//!
//! p_world(u, t) = g(t) · F(α)⁻¹ · P(α, u),
//!
//! with P the backbone position in the computation frame
//! ([`crate::backbone`]) and F(α) the base frame's pose in that frame
//! ([`crate::frame`]). Its curvature is κ(α, u) = Σᵢ αᵢ κᵢ(u) (zero along
//! rigid links, whose curvature sits in the joints).

use nalgebra::{DVector, Isometry2, Point2, Vector3};

use crate::error::{Error, Result};
use crate::gait::Gait;
use crate::reconstruction::integrate_body_velocity;
use crate::se2::coordinates;
use crate::simulate::SimulationSettings;
use crate::system::System;

/// A backbone sampled from tail to head.
#[derive(Debug, Clone, PartialEq)]
pub struct Backbone {
    /// Reference arc length u of each point (body lengths, −½ at the tail, ½ at the head).
    pub u: Vec<f64>,
    /// The points `[x, y]` (physical units of the system's length L).
    pub points: Vec<[f64; 2]>,
    /// Curvature κ(α, u) at each point (rad per body length).
    pub curvature: Vec<f64>,
}

/// One frame of a swimming animation.
#[derive(Debug, Clone, PartialEq)]
pub struct SwimFrame {
    /// Time in gait periods.
    pub t: f64,
    /// The shape α(t).
    pub shape: Vec<f64>,
    /// World pose g(t) of the base frame, `[x, y, θ]`, θ unwrapped (continuous in t).
    pub pose: [f64; 3],
    /// The backbone in world coordinates.
    pub backbone: Backbone,
}

/// The backbone at shape `alpha` in the system's base frame: the tail end, the nodes of the
/// system's own quadrature rule in order of u ([`System::kinematics_full`]: a coarse rung of
/// the ladder would draw a curved body as a polygon), and the head end, with F(α)⁻¹ applied
/// to the computation-frame positions P(u) of [`crate::backbone::BackboneModel::kinematics`].
pub fn body_backbone(system: &System, alpha: &[f64]) -> Result<Backbone> {
    let kin = system.kinematics_full(alpha)?;
    let frame = system.spec().base_frame.pose(&kin);
    let to_body = frame.pose.inverse();
    let table = &kin.table;
    let m = table.m;
    let basis = system.basis();
    let kappa_at = |u: f64| -> f64 { (0..m).map(|i| alpha[i] * basis.mode(i, u)).sum() };
    let mut order: Vec<usize> = (0..table.rule.len()).collect();
    order.sort_by(|&a, &b| table.rule.u[a].total_cmp(&table.rule.u[b]));
    let n = order.len() + 2;
    let (mut u, mut points, mut curvature) = (
        Vec::with_capacity(n),
        Vec::with_capacity(n),
        Vec::with_capacity(n),
    );
    let mut push = |uu: f64, p: [f64; 2], k: f64| {
        let q = to_body * Point2::new(p[0], p[1]);
        u.push(uu);
        points.push([q.x, q.y]);
        curvature.push(k);
    };
    push(-0.5, [kin.tail[0], kin.tail[1]], kappa_at(-0.5));
    for &j in &order {
        let k: f64 = (0..m).map(|i| alpha[i] * table.modes[j * m + i]).sum();
        push(
            table.rule.u[j],
            [kin.position[2 * j], kin.position[2 * j + 1]],
            k,
        );
    }
    // The modes are right-continuous at breakpoints; at the head take the last piece.
    push(0.5, [kin.head[0], kin.head[1]], kappa_at(0.5 - 1e-12));
    Ok(Backbone {
        u,
        points,
        curvature,
    })
}

/// The backbone `body` (base-frame coordinates) placed at the world pose `g`.
pub fn place(body: &Backbone, g: &Isometry2<f64>) -> Backbone {
    Backbone {
        u: body.u.clone(),
        points: body
            .points
            .iter()
            .map(|p| {
                let q = g * Point2::new(p[0], p[1]);
                [q.x, q.y]
            })
            .collect(),
        curvature: body.curvature.clone(),
    }
}

/// The world poses g(t) of the base frame, `[x, y, θ]` with θ unwrapped, of `system`
/// swimming `gait` at the times `times` (periods, non-decreasing, ≥ 0), from g(0) = e.
///
/// The step density is the one [`System::simulate`] accepts for one period with `settings`,
/// doubled; each interval [tₖ, tₖ₊₁] gets ⌈(tₖ₊₁ − tₖ) · steps⌉ Magnus steps and
/// g(tₖ₊₁) = g(tₖ) · Δgₖ; θ(tₖ₊₁) = θ(tₖ) + θ(Δgₖ), θ(Δgₖ) ∈ (−π, π].
pub fn swim_poses(
    system: &System,
    gait: &Gait,
    times: &[f64],
    settings: &SimulationSettings,
) -> Result<Vec<[f64; 3]>> {
    if let Some(bad) = times.iter().find(|t| !t.is_finite() || **t < 0.0) {
        return Err(Error::invalid(
            "times",
            format!("frame times must be finite and ≥ 0, got {bad}"),
        ));
    }
    if times.windows(2).any(|w| w[1] < w[0]) {
        return Err(Error::invalid(
            "times",
            "frame times must be non-decreasing",
        ));
    }
    let one = SimulationSettings {
        periods: 1,
        trajectory_samples: 1,
        ..*settings
    };
    let steps = 2 * system.simulate(gait, &one)?.steps_per_period;
    let xi = |t: f64| -> Result<Vector3<f64>> {
        let (alpha, rate) = gait.sample(t);
        let a = system.connection(&alpha).map_err(|e| Error::AlongGait {
            t,
            source: Box::new(e),
        })?;
        Ok(-(a * DVector::from_vec(rate)))
    };
    let mut g = Isometry2::identity();
    let mut t_prev = 0.0;
    let mut heading = 0.0;
    let mut poses = Vec::with_capacity(times.len());
    for &t in times {
        if t > t_prev {
            let n = ((t - t_prev) * steps as f64).ceil().max(1.0) as usize;
            let dg = integrate_body_velocity(&xi, t_prev, t, n)?;
            g *= dg;
            heading += dg.rotation.angle();
            t_prev = t;
        }
        let c = coordinates(&g);
        poses.push([c.x, c.y, heading]);
    }
    Ok(poses)
}

/// The frames of `system` swimming `gait` at the times `times` (see [`swim_poses`]): the
/// pose, the shape α(t) and the world backbone [`place`]d at g(t).
pub fn swim_frames(
    system: &System,
    gait: &Gait,
    times: &[f64],
    settings: &SimulationSettings,
) -> Result<Vec<SwimFrame>> {
    let poses = swim_poses(system, gait, times, settings)?;
    times
        .iter()
        .zip(poses)
        .map(|(&t, pose)| {
            let (alpha, _) = gait.sample(t);
            let body = body_backbone(system, &alpha)?;
            let g = crate::se2::pose(pose[0], pose[1], pose[2]);
            Ok(SwimFrame {
                t,
                shape: alpha,
                pose,
                backbone: place(&body, &g),
            })
        })
        .collect()
}

/// `count` frame times evenly spaced over `periods` periods, both ends included.
pub fn frame_times(periods: f64, count: usize) -> Vec<f64> {
    match count {
        0 => Vec::new(),
        1 => vec![0.0],
        _ => (0..count)
            .map(|k| periods * k as f64 / (count - 1) as f64)
            .collect(),
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::se2::pose;

    fn piecewise() -> System {
        System::preset("piecewise").unwrap()
    }

    #[test]
    fn pose_after_k_periods_is_the_displacement_composed_k_times() {
        for (system, gait) in [
            (piecewise(), Gait::circle([0.5, -0.2], 2.0)),
            (
                System::preset("purcell").unwrap(),
                Gait::Ellipse {
                    center: [0.0, 0.0],
                    axes: [1.0, 0.6],
                    tilt: 0.4,
                },
            ),
        ] {
            let settings = SimulationSettings::default();
            let d = system.simulate(&gait, &settings).unwrap().displacement;
            let step = pose(d.x, d.y, d.z);
            let frames =
                swim_frames(&system, &gait, &[0.0, 0.4, 1.0, 2.0, 2.5, 3.0], &settings).unwrap();
            let mut expected = Isometry2::identity();
            for (k, f) in [(0, 0), (1, 2), (2, 3), (3, 5)] {
                if k > 0 {
                    expected *= step;
                }
                let got = pose(frames[f].pose[0], frames[f].pose[1], frames[f].pose[2]);
                let diff = coordinates(&(expected.inverse() * got));
                assert!(diff.norm() < 1e-9, "after {k} periods: {diff:?}");
            }
        }
    }

    #[test]
    fn world_backbone_is_the_kinematics_moved_by_g() {
        let system = piecewise();
        let gait = Gait::circle([0.0, 0.0], 2.5);
        let frames = swim_frames(
            &system,
            &gait,
            &[0.0, 0.3, 1.7],
            &SimulationSettings::default(),
        )
        .unwrap();
        for f in &frames {
            let kin = system.kinematics_full(&f.shape).unwrap();
            let frame = system.spec().base_frame.pose(&kin);
            let g = pose(f.pose[0], f.pose[1], f.pose[2]);
            let map = g * frame.pose.inverse();
            // every quadrature node of the kinematics appears, moved by g F⁻¹
            for j in 0..kin.table.rule.len() {
                let q = map * Point2::new(kin.position[2 * j], kin.position[2 * j + 1]);
                let k = f
                    .backbone
                    .u
                    .iter()
                    .position(|&u| u == kin.table.rule.u[j])
                    .unwrap();
                let p = f.backbone.points[k];
                assert!((p[0] - q.x).abs() < 1e-12 && (p[1] - q.y).abs() < 1e-12);
            }
            // ends and order
            assert_eq!(f.backbone.u.first(), Some(&-0.5));
            assert_eq!(f.backbone.u.last(), Some(&0.5));
            assert!(f.backbone.u.windows(2).all(|w| w[0] <= w[1]));
            // piecewise: κ = α₁ on the tail half, α₂ on the head half
            for (u, k) in f.backbone.u.iter().zip(&f.backbone.curvature) {
                let want = if *u < 0.0 { f.shape[0] } else { f.shape[1] };
                assert!((k - want).abs() < 1e-12, "u {u}: {k} vs {want}");
            }
        }
    }

    #[test]
    fn straight_inextensible_body_is_a_unit_segment_and_length_is_kept() {
        let system = piecewise();
        let b = body_backbone(&system, &[0.0, 0.0]).unwrap();
        for (u, p) in b.u.iter().zip(&b.points) {
            assert!((p[0] - u).abs() < 1e-12 && p[1].abs() < 1e-12, "{u}: {p:?}");
        }
        // a curved, stretched body: the polyline's length approaches L ∫ λ du
        let soft = System::new({
            let mut s = system.spec().clone();
            s.elongation = crate::Elongation::Quadratic { b: 0.05 };
            s
        })
        .unwrap();
        let alpha = [2.0, -1.5];
        let b = body_backbone(&soft, &alpha).unwrap();
        let polyline: f64 = b
            .points
            .windows(2)
            .map(|w| (w[1][0] - w[0][0]).hypot(w[1][1] - w[0][1]))
            .sum();
        let exact = soft.total_length(&alpha).unwrap();
        assert!(exact > 1.05);
        assert!(
            (polyline - exact).abs() < 1e-3 * exact,
            "{polyline} vs {exact}"
        );
    }

    #[test]
    fn heading_is_unwrapped_and_bad_times_are_refused() {
        let system = System::preset("purcell").unwrap();
        // a gait that turns: net rotation per period, many periods
        let gait = Gait::circle([1.0, 0.5], 0.8);
        let settings = SimulationSettings::default();
        let d = system.simulate(&gait, &settings).unwrap().displacement;
        assert!(d.z.abs() > 0.05, "{d:?}");
        let periods = (7.0 / d.z.abs()).ceil();
        let times = frame_times(periods, 4 * periods as usize + 1);
        let frames = swim_frames(&system, &gait, &times, &settings).unwrap();
        let last = frames.last().unwrap();
        assert!(
            (last.pose[2] - periods * d.z).abs() < 1e-6,
            "{}",
            last.pose[2]
        );
        assert!(swim_frames(&system, &gait, &[0.5, 0.2], &settings).is_err());
        assert!(swim_frames(&system, &gait, &[-1.0], &settings).is_err());
        assert_eq!(frame_times(2.0, 3), vec![0.0, 1.0, 2.0]);
    }
}
