//! Reading curves and writing samples: the JSON contract ([`spec`]), the
//! output formats ([`output`]) and Cem Yuksel's HAIR files ([`hair`]);
//! with the `cli` feature, the output files that are whole or absent
//! (`output_file`).

pub mod hair;
pub mod encode;
pub mod meshes;
pub mod output;
#[cfg(feature = "cli")]
pub mod output_file;
pub mod rows;
pub mod spec;
pub mod text;
pub mod widths;
