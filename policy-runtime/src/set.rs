//! The set body's input (body code 2): a local view's entities
//! ([`Entities`]), each kind through its own encoder, pooled by their mean.
//! What the dense layers after it read is `own + 3E` values whatever the
//! counts of targets, mines and teammates, so one parameter set reads any
//! fleet (the mean-field view of the paper's Section 4).
//!
//! For each kind `k` in [`EntityKind`] order, every present entity's row `f`
//! (in index order) gives `e = act(b_k + sum_i f[i] W_k[i])` (`act` the
//! file's hidden activation), each output
//! summed from its bias in input order, one rounded multiply and one rounded
//! add at a time; the pooled value is the sum of the `e`s in entity order
//! from 0, divided by their count (0 where none is present). No value
//! depends on the instruction set.

use crate::MAX_WIDTH;
use crate::format::Activation;
use crate::input::{ENTITY_KINDS, Egocentric, Entities, EntityKind, MAX_ENTITY_WIDTH};
use crate::mlp::{self, Weights};

/// Where one actor's encoders lie in its weights: kind `k`'s weights
/// `[w_k, E]` start at value `at[k]`, its `E` biases right after them.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Encoders {
    /// First value of each encoder's weights.
    pub at: [usize; ENTITY_KINDS],
    /// Inputs of each encoder.
    pub d_in: [usize; ENTITY_KINDS],
    /// Outputs of every encoder, E.
    pub width: usize,
    /// Their activation (the hidden layers').
    pub activation: Activation,
}

impl Encoders {
    /// The encoders of an actor block over views with or without the
    /// mission block, each `width` wide.
    pub fn new(mission: bool, width: usize, activation: Activation) -> Self {
        let mut at = [0; ENTITY_KINDS];
        let mut d_in = [0; ENTITY_KINDS];
        let mut next = 0;
        for (k, kind) in EntityKind::ALL.into_iter().enumerate() {
            at[k] = next;
            d_in[k] = Entities::width(kind, mission);
            next += (d_in[k] + 1) * width;
        }
        Self {
            at,
            d_in,
            width,
            activation,
        }
    }

    /// Writes the set body's input for `view` into `x` (`own + 3E` long):
    /// the own features, then each kind's pooled encoding.
    #[allow(clippy::too_many_arguments)]
    pub fn write_input<V: Weights>(
        &self,
        weights: V,
        scales: &Egocentric,
        view: &[f32],
        uavs: usize,
        mines: usize,
        targets: usize,
        mission: bool,
        x: &mut [f32],
    ) {
        let entities = Entities::of(scales, view, uavs, mines, targets, mission);
        let own = Entities::own_width(mission);
        entities.write_own(&mut x[..own]);
        let e = self.width;
        let mut row = [0.0f32; MAX_ENTITY_WIDTH];
        let mut code = [0.0f32; MAX_WIDTH];
        for (k, kind) in EntityKind::ALL.into_iter().enumerate() {
            let pooled = &mut x[own + k * e..own + (k + 1) * e];
            pooled.fill(0.0);
            let d_in = self.d_in[k];
            let mut count = 0u32;
            for j in 0..Entities::slots(kind, uavs, mines, targets) {
                if !entities.write_row(kind, j, &mut row[..d_in]) {
                    continue;
                }
                self.encode(weights, k, &row[..d_in], &mut code[..e]);
                for (p, &c) in pooled.iter_mut().zip(&code[..e]) {
                    *p += c;
                }
                count += 1;
            }
            if count > 0 {
                let n = count as f32;
                for p in pooled.iter_mut() {
                    *p /= n;
                }
            }
        }
    }

    /// `out = act(b_k + row W_k)` of encoder `k`.
    #[inline(always)]
    fn encode<V: Weights>(&self, weights: V, k: usize, row: &[f32], out: &mut [f32]) {
        let (at, e) = (self.at[k], self.width);
        let bias = at + row.len() * e;
        for (o, b) in out.iter_mut().zip(weights.values(bias, e)) {
            *o = b;
        }
        for (i, &fi) in row.iter().enumerate() {
            for (o, w) in out.iter_mut().zip(weights.values(at + i * e, e)) {
                *o += fi * w;
            }
        }
        mlp::activate(out, self.activation);
    }
}
