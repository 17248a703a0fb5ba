//! The withheld-effect benchmark of `geoswim diagnose`, CI subset or full matrix.
//!
//! Usage: `cargo run --release -p geoswim-tests --example diagnosis_benchmark -- [--full] [--only SUBSTRING] [--out FILE.md]`
//! (or `scripts/diagnosis-benchmark`). Prints the scorecard (JSON) and the table (Markdown).
//! With `GEOSWIM_BENCH_KEEP=1` each scenario's logs and `diagnosis.json` stay in the temporary
//! directory it prints.

use geoswim_tests::diagnosis_benchmark::{ci_scenarios, full_scenarios, run, scorecard};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let full = args.iter().any(|a| a == "--full");
    let out = args
        .iter()
        .position(|a| a == "--out")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let only = args
        .iter()
        .position(|a| a == "--only")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let scenarios: Vec<_> = if full {
        full_scenarios()
    } else {
        ci_scenarios()
    }
    .into_iter()
    .filter(|s| only.as_ref().is_none_or(|o| s.name.contains(o.as_str())))
    .collect();
    let work = std::env::temp_dir().join(format!(
        "geoswim-diagnosis-benchmark-{}",
        std::process::id()
    ));
    let mut outcomes = Vec::new();
    for (i, s) in scenarios.iter().enumerate() {
        let o = run(s, &work)?;
        eprintln!(
            "[{}/{}] {:40} → {:24} {} ({:.1} s) {}",
            i + 1,
            scenarios.len(),
            s.name,
            o.verdict,
            if o.correct { "ok" } else { "WRONG" },
            o.seconds,
            o.report["why"].as_str().unwrap_or("")
        );
        outcomes.push(o);
    }
    if std::env::var("GEOSWIM_BENCH_KEEP").is_err() {
        let _ = std::fs::remove_dir_all(&work);
    }
    let (card, table) = scorecard(&outcomes);
    println!("{}", serde_json::to_string_pretty(&card)?);
    println!("{table}");
    if let Some(path) = out {
        std::fs::write(
            &path,
            format!(
                "```json\n{}\n```\n\n{table}",
                serde_json::to_string_pretty(&card)?
            ),
        )?;
    }
    Ok(())
}
