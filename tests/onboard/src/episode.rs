//! The D-GLIDE episode the firmware runs, shared word for word with the host
//! test (`tests/onboard.rs` includes this file): the paper's 4/4/4 scenario,
//! a fixed layout seed, every UAV flying its own actor on its own local view.
//! Both sides print the same lines; the host test requires them identical.

use core::fmt::{self, Write};

use glide_kernel::comm::local_obs_dim;
use glide_kernel::{Fnv1a, MAX_UAVS, Mission, Scenario};
use glide_policy_runtime::{Actor, InferenceError, ObsLayout, Policy};

/// Layout seed of the episode.
pub const LAYOUT_SEED: u64 = 20_261_213;

/// Steps whose joint action is printed, bit for bit.
pub const REPORTED_STEPS: [u32; 10] = [1, 2, 3, 5, 10, 50, 100, 150, 200, 300];

/// The episode's scenario: the paper's defaults (4 UAVs, 4 mines, 4 targets,
/// a broadcast every 4 steps).
pub fn scenario() -> Scenario {
    Scenario::paper()
}

/// Largest local observation the firmware's buffer holds.
const MAX_OBS: usize = 512;

/// Runs the episode, writing one line per reported step and a summary to `out`.
pub fn run(policy: &Policy<'_>, out: &mut impl Write) -> Result<(), fmt::Error> {
    let s = scenario();
    let mut mission = match Mission::seeded(s, LAYOUT_SEED) {
        Ok(m) => m,
        Err(e) => return writeln!(out, "error {e}"),
    };
    let n = s.num_uavs;
    let dim = local_obs_dim(n, s.num_mines, s.num_targets);
    let mut actors: [Option<Actor<'_>>; MAX_UAVS] = [None; MAX_UAVS];
    for (i, a) in actors.iter_mut().enumerate().take(n) {
        match policy.actor_for_uav(i) {
            Ok(actor) => *a = Some(actor),
            Err(e) => return writeln!(out, "error {e}"),
        }
    }
    let mut obs = [0.0f32; MAX_OBS];
    let mut actions = [0.0f32; 3 * MAX_UAVS];
    let mut trajectory = Fnv1a::new();
    mission.world().hash_state(&mut trajectory);
    // UAV-steps flown on the fallback (zero acceleration) because the actor
    // had no finite action: counted and printed, never hidden.
    let mut fallbacks = 0u32;
    while !mission.is_done() {
        for (i, actor) in actors.iter().enumerate().take(n) {
            let Some(actor) = actor else { continue };
            let o = &mut obs[..dim];
            if let Err(e) = mission.write_local_observation(i, o) {
                return writeln!(out, "error {e}");
            }
            let action = &mut actions[3 * i..3 * i + 3];
            match actor.act(ObsLayout::LocalView, o, action) {
                Ok(()) => {}
                Err(
                    InferenceError::NonFiniteObservation { .. }
                    | InferenceError::NonFiniteOutput { .. },
                ) => {
                    action.fill(0.0);
                    fallbacks += 1;
                }
                Err(e) => return writeln!(out, "error {e}"),
            }
        }
        let outcome = match mission.step(&actions[..3 * n]) {
            Ok(step) => step.outcome,
            Err(e) => return writeln!(out, "error {e}"),
        };
        mission.world().hash_state(&mut trajectory);
        trajectory.write_f32(outcome.reward);
        let now = mission.world().steps();
        if REPORTED_STEPS.contains(&now) {
            write!(out, "step {now:3} actions")?;
            for a in &actions[..3 * n] {
                write!(out, " {:08x}", a.to_bits())?;
            }
            writeln!(out)?;
        }
    }
    let st = mission.world().stats();
    writeln!(
        out,
        "episode steps {} targets {} mines_found {} mines_triggered {} live {} return {:08x} fallbacks {fallbacks}",
        st.steps,
        st.targets_destroyed,
        st.mines_found,
        st.mines_destroyed,
        st.uavs_live,
        st.episode_return.to_bits()
    )?;
    writeln!(out, "trajectory {:016x}", trajectory.finish())
}
