//! Robots measured in a mode space: a chain of straight links driven along curvature modes
//! (the CMU modular snake of thesis §4.3.2, driven with serpenoid curvature).
//!
//! The robot has N links; the controller turns joint j (between links j and j+1, tail first)
//! by
//!
//! φⱼ = Σᵢ αᵢ Bⱼᵢ,  Bⱼᵢ = Kᵢ(mⱼ₊₁) − Kᵢ(mⱼ) = ∫_{mⱼ}^{mⱼ₊₁} κᵢ(u) du,
//!
//! with mⱼ the midpoint of link j's extent and Kᵢ the integral of mode κᵢ: the tangent angle
//! of the continuous modal curve sampled at the link midpoints. The shape variables are the
//! mode amplitudes α (m of them, m ≤ N − 1).
//!
//! Measuring: the joint angles φ measured from the markers are projected by least squares onto
//! the modes, α̂ = argmin ‖φ − Bα‖² = (BᵀB)⁻¹Bᵀφ ([`ModeProjection::project`]), and the
//! residual r = ‖φ − Bα̂‖ / √(N − 1) (RMS over the joints, radians) says how far the frame
//! leaves the mode space. It is 0 for a shape in the mode space, whatever the amplitudes; a
//! frame with r above the rig's `max_residual_rad` is excluded from every fit
//! ([`crate::motion`]).
//!
//! The model of such a robot is [`modal_robot`]: the core's link chain whose joint angles are
//! Bα ([`ModalChain`]), a system of m shape variables whose connection is exactly
//! A(α) = A_chain(Bα) B. The continuous modal system (the `serpenoid`) is its limit of many
//! links.

use std::sync::Arc;

use geoswim_core::{CurvatureBasis, CurvatureSpec, LinkChain, ModalBasis, Mode, System};
use nalgebra::DMatrix;

use crate::error::{Error, Result};
use crate::rig::{Rig, ShapeModel};

/// The least-squares projection of joint angles onto curvature modes.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeProjection {
    /// B, joints × modes: joint angle per unit mode amplitude.
    b: DMatrix<f64>,
    /// (BᵀB)⁻¹Bᵀ, modes × joints.
    pinv: DMatrix<f64>,
}

/// One frame projected onto the modes.
#[derive(Debug, Clone, PartialEq)]
pub struct ModalFit {
    /// The mode amplitudes α̂.
    pub alpha: Vec<f64>,
    /// RMS over the joints of φ − Bα̂, radians.
    pub residual_rad: f64,
}

/// Midpoints of the link extents.
fn midpoints(extents: &[(f64, f64)]) -> Vec<f64> {
    extents.iter().map(|&(lo, hi)| 0.5 * (lo + hi)).collect()
}

impl ModeProjection {
    /// The projection for links with reference extents `extents` (tail first, body lengths)
    /// and the modes `curvature`. Errors when the modes are not independent on these links
    /// (BᵀB singular: smallest singular value of B below 10⁻⁹ of the largest).
    pub fn new(curvature: &[Mode], extents: &[(f64, f64)]) -> Result<Self> {
        let basis = ModalBasis::new(curvature.to_vec())
            .map_err(|e| Error::invalid("modes.curvature", e.to_string()))?;
        let mids = midpoints(extents);
        let (nj, m) = (mids.len().saturating_sub(1), curvature.len());
        if nj == 0 || m > nj {
            return Err(Error::invalid(
                "modes.curvature",
                format!("{m} modes for {nj} joints: a projection needs 1 to {nj} modes"),
            ));
        }
        let b = DMatrix::from_fn(nj, m, |j, i| {
            basis.mode_integral(i, mids[j + 1]) - basis.mode_integral(i, mids[j])
        });
        let sv = b.clone().svd(false, false).singular_values;
        let (lo, hi) = sv
            .iter()
            .fold((f64::INFINITY, 0.0_f64), |(l, h), &s| (l.min(s), h.max(s)));
        if !(hi > 0.0 && lo > 1e-9 * hi) {
            return Err(Error::invalid(
                "modes.curvature",
                format!(
                    "the modes are not independent on {} links (singular values of B from {lo:.3e} to {hi:.3e})",
                    mids.len()
                ),
            ));
        }
        let bt = b.transpose();
        let gram = &bt * &b;
        let pinv = gram
            .cholesky()
            .map(|c| c.inverse() * &bt)
            .ok_or_else(|| Error::invalid("modes.curvature", "BᵀB is not positive definite"))?;
        Ok(ModeProjection { b, pinv })
    }

