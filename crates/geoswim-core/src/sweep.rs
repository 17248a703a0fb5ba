//! The extensibility study of thesis §3.3–3.4: how the most efficient gait of a
//! swimmer changes as its body stretches with curvature.
//!
//! For every curvature model × elongation kind the coefficient b of
//! λ = 1 + bκ² (`quadratic`) or λ = 1 + b|κ| (`absolute`) runs from 0 to
//! `b_max`. At each b the minimum-perturbation coordinates of the system are
//! solved on its preset window and the gait of maximum efficiency along the
//! chosen direction is found, seeded from the optimum at the previous b (the
//! first b from the optimiser's default seed). Each extensible system is paired
//! with its *RMS-length inextensible twin*: the same curvature model without
//! elongation and with body length L_rms = √(⟨L(α(t))²⟩), the mean taken over
//! one period of the extensible system's optimal gait, optimised the same way
//! (seeded from the previous twin's optimum). The twin separates the effect of
//! a longer body from that of a body whose length changes along the gait.
//!
//! The shape window (the square of the optimal coordinates' finite elements
//! and of the optimiser's amplitude bound) is chosen by [`SweepWindow`]: each
//! preset's own window (default), the thesis's sysplotter windows, which grow
//! with b, or one fixed window. The twin of a row uses the row's window.
//!
//! ```toml
//! version = 1
//! systems = ["piecewise", "serpenoid"]
//! elongations = ["quadratic", "absolute"]
//! steps = 20          # values of b from 0 to b_max inclusive
//! coords_nodes = 31
//! direction = "x"
//! order = 4
//! window = "preset"   # or "thesis", or [lo, hi]
//! [b_max]
//! quadratic = 0.101
//! absolute = 0.318
//! ```

use std::fmt;
use std::str::FromStr;
use std::sync::atomic::{AtomicU64, Ordering};

use rayon::prelude::*;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::elongation::Elongation;
use crate::error::{Error, Result};
use crate::gait::Gait;
use crate::observe::{Event, Flow, Observer, Watch};
use crate::optimal::OptimalCoordinates;
use crate::optimize::{Direction, GaitOptimizer, Objective, OptimizationStatus, OptimizeSettings};
use crate::report::Convention;
use crate::system::{System, SystemSpec};

/// Curvature models the sweep knows (preset names).
pub const SWEEP_SYSTEMS: [&str; 2] = ["piecewise", "serpenoid"];
/// Elongation kinds the sweep knows (the names of [`SweepElongation`]).
pub const SWEEP_ELONGATIONS: [&str; 2] = ["quadratic", "absolute"];

/// An elongation kind of the sweep: λ = 1 + bκ² or λ = 1 + b|κ|. Its text form
/// (`quadratic`, `absolute`) is parsed once, from the sweep file or Python, and written back
/// by its serialisation.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SweepElongation {
    /// λ = 1 + bκ² (thesis eq. 3.5).
    Quadratic,
    /// λ = 1 + b|κ| (thesis eq. 3.6).
    Absolute,
}

impl SweepElongation {
    /// `quadratic` or `absolute`.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Quadratic => "quadratic",
            Self::Absolute => "absolute",
        }
    }

    /// The elongation law of this kind at coefficient b.
    pub fn law(&self, b: f64) -> Elongation {
        match self {
            Self::Quadratic => Elongation::Quadratic { b },
            Self::Absolute => Elongation::Absolute { b },
        }
    }
}

impl fmt::Display for SweepElongation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// `quadratic` or `absolute`; other names are [`Error::InvalidParameter`] for the field
/// `elongations`, naming the known ones.
impl FromStr for SweepElongation {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        match s {
            "quadratic" => Ok(Self::Quadratic),
            "absolute" => Ok(Self::Absolute),
            _ => Err(Error::invalid(
                "elongations",
                format!(
                    "unknown name '{s}' (known: {})",
                    SWEEP_ELONGATIONS.join(", ")
                ),
            )),
        }
    }
}

impl Serialize for SweepElongation {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        serializer.serialize_str(self.name())
    }
}

