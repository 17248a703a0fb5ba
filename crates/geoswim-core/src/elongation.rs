//! Curvature-coupled elongation λ(κ) (docs/physics.md §2, thesis eq. 3.4–3.8).
//!
//! λ multiplies the tangent, p' = λ R(θ) e₁, and weights the drag integral.
//! Kinds: `none` (λ = 1), `quadratic:b` (λ = 1 + bκ²), `absolute:b`
//! (λ = 1 + b|κ|) and a tabulated curve λ(κ) interpolated by a monotone
//! piecewise cubic (Fritsch–Carlson), so a measured length–curvature curve can
//! be used directly.

use std::fmt;
use std::str::FromStr;

use serde::de::{self, MapAccess, Visitor};
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::error::{Error, Result};

/// A stretch law λ(κ).
#[derive(Debug, Clone, PartialEq, Default)]
pub enum Elongation {
    /// Inextensible: λ = 1.
    #[default]
    None,
    /// λ = 1 + b κ².
    Quadratic {
        /// Coefficient b.
        b: f64,
    },
    /// λ = 1 + b |κ|.
    Absolute {
        /// Coefficient b.
        b: f64,
    },
    /// A tabulated curve.
    Tabulated(TabulatedStretch),
}

/// λ(κ) given at knots, interpolated by a monotone cubic (C¹).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TabulatedStretch {
    /// Curvature knots κⱼ (strictly increasing, per body length).
    pub curvature: Vec<f64>,
    /// Stretch λⱼ at each knot (positive).
    pub stretch: Vec<f64>,
    #[serde(skip)]
    slopes: Vec<f64>,
}

impl TabulatedStretch {
    /// Builds the interpolant; at least two knots.
    pub fn new(curvature: Vec<f64>, stretch: Vec<f64>) -> Result<Self> {
        let f = "elongation.curvature";
        if curvature.len() < 2 || curvature.len() != stretch.len() {
            return Err(Error::invalid(
                f,
                format!(
                    "need at least two knots and as many stretch values ({} curvatures, {} stretches)",
                    curvature.len(),
                    stretch.len()
                ),
            ));
        }
        if curvature.windows(2).any(|w| w[1] <= w[0]) || curvature.iter().any(|k| !k.is_finite()) {
            return Err(Error::invalid(
                f,
                "curvature knots must be finite and strictly increasing",
            ));
        }
        if stretch.iter().any(|l| !(l.is_finite() && *l > 0.0)) {
            return Err(Error::invalid(
                "elongation.stretch",
                "stretch values must be positive",
            ));
        }
        let n = curvature.len();
        let h: Vec<f64> = curvature.windows(2).map(|w| w[1] - w[0]).collect();
        let d: Vec<f64> = (0..n - 1)
            .map(|j| (stretch[j + 1] - stretch[j]) / h[j])
            .collect();
        let mut m = vec![0.0; n];
        m[0] = d[0];
        m[n - 1] = d[n - 2];
        for j in 1..n - 1 {
            if d[j - 1] * d[j] > 0.0 {
                // weighted harmonic mean (Fritsch–Butland), monotone
                let w1 = 2.0 * h[j] + h[j - 1];
                let w2 = h[j] + 2.0 * h[j - 1];
                m[j] = (w1 + w2) / (w1 / d[j - 1] + w2 / d[j]);
            }
        }
        Ok(Self {
            curvature,
            stretch,
            slopes: m,
        })
    }

    fn eval(&self, kappa: f64) -> Option<(f64, f64)> {
        let k = &self.curvature;
        let n = k.len();
        if !(kappa >= k[0] && kappa <= k[n - 1]) {
            return None;
        }
        let j = match k.partition_point(|&x| x <= kappa) {
            0 => 0,
            p if p >= n => n - 2,
            p => p - 1,
        };
        let h = k[j + 1] - k[j];
        let t = (kappa - k[j]) / h;
        let (y0, y1, m0, m1) = (
            self.stretch[j],
            self.stretch[j + 1],
            self.slopes[j],
            self.slopes[j + 1],
        );
        let h00 = (1.0 + 2.0 * t) * (1.0 - t) * (1.0 - t);
        let h10 = t * (1.0 - t) * (1.0 - t);
        let h01 = t * t * (3.0 - 2.0 * t);
        let h11 = t * t * (t - 1.0);
        let v = h00 * y0 + h10 * h * m0 + h01 * y1 + h11 * h * m1;
        let dh00 = 6.0 * t * t - 6.0 * t;
        let dh10 = 3.0 * t * t - 4.0 * t + 1.0;
        let dh01 = -6.0 * t * t + 6.0 * t;
        let dh11 = 3.0 * t * t - 2.0 * t;
        let dv = (dh00 * y0 + dh01 * y1) / h + dh10 * m0 + dh11 * m1;
        Some((v, dv))
    }
}

