//! Scenario configuration: arena, counts, ranges, dynamics, presets and
//! validation ([`validate`](Scenario::validate)); the geometry derived from it,
//! the entity layouts, and the fidelity switches.

pub(crate) mod fidelity;
pub(crate) mod geometry;
pub(crate) mod layout;
pub(crate) mod rules;
mod validate;
pub use validate::MAX_REWARD_WEIGHT;

pub use crate::terms::RewardWeights;

use core::fmt;

use crate::observe::pad::Counts;
use crate::scenario::fidelity::Fidelity;
use crate::scenario::rules::MissionRules;

/// Everything that defines a scenario. Build one from a preset
/// ([`Scenario::reference`], [`Scenario::paper`]) and adjust fields; a
/// [`crate::World`] only accepts it after [`Scenario::validate`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Scenario {
    /// Arena length along x, metres.
    pub length_m: f32,
    /// Arena breadth along y, metres.
    pub breadth_m: f32,
    /// Arena height along z, metres; the ground is at `floor(-height/2)`.
    pub height_m: f32,
    /// Number of UAVs, 1..=[`MAX_ENTITIES`](crate::MAX_ENTITIES), and at most the capacity of the mission flying it.
    pub num_uavs: usize,
    /// Number of ground targets, 1..=[`MAX_ENTITIES`](crate::MAX_ENTITIES), and at most the capacity of the mission flying it.
    pub num_targets: usize,
    /// Number of hidden mines, 0..=[`MAX_ENTITIES`](crate::MAX_ENTITIES), and at most the capacity of the mission flying it.
    pub num_mines: usize,
    /// UAVs per horizontal plane of the start grid (the reference's `uavs_at_plane`).
    pub uavs_per_plane: usize,
    /// Radius within which a UAV discovers a mine, metres (measured to the mine body).
    pub detection_range_m: f32,
    /// Radius within which a UAV destroys a target, metres.
    pub destruction_range_m: f32,
    /// Radius of a mine's radar: a UAV body entering it is destroyed with the mine, metres.
    pub mine_radar_range_m: f32,
    /// Height of a target box standing on the ground, metres.
    pub target_height_m: f32,
    /// Side of a target box's square footprint, metres.
    pub target_footprint_m: f32,
    /// Least horizontal distance from a mine to any target in drawn layouts,
    /// in addition to the mine radar range, metres.
    pub target_clearance_m: f32,
    /// Radius of the UAV and mine body spheres, metres.
    pub body_radius_m: f32,
    /// Displacement of a UAV per UAV-UAV contact, metres.
    pub contact_push_m: f32,
    /// Maximum speed per axis, metres per second.
    pub max_speed_mps: f32,
    /// Maximum acceleration per axis, metres per second squared.
    pub max_accel_mps2: f32,
    /// Duration of one step, seconds.
    pub dt_s: f32,
    /// Episode length limit, steps.
    pub max_steps: u32,
    /// Reference quirks or the paper's model.
    pub fidelity: Fidelity,
    /// Weights of the reward terms.
    pub reward_weights: RewardWeights,
    /// Candidate draws per mine before a seeded layout gives up.
    pub layout_attempts_per_mine: u32,
    /// D-GLIDE broadcast period K, steps: the base broadcasts every K steps, and
    /// in the step after a report brings mine news. K = 1 is C-GLIDE's
    /// continuous contact.
    pub broadcast_period_steps: u32,
    /// Return to base, batteries, the mines' reach; [`MissionRules::REFERENCE`]
    /// changes nothing in the reference simulator.
    pub rules: MissionRules,
}

impl Default for Scenario {
    fn default() -> Self {
        Self::paper()
    }
}

impl Scenario {
    /// The reference code's numbers (D-GLIDE `constants.py`), in its length units:
    /// 100 x 100 x 50 arena, 4 UAVs, 4 mines, 8 targets.
    pub const fn reference() -> Self {
        Self {
            length_m: 100.0,
            breadth_m: 100.0,
            height_m: 50.0,
            num_uavs: 4,
            num_targets: 8,
            num_mines: 4,
            uavs_per_plane: 4,
            detection_range_m: 30.0,
            destruction_range_m: 10.0,
            mine_radar_range_m: 5.0,
            target_height_m: 4.0,
            target_footprint_m: 1.0,
            target_clearance_m: 1.0,
            body_radius_m: 0.5,
            contact_push_m: 2.0,
            max_speed_mps: 9.0,
            max_accel_mps2: 5.0,
            dt_s: 1.0,
            max_steps: 300,
            fidelity: Fidelity::REFERENCE,
            reward_weights: RewardWeights::DEFAULT,
            layout_attempts_per_mine: 64,
            broadcast_period_steps: 4,
            rules: MissionRules::REFERENCE,
        }
    }