impl<'de> Deserialize<'de> for SweepElongation {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        let name = String::deserialize(deserializer)?;
        name.parse().map_err(serde::de::Error::custom)
    }
}

/// Phases at which the extensible system's optimal gait is sampled for L_rms.
const LENGTH_SAMPLES: usize = 200;

fn default_version() -> u32 {
    1
}
fn default_systems() -> Vec<String> {
    SWEEP_SYSTEMS.iter().map(|s| s.to_string()).collect()
}
fn default_elongations() -> Vec<SweepElongation> {
    vec![SweepElongation::Quadratic, SweepElongation::Absolute]
}
fn default_steps() -> usize {
    20
}
fn default_coords_nodes() -> usize {
    31
}
fn default_direction() -> Direction {
    Direction::X
}
fn default_order() -> usize {
    4
}
fn default_b_quadratic() -> f64 {
    0.101
}
// The thesis's rounded value (λ ≈ 2 at |κ| = π), not 1/π exactly.
#[allow(clippy::approx_constant)]
fn default_b_absolute() -> f64 {
    0.318
}

/// The largest coefficient b of each elongation kind.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BMax {
    /// Largest b of λ = 1 + bκ² (default 0.101).
    #[serde(default = "default_b_quadratic")]
    pub quadratic: f64,
    /// Largest b of λ = 1 + b|κ| (default 0.318 ≈ 1/π: λ = 2 at |κ| = π).
    #[serde(default = "default_b_absolute")]
    pub absolute: f64,
}

impl Default for BMax {
    fn default() -> Self {
        Self {
            quadratic: default_b_quadratic(),
            absolute: default_b_absolute(),
        }
    }
}

/// The shape window of a sweep's optimisations: the same square
/// [lo, hi] × [lo, hi] for both shape variables (rad per body length).
///
/// In a sweep file `window = "preset"`, `window = "thesis"` or
/// `window = [lo, hi]`; on the command line `preset`, `thesis` or `LO,HI`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum SweepWindow {
    /// Each preset's own window (`piecewise` ±5, `serpenoid` ±12): the default.
    #[default]
    Preset,
    /// The windows of the thesis's sysplotter system files
    /// (`UserFiles/Remaley/Systems`): piecewise quadratic ±⌈30b + 12⌉, piecewise
    /// absolute ±⌈(6/0.318)b + 12⌉, serpenoid ±20 for every b.
    Thesis,
    /// One fixed window [lo, hi] for every system and b.
    Fixed {
        /// Lower edge.
        lo: f64,
        /// Upper edge.
        hi: f64,
    },
}

/// The thesis's largest b of `absolute` (its rounded 1/π), used in its window rule.
#[allow(clippy::approx_constant)]
const THESIS_B_ABSOLUTE: f64 = 0.318;

/// The window `±half_width` as `(lo, hi)`.
fn symmetric(half_width: f64) -> (f64, f64) {
    (-half_width, half_width)
}

impl SweepWindow {
    /// Checks a fixed window (finite, lo < hi), naming the field `window`.
    pub fn validate(&self) -> Result<()> {
        if let Self::Fixed { lo, hi } = *self {
            if !(lo.is_finite() && hi.is_finite()) {
                return Err(Error::invalid(
                    "window",
                    format!("edges must be finite, got [{lo}, {hi}]"),
                ));
            }
            if lo >= hi {
                return Err(Error::invalid(
                    "window",
                    format!("needs lo < hi, got [{lo}, {hi}]"),
                ));
            }
        }
        Ok(())
    }

