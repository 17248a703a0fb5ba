//! Cleaning a recording without a person at the keyboard.
//!
//! 1. **Time**: frames sorted by stamp (stable); exact duplicate frames (same
//!    stamp, same data) dropped; two different frames with the same stamp are
//!    an error naming the stamp — no guess picks one.
//! 2. **Axes**: the recording is turned to z up, right-handed, in metres
//!    (importers already convert units). The up axis is the source's declared
//!    one (`provenance.up_axis`), checked against the principal plane of the
//!    data: for a planar swimmer the axis of least variance of all marker
//!    positions is up. When the data is clearly planar and disagrees with the
//!    declaration, the data wins and the report says so. Mappings (all
//!    rotations, never mirrors): y up ↦ (x, −z, y); x up ↦ (y, z, x).
//! 3. **Gaps**: a marker missing for at most `max_gap_frames` consecutive
//!    frames, with two valid frames on each side, is filled by the cubic
//!    through those four samples (in time), and only if the motion is smooth
//!    there (the cubic's jump against the straight line between the gap's
//!    ends is below `max_fill_deviation_m`). Filled frames are flagged
//!    ([`crate::state::QUALITY_INTERPOLATED`]); longer gaps stay NaN. Nothing
//!    is ever zero-filled.

use crate::error::{Error, Result};
use crate::markers::MarkerTrajectories;
use crate::state::QUALITY_INTERPOLATED;

/// Which world axis is up.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum UpAxis {
    /// Decide from the declaration and the data (see the module docs).
    #[default]
    Auto,
    /// x is up.
    X,
    /// y is up.
    Y,
    /// z is up (no rotation).
    Z,
}

impl std::str::FromStr for UpAxis {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        match s {
            "auto" => Ok(UpAxis::Auto),
            "x" => Ok(UpAxis::X),
            "y" => Ok(UpAxis::Y),
            "z" => Ok(UpAxis::Z),
            _ => Err(Error::invalid(
                "up",
                format!("'{s}' is not one of auto, x, y, z"),
            )),
        }
    }
}

/// Cleaning settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CleanSettings {
    /// The up axis.
    pub up: UpAxis,
    /// Longest gap filled, frames (0: fill nothing).
    pub max_gap_frames: usize,
    /// Largest deviation of a fill from the straight line across its gap, metres.
    pub max_fill_deviation_m: f64,
}

impl Default for CleanSettings {
    /// Auto axes; gaps of up to 3 frames filled where the fill stays within 2 mm of the chord.
    fn default() -> Self {
        CleanSettings {
            up: UpAxis::Auto,
            max_gap_frames: 3,
            max_fill_deviation_m: 2e-3,
        }
    }
}

/// What cleaning did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct CleanReport {
    /// The axis map applied, as new = (…) of old, e.g. `x,-z,y`.
    pub axis_map: String,
    /// Where the up axis came from: `declared` (the file or its format's convention),
    /// `data` (the markers' plane), `assumed` (the importer's guess, nothing declared),
    /// `forced` (`--up`) or `default` (z, nothing known).
    pub up_axis_source: String,
    /// Variance ratio λ_min/λ_mid of the marker positions (≪ 1: planar).
    pub planarity: f64,
    /// Exact duplicate frames dropped.
    pub duplicates_dropped: usize,
    /// Whether frames had to be sorted.
    pub reordered: bool,
    /// Marker observations filled by interpolation.
    pub filled: usize,
    /// Per-frame quality bits set by cleaning (`QUALITY_INTERPOLATED`).
    pub frame_flags: Vec<u8>,
    /// Things a user should know.
    pub warnings: Vec<String>,
}

