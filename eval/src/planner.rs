//! The planner baseline: what a user would fly instead of learning.
//!
//! Each UAV acts on its own D-GLIDE local view (what its learned actor would
//! see), with no learning:
//! - **Goal**: the scripted pilot's target (the same greedy assignment, so the
//!   fleet deconflicts without talking); once every target is known down, the
//!   base box (under return to base); otherwise hover.
//! - **Path**: the shortest path at cruise altitude on a grid over the arena
//!   (64 cells along the longer side, 8-connected, A* with the octile
//!   heuristic, replanned every step). A cell whose centre lies within a known
//!   live mine's reach at cruise altitude, plus a margin, costs 100 times its
//!   length, so paths go around known threats and a UAV caught inside one
//!   leaves it the shortest way. A target is reached from any cell within 80%
//!   of the destruction range of it (horizontally); home is any cell of the base
//!   box's footprint. The keep-out is the mine's reach at cruise altitude plus
//!   the scripted pilot's margin, half a step of travel and half a cell; where no
//!   mine reaches cruise altitude (a sphere threat below it, as in `paper`) every
//!   cell costs 1.
//! - **Passing side** (off unless [`Planner::with_side_shift`]): each known
//!   mine's keep-out is widened by a shift and moved that far to the right of
//!   the mine's line to the goal, so paths pass mines on their left unless a
//!   mine lies more than the shift to the left of the way. The plain planner
//!   picks the shorter side, and its choice flips where a mine lies on the
//!   straight line: a learner cloning it averages the two swerves there into
//!   none. With the shift the flip lies where flying straight passes the
//!   mine at the shift's distance.
//! - **Exploration rule**: never outrun the sensor. Unknown mines can be
//!   anywhere, and a UAV at height `h` above the ground sees mines within
//!   `sqrt((detection + body)^2 - h^2)` horizontally; its horizontal speed is
//!   capped so that one step plus braking (`v dt + v^2 / 2a`) stays inside
//!   that horizon less the keep-out (only where mines reach cruise altitude;
//!   elsewhere no unknown mine can hit it). At the scripted pilot's cruise altitude
//!   (which it holds) the cap is above the speed limit; higher up, as at take-off
//!   from the base, it slows the UAV until it has descended.
//! - **Control**: towards the farthest path cell in clear line of sight (no
//!   known threat on the straight line: where the path turns, or its end), at
//!   the speed that can still brake there (`sqrt(a d)`, capped), altitude held
//!   by a proportional command, each axis's change of velocity commanded with a
//!   bounded acceleration in [-1, 1].

use std::cmp::Reverse;
use std::collections::BinaryHeap;

use glide_kernel::comm::{KnownMine, LocalView};
use glide_kernel::scripted::ScriptedPilot;
use glide_kernel::{Geometry, Homecoming, Scenario, Vec3};

/// Cells along the arena's longer side.
const GRID: usize = 64;
/// Cost factor of a cell inside a known threat.
const THREAT_COST: f32 = 100.0;

/// `sqrt(x^2 + y^2)`, correctly rounded on every platform (unlike `hypot`).
fn len2(x: f32, y: f32) -> f32 {
    (x * x + y * y).sqrt()
}

/// The planner's parameters, derived from a scenario.
#[derive(Clone, Debug)]
pub struct Planner {
    pilot: ScriptedPilot,
    origin: [f32; 2],
    cell: f32,
    nx: usize,
    ny: usize,
    cruise_z: f32,
    /// Horizontal radius around a known live mine that paths avoid, metres.
    keep_out: f32,
    /// Horizontal distance from a target's centre from which it is destroyed, metres.
    goal_radius: f32,
    /// Height of the ground, metres.
    ground_z: f32,
    /// `detection_range + body_radius`, metres: how far a UAV sees mines.
    sees: f32,
    /// The base box's footprint (x0, y0, x1, y1), when UAVs must come home.
    home: Option<[f32; 4]>,
    max_speed: f32,
    max_accel: f32,
    dt: f32,
    /// How far each known mine's keep-out moves to the right of its line to
    /// the goal (and grows), metres; 0 = the shorter side.
    side_shift: f32,
}

/// Where a UAV is going.
#[derive(Clone, Copy, Debug)]
enum Goal {
    Target(Vec3),
    Home([f32; 4]),
}

