//! `geoswim shape-space`: the shape-space icon figure of any system (the figure `demo`
//! draws for the presets).

use std::path::PathBuf;

use anyhow::{Context, Result, bail};
use clap::Args;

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
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create output directory {}", self.out.display()))?;
        crate::commands::demo::write_shape_space(&system, self.bodies, &self.out)?;
        eprintln!("wrote {}", self.out.join("shape_space.png").display());
        Ok(())
    }
}
