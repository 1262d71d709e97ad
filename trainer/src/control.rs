//! Controllers that act on a D-GLIDE fleet: uniform random play and the
//! scripted baseline of `glide_kernel::scripted`.

use glide_kernel::World;
use glide_kernel::comm::Fleet;
use glide_kernel::scripted::ScriptedPilot;
use rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// Chooses every UAV's normalized accelerations for the next step.
pub trait Controller {
    /// Prepares for an episode whose layout was drawn from `episode_seed`.
    fn reset(&mut self, world: &World, episode_seed: u64);
    /// Writes 3 values per UAV into `actions` (length `3N`).
    fn act(&mut self, world: &World, fleet: &Fleet, actions: &mut [f32]);
}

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

impl Controller for RandomController {
    fn reset(&mut self, _world: &World, episode_seed: u64) {
        self.rng = Xoshiro256PlusPlus::seed_from_u64(episode_seed ^ 0x9e37_79b9_7f4a_7c15);
    }

    fn act(&mut self, _world: &World, _fleet: &Fleet, actions: &mut [f32]) {
        for a in actions {
            *a = (self.rng.next_u64() >> 40) as f32 / 8_388_608.0 - 1.0;
        }
    }
}

/// The scripted baseline: every UAV flies its [`ScriptedPilot`] on its own local view.
#[derive(Clone, Debug, Default)]
pub struct ScriptedController {
    pilot: Option<ScriptedPilot>,
}

impl Controller for ScriptedController {
    fn reset(&mut self, world: &World, _episode_seed: u64) {
        self.pilot = Some(ScriptedPilot::for_scenario(world.scenario()));
    }

    fn act(&mut self, world: &World, fleet: &Fleet, actions: &mut [f32]) {
        let pilot = *self
            .pilot
            .get_or_insert_with(|| ScriptedPilot::for_scenario(world.scenario()));
        for (view, a) in fleet.views().iter().zip(actions.chunks_exact_mut(3)) {
            a.copy_from_slice(&pilot.act(view));
        }
    }
}
