//! Seeded evaluation episodes: one episode's metrics, the episodes of a
//! controller or a named policy on consecutive layouts, and their CSV.

use std::path::{Path, PathBuf};

use glide_kernel::comm::{LinkError, Links};
use glide_kernel::{
    LinkedMission, MAX_ENTITIES, MAX_MINES, MAX_TARGETS, MAX_UAVS, MissionError, Scenario, World,
    WorldError,
};
use glide_policy_runtime::{FormatError, InferenceError};

use crate::Report;
use crate::control::Controller;

/// The paper's metrics for one episode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpisodeMetrics {
    /// Targets destroyed.
    pub targets_destroyed: u32,
    /// Mines triggered (each destroyed a UAV).
    pub mines_triggered: u32,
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
    /// The mission's metrics, under rules that bring UAVs home or give them
    /// batteries (`MissionRules::extends_observation`); `None` otherwise.
    pub mission: Option<MissionMetrics>,
}

/// What the mission rules add to an episode's metrics.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MissionMetrics {
    /// Every target destroyed and every surviving UAV home (at least one).
    pub success: bool,
    /// Time until the last live UAV was home, or the whole episode, seconds.
    pub time_s: f32,
    /// UAVs home at the end.
    pub uavs_home: u32,
    /// UAVs lost to an empty battery.
    pub uavs_depleted: u32,
    /// Energy drawn from every battery, joules.
    pub energy_used_j: f32,
}

impl EpisodeMetrics {
    /// The metrics of `world`'s episode so far; `fallbacks` as counted by its controller.
    pub fn of<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        world: &World<UAVS, MINES, TARGETS>,
        fallbacks: u32,
    ) -> Self {
        let (st, s) = (world.stats(), world.scenario());
        Self {
            targets_destroyed: st.targets_destroyed,
            mines_triggered: st.mines_triggered,
            mines_discovered: st.mines_found,
            live_uavs: st.uavs_live,
            steps: st.steps,
            task_time_s: st.task_time_s(s.dt_s),
            episode_return: st.episode_return,
            success: st.targets_destroyed == s.num_targets as u32,
            fallbacks,
            mission: s.rules.extends_observation().then(|| MissionMetrics {
                success: st.mission_success(),
                time_s: st.mission_time_s(s.dt_s),
                uavs_home: st.uavs_home,
                uavs_depleted: st.uavs_depleted,
                energy_used_j: st.energy_used_j,
            }),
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
    pub mines_triggered: f64,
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
    /// The means of the mission metrics, where every episode has them (and
    /// there is at least one).
    pub mission: Option<MissionSummary>,
}

/// The means of episodes' [`MissionMetrics`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct MissionSummary {
    /// Fraction of missions completed.
    pub success: f64,
    /// Mean mission time, seconds.
    pub time_s: f64,
    /// Mean UAVs home at the end.
    pub uavs_home: f64,
    /// Mean energy drawn from every battery, kilojoules.
    pub energy_used_kj: f64,
}

impl Summary {
    /// The means of `episodes`.
    pub fn of(episodes: &[EpisodeMetrics]) -> Self {
        let n = episodes.len().max(1) as f64;
        let mean = |f: fn(&EpisodeMetrics) -> f64| episodes.iter().map(f).sum::<f64>() / n;
        Self {
            episodes: episodes.len() as u32,
            targets_destroyed: mean(|e| e.targets_destroyed as f64),
            mines_triggered: mean(|e| e.mines_triggered as f64),
            mines_discovered: mean(|e| e.mines_discovered as f64),
            live_uavs: mean(|e| e.live_uavs as f64),
            steps: mean(|e| e.steps as f64),
            task_time_s: mean(|e| e.task_time_s as f64),
            episode_return: mean(|e| e.episode_return as f64),
            mission: MissionSummary::of(episodes),
        }
    }
}

impl MissionSummary {
    /// The means of `episodes`' mission metrics; None unless every one of
    /// them (at least one) has them.
    pub fn of(episodes: &[EpisodeMetrics]) -> Option<Self> {
        let mission: Vec<MissionMetrics> = episodes.iter().filter_map(|e| e.mission).collect();
        if mission.is_empty() || mission.len() != episodes.len() {
            return None;
        }
        let n = mission.len() as f64;
        let mean = |f: fn(&MissionMetrics) -> f64| mission.iter().map(f).sum::<f64>() / n;
        Some(Self {
            success: mean(|m| f64::from(u8::from(m.success))),
            time_s: mean(|m| f64::from(m.time_s)),
            uavs_home: mean(|m| f64::from(m.uavs_home)),
            energy_used_kj: mean(|m| f64::from(m.energy_used_j) / 1000.0),
        })
    }
}

