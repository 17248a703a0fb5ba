//! The empirical connection against a model (`model_comparison`, `model_comparison_knn` and
//! `model_comparison_optimal` of `empirical.json`, docs/interfaces.md §6): the model's fields
//! on the fit's nodes, in body and in optimal coordinates, and the error statistics.

use geoswim_core::{OptimalCoordinates, System};
use serde::Serialize;

use crate::empirical::{EmpiricalConnection, EmpiricalOptimal, Support};
use crate::error::Result;

/// A model's A (3 × 2) and DA (3) at every node of a grid (row-major over (α₁, α₂), the second
/// shape variable fastest); NaN where not evaluated.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelFields {
    /// A per node.
    pub a: Vec<[[f64; 2]; 3]>,
    /// DA per node.
    pub ccf: Vec<[f64; 3]>,
}

impl ModelFields {
    /// The model's A and DA = −(∂A₂/∂α₁ − ∂A₁/∂α₂) + [A₁, A₂] in body coordinates
    /// ([`System::connection`], [`geoswim_core::constraint_curvature`]) on the nodes of `fit`.
    pub fn body(fit: &EmpiricalConnection, system: &System) -> Result<Self> {
        let n = fit.alpha1.len() * fit.alpha2.len();
        let mut out = ModelFields {
            a: Vec::with_capacity(n),
            ccf: Vec::with_capacity(n),
        };
        for &a1 in &fit.alpha1 {
            for &a2 in &fit.alpha2 {
                let m = system.connection(&[a1, a2])?;
                out.a
                    .push(std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)])));
                let d = geoswim_core::constraint_curvature(system, &[a1, a2])?;
                out.ccf.push([d[0][0], d[0][1], d[0][2]]);
            }
        }
        Ok(out)
    }

    /// The model's A_opt and DA_opt on the nodes of the data's optimal coordinates `o` (NaN
    /// outside their rectangle), in the model's own optimal coordinates over the same
    /// rectangle and finite-element grid ([`OptimalCoordinates::new`]).
    pub fn optimal(o: &EmpiricalOptimal, system: &System) -> Result<Self> {
        let oc = OptimalCoordinates::new(system, o.settings.fe_nodes, &o.domain)?;
        let n2 = o.alpha2.len();
        let mut out = ModelFields {
            a: vec![[[f64::NAN; 2]; 3]; o.inside.len()],
            ccf: vec![[f64::NAN; 3]; o.inside.len()],
        };
        for (q, inside) in o.inside.iter().enumerate() {
            if !inside {
                continue;
            }
            let alpha = [o.alpha1[q / n2], o.alpha2[q % n2]];
            let a = oc.connection(&alpha)?;
            let d = oc.ccf(&alpha)?;
            for r in 0..3 {
                for c in 0..2 {
                    out.a[q][r][c] = a[(r, c)];
                }
                out.ccf[q][r] = d[r];
            }
        }
        Ok(out)
    }
}

/// The upper median of the finite values of `v`: the value at index ⌊n/2⌋ of the n finite
/// values sorted; NaN when there are none.
pub fn median_finite(mut v: Vec<f64>) -> f64 {
    v.retain(|x| x.is_finite());
    upper_median(v)
}

/// The value at index ⌊n/2⌋ of `v` sorted by [`f64::total_cmp`] (NaN sorts last); NaN when
/// empty.
fn upper_median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(f64::NAN)
}

/// The body-coordinate comparison of an estimate with the model (`model_comparison`; keys in
/// alphabetical order, as `empirical.json` has them). Over the supported nodes q and entries
/// (r, c) with e = Â_rc(q) − A_rc(q):
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ModelComparison {
    /// Per row r: the fraction of entries with |e| ≤ 2 se(Â_rc).
    pub coverage_2se: [f64; 3],
    /// max |A| of the model over all nodes and entries.
    #[serde(rename = "max_abs_A_model")]
    pub max_abs_a_model: f64,
    /// max |e|.
    pub max_error: f64,
    /// max |e| / max |A|.
    pub max_error_relative: f64,
    /// Per row r: the upper median of |e| / max_q,c |A_rc(q)| (the row maximum over all nodes).
    pub median_error_relative_to_row_max: [f64; 3],
    /// √(mean e²) (null without supported nodes).
    pub rms_error: f64,
    /// The model's name.
    pub system: String,
}

impl ModelComparison {
    /// Compares `fit` with the model's fields `model` (on the same nodes) of `system`.
    pub fn new(fit: &EmpiricalConnection, model: &ModelFields, system: &System) -> Self {
        let abs = model.a.iter().flatten().flatten().map(|v| v.abs());
        let max_a = abs.fold(0.0f64, f64::max);
        let mut row_max = [0.0f64; 3];
        for a in &model.a {
            for r in 0..3 {
                row_max[r] = row_max[r].max(a[r][0].abs()).max(a[r][1].abs());
            }
        }
        let (mut max_err, mut se, mut n) = (0.0f64, 0.0, 0usize);
        let mut rel: [Vec<f64>; 3] = Default::default();
        let mut inside = [0usize; 3];
        for (node, a) in fit.nodes.iter().zip(&model.a) {
            if node.support != Support::Supported {
                continue;
            }
            for r in 0..3 {
                for c in 0..2 {
                    let e = node.a[r][c] - a[r][c];
                    max_err = max_err.max(e.abs());
                    se += e * e;
                    n += 1;
                    rel[r].push(e.abs() / row_max[r]);
                    if e.abs() <= 2.0 * node.stderr[r][c] {
                        inside[r] += 1;
                    }
                }
            }
        }
        let coverage = std::array::from_fn(|r| inside[r] as f64 / rel[r].len().max(1) as f64);
        ModelComparison {
            coverage_2se: coverage,
            max_abs_a_model: max_a,
            max_error: max_err,
            max_error_relative: max_err / max_a,
            median_error_relative_to_row_max: rel.map(upper_median),
            rms_error: if n > 0 {
                (se / n as f64).sqrt()
            } else {
                f64::NAN
            },
            system: system.name().to_string(),
        }
    }
}

