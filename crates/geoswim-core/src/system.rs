//! Systems: a backbone, its elongation, its drag and its base frame, from a
//! preset or a versioned TOML file (`version = 1`, unknown keys refused).
//!
//! ```toml
//! version = 1
//! name = "soft_snake"
//! length = 1.0            # body length L (default 1)
//! drag_coefficient = 1.0  # c (default 1)
//! drag_ratio = 1.8        # r, lateral : longitudinal (default 2)
//! base_frame = "center"   # center | com-mean | tail | head (default center)
//! elongation = "quadratic:0.05"   # none | quadratic:B | absolute:B | { type = "tabulated", ... }
//! [curvature]
//! type = "piecewise"      # serpenoid | piecewise | links | purcell | modes
//! segments = 2
//! [grid]
//! range = [-5.0, 5.0]     # default shape range of every shape variable
//! [quadrature]
//! nodes = 14
//! panels_per_length = 8
//! ```

use std::f64::consts::PI;
use std::path::Path;
use std::sync::{Arc, OnceLock};

use nalgebra::{DMatrix, Matrix3xX};
use serde::{Deserialize, Serialize};

use crate::backbone::{BackboneModel, CoarseRules, Kinematics, NodeTable};
use crate::connection::{self, ConnectionPoint, Drag};
use crate::curvature::{CurvatureBasis, LinkChain, ModalBasis, Mode, PiecewiseConstant};
use crate::elongation::Elongation;
use crate::error::{Error, Result};
use crate::exact::ConnectionJet;
use crate::frame::BaseFrame;
use crate::quadrature::{GaussLegendre, QuadratureSettings};

/// The names of the presets.
pub const PRESETS: [&str; 3] = ["purcell", "serpenoid", "piecewise"];

/// The curvature model of a system file.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum CurvatureSpec {
    /// κ = α₁ cos 2πu + α₂ sin 2πu.
    Serpenoid {},
    /// Piecewise-constant curvature, `segments` equal segments or given `lengths`.
    Piecewise {
        /// Number of equal segments (default 2).
        #[serde(default)]
        segments: Option<usize>,
        /// Relative segment lengths, tail first (instead of `segments`).
        #[serde(default)]
        lengths: Option<Vec<f64>>,
    },
    /// A chain of rigid links with the given relative lengths, tail first.
    Links {
        /// Relative link lengths.
        lengths: Vec<f64>,
    },
    /// The Purcell swimmer: three equal links.
    Purcell {},
    /// User-given modes.
    Modes {
        /// One entry per shape variable.
        modes: Vec<Mode>,
    },
}

impl CurvatureSpec {
    fn build(&self) -> Result<Arc<dyn CurvatureBasis>> {
        Ok(match self {
            CurvatureSpec::Serpenoid {} => Arc::new(ModalBasis::serpenoid()),
            CurvatureSpec::Piecewise { segments, lengths } => match (segments, lengths) {
                (Some(_), Some(_)) => {
                    return Err(Error::invalid(
                        "curvature",
                        "give either 'segments' or 'lengths', not both",
                    ));
                }
                (_, Some(l)) => Arc::new(PiecewiseConstant::with_lengths(l)?),
                (s, None) => Arc::new(PiecewiseConstant::equal(s.unwrap_or(2))?),
            },
            CurvatureSpec::Links { lengths } => Arc::new(LinkChain::new(lengths)?),
            CurvatureSpec::Purcell {} => Arc::new(LinkChain::purcell()),
            CurvatureSpec::Modes { modes } => Arc::new(ModalBasis::new(modes.clone())?),
        })
    }

    fn default_range(&self) -> (f64, f64) {
        match self {
            CurvatureSpec::Serpenoid {} => (-12.0, 12.0),
            CurvatureSpec::Links { .. } | CurvatureSpec::Purcell {} => (-2.0 * PI, 2.0 * PI),
            CurvatureSpec::Piecewise { .. } | CurvatureSpec::Modes { .. } => (-5.0, 5.0),
        }
    }
}

/// The default shape-space window of a system.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GridSpec {
    /// [lo, hi] for every shape variable.
    pub range: [f64; 2],
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}
fn one() -> f64 {
    1.0
}
fn two() -> f64 {
    2.0
}

