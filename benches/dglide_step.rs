//! One full D-GLIDE step: world step, reports, base, broadcast, every UAV's
//! local observation, against the plain world step with the global
//! observation, and the mission step with the global observation (what the
//! Python package's `JointVectorEnv` does per sub-environment and step), at
//! 4, 16 and 64 of each (each at its own capacity) and at 4 of each in a
//! mission of the default capacity 32.
//!
//! `cargo bench --bench dglide_step`
// `criterion_group!` defines an undocumented `pub fn`.
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glide::kernel::comm::PerfectLink;
use glide::kernel::{Layout, Mission, Scenario, World};

mod common;
use common::action_table;

/// The three steps of `scenario` in missions of capacity `CAP` of each kind.
fn bench_at<const CAP: usize>(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    scenario: Scenario,
) {
    let layout = Layout::seeded(&scenario, 1).unwrap();
    let n = scenario.num_uavs;
    const STEPS: usize = 4096;
    let actions = action_table(3 * n * STEPS, 7);

    let mut world: Box<World<CAP, CAP, CAP>> = Box::new(World::new(scenario, &layout).unwrap());
    let mut global = vec![0.0f32; world.global_obs_dim()];
    let mut t = 0;
    group.bench_function(format!("world_global_obs/{name}"), |b| {
        b.iter(|| {
            if world.is_done() {
                world.reset(&layout).unwrap();
            }
            let a = &actions[3 * n * t..3 * n * (t + 1)];
            t = (t + 1) % STEPS;
            let out = world.step(black_box(a)).unwrap();
            world.write_global_observation(&mut global).unwrap();
            black_box((&global, out.reward));
        })
    });

    type Capped<const CAP: usize> = Mission<PerfectLink, PerfectLink, CAP, CAP, CAP>;
    let mut mission: Box<Capped<CAP>> = Box::new(Mission::new(scenario, &layout).unwrap());
    let mut t = 0;
    group.bench_function(format!("mission_global_obs/{name}"), |b| {
        b.iter(|| {
            if mission.is_done() {
                mission.reset(&layout).unwrap();
            }
            let a = &actions[3 * n * t..3 * n * (t + 1)];
            t = (t + 1) % STEPS;
            let step = mission.step(black_box(a)).unwrap();
            mission.write_global_observation(&mut global).unwrap();
            black_box((&global, step.outcome.reward));
        })
    });

    let mut mission: Box<Capped<CAP>> = Box::new(Mission::new(scenario, &layout).unwrap());
    let dim = mission.view(0).obs_dim();
    let mut local = vec![0.0f32; dim * n];
    let mut t = 0;
    group.bench_function(format!("dglide_local_obs/{name}"), |b| {
        b.iter(|| {
            if mission.is_done() {
                mission.reset(&layout).unwrap();
            }
            let a = &actions[3 * n * t..3 * n * (t + 1)];
            t = (t + 1) % STEPS;
            let step = mission.step(black_box(a)).unwrap();
            for (i, o) in local.chunks_exact_mut(dim).enumerate() {
                mission.write_local_observation(i, o).unwrap();
            }
            black_box((&local, step.outcome.reward));
        })
    });
}

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("dglide_step");
    group.throughput(Throughput::Elements(1));
    // Each fleet at its own capacity, and the paper's at the default 32 (the
    // capacity costs memory, not time: the counts decide the work).
    bench_at::<4>(&mut group, "4u4m4t", Scenario::paper());
    bench_at::<32>(&mut group, "4u4m4t-cap32", Scenario::paper());
    bench_at::<16>(
        &mut group,
        "16u16m16t",
        Scenario::paper().with_counts(16, 16, 16),
    );
    bench_at::<64>(
        &mut group,
        "64u64m64t",
        Scenario::paper().with_counts(64, 64, 64),
    );
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
