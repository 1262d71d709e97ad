//! Sweeps: a sweep file (TOML) expands to one ordinary training run per point
//! of its axes, architecture and seed, each trained and evaluated by one
//! `glide sweep task` (a process), whichever executor starts it: a process
//! pool here ([`local`]), a Slurm job array ([`slurm`]) or Ray tasks
//! ([`ray`]). A task skips a finished run and resumes an
//! interrupted one, so any executor may start a task again after a crash.
//!
//! A sweep directory holds `sweep.toml` (the sweep file, as given),
//! `base.toml` (its base configuration as resolved when the sweep began, so
//! that a later glide with other defaults continues the sweep as it began),
//! `manifest.tsv` (one line per run, its index first), `runs/<name>/` (each
//! an ordinary run directory, with `episodes.csv` and `eval.json` once
//! evaluated) and `logs/`.

pub mod cli;
pub mod local;
pub mod ray;
pub mod slurm;
pub mod task;

use std::fmt;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use glide_learn::checkpoint::write_atomic;
use glide_learn::config::{Architecture, TrainConfig, parse_architecture};
use glide_learn::error::{Result, TrainError};
use glide_learn::run::RunDir;

/// How the axes combine.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    /// The paper's: one axis at a time, the others at the base configuration's
    /// counts; a point shared by several axes (4/4/4) is run once.
    #[default]
    OneAtATime,
    /// Every combination of the axes' values.
    Grid,
}

/// The counts a sweep varies; an empty list leaves that count at the base's.
#[derive(Clone, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Axes {
    /// UAVs.
    pub uavs: Vec<usize>,
    /// Mines.
    pub mines: Vec<usize>,
    /// Targets.
    pub targets: Vec<usize>,
}

/// A sweep file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepSpec {
    /// The sweep's name: the prefix of every run's name.
    pub name: String,
    /// `cglide`, `dglide`, `dglide-shared`: each point is trained with each.
    pub architectures: Vec<String>,
    /// Seeds: each point and architecture is trained once per seed.
    pub seeds: Vec<u64>,
    /// Environment steps of each run (overrides the base's).
    pub total_steps: u64,
    /// How the axes combine (default `one-at-a-time`).
    #[serde(default)]
    pub mode: Mode,
    /// The counts to vary.
    #[serde(default)]
    pub vary: Axes,
    /// Evaluation episodes of each run, on layouts seeded from `eval_seed` on;
    /// the task refuses them if the run can train on one of them
    /// ([`glide_learn::rollout::check_evaluation_layouts`]).
    #[serde(default = "default_eval_episodes")]
    pub eval_episodes: u32,
    /// Layout seed of the first evaluation episode.
    #[serde(default = "default_eval_seed")]
    pub eval_seed: u64,
    /// Threads of each run (its results do not depend on it).
    #[serde(default = "default_threads")]
    pub threads_per_run: usize,
    /// Every other field of the runs: a `glide train` configuration (its
    /// defaults where absent); name, architecture, seed, total_steps, threads
    /// and the varied counts are set per run.
    #[serde(default)]
    pub base: TrainConfig,
}

fn default_eval_episodes() -> u32 {
    100
}
fn default_eval_seed() -> u64 {
    1_000_000
}
fn default_threads() -> usize {
    1
}

/// One run of a sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepRun {
    /// Its index in the sweep (the Slurm array index, the Ray task's).
    pub index: usize,
    /// Its configuration (its `name` is the run directory's).
    pub config: TrainConfig,
}

impl SweepRun {
    /// The run's name.
    pub fn name(&self) -> &str {
        &self.config.name
    }
}

/// What is wrong with a sweep file.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SweepError(pub String);

impl fmt::Display for SweepError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl SweepSpec {
    /// Parses a sweep file; unknown keys are errors.
    pub fn from_toml(text: &str) -> std::result::Result<Self, SweepError> {
        toml::from_str(text).map_err(|e| SweepError(e.to_string()))
    }

