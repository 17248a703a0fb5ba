//! The marker rig: which markers sit on which actuator, and where (docs/interfaces.md §5).
//!
//! Stored in an MCAP log as the metadata record `geoswim.rig` (all values
//! strings; `actuators` is a JSON list), or given as a `--rig FILE.toml` with
//! the same fields.

use std::collections::BTreeMap;
use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Name of the MCAP metadata record that holds the rig.
pub const RIG_METADATA_NAME: &str = "geoswim.rig";

/// How shape is measured from the markers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ShapeModel {
    /// One constant-curvature arc per actuator, fitted through its markers.
    PiecewiseCircleFit,
    /// One straight link per actuator; shape = relative link angles.
    LinkAngles,
    /// One straight link per actuator; the joint angles projected by least squares onto
    /// the rig's curvature modes ([`RigModes`]); shape = the mode amplitudes
    /// ([`crate::modal`]). Frames the modes cannot represent are masked.
    LinkModes,
}

impl ShapeModel {
    /// The name used in files.
    pub fn as_str(self) -> &'static str {
        match self {
            ShapeModel::PiecewiseCircleFit => "piecewise-circle-fit",
            ShapeModel::LinkAngles => "link-angles",
            ShapeModel::LinkModes => "link-modes",
        }
    }

    /// The model of a name used in files.
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "piecewise-circle-fit" => Some(ShapeModel::PiecewiseCircleFit),
            "link-angles" => Some(ShapeModel::LinkAngles),
            "link-modes" => Some(ShapeModel::LinkModes),
            _ => None,
        }
    }

    /// Whether every actuator is a straight link.
    pub fn is_links(self) -> bool {
        matches!(self, ShapeModel::LinkAngles | ShapeModel::LinkModes)
    }
}

/// Default of [`RigModes::max_residual_rad`]: 0.1 rad RMS per joint.
pub const DEFAULT_MAX_MODE_RESIDUAL_RAD: f64 = 0.1;

fn default_max_residual() -> f64 {
    DEFAULT_MAX_MODE_RESIDUAL_RAD
}

/// The mode space of a `link-modes` rig: the curvature modes κᵢ(u) its robot is driven along
/// (the serpenoid, or any `modes` system's list), and how far a frame may leave them.
///
/// Joint j (between links j and j+1, tail first) turns by φⱼ = Σᵢ αᵢ Bⱼᵢ with
/// Bⱼᵢ = Kᵢ(mⱼ₊₁) − Kᵢ(mⱼ) = ∫ κᵢ over [mⱼ, mⱼ₊₁], mⱼ the midpoint of link j's extent
/// ([`crate::modal::ModeProjection`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RigModes {
    /// The modes, written as a system's `[curvature] type = "modes"` writes them
    /// (`{ type = "fourier", cos = [0, 1] }`, …); one per shape variable.
    pub curvature: Vec<geoswim_core::Mode>,
    /// Frames whose joint-angle residual after the projection, RMS over the joints, exceeds
    /// this many radians are excluded from every fit (default 0.1 rad ≈ 5.7°: several times
    /// the joint-angle noise of a marker noise of 1 mm on links of 5 cm).
    #[serde(default = "default_max_residual")]
    pub max_residual_rad: f64,
}

impl RigModes {
    /// The serpenoid modes κ₁ = cos 2πu, κ₂ = sin 2πu (the `serpenoid` system's).
    pub fn serpenoid() -> Self {
        RigModes {
            curvature: geoswim_core::ModalBasis::serpenoid().modes().to_vec(),
            max_residual_rad: DEFAULT_MAX_MODE_RESIDUAL_RAD,
        }
    }
}

/// One actuator (a segment of constant curvature, or a link) and its markers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Actuator {
    /// Actuator name, e.g. `a1`.
    pub name: String,
    /// Marker labels on this actuator, tail first.
    pub markers: Vec<String>,
    /// Reference arc-length position of each marker on the backbone, body lengths, s ∈ [−1/2, 1/2].
    pub marker_s: Vec<f64>,
    /// The actuator's reference extent [u₀, u₁] on the backbone, body lengths (where its
    /// curvature, or its link, begins and ends). Optional: without it the boundaries lie midway
    /// between neighbouring actuators' outer markers. The extent is the robot's, not the
    /// markers': give it when the markers do not sit symmetrically about the boundaries (the
    /// rig self-calibration writes it, so moving markers cannot move a boundary). Either every
    /// actuator has one or none does; they tile [−½, ½] and hold their markers.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub extent: Option<[f64; 2]>,
}

