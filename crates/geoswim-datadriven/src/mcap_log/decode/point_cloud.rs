//! Decoder of `sensor_msgs/msg/PointCloud2` (x, y, z as FLOAT32 or FLOAT64, either byte
//! order): every finite point is a marker `p0…`, unlabelled.

use super::accumulate::{FrameAcc, MarkerAcc};
use super::stamp_of;
use crate::cdr::{self, CompiledType, Value};

/// Decode one PointCloud2 message into `acc` (one frame).
pub(crate) fn decode(
    ty: &CompiledType,
    data: &[u8],
    acc: &mut MarkerAcc,
) -> std::result::Result<(), String> {
    let v = cdr::decode_value(ty, data).map_err(|e| e.to_string())?;
    let int = |p: &str| v.get(p).and_then(Value::as_i64).unwrap_or(0);
    let height = int("height").max(0) as usize;
    let width = int("width").max(0) as usize;
    let point_step = int("point_step").max(0) as usize;
    let row_step = int("row_step").max(0) as usize;
    let big = int("is_bigendian") != 0;
    let bytes: &[u8] = match v.get("data") {
        Some(Value::Bytes(b)) => b,
        _ => &[],
    };
    let mut offs = [None; 3];
    for f in v
        .get("fields")
        .and_then(Value::as_array)
        .unwrap_or_default()
    {
        let name = f.get("name").and_then(Value::as_str).unwrap_or("");
        let k = match name {
            "x" => 0,
            "y" => 1,
            "z" => 2,
            _ => continue,
        };
        let off = f.get("offset").and_then(Value::as_i64).unwrap_or(0).max(0) as usize;
        let size = match f.get("datatype").and_then(Value::as_i64) {
            Some(7) => 4,
            Some(8) => 8,
            d => {
                return Err(format!(
                    "PointCloud2 field '{name}' has datatype {d:?}; geoswim reads FLOAT32 (7) or FLOAT64 (8)"
                ));
            }
        };
        offs[k] = Some((off, size));
    }
    let [Some(fx), Some(fy), Some(fz)] = offs else {
        return Err("PointCloud2 message lacks one of the fields x, y, z".into());
    };
    let read = |at: usize, (off, size): (usize, usize)| -> Option<f64> {
        let s = bytes.get(at.checked_add(off)?..at.checked_add(off)?.checked_add(size)?)?;
        Some(if size == 4 {
            let a = [s[0], s[1], s[2], s[3]];
            (if big {
                f32::from_be_bytes(a)
            } else {
                f32::from_le_bytes(a)
            }) as f64
        } else {
            let a = [s[0], s[1], s[2], s[3], s[4], s[5], s[6], s[7]];
            if big {
                f64::from_be_bytes(a)
            } else {
                f64::from_le_bytes(a)
            }
        })
    };
    let need = [fx, fy, fz].iter().map(|(o, s)| o + s).max().unwrap_or(0);
    if height > 0 && width > 0 {
        let fits = point_step >= need
            && width
                .checked_mul(point_step)
                .is_some_and(|w| w <= row_step || height == 1)
            && (height - 1)
                .checked_mul(row_step)
                .and_then(|r| r.checked_add(width.checked_mul(point_step)?))
                .is_some_and(|end| end <= bytes.len());
        if !fits {
            return Err(format!(
                "PointCloud2 layout does not fit: height {height}, width {width}, point_step {point_step}, row_step {row_step}, data {} bytes, fields x/y/z need {need} bytes per point",
                bytes.len()
            ));
        }
    }
    let mut points = Vec::new();
    let mut k = 0usize;
    for row in 0..height {
        for col in 0..width {
            let at = row
                .checked_mul(row_step)
                .and_then(|r| col.checked_mul(point_step).and_then(|c| r.checked_add(c)))
                .ok_or("PointCloud2 point offset overflows")?;
            let (Some(x), Some(y), Some(z)) = (read(at, fx), read(at, fy), read(at, fz)) else {
                return Err(format!(
                    "PointCloud2 point (row {row}, column {col}) at data byte {at} lies past the end of data ({} bytes)",
                    bytes.len()
                ));
            };
            if [x, y, z].iter().all(|c| c.is_finite()) {
                let label = format!("p{k}");
                let c = acc.column(label.as_bytes());
                points.push((c, [x, y, z]));
                k += 1;
            }
        }
    }
    acc.all_use_both = false;
    acc.frames.push(FrameAcc {
        stamp: stamp_of(&v, "header.stamp"),
        frame_number: acc.frames.len() as u64,
        points,
    });
    Ok(())
}
