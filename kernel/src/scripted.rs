//! A scripted baseline pilot acting on a UAV's [`LocalView`] alone: the bar
//! learned policies must beat, and an example of on-board use.
//!
//! - **Target choice**: greedy assignment over the known live targets and the
//!   live UAVs as last heard (closest pair first, one UAV per target, ties by
//!   index); a UAV left over takes its nearest target. Every UAV computes the
//!   same assignment from its own view, which deconflicts them without talk.
//! - **Altitude**: cruise at `ground + mine radar reach + margin`, above every
//!   mine's radar, when a target can still be destroyed from there; otherwise
//!   half the destruction range above the target tops.
//! - **Mine avoidance**: a known live mine closer than its radar reach plus the
//!   margin plus one step of travel pushes the desired velocity away from it
//!   and upwards; under [`ThreatModel::Cylinder`] the distance is horizontal
//!   and the push too (climbing does not help).
//! - **Going home** ([`Homecoming::ReturnToBase`]): once the view knows every
//!   target fallen, the goal is the base box's centre at cruise altitude
//!   (inside the box), where the UAV lands.
//! - **Control**: per axis, the fastest speed that can still brake before the
//!   goal under the trapezoidal update, tracked with a bounded acceleration
//!   command in [-1, 1].

use glam::Vec3;

use crate::comm::message::KnownMine;
use crate::comm::view::LocalView;
use crate::scenario::Scenario;
use crate::scenario::geometry::Geometry;
use crate::scenario::rules::{Homecoming, ThreatModel};

/// The baseline pilot's parameters, derived from a scenario.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ScriptedPilot {
    ground_z: f32,
    cruise_z: f32,
    /// Distance from a mine at which a UAV body dies, metres.
    mine_reach: f32,
    /// Extra clearance kept from known mines, metres.
    margin: f32,
    max_speed: f32,
    max_accel: f32,
    dt: f32,
    threat: ThreatModel,
    /// Where to go once every target is down, when UAVs must come home.
    home: Option<Vec3>,
}

impl ScriptedPilot {
    /// A pilot for `scenario` (valid), keeping `margin_m` metres more than the
    /// mine radar reach from known mines.
    pub fn new(scenario: &Scenario, margin_m: f32) -> Self {
        let g = Geometry::new(scenario);
        let mine_reach = scenario.mine_reach_m();
        let top = g.ground_z + scenario.target_height_m;
        let safe = g.ground_z + mine_reach + margin_m;
        // Directly above a target, the destruction sphere reaches about
        // destruction_range above its top; keep a quarter of it in reserve.
        let kill_ceiling = top + 0.75 * scenario.destruction_range_m;
        let cruise_z = if safe <= kill_ceiling {
            safe.max(g.target_centre_z)
        } else {
            top + 0.5 * scenario.destruction_range_m
        };
        let cruise_z = cruise_z.min(g.hi.z);
        let home = Vec3::new(
            g.base_centre.x,
            g.base_centre.y,
            cruise_z.clamp(g.base_lo.z, g.base_hi.z),
        );
        Self {
            ground_z: g.ground_z,
            cruise_z,
            mine_reach,
            margin: margin_m,
            max_speed: scenario.max_speed_mps,
            max_accel: scenario.max_accel_mps2,
            dt: scenario.dt_s,
            threat: scenario.rules.threat,
            home: (scenario.rules.homecoming == Homecoming::ReturnToBase).then_some(home),
        }
    }

    /// The default pilot: a margin of one body radius plus a tenth of the radar range.
    pub fn for_scenario(scenario: &Scenario) -> Self {
        Self::new(
            scenario,
            scenario.body_radius_m + 0.1 * scenario.mine_radar_range_m,
        )
    }

    /// Cruise altitude, metres.
    pub fn cruise_altitude(&self) -> f32 {
        self.cruise_z
    }

