//! The torque-difference law as a signed PD in volts: the variant many drives apply beside
//! the paper's speed-reduction form ([`crate::torque_diff`]).
//!
//! ```text
//! d = T̂_L − T̂_R                                    (N·m; > 0: the left wheel meets more resistance)
//! active = |d| > δ                                   (dead band δ ≥ 0)
//! e = d if active, else 0
//! P = Kp·e                                          (V)
//! D[k] = τ/(τ+Ts)·D[k−1] + Kd/(τ+Ts)·(d[k] − d[k−1])  (V; backward difference through a
//!                                                      first-order filter, τ ≥ 0; τ = 0 is the
//!                                                      raw difference Kd·(d[k] − d[k−1])/Ts)
//! u = clamp(P + D, −U_max, U_max) if active, else 0  (V)
//! left term = −u,   right term = +u                  (V, added to each wheel's voltage, e.g.
//!                                                      by SpeedController::step_with_voltage)
//! ```
//!
//! Sign convention: with positive gains the law takes voltage from the wheel with more
//! reaction torque and gives it to the other, which balances the two wheels' torques (the
//! form of a torque-balancing drive). Negative gains reverse it: the wheel with more reaction
//! torque gets more voltage, the direction in which the paper's law acts on the speeds (it
//! slows the wheel with less reaction torque more). Both are allowed; the gains only have to
//! be finite.

use crate::error::{Error, finite, non_negative};
use crate::real::{Real, clamp, finite_fast};
use crate::step::TwoPhase;

/// Settings of a [`TorquePdController`].
///
/// ```
/// use terrain_observer::TorquePdParams;
/// let p = TorquePdParams { dead_band: 0.003, kp: 20.0, kd: 0.0, derivative_time_constant: 0.0, output_limit: 2.0 };
/// assert!(p.validate().is_ok());
/// // signed gains are allowed; a negative limit is not
/// assert!(TorquePdParams { kp: -20.0, ..p }.validate().is_ok());
/// assert!(TorquePdParams { output_limit: -1.0, ..p }.validate().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TorquePdParams<T> {
    /// Dead band δ on |d|, N·m (0 for none).
    pub dead_band: T,
    /// Proportional gain Kp, V/(N·m), signed (see the [module docs](self)).
    pub kp: T,
    /// Derivative gain Kd, V·s/(N·m), signed like `kp`.
    pub kd: T,
    /// Time constant τ of the derivative's filter, s (0: the raw backward difference).
    pub derivative_time_constant: T,
    /// Output limit U_max, V.
    pub output_limit: T,
}

impl<T: Real> TorquePdParams<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::Negative`] naming the field.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative(self.dead_band, "dead_band")?;
        finite(self.kp, "kp")?;
        finite(self.kd, "kd")?;
        non_negative(self.derivative_time_constant, "derivative_time_constant")?;
        non_negative(self.output_limit, "output_limit")?;
        Ok(())
    }
}

/// Everything one [`TorquePdController::step`] computed.
///
/// ```
/// use terrain_observer::{TorquePdController, TorquePdParams};
/// let p = TorquePdParams { dead_band: 0.003, kp: 20.0, kd: 0.0, derivative_time_constant: 0.0, output_limit: 2.0 };
/// let mut pd = TorquePdController::new(p, 1e-3)?;
/// // inside the dead band: no output
/// let out = pd.step(0.012, 0.010)?;
/// assert!(!out.active);
/// assert_eq!(out.output, 0.0);
/// // outside: u = Kp·d = 20 · 0.01 V, taken from the left wheel and given to the right
/// let out = pd.step(0.02, 0.01)?;
/// approx::assert_relative_eq!(out.right_voltage, 0.2, max_relative = 1e-12);
/// assert_eq!(out.left_voltage, -out.right_voltage);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TorquePdOutput<T> {
    /// d = T̂_L − T̂_R, N·m.
    pub difference: T,
    /// e: d outside the dead band, 0 inside, N·m.
    pub error: T,
    /// P = Kp·e, V.
    pub proportional: T,
    /// D, the filtered derivative term, V.
    pub derivative: T,
    /// u, V (0 inside the dead band).
    pub output: T,
    /// Whether |d| is outside the dead band.
    pub active: bool,
    /// −u: the term for the left wheel's voltage, V.
    pub left_voltage: T,
    /// +u: the term for the right wheel's voltage, V.
    pub right_voltage: T,
}

impl<T: Real> TorquePdOutput<T> {
    /// The value whose finiteness tells whether the output may be committed:
    ///
    /// ```text
    /// check = D      (V; a non-finite torque, or an overflow of d or of D, makes it non-finite;
    ///                 with D finite, d is, and the clamp keeps u finite)
    /// ```
    ///
    /// Add it to other parts' check values and test the sum once per loop iteration.
    ///
    /// ```
    /// use terrain_observer::TorquePdOutput;
    /// let out = TorquePdOutput { derivative: 0.1_f64, ..Default::default() };
    /// assert_eq!(out.check_value(), 0.1);
    /// ```
    #[inline(always)]
    pub fn check_value(&self) -> T {
        self.derivative
    }

