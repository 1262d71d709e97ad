//! # glide-pilot
//!
//! The one place where an observation of a [`Mission`] becomes an actor's
//! action: C-GLIDE's joint actor on the global state, or each UAV's actor
//! (its own, or the shared one with its id) on its local view. Evaluation on
//! the host and the firmware on board fly through it, so they cannot differ.
//!
//! An actor that gives no action for a step (a non-finite observation or
//! output: the runtime refuses to clip a NaN into an action) leaves its UAV on
//! [`FALLBACK_ACTION`] for that step, and the call counts it; any other error
//! (a policy that does not fit the mission) is returned.
#![no_std]
#![forbid(unsafe_code)]

use glide_kernel::comm::{Broadcast, DecodeError, Link, LocalView, Report, WIRE_MAX_TARGETS};
use glide_kernel::{
    ConfigError, Entity, Geometry, Layout, LayoutError, MAX_ENTITIES, MAX_MINES, MAX_TARGETS,
    MAX_UAVS, Mission, Scenario,
};
use glide_policy_runtime::{Actor, Architecture, InferenceError, ObsLayout, Policy, ScenarioShape};

/// What a UAV flies when its actor returns no action: zero commanded
/// acceleration, so it keeps its velocity for the step.
pub const FALLBACK_ACTION: [f32; 3] = [0.0; 3];

/// Longest observation a pilot writes: the largest local view of any
/// mission ([`MAX_ENTITIES`] of each), with the mission block (4.6 KB of
/// stack while it acts).
pub const MAX_OBS: usize =
    glide_kernel::comm::local_obs_dim(MAX_ENTITIES, MAX_ENTITIES, MAX_ENTITIES)
        + glide_kernel::mission_block_dim(MAX_ENTITIES);

/// A policy bound to a mission of `num_uavs` UAVs, every UAV's actor checked
/// once; each step looks its actors up again (an index, no search, for
/// joint and shared actors), so a pilot's size does not grow with the fleet.
#[derive(Clone, Copy, Debug)]
pub struct Pilot<'a> {
    policy: Policy<'a>,
    architecture: Architecture,
    num_uavs: usize,
}

impl<'a> Pilot<'a> {
    /// The pilot of `policy` for a mission of `scenario`: the policy must
    /// have been made for it ([`Policy::check_scenario`]; a set body flies
    /// any counts, [`Policy::for_scenario`]) and hold an actor for every UAV
    /// (for C-GLIDE, the one joint actor).
    pub fn new(policy: &Policy<'a>, scenario: &Scenario) -> Result<Self, InferenceError> {
        let num_uavs = scenario.num_uavs;
        let policy = policy.for_scenario(&scenario_shape(scenario))?;
        let architecture = policy.architecture();
        let flying = if architecture == Architecture::Joint {
            1
        } else {
            num_uavs
        };
        for i in 0..flying {
            policy.actor_for_uav(i)?;
        }
        Ok(Self {
            policy,
            architecture,
            num_uavs,
        })
    }

    /// Writes every UAV's action for the mission's current state into
    /// `actions` (3 per UAV); returns how many UAVs flew [`FALLBACK_ACTION`].
    pub fn act<
        Up: Link,
        Down: Link,
        const UAVS: usize,
        const MINES: usize,
        const TARGETS: usize,
    >(
        &self,
        mission: &Mission<Up, Down, UAVS, MINES, TARGETS>,
        actions: &mut [f32],
    ) -> Result<u32, InferenceError> {
        let mut obs = [0.0f32; MAX_OBS];
        if self.architecture == Architecture::Joint {
            let dim = mission.world().global_obs_dim();
            let o = obs.get_mut(..dim).ok_or(InferenceError::WrongObsLength {
                expected: dim,
                got: MAX_OBS,
            })?;
            mission
                .write_global_observation(o)
                .map_err(|e| wrong_length(e.expected, e.got))?;
            let actor = &self.actor(0)?;
            let layout = ObsLayout::Global
                .with_mission(mission.world().scenario().rules.extends_observation());
            let fell_back = fallback(actor.act(layout, o, actions), actions)?;
            return Ok(fell_back as u32 * self.num_uavs as u32);
        }
        let mut fallbacks = 0;
        let len = actions.len();
        for i in 0..self.num_uavs {
            let action =
                actions
                    .get_mut(3 * i..3 * i + 3)
                    .ok_or(InferenceError::WrongOutputLength {
                        expected: 3 * self.num_uavs,
                        got: len,
                    })?;
            fallbacks += u32::from(self.act_uav(i, mission.view(i), &mut obs, action)?);
        }
        Ok(fallbacks)
    }

    /// UAV `i`'s action from its local view (D-GLIDE, on board: all a UAV
    /// needs is its view and its actor); true if it flew the fallback.
    pub fn act_uav<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        &self,
        i: usize,
        view: &LocalView<UAVS, MINES, TARGETS>,
        obs: &mut [f32],
        action: &mut [f32],
    ) -> Result<bool, InferenceError> {
        act_on_view(&self.actor(i)?, view, obs, action)
    }

    fn actor(&self, i: usize) -> Result<Actor<'a>, InferenceError> {
        let flying = match self.architecture {
            Architecture::Joint => 1,
            _ => self.num_uavs,
        };
        if i >= flying {
            return Err(InferenceError::NoActorForUav { uav: i });
        }
        self.policy.actor_for_uav(i)
    }
}

/// What `scenario` gives a policy's actors ([`Policy::check_scenario`]).
pub fn scenario_shape(scenario: &Scenario) -> ScenarioShape {
    ScenarioShape {
        num_uavs: scenario.num_uavs,
        num_mines: scenario.num_mines,
        num_targets: scenario.num_targets,
        mission_block: scenario.rules.extends_observation(),
    }
}

