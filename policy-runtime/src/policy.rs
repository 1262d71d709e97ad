//! Zero-copy views over a validated policy file, and inference.

use core::fmt;

use crate::format::{self, Architecture, FormatError, Header, NO_UAV, ObsLayout, Precision};
use crate::input::ActorInput;
use crate::isa::{self, Isa, Passes};
use crate::mlp;
use crate::set;
use crate::{BATCH_TILE, MAX_WIDTH};

/// Why an actor refuses to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InferenceError {
    /// The observation is of another kind than the policy reads.
    WrongObsLayout {
        /// What the policy reads.
        expected: ObsLayout,
        /// What was given.
        got: ObsLayout,
    },
    /// The observation (or batch) has the wrong length.
    WrongObsLength {
        /// Length needed (a multiple of the dimension for batches).
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// The output slice has the wrong length.
    WrongOutputLength {
        /// Length needed.
        expected: usize,
        /// Length given.
        got: usize,
    },
    /// An observation value is NaN or infinite.
    NonFiniteObservation {
        /// Its index in the slice.
        index: usize,
    },
    /// The file holds no actor for this UAV.
    NoActorForUav {
        /// UAV index asked for.
        uav: usize,
    },
    /// The network produced a NaN or infinite output (finite but extreme
    /// observations or weights overflowed a layer); the output slice is
    /// zeroed, no action is given.
    NonFiniteOutput {
        /// Its index in the output slice.
        index: usize,
    },
    /// The instruction set asked for (`Actor::mean_on`, `Actor::mean_batch_on`)
    /// is not on this CPU, or not compiled for this target; nothing is run,
    /// rather than the portable kernel in its place.
    UnavailableIsa {
        /// The instruction set asked for.
        isa: Isa,
    },
    /// The policy was made for another scenario than the one it is asked to
    /// fly (`Policy::check_scenario`).
    ScenarioMismatch {
        /// What differs: `"UAVs"`, `"targets"` or `"mines"`.
        what: &'static str,
        /// What the policy file records.
        policy: usize,
        /// What the scenario has.
        scenario: usize,
    },
}

impl fmt::Display for InferenceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::WrongObsLayout { expected, got } => write!(
                f,
                "the policy reads {expected:?} observations, got a {got:?} observation"
            ),
            Self::WrongObsLength { expected, got } => {
                write!(f, "observation length {got}, the policy needs {expected}")
            }
            Self::WrongOutputLength { expected, got } => {
                write!(f, "output length {got}, the policy writes {expected}")
            }
            Self::NonFiniteObservation { index } => {
                write!(f, "observation value {index} is not finite")
            }
            Self::NoActorForUav { uav } => {
                write!(f, "the policy file holds no actor for UAV {uav}")
            }
            Self::NonFiniteOutput { index } => {
                write!(
                    f,
                    "the actor's output {index} is not finite (a layer overflowed)"
                )
            }
            Self::UnavailableIsa { isa } => write!(
                f,
                "the {isa:?} instruction set is not available on this CPU (or not built for this target)"
            ),
            Self::ScenarioMismatch {
                what,
                policy,
                scenario,
            } => write!(
                f,
                "the policy was made for {policy} {what}, the scenario has {scenario}"
            ),
        }
    }
}

impl core::error::Error for InferenceError {}

/// What a scenario gives a policy's actors: its counts, and whether its
/// observations carry the kernel's mission block.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ScenarioShape {
    /// UAVs, N.
    pub num_uavs: usize,
    /// Mines, M.
    pub num_mines: usize,
    /// Targets, T.
    pub num_targets: usize,
    /// Whether observations carry the mission block (base, energy, phase).
    pub mission_block: bool,
}

/// A validated policy file, borrowing its bytes.
#[derive(Clone, Copy, Debug)]
pub struct Policy<'a> {
    bytes: &'a [u8],
    header: Header,
}

