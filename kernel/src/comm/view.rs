//! A UAV's local view: its own state exactly, what it sensed itself at once,
//! everything else as of the last broadcast it received.
//!
//! Observation layout (length `3T + 3M + 7N + 1`), each value an f32:
//!
//! | offset | part | values |
//! |---|---|---|
//! | 0 | own state | live 1/0, `x/floor(L/2)`, `y/floor(B/2)`, `z/floor(H/2)`, `vx/V`, `vy/V`, `vz/V` |
//! | 7 | targets, index order | `x/floor(L/2)`, `y/floor(B/2)`, 1 operational / 0 known destroyed |
//! | 7 + 3T | mines, index order | unknown: `-1, -1, 1`; found: `x, y` normalized, `1`; destroyed: `x, y`, `0` |
//! | 7 + 3T + 3M | teammates, index order, self skipped | as last heard: live, position, velocity, normalized as the own state |
//! | 3T + 3M + 7N | broadcast age | `min(steps since the last broadcast received / K, 1)` |
//!
//! Under mission rules that extend observations, a mission block follows
//! (length `5N + 1`): the own entry, then the teammates' (index order, self
//! skipped, as last heard), each base-relative position, energy fraction and
//! landed flag as in the global mission block, then the phase as this UAV
//! knows it (1 once it knows every target fallen).
//!
//! Targets, mines and teammates use the global observation's encoding, so with
//! K = 1 and a perfect link they equal the global observation's entries.
//!
//! The view keeps those parts of its observation already normalized, updating
//! them when its knowledge changes, so writing an observation each step costs
//! the own state and a copy.

use glam::Vec3;
use heapless::Vec;

use super::message::{Broadcast, KnownMine, Report, UavRecord};
use crate::observe::{
    self, MissionFrame, ObservationError, PER_MINE, PER_TARGET, PER_UAV, PER_UAV_MISSION, Scale,
};
use crate::scenario::geometry::Geometry;
use crate::scenario::{ConfigError, Scenario};
use crate::state::{Uav, UavStatus};
use crate::step::events::EntitySet;
use crate::world::World;
use crate::{MAX_MINES, MAX_TARGETS, MAX_UAVS};

pub use crate::observe::local_obs_dim;

/// A broadcast's UAV records as observation entries; see [`LocalView::normalize_records`].
#[derive(Clone, Debug, PartialEq)]
pub struct NormalizedRecords<const UAVS: usize = MAX_UAVS> {
    values: [[f32; PER_UAV]; UAVS],
}

/// What a view starts from.
struct Start<const UAVS: usize, const TARGETS: usize> {
    step: u32,
    teammates: Vec<UavRecord, UAVS>,
    target_centres: Vec<Vec3, TARGETS>,
    num_mines: usize,
    scale: Scale,
}

/// What one UAV knows, in a fleet of capacities `UAVS`, `MINES`, `TARGETS`
/// (those of its [`World`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LocalView<
    const UAVS: usize = MAX_UAVS,
    const MINES: usize = MAX_MINES,
    const TARGETS: usize = MAX_TARGETS,
> {
    uav: usize,
    own: Uav,
    step: u32,
    last_broadcast: u32,
    period_steps: u32,
    target_centres: Vec<Vec3, TARGETS>,
    targets_destroyed: EntitySet,
    mines: Vec<KnownMine, MINES>,
    teammates: Vec<UavRecord, UAVS>,
    scale: Scale,
    /// Each target's observation entry, normalized.
    target_entries: Vec<[f32; PER_TARGET], TARGETS>,
    /// Each mine's observation entry, normalized.
    mine_entries: Vec<[f32; PER_MINE], MINES>,
    /// Each teammate's observation entry, normalized, by UAV index (this
    /// UAV's own slot unused).
    teammate_entries: Vec<[f32; PER_UAV], UAVS>,
}

