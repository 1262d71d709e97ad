//! Where the targets and mines lie: explicit points, or drawn from a seed.

use core::fmt;

use heapless::Vec;
use rand_core::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::MAX_ENTITIES;
use crate::scenario::Scenario;
use crate::scenario::geometry::Geometry;

/// Ground positions (x, y), metres, of every target and mine of an episode.
///
/// A layout holds up to [`MAX_ENTITIES`] of each, whatever the capacities of
/// the world it lays out (1 KB): it lives only while a world resets.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Layout {
    /// Target ground points, in target index order.
    pub targets: Vec<[f32; 2], MAX_ENTITIES>,
    /// Mine ground points, in mine index order.
    pub mines: Vec<[f32; 2], MAX_ENTITIES>,
}

/// Kind of entity a layout error refers to.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Entity {
    /// A ground target.
    Target,
    /// A mine.
    Mine,
}

impl fmt::Display for Entity {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::Target => "target",
            Self::Mine => "mine",
        })
    }
}

/// A layout that does not fit its scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum LayoutError {
    /// More points than a layout holds ([`MAX_ENTITIES`] of each).
    OverCapacity {
        /// Which entity.
        entity: Entity,
        /// Points given.
        count: usize,
        /// Capacity compiled into the kernel.
        capacity: usize,
    },
    /// The number of points differs from the scenario's count.
    WrongCount {
        /// Which entity.
        entity: Entity,
        /// The scenario's count.
        expected: usize,
        /// Points in the layout.
        got: usize,
    },
    /// A coordinate is NaN or infinite.
    NotFinite {
        /// Which entity.
        entity: Entity,
        /// Its index.
        index: usize,
    },
    /// A point lies outside the arena's footprint.
    OutsideArena {
        /// Which entity.
        entity: Entity,
        /// Its index.
        index: usize,
        /// Its x, metres.
        x: f32,
        /// Its y, metres.
        y: f32,
    },
    /// Under a threat that keeps the base clear
    /// ([`ThreatModel::keeps_base_clear`](crate::ThreatModel::keeps_base_clear): the cylinder) a mine's reach
    /// covers part of the base box, where the UAVs start and land.
    MineReachesBase {
        /// The mine's index.
        index: usize,
        /// Its horizontal distance to the base box, metres.
        distance_m: f32,
        /// The least distance: the threat's reach of [`Scenario::mine_reach_m`]
        /// at the base box's top, metres.
        least_m: f32,
    },
    /// A seeded draw could not place every mine clear of the targets.
    MinesDoNotFit {
        /// Mines placed before the attempts ran out.
        placed: usize,
        /// Mines required.
        required: usize,
        /// Candidates drawn.
        attempts: u32,
    },
}

impl fmt::Display for LayoutError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Self::OverCapacity {
                entity,
                count,
                capacity,
            } => write!(
                f,
                "{count} {entity}s exceed a layout's capacity of {capacity}"
            ),
            Self::WrongCount {
                entity,
                expected,
                got,
            } => write!(
                f,
                "the scenario has {expected} {entity}s but the layout gives {got}"
            ),
            Self::NotFinite { entity, index } => {
                write!(f, "{entity} {index} has a non-finite coordinate")
            }
            Self::OutsideArena {
                entity,
                index,
                x,
                y,
            } => {
                write!(f, "{entity} {index} at ({x}, {y}) m lies outside the arena")
            }
            Self::MineReachesBase {
                index,
                distance_m,
                least_m,
            } => write!(
                f,
                "mine {index} lies {distance_m} m from the base box; a cylinder threat needs at \
                 least {least_m} m (the threat's reach, mine_radar_range_m + body_radius_m, at the \
                 base box's top)"
            ),
            Self::MinesDoNotFit {
                placed,
                required,
                attempts,
            } => write!(
                f,
                "placed only {placed} of {required} mines clear of the targets in {attempts} draws: \
                 enlarge the arena, or lower num_mines, mine_radar_range_m or target_clearance_m"
            ),
        }
    }
}

