//! Episodes you can watch: one episode recorded step by step ([`Recording`]),
//! drawn as a PNG map with an altitude panel (`glide render`, [`render`]) or
//! played in a self-contained HTML page (`glide replay`, [`html`]).

pub mod html;
pub mod render;

use glide_kernel::comm::Links;
use glide_kernel::{
    LinkedMission, MissionStep, REWARD_TERM_COUNT, RewardTerms, Scenario, UavStatus,
};
use serde::Serialize;

use glide_learn::control::{
    Controller, PlannerController, PolicyController, RandomController, ScriptedController,
};
use glide_learn::error::{Result, TrainError};

/// The arena and the sensing radii, metres.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Arena {
    /// Lower corner (x, y, z).
    pub lo: [f32; 3],
    /// Upper corner (x, y, z).
    pub hi: [f32; 3],
    /// Height of the ground.
    pub ground_z: f32,
    /// A UAV discovers a mine within this distance of the mine's body.
    pub detection_range_m: f32,
    /// A UAV destroys a target within this distance.
    pub destruction_range_m: f32,
    /// A UAV body inside this radius of a mine is destroyed with it.
    pub mine_radar_range_m: f32,
    /// Side of a target's square footprint.
    pub target_footprint_m: f32,
    /// Seconds per step.
    pub dt_s: f32,
}

/// A target: where it stands and when it fell.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct TargetTrack {
    /// Ground position (x, y), metres.
    pub xy: [f32; 2],
    /// The step that destroyed it.
    pub destroyed_step: Option<u32>,
}

/// A mine: where it lies, when it was discovered and when triggered.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct MineTrack {
    /// Ground position (x, y), metres.
    pub xy: [f32; 2],
    /// The step a UAV discovered it.
    pub found_step: Option<u32>,
    /// The step a UAV triggered it (and was destroyed with it).
    pub triggered_step: Option<u32>,
}

/// A UAV: its position after every step (index 0: the start).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct UavTrack {
    /// Positions (x, y, z), metres, one per step from the start.
    pub path: Vec<[f32; 3]>,
    /// The step a mine destroyed it; its path stops there.
    pub destroyed_step: Option<u32>,
}

/// One step's reward and its terms (unweighted, `docs/simulator.md`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StepRecord {
    /// The step's reward (the weighted sum).
    pub reward: f32,
    /// The terms' values, in the kernel's order ([`TERM_NAMES`]).
    pub terms: [f64; REWARD_TERM_COUNT],
}

/// Labels of [`StepRecord::terms`], in order (the kernel's table).
pub const TERM_NAMES: [&str; REWARD_TERM_COUNT] = RewardTerms::LABELS;

/// One recorded episode.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Recording {
    /// What flew: a policy file's path, `scripted` or `random`.
    pub policy: String,
    /// The layout seed.
    pub seed: u64,
    /// The arena.
    pub arena: Arena,
    /// The base: where the UAVs take off (the start slots, x, y, z).
    pub base: Vec<[f32; 3]>,
    /// The targets.
    pub targets: Vec<TargetTrack>,
    /// The mines.
    pub mines: Vec<MineTrack>,
    /// The UAVs.
    pub uavs: Vec<UavTrack>,
    /// Steps 1, 2, ...: their rewards.
    pub steps: Vec<StepRecord>,
    /// Why it ended.
    pub end: String,
    /// The episode's return.
    pub episode_return: f32,
    /// UAV-steps flown on the fallback action (0 in a sound episode).
    pub fallback_uav_steps: u32,
}

/// Flies one episode of `scenario` on the layout of `seed` with `policy` (a
/// policy file's path, `scripted`, `planner` or `random`) over links of
/// `links` and records it.
pub fn record(policy: &str, scenario: Scenario, links: Links, seed: u64) -> Result<Recording> {
    let bytes;
    let mut controller: Box<dyn Controller> = match policy {
        "scripted" => Box::new(ScriptedController::default()),
        "random" => Box::new(RandomController::default()),
        "planner" => Box::new(PlannerController::default()),
        path => {
            bytes = glide_eval::read_policy_file(std::path::Path::new(path))
                .map_err(|e| TrainError::io(path, e))?;
            let c = PolicyController::new(glide_policy_runtime::Policy::parse(&bytes)?);
            c.check(&<glide_kernel::World>::seeded(scenario, seed)?)?;
            Box::new(c)
        }
    };
    let mut mission = LinkedMission::with_link_models(scenario, links, seed)?;
    controller.reset(mission.world(), seed);
    let world = mission.world();
    let g = world.geometry();
    let s = world.scenario();
    let mut rec = Recording {
        policy: policy.to_string(),
        seed,
        arena: Arena {
            lo: g.lo.to_array(),
            hi: g.hi.to_array(),
            ground_z: g.ground_z,
            detection_range_m: s.detection_range_m,
            destruction_range_m: s.destruction_range_m,
            mine_radar_range_m: s.mine_radar_range_m,
            target_footprint_m: s.target_footprint_m,
            dt_s: s.dt_s,
        },
        base: g.start_slots().map(|p| p.to_array()).collect(),
        targets: world
            .targets()
            .iter()
            .map(|t| TargetTrack {
                xy: [t.centre.x, t.centre.y],
                destroyed_step: None,
            })
            .collect(),
        mines: world
            .mines()
            .iter()
            .map(|m| MineTrack {
                xy: [m.position.x, m.position.y],
                found_step: None,
                triggered_step: None,
            })
            .collect(),
        uavs: world
            .uavs()
            .iter()
            .map(|u| UavTrack {
                path: vec![u.position.to_array()],
                destroyed_step: None,
            })
            .collect(),
        steps: Vec::new(),
        end: String::new(),
        episode_return: 0.0,
        fallback_uav_steps: 0,
    };
    let mut actions = vec![0.0f32; world.action_dim()];
    let end = loop {
        rec.fallback_uav_steps += controller.act(&mission, &mut actions)?;
        let MissionStep { outcome, .. } = mission.step(&actions)?;
        let world = mission.world();
        let now = world.steps();
        let e = &outcome.events;
        for i in e.targets_destroyed.iter() {
            rec.targets[i].destroyed_step = Some(now);
        }
        for i in e.mines_found.iter() {
            rec.mines[i].found_step.get_or_insert(now);
        }
        for i in e.mines_triggered.iter() {
            rec.mines[i].triggered_step = Some(now);
        }
        for (track, u) in rec.uavs.iter_mut().zip(world.uavs()) {
            if track.destroyed_step.is_none() {
                track.path.push(u.position.to_array());
                if u.status == UavStatus::Destroyed {
                    track.destroyed_step = Some(now);
                }
            }
        }
        rec.steps.push(StepRecord {
            reward: outcome.reward,
            terms: outcome.terms.values(),
        });
        if let Some(end) = outcome.end {
            break end;
        }
    };
    rec.end = end.to_string();
    rec.episode_return = mission.world().stats().episode_return;
    Ok(rec)
}

impl Recording {
    /// Steps the episode took.
    pub fn len(&self) -> usize {
        self.steps.len()
    }

    /// Whether the episode took no step (never: an episode takes at least one).
    pub fn is_empty(&self) -> bool {
        self.steps.is_empty()
    }

    /// UAV `i`'s position after `step` steps (its last one if it was
    /// destroyed before), and whether it was still flying then.
    pub fn uav_at(&self, i: usize, step: usize) -> ([f32; 3], bool) {
        let track = &self.uavs[i];
        let at = step.min(track.path.len() - 1);
        let live = track.destroyed_step.is_none_or(|d| (step as u32) < d);
        (track.path[at], live)
    }
}
