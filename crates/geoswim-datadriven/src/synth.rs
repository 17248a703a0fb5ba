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

use std::collections::BTreeMap;
use std::path::Path;

use geoswim_core::quadrature::GaussLegendre;
use geoswim_core::reconstruction::integrate_body_velocity;
use geoswim_core::{CurvatureBasis, Gait, System, se2};
use nalgebra::{Isometry2, Point2, Vector3};
use rand::rngs::StdRng;
use rand::{RngExt, SeedableRng};
use serde::Serialize;

use crate::error::{Error, Result};
use crate::markers::{MarkerTrajectories, Provenance};
use crate::mcap_log::{GeoswimLogOut, LogWriteOptions, write_log};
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
    /// When set, dropout lengths are uniform on `[lo, hi]` frames instead of geometric with
    /// mean `dropout_mean_frames` (a marker hidden for 1–30 frames, as real rigs are).
    pub dropout_lengths: Option<(usize, usize)>,
    /// Probability per frame that the recorder loses whole frames (every marker): those
    /// frames are absent from the output and its `frame_numbers` skip them.
    pub frame_loss_rate: f64,
    /// Mean length of a whole-frame loss, frames (geometric).
    pub frame_loss_mean_frames: f64,
    /// Positions stored as `f32` (as most capture software writes them), then widened.
    pub float32: bool,
    /// Rig calibration errors: marker i really sits at `marker_s[i] + marker_s_error_m[i] /
    /// body_length_m` along the backbone, while the rig file keeps the nominal `marker_s`.
    /// Empty: no error; otherwise one entry per marker (metres).
    pub marker_s_error_m: Vec<f64>,
    /// Seconds at rest (shape held, body still) before the gait starts and after it ends.
    pub rest_s: f64,
    /// Seconds over which the gait speeds up from rest and slows down to rest (a cosine
    /// ramp of the gait speed; 0: the gait starts at full speed).
    pub ramp_s: f64,
    /// Relative variation ε of the gait speed (0 ≤ ε < 1): the gait phase advances at
    /// (1 + ε cos(2π m / P_v)) / T, P_v ≈ 1.7 T chosen so the recording still ends at the
    /// gait's end.
    pub speed_variation: f64,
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
            dropout_lengths: None,
            frame_loss_rate: 0.0,
            frame_loss_mean_frames: 2.0,
            float32: false,
            marker_s_error_m: Vec::new(),
            rest_s: 0.0,
            ramp_s: 0.0,
            speed_variation: 0.0,
        }
    }

    /// The clock of the gait: real time t ↦ gait time.
    fn time_warp(&self) -> TimeWarp {
        let motion = self.periods * self.period_s;
        let n_var = (motion / (1.7 * self.period_s)).round().max(1.0);
        TimeWarp {
            period: self.period_s,
            motion,
            rest: self.rest_s,
            ramp: self.ramp_s,
            eps: self.speed_variation,
            var_period: motion / n_var,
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
        pos("frame_loss_mean_frames", self.frame_loss_mean_frames)?;
        nonneg("noise_m", self.noise_m)?;
        nonneg("jitter_s", self.jitter_s)?;
        nonneg("rest_s", self.rest_s)?;
        nonneg("ramp_s", self.ramp_s)?;
        if !(0.0..1.0).contains(&self.frame_loss_rate) {
            return Err(Error::invalid(
                "frame_loss_rate",
                format!("must be in [0, 1), got {}", self.frame_loss_rate),
            ));
        }
        if !(0.0..1.0).contains(&self.speed_variation) {
            return Err(Error::invalid(
                "speed_variation",
                format!(
                    "must be in [0, 1) (the gait must not stop or run backwards), got {}",
                    self.speed_variation
                ),
            ));
        }
        if 2.0 * self.ramp_s > self.periods * self.period_s + self.ramp_s {
            return Err(Error::invalid(
                "ramp_s",
                format!(
                    "{} s ramps do not fit a {} s gait",
                    self.ramp_s,
                    self.periods * self.period_s
                ),
            ));
        }
        if let Some((lo, hi)) = self.dropout_lengths
            && (lo == 0 || hi < lo)
        {
            return Err(Error::invalid(
                "dropout_lengths",
                format!("must be 1 ≤ lo ≤ hi, got [{lo}, {hi}]"),
            ));
        }
        let n_markers: usize = self.rig.actuators.iter().map(|a| a.marker_s.len()).sum();
        if !self.marker_s_error_m.is_empty() && self.marker_s_error_m.len() != n_markers {
            return Err(Error::invalid(
                "marker_s_error_m",
                format!(
                    "{} entries for a rig of {n_markers} markers",
                    self.marker_s_error_m.len()
                ),
            ));
        }
        if let Some(e) = self.marker_s_error_m.iter().find(|e| !e.is_finite()) {
            return Err(Error::invalid(
                "marker_s_error_m",
                format!("must be finite, got {e}"),
            ));
        }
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

/// How large the standard trial set is ([`standard_trials`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialSetSize {
    /// Lanes of the lawnmower (one way; the sweep covers the square both ways).
    pub lanes: usize,
    /// Seconds of the one lawnmower period.
    pub lawnmower_period_s: f64,
    /// Periods of the circle (1 s each).
    pub circle_periods: f64,
    /// Periods of the ellipse (1.2 s each).
    pub ellipse_periods: f64,
}

impl TrialSetSize {
    /// The demo's full size: 17 lanes over 30 s, 10 circles, 8 ellipses.
    pub const FULL: TrialSetSize = TrialSetSize {
        lanes: 17,
        lawnmower_period_s: 30.0,
        circle_periods: 10.0,
        ellipse_periods: 8.0,
    };
    /// The demo's `--quick` size: 9 lanes over 16 s, 6 circles, 5 ellipses.
    pub const QUICK: TrialSetSize = TrialSetSize {
        lanes: 9,
        lawnmower_period_s: 16.0,
        circle_periods: 6.0,
        ellipse_periods: 5.0,
    };
}

/// One recording of the standard trial set.
#[derive(Debug, Clone, PartialEq)]
pub struct StandardTrial {
    /// Its name (`lawnmower`, `circle`, `ellipse`): the log's file stem.
    pub name: &'static str,
    /// The gait.
    pub gait: Gait,
    /// How it is recorded.
    pub settings: SynthSettings,
}

/// The standard trial set of a two-actuator robot on `rig`: what a lab records in its first
/// session, and what `geoswim demo` films. A lawnmower sweep of the square [−4, 4]² (the
/// empirical connection's excitation), a circle of radius 2.5 about 0 and an ellipse of axes
/// (3, 1.5) tilted by 0.7 rad about (0.5, 0) (the diagnosis's held-out gaits), each recorded at
/// 120 Hz with 0.3 mm marker noise and 0.2 % dropouts, seeds 10, 11, 12.
pub fn standard_trials(rig: &Rig, size: &TrialSetSize) -> Vec<StandardTrial> {
    let gaits = [
        (
            "lawnmower",
            Gait::lawnmower([-4.0, -4.0], [4.0, 4.0], size.lanes),
            size.lawnmower_period_s,
            1.0,
        ),
        (
            "circle",
            Gait::circle([0.0, 0.0], 2.5),
            1.0,
            size.circle_periods,
        ),
        (
            "ellipse",
            Gait::Ellipse {
                center: [0.5, 0.0],
                axes: [3.0, 1.5],
                tilt: 0.7,
            },
            1.2,
            size.ellipse_periods,
        ),
    ];
    gaits
        .into_iter()
        .enumerate()
        .map(|(i, (name, gait, period_s, periods))| {
            let mut settings = SynthSettings::new(rig.clone());
            settings.period_s = period_s;
            settings.periods = periods;
            settings.noise_m = 0.3e-3;
            settings.dropout_rate = 0.002;
            settings.seed = 10 + i as u64;
            StandardTrial {
                name,
                gait,
                settings,
            }
        })
        .collect()
}

/// A synthetic recording and the truth behind it.
#[derive(Debug, Clone)]
pub struct SynthOutput {
    /// The markers as the recorder would give them (noise, gaps, jittered stamps).
    pub markers: MarkerTrajectories,
    /// The true state at each frame's true instant (stamps are the true times), for every
    /// frame captured, including those lost by the recorder (join on `frame_number`).
    pub truth: Vec<SwimmerState>,
}

/// What a synthetic recording holds: the JSON of `geoswim synth --json` and Python's
/// `SynthResult.summary` (docs/interfaces.md).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SynthSummary {
    /// The log written (None when the recording was kept in memory only).
    pub log: Option<String>,
    /// The system's name.
    pub system: String,
    /// Frames the recorder gave.
    pub frames: usize,
    /// Markers per frame.
    pub markers: usize,
    /// Visible marker positions / (frames × markers): 1 − the dropouts' share.
    pub visible_fraction: f64,
    /// Capture rate, Hz.
    pub rate_hz: f64,
    /// Seed of the noise, dropouts and jitter.
    pub seed: u64,
}

