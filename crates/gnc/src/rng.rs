//! Seeded randomness: every stochastic block draws from its own ChaCha stream derived from the
//! scenario's seed and the block's name, so runs are reproducible bit for bit and adding a block
//! does not shift the draws of the others.
//!
//! ```
//! use gnc::rng::stream;
//! use rand::Rng;
//! let a: f64 = stream(42, "gps").random();
//! let b: f64 = stream(42, "gps").random();
//! assert_eq!(a, b);
//! ```

use rand::SeedableRng;
pub use rand_chacha::ChaCha12Rng as Rng;
use rand_distr::{Distribution, StandardNormal};

/// The random stream of block `name` under scenario seed `seed`.
pub fn stream(seed: u64, name: &str) -> Rng {
    // FNV-1a of the name, mixed with the seed: stable across platforms and Rust versions.
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in name.as_bytes() {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    let mut key = [0u8; 32];
    key[..8].copy_from_slice(&seed.to_le_bytes());
    key[8..16].copy_from_slice(&h.to_le_bytes());
    Rng::from_seed(key)
}

/// One standard-normal draw.
#[inline]
pub fn normal(rng: &mut Rng) -> f64 {
    StandardNormal.sample(rng)
}
