//! The disturbance observer (Ohnishi) in derivative-free form (paper section 2.5, Fig. 3).
//!
//! ```text
//! plant:      J dω/dt = Kt i − T_dis,        T_dis = T_load + B ω (+ C sgn ω)   (N·m)
//! observer:   T̂_dis = Q(s)·(Kt_n i − J_n s ω)                  Q(s) = G/(s+G)
//!                   = Q(s)·(Kt_n i + J_n G ω) − J_n G ω        (derivative-free form)
//! discrete:   u[k] = Kt_n i[k] + J_n G ω[k]
//!             y[k] = a y[k−1] + b0 u[k] + b1 u[k−1]            (see `lowpass`)
//!             T̂[k] = y[k] − J_n G ω[k]
//! ```
//!
//! The identity `Q(s)·(−J_n s ω) = Q(s)·J_n G ω − J_n G ω` removes the derivative: the speed
//! is never differentiated numerically, so encoder quantisation is not amplified by 1/Ts.
//! Sign: the estimate is positive when the load brakes positive rotation.
//!
//! # Which current
//! Pass the measured armature current when there is a current sensor (the paper's case): the
//! estimate then also contains the effect of a current loop that does not track. Passing the
//! current reference (`i_ref`, from the controller) avoids sensor noise but includes the
//! current loop's tracking error in the estimate. Both are used in practice.
//!
//! # Nominal-parameter mismatch
//! With plant constants Kt, J and nominal Kt_n, J_n, the observer sees
//! `Kt_n i − J_n ω̇ = (Kt_n/Kt)·T_dis + ((Kt_n/Kt)·J − J_n)·ω̇`. Hence
//!
//! ```text
//! constant speed:         T̂ → (Kt_n/Kt)·T_dis                    a wrong Kt_n scales it
//! constant acceleration α: T̂ → (Kt_n/Kt)·(T_dis + J α) − κ J_n α  a wrong J_n leaks (J − J_n)·α
//! κ = G·Ts·(a + b1)/(1 − a):  1 for Tustin and backward Euler, e^(−x)·x/(1 − e^(−x)) ≈ 1 − x/2
//!     for the zero-order hold and 1 − x for forward Euler (x = G·Ts), the discrete filter's
//!     effective gain on J_n G ω's ramp
//! ```
//!
//! and the error settles with the filter's time constant 1/G.

use crate::error::Error;
use crate::observer::lowpass::AnyForm;
use crate::observer::torque::{NoFriction, ObserverParams, TorqueObserver};
use crate::real::Real;

/// The derivative-free disturbance observer (see the [module docs](self)).
///
/// 56 bytes for `f64` (seven words: the filter's a, b0, b1, y, u[k−1], then Kt_n and J_n·G).
/// Its stepping methods (`step`, `evaluate`, `commit`, `estimate`, `set_estimate`, `reset`,
/// `state`, `filter`) are those of [`TorqueObserver`], which it shares with the
/// [`RollingTorqueObserver`](super::RollingTorqueObserver).
///
/// ```
/// use terrain_observer::{DisturbanceObserver, Discretisation, ObserverParams};
/// let p = ObserverParams { torque_constant: 0.1_f64, inertia: 1e-3, cutoff: 100.0, method: Discretisation::Tustin };
/// let mut dob = DisturbanceObserver::new(p, 1e-3)?;
/// // standing still with 0.2 A: the whole motor torque Kt i = 0.02 N·m is disturbance
/// let mut out = dob.step(0.2, 0.0)?;
/// for _ in 0..400 { out = dob.step(0.2, 0.0)?; }
/// approx::assert_relative_eq!(out.torque, 0.02, max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
pub type DisturbanceObserver<T, M = AnyForm> = TorqueObserver<T, NoFriction, M>;

impl<T: Real> DisturbanceObserver<T> {
    /// Validates `params` at `sample_time` (s) and starts from a zero estimate.
    ///
    /// # Errors
    /// See [`ObserverParams::validate`]; [`Error::NonPositive`] or [`Error::NonFinite`]
    /// naming `"sample_time"`; [`Error::Unstable`] for forward Euler with `G·Ts ≥ 2`.
    pub fn new(params: ObserverParams<T>, sample_time: T) -> Result<Self, Error> {
        Self::with_friction(params, NoFriction, sample_time)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretise::Discretisation;
    use crate::motor::MotorParams;
    use approx::assert_relative_eq;

    const TS: f64 = 1e-4;

    fn params(method: Discretisation) -> ObserverParams<f64> {
        ObserverParams::from_motor(&MotorParams::paper_motor_1(), 500.0, method)
    }

    #[test]
    fn the_observer_fits_in_64_bytes() {
        assert_eq!(core::mem::size_of::<DisturbanceObserver<f64>>(), 56);
        assert_eq!(core::mem::size_of::<DisturbanceObserver<f32>>(), 28);
    }

    #[test]
    fn a_bad_sample_is_refused_and_the_next_good_one_continues() {
        let mut p = params(Discretisation::Tustin);
        p.torque_constant = 4.0; // 4·f64::MAX overflows
        let mut dob = DisturbanceObserver::new(p, TS).unwrap();
        let mut twin = dob;
        dob.step(1.0, 2.0).unwrap();
        twin.step(1.0, 2.0).unwrap();
        assert_eq!(
            dob.step(f64::NAN, 2.0),
            Err(Error::NonFinite { name: "current" })
        );
        assert_eq!(
            dob.step(1.0, f64::INFINITY),
            Err(Error::NonFinite { name: "speed" })
        );
        assert_eq!(
            dob.step(f64::MAX, 0.0),
            Err(Error::NonFinite { name: "estimate" })
        );
        assert_eq!(dob, twin);
        assert_eq!(dob.step(1.5, 2.5), twin.step(1.5, 2.5));
    }

    #[test]
    fn set_estimate_starts_without_a_bump() {
        for m in Discretisation::ALL {
            let mut dob = DisturbanceObserver::new(params(m), TS).unwrap();
            let (kt, w, t) = (0.1196, 30.0, 0.04);
            dob.set_estimate(t, w).unwrap();
            let out = dob.step(t / kt, w).unwrap();
            assert_relative_eq!(out.torque, t, max_relative = 1e-9);
            assert_relative_eq!(dob.estimate(w), t, max_relative = 1e-9);
        }
    }

    #[test]
    fn bad_parameters_are_named() {
        let mut p = params(Discretisation::ZeroOrderHold);
        p.inertia = 0.0;
        assert_eq!(
            DisturbanceObserver::new(p, TS),
            Err(Error::NonPositive { name: "inertia" })
        );
        let mut p = params(Discretisation::ZeroOrderHold);
        p.torque_constant = f64::NAN;
        assert_eq!(
            DisturbanceObserver::new(p, TS),
            Err(Error::NonFinite {
                name: "torque_constant"
            })
        );
        let mut p = params(Discretisation::ForwardEuler);
        p.cutoff = 2.5e4;
        assert_eq!(
            DisturbanceObserver::new(p, TS),
            Err(Error::Unstable {
                method: "forward Euler"
            })
        );
        assert_eq!(
            DisturbanceObserver::new(params(Discretisation::Tustin), 0.0),
            Err(Error::NonPositive {
                name: "sample_time"
            })
        );
    }
}
