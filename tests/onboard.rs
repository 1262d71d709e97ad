//! The onboard test: the same D-GLIDE episode on the host and on an emulated
//! Cortex-M4F must give identical bits.
//!
//! It writes a D-GLIDE policy file (one 256-256 ReLU actor per UAV, seeded
//! weights), builds the firmware of `tests/onboard/` for
//! `thumbv7em-none-eabihf` with that file embedded, runs it in
//! `qemu-system-arm -machine mps2-an386 -cpu cortex-m4` with semihosting, and
//! compares its output, line by line, with the same episode run here
//! (`tests/onboard/src/episode.rs` is compiled into both). It also prints the
//! firmware's footprint and instructions per inference.
//!
//! Needs `rustup target add thumbv7em-none-eabihf` and `qemu-system-arm`
//! (Debian: `apt-get install qemu-system-arm`); `./scripts/test.sh` installs both.

mod common;
use common::{Weights, encode, random_weights};

use std::io::Read;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use glide::kernel::Scenario;
use glide::runtime::{Activation, Architecture, ObsLayout, Policy, PolicySpec, Precision};

#[path = "onboard/src/episode.rs"]
mod episode;

const QEMU_TIMEOUT: Duration = Duration::from_secs(300);

/// A D-GLIDE policy file for scenario `s`: one actor per UAV over its local
/// view (with the mission block where the scenario has one), seeded uniform
/// weights scaled by sqrt(3 / fan_in) (unit variance per layer), stored at
/// `precision`.
fn dglide_policy(s: &Scenario, precision: Precision, hidden: [usize; 2], seed: u64) -> Vec<u8> {
    let obs_dim = s.local_obs_dim();
    let dims = [obs_dim, hidden[0], hidden[1], 3];
    let mut state = seed;
    let weights: Vec<Weights> = (0..s.num_uavs)
        .map(|_| random_weights(&dims, 3f32.sqrt(), 0.05, &mut state))
        .collect();
    let uavs: Vec<u8> = (0..s.num_uavs as u8).collect();
    let base = PolicySpec {
        input: glide::runtime::ActorInput::Observation,
        precision,
        architecture: Architecture::PerUav,
        activation: Activation::Relu,
        obs_layout: ObsLayout::LocalView.with_mission(s.rules.extends_observation()),
        obs_dim,
        num_uavs: s.num_uavs,
        num_targets: s.num_targets,
        num_mines: s.num_mines,
        hidden: &hidden,
        action_scale: s.max_accel_mps2,
        normalization: None,
        actors: &[],
    };
    encode(base, &weights, &uavs)
}

fn require(tool: &str, args: &[&str], help: &str) {
    let ok = Command::new(tool)
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    assert!(ok, "`{tool}` is not available: {help}");
}

fn build_firmware(policy: &Path, mission_policy: &Path) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/onboard");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let status = Command::new(cargo)
        .current_dir(&dir)
        .args(["build", "--release", "--quiet"])
        .env("GLIDE_ONBOARD_POLICY", policy)
        .env("GLIDE_ONBOARD_MISSION_POLICY", mission_policy)
        // The host build's settings must not leak into the firmware build.
        .env_remove("RUSTFLAGS")
        .env_remove("CARGO_ENCODED_RUSTFLAGS")
        .env_remove("CARGO_BUILD_TARGET")
        .env_remove("CARGO_TARGET_DIR")
        .status()
        .expect("cargo runs");
    assert!(status.success(), "the firmware build failed");
    dir.join("target/thumbv7em-none-eabihf/release/glide-onboard")
}

