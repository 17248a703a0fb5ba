//! `geoswim optimize` (docs/interfaces.md §4).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_core::{
    BodyOptimizationReport, CostBudget, Direction, Gait, Objective, OptimalCoordinates,
    OptimalGait, OptimizationReport, OptimizeSettings, System, optimize_gait,
};
use rayon::prelude::*;
use serde_json::{Value, json};

use crate::atomic::write_atomic;
use crate::commands::{create_out_dir, write_json};
use crate::coords_args::CoordsArgs;
use crate::plot;
use crate::system_args::SystemArgs;

/// Find the gait of maximum efficiency (or displacement) along x, y or theta.
///
/// Efficiency is the net displacement in minimum-perturbation coordinates per
/// unit metric path length. The optimiser moves Fourier coefficients (order
/// --order) on the soap-bubble surrogate (the corrected BVI over the metric
/// length), with analytic gradients and trust-region steps solved by clarabel;
/// the final gait is then simulated exactly. Not converging is reported as a
/// status (converged / stalled / iteration-limit), not an error.
///
/// `--objective displacement` maximises the corrected BVI at a metric-length
/// budget (the seed's, or --cost-budget); with --unconstrained it has no cost
/// constraint and finds the maximum-displacement gait over simple closed
/// curves, which follows the zero contour of the CCF (thesis fig. 2.4).
#[derive(Debug, Args)]
pub struct OptimizeCommand {
    #[command(flatten)]
    system: SystemArgs,
    #[command(flatten)]
    coords: CoordsArgs,
    /// efficiency or displacement (the latter at the seed's metric length,
    /// unless --cost-budget or --unconstrained).
    #[arg(long, default_value = "efficiency")]
    objective: String,
    /// displacement only: the metric length the gait may use (default: the seed's).
    #[arg(long, value_name = "L", conflicts_with = "unconstrained")]
    cost_budget: Option<f64>,
    /// displacement only: no cost constraint; maximise the displacement over
    /// simple closed curves (the gait on the CCF's zero contour).
    #[arg(long)]
    unconstrained: bool,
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
    /// Directory for optimize.json, gait.toml (a gait file of the result) and
    /// ccf.png / ccf.svg (the gait over DA_opt of the direction, with its zero
    /// contour, and every --compare gait).
    #[arg(long, value_name = "DIR")]
    out: Option<PathBuf>,
    /// A gait file drawn next to the result in ccf.png / ccf.svg (repeatable),
    /// e.g. the gait.toml of another run; LABEL=FILE.toml names it in the
    /// legend (default: the path).
    #[arg(long, value_name = "[LABEL=]FILE.toml", requires = "out")]
    compare: Vec<String>,
    /// With --system empirical.npz (a data-defined system, written by `geoswim empirical`):
    /// the system (NAME|FILE.toml) whose power metric prices the gaits; default the identity
    /// (cost = shape-space path length). The coordinates' domain defaults to the largest
    /// rectangle of the data's support.
    #[arg(long, value_name = "NAME|FILE.toml")]
    metric: Option<String>,
}

/// `--objective` and `--direction`, parsed once by the core's enums (an unknown name is an
/// error naming the flag's field and the known names, exit code 1).
#[derive(Debug, Clone, Copy)]
struct Target {
    objective: Objective,
    direction: Direction,
}

impl OptimizeCommand {
    fn target(&self) -> Result<Target> {
        Ok(Target {
            objective: self.objective.parse()?,
            direction: self.direction.parse()?,
        })
    }

    /// Runs the command.
    pub fn run(&self) -> Result<()> {
        let target = self.target()?;
        if !crate::empirical_system::is_empirical(&self.system.system) && self.metric.is_none() {
            let system = self.system.system()?;
            if system.n_shapes() != 2 {
                return self.run_body_frame(&system, target);
            }
        }
        let (model, coords) = self.model_and_coords()?;
        let seed = self.seed_gait()?;
        let cost_budget = self.cost_budget_of(target.objective)?;
        let compare = self
            .compare
            .iter()
            .map(|arg| {
                let (label, path) = match arg.split_once('=') {
                    Some((label, path)) if !label.is_empty() => (label, path),
                    _ => (arg.as_str(), arg.as_str()),
                };
                Ok((
                    label.to_string(),
                    crate::gait_args::GaitArgs::named(path)
                        .with_context(|| format!("reading --compare {arg}"))?,
                ))
            })
            .collect::<Result<Vec<_>>>()?;
        let settings = OptimizeSettings {
            order: self.order,
            max_iterations: self.max_iterations,
            cost_budget,
            ..Default::default()
        };
        self.run_optimal(model, coords, seed, settings, compare, target)
    }

