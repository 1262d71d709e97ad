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

use glide_kernel::comm::{Link, LocalView};
use glide_kernel::{MAX_MINES, MAX_TARGETS, MAX_UAVS, Mission};
use glide_policy_runtime::{Actor, Architecture, InferenceError, ObsLayout, Policy};

/// What a UAV flies when its actor returns no action: zero commanded
/// acceleration, so it keeps its velocity for the step.
pub const FALLBACK_ACTION: [f32; 3] = [0.0; 3];

/// Longest observation a pilot writes (the kernel's largest local view).
pub const MAX_OBS: usize = glide_kernel::comm::local_obs_dim(MAX_UAVS, MAX_MINES, MAX_TARGETS);

/// A policy's actors, looked up once for a mission of `num_uavs` UAVs.
#[derive(Clone, Copy, Debug)]
pub struct Pilot<'a> {
    architecture: Architecture,
    actors: [Option<Actor<'a>>; MAX_UAVS],
    num_uavs: usize,
}

impl<'a> Pilot<'a> {
    /// The pilot of `policy` for `num_uavs` UAVs: every UAV must have an
    /// actor (for C-GLIDE, the one joint actor).
    pub fn new(policy: &Policy<'a>, num_uavs: usize) -> Result<Self, InferenceError> {
        if num_uavs > MAX_UAVS {
            return Err(InferenceError::NoActorForUav { uav: num_uavs - 1 });
        }
        let architecture = policy.architecture();
        let mut actors = [None; MAX_UAVS];
        let flying = if architecture == Architecture::Joint {
            1
        } else {
            num_uavs
        };
        for (i, a) in actors.iter_mut().enumerate().take(flying) {
            *a = Some(policy.actor_for_uav(i)?);
        }
        Ok(Self {
            architecture,
            actors,
            num_uavs,
        })
    }

    /// Writes every UAV's action for the mission's current state into
    /// `actions` (3 per UAV); returns how many UAVs flew [`FALLBACK_ACTION`].
    pub fn act<U: Link, D: Link>(
        &self,
        mission: &Mission<U, D>,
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
            let actor = self.actor(0)?;
            let fell_back = fallback(actor.act(ObsLayout::Global, o, actions), actions)?;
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
    pub fn act_uav(
        &self,
        i: usize,
        view: &LocalView,
        obs: &mut [f32],
        action: &mut [f32],
    ) -> Result<bool, InferenceError> {
        let (dim, len) = (view.obs_dim(), obs.len());
        let o = obs.get_mut(..dim).ok_or(wrong_length(dim, len))?;
        view.write_observation(o)
            .map_err(|e| wrong_length(e.expected, e.got))?;
        fallback(self.actor(i)?.act(ObsLayout::LocalView, o, action), action)
    }

    fn actor(&self, i: usize) -> Result<&Actor<'a>, InferenceError> {
        self.actors
            .get(i)
            .and_then(Option::as_ref)
            .ok_or(InferenceError::NoActorForUav { uav: i })
    }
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
