//! The gait that would tell two effects apart.
//!
//! When another effect E reproduces much of the verdict V's signal on the recorded gaits
//! (`evidence.identifiability`), the data barely separate them. Each effect, at the parameters
//! the data give it (V's fit, and E's best mimicry of V), predicts the net displacement per
//! cycle of any gait γ,
//!
//!   g(γ) = Π_k exp(ξ(α(t_k), α̇(t_k)) Δt),  t_k = (k + ½)/n (midpoint rule, n = 256),
//!
//! with ξ the augmented model's body velocity ([`super::effects::Augmented::predict`]). The
//! separating gait maximises their difference
//!
//!   D(γ) = √(Δx² + Δy² + (Δθ/2)²)   (body lengths; θ weighted by half a body length)
//!
//! over a fixed family of excitations inside the shape window: circles of two radii and
//! ellipses at four tilts, centred on a 3 × 3 grid. Recording that gait makes the two
//! predictions differ most.
//!
//! In m > 2 shape variables the family is the same in every coordinate plane (α_i, α_j), the
//! other shape variables held at the window's centre, written as one-harmonic Fourier gaits
//! ([`candidate_gaits_nd`]): α_i = c_i + a cos τ cos 2πt − b sin τ sin 2πt,
//! α_j = c_j + a sin τ cos 2πt + b cos τ sin 2πt (the ellipse of semi-axes a, b tilted by τ,
//! run counter-clockwise as [`Gait::Ellipse`]). One shape variable has no loop, hence no net
//! motion and no separating gait.

use geoswim_core::{Gait, se2};
use nalgebra::{Isometry2, Vector3};

use super::effects::{Augmented, Effect};
use crate::error::{Error, Result};

/// A gait that separates two candidate explanations.
#[derive(Debug, Clone, PartialEq)]
pub struct Separation {
    /// The verdict's effect.
    pub effect: Effect,
    /// The effect that mimics it.
    pub rival: Effect,
    /// The share of the verdict's signal the rival reproduces on the recorded gaits.
    pub share: f64,
    /// The separating gait.
    pub gait: Gait,
    /// Net displacement per cycle predicted under the verdict minus under the rival.
    pub difference: Vector3<f64>,
    /// D of the separating gait, body lengths.
    pub separation: f64,
}

/// Net displacement per cycle of `gait` under `model` (module docs), one period of unit time.
pub fn net_motion(model: &Augmented, gait: &Gait) -> Result<Vector3<f64>> {
    let n = 256;
    let dt = 1.0 / n as f64;
    let mut g = Isometry2::identity();
    for k in 0..n {
        let (a, da) = gait.sample((k as f64 + 0.5) * dt);
        let xi = model.predict(&a, &da)?;
        g *= se2::exp(&(Vector3::new(xi[0], xi[1], xi[2]) * dt));
    }
    Ok(se2::coordinates(&g))
}

/// D of a displacement difference (module docs).
pub fn separation_of(d: &Vector3<f64>) -> f64 {
    (d.x * d.x + d.y * d.y + 0.25 * d.z * d.z).sqrt()
}

/// The candidate excitations inside the window `range` (two shape variables).
pub fn candidate_gaits(range: &[(f64, f64)]) -> Vec<Gait> {
    let (x0, x1) = range[0];
    let (y0, y1) = range[1];
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let half = 0.5 * (x1 - x0).min(y1 - y0);
    let mut out = Vec::new();
    for i in -1..=1 {
        for j in -1..=1 {
            let center = [cx + 0.35 * half * i as f64, cy + 0.35 * half * j as f64];
            for r in [0.3, 0.6] {
                out.push(Gait::circle(center, r * half));
            }
            for k in 0..4 {
                out.push(Gait::Ellipse {
                    center,
                    axes: [0.6 * half, 0.25 * half],
                    tilt: k as f64 * std::f64::consts::FRAC_PI_4,
                });
            }
        }
    }
    // keep what stays inside the window (the bounding circle of the largest axis)
    out.retain(|g| match g {
        Gait::Ellipse { center, axes, .. } => {
            let r = axes[0].max(axes[1]);
            center[0] - r >= x0 && center[0] + r <= x1 && center[1] - r >= y0 && center[1] + r <= y1
        }
        _ => true,
    });
    out
}

/// The candidate excitations of m > 2 shape variables inside the window `range` (module
/// docs): the 2-D family of [`candidate_gaits`] in each coordinate plane, as Fourier gaits.
pub fn candidate_gaits_nd(range: &[(f64, f64)]) -> Vec<Gait> {
    let m = range.len();
    let centre: Vec<f64> = range.iter().map(|(lo, hi)| 0.5 * (lo + hi)).collect();
    let mut out = Vec::new();
    for i in 0..m {
        for j in i + 1..m {
            for g in candidate_gaits(&[range[i], range[j]]) {
                let (c, axes, tilt) = match g {
                    Gait::Circle { center, radius } => (center, [radius, radius], 0.0),
                    Gait::Ellipse { center, axes, tilt } => (center, axes, tilt),
                    _ => continue,
                };
                let (st, ct) = tilt.sin_cos();
                let mut mean = centre.clone();
                mean[i] = c[0];
                mean[j] = c[1];
                let mut cos = vec![vec![0.0]; m];
                let mut sin = vec![vec![0.0]; m];
                cos[i][0] = axes[0] * ct;
                sin[i][0] = -axes[1] * st;
                cos[j][0] = axes[0] * st;
                sin[j][0] = axes[1] * ct;
                out.push(Gait::Fourier { mean, cos, sin });
            }
        }
    }
    out
}

