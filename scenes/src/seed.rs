//! Seed derivation: independent, reproducible random streams from one user seed.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// SplitMix64 finaliser: a bijective mix of a 64-bit word.
#[inline]
fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A 64-bit seed derived from `seed` and a path of labels (e.g. stream, index,
/// attempt), so that every job of a run draws from its own stream whatever order or
/// thread it runs in.
///
/// ```
/// use ambient_scenes::seed::derive_seed;
/// assert_eq!(derive_seed(0, &[1, 2]), derive_seed(0, &[1, 2]));
/// assert_ne!(derive_seed(0, &[1, 2]), derive_seed(0, &[2, 1]));
/// ```
pub fn derive_seed(seed: u64, path: &[u64]) -> u64 {
    path.iter()
        .fold(mix64(seed), |acc, &x| mix64(acc ^ mix64(x)))
}

/// A ChaCha8 generator seeded by [`derive_seed`].
pub fn derived_rng(seed: u64, path: &[u64]) -> ChaCha8Rng {
    ChaCha8Rng::seed_from_u64(derive_seed(seed, path))
}