    /// The paper's Table 3 in metres: 1000 x 1000 x 500 field, 4 UAVs, 4 mines,
    /// 4 targets. Every length is ten times the reference's.
    pub const fn paper() -> Self {
        Self {
            length_m: 1000.0,
            breadth_m: 1000.0,
            height_m: 500.0,
            num_uavs: 4,
            num_targets: 4,
            num_mines: 4,
            uavs_per_plane: 4,
            detection_range_m: 300.0,
            destruction_range_m: 100.0,
            mine_radar_range_m: 50.0,
            target_height_m: 40.0,
            target_footprint_m: 10.0,
            target_clearance_m: 10.0,
            body_radius_m: 5.0,
            contact_push_m: 20.0,
            max_speed_mps: 90.0,
            max_accel_mps2: 50.0,
            dt_s: 1.0,
            max_steps: 300,
            fidelity: Fidelity::REFERENCE,
            reward_weights: RewardWeights::DEFAULT,
            layout_attempts_per_mine: 64,
            broadcast_period_steps: 4,
            rules: MissionRules::REFERENCE,
        }
    }

    /// The paper's mission on [`Scenario::paper`]'s field: UAVs return to the
    /// base after the last target, fly on batteries
    /// ([`Battery::SMALL_QUADROTOR`](crate::Battery::SMALL_QUADROTOR)), and a
    /// mine reaches up to the ceiling ([`ThreatModel::Cylinder`](crate::ThreatModel::Cylinder)).
    pub const fn paper_mission() -> Self {
        let mut s = Self::paper();
        s.rules = MissionRules::PAPER_MISSION;
        s
    }

    /// The same scenario with other mission rules.
    pub const fn with_rules(mut self, rules: MissionRules) -> Self {
        self.rules = rules;
        self
    }

    /// All zero, and invalid: the scenario of a world that a
    /// [`crate::MissionSlot`] holds before its first mission, never observed.
    /// All-zero bits let a slot `static` go to `.bss`, not flash.
    pub(crate) const UNSET: Self = Self {
        length_m: 0.0,
        breadth_m: 0.0,
        height_m: 0.0,
        num_uavs: 0,
        num_targets: 0,
        num_mines: 0,
        uavs_per_plane: 0,
        detection_range_m: 0.0,
        destruction_range_m: 0.0,
        mine_radar_range_m: 0.0,
        target_height_m: 0.0,
        target_footprint_m: 0.0,
        target_clearance_m: 0.0,
        body_radius_m: 0.0,
        contact_push_m: 0.0,
        max_speed_mps: 0.0,
        max_accel_mps2: 0.0,
        dt_s: 0.0,
        max_steps: 0,
        fidelity: Fidelity::REFERENCE,
        reward_weights: RewardWeights::ZERO,
        layout_attempts_per_mine: 0,
        broadcast_period_steps: 0,
        rules: MissionRules::REFERENCE,
    };

    /// The same scenario with other entity counts.
    pub const fn with_counts(mut self, uavs: usize, mines: usize, targets: usize) -> Self {
        self.num_uavs = uavs;
        self.num_mines = mines;
        self.num_targets = targets;
        self
    }

    /// Its UAVs, mines and targets.
    pub const fn counts(&self) -> Counts {
        Counts {
            uavs: self.num_uavs,
            mines: self.num_mines,
            targets: self.num_targets,
        }
    }

    /// The same scenario with another fidelity.
    pub const fn with_fidelity(mut self, fidelity: Fidelity) -> Self {
        self.fidelity = fidelity;
        self
    }

    /// How far from a mine a UAV's centre is inside its reach, metres: the
    /// mine's radar range plus the UAV's body radius (measured as
    /// [`MissionRules::threat`] says, [`ThreatModel::offset`](crate::ThreatModel::offset)).
    pub const fn mine_reach_m(&self) -> f32 {
        self.mine_radar_range_m + self.body_radius_m
    }

