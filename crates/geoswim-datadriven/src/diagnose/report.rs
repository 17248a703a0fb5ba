//! The diagnosis as typed values: what `geoswim diagnose --json` prints and `diagnosis.json`
//! holds (docs/interfaces.md §7) is the serialisation of [`DiagnosisReport`], so the CLI, the
//! report page and Python read the same fields and cannot drift.
//!
//! Serialise through [`DiagnosisReport::to_json`]: its objects have sorted keys (the order of
//! the documented JSON since the first release).

use std::path::PathBuf;

use serde::Serialize;
use serde::ser::SerializeMap;
use serde_json::Value;

use geoswim_core::{Gait, SystemSpec};

use super::calibrate::RigCalibration;
use super::direct::StretchEvidence;

/// The diagnosis of docs/interfaces.md §7, with the evidence behind it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DiagnosisReport {
    /// The verdict: `none`, `unknown`, or the effect names joined by `+` (`elongation`,
    /// `drag-ratio+frame-offset`, …).
    pub effect: String,
    /// Why, in one sentence.
    pub why: String,
    /// The verdict's parameters (empty for `none` and `unknown`).
    pub parameters: Parameters,
    /// BIC weight of the verdict among the eligible alternatives and the nominal, in [0, 1].
    pub confidence: f64,
    /// Every single effect that applies, best held-out χ² first.
    pub ranking: Vec<RankedEffect>,
    /// Where the gap lies: the worst velocity component, by shape and by gait phase.
    #[serde(rename = "where")]
    pub where_: WhereMap,
    /// How far the gap shrinks with the verdict, on held-out logs.
    pub gap: Gap,
    /// For `unknown`: the best library explanation, which was not credible enough.
    pub partial: Option<Partial>,
    /// The noise floor of the velocities.
    pub noise_floor: NoiseFloorReport,
    /// The evidence behind the verdict.
    pub evidence: Evidence,
    /// The nominal model.
    pub nominal: NominalModel,
    /// The held-out base-frame paths: measured, nominal, with the verdict.
    pub trajectories: Vec<Trajectory>,
    /// The units of the numbers above.
    pub units: &'static str,
    /// The thresholds the diagnosis used.
    pub settings: SettingsEcho,
    /// Closing the loop (`--replan`): the re-planned gait, or why it was skipped. Absent
    /// unless asked for.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub replan: Option<ReplanReport>,
}

impl DiagnosisReport {
    /// The documented JSON (objects with sorted keys; non-finite numbers as `null`).
    pub fn to_json(&self) -> Value {
        // a report holds no map with non-string keys, so this cannot fail
        serde_json::to_value(self).unwrap_or(Value::Null)
    }
}

/// Where a reported parameter value comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ParameterSource {
    /// Fitted to the motion (the position-domain fit).
    Dynamic,
    /// Measured directly from the markers' stretch (elongation only).
    Direct,
}

impl ParameterSource {
    /// The name in the JSON.
    pub fn name(self) -> &'static str {
        match self {
            Self::Dynamic => "dynamic",
            Self::Direct => "direct",
        }
    }
}

/// A value with its standard error.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Estimate {
    /// The value.
    pub value: f64,
    /// Its standard error.
    pub stderr: f64,
}

/// One fitted parameter of an effect.
#[derive(Debug, Clone, PartialEq)]
pub struct ParameterEstimate {
    /// The parameter's name (`b`, `r`, `c_head`, …).
    pub name: &'static str,
    /// The reported value.
    pub value: f64,
    /// value ± 1.96 se, clipped to the parameter's domain.
    pub ci95: [f64; 2],
    /// Standard error.
    pub stderr: f64,
    /// Where `value` comes from.
    pub source: ParameterSource,
    /// Whether the fit ended at a bound of its search range.
    pub at_bound: bool,
    /// The estimate without each fold (their spread shows gait-dependent bias).
    pub folds: Vec<f64>,
    /// The direct (marker stretch) estimate, for the elongation laws.
    pub direct: Option<Estimate>,
    /// The dynamic (motion) estimate, for the elongation laws.
    pub dynamic: Option<Estimate>,
    /// (dynamic − direct) / √(se_dyn² + se_dir²), for the elongation laws.
    pub agreement_z: Option<f64>,
}

