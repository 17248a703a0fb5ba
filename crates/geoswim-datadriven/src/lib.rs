//! # geoswim-datadriven
//!
//! The data path of geoswim (thesis ch. 4, §5.2.2): motion-capture logs in,
//! empirical local connection out.
//!
//! - [`markers`]: the in-memory recording every importer produces;
//! - [`mcap_log`]: reading any ROS 2 MCAP mocap log and writing the geoswim log,
//!   built on [`ros2msg`] (schema text) and [`cdr`] (message decoding);
//! - [`import`]: Motive CSV, Vicon CSV, C3D and tidy CSV importers;
//! - [`convert`]: any recording to the geoswim log (`geoswim convert`);
//! - [`clean`]: time order, duplicates, axes to z up, short gaps;
//! - [`rig`]: which markers sit on which actuator (`geoswim.rig`);
//! - [`identity`]: marker identities rebuilt from geometry and motion (unlabelled, hopping or swapped columns);
//! - [`shape`]: circle fits / link angles and the body pose, per frame;
//! - [`motion`]: shape, pose and their rates over a recording ([`differentiate`]: the smoother);
//! - [`empirical`]: the rcond-adaptive kNN regression of the local connection;
//! - [`state`]: the per-frame swimmer state written as `/geoswim/state`;
//! - [`diagnose`]: where the sim-to-real gap lies, which effect causes it, how far it shrinks;
//! - [`trial`]: one recording from its file to measured motion;
//! - [`synth`]: the simulated robot and recorder (truth side of the tests).

// `!(x > 0.0)` is how this crate rejects NaN along with non-positive values.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod cdr;
pub mod clean;
pub mod convert;
pub mod diagnose;
pub mod differentiate;
pub mod empirical;
pub mod error;
pub mod identity;
pub mod import;
pub mod markers;
pub mod mcap_log;
pub mod motion;
pub mod rig;
pub mod ros2msg;
pub mod shape;
pub mod state;
pub mod synth;
pub mod trial;

pub use error::{Error, Result};
pub use geoswim_core as core;
pub use markers::{MarkerTrajectories, Provenance};
pub use rig::{Actuator, Rig, ShapeModel};
pub use state::SwimmerState;
