//! A run directory: `config.toml` (the resolved configuration),
//! `metrics.csv` (one row per update) and its TensorBoard view
//! (`events.out.tfevents.*`, rewritten from it at each start), `checkpoint.bin`
//! (atomic), and the exported policy file(s). `resume` continues bit for bit from the last
//! checkpoint; rows written after it are dropped first.

use std::fs::{self, OpenOptions};
use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use glide_policy_runtime::{Architecture, Precision};
use indicatif::{ProgressBar, ProgressStyle};

use crate::checkpoint::{Checkpoint, remove_temporaries, write_atomic};
use crate::config::TrainConfig;
use crate::error::{Result, TrainError};
use crate::metrics;
use crate::pause::{self, Point};
use crate::tensorboard::EventWriter;
use crate::train::{Trainer, UpdateRow};

/// Files of a run.
pub struct RunDir {
    /// The directory.
    pub dir: PathBuf,
}

impl RunDir {
    /// `runs_dir/name`.
    pub fn new(runs_dir: &Path, name: &str) -> Self {
        Self {
            dir: runs_dir.join(name),
        }
    }

    /// The run in directory `dir`.
    pub fn at(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }

    /// The configuration the run trains, from its `config.toml`.
    pub fn load_config(&self) -> Result<TrainConfig> {
        crate::config::load_saved(&self.config())
    }
    /// `config.toml`.
    pub fn config(&self) -> PathBuf {
        self.dir.join("config.toml")
    }
    /// `metrics.csv`.
    pub fn metrics(&self) -> PathBuf {
        self.dir.join("metrics.csv")
    }
    /// `checkpoint.bin`.
    pub fn checkpoint(&self) -> PathBuf {
        self.dir.join("checkpoint.bin")
    }
    /// `policy.glpf`, all actors.
    pub fn policy(&self) -> PathBuf {
        self.dir.join("policy.glpf")
    }
    /// `policy-uav<i>.glpf`, UAV i's actor alone (D-GLIDE, separate actors).
    pub(crate) fn uav_policy(&self, i: usize) -> PathBuf {
        self.dir.join(format!("policy-uav{i}.glpf"))
    }
    /// `policy.int8.glpf`: the policy with int8 weights (`glide export --precision int8`).
    pub fn int8_policy(&self) -> PathBuf {
        self.quantized_policy(Precision::Int8, None)
    }
    /// `policy-uav<i>.int8.glpf`: UAV i's actor alone, int8 weights.
    pub fn int8_uav_policy(&self, i: usize) -> PathBuf {
        self.quantized_policy(Precision::Int8, Some(i))
    }
    /// The int8 file at `precision` (`policy.int8.glpf`, or
    /// `policy.int8-act16.glpf` with int16 activations), or UAV `uav`'s alone
    /// (`policy-uav<i>.int8.glpf`, `policy-uav<i>.int8-act16.glpf`).
    pub(crate) fn quantized_policy(&self, precision: Precision, uav: Option<usize>) -> PathBuf {
        let kind = if precision == Precision::Int8Act16 {
            "int8-act16"
        } else {
            "int8"
        };
        match uav {
            None => self.dir.join(format!("policy.{kind}.glpf")),
            Some(i) => self.dir.join(format!("policy-uav{i}.{kind}.glpf")),
        }
    }
}

/// Writes the policy file(s) of the trainer's current weights.
pub fn export(trainer: &Trainer, run: &RunDir) -> Result<Vec<PathBuf>> {
    let mut written = vec![run.policy()];
    write_atomic(&run.policy(), &trainer.policy_bytes(None))
        .map_err(|e| TrainError::io(run.policy(), e))?;
    pause::reached(Point::Export);
    let l = trainer.layout();
    if l.architecture == Architecture::PerUav {
        for i in 0..l.num_uavs {
            let p = run.uav_policy(i);
            write_atomic(&p, &trainer.policy_bytes(Some(i))).map_err(|e| TrainError::io(&p, e))?;
            written.push(p);
        }
    }
    Ok(written)
}

/// Writes the run's policy file(s) again from its checkpoint (`glide export`);
/// at int8, beside the f32 ones under their own names (`policy.int8.glpf`,
/// `policy-uav<i>.int8.glpf`, or `.int8-act16.glpf` with int16 activations),
/// which training never touches.
pub fn export_from_checkpoint(run: &RunDir, precision: Precision) -> Result<Vec<PathBuf>> {
    let ckpt = Checkpoint::load(&run.checkpoint())?;
    let cfg = TrainConfig::from_saved_toml(&ckpt.config_toml).map_err(|problem| {
        TrainError::Checkpoint {
            path: Some(run.checkpoint()),
            problem: format!("its configuration does not parse: {problem}"),
        }
    })?;
    let trainer = Trainer::resume(cfg, ckpt)?;
    match precision {
        Precision::F32 => export(&trainer, run),
        Precision::Int8 | Precision::Int8Act16 => export_int8(&trainer, run, precision),
    }
}