/// The parameters of a set of effects. Serialised flat, as docs/interfaces.md §7 documents:
/// `{"kind": …, "b": …, "b_ci95": […], "b_stderr": …, "b_source": …, "b_at_bound": …,
/// "b_folds": […], "b_direct": {…}, "b_dynamic": {…}, "b_agreement_z": …}`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Parameters {
    /// The elongation law (`quadratic` or `absolute`) when an elongation is among the effects.
    pub kind: Option<&'static str>,
    /// The parameters, in the order of the effects.
    pub estimates: Vec<ParameterEstimate>,
}

impl Parameters {
    /// The parameter called `name`.
    pub fn get(&self, name: &str) -> Option<&ParameterEstimate> {
        self.estimates.iter().find(|p| p.name == name)
    }

    /// The value of the parameter called `name`.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.get(name).map(|p| p.value)
    }

    /// Whether there are none (`none`, `unknown`).
    pub fn is_empty(&self) -> bool {
        self.estimates.is_empty() && self.kind.is_none()
    }
}

impl Serialize for Parameters {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        let mut m = s.serialize_map(None)?;
        if let Some(kind) = self.kind {
            m.serialize_entry("kind", kind)?;
        }
        for p in &self.estimates {
            let n = p.name;
            m.serialize_entry(n, &p.value)?;
            m.serialize_entry(&format!("{n}_ci95"), &p.ci95)?;
            m.serialize_entry(&format!("{n}_stderr"), &p.stderr)?;
            m.serialize_entry(&format!("{n}_source"), &p.source)?;
            m.serialize_entry(&format!("{n}_at_bound"), &p.at_bound)?;
            m.serialize_entry(&format!("{n}_folds"), &p.folds)?;
            if let Some(d) = &p.direct {
                m.serialize_entry(&format!("{n}_direct"), d)?;
            }
            if let Some(d) = &p.dynamic {
                m.serialize_entry(&format!("{n}_dynamic"), d)?;
            }
            if let Some(z) = &p.agreement_z {
                m.serialize_entry(&format!("{n}_agreement_z"), z)?;
            }
        }
        m.end()
    }
}

/// The direct stretch estimate of an elongation law against its dynamic fit.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ElongationCheck {
    /// b from the markers' stretch.
    pub direct_b: f64,
    /// Its standard error.
    pub direct_stderr: f64,
    /// b fitted to the motion.
    pub dynamic_b: f64,
    /// Its standard error.
    pub dynamic_stderr: f64,
    /// (dynamic − direct) / √(se_dyn² + se_dir²).
    pub z: f64,
    /// |z| ≤ the agreement threshold.
    pub agree: bool,
    /// The model with the direct b (no fit) improves the predictions beyond the threshold.
    pub relevant: bool,
    /// The markers' stretch follows this law better than the other.
    pub same_kind: bool,
    /// ΔBIC of the model with the direct b against the nominal.
    pub delta_bic_direct: f64,
}

/// One row of the ranking: a single effect fitted alone.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RankedEffect {
    /// The effect's name (`elongation`, `drag-ratio`, …).
    pub effect: &'static str,
    /// Its label (`elongation-quadratic`, …).
    pub label: &'static str,
    /// Its fitted parameters.
    pub parameters: Parameters,
    /// Held-out velocity RMSE (v_x/L, v_y/L, ω).
    pub cv_rmse: [f64; 3],
    /// Their root mean square.
    pub cv_rmse_combined: f64,
    /// ΔBIC against the nominal (negative: better).
    pub delta_bic: f64,
    /// χ² of the fit (position domain).
    pub chi2: f64,
    /// Held-out χ².
    pub cv_chi2: f64,
    /// Folds whose held-out χ² it improves.
    pub folds_improved: usize,
    /// Whether it passed every test.
    pub candidate: bool,
    /// The direct evidence, for the elongation laws.
    pub direct_evidence: Option<ElongationCheck>,
}

/// A shape cell where the empirical and nominal connections differ beyond the uncertainty.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GapCell {
    /// The cell's shape (m values).
    pub alpha: Vec<f64>,
    /// |A_emp − A_nominal| of the worst row.
    pub gap: f64,
    /// Its standard error.
    pub stderr: f64,
    /// The neighbourhood's reciprocal condition number.
    pub rcond: f64,
}

