//! Damaged and unexpected MCAP input: every case is an `Err` naming the file and the
//! position, never a panic and never a silently shorter recording.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use geoswim_datadriven::MarkerTrajectories;
use geoswim_datadriven::mcap_log::{
    GeoswimLogOut, LogCompression, LogWriteOptions, MARKERS_SCHEMA_TEXT, read_log, read_log_bytes,
    write_log_bytes,
};
use proptest::prelude::*;

fn markers(n_frames: usize) -> MarkerTrajectories {
    let mut m = MarkerTrajectories::new((0..6).map(|k| format!("a{}:{}", k / 3, k % 3)).collect());
    for f in 0..n_frames {
        let row: Vec<[f64; 3]> = (0..6)
            .map(|k| {
                if (f + k) % 7 == 0 {
                    [f64::NAN; 3]
                } else {
                    [f as f64 * 0.01, k as f64, -0.5]
                }
            })
            .collect();
        m.push_frame(f as i64 * 10_000_000, f as u64, &row)
            .expect("frame");
    }
    m
}

fn log_bytes(compression: LogCompression, n_frames: usize) -> Vec<u8> {
    let m = markers(n_frames);
    write_log_bytes(
        &GeoswimLogOut::markers_only(&m),
        &LogWriteOptions {
            compression,
            chunk_size: 2048,
        },
    )
    .expect("encodes")
}

/// Top-level records: (offset, opcode, content start, content end).
fn records(bytes: &[u8]) -> Vec<(usize, u8, usize, usize)> {
    let mut out = Vec::new();
    let mut off = 8;
    while off + 9 <= bytes.len() {
        let op = bytes[off];
        let len = u64::from_le_bytes(bytes[off + 1..off + 9].try_into().expect("8")) as usize;
        out.push((off, op, off + 9, off + 9 + len));
        off += 9 + len;
        if op == 0x02 {
            break;
        }
    }
    out
}

const NAME: &str = "damaged.mcap";

fn assert_located(e: &geoswim_datadriven::Error, what: &str) {
    let text = e.to_string();
    assert!(
        text.contains(NAME),
        "{what}: error does not name the file: {text}"
    );
    assert!(
        text.contains("byte"),
        "{what}: error does not give a byte offset: {text}"
    );
}

#[test]
fn truncated_files_are_errors_at_every_cut() {
    for compression in [LogCompression::Zstd, LogCompression::None] {
        let bytes = log_bytes(compression, 60);
        let chunks: Vec<_> = records(&bytes)
            .into_iter()
            .filter(|r| r.1 == 0x06)
            .collect();
        assert!(chunks.len() >= 2, "several chunks");
        let (c_off, _, c_start, c_end) = chunks[1];
        let mut cuts = vec![
            0,
            3,
            8,
            12,
            17,
            c_off,
            c_off + 5,
            c_start + 30,
            (c_start + c_end) / 2,
            c_end - 1,
        ];
        cuts.extend((0..bytes.len()).step_by(37));
        cuts.extend([bytes.len() - 9, bytes.len() - 8, bytes.len() - 1]);
        for cut in cuts {
            let e = read_log_bytes(&bytes[..cut], Path::new(NAME))
                .expect_err(&format!("cut at {cut} of {}", bytes.len()));
            assert_located(&e, &format!("cut at {cut}"));
        }
        // The intact file reads.
        read_log_bytes(&bytes, Path::new(NAME)).expect("whole file");
    }
}

#[test]
fn truncation_inside_a_chunk_names_the_chunk_offset() {
    let bytes = log_bytes(LogCompression::None, 60);
    let (c_off, _, c_start, c_end) = records(&bytes)
        .into_iter()
        .find(|r| r.1 == 0x06)
        .expect("chunk");
    let cut = (c_start + c_end) / 2;
    let e = read_log_bytes(&bytes[..cut], Path::new(NAME)).expect_err("cut");
    let text = e.to_string();
    assert!(text.contains(&format!("byte {c_off}")), "{text}");
    assert!(text.contains("truncated"), "{text}");
}

#[test]
fn corrupt_chunks_are_errors() {
    for compression in [
        LogCompression::Zstd,
        LogCompression::Lz4,
        LogCompression::None,
    ] {
        let bytes = log_bytes(compression, 60);
        let chunks: Vec<_> = records(&bytes)
            .into_iter()
            .filter(|r| r.1 == 0x06)
            .collect();
        for &(c_off, _, c_start, c_end) in &chunks {
            // Inside the compressed records (not the lz4 frame's trailing end mark, whose
            // damage leaves the decompressed bytes intact and the CRC matching).
            for back in [20usize, 60, (c_end - c_start) / 2] {
                let mut bad = bytes.clone();
                let at = c_end - back;
                bad[at] ^= 0x5a;
                bad[at - 1] ^= 0xff;
                let e = read_log_bytes(&bad, Path::new(NAME))
                    .expect_err(&format!("{compression:?}: flipped bytes at {at}"));
                let text = e.to_string();
                assert_located(&e, &format!("{compression:?} flip at {at}"));
                assert!(text.contains(&format!("chunk at byte {c_off}")), "{text}");
            }
        }
    }
}

