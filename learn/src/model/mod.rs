//! Models: one kind of network as the trainer sees it. A [`Model`] owns
//! where its parameters live ([`NetLayout`]), how its actors' inputs are
//! assembled from a rollout's observations, the backends that run its
//! forward and backward passes ([`Engine`]: the fused engine and burn, checked
//! against each other), and its export to the policy format.
//!
//! One module per model:
//! - [`mlp`]: [`Mlp`], the paper's network in its three architectures
//!   (C-GLIDE's joint actor, D-GLIDE's actor per UAV, D-GLIDE's shared
//!   actor), over any input stage the runtime has
//!   ([`glide_policy_runtime::input`]);
//! - [`mean_field`]: [`MeanField`], the set body: entity encoders pooled by
//!   their mean in front of the dense layers, with its passes on both engines
//!   (its `SetEncoder` and `BurnSetEncoder`).
//!
//! An input is assembled by the runtime's own code in both places it is
//! needed: the rollouts run the exported file (whose actor builds its
//! input), and the training batches here call the same function, so what
//! the actor learns from is what it flies on. The engines run the dense
//! layers (actors and critic); a model with layers in front of its actor's
//! brings them as encoders ([`Model::fused_encoder`], [`Model::burn_encoder`]).
//!
//! Adding a model: a module here with a type implementing [`Model`] (its
//! layout, inputs, encoders for both engines where it has layers of its own,
//! export), and its part of the policy format in the runtime
//! (`docs/architecture.md`, "How to add").

pub mod mean_field;
pub mod mlp;

pub use mean_field::MeanField;
pub use mlp::Mlp;

use glide_policy_runtime::{EncodeError, Precision};
use rayon::prelude::*;

use crate::engine::gemm::{Isa, UnavailableIsa};
use crate::engine::{Engine, EngineKind, burn, fused};
use crate::nets::NetLayout;

/// A rollout's observations, flattened sample-major: what a model's actor
/// inputs are assembled from.
#[derive(Clone, Copy, Debug)]
pub struct Observations<'a> {
    /// Global observations, `[samples, global_dim]`.
    pub global: &'a [f32],
    /// Every UAV's local view, `[samples, N, local_dim]` (empty for C-GLIDE).
    pub local: &'a [f32],
}

/// One kind of network, as training, checkpoints and export see it.
pub trait Model: Send + Sync + std::fmt::Debug {
    /// Where each parameter lives in the flat vector.
    fn layout(&self) -> &NetLayout;

    /// Initial parameters of a run of `seed`, the actors' log-stds at
    /// `init_log_std` (the layout's orthogonal initialization, unless a
    /// model needs its own).
    fn init(&self, seed: u64, init_log_std: f32) -> Vec<f32> {
        self.layout().init(seed, init_log_std)
    }

    /// The actor inputs of samples `idx` of `obs` into `out`, in the order
    /// its engines read them (`engine::Batch::actor_obs`).
    fn actor_inputs(&self, obs: Observations<'_>, idx: &[usize], out: &mut Vec<f32>);

    /// Its actor's layers in front of the dense ones on the fused engine
    /// (none: the dense layers read the actor inputs as they are).
    fn fused_encoder(&self) -> Option<Box<dyn fused::Encoder>> {
        None
    }

    /// The same layers on burn, which the fused ones are checked against.
    fn burn_encoder(&self) -> Option<Box<dyn burn::Encoder>> {
        None
    }

    /// The fused engine for its passes on `isa` (refused where this CPU
    /// lacks it), with its encoder.
    fn fused(&self, isa: Isa) -> Result<fused::Fused, UnavailableIsa> {
        let engine = fused::Fused::with_isa(self.layout().clone(), isa)?;
        Ok(match self.fused_encoder() {
            Some(encoder) => engine.with_encoder(encoder),
            None => engine,
        })
    }

    /// A backend of `kind` for its passes, with its encoder (the fused
    /// engine on the instruction set `Isa::detect` chooses).
    fn engine(&self, kind: EngineKind) -> Box<dyn Engine> {
        match kind {
            EngineKind::Fused => Box::new(
                self.fused(Isa::detect())
                    .expect("Isa::detect chooses an instruction set this CPU has"),
            ),
            EngineKind::Burn => {
                let engine = burn::Model::new(self.layout().clone());
                Box::new(match self.burn_encoder() {
                    Some(encoder) => engine.with_encoder(encoder),
                    None => engine,
                })
            }
        }
    }

    /// The policy file of its actors in `flat` (all of them, or only UAV
    /// `only`'s where each UAV has its own), at `precision`;
    /// `action_scale` the scenario's largest acceleration, m/s^2 (the
    /// layout says the body: `export::policy_bytes`).
    fn export(
        &self,
        flat: &[f32],
        action_scale: f32,
        only: Option<usize>,
        precision: Precision,
    ) -> Result<Vec<u8>, EncodeError> {
        crate::export::policy_bytes(self.layout(), flat, action_scale, only, precision)
    }
}

/// The model of `layout`: [`MeanField`] where it has the set body, else [`Mlp`].
pub fn for_layout(layout: NetLayout) -> Box<dyn Model> {
    if layout.set.is_some() {
        Box::new(MeanField::new(layout))
    } else {
        Box::new(Mlp::new(layout))
    }
}

/// A shared actor's batch rows, sample-major (every UAV's row of a sample in
/// turn, `[idx.len() * n, din]` into `out`): `write(sample, uav, row)` writes each.
fn sample_major_rows(
    out: &mut Vec<f32>,
    idx: &[usize],
    n: usize,
    din: usize,
    write: impl Fn(usize, usize, &mut [f32]) + Sync,
) {
    out.resize(idx.len() * n * din, 0.0);
    out.par_chunks_mut(n * din)
        .zip(idx)
        .with_min_len(64)
        .for_each(|(d, &s)| {
            for (i, row) in d.chunks_exact_mut(din).enumerate() {
                write(s, i, row);
            }
        });
}
