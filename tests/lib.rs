//! Shared helpers of the cross-crate tests, and the withheld-effect benchmark of the diagnosis.

pub mod diagnosis_benchmark;

use std::io::Read;
use std::path::Path;

/// Reads every float64 array of an `.npz` file: (name, shape, data).
pub fn read_npz(path: &Path) -> Vec<(String, Vec<usize>, Vec<f64>)> {
    let file = std::fs::File::open(path).expect("npz exists");
    let mut zip = zip::ZipArchive::new(file).expect("npz is a zip");
    let mut out = Vec::new();
    for i in 0..zip.len() {
        let mut entry = zip.by_index(i).expect("entry");
        let name = entry.name().trim_end_matches(".npy").to_string();
        let mut bytes = Vec::new();
        entry.read_to_end(&mut bytes).expect("read");
        assert_eq!(&bytes[..6], b"\x93NUMPY", "{name} is an npy file");
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        let header = std::str::from_utf8(&bytes[10..10 + header_len]).expect("ascii header");
        if !header.contains("'<f8'") {
            continue;
        }
        let shape_text = header
            .split("'shape': (")
            .nth(1)
            .and_then(|s| s.split(')').next())
            .expect("shape");
        let shape: Vec<usize> = shape_text
            .split(',')
            .filter(|s| !s.trim().is_empty())
            .map(|s| s.trim().parse().expect("dim"))
            .collect();
        let data: Vec<f64> = bytes[10 + header_len..]
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().expect("8 bytes")))
            .collect();
        assert_eq!(data.len(), shape.iter().product::<usize>(), "{name}");
        out.push((name, shape, data));
    }
    out
}
