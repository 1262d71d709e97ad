//! The fused CPU engine: forward and backward passes of the fixed MLP
//! architecture (dense layers, ReLU between them) written on [`gemm`],
//! every layer of every network (the actor stacks and the critic) in one
//! parallel region, the bias and ReLU folded into the products.
//!
//! Backward through layer `l` (input `X`, output gradient `dY`):
//! `dW = X^T dY`, `db = column sums of dY`, `dX = (dY W^T) * [X > 0]`
//! (skipped for the first layer). Every value is a fixed sequence of rounded
//! operations ([`gemm`], [`loss`]), so the gradient has the same bits on
//! every x86_64 CPU and for every thread count.
//!
//! D-GLIDE's actors run on the live UAVs' rows only (`LiveRows`): a dead
//! UAV's action is masked out of the loss, so its row would contribute only
//! zero products to every gradient, and leaving it out changes no value.
//!
//! A model whose actor has layers in front of the dense ones (the mean-field
//! model's entity encoders) brings them as an [`Encoder`]
//! (`Model::fused_encoder`): the engine runs it before the dense layers and
//! hands it the dense input's gradient after them; the model's module owns
//! its arithmetic.

use rayon::prelude::*;

use super::buffers::{carve, resize_exact};
use super::gemm::{self, Epilogue, Gemm, Isa, MatRef, UnavailableIsa};
use super::loss::{self, LossGrad};
use super::{Batch, Engine, LossConfig, LossStats, Targets};
use crate::nets::NetLayout;

/// One dense layer of one network: where its parameters live.
#[derive(Clone, Copy, Debug)]
struct Layer {
    weight: usize,
    bias: usize,
    d_in: usize,
    d_out: usize,
}

/// The fused engine and its reusable activation buffers.
pub struct Fused {
    layout: NetLayout,
    isa: Isa,
    /// Networks: the actor stacks `0..S`, then the critic.
    nets: Vec<Vec<Layer>>,
    /// Activations `[net][layer]`, `rows x d_out` each.
    acts: Vec<Vec<Vec<f32>>>,
    /// Gradients of the activations, shaped like `acts`.
    grads: Vec<Vec<Vec<f32>>>,
    /// Per network, a first layer's weight gradient transposed (see `backward`).
    wgrad_t: Vec<Vec<f32>>,
    /// Run D-GLIDE's actors on the live UAVs' rows only (see [`LiveRows`]).
    skip_dead: bool,
    /// The live rows' buffers, kept between passes.
    live: LiveRows,
    /// The actor's layers in front of the dense ones, if its model has any.
    encoder: Option<Box<dyn Encoder>>,
    /// The gradient of the encoder's output, written by the backward pass.
    d_encoded: Vec<f32>,
}

/// A model's actor layers in front of the dense ones, on the fused engine:
/// from a batch's actor rows to the dense layers' input, and from that
/// input's gradient to its own parameters' gradients. It runs on a single
/// actor network (one shared actor: `NetLayout::stacks == 1`), and keeps its
/// buffers between passes.
pub trait Encoder: Send {
    /// Encodes `rows` actor rows `x` (`[rows, actor_in]`) with `params` (the
    /// flat parameter vector); the result is [`Encoder::output`].
    fn forward(&mut self, isa: Isa, params: &[f32], x: &[f32], rows: usize);

    /// The dense layers' input of the last forward pass, `[rows, d_in]` of
    /// the actor's first dense layer.
    fn output(&self) -> &[f32];

    /// Writes its parameters' gradients into `grad` (laid out like the flat
    /// parameters) from `d_output`, the gradient of the last forward pass's
    /// output.
    fn backward(&mut self, isa: Isa, d_output: &[f32], grad: &mut [f32]);
}

/// Whether the fused engine runs `layout`'s actors on the live UAVs' rows
/// only (see `LiveRows`): D-GLIDE, whose actor rows hold one UAV each.
pub fn runs_live_rows_only(layout: &NetLayout) -> bool {
    layout.architecture.is_decentralized()
}

