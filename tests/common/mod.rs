//! Shared by the integration tests.
#![allow(dead_code)] // each test binary uses its own subset

/// The next value of a splitmix64 stream, as a uniform f32 in [-1, 1).
pub fn splitmix(state: &mut u64) -> f32 {
    *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
    let mut z = *state;
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^= z >> 31;
    (z >> 40) as f32 / 8_388_608.0 - 1.0
}

use glide::runtime::{ActorSpec, LayerSpec, PolicySpec};

/// Weights of one actor: (weight, bias) per layer.
pub type Weights = Vec<(Vec<f32>, Vec<f32>)>;

/// An actor of widths `dims` with weights uniform in `+-gain / sqrt(fan_in)`
/// and biases in `+-bias`.
pub fn random_weights(dims: &[usize], gain: f32, bias: f32, state: &mut u64) -> Weights {
    dims.windows(2)
        .map(|w| {
            let scale = gain / (w[0] as f32).sqrt();
            (
                (0..w[0] * w[1]).map(|_| splitmix(state) * scale).collect(),
                (0..w[1]).map(|_| splitmix(state) * bias).collect(),
            )
        })
        .collect()
}

/// Encodes `base` with these actors (actor k flies UAV `uavs[k]`).
pub fn encode(base: PolicySpec<'_>, actors: &[Weights], uavs: &[u8]) -> Vec<u8> {
    let layers: Vec<Vec<LayerSpec>> = actors
        .iter()
        .map(|a| {
            a.iter()
                .map(|(w, b)| LayerSpec { weight: w, bias: b })
                .collect()
        })
        .collect();
    let specs: Vec<ActorSpec> = layers
        .iter()
        .zip(uavs)
        .map(|(layers, &uav)| ActorSpec { uav, layers })
        .collect();
    let spec = PolicySpec {
        input: glide::runtime::ActorInput::Observation,
        actors: &specs,
        ..base
    };
    let mut bytes = vec![0u8; spec.encoded_len().unwrap()];
    let n = spec.encode(&mut bytes).unwrap();
    assert_eq!(n, bytes.len());
    bytes
}

/// Rewrites the trailing CRC-32 of a policy file or a wire message after a change.
pub fn refix_crc(bytes: &mut [u8]) {
    let n = bytes.len();
    let crc = crc32(&bytes[..n - 4]);
    bytes[n - 4..].copy_from_slice(&crc.to_le_bytes());
}

/// zlib's CRC-32, bit by bit: independent of the runtime's table.
pub fn crc32(data: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in data {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 {
                (crc >> 1) ^ 0xedb8_8320
            } else {
                crc >> 1
            };
        }
    }
    !crc
}
