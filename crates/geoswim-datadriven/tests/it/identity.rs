//! Identity repair on simulated recordings whose marker identities were destroyed
//! the ways real recorders destroy them: per-frame indices (MOCAP4ROS2 OptiTrack
//! driver), Motive's hopping `Unlabeled` columns, and a labelling swap.

use geoswim_core::{Gait, System};
use geoswim_datadriven::identity::{IdentitySettings, TieBreak, repair_identities};
use geoswim_datadriven::markers::MarkerTrajectories;
use geoswim_datadriven::motion::{MotionSettings, extract_motion};
use geoswim_datadriven::rig::Rig;
use geoswim_datadriven::state::QUALITY_LABEL_REPAIRED;
use geoswim_datadriven::synth::{SynthSettings, synthesize};
use rand::rngs::StdRng;
use rand::seq::SliceRandom;
use rand::{RngExt, SeedableRng};

fn recording(rig: Rig, seed: u64) -> MarkerTrajectories {
    let system = System::preset("piecewise").expect("piecewise preset");
    let gait = Gait::circle([0.0, 0.0], 2.0);
    let mut settings = SynthSettings::new(rig);
    settings.noise_m = 3e-4;
    settings.dropout_rate = 0.01;
    settings.seed = seed;
    let mut rec = synthesize(&system, &gait, &settings)
        .expect("synth")
        .markers;
    rec.provenance.source_file = format!("synth-seed-{seed}");
    rec
}

/// The message of an expected error (without printing a whole recording if there is none).
fn error_of<T>(r: geoswim_datadriven::Result<T>) -> String {
    match r {
        Ok(_) => panic!("expected an error"),
        Err(e) => e.to_string(),
    }
}

fn default_rig() -> Rig {
    Rig::piecewise_default(2, 0.22)
}

/// MOCAP4ROS2 OptiTrack driver: only the visible points, in random order, as `idx:0..`.
fn per_frame_indices(rec: &MarkerTrajectories, seed: u64) -> MarkerTrajectories {
    let n = rec.n_markers();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut out = MarkerTrajectories::new((0..n).map(|i| format!("idx:{i}")).collect());
    for f in 0..rec.n_frames() {
        let mut vis: Vec<[f64; 3]> = rec
            .frame(f)
            .iter()
            .copied()
            .filter(|p| p[0].is_finite())
            .collect();
        vis.shuffle(&mut rng);
        vis.resize(n, [f64::NAN; 3]);
        out.push_frame(rec.stamps_ns[f], rec.frame_numbers[f], &vis)
            .expect("frame");
    }
    out.labels_stable = false;
    out.provenance = rec.provenance.clone();
    out.provenance.source_format = "mcap".into();
    out
}

/// Motive: each physical marker gets a new `Unlabeled NNNN` column after every dropout;
/// the columns are listed in a random order.
fn hopping_columns(rec: &MarkerTrajectories, seed: u64) -> MarkerTrajectories {
    let (n, nf) = (rec.n_markers(), rec.n_frames());
    // (marker, first frame, last frame) of every visible run.
    let mut runs = Vec::new();
    for m in 0..n {
        let mut start = None;
        for f in 0..=nf {
            let vis = f < nf && rec.visible(f, m);
            match (vis, start) {
                (true, None) => start = Some(f),
                (false, Some(s)) => {
                    runs.push((m, s, f));
                    start = None;
                }
                _ => {}
            }
        }
    }
    let mut rng = StdRng::seed_from_u64(seed);
    runs.shuffle(&mut rng);
    let labels = (0..runs.len())
        .map(|i| format!("Unlabeled {}", 1000 + i))
        .collect();
    let mut out = MarkerTrajectories::new(labels);
    let k = runs.len();
    for f in 0..nf {
        let row: Vec<[f64; 3]> = runs
            .iter()
            .map(|&(m, a, b)| {
                if (a..b).contains(&f) {
                    rec.position(f, m)
                } else {
                    [f64::NAN; 3]
                }
            })
            .collect();
        debug_assert_eq!(row.len(), k);
        out.push_frame(rec.stamps_ns[f], rec.frame_numbers[f], &row)
            .expect("frame");
    }
    out.labels_stable = false;
    out.provenance = rec.provenance.clone();
    out.provenance.source_format = "motive-csv".into();
    out
}