/// The rows of a D-GLIDE batch whose UAV was live, per actor network, and
/// their inputs side by side: the rows a loss pass computes.
///
/// Why leaving the others out changes no value: a dead UAV's mask is 0, so
/// its log-probability is `+0` whatever its means (three `0 * finite` terms
/// added to `+0`), and its means' gradients are `±0`. So its row adds only
/// `±0` terms to every sum it would join (the weight gradients' fused
/// multiply-adds, the bias sums, the log-std gradients), and adding `±0`
/// returns a sum unchanged unless the sum is `-0`. The plain sums start at
/// `+0` and never hold `-0` (a rounded sum is `-0` only when both terms
/// are); a fused multiply-add's sum can be `-0` only where a product below
/// about 1e-45 underflowed, and then at most the sign of that zero differs.
/// The dead rows' own outputs are not used. Where the dead rows' pass or
/// their loss terms would overflow (an infinite activation, mean, `z²` or
/// ratio), the every-row pass gives NaN gradients and this one need not.
#[derive(Default)]
struct LiveRows {
    /// Per actor network, where each computed row's 3 action components lie
    /// in the batch's `[rows, 3N]` actions, means and mask; ascending.
    actions: Vec<Vec<usize>>,
    /// Per actor network, those rows' inputs, `[live rows, actor_in]`.
    obs: Vec<Vec<f32>>,
}

/// Which networks a pass runs.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Nets {
    All,
    Critic,
}

impl Fused {
    /// The engine for `layout` on the widest instruction set this CPU has.
    pub fn new(layout: NetLayout) -> Self {
        Self::on(layout, Isa::detect())
    }

    /// The engine on a given instruction set (tests compare them); one this
    /// CPU lacks is refused, not replaced by another.
    pub fn with_isa(layout: NetLayout, isa: Isa) -> Result<Self, UnavailableIsa> {
        Ok(Self::on(layout, isa.check()?))
    }

    /// The engine on `isa`, which this CPU has.
    fn on(layout: NetLayout, isa: Isa) -> Self {
        let s = layout.stacks;
        let mut nets: Vec<Vec<Layer>> = (0..s)
            .map(|k| {
                layout
                    .actor
                    .iter()
                    .map(|d| Layer {
                        weight: d.weight + k * d.d_in * d.d_out,
                        bias: d.bias + k * d.d_out,
                        d_in: d.d_in,
                        d_out: d.d_out,
                    })
                    .collect()
            })
            .collect();
        nets.push(
            layout
                .critic
                .iter()
                .map(|d| Layer {
                    weight: d.weight,
                    bias: d.bias,
                    d_in: d.d_in,
                    d_out: d.d_out,
                })
                .collect(),
        );
        let shape =
            |nets: &Vec<Vec<Layer>>| nets.iter().map(|n| vec![Vec::new(); n.len()]).collect();
        Self {
            acts: shape(&nets),
            grads: shape(&nets),
            wgrad_t: vec![Vec::new(); nets.len()],
            skip_dead: true,
            live: LiveRows::default(),
            encoder: None,
            d_encoded: Vec::new(),
            nets,
            layout,
            isa,
        }
    }

    /// The engine with `encoder` in front of the actor's dense layers (see
    /// [`Encoder`]; `Model::engine` gives a model's).
    ///
    /// # Panics
    ///
    /// Where the layout has more than one actor network.
    pub fn with_encoder(mut self, encoder: Box<dyn Encoder>) -> Self {
        assert_eq!(self.layout.stacks, 1, "an encoder runs on one shared actor");
        self.encoder = Some(encoder);
        self
    }

    /// The instruction set in use.
    pub fn isa(&self) -> Isa {
        self.isa
    }

