//! `geoswim animate`: the swimmer executing a gait, as a GIF (and optionally SVG frames).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result, bail};
use clap::Args;
use geoswim_core::{Gait, SimulationSettings, System, frame_times, swim_frames, swim_poses};
use serde_json::{Value, json};

use crate::animation::{frames_csv, lane_offsets, write_gif, write_svg_frames};
use crate::atomic::write_atomic;
use crate::commands::create_out_dir;
use crate::gait_args::GaitArgs;
use crate::plot::{SwimScene, SwimmerTrack};
use crate::system_args::{SystemArgs, parse_list};

/// Animate a swimmer executing a gait: backbone coloured by curvature, trace of its base frame.
///
/// The world pose g(t) of the base frame solves g' = g xi, xi = -A(alpha) alpha_dot, from
/// g(0) = identity; the backbone is drawn where the kinematics put it, moved by g(t).
/// FILE.gif gets the animation, FILE.csv the geometry of every frame.
#[derive(Debug, Args)]
pub struct AnimateCommand {
    #[command(flatten)]
    system: SystemArgs,
    #[command(flatten)]
    gait: GaitArgs,
    /// A second gait (a gait file, version = 1, [gait] table) racing the first in a lane below.
    #[arg(long, value_name = "GAIT.toml")]
    race: Option<String>,
    /// Number of gait periods shown.
    #[arg(long, default_value_t = 3.0)]
    periods: f64,
    /// Number of frames (both ends included).
    #[arg(long, default_value_t = 60)]
    frames: usize,
    /// Display time of each frame, milliseconds (GIF stores hundredths of a second).
    #[arg(long, default_value_t = 80)]
    delay_ms: u32,
    /// Image size WIDTH,HEIGHT in pixels.
    #[arg(long, value_name = "W,H", default_value = "840,660")]
    size: String,
    /// Output animation.
    #[arg(long, value_name = "FILE.gif")]
    out: PathBuf,
    /// Also write every frame as DIR/frame_0000.svg, ...
    #[arg(long, value_name = "DIR")]
    svg_frames: Option<PathBuf>,
    /// Print a summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// With --system empirical.npz (a data-defined system, written by `geoswim empirical`):
    /// the system (NAME|FILE.toml) whose body is drawn; the data give how it moves. Required
    /// with an archive.
    #[arg(long, value_name = "NAME|FILE.toml")]
    metric: Option<String>,
}

/// A short name of a gait for legends.
pub fn gait_label(gait: &Gait) -> String {
    match gait {
        Gait::Circle { radius, .. } => format!("circle r = {radius}"),
        Gait::Ellipse { axes, .. } => format!("ellipse {} × {}", axes[0], axes[1]),
        Gait::Polygon { .. } => "polygon".into(),
        Gait::EllipseSweep { .. } => "ellipse sweep".into(),
        Gait::Fourier { cos, .. } => {
            format!("Fourier gait, order {}", cos.first().map_or(0, Vec::len))
        }
    }
}

/// Poses per period of the trace drawn behind a swimmer.
const TRACE_PER_PERIOD: f64 = 64.0;

/// The swimmers' frames: each gait of `gaits` (label, gait) over `periods` periods in
/// `frames` evenly spaced frames, in lanes that do not overlap, with traces of the base
/// frame's origin at 64 poses per period.
pub fn animation_tracks(
    system: &System,
    gaits: &[(String, Gait)],
    periods: f64,
    frames: usize,
) -> Result<Vec<SwimmerTrack>> {
    if !(periods.is_finite() && periods > 0.0) {
        bail!("--periods must be positive, got {periods}");
    }
    if frames < 2 {
        bail!("--frames must be at least 2, got {frames}");
    }
    let times = frame_times(periods, frames);
    let settings = SimulationSettings::default();
    let all: Vec<Vec<geoswim_core::SwimFrame>> = gaits
        .iter()
        .map(|(label, gait)| {
            swim_frames(system, gait, &times, &settings)
                .with_context(|| format!("swimming the gait '{label}' on '{}'", system.name()))
        })
        .collect::<Result<_>>()?;
    let offsets = lane_offsets(&all);
    let fine = frame_times(periods, (periods * TRACE_PER_PERIOD).ceil() as usize + 1);
    let mut tracks = Vec::with_capacity(gaits.len());
    let whole: Vec<f64> = (1..=(periods + 1e-9).floor() as usize)
        .map(|p| p as f64)
        .collect();
    for (((label, gait), frames), offset) in gaits.iter().zip(all).zip(offsets) {
        let poses = swim_poses(system, gait, &fine, &settings)?;
        let ghosts = swim_frames(system, gait, &whole, &settings)?;
        tracks.push(SwimmerTrack {
            label: label.clone(),
            frames,
            trace: fine
                .iter()
                .zip(poses)
                .map(|(&t, p)| (t, [p[0], p[1]]))
                .collect(),
            offset,
            ghosts,
        });
    }
    Ok(tracks)
}

