//! The policy file: versioned, little-endian, CRC-32-protected.
//!
//! ```text
//! offset  size      field
//! 0       4         magic "GLPF"
//! 4       2         format version (3; written only for an input stage other than 1,
//!                   so a plain MLP is still a version 2 file; versions 1 and 2 are read)
//! 6       1         architecture: 1 joint, 2 per-UAV, 3 shared
//! 7       1         activation of the hidden layers: 1 ReLU, 2 tanh
//! 8       2         observation layout id: 1 global state, 2 D-GLIDE local view,
//!                   3 and 4 the same with the kernel's mission block
//! 10      2         observation dimension
//! 12      1         number of UAVs N of the scenario
//! 13      1         number of actors A in this file
//! 14      1         number of hidden layers H (1..=4)
//! 15      1         flags: bit 0 observation normalization present, bit 1 int8 weights,
//!                   bit 2 int8 weights with int16 activations (not with bit 1)
//! 16      2 H       hidden layer widths
//! ..      2         action dimension per actor (3N joint, 3 otherwise)
//! ..      4         action scale: m/s^2 that a normalized action of 1 means (f32)
//! ..      A         UAV index of each actor (255 for joint and shared actors)
//! ..      1         version 2 and 3: T, targets of the scenario (>= 1)
//! ..      1         version 2 and 3: M, mines of the scenario
//! ..      1         version 3 only: input stage (1 the observation, 2 egocentric,
//!                   3 entities; `input.rs`)
//! ..      1         version 3 only: body (1 dense layers of the widths above, 2 the set
//!                   body: entity encoders, their mean, then the dense layers)
//! ..      1         version 3 only: P, the input stage's f32 parameters
//! ..      2         body 2 only: E, the width of each entity encoder
//! ..      pad       zero bytes up to a multiple of 4
//! ..      4 P       version 3 only: the input stage's parameters (f32)
//! [normalization: obs_dim f32 mean, obs_dim f32 inverse std, f32 clip (0: none)]
//! body 2, per actor, before its layers: one encoder per entity kind (targets, mines,
//!                   teammates), each f32 weights w_k x E (row-major) and bias E f32
//! per actor, per layer, f32 weights: weights d_in x d_out f32 (row-major, y = x W + b), bias d_out f32
//! per actor, per layer, int8 weights: weights d_in x d_out i8 (row-major), zero bytes up to
//!                   a multiple of 4, one f32 scale per output, bias d_out f32;
//!                   y[j] = b[j] + s[j] * (x q)[j], the sum from 0 in input order
//! per actor, per layer, int8 weights with int16 activations: weights d_out rows of d_in i8
//!                   (output-major: row j holds q[0][j], q[1][j], ...), each row zero-padded
//!                   to a multiple of 4, one f32 scale per output, bias d_out f32; the input
//!                   quantized to i16 with a step t, y[j] = b[j] + (s[j] * t) * f32(sum of
//!                   the integer products) (docs/policy-format.md)
//! end-4   4         CRC-32 (IEEE 802.3, zlib's crc32) of every byte before it
//! ```
//!
//! The actor input is the observation, then its input stage's features
//! (none for stage 1), then for the shared architecture a one-hot agent id of
//! N values ([`crate::input`]). The set body's (shared actors, f32, no
//! normalization, stage 3 only) is the entities' own features, then per kind
//! the mean over its present entities of `act(row W_k + b_k)` (`act` the hidden
//! activation; 0 where none is present): `own + 3E` values, whatever the
//! counts (`crate::set`).

use core::fmt;

use crc::{CRC_32_ISO_HDLC, Crc};

use crate::input::{ActorInput, ENTITY_KINDS, Entities, EntityKind, MAX_INPUT_PARAMS};
use crate::{MAX_ACTORS, MAX_HIDDEN_LAYERS, MAX_WIDTH};

pub(crate) const CRC32: Crc<u32> = Crc::<u32>::new(&CRC_32_ISO_HDLC);
/// The magic bytes that start a policy file.
pub const MAGIC: [u8; 4] = *b"GLPF";
/// The newest format version this code reads and writes (version 3 adds the
/// network's input stage and body; a network that version 2 can describe is
/// written as version 2, so that older readers still load it).
pub const VERSION: u16 = 3;
/// The version of a file whose input is the observation alone: the layout
/// that flight software built before version 3 reads.
pub const PLAIN_VERSION: u16 = 2;
/// Body code: dense layers of the header's widths.
pub const DENSE_BODY: u8 = 1;
/// Body code: the set body, entity encoders pooled by their mean, then the
/// dense layers (`crate::set`).
pub const SET_BODY: u8 = 2;
/// The oldest format version this code reads: version 1 files lack the
/// scenario's target and mine counts (their sum alone follows from the
/// observation dimension).
pub const OLDEST_VERSION: u16 = 1;
/// The actor index byte of joint and shared actors.
pub const NO_UAV: u8 = 255;

/// How a file stores its layers' weights (biases and normalization are f32).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Precision {
    /// Every weight an f32.
    F32,
    /// Every weight an i8; an output is its bias plus its f32 scale times
    /// the sum of `x[i] * q[i][j]`. A quarter of the weight bytes.
    Int8,
    /// Every weight an i8, stored output-major, and each layer's input
    /// quantized to i16 by its largest magnitude: the sums are exact 32-bit
    /// integer sums (two multiply-adds per instruction on a Cortex-M4's DSP
    /// extension). The weights and scales of [`Precision::Int8`], stored in
    /// another order.
    Int8Act16,
}

impl Precision {
    /// Bytes one stored row of `d_in` int8 weights takes in an
    /// [`Precision::Int8Act16`] layer (rows padded to 4-byte words).
    pub fn act16_row(d_in: usize) -> usize {
        d_in.next_multiple_of(4)
    }
}

/// How the actors of a file relate to the UAVs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Architecture {
    /// C-GLIDE: one actor over the global state, producing every UAV's action (3N).
    Joint = 1,
    /// D-GLIDE: one actor per UAV over its local view, producing its action (3).
    PerUav = 2,
    /// D-GLIDE: one actor shared by all UAVs, with a one-hot agent id appended to the input.
    Shared = 3,
}

