//! Evaluation never hides a failed inference: a UAV whose actor gives no
//! finite action flies the documented fallback, every such step is counted in
//! the report and the JSON, and `glide eval` fails unless told to report it.

#[path = "../../learn/tests/common/mod.rs"]
mod common;

use glide_kernel::spec::Value;
use glide_learn::scenario::ScenarioConfig;
use std::process::Command;

use glide_learn::config::{Architecture, TrainConfig};
use glide_learn::control::PolicyController;
use glide_learn::eval::{Report, evaluate};
use glide_learn::export::policy_bytes;
use glide_policy_runtime::Policy;

const GLIDE: &str = env!("CARGO_BIN_EXE_glide");

fn small() -> TrainConfig {
    let mut c = TrainConfig {
        architecture: Architecture::PerUav,
        ..TrainConfig::default()
    };
    c.scenario.set("uavs", Value::Int(2)).unwrap();
    c.scenario.set("mines", Value::Int(2)).unwrap();
    c.scenario.set("targets", Value::Int(2)).unwrap();
    c.ppo.hidden = vec![16, 16];
    c
}

/// The paper mission's rules on `small`'s 2 UAVs, 2 mines and 2 targets.
fn mission_2_2_2() -> ScenarioConfig {
    let mut s = ScenarioConfig::preset("paper-mission").unwrap();
    for field in ["uavs", "mines", "targets"] {
        s.set(field, Value::Int(2)).unwrap();
    }
    s
}

/// A valid policy file whose weights and biases (all 1e30, finite) overflow
/// every forward pass to infinity: the last hidden layer is at least its
/// bias, 1e30, so each output is at least 16 x 1e30 x 1e30.
fn overflowing_policy(cfg: &TrainConfig) -> Vec<u8> {
    let l = cfg.net_layout();
    let mut params = l.init(1, 0.0);
    // Every actor weight and bias: the stacks' blocks lie end to end.
    for d in &l.actor {
        let end = d.bias + l.stacks * d.d_out;
        for w in &mut params[d.weight..end] {
            *w = 1e30;
        }
    }
    policy_bytes(
        &l,
        &params,
        50.0,
        None,
        glide_policy_runtime::Precision::F32,
    )
    .unwrap()
}

#[test]
fn actions_that_are_not_finite_are_counted_never_hidden() {
    let cfg = small();
    let bytes = overflowing_policy(&cfg);
    let policy = Policy::parse(&bytes).expect("finite weights parse");
    let episodes = evaluate(
        cfg.scenario.scenario(),
        cfg.scenario.links(),
        2,
        1_000_000,
        &mut PolicyController::new(policy),
    )
    .unwrap();
    let report = Report::of(&episodes);
    let steps: u64 = episodes.iter().map(|e| e.steps as u64).sum();
    // Every UAV fails at every step while it lives.
    assert!(report.fallback_uav_steps >= steps, "{report:?}");
    assert!(glide_learn::eval::table(&[("p", &report)]).contains("fallback"));
}