    /// The window (lo, hi) of curvature model `system` (a preset name) with
    /// elongation `kind` at coefficient b:
    /// - `Preset`: the preset's `default_range`;
    /// - `Thesis`: piecewise quadratic ±⌈30b + 12⌉, piecewise absolute
    ///   ±⌈(6/0.318)b + 12⌉ (0.318 the thesis's b_max, also when `b_max` is
    ///   changed), serpenoid ±20;
    /// - `Fixed`: (lo, hi).
    pub fn range(&self, system: &str, kind: SweepElongation, b: f64) -> Result<(f64, f64)> {
        match *self {
            Self::Preset => {
                let preset = System::preset(system)?;
                Ok(preset.default_range()[0])
            }
            Self::Thesis => match (system, kind) {
                ("piecewise", SweepElongation::Quadratic) => {
                    Ok(symmetric((30.0 * b + 12.0).ceil()))
                }
                ("piecewise", SweepElongation::Absolute) => {
                    Ok(symmetric((6.0 / THESIS_B_ABSOLUTE * b + 12.0).ceil()))
                }
                ("serpenoid", _) => Ok(symmetric(20.0)),
                _ => Err(Error::invalid(
                    "window",
                    format!(
                        "the thesis has no window for system '{system}' with elongation '{kind}'"
                    ),
                )),
            },
            Self::Fixed { lo, hi } => Ok((lo, hi)),
        }
    }
}

impl fmt::Display for SweepWindow {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Preset => f.write_str("preset"),
            Self::Thesis => f.write_str("thesis"),
            Self::Fixed { lo, hi } => write!(f, "{lo},{hi}"),
        }
    }
}

/// Parses `preset`, `thesis` or `LO,HI` (the command line's form); the result
/// is validated.
impl FromStr for SweepWindow {
    type Err = Error;

    fn from_str(s: &str) -> Result<Self> {
        let window = match s.trim() {
            "preset" => Self::Preset,
            "thesis" => Self::Thesis,
            other => {
                let bad = || {
                    Error::invalid(
                        "window",
                        format!("expected preset, thesis or LO,HI (e.g. -16,16), got '{other}'"),
                    )
                };
                let (lo, hi) = other.split_once(',').ok_or_else(bad)?;
                let number = |v: &str| v.trim().parse::<f64>().map_err(|_| bad());
                Self::Fixed {
                    lo: number(lo)?,
                    hi: number(hi)?,
                }
            }
        };
        window.validate()?;
        Ok(window)
    }
}

impl Serialize for SweepWindow {
    fn serialize<S: Serializer>(&self, serializer: S) -> std::result::Result<S::Ok, S::Error> {
        match *self {
            Self::Preset => serializer.serialize_str("preset"),
            Self::Thesis => serializer.serialize_str("thesis"),
            Self::Fixed { lo, hi } => [lo, hi].serialize(serializer),
        }
    }
}

/// `"preset"`, `"thesis"` or `[lo, hi]`; other strings and arrays of another
/// length are errors naming `window` (lo < hi is checked by [`SweepWindow::validate`]).
impl<'de> Deserialize<'de> for SweepWindow {
    fn deserialize<D: Deserializer<'de>>(deserializer: D) -> std::result::Result<Self, D::Error> {
        struct Visitor;
        impl<'de> serde::de::Visitor<'de> for Visitor {
            type Value = SweepWindow;

            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("window = \"preset\", \"thesis\" or [lo, hi]")
            }

            fn visit_str<E: serde::de::Error>(
                self,
                v: &str,
            ) -> std::result::Result<Self::Value, E> {
                match v {
                    "preset" => Ok(SweepWindow::Preset),
                    "thesis" => Ok(SweepWindow::Thesis),
                    _ => Err(E::custom(format!(
                        "window: unknown name '{v}' (expected \"preset\", \"thesis\" or [lo, hi])"
                    ))),
                }
            }

            fn visit_seq<A: serde::de::SeqAccess<'de>>(
                self,
                mut seq: A,
            ) -> std::result::Result<Self::Value, A::Error> {
                let mut edges = Vec::new();
                while let Some(v) = seq.next_element::<f64>()? {
                    edges.push(v);
                }
                match edges[..] {
                    [lo, hi] => Ok(SweepWindow::Fixed { lo, hi }),
                    _ => Err(serde::de::Error::custom(format!(
                        "window: [lo, hi] needs 2 numbers, got {}",
                        edges.len()
                    ))),
                }
            }
        }
        deserializer.deserialize_any(Visitor)
    }
}

