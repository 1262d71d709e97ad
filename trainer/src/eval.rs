//! Seeded evaluation episodes and the paper's metrics, each with a 95%
//! confidence interval: Student's t for means, Wilson's score interval for
//! the success rate.

use glide_kernel::{Mission, Scenario, World, WorldError};
use glide_policy_runtime::InferenceError;
use serde::Serialize;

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

/// A mean with its two-sided 95% confidence interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Estimate {
    /// The sample mean (or proportion).
    pub mean: f64,
    /// Lower and upper bounds.
    pub ci95: [f64; 2],
}

/// Student's t quantile `t(0.975, df)`: a table to 30 degrees of freedom,
/// then the Cornish-Fisher expansion (within 1e-3 of the exact value there).
fn t975(df: usize) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    if (1..=30).contains(&df) {
        return TABLE[df - 1];
    }
    let (z, v) = (Z975, df as f64);
    z + (z.powi(3) + z) / (4.0 * v)
        + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * v * v)
}

/// The standard normal's 0.975 quantile.
const Z975: f64 = 1.959_963_984_540_054;

impl Estimate {
    /// The mean of `xs` with Student's t interval (the interval is the mean
    /// itself for fewer than 2 values or no spread).
    pub fn mean_of(xs: &[f64]) -> Self {
        let n = xs.len();
        let mean = xs.iter().sum::<f64>() / n.max(1) as f64;
        if n < 2 {
            return Self {
                mean,
                ci95: [mean; 2],
            };
        }
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64;
        let half = t975(n - 1) * (var / n as f64).sqrt();
        Self {
            mean,
            ci95: [mean - half, mean + half],
        }
    }

    /// The proportion `hits / n` with Wilson's score interval, which stays
    /// inside [0, 1] and is honest near 0 and 1.
    pub fn proportion(hits: usize, n: usize) -> Self {
        if n == 0 {
            return Self {
                mean: 0.0,
                ci95: [0.0, 1.0],
            };
        }
        let (p, nf, z) = (hits as f64 / n as f64, n as f64, Z975);
        let denom = 1.0 + z * z / nf;
        let centre = (p + z * z / (2.0 * nf)) / denom;
        let half = z * (p * (1.0 - p) / nf + z * z / (4.0 * nf * nf)).sqrt() / denom;
        Self {
            mean: p,
            ci95: [(centre - half).max(0.0), (centre + half).min(1.0)],
        }
    }
}

/// The paper's metrics over a set of episodes, each with its 95% interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Report {
    /// Episodes.
    pub episodes: u32,
    /// Fraction of episodes in which every target was destroyed.
    pub success_rate: Estimate,
    /// Targets destroyed.
    pub targets_destroyed: Estimate,
    /// Mines triggered (each destroyed a UAV).
    pub mines_destroyed: Estimate,
    /// Mines discovered.
    pub mines_discovered: Estimate,
    /// UAVs alive at the end.
    pub live_uavs: Estimate,
    /// Time until the last target fell (the whole episode where one survived), seconds.
    pub task_time_s: Estimate,
    /// Task time over the successful episodes only, seconds.
    pub success_time_s: Estimate,
    /// Episode length, steps.
    pub episode_length: Estimate,
    /// Return.
    #[serde(rename = "return")]
    pub episode_return: Estimate,
    /// UAV-steps flown on the fallback action, all episodes together: the
    /// metrics above are the policy's alone only where this is 0.
    pub fallback_uav_steps: u64,
}

impl Report {
    /// The report of `episodes`.
    pub fn of(episodes: &[EpisodeMetrics]) -> Self {
        let est = |f: fn(&EpisodeMetrics) -> f64| {
            Estimate::mean_of(&episodes.iter().map(f).collect::<Vec<_>>())
        };
        let success_times: Vec<f64> = episodes
            .iter()
            .filter(|e| e.success)
            .map(|e| e.task_time_s as f64)
            .collect();
        Self {
            episodes: episodes.len() as u32,
            success_rate: Estimate::proportion(
                episodes.iter().filter(|e| e.success).count(),
                episodes.len(),
            ),
            targets_destroyed: est(|e| e.targets_destroyed as f64),
            mines_destroyed: est(|e| e.mines_destroyed as f64),
            mines_discovered: est(|e| e.mines_discovered as f64),
            live_uavs: est(|e| e.live_uavs as f64),
            task_time_s: est(|e| e.task_time_s as f64),
            success_time_s: Estimate::mean_of(&success_times),
            episode_length: est(|e| e.steps as f64),
            episode_return: est(|e| e.episode_return as f64),
            fallback_uav_steps: episodes.iter().map(|e| e.fallbacks as u64).sum(),
        }
    }
}

impl Report {
    /// The report as `glide eval --json` writes it: every metric as
    /// `{"mean": m, "ci95": [low, high]}`, the counts, the policy and the
    /// first layout seed.
    pub fn to_json(&self, policy: &str, seed: u64) -> String {
        let mut json = serde_json::to_value(self).expect("a report serializes");
        json["policy"] = policy.into();
        json["seed"] = seed.into();
        serde_json::to_string_pretty(&json).expect("a report serializes") + "\n"
    }
}

