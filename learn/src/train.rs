//! The PPO training loop, CleanRL's `ppo_continuous_action` in shape:
//! rollout, GAE, then epochs of minibatch updates of the clipped objective.
//! The runtime acts (on the exported bytes of the current weights), an
//! engine (`engine::fused` by default, or burn) computes the batched passes
//! and gradients, Adam updates one flat vector.

use std::time::Instant;

use glide_kernel::Scenario;
use glide_policy_runtime::{EncodeError, Policy, Precision};

use crate::checkpoint::{Checkpoint, EnvCheckpoint};
use crate::config::{ClipScope, RatioScope, TeacherChoice, TrainConfig};
use crate::engine::{Batch, Engine, LossConfig, LossStats, Targets, loss};
use crate::error::{Result, TrainError};
use crate::eval::{EpisodeMetrics, Summary};
use crate::model::{Model, Observations};
use crate::nets::NetLayout;
use crate::ppo::{self, Adam, RunningMeanStd};
use crate::rng;
use crate::rollout::{self, Env, EnvRollout};
use crate::shaping::Shaping;
use crate::teacher::Teacher;

/// One row of `metrics.csv`: what one update did.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UpdateRow {
    /// Updates done, this one included.
    pub update: u64,
    /// Environment steps so far.
    pub env_steps: u64,
    /// Environment steps per second of this update (rollout and learning).
    pub steps_per_s: f64,
    /// Seconds spent collecting the rollout.
    pub rollout_s: f64,
    /// Seconds spent in the batched passes and the PPO update.
    pub update_s: f64,
    /// Episodes that ended during the rollout, and their means.
    pub episodes: Summary,
    /// Mean clipped surrogate loss over the minibatches.
    pub policy_loss: f64,
    /// Mean value loss.
    pub value_loss: f64,
    /// Mean entropy.
    pub entropy: f64,
    /// Mean approximate KL divergence.
    pub approx_kl: f64,
    /// Mean clip fraction.
    pub clip_fraction: f64,
    /// Explained variance of the rollout's values.
    pub explained_variance: f64,
    /// Mean gradient norm before clipping.
    pub grad_norm: f64,
    /// The teacher term's weight in this update (0 without a teacher).
    pub teacher_coef: f64,
    /// Mean teacher term before its weight, `mean_i sum_j m (mu - a*)^2 / 2`
    /// (0 without a teacher).
    pub teacher_loss: f64,
    /// UAV-steps of the rollout in which the UAV was live (not a metrics
    /// column: `glide bench-train` counts the arithmetic with it).
    pub live_uav_steps: u64,
}

impl UpdateRow {
    /// Columns whose values depend on wall-clock time.
    pub const TIMING_COLUMNS: [usize; 3] = [2, 3, 4];

    /// The CSV line (no newline), in the order of [`crate::metrics::CSV_COLUMNS`].
    /// Means of zero episodes are empty cells.
    pub fn csv(&self) -> String {
        let e = &self.episodes;
        let ep = |v: f64| {
            if e.episodes == 0 {
                String::new()
            } else {
                format!("{v}")
            }
        };
        let mission = |f: fn(&crate::eval::MissionSummary) -> f64| {
            e.mission
                .as_ref()
                .map_or(String::new(), |m| format!("{}", f(m)))
        };
        format!(
            "{},{},{:.1},{:.4},{:.4},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            self.update,
            self.env_steps,
            self.steps_per_s,
            self.rollout_s,
            self.update_s,
            e.episodes,
            ep(e.episode_return),
            ep(e.steps),
            ep(e.targets_destroyed),
            ep(e.mines_triggered),
            ep(e.mines_discovered),
            ep(e.live_uavs),
            ep(e.task_time_s),
            self.policy_loss,
            self.value_loss,
            self.entropy,
            self.approx_kl,
            self.clip_fraction,
            self.explained_variance,
            self.grad_norm,
            self.teacher_coef,
            self.teacher_loss,
            mission(|m| m.success),
            mission(|m| m.time_s),
            mission(|m| m.uavs_home),
            mission(|m| m.energy_used_kj),
        )
    }
}

