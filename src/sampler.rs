//! Random streams. Every consumer of randomness draws from a [`Sampler`] that was seeded from
//! what it is computing (a pixel sample, a free-path index), never from entropy, so results are
//! reproducible bit for bit at any thread count.

use rand::{RngExt, SeedableRng};
use rand_pcg::Pcg32;

/// A stream of uniform numbers in `[0, 1)`.
#[derive(Clone, Debug)]
pub struct Sampler {
    rng: Pcg32,
}

impl Sampler {
    /// A stream for the `index`-th sample of `key` (a pixel index, a path index…) under a user
    /// `seed`. The three are hashed together so that neighbouring keys give unrelated streams.
    pub fn new(seed: u64, key: u64, index: u64) -> Self {
        let h = mix64(mix64(mix64(seed) ^ key.wrapping_mul(0x9e37_79b9_7f4a_7c15)) ^ index);
        Self { rng: Pcg32::seed_from_u64(h) }
    }

    /// One uniform number in `[0, 1)`.
    #[inline(always)]
    pub fn next_f32(&mut self) -> f32 {
        self.rng.random::<f32>()
    }

    /// Two uniform numbers in `[0, 1)²`.
    #[inline(always)]
    pub fn next_2d(&mut self) -> [f32; 2] {
        [self.next_f32(), self.next_f32()]
    }
}

/// SplitMix64's finalizer: a cheap bijective hash with full avalanche.
fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<f32> = (0..4)
            .map({
                let mut s = Sampler::new(7, 3, 1);
                move |_| s.next_f32()
            })
            .collect();
        let b: Vec<f32> = (0..4)
            .map({
                let mut s = Sampler::new(7, 3, 1);
                move |_| s.next_f32()
            })
            .collect();
        let c: Vec<f32> = (0..4)
            .map({
                let mut s = Sampler::new(7, 3, 2);
                move |_| s.next_f32()
            })
            .collect();
        assert_eq!(a, b);
        assert_ne!(a, c);
        assert!(a.iter().all(|u| (0.0..1.0).contains(u)));
    }
}