/// Cleans a copy of `rec` (the input is not modified).
pub fn clean(
    rec: &MarkerTrajectories,
    settings: &CleanSettings,
) -> Result<(MarkerTrajectories, CleanReport)> {
    let name = if rec.provenance.source_file.is_empty() {
        "recording".to_string()
    } else {
        rec.provenance.source_file.clone()
    };
    rec.validate(&name)?;
    let mut report = CleanReport::default();
    // the importer's warnings (`details["warning_*"]`: a departure from the format's
    // standard, a renamed duplicate label, a short data section…) come first
    report.warnings.extend(
        rec.provenance
            .details
            .iter()
            .filter(|(k, _)| k.starts_with("warning"))
            .map(|(_, v)| v.clone()),
    );
    let mut out = sort_and_dedup(rec, &name, &mut report)?;
    normalise_axes(&mut out, settings.up, &mut report);
    report.frame_flags = vec![0; out.n_frames()];
    if settings.max_gap_frames > 0 {
        fill_gaps(&mut out, settings, &mut report);
    }
    Ok((out, report))
}

fn sort_and_dedup(
    rec: &MarkerTrajectories,
    name: &str,
    report: &mut CleanReport,
) -> Result<MarkerTrajectories> {
    let n = rec.n_frames();
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by_key(|&k| rec.stamps_ns[k]);
    report.reordered = order.iter().enumerate().any(|(i, &k)| i != k);
    let mut out = MarkerTrajectories {
        stamps_ns: Vec::new(),
        frame_numbers: Vec::new(),
        positions: Vec::new(),
        ..rec.clone()
    };
    let mut last: Option<usize> = None;
    for &k in &order {
        if let Some(p) = last
            && rec.stamps_ns[p] == rec.stamps_ns[k]
        {
            let same = rec.frame(p).iter().zip(rec.frame(k)).all(|(a, b)| {
                a.iter()
                    .zip(b)
                    .all(|(x, y)| x == y || (x.is_nan() && y.is_nan()))
            });
            if same {
                report.duplicates_dropped += 1;
                continue;
            }
            return Err(Error::data(
                format!(
                    "{name}: stamp {} ns (frames {} and {})",
                    rec.stamps_ns[k], rec.frame_numbers[p], rec.frame_numbers[k]
                ),
                "two different frames carry the same time stamp; geoswim does not guess which is right",
            ));
        }
        out.stamps_ns.push(rec.stamps_ns[k]);
        out.frame_numbers.push(rec.frame_numbers[k]);
        out.positions.extend_from_slice(rec.frame(k));
        last = Some(k);
    }
    if report.reordered {
        report
            .warnings
            .push("frames were out of time order and have been sorted".into());
    }
    if report.duplicates_dropped > 0 {
        report.warnings.push(format!(
            "{} exact duplicate frames dropped",
            report.duplicates_dropped
        ));
    }
    Ok(out)
}

/// Covariance eigen-analysis of the visible positions: (least-variance axis, λ_min/λ_mid).
fn principal_normal(rec: &MarkerTrajectories) -> Option<([f64; 3], f64)> {
    let mut n = 0.0;
    let mut mean = [0.0; 3];
    for p in rec.positions.iter().filter(|p| p[0].is_finite()) {
        n += 1.0;
        for k in 0..3 {
            mean[k] += p[k];
        }
    }
    if n < 3.0 {
        return None;
    }
    for m in mean.iter_mut() {
        *m /= n;
    }
    let mut c = nalgebra::Matrix3::<f64>::zeros();
    for p in rec.positions.iter().filter(|p| p[0].is_finite()) {
        let d = nalgebra::Vector3::new(p[0] - mean[0], p[1] - mean[1], p[2] - mean[2]);
        c += d * d.transpose();
    }
    let eig = c.symmetric_eigen();
    let mut idx = [0, 1, 2];
    idx.sort_by(|&a, &b| eig.eigenvalues[a].total_cmp(&eig.eigenvalues[b]));
    let v = eig.eigenvectors.column(idx[0]);
    let ratio = if eig.eigenvalues[idx[1]] > 0.0 {
        eig.eigenvalues[idx[0]] / eig.eigenvalues[idx[1]]
    } else {
        1.0
    };
    Some(([v[0], v[1], v[2]], ratio))
}

