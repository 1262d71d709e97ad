//! One world step, the pipeline [`crate::World::step`] runs in this order:
//!
//! 1. per live UAV in index order: [`physics`] (clip the action, integrate,
//!    walls), then [`sensing`] contacts as the others are at that moment (mine
//!    radar: the UAV and the mine are destroyed; UAV-UAV: a push), then its
//!    per-UAV [`reward`] terms;
//! 2. [`sensing`]: targets destroyed, then mines discovered, each recorded with
//!    the UAVs that did it ([`events::Events`]);
//! 3. [`reward`]: the seven terms, weighted and summed;
//! 4. [`episode`]: time, statistics and termination.
//!
//! The communication that follows a step (reports, base, broadcasts) is
//! [`crate::comm`]'s; [`crate::Mission`] runs both.

pub(crate) mod episode;
pub(crate) mod events;
pub(crate) mod physics;
pub(crate) mod reward;
pub(crate) mod sensing;
