//! Curvature models: κ(α, u) = Σᵢ αᵢ κᵢ(u) (docs/physics.md §2).
//!
//! A model only has to say what its modes κᵢ(u) are and what their integrals
//! Kᵢ(u) = ∫_{u₀}^{u} κᵢ(v) dv are (the tangent angle is θ(α, u) = Σᵢ αᵢ Kᵢ(u));
//! the kinematics, the Jacobians and the connection are derived from that
//! generically ([`crate::backbone`], [`crate::connection`]). Concentrated
//! curvature (the joints of a link chain) enters Kᵢ as a step and leaves the
//! smooth part κᵢ zero.
//!
//! `u` is reference arc length in body lengths, u ∈ [−½, ½], tail first.

use std::f64::consts::PI;
use std::fmt::Debug;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// A curvature model: the small trait every backbone implements.
pub trait CurvatureBasis: Send + Sync + Debug {
    /// Number of shape variables m.
    fn n_shapes(&self) -> usize;
    /// Reference position u₀ of the computation frame (θ(u₀) = 0, p(u₀) = 0).
    fn origin(&self) -> f64 {
        0.0
    }
    /// Smooth part of mode i at u (per body length of reference arc).
    fn mode(&self, i: usize, u: f64) -> f64;
    /// Kᵢ(u) = ∫_{u₀}^{u} κᵢ, joints included as steps.
    fn mode_integral(&self, i: usize, u: f64) -> f64;
    /// Fixed points in (−½, ½) where the modes are not smooth (segment ends, joints).
    fn breakpoints(&self) -> Vec<f64>;
    /// True when every mode is constant between breakpoints.
    fn is_piecewise_constant(&self) -> bool;
    /// True for rigid link chains, whose curvature is concentrated in joints.
    fn is_rigid_links(&self) -> bool {
        false
    }
    /// Shape coordinates along which A has a kink when the elongation has a
    /// kink at curvature level `level` (piecewise-constant bases only):
    /// a list of (shape index, value).
    fn kink_planes(&self, level: f64) -> Vec<(usize, f64)> {
        if self.is_piecewise_constant() && !self.is_rigid_links() {
            (0..self.n_shapes()).map(|i| (i, level)).collect()
        } else {
            Vec::new()
        }
    }
}

/// One mode of a modal basis, as a function of u ∈ [−½, ½].
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Mode {
    /// κ(u) = a₀ + Σₙ aₙ cos(2πnu) + bₙ sin(2πnu), n ≥ 1; `cos` = [a₀, a₁, …],
    /// `sin` = [b₁, b₂, …].
    Fourier {
        /// Cosine coefficients a₀, a₁, …
        #[serde(default)]
        cos: Vec<f64>,
        /// Sine coefficients b₁, b₂, …
        #[serde(default)]
        sin: Vec<f64>,
    },
    /// κ(u) = Σₖ cₖ uᵏ.
    Polynomial {
        /// Coefficients c₀, c₁, …
        coefficients: Vec<f64>,
    },
}

impl Mode {
    fn value(&self, u: f64) -> f64 {
        match self {
            Mode::Fourier { cos, sin } => {
                let mut v = 0.0;
                for (n, a) in cos.iter().enumerate() {
                    v += a * (2.0 * PI * n as f64 * u).cos();
                }
                for (n, b) in sin.iter().enumerate() {
                    v += b * (2.0 * PI * (n + 1) as f64 * u).sin();
                }
                v
            }
            Mode::Polynomial { coefficients } => {
                coefficients.iter().rev().fold(0.0, |acc, c| acc * u + c)
            }
        }
    }

    /// An antiderivative F with F' = κ (any constant).
    fn antiderivative(&self, u: f64) -> f64 {
        match self {
            Mode::Fourier { cos, sin } => {
                let mut v = 0.0;
                for (n, a) in cos.iter().enumerate() {
                    if n == 0 {
                        v += a * u;
                    } else {
                        let k = 2.0 * PI * n as f64;
                        v += a * (k * u).sin() / k;
                    }
                }
                for (n, b) in sin.iter().enumerate() {
                    let k = 2.0 * PI * (n + 1) as f64;
                    v -= b * (k * u).cos() / k;
                }
                v
            }
            Mode::Polynomial { coefficients } => coefficients
                .iter()
                .enumerate()
                .map(|(k, c)| c * u.powi(k as i32 + 1) / (k as f64 + 1.0))
                .sum(),
        }
    }