    /// The projection of a `link-modes` rig (its links at [`Rig::actuator_extents`]).
    pub fn for_rig(rig: &Rig) -> Result<Self> {
        let modes = match (&rig.modes, rig.shape_model) {
            (Some(m), ShapeModel::LinkModes) => m,
            _ => {
                return Err(Error::invalid(
                    "rig.shape_model",
                    format!(
                        "'{}' has no mode space (use link-modes with a [modes] table)",
                        rig.shape_model.as_str()
                    ),
                ));
            }
        };
        Self::new(&modes.curvature, &rig.actuator_extents())
    }

    /// Number of joints N − 1.
    pub fn n_joints(&self) -> usize {
        self.b.nrows()
    }

    /// Number of modes m.
    pub fn n_modes(&self) -> usize {
        self.b.ncols()
    }

    /// Bⱼᵢ: the angle of joint j per unit amplitude of mode i.
    pub fn joint_matrix(&self) -> &DMatrix<f64> {
        &self.b
    }

    /// The joint angles φ = Bα of amplitudes α.
    pub fn joints(&self, alpha: &[f64]) -> Vec<f64> {
        (0..self.n_joints())
            .map(|j| (0..self.n_modes()).map(|i| self.b[(j, i)] * alpha[i]).sum())
            .collect()
    }

    /// α̂ = (BᵀB)⁻¹Bᵀφ and the RMS residual of measured joint angles `phi` (radians).
    pub fn project(&self, phi: &[f64]) -> ModalFit {
        let alpha: Vec<f64> = (0..self.n_modes())
            .map(|i| {
                (0..self.n_joints())
                    .map(|j| self.pinv[(i, j)] * phi[j])
                    .sum()
            })
            .collect();
        let fitted = self.joints(&alpha);
        let ss: f64 = phi.iter().zip(&fitted).map(|(a, b)| (a - b).powi(2)).sum();
        ModalFit {
            alpha,
            residual_rad: (ss / self.n_joints() as f64).sqrt(),
        }
    }
}

/// A chain of straight links whose joint angles are Bα: a curvature basis of m mode amplitudes.
/// Kᵢ(u) = Σⱼ Bⱼᵢ Hⱼ(u), Hⱼ the chain's step at joint j (the core's [`LinkChain`], whose
/// computation frame sits on the middle link, or on the middle joint turned by half its angle).
#[derive(Debug, Clone)]
pub struct ModalChain {
    chain: LinkChain,
    b: DMatrix<f64>,
}

impl ModalChain {
    /// The chain of links with the given reference extents (tiling [−½, ½]) driven by `projection`.
    pub fn new(extents: &[(f64, f64)], projection: &ModeProjection) -> Result<Self> {
        let lengths: Vec<f64> = extents.iter().map(|&(lo, hi)| hi - lo).collect();
        let chain = LinkChain::new(&lengths)?;
        if chain.n_shapes() != projection.n_joints() {
            return Err(Error::invalid(
                "modes",
                format!(
                    "{} links but a projection of {} joints",
                    lengths.len(),
                    projection.n_joints()
                ),
            ));
        }
        Ok(ModalChain {
            chain,
            b: projection.joint_matrix().clone(),
        })
    }
}

