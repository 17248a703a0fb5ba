//! `geoswim synth`: a simulated robot filmed by a simulated motion-capture system.
//!
//! The generator runs a core model executing a gait, integrates the world
//! pose exactly (ġ = g ξ̂ with ξ = −A(α) α̇, fourth-order Magnus steps between
//! frames), places the rig's markers on the simulated backbone, and spoils
//! them the way a real recorder does: Gaussian marker noise, dropouts (runs of
//! missing frames), time-stamp jitter. It also returns the true state per
//! frame, for scoring.
//!
//! This module is the *truth* side of every data-path test. It shares no code
//! with the analysis path ([`crate::shape`], [`crate::differentiate`],
//! [`crate::empirical`]): markers are placed from the core's curvature basis
//! and stretch law by its own quadrature, never by the circle fits that
//! later read them back.

use geoswim_core::quadrature::GaussLegendre;
use geoswim_core::reconstruction::integrate_body_velocity;
use geoswim_core::{CurvatureBasis, Gait, System, se2};
use nalgebra::{Isometry2, Point2, Vector3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};

use crate::error::{Error, Result};
use crate::markers::{MarkerTrajectories, Provenance};
use crate::rig::{Rig, ShapeModel};
use crate::state::SwimmerState;

/// Which world axis is up in the rendered markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UpAxis {
    /// z up (geoswim's convention): the swimming plane is x–y.
    #[default]
    Z,
    /// y up, right-handed (OptiTrack Motive's default): (x, y, z)_zup ↦ (x, z, −y).
    Y,
}

/// Physics outside the effect library, for testing that a diagnosis says `unknown`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum Decoy {
    /// None: the system's own physics.
    #[default]
    None,
    /// A speed-dependent drag: ξ = −A(α) α̇ · (1 + k (|α̇| / reference − 1)).
    SpeedGain {
        /// Gain k.
        k: f64,
        /// Shape speed |α̇| (per second) at which the gain is 1.
        reference: f64,
    },
    /// A constant drift in the body frame (a current, a tilted bed), body lengths per second.
    BodyDrift {
        /// (v_x, v_y) added to the body velocity.
        velocity: [f64; 2],
    },
}

/// How the synthetic recording is made.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthSettings {
    /// The marker rig (its `body_length_m` scales the model, whose length is in body lengths).
    pub rig: Rig,
    /// Seconds per gait period.
    pub period_s: f64,
    /// Number of gait periods recorded.
    pub periods: f64,
    /// Capture rate in Hz.
    pub rate_hz: f64,
    /// Standard deviation of the Gaussian marker noise, metres, per coordinate.
    pub noise_m: f64,
    /// Probability per marker and frame that a dropout starts.
    pub dropout_rate: f64,
    /// Mean length of a dropout, frames (geometric distribution).
    pub dropout_mean_frames: f64,
    /// Standard deviation of the time-stamp jitter, seconds (the markers are
    /// rendered at the true instant; only the stamp is off).
    pub jitter_s: f64,
    /// Height of the markers above the swimming plane, metres.
    pub marker_height_m: f64,
    /// Magnus steps per frame interval.
    pub substeps: usize,
    /// Up axis of the output.
    pub up_axis: UpAxis,
    /// Seed of the random number generator: the same seed gives the same file.
    pub seed: u64,
    /// The marker set displaced rigidly in the base frame by h, so that the body
    /// frame measured from the markers is the model's base frame moved by
    /// h = (dx, dy, dθ) (body lengths, rad): M = B h.
    pub marker_offset: [f64; 3],
    /// Physics outside the library.
    pub decoy: Decoy,
}

impl SynthSettings {
    /// Noise-free defaults for a rig: 1 s period, 4 periods, 120 Hz, markers 2 cm above the plane.
    pub fn new(rig: Rig) -> Self {
        SynthSettings {
            rig,
            period_s: 1.0,
            periods: 4.0,
            rate_hz: 120.0,
            noise_m: 0.0,
            dropout_rate: 0.0,
            dropout_mean_frames: 3.0,
            jitter_s: 0.0,
            marker_height_m: 0.02,
            substeps: 2,
            up_axis: UpAxis::Z,
            seed: 1,
            marker_offset: [0.0; 3],
            decoy: Decoy::None,
        }
    }

