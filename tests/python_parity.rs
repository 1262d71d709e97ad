//! The episode that `python/tests/test_parity.py` flies through the Python
//! package's `JointVectorEnv` (3 sub-environments of the paper scenario with
//! a 40-step limit, `reset(seed=42)`, 120 steps of splitmix64 actions,
//! Gymnasium's next-step autoreset), flown here on the kernel's `Mission`
//! directly. Both hash every observation, reward and end flag the same way
//! and pin the same value, so Python and Rust agree bit for bit.

use glide::kernel::{EndReason, Fnv1a, Mission, Scenario};

/// What both sides pin.
const PARITY_HASH: u64 = 0x1138_1c1b_7b41_f879;

fn splitmix64(state: &mut u64) -> u64 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// An action in [-1, 1): 24 random bits, exact in f32 on both sides.
fn action(state: &mut u64) -> f32 {
    (splitmix64(state) >> 40) as f32 / 16_777_216.0 * 2.0 - 1.0
}

#[test]
fn the_python_parity_episode_has_the_pinned_hash() {
    let (n, seed, steps) = (3usize, 42u64, 120);
    let scenario = Scenario {
        max_steps: 40,
        ..Scenario::paper()
    };
    let mut missions: Vec<Mission> = (0..n)
        .map(|i| Mission::seeded(scenario, seed + i as u64).unwrap())
        .collect();
    let mut episode = vec![0u64; n];
    let mut ended = vec![false; n];
    let dim = missions[0].world().global_obs_dim();
    let mut obs = vec![0.0f32; dim];
    let mut rng = 7u64;
    let mut h = Fnv1a::new();
    let mut write_obs = |m: &Mission, h: &mut Fnv1a| {
        m.write_global_observation(&mut obs).unwrap();
        obs.iter().for_each(|&v| h.write_f32(v));
    };
    for m in &missions {
        write_obs(m, &mut h);
    }
    let a_dim = 3 * scenario.num_uavs;
    for _ in 0..steps {
        let actions: Vec<f32> = (0..n * a_dim).map(|_| action(&mut rng)).collect();
        for env in 0..n {
            let (reward, terminated, truncated) = if ended[env] {
                ended[env] = false;
                episode[env] += 1;
                let layout = seed + env as u64 + episode[env] * n as u64;
                missions[env].reset_seeded(layout).unwrap();
                (0.0, false, false)
            } else {
                let out = missions[env]
                    .step(&actions[env * a_dim..(env + 1) * a_dim])
                    .unwrap()
                    .outcome;
                ended[env] = out.end.is_some();
                let (terminated, truncated) = EndReason::flags(out.end);
                (out.reward, terminated, truncated)
            };
            write_obs(&missions[env], &mut h);
            h.write_f32(reward);
            h.write(&[terminated as u8, truncated as u8]);
        }
    }
    assert!(
        episode.iter().all(|&e| e >= 2),
        "autoresets happened: {episode:?}"
    );
    assert_eq!(h.finish(), PARITY_HASH, "{:#018x}", h.finish());
}