impl SynthOutput {
    /// The summary of this recording of `system` made with `settings`, written to `log`.
    pub fn summary(
        &self,
        system: &System,
        settings: &SynthSettings,
        log: Option<&Path>,
    ) -> SynthSummary {
        SynthSummary {
            log: log.map(|p| p.display().to_string()),
            system: system.name().to_string(),
            frames: self.markers.n_frames(),
            markers: self.markers.n_markers(),
            visible_fraction: self.markers.n_visible() as f64
                / self.markers.positions.len().max(1) as f64,
            rate_hz: settings.rate_hz,
            seed: settings.seed,
        }
    }

    /// Writes the recording as a geoswim log at `path` (the markers, `settings.rig` as
    /// `geoswim.rig`, metadata `source_format = synth`, `synth_system` = the system's TOML,
    /// `synth_gait` = the gait's JSON; the markers' provenance names `path`) and returns its
    /// [`SynthSummary`]. The one writer of `geoswim synth` and Python's `synth(out=…)`, so the
    /// two write the same bytes.
    pub fn write_log(
        &mut self,
        path: &Path,
        system: &System,
        gait: &Gait,
        settings: &SynthSettings,
    ) -> Result<SynthSummary> {
        self.markers.provenance.source_file = path.display().to_string();
        let gait_json = serde_json::to_string(gait)
            .map_err(|e| Error::invalid("gait", format!("cannot serialise the gait: {e}")))?;
        let meta: BTreeMap<String, String> = [
            ("source_format", "synth".to_string()),
            ("synth_system", system.spec().to_toml()),
            ("synth_gait", gait_json),
        ]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v))
        .collect();
        write_log(
            path,
            &GeoswimLogOut {
                markers: &self.markers,
                states: &[],
                rig: Some(&settings.rig),
                metadata: Some(&meta),
            },
            &LogWriteOptions::default(),
        )?;
        Ok(self.summary(system, settings, Some(path)))
    }
}

