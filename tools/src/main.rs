//! `glide`: the GLIDE command line. This file parses the arguments and
//! dispatches; every command's work is in the library (`job`, `run`, `eval`,
//! `bench`, `plot`, `simulate`).

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand};
use glide_learn::config::{self, Architecture, TrainConfig, parse_architecture};
use glide_learn::error::TrainError;
use glide_learn::eval::{evaluate_named, table};
use glide_learn::run::{self, RunDir, TrainOptions};
use glide_policy_runtime::Precision;
use glide_tools::flags::ScenarioFlags;
use glide_tools::simulate;

#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// GLIDE: multi-agent reinforcement learning for UAV fleets that destroy
/// ground targets while discovering and avoiding hidden mines.
#[derive(Parser)]
#[command(name = "glide", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

#[derive(Subcommand)]
enum Command {
    /// The main job (the default command): train D-GLIDE on the paper's
    /// scenario, taught by the scripted pilot and then past it (or continue the
    /// run), then evaluate it against the scripted pilot, the planner and random
    /// play.
    Run(RunArgs),
    /// Simulate one episode and print what happened.
    Simulate(simulate::Args),
    /// Train C-GLIDE or D-GLIDE with PPO.
    Train(TrainArgs),
    /// Write a run's policy file(s) from its checkpoint.
    Export(ExportArgs),
    /// Turn an MLP actor trained elsewhere (ONNX: Gemm or MatMul + Add, Relu
    /// or Tanh, an optional normalization) into a policy file for a scenario
    /// (docs/onnx.md, "ONNX in").
    Import(ImportArgs),
    /// Evaluate a policy file, random play or the scripted baseline.
    Eval(EvalArgs),
    /// Measure training throughput (rollout and update) without writing a run.
    BenchTrain(BenchArgs),
    /// Draw learning curves of runs to a PNG.
    Plot(PlotArgs),
    /// Sweeps: many runs from one sweep file, on this machine, a Ray cluster
    /// or a Slurm cluster (docs/experiments.md).
    Sweep(glide_tools::sweep::cli::SweepArgs),
    /// The paper's figures (Figs 5-9) from a sweep's evaluated runs, as PNG.
    Figures(FiguresArgs),
    /// Issue 27's figures: each metric against the fleet, set policies beside per-size MLPs and the baselines.
    SwarmFigure(SwarmFigureArgs),
    /// One episode as a PNG: the arena from above (targets, mines, the base,
    /// each UAV's path coloured by time) and the altitudes.
    Render(WatchArgs),
    /// One episode as a self-contained HTML page that plays it (play/pause,
    /// a time slider, each step's reward terms).
    Replay(WatchArgs),
}

#[derive(Args)]
struct WatchArgs {
    /// A policy file, `scripted`, `planner` or `random`.
    #[arg(long)]
    policy: String,
    /// Layout seed (default: the first evaluation layout, disjoint from training's).
    #[arg(long, default_value_t = 1_000_000)]
    seed: u64,
    /// Output file (PNG for render, HTML for replay).
    #[arg(long)]
    out: PathBuf,
    /// Take the scenario from this run's config.toml (default: the flags below).
    #[arg(long)]
    run: Option<PathBuf>,
    #[command(flatten)]
    scenario: ScenarioFlags,
}

fn record(a: &WatchArgs) -> Result<glide_tools::watch::Recording, TrainError> {
    let (scenario, links) =
        evaluation_scenario(a.run.as_deref(), &a.scenario, a.seed, 1, DEFAULT_CAPACITY)?;
    glide_tools::watch::record(&a.policy, scenario, links, a.seed)
}

/// The scenario and links to evaluate on: a run's configuration (`run`; its
/// training layouts checked disjoint from the `episodes` layouts from `seed`)
/// or the defaults, with the command line's overrides; validated.
/// The capacities the replay, render and import commands fly (the default
/// missions': 32 of each).
const DEFAULT_CAPACITY: glide_kernel::Counts = glide_kernel::Counts {
    uavs: glide_kernel::MAX_UAVS,
    mines: glide_kernel::MAX_MINES,
    targets: glide_kernel::MAX_TARGETS,
};

