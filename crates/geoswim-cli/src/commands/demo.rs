//! `geoswim demo`: the README's main job on built-in data.

use std::fmt::Write as _;
use std::path::PathBuf;

use anyhow::{Context, Result};
use clap::Args;
use geoswim_core::{PRESETS, System};

use crate::atomic::write_atomic;
use crate::commands::connection::write_field;

/// The three presets' connection fields, CCFs and plots, with an index page.
#[derive(Debug, Args)]
pub struct DemoCommand {
    /// Output directory.
    #[arg(long, value_name = "DIR", default_value = "geoswim-demo")]
    out: PathBuf,
    /// Grid points per shape axis.
    #[arg(long, value_name = "N", default_value_t = 31)]
    grid: usize,
}

impl DemoCommand {
    /// Runs the demo.
    pub fn run(&self) -> Result<()> {
        std::fs::create_dir_all(&self.out)
            .with_context(|| format!("cannot create output directory {}", self.out.display()))?;
        let mut html = String::from(
            "<!doctype html><html><head><meta charset=\"utf-8\"><title>geoswim demo</title>\
             <style>body{font-family:sans-serif;max-width:1200px;margin:auto}\
             img{width:32%;margin:0.5%}</style></head><body><h1>geoswim demo</h1>\
             <p>Local connection fields (arrows: −A rows, so ξ = −A α̇ points along them) and \
             constraint curvature functions of the three preset swimmers. Data: \
             <code>connection.npz</code> and <code>connection.csv</code> in each folder.</p>",
        );
        for name in PRESETS {
            let system = System::preset(name)?;
            let dir = self.out.join(name);
            let summary = write_field(&system, self.grid, &system.default_range(), &dir)?;
            let _ = write!(
                html,
                "<h2>{name}</h2><p>base frame {}, drag ratio {}, grid {}×{} over {:?}</p>",
                system.spec().base_frame,
                system.spec().drag_ratio,
                self.grid,
                self.grid,
                system.default_range()[0]
            );
            for kind in ["connection", "ccf"] {
                for row in ["x", "y", "theta"] {
                    let _ = write!(
                        html,
                        "<img src=\"{name}/{kind}_{row}.png\" alt=\"{name} {kind} {row}\">"
                    );
                }
            }
            let _ = summary;
            eprintln!("  {name}: {}", dir.display());
        }
        html.push_str("</body></html>\n");
        let index = self.out.join("index.html");
        write_atomic(&index, html.as_bytes())?;
        eprintln!("open {}", index.display());
        Ok(())
    }
}