/// A system file, field for field. Defaults are those of the reference program.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SystemSpec {
    /// Format version; must be 1.
    pub version: u32,
    /// A name for outputs (default: the curvature type).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub name: Option<String>,
    /// The curvature model.
    pub curvature: CurvatureSpec,
    /// The stretch law (default `none`).
    #[serde(default)]
    pub elongation: Elongation,
    /// Body length L (default 1).
    #[serde(default = "one")]
    pub length: f64,
    /// Longitudinal drag coefficient c (default 1).
    #[serde(default = "one")]
    pub drag_coefficient: f64,
    /// Lateral : longitudinal drag ratio r (default 2).
    #[serde(default = "two")]
    pub drag_ratio: f64,
    /// Base frame (default `center`).
    #[serde(default)]
    pub base_frame: BaseFrame,
    /// Isotropic point drag at the head tip, c_head (docs/physics.md §6; default 0).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub head_drag: f64,
    /// Default shape window (default: by curvature type).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub grid: Option<GridSpec>,
    /// Quadrature resolution.
    #[serde(default)]
    pub quadrature: QuadratureSettings,
}

impl SystemSpec {
    /// The spec of a preset: `purcell`, `serpenoid` or `piecewise` (docs/physics.md §2).
    pub fn preset(name: &str) -> Result<Self> {
        let (curvature, base_frame) = match name {
            "purcell" => (CurvatureSpec::Purcell {}, BaseFrame::Center),
            "serpenoid" => (CurvatureSpec::Serpenoid {}, BaseFrame::ComMean),
            "piecewise" => (
                CurvatureSpec::Piecewise {
                    segments: Some(2),
                    lengths: None,
                },
                BaseFrame::Center,
            ),
            _ => {
                return Err(Error::UnknownPreset {
                    name: name.to_string(),
                    known: PRESETS.join(", "),
                });
            }
        };
        Ok(Self {
            version: 1,
            name: Some(name.to_string()),
            curvature,
            elongation: Elongation::None,
            length: 1.0,
            drag_coefficient: 1.0,
            drag_ratio: 2.0,
            base_frame,
            head_drag: 0.0,
            grid: None,
            quadrature: QuadratureSettings::default(),
        })
    }

    /// Parses a system file's text; `path` names the file in errors.
    pub fn from_toml_str(text: &str, path: &Path) -> Result<Self> {
        let spec: Self = toml::from_str(text).map_err(|e| Error::SystemFile {
            path: path.to_path_buf(),
            message: e.to_string(),
        })?;
        if spec.version != 1 {
            return Err(Error::SystemFile {
                path: path.to_path_buf(),
                message: format!(
                    "unsupported version {} (this geoswim reads version 1)",
                    spec.version
                ),
            });
        }
        Ok(spec)
    }

    /// Reads a system file.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|source| Error::Io {
            action: "cannot read system file",
            path: path.to_path_buf(),
            source,
        })?;
        Self::from_toml_str(&text, path)
    }

    /// The spec as a TOML document.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_else(|e| format!("# cannot serialise: {e}\n"))
    }

    /// Checks every parameter, naming the offending field.
    pub fn validate(&self) -> Result<()> {
        let positive = Error::check_positive;
        positive("length", self.length)?;
        positive("drag_coefficient", self.drag_coefficient)?;
        if !(self.drag_ratio.is_finite() && self.drag_ratio >= 0.0) {
            return Err(Error::invalid(
                "drag_ratio",
                format!("must be finite and non-negative, got {}", self.drag_ratio),
            ));
        }
        if !(self.head_drag.is_finite() && self.head_drag >= 0.0) {
            return Err(Error::invalid(
                "head_drag",
                format!("must be finite and non-negative, got {}", self.head_drag),
            ));
        }
        self.elongation.validate()?;
        self.quadrature.validate()?;
        if let Some(g) = &self.grid
            && !(g.range[0].is_finite() && g.range[1].is_finite() && g.range[0] < g.range[1])
        {
            return Err(Error::invalid(
                "grid.range",
                format!("need lo < hi, got {:?}", g.range),
            ));
        }
        let basis = self.curvature.build()?;
        if basis.is_rigid_links() && !self.elongation.is_none() {
            return Err(Error::invalid(
                "elongation",
                "a chain of rigid links cannot stretch; elongation needs a continuous curvature model",
            ));
        }
        Ok(())
    }
}

