//! The world: state, reset, and the step pipeline.

use core::fmt;

use heapless::Vec;

use crate::hash::Fnv1a;
use crate::observe::{self, ObservationError};
use crate::scenario::fidelity::ContactResponse;
use crate::scenario::geometry::Geometry;
use crate::scenario::layout::{Layout, LayoutError};
use crate::scenario::rules::Homecoming;
use crate::scenario::{ConfigError, Scenario};
use crate::state::{Mine, MineStatus, Target, TargetStatus, Uav, UavStatus};
use crate::step::episode::{EndReason, EndRule, EpisodeStats};
use crate::step::events::{Events, Sensed};
use crate::step::physics::{self, ActionComponent, Limits};
use crate::step::reward::{PerUavSums, Proximity};
use crate::step::sensing;
use crate::terms::RewardTerms;
use crate::{ACTION_DIM_PER_UAV, MAX_ENTITIES, MAX_MINES, MAX_TARGETS, MAX_UAVS, Vec3};

/// A scenario or a layout that a world refuses.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum WorldError {
    /// The scenario is invalid.
    Config(ConfigError),
    /// The layout does not fit the scenario.
    Layout(LayoutError),
}

impl fmt::Display for WorldError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Config(e) => write!(f, "invalid scenario: {e}"),
            Self::Layout(e) => write!(f, "invalid layout: {e}"),
        }
    }
}

impl core::error::Error for WorldError {}

impl From<ConfigError> for WorldError {
    fn from(e: ConfigError) -> Self {
        Self::Config(e)
    }
}

impl From<LayoutError> for WorldError {
    fn from(e: LayoutError) -> Self {
        Self::Layout(e)
    }
}

/// A step that cannot be taken.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StepError {
    /// The episode has ended; call a reset first.
    EpisodeOver(EndReason),
    /// The action slice must hold 3 values per UAV.
    WrongActionLength {
        /// `3 * num_uavs`.
        expected: usize,
        /// Length given.
        got: usize,
    },
}

impl fmt::Display for StepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::EpisodeOver(r) => write!(f, "the episode is over ({r}): reset the world first"),
            Self::WrongActionLength { expected, got } => {
                write!(
                    f,
                    "expected {expected} action values (3 per UAV), got {got}"
                )
            }
        }
    }
}

impl core::error::Error for StepError {}

/// A UAV placement that [`World::place_uav`] refuses.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PlacementError {
    /// No UAV has this index.
    NoSuchUav {
        /// Index given.
        index: usize,
    },
    /// The UAV is destroyed; destroyed UAVs stay where they fell.
    Destroyed {
        /// Index given.
        index: usize,
    },
    /// The UAV has landed in the base; landed UAVs stay there.
    Landed {
        /// Index given.
        index: usize,
    },
    /// The position is non-finite or outside the arena box.
    PositionOutsideArena,
    /// The velocity is non-finite or exceeds the speed bound on some axis.
    VelocityOutOfBounds,
}

impl fmt::Display for PlacementError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::NoSuchUav { index } => write!(f, "there is no UAV {index}"),
            Self::Destroyed { index } => write!(f, "UAV {index} is destroyed and cannot be moved"),
            Self::Landed { index } => write!(f, "UAV {index} has landed and cannot be moved"),
            Self::PositionOutsideArena => f.write_str("the position is not inside the arena box"),
            Self::VelocityOutOfBounds => {
                f.write_str("the velocity exceeds max_speed_mps on some axis, or is not finite")
            }
        }
    }
}

impl core::error::Error for PlacementError {}

/// What one step produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// The weighted sum of the terms ([`RewardTerms::total`], f64) rounded
    /// once to f32: within half an f32 ulp of the exact f64 sum.
    pub reward: f32,
    /// The reward terms, unweighted.
    pub terms: RewardTerms,
    /// What happened.
    pub events: Events,
    /// Set when this step ended the episode.
    pub end: Option<EndReason>,
}

/// The simulated world of one episode. Always holds a valid, reset state.
///
/// `UAVS`, `MINES` and `TARGETS` are its capacities (at most
/// [`MAX_ENTITIES`](crate::MAX_ENTITIES) each): a scenario whose counts exceed
/// them is refused. The counts, not the capacities, decide every bit of a step.
#[derive(Clone, Debug)]
pub struct World<
    const UAVS: usize = MAX_UAVS,
    const MINES: usize = MAX_MINES,
    const TARGETS: usize = MAX_TARGETS,
