//! The one friction curve of the crate: viscous plus Coulomb friction with a smooth sign.
//!
//! ```text
//! sgn_ε(x) = clamp(x / ε, −1, 1)      ε > 0        (a linear zone of half-width ε)
//! sgn_0(x) = sign(x), and 0 at x = 0
//! T_f(ω)   = B ω + C sgn_ε(ω)          B: N·m·s/rad,  C: N·m,  ε: rad/s,  T_f: N·m
//! ```
//!
//! Sign convention: the friction torque has the sign of ω (it opposes motion and is counted
//! as part of the load, which the motor model subtracts from `Kt i`).
//!
//! The smooth sign is odd, monotone, continuous for ε > 0 and exactly ±1 for |x| ≥ ε, so
//! Coulomb friction written as `C·sgn_ε(ω)` has its full magnitude once the shaft turns and
//! no jump at standstill (which keeps observers and integrators from chattering). A rational
//! form x/(|x| + ε) would still be 1.2 % short of ±1 at x = 80ε.
//!
//! Everything that needs a sign of this kind uses [`SmoothSign`], which holds 1/ε so that a
//! step costs one multiply and a clamp: the rolling torque observer's friction model, a
//! motor's friction (`MotorParams::friction` gives its parameters), and
//! the simulated plant's Coulomb friction and rolling resistance.

use crate::error::{Error, non_negative};
use crate::real::{Real, c, clamp_unit};

/// The smooth sign sgn_ε of the [module docs](self), with 1/ε computed once.
///
/// ```
/// use terrain_observer::SmoothSign;
/// let s = SmoothSign::new(0.5_f64);
/// assert_eq!(s.at(0.25), 0.5);
/// assert_eq!(s.at(-3.0), -1.0);
/// // ε = 0: the hard sign, 0 at 0
/// assert_eq!(SmoothSign::new(0.0_f64).at(-1e-9), -1.0);
/// assert_eq!(SmoothSign::new(0.0_f64).at(0.0), 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothSign<T> {
    /// 1/ε, or a huge finite gain for ε ≤ 0 (the hard sign)
    inv_width: T,
}

impl<T: Real> SmoothSign<T> {
    /// sgn_ε with half-width `width` = ε (in the unit of its argument); ε ≤ 0 or NaN gives
    /// the hard sign.
    pub fn new(width: T) -> Self {
        Self {
            inv_width: if width > T::zero() {
                T::one() / width
            } else {
                c(1e30)
            },
        }
    }

    /// sgn_ε(x); NaN stays NaN.
    #[inline(always)]
    pub fn at(&self, x: T) -> T {
        clamp_unit(x * self.inv_width)
    }
}

/// sgn_ε(x) in one call (see [`SmoothSign`], which computes 1/ε once for repeated use).
///
/// ```
/// use terrain_observer::smooth_sign;
/// assert_eq!(smooth_sign(0.25_f64, 0.5), 0.5);
/// assert_eq!(smooth_sign(3.0_f64, 0.5), 1.0);
/// assert_eq!(smooth_sign(-3.0_f64, 0.0), -1.0);
/// ```
#[inline]
pub fn smooth_sign<T: Real>(x: T, epsilon: T) -> T {
    SmoothSign::new(epsilon).at(x)
}

/// Friction parameters: `T_f(ω) = B ω + C sgn_ε(ω)` (see the [module docs](self)).
///
/// ```
/// use terrain_observer::Friction;
/// let f = Friction { viscous: 0.3711e-3_f64, coulomb: 0.01901, epsilon: 0.5 };
/// approx::assert_relative_eq!(f.torque(0.25), 0.3711e-3 * 0.25 + 0.5 * 0.01901);
/// approx::assert_relative_eq!(f.torque(-2.0), -(0.3711e-3 * 2.0 + 0.01901));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Friction<T> {
    /// Viscous coefficient B, N·m/(rad/s) (≥ 0).
    pub viscous: T,
    /// Coulomb torque C, N·m (≥ 0; 0 disables the Coulomb term).
    pub coulomb: T,
    /// Half-width ε of the smooth sign, rad/s (≥ 0; 0: hard sign).
    pub epsilon: T,
}

impl<T: Real> Friction<T> {
    /// Viscous friction only (the paper's Fig. 4).
    pub fn viscous(viscous: T) -> Self {
        Self {
            viscous,
            coulomb: T::zero(),
            epsilon: T::zero(),
        }
    }

    /// No friction at all.
    pub fn none() -> Self {
        Self::viscous(T::zero())
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::Negative`] naming `"viscous"`, `"coulomb"` or
    /// `"epsilon"`.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative(self.viscous, "viscous")?;
        non_negative(self.coulomb, "coulomb")?;
        non_negative(self.epsilon, "epsilon")?;
        Ok(())
    }

    /// `B ω + C sgn_ε(ω)`, N·m, at `speed` ω (rad/s).
    pub fn torque(&self, speed: T) -> T {
        FrictionCurve::of(*self).torque(speed)
    }

    /// The curve with 1/ε computed once, for stepping.
    ///
    /// # Errors
    /// See [`validate`](Self::validate).
    pub fn curve(&self) -> Result<FrictionCurve<T>, Error> {
        self.validate()?;
        Ok(FrictionCurve::of(*self))
    }
}

/// A validated [`Friction`] with 1/ε computed once: what an observer or a plant steps with.
///
/// ```
/// use terrain_observer::Friction;
/// let curve = Friction { viscous: 1e-3_f64, coulomb: 0.02, epsilon: 0.5 }.curve()?;
/// approx::assert_relative_eq!(curve.torque(10.0), 1e-3 * 10.0 + 0.02);
/// assert_eq!(curve.params().coulomb, 0.02);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionCurve<T> {
    params: Friction<T>,
    sign: SmoothSign<T>,
}

impl<T: Real> FrictionCurve<T> {
    fn of(params: Friction<T>) -> Self {
        Self {
            params,
            sign: SmoothSign::new(params.epsilon),
        }
    }

