//! Entity state: UAVs, targets and mines. Statuses only move forward.

use glam::Vec3;

/// Whether a UAV still flies.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum UavStatus {
    /// Flying and sensing.
    Operational,
    /// Hit a mine: frozen at its last position with zero velocity, for the rest of the episode.
    Destroyed,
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
    /// Flying or destroyed.
    pub status: UavStatus,
}

impl Uav {
    /// Whether the UAV is operational.
    pub fn is_live(&self) -> bool {
        self.status == UavStatus::Operational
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
