//! What a [`Scenario`](super::Scenario) field is made of: its value's type
//! ([`Field`]), the rule its values obey ([`Check`]), and its description
//! ([`FieldInfo`]).
//!
//! The fields themselves are declared once, in `scenario.rs`; this module is
//! the vocabulary that declaration is written in.

use std::fmt;
use std::hash::{Hash, Hasher};

pub use crate::check::Check;
use crate::named::NamedEnum;
use crate::Result;

/// The type of a [`Scenario`](super::Scenario) field's value.
pub trait Field: Clone + PartialEq + fmt::Debug {
    /// The default, from the literal written in the declaration.
    type Literal;

    /// The value the declaration's literal stands for.
    fn from_literal(literal: Self::Literal) -> Self;

    /// Checks `self` against `check`, naming `argument`.
    fn check(&self, argument: &str, check: Check) -> Result<()>;

    /// Feeds the value to a hasher so that values equal by `==` hash alike
    /// (`-0.0` as `0.0`).
    fn hash_into<H: Hasher>(&self, state: &mut H);
}

fn hash_f64<H: Hasher>(v: f64, state: &mut H) {
    // 0.0 == -0.0, so both must hash alike; NaN never passes validation.
    let v = if v == 0.0 { 0.0 } else { v };
    v.to_bits().hash(state);
}

impl Field for f64 {
    type Literal = f64;
    fn from_literal(literal: f64) -> Self {
        literal
    }
    fn check(&self, argument: &str, check: Check) -> Result<()> {
        check.float(argument, *self)
    }
    fn hash_into<H: Hasher>(&self, state: &mut H) {
        hash_f64(*self, state);
    }
}

impl Field for usize {
    type Literal = usize;
    fn from_literal(literal: usize) -> Self {
        literal
    }
    fn check(&self, argument: &str, check: Check) -> Result<()> {
        check.count(argument, *self)
    }
    fn hash_into<H: Hasher>(&self, state: &mut H) {
        self.hash(state);
    }
}

impl Field for u64 {
    type Literal = u64;
    fn from_literal(literal: u64) -> Self {
        literal
    }
    fn check(&self, argument: &str, check: Check) -> Result<()> {
        check.any(argument)
    }
    fn hash_into<H: Hasher>(&self, state: &mut H) {
        self.hash(state);
    }
}

impl Field for Option<f64> {
    type Literal = Option<f64>;
    fn from_literal(literal: Option<f64>) -> Self {
        literal
    }
    fn check(&self, argument: &str, check: Check) -> Result<()> {
        check.optional(argument, *self)
    }
    fn hash_into<H: Hasher>(&self, state: &mut H) {
        self.is_some().hash(state);
        if let Some(v) = self {
            hash_f64(*v, state);
        }
    }
}

impl Field for Option<usize> {
    type Literal = Option<usize>;
    fn from_literal(literal: Option<usize>) -> Self {
        literal
    }
    fn check(&self, argument: &str, check: Check) -> Result<()> {
        match self {
            None => Ok(()),
            Some(v) => v.check(argument, check),
        }
    }
    fn hash_into<H: Hasher>(&self, state: &mut H) {
        self.hash(state);
    }
}

impl Field for (f64, f64) {
    type Literal = (f64, f64);
    fn from_literal(literal: (f64, f64)) -> Self {
        literal
    }
    fn check(&self, argument: &str, check: Check) -> Result<()> {
        check.pair(argument, *self)
    }
    fn hash_into<H: Hasher>(&self, state: &mut H) {
        hash_f64(self.0, state);
        hash_f64(self.1, state);
    }
}

impl Field for (f64, f64, f64, f64) {
    type Literal = (f64, f64, f64, f64);
    fn from_literal(literal: Self::Literal) -> Self {
        literal
    }
    fn check(&self, argument: &str, check: Check) -> Result<()> {
        check.each(argument, &[self.0, self.1, self.2, self.3])
    }
    fn hash_into<H: Hasher>(&self, state: &mut H) {
        for x in [self.0, self.1, self.2, self.3] {
            hash_f64(x, state);
        }
    }
}

/// Every named enum is a field, written as its name.
impl<T: NamedEnum + std::hash::Hash> Field for T {
    type Literal = &'static str;
    fn from_literal(literal: &'static str) -> Self {
        match T::parse_named("default", literal) {
            Ok(v) => v,
            // The declaration's literal is ours; a unit test builds every default.
            Err(e) => panic!("a Scenario default is not a valid name: {e}"),
        }
    }
    fn check(&self, argument: &str, check: Check) -> Result<()> {
        check.any(argument)
    }
    fn hash_into<H: Hasher>(&self, state: &mut H) {
        self.hash(state);
    }
}

/// One field's description, from its declaration: for the docs' field table
/// and the Python stubs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FieldInfo {
    /// The field's name (also its Python keyword).
    pub name: &'static str,
    /// Its Rust type, as written in the declaration.
    pub rust_type: &'static str,
    /// Its default, as written in the declaration.
    pub default: &'static str,
    /// Its unit ("" when it has none).
    pub unit: &'static str,
    /// The rule its values obey.
    pub check: Check,
    /// The first line of its doc comment.
    pub summary: &'static str,
    /// Its whole doc comment.
    pub doc: &'static str,
}