impl Architecture {
    /// Every architecture, in file-code order.
    pub const ALL: [Architecture; 3] = [Self::Joint, Self::PerUav, Self::Shared];

    /// The name configs, the command line and reports use: `cglide`,
    /// `dglide` or `dglide-shared`.
    pub const fn name(self) -> &'static str {
        match self {
            Self::Joint => "cglide",
            Self::PerUav => "dglide",
            Self::Shared => "dglide-shared",
        }
    }

    /// The architecture called `name` (see [`Architecture::name`]).
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|a| a.name() == name)
    }

    /// The observation its actors read: the global state for C-GLIDE, the
    /// local view for both D-GLIDE architectures.
    pub const fn obs_layout(self) -> ObsLayout {
        match self {
            Self::Joint => ObsLayout::Global,
            Self::PerUav | Self::Shared => ObsLayout::LocalView,
        }
    }

    /// [`Architecture::obs_layout`], with the kernel's mission block when
    /// `mission` (the scenario's rules extend observations).
    pub const fn obs_layout_for(self, mission: bool) -> ObsLayout {
        self.obs_layout().with_mission(mission)
    }

    /// True for D-GLIDE: each UAV computes its own action from its local view.
    pub const fn is_decentralized(self) -> bool {
        !matches!(self, Self::Joint)
    }

    /// Actors a fleet of `num_uavs` needs: one per UAV for `PerUav`, else one.
    pub const fn actor_count(self, num_uavs: usize) -> usize {
        match self {
            Self::PerUav => num_uavs,
            Self::Joint | Self::Shared => 1,
        }
    }

    /// Outputs of one actor: every UAV's 3 acceleration components for
    /// C-GLIDE, one UAV's 3 otherwise.
    pub const fn action_dim(self, num_uavs: usize) -> usize {
        match self {
            Self::Joint => 3 * num_uavs,
            Self::PerUav | Self::Shared => 3,
        }
    }

    /// Inputs of one actor: the observation, plus the one-hot UAV id of the
    /// shared actor.
    pub const fn input_dim(self, obs_dim: usize, num_uavs: usize) -> usize {
        match self {
            Self::Shared => obs_dim + num_uavs,
            Self::Joint | Self::PerUav => obs_dim,
        }
    }
}

impl fmt::Display for Architecture {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Non-linearity of the hidden layers (the output layer is linear).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Activation {
    /// `max(x, 0)`.
    Relu = 1,
    /// `tanh(x)` (libm's `tanhf`).
    Tanh = 2,
}

/// Which observation an actor reads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ObsLayout {
    /// The kernel's global observation (`3T + 3M + 7N`).
    Global = 1,
    /// The kernel's D-GLIDE local view (`3T + 3M + 7N + 1`).
    LocalView = 2,
    /// The global observation with the mission block (`3T + 3M + 12N + 1`:
    /// base-relative position, energy and landed flag per UAV, the phase).
    GlobalMission = 3,
    /// The local view with the mission block (`3T + 3M + 12N + 2`).
    LocalViewMission = 4,
}

impl ObsLayout {
    /// Whether it is a D-GLIDE local view (with or without the mission block).
    pub const fn is_local(self) -> bool {
        matches!(self, Self::LocalView | Self::LocalViewMission)
    }

    /// Whether it carries the mission block.
    pub const fn has_mission(self) -> bool {
        matches!(self, Self::GlobalMission | Self::LocalViewMission)
    }

    /// The same view, with the mission block or without.
    pub const fn with_mission(self, mission: bool) -> Self {
        match (self.is_local(), mission) {
            (false, false) => Self::Global,
            (true, false) => Self::LocalView,
            (false, true) => Self::GlobalMission,
            (true, true) => Self::LocalViewMission,
        }
    }

    /// Its length for a scenario of `uavs` UAVs, `mines` mines and `targets` targets.
    pub const fn dim(self, uavs: usize, mines: usize, targets: usize) -> usize {
        3 * targets + 3 * mines + self.uav_part(uavs)
    }

    /// `T + M` of an observation of `obs_dim` values over `uavs` UAVs, if this
    /// layout can have that length (with at least one target).
    pub const fn entity_count(self, obs_dim: usize, uavs: usize) -> Option<usize> {
        match obs_dim.checked_sub(self.uav_part(uavs)) {
            Some(d) if d >= 3 && d.is_multiple_of(3) => Some(d / 3),
            _ => None,
        }
    }

    /// Values beyond the entities' `3T + 3M`: the UAVs' and the fixed ones.
    const fn uav_part(self, uavs: usize) -> usize {
        let (per_uav, fixed) = self.extra();
        (7 + per_uav) * uavs + fixed
    }

    /// Values beyond the entities' `3T + 3M` and `7N`: `(per UAV, fixed)`.
    const fn extra(self) -> (usize, usize) {
        match self {
            Self::Global => (0, 0),
            Self::LocalView => (0, 1),
            Self::GlobalMission => (5, 1),
            Self::LocalViewMission => (5, 2),
        }
    }
}

/// Why bytes are not a policy file.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FormatError {
    /// Fewer bytes than the header or the declared sizes need.
    Truncated {
        /// Bytes needed.
        needed: usize,
        /// Bytes given.
        got: usize,
    },
    /// More bytes than the declared sizes account for.
    SizeMismatch {
        /// Bytes the header declares.
        declared: usize,
        /// Bytes given.
        got: usize,
    },
    /// The file does not start with "GLPF".
    BadMagic,
    /// A format version this code does not read.
    UnsupportedVersion {
        /// Version found.
        found: u16,
    },
    /// Unknown architecture byte.
    BadArchitecture {
        /// Byte found.
        found: u8,
    },
    /// Unknown activation byte.
    BadActivation {
        /// Byte found.
        found: u8,
    },
    /// Unknown observation layout id.
    BadObsLayout {
        /// Id found.
        found: u16,
    },
    /// Unknown input stage code (version 3).
    BadInputStage {
        /// Code found.
        found: u8,
    },
    /// Unknown body code (version 3).
    BadBody {
        /// Code found.
        found: u8,
    },
    /// A field that must be positive is zero, or a count is inconsistent.
    BadField {
        /// Which field.
        field: &'static str,
    },
    /// A layer is wider than [`MAX_WIDTH`] (the input counts as layer 0).
    LayerTooWide {
        /// Layer index, 0 for the input.
        layer: usize,
        /// Its width.
        width: usize,
        /// The limit.
        max: usize,
    },
    /// More hidden layers than [`MAX_HIDDEN_LAYERS`] or more actors than [`MAX_ACTORS`].
    TooMany {
        /// What.
        field: &'static str,
        /// Count found.
        count: usize,
        /// The limit.
        max: usize,
    },
    /// A weight, bias or normalization value is NaN or infinite.
    NonFiniteWeight {
        /// Byte offset of the value in the file.
        offset: usize,
    },
    /// The CRC-32 does not match the bytes.
    Checksum {
        /// CRC stored in the file.
        stored: u32,
        /// CRC of the bytes.
        computed: u32,
    },
}

