//! Determinism: a trajectory hash over the dynamic state and the reward of every step, pinned
//! for fixed seeds and action sequences. A change to any of these constants is a
//! change of the simulator's semantics and must be deliberate.

use glide_kernel::{Fidelity, Fnv1a, Scenario, World};

/// A fixed, platform-independent action sequence: integer arithmetic only,
/// covering the whole [-1, 1] range plus a few out-of-range and NaN values.
fn action(step: u32, uav: usize, axis: usize) -> f32 {
    let k = (step as usize * 31 + uav * 17 + axis * 7) % 23;
    match k {
        21 => 3.5,
        22 if step.is_multiple_of(5) => f32::NAN,
        _ => k as f32 / 10.0 - 1.0,
    }
}

/// Runs `episodes` episodes (layouts seeded `seed`, `seed + 1`, ...) and hashes
/// the state after reset and after every step, and every reward.
fn trajectory_hash(scenario: Scenario, seed: u64, episodes: u64) -> (u64, u32) {
    trajectory(scenario, seed, episodes).0
}

/// The hash and step count, and the events seen: (targets destroyed, mines found, UAVs lost).
fn trajectory(scenario: Scenario, seed: u64, episodes: u64) -> ((u64, u32), (u32, u32, u32)) {
    let mut world: World = <World>::seeded(scenario, seed).unwrap();
    let mut h = Fnv1a::new();
    let mut actions = vec![0.0f32; world.action_dim()];
    let mut steps = 0;
    let mut seen = (0, 0, 0);
    for e in 0..episodes {
        world.reset_seeded(seed + e).unwrap();
        world.hash_state(&mut h);
        while !world.is_done() {
            for (i, a) in actions.iter_mut().enumerate() {
                *a = action(world.steps(), i / 3, i % 3);
            }
            let out = world.step(&actions).unwrap();
            h.write_f32(out.reward);
            world.hash_state(&mut h);
            steps += 1;
        }
        let st = world.stats();
        seen.0 += st.targets_destroyed;
        seen.1 += st.mines_found;
        seen.2 += world.uavs().len() as u32 - st.uavs_live;
    }
    ((h.finish(), steps), seen)
}

#[test]
fn golden_trajectory_hashes() {
    let cases: [(&str, Scenario, u64, u64, u32); 4] = [
        (
            "reference 4/4/8",
            Scenario::reference(),
            11,
            0x32f789788a4efb6d,
            900,
        ),
        ("paper 4/4/4", Scenario::paper(), 5, 0x759662c71b03c148, 900),
        (
            "paper 16/16/16 corrected",
            Scenario::paper()
                .with_counts(16, 16, 16)
                .with_fidelity(Fidelity::CORRECTED),
            99,
            0x151afbee74f9f176,
            900,
        ),
        (
            // Return to base, batteries (these actions drain them), cylinders.
            "paper mission 4/4/4",
            Scenario::paper_mission(),
            7,
            0xd85975b35bcd180f,
            900,
        ),
    ];
    // The paper mission's actions empty batteries: its pin covers the depletion rule.
    let mut mission: World = <World>::seeded(Scenario::paper_mission(), 7).unwrap();
    let mut depleted = 0;
    for e in 0..3 {
        mission.reset_seeded(7 + e).unwrap();
        while !mission.is_done() {
            let a: Vec<f32> = (0..12)
                .map(|i| action(mission.steps(), i / 3, i % 3))
                .collect();
            mission.step(&a).unwrap();
        }
        depleted += mission.stats().uavs_depleted;
    }
    assert!(depleted > 0, "no battery ran out");
    let mut failures = Vec::new();
    let mut events = (0, 0, 0);
    for (name, scenario, seed, want_hash, want_steps) in cases {
        let ((hash, steps), seen) = trajectory(scenario, seed, 3);
        println!(
            "{name}: {hash:#018x} over {steps} steps; targets, mines found, UAVs lost: {seen:?}"
        );
        events = (events.0 + seen.0, events.1 + seen.1, events.2 + seen.2);
        if (hash, steps) != (want_hash, want_steps) {
            failures.push(format!("{name}: got {hash:#018x} / {steps}"));
        }
    }
    assert!(
        failures.is_empty(),
        "trajectory hashes changed: {failures:?}"
    );
    // The pinned trajectories must exercise sensing, not only motion.
    assert!(events.0 > 0 && events.1 > 0 && events.2 > 0, "{events:?}");
}

#[test]
fn same_seed_same_bits_other_seed_other_bits() {
    let s = Scenario::paper();
    assert_eq!(trajectory_hash(s, 1, 2), trajectory_hash(s, 1, 2));
    assert_ne!(trajectory_hash(s, 1, 2).0, trajectory_hash(s, 2, 2).0);
}

#[test]
fn a_cloned_world_continues_identically() {
    let mut a: World = <World>::seeded(Scenario::reference(), 4).unwrap();
    let actions: Vec<f32> = (0..12).map(|i| action(0, i / 3, i % 3)).collect();
    for _ in 0..10 {
        a.step(&actions).unwrap();
    }
    let mut b = a.clone();
    for _ in 0..20 {
        let ra = a.step(&actions).map(|o| o.reward.to_bits());
        let rb = b.step(&actions).map(|o| o.reward.to_bits());
        assert_eq!(ra, rb);
        assert_eq!(a.state_hash(), b.state_hash());
    }
}
