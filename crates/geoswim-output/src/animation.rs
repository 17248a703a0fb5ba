//! Animations of swimmers: frames drawn by [`crate::plot::swim_frame_rgb`], encoded as a
//! looping GIF; optionally every frame as SVG; and the frames' data as CSV (the geometry
//! comes from [`geoswim_core::swim_frames`], never from the drawing).

use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use rayon::prelude::*;

use crate::atomic::write_atomic;
use crate::plot::{SwimScene, SwimmerTrack, swim_frame_rgb, swim_frame_svg};

/// NeuQuant sampling factor of the GIF palette (1 best, 30 fastest; 10 is the usual choice).
const GIF_QUANTIZER_SPEED: i32 = 10;
/// Colours of the shared palette; index 255 is the transparent "unchanged" pixel.
const GIF_COLOURS: usize = 255;
const TRANSPARENT: u8 = 255;
/// The palette is learnt from about this many frames spread over the animation.
const PALETTE_FRAMES: usize = 12;

/// Draws every frame of `scene` and writes them as a looping GIF at `path` (atomically),
/// `delay_cs` hundredths of a second per frame. `tick` is called once per frame drawn.
///
/// The file stays small: all frames share one 255-colour palette (NeuQuant, learnt from
/// frames spread over the animation, so that colours do not flicker from frame to frame);
/// each frame after the first stores only the bounding box of the pixels that changed, with
/// the unchanged pixels in it transparent (disposal "keep"). Decoding therefore gives every
/// frame exactly as quantised (see [`quantise_frames`]). Frames are drawn, mapped and
/// LZW-compressed in parallel.
pub fn write_gif(
    scene: &SwimScene,
    delay_cs: u16,
    path: &Path,
    tick: &(dyn Fn() + Sync),
) -> Result<()> {
    let fail = |e: anyhow::Error| {
        anyhow!(
            "cannot write the animation: {e:#}\nFile path: {}",
            path.display()
        )
    };
    let n = scene
        .swimmers
        .iter()
        .map(|s| s.frames.len())
        .min()
        .unwrap_or(0);
    if n == 0 {
        return Err(fail(anyhow!("there are no frames to animate")));
    }
    let (w, h) = scene.size;
    let (w16, h16) = (
        u16::try_from(w).map_err(|_| fail(anyhow!("width {w} is too large for a GIF")))?,
        u16::try_from(h).map_err(|_| fail(anyhow!("height {h} is too large for a GIF")))?,
    );
    let rgb: Vec<Vec<u8>> = (0..n)
        .into_par_iter()
        .map(|k| {
            let frame = swim_frame_rgb(scene, k)?;
            tick();
            Ok(frame)
        })
        .collect::<Result<_>>()
        .map_err(fail)?;
    let (palette, indexed) = quantise_frames(&rgb);
    let bytes = encode_gif(&palette, &indexed, (w16, h16), delay_cs).map_err(fail)?;
    write_atomic(path, &bytes)
}

/// One palette for all `frames` (RGB bytes, equal sizes) and the frames as indices into it:
/// `(palette as RGB bytes, 255 colours; indexed frames)`. Index 255 is never used (it is the
/// transparent index of `encode_gif`).
pub fn quantise_frames(frames: &[Vec<u8>]) -> (Vec<u8>, Vec<Vec<u8>>) {
    let stride = frames.len().div_ceil(PALETTE_FRAMES).max(1);
    let mut sample: Vec<u8> = Vec::new();
    for (k, f) in frames.iter().enumerate() {
        if k % stride == 0 || k + 1 == frames.len() {
            sample.extend(f.chunks_exact(3).flat_map(|p| [p[0], p[1], p[2], 255]));
        }
    }
    let quant = color_quant::NeuQuant::new(GIF_QUANTIZER_SPEED, GIF_COLOURS, &sample);
    let palette = quant.color_map_rgb();
    let indexed = frames
        .par_iter()
        .map(|f| {
            // Frames have few distinct colours: look each up once.
            let mut cache: std::collections::HashMap<[u8; 3], u8> =
                std::collections::HashMap::new();
            f.chunks_exact(3)
                .map(|p| {
                    let key = [p[0], p[1], p[2]];
                    *cache.entry(key).or_insert_with(|| {
                        let i = quant.index_of(&[p[0], p[1], p[2], 255]);
                        u8::try_from(i.min(GIF_COLOURS - 1)).unwrap_or(0)
                    })
                })
                .collect()
        })
        .collect();
    (palette, indexed)
}

