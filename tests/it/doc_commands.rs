//! The `geoswim …` command lines in the README and the docs parse with the real command
//! tree: a renamed or removed flag fails here, not in a reader's terminal.

use std::path::Path;

use clap::Parser;
use geoswim_cli::cli::Cli;

/// Pages whose shell blocks are checked.
const PAGES: &[&str] = &[
    "README.md",
    "docs/tutorial.md",
    "docs/from-sysplotter.md",
    "docs/max-displacement.md",
    "docs/stretch.md",
];

/// The `geoswim` invocations in the ```sh blocks of `text`: continuation lines joined,
/// comments dropped, `cargo run … -- ARGS` taken as `geoswim ARGS`.
fn invocations(text: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    let mut in_sh = false;
    let mut pending = String::new();
    for line in text.lines() {
        let trimmed = line.trim();
        if trimmed.starts_with("```") {
            in_sh = !in_sh && (trimmed == "```sh" || trimmed == "```bash");
            pending.clear();
            continue;
        }
        if !in_sh {
            continue;
        }
        let code = match trimmed.find(" #") {
            Some(i) => &trimmed[..i],
            None if trimmed.starts_with('#') => "",
            None => trimmed,
        };
        if let Some(head) = code.strip_suffix('\\') {
            pending.push_str(head);
            pending.push(' ');
            continue;
        }
        pending.push_str(code);
        let command = std::mem::take(&mut pending);
        let words = shell_words(&command);
        let args = if words.first().map(String::as_str) == Some("geoswim") {
            words[1..].to_vec()
        } else if words.first().map(String::as_str) == Some("cargo")
            && words.iter().any(|w| w == "geoswim-cli")
        {
            match words.iter().position(|w| w == "--") {
                Some(i) => words[i + 1..].to_vec(),
                None => continue,
            }
        } else {
            continue;
        };
        if words
            .iter()
            .any(|w| w == "|" || w == ">" || w.starts_with('>'))
        {
            // the geoswim part of a pipeline or redirection
            let cut = args
                .iter()
                .position(|w| w == "|" || w.starts_with('>'))
                .unwrap_or(args.len());
            out.push(args[..cut].to_vec());
        } else {
            out.push(args);
        }
    }
    out
}

/// Words of a shell command line: split at whitespace outside double quotes, the quotes removed.
fn shell_words(command: &str) -> Vec<String> {
    let mut words = Vec::new();
    let mut word = String::new();
    let (mut quoted, mut any) = (false, false);
    for c in command.chars() {
        match c {
            '"' => {
                quoted = !quoted;
                any = true;
            }
            c if c.is_whitespace() && !quoted => {
                if any {
                    words.push(std::mem::take(&mut word));
                    any = false;
                }
            }
            c => {
                word.push(c);
                any = true;
            }
        }
    }
    if any {
        words.push(word);
    }
    words
}

#[test]
fn documented_command_lines_parse() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let mut checked = 0;
    let mut failures = Vec::new();
    for page in PAGES {
        let text = std::fs::read_to_string(root.join(page))
            .unwrap_or_else(|e| panic!("cannot read {page}: {e}"));
        for args in invocations(&text) {
            let argv = std::iter::once("geoswim".to_string()).chain(args.iter().cloned());
            if let Err(e) = Cli::try_parse_from(argv) {
                let first = e.to_string().lines().next().unwrap_or_default().to_string();
                failures.push(format!("{page}: geoswim {}: {first}", args.join(" ")));
            }
            checked += 1;
        }
    }
    assert!(
        failures.is_empty(),
        "documented commands that no longer parse:\n{}",
        failures.join("\n")
    );
    assert!(
        checked >= 25,
        "only {checked} command lines found: is the extraction broken?"
    );
}

#[test]
fn the_extraction_sees_continuations_comments_and_cargo_run() {
    let page = "```sh\ngeoswim synth --system piecewise \\\n    --out a.mcap   # comment\n\
                cargo run --release -p geoswim-cli -- demo --out d\nls out\n```\n\
                geoswim outside --a-block\n";
    assert_eq!(
        invocations(page),
        vec![
            vec!["synth", "--system", "piecewise", "--out", "a.mcap"],
            vec!["demo", "--out", "d"],
        ]
    );
    assert_eq!(
        shell_words("geoswim optimize --compare \"a b=c.toml\" --out d"),
        vec![
            "geoswim",
            "optimize",
            "--compare",
            "a b=c.toml",
            "--out",
            "d"
        ]
    );
    // and a wrong flag is caught by the parser
    assert!(Cli::try_parse_from(["geoswim", "synth", "--no-such-flag"]).is_err());
}