#[test]
fn glide_eval_fails_on_fallbacks_unless_allowed_and_reports_them() {
    let dir = std::env::temp_dir().join(format!("glide-eval-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let policy = dir.join("overflow.glpf");
    std::fs::write(&policy, overflowing_policy(&small())).unwrap();
    let json = dir.join("eval.json");
    let eval = |extra: &[&str]| {
        let mut args = vec![
            "eval",
            "--policy",
            policy.to_str().unwrap(),
            "--episodes",
            "2",
            "--uavs",
            "2",
            "--mines",
            "2",
            "--targets",
            "2",
            "--json",
            json.to_str().unwrap(),
        ];
        args.extend_from_slice(extra);
        Command::new(GLIDE).args(&args).output().unwrap()
    };
    let out = eval(&[]);
    assert_eq!(out.status.code(), Some(1), "an error exit, not a panic");
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("fallback"), "{stderr}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert!(report["fallback_uav_steps"].as_u64().unwrap() > 0);
    let out = eval(&["--allow-fallbacks"]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // A sound policy reports 0.
    let out = Command::new(GLIDE)
        .args(["eval", "--policy", "scripted", "--episodes", "1", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success());
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(report["fallback_uav_steps"].as_u64(), Some(0));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn layout_seeds_that_would_overflow_are_refused() {
    let out = Command::new(GLIDE)
        .args(["eval", "--policy", "scripted", "--episodes", "2"])
        .args(["--seed", &u64::MAX.to_string()])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("--seed"));
    // One episode on the last seed flies only that layout: accepted, as
    // `glide render` accepts that seed.
    let out = Command::new(GLIDE)
        .args(["eval", "--policy", "scripted", "--episodes", "1"])
        .args(["--seed", &u64::MAX.to_string()])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// A policy reads the observation it was trained on: one without the mission
/// block is refused on a mission scenario, and the other way round, by the
/// evaluation and by a UAV on board.
/// UAV 0 of `world`'s mission starting on board with the policy file `bytes`.
fn onboard_start(bytes: &[u8], world: &glide_kernel::World) -> Result<(), glide_pilot::StartError> {
    let targets: Vec<[f32; 2]> = world
        .targets()
        .iter()
        .map(|t| [t.centre.x, t.centre.y])
        .collect();
    let policy = Policy::parse(bytes).unwrap();
    <glide_pilot::OnboardUav>::new(&policy, world.scenario(), &targets, 0).map(|_| ())
}

#[test]
fn policies_with_and_without_the_mission_block_are_refused_on_the_other() {
    let plain = small();
    let mut mission = small();
    mission.scenario = mission_2_2_2();
    let bytes = |cfg: &TrainConfig| {
        let l = cfg.net_layout();
        policy_bytes(
            &l,
            &l.init(1, 0.0),
            50.0,
            None,
            glide_policy_runtime::Precision::F32,
        )
        .unwrap()
    };
    for (trained, flown) in [(&plain, &mission), (&mission, &plain)] {
        let b = bytes(trained);
        let policy = Policy::parse(&b).unwrap();
        let s = flown.scenario.scenario();
        let world = glide_kernel::World::seeded(s, 1).unwrap();
        let err = PolicyController::new(policy).check(&world).unwrap_err();
        assert!(err.to_string().contains("mission block"), "{err}");
        assert!(matches!(
            onboard_start(&b, &world),
            Err(glide_pilot::StartError::Policy(
                glide_policy_runtime::InferenceError::WrongObsLayout { .. }
            ))
        ));
        // On its own scenario it flies.
        let own = <glide_kernel::World>::seeded(trained.scenario.scenario(), 1).unwrap();
        PolicyController::new(Policy::parse(&b).unwrap())
            .check(&own)
            .unwrap();
    }
}

/// Endless or oversized inputs are refused after a bounded read: a policy
/// file past the largest valid one (`MAX_FILE_LEN`), a configuration or a
/// sweep file past `MAX_CONFIG_LEN`. `/dev/zero` never ends: before the
/// bound, `glide eval --policy /dev/zero` grew until it was killed.
#[test]
fn endless_inputs_are_refused_after_a_bounded_read() {
    let limit = std::time::Duration::from_secs(120);
    let cases: [(&[&str], &str); 3] = [
        (
            &["eval", "--policy", "/dev/zero", "--episodes", "1"],
            "longer than the largest valid policy file",
        ),
        (
            &["train", "--config", "/dev/zero", "--quiet"],
            "not a configuration file",
        ),
        (&["sweep", "list", "/dev/zero"], "not a configuration file"),
    ];
    for (args, says) in cases {
        let out = common::output_within(Command::new(GLIDE).args(args), limit, "glide");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

/// No episodes have no metrics: `--episodes 0` is refused, not reported as
/// means of -0 and a success rate of 0 in [0, 1].
#[test]
fn zero_episodes_are_refused() {
    let dir = std::env::temp_dir().join(format!("glide-eval0-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("e.json");
    let out = Command::new(GLIDE)
        .args(["eval", "--policy", "scripted", "--episodes", "0", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--episodes"));
    assert!(!json.exists(), "a report of no episodes was written");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A `--json` that is not a regular file is written through, never replaced
/// by a rename: a symlink stays a link (its target gets the report), and a
/// device that refuses the bytes (`/dev/full`) is an error, not "wrote".
#[cfg(unix)]
#[test]
fn outputs_that_are_not_regular_files_are_written_through() {
    let dir = std::env::temp_dir().join(format!("glide-eval-out-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let (link, target) = (dir.join("link.json"), dir.join("target.json"));
    std::os::unix::fs::symlink(&target, &link).unwrap();
    let eval = |json: &std::path::Path| {
        Command::new(GLIDE)
            .args(["eval", "--policy", "scripted", "--episodes", "1", "--json"])
            .arg(json)
            .output()
            .unwrap()
    };
    let out = eval(&link);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("written through"));
    assert!(
        std::fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&target).unwrap()).unwrap();
    assert_eq!(report["episodes"], 1);
    if std::path::Path::new("/dev/full").exists() {
        let out = eval(std::path::Path::new("/dev/full"));
        assert_eq!(out.status.code(), Some(1));
        assert!(!String::from_utf8_lossy(&out.stdout).contains("wrote"));
        use std::os::unix::fs::FileTypeExt;
        let kind = std::fs::symlink_metadata("/dev/full").unwrap().file_type();
        assert!(kind.is_char_device(), "/dev/full is no longer a device");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// `bytes` (a format version 2 file) as version 1 wrote it: without the T and
/// M bytes after the actor indices, padded again, its CRC recomputed.
fn as_version_1(bytes: &[u8]) -> Vec<u8> {
    let h = glide_policy_runtime::format::parse_header(bytes).unwrap();
    let end = h.counts_offset();
    let mut v = bytes[..end].to_vec();
    v[4..6].copy_from_slice(&1u16.to_le_bytes());
    v.resize(end.next_multiple_of(4), 0);
    v.extend_from_slice(&bytes[h.body_offset..bytes.len() - 4]);
    let crc = crc::Crc::<u32>::new(&crc::CRC_32_ISO_HDLC).checksum(&v);
    v.extend_from_slice(&crc.to_le_bytes());
    v
}

/// A 2/2/2 policy on a scenario of 2 UAVs, 3 mines and 1 target (the same
/// `3T + 3M`, so the same observation length): refused by the evaluation
/// controller, the on-board UAV and `glide eval`, naming the targets. A
/// version 1 file cannot tell and is flown; `glide export --upgrade` records
/// the run's counts, after which it is refused too and flies its own scenario
/// as before, bit for bit.
#[test]
fn a_policy_is_refused_on_other_counts_of_the_same_length() {
    let cfg = small();
    let l = cfg.net_layout();
    let v2 = policy_bytes(
        &l,
        &l.init(3, 0.0),
        50.0,
        None,
        glide_policy_runtime::Precision::F32,
    )
    .unwrap();
    let mut other = cfg.clone();
    other.scenario.set("mines", Value::Int(3)).unwrap();
    other.scenario.set("targets", Value::Int(1)).unwrap();
    let s = other.scenario.scenario();
    assert_eq!(s.local_obs_dim(), cfg.scenario.scenario().local_obs_dim());
    let world = glide_kernel::World::seeded(s, 1).unwrap();
    let err = PolicyController::new(Policy::parse(&v2).unwrap())
        .check(&world)
        .unwrap_err();
    assert!(
        err.to_string()
            .contains("made for 2 targets, the scenario has 1"),
        "{err}"
    );
    assert!(matches!(
        onboard_start(&v2, &world),
        Err(glide_pilot::StartError::Policy(
            glide_policy_runtime::InferenceError::ScenarioMismatch {
                what: "targets",
                ..
            }
        ))
    ));

    let run = std::env::temp_dir().join(format!("glide-eval-v1-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&run);
    std::fs::create_dir(&run).unwrap();
    std::fs::write(run.join("config.toml"), cfg.to_toml()).unwrap();
    let policy = run.join("policy.glpf");
    std::fs::write(&policy, as_version_1(&v2)).unwrap();
    let eval = |extra: &[&str]| {
        Command::new(GLIDE)
            .args([
                "eval",
                "--policy",
                policy.to_str().unwrap(),
                "--episodes",
                "3",
            ])
            .args(extra)
            .output()
            .unwrap()
    };
    let other_counts = ["--uavs", "2", "--mines", "3", "--targets", "1"];
    let own = ["--run", run.to_str().unwrap()];
    assert!(
        eval(&other_counts).status.success(),
        "version 1 records only T + M"
    );
    let before = eval(&own);
    assert!(before.status.success());
    let up = Command::new(GLIDE)
        .args(["export", run.to_str().unwrap(), "--upgrade"])
        .output()
        .unwrap();
    assert!(
        up.status.success(),
        "{}",
        String::from_utf8_lossy(&up.stderr)
    );
    assert!(String::from_utf8_lossy(&up.stdout).contains("upgraded"));
    assert_eq!(
        std::fs::read(&policy).unwrap(),
        v2,
        "the encoder's version 2 bytes"
    );
    let refused = eval(&other_counts);
    assert!(!refused.status.success());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(
        stderr.contains("made for 2 targets, the scenario has 1"),
        "{stderr}"
    );
    assert_eq!(
        eval(&own).stdout,
        before.stdout,
        "the same evaluation after the upgrade"
    );
    let again = Command::new(GLIDE)
        .args(["export", run.to_str().unwrap(), "--upgrade"])
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&again.stdout).contains("already format version 2"));
    std::fs::remove_dir_all(&run).unwrap();
}
