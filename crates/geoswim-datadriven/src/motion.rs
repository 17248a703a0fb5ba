//! Shape, pose and their rates over a whole recording.
//!
//! markers → [`crate::shape`] (α, λ, g per frame) → [`crate::differentiate`]
//! (smoothed α, α̇, pose and its rate) → body velocity ξ = g⁻¹ġ, i.e.
//! v_body = R(θ)ᵀ (ẋ, ẏ), ω = θ̇, with θ unwrapped.
//!
//! Units: α in the model's units, α̇ per second; pose in metres and radians;
//! body velocity in m/s and rad/s. [`Motion::body_velocity_model`] gives the
//! model's units (body lengths per second, rad/s), the units of every
//! comparison with a model (docs/physics.md §5).

use geoswim_core::BaseFrame;

use crate::differentiate::{SavitzkyGolay, unwrap_angles};
use crate::error::{Error, Result};
use crate::markers::MarkerTrajectories;
use crate::rig::Rig;
use crate::shape::ShapeExtractor;
use crate::state::{QUALITY_EDGE, QUALITY_EXCLUDED, SwimmerState};

/// How motion is measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionSettings {
    /// The body frame whose pose and velocity are reported (the model's base frame).
    pub base_frame: BaseFrame,
    /// The smoothing differentiator.
    pub smoothing: SavitzkyGolay,
    /// Frames whose markers sit farther than this (RMS, metres) from the rebuilt
    /// backbone are excluded (a swapped or stray marker). None: no limit.
    pub max_fit_rms_m: Option<f64>,
}

impl Default for MotionSettings {
    fn default() -> Self {
        MotionSettings {
            base_frame: BaseFrame::Center,
            smoothing: SavitzkyGolay::default(),
            max_fit_rms_m: None,
        }
    }
}

/// Measured motion, one entry per frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Motion {
    /// Frame stamps, ns.
    pub stamps_ns: Vec<i64>,
    /// Source frame numbers.
    pub frame_numbers: Vec<u64>,
    /// Number of shape variables m.
    pub n_shape: usize,
    /// Smoothed α, row-major frames × m.
    pub alpha: Vec<f64>,
    /// α̇ per second, frames × m.
    pub alpha_dot: Vec<f64>,
    /// Smoothed pose (x, y \[m\], θ \[rad\], unwrapped).
    pub pose: Vec<[f64; 3]>,
    /// Body velocity (v_x, v_y [m/s], ω [rad/s]).
    pub body_velocity: Vec<[f64; 3]>,
    /// Measured stretch λ per actuator, frames × actuators (raw, unsmoothed).
    pub stretch: Vec<f64>,
    /// Physical arc length per actuator, metres, frames × actuators.
    pub arc_length: Vec<f64>,
    /// Number of actuators.
    pub n_actuators: usize,
    /// Quality bits per frame (`state::QUALITY_*`).
    pub quality: Vec<u8>,
    /// Body length, metres.
    pub body_length_m: f64,
    /// `link-modes` rigs: per frame, the RMS joint-angle residual of the projection onto the
    /// modes, radians (raw, unsmoothed; frames above the rig's `max_residual_rad` are
    /// excluded); NaN for the other shape models and for motion read from states.
    pub mode_residual_rad: Vec<f64>,
}

impl Motion {
    /// Number of frames.
    pub fn len(&self) -> usize {
        self.stamps_ns.len()
    }

    /// Whether there are no frames.
    pub fn is_empty(&self) -> bool {
        self.stamps_ns.is_empty()
    }

    /// Times in seconds from the first frame.
    pub fn times_s(&self) -> Vec<f64> {
        let t0 = self.stamps_ns.first().copied().unwrap_or(0);
        self.stamps_ns
            .iter()
            .map(|&t| (t - t0) as f64 * 1e-9)
            .collect()
    }

    /// α of frame k.
    pub fn alpha_at(&self, k: usize) -> &[f64] {
        &self.alpha[k * self.n_shape..(k + 1) * self.n_shape]
    }

    /// α̇ of frame k.
    pub fn alpha_dot_at(&self, k: usize) -> &[f64] {
        &self.alpha_dot[k * self.n_shape..(k + 1) * self.n_shape]
    }

