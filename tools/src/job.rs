//! The main job, `glide` without arguments: train D-GLIDE on the paper's
//! scenario, taught by the scripted pilot and then past it
//! ([`MAIN_JOB_CONFIG`]; or continue the run), evaluate it against the
//! scripted pilot, the planner and random play, and say where the published
//! policies are.

use std::path::{Path, PathBuf};

use glide_policy_runtime::Policy;

use glide_learn::checkpoint::Checkpoint;
use glide_learn::config::TrainConfig;
use glide_learn::control::{
    Controller, PlannerController, PolicyController, RandomController, ScriptedController,
};
use glide_learn::engine::gemm::Isa;
use glide_learn::error::{Result, TrainError};
use glide_learn::eval::{Report, evaluate, table};
use glide_learn::run::{self, RunDir, TrainOptions};

/// D-GLIDE training throughput of the main job's configuration on the
/// 2-core development machine (AMD EPYC with AVX-512, two threads), steps/s,
/// for the time estimate, per instruction set of the update's kernels,
/// each over a whole run (2026-12-25, rollout and update): AVX-512 9,056
/// (331 s, 5m33s with its evaluation), AVX2 (`GLIDE_ISA=avx2` on the same
/// CPU) 4,061 (739 s, 12m22s). None where it was not measured.
fn steps_per_s(isa: Isa) -> Option<u64> {
    match isa {
        Isa::Avx512 => Some(9_056),
        Isa::Avx2 => Some(4_061),
        Isa::Portable | Isa::Neon => None,
    }
}

/// The main job's configuration: `configs/dglide-scripted-teacher-floor-3m.toml`,
/// the seed 1 of whose published runs (`docs/results/paper-teacher/`) the
/// main job trains: D-GLIDE (shared actor) on the paper's 4/4/4 scenario,
/// taught by the scripted pilot with a weight falling from 10 to 1 over 2M
/// of its 3M steps (before 2026-12-25, `dglide-scripted-teacher-floor-6m.toml`:
/// the same recipe over 6M steps, which took 28 minutes on AVX2).
pub const MAIN_JOB_CONFIG: &str =
    include_str!("../../configs/dglide-scripted-teacher-floor-3m.toml");

/// [`MAIN_JOB_CONFIG`], for `total_steps` if given.
pub fn main_job_config(total_steps: Option<u64>) -> Result<TrainConfig> {
    let mut cfg =
        TrainConfig::from_toml(MAIN_JOB_CONFIG).map_err(|message| TrainError::ConfigFile {
            path: None,
            message,
        })?;
    if let Some(steps) = total_steps {
        cfg.total_steps = steps;
    }
    Ok(cfg)
}

/// The evaluation layouts' first seed (training draws its layouts from
/// hashed keys, so these are disjoint from them).
const EVAL_SEED: u64 = 1_000_000;

/// Trains `total_steps` in `runs_dir`, then evaluates over `episodes` episodes.
pub fn main_job(runs_dir: &Path, total_steps: Option<u64>, episodes: u32) -> Result<()> {
    let cfg = main_job_config(total_steps)?;
    let run = RunDir::new(runs_dir, &cfg.name);
    let resume = run.checkpoint().exists();
    let saved = if resume {
        Some(Checkpoint::load(&run.checkpoint())?)
    } else {
        None
    };
    if let Some(ckpt) = &saved {
        refuse_other_settings(&cfg, &run, ckpt)?;
    }
    let done = saved.is_some_and(|c| c.updates >= cfg.num_updates());
    if done {
        println!("{} is already trained; evaluating it", run.dir.display());
    } else {
        let isa = Isa::detect();
        let estimate = match steps_per_s(isa) {
            Some(rate) => match (cfg.total_steps + rate * 30) / (rate * 60) {
                0 => format!("under a minute on a 2-core machine with {}", isa.name()),
                min => format!("about {min} min on a 2-core machine with {}", isa.name()),
            },
            None => format!(
                "its time on the {} kernels is not measured; the progress line shows the rate",
                isa.name()
            ),
        };
        println!(
            "glide: training D-GLIDE on the paper's 4/4/4 scenario for {} steps, taught by the scripted pilot{} ({estimate}; Ctrl-C is safe: run `glide` again to continue)",
            cfg.total_steps,
            if resume {
                ", continuing the existing run"
            } else {
                ""
            },
        );
    }
    // Also for a finished run: its last export may have been interrupted,
    // and a finished run's `train` only writes its files again.
    let opts = TrainOptions {
        resume,
        overwrite: false,
        progress: !done,
        max_updates: None,
    };
    run::train(cfg.clone(), runs_dir, opts)?;
    glide_learn::rollout::check_evaluation_layouts(&cfg, EVAL_SEED, episodes)?;
    evaluate_against_baselines(&cfg, &run, episodes)?;
    println!(
        "\npolicy files: {}; learning curves: glide plot {}",
        run.dir.display(),
        run.dir.display()
    );
    print_published();
    Ok(())
}

