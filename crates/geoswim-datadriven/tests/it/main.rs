//! The integration tests of geoswim-datadriven, one binary (one link, one file on disk) for all:
//! each module is one idea, run alone with `cargo test -p geoswim-datadriven --test it <module>`.

mod empirical_accuracy;
mod empirical_model;
mod empirical_optimal;
mod empirical_smooth_nd;
mod fuzz_regressions;
mod identity;
mod import_fixtures;
mod import_mutation;
mod import_real;
mod import_vendor_layouts;
mod mcap_bad_input;
mod mcap_fixtures;
mod mcap_python_interop;
mod mcap_roundtrip;
mod modal_robot;
mod pipeline;
