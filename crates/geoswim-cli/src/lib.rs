//! # geoswim-cli
//!
//! The `geoswim` command-line tool as a library: the command tree, the
//! writers of results (JSON, CSV, NPZ) and the plots (PNG, SVG). Plots are
//! drawn here, from data already computed by geoswim-core; compute
//! functions never take plotting flags.
//!
//! Exit codes of the binary ([`errors`]): 0 success, 1 failure (bad input,
//! unusable data or a computation that cannot be done), 2 usage error (from
//! clap). A failure prints one short chain on stderr, `error: <what>: <cause>`,
//! naming the file, field, shape or time stamp, and a `hint:` line where the
//! fix is known.

// Figures, reports and archives live in geoswim-output (shared with Python); re-exported
// under their old paths.
pub use geoswim_output::{animation, atomic, npz, plot, report, stretch_figures};
pub mod cli;
pub mod commands;
pub mod coords_args;
pub mod empirical_fields;
pub mod empirical_system;
pub mod errors;
pub mod gait_args;
pub mod progress;
pub mod system_args;

use std::process::ExitCode;

/// Parses the command line, runs it and prints any error as one short
/// chain with a hint where one is known (never a backtrace; see [`errors::render`]).
/// Usage errors exit from the parser with [`errors::EXIT_USAGE`].
pub fn run_from_args() -> ExitCode {
    let cli = cli::try_parse_from(std::env::args_os()).unwrap_or_else(|e| e.exit());
    match cli.command.run() {
        Ok(()) => ExitCode::from(errors::EXIT_SUCCESS),
        Err(err) => {
            eprintln!("{}", errors::render(&err));
            ExitCode::from(errors::EXIT_FAILURE)
        }
    }
}

/// Prints a JSON value on stdout; a closed pipe (`geoswim … | head`) is not an error.
pub fn print_json(value: &serde_json::Value) -> anyhow::Result<()> {
    use std::io::Write;
    let text = serde_json::to_string_pretty(value)?;
    let mut out = std::io::stdout().lock();
    match writeln!(out, "{text}").and_then(|()| out.flush()) {
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(()),
        other => Ok(other?),
    }
}