/// The smallest rectangle `(left, top, width, height)` holding every pixel in which `now`
/// differs from `before` (frames of `width` pixels per row), or `None` if they are equal.
fn changed_box(before: &[u8], now: &[u8], width: usize) -> Option<(usize, usize, usize, usize)> {
    let (mut x0, mut y0, mut x1, mut y1) = (usize::MAX, usize::MAX, 0, 0);
    for (i, (a, b)) in before.iter().zip(now).enumerate() {
        if a != b {
            let (x, y) = (i % width, i / width);
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    (x0 != usize::MAX).then(|| (x0, y0, x1 - x0 + 1, y1 - y0 + 1))
}

/// Encodes indexed frames sharing the global `palette` as a looping GIF: the first frame
/// whole, each later one as the box of changed pixels over the previous frame, unchanged
/// pixels in it transparent (an unchanged frame is a single transparent pixel).
fn encode_gif(
    palette: &[u8],
    indexed: &[Vec<u8>],
    (w, h): (u16, u16),
    delay_cs: u16,
) -> Result<Vec<u8>> {
    let width = usize::from(w);
    let mut global = palette.to_vec();
    global.resize(3 * 256, 255);
    let mut frames: Vec<gif::Frame<'static>> = (0..indexed.len())
        .into_par_iter()
        .map(|k| {
            let now = &indexed[k];
            let mut frame = if k == 0 {
                gif::Frame::from_indexed_pixels(w, h, now.clone(), None)
            } else {
                let before = &indexed[k - 1];
                let (left, top, bw, bh) = changed_box(before, now, width).unwrap_or((0, 0, 1, 1));
                let mut pixels = Vec::with_capacity(bw * bh);
                for y in top..top + bh {
                    for x in left..left + bw {
                        let i = y * width + x;
                        pixels.push(if before[i] == now[i] {
                            TRANSPARENT
                        } else {
                            now[i]
                        });
                    }
                }
                let mut f = gif::Frame::from_indexed_pixels(
                    u16::try_from(bw).unwrap_or(w),
                    u16::try_from(bh).unwrap_or(h),
                    pixels,
                    Some(TRANSPARENT),
                );
                f.left = u16::try_from(left).unwrap_or(0);
                f.top = u16::try_from(top).unwrap_or(0);
                f
            };
            frame.delay = delay_cs;
            frame.dispose = gif::DisposalMethod::Keep;
            frame.make_lzw_pre_encoded();
            frame
        })
        .collect();
    let mut bytes = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut bytes, w, h, &global)
            .map_err(|e| anyhow!("GIF encoder: {e}"))?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| anyhow!("GIF encoder: {e}"))?;
        for frame in &mut frames {
            encoder
                .write_lzw_pre_encoded_frame(frame)
                .map_err(|e| anyhow!("GIF encoder: {e}"))?;
        }
        encoder
            .into_inner()
            .map_err(|e| anyhow!("GIF encoder: {e}"))?;
    }
    Ok(bytes)
}

/// Writes every frame of `scene` as `DIR/frame_0000.svg`, … (creating DIR); returns the names.
pub fn write_svg_frames(scene: &SwimScene, dir: &Path) -> Result<Vec<String>> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the SVG frame directory {}", dir.display()))?;
    let n = scene
        .swimmers
        .iter()
        .map(|s| s.frames.len())
        .min()
        .unwrap_or(0);
    (0..n)
        .into_par_iter()
        .map(|k| {
            let name = format!("frame_{k:04}.svg");
            swim_frame_svg(scene, k, &dir.join(&name))?;
            Ok(name)
        })
        .collect()
}

/// The frames' geometry as CSV, one row per backbone point: swimmer, frame, t (periods), the
/// pose (x, y, θ) of the base frame, u, the point's world x, y (offsets of racing lanes
/// included) and its curvature.
pub fn frames_csv(swimmers: &[SwimmerTrack]) -> Result<Vec<u8>> {
    let mut csv = csv::Writer::from_writer(Vec::new());
    csv.write_record([
        "swimmer",
        "frame",
        "t",
        "pose_x",
        "pose_y",
        "pose_theta",
        "u",
        "x",
        "y",
        "curvature",
    ])?;
    for s in swimmers {
        for (k, f) in s.frames.iter().enumerate() {
            let b = &f.backbone;
            if b.points.len() != b.u.len() || b.curvature.len() != b.u.len() {
                bail!(
                    "frame {k} of '{}' has inconsistent backbone arrays",
                    s.label
                );
            }
            for ((u, p), kappa) in b.u.iter().zip(&b.points).zip(&b.curvature) {
                csv.write_record([
                    s.label.clone(),
                    k.to_string(),
                    format!("{:.9}", f.t),
                    format!("{:.12e}", f.pose[0] + s.offset[0]),
                    format!("{:.12e}", f.pose[1] + s.offset[1]),
                    format!("{:.12e}", f.pose[2]),
                    format!("{u:.9}"),
                    format!("{:.12e}", p[0] + s.offset[0]),
                    format!("{:.12e}", p[1] + s.offset[1]),
                    format!("{kappa:.9e}"),
                ])?;
            }
        }
    }
    csv.into_inner().context("cannot finish the frames table")
}

