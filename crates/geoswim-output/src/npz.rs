//! A minimal writer and reader for NumPy `.npz` archives.
//!
//! An `.npz` file is a zip archive of `.npy` files, one per named array. This writer stores
//! the entries uncompressed (like `numpy.savez`), each in NPY format version 1.0, C order,
//! with dtype `'<f8'` (little-endian float64) or `'|b1'` (bool). Load the result with
//! `numpy.load("file.npz")["name"]`. [`read_npz`] reads such an archive back (and one
//! written by `numpy.savez`).

use std::collections::HashMap;
use std::io::{Cursor, Read, Write};
use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use zip::write::SimpleFileOptions;
use zip::{CompressionMethod, ZipWriter};

/// Magic string that starts every `.npy` file, followed by the format version 1.0.
const NPY_MAGIC: &[u8; 8] = b"\x93NUMPY\x01\x00";

/// The NPY header (magic, version, length field and dict) is padded to a multiple of this.
const NPY_ALIGN: usize = 64;

/// Collects named arrays and writes them as one `.npz` archive.
///
/// Arrays are stored in the order they were added; names must be unique and non-empty.
#[derive(Debug, Default, Clone)]
pub struct NpzWriter {
    /// `(name, complete .npy file contents)` for each array, in insertion order.
    entries: Vec<(String, Vec<u8>)>,
}

impl NpzWriter {
    /// Creates an empty archive.
    pub fn new() -> Self {
        Self::default()
    }

    /// Adds a float64 array `name` with the given `shape`, `data` in C (row-major) order.
    ///
    /// `shape` may be empty for a scalar (then `data` has one element). Fails if
    /// `data.len()` differs from the product of `shape`, or if the name is empty, contains a
    /// path separator, or was already used.
    pub fn add(&mut self, name: &str, shape: &[usize], data: &[f64]) -> Result<()> {
        let mut npy = self.start_entry(name, shape, data.len(), "<f8")?;
        npy.reserve(8 * data.len());
        for value in data {
            npy.extend_from_slice(&value.to_le_bytes());
        }
        self.entries.push((name.to_string(), npy));
        Ok(())
    }

    /// Adds a bool array `name` (NumPy dtype `'|b1'`), with the same rules as [`Self::add`].
    pub fn add_bool(&mut self, name: &str, shape: &[usize], data: &[bool]) -> Result<()> {
        let mut npy = self.start_entry(name, shape, data.len(), "|b1")?;
        npy.extend(data.iter().map(|&b| u8::from(b)));
        self.entries.push((name.to_string(), npy));
        Ok(())
    }

    /// Writes the archive to `path` atomically (temporary file in the same directory, then
    /// rename). An archive without arrays is valid and loads as an empty `NpzFile`.
    pub fn write(&self, path: &Path) -> Result<()> {
        let bytes = self.to_bytes().map_err(|e| {
            anyhow!(
                "cannot build npz archive: {e:#}\nFile path: {}",
                path.display()
            )
        })?;
        crate::atomic::write_atomic(path, &bytes)
    }

    /// The complete `.npz` file contents.
    pub fn to_bytes(&self) -> Result<Vec<u8>> {
        let mut zip = ZipWriter::new(Cursor::new(Vec::new()));
        for (name, npy) in &self.entries {
            let options = SimpleFileOptions::default()
                .compression_method(CompressionMethod::Stored)
                .large_file(npy.len() >= u32::MAX as usize);
            zip.start_file(format!("{name}.npy"), options)
                .with_context(|| format!("cannot add array '{name}' to the zip archive"))?;
            zip.write_all(npy)
                .with_context(|| format!("cannot add array '{name}' to the zip archive"))?;
        }
        let cursor = zip.finish().context("cannot finish the zip archive")?;
        Ok(cursor.into_inner())
    }

    /// Checks `name` and the element count and returns the `.npy` header for the entry.
    fn start_entry(&self, name: &str, shape: &[usize], len: usize, descr: &str) -> Result<Vec<u8>> {
        if name.is_empty() {
            bail!("npz array name must not be empty");
        }
        if name.contains(['/', '\\']) {
            bail!("npz array name '{name}' must not contain a path separator");
        }
        if self.entries.iter().any(|(n, _)| n == name) {
            bail!("npz array name '{name}' is used twice");
        }
        let count = shape
            .iter()
            .try_fold(1usize, |acc, &n| acc.checked_mul(n))
            .ok_or_else(|| anyhow!("npz array '{name}': shape {shape:?} is too large"))?;
        if count != len {
            bail!(
                "npz array '{name}': shape {shape:?} needs {count} elements, but {len} were given"
            );
        }
        npy_header(descr, shape).with_context(|| format!("npz array '{name}'"))
    }
}

