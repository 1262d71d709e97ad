//! Derived geometry of a validated scenario: arena box, ground, start slots,
//! squared contact thresholds and observation normalizers. Computed once per world.

use glam::Vec3;

use crate::observe::{MissionFrame, Scale};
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
    /// The start grid (UAV start positions): [`Geometry::start_slots`].
    start: StartGrid,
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
    /// Lower corner of the base box, metres: the box the start grid fills,
    /// `length/10 x breadth/10 x height/2` in the (+x, -y) corner, on the ground.
    pub base_lo: Vec3,
    /// Upper corner of the base box, metres.
    pub base_hi: Vec3,
    /// Centre of the base box, metres: observations give positions relative to it.
    pub base_centre: Vec3,
    /// Length of the arena's diagonal, metres: the home term's scale.
    pub diagonal_m: f32,
}

impl Geometry {
    /// The observation normalizers of a validated scenario and this, its
    /// geometry (here, not in `observe`, so that the observation layout does
    /// not depend on the scenario that sizes it).
    pub(crate) fn observation_scale(&self, s: &Scenario) -> Scale {
        Scale {
            half_extent: self.half_extent,
            max_speed: s.max_speed_mps,
            mission: s.rules.extends_observation().then(|| MissionFrame {
                base_centre: self.base_centre,
                capacity_j: s.rules.battery.map_or(f32::INFINITY, |b| b.capacity_j),
            }),
        }
    }

    /// Nothing derived yet: the geometry of a world that a [`crate::MissionSlot`]
    /// holds before its first mission.
    pub(crate) const UNSET: Self = Self {
        lo: Vec3::ZERO,
        hi: Vec3::ZERO,
        ground_z: 0.0,
        target_centre_z: 0.0,
        half_extent: Vec3::ZERO,
        start: StartGrid::EMPTY,
        mine_hit_d2: 0.0,
        contact_d2: 0.0,
        detect_d2: 0.0,
        destroy_r2: 0.0,
        target_bound_d2: 0.0,
        target_half_footprint: 0.0,
        target_half_height: 0.0,
        base_lo: Vec3::ZERO,
        base_hi: Vec3::ZERO,
        base_centre: Vec3::ZERO,
        diagonal_m: 0.0,
    };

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

        let (base_centre, base_half) = base_box(s);
        let size = hi - lo;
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
            start: StartGrid::new(s),
            mine_hit_d2: sq(s.mine_reach_m()),
            contact_d2: sq(radius + radius),
            detect_d2: sq(s.detection_range_m + radius),
            destroy_r2: sq(s.destruction_range_m),
            target_bound_d2: (bound_reach * bound_reach) as f32,
            target_half_footprint: s.target_footprint_m * 0.5,
            target_half_height: s.target_height_m * 0.5,
            base_lo: base_centre.offset(base_half, -1.0),
            base_hi: base_centre.offset(base_half, 1.0),
            base_centre: base_centre.offset(base_half, 0.0),
            diagonal_m: libm::sqrtf(size.x * size.x + size.y * size.y + size.z * size.z),
        }
    }

    /// UAV start positions, metres, one per UAV in UAV order (computed, not
    /// stored, so that a geometry's size does not grow with the fleet).
    pub fn start_slots(&self) -> impl ExactSizeIterator<Item = Vec3> + Clone + use<> {
        let grid = self.start;
        (0..grid.len()).map(move |j| grid.slot(j))
    }

    /// UAV `i`'s start position, metres; None past the last slot.
    pub fn start_slot(&self, i: usize) -> Option<Vec3> {
        (i < self.start.len()).then(|| self.start.slot(i))
    }

    /// Whether `p` (metres) lies inside the base box, walls included.
    pub fn in_base(&self, p: Vec3) -> bool {
        p.cmpge(self.base_lo).all() && p.cmple(self.base_hi).all()
    }

    /// Horizontal distance from the ground point (x, y) to the base box's
    /// footprint, metres (0 inside it).
    pub fn ground_distance_to_base(&self, x: f32, y: f32) -> f32 {
        let dx = (self.base_lo.x - x).max(x - self.base_hi.x).max(0.0);
        let dy = (self.base_lo.y - y).max(y - self.base_hi.y).max(0.0);
        libm::sqrtf(dx * dx + dy * dy)
    }

    /// Distance from `p` to the base box, metres (0 inside it).
    pub fn distance_to_base(&self, p: Vec3) -> f32 {
        let d = (self.base_lo - p).max(p - self.base_hi).max(Vec3::ZERO);
        libm::sqrtf(d.x * d.x + d.y * d.y + d.z * d.z)
    }

    /// Whether a ground point (x, y), metres, lies inside the arena's footprint.
    pub fn contains_ground_point(&self, x: f32, y: f32) -> bool {
        x >= self.lo.x && x <= self.hi.x && y >= self.lo.y && y <= self.hi.y
    }
}

