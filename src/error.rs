//! The crate's error type, and the checks that produce it.
//!
//! Every refusal names the parameter or input it is about, so a caller can report it without
//! allocating. The checks [`finite`], [`positive`] and [`non_negative`] are what every
//! `validate()` of the crate is written with.

use core::fmt;

use crate::real::Real;

/// Why a parameter or a sample was refused. Small, `Copy`, and usable without `std`.
///
/// Each variant names the offending parameter (the field or argument name as written in the
/// docs, e.g. `"inductance"` or `"sample_time"`), so a caller can report it without
/// allocating.
///
/// ```
/// use terrain_observer::{Error, MotorParams};
/// let mut p = MotorParams::<f64>::paper_motor_1();
/// p.inductance = -1.0;
/// let e = p.validate().unwrap_err();
/// assert_eq!(e, Error::NonPositive { name: "inductance" });
/// assert_eq!(e.to_string(), "`inductance` must be positive");
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Error {
    /// The value is NaN or infinite.
    NonFinite {
        /// The parameter or input.
        name: &'static str,
    },
    /// The value must be strictly positive.
    NonPositive {
        /// The parameter or input.
        name: &'static str,
    },
    /// The value must not be negative.
    Negative {
        /// The parameter or input.
        name: &'static str,
    },
    /// The value is outside its allowed range.
    OutOfRange {
        /// The parameter or input.
        name: &'static str,
        /// The rule it broke, e.g. `"in [0, 1]"`.
        expected: &'static str,
    },
    /// The discretisation would make a stable continuous model unstable (an explicit method
    /// with a sample time too long for the fastest pole).
    Unstable {
        /// The method that failed, in words (e.g. `"forward Euler"`, as
        /// `Discretisation::name` gives it).
        method: &'static str,
    },
    /// A matrix that must be inverted is singular (for example `I − α·Ts·A`).
    Singular {
        /// What was being inverted.
        name: &'static str,
    },
    /// A log does not excite a parameter the identification must fit
    /// ([`ident`](crate::ident)): the parameter cannot be told from the others or from the
    /// noise, so the fit refuses it rather than return a bad value.
    NotExcited {
        /// The parameter (the [`MotorParams`](crate::MotorParams) field).
        parameter: &'static str,
        /// What the log lacks, e.g. `"a reversal of the speed"`.
        lacks: &'static str,
    },
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::NonFinite { name } => write!(f, "`{name}` must be finite"),
            Error::NonPositive { name } => write!(f, "`{name}` must be positive"),
            Error::Negative { name } => write!(f, "`{name}` must not be negative"),
            Error::OutOfRange { name, expected } => write!(f, "`{name}` must be {expected}"),
            Error::Unstable { method } => write!(
                f,
                "{method} discretisation is unstable at this sample time although the continuous model is stable"
            ),
            Error::Singular { name } => write!(f, "`{name}` is singular"),
            Error::NotExcited { parameter, lacks } => {
                write!(f, "the log does not excite `{parameter}`: it lacks {lacks}")
            }
        }
    }
}

impl core::error::Error for Error {}

impl Error {
    /// The same error with the parameter `from` renamed `to` (for a part whose own name for a
    /// value differs from its owner's field).
    pub(crate) fn renamed(self, from: &'static str, to: &'static str) -> Self {
        let swap = |name: &'static str| if name == from { to } else { name };
        match self {
            Error::NonFinite { name } => Error::NonFinite { name: swap(name) },
            Error::NonPositive { name } => Error::NonPositive { name: swap(name) },
            Error::Negative { name } => Error::Negative { name: swap(name) },
            Error::OutOfRange { name, expected } => Error::OutOfRange {
                name: swap(name),
                expected,
            },
            Error::Singular { name } => Error::Singular { name: swap(name) },
            e @ (Error::Unstable { .. } | Error::NotExcited { .. }) => e,
        }
    }
}

/// Checks that `x` is finite; the error names `name`.
pub(crate) fn finite<T: Real>(x: T, name: &'static str) -> Result<T, Error> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(Error::NonFinite { name })
    }
}

/// Checks that `x` is finite and strictly positive.
pub(crate) fn positive<T: Real>(x: T, name: &'static str) -> Result<T, Error> {
    let x = finite(x, name)?;
    if x > T::zero() {
        Ok(x)
    } else {
        Err(Error::NonPositive { name })
    }
}

/// Checks that `x` is finite and not negative.
pub(crate) fn non_negative<T: Real>(x: T, name: &'static str) -> Result<T, Error> {
    let x = finite(x, name)?;
    if x >= T::zero() {
        Ok(x)
    } else {
        Err(Error::Negative { name })
    }
}

/// Checks that `x` lies in `[lo, hi]` (finite first); the error names `name` and `expected`.
pub(crate) fn within<T: Real>(
    x: T,
    lo: T,
    hi: T,
    name: &'static str,
    expected: &'static str,
) -> Result<T, Error> {
    let x = finite(x, name)?;
    if x >= lo && x <= hi {
        Ok(x)
    } else {
        Err(Error::OutOfRange { name, expected })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::ToString;

    #[test]
    fn every_variant_names_its_parameter_in_display() {
        let cases = [
            (Error::NonFinite { name: "g" }, "`g` must be finite"),
            (Error::NonPositive { name: "g" }, "`g` must be positive"),
            (Error::Negative { name: "g" }, "`g` must not be negative"),
            (
                Error::OutOfRange {
                    name: "g",
                    expected: "in [0, 1]",
                },
                "`g` must be in [0, 1]",
            ),
            (
                Error::Singular { name: "I - a Ts A" },
                "`I - a Ts A` is singular",
            ),
            (
                Error::NotExcited {
                    parameter: "coulomb_friction",
                    lacks: "a reversal of the speed",
                },
                "the log does not excite `coulomb_friction`: it lacks a reversal of the speed",
            ),
        ];
        for (e, s) in cases {
            assert_eq!(e.to_string(), s);
        }
        let u = Error::Unstable {
            method: "forward Euler",
        }
        .to_string();
        assert!(u.starts_with("forward Euler discretisation"), "{u}");
    }

    #[test]
    fn the_checks_name_the_value_they_refuse() {
        assert_eq!(finite(f64::NAN, "x"), Err(Error::NonFinite { name: "x" }));
        assert_eq!(
            positive(0.0_f64, "x"),
            Err(Error::NonPositive { name: "x" })
        );
        assert_eq!(
            non_negative(-1e-300_f64, "x"),
            Err(Error::Negative { name: "x" })
        );
        assert_eq!(non_negative(0.0_f32, "x"), Ok(0.0));
        assert_eq!(
            within(1.5_f64, 0.0, 1.0, "k", "in [0, 1]"),
            Err(Error::OutOfRange {
                name: "k",
                expected: "in [0, 1]"
            })
        );
        assert_eq!(
            within(f64::INFINITY, 0.0, 1.0, "k", "in [0, 1]"),
            Err(Error::NonFinite { name: "k" })
        );
    }

    #[test]
    fn renaming_touches_only_the_named_parameter() {
        let e = Error::OutOfRange {
            name: "cutoff",
            expected: "x",
        };
        assert_eq!(
            e.renamed("cutoff", "residual_cutoff"),
            Error::OutOfRange {
                name: "residual_cutoff",
                expected: "x"
            }
        );
        let other = Error::NonFinite {
            name: "sample_time",
        };
        assert_eq!(other.renamed("cutoff", "residual_cutoff"), other);
    }

    #[test]
    fn error_is_a_core_error() {
        fn takes(_: &dyn core::error::Error) {}
        takes(&Error::NonFinite { name: "x" });
    }
}
