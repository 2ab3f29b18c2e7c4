// Which samples an invocation writes, shared by eval.wgsl and fill.wgsl so
// that the benchmarks' fill ceiling uses the evaluator's exact mapping.
//
// A workgroup of 64 owns `64 · samples_per_invocation` consecutive samples
// of its chunk. With `interleave` (real GPUs) invocation `l` writes samples
// `l, l + 64, …` of the block, so neighbouring invocations write
// neighbouring samples (coalesced stores); without it (lavapipe, whose SIMD
// lanes are invocations) each invocation writes a run of consecutive
// samples and reuses its segment's coefficients along the run.

// Sample `first + m · stride` is the invocation's m-th.
struct Run {
    first: u32,
    stride: u32,
}

// `grid_width` is invocations per row of the 2-D grid (65535 workgroups per
// dimension).
fn run_of(wid: vec3<u32>, lid: u32, grid_width: u32, samples_per_invocation: u32, interleave: u32) -> Run {
    let group = wid.x + wid.y * (grid_width / 64u);
    let block = group * 64u * samples_per_invocation;
    if (interleave != 0u) {
        return Run(block + lid, 64u);
    }
    return Run(block + lid * samples_per_invocation, 1u);
}
