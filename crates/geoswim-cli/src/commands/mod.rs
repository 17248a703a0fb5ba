//! One module per subcommand.

pub mod connection;
pub mod coords;
pub mod demo;
pub mod optimize;
pub mod simulate;
pub mod sweep;