impl<const UAVS: usize, const MINES: usize, const TARGETS: usize> LocalView<UAVS, MINES, TARGETS> {
    /// The view of UAV `uav` in a freshly reset world: everyone's start state,
    /// the targets of the mission, no mine; stamped as a broadcast at the reset step.
    pub fn new(world: &World<UAVS, MINES, TARGETS>, uav: usize, period_steps: u32) -> Self {
        let start = Start {
            step: world.steps(),
            teammates: UavRecord::all_of(world),
            target_centres: world.targets().iter().map(|t| t.centre).collect(),
            num_mines: world.mines().len(),
            scale: world.scale(),
        };
        Self::from_start(start, uav, period_steps)
    }

    /// The view UAV `uav` starts a mission with on board, from what it is told
    /// before take-off: the scenario (validated) and the targets' ground
    /// positions (x, y, metres). The same view [`LocalView::new`] gives for a
    /// world freshly reset to that scenario and those targets, bit for bit.
    pub fn at_start(
        scenario: &Scenario,
        targets: &[[f32; 2]],
        uav: usize,
    ) -> Result<Self, ConfigError> {
        scenario.validate()?;
        scenario.check_capacity(UAVS, MINES, TARGETS)?;
        if uav >= scenario.num_uavs {
            return Err(ConfigError::Mismatch {
                field: "uav",
                value: uav,
                expected: scenario.num_uavs,
            });
        }
        if targets.len() != scenario.num_targets {
            return Err(ConfigError::Mismatch {
                field: "targets",
                value: targets.len(),
                expected: scenario.num_targets,
            });
        }
        let g = Geometry::new(scenario);
        let start = Start {
            step: 0,
            teammates: g
                .start_slots()
                .map(|position| UavRecord {
                    heard_step: 0,
                    status: UavStatus::Operational,
                    energy_j: scenario
                        .rules
                        .battery
                        .map_or(f32::INFINITY, |b| b.capacity_j),
                    position,
                    velocity: Vec3::ZERO,
                })
                .collect(),
            target_centres: targets
                .iter()
                .map(|&[x, y]| Vec3::new(x, y, g.target_centre_z))
                .collect(),
            num_mines: scenario.num_mines,
            scale: g.observation_scale(scenario),
        };
        Ok(Self::from_start(
            start,
            uav,
            scenario.broadcast_period_steps,
        ))
    }

    fn from_start(start: Start<UAVS, TARGETS>, uav: usize, period_steps: u32) -> Self {
        let r = start.teammates[uav];
        let mut view = Self {
            uav,
            own: Uav {
                position: r.position,
                velocity: r.velocity,
                status: r.status,
                energy_j: r.energy_j,
            },
            step: start.step,
            last_broadcast: start.step,
            period_steps: period_steps.max(1),
            target_centres: start.target_centres,
            targets_destroyed: EntitySet::EMPTY,
            mines: (0..start.num_mines).map(|_| KnownMine::Unknown).collect(),
            teammates: start.teammates,
            scale: start.scale,
            target_entries: Vec::new(),
            mine_entries: Vec::new(),
            teammate_entries: Vec::new(),
        };
        let _ = view
            .target_entries
            .resize(view.target_centres.len(), [0.0; PER_TARGET]);
        let _ = view.mine_entries.resize(view.mines.len(), [0.0; PER_MINE]);
        let _ = view
            .teammate_entries
            .resize(view.teammates.len(), [0.0; PER_UAV]);
        for k in 0..view.target_centres.len() {
            view.write_target(k);
        }
        for k in 0..view.mines.len() {
            view.write_mine(k);
        }
        for j in 0..view.teammates.len() {
            view.write_teammate(j);
        }
        view
    }

    fn write_target(&mut self, k: usize) {
        let operational = !self.targets_destroyed.contains(k);
        self.target_entries[k] = observe::target(self.target_centres[k], operational, &self.scale);
    }

