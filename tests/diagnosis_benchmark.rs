//! The withheld-effect benchmark of `geoswim diagnose` (issue: sim-to-real diagnosis).
//!
//! A scenario is a robot (the nominal piecewise swimmer plus, possibly, one or two library
//! effects or a decoy outside the library) filmed on three gaits: an excitation gait
//! (lawnmower) and two held-out gaits (circle, ellipse), 0.22 m body, 3 markers per
//! actuator, 120 Hz, marker noise 0.2–0.5 mm, dropouts. The logs are written as real
//! geoswim MCAP files into a directory that holds nothing else; the diagnosis reads only
//! those files and the nominal model. The truth stays in this harness and is joined with
//! the verdict afterwards by [`score`].

use std::path::{Path, PathBuf};
use std::time::Instant;

use geoswim_core::{Elongation, Gait, System, SystemSpec};
use geoswim_datadriven::diagnose::effects::{Augmented, Effect};
use geoswim_datadriven::diagnose::{DiagnoseSettings, diagnose};
use geoswim_datadriven::mcap_log::{GeoswimLogOut, LogWriteOptions, write_log};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::synth::{Decoy, SynthSettings, synthesize};
use geoswim_datadriven::trial::{Trial, TrialOptions, load_trial};
use serde_json::{Value, json};

/// What the robot really is (withheld from the diagnosis).
#[derive(Debug, Clone, PartialEq)]
pub enum Truth {
    /// The nominal model itself.
    Null,
    /// One or two library effects with their parameters (docs/interfaces.md §7 names).
    Effects(Vec<(Effect, Vec<f64>)>),
    /// Physics outside the library: the right answer is `unknown`.
    Decoy(Decoy),
}

/// A recording artefact added to the standard recorder (0.2 % of marker frames start a
/// dropout of mean 3 frames, markers 2 cm above the backbone, exact stamps, f64 positions).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Artefact {
    /// The standard recorder only.
    None,
    /// Marker gaps of 1–30 frames (uniform), 0.3 % of frames start one.
    LongGaps,
    /// Whole frames lost (0.5 % start a loss of mean 2 frames): `frame_number` skips.
    FrameLoss,
    /// Capture-time jitter of 0.5 ms (σ) on the stamps.
    Jitter,
    /// Positions stored as float32.
    Float32,
    /// Markers 1 cm above the backbone.
    MarkerHeight,
    /// Rig calibration errors: every marker's `marker_s` off by up to ±2 mm (fixed per robot).
    Calibration,
    /// Each gait starts and ends at rest (1 s still, 1 s cosine ramps).
    RestEnds,
    /// The gait speed varies by ±40 % within a pass.
    UnevenSpeed,
    /// All of the above at once.
    All,
}

impl Artefact {
    /// Every artefact, one at a time (not `None`, not `All`).
    pub const EACH: [Artefact; 8] = [
        Artefact::LongGaps,
        Artefact::FrameLoss,
        Artefact::Jitter,
        Artefact::Float32,
        Artefact::MarkerHeight,
        Artefact::Calibration,
        Artefact::RestEnds,
        Artefact::UnevenSpeed,
    ];