/// The data's optimal-coordinate fields against the model's (`model_comparison_optimal`;
/// keys alphabetical). Over the nodes q inside the optimal coordinates' rectangle, with
/// e = Â_opt,rc(q) − A_opt,rc(q):
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct OptimalComparison {
    /// Per row r: the fraction of nodes with |D̂A_opt,r − DA_opt,r| ≤ 2 se (bootstrap).
    pub ccf_coverage_2se: [f64; 3],
    /// Per row r: the fraction of entries with |e| ≤ 2 se(Â_opt,rc) (bootstrap).
    pub coverage_2se: [f64; 3],
    /// Per row r: the upper median of the finite |e| / max_q |A_opt,r(q)| (the row's largest
    /// Euclidean norm |(A_r1, A_r2)| of the model inside the rectangle).
    pub median_error_relative_to_row_max: [f64; 3],
    /// The model's name.
    pub system: String,
}

impl OptimalComparison {
    /// Compares the data's optimal coordinates `o` with the model's `m` ([`ModelFields::optimal`]).
    pub fn new(o: &EmpiricalOptimal, m: &ModelFields, system: &System) -> Self {
        let inside: Vec<usize> = (0..o.inside.len()).filter(|&q| o.inside[q]).collect();
        let mut row_max = [0.0f64; 3];
        for &q in &inside {
            for r in 0..3 {
                row_max[r] = row_max[r].max(m.a[q][r][0].hypot(m.a[q][r][1]));
            }
        }
        let mut rel: [Vec<f64>; 3] = Default::default();
        let (mut ca, mut cd) = ([0usize; 3], [0usize; 3]);
        for &q in &inside {
            for r in 0..3 {
                for c in 0..2 {
                    let e = (o.a[q][r][c] - m.a[q][r][c]).abs();
                    rel[r].push(e / row_max[r]);
                    ca[r] += usize::from(e <= 2.0 * o.a_stderr[q][r][c]);
                }
                cd[r] += usize::from((o.ccf[q][r] - m.ccf[q][r]).abs() <= 2.0 * o.ccf_stderr[q][r]);
            }
        }
        let n = inside.len().max(1) as f64;
        OptimalComparison {
            ccf_coverage_2se: cd.map(|c| c as f64 / n),
            coverage_2se: ca.map(|c| c as f64 / (2.0 * n)),
            median_error_relative_to_row_max: rel.map(median_finite),
            system: system.name().to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::empirical::{EmpiricalSettings, NodeFit};

    fn node(a: [[f64; 2]; 3], se: f64, support: Support) -> NodeFit {
        NodeFit {
            a,
            gradient: [[[0.0; 2]; 2]; 3],
            stderr: [[se; 2]; 3],
            residual_rms: [0.0; 3],
            n_eff: [f64::NAN; 3],
            ccf_stderr: [f64::NAN; 3],
            k: 10,
            radius: 1.0,
            rcond: 1.0,
            support,
        }
    }

    #[test]
    fn the_upper_median_of_the_finite_values() {
        assert_eq!(median_finite(vec![3.0, f64::NAN, 1.0, 2.0]), 2.0);
        assert_eq!(median_finite(vec![4.0, 1.0, 3.0, 2.0]), 3.0);
        assert!(median_finite(vec![f64::NAN]).is_nan());
    }

    #[test]
    fn the_body_comparison_by_hand() {
        // two nodes; the second unsupported (it counts in the model's maxima only)
        let model = ModelFields {
            a: vec![
                [[1.0, 2.0], [3.0, 4.0], [5.0, -6.0]],
                [[0.5, 0.0], [0.0, 8.0], [0.0, 0.0]],
            ],
            ccf: vec![[0.0; 3]; 2],
        };
        let e = [[0.1, -0.2], [0.4, 0.0], [0.0, 0.5]];
        let a = std::array::from_fn(|r| std::array::from_fn(|c| model.a[0][r][c] + e[r][c]));
        let fit = EmpiricalConnection {
            alpha1: vec![0.0, 1.0],
            alpha2: vec![0.0],
            nodes: vec![
                node(a, 0.15, Support::Supported),
                node([[f64::NAN; 2]; 3], f64::NAN, Support::LowRcond),
            ],
            settings: EmpiricalSettings::default(),
            n_samples: 100,
        };
        let system = System::preset("piecewise").expect("preset");
        let c = ModelComparison::new(&fit, &model, &system);
        let close = |x: f64, y: f64| (x - y).abs() < 1e-12;
        assert!(close(c.max_abs_a_model, 8.0), "{c:?}");
        assert!(close(c.max_error, 0.5), "{c:?}");
        assert!(close(c.max_error_relative, 0.5 / 8.0), "{c:?}");
        assert!(close(c.rms_error, (0.46f64 / 6.0).sqrt()), "{c:?}");
        // row maxima of |A_model| over both nodes: 2, 8, 6; entries |e| / row max, upper median
        let medians = [0.2 / 2.0, 0.4 / 8.0, 0.5 / 6.0];
        let coverage = [1.0, 0.5, 0.5]; // |e| <= 0.3
        for r in 0..3 {
            assert!(
                close(c.median_error_relative_to_row_max[r], medians[r]),
                "{c:?}"
            );
            assert!(close(c.coverage_2se[r], coverage[r]), "{c:?}");
        }
        assert_eq!(c.system, "piecewise");
    }
}