/// Evaluates `policy` (`random`, `scripted`, `planner` or a policy file's path) over
/// `episodes` episodes of `scenario` with layouts seeded `seed`, `seed + 1`, ...
pub fn evaluate_named(
    policy: &str,
    scenario: Scenario,
    links: Links,
    episodes: u32,
    seed: u64,
) -> Result<Report, EvalError> {
    Ok(Report::of(&episodes_named(
        policy, scenario, links, episodes, seed,
    )?))
}

/// Each episode's metrics of [`evaluate_named`]. A fleet of more than the
/// default capacities (32 of each) flies in missions of the largest,
/// [`MAX_ENTITIES`] of each, on a thread of its own (such a mission is about
/// 0.8 MB, built on the stack); the counts, not the capacities, decide the bits.
pub fn episodes_named(
    policy: &str,
    scenario: Scenario,
    links: Links,
    episodes: u32,
    seed: u64,
) -> Result<Vec<EpisodeMetrics>, EvalError> {
    let s = &scenario;
    if s.num_uavs <= MAX_UAVS && s.num_mines <= MAX_MINES && s.num_targets <= MAX_TARGETS {
        return episodes_at::<MAX_UAVS, MAX_MINES, MAX_TARGETS>(
            policy, scenario, links, episodes, seed,
        );
    }
    let policy = policy.to_owned();
    std::thread::Builder::new()
        .stack_size(64 << 20)
        .spawn(move || {
            episodes_at::<MAX_ENTITIES, MAX_ENTITIES, MAX_ENTITIES>(
                &policy, scenario, links, episodes, seed,
            )
        })
        .map_err(|e| EvalError::Thread(format!("cannot start it: {e}")))?
        .join()
        .map_err(|_| EvalError::Thread("it panicked".into()))?
}

/// [`episodes_named`] in missions of these capacities.
fn episodes_at<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
    policy: &str,
    scenario: Scenario,
    links: Links,
    episodes: u32,
    seed: u64,
) -> Result<Vec<EpisodeMetrics>, EvalError> {
    use crate::control::{
        PlannerController, PolicyController, RandomController, ScriptedController,
    };
    match policy {
        "random" => evaluate_in::<UAVS, MINES, TARGETS>(
            scenario,
            links,
            episodes,
            seed,
            &mut RandomController::default(),
        ),
        "scripted" => evaluate_in::<UAVS, MINES, TARGETS>(
            scenario,
            links,
            episodes,
            seed,
            &mut ScriptedController::default(),
        ),
        "planner" => evaluate_in::<UAVS, MINES, TARGETS>(
            scenario,
            links,
            episodes,
            seed,
            &mut PlannerController::default(),
        ),
        path => {
            let bytes = read_policy_file(Path::new(path)).map_err(|source| EvalError::Io {
                path: path.into(),
                source: source.to_string(),
            })?;
            let parsed = glide_policy_runtime::Policy::parse(&bytes).map_err(EvalError::Policy)?;
            let controller = PolicyController::new(parsed);
            let world = World::<UAVS, MINES, TARGETS>::seeded(scenario, seed);
            controller.check(&world.map_err(EvalError::World)?)?;
            evaluate_in::<UAVS, MINES, TARGETS>(scenario, links, episodes, seed, &mut {
                controller
            })
        }
    }
}

/// Reads at most `max` bytes of the file at `path`: a longer one (or an
/// endless one, `/dev/zero`) is refused after one byte more, without reading
/// on (`InvalidData`, saying `what` the file should have been).
pub fn read_bounded(path: &Path, max: usize, what: &str) -> std::io::Result<Vec<u8>> {
    use std::io::Read;
    let mut bytes = Vec::new();
    std::fs::File::open(path)?
        .take(max as u64 + 1)
        .read_to_end(&mut bytes)?;
    if bytes.len() > max {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("longer than the largest valid {what} ({max} bytes): not a {what}"),
        ));
    }
    Ok(bytes)
}

