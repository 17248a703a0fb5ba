//! `--gait circle|ellipse|fourier|FILE.toml` and its parameters (docs/interfaces.md §3).

use std::path::Path;

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_core::Gait;
use serde::Deserialize;

use crate::system_args::parse_list;

/// The gait options of `simulate` (and later `optimize`).
#[derive(Debug, Clone, Args)]
pub struct GaitArgs {
    /// circle, ellipse, fourier (with --coeffs FILE), lawnmower, ellipse-sweep or a gait file (FILE.toml).
    #[arg(long, value_name = "KIND|FILE.toml", default_value = "circle")]
    pub gait: String,
    /// Circle radius.
    #[arg(long, value_name = "R")]
    pub radius: Option<f64>,
    /// Centre of a circle or ellipse.
    #[arg(long, value_name = "C1,C2", allow_hyphen_values = true)]
    pub center: Option<String>,
    /// Semi-axes of an ellipse.
    #[arg(long, value_name = "A,B")]
    pub axes: Option<String>,
    /// Tilt of an ellipse's first axis from the α₁ axis, in degrees.
    #[arg(long, value_name = "DEG", allow_hyphen_values = true)]
    pub tilt: Option<f64>,
    /// Fourier coefficients: a TOML or JSON file with `mean`, `cos`, `sin`.
    #[arg(long, value_name = "FILE")]
    pub coeffs: Option<String>,
    /// Lawnmower: half-width of the square it covers around --center (thesis §4.1).
    #[arg(long, value_name = "H")]
    pub extent: Option<f64>,
    /// Lawnmower: lanes in each direction.
    #[arg(long, value_name = "N", default_value_t = 9)]
    pub lanes: usize,
    /// Ellipse sweep: semi-axes when the first axis lies along a diagonal (with --axes along α₁).
    #[arg(long, value_name = "A,B")]
    pub diagonal_axes: Option<String>,
    /// Ellipse sweep: loops round the ellipse per period.
    #[arg(long, value_name = "N", default_value_t = 8)]
    pub loops: usize,
}

/// A gait file: `version = 1` and a `[gait]` table.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GaitFile {
    version: u32,
    gait: Gait,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct Coefficients {
    mean: Vec<f64>,
    cos: Vec<Vec<f64>>,
    sin: Vec<Vec<f64>>,
}

fn read(path: &str) -> Result<String> {
    std::fs::read_to_string(path)
        .with_context(|| format!("cannot read gait file\nFile path: {path}"))
}

