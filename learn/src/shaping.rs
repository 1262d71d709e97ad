//! Potential-based reward shaping (Ng, Harada and Russell 1999), a lever of
//! the learner only: a step from `s` to `s'` pays the learner
//! `coef (gamma Phi(s') - Phi(s))` on top of the kernel's reward, with
//! `Phi = 0` in a terminal state. Over an episode these terms sum to
//! `coef (gamma^T Phi(s_T) - Phi(s_0))` (`s_T` the state the rollout stops
//! in: terminal, truncated or still flying), so the discounted return of
//! every policy moves by the same amount from the same start and no optimal
//! policy changes; what changes is how early the learner hears of progress.
//!
//! `Phi` reads the global observation (`docs/simulator.md`), so the terms
//! come from the rollout's buffers; the kernel's reward, the metrics and
//! the evaluations stay unshaped.

use crate::config::{PotentialChoice, ShapingConfig};
use crate::nets::NetLayout;

/// The largest distance between two points of the normalized arena
/// (`[-1, 1]^3`): `2 sqrt(3)`.
const SPAN: f64 = 3.464_101_615_137_754_6;

/// The progress potential of a scenario's global observation:
/// `Phi = -(operational targets + mean_i d_i / SPAN)`, where `d_i` is UAV
/// `i`'s horizontal distance to the nearest operational target or, once
/// every target has fallen, under the mission rules its distance to the
/// base's centre (0 once landed, so landing pays), all in the observation's
/// normalized units. A falling
/// target raises `Phi` by 1 and a UAV's new goal lowers it by at most 1, so
/// destroying a target never looks like a loss. A destroyed UAV keeps its
/// frozen position: losing one pays nothing either.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Progress {
    targets: usize,
    mines: usize,
    uavs: usize,
    mission: bool,
}

impl Progress {
    /// The potential of `layout`'s global observations.
    pub fn of(layout: &NetLayout) -> Self {
        Self {
            targets: layout.num_targets,
            mines: layout.num_mines,
            uavs: layout.num_uavs,
            mission: layout.mission,
        }
    }

    /// `Phi` of one global observation (its length is the layout's).
    pub fn potential(&self, global: &[f32]) -> f64 {
        let (t, m, n) = (self.targets, self.mines, self.uavs);
        let targets = &global[..3 * t];
        let uavs = &global[3 * t + 3 * m..3 * t + 3 * m + 7 * n];
        let block = &global[3 * t + 3 * m + 7 * n..];
        let operational = || targets.chunks_exact(3).filter(|x| x[2] > 0.5);
        let left = operational().count();
        let mut sum = 0.0;
        for (i, u) in uavs.chunks_exact(7).enumerate() {
            let (x, y) = (f64::from(u[1]), f64::from(u[2]));
            let d = if left > 0 {
                operational()
                    .map(|g| (x - f64::from(g[0])).hypot(y - f64::from(g[1])))
                    .fold(f64::INFINITY, f64::min)
            } else if self.mission && block[5 * i + 4] > 0.5 {
                0.0 // landed
            } else if self.mission {
                let b = &block[5 * i..5 * i + 3];
                let (dx, dy, dz) = (f64::from(b[0]), f64::from(b[1]), f64::from(b[2]));
                (dx * dx + dy * dy + dz * dz).sqrt()
            } else {
                0.0
            };
            sum += d;
        }
        -(left as f64 + sum / n as f64 / SPAN)
    }
}

/// The configured shaping of a run's rollouts.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Shaping {
    potential: Progress,
    coef: f64,
    gamma: f64,
}

impl Shaping {
    /// `cfg`'s shaping on `layout`, or None without a potential.
    pub fn new(cfg: &ShapingConfig, layout: &NetLayout, gamma: f64) -> Option<Self> {
        match cfg.potential {
            PotentialChoice::None => None,
            PotentialChoice::Progress => Some(Self {
                potential: Progress::of(layout),
                coef: cfg.coef,
                gamma,
            }),
        }
    }