/// Reads a policy file, at most [`glide_policy_runtime::MAX_FILE_LEN`] bytes
/// of it ([`read_bounded`]).
pub fn read_policy_file(path: &Path) -> std::io::Result<Vec<u8>> {
    read_bounded(path, glide_policy_runtime::MAX_FILE_LEN, "policy file")
}

/// The header of [`episodes_csv`].
pub const EPISODES_CSV_HEADER: &str = "seed,targets_destroyed,mines_triggered,mines_discovered,live_uavs,steps,task_time_s,return,success,fallback_uav_steps";

/// The columns [`episodes_csv`] appends for mission episodes.
pub const MISSION_CSV_COLUMNS: &str =
    "mission_success,mission_time_s,uavs_home,uavs_depleted,energy_used_j";

/// One line per episode (layout seeds `first_seed`, `first_seed + 1`, ...),
/// floats in their shortest exact form: what box plots are drawn from. Mission
/// episodes (all or none of them) add [`MISSION_CSV_COLUMNS`].
pub fn episodes_csv(episodes: &[EpisodeMetrics], first_seed: u64) -> String {
    let mission = episodes.first().is_some_and(|e| e.mission.is_some());
    let mut out = String::from(EPISODES_CSV_HEADER);
    if mission {
        out += ",";
        out += MISSION_CSV_COLUMNS;
    }
    out += "\n";
    for (e, m) in (first_seed..).zip(episodes) {
        out += &format!(
            "{e},{},{},{},{},{},{},{},{},{}",
            m.targets_destroyed,
            m.mines_triggered,
            m.mines_discovered,
            m.live_uavs,
            m.steps,
            m.task_time_s,
            m.episode_return,
            u8::from(m.success),
            m.fallbacks
        );
        if let Some(x) = m.mission {
            out += &format!(
                ",{},{},{},{},{}",
                u8::from(x.success),
                x.time_s,
                x.uavs_home,
                x.uavs_depleted,
                x.energy_used_j
            );
        }
        out += "\n";
    }
    out
}

