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

use crate::lowpass::LowPass;
use crate::motor::MotorParams;
use crate::real::{Real, finite, finite_fast, positive};
use crate::{Discretisation, Error};

/// Settings of a disturbance or rolling-torque observer.
///
/// | field | symbol | unit |
/// |---|---|---|
/// | `torque_constant` | Kt_n (nominal) | N·m/A |
/// | `inertia` | J_n (nominal) | kg·m² |
/// | `cutoff` | G | rad/s |
/// | `sample_time` | Ts | s |
/// | `method` | discretisation of G/(s+G) | – |
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ObserverParams<T> {
    /// Nominal torque constant Kt_n, N·m/A.
    pub torque_constant: T,
    /// Nominal inertia J_n, kg·m².
    pub inertia: T,
    /// Cut-off G of the low-pass Q-filter, rad/s.
    pub cutoff: T,
    /// Sample time Ts, s.
    pub sample_time: T,
    /// How G/(s+G) is discretised.
    pub method: Discretisation,
}

impl<T: Real> ObserverParams<T> {
    /// The nominal constants of `motor` with the given filter settings.
    ///
    /// ```
    /// use terrain_observer::{Discretisation, MotorParams, ObserverParams};
    /// let p = ObserverParams::from_motor(&MotorParams::<f64>::paper_motor_1(), 500.0, 1e-4, Discretisation::ZeroOrderHold);
    /// assert_eq!(p.inertia, 6.1016e-4);
    /// ```
    pub fn from_motor(
        motor: &MotorParams<T>,
        cutoff: T,
        sample_time: T,
        method: Discretisation,
    ) -> Self {
        Self {
            torque_constant: motor.torque_constant,
            inertia: motor.inertia,
            cutoff,
            sample_time,
            method,
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming the field;
    /// [`Error::Unstable`] for forward Euler with `G·Ts ≥ 2`.
    pub fn validate(&self) -> Result<(), Error> {
        self.filter().map(|_| ())
    }

    pub(crate) fn filter(&self) -> Result<LowPass<T>, Error> {
        positive(self.torque_constant, "torque_constant")?;
        positive(self.inertia, "inertia")?;
        let f = LowPass::new(self.cutoff, self.sample_time, self.method)?;
        finite(self.inertia * self.cutoff, "inertia")?;
        Ok(f)
    }
}

/// Everything one observer step computed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ObserverOutput<T> {
    /// The estimated torque, N·m: T̂_dis for the disturbance observer, the rolling torque for
    /// the rolling torque observer.
    pub torque: T,
    /// The filter's input `u = Kt_n i + J_n G ω` (minus the friction model for the rolling
    /// torque observer), N·m.
    pub filter_input: T,
    /// The filter's output `y`, N·m.
    pub filtered: T,
    /// `J_n G ω`, N·m.
    pub inertia_term: T,
    /// Friction removed inside the filter, `B_n ω + C_n sgn_ε(ω)`, N·m (0 for the plain
    /// disturbance observer).
    pub friction: T,
}

/// The derivative-free disturbance observer (see the [module docs](self)).
///
/// 56 bytes for `f64` (seven words: the filter's a, b0, b1, y, u[k−1], then Kt_n and J_n·G).
///
/// ```
/// use terrain_observer::{DisturbanceObserver, Discretisation, ObserverParams};
/// let p = ObserverParams { torque_constant: 0.1_f64, inertia: 1e-3, cutoff: 100.0, sample_time: 1e-3, method: Discretisation::Tustin };
/// let mut dob = DisturbanceObserver::new(p)?;
/// // standing still with 0.2 A: the whole motor torque Kt i = 0.02 N·m is disturbance
/// let mut out = dob.step(0.2, 0.0)?;
/// for _ in 0..400 { out = dob.step(0.2, 0.0)?; }
/// approx::assert_relative_eq!(out.torque, 0.02, max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DisturbanceObserver<T> {
    core: ObserverCore<T>,
}

/// The part both observers share: the Q-filter, Kt_n and J_n·G, and the derivative-free
/// recurrence with a friction term removed inside the filter (0 for the plain observer).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ObserverCore<T> {
    filter: LowPass<T>,
    kt: T,
    jg: T,
}