    /// The shaping term of each step of one environment's rollout: `global`
    /// holds its observations `[steps, global_dim]`, `done[t]` ends an
    /// episode at step `t`, `truncated` lists the steps that hit the step
    /// limit with the state they stopped in, `next_global` is the state
    /// after the last step. The state after a step that ended an episode is
    /// terminal (`Phi = 0`) or, truncated, the one it stopped in: never the
    /// next episode's first.
    pub fn terms(
        &self,
        global: &[f32],
        done: &[bool],
        truncated: &[(usize, Vec<f32>)],
        next_global: &[f32],
    ) -> Vec<f64> {
        let steps = done.len();
        let dim = global.len() / steps.max(1);
        let phi = |g: &[f32]| self.potential.potential(g);
        debug_assert!(
            truncated.windows(2).all(|w| w[0].0 < w[1].0),
            "cuts in step order"
        );
        let mut cut = truncated.iter().peekable();
        (0..steps)
            .map(|t| {
                let here = phi(&global[t * dim..(t + 1) * dim]);
                let next = if done[t] {
                    match cut.next_if(|(at, _)| *at == t) {
                        Some((_, last)) => phi(last),
                        None => 0.0,
                    }
                } else if t + 1 < steps {
                    phi(&global[(t + 1) * dim..(t + 2) * dim])
                } else {
                    phi(next_global)
                };
                self.coef * (self.gamma * next - here)
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::{ScenarioConfig, TrainConfig};

    fn layout_of(preset: &str) -> NetLayout {
        TrainConfig {
            scenario: ScenarioConfig::preset(preset).unwrap(),
            ..TrainConfig::default()
        }
        .net_layout()
    }

    /// Random global observations of `layout`, every flag 0 or 1.
    fn observations(layout: &NetLayout, rows: usize, seed: u64) -> Vec<f32> {
        let mut s = seed | 1;
        let mut next = move || {
            s ^= s << 13;
            s ^= s >> 7;
            s ^= s << 17;
            (s >> 40) as f32 / (1u64 << 23) as f32 - 1.0
        };
        let (t, m, n) = (layout.num_targets, layout.num_mines, layout.num_uavs);
        let mut out = Vec::with_capacity(rows * layout.global_dim);
        for _ in 0..rows {
            let start = out.len();
            out.extend((0..layout.global_dim).map(|_| next()));
            let g = &mut out[start..];
            for k in 0..t {
                g[3 * k + 2] = f32::from(g[3 * k + 2] > 0.2); // some fallen
            }
            for k in 0..n {
                g[3 * t + 3 * m + 7 * k] = f32::from(g[3 * t + 3 * m + 7 * k] > -0.5);
            }
        }
        out
    }

    /// Over every episode of a rollout (one that ends, one of one step, one
    /// cut at the step limit, one cut at the rollout's last step, and one
    /// still flying after it), `sum_k gamma^k F_k` is
    /// `gamma^L Phi(s_end) - Phi(s_start)`: `Phi(s_end)` 0 where it ended,
    /// the stopped-in state where truncated, the state after the rollout
    /// where it still flies. Each side is a sum of at most `2L + 2` f64
    /// terms of magnitude at most `coef |Phi|`, each rounded a few times:
    /// they agree within `8 (L + 2) eps` of the sum of those magnitudes.
    #[test]
    fn the_shaping_telescopes_over_every_episode() {
        for preset in ["paper-mission", "paper"] {
            let layout = layout_of(preset);
            let (gamma, coef) = (0.99, 3.0);
            let shaping = Shaping::new(
                &ShapingConfig {
                    potential: PotentialChoice::Progress,
                    coef,
                },
                &layout,
                gamma,
            )
            .unwrap();
            let steps = 97;
            let global = observations(&layout, steps, 7);
            let dim = layout.global_dim;
            let finals = observations(&layout, 4, 99);
            let last = |k: usize| finals[k * dim..(k + 1) * dim].to_vec();
            let next_global = observations(&layout, 1, 123);
            let phi = |g: &[f32]| shaping.potential.potential(g);
            let at = |t: usize| &global[t * dim..(t + 1) * dim];
            // (ends, truncated ends): episodes that end at step 0 and 10,
            // one cut at 40, one a step long (41), cut at 80; then either
            // one still flying after the rollout, or cuts at 95 and at the
            // rollout's last step, 96.
            let cases = [
                (vec![0, 10, 40, 41, 80], vec![40, 80]),
                (vec![0, 10, 40, 41, 80, 95, 96], vec![40, 80, 95, 96]),
            ];
            for (ends, cuts) in cases {
                let mut done = vec![false; steps];
                for &t in &ends {
                    done[t] = true;
                }
                let truncated: Vec<(usize, Vec<f32>)> = cuts
                    .iter()
                    .enumerate()
                    .map(|(k, &t)| (t, last(k)))
                    .collect();
                let f = shaping.terms(&global, &done, &truncated, &next_global);
                let mut episodes = Vec::new();
                let mut start = 0;
                for &end in &ends {
                    let phi_end = match cuts.iter().position(|&c| c == end) {
                        Some(k) => phi(&last(k)),
                        None => 0.0,
                    };
                    episodes.push((start, end, phi_end));
                    start = end + 1;
                }
                if start < steps {
                    episodes.push((start, steps - 1, phi(&next_global)));
                }
                for (start, end, phi_end) in episodes {
                    let len = end - start + 1;
                    let (mut sum, mut scale) = (0.0, 0.0);
                    for (k, t) in (start..=end).enumerate() {
                        sum += gamma.powi(k as i32) * f[t];
                        scale += coef * phi(at(t)).abs();
                    }
                    let want = coef * (gamma.powi(len as i32) * phi_end - phi(at(start)));
                    scale += coef * (phi_end.abs() + phi(at(start)).abs());
                    let bound = 8.0 * (len + 2) as f64 * f64::EPSILON * scale;
                    assert!(
                        (sum - want).abs() <= bound,
                        "{preset:?} steps {start}..={end}: {sum} against {want} (bound {bound:e})"
                    );
                }
            }
        }
    }

    /// The potential's parts: each operational target counts -1, a UAV's
    /// distance to its nearest operational target counts, and under the
    /// mission rules with every target fallen its distance to the base.
    #[test]
    fn progress_counts_targets_and_distances() {
        let layout = layout_of("paper-mission");
        let p = Progress::of(&layout);
        let (t, m, n) = (layout.num_targets, layout.num_mines, layout.num_uavs);
        let mut g = vec![0.0f32; layout.global_dim];
        // One operational target at (0.5, 0), every UAV at the origin.
        g[..3].copy_from_slice(&[0.5, 0.0, 1.0]);
        for k in 0..n {
            g[3 * t + 3 * m + 7 * k] = 1.0;
        }
        assert_eq!(p.potential(&g), -(1.0 + 0.5 / SPAN));
        // Fallen: the base's offsets (0.3, 0.4, 0) of every UAV count.
        g[2] = 0.0;
        for k in 0..n {
            let b = 3 * t + 3 * m + 7 * n + 5 * k;
            g[b..b + 3].copy_from_slice(&[0.3, 0.4, 0.0]);
        }
        let d = (0.3f32 as f64).hypot(0.4f32 as f64);
        assert!((p.potential(&g) + d / SPAN).abs() <= 4.0 * f64::EPSILON);
        // Landed, whatever the offset: 0.
        for k in 0..n {
            g[3 * t + 3 * m + 7 * n + 5 * k + 4] = 1.0;
        }
        assert_eq!(p.potential(&g), 0.0);
    }
}