/// What `glide export --upgrade` did to one policy file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Upgrade {
    /// Rewritten from format version 1 as version 2.
    Rewritten(PathBuf),
    /// Already version 2: left as it is.
    Current(PathBuf),
}

/// Rewrites every format version 1 policy file of the run (`*.glpf` in its
/// directory) as version 2, recording the targets and mines of the run's
/// `config.toml` scenario; the layers are copied unchanged (`glide export
/// --upgrade`). Each file is written atomically; a file that is not a valid
/// policy, or whose observations do not fit the run's scenario, stops it
/// with an error naming the file.
pub fn upgrade_policies(run: &RunDir) -> Result<Vec<Upgrade>> {
    let s = crate::config::load_saved(&run.config())?
        .scenario
        .scenario();
    let mut files: Vec<PathBuf> = fs::read_dir(&run.dir)
        .map_err(|e| TrainError::io(&run.dir, e))?
        .map(|e| e.map(|e| e.path()))
        .collect::<std::io::Result<_>>()
        .map_err(|e| TrainError::io(&run.dir, e))?;
    files.retain(|p| p.extension().is_some_and(|x| x == "glpf") && p.is_file());
    files.sort();
    if files.is_empty() {
        return Err(TrainError::Run {
            dir: run.dir.clone(),
            problem: "holds no policy file (*.glpf) to upgrade".into(),
        });
    }
    let mut done = Vec::new();
    for path in files {
        let bytes = glide_eval::read_policy_file(&path).map_err(|e| TrainError::io(&path, e))?;
        let bad = |problem: String| TrainError::Run {
            dir: run.dir.clone(),
            problem: format!("{}: {problem}", path.display()),
        };
        let version = glide_policy_runtime::Policy::parse(&bytes)
            .map_err(|e| bad(e.to_string()))?
            .header()
            .version;
        if version != 1 {
            done.push(Upgrade::Current(path));
            continue;
        }
        let mut out = vec![0u8; bytes.len() + 4];
        let n =
            glide_policy_runtime::format::upgrade_v1(&bytes, s.num_targets, s.num_mines, &mut out)
                .map_err(|e| {
                    bad(format!(
                        "does not fit the run's scenario ({} targets, {} mines): {e}",
                        s.num_targets, s.num_mines
                    ))
                })?;
        write_atomic(&path, &out[..n]).map_err(|e| TrainError::io(&path, e))?;
        done.push(Upgrade::Rewritten(path));
    }
    Ok(done)
}

fn export_int8(trainer: &Trainer, run: &RunDir, precision: Precision) -> Result<Vec<PathBuf>> {
    let l = trainer.layout();
    if l.set.is_some() {
        return Err(TrainError::Run {
            dir: run.dir.clone(),
            problem: format!(
                "its set body is stored in f32 only (docs/policy-format.md), not as {precision:?}: \
                 export it without --precision"
            ),
        });
    }
    let mut files = vec![(run.quantized_policy(precision, None), None)];
    if l.architecture == Architecture::PerUav {
        files.extend((0..l.num_uavs).map(|i| (run.quantized_policy(precision, Some(i)), Some(i))));
    }
    for (path, only) in &files {
        let bytes = trainer
            .policy_bytes_as(*only, precision)
            .map_err(|e| TrainError::Run {
                dir: run.dir.clone(),
                problem: format!("its weights do not encode as int8: {e}"),
            })?;
        write_atomic(path, &bytes).map_err(|e| TrainError::io(path, e))?;
    }
    Ok(files.into_iter().map(|(p, _)| p).collect())
}

/// Makes the rows so far durable, then the checkpoint, then the policy files.
/// A crash at any point leaves a checkpoint that the rows reach, and policy
/// files that the next save (on resume, at the latest at the end) rewrites.
fn save(trainer: &Trainer, run: &RunDir, metrics: &fs::File) -> Result<()> {
    metrics
        .sync_all()
        .map_err(|e| TrainError::io(run.metrics(), e))?;
    trainer
        .checkpoint()
        .save(&run.checkpoint())
        .map_err(|e| TrainError::io(run.checkpoint(), e))?;
    export(trainer, run)?;
    Ok(())
}