    /// Whether D-GLIDE's actors run on the live UAVs' rows only (the
    /// default), or on every row: the reference a test compares the two
    /// against, bit for bit.
    pub fn with_dead_rows_skipped(mut self, skip: bool) -> Self {
        self.skip_dead = skip;
        self
    }

    /// The live rows of `batch` (taken out of `self.live`, to be put back),
    /// or None where every row runs: C-GLIDE (a row holds every UAV) or
    /// `skip_dead` off.
    fn take_live_rows(&mut self, batch: &Batch) -> Option<LiveRows> {
        let l = &self.layout;
        if !self.skip_dead || !runs_live_rows_only(l) {
            return None;
        }
        let (n, din, stacks) = (l.num_uavs, l.actor_in, l.stacks);
        let actor_rows = batch.actor_obs.len() / (stacks * din).max(1);
        let mut live = std::mem::take(&mut self.live);
        live.actions.resize_with(stacks, Vec::new);
        live.obs.resize_with(stacks, Vec::new);
        for net in 0..stacks {
            let (actions, obs) = (&mut live.actions[net], &mut live.obs[net]);
            actions.clear();
            obs.clear();
            // Room for every row: pushed one by one, they would grow the
            // buffers by doubling (`TrainConfig::update_memory_bytes`).
            actions.reserve_exact(actor_rows);
            obs.reserve_exact(actor_rows * din);
            let block = &batch.actor_obs[net * actor_rows * din..(net + 1) * actor_rows * din];
            for (r, x) in block.chunks_exact(din).enumerate() {
                // The shared actor's rows are sample-major (sample * N + UAV),
                // an actor per UAV has one row per sample.
                let (sample, uav) = if stacks == 1 {
                    (r / n, r % n)
                } else {
                    (r, net)
                };
                let at = 3 * (sample * n + uav);
                if batch.mask[at] > 0.0 {
                    actions.push(at);
                    obs.extend_from_slice(x);
                }
            }
        }
        Some(live)
    }

    fn critic(&self) -> usize {
        self.nets.len() - 1
    }

