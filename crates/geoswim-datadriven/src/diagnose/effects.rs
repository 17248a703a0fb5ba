//! The library of unmodelled effects: each a transformation of the nominal model with parameters.
//!
//! | effect | parameters | transformation |
//! |---|---|---|
//! | `elongation` (quadratic) | b | λ = 1 + b κ² (docs/physics.md §2) |
//! | `elongation` (absolute) | b | λ = 1 + b \|κ\| |
//! | `drag-ratio` | r | lateral : longitudinal drag ratio r |
//! | `head-drag` | c_head | isotropic point drag at the head tip, F = −c_head c L v_tip (§6) |
//! | `frame-offset` | dx, dy, dθ | the measured body frame is the model's base frame moved by a constant h = (dx, dy, dθ) (body lengths, rad): ξ_meas = Ad_{h⁻¹} ξ_model |
//!
//! System effects are applied by editing the nominal [`SystemSpec`], so an
//! effect with its parameters *is* the core's model with those parameters
//! (tested against it); the frame offset acts on the predicted velocity.

use geoswim_core::{Elongation, System, SystemSpec, se2};
use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};

/// One effect of the library.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Effect {
    /// λ = 1 + b κ².
    ElongationQuadratic,
    /// λ = 1 + b |κ|.
    ElongationAbsolute,
    /// Drag ratio r.
    DragRatio,
    /// Head point drag c_head.
    HeadDrag,
    /// Constant body-frame offset (dx, dy, dθ).
    FrameOffset,
}

/// Every effect, in reporting order.
pub const ALL_EFFECTS: [Effect; 5] = [
    Effect::ElongationQuadratic,
    Effect::ElongationAbsolute,
    Effect::DragRatio,
    Effect::HeadDrag,
    Effect::FrameOffset,
];

impl Effect {
    /// The effect's name in docs/interfaces.md §7.
    pub fn name(self) -> &'static str {
        match self {
            Effect::ElongationQuadratic | Effect::ElongationAbsolute => "elongation",
            Effect::DragRatio => "drag-ratio",
            Effect::HeadDrag => "head-drag",
            Effect::FrameOffset => "frame-offset",
        }
    }

    /// A label that tells the two elongation kinds apart.
    pub fn label(self) -> &'static str {
        match self {
            Effect::ElongationQuadratic => "elongation (quadratic)",
            Effect::ElongationAbsolute => "elongation (absolute)",
            other => other.name(),
        }
    }

    /// Parameter names.
    pub fn parameter_names(self) -> &'static [&'static str] {
        match self {
            Effect::ElongationQuadratic | Effect::ElongationAbsolute => &["b"],
            Effect::DragRatio => &["r"],
            Effect::HeadDrag => &["c_head"],
            Effect::FrameOffset => &["dx", "dy", "dtheta"],
        }
    }

    /// Number of parameters.
    pub fn n_params(self) -> usize {
        self.parameter_names().len()
    }

    /// The parameters at which the effect is absent (the nominal model's own values).
    pub fn nominal(self, spec: &SystemSpec) -> Vec<f64> {
        match self {
            Effect::ElongationQuadratic => vec![match spec.elongation {
                Elongation::Quadratic { b } => b,
                _ => 0.0,
            }],
            Effect::ElongationAbsolute => vec![match spec.elongation {
                Elongation::Absolute { b } => b,
                _ => 0.0,
            }],
            Effect::DragRatio => vec![spec.drag_ratio],
            Effect::HeadDrag => vec![spec.head_drag],
            Effect::FrameOffset => vec![0.0; 3],
        }
    }

    /// Box bounds of each parameter (physically sensible ranges).
    pub fn bounds(self) -> Vec<(f64, f64)> {
        match self {
            Effect::ElongationQuadratic => vec![(-0.02, 0.5)],
            Effect::ElongationAbsolute => vec![(-0.1, 1.0)],
            Effect::DragRatio => vec![(0.3, 20.0)],
            Effect::HeadDrag => vec![(0.0, 5.0)],
            Effect::FrameOffset => vec![(-0.5, 0.5), (-0.5, 0.5), (-1.0, 1.0)],
        }
    }

    /// Whether the effect changes the system (as opposed to the frame only).
    pub fn edits_system(self) -> bool {
        self != Effect::FrameOffset
    }
}

/// A set of effects with parameters applied to a nominal model.
#[derive(Debug, Clone)]
pub struct Augmented {
    /// The system with the system effects applied.
    pub system: System,
    /// Ad_{h⁻¹} of the frame offset (identity without one).
    pub frame_map: Matrix3<f64>,
}

