//! Minimum-perturbation coordinates for m ≠ 2 (issue 18, `optimal_nd.rs`): the m = 2 values of
//! the planar module, a closed-form Hodge–Helmholtz split in 3-D, and the small-loop identity
//! in every coordinate plane of the four-link chain.

use std::sync::Arc;

use geoswim_core::{
    ConnectionSource, OptimalCoordinates, OptimalCoordinatesNd, Result, ShapeField, System,
    constraint_curvature, se2,
};
use nalgebra::{DMatrix, Matrix3xX, Vector3};

use crate::ndim::chain;

#[test]
fn for_two_shape_variables_the_nodal_values_are_the_planar_modules() {
    let system = System::preset("purcell").expect("purcell");
    let ranges = [(-2.0, 2.0), (-2.0, 2.0)];
    let planar = OptimalCoordinates::new(&system, 11, &ranges).expect("2-D");
    let nd = OptimalCoordinatesNd::new(Arc::new(system.clone()), 11, &ranges).expect("n-D");
    let mut worst = 0.0_f64;
    for k in 0..3 {
        for (a, b) in planar.nodal_beta()[k].iter().zip(&nd.nodal_beta()[k]) {
            worst = worst.max((a - b).abs());
        }
    }
    eprintln!("m = 2: nodal β of the n-D and planar solvers differ by {worst:.2e}");
    assert!(worst < 1e-10, "{worst}");
}

/// A and M at a shape.
type AAndM = (Matrix3xX<f64>, DMatrix<f64>);

/// A test field defined everywhere by a closed form: `connection_and_metric` of `m` shape
/// variables.
#[derive(Debug)]
struct ClosedForm {
    name: &'static str,
    m: usize,
    connection_and_metric: fn(&[f64]) -> AAndM,
}

impl ConnectionSource for ClosedForm {
    fn connection_and_metric(&self, a: &[f64]) -> Result<AAndM> {
        Ok((self.connection_and_metric)(a))
    }
    fn n_shapes(&self) -> usize {
        self.m
    }
}

impl ShapeField for ClosedForm {
    fn check_shape(&self, _alpha: &[f64]) -> Result<()> {
        Ok(())
    }
    fn field_name(&self) -> String {
        self.name.into()
    }
}

fn phi(a: &[f64]) -> f64 {
    0.3 * a[0] * a[1] + a[2].sin() + 0.2 * a[0] * a[0]
}

/// A field whose A_θ is the gradient of φ = 0.3 α₁α₂ + sin α₃ + 0.2 α₁² (x and y rows arbitrary).
const GRADIENT: ClosedForm = ClosedForm {
    name: "gradient",
    m: 3,
    connection_and_metric: |a| {
        let mut m = Matrix3xX::zeros(3);
        let grad = [0.3 * a[1] + 0.4 * a[0], 0.3 * a[0], a[2].cos()];
        for c in 0..3 {
            m[(0, c)] = (a[c] + c as f64).cos();
            m[(1, c)] = 0.1 * a[(c + 1) % 3];
            m[(2, c)] = grad[c];
        }
        (m, DMatrix::identity(3, 3))
    },
};

#[test]
fn in_three_dimensions_the_rotation_is_the_gradient_part_of_a_theta() {
    // A_θ = ∇φ exactly: β_θ = φ − φ(0), A_opt,θ = 0; the Q1 nodal error falls as h².
    let err = |n: usize| -> f64 {
        let oc =
            OptimalCoordinatesNd::new(Arc::new(GRADIENT), n, &[(-1.0, 1.0); 3]).expect("coords");
        let h = 2.0 / (n - 1) as f64;
        let mut worst = 0.0_f64;
        for (k, b) in oc.nodal_beta()[2].iter().enumerate() {
            let idx = [k / (n * n), (k / n) % n, k % n];
            let a: Vec<f64> = idx.iter().map(|&i| -1.0 + i as f64 * h).collect();
            worst = worst.max((b - (phi(&a) - phi(&[0.0; 3]))).abs());
        }
        let (pose, _) = oc.beta(&[0.0; 3]).expect("β at the reference");
        let c = se2::coordinates(&pose);
        assert!(c.norm() < 1e-12, "β(0) = identity: {c}");
        worst
    };
    let (coarse, fine) = (err(5), err(9));
    eprintln!("β_θ − (φ − φ(0)): {coarse:.2e} (h = 0.5), {fine:.2e} (h = 0.25)");
    assert!(fine < 5e-3, "{fine}");
    assert!(coarse / fine > 3.0, "second order: {coarse} → {fine}");
}