impl<T: Real> ObserverCore<T> {
    pub(crate) fn new(params: &ObserverParams<T>) -> Result<Self, Error> {
        Ok(Self {
            filter: params.filter()?,
            kt: params.torque_constant,
            jg: params.inertia * params.cutoff,
        })
    }

    /// The step's arithmetic without the check; the output may be committed only if its
    /// `torque` is finite.
    #[inline(always)]
    pub(crate) fn compute(&self, current: T, speed: T, friction: T) -> ObserverOutput<T> {
        let inertia_term = self.jg * speed;
        let u = self.kt * current + (inertia_term - friction);
        let y = self.filter.peek(u);
        ObserverOutput {
            torque: y - inertia_term,
            filter_input: u,
            filtered: y,
            inertia_term,
            friction,
        }
    }

    /// [`compute`](Self::compute), refused unless the torque is finite. One test covers all: a
    /// non-finite current or speed, or an overflow in u or y, makes the torque non-finite
    /// (b0 > 0 is guaranteed by the filter's validation).
    #[inline(always)]
    pub(crate) fn evaluate(
        &self,
        current: T,
        speed: T,
        friction: T,
    ) -> Result<ObserverOutput<T>, Error> {
        let out = self.compute(current, speed, friction);
        if finite_fast(out.torque) {
            Ok(out)
        } else {
            Err(refusal(current, speed))
        }
    }

    #[inline(always)]
    pub(crate) fn commit(&mut self, out: &ObserverOutput<T>) {
        self.filter.commit(out.filter_input, out.filtered);
    }

    pub(crate) fn estimate(&self, speed: T) -> T {
        self.filter.output() - self.jg * speed
    }

    pub(crate) fn set_estimate(&mut self, torque: T, speed: T) -> Result<(), Error> {
        finite(torque, "torque")?;
        finite(speed, "speed")?;
        self.filter
            .set_output(torque + self.jg * speed)
            .map_err(|_| Error::NonFinite { name: "torque" })
    }

    pub(crate) fn reset(&mut self) {
        self.filter.reset();
    }

    pub(crate) fn filter(&self) -> &LowPass<T> {
        &self.filter
    }
}

impl<T: Real> DisturbanceObserver<T> {
    /// Validates `params` and starts from a zero estimate.
    ///
    /// # Errors
    /// See [`ObserverParams::validate`].
    pub fn new(params: ObserverParams<T>) -> Result<Self, Error> {
        Ok(Self {
            core: ObserverCore::new(&params)?,
        })
    }

    /// Takes one sample of armature current `current` (A) and shaft speed `speed` (rad/s).
    ///
    /// # Errors
    /// A sample that is not finite, or that would make the estimate overflow, is refused with
    /// [`Error::NonFinite`] naming `"current"`, `"speed"` or `"estimate"`; the state keeps its
    /// last good value and the next good sample continues from there.
    #[inline]
    pub fn step(&mut self, current: T, speed: T) -> Result<ObserverOutput<T>, Error> {
        let out = self.core.evaluate(current, speed, T::zero())?;
        self.core.commit(&out);
        Ok(out)
    }

    /// The last estimate, N·m (the output of the last accepted step).
    pub fn estimate(&self, speed: T) -> T {
        self.core.estimate(speed)
    }

    /// Starts bumplessly at a known disturbance `torque` (N·m) while turning at `speed`
    /// (rad/s): the state is set to the steady state of that operating point.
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

    /// The discretised Q-filter.
    pub fn filter(&self) -> &LowPass<T> {
        self.core.filter()
    }
}

/// `N` disturbance observers with the same settings, stepped in lockstep over arrays (struct
/// of arrays): the same recurrence as [`DisturbanceObserver`], per lane, written so that the
/// compiler vectorises it. For fleets of identical motors, test benches, and parameter sweeps.
///
/// A lane whose sample is refused (non-finite, or overflowing) keeps its state and reports the
/// non-finite value as its estimate; [`step`](Self::step) returns whether all lanes were
/// accepted. The state
/// arrays are separated by a cache line of padding so that their equal indices are never
/// 4 KiB apart (store-to-load aliasing).
///
/// ```
/// use terrain_observer::{DisturbanceObserver, DisturbanceObserverBank, Discretisation, ObserverParams};
/// let p = ObserverParams { torque_constant: 0.1_f64, inertia: 1e-3, cutoff: 100.0, sample_time: 1e-3, method: Discretisation::ZeroOrderHold };
/// let mut bank = DisturbanceObserverBank::<f64, 4>::new(p)?;
/// let mut one = DisturbanceObserver::new(p)?;
/// let (i, w) = ([0.1, 0.2, f64::NAN, 0.4], [1.0, 2.0, 3.0, 4.0]);
/// let mut torque = [0.0; 4];
/// assert!(!bank.step(&i, &w, &mut torque)); // lane 2 refused
/// assert!(torque[2].is_nan());
/// assert_eq!(torque[1], one.step(0.2, 2.0)?.torque);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C)]
pub struct DisturbanceObserverBank<T, const N: usize> {
    a: T,
    b0: T,
    b1: T,
    kt: T,
    jg: T,
    y: [T; N],
    _pad: [T; 8],
    u_prev: [T; N],
}