    /// A short name for tables.
    pub fn name(self) -> &'static str {
        match self {
            Artefact::None => "",
            Artefact::LongGaps => "gaps 1–30 frames",
            Artefact::FrameLoss => "frame losses",
            Artefact::Jitter => "stamp jitter",
            Artefact::Float32 => "float32",
            Artefact::MarkerHeight => "markers 1 cm up",
            Artefact::Calibration => "marker_s ±2 mm",
            Artefact::RestEnds => "rest at both ends",
            Artefact::UnevenSpeed => "uneven speed",
            Artefact::All => "all artefacts",
        }
    }

    fn has(self, a: Artefact) -> bool {
        self == a || (self == Artefact::All && a != Artefact::None)
    }

    /// Applies the artefact to a recorder; `robot_seed` fixes the calibration errors of a robot.
    fn apply(self, s: &mut SynthSettings, robot_seed: u64) {
        if self.has(Artefact::LongGaps) {
            s.dropout_rate = 0.003;
            s.dropout_lengths = Some((1, 30));
        }
        if self.has(Artefact::FrameLoss) {
            s.frame_loss_rate = 0.005;
            s.frame_loss_mean_frames = 2.0;
        }
        if self.has(Artefact::Jitter) {
            s.jitter_s = 5e-4;
        }
        if self.has(Artefact::Float32) {
            s.float32 = true;
        }
        if self.has(Artefact::MarkerHeight) {
            s.marker_height_m = 0.01;
        }
        if self.has(Artefact::Calibration) {
            let n: usize = s.rig.actuators.iter().map(|a| a.marker_s.len()).sum();
            // a fixed pseudo-random pattern in [−2, 2] mm per robot (a Weyl sequence)
            s.marker_s_error_m = (0..n)
                .map(|i| {
                    let x = ((robot_seed as f64 + 1.0) * 0.618_033_988_75
                        + i as f64 * 0.414_213_562_37)
                        .fract();
                    (4.0 * x - 2.0) * 1e-3
                })
                .collect();
        }
        if self.has(Artefact::RestEnds) {
            s.rest_s = 1.0;
            s.ramp_s = 1.0;
        }
        if self.has(Artefact::UnevenSpeed) {
            s.speed_variation = 0.4;
        }
    }
}

/// One scenario of the matrix.
#[derive(Debug, Clone, PartialEq)]
pub struct Scenario {
    /// A name for tables.
    pub name: String,
    /// The truth.
    pub truth: Truth,
    /// Marker noise, mm.
    pub noise_mm: f64,
    /// Seed of the recorder.
    pub seed: u64,
    /// What the recorder adds.
    pub artefact: Artefact,
}

/// What the diagnosis said and how it scores.
#[derive(Debug, Clone)]
pub struct Outcome {
    /// The scenario.
    pub scenario: Scenario,
    /// The verdict (`effect` of the report).
    pub verdict: String,
    /// Whether the verdict is the right one.
    pub correct: bool,
    /// Relative parameter errors of the verdict's parameters against the truth (same effect only).
    pub parameter_errors: Vec<f64>,
    /// Whether each reported 95 % interval covers the true parameter (same effect only;
    /// the frame offset's three components each).
    pub covered: Vec<bool>,
    /// Effect-induced RMSE of the nominal model over the oracle floor, the RMSE of the true
    /// model on the same extracted velocities (0 for null).
    pub magnitude: f64,
    /// The diagnosis's held-out shrink.
    pub shrink: f64,
    /// What the true model would shrink the gap by.
    pub oracle_shrink: f64,
    /// Seconds spent in the diagnosis.
    pub seconds: f64,
    /// The full report.
    pub report: Value,
}

fn nominal() -> SystemSpec {
    SystemSpec::preset("piecewise").unwrap_or_else(|e| panic!("preset: {e}"))
}

/// The CI subset: null at two noise levels, each single effect once, two decoys.
pub fn ci_scenarios() -> Vec<Scenario> {
    let s = |name: &str, truth: Truth, noise_mm: f64, seed: u64| Scenario {
        name: name.into(),
        truth,
        noise_mm,
        seed,
        artefact: Artefact::None,
    };
    vec![
        s("null 0.3 mm", Truth::Null, 0.3, 11),
        s("null 0.5 mm", Truth::Null, 0.5, 12),
        s(
            "elongation b = 0.03",
            Truth::Effects(vec![(Effect::ElongationQuadratic, vec![0.03])]),
            0.3,
            13,
        ),
        s(
            "drag-ratio r = 1.5",
            Truth::Effects(vec![(Effect::DragRatio, vec![1.5])]),
            0.3,
            14,
        ),
        s(
            "head-drag c = 0.4",
            Truth::Effects(vec![(Effect::HeadDrag, vec![0.4])]),
            0.3,
            15,
        ),
        s(
            "frame-offset",
            Truth::Effects(vec![(Effect::FrameOffset, vec![0.03, -0.02, 0.05])]),
            0.3,
            16,
        ),
        s(
            "decoy: body drift",
            Truth::Decoy(Decoy::BodyDrift {
                velocity: [0.0, 0.05],
            }),
            0.3,
            17,
        ),
        s(
            "decoy: speed-dependent drag",
            Truth::Decoy(Decoy::SpeedGain {
                k: 0.3,
                reference: 15.0,
            }),
            0.3,
            18,
        ),
    ]
}

