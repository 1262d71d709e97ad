//! Helpers the runtime's integration tests share.
#![allow(dead_code)] // each test binary uses its own subset

/// zlib's CRC-32, bit by bit (the format's checksum, written independently).
pub fn crc32(bytes: &[u8]) -> u32 {
    let mut c = !0u32;
    for &b in bytes {
        c ^= b as u32;
        for _ in 0..8 {
            c = if c & 1 != 0 {
                (c >> 1) ^ 0xedb8_8320
            } else {
                c >> 1
            };
        }
    }
    !c
}

/// A deterministic stream of values in [-1, 1) (xorshift64 from `seed`).
pub fn uniform(seed: u64) -> impl FnMut() -> f32 {
    let mut state = seed;
    move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 40) as f32 / 8_388_608.0 - 1.0
    }
}

/// A dense layer by its documented formula: `b_j + x_0 W_0j + x_1 W_1j + ...`
/// in index order, one rounded multiply and add at a time.
pub fn dense(x: &[f32], w: &[f32], b: &[f32]) -> Vec<f32> {
    (0..b.len())
        .map(|j| {
            let mut y = b[j];
            for (i, xi) in x.iter().enumerate() {
                y += xi * w[i * b.len() + j];
            }
            y
        })
        .collect()
}

/// The runtime's ReLU, `x <= 0 ? 0 : x`.
pub fn relu(v: Vec<f32>) -> Vec<f32> {
    v.into_iter()
        .map(|x| if x <= 0.0 { 0.0 } else { x })
        .collect()
}
