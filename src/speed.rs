//! The PI speed loop of each wheel (paper section 2.7, Fig. 6), with anti-windup, voltage
//! limits and an optional feedforward of the observed load torque.
//!
//! ```text
//! e = ω_ref − ω                                   (motor rad/s)
//! P = Kp·e                                        (V)
//! I[k] = I[k−1] + Ki·Ts·e[k]                      (V; conditional integration, below)
//! F = K_ff·T̂                                      (V; K_ff = R_n/Kt_n turns torque into the
//!                                                  stall voltage that produces it; 0 = off)
//! v = P + I + F (+ U),   V = clamp(v, V_min, V_max)
//! ```
//!
//! `U` is an optional extra voltage term of the caller's
//! ([`step_with_voltage`](SpeedController::step_with_voltage)), for instance the signed
//! torque-difference PD in volts of [`crate::torque_pd`]: it is added inside the clamp and the
//! anti-windup sees it, so the integral does not wind up against a term that saturates the
//! output.
//!
//! Anti-windup by conditional integration (clamping): the integral is not advanced when the
//! output is saturated and the error would drive it further into saturation, and it is kept
//! within [V_min, V_max] itself. Under arbitrarily long saturation the integral therefore
//! stays bounded, and when the error changes sign the loop leaves saturation at once, without
//! having to unwind a wound-up integral.

use crate::error::{Error, finite, non_negative, positive};
use crate::real::{Real, clamp, finite_fast};
use crate::step::TwoPhase;

/// Settings of a [`SpeedController`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SpeedParams<T> {
    /// Proportional gain Kp, V/(rad/s).
    pub kp: T,
    /// Integral gain Ki, V/rad.
    pub ki: T,
    /// Load-torque feedforward gain K_ff, V/(N·m) (R_n/Kt_n, or 0 for none).
    pub feedforward: T,
    /// Lowest voltage, V.
    pub voltage_min: T,
    /// Highest voltage, V (> `voltage_min`).
    pub voltage_max: T,
}

impl<T: Real> SpeedParams<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::Negative`] naming the field; [`Error::OutOfRange`]
    /// naming `"voltage_max"` if it is not above `voltage_min`.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative(self.kp, "kp")?;
        non_negative(self.ki, "ki")?;
        non_negative(self.feedforward, "feedforward")?;
        finite(self.voltage_min, "voltage_min")?;
        finite(self.voltage_max, "voltage_max")?;
        if self.voltage_max <= self.voltage_min {
            return Err(Error::OutOfRange {
                name: "voltage_max",
                expected: "above voltage_min",
            });
        }
        Ok(())
    }
}

/// Everything one [`SpeedController::step`] or
/// [`step_with_voltage`](SpeedController::step_with_voltage) computed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SpeedOutput<T> {
    /// e = ω_ref − ω, rad/s.
    pub error: T,
    /// Kp·e, V.
    pub proportional: T,
    /// The integral after this step, V.
    pub integral: T,
    /// K_ff·T̂, V.
    pub feedforward: T,
    /// The caller's extra voltage term U, V (0 for [`SpeedController::step`]).
    pub extra: T,
    /// P + I + F (+ U) before the limits, V.
    pub unsaturated: T,
    /// The voltage to apply, V.
    pub voltage: T,
    /// Whether the limits were hit.
    pub saturated: bool,
}

impl<T: Real> SpeedOutput<T> {
    /// The value whose finiteness tells whether the output may be committed:
    ///
    /// ```text
    /// check = (e + F) + U     (every input reaches it; with it finite the clamps keep the
    ///                          integral and the voltage finite; U = 0 for SpeedController::step)
    /// ```
    ///
    /// Add it to other parts' check values and test the sum once per loop iteration.
    ///
    /// ```
    /// use terrain_observer::SpeedOutput;
    /// let out = SpeedOutput { error: 2.0_f64, feedforward: 0.5, extra: -0.25, ..Default::default() };
    /// assert_eq!(out.check_value(), 2.25);
    /// ```
    #[inline(always)]
    pub fn check_value(&self) -> T {
        (self.error + self.feedforward) + self.extra
    }

    /// Whether [`check_value`](Self::check_value) is finite: the output may be committed.
    ///
    /// ```
    /// use terrain_observer::SpeedOutput;
    /// assert!(SpeedOutput { error: 2.0_f64, ..Default::default() }.is_finite());
    /// assert!(!SpeedOutput { error: f64::NAN, ..Default::default() }.is_finite());
    /// ```
    #[inline(always)]
    pub fn is_finite(&self) -> bool {
        finite_fast(self.check_value())
    }
}