/// One case of each kind the full matrix gets wrong, with the verdicts it may honestly give
/// (asserted in CI at that level: never a wrong named effect).
pub fn hard_scenarios() -> Vec<(Scenario, Vec<&'static str>)> {
    let s = |name: &str, truth: Truth, noise_mm: f64, seed: u64, artefact: Artefact| Scenario {
        name: name.into(),
        truth,
        noise_mm,
        seed,
        artefact,
    };
    vec![
        // a pair: the right pair, or `unknown` (one effect alone leaves a gap)
        (
            s(
                "pair: elongation + drag-ratio (0.5 mm)",
                Truth::Effects(vec![
                    (Effect::ElongationQuadratic, vec![0.03]),
                    (Effect::DragRatio, vec![1.5]),
                ]),
                0.5,
                31,
                Artefact::None,
            ),
            vec!["elongation+drag-ratio", "drag-ratio+elongation", "unknown"],
        ),
        // a decoy whose gap is near the noise floor at 0.5 mm: `unknown` or `none`
        (
            s(
                "decoy: speed-dependent drag (0.5 mm)",
                Truth::Decoy(Decoy::SpeedGain {
                    k: 0.3,
                    reference: 15.0,
                }),
                0.5,
                32,
                Artefact::None,
            ),
            vec!["unknown", "none"],
        ),
        // a strong absolute elongation: found, or `unknown` (lack of fit), never another effect
        (
            s(
                "elongation abs(κ) b = 0.1 (0.2 mm)",
                Truth::Effects(vec![(Effect::ElongationAbsolute, vec![0.1])]),
                0.2,
                33,
                Artefact::None,
            ),
            vec!["elongation", "unknown"],
        ),
    ]
}