/// Options of [`train`].
#[derive(Clone, Copy, Debug)]
pub struct TrainOptions {
    /// Continue from the run's checkpoint.
    pub resume: bool,
    /// Start over in a directory that holds a run's work but no checkpoint
    /// (a policy, metrics rows, an evaluation): those files are removed
    /// first. Without it such a directory is refused, never overwritten.
    pub overwrite: bool,
    /// Show progress: a bar where standard output is a terminal, else (a
    /// log file, a pipe) a line on standard output every
    /// [`PROGRESS_LINE_EVERY`] and at the end.
    pub progress: bool,
    /// Stop after this many updates in this call (tests); None: until `total_steps`.
    pub max_updates: Option<u64>,
}

/// Trains (or resumes) the run `cfg.name` under `runs_dir`; returns the rows of this call.
pub fn train(cfg: TrainConfig, runs_dir: &Path, opts: TrainOptions) -> Result<Vec<UpdateRow>> {
    cfg.validate()?;
    let run = RunDir::new(runs_dir, &cfg.name);
    fs::create_dir_all(&run.dir).map_err(|e| TrainError::io(&run.dir, e))?;
    // Held until training returns: one process per run directory.
    let _lock = lock(&run)?;
    // A run exists once its checkpoint does: a fresh start writes the initial
    // one before the first update, so a directory without it but with only
    // a configuration and a metrics header is a start interrupted in its
    // first moments, and starts over. Anything more is someone's work.
    let has_checkpoint = run.checkpoint().exists();
    if has_checkpoint && !opts.resume {
        return Err(TrainError::Run {
            dir: run.dir.clone(),
            problem: "already holds a run: continue it with --resume, or choose another --name"
                .into(),
        });
    }
    if !has_checkpoint {
        let work = work_without_checkpoint(&run)?;
        if !work.is_empty() && !opts.overwrite {
            return Err(TrainError::Run {
                dir: run.dir.clone(),
                problem: format!(
                    "holds {} but no checkpoint.bin to continue from; it is not overwritten: \
                     start over with --overwrite (which removes them), or choose another --name",
                    work.join(", ")
                ),
            });
        }
        for name in &work {
            let path = run.dir.join(name);
            fs::remove_file(&path).map_err(|e| TrainError::io(&path, e))?;
        }
        if !work.is_empty() {
            eprintln!(
                "{}: removed {} (--overwrite)",
                run.dir.display(),
                work.join(", ")
            );
        }
    }
    remove_temporaries(&run.dir).map_err(|e| TrainError::io(&run.dir, e))?;
    let (mut trainer, mut metrics) = if has_checkpoint {
        resume_run(cfg, &run)?
    } else {
        start_run(cfg, &run)?
    };
    let mut events = open_events(&run)?;
    let cfg = trainer.config().clone();
    let total = cfg.num_updates() * cfg.ppo.batch_size() as u64;
    let bar = if opts.progress {
        let b = ProgressBar::new(total);
        b.set_style(
            ProgressStyle::with_template(
                "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} steps  {per_sec}  ETA {eta}  {msg}",
            )
            .expect("valid template"),
        );
        b.set_position(trainer.updates() * cfg.ppo.batch_size() as u64);
        b
    } else {
        ProgressBar::hidden()
    };
    // Redirected (`glide train > log`), the bar would draw on the terminal
    // (stderr) and leave the log silent until the end: lines instead.
    let mut lines = (opts.progress && !std::io::stdout().is_terminal()).then(|| ProgressLines {
        start: Instant::now(),
        last: Instant::now(),
        first_update: trainer.updates(),
    });
    let mut rows = Vec::new();
    let mut last_return = None;
    while !trainer.finished() && opts.max_updates.is_none_or(|m| (rows.len() as u64) < m) {
        let row = trainer.update()?;
        let line = row.csv();
        writeln!(metrics, "{line}").map_err(|e| TrainError::io(run.metrics(), e))?;
        events
            .csv_row(&metrics::CSV_COLUMNS, &line)
            .map_err(|e| TrainError::io(events.path(), e))?;
        if row.episodes.episodes > 0 {
            last_return = Some(row.episodes.episode_return);
        }
        bar.set_position(row.update * cfg.ppo.batch_size() as u64);
        if let Some(r) = last_return {
            bar.set_message(format!("mean return {r:.1}"));
        }
        if let Some(l) = &mut lines {
            l.after(&row, &cfg, last_return, trainer.finished());
        }
        if row.update.is_multiple_of(cfg.checkpoint_every) && !trainer.finished() {
            save(&trainer, &run, &metrics)?;
        }
        rows.push(row);
    }
    // At the end, at a `max_updates` stop, and on resuming a finished run
    // (whose last export may have been interrupted): the same state again.
    save(&trainer, &run, &metrics)?;
    bar.finish_and_clear();
    Ok(rows)
}