/// Amplitudes of the first three harmonics of the phase-binned residual.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Harmonics {
    /// At the gait frequency.
    #[serde(rename = "1f")]
    pub f1: f64,
    /// At twice the gait frequency.
    #[serde(rename = "2f")]
    pub f2: f64,
    /// At three times the gait frequency.
    #[serde(rename = "3f")]
    pub f3: f64,
}

/// The where-maps on the empirical grid (`nx·ny`, index `i·ny + j`; NaN/null where the gap is
/// not significant or the cell not identifiable).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GapMap {
    /// α₁ of the grid.
    pub alpha1: Vec<f64>,
    /// α₂ of the grid.
    pub alpha2: Vec<f64>,
    /// |A_emp − A_nominal| of the worst row, where beyond 2 se.
    pub connection_gap: Vec<f64>,
    /// DA_emp − DA_nominal of the worst row.
    pub ccf_gap: Vec<f64>,
}

/// Where the gap lies.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WhereMap {
    /// The worst velocity component: `x`, `y` or `theta`.
    pub component: &'static str,
    /// The ten largest significant cells as [α₁, α₂, gap] ([α₁, …, α_m, gap] in m shape
    /// variables).
    pub shape_cells: Vec<Vec<f64>>,
    /// The same cells with their uncertainty.
    pub shape_cells_detail: Vec<GapCell>,
    /// Cells with enough independent samples.
    pub identifiable_cells: usize,
    /// Cells whose gap exceeds 2 se.
    pub significant_cells: usize,
    /// Cells of the grid.
    pub cells: usize,
    /// Gait phase of the largest mean residual (fraction of a cycle).
    pub phase: Option<f64>,
    /// The mean residual in 32 phase bins (NaN/null for an empty bin).
    pub phase_bins: Vec<f64>,
    /// Harmonic amplitudes of the residual.
    pub harmonics: Harmonics,
    /// The maps (for m > 2 the projection onto the (α₁, α₂) plane, as in `projections`).
    pub map: GapMap,
    /// For m > 2 shape variables: the maps projected onto every coordinate plane (empty, and
    /// absent from the JSON, otherwise).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub projections: Vec<GapProjection>,
    /// For m ≠ 2: the m-D grid the cells are nodes of (absent for m = 2).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub nd: Option<WhereGridNd>,
}

/// The where-maps of m > 2 shape variables projected onto the plane (α_i, α_j)
/// (`n_i·n_j`, index `a·n_j + b`; NaN/null where no node along the other shape variables is
/// significant, respectively supported).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct GapProjection {
    /// The plane's shape variables (i, j), counted from 1, i < j.
    pub pair: [usize; 2],
    /// α_i of the grid.
    pub alpha_i: Vec<f64>,
    /// α_j of the grid.
    pub alpha_j: Vec<f64>,
    /// The largest significant |A_emp − A_nominal| of the worst row over the other shape
    /// variables.
    pub connection_gap: Vec<f64>,
    /// DA_emp,ij − DA_nominal,ij of the worst row at the supported node of largest
    /// |difference| over the other shape variables.
    pub ccf_gap: Vec<f64>,
}

/// The m-D grid of the where-map (m ≠ 2).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WhereGridNd {
    /// Shape variables m.
    pub shape_variables: usize,
    /// Nodes per axis n (the grid has n^m nodes, at most `node_budget`).
    pub nodes_per_axis: usize,
    /// Largest number of nodes of the grid.
    pub node_budget: usize,
    /// How the maps are projected onto the coordinate planes.
    pub projection: &'static str,
}

/// RMSE, gap ratio and displacement error of one model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GapSide {
    /// Held-out velocity RMSE (v_x/L, v_y/L, ω).
    pub rmse: [f64; 3],
    /// RMS error of the displacement per cycle (body lengths, rad).
    pub displacement_per_cycle: [f64; 3],
    /// RMSE over the noise floor, root mean square over the components.
    pub gap_ratio: f64,
}

/// An RMSE triple.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Rmse {
    /// (v_x/L, v_y/L, ω).
    pub rmse: [f64; 3],
}

/// The gap of one held-out fold.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FoldGap {
    /// The fold's name.
    pub name: String,
    /// Frames in it.
    pub frames: usize,
    /// The nominal model.
    pub before: Rmse,
    /// With the verdict.
    pub after: Rmse,
}

