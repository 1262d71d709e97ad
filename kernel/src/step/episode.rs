//! Episode rules: how an episode ends, and the statistics the paper's figures use.

use core::fmt;

use super::events::Events;
use crate::scenario::rules::Homecoming;

/// Why an episode ended. When several hold in the same step, the first listed wins.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EndReason {
    /// Every target has been destroyed ([`Homecoming::EndAtLastTarget`]).
    // From 1, so that `None` of an `Option<EndReason>` is 0: a `MissionSlot`
    // static is then all zero bits, in `.bss` rather than in flash.
    AllTargetsDestroyed = 1,
    /// Every target has been destroyed and every live UAV has landed in the
    /// base box ([`Homecoming::ReturnToBase`]).
    MissionComplete,
    /// The step limit was reached (all UAVs dead does not end an episode: an
    /// end there would pay a learner to lose its fleet early).
    TimeLimit,
}

impl EndReason {
    /// Whether the episode reached a terminal state of the task (every
    /// target destroyed, and with return to base every live UAV home): a
    /// learner must not bootstrap past it (Gymnasium's `terminated`).
    pub const fn is_terminal(self) -> bool {
        matches!(self, Self::AllTargetsDestroyed | Self::MissionComplete)
    }

    /// Whether the episode was cut off by the step limit, not ended by the
    /// task: a learner bootstraps from the last state (Gymnasium's `truncated`).
    pub const fn is_truncation(self) -> bool {
        matches!(self, Self::TimeLimit)
    }

    /// `(terminated, truncated)` of a step's end, `(false, false)` while the
    /// episode goes on: exactly one is true at an end. The one rule that
    /// Python's environments, evaluation and training use.
    pub const fn flags(end: Option<Self>) -> (bool, bool) {
        match end {
            Some(e) => (e.is_terminal(), e.is_truncation()),
            None => (false, false),
        }
    }
}

impl fmt::Display for EndReason {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::AllTargetsDestroyed => "all targets destroyed",
            Self::MissionComplete => "all targets destroyed and every live UAV home",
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
    pub mines_triggered: u32,
    /// UAVs alive: flying or landed.
    pub uavs_live: u32,
    /// UAVs landed in the base box.
    pub uavs_home: u32,
    /// UAVs lost to an empty battery (also counted out of `uavs_live`).
    pub uavs_depleted: u32,
    /// Energy drawn from every battery so far, joules (0 without batteries).
    pub energy_used_j: f32,
    /// UAV-UAV contacts so far.
    pub contacts: u32,
    /// Step at which the last target fell, if it did.
    pub all_targets_destroyed_at: Option<u32>,
    /// Step at which the mission was complete (the last live UAV home), if it was.
    pub mission_complete_at: Option<u32>,
    /// Set once the episode has ended.
    pub end: Option<EndReason>,
}

impl EpisodeStats {
    /// Nothing counted: `Default`, as a constant.
    pub(crate) const ZERO: Self = Self {
        steps: 0,
        episode_return: 0.0,
        targets_destroyed: 0,
        mines_found: 0,
        mines_triggered: 0,
        uavs_live: 0,
        uavs_home: 0,
        uavs_depleted: 0,
        energy_used_j: 0.0,
        contacts: 0,
        all_targets_destroyed_at: None,
        mission_complete_at: None,
        end: None,
    };

    /// The paper's task time, seconds: time until every target fell, or the
    /// whole episode when some survive.
    pub fn task_time_s(&self, dt_s: f32) -> f32 {
        self.all_targets_destroyed_at.unwrap_or(self.steps) as f32 * dt_s
    }

    /// The mission's time, seconds: until the last live UAV was home, or the
    /// whole episode when it never was.
    pub fn mission_time_s(&self, dt_s: f32) -> f32 {
        self.mission_complete_at.unwrap_or(self.steps) as f32 * dt_s
    }

    /// Mission success: every target destroyed and every surviving UAV home,
    /// with at least one survivor ([`EndReason::MissionComplete`]).
    pub fn mission_success(&self) -> bool {
        self.end == Some(EndReason::MissionComplete)
    }

    /// Phase 4 of a step: counts the step that produced `events` and `reward`
    /// and decides whether the episode ended under `rule`.
    pub(crate) fn record(
        &mut self,
        events: &Events,
        reward: f32,
        rule: &EndRule,
    ) -> Option<EndReason> {
        self.steps += 1;
        self.episode_return += reward;
        self.targets_destroyed += events.targets_destroyed.len() as u32;
        self.mines_found += events.mines_found.len() as u32;
        self.mines_triggered += events.mines_triggered.len() as u32;
        self.uavs_live -= events.uavs_destroyed.len() as u32;
        self.uavs_home += events.uavs_landed.len() as u32;
        self.uavs_depleted += events.uavs_depleted.len() as u32;
        self.contacts += events.contacts;
        let all_down = self.targets_destroyed as usize == rule.num_targets;
        if all_down && self.all_targets_destroyed_at.is_none() {
            self.all_targets_destroyed_at = Some(self.steps);
        }
        self.end = match rule.homecoming {
            Homecoming::EndAtLastTarget if all_down => Some(EndReason::AllTargetsDestroyed),
            Homecoming::ReturnToBase
                if all_down && self.uavs_live > 0 && self.uavs_home == self.uavs_live =>
            {
                self.mission_complete_at = Some(self.steps);
                Some(EndReason::MissionComplete)
            }
            _ if self.steps >= rule.max_steps => Some(EndReason::TimeLimit),
            _ => None,
        };
        self.end
    }
}

/// What decides the end of an episode.
pub(crate) struct EndRule {
    /// Targets of the scenario.
    pub num_targets: usize,
    /// The step limit.
    pub max_steps: u32,
    /// Whether UAVs must come home.
    pub homecoming: Homecoming,
}
