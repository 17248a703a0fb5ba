//! The per-frame swimmer state: pose, body velocity, shape and shape velocity.
//!
//! Written to MCAP as `/geoswim/state` (`geoswim_msgs/msg/SwimmerState`,
//! research note formats_and_diagnosis.md §D.1). Units: pose in metres and
//! radians (θ unwrapped), body velocity in m/s and rad/s in the body frame,
//! shape in the model's units (radians of turning per body length of
//! reference arc, or joint angles in radians).

/// Quality bit: the frame's markers were filled by interpolation.
pub const QUALITY_INTERPOLATED: u8 = 1;
/// Quality bit: a marker label was repaired.
pub const QUALITY_LABEL_REPAIRED: u8 = 2;
/// Quality bit: the derivative used a one-sided or edge stencil.
pub const QUALITY_EDGE: u8 = 4;
/// Quality bit: the frame is excluded from fits (missing markers, bad fit).
pub const QUALITY_EXCLUDED: u8 = 8;

/// One frame of `/geoswim/state`.
#[derive(Debug, Clone, PartialEq)]
pub struct SwimmerState {
    /// Capture time, nanoseconds (same clock as the markers).
    pub stamp_ns: i64,
    /// Source frame number.
    pub frame_number: u32,
    /// World pose (x \[m\], y \[m\], θ \[rad\], unwrapped) of the body frame.
    pub pose: [f64; 3],
    /// Body velocity (v_x, v_y [m/s], ω [rad/s]) in the body frame.
    pub body_velocity: [f64; 3],
    /// Shape α.
    pub shape: Vec<f64>,
    /// Shape velocity α̇ (per second).
    pub shape_velocity: Vec<f64>,
    /// Physical arc length of each actuator, metres (empty for link chains).
    pub arc_length: Vec<f64>,
    /// Gait phase in [0, 2π), NaN if none.
    pub gait_phase: f32,
    /// Gait identifier (0 if none).
    pub gait_id: u16,
    /// Quality bits (`QUALITY_*`).
    pub quality: u8,
}

/// The ros2msg text of `geoswim_msgs/msg/SwimmerState` (top level, without dependencies).
pub const SWIMMER_STATE_MSG: &str = "std_msgs/Header header
uint32 frame_number
float64[3] pose
float64[3] body_velocity
float64[] shape
float64[] shape_velocity
float64[] arc_length
float32 gait_phase
uint16 gait_id
uint8 quality
";
