//! The PPO loss of a minibatch and its gradient with respect to the actor
//! means, the log-stds and the values, by hand (the formulas of
//! [`crate::ppo`], differentiated). Plain f32 in a fixed order, `libm` for
//! `exp`, so the bits do not depend on the machine.
//!
//! Per sample `i` and action component `j` (mask `m`, `s = exp(log_std)`):
//! `z = (a - mu) / s`, `log p_i = sum_j m (-z^2 / 2 - log s - log sqrt(2 pi))`,
//! `r_i = exp(log p_i - old_i)`; the loss is
//! `mean_i max(-A_i r_i, -A_i clip(r_i)) - ent_coef mean_i H_i + vf_coef L_v`.
//! With per-UAV ratios (MAPPO), each live UAV k has its own
//! `r_ik = exp(log p_ik - old_ik)`, and the surrogate is the mean over live
//! (sample, UAV) pairs.
//!
//! With a teacher ([`Targets::teacher_action`], `a*`), the loss adds
//! `teacher_coef mean_i sum_j w_ij m (mu_ij - a*_ij)^2 / 2`: the means are
//! pulled towards the teacher's actions on the learner's own states
//! (DAgger's data, kickstarting's decaying term), the stds left to PPO; the
//! weights `w` ([`Targets::teacher_weight`]) are 1 unless the swerve weight
//! makes the states where known mines bend the teacher's command count more.

use super::{Batch, LossConfig, LossStats, Targets};

const LOG_SQRT_2PI: f32 = 0.918_938_5;

/// Gradients of the loss.
#[derive(Clone, Debug, Default)]
pub(crate) struct LossGrad {
    /// d loss / d mean, `[rows, 3N]`.
    pub means: Vec<f32>,
    /// d loss / d value, `[rows]`.
    pub values: Vec<f32>,
    /// d loss / d log_std, `[3N]`.
    pub log_std: Vec<f32>,
}

/// Per-UAV log-probabilities `[rows, N]` of the batch's actions (0 for a
/// UAV that was dead), each the sum of its 3 components in order.
pub(crate) fn log_probs(means: &[f32], log_std: &[f32], batch: &Batch) -> Vec<f32> {
    let n3 = log_std.len();
    let inv_std: Vec<f32> = log_std.iter().map(|&l| libm::expf(-l)).collect();
    let mut out = Vec::with_capacity(batch.rows * n3 / 3);
    for i in 0..batch.rows {
        for k in 0..n3 / 3 {
            let mut lp = 0.0f32;
            for j in 3 * k..3 * k + 3 {
                let at = i * n3 + j;
                let z = (batch.actions[at] - means[at]) * inv_std[j];
                lp += batch.mask[at] * (-0.5 * (z * z) - log_std[j] - LOG_SQRT_2PI);
            }
            out.push(lp);
        }
    }
    out
}

/// The sums of per-UAV log-probabilities `[rows, N]`: joint log-probabilities `[rows]`.
pub fn joint(per_uav: &[f32], num_uavs: usize) -> Vec<f32> {
    per_uav
        .chunks_exact(num_uavs)
        .map(|r| r.iter().sum())
        .collect()
}

/// The loss's statistics and gradient. `targets.old_log_prob` is `[rows]`
/// (joint) or `[rows, N]` with `cfg.per_uav_ratio`.
///
/// Longer than most functions on purpose: it is the whole PPO objective and
/// its derivative, to be read against the formulas in one place (CleanRL's
/// style); the per-sample pieces are `Surrogate`, `RowInputs` and `value_loss`.
pub(crate) fn ppo_loss(
    means: &[f32],
    values: &[f32],
    log_std: &[f32],
    batch: &Batch,
    targets: &Targets,
    cfg: &LossConfig,
) -> (LossGrad, LossStats) {
    let (rows, n3) = (batch.rows, log_std.len());
    let n = n3 / 3;
    let inv_rows = 1.0 / rows.max(1) as f32;
    let inv_std: Vec<f32> = log_std.iter().map(|&l| libm::expf(-l)).collect();
    let per_uav = log_probs(means, log_std, batch);
    let live = |i: usize, k: usize| batch.mask[i * n3 + 3 * k] > 0.0;
    // The ratio's samples: rows (joint), or live (row, UAV) pairs.
    let (log_prob, samples) = if cfg.per_uav_ratio {
        let count = (0..rows * n).filter(|&s| live(s / n, s % n)).count();
        (per_uav, count)
    } else {
        (joint(&per_uav, n), rows)
    };
    let surrogate = Surrogate {
        lo: 1.0 - cfg.clip,
        hi: 1.0 + cfg.clip,
        clip: cfg.clip,
        inv_samples: 1.0 / samples.max(1) as f32,
    };
    let mut g = LossGrad {
        means: vec![0.0; rows * n3],
        values: vec![0.0; rows],
        log_std: vec![0.0; n3],
    };
    let mut st = LossStats::default();
    for i in 0..rows {
        let adv = targets.advantage[i];
        let d_logp: Vec<f32> = if cfg.per_uav_ratio {
            (0..n)
                .map(|k| {
                    let s = i * n + k;
                    let live = live(i, k);
                    let old = targets.old_log_prob[s];
                    if live {
                        surrogate.grad(log_prob[s], old, adv, &mut st)
                    } else {
                        0.0
                    }
                })
                .collect()
        } else {
            let old = targets.old_log_prob[i];
            vec![surrogate.grad(log_prob[i], old, adv, &mut st); n]
        };
        let row = RowInputs {
            means: &means[i * n3..(i + 1) * n3],
            actions: &batch.actions[i * n3..(i + 1) * n3],
            mask: &batch.mask[i * n3..(i + 1) * n3],
            log_std,
            inv_std: &inv_std,
        };
        let entropy_weight = cfg.ent_coef * inv_rows;
        row.gradients(&d_logp, entropy_weight, &mut g, i, &mut st);
        if !targets.teacher_action.is_empty() {
            let teacher = &targets.teacher_action[i * n3..(i + 1) * n3];
            let weights = (!targets.teacher_weight.is_empty())
                .then(|| &targets.teacher_weight[i * n3..(i + 1) * n3]);
            let weight = cfg.teacher_coef * inv_rows;
            row.teach(
                teacher,
                weights,
                weight,
                &mut g.means[i * n3..(i + 1) * n3],
                &mut st,
            );
        }
        let old_value = if cfg.clip_value {
            targets.old_value[i]
        } else {
            0.0
        };
        let (loss, d_value) = value_loss(values[i], targets.ret[i], old_value, cfg);
        st.value_loss += 0.5 * loss as f64;
        g.values[i] = cfg.vf_coef * inv_rows * d_value;
    }
    let (rows_f, samples_f) = (rows.max(1) as f64, samples.max(1) as f64);
    st.policy_loss /= samples_f;
    st.value_loss /= rows_f;
    st.entropy /= rows_f;
    st.approx_kl /= samples_f;
    st.clip_fraction /= samples_f;
    st.teacher_loss /= rows_f;
    (g, st)
}