/// The running state of a [`SpeedController`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SpeedState<T> {
    /// The integral term, V.
    pub integral: T,
}

/// A PI speed controller with conditional-integration anti-windup (see the
/// [module docs](self)).
///
/// ```
/// use terrain_observer::{SpeedController, SpeedParams};
/// let p = SpeedParams { kp: 0.5_f64, ki: 20.0, feedforward: 0.0, voltage_min: -12.0, voltage_max: 12.0 };
/// let mut pi = SpeedController::new(p, 1e-3)?;
/// let out = pi.step(10.0, 4.0, 0.0)?; // 6 rad/s short
/// approx::assert_relative_eq!(out.voltage, 0.5 * 6.0 + 20.0 * 1e-3 * 6.0);
/// // far off: saturates, and the integral does not wind up
/// for _ in 0..10_000 { pi.step(1000.0, 0.0, 0.0)?; }
/// assert!(pi.integral() <= 12.0);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpeedController<T> {
    params: SpeedParams<T>,
    ki_ts: T,
    integral: T,
}

impl<T: Real> SpeedController<T> {
    /// Validates `params` at `sample_time` Ts (s); the integral starts at zero.
    ///
    /// # Errors
    /// See [`SpeedParams::validate`]; [`Error::NonPositive`] or [`Error::NonFinite`] naming
    /// `"sample_time"`, or `"ki"` if Ki·Ts overflows.
    pub fn new(params: SpeedParams<T>, sample_time: T) -> Result<Self, Error> {
        params.validate()?;
        let ts = positive(sample_time, "sample_time")?;
        Ok(Self {
            params,
            ki_ts: finite(params.ki * ts, "ki")?,
            integral: T::zero(),
        })
    }

    /// One control period: reference and measured speed (rad/s), observed load torque (N·m,
    /// for the feedforward).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"reference"`, `"speed"` or `"load_torque"` (or `"error"`
    /// if their difference overflows); the state is then unchanged.
    #[inline]
    pub fn step(
        &mut self,
        reference: T,
        speed: T,
        load_torque: T,
    ) -> Result<SpeedOutput<T>, Error> {
        TwoPhase::step(self, &(reference, speed, load_torque))
    }

    /// [`step`](Self::step) with an extra voltage term `extra` (V) added inside the clamp
    /// and the anti-windup: `v = P + I + F + U`.
    ///
    /// ```
    /// use terrain_observer::{SpeedController, SpeedParams};
    /// let p = SpeedParams { kp: 0.5, ki: 10.0, feedforward: 0.0, voltage_min: -12.0, voltage_max: 12.0 };
    /// let mut pi = SpeedController::new(p, 1e-3)?;
    /// // e = 2 rad/s: P = 1 V, I = 10·1e-3·2 = 0.02 V, U = −0.5 V
    /// let out = pi.step_with_voltage(2.0, 0.0, 0.0, -0.5)?;
    /// approx::assert_relative_eq!(out.voltage, 1.0 + 0.02 - 0.5, max_relative = 1e-15);
    /// // a term that saturates the output holds the integral (conditional integration)
    /// let held = pi.step_with_voltage(2.0, 0.0, 0.0, 20.0)?;
    /// assert!(held.saturated);
    /// assert_eq!(held.integral, out.integral);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"reference"`, `"speed"`, `"load_torque"` or `"extra"`, or
    /// `"error"` if the sum e + F + U of finite inputs overflows (a feedforward K_ff·T̂
    /// beyond the type's range among them); the state is then unchanged.
    #[inline]
    pub fn step_with_voltage(
        &mut self,
        reference: T,
        speed: T,
        load_torque: T,
        extra: T,
    ) -> Result<SpeedOutput<T>, Error> {
        let out = self.evaluate_with_voltage(reference, speed, load_torque, extra);
        // one test, off the voltage's chain: e + F + U is finite exactly when every input is
        // (short of an overflow of the sum, refused too); with finite inputs the clamps keep
        // the voltage and the integral finite whatever P is
        if finite_fast(out.check_value()) {
            self.commit(&out);
            Ok(out)
        } else {
            Err(refusal(reference, speed, load_torque, extra))
        }
    }