> {
    scenario: Scenario,
    geometry: Geometry,
    limits: Limits,
    uavs: Vec<Uav, UAVS>,
    targets: Vec<Target, TARGETS>,
    mines: Vec<Mine, MINES>,
    stats: EpisodeStats,
    /// What each UAV sensed in the last step (empty after a reset).
    sensed: Vec<Sensed, UAVS>,
}

impl<const UAVS: usize, const MINES: usize, const TARGETS: usize> World<UAVS, MINES, TARGETS> {
    /// A world of `scenario`, reset to `layout`.
    pub fn new(scenario: Scenario, layout: &Layout) -> Result<Self, WorldError> {
        let mut world = Self::unset();
        world.reconfigure(scenario, layout)?;
        Ok(world)
    }

    /// A world with nothing in it, for a [`crate::MissionSlot`] only (a
    /// constant, so that a slot can be a `static`); never handed out before
    /// [`World::reconfigure`] makes it a valid, reset world.
    pub(crate) const fn unset() -> Self {
        const {
            assert!(UAVS <= MAX_ENTITIES && MINES <= MAX_ENTITIES && TARGETS <= MAX_ENTITIES);
        }
        Self {
            scenario: Scenario::UNSET,
            geometry: Geometry::UNSET,
            limits: Limits {
                lo: Vec3::ZERO,
                hi: Vec3::ZERO,
                max_speed: 0.0,
                dt: 0.0,
            },
            uavs: Vec::new(),
            targets: Vec::new(),
            mines: Vec::new(),
            stats: EpisodeStats::ZERO,
            sensed: Vec::new(),
        }
    }

    /// Makes this world, in place, one of `scenario` reset to `layout`. On
    /// error it is unchanged.
    pub(crate) fn reconfigure(
        &mut self,
        scenario: Scenario,
        layout: &Layout,
    ) -> Result<(), WorldError> {
        scenario.validate()?;
        scenario.check_capacity(UAVS, MINES, TARGETS)?;
        let geometry = Geometry::new(&scenario);
        layout.check(&scenario, &geometry)?;
        self.limits = Limits {
            lo: geometry.lo,
            hi: geometry.hi,
            max_speed: scenario.max_speed_mps,
            dt: scenario.dt_s,
        };
        self.scenario = scenario;
        self.geometry = geometry;
        self.reset(layout)?;
        Ok(())
    }

    /// A world of `scenario`, reset to the layout drawn from `seed`.
    pub fn seeded(scenario: Scenario, seed: u64) -> Result<Self, WorldError> {
        scenario.validate()?;
        scenario.check_capacity(UAVS, MINES, TARGETS)?;
        let layout = Layout::seeded(&scenario, seed)?;
        Self::new(scenario, &layout)
    }

    /// Starts a new episode on `layout`. On error the world is unchanged.
    pub fn reset(&mut self, layout: &Layout) -> Result<(), LayoutError> {
        layout.check(&self.scenario, &self.geometry)?;
        let g = &self.geometry;
        self.targets.clear();
        for &[x, y] in &layout.targets {
            let _ = self.targets.push(Target {
                centre: Vec3::new(x, y, g.target_centre_z),
                status: TargetStatus::Operational,
            });
        }
        self.mines.clear();
        for &[x, y] in &layout.mines {
            let _ = self.mines.push(Mine {
                position: Vec3::new(x, y, g.ground_z),
                status: MineStatus::Hidden,
            });
        }
        self.uavs.clear();
        let energy_j = self
            .scenario
            .rules
            .battery
            .map_or(f32::INFINITY, |b| b.capacity_j);
        for slot in g.start_slots() {
            let _ = self.uavs.push(Uav {
                position: slot,
                velocity: Vec3::ZERO,
                status: UavStatus::Operational,
                energy_j,
            });
        }
        self.stats = EpisodeStats {
            uavs_live: self.uavs.len() as u32,
            ..EpisodeStats::default()
        };
        self.sensed.clear();
        let _ = self.sensed.resize(self.uavs.len(), Sensed::NOTHING);
        Ok(())
    }

    /// Starts a new episode on the layout drawn from `seed`. On error the world is unchanged.
    pub fn reset_seeded(&mut self, seed: u64) -> Result<(), LayoutError> {
        let layout = Layout::seeded(&self.scenario, seed)?;
        self.reset(&layout)
    }

