//! The subcommands.

pub mod bench;
pub mod eval;
pub mod info;
pub mod output_file;
pub mod plot;
pub mod progress;
