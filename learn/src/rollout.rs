//! Vectorized rollouts: E kernel worlds split over threads, every action
//! from the policy runtime running the current exported weights, noise from
//! counter-based randomness (so results do not depend on the thread count),
//! episodes auto-reset with fresh seeded layouts.

use crate::teacher::Teacher;
use glide_kernel::comm::Links;
use glide_kernel::{Counts, LinkedMission, Scenario};
use glide_policy_runtime::{Actor, ObsLayout, Policy};

use crate::error::{Result, TrainError};
use crate::eval::EpisodeMetrics;
use crate::nets::NetLayout;
use crate::rng;

/// Layout seed of environment `env`'s episode `episode`.
pub fn layout_seed(run_seed: u64, env: usize, episode: u64) -> u64 {
    rng::key(run_seed, &[10, env as u64, episode])
}

/// The first training layout of the run `cfg` that is also one of the
/// evaluation layouts `first..first + episodes`, as (layout seed, env,
/// episode); None when the two sets are disjoint. Training draws its layouts
/// from hashed keys ([`layout_seed`]); every environment starts at most one
/// episode per step it takes (plus its first), and it takes `num_steps` per
/// update of the whole updates trained (`total_steps` rounded up to a
/// batch), so the episodes checked cover every layout the run can ever fly.
/// About 0.1 s for a 25M-step run.
pub(crate) fn training_layout_among(
    cfg: &crate::config::TrainConfig,
    first: u64,
    episodes: u32,
) -> Option<(u64, usize, u64)> {
    let envs = cfg.ppo.num_envs;
    let per_env = cfg
        .num_updates()
        .saturating_mul(cfg.ppo.num_steps as u64)
        .saturating_add(1);
    if episodes == 0 {
        return None;
    }
    // Inclusive: the last layout u64::MAX is one too.
    let last = first.saturating_add(u64::from(episodes) - 1);
    (0..envs).find_map(|env| {
        (0..per_env).find_map(|episode| {
            let seed = layout_seed(cfg.seed, env, episode);
            (first..=last)
                .contains(&seed)
                .then_some((seed, env, episode))
        })
    })
}

/// Refuses evaluation layouts that the run `cfg` can train on.
pub fn check_evaluation_layouts(
    cfg: &crate::config::TrainConfig,
    first: u64,
    episodes: u32,
) -> Result<()> {
    match training_layout_among(cfg, first, episodes) {
        None => Ok(()),
        Some((seed, env, episode)) => Err(TrainError::Other(format!(
            "evaluation layout {seed} is also the layout of training environment {env}'s episode {episode} \
             of run {}: evaluate on other seeds (--seed)",
            cfg.name
        ))),
    }
}

/// The fleets a run trains on: each episode of each environment draws its
/// counts of UAVs, mines and targets uniformly from `min..=max`, `max` the
/// scenario's, from the run's seed (so the draws do not depend on the
/// thread count, and a checkpoint need not keep them). Every observation is
/// written in the layout of `max`, the entities an episode lacks as zeros
/// (`glide_kernel::pad_local_observation`), and the UAVs it lacks are not
/// live: they take no part in the loss.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Fleet {
    /// The fewest of each.
    pub min: Counts,
    /// The most of each: the scenario's counts.
    pub max: Counts,
}

impl Fleet {
    /// The scenario's counts in every episode.
    pub fn fixed(scenario: &Scenario) -> Self {
        let max = scenario.counts();
        Self { min: max, max }
    }

    /// Whether episodes differ in their counts.
    pub fn is_mixed(&self) -> bool {
        self.min != self.max
    }

