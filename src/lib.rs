//! # splajn
//!
//! Interpolating cubic splines, tessellated on the GPU.
//!
//! The pipeline, one module per step (docs/math.md#pipeline):
//!
//! 1. **points** ([`points`]): the input, 2, 3 or 4 components, checked finite;
//! 2. **tangents** ([`tangents`], [`cardinal`], [`kochanek`]): each spline kind
//!    turns its points and end conditions into Hermite or cardinal segments,
//!    solving the global C² system in f64 in O(k);
//! 3. **segments** ([`segment`], [`basis`]): every segment is `T · M · G`, a
//!    basis matrix and a geometry column, collected in a [`Curve`];
//! 4. **evaluation**: [`table`] flattens a batch of curves into the segment
//!    table, which [`cpu`] (multi-threaded f32) and [`gpu`] (a WGSL compute
//!    shader) evaluate at the [`sampling`] plan's parameters;
//! 5. **output**: positions and first derivatives in the crate's sample order;
//!    [`frames`] turns samples into rotation-minimising frames, and [`mesh`]
//!    sweeps ribbons and tubes along them.
//!
//! ## Conventions
//!
//! - A segment runs over `t ∈ [0, 1]`; a curve of `k` segments over `u ∈ [0, k]` under the uniform parametrization, over its knots `u_0 … u_k` (given, or spaced by the points) under the others.
//! - `T = [1 t t² t³]` is a row, `M` is written row by row, row `r` of
//!   `M · G` is the coefficient of `t^r`.
//! - Samples: per segment `t = j/n`, `j = 0 … n−1`, then `t = 1` of the last
//!   segment; `m·n + 1` samples for `m` segments.

#![warn(missing_docs)]
// `!(x > 0.0)` is how this crate says "not positive, NaN included": its
// NaN-aware comparisons are deliberate, and `partial_cmp` would hide them.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

pub mod adaptive;
pub mod arclength;
pub mod basis;
pub mod batch;
pub mod cardinal;
pub mod cpu;
pub mod curve;
pub mod error;
#[cfg(feature = "gpu")]
pub mod evaluator;
pub mod frames;
#[cfg(feature = "gpu")]
pub mod gpu;
#[cfg(feature = "io")]
pub mod io;
pub mod kochanek;
pub mod mesh;
#[cfg(feature = "cli")]
pub mod plot;
pub mod parametrization;
pub mod points;
pub mod sampling;
pub mod segment;
pub mod spline;
pub mod table;
pub mod tangents;
pub mod workload;

pub use basis::Basis;
pub use cardinal::CardinalEnds;
pub use curve::Curve;
pub use error::{Result, SplineError};
#[cfg(feature = "gpu")]
pub use evaluator::Evaluator;
pub use kochanek::{Tcb, TcbParams};
pub use parametrization::Parametrization;
pub use points::{IntoPoint, Points, Vector};
pub use sampling::{Plan, Sampling};
pub use segment::Segment;
pub use spline::Spline;
pub use batch::{Batch, FlatCurves, Spec, Specs};
pub use tangents::{EndCondition, GlobalEnds, Knots};

/// The README's code blocks, compiled and run as doctests.
#[doc = include_str!("../README.md")]
#[cfg(all(doctest, feature = "cli"))]
pub struct ReadmeDoctests;