    /// Whether [`check_value`](Self::check_value) is finite: the output may be committed.
    ///
    /// ```
    /// use terrain_observer::TorquePdOutput;
    /// assert!(TorquePdOutput { derivative: 0.1_f64, ..Default::default() }.is_finite());
    /// assert!(!TorquePdOutput { derivative: f64::INFINITY, ..Default::default() }.is_finite());
    /// ```
    #[inline(always)]
    pub fn is_finite(&self) -> bool {
        finite_fast(self.derivative)
    }
}

/// The running state of a [`TorquePdController`].
///
/// ```
/// use terrain_observer::{TorquePdController, TorquePdParams};
/// let p = TorquePdParams { dead_band: 0.0, kp: 20.0, kd: 0.01, derivative_time_constant: 0.0, output_limit: 24.0 };
/// let mut pd = TorquePdController::new(p, 1e-3)?;
/// pd.step(0.03, 0.01)?;
/// // D = Kd/Ts · (d − 0) = 0.01/1e-3 · 0.02 V
/// approx::assert_relative_eq!(pd.state().derivative, 0.2, max_relative = 1e-12);
/// approx::assert_relative_eq!(pd.state().previous_difference, 0.02, max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TorquePdState<T> {
    /// D[k−1], V.
    pub derivative: T,
    /// d[k−1], N·m.
    pub previous_difference: T,
}

/// The signed torque-difference PD in volts (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{TorquePdController, TorquePdParams};
/// let p = TorquePdParams { dead_band: 0.0, kp: 20.0, kd: 0.01, derivative_time_constant: 0.0, output_limit: 24.0 };
/// let mut pd = TorquePdController::new(p, 1e-3)?;
/// // d = 0.01 N·m from rest: P = 0.2 V, D = 0.01·0.01/1e-3 = 0.1 V
/// let out = pd.step(0.03, 0.02)?;
/// approx::assert_relative_eq!(out.output, 0.3, max_relative = 1e-12);
/// assert_eq!((out.left_voltage, out.right_voltage), (-out.output, out.output));
/// // held: the derivative is gone, P stays
/// approx::assert_relative_eq!(pd.step(0.03, 0.02)?.output, 0.2, max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorquePdController<T> {
    params: TorquePdParams<T>,
    d_pole: T,
    d_gain: T,
    derivative: T,
    difference_prev: T,
}

impl<T: Real> TorquePdController<T> {
    /// Validates `params` at `sample_time` Ts (s), starting from rest (D = 0, d = 0).
    ///
    /// # Errors
    /// See [`TorquePdParams::validate`]; [`Error::NonPositive`] or [`Error::NonFinite`]
    /// naming `"sample_time"`, or `"kd"` if Kd/(τ + Ts) overflows.
    pub fn new(params: TorquePdParams<T>, sample_time: T) -> Result<Self, Error> {
        params.validate()?;
        let ts = crate::error::positive(sample_time, "sample_time")?;
        let den = params.derivative_time_constant + ts;
        Ok(Self {
            params,
            d_pole: params.derivative_time_constant / den,
            d_gain: finite(params.kd / den, "kd")?,
            derivative: T::zero(),
            difference_prev: T::zero(),
        })
    }

    /// One control period on the two wheels' torque estimates (N·m):
    /// [`evaluate`](Self::evaluate), one check of [`TorquePdOutput::check_value`], then
    /// [`commit`](Self::commit).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"left_torque"` or `"right_torque"`, or `"difference"` if
    /// their difference or the derivative term Kd/(τ+Ts)·(d_k − d_(k−1)) overflows; the state
    /// is then unchanged.
    #[inline]
    pub fn step(&mut self, left_torque: T, right_torque: T) -> Result<TorquePdOutput<T>, Error> {
        TwoPhase::step(self, &(left_torque, right_torque))
    }

