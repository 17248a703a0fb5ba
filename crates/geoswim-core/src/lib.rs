//! # geoswim-core
//!
//! Geometric mechanics of drag-dominated swimmers (Purcell's three-link swimmer, serpenoid
//! and piecewise-constant-curvature snakes, extensible soft snakes): backbone kinematics with
//! curvature-coupled extension, resistive-force drag, the local connection A(α) and power
//! metric M(α), their fields over shape grids (in parallel, bit-identical on any number of
//! threads), the constraint curvature function, minimum-perturbation coordinates, gait
//! simulation (displacement, BVI, cBVI, cost, efficiency) and gait optimisation. Use it to ask
//! how a swimmer moves for a given shape change, or which shape change moves it best.
//! Conventions are those of docs/physics.md (§1); above all **ξ = −A(α) α̇**, rows
//! (x, y, θ), columns shape variables; lengths in body lengths.
//!
//! ```
//! use geoswim_core::{Gait, SimulationSettings, System, constraint_curvature};
//!
//! let purcell = System::preset("purcell")?;
//! let a = purcell.connection(&[0.0, 0.0])?;
//! // closed form at the straight shape: A_y = (1/18, 1/18), A_θ = (−7/27, 7/27)
//! assert!((a[(1, 0)] - 1.0 / 18.0).abs() < 1e-12);
//! assert!((a[(2, 1)] - 7.0 / 27.0).abs() < 1e-12);
//!
//! // The constraint curvature at the straight shape: DA = (−5/243, 0, 0) = (−0.0205761, 0, 0),
//! // the reference program's value.
//! let da = constraint_curvature(&purcell, &[0.0, 0.0])?[0];
//! assert!((da.x + 0.0205761).abs() < 1e-7 && da.y.abs() < 1e-12);
//!
//! // What it means: a small counter-clockwise loop of radius ε around α moves the body by
//! // π ε² DA(α) + O(ε³). Simulate one and compare.
//! let eps = 0.01;
//! let sim = purcell.simulate(&Gait::circle([0.0, 0.0], eps), &SimulationSettings::default())?;
//! let predicted = std::f64::consts::PI * eps * eps * da.x;
//! assert!((sim.displacement.x - predicted).abs() < 1e-2 * predicted.abs());
//! # Ok::<(), geoswim_core::Error>(())
//! ```
//!
//! Fields over a grid, optimal coordinates and an optimised gait:
//!
//! ```
//! use geoswim_core::{Direction, FieldContents, Objective, OptimalCoordinates, OptimizeSettings};
//! use geoswim_core::{Parallelism, ShapeGrid, System, optimize_gait};
//!
//! let snake = System::preset("piecewise")?;
//! let grid = ShapeGrid::uniform_ranges(5, &snake.default_range())?;
//! let field = snake.field(&grid, FieldContents { metric: true, ccf: true }, Parallelism::Rayon, None)?;
//! assert_eq!(field.connection.len(), 25 * 3 * 2); // point-major, then row, then column
//!
//! let coords = OptimalCoordinates::new(&snake, 15, &snake.default_range())?;
//! let settings = OptimizeSettings::default();
//! let best = optimize_gait(&coords, Objective::Efficiency, Direction::X, None, &settings)?;
//! assert!(best.efficiency.x.abs() > 0.0 && best.cost > 0.0);
//! # Ok::<(), geoswim_core::Error>(())
//! ```
//!
//! What it is not for: inertial swimmers (no momentum terms), 3-D bodies.
//!
//! Where each equation lives:
//!
//! * [`quadrature`] — composite Gauss–Legendre rules and spectral cumulative integration;
//! * [`curvature`] — κ(α, u) = Σ αᵢ κᵢ(u) for modal, piecewise-constant and link bases;
//! * [`elongation`] — λ(κ);
//! * [`backbone`] — θ, P, ∂P/∂α (thesis eq. 2.3–2.12, 3.4);
//! * [`connection`] — the Pfaffian, A = ω_ξ⁻¹ω_α and the metric (eq. 2.13–2.24, 2.27);
//! * [`frame`] — base frames and A_F = Ad_{F⁻¹}A − J_F;
//! * [`ccf`] — DA = −(∂A₂/∂α₁ − ∂A₁/∂α₂) + [A₁, A₂];
//! * [`reconstruction`] — ġ = g ξ̂ integrated on SE(2);
//! * [`gait`] — circles, ellipses, Fourier series α(t);
//! * [`simulate`] — displacement, BVI = ∫ξ dt and cost = ∫√(α̇ᵀMα̇) dt of a gait;
//! * [`report`] — the typed results of simulate and optimize, whose serialisation is the CLI's JSON;
//! * [`optimize`] — optimal gaits: maximise efficiency D/C or displacement over Fourier coefficients (soap-bubble gradient, trust-region QP with clarabel);
//! * [`grid`] — fields over shape grids with rayon;
//! * [`stretch`] — the metric-stretched shape space: a plane embedding Φ(α) with ∂Φᵀ∂Φ ≈ M(α) (stress majorisation over the grid graph);
//! * [`animation`] — the world backbone of a swimmer executing a gait, frame by frame: g(t) · F(α)⁻¹ · P(α, u) and κ(α, u).