    fn write_mine(&mut self, k: usize) {
        self.mine_entries[k] = match self.mines[k] {
            KnownMine::Unknown => observe::mine(None, false, &self.scale),
            KnownMine::Found(p) => observe::mine(Some(p), false, &self.scale),
            KnownMine::Destroyed(p) => observe::mine(Some(p), true, &self.scale),
        };
    }

    fn write_teammate(&mut self, j: usize) {
        let r = self.teammates[j];
        let live = r.status != UavStatus::Destroyed;
        let values = observe::uav(live, r.position, r.velocity, &self.scale);
        self.put_teammate(j, &values);
    }

    fn put_teammate(&mut self, j: usize, values: &[f32; PER_UAV]) {
        if j != self.uav {
            self.teammate_entries[j] = *values;
        }
    }

    /// The observation entries of a broadcast's UAV records, normalized as this
    /// view normalizes them. Views of one fleet normalize alike, so a simulator
    /// computes this once per broadcast and hands it to every receiver.
    pub fn normalize_records(&self, b: &Broadcast<UAVS, MINES>) -> NormalizedRecords<UAVS> {
        let mut values = [[0.0; PER_UAV]; UAVS];
        for (v, r) in values.iter_mut().zip(&b.uavs) {
            let live = r.status != UavStatus::Destroyed;
            *v = observe::uav(live, r.position, r.velocity, &self.scale);
        }
        NormalizedRecords { values }
    }

    fn learn_mine(&mut self, k: usize, known: KnownMine) {
        if self.mines[k].upgrade(known) {
            self.write_mine(k);
        }
    }

    fn learn_targets(&mut self, destroyed: EntitySet) {
        let known = self.targets_destroyed;
        self.targets_destroyed = known.union(destroyed.below(self.target_centres.len()));
        for k in self
            .targets_destroyed
            .iter()
            .filter(|&k| !known.contains(k))
        {
            self.write_target(k);
        }
    }

    /// Takes in what this UAV sensed in a step, as its own report of that
    /// step carries it: its state, the mines inside its detection sphere, the
    /// mine it triggered, the targets it destroyed. On board, this is all a
    /// UAV learns by itself; the rest comes with broadcasts.
    pub fn sense(&mut self, own: &Report<MINES>) {
        self.step = own.step;
        self.own = Uav {
            position: own.position,
            velocity: own.velocity,
            status: own.status,
            energy_j: own.energy_j,
        };
        for s in &own.mines {
            let known = if s.destroyed {
                KnownMine::Destroyed(s.position)
            } else {
                KnownMine::Found(s.position)
            };
            if (s.index as usize) < self.mines.len() {
                self.learn_mine(s.index as usize, known);
            }
        }
        self.learn_targets(own.targets_destroyed);
    }

    /// Merges a broadcast. Knowledge only moves forward: a late broadcast does
    /// not undo newer news.
    pub fn receive(&mut self, b: &Broadcast<UAVS, MINES>) {
        let normalized = self.normalize_records(b);
        self.receive_normalized(b, &normalized);
    }

    /// [`LocalView::receive`] with the records already normalized by
    /// [`LocalView::normalize_records`] of a view of the same fleet.
    pub fn receive_normalized(
        &mut self,
        b: &Broadcast<UAVS, MINES>,
        normalized: &NormalizedRecords<UAVS>,
    ) {
        for j in 0..self.teammates.len().min(b.uavs.len()) {
            if j != self.uav && b.uavs[j].heard_step >= self.teammates[j].heard_step {
                self.teammates[j] = b.uavs[j];
                self.put_teammate(j, &normalized.values[j]);
            }
        }
        self.learn_targets(b.targets_destroyed);
        for k in 0..self.mines.len().min(b.mines.len()) {
            self.learn_mine(k, b.mines[k]);
        }
        self.last_broadcast = self.last_broadcast.max(b.step);
    }

    /// This UAV's index.
    pub fn uav(&self) -> usize {
        self.uav
    }

    /// Its own state, exact.
    pub fn own(&self) -> &Uav {
        &self.own
    }

