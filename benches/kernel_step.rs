//! One full kernel step including the global observation, for the 4/4/8
//! reference default, the 4/4/4 paper default and a 16/16/16 scenario.
//! Throughput is reported in steps; divide the time by N for ns per UAV-step.
//!
//! `cargo bench --bench kernel_step`

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glide::kernel::{Layout, Scenario, World};

/// Uniform actions in [-1, 1) from a splitmix64 stream: the benchmark's own,
/// independent of any RNG crate.
fn action_table(len: usize, seed: u64) -> Vec<f32> {
    let mut s = seed;
    (0..len)
        .map(|_| {
            s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
            let mut z = s;
            z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
            z ^= z >> 31;
            (z >> 40) as f32 / 8_388_608.0 - 1.0
        })
        .collect()
}

fn bench_step(c: &mut Criterion) {
    let cases = [
        ("reference_4u4m8t", Scenario::reference()),
        ("paper_4u4m4t", Scenario::paper()),
        ("paper_16u16m16t", Scenario::paper().with_counts(16, 16, 16)),
    ];
    let mut group = c.benchmark_group("kernel_step_with_global_obs");
    group.throughput(Throughput::Elements(1));
    for (name, scenario) in cases {
        let layout = Layout::seeded(&scenario, 1).unwrap();
        let mut world = World::new(scenario, &layout).unwrap();
        let dim = world.action_dim();
        const STEPS: usize = 4096;
        let actions = action_table(dim * STEPS, 7);
        let mut obs = vec![0.0f32; world.global_obs_dim()];
        let mut t = 0;
        group.bench_function(name, |b| {
            b.iter(|| {
                if world.is_done() {
                    world.reset(&layout).unwrap();
                }
                let a = &actions[dim * t..dim * (t + 1)];
                t = (t + 1) % STEPS;
                let out = world.step(black_box(a)).unwrap();
                world.write_global_observation(&mut obs).unwrap();
                black_box((&obs, out.reward));
            })
        });
    }
    group.finish();
}

criterion_group!(benches, bench_step);
criterion_main!(benches);