    /// Advances one step of `dt_s` seconds. `actions` holds 3 normalized
    /// accelerations (x, y, z, nominally in [-1, 1]) per UAV, in UAV order;
    /// destroyed UAVs' actions are ignored.
    pub fn step<A: ActionComponent>(&mut self, actions: &[A]) -> Result<StepOutcome, StepError> {
        if let Some(reason) = self.stats.end {
            return Err(StepError::EpisodeOver(reason));
        }
        let expected = ACTION_DIM_PER_UAV * self.uavs.len();
        if actions.len() != expected {
            return Err(StepError::WrongActionLength {
                expected,
                got: actions.len(),
            });
        }
        let mut events = Events::default();
        self.sensed.fill(Sensed::NOTHING);
        let sums = self.move_and_collide(actions, &mut events);
        let f = self.scenario.fidelity;
        events.targets_destroyed = sensing::destroy_targets(
            &mut self.targets,
            &self.uavs,
            &self.geometry,
            f.target_test,
            &mut self.sensed,
        );
        events.mines_found = sensing::discover_mines(
            &mut self.mines,
            &self.uavs,
            self.geometry.detect_d2,
            &mut self.sensed,
        );
        let returning = self.returning();
        if returning {
            self.land(&mut events);
        }
        let mut terms = self.reward(&sums);
        if returning {
            terms.home = self.home_term();
            // Discovery has done its work; paid on the way home it would pay a
            // learner to stay out (the other terms are then all <= 0, with
            // targets_destroyed = 1 against time = -1).
            terms.mines_found = 0.0;
        }
        let reward = terms.total(&self.scenario.reward_weights) as f32;
        let rule = EndRule {
            num_targets: self.targets.len(),
            max_steps: self.scenario.max_steps,
            homecoming: self.scenario.rules.homecoming,
        };
        let end = self.stats.record(&events, reward, &rule);
        Ok(StepOutcome {
            reward,
            terms,
            events,
            end,
        })
    }

    /// Whether the UAVs are on their way home: they must return, and every
    /// target has fallen.
    fn returning(&self) -> bool {
        self.scenario.rules.homecoming == Homecoming::ReturnToBase
            && self.targets.iter().all(|t| !t.is_operational())
    }

    /// Phase 3b, on the way home: every flying UAV inside the base box lands.
    fn land(&mut self, events: &mut Events) {
        for (i, u) in self.uavs.iter_mut().enumerate() {
            if u.is_flying() && self.geometry.in_base(u.position) {
                u.status = UavStatus::Landed;
                u.velocity = Vec3::ZERO;
                events.uavs_landed.insert(i);
            }
        }
    }

    /// The home term: `-sum over flying UAVs of d_base / D / N`, summed in
    /// f64 over the f32 distances.
    fn home_term(&self) -> f64 {
        let g = &self.geometry;
        let mut sum = 0.0;
        for u in self.uavs.iter().filter(|u| u.is_flying()) {
            sum -= f64::from(g.distance_to_base(u.position)) / f64::from(g.diagonal_m);
        }
        sum / self.uavs.len() as f64
    }

    /// Draws the energy of one step at `accel` (m/s^2) from UAV `i`'s battery;
    /// false when the battery cannot supply it (the UAV is then lost with its
    /// battery empty). Always true without batteries.
    fn draw_energy(&mut self, i: usize, accel: Vec3, sums: &mut PerUavSums) -> bool {
        let Some(battery) = self.scenario.rules.battery else {
            return true;
        };
        let need = battery.power_w(accel) * self.scenario.dt_s;
        let uav = &mut self.uavs[i];
        let (drawn, enough) = if need > uav.energy_j {
            (uav.energy_j, false)
        } else {
            (need, true)
        };
        self.stats.energy_used_j += drawn;
        sums.energy_j += f64::from(drawn);
        uav.energy_j = if enough { uav.energy_j - need } else { 0.0 };
        enough
    }