    /// The base configuration of a sweep file that glide saved in a sweep
    /// directory before `base.toml` existed, read as such a sweep trained
    /// ([`TrainConfig::from_saved_toml`]: unbounded log stds where the file
    /// leaves `max_log_std` out).
    pub fn saved_base(text: &str) -> std::result::Result<TrainConfig, SweepError> {
        let mut table: toml::Table = text
            .parse()
            .map_err(|e: toml::de::Error| SweepError(e.to_string()))?;
        let base = match table.remove("base") {
            Some(toml::Value::Table(base)) => base,
            _ => toml::Table::new(),
        };
        TrainConfig::from_saved_toml(&base.to_string())
            .map_err(|e| SweepError(format!("base: {e}")))
    }

    /// Reads and parses the sweep file `path`.
    pub fn load(path: &Path) -> Result<Self> {
        let text = glide_learn::config::read_config_text(path)?;
        Self::from_toml(&text).map_err(|e| TrainError::ConfigFile {
            path: Some(path.to_path_buf()),
            message: e.0,
        })
    }

    /// The sweep's runs, in a fixed order: architectures as listed, then
    /// points (axis by axis, values as listed), then seeds. Every run's
    /// configuration is validated; the error names the run and the field.
    pub fn runs(&self) -> std::result::Result<Vec<SweepRun>, SweepError> {
        let bad = |m: String| Err(SweepError(m));
        if self.name.is_empty()
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
        {
            return bad(format!(
                "name: `{}` must be non-empty letters, digits, - or _ (it names directories)",
                self.name
            ));
        }
        if self.architectures.is_empty() {
            return bad("architectures: name at least one".into());
        }
        if self.seeds.is_empty() {
            return bad("seeds: give at least one".into());
        }
        if self.eval_episodes == 0 {
            return bad("eval_episodes: must be at least 1".into());
        }
        let architectures = self
            .architectures
            .iter()
            .map(|a| parse_architecture(a).map_err(|e| SweepError(format!("architectures: {e}"))))
            .collect::<std::result::Result<Vec<_>, _>>()?;
        for (field, list) in [
            ("architectures", unique(&self.architectures)),
            ("seeds", unique(&self.seeds)),
            ("vary.uavs", unique(&self.vary.uavs)),
            ("vary.mines", unique(&self.vary.mines)),
            ("vary.targets", unique(&self.vary.targets)),
        ] {
            if !list {
                return bad(format!("{field}: a value is repeated"));
            }
        }
        let points = self.points();
        let mut runs = Vec::new();
        for &architecture in &architectures {
            for &(uavs, mines, targets) in &points {
                for &seed in &self.seeds {
                    let config = self
                        .config(architecture, uavs, mines, targets, seed)
                        .and_then(|c| c.validate().map(|()| c))
                        .map_err(|e| {
                            SweepError(format!("run u{uavs}m{mines}t{targets} s{seed}: {e}"))
                        })?;
                    runs.push(SweepRun {
                        index: runs.len(),
                        config,
                    });
                }
            }
        }
        Ok(runs)
    }

    /// The (uavs, mines, targets) of each point, deduplicated in order.
    fn points(&self) -> Vec<(usize, usize, usize)> {
        let s = self.base.scenario.scenario();
        let base = (s.num_uavs, s.num_mines, s.num_targets);
        let or = |v: &[usize], d: usize| if v.is_empty() { vec![d] } else { v.to_vec() };
        let mut points = Vec::new();
        match self.mode {
            Mode::Grid => {
                for &u in &or(&self.vary.uavs, base.0) {
                    for &m in &or(&self.vary.mines, base.1) {
                        for &t in &or(&self.vary.targets, base.2) {
                            points.push((u, m, t));
                        }
                    }
                }
            }
            Mode::OneAtATime => {
                points.extend(self.vary.uavs.iter().map(|&u| (u, base.1, base.2)));
                points.extend(self.vary.mines.iter().map(|&m| (base.0, m, base.2)));
                points.extend(self.vary.targets.iter().map(|&t| (base.0, base.1, t)));
                if points.is_empty() {
                    points.push(base);
                }
            }
        }
        let mut seen = Vec::new();
        points.retain(|p| {
            let new = !seen.contains(p);
            seen.push(*p);
            new
        });
        points
    }

