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

/// A field whose A_θ is the gradient of φ = 0.3 α₁α₂ + sin α₃ + 0.2 α₁² (x and y rows arbitrary).
#[derive(Debug)]
struct Gradient;

fn phi(a: &[f64]) -> f64 {
    0.3 * a[0] * a[1] + a[2].sin() + 0.2 * a[0] * a[0]
}

impl ConnectionSource for Gradient {
    fn connection_and_metric(&self, a: &[f64]) -> Result<(Matrix3xX<f64>, DMatrix<f64>)> {
        let mut m = Matrix3xX::zeros(3);
        let grad = [0.3 * a[1] + 0.4 * a[0], 0.3 * a[0], a[2].cos()];
        for c in 0..3 {
            m[(0, c)] = (a[c] + c as f64).cos();
            m[(1, c)] = 0.1 * a[(c + 1) % 3];
            m[(2, c)] = grad[c];
        }
        Ok((m, DMatrix::identity(3, 3)))
    }
    fn n_shapes(&self) -> usize {
        3
    }
}

impl ShapeField for Gradient {
    fn check_shape(&self, _alpha: &[f64]) -> Result<()> {
        Ok(())
    }
    fn field_name(&self) -> String {
        "gradient".into()
    }
}

#[test]
fn in_three_dimensions_the_rotation_is_the_gradient_part_of_a_theta() {
    // A_θ = ∇φ exactly: β_θ = φ − φ(0), A_opt,θ = 0; the Q1 nodal error falls as h².
    let err = |n: usize| -> f64 {
        let oc =
            OptimalCoordinatesNd::new(Arc::new(Gradient), n, &[(-1.0, 1.0); 3]).expect("coords");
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
    let system = chain(4);
    let oc =
        OptimalCoordinatesNd::new(Arc::new(system.clone()), 9, &[(-2.0, 2.0); 3]).expect("coords");
    let c = [0.25, -0.25, 0.75];
    let ccf = constraint_curvature(&system, &c).expect("CCF pairs");
    let (beta_c, _) = oc.beta(&c).expect("β(c)");
    let ad = se2::adjoint(&beta_c.inverse());
    for (p, (i, j)) in [(0, 1), (0, 2), (1, 2)].into_iter().enumerate() {
        let expect_unit: Vector3<f64> = ad * ccf[p];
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
        assert!(rel[1] < 0.7 * rel[0], "the error falls with R: {rel:?}");
    }
}

/// A field of one shape variable: A(α) = (cos α, 0.3 α, 0.5 + 0.2 α²).
#[derive(Debug)]
struct Line;

impl ConnectionSource for Line {
    fn connection_and_metric(&self, a: &[f64]) -> Result<(Matrix3xX<f64>, DMatrix<f64>)> {
        let m = Matrix3xX::from_column_slice(&[a[0].cos(), 0.3 * a[0], 0.5 + 0.2 * a[0] * a[0]]);
        Ok((m, DMatrix::identity(1, 1)))
    }
    fn n_shapes(&self) -> usize {
        1
    }
}

impl ShapeField for Line {
    fn check_shape(&self, _alpha: &[f64]) -> Result<()> {
        Ok(())
    }
    fn field_name(&self) -> String {
        "line".into()
    }
}

#[test]
fn one_shape_variable_is_gauge_trivial_and_its_optimal_connection_vanishes() {
    // Every connection on a line is a pure change of frame (β' solves an ODE), so the minimum
    // of ∫|A_opt|² is 0; the Q1 minimiser's A_opt falls as h (pointwise, J_β of the piecewise-
    // linear β is constant per cell: first order; 9 → 33 nodes divides h by 4).
    let worst = |n: usize| -> f64 {
        let oc = OptimalCoordinatesNd::new(Arc::new(Line), n, &[(-1.5, 1.5)]).expect("coords");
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
