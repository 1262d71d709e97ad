//! The D-GLIDE episodes the firmware runs, shared word for word with the host
//! test (`tests/onboard.rs` includes this file): the paper's 4/4/4 scenario,
//! a fixed layout seed, every UAV flying its own actor on its own local view;
//! then two paper missions (return to base, batteries, cylinder threat): one
//! flown by a mission policy's actors, one by the scripted pilot (which lands).
//! Both sides print the same lines; the host test requires them identical.

use core::fmt::{self, Write};

use glide_kernel::scripted::ScriptedPilot;
use glide_kernel::{Fnv1a, MissionSlot, Scenario};
use glide_pilot::Pilot;
use glide_policy_runtime::Policy;

/// The firmware's mission: capacities of the paper's 4 UAVs, 4 mines and 4
/// targets, so that it pays for no more (`footprint sizes`, `tests/onboard.rs`).
pub type Slot = MissionSlot<4, 4, 4>;

/// The set policy's larger fleet: 16 UAVs, 16 mines, 16 targets.
pub type Slot16 = MissionSlot<16, 16, 16>;

/// The larger fleet's scenario: the paper's, 16 of each.
pub fn scenario16() -> Scenario {
    Scenario::paper().with_counts(16, 16, 16)
}

/// Layout seed of the episode.
pub const LAYOUT_SEED: u64 = 20_261_213;

/// Steps whose joint action is printed, bit for bit.
pub const REPORTED_STEPS: [u32; 10] = [1, 2, 3, 5, 10, 50, 100, 150, 200, 300];

/// The episode's scenario: the paper's defaults (4 UAVs, 4 mines, 4 targets,
/// a broadcast every 4 steps).
pub fn scenario() -> Scenario {
    Scenario::paper()
}

/// The mission episodes' scenario: the paper mission (4/4/4).
pub fn mission_scenario() -> Scenario {
    Scenario::paper_mission()
}

/// Runs the episode in `slot` (the firmware's is a static: the mission is
/// built in place, not on the stack), writing one line per reported step and
/// a summary to `out`.
pub fn run(policy: &Policy<'_>, slot: &mut Slot, out: &mut impl Write) -> Result<(), fmt::Error> {
    fly(scenario(), Some(policy), slot, "", out)
}

/// Runs the paper mission twice: with `policy`'s actors (lines prefixed
/// `mission`), then with the scripted pilot (prefixed `scripted`).
pub fn run_missions(
    policy: &Policy<'_>,
    slot: &mut Slot,
    out: &mut impl Write,
) -> Result<(), fmt::Error> {
    fly(mission_scenario(), Some(policy), slot, "mission ", out)?;
    fly(mission_scenario(), None, slot, "scripted ", out)
}

/// For a set policy (one parameter set for any fleet), the episode of
/// [`scenario16`] (lines prefixed `fleet16`); nothing for another policy.
pub fn run_fleet16(
    policy: &Policy<'_>,
    slot: &mut Slot16,
    out: &mut impl Write,
) -> Result<(), fmt::Error> {
    if !policy.header().is_set() {
        return Ok(());
    }
    fly(scenario16(), Some(policy), slot, "fleet16 ", out)
}

/// One episode of `s`, flown by `policy`'s actors or (`None`) the scripted pilot.
/// Every line it writes starts with `tag`.
fn fly<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
    s: Scenario,
    policy: Option<&Policy<'_>>,
    slot: &mut MissionSlot<UAVS, MINES, TARGETS>,
    tag: &str,
    out: &mut impl Write,
) -> Result<(), fmt::Error> {
    let mission = match slot.init_seeded(s, LAYOUT_SEED) {
        Ok(m) => m,
        Err(e) => return writeln!(out, "{tag}error {e}"),
    };
    let pilot = match policy {
        Some(p) => match Pilot::new(p, &s) {
            Ok(p) => Some(p),
            Err(e) => return writeln!(out, "{tag}error {e}"),
        },
        None => None,
    };
    let scripted = ScriptedPilot::for_scenario(&s);
    let n = s.num_uavs;
    const { assert!(UAVS <= 16, "the action buffer holds 16 UAVs") };
    let mut actions = [0.0f32; 3 * 16];
    let mut trajectory = Fnv1a::new();
    mission.world().hash_state(&mut trajectory);
    // UAV-steps flown on the fallback (zero acceleration) because the actor
    // had no finite action: counted and printed, never hidden.
    let mut fallbacks = 0u32;
    while !mission.is_done() {
        match &pilot {
            Some(pilot) => match pilot.act(mission, &mut actions[..3 * n]) {
                Ok(f) => fallbacks += f,
                Err(e) => return writeln!(out, "{tag}error {e}"),
            },
            None => {
                for (i, a) in actions[..3 * n].chunks_exact_mut(3).enumerate() {
                    a.copy_from_slice(&scripted.act(mission.view(i)));
                }
            }
        }
        let outcome = match mission.step(&actions[..3 * n]) {
            Ok(step) => step.outcome,
            Err(e) => return writeln!(out, "{tag}error {e}"),
        };
        mission.world().hash_state(&mut trajectory);
        trajectory.write_f32(outcome.reward);
        let now = mission.world().steps();
        if REPORTED_STEPS.contains(&now) {
            write!(out, "{tag}step {now:3} actions")?;
            for a in &actions[..3 * n] {
                write!(out, " {:08x}", a.to_bits())?;
            }
            writeln!(out)?;
        }
    }
    let st = mission.world().stats();
    writeln!(
        out,
        "{tag}episode steps {} targets {} mines_found {} mines_triggered {} live {} return {:08x} fallbacks {fallbacks}",
        st.steps,
        st.targets_destroyed,
        st.mines_found,
        st.mines_triggered,
        st.uavs_live,
        st.episode_return.to_bits()
    )?;
    if s.rules.extends_observation() {
        writeln!(
            out,
            "{tag}end {:?} home {} out_of_energy {} energy_used {:08x}",
            st.end,
            st.uavs_home,
            st.uavs_depleted,
            st.energy_used_j.to_bits()
        )?;
    }
    writeln!(out, "{tag}trajectory {:016x}", trajectory.finish())
}
