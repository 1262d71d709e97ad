//! The fused engine's pass through the set body's entity encoders (the
//! mean-field model, [`crate::model::MeanField`]): from a batch of entity
//! tables to the dense layers' input, and back to the encoders' gradients.
//!
//! Forward, per kind `k` of entity: every slot's row (present or not) of
//! every table row is gathered into `X_k [rows * slots, w]`, encoded as
//! `C_k = ReLU(X_k W_k + b_k)` by one product, and each table row's input
//! gets the own features, then per kind the sum of its present slots' codes
//! in slot order from 0, divided by their count (0 where none).
//!
//! Backward, from the dense layers' input gradient `dP`: a present slot's
//! code gradient is `dP_k / count`, gated by `C_k > 0`, an absent slot's 0;
//! then `dW_k = X_k^T dC_k` and `db_k` = the column sums of `dC_k`. Every
//! value is a fixed sequence of rounded operations, as the rest of the
//! engine, so the same bits on every instruction set and thread count.

use rayon::prelude::*;

use super::buffers::{carve, resize_exact as resize};
use super::gemm::{self, Epilogue, Gemm, Isa, MatRef};
use crate::nets::SetLayout;
use glide_policy_runtime::input::ENTITY_KINDS;

/// The set body's buffers, kept between passes.
#[derive(Default)]
pub(super) struct SetPass {
    /// Per kind, every slot's row, `[rows * slots, w]`.
    x: [Vec<f32>; ENTITY_KINDS],
    /// Per kind, whether each slot is present, `[rows * slots]`.
    present: [Vec<bool>; ENTITY_KINDS],
    /// Per kind, the codes `[rows * slots, E]`.
    codes: [Vec<f32>; ENTITY_KINDS],
    /// Per kind, each table row's present slots, as f32, `[rows]`.
    counts: [Vec<f32>; ENTITY_KINDS],
    /// Per kind, the codes' gradients, `[rows * slots, E]`.
    d_codes: [Vec<f32>; ENTITY_KINDS],
    /// The dense layers' input, `[rows, own + 3E]`.
    pub input: Vec<f32>,
    /// Its gradient, written by the engine's backward pass.
    pub d_input: Vec<f32>,
    /// Table rows of the last forward pass.
    rows: usize,
}

impl SetPass {
    /// The dense layers' input of `rows` entity tables `table`
    /// (`[rows, width]`) into `self.input`.
    pub fn forward(
        &mut self,
        isa: Isa,
        set: &SetLayout,
        params: &[f32],
        (table, width): (&[f32], usize),
        rows: usize,
    ) {
        let e = set.width;
        self.rows = rows;
        for k in 0..ENTITY_KINDS {
            let (slots, w) = (set.slots[k], set.encoders[k].d_in);
            let (x, present, counts) = (&mut self.x[k], &mut self.present[k], &mut self.counts[k]);
            resize(x, rows * slots * w);
            present.reserve_exact((rows * slots).saturating_sub(present.len()));
            present.resize(rows * slots, false);
            resize(counts, rows);
            if slots == 0 {
                continue;
            }
            x.par_chunks_mut(slots * w)
                .zip(present.par_chunks_mut(slots))
                .zip(counts.par_iter_mut())
                .zip(table.par_chunks(width))
                .with_min_len(64)
                .for_each(|(((x, present), count), row)| {
                    let mut n = 0u32;
                    for j in 0..slots {
                        let at = set.offset[k] + j * (1 + w);
                        present[j] = row[at] > 0.5;
                        n += u32::from(present[j]);
                        x[j * w..(j + 1) * w].copy_from_slice(&row[at + 1..at + 1 + w]);
                    }
                    *count = n as f32;
                });
            resize(&mut self.codes[k], rows * slots * e);
        }
        let mut products = Vec::new();
        for (k, codes) in self.codes.iter_mut().enumerate() {
            let (slots, d) = (set.slots[k], set.encoders[k]);
            if slots == 0 || rows == 0 {
                continue;
            }
            products.push(Gemm {
                a: MatRef::new(&self.x[k], rows * slots, d.d_in),
                b: MatRef::new(&params[d.weight..d.bias], d.d_in, e),
                c: codes,
                epilogue: Epilogue::Bias {
                    bias: &params[d.bias..d.bias + e],
                    relu: true,
                },
            });
        }
        gemm::run(isa, products);
        let dense_in = set.own + ENTITY_KINDS * e;
        resize(&mut self.input, rows * dense_in);
        let (codes, present, counts) = (&self.codes, &self.present, &self.counts);
        self.input
            .par_chunks_mut(dense_in)
            .zip(table.par_chunks(width))
            .enumerate()
            .with_min_len(64)
            .for_each(|(r, (out, row))| {
                out[..set.own].copy_from_slice(&row[..set.own]);
                for k in 0..ENTITY_KINDS {
                    let slots = set.slots[k];
                    let pooled = &mut out[set.own + k * e..set.own + (k + 1) * e];
                    pooled.fill(0.0);
                    for j in 0..slots {
                        if present[k][r * slots + j] {
                            let code = &codes[k][(r * slots + j) * e..(r * slots + j + 1) * e];
                            for (p, &c) in pooled.iter_mut().zip(code) {
                                *p += c;
                            }
                        }
                    }
                    let n = if slots == 0 { 0.0 } else { counts[k][r] };
                    if n > 0.0 {
                        for p in pooled.iter_mut() {
                            *p /= n;
                        }
                    }
                }
            });
    }

