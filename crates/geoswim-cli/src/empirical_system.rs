//! `--system empirical.npz`: the empirical connection written by `geoswim empirical` as a
//! data-defined system (docs/empirical.md, "The empirical connection as a system").
//!
//! Reads the `alpha1`, `alpha2`, `smooth_supported` (else `supported`) arrays and the smooth fit (`smooth_basis`,
//! `smooth_coef`, `smooth_cov`, `smooth_residual_rms`) of the archive; a minimal NPY reader
//! (format 1.x/2.x, C order, `<f8` or `|b1`), every failure naming the file and the array.

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use geoswim_core::{OptimalCoordinates, System};
use geoswim_datadriven::empirical::{EmpiricalField, SmoothConnection, SmoothParts};

/// Whether a `--system` value names an empirical archive.
pub fn is_empirical(system: &str) -> bool {
    system.ends_with(".npz")
}

/// One array: shape and values (bools as 0/1).
type Array = (Vec<usize>, Vec<f64>);

fn parse_npy(name: &str, bytes: &[u8]) -> Result<Array> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        bail!("array '{name}' is not an NPY file (bad magic)");
    }
    let (len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => bail!("array '{name}': NPY version {v} is not supported"),
    };
    let end = start + len;
    let dict = bytes
        .get(start..end)
        .and_then(|d| std::str::from_utf8(d).ok())
        .ok_or_else(|| anyhow!("array '{name}': truncated NPY header"))?;
    let value_of = |key: &str| -> Result<&str> {
        let at = dict
            .find(&format!("'{key}'"))
            .ok_or_else(|| anyhow!("array '{name}': NPY header has no '{key}'"))?;
        Ok(dict[at + key.len() + 2..].trim_start_matches([':', ' ']))
    };
    let descr = value_of("descr")?;
    let bool_type = descr.starts_with("'|b1'");
    if !(descr.starts_with("'<f8'") || bool_type) {
        bail!("array '{name}': dtype {descr:.8} is not float64 ('<f8') or bool");
    }
    if value_of("fortran_order")?.starts_with("True") {
        bail!("array '{name}' is in Fortran order; geoswim writes C order");
    }
    let shape_text = value_of("shape")?;
    let close = shape_text
        .find(')')
        .ok_or_else(|| anyhow!("array '{name}': bad shape in the NPY header"))?;
    let shape: Vec<usize> = shape_text[1..close]
        .split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<usize>()
                .map_err(|_| anyhow!("array '{name}': bad shape entry '{t}'"))
        })
        .collect::<Result<_>>()?;
    let count: usize = shape.iter().product();
    let data = &bytes[end..];
    let values = if bool_type {
        if data.len() != count {
            bail!("array '{name}': {} bytes for {count} bools", data.len());
        }
        data.iter().map(|&b| f64::from(u8::from(b != 0))).collect()
    } else {
        if data.len() != 8 * count {
            bail!(
                "array '{name}': {} bytes for {count} float64 values",
                data.len()
            );
        }
        data.chunks_exact(8)
            .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect()
    };
    Ok((shape, values))
}

/// All arrays of an `.npz` archive.
pub fn read_npz(path: &Path) -> Result<HashMap<String, Array>> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut zip = zip::ZipArchive::new(file)
        .with_context(|| format!("{} is not an npz (zip) archive", path.display()))?;
    let mut out = HashMap::new();
    for i in 0..zip.len() {
        let mut entry = zip
            .by_index(i)
            .with_context(|| format!("{}: cannot read entry {i}", path.display()))?;
        let name = entry.name().trim_end_matches(".npy").to_string();
        let mut bytes = Vec::new();
        entry
            .read_to_end(&mut bytes)
            .with_context(|| format!("{}: cannot read array '{name}'", path.display()))?;
        let array = parse_npy(&name, &bytes).with_context(|| path.display().to_string())?;
        out.insert(name, array);
    }
    Ok(out)
}

/// Loads `empirical.npz` as a data-defined system; `metric` prices the gaits (None: identity).
pub fn load_empirical(path: &Path, metric: Option<System>) -> Result<EmpiricalField> {
    let arrays = read_npz(path)?;
    let get = |name: &str| -> Result<&Array> {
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
    let (_, basis) = get("smooth_basis")?;
    if basis.len() != 5 {
        bail!(
            "{}: 'smooth_basis' needs 5 values (lo1, h1, lo2, h2, segments), has {}",
            path.display(),
            basis.len()
        );
    }
    let (_, coef) = get("smooth_coef")?;
    let (_, cov) = get("smooth_cov")?;
    let (_, rms) = get("smooth_residual_rms")?;
    let seg = basis[4];
    if !((1.0..=60.0).contains(&seg) && seg.fract() == 0.0) || rms.len() != 3 {
        bail!(
            "{}: 'smooth_basis' segments {seg} or 'smooth_residual_rms' ({} values) is invalid",
            path.display(),
            rms.len()
        );
    }
    let p = coef.len() / 3;
    if coef.len() != 3 * p || cov.len() != 3 * p * p {
        bail!(
            "{}: 'smooth_coef' ({}) and 'smooth_cov' ({}) do not hold 3 components",
            path.display(),
            coef.len(),
            cov.len()
        );
    }
    let parts = SmoothParts {
        lo: [basis[0], basis[2]],
        h: [basis[1], basis[3]],
        segments: seg as usize,
        coef: [0, 1, 2].map(|i| coef[i * p..(i + 1) * p].to_vec()),
        cov: [0, 1, 2].map(|i| cov[i * p * p..(i + 1) * p * p].to_vec()),
        residual_rms: [rms[0], rms[1], rms[2]],
    };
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