    /// Phase 1: each flying UAV in index order draws its step's energy, moves,
    /// then meets mines and teammates as they are at that moment, then scores
    /// its proximity terms.
    fn move_and_collide<A: ActionComponent>(
        &mut self,
        actions: &[A],
        events: &mut Events,
    ) -> PerUavSums {
        let mut sums = PerUavSums::default();
        for i in 0..self.uavs.len() {
            if !self.uavs[i].is_flying() {
                // Landed UAVs are alive: they count in the live-UAV term.
                sums.live += u32::from(self.uavs[i].is_alive());
                continue;
            }
            let action = &actions[ACTION_DIM_PER_UAV * i..ACTION_DIM_PER_UAV * (i + 1)];
            let (accel, sanitized) = physics::acceleration(action, self.scenario.max_accel_mps2);
            if sanitized {
                events.actions_sanitized.insert(i);
            }
            if !self.draw_energy(i, accel, &mut sums) {
                // Lost where it is (a start slot kept outside the arena comes in).
                let p = physics::clamp_to_arena(self.uavs[i].position, &self.limits);
                self.uavs[i].position = p;
                self.uavs[i].status = UavStatus::Destroyed;
                self.uavs[i].velocity = Vec3::ZERO;
                events.uavs_destroyed.insert(i);
                events.uavs_depleted.insert(i);
                sums.destroyed += 1;
                continue;
            }
            let s = &self.scenario;
            let g = &self.geometry;
            let uav = self.uavs[i];
            let (mut p, v) = physics::integrate(uav.position, uav.velocity, accel, &self.limits);
            self.uavs[i].position = p;
            self.uavs[i].velocity = v;

            // Hits are collected before any is applied.
            let mines_hit = sensing::mines_hit(p, &self.mines, g.mine_hit_d2, s.rules.threat);
            let touched = sensing::uavs_touched(i, p, &self.uavs, g.contact_d2);
            for k in mines_hit.iter() {
                self.mines[k].status = MineStatus::Destroyed;
            }
            let killed = !mines_hit.is_empty();
            if killed {
                self.uavs[i].status = UavStatus::Destroyed;
                self.uavs[i].velocity = Vec3::ZERO;
                events.uavs_destroyed.insert(i);
                self.sensed[i].mines_triggered = mines_hit;
                events.mines_triggered = events.mines_triggered.union(mines_hit);
            }
            if !touched.is_empty() {
                events.uavs_pushed.insert(i);
                events.contacts += touched.len() as u32;
                for j in touched.iter() {
                    p = self.contact_push(p, self.uavs[j].position);
                }
                // A no-op wherever the push stays inside, as the reference's always does.
                p = physics::clamp_to_arena(p, &self.limits);
                self.uavs[i].position = p;
            }
            if killed {
                sums.destroyed += 1;
            } else {
                sums.add_survivor(p, &self.targets, &self.mines, &Proximity::of(s));
            }
        }
        sums
    }

    /// Where a UAV at `p` ends up after touching one at `other`.
    fn contact_push(&self, p: Vec3, other: Vec3) -> Vec3 {
        let push = self.scenario.contact_push_m;
        match self.scenario.fidelity.contact {
            ContactResponse::PushTowardsOrigin => p + -(push * physics::normalize_panda(p)),
            ContactResponse::Separate => {
                let away = physics::normalize_panda(p - other);
                let dir = if away == Vec3::ZERO {
                    -physics::normalize_panda(p)
                } else {
                    away
                };
                p + push * dir
            }
        }
    }

    fn reward(&self, sums: &PerUavSums) -> RewardTerms {
        let targets_down = self.targets.iter().filter(|t| !t.is_operational()).count() as u32;
        let mines_found = self
            .mines
            .iter()
            .filter(|m| m.status == MineStatus::Found)
            .count() as u32;
        let capacity_j = self.scenario.rules.battery.map(|b| f64::from(b.capacity_j));
        sums.terms(
            self.uavs.len(),
            self.targets.len(),
            self.mines.len(),
            targets_down,
            mines_found,
            capacity_j,
        )
    }

    /// Moves live UAV `index` to `position` (m) with `velocity` (m/s), for
    /// scripted set-ups and tests. Contacts are not evaluated until the next step.
    pub fn place_uav(
        &mut self,
        index: usize,
        position: Vec3,
        velocity: Vec3,
    ) -> Result<(), PlacementError> {
        let uav = self
            .uavs
            .get(index)
            .ok_or(PlacementError::NoSuchUav { index })?;
        match uav.status {
            UavStatus::Operational => {}
            UavStatus::Destroyed => return Err(PlacementError::Destroyed { index }),
            UavStatus::Landed => return Err(PlacementError::Landed { index }),
        }
        let l = &self.limits;
        let inside =
            position.is_finite() && position.cmpge(l.lo).all() && position.cmple(l.hi).all();
        if !inside {
            return Err(PlacementError::PositionOutsideArena);
        }
        if !(velocity.is_finite() && velocity.abs().cmple(Vec3::splat(l.max_speed)).all()) {
            return Err(PlacementError::VelocityOutOfBounds);
        }
        self.uavs[index].position = position;
        self.uavs[index].velocity = velocity;
        Ok(())
    }

