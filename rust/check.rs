//! The rules a configuration's values obey ([`Check`]), each stated once:
//! the part that owns a value (the cart-pole's parameters, the debris, the
//! law, the filter, the world) declares its rule as a constant, checks its
//! fields with it, and [`Scenario`](crate::episode::Scenario)'s field table
//! names the same constant, so that what the docs and the Python stubs say of a
//! field is what its part enforces.

use std::fmt;

use crate::{Error, Result};

/// The rule a value must obey: checked by the part that owns the value, and
/// printed in the field table of the docs.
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

impl Check {
    /// Checks a float, naming `argument`: "must be finite and > 0, got -1".
    pub fn float(self, argument: &str, value: f64) -> Result<()> {
        check_float(argument, value, self)
    }

    /// Checks a float when there is one (None obeys every rule).
    pub fn optional(self, argument: &str, value: Option<f64>) -> Result<()> {
        value.map_or(Ok(()), |v| check_float(argument, v, self))
    }

    /// Checks a count, naming `argument`.
    pub fn count(self, argument: &str, value: usize) -> Result<()> {
        match self {
            Check::Any => Ok(()),
            Check::Count(a, b) if (a..=b).contains(&value) => Ok(()),
            Check::Count(a, b) if b == usize::MAX => Err(Error::invalid(
                argument,
                format!("must be at least {a}, got {value}"),
            )),
            Check::Count(_, b) if value > b => Err(Error::invalid(
                argument,
                format!("must be at most {b}, got {value}"),
            )),
            Check::Count(a, b) => Err(Error::invalid(
                argument,
                format!("must lie in [{a}, {b}], got {value}"),
            )),
            c => Err(mismatch(argument, c)),
        }
    }

    /// Checks a `(low, high)` pair, naming `argument` (or `argument[i]` for
    /// the element at fault): an ordered rule checks the order too, any other
    /// rule each element.
    pub fn pair(self, argument: &str, (low, high): (f64, f64)) -> Result<()> {
        match self {
            Check::Ordered | Check::OrderedWithin(_) => {
                let each = match self {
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

    /// Checks each element, naming `argument[i]` for the one at fault.
    pub fn each(self, argument: &str, values: &[f64]) -> Result<()> {
        for (i, &x) in values.iter().enumerate() {
            check_float(&format!("{argument}[{i}]"), x, self)?;
        }
        Ok(())
    }

    /// The rule of a type whose every value is valid (seeds, names).
    pub fn any(self, argument: &str) -> Result<()> {
        match self {
            Check::Any => Ok(()),
            c => Err(mismatch(argument, c)),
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
            Check::AbsBelow(b) => format!("finite with |x| < {}", Short(b)),
            Check::Within(a, b) => format!("in [{}, {}]", Short(a), Short(b)),
            c => format!("finite and {c}"),
        };
        Err(Error::invalid(
            argument,
            format!("must be {rule}, got {value}"),
        ))
    }
}

/// `value` if it is finite: [`Check::Finite`], for a caller that keeps the value.
pub fn check_finite(argument: &str, value: f64) -> Result<f64> {
    Check::Finite.float(argument, value).map(|()| value)
}

/// `value` if it is finite and `>= 0`: [`Check::NonNegative`].
pub fn check_non_negative(argument: &str, value: f64) -> Result<f64> {
    Check::NonNegative.float(argument, value).map(|()| value)
}

/// `value` if it is finite and `> 0`: [`Check::Positive`].
pub fn check_positive(argument: &str, value: f64) -> Result<f64> {
    Check::Positive.float(argument, value).map(|()| value)
}
