//! Random streams. Every stream is derived from a tuple of integers
//! (base seed, estimator, run, pass, pixel or light-path index, ...) by a
//! hash, never from the thread that happens to run it: results are then
//! bit-identical at any thread count.

use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

use crate::math::Vec2;

/// SplitMix64 finaliser: a bijective 64-bit mix.
#[inline]
pub fn mix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// Hash of a key tuple, order-sensitive.
pub fn hash_key(key: &[u64]) -> u64 {
    let mut h = 0x9e37_79b9_7f4a_7c15u64;
    for &k in key {
        h = mix64(h ^ mix64(k.wrapping_add(0x632b_e59b_d9b4_e019)));
    }
    h
}

/// Stable 64-bit hash of a string (FNV-1a), for naming streams.
pub fn hash_str(s: &str) -> u64 {
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in s.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The renderer's sampler: uniform floats in [0, 1).
pub struct Sampler {
    rng: Xoshiro256PlusPlus,
}

impl Sampler {
    /// A stream determined by `key` alone.
    pub fn new(key: &[u64]) -> Sampler {
        Sampler {
            rng: Xoshiro256PlusPlus::seed_from_u64(hash_key(key)),
        }
    }

    /// Uniform in [0, 1) with 24 random bits.
    #[inline]
    pub fn next_f32(&mut self) -> f32 {
        (self.rng.next_u32() >> 8) as f32 * (1.0 / 16_777_216.0)
    }

    #[inline]
    pub fn next_2d(&mut self) -> Vec2 {
        Vec2::new(self.next_f32(), self.next_f32())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_depend_on_key_only() {
        let mut a = Sampler::new(&[1, 2, 3]);
        let mut b = Sampler::new(&[1, 2, 3]);
        let mut c = Sampler::new(&[1, 3, 2]);
        let va: Vec<f32> = (0..8).map(|_| a.next_f32()).collect();
        let vb: Vec<f32> = (0..8).map(|_| b.next_f32()).collect();
        let vc: Vec<f32> = (0..8).map(|_| c.next_f32()).collect();
        assert_eq!(va, vb);
        assert_ne!(va, vc);
        assert!(va.iter().all(|&x| (0.0..1.0).contains(&x)));
    }
}
