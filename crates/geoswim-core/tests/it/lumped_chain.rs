//! An independent lumped-link model of an N-link chain and a fixed-step RK4 integration of
//! its motion: the oracle of the m-dimensional tests (issue 18). Self-contained (nalgebra
//! only), so the CLI's tests include the same file (`#[path]`); it shares no code with
//! geoswim's quadrature, frames or Magnus integrator.
//!
//! The chain: N equal straight links of length l = 1/N (body length 1, drag coefficient 1),
//! tail first; shape variable j is the angle of joint j (link j+1 relative to link j), so the
//! link angles are φ₁ = 0, φₖ₊₁ = φₖ + αₖ, and the link midpoints pₖ₊₁ = pₖ + l/2 (e(φₖ) +
//! e(φₖ₊₁)), e(φ) = (cos φ, sin φ). Each link drags at its midpoint with the diagonal
//! resistance diag(l, r·l, r·l³/12) in its own frame (longitudinal, lateral, rotational).
//!
//! The base frame sits at the backbone's midpoint: the middle link's centre and angle (N odd),
//! or the middle joint with the mean of its two links' angles (N even). With ψ its angle and
//! q_k = R(−ψ)(p_k − p_mid), θ_k = φ_k − ψ the links seen from it, link k moves with the body
//! velocity T_k (ξ, α̇) in its own frame:
//!
//! T_k = [R(−θ_k) (v + ω J q_k + ∂q_k/∂α α̇) ; ω + ∂θ_k/∂α α̇],  J = [[0, −1], [1, 0]],
//!
//! the dissipation matrix is D = Σ T_kᵀ diag(l, r l, r l³/12) T_k, and force balance on the
//! body, D_ξξ ξ + D_ξα α̇ = 0, gives A = D_ξξ⁻¹ D_ξα (ξ = −A α̇) and the power metric
//! M = D_αα − D_αξ D_ξξ⁻¹ D_ξα.
#![allow(dead_code, missing_docs)]

use nalgebra::{DMatrix, DVector, Matrix2, Vector2};

fn e(phi: f64) -> Vector2<f64> {
    Vector2::new(phi.cos(), phi.sin())
}

fn e_perp(phi: f64) -> Vector2<f64> {
    Vector2::new(-phi.sin(), phi.cos())
}

/// (A, M) of the lumped N-link chain (N = `alpha.len() + 1`) at the joint angles `alpha`,
/// drag ratio `r`: A is 3 × m (rows x, y, θ), M is m × m.
pub fn lumped_chain_a_and_m(alpha: &[f64], r: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let m = alpha.len();
    let n = m + 1;
    let l = 1.0 / n as f64;
    // link angles and their gradients (∂φ_k/∂α_j = 1 for j < k)
    let mut phi = vec![0.0; n];
    for k in 1..n {
        phi[k] = phi[k - 1] + alpha[k - 1];
    }
    let dphi = |k: usize, j: usize| if j < k { 1.0 } else { 0.0 };
    // link midpoints and their gradients
    let mut p = vec![Vector2::zeros(); n];
    let mut dp = vec![vec![Vector2::zeros(); m]; n];
    for k in 1..n {
        p[k] = p[k - 1] + (e(phi[k - 1]) + e(phi[k])) * (l / 2.0);
        for j in 0..m {
            dp[k][j] = dp[k - 1][j]
                + (e_perp(phi[k - 1]) * dphi(k - 1, j) + e_perp(phi[k]) * dphi(k, j)) * (l / 2.0);
        }
    }
    // the base frame: position, angle and their gradients
    let (pm, psi, dpm, dpsi): (Vector2<f64>, f64, Vec<Vector2<f64>>, Vec<f64>) = if n % 2 == 1 {
        let c = n / 2;
        (
            p[c],
            phi[c],
            dp[c].clone(),
            (0..m).map(|j| dphi(c, j)).collect(),
        )
    } else {
        // the middle joint: the front end of link n/2 − 1 (0-based), mean angle of the two links
        let c = n / 2 - 1;
        let pos = p[c] + e(phi[c]) * (l / 2.0);
        let dpos = (0..m)
            .map(|j| dp[c][j] + e_perp(phi[c]) * (dphi(c, j) * l / 2.0))
            .collect();
        let ang = 0.5 * (phi[c] + phi[c + 1]);
        let dang = (0..m)
            .map(|j| 0.5 * (dphi(c, j) + dphi(c + 1, j)))
            .collect();
        (pos, ang, dpos, dang)
    };
    let rot = |a: f64| {
        let (s, c) = a.sin_cos();
        Matrix2::new(c, -s, s, c)
    };
    let jmat = Matrix2::new(0.0, -1.0, 1.0, 0.0);
    let rinv = rot(-psi);
    let mut d = DMatrix::<f64>::zeros(3 + m, 3 + m);
    for k in 0..n {
        let q = rinv * (p[k] - pm);
        let th = phi[k] - psi;
        let rl = rot(-th);
        let mut t = DMatrix::<f64>::zeros(3, 3 + m);
        // translation part: R(−θ)(v + ω J q + ∂q/∂α α̇)
        let vx = rl * Vector2::new(1.0, 0.0);
        let vy = rl * Vector2::new(0.0, 1.0);
        let vw = rl * (jmat * q);
        for i in 0..2 {
            t[(i, 0)] = vx[i];
            t[(i, 1)] = vy[i];
            t[(i, 2)] = vw[i];
        }
        t[(2, 2)] = 1.0;
        for j in 0..m {
            // ∂q/∂α_j = R(−ψ)(∂p_k − ∂p_mid) − ∂ψ J q
            let dq = rinv * (dp[k][j] - dpm[j]) - jmat * q * dpsi[j];
            let v = rl * dq;
            t[(0, 3 + j)] = v[0];
            t[(1, 3 + j)] = v[1];
            t[(2, 3 + j)] = dphi(k, j) - dpsi[j];
        }
        let drag = DMatrix::from_diagonal(&DVector::from_vec(vec![l, r * l, r * l.powi(3) / 12.0]));
        d += t.transpose() * drag * t;
    }
    let d_xx = d.view((0, 0), (3, 3)).into_owned();
    let d_xa = d.view((0, 3), (3, m)).into_owned();
    let d_aa = d.view((3, 3), (m, m)).into_owned();
    let inv = d_xx.try_inverse().expect("invertible drag");
    let a = &inv * &d_xa;
    let metric = d_aa - d_xa.transpose() * &inv * &d_xa;
    (a, metric)
}

