//! Options of the minimum-perturbation coordinates' finite-element grid.

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_core::{OptimalCoordinates, System};

use crate::system_args::parse_list;

/// Where and how finely the optimal coordinates are solved for.
#[derive(Debug, Clone, Args)]
pub struct CoordsArgs {
    /// Finite-element nodes per axis for the optimal coordinates.
    #[arg(long, value_name = "N", default_value_t = 31)]
    pub coords_nodes: usize,
    /// Domain of the optimal coordinates for every shape variable (default: the system's range).
    #[arg(long, value_name = "LO,HI", allow_hyphen_values = true)]
    pub coords_range: Option<String>,
}

impl CoordsArgs {
    /// The `--coords-range` for `n` shape variables (Err if not given or malformed).
    pub fn ranges_of(&self, n: usize) -> Result<Vec<(f64, f64)>> {
        let Some(r) = &self.coords_range else {
            bail!("--coords-range is not given");
        };
        let v = parse_list(r, "--coords-range")?;
        if v.len() != 2 {
            bail!("--coords-range expects LO,HI, got {} numbers", v.len());
        }
        Ok(vec![(v[0], v[1]); n])
    }

    /// The domain ranges.
    pub fn ranges(&self, system: &System) -> Result<Vec<(f64, f64)>> {
        Ok(match &self.coords_range {
            Some(r) => {
                let v = parse_list(r, "--coords-range")?;
                if v.len() != 2 {
                    bail!("--coords-range expects LO,HI, got {} numbers", v.len());
                }
                vec![(v[0], v[1]); system.n_shapes()]
            }
            None => system.default_range(),
        })
    }

    /// Solves for the optimal coordinates.
    pub fn build(&self, system: &System) -> Result<OptimalCoordinates> {
        let ranges = self.ranges(system)?;
        OptimalCoordinates::new(system, self.coords_nodes, &ranges)
            .with_context(|| format!("computing optimal coordinates of '{}'", system.name()))
    }
}
