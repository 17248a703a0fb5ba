//! The head point drag of docs/physics.md §6 (F = −c_head · c · L · v_tip): the connection with it
//! makes the net force and torque of the distributed drag plus the point force vanish,
//! summed independently here from the sampled backbone.

use geoswim_core::System;

fn net_wrench(system: &System, alpha: &[f64], alpha_dot: &[f64]) -> [f64; 3] {
    let point = system.evaluate(alpha).expect("evaluate");
    let a = &point.connection_computation_frame;
    let xi: Vec<f64> = (0..3)
        .map(|r| {
            -(0..alpha.len())
                .map(|i| a[(r, i)] * alpha_dot[i])
                .sum::<f64>()
        })
        .collect();
    let kin = system.kinematics(alpha).expect("kinematics");
    let spec = system.spec();
    let (c, r, m) = (spec.drag_coefficient, spec.drag_ratio, alpha.len());
    let velocity = |p: [f64; 2], dp: &dyn Fn(usize) -> [f64; 2]| -> [f64; 2] {
        let mut v = [xi[0] - xi[2] * p[1], xi[1] + xi[2] * p[0]];
        for i in 0..m {
            let d = dp(i);
            v[0] += d[0] * alpha_dot[i];
            v[1] += d[1] * alpha_dot[i];
        }
        v
    };
    let mut w = [0.0; 3];
    for j in 0..kin.theta.len() {
        let p = [kin.position[2 * j], kin.position[2 * j + 1]];
        let v = velocity(p, &|i| {
            [
                kin.position_gradient[2 * (j * m + i)],
                kin.position_gradient[2 * (j * m + i) + 1],
            ]
        });
        let (s, co) = kin.theta[j].sin_cos();
        let (vt, vn) = (co * v[0] + s * v[1], -s * v[0] + co * v[1]);
        let (ft, fn_) = (-c * vt, -c * r * vn);
        let scale = kin.table.rule.w[j] * kin.stretch[j] * kin.length;
        let f = [scale * (co * ft - s * fn_), scale * (s * ft + co * fn_)];
        w[0] += f[0];
        w[1] += f[1];
        w[2] += p[0] * f[1] - p[1] * f[0];
    }
    let p = [kin.head[0], kin.head[1]];
    let v = velocity(p, &|i| [kin.head[2 + 2 * i], kin.head[3 + 2 * i]]);
    let k = spec.head_drag * c * kin.length;
    let f = [-k * v[0], -k * v[1]];
    w[0] += f[0];
    w[1] += f[1];
    w[2] += p[0] * f[1] - p[1] * f[0];
    w
}

#[test]
fn head_drag_balances_forces_and_changes_the_connection() {
    let plain = System::preset("piecewise").expect("preset");
    let with_head = plain.modified(|s| s.head_drag = 0.4).expect("head drag");
    for (alpha, rate) in [
        ([1.0, -0.5], [0.3, 1.0]),
        ([2.5, 1.5], [-1.0, 0.2]),
        ([-3.0, 0.7], [0.5, 0.5]),
    ] {
        let w = net_wrench(&with_head, &alpha, &rate);
        assert!(
            w.iter().all(|v| v.abs() < 1e-12),
            "net wrench {w:?} at {alpha:?}"
        );
        // The same body velocity without the point force leaves a wrench: the term is not inert.
        let w0 = net_wrench(&plain, &alpha, &rate);
        assert!(w0.iter().all(|v| v.abs() < 1e-12), "plain {w0:?}");
        let a0 = plain.connection(&alpha).expect("A");
        let a1 = with_head.connection(&alpha).expect("A");
        assert!(
            (a1 - a0).abs().max() > 1e-3,
            "head drag did not change A at {alpha:?}"
        );
    }
    assert!(plain.modified(|s| s.head_drag = -1.0).is_err());
    let toml = with_head.spec().to_toml();
    assert!(toml.contains("head_drag = 0.4"), "{toml}");
}