    /// The counts of environment `env`'s episode `episode` in run `run_seed`.
    pub fn counts(&self, run_seed: u64, env: usize, episode: u64) -> Counts {
        if !self.is_mixed() {
            return self.max;
        }
        let draw = |k: u64, lo: usize, hi: usize| {
            let span = (hi - lo + 1) as u64;
            lo + (rng::key(run_seed, &[11, env as u64, episode, k]) % span) as usize
        };
        Counts {
            uavs: draw(0, self.min.uavs, self.max.uavs),
            mines: draw(1, self.min.mines, self.max.mines),
            targets: draw(2, self.min.targets, self.max.targets),
        }
    }
}

/// What every environment of a run flies.
#[derive(Clone, Copy, Debug)]
pub struct EnvSpec {
    /// The scenario; its counts are the largest fleet's.
    pub scenario: Scenario,
    /// The links.
    pub links: Links,
    /// The run's seed (layouts, counts).
    pub run_seed: u64,
    /// The fleets.
    pub fleet: Fleet,
}

impl EnvSpec {
    /// What every environment of the run `cfg` flies: its scenario, links,
    /// seed and fleets. The configuration must be valid.
    pub fn of(cfg: &crate::config::TrainConfig) -> Self {
        let scenario = cfg.scenario.scenario();
        let max = scenario.counts();
        let f = &cfg.fleet;
        Self {
            scenario,
            links: cfg.scenario.links(),
            run_seed: cfg.seed,
            fleet: Fleet {
                min: Counts {
                    uavs: f.min_uavs.unwrap_or(max.uavs),
                    mines: f.min_mines.unwrap_or(max.mines),
                    targets: f.min_targets.unwrap_or(max.targets),
                },
                max,
            },
        }
    }

    /// Every episode on `scenario`'s counts.
    pub fn fixed(scenario: Scenario, links: Links, run_seed: u64) -> Self {
        Self {
            scenario,
            links,
            run_seed,
            fleet: Fleet::fixed(&scenario),
        }
    }

    /// The mission of environment `env`'s episode `episode` and its counts.
    fn mission(&self, env: usize, episode: u64) -> Result<(LinkedMission, Counts)> {
        let c = self.fleet.counts(self.run_seed, env, episode);
        let scenario = self.scenario.with_counts(c.uavs, c.mines, c.targets);
        let seed = layout_seed(self.run_seed, env, episode);
        Ok((
            LinkedMission::with_link_models(scenario, self.links, seed)?,
            c,
        ))
    }
}

/// One environment and where it stands.
#[derive(Clone, Debug)]
pub struct Env {
    /// What it flies.
    pub spec: EnvSpec,
    /// The counts of its current episode.
    pub counts: Counts,
    /// Its index.
    pub index: usize,
    /// Episodes started so far (the current one included).
    pub episode: u64,
    /// Steps taken by this environment since the run began.
    pub steps: u64,
    /// The world and its D-GLIDE communication, over the configured links.
    pub mission: LinkedMission,
    /// Actions of the current episode (replayed to rebuild it from a checkpoint).
    pub episode_actions: Vec<f32>,
}

impl Env {
    /// Environment `index` at the start of the run.
    pub fn new(spec: EnvSpec, index: usize) -> Result<Self> {
        let (mission, counts) = spec.mission(index, 0)?;
        Ok(Self {
            spec,
            counts,
            index,
            episode: 0,
            steps: 0,
            mission,
            episode_actions: Vec::new(),
        })
    }

    /// Rebuilds an environment mid-episode by replaying its episode's actions.
    pub(crate) fn restore(
        spec: EnvSpec,
        index: usize,
        episode: u64,
        steps: u64,
        actions: &[f32],
    ) -> Result<Self> {
        let (mission, counts) = spec.mission(index, episode)?;
        let mut env = Self {
            spec,
            counts,
            index,
            episode,
            steps,
            mission,
            episode_actions: Vec::new(),
        };
        let dim = env.mission.world().action_dim();
        for a in actions.chunks(dim) {
            env.mission.step(a).map_err(|e| TrainError::Checkpoint {
                path: None,
                problem: format!("replaying an environment's episode: {e}"),
            })?;
        }
        env.episode_actions = actions.to_vec();
        Ok(env)
    }
}