/// The full matrix (offline benchmark).
pub fn full_scenarios() -> Vec<Scenario> {
    let mut v = Vec::new();
    let mut seed = 100;
    let mut push_with = |name: String, truth: Truth, noise_mm: f64, artefact: Artefact| {
        seed += 1;
        v.push(Scenario {
            name,
            truth,
            noise_mm,
            seed,
            artefact,
        });
    };
    let mut push = |name: String, truth: Truth, noise_mm: f64| {
        push_with(name, truth, noise_mm, Artefact::None)
    };
    for noise in [0.2, 0.5] {
        for k in 0..5 {
            push(format!("null {noise} mm #{k}"), Truth::Null, noise);
        }
    }
    for noise in [0.2, 0.5] {
        for b in [0.004, 0.01, 0.03] {
            push(
                format!("elongation b = {b} ({noise} mm)"),
                Truth::Effects(vec![(Effect::ElongationQuadratic, vec![b])]),
                noise,
            );
        }
        for b in [0.03, 0.1] {
            push(
                format!("elongation abs(κ) b = {b} ({noise} mm)"),
                Truth::Effects(vec![(Effect::ElongationAbsolute, vec![b])]),
                noise,
            );
        }
        for r in [1.8, 1.5, 1.2] {
            push(
                format!("drag-ratio r = {r} ({noise} mm)"),
                Truth::Effects(vec![(Effect::DragRatio, vec![r])]),
                noise,
            );
        }
        for c in [0.05, 0.15, 0.4] {
            push(
                format!("head-drag c = {c} ({noise} mm)"),
                Truth::Effects(vec![(Effect::HeadDrag, vec![c])]),
                noise,
            );
        }
        for d in [0.005, 0.015, 0.04] {
            push(
                format!("frame-offset {d} ({noise} mm)"),
                Truth::Effects(vec![(Effect::FrameOffset, vec![d, -d, 2.0 * d])]),
                noise,
            );
        }
        push(
            format!("pair: elongation + drag-ratio ({noise} mm)"),
            Truth::Effects(vec![
                (Effect::ElongationQuadratic, vec![0.03]),
                (Effect::DragRatio, vec![1.5]),
            ]),
            noise,
        );
        push(
            format!("pair: head-drag + frame-offset ({noise} mm)"),
            Truth::Effects(vec![
                (Effect::HeadDrag, vec![0.4]),
                (Effect::FrameOffset, vec![0.03, -0.02, 0.05]),
            ]),
            noise,
        );
        push(
            format!("decoy: body drift ({noise} mm)"),
            Truth::Decoy(Decoy::BodyDrift {
                velocity: [0.0, 0.05],
            }),
            noise,
        );
        push(
            format!("decoy: speed-dependent drag ({noise} mm)"),
            Truth::Decoy(Decoy::SpeedGain {
                k: 0.3,
                reference: 15.0,
            }),
            noise,
        );
    }
    // The noise range of real rigs: 0.1 and 0.8 mm.
    for noise in [0.1, 0.8] {
        push_with(
            format!("null {noise} mm"),
            Truth::Null,
            noise,
            Artefact::None,
        );
        push_with(
            format!("drag-ratio r = 1.8 ({noise} mm)"),
            Truth::Effects(vec![(Effect::DragRatio, vec![1.8])]),
            noise,
            Artefact::None,
        );
        push_with(
            format!("elongation b = 0.03 ({noise} mm)"),
            Truth::Effects(vec![(Effect::ElongationQuadratic, vec![0.03])]),
            noise,
            Artefact::None,
        );
    }
    // Recording artefacts: each alone on a null robot, and with one effect.
    let effects: [(Effect, Vec<f64>); 8] = [
        (Effect::DragRatio, vec![1.8]),
        (Effect::ElongationQuadratic, vec![0.03]),
        (Effect::HeadDrag, vec![0.15]),
        (Effect::FrameOffset, vec![0.015, -0.015, 0.03]),
        (Effect::ElongationAbsolute, vec![0.1]),
        (Effect::DragRatio, vec![1.5]),
        (Effect::HeadDrag, vec![0.4]),
        (Effect::ElongationQuadratic, vec![0.01]),
    ];
    for (a, (e, p)) in Artefact::EACH.iter().zip(effects) {
        push_with(format!("null | {}", a.name()), Truth::Null, 0.3, *a);
        push_with(
            format!("{} {:?} | {}", e.name(), p, a.name()),
            Truth::Effects(vec![(e, p)]),
            0.3,
            *a,
        );
    }
    push_with(
        format!("null | {}", Artefact::All.name()),
        Truth::Null,
        0.3,
        Artefact::All,
    );
    push_with(
        format!("drag-ratio [1.8] | {}", Artefact::All.name()),
        Truth::Effects(vec![(Effect::DragRatio, vec![1.8])]),
        0.3,
        Artefact::All,
    );
    push_with(
        format!("elongation [0.03] | {}", Artefact::All.name()),
        Truth::Effects(vec![(Effect::ElongationQuadratic, vec![0.03])]),
        0.3,
        Artefact::All,
    );
    v
}

/// The truth as a spec edit, a marker offset and a decoy.
fn truth_model(truth: &Truth) -> (SystemSpec, [f64; 3], Decoy) {
    let mut spec = nominal();
    let mut offset = [0.0; 3];
    let mut decoy = Decoy::None;
    match truth {
        Truth::Null => {}
        Truth::Decoy(d) => decoy = *d,
        Truth::Effects(list) => {
            for (e, p) in list {
                match e {
                    Effect::ElongationQuadratic => {
                        spec.elongation = Elongation::Quadratic { b: p[0] }
                    }
                    Effect::ElongationAbsolute => {
                        spec.elongation = Elongation::Absolute { b: p[0] }
                    }
                    Effect::DragRatio => spec.drag_ratio = p[0],
                    Effect::HeadDrag => spec.head_drag = p[0],
                    Effect::FrameOffset => offset = [p[0], p[1], p[2]],
                }
            }
        }
    }
    (spec, offset, decoy)
}