    /// Centres of the mission's targets, metres.
    pub fn target_centres(&self) -> &[Vec3] {
        &self.target_centres
    }

    /// Targets this UAV knows destroyed.
    pub fn targets_destroyed(&self) -> EntitySet {
        self.targets_destroyed
    }

    /// What this UAV knows of each mine.
    pub fn mines(&self) -> &[KnownMine] {
        &self.mines
    }

    /// Every UAV as last heard (this UAV's own entry is its state at the reset).
    pub fn teammates(&self) -> &[UavRecord] {
        &self.teammates
    }

    /// Steps since the last broadcast this UAV received.
    pub fn broadcast_age(&self) -> u32 {
        // A broadcast stamped later than the UAV's own last step (received
        // before its report of that step) is as fresh as can be: age 0.
        self.step.saturating_sub(self.last_broadcast)
    }

    /// Whether its observation carries the mission block (the scenario's
    /// rules extend observations).
    pub fn has_mission_block(&self) -> bool {
        self.scale.mission.is_some()
    }

    /// Length of its observation.
    pub fn obs_dim(&self) -> usize {
        self.core_dim()
            + self
                .scale
                .mission
                .map_or(0, |_| observe::mission_block_dim(self.teammates.len()))
    }

    /// Length of its observation without the mission block.
    fn core_dim(&self) -> usize {
        local_obs_dim(
            self.teammates.len(),
            self.mines.len(),
            self.target_centres.len(),
        )
    }

    /// Writes the mission block (layout in the module docs) into `out`.
    fn write_mission_block(&self, m: &MissionFrame, out: &mut [f32]) {
        let h = self.scale.half_extent;
        let own_home = self.own.status == UavStatus::Landed;
        let (own, rest) = out.split_at_mut(PER_UAV_MISSION);
        own.copy_from_slice(&observe::uav_mission(
            self.own.position,
            self.own.energy_j,
            own_home,
            h,
            m,
        ));
        let (mates, phase) = rest.split_at_mut(rest.len() - 1);
        let others = self
            .teammates
            .iter()
            .enumerate()
            .filter(|&(j, _)| j != self.uav);
        for (o, (_, r)) in mates.chunks_exact_mut(PER_UAV_MISSION).zip(others) {
            let home = r.status == UavStatus::Landed;
            o.copy_from_slice(&observe::uav_mission(r.position, r.energy_j, home, h, m));
        }
        let all_down = self.targets_destroyed.len() == self.target_centres.len();
        phase[0] = if all_down { 1.0 } else { 0.0 };
    }

    /// Writes its observation (layout in the module docs) into `out`.
    pub fn write_observation(&self, out: &mut [f32]) -> Result<(), ObservationError> {
        let expected = self.obs_dim();
        if out.len() != expected {
            return Err(ObservationError {
                expected,
                got: out.len(),
            });
        }
        let (out, block) = out.split_at_mut(self.core_dim());
        if let Some(m) = &self.scale.mission {
            self.write_mission_block(m, block);
        }
        let (own, rest) = out.split_at_mut(PER_UAV);
        own.copy_from_slice(&observe::uav(
            self.own.is_alive(),
            self.own.position,
            self.own.velocity,
            &self.scale,
        ));
        let (body, age) = rest.split_at_mut(rest.len() - 1);
        let (targets, body) = body.split_at_mut(PER_TARGET * self.target_entries.len());
        targets.copy_from_slice(self.target_entries.as_flattened());
        let (mines, mates) = body.split_at_mut(PER_MINE * self.mine_entries.len());
        mines.copy_from_slice(self.mine_entries.as_flattened());
        let (before, after) = mates.split_at_mut(PER_UAV * self.uav);
        before.copy_from_slice(self.teammate_entries[..self.uav].as_flattened());
        after.copy_from_slice(self.teammate_entries[self.uav + 1..].as_flattened());
        let periods = self.broadcast_age() as f32 / self.period_steps as f32;
        age[0] = periods.min(1.0);
        Ok(())
    }
}
