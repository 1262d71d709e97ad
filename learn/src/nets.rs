//! The networks as one flat parameter vector: where each weight lives, and
//! the initial values. The same layout feeds burn (training), the Adam step,
//! checkpoints and the exported policy file.
//!
//! Actor: `S` stacked MLPs (`S = 1` for C-GLIDE and the shared D-GLIDE actor,
//! `S = N` for separate D-GLIDE actors), each layer `W [S, d_in, d_out]`, `b [S, d_out]`,
//! ReLU between layers; a state-independent log-std of `3N`; critic: one MLP
//! over the global state to one value.

use glide_kernel::Scenario;

use crate::rng;
use glide_policy_runtime::input::ENTITY_KINDS;
use glide_policy_runtime::{ActorInput, Architecture, Egocentric, Entities, EntityKind, ObsLayout};

impl NetLayout {
    /// The observation layout its actors read.
    pub fn obs_layout(&self) -> ObsLayout {
        self.architecture.obs_layout_for(self.mission)
    }
}

/// How the actors' input extends their observation (`actor_input` in a
/// configuration; [`glide_policy_runtime::input`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InputChoice {
    /// The observation alone, as the paper.
    #[default]
    Observation,
    /// The local view and its targets and mines seen from the UAV, in its
    /// direction of flight ([`Egocentric`]; D-GLIDE only).
    Egocentric,
    /// The local view's targets, mines and teammates as sets, read by the
    /// set body (entity encoders pooled by their mean; [`SetLayout`];
    /// the shared D-GLIDE actor only).
    Entities,
}

impl InputChoice {
    /// Its name in configurations.
    pub fn name(self) -> &'static str {
        match self {
            Self::Observation => "observation",
            Self::Egocentric => "egocentric",
            Self::Entities => "entities",
        }
    }

    /// The input stage for scenario `s`'s arena.
    pub(crate) fn stage(self, s: &Scenario) -> ActorInput {
        match self {
            Self::Observation => ActorInput::Observation,
            Self::Egocentric => {
                ActorInput::Egocentric(Egocentric::for_arena(s.length_m, s.breadth_m))
            }
            Self::Entities => ActorInput::Entities(Egocentric::for_arena(s.length_m, s.breadth_m)),
        }
    }
}

/// One dense layer's place in the flat vector.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Dense {
    /// Offset of `W`.
    pub weight: usize,
    /// Offset of `b`.
    pub bias: usize,
    /// Inputs.
    pub d_in: usize,
    /// Outputs.
    pub d_out: usize,
}

/// The encoder width of the set body unless configured (`ppo.encoder_width`).
pub(crate) const DEFAULT_ENCODER_WIDTH: usize = 64;

/// The set body's part of a layout: the entity table each actor row holds
/// ([`Entities::write_table`]) and the encoders before the dense layers.
#[derive(Clone, Debug, PartialEq)]
pub struct SetLayout {
    /// Encoder width E.
    pub width: usize,
    /// Own features at the start of a row.
    pub own: usize,
    /// Per kind ([`EntityKind`] order): its encoder (weights `[w, E]`, bias `[E]`).
    pub encoders: [Dense; ENTITY_KINDS],
    /// Per kind: its slots in a row.
    pub slots: [usize; ENTITY_KINDS],
    /// Per kind: where its first slot starts in a row (each slot a presence
    /// flag and `w` values).
    pub offset: [usize; ENTITY_KINDS],
}

/// Shapes and offsets of every parameter.
#[derive(Clone, Debug, PartialEq)]
pub struct NetLayout {
    /// C-GLIDE, D-GLIDE with an actor per UAV, or D-GLIDE with one shared actor.
    pub architecture: Architecture,
    /// UAVs.
    pub num_uavs: usize,
    /// Mines (recorded in exported policy files).
    pub num_mines: usize,
    /// Targets (recorded in exported policy files).
    pub num_targets: usize,
    /// Global observation length.
    pub global_dim: usize,
    /// Local observation length.
    pub local_dim: usize,
    /// Whether observations carry the kernel's mission block.
    pub mission: bool,
    /// How an actor's input extends its observation (the policy file's input stage).
    pub input: ActorInput,
    /// Stacked actors.
    pub stacks: usize,
    /// Input width of one actor: what a batch row holds (for the set body,
    /// the entity table, not its first dense layer's input).
    pub actor_in: usize,
    /// The set body, where the input is [`InputChoice::Entities`].
    pub set: Option<SetLayout>,
    /// Output width of one actor.
    pub actor_out: usize,
    /// Hidden widths.
    pub hidden: Vec<usize>,
    /// Actor layers (weights of all stacks together).
    pub actor: Vec<Dense>,
    /// Offset of the `3N` log-stds.
    pub log_std: usize,
    /// Critic layers.
    pub critic: Vec<Dense>,
    /// Total parameters.
    pub len: usize,
}

