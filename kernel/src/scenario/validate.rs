//! [`Scenario::validate`]: every field checked, the first offending one named.
//! Apart from the scenario's own module so that checking the start grid (the
//! geometry derived from a scenario) makes no import cycle.

use super::fidelity::StartSlots;
use super::geometry::Geometry;
use super::{ConfigError, Scenario};
use crate::MAX_ENTITIES;

/// Largest magnitude of a reward weight. Each term lies in
/// [-1, 1] per step, so a step's reward stays within `REWARD_TERM_COUNT` (9) times 1e6 in magnitude,
/// finite in f32 with room for any episode's return (an unbounded weight,
/// 3e38 on two terms, would sum to an infinite reward).
pub const MAX_REWARD_WEIGHT: f32 = 1e6;

impl Scenario {
    /// Checks every field; the error names the first offending one.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_lengths()?;
        self.validate_counts()?;
        self.validate_start_grid()?;
        for (term, weight) in self.reward_weights.named() {
            finite(term, weight)?;
            if weight.abs() > MAX_REWARD_WEIGHT {
                return Err(ConfigError::TooLarge {
                    field: term,
                    value: weight,
                    max: MAX_REWARD_WEIGHT,
                });
            }
        }
        if let Some(b) = self.rules.battery {
            let battery = [
                ("rules.battery.capacity_j", b.capacity_j),
                ("rules.battery.hover_power_w", b.hover_power_w),
            ];
            for (field, value) in battery {
                finite(field, value)?;
                if value <= 0.0 {
                    return Err(ConfigError::NotPositive { field, value });
                }
            }
        }
        Ok(())
    }

    /// Arena sizes, ranges, dynamics: finite, and positive or not negative.
    fn validate_lengths(&self) -> Result<(), ConfigError> {
        let arena = [
            ("length_m", self.length_m),
            ("breadth_m", self.breadth_m),
            ("height_m", self.height_m),
        ];
        for (field, value) in arena {
            finite(field, value)?;
            // floor(size/2) normalizes observations: it must be at least 1.
            if value < 2.0 {
                return Err(ConfigError::ArenaTooSmall { field, value });
            }
        }
        let positive = [
            ("detection_range_m", self.detection_range_m),
            ("destruction_range_m", self.destruction_range_m),
            ("mine_radar_range_m", self.mine_radar_range_m),
            ("target_height_m", self.target_height_m),
            ("target_footprint_m", self.target_footprint_m),
            ("body_radius_m", self.body_radius_m),
            ("max_speed_mps", self.max_speed_mps),
            ("max_accel_mps2", self.max_accel_mps2),
            ("dt_s", self.dt_s),
        ];
        for (field, value) in positive {
            finite(field, value)?;
            if value <= 0.0 {
                return Err(ConfigError::NotPositive { field, value });
            }
        }
        let non_negative = [
            ("target_clearance_m", self.target_clearance_m),
            ("contact_push_m", self.contact_push_m),
        ];
        for (field, value) in non_negative {
            finite(field, value)?;
            if value < 0.0 {
                return Err(ConfigError::Negative { field, value });
            }
        }
        Ok(())
    }

    /// Whether the counts fit a mission of these capacities (UAVs, mines,
    /// targets); the checks of [`Scenario::validate`] come first.
    pub fn check_capacity(
        &self,
        uavs: usize,
        mines: usize,
        targets: usize,
    ) -> Result<(), ConfigError> {
        let counts = [
            ("num_uavs", self.num_uavs, uavs),
            ("num_mines", self.num_mines, mines),
            ("num_targets", self.num_targets, targets),
        ];
        for (field, value, capacity) in counts {
            if value > capacity {
                return Err(ConfigError::OverCapacity {
                    field,
                    value,
                    capacity,
                });
            }
        }
        Ok(())
    }

    /// Entity counts within capacity, step counts at least 1.
    fn validate_counts(&self) -> Result<(), ConfigError> {
        let counts = [
            ("num_uavs", self.num_uavs, 1, MAX_ENTITIES),
            ("num_targets", self.num_targets, 1, MAX_ENTITIES),
            ("num_mines", self.num_mines, 0, MAX_ENTITIES),
        ];
        for (field, value, min, max) in counts {
            if value < min {
                return Err(ConfigError::Zero { field });
            }
            if value > max {
                return Err(ConfigError::OverCapacity {
                    field,
                    value,
                    capacity: max,
                });
            }
        }
        let at_least_one = [
            ("max_steps", self.max_steps),
            ("layout_attempts_per_mine", self.layout_attempts_per_mine),
            ("broadcast_period_steps", self.broadcast_period_steps),
        ];
        for (field, value) in at_least_one {
            if value == 0 {
                return Err(ConfigError::Zero { field });
            }
        }
        Ok(())
    }

    /// The reference's start grid: enough slots, and (where the fidelity
    /// refuses them) none outside the arena.
    fn validate_start_grid(&self) -> Result<(), ConfigError> {
        if self.uavs_per_plane < 2 {
            return Err(ConfigError::UavsPerPlaneTooSmall {
                value: self.uavs_per_plane,
            });
        }
        let slots = self.start_slot_count();
        if slots < self.num_uavs {
            return Err(ConfigError::TooFewStartSlots {
                slots,
                uavs: self.num_uavs,
                uavs_per_plane: self.uavs_per_plane,
            });
        }
        if self.fidelity.start_slots == StartSlots::Refuse {
            let g = Geometry::new(self);
            for (slot, p) in g.start_slots().enumerate() {
                if !(p.cmpge(g.lo).all() && p.cmple(g.hi).all()) {
                    return Err(ConfigError::StartSlotOutsideArena {
                        slot,
                        position: p.to_array(),
                    });
                }
            }
        }
        Ok(())
    }
}

fn finite(field: &'static str, value: f32) -> Result<(), ConfigError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ConfigError::NotFinite { field, value })
    }
}