/// What one environment produced in one rollout.
#[derive(Clone, Debug, Default)]
pub struct EnvRollout {
    /// Global observations, `[T, global_dim]`.
    pub global: Vec<f32>,
    /// Local observations, `[T, N, local_dim]` (D-GLIDE only).
    pub local: Vec<f32>,
    /// Sampled actions, `[T, 3N]`.
    pub actions: Vec<f32>,
    /// The teacher's actions on the same local views, `[T, 3N]` (empty
    /// without a teacher).
    pub teacher: Vec<f32>,
    /// Each teacher component's weight, `[T, 3N]`: `1 + swerve_weight d`,
    /// `d` the largest change the UAV's known mines make to the teacher's
    /// command (empty without a teacher or a swerve weight).
    pub teacher_weight: Vec<f32>,
    /// 1 for UAVs live when they acted, `[T, N]`.
    pub live: Vec<f32>,
    /// Rewards, `[T]`.
    pub reward: Vec<f32>,
    /// The episode ended with this step, `[T]`.
    pub done: Vec<bool>,
    /// Steps that hit the step limit, with the final global observation (for bootstrapping).
    pub truncated: Vec<(usize, Vec<f32>)>,
    /// Global observation after the last step.
    pub next_global: Vec<f32>,
    /// Length of a global observation (of the largest fleet).
    next_global_len: usize,
    /// Episodes that ended in this rollout.
    pub episodes: Vec<EpisodeMetrics>,
}

/// Runs `spec.steps` steps of every environment on `threads` threads.
pub fn collect(
    envs: &mut [Env],
    spec: &RolloutSpec<'_>,
    threads: usize,
) -> Result<Vec<EnvRollout>> {
    let mut outs: Vec<EnvRollout> = (0..envs.len()).map(|_| EnvRollout::default()).collect();
    let per_thread = envs.len().div_ceil(threads.max(1));
    let results: Vec<Result<()>> = std::thread::scope(|scope| {
        let handles: Vec<_> = envs
            .chunks_mut(per_thread)
            .zip(outs.chunks_mut(per_thread))
            .map(|(envs, outs)| scope.spawn(move || run_envs(envs, outs, spec)))
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(TrainError::Other("a rollout thread panicked".into())))
            })
            .collect()
    });
    for r in results {
        r?;
    }
    Ok(outs)
}

/// What a rollout flies: `policy` with noise `exp(log_std)` for `steps`
/// steps; with a `teacher`, what it would have done in every state the
/// learner visited is recorded too (the teacher never flies).
pub struct RolloutSpec<'a> {
    /// The networks' layout.
    pub layout: &'a NetLayout,
    /// The current weights, exported.
    pub policy: &'a Policy<'a>,
    /// Log standard deviations of the action noise, `[3N]`.
    pub log_std: &'a [f32],
    /// Steps per environment.
    pub steps: usize,
    /// The run's seed (noise and layouts).
    pub run_seed: u64,
    /// The pilot whose actions the actor is taught, if any.
    pub teacher: Option<&'a Teacher>,
    /// The teacher's swerve weight (`teacher.swerve_weight`); 0 records no
    /// weights.
    pub swerve_weight: f32,
}

