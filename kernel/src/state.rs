//! Entity state: UAVs, targets and mines. Statuses only move forward.

use glam::Vec3;

/// Whether a UAV still flies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UavStatus {
    /// Flying and sensing.
    Operational,
    /// Hit a mine, or ran out of energy: frozen at its last position with zero
    /// velocity, for the rest of the episode.
    Destroyed,
    /// Home: landed in the base box after the last target fell
    /// ([`Homecoming::ReturnToBase`](crate::Homecoming::ReturnToBase) only).
    /// Alive, no longer flying: its actions are ignored, it senses nothing,
    /// draws no energy and nothing can hit it.
    Landed,
}

/// Whether a target still stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TargetStatus {
    /// Standing.
    Operational,
    /// Destroyed by a UAV's destruction sphere.
    Destroyed,
}

/// What is known of a mine. Moves only forward: hidden -> found -> destroyed,
/// or hidden -> destroyed (a mine hit before anyone detected it).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MineStatus {
    /// Not yet detected; still deadly.
    Hidden,
    /// Detected by a UAV; its position is known; still deadly.
    Found,
    /// Triggered by a UAV, which it destroyed.
    Destroyed,
}

/// One UAV.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Uav {
    /// Position, metres.
    pub position: Vec3,
    /// Velocity, metres per second.
    pub velocity: Vec3,
    /// Flying, destroyed or landed.
    pub status: UavStatus,
    /// Energy left in the battery, joules; infinite without batteries.
    pub energy_j: f32,
}

impl Uav {
    /// Whether the UAV is flying (operational): it moves, senses and can be hit.
    pub fn is_flying(&self) -> bool {
        self.status == UavStatus::Operational
    }

    /// Whether the UAV is alive: flying or landed.
    pub fn is_alive(&self) -> bool {
        self.status != UavStatus::Destroyed
    }
}

/// One ground target: a box of `footprint x footprint x height` standing on the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Target {
    /// Centre of the box, metres.
    pub centre: Vec3,
    /// Standing or destroyed.
    pub status: TargetStatus,
}

impl Target {
    /// Whether the target still stands.
    pub fn is_operational(&self) -> bool {
        self.status == TargetStatus::Operational
    }
}

/// One mine lying on the ground.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mine {
    /// Position on the ground, metres.
    pub position: Vec3,
    /// Hidden, found or destroyed.
    pub status: MineStatus,
}
