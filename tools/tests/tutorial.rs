//! docs/tutorial.md cannot go stale: every command of its `console` blocks
//! runs, in the order written, in a scratch directory (the repository's
//! `configs/` linked in), and must print lines of the shapes the page shows.
//!
//! Small budgets: the training runs 2 updates instead of 1M steps and the
//! evaluation 5 episodes instead of 100. The steps after the training then
//! fly the policy the same configuration published after its 3M steps
//! (`docs/results/paper-teacher/dglide-scripted-teacher-floor-3m-s1`), put
//! in the run's place, so that their outcomes are the page's. A shape: the
//! line's words in order, where every word holding a digit may be any word
//! (counts, rates, times, hashes); `...` skips any lines.
//!
//! The flight on the Cortex-M4F needs `arm-none-eabi-gcc` and
//! `qemu-system-arm`, which the test command installs.

use std::path::{Path, PathBuf};
use std::process::Command;

const GLIDE: &str = env!("CARGO_BIN_EXE_glide");

/// One command of the page and the lines it shows after it.
struct Step {
    command: String,
    expected: Vec<String>,
}

fn steps(page: &str) -> Vec<Step> {
    let mut steps: Vec<Step> = Vec::new();
    let mut in_console = false;
    for line in page.lines() {
        if line.starts_with("```") {
            in_console = line == "```console";
            continue;
        }
        if !in_console {
            continue;
        }
        if let Some(command) = line.strip_prefix("$ ") {
            steps.push(Step {
                command: command.to_string(),
                expected: Vec::new(),
            });
        } else if let Some(step) = steps.last_mut() {
            step.expected.push(line.trim_end().to_string());
        }
    }
    steps
}

/// Whether `actual` has the shape of `expected` (module docs).
fn same_shape(expected: &str, actual: &str) -> bool {
    let (e, a): (Vec<&str>, Vec<&str>) = (
        expected.split_whitespace().collect(),
        actual.split_whitespace().collect(),
    );
    e.len() == a.len()
        && e.iter().zip(&a).all(|(e, a)| {
            e == a || e.chars().any(|c| c.is_ascii_digit()) && a.chars().any(|c| c.is_ascii_digit())
        })
}

/// Each expected line, in order, among the printed ones (`...` skipping
/// any; otherwise the next printed line must be it).
fn check(step: &Step, printed: &str) {
    let lines: Vec<&str> = printed.lines().collect();
    let mut at = 0;
    let mut skipping = false;
    for want in &step.expected {
        if want == "..." {
            skipping = true;
            continue;
        }
        let found = if skipping {
            (at..lines.len()).find(|&k| same_shape(want, lines[k]))
        } else {
            (at < lines.len() && same_shape(want, lines[at])).then_some(at)
        };
        let Some(k) = found else {
            panic!(
                "`{}` printed no line of the shape\n  {want}\n{}\nit printed:\n{printed}",
                step.command,
                if skipping {
                    "(after skipping)"
                } else {
                    "where expected"
                }
            );
        };
        at = k + 1;
        skipping = false;
    }
}

fn run(dir: &Path, program: &Path, args: &[String]) -> String {
    let out = Command::new(program)
        .args(args)
        .current_dir(dir)
        .output()
        .unwrap_or_else(|e| panic!("{}: {e}", program.display()));
    let stdout = String::from_utf8_lossy(&out.stdout).into_owned();
    assert!(
        out.status.success(),
        "{} {args:?} failed:\n{stdout}\n{}",
        program.display(),
        String::from_utf8_lossy(&out.stderr)
    );
    stdout
}

#[test]
fn the_tutorials_commands_print_what_it_shows() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let page = std::fs::read_to_string(root.join("docs/tutorial.md")).unwrap();
    let steps = steps(&page);
    assert_eq!(
        steps.len(),
        4,
        "the page's commands changed: update this test"
    );
    let dir = std::env::temp_dir().join(format!("glide-tutorial-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::os::unix::fs::symlink(
        root.join("configs").canonicalize().unwrap(),
        dir.join("configs"),
    )
    .unwrap();
    // The example the firmware step runs, built beside the tests' binaries.
    let glide = PathBuf::from(GLIDE);
    let fly = glide.parent().unwrap().join("examples/fly_firmware");
    for step in &steps {
        let words: Vec<String> = step.command.split_whitespace().map(String::from).collect();
        let (program, mut args) = if let Some(rest) = step
            .command
            .strip_prefix("cargo run --release -p glide-ffi --example fly_firmware -- ")
        {
            assert!(
                fly.exists(),
                "{} is not built (cargo test builds the examples)",
                fly.display()
            );
            (
                fly.clone(),
                rest.split_whitespace()
                    .map(String::from)
                    .collect::<Vec<_>>(),
            )
        } else if step.command.starts_with("cargo run --release -- ") {
            (glide.clone(), words[4..].to_vec())
        } else {
            panic!(
                "`{}`: a command this test does not know how to run",
                step.command
            );
        };
        for k in 0..args.len() {
            match (args[k].as_str(), args.get(k + 1).map(String::as_str)) {
                ("--total-steps", Some(_)) => args[k + 1] = "6144".into(),
                ("--episodes", Some(_)) => args[k + 1] = "5".into(),
                _ => {}
            }
        }
        let printed = run(&dir, &program, &args);
        check(step, &printed);
        if args.first().map(String::as_str) == Some("train") {
            // The published policy of this configuration takes the run's place.
            let published = root
                .join("docs/results/paper-teacher/dglide-scripted-teacher-floor-3m-s1/policy.glpf");
            std::fs::copy(published, dir.join("runs/tutorial/policy.glpf")).unwrap();
        }
    }
    assert!(dir.join("runs/tutorial/replay.html").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn shapes_match_on_words_and_let_numbers_vary() {
    assert!(same_shape(
        "done: 326 updates in 168 s",
        "done: 2 updates in 1 s"
    ));
    assert!(!same_shape(
        "done: 326 updates in 168 s",
        "done: 2 steps in 1 s"
    ));
    assert!(!same_shape(
        "end Some(AllTargetsDestroyed): 4 of 4",
        "end Some(StepLimit): 1 of 4"
    ));
    assert!(!same_shape("a b", "a b c"));
    assert!(!same_shape("storage 3816 bytes", "storage none bytes"));
}