impl core::error::Error for LayoutError {}

/// How far a mine reaches horizontally at the top of the base box, metres:
/// what keeps a UAV taking off or landing there out of it.
fn reach_over_base(s: &Scenario, g: &Geometry) -> f32 {
    s.rules
        .threat
        .horizontal_reach(s.mine_reach_m(), g.base_hi.z - g.ground_z)
}

impl Layout {
    /// A layout from explicit ground points, metres.
    pub fn from_points(targets: &[[f32; 2]], mines: &[[f32; 2]]) -> Result<Self, LayoutError> {
        let over = |entity, count, capacity| LayoutError::OverCapacity {
            entity,
            count,
            capacity,
        };
        Ok(Self {
            targets: Vec::from_slice(targets)
                .map_err(|_| over(Entity::Target, targets.len(), MAX_ENTITIES))?,
            mines: Vec::from_slice(mines)
                .map_err(|_| over(Entity::Mine, mines.len(), MAX_ENTITIES))?,
        })
    }

    /// Draws a layout from `seed` (xoshiro256++): targets uniformly over the
    /// arena floor, then mines by rejection, each at least
    /// `mine_radar_range + target_clearance` from every target, with at most
    /// `layout_attempts_per_mine * num_mines` candidates in all. Under
    /// a threat that keeps the base clear ([`ThreatModel::keeps_base_clear`](crate::ThreatModel::keeps_base_clear))
    /// a candidate must also lie at least
    /// `mine_radar_range + body_radius + target_clearance` from the base box
    /// (horizontally), so that no mine reaches the base.
    /// The scenario must be valid.
    pub fn seeded(scenario: &Scenario, seed: u64) -> Result<Self, LayoutError> {
        let geometry = Geometry::new(scenario);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
        let mut draw = |lo: f32, hi: f32| {
            // 24 random bits: a uniform f32 in [0, 1).
            let u = (rng.next_u64() >> 40) as f32 * (1.0 / 16_777_216.0);
            lo + (hi - lo) * u
        };
        let (lo, hi) = (geometry.lo, geometry.hi);
        let mut layout = Self::default();
        for _ in 0..scenario.num_targets.min(MAX_ENTITIES) {
            let x = draw(lo.x, hi.x);
            let y = draw(lo.y, hi.y);
            let _ = layout.targets.push([x, y]);
        }
        let clearance = scenario.mine_radar_range_m + scenario.target_clearance_m;
        let base_clearance = reach_over_base(scenario, &geometry) + scenario.target_clearance_m;
        let required = scenario.num_mines.min(MAX_ENTITIES);
        let budget = scenario
            .layout_attempts_per_mine
            .saturating_mul(required as u32);
        let mut attempts = 0;
        while layout.mines.len() < required {
            if attempts == budget {
                return Err(LayoutError::MinesDoNotFit {
                    placed: layout.mines.len(),
                    required,
                    attempts,
                });
            }
            attempts += 1;
            let x = draw(lo.x, hi.x);
            let y = draw(lo.y, hi.y);
            let clear = layout.targets.iter().all(|t| {
                let (dx, dy) = (x - t[0], y - t[1]);
                libm::sqrtf(dx * dx + dy * dy) >= clearance
            }) && (!scenario.rules.threat.keeps_base_clear()
                || geometry.ground_distance_to_base(x, y) >= base_clearance);
            if clear {
                let _ = layout.mines.push([x, y]);
            }
        }
        Ok(layout)
    }

    /// Checks one entity's ground points (x, y, metres): `expected` of them,
    /// each finite and on the arena's footprint. What a UAV that knows only
    /// the targets can check of them (`glide_pilot::OnboardUav::new`).
    pub fn check_points(
        entity: Entity,
        points: &[[f32; 2]],
        expected: usize,
        geometry: &Geometry,
    ) -> Result<(), LayoutError> {
        if points.len() != expected {
            return Err(LayoutError::WrongCount {
                entity,
                expected,
                got: points.len(),
            });
        }
        for (index, &[x, y]) in points.iter().enumerate() {
            if !(x.is_finite() && y.is_finite()) {
                return Err(LayoutError::NotFinite { entity, index });
            }
            if !geometry.contains_ground_point(x, y) {
                return Err(LayoutError::OutsideArena {
                    entity,
                    index,
                    x,
                    y,
                });
            }
        }
        Ok(())
    }

