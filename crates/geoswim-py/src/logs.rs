//! Motion-capture logs (docs/interfaces.md §5): reading, writing and converting
//! recordings, and the marker rig ([`geoswim_datadriven`]).
//!
//! Recordings cross the boundary as dicts of new arrays (the layout of
//! `geoswim.Markers`): `labels` (list of m names), `stamps_ns` int64 (n,),
//! `frame_numbers` uint64 (n,), `positions` float64 (n, m, 3) in metres with
//! NaN where a marker was not seen, `labels_stable`, `rate_hz` (or None) and
//! `provenance` (`source_format`, `source_file`, `source_units`, `up_axis`,
//! `details`). A rig is the dict of its `geoswim.rig` fields, with
//! `actuators` a list of `{"name", "markers", "marker_s"}` dicts (and an optional `extent`).

use std::collections::BTreeMap;
use std::path::PathBuf;

use geoswim_datadriven::clean::{CleanReport, UpAxis};
use geoswim_datadriven::convert::{ConvertOptions, convert as dd_convert};
use geoswim_datadriven::import::{Format, ImportOptions, LengthUnit, read_recording_with};
use geoswim_datadriven::markers::{MarkerTrajectories, Provenance};
use geoswim_datadriven::mcap_log::{
    GeoswimLogOut, LogCompression, LogWriteOptions, PoseTrack, Recording, read_log as dd_read_log,
    write_log as dd_write_log,
};
use geoswim_datadriven::rig::{Actuator, Rig, ShapeModel};
use geoswim_datadriven::{Error, SwimmerState};
use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray3};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::errors::{ConfigError, data_err};
use crate::system::{detached_data, interruptible_data};

// ------------------------------------------------------------------------- markers

/// The dict of a recording (see the module docs).
pub fn markers_to_py<'py>(py: Python<'py>, m: &MarkerTrajectories) -> PyResult<Bound<'py, PyDict>> {
    let (n, k) = (m.n_frames(), m.n_markers());
    let d = PyDict::new(py);
    d.set_item("labels", m.labels.clone())?;
    d.set_item(
        "stamps_ns",
        Array1::from_vec(m.stamps_ns.clone()).into_pyarray(py),
    )?;
    d.set_item(
        "frame_numbers",
        Array1::from_vec(m.frame_numbers.clone()).into_pyarray(py),
    )?;
    d.set_item(
        "positions",
        Array3::from_shape_fn((n, k, 3), |(f, j, c)| m.positions[f * k + j][c]).into_pyarray(py),
    )?;
    d.set_item("labels_stable", m.labels_stable)?;
    d.set_item("rate_hz", m.nominal_rate_hz)?;
    let p = PyDict::new(py);
    p.set_item("source_format", &m.provenance.source_format)?;
    p.set_item("source_file", &m.provenance.source_file)?;
    p.set_item("source_units", &m.provenance.source_units)?;
    p.set_item("up_axis", &m.provenance.up_axis)?;
    p.set_item("details", m.provenance.details.clone())?;
    d.set_item("provenance", p)?;
    Ok(d)
}

fn key<'py>(d: &Bound<'py, PyDict>, what: &str, name: &str) -> PyResult<Bound<'py, PyAny>> {
    d.get_item(name)?
        .ok_or_else(|| PyValueError::new_err(format!("{what} without '{name}'")))
}

