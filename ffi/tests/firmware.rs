//! A C firmware in the loop: `ffi/firmware/` (C, built with Debian's
//! `arm-none-eabi-gcc`, linked with the thumbv7em staticlib) flies one UAV of
//! a D-GLIDE episode in `qemu-system-arm` (MPS2 AN386, Cortex-M4F). The host
//! runs the world, the base and the other UAVs and exchanges the real wire
//! bytes with it over the emulated UART, step by step: the firmware's action
//! flies its UAV, the host answers with the UAV's report and the base's
//! broadcast. The episode must be bit-identical to the same episode run on
//! the host alone (every action, the trajectory hash).
//!
//! Needs `arm-none-eabi-gcc` (Debian: `gcc-arm-none-eabi`,
//! `libnewlib-arm-none-eabi`) and `qemu-system-arm`; `scripts/test.sh`
//! installs them.

mod common;

use std::io::Write;
use std::process::Command;
use std::time::{Duration, Instant};

use common::{FLIGHT_UAV, Firmware, build_firmware, elf_text_size, fly, tool};
use glide_kernel::Scenario;
use glide_kernel::comm::local_obs_dim;
use glide_policy_runtime::{Activation, ActorSpec, Architecture, LayerSpec, ObsLayout, PolicySpec};

/// RAM one UAV may take besides its policy file, bytes (docs/c-api.md).
const RAM_BUDGET: usize = 40 * 1024;
/// Flash the firmware's code may take besides its policy file, bytes: with
/// the paper's f32 D-GLIDE actor (321,584 bytes, docs/c-api.md) it stays
/// under 411 KiB, leaving more than 100 KiB of a 512 KiB part (an
/// STM32F405RE's flash) to the application. The scenario specification's
/// table and its number reader (settings by name) take about 17 KB of it.
const CODE_BUDGET: usize = 96 * 1024;

/// A per-UAV policy of small fixed pseudo-random weights for `s`.
fn policy_bytes(s: &Scenario) -> Vec<u8> {
    let dim = local_obs_dim(s.num_uavs, s.num_mines, s.num_targets);
    let mut k = 7u32;
    let mut next = |n: usize, scale: f32| -> Vec<f32> {
        (0..n)
            .map(|_| {
                k = k.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
                ((k >> 9) as f32 / 8_388_608.0 - 1.0) * scale
            })
            .collect()
    };
    let weights: Vec<[Vec<f32>; 4]> = (0..s.num_uavs)
        .map(|_| {
            [
                next(dim * 24, 0.4),
                next(24, 0.1),
                next(24 * 3, 0.5),
                next(3, 0.1),
            ]
        })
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
        input: glide_policy_runtime::ActorInput::Observation,
        precision: glide_policy_runtime::Precision::F32,
        architecture: Architecture::PerUav,
        activation: Activation::Relu,
        obs_layout: ObsLayout::LocalView,
        obs_dim: dim,
        num_uavs: s.num_uavs,
        num_targets: s.num_targets,
        num_mines: s.num_mines,
        hidden: &[24],
        action_scale: s.max_accel_mps2,
        normalization: None,
        actors: &actors,
    };
    let mut bytes = vec![0u8; spec.encoded_len().unwrap()];
    let n = spec.encode(&mut bytes).unwrap();
    bytes.truncate(n);
    bytes
}

/// A machine that stops answering (here a process that reads nothing and
/// writes nothing) fails the test within the patience given, saying so,
/// rather than blocking the test command forever.
#[test]
fn a_firmware_that_stops_answering_is_reported_not_waited_for() {
    let start = Instant::now();
    let stalled = std::panic::catch_unwind(|| {
        let mut fw = Firmware::attach(Command::new("sleep").arg("600"), Duration::from_secs(1));
        fw.put_u32(0);
        fw.to.flush().unwrap();
        fw.get_u32()
    });
    let message = stalled.expect_err("a read from a stalled firmware returned");
    let message = message
        .downcast_ref::<String>()
        .cloned()
        .unwrap_or_default();
    assert!(message.contains("did not answer within 1s"), "{message}");
    assert!(
        start.elapsed() < Duration::from_secs(30),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn a_c_firmware_flies_one_uav_of_a_host_episode_bit_for_bit() {
    tool(
        "arm-none-eabi-gcc",
        "apt-get install gcc-arm-none-eabi libnewlib-arm-none-eabi",
    );
    tool("qemu-system-arm", "apt-get install qemu-system-arm");
    let elf = build_firmware();
    let s = Scenario::paper();
    let bytes = policy_bytes(&s);
    let f = fly(&elf, &s, &bytes, 5);
    assert_eq!(
        f.loop_actions.len(),
        f.host_actions.len(),
        "episode lengths"
    );
    for (t, (a, b)) in f.loop_actions.iter().zip(&f.host_actions).enumerate() {
        assert_eq!(a, b, "step {t}: the firmware's action");
    }
    assert_eq!(f.loop_hash, f.host_hash, "the trajectory");
    let (storage, init_stack, stack) = (f.storage, f.init_stack, f.stack);
    println!(
        "{} steps, UAV {FLIGHT_UAV} flown by the Cortex-M4F firmware, trajectory {:016x}; one UAV's storage {storage} bytes, peak stack {init_stack} bytes to start, {stack} bytes in flight, policy {} bytes",
        f.host_actions.len(),
        f.host_hash,
        bytes.len()
    );
    // One UAV's RAM budget besides its policy file (docs/c-api.md): its
    // storage, the stack of a whole flight, and the firmware's message buffer.
    let stack = stack.max(init_stack);
    assert!(
        storage as usize + stack as usize + 2048 <= RAM_BUDGET,
        "{storage} + {stack}"
    );
    let code = elf_text_size(&elf);
    println!("firmware code {code} bytes");
    assert!(code <= CODE_BUDGET, "firmware code {code} bytes");
    let _ = std::fs::remove_file(&elf);
}