/// Two neighbouring markers (across the actuator boundary, the closest pair) swap labels for a stretch.
fn swapped_stretch(
    rec: &MarkerTrajectories,
    a: &str,
    b: &str,
    frames: std::ops::Range<usize>,
) -> MarkerTrajectories {
    let mut out = rec.clone();
    let (ia, ib) = (
        rec.marker_index(a).expect("label a"),
        rec.marker_index(b).expect("label b"),
    );
    let n = rec.n_markers();
    for f in frames {
        out.positions.swap(f * n + ia, f * n + ib);
    }
    // The recorder's labels are not to be trusted.
    out.labels_stable = false;
    out
}

/// Fraction of marker observations (visible in either) that agree bit for bit.
fn fraction_correct(got: &MarkerTrajectories, want: &MarkerTrajectories) -> f64 {
    assert_eq!(got.labels, want.labels);
    assert_eq!(got.stamps_ns, want.stamps_ns);
    let (mut total, mut ok) = (0usize, 0usize);
    for (g, w) in got.positions.iter().zip(&want.positions) {
        let (gv, wv) = (g[0].is_finite(), w[0].is_finite());
        if !gv && !wv {
            continue;
        }
        total += 1;
        if gv && wv && g.iter().zip(w).all(|(a, b)| a.to_bits() == b.to_bits()) {
            ok += 1;
        }
    }
    ok as f64 / total as f64
}

/// Largest shape difference between the motions of two recordings, over usable frames of both.
fn shape_difference(a: &MarkerTrajectories, b: &MarkerTrajectories, rig: &Rig) -> f64 {
    let ma = extract_motion(a, rig, &MotionSettings::default()).expect("motion a");
    let mb = extract_motion(b, rig, &MotionSettings::default()).expect("motion b");
    assert_eq!(ma.len(), mb.len());
    assert_eq!(ma.n_usable(), mb.n_usable(), "usable frames differ");
    let mut worst = 0.0f64;
    for k in 0..ma.len() {
        if !(ma.usable(k) && mb.usable(k)) {
            continue;
        }
        for (x, y) in ma.alpha_at(k).iter().zip(mb.alpha_at(k)) {
            worst = worst.max((x - y).abs());
        }
    }
    worst
}

/// The piecewise circle gait swims tail first (its bending wave runs tail to head),
/// so the symmetric default rig needs `TieBreak::TailLeads`.
fn settings() -> IdentitySettings {
    IdentitySettings {
        tie_break: TieBreak::TailLeads,
        ..IdentitySettings::default()
    }
}

fn check_repair(name: &str, original: &MarkerTrajectories, destroyed: &MarkerTrajectories) {
    let rig = default_rig();
    let (repaired, report) = repair_identities(destroyed, &rig, &settings()).expect("repair");
    let frac = fraction_correct(&repaired, original);
    println!(
        "{name}: {frac:.5} of observations correct; relabelled {}, swaps {}, re-identified {}, \
         tracks {}, strays {}, ambiguous {}, starts {:?}, gate {:.4} m; {:?}",
        report.frames_relabelled,
        report.swaps_repaired,
        report.reidentified,
        report.tracks,
        report.unassigned_points,
        report.ambiguous_frames.len(),
        report.starts,
        report.gate_m,
        report.head_tail
    );
    assert!(frac >= 0.995, "{name}: only {frac} of observations correct");
    assert!(repaired.labels_stable);
    assert_eq!(repaired.frame_numbers, original.frame_numbers);
    assert!(!report.passthrough);
    assert_eq!(report.frame_flags.len(), original.n_frames());
    let ht = report.head_tail.as_ref().expect("head/tail decision");
    assert!(ht.symmetric_rig, "{ht:?}");
    assert!(ht.rule.contains("tie-break"), "{ht:?}");
    let shape = shape_difference(&repaired, original, &rig);
    println!("{name}: largest shape difference {shape:e}");
    assert!(shape < 1e-9, "{name}: shapes differ by {shape}");
}

