//! `glide bench-train`: the training throughput of a configuration, rollout
//! and update timed apart, and the update's arithmetic rate.

use std::fmt;

use glide_learn::config::{MAX_TOTAL_STEPS, TrainConfig};
use glide_learn::engine::{EngineKind, fused, profile};
use glide_learn::error::Result;
use glide_learn::train::Trainer;

/// Mean timings of the timed updates (after one warm-up update).
#[derive(Clone, Debug, PartialEq)]
pub struct BenchReport {
    /// Environment steps per update.
    pub steps: usize,
    /// The warm-up update, seconds.
    pub warm_up_s: f64,
    /// Rollout per update, seconds.
    pub rollout_s: f64,
    /// PPO update per update, seconds.
    pub update_s: f64,
    /// Floating-point operations of one PPO update (counted below).
    pub update_flops: f64,
    /// The share of UAV-steps whose actor rows were computed: the fused
    /// engine runs D-GLIDE's actors on the live UAVs' rows alone (1 for
    /// C-GLIDE, whose rows hold every UAV, and for the burn engine).
    pub actor_row_share: f64,
    /// With `profile`: the timed updates' matrix-product regions, slowest first.
    pub regions: Vec<profile::Row>,
    /// Timed updates.
    pub updates: u64,
}

/// Sets of product shapes `--profile` lists one by one (the slowest).
const LISTED_REGIONS: usize = 20;

/// Trains `cfg` (its `total_steps` ignored) for one warm-up update and then
/// `updates` timed ones, writing nothing; with `profile`, the fused engine's
/// matrix-product regions of the timed updates are timed too.
pub fn bench_train(mut cfg: TrainConfig, updates: u64, profile: bool) -> Result<BenchReport> {
    cfg.total_steps = MAX_TOTAL_STEPS;
    let mut t = Trainer::new(cfg.clone())?;
    let warm = t.update()?;
    if profile {
        profile::start();
    }
    let (mut rollout, mut update, mut live) = (0.0, 0.0, 0.0);
    let timed = (0..updates).try_for_each(|_| {
        let r = t.update()?;
        rollout += r.rollout_s;
        update += r.update_s;
        live += r.live_uav_steps as f64;
        Ok::<_, glide_learn::error::TrainError>(())
    });
    let regions = if profile { profile::stop() } else { Vec::new() };
    timed?;
    let n = updates.max(1) as f64;
    let steps = cfg.ppo.batch_size();
    let l = t.layout();
    let (actor, critic) = l.multiply_adds_per_sample();
    let (actor0, critic0) = l.first_layer_multiply_adds_per_sample();
    // The fused engine runs D-GLIDE's actors on the live UAVs' rows alone.
    let actor_row_share = if cfg.engine == EngineKind::Fused && fused::runs_live_rows_only(l) {
        live / n / (steps * l.num_uavs) as f64
    } else {
        1.0
    };
    // Per sample and epoch: the forward pass, the weight gradients (as many
    // multiply-adds) and the input gradients (as many, but for the first
    // layers, which need none); plus the rollout-wide evaluation pass; 2
    // FLOPs per multiply-add.
    let all = actor as f64 * actor_row_share + critic as f64;
    let first = actor0 as f64 * actor_row_share + critic0 as f64;
    let per_sample = cfg.ppo.update_epochs as f64 * (3.0 * all - first) + all;
    Ok(BenchReport {
        steps,
        warm_up_s: warm.rollout_s + warm.update_s,
        rollout_s: rollout / n,
        update_s: update / n,
        update_flops: 2.0 * per_sample * steps as f64,
        actor_row_share,
        regions,
        updates,
    })
}

impl fmt::Display for BenchReport {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let steps = self.steps as f64;
        writeln!(f, "warm-up update {:.2} s", self.warm_up_s)?;
        writeln!(
            f,
            "per update of {} steps: rollout {:.3} s ({:.0} steps/s), update {:.3} s, total {:.3} s",
            self.steps,
            self.rollout_s,
            steps / self.rollout_s,
            self.update_s,
            self.rollout_s + self.update_s
        )?;
        writeln!(
            f,
            "training throughput {:.0} env steps/s; update {:.1} GFLOP/s",
            steps / (self.rollout_s + self.update_s),
            self.update_flops / self.update_s / 1e9
        )?;
        if self.actor_row_share < 1.0 {
            writeln!(
                f,
                "(the actors ran on the live UAVs' rows: {:.1}% of the UAV-steps)",
                100.0 * self.actor_row_share
            )?;
        }
        if self.regions.is_empty() {
            return Ok(());
        }
        let n = self.updates.max(1) as f64;
        writeln!(
            f,
            "matrix-product regions per update: time, rate, regions run, and each product's m x k x n and epilogue:"
        )?;
        let mut total = 0.0;
        // The actors' live rows vary by minibatch, so D-GLIDE's regions come
        // in hundreds of shapes: the slowest are listed, the rest summed.
        let (listed, rest) = self
            .regions
            .split_at(self.regions.len().min(LISTED_REGIONS));
        for r in listed {
            total += r.seconds;
            let shapes: Vec<String> = r
                .shapes
                .iter()
                .map(|s| format!("{}x{}x{} {}", s.m, s.k, s.n, s.epilogue))
                .collect();
            writeln!(
                f,
                "  {:>7.1} ms {:>6.1} GFLOP/s {:>5.1}x  {}",
                r.seconds / n * 1e3,
                r.flops() / r.seconds / 1e9,
                r.calls as f64 / n,
                shapes.join(", ")
            )?;
        }
        if !rest.is_empty() {
            let (seconds, flops) = rest
                .iter()
                .fold((0.0, 0.0), |(s, f), r| (s + r.seconds, f + r.flops()));
            total += seconds;
            writeln!(
                f,
                "  {:>7.1} ms {:>6.1} GFLOP/s in {} other sets of shapes",
                seconds / n * 1e3,
                flops / seconds / 1e9,
                rest.len()
            )?;
        }
        writeln!(
            f,
            "  {:>7.1} ms in matrix products, {:.1} ms elsewhere in the update",
            total / n * 1e3,
            (self.update_s - total / n).max(0.0) * 1e3
        )
    }
}
