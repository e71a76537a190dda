//! The rolling torque observer (paper section 2.5, Fig. 4): the disturbance observer with the
//! motor's own friction removed inside the filter, so what is left is the reaction torque of
//! the ground at the motor shaft.
//!
//! ```text
//! u[k]      = Kt_n i[k] + J_n G ω[k] − B_n ω[k] − C_n sgn_ε(ω[k])
//! y[k]      = a y[k−1] + b0 u[k] + b1 u[k−1]
//! T̂_roll[k] = y[k] − J_n G ω[k]
//! i.e.  T̂_roll = Q(s)·(Kt_n i − J_n s ω − B_n ω − C_n sgn_ε ω) = Q(s)·T_load   (exact model)
//! ```
//!
//! Because the friction is removed *before* the filter, the estimate of a constant load is
//! exact on a speed ramp: `B_n ω` does not lag behind ω (subtracting `B_n ω` after the filter,
//! as some implementations do, leaves an error `B_n·(Q(s) − 1)·ω = −B_n ω̇/G` on a ramp).
//! Without the Coulomb term the estimate shows a step of `±C` whenever ω changes sign; with
//! it (smooth sign of width ε, see [`smooth_sign`](crate::smooth_sign)) the step disappears.
//! The nominal-mismatch formulas of the [`dob`](crate::dob) module hold with
//! `T_dis` replaced by the load torque (and `B − B_n` leaking `(B − B_n)·ω`).

use crate::Error;
use crate::dob::{ObserverCore, ObserverOutput, ObserverParams};
use crate::lowpass::LowPass;
use crate::motor::MotorParams;
use crate::real::{Real, clamp_unit, non_negative, reciprocal_width};

/// The friction model removed by the rolling torque observer.
///
/// ```text
/// T_f(ω) = B_n ω + C_n sgn_ε(ω),  sgn_ε(ω) = clamp(ω/ε, −1, 1)   B_n: N·m·s/rad, C_n: N·m, ε: rad/s
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Friction<T> {
    /// Viscous coefficient B_n, N·m/(rad/s).
    pub viscous: T,
    /// Coulomb torque C_n, N·m (0 disables the Coulomb term).
    pub coulomb: T,
    /// Width ε of the smooth sign, rad/s (0: hard sign).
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

    /// The motor's B and C, with a smooth sign of width `epsilon` (rad/s).
    ///
    /// ```
    /// use terrain_observer::{Friction, MotorParams};
    /// let f = Friction::from_motor(&MotorParams::<f64>::platform_motor_1(), 0.5);
    /// assert_eq!(f.coulomb, 0.01901);
    /// approx::assert_relative_eq!(f.torque(0.25), 0.3711e-3 * 0.25 + 0.5 * 0.01901);
    /// approx::assert_relative_eq!(f.torque(2.0), 0.3711e-3 * 2.0 + 0.01901);
    /// ```
    pub fn from_motor(motor: &MotorParams<T>, epsilon: T) -> Self {
        Self {
            viscous: motor.viscous_friction,
            coulomb: motor.coulomb_friction,
            epsilon,
        }
    }

    /// `B_n ω + C_n sgn_ε(ω)`, N·m.
    #[inline]
    pub fn torque(&self, speed: T) -> T {
        self.torque_with(speed, reciprocal_width(self.epsilon))
    }

    /// [`torque`](Self::torque) with 1/ε given (precomputed by the observer); the Coulomb
    /// term is skipped when it is zero.
    #[inline(always)]
    pub(crate) fn torque_with(&self, speed: T, inv_epsilon: T) -> T {
        let coulomb = if self.coulomb > T::zero() {
            self.coulomb * clamp_unit(speed * inv_epsilon)
        } else {
            T::zero()
        };
        self.viscous * speed + coulomb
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
}

/// The rolling torque observer (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{Discretisation, Friction, ObserverParams, RollingTorqueObserver};
/// let p = ObserverParams { torque_constant: 0.1_f64, inertia: 1e-3, cutoff: 200.0, sample_time: 1e-3, method: Discretisation::BackwardEuler };
/// let mut rtob = RollingTorqueObserver::new(p, Friction::viscous(2e-4))?;
/// // 50 rad/s steady with 0.3 A: Kt i = 0.03 N·m, of which B ω = 0.01 N·m is friction
/// let mut out = rtob.step(0.3, 50.0)?;
/// for _ in 0..300 { out = rtob.step(0.3, 50.0)?; }
/// approx::assert_relative_eq!(out.torque, 0.02, max_relative = 1e-9);
/// approx::assert_relative_eq!(out.friction, 0.01, max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RollingTorqueObserver<T> {
    core: ObserverCore<T>,
    friction: Friction<T>,
    /// 1/ε of the friction's smooth sign (no division on the hot path)
    inv_epsilon: T,
}

