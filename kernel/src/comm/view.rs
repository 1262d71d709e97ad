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
//! Targets, mines and teammates use the global observation's encoding, so with
//! K = 1 and a perfect link they equal the global observation's entries.
//!
//! The view keeps those parts of its observation already normalized, updating
//! them when its knowledge changes, so writing an observation each step costs
//! the own state and a copy.

use glam::Vec3;
use heapless::Vec;

use super::message::{Broadcast, KnownMine, UavRecord};
use crate::events::{EntitySet, Events};
use crate::observe::ObservationError;
use crate::sensing;
use crate::state::{Uav, UavStatus};
use crate::world::World;
use crate::{MAX_MINES, MAX_TARGETS, MAX_UAVS};

/// Most values of the cached part of an observation: targets, mines, teammates.
const BODY_CAPACITY: usize = 3 * MAX_TARGETS + 3 * MAX_MINES + 7 * (MAX_UAVS - 1);

/// Length of a local observation for `uavs`, `mines`, `targets`.
pub const fn local_obs_dim(uavs: usize, mines: usize, targets: usize) -> usize {
    7 + 3 * targets + 3 * mines + 7 * (uavs - 1) + 1
}

/// A broadcast's UAV records as observation entries; see [`LocalView::normalize_records`].
#[derive(Clone, Debug, PartialEq)]
pub struct NormalizedRecords {
    values: [[f32; 7]; MAX_UAVS],
}

/// What one UAV knows.
#[derive(Clone, Debug, PartialEq)]
pub struct LocalView {
    uav: usize,
    own: Uav,
    step: u32,
    last_broadcast: u32,
    period_steps: u32,
    target_centres: Vec<Vec3, MAX_TARGETS>,
    targets_destroyed: EntitySet,
    mines: Vec<KnownMine, MAX_MINES>,
    teammates: Vec<UavRecord, MAX_UAVS>,
    half_extent: Vec3,
    max_speed: f32,
    /// Targets, mines and teammates, normalized as in the observation.
    body: Vec<f32, BODY_CAPACITY>,
}

impl LocalView {
    /// The view of UAV `uav` in a freshly reset world: everyone's start state,
    /// the targets of the mission, no mine; stamped as a broadcast at the reset step.
    pub fn new(world: &World, uav: usize, period_steps: u32) -> Self {
        let teammates = UavRecord::all_of(world);
        let mut view = Self {
            uav,
            own: world.uavs()[uav],
            step: world.steps(),
            last_broadcast: world.steps(),
            period_steps: period_steps.max(1),
            target_centres: world.targets().iter().map(|t| t.centre).collect(),
            targets_destroyed: EntitySet::EMPTY,
            mines: world.mines().iter().map(|_| KnownMine::Unknown).collect(),
            teammates,
            half_extent: world.geometry().half_extent,
            max_speed: world.scenario().max_speed_mps,
            body: Vec::new(),
        };
        let len = view.obs_dim() - 8;
        let _ = view.body.resize(len, 0.0);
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
        let (c, h) = (self.target_centres[k], self.half_extent);
        let alive = if self.targets_destroyed.contains(k) {
            0.0
        } else {
            1.0
        };
        self.body[3 * k..3 * k + 3].copy_from_slice(&[c.x / h.x, c.y / h.y, alive]);
    }

    fn write_mine(&mut self, k: usize) {
        let h = self.half_extent;
        let o = 3 * self.target_centres.len() + 3 * k;
        let values = match self.mines[k] {
            KnownMine::Unknown => [-1.0, -1.0, 1.0],
            KnownMine::Found([x, y]) => [x / h.x, y / h.y, 1.0],
            KnownMine::Destroyed([x, y]) => [x / h.x, y / h.y, 0.0],
        };
        self.body[o..o + 3].copy_from_slice(&values);
    }

    fn write_teammate(&mut self, j: usize) {
        let r = self.teammates[j];
        let mut values = [0.0; 7];
        write_uav(
            &mut values,
            r.live,
            r.position,
            r.velocity,
            self.half_extent,
            self.max_speed,
        );
        self.put_teammate(j, &values);
    }

    fn put_teammate(&mut self, j: usize, values: &[f32; 7]) {
        if j == self.uav {
            return;
        }
        let slot = if j < self.uav { j } else { j - 1 };
        let o = 3 * self.target_centres.len() + 3 * self.mines.len() + 7 * slot;
        self.body[o..o + 7].copy_from_slice(values);
    }