/// Steps a thread's environments in lockstep, so that each actor's forward
/// pass runs on all of them at once (one batch per actor and step, sharing
/// the weight loads; bit-identical to one pass per environment).
fn run_envs(envs: &mut [Env], outs: &mut [EnvRollout], spec: &RolloutSpec<'_>) -> Result<()> {
    let RolloutSpec {
        layout,
        policy,
        log_std,
        steps,
        run_seed,
        teacher,
        swerve_weight,
    } = *spec;
    let n = layout.num_uavs;
    let std: Vec<f32> = log_std.iter().map(|l| libm::expf(*l)).collect();
    for out in outs.iter_mut() {
        out.allocate(layout, steps, teacher.is_some(), swerve_weight > 0.0);
    }
    let actors: Vec<_> = (0..n)
        .map(|i| policy.actor_for_uav(i).map_err(TrainError::from))
        .collect::<Result<_, _>>()?;
    let mut means = vec![0.0f32; envs.len() * 3 * n];
    let mut batch = ActorBatch::new(layout, envs.len());
    let mut uavs = Vec::with_capacity(envs.len());
    for t in 0..steps {
        for (env, out) in envs.iter().zip(outs.iter_mut()) {
            out.observe(env, layout, t)?;
            if let Some(teacher) = teacher {
                let at = &mut out.teacher[t * 3 * n..(t + 1) * 3 * n];
                for (i, (view, a)) in env
                    .mission
                    .views()
                    .iter()
                    .zip(at.chunks_exact_mut(3))
                    .enumerate()
                {
                    a.copy_from_slice(&teacher.act(view));
                    if let (true, Some(unaware)) = (swerve_weight > 0.0, teacher.act_unaware(view))
                    {
                        // How much the known mines bend the command: the
                        // rare swerves weigh in the term as the teacher's
                        // whole flight does.
                        let d = a
                            .iter()
                            .zip(unaware)
                            .map(|(x, y)| (x - y).abs())
                            .fold(0.0, f32::max);
                        let w = 1.0 + swerve_weight * d;
                        out.teacher_weight[(t * n + i) * 3..(t * n + i + 1) * 3].fill(w);
                    }
                }
            }
        }
        uavs.clear();
        uavs.extend(envs.iter().map(|e| e.counts.uavs));
        batch.means(&actors, outs, &uavs, t, &mut means)?;
        for (e, (env, out)) in envs.iter_mut().zip(outs.iter_mut()).enumerate() {
            let mean = &means[e * 3 * n..(e + 1) * 3 * n];
            step_env(env, out, t, mean, &std, run_seed)?;
        }
    }
    for (env, out) in envs.iter().zip(outs.iter_mut()) {
        out.next_global = vec![0.0; layout.global_dim];
        write_global(env, &mut out.next_global)?;
    }
    Ok(())
}

/// `env`'s global observation in the layout of its fleet's largest counts.
fn write_global(env: &Env, out: &mut [f32]) -> Result<()> {
    env.mission
        .write_global_observation_padded(env.spec.fleet.max, out)
        .map_err(|e| TrainError::Other(format!("writing a global observation: {e}")))
}

/// UAV `i`'s local view in the layout of its fleet's largest counts, or
/// zeros for a UAV its episode lacks.
fn write_local(env: &Env, i: usize, out: &mut [f32]) -> Result<()> {
    env.mission
        .write_local_observation_padded(i, env.spec.fleet.max, out)
        .map_err(|e| TrainError::Other(format!("writing UAV {i}'s local view: {e}")))
}

impl EnvRollout {
    /// Room for `steps` steps of `layout`'s observations and actions (and
    /// the teacher's, when `teacher`).
    fn allocate(&mut self, layout: &NetLayout, steps: usize, teacher: bool, weighted: bool) {
        let (n, dg, dl) = (layout.num_uavs, layout.global_dim, layout.local_dim);
        self.global = vec![0.0; steps * dg];
        self.local = if layout.architecture.is_decentralized() {
            vec![0.0; steps * n * dl]
        } else {
            Vec::new()
        };
        self.actions = vec![0.0; steps * 3 * n];
        self.teacher = if teacher {
            vec![0.0; steps * 3 * n]
        } else {
            Vec::new()
        };
        self.teacher_weight = if teacher && weighted {
            vec![0.0; steps * 3 * n]
        } else {
            Vec::new()
        };
        self.live = vec![0.0; steps * n];
        self.reward = vec![0.0; steps];
        self.done = vec![false; steps];
        self.next_global_len = dg;
    }

