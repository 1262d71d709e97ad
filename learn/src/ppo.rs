//! The PPO pieces that are plain arithmetic: GAE, the reference formulas the
//! burn loss implements (tested against each other), reward scaling, Adam with
//! global gradient-norm clipping.

/// Generalized advantage estimation over one environment's rollout.
///
/// `done[t]`: the episode ended with step t (the next value does not count;
/// a truncated episode's bootstrap is already folded into `reward[t]`).
/// `next_value`: the value of the observation after the last step.
/// Returns (advantages, returns).
pub(crate) fn gae(
    reward: &[f32],
    value: &[f32],
    done: &[bool],
    next_value: f32,
    gamma: f32,
    lambda: f32,
) -> (Vec<f32>, Vec<f32>) {
    let n = reward.len();
    let mut adv = vec![0.0f32; n];
    let mut last = 0.0f32;
    for t in (0..n).rev() {
        let next = if t + 1 < n { value[t + 1] } else { next_value };
        let live = if done[t] { 0.0 } else { 1.0 };
        let delta = reward[t] + gamma * next * live - value[t];
        last = delta + gamma * lambda * live * last;
        adv[t] = last;
    }
    let ret = adv.iter().zip(value).map(|(a, v)| a + v).collect();
    (adv, ret)
}

/// log N(a; mu, exp(log_std)) of one component.
pub fn gaussian_log_prob(a: f64, mu: f64, log_std: f64) -> f64 {
    let z = (a - mu) * (-log_std).exp();
    -0.5 * z * z - log_std - 0.5 * (2.0 * std::f64::consts::PI).ln()
}

/// Entropy of one Gaussian component.
pub fn gaussian_entropy(log_std: f64) -> f64 {
    0.5 + 0.5 * (2.0 * std::f64::consts::PI).ln() + log_std
}

/// The clipped surrogate loss of one sample: `max(-A r, -A clip(r, 1-c, 1+c))`.
pub fn clipped_surrogate(advantage: f64, ratio: f64, clip: f64) -> f64 {
    (-advantage * ratio).max(-advantage * ratio.clamp(1.0 - clip, 1.0 + clip))
}

/// The clipped value loss of one sample: `0.5 max((v - R)^2, (v_old + clip(v - v_old, -c, c) - R)^2)`.
pub fn clipped_value_loss(value: f64, old_value: f64, ret: f64, clip: f64) -> f64 {
    let unclipped = (value - ret).powi(2);
    let clipped = (old_value + (value - old_value).clamp(-clip, clip) - ret).powi(2);
    0.5 * unclipped.max(clipped)
}

/// Running mean and variance (parallel algorithm), as gym's `RunningMeanStd`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RunningMeanStd {
    /// Mean.
    pub mean: f64,
    /// Variance.
    pub var: f64,
    /// Weight of what was seen.
    pub count: f64,
}

impl Default for RunningMeanStd {
    fn default() -> Self {
        Self {
            mean: 0.0,
            var: 1.0,
            count: 1e-4,
        }
    }
}

impl RunningMeanStd {
    /// Folds in a batch.
    pub fn update(&mut self, xs: &[f64]) {
        if xs.is_empty() {
            return;
        }
        let n = xs.len() as f64;
        let mean = xs.iter().sum::<f64>() / n;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n;
        let delta = mean - self.mean;
        let total = self.count + n;
        let m2 = self.var * self.count + var * n + delta * delta * self.count * n / total;
        self.mean += delta * n / total;
        self.var = m2 / total;
        self.count = total;
    }
}

/// Adam (PyTorch's formulation) over a flat parameter vector.
#[derive(Clone, Debug, PartialEq)]
pub struct Adam {
    /// First moments.
    pub m: Vec<f32>,
    /// Second moments.
    pub v: Vec<f32>,
    /// Steps taken.
    pub t: u64,
    /// Epsilon.
    pub eps: f32,
}