    /// Length of the global observation: `3T + 3M + 7N`, plus the mission
    /// block's `5N + 1` when the rules extend observations.
    pub const fn global_obs_dim(&self) -> usize {
        let core = crate::observe::global_obs_dim(self.num_uavs, self.num_mines, self.num_targets);
        core + self.mission_block_dim()
    }

    /// Length of a D-GLIDE local view: `3T + 3M + 7N + 1`, plus the mission
    /// block's `5N + 1` when the rules extend observations.
    pub const fn local_obs_dim(&self) -> usize {
        let core = crate::observe::local_obs_dim(self.num_uavs, self.num_mines, self.num_targets);
        core + self.mission_block_dim()
    }

    const fn mission_block_dim(&self) -> usize {
        if self.rules.extends_observation() {
            crate::observe::mission_block_dim(self.num_uavs)
        } else {
            0
        }
    }

    /// Number of start slots the reference's start grid offers for this scenario.
    pub fn start_slot_count(&self) -> usize {
        let k = self.uavs_per_plane / 2;
        let planes = self.num_uavs.div_ceil(self.uavs_per_plane.max(1));
        k * k * planes
    }
}

/// A scenario field that fails validation. Field names are those of [`Scenario`]
/// (reward weights as `reward_weights.<term>`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConfigError {
    /// The field is NaN or infinite.
    NotFinite {
        /// Offending field.
        field: &'static str,
        /// Its value.
        value: f32,
    },
    /// The field must be strictly positive.
    NotPositive {
        /// Offending field.
        field: &'static str,
        /// Its value.
        value: f32,
    },
    /// The field must not be negative.
    Negative {
        /// Offending field.
        field: &'static str,
        /// Its value.
        value: f32,
    },
    /// An arena extent below 2 m would make the observation's normalizer zero.
    ArenaTooSmall {
        /// Offending field.
        field: &'static str,
        /// Its value, metres.
        value: f32,
    },
    /// The count must be at least one.
    Zero {
        /// Offending field.
        field: &'static str,
    },
    /// The count exceeds a capacity: the mission type's (its const
    /// parameter), or [`crate::MAX_ENTITIES`].
    OverCapacity {
        /// Offending field.
        field: &'static str,
        /// Requested count.
        value: usize,
        /// The capacity.
        capacity: usize,
    },
    /// The field's magnitude exceeds its bound.
    TooLarge {
        /// Offending field.
        field: &'static str,
        /// Its value.
        value: f32,
        /// The largest magnitude allowed.
        max: f32,
    },
    /// The start grid needs at least two UAVs per plane.
    UavsPerPlaneTooSmall {
        /// Requested `uavs_per_plane`.
        value: usize,
    },
    /// The start grid has fewer slots than UAVs (the reference silently breaks here).
    TooFewStartSlots {
        /// Slots the grid offers: `floor(uavs_per_plane/2)^2 * ceil(num_uavs/uavs_per_plane)`.
        slots: usize,
        /// UAVs requested.
        uavs: usize,
        /// The grid's `uavs_per_plane`.
        uavs_per_plane: usize,
    },
    /// A value that does not fit the scenario it goes with (a UAV index, a
    /// number of target positions).
    Mismatch {
        /// Which value.
        field: &'static str,
        /// Value found.
        value: usize,
        /// What the scenario has: the count, or the bound an index stays below.
        expected: usize,
    },
    /// A UAV start slot of the reference's start grid falls outside the arena.
    StartSlotOutsideArena {
        /// Slot index.
        slot: usize,
        /// Its position, metres.
        position: [f32; 3],
    },
}

impl ConfigError {
    /// The offending field, where one field is to blame.
    pub fn field(&self) -> Option<&'static str> {
        match *self {
            Self::NotFinite { field, .. }
            | Self::NotPositive { field, .. }
            | Self::Negative { field, .. }
            | Self::TooLarge { field, .. }
            | Self::ArenaTooSmall { field, .. }
            | Self::Zero { field }
            | Self::OverCapacity { field, .. }
            | Self::Mismatch { field, .. } => Some(field),
            Self::UavsPerPlaneTooSmall { .. } => Some("uavs_per_plane"),
            Self::TooFewStartSlots { .. } => Some("num_uavs"),
            Self::StartSlotOutsideArena { .. } => None,
        }
    }
}

