//! `geoswim optimize` (INTERFACES.md §4).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use geoswim_core::{
    Gait, OptimalCoordinates, OptimalGait, OptimizeSettings, System, optimize_gait,
};
use serde_json::{Value, json};

use crate::atomic::write_atomic;
use crate::coords_args::CoordsArgs;
use crate::system_args::SystemArgs;

/// Find the gait of maximum efficiency (or displacement) along x, y or theta.
///
/// Efficiency is the net displacement in minimum-perturbation coordinates per
/// unit metric path length. The optimiser moves Fourier coefficients (order
/// --order) on the soap-bubble surrogate (the corrected BVI over the metric
/// length), with analytic gradients and trust-region steps solved by clarabel;
/// the final gait is then simulated exactly. Not converging is reported as a
/// status (converged / stalled / iteration-limit), not an error.
#[derive(Debug, Args)]
pub struct OptimizeCommand {
    #[command(flatten)]
    system: SystemArgs,
    #[command(flatten)]
    coords: CoordsArgs,
    /// efficiency or displacement (the latter at the seed's metric length).
    #[arg(long, default_value = "efficiency")]
    objective: String,
    /// x, y or theta.
    #[arg(long, default_value = "x")]
    direction: String,
    /// Fourier harmonics per shape variable.
    #[arg(long, default_value_t = 4)]
    order: usize,
    /// Largest number of trust-region iterations.
    #[arg(long, default_value_t = 200)]
    max_iterations: usize,
    /// Seed gait: a gait file (version = 1, [gait] table); default: a circle.
    #[arg(long, value_name = "FILE.toml")]
    seed: Option<String>,
    /// Print the result as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Directory for optimize.json and gait.toml (a gait file of the result).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
}

impl OptimizeCommand {
    /// Runs the command.
    pub fn run(&self) -> Result<()> {
        let system = self.system.system()?;
        let coords = self.coords.build(&system)?;
        let seed = match &self.seed {
            Some(path) => Some(
                crate::gait_args::GaitArgs {
                    gait: path.clone(),
                    radius: None,
                    center: None,
                    axes: None,
                    tilt: None,
                    coeffs: None,
                    extent: None,
                    lanes: 9,
                    diagonal_axes: None,
                    loops: 8,
                }
                .gait()?,
            ),
            None => None,
        };
        let settings = OptimizeSettings {
            order: self.order,
            max_iterations: self.max_iterations,
            ..Default::default()
        };
        let bar = crate::progress::bar(
            1,
            &format!("optimising {} gait of {}", self.direction, system.name()),
        );
        let result = optimize_gait(
            &coords,
            &self.objective,
            &self.direction,
            seed.as_ref(),
            &settings,
        )
        .with_context(|| format!("optimising a gait of '{}'", system.name()))?;
        bar.finish_and_clear();
        let e = result.efficiency;
        let value = optimize_json(&system, &coords, &result);
        if self.json {
            crate::print_json(&value)?;
        } else {
            eprintln!(
                "{}: {} ({} iterations), efficiency {} = {:.6}",
                system.name(),
                result.status.name(),
                result.iterations,
                result.direction.name(),
                e[result.direction.index()]
            );
        }
        if let Some(dir) = &self.out {
            write_optimize(dir, &value, &result.gait)?;
            eprintln!("wrote {}", dir.display());
        }
        Ok(())
    }
}

/// The JSON of INTERFACES.md §4 for an optimised gait.
pub fn optimize_json(system: &System, coords: &OptimalCoordinates, result: &OptimalGait) -> Value {
    let d = result.displacement_optimal;
    let e = result.efficiency;
    json!({
        "system": system.name(),
        "objective": result.objective.name(),
        "direction": result.direction.name(),
        "convention": "xi = -A alpha_dot",
        "gait": result.gait,
        "displacement_optimal": [d.x, d.y, d.z],
        "cost": result.cost,
        "efficiency": {"x": e.x, "y": e.y, "theta": e.z},
        "convergence": {
            "status": result.status.name(),
            "iterations": result.iterations,
            "evaluations": result.evaluations,
            "gradient_norm": result.gradient_norm,
            "objective_history": result.history,
        },
        "surrogate": {
            "cbvi": [result.surrogate.displacement.x, result.surrogate.displacement.y, result.surrogate.displacement.z],
            "cost": result.surrogate.cost,
            "objective": result.surrogate.objective,
        },
        "coords": {"nodes": coords.nodes(), "domain": coords.domain()},
    })
}

/// Writes `optimize.json` (`value`) and `gait.toml` (a gait file of `gait`) into `dir`.
pub fn write_optimize(dir: &Path, value: &Value, gait: &Gait) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output directory {}", dir.display()))?;
    write_atomic(
        &dir.join("optimize.json"),
        serde_json::to_string_pretty(value)?.as_bytes(),
    )?;
    write_atomic(&dir.join("gait.toml"), gait_toml(gait)?.as_bytes())?;
    Ok(())
}

/// A gait file (`version = 1`, `[gait]` table) holding `gait`.
pub fn gait_toml(gait: &Gait) -> Result<String> {
    #[derive(serde::Serialize)]
    struct GaitFile<'a> {
        version: u32,
        gait: &'a Gait,
    }
    toml::to_string(&GaitFile { version: 1, gait }).context("cannot write the gait as TOML")
}
