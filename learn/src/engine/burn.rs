//! The batched passes on burn: actor means and log-probabilities, values, and
//! the PPO loss with its gradient by autodiff. The stacked actors are one
//! batched matmul per layer; a model's layers in front of them come as an
//! [`Encoder`] (`Model::burn_encoder`), written in the model's module.

use burn::tensor::activation::relu;
use burn::tensor::{Device, Gradients, Tensor, TensorData};

use super::{Batch, Engine, LossConfig, LossStats, Targets};
use crate::nets::{Dense, NetLayout};

/// A model's actor layers in front of the dense ones, on burn (the fused
/// engine's [`super::fused::Encoder`] in burn's tensors, which autodiff
/// differentiates). It runs on a single actor network (`NetLayout::stacks == 1`).
pub trait Encoder: Send {
    /// Its parameters in the flat vector, each a weight `[d_in, d_out]` and
    /// a bias `[d_out]`; [`Encoder::forward`] gets them in this order.
    fn params(&self) -> Vec<Dense>;

    /// The dense layers' input `[rows, d_in]` (of the actor's first dense
    /// layer) of actor rows `x` (`[rows, actor_in]`), with `params`' weights
    /// `[d_in, d_out]` and biases `[1, d_out]`.
    fn forward(&self, params: &[(Tensor<2>, Tensor<2>)], x: Tensor<2>) -> Tensor<2>;
}

struct Params {
    /// The encoder's parameters, weights `[d_in, d_out]` and biases
    /// `[1, d_out]` (none without an encoder).
    encoder: Vec<(Tensor<2>, Tensor<2>)>,
    actor: Vec<(Tensor<3>, Tensor<3>)>,
    log_std: Tensor<2>,
    critic: Vec<(Tensor<2>, Tensor<2>)>,
}

/// Parameters already on the device; see [`Model::freeze`].
pub struct Frozen(Params);

/// The networks on a burn device.
pub struct Model {
    layout: NetLayout,
    device: Device,
    /// The actor's layers in front of the dense ones, if its model has any.
    encoder: Option<Box<dyn Encoder>>,
}

fn tensor<const D: usize>(v: &[f32], shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(v.to_vec(), shape), device)
}

fn host(t: Tensor<2>) -> Vec<f32> {
    t.into_data().try_to_vec::<f32>().expect("f32 tensor")
}

const LOG_SQRT_2PI: f32 = 0.918_938_5;

impl Model {
    /// The networks of `layout` on the flex CPU backend, with autodiff.
    pub fn new(layout: NetLayout) -> Self {
        Self {
            layout,
            device: Device::flex().autodiff(),
            encoder: None,
        }
    }

    /// The networks on the flex backend without autodiff: forward passes only.
    pub fn for_inference(layout: NetLayout) -> Self {
        Self {
            layout,
            device: Device::flex(),
            encoder: None,
        }
    }

    /// The networks with `encoder` in front of the actor's dense layers (see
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

    /// The layout.
    pub fn layout(&self) -> &NetLayout {
        &self.layout
    }

    fn params(&self, flat: &[f32], grad: bool) -> Params {
        let l = &self.layout;
        let g = |t: Tensor<3>| if grad { t.require_grad() } else { t };
        let g2 = |t: Tensor<2>| if grad { t.require_grad() } else { t };
        let s = l.stacks;
        let actor = l
            .actor
            .iter()
            .map(|d| {
                let w = &flat[d.weight..d.weight + s * d.d_in * d.d_out];
                let b = &flat[d.bias..d.bias + s * d.d_out];
                (
                    g(tensor(w, [s, d.d_in, d.d_out], &self.device)),
                    g(tensor(b, [s, 1, d.d_out], &self.device)),
                )
            })
            .collect();
        let encoder = self
            .encoder
            .iter()
            .flat_map(|e| e.params())
            .map(|d| {
                (
                    g2(tensor(
                        &flat[d.weight..d.weight + d.d_in * d.d_out],
                        [d.d_in, d.d_out],
                        &self.device,
                    )),
                    g2(tensor(
                        &flat[d.bias..d.bias + d.d_out],
                        [1, d.d_out],
                        &self.device,
                    )),
                )
            })
            .collect();
        let n3 = 3 * l.num_uavs;
        let log_std = g2(tensor(&flat[l.log_std_range()], [1, n3], &self.device));
        let critic = l
            .critic
            .iter()
            .map(|d| {
                let w = &flat[d.weight..d.weight + d.d_in * d.d_out];
                let b = &flat[d.bias..d.bias + d.d_out];
                (
                    g2(tensor(w, [d.d_in, d.d_out], &self.device)),
                    g2(tensor(b, [1, d.d_out], &self.device)),
                )
            })
            .collect();
        Params {
            encoder,
            actor,
            log_std,
            critic,
        }
    }

