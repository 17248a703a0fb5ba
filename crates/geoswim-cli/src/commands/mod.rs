//! One module per subcommand.

pub mod connection;
pub mod demo;