fn evaluation_scenario(
    run: Option<&std::path::Path>,
    overrides: &ScenarioFlags,
    seed: u64,
    episodes: u32,
    capacity: glide_kernel::Counts,
) -> Result<(glide_kernel::Scenario, glide_kernel::comm::Links), TrainError> {
    let mut cfg = match run {
        Some(dir) => {
            let cfg = RunDir::at(dir).load_config()?;
            glide_learn::rollout::check_evaluation_layouts(&cfg, seed, episodes)?;
            cfg
        }
        None => TrainConfig::default(),
    };
    overrides.apply(&mut cfg.scenario)?;
    cfg.scenario.validate_for(capacity)?;
    Ok((cfg.scenario.scenario(), cfg.scenario.links()))
}

fn cmd_render(a: WatchArgs) -> Result<(), TrainError> {
    let rec = record(&a)?;
    glide_tools::watch::render::render_png(&rec, &a.out)?;
    println!(
        "wrote {} ({} steps: {})",
        a.out.display(),
        rec.len(),
        rec.end
    );
    Ok(())
}

fn cmd_replay(a: WatchArgs) -> Result<(), TrainError> {
    let rec = record(&a)?;
    let html = glide_tools::watch::html::replay_html(&rec);
    let how = glide_tools::output::write_output(&a.out, html.as_bytes())
        .map_err(|e| TrainError::io(&a.out, e))?;
    println!(
        "wrote {}{} ({} steps: {}); open it in a browser",
        a.out.display(),
        how.note(),
        rec.len(),
        rec.end
    );
    Ok(())
}

#[derive(Args)]
struct FiguresArgs {
    /// The sweep directory (sweeps/<name>).
    sweep: PathBuf,
    /// Where the PNGs and summary.md go (default: <sweep>/figures).
    #[arg(long)]
    out: Option<PathBuf>,
}

#[derive(Args)]
struct SwarmFigureArgs {
    /// Set-policy runs with their evaluations (`scripts/swarm_eval.sh`).
    #[arg(long = "set", required = true)]
    set_runs: Vec<PathBuf>,
    /// A sweep of per-size MLPs (its manifest.tsv and runs/<name>/eval.json).
    #[arg(long)]
    sweep: Option<PathBuf>,
    /// C-GLIDE runs trained on mixed fleets of 1 to N of each, each flown on
    /// its N (`<run>/eval-u<N>m<N>t<N>.json`): one line through their points.
    #[arg(long = "mixed")]
    mixed_runs: Vec<PathBuf>,
    /// The baselines' evaluations (`baseline-<p>-u<U>m<M>t<T>.json`).
    #[arg(long, default_value = "docs/results/swarm")]
    baselines: PathBuf,
    /// Where the PNGs go.
    #[arg(long, default_value = "docs/results/swarm/figures")]
    out: PathBuf,
}

fn cmd_swarm_figure(a: SwarmFigureArgs) -> Result<(), TrainError> {
    let inputs = glide_tools::swarm::SwarmInputs {
        set_runs: a.set_runs,
        sweep: a.sweep,
        mixed_runs: a.mixed_runs,
        baselines: a.baselines,
    };
    for p in glide_tools::swarm::swarm_figures(&inputs, &a.out)? {
        println!("wrote {}", p.display());
    }
    Ok(())
}

fn cmd_figures(a: FiguresArgs) -> Result<(), TrainError> {
    let out = a.out.unwrap_or_else(|| a.sweep.join("figures"));
    let dir = glide_tools::sweep::SweepDir::at(&a.sweep);
    for p in glide_tools::figures::figures(&dir, &out)? {
        println!("wrote {}", p.display());
    }
    Ok(())
}

#[derive(Args)]
struct PlotArgs {
    /// Run directories (runs/<name>), drawn together.
    #[arg(required = true)]
    runs: Vec<PathBuf>,
    /// Output PNG.
    #[arg(long, default_value = "learning.png")]
    out: PathBuf,
    /// Draw runs named `<name>-s<seed>` as one mean curve per name, in a
    /// band from the lowest to the highest seed.
    #[arg(long)]
    by_seed: bool,
}