impl GaitArgs {
    /// The gait `--gait KIND|FILE.toml` alone, every other flag at its default (as a
    /// second gait given by one option, e.g. `--race FILE`, is read).
    pub fn named(gait: &str) -> Result<Gait> {
        GaitArgs {
            gait: gait.to_string(),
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
        .gait()
    }

    /// The gait described by the flags.
    pub fn gait(&self) -> Result<Gait> {
        let center = match &self.center {
            Some(c) => {
                let v = parse_list(c, "--center")?;
                if v.len() != 2 {
                    bail!("--center expects C1,C2, got {} numbers", v.len());
                }
                [v[0], v[1]]
            }
            None => [0.0, 0.0],
        };
        let gait = match self.gait.as_str() {
            "circle" => {
                let radius = self.radius.context("--gait circle needs --radius R")?;
                if radius <= 0.0 || radius.is_nan() {
                    bail!("--radius {radius}: a circle's radius must be positive (R > 0)");
                }
                Gait::Circle { center, radius }
            }
            "ellipse" => {
                let axes = parse_list(
                    self.axes
                        .as_deref()
                        .context("--gait ellipse needs --axes A,B")?,
                    "--axes",
                )?;
                if axes.len() != 2 {
                    bail!("--axes expects A,B, got {} numbers", axes.len());
                }
                Gait::Ellipse {
                    center,
                    axes: [axes[0], axes[1]],
                    tilt: self.tilt.unwrap_or(0.0).to_radians(),
                }
            }
            "lawnmower" => {
                let h = self.extent.context("--gait lawnmower needs --extent H")?;
                if h <= 0.0 || h.is_nan() {
                    bail!("--extent {h}: the lawnmower's half-width must be positive");
                }
                Gait::lawnmower(
                    [center[0] - h, center[1] - h],
                    [center[0] + h, center[1] + h],
                    self.lanes,
                )
            }
            "ellipse-sweep" => {
                let pair = |flag: &str, v: Option<&str>| -> Result<[f64; 2]> {
                    let v = parse_list(
                        v.with_context(|| format!("--gait ellipse-sweep needs {flag} A,B"))?,
                        flag,
                    )?;
                    if v.len() != 2 {
                        bail!("{flag} expects A,B, got {} numbers", v.len());
                    }
                    Ok([v[0], v[1]])
                };
                Gait::EllipseSweep {
                    center,
                    axes: pair("--axes", self.axes.as_deref())?,
                    diagonal_axes: pair("--diagonal-axes", self.diagonal_axes.as_deref())?,
                    loops: self.loops,
                }
            }
            "fourier" => {
                let path = self
                    .coeffs
                    .as_deref()
                    .context("--gait fourier needs --coeffs FILE")?;
                let text = read(path)?;
                let c: Coefficients = if path.ends_with(".json") {
                    serde_json::from_str(&text)
                        .with_context(|| format!("bad coefficient file\nFile path: {path}"))?
                } else {
                    toml::from_str(&text)
                        .with_context(|| format!("bad coefficient file\nFile path: {path}"))?
                };
                Gait::Fourier {
                    mean: c.mean,
                    cos: c.cos,
                    sin: c.sin,
                }
            }
            file if file.ends_with(".toml") || Path::new(file).is_file() => {
                let text = read(file)?;
                let g: GaitFile = toml::from_str(&text)
                    .with_context(|| format!("bad gait file\nFile path: {file}"))?;
                if g.version != 1 {
                    bail!(
                        "unsupported gait file version {} (this geoswim reads version 1)\nFile path: {file}",
                        g.version
                    );
                }
                check_tilt(&g.gait).with_context(|| format!("in gait file {file}"))?;
                g.gait
            }
            other => {
                let hint = match crate::errors::closest(other, &GAIT_KINDS) {
                    Some(k) => format!(" (did you mean '{k}'?)"),
                    None => String::new(),
                };
                bail!(
                    "--gait '{other}' is not {} or a .toml gait file{hint}",
                    GAIT_KINDS.join(", ")
                )
            }
        };
        gait.validate()?;
        Ok(gait)
    }
}

/// The gait kinds `--gait` names.
pub const GAIT_KINDS: [&str; 5] = ["circle", "ellipse", "fourier", "lawnmower", "ellipse-sweep"];

/// A gait file's ellipse `tilt` is in radians: |tilt| > 2π is refused as a likely
/// value in degrees (`tilt = 45` means 45 rad, 7.2 turns; 45° is 0.785398).
fn check_tilt(gait: &Gait) -> Result<()> {
    if let Gait::Ellipse { tilt, .. } = gait
        && tilt.abs() > std::f64::consts::TAU
    {
        bail!(
            "ellipse tilt = {tilt} rad is more than a full turn: the gait file gives tilt in \
             radians (did you mean {tilt}° = {:.6} rad?)",
            tilt.to_radians()
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn typos_find_the_kind() {
        let closest = |w: &str| crate::errors::closest(w, &GAIT_KINDS);
        assert_eq!(closest("cirlce"), Some("circle"));
        assert_eq!(closest("elipse"), Some("ellipse"));
        assert_eq!(closest("Lawnmover"), Some("lawnmower"));
        assert_eq!(closest("spiral"), None);
    }

    #[test]
    fn tilt_in_degrees_is_refused() {
        let g = |tilt: f64| Gait::Ellipse {
            center: [0.0, 0.0],
            axes: [1.0, 0.5],
            tilt,
        };
        let e = check_tilt(&g(45.0)).expect_err("degrees").to_string();
        assert!(e.contains("radians") && e.contains("0.785398"), "{e}");
        assert!(check_tilt(&g(-45.0)).is_err());
        assert!(check_tilt(&g(std::f64::consts::FRAC_PI_4)).is_ok());
        assert!(check_tilt(&g(-6.0)).is_ok());
    }
}