/// A sweep file (`version = 1`, unknown keys refused); every field has a default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepConfig {
    /// Format version; must be 1.
    #[serde(default = "default_version")]
    pub version: u32,
    /// Curvature models (preset names): `piecewise`, `serpenoid` (default both).
    #[serde(default = "default_systems")]
    pub systems: Vec<String>,
    /// Elongation kinds: `quadratic`, `absolute` (default both).
    #[serde(default = "default_elongations")]
    pub elongations: Vec<SweepElongation>,
    /// Largest b per kind.
    #[serde(default)]
    pub b_max: BMax,
    /// Number of b values, evenly spaced from 0 to `b_max` inclusive (default 20).
    #[serde(default = "default_steps")]
    pub steps: usize,
    /// Finite-element nodes per axis of the optimal coordinates (default 31).
    #[serde(default = "default_coords_nodes")]
    pub coords_nodes: usize,
    /// Direction of the efficiency that is maximised: `x`, `y` or `theta` (default `x`).
    #[serde(default = "default_direction")]
    pub direction: Direction,
    /// Fourier harmonics per shape variable of the gaits (default 4).
    #[serde(default = "default_order")]
    pub order: usize,
    /// Shape window of every optimisation (default `preset`).
    #[serde(default)]
    pub window: SweepWindow,
    /// Lateral:longitudinal drag ratio r of every system, extensible and twin
    /// (default: the presets' own, 2; the thesis's §3.1.2 millet bed is 1.8).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub drag_ratio: Option<f64>,
}

impl Default for SweepConfig {
    fn default() -> Self {
        Self {
            version: default_version(),
            systems: default_systems(),
            elongations: default_elongations(),
            b_max: BMax::default(),
            steps: default_steps(),
            coords_nodes: default_coords_nodes(),
            direction: default_direction(),
            order: default_order(),
            window: SweepWindow::default(),
            drag_ratio: None,
        }
    }
}

fn check_names<T: PartialEq + fmt::Display>(
    field: &str,
    names: &[T],
    known: &[&str],
) -> Result<()> {
    if names.is_empty() {
        return Err(Error::invalid(field, "must name at least one entry"));
    }
    for (i, n) in names.iter().enumerate() {
        if !known.contains(&n.to_string().as_str()) {
            return Err(Error::invalid(
                field,
                format!("unknown name '{n}' (known: {})", known.join(", ")),
            ));
        }
        if names[..i].contains(n) {
            return Err(Error::invalid(field, format!("'{n}' is given twice")));
        }
    }
    Ok(())
}

impl SweepConfig {
    /// Parses a sweep file's text; a parse error (unknown key, wrong type)
    /// is an [`Error::InvalidParameter`] for the field `sweep` whose message
    /// names the key. The result is validated.
    pub fn from_toml_str(text: &str) -> Result<Self> {
        let config: Self =
            toml::from_str(text).map_err(|e| Error::invalid("sweep", e.to_string()))?;
        config.validate()?;
        Ok(config)
    }

    /// Checks every field, naming the offending one.
    pub fn validate(&self) -> Result<()> {
        if self.version != 1 {
            return Err(Error::invalid(
                "version",
                format!(
                    "unsupported version {} (this geoswim reads version 1)",
                    self.version
                ),
            ));
        }
        check_names("systems", &self.systems, &SWEEP_SYSTEMS)?;
        check_names("elongations", &self.elongations, &SWEEP_ELONGATIONS)?;
        Error::check_positive("b_max.quadratic", self.b_max.quadratic)?;
        Error::check_positive("b_max.absolute", self.b_max.absolute)?;
        if !(1..=10_000).contains(&self.steps) {
            return Err(Error::invalid(
                "steps",
                format!("must be between 1 and 10000, got {}", self.steps),
            ));
        }
        if self.coords_nodes < 3 {
            return Err(Error::invalid(
                "coords_nodes",
                format!("need at least 3 nodes per axis, got {}", self.coords_nodes),
            ));
        }
        if let Some(r) = self.drag_ratio {
            Error::check_positive("drag_ratio", r)?;
        }
        self.window.validate()?;
        self.settings().validate()?;
        Ok(())
    }

    /// The optimiser settings of every optimisation: defaults with `order`.
    pub fn settings(&self) -> OptimizeSettings {
        OptimizeSettings {
            order: self.order,
            ..OptimizeSettings::default()
        }
    }