impl fmt::Display for FormatError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::Truncated { needed, got } => {
                write!(f, "policy file truncated: needs {needed} bytes, has {got}")
            }
            Self::SizeMismatch { declared, got } => write!(
                f,
                "policy file size mismatch: the header declares {declared} bytes, the file has {got}"
            ),
            Self::BadMagic => f.write_str("not a glide policy file (bad magic)"),
            Self::UnsupportedVersion { found } => write!(
                f,
                "policy format version {found} is not supported (this build reads {OLDEST_VERSION} to {VERSION})"
            ),
            Self::BadArchitecture { found } => write!(f, "unknown architecture {found}"),
            Self::BadActivation { found } => write!(f, "unknown activation {found}"),
            Self::BadObsLayout { found } => write!(f, "unknown observation layout {found}"),
            Self::BadInputStage { found } => write!(
                f,
                "unknown input stage {found} (this build reads 1 observation, 2 egocentric, 3 entities)"
            ),
            Self::BadBody { found } => {
                write!(
                    f,
                    "unknown network body {found} (this build reads 1 dense, 2 set)"
                )
            }
            Self::BadField { field } => write!(f, "invalid header field {field}"),
            Self::LayerTooWide { layer, width, max } => {
                write!(
                    f,
                    "layer {layer} is {width} wide, more than the runtime's {max}"
                )
            }
            Self::TooMany { field, count, max } => {
                write!(f, "{count} {field}, more than the runtime's {max}")
            }
            Self::NonFiniteWeight { offset } => {
                write!(f, "non-finite value at byte {offset} of the policy file")
            }
            Self::Checksum { stored, computed } => write!(
                f,
                "policy file checksum mismatch: stored {stored:#010x}, computed {computed:#010x}"
            ),
        }
    }
}

impl core::error::Error for FormatError {}

/// The scenario's entity counts a version 2 file records: with N and the
/// observation layout, what an actor's input was laid out for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct EntityCounts {
    /// Targets, T (>= 1).
    pub targets: usize,
    /// Mines, M.
    pub mines: usize,
}

/// The header of a policy file, validated.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Header {
    /// The format version of the file (1 or 2).
    pub version: u16,
    /// How actors relate to UAVs.
    pub architecture: Architecture,
    /// Hidden-layer non-linearity.
    pub activation: Activation,
    /// Observation the actors read.
    pub obs_layout: ObsLayout,
    /// Its dimension.
    pub obs_dim: usize,
    /// UAVs of the scenario.
    pub num_uavs: usize,
    /// Targets and mines of the scenario (versions 2 and 3; `None` in a version 1 file).
    pub entities: Option<EntityCounts>,
    /// How the actor input extends the observation (version 3; else
    /// [`ActorInput::Observation`]).
    pub input: ActorInput,
    /// Width of every actor's input ([`Header::input_dim`]), worked out once
    /// by the parser: the inference reads it per layer.
    pub input_width: usize,
    /// Actors in the file.
    pub num_actors: usize,
    /// Hidden layers.
    pub num_hidden: usize,
    /// Their widths.
    pub hidden: [usize; MAX_HIDDEN_LAYERS],
    /// Action values per actor.
    pub action_dim: usize,
    /// m/s^2 that a normalized action of 1 means.
    pub action_scale: f32,
    /// UAV index of each actor ([`NO_UAV`] for joint and shared).
    pub actor_uav: [u8; MAX_ACTORS],
    /// Whether observation normalization is stored.
    pub normalized: bool,
    /// How the weights are stored.
    pub precision: Precision,
    /// Byte offset of the normalization block, or of the first actor's weights.
    pub body_offset: usize,
    /// The set body's encoder width E (body 2); 0 for the dense body.
    pub encoder_width: usize,
}

impl Header {
    /// Input width of every actor: the observation, its input stage's
    /// features, plus N for the shared one-hot id.
    pub fn input_dim(&self) -> usize {
        self.input_width
    }

    /// Values the input stage adds after the observation.
    pub fn input_extra(&self) -> usize {
        let c = self.entity_counts();
        self.input.extra_width(c.targets, c.mines)
    }

    /// The targets and mines the actor input is laid out for: as recorded,
    /// or for a version 1 file (whose stage is the observation, which needs
    /// neither) all `T + M` counted as targets.
    pub fn entity_counts(&self) -> EntityCounts {
        self.entities.unwrap_or(EntityCounts {
            targets: self
                .obs_layout
                .entity_count(self.obs_dim, self.num_uavs)
                .unwrap_or(0),
            mines: 0,
        })
    }

    /// Width of layer `l`'s input (0: the actor input) for `l` in `0..=num_hidden`.
    pub fn layer_in(&self, l: usize) -> usize {
        if l == 0 {
            self.input_dim()
        } else {
            self.hidden[l - 1]
        }
    }

    /// Width of layer `l`'s output.
    pub fn layer_out(&self, l: usize) -> usize {
        if l == self.num_hidden {
            self.action_dim
        } else {
            self.hidden[l]
        }
    }

    /// Byte offset of version 2's T and M: the end of the actor indices.
    pub fn counts_offset(&self) -> usize {
        FIXED_HEADER + 2 * self.num_hidden + 6 + self.num_actors
    }

