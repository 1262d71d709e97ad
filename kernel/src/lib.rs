//! # glide-kernel
//!
//! The GLIDE UAV simulator: a fleet of UAVs must destroy ground targets while
//! discovering and avoiding hidden mines. Fixed-timestep, deterministic, `no_std`.
//!
//! What this crate never does: allocate (every container is a fixed-capacity
//! [`heapless::Vec`]), read a clock, iterate a hash map, fuse a multiply-add, or
//! call a platform maths library: every transcendental is [`libm`]. The same
//! inputs give the same bits on x86_64 and on `thumbv7em-none-eabihf`.
//!
//! Frame: the arena is centred on the origin, x along the length, y along the
//! breadth, z up; the ground is the arena floor `z = floor(-H/2)`. Lengths are
//! metres, time is seconds, one [`World::step`] advances `dt_s` seconds.
//!
//! One step is a pipeline whose order is visible in [`world`]:
//! 1. per UAV in index order: [`physics`] (clip, integrate, walls), then
//!    [`sensing`] contacts (mine radar, UAV-UAV) and the per-UAV [`reward`] terms;
//! 2. [`sensing`]: targets destroyed, then mines discovered;
//! 3. [`reward`]: the seven terms, weighted and summed;
//! 4. [`episode`]: termination and statistics.
//!
//! [`Fidelity::REFERENCE`] (the default) replays the paper's reference simulator
//! quirk for quirk; [`Fidelity::CORRECTED`] is the model the paper describes.
//! See `docs/simulator.md`.
#![cfg_attr(not(test), no_std)]

pub mod comm;
pub mod config;
pub mod episode;
pub mod events;
pub mod fidelity;
pub mod geometry;
pub mod hash;
pub mod layout;
pub mod observe;
pub mod physics;
pub mod reward;
pub mod scripted;
pub mod sensing;
pub mod state;
pub mod world;

pub use config::{ConfigError, Scenario};
pub use episode::{EndReason, EpisodeStats};
pub use events::{EntitySet, Events};
pub use fidelity::{ContactResponse, Fidelity, MineProximity, StartSlots, TargetTest};
pub use hash::Fnv1a;
pub use layout::{Entity, Layout, LayoutError};
pub use observe::{ObservationError, global_obs_dim};
pub use physics::ActionComponent;
pub use reward::{RewardTerms, RewardWeights};
pub use state::{Mine, MineStatus, Target, TargetStatus, Uav, UavStatus};
pub use world::{PlacementError, StepError, StepOutcome, World, WorldError};

pub use glam::Vec3;

/// Most UAVs a scenario may have.
pub const MAX_UAVS: usize = 32;
/// Most targets a scenario may have.
pub const MAX_TARGETS: usize = 32;
/// Most mines a scenario may have.
pub const MAX_MINES: usize = 32;
/// Action components per UAV: normalized accelerations along x, y, z.
pub const ACTION_DIM_PER_UAV: usize = 3;