/// The lane offsets that keep racing swimmers apart: swimmer n + 1 runs below swimmer n,
/// its highest point half a body length under the other's lowest (over all frames).
pub fn lane_offsets(tracks: &[Vec<geoswim_core::SwimFrame>]) -> Vec<[f64; 2]> {
    let span = |frames: &[geoswim_core::SwimFrame]| {
        frames
            .iter()
            .flat_map(|f| f.backbone.points.iter().map(|p| p[1]))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
                (lo.min(y), hi.max(y))
            })
    };
    let mut offsets = Vec::with_capacity(tracks.len());
    let mut floor = None::<f64>;
    for frames in tracks {
        let (lo, hi) = span(frames);
        let dy = match floor {
            None => 0.0,
            Some(f) if lo.is_finite() && hi.is_finite() => f - 0.5 - hi,
            Some(_) => 0.0,
        };
        floor = Some(lo + dy);
        offsets.push([0.0, dy]);
    }
    offsets
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::plot::{circle_frames, circle_track};
    use geoswim_core::frame_times;

    /// Composites the decoded GIF frames (disposal "keep", transparent pixels leave the
    /// canvas unchanged) into full RGB frames.
    fn decode_composited(bytes: &[u8]) -> (u32, u32, Vec<Vec<u8>>) {
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::Indexed);
        let mut decoder = options.read_info(bytes).unwrap();
        let (w, h) = (decoder.width() as usize, decoder.height() as usize);
        let global = decoder.global_palette().unwrap().to_vec();
        let mut canvas = vec![0u8; 3 * w * h];
        let mut out = Vec::new();
        while let Some(frame) = decoder.read_next_frame().unwrap() {
            assert_eq!(frame.dispose, gif::DisposalMethod::Keep);
            assert!(frame.palette.is_none(), "frames use the global palette");
            let (fw, fl, ft) = (
                frame.width as usize,
                frame.left as usize,
                frame.top as usize,
            );
            for (i, &idx) in frame.buffer.iter().enumerate() {
                if Some(idx) == frame.transparent {
                    continue;
                }
                let (x, y) = (fl + i % fw, ft + i / fw);
                let c = &global[3 * idx as usize..3 * idx as usize + 3];
                canvas[3 * (y * w + x)..3 * (y * w + x) + 3].copy_from_slice(c);
            }
            out.push(canvas.clone());
        }
        (w as u32, h as u32, out)
    }

    /// The differenced GIF decodes to exactly the quantised frames, and those are close to
    /// the drawn ones.
    #[test]
    fn gif_frames_decode_to_the_quantised_frames() {
        let tracks = circle_track(circle_frames([0.0, 0.0], 2.0, &frame_times(1.0, 6)));
        let scene = SwimScene {
            swimmers: &tracks,
            title: "swim",
            size: (320, 240),
        };
        let dir = std::env::temp_dir().join(format!("geoswim-gif-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("a.gif");
        write_gif(&scene, 8, &path, &|| {}).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let (w, h, decoded) = decode_composited(&bytes);
        assert_eq!((w, h), (320, 240));
        assert_eq!(decoded.len(), 6);
        let rgb: Vec<Vec<u8>> = (0..6).map(|k| swim_frame_rgb(&scene, k).unwrap()).collect();
        let (palette, indexed) = quantise_frames(&rgb);
        assert!(indexed.iter().flatten().all(|&i| i != TRANSPARENT));
        for (k, (got, idx)) in decoded.iter().zip(&indexed).enumerate() {
            let want: Vec<u8> = idx
                .iter()
                .flat_map(|&i| palette[3 * i as usize..3 * i as usize + 3].to_vec())
                .collect();
            assert!(got == &want, "frame {k} differs from its quantised version");
            // quantisation error: small on average
            let err: f64 = got
                .iter()
                .zip(&rgb[k])
                .map(|(a, b)| (f64::from(*a) - f64::from(*b)).abs())
                .sum::<f64>()
                / got.len() as f64;
            assert!(err < 3.0, "frame {k}: mean error {err}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn changed_boxes() {
        let a = vec![0u8; 12];
        let mut b = a.clone();
        assert_eq!(changed_box(&a, &b, 4), None);
        b[5] = 1; // (1, 1)
        b[10] = 2; // (2, 2)
        assert_eq!(changed_box(&a, &b, 4), Some((1, 1, 2, 2)));
    }

    #[test]
    fn lanes_do_not_overlap() {
        let times = frame_times(1.0, 5);
        let a = circle_frames([0.0, 0.0], 2.0, &times);
        let b = circle_frames([0.5, 0.0], 1.0, &times);
        let off = lane_offsets(&[a.clone(), b.clone()]);
        assert_eq!(off[0], [0.0, 0.0]);
        let low_a = a
            .iter()
            .flat_map(|f| f.backbone.points.iter().map(|p| p[1]))
            .fold(f64::INFINITY, f64::min);
        let high_b = b
            .iter()
            .flat_map(|f| f.backbone.points.iter().map(|p| p[1] + off[1][1]))
            .fold(f64::NEG_INFINITY, f64::max);
        assert!((low_a - high_b - 0.5).abs() < 1e-12, "{low_a} {high_b}");
    }
}