    /// Writes the global observation into `out`; see [`crate::observe`].
    pub fn write_global_observation(&self, out: &mut [f32]) -> Result<(), ObservationError> {
        observe::write_global(&self.targets, &self.mines, &self.uavs, &self.scale(), out)
    }

    /// What UAV `i` sensed in the last step: the targets it destroyed, the
    /// mines inside its detection sphere (nothing after a reset, or for a
    /// destroyed UAV).
    pub fn sensed_by(&self, i: usize) -> Sensed {
        self.sensed.get(i).copied().unwrap_or(Sensed::NOTHING)
    }

    /// What observations divide positions and velocities by.
    pub(crate) fn scale(&self) -> observe::Scale {
        self.geometry.observation_scale(&self.scenario)
    }

    /// Length of the global observation: `3T + 3M + 7N`, and `5N + 1` more
    /// with the mission block.
    pub fn global_obs_dim(&self) -> usize {
        self.scenario.global_obs_dim()
    }

    /// Length of the joint action: `3N`.
    pub fn action_dim(&self) -> usize {
        ACTION_DIM_PER_UAV * self.uavs.len()
    }

    /// Feeds the dynamic state to `h`: the step count, every UAV's position,
    /// velocity, status and (with batteries) energy, every target's and mine's status. Not the layout
    /// (an episode never moves a target or a mine) nor the statistics.
    pub fn hash_state(&self, h: &mut Fnv1a) {
        h.write_u32(self.stats.steps);
        for u in &self.uavs {
            for v in [u.position, u.velocity] {
                h.write_f32(v.x);
                h.write_f32(v.y);
                h.write_f32(v.z);
            }
            h.write(&[u.status as u8]);
            // Only with batteries: without, the energy is always infinite, and
            // leaving it out keeps the reference's hashes.
            if self.scenario.rules.battery.is_some() {
                h.write_f32(u.energy_j);
            }
        }
        for t in &self.targets {
            h.write(&[t.status as u8]);
        }
        for m in &self.mines {
            h.write(&[m.status as u8]);
        }
    }

    /// The FNV-1a hash of the current state.
    pub fn state_hash(&self) -> u64 {
        let mut h = Fnv1a::new();
        self.hash_state(&mut h);
        h.finish()
    }

    /// The scenario.
    pub fn scenario(&self) -> &Scenario {
        &self.scenario
    }

    /// The derived geometry.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// UAVs, in index order.
    pub fn uavs(&self) -> &[Uav] {
        &self.uavs
    }

    /// Targets, in index order.
    pub fn targets(&self) -> &[Target] {
        &self.targets
    }

    /// Mines, in index order.
    pub fn mines(&self) -> &[Mine] {
        &self.mines
    }

    /// Steps taken in this episode.
    pub fn steps(&self) -> u32 {
        self.stats.steps
    }

    /// Statistics of this episode so far.
    pub fn stats(&self) -> &EpisodeStats {
        &self.stats
    }

