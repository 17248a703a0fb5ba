//! Gait files (docs/interfaces.md §3): the TOML a gait is written as, read back by `--gait`.

use anyhow::{Context, Result};
use geoswim_core::Gait;

/// A gait file (`version = 1`, `[gait]` table) holding `gait`.
pub fn gait_toml(gait: &Gait) -> Result<String> {
    #[derive(serde::Serialize)]
    struct GaitFile<'a> {
        version: u32,
        gait: &'a Gait,
    }
    toml::to_string(&GaitFile { version: 1, gait }).context("cannot write the gait as TOML")
}
