//! The smooth fit as the arrays of `empirical.npz` (docs/interfaces.md §9), written by
//! `geoswim empirical` and read back by `--system empirical.npz` (CLI) and
//! `geoswim.System.from_empirical` (Python): one reader and one writer, so the two front ends
//! check an archive the same way.
//!
//! | array | shape | values |
//! |---|---|---|
//! | `smooth_basis` | (5,) | lo₁, h₁, lo₂, h₂, segments |
//! | `smooth_coef` | (3, p) | coefficients per component, p = 2 (segments + 3)² |
//! | `smooth_cov` | (3, p, p) | their covariance per component |
//! | `smooth_residual_rms` | (3,) | per-frame velocity residual RMS per component |

use geoswim_core::{Error, Result};

use super::SmoothParts;

/// One named array of the archive: (name, shape, values in C order).
pub type NamedArray = (&'static str, Vec<usize>, Vec<f64>);

impl SmoothParts {
    /// The parts from the four `smooth_*` arrays (flattened, C order). Errors name the array:
    /// `smooth_basis` must hold 5 values with an integer segment count in 1..=60,
    /// `smooth_residual_rms` 3 values, `smooth_coef` 3·p and `smooth_cov` 3·p² values for one
    /// p. The basis itself (range, p = 2 (segments + 3)², finite values) is checked by
    /// [`super::SmoothConnection::from_parts`].
    pub fn from_arrays(
        basis: &[f64],
        coef: &[f64],
        cov: &[f64],
        residual_rms: &[f64],
    ) -> Result<Self> {
        if basis.len() != 5 {
            return Err(Error::invalid(
                "smooth_basis",
                format!(
                    "needs 5 values (lo1, h1, lo2, h2, segments), has {}",
                    basis.len()
                ),
            ));
        }
        let seg = basis[4];
        if !((1.0..=60.0).contains(&seg) && seg.fract() == 0.0) {
            return Err(Error::invalid(
                "smooth_basis",
                format!("segments must be an integer from 1 to 60, got {seg}"),
            ));
        }
        if residual_rms.len() != 3 {
            return Err(Error::invalid(
                "smooth_residual_rms",
                format!("needs 3 values (x, y, θ), has {}", residual_rms.len()),
            ));
        }
        let p = coef.len() / 3;
        if coef.len() != 3 * p || cov.len() != 3 * p * p {
            return Err(Error::invalid(
                "smooth_coef",
                format!(
                    "smooth_coef ({}) and smooth_cov ({}) do not hold 3 components of p and p² values",
                    coef.len(),
                    cov.len()
                ),
            ));
        }
        Ok(SmoothParts {
            lo: [basis[0], basis[2]],
            h: [basis[1], basis[3]],
            segments: seg as usize,
            coef: [0, 1, 2].map(|i| coef[i * p..(i + 1) * p].to_vec()),
            cov: [0, 1, 2].map(|i| cov[i * p * p..(i + 1) * p * p].to_vec()),
            residual_rms: [residual_rms[0], residual_rms[1], residual_rms[2]],
        })
    }

    /// The four `smooth_*` arrays (the inverse of [`SmoothParts::from_arrays`]).
    pub fn to_arrays(&self) -> [NamedArray; 4] {
        let p = self.coef[0].len();
        [
            (
                "smooth_basis",
                vec![5],
                vec![
                    self.lo[0],
                    self.h[0],
                    self.lo[1],
                    self.h[1],
                    self.segments as f64,
                ],
            ),
            ("smooth_coef", vec![3, p], self.coef.concat()),
            ("smooth_cov", vec![3, p, p], self.cov.concat()),
            ("smooth_residual_rms", vec![3], self.residual_rms.to_vec()),
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parts() -> SmoothParts {
        let p = 2 * 4 * 4;
        SmoothParts {
            lo: [-1.0, -2.0],
            h: [2.0, 4.0],
            segments: 1,
            coef: [0, 1, 2].map(|i| (0..p).map(|k| (i * p + k) as f64 * 0.5).collect()),
            cov: [0, 1, 2].map(|i| (0..p * p).map(|k| (i + k) as f64).collect()),
            residual_rms: [0.1, 0.2, 0.3],
        }
    }

    #[test]
    fn arrays_round_trip_and_rebuild_the_same_connection() {
        let a = parts();
        let [b, c, v, r] = a.to_arrays();
        assert_eq!(b.1, vec![5]);
        assert_eq!(c.1, vec![3, 32]);
        assert_eq!(v.1, vec![3, 32, 32]);
        let back = SmoothParts::from_arrays(&b.2, &c.2, &v.2, &r.2).expect("parts");
        assert_eq!(back, a);
        assert!(super::super::SmoothConnection::from_parts(&back).is_ok());
    }

    #[test]
    fn bad_arrays_are_named() {
        let a = parts();
        let [b, c, v, r] = a.to_arrays();
        let msg = |e: Error| e.to_string();
        let e = SmoothParts::from_arrays(&b.2[..4], &c.2, &v.2, &r.2).expect_err("refused");
        assert!(msg(e).contains("smooth_basis"));
        let mut b2 = b.2.clone();
        b2[4] = 2.5;
        let e = SmoothParts::from_arrays(&b2, &c.2, &v.2, &r.2).expect_err("refused");
        assert!(msg(e).contains("2.5"));
        let e = SmoothParts::from_arrays(&b.2, &c.2, &v.2, &r.2[..2]).expect_err("refused");
        assert!(msg(e).contains("smooth_residual_rms"));
        let e = SmoothParts::from_arrays(&b.2, &c.2, &v.2[1..], &r.2).expect_err("refused");
        assert!(msg(e).contains("smooth_cov"));
    }
}
