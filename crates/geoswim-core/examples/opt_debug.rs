//! debug
use geoswim_core::*;
use geoswim_core::optimize::*;
fn main() -> Result<()> {
    let name = std::env::args().nth(1).unwrap_or("purcell".into());
    let half: f64 = std::env::args().nth(2).map(|s| s.parse().unwrap_or(6.283185307179586)).unwrap_or(6.283185307179586);
    let s = System::preset(&name)?;
    let coords = OptimalCoordinates::new(&s, 31, &[(-half, half); 2])?;
    let opt = GaitOptimizer::new(&coords, Objective::Efficiency, Direction::X, &OptimizeSettings::default())?;
    let mut best = (0.0f64, String::new());
    for i in 1..=24 { let r = half*0.02* i as f64 * 1.5; 
        let g = Gait::circle([0.0,0.0], r);
        if let Ok(e) = opt.evaluate(&g) { if e.objective.abs() > best.0.abs() { best = (e.objective, format!("circle r={r}")); } }
    }
    println!("best circle {:?}", best);
    for tilt in [std::f64::consts::FRAC_PI_4, -std::f64::consts::FRAC_PI_4] {
      for i in 1..=30 { for j in 1..=30 {
        let (a, b) = (half*0.03*i as f64, half*0.03*j as f64);
        let g = Gait::Ellipse{center:[0.0,0.0], axes:[a,b], tilt};
        if let Ok(e) = opt.evaluate(&g) { if e.objective.abs() > best.0.abs() { best = (e.objective, format!("ellipse {a} {b} {tilt}")); } }
      }}
    }
    println!("best circle/ellipse {:?}", best);
    let seeds = [None, Some(Gait::Ellipse{center:[0.0,0.0], axes:[1.5,0.8], tilt:0.785}), Some(Gait::Ellipse{center:[0.0,0.0], axes:[1.5,0.8], tilt:-0.785}), Some(Gait::Ellipse{center:[0.3,0.1], axes:[1.0,0.5], tilt:0.2})];
    for seed in seeds.iter() {
        let seed = seed.as_ref().map(|g| { let Gait::Ellipse{center, axes, tilt} = g else { return g.clone() }; Gait::Ellipse{center:*center, axes:[axes[0]*half/6.28, axes[1]*half/6.28], tilt:*tilt} });
        let r = opt.run(seed.as_ref())?;
        println!("{} it {} ev {} J {:.6} exact {:?} chi {:.2e} hist_len {}", r.status, r.iterations, r.evaluations, r.surrogate.objective, r.efficiency.as_slice(), r.gradient_norm, r.history.len());
        println!("   {:?}", r.gait);
    }
    Ok(())
}
