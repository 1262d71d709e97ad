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

use super::{Batch, LossConfig, LossStats, Targets};

const LOG_SQRT_2PI: f32 = 0.918_938_5;

/// Gradients of the loss.
#[derive(Clone, Debug, Default)]
pub struct LossGrad {
    /// d loss / d mean, `[rows, 3N]`.
    pub means: Vec<f32>,
    /// d loss / d value, `[rows]`.
    pub values: Vec<f32>,
    /// d loss / d log_std, `[3N]`.
    pub log_std: Vec<f32>,
}

/// Per-UAV log-probabilities `[rows, N]` of the batch's actions (0 for a
/// UAV that was dead), each the sum of its 3 components in order.
pub fn log_probs(means: &[f32], log_std: &[f32], batch: &Batch) -> Vec<f32> {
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
pub fn ppo_loss(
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
    let inv_samples = 1.0 / samples.max(1) as f32;
    let mut g = LossGrad {
        means: vec![0.0; rows * n3],
        values: vec![0.0; rows],
        log_std: vec![0.0; n3],
    };
    let mut st = LossStats::default();
    let (lo, hi) = (1.0 - cfg.clip, 1.0 + cfg.clip);
    // d loss / d log p of one ratio sample. d max(-A r, -A clip(r)) / d r is
    // -A where the unclipped branch is the larger (both are equal inside the
    // clip range), else 0.
    let surrogate = |log_p: f32, old: f32, adv: f32, st: &mut LossStats| {
        let log_ratio = log_p - old;
        let ratio = libm::expf(log_ratio);
        let (pg1, pg2) = (-adv * ratio, -adv * ratio.clamp(lo, hi));
        st.policy_loss += pg1.max(pg2) as f64;
        st.approx_kl += ((ratio - 1.0) - log_ratio) as f64;
        st.clip_fraction += f64::from(u8::from((ratio - 1.0).abs() > cfg.clip));
        if pg1 >= pg2 {
            -adv * inv_samples * ratio
        } else {
            0.0
        }
    };
    for i in 0..rows {
        let adv = targets.advantage[i];
        let d_logp: Vec<f32> = if cfg.per_uav_ratio {
            (0..n)
                .map(|k| {
                    let s = i * n + k;
                    if live(i, k) {
                        surrogate(log_prob[s], targets.old_log_prob[s], adv, &mut st)
                    } else {
                        0.0
                    }
                })
                .collect()
        } else {
            vec![surrogate(log_prob[i], targets.old_log_prob[i], adv, &mut st); n]
        };
        for j in 0..n3 {
            let at = i * n3 + j;
            let (m, d) = (batch.mask[at], d_logp[j / 3]);
            let z = (batch.actions[at] - means[at]) * inv_std[j];
            g.means[at] = d * m * z * inv_std[j];
            g.log_std[j] += d * m * (z * z - 1.0);
            // Entropy: H_i = sum_j m (log_std_j + 1/2 + log sqrt(2 pi)).
            g.log_std[j] -= cfg.ent_coef * inv_rows * m;
            st.entropy += (m * (log_std[j] + (0.5 + LOG_SQRT_2PI))) as f64;
        }

        // Value: 0.5 max((v - R)^2, (v_old + clip(v - v_old) - R)^2).
        let (v, ret) = (values[i], targets.ret[i]);
        let unclipped = (v - ret) * (v - ret);
        let (loss, d_value) = if cfg.clip_value {
            let old = targets.old_value[i];
            let vc = old + (v - old).clamp(-cfg.clip, cfg.clip);
            let clipped = (vc - ret) * (vc - ret);
            if unclipped >= clipped {
                (unclipped, v - ret)
            } else {
                (clipped, 0.0)
            }
        } else {
            (unclipped, v - ret)
        };
        st.value_loss += 0.5 * loss as f64;
        g.values[i] = cfg.vf_coef * inv_rows * d_value;
    }
    let (rows_f, samples_f) = (rows.max(1) as f64, samples.max(1) as f64);
    st.policy_loss /= samples_f;
    st.value_loss /= rows_f;
    st.entropy /= rows_f;
    st.approx_kl /= samples_f;
    st.clip_fraction /= samples_f;
    (g, st)
}
