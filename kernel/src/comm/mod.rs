//! D-GLIDE communication: what each UAV knows, and how it learns it.
//!
//! The paper's D-GLIDE runs each UAV's actor on its own local observation,
//! updated with global information every few steps; C-GLIDE is in continuous
//! contact. After every world step:
//!
//! 1. each UAV that was live at the start of the step sends a [`Report`]
//!    (its state, the mines inside its detection range, every target it
//!    knows destroyed, the mine it triggered) over the uplink;
//! 2. the [`Base`] merges the reports delivered this step;
//! 3. the base sends a [`Broadcast`] every `broadcast_period_steps` steps, and in
//!    addition in the step after a report told it something new about a mine;
//! 4. every UAV updates its [`LocalView`]: its own state exactly, what it sensed
//!    itself at once, everything else as of the last broadcast it received.
//!
//! Messages are fixed-size types with a versioned little-endian encoding and a
//! CRC-32 ([`wire`]), so they can cross a real radio link. Links are perfect by
//! default; [`LossyLink`] wraps one with seeded drops and a fixed delay.
//! [`Network`] runs the whole schedule. See `docs/communication.md`.

pub(crate) mod base;
pub(crate) mod link;
pub(crate) mod message;
pub(crate) mod network;
pub(crate) mod view;
pub(crate) mod wire;

pub use base::Base;
pub use link::{Delivery, Link, LinkError, LinkModel, Links, LossyLink, PerfectLink};
pub use message::{Broadcast, KnownMine, MineSighting, Report, UavRecord};
pub use network::{CommStats, Network, StepComms, make_report};
pub use view::{LocalView, NormalizedRecords, local_obs_dim};
pub use wire::{
    DecodeError, EncodeError, MAX_BROADCAST_LEN, MAX_REPORT_LEN, WIRE_MAX_TARGETS,
    max_broadcast_len, max_report_len, status_code, status_from_code,
};

/// Longest link delay, in steps, that the in-flight queues hold.
pub const MAX_LINK_DELAY_STEPS: u32 = 4;
