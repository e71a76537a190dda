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
//! it (smooth sign of width ε, see [`SmoothSign`](crate::friction::SmoothSign)) the step disappears.
//! The nominal-mismatch formulas of the [`disturbance`](super::disturbance) module hold with
//! `T_dis` replaced by the load torque (and `B − B_n` leaking `(B − B_n)·ω`).

use crate::error::Error;
use crate::friction::{Friction, FrictionCurve};
use crate::observer::lowpass::{AnyForm, FilterForm};
use crate::observer::torque::{ObserverParams, TorqueObserver};
use crate::real::Real;

/// The rolling torque observer (see the [module docs](self)): a [`TorqueObserver`] that
/// removes a [`FrictionCurve`] inside its filter. Its stepping methods (`step`, `estimate`,
/// `set_estimate`, `reset`, `state`, `filter`) are those of [`TorqueObserver`], shared with
/// the [`DisturbanceObserver`](super::DisturbanceObserver).
///
/// ```
/// use terrain_observer::{Discretisation, Friction, ObserverParams, RollingTorqueObserver};
/// let p = ObserverParams { torque_constant: 0.1_f64, inertia: 1e-3, cutoff: 200.0, method: Discretisation::BackwardEuler };
/// let mut rtob = RollingTorqueObserver::new(p, Friction::viscous(2e-4), 1e-3)?;
/// // 50 rad/s steady with 0.3 A: Kt i = 0.03 N·m, of which B ω = 0.01 N·m is friction
/// let mut out = rtob.step(0.3, 50.0)?;
/// for _ in 0..300 { out = rtob.step(0.3, 50.0)?; }
/// approx::assert_relative_eq!(out.torque, 0.02, max_relative = 1e-9);
/// approx::assert_relative_eq!(out.friction, 0.01, max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
pub type RollingTorqueObserver<T, M = AnyForm> = TorqueObserver<T, FrictionCurve<T>, M>;

impl<T: Real> RollingTorqueObserver<T> {
    /// Validates the settings at `sample_time` (s) and starts from a zero estimate.
    ///
    /// # Errors
    /// As [`DisturbanceObserver::new`](super::DisturbanceObserver::new), and
    /// [`Friction::validate`].
    pub fn new(
        params: ObserverParams<T>,
        friction: Friction<T>,
        sample_time: T,
    ) -> Result<Self, Error> {
        let curve = friction.curve()?;
        Self::with_friction(params, curve, sample_time)
    }
}

impl<T: Real, M: FilterForm> RollingTorqueObserver<T, M> {
    /// The friction model it removes.
    pub fn friction(&self) -> &Friction<T> {
        self.friction_model().params()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretise::Discretisation;
    use crate::motor::MotorParams;
    use crate::observer::disturbance::DisturbanceObserver;
    use approx::assert_relative_eq;

    const TS: f64 = 1e-3;

    fn params() -> ObserverParams<f64> {
        ObserverParams::from_motor(
            &MotorParams::platform_motor_1(),
            300.0,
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
            RollingTorqueObserver::new(params(), f, TS),
            Err(Error::Negative { name: "coulomb" })
        );
        let f = Friction {
            viscous: f64::NAN,
            coulomb: 0.0,
            epsilon: 0.1,
        };
        assert_eq!(
            RollingTorqueObserver::new(params(), f, TS),
            Err(Error::NonFinite { name: "viscous" })
        );
    }

    #[test]
    fn with_zero_friction_it_is_the_disturbance_observer() {
        let mut r = RollingTorqueObserver::new(params(), Friction::viscous(0.0), TS).unwrap();
        let mut d = DisturbanceObserver::new(params(), TS).unwrap();
        for k in 0..50 {
            let (i, w) = (0.1 * f64::from(k % 7), 3.0 * f64::from(k % 5) - 4.0);
            assert_eq!(r.step(i, w).unwrap().torque, d.step(i, w).unwrap().torque);
        }
    }

    #[test]
    fn a_refused_sample_keeps_the_state() {
        let mut r =
            RollingTorqueObserver::new(params(), MotorParams::platform_motor_1().friction(0.5), TS)
                .unwrap();
        r.step(0.2, 10.0).unwrap();
        let before = r;
        assert!(r.step(f64::NAN, 10.0).is_err());
        assert!(r.step(0.2, f64::NEG_INFINITY).is_err());
        assert_eq!(r, before);
        assert_relative_eq!(r.estimate(10.0), before.estimate(10.0));
    }
}
