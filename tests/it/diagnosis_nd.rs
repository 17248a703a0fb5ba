//! The diagnosis in three shape variables (issue 18): a four-link chain filmed by a recorder
//! written here from the independent lumped-link model (`lumped_chain.rs` of the core's tests:
//! equal straight links, drag per link diag(l, r·l, r·l³/12)) — not by geoswim's `synth` — and
//! diagnosed against geoswim's nominal model of the same chain (examples/systems/four_link.toml,
//! drag ratio 2). A robot whose drag ratio is 3 must be named `drag-ratio` with r within a few
//! percent of 3; a robot that is the nominal model must get the verdict `none`.

use std::path::{Path, PathBuf};

use geoswim_core::SystemSpec;
use geoswim_datadriven::diagnose::{DiagnoseSettings, diagnose};
use geoswim_datadriven::markers::MarkerTrajectories;
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::trial::{Trial, TrialOptions, trial_from_markers};
use nalgebra::{DVector, Vector2};

use crate::lumped_chain::{fourier_path, lumped_chain_a_and_m};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// A 3-D Fourier gait: (mean, cos, sin) per joint.
pub(crate) type Fourier = (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>);

/// The gaits of the two logs: the travelling wave of examples/systems/four_link_gait.toml,
/// and a wave of other phase relations and amplitudes about a bent mean shape (so that the
/// logs cover different parts of shape space).
fn gaits() -> [Fourier; 2] {
    [
        (
            vec![0.0, 0.0, 0.0],
            vec![vec![0.8, 0.0], vec![0.0, 0.1], vec![-0.8, 0.0]],
            vec![vec![0.0, 0.1], vec![0.8, 0.0], vec![0.0, 0.0]],
        ),
        (
            vec![0.3, -0.2, 0.1],
            vec![vec![0.0, 0.15], vec![0.9, 0.0], vec![0.2, 0.0]],
            vec![vec![0.7, 0.0], vec![0.0, 0.0], vec![-0.6, 0.1]],
        ),
    ]
}

/// splitmix64: the recorder's noise (no dependence on geoswim's generator).
struct Noise(u64);

impl Noise {
    fn uniform(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        ((z >> 11) as f64 + 0.5) / (1u64 << 53) as f64
    }

