//! Dense layers over little-endian weight bytes, with a fixed summation order.
//!
//! Each output starts at its bias and adds `x[i] * W[i][j]` for i = 0, 1, ...
//! in turn, one rounded multiply and one rounded add each: the loops run over
//! outputs (contiguous weights), never re-associating a sum. Vectorizing
//! across outputs, as compilers do, leaves every output's sequence unchanged.
//! An int8 layer sums `x[i] * q[i][j]` the same way from 0, then its output
//! is `bias[j] + scale[j] * sum`.

use crate::BATCH_TILE;
use crate::format::Activation;

#[inline(always)]
fn le(b: &[u8]) -> f32 {
    f32::from_le_bytes([b[0], b[1], b[2], b[3]])
}

/// Where a layer's weights come from: the file's little-endian bytes as
/// they are, or (on little-endian targets, from a 4-byte-aligned file) the
/// same values as `f32`s, which a core loads with one instruction each. The
/// values, and so every bit of the output, are the same.
pub(crate) trait Weights: Copy {
    /// The `n` values from index `from`.
    fn values(self, from: usize, n: usize) -> impl Iterator<Item = f32>;
}

impl Weights for &[u8] {
    #[inline(always)]
    fn values(self, from: usize, n: usize) -> impl Iterator<Item = f32> {
        self[4 * from..4 * (from + n)].chunks_exact(4).map(le)
    }
}

/// Int8 weights of one layer, `q[i * d_out + j]`, each streamed as the f32
/// it equals exactly (|q| <= 127); their scales are applied once per output,
/// by [`Int8Bias`].
#[derive(Clone, Copy, Debug)]
pub(crate) struct Int8<'a> {
    /// The weights, row-major, one byte each (two's complement).
    pub q: &'a [u8],
}

impl Weights for Int8<'_> {
    #[inline(always)]
    fn values(self, from: usize, n: usize) -> impl Iterator<Item = f32> {
        self.q[from..from + n].iter().map(|&q| (q as i8) as f32)
    }
}

/// How an output's sum starts and ends: f32 layers start at the bias; int8
/// layers start at 0 and end as `bias[j] + scale[j] * sum` (a rounded
/// multiply, then a rounded add).
pub(crate) trait Bias: Copy {
    /// The starting values of outputs `j0..j0 + n`.
    fn start(self, j0: usize, n: usize) -> impl Iterator<Item = f32>;
    /// Turns the sums of outputs `j0..j0 + acc.len()` into the outputs.
    fn finish(self, j0: usize, acc: &mut [f32]);
}

impl<T: Weights> Bias for T {
    #[inline(always)]
    fn start(self, j0: usize, n: usize) -> impl Iterator<Item = f32> {
        self.values(j0, n)
    }
    #[inline(always)]
    fn finish(self, _: usize, _: &mut [f32]) {}
}

/// The per-output scales and f32 biases of an int8 layer, little-endian.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Int8Bias<'a> {
    /// One f32 scale per output.
    pub scales: &'a [u8],
    /// One f32 bias per output.
    pub bias: &'a [u8],
}

impl Bias for Int8Bias<'_> {
    #[inline(always)]
    fn start(self, _: usize, n: usize) -> impl Iterator<Item = f32> {
        core::iter::repeat_n(0.0, n)
    }
    #[inline(always)]
    fn finish(self, j0: usize, acc: &mut [f32]) {
        let n = acc.len();
        let scales = self.scales[4 * j0..4 * (j0 + n)].chunks_exact(4);
        let bias = self.bias[4 * j0..4 * (j0 + n)].chunks_exact(4);
        for ((a, s), b) in acc.iter_mut().zip(scales).zip(bias) {
            let scaled = le(s) * *a;
            *a = le(b) + scaled;
        }
    }
}

impl Weights for &[f32] {
    #[inline(always)]
    fn values(self, from: usize, n: usize) -> impl Iterator<Item = f32> {
        self[from..from + n].iter().copied()
    }
}

/// Outputs `y[j0..j0 + B]` of one input, their accumulators held in
/// registers while the inputs stream past.
#[inline(always)]
fn block<const B: usize, V: Weights, C: Bias>(x: &[f32], w: V, bias: C, y: &mut [f32], j0: usize) {
    let d_out = y.len();
    let mut acc = [0.0f32; B];
    for (a, b) in acc.iter_mut().zip(bias.start(j0, B)) {
        *a = b;
    }
    for (i, &xi) in x.iter().enumerate() {
        for (a, wj) in acc.iter_mut().zip(w.values(i * d_out + j0, B)) {
            *a += xi * wj;
        }
    }
    bias.finish(j0, &mut acc);
    y[j0..j0 + B].copy_from_slice(&acc);
}