#[test]
fn the_small_loop_identity_holds_in_every_coordinate_plane() {
    // Four-link chain, β on a 9³ grid over [−2, 2]³ (cells of 0.5). A small counter-clockwise
    // circle of radius R in the plane (αᵢ, αⱼ) about a cell centre c moves the body, in optimal
    // coordinates, by πR² DA_opt,ij(c) + O(R³), with DA_opt = Ad_{β(c)⁻¹} DA_ij(c).
    // The expectation is the library's DA_opt (`ccf`), so this also checks that.
    let system = chain(4);
    let oc = OptimalCoordinatesNd::from_system(&system, 9, &[(-2.0, 2.0); 3]).expect("coords");
    let c = [0.25, -0.25, 0.75];
    let ccf_opt = oc.ccf(&c).expect("DA_opt pairs");
    let ccf_body = constraint_curvature(&system, &c).expect("CCF pairs");
    for (p, (i, j)) in [(0, 1), (0, 2), (1, 2)].into_iter().enumerate() {
        let expect_unit: Vector3<f64> = ccf_opt[p];
        let moved = (expect_unit - ccf_body[p]).norm();
        let loop_disp = |r: f64| -> Vector3<f64> {
            let steps = 4000;
            let mut g = nalgebra::Isometry2::identity();
            for s in 0..steps {
                let t = (s as f64 + 0.5) / steps as f64;
                let w = std::f64::consts::TAU;
                let mut a = c.to_vec();
                a[i] += r * (w * t).cos();
                a[j] += r * (w * t).sin();
                let mut da = vec![0.0; 3];
                da[i] = -r * w * (w * t).sin();
                da[j] = r * w * (w * t).cos();
                let aopt = oc.connection(&a).expect("A_opt");
                let xi = -(aopt * nalgebra::DVector::from_vec(da)) / steps as f64;
                g *= se2::exp(&Vector3::new(xi[0], xi[1], xi[2]));
            }
            se2::coordinates(&g)
        };
        let mut rel = Vec::new();
        for r in [0.04, 0.02] {
            let want = std::f64::consts::PI * r * r * expect_unit;
            let got = loop_disp(r);
            rel.push((got - want).norm() / want.norm());
        }
        eprintln!(
            "plane ({}, {}): DA_opt = {:.4e}, relative error {:.2e} (R = 0.04), {:.2e} (R = 0.02)",
            i + 1,
            j + 1,
            expect_unit.norm(),
            rel[0],
            rel[1]
        );
        assert!(expect_unit.norm() > 1e-3, "a plane that moves the body");
        assert!(rel[1] < 0.05, "{rel:?}");
        // the change of frame matters here: DA_opt differs from the body frame's DA by far more
        // than the identity's error, so the test tells the two apart
        assert!(
            moved > 10.0 * rel[1] * expect_unit.norm(),
            "{moved} vs {rel:?} of {}",
            expect_unit.norm()
        );
        assert!(rel[1] < 0.7 * rel[0], "the error falls with R: {rel:?}");
    }
}

/// A field of one shape variable: A(α) = (cos α, 0.3 α, 0.5 + 0.2 α²).
const LINE: ClosedForm = ClosedForm {
    name: "line",
    m: 1,
    connection_and_metric: |a| {
        let m = Matrix3xX::from_column_slice(&[a[0].cos(), 0.3 * a[0], 0.5 + 0.2 * a[0] * a[0]]);
        (m, DMatrix::identity(1, 1))
    },
};

#[test]
fn one_shape_variable_is_gauge_trivial_and_its_optimal_connection_vanishes() {
    // Every connection on a line is a pure change of frame (β' solves an ODE), so the minimum
    // of ∫|A_opt|² is 0; the Q1 minimiser's A_opt falls as h (pointwise, J_β of the piecewise-
    // linear β is constant per cell: first order; 9 → 33 nodes divides h by 4).
    let worst = |n: usize| -> f64 {
        let oc = OptimalCoordinatesNd::new(Arc::new(LINE), n, &[(-1.5, 1.5)]).expect("coords");
        (0..301)
            .map(|k| {
                let a = -1.5 + 3.0 * k as f64 / 300.0;
                oc.connection(&[a]).expect("A_opt").abs().max()
            })
            .fold(0.0, f64::max)
    };
    let (coarse, fine) = (worst(9), worst(33));
    eprintln!("m = 1: max |A_opt| {coarse:.2e} (9 nodes), {fine:.2e} (33 nodes); max |A| ≈ 0.95");
    assert!(fine < 0.15, "{fine}");
    assert!(coarse / fine > 3.0, "{coarse} → {fine}");
}

