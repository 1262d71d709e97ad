//! Any bytes drive the C ABI as a firmware would call it: a scenario, target
//! positions and a UAV index from the input, a valid per-UAV policy (or,
//! one time in eight, the input's own bytes as the policy), then a sequence
//! of report / sense / receive / act calls with arbitrary readings,
//! sightings and message bytes. No call may panic, and every action written
//! is finite and in [-1, 1].
#![no_main]

use std::sync::OnceLock;

use glide::kernel::comm::local_obs_dim;
use glide::runtime::{
    Activation, ActorSpec, Architecture, LayerSpec, ObsLayout, PolicySpec, Precision,
};
use glide_ffi::{
    GlideReadings, GlideScenario, GlideSighting, GlideStatus, glide_uav_act, glide_uav_init,
    glide_uav_receive, glide_uav_report, glide_uav_sense, glide_uav_storage_size,
};
use libfuzzer_sys::fuzz_target;

/// A per-UAV policy of every UAV of the 4/4/4 paper scenario, small weights.
fn policy() -> &'static [u8] {
    static BYTES: OnceLock<Vec<u8>> = OnceLock::new();
    BYTES.get_or_init(|| {
        let dim = local_obs_dim(4, 4, 4);
        let mut k = 1u32;
        let mut next = |n: usize| -> Vec<f32> {
            (0..n)
                .map(|_| {
                    k = k.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                    ((k >> 9) as f32 / 8_388_608.0 - 1.0) * 0.2
                })
                .collect()
        };
        let weights: Vec<[Vec<f32>; 4]> = (0..4)
            .map(|_| [next(dim * 8), next(8), next(8 * 3), next(3)])
            .collect();
        let layers: Vec<[LayerSpec; 2]> = weights
            .iter()
            .map(|w| {
                [
                    LayerSpec {
                        weight: &w[0],
                        bias: &w[1],
                    },
                    LayerSpec {
                        weight: &w[2],
                        bias: &w[3],
                    },
                ]
            })
            .collect();
        let actors: Vec<ActorSpec> = layers
            .iter()
            .enumerate()
            .map(|(i, l)| ActorSpec {
                uav: i as u8,
                layers: l,
            })
            .collect();
        let spec = PolicySpec {
            input: glide::runtime::ActorInput::Observation,
            precision: Precision::F32,
            architecture: Architecture::PerUav,
            activation: Activation::Relu,
            obs_layout: ObsLayout::LocalView,
            obs_dim: dim,
            num_uavs: 4,
            num_targets: 4,
            num_mines: 4,
            hidden: &[8],
            action_scale: 50.0,
            normalization: None,
            actors: &actors,
        };
        let mut bytes = vec![0u8; spec.encoded_len().expect("a valid spec")];
        spec.encode(&mut bytes).expect("a valid spec");
        bytes
    })
}

/// Reads the input front to back; zeros once it runs out.
struct Input<'a>(&'a [u8]);

impl<'a> Input<'a> {
    fn u8(&mut self) -> u8 {
        let (b, rest) = self.0.split_first().map_or((0, &[][..]), |(b, r)| (*b, r));
        self.0 = rest;
        b
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.u8(), self.u8(), self.u8(), self.u8()])
    }
    fn f32(&mut self) -> f32 {
        f32::from_bits(self.u32())
    }
    fn bytes(&mut self, n: usize) -> &'a [u8] {
        let n = n.min(self.0.len());
        let (b, rest) = self.0.split_at(n);
        self.0 = rest;
        b
    }
}

#[repr(align(16))]
struct Storage([u8; 1 << 16]);

