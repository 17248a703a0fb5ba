//! # geoswim-datadriven
//!
//! The data path of geoswim (thesis ch. 4, §5.2.2): motion-capture logs in,
//! empirical local connection out.
//!
//! - [`markers`]: the in-memory recording every importer produces;
//! - [`rig`]: which markers sit on which actuator (`geoswim.rig`);
//! - [`state`]: the per-frame swimmer state written as `/geoswim/state`;
//! - [`mcap_log`]: reading any ROS 2 MCAP mocap log and writing the geoswim log,
//!   built on [`ros2msg`] (schema text) and [`cdr`] (message decoding).

pub mod cdr;
pub mod error;
pub mod markers;
pub mod mcap_log;
pub mod rig;
pub mod ros2msg;
pub mod state;

pub use error::{Error, Result};
pub use geoswim_core as core;
pub use markers::{MarkerTrajectories, Provenance};
pub use rig::{Actuator, Rig, ShapeModel};
pub use state::SwimmerState;
