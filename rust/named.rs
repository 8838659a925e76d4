//! Enums of named values: one macro, [`named_enum!`], for every fixed set of
//! names in the crate (plants, controllers, integrators, resampling schemes,
//! body kinds, ...), and the [`NamedEnum`] trait that it implements.
//!
//! In the pattern of `particles`' resampling schemes: each variant has one
//! string name, `FromStr` parses it, and an unknown name is an
//! [`Error::UnknownName`](crate::Error::UnknownName) that lists the valid ones.

/// A unit-variant enum whose variants have string names.
pub trait NamedEnum: Sized + Copy + PartialEq + std::fmt::Debug + 'static {
    /// Every valid name, in declaration order.
    const NAMES: &'static [&'static str];

    /// The variant's name.
    fn name(self) -> &'static str;

    /// Parses `name`, reporting an error against `argument`.
    fn parse_named(argument: &str, name: &str) -> crate::Result<Self>;
}

/// Declares `enum $name` of unit variants with string names, and implements
/// [`NamedEnum`], `Display` and `FromStr` for it. The literal after the name
/// says what kind of name it is, for error messages ("resampling scheme").
///
/// The inherent `NAMES`, `name()` and `parse_named()` mirror the trait, so that
/// callers need not import it.
macro_rules! named_enum {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident ($what:literal) {
            $( $(#[$vmeta:meta])* $variant:ident = $text:literal, )+
        }
    ) => {
        $(#[$meta])*
        #[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
        $vis enum $name {
            $( $(#[$vmeta])* $variant, )+
        }

        impl $name {
            /// Every valid name, in declaration order.
            pub const NAMES: &'static [&'static str] = &[$($text),+];

            /// The variant's name.
            pub fn name(self) -> &'static str {
                match self {
                    $( $name::$variant => $text, )+
                }
            }

            /// Parses `name`, reporting an error against `argument`.
            pub fn parse_named(argument: &str, name: &str) -> $crate::Result<Self> {
                name.parse::<$name>().map_err(|e| e.renamed(argument))
            }
        }

        impl $crate::named::NamedEnum for $name {
            const NAMES: &'static [&'static str] = $name::NAMES;

            fn name(self) -> &'static str {
                $name::name(self)
            }

            fn parse_named(argument: &str, name: &str) -> $crate::Result<Self> {
                $name::parse_named(argument, name)
            }
        }

        impl ::std::fmt::Display for $name {
            fn fmt(&self, f: &mut ::std::fmt::Formatter<'_>) -> ::std::fmt::Result {
                f.write_str(self.name())
            }
        }

        impl ::std::str::FromStr for $name {
            type Err = $crate::Error;

            fn from_str(s: &str) -> $crate::Result<Self> {
                match s {
                    $( $text => Ok($name::$variant), )+
                    _ => Err($crate::Error::UnknownName {
                        argument: stringify!($name).into(),
                        what: $what,
                        given: s.into(),
                        valid: $name::NAMES,
                    }),
                }
            }
        }
    };
}
pub(crate) use named_enum;