/// The NPY 1.0 header for a C-order array: magic, version, header length and the padded
/// dict literal, together a multiple of [`NPY_ALIGN`] bytes long and ending in `'\n'`.
fn npy_header(descr: &str, shape: &[usize]) -> Result<Vec<u8>> {
    let shape_text = match shape {
        [n] => format!("({n},)"),
        dims => {
            let parts: Vec<String> = dims.iter().map(usize::to_string).collect();
            format!("({})", parts.join(", "))
        }
    };
    let mut dict =
        format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_text}, }}");
    // 8 bytes magic + version, 2 bytes length, the dict, then at least the final '\n'.
    let unpadded = NPY_MAGIC.len() + 2 + dict.len() + 1;
    let padding = unpadded.next_multiple_of(NPY_ALIGN) - unpadded;
    dict.extend(std::iter::repeat_n(' ', padding));
    dict.push('\n');
    let dict_len = u16::try_from(dict.len())
        .map_err(|_| anyhow!("shape {shape:?} gives a header too long for NPY format 1.0"))?;
    let mut header = Vec::with_capacity(NPY_MAGIC.len() + 2 + dict.len());
    header.extend_from_slice(NPY_MAGIC);
    header.extend_from_slice(&dict_len.to_le_bytes());
    header.extend_from_slice(dict.as_bytes());
    Ok(header)
}

/// One array: shape and values (bools as 0/1).
pub type NpyArray = (Vec<usize>, Vec<f64>);

/// One `.npy` file: its shape and values; errors name the array `name`.
fn parse_npy(name: &str, bytes: &[u8]) -> Result<NpyArray> {
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        bail!("array '{name}' is not an NPY file (bad magic)");
    }
    let (len, start) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10),
        2 | 3 if bytes.len() >= 12 => (
            u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize,
            12,
        ),
        v => bail!("array '{name}': NPY version {v} is not supported"),
    };
    let end = start + len;
    let dict = bytes
        .get(start..end)
        .and_then(|d| std::str::from_utf8(d).ok())
        .ok_or_else(|| anyhow!("array '{name}': truncated NPY header"))?;
    let value_of = |key: &str| -> Result<&str> {
        let at = dict
            .find(&format!("'{key}'"))
            .ok_or_else(|| anyhow!("array '{name}': NPY header has no '{key}'"))?;
        Ok(dict[at + key.len() + 2..].trim_start_matches([':', ' ']))
    };
    let descr = value_of("descr")?;
    let bool_type = descr.starts_with("'|b1'");
    if !(descr.starts_with("'<f8'") || bool_type) {
        bail!("array '{name}': dtype {descr:.8} is not float64 ('<f8') or bool");
    }
    if value_of("fortran_order")?.starts_with("True") {
        bail!("array '{name}' is in Fortran order; geoswim writes C order");
    }
    let shape_text = value_of("shape")?;
    let close = shape_text
        .find(')')
        .ok_or_else(|| anyhow!("array '{name}': bad shape in the NPY header"))?;
    let shape: Vec<usize> = shape_text[1..close]
        .split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<usize>()
                .map_err(|_| anyhow!("array '{name}': bad shape entry '{t}'"))
        })
        .collect::<Result<_>>()?;
    let count: usize = shape.iter().product();
    let data = &bytes[end..];
    let values = if bool_type {
        if data.len() != count {
            bail!("array '{name}': {} bytes for {count} bools", data.len());
        }
        data.iter().map(|&b| f64::from(u8::from(b != 0))).collect()
    } else {
        if data.len() != 8 * count {
            bail!(
                "array '{name}': {} bytes for {count} float64 values",
                data.len()
            );
        }
        data.chunks_exact(8)
            .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .collect()
    };
    Ok((shape, values))
}

/// All arrays of an `.npz` archive (any NPY version 1.x–3.x, C order, dtype `<f8` or
/// `|b1`; bools as 0/1), by entry name without `.npy`. Errors name the file and the array.
pub fn read_npz(path: &Path) -> Result<HashMap<String, NpyArray>> {
    let file =
        std::fs::File::open(path).with_context(|| format!("cannot open {}", path.display()))?;
    let mut zip = zip::ZipArchive::new(file)
        .with_context(|| format!("{} is not an npz (zip) archive", path.display()))?;
    let mut out = HashMap::new();
    for i in 0..zip.len() {
        let mut entry = zip
            .by_index(i)
            .with_context(|| format!("{}: cannot read entry {i}", path.display()))?;
        let name = entry.name().trim_end_matches(".npy").to_string();
        let mut bytes = Vec::new();
        entry
            .read_to_end(&mut bytes)
            .with_context(|| format!("{}: cannot read array '{name}'", path.display()))?;
        let array = parse_npy(&name, &bytes).with_context(|| path.display().to_string())?;
        out.insert(name, array);
    }
    Ok(out)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)] // a failing unwrap is a failing test