fn cmd_plot(a: PlotArgs) -> Result<(), TrainError> {
    glide_tools::plot::plot_runs(&a.runs, &a.out, a.by_seed)?;
    println!("wrote {}", a.out.display());
    Ok(())
}

/// Overrides of the configuration file.
#[derive(Args, Clone, Debug, Default)]
struct Overrides {
    /// Architecture: cglide, dglide (an actor per UAV) or dglide-shared
    /// (one actor every UAV runs, with its UAV id).
    #[arg(long, value_parser = parse_architecture)]
    architecture: Option<Architecture>,
    /// Total environment steps.
    #[arg(long)]
    total_steps: Option<u64>,
    /// Seed of weights, layouts, noise and minibatches.
    #[arg(long)]
    seed: Option<u64>,
    /// Rollout threads (0: one per core).
    #[arg(long)]
    threads: Option<usize>,
    #[command(flatten)]
    scenario: ScenarioFlags,
}

impl Overrides {
    fn apply(&self, c: &mut TrainConfig) -> Result<(), TrainError> {
        if let Some(a) = self.architecture {
            c.architecture = a;
        }
        if let Some(v) = self.total_steps {
            c.total_steps = v;
        }
        if let Some(v) = self.seed {
            c.seed = v;
        }
        if let Some(v) = self.threads {
            c.threads = v;
        }
        self.scenario.apply(&mut c.scenario)?;
        Ok(())
    }
}

#[derive(Args)]
struct TrainArgs {
    /// A TOML configuration (see docs/training.md); flags override it.
    #[arg(long)]
    config: Option<PathBuf>,
    /// Run name (default: the configuration's).
    #[arg(long)]
    name: Option<String>,
    /// Directory that holds the runs.
    #[arg(long, default_value = "runs")]
    runs_dir: PathBuf,
    /// Continue the run from its last checkpoint.
    #[arg(long)]
    resume: bool,
    /// Start over in a run directory that holds a policy, metrics rows or an
    /// evaluation but no checkpoint to continue from (removes those files);
    /// without it such a directory is refused.
    #[arg(long, conflicts_with = "resume")]
    overwrite: bool,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
    /// Print the resolved configuration as TOML (every field) and exit.
    #[arg(long)]
    print_config: bool,
    /// Stop after this many updates (checkpointed; `--resume` continues).
    #[arg(long)]
    max_updates: Option<u64>,
    #[command(flatten)]
    overrides: Overrides,
}

#[derive(Args)]
struct RunArgs {
    /// Directory that holds the runs.
    #[arg(long, default_value = "runs")]
    runs_dir: PathBuf,
    /// Environment steps of training (default: the main job's configuration's,
    /// 3M).
    #[arg(long)]
    total_steps: Option<u64>,
    /// Evaluation episodes per policy (at least 1).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..))]
    episodes: u32,
}

/// What `glide export` writes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
enum ExportFormat {
    /// glide's policy files.
    Glpf,
    /// ONNX models of the actors.
    Onnx,
}

#[derive(Args)]
struct ExportArgs {
    /// The run directory (runs/<name>); with `--format onnx` also a policy file.
    run: PathBuf,
    /// `glpf`: policy files from the run's checkpoint; `onnx`: each actor of
    /// the run's f32 `policy.glpf` (or of the policy file given) as an ONNX
    /// model beside it (`policy.onnx` for C-GLIDE, `policy-uav<i>.onnx` for
    /// D-GLIDE), docs/onnx.md.
    #[arg(long, value_enum, default_value_t = ExportFormat::Glpf)]
    format: ExportFormat,
    /// Weight precision. `int8` writes `policy.int8.glpf` (and, for separate
    /// D-GLIDE actors, `policy-uav<i>.int8.glpf`) beside the f32 files: a
    /// quarter of the weight bytes, one scale per output column. `int8-act16`
    /// writes `policy.int8-act16.glpf` (and `policy-uav<i>.int8-act16.glpf`):
    /// the same weights, each layer's input quantized to int16, integer sums
    /// (two multiply-adds per instruction on a Cortex-M4).
    #[arg(long, value_enum, default_value_t = PrecisionChoice::F32)]
    precision: PrecisionChoice,
    /// Instead of exporting: rewrite the run's policy files of format version 1
    /// (written by glide before the format recorded the targets and mines) as
    /// version 2, with the counts of the run's config.toml; needs no checkpoint.
    #[arg(long, conflicts_with = "precision")]
    upgrade: bool,
}

