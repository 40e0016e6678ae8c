//! Seeded random streams. Every random draw in the simulator comes from a ChaCha8 generator
//! built here from the run's seed and a fixed stream id, so that adding a draw in one model never
//! shifts the numbers of another, and the same seed gives bit-identical results on every platform.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// Stream ids, one per model that draws random numbers. Never renumber: recorded runs depend on
/// them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
#[repr(u64)]
pub enum Stream {
    /// Per-robot-instance friction perturbation and its thermal drift.
    Friction = 1,
    /// Per-joint readout gains (the unknown current-to-torque calibration).
    ReadoutGain = 2,
    /// Current-sensing noise, drawn every readout.
    ReadoutNoise = 3,
    /// Jitter of the user loop's polling times.
    LoopJitter = 4,
    /// The G1 torso's sway.
    Sway = 5,
    /// Random waypoints and timings of broad motions.
    Motion = 6,
    /// Per-instance perturbation of the plant model (G1 link masses, hand).
    Plant = 7,
    /// Per-run thermal state (how long the actuators had been running) and gearbox friction
    /// state.
    RunThermal = 8,
    /// Per-run current-sensor offsets.
    ReadoutOffset = 9,
    /// Per-instance motor warming of a later session ([`crate::session`]).
    Warming = 10,
}

/// A seed for the sub-task `tag` of the run seeded with `seed` (splitmix64 of both), so that
/// runs of a protocol get independent, reproducible seeds.
pub fn derive_seed(seed: u64, tag: u64) -> u64 {
    let mut z = seed ^ tag.wrapping_mul(0x9E37_79B9_7F4A_7C15).rotate_left(17);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// A generator for `stream` of the run seeded with `seed`.
pub fn stream_rng(seed: u64, stream: Stream) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream as u64);
    rng
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::Rng;

    fn draws(seed: u64, stream: Stream) -> Vec<u64> {
        let mut rng = stream_rng(seed, stream);
        (0..4).map(|_| rng.random()).collect()
    }

    #[test]
    fn streams_are_reproducible_and_independent() {
        assert_eq!(draws(7, Stream::Friction), draws(7, Stream::Friction));
        assert_ne!(draws(7, Stream::Friction), draws(7, Stream::ReadoutGain));
        assert_ne!(draws(7, Stream::Friction), draws(8, Stream::Friction));
    }

    #[test]
    fn derived_seeds_differ_by_tag_and_seed() {
        assert_eq!(derive_seed(1, 2), derive_seed(1, 2));
        assert_ne!(derive_seed(1, 2), derive_seed(1, 3));
        assert_ne!(derive_seed(1, 2), derive_seed(2, 2));
        assert_ne!(derive_seed(0, 0), 0);
    }
}