    /// Bytes of layer `l` in an actor block: its weights (with their
    /// padding and scales, for int8) and biases.
    pub fn layer_bytes(&self, l: usize) -> usize {
        let (d_in, d_out) = (self.layer_in(l), self.layer_out(l));
        match self.precision {
            Precision::F32 => 4 * (d_in + 1) * d_out,
            Precision::Int8 => (d_in * d_out).next_multiple_of(4) + 8 * d_out,
            Precision::Int8Act16 => Precision::act16_row(d_in) * d_out + 8 * d_out,
        }
    }

    /// Whether it has the set body (entity encoders before the layers).
    pub fn is_set(&self) -> bool {
        self.encoder_width > 0
    }

    /// Inputs of the set body's encoder of `kind` (each f32 `w x E`, then E biases).
    pub fn encoder_in(&self, kind: EntityKind) -> usize {
        Entities::width(kind, self.obs_layout.has_mission())
    }

    /// Bytes of one actor's encoders (0 for the dense body).
    pub fn encoder_bytes(&self) -> usize {
        if !self.is_set() {
            return 0;
        }
        EntityKind::ALL
            .iter()
            .map(|&k| 4 * (self.encoder_in(k) + 1) * self.encoder_width)
            .sum()
    }

    /// Bytes of one actor's encoders and layers.
    pub fn actor_bytes(&self) -> usize {
        self.encoder_bytes()
            + (0..=self.num_hidden)
                .map(|l| self.layer_bytes(l))
                .sum::<usize>()
    }

    /// f32 values of the normalization block.
    pub fn normalization_values(&self) -> usize {
        if self.normalized {
            2 * self.obs_dim + 1
        } else {
            0
        }
    }

    /// Total file length, bytes.
    pub fn file_len(&self) -> usize {
        self.body_offset
            + 4 * self.normalization_values()
            + self.num_actors * self.actor_bytes()
            + 4
    }
}

fn u16_at(b: &[u8], at: usize) -> u16 {
    u16::from_le_bytes([b[at], b[at + 1]])
}

/// Parses and checks the header (not the body, the CRC or the values), in
/// the order of docs/policy-format.md's validation table: the fixed 16 bytes
/// (rows 1-10), the variable part (11-14), then consistency (15-19).
pub fn parse_header(b: &[u8]) -> Result<Header, FormatError> {
    let header = parse_variable(b, parse_fixed(b)?)?;
    check_consistency(&header)?;
    Ok(header)
}

/// Bytes 0..16, checked: a [`Header`] with the variable fields still empty.
fn parse_fixed(b: &[u8]) -> Result<Header, FormatError> {
    let truncated = |needed| FormatError::Truncated {
        needed,
        got: b.len(),
    };
    if b.len() < 4 {
        return Err(truncated(4));
    }
    if b[..4] != MAGIC {
        return Err(FormatError::BadMagic);
    }
    if b.len() < FIXED_HEADER {
        return Err(truncated(FIXED_HEADER));
    }
    let version = u16_at(b, 4);
    if !(OLDEST_VERSION..=VERSION).contains(&version) {
        return Err(FormatError::UnsupportedVersion { found: version });
    }
    let (architecture, activation, obs_layout) = parse_codes(b)?;
    let (obs_dim, num_uavs) = (u16_at(b, 10) as usize, b[12] as usize);
    let (num_actors, num_hidden, flags) = (b[13] as usize, b[14] as usize, b[15]);
    let bad = |field| Err(FormatError::BadField { field });
    let too_many = |field, count, max| Err(FormatError::TooMany { field, count, max });
    if obs_dim == 0 {
        return bad("obs_dim");
    }
    // 255 is the "no UAV" actor index.
    if num_uavs == 0 || num_uavs == NO_UAV as usize {
        return bad("num_uavs");
    }
    match num_actors {
        0 => return bad("num_actors"),
        n if n > MAX_ACTORS => return too_many("actors", n, MAX_ACTORS),
        _ => {}
    }
    match num_hidden {
        0 => return bad("hidden_layers"),
        n if n > MAX_HIDDEN_LAYERS => return too_many("hidden layers", n, MAX_HIDDEN_LAYERS),
        _ => {}
    }
    if flags & !7 != 0 || flags & 6 == 6 {
        return bad("flags");
    }
    Ok(Header {
        version,
        architecture,
        activation,
        obs_layout,
        obs_dim,
        num_uavs,
        entities: None,
        input: ActorInput::Observation,
        input_width: 0,
        num_actors,
        num_hidden,
        hidden: [0; MAX_HIDDEN_LAYERS],
        action_dim: 0,
        action_scale: 0.0,
        actor_uav: [NO_UAV; MAX_ACTORS],
        normalized: flags & 1 != 0,
        precision: match flags & 6 {
            2 => Precision::Int8,
            4 => Precision::Int8Act16,
            _ => Precision::F32,
        },
        body_offset: 0,
        encoder_width: 0,
    })
}

/// The architecture, activation and observation layout codes (bytes 6..10).
fn parse_codes(b: &[u8]) -> Result<(Architecture, Activation, ObsLayout), FormatError> {
    let architecture = match b[6] {
        1 => Architecture::Joint,
        2 => Architecture::PerUav,
        3 => Architecture::Shared,
        found => return Err(FormatError::BadArchitecture { found }),
    };
    let activation = match b[7] {
        1 => Activation::Relu,
        2 => Activation::Tanh,
        found => return Err(FormatError::BadActivation { found }),
    };
    let obs_layout = match u16_at(b, 8) {
        1 => ObsLayout::Global,
        2 => ObsLayout::LocalView,
        3 => ObsLayout::GlobalMission,
        4 => ObsLayout::LocalViewMission,
        found => return Err(FormatError::BadObsLayout { found }),
    };
    Ok((architecture, activation, obs_layout))
}