    /// The b values of an elongation kind: `steps` evenly spaced values from 0
    /// to its `b_max` inclusive (just 0 when `steps` is 1).
    pub fn b_values(&self, kind: SweepElongation) -> Vec<f64> {
        let b_max = match kind {
            SweepElongation::Quadratic => self.b_max.quadratic,
            SweepElongation::Absolute => self.b_max.absolute,
        };
        if self.steps <= 1 {
            return vec![0.0];
        }
        let n = self.steps - 1;
        (0..=n).map(|i| b_max * i as f64 / n as f64).collect()
    }

    /// The inextensible preset `name` with the sweep's `drag_ratio` (if set):
    /// the base of every system of its chain.
    pub fn base_spec(&self, name: &str) -> Result<SystemSpec> {
        let mut spec = SystemSpec::preset(name)?;
        if let Some(r) = self.drag_ratio {
            spec.drag_ratio = r;
        }
        Ok(spec)
    }

    /// Number of gait optimisations a sweep runs (two per row: system and twin).
    pub fn optimisation_count(&self) -> usize {
        2 * self.systems.len() * self.elongations.len() * self.steps
    }
}

/// The optimum of one system at one b (its serialisation is the JSON object of an optimum in
/// `sweep.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepOptimum {
    /// Displacement along the direction in optimal coordinates (exact simulation).
    pub displacement: f64,
    /// Metric cost ∫ √(α̇ᵀ M α̇) dt.
    pub cost: f64,
    /// Efficiency along the direction: displacement / cost.
    pub efficiency: f64,
    /// How the optimisation ended.
    pub status: OptimizationStatus,
    /// Trust-region iterations taken.
    pub iterations: usize,
    /// The optimal gait.
    pub gait: Gait,
}

/// The RMS-length inextensible twin of a row (`"twin"` in `sweep.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepTwin {
    /// L_rms = √(⟨L(α(t))²⟩) over the extensible optimum's period: the twin's body length.
    pub length_rms: f64,
    /// The optimum of the inextensible twin of length `length_rms`.
    pub optimum: SweepOptimum,
}

/// One row of a sweep: an extensible system at one b and its RMS-length twin (its
/// serialisation is a row of `sweep.json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepRow {
    /// Curvature model (preset name).
    pub system: String,
    /// Elongation kind.
    pub elongation: SweepElongation,
    /// Coefficient b of the elongation law.
    pub b: f64,
    /// Shape window (lo, hi) of both optimisations of the row (and of its
    /// optimal coordinates), from [`SweepConfig::window`].
    pub window: (f64, f64),
    /// The extensible system's optimum.
    pub extensible: SweepOptimum,
    /// The RMS-length twin: its length and optimum.
    pub twin: SweepTwin,
    /// Drag ratio r of both systems of the row ([`SweepConfig::drag_ratio`],
    /// else the preset's; in `sweep.json` only through `config`).
    #[serde(skip)]
    pub drag_ratio: f64,
}

impl SweepRow {
    /// The preset of this row with its drag ratio.
    fn base_spec(&self) -> Result<SystemSpec> {
        let mut spec = SystemSpec::preset(&self.system)?;
        spec.drag_ratio = self.drag_ratio;
        Ok(spec)
    }

    /// The extensible system of this row: the `system` preset with the row's
    /// drag ratio and elongation kind at coefficient `b`.
    pub fn extensible_system(&self) -> Result<System> {
        extensible_system(&self.base_spec()?, self.elongation, self.b)
    }

    /// The RMS-length twin of this row: the inextensible `system` preset with
    /// the row's drag ratio and body length `twin.length_rms`.
    pub fn twin_system(&self) -> Result<System> {
        let mut spec = self.base_spec()?;
        spec.length = self.twin.length_rms;
        System::new(spec)
    }
}

