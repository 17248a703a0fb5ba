//! Exploratory run of the diagnosis on a few synthetic scenarios (prints verdicts and timings).
#![allow(missing_docs)]

use std::path::Path;
use std::time::Instant;

use geoswim_core::{Elongation, Gait, System, SystemSpec};
use geoswim_datadriven::diagnose::{DiagnoseSettings, diagnose};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::synth::{Decoy, SynthSettings, synthesize};
use geoswim_datadriven::trial::{TrialOptions, trial_from_markers};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let nominal = SystemSpec::preset("piecewise")?;
    let gaits = [
        (
            "lawnmower",
            Gait::lawnmower([-4.0, -4.0], [4.0, 4.0], 17),
            30.0,
            1.0,
        ),
        ("circle", Gait::circle([0.0, 0.0], 2.5), 1.0, 10.0),
        (
            "ellipse",
            Gait::Ellipse {
                center: [0.5, 0.0],
                axes: [3.0, 1.5],
                tilt: 0.7,
            },
            1.2,
            8.0,
        ),
    ];
    let noise: f64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(3e-4);
    let scenarios: Vec<(&str, Box<dyn Fn(&mut SystemSpec, &mut SynthSettings)>)> = vec![
        ("null", Box::new(|_, _| {})),
        (
            "elongation b=0.05",
            Box::new(|s, _| s.elongation = Elongation::Quadratic { b: 0.05 }),
        ),
        (
            "elongation abs b=0.15",
            Box::new(|s, _| s.elongation = Elongation::Absolute { b: 0.15 }),
        ),
        ("drag r=1.6", Box::new(|s, _| s.drag_ratio = 1.6)),
        ("head c=0.5", Box::new(|s, _| s.head_drag = 0.5)),
        (
            "offset",
            Box::new(|_, t| t.marker_offset = [0.03, -0.02, 0.05]),
        ),
        (
            "decoy drift",
            Box::new(|_, t| {
                t.decoy = Decoy::BodyDrift {
                    velocity: [0.0, 0.05],
                }
            }),
        ),
        (
            "decoy speed",
            Box::new(|_, t| {
                t.decoy = Decoy::SpeedGain {
                    k: 0.3,
                    reference: 15.0,
                }
            }),
        ),
    ];
    for (name, edit) in &scenarios {
        let t0 = Instant::now();
        let mut trials = Vec::new();
        for (i, (gname, gait, period, periods)) in gaits.iter().enumerate() {
            let mut spec = nominal.clone();
            let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
            settings.period_s = *period;
            settings.periods = *periods;
            settings.noise_m = noise;
            settings.dropout_rate = 0.002;
            settings.seed = 100 + i as u64;
            edit(&mut spec, &mut settings);
            let system = System::new(spec)?;
            let out = synthesize(&system, gait, &settings)?;
            trials.push(trial_from_markers(
                Path::new(gname),
                &out.markers,
                &settings.rig,
                &TrialOptions::default(),
            )?);
        }
        let t1 = Instant::now();
        let d = diagnose(&nominal, &trials, &DiagnoseSettings::default())?;
        let r = &d.report;
        println!(
            "{name:24} → {:12} {} conf {:.2} G {:.2} shrink {:.3} expl {:.2} | synth {:.1}s diag {:.1}s",
            r["effect"].as_str().unwrap_or("?"),
            r["parameters"],
            r["confidence"].as_f64().unwrap_or(f64::NAN),
            r["gap"]["before"]["gap_ratio"].as_f64().unwrap_or(f64::NAN),
            r["gap"]["shrink"].as_f64().unwrap_or(f64::NAN),
            r["gap"]["explained_fraction_of_excess"]
                .as_f64()
                .unwrap_or(f64::NAN),
            (t1 - t0).as_secs_f64(),
            t1.elapsed().as_secs_f64()
        );
        for e in r["ranking"].as_array().into_iter().flatten() {
            println!(
                "      {:24} dBIC {:10.1} cv {:.5} {}",
                e["label"].as_str().unwrap_or(""),
                e["delta_bic"].as_f64().unwrap_or(f64::NAN),
                e["cv_rmse_combined"].as_f64().unwrap_or(f64::NAN),
                e["parameters"]
            );
        }
    }
    Ok(())
}