/// A training run in memory.
pub struct Trainer {
    cfg: TrainConfig,
    scenario: Scenario,
    /// The networks: their layout, inputs and export.
    model: Box<dyn Model>,
    /// The backend of the model's passes.
    engine: Box<dyn Engine>,
    pool: std::sync::Arc<rayon::ThreadPool>,
    params: Vec<f32>,
    adam: Adam,
    envs: Vec<Env>,
    reward_rms: RunningMeanStd,
    reward_returns: Vec<f64>,
    /// Statistics of the returns the critic is trained on (value normalization).
    value_rms: RunningMeanStd,
    updates: u64,
    threads: usize,
    /// Buffers of the update, kept between updates: allocating them afresh
    /// faulted in zeroed pages every update (5-10% of an update, measured).
    scratch: Scratch,
    /// The teacher, when the configuration names one.
    teacher: Option<Teacher>,
    /// The learner's reward shaping, when the configuration names a potential.
    shaping: Option<Shaping>,
}

/// `count` environments in a vector of exactly that capacity: an `Env`
/// holds a whole mission (about 225 KB), and a vector grown by doubling
/// would hold the old and the new buffer at once while it copies.
fn exactly(count: usize, mut make: impl FnMut(usize) -> Result<Env>) -> Result<Vec<Env>> {
    let mut envs = Vec::with_capacity(count);
    for e in 0..count {
        envs.push(make(e)?);
    }
    Ok(envs)
}

/// Samples a rollout is evaluated in at a time by the fused engine (old
/// log-probabilities and values): its activations then hold at most this
/// many rows however long the rollout. A row's outputs do not depend on the
/// rows evaluated beside it (`chunked_evaluation_has_the_bits_of_one_pass`),
/// so the chunks change no bit. burn's do, by an ulp or so: it evaluates
/// the rollout in one pass, as before.
pub(crate) const EVAL_CHUNK_ROWS: usize = 4096;

/// The update's reusable buffers (their contents never outlive one update).
#[derive(Default)]
struct Scratch {
    rollout: Rollout,
    full: Batch,
    minibatch: Batch,
    grad: Vec<f32>,
}

/// The rollout of all environments, flattened environment-major (sample `e * T + t`).
#[derive(Default)]
struct Rollout {
    samples: usize,
    global: Vec<f32>,
    local: Vec<f32>,
    actions: Vec<f32>,
    mask: Vec<f32>,
    /// The teacher's actions (empty without a teacher this update).
    teacher: Vec<f32>,
    /// Their weights (empty without a swerve weight).
    teacher_weight: Vec<f32>,
}

impl Trainer {
    /// A fresh run of a valid configuration.
    pub fn new(cfg: TrainConfig) -> Result<Self> {
        cfg.validate()?;
        let engine = cfg.model().engine(cfg.engine);
        Self::with_engine(cfg, engine)
    }

