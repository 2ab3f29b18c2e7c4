//! Structs shared with WGSL beyond the segment table (`crate::table`).

use bytemuck::{Pod, Zeroable};

/// The uniform of one dispatch. Keep in sync with `Params` in
/// `shaders/shared/segment.wgsl`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
pub struct Params {
    /// Segment rows bound for this chunk.
    pub segment_count: u32,
    /// Batch index of the chunk's first sample.
    pub sample_base: u32,
    /// Samples in the chunk.
    pub sample_count: u32,
    /// Consecutive samples per invocation.
    pub samples_per_invocation: u32,
    /// Invocations per row of the 2-D dispatch grid.
    pub grid_width: u32,
    /// Bit 0: write first derivatives; bit 1: the rows have plans.
    pub flags: u32,
    /// Non-zero: neighbouring invocations write neighbouring samples.
    pub interleave: u32,
    /// Output slots bound before the chunk's first sample: a caller's
    /// buffer is bound from the multiple of 256 bytes (16 samples; WebGPU's
    /// default storage-offset alignment, the largest a device may require)
    /// at or below the chunk, which may start between two.
    pub store_skip: u32,
}

/// Flag bit: write first derivatives.
pub const FLAG_VELOCITY: u32 = 1;

/// Flag bit: binding 5 holds a plan per row.
pub const FLAG_PLANS: u32 = 2;
