//! `geoswim coords`: minimum-perturbation coordinates β(α) as fields.

use std::path::PathBuf;

use anyhow::Result;
use clap::Args;
use serde_json::json;

use crate::commands::{create_out_dir, write_json};
use crate::coords_args::CoordsArgs;
use crate::npz::NpzWriter;
use crate::plot;
use crate::system_args::SystemArgs;

/// Solve for the minimum-perturbation coordinates and write β and its effect.
///
/// beta(alpha) in SE(2) is the change of body frame g_opt = g beta(alpha) that
/// makes the connection as small as possible over the domain (least squares,
/// rotation first, then translation; beta = identity at alpha = 0).
#[derive(Debug, Args)]
pub struct CoordsCommand {
    #[command(flatten)]
    system: SystemArgs,
    #[command(flatten)]
    coords: CoordsArgs,
    /// Print a summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// Directory for coords.npz, coords.json and the β plots.
    #[arg(long, value_name = "DIR")]
    out: PathBuf,
    /// With --system empirical.npz (a data-defined system, written by `geoswim empirical`):
    /// the system (NAME|FILE.toml) whose power metric is the cost metric; default the identity.
    /// The domain defaults to the largest rectangle of the data's support.
    #[arg(long, value_name = "NAME|FILE.toml")]
    metric: Option<String>,
    /// With 3 or more shape variables: β only on the 2-D slice over shape variables I and J
    /// (1-based, I < J), the others held (--at-fixed); default the whole n^m grid.
    #[arg(long, value_name = "I,J")]
    slice: Option<String>,
    /// With --slice: the held values, e.g. a3=0.5 (default: the grid's middle node).
    #[arg(
        long,
        value_name = "aK=V,...",
        requires = "slice",
        allow_hyphen_values = true
    )]
    at_fixed: Option<String>,
}

impl CoordsCommand {
    /// Runs the command.
    pub fn run(&self) -> Result<()> {
        if !crate::empirical_system::is_empirical(&self.system.system) && self.metric.is_none() {
            let system = self.system.system()?;
            if system.n_shapes() != 2 {
                // m ≠ 2: the n^m grid or a slice (commands/coords_nd.rs)
                let slice = self.slice.as_deref().map(|s| (s, self.at_fixed.as_deref()));
                let summary =
                    crate::commands::coords_nd::run(&system, &self.coords, &self.out, slice)?;
                if self.json {
                    crate::print_json(&summary)?;
                }
                eprintln!("wrote {}", self.out.display());
                return Ok(());
            }
        }
        crate::commands::coords_nd::refuse_slice(
            self.slice.as_deref(),
            "this shape space has 2 (the coords grid is already the whole plane)",
        )?;
        let (model, oc) = crate::empirical_system::model_and_coords(
            &self.system,
            &self.coords,
            self.metric.as_deref(),
        )?;
        let name = model.name();
        let labels = model.axis_labels();
        let n = oc.nodes();
        let grid = geoswim_core::ShapeGrid::uniform_ranges(n, &oc.domain())?;
        let (ax1, ax2) = (grid.axes()[0].clone(), grid.axes()[1].clone());
        // mean squared size of each row of A, body and optimal, on the node grid
        let mut body = [0.0; 3];
        let mut opt = [0.0; 3];
        for a1 in &ax1 {
            for a2 in &ax2 {
                let b = oc.field().connection(&[*a1, *a2])?;
                let o = oc.connection(&[*a1, *a2])?;
                for r in 0..3 {
                    body[r] += b.row(r).norm_squared() / (n * n) as f64;
                    opt[r] += o.row(r).norm_squared() / (n * n) as f64;
                }
            }
        }
        create_out_dir(&self.out)?;
        let mut npz = NpzWriter::new();
        let alpha1: Vec<f64> = ax1
            .iter()
            .flat_map(|a| std::iter::repeat_n(*a, n))
            .collect();
        let alpha2: Vec<f64> = (0..n).flat_map(|_| ax2.iter().copied()).collect();
        npz.add("alpha1", &[n, n], &alpha1)?;
        npz.add("alpha2", &[n, n], &alpha2)?;
        let nodal = oc.nodal_beta();
        let beta: Vec<f64> = (0..n * n)
            .flat_map(|k| [nodal[0][k], nodal[1][k], nodal[2][k]])
            .collect();
        npz.add("beta", &[n, n, 3], &beta)?;
        npz.write(&self.out.join("coords.npz"))?;
        let mut files = vec!["coords.npz".to_string()];
        for (c, (name, sym)) in [("x", "β_x"), ("y", "β_y"), ("theta", "β_θ")]
            .iter()
            .enumerate()
        {
            let title = format!("{name}: optimal-coordinate frame {sym}");
            let heat = plot::HeatmapField {
                x: &ax1,
                y: &ax2,
                values: &nodal[c],
                title: &title,
                x_label: labels[0],
                y_label: labels[1],
                colour_label: sym,
            };
            for ext in ["png", "svg"] {
                let f = format!("beta_{name}.{ext}");
                plot::heatmap(&heat, &self.out.join(&f))?;
                files.push(f);
            }
        }
        let mut summary = json!({
            "system": name,
            "nodes": n,
            "domain": oc.domain(),
            "reference": oc.reference(),
            "convention": "g_opt = g beta(alpha); A_opt = Ad_{beta^-1} A - J_beta; xi = -A alpha_dot",
            "mean_square_connection": {
                "body": {"x": body[0], "y": body[1], "theta": body[2]},
                "optimal": {"x": opt[0], "y": opt[1], "theta": opt[2]},
            },
            "arrays": {"alpha1": [n, n], "alpha2": [n, n], "beta": [n, n, 3]},
            "files": files,
        });
        if let crate::empirical_system::Model::Empirical(field) = &model {
            summary["support"] = json!(field.describe_support());
            summary["archive"] = json!(self.system.system);
        }
        write_json(&self.out.join("coords.json"), &summary)?;
        if self.json {
            crate::print_json(&summary)?;
        }
        eprintln!("wrote {}", self.out.display());
        Ok(())
    }
}
