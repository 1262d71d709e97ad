//! Episode rules: how an episode ends, and the statistics the paper's figures use.

use core::fmt;

use super::events::Events;

/// Why an episode ended. When both hold in the same step, the targets win.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EndReason {
    /// Every target has been destroyed.
    AllTargetsDestroyed,
    /// The step limit was reached (all UAVs dead does not end an episode).
    TimeLimit,
}

impl fmt::Display for EndReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::AllTargetsDestroyed => "all targets destroyed",
            Self::TimeLimit => "step limit reached",
        })
    }
}

/// Running statistics of the current episode.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EpisodeStats {
    /// Steps taken.
    pub steps: u32,
    /// Sum of the step rewards.
    pub episode_return: f32,
    /// Targets destroyed so far.
    pub targets_destroyed: u32,
    /// Mines ever detected (hidden -> found), including those later triggered.
    pub mines_found: u32,
    /// Mines triggered by UAVs (each one destroyed a UAV).
    pub mines_destroyed: u32,
    /// UAVs still operational.
    pub uavs_live: u32,
    /// UAV-UAV contacts so far.
    pub contacts: u32,
    /// Step at which the last target fell, if it did.
    pub all_targets_destroyed_at: Option<u32>,
    /// Set once the episode has ended.
    pub end: Option<EndReason>,
}

impl EpisodeStats {
    /// The paper's task time, seconds: time until every target fell, or the
    /// whole episode when some survive.
    pub fn task_time_s(&self, dt_s: f32) -> f32 {
        self.all_targets_destroyed_at.unwrap_or(self.steps) as f32 * dt_s
    }

    /// Phase 4 of a step: counts the step that produced `events` and `reward`
    /// in an episode of `num_targets` targets and at most `max_steps` steps,
    /// and decides whether the episode ended (the targets win a tie).
    pub(crate) fn record(
        &mut self,
        events: &Events,
        reward: f32,
        num_targets: usize,
        max_steps: u32,
    ) -> Option<EndReason> {
        self.steps += 1;
        self.episode_return += reward;
        self.targets_destroyed += events.targets_destroyed.len() as u32;
        self.mines_found += events.mines_found.len() as u32;
        self.mines_destroyed += events.mines_destroyed.len() as u32;
        self.uavs_live -= events.uavs_destroyed.len() as u32;
        self.contacts += events.contacts;
        let all_down = self.targets_destroyed as usize == num_targets;
        if all_down && self.all_targets_destroyed_at.is_none() {
            self.all_targets_destroyed_at = Some(self.steps);
        }
        self.end = if all_down {
            Some(EndReason::AllTargetsDestroyed)
        } else if self.steps >= max_steps {
            Some(EndReason::TimeLimit)
        } else {
            None
        };
        self.end
    }
}
