//! Splitting a batch into dispatches that fit the device: one storage
//! binding holds at most `max_storage_buffer_binding_size` bytes (128 MiB on
//! lavapipe, 8 M vec4 samples) and a grid dimension at most 65535 workgroups.

use std::ops::Range;

use crate::table::GpuSegment;

/// Chunk boundaries fall on multiples of this many samples (16 × 16 bytes =
/// 256: WebGPU's default `min_storage_buffer_offset_alignment`, which an
/// adapter may lower but not raise, so aligned on every device whatever it
/// reports) unless the row limit cuts a chunk whose rows hold fewer; a
/// caller's output buffer is bound from the multiple at or below the
/// chunk's start.
pub const SAMPLE_ALIGN: usize = 16;

/// The invocations of one workgroup; keep in sync with `@workgroup_size` in
/// `shaders/eval.wgsl`.
pub const WORKGROUP_SIZE: u32 = 64;

/// One dispatch: the table rows it binds and the samples it writes.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Chunk {
    /// Rows of the segment table uploaded for this chunk.
    pub segments: Range<usize>,
    /// Batch indices of the samples it writes.
    pub samples: Range<usize>,
}

/// Splits `total` samples of `segs` into chunks of at most `max_samples`
/// samples and `max_segments` rows.
#[must_use]
pub fn plan(segs: &[GpuSegment], total: usize, max_samples: usize, max_segments: usize) -> Vec<Chunk> {
    let max_samples = (max_samples / SAMPLE_ALIGN).max(1) * SAMPLE_ALIGN;
    let max_segments = max_segments.max(SAMPLE_ALIGN);
    let row_of = |sample: usize| segs.partition_point(|s| s.first_sample as usize <= sample).saturating_sub(1);
    let mut chunks = Vec::new();
    let mut start = 0;
    while start < total {
        let mut end = (start + max_samples).min(total);
        let s0 = row_of(start);
        let mut s1 = row_of(end - 1) + 1;
        if s1 - s0 > max_segments {
            s1 = s0 + max_segments;
            let last = &segs[s1 - 1];
            end = end.min(last.first_sample as usize + last.count as usize);
            let aligned = start + (end - start) / SAMPLE_ALIGN * SAMPLE_ALIGN;
            if aligned > start {
                end = aligned;
                s1 = row_of(end - 1) + 1;
            }
        }
        chunks.push(Chunk { segments: s0..s1, samples: start..end });
        start = end;
    }
    chunks
}

/// The 2-D grid of workgroups for `invocations`: `(x, y)` with `x ≤ max_dim`.
#[must_use]
pub fn grid(invocations: u32, max_dim: u32) -> (u32, u32) {
    let groups = invocations.div_ceil(WORKGROUP_SIZE).max(1);
    let x = groups.min(max_dim);
    (x, groups.div_ceil(x))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rows(counts: &[u32]) -> (Vec<GpuSegment>, usize) {
        let mut next = 0;
        let segs = counts
            .iter()
            .map(|&count| {
                let s = GpuSegment { first_sample: next, count, divisor: 1, ..bytemuck::Zeroable::zeroed() };
                next += count;
                s
            })
            .collect();
        (segs, next as usize)
    }

    fn check_cover(segs: &[GpuSegment], total: usize, chunks: &[Chunk], max_samples: usize, max_segments: usize) {
        let mut expect = 0;
        for c in chunks {
            assert_eq!(c.samples.start, expect, "chunks are contiguous");
            assert!(c.samples.len() <= max_samples && c.segments.len() <= max_segments.max(SAMPLE_ALIGN));
            for sample in c.samples.clone() {
                let owner = segs.iter().position(|s| (s.first_sample as usize..(s.first_sample + s.count) as usize).contains(&sample)).unwrap();
                assert!(c.segments.contains(&owner), "sample {sample} of row {owner} outside {:?}", c.segments);
            }
            expect = c.samples.end;
        }
        assert_eq!(expect, total);
    }

    #[test]
    fn chunks_cover_every_sample_once_within_their_rows() {
        let (segs, total) = rows(&[5, 100, 1, 1, 1, 37, 64, 3, 250, 9]);
        for max_samples in [16, 32, 48, 1000] {
            for max_segments in [16, 100] {
                let chunks = plan(&segs, total, max_samples, max_segments);
                check_cover(&segs, total, &chunks, max_samples, max_segments);
            }
        }
    }

    #[test]
    fn row_limit_splits_many_small_rows() {
        let (segs, total) = rows(&[1; 100]);
        let chunks = plan(&segs, total, 1 << 20, 16);
        assert_eq!(chunks.len(), 7);
        check_cover(&segs, total, &chunks, 1 << 20, 16);
    }

    #[test]
    fn grid_stays_within_the_dimension_limit() {
        assert_eq!(grid(64 * 65535 * 3, 65535), (65535, 3));
        assert_eq!(grid(1, 65535), (1, 1));
        assert_eq!(grid(0, 65535), (1, 1));
    }
}