impl<'a> Policy<'a> {
    /// Validates `bytes`: header, exact length, CRC-32, every value finite.
    pub fn parse(bytes: &'a [u8]) -> Result<Self, FormatError> {
        let header = format::parse(bytes)?;
        Ok(Self { bytes, header })
    }

    /// The parsed header.
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// Whether this policy can fly `scenario`, checked in this order: the
    /// mission block (`WrongObsLayout`), N, T and M as the file records them
    /// (`ScenarioMismatch`; a version 1 file records N alone), then the
    /// observation length (`WrongObsLength`: for a version 1 file, the sum
    /// `T + M` is all that the length tells).
    pub fn check_scenario(&self, scenario: &ScenarioShape) -> Result<(), InferenceError> {
        let h = &self.header;
        let layout = h.obs_layout.with_mission(scenario.mission_block);
        if layout != h.obs_layout {
            return Err(InferenceError::WrongObsLayout {
                expected: h.obs_layout,
                got: layout,
            });
        }
        let mismatch = |what, policy, scenario| {
            (policy != scenario).then_some(InferenceError::ScenarioMismatch {
                what,
                policy,
                scenario,
            })
        };
        let counts = [
            mismatch("UAVs", h.num_uavs, scenario.num_uavs),
            h.entities
                .and_then(|c| mismatch("targets", c.targets, scenario.num_targets)),
            h.entities
                .and_then(|c| mismatch("mines", c.mines, scenario.num_mines)),
        ];
        if let Some(e) = counts.into_iter().flatten().next() {
            return Err(e);
        }
        let needed = layout.dim(scenario.num_uavs, scenario.num_mines, scenario.num_targets);
        if needed != h.obs_dim {
            return Err(InferenceError::WrongObsLength {
                expected: h.obs_dim,
                got: needed,
            });
        }
        Ok(())
    }

    /// This policy bound to `scenario`'s counts. A set body's parameters do
    /// not depend on the counts (`docs/policy-format.md`, "The set body"),
    /// so its actors are returned reading views of the scenario's N, T and
    /// M, whatever the file records; refused only for another mission block
    /// (`WrongObsLayout`) or counts no view has (N = 0 or above 254, T = 0,
    /// T or M above 255: `ScenarioMismatch` naming the first). Every other
    /// body must have been made for the scenario ([`Self::check_scenario`])
    /// and is returned as it is.
    pub fn for_scenario(&self, scenario: &ScenarioShape) -> Result<Self, InferenceError> {
        let h = &self.header;
        if !h.is_set() {
            self.check_scenario(scenario)?;
            return Ok(*self);
        }
        let layout = h.obs_layout.with_mission(scenario.mission_block);
        if layout != h.obs_layout {
            return Err(InferenceError::WrongObsLayout {
                expected: h.obs_layout,
                got: layout,
            });
        }
        let c = h.entity_counts();
        let (n, t, m) = (scenario.num_uavs, scenario.num_targets, scenario.num_mines);
        let refuse = [
            ("UAVs", h.num_uavs, n, n == 0 || n >= NO_UAV as usize),
            ("targets", c.targets, t, t == 0 || t > u8::MAX as usize),
            ("mines", c.mines, m, m > u8::MAX as usize),
        ];
        if let Some(&(what, policy, scenario, _)) = refuse.iter().find(|r| r.3) {
            return Err(InferenceError::ScenarioMismatch {
                what,
                policy,
                scenario,
            });
        }
        let mut header = *h;
        header.num_uavs = n;
        header.entities = Some(format::EntityCounts {
            targets: t,
            mines: m,
        });
        header.obs_dim = layout.dim(n, m, t);
        Ok(Self {
            bytes: self.bytes,
            header,
        })
    }

    /// How the actors relate to the UAVs.
    pub fn architecture(&self) -> Architecture {
        self.header.architecture
    }

    /// The observation the actors read.
    pub fn obs_layout(&self) -> ObsLayout {
        self.header.obs_layout
    }

    /// Its dimension.
    pub fn obs_dim(&self) -> usize {
        self.header.obs_dim
    }