/// Outcome of evaluating a stretch law outside its domain.
#[derive(Debug, Clone, Copy)]
pub struct OutOfTable {
    /// Table start.
    pub lo: f64,
    /// Table end.
    pub hi: f64,
}

impl Elongation {
    /// λ(κ) and dλ/dκ.
    ///
    /// **Kink convention.** `absolute` is not differentiable at κ = 0: there
    /// λ'(κ) = b·sign(κ) is taken with sign(0) = 0, the mean of the one-sided
    /// limits ±b (also for κ = −0.0). The connection is affine in λ' at fixed λ
    /// (A = ω_ξ⁻¹ ω_α, ω_α linear in ∂p/∂α and λ'), so on a kink plane of the
    /// piecewise swimmer (αᵢ = 0) A is exactly the mean of its two one-sided
    /// limits; the metric is the power of that mean velocity map (not the mean
    /// of the one-sided metrics, which are quadratic in λ'). docs/physics.md §2.
    pub fn stretch(&self, kappa: f64) -> std::result::Result<(f64, f64), OutOfTable> {
        Ok(match self {
            Elongation::None => (1.0, 0.0),
            Elongation::Quadratic { b } => (1.0 + b * kappa * kappa, 2.0 * b * kappa),
            Elongation::Absolute { b } => {
                let sign = if kappa > 0.0 {
                    1.0
                } else if kappa < 0.0 {
                    -1.0
                } else {
                    0.0
                };
                (1.0 + b * kappa.abs(), b * sign)
            }
            Elongation::Tabulated(t) => t.eval(kappa).ok_or(OutOfTable {
                lo: t.curvature[0],
                hi: t.curvature[t.curvature.len() - 1],
            })?,
        })
    }

    /// λ″(κ) where λ is twice differentiable at κ and the second derivative
    /// is known in closed form: 0 (none), 2b (quadratic), 0 (absolute, off
    /// its kink κ = 0). `None` for tabulated laws (their exact derivatives
    /// are not implemented; the CCF falls back to differences).
    pub fn stretch_second_derivative(&self, kappa: f64) -> Option<f64> {
        match self {
            Elongation::None => Some(0.0),
            Elongation::Quadratic { b } => Some(2.0 * b),
            Elongation::Absolute { b } if *b == 0.0 || kappa != 0.0 => Some(0.0),
            Elongation::Absolute { .. } | Elongation::Tabulated(_) => None,
        }
    }

    /// Curvature levels at which λ(κ) is not smooth.
    pub fn kink_levels(&self) -> Vec<f64> {
        match self {
            Elongation::Absolute { b } if *b != 0.0 => vec![0.0],
            Elongation::Tabulated(t) => t.curvature.clone(),
            _ => Vec::new(),
        }
    }

    /// True when λ ≡ 1.
    pub fn is_none(&self) -> bool {
        match self {
            Elongation::None => true,
            Elongation::Quadratic { b } | Elongation::Absolute { b } => *b == 0.0,
            Elongation::Tabulated(_) => false,
        }
    }

    /// Checks the parameters.
    pub fn validate(&self) -> Result<()> {
        match self {
            Elongation::Quadratic { b } | Elongation::Absolute { b } if !b.is_finite() => {
                Err(Error::invalid(
                    "elongation",
                    format!("coefficient b must be finite, got {b}"),
                ))
            }
            _ => Ok(()),
        }
    }
}

impl FromStr for Elongation {
    type Err = Error;
    /// Parses `none`, `quadratic:B` or `absolute:B`.
    fn from_str(s: &str) -> Result<Self> {
        let s = s.trim();
        if s == "none" {
            return Ok(Elongation::None);
        }
        let bad = || {
            Error::invalid(
                "elongation",
                format!("'{s}' is not one of none, quadratic:B, absolute:B (e.g. quadratic:0.05)"),
            )
        };
        let (kind, b) = s.split_once(':').ok_or_else(bad)?;
        let b: f64 = b.trim().parse().map_err(|_| bad())?;
        let e = match kind.trim() {
            "quadratic" => Elongation::Quadratic { b },
            "absolute" => Elongation::Absolute { b },
            _ => return Err(bad()),
        };
        e.validate()?;
        Ok(e)
    }
}

