//! The examples in the format pages (docs/formats/*.md, docs/from-sysplotter.md) are loaded by the real parsers, so
//! the pages cannot drift from the code.
//!
//! A fenced block preceded by `<!-- check: KIND -->` must load; by
//! `<!-- check: KIND fails "TEXT" -->` it must fail with an error containing TEXT. KIND is
//! `system`, `gait`, `coeffs`, `rig`, `rig-metadata`, `tidy-csv` or `sweep`. Every ```toml block of
//! these pages must carry a check.
//!
//! And no file cites the shared contracts by their bare names: citations point into
//! docs/physics.md and docs/interfaces.md, the repository's copies.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use clap::Parser;

/// One fenced block and the check above it.
struct Block {
    page: String,
    line: usize,
    check: Option<String>,
    lang: String,
    text: String,
}

fn blocks(page: &Path) -> Vec<Block> {
    let text = std::fs::read_to_string(page).expect("docs page");
    let name = page
        .file_name()
        .expect("name")
        .to_string_lossy()
        .into_owned();
    let mut out = Vec::new();
    let mut check = None;
    let mut lines = text.lines().enumerate();
    while let Some((i, line)) = lines.next() {
        if let Some(c) = line
            .trim()
            .strip_prefix("<!-- check:")
            .and_then(|c| c.strip_suffix("-->"))
        {
            check = Some(c.trim().to_string());
        } else if let Some(lang) = line.strip_prefix("```") {
            let mut body = String::new();
            for (_, l) in lines.by_ref() {
                if l.starts_with("```") {
                    break;
                }
                body.push_str(l);
                body.push('\n');
            }
            out.push(Block {
                page: name.clone(),
                line: i + 1,
                check: check.take(),
                lang: lang.trim().to_string(),
                text: body,
            });
        } else if !line.trim().is_empty() {
            check = None; // a check applies to the block right after it
        }
    }
    out
}

fn docs_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs")
}

#[derive(Parser)]
struct GaitOnly {
    #[command(flatten)]
    gait: geoswim_cli::gait_args::GaitArgs,
}

/// Loads `text` as `kind` with the parser the tools use; the error text on failure.
fn load(kind: &str, text: &str, scratch: &Path) -> Result<(), String> {
    let file = |name: &str| {
        let p = scratch.join(name);
        std::fs::write(&p, text).expect("scratch file");
        p
    };
    let s = |p: &Path| p.to_string_lossy().into_owned();
    match kind {
        "system" => {
            let path = file("system.toml");
            let spec =
                geoswim_core::SystemSpec::from_toml_file(&path).map_err(|e| e.to_string())?;
            let system = geoswim_core::System::new(spec).map_err(|e| e.to_string())?;
            // usable, not only parsed: A at the straight shape
            system
                .connection(&vec![0.0; system.n_shapes()])
                .map(|_| ())
                .map_err(|e| e.to_string())
        }
        "gait" => {
            let path = file("gait.toml");
            let args = GaitOnly::parse_from(["gait", "--gait", &s(&path)]);
            args.gait.gait().map(|_| ()).map_err(|e| format!("{e:#}"))
        }
        "coeffs" => {
            let path = file("coeffs.toml");
            let args = GaitOnly::parse_from(["gait", "--gait", "fourier", "--coeffs", &s(&path)]);
            args.gait.gait().map(|_| ()).map_err(|e| format!("{e:#}"))
        }
        "rig" => {
            let path = file("rig.toml");
            geoswim_datadriven::Rig::from_toml_file(&path)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }
        "rig-metadata" => {
            let map: BTreeMap<String, String> =
                serde_json::from_str(text).map_err(|e| e.to_string())?;
            geoswim_datadriven::Rig::from_metadata(&map)
                .map(|_| ())
                .map_err(|e| e.to_string())
        }
        "tidy-csv" => {
            let m =
                geoswim_datadriven::import::tidy_csv::parse_tidy_csv(text.as_bytes(), "doc.csv")
                    .map_err(|e| e.to_string())?;
            // the page's example: two frames, two markers, one not seen, millimetres
            assert_eq!((m.n_frames(), m.n_markers()), (2, 2));
            assert!((m.frame(0)[0][0] - 1.0e-3).abs() < 1e-12, "mm → m");
            assert!(m.frame(0)[1].iter().all(|v| v.is_nan()), "not seen = NaN");
            Ok(())
        }
        "trc" | "wide-csv" => {
            let path = file(if kind == "trc" { "doc.trc" } else { "doc.csv" });
            let m = geoswim_datadriven::import::read_recording(&path).map_err(|e| e.to_string())?;
            // the page's examples: two markers, the second not seen in the last frame
            assert_eq!(m.n_markers(), 2, "{kind}");
            assert!(
                m.frame(m.n_frames() - 1)[1].iter().all(|v| v.is_nan()),
                "{kind}"
            );
            Ok(())
        }
        "sweep" => {
            let config =
                geoswim_core::SweepConfig::from_toml_str(text).map_err(|e| e.to_string())?;
            // usable, not only parsed: the b values and every row's window
            for system in &config.systems {
                for &kind in &config.elongations {
                    for b in config.b_values(kind) {
                        let (lo, hi) = config
                            .window
                            .range(system, kind, b)
                            .map_err(|e| e.to_string())?;
                        assert!(lo < hi, "window [{lo}, {hi}]");
                    }
                }
            }
            Ok(())
        }
        other => panic!("unknown check kind '{other}'"),
    }
}

