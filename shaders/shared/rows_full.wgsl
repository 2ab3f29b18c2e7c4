// The evaluation shader's rows as the segment table holds them (binding 1,
// 96 bytes each): what tables with plans and 4-D points upload. The
// alternative is rows_compact.wgsl; eval.wgsl reads rows through these
// three functions only.

@group(0) @binding(1) var<storage, read> segments: array<Segment>;

fn row_first(s: u32) -> u32 {
    return segments[s].first_sample;
}

fn row_count(s: u32) -> u32 {
    return segments[s].count;
}

fn load_row(s: u32) -> Row {
    let seg = segments[s];
    return Row(coefficients(seg, bases[seg.basis]), seg.origin, seg.first_sample, seg.count, seg.divisor);
}