#[derive(Args)]
struct ImportArgs {
    /// ONNX models: one (C-GLIDE, the shared actor, or an actor that every UAV
    /// flies), or for `dglide` one per UAV in UAV order.
    #[arg(required = true)]
    models: Vec<PathBuf>,
    /// How the network flies the fleet: `cglide` (the global state in, 3N
    /// accelerations out), `dglide` (a UAV's local view in, its 3 out) or
    /// `dglide-shared` (the local view and the N-value one-hot UAV id in).
    #[arg(long, value_parser = parse_architecture)]
    architecture: Architecture,
    /// The policy file to write.
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    scenario: ScenarioFlags,
}

/// The largest ONNX model `glide import` reads: four times the largest
/// policy file (a model's weights as raw float32s, with room for its graph).
const MAX_ONNX_LEN: usize = 4 * glide_policy_runtime::MAX_FILE_LEN;

fn cmd_import(a: ImportArgs) -> Result<(), TrainError> {
    use glide_learn::onnx::import;
    let (scenario, _) = evaluation_scenario(None, &a.scenario, 0, 1, DEFAULT_CAPACITY)?;
    let mut mlps = Vec::new();
    for path in &a.models {
        let bytes = glide_learn::eval::read_bounded(path, MAX_ONNX_LEN, "ONNX model")
            .map_err(|e| TrainError::io(path, e))?;
        let mlp = import::read_mlp(&bytes)
            .map_err(|e| TrainError::Other(format!("{}: {e}", path.display())))?;
        mlps.push(mlp);
    }
    let file = import::policy_file(&mlps, &scenario, a.architecture)
        .map_err(|e| TrainError::Other(e.to_string()))?;
    glide_learn::checkpoint::write_atomic(&a.out, &file).map_err(|e| TrainError::io(&a.out, e))?;
    let m = &mlps[0];
    println!(
        "wrote {} ({} bytes): {} on {}/{}/{} (UAVs/mines/targets){}, {} -> {:?} {:?} -> {}{}",
        a.out.display(),
        file.len(),
        a.architecture,
        scenario.num_uavs,
        scenario.num_mines,
        scenario.num_targets,
        if scenario.rules.extends_observation() {
            " with the mission block"
        } else {
            ""
        },
        m.input_dim,
        m.hidden,
        m.activation,
        m.output_dim,
        if m.normalization.is_some() {
            ", normalized input"
        } else {
            ""
        }
    );
    Ok(())
}

/// Weight precision of an exported policy file.
#[derive(Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
enum PrecisionChoice {
    /// 32-bit floats: what training runs.
    F32,
    /// 8-bit integers, a scale per output column.
    Int8,
    /// 8-bit weights as `int8`, with 16-bit integer activations.
    #[value(name = "int8-act16")]
    Int8Act16,
}

#[derive(Args)]
struct EvalArgs {
    /// A policy file, `random`, `scripted` or `planner`.
    #[arg(long)]
    policy: String,
    /// Take the scenario from this run's config.toml (default: the flags below).
    #[arg(long)]
    run: Option<PathBuf>,
    /// Episodes (at least 1: no episodes have no metrics).
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u32).range(1..))]
    episodes: u32,
    /// Layout seed of the first episode (then +1 each).
    #[arg(long, default_value_t = 1_000_000)]
    seed: u64,
    /// Write the metrics here as JSON.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Report the metrics even where a UAV had no finite action and flew the
    /// fallback (zero acceleration); without it, that is an error.
    #[arg(long)]
    allow_fallbacks: bool,
    #[command(flatten)]
    scenario: ScenarioFlags,
}