impl<T: Real, const N: usize> DisturbanceObserverBank<T, N> {
    /// `N` observers with settings `params`, all starting from a zero estimate.
    ///
    /// # Errors
    /// See [`ObserverParams::validate`].
    pub fn new(params: ObserverParams<T>) -> Result<Self, Error> {
        let (a, b0, b1) = params.filter()?.coefficients();
        Ok(Self {
            a,
            b0,
            b1,
            kt: params.torque_constant,
            jg: params.inertia * params.cutoff,
            y: [T::zero(); N],
            _pad: [T::zero(); 8],
            u_prev: [T::zero(); N],
        })
    }

    /// Steps every lane with its current (A) and speed (rad/s) and writes the estimates
    /// (N·m) into `torque`. Returns `true` if every lane was accepted; a refused lane keeps
    /// its state and its `torque` entry is the non-finite value that caused the refusal.
    #[inline]
    pub fn step(&mut self, current: &[T; N], speed: &[T; N], torque: &mut [T; N]) -> bool {
        let (na, b0, b1, kt, jg) = (-self.a, self.b0, self.b1, self.kt, self.jg);
        let mut all_ok = true;
        if b1 == T::zero() {
            // zero-order hold and the Euler methods: u[k−1] is not needed
            for m in 0..N {
                let jw = jg * speed[m];
                let u = kt * current[m] + jw;
                let y = b0 * u - na * self.y[m];
                let t = y - jw;
                let ok = finite_fast(t);
                self.y[m] = if ok { y } else { self.y[m] };
                torque[m] = t;
                all_ok &= ok;
            }
        } else {
            for m in 0..N {
                let jw = jg * speed[m];
                let u = kt * current[m] + jw;
                let y = (b1 * self.u_prev[m] + b0 * u) - na * self.y[m];
                let t = y - jw;
                let ok = finite_fast(t);
                self.y[m] = if ok { y } else { self.y[m] };
                self.u_prev[m] = if ok { u } else { self.u_prev[m] };
                torque[m] = t;
                all_ok &= ok;
            }
        }
        all_ok
    }

    /// All lanes back to a zero estimate.
    pub fn reset(&mut self) {
        self.y = [T::zero(); N];
        self.u_prev = [T::zero(); N];
    }
}

/// The error for a refused sample: the first non-finite input, else the estimate overflowed.
#[cold]
pub(crate) fn refusal<T: Real>(current: T, speed: T) -> Error {
    if !current.is_finite() {
        Error::NonFinite { name: "current" }
    } else if !speed.is_finite() {
        Error::NonFinite { name: "speed" }
    } else {
        Error::NonFinite { name: "estimate" }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn params(method: Discretisation) -> ObserverParams<f64> {
        ObserverParams::from_motor(&MotorParams::paper_motor_1(), 500.0, 1e-4, method)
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
        let mut dob = DisturbanceObserver::new(p).unwrap();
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
            let mut dob = DisturbanceObserver::new(params(m)).unwrap();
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
            DisturbanceObserver::new(p),
            Err(Error::NonPositive { name: "inertia" })
        );
        let mut p = params(Discretisation::ZeroOrderHold);
        p.torque_constant = f64::NAN;
        assert_eq!(
            DisturbanceObserver::new(p),
            Err(Error::NonFinite {
                name: "torque_constant"
            })
        );
        let mut p = params(Discretisation::ForwardEuler);
        p.cutoff = 2.5e4;
        assert_eq!(
            DisturbanceObserver::new(p),
            Err(Error::Unstable {
                method: Discretisation::ForwardEuler
            })
        );
    }
}