    /// Action values one actor writes (3N joint, 3 otherwise).
    pub fn action_dim(&self) -> usize {
        self.header.action_dim
    }

    /// Actors in the file.
    pub fn num_actors(&self) -> usize {
        self.header.num_actors
    }

    /// Actor `index` of the file (`index < num_actors`).
    pub fn actor(&self, index: usize) -> Option<Actor<'a>> {
        if index >= self.header.num_actors {
            return None;
        }
        let h = &self.header;
        let norm_len = 4 * h.normalization_values();
        let actor_len = h.actor_bytes();
        let start = h.body_offset + norm_len + index * actor_len;
        let agent = match h.architecture {
            Architecture::Shared => Some(0),
            _ => None,
        };
        let weights = &self.bytes[start..start + actor_len];
        Some(Actor {
            header: *h,
            normalization: &self.bytes[h.body_offset..h.body_offset + norm_len],
            weights,
            values: match h.precision {
                Precision::F32 => as_values(weights),
                Precision::Int8 | Precision::Int8Act16 => None,
            },
            agent,
        })
    }

    /// The actor that flies UAV `uav`: its own for per-UAV files, the shared
    /// one with `uav`'s agent id, or the joint actor (which acts for every UAV).
    pub fn actor_for_uav(&self, uav: usize) -> Result<Actor<'a>, InferenceError> {
        let h = &self.header;
        if uav >= h.num_uavs {
            return Err(InferenceError::NoActorForUav { uav });
        }
        match h.architecture {
            Architecture::Joint => self.actor(0).ok_or(InferenceError::NoActorForUav { uav }),
            Architecture::Shared => {
                let mut a = self.actor(0).ok_or(InferenceError::NoActorForUav { uav })?;
                a.agent = Some(uav);
                Ok(a)
            }
            Architecture::PerUav => (0..h.num_actors)
                .find(|&i| h.actor_uav[i] as usize == uav && h.actor_uav[i] != NO_UAV)
                .and_then(|i| self.actor(i))
                .ok_or(InferenceError::NoActorForUav { uav }),
        }
    }
}

/// One actor network, ready to run.
#[derive(Clone, Copy, Debug)]
pub struct Actor<'a> {
    header: Header,
    normalization: &'a [u8],
    weights: &'a [u8],
    /// The same weights as `f32`s, where the file is 4-byte aligned in memory
    /// on a little-endian target (one load instruction per weight on board).
    values: Option<&'a [f32]>,
    /// For shared actors: the agent id of the one-hot input.
    agent: Option<usize>,
}

/// `bytes` as `f32` values, if they are 4-byte aligned and the target is
/// little-endian (the file's byte order).
fn as_values(bytes: &[u8]) -> Option<&[f32]> {
    if cfg!(target_endian = "little") {
        bytemuck::try_cast_slice(bytes).ok()
    } else {
        None
    }
}

fn le(b: &[u8], i: usize) -> f32 {
    f32::from_le_bytes([b[4 * i], b[4 * i + 1], b[4 * i + 2], b[4 * i + 3]])
}

/// `Ok` where this CPU can run `isa`, else [`InferenceError::UnavailableIsa`].
fn check_isa(isa: Isa) -> Result<(), InferenceError> {
    if isa.available() {
        Ok(())
    } else {
        Err(InferenceError::UnavailableIsa { isa })
    }
}

/// What an exporter reads of an actor: its layers' f32 values, its input
/// normalization and its one-hot id, as the forward pass uses them.
impl<'a> Actor<'a> {
    /// The file's header (sizes, activation, architecture).
    pub fn header(&self) -> &Header {
        &self.header
    }