impl<T: Real> RollingTorqueObserver<T> {
    /// Validates the settings and starts from a zero estimate.
    ///
    /// # Errors
    /// See [`ObserverParams::validate`] and [`Friction::validate`].
    pub fn new(params: ObserverParams<T>, friction: Friction<T>) -> Result<Self, Error> {
        let core = ObserverCore::new(&params)?;
        friction.validate()?;
        Ok(Self {
            core,
            friction,
            inv_epsilon: reciprocal_width(friction.epsilon),
        })
    }

    /// Takes one sample of armature current (A) and shaft speed (rad/s); see
    /// [`DisturbanceObserver::step`](crate::DisturbanceObserver::step) for the refusal rules.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"current"`, `"speed"` or `"estimate"`; the state is then
    /// unchanged.
    #[inline]
    pub fn step(&mut self, current: T, speed: T) -> Result<ObserverOutput<T>, Error> {
        let out = self
            .core
            .evaluate(current, speed, self.friction_at(speed))?;
        self.core.commit(&out);
        Ok(out)
    }

    #[inline(always)]
    fn friction_at(&self, speed: T) -> T {
        self.friction.torque_with(speed, self.inv_epsilon)
    }

    /// The step's arithmetic without the check (see [`ObserverCore::compute`]).
    #[inline(always)]
    pub(crate) fn compute(&self, current: T, speed: T) -> ObserverOutput<T> {
        self.core.compute(current, speed, self.friction_at(speed))
    }

    /// Takes in a sample whose output came from [`compute`](Self::compute) and was checked.
    #[inline]
    pub(crate) fn commit(&mut self, out: &ObserverOutput<T>) {
        self.core.commit(out);
    }

    /// The last estimate at `speed`, N·m.
    pub fn estimate(&self, speed: T) -> T {
        self.core.estimate(speed)
    }

    /// Starts bumplessly at a known rolling `torque` (N·m) while turning at `speed` (rad/s).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"torque"` or `"speed"`.
    pub fn set_estimate(&mut self, torque: T, speed: T) -> Result<(), Error> {
        self.core.set_estimate(torque, speed)
    }

    /// Back to a zero estimate at standstill.
    pub fn reset(&mut self) {
        self.core.reset();
    }

    /// The friction model it removes.
    pub fn friction(&self) -> &Friction<T> {
        &self.friction
    }

    /// The discretised Q-filter.
    pub fn filter(&self) -> &LowPass<T> {
        self.core.filter()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Discretisation;
    use approx::assert_relative_eq;

    fn params() -> ObserverParams<f64> {
        ObserverParams::from_motor(
            &MotorParams::platform_motor_1(),
            300.0,
            1e-3,
            Discretisation::Tustin,
        )
    }

    #[test]
    fn negative_friction_is_named() {
        let f = Friction {
            viscous: 1e-3,
            coulomb: -0.1,
            epsilon: 0.1,
        };
        assert_eq!(
            RollingTorqueObserver::new(params(), f),
            Err(Error::Negative { name: "coulomb" })
        );
        let f = Friction {
            viscous: f64::NAN,
            coulomb: 0.0,
            epsilon: 0.1,
        };
        assert_eq!(
            RollingTorqueObserver::new(params(), f),
            Err(Error::NonFinite { name: "viscous" })
        );
    }

    #[test]
    fn with_zero_friction_it_is_the_disturbance_observer() {
        let mut r = RollingTorqueObserver::new(params(), Friction::viscous(0.0)).unwrap();
        let mut d = crate::DisturbanceObserver::new(params()).unwrap();
        for k in 0..50 {
            let (i, w) = (0.1 * f64::from(k % 7), 3.0 * f64::from(k % 5) - 4.0);
            assert_eq!(r.step(i, w).unwrap().torque, d.step(i, w).unwrap().torque);
        }
    }

    #[test]
    fn a_refused_sample_keeps_the_state() {
        let mut r = RollingTorqueObserver::new(
            params(),
            Friction::from_motor(&MotorParams::platform_motor_1(), 0.5),
        )
        .unwrap();
        r.step(0.2, 10.0).unwrap();
        let before = r;
        assert!(r.step(f64::NAN, 10.0).is_err());
        assert!(r.step(0.2, f64::NEG_INFINITY).is_err());
        assert_eq!(r, before);
        assert_relative_eq!(r.estimate(10.0), before.estimate(10.0));
    }
}