/// A Fourier gait αᵢ(t) = meanᵢ + Σₙ cosᵢₙ cos 2πnt + sinᵢₙ sin 2πnt and its rate, written
/// out here (not geoswim's `Gait`).
pub fn fourier_path(
    mean: &[f64],
    cos: &[Vec<f64>],
    sin: &[Vec<f64>],
    t: f64,
) -> (Vec<f64>, Vec<f64>) {
    let w = 2.0 * std::f64::consts::PI;
    let mut a = mean.to_vec();
    let mut rate = vec![0.0; mean.len()];
    for i in 0..mean.len() {
        for (k, (c, s)) in cos[i].iter().zip(&sin[i]).enumerate() {
            let nw = w * (k + 1) as f64;
            let (sn, cs) = (nw * t).sin_cos();
            a[i] += c * cs + s * sn;
            rate[i] += nw * (-c * sn + s * cs);
        }
    }
    (a, rate)
}

/// Net displacement (x, y, θ) and cost ∫√(α̇ᵀMα̇) dt of one period of the shape path
/// `path(t) = (α, α̇)`, t ∈ [0, 1], on the lumped chain of drag ratio `r`: classic RK4 on the
/// pose (ẋ = cos θ ξx − sin θ ξy, ẏ = sin θ ξx + cos θ ξy, θ̇ = ξθ, ξ = −A α̇) and Simpson's
/// rule for the cost, `steps` fixed steps.
pub fn lumped_chain_rk4(
    path: &dyn Fn(f64) -> (Vec<f64>, Vec<f64>),
    r: f64,
    steps: usize,
) -> ([f64; 3], f64) {
    let xi = |t: f64| -> ([f64; 3], f64) {
        let (alpha, rate) = path(t);
        let (a, metric) = lumped_chain_a_and_m(&alpha, r);
        let rate = DVector::from_vec(rate);
        let power = (rate.transpose() * metric * &rate)[(0, 0)];
        let v = -(a * rate);
        ([v[0], v[1], v[2]], power.max(0.0).sqrt())
    };
    rk4_pose_and_cost(&xi, steps)
}

/// Net displacement (x, y, θ) and cost of one period t ∈ [0, 1] from `xi(t)` = (body velocity
/// ξ, power density √(α̇ᵀMα̇)): classic RK4 on the pose (ẋ = cos θ ξx − sin θ ξy,
/// ẏ = sin θ ξx + cos θ ξy, θ̇ = ξθ) and Simpson's rule for the cost, `steps` fixed steps.
pub fn rk4_pose_and_cost(xi: &dyn Fn(f64) -> ([f64; 3], f64), steps: usize) -> ([f64; 3], f64) {
    let f = |t: f64, g: [f64; 3]| -> [f64; 3] {
        let (v, _) = xi(t);
        let (s, c) = g[2].sin_cos();
        [c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]]
    };
    let h = 1.0 / steps as f64;
    let add =
        |g: [f64; 3], d: [f64; 3], s: f64| [g[0] + s * d[0], g[1] + s * d[1], g[2] + s * d[2]];
    let mut g = [0.0; 3];
    let mut cost = 0.0;
    for k in 0..steps {
        let t = k as f64 * h;
        let k1 = f(t, g);
        let k2 = f(t + h / 2.0, add(g, k1, h / 2.0));
        let k3 = f(t + h / 2.0, add(g, k2, h / 2.0));
        let k4 = f(t + h, add(g, k3, h));
        g = [0, 1, 2].map(|i| g[i] + h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]));
        cost += h / 6.0 * (xi(t).1 + 4.0 * xi(t + h / 2.0).1 + xi(t + h).1);
    }
    (g, cost)
}