    /// The observation entries of a broadcast's UAV records, normalized as this
    /// view normalizes them. Views of one fleet normalize alike, so a simulator
    /// computes this once per broadcast and hands it to every receiver.
    pub fn normalize_records(&self, b: &Broadcast) -> NormalizedRecords {
        let mut values = [[0.0; 7]; MAX_UAVS];
        for (v, r) in values.iter_mut().zip(&b.uavs) {
            write_uav(
                v,
                r.live,
                r.position,
                r.velocity,
                self.half_extent,
                self.max_speed,
            );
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

    /// Takes in what this UAV senses after a world step: its own state, the
    /// mines inside its detection range, the targets it destroyed, the mine it
    /// triggered. Returns (mines sensed, targets destroyed) for its report.
    pub fn sense(&mut self, world: &World, events: &Events) -> (EntitySet, EntitySet) {
        self.step = world.steps();
        self.own = world.uavs()[self.uav];
        for k in events.mines_triggered_by[self.uav].iter() {
            let p = world.mines()[k].position;
            self.learn_mine(k, KnownMine::Destroyed([p.x, p.y]));
        }
        if !self.own.is_live() {
            return (EntitySet::EMPTY, EntitySet::EMPTY);
        }
        let seen = sensed_mines(world, self.uav);
        for k in seen.iter() {
            let p = world.mines()[k].position;
            self.learn_mine(k, KnownMine::Found([p.x, p.y]));
        }
        let destroyed = destroyed_by(world, self.uav, events);
        self.learn_targets(destroyed);
        (seen, destroyed)
    }

    /// Merges a broadcast. Knowledge only moves forward: a late broadcast does
    /// not undo newer news.
    pub fn receive(&mut self, b: &Broadcast) {
        let normalized = self.normalize_records(b);
        self.receive_normalized(b, &normalized);
    }

    /// [`LocalView::receive`] with the records already normalized by
    /// [`LocalView::normalize_records`] of a view of the same fleet.
    pub fn receive_normalized(&mut self, b: &Broadcast, normalized: &NormalizedRecords) {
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
        self.step - self.last_broadcast
    }

    /// Length of its observation.
    pub fn obs_dim(&self) -> usize {
        local_obs_dim(
            self.teammates.len(),
            self.mines.len(),
            self.target_centres.len(),
        )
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
        let (own, rest) = out.split_at_mut(7);
        write_uav(
            own,
            self.own.status == UavStatus::Operational,
            self.own.position,
            self.own.velocity,
            self.half_extent,
            self.max_speed,
        );
        let (body, age) = rest.split_at_mut(rest.len() - 1);
        body.copy_from_slice(&self.body);
        let periods = self.broadcast_age() as f32 / self.period_steps as f32;
        age[0] = periods.min(1.0);
        Ok(())
    }
}

fn write_uav(o: &mut [f32], live: bool, p: Vec3, v: Vec3, h: Vec3, max_speed: f32) {
    o[0] = if live { 1.0 } else { 0.0 };
    o[1] = p.x / h.x;
    o[2] = p.y / h.y;
    o[3] = p.z / h.z;
    o[4] = v.x / max_speed;
    o[5] = v.y / max_speed;
    o[6] = v.z / max_speed;
}

/// Mines not destroyed whose body is inside live UAV `uav`'s detection sphere.
///
/// After a world step every such mine is `Found` (the step's detection phase
/// marks each hidden mine inside a live UAV's sphere), so only found mines
/// need the distance test.
pub fn sensed_mines(world: &World, uav: usize) -> EntitySet {
    let p = world.uavs()[uav].position;
    let d2 = world.geometry().detect_d2;
    let mut seen = EntitySet::EMPTY;
    for (k, m) in world.mines().iter().enumerate() {
        if m.status == crate::MineStatus::Found && sensing::distance2(p, m.position) <= d2 {
            seen.insert(k);
        }
    }
    seen
}

/// Targets destroyed this step that live UAV `uav` reached.
pub fn destroyed_by(world: &World, uav: usize, events: &Events) -> EntitySet {
    let p = world.uavs()[uav].position;
    let g = world.geometry();
    let test = world.scenario().fidelity.target_test;
    let mut mine = EntitySet::EMPTY;
    for k in events.targets_destroyed.iter() {
        if sensing::reaches_target(p, world.targets()[k].centre, g, test) {
            mine.insert(k);
        }
    }
    mine
}
