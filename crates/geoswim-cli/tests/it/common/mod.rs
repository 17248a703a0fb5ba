//! Helpers shared by the CLI's integration tests (`mod common;` in each test file): run the
//! `geoswim` binary, read its stderr, make a fresh temporary directory.
#![allow(dead_code)] // each test file uses its own subset

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// The words of `cmd`, split at whitespace, as the arguments of [`geoswim`]:
/// `geoswim(&args("connection --system purcell --json"))` reads like the shell command.
pub fn args(cmd: &str) -> Vec<&str> {
    cmd.split_whitespace().collect()
}

/// Run the built `geoswim` binary with `args` (no backtraces, so errors read as users see them).
pub fn geoswim(args: &[&str]) -> Output {
    geoswim_in(args, None)
}

/// [`geoswim`] with the working directory `dir` (the test's own when `None`).
pub fn geoswim_in(args: &[&str], dir: Option<&Path>) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_geoswim"));
    c.args(args).env("RUST_BACKTRACE", "0");
    if let Some(d) = dir {
        c.current_dir(d);
    }
    c.output().expect("the geoswim binary runs")
}

/// The process's stderr as text.
pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Assert that the process succeeded, showing its stderr if not.
pub fn ok(o: &Output) {
    assert!(o.status.success(), "{}", stderr(o));
}

/// Assert that the process succeeded and parse its stdout as JSON.
pub fn json(o: &Output) -> serde_json::Value {
    ok(o);
    serde_json::from_slice(&o.stdout).expect("JSON on stdout")
}

/// `<tmp>/<prefix>-<pid>-<name>`, emptied (removed if it exists); created when `create`.
pub fn fresh_dir(prefix: &str, name: &str, create: bool) -> PathBuf {
    let d = std::env::temp_dir().join(format!("{prefix}-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    if create {
        std::fs::create_dir_all(&d).expect("temp dir");
    }
    d
}
