//! Read a motion-capture log and fit the empirical local connection; compare it with the
//! model: `cargo run -p geoswim-examples --bin fit_log -- run.mcap piecewise`.
//!
//! With no log given, it first records one: a simulated robot (the piecewise preset with
//! quadratic elongation b = 0.05) sweeping the shape space on a lawnmower gait, written as a
//! geoswim MCAP log to the temporary directory.

use std::path::PathBuf;

use geoswim_core::{Elongation, Gait, System};
use geoswim_datadriven::empirical::{
    EmpiricalConnection, EmpiricalSettings, Samples, Support, fit_empirical,
};
use geoswim_datadriven::mcap_log::{GeoswimLogOut, LogWriteOptions, write_log};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::synth::{SynthSettings, synthesize};
use geoswim_datadriven::trial::{TrialOptions, load_trial};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let given = args.next().map(PathBuf::from);
    let model_name = args.next().unwrap_or_else(|| "piecewise".to_string());
    let model = System::preset(&model_name)?;

    let mut truth = None;
    let log = match given {
        Some(path) => path,
        None => {
            let robot = model.modified(|s| s.elongation = Elongation::Quadratic { b: 0.05 })?;
            let mut settings = SynthSettings::new(Rig::piecewise_default(2, 0.22));
            settings.period_s = 30.0;
            settings.periods = 1.0;
            settings.noise_m = 0.0;
            let gait = Gait::lawnmower([-3.0, -3.0], [3.0, 3.0], 17);
            let out = synthesize(&robot, &gait, &settings)?;
            let path =
                std::env::temp_dir().join(format!("geoswim-example-{}.mcap", std::process::id()));
            let record = GeoswimLogOut {
                markers: &out.markers,
                states: &[],
                rig: Some(&settings.rig),
                metadata: None,
            };
            write_log(&path, &record, &LogWriteOptions::default())?;
            println!(
                "recorded {} frames to {}",
                out.markers.n_frames(),
                path.display()
            );
            truth = Some(robot);
            path
        }
    };

    // The log's geoswim.rig record says which markers sit where; TrialOptions::rig overrides it.
    let trial = load_trial(&log, &TrialOptions::default())?;
    let samples = Samples::from_motions([&trial.motion])?;
    let settings = EmpiricalSettings {
        grid: 9,
        range: Some([(-2.5, 2.5), (-2.5, 2.5)]),
        ..Default::default()
    };
    let fit = fit_empirical(&samples, &settings)?;

    println!(
        "{} of {} nodes supported",
        fit.n_supported(),
        fit.nodes.len()
    );
    println!(
        "max |A_emp - A| / max |A| against the nominal {model_name}: {:.2} %",
        100.0 * relative_gap(&fit, &model)?
    );
    if let Some(robot) = &truth {
        println!(
            "max |A_emp - A| / max |A| against the robot's own model: {:.2} %",
            100.0 * relative_gap(&fit, robot)?
        );
        std::fs::remove_file(&log)?; // the recording this program made
    }
    Ok(())
}

/// max over the supported nodes of |A_emp − A_model| (any entry), over max |A_model| on the grid.
fn relative_gap(fit: &EmpiricalConnection, model: &System) -> Result<f64, geoswim_core::Error> {
    let (mut max_a, mut max_diff) = (0.0f64, 0.0f64);
    for (i, &a1) in fit.alpha1.iter().enumerate() {
        for (j, &a2) in fit.alpha2.iter().enumerate() {
            let exact = model.connection(&[a1, a2])?;
            let node = fit.node(i, j);
            for r in 0..3 {
                for c in 0..2 {
                    max_a = max_a.max(exact[(r, c)].abs());
                    if node.support == Support::Supported {
                        max_diff = max_diff.max((node.a[r][c] - exact[(r, c)]).abs());
                    }
                }
            }
        }
    }
    Ok(max_diff / max_a)
}
