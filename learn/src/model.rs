//! Models: one kind of network as the trainer sees it. A [`Model`] owns
//! where its parameters live ([`NetLayout`]), how its actors' inputs are
//! assembled from a rollout's observations, the backends that run its
//! forward and backward passes ([`Engine`]: the fused engine and burn, checked
//! against each other), and its export to the policy format.
//!
//! [`Mlp`] is the paper's network in its three architectures (C-GLIDE's joint
//! actor, D-GLIDE's actor per UAV, D-GLIDE's shared actor), over any input
//! stage the runtime has ([`glide_policy_runtime::input`]). An input is
//! assembled by the runtime's own code in both places it is needed: the
//! rollouts run the exported file (whose actor builds its input), and the
//! training batches here call the same function, so what the actor learns
//! from is what it flies on.
//!
//! Adding a model: a type implementing [`Model`] here (its layout, inputs,
//! passes on both backends, export), and its part of the policy format in
//! the runtime (`docs/architecture.md`, "How to add").

use glide_policy_runtime::{ActorInput, Architecture, EncodeError, Entities, Precision};
use rayon::prelude::*;

use crate::engine::{self, Engine, EngineKind};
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

    /// A backend of `kind` for its passes (both engines read the layout).
    fn engine(&self, kind: EngineKind) -> Box<dyn Engine> {
        engine::new(kind, self.layout().clone())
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

/// The paper's MLP: dense layers with ReLU between them, in any of the three
/// architectures, over any input stage.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    layout: NetLayout,
}

impl Mlp {
    /// The MLP of `layout`.
    ///
    /// # Panics
    ///
    /// Where `layout` has the set body ([`MeanField`]'s; [`for_layout`]
    /// picks the model of a layout).
    pub fn new(layout: NetLayout) -> Self {
        assert!(layout.set.is_none(), "a set-body layout is MeanField's");
        Self { layout }
    }

    /// UAV `uav`'s actor input from its local view `view` into `row`
    /// (exactly the input's width): the view, then the input stage's
    /// features and, for the shared actor, its one-hot id.
    fn local_row(&self, view: &[f32], uav: usize, row: &mut [f32]) {
        let l = &self.layout;
        row[..view.len()].copy_from_slice(view);
        let agent = (l.architecture == Architecture::Shared).then_some((uav, l.num_uavs));
        l.input
            .write_rest(view, l.num_targets, l.num_mines, agent, row);
    }
}

impl Model for Mlp {
    fn layout(&self) -> &NetLayout {
        &self.layout
    }

    fn actor_inputs(&self, obs: Observations<'_>, idx: &[usize], out: &mut Vec<f32>) {
        let l = &self.layout;
        let (n, dg, dl, din) = (l.num_uavs, l.global_dim, l.local_dim, l.actor_in);
        let view = |sample: usize, uav: usize| {
            let at = (sample * n + uav) * dl;
            &obs.local[at..at + dl]
        };
        match l.architecture {
            Architecture::Joint => {
                // C-GLIDE reads the global state as it is (its input stage is
                // the observation: `TrainConfig::validate`).
                debug_assert_eq!(l.input, ActorInput::Observation);
                out.resize(idx.len() * dg, 0.0);
                out.par_chunks_mut(dg)
                    .zip(idx)
                    .with_min_len(64)
                    .for_each(|(d, &s)| d.copy_from_slice(&obs.global[s * dg..(s + 1) * dg]));
            }
            Architecture::PerUav => {
                // UAV-major: each actor's rows side by side.
                out.resize(n * idx.len() * din, 0.0);
                out.par_chunks_mut(idx.len() * din)
                    .enumerate()
                    .for_each(|(i, block)| {
                        for (row, &s) in block.chunks_exact_mut(din).zip(idx) {
                            self.local_row(view(s, i), i, row);
                        }
                    });
            }
            Architecture::Shared => sample_major_rows(out, idx, n, din, |s, i, row| {
                self.local_row(view(s, i), i, row)
            }),
        }
    }
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::InputChoice;
    use glide_kernel::Scenario;
    use glide_policy_runtime::Policy;

    /// Local views of `samples` samples with every kind of entry: pseudo-random
    /// values, some mines hidden (`-1, -1, 1`), some entities destroyed (flag 0).
    fn views(l: &NetLayout, samples: usize) -> Vec<f32> {
        let (n, dl, t) = (l.num_uavs, l.local_dim, l.num_targets);
        let mut v: Vec<f32> = (0..samples * n * dl)
            .map(|k| ((k * 7919 % 2003) as f32 / 1001.5) - 1.0)
            .collect();
        for (r, view) in v.chunks_exact_mut(dl).enumerate() {
            for j in 0..l.num_mines {
                let at = 7 + 3 * t + 3 * j;
                let flag = match (r + j) % 3 {
                    0 => {
                        view[at] = -1.0;
                        view[at + 1] = -1.0;
                        1.0
                    }
                    1 => 1.0,
                    _ => 0.0,
                };
                view[at + 2] = flag;
            }
            for j in 0..t {
                view[9 + 3 * j] = ((r + j) % 2) as f32;
            }
        }
        v
    }

    /// The training batches' actor inputs are, bit for bit, what the exported
    /// file's actors build from the same views on board (`Actor::write_input`):
    /// one assembly, in the runtime, for both.
    #[test]
    fn training_inputs_are_the_exported_actors_inputs() {
        let s = Scenario::paper_mission();
        for architecture in [Architecture::PerUav, Architecture::Shared] {
            for input in [InputChoice::Observation, InputChoice::Egocentric] {
                let model = Mlp::new(NetLayout::with_input(&s, architecture, input, &[16]));
                let l = model.layout();
                let (n, dl, din) = (l.num_uavs, l.local_dim, l.actor_in);
                let samples = 5;
                let local = views(l, samples);
                let global = vec![0.0; samples * l.global_dim];
                let idx = [3, 0, 4];
                let mut rows = Vec::new();
                let obs = Observations {
                    global: &global,
                    local: &local,
                };
                model.actor_inputs(obs, &idx, &mut rows);
                assert_eq!(rows.len(), idx.len() * n * din);
                let bytes = model
                    .export(&model.init(1, -1.0), 5.0, None, Precision::F32)
                    .unwrap();
                let policy = Policy::parse(&bytes).unwrap();
                assert_eq!(policy.header().input_dim(), din);
                let mut x = vec![f32::NAN; din];
                for (k, &sample) in idx.iter().enumerate() {
                    for uav in 0..n {
                        let view = &local[(sample * n + uav) * dl..][..dl];
                        let actor = policy.actor_for_uav(uav).unwrap();
                        actor.write_input(view, &mut x).unwrap();
                        let row = match architecture {
                            Architecture::PerUav => uav * idx.len() + k,
                            _ => k * n + uav,
                        };
                        let trained = &rows[row * din..(row + 1) * din];
                        let same = x
                            .iter()
                            .zip(trained)
                            .all(|(a, b)| a.to_bits() == b.to_bits());
                        assert!(same, "{architecture} {input:?}: sample {sample}, UAV {uav}");
                    }
                }
            }
        }
    }
}