/// Outputs `y[t][j0..j0 + B]` of a tile of inputs, sharing each weight load.
#[inline(always)]
fn tile_block<const W: usize, const B: usize, V: Weights, C: Bias>(
    x: &[[f32; W]; BATCH_TILE],
    d_in: usize,
    w: V,
    bias: C,
    y: &mut [[f32; W]; BATCH_TILE],
    d_out: usize,
    j0: usize,
) {
    let mut acc = [[0.0f32; B]; BATCH_TILE];
    for row in acc.iter_mut() {
        for (a, b) in row.iter_mut().zip(bias.start(j0, B)) {
            *a = b;
        }
    }
    for i in 0..d_in {
        let mut wv = [0.0f32; B];
        for (v, wj) in wv.iter_mut().zip(w.values(i * d_out + j0, B)) {
            *v = wj;
        }
        for (acc_t, x_t) in acc.iter_mut().zip(x.iter()) {
            let xi = x_t[i];
            for (a, v) in acc_t.iter_mut().zip(wv.iter()) {
                *a += xi * v;
            }
        }
    }
    for (y_t, acc_t) in y.iter_mut().zip(acc.iter_mut()) {
        bias.finish(j0, acc_t);
        y_t[j0..j0 + B].copy_from_slice(acc_t);
    }
}

/// Calls `$run!(B)` for output blocks of `$first`, then of 64, 32, 16, 8, 4
/// (each at most once, and only below `$first`), then 1, advancing `$j0`.
macro_rules! blocks {
    ($d_out:expr, $first:ident, $j0:ident, $run:ident) => {{
        while $j0 + $first <= $d_out {
            $run!($first);
            $j0 += $first;
        }
        blocks!(@tail $d_out, $first, $j0, $run, 64, 32, 16, 8, 4);
        while $j0 < $d_out {
            $run!(1);
            $j0 += 1;
        }
    }};
    (@tail $d_out:expr, $first:ident, $j0:ident, $run:ident, $($size:literal),*) => {
        $(
            if $size < $first && $j0 + $size <= $d_out {
                $run!($size);
                $j0 += $size;
            }
        )*
    };
}

/// `y = bias + x W` for one input; `w` holds `x.len() * y.len()` values
/// row-major. `BLOCK` outputs are accumulated together: enough independent
/// sums to hide the add latency, few enough to stay in registers.
#[inline(always)]
pub(crate) fn dense<const BLOCK: usize, V: Weights, C: Bias>(
    x: &[f32],
    w: V,
    bias: C,
    y: &mut [f32],
) {
    let d_out = y.len();
    let mut j0 = 0;
    macro_rules! run {
        ($b:tt) => {
            block::<$b, V, C>(x, w, bias, y, j0)
        };
    }
    blocks!(d_out, BLOCK, j0, run);
}

/// [`dense`] for a tile of [`BATCH_TILE`] inputs sharing each weight load;
/// `x[t][..d_in]` in, `y[t][..d_out]` out. Same bits as [`dense`] per input.
#[inline(always)]
pub(crate) fn dense_tile<const W: usize, const BLOCK: usize, V: Weights, C: Bias>(
    x: &[[f32; W]; BATCH_TILE],
    d_in: usize,
    w: V,
    bias: C,
    y: &mut [[f32; W]; BATCH_TILE],
    d_out: usize,
) {
    let mut j0 = 0;
    macro_rules! run {
        ($b:tt) => {
            tile_block::<W, $b, V, C>(x, d_in, w, bias, y, d_out, j0)
        };
    }
    blocks!(d_out, BLOCK, j0, run);
}

/// Applies the hidden-layer non-linearity in place.
pub(crate) fn activate(v: &mut [f32], activation: Activation) {
    match activation {
        // `x <= 0 ? 0 : x` maps -0 to +0 on every target, unlike `max`, and
        // lets a NaN through (`NaN <= 0` is false): a NaN inside the network
        // (inf + -inf in a sum) reaches every output, and the call returns
        // `NonFiniteOutput` instead of the output biases. The same single
        // compare-and-select as `x > 0 ? x : 0`, so the same cost.
        Activation::Relu => {
            for x in v {
                *x = if *x <= 0.0 { 0.0 } else { *x };
            }
        }
        Activation::Tanh => {
            for x in v {
                *x = libm::tanhf(*x);
            }
        }
    }
}

