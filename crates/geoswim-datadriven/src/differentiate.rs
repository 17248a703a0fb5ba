//! Smoothing differentiation of sampled signals.
//!
//! A Savitzky–Golay filter generalised to the actual time stamps: at frame i,
//! a polynomial of degree p is fitted by least squares to the valid samples
//! of frames i − h … i + h, in τ = t − tᵢ; its value and slope at τ = 0 are the
//! smoothed signal and its derivative. On uniform stamps and full windows
//! this is exactly the Savitzky–Golay filter; with jittered stamps it stays
//! exact for polynomials of degree ≤ p; with gaps it uses what is there.
//! A frame whose window lacks samples on one side is an *edge* frame (the fit
//! is one-sided, flagged); one with fewer than p + 2 valid samples gets NaN.

use crate::error::{Error, Result};

/// The filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SavitzkyGolay {
    /// Half-width h of the window, frames.
    pub half_window: usize,
    /// Polynomial degree p (≥ 1).
    pub degree: usize,
}

impl Default for SavitzkyGolay {
    /// h = 6 frames, p = 3: at 120 Hz a ±50 ms window, which passes a 1 Hz gait's
    /// first harmonics with < 1e-3 relative bias.
    fn default() -> Self {
        SavitzkyGolay {
            half_window: 6,
            degree: 3,
        }
    }
}

/// One smoothed sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Smoothed {
    /// Smoothed value (NaN if the window had too few samples).
    pub value: f64,
    /// Derivative per second.
    pub rate: f64,
    /// Whether the window was one-sided.
    pub edge: bool,
}

impl SavitzkyGolay {
    /// Checks h ≥ 1, 1 ≤ p ≤ 2h − 1.
    pub fn validate(&self) -> Result<()> {
        if self.degree == 0 || self.half_window == 0 || self.degree + 1 > 2 * self.half_window {
            return Err(Error::invalid(
                "smoothing",
                format!(
                    "need half_window ≥ 1 and 1 ≤ degree < 2·half_window, got half_window {} degree {}",
                    self.half_window, self.degree
                ),
            ));
        }
        Ok(())
    }

    /// Smooths and differentiates `values` sampled at `times` (seconds, increasing). NaN = missing.
    pub fn apply(&self, times: &[f64], values: &[f64]) -> Vec<Smoothed> {
        let n = times.len();
        let p = self.degree;
        let h = self.half_window;
        let mut out = Vec::with_capacity(n);
        // the powers of one sample, reused (pw[0] = 1 always)
        let mut pw = vec![1.0; p + 1];
        for i in 0..n {
            let lo = i.saturating_sub(h);
            let hi = (i + h).min(n - 1);
            let mut left = false;
            let mut right = false;
            let mut count = 0;
            // Normal equations of the scaled polynomial basis (τ / τ_scale)^j.
            let tau_scale = ((times[hi] - times[lo]) * 0.5).max(1e-12);
            let dim = p + 1;
            let mut ata = vec![0.0; dim * dim];
            let mut aty = vec![0.0; dim];
            for j in lo..=hi {
                let v = values[j];
                if !v.is_finite() {
                    continue;
                }
                count += 1;
                if j < i {
                    left = true;
                }
                if j > i {
                    right = true;
                }
                let x = (times[j] - times[i]) / tau_scale;
                for k in 1..dim {
                    pw[k] = pw[k - 1] * x;
                }
                for a in 0..dim {
                    aty[a] += pw[a] * v;
                    for b in 0..dim {
                        ata[a * dim + b] += pw[a] * pw[b];
                    }
                }
            }
            if count < p + 2 {
                out.push(Smoothed {
                    value: f64::NAN,
                    rate: f64::NAN,
                    edge: true,
                });
                continue;
            }
            match solve_spd(&mut ata, &mut aty, dim) {
                Some(c) => out.push(Smoothed {
                    value: c[0],
                    rate: c[1] / tau_scale,
                    edge: !(left && right),
                }),
                None => out.push(Smoothed {
                    value: f64::NAN,
                    rate: f64::NAN,
                    edge: true,
                }),
            }
        }
        out
    }
}

impl SavitzkyGolay {
    /// The weights wⱼ of the smoothed *value* at sample `i`: [`apply`](Self::apply) gives
    /// value(i) = Σⱼ wⱼ vⱼ over the finite samples j of its window (the filter is linear in the
    /// values; the weights depend on the times and on which samples are missing:
    /// w = e₀ᵀ (XᵀX)⁻¹ Xᵀ for the scaled polynomial design X). `valid[j]` says which samples
    /// are finite. None where `apply` gives NaN (too few samples, a singular system).
    pub fn value_weights(
        &self,
        times: &[f64],
        valid: &[bool],
        i: usize,
    ) -> Option<Vec<(usize, f64)>> {
        let n = times.len();
        let (p, h) = (self.degree, self.half_window);
        let lo = i.saturating_sub(h);
        let hi = (i + h).min(n.checked_sub(1)?);
        let tau_scale = ((times[hi] - times[lo]) * 0.5).max(1e-12);
        let dim = p + 1;
        let mut ata = vec![0.0; dim * dim];
        let mut rows = Vec::new();
        for j in (lo..=hi).filter(|&j| valid[j]) {
            let x = (times[j] - times[i]) / tau_scale;
            let mut pw = vec![1.0; dim];
            for k in 1..dim {
                pw[k] = pw[k - 1] * x;
            }
            for a in 0..dim {
                for b in 0..dim {
                    ata[a * dim + b] += pw[a] * pw[b];
                }
            }
            rows.push((j, pw));
        }
        if rows.len() < p + 2 {
            return None;
        }
        let mut e0 = vec![0.0; dim];
        e0[0] = 1.0;
        let z = solve_spd(&mut ata, &mut e0, dim)?;
        Some(
            rows.into_iter()
                .map(|(j, pw)| (j, pw.iter().zip(&z).map(|(a, b)| a * b).sum()))
                .collect(),
        )
    }
}