/// A recording from its dict (see the module docs); ValueError if malformed.
pub fn markers_from_py(d: &Bound<'_, PyDict>) -> PyResult<MarkerTrajectories> {
    let what = "markers";
    let labels: Vec<String> = key(d, what, "labels")?.extract()?;
    let stamps: PyReadonlyArray1<'_, i64> = key(d, what, "stamps_ns")?.extract()?;
    let frames: PyReadonlyArray1<'_, u64> = key(d, what, "frame_numbers")?.extract()?;
    let positions: PyReadonlyArray3<'_, f64> = key(d, what, "positions")?.extract()?;
    let (stamps, frames, positions) = (stamps.as_array(), frames.as_array(), positions.as_array());
    let n = stamps.len();
    let shape = positions.shape();
    if frames.len() != n || shape != [n, labels.len(), 3] {
        return Err(PyValueError::new_err(format!(
            "markers: {n} stamps, {} frame numbers and {} labels need positions of shape \
             ({n}, {}, 3), got {shape:?}",
            frames.len(),
            labels.len(),
            labels.len()
        )));
    }
    let prov: Bound<'_, PyDict> = key(d, what, "provenance")?.extract()?;
    let pw = "markers provenance";
    let provenance = Provenance {
        source_format: key(&prov, pw, "source_format")?.extract()?,
        source_file: key(&prov, pw, "source_file")?.extract()?,
        source_units: key(&prov, pw, "source_units")?.extract()?,
        up_axis: key(&prov, pw, "up_axis")?.extract()?,
        details: key(&prov, pw, "details")?.extract()?,
    };
    Ok(MarkerTrajectories {
        labels,
        stamps_ns: stamps.iter().copied().collect(),
        frame_numbers: frames.iter().copied().collect(),
        positions: positions
            .outer_iter()
            .flat_map(|f| {
                f.outer_iter()
                    .map(|p| [p[0], p[1], p[2]])
                    .collect::<Vec<_>>()
            })
            .collect(),
        labels_stable: key(d, what, "labels_stable")?.extract()?,
        nominal_rate_hz: key(d, what, "rate_hz")?.extract()?,
        provenance,
    })
}

// ----------------------------------------------------------------------------- rig

/// The dict of a rig: its `geoswim.rig` fields.
pub fn rig_to_py<'py>(py: Python<'py>, rig: &Rig) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("version", &rig.version)?;
    d.set_item("shape_model", rig.shape_model.as_str())?;
    d.set_item("body_length_m", rig.body_length_m)?;
    let acts = PyList::empty(py);
    for a in &rig.actuators {
        let ad = PyDict::new(py);
        ad.set_item("name", &a.name)?;
        ad.set_item("markers", a.markers.clone())?;
        ad.set_item("marker_s", a.marker_s.clone())?;
        if let Some(e) = a.extent {
            ad.set_item("extent", e.to_vec())?;
        }
        acts.append(ad)?;
    }
    d.set_item("actuators", acts)?;
    Ok(d)
}

fn rig_field_err(field: &str, message: impl Into<String>) -> PyErr {
    data_err(Error::Rig {
        origin: "dict".into(),
        field: field.into(),
        message: message.into(),
    })
}

fn rig_keys(d: &Bound<'_, PyDict>, known: &[&str], field: &str) -> PyResult<()> {
    for k in d.keys() {
        let k: String = k.extract()?;
        if !known.contains(&k.as_str()) {
            let at = if field.is_empty() {
                k.clone()
            } else {
                format!("{field}.{k}")
            };
            return Err(rig_field_err(
                &at,
                format!("unknown key (known: {})", known.join(", ")),
            ));
        }
    }
    Ok(())
}

fn rig_item<'py, T: FromPyObjectOwned<'py>>(
    d: &Bound<'py, PyDict>,
    name: &str,
    field: &str,
) -> PyResult<T> {
    let v = d
        .get_item(name)?
        .ok_or_else(|| rig_field_err(field, "missing"))?;
    v.extract::<T>().map_err(|e| {
        let e: PyErr = e.into();
        rig_field_err(field, format!("wrong type ({e})"))
    })
}

