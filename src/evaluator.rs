//! One call that evaluates on the GPU when an adapter exists and on the
//! CPU otherwise.

use glam::Vec4;

use crate::cpu;
use crate::gpu::{GpuContext, GpuOptions, GpuResult};
use crate::table::SegmentTable;

/// The GPU context, or the CPU path where there is none.
pub enum Evaluator {
    /// A GPU (or lavapipe) context.
    Gpu(Box<GpuContext>),
    /// The multi-threaded CPU path.
    Cpu,
}

impl Evaluator {
    /// The GPU if an adapter can be had, else the CPU.
    #[must_use]
    pub fn new() -> Self {
        GpuContext::new(GpuOptions::default()).map_or(Evaluator::Cpu, |g| Evaluator::Gpu(Box::new(g)))
    }

    /// A short description of the backend.
    #[must_use]
    pub fn describe(&self) -> String {
        match self {
            Evaluator::Gpu(g) => format!("gpu: {} ({:?})", g.adapter_info().name, g.adapter_info().device_type),
            Evaluator::Cpu => match rayon::current_num_threads() {
                1 => "cpu (1 thread)".into(),
                n => format!("cpu ({n} threads)"),
            },
        }
    }

    /// Evaluates `table` into `positions` (and `velocities`).
    pub fn evaluate(&mut self, table: &SegmentTable, positions: &mut [Vec4], velocities: Option<&mut [Vec4]>) -> GpuResult<()> {
        match self {
            Evaluator::Gpu(g) => g.evaluate(table, positions, velocities),
            Evaluator::Cpu => Ok(cpu::evaluate(table, positions, velocities)?),
        }
    }
}

impl Default for Evaluator {
    fn default() -> Self {
        Self::new()
    }
}
