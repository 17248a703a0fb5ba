//! Fuzz the CSV importers: OptiTrack Motive (markers only, and the take reader with
//! rigid bodies) and geoswim's tidy CSV, all on the same bytes.
#![no_main]

use geoswim_datadriven::import::ImportOptions;
use geoswim_datadriven::import::motive::{parse_motive_csv, read_motive_take};
use geoswim_datadriven::import::tidy_csv::parse_tidy_csv;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = std::hint::black_box(parse_motive_csv(data, "fuzz.csv"));
    let _ = std::hint::black_box(read_motive_take(
        data,
        "fuzz.csv",
        &ImportOptions::default(),
    ));
    let _ = std::hint::black_box(parse_tidy_csv(data, "fuzz.csv"));
});