/// A rig from its dict, validated (RigError naming the field otherwise).
pub fn rig_from_py(d: &Bound<'_, PyDict>) -> PyResult<Rig> {
    rig_keys(
        d,
        &["version", "shape_model", "body_length_m", "actuators"],
        "",
    )?;
    let version: String = rig_item(d, "version", "version")?;
    let shape_model: String = rig_item(d, "shape_model", "shape_model")?;
    let shape_model = match shape_model.as_str() {
        "piecewise-circle-fit" => ShapeModel::PiecewiseCircleFit,
        "link-angles" => ShapeModel::LinkAngles,
        other => {
            return Err(rig_field_err(
                "shape_model",
                format!("'{other}' is not piecewise-circle-fit or link-angles"),
            ));
        }
    };
    let body_length_m: f64 = rig_item(d, "body_length_m", "body_length_m")?;
    let list: Vec<Bound<'_, PyAny>> = rig_item(d, "actuators", "actuators")?;
    let mut actuators = Vec::with_capacity(list.len());
    for (i, a) in list.iter().enumerate() {
        let field = format!("actuators[{i}]");
        let a = a
            .cast::<PyDict>()
            .map_err(|_| rig_field_err(&field, "not a dict with name, markers, marker_s"))?;
        rig_keys(a, &["name", "markers", "marker_s", "extent"], &field)?;
        let extent = match a.get_item("extent")? {
            None => None,
            Some(v) => Some(v.extract::<[f64; 2]>().map_err(|e| {
                rig_field_err(&format!("{field}.extent"), format!("wrong type ({e})"))
            })?),
        };
        actuators.push(Actuator {
            name: rig_item(a, "name", &format!("{field}.name"))?,
            markers: rig_item(a, "markers", &format!("{field}.markers"))?,
            marker_s: rig_item(a, "marker_s", &format!("{field}.marker_s"))?,
            extent,
        });
    }
    let rig = Rig {
        version,
        shape_model,
        body_length_m,
        actuators,
        modes: None,
    };
    rig.validate("dict").map_err(data_err)?;
    Ok(rig)
}

/// An optional rig argument (None or a rig dict).
pub fn opt_rig(d: Option<&Bound<'_, PyDict>>) -> PyResult<Option<Rig>> {
    d.map(rig_from_py).transpose()
}

/// `_geoswim.rig_validate(d)`: the rig dict, checked and normalised.
#[pyfunction]
pub fn rig_validate<'py>(py: Python<'py>, d: &Bound<'py, PyDict>) -> PyResult<Bound<'py, PyDict>> {
    rig_to_py(py, &rig_from_py(d)?)
}

/// `_geoswim.rig_from_toml(path)`: a rig file (TOML, the fields of the record).
#[pyfunction]
pub fn rig_from_toml(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let rig = detached_data(py, || Rig::from_toml_file(&path))?;
    rig_to_py(py, &rig)
}

/// `_geoswim.rig_piecewise_default(n, body_length_m)`: three markers per actuator.
#[pyfunction]
pub fn rig_piecewise_default(
    py: Python<'_>,
    n: usize,
    body_length_m: f64,
) -> PyResult<Bound<'_, PyDict>> {
    let rig = Rig::piecewise_default(n, body_length_m);
    rig.validate("piecewise_default").map_err(data_err)?;
    rig_to_py(py, &rig)
}

/// `_geoswim.rig_metadata(d)`: the `geoswim.rig` metadata record (all values strings).
#[pyfunction]
pub fn rig_metadata(d: &Bound<'_, PyDict>) -> PyResult<BTreeMap<String, String>> {
    Ok(rig_from_py(d)?.to_metadata())
}

// -------------------------------------------------------------------------- states

/// Swimmer states as a dict of arrays, frame-major (ragged shapes padded with NaN).
pub fn states_to_py<'py>(py: Python<'py>, s: &[SwimmerState]) -> PyResult<Bound<'py, PyDict>> {
    let n = s.len();
    let m = s.iter().map(|x| x.shape.len()).max().unwrap_or(0);
    let a = s.iter().map(|x| x.arc_length.len()).max().unwrap_or(0);
    let pad = |f: &dyn Fn(&SwimmerState) -> &Vec<f64>, w: usize| {
        Array2::from_shape_fn((n, w), |(k, i)| {
            f(&s[k]).get(i).copied().unwrap_or(f64::NAN)
        })
    };
    let d = PyDict::new(py);
    d.set_item(
        "stamps_ns",
        Array1::from_iter(s.iter().map(|x| x.stamp_ns)).into_pyarray(py),
    )?;
    d.set_item(
        "frame_numbers",
        Array1::from_iter(s.iter().map(|x| u64::from(x.frame_number))).into_pyarray(py),
    )?;
    d.set_item(
        "pose",
        Array2::from_shape_fn((n, 3), |(k, c)| s[k].pose[c]).into_pyarray(py),
    )?;
    d.set_item(
        "body_velocity",
        Array2::from_shape_fn((n, 3), |(k, c)| s[k].body_velocity[c]).into_pyarray(py),
    )?;
    d.set_item("shape", pad(&|x| &x.shape, m).into_pyarray(py))?;
    d.set_item(
        "shape_velocity",
        pad(&|x| &x.shape_velocity, m).into_pyarray(py),
    )?;
    d.set_item("arc_length", pad(&|x| &x.arc_length, a).into_pyarray(py))?;
    d.set_item(
        "gait_phase",
        Array1::from_iter(s.iter().map(|x| f64::from(x.gait_phase))).into_pyarray(py),
    )?;
    d.set_item(
        "gait_id",
        Array1::from_iter(s.iter().map(|x| x.gait_id)).into_pyarray(py),
    )?;
    d.set_item(
        "quality",
        Array1::from_iter(s.iter().map(|x| x.quality)).into_pyarray(py),
    )?;
    Ok(d)
}