    fn validate(&self, field: &str) -> Result<()> {
        let coeffs: Vec<f64> = match self {
            Mode::Fourier { cos, sin } => cos.iter().chain(sin).copied().collect(),
            Mode::Polynomial { coefficients } => coefficients.clone(),
        };
        if coeffs.is_empty() {
            return Err(Error::invalid(
                field,
                "a mode needs at least one coefficient",
            ));
        }
        if coeffs.iter().any(|c| !c.is_finite()) {
            return Err(Error::invalid(
                field,
                format!("non-finite coefficient in {coeffs:?}"),
            ));
        }
        Ok(())
    }
}

/// A smooth modal basis (the serpenoid, or modes given by the user).
#[derive(Debug, Clone, PartialEq)]
pub struct ModalBasis {
    modes: Vec<Mode>,
}

impl ModalBasis {
    /// A basis from its modes; at least one, each with finite coefficients.
    pub fn new(modes: Vec<Mode>) -> Result<Self> {
        if modes.is_empty() {
            return Err(Error::invalid(
                "curvature.modes",
                "at least one mode is needed",
            ));
        }
        for (i, m) in modes.iter().enumerate() {
            m.validate(&format!("curvature.modes[{i}]"))?;
        }
        Ok(Self { modes })
    }

    /// The serpenoid: κ = α₁ cos(2πu) + α₂ sin(2πu).
    pub fn serpenoid() -> Self {
        Self {
            modes: vec![
                Mode::Fourier {
                    cos: vec![0.0, 1.0],
                    sin: vec![],
                },
                Mode::Fourier {
                    cos: vec![],
                    sin: vec![1.0],
                },
            ],
        }
    }

    /// The modes.
    pub fn modes(&self) -> &[Mode] {
        &self.modes
    }
}

impl CurvatureBasis for ModalBasis {
    fn n_shapes(&self) -> usize {
        self.modes.len()
    }
    fn mode(&self, i: usize, u: f64) -> f64 {
        self.modes[i].value(u)
    }
    fn mode_integral(&self, i: usize, u: f64) -> f64 {
        self.modes[i].antiderivative(u) - self.modes[i].antiderivative(0.0)
    }
    fn breakpoints(&self) -> Vec<f64> {
        Vec::new()
    }
    fn is_piecewise_constant(&self) -> bool {
        false
    }
}

/// Piecewise-constant curvature: κ = αᵢ on segment i (tail first).
#[derive(Debug, Clone, PartialEq)]
pub struct PiecewiseConstant {
    /// Segment ends, −½ = e₀ < e₁ < … < e_N = ½.
    ends: Vec<f64>,
}

impl PiecewiseConstant {
    /// N segments of equal length.
    pub fn equal(segments: usize) -> Result<Self> {
        if segments == 0 {
            return Err(Error::invalid(
                "curvature.segments",
                "at least one segment is needed",
            ));
        }
        let ends = (0..=segments)
            .map(|i| -0.5 + i as f64 / segments as f64)
            .collect();
        Ok(Self { ends })
    }

    /// Segments with the given relative lengths (normalised to sum to one).
    pub fn with_lengths(lengths: &[f64]) -> Result<Self> {
        let ends = ends_from_lengths(lengths, "curvature.lengths")?;
        Ok(Self { ends })
    }

    /// Segment ends.
    pub fn ends(&self) -> &[f64] {
        &self.ends
    }
}

fn ends_from_lengths(lengths: &[f64], field: &str) -> Result<Vec<f64>> {
    if lengths.is_empty() {
        return Err(Error::invalid(field, "at least one length is needed"));
    }
    if lengths.iter().any(|l| !(l.is_finite() && *l > 0.0)) {
        return Err(Error::invalid(
            field,
            format!("lengths must be positive, got {lengths:?}"),
        ));
    }
    let total: f64 = lengths.iter().sum();
    let mut ends = vec![-0.5];
    let mut acc = 0.0;
    for l in lengths {
        acc += l / total;
        ends.push(acc - 0.5);
    }
    if let Some(last) = ends.last_mut() {
        *last = 0.5;
    }
    Ok(ends)
}