fuzz_target!(|data: &[u8]| {
    let mut input = Input(data);
    assert!(glide_uav_storage_size() <= 1 << 16);
    let mut storage = Box::new(Storage([0u8; 1 << 16]));
    // Three inputs in four fly the policy's own 4/4/4 scenarios with targets
    // near the arena's centre, so that most runs get past init; the fourth
    // tries arbitrary scenarios, counts and target coordinates.
    // Settings text for the fourth kind: arbitrary bytes (a NUL ends it),
    // or names and values the specification knows, mixed.
    const WORDS: &[&[u8]] = &[
        b"threat=",
        b"sphere",
        b"cylinder",
        b"battery=",
        b"true",
        b"uavs=",
        b"2",
        b";",
        b"\n",
        b"=",
        b"reward_weights.time=",
        b"1e39",
        b"nan",
        b"hover_power_w=",
        b"-1",
    ];
    let mut settings: Vec<u8> = (0..input.u8() % 12)
        .flat_map(|_| {
            if input.u8() % 2 == 0 {
                WORDS[usize::from(input.u8()) % WORDS.len()].to_vec()
            } else {
                vec![input.u8()]
            }
        })
        .collect();
    settings.push(0);
    let (scenario, targets, uav) = if input.u8() % 4 != 0 {
        let scenario = GlideScenario {
            preset: input.u8() % 3,
            fidelity: input.u8() % 2,
            uavs: 4,
            mines: 4,
            targets: 4,
            broadcast_period_steps: u32::from(input.u8() % 9),
            settings: core::ptr::null(),
        };
        let targets: Vec<f32> = (0..8)
            .map(|_| f32::from(input.u8()) / 255.0 * 40.0 - 20.0)
            .collect();
        (scenario, targets, u32::from(input.u8() % 4))
    } else {
        let scenario = GlideScenario {
            preset: input.u8() % 4,
            fidelity: input.u8() % 3,
            uavs: u32::from(input.u8() % 6),
            mines: u32::from(input.u8() % 6),
            targets: u32::from(input.u8() % 6),
            broadcast_period_steps: u32::from(input.u8() % 9),
            settings: settings.as_ptr().cast(),
        };
        let targets: Vec<f32> = (0..2 * (input.u8() % 7) as usize)
            .map(|_| input.f32())
            .collect();
        (scenario, targets, u32::from(input.u8() % 5))
    };
    let own_policy;
    let policy: &[u8] = if input.u8() % 8 == 0 {
        let n = input.u32() as usize % 4096;
        own_policy = input.bytes(n).to_vec();
        &own_policy
    } else {
        policy()
    };
    let s = storage.0.as_mut_ptr();
    // SAFETY: every pointer is valid for the length passed with it.
    let status = unsafe {
        glide_uav_init(
            s,
            storage.0.len(),
            policy.as_ptr(),
            policy.len(),
            &scenario,
            targets.as_ptr(),
            targets.len() / 2,
            uav,
        )
    };
    if status != GlideStatus::Ok {
        return;
    }
    for _ in 0..64 {
        if input.0.is_empty() {
            break;
        }
        match input.u8() % 4 {
            0 => {
                let sightings: Vec<GlideSighting> = (0..input.u8() % 8)
                    .map(|_| GlideSighting {
                        index: input.u8(),
                        triggered: input.u8() % 3,
                        position: [input.f32(), input.f32()],
                    })
                    .collect();
                let readings = GlideReadings {
                    step: input.u32(),
                    status: input.u8() % 4,
                    energy_j: input.f32(),
                    position: [input.f32(), input.f32(), input.f32()],
                    velocity: [input.f32(), input.f32(), input.f32()],
                    targets_destroyed: input.u32(),
                    sightings: sightings.as_ptr(),
                    num_sightings: sightings.len(),
                };
                let cap = (input.u8() as usize) * 2;
                let mut out = vec![0u8; cap];
                let mut written = 0usize;
                // SAFETY: as above; `out` holds `cap` bytes.
                let _ =
                    unsafe { glide_uav_report(s, &readings, out.as_mut_ptr(), cap, &mut written) };
                assert!(written <= cap);
            }
            1 => {
                let n = input.u8() as usize * 2;
                let bytes = input.bytes(n);
                // SAFETY: as above.
                let _ = unsafe { glide_uav_sense(s, bytes.as_ptr(), bytes.len()) };
            }
            2 => {
                let n = input.u8() as usize * 4;
                let bytes = input.bytes(n);
                // SAFETY: as above.
                let _ = unsafe { glide_uav_receive(s, bytes.as_ptr(), bytes.len()) };
            }
            _ => {
                let mut action = [f32::NAN; 3];
                // SAFETY: as above; 3 floats.
                let status = unsafe { glide_uav_act(s, action.as_mut_ptr()) };
                if matches!(status, GlideStatus::Ok | GlideStatus::Fallback) {
                    for a in action {
                        assert!(
                            a.is_finite() && (-1.0..=1.0).contains(&a),
                            "{status:?}: {action:?}"
                        );
                    }
                }
            }
        }
    }
});
