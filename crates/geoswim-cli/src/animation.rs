//! Animations of swimmers: frames drawn by [`crate::plot::swim_frame_rgb`], encoded as a
//! looping GIF; optionally every frame as SVG; and the frames' data as CSV (the geometry
//! comes from [`geoswim_core::swim_frames`], never from the drawing).

use std::path::Path;

use anyhow::{Context, Result, anyhow, bail};
use rayon::prelude::*;

use crate::atomic::write_atomic;
use crate::plot::{SwimScene, SwimmerTrack, swim_frame_rgb, swim_frame_svg};

/// NeuQuant sampling factor of the GIF palettes (1 best, 30 fastest; 10 is the usual choice).
const GIF_QUANTIZER_SPEED: i32 = 10;

/// Draws every frame of `scene` and writes them as a looping GIF at `path` (atomically),
/// `delay_cs` hundredths of a second per frame. Frames are drawn and quantised in parallel;
/// each frame has its own 256-colour palette. `tick` is called once per frame drawn.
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
    let frames: Vec<gif::Frame<'static>> = (0..n)
        .into_par_iter()
        .map(|k| {
            let rgb = swim_frame_rgb(scene, k)?;
            let mut frame = gif::Frame::from_rgb_speed(w16, h16, &rgb, GIF_QUANTIZER_SPEED);
            frame.delay = delay_cs;
            tick();
            Ok(frame)
        })
        .collect::<Result<_>>()
        .map_err(fail)?;
    let mut bytes = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut bytes, w16, h16, &[])
            .map_err(|e| fail(anyhow!("GIF encoder: {e}")))?;
        encoder
            .set_repeat(gif::Repeat::Infinite)
            .map_err(|e| fail(anyhow!("GIF encoder: {e}")))?;
        for frame in &frames {
            encoder
                .write_frame(frame)
                .map_err(|e| fail(anyhow!("GIF encoder: {e}")))?;
        }
        encoder
            .into_inner()
            .map_err(|e| fail(anyhow!("GIF encoder: {e}")))?;
    }
    write_atomic(path, &bytes)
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
    use geoswim_core::{Gait, SimulationSettings, System, frame_times, swim_frames};

    #[test]
    fn lanes_do_not_overlap() {
        let s = System::preset("piecewise").unwrap();
        let times = frame_times(1.0, 5);
        let a = swim_frames(
            &s,
            &Gait::circle([0.0, 0.0], 2.0),
            &times,
            &SimulationSettings::default(),
        )
        .unwrap();
        let b = swim_frames(
            &s,
            &Gait::circle([0.5, 0.0], 1.0),
            &times,
            &SimulationSettings::default(),
        )
        .unwrap();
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