    /// Whether the episode has ended.
    pub fn is_done(&self) -> bool {
        self.stats.end.is_some()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::fidelity::Fidelity;

    /// Reference units, one target far away in the -x half, mines as given.
    fn world(fidelity: Fidelity, mines: &[[f32; 2]]) -> World {
        let s = Scenario::reference()
            .with_counts(4, mines.len(), 1)
            .with_fidelity(fidelity);
        World::new(s, &Layout::from_points(&[[-45.0, 45.0]], mines).unwrap()).unwrap()
    }

    const HOLD: [f32; 12] = [0.0; 12];

    #[test]
    fn finished_episodes_refuse_to_step() {
        let mut s = Scenario::reference().with_counts(4, 0, 1);
        s.max_steps = 2;
        let mut w: World =
            World::new(s, &Layout::from_points(&[[-45.0, 45.0]], &[]).unwrap()).unwrap();
        assert_eq!(w.step(&HOLD).unwrap().end, None);
        assert_eq!(w.step(&HOLD).unwrap().end, Some(EndReason::TimeLimit));
        assert_eq!(
            w.step(&HOLD),
            Err(StepError::EpisodeOver(EndReason::TimeLimit))
        );
        assert_eq!(
            <World>::new(s, &Layout::from_points(&[[-45.0, 45.0]], &[]).unwrap())
                .unwrap()
                .step(&[0.0f32; 3]),
            Err(StepError::WrongActionLength {
                expected: 12,
                got: 3
            })
        );
        w.reset_seeded(3).unwrap();
        assert!(w.step(&HOLD).is_ok());
    }

    #[test]
    fn contact_pushes_towards_origin_in_reference_and_apart_when_corrected() {
        for fidelity in [Fidelity::REFERENCE, Fidelity::CORRECTED] {
            let mut w = world(fidelity, &[]);
            // UAV 1 sits 0.8 m in +x of UAV 0; UAV 0 queries first and touches it.
            w.place_uav(0, Vec3::new(20.0, 10.0, 0.0), Vec3::ZERO)
                .unwrap();
            w.place_uav(1, Vec3::new(20.8, 10.0, 0.0), Vec3::ZERO)
                .unwrap();
            let out = w.step(&HOLD).unwrap();
            let p0 = w.uavs()[0].position;
            match fidelity.contact {
                ContactResponse::PushTowardsOrigin => {
                    // UAV 0 moved 2 m towards the origin; UAV 1 then no longer touches it.
                    let expected = Vec3::new(20.0, 10.0, 0.0) * (1.0 - 2.0 / libm::sqrtf(500.0));
                    assert!((p0 - expected).length() < 1e-5, "{p0}");
                    assert_eq!(out.events.contacts, 1);
                }
                ContactResponse::Separate => {
                    assert_eq!(p0, Vec3::new(18.0, 10.0, 0.0));
                    assert_eq!(out.events.contacts, 1);
                }
            }
            assert!(out.events.uavs_pushed.contains(0));
            assert!(!out.events.uavs_pushed.contains(1));
        }
    }

    #[test]
    fn destroyed_mines_count_in_the_proximity_penalty_only_in_reference() {
        let mut penalties = [0.0; 2];
        for (slot, fidelity) in [Fidelity::REFERENCE, Fidelity::CORRECTED]
            .into_iter()
            .enumerate()
        {
            let mut w = world(fidelity, &[[0.0, 0.0]]);
            // UAV 0 lands on the mine (both die); UAV 1 hovers 6 m from it, just outside the radar.
            w.place_uav(0, Vec3::new(0.0, 0.0, -24.0), Vec3::ZERO)
                .unwrap();
            w.place_uav(1, Vec3::new(6.0, 0.0, -24.0), Vec3::ZERO)
                .unwrap();
            let out = w.step(&HOLD).unwrap();
            assert_eq!(out.events.uavs_destroyed.bits(), 1);
            assert_eq!(out.events.mines_triggered.bits(), 1);
            assert_eq!(w.mines()[0].status, MineStatus::Destroyed);
            penalties[slot] = out.terms.mine_proximity;
        }
        // Reference: UAV 1 is penalized 5/6 by the dead mine, the two far UAVs a little.
        assert!(penalties[0] < -0.2, "{penalties:?}");
        assert_eq!(penalties[1], 0.0);
    }

    #[test]
    fn mine_contention_kills_only_the_first_uav() {
        let mut w = world(Fidelity::REFERENCE, &[[0.0, 0.0]]);
        w.place_uav(0, Vec3::new(1.0, 0.0, -24.0), Vec3::ZERO)
            .unwrap();
        w.place_uav(1, Vec3::new(-1.0, 0.0, -24.0), Vec3::ZERO)
            .unwrap();
        let out = w.step(&HOLD).unwrap();
        assert_eq!(out.events.uavs_destroyed.bits(), 0b01);
        assert_eq!(w.uavs()[1].status, UavStatus::Operational);
        assert_eq!(w.stats().uavs_live, 3);
        assert_eq!(out.terms.uav_destroyed, -0.25);
        assert_eq!(out.terms.live_uavs, -0.25);
    }

    #[test]
    fn placement_is_validated() {
        let mut w = world(Fidelity::REFERENCE, &[]);
        assert_eq!(
            w.place_uav(9, Vec3::ZERO, Vec3::ZERO),
            Err(PlacementError::NoSuchUav { index: 9 })
        );
        assert_eq!(
            w.place_uav(0, Vec3::new(0.0, 0.0, 26.0), Vec3::ZERO),
            Err(PlacementError::PositionOutsideArena)
        );
        assert_eq!(
            w.place_uav(0, Vec3::ZERO, Vec3::new(0.0, 9.5, 0.0)),
            Err(PlacementError::VelocityOutOfBounds)
        );
    }

    #[test]
    fn observation_length_is_checked() {
        let w = world(Fidelity::REFERENCE, &[]);
        let mut short = [0.0; 5];
        assert_eq!(
            w.write_global_observation(&mut short),
            Err(ObservationError {
                expected: 3 + 28,
                got: 5
            })
        );
    }
}