/// Solves the small symmetric positive definite system by Cholesky; None if it is singular.
fn solve_spd(a: &mut [f64], b: &mut [f64], n: usize) -> Option<Vec<f64>> {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        if !(d > 1e-13 * (1.0 + a[j * n + j].abs())) {
            return None;
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    let mut y = vec![0.0; n];
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * n + k] * y[k];
        }
        y[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = y[i];
        for k in i + 1..n {
            s -= a[k * n + i] * y[k];
        }
        y[i] = s / a[i * n + i];
    }
    Some(y)
}

#[cfg(test)]
mod weight_tests {
    use super::*;

    #[test]
    fn value_weights_reproduce_the_smoother_with_gaps_and_uneven_times() {
        let sg = SavitzkyGolay::default();
        let times: Vec<f64> = (0..60)
            .map(|k| k as f64 / 120.0 + 1e-4 * ((k * 7 % 5) as f64))
            .collect();
        let mut values: Vec<f64> = times.iter().map(|t| (5.0 * t).sin() + t * t).collect();
        for k in [10, 11, 30, 44] {
            values[k] = f64::NAN;
        }
        let valid: Vec<bool> = values.iter().map(|v| v.is_finite()).collect();
        let out = sg.apply(&times, &values);
        for i in [0, 3, 9, 12, 25, 31, 59] {
            let w = sg.value_weights(&times, &valid, i).expect("weights");
            let v: f64 = w.iter().map(|&(j, wj)| wj * values[j]).sum();
            assert!(
                (v - out[i].value).abs() < 1e-12,
                "{i}: {v} vs {}",
                out[i].value
            );
            let total: f64 = w.iter().map(|p| p.1).sum();
            assert!((total - 1.0).abs() < 1e-12, "weights sum to {total}");
        }
    }
}

/// Unwraps an angle sequence (NaN gaps allowed) so that steps between valid samples lie in (−π, π].
pub fn unwrap_angles(angles: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(angles.len());
    let mut prev: Option<f64> = None;
    for &a in angles {
        if !a.is_finite() {
            out.push(f64::NAN);
            continue;
        }
        let v = match prev {
            None => a,
            Some(p) => {
                let t = std::f64::consts::TAU;
                let d = a - p;
                p + d - t * ((d + std::f64::consts::PI) / t).floor()
            }
        };
        prev = Some(v);
        out.push(v);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn exact_for_polynomials_of_its_degree_even_with_jitter_and_gaps() {
        let sg = SavitzkyGolay {
            half_window: 5,
            degree: 3,
        };
        let times: Vec<f64> = (0..60)
            .map(|k| k as f64 * 0.01 + 0.002 * ((k * 7919) % 13) as f64 / 13.0)
            .collect();
        let f = |t: f64| 1.0 - 2.0 * t + 3.0 * t * t - 0.5 * t * t * t;
        let df = |t: f64| -2.0 + 6.0 * t - 1.5 * t * t;
        let mut v: Vec<f64> = times.iter().map(|&t| f(t)).collect();
        v[20] = f64::NAN;
        v[21] = f64::NAN;
        let out = sg.apply(&times, &v);
        for (i, o) in out.iter().enumerate() {
            assert!(
                (o.value - f(times[i])).abs() < 1e-10 && (o.rate - df(times[i])).abs() < 1e-8,
                "{i}: {o:?}"
            );
        }
        assert!(out[0].edge && out[59].edge && !out[30].edge);
    }

    #[test]
    fn derivative_of_a_sine_has_the_expected_small_bias_and_reduced_noise() {
        let sg = SavitzkyGolay::default();
        let dt = 1.0 / 120.0;
        let times: Vec<f64> = (0..240).map(|k| k as f64 * dt).collect();
        let w = std::f64::consts::TAU;
        let v: Vec<f64> = times.iter().map(|t| (w * t).sin()).collect();
        let out = sg.apply(&times, &v);
        let worst = (20..220)
            .map(|i| (out[i].rate - w * (w * times[i]).cos()).abs())
            .fold(0.0, f64::max);
        assert!(worst < 1e-3 * w, "bias {worst}");
    }

    #[test]
    fn too_few_samples_give_nan_not_a_number_out_of_thin_air() {
        let sg = SavitzkyGolay {
            half_window: 2,
            degree: 2,
        };
        let times = [0.0, 1.0, 2.0, 3.0, 4.0];
        let v = [1.0, f64::NAN, f64::NAN, f64::NAN, 2.0];
        assert!(sg.apply(&times, &v).iter().all(|o| o.value.is_nan()));
        assert!(
            SavitzkyGolay {
                half_window: 1,
                degree: 2
            }
            .validate()
            .is_err()
        );
    }

    #[test]
    fn unwrap_keeps_steps_small_across_gaps() {
        let a = [3.0, -3.1, f64::NAN, -2.9, 3.0];
        let u = unwrap_angles(&a);
        assert!((u[1] - (-3.1 + std::f64::consts::TAU)).abs() < 1e-12);
        assert!(u[2].is_nan());
        assert!((u[3] - (-2.9 + std::f64::consts::TAU)).abs() < 1e-12);
        assert!((u[4] - 3.0).abs() < 1e-12);
    }
}