    /// Body velocity of frame k in the model's units: (v_x/L, v_y/L, ω).
    pub fn body_velocity_model(&self, k: usize) -> [f64; 3] {
        let v = self.body_velocity[k];
        [v[0] / self.body_length_m, v[1] / self.body_length_m, v[2]]
    }

    /// Whether frame k can enter a fit: not excluded, not an edge of the smoother
    /// (its one-sided windows are biased), everything finite.
    pub fn usable(&self, k: usize) -> bool {
        self.quality[k] & (QUALITY_EXCLUDED | QUALITY_EDGE) == 0
            && self
                .alpha_at(k)
                .iter()
                .chain(self.alpha_dot_at(k))
                .all(|v| v.is_finite())
            && self.body_velocity[k].iter().all(|v| v.is_finite())
    }

    /// ORs per-frame quality bits (e.g. the cleaning report's `frame_flags`) into the motion.
    pub fn add_quality_flags(&mut self, flags: &[u8]) -> Result<()> {
        if flags.len() != self.len() {
            return Err(Error::data(
                "quality flags",
                format!("{} flags for {} frames", flags.len(), self.len()),
            ));
        }
        for (q, f) in self.quality.iter_mut().zip(flags) {
            *q |= f;
        }
        Ok(())
    }

    /// Number of usable frames.
    pub fn n_usable(&self) -> usize {
        (0..self.len()).filter(|&k| self.usable(k)).count()
    }

    /// The `/geoswim/state` messages of this motion.
    pub fn to_states(&self) -> Vec<SwimmerState> {
        (0..self.len())
            .map(|k| SwimmerState {
                stamp_ns: self.stamps_ns[k],
                frame_number: self.frame_numbers[k] as u32,
                pose: self.pose[k],
                body_velocity: self.body_velocity[k],
                shape: self.alpha_at(k).to_vec(),
                shape_velocity: self.alpha_dot_at(k).to_vec(),
                arc_length: self.arc_length[k * self.n_actuators..(k + 1) * self.n_actuators]
                    .to_vec(),
                gait_phase: f32::NAN,
                gait_id: 0,
                quality: self.quality[k],
            })
            .collect()
    }

    /// A motion read back from `/geoswim/state` messages (stretch is not stored there: NaN).
    pub fn from_states(states: &[SwimmerState], body_length_m: f64) -> Result<Self> {
        let Some(first) = states.first() else {
            return Err(Error::data("/geoswim/state", "no messages"));
        };
        let m = first.shape.len();
        let n_act = first.arc_length.len();
        let mut motion = Motion {
            stamps_ns: Vec::new(),
            frame_numbers: Vec::new(),
            n_shape: m,
            alpha: Vec::new(),
            alpha_dot: Vec::new(),
            pose: Vec::new(),
            body_velocity: Vec::new(),
            stretch: Vec::new(),
            arc_length: Vec::new(),
            n_actuators: n_act,
            quality: Vec::new(),
            body_length_m,
            mode_residual_rad: Vec::new(),
        };
        for s in states {
            if s.shape.len() != m || s.shape_velocity.len() != m || s.arc_length.len() != n_act {
                return Err(Error::data(
                    format!("/geoswim/state at stamp {} ns", s.stamp_ns),
                    format!(
                        "shape has {} values, shape_velocity {}, arc_length {}; the first message had {m}, {m}, {n_act}",
                        s.shape.len(),
                        s.shape_velocity.len(),
                        s.arc_length.len()
                    ),
                ));
            }
            motion.stamps_ns.push(s.stamp_ns);
            motion.frame_numbers.push(s.frame_number as u64);
            motion.alpha.extend_from_slice(&s.shape);
            motion.alpha_dot.extend_from_slice(&s.shape_velocity);
            motion.pose.push(s.pose);
            motion.body_velocity.push(s.body_velocity);
            motion.stretch.extend(std::iter::repeat_n(f64::NAN, n_act));
            motion.arc_length.extend_from_slice(&s.arc_length);
            motion.quality.push(s.quality);
            motion.mode_residual_rad.push(f64::NAN);
        }
        Ok(motion)
    }
}

