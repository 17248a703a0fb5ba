//! Gait simulation: identities that any correct integration must satisfy.
use crate::common;
use common::*;
use geoswim_core::se2::coordinates;
use geoswim_core::{
    BaseFrame, Elongation, Gait, SimulationSettings, System, ccf::connection_derivatives,
};

fn settings() -> SimulationSettings {
    SimulationSettings::default()
}

#[test]
fn running_a_gait_backwards_gives_the_inverse_displacement() {
    for (name, gait) in [
        ("purcell", Gait::circle([0.0, 0.0], 1.0)),
        (
            "serpenoid",
            Gait::Ellipse {
                center: [1.0, -2.0],
                axes: [6.0, 3.0],
                tilt: 0.4,
            },
        ),
        ("piecewise", Gait::circle([0.5, 0.5], 2.0)),
    ] {
        let s = System::preset(name).expect("preset");
        let fwd = s.simulate(&gait, &settings()).expect("sim");
        let back = s.simulate(&gait.reversed(), &settings()).expect("sim");
        assert!(fwd.converged && back.converged);
        let product = coordinates(&(fwd.pose * back.pose));
        assert!(product.norm() < 1e-10, "{name}: g·g_rev = {product:?}");
        assert!((fwd.cost - back.cost).abs() < 1e-10);
        assert!((fwd.bvi + back.bvi).norm() < 1e-10);
    }
}

#[test]
fn re_timing_a_gait_leaves_its_cost_unchanged() {
    // α(t) and α(t + t²·... ) : a Fourier gait traversed with a non-uniform
    // phase τ(t) = t + 0.1 sin 2πt has the same path, so the same length and
    // displacement (different α̇, same geometry).
    let s = System::preset("serpenoid").expect("preset");
    let base = Gait::circle([0.0, 0.0], 6.0);
    let plain = s.simulate(&base, &settings()).expect("sim");
    struct Retimed(Gait);
    let retimed = Retimed(base.clone());
    let sample = |t: f64| {
        let w = 2.0 * std::f64::consts::PI;
        let tau = t + 0.1 * (w * t).sin();
        let dtau = 1.0 + 0.1 * w * (w * t).cos();
        let (a, d) = retimed.0.sample(tau);
        (a, d.into_iter().map(|x| x * dtau).collect::<Vec<_>>())
    };
    // integrate cost and displacement of the re-timed path directly
    let n = 4096;
    let mut cost = 0.0;
    for k in 0..n {
        let t = (k as f64 + 0.5) / n as f64;
        let (a, d) = sample(t);
        let m = s.metric(&a).expect("M");
        let r = nalgebra::DVector::from_vec(d);
        cost += (r.transpose() * m * &r)[(0, 0)].sqrt() / n as f64;
    }
    assert!(
        (cost - plain.cost).abs() < 1e-8 * plain.cost.max(1.0),
        "{cost} vs {}",
        plain.cost
    );
    let g = s.displacement_along(sample, 0.0, 1.0, 2048).expect("gait");
    assert!((coordinates(&g) - plain.displacement).norm() < 1e-8);
}

#[test]
fn out_and_back_along_the_same_path_returns_home() {
    // α(t) = c + d·sin²(πt)·(1, 0.5)… any path that retraces itself encloses no area.
    let s = preset_with("piecewise", |s| {
        s.elongation = Elongation::Quadratic { b: 0.05 }
    });
    let gait = Gait::Fourier {
        mean: vec![0.5, -0.5],
        cos: vec![vec![2.0, 0.3], vec![1.0, -0.4]],
        sin: vec![vec![0.0, 0.0], vec![0.0, 0.0]],
    };
    let r = s.simulate(&gait, &settings()).expect("sim");
    assert!(r.displacement.norm() < 1e-10, "{:?}", r.displacement);
    assert!(r.bvi.norm() < 1e-10);
    assert!(r.cost > 0.1);
}

#[test]
fn stokes_bvi_equals_the_area_integral_of_the_curl() {
    // BVI = −∮ A dα = −∬ (∂A₂/∂α₁ − ∂A₁/∂α₂) dα₁ dα₂ over the disc (CCW).
    for (name, center, radius) in [
        ("purcell", [0.3, -0.2], 1.0),
        ("serpenoid", [0.0, 0.0], 5.0),
    ] {
        let s = preset_with(name, |s| s.base_frame = BaseFrame::Center);
        let r = s
            .simulate(&Gait::circle(center, radius), &settings())
            .expect("sim");
        // polar Gauss–Legendre quadrature over the disc
        let g = geoswim_core::quadrature::GaussLegendre::new(24);
        let mut area = nalgebra::Vector3::zeros();
        let n_theta = 96;
        for (xr, wr) in g.nodes.iter().zip(&g.weights) {
            let rho = radius * xr;
            for k in 0..n_theta {
                let phi = 2.0 * std::f64::consts::PI * (k as f64 + 0.5) / n_theta as f64;
                let alpha = [center[0] + rho * phi.cos(), center[1] + rho * phi.sin()];
                let d = connection_derivatives(&s, &alpha).expect("derivatives");
                let curl = d[0].column(1) - d[1].column(0);
                area += curl * (wr * radius * rho * 2.0 * std::f64::consts::PI / n_theta as f64);
            }
        }
        let d = (r.bvi + area).norm();
        assert!(
            d < 1e-8,
            "{name}: BVI {:?} vs −∬curl {:?} ({d:e})",
            r.bvi,
            -area
        );
    }
}

#[test]
fn serpenoid_radius_six_circle_moves_forward() {
    // Reference program (center frame): net x ≈ +0.1647 per cycle for the
    // radius-6 circle; its circle runs clockwise from (−6, 0): α = (−6 cos t, 6 sin t).
    let s = preset_with("serpenoid", |s| s.base_frame = BaseFrame::Center);
    let theirs = Gait::Fourier {
        mean: vec![0.0, 0.0],
        cos: vec![vec![-6.0], vec![0.0]],
        sin: vec![vec![0.0], vec![6.0]],
    };
    let r = s.simulate(&theirs, &settings()).expect("sim");
    assert!(
        (r.displacement.x - 0.1647).abs() < 2e-4,
        "{:?}",
        r.displacement
    );
    // the exact com-mean frame gives the same length of translation (conjugation)
    let com = System::preset("serpenoid")
        .expect("preset")
        .simulate(&theirs, &settings())
        .expect("sim");
    let (a, b) = (r.displacement, com.displacement);
    assert!((a.xy().norm() - b.xy().norm()).abs() < 1e-3 && (a.z - b.z).abs() < 1e-10);
    assert!(
        com.displacement.x > 0.16,
        "com-mean must not reverse the motion: {:?}",
        com.displacement
    );
}

#[test]
fn bad_gaits_are_refused() {
    let s = System::preset("purcell").expect("preset");
    let three = Gait::Fourier {
        mean: vec![0.0; 3],
        cos: vec![vec![1.0]; 3],
        sin: vec![vec![0.0]; 3],
    };
    assert!(s.simulate(&three, &settings()).is_err());
    let nan = Gait::circle([f64::NAN, 0.0], 1.0);
    let e = s.simulate(&nan, &settings()).expect_err("nan");
    assert!(e.to_string().contains("gait.center"), "{e}");
    let singular = preset_with("piecewise", |s| s.drag_ratio = 0.0);
    let e = singular
        .simulate(&Gait::circle([0.0, 0.0], 0.0), &settings())
        .expect_err("singular");
    assert!(e.to_string().contains("along the gait at t ="), "{e}");
}