#[test]
fn per_frame_indices_are_reidentified() {
    let original = recording(default_rig(), 11);
    let destroyed = per_frame_indices(&original, 5);
    check_repair("per-frame indices", &original, &destroyed);
    let (_, report) = repair_identities(&destroyed, &default_rig(), &settings()).expect("repair");
    // Every frame came from meaningless columns: every frame is flagged.
    assert!(
        report
            .frame_flags
            .iter()
            .all(|&q| q & QUALITY_LABEL_REPAIRED != 0)
    );
}

#[test]
fn hopping_motive_columns_are_joined() {
    let original = recording(default_rig(), 12);
    let destroyed = hopping_columns(&original, 6);
    assert!(
        destroyed.n_markers() > 2 * original.n_markers(),
        "hops: {}",
        destroyed.n_markers()
    );
    check_repair("hopping columns", &original, &destroyed);
}

#[test]
fn a_swapped_stretch_is_undone() {
    let original = recording(default_rig(), 13);
    let destroyed = swapped_stretch(&original, "a1:2", "a2:0", 100..220);
    assert!(fraction_correct(&destroyed, &original) < 0.97);
    check_repair("swapped stretch", &original, &destroyed);
    let (_, report) = repair_identities(&destroyed, &default_rig(), &settings()).expect("repair");
    // The swapped frames, and only those with a swapped marker seen, are flagged.
    let flagged = report
        .frame_flags
        .iter()
        .filter(|&&q| q & QUALITY_LABEL_REPAIRED != 0)
        .count();
    assert!((100..=120).contains(&flagged), "{flagged} frames flagged");
    assert!(report.frame_flags[..100].iter().all(|&q| q == 0));
}

#[test]
fn the_wrong_tie_break_mirrors_a_symmetric_rig() {
    let original = recording(default_rig(), 14);
    let destroyed = per_frame_indices(&original, 7);
    let wrong = IdentitySettings {
        tie_break: TieBreak::HeadLeads,
        ..IdentitySettings::default()
    };
    let (repaired, report) = repair_identities(&destroyed, &default_rig(), &wrong).expect("repair");
    assert!(fraction_correct(&repaired, &original) < 0.1);
    // Reading the labels backwards gives the original.
    let mut mirrored = repaired.clone();
    let n = mirrored.n_markers();
    for row in mirrored.positions.chunks_mut(n) {
        row.reverse();
    }
    let frac = fraction_correct(&mirrored, &original);
    assert!(frac >= 0.995, "mirrored: {frac}");
    let ht = report.head_tail.expect("decision");
    assert!(ht.net_motion_towards_head_m > 0.0, "{ht:?}");
}

#[test]
fn an_asymmetric_rig_decides_head_and_tail_by_spacing() {
    let mut rig = default_rig();
    for a in rig.actuators.iter_mut() {
        // Middle markers moved towards the tail: 0.1, 0.35, 0.9 of each actuator.
        a.marker_s[1] = a.marker_s[0] + 0.25 * (a.marker_s[2] - a.marker_s[0]) / 0.8;
    }
    rig.validate("test").expect("rig");
    let original = recording(rig.clone(), 15);
    let destroyed = per_frame_indices(&original, 8);
    for tie_break in [TieBreak::HeadLeads, TieBreak::TailLeads] {
        let s = IdentitySettings {
            tie_break,
            ..IdentitySettings::default()
        };
        let (repaired, report) = repair_identities(&destroyed, &rig, &s).expect("repair");
        let frac = fraction_correct(&repaired, &original);
        let ht = report.head_tail.expect("decision");
        assert!(frac >= 0.995, "{tie_break:?}: {frac}; {ht:?}");
        assert!(!ht.symmetric_rig && ht.rule == "spacing pattern", "{ht:?}");
        assert!(ht.spacing_cost_chosen < ht.spacing_cost_reversed, "{ht:?}");
    }
}

