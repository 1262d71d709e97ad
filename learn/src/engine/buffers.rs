//! Buffer helpers the fused engine's passes and the models' fused encoders share.

/// `v` resized to `len`, growing to exactly `len` where it must grow: the
/// number of live rows changes from pass to pass, and `Vec::resize`'s
/// doubling would keep up to twice the largest.
pub(crate) fn resize_exact(v: &mut Vec<f32>, len: usize) {
    v.reserve_exact(len.saturating_sub(v.len()));
    v.resize(len, 0.0);
}

/// Disjoint mutable slices `(offset, len)` of `buf`, in the order asked.
pub(crate) fn carve<'a>(buf: &'a mut [f32], ranges: &[(usize, usize)]) -> Vec<&'a mut [f32]> {
    let mut order: Vec<usize> = (0..ranges.len()).collect();
    order.sort_by_key(|&i| ranges[i].0);
    let mut out: Vec<Option<&'a mut [f32]>> = (0..ranges.len()).map(|_| None).collect();
    let (mut rest, mut at) = (buf, 0);
    for i in order {
        let (offset, len) = ranges[i];
        assert!(offset >= at, "overlapping parameter ranges");
        let (_, tail) = std::mem::take(&mut rest).split_at_mut(offset - at);
        let (mine, tail) = tail.split_at_mut(len);
        out[i] = Some(mine);
        rest = tail;
        at = offset + len;
    }
    out.into_iter()
        .map(|s| s.expect("every range carved"))
        .collect()
}