fn run_qemu(elf: &Path) -> String {
    let mut child = Command::new("qemu-system-arm")
        .args([
            "-machine",
            "mps2-an386",
            "-cpu",
            "cortex-m4",
            "-nographic",
            "-monitor",
            "none",
        ])
        .args([
            "-serial",
            "none",
            "-semihosting-config",
            "enable=on,target=native",
        ])
        .args(["-icount", "shift=0", "-kernel"])
        .arg(elf)
        .stdout(Stdio::piped())
        .stderr(Stdio::inherit())
        .spawn()
        .expect("qemu-system-arm starts");
    let start = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("qemu is waitable") {
            break status;
        }
        if start.elapsed() > QEMU_TIMEOUT {
            let _ = child.kill();
            panic!("the firmware did not finish within {QEMU_TIMEOUT:?}");
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    let mut out = String::new();
    child
        .stdout
        .take()
        .unwrap()
        .read_to_string(&mut out)
        .unwrap();
    println!(
        "firmware ran for {:.1} s of host time",
        start.elapsed().as_secs_f64()
    );
    assert!(status.success(), "the firmware failed ({status}):\n{out}");
    out
}

/// The f32 policy's episode, and its instruction budget (at most 3 per
/// multiply-add).
#[test]
fn host_and_cortex_m4f_fly_the_same_episode() {
    let (macs, worst) = fly_on_host_and_board(Precision::F32, [256, 256]);
    assert!(
        worst <= 3 * macs,
        "{worst} instructions for {macs} multiply-adds"
    );
}

/// The same episode with int8 weights: host and board still agree bit for
/// bit (the same dequantize-then-multiply-add in the same order). Its
/// instruction count is reported, not budgeted: each weight costs a load,
/// a conversion and a multiply more.
#[test]
fn host_and_cortex_m4f_fly_the_same_int8_episode() {
    fly_on_host_and_board(Precision::Int8, [256, 256]);
}

/// The same episode with int8 weights and int16 activations: host and board
/// agree bit for bit (exact integer sums, then the same f32 operations), and
/// the DSP kernel (SMLAD, two multiply-adds per instruction) keeps the worst
/// of 1000 random observations at 2 instructions per multiply-add or fewer,
/// quantization of every layer's input included. Then once more with a
/// first hidden layer of 252, whose 252-byte rows leave a group of four
/// inputs after the assembly's steps of eight: that tail's bits too.
#[test]
fn host_and_cortex_m4f_fly_the_same_int8_act16_episode() {
    let (macs, worst) = fly_on_host_and_board(Precision::Int8Act16, [256, 256]);
    assert!(
        worst <= 2 * macs,
        "{worst} instructions for {macs} multiply-adds"
    );
    fly_on_host_and_board(Precision::Int8Act16, [252, 256]);
}

/// An actor trained elsewhere: `tests/fixtures/sb3-actor-dglide.onnx`, an
/// MLP as `torch.onnx.export` writes a Stable-Baselines3 policy (64-64 ReLU,
/// a baked-in normalization), and `sb3-actor-dglide.glpf`, what `glide
/// import --architecture dglide` made of it (`python/tests/test_onnx_import.py`
/// checks both fixtures are what the model and the import write, and the
/// actions against ONNX Runtime's). The board flies it as the host does.
#[test]
fn host_and_cortex_m4f_fly_an_imported_onnx_actor() {
    let path =
        PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/fixtures/sb3-actor-dglide.glpf");
    let policy = std::fs::read(&path).unwrap();
    let h = *Policy::parse(&policy).unwrap().header();
    assert_eq!(
        (h.architecture, h.normalized, h.num_hidden),
        (Architecture::PerUav, true, 2)
    );
    fly_on_host_and_board_with(&policy, "onboard-policy-imported.glpf", "imported");
}

/// A mean-field set policy (the set body, `docs/policy-format.md`: entity
/// encoders 64 wide pooled by their mean, then 256-256 ReLU; one actor every
/// UAV runs) with seeded weights, flown on host and board: the same bits, at
/// most 3 instructions per multiply-add (every entity slot counted as present).
#[test]
fn host_and_cortex_m4f_fly_the_same_set_policy_episode() {
    use glide::runtime::{ActorSpec, Egocentric, Entities, EntityKind, LayerSpec};
    let s = episode::scenario();
    let mission = s.rules.extends_observation();
    let e = 64;
    let mut state = 7;
    let mut weights: Weights = EntityKind::ALL
        .iter()
        .flat_map(|&k| {
            random_weights(
                &[Entities::width(k, mission), e],
                3f32.sqrt(),
                0.05,
                &mut state,
            )
        })
        .collect();
    let dense_in = Entities::own_width(mission) + 3 * e;
    weights.extend(random_weights(
        &[dense_in, 256, 256, 3],
        3f32.sqrt(),
        0.05,
        &mut state,
    ));
    let layers: Vec<LayerSpec> = weights
        .iter()
        .map(|(w, b)| LayerSpec { weight: w, bias: b })
        .collect();
    let actors = [ActorSpec {
        uav: glide::runtime::format::NO_UAV,
        layers: &layers,
    }];
    let spec = PolicySpec {
        input: glide::runtime::ActorInput::Entities(Egocentric::for_arena(s.length_m, s.breadth_m)),
        precision: Precision::F32,
        architecture: Architecture::Shared,
        activation: Activation::Relu,
        obs_layout: ObsLayout::LocalView.with_mission(mission),
        obs_dim: s.local_obs_dim(),
        num_uavs: s.num_uavs,
        num_targets: s.num_targets,
        num_mines: s.num_mines,
        hidden: &[256, 256],
        action_scale: s.max_accel_mps2,
        normalization: None,
        actors: &actors,
    };
    let mut policy = vec![0u8; spec.encoded_len().unwrap()];
    spec.encode(&mut policy).unwrap();
    let (macs, worst) =
        fly_on_host_and_board_with(&policy, "onboard-policy-set.glpf", "set body f32");
    assert!(
        worst <= 3 * macs,
        "{worst} instructions for {macs} multiply-adds"
    );
}

/// The 16/16/16 line of a set policy's firmware run (`inference16 ...`):
/// (multiply-adds, the most instructions of 1000 random observations).
fn fleet16_inference(firmware: &str) -> (u64, u64) {
    let line = firmware
        .lines()
        .find(|l| l.starts_with("inference16"))
        .expect("the set policy's 16/16/16 report");
    let field = |key: &str| -> u64 {
        let words: Vec<&str> = line.split_whitespace().collect();
        let at = words.iter().position(|w| *w == key).unwrap();
        words[at + 1].parse().unwrap()
    };
    println!(
        "set body at 16/16/16: {:.2} instructions per multiply-add (worst of 1000 random observations)",
        field("max") as f64 / field("multiply_adds") as f64
    );
    (field("multiply_adds"), field("max"))
}

/// The published mission policy the board flies: D-GLIDE taught by the
/// planner, seed 1 (docs/mission.md).
const MISSION_POLICY: &str = "docs/results/teacher/dglide-teacher-3m-s1/policy.glpf";

/// Flies the episode on the host and in QEMU, requires the same lines, and
/// returns (multiply-adds per inference, the most instructions of 1000
/// random observations), for a policy with hidden layers `hidden` wide. The
/// firmware directory is shared, so the tests take turns.
fn fly_on_host_and_board(precision: Precision, hidden: [usize; 2]) -> (u64, u64) {
    let policy = dglide_policy(&episode::scenario(), precision, hidden, 42);
    let name = format!("onboard-policy-{precision:?}-{}.glpf", hidden[0]).to_lowercase();
    fly_on_host_and_board_with(&policy, &name, &format!("{precision:?}"))
}

/// [`fly_on_host_and_board`] for the policy file `policy`, written to `name`
/// for the firmware build; `what` names it in the report.
fn fly_on_host_and_board_with(policy: &[u8], name: &str, what: &str) -> (u64, u64) {
    static FIRMWARE: std::sync::Mutex<()> = std::sync::Mutex::new(());
    let _turn = FIRMWARE.lock().unwrap_or_else(|e| e.into_inner());
    require(
        "qemu-system-arm",
        &["--version"],
        "install it (Debian: apt-get install qemu-system-arm) or run ./scripts/test.sh",
    );
    let path = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join(name);
    std::fs::write(&path, policy).unwrap();

    // The published mission policy (docs/mission.md), flown as trained.
    let mission_path = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join(MISSION_POLICY);
    let mission = std::fs::read(&mission_path).unwrap();

    let mut host = String::new();
    let mut slot = Box::new(episode::Slot::new());
    episode::run(&Policy::parse(policy).unwrap(), &mut slot, &mut host).unwrap();
    episode::run_missions(&Policy::parse(&mission).unwrap(), &mut slot, &mut host).unwrap();
    let mut slot16 = Box::new(episode::Slot16::new());
    episode::run_fleet16(&Policy::parse(policy).unwrap(), &mut slot16, &mut host).unwrap();
    print!("host:\n{host}");
    // The missions ran: the policy's and the scripted pilot's, both home.
    assert!(host.contains("mission episode steps"), "{host}");
    assert!(host.contains("mission end Some(MissionComplete)"), "{host}");
    assert!(host.contains("scripted episode steps"), "{host}");
    assert!(
        host.contains("scripted end Some(MissionComplete)"),
        "{host}"
    );

    let elf = build_firmware(&path, &mission_path);
    let firmware = run_qemu(&elf);
    print!("firmware:\n{firmware}");

    let episode_lines: Vec<&str> = firmware
        .lines()
        .filter(|l| !l.starts_with("footprint") && !l.starts_with("inference"))
        .collect();
    let host_lines: Vec<&str> = host.lines().collect();
    assert!(
        host_lines.iter().any(|l| l.starts_with("trajectory")),
        "{host}"
    );
    assert!(
        !host_lines
            .iter()
            .any(|l| l.split_whitespace().any(|w| w == "error")),
        "{host}"
    );
    assert_eq!(episode_lines, host_lines, "host and firmware disagree");
    assert!(
        firmware.lines().any(|l| l.starts_with("footprint")),
        "no footprint report"
    );
    // `-icount shift=0` makes the instruction count exact and the same on
    // every run, so a budget on it is not a timing.
    let field = |line: &str, key: &str| -> u64 {
        let words: Vec<&str> = line.split_whitespace().collect();
        let at = words.iter().position(|w| *w == key).unwrap();
        words[at + 1].parse().unwrap()
    };
    let timed = firmware
        .lines()
        .find(|l| l.starts_with("inference multiply_adds"))
        .expect("an inference report");
    let random = firmware
        .lines()
        .find(|l| l.starts_with("inference over 1000"))
        .expect("the random-observation report");
    // The mission lives in a static slot, built in place: neither it nor a
    // copy of it is on the stack, and it takes no flash (all-zero, in .bss).
    let footprint = firmware
        .lines()
        .find(|l| l.starts_with("footprint text"))
        .unwrap();
    let sizes = firmware
        .lines()
        .find(|l| l.starts_with("footprint sizes"))
        .unwrap();
    let (slot, bss, data) = (
        field(sizes, "slot"),
        field(footprint, "bss"),
        field(footprint, "data"),
    );
    // Capacities of 4/4/4 (issue 27's goal: at most 24 KB for the slot).
    assert!(slot <= 24 * 1024, "a 4/4/4 mission slot of {slot} bytes");
    assert!(
        slot <= bss && data < 1024,
        ".bss holds {bss} and .data {data} bytes: the {slot}-byte mission slot left .bss"
    );
    let macs = field(timed, "multiply_adds");
    let worst = field(random, "max");
    // A set policy also flew 16 UAVs, 16 mines and 16 targets (the same lines
    // on both sides, above); its inference there is reported, not bounded:
    // the encoders' rows carry a per-entity cost (their frame, the pooling)
    // that the 3-per-multiply-add budget of the paper's actor does not price.
    if host.contains("fleet16 episode") {
        let (macs16, worst16) = fleet16_inference(&firmware);
        assert!(macs16 > 0 && worst16 > 0);
    }
    println!(
        "{what} weights: {:.2} instructions per multiply-add (worst of 1000 random observations)",
        worst as f64 / macs as f64
    );
    (macs, worst)
}