/// Largest magnitude of an int16 activation: inputs are scaled so that the
/// largest reaches it (not -32768, so the range is symmetric).
const ACT16_MAX: f32 = 32767.0;

/// An int8 layer with int16 activations ([`crate::Precision::Int8Act16`]):
/// `d_out` rows of `row` bytes, row `j` holding `q[0][j], q[1][j], ...` and
/// zeros up to `row`, then the per-output scales and f32 biases.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Act16<'a> {
    /// The weight rows, `d_out * row` bytes.
    pub q: &'a [u8],
    /// Bytes per row: the input width rounded up to a multiple of 4.
    pub row: usize,
    /// The scales and biases, as [`Int8Bias`].
    pub out: Int8Bias<'a>,
}

/// Quantizes `x` to int16 into `words`, two per group of four inputs: group
/// `g`'s word `2g` holds inputs `4g` (low half) and `4g + 2` (high half),
/// word `2g + 1` inputs `4g + 1` and `4g + 3` (the order SXTB16 unpacks a
/// word of four int8 weights in), missing inputs 0. Each input becomes
/// `x[i] * r` rounded to the nearest integer, ties to even, with
/// `r = 32767 / m` and `m` the largest `|x[i]|`; returns the step
/// `t = m / 32767` that an integer sum is multiplied back by. Every input 0,
/// or `r` not finite (`m` below about 1e-34): every value 0 and `t = 0`. A
/// non-finite input: `None`.
#[inline(always)]
fn quantize_act16(x: &[f32], words: &mut [u32]) -> Option<f32> {
    // The largest magnitude by its bits: for non-negative floats the bit
    // patterns order as the values; NaN and infinities lie above 0x7f80_0000.
    let top = x
        .iter()
        .map(|v| v.to_bits() & 0x7fff_ffff)
        .fold(0u32, u32::max);
    if top >= 0x7f80_0000 {
        return None;
    }
    let m = f32::from_bits(top);
    let r = ACT16_MAX / m;
    if !r.is_finite() {
        words.fill(0);
        return Some(0.0);
    }
    // |x r| <= 32767 (1 + 2^-24) exactly, 32767 + 2^-9 once rounded: below
    // 2^22, where adding and taking away 1.5 * 2^23 rounds to the nearest
    // integer, ties to even (one rounding in the addition; the subtraction
    // and the conversion are exact), and the result lies in [-32767, 32767].
    const ROUND: f32 = 12_582_912.0;
    let q = |i: usize| -> u32 {
        let Some(&v) = x.get(i) else { return 0 };
        let n = ((v * r + ROUND) - ROUND) as i32;
        u32::from(n as i16 as u16)
    };
    for (g, pair) in words.chunks_exact_mut(2).enumerate() {
        let i = 4 * g;
        pair[0] = q(i) | (q(i + 2) << 16);
        pair[1] = q(i + 1) | (q(i + 3) << 16);
    }
    Some(m / ACT16_MAX)
}

/// The integer sums of every weight row against the quantized input, into
/// `sums`: exact, so their order is free (`|sum| <= 512 * 32767 * 128 <
/// 2^31`).
#[cfg(not(arm_dsp))]
#[inline(always)]
fn sums_act16(words: &[u32], q: &[u8], row: usize, sums: &mut [i32]) {
    let lo = |w: u32| i32::from(w as u16 as i16);
    let hi = |w: u32| i32::from((w >> 16) as u16 as i16);
    let b = |b: u8| i32::from(b as i8);
    for (sum, r) in sums.iter_mut().zip(q.chunks_exact(row)) {
        let mut s = 0i32;
        for (pair, w) in words.chunks_exact(2).zip(r.chunks_exact(4)) {
            let (x, y) = (pair[0], pair[1]);
            let group = lo(x) * b(w[0]) + hi(x) * b(w[2]) + lo(y) * b(w[1]) + hi(y) * b(w[3]);
            s = s.wrapping_add(group);
        }
        *sum = s;
    }
}