    /// Actor means `[rows, 3N]`.
    fn means(&self, p: &Params, batch: &Batch) -> Tensor<2> {
        let l = &self.layout;
        let per_stack = batch.actor_obs.len() / (l.stacks * l.actor_in);
        let mut h = if let Some(encoder) = &self.encoder {
            let x = tensor(&batch.actor_obs, [per_stack, l.actor_in], &self.device);
            let encoded = encoder.forward(&p.encoder, x);
            let [rows, width] = encoded.dims();
            encoded.reshape([1, rows, width])
        } else {
            tensor(
                &batch.actor_obs,
                [l.stacks, per_stack, l.actor_in],
                &self.device,
            )
        };
        let last = p.actor.len() - 1;
        for (i, (w, b)) in p.actor.iter().enumerate() {
            h = h.matmul(w.clone()) + b.clone();
            if i < last {
                h = relu(h);
            }
        }
        // [S, R, out] -> [rows, S * R * out / rows]: 3N values per sample.
        let per_row = l.stacks * per_stack * l.actor_out / batch.rows.max(1);
        if l.stacks > 1 {
            // [N, rows, 3] -> [rows, N, 3]
            h.swap_dims(0, 1).reshape([batch.rows, per_row])
        } else {
            h.reshape([batch.rows, per_row])
        }
    }

    /// Values `[rows, 1]`.
    fn values(&self, p: &Params, batch: &Batch) -> Tensor<2> {
        let l = &self.layout;
        let mut h = tensor(&batch.global_obs, [batch.rows, l.global_dim], &self.device);
        let last = p.critic.len() - 1;
        for (i, (w, b)) in p.critic.iter().enumerate() {
            h = h.matmul(w.clone()) + b.clone();
            if i < last {
                h = relu(h);
            }
        }
        h
    }

    /// Per-UAV log-probabilities `[rows, N]` (0 for dead UAVs), and the
    /// per-sample entropy over live UAVs `[rows, 1]`.
    fn log_prob_entropy(
        &self,
        p: &Params,
        means: Tensor<2>,
        batch: &Batch,
    ) -> (Tensor<2>, Tensor<2>) {
        let n = self.layout.num_uavs;
        let actions = tensor(&batch.actions, [batch.rows, 3 * n], &self.device);
        let mask = tensor(&batch.mask, [batch.rows, 3 * n], &self.device);
        let z = (actions - means) * p.log_std.clone().neg().exp();
        let elem = z.square().mul_scalar(-0.5) - p.log_std.clone() - LOG_SQRT_2PI;
        let per_uav = (elem * mask.clone())
            .reshape([batch.rows, n, 3])
            .sum_dim(2)
            .reshape([batch.rows, n]);
        let ent = (p.log_std.clone() + (0.5 + LOG_SQRT_2PI)) * mask;
        (per_uav, ent.sum_dim(1))
    }

    /// Values and per-UAV log-probabilities `[rows, N]` of a whole rollout
    /// under `flat`, no gradient.
    pub fn evaluate(&self, flat: &[f32], batch: &Batch) -> (Vec<f32>, Vec<f32>) {
        let p = self.params(flat, false);
        let values = host(self.values(&p, batch));
        let means = self.means(&p, batch);
        let (log_prob, _) = self.log_prob_entropy(&p, means, batch);
        (values, host(log_prob))
    }

    /// Values only (for bootstrap observations).
    pub fn values_of(&self, flat: &[f32], global_obs: &[f32]) -> Vec<f32> {
        let rows = global_obs.len() / self.layout.global_dim;
        if rows == 0 {
            return Vec::new();
        }
        let p = self.params(flat, false);
        let batch = Batch {
            rows,
            global_obs: global_obs.to_vec(),
            ..Batch::default()
        };
        host(self.values(&p, &batch))
    }

    /// Actor means of a batch under `flat` (tests compare them with the runtime's).
    pub fn means_of(&self, flat: &[f32], batch: &Batch) -> Vec<f32> {
        let p = self.params(flat, false);
        host(self.means(&p, batch))
    }

