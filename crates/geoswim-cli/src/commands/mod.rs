//! One module per subcommand.

pub mod animate;
pub mod connection;
pub mod connection_nd;
pub mod convert;
pub mod coords;
pub mod coords_nd;
pub mod demo;
pub mod diagnose;
pub mod empirical;
pub mod empirical_nd;
pub mod man;
pub mod optimize;
pub mod shape_space;
pub mod simulate;
pub mod simulate_nd;
pub mod sweep;
pub mod synth;