impl fmt::Display for ConfigError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::NotFinite { field, value } => write!(f, "{field} must be finite, got {value}"),
            Self::NotPositive { field, value } => {
                write!(f, "{field} must be greater than 0, got {value}")
            }
            Self::Negative { field, value } => {
                write!(f, "{field} must not be negative, got {value}")
            }
            Self::TooLarge { field, value, max } => {
                write!(f, "{field} must be at most {max} in magnitude, got {value}")
            }
            Self::ArenaTooSmall { field, value } => {
                write!(f, "{field} must be at least 2 m, got {value}")
            }
            Self::Zero { field } => write!(f, "{field} must be at least 1"),
            Self::OverCapacity {
                field,
                value,
                capacity,
            } => write!(f, "{field} = {value} exceeds the capacity of {capacity}"),
            Self::UavsPerPlaneTooSmall { value } => {
                write!(f, "uavs_per_plane must be at least 2, got {value}")
            }
            Self::TooFewStartSlots {
                slots,
                uavs,
                uavs_per_plane,
            } => write!(
                f,
                "num_uavs = {uavs} needs more start slots than the {slots} that uavs_per_plane = {uavs_per_plane} gives"
            ),
            Self::Mismatch {
                field,
                value,
                expected,
            } => write!(
                f,
                "{field} = {value} does not fit the scenario's {expected}"
            ),
            Self::StartSlotOutsideArena { slot, position } => write!(
                f,
                "UAV start slot {slot} at {position:?} m lies outside the arena: the start grid \
                 (a base box of length/10 x breadth/10 x height/2 in the +x, -y corner, planes \
                 down to 2 * mine_radar_range_m above its floor) does not fit; enlarge the arena \
                 or lower mine_radar_range_m"
            ),
        }
    }
}