/// A drag-dominated swimmer, ready to evaluate.
#[derive(Debug, Clone)]
pub struct System {
    spec: SystemSpec,
    basis: Arc<dyn CurvatureBasis>,
    table: Arc<NodeTable>,
    coarse: Arc<OnceLock<CoarseRules>>,
}

/// Relative agreement (of A and M with the system's own rule) a coarser rule
/// must reach at every tested shape up to its curvature scale.
pub const COARSE_RULE_TOLERANCE: f64 = 1e-13;

/// The coarser rules tried, (Gauss nodes per panel, panels per unit length),
/// cheapest first: one panel per half body (two for the serpenoid's pieces
/// either side of its origin) with 8 to 26 nodes, then 14-node panels at 4
/// and 6 per length. Only those with fewer nodes than the system's own rule
/// (on the same pieces) are kept.
const COARSE_RULES: [(usize, usize); 12] = [
    (8, 2),
    (10, 2),
    (12, 2),
    (14, 2),
    (16, 2),
    (18, 2),
    (20, 2),
    (22, 2),
    (24, 2),
    (26, 2),
    (14, 4),
    (14, 6),
];

impl System {
    /// Builds a system from a validated spec.
    pub fn new(spec: SystemSpec) -> Result<Self> {
        spec.validate()?;
        let basis = spec.curvature.build()?;
        Self::with_basis(spec, basis)
    }

    /// A preset by name.
    pub fn preset(name: &str) -> Result<Self> {
        Self::new(SystemSpec::preset(name)?)
    }

    /// A system file.
    pub fn from_toml_file(path: &Path) -> Result<Self> {
        Self::new(SystemSpec::from_toml_file(path)?)
    }

    /// A system with a user-provided curvature basis (the spec's curvature is
    /// kept only as a description).
    pub fn with_basis(spec: SystemSpec, basis: Arc<dyn CurvatureBasis>) -> Result<Self> {
        spec.validate()?;
        let gauss = Arc::new(GaussLegendre::new(spec.quadrature.nodes));
        let table = Arc::new(NodeTable::new(basis.as_ref(), &[], &spec.quadrature, gauss));
        Ok(Self {
            spec,
            basis,
            table,
            coarse: Arc::default(),
        })
    }

    /// The definition.
    pub fn spec(&self) -> &SystemSpec {
        &self.spec
    }

    /// A copy with a changed definition (for overrides): `f` edits the spec.
    pub fn modified(&self, f: impl FnOnce(&mut SystemSpec)) -> Result<Self> {
        let mut spec = self.spec.clone();
        f(&mut spec);
        Self::new(spec)
    }

    /// The name used in outputs.
    pub fn name(&self) -> String {
        self.spec.name.clone().unwrap_or_else(|| {
            match &self.spec.curvature {
                CurvatureSpec::Serpenoid {} => "serpenoid",
                CurvatureSpec::Piecewise { .. } => "piecewise",
                CurvatureSpec::Links { .. } => "links",
                CurvatureSpec::Purcell {} => "purcell",
                CurvatureSpec::Modes { .. } => "modes",
            }
            .to_string()
        })
    }

    /// Number of shape variables m.
    pub fn n_shapes(&self) -> usize {
        self.basis.n_shapes()
    }

    /// The curvature basis.
    pub fn basis(&self) -> &dyn CurvatureBasis {
        self.basis.as_ref()
    }

    /// The default shape window, one (lo, hi) per shape variable.
    pub fn default_range(&self) -> Vec<(f64, f64)> {
        let r = match &self.spec.grid {
            Some(g) => (g.range[0], g.range[1]),
            None => self.spec.curvature.default_range(),
        };
        vec![r; self.n_shapes()]
    }

    /// Drag parameters.
    pub fn drag(&self) -> Drag {
        Drag {
            coefficient: self.spec.drag_coefficient,
            ratio: self.spec.drag_ratio,
            head: self.spec.head_drag,
        }
    }

    /// Shape planes across which A has a kink (from a kink of λ(κ)), as
    /// (shape index, value); derivatives there are taken one-sided.
    pub fn kink_planes(&self) -> Vec<(usize, f64)> {
        self.spec
            .elongation
            .kink_levels()
            .into_iter()
            .flat_map(|l| self.basis.kink_planes(l))
            .collect()
    }