fn one_message_file(data: &[u8], schema_text: &str) -> Vec<u8> {
    let mut w = mcap::WriteOptions::new()
        .profile("ros2")
        .compression(None)
        .calculate_chunk_crcs(false)
        .create(std::io::Cursor::new(Vec::new()))
        .expect("writer");
    let s = w
        .add_schema(
            "mocap4r2_msgs/msg/Markers",
            "ros2msg",
            schema_text.as_bytes(),
        )
        .expect("schema");
    let c = w
        .add_channel(s, "/mocap/markers", "cdr", &BTreeMap::new())
        .expect("channel");
    w.write_to_known_channel(
        &mcap::records::MessageHeader {
            channel_id: c,
            sequence: 0,
            log_time: 5,
            publish_time: 5,
        },
        data,
    )
    .expect("message");
    w.finish().expect("finish");
    w.into_inner().into_inner()
}

fn good_message() -> Vec<u8> {
    let mut w = geoswim_datadriven::cdr::Writer::new();
    w.i32(1);
    w.u32(2);
    w.string("mocap");
    w.u32(3);
    w.u32(2);
    for k in 0..2 {
        w.u8(2);
        w.i32(k);
        w.string(&format!("m{k}"));
        w.f64(0.5);
        w.f64(1.5);
        w.f64(2.5);
    }
    w.finish()
}

#[test]
fn a_hand_built_message_reads_and_bad_ones_name_the_field() {
    let ok = read_log_bytes(
        &one_message_file(&good_message(), MARKERS_SCHEMA_TEXT),
        Path::new(NAME),
    )
    .expect("reads");
    let m = ok.markers.expect("markers");
    assert_eq!(m.labels, ["m0", "m1"]);
    assert_eq!(m.stamps_ns, [1_000_000_002]);
    assert_eq!(m.frame_numbers, [3]);
    // Cut the message inside the second marker's translation.
    let msg = good_message();
    let short = &msg[..msg.len() - 12];
    let e = read_log_bytes(
        &one_message_file(short, MARKERS_SCHEMA_TEXT),
        Path::new(NAME),
    )
    .expect_err("short message");
    let text = e.to_string();
    assert_located(&e, "short message");
    assert!(text.contains("markers[1].translation.y at byte"), "{text}");
    assert!(text.contains("/mocap/markers"), "{text}");
    // Absurd count.
    let mut absurd = good_message();
    absurd[28..32].copy_from_slice(&0x7fff_ffffu32.to_le_bytes());
    let e = read_log_bytes(
        &one_message_file(&absurd, MARKERS_SCHEMA_TEXT),
        Path::new(NAME),
    )
    .expect_err("absurd count");
    assert!(e.to_string().contains("do not fit"), "{e}");
}

#[test]
fn unknown_and_parameter_list_encapsulations_are_refused() {
    for (id, word) in [
        (0x03u8, "parameter-list"),
        (0x09, "delimited"),
        (0x42, "unknown"),
    ] {
        let mut msg = good_message();
        msg[1] = id;
        let e = read_log_bytes(
            &one_message_file(&msg, MARKERS_SCHEMA_TEXT),
            Path::new(NAME),
        )
        .expect_err("encapsulation");
        let text = e.to_string();
        assert!(text.contains(word), "{text}");
        assert_located(&e, "encapsulation");
    }
    // XCDR2 plain (alignment capped at 4) is unit-tested in src/cdr.rs.
}

#[test]
fn wrong_schema_is_a_schema_error() {
    let no_translation = MARKERS_SCHEMA_TEXT.replace("geometry_msgs/Point translation\n", "");
    let e = read_log_bytes(
        &one_message_file(&good_message(), &no_translation),
        Path::new(NAME),
    )
    .expect_err("no translation");
    assert!(matches!(e, geoswim_datadriven::Error::Schema { .. }), "{e}");
    let text = e.to_string();
    assert!(
        text.contains("/mocap/markers") && text.contains("translation"),
        "{text}"
    );
    let missing_block =
        MARKERS_SCHEMA_TEXT.replace("MSG: geometry_msgs/Point", "MSG: geometry_msgs/Pointy");
    let e = read_log_bytes(
        &one_message_file(&good_message(), &missing_block),
        Path::new(NAME),
    )
    .expect_err("no Point block");
    assert!(e.to_string().contains("geometry_msgs/Point"), "{e}");
}

#[test]
fn not_an_mcap_and_missing_files() {
    let e = read_log_bytes(b"hello world, not a log", Path::new(NAME)).expect_err("not mcap");
    assert!(e.to_string().contains("byte 0"), "{e}");
    let e = read_log(&PathBuf::from("/nonexistent/dir/x.mcap")).expect_err("missing");
    assert!(matches!(e, geoswim_datadriven::Error::Io { .. }), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 300, ..ProptestConfig::default() })]

    /// Random byte mutations and truncations of valid logs never panic.
    #[test]
    fn mutations_never_panic(
        which in 0usize..3,
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        cut in any::<prop::sample::Index>(),
        do_cut in any::<bool>(),
    ) {
        let compression = [LogCompression::None, LogCompression::Zstd, LogCompression::Lz4][which];
        let mut bytes = log_bytes(compression, 12);
        for (i, v) in edits {
            let at = i.index(bytes.len());
            bytes[at] = v;
        }
        if do_cut {
            let c = cut.index(bytes.len());
            bytes.truncate(c);
        }
        let _ = read_log_bytes(&bytes, Path::new(NAME));
    }

    /// Mutations of the uncompressed-chunk log inside message payloads only (CRC off):
    /// the CDR decoder itself must never panic.
    #[test]
    fn payload_mutations_never_panic(
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..6),
    ) {
        let mut msg = good_message();
        for (i, v) in edits {
            let at = i.index(msg.len());
            msg[at] = v;
        }
        let _ = read_log_bytes(&one_message_file(&msg, MARKERS_SCHEMA_TEXT), Path::new(NAME));
    }
}