/// Writes the scenario's three logs into `dir` (nothing else goes there) and returns their paths.
pub fn generate(
    scenario: &Scenario,
    dir: &Path,
) -> Result<Vec<PathBuf>, Box<dyn std::error::Error>> {
    std::fs::create_dir_all(dir)?;
    let (spec, offset, decoy) = truth_model(&scenario.truth);
    let system = System::new(spec)?;
    let gaits = [
        (
            "lawnmower",
            Gait::lawnmower([-4.0, -4.0], [4.0, 4.0], 17),
            30.0,
            1.0,
        ),
        ("circle", Gait::circle([0.0, 0.0], 2.5), 1.0, 10.0),
        (
            "ellipse",
            Gait::Ellipse {
                center: [0.5, 0.0],
                axes: [3.0, 1.5],
                tilt: 0.7,
            },
            1.2,
            8.0,
        ),
    ];
    let mut paths = Vec::new();
    for (i, (name, gait, period, periods)) in gaits.iter().enumerate() {
        let mut s = SynthSettings::new(Rig::piecewise_default(2, 0.22));
        s.period_s = *period;
        s.periods = *periods;
        s.noise_m = scenario.noise_mm * 1e-3;
        s.dropout_rate = 0.002;
        s.seed = scenario.seed * 10 + i as u64;
        s.marker_offset = offset;
        s.decoy = decoy;
        scenario.artefact.apply(&mut s, scenario.seed);
        let out = synthesize(&system, gait, &s)?;
        let path = dir.join(format!("{name}.mcap"));
        write_log(
            &path,
            &GeoswimLogOut {
                markers: &out.markers,
                states: &[],
                rig: Some(&s.rig),
                metadata: None,
            },
            &LogWriteOptions::default(),
        )?;
        paths.push(path);
    }
    Ok(paths)
}

/// Combined RMSE (root mean square of the component RMSEs) of a model over the trials' usable frames.
fn rmse_of(trials: &[Trial], model: &Augmented) -> Result<f64, Box<dyn std::error::Error>> {
    rmse_with(trials, &|a, r| model.predict(a, r))
}

/// A prediction ξ(α, α̇).
type Predict<'a> = &'a dyn Fn(&[f64], &[f64]) -> geoswim_datadriven::Result<[f64; 3]>;

/// [`rmse_of`] for any prediction ξ(α, α̇).
fn rmse_with(trials: &[Trial], predict: Predict) -> Result<f64, Box<dyn std::error::Error>> {
    let mut se = [0.0; 3];
    let mut n = 0.0;
    for t in trials {
        let m = &t.motion;
        for k in (0..m.len()).step_by(3) {
            if !m.usable(k) {
                continue;
            }
            let p = predict(m.alpha_at(k), m.alpha_dot_at(k))?;
            let y = m.body_velocity_model(k);
            for c in 0..3 {
                se[c] += (y[c] - p[c]).powi(2);
            }
            n += 1.0;
        }
    }
    Ok(((se[0] + se[1] + se[2]) / (3.0 * n)).sqrt())
}

/// Runs one scenario: generate, diagnose the files, score against the withheld truth.
pub fn run(scenario: &Scenario, work: &Path) -> Result<Outcome, Box<dyn std::error::Error>> {
    let dir = work.join(
        scenario
            .name
            .replace([' ', '=', ':', '|', '(', ')', '#', '+'], "_"),
    );
    let paths = generate(scenario, &dir)?;
    // The diagnosis sees the files and the nominal model only.
    let t0 = Instant::now();
    let trials: Vec<Trial> = paths
        .iter()
        .map(|p| load_trial(p, &TrialOptions::default()))
        .collect::<Result<_, _>>()?;
    let report = diagnose(&nominal(), &trials, &DiagnoseSettings::default())?
        .report
        .to_json();
    let seconds = t0.elapsed().as_secs_f64();
    // GEOSWIM_BENCH_KEEP=1: the logs and the diagnosis stay in the scenario's directory.
    if std::env::var_os("GEOSWIM_BENCH_KEEP").is_some() {
        std::fs::write(
            dir.join("diagnosis.json"),
            serde_json::to_string_pretty(&report)?,
        )?;
        eprintln!("kept: {}", dir.display());
    }
    score(scenario, &trials, report, seconds)
}