#[derive(Args)]
struct BenchArgs {
    /// Updates to time (after one warm-up update).
    #[arg(long, default_value_t = 3)]
    updates: u64,
    /// Also time the fused engine's matrix-product regions: where an update's time goes
    #[arg(long)]
    profile: bool,
    #[command(flatten)]
    overrides: Overrides,
}

fn load_config(path: Option<&PathBuf>) -> Result<TrainConfig, TrainError> {
    path.map_or_else(|| Ok(TrainConfig::default()), |p| config::load(p))
}

fn cmd_train(a: TrainArgs) -> Result<(), TrainError> {
    let mut cfg = if a.resume && a.config.is_none() {
        let name = a
            .name
            .clone()
            .unwrap_or_else(|| TrainConfig::default().name);
        // Saved by glide, perhaps an older one: read as it trained.
        config::load_saved(&RunDir::new(&a.runs_dir, &name).config())?
    } else {
        load_config(a.config.as_ref())?
    };
    if let Some(n) = a.name {
        cfg.name = n;
    }
    a.overrides.apply(&mut cfg)?;
    cfg.validate()?;
    if a.print_config {
        print!("{}", cfg.to_toml());
        return Ok(());
    }
    let run = RunDir::new(&a.runs_dir, &cfg.name);
    let fleet = glide_learn::rollout::EnvSpec::of(&cfg).fleet;
    let range = |lo: usize, hi: usize| {
        if lo == hi {
            hi.to_string()
        } else {
            format!("{lo}-{hi}")
        }
    };
    println!(
        "glide train: {} on {} {}/{}/{} (UAVs/mines/targets{}), {} steps -> {}",
        cfg.architecture,
        cfg.scenario.preset_name(),
        range(fleet.min.uavs, fleet.max.uavs),
        range(fleet.min.mines, fleet.max.mines),
        range(fleet.min.targets, fleet.max.targets),
        if fleet.is_mixed() {
            ", each episode's drawn"
        } else {
            ""
        },
        cfg.total_steps,
        run.dir.display()
    );
    let start = Instant::now();
    let rows = run::train(
        cfg,
        &a.runs_dir,
        TrainOptions {
            resume: a.resume,
            overwrite: a.overwrite,
            progress: !a.quiet,
            max_updates: a.max_updates,
        },
    )?;
    if let Some(last) = rows.last() {
        println!(
            "done: {} updates, {} env steps in {:.0} s; metrics in {}",
            last.update,
            last.env_steps,
            start.elapsed().as_secs_f64(),
            run.metrics().display()
        );
    }
    println!("policy: {}", run.policy().display());
    Ok(())
}

fn cmd_run(a: RunArgs) -> Result<(), TrainError> {
    glide_tools::job::main_job(&a.runs_dir, a.total_steps, a.episodes)
}

fn cmd_export(a: ExportArgs) -> Result<(), TrainError> {
    if a.format == ExportFormat::Onnx {
        if a.precision != PrecisionChoice::F32 || a.upgrade {
            return Err(TrainError::Other(
                "--format onnx writes the f32 policy's actors: leave out --precision and --upgrade"
                    .into(),
            ));
        }
        let file = if a.run.is_dir() {
            RunDir::at(&a.run).policy()
        } else {
            a.run.clone()
        };
        for p in glide_learn::onnx::export_policy_file(&file)? {
            println!("wrote {}", p.display());
        }
        return Ok(());
    }
    if a.upgrade {
        for u in run::upgrade_policies(&RunDir::at(&a.run))? {
            match u {
                run::Upgrade::Rewritten(p) => {
                    println!("upgraded {} to format version 2", p.display())
                }
                run::Upgrade::Current(p) => println!("{}: already format version 2", p.display()),
            }
        }
        return Ok(());
    }
    let precision = match a.precision {
        PrecisionChoice::F32 => Precision::F32,
        PrecisionChoice::Int8 => Precision::Int8,
        PrecisionChoice::Int8Act16 => Precision::Int8Act16,
    };
    for p in run::export_from_checkpoint(&RunDir::at(&a.run), precision)? {
        println!("wrote {}", p.display());
    }
    Ok(())
}