    /// Records `env`'s observations at step `t`: the global one (the
    /// critic's), and for D-GLIDE every UAV's local view.
    fn observe(&mut self, env: &Env, layout: &NetLayout, t: usize) -> Result<()> {
        let (n, dg, dl) = (layout.num_uavs, layout.global_dim, layout.local_dim);
        write_global(env, &mut self.global[t * dg..(t + 1) * dg])?;
        if layout.architecture.is_decentralized() {
            for i in 0..n {
                let o = &mut self.local[(t * n + i) * dl..(t * n + i + 1) * dl];
                write_local(env, i, o)?;
            }
        }
        Ok(())
    }
}

/// One actor's inputs and outputs for every environment of a thread.
struct ActorBatch {
    dglide: bool,
    layout: ObsLayout,
    n: usize,
    dg: usize,
    dl: usize,
    d_in: usize,
    d_out: usize,
    inputs: Vec<f32>,
    outputs: Vec<f32>,
}

impl ActorBatch {
    fn new(layout: &NetLayout, envs: usize) -> Self {
        let (n, dg, dl) = (layout.num_uavs, layout.global_dim, layout.local_dim);
        let dglide = layout.architecture.is_decentralized();
        let (d_in, d_out) = if dglide { (dl, 3) } else { (dg, 3 * n) };
        Self {
            dglide,
            layout: layout.obs_layout(),
            n,
            dg,
            dl,
            d_in,
            d_out,
            inputs: vec![0.0; envs * d_in],
            outputs: vec![0.0; envs * d_out],
        }
    }