/// The bytes after the fixed header: widths, action dimension and scale,
/// actor indices, the entity counts (versions 2 and 3), the network codes
/// (version 3), padding, the input stage's parameters (version 3).
fn parse_variable(b: &[u8], mut h: Header) -> Result<Header, FormatError> {
    let need = |at: usize| {
        if b.len() < at {
            Err(FormatError::Truncated {
                needed: at,
                got: b.len(),
            })
        } else {
            Ok(())
        }
    };
    let mut at = FIXED_HEADER;
    let counts = if h.version >= 2 { 2 } else { 0 };
    let codes = if h.version >= 3 { 3 } else { 0 };
    need(at + 2 * h.num_hidden + 2 + 4 + h.num_actors + counts + codes)?;
    for w in h.hidden.iter_mut().take(h.num_hidden) {
        *w = u16_at(b, at) as usize;
        at += 2;
        if *w == 0 {
            return Err(FormatError::BadField {
                field: "hidden width",
            });
        }
    }
    h.action_dim = u16_at(b, at) as usize;
    at += 2;
    h.action_scale = f32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]);
    at += 4;
    if !(h.action_scale.is_finite() && h.action_scale > 0.0) {
        return Err(FormatError::BadField {
            field: "action_scale",
        });
    }
    h.actor_uav[..h.num_actors].copy_from_slice(&b[at..at + h.num_actors]);
    at += h.num_actors;
    if counts > 0 {
        let (targets, mines) = (b[at] as usize, b[at + 1] as usize);
        at += 2;
        if targets == 0 {
            return Err(FormatError::BadField {
                field: "num_targets",
            });
        }
        h.entities = Some(EntityCounts { targets, mines });
    }
    let mut params = 0;
    let stage = if codes > 0 {
        let (stage, body, count) = (b[at], b[at + 1], b[at + 2] as usize);
        at += 3;
        let expected =
            ActorInput::param_count(stage).ok_or(FormatError::BadInputStage { found: stage })?;
        match body {
            DENSE_BODY => {}
            SET_BODY => {
                need(at + 2)?;
                h.encoder_width = u16_at(b, at) as usize;
                at += 2;
                if h.encoder_width == 0 {
                    return Err(FormatError::BadField {
                        field: "encoder width",
                    });
                }
            }
            found => return Err(FormatError::BadBody { found }),
        }
        if count != expected {
            return Err(FormatError::BadField {
                field: "input parameters",
            });
        }
        params = count;
        Some(stage)
    } else {
        None
    };
    let padded = at.next_multiple_of(4);
    h.body_offset = padded + 4 * params;
    need(h.body_offset)?;
    if b[at..padded].iter().any(|&p| p != 0) {
        return Err(FormatError::BadField { field: "padding" });
    }
    if let Some(stage) = stage {
        let mut values = [0.0f32; MAX_INPUT_PARAMS];
        for (k, v) in values.iter_mut().enumerate().take(params) {
            let i = padded + 4 * k;
            *v = f32::from_le_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
        }
        // The code and the count were checked above: only a parameter can fail.
        h.input = ActorInput::from_code(stage, &values[..params]).ok_or(FormatError::BadField {
            field: "input parameters",
        })?;
    }
    h.input_width = if h.is_set() {
        // No one-hot id: the set body's UAVs are interchangeable.
        Entities::own_width(h.obs_layout.has_mission()) + ENTITY_KINDS * h.encoder_width
    } else {
        h.architecture
            .input_dim(h.obs_dim + h.input_extra(), h.num_uavs)
    };
    Ok(h)
}

/// Bytes of the fixed part of the header.
const FIXED_HEADER: usize = 16;
/// The longest header the encoder writes, with room for its padding.
const HEADER_CAPACITY: usize =
    FIXED_HEADER + 2 * MAX_HIDDEN_LAYERS + 6 + MAX_ACTORS + 2 + 3 + 2 + 3 + 4 * MAX_INPUT_PARAMS;

fn check_consistency(h: &Header) -> Result<(), FormatError> {
    if h.action_dim != h.architecture.action_dim(h.num_uavs) {
        return Err(FormatError::BadField {
            field: "action_dim",
        });
    }
    // Global: 3T + 3M + 7N; local view: one more; the mission block 5N + 1
    // more. At least one target (T >= 1, M >= 0); version 2 records T and M.
    let entities = h.obs_layout.entity_count(h.obs_dim, h.num_uavs);
    let fits = match h.entities {
        Some(c) => entities == Some(c.targets + c.mines),
        None => entities.is_some(),
    };
    if !fits {
        return Err(FormatError::BadField { field: "obs_dim" });
    }
    if !h.input.reads(h.obs_layout.is_local()) {
        return Err(FormatError::BadField { field: "input" });
    }
    // The entities feed the set body and nothing else; the set body is a
    // shared actor's, in f32, over the raw view.
    if h.input.is_entities() != h.is_set() {
        return Err(FormatError::BadField { field: "body" });
    }
    if h.is_set() {
        if h.architecture != Architecture::Shared {
            return Err(FormatError::BadField { field: "actors" });
        }
        if h.precision != Precision::F32 {
            return Err(FormatError::BadField { field: "flags" });
        }
        if h.normalized {
            return Err(FormatError::BadField { field: "flags" });
        }
        if h.encoder_width > MAX_WIDTH {
            return Err(FormatError::LayerTooWide {
                layer: 0,
                width: h.encoder_width,
                max: MAX_WIDTH,
            });
        }
    }
    match h.architecture {
        Architecture::Joint | Architecture::Shared => {
            if h.num_actors != 1 || h.actor_uav[0] != NO_UAV {
                return Err(FormatError::BadField { field: "actors" });
            }
        }
        Architecture::PerUav => {
            if h.num_actors > h.num_uavs {
                return Err(FormatError::BadField { field: "actors" });
            }
            for a in 0..h.num_actors {
                let uav = h.actor_uav[a];
                let duplicate = h.actor_uav[..a].contains(&uav);
                if uav as usize >= h.num_uavs || duplicate {
                    return Err(FormatError::BadField {
                        field: "actor uav index",
                    });
                }
            }
        }
    }
    for l in 0..=h.num_hidden {
        let width = if l == 0 { h.input_dim() } else { h.layer_in(l) };
        if width > MAX_WIDTH {
            return Err(FormatError::LayerTooWide {
                layer: l,
                width,
                max: MAX_WIDTH,
            });
        }
    }
    if h.action_dim > MAX_WIDTH {
        return Err(FormatError::LayerTooWide {
            layer: h.num_hidden + 1,
            width: h.action_dim,
            max: MAX_WIDTH,
        });
    }
    Ok(())
}