fn poses_to_py<'py>(py: Python<'py>, poses: &[PoseTrack]) -> PyResult<Bound<'py, PyList>> {
    let out = PyList::empty(py);
    for p in poses {
        let d = PyDict::new(py);
        let n = p.stamps_ns.len();
        d.set_item("name", &p.name)?;
        d.set_item(
            "stamps_ns",
            Array1::from_vec(p.stamps_ns.clone()).into_pyarray(py),
        )?;
        d.set_item(
            "positions",
            Array2::from_shape_fn((n, 3), |(k, c)| p.positions[k][c]).into_pyarray(py),
        )?;
        d.set_item(
            "orientations_xyzw",
            Array2::from_shape_fn((n, 4), |(k, c)| p.orientations_xyzw[k][c]).into_pyarray(py),
        )?;
        out.append(d)?;
    }
    Ok(out)
}

fn recording_to_py<'py>(py: Python<'py>, r: &Recording) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    match &r.markers {
        Some(m) => d.set_item("markers", markers_to_py(py, m)?)?,
        None => d.set_item("markers", py.None())?,
    }
    match &r.rig {
        Some(rig) => d.set_item("rig", rig_to_py(py, rig)?)?,
        None => d.set_item("rig", py.None())?,
    }
    d.set_item("states", states_to_py(py, &r.states)?)?;
    d.set_item("poses", poses_to_py(py, &r.poses)?)?;
    d.set_item("metadata", r.metadata.clone())?;
    let channels = PyList::empty(py);
    for c in &r.channels {
        let cd = PyDict::new(py);
        cd.set_item("topic", &c.topic)?;
        cd.set_item("schema_name", &c.schema_name)?;
        cd.set_item("schema_encoding", &c.schema_encoding)?;
        cd.set_item("message_encoding", &c.message_encoding)?;
        cd.set_item("message_count", c.message_count)?;
        channels.append(cd)?;
    }
    d.set_item("channels", channels)?;
    Ok(d)
}

// ----------------------------------------------------------------------- functions

/// `_geoswim.read_log(path)`: an MCAP log, as a dict (`markers`, `rig`,
/// `states`, `poses`, `metadata`, `channels`).
#[pyfunction]
pub fn read_log(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let rec = interruptible_data(py, move || dd_read_log(&path))?;
    recording_to_py(py, &rec)
}

pub(crate) fn import_options(
    format: Option<&str>,
    units: Option<&str>,
    lenient: bool,
) -> PyResult<ImportOptions> {
    Ok(ImportOptions {
        format: format
            .map(Format::from_name)
            .transpose()
            .map_err(data_err)?,
        units: match units {
            Some(u) => Some(LengthUnit::parse(u).ok_or_else(|| {
                ConfigError::new_err(format!("units: '{u}' is not m, cm, mm or in"))
            })?),
            None => None,
        },
        lenient,
    })
}

