//! The paper's MLP ([`Mlp`]): dense layers with ReLU between them, in the
//! three architectures, over any input stage the runtime has. The engines'
//! own dense layers are its whole network, so it brings no encoder.

use glide_policy_runtime::{ActorInput, Architecture};
use rayon::prelude::*;

use super::{Model, Observations, sample_major_rows};
use crate::nets::NetLayout;

/// The paper's MLP: dense layers with ReLU between them, in any of the three
/// architectures, over any input stage.
#[derive(Clone, Debug, PartialEq)]
pub struct Mlp {
    layout: NetLayout,
}

impl Mlp {
    /// The MLP of `layout`.
    ///
    /// # Panics
    ///
    /// Where `layout` has the set body ([`super::MeanField`]'s; [`super::for_layout`]
    /// picks the model of a layout).
    pub fn new(layout: NetLayout) -> Self {
        assert!(layout.set.is_none(), "a set-body layout is MeanField's");
        Self { layout }
    }

    /// UAV `uav`'s actor input from its local view `view` into `row`
    /// (exactly the input's width): the view, then the input stage's
    /// features and, for the shared actor, its one-hot id.
    fn local_row(&self, view: &[f32], uav: usize, row: &mut [f32]) {
        let l = &self.layout;
        row[..view.len()].copy_from_slice(view);
        let agent = (l.architecture == Architecture::Shared).then_some((uav, l.num_uavs));
        l.input
            .write_rest(view, l.num_targets, l.num_mines, agent, row);
    }
}

impl Model for Mlp {
    fn layout(&self) -> &NetLayout {
        &self.layout
    }

    fn actor_inputs(&self, obs: Observations<'_>, idx: &[usize], out: &mut Vec<f32>) {
        let l = &self.layout;
        let (n, dg, dl, din) = (l.num_uavs, l.global_dim, l.local_dim, l.actor_in);
        let view = |sample: usize, uav: usize| {
            let at = (sample * n + uav) * dl;
            &obs.local[at..at + dl]
        };
        match l.architecture {
            Architecture::Joint => {
                // C-GLIDE reads the global state as it is (its input stage is
                // the observation: `TrainConfig::validate`).
                debug_assert_eq!(l.input, ActorInput::Observation);
                out.resize(idx.len() * dg, 0.0);
                out.par_chunks_mut(dg)
                    .zip(idx)
                    .with_min_len(64)
                    .for_each(|(d, &s)| d.copy_from_slice(&obs.global[s * dg..(s + 1) * dg]));
            }
            Architecture::PerUav => {
                // UAV-major: each actor's rows side by side.
                out.resize(n * idx.len() * din, 0.0);
                out.par_chunks_mut(idx.len() * din)
                    .enumerate()
                    .for_each(|(i, block)| {
                        for (row, &s) in block.chunks_exact_mut(din).zip(idx) {
                            self.local_row(view(s, i), i, row);
                        }
                    });
            }
            Architecture::Shared => sample_major_rows(out, idx, n, din, |s, i, row| {
                self.local_row(view(s, i), i, row)
            }),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::nets::InputChoice;
    use glide_kernel::Scenario;
    use glide_policy_runtime::Policy;
    use glide_policy_runtime::Precision;

    /// Local views of `samples` samples with every kind of entry: pseudo-random
    /// values, some mines hidden (`-1, -1, 1`), some entities destroyed (flag 0).
    fn views(l: &NetLayout, samples: usize) -> Vec<f32> {
        let (n, dl, t) = (l.num_uavs, l.local_dim, l.num_targets);
        let mut v: Vec<f32> = (0..samples * n * dl)
            .map(|k| ((k * 7919 % 2003) as f32 / 1001.5) - 1.0)
            .collect();
        for (r, view) in v.chunks_exact_mut(dl).enumerate() {
            for j in 0..l.num_mines {
                let at = 7 + 3 * t + 3 * j;
                let flag = match (r + j) % 3 {
                    0 => {
                        view[at] = -1.0;
                        view[at + 1] = -1.0;
                        1.0
                    }
                    1 => 1.0,
                    _ => 0.0,
                };
                view[at + 2] = flag;
            }
            for j in 0..t {
                view[9 + 3 * j] = ((r + j) % 2) as f32;
            }
        }
        v
    }

    /// The training batches' actor inputs are, bit for bit, what the exported
    /// file's actors build from the same views on board (`Actor::write_input`):
    /// one assembly, in the runtime, for both.
    #[test]
    fn training_inputs_are_the_exported_actors_inputs() {
        let s = Scenario::paper_mission();
        for architecture in [Architecture::PerUav, Architecture::Shared] {
            for input in [InputChoice::Observation, InputChoice::Egocentric] {
                let model = Mlp::new(NetLayout::with_input(&s, architecture, input, &[16]));
                let l = model.layout();
                let (n, dl, din) = (l.num_uavs, l.local_dim, l.actor_in);
                let samples = 5;
                let local = views(l, samples);
                let global = vec![0.0; samples * l.global_dim];
                let idx = [3, 0, 4];
                let mut rows = Vec::new();
                let obs = Observations {
                    global: &global,
                    local: &local,
                };
                model.actor_inputs(obs, &idx, &mut rows);
                assert_eq!(rows.len(), idx.len() * n * din);
                let bytes = model
                    .export(&model.init(1, -1.0), 5.0, None, Precision::F32)
                    .unwrap();
                let policy = Policy::parse(&bytes).unwrap();
                assert_eq!(policy.header().input_dim(), din);
                let mut x = vec![f32::NAN; din];
                for (k, &sample) in idx.iter().enumerate() {
                    for uav in 0..n {
                        let view = &local[(sample * n + uav) * dl..][..dl];
                        let actor = policy.actor_for_uav(uav).unwrap();
                        actor.write_input(view, &mut x).unwrap();
                        let row = match architecture {
                            Architecture::PerUav => uav * idx.len() + k,
                            _ => k * n + uav,
                        };
                        let trained = &rows[row * din..(row + 1) * din];
                        let same = x
                            .iter()
                            .zip(trained)
                            .all(|(a, b)| a.to_bits() == b.to_bits());
                        assert!(same, "{architecture} {input:?}: sample {sample}, UAV {uav}");
                    }
                }
            }
        }
    }
}
