//! How the `geoswim` binary reports a failure: one short chain and, where one is known, a hint;
//! and its exit codes.
//!
//! ```text
//! error: loading run.mcap: byte 53: truncated: the record (opcode 0x06) declares 13499 bytes, the file has 2938 left
//! hint: the file ends inside a record: an interrupted recording or an incomplete copy
//! ```
//!
//! The first line is every message of the error's cause chain joined by `": "`, with causes
//! that repeat what is already said dropped (a library error that prints its source is
//! followed by that same source in the chain). Lines after the first line of any message
//! (a TOML parser's excerpt of the file, `File path: …`) follow, indented by two spaces.

use std::fmt::Write as _;

/// Exit code of a successful run.
pub const EXIT_SUCCESS: u8 = 0;
/// Exit code of a failure: bad input (a file, a field, a value), data that cannot give a
/// result, or a computation that cannot be done.
pub const EXIT_FAILURE: u8 = 1;
/// Exit code of a usage error reported by the argument parser (unknown flag, missing
/// required argument, a value of the wrong type).
pub const EXIT_USAGE: u8 = 2;

/// The exit-code table shown by `geoswim --help` and in `docs/cli.md`.
pub const EXIT_CODES_HELP: &str = "\
Exit codes:
  0  success
  1  failure: bad input (file, field, value), unusable data or a computation that cannot be done
  2  usage error: unknown flag, missing or malformed argument (from the argument parser)

Errors go to stderr as one line 'error: <what>: <cause>...' naming the file, field,
shape or time stamp, followed by a 'hint:' line when a fix is known.";

/// The text printed on stderr for a failed command (without a trailing newline).
pub fn render(err: &anyhow::Error) -> String {
    let mut said = String::new();
    let mut heads: Vec<String> = Vec::new();
    let mut rest: Vec<String> = Vec::new();
    for cause in err.chain() {
        let text = cause.to_string();
        let text = text.trim();
        if text.is_empty() || said.contains(text) {
            continue;
        }
        let mut lines = text.lines();
        let mut head = lines.next().unwrap_or_default().trim().to_string();
        // "PATH: message" after a context that already names PATH: keep only the message.
        if let Some((prefix, tail)) = head.split_once(": ")
            && !prefix.is_empty()
            && !prefix.contains(' ')
            && said.contains(prefix)
        {
            head = tail.to_string();
        }
        said.push_str(text);
        said.push('\n');
        heads.push(head);
        rest.extend(
            lines
                .filter(|l| !l.trim().is_empty())
                .map(|l| format!("  {}", l.trim_end())),
        );
    }
    let mut out = format!("error: {}", heads.join(": "));
    for line in rest {
        let _ = write!(out, "\n{line}");
    }
    if let Some(h) = hint(err) {
        let _ = write!(out, "\nhint: {h}");
    }
    out
}