    /// Layer `l`'s weights (`d_in x d_out`, row-major: `y = x W + b`) and
    /// bias (`d_out`) as f32 values in the file's order; `None` past the last
    /// layer or for int8 weights (whose values the pass computes otherwise).
    pub fn layer_f32(&self, l: usize) -> Option<(Vec32<'a>, Vec32<'a>)> {
        if l > self.header.num_hidden || self.header.precision != Precision::F32 {
            return None;
        }
        let weights: &'a [u8] = self.weights;
        let (at, d_in, d_out) = (
            self.layer_at(l),
            self.header.layer_in(l),
            self.header.layer_out(l),
        );
        Some((
            Vec32(&weights[at..at + 4 * d_in * d_out]),
            Vec32(&weights[at + 4 * d_in * d_out..at + 4 * (d_in + 1) * d_out]),
        ))
    }

    /// The observation normalization `(mean, inverse std, clip)` of input
    /// `i`: `x = clamp((obs - mean) * inv_std, -clip, clip)`, a clip of 0
    /// meaning none; `None` without normalization or past the observation.
    pub fn normalization(&self, i: usize) -> Option<(f32, f32, f32)> {
        let d = self.header.obs_dim;
        (!self.normalization.is_empty() && i < d).then(|| {
            (
                le(self.normalization, i),
                le(self.normalization, d + i),
                le(self.normalization, 2 * d),
            )
        })
    }

    /// The shared actor's agent id (its one-hot input after the
    /// observation), `None` for the other architectures and for the set
    /// body (whose UAVs are interchangeable: no id in its input).
    pub fn agent(&self) -> Option<usize> {
        self.agent.filter(|_| !self.header.is_set())
    }
}

/// Little-endian f32 values in a policy file, read one at a time.
#[derive(Clone, Copy, Debug)]
pub struct Vec32<'a>(&'a [u8]);

impl Vec32<'_> {
    /// How many values.
    pub fn len(&self) -> usize {
        self.0.len() / 4
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Value `i` (panics past the end, as indexing does).
    pub fn get(&self, i: usize) -> f32 {
        le(self.0, i)
    }
}

/// What [`isa`] dispatches: the actor's passes at the block sizes it picks.
impl Passes for Actor<'_> {
    #[inline(always)]
    fn forward<const BLOCK: usize, const INT8_BLOCK: usize>(&self, obs: &[f32], out: &mut [f32]) {
        Actor::forward::<BLOCK, INT8_BLOCK>(self, obs, out);
    }

    #[inline(always)]
    fn forward_batch<const BLOCK: usize, const TILE_BLOCK: usize>(
        &self,
        obs: &[f32],
        out: &mut [f32],
    ) {
        Actor::forward_batch::<BLOCK, TILE_BLOCK>(self, obs, out);
    }
}