/// How far the gap shrinks.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gap {
    /// The nominal model.
    pub before: GapSide,
    /// With the verdict (fitted without each fold).
    pub after: GapSide,
    /// 1 − RMSE_after / RMSE_before (combined over the components).
    pub shrink: f64,
    /// Share of the held-out χ² excess over the floor that the verdict removes.
    pub explained_fraction_of_excess: f64,
    /// Per fold.
    pub per_log: Vec<FoldGap>,
}

/// The best library explanation of an `unknown` verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Partial {
    /// Its effects' labels.
    pub effects: Vec<&'static str>,
    /// Their parameters.
    pub parameters: Parameters,
    /// Held-out χ².
    pub cv_chi2: f64,
    /// Share of the excess it explains.
    pub explained_fraction_of_excess: f64,
}

/// The noise floor of one log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LogNoiseFloor {
    /// The log.
    pub path: PathBuf,
    /// Marker noise, mm.
    pub marker_sigma_mm: f64,
    /// Velocity RMSE the noise alone gives (v_x/L, v_y/L, ω).
    pub rmse: [f64; 3],
    /// Correlation time of the velocity noise, frames.
    pub tau_frames: f64,
}

/// The noise floor.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NoiseFloorReport {
    /// Pooled over the logs (v_x/L, v_y/L, ω).
    pub rmse: [f64; 3],
    /// Per log.
    pub per_log: Vec<LogNoiseFloor>,
}

/// The position-domain fit's bookkeeping.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PositionDomain {
    /// Windows in all.
    pub windows: usize,
    /// Window length, s.
    pub window_s: f64,
    /// Windows per log.
    pub windows_per_log: Vec<usize>,
    /// Residual components (3 per window).
    pub residual_components: f64,
    /// χ² of the nominal model.
    pub nominal_chi2: f64,
    /// Per fold.
    pub nominal_chi2_per_fold: Vec<f64>,
    /// Per residual component.
    pub nominal_chi2_per_component: f64,
    /// Held-out χ² of the verdict's candidate.
    pub verdict_cv_chi2: Option<f64>,
}

/// An effect that was not tried.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SkippedEffect {
    /// Its label.
    pub effect: &'static str,
    /// Why.
    pub why: String,
}

/// A step of the diagnosis that did not run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SkippedStep {
    /// The step (`separating gaits`, …).
    pub step: &'static str,
    /// Why.
    pub why: String,
}

/// One rival's fit to an effect's predictions.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mimic {
    /// The rival's label.
    pub effect: &'static str,
    /// Share of the effect's signal it reproduces.
    pub share: f64,
    /// Its fitted parameters.
    pub parameters: Vec<f64>,
}

/// How far each other effect can reproduce one fitted effect on these gaits.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mimicry {
    /// The effect's label.
    pub effect: &'static str,
    /// Its signal: the change of the window predictions, χ² in noise units.
    pub signal_chi2: f64,
    /// The rivals.
    pub mimicked_by: Vec<Mimic>,
}

/// A gait that separates the verdict from a rival that mimics it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SeparatingGait {
    /// The verdict's label.
    pub effect: &'static str,
    /// The rival's label.
    pub rival: &'static str,
    /// Share of the verdict's signal the rival reproduces.
    pub share: f64,
    /// The gait.
    pub gait: Gait,
    /// Difference of the two models' net displacement per cycle (x, y, θ).
    pub displacement_difference_per_cycle: [f64; 3],
    /// √(Δx² + Δy² + (Δθ/2)²), body lengths.
    pub separation: f64,
    /// The gait file written beside the report.
    pub file: String,
}

/// A fit the direct evidence contradicts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Disputed {
    /// The effect's label.
    pub effect: &'static str,
    /// Why it is disputed.
    pub why: &'static str,
    /// b from the markers' stretch.
    pub direct_b: f64,
    /// b from the motion.
    pub dynamic_b: f64,
    /// Their z-score.
    pub z: f64,
}

/// Frames of one log.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LogFrames {
    /// The log.
    pub path: PathBuf,
    /// Frames recorded.
    pub frames_in_log: usize,
    /// Frames with every actuator seen, away from the smoother's edges.
    pub usable_frames: usize,
    /// Frames the velocity comparison used (evenly thinned).
    pub frames_in_velocity_fits: usize,
}

/// A cross-validation fold.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FoldInfo {
    /// Its name.
    pub name: String,
    /// Frames.
    pub frames: usize,
    /// Gait cycles.
    pub cycles: f64,
}

