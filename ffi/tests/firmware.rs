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

use std::io::{BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use glide_kernel::comm::{MAX_BROADCAST_LEN, local_obs_dim, make_report};
use glide_kernel::{Fnv1a, Mission, Scenario};
use glide_pilot::Pilot;
use glide_policy_runtime::{
    Activation, ActorSpec, Architecture, LayerSpec, ObsLayout, Policy, PolicySpec,
};

const FLIGHT_UAV: usize = 1;

/// The longest the firmware may take to answer one read: QEMU runs a whole
/// step in milliseconds, so a stall is a fault, reported rather than waited
/// on forever.
const ANSWER_TIMEOUT: Duration = Duration::from_secs(60);

/// RAM one UAV may take besides its policy file, bytes (docs/c-api.md).
const RAM_BUDGET: usize = 40 * 1024;
/// Flash the firmware's code may take besides its policy file, bytes: with
/// the paper's f32 D-GLIDE actor (321,584 bytes, docs/c-api.md) it stays
/// under 411 KiB, leaving more than 100 KiB of a 512 KiB part (an
/// STM32F405RE's flash) to the application. The scenario specification's
/// table and its number reader (settings by name) take about 17 KB of it.
const CODE_BUDGET: usize = 96 * 1024;

/// The `.text` size of an ELF, by `arm-none-eabi-size`.
fn elf_text_size(elf: &Path) -> usize {
    let out = Command::new("arm-none-eabi-size")
        .arg(elf)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .nth(1)
        .expect("arm-none-eabi-size prints a row");
    line.split_whitespace().next().unwrap().parse().unwrap()
}

fn tool(name: &str, install: &str) {
    let ok = Command::new(name)
        .arg("--version")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    assert!(
        ok,
        "`{name}` is needed for the firmware-in-the-loop test: {install}"
    );
}

/// The staticlib for the Cortex-M4F and the firmware linked with it.
fn build_firmware() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let target = "thumbv7em-none-eabihf";
    let status = Command::new(cargo)
        .args([
            "build",
            "--release",
            "--quiet",
            "-p",
            "glide-ffi",
            "--target",
            target,
        ])
        .status()
        .expect("cargo runs");
    assert!(status.success(), "the thumbv7em staticlib build failed");
    let target_dir = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("../target"));
    let lib = target_dir.join(target).join("release/libglide_ffi.a");
    let elf = std::env::temp_dir().join(format!("glide-firmware-{}.elf", std::process::id()));
    let fw = root.join("firmware");
    let out = Command::new("arm-none-eabi-gcc")
        .args([
            "-mcpu=cortex-m4",
            "-mthumb",
            "-mfloat-abi=hard",
            "-mfpu=fpv4-sp-d16",
        ])
        .args([
            "-O2",
            "-std=c11",
            "-Wall",
            "-Wextra",
            "-Werror",
            "-ffreestanding",
            "-nostdlib",
        ])
        .args([
            "-ffunction-sections",
            "-fdata-sections",
            "-Wl,--gc-sections",
        ])
        .arg("-Wl,--no-warn-execstack")
        .arg("-I")
        .arg(root.join("include"))
        .arg("-T")
        .arg(fw.join("firmware.ld"))
        .arg(fw.join("startup.c"))
        .arg(fw.join("main.c"))
        .arg(&lib)
        .args(["-lgcc", "-o"])
        .arg(&elf)
        .output()
        .expect("arm-none-eabi-gcc runs");
    assert!(
        out.status.success(),
        "the firmware build failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    elf
}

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

struct Firmware {
    child: Child,
    /// How long one answer may take ([`ANSWER_TIMEOUT`]).
    patience: Duration,
    to: ChildStdin,
    /// The firmware's little-endian words, read off QEMU's UART by a thread
    /// of their own, so that each wait for one is bounded.
    from: Receiver<u32>,
}

impl Firmware {
    fn start(elf: &Path) -> Self {
        let mut qemu = Command::new("qemu-system-arm");
        qemu.args([
            "-machine",
            "mps2-an386",
            "-cpu",
            "cortex-m4",
            "-display",
            "none",
        ])
        .args(["-monitor", "none", "-serial", "stdio"])
        .args([
            "-semihosting-config",
            "enable=on,target=native",
            "-icount",
            "shift=0",
        ])
        .arg("-kernel")
        .arg(elf);
        Self::attach(&mut qemu, ANSWER_TIMEOUT)
    }