/// The same with the DSP extension, two rows at a time, eight inputs per
/// step in assembly (`isa::dsp::rows2`), a last group of four after it.
#[cfg(arm_dsp)]
#[inline(always)]
fn sums_act16(words: &[u32], q: &[u8], row: usize, sums: &mut [i32]) {
    use crate::isa::dsp::{rows2, smlad, sxtb16, sxtb16_ror8};
    let word = |w: &[u8]| u32::from_le_bytes([w[0], w[1], w[2], w[3]]);
    // One group of four inputs into an accumulator.
    let group = |a: i32, x: u32, y: u32, w: u32| smlad(y, sxtb16_ror8(w), smlad(x, sxtb16(w), a));
    let (eights, fours) = words.split_at(words.len() / 4 * 4);
    let k = 2 * eights.len(); // bytes of a row the eights cover
    let mut rows = q.chunks_exact(2 * row);
    let mut out = sums.chunks_exact_mut(2);
    for (s, r) in out.by_ref().zip(rows.by_ref()) {
        let (r0, r1) = r.split_at(row);
        let (mut a0, mut a1) = rows2(eights, r0, r1, (0, 0));
        if let [x, y] = *fours {
            a0 = group(a0, x, y, word(&r0[k..k + 4]));
            a1 = group(a1, x, y, word(&r1[k..k + 4]));
        }
        s[0] = a0;
        s[1] = a1;
    }
    for (s, r) in out
        .into_remainder()
        .iter_mut()
        .zip(rows.remainder().chunks_exact(row))
    {
        let mut a = 0i32;
        for (pair, w) in words.chunks_exact(2).zip(r.chunks_exact(4)) {
            a = group(a, pair[0], pair[1], word(w));
        }
        *s = a;
    }
}

/// `y[j] = b[j] + (s[j] * t) * f32(sum_j)` for an int8 layer with int16
/// activations (`words`: scratch of at least `row / 2` values); every output
/// NaN where an input is not finite (as a NaN would spread through an f32
/// layer).
#[inline(always)]
pub(crate) fn dense_act16(x: &[f32], layer: Act16<'_>, words: &mut [u32], y: &mut [f32]) {
    let words = &mut words[..layer.row / 2];
    let Some(t) = quantize_act16(x, words) else {
        y.fill(f32::NAN);
        return;
    };
    let d_out = y.len();
    let mut sums = [0i32; crate::MAX_WIDTH];
    let sums = &mut sums[..d_out];
    sums_act16(words, &layer.q[..d_out * layer.row], layer.row, sums);
    let scales = layer.out.scales[..4 * d_out].chunks_exact(4);
    let bias = layer.out.bias[..4 * d_out].chunks_exact(4);
    for (((yj, &sum), s), b) in y.iter_mut().zip(sums.iter()).zip(scales).zip(bias) {
        *yj = le(b) + (le(s) * t) * sum as f32;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A non-finite value inside the network (a hidden sum that overflowed)
    /// makes every output NaN, so the call fails with `NonFiniteOutput`
    /// rather than return the biases; an input whose largest magnitude makes
    /// `32767 / m` overflow quantizes to 0 (the outputs are the biases).
    #[test]
    fn act16_spreads_non_finite_inputs_and_zeroes_vanishing_ones() {
        let q = [1u8, 2, 3, 0, 5, 6, 7, 0];
        let scales: Vec<u8> = [0.5f32, 0.25]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let bias: Vec<u8> = [1.0f32, -2.0]
            .iter()
            .flat_map(|v| v.to_le_bytes())
            .collect();
        let layer = Act16 {
            q: &q,
            row: 4,
            out: Int8Bias {
                scales: &scales,
                bias: &bias,
            },
        };
        let mut y = [0.0f32; 2];
        let mut w = [0u32; 2];
        dense_act16(&[1.0, f32::INFINITY, 0.0], layer, &mut w, &mut y);
        assert!(y.iter().all(|v| v.is_nan()), "{y:?}");
        dense_act16(&[1.0, f32::NAN, 0.0], layer, &mut w, &mut y);
        assert!(y.iter().all(|v| v.is_nan()), "{y:?}");
        dense_act16(&[1e-36, -1e-37, 0.0], layer, &mut w, &mut y);
        assert_eq!(y, [1.0, -2.0]);
        // x = (1, -0.5, 0.25): m = 1, x_q = (32767, -16384, 8192) (-16383.5
        // to even), row 0 = (1, 2, 3): sum = 32767 - 32768 + 24576 = 24575.
        dense_act16(&[1.0, -0.5, 0.25], layer, &mut w, &mut y);
        let t = 1.0f32 / 32767.0;
        assert_eq!(y[0].to_bits(), (1.0 + (0.5 * t) * 24575.0f32).to_bits());
    }
}
