//! The seed tree. Every random draw in the harness comes from a stream derived from the
//! scenario seed by a stable rule, `stream(seed, stage, index)`, so that a unit of work (a map,
//! a trial, a model) draws the same numbers whichever thread runs it and in whatever order.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// The generator used everywhere: ChaCha8, portable and reproducible across platforms.
pub type Rng = ChaCha8Rng;

/// The stage a stream belongs to; part of the derivation so that streams never collide.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(u64)]
pub enum Stage {
    /// Terrain generation, one stream per map.
    Terrain = 1,
    /// Spawn poses of a map's trials.
    Spawn = 2,
    /// Driving trials, one stream per (map, trial).
    Trial = 3,
    /// Model training, one stream per training run.
    Train = 4,
    /// Navigation trials.
    Navigate = 5,
    /// Start-goal pairs of a navigation map.
    NavPairs = 6,
    /// The navigation benchmark's oracle training.
    Oracle = 7,
}

/// SplitMix64 finaliser: a bijective mixer with good avalanche, used to derive child seeds.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The child seed of `(seed, stage, index)`.
pub fn child_seed(seed: u64, stage: Stage, index: u64) -> u64 {
    mix(mix(mix(seed) ^ stage as u64) ^ index)
}

/// A generator for unit `index` of `stage` under the scenario `seed`.
pub fn stream(seed: u64, stage: Stage, index: u64) -> Rng {
    Rng::seed_from_u64(child_seed(seed, stage, index))
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    #[test]
    fn streams_are_reproducible_and_distinct() {
        let a: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(7, Stage::Trial, 3), |r, _: u64| Some(r.random()))
            .collect();
        let b: Vec<u64> = (0..4)
            .map(|_| 0)
            .scan(stream(7, Stage::Trial, 3), |r, _: u64| Some(r.random()))
            .collect();
        assert_eq!(a, b);
        assert_ne!(
            child_seed(7, Stage::Trial, 3),
            child_seed(7, Stage::Trial, 4)
        );
        assert_ne!(
            child_seed(7, Stage::Trial, 3),
            child_seed(7, Stage::Terrain, 3)
        );
        assert_ne!(
            child_seed(7, Stage::Trial, 3),
            child_seed(8, Stage::Trial, 3)
        );
    }
}