/// Joins a report with the truth.
pub fn score(
    scenario: &Scenario,
    trials: &[Trial],
    report: Value,
    seconds: f64,
) -> Result<Outcome, Box<dyn std::error::Error>> {
    let verdict = report["effect"].as_str().unwrap_or("?").to_string();
    let nominal_model = Augmented::new(&nominal(), &[], &[])?;
    let rmse_nominal = rmse_of(trials, &nominal_model)?;
    let mut covered = Vec::new();
    let (correct, parameter_errors, oracle) = match &scenario.truth {
        Truth::Null => (verdict == "none", vec![], rmse_nominal),
        Truth::Decoy(d) => {
            // The decoy's own prediction on the extracted shapes (the nominal model with the
            // decoy's change of ξ, as synth applies it): the scorer's floor for a decoy.
            let oracle = rmse_with(trials, &|alpha, rate| {
                let mut xi = nominal_model.predict(alpha, rate)?;
                match *d {
                    Decoy::None => {}
                    Decoy::SpeedGain { k, reference } => {
                        let speed = rate.iter().map(|v| v * v).sum::<f64>().sqrt();
                        xi.iter_mut()
                            .for_each(|v| *v *= 1.0 + k * (speed / reference - 1.0));
                    }
                    Decoy::BodyDrift { velocity } => {
                        xi[0] += velocity[0];
                        xi[1] += velocity[1];
                    }
                }
                Ok(xi)
            })?;
            let detectable = (rmse_nominal.powi(2) - oracle.powi(2)).max(0.0).sqrt() >= oracle;
            // An undetectable decoy (below the scorer's floor) may honestly be `none`.
            let ok = verdict == "unknown" || (!detectable && verdict == "none");
            (ok, vec![], oracle)
        }
        Truth::Effects(list) => {
            let mut names: Vec<&str> = list.iter().map(|(e, _)| e.name()).collect();
            names.sort_unstable();
            let mut said: Vec<&str> = verdict.split('+').collect();
            said.sort_unstable();
            let correct = names == said;
            let mut errs = Vec::new();
            if correct {
                // Relative error of each parameter; the frame offset as one vector (‖Δ‖ / ‖h‖).
                for (e, p) in list {
                    let est: Vec<f64> = e
                        .parameter_names()
                        .iter()
                        .map(|n| report["parameters"][*n].as_f64().unwrap_or(f64::NAN))
                        .collect();
                    for (n, truth_v) in e.parameter_names().iter().zip(p) {
                        let ci = &report["parameters"][format!("{n}_ci95")];
                        let (lo, hi) = (ci[0].as_f64(), ci[1].as_f64());
                        covered.push(matches!((lo, hi), (Some(lo), Some(hi)) if lo <= *truth_v && *truth_v <= hi));
                    }
                    if *e == Effect::FrameOffset {
                        let d: f64 = est
                            .iter()
                            .zip(p)
                            .map(|(a, b)| (a - b).powi(2))
                            .sum::<f64>()
                            .sqrt();
                        let n: f64 = p.iter().map(|b| b * b).sum::<f64>().sqrt();
                        errs.push(d / n);
                    } else {
                        errs.push((est[0] - p[0]).abs() / p[0].abs());
                    }
                }
            }
            let effects: Vec<Effect> = list.iter().map(|(e, _)| *e).collect();
            let params: Vec<f64> = list.iter().flat_map(|(_, p)| p.iter().copied()).collect();
            let oracle = rmse_of(trials, &Augmented::new(&nominal(), &effects, &params)?)?;
            (correct, errs, oracle)
        }
    };
    // The scorer's own floor: what the true model leaves on these extracted velocities
    // (noise and extraction error), never the diagnoser's estimate of it.
    let magnitude = if oracle.is_finite() {
        (rmse_nominal.powi(2) - oracle.powi(2)).max(0.0).sqrt() / oracle
    } else {
        f64::NAN
    };
    let oracle_shrink = if oracle.is_finite() {
        1.0 - oracle / rmse_nominal
    } else {
        f64::NAN
    };
    Ok(Outcome {
        scenario: scenario.clone(),
        verdict,
        correct,
        parameter_errors,
        covered,
        magnitude,
        shrink: report["gap"]["shrink"].as_f64().unwrap_or(f64::NAN),
        oracle_shrink,
        seconds,
        report,
    })
}