#[test]
fn stray_points_are_left_out() {
    let original = recording(default_rig(), 16);
    let mut destroyed = per_frame_indices(&original, 9);
    // Two extra columns: a reflection 0.5 m off, and a flicker near the body every 7th frame.
    let n = destroyed.n_markers();
    let mut rng = StdRng::seed_from_u64(3);
    let mut with_strays = MarkerTrajectories::new((0..n + 2).map(|i| format!("idx:{i}")).collect());
    for f in 0..destroyed.n_frames() {
        let mut row = destroyed.frame(f).to_vec();
        row.push([0.5 + 1e-3 * rng.random::<f64>(), 0.5, 0.0]);
        row.push(if f % 7 == 0 {
            [0.0, 0.15, 0.02]
        } else {
            [f64::NAN; 3]
        });
        with_strays
            .push_frame(destroyed.stamps_ns[f], destroyed.frame_numbers[f], &row)
            .expect("frame");
    }
    with_strays.labels_stable = false;
    with_strays.provenance = destroyed.provenance.clone();
    destroyed = with_strays;
    let (repaired, report) =
        repair_identities(&destroyed, &default_rig(), &settings()).expect("repair");
    let frac = fraction_correct(&repaired, &original);
    assert!(frac >= 0.995, "{frac}");
    assert!(
        report.unassigned_points >= destroyed.n_frames(),
        "{}",
        report.unassigned_points
    );
}

#[test]
fn stable_labels_pass_through_unchanged() {
    let original = recording(default_rig(), 17);
    let (out, report) = repair_identities(&original, &default_rig(), &settings()).expect("pass");
    assert!(report.passthrough);
    assert_eq!(report.frames_relabelled, 0);
    assert!(report.frame_flags.iter().all(|&q| q == 0));
    assert_eq!(fraction_correct(&out, &original), 1.0);
    assert_eq!(out.labels, original.labels);
    assert_eq!(out.stamps_ns, original.stamps_ns);
}

#[test]
fn too_few_points_is_a_clear_error() {
    let original = recording(default_rig(), 18);
    let mut destroyed = per_frame_indices(&original, 10);
    // The recorder never sees the last of the six: drop one point from every frame.
    let n = destroyed.n_markers();
    for row in destroyed.positions.chunks_mut(n) {
        let last = row.iter().rposition(|p| p[0].is_finite());
        if let Some(i) = last {
            row[i] = [f64::NAN; 3];
        }
    }
    let e = error_of(repair_identities(&destroyed, &default_rig(), &settings()));
    assert!(e.contains("synth-seed-18"), "{e}");
    assert!(
        e.contains("at most 5 points") && e.contains("the rig has 6 markers"),
        "{e}"
    );
}

#[test]
fn a_rig_with_more_markers_than_ever_seen_is_a_clear_error() {
    let original = recording(default_rig(), 19);
    let destroyed = per_frame_indices(&original, 11);
    let e = error_of(repair_identities(
        &destroyed,
        &Rig::piecewise_default(3, 0.22),
        &settings(),
    ));
    assert!(
        e.contains("at most 6 points") && e.contains("the rig has 9 markers"),
        "{e}"
    );
}

#[test]
fn a_rig_of_the_wrong_size_is_a_clear_error() {
    let original = recording(default_rig(), 20);
    let destroyed = per_frame_indices(&original, 12);
    let e = error_of(repair_identities(
        &destroyed,
        &Rig::piecewise_default(2, 0.6),
        &settings(),
    ));
    assert!(
        e.contains("spaced like the rig") && e.contains("body_length_m"),
        "{e}"
    );
}

