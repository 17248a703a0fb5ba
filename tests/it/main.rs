//! Cross-crate integration tests: what the CLI layer writes, checked against
//! the core library that computed it.

mod convert;
mod diagnosis;
mod docs;
mod field_files;
