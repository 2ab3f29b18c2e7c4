//! Reading curves and writing samples: the JSON contract ([`spec`]), the
//! output formats ([`output`]) and Cem Yuksel's HAIR files ([`hair`]).

pub mod hair;
pub mod encode;
pub mod meshes;
pub mod output;
pub mod rows;
pub mod spec;
pub mod text;
pub mod widths;