impl fmt::Display for Elongation {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Elongation::None => write!(f, "none"),
            Elongation::Quadratic { b } => write!(f, "quadratic:{b}"),
            Elongation::Absolute { b } => write!(f, "absolute:{b}"),
            Elongation::Tabulated(t) => write!(f, "tabulated({} knots)", t.curvature.len()),
        }
    }
}

impl Serialize for Elongation {
    fn serialize<S: Serializer>(&self, s: S) -> std::result::Result<S::Ok, S::Error> {
        match self {
            Elongation::Tabulated(t) => {
                #[derive(Serialize)]
                struct Tagged<'a> {
                    r#type: &'static str,
                    curvature: &'a [f64],
                    stretch: &'a [f64],
                }
                Tagged {
                    r#type: "tabulated",
                    curvature: &t.curvature,
                    stretch: &t.stretch,
                }
                .serialize(s)
            }
            other => s.serialize_str(&other.to_string()),
        }
    }
}

impl<'de> Deserialize<'de> for Elongation {
    /// A string (`"quadratic:0.05"`) or a table
    /// `{ type = "tabulated", curvature = [...], stretch = [...] }`.
    fn deserialize<D: Deserializer<'de>>(d: D) -> std::result::Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = Elongation;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("\"none\", \"quadratic:B\", \"absolute:B\" or a tabulated table")
            }
            fn visit_str<E: de::Error>(self, v: &str) -> std::result::Result<Elongation, E> {
                v.parse().map_err(|e: Error| E::custom(e.to_string()))
            }
            fn visit_map<M: MapAccess<'de>>(
                self,
                map: M,
            ) -> std::result::Result<Elongation, M::Error> {
                #[derive(Deserialize)]
                #[serde(deny_unknown_fields)]
                struct Table {
                    r#type: String,
                    curvature: Vec<f64>,
                    stretch: Vec<f64>,
                }
                let t = Table::deserialize(de::value::MapAccessDeserializer::new(map))?;
                if t.r#type != "tabulated" {
                    return Err(de::Error::custom(format!(
                        "elongation table type must be \"tabulated\", got \"{}\"",
                        t.r#type
                    )));
                }
                TabulatedStretch::new(t.curvature, t.stretch)
                    .map(Elongation::Tabulated)
                    .map_err(|e| de::Error::custom(e.to_string()))
            }
        }
        d.deserialize_any(V)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parse_and_print_round_trip() {
        for s in ["none", "quadratic:0.05", "absolute:0.318"] {
            let e: Elongation = s.parse().expect("valid");
            assert_eq!(e.to_string(), s);
        }
        assert!("quadratic".parse::<Elongation>().is_err());
        assert!("cubic:1".parse::<Elongation>().is_err());
        assert!("quadratic:x".parse::<Elongation>().is_err());
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let tab = TabulatedStretch::new(
            vec![-4.0, -1.0, 0.0, 2.0, 5.0],
            vec![1.5, 1.1, 1.0, 1.2, 1.9],
        )
        .expect("valid");
        for e in [
            Elongation::Quadratic { b: 0.07 },
            Elongation::Absolute { b: 0.2 },
            Elongation::Tabulated(tab),
        ] {
            for &k in &[-3.3, -0.7, 0.4, 1.3, 4.1] {
                let h = 1e-6;
                let (_, d) = e.stretch(k).expect("in range");
                let fd =
                    (e.stretch(k + h).expect("in").0 - e.stretch(k - h).expect("in").0) / (2.0 * h);
                assert!((d - fd).abs() < 1e-6, "{e} at {k}: {d} vs {fd}");
            }
        }
    }

    #[test]
    fn tabulated_reproduces_knots_and_refuses_outside() {
        let t = TabulatedStretch::new(vec![0.0, 1.0, 3.0], vec![1.0, 1.2, 1.3]).expect("valid");
        let e = Elongation::Tabulated(t);
        assert!((e.stretch(1.0).expect("in").0 - 1.2).abs() < 1e-15);
        assert!((e.stretch(3.0).expect("in").0 - 1.3).abs() < 1e-15);
        assert!(e.stretch(3.5).is_err());
        assert!(TabulatedStretch::new(vec![0.0, 0.0], vec![1.0, 1.0]).is_err());
        assert!(TabulatedStretch::new(vec![0.0, 1.0], vec![1.0, -1.0]).is_err());
    }
}
