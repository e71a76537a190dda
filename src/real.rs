//! The scalar bound shared by every type of the crate, and small scalar helpers.

use nalgebra::RealField;

/// The scalar every type of the crate is generic over: `f32` or `f64` (any
/// [`nalgebra::RealField`] that is `Copy`).
///
/// It is a bound alias with a blanket implementation, so a user never implements it:
///
/// ```
/// use terrain_observer::Real;
/// fn twice<T: Real>(x: T) -> T { x + x }
/// assert_eq!(twice(1.5_f32), 3.0);
/// assert_eq!(twice(1.5_f64), 3.0);
/// ```
pub trait Real: RealField + Copy {}

impl<T: RealField + Copy> Real for T {}

/// Converts an `f64` constant into `T` (exact for `f64`, rounded to nearest for `f32`).
#[inline(always)]
pub(crate) fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// Smooth sign: the sign function with a linear zone of half-width `epsilon` around zero.
///
/// ```text
/// sgn_ε(x) = clamp(x / ε, −1, 1)      ε > 0
/// sgn_0(x) = sign(x), and 0 at x = 0
/// ```
///
/// It is odd, monotone, continuous for ε > 0, and exactly ±1 for |x| ≥ ε, so Coulomb
/// friction written as `C·sgn_ε(ω)` has its full magnitude once the shaft turns and no jump
/// at standstill (which keeps observers and integrators from chattering). A rational form
/// x/(|x| + ε) would still be 1.2 % short of ±1 at x = 80ε.
///
/// ```
/// use terrain_observer::smooth_sign;
/// assert_eq!(smooth_sign(0.25_f64, 0.5), 0.5);
/// assert_eq!(smooth_sign(3.0_f64, 0.5), 1.0);
/// assert_eq!(smooth_sign(-3.0_f64, 0.0), -1.0);
/// assert_eq!(smooth_sign(0.0_f64, 0.0), 0.0);
/// ```
#[inline]
pub fn smooth_sign<T: Real>(x: T, epsilon: T) -> T {
    clamp_unit(x * reciprocal_width(epsilon))
}

/// `1/ε`, or a huge finite gain for ε = 0 (hard sign, 0 at 0): the factor of
/// [`smooth_sign`] that can be computed once.
#[inline]
pub(crate) fn reciprocal_width<T: Real>(epsilon: T) -> T {
    if epsilon > T::zero() {
        T::one() / epsilon
    } else {
        c(1e30)
    }
}

/// `clamp(x, lo, hi)` by comparisons (one `max` and one `min` instruction on x86; the
/// NaN-aware `f64::max`/`min` cost several); NaN stays NaN. Requires `lo ≤ hi`.
#[inline(always)]
pub(crate) fn clamp<T: Real>(x: T, lo: T, hi: T) -> T {
    if x > hi {
        hi
    } else if x < lo {
        lo
    } else {
        x
    }
}

/// `clamp(x, −1, 1)`; NaN stays NaN.
#[inline(always)]
pub(crate) fn clamp_unit<T: Real>(x: T) -> T {
    clamp(x, -T::one(), T::one())
}

/// The whole number of samples of length `sample_time` that covers `duration` (both s,
/// non-negative and finite): ⌈duration / sample_time⌉, saturating at `u32::MAX`.
pub(crate) fn samples<T: Real>(duration: T, sample_time: T) -> u32 {
    let n = (duration / sample_time).ceil();
    num_traits::ToPrimitive::to_u32(&nalgebra::try_convert::<T, f64>(n).unwrap_or(0.0))
        .unwrap_or(u32::MAX)
}

/// Checks that `x` is finite.
pub(crate) fn finite<T: Real>(x: T, name: &'static str) -> Result<T, crate::Error> {
    if x.is_finite() {
        Ok(x)
    } else {
        Err(crate::Error::NonFinite { name })
    }
}

/// Checks that `x` is finite and strictly positive.
pub(crate) fn positive<T: Real>(x: T, name: &'static str) -> Result<T, crate::Error> {
    let x = finite(x, name)?;
    if x > T::zero() {
        Ok(x)
    } else {
        Err(crate::Error::NonPositive { name })
    }
}

/// Checks that `x` is finite and not negative.
pub(crate) fn non_negative<T: Real>(x: T, name: &'static str) -> Result<T, crate::Error> {
    let x = finite(x, name)?;
    if x >= T::zero() {
        Ok(x)
    } else {
        Err(crate::Error::Negative { name })
    }
}

/// `a` and `b` are both finite, in one compare: `x − x` is 0 for every finite `x` and NaN
/// for NaN and ±∞. Cheaper on a hot path than two `is_finite` tests.
#[inline(always)]
#[allow(clippy::eq_op)]
pub(crate) fn both_finite<T: Real>(a: T, b: T) -> bool {
    (a - a) + (b - b) == T::zero()
}

/// `x` is finite, in one subtraction and one compare.
#[inline(always)]
#[allow(clippy::eq_op)]
pub(crate) fn finite_fast<T: Real>(x: T) -> bool {
    x - x == T::zero()
}

/// `x` is NaN.
#[inline(always)]
#[allow(clippy::eq_op)]
pub(crate) fn is_nan<T: Real>(x: T) -> bool {
    x != x
}