impl CurvatureBasis for PiecewiseConstant {
    fn n_shapes(&self) -> usize {
        self.ends.len() - 1
    }
    fn mode(&self, i: usize, u: f64) -> f64 {
        if u >= self.ends[i] && u < self.ends[i + 1] {
            1.0
        } else {
            0.0
        }
    }
    fn mode_integral(&self, i: usize, u: f64) -> f64 {
        let (a, b) = (self.ends[i], self.ends[i + 1]);
        u.clamp(a, b) - 0.0f64.clamp(a, b)
    }
    fn breakpoints(&self) -> Vec<f64> {
        self.ends[1..self.ends.len() - 1].to_vec()
    }
    fn is_piecewise_constant(&self) -> bool {
        true
    }
}

/// A chain of rigid straight links; shape variable i is the angle of joint i
/// (link i+1 relative to link i, tail first). The computation frame sits at
/// the midpoint of the middle link (odd count) or at the middle joint, turned
/// by half its angle (even count), as in the reference program.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkChain {
    ends: Vec<f64>,
    origin: f64,
    /// For each joint: its position and its step in Kᵢ on the far side.
    joints: Vec<f64>,
}

impl LinkChain {
    /// Links with the given relative lengths (normalised to sum to one); at least two.
    pub fn new(lengths: &[f64]) -> Result<Self> {
        if lengths.len() < 2 {
            return Err(Error::invalid(
                "curvature.lengths",
                format!(
                    "a link chain needs at least two links, got {}",
                    lengths.len()
                ),
            ));
        }
        let ends = ends_from_lengths(lengths, "curvature.lengths")?;
        let n = lengths.len();
        let origin = if n % 2 == 1 {
            0.5 * (ends[n / 2] + ends[n / 2 + 1])
        } else {
            ends[n / 2]
        };
        let joints = ends[1..n].to_vec();
        Ok(Self {
            ends,
            origin,
            joints,
        })
    }

    /// The Purcell three-link swimmer: three links of L/3.
    pub fn purcell() -> Self {
        let third = 1.0 / 3.0;
        Self {
            ends: vec![-0.5, -0.5 + third, 0.5 - third, 0.5],
            origin: 0.0,
            joints: vec![-0.5 + third, 0.5 - third],
        }
    }

    /// Link ends in reference arc length.
    pub fn ends(&self) -> &[f64] {
        &self.ends
    }
}

impl CurvatureBasis for LinkChain {
    fn n_shapes(&self) -> usize {
        self.joints.len()
    }
    fn origin(&self) -> f64 {
        self.origin
    }
    fn mode(&self, _i: usize, _u: f64) -> f64 {
        0.0
    }
    fn mode_integral(&self, i: usize, u: f64) -> f64 {
        let c = self.joints[i];
        if (c - self.origin).abs() < 1e-14 {
            if u > c { 0.5 } else { -0.5 }
        } else if c > self.origin {
            if u > c { 1.0 } else { 0.0 }
        } else if u < c {
            -1.0
        } else {
            0.0
        }
    }
    fn breakpoints(&self) -> Vec<f64> {
        self.joints.clone()
    }
    fn is_piecewise_constant(&self) -> bool {
        true
    }
    fn is_rigid_links(&self) -> bool {
        true
    }
}