impl CurvatureBasis for ModalChain {
    fn n_shapes(&self) -> usize {
        self.b.ncols()
    }
    fn origin(&self) -> f64 {
        self.chain.origin()
    }
    fn mode(&self, _i: usize, _u: f64) -> f64 {
        0.0
    }
    fn mode_integral(&self, i: usize, u: f64) -> f64 {
        (0..self.b.nrows())
            .map(|j| self.b[(j, i)] * self.chain.mode_integral(j, u))
            .sum()
    }
    fn breakpoints(&self) -> Vec<f64> {
        self.chain.breakpoints()
    }
    fn is_piecewise_constant(&self) -> bool {
        true
    }
    fn is_rigid_links(&self) -> bool {
        true
    }
}

/// The robot a `link-modes` rig measures: `system`'s drag, length and base frame on the rig's
/// chain of straight links, driven along the rig's modes ([`ModalChain`]); its shape variables
/// are the mode amplitudes. The system's elongation must be `none` (links do not stretch).
/// The spec's curvature is kept as `links` with the rig's link lengths, as a description; the
/// name is `<system>-on-<N>-links`.
pub fn modal_robot(system: &System, rig: &Rig) -> Result<System> {
    let projection = ModeProjection::for_rig(rig)?;
    let extents = rig.actuator_extents();
    let basis = ModalChain::new(&extents, &projection)?;
    let mut spec = system.spec().clone();
    spec.name = Some(format!("{}-on-{}-links", system.name(), extents.len()));
    spec.curvature = CurvatureSpec::Links {
        lengths: extents.iter().map(|&(lo, hi)| hi - lo).collect(),
    };
    Ok(System::with_basis(spec, Arc::new(basis))?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rig::RigModes;

    #[test]
    fn projection_recovers_amplitudes_and_measures_how_far_a_shape_leaves_the_modes() {
        let rig = Rig::link_modes(12, 0.9, RigModes::serpenoid());
        rig.validate("test").expect("valid");
        let p = ModeProjection::for_rig(&rig).expect("projection");
        assert_eq!((p.n_joints(), p.n_modes()), (11, 2));
        // closed form: B_j1 = [sin 2πu / 2π] between midpoints, B_j2 = [−cos 2πu / 2π]
        let tau = std::f64::consts::TAU;
        let m = |j: usize| -0.5 + (j as f64 + 0.5) / 12.0;
        for j in 0..11 {
            let b1 = ((tau * m(j + 1)).sin() - (tau * m(j)).sin()) / tau;
            let b2 = -((tau * m(j + 1)).cos() - (tau * m(j)).cos()) / tau;
            assert!((p.joint_matrix()[(j, 0)] - b1).abs() < 1e-14);
            assert!((p.joint_matrix()[(j, 1)] - b2).abs() < 1e-14);
        }
        for alpha in [[3.0, -7.5], [0.0, 0.0], [-11.0, 2.0]] {
            let fit = p.project(&p.joints(&alpha));
            assert!((fit.alpha[0] - alpha[0]).abs() < 1e-12, "{fit:?}");
            assert!((fit.alpha[1] - alpha[1]).abs() < 1e-12, "{fit:?}");
            assert!(fit.residual_rad < 1e-13, "{fit:?}");
        }
        // an off-mode shape: one joint bent by 0.5 rad leaves a residual near 0.5·√(9/11)/√11
        let mut phi = p.joints(&[3.0, -7.5]);
        phi[5] += 0.5;
        let fit = p.project(&phi);
        assert!(fit.residual_rad > 0.1, "{fit:?}");
    }

    #[test]
    fn dependent_modes_are_refused() {
        let modes = vec![
            Mode::Fourier {
                cos: vec![0.0, 1.0],
                sin: vec![],
            },
            Mode::Fourier {
                cos: vec![0.0, 2.0],
                sin: vec![],
            },
        ];
        let ext: Vec<(f64, f64)> = (0..6)
            .map(|i| (-0.5 + i as f64 / 6.0, -0.5 + (i + 1) as f64 / 6.0))
            .collect();
        let e = ModeProjection::new(&modes, &ext)
            .expect_err("dependent")
            .to_string();
        assert!(e.contains("not independent"), "{e}");
    }
}
