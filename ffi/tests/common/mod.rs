//! The firmware in the loop, shared by `firmware.rs` (its budgets) and
//! `ffi/examples/fly_firmware.rs` (docs/tutorial.md's flight): the C firmware of
//! `ffi/firmware/` built for the Cortex-M4F, QEMU driven over its UART, and
//! the host's side of the episode.
#![allow(dead_code)] // each test binary uses its own subset

use std::io::{BufReader, Read, Write};
use std::path::{Path, PathBuf};
use std::process::{Child, ChildStdin, Command, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::time::{Duration, Instant};

use glide_kernel::comm::{MAX_BROADCAST_LEN, make_report};
use glide_kernel::{EndReason, Fnv1a, Mission, Scenario};
use glide_pilot::Pilot;
use glide_policy_runtime::Policy;

/// The UAV the firmware flies.
pub const FLIGHT_UAV: usize = 1;

/// The longest the firmware may take to answer one read: QEMU runs a whole
/// step in milliseconds, so a stall is a fault, reported rather than waited
/// on forever.
pub const ANSWER_TIMEOUT: Duration = Duration::from_secs(60);

/// The largest policy file the firmware takes (`policy` in `ffi/firmware/main.c`).
pub const FIRMWARE_POLICY_CAPACITY: usize = 1 << 20;

/// The `.text` size of an ELF, by `arm-none-eabi-size`.
pub fn elf_text_size(elf: &Path) -> usize {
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

pub fn tool(name: &str, install: &str) {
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
pub fn build_firmware() -> PathBuf {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let target = "thumbv7em-none-eabihf";
    let status = Command::new(cargo)
        .current_dir(root)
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

pub struct Firmware {
    child: Child,
    /// How long one answer may take ([`ANSWER_TIMEOUT`]).
    patience: Duration,
    pub to: ChildStdin,
    /// The firmware's little-endian words, read off QEMU's UART by a thread
    /// of their own, so that each wait for one is bounded.
    from: Receiver<u32>,
}

impl Firmware {
    pub fn start(elf: &Path) -> Self {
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
    pub fn attach(cmd: &mut Command, patience: Duration) -> Self {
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

    pub fn put_u32(&mut self, v: u32) {
        self.to.write_all(&v.to_le_bytes()).unwrap();
    }

    pub fn put_frame(&mut self, bytes: &[u8]) {
        self.put_u32(bytes.len() as u32);
        self.to.write_all(bytes).unwrap();
    }

    pub fn get_u32(&mut self) -> u32 {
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
    pub fn wait(&mut self) -> std::process::ExitStatus {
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

/// What one flight of UAV [`FLIGHT_UAV`] in the firmware gave, beside the
/// same episode on the host alone.
pub struct Flight {
    /// The host's trajectory hash, and the firmware-in-the-loop one.
    pub host_hash: u64,
    pub loop_hash: u64,
    /// The UAV's actions (bits), on the host and from the firmware.
    pub host_actions: Vec<[u32; 3]>,
    pub loop_actions: Vec<[u32; 3]>,
    /// One UAV's storage, the peak stack to start and in flight, bytes.
    pub storage: u32,
    pub init_stack: u32,
    pub stack: u32,
    /// The episode as the host saw it end.
    pub end: Option<EndReason>,
    pub targets_destroyed: u32,
    pub mines_triggered: u32,
    pub uavs_live: u32,
}

/// Flies episode `seed` of `s` with the policy file `bytes`, UAV
/// [`FLIGHT_UAV`] in the firmware `elf`, and on the host alone.
pub fn fly(elf: &Path, s: &Scenario, bytes: &[u8], seed: u64) -> Flight {
    let policy = Policy::parse(bytes).unwrap();
    let (host_hash, host_actions, _) = run(s, &policy, seed, None);
    let mut fw = Firmware::start(elf);
    fw.put_frame(bytes);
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
    let mission: Mission = Mission::seeded(*s, seed).unwrap();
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
    let (loop_hash, loop_actions, end) = run(s, &policy, seed, Some(&mut fw));
    fw.put_u32(u32::MAX);
    fw.to.flush().unwrap();
    let init_stack = fw.get_u32();
    let stack = fw.get_u32();
    let status = fw.wait();
    assert!(status.success(), "the firmware ended with {status}");
    Flight {
        host_hash,
        loop_hash,
        host_actions,
        loop_actions,
        storage,
        init_stack,
        stack,
        end: end.end,
        targets_destroyed: end.targets_destroyed,
        mines_triggered: end.mines_triggered,
        uavs_live: end.uavs_live,
    }
}

/// Runs one episode; with `fw`, UAV `FLIGHT_UAV`'s action comes from the
/// firmware, which gets its report and the broadcasts. Returns the
/// trajectory hash, that UAV's actions (as bits) and the episode's statistics.
pub fn run(
    s: &Scenario,
    policy: &Policy<'_>,
    seed: u64,
    mut fw: Option<&mut Firmware>,
) -> (u64, Vec<[u32; 3]>, glide_kernel::EpisodeStats) {
    let mut mission: Mission = Mission::seeded(*s, seed).unwrap();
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
            let n = make_report(world, FLIGHT_UAV).encode(&mut wire).unwrap();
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
    (hash.finish(), flown, *mission.world().stats())
}
