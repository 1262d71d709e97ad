//! Seeded evaluation episodes: one episode's metrics, the episodes of a
//! controller or a named policy on consecutive layouts, and their CSV.

use std::path::PathBuf;

use glide_kernel::{Mission, Scenario, World, WorldError};
use glide_policy_runtime::{FormatError, InferenceError};

use crate::Report;
use crate::control::Controller;

/// The paper's metrics for one episode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpisodeMetrics {
    /// Targets destroyed.
    pub targets_destroyed: u32,
    /// Mines triggered (each destroyed a UAV).
    pub mines_destroyed: u32,
    /// Mines discovered.
    pub mines_discovered: u32,
    /// UAVs alive at the end.
    pub live_uavs: u32,
    /// Steps taken.
    pub steps: u32,
    /// Time until every target fell, or the whole episode, seconds.
    pub task_time_s: f32,
    /// Sum of rewards.
    pub episode_return: f32,
    /// Every target destroyed.
    pub success: bool,
    /// UAV-steps flown on the fallback action because the actor gave no
    /// finite action (`control::FALLBACK_ACTION`); 0 in a sound evaluation.
    pub fallbacks: u32,
}

impl EpisodeMetrics {
    /// The metrics of `world`'s episode so far; `fallbacks` as counted by its controller.
    pub fn of(world: &World, fallbacks: u32) -> Self {
        let (st, s) = (world.stats(), world.scenario());
        Self {
            targets_destroyed: st.targets_destroyed,
            mines_destroyed: st.mines_destroyed,
            mines_discovered: st.mines_found,
            live_uavs: st.uavs_live,
            steps: st.steps,
            task_time_s: st.task_time_s(s.dt_s),
            episode_return: st.episode_return,
            success: st.targets_destroyed == s.num_targets as u32,
            fallbacks,
        }
    }
}

/// Means over several episodes.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Summary {
    /// Episodes run.
    pub episodes: u32,
    /// Mean targets destroyed.
    pub targets_destroyed: f64,
    /// Mean mines triggered.
    pub mines_destroyed: f64,
    /// Mean mines discovered.
    pub mines_discovered: f64,
    /// Mean UAVs alive at the end.
    pub live_uavs: f64,
    /// Mean episode length, steps.
    pub steps: f64,
    /// Mean task time, seconds.
    pub task_time_s: f64,
    /// Mean return.
    pub episode_return: f64,
}

impl Summary {
    /// The means of `episodes`.
    pub fn of(episodes: &[EpisodeMetrics]) -> Self {
        let n = episodes.len().max(1) as f64;
        let mean = |f: fn(&EpisodeMetrics) -> f64| episodes.iter().map(f).sum::<f64>() / n;
        Self {
            episodes: episodes.len() as u32,
            targets_destroyed: mean(|e| e.targets_destroyed as f64),
            mines_destroyed: mean(|e| e.mines_destroyed as f64),
            mines_discovered: mean(|e| e.mines_discovered as f64),
            live_uavs: mean(|e| e.live_uavs as f64),
            steps: mean(|e| e.steps as f64),
            task_time_s: mean(|e| e.task_time_s as f64),
            episode_return: mean(|e| e.episode_return as f64),
        }
    }
}

/// Evaluates `policy` (`random`, `scripted` or a policy file's path) over
/// `episodes` episodes of `scenario` with layouts seeded `seed`, `seed + 1`, ...
pub fn evaluate_named(
    policy: &str,
    scenario: Scenario,
    episodes: u32,
    seed: u64,
) -> Result<Report, EvalError> {
    Ok(Report::of(&episodes_named(
        policy, scenario, episodes, seed,
    )?))
}

/// Each episode's metrics of [`evaluate_named`].
pub fn episodes_named(
    policy: &str,
    scenario: Scenario,
    episodes: u32,
    seed: u64,
) -> Result<Vec<EpisodeMetrics>, EvalError> {
    use crate::control::{PolicyController, RandomController, ScriptedController};
    match policy {
        "random" => evaluate(scenario, episodes, seed, &mut RandomController::default()),
        "scripted" => evaluate(scenario, episodes, seed, &mut ScriptedController::default()),
        path => {
            let bytes = std::fs::read(path).map_err(|source| EvalError::Io {
                path: path.into(),
                source: source.to_string(),
            })?;
            let parsed = glide_policy_runtime::Policy::parse(&bytes).map_err(EvalError::Policy)?;
            let controller = PolicyController::new(parsed);
            controller.check(&World::seeded(scenario, seed).map_err(EvalError::World)?)?;
            evaluate(scenario, episodes, seed, &mut { controller })
        }
    }
}