    /// The arithmetic of [`step`](Self::step) without its check and without changing the
    /// state, for a loop that checks once per iteration (the law of the [module docs](self)):
    ///
    /// ```text
    /// e = ω_ref − ω,   v = Kp·e + I + K_ff·T̂,   V = clamp(v, V_min, V_max)   (I conditionally advanced)
    /// ```
    ///
    /// Contract: [`commit`](Self::commit) only an output whose terms are finite;
    /// [`SpeedOutput::is_finite`] or a sum of [`SpeedOutput::check_value`] with other parts'
    /// check values tells. Committing a non-finite output poisons the integral (until
    /// [`set_integral`](Self::set_integral) or [`reset`](Self::reset)) but cannot cause
    /// undefined behaviour or a panic.
    ///
    /// ```
    /// use terrain_observer::{SpeedController, SpeedParams};
    /// let p = SpeedParams { kp: 0.5_f64, ki: 20.0, feedforward: 0.0, voltage_min: -12.0, voltage_max: 12.0 };
    /// let mut pi = SpeedController::new(p, 1e-3)?;
    /// let mut twin = pi;
    /// let out = pi.evaluate(10.0, 4.0, 0.0); // 6 rad/s short
    /// assert_eq!(pi.integral(), 0.0); // not taken in yet
    /// assert!(out.is_finite());
    /// pi.commit(&out);
    /// assert_eq!(out, twin.step(10.0, 4.0, 0.0)?); // bit for bit
    /// approx::assert_relative_eq!(out.voltage, 0.5 * 6.0 + 20.0 * 1e-3 * 6.0);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    #[inline(always)]
    pub fn evaluate(&self, reference: T, speed: T, load_torque: T) -> SpeedOutput<T> {
        self.compute(reference, speed, load_torque)
    }

    /// The arithmetic of [`step_with_voltage`](Self::step_with_voltage) without its check and
    /// without changing the state:
    ///
    /// ```text
    /// v = Kp·e + I + K_ff·T̂ + U,   V = clamp(v, V_min, V_max)   (U in V; I conditionally advanced)
    /// ```
    ///
    /// The contract of [`evaluate`](Self::evaluate): commit only an output whose
    /// [`SpeedOutput::check_value`] (`e + F + U`) is finite, alone or in a sum.
    ///
    /// ```
    /// use terrain_observer::{SpeedController, SpeedParams};
    /// let p = SpeedParams { kp: 0.5, ki: 10.0, feedforward: 0.0, voltage_min: -12.0, voltage_max: 12.0 };
    /// let mut pi = SpeedController::new(p, 1e-3)?;
    /// let mut twin = pi;
    /// // e = 2 rad/s: P = 1 V, I = 10·1e-3·2 = 0.02 V, U = −0.5 V
    /// let out = pi.evaluate_with_voltage(2.0, 0.0, 0.0, -0.5);
    /// assert!(out.is_finite());
    /// pi.commit(&out);
    /// assert_eq!(out, twin.step_with_voltage(2.0, 0.0, 0.0, -0.5)?); // bit for bit
    /// approx::assert_relative_eq!(out.voltage, 1.0 + 0.02 - 0.5, max_relative = 1e-15);
    /// // a non-finite extra term shows in the check value
    /// assert!(!pi.evaluate_with_voltage(2.0, 0.0, 0.0, f64::NAN).is_finite());
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    #[inline(always)]
    pub fn evaluate_with_voltage(
        &self,
        reference: T,
        speed: T,
        load_torque: T,
        extra: T,
    ) -> SpeedOutput<T> {
        let p = &self.params;
        self.compute_terms::<true>(
            reference,
            speed,
            load_torque,
            extra,
            p.voltage_min,
            p.voltage_max,
        )
    }