/// Roots of κ(α, u) − level on (−½, ½) for a smooth basis: sampled sign changes
/// refined by bisection to machine precision.
pub fn curvature_level_crossings(
    basis: &dyn CurvatureBasis,
    alpha: &[f64],
    level: f64,
    samples: usize,
) -> Vec<f64> {
    let kappa = |u: f64| -> f64 {
        alpha
            .iter()
            .enumerate()
            .map(|(i, a)| a * basis.mode(i, u))
            .sum::<f64>()
            - level
    };
    let mut roots = Vec::new();
    let mut u_prev = -0.5;
    let mut f_prev = kappa(u_prev);
    for k in 1..=samples {
        let u = -0.5 + k as f64 / samples as f64;
        let f = kappa(u);
        if f_prev == 0.0 && k > 1 {
            roots.push(u_prev);
        } else if f_prev * f < 0.0 {
            let (mut a, mut b, mut fa) = (u_prev, u, f_prev);
            for _ in 0..200 {
                let mid = 0.5 * (a + b);
                if mid <= a || mid >= b {
                    break;
                }
                let fm = kappa(mid);
                if fm == 0.0 {
                    a = mid;
                    b = mid;
                    break;
                }
                if fa * fm < 0.0 {
                    b = mid;
                } else {
                    a = mid;
                    fa = fm;
                }
            }
            roots.push(0.5 * (a + b));
        }
        u_prev = u;
        f_prev = f;
    }
    roots
}

#[cfg(test)]
mod tests {
    use super::*;

    fn check_integral(basis: &dyn CurvatureBasis) {
        // Kᵢ' = κᵢ away from breakpoints (central differences), Kᵢ(u₀) = 0.
        for i in 0..basis.n_shapes() {
            assert!(basis.mode_integral(i, basis.origin() + 1e-15).abs() < 1e-12);
            for k in 0..50 {
                let u = -0.49 + 0.98 * k as f64 / 49.0 + 1e-3;
                if basis.breakpoints().iter().any(|b| (b - u).abs() < 1e-3) {
                    continue;
                }
                let h = 1e-5;
                let d = (basis.mode_integral(i, u + h) - basis.mode_integral(i, u - h)) / (2.0 * h);
                assert!((d - basis.mode(i, u)).abs() < 1e-7, "mode {i} at {u}");
            }
        }
    }

    #[test]
    fn mode_integrals_are_antiderivatives() {
        check_integral(&ModalBasis::serpenoid());
        check_integral(&PiecewiseConstant::equal(3).expect("valid"));
        check_integral(&LinkChain::purcell());
        let user = ModalBasis::new(vec![
            Mode::Polynomial {
                coefficients: vec![1.0, -2.0, 3.0],
            },
            Mode::Fourier {
                cos: vec![0.5, 0.0, 1.0],
                sin: vec![0.0, 2.0],
            },
        ])
        .expect("valid");
        check_integral(&user);
    }

    #[test]
    fn purcell_joint_angles_turn_tail_and_head() {
        let p = LinkChain::purcell();
        // tail link at −α₁, head link at +α₂ relative to the middle link
        assert_eq!(p.mode_integral(0, -0.4), -1.0);
        assert_eq!(p.mode_integral(0, 0.4), 0.0);
        assert_eq!(p.mode_integral(1, 0.4), 1.0);
        assert_eq!(p.mode_integral(1, -0.4), 0.0);
        let four = LinkChain::new(&[1.0; 4]).expect("valid");
        assert_eq!(four.origin(), 0.0);
        assert_eq!(four.mode_integral(1, 0.1), 0.5);
        assert_eq!(four.mode_integral(1, -0.1), -0.5);
    }

    #[test]
    fn level_crossings_of_serpenoid() {
        let b = ModalBasis::serpenoid();
        // κ = cos(2πu) vanishes at u = ±1/4
        let r = curvature_level_crossings(&b, &[1.0, 0.0], 0.0, 64);
        assert_eq!(r.len(), 2);
        assert!((r[0] + 0.25).abs() < 1e-14 && (r[1] - 0.25).abs() < 1e-14);
    }

    #[test]
    fn bad_bases_are_refused() {
        assert!(PiecewiseConstant::equal(0).is_err());
        assert!(LinkChain::new(&[1.0]).is_err());
        assert!(LinkChain::new(&[1.0, -1.0]).is_err());
        assert!(ModalBasis::new(vec![]).is_err());
        assert!(
            ModalBasis::new(vec![Mode::Polynomial {
                coefficients: vec![f64::NAN]
            }])
            .is_err()
        );
    }
}
