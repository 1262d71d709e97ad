//! Flat parameters -> policy file bytes: exactly what the runtime runs during
//! rollouts, and what `glide export` writes.

use glide_policy_runtime::format::NO_UAV;
use glide_policy_runtime::{
    Activation, ActorSpec, Architecture, EncodeError, LayerSpec, PolicySpec, Precision,
};

use crate::nets::NetLayout;

/// Encodes the actors of `flat` (all of them, or only UAV `only`'s for a
/// per-UAV file) at `precision`. `action_scale`: the scenario's maximum
/// acceleration, m/s^2. Rollouts always run the f32 file; int8 is for
/// flight software short of flash.
pub fn policy_bytes(
    layout: &NetLayout,
    flat: &[f32],
    action_scale: f32,
    only: Option<usize>,
    precision: Precision,
) -> Result<Vec<u8>, EncodeError> {
    let l = layout;
    let architecture = l.architecture;
    let obs_layout = l.obs_layout();
    let obs_dim = if obs_layout.is_local() {
        l.local_dim
    } else {
        l.global_dim
    };
    let stacks: Vec<usize> = match only {
        Some(uav) if architecture == Architecture::PerUav => vec![uav],
        _ => (0..l.stacks).collect(),
    };
    // The set body's encoders first (`ActorSpec::layers`).
    let encoders: Vec<LayerSpec> = l
        .set
        .iter()
        .flat_map(|set| set.encoders.iter())
        .map(|d| LayerSpec {
            weight: &flat[d.weight..d.bias],
            bias: &flat[d.bias..d.bias + d.d_out],
        })
        .collect();
    let layers: Vec<Vec<LayerSpec>> = stacks
        .iter()
        .map(|&s| {
            encoders
                .iter()
                .copied()
                .chain(l.actor.iter().map(|d| {
                    let w = d.weight + s * d.d_in * d.d_out;
                    let b = d.bias + s * d.d_out;
                    LayerSpec {
                        weight: &flat[w..w + d.d_in * d.d_out],
                        bias: &flat[b..b + d.d_out],
                    }
                }))
                .collect()
        })
        .collect();
    let actors: Vec<ActorSpec> = stacks
        .iter()
        .zip(&layers)
        .map(|(&s, layers)| ActorSpec {
            uav: if architecture == Architecture::PerUav {
                s as u8
            } else {
                NO_UAV
            },
            layers,
        })
        .collect();
    let spec = PolicySpec {
        precision,
        architecture,
        activation: Activation::Relu,
        obs_layout,
        obs_dim,
        num_uavs: l.num_uavs,
        num_targets: l.num_targets,
        num_mines: l.num_mines,
        hidden: &l.hidden,
        action_scale,
        normalization: None,
        input: l.input,
        actors: &actors,
    };
    let mut bytes = vec![0u8; spec.encoded_len()?];
    let n = spec.encode(&mut bytes)?;
    bytes.truncate(n);
    Ok(bytes)
}
