//! The reward's weights: part of a scenario, applied by the step's reward
//! phase (`step::reward`) to its eight terms.

/// Weights of the eight terms, in the order they are summed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RewardWeights {
    /// Weight of [`crate::RewardTerms::uav_destroyed`].
    pub uav_destroyed: f32,
    /// Weight of [`crate::RewardTerms::target_proximity`].
    pub target_proximity: f32,
    /// Weight of [`crate::RewardTerms::mine_proximity`].
    pub mine_proximity: f32,
    /// Weight of [`crate::RewardTerms::targets_destroyed`].
    pub targets_destroyed: f32,
    /// Weight of [`crate::RewardTerms::mines_found`].
    pub mines_found: f32,
    /// Weight of [`crate::RewardTerms::time`].
    pub time: f32,
    /// Weight of [`crate::RewardTerms::live_uavs`].
    pub live_uavs: f32,
    /// Weight of [`crate::RewardTerms::home`].
    pub home: f32,
}

impl RewardWeights {
    /// Every weight 0 (a [`crate::MissionSlot`]'s placeholder).
    pub(crate) const ZERO: Self = Self {
        uav_destroyed: 0.0,
        target_proximity: 0.0,
        mine_proximity: 0.0,
        targets_destroyed: 0.0,
        mines_found: 0.0,
        time: 0.0,
        live_uavs: 0.0,
        home: 0.0,
    };

    /// Every weight 1: the reference's reward.
    pub const UNIT: Self = Self {
        uav_destroyed: 1.0,
        target_proximity: 1.0,
        mine_proximity: 1.0,
        targets_destroyed: 1.0,
        mines_found: 1.0,
        time: 1.0,
        live_uavs: 1.0,
        home: 1.0,
    };

    /// The weights with their configuration names, in summation order.
    pub fn named(&self) -> [(&'static str, f32); 8] {
        [
            ("reward_weights.uav_destroyed", self.uav_destroyed),
            ("reward_weights.target_proximity", self.target_proximity),
            ("reward_weights.mine_proximity", self.mine_proximity),
            ("reward_weights.targets_destroyed", self.targets_destroyed),
            ("reward_weights.mines_found", self.mines_found),
            ("reward_weights.time", self.time),
            ("reward_weights.live_uavs", self.live_uavs),
            ("reward_weights.home", self.home),
        ]
    }
}

impl Default for RewardWeights {
    fn default() -> Self {
        Self::UNIT
    }
}