    /// `B ω + C sgn_ε(ω)`, N·m; the Coulomb term is skipped when C = 0.
    #[inline(always)]
    pub fn torque(&self, speed: T) -> T {
        let p = &self.params;
        let coulomb = if p.coulomb > T::zero() {
            p.coulomb * self.sign.at(speed)
        } else {
            T::zero()
        };
        p.viscous * speed + coulomb
    }

    /// The parameters.
    pub fn params(&self) -> &Friction<T> {
        &self.params
    }
}

/// Coulomb friction with static (breakaway) friction and a Stribeck curve between them
/// (Canudas de Wit et al., 1995), the friction of a real brushed motor near zero speed.
///
/// ```text
/// turning (ω ≠ 0):  T_s(ω) = sgn(ω)·(C + (C_s − C)·exp(−(ω/v_s)²))
/// stuck (ω = 0):    T = clamp(τ, −C_s, C_s)   the friction holds a driving torque τ up to C_s,
///                                             and the shaft breaks away beyond it
/// C: kinetic (Coulomb) level, N·m;  C_s ≥ C: static level, N·m;  v_s > 0: Stribeck speed, rad/s
/// ```
///
/// Same sign convention as [`Friction`]. Small brushed gearmotors have C_s about 1.1–1.5 C and
/// v_s well below their running speed. Above a few v_s the curve is C: the kinetic level is
/// what an observer's `C·sgn_ε(ω)` stands for.
///
/// ```
/// use terrain_observer::friction::Stribeck;
/// let f = Stribeck { coulomb: 0.02_f64, static_friction: 0.03, stribeck_speed: 1.0 };
/// assert_eq!(f.torque(0.0), 0.0);
/// approx::assert_relative_eq!(f.torque(1e-9), 0.03, max_relative = 1e-9);
/// approx::assert_relative_eq!(f.torque(-5.0), -0.02, max_relative = 1e-9);
/// // stuck: holds 25 mN·m, breaks away at 30 mN·m
/// assert_eq!(f.holding(0.025), Some(0.025));
/// assert_eq!(f.holding(-0.031), None);
/// # assert!(f.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Stribeck<T> {
    /// The kinetic (Coulomb) level C, N·m.
    pub coulomb: T,
    /// The static (breakaway) level C_s ≥ C, N·m.
    pub static_friction: T,
    /// The Stribeck speed v_s, rad/s.
    pub stribeck_speed: T,
}

impl<T: Real> Stribeck<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] / [`Error::Negative`] naming `"coulomb"`, [`Error::OutOfRange`]
    /// naming `"static_friction"` below C, [`Error::NonPositive`] naming `"stribeck_speed"`.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative(self.coulomb, "coulomb")?;
        crate::error::finite(self.static_friction, "static_friction")?;
        let above = self.static_friction >= self.coulomb;
        if !above {
            return Err(Error::OutOfRange {
                name: "static_friction",
                expected: "at least the kinetic level `coulomb`",
            });
        }
        crate::error::positive(self.stribeck_speed, "stribeck_speed")?;
        Ok(())
    }

    /// The friction while the shaft turns at `speed` (rad/s), N·m (0 at 0).
    pub fn torque(&self, speed: T) -> T {
        if speed == T::zero() {
            return T::zero();
        }
        let x = speed / self.stribeck_speed;
        let level = self.coulomb + (self.static_friction - self.coulomb) * (-(x * x)).exp();
        if speed > T::zero() { level } else { -level }
    }

    /// The friction of a stuck shaft under the driving torque `driving` (N·m): `Some(driving)`
    /// while |driving| ≤ C_s (it stays stuck), `None` beyond (it breaks away).
    pub fn holding(&self, driving: T) -> Option<T> {
        (driving.abs() <= self.static_friction).then_some(driving)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_smooth_sign_is_odd_monotone_and_saturates_at_its_width() {
        let s = SmoothSign::new(0.5_f64);
        let mut last = -2.0;
        for k in -100..=100 {
            let x = f64::from(k) * 0.01;
            assert_eq!(s.at(x), -s.at(-x));
            assert!(s.at(x) >= last);
            last = s.at(x);
        }
        assert_eq!(s.at(0.5), 1.0);
        assert_eq!(s.at(0.4999), 0.4999 / 0.5);
        assert!(s.at(f64::NAN).is_nan());
    }

    #[test]
    fn a_zero_coulomb_term_is_exactly_viscous_friction() {
        let curve = Friction::viscous(2e-3_f64).curve().unwrap();
        for w in [-50.0, -1e-3, 0.0, 1e-3, 50.0] {
            assert_eq!(curve.torque(w), 2e-3 * w);
        }
    }

    #[test]
    fn negative_or_non_finite_friction_is_named() {
        let f = Friction {
            viscous: 1e-3,
            coulomb: -0.1,
            epsilon: 0.1,
        };
        assert_eq!(f.curve(), Err(Error::Negative { name: "coulomb" }));
        let f = Friction {
            viscous: f64::NAN,
            ..Friction::none()
        };
        assert_eq!(f.validate(), Err(Error::NonFinite { name: "viscous" }));
        let f = Friction {
            epsilon: -1.0,
            ..Friction::none()
        };
        assert_eq!(f.validate(), Err(Error::Negative { name: "epsilon" }));
    }
}