/// One UAV on board: its local view and its actor, fed only with the bytes a
/// UAV has in flight (its own report of each step, the base's broadcasts).
/// Its capacities are its view's (those of the mission's type).
#[derive(Clone, Debug)]
pub struct OnboardUav<
    'a,
    const UAVS: usize = MAX_UAVS,
    const MINES: usize = MAX_MINES,
    const TARGETS: usize = MAX_TARGETS,
> {
    uav: usize,
    view: LocalView<UAVS, MINES, TARGETS>,
    actor: Actor<'a>,
}

/// Why an on-board UAV cannot start.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StartError {
    /// The scenario, the UAV index or the number of targets do not fit.
    Scenario(ConfigError),
    /// A target position is NaN, infinite or off the arena's footprint (the
    /// kernel refuses such a layout too).
    Targets(LayoutError),
    /// The policy has no actor for this UAV, or does not fit the scenario.
    Policy(InferenceError),
}

impl<'a, const UAVS: usize, const MINES: usize, const TARGETS: usize>
    OnboardUav<'a, UAVS, MINES, TARGETS>
{
    /// UAV `uav` of a mission of `scenario` with targets at `targets` (x, y,
    /// metres), flying `policy`'s actor for it (a file of all actors, or of
    /// this UAV's alone).
    pub fn new(
        policy: &Policy<'a>,
        scenario: &Scenario,
        targets: &[[f32; 2]],
        uav: usize,
    ) -> Result<Self, StartError> {
        let view = LocalView::at_start(scenario, targets, uav).map_err(StartError::Scenario)?;
        // Its news comes as wire bytes, whose target masks are 32 bits.
        if scenario.num_targets > WIRE_MAX_TARGETS {
            return Err(StartError::Scenario(ConfigError::OverCapacity {
                field: "num_targets",
                value: scenario.num_targets,
                capacity: WIRE_MAX_TARGETS,
            }));
        }
        // The scenario is valid (checked just above), so its geometry is.
        Layout::check_points(
            Entity::Target,
            targets,
            scenario.num_targets,
            &Geometry::new(scenario),
        )
        .map_err(StartError::Targets)?;
        // A missing actor is named before a scenario the policy does not fit.
        let bound = policy.for_scenario(&scenario_shape(scenario));
        let actor = match &bound {
            Ok(bound) => bound.actor_for_uav(uav),
            Err(_) => policy.actor_for_uav(uav),
        }
        .map_err(StartError::Policy)?;
        bound.map_err(StartError::Policy)?;
        Ok(Self { uav, view, actor })
    }

    /// Takes in the UAV's own report of the step just flown (what its sensors
    /// tell it), from its wire bytes; returns the report to send to the base:
    /// the same, with every target this UAV knows destroyed (as the simulator's
    /// network sends it).
    pub fn sense(&mut self, report: &[u8]) -> Result<Report<MINES>, DecodeError> {
        let mut r = Report::<MINES>::decode(report)?;
        if r.uav as usize != self.uav {
            return Err(DecodeError::BadValue { field: "uav" });
        }
        self.view.sense(&r);
        r.targets_destroyed = self.view.targets_destroyed();
        Ok(r)
    }

    /// Merges a broadcast from the base, from its wire bytes.
    pub fn receive(&mut self, broadcast: &[u8]) -> Result<(), DecodeError> {
        self.view
            .receive(&Broadcast::<UAVS, MINES>::decode(broadcast)?);
        Ok(())
    }

    /// This step's action (3 normalized accelerations); true if the actor
    /// gave none and the UAV flies [`FALLBACK_ACTION`].
    pub fn act(&self, action: &mut [f32; 3]) -> Result<bool, InferenceError> {
        let mut obs = [0.0f32; MAX_OBS];
        act_on_view(&self.actor, &self.view, &mut obs, action)
    }

    /// Its local view.
    pub fn view(&self) -> &LocalView<UAVS, MINES, TARGETS> {
        &self.view
    }
}

/// `actor`'s action on `view`'s observation (written into `obs`, at least
/// the view's length); true if it fell back to [`FALLBACK_ACTION`].
pub fn act_on_view<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
    actor: &Actor<'_>,
    view: &LocalView<UAVS, MINES, TARGETS>,
    obs: &mut [f32],
    action: &mut [f32],
) -> Result<bool, InferenceError> {
    let (dim, len) = (view.obs_dim(), obs.len());
    let o = obs.get_mut(..dim).ok_or(wrong_length(dim, len))?;
    view.write_observation(o)
        .map_err(|e| wrong_length(e.expected, e.got))?;
    let layout = ObsLayout::LocalView.with_mission(view.has_mission_block());
    fallback(actor.act(layout, o, action), action)
}

/// A data error (a non-finite observation or output) gives the fallback and
/// `true`; any other error is returned.
fn fallback(
    result: Result<(), InferenceError>,
    action: &mut [f32],
) -> Result<bool, InferenceError> {
    match result {
        Ok(()) => Ok(false),
        Err(
            InferenceError::NonFiniteObservation { .. } | InferenceError::NonFiniteOutput { .. },
        ) => {
            for a in action.chunks_exact_mut(3) {
                a.copy_from_slice(&FALLBACK_ACTION);
            }
            Ok(true)
        }
        Err(e) => Err(e),
    }
}

fn wrong_length(expected: usize, got: usize) -> InferenceError {
    InferenceError::WrongObsLength { expected, got }
}