pub mod animation;
pub mod backbone;
pub mod ccf;
pub mod connection;
pub mod curvature;
pub mod elongation;
mod error;
pub mod exact;
pub mod field;
pub mod frame;
pub mod gait;
pub mod grid;
pub mod observe;
pub mod optimal;
pub mod optimal_nd;
pub mod optimize;
pub mod optimize_body;
pub mod parameters;
pub mod quadrature;
pub mod reconstruction;
pub mod report;
pub mod se2;
pub mod simulate;
pub mod spline;
pub mod stretch;
pub mod sweep;
pub mod system;

pub use animation::{Backbone, SwimFrame, body_backbone, frame_times, swim_frames, swim_poses};
pub use ccf::{constraint_curvature, constraint_curvature_by_differences};
pub use connection::{ConnectionPoint, Drag};
pub use curvature::{CurvatureBasis, LinkChain, ModalBasis, Mode, PiecewiseConstant};
pub use elongation::{Elongation, TabulatedStretch};
pub use error::{Error, Result};
pub use exact::ConnectionJet;
pub use field::{ConnectionSource, ShapeField};
pub use frame::BaseFrame;
pub use gait::Gait;
pub use grid::{ConnectionField, FieldContents, Parallelism, ShapeGrid};
pub use observe::{CancelFlag, Event, Flow, Observer, Silent, Watch};
pub use optimal::{OptimalCoordinates, optimal_coordinates_note};
pub use optimal_nd::{
    NODE_BUDGET, OptimalCoordinatesNd, OptimalFrameMotion, nodes_within_budget, optimal_nd_note,
};
pub use optimize::{
    CostBudget, Direction, GaitOptimizer, HessianModel, Objective, OptimalGait, OptimizationStatus,
    OptimizeSettings, SurrogateEvaluation, optimize_gait,
};
pub use optimize_body::{BodyGaitOptimizer, BodyOptimalGait, optimize_gait_body};
pub use parameters::{Parameter, ParameterDerivative};
pub use quadrature::QuadratureSettings;
pub use report::{
    BodyOptimizationReport, BodySimulationReport, CONVENTION, Components, CoordsSummary,
    GaitValues, OptimizationReport, SimulationReport,
};
pub use simulate::{
    GaitReport, Simulation, SimulationSettings, analyze_gait, analyze_gait_with, simulate_with,
};
pub use stretch::{
    StretchEmbedding, StretchQuality, StretchSettings, stretch_embedding, stretch_system,
};
pub use sweep::{
    BMax, SweepConfig, SweepElongation, SweepOptimum, SweepRow, SweepTable, SweepTwin, SweepWindow,
    rms_length, run_sweep, run_sweep_observed,
};
pub use system::{CurvatureSpec, GridSpec, PRESETS, System, SystemOverrides, SystemSpec};
