//! The one random generator (PCG), seeding and seed derivation.

use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

/// The one random generator of sacsim: PCG-XSL-RR 128/64, whose output stream is fixed by its
/// specification, so the same seed gives the same numbers on every platform and version.
pub type SimRng = Pcg64;

/// A generator seeded from a `u64`.
pub fn rng_from_seed(seed: u64) -> SimRng {
    SimRng::seed_from_u64(seed)
}

/// Uniform `f64` in `[0, 1)` from the top 53 bits of one draw.
#[inline]
pub fn uniform01(rng: &mut SimRng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

/// Uniform `f64` in `[low, high)`.
#[inline]
pub fn uniform(rng: &mut SimRng, low: f64, high: f64) -> f64 {
    low + (high - low) * uniform01(rng)
}

/// Derives the seed of copy `index` from one base seed (SplitMix64 of the pair), so copies get
/// independent, reproducible streams.
pub fn derive_seed(base: u64, index: u64) -> u64 {
    let mut z = base
        .wrapping_add(0x9E37_79B9_7F4A_7C15u64.wrapping_mul(index.wrapping_add(1)))
        .wrapping_add(0xD1B5_4A32_D192_ED03);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}