/// Ten recordings per destruction mode (different noise, dropouts and shuffles), and a
/// harder recorder (1 mm noise, three times the dropouts, a gait twice as large).
#[test]
fn many_seeds_and_a_harder_recorder() {
    let rig = default_rig();
    let system = System::preset("piecewise").expect("piecewise preset");
    for (noise, dropout, radius, need) in [(3e-4, 0.01, 2.0, 0.995), (1e-3, 0.03, 4.0, 0.99)] {
        for mode in 0..3 {
            let (mut worst, mut sum, mut swaps) = (1.0f64, 0.0, 0);
            for seed in 0..10u64 {
                let mut st = SynthSettings::new(rig.clone());
                st.noise_m = noise;
                st.dropout_rate = dropout;
                st.seed = 200 + seed;
                let original = synthesize(&system, &Gait::circle([0.0, 0.0], radius), &st)
                    .expect("synth")
                    .markers;
                let destroyed = match mode {
                    0 => per_frame_indices(&original, seed),
                    1 => hopping_columns(&original, seed),
                    _ => swapped_stretch(&original, "a1:2", "a2:0", 100..220),
                };
                let (repaired, report) =
                    repair_identities(&destroyed, &rig, &settings()).expect("repair");
                swaps += report.swaps_repaired;
                let frac = fraction_correct(&repaired, &original);
                if frac < need {
                    println!("seed {seed} mode {mode}: {frac}");
                }
                worst = worst.min(frac);
                sum += frac;
            }
            println!(
                "noise {noise} m, dropouts {dropout}, gait radius {radius}, mode {mode}: \
                 worst {worst:.5}, mean {:.5}",
                sum / 10.0
            );
            assert!(worst >= need, "mode {mode}: worst {worst} < {need}");
            if noise > 5e-4 {
                // 1 mm noise at a 22 mm spacing: the tracker does swap neighbours, and the
                // rigid-distance check catches it (seed 204 of this set, frame 137).
                assert!(swaps > 0, "no swap repaired");
            }
        }
    }
}

/// Gait circle of radius 5: α up to 5, i.e. 2.5 rad of bending per actuator.
#[test]
fn a_strongly_curved_body_is_ordered_and_tracked() {
    let rig = default_rig();
    let system = System::preset("piecewise").expect("piecewise preset");
    for seed in 0..5u64 {
        let mut st = SynthSettings::new(rig.clone());
        st.noise_m = 3e-4;
        st.dropout_rate = 0.01;
        st.seed = 300 + seed;
        let original = synthesize(&system, &Gait::circle([0.0, 0.0], 5.0), &st)
            .expect("synth")
            .markers;
        let destroyed = hopping_columns(&original, seed);
        let (repaired, _) = repair_identities(&destroyed, &rig, &settings()).expect("repair");
        let frac = fraction_correct(&repaired, &original);
        assert!(frac >= 0.995, "seed {seed}: {frac}");
    }
}

#[test]
fn bad_settings_name_the_field() {
    let original = recording(default_rig(), 21);
    let destroyed = per_frame_indices(&original, 13);
    let bad = IdentitySettings {
        max_jump_m: Some(-1.0),
        ..IdentitySettings::default()
    };
    let e = error_of(repair_identities(&destroyed, &default_rig(), &bad));
    assert!(e.contains("max_jump_m"), "{e}");
    // An explicit gate is used as given.
    let given = IdentitySettings {
        max_jump_m: Some(0.008),
        tie_break: TieBreak::TailLeads,
        ..IdentitySettings::default()
    };
    let (repaired, report) = repair_identities(&destroyed, &default_rig(), &given).expect("repair");
    assert_eq!(report.gate_m, 0.008);
    assert!(fraction_correct(&repaired, &original) >= 0.995);
}
