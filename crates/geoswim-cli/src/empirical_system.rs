//! `--system empirical.npz`: the empirical connection written by `geoswim empirical` as a
//! data-defined system (docs/empirical.md, "The empirical connection as a system").
//!
//! Reads the `alpha1`, `alpha2`, `smooth_supported` (else `supported`) arrays and the smooth fit (`smooth_basis`,
//! `smooth_coef`, `smooth_cov`, `smooth_residual_rms`; [`SmoothParts::from_arrays`]) of the
//! archive ([`geoswim_output::npz::read_npz`]), every failure naming the file and the array.

use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use geoswim_core::{OptimalCoordinates, System};
use geoswim_datadriven::empirical::{EmpiricalField, SmoothConnection, SmoothParts};
use geoswim_output::npz::{NpyArray, read_npz};

/// Whether a `--system` value names an empirical archive.
pub fn is_empirical(system: &str) -> bool {
    system.ends_with(".npz")
}

/// Loads `empirical.npz` as a data-defined system; `metric` prices the gaits (None: identity).
pub fn load_empirical(path: &Path, metric: Option<System>) -> Result<EmpiricalField> {
    let arrays = read_npz(path)?;
    let get = |name: &str| -> Result<&NpyArray> {
        arrays.get(name).ok_or_else(|| {
            anyhow!(
                "{}: no array '{name}' (write it with `geoswim empirical` of this version, \
                 default --method smooth)",
                path.display()
            )
        })
    };
    let (_, alpha1) = get("alpha1")?;
    let (_, alpha2) = get("alpha2")?;
    // The fit's own support (written since issue 13's support rule), else the grid's.
    let (sshape, supported) = match arrays.get("smooth_supported") {
        Some(a) => a,
        None => get("supported")?,
    };
    if sshape != &[alpha1.len(), alpha2.len()] {
        bail!(
            "{}: the support mask has shape {sshape:?}, the grid is {} × {}",
            path.display(),
            alpha1.len(),
            alpha2.len()
        );
    }
    let parts = SmoothParts::from_arrays(
        &get("smooth_basis")?.1,
        &get("smooth_coef")?.1,
        &get("smooth_cov")?.1,
        &get("smooth_residual_rms")?.1,
    )
    .with_context(|| path.display().to_string())?;
    let smooth =
        SmoothConnection::from_parts(&parts).with_context(|| path.display().to_string())?;
    EmpiricalField::from_parts(
        smooth,
        alpha1.clone(),
        alpha2.clone(),
        supported.iter().map(|&s| s != 0.0).collect(),
        metric,
    )
    .with_context(|| path.display().to_string())
}

/// A physical system or a data-defined one (`--system empirical.npz`); one per run.
#[allow(clippy::large_enum_variant)]
pub enum Model {
    /// `--system NAME|FILE.toml` with its overrides.
    Physical(System),
    /// `--system empirical.npz`.
    Empirical(EmpiricalField),
}

impl Model {
    /// The axis labels of the figures.
    pub fn axis_labels(&self) -> [&'static str; 2] {
        match self {
            Model::Physical(s) => crate::plot::shape_axis_labels(s),
            Model::Empirical(_) => ["α₁", "α₂"],
        }
    }

    /// The name for reports.
    pub fn name(&self) -> String {
        match self {
            Model::Physical(s) => s.name(),
            Model::Empirical(f) => geoswim_core::ShapeField::field_name(f),
        }
    }
}

/// The data-defined system of `--system empirical.npz`, with the cost metric of `metric`
/// (default the identity). Overrides of a physical system are errors.
pub fn load_field(
    system: &crate::system_args::SystemArgs,
    metric: Option<&str>,
) -> Result<EmpiricalField> {
    let path = Path::new(&system.system);
    let a = system;
    if a.elongation.is_some()
        || a.drag_ratio.is_some()
        || a.drag_coefficient.is_some()
        || a.base_frame.is_some()
        || a.length.is_some()
        || a.head_drag.is_some()
    {
        bail!(
            "{}: the overrides (--elongation, --drag-ratio, …) apply to physical systems; \
             a data-defined system is what its data say",
            path.display()
        );
    }
    let metric = match metric {
        Some(m) => Some(crate::system_args::SystemArgs::named(m).system()?),
        None => None,
    };
    load_empirical(path, metric)
}

/// The optimal coordinates of an empirical field over `--coords-range` (default the largest
/// supported rectangle); `path` names the archive in errors.
pub fn coords_of_field(
    field: &EmpiricalField,
    path: &Path,
    coords: &crate::coords_args::CoordsArgs,
) -> Result<OptimalCoordinates> {
    let ranges = match &coords.coords_range {
        Some(_) => coords.ranges_of(2)?,
        None => match field.supported_rectangle() {
            Some(r) => r.to_vec(),
            None => bail!(
                "{}: the empirical connection has no supported region ({})",
                path.display(),
                field.describe_support()
            ),
        },
    };
    OptimalCoordinates::from_field(
        std::sync::Arc::new(field.clone()),
        coords.coords_nodes,
        &ranges,
    )
    .with_context(|| {
        format!(
            "computing optimal coordinates of {} over {ranges:?}",
            path.display()
        )
    })
}

/// The model of `--system` and its optimal coordinates: a physical system on `--coords-range`
/// (default its range), or an empirical archive (metric of `metric`, default the identity) on
/// `--coords-range` (default the largest supported rectangle). `metric` with a physical
/// system, or overrides with an archive, are errors.
pub fn model_and_coords(
    system: &crate::system_args::SystemArgs,
    coords: &crate::coords_args::CoordsArgs,
    metric: Option<&str>,
) -> Result<(Model, OptimalCoordinates)> {
    if !is_empirical(&system.system) {
        if metric.is_some() {
            bail!("--metric applies to a data-defined system (--system empirical.npz) only");
        }
        let s = system.system()?;
        let c = coords.build(&s)?;
        return Ok((Model::Physical(s), c));
    }
    let field = load_field(system, metric)?;
    let c = coords_of_field(&field, Path::new(&system.system), coords)?;
    Ok((Model::Empirical(field), c))
}