    /// [`evaluate`](Self::evaluate) for the crate's composite steps.
    #[inline(always)]
    pub(crate) fn compute(&self, reference: T, speed: T, load_torque: T) -> SpeedOutput<T> {
        self.compute_within(
            reference,
            speed,
            load_torque,
            self.params.voltage_min,
            self.params.voltage_max,
        )
    }

    /// [`compute`](Self::compute) with the voltage limits narrowed to `[lo, hi]` (a supply
    /// below the nominal limits); anti-windup and the integral's bounds use them too.
    #[inline(always)]
    pub(crate) fn compute_within(
        &self,
        reference: T,
        speed: T,
        load_torque: T,
        lo: T,
        hi: T,
    ) -> SpeedOutput<T> {
        self.compute_terms::<false>(reference, speed, load_torque, T::zero(), lo, hi)
    }

    /// The step's arithmetic within [lo, hi]; `EXTRA = false` leaves the extra term out of
    /// the sums (not even `+ 0`, which is not free: it turns −0 into +0).
    #[inline(always)]
    fn compute_terms<const EXTRA: bool>(
        &self,
        reference: T,
        speed: T,
        load_torque: T,
        extra: T,
        lo: T,
        hi: T,
    ) -> SpeedOutput<T> {
        let p = &self.params;
        let error = reference - speed;
        let feedforward = p.feedforward * load_torque;
        let proportional = p.kp * error;
        let advanced = clamp(self.integral + self.ki_ts * error, lo, hi);
        let with_extra = |v: T| if EXTRA { v + extra } else { v };
        let trial = with_extra(proportional + advanced + feedforward);
        // conditional integration: hold the integral if it would push further into saturation
        let winding = (trial > hi && error > T::zero()) || (trial < lo && error < T::zero());
        let integral = if winding {
            clamp(self.integral, lo, hi)
        } else {
            advanced
        };
        let unsaturated = with_extra(proportional + integral + feedforward);
        // P + F can only overflow to ±∞ here (both finite, of opposite sign at worst ∞ − ∞
        // cannot occur since error + feedforward is finite); the clamp maps ±∞ to a limit
        let voltage = clamp(unsaturated, lo, hi);
        SpeedOutput {
            error,
            proportional,
            integral,
            feedforward,
            extra: if EXTRA { extra } else { T::zero() },
            unsaturated,
            voltage,
            saturated: unsaturated > hi || unsaturated < lo,
        }
    }

    /// Takes in an output computed by [`evaluate`](Self::evaluate) or
    /// [`evaluate_with_voltage`](Self::evaluate_with_voltage) on the current state:
    ///
    /// ```text
    /// I[k−1] ← I        (V)
    /// ```
    ///
    /// Contract: commit only an output whose terms are finite ([`SpeedOutput::is_finite`], or
    /// a sum of check values that is finite); a non-finite one poisons the integral but
    /// cannot cause undefined behaviour or a panic. See [`evaluate`](Self::evaluate) for an
    /// example.
    #[inline]
    pub fn commit(&mut self, out: &SpeedOutput<T>) {
        self.integral = out.integral;
    }

    /// The integral term, V.
    pub fn integral(&self) -> T {
        self.integral
    }

    /// Sets the integral (e.g. to the voltage that holds the current speed, for a bumpless
    /// start), clamped to the voltage limits.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"integral"`.
    pub fn set_integral(&mut self, integral: T) -> Result<(), Error> {
        self.integral = clamp(
            finite(integral, "integral")?,
            self.params.voltage_min,
            self.params.voltage_max,
        );
        Ok(())
    }

    /// Integral back to zero.
    pub fn reset(&mut self) {
        self.integral = T::zero();
    }

    /// The running state.
    pub fn state(&self) -> SpeedState<T> {
        SpeedState {
            integral: self.integral,
        }
    }

    /// The settings.
    pub fn params(&self) -> &SpeedParams<T> {
        &self.params
    }
}