/// `name = value [lo, hi]` for each reported parameter (not the per-parameter details).
fn compact_parameters(p: &Value) -> String {
    const DETAILS: [&str; 8] = [
        "_ci95",
        "_stderr",
        "_source",
        "_at_bound",
        "_folds",
        "_direct",
        "_dynamic",
        "_agreement_z",
    ];
    let Some(obj) = p.as_object() else {
        return String::new();
    };
    obj.iter()
        .filter(|(k, _)| !DETAILS.iter().any(|d| k.ends_with(d)))
        .map(|(k, v)| match (v.as_f64(), obj.get(&format!("{k}_ci95"))) {
            (Some(x), Some(ci)) => format!(
                "{k} = {x:.4} [{:.4}, {:.4}]",
                ci[0].as_f64().unwrap_or(f64::NAN),
                ci[1].as_f64().unwrap_or(f64::NAN)
            ),
            _ => format!("{k} = {v}"),
        })
        .collect::<Vec<_>>()
        .join("; ")
}

/// Detection power against magnitude: of the single-effect scenarios whose magnitude (in the
/// scorer's floor) lies in each bin, the share whose verdict names the effect.
fn power_curve(singles: &[&Outcome]) -> Vec<Value> {
    const BINS: [(f64, f64); 6] = [
        (0.0, 0.25),
        (0.25, 0.5),
        (0.5, 1.0),
        (1.0, 2.0),
        (2.0, 4.0),
        (4.0, f64::INFINITY),
    ];
    BINS.iter()
        .map(|&(lo, hi)| {
            let in_bin: Vec<&&Outcome> = singles
                .iter()
                .filter(|o| o.magnitude >= lo && o.magnitude < hi)
                .collect();
            let found = in_bin.iter().filter(|o| o.correct).count();
            json!({
                "magnitude": [lo, if hi.is_finite() { json!(hi) } else { Value::Null }],
                "scenarios": in_bin.len(),
                "found": found,
                "power": if in_bin.is_empty() { Value::Null } else { json!(found as f64 / in_bin.len() as f64) },
            })
        })
        .collect()
}