    /// The encoders' gradients from `self.d_input` (the dense layers' input
    /// gradient of the last forward pass) into `grad`.
    pub fn backward(&mut self, isa: Isa, set: &SetLayout, grad: &mut [f32]) {
        let (rows, e) = (self.rows, set.width);
        let dense_in = set.own + ENTITY_KINDS * e;
        let d_input = &self.d_input;
        for k in 0..ENTITY_KINDS {
            let slots = set.slots[k];
            let d_codes = &mut self.d_codes[k];
            resize(d_codes, rows * slots * e);
            if slots == 0 {
                continue;
            }
            let (codes, present, counts) = (&self.codes[k], &self.present[k], &self.counts[k]);
            d_codes
                .par_chunks_mut(slots * e)
                .enumerate()
                .with_min_len(64)
                .for_each(|(r, d)| {
                    let dp = &d_input[r * dense_in + set.own + k * e..][..e];
                    for j in 0..slots {
                        let dc = &mut d[j * e..(j + 1) * e];
                        let at = (r * slots + j) * e;
                        if !present[r * slots + j] {
                            dc.fill(0.0);
                            continue;
                        }
                        let n = counts[r];
                        for (i, g) in dc.iter_mut().enumerate() {
                            *g = if codes[at + i] > 0.0 { dp[i] / n } else { 0.0 };
                        }
                    }
                });
        }
        let ranges: Vec<(usize, usize)> = set
            .encoders
            .iter()
            .flat_map(|d| [(d.weight, d.d_in * e), (d.bias, e)])
            .collect();
        let mut slices = carve(grad, &ranges).into_iter();
        let mut products = Vec::new();
        let mut sums = Vec::new();
        for k in 0..ENTITY_KINDS {
            let (dw, db) = (
                slices.next().expect("carved"),
                slices.next().expect("carved"),
            );
            let (slots, d_in) = (set.slots[k], set.encoders[k].d_in);
            if slots == 0 || rows == 0 {
                // Sums of nothing: +0.
                dw.fill(0.0);
                db.fill(0.0);
                continue;
            }
            products.push(Gemm {
                a: MatRef::new(&self.x[k], rows * slots, d_in).t(),
                b: MatRef::new(&self.d_codes[k], rows * slots, e),
                c: dw,
                epilogue: Epilogue::Store,
            });
            sums.push((&self.d_codes[k][..], rows * slots, db));
        }
        rayon::join(
            || gemm::run(isa, products),
            || {
                sums.into_par_iter()
                    .for_each(|(m, r, db)| gemm::column_sums(m, r, e, db));
            },
        );
    }
}