    /// Starts `cmd` as the firmware's machine, speaking over its stdin and stdout.
    fn attach(cmd: &mut Command, patience: Duration) -> Self {
        let mut child = cmd
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::inherit())
            .spawn()
            .expect("the firmware's machine starts");
        let to = child.stdin.take().unwrap();
        let mut uart = BufReader::new(child.stdout.take().unwrap());
        let (words, from) = mpsc::channel();
        std::thread::spawn(move || {
            let mut b = [0u8; 4];
            while uart.read_exact(&mut b).is_ok() && words.send(u32::from_le_bytes(b)).is_ok() {}
        });
        Self {
            child,
            patience,
            to,
            from,
        }
    }

    fn put_u32(&mut self, v: u32) {
        self.to.write_all(&v.to_le_bytes()).unwrap();
    }

    fn put_frame(&mut self, bytes: &[u8]) {
        self.put_u32(bytes.len() as u32);
        self.to.write_all(bytes).unwrap();
    }

    fn get_u32(&mut self) -> u32 {
        match self.from.recv_timeout(self.patience) {
            Ok(v) => v,
            Err(RecvTimeoutError::Timeout) => {
                let _ = self.child.kill();
                panic!(
                    "the firmware did not answer within {:?}: QEMU stalled and was killed",
                    self.patience
                )
            }
            Err(RecvTimeoutError::Disconnected) => {
                panic!("the firmware stopped answering (QEMU exited: see its messages above)")
            }
        }
    }

    /// Waits, bounded, for QEMU to exit after the firmware's last word.
    fn wait(&mut self) -> std::process::ExitStatus {
        let start = Instant::now();
        loop {
            if let Some(status) = self.child.try_wait().expect("QEMU is waitable") {
                return status;
            }
            if start.elapsed() > self.patience {
                let _ = self.child.kill();
                panic!(
                    "QEMU did not exit within {:?} of the firmware's end; killed",
                    self.patience
                );
            }
            std::thread::sleep(Duration::from_millis(20));
        }
    }
}

impl Drop for Firmware {
    /// A failed test leaves no QEMU behind (a no-op after a clean exit).
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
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
    let policy = Policy::parse(&bytes).unwrap();
    let seed = 5;

    // The host alone.
    let (host_hash, host_actions) = run(&s, &policy, seed, None);

    // The same episode with UAV 1 in the firmware.
    let mut fw = Firmware::start(&elf);
    fw.put_frame(&bytes);
    for v in [
        0,
        0,
        s.num_uavs as u32,
        s.num_mines as u32,
        s.num_targets as u32,
        0,
    ] {
        fw.put_u32(v);
    }
    let mission = Mission::seeded(s, seed).unwrap();
    fw.put_u32(s.num_targets as u32);
    for t in mission.world().targets() {
        fw.put_u32(t.centre.x.to_bits());
        fw.put_u32(t.centre.y.to_bits());
    }
    fw.put_u32(FLIGHT_UAV as u32);
    fw.to.flush().unwrap();
    assert_eq!(fw.get_u32(), 0, "the self-test on the Cortex-M4F");
    assert_eq!(fw.get_u32(), 0, "glide_uav_init on the Cortex-M4F");
    let storage = fw.get_u32();
    let (loop_hash, loop_actions) = run(&s, &policy, seed, Some(&mut fw));
    fw.put_u32(u32::MAX);
    fw.to.flush().unwrap();
    let init_stack = fw.get_u32();
    let stack = fw.get_u32();
    let status = fw.wait();
    assert!(status.success(), "the firmware ended with {status}");

    assert_eq!(loop_actions.len(), host_actions.len(), "episode lengths");
    for (t, (a, b)) in loop_actions.iter().zip(&host_actions).enumerate() {
        assert_eq!(a, b, "step {t}: the firmware's action");
    }
    assert_eq!(loop_hash, host_hash, "the trajectory");
    println!(
        "{} steps, UAV {FLIGHT_UAV} flown by the Cortex-M4F firmware, trajectory {host_hash:016x}; one UAV's storage {storage} bytes, peak stack {init_stack} bytes to start, {stack} bytes in flight, policy {} bytes",
        host_actions.len(),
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

/// Runs one episode; with `fw`, UAV `FLIGHT_UAV`'s action comes from the
/// firmware, which gets its report and the broadcasts. Returns the
/// trajectory hash and that UAV's actions (as bits).
fn run(
    s: &Scenario,
    policy: &Policy<'_>,
    seed: u64,
    mut fw: Option<&mut Firmware>,
) -> (u64, Vec<[u32; 3]>) {
    let mut mission = Mission::seeded(*s, seed).unwrap();
    let pilot = Pilot::new(policy, s).unwrap();
    let mut actions = vec![0.0f32; 3 * s.num_uavs];
    let mut hash = Fnv1a::new();
    let mut flown = Vec::new();
    while !mission.is_done() {
        pilot.act(&mission, &mut actions).unwrap();
        let at = 3 * FLIGHT_UAV;
        if let Some(fw) = fw.as_deref_mut() {
            assert_eq!(fw.get_u32(), 0, "glide_uav_act's status");
            for a in &mut actions[at..at + 3] {
                *a = f32::from_bits(fw.get_u32());
            }
        }
        flown.push([0, 1, 2].map(|k| actions[at + k].to_bits()));
        let step = mission.step(&actions).unwrap();
        mission.world().hash_state(&mut hash);
        hash.write_f32(step.outcome.reward);
        if let Some(fw) = fw.as_deref_mut() {
            if mission.is_done() {
                break;
            }
            let mut wire = [0u8; MAX_BROADCAST_LEN];
            let world = mission.world();
            let n = make_report(world, FLIGHT_UAV, &step.outcome.events)
                .encode(&mut wire)
                .unwrap();
            fw.put_frame(&wire[..n]);
            if step.comms.broadcast {
                let n = mission
                    .network()
                    .base()
                    .broadcast(world.steps())
                    .encode(&mut wire)
                    .unwrap();
                fw.put_frame(&wire[..n]);
            } else {
                fw.put_frame(&[]);
            }
            fw.to.flush().unwrap();
        }
    }
    (hash.finish(), flown)
}
