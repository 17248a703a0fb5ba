//! `geoswim connection|ccf --system empirical.npz`: the data-defined field
//! ([`crate::empirical_fields`]).

use std::path::Path;

use anyhow::{Result, bail};
use serde_json::Value;

use super::{ConnectionCommand, Coords};
use crate::empirical_fields;
use crate::system_args::parse_list;

impl ConnectionCommand {
    /// `--system empirical.npz`: A, M, DA (and their standard errors in body coordinates)
    /// at `--at` or on `--grid`.
    pub(super) fn run_empirical(&self, ccf_only: bool) -> Result<()> {
        if self.stretch {
            bail!("--stretch needs a physical system, not an empirical archive");
        }
        let archive = Path::new(&self.system.system);
        let field = crate::empirical_system::load_field(&self.system, self.metric.as_deref())?;
        let coords = match self.coords {
            Coords::Body => None,
            Coords::Optimal => Some(crate::empirical_system::coords_of_field(
                &field,
                archive,
                &self.coords_grid,
            )?),
        };
        if let Some(at) = &self.at {
            let alpha = parse_list(at, "--at")?;
            let mut value = empirical_fields::point_json(&field, coords.as_ref(), &alpha, archive)?;
            if ccf_only && let Value::Object(map) = &mut value {
                let keep = [
                    "system",
                    "archive",
                    "shape",
                    "coords",
                    "base_frame",
                    "convention",
                    "ccf",
                    "ccf_stderr",
                    "support",
                ];
                map.retain(|k, _| keep.contains(&k.as_str()));
            }
            return self.emit_point(&value);
        }
        let super::GridArgs { n, dir, range } = self.grid_args()?;
        let ranges = empirical_fields::grid_ranges(&field, coords.as_ref(), range, archive)?;
        let figures = self.figure_options();
        let summary = empirical_fields::write_grid(
            &field,
            coords.as_ref(),
            n,
            &ranges,
            dir,
            figures,
            archive,
        )?;
        if self.json {
            crate::print_json(&summary)?;
        }
        eprintln!(
            "wrote {} ({n}×{n} grid of {} over {ranges:?})",
            dir.display(),
            summary["system"].as_str().unwrap_or("")
        );
        Ok(())
    }
}