/// The net displacement per cycle of each fold (body lengths, rad).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct DisplacementPerCycle {
    /// Measured.
    pub measured: Vec<[f64; 3]>,
    /// The nominal model.
    pub nominal: Vec<[f64; 3]>,
    /// With the verdict.
    pub after: Vec<[f64; 3]>,
}

/// The evidence behind the verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evidence {
    /// The markers' stretch regressed on curvature (None without marker data).
    pub stretch_vs_curvature: Option<StretchEvidence>,
    /// Frames in the velocity comparison.
    pub n_frames: usize,
    /// The position-domain fit.
    pub position_domain: PositionDomain,
    /// Effects that do not apply to the nominal system.
    pub skipped_effects: Vec<SkippedEffect>,
    /// Steps of the diagnosis that could not run on this system, and why (empty, and absent
    /// from the JSON, when every step ran).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub skipped_steps: Vec<SkippedStep>,
    /// The rig's marker spans, self-calibrated.
    pub rig_calibration: RigCalibration,
    /// How far the effects mimic each other on these gaits.
    pub identifiability: Vec<Mimicry>,
    /// Gaits that would separate the verdict from its rivals.
    pub separating_gaits: Vec<SeparatingGait>,
    /// Fits the direct evidence contradicts.
    pub disputed: Vec<Disputed>,
    /// Frames per log.
    pub frames_per_log: Vec<LogFrames>,
    /// The folds.
    pub folds: Vec<FoldInfo>,
    /// Net displacement per cycle.
    pub displacement_per_cycle: DisplacementPerCycle,
}

/// The nominal model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NominalModel {
    /// Its name.
    pub system: String,
    /// Its specification.
    pub spec: SystemSpec,
}

/// A held-out base-frame path (body lengths).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trajectory {
    /// The fold's name.
    pub name: String,
    /// Integrated from the measured body velocity.
    pub measured: Vec<[f64; 2]>,
    /// From the nominal model's prediction.
    pub nominal: Vec<[f64; 2]>,
    /// From the verdict's held-out prediction.
    pub after: Vec<[f64; 2]>,
}

/// The thresholds the diagnosis used.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SettingsEcho {
    /// ΔBIC and held-out χ² threshold.
    pub bic_threshold: f64,
    /// Gap ratio below which the verdict may be `none`.
    pub none_ratio: f64,
    /// Share of the excess a verdict must explain.
    pub explained_min: f64,
    /// Bootstrap replicates of the noise floor.
    pub bootstrap: usize,
}

/// Performance of a gait on a model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GaitOutcome {
    /// Net displacement per cycle (x, y, θ).
    pub displacement: [f64; 3],
    /// Metric cost.
    pub cost: f64,
    /// Displacement per cost (x, y, θ).
    pub efficiency: [f64; 3],
}

/// The optimiser's end state.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct OptimizerStatus {
    /// `converged`, `max-iterations`, ….
    pub status: &'static str,
    /// Iterations used.
    pub iterations: usize,
}

/// The gait optimal on the nominal model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct NominalOptimal {
    /// The gait.
    pub gait: Gait,
    /// The optimiser's end state.
    pub optimizer: OptimizerStatus,
    /// On the nominal model.
    pub on_nominal: GaitOutcome,
    /// On the corrected model.
    pub on_corrected: GaitOutcome,
}

/// The gait optimal on the corrected model.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CorrectedOptimal {
    /// The gait.
    pub gait: Gait,
    /// The optimiser's end state.
    pub optimizer: OptimizerStatus,
    /// On the corrected model.
    pub on_corrected: GaitOutcome,
}

/// The re-planned gait.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Replanned {
    /// `efficiency` or `displacement`.
    pub objective: &'static str,
    /// `x`, `y` or `theta`.
    pub direction: &'static str,
    /// The coordinates the gaits were simulated in.
    pub coordinates: &'static str,
    /// Optimal on the nominal model.
    pub nominal_optimal: NominalOptimal,
    /// Optimal on the corrected model.
    pub corrected_optimal: CorrectedOptimal,
    /// Relative change of the objective on the corrected model.
    pub gain: f64,
}

/// The `replan` object: the re-planned gait, or why there is none.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(untagged)]
pub enum ReplanReport {
    /// Not re-planned.
    Skipped {
        /// Why.
        skipped: String,
    },
    /// Re-planned.
    Done(Box<Replanned>),
}
