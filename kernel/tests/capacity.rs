//! Capacities are const parameters of the mission's types: they size its
//! memory and refuse counts above them, and change no bit of an episode.

use glide_kernel::comm::{LinkModel, Links, PerfectLink};
use glide_kernel::scripted::ScriptedPilot;
use glide_kernel::{
    ConfigError, Fnv1a, LinkedMission, MAX_ENTITIES, Mission, MissionSlot, Scenario, WorldError,
};

/// Reports dropped and delayed, broadcasts delayed: every queue of the
/// network carries messages.
const LOSSY: Links = Links {
    reports: LinkModel {
        drop_probability: 0.3,
        delay_steps: 2,
    },
    broadcasts: LinkModel {
        drop_probability: 0.2,
        delay_steps: 3,
    },
};

/// One episode of `s` (layout and links seeded `seed`), flown by the scripted
/// pilot with a deterministic wobble (even seeds) or by a fixed wandering
/// pattern (odd seeds), in a mission of capacities
/// `UAVS`/`MINES`/`TARGETS`: a hash of every step's world state, reward,
/// receptions, every UAV's local observation and the base's broadcast; and
/// the steps flown.
fn episode<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
    s: Scenario,
    links: Links,
    seed: u64,
) -> (u64, u32) {
    // A mission of 64 of each is about 0.8 MB, built and moved on the stack.
    std::thread::Builder::new()
        .stack_size(32 << 20)
        .spawn(move || fly::<UAVS, MINES, TARGETS>(s, links, seed))
        .unwrap()
        .join()
        .unwrap()
}

fn fly<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
    s: Scenario,
    links: Links,
    seed: u64,
) -> (u64, u32) {
    let mut m = LinkedMission::<UAVS, MINES, TARGETS>::with_link_models(s, links, seed).unwrap();
    let pilot = ScriptedPilot::for_scenario(&s);
    let n = s.num_uavs;
    let mut h = Fnv1a::new();
    let mut actions = vec![0.0f32; 3 * n];
    let mut obs = vec![0.0f32; m.view(0).obs_dim()];
    m.world().hash_state(&mut h);
    while !m.is_done() {
        let t = m.world().steps() as usize;
        for (i, a) in actions.chunks_exact_mut(3).enumerate() {
            if seed.is_multiple_of(2) {
                a.copy_from_slice(&pilot.act(m.view(i)));
                a[(t + i) % 3] += ((t * 7 + i * 3) % 5) as f32 * 0.1 - 0.2;
            } else {
                // Odd seeds wander: long episodes, mines found and hit late.
                for (k, x) in a.iter_mut().enumerate() {
                    *x = ((t * 31 + i * 17 + k * 7) % 23) as f32 / 11.0 - 1.0;
                }
            }
        }
        let step = m.step(&actions).unwrap();
        m.world().hash_state(&mut h);
        h.write_f32(step.outcome.reward);
        h.write(&step.comms.received.bits().to_le_bytes());
        for i in 0..n {
            m.write_local_observation(i, &mut obs).unwrap();
            for v in &obs {
                h.write_f32(*v);
            }
        }
        let base = m.network().base();
        h.write(&base.targets_destroyed().bits().to_le_bytes());
        for r in base.uavs() {
            h.write_u32(r.heard_step);
            h.write_f32(r.position.x);
        }
    }
    (h.finish(), m.world().steps())
}

/// The paper's 4/4/4 (and 6/5/3) at capacities 4, 6, 32 and 64: the same bits.
#[test]
fn capacities_change_no_bit() {
    for (s, links) in [
        (Scenario::paper(), Links::PERFECT),
        (Scenario::paper_mission(), LOSSY),
        (Scenario::paper().with_counts(6, 5, 3), LOSSY),
    ] {
        let (u, m, t) = (s.num_uavs, s.num_mines, s.num_targets);
        for seed in [4, 11] {
            let default = episode::<32, 32, 32>(s, links, seed);
            println!("{u}/{m}/{t} seed {seed}: {} steps", default.1);
            assert!(default.1 >= 9, "an episode of {} steps", default.1);
            assert_eq!(episode::<6, 6, 6>(s, links, seed), default, "{u}/{m}/{t}");
            assert_eq!(
                episode::<64, 64, 64>(s, links, seed),
                default,
                "{u}/{m}/{t}"
            );
            if (u, m, t) == (4, 4, 4) {
                assert_eq!(episode::<4, 4, 4>(s, links, seed), default);
            }
        }
    }
}

/// More than the default 32 of each: 40 of each flies at capacity 40 and at
/// the most, 64, with the same bits; 64 of each flies at 64.
#[test]
fn fleets_beyond_the_default_fly() {
    let mut s = Scenario::paper().with_counts(40, 40, 40);
    s.max_steps = 120;
    for seed in [1, 2] {
        let a = episode::<40, 40, 40>(s, LOSSY, seed);
        assert_eq!(episode::<64, 64, 64>(s, LOSSY, seed), a);
    }
    let mut s = Scenario::paper().with_counts(MAX_ENTITIES, MAX_ENTITIES, MAX_ENTITIES);
    s.max_steps = 60;
    let (_, steps) = episode::<64, 64, 64>(s, Links::PERFECT, 5);
    assert!(steps > 0);
    let mut m: Box<Mission<_, _, 64, 64, 64>> = Box::new(Mission::seeded(s, 5).unwrap());
    assert_eq!(m.views().len(), 64);
    assert_eq!(m.world().mines().len(), 64);
    let actions = vec![0.5f32; 3 * 64];
    m.step(&actions).unwrap();
}

/// A count above the mission type's capacity is refused, naming the field.
#[test]
fn counts_over_the_capacity_are_refused() {
    let over = |field, value, capacity| {
        WorldError::Config(ConfigError::OverCapacity {
            field,
            value,
            capacity,
        })
    };
    let s = Scenario::paper().with_counts(5, 4, 4);
    assert_eq!(
        Mission::<_, _, 4, 4, 4>::seeded(s, 1).unwrap_err(),
        over("num_uavs", 5, 4)
    );
    let s = Scenario::paper().with_counts(4, 4, 7);
    assert_eq!(
        Mission::<_, _, 8, 8, 6>::seeded(s, 1).unwrap_err(),
        over("num_targets", 7, 6)
    );
    let mut slot = MissionSlot::<4, 4, 4>::new();
    assert_eq!(
        slot.init_seeded(Scenario::paper().with_counts(4, 5, 4), 3)
            .unwrap_err(),
        over("num_mines", 5, 4)
    );
    let m = slot.init_seeded(Scenario::paper(), 3).unwrap();
    m.step(&[0.1f32; 12]).unwrap();
    assert_eq!(m.world().steps(), 1);
}

/// A mission's memory grows with its capacities: 4/4/4 is a small fraction
/// of the default 32 of each (the firmware's figure is measured on board,
/// `tests/onboard.rs`).
#[test]
fn memory_follows_the_capacities() {
    let small = size_of::<Mission<PerfectLink, PerfectLink, 4, 4, 4>>();
    let default = size_of::<Mission>();
    let most = size_of::<Mission<PerfectLink, PerfectLink, 64, 64, 64>>();
    println!("Mission bytes on this host: 4/4/4 {small}, 32/32/32 {default}, 64/64/64 {most}");
    assert!(small * 15 < default, "{small} vs {default}");
    assert!(default * 3 < most, "{default} vs {most}");
}
