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
//!
//! # Saving and restoring a generator
//!
//! A filter that is saved mid-run (a Python pickle) must continue exactly where
//! it stopped, so its generator's state must be read out and put back.
//! `rand_xoshiro` keeps the state private and offers it only through its `serde`
//! feature, whose derived format is `struct { s: [u64; 4] }`: [`state`] reads
//! it with a serializer that accepts nothing but that shape, and [`from_state`]
//! writes it back through serde's own value deserializers. That is the
//! library's documented way in, so it stays sound across releases (a
//! transmute would depend on the struct's layout; parsing the `Debug` text on a
//! format that promises nothing).

use rand::rngs::OsRng;
use rand::{SeedableRng, TryRngCore};
use serde::de::value::SeqDeserializer;
use serde::{Deserialize, Serialize};

use crate::{Error, Result};

/// The crate's random generator.
pub type Rng = rand_xoshiro::Xoshiro256PlusPlus;

/// The four 64-bit words of a generator's state.
pub type State = [u64; 4];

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

/// The generator keyed by `key` within stream `index` of `seed`: for draws
/// that must not depend on the order they are made in, such as the endless
/// debris field's chunks (key: the chunk's index), generated in whatever
/// order the cart reaches them. The three words are mixed by SplitMix64's
/// finaliser, one at a time, into the seed of a fresh generator; two distinct
/// (seed, index, key) triples share a generator with probability 2^-64.
pub fn keyed(seed: u64, index: u32, key: u64) -> Rng {
    fn mix(mut z: u64) -> u64 {
        z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    Rng::seed_from_u64(mix(mix(mix(seed) ^ u64::from(index)) ^ key))
}

/// A seed read from the operating system's entropy source: what a seed of
/// `None` means (as numpy's `default_rng(None)`). Read from the OS on every
/// call, not from a process-wide generator, so that processes forked from one
/// parent still draw different seeds.
///
/// # Errors
/// If the operating system cannot provide entropy.
pub fn entropy_seed() -> Result<u64> {
    OsRng.try_next_u64().map_err(|e| {
        Error::invalid(
            "seed",
            format!("None asks for a seed from the operating system, which failed: {e}"),
        )
    })
}

/// A generator seeded from the operating system's entropy (256 bits): for calls
/// where the user asked for no seed and none needs to be recorded.
///
/// # Errors
/// If the operating system cannot provide entropy.
pub fn from_entropy() -> Result<Rng> {
    let mut seed = [0u8; 32];
    OsRng.try_fill_bytes(&mut seed).map_err(|e| {
        Error::invalid(
            "seed",
            format!("None asks for a seed from the operating system, which failed: {e}"),
        )
    })?;
    Ok(Rng::from_seed(seed))
}

/// The generator's state: with [`from_state`], `rng` continues from exactly here.
pub fn state(rng: &Rng) -> State {
    let mut words = Words(Vec::with_capacity(4));
    rng.serialize(&mut words)
        .expect("rand_xoshiro serialises xoshiro256++ as a struct of one [u64; 4]");
    words
        .0
        .try_into()
        .expect("rand_xoshiro serialises xoshiro256++ as four u64 words")
}

/// The generator in state `state` (from [`state`]).
///
/// # Errors
/// If `state` is all zeros: xoshiro's one fixed point, which no seeded
/// generator reaches (it would return zeros for ever).
pub fn from_state(state: State) -> Result<Rng> {
    if state == [0; 4] {
        return Err(Error::invalid(
            "rng",
            "the all-zero state is not a state of xoshiro256++",
        ));
    }
    let fields = SeqDeserializer::<_, SerdeError>::new(std::iter::once(state.to_vec()));
    Rng::deserialize(fields).map_err(|e| Error::invalid("rng", e.0))
}

/// An error of [`Words`] or of deserialising a state: the generator's serde
/// format was not the one expected.
#[derive(Debug)]
struct SerdeError(String);

impl std::fmt::Display for SerdeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for SerdeError {}

impl serde::ser::Error for SerdeError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        SerdeError(msg.to_string())
    }
}

impl serde::de::Error for SerdeError {
    fn custom<T: std::fmt::Display>(msg: T) -> Self {
        SerdeError(msg.to_string())
    }
}

/// A serializer that records the u64 words of structs, tuples and arrays of
/// u64, in order, and refuses every other shape.
struct Words(Vec<u64>);

macro_rules! refuse {
    ($($method:ident($($ty:ty),*)),* $(,)?) => {
        $(fn $method(self, $(_: $ty),*) -> std::result::Result<(), SerdeError> {
            Err(SerdeError(concat!("unexpected ", stringify!($method)).into()))
        })*
    };
}

impl serde::Serializer for &mut Words {
    type Ok = ();
    type Error = SerdeError;
    type SerializeSeq = Self;
    type SerializeTuple = Self;
    type SerializeTupleStruct = Self;
    type SerializeTupleVariant = serde::ser::Impossible<(), SerdeError>;
    type SerializeMap = serde::ser::Impossible<(), SerdeError>;
    type SerializeStruct = Self;
    type SerializeStructVariant = serde::ser::Impossible<(), SerdeError>;

    fn serialize_u64(self, v: u64) -> std::result::Result<(), SerdeError> {
        self.0.push(v);
        Ok(())
    }

