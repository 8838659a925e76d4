//! What a [`Scenario`](super::Scenario) field is made of: its value's type
//! ([`Field`]), the rule its values obey ([`Check`]), and its description
//! ([`FieldInfo`]).
//!
//! The fields themselves are declared once, in `scenario.rs`; this module is
//! the vocabulary that declaration is written in.

use std::fmt;
use std::hash::{Hash, Hasher};

use crate::named::NamedEnum;
use crate::{Error, Result};

/// The rule a field's values must obey. Checked by
/// [`Scenario::validate`](super::Scenario::validate) and printed in the field
/// table of the docs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Check {
    /// Every value of the type.
    Any,
    /// A finite float (each element, for a tuple).
    Finite,
    /// A finite float > 0 (the inner value, for an optional field).
    Positive,
    /// A finite float >= 0 (each element, for a tuple).
    NonNegative,
    /// A finite float with |x| < the bound.
    AbsBelow(f64),
    /// A finite float in `[low, high]`.
    Within(f64, f64),
    /// An integer in `[low, high]`.
    Count(usize, usize),
    /// A `(low, high)` pair of finite floats with `low <= high`.
    Ordered,
    /// A `(low, high)` pair with `low <= high`, both within `±bound`.
    OrderedWithin(f64),
}

impl fmt::Display for Check {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
            Check::Any => f.write_str("any"),
            Check::Finite => f.write_str("finite"),
            Check::Positive => f.write_str("> 0"),
            Check::NonNegative => f.write_str(">= 0"),
            Check::AbsBelow(b) => write!(f, "|x| < {b}"),
            Check::Within(a, b) => write!(f, "[{}, {}]", Short(a), Short(b)),
            Check::Count(a, b) if b == usize::MAX => write!(f, ">= {a}"),
            Check::Count(a, b) => write!(f, "[{a}, {b}]"),
            Check::Ordered => f.write_str("finite, low <= high"),
            Check::OrderedWithin(b) => {
                write!(f, "low <= high, both in [{}, {}]", Short(-b), Short(b))
            }
        }
    }
}

/// A number as the docs and messages print it: in full, or in scientific
/// notation when very large or small (1e308 in full is 309 digits).
pub(crate) struct Short(pub(crate) f64);

impl fmt::Display for Short {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let x = self.0;
        if x != 0.0 && !(1e-4..1e6).contains(&x.abs()) {
            write!(f, "{x:e}")
        } else {
            write!(f, "{x}")
        }
    }
}

fn mismatch(argument: &str, check: Check) -> Error {
    // A declaration that pairs a rule with a type it does not apply to is a
    // bug of ours; the tests validate every default, so it cannot ship.
    Error::invalid(
        argument,
        format!("internal: the rule {check:?} does not apply"),
    )
}

/// The rule of a type whose every value is valid (seeds, names).
fn any_only(argument: &str, check: Check) -> Result<()> {
    match check {
        Check::Any => Ok(()),
        c => Err(mismatch(argument, c)),
    }
}

fn check_float(argument: &str, value: f64, check: Check) -> Result<()> {
    let ok = value.is_finite()
        && match check {
            Check::Finite => true,
            Check::Positive => value > 0.0,
            Check::NonNegative => value >= 0.0,
            Check::AbsBelow(b) => value.abs() < b,
            Check::Within(a, b) => (a..=b).contains(&value),
            Check::Any => return Ok(()),
            _ => return Err(mismatch(argument, check)),
        };
    if ok {
        Ok(())
    } else {
        let rule = match check {
            Check::Finite => "finite".to_string(),
            Check::AbsBelow(b) => format!("finite with |x| < {b}"),
            Check::Within(a, b) => format!("in [{a}, {b}]"),
            c => format!("finite and {c}"),
        };
        Err(Error::invalid(
            argument,
            format!("must be {rule}, got {value}"),
        ))
    }
}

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
        check_float(argument, *self, check)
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
        match check {
            Check::Any => Ok(()),
            Check::Count(a, b) if (a..=b).contains(self) => Ok(()),
            Check::Count(a, b) if b == usize::MAX => Err(Error::invalid(
                argument,
                format!("must be at least {a}, got {self}"),
            )),
            Check::Count(a, b) => Err(Error::invalid(
                argument,
                format!("must lie in [{a}, {b}], got {self}"),
            )),
            c => Err(mismatch(argument, c)),
        }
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
        any_only(argument, check)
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
        match self {
            None => Ok(()),
            Some(v) => check_float(argument, *v, check),
        }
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
        let (low, high) = *self;
        match check {
            Check::Ordered | Check::OrderedWithin(_) => {
                let each = match check {
                    Check::OrderedWithin(b) => Check::Within(-b, b),
                    _ => Check::Finite,
                };
                check_float(&format!("{argument}[0]"), low, each)?;
                check_float(&format!("{argument}[1]"), high, each)?;
                if low <= high {
                    Ok(())
                } else {
                    Err(Error::invalid(
                        argument,
                        format!("must be (low, high) with low <= high, got ({low}, {high})"),
                    ))
                }
            }
            c => {
                check_float(&format!("{argument}[0]"), low, c)?;
                check_float(&format!("{argument}[1]"), high, c)
            }
        }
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
        let v = [self.0, self.1, self.2, self.3];
        for (i, x) in v.into_iter().enumerate() {
            check_float(&format!("{argument}[{i}]"), x, check)?;
        }
        Ok(())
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
        any_only(argument, check)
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
