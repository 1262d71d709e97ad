//! Counter-based randomness: every random number is a pure function of the
//! run seed and its coordinates (what it is for, which environment, which
//! step...). Nothing to carry between threads or to save in a checkpoint, and
//! results do not depend on the thread count.

/// splitmix64's finalizer: a bijective 64-bit mix.
pub fn mix(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// A key from a seed and coordinates.
pub fn key(seed: u64, coords: &[u64]) -> u64 {
    let mut h = mix(seed ^ 0x9e37_79b9_7f4a_7c15);
    for &c in coords {
        h = mix(h ^ c.wrapping_mul(0x9e37_79b9_7f4a_7c15));
    }
    h
}

/// Uniform in [0, 1), 53 bits.
pub fn uniform(key: u64) -> f64 {
    (mix(key) >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Standard normal (Box-Muller on two uniforms derived from `key`).
pub fn normal(key: u64) -> f64 {
    let u1 = 1.0 - uniform(key ^ 0x5555_5555_5555_5555); // (0, 1]
    let u2 = uniform(key ^ 0xaaaa_aaaa_aaaa_aaaa);
    libm::sqrt(-2.0 * libm::log(u1)) * libm::cos(2.0 * core::f64::consts::PI * u2)
}

/// A permutation of `0..n` drawn from `key` (Fisher-Yates).
pub(crate) fn permutation(n: usize, key: u64) -> Vec<usize> {
    let mut p: Vec<usize> = (0..n).collect();
    for i in (1..n).rev() {
        let j = (uniform(mix(key ^ i as u64)) * (i + 1) as f64) as usize;
        p.swap(i, j.min(i));
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normals_have_unit_moments_and_permutations_are_permutations() {
        let xs: Vec<f64> = (0..20_000).map(|i| normal(key(3, &[i]))).collect();
        let mean = xs.iter().sum::<f64>() / xs.len() as f64;
        let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / xs.len() as f64;
        assert!(
            mean.abs() < 0.03 && (var - 1.0).abs() < 0.05,
            "{mean} {var}"
        );
        let mut p = permutation(100, 7);
        assert_ne!(p, (0..100).collect::<Vec<_>>());
        p.sort();
        assert_eq!(p, (0..100).collect::<Vec<_>>());
        assert_eq!(permutation(10, 1), permutation(10, 1));
    }
}