    fn validate(&self) -> Result<()> {
        let pos = |field: &str, v: f64| {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(field, format!("must be positive, got {v}")))
            }
        };
        let nonneg = |field: &str, v: f64| {
            if v.is_finite() && v >= 0.0 {
                Ok(())
            } else {
                Err(Error::invalid(field, format!("must be ≥ 0, got {v}")))
            }
        };
        pos("period_s", self.period_s)?;
        pos("periods", self.periods)?;
        pos("rate_hz", self.rate_hz)?;
        pos("dropout_mean_frames", self.dropout_mean_frames)?;
        nonneg("noise_m", self.noise_m)?;
        nonneg("jitter_s", self.jitter_s)?;
        if !(0.0..1.0).contains(&self.dropout_rate) {
            return Err(Error::invalid(
                "dropout_rate",
                format!("must be in [0, 1), got {}", self.dropout_rate),
            ));
        }
        if self.jitter_s * self.rate_hz >= 0.25 {
            return Err(Error::invalid(
                "jitter_s",
                format!(
                    "{} s is not small against the frame interval {} s",
                    self.jitter_s,
                    1.0 / self.rate_hz
                ),
            ));
        }
        self.rig.validate("synth settings")
    }
}

/// A synthetic recording and the truth behind it.
#[derive(Debug, Clone)]
pub struct SynthOutput {
    /// The markers as the recorder would give them (noise, gaps, jittered stamps).
    pub markers: MarkerTrajectories,
    /// The true state at each frame's true instant (stamps are the true times).
    pub truth: Vec<SwimmerState>,
}

/// Places points of the reference backbone in the system's base frame.
struct BackboneRenderer<'a> {
    system: &'a System,
    gauss: GaussLegendre,
}

impl<'a> BackboneRenderer<'a> {
    fn new(system: &'a System) -> Self {
        BackboneRenderer {
            system,
            gauss: GaussLegendre::new(12),
        }
    }

    fn basis(&self) -> &dyn CurvatureBasis {
        self.system.basis()
    }

    /// Tangent angle θ(u) = Σ αᵢ Kᵢ(u), from the basis origin.
    fn tangent_angle(&self, alpha: &[f64], u: f64) -> f64 {
        alpha
            .iter()
            .enumerate()
            .map(|(i, a)| a * self.basis().mode_integral(i, u))
            .sum()
    }

    /// λ at u: the system's stretch law at κ(u) = Σ αᵢ κᵢ(u).
    fn stretch(&self, alpha: &[f64], u: f64) -> Result<f64> {
        let kappa: f64 = alpha
            .iter()
            .enumerate()
            .map(|(i, a)| a * self.basis().mode(i, u))
            .sum();
        self.system
            .spec()
            .elongation
            .stretch(kappa)
            .map(|(l, _)| l)
            .map_err(|_| {
                Error::invalid(
                    "elongation",
                    format!("curvature {kappa} is outside the stretch table"),
                )
            })
    }

    /// ∫_a^b f(u) du by 8 Gauss panels per smooth piece, pieces split at the basis breakpoints.
    fn integrate<F: FnMut(f64) -> Result<[f64; 3]>>(
        &self,
        a: f64,
        b: f64,
        mut f: F,
    ) -> Result<[f64; 3]> {
        let (lo, hi, sign) = if a <= b { (a, b, 1.0) } else { (b, a, -1.0) };
        let mut cuts = vec![lo];
        cuts.extend(
            self.basis()
                .breakpoints()
                .into_iter()
                .filter(|&c| c > lo && c < hi),
        );
        cuts.push(hi);
        let mut acc = [0.0; 3];
        for w in cuts.windows(2) {
            let panels = 8;
            let h = (w[1] - w[0]) / panels as f64;
            for p in 0..panels {
                let x0 = w[0] + p as f64 * h;
                for (x, wt) in self.gauss.nodes.iter().zip(&self.gauss.weights) {
                    let v = f(x0 + x * h)?;
                    for k in 0..3 {
                        acc[k] += sign * wt * h * v[k];
                    }
                }
            }
        }
        Ok(acc)
    }

