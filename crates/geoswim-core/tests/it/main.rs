//! The integration tests of geoswim-core, one binary (one link, one file on disk) for all:
//! each module is one idea, run alone with `cargo test -p geoswim-core --test it <module>`.

mod ccf_and_grid;
mod common;
mod elongation;
mod errors;
mod exact_derivatives;
mod head_drag;
mod headline;
mod independent;
mod kink_crossings;
mod lumped_chain;
mod max_displacement;
mod ndim;
mod optimal;
mod optimal_nd;
mod optimize;
mod parameter_derivatives;
mod quadrature_ladder;
mod reference_values;
mod scaling;
mod simulation;
mod sweep;
mod symmetry;
