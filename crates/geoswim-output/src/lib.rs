//! What geoswim writes beside its JSON, shared by the `geoswim` CLI and the Python package
//! so that both write the same files from the same typed results: figures ([`plot`], PNG and
//! SVG), swimming animations ([`animation`]), the self-contained HTML diagnosis report
//! ([`report`], [`diagnosis`]), NPZ archives ([`npz`]) and gait files ([`gait_file`]). Every
//! file is written atomically ([`atomic`]): a reader never sees half a file, and a failed
//! write leaves what was there before.
//!
//! Layering: core ← datadriven ← output ← {cli, py}. Nothing here computes physics; it
//! draws and serialises results the libraries computed.

pub mod animation;
pub mod atomic;
pub mod diagnosis;
pub mod gait_file;
pub mod html;
pub mod npz;
pub mod plot;
pub mod report;
pub mod stretch_figures;
