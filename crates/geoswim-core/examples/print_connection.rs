//! Prints A, M and the CCF of a preset at a shape: `cargo run --example print_connection -- piecewise 1 0.5`.
use geoswim_core::{BaseFrame, System, constraint_curvature};

fn main() -> Result<(), geoswim_core::Error> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let name = args.first().map(String::as_str).unwrap_or("purcell");
    let alpha: Vec<f64> = args.iter().skip(1).filter_map(|a| a.parse().ok()).collect();
    let alpha = if alpha.is_empty() {
        vec![0.5, -0.3]
    } else {
        alpha
    };
    let system = System::preset(name)?;
    for frame in [BaseFrame::Center, BaseFrame::ComMean] {
        let p = system.evaluate_in(&alpha, frame)?;
        println!("{name} {frame} A({alpha:?}) ={}", p.connection);
        println!("M ={}", p.metric);
    }
    println!("ccf = {:?}", constraint_curvature(&system, &alpha)?);
    Ok(())
}