    /// The arithmetic of [`step`](Self::step) without its check and without changing the
    /// state, for a loop that checks once per iteration (the law of the [module docs](self)):
    ///
    /// ```text
    /// d = T̂_L − T̂_R,   D = τ/(τ+Ts)·D[k−1] + Kd/(τ+Ts)·(d − d[k−1]),   u = clamp(Kp·e + D, ±U_max)
    /// ```
    ///
    /// Contract: [`commit`](Self::commit) only an output whose terms are finite;
    /// [`TorquePdOutput::is_finite`] or a sum of [`TorquePdOutput::check_value`] with other
    /// parts' check values tells. Committing a non-finite output poisons the state (the
    /// derivative stays non-finite until [`reset`](Self::reset)) but cannot cause undefined
    /// behaviour or a panic.
    ///
    /// ```
    /// use terrain_observer::{TorquePdController, TorquePdParams};
    /// let p = TorquePdParams { dead_band: 0.0, kp: 20.0, kd: 0.01, derivative_time_constant: 0.0, output_limit: 24.0 };
    /// let mut pd = TorquePdController::new(p, 1e-3)?;
    /// let mut twin = pd;
    /// let out = pd.evaluate(0.03, 0.02);
    /// assert_eq!(pd.state().previous_difference, 0.0); // not taken in yet
    /// assert!(out.is_finite());
    /// pd.commit(&out);
    /// assert_eq!(out, twin.step(0.03, 0.02)?); // bit for bit
    /// // d = 0.01 N·m from rest: P = 0.2 V, D = 0.01·0.01/1e-3 = 0.1 V
    /// approx::assert_relative_eq!(out.output, 0.3, max_relative = 1e-12);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    #[inline(always)]
    pub fn evaluate(&self, left_torque: T, right_torque: T) -> TorquePdOutput<T> {
        self.compute(left_torque, right_torque)
    }

    /// Takes in an output computed by [`evaluate`](Self::evaluate) on the current state:
    ///
    /// ```text
    /// D[k−1] ← D (V),   d[k−1] ← d (N·m)
    /// ```
    ///
    /// Contract: commit only an output whose terms are finite ([`TorquePdOutput::is_finite`],
    /// or a sum of check values that is finite); a non-finite one poisons the state but
    /// cannot cause undefined behaviour or a panic. See [`evaluate`](Self::evaluate) for an
    /// example.
    #[inline(always)]
    pub fn commit(&mut self, out: &TorquePdOutput<T>) {
        self.derivative = out.derivative;
        self.difference_prev = out.difference;
    }

    #[inline(always)]
    fn compute(&self, left_torque: T, right_torque: T) -> TorquePdOutput<T> {
        let p = &self.params;
        let difference = left_torque - right_torque;
        let derivative =
            self.d_pole * self.derivative + self.d_gain * (difference - self.difference_prev);
        let active = difference.abs() > p.dead_band;
        let error = if active { difference } else { T::zero() };
        let proportional = p.kp * error;
        let output = if active {
            clamp(proportional + derivative, -p.output_limit, p.output_limit)
        } else {
            T::zero()
        };
        TorquePdOutput {
            difference,
            error,
            proportional,
            derivative,
            output,
            active,
            left_voltage: -output,
            right_voltage: output,
        }
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.derivative = T::zero();
        self.difference_prev = T::zero();
    }

    /// The running state.
    pub fn state(&self) -> TorquePdState<T> {
        TorquePdState {
            derivative: self.derivative,
            previous_difference: self.difference_prev,
        }
    }

    /// The settings.
    pub fn params(&self) -> &TorquePdParams<T> {
        &self.params
    }
}

