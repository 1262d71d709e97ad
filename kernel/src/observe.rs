//! The global observation: the whole state, normalized, written into a caller's slice.
//!
//! Layout (length `3T + 3M + 7N`), each value an f32:
//!
//! | part | per entity | values |
//! |---|---|---|
//! | targets, index order | 3 | `x / floor(L/2)`, `y / floor(B/2)`, 1 operational / 0 destroyed |
//! | mines, index order | 3 | hidden: `-1, -1, 1`; found: `x/floor(L/2), y/floor(B/2), 1`; destroyed: same position, `0` |
//! | UAVs, index order | 7 | live 1/0, `x/floor(L/2)`, `y/floor(B/2)`, `z/floor(H/2)`, `vx/V`, `vy/V`, `vz/V` |
//!
//! This is the reference's observation with its axes relabelled to z up.

use core::fmt;

use crate::state::{MineStatus, UavStatus};
use crate::world::World;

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

fn flag(b: bool) -> f32 {
    if b { 1.0 } else { 0.0 }
}

/// Writes the global observation of `world` into `out` (exactly
/// [`World::global_obs_dim`] long).
pub fn write_global(world: &World, out: &mut [f32]) -> Result<(), ObservationError> {
    let expected = world.global_obs_dim();
    if out.len() != expected {
        return Err(ObservationError {
            expected,
            got: out.len(),
        });
    }
    let h = world.geometry().half_extent;
    let v_max = world.scenario().max_speed_mps;
    let (targets, rest) = out.split_at_mut(PER_TARGET * world.targets().len());
    let (mines, uavs) = rest.split_at_mut(PER_MINE * world.mines().len());
    for (o, t) in targets.chunks_exact_mut(PER_TARGET).zip(world.targets()) {
        o[0] = t.centre.x / h.x;
        o[1] = t.centre.y / h.y;
        o[2] = flag(t.is_operational());
    }
    for (o, m) in mines.chunks_exact_mut(PER_MINE).zip(world.mines()) {
        match m.status {
            MineStatus::Hidden => o.copy_from_slice(&[-1.0, -1.0, 1.0]),
            MineStatus::Found | MineStatus::Destroyed => {
                o[0] = m.position.x / h.x;
                o[1] = m.position.y / h.y;
                o[2] = flag(m.status == MineStatus::Found);
            }
        }
    }
    for (o, u) in uavs.chunks_exact_mut(PER_UAV).zip(world.uavs()) {
        o[0] = flag(u.status == UavStatus::Operational);
        o[1] = u.position.x / h.x;
        o[2] = u.position.y / h.y;
        o[3] = u.position.z / h.z;
        o[4] = u.velocity.x / v_max;
        o[5] = u.velocity.y / v_max;
        o[6] = u.velocity.z / v_max;
    }
    Ok(())
}