impl NetLayout {
    /// The layout of `architecture`'s networks for a scenario, its actors
    /// reading the observation alone.
    pub fn new(s: &Scenario, architecture: Architecture, hidden: &[usize]) -> Self {
        Self::with_input(s, architecture, InputChoice::Observation, hidden)
    }

    /// The same, with the actor input `input` (for the scenario's arena).
    ///
    /// # Panics
    ///
    /// Where `input` reads a local view and `architecture` the global state
    /// (C-GLIDE with the egocentric input), which `TrainConfig::validate`
    /// refuses by name.
    pub fn with_input(
        s: &Scenario,
        architecture: Architecture,
        input: InputChoice,
        hidden: &[usize],
    ) -> Self {
        Self::with_encoders(s, architecture, input, hidden, DEFAULT_ENCODER_WIDTH)
    }

    /// The same, the set body's encoders (for [`InputChoice::Entities`])
    /// `encoder_width` wide.
    ///
    /// # Panics
    ///
    /// As [`Self::with_input`], and for the entities on any architecture but
    /// the shared D-GLIDE actor (`TrainConfig::validate` refuses both by name).
    pub(crate) fn with_encoders(
        s: &Scenario,
        architecture: Architecture,
        input: InputChoice,
        hidden: &[usize],
        encoder_width: usize,
    ) -> Self {
        assert!(
            input != InputChoice::Entities || architecture == Architecture::Shared,
            "the entities input is the shared D-GLIDE actor's"
        );
        let input = input.stage(s);
        assert!(
            input.reads(architecture.obs_layout().is_local()),
            "the {} input reads a local view; {architecture} reads the global state",
            input.name()
        );
        let n = s.num_uavs;
        let (global_dim, local_dim) = (s.global_obs_dim(), s.local_obs_dim());
        let mission = s.rules.extends_observation();
        let obs_dim = if architecture.obs_layout().is_local() {
            local_dim
        } else {
            global_dim
        };
        let stacks = architecture.actor_count(n);
        let actor_out = architecture.action_dim(n);
        let mut at = 0;
        // The set body's encoders come first in the vector.
        let set = input.is_entities().then(|| {
            let (m, t) = (s.num_mines, s.num_targets);
            let own = Entities::own_width(mission);
            let mut next = own;
            let mut slots = [0; ENTITY_KINDS];
            let mut offset = [0; ENTITY_KINDS];
            let encoders = EntityKind::ALL.map(|kind| {
                let k = kind as usize;
                let w = Entities::width(kind, mission);
                slots[k] = Entities::slots(kind, n, m, t);
                offset[k] = next;
                next += slots[k] * (1 + w);
                let d = Dense {
                    weight: at,
                    bias: at + w * encoder_width,
                    d_in: w,
                    d_out: encoder_width,
                };
                at = d.bias + encoder_width;
                d
            });
            SetLayout {
                width: encoder_width,
                own,
                encoders,
                slots,
                offset,
            }
        });
        let (actor_in, dense_in) = match &set {
            Some(set) => (
                Entities::table_width(n, s.num_mines, s.num_targets, mission),
                set.own + ENTITY_KINDS * set.width,
            ),
            None => {
                let w = architecture
                    .input_dim(obs_dim + input.extra_width(s.num_targets, s.num_mines), n);
                (w, w)
            }
        };
        let mut layers = |stacks: usize, dims: &[usize]| {
            dims.windows(2)
                .map(|w| {
                    let d = Dense {
                        weight: at,
                        bias: at + stacks * w[0] * w[1],
                        d_in: w[0],
                        d_out: w[1],
                    };
                    at = d.bias + stacks * w[1];
                    d
                })
                .collect::<Vec<_>>()
        };
        let mut actor_dims = vec![dense_in];
        actor_dims.extend_from_slice(hidden);
        actor_dims.push(actor_out);
        let actor = layers(stacks, &actor_dims);
        let mut critic_dims = vec![global_dim];
        critic_dims.extend_from_slice(hidden);
        critic_dims.push(1);
        let log_std_at = at_after(&actor, stacks);
        let mut at2 = log_std_at + 3 * n;
        let critic = critic_dims
            .windows(2)
            .map(|w| {
                let d = Dense {
                    weight: at2,
                    bias: at2 + w[0] * w[1],
                    d_in: w[0],
                    d_out: w[1],
                };
                at2 = d.bias + w[1];
                d
            })
            .collect();
        Self {
            architecture,
            num_uavs: n,
            num_mines: s.num_mines,
            num_targets: s.num_targets,
            global_dim,
            local_dim,
            mission,
            input,
            stacks,
            actor_in,
            set,
            actor_out,
            hidden: hidden.to_vec(),
            actor,
            log_std: log_std_at,
            critic,
            len: at2,
        }
    }