/// The gait clock: real time t (s) ↦ gait time u (periods) and du/dt.
///
/// With t′ = t − rest and a cosine ramp of length R, the motion time is
/// m(t′) = (t′ − (R/π) sin(π t′/R)) / 2 on the ramp up (dm/dt = (1 − cos(π t′/R)) / 2),
/// R/2 + (t′ − R) at full speed, and symmetrically on the ramp down; it runs from 0 to
/// the gait's length P·T over a recording of 2·rest + R + P·T seconds. Then
/// u = (m + ε (P_v / 2π) sin(2π m / P_v)) / T and du/dt = (dm/dt)(1 + ε cos(2π m / P_v)) / T.
#[derive(Debug, Clone, Copy)]
struct TimeWarp {
    period: f64,
    motion: f64,
    rest: f64,
    ramp: f64,
    eps: f64,
    var_period: f64,
}

impl TimeWarp {
    /// Length of the recording, seconds.
    fn duration(&self) -> f64 {
        2.0 * self.rest + self.ramp + self.motion
    }

    /// (u, du/dt) at real time t.
    fn phase(&self, t: f64) -> (f64, f64) {
        let pi = std::f64::consts::PI;
        let r = self.ramp;
        let span = self.motion + r;
        let tp = t - self.rest;
        let (m, dm) = if tp <= 0.0 {
            (0.0, 0.0)
        } else if tp >= span {
            (self.motion, 0.0)
        } else if r > 0.0 && tp < r {
            (
                (tp - r / pi * (pi * tp / r).sin()) / 2.0,
                (1.0 - (pi * tp / r).cos()) / 2.0,
            )
        } else if r > 0.0 && tp > span - r {
            let q = span - tp;
            (
                self.motion - (q - r / pi * (pi * q / r).sin()) / 2.0,
                (1.0 - (pi * q / r).cos()) / 2.0,
            )
        } else {
            (tp - r / 2.0, 1.0)
        };
        let w = std::f64::consts::TAU / self.var_period;
        (
            (m + self.eps / w * (w * m).sin()) / self.period,
            dm * (1.0 + self.eps * (w * m).cos()) / self.period,
        )
    }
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
///
/// With a `link-modes` rig and a system that is not a link chain (the `serpenoid`, any
/// `modes` system), the robot filmed is the rig's chain of straight links driven along the
/// rig's modes ([`crate::modal::modal_robot`]: the system's drag, length and base frame; the
/// gait moves the mode amplitudes, which the truth reports as the shape). Markers then sit on
/// the links; `marker_height_m` is the height of their stilts.
pub fn synthesize(system: &System, gait: &Gait, settings: &SynthSettings) -> Result<SynthOutput> {
    settings.validate()?;
    gait.validate()?;
    let robot;
    let system =
        if settings.rig.shape_model == ShapeModel::LinkModes && !system.basis().is_rigid_links() {
            robot = crate::modal::modal_robot(system, &settings.rig)?;
            &robot
        } else {
            system
        };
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
    if matches!(
        rig.shape_model,
        ShapeModel::PiecewiseCircleFit | ShapeModel::LinkModes
    ) && rig.n_shape() != system.n_shapes()
    {
        return Err(Error::invalid(
            "rig.actuators",
            format!(
                "{} {} for a system with {} shape variables",
                rig.n_shape(),
                if rig.shape_model == ShapeModel::LinkModes {
                    "modes"
                } else {
                    "actuators"
                },
                system.n_shapes()
            ),
        ));
    }
    let renderer = BackboneRenderer::new(system);
    let scale = rig.body_length_m / system.spec().length;
    let warp = settings.time_warp();
    let n_frames = (warp.duration() * settings.rate_hz).floor() as usize + 1;
    let dt = 1.0 / settings.rate_hz;
    let labels = rig.marker_labels();
    // Where the markers really are: the rig's marker_s plus the calibration error.
    let marker_u: Vec<f64> = rig
        .actuators
        .iter()
        .flat_map(|a| a.marker_s.iter().copied())
        .enumerate()
        .map(|(i, u)| {
            u + settings.marker_s_error_m.get(i).copied().unwrap_or(0.0) / rig.body_length_m
        })
        .collect();
    let extents = rig.actuator_extents();
    // Shape and shape velocity (per second) at real time t.
    let shape_at = |t: f64| -> (Vec<f64>, Vec<f64>) {
        let (u, du) = warp.phase(t);
        let (a, da) = gait.sample(u);
        (a, da.iter().map(|d| d * du).collect())
    };

    let xi_at = |t: f64| -> geoswim_core::Result<Vector3<f64>> {
        let (a, da) = shape_at(t);
        let conn = system.connection(&a)?;
        let mut xi = Vector3::zeros();
        for i in 0..a.len() {
            xi -= conn.column(i) * da[i];
        }
        match settings.decoy {
            Decoy::None => {}
            Decoy::SpeedGain { k, reference } => {
                let speed = da.iter().map(|d| d.powi(2)).sum::<f64>().sqrt();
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
        let (alpha, dalpha) = shape_at(t);
        let (u_gait, _) = warp.phase(t);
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
            ShapeModel::LinkAngles | ShapeModel::LinkModes => Vec::new(),
        };
        truth.push(SwimmerState {
            stamp_ns: (t * 1e9).round() as i64,
            frame_number: k as u32,
            pose: [scale * c.x, scale * c.y, theta_unwrapped],
            body_velocity: [scale * xi.x, scale * xi.y, xi.z],
            shape: alpha,
            shape_velocity: dalpha,
            arc_length,
            gait_phase: (std::f64::consts::TAU * u_gait.rem_euclid(1.0)) as f32,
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
    if settings.float32 {
        for p in positions.iter_mut() {
            for c in p.iter_mut() {
                *c = f64::from(*c as f32);
            }
        }
    }
    if settings.dropout_rate > 0.0 {
        let p_end = 1.0 / settings.dropout_mean_frames.max(1.0);
        for m in 0..n_m {
            match settings.dropout_lengths {
                None => {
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
                Some((lo, hi)) => {
                    let mut k = 0;
                    while k < n_frames {
                        if rng.random::<f64>() < settings.dropout_rate {
                            let len = rng.random_range(lo..=hi);
                            for j in k..(k + len).min(n_frames) {
                                positions[j * n_m + m] = [f64::NAN; 3];
                            }
                            k += len;
                        } else {
                            k += 1;
                        }
                    }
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
    // Whole-frame losses: the recorder never writes those frames (never the first or last).
    let mut kept: Vec<bool> = vec![true; n_frames];
    if settings.frame_loss_rate > 0.0 {
        let p_end = 1.0 / settings.frame_loss_mean_frames.max(1.0);
        let mut lost = false;
        for keep in kept.iter_mut().take(n_frames.saturating_sub(1)).skip(1) {
            lost = if lost {
                rng.random::<f64>() >= p_end
            } else {
                rng.random::<f64>() < settings.frame_loss_rate
            };
            *keep = !lost;
        }
    }
    let frame_numbers: Vec<u64> = (0..n_frames as u64).filter(|&k| kept[k as usize]).collect();
    let stamps_ns: Vec<i64> = frame_numbers
        .iter()
        .map(|&k| stamps_ns[k as usize])
        .collect();
    let positions: Vec<[f64; 3]> = frame_numbers
        .iter()
        .flat_map(|&k| {
            positions[k as usize * n_m..(k as usize + 1) * n_m]
                .iter()
                .copied()
        })
        .collect();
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
        frame_numbers,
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

    #[test]
    fn the_gait_clock_rests_ramps_and_varies_smoothly_and_ends_at_the_gaits_end() {
        let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
        settings.period_s = 2.0;
        settings.periods = 3.0;
        settings.rest_s = 0.5;
        settings.ramp_s = 0.8;
        settings.speed_variation = 0.4;
        let w = settings.time_warp();
        assert!((w.duration() - (1.0 + 0.8 + 6.0)).abs() < 1e-12);
        assert_eq!(w.phase(0.3), (0.0, 0.0));
        let (u_end, du_end) = w.phase(w.duration());
        assert!((u_end - 3.0).abs() < 1e-12 && du_end == 0.0, "{u_end}");
        // du/dt is the derivative of u (central differences), and u never runs backwards.
        let h = 1e-6;
        let mut last = 0.0;
        for k in 0..=780 {
            let t = k as f64 * 0.01;
            let (u, du) = w.phase(t);
            let fd = (w.phase(t + h).0 - w.phase(t - h).0) / (2.0 * h);
            assert!((du - fd).abs() < 1e-6, "t {t}: {du} vs {fd}");
            assert!(u >= last - 1e-15 && du >= 0.0, "t {t}");
            last = u;
        }
        // The speed really varies: between (1 − ε)/T and (1 + ε)/T at full speed.
        let speeds: Vec<f64> = (150..650).map(|k| w.phase(k as f64 * 0.01).1).collect();
        let (lo, hi) = speeds
            .iter()
            .fold((f64::MAX, f64::MIN), |(a, b), &v| (a.min(v), b.max(v)));
        assert!(lo < 0.65 / 2.0 && hi > 1.35 / 2.0, "{lo} {hi}");
    }

    #[test]
    fn resting_ramping_and_uneven_speed_leave_the_net_motion_of_the_gait_unchanged() {
        // Drag-dominated motion is geometric: the displacement over a closed shape loop does not
        // depend on how fast the loop is traversed, so the re-timed recording must end where the
        // core's simulation of one period does.
        let system = piecewise(0.05);
        let gait = Gait::circle([0.5, -0.2], 2.0);
        let mut settings = SynthSettings::new(Rig::piecewise_default(2, 1.0));
        settings.periods = 1.0;
        settings.rate_hz = 200.0;
        settings.substeps = 4;
        settings.rest_s = 0.3;
        settings.ramp_s = 0.25;
        settings.speed_variation = 0.5;
        let out = synthesize(&system, &gait, &settings).expect("synth");
        let last = out.truth.last().expect("frames");
        let first = &out.truth[0];
        let sim = system
            .simulate(&gait, &Default::default())
            .expect("simulate");
        for k in 0..3 {
            assert!(
                (last.pose[k] - sim.displacement[k]).abs() < 1e-7,
                "{k}: {:?} vs {}",
                last.pose,
                sim.displacement
            );
        }
        // At rest at both ends: shape velocity and body velocity vanish.
        for st in [first, last] {
            assert!(st.shape_velocity.iter().all(|v| v.abs() < 1e-12));
            assert!(st.body_velocity.iter().all(|v| v.abs() < 1e-12));
        }
        // 2 × 0.3 s rest + 0.25 s of ramps (each loses half its length) + 1 s of gait, 200 Hz.
        assert!(
            (370..=371).contains(&out.truth.len()),
            "{}",
            out.truth.len()
        );
    }

    #[test]
    fn lost_frames_skip_frame_numbers_and_positions_are_float32_when_asked() {
        let system = piecewise(0.0);
        let gait = Gait::circle([0.0, 0.0], 2.0);
        let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
        let full = synthesize(&system, &gait, &settings).expect("full");
        settings.frame_loss_rate = 0.02;
        settings.frame_loss_mean_frames = 3.0;
        settings.float32 = true;
        let out = synthesize(&system, &gait, &settings).expect("lossy");
        let m = &out.markers;
        let n_m = m.labels.len();
        assert_eq!(m.positions.len(), m.frame_numbers.len() * n_m);
        assert_eq!(m.stamps_ns.len(), m.frame_numbers.len());
        let lost = full.markers.frame_numbers.len() - m.frame_numbers.len();
        // stationary lost fraction p / (p + 1/mean) = 0.02 / (0.02 + 1/3) ≈ 5.7 % of 481 frames
        assert!((10..=50).contains(&lost), "lost {lost}");
        assert!(m.frame_numbers.windows(2).any(|w| w[1] > w[0] + 1));
        assert_eq!(m.frame_numbers[0], 0);
        assert_eq!(*m.frame_numbers.last().expect("frames"), 480);
        for (j, &k) in m.frame_numbers.iter().enumerate() {
            assert_eq!(m.stamps_ns[j], full.markers.stamps_ns[k as usize]);
            for i in 0..n_m {
                let (a, b) = (
                    m.positions[j * n_m + i],
                    full.markers.positions[k as usize * n_m + i],
                );
                for c in 0..3 {
                    assert_eq!(a[c], f64::from(b[c] as f32));
                }
            }
        }
        assert_eq!(out.truth.len(), 481);
    }

    #[test]
    fn calibration_errors_move_the_markers_along_the_backbone_and_gaps_have_the_asked_lengths() {
        let system = piecewise(0.0);
        let gait = Gait::circle([0.0, 0.0], 1e-9);
        let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.5));
        settings.periods = 0.1;
        let clean = synthesize(&system, &gait, &settings).expect("clean");
        let n_m = clean.markers.labels.len();
        settings.marker_s_error_m = (0..n_m).map(|i| 1e-3 * (i as f64 - 2.0)).collect();
        let moved = synthesize(&system, &gait, &settings).expect("moved");
        // A straight body along world x: marker i moves by its error along x.
        for i in 0..n_m {
            let dx = moved.markers.positions[i][0] - clean.markers.positions[i][0];
            assert!((dx - 1e-3 * (i as f64 - 2.0)).abs() < 1e-9, "{i}: {dx}");
        }
        settings.marker_s_error_m = vec![0.0; n_m + 1];
        assert!(synthesize(&system, &gait, &settings).is_err());
        settings.marker_s_error_m.clear();
        // Uniform gap lengths in [5, 9]: every run of missing frames (not cut by the log's end).
        settings.periods = 20.0;
        settings.dropout_rate = 0.01;
        settings.dropout_lengths = Some((5, 9));
        let gappy = synthesize(&system, &gait, &settings).expect("gappy");
        let n_f = gappy.markers.frame_numbers.len();
        let mut runs = Vec::new();
        for i in 0..n_m {
            let mut run = 0;
            for k in 0..n_f {
                if gappy.markers.positions[k * n_m + i][0].is_nan() {
                    run += 1;
                } else if run > 0 {
                    runs.push(run);
                    run = 0;
                }
            }
        }
        assert!(runs.len() > 20, "{} runs", runs.len());
        // Two gaps can touch and merge into one run of up to 18 frames; none is shorter than 5.
        assert!(runs.iter().all(|&r| (5..=18).contains(&r)), "{runs:?}");
        assert!(runs.iter().filter(|&&r| r <= 9).count() * 10 >= runs.len() * 8);
        settings.dropout_lengths = Some((0, 3));
        assert!(synthesize(&system, &gait, &settings).is_err());
    }
}
