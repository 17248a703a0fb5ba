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

/// Creates the output directory `dir` and its parents (Err names the directory).
pub fn create_out_dir(dir: &std::path::Path) -> anyhow::Result<()> {
    use anyhow::Context;
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))
}

/// Writes `value` to `path` as pretty-printed JSON, atomically ([`crate::atomic::write_atomic`]).
pub fn write_json<T: serde::Serialize + ?Sized>(
    path: &std::path::Path,
    value: &T,
) -> anyhow::Result<()> {
    crate::atomic::write_atomic(path, serde_json::to_string_pretty(value)?.as_bytes())
}
