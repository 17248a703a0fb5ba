//! debug
use geoswim_core::*;
use geoswim_core::optimize::*;
fn main() -> Result<()> {
    let s = System::preset("purcell")?;
    let pi = std::f64::consts::PI;
    let coords = OptimalCoordinates::new(&s, 31, &[(-2.0*pi, 2.0*pi); 2])?;
    for panels in [32, 64, 128, 256] {
    let opt = GaitOptimizer::new(&coords, Objective::Efficiency, Direction::X, &OptimizeSettings{panels, ..Default::default()})?;
    let gait = Gait::Fourier { mean: vec![0.1, 0.2], cos: vec![vec![1.3, 0.1, 0.05, -0.02], vec![0.03, 0.1, -0.1, 0.01]], sin: vec![vec![0.03, 0.0, 0.1, 0.0], vec![1.37, 0.0, -0.03, 0.02]] };
    let p = fourier_parameters(&gait, 4)?;
    let e = opt.evaluate_parameters(&p)?;
    let h = 1e-5;
    let mut maxerr: f64 = 0.0;
    for j in 0..p.len() {
        let mut pp = p.clone(); pp[j] += h;
        let mut pm = p.clone(); pm[j] -= h;
        let ep = opt.evaluate_parameters(&pp)?; let em = opt.evaluate_parameters(&pm)?;
        let fd = (ep.displacement[0]-em.displacement[0])/(2.0*h);
        maxerr = maxerr.max((fd - e.displacement_gradient[j]).abs());
    }
    println!("panels {panels}: D {:.15} max |dD - fd| {maxerr:.3e}", e.displacement[0]);
    }
    Ok(())
}