/// A hint for errors whose usual fix is known.
pub fn hint(err: &anyhow::Error) -> Option<String> {
    use geoswim_core::Error as Core;
    use geoswim_datadriven::Error as Data;
    for cause in err.chain() {
        let core = cause
            .downcast_ref::<Core>()
            .or_else(|| match cause.downcast_ref::<Data>() {
                Some(Data::Core(c)) => Some(c),
                _ => None,
            });
        // a failure along a gait wraps the error at that instant
        let mut core = core;
        while let Some(Core::AlongGait { source, .. }) = core {
            core = Some(source.as_ref());
        }
        match core {
            Some(Core::UnknownPreset { name, .. }) => {
                return Some(match closest(name, &geoswim_core::PRESETS) {
                    Some(p) => format!(
                        "did you mean '--system {p}'? (a system file needs the .toml ending)"
                    ),
                    None => format!(
                        "--system takes a preset ({}) or a system file FILE.toml \
                         (docs/formats/system-toml.md)",
                        geoswim_core::PRESETS.join(", ")
                    ),
                });
            }
            Some(Core::OutsideDomain { .. }) => {
                return Some(
                    "keep the gait inside the shape window of the optimal coordinates, or widen \
                     the window with --coords-range LO,HI"
                        .into(),
                );
            }
            _ => {}
        }
        if let Some(io) = cause.downcast_ref::<std::io::Error>()
            && io.kind() == std::io::ErrorKind::NotFound
        {
            return Some(
                "no such file: check the path (a relative path starts in the current directory)"
                    .into(),
            );
        }
        if let Some(Data::Rig { message, .. }) = cause.downcast_ref::<Data>()
            && message.contains("no geoswim.rig")
        {
            return Some(
                "describe the markers in a rig file (docs/formats/rig.md) and pass --rig \
                 rig.toml, or store it in the log once: geoswim convert IN OUT.mcap --rig rig.toml"
                    .into(),
            );
        }
    }
    let text = format!("{err:#}");
    if text.contains("unknown field `") {
        let page = if text.contains("gait file") {
            Some("gait-toml.md")
        } else if text.contains("system file") {
            Some("system-toml.md")
        } else if text.contains("rig description") {
            Some("rig.md")
        } else {
            None
        };
        return Some(match page {
            Some(p) => format!("a misspelt key? every key is listed in docs/formats/{p}"),
            None => "a misspelt key? the message lists the keys it expects".into(),
        });
    }
    if text.contains("truncated") && text.contains(".mcap") {
        return Some(
            "the file ends inside a record: an interrupted recording or an incomplete copy".into(),
        );
    }
    if text.contains("(--lenient") {
        return Some(
            "the recording departs from its format in a known, harmless way: add --lenient \
             (on convert, empirical or diagnose) to read it anyway, with a warning \
             (docs/formats/recordings.md)"
                .into(),
        );
    }
    if text.contains("partly missing") {
        return Some(
            "a marker that was not seen has all of x, y, z empty or NaN (or valid = 0) \
             (docs/formats/mcap-log.md, tidy CSV)"
                .into(),
        );
    }
    None
}

/// The candidate closest to `name` in edit distance, if it is at most 3 edits away.
pub fn closest<'a>(name: &str, candidates: &[&'a str]) -> Option<&'a str> {
    candidates
        .iter()
        .map(|c| (levenshtein(&name.to_lowercase(), c), *c))
        .filter(|(d, _)| *d <= 3)
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// Levenshtein edit distance (insertions, deletions, substitutions), by characters.
fn levenshtein(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut diag = row[0];
        row[0] = i + 1;
        for (j, cb) in b.iter().enumerate() {
            let up = row[j + 1];
            row[j + 1] = (diag + usize::from(ca != *cb)).min(up + 1).min(row[j] + 1);
            diag = up;
        }
    }
    row[b.len()]
}

#[cfg(test)]
mod tests {
    use super::*;
    use anyhow::Context;

    #[test]
    fn edit_distance() {
        assert_eq!(levenshtein("purcel", "purcell"), 1);
        assert_eq!(levenshtein("kitten", "sitting"), 3);
        assert_eq!(levenshtein("", "abc"), 3);
        assert_eq!(
            closest("serpentoid", &["purcell", "serpenoid"]),
            Some("serpenoid")
        );
        assert_eq!(closest("eel", &["purcell", "serpenoid"]), None);
    }

    #[test]
    fn repeated_causes_are_dropped_and_continuations_indented() {
        let io = std::io::Error::new(std::io::ErrorKind::NotFound, "No such file");
        let err = anyhow::Error::new(geoswim_datadriven::Error::io("a.mcap", io))
            .context("loading a.mcap");
        // datadriven's Io error prints "a.mcap: No such file" and then has the io error as
        // its source: one line, the path said once, and the not-found hint.
        assert_eq!(
            render(&err),
            "error: loading a.mcap: No such file\nhint: no such file: check the path \
             (a relative path starts in the current directory)"
        );
        let err = anyhow::anyhow!("bad gait file\nFile path: g.toml").context("simulate");
        assert_eq!(
            render(&err),
            "error: simulate: bad gait file\n  File path: g.toml"
        );
    }

    #[test]
    fn unknown_preset_suggests_the_closest() {
        let err: anyhow::Result<()> = Err(geoswim_core::Error::UnknownPreset {
            name: "purcel".into(),
            known: "purcell, serpenoid, piecewise".into(),
        })
        .context("--system");
        let text = render(&err.expect_err("an error"));
        assert!(
            text.contains("hint: did you mean '--system purcell'?"),
            "{text}"
        );
        let far: anyhow::Error = geoswim_core::Error::UnknownPreset {
            name: "eel".into(),
            known: String::new(),
        }
        .into();
        assert!(render(&far).contains("hint: --system takes a preset (purcell"));
    }
}
