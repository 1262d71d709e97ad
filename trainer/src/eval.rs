//! Seeded evaluation episodes and the paper's metrics.

use glide_kernel::comm::Fleet;
use glide_kernel::{Scenario, World, WorldError};

use crate::control::Controller;

/// The paper's metrics for one episode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpisodeMetrics {
    /// Targets destroyed.
    pub targets_destroyed: u32,
    /// Mines triggered (each destroyed a UAV).
    pub mines_destroyed: u32,
    /// Mines discovered.
    pub mines_found: u32,
    /// UAVs alive at the end.
    pub uavs_live: u32,
    /// Steps taken.
    pub steps: u32,
    /// Time until every target fell, or the whole episode, seconds.
    pub task_time_s: f32,
    /// Sum of rewards.
    pub episode_return: f32,
}

/// Means over several episodes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    /// Episodes run.
    pub episodes: u32,
    /// Mean targets destroyed.
    pub targets_destroyed: f64,
    /// Mean mines triggered.
    pub mines_destroyed: f64,
    /// Mean mines discovered.
    pub mines_found: f64,
    /// Mean UAVs alive at the end.
    pub uavs_live: f64,
    /// Mean episode length, steps.
    pub steps: f64,
    /// Mean task time, seconds.
    pub task_time_s: f64,
    /// Mean return.
    pub episode_return: f64,
}

impl Summary {
    /// The means of `episodes`.
    pub fn of(episodes: &[EpisodeMetrics]) -> Self {
        let n = episodes.len().max(1) as f64;
        let mean = |f: fn(&EpisodeMetrics) -> f64| episodes.iter().map(f).sum::<f64>() / n;
        Self {
            episodes: episodes.len() as u32,
            targets_destroyed: mean(|e| e.targets_destroyed as f64),
            mines_destroyed: mean(|e| e.mines_destroyed as f64),
            mines_found: mean(|e| e.mines_found as f64),
            uavs_live: mean(|e| e.uavs_live as f64),
            steps: mean(|e| e.steps as f64),
            task_time_s: mean(|e| e.task_time_s as f64),
            episode_return: mean(|e| e.episode_return as f64),
        }
    }
}

/// Runs one episode on the layout drawn from `seed`, the controller acting
/// through a perfect-link D-GLIDE fleet.
pub fn run_episode(
    scenario: Scenario,
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<EpisodeMetrics, WorldError> {
    let mut world = World::seeded(scenario, seed)?;
    let mut fleet = Fleet::perfect(&world);
    controller.reset(&world, seed);
    let mut actions = vec![0.0f32; world.action_dim()];
    while !world.is_done() {
        controller.act(&world, &fleet, &mut actions);
        let out = world
            .step(&actions)
            .expect("a running episode accepts a full action vector");
        fleet.after_step(&world, &out.events);
    }
    let st = world.stats();
    Ok(EpisodeMetrics {
        targets_destroyed: st.targets_destroyed,
        mines_destroyed: st.mines_destroyed,
        mines_found: st.mines_found,
        uavs_live: st.uavs_live,
        steps: st.steps,
        task_time_s: st.task_time_s(scenario.dt_s),
        episode_return: st.episode_return,
    })
}

/// Runs `episodes` episodes with layouts seeded `seed`, `seed + 1`, ...
pub fn evaluate(
    scenario: Scenario,
    episodes: u32,
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<Vec<EpisodeMetrics>, WorldError> {
    (0..episodes as u64)
        .map(|e| run_episode(scenario, seed + e, controller))
        .collect()
}