fn cmd_eval(a: EvalArgs) -> Result<(), TrainError> {
    // Evaluation flies fleets of up to 64 of each (glide_eval::episodes_named).
    let most = glide_kernel::MAX_ENTITIES;
    let capacity = glide_kernel::Counts {
        uavs: most,
        mines: most,
        targets: most,
    };
    let (scenario, links) =
        evaluation_scenario(a.run.as_deref(), &a.scenario, a.seed, a.episodes, capacity)?;
    // The last layout flown is seed + episodes - 1 (episodes >= 1, checked by clap).
    let last_seed = a
        .seed
        .checked_add(u64::from(a.episodes) - 1)
        .ok_or_else(|| {
            TrainError::Other(
                "--seed: the layout seeds seed..=seed+episodes-1 overflow a u64".into(),
            )
        })?;
    let report = evaluate_named(&a.policy, scenario, links, a.episodes, a.seed)?;
    println!(
        "{} episodes, layouts seeded {}..={last_seed}; each metric: mean ±half-width of its 95% confidence interval (the larger side of the success rate's Wilson interval)",
        a.episodes, a.seed,
    );
    print!("{}", table(&[(a.policy.as_str(), &report)]));
    if let Some(path) = a.json {
        let json = report.to_json(&a.policy, a.seed);
        let how = glide_tools::output::write_output(&path, json.as_bytes())
            .map_err(|e| TrainError::io(&path, e))?;
        println!("wrote {}{}", path.display(), how.note());
    }
    if report.fallback_uav_steps > 0 && !a.allow_fallbacks {
        return Err(TrainError::Control(format!(
            "{} UAV-steps had no finite action and flew the fallback: these are not the policy's metrics (--allow-fallbacks reports them anyway)",
            report.fallback_uav_steps
        )));
    }
    Ok(())
}

fn cmd_bench(a: BenchArgs) -> Result<(), TrainError> {
    let mut cfg = TrainConfig::default();
    a.overrides.apply(&mut cfg)?;
    let s = cfg.scenario.scenario();
    println!(
        "{} on {}/{}/{}, instruction set {} (update), {} (rollout actors); GLIDE_ISA chooses another",
        cfg.architecture,
        s.num_uavs,
        s.num_mines,
        s.num_targets,
        glide_learn::engine::gemm::Isa::detect().name(),
        glide_policy_runtime::Isa::detect().name()
    );
    print!(
        "{}",
        glide_tools::bench::bench_train(cfg, a.updates, a.profile)?
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    // GLIDE_ISA picks a narrower instruction set (to measure it); a name the
    // kernels do not know, or one this CPU lacks, is refused, not ignored.
    if let Err(e) = glide_learn::engine::gemm::Isa::from_env() {
        eprintln!("glide: error: {e}");
        return ExitCode::FAILURE;
    }
    let result = match cli.command {
        Some(Command::Run(args)) => cmd_run(args),
        Some(Command::Simulate(args)) => simulate::run(&args),
        Some(Command::Train(args)) => cmd_train(args),
        Some(Command::Export(args)) => cmd_export(args),
        Some(Command::Import(args)) => cmd_import(args),
        Some(Command::Eval(args)) => cmd_eval(args),
        Some(Command::BenchTrain(args)) => cmd_bench(args),
        Some(Command::Plot(args)) => cmd_plot(args),
        Some(Command::Sweep(args)) => glide_tools::sweep::cli::run(args),
        Some(Command::Figures(args)) => cmd_figures(args),
        Some(Command::SwarmFigure(args)) => cmd_swarm_figure(args),
        Some(Command::Render(args)) => cmd_render(args),
        Some(Command::Replay(args)) => cmd_replay(args),
        None => cmd_run(RunArgs {
            runs_dir: "runs".into(),
            total_steps: None,
            episodes: 100,
        }),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("glide: error: {e}");
            ExitCode::FAILURE
        }
    }
}
