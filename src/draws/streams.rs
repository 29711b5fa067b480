//! Reproducible random streams: trial `i` of an experiment with master seed `s` draws from streams
//! that depend only on `(s, i)`.
//!
//! Derivation (enough to regenerate any trial alone, in any language with ChaCha8):
//! 1. The 256-bit ChaCha key is four 64-bit words `k_j = splitmix64(s + (j + 1) * 0x9E3779B97F4A7C15)`
//!    for `j = 0..4` (wrapping arithmetic), written little-endian in order `k_0 .. k_3`.
//! 2. Trial `i`'s pose stream is ChaCha8 with that key, stream id `2 i`, word position 0; its
//!    noise stream is stream id `2 i + 1`. (`rand_chacha::ChaCha8Rng::from_seed(key)` then
//!    `set_stream(id)`.)
//!
//! 3. Its sensing stream (PSD noise and pointing error, drawn only when a
//!    sensor model is on) is the noise stream's key and stream id started at word position
//!    `2^66` (`set_word_pos(1 << 66)`): disjoint from the actuation draws, which would need 2^66
//!    words to reach it.
//!
//! 4. Its machine stream (the tolerance draws of its machine as built, drawn only when a
//!    tolerance is set) is the pose stream's key and stream id started at word position `2^66`:
//!    disjoint from the pose draws.
//!
//! 5. Its campaign streams (`losloc campaign`, `crate::calibration::campaign`): the pose stream's
//!    key and id at word position `2^67` for the campaign's poses, the noise stream's at `2^67`
//!    for its readings' noise: disjoint from every stream above.
//!
//! Pose, actuation, sensing and machine streams are separate, so changing eta, sigma or a sensor model
//! keeps every trial's pose pair and its other noise (common random numbers across variants of an
//! experiment).

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The random-number generator used for every stream.
pub type TrialRng = ChaCha8Rng;

/// SplitMix64's output function (Steele, Lea, Flood 2014).
pub fn splitmix64(mut z: u64) -> u64 {
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The 256-bit ChaCha key of a master seed.
pub fn key(seed: u64) -> [u8; 32] {
    let mut k = [0u8; 32];
    for j in 0..4u64 {
        let w = splitmix64(seed.wrapping_add((j + 1).wrapping_mul(0x9E37_79B9_7F4A_7C15)));
        k[(j as usize) * 8..(j as usize + 1) * 8].copy_from_slice(&w.to_le_bytes());
    }
    k
}

/// Trial `index`'s pose stream.
pub fn pose_rng(seed: u64, index: u64) -> TrialRng {
    stream(seed, index.wrapping_mul(2))
}

/// Trial `index`'s actuation-noise stream.
pub fn actuation_rng(seed: u64, index: u64) -> TrialRng {
    stream(seed, index.wrapping_mul(2).wrapping_add(1))
}

/// Word position where trial `index`'s sensing stream starts inside its noise stream.
pub const SENSING_WORD_POS: u128 = 1 << 66;

/// Trial `index`'s sensing-noise stream.
pub fn sensing_rng(seed: u64, index: u64) -> TrialRng {
    let mut rng = actuation_rng(seed, index);
    rng.set_word_pos(SENSING_WORD_POS);
    rng
}

/// Trial `index`'s machine stream (the tolerance draws of its machine as built).
pub fn machine_rng(seed: u64, index: u64) -> TrialRng {
    let mut rng = pose_rng(seed, index);
    rng.set_word_pos(SENSING_WORD_POS);
    rng
}

/// Word position where trial `index`'s campaign streams start (`losloc campaign`): the pose
/// stream's key and id for the campaign's poses, the noise stream's for its readings' noise,
/// both at `2^67`, disjoint from every other stream.
pub const CAMPAIGN_WORD_POS: u128 = 1 << 67;

/// Trial `index`'s campaign pose stream.
pub fn campaign_pose_rng(seed: u64, index: u64) -> TrialRng {
    let mut rng = pose_rng(seed, index);
    rng.set_word_pos(CAMPAIGN_WORD_POS);
    rng
}

/// Trial `index`'s campaign sensing stream.
pub fn campaign_sensing_rng(seed: u64, index: u64) -> TrialRng {
    let mut rng = actuation_rng(seed, index);
    rng.set_word_pos(CAMPAIGN_WORD_POS);
    rng
}

fn stream(seed: u64, id: u64) -> TrialRng {
    let mut rng = ChaCha8Rng::from_seed(key(seed));
    rng.set_stream(id);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    #[test]
    fn streams_are_distinct_and_reproducible() {
        let a: u64 = pose_rng(1, 0).next_u64();
        assert_eq!(a, pose_rng(1, 0).next_u64());
        assert_ne!(a, actuation_rng(1, 0).next_u64());
        assert_ne!(actuation_rng(1, 0).next_u64(), sensing_rng(1, 0).next_u64());
        assert_ne!(a, machine_rng(1, 0).next_u64());
        assert_ne!(sensing_rng(1, 0).next_u64(), machine_rng(1, 0).next_u64());
        assert_eq!(sensing_rng(1, 3).next_u64(), sensing_rng(1, 3).next_u64());
        assert_ne!(a, pose_rng(1, 1).next_u64());
        assert_ne!(a, pose_rng(2, 0).next_u64());
    }

    #[test]
    fn splitmix_reference_value() {
        // First output of the reference SplitMix64 generator seeded with 0 (state advanced once).
        assert_eq!(splitmix64(0x9E37_79B9_7F4A_7C15), 0xE220_A839_7B1D_CDAF);
    }
}