/// The scorecard of a set of outcomes, as JSON and as a Markdown table.
pub fn scorecard(outcomes: &[Outcome]) -> (Value, String) {
    let nulls: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| o.scenario.truth == Truth::Null)
        .collect();
    let singles: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| matches!(&o.scenario.truth, Truth::Effects(l) if l.len() == 1))
        .collect();
    let decoys: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| matches!(o.scenario.truth, Truth::Decoy(_)))
        .collect();
    let frac = |v: &[&Outcome], f: &dyn Fn(&Outcome) -> bool| {
        if v.is_empty() {
            f64::NAN
        } else {
            v.iter().filter(|o| f(o)).count() as f64 / v.len() as f64
        }
    };
    let fpr = frac(&nulls, &|o| o.verdict != "none");
    let strong: Vec<&Outcome> = singles
        .iter()
        .copied()
        .filter(|o| o.magnitude >= 1.0)
        .collect();
    let accuracy = frac(&strong, &|o| o.correct);
    let mut errs: Vec<f64> = singles
        .iter()
        .filter(|o| o.magnitude >= 3.0)
        .flat_map(|o| o.parameter_errors.iter().copied())
        .collect();
    errs.sort_by(f64::total_cmp);
    let median_err = if errs.is_empty() {
        f64::NAN
    } else {
        errs[errs.len() / 2]
    };
    let mut ratios: Vec<f64> = strong
        .iter()
        .filter(|o| o.correct && o.oracle_shrink > 0.0)
        .map(|o| o.shrink / o.oracle_shrink)
        .collect();
    ratios.sort_by(f64::total_cmp);
    let median_ratio = if ratios.is_empty() {
        f64::NAN
    } else {
        ratios[ratios.len() / 2]
    };
    // Decoys are scored, like single effects, where the scorer's floor says they can be seen
    // (magnitude ≥ 1); below it `none` is as honest as `unknown`.
    let seen: Vec<&Outcome> = decoys
        .iter()
        .copied()
        .filter(|o| o.magnitude >= 1.0)
        .collect();
    let decoy_ok = frac(&seen, &|o| o.verdict == "unknown");
    let decoy_all = frac(&decoys, &|o| o.verdict == "unknown");
    let cover: Vec<bool> = singles
        .iter()
        .filter(|o| o.correct)
        .flat_map(|o| o.covered.iter().copied())
        .collect();
    let coverage = if cover.is_empty() {
        f64::NAN
    } else {
        cover.iter().filter(|c| **c).count() as f64 / cover.len() as f64
    };
    let artefact_rows: Vec<&Outcome> = outcomes
        .iter()
        .filter(|o| o.scenario.artefact != Artefact::None)
        .collect();
    let artefacts_ok = frac(&artefact_rows, &|o| o.correct);
    let card = json!({
        "scenarios": outcomes.len(),
        "false_positive_rate_null": fpr,
        "accuracy_single_effects_at_1x_floor": accuracy,
        "single_effects_at_1x_floor": strong.len(),
        "median_parameter_error_at_3x_floor": median_err,
        "median_shrink_over_oracle_shrink": median_ratio,
        "decoys_reported_unknown": decoy_ok,
        "decoys_at_1x_floor": seen.len(),
        "decoys_reported_unknown_all": decoy_all,
        "interval_coverage_single_effects": coverage,
        "intervals_scored": cover.len(),
        "artefact_scenarios_right": artefacts_ok,
        "artefact_scenarios": artefact_rows.len(),
        "seconds_mean": outcomes.iter().map(|o| o.seconds).sum::<f64>() / outcomes.len().max(1) as f64,
        "detection_power": power_curve(&singles),
    });
    let mut md = String::from(
        "| scenario | truth magnitude (× oracle floor) | verdict | correct | parameters | param. error | 95 % covers | shrink | oracle shrink | s |\n|---|---|---|---|---|---|---|---|---|---|\n",
    );
    for o in outcomes {
        md.push_str(&format!(
            "| {} | {:.2} | {} | {} | {} | {} | {} | {:.3} | {:.3} | {:.1} |\n",
            o.scenario.name,
            o.magnitude,
            o.verdict,
            if o.correct { "yes" } else { "**no**" },
            compact_parameters(&o.report["parameters"]),
            o.parameter_errors
                .iter()
                .map(|e| format!("{:.1} %", 100.0 * e))
                .collect::<Vec<_>>()
                .join(", "),
            o.covered
                .iter()
                .map(|c| if *c { "yes" } else { "**no**" })
                .collect::<Vec<_>>()
                .join(", "),
            o.shrink,
            o.oracle_shrink,
            o.seconds
        ));
    }
    md.push_str(
        "\nDetection power (single effects): the share of scenarios in each magnitude bin whose verdict names the effect.\n\n| magnitude (× floor) | scenarios | found | power |\n|---|---|---|---|\n",
    );
    for b in card["detection_power"].as_array().into_iter().flatten() {
        let lo = b["magnitude"][0].as_f64().unwrap_or(f64::NAN);
        let range = match b["magnitude"][1].as_f64() {
            Some(hi) => format!("{lo} – {hi}"),
            None => format!("≥ {lo}"),
        };
        md.push_str(&format!(
            "| {range} | {} | {} | {} |\n",
            b["scenarios"],
            b["found"],
            b["power"]
                .as_f64()
                .map_or("–".to_string(), |p| format!("{:.0} %", 100.0 * p))
        ));
    }
    (card, md)
}