/// The PD law's [`step`](TorquePdController::step) in [`TwoPhase`] form: input
/// `(T̂_L, T̂_R)` (N·m), evaluation and output the [`TorquePdOutput`].
///
/// ```text
/// d = T̂_L − T̂_R,   u = clamp(Kp·e + D, ±U_max);   check: D finite
/// ```
///
/// ```
/// use terrain_observer::{Error, TorquePdController, TorquePdParams, TwoPhase};
/// let p = TorquePdParams { dead_band: 0.0, kp: 20.0, kd: 0.01, derivative_time_constant: 0.0, output_limit: 24.0 };
/// let pd = TorquePdController::new(p, 1e-3)?;
/// // d = 0.01 N·m from rest: P = 0.2 V, D = 0.01·0.01/1e-3 = 0.1 V
/// approx::assert_relative_eq!(pd.compute(&(0.03, 0.02)).output, 0.3, max_relative = 1e-12);
/// let bad = (0.03, f64::INFINITY);
/// assert_eq!(pd.check(&bad, &pd.compute(&bad)), Err(Error::NonFinite { name: "right_torque" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real> TwoPhase for TorquePdController<T> {
    type Input = (T, T);
    type Eval = TorquePdOutput<T>;
    type Output = TorquePdOutput<T>;
    type State = TorquePdState<T>;

    #[inline(always)]
    fn compute(&self, &(left_torque, right_torque): &(T, T)) -> TorquePdOutput<T> {
        self.evaluate(left_torque, right_torque)
    }

    #[inline(always)]
    fn check(
        &self,
        &(left_torque, right_torque): &(T, T),
        out: &TorquePdOutput<T>,
    ) -> Result<(), Error> {
        if finite_fast(out.check_value()) {
            Ok(())
        } else {
            finite(left_torque, "left_torque")?;
            finite(right_torque, "right_torque")?;
            Err(Error::NonFinite { name: "difference" })
        }
    }

    #[inline(always)]
    fn commit(&mut self, out: &TorquePdOutput<T>) {
        TorquePdController::commit(self, out);
    }

    #[inline(always)]
    fn output(out: &TorquePdOutput<T>) -> TorquePdOutput<T> {
        *out
    }

    fn state(&self) -> TorquePdState<T> {
        TorquePdController::state(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const TS: f64 = 1e-3;

    fn params<T: Real>() -> TorquePdParams<T> {
        TorquePdParams {
            dead_band: crate::real::c(0.002),
            kp: crate::real::c(20.0),
            kd: crate::real::c(0.01),
            derivative_time_constant: crate::real::c(0.01),
            output_limit: crate::real::c(2.0),
        }
    }

    fn inside_the_dead_band_the_output_is_zero_but_the_derivative_runs_body<T: Real>() {
        let mut pd = TorquePdController::new(params::<T>(), crate::real::c(TS)).unwrap();
        let out = pd.step(crate::real::c(0.0015), T::zero()).unwrap();
        assert!(!out.active);
        assert_eq!(out.output, T::zero());
        assert!(out.derivative > T::zero());
        assert_eq!(pd.state().previous_difference, crate::real::c(0.0015));
    }

    #[test]
    fn inside_the_dead_band_the_output_is_zero_but_the_derivative_runs() {
        inside_the_dead_band_the_output_is_zero_but_the_derivative_runs_body::<f32>();
        inside_the_dead_band_the_output_is_zero_but_the_derivative_runs_body::<f64>();
    }

    #[test]
    fn the_heavier_wheel_loses_voltage_with_positive_gains_and_gains_it_with_negative() {
        let mut pd = TorquePdController::new(params::<f64>(), TS).unwrap();
        let out = pd.step(0.05, 0.01).unwrap();
        assert!(out.left_voltage < 0.0 && out.right_voltage > 0.0);
        let neg = TorquePdParams {
            kp: -20.0,
            kd: -0.01,
            ..params()
        };
        let mut pd = TorquePdController::new(neg, TS).unwrap();
        let out = pd.step(0.05, 0.01).unwrap();
        assert!(out.left_voltage > 0.0 && out.right_voltage < 0.0);
    }

    #[test]
    fn the_output_is_clamped_to_its_limit_in_both_directions() {
        let mut pd = TorquePdController::new(params::<f64>(), TS).unwrap();
        assert_eq!(pd.step(1.0, 0.0).unwrap().output, 2.0);
        pd.reset();
        assert_eq!(pd.step(0.0, 1.0).unwrap().output, -2.0);
    }

    #[test]
    fn the_derivative_filter_follows_its_recurrence() {
        let mut pd = TorquePdController::new(params::<f64>(), TS).unwrap();
        let (pole, gain) = (0.01 / (0.01 + TS), 0.01 / (0.01 + TS));
        let a = pd.step(0.01, 0.0).unwrap();
        assert_relative_eq!(a.derivative, gain * 0.01, max_relative = 1e-15);
        let b = pd.step(0.03, 0.0).unwrap();
        assert_relative_eq!(
            b.derivative,
            pole * a.derivative + gain * 0.02,
            max_relative = 1e-15
        );
        assert_relative_eq!(b.output, 20.0 * 0.03 + b.derivative, max_relative = 1e-15);
    }

    #[test]
    fn a_refused_sample_keeps_the_state() {
        let mut pd = TorquePdController::new(params::<f64>(), TS).unwrap();
        pd.step(0.01, 0.0).unwrap();
        let before = pd;
        assert_eq!(
            pd.step(f64::NAN, 0.0),
            Err(Error::NonFinite {
                name: "left_torque"
            })
        );
        assert_eq!(
            pd.step(0.0, f64::INFINITY),
            Err(Error::NonFinite {
                name: "right_torque"
            })
        );
        assert_eq!(pd, before);
    }

    #[test]
    fn bad_settings_are_named() {
        let bad = |p: TorquePdParams<f64>| TorquePdController::new(p, TS).err();
        assert_eq!(
            bad(TorquePdParams {
                kp: f64::NAN,
                ..params()
            }),
            Some(Error::NonFinite { name: "kp" })
        );
        assert_eq!(
            bad(TorquePdParams {
                dead_band: -1.0,
                ..params()
            }),
            Some(Error::Negative { name: "dead_band" })
        );
        assert_eq!(
            bad(TorquePdParams {
                output_limit: -1.0,
                ..params()
            }),
            Some(Error::Negative {
                name: "output_limit"
            })
        );
        assert_eq!(
            TorquePdController::new(params::<f64>(), 0.0).err(),
            Some(Error::NonPositive {
                name: "sample_time"
            })
        );
    }
}
