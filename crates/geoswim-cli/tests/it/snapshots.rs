//! Snapshot tests (insta) of what a user reads: every `--help` text, and the error
//! messages of representative bad inputs, so that a change to either shows up in review.
//!
//! Snapshots live in `tests/it/snapshots/`. After an intended change of a help text or message:
//! `INSTA_UPDATE=always cargo test -p geoswim-cli --test it snapshots`, review the `.snap`
//! diffs (`git diff`), commit them. Under `CI=true` insta never writes snapshots: a
//! missing or different one fails.

use std::path::{Path, PathBuf};
use std::process::Command;

use clap::CommandFactory;
use geoswim_cli::cli::Cli;

use crate::common::args;

/// Help texts are rendered from the library's command tree (no process per subcommand).
#[test]
fn help_texts() {
    let mut root = Cli::command();
    root.build();
    insta::assert_snapshot!("help_geoswim", root.render_long_help().to_string());
    let names: Vec<String> = root
        .get_subcommands()
        .map(|s| s.get_name().to_string())
        .filter(|n| n != "help") // clap's own `help` subcommand
        .collect();
    for name in names {
        let sub = root
            .find_subcommand_mut(&name)
            .expect("subcommand listed above");
        let text = sub.render_long_help().to_string();
        assert!(
            text.contains("Example"),
            "`geoswim {name} --help` has no example:\n{text}"
        );
        insta::assert_snapshot!(format!("help_{name}"), text);
    }
}

/// A scratch directory, removed on drop.
struct Scratch(PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let d =
            std::env::temp_dir().join(format!("geoswim-snapshots-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("scratch dir");
        Scratch(d)
    }

    fn write(&self, name: &str, text: &[u8]) -> &Self {
        std::fs::write(self.0.join(name), text).expect("write input");
        self
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Runs the binary in `dir`; returns "exit code: N" and its stderr, with `dir` shown as
/// `[TMP]`. Failures print nothing on stdout and never panic.
fn failure(dir: &Path, args: &[&str]) -> String {
    let o = Command::new(env!("CARGO_BIN_EXE_geoswim"))
        .args(args)
        .current_dir(dir)
        .env("RUST_BACKTRACE", "0")
        .env_remove("RUST_LIB_BACKTRACE")
        .output()
        .expect("the geoswim binary runs");
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success(), "{args:?} succeeded:\n{stderr}");
    assert!(o.stdout.is_empty(), "{args:?} printed on stdout");
    assert!(!stderr.contains("panicked"), "{stderr}");
    let dir_text = dir.display().to_string();
    let stderr = stderr.replace(&dir_text, "[TMP]");
    format!(
        "exit code: {}\n$ geoswim {}\n{}",
        o.status
            .code()
            .map_or("signal".to_string(), |c| c.to_string()),
        args.join(" "),
        stderr.trim_end()
    )
}

fn ok(dir: &Path, args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_geoswim"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("the geoswim binary runs");
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

#[test]
fn error_unknown_system() {
    let s = Scratch::new("unknown-system");
    insta::assert_snapshot!(failure(&s.0, &args("connection --system purcel --at 0,0")));
}

#[test]
fn error_usage_is_exit_code_2() {
    let s = Scratch::new("usage");
    let text = failure(&s.0, &["connection", "--at", "0,0"]);
    assert!(text.starts_with("exit code: 2\n"), "{text}");
    insta::assert_snapshot!(text);
}

#[test]
fn error_system_file_with_a_typo() {
    let s = Scratch::new("typo");
    s.write(
        "snake.toml",
        b"version = 1\ndrag_raito = 2\n[curvature]\ntype = \"piecewise\"\n",
    );
    insta::assert_snapshot!(failure(
        &s.0,
        &args("connection --system snake.toml --at 0,0")
    ));
}

#[test]
fn error_gait_file_with_a_typo() {
    let s = Scratch::new("gait-typo");
    s.write(
        "gait.toml",
        b"version = 1\n[gait]\ntype = \"circle\"\nradius = 1.0\ncentre = [0.0, 0.0]\n",
    );
    insta::assert_snapshot!(failure(
        &s.0,
        &args("simulate --system purcell --gait gait.toml")
    ));
}

#[test]
fn error_missing_system_file() {
    let s = Scratch::new("missing");
    insta::assert_snapshot!(failure(
        &s.0,
        &args("connection --system missing.toml --at 0,0")
    ));
}

#[test]
fn error_bad_override_value() {
    let s = Scratch::new("override");
    insta::assert_snapshot!(failure(
        &s.0,
        &args("connection --system piecewise --elongation cubic:1 --at 0,0")
    ));
}

#[test]
fn error_gait_leaves_the_shape_domain() {
    let s = Scratch::new("domain");
    insta::assert_snapshot!(failure(
        &s.0,
        &args("simulate --system purcell --gait circle --radius 9")
    ));
}

/// A log cut short, and a log that is missing.
#[test]
fn error_truncated_and_missing_logs() {
    let s = Scratch::new("mcap");
    ok(
        &s.0,
        &args(
            "synth --system piecewise --gait circle --radius 1 --period 2 --periods 1 \
               --out whole.mcap",
        ),
    );
    let whole = std::fs::read(s.0.join("whole.mcap")).expect("log");
    s.write("cut.mcap", &whole[..whole.len() / 2]);
    insta::assert_snapshot!(
        "error_truncated_log",
        failure(&s.0, &args("empirical --data cut.mcap --out emp"))
    );
    insta::assert_snapshot!(
        "error_missing_log",
        failure(
            &s.0,
            &args("diagnose --system piecewise --data missing.mcap --out diag")
        )
    );
}

/// Tidy CSV: a partly missing point is an error naming the line; a log without a rig
/// cannot give shapes.
#[test]
fn error_tidy_csv_nan_and_log_without_rig() {
    let s = Scratch::new("tidy");
    let mut good = String::from("time,marker,x,y,z\n");
    for k in 0..30 {
        let t = f64::from(k) / 30.0;
        for (i, name) in ["a1:0", "a1:1", "a1:2", "a2:0", "a2:1", "a2:2"]
            .iter()
            .enumerate()
        {
            let x = -0.1 + 0.04 * i as f64 + 0.01 * t;
            good.push_str(&format!("{t:.4},{name},{x:.4},0.0,0.0\n"));
        }
    }
    let bad = good.replacen("0.0333,a1:1,-0.0597,0.0,0.0", "0.0333,a1:1,NaN,0.0,0.0", 1);
    assert_ne!(bad, good, "the NaN row was placed");
    s.write("good.csv", good.as_bytes());
    s.write("bad.csv", bad.as_bytes());
    insta::assert_snapshot!(
        "error_tidy_csv_partial_nan",
        failure(&s.0, &["convert", "bad.csv", "bad.mcap"])
    );
    ok(&s.0, &["convert", "good.csv", "norig.mcap"]);
    insta::assert_snapshot!(
        "error_log_without_rig",
        failure(&s.0, &args("empirical --data norig.mcap --out emp"))
    );
}

/// docs/cli.md is what `geoswim man` writes from this command tree.
#[test]
fn docs_cli_md_is_up_to_date() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/cli.md");
    let committed = std::fs::read_to_string(&path).unwrap_or_default();
    let fresh = geoswim_cli::commands::man::markdown(Cli::command());
    assert!(
        committed == fresh,
        "docs/cli.md is stale (or missing): run `cargo run -p geoswim-cli -- man` \
         from the repository root and commit the result"
    );
}