    /// A fresh run whose batched passes run on `engine` (built for
    /// [`TrainConfig::net_layout`] of this configuration), e.g. the fused engine on a
    /// chosen instruction set.
    pub fn with_engine(cfg: TrainConfig, engine: Box<dyn Engine>) -> Result<Self> {
        cfg.validate()?;
        let scenario = cfg.scenario.scenario();
        let model = cfg.model();
        let layout = model.layout().clone();
        if *engine.layout() != layout {
            return Err(TrainError::Other(
                "the engine's networks do not match the configuration".into(),
            ));
        }
        let params = model.init(cfg.seed, cfg.ppo.init_log_std as f32);
        let spec = rollout::EnvSpec::of(&cfg);
        let envs = exactly(cfg.ppo.num_envs, |e| Env::new(spec, e))?;
        let threads = match cfg.threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        };
        Ok(Self {
            adam: Adam::new(layout.len, cfg.ppo.adam_eps as f32),
            reward_returns: vec![0.0; cfg.ppo.num_envs],
            model,
            engine,
            pool: std::sync::Arc::new(
                rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .map_err(|e| {
                        TrainError::Other(format!("cannot start {threads} threads: {e}"))
                    })?,
            ),
            scenario,
            params,
            envs,
            reward_rms: RunningMeanStd::default(),
            value_rms: RunningMeanStd::default(),
            updates: 0,
            threads,
            scratch: Scratch::default(),
            teacher: match cfg.teacher.policy {
                TeacherChoice::None => None,
                TeacherChoice::Planner => Some(Teacher::Planner(
                    glide_eval::planner::Planner::new(&scenario)
                        .with_side_shift(cfg.teacher.side_shift_m as f32),
                )),
                TeacherChoice::Scripted => Some(Teacher::Scripted(
                    glide_kernel::scripted::ScriptedPilot::for_scenario(&scenario),
                )),
            },
            shaping: Shaping::new(&cfg.shaping, &layout, cfg.ppo.gamma),
            cfg,
        })
    }

    /// A run continued from a checkpoint; `cfg` may differ only in `total_steps`
    /// and `threads`.
    pub fn resume(cfg: TrainConfig, ckpt: Checkpoint) -> Result<Self> {
        let bad = |problem: String| TrainError::Checkpoint {
            path: None,
            problem,
        };
        let saved = TrainConfig::from_saved_toml(&ckpt.config_toml)
            .map_err(|e| bad(format!("its configuration does not parse: {e}")))?;
        let differences = saved.resume_differences(&cfg);
        if !differences.is_empty() {
            let show = |v: &Option<String>| v.clone().unwrap_or_else(|| "absent".into());
            let fields: Vec<String> = differences
                .iter()
                .map(|d| {
                    format!(
                        "{} ({} in the checkpoint, {} here)",
                        d.field,
                        show(&d.this),
                        show(&d.other)
                    )
                })
                .collect();
            return Err(bad(format!(
                "the configuration differs from the checkpoint's in {}; only total_steps and threads may change on resume",
                fields.join(", ")
            )));
        }
        let mut t = Self::new(cfg)?;
        if ckpt.params.len() != t.params.len() || ckpt.envs.len() != t.envs.len() {
            return Err(bad(
                "the checkpoint does not match this configuration's networks".into(),
            ));
        }
        t.params = ckpt.params;
        t.adam = ckpt.adam;
        t.reward_rms = ckpt.reward_rms;
        t.reward_returns = ckpt.reward_returns;
        t.value_rms = ckpt.value_rms;
        t.updates = ckpt.updates;
        // The fresh environments go before the restored ones are built:
        // both at once would hold twice the missions.
        t.envs = Vec::new();
        let spec = rollout::EnvSpec::of(&t.cfg);
        t.envs = exactly(ckpt.envs.len(), |i| {
            let e = &ckpt.envs[i];
            Env::restore(spec, i, e.episode, e.steps, &e.episode_actions)
        })?;
        Ok(t)
    }

    /// The state to save.
    pub fn checkpoint(&self) -> Checkpoint {
        Checkpoint {
            config_toml: self.cfg.to_toml(),
            updates: self.updates,
            params: self.params.clone(),
            adam: self.adam.clone(),
            reward_rms: self.reward_rms,
            reward_returns: self.reward_returns.clone(),
            value_rms: self.value_rms,
            envs: self
                .envs
                .iter()
                .map(|e| EnvCheckpoint {
                    episode: e.episode,
                    steps: e.steps,
                    episode_actions: e.episode_actions.clone(),
                })
                .collect(),
        }
    }

    /// The configuration.
    pub fn config(&self) -> &TrainConfig {
        &self.cfg
    }

    /// Updates done.
    pub fn updates(&self) -> u64 {
        self.updates
    }

    /// Whether `total_steps` is reached.
    pub fn finished(&self) -> bool {
        self.updates >= self.cfg.num_updates()
    }

    /// The current parameters.
    pub fn params(&self) -> &[f32] {
        &self.params
    }

    /// The network layout.
    pub fn layout(&self) -> &NetLayout {
        self.model.layout()
    }

    /// The f32 policy file of the current weights (all actors, or UAV
    /// `only`'s): what the rollouts run.
    pub fn policy_bytes(&self, only: Option<usize>) -> Vec<u8> {
        self.policy_bytes_as(only, Precision::F32)
            .expect("the layout always encodes as f32")
    }

    /// The policy file of the current weights at `precision`; int8 refuses
    /// non-finite weights.
    pub(crate) fn policy_bytes_as(
        &self,
        only: Option<usize>,
        precision: Precision,
    ) -> Result<Vec<u8>, EncodeError> {
        self.model
            .export(&self.params, self.scenario.max_accel_mps2, only, precision)
    }

    /// Flattens the environments' rollouts into `r` (its buffers reused).
    fn flatten(&self, outs: &[EnvRollout], r: &mut Rollout) {
        let n = self.layout().num_uavs;
        r.samples = 0;
        r.global.clear();
        r.local.clear();
        r.actions.clear();
        r.mask.clear();
        r.teacher.clear();
        r.teacher_weight.clear();
        // Exactly what the rollout needs: growth by doubling would hold up
        // to twice that (`TrainConfig::update_memory_bytes` counts on it).
        let total = |f: fn(&EnvRollout) -> usize| outs.iter().map(f).sum::<usize>();
        r.global.reserve_exact(total(|o| o.global.len()));
        r.local.reserve_exact(total(|o| o.local.len()));
        r.actions.reserve_exact(total(|o| o.actions.len()));
        r.teacher.reserve_exact(total(|o| o.teacher.len()));
        r.teacher_weight
            .reserve_exact(total(|o| o.teacher_weight.len()));
        r.mask.reserve_exact(3 * total(|o| o.live.len()));
        for o in outs {
            r.samples += o.reward.len();
            r.global.extend_from_slice(&o.global);
            r.local.extend_from_slice(&o.local);
            r.actions.extend_from_slice(&o.actions);
            r.teacher.extend_from_slice(&o.teacher);
            r.teacher_weight.extend_from_slice(&o.teacher_weight);
            for live in o.live.chunks_exact(n) {
                for &x in live {
                    r.mask.extend_from_slice(&[x, x, x]);
                }
            }
        }
    }

    /// Gathers samples `idx` of the rollout into `b` (its buffers reused),
    /// rows copied in parallel.
    fn gather(&self, r: &Rollout, idx: &[usize], b: &mut Batch) {
        use rayon::prelude::*;
        /// Rows `idx` of `src` (rows of `width` values) into `dst`, in order.
        fn rows_of(src: &[f32], width: usize, idx: &[usize], dst: &mut Vec<f32>) {
            dst.resize(idx.len() * width, 0.0);
            dst.par_chunks_mut(width)
                .zip(idx)
                .with_min_len(64)
                .for_each(|(d, &s)| d.copy_from_slice(&src[s * width..(s + 1) * width]));
        }
        let l = self.layout();
        let (n, dg) = (l.num_uavs, l.global_dim);
        b.rows = idx.len();
        rows_of(&r.global, dg, idx, &mut b.global_obs);
        rows_of(&r.actions, 3 * n, idx, &mut b.actions);
        rows_of(&r.mask, 3 * n, idx, &mut b.mask);
        let obs = Observations {
            global: &r.global,
            local: &r.local,
        };
        self.model.actor_inputs(obs, idx, &mut b.actor_obs);
    }

    /// One rollout and one PPO update.
    pub fn update(&mut self) -> Result<UpdateRow> {
        let start = Instant::now();
        let p = self.cfg.ppo.clone();
        let l = self.layout().clone();
        let bytes = self.policy_bytes(None);
        let policy = Policy::parse(&bytes)?;
        let log_std = self.params[l.log_std_range()].to_vec();
        let steps_before: u64 = self.envs.iter().map(|e| e.steps).sum();
        let teacher_coef = self.cfg.teacher.coef_at(steps_before);
        let spec = rollout::RolloutSpec {
            layout: &l,
            policy: &policy,
            log_std: &log_std,
            steps: p.num_steps,
            run_seed: self.cfg.seed,
            teacher: self.teacher.as_ref().filter(|_| teacher_coef > 0.0),
            swerve_weight: self.cfg.teacher.swerve_weight as f32,
        };
        let outs = rollout::collect(&mut self.envs, &spec, self.threads)?;
        let rollout_s = start.elapsed().as_secs_f64();
        crate::pause::reached(crate::pause::Point::Update);
        let learn_start = Instant::now();
        let pool = self.pool.clone();
        let learned = pool.install(|| self.learn(&outs, teacher_coef as f32));
        let update_s = learn_start.elapsed().as_secs_f64();
        let episodes: Vec<EpisodeMetrics> = outs.iter().flat_map(|o| o.episodes.clone()).collect();
        let env_steps = self.envs.iter().map(|e| e.steps).sum();
        let samples = p.batch_size();
        let live_uav_steps = outs
            .iter()
            .map(|o| o.live.iter().filter(|&&x| x > 0.0).count() as u64)
            .sum();
        Ok(UpdateRow {
            update: self.updates,
            env_steps,
            live_uav_steps,
            steps_per_s: samples as f64 / start.elapsed().as_secs_f64(),
            rollout_s,
            update_s,
            episodes: Summary::of(&episodes),
            ..learned
        })
    }

    /// GAE and the epochs of minibatch updates on one rollout; the row's
    /// learning columns. CleanRL's order: scale the rewards, evaluate the
    /// rollout, GAE, then minibatch epochs.
    fn learn(&mut self, outs: &[EnvRollout], teacher_coef: f32) -> UpdateRow {
        let mut rewards = self.scale_rewards(outs, self.shaped_rewards(outs));
        let mut scratch = std::mem::take(&mut self.scratch);
        self.flatten(outs, &mut scratch.rollout);
        let t = self.rollout_targets(outs, &mut scratch, &mut rewards);
        let (sum, grad_norm, minibatches) = self.optimize(&t, &mut scratch, teacher_coef);
        self.scratch = scratch;
        let m = minibatches.max(1) as f64;
        self.updates += 1;
        UpdateRow {
            update: self.updates,
            policy_loss: sum.policy_loss / m,
            value_loss: sum.value_loss / m,
            entropy: sum.entropy / m,
            approx_kl: sum.approx_kl / m,
            clip_fraction: sum.clip_fraction / m,
            explained_variance: ppo::explained_variance(&t.values, &t.returns),
            grad_norm: grad_norm / m,
            teacher_coef: f64::from(teacher_coef),
            teacher_loss: sum.teacher_loss / m,
            ..UpdateRow::default()
        }
    }

    /// Each environment's rewards as the learner sees them: the kernel's,
    /// plus the shaping term where the configuration names a potential
    /// (summed in f64, rounded once to f32).
    fn shaped_rewards(&self, outs: &[EnvRollout]) -> Vec<Vec<f32>> {
        let Some(shaping) = &self.shaping else {
            return outs.iter().map(|o| o.reward.clone()).collect();
        };
        outs.iter()
            .map(|o| {
                let terms = shaping.terms(&o.global, &o.done, &o.truncated, &o.next_global);
                o.reward
                    .iter()
                    .zip(terms)
                    .map(|(&r, f)| (f64::from(r) + f) as f32)
                    .collect()
            })
            .collect()
    }

    /// `rewards` (the learner's, in (environment, step) order) scaled by the
    /// running standard deviation of their discounted return (gym's
    /// NormalizeReward), stepping through them in (step, environment) order.
    fn scale_rewards(&mut self, outs: &[EnvRollout], mut rewards: Vec<Vec<f32>>) -> Vec<Vec<f32>> {
        let p = &self.cfg.ppo;
        if !p.normalize_reward {
            return rewards;
        }
        for t in 0..p.num_steps {
            let rets: Vec<f64> = (0..p.num_envs)
                .map(|e| {
                    self.reward_returns[e] =
                        self.reward_returns[e] * p.gamma + rewards[e][t] as f64;
                    self.reward_returns[e]
                })
                .collect();
            self.reward_rms.update(&rets);
            let scale = 1.0 / (self.reward_rms.var + 1e-8).sqrt();
            for (e, (out, scaled)) in outs.iter().zip(rewards.iter_mut()).enumerate() {
                scaled[t] = (scaled[t] as f64 * scale) as f32;
                if out.done[t] {
                    self.reward_returns[e] = 0.0;
                }
            }
        }
        rewards
    }

    /// The rollout's old log-probabilities and values, and its advantages and
    /// returns (GAE, bootstrapping truncated episodes from their final state);
    /// `rewards` gain the bootstrap terms.
    fn rollout_targets(
        &mut self,
        outs: &[EnvRollout],
        scratch: &mut Scratch,
        rewards: &mut [Vec<f32>],
    ) -> RolloutTargets {
        let p = self.cfg.ppo.clone();
        let (steps, gamma) = (p.num_steps, p.gamma as f32);
        let r = &scratch.rollout;
        // An engine whose rows depend on their neighbours keeps its one
        // pass (and its bits).
        let chunk = if self.engine.rows_independent() {
            EVAL_CHUNK_ROWS
        } else {
            usize::MAX
        };
        let (raw_values, per_uav_log_prob) = self.evaluate_in_chunks(r, &mut scratch.full, chunk);
        let old_log_prob = match p.ratio {
            RatioScope::PerUav => per_uav_log_prob,
            RatioScope::Joint => loss::joint(&per_uav_log_prob, self.layout().num_uavs),
        };
        let values = self.critic_to_returns(raw_values.clone());
        let next: Vec<f32> = outs.iter().flat_map(|o| o.next_global.clone()).collect();
        let next_values = self.engine.values_of(&self.params, &next);
        let next_values = self.critic_to_returns(next_values);
        let finals: Vec<f32> = outs
            .iter()
            .flat_map(|o| o.truncated.iter().flat_map(|(_, g)| g.clone()))
            .collect();
        let final_values = self.engine.values_of(&self.params, &finals);
        let final_values = self.critic_to_returns(final_values);
        let mut k = 0;
        for (e, o) in outs.iter().enumerate() {
            for (t, _) in &o.truncated {
                rewards[e][*t] += gamma * final_values[k];
                k += 1;
            }
        }
        let mut advantages = Vec::with_capacity(r.samples);
        let mut returns = Vec::with_capacity(r.samples);
        for (e, o) in outs.iter().enumerate() {
            let v = &values[e * steps..(e + 1) * steps];
            let lambda = p.gae_lambda as f32;
            let (a, ret) = ppo::gae(&rewards[e], v, &o.done, next_values[e], gamma, lambda);
            advantages.extend(a);
            returns.extend(ret);
        }
        let (value_targets, old_values) = self.critic_targets(&returns, raw_values, &values);
        RolloutTargets {
            per_sample: old_log_prob.len() / r.samples.max(1),
            old_log_prob,
            old_values,
            value_targets,
            advantages,
            values,
            returns,
        }
    }

    /// The rollout's values `[samples]` and per-UAV log-probabilities
    /// `[samples, N]` under the current parameters, `chunk` samples at a
    /// time through `full`.
    fn evaluate_in_chunks(
        &mut self,
        r: &Rollout,
        full: &mut Batch,
        chunk: usize,
    ) -> (Vec<f32>, Vec<f32>) {
        let mut values = Vec::with_capacity(r.samples);
        let mut log_probs = Vec::with_capacity(r.samples * self.layout().num_uavs);
        let all: Vec<usize> = (0..r.samples).collect();
        for idx in all.chunks(chunk.max(1)) {
            self.gather(r, idx, full);
            let (v, lp) = self.engine.evaluate(&self.params, full);
            values.extend_from_slice(&v);
            log_probs.extend_from_slice(&lp);
        }
        (values, log_probs)
    }

    /// The critic's outputs in return units (value normalization undone).
    fn critic_to_returns(&self, v: Vec<f32>) -> Vec<f32> {
        let (v_mean, v_std) = if self.cfg.ppo.normalize_value {
            (self.value_rms.mean, (self.value_rms.var + 1e-8).sqrt())
        } else {
            (0.0, 1.0)
        };
        v.into_iter()
            .map(|x| (x as f64 * v_std + v_mean) as f32)
            .collect()
    }

    /// The critic's targets and old values in its own units: normalized by
    /// the running statistics of the returns (updated here) or as they are.
    fn critic_targets(
        &mut self,
        returns: &[f32],
        raw_values: Vec<f32>,
        values: &[f32],
    ) -> (Vec<f32>, Vec<f32>) {
        if !self.cfg.ppo.normalize_value {
            return (returns.to_vec(), values.to_vec());
        }
        self.value_rms
            .update(&returns.iter().map(|&x| x as f64).collect::<Vec<_>>());
        let (m, sd) = (self.value_rms.mean, (self.value_rms.var + 1e-8).sqrt());
        let t = returns
            .iter()
            .map(|&x| ((x as f64 - m) / sd) as f32)
            .collect();
        (t, raw_values)
    }

    /// This update's learning rate (annealed linearly to 0 over the run, or constant).
    fn learning_rate(&self) -> f32 {
        let p = &self.cfg.ppo;
        if p.anneal_lr {
            let frac = 1.0 - self.updates as f64 / self.cfg.num_updates() as f64;
            (p.learning_rate * frac) as f32
        } else {
            p.learning_rate as f32
        }
    }

    /// The epochs of minibatch steps: loss and gradient, clip, Adam. Returns
    /// the summed statistics, the summed gradient norms and the minibatches.
    fn optimize(
        &mut self,
        t: &RolloutTargets,
        scratch: &mut Scratch,
        teacher_coef: f32,
    ) -> (LossStats, f64, usize) {
        let p = self.cfg.ppo.clone();
        let networks = self.layout().networks();
        let loss_cfg = LossConfig {
            clip: p.clip_coef as f32,
            clip_value: p.clip_vloss,
            ent_coef: p.ent_coef as f32,
            vf_coef: p.vf_coef as f32,
            per_uav_ratio: p.ratio == RatioScope::PerUav,
            teacher_coef,
            exact_value_clip: self.cfg.engine_version >= 2,
        };
        let lr = self.learning_rate();
        let mut sum = LossStats::default();
        let Scratch {
            rollout: r,
            minibatch: batch,
            grad,
            ..
        } = scratch;
        // Every value is overwritten by the engine before it is read.
        grad.resize(self.layout().len, 0.0);
        let (mut grad_norm, mut minibatches) = (0.0f64, 0);
        for epoch in 0..p.update_epochs {
            let key = rng::key(self.cfg.seed, &[30, self.updates, epoch as u64]);
            let order = rng::permutation(r.samples, key);
            for idx in order.chunks(p.minibatch_size) {
                self.gather(r, idx, batch);
                let mut targets = t.minibatch(idx, p.norm_adv);
                if !r.teacher.is_empty() {
                    let n3 = 3 * self.layout().num_uavs;
                    targets.teacher_action = idx
                        .iter()
                        .flat_map(|&s| &r.teacher[s * n3..(s + 1) * n3])
                        .copied()
                        .collect();
                    if !r.teacher_weight.is_empty() {
                        targets.teacher_weight = idx
                            .iter()
                            .flat_map(|&s| &r.teacher_weight[s * n3..(s + 1) * n3])
                            .copied()
                            .collect();
                    }
                }
                let stats =
                    self.engine
                        .loss_and_grad(&self.params, batch, &targets, &loss_cfg, grad);
                let max = p.max_grad_norm as f32;
                grad_norm += match p.grad_clip {
                    ClipScope::Global => ppo::clip_grad_norm(grad, max),
                    ClipScope::PerNetwork => ppo::clip_grad_norm_per_group(grad, &networks, max),
                } as f64;
                self.adam.step(&mut self.params, grad, lr);
                if p.max_log_std < f64::INFINITY {
                    let max = p.max_log_std;
                    let log_std = self.layout().log_std_range();
                    for x in &mut self.params[log_std] {
                        *x = x.min(max as f32);
                    }
                }
                sum.policy_loss += stats.policy_loss;
                sum.value_loss += stats.value_loss;
                sum.entropy += stats.entropy;
                sum.approx_kl += stats.approx_kl;
                sum.clip_fraction += stats.clip_fraction;
                sum.teacher_loss += stats.teacher_loss;
                minibatches += 1;
            }
        }
        (sum, grad_norm, minibatches)
    }
}