/// `_geoswim.read_recording(path, format, units, lenient)`: a Motive CSV,
/// Vicon CSV, C3D or tidy CSV recording, as read (not cleaned).
#[pyfunction]
#[pyo3(signature = (path, format=None, units=None, lenient=false))]
pub fn read_recording(
    py: Python<'_>,
    path: PathBuf,
    format: Option<String>,
    units: Option<String>,
    lenient: bool,
) -> PyResult<Bound<'_, PyDict>> {
    let options = import_options(format.as_deref(), units.as_deref(), lenient)?;
    let m = interruptible_data(py, move || read_recording_with(&path, &options))?;
    markers_to_py(py, &m)
}

pub(crate) fn compression(name: &str) -> PyResult<LogCompression> {
    match name {
        "zstd" => Ok(LogCompression::Zstd),
        "lz4" => Ok(LogCompression::Lz4),
        "none" => Ok(LogCompression::None),
        other => Err(ConfigError::new_err(format!(
            "compression takes zstd, lz4 or none, not '{other}'"
        ))),
    }
}

/// `_geoswim.write_log(path, markers, rig, compression, metadata)`: a geoswim log
/// (written atomically).
#[pyfunction]
#[pyo3(signature = (path, markers, rig=None, compression="zstd", metadata=None))]
pub fn write_log(
    py: Python<'_>,
    path: PathBuf,
    markers: &Bound<'_, PyDict>,
    rig: Option<&Bound<'_, PyDict>>,
    compression: &str,
    metadata: Option<BTreeMap<String, String>>,
) -> PyResult<()> {
    let markers = markers_from_py(markers)?;
    let rig = opt_rig(rig)?;
    let options = LogWriteOptions {
        compression: self::compression(compression)?,
        ..Default::default()
    };
    detached_data(py, || {
        markers.validate("markers")?;
        dd_write_log(
            &path,
            &GeoswimLogOut {
                markers: &markers,
                states: &[],
                rig: rig.as_ref(),
                metadata: metadata.as_ref(),
            },
            &options,
        )
    })
}

/// `_geoswim.convert(...)`: `geoswim convert IN OUT.mcap` through the same
/// [`geoswim_datadriven::convert::convert`]; returns the CLI's `--json` summary as JSON text.
#[pyfunction]
#[pyo3(signature = (input, output, format=None, units=None, up="auto", rig=None, rig_path=None, compression="zstd", lenient=false))]
pub fn convert<'py>(
    py: Python<'py>,
    input: PathBuf,
    output: PathBuf,
    format: Option<String>,
    units: Option<String>,
    up: &str,
    rig: Option<&Bound<'py, PyDict>>,
    rig_path: Option<PathBuf>,
    compression: &str,
    lenient: bool,
) -> PyResult<String> {
    let compression = self::compression(compression)?;
    let up: UpAxis = up.parse().map_err(data_err)?;
    let rig_override = opt_rig(rig)?;
    let force_mcap = format.as_deref() == Some("mcap");
    let import = if force_mcap {
        ImportOptions::default()
    } else {
        import_options(format.as_deref(), units.as_deref(), lenient)?
    };
    detached_data(py, move || {
        let rig = match (&rig_path, rig_override) {
            (Some(p), _) => Some(Rig::from_toml_file(p)?),
            (None, r) => r,
        };
        let options = ConvertOptions {
            import,
            force_mcap,
            up,
            rig,
            compression,
        };
        let converted = dd_convert(&input, &output, &options)?;
        Ok(converted.summary(&input, &output).to_string())
    })
}

/// The dict of a cleaning report.
pub fn clean_report_to_py<'py>(py: Python<'py>, r: &CleanReport) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("axis_map", &r.axis_map)?;
    d.set_item("up_axis_source", &r.up_axis_source)?;
    d.set_item("planarity", r.planarity)?;
    d.set_item("duplicates_dropped", r.duplicates_dropped)?;
    d.set_item("reordered", r.reordered)?;
    d.set_item("filled", r.filled)?;
    d.set_item(
        "frame_flags",
        Array1::from_vec(r.frame_flags.clone()).into_pyarray(py),
    )?;
    d.set_item("warnings", r.warnings.clone())?;
    Ok(d)
}
