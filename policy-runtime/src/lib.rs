//! # glide-policy-runtime
//!
//! Loads exported GLIDE actors from bytes and runs them without allocation:
//! on the host for the trainer's rollouts and evaluation, and on board
//! (Cortex-M) where each UAV runs its own D-GLIDE actor.
//!
//! - [`format`](mod@format): the versioned little-endian policy file (`docs/policy-format.md`):
//!   parsing `&[u8] -> Result<Policy, FormatError>` with one error per defect,
//!   and the encoder the trainer exports with.
//! - [`Policy`] / [`Actor`]: zero-copy views over the file's bytes; inference
//!   with scratch on the stack, layers at most [`MAX_WIDTH`] wide.
//!
//! What this crate never does: allocate, panic on any input bytes, return a
//! non-finite action (every action is finite and in [-1, 1], or the call
//! returns an error), or let the compiler choose a summation order. Every dot product is accumulated in index
//! order, one rounded multiply and one rounded add at a time, so the host and
//! the microcontroller produce the same bits.
#![cfg_attr(not(any(test, feature = "std")), no_std)]

pub mod format;
pub mod input;
pub mod isa;
mod mlp;
pub mod policy;
mod set;

pub use format::{
    Activation, ActorSpec, Architecture, EncodeError, EntityCounts, FormatError, LayerSpec,
    Normalization, ObsLayout, PolicySpec, Precision,
};
pub use input::{ActorInput, Egocentric, Entities, EntityKind};
pub use isa::Isa;
pub use policy::{Actor, InferenceError, Policy, ScenarioShape, Vec32};

/// Widest layer (inputs included) a policy may have.
pub const MAX_WIDTH: usize = 512;
/// Most hidden layers a policy may have.
pub const MAX_HIDDEN_LAYERS: usize = 4;
/// Most actors one policy file may hold (one per UAV).
pub const MAX_ACTORS: usize = 32;
/// Observations the batch entry point processes together, sharing each weight load.
pub const BATCH_TILE: usize = 4;

/// The length of the largest file [`Policy::parse`] can accept, bytes
/// (about 168 MB): the header with [`MAX_HIDDEN_LAYERS`] widths, [`MAX_ACTORS`]
/// indices and padding, normalization over a [`MAX_WIDTH`] input, and
/// [`MAX_ACTORS`] actors of [`MAX_HIDDEN_LAYERS`] + 1 f32 layers of at most
/// `MAX_WIDTH x MAX_WIDTH` weights and `MAX_WIDTH` biases (an int8 layer is
/// smaller), then the CRC. A reader needs no more bytes than this to refuse a
/// file (`glide_eval::read_policy_file` stops after one more).
pub const MAX_FILE_LEN: usize = {
    // Version 3's: T and M, the 3 network codes, the set body's encoder
    // width, up to 3 of padding, the input stage's parameters.
    let header =
        22 + 2 * MAX_HIDDEN_LAYERS + MAX_ACTORS + 2 + 3 + 2 + 3 + 4 * input::MAX_INPUT_PARAMS;
    let normalization = 4 * (2 * MAX_WIDTH + 1);
    let layer = 4 * (MAX_WIDTH * MAX_WIDTH + MAX_WIDTH);
    header + normalization + MAX_ACTORS * (MAX_HIDDEN_LAYERS + 1) * layer + 4
};