    /// Each network's input and row count for `batch`: the actors' live
    /// rows alone where `live` is given.
    fn inputs<'b>(
        &self,
        batch: &'b Batch,
        which: Nets,
        live: Option<&'b LiveRows>,
    ) -> Vec<Option<(&'b [f32], usize)>> {
        let s = self.layout.stacks;
        let din = self.layout.actor_in;
        let actor_rows = batch.actor_obs.len() / (s * din).max(1);
        (0..self.nets.len())
            .map(|net| {
                if net == self.critic() {
                    Some((&batch.global_obs[..], batch.rows))
                } else if let (Some(live), Nets::All) = (live, which) {
                    Some((&live.obs[net][..], live.actions[net].len()))
                } else if which == Nets::All {
                    let len = actor_rows * din;
                    Some((&batch.actor_obs[net * len..(net + 1) * len], actor_rows))
                } else {
                    None
                }
            })
            .collect()
    }

    /// Runs the encoder, if any, over the actor rows in `inputs` and returns
    /// it, taken out of `self` (to be put back), its output what the dense
    /// layers read instead ([`with_encoded`]).
    ///
    /// # Panics
    ///
    /// Where the actor rows are not as wide as the first dense layer's input
    /// and there is no encoder to make them so (an engine built without its
    /// model's encoder: `Model::engine` builds it with).
    fn encode(
        &mut self,
        params: &[f32],
        inputs: &[Option<(&[f32], usize)>],
    ) -> Option<Box<dyn Encoder>> {
        let Some(mut encoder) = self.encoder.take() else {
            assert_eq!(
                self.layout.actor_in, self.layout.actor[0].d_in,
                "this layout's actor needs its model's encoder (Model::engine)"
            );
            return None;
        };
        if let Some((x, rows)) = inputs[0] {
            encoder.forward(self.isa, params, x, rows);
        }
        Some(encoder)
    }

    /// Runs every selected network layer by layer; `acts` holds the results.
    fn forward(&mut self, params: &[f32], inputs: &[Option<(&[f32], usize)>]) {
        let depth = self.nets[0].len();
        for l in 0..depth {
            let mut products = Vec::new();
            for ((layers, acts), input) in self.nets.iter().zip(&mut self.acts).zip(inputs) {
                let Some((x0, rows)) = *input else { continue };
                let d = layers[l];
                let (done, rest) = acts.split_at_mut(l);
                let x = if l == 0 { x0 } else { &done[l - 1][..] };
                let out = &mut rest[0];
                resize_exact(out, rows * d.d_out);
                products.push(Gemm {
                    a: MatRef::new(x, rows, d.d_in),
                    b: MatRef::new(&params[d.weight..], d.d_in, d.d_out),
                    c: out,
                    epilogue: Epilogue::Bias {
                        bias: &params[d.bias..d.bias + d.d_out],
                        relu: l + 1 < depth,
                    },
                });
            }
            gemm::run(self.isa, products);
        }
    }

    /// Backpropagates the output gradients already in `grads[..][last]`
    /// through every network into `grad`.
    ///
    /// A first layer's weight gradient `X^T dY` has as few rows as the
    /// observation has values (about 50) over a sum as long as the batch:
    /// too few row blocks to keep both cores busy. It is computed as
    /// `(dY^T X)^T` instead (256 rows), the same multiply-adds in the same
    /// order (the product inside an FMA commutes), then transposed.
    ///
    /// With `d_input` (an encoder's), the actor's first layer's input
    /// gradient `dY W^T` is written there too.
    fn backward(
        &mut self,
        params: &[f32],
        inputs: &[Option<(&[f32], usize)>],
        grad: &mut [f32],
        mut d_input: Option<&mut Vec<f32>>,
    ) {
        let depth = self.nets[0].len();
        let critic = self.critic();
        for l in (0..depth).rev() {
            // This layer's weight and bias gradients of every network:
            // disjoint ranges of `grad`.
            let mut ranges = Vec::new();
            for layers in &self.nets {
                let d = layers[l];
                ranges.push((d.weight, d.d_in * d.d_out));
                ranges.push((d.bias, d.d_out));
            }
            let mut slices = carve(grad, &ranges).into_iter();
            let mut products = Vec::new();
            let mut bias_sums = Vec::new();
            let mut transposes = Vec::new();
            for (net, ((((layers, acts), grads), input), wgrad_t)) in self
                .nets
                .iter()
                .zip(&self.acts)
                .zip(&mut self.grads)
                .zip(inputs)
                .zip(&mut self.wgrad_t)
                .enumerate()
            {
                let (dw, db) = (
                    slices.next().expect("carved"),
                    slices.next().expect("carved"),
                );
                let Some((x0, rows)) = *input else { continue };
                let d = layers[l];
                if rows == 0 {
                    // An actor whose UAV was dead in every sample: sums of
                    // nothing, +0 (what its zero rows would have given).
                    dw.fill(0.0);
                    db.fill(0.0);
                    continue;
                }
                let x = if l == 0 { x0 } else { &acts[l - 1][..] };
                let (below, here) = grads.split_at_mut(l);
                let dy = &here[0][..rows * d.d_out];
                if l == 0 && d.d_in < d.d_out {
                    wgrad_t.resize(d.d_out * d.d_in, 0.0);
                    products.push(Gemm {
                        a: MatRef::new(dy, rows, d.d_out).t(),
                        b: MatRef::new(x, rows, d.d_in),
                        c: wgrad_t,
                        epilogue: Epilogue::Store,
                    });
                    transposes.push((net, dw, d.d_in, d.d_out));
                } else {
                    products.push(Gemm {
                        a: MatRef::new(x, rows, d.d_in).t(),
                        b: MatRef::new(dy, rows, d.d_out),
                        c: dw,
                        epilogue: Epilogue::Store,
                    });
                }
                bias_sums.push((dy, rows, d.d_out, db));
                if l > 0 {
                    let dx = &mut below[l - 1];
                    resize_exact(dx, rows * d.d_in);
                    products.push(Gemm {
                        a: MatRef::new(dy, rows, d.d_out),
                        b: MatRef::new(&params[d.weight..], d.d_in, d.d_out).t(),
                        c: dx,
                        epilogue: Epilogue::ReluGate { gate: &acts[l - 1] },
                    });
                } else if net != critic
                    && let Some(dx) = d_input.take()
                {
                    // The encoder's output gradient, for its own parameters.
                    resize_exact(dx, rows * d.d_in);
                    products.push(Gemm {
                        a: MatRef::new(dy, rows, d.d_out),
                        b: MatRef::new(&params[d.weight..], d.d_in, d.d_out).t(),
                        c: dx,
                        epilogue: Epilogue::Store,
                    });
                }
            }
            let isa = self.isa;
            rayon::join(
                || gemm::run(isa, products),
                || {
                    bias_sums
                        .into_par_iter()
                        .for_each(|(dy, rows, cols, db)| gemm::column_sums(dy, rows, cols, db));
                },
            );
            for (net, dw, d_in, d_out) in transposes {
                let t = &self.wgrad_t[net];
                for (j, row) in t.chunks_exact(d_in).enumerate() {
                    for (i, &v) in row.iter().enumerate() {
                        dw[i * d_out + j] = v;
                    }
                }
            }
        }
    }

    /// Actor means `[rows, 3N]` from the last forward pass; with `live`,
    /// 0 for the dead UAVs, whose rows did not run.
    fn means(&self, rows: usize, live: Option<&LiveRows>) -> Vec<f32> {
        let l = &self.layout;
        let n3 = 3 * l.num_uavs;
        if let Some(live) = live {
            let mut means = vec![0.0f32; rows * n3];
            for (net, actions) in live.actions.iter().enumerate() {
                let out = self.acts[net].last().expect("layers");
                for (c, &at) in actions.iter().enumerate() {
                    means[at..at + 3].copy_from_slice(&out[c * 3..c * 3 + 3]);
                }
            }
            return means;
        }
        if l.stacks == 1 {
            return self.acts[0].last().expect("layers")[..rows * n3].to_vec();
        }
        let mut means = vec![0.0f32; rows * n3];
        for s in 0..l.stacks {
            let out = self.acts[s].last().expect("layers");
            for r in 0..rows {
                means[r * n3 + 3 * s..r * n3 + 3 * s + 3].copy_from_slice(&out[r * 3..r * 3 + 3]);
            }
        }
        means
    }

    /// Writes the loss's gradients into the networks' output gradients (of
    /// the `live` rows alone where given).
    fn seed_output_grads(&mut self, g: &LossGrad, rows: usize, live: Option<&LiveRows>) {
        let l = &self.layout;
        let n3 = 3 * l.num_uavs;
        let critic = self.critic();
        for (net, grads) in self.grads.iter_mut().enumerate() {
            let out = grads.last_mut().expect("layers");
            if net == critic {
                out.clear();
                out.extend_from_slice(&g.values);
            } else if let Some(actions) = live.map(|live| &live.actions[net]) {
                out.clear();
                for &at in actions {
                    out.extend_from_slice(&g.means[at..at + 3]);
                }
            } else if l.stacks == 1 {
                out.clear();
                out.extend_from_slice(&g.means);
            } else {
                resize_exact(out, rows * 3);
                for r in 0..rows {
                    let at = r * n3 + 3 * net;
                    out[r * 3..r * 3 + 3].copy_from_slice(&g.means[at..at + 3]);
                }
            }
        }
    }

    fn values(&self) -> Vec<f32> {
        self.acts[self.critic()].last().expect("layers").clone()
    }
}