/// Parses the whole file: header, exact length, CRC, every value finite.
pub(crate) fn parse(b: &[u8]) -> Result<Header, FormatError> {
    let header = parse_header(b)?;
    let declared = header.file_len();
    if b.len() < declared {
        return Err(FormatError::Truncated {
            needed: declared,
            got: b.len(),
        });
    }
    if b.len() > declared {
        return Err(FormatError::SizeMismatch {
            declared,
            got: b.len(),
        });
    }
    let (body, crc) = b.split_at(declared - 4);
    let stored = u32::from_le_bytes([crc[0], crc[1], crc[2], crc[3]]);
    let computed = CRC32.checksum(body);
    if stored != computed {
        return Err(FormatError::Checksum { stored, computed });
    }
    check_values(&header, b)?;
    let value = |i: usize| {
        let at = header.body_offset + 4 * i;
        f32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]])
    };
    if header.normalized {
        let d = header.obs_dim;
        if (d..2 * d).any(|i| value(i) <= 0.0) {
            return Err(FormatError::BadField {
                field: "normalization inverse std",
            });
        }
        if value(2 * d) < 0.0 {
            return Err(FormatError::BadField {
                field: "normalization clip",
            });
        }
    }
    Ok(header)
}

/// Every f32 of the body finite (the first bad one named by its offset),
/// and an int8 file's weight padding zero.
fn check_values(h: &Header, b: &[u8]) -> Result<(), FormatError> {
    let finite = |from: usize, to: usize| -> Result<(), FormatError> {
        match (from..to)
            .step_by(4)
            .find(|&at| !f32::from_le_bytes([b[at], b[at + 1], b[at + 2], b[at + 3]]).is_finite())
        {
            Some(offset) => Err(FormatError::NonFiniteWeight { offset }),
            None => Ok(()),
        }
    };
    let mut at = h.body_offset + 4 * h.normalization_values();
    finite(h.body_offset, at)?;
    for _ in 0..h.num_actors {
        // The set body's encoders: f32 alone (`check_consistency`).
        finite(at, at + h.encoder_bytes())?;
        at += h.encoder_bytes();
        for l in 0..=h.num_hidden {
            let (d_in, d_out) = (h.layer_in(l), h.layer_out(l));
            let weights_end = match h.precision {
                Precision::F32 => {
                    finite(at, at + 4 * d_in * d_out)?;
                    at + 4 * d_in * d_out
                }
                Precision::Int8 => {
                    let padded = at + (d_in * d_out).next_multiple_of(4);
                    if b[at + d_in * d_out..padded].iter().any(|&p| p != 0) {
                        return Err(FormatError::BadField {
                            field: "weight padding",
                        });
                    }
                    padded
                }
                Precision::Int8Act16 => {
                    let row = Precision::act16_row(d_in);
                    let padding = (0..d_out).flat_map(|j| at + j * row + d_in..at + (j + 1) * row);
                    if padding.into_iter().any(|k| b[k] != 0) {
                        return Err(FormatError::BadField {
                            field: "weight padding",
                        });
                    }
                    at + row * d_out
                }
            };
            let end = at + h.layer_bytes(l);
            finite(weights_end, end)?;
            at = end;
        }
    }
    Ok(())
}

/// Rewrites a version 1 file (valid) as version 2, recording its scenario's
/// `targets` and `mines`, into `out`; returns the bytes written. The layers,
/// normalization and every other field are copied unchanged; the CRC is
/// recomputed. Refused: bytes that are not a valid file, a file already of
/// version 2, and counts the observation dimension cannot have.
pub fn upgrade_v1(
    v1: &[u8],
    targets: usize,
    mines: usize,
    out: &mut [u8],
) -> Result<usize, EncodeError> {
    let invalid = |field| EncodeError::Invalid(FormatError::BadField { field });
    let h = parse(v1).map_err(EncodeError::Invalid)?;
    if h.version != 1 {
        return Err(EncodeError::Invalid(FormatError::UnsupportedVersion {
            found: h.version,
        }));
    }
    if targets == 0 || targets > u8::MAX as usize {
        return Err(invalid("num_targets"));
    }
    if mines > u8::MAX as usize {
        return Err(invalid("num_mines"));
    }
    if h.obs_layout.entity_count(h.obs_dim, h.num_uavs) != Some(targets + mines) {
        return Err(invalid("obs_dim"));
    }
    let end = h.counts_offset();
    let body = (end + 2).next_multiple_of(4);
    let values = v1.len() - 4 - h.body_offset;
    let total = body + values + 4;
    if out.len() < total {
        return Err(EncodeError::BufferTooSmall {
            needed: total,
            capacity: out.len(),
        });
    }
    out[..end].copy_from_slice(&v1[..end]);
    out[4..6].copy_from_slice(&PLAIN_VERSION.to_le_bytes());
    out[end] = targets as u8;
    out[end + 1] = mines as u8;
    out[end + 2..body].fill(0);
    out[body..body + values].copy_from_slice(&v1[h.body_offset..h.body_offset + values]);
    let crc = CRC32.checksum(&out[..total - 4]);
    out[total - 4..total].copy_from_slice(&crc.to_le_bytes());
    debug_assert!(parse(&out[..total]).is_ok());
    Ok(total)
}

/// Writes `values` (exactly `expected` of them) little-endian at `*at`.
fn put(
    out: &mut [u8],
    at: &mut usize,
    values: &[f32],
    what: &'static str,
    expected: usize,
) -> Result<(), EncodeError> {
    if values.len() != expected {
        return Err(EncodeError::WrongLength {
            what,
            expected,
            got: values.len(),
        });
    }
    for v in values {
        out[*at..*at + 4].copy_from_slice(&v.to_le_bytes());
        *at += 4;
    }
    Ok(())
}