#[test]
fn da_opt_is_the_gauge_transform_of_da_in_every_plane() {
    // DA_opt from the library (Ad_{β⁻¹} DA, exact DA) against an independent construction:
    // fourth-order differences of A_opt = Ad_{β⁻¹}A − J_β inside one cell (where the
    // multilinear β is smooth), −(∂ᵢA_opt,ⱼ − ∂ⱼA_opt,ᵢ) + [A_opt,ᵢ, A_opt,ⱼ].
    let system = chain(4);
    let oc = OptimalCoordinatesNd::from_system(&system, 9, &[(-2.0, 2.0); 3]).expect("coords");
    let mut worst = 0.0_f64;
    for c in [[0.25, -0.25, 0.75], [-1.1, 0.6, 0.3], [1.3, 1.2, -0.8]] {
        let lib = oc.ccf(&c).expect("DA_opt");
        let a = oc.connection(&c).expect("A_opt");
        let d = geoswim_core::ccf::derivatives_of(&|y: &[f64]| oc.connection(y), &c, &[])
            .expect("differences");
        let by_differences = geoswim_core::ccf::curvature_from(&a, &d);
        let body = constraint_curvature(&system, &c).expect("DA");
        for p in 0..3 {
            let err = (lib[p] - by_differences[p]).norm() / lib[p].norm().max(1e-3);
            worst = worst.max(err);
            // and the transform is not the identity here
            assert!((lib[p] - body[p]).norm() > 1e-3, "pair {p} at {c:?}");
        }
    }
    eprintln!("DA_opt: Ad_(β⁻¹) DA vs differences of A_opt: worst relative {worst:.2e}");
    assert!(worst < 1e-7, "{worst}");
}

#[test]
fn the_displacement_in_optimal_coordinates_is_the_conjugated_body_displacement() {
    // `motion`'s β(α₀)⁻¹ g β(α₀) against an independent integration of ġ = g ξ̂_opt,
    // ξ_opt = −A_opt α̇, by midpoint exponential steps (A_opt jumps across cell faces: first
    // order there, so many steps and a loose tolerance).
    let system = chain(4);
    let oc = OptimalCoordinatesNd::from_system(&system, 7, &[(-1.5, 1.5); 3]).expect("coords");
    let gait = geoswim_core::Gait::Fourier {
        mean: vec![0.1, 0.0, -0.1],
        cos: vec![vec![0.8], vec![0.0], vec![-0.8]],
        sin: vec![vec![0.0], vec![0.8], vec![0.0]],
    };
    let body = system
        .simulate(&gait, &geoswim_core::SimulationSettings::default())
        .expect("body");
    let motion = oc.motion(&gait, &body).expect("optimal");
    let steps = 40_000;
    let mut g = nalgebra::Isometry2::identity();
    for s in 0..steps {
        let t = (s as f64 + 0.5) / steps as f64;
        let (alpha, rate) = gait.sample(t);
        let aopt = oc.connection(&alpha).expect("A_opt");
        let xi = -(aopt * nalgebra::DVector::from_vec(rate)) / steps as f64;
        g *= se2::exp(&Vector3::new(xi[0], xi[1], xi[2]));
    }
    let want = se2::coordinates(&g);
    let got = Vector3::from(motion.displacement);
    let b = body.displacement;
    eprintln!("optimal: conjugated {got:?}, integrated {want:?}; body {b:?}");
    assert!(
        (got - want).norm() < 1e-4 * want.norm().max(1e-2),
        "{got} vs {want}"
    );
    assert!((got - b).norm() > 1e-2, "the frames differ here");
    // the trajectory starts at the identity and ends at the displacement
    let first = motion.trajectory[0];
    assert!(first[1..].iter().all(|v| v.abs() < 1e-14), "{first:?}");
    let last = motion.trajectory.last().expect("samples");
    assert!((Vector3::new(last[1], last[2], last[3]) - got).norm() < 1e-12);
}
