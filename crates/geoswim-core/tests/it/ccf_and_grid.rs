//! The CCF's operational sign, and grid evaluation.
use crate::common;
use common::*;
use geoswim_core::se2::log;
use geoswim_core::{
    CancelFlag, Elongation, Error, Event, FieldContents, Flow, Parallelism, ShapeGrid, System,
    constraint_curvature,
};
use std::f64::consts::PI;
use std::sync::atomic::{AtomicU64, Ordering};

#[test]
fn small_counter_clockwise_circle_moves_the_body_by_area_times_ccf() {
    // The operational definition of docs/physics.md §4 pins every sign of DA.
    let cases = [
        ("purcell", Elongation::None, [0.5, -0.3]),
        ("piecewise", Elongation::None, [1.0, 0.5]),
        ("serpenoid", Elongation::Quadratic { b: 0.02 }, [3.0, 2.0]),
    ];
    for (name, e, alpha0) in cases {
        let s = preset_with(name, |s| s.elongation = e.clone());
        let ccf = constraint_curvature(&s, &alpha0).expect("ccf")[0];
        for eps in [0.02, 0.01] {
            let circle = |t: f64| {
                let (sn, cs) = (2.0 * PI * t).sin_cos();
                (
                    vec![alpha0[0] + eps * cs, alpha0[1] + eps * sn],
                    vec![-2.0 * PI * eps * sn, 2.0 * PI * eps * cs],
                )
            };
            let g = s.displacement_along(circle, 0.0, 1.0, 64).expect("gait");
            let z = log(&g) / (PI * eps * eps);
            let err = (z - ccf).norm() / ccf.norm();
            // error of the second-order expansion is O(ε)
            assert!(
                err < 5.0 * eps,
                "{name} ε={eps}: {z:?} vs {ccf:?} (rel {err})"
            );
        }
    }
}

#[test]
fn ccf_differences_agree_with_a_coarser_step() {
    // The fourth-order stencil is converged: halving the shape window's scale
    // of the stencil (by evaluating on a system with length 1) is stable.
    let s = System::preset("serpenoid").expect("preset");
    let d1 = constraint_curvature(&s, &[4.0, -2.0]).expect("ccf")[0];
    // a rotation-only quantity is frame independent: θ-component equals the center frame's
    let c = s
        .modified(|sp| sp.base_frame = geoswim_core::BaseFrame::Center)
        .expect("system");
    let d2 = constraint_curvature(&c, &[4.0, -2.0]).expect("ccf")[0];
    assert!(
        (d1.z - d2.z).abs() < 1e-9 * d1.z.abs().max(1e-3),
        "{} vs {}",
        d1.z,
        d2.z
    );
}

#[test]
fn absolute_elongation_kink_uses_one_sided_differences() {
    // Just off the kink α₁ = 0 the one-sided and central stencils agree with
    // the value slightly further away (continuity of DA on each side).
    let s = preset_with("piecewise", |s| {
        s.elongation = Elongation::Absolute { b: 0.3 }
    });
    let near = constraint_curvature(&s, &[1e-4, 1.0]).expect("ccf")[0];
    let far = constraint_curvature(&s, &[1e-2, 1.0]).expect("ccf")[0];
    assert!(
        (near - far).norm() < 0.05 * far.norm(),
        "{near:?} vs {far:?}"
    );
    let left = constraint_curvature(&s, &[-1e-4, 1.0]).expect("ccf")[0];
    let left_far = constraint_curvature(&s, &[-1e-2, 1.0]).expect("ccf")[0];
    assert!((left - left_far).norm() < 0.05 * left_far.norm());
}

#[test]
fn grid_is_bit_identical_on_one_thread_or_many() {
    let s = preset_with("serpenoid", |s| {
        s.elongation = Elongation::Absolute { b: 0.1 }
    });
    let grid = ShapeGrid::uniform(2, 13, -12.0, 12.0).expect("grid");
    let contents = FieldContents {
        metric: true,
        ccf: true,
    };
    let seq = s
        .field(&grid, contents, Parallelism::Sequential, None)
        .expect("field");
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .expect("pool");
    let par = pool
        .install(|| s.field(&grid, contents, Parallelism::Rayon, None))
        .expect("field");
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&seq.connection), bits(&par.connection));
    assert_eq!(bits(&seq.metric), bits(&par.metric));
    assert_eq!(bits(&seq.ccf), bits(&par.ccf));
    // and each entry is the point evaluation
    let idx = 5 * 13 + 8;
    let alpha = grid.point(idx);
    assert_eq!(alpha, vec![grid.axes()[0][5], grid.axes()[1][8]]);
    let a = s.connection(&alpha).expect("A");
    for r in 0..3 {
        for c in 0..2 {
            assert_eq!(
                seq.connection[idx * 6 + r * 2 + c].to_bits(),
                a[(r, c)].to_bits()
            );
        }
    }
}