/// One row's Gaussian: means, actions, the live mask, and the log-stds.
struct RowInputs<'a> {
    means: &'a [f32],
    actions: &'a [f32],
    mask: &'a [f32],
    log_std: &'a [f32],
    inv_std: &'a [f32],
}

impl RowInputs<'_> {
    /// Row `i`'s gradients of the means and log-stds, given d loss / d log p
    /// per UAV, and its entropy (added to `st`).
    fn gradients(
        &self,
        d_logp: &[f32],
        entropy_weight: f32,
        g: &mut LossGrad,
        i: usize,
        st: &mut LossStats,
    ) {
        let n3 = self.log_std.len();
        for j in 0..n3 {
            let (m, d) = (self.mask[j], d_logp[j / 3]);
            let z = (self.actions[j] - self.means[j]) * self.inv_std[j];
            g.means[i * n3 + j] = d * m * z * self.inv_std[j];
            g.log_std[j] += d * m * (z * z - 1.0);
            // Entropy: H_i = sum_j m (log_std_j + 1/2 + log sqrt(2 pi)).
            g.log_std[j] -= entropy_weight * m;
            st.entropy += (m * (self.log_std[j] + (0.5 + LOG_SQRT_2PI))) as f64;
        }
    }
}

impl RowInputs<'_> {
    /// Adds the teacher term's gradient `weight w_j m (mu - a*)` to the
    /// row's mean gradients, and its value `sum_j w_j m (mu - a*)^2 / 2` to
    /// `st` (`w_j` = 1 without `weights`).
    fn teach(
        &self,
        teacher: &[f32],
        weights: Option<&[f32]>,
        weight: f32,
        g_means: &mut [f32],
        st: &mut LossStats,
    ) {
        for (j, (g, &target)) in g_means.iter_mut().zip(teacher).enumerate() {
            let d = self.mask[j] * (self.means[j] - target);
            match weights {
                None => {
                    *g += weight * d;
                    st.teacher_loss += 0.5 * (d * d) as f64;
                }
                Some(w) => {
                    *g += weight * (w[j] * d);
                    st.teacher_loss += 0.5 * (w[j] * (d * d)) as f64;
                }
            }
        }
    }
}

/// The clipped surrogate of one ratio sample.
struct Surrogate {
    lo: f32,
    hi: f32,
    clip: f32,
    inv_samples: f32,
}

impl Surrogate {
    /// d loss / d log p of one ratio sample, its statistics added to `st`.
    /// d max(-A r, -A clip(r)) / d r is -A where the unclipped branch is the
    /// larger (both are equal inside the clip range), else 0.
    fn grad(&self, log_p: f32, old: f32, adv: f32, st: &mut LossStats) -> f32 {
        let log_ratio = log_p - old;
        let ratio = libm::expf(log_ratio);
        let (pg1, pg2) = (-adv * ratio, -adv * ratio.clamp(self.lo, self.hi));
        st.policy_loss += pg1.max(pg2) as f64;
        st.approx_kl += ((ratio - 1.0) - log_ratio) as f64;
        st.clip_fraction += f64::from(u8::from((ratio - 1.0).abs() > self.clip));
        if pg1 >= pg2 {
            -adv * self.inv_samples * ratio
        } else {
            0.0
        }
    }
}

/// The value loss of one sample before its 1/2, and its derivative in `v`:
/// `max((v - R)^2, (v_old + clip(v - v_old) - R)^2)`, or the first alone.
fn value_loss(v: f32, ret: f32, old: f32, cfg: &LossConfig) -> (f32, f32) {
    let unclipped = (v - ret) * (v - ret);
    if !cfg.clip_value {
        return (unclipped, v - ret);
    }
    let vc = old + (v - old).clamp(-cfg.clip, cfg.clip);
    let clipped = (vc - ret) * (vc - ret);
    if unclipped >= clipped {
        (unclipped, v - ret)
    } else if cfg.exact_value_clip && (v - old).abs() < cfg.clip {
        // Inside the clip range `vc` moves with `v` (engine version 2).
        (clipped, vc - ret)
    } else {
        (clipped, 0.0)
    }
}
