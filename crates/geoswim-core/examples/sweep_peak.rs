//! The piecewise swimmer's missing efficiency peak near b ≈ 0.03 (thesis
//! §3.4; `docs/extensibility-study.md`): re-runs one sweep chain with one
//! setting changed and prints, per b, the exact efficiency of the optimum,
//! its surrogate (spline-field) efficiency, how close the gait comes to the
//! edge of the shape window, and the efficiency normalised by the RMS length.
//!
//! `cargo run --release -p geoswim-core --example sweep_peak -- [KIND] [SETTING]`
//! with KIND `quadratic` (default) or `absolute` and SETTING one of
//! `default`, `order=K`, `nodes=N`, `window=W` (shape window ±W instead of
//! ±5), `thesis` (the thesis's sysplotter files: window ±⌈30b + 12⌉ for
//! quadratic, ±⌈(6/0.318)b + 12⌉ for absolute, 11 finite-element nodes), or
//! `frozen` (the optimum at b ≈ 0.03 evaluated, unchanged, at every larger b).
//! The whole sweep on the thesis's windows is `geoswim sweep --window thesis`.
use geoswim_core::{
    Elongation, Gait, OptimalCoordinates, OptimizeSettings, SimulationSettings, SweepWindow,
    System, SystemSpec, optimize_gait, rms_length, simulate_with,
};

/// Largest |αᵢ| along a gait (400 samples).
fn reach(gait: &Gait) -> f64 {
    (0..400)
        .map(|k| gait.sample(k as f64 / 400.0).0)
        .map(|a| a[0].abs().max(a[1].abs()))
        .fold(0.0, f64::max)
}

fn main() -> Result<(), geoswim_core::Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let kind = args.first().map_or("quadratic", String::as_str).to_string();
    let setting = args.get(1).map_or("default", String::as_str).to_string();
    let (key, value) = setting.split_once('=').unwrap_or((setting.as_str(), ""));
    let number = |v: &str| {
        v.parse::<f64>()
            .map_err(|_| geoswim_core::Error::invalid("setting", format!("not a number: {v}")))
    };
    let mut settings = OptimizeSettings::default();
    let (mut nodes, mut window) = (31, 5.0);
    match key {
        "default" | "frozen" => {}
        "thesis" => nodes = 11,
        "order" => settings.order = number(value)? as usize,
        "nodes" => nodes = number(value)? as usize,
        "window" => window = number(value)?,
        _ => {
            return Err(geoswim_core::Error::invalid(
                "setting",
                format!("unknown setting {setting}"),
            ));
        }
    }
    // the sweep's defaults (0.318 is the thesis's rounded 1/π)
    let defaults = geoswim_core::BMax::default();
    let b_max = if kind == "absolute" {
        defaults.absolute
    } else {
        defaults.quadratic
    };
    let elongation = |b: f64| {
        if kind == "absolute" {
            Elongation::Absolute { b }
        } else {
            Elongation::Quadratic { b }
        }
    };
    let exact = SimulationSettings {
        tolerance: 1e-8,
        ..SimulationSettings::default()
    };
    println!("# piecewise, {kind}, {setting}");
    println!("b\tefficiency\tsurrogate\tmax|alpha|\tL_rms\tefficiency/L_rms\tstatus");
    let mut seed: Option<Gait> = None;
    let mut frozen: Option<Gait> = None;
    for k in 0..20 {
        let b = b_max * k as f64 / 19.0;
        let mut spec = SystemSpec::preset("piecewise")?;
        spec.elongation = elongation(b);
        let system = System::new(spec)?;
        let range = if key == "thesis" {
            SweepWindow::Thesis.range("piecewise", kind.parse()?, b)?
        } else {
            (-window, window)
        };
        let coords = OptimalCoordinates::new(&system, nodes, &[range; 2])?;
        if let Some(g) = &frozen {
            let sim = simulate_with(&coords, g, &exact)?;
            let l = rms_length(&system, g)?;
            let e = (sim.displacement[0] / sim.cost).abs();
            println!(
                "{b:.4}\t{e:.5}\t-\t{:.3}\t{l:.3}\t{:.5}\tfrozen",
                reach(g),
                e / l
            );
            continue;
        }
        let r = optimize_gait(&coords, "efficiency", "x", seed.as_ref(), &settings)?;
        let l = rms_length(&system, &r.gait)?;
        let e = r.efficiency[0].abs();
        println!(
            "{b:.4}\t{e:.5}\t{:.5}\t{:.3}\t{l:.3}\t{:.5}\t{}",
            r.surrogate.objective.abs(),
            reach(&r.gait),
            e / l,
            r.status
        );
        if key == "frozen" && b >= 0.03 {
            frozen = Some(r.gait.clone());
        }
        seed = Some(r.gait);
    }
    Ok(())
}
