//! The CLI's end-to-end tests, one binary for all (one link, one file on disk): each
//! module is one idea, run alone with `cargo test -p geoswim-cli --test it <module>`.

mod cli;
mod common;
mod data_path;
mod demo;
mod empirical_nd;
mod empirical_system;
mod ndim;
mod newcomer;
mod optimal_nd;
mod snapshots;
