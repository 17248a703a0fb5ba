//! # geoswim-datadriven
//!
//! The data path of geoswim (thesis ch. 4, §5.2.2): motion-capture logs in,
//! empirical local connection out.
//!
//! - [`markers`]: the in-memory recording every importer produces;
//! - [`import`]: Motive CSV, Vicon CSV, C3D and tidy CSV importers;
//! - [`rig`]: which markers sit on which actuator (`geoswim.rig`);
//! - [`identity`]: marker identities rebuilt from geometry and motion (unlabelled, hopping or swapped columns);
//! - [`motion`]: shape, pose and their rates over a recording ([`differentiate`]: the smoother);
//! - [`empirical`]: the rcond-adaptive kNN regression of the local connection;
//! - [`shape`]: circle fits / link angles and the body pose, per frame;
//! - [`state`]: the per-frame swimmer state written as `/geoswim/state`;
//! - [`synth`]: the simulated robot and recorder (truth side of the tests).

// `!(x > 0.0)` is how this crate rejects NaN along with non-positive values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod differentiate;
pub mod empirical;
pub mod error;
pub mod identity;
pub mod import;
pub mod markers;
pub mod motion;
pub mod rig;
pub mod shape;
pub mod state;
pub mod synth;

pub use error::{Error, Result};
pub use geoswim_core as core;
pub use markers::{MarkerTrajectories, Provenance};
pub use rig::{Actuator, Rig, ShapeModel};
pub use state::SwimmerState;