    fn seed_gait(&self) -> Result<Option<Gait>> {
        Ok(match &self.seed {
            Some(path) => Some(crate::gait_args::GaitArgs::named(path)?),
            None => None,
        })
    }

    fn cost_budget_of(&self, objective: Objective) -> Result<CostBudget> {
        if objective != Objective::Displacement
            && (self.unconstrained || self.cost_budget.is_some())
        {
            bail!(
                "--unconstrained and --cost-budget apply to --objective displacement only, \
                 not to '{}'",
                self.objective
            );
        }
        Ok(match (self.cost_budget, self.unconstrained) {
            (Some(l), _) => CostBudget::Length(l),
            (None, true) => CostBudget::Unconstrained,
            (None, false) => CostBudget::Seed,
        })
    }

    /// A system with m ≠ 2 shape variables: the base-frame optimiser
    /// ([`geoswim_core::optimize_body`]) over the box `--coords-range` (default the system's
    /// window); JSON [`BodyOptimizationReport`]; `--out` writes optimize.json, gait.toml and the
    /// gait's projections on the coordinate planes.
    fn run_body_frame(&self, system: &System, target: Target) -> Result<()> {
        if !self.compare.is_empty() {
            bail!(
                "--compare draws gaits over the optimal-coordinate CCF, which needs 2 shape \
                 variables; '{}' has {}",
                system.name(),
                system.n_shapes()
            );
        }
        let seed = self.seed_gait()?;
        let cost_budget = self.cost_budget_of(target.objective)?;
        let settings = OptimizeSettings {
            order: self.order,
            max_iterations: self.max_iterations,
            cost_budget,
            ..Default::default()
        };
        let ranges = self.coords.ranges(system)?;
        let name = system.name();
        let bar = crate::progress::bar(
            1,
            &format!(
                "optimising {} gait of {name} (base frame)",
                target.direction
            ),
        );
        let result = geoswim_core::optimize_gait_body(
            system,
            &ranges,
            target.objective,
            target.direction,
            &settings,
            seed.as_ref(),
        )
        .with_context(|| format!("optimising a gait of '{name}'"))?;
        bar.finish_and_clear();
        let value = serde_json::to_value(BodyOptimizationReport::new(
            name.clone(),
            system.n_shapes(),
            &ranges,
            &result,
        ))?;
        if self.json {
            crate::print_json(&value)?;
        } else {
            let c = result.direction.index();
            eprintln!(
                "{name} ({} shape variables, base frame): {} ({} iterations), efficiency {} = {:.6}, displacement {} = {:.6}, cost = {:.6}",
                system.n_shapes(),
                result.status.name(),
                result.iterations,
                result.direction.name(),
                result.efficiency[c],
                result.direction.name(),
                result.displacement[c],
                result.cost
            );
        }
        if let Some(dir) = &self.out {
            write_optimize(dir, &value, &result.gait)?;
            crate::commands::simulate::write_gait_projections(system, &result.gait, dir)?;
            eprintln!("wrote {}", dir.display());
        }
        Ok(())
    }

    fn run_optimal(
        &self,
        model: Model,
        coords: OptimalCoordinates,
        seed: Option<Gait>,
        settings: OptimizeSettings,
        compare: Vec<(String, Gait)>,
        target: Target,
    ) -> Result<()> {
        let name = model.name();
        let bar = crate::progress::bar(
            1,
            &format!("optimising {} gait of {name}", target.direction),
        );
        let result = optimize_gait(
            &coords,
            target.objective,
            target.direction,
            seed.as_ref(),
            &settings,
        )
        .with_context(|| format!("optimising a gait of '{name}'"))?;
        bar.finish_and_clear();
        let e = result.efficiency;
        let mut report = OptimizationReport::new(name.clone(), &coords, &result);
        if let Model::Empirical(field) = &model {
            report = report.with_support(field.describe_support());
        }
        let value = serde_json::to_value(&report)?;
        if self.json {
            crate::print_json(&value)?;
        } else {
            let c = result.direction.index();
            eprintln!(
                "{}: {} ({} iterations), efficiency {} = {:.6}, displacement {} = {:.6}, cost = {:.6}",
                name,
                result.status.name(),
                result.iterations,
                result.direction.name(),
                e[c],
                result.direction.name(),
                result.displacement_optimal[c],
                result.cost
            );
        }
        if let Some(dir) = &self.out {
            write_optimize(dir, &value, &result.gait)?;
            let labels = match &model {
                Model::Physical(s) => plot::shape_axis_labels(s),
                Model::Empirical(_) => ["α₁", "α₂"],
            };
            plot_ccf_named(dir, &name, labels, &coords, &result, &compare)?;
            eprintln!("wrote {}", dir.display());
        }
        Ok(())
    }
}