/// Writes the animation of `tracks` to `out` (GIF), its frames' data to `out` with the
/// extension `.csv`, and optionally SVG frames; returns a JSON summary.
pub fn write_animation(
    tracks: &[SwimmerTrack],
    title: &str,
    size: (u32, u32),
    delay_ms: u32,
    out: &Path,
    svg_frames: Option<&Path>,
) -> Result<Value> {
    if out.extension().and_then(|e| e.to_str()) != Some("gif") {
        bail!(
            "the animation is written as GIF: give --out a .gif name\nFile path: {}",
            out.display()
        );
    }
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        create_out_dir(dir)?;
    }
    let scene = SwimScene {
        swimmers: tracks,
        title,
        size,
    };
    let n = tracks.iter().map(|t| t.frames.len()).min().unwrap_or(0);
    let bar = crate::progress::bar(n as u64, "drawing frames");
    let tick = || bar.inc(1);
    let delay_cs = u16::try_from(delay_ms.div_ceil(10).max(2)).unwrap_or(u16::MAX);
    write_gif(&scene, delay_cs, out, &tick)?;
    bar.finish_and_clear();
    let csv_path = out.with_extension("csv");
    write_atomic(&csv_path, &frames_csv(tracks)?)?;
    let svg = match svg_frames {
        Some(dir) => Some(write_svg_frames(&scene, dir)?.len()),
        None => None,
    };
    let last = |t: &SwimmerTrack| t.frames.last().map(|f| f.pose).unwrap_or([0.0; 3]);
    Ok(json!({
        "animation": out,
        "frames_csv": csv_path,
        "frames": n,
        "frame_delay_ms": 10 * u32::from(delay_cs),
        "size": [size.0, size.1],
        "svg_frames": svg_frames.map(|d| json!({"dir": d, "count": svg})),
        "swimmers": tracks.iter().map(|t| json!({
            "label": t.label,
            "periods": t.frames.last().map_or(0.0, |f| f.t),
            "final_pose": last(t),
            "lane_offset": t.offset,
        })).collect::<Vec<_>>(),
        "convention": "xi = -A alpha_dot; pose of the base frame from g(0) = identity",
    }))
}

impl AnimateCommand {
    /// Runs the command.
    pub fn run(&self) -> Result<()> {
        let gait = self.gait.gait()?;
        let mut gaits = vec![(gait_label(&gait), gait)];
        if let Some(file) = &self.race {
            let other = GaitArgs::named(file).context("in --race")?;
            gaits.push((gait_label(&other), other));
        }
        let size = parse_list(&self.size, "--size")?;
        if size.len() != 2 || size.iter().any(|v| !(64.0..=4096.0).contains(v)) {
            bail!(
                "--size expects WIDTH,HEIGHT between 64 and 4096 pixels, got {}",
                self.size
            );
        }
        let (tracks, name) = if crate::empirical_system::is_empirical(&self.system.system) {
            let Some(body) = self.metric.as_deref() else {
                bail!(
                    "{}: animating a data-defined system needs --metric NAME|FILE.toml, the \
                     body to draw (the data say how it moves, not what it looks like)",
                    self.system.system
                );
            };
            let field = crate::empirical_system::load_field(&self.system, Some(body))?;
            let body = crate::system_args::SystemArgs::named(body).system()?;
            let tracks = crate::empirical_fields::animation_tracks(
                &field,
                &body,
                &gaits,
                self.periods,
                self.frames,
            )?;
            (tracks, geoswim_core::ShapeField::field_name(&field))
        } else {
            if self.metric.is_some() {
                bail!("--metric applies to a data-defined system (--system empirical.npz) only");
            }
            let system = self.system.system()?;
            let tracks = animation_tracks(&system, &gaits, self.periods, self.frames)?;
            (tracks, system.name())
        };
        let title = format!("{name} swimming ({} periods)", self.periods);
        let summary = write_animation(
            &tracks,
            &title,
            (size[0] as u32, size[1] as u32),
            self.delay_ms,
            &self.out,
            self.svg_frames.as_deref(),
        )?;
        if self.json {
            crate::print_json(&summary)?;
        } else {
            eprintln!("wrote {} ({} frames)", self.out.display(), self.frames);
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use crate::plot::{SwimScene, swim_frame_rgb};

    /// `--periods 3 --frames 60`: no frame time falls on a whole period, yet the bodies at
    /// t = 1, 2, 3 are there, at the poses the frames' own integration reaches.
    #[test]
    fn whole_period_bodies_are_drawn_between_frames() {
        let system = System::preset("piecewise").unwrap();
        let gait = Gait::circle([0.0, 0.0], 2.0);
        let tracks =
            animation_tracks(&system, &[("circle".into(), gait.clone())], 3.0, 60).unwrap();
        let t = &tracks[0];
        assert!(
            t.frames
                .iter()
                .skip(1)
                .all(|f| (f.t - f.t.round()).abs() > 1e-6 || f.t == 3.0)
        );
        let ts: Vec<f64> = t.ghosts.iter().map(|g| g.t).collect();
        assert_eq!(ts, vec![1.0, 2.0, 3.0]);
        let fine = swim_poses(
            &system,
            &gait,
            &[0.5, 1.0, 2.0],
            &SimulationSettings::default(),
        )
        .unwrap();
        for (g, p) in t.ghosts.iter().zip(&fine[1..]) {
            assert!((g.pose[0] - p[0]).abs() < 1e-6 && (g.pose[1] - p[1]).abs() < 1e-6);
        }
        // frame 30 (t ≈ 1.53) shows the t = 1 body; without ghosts it does not
        let scene = SwimScene {
            swimmers: &tracks,
            title: "swim",
            size: (400, 300),
        };
        let with = swim_frame_rgb(&scene, 30).unwrap();
        let mut bare = tracks.clone();
        bare[0].ghosts.clear();
        let scene = SwimScene {
            swimmers: &bare,
            title: "swim",
            size: (400, 300),
        };
        assert_ne!(
            with,
            swim_frame_rgb(&scene, 30).unwrap(),
            "the ghost is drawn"
        );
        assert_eq!(
            swim_frame_rgb(&scene, 0).unwrap(),
            {
                let scene = SwimScene {
                    swimmers: &tracks,
                    title: "swim",
                    size: (400, 300),
                };
                swim_frame_rgb(&scene, 0).unwrap()
            },
            "no ghost before the first period ends"
        );
    }
}