    /// Point at reference arc length u in the midpoint (origin) frame, model length units:
    /// p(u) = L ∫_{u₀}^{u} λ (cos θ, sin θ) du.
    fn point_mid(&self, alpha: &[f64], u: f64) -> Result<Point2<f64>> {
        let length = self.system.spec().length;
        let v = self.integrate(self.basis().origin(), u, |x| {
            let th = self.tangent_angle(alpha, x);
            let l = self.stretch(alpha, x)?;
            Ok([l * th.cos(), l * th.sin(), 0.0])
        })?;
        Ok(Point2::new(length * v[0], length * v[1]))
    }

    /// Physical length of the backbone between reference positions a and b (model units).
    fn arc_length(&self, alpha: &[f64], a: f64, b: f64) -> Result<f64> {
        let length = self.system.spec().length;
        Ok(length * self.integrate(a, b, |x| Ok([self.stretch(alpha, x)?, 0.0, 0.0]))?[0])
    }

    /// The base frame F(α) seen from the midpoint frame.
    fn base_frame(&self, alpha: &[f64]) -> Result<Isometry2<f64>> {
        let kin = self.system.kinematics(alpha)?;
        Ok(self.system.spec().base_frame.pose(&kin).pose)
    }
}

fn standard_normal(rng: &mut StdRng) -> f64 {
    // Box–Muller; 1 − U keeps the logarithm finite.
    let u1: f64 = 1.0 - rng.random::<f64>();
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

/// Simulates `system` executing `gait` and films it with the rig of `settings`.
///
/// Time t (seconds) maps to gait time t/T (T = `period_s`); the body starts at
/// the world origin with the base frame along world x. Frame k is captured at
/// t_k = k / rate. Markers: x_world = s · g(t_k) F(α)⁻¹ p(u_m; α) with s =
/// `body_length_m / L`, at height `marker_height_m`, plus noise.
pub fn synthesize(system: &System, gait: &Gait, settings: &SynthSettings) -> Result<SynthOutput> {
    settings.validate()?;
    gait.validate()?;
    if gait.dim() != system.n_shapes() {
        return Err(Error::invalid(
            "gait",
            format!(
                "moves {} shape variables; the system has {}",
                gait.dim(),
                system.n_shapes()
            ),
        ));
    }
    let rig = &settings.rig;
    if rig.shape_model == ShapeModel::PiecewiseCircleFit && rig.n_shape() != system.n_shapes() {
        return Err(Error::invalid(
            "rig.actuators",
            format!(
                "{} actuators for a system with {} shape variables",
                rig.actuators.len(),
                system.n_shapes()
            ),
        ));
    }
    let renderer = BackboneRenderer::new(system);
    let scale = rig.body_length_m / system.spec().length;
    let period = settings.period_s;
    let n_frames = (settings.periods * period * settings.rate_hz).floor() as usize + 1;
    let dt = 1.0 / settings.rate_hz;
    let labels = rig.marker_labels();
    let marker_u: Vec<f64> = rig
        .actuators
        .iter()
        .flat_map(|a| a.marker_s.iter().copied())
        .collect();
    let extents = rig.actuator_extents();

    let xi_at = |t: f64| -> geoswim_core::Result<Vector3<f64>> {
        let (a, da) = gait.sample(t / period);
        let conn = system.connection(&a)?;
        let mut xi = Vector3::zeros();
        for i in 0..a.len() {
            xi -= conn.column(i) * (da[i] / period);
        }
        match settings.decoy {
            Decoy::None => {}
            Decoy::SpeedGain { k, reference } => {
                let speed = da.iter().map(|d| (d / period).powi(2)).sum::<f64>().sqrt();
                xi *= 1.0 + k * (speed / reference - 1.0);
            }
            Decoy::BodyDrift { velocity } => {
                xi.x += velocity[0];
                xi.y += velocity[1];
            }
        }
        Ok(xi)
    };
    let offset = se2::pose(
        settings.marker_offset[0],
        settings.marker_offset[1],
        settings.marker_offset[2],
    );

    let mut rng = StdRng::seed_from_u64(settings.seed);
    let mut g = Isometry2::identity();
    let mut truth = Vec::with_capacity(n_frames);
    let mut clean = Vec::with_capacity(n_frames * labels.len());
    let mut theta_unwrapped = 0.0;
    for k in 0..n_frames {
        let t = k as f64 * dt;
        if k > 0 {
            g *= integrate_body_velocity(&xi_at, t - dt, t, settings.substeps)?;
            let c = se2::coordinates(&g);
            theta_unwrapped += wrap(c.z - theta_unwrapped);
        }
        let (alpha, dalpha) = gait.sample(t / period);
        let frame_pose = renderer.base_frame(&alpha)?;
        let to_world = g * offset * frame_pose.inverse();
        for &u in &marker_u {
            let p = to_world * renderer.point_mid(&alpha, u)?;
            clean.push([scale * p.x, scale * p.y, settings.marker_height_m]);
        }
        let xi = xi_at(t)?;
        let c = se2::coordinates(&g);
        let arc_length = match rig.shape_model {
            ShapeModel::PiecewiseCircleFit => extents
                .iter()
                .map(|&(a, b)| renderer.arc_length(&alpha, a, b).map(|l| scale * l))
                .collect::<Result<Vec<_>>>()?,
            ShapeModel::LinkAngles => Vec::new(),
        };
        truth.push(SwimmerState {
            stamp_ns: (t * 1e9).round() as i64,
            frame_number: k as u32,
            pose: [scale * c.x, scale * c.y, theta_unwrapped],
            body_velocity: [scale * xi.x, scale * xi.y, xi.z],
            shape: alpha,
            shape_velocity: dalpha.iter().map(|d| d / period).collect(),
            arc_length,
            gait_phase: (std::f64::consts::TAU * (t / period).rem_euclid(1.0)) as f32,
            gait_id: 0,
            quality: 0,
        });
    }

    // The recorder: noise, dropouts, jitter, axes.
    let n_m = labels.len();
    let mut positions = clean;
    for p in positions.iter_mut() {
        if settings.noise_m > 0.0 {
            for c in p.iter_mut() {
                *c += settings.noise_m * standard_normal(&mut rng);
            }
        }
    }
    if settings.dropout_rate > 0.0 {
        let p_end = 1.0 / settings.dropout_mean_frames.max(1.0);
        for m in 0..n_m {
            let mut in_gap = false;
            for k in 0..n_frames {
                in_gap = if in_gap {
                    rng.random::<f64>() >= p_end
                } else {
                    rng.random::<f64>() < settings.dropout_rate
                };
                if in_gap {
                    positions[k * n_m + m] = [f64::NAN; 3];
                }
            }
        }
    }
    if settings.up_axis == UpAxis::Y {
        for p in positions.iter_mut() {
            *p = [p[0], p[2], -p[1]];
        }
    }
    let mut stamps_ns = Vec::with_capacity(n_frames);
    for k in 0..n_frames {
        let jitter = if settings.jitter_s > 0.0 {
            settings.jitter_s * standard_normal(&mut rng)
        } else {
            0.0
        };
        stamps_ns.push(((k as f64 * dt + jitter) * 1e9).round() as i64);
    }
    let mut provenance = Provenance {
        source_format: "synth".into(),
        source_file: String::new(),
        source_units: "m".into(),
        up_axis: match settings.up_axis {
            UpAxis::Z => "z".into(),
            UpAxis::Y => "y".into(),
        },
        details: Default::default(),
    };
    provenance.details.insert("system".into(), system.name());
    provenance
        .details
        .insert("seed".into(), settings.seed.to_string());
    provenance
        .details
        .insert("noise_m".into(), settings.noise_m.to_string());
    let markers = MarkerTrajectories {
        labels,
        stamps_ns,
        frame_numbers: (0..n_frames as u64).collect(),
        positions,
        labels_stable: true,
        nominal_rate_hz: Some(settings.rate_hz),
        provenance,
    };
    Ok(SynthOutput { markers, truth })
}

fn wrap(a: f64) -> f64 {
    let t = std::f64::consts::TAU;
    a - t * ((a + std::f64::consts::PI) / t).floor()
}

#[cfg(test)]
mod tests {
    use super::*;
    use geoswim_core::Elongation;

    fn piecewise(b: f64) -> System {
        System::preset("piecewise")
            .and_then(|s| s.modified(|spec| spec.elongation = Elongation::Quadratic { b }))
            .expect("piecewise preset")
    }

    #[test]
    fn straight_body_puts_markers_on_the_axis_at_their_reference_positions() {
        let system = piecewise(0.0);
        let renderer = BackboneRenderer::new(&system);
        for u in [-0.45, -0.1, 0.0, 0.3, 0.5] {
            let p = renderer.point_mid(&[0.0, 0.0], u).expect("point");
            assert!((p.x - u).abs() < 1e-14 && p.y.abs() < 1e-14, "{u}: {p}");
        }
    }

    #[test]
    fn constant_curvature_arc_matches_the_closed_form() {
        // Tail half α₁ = 2, head half α₂ = 2: one arc of curvature 2, p(u) = (sin 2u, 1 − cos 2u)/2,
        // stretched by λ = 1 + b κ² (θ is integrated in reference arc length, so λ scales the arc).
        let b = 0.05;
        let system = piecewise(b);
        let renderer = BackboneRenderer::new(&system);
        let lam = 1.0 + b * 4.0;
        for u in [-0.4, -0.2, 0.1, 0.45] {
            let p = renderer.point_mid(&[2.0, 2.0], u).expect("point");
            let (ex, ey) = (
                lam * (2.0 * u).sin() / 2.0,
                lam * (1.0 - (2.0 * u).cos()) / 2.0,
            );
            assert!(
                (p.x - ex).abs() < 1e-13 && (p.y - ey).abs() < 1e-13,
                "{u}: {p} vs ({ex}, {ey})"
            );
        }
        let l = renderer.arc_length(&[2.0, 2.0], -0.5, 0.0).expect("length");
        assert!((l - 0.5 * lam).abs() < 1e-13);
    }

    #[test]
    fn truth_pose_matches_the_core_simulation_after_one_period() {
        let system = piecewise(0.05);
        let gait = Gait::circle([0.0, 0.0], 2.0);
        let mut settings = SynthSettings::new(Rig::piecewise_default(2, 1.0));
        settings.periods = 1.0;
        settings.rate_hz = 200.0;
        let out = synthesize(&system, &gait, &settings).expect("synth");
        let last = out.truth.last().expect("frames");
        let sim = system
            .simulate(&gait, &Default::default())
            .expect("simulate");
        for k in 0..3 {
            assert!(
                (last.pose[k] - sim.displacement[k]).abs() < 1e-9,
                "{k}: {:?} vs {}",
                last.pose,
                sim.displacement
            );
        }
    }

    #[test]
    fn noise_dropouts_and_jitter_are_as_asked_and_seeded() {
        let system = piecewise(0.0);
        let gait = Gait::circle([0.0, 0.0], 2.0);
        let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
        let clean = synthesize(&system, &gait, &settings).expect("clean");
        settings.noise_m = 3e-4;
        settings.dropout_rate = 0.01;
        settings.jitter_s = 2e-4;
        let noisy = synthesize(&system, &gait, &settings).expect("noisy");
        let again = synthesize(&system, &gait, &settings).expect("again");
        assert_eq!(noisy.markers.stamps_ns, again.markers.stamps_ns);
        let (mut sum, mut n, mut missing) = (0.0, 0usize, 0usize);
        for (a, b) in noisy.markers.positions.iter().zip(&clean.markers.positions) {
            if a[0].is_nan() {
                missing += 1;
                continue;
            }
            for k in 0..3 {
                sum += (a[k] - b[k]).powi(2);
                n += 1;
            }
        }
        let sigma = (sum / n as f64).sqrt();
        assert!((sigma - 3e-4).abs() < 0.1 * 3e-4, "sigma {sigma}");
        let frac = missing as f64 / noisy.markers.positions.len() as f64;
        // stationary fraction of a two-state chain: p / (p + 1/mean) = 0.01 / (0.01 + 1/3)
        assert!((frac - 0.0291).abs() < 0.012, "missing fraction {frac}");
        let dts: Vec<f64> = noisy
            .markers
            .stamps_ns
            .windows(2)
            .map(|w| (w[1] - w[0]) as f64 * 1e-9)
            .collect();
        assert!(dts.iter().all(|d| *d > 0.0));
        let mean_dt = dts.iter().sum::<f64>() / dts.len() as f64;
        assert!((mean_dt - 1.0 / 120.0).abs() < 1e-5);
    }
}