    /// Checks a shape's length and finiteness.
    pub fn check_shape(&self, alpha: &[f64]) -> Result<()> {
        if alpha.len() != self.n_shapes() {
            return Err(Error::ShapeDimension {
                expected: self.n_shapes(),
                got: alpha.len(),
            });
        }
        if alpha.iter().any(|a| !a.is_finite()) {
            return Err(Error::NonFiniteShape {
                shape: alpha.to_vec(),
            });
        }
        Ok(())
    }

    fn model(&self) -> BackboneModel<'_> {
        BackboneModel {
            basis: self.basis.as_ref(),
            elongation: &self.spec.elongation,
            length: self.spec.length,
            static_table: &self.table,
            settings: &self.spec.quadrature,
            coarse: self.coarse.get_or_init(|| self.calibrate_coarse_rules()),
        }
    }

    /// The ladder of coarser rules and the curvature scale up to which each
    /// one passed the convergence test: at shapes s·d (directions d = ±eᵢ and
    /// the window's corner directions, scaled to κ̂(d) = 1; scales s from
    /// κ̂_window/8 to 2 κ̂_window in steps of 2^¼) A and M on the coarse rule
    /// agree with the system's own rule to [`COARSE_RULE_TOLERANCE`]
    /// (relative to max|A|, max|M| there). A level is trusted up to the last
    /// scale before its first failure. For smooth bases whose pieces do not
    /// move with α and for piecewise-constant curvature (smooth on each
    /// piece: θ linear, λ constant); rigid links (curvature in the joints)
    /// keep their rule, and beyond 2 κ̂_window the system's rule is used.
    fn calibrate_coarse_rules(&self) -> CoarseRules {
        let basis = self.basis.as_ref();
        let settings = &self.spec.quadrature;
        let none = CoarseRules::default();
        let moving =
            !basis.is_piecewise_constant() && !self.spec.elongation.kink_levels().is_empty();
        if basis.is_rigid_links() || moving {
            return none;
        }
        let m = self.n_shapes();
        let ladder = CoarseRules {
            m,
            modes: self.table.modes.clone(),
            levels: Vec::new(),
        };
        let range = self.default_range();
        // the largest κ̂ over the window's corners
        let window = (0..(1usize << m.min(12)))
            .map(|mask| {
                let corner: Vec<f64> = range
                    .iter()
                    .enumerate()
                    .map(|(i, (lo, hi))| if mask & (1 << i) != 0 { *lo } else { *hi })
                    .collect();
                ladder.scale(&corner)
            })
            .fold(0.0, f64::max);
        if !(window.is_finite() && window > 0.0) {
            return none;
        }
        let mut dirs: Vec<Vec<f64>> = Vec::new();
        for i in 0..m {
            for sign in [1.0, -1.0] {
                let mut d = vec![0.0; m];
                d[i] = sign;
                dirs.push(d);
            }
        }
        if m <= 4 {
            for mask in 0..(1usize << m) {
                dirs.push(
                    (0..m)
                        .map(|i| if mask & (1 << i) != 0 { -1.0 } else { 1.0 })
                        .collect(),
                );
            }
        }
        dirs.retain(|d| ladder.scale(d) > 0.0);
        for d in &mut dirs {
            let k = ladder.scale(d);
            d.iter_mut().for_each(|v| *v /= k);
        }
        let scales: Vec<f64> = (0..17)
            .map(|i| window / 8.0 * 2f64.powf(0.25 * i as f64))
            .collect();
        let gauss = self.table.rule.rule.clone();
        let drag = self.drag();
        let frame = self.spec.base_frame;
        let evaluate = |table: &NodeTable, alpha: &[f64]| -> Option<ConnectionPoint> {
            let model = BackboneModel {
                basis,
                elongation: &self.spec.elongation,
                length: self.spec.length,
                static_table: table,
                settings,
                coarse: &none,
            };
            let kin = model.kinematics(alpha).ok()?;
            connection::evaluate(&kin, &drag, frame.pose(&kin)).ok()
        };
        // the system's own rule at every test shape (None: not evaluable)
        let reference: Vec<Vec<Option<ConnectionPoint>>> = scales
            .iter()
            .map(|s| {
                dirs.iter()
                    .map(|d| {
                        let a: Vec<f64> = d.iter().map(|v| v * s).collect();
                        evaluate(&self.table, &a)
                    })
                    .collect()
            })
            .collect();
        let mut levels: Vec<(f64, NodeTable)> = Vec::new();
        let own_nodes = self.table.rule.len();
        let last_scale = scales[scales.len() - 1];
        for (q, p) in COARSE_RULES {
            let coarse_settings = QuadratureSettings {
                nodes: q,
                panels_per_length: p,
            };
            let rule = if q == gauss.len() {
                gauss.clone()
            } else {
                Arc::new(GaussLegendre::new(q))
            };
            let table = NodeTable::new(basis, &[], &coarse_settings, rule);
            if table.rule.len() >= own_nodes
                || levels
                    .last()
                    .is_some_and(|(_, t)| t.rule.len() >= table.rule.len())
            {
                continue;
            }
            let mut top = 0.0;
            'scales: for (s, refs) in scales.iter().zip(&reference) {
                for (d, r) in dirs.iter().zip(refs) {
                    let a: Vec<f64> = d.iter().map(|v| v * s).collect();
                    let (Some(r), Some(c)) = (r, evaluate(&table, &a)) else {
                        break 'scales;
                    };
                    let ea = (&c.connection - &r.connection).abs().max()
                        / r.connection.abs().max().max(f64::MIN_POSITIVE);
                    let em = (&c.metric - &r.metric).abs().max()
                        / r.metric.abs().max().max(f64::MIN_POSITIVE);
                    if !(ea <= COARSE_RULE_TOLERANCE && em <= COARSE_RULE_TOLERANCE) {
                        break 'scales;
                    }
                }
                top = *s;
            }
            // a level is worth keeping only if it reaches further than the
            // cheaper ones; once one covers every tested scale, stop
            if top > levels.last().map_or(0.0, |(t, _)| *t) {
                levels.push((top, table));
                if top >= last_scale {
                    break;
                }
            }
        }
        CoarseRules { levels, ..ladder }
    }

    /// The backbone sampled at the quadrature nodes.
    pub fn kinematics(&self, alpha: &[f64]) -> Result<Kinematics<'_>> {
        self.check_shape(alpha)?;
        self.model().kinematics(alpha)
    }

    /// As [`System::kinematics`], always on the system's own quadrature rule, never a coarser
    /// rung of the ladder ([`System::quadrature_levels`]): for drawing the backbone, where the
    /// number of nodes sets how smooth the curve looks rather than how accurate an integral is.
    pub fn kinematics_full(&self, alpha: &[f64]) -> Result<Kinematics<'_>> {
        static NO_LADDER: std::sync::LazyLock<CoarseRules> =
            std::sync::LazyLock::new(CoarseRules::default);
        self.check_shape(alpha)?;
        BackboneModel {
            coarse: &NO_LADDER,
            ..self.model()
        }
        .kinematics(alpha)
    }

    /// Connection, metric and frame at shape α.
    pub fn evaluate(&self, alpha: &[f64]) -> Result<ConnectionPoint> {
        self.evaluate_in(alpha, self.spec.base_frame)
    }

    /// As [`System::evaluate`], in another base frame.
    pub fn evaluate_in(&self, alpha: &[f64], frame: BaseFrame) -> Result<ConnectionPoint> {
        let kin = self.kinematics(alpha)?;
        let pose = frame.pose(&kin);
        connection::evaluate(&kin, &self.drag(), pose)
    }

    /// The coarser quadrature rules this system uses below the curvature
    /// scale κ̂(α) = max_j |κ(α, u_j)| each passed its convergence test at:
    /// (largest κ̂, number of nodes), coarsest first; beyond the last one, and
    /// for bases without a ladder, the rule of `quadrature` (its node count
    /// is [`System::quadrature_nodes`] at any large shape).
    pub fn quadrature_levels(&self) -> Vec<(f64, usize)> {
        let model = self.model();
        model
            .coarse
            .levels
            .iter()
            .map(|(k, t)| (*k, t.rule.len()))
            .collect()
    }

    /// Number of quadrature nodes used at shape α.
    pub fn quadrature_nodes(&self, alpha: &[f64]) -> Result<usize> {
        self.check_shape(alpha)?;
        Ok(self.model().table_for(alpha).rule.len())
    }

    /// True when [`System::evaluate_with_derivatives`] can differentiate the
    /// quadrature exactly: λ(κ) twice differentiable along the body (no or
    /// quadratic elongation; `absolute` on a piecewise-constant basis).
    pub fn exact_derivatives_supported(&self) -> bool {
        match &self.spec.elongation {
            Elongation::None | Elongation::Quadratic { .. } => true,
            Elongation::Absolute { b } => *b == 0.0 || self.basis.is_piecewise_constant(),
            Elongation::Tabulated(_) => false,
        }
    }

    /// A, M and their exact shape derivatives ∂A/∂αₖ, ∂M/∂αₖ in one pass
    /// ([`crate::exact`]); `Ok(None)` where they are not available (see
    /// [`System::exact_derivatives_supported`], or a node exactly on the kink
    /// of `absolute` elongation, i.e. α on a kink plane).
    pub fn evaluate_with_derivatives(&self, alpha: &[f64]) -> Result<Option<ConnectionJet>> {
        self.check_shape(alpha)?;
        if !self.exact_derivatives_supported() {
            return Ok(None);
        }
        crate::exact::jet(&self.model(), alpha, &self.drag(), self.spec.base_frame)
    }

    /// The local connection A(α) (3×m, rows x, y, θ); ξ = −A α̇.
    pub fn connection(&self, alpha: &[f64]) -> Result<Matrix3xX<f64>> {
        Ok(self.evaluate(alpha)?.connection)
    }

    /// The power metric M(α) (m×m).
    pub fn metric(&self, alpha: &[f64]) -> Result<DMatrix<f64>> {
        Ok(self.evaluate(alpha)?.metric)
    }

    /// Total physical length L ∫ λ(κ(α, u)) du.
    pub fn total_length(&self, alpha: &[f64]) -> Result<f64> {
        Ok(self.kinematics(alpha)?.total_length())
    }
}