/// How often a redirected run prints its progress line.
pub(crate) const PROGRESS_LINE_EVERY: Duration = Duration::from_secs(30);

/// Progress as lines, for a run whose output is not a terminal.
struct ProgressLines {
    start: Instant,
    last: Instant,
    /// The update the run started (or resumed) at.
    first_update: u64,
}

impl ProgressLines {
    /// Prints the line after `row` when [`PROGRESS_LINE_EVERY`] has passed
    /// since the last one, and at the end.
    fn after(&mut self, row: &UpdateRow, cfg: &TrainConfig, mean_return: Option<f64>, done: bool) {
        if !done && self.last.elapsed() < PROGRESS_LINE_EVERY {
            return;
        }
        self.last = Instant::now();
        let (updates, batch) = (cfg.num_updates(), cfg.ppo.batch_size() as f64);
        let elapsed = self.start.elapsed().as_secs_f64();
        let rate = (row.update - self.first_update) as f64 * batch / elapsed.max(1e-9);
        let left = (updates - row.update) as f64 * batch / rate.max(1e-9);
        let ret = mean_return.map_or(String::new(), |r| format!(", mean return {r:.1}"));
        println!(
            "update {}/{updates}: {} of {} steps ({:.0}%), {rate:.0} steps/s, {} left{ret}",
            row.update,
            row.env_steps,
            updates * cfg.ppo.batch_size() as u64,
            100.0 * row.update as f64 / updates as f64,
            format_duration(left)
        );
    }
}

/// `seconds` as `1h02m`, `3m05s` or `42s`.
fn format_duration(seconds: f64) -> String {
    let s = seconds.round() as u64;
    match (s / 3600, s % 3600 / 60, s % 60) {
        (0, 0, sec) => format!("{sec}s"),
        (0, m, sec) => format!("{m}m{sec:02}s"),
        (h, m, _) => format!("{h}h{m:02}m"),
    }
}

/// The lock file of a run directory, beside its files.
const LOCK_FILE: &str = ".lock";

/// Takes the run directory's lock (released when the returned file closes,
/// also when the process dies), or says which process holds it.
fn lock(run: &RunDir) -> Result<fs::File> {
    let path = run.dir.join(LOCK_FILE);
    let mut file = OpenOptions::new()
        .read(true)
        .write(true)
        .create(true)
        .truncate(false)
        .open(&path)
        .map_err(|e| TrainError::io(&path, e))?;
    if file.try_lock().is_err() {
        let holder = fs::read_to_string(&path).unwrap_or_default();
        let holder = holder.trim();
        return Err(TrainError::Run {
            dir: run.dir.clone(),
            problem: if holder.is_empty() {
                "is being trained by another process; wait for it to finish".into()
            } else {
                format!("is being trained by another process (pid {holder}); wait for it to finish")
            },
        });
    }
    // Who holds it, for the message above (best effort: the lock is what counts).
    let _ = file.set_len(0);
    let _ = write!(file, "{}", std::process::id());
    let _ = file.sync_all();
    Ok(file)
}

/// How TensorBoard's event files begin.
const EVENTS_PREFIX: &str = "events.out.tfevents.";

/// The run's TensorBoard events, rewritten from `metrics.csv` (the record:
/// after a resume it holds the rows up to the checkpoint, and so do the
/// events): earlier event files are removed, a new one holds every row.
/// They are a view, never work that would stop a fresh start.
fn open_events(run: &RunDir) -> Result<EventWriter> {
    let entries = fs::read_dir(&run.dir).map_err(|e| TrainError::io(&run.dir, e))?;
    for entry in entries {
        let entry = entry.map_err(|e| TrainError::io(&run.dir, e))?;
        if entry
            .file_name()
            .to_string_lossy()
            .starts_with(EVENTS_PREFIX)
        {
            fs::remove_file(entry.path()).map_err(|e| TrainError::io(entry.path(), e))?;
        }
    }
    let mut events = EventWriter::create(&run.dir).map_err(|e| TrainError::io(&run.dir, e))?;
    let text = fs::read_to_string(run.metrics()).map_err(|e| TrainError::io(run.metrics(), e))?;
    let mut lines = text.lines().filter(|l| !l.trim().is_empty());
    let header: Vec<&str> = lines.next().map_or(Vec::new(), |h| h.split(',').collect());
    for line in lines {
        events
            .csv_row(&header, line)
            .map_err(|e| TrainError::io(events.path(), e))?;
    }
    Ok(events)
}