impl Adam {
    /// Fresh state for `n` parameters.
    pub fn new(n: usize, eps: f32) -> Self {
        Self {
            m: vec![0.0; n],
            v: vec![0.0; n],
            t: 0,
            eps,
        }
    }

    /// One step with betas (0.9, 0.999) and learning rate `lr`, in chunks
    /// on the current rayon pool (element-wise: the same bits on any count).
    pub fn step(&mut self, params: &mut [f32], grad: &[f32], lr: f32) {
        use rayon::prelude::*;
        const B1: f32 = 0.9;
        const B2: f32 = 0.999;
        const CHUNK: usize = 1 << 14;
        self.t += 1;
        let bc1 = 1.0 - B1.powi(self.t as i32);
        let bc2 = 1.0 - B2.powi(self.t as i32);
        let step = lr / bc1;
        let bc2_sqrt = bc2.sqrt();
        let eps = self.eps;
        params
            .par_chunks_mut(CHUNK)
            .zip(grad.par_chunks(CHUNK))
            .zip(self.m.par_chunks_mut(CHUNK))
            .zip(self.v.par_chunks_mut(CHUNK))
            .for_each(|(((p, g), m), v)| {
                // Separately rounded multiplies, adds, square roots and
                // divisions: the same bits at every vector width.
                crate::engine::gemm::widest(|| {
                    for (((p, &g), m), v) in p.iter_mut().zip(g).zip(m).zip(v) {
                        *m = B1 * *m + (1.0 - B1) * g;
                        *v = B2 * *v + (1.0 - B2) * g * g;
                        let denom = v.sqrt() / bc2_sqrt + eps;
                        *p -= step * *m / denom;
                    }
                })
            });
    }
}

/// Scales `grad` so its global L2 norm is at most `max_norm` (PyTorch's
/// `clip_grad_norm_`); returns the norm before clipping.
pub(crate) fn clip_grad_norm(grad: &mut [f32], max_norm: f32) -> f32 {
    let norm = grad
        .iter()
        .map(|g| (*g as f64) * (*g as f64))
        .sum::<f64>()
        .sqrt() as f32;
    let scale = max_norm / (norm + 1e-6);
    if scale < 1.0 {
        grad.iter_mut().for_each(|g| *g *= scale);
    }
    norm
}

/// [`clip_grad_norm`] for each group of ranges on its own; returns the
/// global norm before clipping.
pub(crate) fn clip_grad_norm_per_group(
    grad: &mut [f32],
    groups: &[Vec<std::ops::Range<usize>>],
    max_norm: f32,
) -> f32 {
    let mut total = 0.0f64;
    for ranges in groups {
        let sq: f64 = ranges
            .iter()
            .flat_map(|r| grad[r.clone()].iter())
            .map(|&g| (g as f64) * (g as f64))
            .sum();
        total += sq;
        let norm = sq.sqrt() as f32;
        let scale = max_norm / (norm + 1e-6);
        if scale < 1.0 {
            for r in ranges {
                grad[r.clone()].iter_mut().for_each(|g| *g *= scale);
            }
        }
    }
    total.sqrt() as f32
}