    fn config(
        &self,
        architecture: Architecture,
        uavs: usize,
        mines: usize,
        targets: usize,
        seed: u64,
    ) -> std::result::Result<TrainConfig, glide_learn::config::ConfigError> {
        let mut c = self.base.clone();
        c.name = format!(
            "{}-{}-u{uavs}m{mines}t{targets}-s{seed}",
            self.name,
            architecture.name()
        );
        c.architecture = architecture;
        c.seed = seed;
        c.total_steps = self.total_steps;
        c.threads = self.threads_per_run;
        for (field, n) in [("uavs", uavs), ("mines", mines), ("targets", targets)] {
            let n = i64::try_from(n).map_err(|_| glide_learn::config::ConfigError {
                field: format!("vary.{field}"),
                problem: format!("{n} is too large"),
            })?;
            c.scenario.set(field, glide_kernel::spec::Value::Int(n))?;
        }
        Ok(c)
    }
}

fn unique<T: PartialEq>(v: &[T]) -> bool {
    v.iter().enumerate().all(|(i, x)| !v[..i].contains(x))
}

/// A sweep's directory.
#[derive(Clone, Debug)]
pub struct SweepDir {
    /// The directory.
    pub dir: PathBuf,
}

impl SweepDir {
    /// The sweep directory `dir`.
    pub fn at(dir: impl Into<PathBuf>) -> Self {
        Self { dir: dir.into() }
    }
    /// `sweep.toml`: the sweep file as given.
    pub fn spec_path(&self) -> PathBuf {
        self.dir.join("sweep.toml")
    }
    /// `base.toml`: the base configuration as resolved when the sweep began.
    pub fn base_path(&self) -> PathBuf {
        self.dir.join("base.toml")
    }
    /// `manifest.tsv`: index, name, architecture, uavs, mines, targets, seed.
    pub fn manifest(&self) -> PathBuf {
        self.dir.join("manifest.tsv")
    }
    /// `runs/`: the run directories.
    pub fn runs_dir(&self) -> PathBuf {
        self.dir.join("runs")
    }
    /// `logs/`: one log per run.
    pub fn logs_dir(&self) -> PathBuf {
        self.dir.join("logs")
    }
    /// The run directory of `run`.
    pub fn run(&self, run: &SweepRun) -> RunDir {
        RunDir::new(&self.runs_dir(), run.name())
    }
    /// `runs/<name>/eval.json`: the evaluation's metrics with their
    /// confidence intervals, written last.
    pub fn eval_json(&self, run: &SweepRun) -> PathBuf {
        self.run(run).dir.join("eval.json")
    }
    /// `runs/<name>/episodes.csv`: each evaluation episode's metrics.
    pub fn episodes_csv(&self, run: &SweepRun) -> PathBuf {
        self.run(run).dir.join("episodes.csv")
    }
    /// Whether `run` is trained and evaluated (both evaluation files there).
    pub fn is_done(&self, run: &SweepRun) -> bool {
        self.eval_json(run).exists() && self.episodes_csv(run).exists()
    }

    /// The sweep this directory holds, with the base configuration it began
    /// with (`base.toml`; in a directory an older glide made, the sweep
    /// file's base read as saved, [`SweepSpec::saved_base`]).
    pub fn load(&self) -> Result<(SweepSpec, Vec<SweepRun>)> {
        let mut spec = SweepSpec::load(&self.spec_path())?;
        spec.base = if self.base_path().exists() {
            glide_learn::config::load_saved(&self.base_path())?
        } else {
            let path = self.spec_path();
            let text = std::fs::read_to_string(&path).map_err(|e| TrainError::io(&path, e))?;
            SweepSpec::saved_base(&text).map_err(|e| TrainError::ConfigFile {
                path: Some(path),
                message: e.0,
            })?
        };
        let runs = spec.runs().map_err(|e| TrainError::ConfigFile {
            path: Some(self.spec_path()),
            message: e.0,
        })?;
        Ok((spec, runs))
    }

