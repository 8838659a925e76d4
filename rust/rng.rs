//! Seeded random streams.
//!
//! Every random draw in the crate comes from an [`Rng`] passed in explicitly; nothing
//! reaches for a global or thread-local generator. [`stream`] derives independent
//! streams from one user seed (world layout, sensor noise and each filter draw
//! from different streams), so that a run is a pure function of its
//! configuration and seed, bit for bit.
//!
//! The generator is xoshiro256++ (`rand_xoshiro`): fast (about 1 ns a draw), with a
//! fixed, documented output sequence. `rand`'s `SmallRng` is the same algorithm
//! today but does not promise value stability across releases, which a
//! reproduction package needs.

use rand::{Rng as _, SeedableRng};

/// The crate's random generator.
pub type Rng = rand_xoshiro::Xoshiro256PlusPlus;

/// The generator for `seed`, stream 0.
pub fn from_seed(seed: u64) -> Rng {
    Rng::seed_from_u64(seed)
}

/// Stream `index` of `seed`: the generator seeded by `seed`, advanced by
/// `index` jumps of 2^128 draws. Streams of one seed never overlap in practice.
pub fn stream(seed: u64, index: u32) -> Rng {
    let mut rng = Rng::seed_from_u64(seed);
    for _ in 0..index {
        rng.jump();
    }
    rng
}

/// A generator seeded from the operating system's entropy: for calls where the
/// user asked for no seed.
pub fn from_entropy() -> Rng {
    let mut seed = [0u8; 32];
    rand::rng().fill(&mut seed);
    Rng::from_seed(seed)
}