    refuse!(
        serialize_bool(bool),
        serialize_i8(i8),
        serialize_i16(i16),
        serialize_i32(i32),
        serialize_i64(i64),
        serialize_u8(u8),
        serialize_u16(u16),
        serialize_u32(u32),
        serialize_f32(f32),
        serialize_f64(f64),
        serialize_char(char),
        serialize_str(&str),
        serialize_bytes(&[u8]),
        serialize_none(),
        serialize_unit(),
        serialize_unit_struct(&'static str),
        serialize_unit_variant(&'static str, u32, &'static str),
    );

    fn serialize_some<T: ?Sized + Serialize>(self, _: &T) -> std::result::Result<(), SerdeError> {
        Err(SerdeError("unexpected serialize_some".into()))
    }

    fn serialize_newtype_struct<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        value: &T,
    ) -> std::result::Result<(), SerdeError> {
        value.serialize(self)
    }

    fn serialize_newtype_variant<T: ?Sized + Serialize>(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: &T,
    ) -> std::result::Result<(), SerdeError> {
        Err(SerdeError("unexpected serialize_newtype_variant".into()))
    }

    fn serialize_seq(self, _: Option<usize>) -> std::result::Result<Self, SerdeError> {
        Ok(self)
    }

    fn serialize_tuple(self, _: usize) -> std::result::Result<Self, SerdeError> {
        Ok(self)
    }

    fn serialize_tuple_struct(
        self,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Self, SerdeError> {
        Ok(self)
    }

    fn serialize_tuple_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Self::SerializeTupleVariant, SerdeError> {
        Err(SerdeError("unexpected serialize_tuple_variant".into()))
    }

    fn serialize_map(
        self,
        _: Option<usize>,
    ) -> std::result::Result<Self::SerializeMap, SerdeError> {
        Err(SerdeError("unexpected serialize_map".into()))
    }

    fn serialize_struct(self, _: &'static str, _: usize) -> std::result::Result<Self, SerdeError> {
        Ok(self)
    }

    fn serialize_struct_variant(
        self,
        _: &'static str,
        _: u32,
        _: &'static str,
        _: usize,
    ) -> std::result::Result<Self::SerializeStructVariant, SerdeError> {
        Err(SerdeError("unexpected serialize_struct_variant".into()))
    }
}

/// The compound shapes [`Words`] accepts: each element is recorded in turn.
macro_rules! record_elements {
    ($($trait:ident :: $method:ident),*) => {
        $(impl serde::ser::$trait for &mut Words {
            type Ok = ();
            type Error = SerdeError;
            fn $method<T: ?Sized + Serialize>(
                &mut self,
                value: &T,
            ) -> std::result::Result<(), SerdeError> {
                value.serialize(&mut **self)
            }
            fn end(self) -> std::result::Result<(), SerdeError> {
                Ok(())
            }
        })*
    };
}

record_elements!(
    SerializeSeq::serialize_element,
    SerializeTuple::serialize_element,
    SerializeTupleStruct::serialize_field
);

impl serde::ser::SerializeStruct for &mut Words {
    type Ok = ();
    type Error = SerdeError;
    fn serialize_field<T: ?Sized + Serialize>(
        &mut self,
        _: &'static str,
        value: &T,
    ) -> std::result::Result<(), SerdeError> {
        value.serialize(&mut **self)
    }
    fn end(self) -> std::result::Result<(), SerdeError> {
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngCore;

    #[test]
    fn a_restored_generator_continues_the_same_sequence() {
        let mut a = stream(42, 3);
        for _ in 0..17 {
            a.next_u64();
        }
        let mut b = from_state(state(&a)).unwrap();
        assert_eq!(a, b);
        let (xs, ys): (Vec<u64>, Vec<u64>) = (0..100).map(|_| (a.next_u64(), b.next_u64())).unzip();
        assert_eq!(xs, ys);
    }

    /// The state is the generator's, not a constant: it moves with every draw
    /// and differs between seeds.
    #[test]
    fn the_state_moves_with_the_generator() {
        let mut a = from_seed(1);
        let s0 = state(&a);
        a.next_u64();
        assert_ne!(state(&a), s0);
        assert_ne!(state(&from_seed(2)), s0);
    }

    /// xoshiro256++'s state is the generator's own four words: the reference
    /// algorithm (Blackman & Vigna) from the state read out predicts the next
    /// output, `rotl(s0 + s3, 23) + s0`.
    #[test]
    fn the_state_is_the_reference_algorithms_state() {
        let mut a = from_seed(9);
        let [s0, _, _, s3] = state(&a);
        assert_eq!(
            a.next_u64(),
            s0.wrapping_add(s3).rotate_left(23).wrapping_add(s0)
        );
    }

    #[test]
    fn the_zero_state_is_refused() {
        assert!(from_state([0; 4]).is_err());
    }

    #[test]
    fn entropy_seeds_differ() {
        let seeds: std::collections::HashSet<u64> =
            (0..8).map(|_| entropy_seed().unwrap()).collect();
        // Eight draws of 64 bits collide with probability below 2^-58.
        assert_eq!(seeds.len(), 8);
        assert_ne!(from_entropy().unwrap(), from_entropy().unwrap());
    }
}