/// The result of [`run_sweep`]: the configuration and its rows, ordered by
/// system, then elongation kind (both in the configuration's order), then b
/// increasing. Its serialisation is `sweep.json` (`geoswim sweep --json`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SweepTable {
    /// The configuration that was run.
    pub config: SweepConfig,
    /// ξ = −A(α) α̇ ([`crate::report::CONVENTION`]).
    pub convention: Convention,
    /// The rows.
    pub rows: Vec<SweepRow>,
}

/// L_rms = √(mean over `LENGTH_SAMPLES` phases of L(α(t))²), the RMS total
/// length of `system` along `gait`.
pub fn rms_length(system: &System, gait: &Gait) -> Result<f64> {
    let mut sum = 0.0;
    for k in 0..LENGTH_SAMPLES {
        let t = k as f64 / LENGTH_SAMPLES as f64;
        let (alpha, _) = gait.sample(t);
        let l = system.total_length(&alpha).map_err(|e| Error::AlongGait {
            t,
            source: Box::new(e),
        })?;
        sum += l * l;
    }
    Ok((sum / LENGTH_SAMPLES as f64).sqrt())
}

fn optimise(
    system: &System,
    window: (f64, f64),
    config: &SweepConfig,
    seed: Option<&Gait>,
    settings: &OptimizeSettings,
    watch: &Watch<'_>,
) -> Result<SweepOptimum> {
    watch.check()?;
    let ranges = vec![window; system.n_shapes()];
    let coords = OptimalCoordinates::new(system, config.coords_nodes, &ranges)?;
    // each iteration of the optimisation asks the sweep's observer whether to go on
    let inner = |_: Event<'_>| {
        if watch.poll().is_err() {
            Flow::Stop
        } else {
            Flow::Continue
        }
    };
    let result = GaitOptimizer::new(&coords, Objective::Efficiency, config.direction, settings)?
        .run_observed(seed, &inner)?;
    watch.tick()?;
    let d = result.direction.index();
    Ok(SweepOptimum {
        displacement: result.displacement_optimal[d],
        cost: result.cost,
        efficiency: result.efficiency[d],
        status: result.status,
        iterations: result.iterations,
        gait: result.gait,
    })
}

fn context(name: &str, kind: SweepElongation, b: f64, what: &str, e: Error) -> Error {
    if matches!(e, Error::Cancelled) {
        return e;
    }
    Error::invalid(
        format!("sweep (system '{name}', elongation {kind}, b = {b})"),
        format!("{what}: {e}"),
    )
}

/// The system of curvature model `base` with elongation `kind` at coefficient b.
fn extensible_system(base: &SystemSpec, kind: SweepElongation, b: f64) -> Result<System> {
    let mut spec = base.clone();
    spec.elongation = kind.law(b);
    System::new(spec)
}

/// The extensible optimum at b, the system it belongs to and its window.
type Extensible = (System, SweepOptimum, (f64, f64));

/// The RMS-length twin of the extensible optimum `ext` at b, seeded from the
/// previous twin's optimum.
fn twin_of(
    base: &SystemSpec,
    ext: &Extensible,
    seed: Option<&Gait>,
    config: &SweepConfig,
    settings: &OptimizeSettings,
    watch: &Watch<'_>,
) -> Result<SweepTwin> {
    let twin_length = rms_length(&ext.0, &ext.1.gait)?;
    let mut twin_spec = base.clone();
    twin_spec.length = twin_length;
    let twin_system = System::new(twin_spec)?;
    let optimum = optimise(&twin_system, ext.2, config, seed, settings, watch)?;
    Ok(SweepTwin {
        length_rms: twin_length,
        optimum,
    })
}

