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
//! in the scenario's length unit (metres for [`Scenario::paper`], the reference
//! code's units for [`Scenario::reference`]), time is seconds, one
//! [`World::step`] advances `dt_s` seconds.
//!
//! The modules, in the order a step uses them:
//! - [`scenario`](Scenario): the configuration, its derived geometry, entity
//!   layouts ([`Layout`]) and the [`Fidelity`] switches;
//! - [`World`]: the state (UAVs, targets, mines) and the step pipeline, whose
//!   numbered phases (physics, sensing, reward, episode rules) are listed in
//!   one place, the `step` module's documentation;
//! - observation: the one encoder of the global state and of the local views
//!   ([`World::write_global_observation`], [`comm::LocalView`]);
//! - [`comm`]: D-GLIDE's reports, base, broadcasts and local views;
//! - [`Mission`]: a world and its communication advanced together, the type
//!   every caller steps;
//! - [`scripted`]: the scripted baseline pilot.
//!
//! [`Fidelity::REFERENCE`] (the default) replays the paper's reference simulator
//! quirk for quirk; [`Fidelity::CORRECTED`] is the model the paper describes.
//! See `docs/simulator.md` and `docs/architecture.md`.
#![cfg_attr(not(test), no_std)]
#![forbid(unsafe_code)]

pub mod comm;
mod hash;
mod mission;
mod observe;
mod scenario;
pub mod scripted;
pub mod spec;
mod state;
mod step;
mod terms;
mod world;

pub use hash::Fnv1a;
pub use mission::{LinkedMission, Mission, MissionError, MissionSlot, MissionStep};
pub use observe::pad::{Counts, PadError, pad_global_observation, pad_local_observation};
pub use observe::{ObservationError, global_obs_dim, mission_block_dim};
pub use scenario::fidelity::{ContactResponse, Fidelity, MineProximity, StartSlots, TargetTest};
pub use scenario::geometry::Geometry;
pub use scenario::layout::{Entity, Layout, LayoutError};
pub use scenario::rules::{Battery, GRAVITY_MPS2, Homecoming, MissionRules, ThreatModel};
pub use scenario::{ConfigError, MAX_REWARD_WEIGHT, RewardWeights, Scenario};
pub use spec::{ScenarioSpec, SpecError};
pub use state::{Mine, MineStatus, Target, TargetStatus, Uav, UavStatus};
pub use step::episode::{EndReason, EpisodeStats};
pub use step::events::{EntitySet, Events, Sensed};
pub use step::physics::ActionComponent;
pub use terms::{REWARD_TERM_COUNT, RewardTerms};
pub use world::{PlacementError, StepError, StepOutcome, World, WorldError};

pub use glam::Vec3;

/// The default capacity for UAVs: the UAVs a [`Mission`] holds when its type
/// names no capacity. A capacity is a const parameter of the mission's types
/// ([`Mission`], [`World`], [`MissionSlot`], [`comm::LocalView`], ...), so a
/// firmware flying 4/4/4 writes `MissionSlot<4, 4, 4>` and pays for 4 of each.
pub const MAX_UAVS: usize = 32;
/// The default capacity for targets (see [`MAX_UAVS`]).
pub const MAX_TARGETS: usize = 32;
/// The default capacity for mines (see [`MAX_UAVS`]).
pub const MAX_MINES: usize = 32;
/// The largest capacity of any kind, and the most entities of a kind a
/// scenario may have: an [`EntitySet`] is a 64-bit mask.
pub const MAX_ENTITIES: usize = 64;
/// Action components per UAV: normalized accelerations along x, y, z.
pub const ACTION_DIM_PER_UAV: usize = 3;
