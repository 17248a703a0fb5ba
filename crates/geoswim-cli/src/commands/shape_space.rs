//! `geoswim shape-space`: the shape-space icon figure of any system (the figure `demo`
//! draws for the presets).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;

use crate::commands::create_out_dir;
use crate::system_args::SystemArgs;

/// Small bodies at an N×N grid of shapes over the system's range, coloured by curvature.
///
/// Each body is the backbone P(α, u) of docs/physics.md §2 at its shape α, drawn at that point of
/// the (α1, α2) plane. Writes shape_space.png, shape_space.svg and shape_space.csv (the
/// backbone points and curvature of every body).
#[derive(Debug, Args)]
pub struct ShapeSpaceCommand {
    #[command(flatten)]
    system: SystemArgs,
    /// Bodies per axis (at least 2).
    #[arg(long, value_name = "N", default_value_t = 7)]
    bodies: usize,
    /// Output directory.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// Also draw the bodies and the metric ellipses in the metric-stretched shape space
    /// (shape_space_stretched.png/svg; docs/stretch.md) and write its node positions
    /// (stretch.csv, stretch.json).
    #[arg(long)]
    stretch: bool,
}

impl ShapeSpaceCommand {
    /// Runs the command.
    pub fn run(&self) -> Result<()> {
        let system = self.system.system()?;
        if system.n_shapes() != 2 {
            bail!(
                "the shape-space figure needs 2 shape variables; '{}' has {}",
                system.name(),
                system.n_shapes()
            );
        }
        if self.bodies < 2 {
            bail!("--bodies {}: draw at least 2 bodies per axis", self.bodies);
        }
        create_out_dir(&self.out)?;
        crate::commands::demo::write_shape_space(&system, self.bodies, &self.out)?;
        if self.stretch {
            write_stretched(&system, self.bodies, &self.out)?;
        }
        eprintln!("wrote {}", self.out.join("shape_space.png").display());
        Ok(())
    }
}

/// Nodes per axis of the embedding behind `shape-space --stretch`.
const STRETCH_NODES: usize = 21;

/// `shape_space_stretched.{png,svg}`: `n` × `n` bodies (at the shapes of `shape_space.png`)
/// and the unit-cost ellipses, in the stretched shape space over the system's range; and
/// `stretch.csv` / `stretch.json` (node positions, isometry numbers).
fn write_stretched(system: &geoswim_core::System, n: usize, dir: &Path) -> Result<()> {
    let range = system.default_range();
    let e = crate::stretch_figures::embedding(system, &range, STRETCH_NODES)?;
    crate::stretch_figures::write_csv(&e, dir)?;
    crate::atomic::write_atomic(
        &dir.join("stretch.json"),
        serde_json::to_string_pretty(&crate::stretch_figures::quality_json(&e))?.as_bytes(),
    )?;
    let axis = |(lo, hi): (f64, f64)| -> Vec<f64> {
        let h = (hi - lo) / n as f64;
        (0..n).map(|k| lo + h * (k as f64 + 0.5)).collect()
    };
    let (x, y) = (axis(range[0]), axis(range[1]));
    let mut bodies = Vec::with_capacity(n * n);
    for &a in &x {
        for &b in &y {
            let body = geoswim_core::body_backbone(system, &[a, b])
                .with_context(|| format!("the backbone of '{}' at ({a}, {b})", system.name()))?;
            bodies.push(([a, b], body.points));
        }
    }
    let mut ellipses = Vec::new();
    for i in (0..STRETCH_NODES).step_by(4) {
        for j in (0..STRETCH_NODES).step_by(4) {
            let a = e.node_shape(i, j);
            let m = system.metric(&a)?;
            ellipses.push((a, [m[(0, 0)], m[(0, 1)], m[(1, 0)], m[(1, 1)]]));
        }
    }
    let q = e.quality;
    let title = format!(
        "{}: the stretched shape space (edge error median {:.1} %, max {:.1} %)",
        system.name(),
        100.0 * q.edge_error_median,
        100.0 * q.edge_error_max
    );
    let fig = crate::plot::StretchedFigure {
        embedding: &e,
        title: &title,
        cells: None,
        arrows: None,
        ellipses: &ellipses,
        curves: &[],
        bodies: &bodies,
    };
    for ext in ["png", "svg"] {
        crate::plot::stretched(&fig, &dir.join(format!("shape_space_stretched.{ext}")))?;
    }
    Ok(())
}
