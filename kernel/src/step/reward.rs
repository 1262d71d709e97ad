//! The reward: the reference's seven terms and the return-to-base term,
//! reported separately and summed with configurable weights (all 1 by
//! default; the eighth is 0 unless UAVs must come home, so the sum is the
//! reference's).

use glam::Vec3;

use crate::scenario::RewardWeights;
use crate::scenario::fidelity::MineProximity;
use crate::scenario::rules::ThreatModel;
use crate::state::{Mine, MineStatus, Target};
use crate::step::sensing::{distance2, threat_distance2};

/// Closeness `C(d, r)`: 1 within `r`, `r/d` beyond (`d`, `r` in metres).
pub fn closeness(d: f32, r: f32) -> f32 {
    if d <= r { 1.0 } else { r / d }
}

/// The eight terms of one step's reward, unweighted.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RewardTerms {
    /// `-(UAVs destroyed this step) / N`.
    pub uav_destroyed: f32,
    /// `sum over surviving UAVs of (C(d_target, R_destruction) - 1) / N`, in [-1, 0];
    /// `d_target` is the distance to the nearest operational target centre.
    pub target_proximity: f32,
    /// `-sum over surviving UAVs of C(d_mine, R_radar) / N`, in [-1, 0];
    /// `d_mine` is the distance to the nearest mine counted by
    /// [`MineProximity`], measured as the [`ThreatModel`] measures reach.
    pub mine_proximity: f32,
    /// `(targets destroyed so far) / T`: every destroyed target pays every step.
    pub targets_destroyed: f32,
    /// `(mines currently found, not destroyed) / M`, 0 without mines, and 0
    /// on the way home ([`crate::Homecoming::ReturnToBase`], every target down).
    pub mines_found: f32,
    /// `-1`: the time penalty.
    pub time: f32,
    /// `(live UAVs: flying or landed) / N - 1`.
    pub live_uavs: f32,
    /// Getting home, once every target has fallen ([`crate::Homecoming::ReturnToBase`]
    /// only, else 0): `-sum over flying UAVs of d_base / D / N`, in [-1, 0];
    /// `d_base` is the distance to the base box, `D` the arena's diagonal.
    pub home: f32,
}

impl RewardTerms {
    /// The weighted sum, left to right in field order.
    pub fn total(&self, w: &RewardWeights) -> f32 {
        w.uav_destroyed * self.uav_destroyed
            + w.target_proximity * self.target_proximity
            + w.mine_proximity * self.mine_proximity
            + w.targets_destroyed * self.targets_destroyed
            + w.mines_found * self.mines_found
            + w.time * self.time
            + w.live_uavs * self.live_uavs
            + w.home * self.home
    }
}

/// Sums collected over the per-UAV phase.
#[derive(Clone, Copy, Debug, Default)]
pub struct PerUavSums {
    /// UAVs destroyed this step.
    pub destroyed: u32,
    /// UAVs that survived the phase.
    pub live: u32,
    /// Sum of `C(d_target) - 1`.
    pub target_proximity: f32,
    /// Sum of `-C(d_mine)`.
    pub mine_proximity: f32,
}

/// What the proximity terms measure against: the ranges, the mines counted,
/// and how reach is measured.
#[derive(Clone, Copy, Debug)]
pub struct Proximity {
    /// Destruction range, metres.
    pub destruction_range: f32,
    /// Mine radar range, metres.
    pub mine_radar_range: f32,
    /// Which mines count.
    pub counted: MineProximity,
    /// Euclidean or horizontal distance to mines.
    pub threat: ThreatModel,
}

impl Proximity {
    /// The proximity rule of a scenario.
    pub fn of(s: &crate::Scenario) -> Self {
        Self {
            destruction_range: s.destruction_range_m,
            mine_radar_range: s.mine_radar_range_m,
            counted: s.fidelity.mine_proximity,
            threat: s.rules.threat,
        }
    }
}

impl PerUavSums {
    /// Adds the proximity terms of a UAV that survived the phase at `p`.
    pub fn add_survivor(&mut self, p: Vec3, targets: &[Target], mines: &[Mine], r: &Proximity) {
        let Proximity {
            destruction_range,
            mine_radar_range,
            counted,
            threat,
        } = *r;
        self.live += 1;
        let nearest_target = targets
            .iter()
            .filter(|t| t.is_operational())
            .map(|t| distance2(p, t.centre))
            .fold(f32::INFINITY, f32::min);
        let nearest_mine = mines
            .iter()
            .filter(|m| counted == MineProximity::AllMines || m.status != MineStatus::Destroyed)
            .map(|m| threat_distance2(p, m.position, threat))
            .fold(f32::INFINITY, f32::min);
        self.target_proximity += closeness(libm::sqrtf(nearest_target), destruction_range) - 1.0;
        self.mine_proximity -= closeness(libm::sqrtf(nearest_mine), mine_radar_range);
    }

    /// The seven reference terms, given the statuses after the step (the home
    /// term is 0 here; the world adds it).
    pub fn terms(
        &self,
        n: usize,
        t: usize,
        m: usize,
        targets_down: u32,
        mines_found: u32,
    ) -> RewardTerms {
        let n = n as f32;
        RewardTerms {
            uav_destroyed: -(self.destroyed as f32) / n,
            target_proximity: self.target_proximity / n,
            mine_proximity: self.mine_proximity / n,
            targets_destroyed: targets_down as f32 / t as f32,
            mines_found: if m == 0 {
                0.0
            } else {
                mines_found as f32 / m as f32
            },
            time: -1.0,
            live_uavs: self.live as f32 / n - 1.0,
            home: 0.0,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closeness_is_one_inside_and_r_over_d_outside() {
        assert_eq!(closeness(3.0, 10.0), 1.0);
        assert_eq!(closeness(10.0, 10.0), 1.0);
        assert_eq!(closeness(20.0, 10.0), 0.5);
        assert_eq!(closeness(f32::INFINITY, 5.0), 0.0);
    }

    #[test]
    fn terms_and_weights() {
        let sums = PerUavSums {
            destroyed: 1,
            live: 3,
            target_proximity: -2.0,
            mine_proximity: -1.0,
        };
        let t = sums.terms(4, 4, 0, 2, 0);
        assert_eq!(t.uav_destroyed, -0.25);
        assert_eq!(t.target_proximity, -0.5);
        assert_eq!(t.mine_proximity, -0.25);
        assert_eq!(t.targets_destroyed, 0.5);
        assert_eq!(t.mines_found, 0.0);
        assert_eq!(t.live_uavs, -0.25);
        assert_eq!(
            t.total(&RewardWeights::UNIT),
            -0.25 - 0.5 - 0.25 + 0.5 - 1.0 - 0.25
        );
        let mut w = RewardWeights::UNIT;
        w.time = 0.0;
        assert_eq!(t.total(&w), -0.25 - 0.5 - 0.25 + 0.5 - 0.25);
    }
}