/// One (system, kind) chain. The extensible optimum at bₖ₊₁ needs only the
/// one at bₖ (its seed), and the twin at bₖ needs the extensible optimum at
/// bₖ (its length) and the twin at bₖ₋₁ (its seed), so the twin of bₖ runs
/// concurrently with the extensible optimisation of bₖ₊₁ (`rayon::join`).
fn run_chain(
    config: &SweepConfig,
    name: &str,
    kind: SweepElongation,
    watch: &Watch<'_>,
) -> Result<Vec<SweepRow>> {
    let settings = config.settings();
    let base = config.base_spec(name)?;
    let bs = config.b_values(kind);
    let ext_at = |k: usize, seed: Option<&Gait>| -> Result<Extensible> {
        let b = bs[k];
        let system = extensible_system(&base, kind, b)
            .map_err(|e| context(name, kind, b, "building the system", e))?;
        let window = config
            .window
            .range(name, kind, b)
            .map_err(|e| context(name, kind, b, "the shape window", e))?;
        let optimum = optimise(&system, window, config, seed, &settings, watch)
            .map_err(|e| context(name, kind, b, "optimising the system", e))?;
        Ok((system, optimum, window))
    };
    let twin_at = |k: usize, ext: &Extensible, seed: Option<&Gait>| {
        twin_of(&base, ext, seed, config, &settings, watch)
            .map_err(|e| context(name, kind, bs[k], "the RMS-length twin", e))
    };
    let mut rows: Vec<SweepRow> = Vec::with_capacity(bs.len());
    let mut push = |k: usize, ext: Extensible, twin: SweepTwin| {
        rows.push(SweepRow {
            system: name.to_string(),
            elongation: kind,
            b: bs[k],
            window: ext.2,
            extensible: ext.1,
            twin,
            drag_ratio: base.drag_ratio,
        });
    };
    let mut current = ext_at(0, None)?;
    let mut twin_seed: Option<Gait> = None;
    for k in 0..bs.len() {
        let (next, twin) = if k + 1 < bs.len() {
            let (next, twin) = rayon::join(
                || ext_at(k + 1, Some(&current.1.gait)),
                || twin_at(k, &current, twin_seed.as_ref()),
            );
            (Some(next?), twin?)
        } else {
            (None, twin_at(k, &current, twin_seed.as_ref())?)
        };
        twin_seed = Some(twin.optimum.gait.clone());
        push(k, current, twin);
        match next {
            Some(n) => current = n,
            None => break,
        }
    }
    Ok(rows)
}

/// Runs the extensibility sweep of `config` (module docs). The (system, kind)
/// chains run in parallel with rayon; within a chain the b values run in
/// increasing order, each seeded from the previous optimum, and the twin of
/// each b runs alongside the optimisation of the next b. `progress` is
/// called once after every optimisation ([`SweepConfig::optimisation_count`]
/// calls in all). A failing optimisation aborts the sweep with an error naming
/// the system, kind and b; an optimisation that ends without converging is
/// recorded in the row's status.
pub fn run_sweep(config: &SweepConfig, progress: Option<&(dyn Fn() + Sync)>) -> Result<SweepTable> {
    // the callback sees each finished optimisation once, not the optimisers' polls
    let last = AtomicU64::new(0);
    let observer = |e: Event<'_>| {
        if let (Some(p), Event::Progress { done, .. }) = (progress, e)
            && last.fetch_max(done, Ordering::Relaxed) < done
        {
            p();
        }
        Flow::Continue
    };
    run_sweep_observed(config, &observer)
}

/// As [`run_sweep`], reporting to `observer`: [`Event::Progress`] { done: finished
/// optimisations, total: [`SweepConfig::optimisation_count`] } after every optimisation, and
/// the same event again at every iteration of an optimisation in hand (so a
/// [`Flow::Stop`] reaches it within one iteration). A stop ends the sweep with
/// [`Error::Cancelled`], never a partial table.
pub fn run_sweep_observed(config: &SweepConfig, observer: &dyn Observer) -> Result<SweepTable> {
    config.validate()?;
    let watch = Watch::new(observer, config.optimisation_count() as u64);
    let chains: Vec<(&str, SweepElongation)> = config
        .systems
        .iter()
        .flat_map(|s| config.elongations.iter().map(move |k| (s.as_str(), *k)))
        .collect();
    let results: Vec<Result<Vec<SweepRow>>> = chains
        .par_iter()
        .map(|(name, kind)| run_chain(config, name, *kind, &watch))
        .collect();
    let mut rows = Vec::with_capacity(config.steps * chains.len());
    for r in results {
        rows.extend(r?);
    }
    Ok(SweepTable {
        config: config.clone(),
        convention: Convention,
        rows,
    })
}
