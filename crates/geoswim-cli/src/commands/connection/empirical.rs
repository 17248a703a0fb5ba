//! `geoswim connection|ccf --system empirical.npz`: the data-defined field
//! ([`crate::empirical_fields`]).

use std::path::Path;

use anyhow::{Context, Result, bail};
use serde_json::Value;

use super::{ConnectionCommand, Coords, FigureOptions};
use crate::atomic::write_atomic;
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
            if self.json {
                crate::print_json(&value)?;
            } else {
                eprintln!("{}", serde_json::to_string_pretty(&value)?);
            }
            if let Some(dir) = &self.out {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("cannot create output directory {}", dir.display()))?;
                write_atomic(
                    &dir.join("connection.json"),
                    serde_json::to_string_pretty(&value)?.as_bytes(),
                )?;
            }
            return Ok(());
        }
        let n = self.grid.unwrap_or(21);
        let Some(dir) = &self.out else {
            bail!("--grid needs --out DIR for its files (connection.npz, CSV, plots)");
        };
        let range = match &self.range {
            Some(r) => {
                let v = parse_list(r, "--range")?;
                if v.len() != 2 {
                    bail!("--range expects LO,HI, got {} numbers", v.len());
                }
                Some((v[0], v[1]))
            }
            None => None,
        };
        let ranges = empirical_fields::grid_ranges(&field, coords.as_ref(), range, archive)?;
        let figures = FigureOptions {
            arrows: self.arrows as usize,
            plots: self.plots,
        };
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
