//! `TrainConfig::update_memory_bytes` is an upper bound: one update of
//! `glide train` never holds more than the bound beyond what the same
//! binary holds on a tiny batch, measured as the child's peak resident set
//! (`wait4`'s `ru_maxrss`) on shapes where the bound is hundreds of
//! megabytes, so that it, not the process's fixed part, dominates.
//! The bound is what refuses a configuration over `MAX_UPDATE_BYTES`.

#![cfg(target_os = "linux")]
// `wait4` is the one way to read a child's peak resident set.
#![allow(unsafe_code)]

use std::process::{Command, Stdio};

use glide_learn::config::TrainConfig;

const GLIDE: &str = env!("CARGO_BIN_EXE_glide");

/// One training shape of the test.
struct Shape {
    architecture: &'static str,
    preset: &'static str,
    /// UAVs, mines and targets alike.
    counts: usize,
    envs: usize,
    steps: usize,
    minibatch: usize,
    hidden: &'static str,
    teacher: bool,
    /// The set body, its encoders this wide (0: the MLP).
    encoders: usize,
}

impl Shape {
    /// Its configuration file.
    fn config(&self) -> String {
        let teacher = if self.teacher {
            "[teacher]\npolicy = \"planner\"\ncoef = 1.0\n"
        } else {
            ""
        };
        let Shape {
            architecture: a,
            preset: p,
            counts: c,
            hidden: h,
            ..
        } = self;
        let (e, s, m) = (self.envs, self.steps, self.minibatch);
        let (input, width) = match self.encoders {
            0 => (String::new(), String::new()),
            w => (
                "actor_input = \"entities\"\n".to_string(),
                format!("encoder_width = {w}\n"),
            ),
        };
        format!(
            "name = \"mem\"\narchitecture = \"{a}\"\ntotal_steps = 1\nthreads = 1\n{input}\
             [scenario]\npreset = \"{p}\"\nuavs = {c}\nmines = {c}\ntargets = {c}\n\
             [ppo]\nnum_envs = {e}\nnum_steps = {s}\nminibatch_size = {m}\n\
             update_epochs = 1\nhidden = {h}\n{width}{teacher}"
        )
    }
}

/// The peak resident set of one update of `text`'s configuration, bytes.
fn peak_of(text: &str) -> u64 {
    let dir = std::env::temp_dir().join(format!("glide-mem-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("mem.toml");
    std::fs::write(&path, text).unwrap();
    // Waited for by wait4 below, which std's Child cannot do.
    #[allow(clippy::zombie_processes)]
    let child = Command::new(GLIDE)
        .args(["train", "--quiet", "--max-updates", "1", "--config"])
        .arg(&path)
        .arg("--runs-dir")
        .arg(dir.join("runs"))
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let mut status = 0;
    // SAFETY: an all-zero rusage is a valid value of a plain C struct.
    let mut usage: libc::rusage = unsafe { std::mem::zeroed() };
    // SAFETY: `child` is this process's unwaited child; both pointers are
    // to live locals.
    let pid = unsafe { libc::wait4(child.id() as libc::pid_t, &mut status, 0, &mut usage) };
    assert_eq!(pid, child.id() as libc::pid_t, "wait4 failed");
    assert!(
        libc::WIFEXITED(status) && libc::WEXITSTATUS(status) == 0,
        "glide train failed ({status}) on\n{text}"
    );
    let _ = std::fs::remove_dir_all(&dir);
    usage.ru_maxrss as u64 * 1024 // kilobytes on Linux
}

#[test]
fn an_update_holds_no_more_than_its_bound() {
    let shape = |architecture, preset, counts, (envs, steps, minibatch), hidden, teacher| Shape {
        architecture,
        preset,
        counts,
        envs,
        steps,
        minibatch,
        hidden,
        teacher,
        encoders: 0,
    };
    let tiny = shape("dglide-shared", "paper", 2, (2, 64, 32), "[16]", false).config();
    let fixed = peak_of(&tiny);
    let shapes = [
        // Many short rows: the per-sample terms.
        shape("dglide-shared", "paper", 2, (4096, 128, 256), "[16]", false),
        // Wide actors per UAV: the activations of the evaluation chunk.
        shape("dglide", "paper", 4, (64, 1024, 256), "[256, 256]", false),
        // One minibatch of the whole rollout: its activations and gradients.
        shape("cglide", "paper", 4, (32, 1024, 32768), "[256, 256]", false),
        // The mission's observation block and the teacher's actions.
        shape(
            "dglide-shared",
            "paper-mission",
            4,
            (32, 1024, 1024),
            "[64, 64]",
            true,
        ),
        // The set body: its encoders' codes dominate (17 slots of 128 per row).
        Shape {
            encoders: 128,
            ..shape(
                "dglide-shared",
                "paper-mission",
                6,
                (16, 256, 2048),
                "[64, 64]",
                false,
            )
        },
    ];
    for text in shapes.iter().map(Shape::config) {
        let cfg = TrainConfig::from_toml(&text).unwrap();
        cfg.validate().unwrap();
        let bound = cfg.update_memory_bytes();
        let peak = peak_of(&text);
        let mib = |b: u64| b as f64 / (1u64 << 20) as f64;
        println!(
            "{} {} samples: peak {:.0} MiB, fixed {:.0} MiB + bound {:.0} MiB",
            cfg.architecture.name(),
            cfg.ppo.batch_size(),
            mib(peak),
            mib(fixed),
            mib(bound)
        );
        assert!(
            bound > 2 * fixed,
            "a shape too small to test the bound:\n{text}"
        );
        assert!(
            peak <= fixed + bound,
            "peak {:.0} MiB over fixed {:.0} MiB + bound {:.0} MiB on\n{text}",
            mib(peak),
            mib(fixed),
            mib(bound)
        );
    }
}