/// What PPO trains towards on one rollout, per sample.
struct RolloutTargets {
    /// Old log-probabilities: one per sample (joint ratio) or per UAV and sample.
    old_log_prob: Vec<f32>,
    /// Log-probabilities per sample.
    per_sample: usize,
    /// Old critic outputs, in the critic's units.
    old_values: Vec<f32>,
    /// The critic's targets, in its units.
    value_targets: Vec<f32>,
    /// GAE advantages.
    advantages: Vec<f32>,
    /// Critic outputs in return units.
    values: Vec<f32>,
    /// Returns (advantages + values).
    returns: Vec<f32>,
}

impl RolloutTargets {
    /// The targets of the samples `idx`, advantages normalized per minibatch
    /// when `norm_adv`.
    fn minibatch(&self, idx: &[usize], norm_adv: bool) -> Targets {
        let mut adv: Vec<f32> = idx.iter().map(|&s| self.advantages[s]).collect();
        if norm_adv && adv.len() > 1 {
            let m = adv.iter().map(|&a| a as f64).sum::<f64>() / adv.len() as f64;
            let var =
                adv.iter().map(|&a| (a as f64 - m).powi(2)).sum::<f64>() / (adv.len() - 1) as f64;
            let sd = var.sqrt() + 1e-8;
            adv.iter_mut()
                .for_each(|a| *a = ((*a as f64 - m) / sd) as f32);
        }
        let k = self.per_sample;
        Targets {
            old_log_prob: idx
                .iter()
                .flat_map(|&s| &self.old_log_prob[s * k..(s + 1) * k])
                .copied()
                .collect(),
            old_value: idx.iter().map(|&s| self.old_values[s]).collect(),
            advantage: adv,
            ret: idx.iter().map(|&s| self.value_targets[s]).collect(),
            teacher_action: Vec::new(),
            teacher_weight: Vec::new(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glide_policy_runtime::Architecture;

    /// The fused engine's old log-probabilities and values of a rollout
    /// evaluated in chunks are bit for bit those of one pass, for every
    /// architecture, with dead UAVs (whose rows it skips) among the rows.
    #[test]
    fn chunked_evaluation_has_the_bits_of_one_pass() {
        for architecture in Architecture::ALL {
            let mut cfg = TrainConfig {
                architecture,
                threads: 1,
                ..TrainConfig::default()
            };
            for (field, n) in [("uavs", 3), ("mines", 2), ("targets", 2)] {
                cfg.scenario
                    .set(field, glide_kernel::spec::Value::Int(n))
                    .unwrap();
            }
            cfg.ppo.hidden = vec![24, 16];
            let mut t = Trainer::new(cfg).unwrap();
            let l = t.layout().clone();
            let (n, samples) = (l.num_uavs, 301);
            let mut rng = 0x9e37_79b9_7f4a_7c15u64;
            let mut next = || {
                rng ^= rng << 13;
                rng ^= rng >> 7;
                rng ^= rng << 17;
                (rng >> 40) as f32 / (1u64 << 23) as f32 - 1.0
            };
            let mut r = Rollout {
                samples,
                global: (0..samples * l.global_dim).map(|_| next()).collect(),
                local: (0..samples * n * l.local_dim).map(|_| next()).collect(),
                actions: (0..samples * 3 * n).map(|_| 2.0 * next()).collect(),
                ..Rollout::default()
            };
            // Every fourth UAV-sample dead, its three components masked.
            r.mask = (0..samples * n)
                .flat_map(|k| [f32::from(k % 4 != 1); 3])
                .collect();
            let mut full = Batch::default();
            let whole = t.evaluate_in_chunks(&r, &mut full, usize::MAX);
            for chunk in [1, 7, 64, 300] {
                let chunked = t.evaluate_in_chunks(&r, &mut full, chunk);
                let bits = |v: &[f32]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                assert_eq!(
                    bits(&whole.0),
                    bits(&chunked.0),
                    "{architecture:?} values, chunk {chunk}"
                );
                assert_eq!(
                    bits(&whole.1),
                    bits(&chunked.1),
                    "{architecture:?} log-probs, chunk {chunk}"
                );
            }
        }
    }
}
