//! Optimise the most efficient forward gait of a preset, then simulate it in body
//! coordinates: `cargo run -p geoswim-examples --bin optimize_gait -- purcell`.
//!
//! Prints the optimiser's status, the displacement and cost of the optimal gait and the
//! efficiency, then compares the optimiser's figure with an independent simulation.

use geoswim_core::{
    Direction, Objective, OptimalCoordinates, OptimizeSettings, SimulationSettings, System,
    analyze_gait, optimize_gait,
};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let name = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "purcell".to_string());
    let system = System::preset(&name)?;
    // Minimum-perturbation coordinates on a 21 × 21 finite-element grid over the preset's window.
    let coords = OptimalCoordinates::new(&system, 21, &system.default_range())?;
    let settings = OptimizeSettings::default();
    let best = optimize_gait(
        &coords,
        Objective::Efficiency,
        Direction::X,
        None,
        &settings,
    )?;
    println!(
        "{name}: {} after {} steps",
        best.status.name(),
        best.iterations
    );
    println!(
        "displacement (optimal coordinates) = [{:.6}, {:.6}, {:.6}] body lengths, rad",
        best.displacement_optimal.x, best.displacement_optimal.y, best.displacement_optimal.z
    );
    println!(
        "cost = {:.6}, efficiency x = {:.6}",
        best.cost, best.efficiency.x
    );

    // The same gait simulated again, independently of the optimiser's bookkeeping.
    let report = analyze_gait(&system, &coords, &best.gait, &SimulationSettings::default())?;
    println!(
        "simulated again: displacement x = {:.6}, body frame x = {:.6}, cBVI x = {:.6}",
        report.optimal.displacement.x, report.body.displacement.x, report.cbvi.x
    );
    let gap = (report.efficiency.x - best.efficiency.x).abs();
    println!("efficiency agrees to {gap:.2e}");
    Ok(())
}