    /// Every environment's means at step `t` into `means` (`[E, 3N]`): each
    /// actor (C-GLIDE's one, or each UAV's) run once on all environments
    /// (for D-GLIDE, on those whose episode has its UAV: `uavs[e]` UAVs in
    /// environment `e`; the others' means are 0, and never flown).
    fn means(
        &mut self,
        actors: &[Actor<'_>],
        outs: &[EnvRollout],
        uavs: &[usize],
        t: usize,
        means: &mut [f32],
    ) -> Result<()> {
        let (n, dg, dl, d_in, d_out) = (self.n, self.dg, self.dl, self.d_in, self.d_out);
        let kind = self.layout;
        for (i, actor) in actors
            .iter()
            .enumerate()
            .take(if self.dglide { n } else { 1 })
        {
            let mut rows = 0;
            for (e, out) in outs.iter().enumerate() {
                let src = if !self.dglide {
                    &out.global[t * dg..(t + 1) * dg]
                } else if i < uavs[e] {
                    &out.local[(t * n + i) * dl..(t * n + i + 1) * dl]
                } else {
                    continue;
                };
                self.inputs[rows * d_in..(rows + 1) * d_in].copy_from_slice(src);
                rows += 1;
            }
            if rows > 0 {
                actor.mean_batch(
                    kind,
                    &self.inputs[..rows * d_in],
                    &mut self.outputs[..rows * d_out],
                )?;
            }
            let mut row = 0;
            for (e, &uavs) in uavs.iter().enumerate().take(outs.len()) {
                let at = if self.dglide {
                    e * 3 * n + 3 * i
                } else {
                    e * 3 * n
                };
                let mean = &mut means[at..at + d_out];
                if self.dglide && i >= uavs {
                    mean.fill(0.0);
                    continue;
                }
                mean.copy_from_slice(&self.outputs[row * d_out..(row + 1) * d_out]);
                row += 1;
            }
        }
        Ok(())
    }
}

/// Samples an environment's actions around `mean` (every UAV of the largest
/// fleet's), steps it with those of its own UAVs and records the outcome at
/// step `t`; an ended episode is recorded and the next one begins, on its own
/// counts.
fn step_env(
    env: &mut Env,
    out: &mut EnvRollout,
    t: usize,
    mean: &[f32],
    std: &[f32],
    run_seed: u64,
) -> Result<()> {
    let n3 = mean.len();
    let n = n3 / 3;
    let a = &mut out.actions[t * n3..(t + 1) * n3];
    for (k, (a, m)) in a.iter_mut().zip(mean).enumerate() {
        let eps = rng::normal(rng::key(
            run_seed,
            &[20, env.index as u64, env.steps, k as u64],
        ));
        *a = m + std[k] * eps as f32;
    }
    let live = &mut out.live[t * n..(t + 1) * n];
    live.fill(0.0);
    for (l, u) in live.iter_mut().zip(env.mission.world().uavs()) {
        *l = if u.is_flying() { 1.0 } else { 0.0 };
    }
    let own = &a[..3 * env.counts.uavs];
    let outcome = env.mission.step(own)?.outcome;
    env.steps += 1;
    out.reward[t] = outcome.reward;
    match outcome.end {
        None => env.episode_actions.extend_from_slice(own),
        Some(end) => {
            out.done[t] = true;
            out.episodes
                .push(EpisodeMetrics::of(env.mission.world(), 0));
            if end.is_truncation() {
                let mut last = vec![0.0f32; out.next_global_len];
                write_global(env, &mut last)?;
                out.truncated.push((t, last));
            }
            env.episode += 1;
            if env.spec.fleet.is_mixed() {
                (env.mission, env.counts) = env.spec.mission(env.index, env.episode)?;
            } else {
                let seed = layout_seed(run_seed, env.index, env.episode);
                env.mission.reset_episode(seed)?;
            }
            env.episode_actions.clear();
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::ScenarioConfig;
    use glide_kernel::spec::Value;

    /// The steps trained, not `total_steps`: 3,073 steps round up to two
    /// updates of 3,072, so each of the 2 environments takes 3,072 steps and,
    /// one step an episode, starts up to 3,073 episodes (counting from
    /// `total_steps` gave 1,538 and missed the rest).
    #[test]
    fn the_layout_check_counts_the_steps_actually_trained() {
        let mut cfg = crate::config::TrainConfig {
            total_steps: 3073,
            ..Default::default()
        };
        cfg.ppo.num_envs = 2;
        cfg.ppo.num_steps = 1536;
        cfg.scenario.set("max_steps", Value::Int(1)).unwrap();
        assert_eq!(cfg.num_updates() * cfg.ppo.batch_size() as u64, 6144);
        for episode in [800, 2000, 3072] {
            let seed = layout_seed(cfg.seed, 0, episode);
            assert_eq!(
                training_layout_among(&cfg, seed, 1),
                Some((seed, 0, episode)),
                "episode {episode}"
            );
        }
    }

    /// The teacher is asked in every state the learner visits and never
    /// flies: the rollout is the same with it or without it, and its actions
    /// are the planner's on the views of the states replayed.
    #[test]
    fn the_teacher_labels_the_learners_states_without_flying() {
        let mut cfg = crate::config::TrainConfig {
            scenario: ScenarioConfig::preset("paper-mission").unwrap(),
            ..crate::config::TrainConfig::default()
        };
        cfg.ppo.hidden = vec![16, 16];
        let scenario = cfg.scenario.scenario();
        let layout = cfg.net_layout();
        let params = layout.init(cfg.seed, -1.0);
        let bytes = crate::export::policy_bytes(
            &layout,
            &params,
            scenario.max_accel_mps2,
            None,
            glide_policy_runtime::Precision::F32,
        )
        .unwrap();
        let policy = Policy::parse(&bytes).unwrap();
        let log_std = params[layout.log_std_range()].to_vec();
        let planner = glide_eval::planner::Planner::new(&scenario);
        let teacher = Teacher::Planner(planner.clone());
        let envs: Vec<Env> = (0..3)
            .map(|e| Env::new(EnvSpec::of(&cfg), e).unwrap())
            .collect();
        let steps = 12;
        let spec = |teacher, swerve_weight| RolloutSpec {
            layout: &layout,
            policy: &policy,
            log_std: &log_std,
            steps,
            run_seed: cfg.seed,
            teacher,
            swerve_weight,
        };
        let taught = collect(&mut envs.clone(), &spec(Some(&teacher), 0.0), 2).unwrap();
        let weighted = collect(&mut envs.clone(), &spec(Some(&teacher), 2.5), 2).unwrap();
        let alone = collect(&mut envs.clone(), &spec(None, 0.0), 2).unwrap();
        let n3 = 3 * layout.num_uavs;
        for (((t, w), a), env) in taught.iter().zip(&weighted).zip(&alone).zip(&envs) {
            assert_eq!(t.actions, a.actions);
            assert_eq!(t.reward, a.reward);
            assert!(a.teacher.is_empty() && t.teacher_weight.is_empty());
            assert_eq!((&w.actions, &w.teacher), (&t.actions, &t.teacher));
            assert!(
                t.episodes.is_empty(),
                "an episode ended: replay below assumes none"
            );
            let mut replay = env.clone();
            let mut moved = 0;
            for step in 0..steps {
                let expected: Vec<f32> = replay
                    .mission
                    .views()
                    .iter()
                    .flat_map(|v| planner.act(v))
                    .collect();
                assert_eq!(&t.teacher[step * n3..(step + 1) * n3], &expected[..]);
                // Each UAV's weight: 1 + 2.5 x the largest change its known
                // mines make to the planner's command.
                let weights: Vec<f32> = replay
                    .mission
                    .views()
                    .iter()
                    .flat_map(|v| {
                        let (a, b) = (planner.act(v), planner.act_unaware(v));
                        let d = (0..3).map(|k| (a[k] - b[k]).abs()).fold(0.0, f32::max);
                        [1.0 + 2.5 * d; 3]
                    })
                    .collect();
                assert_eq!(&w.teacher_weight[step * n3..(step + 1) * n3], &weights[..]);
                moved += usize::from(expected.iter().any(|&x| x != 0.0));
                replay
                    .mission
                    .step(&t.actions[step * n3..(step + 1) * n3])
                    .unwrap();
            }
            assert!(moved > 0, "the planner never commanded anything");
        }
    }

    /// Mixed fleets: each episode draws its counts in the configured range
    /// from the run's seed; every observation recorded is the episode's own,
    /// padded to the largest fleet; the UAVs an episode lacks are not live
    /// and their actions are not flown; and the set policy acts on a padded
    /// view as on the episode's own, bound to its counts, bit for bit.
    #[test]
    fn mixed_fleets_pad_what_an_episode_lacks() {
        use crate::config::{Architecture, FleetConfig};
        use crate::nets::InputChoice;
        use glide_kernel::pad_local_observation;
        use glide_policy_runtime::{Precision, ScenarioShape};
        let mut cfg = crate::config::TrainConfig {
            scenario: ScenarioConfig::preset("paper-mission").unwrap(),
            architecture: Architecture::Shared,
            actor_input: InputChoice::Entities,
            fleet: FleetConfig {
                min_uavs: Some(1),
                min_mines: Some(0),
                min_targets: Some(1),
            },
            ..crate::config::TrainConfig::default()
        };
        cfg.scenario.set("max_steps", Value::Int(5)).unwrap();
        cfg.ppo.hidden = vec![16, 16];
        cfg.ppo.encoder_width = 8;
        cfg.validate().unwrap();
        let scenario = cfg.scenario.scenario();
        let (layout, model) = (cfg.net_layout(), cfg.model());
        let params = model.init(cfg.seed, -1.0);
        let bytes = model
            .export(&params, scenario.max_accel_mps2, None, Precision::F32)
            .unwrap();
        let policy = Policy::parse(&bytes).unwrap();
        let log_std = params[layout.log_std_range()].to_vec();
        let spec = EnvSpec::of(&cfg);
        let max = spec.fleet.max;
        let envs: Vec<Env> = (0..3).map(|e| Env::new(spec, e).unwrap()).collect();
        let steps = 40;
        let rollout = RolloutSpec {
            layout: &layout,
            policy: &policy,
            log_std: &log_std,
            steps,
            run_seed: cfg.seed,
            teacher: None,
            swerve_weight: 0.0,
        };
        let outs = collect(&mut envs.clone(), &rollout, 2).unwrap();
        let (n, dl, dg) = (max.uavs, layout.local_dim, layout.global_dim);
        let kind = layout.obs_layout();
        let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let mut seen = std::collections::BTreeSet::new();
        for (e, out) in outs.iter().enumerate() {
            let (mut episode, (mut m, mut c)) = (0, spec.mission(e, 0).unwrap());
            for t in 0..steps {
                seen.insert((c.uavs, c.mines, c.targets));
                assert!(spec.fleet.min.fits(&c) && c.fits(&max), "{c:?}");
                let shape = ScenarioShape {
                    num_uavs: c.uavs,
                    num_mines: c.mines,
                    num_targets: c.targets,
                    mission_block: true,
                };
                let bound = policy.for_scenario(&shape).unwrap();
                for i in 0..n {
                    let got = &out.local[(t * n + i) * dl..(t * n + i + 1) * dl];
                    if i >= c.uavs {
                        assert!(got.iter().all(|&x| x == 0.0));
                        assert_eq!(out.live[t * n + i], 0.0);
                        continue;
                    }
                    let mut own = vec![0.0f32; m.view(i).obs_dim()];
                    m.write_local_observation(i, &mut own).unwrap();
                    let mut want = vec![0.0f32; dl];
                    pad_local_observation(&own, c, max, true, &mut want).unwrap();
                    assert_eq!(bits(got), bits(&want), "env {e} step {t} UAV {i}");
                    let (mut padded, mut unpadded) = ([0.0f32; 3], [0.0f32; 3]);
                    let actor = policy.actor_for_uav(i).unwrap();
                    actor.mean(kind, got, &mut padded).unwrap();
                    let actor = bound.actor_for_uav(i).unwrap();
                    actor.mean(kind, &own, &mut unpadded).unwrap();
                    assert_eq!(bits(&padded), bits(&unpadded), "the set policy's action");
                }
                let mut g = vec![0.0f32; m.world().global_obs_dim()];
                m.write_global_observation(&mut g).unwrap();
                let mut want = vec![0.0f32; dg];
                glide_kernel::pad_global_observation(&g, c, max, true, &mut want).unwrap();
                assert_eq!(bits(&out.global[t * dg..(t + 1) * dg]), bits(&want));
                let flown = &out.actions[t * 3 * n..t * 3 * n + 3 * c.uavs];
                let step = m.step(flown).unwrap();
                assert_eq!(out.reward[t].to_bits(), step.outcome.reward.to_bits());
                assert_eq!(out.done[t], step.outcome.end.is_some());
                if out.done[t] {
                    episode += 1;
                    (m, c) = spec.mission(e, episode).unwrap();
                }
            }
        }
        assert!(seen.len() >= 5, "too few fleets drawn: {seen:?}");
    }

    #[test]
    fn evaluation_layouts_that_training_flies_are_found() {
        let cfg = crate::config::TrainConfig::default();
        // The default run (9M steps) never trains on the evaluation layouts.
        assert_eq!(training_layout_among(&cfg, 1_000_000, 500), None);
        let seed = layout_seed(cfg.seed, 3, 12_345);
        assert_eq!(
            training_layout_among(&cfg, seed, 1),
            Some((seed, 3, 12_345))
        );
        assert!(check_evaluation_layouts(&cfg, seed.saturating_sub(2), 5).is_err());
    }
}