/// Writes `w` (row-major, `d_out` columns) as int8: the weights rounded to
/// multiples of their column's scale `max |w| / 127`, zero padding to a
/// multiple of 4, then the scales. Returns the bytes written.
fn quantize(w: &[f32], d_out: usize, output_major: bool, out: &mut [u8]) -> usize {
    let d_in = w.len() / d_out;
    let mut scales = [0.0f32; MAX_WIDTH];
    for (j, s) in scales.iter_mut().enumerate().take(d_out) {
        let max = (0..d_in)
            .map(|i| libm::fabsf(w[i * d_out + j]))
            .fold(0.0f32, f32::max);
        *s = max / 127.0;
    }
    let scale = |j: usize| scales[j];
    // Row-major [d_in][d_out], or output-major rows of `row` bytes.
    let row = Precision::act16_row(d_in);
    let at = |i: usize, j: usize| {
        if output_major {
            j * row + i
        } else {
            i * d_out + j
        }
    };
    let padded = if output_major {
        row * d_out
    } else {
        w.len().next_multiple_of(4)
    };
    out[..padded].fill(0);
    for (k, &v) in w.iter().enumerate() {
        let (i, j) = (k / d_out, k % d_out);
        let s = scale(j);
        let q = if s > 0.0 { libm::roundf(v / s) } else { 0.0 };
        out[at(i, j)] = (q.clamp(-127.0, 127.0) as i8) as u8;
    }
    for j in 0..d_out {
        out[padded + 4 * j..padded + 4 * j + 4].copy_from_slice(&scale(j).to_le_bytes());
    }
    padded + 4 * d_out
}

/// One dense layer to encode: `y = x W + b`, `W` row-major `[d_in, d_out]`.
#[derive(Clone, Copy, Debug)]
pub struct LayerSpec<'a> {
    /// Weights, `d_in * d_out` values.
    pub weight: &'a [f32],
    /// Biases, `d_out` values.
    pub bias: &'a [f32],
}

/// One actor to encode: its layers, hidden ones first.
#[derive(Clone, Copy, Debug)]
pub struct ActorSpec<'a> {
    /// UAV index for per-UAV actors; [`NO_UAV`] for joint and shared ones.
    pub uav: u8,
    /// `num_hidden + 1` layers; for the set body (the entities stage) its
    /// [`ENTITY_KINDS`] encoders first, in [`EntityKind`] order.
    pub layers: &'a [LayerSpec<'a>],
}

/// Observation normalization: `x = clamp((obs - mean) * inv_std, -clip, clip)`.
#[derive(Clone, Copy, Debug)]
pub struct Normalization<'a> {
    /// Means, `obs_dim` values.
    pub mean: &'a [f32],
    /// Inverse standard deviations, `obs_dim` values.
    pub inv_std: &'a [f32],
    /// Clip bound, or 0 for none.
    pub clip: f32,
}

/// Everything a policy file holds, for [`PolicySpec::encode`].
#[derive(Clone, Copy, Debug)]
pub struct PolicySpec<'a> {
    /// How actors relate to UAVs.
    pub architecture: Architecture,
    /// Hidden-layer non-linearity.
    pub activation: Activation,
    /// Observation the actors read.
    pub obs_layout: ObsLayout,
    /// Its dimension.
    pub obs_dim: usize,
    /// UAVs of the scenario.
    pub num_uavs: usize,
    /// Targets of the scenario (1..=255), recorded in the file.
    pub num_targets: usize,
    /// Mines of the scenario (0..=255), recorded in the file.
    pub num_mines: usize,
    /// Hidden layer widths.
    pub hidden: &'a [usize],
    /// m/s^2 that a normalized action of 1 means.
    pub action_scale: f32,
    /// Optional observation normalization.
    pub normalization: Option<Normalization<'a>>,
    /// How the actor input extends the observation: anything but
    /// [`ActorInput::Observation`] makes a version 3 file.
    pub input: ActorInput,
    /// The actors.
    pub actors: &'a [ActorSpec<'a>],
    /// How to store the weights: as given, or quantized to int8 with one
    /// scale per output (`max |w| / 127` of its column, each weight rounded
    /// to the nearest multiple).
    pub precision: Precision,
}

/// A spec that cannot be written.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EncodeError {
    /// The output buffer is too small.
    BufferTooSmall {
        /// Bytes needed.
        needed: usize,
        /// Bytes available.
        capacity: usize,
    },
    /// The spec is inconsistent; the header it would write fails with this error.
    Invalid(FormatError),
    /// A slice has the wrong length.
    WrongLength {
        /// Which slice.
        what: &'static str,
        /// Its expected length.
        expected: usize,
        /// Its length.
        got: usize,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BufferTooSmall { needed, capacity } => {
                write!(f, "policy needs {needed} bytes, buffer holds {capacity}")
            }
            Self::Invalid(e) => write!(f, "invalid policy: {e}"),
            Self::WrongLength {
                what,
                expected,
                got,
            } => write!(f, "{what} has {got} values, expected {expected}"),
        }
    }
}

impl core::error::Error for EncodeError {}