/// The error for a refused sample: the first non-finite input, else their sum overflowed.
#[cold]
#[inline(never)]
fn refusal<T: Real>(reference: T, speed: T, load_torque: T, extra: T) -> Error {
    [
        (reference, "reference"),
        (speed, "speed"),
        (load_torque, "load_torque"),
        (extra, "extra"),
    ]
    .into_iter()
    .find(|(x, _)| !x.is_finite())
    .map_or(Error::NonFinite { name: "error" }, |(_, name)| {
        Error::NonFinite { name }
    })
}

/// The speed loop's [`step`](SpeedController::step) in [`TwoPhase`] form: input
/// `(ω_ref, ω, T̂)` (rad/s, rad/s, N·m), evaluation and output the [`SpeedOutput`].
///
/// ```text
/// e = ω_ref − ω,   V = clamp(Kp·e + I + K_ff·T̂, V_min, V_max);   check: e + K_ff·T̂ finite
/// ```
///
/// ```
/// use terrain_observer::{Error, SpeedController, SpeedParams, TwoPhase};
/// let p = SpeedParams { kp: 0.5_f64, ki: 20.0, feedforward: 0.0, voltage_min: -12.0, voltage_max: 12.0 };
/// let pi = SpeedController::new(p, 1e-3)?;
/// let out = pi.compute(&(10.0, 4.0, 0.0));
/// approx::assert_relative_eq!(out.voltage, 0.5 * 6.0 + 20.0 * 1e-3 * 6.0);
/// let bad = (10.0, f64::NAN, 0.0);
/// assert_eq!(pi.check(&bad, &pi.compute(&bad)), Err(Error::NonFinite { name: "speed" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real> TwoPhase for SpeedController<T> {
    type Input = (T, T, T);
    type Eval = SpeedOutput<T>;
    type Output = SpeedOutput<T>;
    type State = SpeedState<T>;

    #[inline(always)]
    fn compute(&self, &(reference, speed, load_torque): &(T, T, T)) -> SpeedOutput<T> {
        self.evaluate(reference, speed, load_torque)
    }

    #[inline(always)]
    fn check(
        &self,
        &(reference, speed, load_torque): &(T, T, T),
        out: &SpeedOutput<T>,
    ) -> Result<(), Error> {
        if !finite_fast(out.error + out.feedforward) {
            finite(reference, "reference")?;
            finite(speed, "speed")?;
            finite(load_torque, "load_torque")?;
            return Err(Error::NonFinite { name: "error" });
        }
        Ok(())
    }

    #[inline(always)]
    fn commit(&mut self, out: &SpeedOutput<T>) {
        SpeedController::commit(self, out);
    }

    #[inline(always)]
    fn output(out: &SpeedOutput<T>) -> SpeedOutput<T> {
        *out
    }

    fn state(&self) -> SpeedState<T> {
        SpeedController::state(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretise::Discretisation;
    use crate::motor::{Motor, MotorParams};

    const TS: f64 = 1e-3;

    fn params() -> SpeedParams<f64> {
        SpeedParams {
            kp: 0.3,
            ki: 6.0,
            feedforward: 0.0,
            voltage_min: -12.0,
            voltage_max: 12.0,
        }
    }

    #[test]
    fn voltage_limits_must_be_ordered() {
        let p = SpeedParams {
            voltage_min: 5.0,
            voltage_max: 5.0,
            ..params()
        };
        assert_eq!(
            SpeedController::new(p, TS),
            Err(Error::OutOfRange {
                name: "voltage_max",
                expected: "above voltage_min"
            })
        );
        let p = SpeedParams {
            ki: -1.0,
            ..params()
        };
        assert_eq!(
            SpeedController::new(p, TS),
            Err(Error::Negative { name: "ki" })
        );
        assert_eq!(
            SpeedController::new(params(), f64::NAN),
            Err(Error::NonFinite {
                name: "sample_time"
            })
        );
    }

    /// A platform motor asked for an impossible 500 rad/s for 10 s saturates; the integral
    /// stays within the limits, and when the reference drops to 40 rad/s the loop is back
    /// within 1 rad/s of it in under 0.25 s (the motor's own time constant is 0.34 s).
    #[test]
    fn under_long_saturation_the_integral_stays_bounded_and_recovers_quickly() {
        let mut pi = SpeedController::new(params(), TS).unwrap();
        let mut m = Motor::new(
            MotorParams::<f64>::platform_motor_1(),
            1e-3,
            Discretisation::ZeroOrderHold,
        )
        .unwrap();
        let mut w = 0.0;
        for _ in 0..10_000 {
            let out = pi.step(500.0, w, 0.0).unwrap();
            assert!(out.saturated);
            assert!(pi.integral().abs() <= 12.0);
            w = m.step(out.voltage, 0.0).unwrap().speed;
        }
        let mut recovered_at = None;
        for k in 0..2000 {
            let out = pi.step(40.0, w, 0.0).unwrap();
            w = m.step(out.voltage, 0.0).unwrap().speed;
            if recovered_at.is_none() && (w - 40.0).abs() < 1.0 {
                recovered_at = Some(k);
            }
        }
        let k = recovered_at.expect("never recovered");
        assert!(k < 250, "recovered after {k} ms");
        assert!((w - 40.0).abs() < 0.1, "{w}");
    }

    #[test]
    fn feedforward_adds_r_over_kt_times_the_torque() {
        let p = SpeedParams {
            feedforward: 8.062 / 0.1196,
            ki: 0.0,
            ..params()
        };
        let mut pi = SpeedController::new(p, TS).unwrap();
        let out = pi.step(10.0, 10.0, 0.01).unwrap();
        approx::assert_relative_eq!(out.voltage, 0.01 * 8.062 / 0.1196);
    }

    #[test]
    fn a_refused_sample_keeps_the_integral() {
        let mut pi = SpeedController::new(params(), TS).unwrap();
        pi.step(10.0, 0.0, 0.0).unwrap();
        let before = pi;
        assert_eq!(
            pi.step(f64::NAN, 0.0, 0.0),
            Err(Error::NonFinite { name: "reference" })
        );
        assert_eq!(
            pi.step(1.0, f64::INFINITY, 0.0),
            Err(Error::NonFinite { name: "speed" })
        );
        assert_eq!(
            pi.step(1.0, 0.0, f64::NAN),
            Err(Error::NonFinite {
                name: "load_torque"
            })
        );
        assert_eq!(
            pi.step(f64::MAX, -f64::MAX, 0.0),
            Err(Error::NonFinite { name: "error" })
        );
        assert_eq!(pi, before);
    }

    #[test]
    fn an_extra_term_of_zero_changes_nothing_and_a_bad_one_is_refused_whole() {
        let (mut a, mut b) = (
            SpeedController::new(params(), TS).unwrap(),
            SpeedController::new(params(), TS).unwrap(),
        );
        for k in 0..50 {
            let w = k as f64;
            let x = a.step(30.0, w, 0.01).unwrap();
            let y = b.step_with_voltage(30.0, w, 0.01, 0.0).unwrap();
            assert_eq!((x.voltage, x.integral), (y.voltage, y.integral));
        }
        let before = b;
        assert_eq!(
            b.step_with_voltage(30.0, 1.0, 0.0, f64::NAN),
            Err(Error::NonFinite { name: "extra" })
        );
        assert_eq!(
            b.step_with_voltage(f64::INFINITY, 1.0, 0.0, 0.5),
            Err(Error::NonFinite { name: "reference" })
        );
        assert_eq!(b, before);
    }

    #[test]
    fn the_extra_term_is_inside_the_clamp_and_the_anti_windup() {
        let mut pi = SpeedController::new(params(), TS).unwrap();
        // e = 1 rad/s: P = 0.3 V, I = 6·1e-3 V; U = 20 V saturates the output
        let out = pi.step_with_voltage(1.0, 0.0, 0.0, 20.0).unwrap();
        assert_eq!(out.voltage, 12.0);
        assert!(out.saturated);
        // the integral did not advance into the saturation it would deepen
        assert_eq!(out.integral, 0.0);
        // the opposite term pulls the output off the lower limit
        let out = pi.step_with_voltage(1.0, 0.0, 0.0, -20.0).unwrap();
        assert_eq!(out.voltage, -12.0);
        approx::assert_relative_eq!(out.integral, 6e-3, max_relative = 1e-12);
    }
}