/// The nominal spec with the system effects of `effects` set to `params` (concatenated in
/// order), and Ad_{h⁻¹} of the frame offset among them (identity without one).
pub fn apply(
    nominal: &SystemSpec,
    effects: &[Effect],
    params: &[f64],
) -> Result<(SystemSpec, Matrix3<f64>)> {
    let needed: usize = effects.iter().map(|e| e.n_params()).sum();
    if needed != params.len() {
        return Err(Error::invalid(
            "effect parameters",
            format!("{} values for {needed} parameters", params.len()),
        ));
    }
    let mut spec = nominal.clone();
    let mut frame_map = Matrix3::identity();
    let mut k = 0;
    for &e in effects {
        let p = &params[k..k + e.n_params()];
        k += e.n_params();
        match e {
            Effect::ElongationQuadratic => spec.elongation = Elongation::Quadratic { b: p[0] },
            Effect::ElongationAbsolute => spec.elongation = Elongation::Absolute { b: p[0] },
            Effect::DragRatio => spec.drag_ratio = p[0],
            Effect::HeadDrag => spec.head_drag = p[0],
            Effect::FrameOffset => {
                let h = se2::pose(p[0], p[1], p[2]);
                frame_map = se2::adjoint(&h.inverse());
            }
        }
    }
    Ok((spec, frame_map))
}

impl Augmented {
    /// The nominal spec with `effects` set to `params` (concatenated in order).
    pub fn new(nominal: &SystemSpec, effects: &[Effect], params: &[f64]) -> Result<Self> {
        let (spec, frame_map) = apply(nominal, effects, params)?;
        Ok(Augmented {
            system: System::new(spec)?,
            frame_map,
        })
    }

    /// Predicted body velocity ξ = Ad_{h⁻¹}(−A(α) α̇) in the measured frame (body lengths/s, rad/s).
    pub fn predict(&self, alpha: &[f64], alpha_dot: &[f64]) -> Result<[f64; 3]> {
        let a = self.system.connection(alpha)?;
        let mut xi = Vector3::zeros();
        for i in 0..alpha.len() {
            xi -= a.column(i) * alpha_dot[i];
        }
        let v = self.frame_map * xi;
        Ok([v.x, v.y, v.z])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_system_effect_is_the_core_model_with_that_parameter() {
        let nominal = SystemSpec::preset("piecewise").expect("preset");
        let alpha = [1.3, -0.7];
        let rate = [0.4, 1.1];
        type Edit = Box<dyn Fn(&mut SystemSpec)>;
        let cases: [(Effect, f64, Edit); 4] = [
            (
                Effect::ElongationQuadratic,
                0.05,
                Box::new(|s| s.elongation = Elongation::Quadratic { b: 0.05 }),
            ),
            (
                Effect::ElongationAbsolute,
                0.2,
                Box::new(|s| s.elongation = Elongation::Absolute { b: 0.2 }),
            ),
            (Effect::DragRatio, 1.8, Box::new(|s| s.drag_ratio = 1.8)),
            (Effect::HeadDrag, 0.3, Box::new(|s| s.head_drag = 0.3)),
        ];
        for (effect, value, edit) in cases {
            let aug = Augmented::new(&nominal, &[effect], &[value]).expect("augmented");
            let mut spec = nominal.clone();
            edit(&mut spec);
            let core = System::new(spec).expect("core");
            let a = core.connection(&alpha).expect("A");
            let expect: Vec<f64> = (0..3)
                .map(|r| -(a[(r, 0)] * rate[0] + a[(r, 1)] * rate[1]))
                .collect();
            let got = aug.predict(&alpha, &rate).expect("predict");
            assert_eq!(got.to_vec(), expect, "{effect:?}");
        }
        // At their nominal values the effects are absent.
        let plain = Augmented::new(&nominal, &[], &[])
            .expect("plain")
            .predict(&alpha, &rate)
            .expect("p");
        for e in ALL_EFFECTS {
            let p = e.nominal(&nominal);
            let got = Augmented::new(&nominal, &[e], &p)
                .expect("nominal")
                .predict(&alpha, &rate)
                .expect("p");
            assert_eq!(got, plain, "{e:?}");
        }
    }

    #[test]
    fn frame_offset_is_the_exact_change_of_body_frame() {
        // A body moving with ξ in frame B; frame M = B h moves with Ad_{h⁻¹} ξ: check by
        // integrating both over a short time and comparing g_M = g_B h.
        let nominal = SystemSpec::preset("piecewise").expect("preset");
        let p = [0.05, -0.02, 0.1];
        let aug = Augmented::new(&nominal, &[Effect::FrameOffset], &p).expect("offset");
        let plain = Augmented::new(&nominal, &[], &[]).expect("plain");
        let (alpha, rate) = ([0.5, 1.0], [1.0, -0.3]);
        let xb = Vector3::from(plain.predict(&alpha, &rate).expect("b"));
        let xm = Vector3::from(aug.predict(&alpha, &rate).expect("m"));
        let h = se2::pose(p[0], p[1], p[2]);
        let dt = 1e-3;
        let gb = se2::exp(&(xb * dt));
        let gm = h.inverse() * gb * h;
        let expect = se2::log(&gm) / dt;
        assert!((expect - xm).abs().max() < 1e-12, "{expect} vs {xm}");
    }
}