use crate::empirical_system::Model;

impl OptimizeCommand {
    fn model_and_coords(&self) -> Result<(Model, OptimalCoordinates)> {
        crate::empirical_system::model_and_coords(
            &self.system,
            &self.coords,
            self.metric.as_deref(),
        )
    }
}

/// Grid points per axis of the CCF drawn under the gaits in ccf.png / ccf.svg.
pub const CCF_PLOT_NODES: usize = 81;

/// A label of the optimiser's result: its objective and constraint.
fn result_label(result: &OptimalGait) -> String {
    match (result.objective, result.cost_budget) {
        (Objective::Efficiency, _) => "maximum efficiency".to_string(),
        (Objective::Displacement, None) => "maximum displacement (no cost constraint)".to_string(),
        (Objective::Displacement, Some(l)) => format!("maximum displacement, cost ≤ {l:.4}"),
    }
}

/// Draws `ccf.png` and `ccf.svg` into `dir`: DA_opt of the result's direction
/// on a [`CCF_PLOT_NODES`]² grid over the coordinates' domain (diverging map,
/// zero contour), the optimal gait and the `compare` gaits (label, gait) on top.
pub fn plot_ccf(
    dir: &Path,
    system: &System,
    coords: &OptimalCoordinates,
    result: &OptimalGait,
    compare: &[(String, Gait)],
) -> Result<()> {
    plot_ccf_named(
        dir,
        &system.name(),
        plot::shape_axis_labels(system),
        coords,
        result,
        compare,
    )
}

/// [`plot_ccf`] for any field: its name and axis labels.
pub fn plot_ccf_named(
    dir: &Path,
    name: &str,
    labels: [&str; 2],
    coords: &OptimalCoordinates,
    result: &OptimalGait,
    compare: &[(String, Gait)],
) -> Result<()> {
    let n = CCF_PLOT_NODES;
    let dom = coords.domain();
    let axis = |d: usize| -> Vec<f64> {
        (0..n)
            .map(|k| dom[d].0 + (dom[d].1 - dom[d].0) * k as f64 / (n - 1) as f64)
            .collect()
    };
    let (x, y) = (axis(0), axis(1));
    let c = result.direction.index();
    let values = (0..n * n)
        .into_par_iter()
        .map(|k| coords.ccf(&[x[k / n], y[k % n]]).map(|v| v[c]))
        .collect::<geoswim_core::Result<Vec<f64>>>()
        .context("evaluating the CCF for ccf.png")?;
    let curve = |label: String, gait: &Gait| plot::Curve {
        points: plot::gait_points(gait, 400),
        label,
        closed: true,
    };
    let mut curves = vec![curve(result_label(result), &result.gait)];
    curves.extend(compare.iter().map(|(l, g)| curve(l.clone(), g)));
    let title = format!(
        "{name}: DA_opt,{} (optimal coordinates) and gaits",
        result.direction.name()
    );
    let colour_label = format!("DA_opt,{}", result.direction.name());
    let heat = plot::HeatmapField {
        x: &x,
        y: &y,
        values: &values,
        title: &title,
        x_label: labels[0],
        y_label: labels[1],
        colour_label: &colour_label,
    };
    for ext in ["png", "svg"] {
        plot::heatmap_with_paths(&heat, &curves, &dir.join(format!("ccf.{ext}")))?;
    }
    Ok(())
}

/// The JSON of docs/interfaces.md §4 for an optimised gait: the serialisation of its
/// [`OptimizationReport`].
pub fn optimize_json(system: &System, coords: &OptimalCoordinates, result: &OptimalGait) -> Value {
    json!(OptimizationReport::new(system.name(), coords, result))
}

/// Writes `optimize.json` (`value`) and `gait.toml` (a gait file of `gait`) into `dir`.
pub fn write_optimize(dir: &Path, value: &Value, gait: &Gait) -> Result<()> {
    create_out_dir(dir)?;
    write_json(&dir.join("optimize.json"), value)?;
    write_atomic(&dir.join("gait.toml"), gait_toml(gait)?.as_bytes())?;
    Ok(())
}

pub use geoswim_output::gait_file::gait_toml;
