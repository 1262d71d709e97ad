//! The batched passes of PPO: values and log-probabilities of a rollout, and
//! the loss of a minibatch with its gradient. Parameters come in and
//! gradients go out as flat vectors laid out by [`NetLayout`], so the engines
//! are interchangeable and checked against each other.
//!
//! - [`fused::Fused`] (the default): a forward and backward pass of the
//!   dense layers on [`gemm`], both cores, one fixed sequence of rounded
//!   operations, so a run gives the same bits on every CPU (x86_64, aarch64)
//!   and thread count.
//! - [`burn::Model`]: burn's autodiff on its flex CPU backend, the reference
//!   the fused engine's gradients are tested against.
//!
//! Both run the dense layers (actors and critic) themselves; a model with
//! layers in front of its actor's dense ones gives each engine an encoder
//! ([`fused::Encoder`], [`burn::Encoder`]), written in the model's own
//! module (`crate::model`). `Model::engine` builds an engine with them.

pub(crate) mod buffers;
pub mod burn;
pub mod fused;
pub use glide_gemm as gemm;
pub mod loss;
pub use glide_gemm::profile;

use serde::{Deserialize, Serialize};

use crate::nets::NetLayout;

/// Inputs of a batch of samples, host side.
#[derive(Clone, Debug, Default)]
pub struct Batch {
    /// Samples.
    pub rows: usize,
    /// Actor inputs, `[stacks, rows * per_stack_rows, actor_in]` flattened.
    pub actor_obs: Vec<f32>,
    /// Critic inputs, `[rows, global_dim]`.
    pub global_obs: Vec<f32>,
    /// Actions taken, `[rows, 3N]` (unclipped samples).
    pub actions: Vec<f32>,
    /// 1 where the UAV owning the component was live when it acted, `[rows, 3N]`.
    pub mask: Vec<f32>,
}

/// Per-sample targets of the loss.
#[derive(Clone, Debug, Default)]
pub struct Targets {
    /// Log-probabilities under the rollout's policy: joint `[rows]`, or
    /// per UAV `[rows, N]` for per-UAV ratios.
    pub old_log_prob: Vec<f32>,
    /// Values under the rollout's critic.
    pub old_value: Vec<f32>,
    /// Advantages (normalized by the caller if asked).
    pub advantage: Vec<f32>,
    /// GAE returns.
    pub ret: Vec<f32>,
    /// The teacher's actions `[rows, 3N]` (each in [-1, 1]) that the means
    /// are pulled towards with [`LossConfig::teacher_coef`]; empty without a
    /// teacher.
    pub teacher_action: Vec<f32>,
    /// Each teacher component's weight `[rows, 3N]` in that term; empty:
    /// all 1 (`teacher.swerve_weight`).
    pub teacher_weight: Vec<f32>,
}

/// Loss coefficients.
#[derive(Clone, Copy, Debug)]
pub struct LossConfig {
    /// Surrogate (and value) clip.
    pub clip: f32,
    /// Clip the value loss.
    pub clip_value: bool,
    /// Entropy coefficient.
    pub ent_coef: f32,
    /// Value coefficient.
    pub vf_coef: f32,
    /// One clipped ratio per live UAV (MAPPO) instead of one joint ratio per sample.
    pub per_uav_ratio: bool,
    /// Weight of the teacher term `mean_i sum_j m (mu_ij - a*_ij)^2 / 2`
    /// ([`Targets::teacher_action`]); 0 leaves it out.
    pub teacher_coef: f32,
    /// The clipped value loss's exact gradient (engine version 2,
    /// `config::ENGINE_VERSION`); false: version 1's, which drops it where
    /// rounding makes the clipped term the larger inside the clip range.
    pub exact_value_clip: bool,
}

/// What one gradient step saw.
#[derive(Clone, Copy, Debug, Default)]
pub struct LossStats {
    /// Clipped surrogate loss.
    pub policy_loss: f64,
    /// Value loss.
    pub value_loss: f64,
    /// Mean joint entropy over live UAVs.
    pub entropy: f64,
    /// `mean((r - 1) - log r)`.
    pub approx_kl: f64,
    /// Fraction of samples with `|r - 1| > clip`.
    pub clip_fraction: f64,
    /// The teacher term before its coefficient, `mean_i sum_j m (mu - a*)^2 / 2`
    /// (0 without a teacher).
    pub teacher_loss: f64,
}

/// Which engine computes the batched passes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum EngineKind {
    /// The fused CPU engine: fast, the same bits on every x86_64 CPU.
    #[default]
    Fused,
    /// burn's autodiff on its flex CPU backend.
    Burn,
}

/// The batched passes over flat parameters.
pub trait Engine: Send {
    /// The networks' layout.
    fn layout(&self) -> &NetLayout;

    /// Values `[rows]` and per-UAV log-probabilities `[rows, N]` of a batch, no gradient.
    fn evaluate(&mut self, params: &[f32], batch: &Batch) -> (Vec<f32>, Vec<f32>);

    /// Values of global observations `[rows, global_dim]`.
    fn values_of(&mut self, params: &[f32], global_obs: &[f32]) -> Vec<f32>;

    /// Whether a row's outputs of [`Engine::evaluate`] are the same bits
    /// whatever rows are evaluated beside it (so a rollout may be evaluated
    /// in chunks).
    fn rows_independent(&self) -> bool;

    /// Actor means `[rows, 3N]` of a batch.
    fn means_of(&mut self, params: &[f32], batch: &Batch) -> Vec<f32>;

    /// The PPO loss of a minibatch; its gradient, laid out like `params`,
    /// overwrites `grad`.
    fn loss_and_grad(
        &mut self,
        params: &[f32],
        batch: &Batch,
        targets: &Targets,
        cfg: &LossConfig,
        grad: &mut [f32],
    ) -> LossStats;
}
