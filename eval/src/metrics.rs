//! The one vocabulary of the episode metrics: the key each has in
//! `metrics.csv` and the evaluation JSON, and the label the terminal tables
//! and the plots show. The kernel counts them (`EpisodeStats`); everything the
//! trainer writes or reads names them from here.

/// A metric's names.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Metric {
    /// In `metrics.csv` (as `mean_<key>` where noted) and the JSON.
    pub key: &'static str,
    /// In tables and plot titles.
    pub label: &'static str,
}

/// Every target destroyed (JSON only: a rate).
pub const SUCCESS_RATE: Metric = Metric {
    key: "success_rate",
    label: "success rate",
};
/// Targets destroyed per episode.
pub const TARGETS_DESTROYED: Metric = Metric {
    key: "targets_destroyed",
    label: "targets destroyed",
};
/// Mines triggered per episode (each destroyed a UAV).
pub const MINES_TRIGGERED: Metric = Metric {
    key: "mines_triggered",
    label: "mines triggered",
};
/// Mines discovered per episode.
pub const MINES_DISCOVERED: Metric = Metric {
    key: "mines_discovered",
    label: "mines discovered",
};
/// UAVs alive at the end of an episode.
pub const LIVE_UAVS: Metric = Metric {
    key: "live_uavs",
    label: "live UAVs",
};
/// Time until the last target fell (the whole episode where one survived).
pub const TASK_TIME: Metric = Metric {
    key: "task_time_s",
    label: "task time (s)",
};
/// Task time of the successful episodes alone (JSON only).
pub const SUCCESS_TIME: Metric = Metric {
    key: "success_time_s",
    label: "task time of successes (s)",
};
/// Steps per episode (`mean_length` in `metrics.csv`).
pub const EPISODE_LENGTH: Metric = Metric {
    key: "episode_length",
    label: "episode length",
};
/// Sum of rewards per episode (`mean_return` in `metrics.csv`).
pub const RETURN: Metric = Metric {
    key: "return",
    label: "return",
};
/// UAV-steps flown on the fallback action (JSON only: a count).
pub const FALLBACK_UAV_STEPS: Metric = Metric {
    key: "fallback_uav_steps",
    label: "fallback UAV-steps",
};

/// The columns of `metrics.csv`, one row per update. The mission columns are
/// empty where no mission episode ended in the update (or the scenario has no
/// mission rules), the teacher's 0 without a teacher.
pub const CSV_COLUMNS: [&str; 26] = [
    "update",
    "env_steps",
    "steps_per_s",
    "rollout_s",
    "update_s",
    "episodes",
    "mean_return",
    "mean_length",
    TARGETS_DESTROYED.key,
    CSV_MINES_TRIGGERED,
    MINES_DISCOVERED.key,
    LIVE_UAVS.key,
    TASK_TIME.key,
    "policy_loss",
    "value_loss",
    "entropy",
    "approx_kl",
    "clip_fraction",
    "explained_variance",
    "grad_norm",
    "teacher_coef",
    "teacher_loss",
    "mission_success",
    "mission_time_s",
    "uavs_home",
    "energy_used_kj",
];

/// The mines flown into, per episode, in `metrics.csv`.
pub const CSV_MINES_TRIGGERED: &str = MINES_TRIGGERED.key;

/// Former names of columns, as (former, current): runs written before a
/// column was renamed are read, and rewritten on resume, under the current
/// name.
pub const CSV_FORMER_NAMES: [(&str, &str); 2] = [
    ("mines_found", "mines_discovered"),
    ("mines_destroyed", CSV_MINES_TRIGGERED),
];

/// The header of `metrics.csv`.
pub fn csv_header() -> String {
    CSV_COLUMNS.join(",")
}

/// A column's current name (`name` itself unless it is a former name).
pub fn csv_current_name(name: &str) -> &str {
    CSV_FORMER_NAMES
        .iter()
        .find(|(former, _)| *former == name)
        .map_or(name, |(_, current)| current)
}

/// For a header glide wrote (this version's or an earlier one's), where each
/// of [`CSV_COLUMNS`] is in it (None: the column did not exist then, its
/// cells are empty); None for a header that is not a metrics header (one
/// without every column of the first version, or with a column glide never
/// wrote).
pub fn csv_columns_of(header: &str) -> Option<Vec<Option<usize>>> {
    let names: Vec<&str> = header.split(',').map(csv_current_name).collect();
    if names.iter().any(|n| !CSV_COLUMNS.contains(n)) {
        return None;
    }
    let at: Vec<Option<usize>> = CSV_COLUMNS
        .iter()
        .map(|c| names.iter().position(|n| n == c))
        .collect();
    // The first version's 20 columns are in every metrics file.
    at[..20].iter().all(Option::is_some).then_some(at)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_csv_names_the_metrics_by_their_keys() {
        let header = csv_header();
        for m in [TARGETS_DESTROYED, MINES_DISCOVERED, LIVE_UAVS, TASK_TIME] {
            assert!(header.split(',').any(|c| c == m.key), "{}", m.key);
        }
        assert!(header.split(',').any(|c| c == CSV_MINES_TRIGGERED));
    }

    /// Every header glide has written maps onto this version's columns:
    /// the first (`mines_found`), the second (`mines_destroyed`, 20 columns)
    /// and this one; others are refused.
    #[test]
    fn every_former_header_maps_onto_the_current_columns() {
        let v2 = CSV_COLUMNS[..20]
            .join(",")
            .replace(CSV_MINES_TRIGGERED, "mines_destroyed");
        let v1 = v2.replace(MINES_DISCOVERED.key, "mines_found");
        for old in [&v1, &v2] {
            let at = csv_columns_of(old).unwrap();
            assert_eq!(at[..20], (0..20).map(Some).collect::<Vec<_>>()[..], "{old}");
            assert!(at[20..].iter().all(Option::is_none));
        }
        let now = csv_columns_of(&csv_header()).unwrap();
        assert_eq!(now, (0..CSV_COLUMNS.len()).map(Some).collect::<Vec<_>>());
        assert_eq!(csv_columns_of("update,env_steps"), None);
        assert_eq!(csv_columns_of(&format!("{v2},surprise")), None);
    }
}