    /// Parameters uploaded once, for repeated forward passes (benchmarks).
    pub fn freeze(&self, flat: &[f32]) -> Frozen {
        Frozen(self.params(flat, false))
    }

    /// Actor means under frozen parameters.
    pub fn means_frozen(&self, frozen: &Frozen, batch: &Batch) -> Vec<f32> {
        host(self.means(&frozen.0, batch))
    }

    /// The PPO loss of a minibatch and its gradient, laid out like `flat`.
    pub fn loss_and_grad(
        &self,
        flat: &[f32],
        batch: &Batch,
        targets: &Targets,
        cfg: &LossConfig,
    ) -> (Vec<f32>, LossStats) {
        let p = self.params(flat, true);
        let means = self.means(&p, batch);
        let teacher = self.teacher_loss(means.clone(), batch, targets);
        let (per_uav, entropy) = self.log_prob_entropy(&p, means, batch);
        let ratio = self.ratio(per_uav, batch, targets, cfg);
        let value_loss = self.value_loss(&p, batch, targets, cfg);
        let entropy = entropy.mean();
        let mut loss = ratio.policy_loss.clone() - entropy.clone().mul_scalar(cfg.ent_coef)
            + value_loss.clone().mul_scalar(cfg.vf_coef);
        if let Some(t) = &teacher {
            loss = loss + t.clone().mul_scalar(cfg.teacher_coef);
        }
        let grad = self.gradient(&p, loss.backward());
        let scalar = |t: Tensor<1>| t.into_data().try_to_vec::<f32>().expect("f32")[0] as f64;
        let (approx_kl, clip_fraction) = ratio.statistics(cfg.clip);
        let stats = LossStats {
            policy_loss: scalar(ratio.policy_loss.detach()),
            value_loss: scalar(value_loss.detach()),
            entropy: scalar(entropy.detach()),
            approx_kl,
            clip_fraction,
            teacher_loss: teacher.map_or(0.0, |t| scalar(t.detach())),
        };
        (grad, stats)
    }

    /// `sum(w m (mu - a*)^2) / (2 rows)`, the teacher term before its
    /// coefficient; None without teacher actions.
    fn teacher_loss(
        &self,
        means: Tensor<2>,
        batch: &Batch,
        targets: &Targets,
    ) -> Option<Tensor<1>> {
        if targets.teacher_action.is_empty() {
            return None;
        }
        let shape = [batch.rows, self.layout.num_uavs * 3];
        let teacher = tensor(&targets.teacher_action, shape, &self.device);
        let mask = tensor(&batch.mask, shape, &self.device);
        let d = (means - teacher) * mask;
        let squares = if targets.teacher_weight.is_empty() {
            d.square()
        } else {
            d.square() * tensor(&targets.teacher_weight, shape, &self.device)
        };
        Some(squares.sum().div_scalar(2.0 * batch.rows.max(1) as f32))
    }

    /// The clipped surrogate over the ratio's samples: one per row (joint),
    /// or one per live UAV and row.
    fn ratio(
        &self,
        per_uav: Tensor<2>,
        batch: &Batch,
        targets: &Targets,
        cfg: &LossConfig,
    ) -> Ratio {
        let (rows, n) = (batch.rows, self.layout.num_uavs);
        let col = |v: &[f32]| tensor(v, [rows, 1], &self.device);
        let (log_ratio, weight, count) = if cfg.per_uav_ratio {
            let live: Vec<f32> = batch.mask.iter().step_by(3).copied().collect();
            let count = live.iter().filter(|&&m| m > 0.0).count();
            let old = tensor(&targets.old_log_prob, [rows, n], &self.device);
            let weight = tensor(&live, [rows, n], &self.device);
            (per_uav - old, Some(weight), count)
        } else {
            (per_uav.sum_dim(1) - col(&targets.old_log_prob), None, rows)
        };
        let ratio = log_ratio.clone().exp();
        let adv = col(&targets.advantage);
        let pg1 = adv.clone().neg() * ratio.clone();
        let pg2 = adv.neg() * ratio.clone().clamp(1.0 - cfg.clip, 1.0 + cfg.clip);
        let pg = pg1.max_pair(pg2);
        let policy_loss = match &weight {
            Some(w) => (pg * w.clone()).sum().div_scalar(count.max(1) as f32),
            None => pg.mean(),
        };
        Ratio {
            log_ratio,
            ratio,
            weight,
            count,
            policy_loss,
        }
    }

