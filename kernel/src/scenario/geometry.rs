//! Derived geometry of a validated scenario: arena box, ground, start slots,
//! squared contact thresholds and observation normalizers. Computed once per world.

use glam::Vec3;
use heapless::Vec;

use crate::MAX_UAVS;
use crate::scenario::Scenario;

/// Python's `x // 2` for floats; exact, since halving is exact in binary.
fn floor_half(x: f64) -> f64 {
    libm::floor(x / 2.0)
}

/// numpy's `linspace(start, stop, num)`: `start + i * step`, last point exactly `stop`.
fn linspace(start: f64, stop: f64, num: usize, i: usize) -> f64 {
    if num <= 1 {
        return start;
    }
    if i == num - 1 {
        return stop;
    }
    let step = (stop - start) / (num - 1) as f64;
    i as f64 * step + start
}

/// Geometry derived from a [`Scenario`].
#[derive(Clone, Debug, PartialEq)]
pub struct Geometry {
    /// Lower corner of the arena box, metres: `floor(-size/2)` per axis.
    pub lo: Vec3,
    /// Upper corner of the arena box, metres: `floor(size/2)` per axis.
    pub hi: Vec3,
    /// Height of the ground (the arena floor), metres.
    pub ground_z: f32,
    /// Height of target box centres, metres: ground plus half the target height.
    pub target_centre_z: f32,
    /// Observation normalizers `floor(size/2)` for x, y, z, metres.
    pub half_extent: Vec3,
    /// UAV start positions, metres, one per UAV.
    pub start_slots: Vec<Vec3, MAX_UAVS>,
    /// `(mine_radar_range + body_radius)^2`, m^2: a UAV body inside a mine's radar.
    pub mine_hit_d2: f32,
    /// `(2 * body_radius)^2`, m^2: two UAV bodies touching.
    pub contact_d2: f32,
    /// `(detection_range + body_radius)^2`, m^2: a mine body inside a UAV's detection sphere.
    pub detect_d2: f32,
    /// `destruction_range^2`, m^2.
    pub destroy_r2: f32,
    /// Squared bounding-sphere reach of the anisotropic target test, m^2.
    pub target_bound_d2: f32,
    /// Half the target footprint, metres.
    pub target_half_footprint: f32,
    /// Half the target height, metres.
    pub target_half_height: f32,
}

impl Geometry {
    /// Derives the geometry. The scenario must be valid ([`Scenario::validate`]).
    pub fn new(s: &Scenario) -> Self {
        let (l, b, h) = (s.length_m as f64, s.breadth_m as f64, s.height_m as f64);
        let lo = Vec3::new(
            floor_half(-l) as f32,
            floor_half(-b) as f32,
            floor_half(-h) as f32,
        );
        let hi = Vec3::new(
            floor_half(l) as f32,
            floor_half(b) as f32,
            floor_half(h) as f32,
        );
        let ground_z = lo.z;
        let target_centre_z = (ground_z as f64 + s.target_height_m as f64 / 2.0) as f32;

        let radius = s.body_radius_m;
        let sq = |r: f32| r * r;
        let bound_reach = s.destruction_range_m as f64
            + libm::sqrt(3.0) / 2.0 * s.target_footprint_m.max(s.target_height_m) as f64;
        Self {
            lo,
            hi,
            ground_z,
            target_centre_z,
            half_extent: hi,
            start_slots: start_slots(s),
            mine_hit_d2: sq(s.mine_radar_range_m + radius),
            contact_d2: sq(radius + radius),
            detect_d2: sq(s.detection_range_m + radius),
            destroy_r2: sq(s.destruction_range_m),
            target_bound_d2: (bound_reach * bound_reach) as f32,
            target_half_footprint: s.target_footprint_m * 0.5,
            target_half_height: s.target_height_m * 0.5,
        }
    }

    /// Whether a ground point (x, y), metres, lies inside the arena's footprint.
    pub fn contains_ground_point(&self, x: f32, y: f32) -> bool {
        x >= self.lo.x && x <= self.hi.x && y >= self.lo.y && y <= self.hi.y
    }
}

/// The reference's start grid: a base box in the (+x, -y) corner of the arena,
/// `floor(uavs_per_plane/2)` positions along x and y, planes from the base's top
/// downwards; enumerated plane, then x, then y, and the first `num_uavs` taken.
fn start_slots(s: &Scenario) -> Vec<Vec3, MAX_UAVS> {
    let (l, b, h) = (s.length_m as f64, s.breadth_m as f64, s.height_m as f64);
    let centre = (l / 2.0 - l / 20.0, -b / 2.0 + b / 20.0, -h / 2.0 + h / 4.0);
    let half = (
        floor_half(l / 10.0),
        floor_half(b / 10.0),
        floor_half(h / 2.0),
    );
    let (x_hi, x_lo) = (centre.0 + half.0, centre.0 - half.0);
    let (y_hi, y_lo) = (centre.1 + half.1, centre.1 - half.1);
    let (z_hi, z_lo) = (centre.2 + half.2, centre.2 - half.2);
    let z_last = z_lo + 2.0 * s.mine_radar_range_m as f64;
    let per_axis = s.uavs_per_plane / 2;
    let planes = s.num_uavs.div_ceil(s.uavs_per_plane);

    let mut slots = Vec::new();
    'fill: for plane in 0..planes {
        let z = linspace(z_hi, z_last, planes, plane);
        for ix in 0..per_axis {
            let x = linspace(x_hi, x_lo, per_axis, ix);
            for iy in 0..per_axis {
                let y = linspace(y_hi, y_lo, per_axis, iy);
                if slots.len() == s.num_uavs {
                    break 'fill;
                }
                // Capacity is MAX_UAVS >= num_uavs: validated.
                let _ = slots.push(Vec3::new(x as f32, y as f32, z as f32));
            }
        }
    }
    slots
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reference_start_slots_match_the_reference() {
        let g = Geometry::new(&Scenario::reference().with_counts(6, 4, 8));
        let want = [
            (50.0, -40.0, -0.5),
            (50.0, -50.0, -0.5),
            (40.0, -40.0, -0.5),
            (40.0, -50.0, -0.5),
            (50.0, -40.0, -14.5),
            (50.0, -50.0, -14.5),
        ];
        assert_eq!(g.start_slots.len(), 6);
        for (slot, (x, y, z)) in g.start_slots.iter().zip(want) {
            assert_eq!(*slot, Vec3::new(x, y, z));
        }
    }

    #[test]
    fn odd_arena_is_floor_halved() {
        let mut s = Scenario::reference();
        s.length_m = 101.0;
        let g = Geometry::new(&s);
        assert_eq!((g.lo.x, g.hi.x), (-51.0, 50.0));
        assert_eq!((g.lo.z, g.hi.z, g.ground_z), (-25.0, 25.0, -25.0));
        assert_eq!(g.target_centre_z, -23.0);
    }

    #[test]
    fn linspace_matches_numpy() {
        assert_eq!(linspace(-0.5, -14.5, 1, 0), -0.5);
        assert_eq!(linspace(-0.5, -14.5, 2, 1), -14.5);
        assert_eq!(linspace(0.0, 1.0, 3, 1), 0.5);
    }
}
