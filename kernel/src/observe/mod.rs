//! Observations: the one encoding of targets, mines and UAVs that both the
//! global observation ([`write_global`], below) and every D-GLIDE local view
//! (`comm::view`) write, and their lengths.
//!
//! Global layout (length `3T + 3M + 7N`), each value an f32:
//!
//! | part | per entity | values |
//! |---|---|---|
//! | targets, index order | 3 | `x / floor(L/2)`, `y / floor(B/2)`, 1 operational / 0 destroyed |
//! | mines, index order | 3 | hidden: `-1, -1, 1`; found: `x/floor(L/2), y/floor(B/2), 1`; destroyed: same position, `0` |
//! | UAVs, index order | 7 | live 1/0, `x/floor(L/2)`, `y/floor(B/2)`, `z/floor(H/2)`, `vx/V`, `vy/V`, `vz/V` |
//!
//! This is the reference's observation with its axes relabelled to z up.

use core::fmt;

use glam::Vec3;

use crate::state::{Mine, MineStatus, Target, Uav, UavStatus};

/// Values per target.
pub const PER_TARGET: usize = 3;
/// Values per mine.
pub const PER_MINE: usize = 3;
/// Values per UAV.
pub const PER_UAV: usize = 7;

/// Length of the global observation for `uavs`, `mines`, `targets`.
pub const fn global_obs_dim(uavs: usize, mines: usize, targets: usize) -> usize {
    PER_TARGET * targets + PER_MINE * mines + PER_UAV * uavs
}

/// Length of a D-GLIDE local view for `uavs`, `mines`, `targets`: the own
/// state, targets, mines, the teammates, the broadcast age.
pub const fn local_obs_dim(uavs: usize, mines: usize, targets: usize) -> usize {
    PER_UAV + PER_TARGET * targets + PER_MINE * mines + PER_UAV * (uavs - 1) + 1
}

/// An observation slice of the wrong length.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ObservationError {
    /// Length the layout needs.
    pub expected: usize,
    /// Length given.
    pub got: usize,
}

impl fmt::Display for ObservationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "observation buffer holds {} values, the layout needs {}",
            self.got, self.expected
        )
    }
}

impl core::error::Error for ObservationError {}

/// The scale every position and velocity is divided by.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Scale {
    /// `floor(L/2), floor(B/2), floor(H/2)`, the arena's half extents.
    pub half_extent: Vec3,
    /// The speed limit per axis.
    pub max_speed: f32,
}

fn flag(b: bool) -> f32 {
    if b { 1.0 } else { 0.0 }
}

/// A target: its centre's x, y, and 1 operational / 0 destroyed.
pub(crate) fn target(centre: Vec3, operational: bool, s: &Scale) -> [f32; PER_TARGET] {
    let h = s.half_extent;
    [centre.x / h.x, centre.y / h.y, flag(operational)]
}

/// A mine as known: unknown (`None`) `-1, -1, 1`; else its x, y and 1 found /
/// 0 destroyed.
pub(crate) fn mine(position: Option<[f32; 2]>, destroyed: bool, s: &Scale) -> [f32; PER_MINE] {
    let h = s.half_extent;
    match position {
        None => [-1.0, -1.0, 1.0],
        Some([x, y]) => [x / h.x, y / h.y, flag(!destroyed)],
    }
}

/// A UAV: live, position and velocity.
pub(crate) fn uav(live: bool, p: Vec3, v: Vec3, s: &Scale) -> [f32; PER_UAV] {
    let (h, m) = (s.half_extent, s.max_speed);
    [
        flag(live),
        p.x / h.x,
        p.y / h.y,
        p.z / h.z,
        v.x / m,
        v.y / m,
        v.z / m,
    ]
}

/// Writes the global observation of these entities into `out` (exactly
/// [`global_obs_dim`] long).
pub(crate) fn write_global(
    targets: &[Target],
    mines: &[Mine],
    uavs: &[Uav],
    scale: &Scale,
    out: &mut [f32],
) -> Result<(), ObservationError> {
    let expected = global_obs_dim(uavs.len(), mines.len(), targets.len());
    if out.len() != expected {
        return Err(ObservationError {
            expected,
            got: out.len(),
        });
    }
    let (t_out, rest) = out.split_at_mut(PER_TARGET * targets.len());
    let (m_out, u_out) = rest.split_at_mut(PER_MINE * mines.len());
    for (o, t) in t_out.chunks_exact_mut(PER_TARGET).zip(targets) {
        o.copy_from_slice(&target(t.centre, t.is_operational(), scale));
    }
    for (o, m) in m_out.chunks_exact_mut(PER_MINE).zip(mines) {
        let known = (m.status != MineStatus::Hidden).then_some([m.position.x, m.position.y]);
        o.copy_from_slice(&mine(known, m.status == MineStatus::Destroyed, scale));
    }
    for (o, u) in u_out.chunks_exact_mut(PER_UAV).zip(uavs) {
        let live = u.status == UavStatus::Operational;
        o.copy_from_slice(&uav(live, u.position, u.velocity, scale));
    }
    Ok(())
}
