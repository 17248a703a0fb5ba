//! Cross-crate integration tests: what the CLI layer writes, checked against
//! the core library that computed it.

mod diagnosis;
mod field_files;