    /// The parameter ranges of each network: every actor (its layers and
    /// its log-stds), then the critic.
    pub fn networks(&self) -> Vec<Vec<std::ops::Range<usize>>> {
        let n3 = 3 * self.num_uavs;
        let per_stack = n3 / self.stacks;
        let mut nets: Vec<Vec<_>> = (0..self.stacks)
            .map(|s| {
                let encoders = self.set.iter().flat_map(|set| {
                    set.encoders
                        .iter()
                        .flat_map(|d| [d.weight..d.bias, d.bias..d.bias + d.d_out])
                });
                let mut r: Vec<_> = encoders
                    .chain(self.actor.iter().flat_map(|d| {
                        let w = d.weight + s * d.d_in * d.d_out;
                        let b = d.bias + s * d.d_out;
                        [w..w + d.d_in * d.d_out, b..b + d.d_out]
                    }))
                    .collect();
                let ls = self.log_std + s * per_stack;
                r.push(ls..ls + per_stack);
                r
            })
            .collect();
        nets.push(
            self.critic
                .iter()
                .flat_map(|d| {
                    [
                        d.weight..d.weight + d.d_in * d.d_out,
                        d.bias..d.bias + d.d_out,
                    ]
                })
                .collect(),
        );
        nets
    }

    /// Where the log standard deviations of the action noise lie (3 per UAV).
    pub(crate) fn log_std_range(&self) -> std::ops::Range<usize> {
        self.log_std..self.log_std + 3 * self.num_uavs
    }

    /// Multiply-adds of one actor pass over one sample (all stacks) and one critic pass.
    pub fn multiply_adds_per_sample(&self) -> (usize, usize) {
        self.multiply_adds_of(usize::MAX)
    }

    /// [`Self::multiply_adds_per_sample`] of the first layers alone (whose
    /// input gradient a backward pass skips): with the set body, its
    /// encoders (the first dense layer's input gradient is computed, for them).
    pub fn first_layer_multiply_adds_per_sample(&self) -> (usize, usize) {
        if self.set.is_some() {
            let (all, critic) = self.multiply_adds_of(1);
            let (dense, _) = self.multiply_adds_of_dense(1);
            return (all - dense, critic);
        }
        self.multiply_adds_of(1)
    }

    /// Multiply-adds per sample of each network's first `layers` layers
    /// (the set body's encoders, at every slot, counted with the first).
    fn multiply_adds_of(&self, layers: usize) -> (usize, usize) {
        let (dense, critic) = self.multiply_adds_of_dense(layers);
        let passes = if self.architecture == Architecture::Shared {
            self.num_uavs
        } else {
            self.stacks
        };
        let encoders = self.set.as_ref().map_or(0, |set| {
            (0..ENTITY_KINDS)
                .map(|k| set.slots[k] * set.encoders[k].d_in * set.width)
                .sum()
        });
        (dense + encoders * passes, critic)
    }

    /// [`Self::multiply_adds_of`] without the set body's encoders.
    fn multiply_adds_of_dense(&self, layers: usize) -> (usize, usize) {
        let sum =
            |net: &[Dense]| -> usize { net.iter().take(layers).map(|d| d.d_in * d.d_out).sum() };
        let passes = if self.architecture == Architecture::Shared {
            self.num_uavs
        } else {
            self.stacks
        };
        (sum(&self.actor) * passes, sum(&self.critic))
    }

    /// Initial parameters: orthogonal weights (gain sqrt 2 for hidden layers,
    /// 0.01 for the actor's output, 1 for the critic's), zero biases, the
    /// configured log-std. CleanRL's initialization.
    pub fn init(&self, seed: u64, init_log_std: f32) -> Vec<f32> {
        let mut p = vec![0.0f32; self.len];
        let last = self.actor.len() - 1;
        for (l, d) in self.actor.iter().enumerate() {
            let gain = if l == last {
                0.01
            } else {
                std::f64::consts::SQRT_2
            };
            for s in 0..self.stacks {
                let m = orthogonal(
                    d.d_in,
                    d.d_out,
                    gain,
                    rng::key(seed, &[1, l as u64, s as u64]),
                );
                let at = d.weight + s * d.d_in * d.d_out;
                p[at..at + m.len()].copy_from_slice(&m);
            }
        }
        for (k, d) in self
            .set
            .iter()
            .flat_map(|set| set.encoders.iter())
            .enumerate()
        {
            let m = orthogonal(
                d.d_in,
                d.d_out,
                std::f64::consts::SQRT_2,
                rng::key(seed, &[3, k as u64]),
            );
            p[d.weight..d.weight + m.len()].copy_from_slice(&m);
        }
        let log_std = self.log_std_range();
        p[log_std].fill(init_log_std);
        let last = self.critic.len() - 1;
        for (l, d) in self.critic.iter().enumerate() {
            let gain = if l == last {
                1.0
            } else {
                std::f64::consts::SQRT_2
            };
            let m = orthogonal(d.d_in, d.d_out, gain, rng::key(seed, &[2, l as u64]));
            p[d.weight..d.weight + m.len()].copy_from_slice(&m);
        }
        p
    }
}