/// The base box the start grid fills: centre and half extents, metres (f64,
/// as the grid computes them).
fn base_box(s: &Scenario) -> (Xyz, Xyz) {
    let (l, b, h) = (s.length_m as f64, s.breadth_m as f64, s.height_m as f64);
    let centre = Xyz {
        x: l / 2.0 - l / 20.0,
        y: -b / 2.0 + b / 20.0,
        z: -h / 2.0 + h / 4.0,
    };
    let half = Xyz {
        x: floor_half(l / 10.0),
        y: floor_half(b / 10.0),
        z: floor_half(h / 2.0),
    };
    (centre, half)
}

/// An f64 point (glam's f64 types are not enabled).
#[derive(Clone, Copy)]
struct Xyz {
    x: f64,
    y: f64,
    z: f64,
}

impl Xyz {
    fn offset(self, d: Xyz, sign: f64) -> Vec3 {
        Vec3::new(
            (self.x + sign * d.x) as f32,
            (self.y + sign * d.y) as f32,
            (self.z + sign * d.z) as f32,
        )
    }
}

/// The reference's start grid: a base box in the (+x, -y) corner of the arena,
/// `floor(uavs_per_plane/2)` positions along x and y, planes from the base's top
/// downwards; enumerated plane, then x, then y, and the first `num_uavs` taken.
#[derive(Clone, Copy, Debug, PartialEq)]
struct StartGrid {
    x: (f64, f64),
    y: (f64, f64),
    z: (f64, f64),
    per_axis: usize,
    planes: usize,
    count: usize,
}

impl StartGrid {
    const EMPTY: Self = Self {
        x: (0.0, 0.0),
        y: (0.0, 0.0),
        z: (0.0, 0.0),
        per_axis: 0,
        planes: 0,
        count: 0,
    };

    fn new(s: &Scenario) -> Self {
        let (centre, half) = base_box(s);
        let z_lo = centre.z - half.z;
        Self {
            x: (centre.x + half.x, centre.x - half.x),
            y: (centre.y + half.y, centre.y - half.y),
            z: (centre.z + half.z, z_lo + 2.0 * s.mine_radar_range_m as f64),
            per_axis: s.uavs_per_plane / 2,
            planes: s.num_uavs.div_ceil(s.uavs_per_plane.max(1)),
            count: s.num_uavs,
        }
    }

    /// Slots: `num_uavs`, or fewer when the planes cannot hold them (a
    /// scenario the validation refuses).
    fn len(&self) -> usize {
        self.count.min(self.planes * self.per_axis * self.per_axis)
    }

    /// Slot `j` (< `len`): plane `j / per_axis^2`, then x, then y.
    fn slot(&self, j: usize) -> Vec3 {
        let n = self.per_axis;
        let (plane, ix, iy) = (j / (n * n), j / n % n, j % n);
        let x = linspace(self.x.0, self.x.1, n, ix);
        let y = linspace(self.y.0, self.y.1, n, iy);
        let z = linspace(self.z.0, self.z.1, self.planes, plane);
        Vec3::new(x as f32, y as f32, z as f32)
    }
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
        assert_eq!(g.start_slots().len(), 6);
        for (slot, (x, y, z)) in g.start_slots().zip(want) {
            assert_eq!(slot, Vec3::new(x, y, z));
        }
        assert_eq!(g.start_slot(5), Some(Vec3::new(50.0, -50.0, -14.5)));
        assert_eq!(g.start_slot(6), None);
    }

    #[test]
    fn the_start_grid_lies_in_the_base_box() {
        for s in [
            Scenario::reference().with_counts(6, 4, 8),
            Scenario::paper().with_counts(16, 4, 4),
        ] {
            let g = Geometry::new(&s);
            assert!(g.start_slots().all(|p| g.in_base(p)));
            assert_eq!(g.distance_to_base(g.base_centre), 0.0);
            assert_eq!(
                g.ground_distance_to_base(g.base_lo.x - 3.0, g.base_lo.y - 4.0),
                5.0
            );
        }
        let g = Geometry::new(&Scenario::paper());
        assert_eq!(g.base_lo, Vec3::new(400.0, -500.0, -250.0));
        assert_eq!(g.base_hi, Vec3::new(500.0, -400.0, 0.0));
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