/// Parses [`episodes_csv`]'s text; the error names the line.
pub fn parse_episodes_csv(text: &str) -> Result<Vec<EpisodeMetrics>, String> {
    let mut lines = text.lines();
    let mission_header = format!("{EPISODES_CSV_HEADER},{MISSION_CSV_COLUMNS}");
    // Files written before the rename name the mines triggered `mines_destroyed`.
    let header = lines
        .next()
        .map(|h| h.replacen(",mines_destroyed,", ",mines_triggered,", 1));
    let mission = match header {
        Some(h) if h == EPISODES_CSV_HEADER => false,
        Some(h) if h == mission_header => true,
        _ => return Err("line 1: not the header of an episodes file".into()),
    };
    lines
        .enumerate()
        .map(|(i, line)| {
            let bad = || format!("line {}: `{line}` is not an episode", i + 2);
            let f: Vec<&str> = line.split(',').collect();
            if f.len() != if mission { 15 } else { 10 } {
                return Err(bad());
            }
            let int = |k: usize| f[k].parse::<u32>().map_err(|_| bad());
            let float = |k: usize| f[k].parse::<f32>().map_err(|_| bad());
            let mission = if mission {
                Some(MissionMetrics {
                    success: int(10)? == 1,
                    time_s: float(11)?,
                    uavs_home: int(12)?,
                    uavs_depleted: int(13)?,
                    energy_used_j: float(14)?,
                })
            } else {
                None
            };
            Ok(EpisodeMetrics {
                targets_destroyed: int(1)?,
                mines_triggered: int(2)?,
                mines_discovered: int(3)?,
                live_uavs: int(4)?,
                steps: int(5)?,
                task_time_s: float(6)?,
                episode_return: float(7)?,
                success: int(8)? == 1,
                fallbacks: int(9)?,
                mission,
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
    /// A link model that cannot be (which link, why).
    Link(&'static str, LinkError),
    /// A policy file that cannot be read.
    Io {
        /// The file.
        path: PathBuf,
        /// Why, in words.
        source: String,
    },
    /// A policy file that does not parse.
    Policy(FormatError),
    /// The thread that flies the large fleets failed, in words.
    Thread(String),
}

impl std::fmt::Display for EvalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::World(e) => write!(f, "{e}"),
            Self::Control(e) => write!(f, "the controller cannot act: {e}"),
            Self::Mismatch(e) => write!(f, "the controller cannot act: {e}"),
            Self::Io { path, source } => write!(f, "{}: {source}", path.display()),
            Self::Policy(e) => write!(f, "policy file: {e}"),
            Self::Link(which, e) => write!(f, "the {which} link: {e}"),
            Self::Thread(e) => write!(f, "the evaluation thread of the large fleets: {e}"),
        }
    }
}

impl std::error::Error for EvalError {}

/// Runs one episode on the layout drawn from `seed`, the controller acting
/// on a D-GLIDE mission whose links follow `links` (their streams seeded from
/// `seed`, `Links::seeds`).
pub fn run_episode(
    scenario: Scenario,
    links: Links,
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<EpisodeMetrics, EvalError> {
    run_episode_in(scenario, links, seed, controller)
}

/// [`run_episode`] in a mission of capacities `UAVS`, `MINES`, `TARGETS`.
pub fn run_episode_in<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
    scenario: Scenario,
    links: Links,
    seed: u64,
    controller: &mut dyn Controller<UAVS, MINES, TARGETS>,
) -> Result<EpisodeMetrics, EvalError> {
    let mut mission = LinkedMission::<UAVS, MINES, TARGETS>::with_link_models(
        scenario, links, seed,
    )
    .map_err(|e| match e {
        MissionError::World(e) => EvalError::World(e),
        MissionError::Link(which, e) => EvalError::Link(which, e),
    })?;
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
    links: Links,
    episodes: u32,
    seed: u64,
    controller: &mut dyn Controller,
) -> Result<Vec<EpisodeMetrics>, EvalError> {
    evaluate_in(scenario, links, episodes, seed, controller)
}

/// [`evaluate`] in missions of capacities `UAVS`, `MINES`, `TARGETS`.
pub fn evaluate_in<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
    scenario: Scenario,
    links: Links,
    episodes: u32,
    seed: u64,
    controller: &mut dyn Controller<UAVS, MINES, TARGETS>,
) -> Result<Vec<EpisodeMetrics>, EvalError> {
    (0..episodes as u64)
        .map(|e| run_episode_in(scenario, links, seed.wrapping_add(e), controller))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fleet beyond the default capacities is flown in missions of 64 of
    /// each; the capacities change no metric of a fleet that fits the default.
    #[test]
    fn fleets_beyond_the_default_capacities_are_evaluated() {
        let links = Links::PERFECT;
        let s = Scenario::paper_mission().with_counts(5, 3, 4);
        let default = episodes_named("scripted", s, links, 3, 7).unwrap();
        let most = std::thread::Builder::new()
            .stack_size(64 << 20)
            .spawn(move || {
                let mut c = crate::control::ScriptedController::default();
                evaluate_in::<64, 64, 64>(s, links, 3, 7, &mut c).unwrap()
            })
            .unwrap()
            .join()
            .unwrap();
        assert_eq!(default, most);
        let big = Scenario::paper_mission().with_counts(40, 36, 33);
        let e = episodes_named("scripted", big, links, 2, 7).unwrap();
        assert_eq!(e.len(), 2);
        assert!(
            e.iter()
                .all(|m| m.targets_destroyed <= 33 && m.live_uavs <= 40)
        );
        assert!(e.iter().any(|m| m.targets_destroyed > 0));
    }

    /// Episodes files written before the rename (`mines_destroyed` in the
    /// header) are read as the current ones.
    #[test]
    fn episodes_files_with_the_former_mines_name_are_read() {
        let e = EpisodeMetrics {
            targets_destroyed: 3,
            mines_triggered: 2,
            steps: 40,
            ..EpisodeMetrics::default()
        };
        let text = episodes_csv(&[e], 7);
        assert!(text.starts_with("seed,targets_destroyed,mines_triggered,"));
        let old = text.replacen("mines_triggered", "mines_destroyed", 1);
        assert_eq!(
            parse_episodes_csv(&old).unwrap(),
            parse_episodes_csv(&text).unwrap()
        );
        assert_eq!(parse_episodes_csv(&old).unwrap()[0].mines_triggered, 2);
        let foreign = text.replacen("mines_triggered", "mines_hit", 1);
        assert!(parse_episodes_csv(&foreign).is_err());
    }
}
