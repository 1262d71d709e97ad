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
pub const MINES_DESTROYED: Metric = Metric {
    key: "mines_destroyed",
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

/// The columns of `metrics.csv`, one row per update.
pub const CSV_COLUMNS: [&str; 20] = [
    "update",
    "env_steps",
    "steps_per_s",
    "rollout_s",
    "update_s",
    "episodes",
    "mean_return",
    "mean_length",
    TARGETS_DESTROYED.key,
    MINES_DESTROYED.key,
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
];

/// The header of `metrics.csv`.
pub fn csv_header() -> String {
    CSV_COLUMNS.join(",")
}

/// The header runs written before the metric names were unified have
/// (`mines_found` for what is now `mines_discovered`); resuming such a run
/// rewrites it to [`csv_header`].
pub fn csv_header_v1() -> String {
    csv_header().replace(MINES_DISCOVERED.key, "mines_found")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_csv_names_the_metrics_by_their_keys() {
        let header = csv_header();
        for m in [
            TARGETS_DESTROYED,
            MINES_DESTROYED,
            MINES_DISCOVERED,
            LIVE_UAVS,
            TASK_TIME,
        ] {
            assert!(header.split(',').any(|c| c == m.key), "{}", m.key);
        }
        assert_ne!(csv_header_v1(), header);
        assert_eq!(csv_header_v1().split(',').count(), CSV_COLUMNS.len());
    }
}