/// How firmly a recording states its up axis, from `provenance.details["up_axis_source"]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Declaration {
    /// The file states it (a C3D's `POINT:Y_SCREEN`): only a near-flat layer of markers
    /// (planarity below [`FLAT_EXPLICIT`]) overrides it.
    Explicit,
    /// The format's convention (Motive and OpenSim are Y-up): clear planarity overrides it.
    Convention,
    /// Nothing stated, the importer's guess (`assumed …`): reported as `assumed`, never `declared`.
    Assumed,
}

/// Planarity λ_min/λ_mid below which the markers' plane overrides a conventional up axis.
const FLAT: f64 = 0.05;
/// Planarity below which it overrides an axis the file states: the markers lie within a
/// layer ~3 % as thick as their spread (a swimmer on a table, not a person walking).
const FLAT_EXPLICIT: f64 = 1e-3;

fn normalise_axes(rec: &mut MarkerTrajectories, up: UpAxis, report: &mut CleanReport) {
    let declared = match rec.provenance.up_axis.as_str() {
        "x" => Some(UpAxis::X),
        "y" => Some(UpAxis::Y),
        "z" => Some(UpAxis::Z),
        _ => None,
    };
    let how = match rec
        .provenance
        .details
        .get("up_axis_source")
        .map(String::as_str)
    {
        Some(s) if s.starts_with("assumed") => Declaration::Assumed,
        Some(s) if s.starts_with("POINT:") || s.starts_with("declared") => Declaration::Explicit,
        _ => Declaration::Convention,
    };
    let data = principal_normal(rec);
    report.planarity = data.map_or(f64::NAN, |d| d.1);
    let normal = |limit: f64| {
        data.and_then(|(v, ratio)| {
            let (k, c) = v
                .iter()
                .enumerate()
                .map(|(k, c)| (k, c.abs()))
                .fold((0, 0.0), |b, x| if x.1 > b.1 { x } else { b });
            // Clearly planar and clearly along one axis.
            (ratio < limit && c > 0.95).then_some([UpAxis::X, UpAxis::Y, UpAxis::Z][k])
        })
    };
    let from_data = normal(FLAT);
    let overrides = if how == Declaration::Explicit {
        normal(FLAT_EXPLICIT)
    } else {
        from_data
    };
    let chosen = match up {
        UpAxis::Auto => match (declared, from_data) {
            (Some(d), Some(f)) if d != f && overrides.is_none() => {
                report.warnings.push(format!(
                    "the source declares {d:?} up; the markers lie roughly in a plane normal to \
                     {f:?} (planarity {:.3}), not flat enough to overrule the file: using {d:?}",
                    report.planarity
                ));
                report.up_axis_source = "declared".into();
                d
            }
            (Some(d), None) if how == Declaration::Assumed => {
                report.warnings.push(format!(
                    "up axis neither declared nor evident from the data; assuming {d:?} \
                     (the format's usual lab frame)"
                ));
                report.up_axis_source = "assumed".into();
                d
            }
            (Some(d), Some(f)) if d != f => {
                report.warnings.push(if how == Declaration::Assumed {
                    format!(
                        "nothing declares the up axis; the markers lie in a plane normal to \
                         {f:?}: using {f:?}"
                    )
                } else {
                    format!(
                        "the source declares {d:?} up but the markers lie in a plane normal to {f:?}; using {f:?}"
                    )
                });
                report.up_axis_source = "data".into();
                f
            }
            (Some(d), Some(_)) if how == Declaration::Assumed => {
                report.up_axis_source = "data".into();
                d
            }
            (Some(d), _) => {
                report.up_axis_source = "declared".into();
                d
            }
            (None, Some(f)) => {
                report.up_axis_source = "data".into();
                f
            }
            (None, None) => {
                report
                    .warnings
                    .push("up axis neither declared nor evident from the data; assuming z".into());
                report.up_axis_source = "default".into();
                UpAxis::Z
            }
        },
        forced => {
            report.up_axis_source = "forced".into();
            if let Some(f) = from_data
                && f != forced
            {
                report.warnings.push(format!(
                    "--up {forced:?} was forced although the markers lie in a plane normal to {f:?}"
                ));
            }
            forced
        }
    };
    report.axis_map = match chosen {
        UpAxis::Y => "x,-z,y",
        UpAxis::X => "y,z,x",
        _ => "x,y,z",
    }
    .into();
    for p in rec.positions.iter_mut() {
        *p = match chosen {
            UpAxis::Y => [p[0], -p[2], p[1]],
            UpAxis::X => [p[1], p[2], p[0]],
            _ => *p,
        };
    }
    rec.provenance
        .details
        .insert("axis_map".into(), report.axis_map.clone());
    rec.provenance
        .details
        .insert("up_axis_source".into(), report.up_axis_source.clone());
    rec.provenance.up_axis = "z".into();
}