impl Planner {
    /// A planner for `scenario` (valid).
    pub fn new(scenario: &Scenario) -> Self {
        let g = Geometry::new(scenario);
        let pilot = ScriptedPilot::for_scenario(scenario);
        let cruise_z = pilot.cruise_altitude();
        let reach_at_cruise = scenario
            .rules
            .threat
            .horizontal_reach(scenario.mine_reach_m(), cruise_z - g.ground_z);
        let size = g.hi - g.lo;
        let cell = size.x.max(size.y) / GRID as f32;
        // The scripted pilot's margin, and half a step of travel for momentum.
        let margin = scenario.body_radius_m
            + 0.1 * scenario.mine_radar_range_m
            + 0.5 * scenario.max_speed_mps * scenario.dt_s;
        let home = (scenario.rules.homecoming == Homecoming::ReturnToBase).then_some([
            g.base_lo.x,
            g.base_lo.y,
            g.base_hi.x,
            g.base_hi.y,
        ]);
        Self {
            pilot,
            origin: [g.lo.x, g.lo.y],
            cell,
            nx: (size.x / cell).ceil().max(1.0) as usize,
            ny: (size.y / cell).ceil().max(1.0) as usize,
            cruise_z,
            keep_out: if reach_at_cruise > 0.0 {
                reach_at_cruise + margin + 0.5 * cell
            } else {
                0.0
            },
            goal_radius: 0.8 * scenario.destruction_range_m,
            ground_z: g.ground_z,
            sees: scenario.detection_range_m + scenario.body_radius_m,
            home,
            max_speed: scenario.max_speed_mps,
            max_accel: scenario.max_accel_mps2,
            dt: scenario.dt_s,
            side_shift: 0.0,
        }
    }

    /// The same planner passing known mines on their left unless they lie
    /// more than `metres` (finite, >= 0) to the left of its way to the goal
    /// (module docs, "Passing side").
    pub fn with_side_shift(mut self, metres: f32) -> Self {
        debug_assert!(metres.is_finite() && metres >= 0.0);
        self.side_shift = metres;
        self
    }

    /// The point a goal's side rule faces: the target, or the base box's centre.
    fn goal_point(goal: Goal) -> [f32; 2] {
        match goal {
            Goal::Target(t) => [t.x, t.y],
            Goal::Home([x0, y0, x1, y1]) => [0.5 * (x0 + x1), 0.5 * (y0 + y1)],
        }
    }

    fn centre(&self, c: usize) -> [f32; 2] {
        let (ix, iy) = (c % self.nx, c / self.nx);
        [
            self.origin[0] + (ix as f32 + 0.5) * self.cell,
            self.origin[1] + (iy as f32 + 0.5) * self.cell,
        ]
    }

    fn cell_of(&self, x: f32, y: f32) -> usize {
        let ix = ((x - self.origin[0]) / self.cell)
            .floor()
            .clamp(0.0, (self.nx - 1) as f32);
        let iy = ((y - self.origin[1]) / self.cell)
            .floor()
            .clamp(0.0, (self.ny - 1) as f32);
        iy as usize * self.nx + ix as usize
    }

    fn is_goal(&self, c: usize, goal: Goal) -> bool {
        let [x, y] = self.centre(c);
        match goal {
            Goal::Target(t) => {
                let (dx, dy) = (x - t.x, y - t.y);
                dx * dx + dy * dy <= self.goal_radius * self.goal_radius
            }
            Goal::Home([x0, y0, x1, y1]) => x >= x0 && x <= x1 && y >= y0 && y <= y1,
        }
    }

