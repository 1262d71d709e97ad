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
