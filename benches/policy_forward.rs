//! Policy runtime forward passes: the default C-GLIDE actor (global state of
//! 4/4/8 -> 256 -> 256 -> 12), a D-GLIDE per-UAV actor (local view of 4/4/4 ->
//! 256 -> 256 -> 3), and the batch entry point at 6 and 64 observations.
//! Throughput is in FLOPs (2 per multiply-add), so criterion prints GFLOP/s
//! as "Gelem/s".
//!
//! `cargo bench --bench policy_forward`
// `criterion_group!` defines an undocumented `pub fn`.
#![allow(missing_docs)]

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glide::kernel::comm::local_obs_dim;
use glide::kernel::global_obs_dim;
use glide::runtime::{
    Activation, ActorSpec, Architecture, LayerSpec, ObsLayout, Policy, PolicySpec,
};

fn weights(dims: &[usize], seed: u64) -> Vec<(Vec<f32>, Vec<f32>)> {
    let mut s = seed;
    let mut next = move || {
        s = s.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = s;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 40) as f32 / 8_388_608.0 - 1.0
    };
    dims.windows(2)
        .map(|w| {
            let scale = 1.0 / (w[0] as f32).sqrt();
            (
                (0..w[0] * w[1]).map(|_| next() * scale).collect(),
                (0..w[1]).map(|_| next() * 0.1).collect(),
            )
        })
        .collect()
}

fn policy_bytes(
    architecture: Architecture,
    layout: ObsLayout,
    obs_dim: usize,
    uavs: usize,
) -> Vec<u8> {
    let out = if architecture == Architecture::Joint {
        3 * uavs
    } else {
        3
    };
    let w = weights(&[obs_dim, 256, 256, out], 1);
    let layers: Vec<LayerSpec> = w
        .iter()
        .map(|(w, b)| LayerSpec { weight: w, bias: b })
        .collect();
    let uav = if architecture == Architecture::Joint {
        255
    } else {
        0
    };
    let actors = [ActorSpec {
        uav,
        layers: &layers,
    }];
    let spec = PolicySpec {
        input: glide_policy_runtime::ActorInput::Observation,
        precision: glide::runtime::Precision::F32,
        architecture,
        activation: Activation::Relu,
        obs_layout: layout,
        obs_dim,
        num_uavs: uavs,
        num_targets: layout.entity_count(obs_dim, uavs).unwrap_or(1),
        num_mines: 0,
        hidden: &[256, 256],
        action_scale: 50.0,
        normalization: None,
        actors: &actors,
    };
    let mut bytes = vec![0u8; spec.encoded_len().unwrap()];
    spec.encode(&mut bytes).unwrap();
    bytes
}

fn bench(c: &mut Criterion) {
    let cases = [
        (
            "cglide_actor",
            Architecture::Joint,
            ObsLayout::Global,
            global_obs_dim(4, 4, 8),
        ),
        (
            "dglide_actor",
            Architecture::PerUav,
            ObsLayout::LocalView,
            local_obs_dim(4, 4, 4),
        ),
    ];
    let mut group = c.benchmark_group("policy_forward");
    for (name, arch, layout, obs_dim) in cases {
        let bytes = policy_bytes(arch, layout, obs_dim, 4);
        let policy = Policy::parse(&bytes).unwrap();
        let actor = policy.actor(0).unwrap();
        let flops = 2 * actor.multiply_adds() as u64;
        for batch in [1usize, 6, 64] {
            let obs: Vec<f32> = (0..obs_dim * batch)
                .map(|i| ((i % 17) as f32 - 8.0) / 8.0)
                .collect();
            let mut out = vec![0.0f32; actor.action_dim() * batch];
            group.throughput(Throughput::Elements(flops * batch as u64));
            group.bench_function(format!("{name}/batch{batch}"), |b| {
                b.iter(|| {
                    if batch == 1 {
                        actor.act(layout, black_box(&obs), &mut out).unwrap();
                    } else {
                        actor.act_batch(layout, black_box(&obs), &mut out).unwrap();
                    }
                    black_box(&out);
                })
            });
        }
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
