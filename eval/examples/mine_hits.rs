//! Why does a learned fleet trigger mines? Flies an exported policy on the
//! paper mission over consecutive layouts and, for every mine that destroys a
//! UAV, reports what that UAV knew and how it flew just before: whether its
//! view held the mine and for how many steps, its altitude and speed when it
//! first knew it, and how far its actions were from the planner's on the same
//! views over the last steps.
//!
//! `cargo run --release -p glide-eval --example mine_hits -- POLICY [EPISODES] [FIRST_SEED]`
//!
//! POLICY is a policy file, or `planner:SHIFT` for the planner with a side
//! shift of SHIFT metres (`Planner::with_side_shift`; `planner:0` is the
//! baseline), whose mission metrics are printed as well.

use glide_eval::control::{Controller, PolicyController};
use glide_eval::planner::Planner;
use glide_kernel::comm::{KnownMine, Links};
use glide_kernel::{LinkedMission, MineStatus, Scenario, UavStatus};

/// Steps of action history compared with the planner before a hit.
const HISTORY: usize = 10;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let path = args
        .get(1)
        .ok_or("usage: mine_hits POLICY [EPISODES] [FIRST_SEED]")?;
    let episodes: u64 = args.get(2).map_or(Ok(100), |s| s.parse())?;
    let first: u64 = args.get(3).map_or(Ok(1_000_000), |s| s.parse())?;
    let scenario = Scenario::paper_mission();
    // The planner the actions are compared with: MINE_HITS_SHIFT metres of side shift (0).
    let shift: f32 = std::env::var("MINE_HITS_SHIFT").map_or(Ok(0.0), |s| s.parse())?;
    let planner = Planner::new(&scenario).with_side_shift(shift);
    let bytes;
    let mut controller: Box<dyn Controller> = match path.strip_prefix("planner:") {
        Some(shift) => Box::new(ShiftedPlanner(
            planner.clone().with_side_shift(shift.parse()?),
        )),
        None => {
            bytes = glide_eval::read_policy_file(std::path::Path::new(path))?;
            let policy = PolicyController::new(glide_policy_runtime::Policy::parse(&bytes)?);
            policy.check(&<glide_kernel::World>::seeded(scenario, first)?)?;
            Box::new(policy)
        }
    };
    let mut episodes_metrics = Vec::new();
    // MINE_HITS_DUMP=FILE: every flying UAV-step as little-endian f32s: the
    // local observation, the UAV index, the planner's action (3), 1 within 3
    // steps of finding a mine ahead on its path (else 0), and the planner's
    // desired velocity over the speed limit (3), for offline study.
    let mut dump = std::env::var_os("MINE_HITS_DUMP")
        .map(|p| std::fs::File::create(p).map(std::io::BufWriter::new))
        .transpose()?;
    let mut obs = vec![0.0f32; scenario.local_obs_dim()];

    let (mut hits, mut unknown, mut errs_all, mut n_all) = (0u32, 0u32, 0.0f64, 0u64);
    let mut known_for = Vec::new();
    let mut hit_rows = Vec::new();
    let mut discoveries = Vec::new();
    let mut hit_pairs = Vec::new();
    let reach = scenario.mine_reach_m();
    // Per step since a mine ahead was found: sum |across| policy, planner, same sign, count.
    let mut swerve = [(0.0f64, 0.0f64, 0u32, 0u32); 3];
    for e in 0..episodes {
        let seed = first + e;
        let mut mission = LinkedMission::with_link_models(scenario, Links::PERFECT, seed)?;
        controller.reset(mission.world(), seed);
        let (n, m) = (mission.world().uavs().len(), mission.world().mines().len());
        // first_known[i][j]: the step at which UAV i's view first held mine j, and
        // its altitude above ground and speed then.
        let mut first_known = vec![vec![None::<(u32, f32, f32)>; m]; n];
        let mut history = vec![Vec::<f32>::new(); n];
        // The step at which each UAV found a mine ahead on its path.
        let mut alert = vec![None::<u32>; n];
        let mut actions = vec![0.0f32; mission.world().action_dim()];
        let ground = mission.world().geometry().ground_z;
        while !mission.is_done() {
            let step = mission.world().steps();
            controller.act(&mission, &mut actions)?;
            for i in 0..n {
                let view = mission.view(i);
                let u = mission.world().uavs()[i];
                for (j, k) in view.mines().iter().enumerate() {
                    let KnownMine::Found([mx, my]) = *k else {
                        continue;
                    };
                    if first_known[i][j].is_some() {
                        continue;
                    }
                    first_known[i][j] = Some((step, u.position.z - ground, u.velocity.length()));
                    if u.is_flying() {
                        // The mine's offset across and along the UAV's velocity, metres.
                        let (vx, vy) = (u.velocity.x, u.velocity.y);
                        let vn = (vx * vx + vy * vy).sqrt().max(1e-6);
                        let (dx, dy) = (mx - u.position.x, my - u.position.y);
                        let across = (vx * dy - vy * dx) / vn;
                        let along = (vx * dx + vy * dy) / vn;
                        discoveries.push((seed, i, j, across, along));
                        if along > 0.0 && across.abs() < reach {
                            alert[i] = Some(step);
                        }
                    }
                }
                if u.is_flying() {
                    let p = planner.act(view);
                    let a = &actions[3 * i..3 * i + 3];
                    if let Some(w) = dump.as_mut() {
                        use std::io::Write;
                        mission.write_local_observation(i, &mut obs)?;
                        let alert = alert[i].is_some_and(|f| step - f < 3);
                        let row = obs
                            .iter()
                            .copied()
                            .chain([i as f32])
                            .chain(p)
                            .chain([f32::from(u8::from(alert))])
                            .chain(
                                planner
                                    .desired_velocity(view)
                                    .to_array()
                                    .map(|c| c / scenario.max_speed_mps),
                            );
                        for x in row {
                            w.write_all(&x.to_le_bytes())?;
                        }
                    }
                    let err: f32 = (0..3).map(|d| (a[d] - p[d]).powi(2)).sum::<f32>().sqrt();
                    history[i].push(err);
                    if let Some(found) = alert[i].filter(|&f| step - f < 3) {
                        // The commands across the UAV's velocity (left positive).
                        let (vx, vy) = (u.velocity.x, u.velocity.y);
                        let vn = (vx * vx + vy * vy).sqrt().max(1e-6);
                        let across = |c: &[f32]| (vx * c[1] - vy * c[0]) / vn;
                        let (ap, aq) = (across(a), across(&p));
                        let k = (step - found) as usize;
                        swerve[k].0 += f64::from(ap.abs());
                        swerve[k].1 += f64::from(aq.abs());
                        swerve[k].2 += u32::from(ap * aq > 0.0);
                        swerve[k].3 += 1;
                    }
                    errs_all += f64::from(err);
                    n_all += 1;
                }
            }
            let before_uavs: Vec<UavStatus> =
                mission.world().uavs().iter().map(|u| u.status).collect();
            let before_mines: Vec<MineStatus> =
                mission.world().mines().iter().map(|m| m.status).collect();
            let positions: Vec<_> = mission.world().uavs().iter().map(|u| u.position).collect();
            mission.step(&actions)?;
            for (j, mine) in mission.world().mines().iter().enumerate() {
                if before_mines[j] == MineStatus::Destroyed || mine.status != MineStatus::Destroyed
                {
                    continue;
                }
                // The UAV this mine destroyed: the nearest that died this step.
                let victim = (0..n)
                    .filter(|&i| {
                        before_uavs[i] == UavStatus::Operational
                            && mission.world().uavs()[i].status == UavStatus::Destroyed
                    })
                    .min_by(|&a, &b| {
                        let d = |i: usize| (positions[i] - mine.position).truncate().length();
                        d(a).total_cmp(&d(b))
                    });
                let Some(i) = victim else { continue };
                hits += 1;
                hit_pairs.push((seed, i, j));
                let h = &history[i];
                let recent = &h[h.len().saturating_sub(HISTORY)..];
                let err = recent.iter().sum::<f32>() / recent.len().max(1) as f32;
                match first_known[i][j] {
                    None => unknown += 1,
                    Some((s, z, v)) => {
                        known_for.push(step - s);
                        hit_rows.push((seed, i, j, step - s, z, v, err));
                    }
                }
            }
        }
        episodes_metrics.push(glide_eval::EpisodeMetrics::of(mission.world(), 0));
    }
    let report = glide_eval::Report::of(&episodes_metrics);
    println!("{}", report.to_json(path, first));
    println!(
        "episodes {episodes} (seeds {first}..), mines triggered {hits}, unknown to the victim {unknown}"
    );
    println!(
        "mean |action - planner| over all flying steps: {:.3}",
        errs_all / n_all.max(1) as f64
    );
    known_for.sort_unstable();
    if !known_for.is_empty() {
        let q = |p: f64| known_for[((known_for.len() - 1) as f64 * p) as usize];
        println!(
            "steps the victim knew the mine before the hit: min {} p10 {} median {} p90 {} max {}",
            known_for[0],
            q(0.1),
            q(0.5),
            q(0.9),
            known_for[known_for.len() - 1]
        );
    }
    // Discoveries ahead by how far across the path the mine lay, and how many became hits.
    println!(
        "after finding a mine ahead (|across| < reach): step, mean |command across| policy / planner, same side"
    );
    for (k, (p, q, same, c)) in swerve.iter().enumerate() {
        let c = (*c).max(1);
        println!(
            "{k} {:.3} {:.3} {:.3}",
            p / f64::from(c),
            q / f64::from(c),
            f64::from(*same) / f64::from(c)
        );
    }
    println!("discoveries ahead (along > 0) by |across| / reach: bin, found, hit");
    for b in 0..6 {
        let (lo, hi) = (b as f32 * 0.5, (b + 1) as f32 * 0.5);
        let in_bin: Vec<_> = discoveries
            .iter()
            .filter(|d| d.4 > 0.0 && (d.3.abs() / reach) >= lo && (d.3.abs() / reach) < hi)
            .collect();
        let hit = in_bin
            .iter()
            .filter(|d| hit_pairs.contains(&(d.0, d.1, d.2)))
            .count();
        println!("[{lo:.1}, {hi:.1}) {} {hit}", in_bin.len());
    }
    println!(
        "seed uav mine known_steps alt_at_discovery_m speed_at_discovery_mps mean_err_last{HISTORY}"
    );
    for (seed, i, j, k, z, v, err) in &hit_rows {
        println!("{seed} {i} {j} {k} {z:.2} {v:.2} {err:.3}");
    }
    Ok(())
}

/// The planner with a side shift, on every UAV's view.
struct ShiftedPlanner(Planner);

impl Controller for ShiftedPlanner {
    fn reset(&mut self, _world: &glide_kernel::World, _seed: u64) {}

    fn act(
        &mut self,
        mission: &LinkedMission,
        actions: &mut [f32],
    ) -> Result<u32, glide_policy_runtime::InferenceError> {
        for (view, a) in mission.views().iter().zip(actions.chunks_exact_mut(3)) {
            a.copy_from_slice(&self.0.act(view));
        }
        Ok(0)
    }
}