/// Evaluates `policy` (`random`, `scripted` or a policy file's path) over
/// `episodes` episodes of `scenario` with layouts seeded `seed`, `seed + 1`, ...
pub fn evaluate_named(
    policy: &str,
    scenario: Scenario,
    episodes: u32,
    seed: u64,
) -> Result<Report, crate::error::TrainError> {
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
) -> Result<Vec<EpisodeMetrics>, crate::error::TrainError> {
    use crate::control::{PolicyController, RandomController, ScriptedController};
    use crate::error::TrainError;
    Ok(match policy {
        "random" => evaluate(scenario, episodes, seed, &mut RandomController::default())?,
        "scripted" => evaluate(scenario, episodes, seed, &mut ScriptedController::default())?,
        path => {
            let bytes = std::fs::read(path).map_err(|e| TrainError::io(path, e))?;
            let parsed = glide_policy_runtime::Policy::parse(&bytes)?;
            let controller = PolicyController::new(parsed);
            controller.check(&World::seeded(scenario, seed)?)?;
            evaluate(scenario, episodes, seed, &mut { controller })?
        }
    })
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

impl Estimate {
    /// `mean ±half-width` (the interval's larger side, for asymmetric ones).
    fn short(&self, decimals: usize) -> String {
        let half = (self.mean - self.ci95[0]).max(self.ci95[1] - self.mean);
        format!("{:.*} ±{:.*}", decimals, self.mean, decimals, half)
    }
}

/// A table of reports, one row per policy: each metric as `mean ±half-width`
/// of its 95% interval, headed by its label (`metrics`) over two lines.
pub fn table(rows: &[(&str, &Report)]) -> String {
    use crate::metrics::{
        LIVE_UAVS, MINES_DESTROYED, MINES_DISCOVERED, RETURN, SUCCESS_RATE, TARGETS_DESTROYED,
        TASK_TIME,
    };
    let columns = [
        SUCCESS_RATE,
        TARGETS_DESTROYED,
        MINES_DESTROYED,
        MINES_DISCOVERED,
        LIVE_UAVS,
        TASK_TIME,
        RETURN,
    ];
    let widths = [13, 12, 12, 12, 12, 13, 14];
    // The name column fits the longest name (a policy file's path, often).
    let name_width = rows
        .iter()
        .map(|(n, _)| n.chars().count())
        .fold(10, usize::max);
    let mut lines = [
        format!("{:<name_width$}", "policy"),
        format!("{:<name_width$}", ""),
    ];
    for (m, w) in columns.iter().zip(widths) {
        let (first, second) = m.label.split_once(' ').unwrap_or((m.label, ""));
        lines[0] += &format!(" {first:>w$}");
        lines[1] += &format!(" {second:>w$}");
    }
    let mut out = format!("{}\n{}\n", lines[0], lines[1]);
    for (name, r) in rows {
        let cells = [
            r.success_rate.short(3),
            r.targets_destroyed.short(2),
            r.mines_destroyed.short(2),
            r.mines_discovered.short(2),
            r.live_uavs.short(2),
            r.task_time_s.short(1),
            r.episode_return.short(1),
        ];
        out += &format!("{name:<name_width$}");
        for (c, w) in cells.iter().zip(widths) {
            out += &format!(" {c:>w$}");
        }
        out += "\n";
    }
    for (name, r) in rows {
        if r.fallback_uav_steps > 0 {
            out += &format!(
                "warning: {name}: {} UAV-steps had no finite action and flew the fallback (zero acceleration)\n",
                r.fallback_uav_steps
            );
        }
    }
    out
}

/// Why an evaluation stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum EvalError {
    /// The scenario cannot be built.
    World(WorldError),
    /// The controller cannot act (a policy that does not fit the scenario).
    Control(InferenceError),
}

impl std::fmt::Display for EvalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::World(e) => write!(f, "{e}"),
            Self::Control(e) => write!(f, "the controller cannot act: {e}"),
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn intervals_by_hand() {
        let e = Estimate::mean_of(&[1.0, 2.0, 3.0, 4.0, 5.0]);
        let half = 2.776 * (2.5f64 / 5.0).sqrt();
        assert_eq!(e.mean, 3.0);
        assert!((e.ci95[0] - (3.0 - half)).abs() < 1e-9 && (e.ci95[1] - (3.0 + half)).abs() < 1e-9);
        // Wilson, 95 of 100: [0.8882, 0.9785] (textbook value).
        let p = Estimate::proportion(95, 100);
        assert!(
            (p.ci95[0] - 0.8882).abs() < 5e-4 && (p.ci95[1] - 0.9785).abs() < 5e-4,
            "{p:?}"
        );
        let all = Estimate::proportion(500, 500);
        assert_eq!(all.ci95[1], 1.0);
        assert!(all.ci95[0] > 0.99 && all.ci95[0] < 1.0);
        // The expansion continues the table smoothly: t(0.975, 31) is 2.0395.
        assert!((t975(31) - 2.0395).abs() < 1e-3 && t975(1000) > Z975);
        assert_eq!(Estimate::mean_of(&[2.0]).ci95, [2.0, 2.0]);
    }

    /// The JSON's keys are the metrics' keys (one vocabulary).
    #[test]
    fn the_json_names_the_metrics_by_their_keys() {
        use crate::metrics::*;
        let report = Report::of(&[EpisodeMetrics::default()]);
        let json: serde_json::Value = serde_json::from_str(&report.to_json("p", 1)).unwrap();
        let mut keys: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(|k| k.as_str())
            .collect();
        keys.sort();
        let mut want = vec![
            SUCCESS_RATE.key,
            TARGETS_DESTROYED.key,
            MINES_DESTROYED.key,
            MINES_DISCOVERED.key,
            LIVE_UAVS.key,
            TASK_TIME.key,
            SUCCESS_TIME.key,
            EPISODE_LENGTH.key,
            RETURN.key,
            FALLBACK_UAV_STEPS.key,
            "episodes",
            "policy",
            "seed",
        ];
        want.sort();
        assert_eq!(keys, want);
    }
}
