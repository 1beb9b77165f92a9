//! Seeded random streams.
//!
//! Every random draw in alfd comes from a *named stream* derived from the
//! experiment's master seed: `stream(seed, "qbb/bootstrap", bag)`. The name is
//! hashed with a small fixed hash (FNV-1a, never `std`'s randomised
//! `DefaultHasher`) into ChaCha's 64-bit stream id, and the index is mixed in,
//! so adding a component never shifts the numbers another component sees, and
//! a run is bit-identical whatever the number of threads.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The random number generator every plugin receives.
pub type StreamRng = ChaCha8Rng;

/// FNV-1a 64-bit hash of `bytes`: fixed across platforms, versions and runs.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// SplitMix64 finaliser: a bijective mix of a 64-bit value.
pub fn mix64(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9e37_79b9_7f4a_7c15);
    z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
    z ^ (z >> 31)
}

/// The stream called `name`, number `index`, of the master `seed`.
///
/// ```
/// use alfd_framework::rng::stream;
/// use rand::Rng;
/// let a: u64 = stream(7, "world", 0).r#gen();
/// let b: u64 = stream(7, "world", 0).r#gen();
/// let c: u64 = stream(7, "world", 1).r#gen();
/// assert_eq!(a, b);
/// assert_ne!(a, c);
/// ```
pub fn stream(seed: u64, name: &str, index: u64) -> StreamRng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(mix64(fnv1a(name.as_bytes()) ^ mix64(index)));
    rng
}

/// A child seed: the master seed of a sub-component (a repetition, a bag).
///
/// Use it when a component hands seeds on to parts that run in parallel: each
/// part then opens its own streams from its own seed.
pub fn derive_seed(seed: u64, name: &str, index: u64) -> u64 {
    mix64(seed ^ mix64(fnv1a(name.as_bytes()).wrapping_add(mix64(index))))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn same_name_same_numbers() {
        let a: Vec<u32> = (0..8).map(|_| 0).scan(stream(1, "x", 3), |r, _: u32| Some(r.r#gen())).collect();
        let b: Vec<u32> = (0..8).map(|_| 0).scan(stream(1, "x", 3), |r, _: u32| Some(r.r#gen())).collect();
        assert_eq!(a, b);
    }

    #[test]
    fn names_indices_and_seeds_separate_streams() {
        let first = |s: u64, n: &str, i: u64| -> u64 { stream(s, n, i).r#gen() };
        let base = first(1, "x", 0);
        assert_ne!(base, first(1, "y", 0));
        assert_ne!(base, first(1, "x", 1));
        assert_ne!(base, first(2, "x", 0));
        assert_ne!(derive_seed(1, "rep", 0), derive_seed(1, "rep", 1));
        assert_ne!(derive_seed(1, "rep", 0), derive_seed(2, "rep", 0));
    }

    #[test]
    fn fnv_is_the_published_function() {
        // Reference values of FNV-1a 64 from the specification's test suite.
        assert_eq!(fnv1a(b""), 0xcbf2_9ce4_8422_2325);
        assert_eq!(fnv1a(b"a"), 0xaf63_dc4c_8601_ec8c);
    }
}
