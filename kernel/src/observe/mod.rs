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
//!
//! Under mission rules that bring UAVs home or give them batteries
//! ([`MissionRules::extends_observation`](crate::MissionRules::extends_observation)),
//! a mission block follows (length `5N + 1`):
//!
//! | part | per entity | values |
//! |---|---|---|
//! | UAVs, index order | 5 | `(x - bx)/floor(L/2)`, `(y - by)/floor(B/2)`, `(z - bz)/floor(H/2)` (the base box's centre `b`), energy left / capacity (1 without batteries), 1 landed / 0 |
//! | phase | 1 | 0 while a target stands, 1 once every target has fallen (time to go home) |

use core::fmt;

use glam::Vec3;

pub(crate) mod pad;

use crate::state::{Mine, MineStatus, Target, Uav, UavStatus};

/// Values per target.
pub const PER_TARGET: usize = 3;
/// Values per mine.
pub const PER_MINE: usize = 3;
/// Values per UAV.
pub const PER_UAV: usize = 7;

/// Values per UAV in the mission block.
pub const PER_UAV_MISSION: usize = 5;

/// Length of the global observation for `uavs`, `mines`, `targets`, without
/// the mission block.
pub const fn global_obs_dim(uavs: usize, mines: usize, targets: usize) -> usize {
    PER_TARGET * targets + PER_MINE * mines + PER_UAV * uavs
}

/// Length of the mission block for `uavs`: 5 per UAV and the phase.
pub const fn mission_block_dim(uavs: usize) -> usize {
    PER_UAV_MISSION * uavs + 1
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
    /// What the mission block measures against, when observations carry it.
    pub mission: Option<MissionFrame>,
}

/// The base and the battery, for the mission block.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct MissionFrame {
    /// Centre of the base box, metres.
    pub base_centre: Vec3,
    /// Battery capacity, joules; infinite without batteries.
    pub capacity_j: f32,
}

/// A UAV's mission entry: base-relative position, energy fraction, landed.
pub(crate) fn uav_mission(
    p: Vec3,
    energy_j: f32,
    home: bool,
    h: Vec3,
    m: &MissionFrame,
) -> [f32; PER_UAV_MISSION] {
    let d = p - m.base_centre;
    let energy = if m.capacity_j.is_finite() {
        energy_j / m.capacity_j
    } else {
        1.0
    };
    [d.x / h.x, d.y / h.y, d.z / h.z, energy, flag(home)]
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
    let core = global_obs_dim(uavs.len(), mines.len(), targets.len());
    let expected = core + scale.mission.map_or(0, |_| mission_block_dim(uavs.len()));
    if out.len() != expected {
        return Err(ObservationError {
            expected,
            got: out.len(),
        });
    }
    let (out, block) = out.split_at_mut(core);
    if let Some(m) = &scale.mission {
        let (per_uav, phase) = block.split_at_mut(PER_UAV_MISSION * uavs.len());
        for (o, u) in per_uav.chunks_exact_mut(PER_UAV_MISSION).zip(uavs) {
            let home = u.status == UavStatus::Landed;
            o.copy_from_slice(&uav_mission(
                u.position,
                u.energy_j,
                home,
                scale.half_extent,
                m,
            ));
        }
        phase[0] = flag(targets.iter().all(|t| !t.is_operational()));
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
        let live = u.is_alive();
        o.copy_from_slice(&uav(live, u.position, u.velocity, scale));
    }
    Ok(())
}
