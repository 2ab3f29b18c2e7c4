//! Step 3 of the pipeline (docs/math.md#pipeline): the tangents of the Hermite splines,
//! solved on the CPU in f64.

pub mod global;
pub mod knots;
pub mod local;
pub(crate) mod tridiag;

pub use global::{EndCondition, GlobalEnds};
pub use knots::Knots;
pub use local::{local_growth, LOCAL_GROWTH_LIMIT};