    /// Makes `dir` the directory of the sweep file `text` (its runs `runs`):
    /// writes `sweep.toml`, `base.toml`, `manifest.tsv`, `runs/` and `logs/`.
    /// A directory that already holds this sweep is kept as it is: its runs
    /// resume with the base configuration they began with, even where glide's
    /// defaults have changed since; a file of the same text, or one that
    /// differs only in comments, layout or defaults written out, is the same
    /// sweep, and its text replaces the old. One that holds another sweep is
    /// an error naming what differs.
    ///
    /// Two `create`s of one directory take turns (a lock file in it, held
    /// until the sweep is written): the second sees the first's sweep, not a
    /// directory half made.
    pub fn create(&self, text: &str, runs: &[SweepRun]) -> Result<()> {
        std::fs::create_dir_all(&self.dir).map_err(|e| TrainError::io(&self.dir, e))?;
        let lock_path = self.dir.join(CREATE_LOCK);
        let lock = std::fs::OpenOptions::new()
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lock_path)
            .map_err(|e| TrainError::io(&lock_path, e))?;
        lock.lock().map_err(|e| TrainError::io(&lock_path, e))?;
        self.create_locked(text, runs)
    }

    fn create_locked(&self, text: &str, runs: &[SweepRun]) -> Result<()> {
        let problem = |p: String| TrainError::Run {
            dir: self.dir.clone(),
            problem: p,
        };
        let given =
            SweepSpec::from_toml(text).map_err(|e| problem(format!("the sweep file: {e}")))?;
        let base = match std::fs::read_to_string(self.spec_path()) {
            Ok(existing) => {
                let (held, _) = self.load()?;
                if existing != text && held != given {
                    let fields: Vec<String> = held
                        .base
                        .differences(&given.base)
                        .into_iter()
                        .map(|d| format!("base.{}", d.field))
                        .collect();
                    let what = if fields.is_empty() {
                        String::new()
                    } else {
                        format!(" in {}", fields.join(", "))
                    };
                    return Err(problem(format!(
                        "it holds another sweep (its sweep differs{what}): give another --out, or delete it"
                    )));
                }
                held.base
            }
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
                if !self.is_empty_or_an_interrupted_start() {
                    return Err(problem(
                        "it exists and holds no sweep.toml: give an empty or new directory".into(),
                    ));
                }
                let _ = std::fs::remove_file(self.base_path());
                given.base
            }
            Err(e) => return Err(TrainError::io(self.spec_path(), e)),
        };
        for d in [self.runs_dir(), self.logs_dir()] {
            std::fs::create_dir_all(&d).map_err(|e| TrainError::io(&d, e))?;
        }
        // base.toml before sweep.toml: a directory with sweep.toml and no
        // base.toml is one an older glide made.
        if !self.base_path().exists() {
            write_atomic(&self.base_path(), base.to_toml().as_bytes())
                .map_err(|e| TrainError::io(self.base_path(), e))?;
        }
        write_atomic(&self.spec_path(), text.as_bytes())
            .map_err(|e| TrainError::io(self.spec_path(), e))?;
        write_atomic(&self.manifest(), manifest(runs).as_bytes())
            .map_err(|e| TrainError::io(self.manifest(), e))?;
        Ok(())
    }
}

impl SweepDir {
    /// Whether the directory is absent, empty, or holds only what a `create`
    /// interrupted before it wrote `sweep.toml` leaves: empty `runs/` and
    /// `logs/`, and `base.toml`.
    fn is_empty_or_an_interrupted_start(&self) -> bool {
        let Ok(entries) = self.dir.read_dir() else {
            return !self.dir.exists();
        };
        let empty = |p: &Path| p.read_dir().is_ok_and(|mut d| d.next().is_none());
        entries.flatten().all(|e| {
            let path = e.path();
            match e.file_name().to_str() {
                Some("runs" | "logs") => empty(&path),
                Some("base.toml" | CREATE_LOCK) => path.is_file(),
                _ => false,
            }
        })
    }
}

/// The lock file [`SweepDir::create`] holds while it makes a sweep directory.
const CREATE_LOCK: &str = ".create.lock";