/// Measures shape, pose and velocities from markers.
///
/// The stamps must increase strictly (clean duplicates and out-of-order frames
/// first, see [`crate::clean`]); a violation names the frame and stamps.
pub fn extract_motion(
    markers: &MarkerTrajectories,
    rig: &Rig,
    settings: &MotionSettings,
) -> Result<Motion> {
    settings.smoothing.validate()?;
    let context = || format!("recording {}", markers.provenance.source_file);
    for (k, w) in markers.stamps_ns.windows(2).enumerate() {
        if w[1] <= w[0] {
            return Err(Error::data(
                format!(
                    "{}: frame {} (stamp {} ns) after stamp {} ns",
                    context(),
                    k + 1,
                    w[1],
                    w[0]
                ),
                "time stamps must increase strictly: repeated or out-of-order frame (run the cleaning step)",
            ));
        }
    }
    let extractor = ShapeExtractor::new(rig, markers, settings.base_frame)?;
    let frames = extractor.all_frames(markers);
    let n = frames.len();
    let m = extractor.n_shape();
    let n_act = rig.actuators.len();
    let times = markers.times_s();
    let mut quality = vec![0u8; n];
    let max_mode_residual = rig.modes.as_ref().map(|m| m.max_residual_rad);
    for (k, f) in frames.iter().enumerate() {
        let too_far = settings.max_fit_rms_m.is_some_and(|lim| f.fit_rms_m > lim);
        // Off the mode space: the amplitudes do not describe the frame's shape.
        let off_modes = max_mode_residual.is_some_and(|lim| f.mode_residual_rad > lim);
        if !f.valid || too_far || off_modes {
            quality[k] |= QUALITY_EXCLUDED;
        }
    }
    let excluded: Vec<bool> = quality.iter().map(|q| q & QUALITY_EXCLUDED != 0).collect();
    let masked = |v: f64, k: usize| if excluded[k] { f64::NAN } else { v };
    let sg = settings.smoothing;
    let mut alpha = vec![f64::NAN; n * m];
    let mut alpha_dot = vec![f64::NAN; n * m];
    for i in 0..m {
        let raw: Vec<f64> = (0..n).map(|k| masked(frames[k].alpha[i], k)).collect();
        for (k, s) in sg.apply(&times, &raw).into_iter().enumerate() {
            alpha[k * m + i] = s.value;
            alpha_dot[k * m + i] = s.rate;
            if s.edge {
                quality[k] |= QUALITY_EDGE;
            }
        }
    }
    let xs: Vec<f64> = (0..n).map(|k| masked(frames[k].pose[0], k)).collect();
    let ys: Vec<f64> = (0..n).map(|k| masked(frames[k].pose[1], k)).collect();
    let ths = unwrap_angles(
        &(0..n)
            .map(|k| masked(frames[k].pose[2], k))
            .collect::<Vec<_>>(),
    );
    let (sx, sy, st) = (
        sg.apply(&times, &xs),
        sg.apply(&times, &ys),
        sg.apply(&times, &ths),
    );
    let mut pose = Vec::with_capacity(n);
    let mut body_velocity = Vec::with_capacity(n);
    for k in 0..n {
        let th = st[k].value;
        let (s, c) = th.sin_cos();
        let (vx, vy) = (sx[k].rate, sy[k].rate);
        pose.push([sx[k].value, sy[k].value, th]);
        body_velocity.push([c * vx + s * vy, -s * vx + c * vy, st[k].rate]);
        if sx[k].edge || sy[k].edge || st[k].edge {
            quality[k] |= QUALITY_EDGE;
        }
    }
    let mut stretch = Vec::with_capacity(n * n_act);
    let mut arc_length = Vec::with_capacity(n * n_act);
    for (k, f) in frames.iter().enumerate() {
        for i in 0..n_act {
            stretch.push(masked(f.stretch[i], k));
            arc_length.push(masked(f.arc_length[i], k));
        }
    }
    Ok(Motion {
        stamps_ns: markers.stamps_ns.clone(),
        frame_numbers: markers.frame_numbers.clone(),
        n_shape: m,
        alpha,
        alpha_dot,
        pose,
        body_velocity,
        stretch,
        arc_length,
        n_actuators: n_act,
        quality,
        body_length_m: rig.body_length_m,
        mode_residual_rad: frames.iter().map(|f| f.mode_residual_rad).collect(),
    })
}
