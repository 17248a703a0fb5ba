//! # geoswim-datadriven
//!
//! The data path of geoswim (thesis ch. 4, §5.2.2): motion-capture logs in,
//! empirical local connection out.
//!
//! - [`markers`]: the in-memory recording every importer produces;
//! - [`import`]: Motive CSV, Vicon CSV, C3D and tidy CSV importers;
//! - [`rig`]: which markers sit on which actuator (`geoswim.rig`);
//! - [`state`]: the per-frame swimmer state written as `/geoswim/state`.

pub mod error;
pub mod import;
pub mod markers;
pub mod rig;
pub mod state;

pub use error::{Error, Result};
pub use geoswim_core as core;
pub use markers::{MarkerTrajectories, Provenance};
pub use rig::{Actuator, Rig, ShapeModel};
pub use state::SwimmerState;
