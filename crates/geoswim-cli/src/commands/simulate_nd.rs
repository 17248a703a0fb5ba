//! `geoswim simulate` for m ≠ 2 shape variables: the optimal-coordinate values of the base-frame
//! run (issue 18). The body frame is simulated as before (commands/simulate.rs,
//! `run_body_frame`); the minimum-perturbation coordinates of commands/coords_nd.rs then give
//! `displacement_optimal` = β(α₀)⁻¹ g(T) β(α₀) exactly for their β
//! ([`geoswim_core::OptimalCoordinatesNd::motion`]), `coords` {nodes, domain, reference} and the
//! `optimal_note` that states what is exact and what is approximate; `bvi_optimal` and `cbvi`
//! stay `null`.

use anyhow::{Context, Result};
use geoswim_core::{Gait, OptimalFrameMotion, Simulation, System};
use serde_json::{Value, json};

use crate::coords_args::CoordsArgs;

/// Solves the m-D coordinates, maps the body simulation into them and fills the keys of the
/// module docs into `value` (the JSON of `body_report_json`).
pub fn add_optimal(
    value: &mut Value,
    system: &System,
    args: &CoordsArgs,
    gait: &Gait,
    body: &Simulation,
) -> Result<OptimalFrameMotion> {
    let oc = crate::commands::coords_nd::build(system, args)?;
    let motion = oc.motion(gait, body).with_context(|| {
        format!(
            "the gait in the optimal coordinates of '{}' over {:?} (--coords-range widens them)",
            system.name(),
            oc.domain()
        )
    })?;
    value["displacement_optimal"] = json!(motion.displacement);
    value["coords"] = crate::commands::coords_nd::coords_json(&oc);
    value["optimal_note"] = json!(geoswim_core::optimal_nd_note(system.n_shapes()));
    Ok(motion)
}
