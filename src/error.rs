//! The crate's error type.

use core::fmt;

use crate::Discretisation;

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
        /// The method that failed.
        method: Discretisation,
    },
    /// A matrix that must be inverted is singular (for example `I − α·Ts·A`).
    Singular {
        /// What was being inverted.
        name: &'static str,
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
                "{method:?} discretisation is unstable at this sample time although the continuous model is stable"
            ),
            Error::Singular { name } => write!(f, "`{name}` is singular"),
        }
    }
}

impl core::error::Error for Error {}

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
        ];
        for (e, s) in cases {
            assert_eq!(e.to_string(), s);
        }
        let u = Error::Unstable {
            method: Discretisation::ForwardEuler,
        }
        .to_string();
        assert!(u.starts_with("ForwardEuler"), "{u}");
    }

    #[test]
    fn error_is_a_core_error() {
        fn takes(_: &dyn core::error::Error) {}
        takes(&Error::NonFinite { name: "x" });
    }
}