/// `1 - Var(returns - values) / Var(returns)`.
pub fn explained_variance(values: &[f32], returns: &[f32]) -> f64 {
    let var = |x: &mut dyn Iterator<Item = f64>| {
        let v: Vec<f64> = x.collect();
        let n = v.len().max(1) as f64;
        let m = v.iter().sum::<f64>() / n;
        v.iter().map(|a| (a - m).powi(2)).sum::<f64>() / n
    };
    let vr = var(&mut returns.iter().map(|&r| r as f64));
    if vr == 0.0 {
        return f64::NAN;
    }
    let vd = var(&mut returns.iter().zip(values).map(|(&r, &v)| (r - v) as f64));
    1.0 - vd / vr
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn gae_by_hand() {
        // Three steps, the episode ends after the second.
        let r = [1.0, 2.0, 3.0];
        let v = [0.5, 1.0, 1.5];
        let done = [false, true, false];
        let (g, l) = (0.9f32, 0.8f32);
        let (adv, ret) = gae(&r, &v, &done, 2.0, g, l);
        let d2 = 3.0 + g * 2.0 - 1.5;
        let d1 = 2.0 - 1.0;
        let d0 = 1.0 + g * 1.0 - 0.5;
        let a1 = d1;
        let a0 = d0 + g * l * a1;
        assert!((adv[2] - d2).abs() < 1e-6);
        assert!((adv[1] - a1).abs() < 1e-6);
        assert!((adv[0] - a0).abs() < 1e-6);
        assert!((ret[0] - (a0 + 0.5)).abs() < 1e-6);
    }

    #[test]
    fn surrogate_and_value_clipping_by_hand() {
        // Positive advantage: the gain stops growing past 1 + c.
        assert_eq!(clipped_surrogate(2.0, 1.5, 0.2), -2.0 * 1.2);
        assert_eq!(clipped_surrogate(2.0, 0.5, 0.2), -2.0 * 0.5);
        // Negative advantage: the loss is not reduced below 1 - c.
        assert_eq!(clipped_surrogate(-1.0, 0.5, 0.2), 0.8);
        assert_eq!(clipped_surrogate(-1.0, 1.5, 0.2), 1.5);
        // Value moved 1.0 from 0 towards a return of 2; clipped to 0.2.
        assert!((clipped_value_loss(1.0, 0.0, 2.0, 0.2) - 0.5 * 1.8f64.powi(2)).abs() < 1e-12);
        assert_eq!(clipped_value_loss(2.5, 2.4, 2.0, 0.2), 0.5 * 0.25);
    }

    #[test]
    fn gaussian_log_prob_by_hand() {
        let lp = gaussian_log_prob(1.0, 0.0, 0.0);
        assert!((lp - (-0.5 - 0.5 * (2.0 * std::f64::consts::PI).ln())).abs() < 1e-12);
        let lp = gaussian_log_prob(0.3, 0.3, (2.0f64).ln());
        assert!((lp - (-(2.0f64).ln() - 0.5 * (2.0 * std::f64::consts::PI).ln())).abs() < 1e-12);
    }

    #[test]
    fn adam_and_clipping() {
        let mut p = vec![1.0f32, -1.0];
        let mut adam = Adam::new(2, 1e-8);
        adam.step(&mut p, &[0.5, -2.0], 0.1);
        // The first Adam step moves every parameter by about lr against its gradient's sign.
        assert!(
            (p[0] - 0.9).abs() < 1e-5 && (p[1] + 0.9).abs() < 1e-5,
            "{p:?}"
        );
        let mut g = vec![3.0f32, 4.0];
        assert_eq!(clip_grad_norm(&mut g, 1.0), 5.0);
        assert!((g[0] - 0.6).abs() < 1e-5 && (g[1] - 0.8).abs() < 1e-5);
    }

    #[test]
    fn per_group_clipping_scales_each_group_alone() {
        let mut g = vec![3.0f32, 4.0, 0.1, 0.2];
        let groups = vec![vec![0..2], vec![2..4]];
        let norm = clip_grad_norm_per_group(&mut g, &groups, 1.0);
        assert!((norm - (25.0f32 + 0.05).sqrt()).abs() < 1e-5);
        assert!((g[0] - 0.6).abs() < 1e-5 && (g[1] - 0.8).abs() < 1e-5);
        assert_eq!(&g[2..], &[0.1, 0.2]);
    }

    #[test]
    fn running_mean_std_matches_batch_statistics() {
        let xs: Vec<f64> = (0..100).map(|i| i as f64).collect();
        let mut r = RunningMeanStd::default();
        r.update(&xs[..30]);
        r.update(&xs[30..]);
        assert!((r.mean - 49.5).abs() < 1e-2);
        assert!((r.var - 833.25).abs() < 1.0);
    }
}
