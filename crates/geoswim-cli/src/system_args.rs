//! `--system NAME|FILE.toml` and its overrides (docs/interfaces.md §1).

use std::path::Path;

use anyhow::{Context, Result};
use clap::Args;
use geoswim_core::{BaseFrame, Elongation, PRESETS, System, SystemOverrides, SystemSpec};

/// The model options shared by every command that takes a system.
#[derive(Debug, Clone, Args)]
pub struct SystemArgs {
    /// A preset (purcell, serpenoid, piecewise) or a system file (FILE.toml).
    #[arg(long, value_name = "NAME|FILE.toml")]
    pub system: String,
    /// Override the elongation: none, quadratic:B or absolute:B.
    #[arg(long, value_name = "KIND[:B]")]
    pub elongation: Option<String>,
    /// Override the lateral : longitudinal drag ratio r.
    #[arg(long, value_name = "R")]
    pub drag_ratio: Option<f64>,
    /// Override the drag coefficient c.
    #[arg(long, value_name = "C")]
    pub drag_coefficient: Option<f64>,
    /// Override the base frame: center, com-mean, tail or head.
    #[arg(long, value_name = "FRAME")]
    pub base_frame: Option<String>,
    /// Override the body length L.
    #[arg(long, value_name = "L")]
    pub length: Option<f64>,
    /// Override the isotropic head point drag c_head (docs/physics.md §6).
    #[arg(long, value_name = "C")]
    pub head_drag: Option<f64>,
}

impl SystemArgs {
    /// The options of `--system NAME|FILE.toml` with no overrides.
    pub fn named(system: &str) -> Self {
        SystemArgs {
            system: system.to_string(),
            elongation: None,
            drag_ratio: None,
            drag_coefficient: None,
            base_frame: None,
            length: None,
            head_drag: None,
        }
    }

    /// The overrides given on the command line, as the one type Python's keyword arguments
    /// also fill; a bad value names its flag.
    pub fn overrides(&self) -> Result<SystemOverrides> {
        Ok(SystemOverrides {
            elongation: self
                .elongation
                .as_deref()
                .map(str::parse::<Elongation>)
                .transpose()
                .context("in --elongation")?,
            drag_ratio: self.drag_ratio,
            drag_coefficient: self.drag_coefficient,
            base_frame: self
                .base_frame
                .as_deref()
                .map(str::parse::<BaseFrame>)
                .transpose()
                .context("in --base-frame")?,
            length: self.length,
            head_drag: self.head_drag,
        })
    }

    /// The system's spec with the overrides applied.
    pub fn spec(&self) -> Result<SystemSpec> {
        let looks_like_file = self.system.ends_with(".toml") || Path::new(&self.system).is_file();
        let mut spec = if looks_like_file {
            SystemSpec::from_toml_file(Path::new(&self.system))?
        } else if PRESETS.contains(&self.system.as_str()) {
            SystemSpec::preset(&self.system)?
        } else {
            return Err(geoswim_core::Error::UnknownPreset {
                name: self.system.clone(),
                known: PRESETS.join(", "),
            })
            .context("--system takes a preset name or the path of a .toml system file");
        };
        self.overrides()?.apply(&mut spec);
        Ok(spec)
    }

    /// The system, validated.
    pub fn system(&self) -> Result<System> {
        let spec = self.spec()?;
        System::new(spec).with_context(|| format!("invalid system '{}'", self.system))
    }
}

/// Parses `A,B,...` into floats, naming the flag in errors.
pub fn parse_list(text: &str, flag: &str) -> Result<Vec<f64>> {
    text.split(',')
        .map(|t| {
            t.trim().parse::<f64>().with_context(|| {
                format!(
                    "{flag} expects comma-separated numbers like 1.0,0.5; '{}' is not a number",
                    t.trim()
                )
            })
        })
        .collect()
}
