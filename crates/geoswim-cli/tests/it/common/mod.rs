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

/// [`args`] with each `{}` word replaced by the next of `values` (a path or a text with
/// spaces stays one argument): `args_with("simulate --gait circle --out {}", &[&dir])`.
pub fn args_with<'a>(cmd: &'a str, values: &[&'a str]) -> Vec<&'a str> {
    let mut values = values.iter();
    let out = cmd
        .split_whitespace()
        .map(|w| match w {
            "{}" => *values.next().expect("a value for every {}"),
            w => w,
        })
        .collect();
    assert!(values.next().is_none(), "a {{}} for every value");
    out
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

/// Assert that the process exited with `code` and that its stderr holds every one of
/// `needles`; returns the stderr.
pub fn fails_with(o: &Output, code: i32, needles: &[&str]) -> String {
    let e = stderr(o);
    assert_eq!(o.status.code(), Some(code), "{e}");
    for n in needles {
        assert!(e.contains(n), "expected '{n}' in:\n{e}");
    }
    e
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

/// Writes `text` to the file `name` in `dir` (created with its parents if missing) and returns
/// the file's path.
pub fn write_file(dir: &Path, name: &str, text: &str) -> PathBuf {
    std::fs::create_dir_all(dir).expect("temp dir");
    let f = dir.join(name);
    std::fs::write(&f, text).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
    f
}

/// The path of the repository's example system or gait file `name` (examples/systems/).
pub fn example(name: &str) -> String {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../examples/systems")
        .join(name)
        .to_string_lossy()
        .into_owned()
}

/// The three numbers of a JSON array (x, y, θ).
pub fn vec3(v: &serde_json::Value) -> [f64; 3] {
    [0, 1, 2].map(|i| v[i].as_f64().expect("number"))
}
