//! Cross-crate integration tests: what the CLI layer writes, checked against
//! the core library that computed it.

mod convert;
mod diagnosis;
mod doc_commands;
mod docs;
mod field_files;
mod independent;
mod lenient;
mod stretch;
