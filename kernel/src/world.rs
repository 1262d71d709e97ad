//! The world: state, reset, and the step pipeline.

use core::fmt;

use heapless::Vec;

use crate::config::{ConfigError, Scenario};
use crate::episode::{EndReason, EpisodeStats};
use crate::events::Events;
use crate::fidelity::ContactResponse;
use crate::geometry::Geometry;
use crate::hash::Fnv1a;
use crate::layout::{Layout, LayoutError};
use crate::observe::{self, ObservationError};
use crate::physics::{self, ActionComponent, Limits};
use crate::reward::{PerUavSums, RewardTerms};
use crate::sensing;
use crate::state::{Mine, MineStatus, Target, TargetStatus, Uav, UavStatus};
use crate::{ACTION_DIM_PER_UAV, MAX_MINES, MAX_TARGETS, MAX_UAVS, Vec3};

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

/// What one step produced.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// The weighted sum of the terms.
    pub reward: f32,
    /// The seven reward terms, unweighted.
    pub terms: RewardTerms,
    /// What happened.
    pub events: Events,
    /// Set when this step ended the episode.
    pub end: Option<EndReason>,
}

/// The simulated world of one episode. Always holds a valid, reset state.
#[derive(Clone, Debug)]
pub struct World {
    scenario: Scenario,
    geometry: Geometry,
    limits: Limits,
    uavs: Vec<Uav, MAX_UAVS>,
    targets: Vec<Target, MAX_TARGETS>,
    mines: Vec<Mine, MAX_MINES>,
    stats: EpisodeStats,
}

impl World {
    /// A world of `scenario`, reset to `layout`.
    pub fn new(scenario: Scenario, layout: &Layout) -> Result<Self, WorldError> {
        scenario.validate()?;
        let geometry = Geometry::new(&scenario);
        let limits = Limits {
            lo: geometry.lo,
            hi: geometry.hi,
            max_speed: scenario.max_speed_mps,
            dt: scenario.dt_s,
        };
        let mut world = Self {
            scenario,
            geometry,
            limits,
            uavs: Vec::new(),
            targets: Vec::new(),
            mines: Vec::new(),
            stats: EpisodeStats::default(),
        };
        world.reset(layout)?;
        Ok(world)
    }

    /// A world of `scenario`, reset to the layout drawn from `seed`.
    pub fn seeded(scenario: Scenario, seed: u64) -> Result<Self, WorldError> {
        scenario.validate()?;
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
        for &slot in &g.start_slots {
            let _ = self.uavs.push(Uav {
                position: slot,
                velocity: Vec3::ZERO,
                status: UavStatus::Operational,
            });
        }
        self.stats = EpisodeStats {
            uavs_live: self.uavs.len() as u32,
            ..EpisodeStats::default()
        };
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
        let sums = self.move_and_collide(actions, &mut events);
        let f = self.scenario.fidelity;
        events.targets_destroyed =
            sensing::destroy_targets(&mut self.targets, &self.uavs, &self.geometry, f.target_test);
        events.mines_found =
            sensing::discover_mines(&mut self.mines, &self.uavs, self.geometry.detect_d2);
        let terms = self.reward(&sums);
        let reward = terms.total(&self.scenario.reward_weights);
        let end = self.record(&events, reward);
        Ok(StepOutcome {
            reward,
            terms,
            events,
            end,
        })
    }

    /// Phase 1: each live UAV in index order moves, then meets mines and
    /// teammates as they are at that moment, then scores its proximity terms.
    fn move_and_collide<A: ActionComponent>(
        &mut self,
        actions: &[A],
        events: &mut Events,
    ) -> PerUavSums {
        let s = &self.scenario;
        let g = &self.geometry;
        let mut sums = PerUavSums::default();
        for i in 0..self.uavs.len() {
            if !self.uavs[i].is_live() {
                continue;
            }
            let action = &actions[ACTION_DIM_PER_UAV * i..ACTION_DIM_PER_UAV * (i + 1)];
            let (accel, sanitized) = physics::acceleration(action, s.max_accel_mps2);
            if sanitized {
                events.actions_sanitized.insert(i);
            }
            let uav = self.uavs[i];
            let (mut p, v) = physics::integrate(uav.position, uav.velocity, accel, &self.limits);
            self.uavs[i].position = p;
            self.uavs[i].velocity = v;

            // Hits are collected before any is applied.
            let mines_hit = sensing::mines_hit(p, &self.mines, g.mine_hit_d2);
            let touched = sensing::uavs_touched(i, p, &self.uavs, g.contact_d2);
            for k in mines_hit.iter() {
                self.mines[k].status = MineStatus::Destroyed;
            }
            let killed = !mines_hit.is_empty();
            if killed {
                self.uavs[i].status = UavStatus::Destroyed;
                self.uavs[i].velocity = Vec3::ZERO;
                events.uavs_destroyed.insert(i);
                events.mines_destroyed =
                    crate::EntitySet::from_bits(events.mines_destroyed.bits() | mines_hit.bits());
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
                sums.add_survivor(
                    p,
                    &self.targets,
                    &self.mines,
                    s.destruction_range_m,
                    s.mine_radar_range_m,
                    s.fidelity.mine_proximity,
                );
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
        sums.terms(
            self.uavs.len(),
            self.targets.len(),
            self.mines.len(),
            targets_down,
            mines_found,
        )
    }

    /// Time, statistics and termination.
    fn record(&mut self, events: &Events, reward: f32) -> Option<EndReason> {
        let st = &mut self.stats;
        st.steps += 1;
        st.episode_return += reward;
        st.targets_destroyed += events.targets_destroyed.len() as u32;
        st.mines_found += events.mines_found.len() as u32;
        st.mines_destroyed += events.mines_destroyed.len() as u32;
        st.uavs_live -= events.uavs_destroyed.len() as u32;
        st.contacts += events.contacts;
        let all_down = st.targets_destroyed as usize == self.targets.len();
        if all_down && st.all_targets_destroyed_at.is_none() {
            st.all_targets_destroyed_at = Some(st.steps);
        }
        st.end = if all_down {
            Some(EndReason::AllTargetsDestroyed)
        } else if st.steps >= self.scenario.max_steps {
            Some(EndReason::TimeLimit)
        } else {
            None
        };
        st.end
    }

    /// Writes the global observation into `out`; see [`crate::observe`].
    pub fn write_global_observation(&self, out: &mut [f32]) -> Result<(), ObservationError> {
        observe::write_global(self, out)
    }

    /// Length of the global observation: `3T + 3M + 7N`.
    pub fn global_obs_dim(&self) -> usize {
        observe::global_obs_dim(self.uavs.len(), self.mines.len(), self.targets.len())
    }

    /// Length of the joint action: `3N`.
    pub fn action_dim(&self) -> usize {
        ACTION_DIM_PER_UAV * self.uavs.len()
    }

    /// Feeds every state bit (step, positions, velocities, statuses) to `h`.
    pub fn hash_state(&self, h: &mut Fnv1a) {
        h.write_u32(self.stats.steps);
        for u in &self.uavs {
            for v in [u.position, u.velocity] {
                h.write_f32(v.x);
                h.write_f32(v.y);
                h.write_f32(v.z);
            }
            h.write(&[u.status as u8]);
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