/// The physical parameters a user may override on a preset or a system file — the CLI's
/// `--elongation`, `--drag-ratio`, `--drag-coefficient`, `--base-frame`, `--length` and
/// `--head-drag`, and the keyword arguments of Python's `System.preset`/`from_toml`. One
/// type for both front ends: a new parameter is added here and in their bindings.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SystemOverrides {
    /// The elongation law λ(κ).
    pub elongation: Option<Elongation>,
    /// The drag ratio r = c_n / c_t.
    pub drag_ratio: Option<f64>,
    /// The tangential drag coefficient c_t.
    pub drag_coefficient: Option<f64>,
    /// The body frame.
    pub base_frame: Option<BaseFrame>,
    /// The body length L.
    pub length: Option<f64>,
    /// The head drag coefficient c_head.
    pub head_drag: Option<f64>,
}

impl SystemOverrides {
    /// Parses the text forms (`elongation`: `none`, `quadratic:B`, `absolute:B`; `base_frame`:
    /// `center`, `com-mean`, `tail`, `head`); an error names the field
    /// ([`Error::InvalidParameter`]).
    pub fn parse(
        elongation: Option<&str>,
        drag_ratio: Option<f64>,
        drag_coefficient: Option<f64>,
        base_frame: Option<&str>,
        length: Option<f64>,
        head_drag: Option<f64>,
    ) -> Result<Self> {
        Ok(Self {
            elongation: elongation.map(str::parse::<Elongation>).transpose()?,
            drag_ratio,
            drag_coefficient,
            base_frame: base_frame.map(str::parse::<BaseFrame>).transpose()?,
            length,
            head_drag,
        })
    }

    /// Whether nothing is overridden.
    pub fn is_empty(&self) -> bool {
        *self == Self::default()
    }

    /// Sets every given parameter of `spec`; the system built from it checks the values.
    pub fn apply(&self, spec: &mut SystemSpec) {
        if let Some(e) = &self.elongation {
            spec.elongation = e.clone();
        }
        if let Some(r) = self.drag_ratio {
            spec.drag_ratio = r;
        }
        if let Some(c) = self.drag_coefficient {
            spec.drag_coefficient = c;
        }
        if let Some(f) = self.base_frame {
            spec.base_frame = f;
        }
        if let Some(l) = self.length {
            spec.length = l;
        }
        if let Some(h) = self.head_drag {
            spec.head_drag = h;
        }
    }
}