#[test]
fn format_page_examples_load_with_the_real_parsers() {
    let scratch = std::env::temp_dir().join(format!("geoswim-docs-{}", std::process::id()));
    std::fs::create_dir_all(&scratch).expect("scratch");
    let mut pages: Vec<PathBuf> = std::fs::read_dir(docs_dir().join("formats"))
        .expect("docs/formats")
        .map(|e| e.expect("entry").path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    pages.sort();
    pages.push(docs_dir().join("from-sysplotter.md"));
    let names: Vec<String> = pages
        .iter()
        .map(|p| p.file_name().expect("name").to_string_lossy().into_owned())
        .collect();
    for expected in [
        "system-toml.md",
        "gait-toml.md",
        "rig.md",
        "mcap-log.md",
        "sweep-toml.md",
    ] {
        assert!(
            names.iter().any(|n| n == expected),
            "docs/formats/{expected} is missing"
        );
    }
    let mut checked = BTreeMap::<String, usize>::new();
    for page in &pages {
        for b in blocks(page) {
            let Some(check) = &b.check else {
                assert!(
                    b.lang != "toml",
                    "{}:{}: a ```toml block without a <!-- check: KIND --> line",
                    b.page,
                    b.line
                );
                continue;
            };
            let (kind, expect_fail) = match check.split_once(" fails ") {
                Some((k, needle)) => (k.trim(), Some(needle.trim().trim_matches('"'))),
                None => (check.as_str(), None),
            };
            let result = load(kind, &b.text, &scratch);
            match (expect_fail, result) {
                (None, Ok(())) => {}
                (None, Err(e)) => panic!("{}:{}: the {kind} example fails: {e}", b.page, b.line),
                (Some(n), Ok(())) => {
                    panic!(
                        "{}:{}: the {kind} example should fail with '{n}'",
                        b.page, b.line
                    )
                }
                (Some(n), Err(e)) => assert!(
                    e.contains(n),
                    "{}:{}: expected '{n}' in the error: {e}",
                    b.page,
                    b.line
                ),
            }
            *checked.entry(b.page.clone()).or_default() += 1;
        }
    }
    let _ = std::fs::remove_dir_all(&scratch);
    for name in &names {
        assert!(
            checked.get(name).copied().unwrap_or(0) >= 1,
            "{name}: no checked example"
        );
    }
}

#[test]
fn the_check_parser_finds_blocks_and_their_checks() {
    let dir = std::env::temp_dir().join(format!("geoswim-docs-parse-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let page = dir.join("p.md");
    std::fs::write(
        &page,
        "<!-- check: gait -->\n```toml\na = 1\n```\n\ntext\n<!-- check: rig -->\nprose\n```toml\nb = 2\n```\n",
    )
    .expect("write");
    let b = blocks(&page);
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(b.len(), 2);
    assert_eq!(
        (b[0].check.as_deref(), b[0].text.as_str()),
        (Some("gait"), "a = 1\n")
    );
    assert_eq!(
        b[1].check, None,
        "a check only applies to the block right after it"
    );
}

/// Every text file of the repository under `dir` (relative paths), without build output,
/// version control, caches and the vendored third-party and independent fixtures.
fn repository_files(root: &Path, dir: &Path, out: &mut Vec<(String, String)>) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let rel = path
            .strip_prefix(root)
            .expect("inside the root")
            .to_string_lossy()
            .replace('\\', "/");
        let name = entry.file_name().to_string_lossy().into_owned();
        if path.is_dir() {
            let skipped = name == "target"
                || name == ".git"
                || name == "__pycache__"
                || name == "node_modules"
                || name.starts_with(".venv")
                || rel == "tests/fixtures"
                || rel == "docs/figures";
            if !skipped {
                repository_files(root, &path, out);
            }
        } else if let Ok(text) = std::fs::read_to_string(&path) {
            out.push((rel, text));
        }
    }
}

#[test]
fn citations_of_the_contracts_point_into_docs() {
    // the shared contracts' file names, spelt so that this file does not match itself
    let needles = [concat!("PHYS", "ICS.md"), concat!("INTER", "FACES.md")];
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let root = root.canonicalize().expect("repository root");
    let mut files = Vec::new();
    repository_files(&root, &root, &mut files);
    assert!(
        files
            .iter()
            .any(|(f, _)| f == "crates/geoswim-core/src/optimize/mod.rs")
            && files.iter().any(|(f, _)| f == "docs/physics.md"),
        "the walk missed the sources: {} files",
        files.len()
    );
    let mut bad = Vec::new();
    for (file, text) in &files {
        // the two copies say where they came from
        if file == "docs/physics.md" || file == "docs/interfaces.md" {
            continue;
        }
        for (i, line) in text.lines().enumerate() {
            if needles.iter().any(|n| line.contains(n)) {
                bad.push(format!("{file}:{}: {}", i + 1, line.trim()));
            }
        }
    }
    assert!(
        bad.is_empty(),
        "cite docs/physics.md or docs/interfaces.md (with the section), not the shared files:\n{}",
        bad.join("\n")
    );
}