fn at_after(layers: &[Dense], stacks: usize) -> usize {
    layers.last().map_or(0, |d| d.bias + stacks * d.d_out)
}

/// A `rows x cols` matrix (row-major) with orthonormal rows or columns, times `gain`.
fn orthogonal(rows: usize, cols: usize, gain: f64, key: u64) -> Vec<f32> {
    // Orthonormalize the shorter side's vectors (length = the longer side).
    let (k, len) = (rows.min(cols), rows.max(cols));
    let mut v: Vec<Vec<f64>> = (0..k)
        .map(|i| {
            (0..len)
                .map(|j| rng::normal(rng::key(key, &[i as u64, j as u64])))
                .collect()
        })
        .collect();
    for i in 0..k {
        for j in 0..i {
            let dot: f64 = v[i].iter().zip(&v[j]).map(|(a, b)| a * b).sum();
            let (head, tail) = v.split_at_mut(i);
            for (a, b) in tail[0].iter_mut().zip(&head[j]) {
                *a -= dot * b;
            }
        }
        let norm = v[i].iter().map(|a| a * a).sum::<f64>().sqrt().max(1e-12);
        v[i].iter_mut().for_each(|a| *a /= norm);
    }
    let mut m = vec![0.0f32; rows * cols];
    for r in 0..rows {
        for c in 0..cols {
            let x = if rows <= cols { v[r][c] } else { v[c][r] };
            m[r * cols + c] = (gain * x) as f32;
        }
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's 4/4/4 networks, counted by hand: the shared actor sees 53
    /// local values and a 4-value id, the critic 52 global values.
    #[test]
    fn multiply_adds_of_the_paper_networks() {
        let s = Scenario::paper();
        let shared = NetLayout::new(&s, Architecture::Shared, &[256, 256]);
        let actor = 4 * (57 * 256 + 256 * 256 + 256 * 3);
        let critic = 52 * 256 + 256 * 256 + 256;
        assert_eq!(shared.multiply_adds_per_sample(), (actor, critic));
        assert_eq!(
            shared.first_layer_multiply_adds_per_sample(),
            (4 * 57 * 256, 52 * 256)
        );
        let per_uav = NetLayout::new(&s, Architecture::PerUav, &[256, 256]);
        let actor = 4 * (53 * 256 + 256 * 256 + 256 * 3);
        assert_eq!(per_uav.multiply_adds_per_sample(), (actor, critic));
        let joint = NetLayout::new(&s, Architecture::Joint, &[256, 256]);
        let actor = 52 * 256 + 256 * 256 + 256 * 12;
        assert_eq!(joint.multiply_adds_per_sample(), (actor, critic));
    }

    #[test]
    fn layouts_tile_the_vector() {
        let s = Scenario::paper();
        for architecture in Architecture::ALL {
            let l = NetLayout::new(&s, architecture, &[256, 256]);
            let mut at = 0;
            for d in &l.actor {
                assert_eq!(d.weight, at);
                at = d.bias + l.stacks * d.d_out;
            }
            assert_eq!(l.log_std, at);
            at += 12;
            for d in &l.critic {
                assert_eq!(d.weight, at);
                at = d.bias + d.d_out;
            }
            assert_eq!(at, l.len);
            // The networks' ranges tile the vector too.
            let mut ranges: Vec<_> = l.networks().into_iter().flatten().collect();
            ranges.sort_by_key(|r| r.start);
            let mut at = 0;
            for r in ranges {
                assert_eq!(r.start, at);
                at = r.end;
            }
            assert_eq!(at, l.len);
        }
    }

    #[test]
    fn orthogonal_rows_are_orthonormal() {
        let m = orthogonal(4, 9, 1.0, 5);
        for i in 0..4 {
            for j in 0..4 {
                let dot: f32 = (0..9).map(|c| m[i * 9 + c] * m[j * 9 + c]).sum();
                assert!((dot - if i == j { 1.0 } else { 0.0 }).abs() < 1e-5);
            }
        }
    }
}
