//! # geoswim-datadriven
//!
//! The data path of geoswim (thesis ch. 4, §5.2.2): motion-capture logs in,
//! empirical local connection out.
//!
//! - [`markers`]: the in-memory recording every importer produces;
//! - [`rig`]: which markers sit on which actuator (`geoswim.rig`);
//! - [`state`]: the per-frame swimmer state written as `/geoswim/state`;
//! - [`synth`]: the simulated robot and recorder (truth side of the tests).

pub mod error;
pub mod markers;
pub mod rig;
pub mod state;
pub mod synth;

pub use error::{Error, Result};
pub use geoswim_core as core;
pub use markers::{MarkerTrajectories, Provenance};
pub use rig::{Actuator, Rig, ShapeModel};
pub use state::SwimmerState;