    /// Checks the layout against a scenario: counts, finiteness, inside the
    /// arena, and under a threat that keeps the base clear
    /// ([`ThreatModel::keeps_base_clear`](crate::ThreatModel::keeps_base_clear)) no mine reaching the base box.
    pub fn check(&self, scenario: &Scenario, geometry: &Geometry) -> Result<(), LayoutError> {
        let groups = [
            (Entity::Target, &self.targets[..], scenario.num_targets),
            (Entity::Mine, &self.mines[..], scenario.num_mines),
        ];
        for (entity, points, expected) in groups {
            Self::check_points(entity, points, expected, geometry)?;
        }
        if scenario.rules.threat.keeps_base_clear() {
            let least_m = reach_over_base(scenario, geometry);
            for (index, &[x, y]) in self.mines.iter().enumerate() {
                let distance_m = geometry.ground_distance_to_base(x, y);
                if distance_m < least_m {
                    return Err(LayoutError::MineReachesBase {
                        index,
                        distance_m,
                        least_m,
                    });
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn seeded_layouts_are_reproducible_valid_and_clear() {
        let s = Scenario::paper();
        let g = Geometry::new(&s);
        let a = Layout::seeded(&s, 7).unwrap();
        assert_eq!(a, Layout::seeded(&s, 7).unwrap());
        assert_ne!(a, Layout::seeded(&s, 8).unwrap());
        assert_eq!(a.check(&s, &g), Ok(()));
        for m in &a.mines {
            for t in &a.targets {
                let d = libm::sqrtf((m[0] - t[0]).powi(2) + (m[1] - t[1]).powi(2));
                assert!(d >= s.mine_radar_range_m + s.target_clearance_m);
            }
        }
    }

    #[test]
    fn crowded_mines_fail_with_a_clear_error() {
        let mut s = Scenario::reference().with_counts(4, 8, 8);
        s.mine_radar_range_m = 200.0;
        let err = Layout::seeded(&s, 1).unwrap_err();
        assert_eq!(
            err,
            LayoutError::MinesDoNotFit {
                placed: 0,
                required: 8,
                attempts: 8 * 64
            }
        );
    }

    #[test]
    fn check_names_the_problem() {
        let s = Scenario::reference().with_counts(4, 1, 1);
        let g = Geometry::new(&s);
        let ok = Layout::from_points(&[[0.0, 0.0]], &[[10.0, 10.0]]).unwrap();
        assert_eq!(ok.check(&s, &g), Ok(()));
        let l = Layout::from_points(&[[0.0, 0.0], [1.0, 1.0]], &[[10.0, 10.0]]).unwrap();
        assert_eq!(
            l.check(&s, &g),
            Err(LayoutError::WrongCount {
                entity: Entity::Target,
                expected: 1,
                got: 2
            })
        );
        let l = Layout::from_points(&[[0.0, 0.0]], &[[f32::NAN, 0.0]]).unwrap();
        assert_eq!(
            l.check(&s, &g),
            Err(LayoutError::NotFinite {
                entity: Entity::Mine,
                index: 0
            })
        );
        let l = Layout::from_points(&[[60.0, 0.0]], &[[0.0, 0.0]]).unwrap();
        assert!(matches!(
            l.check(&s, &g),
            Err(LayoutError::OutsideArena {
                entity: Entity::Target,
                index: 0,
                ..
            })
        ));
        assert!(matches!(
            Layout::from_points(&[[0.0; 2]; MAX_ENTITIES + 1], &[]),
            Err(LayoutError::OverCapacity { .. })
        ));
    }
}