    /// Each cell's cost factor: 1, or [`THREAT_COST`] inside a known live
    /// mine's keep-out (shifted to the right of the way to `goal` by the side
    /// shift, and widened by it).
    fn costs<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        &self,
        view: &LocalView<UAVS, MINES, TARGETS>,
        goal: Goal,
        mines_known: bool,
    ) -> Vec<f32> {
        let mut cost = vec![1.0f32; self.nx * self.ny];
        if self.keep_out <= 0.0 || !mines_known {
            return cost;
        }
        let [gx, gy] = Self::goal_point(goal);
        for m in view.mines() {
            if let KnownMine::Found([mx, my]) = *m {
                // The right of the line from the mine to the goal (none on it).
                let (wx, wy) = (gx - mx, gy - my);
                let w = len2(wx, wy);
                let (rx, ry) = if w > 0.0 {
                    (wy / w, -wx / w)
                } else {
                    (0.0, 0.0)
                };
                // The keep-out swept from the mine twice the shift to its right.
                let (sx, sy) = (2.0 * self.side_shift * rx, 2.0 * self.side_shift * ry);
                let sweep = sx * sx + sy * sy;
                for (c, k) in cost.iter_mut().enumerate() {
                    let [x, y] = self.centre(c);
                    let (dx, dy) = (x - mx, y - my);
                    // The nearest point of the segment from the mine to mine + sweep.
                    let t = if sweep > 0.0 {
                        ((dx * sx + dy * sy) / sweep).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let (ex, ey) = (dx - t * sx, dy - t * sy);
                    if ex * ex + ey * ey <= self.keep_out * self.keep_out {
                        *k = THREAT_COST;
                    }
                }
            }
        }
        cost
    }

    /// The cells from `start` to the nearest goal cell (A*), start included.
    fn path(&self, start: usize, goal: Goal, cost: &[f32]) -> Vec<usize> {
        let n = self.nx * self.ny;
        let goals: Vec<usize> = (0..n).filter(|&c| self.is_goal(c, goal)).collect();
        if goals.is_empty() {
            return vec![start];
        }
        let h = |c: usize| {
            let (cx, cy) = ((c % self.nx) as f32, (c / self.nx) as f32);
            goals
                .iter()
                .map(|&g| {
                    let dx = (cx - (g % self.nx) as f32).abs();
                    let dy = (cy - (g / self.nx) as f32).abs();
                    dx.max(dy) + (std::f32::consts::SQRT_2 - 1.0) * dx.min(dy)
                })
                .fold(f32::INFINITY, f32::min)
        };
        let mut best = vec![f32::INFINITY; n];
        let mut parent = vec![usize::MAX; n];
        let mut open = BinaryHeap::new();
        best[start] = 0.0;
        // Non-negative f32s order as their bits do.
        open.push(Reverse((h(start).to_bits(), start)));
        let mut reached = None;
        while let Some(Reverse((_, c))) = open.pop() {
            if self.is_goal(c, goal) {
                reached = Some(c);
                break;
            }
            let (cx, cy) = ((c % self.nx) as isize, (c / self.nx) as isize);
            for (dx, dy) in [
                (-1, -1),
                (0, -1),
                (1, -1),
                (-1, 0),
                (1, 0),
                (-1, 1),
                (0, 1),
                (1, 1),
            ] {
                let (x, y) = (cx + dx, cy + dy);
                if x < 0 || y < 0 || x >= self.nx as isize || y >= self.ny as isize {
                    continue;
                }
                let next = y as usize * self.nx + x as usize;
                let step = if dx != 0 && dy != 0 {
                    std::f32::consts::SQRT_2
                } else {
                    1.0
                };
                let g = best[c] + step * cost[next];
                if g < best[next] {
                    best[next] = g;
                    parent[next] = c;
                    open.push(Reverse(((g + h(next)).to_bits(), next)));
                }
            }
        }
        let Some(mut c) = reached else {
            return vec![start];
        };
        let mut path = vec![c];
        while c != start {
            c = parent[c];
            path.push(c);
        }
        path.reverse();
        path
    }

    /// The exploration rule's speed cap at altitude `z`, m/s: one step and
    /// braking stay inside the detection horizon less the keep-out.
    fn exploration_speed(&self, z: f32) -> f32 {
        if self.keep_out <= 0.0 {
            return f32::INFINITY;
        }
        let h = z - self.ground_z;
        let horizon = (self.sees * self.sees - h * h).max(0.0).sqrt();
        let room = (horizon - self.keep_out).max(0.0);
        // v dt + v^2 / 2a = room.
        let (a, dt) = (self.max_accel, self.dt);
        a * ((dt * dt + 2.0 * room / a).sqrt() - dt)
    }

    /// Whether the straight line from `p` to `a` stays out of every known threat.
    fn clear(&self, p: Vec3, a: [f32; 2], cost: &[f32]) -> bool {
        let (dx, dy) = (a[0] - p.x, a[1] - p.y);
        let samples = (len2(dx, dy) / (0.25 * self.cell)).ceil() as usize;
        (0..=samples).all(|k| {
            let t = k as f32 / samples.max(1) as f32;
            cost[self.cell_of(p.x + t * dx, p.y + t * dy)] == 1.0
        })
    }

    fn goal<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        &self,
        view: &LocalView<UAVS, MINES, TARGETS>,
    ) -> Option<Goal> {
        match self.pilot.choose_target(view) {
            Some(k) => Some(Goal::Target(view.target_centres()[k])),
            None => self.home.map(Goal::Home),
        }
    }

    /// Normalized acceleration command in [-1, 1]^3 for this view's UAV.
    pub fn act<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        &self,
        view: &LocalView<UAVS, MINES, TARGETS>,
    ) -> [f32; 3] {
        self.command(view, true)
    }

    /// The command [`Self::act`] would give if the view held no known mine:
    /// where the two differ, the known mines are what the UAV reacts to
    /// (the teacher's swerve weight, `teacher.swerve_weight`).
    pub fn act_unaware<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        &self,
        view: &LocalView<UAVS, MINES, TARGETS>,
    ) -> [f32; 3] {
        self.command(view, false)
    }

    /// The velocity [`Self::act`] steers towards, m/s (each axis within the
    /// speed limit; zero for a UAV that is not flying): its command is this
    /// velocity's difference from the UAV's, over one step of the largest
    /// acceleration, clipped to [-1, 1].
    pub fn desired_velocity<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        &self,
        view: &LocalView<UAVS, MINES, TARGETS>,
    ) -> Vec3 {
        self.desired(view, true)
    }

    fn command<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        &self,
        view: &LocalView<UAVS, MINES, TARGETS>,
        mines_known: bool,
    ) -> [f32; 3] {
        let own = view.own();
        if !own.is_flying() {
            return [0.0; 3];
        }
        let desired = self.desired(view, mines_known);
        let v = own.velocity;
        let mut cmd = [0.0; 3];
        for (axis, c) in cmd.iter_mut().enumerate() {
            let dv = desired[axis] - v[axis];
            *c = (dv / (self.max_accel * self.dt)).clamp(-1.0, 1.0);
        }
        cmd
    }

    fn desired<const UAVS: usize, const MINES: usize, const TARGETS: usize>(
        &self,
        view: &LocalView<UAVS, MINES, TARGETS>,
        mines_known: bool,
    ) -> Vec3 {
        let own = view.own();
        if !own.is_flying() {
            return Vec3::ZERO;
        }
        let p = own.position;
        let mut desired = Vec3::new(0.0, 0.0, 0.0);
        if let Some(goal) = self.goal(view) {
            let cost = self.costs(view, goal, mines_known);
            let path = self.path(self.cell_of(p.x, p.y), goal, &cost);
            // String pulling: the farthest path cell in clear line of sight,
            // braking to arrive there (where the path turns, or ends).
            let mut aim = self.centre(path[1.min(path.len() - 1)]);
            for &c in &path[1..] {
                let a = self.centre(c);
                if !self.clear(p, a, &cost) {
                    break;
                }
                aim = a;
            }
            let d = Vec3::new(aim[0] - p.x, aim[1] - p.y, 0.0);
            let dist = d.length();
            if dist > 1e-3 {
                let speed = (self.max_accel * dist)
                    .sqrt()
                    .min(self.max_speed)
                    .min(self.exploration_speed(p.z));
                desired = d * (speed / dist);
            }
        }
        desired.z = (self.cruise_z - p.z) / (2.0 * self.dt);
        let limit = |c: f32| c.clamp(-self.max_speed, self.max_speed);
        Vec3::new(limit(desired.x), limit(desired.y), limit(desired.z))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glide_kernel::{Layout, MissionRules};

    /// A known mine on the straight line to the target: the path goes around
    /// its keep-out, the straight one would not.
    #[test]
    fn paths_go_around_known_mines() {
        let s = Scenario::paper_mission().with_counts(1, 1, 1);
        let planner = Planner::new(&s);
        let layout = Layout::from_points(&[[-400.0, 400.0]], &[[0.0, 0.0]]).unwrap();
        let mut m: glide_kernel::Mission = glide_kernel::Mission::new(s, &layout).unwrap();
        // Let UAV 0 find the mine: fly it over, then back.
        let _ = m.step(&[0.0f32; 3]);
        let mut view = m.view(0).clone();
        let bytes = {
            let mut r = glide_kernel::comm::make_report(m.world(), 0);
            r.mines
                .push(glide_kernel::comm::MineSighting {
                    index: 0,
                    position: [0.0, 0.0],
                    destroyed: false,
                })
                .unwrap();
            r
        };
        view.sense(&bytes);
        let goal = Goal::Target(view.target_centres()[0]);
        let cost = planner.costs(&view, goal, true);
        let p = view.own().position;
        let path = planner.path(planner.cell_of(p.x, p.y), goal, &cost);
        assert!(planner.is_goal(*path.last().unwrap(), goal));
        for &c in &path {
            let [x, y] = planner.centre(c);
            assert!(
                len2(x, y) > planner.keep_out,
                "({x}, {y}) inside the keep-out"
            );
            assert_eq!(cost[c], 1.0);
        }
        // Without the mine, the straight line would cross it.
        let open = planner.path(planner.cell_of(p.x, p.y), goal, &vec![1.0; cost.len()]);
        assert!(open.iter().any(|&c| {
            let [x, y] = planner.centre(c);
            len2(x, y) <= planner.keep_out
        }));
        assert!(path.len() > open.len());
        // The command unaware of the mine is the command of a view that never
        // found it: the one before sensing.
        let unaware = m.view(0).clone();
        assert_eq!(planner.act_unaware(&view), planner.act(&unaware));
        assert_eq!(planner.act_unaware(&unaware), planner.act(&unaware));
    }

    /// Which side of a known mine the path passes, for a mine `q` metres to
    /// the left of the straight way from UAV 0 to the target: +1 left of the
    /// mine (facing the goal), -1 right.
    fn passing_side(planner: &Planner, q: f32) -> f32 {
        let s = Scenario::paper_mission().with_counts(1, 1, 1);
        let layout = Layout::from_points(&[[-400.0, 400.0]], &[[0.0, 0.0]]).unwrap();
        let mut m: glide_kernel::Mission = glide_kernel::Mission::new(s, &layout).unwrap();
        let _ = m.step(&[0.0f32; 3]);
        let mut view = m.view(0).clone();
        let (p, t) = (view.own().position, view.target_centres()[0]);
        let (wx, wy) = (t.x - p.x, t.y - p.y);
        let w = len2(wx, wy);
        let mine = [p.x + 0.5 * wx - q * wy / w, p.y + 0.5 * wy + q * wx / w];
        let mut r = glide_kernel::comm::make_report(m.world(), 0);
        r.mines
            .push(glide_kernel::comm::MineSighting {
                index: 0,
                position: mine,
                destroyed: false,
            })
            .unwrap();
        view.sense(&r);
        let goal = Goal::Target(t);
        let path = planner.path(
            planner.cell_of(p.x, p.y),
            goal,
            &planner.costs(&view, goal, true),
        );
        assert!(planner.is_goal(*path.last().unwrap(), goal));
        // The path cell nearest the mine, across the mine's line to the goal.
        let nearest = path
            .iter()
            .map(|&c| planner.centre(c))
            .min_by(|a, b| {
                let d = |c: &[f32; 2]| len2(c[0] - mine[0], c[1] - mine[1]);
                d(a).total_cmp(&d(b))
            })
            .unwrap();
        let (gx, gy) = (t.x - mine[0], t.y - mine[1]);
        (gx * (nearest[1] - mine[1]) - gy * (nearest[0] - mine[0])).signum()
    }

    /// The plain planner takes the shorter side; with a side shift it passes
    /// a mine on its left unless the mine lies well left of the way.
    #[test]
    fn a_side_shift_picks_the_left_unless_the_right_is_much_shorter() {
        let s = Scenario::paper_mission().with_counts(1, 1, 1);
        let plain = Planner::new(&s);
        let k = plain.keep_out;
        assert_eq!(passing_side(&plain, 0.3 * k), -1.0);
        assert_eq!(passing_side(&plain, -0.3 * k), 1.0);
        let left = Planner::new(&s).with_side_shift(k);
        assert_eq!(passing_side(&left, 0.3 * k), 1.0);
        assert_eq!(passing_side(&left, 0.8 * k), 1.0);
        assert_eq!(passing_side(&left, -0.3 * k), 1.0);
        assert_eq!(passing_side(&left, 1.5 * k), -1.0);
    }

    #[test]
    fn the_planner_completes_missions() {
        let s = Scenario::paper_mission();
        let planner = Planner::new(&s);
        let mut complete = 0;
        for seed in 0..10 {
            let mut m: glide_kernel::Mission = glide_kernel::Mission::seeded(s, seed).unwrap();
            let mut a = [0.0f32; 12];
            while !m.is_done() {
                for i in 0..4 {
                    a[3 * i..3 * i + 3].copy_from_slice(&planner.act(m.view(i)));
                }
                m.step(&a).unwrap();
            }
            complete += m.world().stats().mission_success() as u32;
        }
        assert!(complete >= 9, "{complete} of 10");
        // Without return to base it hovers after the last target.
        let s = Scenario::paper_mission().with_rules(MissionRules {
            homecoming: Homecoming::EndAtLastTarget,
            ..MissionRules::PAPER_MISSION
        });
        assert!(Planner::new(&s).home.is_none());
    }
}