impl core::error::Error for ConfigError {}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scenario::fidelity::{Fidelity, StartSlots};
    use crate::{MAX_ENTITIES, MAX_MINES};

    /// Odd sizes: slot 0's x, `L/2 - L/20 + floor(L/20)`, is 10.45 m for
    /// L = 21 m, past the arena's +x wall at `floor(L/2)` = 10 m.
    fn odd_arena(fidelity: Fidelity) -> Scenario {
        Scenario {
            length_m: 21.0,
            fidelity,
            ..Scenario::reference()
        }
    }

    #[test]
    fn start_slots_outside_the_arena_follow_the_fidelity() {
        let corrected = odd_arena(Fidelity::CORRECTED);
        assert!(
            matches!(
                corrected.validate(),
                Err(ConfigError::StartSlotOutsideArena { slot: 0, .. })
            ),
            "{:?}",
            corrected.validate()
        );
        let reference = odd_arena(Fidelity::REFERENCE);
        assert_eq!(reference.fidelity.start_slots, StartSlots::KeepOutside);
        reference.validate().unwrap();
        let mut world: crate::World = crate::World::seeded(reference, 3).unwrap();
        let g = crate::scenario::geometry::Geometry::new(&reference);
        let outside = |p: glam::Vec3| !(p.cmpge(g.lo).all() && p.cmple(g.hi).all());
        assert!(
            outside(world.uavs()[0].position),
            "the slot is kept outside"
        );
        world.step(&[0.0f32; 12]).unwrap();
        assert!(
            world.uavs().iter().all(|u| !outside(u.position)),
            "the first step's wall rule clamps it in"
        );
    }

    #[test]
    fn presets_are_valid() {
        assert_eq!(Scenario::reference().validate(), Ok(()));
        assert_eq!(Scenario::paper().validate(), Ok(()));
        assert_eq!(Scenario::paper().with_counts(16, 16, 16).validate(), Ok(()));
        assert_eq!(Scenario::paper_mission().validate(), Ok(()));
    }

    #[test]
    fn battery_fields_are_named() {
        let mut s = Scenario::paper_mission();
        let Some(b) = s.rules.battery.as_mut() else {
            panic!("the paper mission has a battery")
        };
        b.capacity_j = 0.0;
        assert!(matches!(
            s.validate(),
            Err(ConfigError::NotPositive {
                field: "rules.battery.capacity_j",
                ..
            })
        ));
        let mut s = Scenario::paper_mission();
        s.rules.battery = Some(crate::Battery {
            capacity_j: 1.0,
            hover_power_w: f32::NAN,
        });
        assert!(matches!(
            s.validate(),
            Err(ConfigError::NotFinite {
                field: "rules.battery.hover_power_w",
                ..
            })
        ));
    }

    #[test]
    fn paper_lengths_are_ten_times_the_reference() {
        let r = Scenario::reference();
        let p = Scenario::paper();
        let pairs = [
            (r.length_m, p.length_m),
            (r.breadth_m, p.breadth_m),
            (r.height_m, p.height_m),
            (r.detection_range_m, p.detection_range_m),
            (r.destruction_range_m, p.destruction_range_m),
            (r.mine_radar_range_m, p.mine_radar_range_m),
            (r.target_height_m, p.target_height_m),
            (r.target_footprint_m, p.target_footprint_m),
            (r.target_clearance_m, p.target_clearance_m),
            (r.body_radius_m, p.body_radius_m),
            (r.contact_push_m, p.contact_push_m),
            (r.max_speed_mps, p.max_speed_mps),
            (r.max_accel_mps2, p.max_accel_mps2),
        ];
        for (a, b) in pairs {
            assert_eq!(a * 10.0, b);
        }
    }

    #[test]
    fn errors_name_the_field() {
        let mut s = Scenario::paper();
        s.detection_range_m = f32::NAN;
        assert!(matches!(
            s.validate(),
            Err(ConfigError::NotFinite {
                field: "detection_range_m",
                ..
            })
        ));
        let mut s = Scenario::paper();
        s.max_speed_mps = 0.0;
        assert!(matches!(
            s.validate(),
            Err(ConfigError::NotPositive {
                field: "max_speed_mps",
                ..
            })
        ));
        let mut s = Scenario::paper();
        s.contact_push_m = -1.0;
        assert!(matches!(
            s.validate(),
            Err(ConfigError::Negative {
                field: "contact_push_m",
                ..
            })
        ));
        let mut s = Scenario::paper();
        s.height_m = 1.5;
        assert!(matches!(
            s.validate(),
            Err(ConfigError::ArenaTooSmall {
                field: "height_m",
                ..
            })
        ));
        assert_eq!(
            Scenario::paper().with_counts(0, 4, 4).validate(),
            Err(ConfigError::Zero { field: "num_uavs" })
        );
        assert_eq!(
            Scenario::paper().with_counts(4, 4, 0).validate(),
            Err(ConfigError::Zero {
                field: "num_targets"
            })
        );
        assert_eq!(Scenario::paper().with_counts(4, 0, 4).validate(), Ok(()));
        assert_eq!(
            Scenario::paper()
                .with_counts(4, MAX_ENTITIES + 1, 4)
                .validate(),
            Err(ConfigError::OverCapacity {
                field: "num_mines",
                value: MAX_ENTITIES + 1,
                capacity: MAX_ENTITIES
            })
        );
        // Valid, but more than a mission of the default capacities holds.
        let big = Scenario::paper().with_counts(4, MAX_MINES + 1, 4);
        assert_eq!(big.validate(), Ok(()));
        assert_eq!(
            big.check_capacity(4, MAX_MINES, 4),
            Err(ConfigError::OverCapacity {
                field: "num_mines",
                value: MAX_MINES + 1,
                capacity: MAX_MINES
            })
        );
        assert_eq!(big.check_capacity(4, MAX_MINES + 1, 4), Ok(()));
        assert_eq!(
            <crate::World>::seeded(big, 1).unwrap_err(),
            crate::WorldError::Config(ConfigError::OverCapacity {
                field: "num_mines",
                value: MAX_MINES + 1,
                capacity: MAX_MINES
            })
        );
        let mut s = Scenario::paper().with_counts(5, 4, 4);
        s.uavs_per_plane = 3; // one slot per plane, two planes
        assert_eq!(
            s.validate(),
            Err(ConfigError::TooFewStartSlots {
                slots: 2,
                uavs: 5,
                uavs_per_plane: 3
            })
        );
        let mut s = Scenario::paper();
        s.reward_weights.time = f32::INFINITY;
        assert!(matches!(
            s.validate(),
            Err(ConfigError::NotFinite {
                field: "reward_weights.time",
                ..
            })
        ));
        // Bounded, so that no step's reward overflows f32: at the bound it is
        // valid, just beyond it (either sign) refused by name.
        s.reward_weights.time = -MAX_REWARD_WEIGHT;
        s.reward_weights.home = MAX_REWARD_WEIGHT;
        assert_eq!(s.validate(), Ok(()));
        s.reward_weights.home = 1.000_001e6;
        assert!(matches!(
            s.validate(),
            Err(ConfigError::TooLarge {
                field: "reward_weights.home",
                ..
            })
        ));
    }
}