    /// The target this UAV goes for, if any target is known live.
    pub fn choose_target<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        &self,
        view: &LocalView<UAVS, MINES, TARGETS>,
    ) -> Option<usize> {
        let targets = view.target_centres();
        let live_target = |k: usize| !view.targets_destroyed().contains(k);
        let me = view.uav();
        let position = |j: usize| {
            if j == me {
                view.own().position
            } else {
                view.teammates()[j].position
            }
        };
        let live_uav = |j: usize| {
            if j == me {
                view.own().is_flying()
            } else {
                view.teammates()[j].status == crate::UavStatus::Operational
            }
        };
        let n = view.teammates().len();
        let mut uav_taken = [false; UAVS];
        let mut target_taken = [false; TARGETS];
        // Greedy assignment: repeatedly take the closest free (UAV, target) pair.
        loop {
            let mut best: Option<(f32, usize, usize)> = None;
            for j in (0..n).filter(|&j| live_uav(j) && !uav_taken[j]) {
                for k in (0..targets.len()).filter(|&k| live_target(k) && !target_taken[k]) {
                    let d = horizontal_distance2(position(j), targets[k]);
                    if best.is_none_or(|(b, _, _)| d < b) {
                        best = Some((d, j, k));
                    }
                }
            }
            let (_, j, k) = best?;
            if j == me {
                return Some(k);
            }
            uav_taken[j] = true;
            target_taken[k] = true;
            if !(0..targets.len()).any(|k| live_target(k) && !target_taken[k]) {
                break;
            }
        }
        // More UAVs than targets: the nearest live target.
        let p = view.own().position;
        (0..targets.len())
            .filter(|&k| live_target(k))
            .min_by(|&a, &b| {
                horizontal_distance2(p, targets[a]).total_cmp(&horizontal_distance2(p, targets[b]))
            })
    }

    /// The velocity, m/s along one axis, to hold after this step so that the
    /// UAV can still stop at a goal `d` metres away (signed) while moving at `v`.
    ///
    /// Under the simulator's trapezoidal update the step covers `(v + w)/2 dt`
    /// and stopping from `w` then takes `w^2/2a + w dt/2`; the largest `w` with
    /// both within `d` solves `w^2/2a + w dt + v dt/2 = d`.
    fn approach_velocity(&self, d: f32, v: f32) -> f32 {
        let (a, dt) = (self.max_accel, self.dt);
        let sign = if d < 0.0 { -1.0 } else { 1.0 };
        let towards = v * sign;
        let rest = libm::fabsf(d) - towards * dt / 2.0;
        let disc = dt * dt + 2.0 * rest / a;
        let w = if disc < 0.0 {
            -self.max_speed
        } else {
            a * (libm::sqrtf(disc) - dt)
        };
        sign * w.clamp(-self.max_speed, self.max_speed)
    }

    /// Normalized acceleration command in [-1, 1]^3 for this view's UAV.
    pub fn act<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        &self,
        view: &LocalView<UAVS, MINES, TARGETS>,
    ) -> [f32; 3] {
        let own = view.own();
        if !own.is_flying() {
            return [0.0; 3];
        }
        let p = own.position;
        let goal = match self.choose_target(view) {
            Some(k) => {
                let c = view.target_centres()[k];
                Vec3::new(c.x, c.y, self.cruise_z)
            }
            None => match self.home {
                Some(home) => home,
                None => Vec3::new(p.x, p.y, self.cruise_z),
            },
        };
        let mut desired = Vec3::ZERO;
        for axis in 0..3 {
            desired[axis] = self.approach_velocity(goal[axis] - p[axis], own.velocity[axis]);
        }
        // Known live mines: steer away, and climb, when too close.
        let keep_out = self.mine_reach + self.margin + self.max_speed * self.dt;
        for m in view.mines() {
            if let KnownMine::Found([x, y]) = *m {
                let away = self.threat.offset(p, Vec3::new(x, y, self.ground_z));
                let d = away.length();
                if d < keep_out && d > 0.0 {
                    let strength = (keep_out - d) / keep_out;
                    desired += away * (self.max_speed * 2.0 * strength / d);
                    if self.threat.escaped_by_climbing() {
                        desired.z = desired.z.max(self.max_speed * strength);
                    }
                }
            }
        }
        let mut cmd = [0.0; 3];
        for (axis, c) in cmd.iter_mut().enumerate() {
            let dv = desired[axis].clamp(-self.max_speed, self.max_speed) - own.velocity[axis];
            *c = (dv / (self.max_accel * self.dt)).clamp(-1.0, 1.0);
        }
        cmd
    }
}

fn horizontal_distance2(a: Vec3, b: Vec3) -> f32 {
    let (dx, dy) = (a.x - b.x, a.y - b.y);
    dx * dx + dy * dy
}