    /// `0.5 mean(max((v - R)^2, (v_old + clip(v - v_old) - R)^2))`, or the first alone.
    fn value_loss(
        &self,
        p: &Params,
        batch: &Batch,
        targets: &Targets,
        cfg: &LossConfig,
    ) -> Tensor<1> {
        let col = |v: &[f32]| tensor(v, [batch.rows, 1], &self.device);
        let value = self.values(p, batch);
        let ret = col(&targets.ret);
        let unclipped = (value.clone() - ret.clone()).square();
        if cfg.clip_value {
            let old = col(&targets.old_value);
            let clipped = old.clone() + (value - old).clamp(-cfg.clip, cfg.clip);
            unclipped
                .max_pair((clipped - ret).square())
                .mean()
                .mul_scalar(0.5)
        } else {
            unclipped.mean().mul_scalar(0.5)
        }
    }

    /// The gradients of `p`, laid out like the flat parameter vector.
    fn gradient(&self, p: &Params, grads: Gradients) -> Vec<f32> {
        let mut grad = vec![0.0f32; self.layout.len];
        let l = &self.layout;
        let mut put = |at: usize, g: Option<Vec<f32>>| {
            if let Some(g) = g {
                grad[at..at + g.len()].copy_from_slice(&g);
            }
        };
        let v3 = |t: &Tensor<3>| {
            t.grad(&grads)
                .map(|g| g.into_data().try_to_vec::<f32>().expect("f32"))
        };
        let v2 = |t: &Tensor<2>| {
            t.grad(&grads)
                .map(|g| g.into_data().try_to_vec::<f32>().expect("f32"))
        };
        let encoder = self.encoder.iter().flat_map(|e| e.params());
        for (d, (w, b)) in encoder.zip(&p.encoder) {
            put(d.weight, v2(w));
            put(d.bias, v2(b));
        }
        for (d, (w, b)) in l.actor.iter().zip(&p.actor) {
            put(d.weight, v3(w));
            put(d.bias, v3(b));
        }
        put(l.log_std, v2(&p.log_std));
        for (d, (w, b)) in l.critic.iter().zip(&p.critic) {
            put(d.weight, v2(w));
            put(d.bias, v2(b));
        }
        grad
    }
}

/// The surrogate's ratios and loss, kept for the statistics.
struct Ratio {
    log_ratio: Tensor<2>,
    ratio: Tensor<2>,
    /// The live (row, UAV) pairs of a per-UAV ratio.
    weight: Option<Tensor<2>>,
    count: usize,
    policy_loss: Tensor<1>,
}

impl Ratio {
    /// The approximate KL and the clip fraction over the ratio's samples.
    fn statistics(&self, clip: f32) -> (f64, f64) {
        let ratio = host(self.ratio.clone().detach());
        let log_ratio = host(self.log_ratio.clone().detach());
        let live: Vec<bool> = match &self.weight {
            Some(w) => host(w.clone()).iter().map(|&m| m > 0.0).collect(),
            None => vec![true; ratio.len()],
        };
        let n = self.count.max(1) as f64;
        let samples = || ratio.iter().zip(&log_ratio).zip(&live).filter(|(_, l)| **l);
        let approx_kl = samples()
            .map(|((r, lr), _)| ((r - 1.0) - lr) as f64)
            .sum::<f64>()
            / n;
        let clip_fraction = samples()
            .filter(|((r, _), _)| (*r - 1.0).abs() > clip)
            .count() as f64
            / n;
        (approx_kl, clip_fraction)
    }
}

impl Engine for Model {
    fn layout(&self) -> &NetLayout {
        &self.layout
    }

    fn evaluate(&mut self, params: &[f32], batch: &Batch) -> (Vec<f32>, Vec<f32>) {
        Model::evaluate(self, params, batch)
    }

    fn rows_independent(&self) -> bool {
        false // its matrix products moved a row's values by an ulp when chunked
    }

    fn values_of(&mut self, params: &[f32], global_obs: &[f32]) -> Vec<f32> {
        Model::values_of(self, params, global_obs)
    }

    fn means_of(&mut self, params: &[f32], batch: &Batch) -> Vec<f32> {
        Model::means_of(self, params, batch)
    }

    fn loss_and_grad(
        &mut self,
        params: &[f32],
        batch: &Batch,
        targets: &Targets,
        cfg: &LossConfig,
        grad: &mut [f32],
    ) -> LossStats {
        let (g, stats) = Model::loss_and_grad(self, params, batch, targets, cfg);
        grad.copy_from_slice(&g);
        stats
    }
}