fn fill_gaps(rec: &mut MarkerTrajectories, settings: &CleanSettings, report: &mut CleanReport) {
    let n = rec.n_frames();
    let nm = rec.n_markers();
    let t: Vec<f64> = rec.times_s();
    for m in 0..nm {
        let visible = |rec: &MarkerTrajectories, k: usize| rec.positions[k * nm + m][0].is_finite();
        let mut k = 0;
        while k < n {
            if visible(rec, k) {
                k += 1;
                continue;
            }
            let start = k;
            while k < n && !visible(rec, k) {
                k += 1;
            }
            let end = k; // first visible after the gap (or n)
            let len = end - start;
            if start < 2 || end + 1 >= n || len > settings.max_gap_frames {
                continue;
            }
            let idx = [start - 2, start - 1, end, end + 1];
            if !idx.iter().all(|&i| visible(rec, i)) {
                continue;
            }
            let pts: Vec<[f64; 3]> = idx.iter().map(|&i| rec.positions[i * nm + m]).collect();
            let ts: Vec<f64> = idx.iter().map(|&i| t[i]).collect();
            let lagrange = |x: f64, c: usize| -> f64 {
                let mut s = 0.0;
                for a in 0..4 {
                    let mut w = 1.0;
                    for b in 0..4 {
                        if a != b {
                            w *= (x - ts[b]) / (ts[a] - ts[b]);
                        }
                    }
                    s += w * pts[a][c];
                }
                s
            };
            let fills: Vec<[f64; 3]> = (start..end)
                .map(|j| [0, 1, 2].map(|c| lagrange(t[j], c)))
                .collect();
            // Smoothness: the fill must stay near the chord between the gap's ends.
            let smooth = (start..end).zip(&fills).all(|(j, f)| {
                let u = (t[j] - ts[1]) / (ts[2] - ts[1]);
                let chord = [0, 1, 2].map(|c| pts[1][c] + u * (pts[2][c] - pts[1][c]));
                ((f[0] - chord[0]).powi(2) + (f[1] - chord[1]).powi(2) + (f[2] - chord[2]).powi(2))
                    .sqrt()
                    <= settings.max_fill_deviation_m
            });
            if !smooth {
                continue;
            }
            for (j, f) in (start..end).zip(fills) {
                rec.positions[j * nm + m] = f;
                report.frame_flags[j] |= QUALITY_INTERPOLATED;
                report.filled += 1;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn planar(up: char) -> MarkerTrajectories {
        let mut r = MarkerTrajectories::new(vec!["a".into(), "b".into()]);
        r.provenance.up_axis = up.to_string();
        for k in 0..50 {
            let t = k as f64 * 0.01;
            let a = [0.1 * t, 0.05 * (3.0 * t).sin(), 0.02];
            let b = [0.1 * t + 0.03, 0.05 * (3.0 * t + 0.5).sin() + 0.01, 0.02];
            let map = |p: [f64; 3]| if up == 'y' { [p[0], p[2], -p[1]] } else { p };
            r.push_frame(k * 10_000_000, k as u64, &[map(a), map(b)])
                .expect("frame");
        }
        r
    }

    #[test]
    fn y_up_becomes_z_up_by_declaration_and_by_data() {
        let z = planar('z');
        let y = planar('y');
        let (out, rep) = clean(&y, &CleanSettings::default()).expect("clean");
        assert_eq!(rep.axis_map, "x,-z,y");
        assert_eq!(rep.up_axis_source, "declared");
        for (a, b) in out.positions.iter().zip(&z.positions) {
            assert!(
                (0..3).all(|k| (a[k] - b[k]).abs() < 1e-15),
                "{a:?} vs {b:?}"
            );
        }
        // The same file with no declaration: the principal plane decides.
        let mut undeclared = y.clone();
        undeclared.provenance.up_axis = "unknown".into();
        let (out2, rep2) = clean(&undeclared, &CleanSettings::default()).expect("clean");
        assert_eq!(rep2.up_axis_source, "data");
        assert_eq!(out2.positions, out.positions);
        // A wrong declaration is overruled and reported.
        let mut wrong = y.clone();
        wrong.provenance.up_axis = "z".into();
        let (out3, rep3) = clean(&wrong, &CleanSettings::default()).expect("clean");
        assert_eq!(out3.positions, out.positions);
        assert!(
            rep3.warnings.iter().any(|w| w.contains("declares")),
            "{:?}",
            rep3.warnings
        );
    }

    /// A walker in a Y-up lab (BTS, POINT:Y_SCREEN = +Y): forward x, up y, a little lateral z.
    /// The cloud is roughly planar with normal z (λ_min/λ_mid ≈ 0.01), which must not
    /// overrule the file's own statement; a flat swimmer layer (≪ 1e-3) still does.
    fn walker(lateral: f64) -> MarkerTrajectories {
        let mut r = MarkerTrajectories::new(vec!["head".into(), "heel".into(), "hip".into()]);
        r.provenance.up_axis = "y".into();
        r.provenance
            .details
            .insert("up_axis_source".into(), "POINT:Y_SCREEN".into());
        for k in 0..200 {
            let t = k as f64 * 0.01;
            let s = (7.0 * t).sin();
            let frame = [
                [1.2 * t, 1.70 + 0.02 * s, lateral * s],
                [1.2 * t - 0.1 * s, 0.05 + 0.05 * s.abs(), -lateral],
                [1.2 * t, 1.00 + 0.03 * s, lateral * (7.0 * t).cos()],
            ];
            r.push_frame(k * 10_000_000, k as u64 + 1, &frame)
                .expect("frame");
        }
        r
    }

    #[test]
    fn a_stated_y_up_survives_a_roughly_planar_walk() {
        let (_, rep) = clean(&walker(0.08), &CleanSettings::default()).expect("clean");
        assert!(
            rep.planarity > FLAT_EXPLICIT && rep.planarity < FLAT,
            "{}",
            rep.planarity
        );
        assert_eq!(rep.axis_map, "x,-z,y", "Y up as the file says");
        assert_eq!(rep.up_axis_source, "declared");
        assert!(
            rep.warnings.iter().any(|w| w.contains("not flat enough")),
            "{:?}",
            rep.warnings
        );
        // the same cloud with the up axis only a convention (Motive): the data wins
        let mut conv = walker(0.08);
        conv.provenance.details.remove("up_axis_source");
        let (_, rep) = clean(&conv, &CleanSettings::default()).expect("clean");
        assert_eq!(
            (rep.axis_map.as_str(), rep.up_axis_source.as_str()),
            ("x,y,z", "data")
        );
        // a flat layer overrides even a stated axis
        let (_, rep) = clean(&walker(1e-5), &CleanSettings::default()).expect("clean");
        assert!(rep.planarity < FLAT_EXPLICIT, "{}", rep.planarity);
        assert_eq!(
            (rep.axis_map.as_str(), rep.up_axis_source.as_str()),
            ("x,y,z", "data")
        );
    }

    #[test]
    fn an_assumed_axis_is_never_reported_declared() {
        // C3D without POINT:Y_SCREEN: z assumed. Planar data normal to z → "data".
        let mut r = planar('z');
        r.provenance
            .details
            .insert("up_axis_source".into(), "assumed (C3D lab frame)".into());
        let (_, rep) = clean(&r, &CleanSettings::default()).expect("clean");
        assert_eq!(rep.up_axis_source, "data");
        // a cloud with no plane: "assumed", with a warning
        let mut blob = MarkerTrajectories::new(vec!["a".into()]);
        blob.provenance.up_axis = "z".into();
        blob.provenance
            .details
            .insert("up_axis_source".into(), "assumed (C3D lab frame)".into());
        for k in 0..60u64 {
            let t = k as f64;
            let p = [(1.3 * t).sin(), (2.1 * t).cos(), (0.7 * t).sin()];
            blob.push_frame(k as i64 * 10_000_000, k, &[p])
                .expect("frame");
        }
        let (_, rep) = clean(&blob, &CleanSettings::default()).expect("clean");
        assert_eq!(rep.up_axis_source, "assumed");
        assert!(
            rep.warnings.iter().any(|w| w.contains("neither declared")),
            "{:?}",
            rep.warnings
        );
    }

    #[test]
    fn importer_warnings_reach_the_report() {
        let mut r = planar('z');
        r.provenance
            .details
            .insert("warning_x".into(), "a renamed label".into());
        r.provenance
            .details
            .insert("note_y".into(), "not a warning".into());
        let (_, rep) = clean(&r, &CleanSettings::default()).expect("clean");
        assert_eq!(rep.warnings, vec!["a renamed label".to_string()]);
    }

    #[test]
    fn duplicates_dropped_conflicts_refused_order_restored() {
        let r = planar('z');
        let mut shuffled = r.clone();
        // swap frames 3 and 4, and duplicate frame 10
        let nm = r.n_markers();
        shuffled.stamps_ns.swap(3, 4);
        shuffled.frame_numbers.swap(3, 4);
        for m in 0..nm {
            shuffled.positions.swap(3 * nm + m, 4 * nm + m);
        }
        let f10: Vec<[f64; 3]> = r.frame(10).to_vec();
        shuffled.push_frame(r.stamps_ns[10], 10, &f10).expect("dup");
        let (out, rep) = clean(
            &shuffled,
            &CleanSettings {
                max_gap_frames: 0,
                ..Default::default()
            },
        )
        .expect("clean");
        assert!(rep.reordered);
        assert_eq!(rep.duplicates_dropped, 1);
        assert_eq!(out.stamps_ns, r.stamps_ns);
        assert_eq!(out.positions, r.positions);
        let mut conflict = r.clone();
        let mut other = f10.clone();
        other[0][0] += 1e-3;
        conflict
            .push_frame(r.stamps_ns[10], 99, &other)
            .expect("conflict");
        let e = clean(&conflict, &CleanSettings::default())
            .expect_err("conflict")
            .to_string();
        assert!(
            e.contains("stamp 100000000 ns") && e.contains("frames 10 and 99"),
            "{e}"
        );
    }

    #[test]
    fn short_smooth_gaps_filled_and_flagged_long_ones_kept() {
        let r = planar('z');
        let mut g = r.clone();
        let nm = g.n_markers();
        for k in 20..22 {
            g.positions[k * nm] = [f64::NAN; 3];
        }
        for k in 30..40 {
            g.positions[k * nm + 1] = [f64::NAN; 3];
        }
        let (out, rep) = clean(&g, &CleanSettings::default()).expect("clean");
        assert_eq!(rep.filled, 2);
        assert_eq!(
            rep.frame_flags[20] & QUALITY_INTERPOLATED,
            QUALITY_INTERPOLATED
        );
        for k in 20..22 {
            let (a, b) = (out.position(k, 0), r.position(k, 0));
            assert!((0..3).all(|c| (a[c] - b[c]).abs() < 1e-5), "{a:?} vs {b:?}");
        }
        assert!((30..40).all(|k| out.position(k, 1)[0].is_nan()));
    }
}