mod tests {
    use super::*;

    /// One parsed `.npy` entry: dtype descr, fortran flag, shape and raw data bytes.
    struct Npy {
        descr: String,
        fortran_order: bool,
        shape: Vec<usize>,
        data: Vec<u8>,
    }

    /// Parses an NPY 1.0 file, checking the header layout rules on the way.
    fn parse_npy(bytes: &[u8]) -> Npy {
        assert_eq!(&bytes[..8], NPY_MAGIC, "magic and version 1.0");
        let header_len = u16::from_le_bytes([bytes[8], bytes[9]]) as usize;
        let total = 10 + header_len;
        assert_eq!(
            total % 64,
            0,
            "header length {total} is not a multiple of 64"
        );
        let dict = std::str::from_utf8(&bytes[10..total]).unwrap();
        assert!(dict.ends_with('\n'));
        let dict = dict.trim_end();
        assert!(dict.starts_with('{') && dict.ends_with('}'), "{dict}");

        let after = |key: &str| -> &str {
            let pos = dict
                .find(key)
                .unwrap_or_else(|| panic!("{key} missing in {dict}"));
            &dict[pos + key.len()..]
        };
        let descr = after("'descr': '");
        let descr = descr[..descr.find('\'').unwrap()].to_string();
        let fortran = after("'fortran_order': ");
        let fortran_order = if fortran.starts_with("False") {
            false
        } else {
            assert!(fortran.starts_with("True"));
            true
        };
        let shape = after("'shape': (");
        let shape = &shape[..shape.find(')').unwrap()];
        let shape = shape
            .split(',')
            .map(str::trim)
            .filter(|s| !s.is_empty())
            .map(|s| s.parse().unwrap())
            .collect();
        Npy {
            descr,
            fortran_order,
            shape,
            data: bytes[total..].to_vec(),
        }
    }

    /// Reads every entry of an npz archive: `(entry name, parsed npy)`.
    fn read_npz(bytes: Vec<u8>) -> Vec<(String, Npy)> {
        let mut archive = zip::ZipArchive::new(Cursor::new(bytes)).unwrap();
        (0..archive.len())
            .map(|i| {
                let mut file = archive.by_index(i).unwrap();
                assert_eq!(file.compression(), CompressionMethod::Stored);
                let mut contents = Vec::new();
                file.read_to_end(&mut contents).unwrap();
                (file.name().to_string(), parse_npy(&contents))
            })
            .collect()
    }

    fn f64s(bytes: &[u8]) -> Vec<f64> {
        assert_eq!(bytes.len() % 8, 0);
        bytes
            .chunks_exact(8)
            .map(|c| f64::from_le_bytes(c.try_into().unwrap()))
            .collect()
    }

