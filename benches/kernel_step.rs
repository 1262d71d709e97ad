//! One full kernel step including the global observation, for the 4/4/8
//! reference default, the 4/4/4 paper default and a 16/16/16 scenario.
//! Throughput is reported in steps; divide the time by N for ns per UAV-step.
//!
//! `cargo bench --bench kernel_step`
// `criterion_group!` defines an undocumented `pub fn`.
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glide::kernel::{Layout, Scenario, World};

mod common;
use common::action_table;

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
        let mut world: World = World::new(scenario, &layout).unwrap();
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