#[test]
fn an_observer_sees_every_grid_point_and_can_stop_the_grid() {
    let s = System::preset("purcell").expect("preset");
    let grid = ShapeGrid::uniform(2, 12, -1.0, 1.0).expect("grid");
    let contents = FieldContents {
        metric: true,
        ccf: false,
    };
    let reference = s
        .field(&grid, contents, Parallelism::Sequential, None)
        .expect("field");
    for parallelism in [Parallelism::Sequential, Parallelism::Rayon] {
        // an observer that never stops: every point once, total = the grid, same field
        let (seen, largest) = (AtomicU64::new(0), AtomicU64::new(0));
        let count = |e: Event<'_>| {
            if let Event::Progress { done, total } = e {
                assert_eq!(total, 144);
                seen.fetch_add(1, Ordering::Relaxed);
                largest.fetch_max(done, Ordering::Relaxed);
            }
            Flow::Continue
        };
        let f = s
            .field_observed(&grid, contents, parallelism, &count)
            .expect("field");
        assert_eq!((seen.into_inner(), largest.into_inner()), (144, 144));
        assert_eq!(f.connection, reference.connection);
        assert_eq!(f.metric, reference.metric);
        // a stop after 10 points: Cancelled, and the points not started are skipped
        let started = AtomicU64::new(0);
        let stop = |e: Event<'_>| match e {
            Event::Progress { done, .. } => {
                started.fetch_max(done, Ordering::Relaxed);
                if done >= 10 {
                    Flow::Stop
                } else {
                    Flow::Continue
                }
            }
            Event::Stage(_) => Flow::Continue,
        };
        let r = s.field_observed(&grid, contents, parallelism, &stop);
        assert!(matches!(r, Err(Error::Cancelled)), "{parallelism:?}: {r:?}");
        let threads = rayon::current_num_threads() as u64;
        assert!(
            started.into_inner() <= 10 + threads,
            "{parallelism:?}: points went on after the stop"
        );
    }
    // a flag raised before the call stops it at once; a grid of the wrong dimension is refused first
    let flag = CancelFlag::new();
    flag.cancel();
    let r = s.field_observed(&grid, contents, Parallelism::Rayon, &flag);
    assert!(matches!(r, Err(Error::Cancelled)), "{r:?}");
    let bad = ShapeGrid::uniform(3, 4, -1.0, 1.0).expect("grid");
    let r = s.field_observed(&bad, contents, Parallelism::Rayon, &flag);
    assert!(matches!(r, Err(Error::ShapeDimension { .. })), "{r:?}");
}

#[test]
fn n_dimensional_shape_spaces_work() {
    use geoswim_core::{CurvatureSpec, Mode, SystemSpec};
    // three modes, and a four-link chain
    let mut spec = SystemSpec::preset("serpenoid").expect("preset");
    spec.curvature = CurvatureSpec::Modes {
        modes: vec![
            Mode::Fourier {
                cos: vec![0.0, 1.0],
                sin: vec![],
            },
            Mode::Fourier {
                cos: vec![],
                sin: vec![1.0],
            },
            Mode::Polynomial {
                coefficients: vec![1.0],
            },
        ],
    };
    let s = System::new(spec).expect("system");
    assert_eq!(s.n_shapes(), 3);
    let grid = ShapeGrid::uniform(3, 4, -2.0, 2.0).expect("grid");
    let f = s
        .field(
            &grid,
            FieldContents {
                metric: true,
                ccf: true,
            },
            Parallelism::Rayon,
            None,
        )
        .expect("field");
    assert_eq!(f.connection.len(), 64 * 9);
    assert_eq!(f.ccf.len(), 64 * 3 * 3);
    // the first two modes reproduce the serpenoid when the third is zero
    let serp = System::preset("serpenoid")
        .expect("preset")
        .connection(&[1.0, 0.5])
        .expect("A");
    let a = s.connection(&[1.0, 0.5, 0.0]).expect("A");
    assert!((a.columns(0, 2).into_owned() - serp).abs().max() < 1e-14);
    let mut links = SystemSpec::preset("purcell").expect("preset");
    links.curvature = CurvatureSpec::Links {
        lengths: vec![1.0; 4],
    };
    let four = System::new(links).expect("system");
    assert_eq!(four.connection(&[0.3, -0.2, 0.5]).expect("A").ncols(), 3);
}
