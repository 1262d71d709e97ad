//! The paper's metrics over a set of episodes, each with a 95% confidence
//! interval: Student's t for means, Wilson's score interval for the success
//! rate; their JSON and their terminal table.

use serde::Serialize;

use crate::{EpisodeMetrics, MissionMetrics};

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
    pub mines_triggered: Estimate,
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
    /// The mission's metrics, where the episodes have them (JSON: absent otherwise).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mission: Option<MissionReport>,
}

/// What the mission rules add to a report, each with its 95% interval.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MissionReport {
    /// Fraction of episodes with every target destroyed and every survivor home.
    pub mission_success_rate: Estimate,
    /// Time until the last live UAV was home (the whole episode otherwise), seconds.
    pub mission_time_s: Estimate,
    /// Mission time over the successful missions only, seconds.
    pub mission_success_time_s: Estimate,
    /// UAVs home at the end.
    pub uavs_home: Estimate,
    /// UAVs lost to an empty battery.
    pub uavs_depleted: Estimate,
    /// Energy drawn from every battery, joules.
    pub energy_used_j: Estimate,
}

impl MissionReport {
    /// The mission report of `episodes`, if every one has mission metrics.
    fn of(episodes: &[EpisodeMetrics]) -> Option<Self> {
        let m: Vec<MissionMetrics> = episodes.iter().map(|e| e.mission).collect::<Option<_>>()?;
        if m.is_empty() {
            return None;
        }
        let est =
            |f: fn(&MissionMetrics) -> f64| Estimate::mean_of(&m.iter().map(f).collect::<Vec<_>>());
        let success_times: Vec<f64> = m
            .iter()
            .filter(|x| x.success)
            .map(|x| x.time_s as f64)
            .collect();
        Some(Self {
            mission_success_rate: Estimate::proportion(
                m.iter().filter(|x| x.success).count(),
                m.len(),
            ),
            mission_time_s: est(|x| x.time_s as f64),
            mission_success_time_s: Estimate::mean_of(&success_times),
            uavs_home: est(|x| x.uavs_home as f64),
            uavs_depleted: est(|x| x.uavs_depleted as f64),
            energy_used_j: est(|x| x.energy_used_j as f64),
        })
    }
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
            mines_triggered: est(|e| e.mines_triggered as f64),
            mines_discovered: est(|e| e.mines_discovered as f64),
            live_uavs: est(|e| e.live_uavs as f64),
            task_time_s: est(|e| e.task_time_s as f64),
            success_time_s: Estimate::mean_of(&success_times),
            episode_length: est(|e| e.steps as f64),
            episode_return: est(|e| e.episode_return as f64),
            fallback_uav_steps: episodes.iter().map(|e| e.fallbacks as u64).sum(),
            mission: MissionReport::of(episodes),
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
        LIVE_UAVS, MINES_DISCOVERED, MINES_TRIGGERED, RETURN, SUCCESS_RATE, TARGETS_DESTROYED,
        TASK_TIME,
    };
    let columns = [
        SUCCESS_RATE,
        TARGETS_DESTROYED,
        MINES_TRIGGERED,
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
            r.mines_triggered.short(2),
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
    out += &mission_table(rows, name_width);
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

/// The mission's columns for the rows that have them (empty if none does).
fn mission_table(rows: &[(&str, &Report)], name_width: usize) -> String {
    let with: Vec<(&str, &MissionReport)> = rows
        .iter()
        .filter_map(|(n, r)| r.mission.as_ref().map(|m| (*n, m)))
        .collect();
    if with.is_empty() {
        return String::new();
    }
    let heads = [
        ("mission", "success"),
        ("mission", "time (s)"),
        ("UAVs", "home"),
        ("UAVs out of", "energy"),
        ("energy", "used (kJ)"),
    ];
    let w = 13;
    let mut out = format!("\n{:<name_width$}", "mission");
    for (a, _) in heads {
        out += &format!(" {a:>w$}");
    }
    out += &format!("\n{:<name_width$}", "");
    for (_, b) in heads {
        out += &format!(" {b:>w$}");
    }
    out += "\n";
    for (name, m) in with {
        let kj = Estimate {
            mean: m.energy_used_j.mean / 1000.0,
            ci95: m.energy_used_j.ci95.map(|v| v / 1000.0),
        };
        let cells = [
            m.mission_success_rate.short(3),
            m.mission_time_s.short(1),
            m.uavs_home.short(2),
            m.uavs_depleted.short(2),
            kj.short(1),
        ];
        out += &format!("{name:<name_width$}");
        for c in cells {
            out += &format!(" {c:>w$}");
        }
        out += "\n";
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::EpisodeMetrics;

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
            MINES_TRIGGERED.key,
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