impl Actor<'_> {
    /// Observation dimension it reads.
    pub fn obs_dim(&self) -> usize {
        self.header.obs_dim
    }

    /// Action values it writes.
    pub fn action_dim(&self) -> usize {
        self.header.action_dim
    }

    /// Multiply-adds of one forward pass (FLOPs are twice this); for the
    /// set body, with every entity slot of the file's counts present.
    pub fn multiply_adds(&self) -> usize {
        let h = &self.header;
        let dense: usize = (0..=h.num_hidden)
            .map(|l| h.layer_in(l) * h.layer_out(l))
            .sum();
        if !h.is_set() {
            return dense;
        }
        let c = h.entity_counts();
        let encoders: usize = crate::input::EntityKind::ALL
            .into_iter()
            .map(|k| {
                let slots = crate::input::Entities::slots(k, h.num_uavs, c.mines, c.targets);
                slots * h.encoder_in(k) * h.encoder_width
            })
            .sum();
        dense + encoders
    }

    fn check(
        &self,
        layout: ObsLayout,
        obs: &[f32],
        out: &[f32],
        batch: Option<usize>,
    ) -> Result<(), InferenceError> {
        let h = &self.header;
        if layout != h.obs_layout {
            return Err(InferenceError::WrongObsLayout {
                expected: h.obs_layout,
                got: layout,
            });
        }
        let n = batch.unwrap_or(1);
        if obs.len() != n * h.obs_dim || (batch.is_none() && obs.len() != h.obs_dim) {
            return Err(InferenceError::WrongObsLength {
                expected: n * h.obs_dim,
                got: obs.len(),
            });
        }
        if out.len() != n * h.action_dim {
            return Err(InferenceError::WrongOutputLength {
                expected: n * h.action_dim,
                got: out.len(),
            });
        }
        if let Some(index) = obs.iter().position(|v| !v.is_finite()) {
            return Err(InferenceError::NonFiniteObservation { index });
        }
        Ok(())
    }

    /// Writes the actor input for `obs` into `x`: normalized observation, then
    /// the input stage's features and the one-hot agent id for shared actors
    /// ([`crate::input`], which the trainer's batches use too).
    #[inline(always)]
    fn input(&self, obs: &[f32], x: &mut [f32]) {
        let h = &self.header;
        if let (true, ActorInput::Entities(scales)) = (h.is_set(), h.input) {
            let c = h.entity_counts();
            let mission = h.obs_layout.has_mission();
            let encoders = set::Encoders::new(mission, h.encoder_width, h.activation);
            let x = &mut x[..h.input_dim()];
            match self.values {
                Some(v) => encoders
                    .write_input(v, &scales, obs, h.num_uavs, c.mines, c.targets, mission, x),
                None => encoders.write_input(
                    self.weights,
                    &scales,
                    obs,
                    h.num_uavs,
                    c.mines,
                    c.targets,
                    mission,
                    x,
                ),
            }
            return;
        }
        let d = h.obs_dim;
        if self.normalization.is_empty() {
            x[..d].copy_from_slice(obs);
        } else {
            let clip = le(self.normalization, 2 * d);
            for (i, (xi, &o)) in x[..d].iter_mut().zip(obs).enumerate() {
                let v = (o - le(self.normalization, i)) * le(self.normalization, d + i);
                // clip is finite and not negative: checked by `Policy::parse`.
                *xi = if clip > 0.0 { v.clamp(-clip, clip) } else { v };
            }
        }
        // The counts only matter to a stage that reads the entities.
        let (targets, mines) = match h.input {
            ActorInput::Observation => (0, 0),
            _ => {
                let c = h.entity_counts();
                (c.targets, c.mines)
            }
        };
        let agent = self.agent.map(|uav| (uav, h.num_uavs));
        h.input
            .write_rest(obs, targets, mines, agent, &mut x[..h.input_dim()]);
    }

    /// Writes the actor's input for the observation `obs` into `x`, as its
    /// forward pass builds it: the observation (normalized where the file
    /// says so), its input stage's features, the shared actor's one-hot id
    /// ([`crate::input`]). `x` must be [`Header::input_dim`] long.
    pub fn write_input(&self, obs: &[f32], x: &mut [f32]) -> Result<(), InferenceError> {
        let h = &self.header;
        if obs.len() != h.obs_dim {
            return Err(InferenceError::WrongObsLength {
                expected: h.obs_dim,
                got: obs.len(),
            });
        }
        if x.len() != h.input_dim() {
            return Err(InferenceError::WrongOutputLength {
                expected: h.input_dim(),
                got: x.len(),
            });
        }
        self.input(obs, x);
        Ok(())
    }

    /// Byte offset of layer `l` within the actor block (after the set
    /// body's encoders).
    #[inline(always)]
    fn layer_at(&self, l: usize) -> usize {
        self.header.encoder_bytes() + (0..l).map(|k| self.header.layer_bytes(k)).sum::<usize>()
    }

    /// Byte ranges of layer `l`'s f32 weights and bias within the actor block.
    #[inline(always)]
    fn layer(&self, l: usize) -> (&[u8], &[u8]) {
        let (at, d_in, d_out) = (
            self.layer_at(l),
            self.header.layer_in(l),
            self.header.layer_out(l),
        );
        let w = &self.weights[at..at + 4 * d_in * d_out];
        let b = &self.weights[at + 4 * d_in * d_out..at + 4 * (d_in + 1) * d_out];
        (w, b)
    }

    /// Layer `l`'s f32 weights and bias as values of `values`.
    #[inline(always)]
    fn layer_values<'v>(&self, values: &'v [f32], l: usize) -> (&'v [f32], &'v [f32]) {
        let (at, d_in, d_out) = (
            self.layer_at(l) / 4,
            self.header.layer_in(l),
            self.header.layer_out(l),
        );
        (
            &values[at..at + d_in * d_out],
            &values[at + d_in * d_out..at + (d_in + 1) * d_out],
        )
    }

    /// Layer `l`'s int8 weights, and its scales with its f32 bias.
    #[inline(always)]
    fn layer_int8(&self, l: usize) -> (mlp::Int8<'_>, mlp::Int8Bias<'_>) {
        let (at, d_in, d_out) = (
            self.layer_at(l),
            self.header.layer_in(l),
            self.header.layer_out(l),
        );
        let padded = (d_in * d_out).next_multiple_of(4);
        let q = &self.weights[at..at + d_in * d_out];
        let scales = &self.weights[at + padded..at + padded + 4 * d_out];
        let b = &self.weights[at + padded + 4 * d_out..at + padded + 8 * d_out];
        (mlp::Int8 { q }, mlp::Int8Bias { scales, bias: b })
    }

    /// Layer `l` of an int8 file with int16 activations.
    #[inline(always)]
    fn layer_act16(&self, l: usize) -> mlp::Act16<'_> {
        let (at, d_in, d_out) = (
            self.layer_at(l),
            self.header.layer_in(l),
            self.header.layer_out(l),
        );
        let row = Precision::act16_row(d_in);
        let q = &self.weights[at..at + row * d_out];
        let scales = &self.weights[at + row * d_out..at + row * d_out + 4 * d_out];
        let b = &self.weights[at + row * d_out + 4 * d_out..at + row * d_out + 8 * d_out];
        mlp::Act16 {
            q,
            row,
            out: mlp::Int8Bias { scales, bias: b },
        }
    }

    /// One forward pass of an int8 file with int16 activations (every
    /// instruction set the same code: integer sums are exact). The layers
    /// ping-pong between two buffers by reference (swapping the arrays
    /// themselves would copy 4 KiB a layer).
    #[inline(always)]
    fn forward_act16(&self, obs: &[f32], out: &mut [f32]) {
        let h = &self.header;
        let (mut a, mut b) = ([0.0f32; MAX_WIDTH], [0.0f32; MAX_WIDTH]);
        let mut words = [0u32; MAX_WIDTH / 2];
        let (mut x, mut y) = (&mut a, &mut b);
        self.input(obs, x);
        let mut width = h.input_dim();
        for l in 0..=h.num_hidden {
            let d_out = h.layer_out(l);
            mlp::dense_act16(
                &x[..width],
                self.layer_act16(l),
                &mut words,
                &mut y[..d_out],
            );
            if l < h.num_hidden {
                mlp::activate(&mut y[..d_out], h.activation);
            }
            core::mem::swap(&mut x, &mut y);
            width = d_out;
        }
        out.copy_from_slice(&x[..width]);
    }

    /// The Gaussian means for one observation of kind `layout`, on the best
    /// instruction set of this machine ([`Isa::detect`]). Every mean is
    /// finite, or the call returns [`InferenceError::NonFiniteOutput`] with
    /// `out` zeroed.
    pub fn mean(
        &self,
        layout: ObsLayout,
        obs: &[f32],
        out: &mut [f32],
    ) -> Result<(), InferenceError> {
        self.mean_on(Isa::detect(), layout, obs, out)
    }

    /// [`Actor::mean`] on a chosen instruction set: the same bits on every
    /// one. An instruction set this CPU lacks is refused
    /// ([`InferenceError::UnavailableIsa`]), never replaced by another.
    pub fn mean_on(
        &self,
        isa: Isa,
        layout: ObsLayout,
        obs: &[f32],
        out: &mut [f32],
    ) -> Result<(), InferenceError> {
        check_isa(isa)?;
        self.check(layout, obs, out, None)?;
        isa::forward(isa, self, obs, out);
        all_finite(out)
    }

    /// One forward pass, inputs checked, `BLOCK` outputs accumulated at once.
    #[inline(always)]
    pub(crate) fn forward<const BLOCK: usize, const INT8_BLOCK: usize>(
        &self,
        obs: &[f32],
        out: &mut [f32],
    ) {
        match (self.header.precision, self.values) {
            (Precision::Int8, _) => {
                self.forward_on::<INT8_BLOCK, _, _>(|l| self.layer_int8(l), obs, out)
            }
            (Precision::Int8Act16, _) => self.forward_act16(obs, out),
            (Precision::F32, Some(v)) => {
                self.forward_on::<BLOCK, _, _>(|l| self.layer_values(v, l), obs, out)
            }
            (Precision::F32, None) => self.forward_on::<BLOCK, _, _>(|l| self.layer(l), obs, out),
        }
    }

    #[inline(always)]
    fn forward_on<const BLOCK: usize, V: mlp::Weights, B: mlp::Bias>(
        &self,
        layer: impl Fn(usize) -> (V, B),
        obs: &[f32],
        out: &mut [f32],
    ) {
        let h = &self.header;
        let (mut a, mut b) = ([0.0f32; MAX_WIDTH], [0.0f32; MAX_WIDTH]);
        // The layers ping-pong between the buffers by reference (swapping
        // the arrays themselves would copy 4 KiB a layer).
        let (mut x, mut y) = (&mut a, &mut b);
        self.input(obs, x);
        let mut width = h.input_dim();
        for l in 0..=h.num_hidden {
            let (w, bias) = layer(l);
            let d_out = h.layer_out(l);
            mlp::dense::<BLOCK, V, B>(&x[..width], w, bias, &mut y[..d_out]);
            if l < h.num_hidden {
                mlp::activate(&mut y[..d_out], h.activation);
            }
            core::mem::swap(&mut x, &mut y);
            width = d_out;
        }
        out.copy_from_slice(&x[..width]);
    }

    /// The deterministic action for one observation: the mean clipped to
    /// [-1, 1]. Every value written is finite and in [-1, 1], or the call
    /// returns an error (a NaN is never clipped into an action).
    pub fn act(
        &self,
        layout: ObsLayout,
        obs: &[f32],
        out: &mut [f32],
    ) -> Result<(), InferenceError> {
        self.mean(layout, obs, out)?;
        clip_unit(out);
        Ok(())
    }

    /// Means for a batch of observations laid end to end (`obs.len()` a
    /// multiple of the dimension), in tiles of [`BATCH_TILE`] sharing each
    /// weight load. Bit-identical to [`Actor::mean`] on each observation;
    /// one non-finite output fails the batch (`out` zeroed).
    pub fn mean_batch(
        &self,
        layout: ObsLayout,
        obs: &[f32],
        out: &mut [f32],
    ) -> Result<(), InferenceError> {
        self.mean_batch_on(Isa::detect(), layout, obs, out)
    }

    /// [`Actor::mean_batch`] on a chosen instruction set; one this CPU
    /// lacks is refused, as by [`Actor::mean_on`].
    pub fn mean_batch_on(
        &self,
        isa: Isa,
        layout: ObsLayout,
        obs: &[f32],
        out: &mut [f32],
    ) -> Result<(), InferenceError> {
        check_isa(isa)?;
        let h = &self.header;
        let batch = obs.len() / h.obs_dim;
        self.check(layout, obs, out, Some(batch))?;
        isa::forward_batch(isa, self, obs, out);
        all_finite(out)
    }

    /// Forward passes of a batch, inputs checked: tiles of [`BATCH_TILE`]
    /// share weight loads; a last partial tile of 2 or more runs as a tile
    /// padded with copies of its last input (weights loaded once, the padding's
    /// outputs dropped); a single leftover runs alone.
    #[inline(always)]
    pub(crate) fn forward_batch<const BLOCK: usize, const TILE_BLOCK: usize>(
        &self,
        obs: &[f32],
        out: &mut [f32],
    ) {
        match self.header.precision {
            Precision::F32 => {
                self.forward_batch_on::<BLOCK, TILE_BLOCK, _, _>(|l| self.layer(l), obs, out)
            }
            Precision::Int8 => {
                self.forward_batch_on::<BLOCK, TILE_BLOCK, _, _>(|l| self.layer_int8(l), obs, out)
            }
            // One observation at a time: a flight-controller format, whose
            // batch is the sum of its single passes.
            Precision::Int8Act16 => {
                let (d, da) = (self.header.obs_dim, self.header.action_dim);
                for (o, y) in obs.chunks_exact(d).zip(out.chunks_exact_mut(da)) {
                    self.forward_act16(o, y);
                }
            }
        }
    }

    #[inline(always)]
    fn forward_batch_on<
        const BLOCK: usize,
        const TILE_BLOCK: usize,
        V: mlp::Weights,
        B: mlp::Bias,
    >(
        &self,
        layer: impl Fn(usize) -> (V, B),
        obs: &[f32],
        out: &mut [f32],
    ) {
        let h = &self.header;
        let (d, da) = (h.obs_dim, h.action_dim);
        let mut a = [[0.0f32; MAX_WIDTH]; BATCH_TILE];
        let mut b = [[0.0f32; MAX_WIDTH]; BATCH_TILE];
        // By reference, as in `forward_on` (the arrays are 8 KiB each).
        let (mut x, mut y) = (&mut a, &mut b);
        for (obs_tile, out_tile) in obs
            .chunks(BATCH_TILE * d)
            .zip(out.chunks_mut(BATCH_TILE * da))
        {
            let live = obs_tile.len() / d;
            if live == 1 {
                self.forward::<BLOCK, BLOCK>(obs_tile, out_tile);
                continue;
            }
            for (t, row) in x.iter_mut().enumerate() {
                let at = t.min(live - 1) * d;
                self.input(&obs_tile[at..at + d], row);
            }
            let mut width = h.input_dim();
            for l in 0..=h.num_hidden {
                let (w, bias) = layer(l);
                let d_out = h.layer_out(l);
                mlp::dense_tile::<MAX_WIDTH, TILE_BLOCK, V, B>(x, width, w, bias, y, d_out);
                if l < h.num_hidden {
                    for row in y.iter_mut() {
                        mlp::activate(&mut row[..d_out], h.activation);
                    }
                }
                core::mem::swap(&mut x, &mut y);
                width = d_out;
            }
            for (t, o) in out_tile.chunks_exact_mut(da).enumerate() {
                o.copy_from_slice(&x[t][..width]);
            }
        }
    }

    /// Deterministic actions for a batch: [`Actor::mean_batch`] clipped to
    /// [-1, 1]; every value finite and in [-1, 1], or an error for the batch.
    pub fn act_batch(
        &self,
        layout: ObsLayout,
        obs: &[f32],
        out: &mut [f32],
    ) -> Result<(), InferenceError> {
        self.mean_batch(layout, obs, out)?;
        clip_unit(out);
        Ok(())
    }
}

/// Ok if every output is finite; else zeroes them all (no half-valid
/// action survives) and names the first bad one.
fn all_finite(out: &mut [f32]) -> Result<(), InferenceError> {
    match out.iter().position(|v| !v.is_finite()) {
        None => Ok(()),
        Some(index) => {
            out.fill(0.0);
            Err(InferenceError::NonFiniteOutput { index })
        }
    }
}

fn clip_unit(v: &mut [f32]) {
    for x in v {
        *x = x.clamp(-1.0, 1.0);
    }
}