/// The candidate gait of largest D between `verdict` and `rival` (module docs); `range` has
/// one (lo, hi) per shape variable, at least two.
pub fn separating_gait(
    verdict: &Augmented,
    rival: &Augmented,
    range: &[(f64, f64)],
) -> Result<(Gait, Vector3<f64>, f64)> {
    let candidates = match range.len() {
        2 => candidate_gaits(range),
        m if m > 2 => candidate_gaits_nd(range),
        m => {
            return Err(Error::invalid(
                "range",
                format!("separating gaits need at least 2 shape variables (a loop), got {m}"),
            ));
        }
    };
    let mut best: Option<(Gait, Vector3<f64>, f64)> = None;
    for g in candidates {
        let d = net_motion(verdict, &g)? - net_motion(rival, &g)?;
        let s = separation_of(&d);
        if best.as_ref().is_none_or(|b| s > b.2) {
            best = Some((g, d, s));
        }
    }
    best.ok_or_else(|| Error::invalid("range", "no candidate gait fits the window"))
}

#[cfg(test)]
mod tests {
    use super::*;
    use geoswim_core::{System, SystemSpec};

    #[test]
    fn net_motion_is_the_core_simulation_and_identical_models_do_not_separate() {
        let nominal = SystemSpec::preset("piecewise").expect("preset");
        let model = Augmented::new(&nominal, &[Effect::DragRatio], &[1.6]).expect("model");
        let gait = Gait::circle([0.5, -0.3], 2.0);
        let mut spec = nominal.clone();
        spec.drag_ratio = 1.6;
        let sim = System::new(spec)
            .expect("system")
            .simulate(&gait, &Default::default())
            .expect("simulate");
        let g = net_motion(&model, &gait).expect("net");
        assert!(
            (g - sim.displacement).norm() < 1e-4,
            "{g} vs {}",
            sim.displacement
        );
        // the same model twice: no gait separates it from itself
        let (_, d, s) =
            separating_gait(&model, &model, &[(-5.0, 5.0), (-5.0, 5.0)]).expect("separate");
        assert!(s == 0.0 && d.norm() == 0.0);
        // candidates stay inside the window
        for g in candidate_gaits(&[(-5.0, 5.0), (-5.0, 5.0)]) {
            for k in 0..64 {
                let (a, _) = g.sample(k as f64 / 64.0);
                assert!(a.iter().all(|v| v.abs() <= 5.0 + 1e-12), "{g:?}");
            }
        }
    }

    #[test]
    fn the_nd_candidates_are_the_planar_ellipses_in_every_plane() {
        // In 3 shape variables each candidate moves one coordinate plane and holds the third
        // variable at the centre; in its plane it traces the 2-D candidate (checked pointwise
        // against Gait::Ellipse / Gait::circle samples).
        let range = [(-3.0, 3.0), (-2.0, 4.0), (-1.0, 1.0)];
        let nd = candidate_gaits_nd(&range);
        let mut expected = 0;
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            let planar = candidate_gaits(&[range[i], range[j]]);
            let fixed = [0usize, 1, 2]
                .into_iter()
                .find(|&d| d != i && d != j)
                .expect("d");
            for (g2, gn) in planar.iter().zip(&nd[expected..]) {
                for s in 0..16 {
                    let t = s as f64 / 16.0;
                    let (a2, d2) = g2.sample(t);
                    let (an, dn) = gn.sample(t);
                    assert!((a2[0] - an[i]).abs() < 1e-12 && (a2[1] - an[j]).abs() < 1e-12);
                    assert!((d2[0] - dn[i]).abs() < 1e-9 && (d2[1] - dn[j]).abs() < 1e-9);
                    let c = 0.5 * (range[fixed].0 + range[fixed].1);
                    assert!((an[fixed] - c).abs() < 1e-15 && dn[fixed] == 0.0);
                }
            }
            expected += planar.len();
        }
        assert_eq!(nd.len(), expected);
    }

    #[test]
    fn the_separating_gait_separates_more_than_a_small_centred_circle() {
        // A drag ratio and a quadratic elongation that mimic each other on a circle.
        let nominal = SystemSpec::preset("piecewise").expect("preset");
        let drag = Augmented::new(&nominal, &[Effect::DragRatio], &[1.7]).expect("drag");
        let soft = Augmented::new(&nominal, &[Effect::ElongationQuadratic], &[0.01]).expect("soft");
        let range = [(-5.0, 5.0), (-5.0, 5.0)];
        let (gait, d, s) = separating_gait(&drag, &soft, &range).expect("separate");
        let small = Gait::circle([0.0, 0.0], 1.5);
        let d_small = net_motion(&drag, &small).expect("a") - net_motion(&soft, &small).expect("b");
        assert!(
            s > 2.0 * separation_of(&d_small),
            "{s} vs {}",
            separation_of(&d_small)
        );
        // D is what it says: recompute from the two models
        let again = net_motion(&drag, &gait).expect("a") - net_motion(&soft, &gait).expect("b");
        assert!((again - d).norm() < 1e-15);
    }
}