    /// Box–Muller.
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

fn e(phi: f64) -> Vector2<f64> {
    Vector2::new(phi.cos(), phi.sin())
}

/// The backbone point at arc length u ∈ [−½, ½] (tail at −½) of the chain of N = m + 1 equal
/// links of total length 1 with joint angles `alpha`, in the lumped model's base frame: the
/// middle link's centre and angle (N odd), or the middle joint with the mean of its two
/// links' angles (N even).
fn backbone_point(alpha: &[f64], u: f64) -> Vector2<f64> {
    let n = alpha.len() + 1;
    let l = 1.0 / n as f64;
    let mut phi = vec![0.0; n];
    for k in 1..n {
        phi[k] = phi[k - 1] + alpha[k - 1];
    }
    // joints: the tail end of link k is j[k]; j[n] the head
    let mut joints = vec![Vector2::zeros(); n + 1];
    for k in 0..n {
        joints[k + 1] = joints[k] + e(phi[k]) * l;
    }
    let s = (u + 0.5).clamp(0.0, 1.0);
    let k = ((s / l).floor() as usize).min(n - 1);
    let p = joints[k] + e(phi[k]) * (s - k as f64 * l);
    let (origin, psi) = if n % 2 == 1 {
        (joints[n / 2] + e(phi[n / 2]) * (l / 2.0), phi[n / 2])
    } else {
        (joints[n / 2], 0.5 * (phi[n / 2 - 1] + phi[n / 2]))
    };
    let d = p - origin;
    let (sn, cs) = psi.sin_cos();
    Vector2::new(cs * d.x + sn * d.y, -sn * d.x + cs * d.y)
}

/// The recording of the lumped chain of drag ratio `r` running `gait` (period `period_s`,
/// `periods` of them) at `rate_hz`, filmed with `rig`: the world pose from classic RK4 on
/// (x, y, θ) with ξ = −A_lumped(α) α̇ (8 steps per frame), markers at the rig's arc positions
/// on the backbone, `noise_m` Gaussian noise per coordinate.
#[allow(clippy::too_many_arguments)]
pub(crate) fn record(
    rig: &Rig,
    r: f64,
    gait: &Fourier,
    period_s: f64,
    periods: f64,
    rate_hz: f64,
    noise_m: f64,
    seed: u64,
) -> (MarkerTrajectories, Vec<[f64; 3]>) {
    let (mean, cos, sin) = gait;
    let shape = |t: f64| {
        let (a, rate) = fourier_path(mean, cos, sin, t / period_s);
        (a, rate.iter().map(|d| d / period_s).collect::<Vec<_>>())
    };
    let pose_rate = |t: f64, g: [f64; 3]| -> [f64; 3] {
        let (a, rate) = shape(t);
        let (conn, _) = lumped_chain_a_and_m(&a, r);
        let xi = -(conn * DVector::from_vec(rate));
        let (s, c) = g[2].sin_cos();
        [c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[2]]
    };
    let scale = rig.body_length_m;
    let labels = rig.marker_labels();
    let marker_u: Vec<f64> = rig
        .actuators
        .iter()
        .flat_map(|a| a.marker_s.iter().copied())
        .collect();
    let mut out = MarkerTrajectories::new(labels);
    out.nominal_rate_hz = Some(rate_hz);
    let mut noise = Noise(seed);
    let n_frames = (periods * period_s * rate_hz).floor() as usize + 1;
    let dt = 1.0 / rate_hz;
    let sub = 8;
    let h = dt / sub as f64;
    let add = |g: [f64; 3], d: [f64; 3], s: f64| [0, 1, 2].map(|i| g[i] + s * d[i]);
    let mut g = [0.0f64; 3];
    let mut poses = Vec::with_capacity(n_frames);
    for k in 0..n_frames {
        let t = k as f64 * dt;
        if k > 0 {
            for q in 0..sub {
                let t0 = t - dt + q as f64 * h;
                let k1 = pose_rate(t0, g);
                let k2 = pose_rate(t0 + h / 2.0, add(g, k1, h / 2.0));
                let k3 = pose_rate(t0 + h / 2.0, add(g, k2, h / 2.0));
                let k4 = pose_rate(t0 + h, add(g, k3, h));
                g = [0, 1, 2].map(|i| g[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
            }
        }
        let (alpha, _) = shape(t);
        poses.push([scale * g[0], scale * g[1], g[2]]);
        let (s, c) = g[2].sin_cos();
        out.stamps_ns.push((t * 1e9).round() as i64);
        out.frame_numbers.push(k as u64);
        for &u in &marker_u {
            let p = backbone_point(&alpha, u);
            let world = [g[0] + c * p.x - s * p.y, g[1] + s * p.x + c * p.y];
            out.positions.push([
                scale * world[0] + noise_m * noise.normal(),
                scale * world[1] + noise_m * noise.normal(),
                0.02 + noise_m * noise.normal(),
            ]);
        }
    }
    (out, poses)
}

/// Two logs of the lumped chain of drag ratio `r` (0.3 mm marker noise, 100 Hz).
fn trials(r: f64) -> Vec<Trial> {
    let rig = Rig::from_toml_file(&root().join("examples/rigs/four_link.toml")).expect("rig");
    let nominal = SystemSpec::from_toml_file(&root().join("examples/systems/four_link.toml"))
        .expect("system");
    let mut options = TrialOptions::default();
    options.motion.base_frame = nominal.base_frame;
    gaits()
        .iter()
        .enumerate()
        .map(|(i, gait)| {
            let (raw, _) = record(&rig, r, gait, 2.0, 6.0, 100.0, 3e-4, 11 + i as u64);
            trial_from_markers(
                Path::new(&format!("lumped_r{r}_{i}.mcap")),
                &raw,
                &rig,
                &options,
            )
            .expect("trial")
        })
        .collect()
}

fn nominal() -> SystemSpec {
    SystemSpec::from_toml_file(&root().join("examples/systems/four_link.toml")).expect("system")
}

#[test]
fn the_recorder_films_the_chain_geoswim_models() {
    // The recorder's geometry against geoswim's: from noise-free markers geoswim extracts the
    // lumped chain's joint angles and its base-frame pose (the middle joint, the mean angle of
    // its two links), so both sides share the shape space and the body frame. The tolerance is
    // the Savitzky–Golay smoother's bias on this gait (~1e-5); a wrong frame or sign is ~0.1.
    let rig = Rig::from_toml_file(&root().join("examples/rigs/four_link.toml")).expect("rig");
    let (raw, poses) = record(&rig, 2.0, &gaits()[0], 2.0, 1.0, 100.0, 0.0, 1);
    let mut options = TrialOptions::default();
    options.motion.base_frame = nominal().base_frame;
    let trial = trial_from_markers(Path::new("clean.mcap"), &raw, &rig, &options).expect("trial");
    let (mean, cos, sin) = &gaits()[0];
    let (mut shape_err, mut pose_err, mut moved) = (0.0f64, 0.0f64, 0.0f64);
    for k in (10..trial.motion.len() - 10).step_by(7) {
        let (a, _) = fourier_path(mean, cos, sin, k as f64 / 100.0 / 2.0);
        for (x, y) in trial.motion.alpha_at(k).iter().zip(&a) {
            shape_err = shape_err.max((x - y).abs());
        }
        let p = trial.motion.pose[k];
        let l = rig.body_length_m;
        pose_err = pose_err
            .max(((p[0] - poses[k][0]) / l).abs())
            .max(((p[1] - poses[k][1]) / l).abs())
            .max((p[2] - poses[k][2]).abs());
        moved = moved.max((poses[k][0] / l).hypot(poses[k][1] / l));
    }
    assert!(
        shape_err < 1e-4,
        "extracted joint angles off by {shape_err} rad"
    );
    assert!(pose_err < 1e-4, "extracted pose off by {pose_err}");
    assert!(moved > 0.01, "the chain must move: {moved} body lengths");
}

#[test]
fn a_withheld_drag_ratio_in_three_shape_variables_is_named_and_estimated() {
    let d = diagnose(&nominal(), &trials(3.0), &DiagnoseSettings::default()).expect("diagnose");
    let report = d.report.to_json();
    eprintln!(
        "verdict {} ({}); parameters {}; where {}",
        report["effect"], report["why"], report["parameters"], report["where"]["nd"]
    );
    assert_eq!(d.report.effect, "drag-ratio", "{}", report["why"]);
    let r = report["parameters"]["r"].as_f64().expect("r");
    assert!((r - 3.0).abs() < 0.03 * 3.0, "r = {r}");
    // the gap was well above the noise and the verdict's held-out predictions bring it to it
    let (before, after) = (d.report.gap.before.gap_ratio, d.report.gap.after.gap_ratio);
    assert!(before > 2.0 && after < 1.3, "gap ratio {before} -> {after}");
    // the where-map is the m-D one: a 3-D grid, a projection per coordinate plane
    let nd = d.report.where_.nd.as_ref().expect("m-D where-map");
    assert_eq!(nd.shape_variables, 3);
    let planes: Vec<[usize; 2]> = d.report.where_.projections.iter().map(|p| p.pair).collect();
    assert_eq!(planes, [[1, 2], [1, 3], [2, 3]]);
    assert!(d.report.where_.shape_cells.iter().all(|c| c.len() == 4));
}

#[test]
fn the_nominal_chain_in_three_shape_variables_gets_the_verdict_none() {
    let d = diagnose(&nominal(), &trials(2.0), &DiagnoseSettings::default()).expect("diagnose");
    let report = d.report.to_json();
    eprintln!("verdict {} ({})", report["effect"], report["why"]);
    assert_eq!(d.report.effect, "none", "{}", report["why"]);
}