/// The header of [`episodes_csv`].
pub const EPISODES_CSV_HEADER: &str = "seed,targets_destroyed,mines_destroyed,mines_discovered,live_uavs,steps,task_time_s,return,success,fallback_uav_steps";

/// One line per episode (layout seeds `first_seed`, `first_seed + 1`, ...),
/// floats in their shortest exact form: what box plots are drawn from.
pub fn episodes_csv(episodes: &[EpisodeMetrics], first_seed: u64) -> String {
    let mut out = format!("{EPISODES_CSV_HEADER}\n");
    for (e, m) in (first_seed..).zip(episodes) {
        out += &format!(
            "{e},{},{},{},{},{},{},{},{},{}\n",
            m.targets_destroyed,
            m.mines_destroyed,
            m.mines_discovered,
            m.live_uavs,
            m.steps,
            m.task_time_s,
            m.episode_return,
            u8::from(m.success),
            m.fallbacks
        );
    }
    out
}

/// Parses [`episodes_csv`]'s text; the error names the line.
pub fn parse_episodes_csv(text: &str) -> Result<Vec<EpisodeMetrics>, String> {
    let mut lines = text.lines();
    if lines.next() != Some(EPISODES_CSV_HEADER) {
        return Err("line 1: not the header of an episodes file".into());
    }
    lines
        .enumerate()
        .map(|(i, line)| {
            let bad = || format!("line {}: `{line}` is not an episode", i + 2);
            let f: Vec<&str> = line.split(',').collect();
            if f.len() != 10 {
                return Err(bad());
            }
            let int = |k: usize| f[k].parse::<u32>().map_err(|_| bad());
            let float = |k: usize| f[k].parse::<f32>().map_err(|_| bad());
            Ok(EpisodeMetrics {
                targets_destroyed: int(1)?,
                mines_destroyed: int(2)?,
                mines_discovered: int(3)?,
                live_uavs: int(4)?,
                steps: int(5)?,
                task_time_s: float(6)?,
                episode_return: float(7)?,
                success: int(8)? == 1,
                fallbacks: int(9)?,
            })
        })
        .collect()
}

/// Why an evaluation stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum EvalError {
    /// The scenario cannot be built.
    World(WorldError),
    /// The controller cannot act (a policy that does not fit the scenario).
    Control(InferenceError),
    /// A policy made for another scenario, in words.
    Mismatch(String),
    /// A policy file that cannot be read.
    Io {
        /// The file.
        path: PathBuf,
        /// Why, in words.
        source: String,
    },
    /// A policy file that does not parse.
    Policy(FormatError),
}

impl std::fmt::Display for EvalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::World(e) => write!(f, "{e}"),
            Self::Control(e) => write!(f, "the controller cannot act: {e}"),
            Self::Mismatch(e) => write!(f, "the controller cannot act: {e}"),
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Policy(e) => write!(f, "policy file: {e}"),
        }
    }
}

impl std::error::Error for EvalError {}

/// Runs one episode on the layout drawn from `seed`, the controller acting
/// on a perfect-link D-GLIDE mission.
pub fn run_episode(
    scenario: Scenario,
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<EpisodeMetrics, EvalError> {
    let mut mission = Mission::seeded(scenario, seed).map_err(EvalError::World)?;
    controller.reset(mission.world(), seed);
    let mut actions = vec![0.0f32; mission.world().action_dim()];
    let mut fallbacks = 0;
    while !mission.is_done() {
        fallbacks += controller
            .act(&mission, &mut actions)
            .map_err(EvalError::Control)?;
        mission
            .step(&actions)
            .expect("a running episode accepts a full action vector");
    }
    Ok(EpisodeMetrics::of(mission.world(), fallbacks))
}

/// Runs `episodes` episodes with layouts seeded `seed`, `seed + 1`, ... (wrapping
/// after `u64::MAX`; `glide eval` refuses seeds that would wrap).
pub fn evaluate(
    scenario: Scenario,
    episodes: u32,
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<Vec<EpisodeMetrics>, EvalError> {
    (0..episodes as u64)
        .map(|e| run_episode(scenario, seed.wrapping_add(e), controller))
        .collect()
}
