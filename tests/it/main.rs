//! Cross-crate integration tests: what the CLI layer writes, checked against
//! the core library that computed it.

mod convert;
mod diagnosis;
mod diagnosis_1d;
mod diagnosis_nd;
mod doc_commands;
mod docs;
mod field_files;
mod independent;
mod lenient;
#[path = "../../crates/geoswim-core/tests/it/lumped_chain.rs"]
mod lumped_chain;
mod stretch;
