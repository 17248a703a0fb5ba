use super::*;

#[test]
fn assignment_is_optimal_on_small_cases() {
    let cost = vec![
        vec![4.0, 1.0, 3.0],
        vec![2.0, 0.0, 5.0],
        vec![3.0, 2.0, 2.0],
    ];
    let sol = min_cost_assignment(&cost);
    let total: f64 = sol
        .iter()
        .enumerate()
        .map(|(r, c)| cost[r][c.expect("assigned")])
        .sum();
    assert_eq!(total, 5.0);
    // Rectangular both ways.
    let wide = vec![vec![9.0, 1.0, 8.0, 7.0], vec![1.0, 9.0, 8.0, 7.0]];
    assert_eq!(min_cost_assignment(&wide), vec![Some(1), Some(0)]);
    let tall: Vec<Vec<f64>> = (0..4)
        .map(|c| wide.iter().map(|r| r[c]).collect())
        .collect();
    assert_eq!(
        min_cost_assignment(&tall),
        vec![Some(1), Some(0), None, None]
    );
}

#[test]
fn procrustes_recovers_a_rotation() {
    let src = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.0, 2.0, 0.0]];
    let (s, c) = 0.7f64.sin_cos();
    let rot = |p: [f64; 3]| {
        [
            3.0 + c * p[0] - s * p[1],
            -1.0 + s * p[0] + c * p[1],
            p[2] + 0.5,
        ]
    };
    let dst: Vec<[f64; 3]> = src.iter().map(|&p| rot(p)).collect();
    let x = [0.3, -0.4, 0.0];
    let got = procrustes_apply(&src, &dst, x);
    let want = rot(x);
    for k in 0..3 {
        assert!((got[k] - want[k]).abs() < 1e-12, "{got:?} vs {want:?}");
    }
}
