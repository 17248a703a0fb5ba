//! # geoswim-datadriven
//!
//! The data path of geoswim: motion-capture logs in, empirical local
//! connection out, then the sim-to-real diagnosis. This crate is being
//! filled by the data-path issues; it exposes nothing yet, and claims nothing.

pub use geoswim_core as core;