/// A run of the main job that an earlier glide trained with other defaults
/// cannot be continued with these: say so, by field, and what to do.
fn refuse_other_settings(cfg: &TrainConfig, run: &RunDir, ckpt: &Checkpoint) -> Result<()> {
    let Ok(saved) = TrainConfig::from_saved_toml(&ckpt.config_toml) else {
        return Ok(()); // resuming reports the unreadable configuration
    };
    let fields: Vec<String> = saved
        .resume_differences(cfg)
        .into_iter()
        .map(|d| d.field)
        .collect();
    if fields.is_empty() {
        return Ok(());
    }
    Err(TrainError::Run {
        dir: run.dir.clone(),
        problem: format!(
            "holds a run trained with other settings than this glide's main job ({}), \
             perhaps by an earlier glide; move it away or pass --runs-dir to train afresh",
            fields.join(", ")
        ),
    })
}

/// The trained policy, the scripted pilot, the planner and random play on the same layouts.
fn evaluate_against_baselines(cfg: &TrainConfig, run: &RunDir, episodes: u32) -> Result<()> {
    let bytes =
        glide_eval::read_policy_file(&run.policy()).map_err(|e| TrainError::io(run.policy(), e))?;
    let policy = Policy::parse(&bytes)?;
    println!("\nevaluation over {episodes} episodes (layouts seeded from {EVAL_SEED}):");
    let mut trained = PolicyController::new(policy);
    let controllers: [(&str, &mut dyn Controller); 4] = [
        ("D-GLIDE", &mut trained),
        ("scripted", &mut ScriptedController::default()),
        ("planner", &mut PlannerController::default()),
        ("random", &mut RandomController::default()),
    ];
    let mut reports = Vec::new();
    for (name, c) in controllers {
        let metrics = evaluate(
            cfg.scenario.scenario(),
            cfg.scenario.links(),
            episodes,
            EVAL_SEED,
            c,
        )?;
        reports.push((name, Report::of(&metrics)));
    }
    let rows: Vec<(&str, &Report)> = reports.iter().map(|(n, r)| (*n, r)).collect();
    print!("{}", table(&rows));
    Ok(())
}

/// Where the published policies are (docs/results) and how to evaluate them.
fn print_published() {
    let results = PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/results"));
    let results = results.canonicalize().unwrap_or(results);
    print_runs_in(
        &results,
        |_| true,
        "published policies (docs/results, docs/training.md); evaluate one with",
        "",
    );
    // The paper mission is not learned in the main job's time (docs/mission.md):
    // where its published policies are, and how to fly them beside the planner.
    // The main runs only (dglide-teacher-*), not the 1M-step ablations (teacher-*).
    print_runs_in(
        &results.join("teacher"),
        |name| name.starts_with("dglide-teacher-"),
        "the paper mission's published policies (docs/results/teacher, docs/mission.md), \
         each beside the planner on the same layouts:",
        "\n  cargo run --release -- eval --policy planner --preset paper-mission --episodes 500",
    );
}

/// Lists the run directories in `dir` whose names `keep` and that hold a
/// policy and a configuration, under `title`, each with the command that
/// evaluates it; `then` follows.
fn print_runs_in(dir: &Path, keep: impl Fn(&str) -> bool, title: &str, then: &str) {
    let mut runs: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|d| d.filter_map(|e| e.ok().map(|e| e.path())).collect())
        .unwrap_or_default();
    runs.retain(|r| {
        let name = r.file_name().map(|n| n.to_string_lossy().into_owned());
        name.is_some_and(|n| keep(&n))
            && RunDir::at(r).policy().is_file()
            && RunDir::at(r).config().is_file()
    });
    runs.sort();
    if runs.is_empty() {
        return;
    }
    println!("\n{title}");
    for r in runs {
        let r = r
            .strip_prefix(std::env::current_dir().unwrap_or_default())
            .unwrap_or(&r)
            .display();
        println!("  cargo run --release -- eval --policy {r}/policy.glpf --run {r} --episodes 500");
    }
    if !then.is_empty() {
        println!("{then}");
    }
}
