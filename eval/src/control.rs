//! Controllers that fly a mission's UAVs: uniform random play, the scripted
//! baseline of `glide_kernel::scripted`, the [`Planner`] baseline, and an
//! exported policy.

use glide_kernel::scripted::ScriptedPilot;
use glide_kernel::{LinkedMission, MAX_MINES, MAX_TARGETS, MAX_UAVS, World};
use glide_policy_runtime::InferenceError;

use crate::EvalError;
use crate::planner::Planner;
use rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Chooses every UAV's normalized accelerations for the next step, in
/// missions of capacities `UAVS`, `MINES`, `TARGETS` (every controller here
/// flies any).
pub trait Controller<
    const UAVS: usize = MAX_UAVS,
    const MINES: usize = MAX_MINES,
    const TARGETS: usize = MAX_TARGETS,
>
{
    /// Prepares for an episode whose layout was drawn from `episode_seed`.
    fn reset(&mut self, world: &World<UAVS, MINES, TARGETS>, episode_seed: u64);
    /// Writes 3 values per UAV into `actions` (length `3N`) and returns how
    /// many UAVs flew the [`FALLBACK_ACTION`] because their controller had
    /// no finite action this step. An error means it cannot act at all (a
    /// policy that does not fit the scenario).
    fn act(
        &mut self,
        mission: &LinkedMission<UAVS, MINES, TARGETS>,
        actions: &mut [f32],
    ) -> Result<u32, InferenceError>;
}

pub use glide_pilot::FALLBACK_ACTION;

/// Uniform random accelerations in [-1, 1)^3, seeded per episode.
#[derive(Clone, Debug)]
pub struct RandomController {
    rng: Xoshiro256PlusPlus,
}

impl Default for RandomController {
    fn default() -> Self {
        Self {
            rng: Xoshiro256PlusPlus::seed_from_u64(0),
        }
    }
}

impl<const UAVS: usize, const MINES: usize, const TARGETS: usize> Controller<UAVS, MINES, TARGETS>
    for RandomController
{
    fn reset(&mut self, _world: &World<UAVS, MINES, TARGETS>, episode_seed: u64) {
        self.rng = Xoshiro256PlusPlus::seed_from_u64(episode_seed ^ 0x9e37_79b9_7f4a_7c15);
    }

    fn act(
        &mut self,
        _mission: &LinkedMission<UAVS, MINES, TARGETS>,
        actions: &mut [f32],
    ) -> Result<u32, InferenceError> {
        for a in actions {
            *a = (self.rng.next_u64() >> 40) as f32 / 8_388_608.0 - 1.0;
        }
        Ok(0)
    }
}

/// The scripted baseline: every UAV flies its [`ScriptedPilot`] on its own local view.
#[derive(Clone, Debug, Default)]
pub struct ScriptedController {
    pilot: Option<ScriptedPilot>,
}

impl<const UAVS: usize, const MINES: usize, const TARGETS: usize> Controller<UAVS, MINES, TARGETS>
    for ScriptedController
{
    fn reset(&mut self, world: &World<UAVS, MINES, TARGETS>, _episode_seed: u64) {
        self.pilot = Some(ScriptedPilot::for_scenario(world.scenario()));
    }

    fn act(
        &mut self,
        mission: &LinkedMission<UAVS, MINES, TARGETS>,
        actions: &mut [f32],
    ) -> Result<u32, InferenceError> {
        let pilot = *self
            .pilot
            .get_or_insert_with(|| ScriptedPilot::for_scenario(mission.world().scenario()));
        for (view, a) in mission.views().iter().zip(actions.chunks_exact_mut(3)) {
            a.copy_from_slice(&pilot.act(view));
        }
        Ok(0)
    }
}

/// The planner baseline: every UAV flies its [`Planner`] on its own local view.
#[derive(Clone, Debug, Default)]
pub struct PlannerController {
    planner: Option<Planner>,
}

impl<const UAVS: usize, const MINES: usize, const TARGETS: usize> Controller<UAVS, MINES, TARGETS>
    for PlannerController
{
    fn reset(&mut self, world: &World<UAVS, MINES, TARGETS>, _episode_seed: u64) {
        self.planner = Some(Planner::new(world.scenario()));
    }

    fn act(
        &mut self,
        mission: &LinkedMission<UAVS, MINES, TARGETS>,
        actions: &mut [f32],
    ) -> Result<u32, InferenceError> {
        let planner = self
            .planner
            .get_or_insert_with(|| Planner::new(mission.world().scenario()));
        for (view, a) in mission.views().iter().zip(actions.chunks_exact_mut(3)) {
            a.copy_from_slice(&planner.act(view));
        }
        Ok(0)
    }
}

/// An exported policy flying every UAV through [`glide_pilot::Pilot`] (the
/// same code the firmware flies): the joint actor on the global state, or
/// each UAV's actor on its own local view.
pub struct PolicyController<'a> {
    policy: glide_policy_runtime::Policy<'a>,
    pilot: Option<glide_pilot::Pilot<'a>>,
}

impl<'a> PolicyController<'a> {
    /// A controller for a parsed policy file.
    pub fn new(policy: glide_policy_runtime::Policy<'a>) -> Self {
        Self {
            policy,
            pilot: None,
        }
    }

    /// Checks that the policy fits `world`'s observation and UAVs.
    pub fn check<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        &self,
        world: &World<UAVS, MINES, TARGETS>,
    ) -> Result<(), EvalError> {
        let h = self.policy.header();
        let s = world.scenario();
        let with = |mission: bool| if mission { "with" } else { "without" };
        glide_pilot::Pilot::new(&self.policy, s).map_err(|e| match e {
            InferenceError::WrongObsLayout { expected, got } => EvalError::Mismatch(format!(
                "the policy reads {expected:?} observations, {} the mission block (base, energy, phase); \
                 this scenario's rules give observations {} it",
                with(expected.has_mission()),
                with(got.has_mission()),
            )),
            InferenceError::ScenarioMismatch { .. } => EvalError::Mismatch(e.to_string()),
            InferenceError::WrongObsLength { expected, got } => EvalError::Mismatch(format!(
                "the policy was made for {:?} observations of {expected} values; this scenario's have {got}",
                h.obs_layout
            )),
            e => EvalError::Control(e),
        })?;
        Ok(())
    }
}

impl<const UAVS: usize, const MINES: usize, const TARGETS: usize> Controller<UAVS, MINES, TARGETS>
    for PolicyController<'_>
{
    fn reset(&mut self, _world: &World<UAVS, MINES, TARGETS>, _episode_seed: u64) {
        self.pilot = None; // looked up again for this episode's UAVs
    }

    fn act(
        &mut self,
        mission: &LinkedMission<UAVS, MINES, TARGETS>,
        actions: &mut [f32],
    ) -> Result<u32, InferenceError> {
        let pilot = match self.pilot {
            Some(p) => p,
            None => *self.pilot.insert(glide_pilot::Pilot::new(
                &self.policy,
                mission.world().scenario(),
            )?),
        };
        pilot.act(mission, actions)
    }
}
