//! The two messages: a UAV's [`Report`] to the base, the base's [`Broadcast`] to all.

use glam::Vec3;
use heapless::Vec;

use crate::state::UavStatus;
use crate::step::events::EntitySet;
use crate::{MAX_MINES, MAX_UAVS};

/// What a UAV says about one mine.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MineSighting {
    /// Mine index.
    pub index: u8,
    /// Ground position (x, y), metres.
    pub position: [f32; 2],
    /// `false`: detected and still live; `true`: this UAV triggered it.
    pub destroyed: bool,
}

/// UAV -> base, once per step from every UAV that was operational when the step began.
#[derive(Clone, Debug, PartialEq)]
pub struct Report<const MINES: usize = MAX_MINES> {
    /// Sender's UAV index.
    pub uav: u8,
    /// World step after which the report was made.
    pub step: u32,
    /// The sender's status after the step: `Destroyed` or `Landed` in its
    /// last report, `Operational` in the others.
    pub status: UavStatus,
    /// Energy left in the sender's battery, joules; infinite without batteries.
    pub energy_j: f32,
    /// Sender's position, metres.
    pub position: Vec3,
    /// Sender's velocity, m/s.
    pub velocity: Vec3,
    /// Mines inside the sender's detection range, and the mine(s) it triggered.
    pub mines: Vec<MineSighting, MINES>,
    /// Targets destroyed: from the sensors ([`make_report`](crate::comm::make_report)),
    /// those the UAV destroyed in this step; as sent to the base, every target
    /// the sender knows destroyed (its own, and those broadcast to it), so
    /// that the sender's next report repeats a lost one's targets (a last
    /// report, of a UAV destroyed or landed, has no next one; mine sightings
    /// are not repeated).
    pub targets_destroyed: EntitySet,
}

/// The base's last word on one UAV.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct UavRecord {
    /// Step of the report it comes from (0: the start position).
    pub heard_step: u32,
    /// Flying, landed or destroyed, as last heard.
    pub status: UavStatus,
    /// Energy left as last heard, joules; infinite without batteries.
    pub energy_j: f32,
    /// Position as last heard, metres.
    pub position: Vec3,
    /// Velocity as last heard, m/s.
    pub velocity: Vec3,
}

impl UavRecord {
    /// Every UAV of `world` as it is now, heard at the current step.
    pub fn all_of<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        world: &crate::World<UAVS, MINES, TARGETS>,
    ) -> Vec<UavRecord, UAVS> {
        world
            .uavs()
            .iter()
            .map(|u| UavRecord {
                heard_step: world.steps(),
                status: u.status,
                energy_j: u.energy_j,
                position: u.position,
                velocity: u.velocity,
            })
            .collect()
    }
}

/// What is known of one mine. Ordered: knowledge only moves forward.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum KnownMine {
    /// Nobody has reported it: its position is unknown.
    Unknown,
    /// Detected and live, at this ground position (x, y), metres.
    Found([f32; 2]),
    /// Triggered, at this ground position (x, y), metres.
    Destroyed([f32; 2]),
}

impl KnownMine {
    /// 0 unknown, 1 found, 2 destroyed.
    pub fn rank(&self) -> u8 {
        match self {
            Self::Unknown => 0,
            Self::Found(_) => 1,
            Self::Destroyed(_) => 2,
        }
    }

    /// `self` or `other`, whichever knows more. Returns whether it changed.
    pub fn upgrade(&mut self, other: KnownMine) -> bool {
        if other.rank() > self.rank() {
            *self = other;
            true
        } else {
            false
        }
    }
}

/// Base -> every UAV: the fleet's shared picture.
#[derive(Clone, Debug, PartialEq)]
pub struct Broadcast<const UAVS: usize = MAX_UAVS, const MINES: usize = MAX_MINES> {
    /// World step at which it was sent.
    pub step: u32,
    /// Every UAV's last reported state, in UAV order.
    pub uavs: Vec<UavRecord, UAVS>,
    /// Number of targets.
    pub num_targets: u8,
    /// Targets known destroyed.
    pub targets_destroyed: EntitySet,
    /// Every mine's known status and position, in mine order.
    pub mines: Vec<KnownMine, MINES>,
}