/// The rig of a recording.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Rig {
    /// Format version, `"1"`. A rig TOML file may write it `version = 1` (an integer,
    /// as system and gait files do) or `version = "1"`.
    #[serde(deserialize_with = "version_string")]
    pub version: String,
    /// How shape is measured.
    pub shape_model: ShapeModel,
    /// Reference body length in metres.
    pub body_length_m: f64,
    /// Actuators, tail first.
    pub actuators: Vec<Actuator>,
    /// The mode space (`link-modes` only; absent for the other models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub modes: Option<RigModes>,
}

/// Reads `version` as a string or a whole number (`1` and `"1"` are the same version).
fn version_string<'de, D: serde::Deserializer<'de>>(d: D) -> std::result::Result<String, D::Error> {
    #[derive(Deserialize)]
    #[serde(untagged)]
    enum Version {
        Int(i64),
        Text(String),
    }
    Ok(match Version::deserialize(d)? {
        Version::Int(v) => v.to_string(),
        Version::Text(s) => s,
    })
}

impl Rig {
    /// Check the rig: version 1, positive length, ≥ 1 actuator, ≥ 2 markers
    /// each (3 for circle fits), `marker_s` of the same length, increasing, inside [−1/2, 1/2],
    /// and marker names unique.
    pub fn validate(&self, origin: &str) -> Result<()> {
        let err = |field: &str, message: String| Error::Rig {
            origin: origin.to_string(),
            field: field.to_string(),
            message,
        };
        if self.version != "1" {
            return Err(err(
                "version",
                format!(
                    "'{}' is not supported (this geoswim reads \"1\")",
                    self.version
                ),
            ));
        }
        if !(self.body_length_m.is_finite() && self.body_length_m > 0.0) {
            return Err(err(
                "body_length_m",
                format!(
                    "must be a positive length in metres, got {}",
                    self.body_length_m
                ),
            ));
        }
        if self.actuators.is_empty() {
            return Err(err("actuators", "the list is empty".into()));
        }
        let min_markers = match self.shape_model {
            ShapeModel::PiecewiseCircleFit => 3,
            ShapeModel::LinkAngles | ShapeModel::LinkModes => 2,
        };
        match (&self.modes, self.shape_model) {
            (None, ShapeModel::LinkModes) => {
                return Err(err(
                    "modes",
                    "link-modes needs the mode space: a [modes] table with its curvature list"
                        .into(),
                ));
            }
            (Some(_), ShapeModel::PiecewiseCircleFit | ShapeModel::LinkAngles) => {
                return Err(err(
                    "modes",
                    format!(
                        "only link-modes rigs have modes (this one is {})",
                        self.shape_model.as_str()
                    ),
                ));
            }
            (Some(modes), ShapeModel::LinkModes) => {
                if !(modes.max_residual_rad.is_finite() && modes.max_residual_rad > 0.0) {
                    return Err(err(
                        "modes.max_residual_rad",
                        format!("must be a positive angle, got {}", modes.max_residual_rad),
                    ));
                }
                for (i, m) in modes.curvature.iter().enumerate() {
                    geoswim_core::ModalBasis::new(vec![m.clone()])
                        .map_err(|e| err(&format!("modes.curvature[{i}]"), e.to_string()))?;
                }
                let joints = self.actuators.len().saturating_sub(1);
                if modes.curvature.is_empty() || modes.curvature.len() > joints {
                    return Err(err(
                        "modes.curvature",
                        format!(
                            "{} modes for {joints} joints: a projection needs 1 to {joints} modes",
                            modes.curvature.len()
                        ),
                    ));
                }
            }
            (None, _) => {}
        }
        let mut names = std::collections::BTreeSet::new();
        for (i, a) in self.actuators.iter().enumerate() {
            let field = format!("actuators[{i}] ({})", a.name);
            if a.markers.len() < min_markers {
                return Err(err(
                    &format!("{field}.markers"),
                    format!(
                        "{} markers; {} needs at least {min_markers}",
                        a.markers.len(),
                        self.shape_model.as_str()
                    ),
                ));
            }
            if a.marker_s.len() != a.markers.len() {
                return Err(err(
                    &format!("{field}.marker_s"),
                    format!(
                        "{} positions for {} markers",
                        a.marker_s.len(),
                        a.markers.len()
                    ),
                ));
            }
            for w in a.marker_s.windows(2) {
                if w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater) {
                    return Err(err(
                        &format!("{field}.marker_s"),
                        format!("must increase tail to head, got {:?}", a.marker_s),
                    ));
                }
            }
            if a.marker_s
                .iter()
                .any(|s| !(s.is_finite() && (-0.5..=0.5).contains(s)))
            {
                return Err(err(
                    &format!("{field}.marker_s"),
                    format!("positions must lie in [-0.5, 0.5], got {:?}", a.marker_s),
                ));
            }
            if let Some([lo, hi]) = a.extent {
                let inside = a.marker_s.iter().all(|s| (lo..=hi).contains(s));
                if !(lo.is_finite() && hi.is_finite() && lo < hi && inside) {
                    return Err(err(
                        &format!("{field}.extent"),
                        format!(
                            "must be [lo, hi] with lo < hi holding the actuator's markers {:?}, got [{lo}, {hi}]",
                            a.marker_s
                        ),
                    ));
                }
            }
            for m in &a.markers {
                if !names.insert(m.clone()) {
                    return Err(err(
                        &format!("{field}.markers"),
                        format!("marker '{m}' is listed twice"),
                    ));
                }
            }
        }
        let given = self.actuators.iter().filter(|a| a.extent.is_some()).count();
        if given > 0 {
            if given < self.actuators.len() {
                return Err(err(
                    "actuators.extent",
                    format!(
                        "{given} of {} actuators give an extent: give it for every actuator or for none",
                        self.actuators.len()
                    ),
                ));
            }
            let ext: Vec<[f64; 2]> = self.actuators.iter().filter_map(|a| a.extent).collect();
            let tiles = (ext[0][0] + 0.5).abs() < 1e-9
                && (ext[ext.len() - 1][1] - 0.5).abs() < 1e-9
                && ext.windows(2).all(|w| (w[0][1] - w[1][0]).abs() < 1e-9);
            if !tiles {
                return Err(err(
                    "actuators.extent",
                    format!("the extents must tile [-0.5, 0.5] tail to head, got {ext:?}"),
                ));
            }
        }
        Ok(())
    }

    /// All marker labels, actuator by actuator.
    pub fn marker_labels(&self) -> Vec<String> {
        self.actuators
            .iter()
            .flat_map(|a| a.markers.iter().cloned())
            .collect()
    }

    /// Number of shape variables the rig measures: one curvature per actuator,
    /// or one angle per joint (actuators − 1) for link chains.
    pub fn n_shape(&self) -> usize {
        match self.shape_model {
            ShapeModel::PiecewiseCircleFit => self.actuators.len(),
            ShapeModel::LinkAngles => self.actuators.len().saturating_sub(1),
            ShapeModel::LinkModes => self.modes.as_ref().map_or(0, |m| m.curvature.len()),
        }
    }

    /// The reference extent [u₀, u₁] of each actuator on the backbone, body lengths: the
    /// actuators' own `extent` when the rig gives them; otherwise boundaries midway between
    /// neighbouring actuators' outer markers, the ends at ±½.
    pub fn actuator_extents(&self) -> Vec<(f64, f64)> {
        if let Some(ext) = self
            .actuators
            .iter()
            .map(|a| a.extent.map(|[lo, hi]| (lo, hi)))
            .collect::<Option<Vec<_>>>()
        {
            return ext;
        }
        let n = self.actuators.len();
        (0..n)
            .map(|i| {
                let first = |k: usize| self.actuators[k].marker_s[0];
                let last =
                    |k: usize| self.actuators[k].marker_s[self.actuators[k].marker_s.len() - 1];
                let lo = if i == 0 {
                    -0.5
                } else {
                    0.5 * (last(i - 1) + first(i))
                };
                let hi = if i + 1 == n {
                    0.5
                } else {
                    0.5 * (last(i) + first(i + 1))
                };
                (lo, hi)
            })
            .collect()
    }

    /// The `geoswim.rig` metadata map (all values strings).
    pub fn to_metadata(&self) -> BTreeMap<String, String> {
        let mut m = BTreeMap::new();
        m.insert("version".into(), self.version.clone());
        m.insert("shape_model".into(), self.shape_model.as_str().into());
        m.insert("body_length_m".into(), format!("{}", self.body_length_m));
        m.insert(
            "actuators".into(),
            serde_json::to_string(&self.actuators).unwrap_or_else(|_| "[]".into()),
        );
        if let Some(modes) = &self.modes {
            m.insert(
                "modes".into(),
                serde_json::to_string(modes).unwrap_or_else(|_| "{}".into()),
            );
        }
        m
    }

    /// Read the `geoswim.rig` metadata map; unknown keys are errors.
    pub fn from_metadata(map: &BTreeMap<String, String>) -> Result<Self> {
        let origin = format!("metadata record {RIG_METADATA_NAME}");
        let err = |field: &str, message: String| Error::Rig {
            origin: origin.clone(),
            field: field.to_string(),
            message,
        };
        for k in map.keys() {
            if ![
                "version",
                "shape_model",
                "body_length_m",
                "actuators",
                "modes",
            ]
            .contains(&k.as_str())
            {
                return Err(err(
                    k,
                    "unknown key (known: version, shape_model, body_length_m, actuators, modes)"
                        .into(),
                ));
            }
        }
        let get = |k: &str| map.get(k).ok_or_else(|| err(k, "missing".into()));
        let name = get("shape_model")?;
        let shape_model = ShapeModel::from_name(name).ok_or_else(|| {
            err(
                "shape_model",
                format!("'{name}' is not piecewise-circle-fit, link-angles or link-modes"),
            )
        })?;
        let modes = match map.get("modes") {
            Some(text) => Some(
                serde_json::from_str::<RigModes>(text)
                    .map_err(|e| err("modes", format!("not a JSON mode space: {e}")))?,
            ),
            None => None,
        };
        let body_length_m = get("body_length_m")?
            .trim()
            .parse::<f64>()
            .map_err(|e| err("body_length_m", format!("not a number: {e}")))?;
        let actuators: Vec<Actuator> = serde_json::from_str(get("actuators")?)
            .map_err(|e| err("actuators", format!("not a JSON list of actuators: {e}")))?;
        let rig = Rig {
            version: get("version")?.clone(),
            shape_model,
            body_length_m,
            actuators,
            modes,
        };
        rig.validate(&origin)?;
        Ok(rig)
    }

    /// Read a rig TOML file (the same fields; unknown keys are errors).
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let rig: Rig = toml::from_str(&text).map_err(|e| Error::Rig {
            origin: path.display().to_string(),
            field: "(file)".into(),
            message: e.to_string(),
        })?;
        rig.validate(&path.display().to_string())?;
        Ok(rig)
    }

    /// The rig of docs/interfaces.md §5 for an `n`-actuator piecewise snake: equal actuators
    /// tail to head, three markers each at 1/10, 1/2 and 9/10 of the actuator.
    pub fn piecewise_default(n_actuators: usize, body_length_m: f64) -> Self {
        let w = 1.0 / n_actuators as f64;
        let actuators = (0..n_actuators)
            .map(|i| {
                let s0 = -0.5 + i as f64 * w;
                let name = format!("a{}", i + 1);
                Actuator {
                    markers: (0..3).map(|k| format!("{name}:{k}")).collect(),
                    marker_s: [0.1, 0.5, 0.9].iter().map(|f| s0 + f * w).collect(),
                    extent: None,
                    name,
                }
            })
            .collect();
        Rig {
            version: "1".into(),
            shape_model: ShapeModel::PiecewiseCircleFit,
            body_length_m,
            actuators,
            modes: None,
        }
    }

    /// A `link-modes` rig of `n_links` equal links (the CMU modular snake's servos), two markers
    /// per link at 1/4 and 3/4 of it (on stilts: the height is the recording's), measured in
    /// the mode space `modes`. Link i's markers are `l{i+1}:0`, `l{i+1}:1`.
    pub fn link_modes(n_links: usize, body_length_m: f64, modes: RigModes) -> Self {
        let w = 1.0 / n_links as f64;
        let actuators = (0..n_links)
            .map(|i| {
                let s0 = -0.5 + i as f64 * w;
                let name = format!("l{}", i + 1);
                Actuator {
                    markers: (0..2).map(|k| format!("{name}:{k}")).collect(),
                    marker_s: [0.25, 0.75].iter().map(|f| s0 + f * w).collect(),
                    extent: None,
                    name,
                }
            })
            .collect();
        Rig {
            version: "1".into(),
            shape_model: ShapeModel::LinkModes,
            body_length_m,
            actuators,
            modes: Some(modes),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_round_trip_and_interfaces_example() {
        let rig = Rig::piecewise_default(2, 0.22);
        rig.validate("test").expect("valid");
        for (s, e) in rig.actuators[0].marker_s.iter().zip([-0.45, -0.25, -0.05]) {
            assert!((s - e).abs() < 1e-15, "{s} vs {e}");
        }
        let back = Rig::from_metadata(&rig.to_metadata()).expect("reads back");
        assert_eq!(back, rig);
    }

    #[test]
    fn toml_version_is_an_integer_or_a_string() {
        let body = "shape_model = \"piecewise-circle-fit\"\nbody_length_m = 0.22\n\
                    [[actuators]]\nname = \"a1\"\nmarkers = [\"a\", \"b\", \"c\"]\n\
                    marker_s = [-0.4, 0.0, 0.4]\n";
        let dir = std::env::temp_dir().join(format!("geoswim-rig-version-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("tmp");
        for (version, ok) in [("1", true), ("\"1\"", true), ("2", false), ("1.5", false)] {
            let p = dir.join("rig.toml");
            std::fs::write(&p, format!("version = {version}\n{body}")).expect("write");
            let r = Rig::from_toml_file(&p);
            assert_eq!(r.is_ok(), ok, "version = {version}: {r:?}");
            if let Ok(r) = r {
                assert_eq!(r.version, "1");
            }
        }
        std::fs::remove_dir_all(&dir).ok();
    }

    #[test]
    fn bad_rigs_name_the_field() {
        let mut m = Rig::piecewise_default(2, 0.22).to_metadata();
        m.insert("body_lenght_m".into(), "0.2".into());
        let e = Rig::from_metadata(&m).expect_err("typo").to_string();
        assert!(e.contains("body_lenght_m"), "{e}");
        let mut rig = Rig::piecewise_default(2, 0.22);
        rig.actuators[1].marker_s.pop();
        let e = rig.validate("x").expect_err("short").to_string();
        assert!(e.contains("actuators[1] (a2).marker_s"), "{e}");
        let mut rig = Rig::piecewise_default(2, 0.22);
        rig.actuators[1].markers[0] = "a1:0".into();
        assert!(
            rig.validate("x")
                .expect_err("dup")
                .to_string()
                .contains("listed twice")
        );
    }

    #[test]
    fn extents_are_all_or_none_tile_the_body_and_hold_their_markers() {
        let mut rig = Rig::piecewise_default(2, 0.22);
        let near = |got: Vec<(f64, f64)>, want: [(f64, f64); 2]| {
            got.iter()
                .zip(want)
                .all(|(a, b)| (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12)
        };
        assert!(near(rig.actuator_extents(), [(-0.5, 0.0), (0.0, 0.5)]));
        // markers off-centre move the midpoint rule's boundary, not a given extent
        rig.actuators[1].marker_s[0] = 0.01;
        assert!((rig.actuator_extents()[0].1 + 0.02).abs() < 1e-12);
        rig.actuators[0].extent = Some([-0.5, 0.0]);
        let e = rig.validate("x").expect_err("one of two").to_string();
        assert!(
            e.contains("actuators.extent") && e.contains("1 of 2"),
            "{e}"
        );
        rig.actuators[1].extent = Some([0.0, 0.5]);
        rig.validate("x").expect("valid");
        assert_eq!(rig.actuator_extents(), vec![(-0.5, 0.0), (0.0, 0.5)]);
        assert!(near(rig.actuator_extents(), [(-0.5, 0.0), (0.0, 0.5)]));
        let back = Rig::from_metadata(&rig.to_metadata()).expect("reads back");
        assert_eq!(back, rig);
        rig.actuators[1].extent = Some([0.1, 0.5]);
        let e = rig.validate("x").expect_err("gap").to_string();
        assert!(
            e.contains("actuators[1] (a2).extent"),
            "a marker outside: {e}"
        );
        rig.actuators[0].extent = Some([-0.5, 0.02]);
        rig.actuators[1].extent = Some([0.02, 0.5]);
        let e = rig.validate("x").expect_err("marker outside").to_string();
        assert!(e.contains("extent"), "{e}");
        rig.actuators[0].extent = Some([-0.5, -0.01]);
        rig.actuators[1].extent = Some([0.0, 0.5]);
        let e = rig.validate("x").expect_err("does not tile").to_string();
        assert!(e.contains("tile"), "{e}");
    }
}
