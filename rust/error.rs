//! The core's one error type.
//!
//! Every fallible constructor and entry point returns [`Result<T>`]. Each variant
//! names the argument at fault, so that the Python bindings can raise a
//! `ValueError` that says which argument was wrong and why.

use std::fmt;

/// An error of the core: always about one named argument.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum Error {
    /// A value is outside its domain (negative standard deviation, NaN, empty
    /// array, `low > high`, ...).
    #[error("{argument}: {reason}")]
    InvalidValue {
        /// The argument's name, as the user wrote it (for example `"process_std[1]"`).
        argument: String,
        /// What is wrong with it.
        reason: String,
    },
    /// Arrays whose shapes do not fit together.
    #[error("{argument}: shape mismatch: {reason}")]
    Shape {
        /// The argument's name.
        argument: String,
        /// The shapes found and expected.
        reason: String,
    },
    /// A name that is not one of a fixed set (a resampling scheme, an integrator, ...).
    #[error(
        "{argument}: unknown {what} {given:?}; valid names are {}",
        ValidNames(valid)
    )]
    UnknownName {
        /// The argument's name.
        argument: String,
        /// What kind of name it is ("resampling scheme").
        what: &'static str,
        /// The name given.
        given: String,
        /// Every valid name.
        valid: &'static [&'static str],
    },
    /// A long run was cancelled from outside (Ctrl-C in Python) before it
    /// finished; nothing of it is returned.
    #[error("interrupted")]
    Interrupted,
}

impl Error {
    /// An [`Error::InvalidValue`] for `argument`.
    pub fn invalid(argument: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::InvalidValue {
            argument: argument.into(),
            reason: reason.into(),
        }
    }

    /// An [`Error::Shape`] for `argument`.
    pub fn shape(argument: impl Into<String>, reason: impl Into<String>) -> Self {
        Error::Shape {
            argument: argument.into(),
            reason: reason.into(),
        }
    }

    /// The same error, reported against another argument name (used when a
    /// generic check runs on behalf of a named argument).
    #[must_use]
    pub fn renamed(self, new_argument: &str) -> Self {
        match self {
            Error::InvalidValue { reason, .. } => Error::invalid(new_argument, reason),
            Error::Shape { reason, .. } => Error::shape(new_argument, reason),
            Error::UnknownName {
                what, given, valid, ..
            } => Error::UnknownName {
                argument: new_argument.into(),
                what,
                given,
                valid,
            },
            Error::Interrupted => Error::Interrupted,
        }
    }

    /// The argument the error is about (None for [`Error::Interrupted`]).
    pub fn argument(&self) -> Option<&str> {
        match self {
            Error::InvalidValue { argument, .. }
            | Error::Shape { argument, .. }
            | Error::UnknownName { argument, .. } => Some(argument),
            Error::Interrupted => None,
        }
    }
}

struct ValidNames(&'static [&'static str]);

impl fmt::Display for ValidNames {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for (i, name) in self.0.iter().enumerate() {
            if i > 0 {
                f.write_str(", ")?;
            }
            write!(f, "{name:?}")?;
        }
        Ok(())
    }
}

/// The core's result type.
pub type Result<T> = std::result::Result<T, Error>;

/// A vector of `n` copies of `value`, or an error naming `argument` when the
/// memory cannot be had (rather than aborting the process, which is what an
/// infallible allocation does).
pub fn try_vec<T: Clone>(argument: &str, n: usize, value: T) -> Result<Vec<T>> {
    let mut v = Vec::new();
    v.try_reserve_exact(n).map_err(|_| {
        Error::invalid(
            argument,
            format!(
                "needs {n} values ({} bytes), more memory than can be allocated",
                (n as u128) * std::mem::size_of::<T>() as u128
            ),
        )
    })?;
    v.resize(n, value);
    Ok(v)
}

/// `a * b`, or an error naming `argument` on overflow.
pub fn checked_size(argument: &str, a: usize, b: usize) -> Result<usize> {
    a.checked_mul(b).ok_or_else(|| {
        Error::invalid(
            argument,
            format!("{a} x {b} values overflow the address space"),
        )
    })
}