    #[test]
    fn round_trip_bit_for_bit_through_a_file() {
        let matrix: Vec<f64> = (0..12).map(|k| (k as f64).sin() * 1e-3 + 0.1).collect();
        let special = [
            0.0,
            -0.0,
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::MIN_POSITIVE / 4.0, // subnormal
            f64::MAX,
            std::f64::consts::PI,
        ];
        let mut npz = NpzWriter::new();
        npz.add("matrix", &[3, 4], &matrix).unwrap();
        npz.add("special", &[8], &special).unwrap();
        npz.add("scalar", &[], &[2.5]).unwrap();
        npz.add("empty", &[0, 3], &[]).unwrap();
        npz.add("cube", &[2, 1, 2], &[1.0, 2.0, 3.0, 4.0]).unwrap();
        npz.add_bool("mask", &[2, 3], &[true, false, true, false, false, true])
            .unwrap();
        assert_eq!(
            npz.entries
                .iter()
                .map(|(n, _)| n.as_str())
                .collect::<Vec<_>>(),
            ["matrix", "special", "scalar", "empty", "cube", "mask"]
        );

        let dir = std::env::temp_dir().join(format!("geoswim-npz-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("round_trip.npz");
        npz.write(&path).unwrap();
        let entries = read_npz(std::fs::read(&path).unwrap());
        std::fs::remove_dir_all(&dir).unwrap();

        let names: Vec<&str> = entries.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(
            names,
            [
                "matrix.npy",
                "special.npy",
                "scalar.npy",
                "empty.npy",
                "cube.npy",
                "mask.npy"
            ]
        );
        let expected: [(&[usize], &[f64]); 5] = [
            (&[3, 4], &matrix),
            (&[8], &special),
            (&[], &[2.5]),
            (&[0, 3], &[]),
            (&[2, 1, 2], &[1.0, 2.0, 3.0, 4.0]),
        ];
        for ((_, npy), (shape, data)) in entries.iter().zip(expected) {
            assert_eq!(npy.descr, "<f8");
            assert!(!npy.fortran_order);
            assert_eq!(npy.shape, shape);
            let back = f64s(&npy.data);
            assert_eq!(back.len(), data.len());
            for (a, b) in back.iter().zip(data) {
                assert_eq!(a.to_bits(), b.to_bits());
            }
        }
        let mask = &entries[5].1;
        assert_eq!(mask.descr, "|b1");
        assert_eq!(mask.shape, [2, 3]);
        assert_eq!(mask.data, [1, 0, 1, 0, 0, 1]);
    }

    #[test]
    fn header_text_matches_numpy_conventions() {
        // Byte for byte what `numpy.save` (numpy 2.4) writes for `np.zeros(3)`.
        let mut expected = b"\x93NUMPY\x01\x00\x76\x00".to_vec();
        expected.extend_from_slice(b"{'descr': '<f8', 'fortran_order': False, 'shape': (3,), }");
        expected.extend_from_slice(&[b' '; 60]);
        expected.push(b'\n');
        assert_eq!(npy_header("<f8", &[3]).unwrap(), expected);

        let text = |shape: &[usize]| {
            let header = npy_header("<f8", shape).unwrap();
            String::from_utf8(header[10..].to_vec()).unwrap()
        };
        assert!(text(&[]).contains("'shape': ()"));
        assert!(text(&[10, 20, 30]).contains("'shape': (10, 20, 30)"));
        // Whatever the dict length, the total is a multiple of 64 and ends in '\n'.
        for ndim in 0..40 {
            let header = npy_header("<f8", &vec![7; ndim]).unwrap();
            assert_eq!(header.len() % 64, 0);
            assert_eq!(header.last(), Some(&b'\n'));
            let len = u16::from_le_bytes([header[8], header[9]]) as usize;
            assert_eq!(len + 10, header.len());
        }
    }

    #[test]
    fn rejects_bad_input() {
        let mut npz = NpzWriter::new();
        let err = npz.add("a", &[2, 3], &[1.0; 5]).unwrap_err();
        assert!(err.to_string().contains("needs 6 elements, but 5"), "{err}");
        assert!(npz.add("", &[1], &[1.0]).is_err());
        assert!(npz.add("dir/x", &[1], &[1.0]).is_err());
        assert!(npz.add("big", &[usize::MAX, 2], &[]).is_err());
        npz.add("a", &[1], &[1.0]).unwrap();
        assert!(npz.add("a", &[1], &[2.0]).is_err());
        assert!(npz.add_bool("a", &[1], &[true]).is_err());
        assert!(npz.add_bool("b", &[2], &[true]).is_err());
        assert_eq!(npz.entries.len(), 1);
    }

    #[test]
    fn empty_archive_is_a_valid_zip() {
        let entries = read_npz(NpzWriter::new().to_bytes().unwrap());
        assert!(entries.is_empty());
    }

    /// The public reader gives back what the writer stored (values to the bit, bools as 0/1)
    /// and names the file and the array when an entry is not NPY.
    #[test]
    fn public_reader_reads_what_the_writer_wrote_and_names_bad_entries() {
        let dir = std::env::temp_dir().join(format!("geoswim-npz-read-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.npz");
        let mut npz = NpzWriter::new();
        npz.add("m", &[2, 2], &[1.0, -0.0, f64::NAN, 2.5]).unwrap();
        npz.add_bool("b", &[3], &[true, false, true]).unwrap();
        npz.write(&path).unwrap();
        let arrays = super::read_npz(&path).unwrap();
        assert_eq!(arrays["m"].0, vec![2, 2]);
        let bits: Vec<u64> = arrays["m"].1.iter().map(|v| v.to_bits()).collect();
        let want: Vec<u64> = [1.0, -0.0, f64::NAN, 2.5]
            .iter()
            .map(|v: &f64| v.to_bits())
            .collect();
        assert_eq!(bits, want);
        assert_eq!(arrays["b"], (vec![3], vec![1.0, 0.0, 1.0]));

        let bad = dir.join("bad.npz");
        let mut zip = ZipWriter::new(std::fs::File::create(&bad).unwrap());
        zip.start_file("x.npy", SimpleFileOptions::default())
            .unwrap();
        zip.write_all(b"not an npy file").unwrap();
        zip.finish().unwrap();
        let err = format!("{:#}", super::read_npz(&bad).unwrap_err());
        assert!(err.contains("bad.npz") && err.contains("'x'"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