/// The networks' inputs with the actor's replaced by the encoder's output,
/// where there is an encoder.
fn with_encoded<'b>(
    inputs: &[Option<(&'b [f32], usize)>],
    encoder: Option<&'b dyn Encoder>,
) -> Vec<Option<(&'b [f32], usize)>> {
    let mut out = inputs.to_vec();
    if let (Some(encoder), Some((_, rows))) = (encoder, out[0]) {
        out[0] = Some((encoder.output(), rows));
    }
    out
}

impl Engine for Fused {
    fn layout(&self) -> &NetLayout {
        &self.layout
    }

    fn evaluate(&mut self, params: &[f32], batch: &Batch) -> (Vec<f32>, Vec<f32>) {
        let live = self.take_live_rows(batch);
        let inputs = self.inputs(batch, Nets::All, live.as_ref());
        let encoder = self.encode(params, &inputs);
        self.forward(params, &with_encoded(&inputs, encoder.as_deref()));
        let l = &self.layout;
        let log_std = &params[l.log_std_range()];
        let means = self.means(batch.rows, live.as_ref());
        let per_uav = loss::log_probs(&means, log_std, batch);
        if let Some(live) = live {
            self.live = live; // its buffers, for the next pass
        }
        self.encoder = encoder;
        (self.values(), per_uav)
    }

    fn rows_independent(&self) -> bool {
        true // each output sums over its own row in a fixed order
    }

    fn values_of(&mut self, params: &[f32], global_obs: &[f32]) -> Vec<f32> {
        let batch = Batch {
            rows: global_obs.len() / self.layout.global_dim,
            global_obs: global_obs.to_vec(),
            ..Batch::default()
        };
        if batch.rows == 0 {
            return Vec::new();
        }
        let inputs = self.inputs(&batch, Nets::Critic, None);
        self.forward(params, &inputs);
        self.values()
    }

    fn means_of(&mut self, params: &[f32], batch: &Batch) -> Vec<f32> {
        // Every row: the means of dead UAVs too.
        let inputs = self.inputs(batch, Nets::All, None);
        let encoder = self.encode(params, &inputs);
        self.forward(params, &with_encoded(&inputs, encoder.as_deref()));
        self.encoder = encoder;
        self.means(batch.rows, None)
    }

    fn loss_and_grad(
        &mut self,
        params: &[f32],
        batch: &Batch,
        targets: &Targets,
        cfg: &LossConfig,
        grad: &mut [f32],
    ) -> LossStats {
        let live = self.take_live_rows(batch);
        let inputs = self.inputs(batch, Nets::All, live.as_ref());
        let encoder = self.encode(params, &inputs);
        let mut d_encoded = encoder
            .is_some()
            .then(|| std::mem::take(&mut self.d_encoded));
        let inputs = with_encoded(&inputs, encoder.as_deref());
        self.forward(params, &inputs);
        let l = self.layout.clone();
        let log_std = &params[l.log_std_range()];
        let (g, stats) = loss::ppo_loss(
            &self.means(batch.rows, live.as_ref()),
            &self.values(),
            log_std,
            batch,
            targets,
            cfg,
        );
        self.seed_output_grads(&g, batch.rows, live.as_ref());
        // Every other parameter's gradient is written by `backward`.
        grad[l.log_std_range()].copy_from_slice(&g.log_std);
        self.backward(params, &inputs, grad, d_encoded.as_mut());
        drop(inputs);
        if let (Some(mut encoder), Some(d_encoded)) = (encoder, d_encoded) {
            encoder.backward(self.isa, &d_encoded, grad);
            self.encoder = Some(encoder);
            self.d_encoded = d_encoded; // its buffer, for the next pass
        }
        if let Some(live) = live {
            self.live = live; // its buffers, for the next pass
        }
        stats
    }
}
