//! Runs the example programs as a user would and checks what they print.

use std::process::Command;

fn run(bin: &str, args: &[&str]) -> String {
    let out = Command::new(bin)
        .args(args)
        .output()
        .expect("the example runs");
    assert!(
        out.status.success(),
        "{bin} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8(out.stdout).expect("UTF-8 output")
}

/// The value after `label` on the line that contains it, e.g. "...: 1.23 %".
fn number_after(text: &str, label: &str) -> f64 {
    let line = text
        .lines()
        .find(|l| l.contains(label))
        .unwrap_or_else(|| panic!("no line with '{label}' in:\n{text}"));
    let rest = &line[line.find(label).expect("label") + label.len()..];
    rest.split_whitespace()
        .next()
        .and_then(|t| t.trim_end_matches(',').parse().ok())
        .unwrap_or_else(|| panic!("no number after '{label}' in '{line}'"))
}

#[test]
fn connection_csv_matches_the_library_at_every_row() {
    let text = run(env!("CARGO_BIN_EXE_connection_csv"), &["purcell", "5"]);
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("alpha1,alpha2,Ax1,Ax2,Ay1,Ay2,Ath1,Ath2,DAx,DAy,DAth")
    );
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().expect("number")).collect())
        .collect();
    assert_eq!(rows.len(), 25);
    let purcell = geoswim_core::System::preset("purcell").expect("preset");
    for row in &rows {
        let a = purcell.connection(&row[..2]).expect("A");
        for r in 0..3 {
            for c in 0..2 {
                assert!((row[2 + 2 * r + c] - a[(r, c)]).abs() < 1e-11, "{row:?}");
            }
        }
    }
    // the straight shape is a point of the symmetric 5-point grid: DA_x there is the
    // reference program's Purcell value −0.0205761 (crates/geoswim-core/tests/it/reference_values.rs)
    let origin = rows
        .iter()
        .find(|r| r[0].abs() < 1e-12 && r[1].abs() < 1e-12)
        .expect("origin row");
    assert!((origin[8] + 0.0205761).abs() < 1e-6, "{origin:?}");
}

#[test]
fn fit_log_recovers_the_robot_better_than_the_nominal_model() {
    let text = run(env!("CARGO_BIN_EXE_fit_log"), &[]);
    let own = number_after(&text, "against the robot's own model:");
    let nominal = number_after(&text, "against the nominal piecewise:");
    // noise-free recording: the fit is within a few per cent of the model that made the data
    assert!(own < 3.0, "{text}");
    assert!(nominal > own, "{text}");
}

#[test]
fn optimize_gait_converges_and_its_simulation_agrees() {
    let text = run(env!("CARGO_BIN_EXE_optimize_gait"), &["purcell"]);
    assert!(text.contains("purcell: converged"), "{text}");
    // the optimiser's efficiency against an independent simulation of the same gait
    assert!(number_after(&text, "efficiency agrees to") < 1e-6, "{text}");
    // the optimum is a real gait: it moves along x and costs something
    assert!(number_after(&text, "cost =") > 0.0, "{text}");
    assert!(number_after(&text, "efficiency x =").abs() > 0.05, "{text}");
}