/// The manifest's text: a header, then one tab-separated line per run.
pub fn manifest(runs: &[SweepRun]) -> String {
    let mut out = String::from("index\tname\tarchitecture\tuavs\tmines\ttargets\tseed\n");
    for r in runs {
        let s = r.config.scenario.scenario();
        out += &format!(
            "{}\t{}\t{}\t{}\t{}\t{}\t{}\n",
            r.index,
            r.name(),
            r.config.architecture.name(),
            s.num_uavs,
            s.num_mines,
            s.num_targets,
            r.config.seed
        );
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn spec(extra: &str) -> SweepSpec {
        SweepSpec::from_toml(&format!(
            "name = \"t\"\narchitectures = [\"cglide\", \"dglide\"]\nseeds = [1, 2]\ntotal_steps = 1000\n{extra}"
        ))
        .unwrap()
    }

    /// A sweep directory keeps the base configuration it began with: one an
    /// older glide made (`sweep.toml` without `max_log_std`, no `base.toml`)
    /// trained unbounded and continues so, also from the same file with the
    /// field written out; a fresh one records today's defaults; a file whose
    /// base differs is another sweep, and the error names the field; a start
    /// interrupted before `sweep.toml` starts again.
    /// Two `sweep run`s racing into one new directory both get the sweep
    /// (before the lock, the loser could find the winner's `runs/` without
    /// its `sweep.toml` and was told the directory "holds no sweep.toml").
    #[test]
    fn two_creates_racing_into_a_new_directory_both_succeed() {
        let root = std::env::temp_dir().join(format!("glide-sweep-race-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let text = "name = \"t\"\narchitectures = [\"cglide\"]\nseeds = [1]\ntotal_steps = 1000\n";
        let runs = SweepSpec::from_toml(text).unwrap().runs().unwrap();
        for attempt in 0..50 {
            let dir = SweepDir::at(root.join(format!("race-{attempt}")));
            let start = std::sync::Barrier::new(2);
            let results: Vec<Result<()>> = std::thread::scope(|s| {
                let racers: Vec<_> = (0..2)
                    .map(|_| {
                        s.spawn(|| {
                            start.wait();
                            dir.create(text, &runs)
                        })
                    })
                    .collect();
                racers.into_iter().map(|h| h.join().unwrap()).collect()
            });
            for r in results {
                r.unwrap_or_else(|e| panic!("attempt {attempt}: {e}"));
            }
            assert_eq!(dir.load().unwrap().1.len(), runs.len());
        }
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn a_sweep_directory_keeps_the_base_it_began_with() {
        let root = std::env::temp_dir().join(format!("glide-sweep-base-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let text = "name = \"t\"\narchitectures = [\"cglide\"]\nseeds = [1]\ntotal_steps = 1000\n";
        let runs = SweepSpec::from_toml(text).unwrap().runs().unwrap();
        let max_log_std = |dir: &SweepDir| {
            let (spec, runs) = dir.load().unwrap();
            assert!(
                runs.iter()
                    .all(|r| r.config.ppo.max_log_std == spec.base.ppo.max_log_std)
            );
            spec.base.ppo.max_log_std
        };

        let fresh = SweepDir::at(root.join("fresh"));
        fresh.create(text, &runs).unwrap();
        assert_eq!(max_log_std(&fresh), 0.0);
        let base = std::fs::read_to_string(fresh.base_path()).unwrap();
        assert!(base.contains("max_log_std = 0.0"), "{base}");

        let old = SweepDir::at(root.join("old"));
        std::fs::create_dir_all(old.runs_dir()).unwrap();
        std::fs::write(old.spec_path(), text).unwrap();
        assert_eq!(max_log_std(&old), f64::INFINITY);
        old.create(text, &runs).unwrap();
        let base = std::fs::read_to_string(old.base_path()).unwrap();
        assert!(base.contains("max_log_std = inf"), "{base}");
        assert_eq!(max_log_std(&old), f64::INFINITY);
        // A sweep begun before base.toml trained with engine version 1 too.
        let old_base = "[base]\nengine_version = 1\n[base.ppo]\n";
        old.create(&format!("{text}{old_base}max_log_std = inf\n"), &runs)
            .unwrap();
        let err = old
            .create(&format!("{text}{old_base}max_log_std = 0.0\n"), &runs)
            .unwrap_err()
            .to_string();
        assert!(
            err.contains("another sweep") && err.contains("base.ppo.max_log_std"),
            "{err}"
        );
        assert_eq!(max_log_std(&old), f64::INFINITY);

        let cut = SweepDir::at(root.join("cut"));
        std::fs::create_dir_all(cut.runs_dir()).unwrap();
        std::fs::create_dir_all(cut.logs_dir()).unwrap();
        std::fs::write(cut.base_path(), "not a configuration").unwrap();
        cut.create(text, &runs).unwrap();
        assert_eq!(max_log_std(&cut), 0.0);
        std::fs::write(cut.logs_dir().join("x.log"), "").unwrap();
        std::fs::remove_file(cut.spec_path()).unwrap();
        assert!(
            cut.create(text, &runs)
                .unwrap_err()
                .to_string()
                .contains("holds no sweep.toml")
        );
        let _ = std::fs::remove_dir_all(&root);
    }

    #[test]
    fn the_papers_sweep_is_32_runs_per_seed() {
        let s = spec(
            "[vary]\nuavs = [1, 2, 3, 4, 5, 6]\nmines = [1, 2, 3, 4, 5, 6]\ntargets = [1, 2, 3, 4, 5, 6]\n",
        );
        let runs = s.runs().unwrap();
        // 18 points, 4/4/4 three times: 16 settings x 2 architectures x 2 seeds.
        assert_eq!(runs.len(), 16 * 2 * 2);
        assert_eq!(runs[0].name(), "t-cglide-u1m4t4-s1");
        assert_eq!(runs[1].name(), "t-cglide-u1m4t4-s2");
        assert_eq!(runs[63].name(), "t-dglide-u4m4t6-s2");
        assert!(runs.iter().enumerate().all(|(i, r)| r.index == i));
        let names: Vec<&str> = runs.iter().map(SweepRun::name).collect();
        assert!(unique(&names));
        let r = &runs[63].config;
        assert_eq!(
            (r.architecture, r.seed, r.total_steps),
            (Architecture::PerUav, 2, 1000)
        );
        assert_eq!(r.scenario.scenario().num_targets, 6);
    }

    #[test]
    fn a_grid_combines_every_value() {
        let s = spec("mode = \"grid\"\n[vary]\nuavs = [2, 3]\nmines = [1, 2, 3]\n");
        let runs = s.runs().unwrap();
        assert_eq!(runs.len(), 2 * 3 * 2 * 2);
        assert_eq!(runs[2].name(), "t-cglide-u2m2t4-s1");
    }

    #[test]
    fn no_axis_is_one_point_the_base() {
        let s = spec("[base.scenario]\nuavs = 3\n[base.ppo]\nupdate_epochs = 3\n");
        let runs = s.runs().unwrap();
        assert_eq!(runs.len(), 4);
        assert_eq!(runs[0].name(), "t-cglide-u3m4t4-s1");
        assert_eq!(runs[0].config.ppo.update_epochs, 3);
    }

    #[test]
    fn bad_sweeps_name_their_field() {
        for (extra, field) in [
            ("[vary]\nuavs = [0]\n", "scenario.uavs"),
            ("[vary]\nmines = [2, 2]\n", "vary.mines"),
            ("eval_episodes = 0\n", "eval_episodes"),
            ("[base]\nppo = 3\n", "ppo"),
            ("colour = 1\n", "colour"),
        ] {
            let err = SweepSpec::from_toml(&format!(
                "name = \"t\"\narchitectures = [\"cglide\"]\nseeds = [1]\ntotal_steps = 1000\n{extra}"
            ))
            .and_then(|s| s.runs().map(|_| ()))
            .unwrap_err();
            assert!(err.0.contains(field), "{extra}: {err}");
        }
        let err = spec("").runs().map(|_| ());
        assert!(err.is_ok());
        let mut s = spec("");
        s.architectures = vec!["dglide-separate".into()];
        assert!(s.runs().unwrap_err().0.contains("architectures"));
        s.architectures = vec![];
        assert!(s.runs().unwrap_err().0.contains("architectures"));
        let mut s = spec("");
        s.name = "a/b".into();
        assert!(s.runs().unwrap_err().0.contains("name"));
    }
}