/// The files of `run`'s directory that hold work a fresh start would
/// overwrite or leave stale beside a new policy: policy files
/// (`policy*.glpf`), evaluations (`eval*.json`) and a metrics file with rows.
/// A configuration and a metrics header alone are what an interrupted start
/// leaves; files of other names training never writes, and leaves alone.
fn work_without_checkpoint(run: &RunDir) -> Result<Vec<String>> {
    let entries = fs::read_dir(&run.dir).map_err(|e| TrainError::io(&run.dir, e))?;
    let mut work = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| TrainError::io(&run.dir, e))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let path = entry.path();
        let work_file = if name == "metrics.csv" {
            let text = fs::read_to_string(&path).map_err(|e| TrainError::io(&path, e))?;
            text.lines().filter(|l| !l.trim().is_empty()).count() > 1
        } else {
            (name.starts_with("policy") && name.ends_with(".glpf"))
                || (name.starts_with("eval") && name.ends_with(".json"))
        };
        if work_file {
            work.push(name);
        }
    }
    work.sort();
    Ok(work)
}

/// A fresh run: configuration, metrics header, then the initial checkpoint
/// (the mark that the run exists) and policy.
fn start_run(cfg: TrainConfig, run: &RunDir) -> Result<(Trainer, fs::File)> {
    let trainer = Trainer::new(cfg)?;
    write_atomic(&run.config(), trainer.config().to_toml().as_bytes())
        .map_err(|e| TrainError::io(run.config(), e))?;
    write_atomic(
        &run.metrics(),
        format!("{}\n", metrics::csv_header()).as_bytes(),
    )
    .map_err(|e| TrainError::io(run.metrics(), e))?;
    let metrics = open_metrics(run)?;
    save(&trainer, run, &metrics)?;
    Ok((trainer, metrics))
}

/// A run from its checkpoint; the metrics rows written after it are dropped.
fn resume_run(cfg: TrainConfig, run: &RunDir) -> Result<(Trainer, fs::File)> {
    let ckpt = Checkpoint::load(&run.checkpoint())?;
    let updates = ckpt.updates as usize;
    let trainer = Trainer::resume(cfg, ckpt)?;
    let text = fs::read_to_string(run.metrics()).map_err(|e| TrainError::io(run.metrics(), e))?;
    let lines: Vec<&str> = text.lines().take(1 + updates).collect();
    // An earlier version's columns: renamed, the new ones empty, in place.
    let Some(columns_at) = lines.first().and_then(|h| metrics::csv_columns_of(h)) else {
        return Err(TrainError::Run {
            dir: run.dir.clone(),
            problem: "metrics.csv is not a metrics file of this version or an earlier one".into(),
        });
    };
    if lines.len() < 1 + updates {
        return Err(TrainError::Run {
            dir: run.dir.clone(),
            problem: format!(
                "metrics.csv has {} rows, but the checkpoint is at update {updates}",
                lines.len() - 1
            ),
        });
    }
    // The rows kept must be updates 1..=updates, whole: a blank or foreign
    // line would otherwise be kept in place of a real row.
    let had = lines[0].split(',').count();
    let mut kept = vec![metrics::csv_header()];
    for (i, row) in lines.iter().enumerate().skip(1) {
        let fields: Vec<&str> = row.split(',').collect();
        if fields.len() != had || fields[0] != i.to_string() {
            return Err(TrainError::Run {
                dir: run.dir.clone(),
                problem: format!(
                    "metrics.csv line {} is not update {i}'s row ({} fields, the header has {had}): {:?}",
                    i + 1,
                    fields.len(),
                    row.chars().take(80).collect::<String>()
                ),
            });
        }
        let cells: Vec<&str> = columns_at
            .iter()
            .map(|at| at.map_or("", |k| fields[k]))
            .collect();
        kept.push(cells.join(","));
    }
    kept.push(String::new());
    write_atomic(&run.metrics(), kept.join("\n").as_bytes())
        .map_err(|e| TrainError::io(run.metrics(), e))?;
    // The configuration file says what the run trains (threads may differ).
    write_atomic(&run.config(), trainer.config().to_toml().as_bytes())
        .map_err(|e| TrainError::io(run.config(), e))?;
    Ok((trainer, open_metrics(run)?))
}

fn open_metrics(run: &RunDir) -> Result<fs::File> {
    OpenOptions::new()
        .append(true)
        .open(run.metrics())
        .map_err(|e| TrainError::io(run.metrics(), e))
}
