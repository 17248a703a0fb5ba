//! # geoswim-datadriven
//!
//! The data path of geoswim (thesis ch. 4, §5.2.2): motion-capture logs in, empirical local
//! connection and sim-to-real diagnosis out. Use it to measure how a real robot's body
//! velocity depends on its shape change, and to find which unmodelled effect (stretch, drag
//! ratio, head drag, a frame offset) separates it from the model of geoswim-core.
//!
//! A simulated robot recorded to an MCAP log, read back, and its empirical connection fitted
//! and compared with the model that made the data:
//!
//! ```
//! use geoswim_core::{Gait, System};
//! use geoswim_datadriven::empirical::{EmpiricalSettings, Samples, Support, fit_empirical};
//! use geoswim_datadriven::mcap_log::{GeoswimLogOut, LogWriteOptions, write_log};
//! use geoswim_datadriven::synth::{SynthSettings, synthesize};
//! use geoswim_datadriven::trial::{TrialOptions, load_trial};
//! use geoswim_datadriven::Rig;
//!
//! // The robot: the piecewise preset, 0.22 m, three markers per actuator, 120 Hz, no noise,
//! // sweeping its shape space on a lawnmower gait for 30 s.
//! let model = System::preset("piecewise")?;
//! let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
//! settings.period_s = 30.0;
//! settings.periods = 1.0;
//! settings.noise_m = 0.0;
//! let out = synthesize(&model, &Gait::lawnmower([-3.0, -3.0], [3.0, 3.0], 17), &settings)?;
//!
//! // Write the geoswim log (markers + the geoswim.rig record) and read it as a trial.
//! let path = std::env::temp_dir().join(format!("geoswim-doc-{}.mcap", std::process::id()));
//! let log = GeoswimLogOut { markers: &out.markers, states: &[], rig: Some(&settings.rig), metadata: None };
//! write_log(&path, &log, &LogWriteOptions::default())?;
//! let trial = load_trial(&path, &TrialOptions::default())?;
//! std::fs::remove_file(&path).ok();
//! assert_eq!(trial.motion.len(), out.markers.n_frames());
//!
//! // The empirical connection on a 7 × 7 grid inside the swept square, against the model.
//! let fit = fit_empirical(
//!     &Samples::from_motions([&trial.motion])?,
//!     &EmpiricalSettings { grid: 7, range: Some([(-2.4, 2.4), (-2.4, 2.4)]), ..Default::default() },
//! )?;
//! let (mut worst, mut largest) = (0.0f64, 0.0f64);
//! for (i, &a1) in fit.alpha1.iter().enumerate() {
//!     for (j, &a2) in fit.alpha2.iter().enumerate() {
//!         let exact = model.connection(&[a1, a2])?;
//!         let node = fit.node(i, j);
//!         assert_eq!(node.support, Support::Supported);
//!         for r in 0..3 {
//!             for c in 0..2 {
//!                 worst = worst.max((node.a[r][c] - exact[(r, c)]).abs());
//!                 largest = largest.max(exact[(r, c)].abs());
//!             }
//!         }
//!     }
//! }
//! assert!(worst < 0.02 * largest, "{worst} vs max |A| = {largest}");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! Modules:
//!
//! - [`markers`]: the in-memory recording every importer produces;
//! - [`mcap_log`]: reading any ROS 2 MCAP mocap log and writing the geoswim log,
//!   built on [`ros2msg`] (schema text) and [`cdr`] (message decoding);
//! - [`import`]: Motive CSV, Vicon CSV, C3D and tidy CSV importers;
//! - [`convert`]: any recording to the geoswim log (`geoswim convert`);
//! - [`clean`]: time order, duplicates, axes to z up, short gaps;
//! - [`rig`]: which markers sit on which actuator (`geoswim.rig`);
//! - [`identity`]: marker identities rebuilt from geometry and motion (unlabelled, hopping or swapped columns);
//! - [`shape`]: circle fits / link angles / link angles projected on modes, and the body pose, per frame;
//! - [`modal`]: robots measured in a mode space (link chains driven along curvature modes);
//! - [`motion`]: shape, pose and their rates over a recording ([`differentiate`]: the smoother);
//! - [`empirical`]: the rcond-adaptive kNN regression of the local connection;
//! - [`empirical_nd`]: the m-D empirical connection as the CLI and Python report it;
//! - [`empirical_report`]: the planar analysis and the typed summaries of `empirical.json`;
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
pub mod empirical_nd;
pub mod empirical_report;
pub mod error;
pub mod identity;
pub mod import;
pub mod markers;
pub mod mcap_log;
pub mod modal;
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
pub use rig::{Actuator, Rig, RigModes, ShapeModel};
pub use state::SwimmerState;
