//! The mean-field model ([`MeanField`]): each UAV's local view as sets of
//! entities, each kind through its own encoder and pooled by the mean, in
//! front of the paper's dense layers; its encoders on the fused engine
//! (`SetEncoder`) and on burn (`BurnSetEncoder`), which
//! `learn/tests/engines.rs` checks against each other.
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
//! value is a fixed sequence of rounded operations, as the rest of the fused
//! engine, so the same bits on every instruction set and thread count.

use ::burn::tensor::Tensor;
use ::burn::tensor::activation::relu;
use glide_policy_runtime::input::ENTITY_KINDS;
use glide_policy_runtime::{ActorInput, Entities};
use rayon::prelude::*;

use super::{Model, Observations, sample_major_rows};
use crate::engine::buffers::{carve, resize_exact as resize};
use crate::engine::gemm::{self, Epilogue, Gemm, Isa, MatRef};
use crate::engine::{burn, fused};
use crate::nets::{Dense, NetLayout, SetLayout};

/// The set body (mean-field): each UAV's local view as sets of targets,
/// mines and teammates, each kind through its own encoder and pooled by the
/// mean, then the paper's dense layers; one shared actor for every UAV,
/// whose parameters do not depend on the counts
/// ([`glide_policy_runtime::Entities`], `docs/policy-format.md`).
///
/// A batch row is a UAV's entity table ([`glide_policy_runtime::Entities::write_table`]):
/// the same rows the runtime streams on board.
#[derive(Clone, Debug, PartialEq)]
pub struct MeanField {
    layout: NetLayout,
}

impl MeanField {
    /// The model of `layout`, which must have the set body.
    ///
    /// # Panics
    ///
    /// Where `layout` has none (`TrainConfig::model` builds it only with one).
    pub fn new(layout: NetLayout) -> Self {
        assert!(
            layout.set.is_some(),
            "the mean-field model needs the set body"
        );
        Self { layout }
    }

    fn set(&self) -> &SetLayout {
        self.layout
            .set
            .as_ref()
            .expect("the set body (MeanField::new)")
    }
}

impl Model for MeanField {
    fn layout(&self) -> &NetLayout {
        &self.layout
    }

    fn actor_inputs(&self, obs: Observations<'_>, idx: &[usize], out: &mut Vec<f32>) {
        let l = &self.layout;
        let ActorInput::Entities(scales) = l.input else {
            unreachable!("the set body reads the entities (MeanField::new)")
        };
        let (n, dl, din) = (l.num_uavs, l.local_dim, l.actor_in);
        sample_major_rows(out, idx, n, din, |s, i, row| {
            let view = &obs.local[(s * n + i) * dl..][..dl];
            Entities::of(&scales, view, n, l.num_mines, l.num_targets, l.mission).write_table(row)
        });
    }

    fn fused_encoder(&self) -> Option<Box<dyn fused::Encoder>> {
        Some(Box::new(SetEncoder {
            set: self.set().clone(),
            width: self.layout.actor_in,
            pass: SetPass::default(),
        }))
    }

    fn burn_encoder(&self) -> Option<Box<dyn burn::Encoder>> {
        Some(Box::new(BurnSetEncoder {
            set: self.set().clone(),
        }))
    }
}

/// The set body's encoders on the fused engine.
pub(crate) struct SetEncoder {
    set: SetLayout,
    /// An entity table's width (the actor input's).
    width: usize,
    pass: SetPass,
}

impl fused::Encoder for SetEncoder {
    fn forward(&mut self, isa: Isa, params: &[f32], x: &[f32], rows: usize) {
        self.pass
            .forward(isa, &self.set, params, (x, self.width), rows);
    }

    fn output(&self) -> &[f32] {
        &self.pass.input
    }

    fn backward(&mut self, isa: Isa, d_output: &[f32], grad: &mut [f32]) {
        self.pass.backward(isa, &self.set, d_output, grad);
    }
}

/// The set body's encoders on burn.
pub(crate) struct BurnSetEncoder {
    set: SetLayout,
}

impl burn::Encoder for BurnSetEncoder {
    fn params(&self) -> Vec<Dense> {
        self.set.encoders.to_vec()
    }

    /// The own features, then per kind the mean over the present slots of
    /// `ReLU(row W_k + b_k)` (0 where none).
    fn forward(&self, params: &[(Tensor<2>, Tensor<2>)], table: Tensor<2>) -> Tensor<2> {
        let set = &self.set;
        let [rows, _] = table.dims();
        let device = table.device();
        let mut parts = vec![table.clone().narrow(1, 0, set.own)];
        for (k, (w, b)) in params.iter().enumerate() {
            let (slots, d_in) = (set.slots[k], set.encoders[k].d_in);
            if slots == 0 {
                parts.push(Tensor::zeros([rows, set.width], &device));
                continue;
            }
            let block = table
                .clone()
                .narrow(1, set.offset[k], slots * (1 + d_in))
                .reshape([rows, slots, 1 + d_in]);
            let present = block.clone().narrow(2, 0, 1);
            let rows_of = block.narrow(2, 1, d_in).reshape([rows * slots, d_in]);
            let code =
                relu(rows_of.matmul(w.clone()) + b.clone()).reshape([rows, slots, set.width]);
            let sum = (code * present.clone())
                .sum_dim(1)
                .reshape([rows, set.width]);
            let count = present.sum_dim(1).reshape([rows, 1]).clamp_min(1.0);
            parts.push(sum / count);
        }
        Tensor::cat(parts, 1)
    }
}

/// The set body's buffers, kept between passes.
#[derive(Default)]
struct SetPass {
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
    input: Vec<f32>,
    /// Table rows of the last forward pass.
    rows: usize,
}

impl SetPass {
    /// The dense layers' input of `rows` entity tables `table`
    /// (`[rows, width]`) into `self.input`.
    fn forward(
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

    /// The encoders' gradients from `d_input` (the dense layers' input
    /// gradient of the last forward pass) into `grad`.
    fn backward(&mut self, isa: Isa, set: &SetLayout, d_input: &[f32], grad: &mut [f32]) {
        let (rows, e) = (self.rows, set.width);
        let dense_in = set.own + ENTITY_KINDS * e;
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