impl PolicySpec<'_> {
    fn header_bytes(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        let invalid = |field| EncodeError::Invalid(FormatError::BadField { field });
        let num_hidden = self.hidden.len();
        if num_hidden > MAX_HIDDEN_LAYERS {
            return Err(EncodeError::Invalid(FormatError::TooMany {
                field: "hidden layers",
                count: num_hidden,
                max: MAX_HIDDEN_LAYERS,
            }));
        }
        if self.actors.len() > MAX_ACTORS {
            return Err(EncodeError::Invalid(FormatError::TooMany {
                field: "actors",
                count: self.actors.len(),
                max: MAX_ACTORS,
            }));
        }
        if self.obs_dim > u16::MAX as usize {
            return Err(invalid("obs_dim"));
        }
        if self.num_uavs > 254 {
            return Err(invalid("num_uavs"));
        }
        if self.num_targets > u8::MAX as usize {
            return Err(invalid("num_targets"));
        }
        if self.num_mines > u8::MAX as usize {
            return Err(invalid("num_mines"));
        }
        let action_dim = self.architecture.action_dim(self.num_uavs);
        let mut h = [0u8; HEADER_CAPACITY];
        // The oldest version that describes the network (module docs).
        let version = match self.input {
            ActorInput::Observation => PLAIN_VERSION,
            _ => VERSION,
        };
        h[..4].copy_from_slice(&MAGIC);
        h[4..6].copy_from_slice(&version.to_le_bytes());
        h[6] = self.architecture as u8;
        h[7] = self.activation as u8;
        h[8..10].copy_from_slice(&(self.obs_layout as u16).to_le_bytes());
        h[10..12].copy_from_slice(&(self.obs_dim as u16).to_le_bytes());
        h[12] = self.num_uavs as u8;
        h[13] = self.actors.len() as u8;
        h[14] = num_hidden as u8;
        h[15] = self.normalization.is_some() as u8
            | match self.precision {
                Precision::F32 => 0,
                Precision::Int8 => 2,
                Precision::Int8Act16 => 4,
            };
        let mut at = 16;
        for &w in self.hidden {
            if w > u16::MAX as usize {
                return Err(invalid("hidden width"));
            }
            h[at..at + 2].copy_from_slice(&(w as u16).to_le_bytes());
            at += 2;
        }
        h[at..at + 2].copy_from_slice(&(action_dim as u16).to_le_bytes());
        at += 2;
        h[at..at + 4].copy_from_slice(&self.action_scale.to_le_bytes());
        at += 4;
        for a in self.actors {
            h[at] = a.uav;
            at += 1;
        }
        h[at] = self.num_targets as u8;
        h[at + 1] = self.num_mines as u8;
        at += 2;
        if version >= 3 {
            let (params, count) = self.input.params();
            h[at] = self.input.code();
            h[at + 2] = count as u8;
            if self.input.is_entities() {
                let e = self.encoder_width()?;
                h[at + 1] = SET_BODY;
                h[at + 3..at + 5].copy_from_slice(&(e as u16).to_le_bytes());
                at += 2;
            } else {
                h[at + 1] = DENSE_BODY;
            }
            at = (at + 3).next_multiple_of(4);
            for p in &params[..count] {
                h[at..at + 4].copy_from_slice(&p.to_le_bytes());
                at += 4;
            }
        }
        let len = at.next_multiple_of(4);
        let header = parse_header(&h[..len]).map_err(EncodeError::Invalid)?;
        if out.len() < len {
            return Err(EncodeError::BufferTooSmall {
                needed: header.file_len(),
                capacity: out.len(),
            });
        }
        out[..len].copy_from_slice(&h[..len]);
        Ok(len)
    }

    /// The set body's encoder width: the entities stage's actors begin with
    /// one encoder per entity kind, whose bias length is the width.
    fn encoder_width(&self) -> Result<usize, EncodeError> {
        let first = self.actors.first().and_then(|a| a.layers.first());
        let e = first.map_or(0, |l| l.bias.len());
        if e == 0 || e > u16::MAX as usize {
            return Err(EncodeError::Invalid(FormatError::BadField {
                field: "encoder width",
            }));
        }
        Ok(e)
    }

    /// Bytes the encoded file takes.
    pub fn encoded_len(&self) -> Result<usize, EncodeError> {
        let mut scratch = [0u8; HEADER_CAPACITY];
        let len = self.header_bytes(&mut scratch)?;
        Ok(parse_header(&scratch[..len])
            .map_err(EncodeError::Invalid)?
            .file_len())
    }

    /// Writes the policy file into `out`; returns the bytes written.
    pub fn encode(&self, out: &mut [u8]) -> Result<usize, EncodeError> {
        let total = self.encoded_len()?;
        if out.len() < total {
            return Err(EncodeError::BufferTooSmall {
                needed: total,
                capacity: out.len(),
            });
        }
        let mut at = self.header_bytes(out)?;
        let header = parse_header(&out[..at]).map_err(EncodeError::Invalid)?;
        if let Some(n) = &self.normalization {
            put(out, &mut at, n.mean, "normalization mean", self.obs_dim)?;
            put(
                out,
                &mut at,
                n.inv_std,
                "normalization inverse std",
                self.obs_dim,
            )?;
            put(out, &mut at, &[n.clip], "normalization clip", 1)?;
        }
        let encoders = if header.is_set() { ENTITY_KINDS } else { 0 };
        for actor in self.actors {
            if actor.layers.len() != encoders + header.num_hidden + 1 {
                return Err(EncodeError::WrongLength {
                    what: "actor layers",
                    expected: encoders + header.num_hidden + 1,
                    got: actor.layers.len(),
                });
            }
            let (encoder_layers, layers) = actor.layers.split_at(encoders);
            for (kind, layer) in EntityKind::ALL.iter().zip(encoder_layers) {
                let (d_in, d_out) = (header.encoder_in(*kind), header.encoder_width);
                put(out, &mut at, layer.weight, "encoder weight", d_in * d_out)?;
                put(out, &mut at, layer.bias, "encoder bias", d_out)?;
            }
            for (l, layer) in layers.iter().enumerate() {
                let (d_in, d_out) = (header.layer_in(l), header.layer_out(l));
                match self.precision {
                    Precision::F32 => {
                        put(out, &mut at, layer.weight, "layer weight", d_in * d_out)?
                    }
                    Precision::Int8 | Precision::Int8Act16 => {
                        if layer.weight.len() != d_in * d_out {
                            return Err(EncodeError::WrongLength {
                                what: "layer weight",
                                expected: d_in * d_out,
                                got: layer.weight.len(),
                            });
                        }
                        if !layer.weight.iter().all(|w| w.is_finite()) {
                            // A NaN would round to a valid-looking 0.
                            return Err(EncodeError::Invalid(FormatError::NonFiniteWeight {
                                offset: at,
                            }));
                        }
                        at += quantize(
                            layer.weight,
                            d_out,
                            self.precision == Precision::Int8Act16,
                            &mut out[at..],
                        );
                    }
                }
                put(out, &mut at, layer.bias, "layer bias", d_out)?;
            }
        }
        let crc = CRC32.checksum(&out[..at]);
        out[at..at + 4].copy_from_slice(&crc.to_le_bytes());
        Ok(at + 4)
    }
}
