//! The torque-difference controller (paper section 2.6, Fig. 5, and the split of Fig. 6).
//!
//! ```text
//! ΔT = T_left − T_right,   m = |ΔT|                                  (N·m, rolling torques)
//! active ⇔ m > δ                                                     (region of negligence δ)
//! e = m              (ErrorMode::Paper, the default: the paper feeds |ΔT| once outside δ)
//! e = m − δ          (ErrorMode::Continuous: no output jump at the band edge)
//! P = Kp·e
//! D: Kd·s/(τ_d s + 1) applied to m (not to e), backward Euler:
//!        D[k] = (τ_d·D[k−1] + Kd·(m[k] − m[k−1])) / (τ_d + Ts)
//! u = clamp(P + D, 0, u_max) when active, else 0                    (motor rad/s)
//! split: the wheel with LESS reaction torque gets k_high·u off its reference speed,
//!        the other wheel k_low·u                                    (0 ≤ k_low ≤ k_high ≤ 1)
//! ```
//!
//! Why it works: on sand the wheel meets more resistance (more reaction torque) and slips, so
//! the robot turns toward the sand. Slowing the *firm* wheel more (k_high) turns it back, and
//! slowing both lets the slipping wheel regain grip.
//!
//! Bumpless: the derivative runs on |ΔT| at every sample, in and out of the band, so entering
//! the band does not differentiate the jump of `e` from 0 to δ (no derivative kick); the
//! filter state is kept while inactive. With `ErrorMode::Paper` the proportional part still
//! steps by Kp·δ at the edge, as in the paper; `ErrorMode::Continuous` removes that step and
//! is the better choice when the dead band is wide or Kp is large (no limit cycle around the
//! edge), at the price of a weaker response just outside it.

use crate::error::{Error, finite, non_negative, positive, within};
use crate::geometry::Side;
use crate::real::{Real, clamp, finite_fast};
use crate::step::TwoPhase;

/// The two wheels' rolling torques compared (what the torque-difference controller consumes).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairOutput<T> {
    /// ΔT = T_left − T_right, N·m.
    pub difference: T,
    /// |ΔT|, N·m.
    pub magnitude: T,
    /// The wheel with more reaction torque (`None` when they are equal).
    pub heavier: Option<Side>,
    /// |ΔT| is outside the dead band: one wheel meets more resistance and slips.
    pub slip_suspected: bool,
}

/// Compares the two wheels' rolling torques with a dead band δ:
///
/// ```text
/// ΔT = T_left − T_right;   slip suspected ⇔ |ΔT| > δ;   heavier = sign of ΔT
/// ```
///
/// ```
/// use terrain_observer::{Side, WheelPair};
/// let pair = WheelPair::new(0.005_f64)?;
/// let out = pair.compare(0.02, 0.004);
/// assert_eq!(out.heavier, Some(Side::Left));
/// assert!(out.slip_suspected);
/// assert!(!pair.compare(0.004, 0.006).slip_suspected);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelPair<T> {
    dead_band: T,
}

impl<T: Real> WheelPair<T> {
    /// A comparison with dead band `dead_band` (N·m, ≥ 0).
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::Negative`] naming `"dead_band"`.
    pub fn new(dead_band: T) -> Result<Self, Error> {
        Ok(Self {
            dead_band: non_negative(dead_band, "dead_band")?,
        })
    }

    /// Compares one sample; a non-finite torque gives a non-finite difference and no slip
    /// verdict (`slip_suspected` is false, `heavier` is `None`).
    #[inline]
    pub fn compare(&self, left: T, right: T) -> PairOutput<T> {
        let difference = left - right;
        let magnitude = difference.abs();
        let heavier = if difference > T::zero() {
            Some(Side::Left)
        } else if difference < T::zero() {
            Some(Side::Right)
        } else {
            None
        };
        PairOutput {
            difference,
            magnitude,
            heavier,
            slip_suspected: magnitude > self.dead_band,
        }
    }

    /// The dead band δ, N·m.
    pub fn dead_band(&self) -> T {
        self.dead_band
    }
}

/// How the error is formed outside the dead band.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum ErrorMode {
    /// `e = |ΔT|` (the paper).
    #[default]
    Paper,
    /// `e = |ΔT| − δ` (continuous at the band edge).
    Continuous,
}

/// Settings of a [`TorqueDiffController`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TorqueDiffParams<T> {
    /// Dead band δ, N·m (≥ 0).
    pub dead_band: T,
    /// Proportional gain Kp, (rad/s)/(N·m) (≥ 0).
    pub kp: T,
    /// Derivative gain Kd, (rad/s)/(N·m/s) (≥ 0).
    pub kd: T,
    /// Time constant τ_d of the derivative filter, s (> 0).
    pub derivative_time_constant: T,
    /// Largest output u_max, motor rad/s (≥ 0).
    pub output_limit: T,
    /// Share of the output taken off the wheel with less reaction torque, in [0, 1].
    pub k_high: T,
    /// Share taken off the wheel with more reaction torque, in [0, k_high].
    pub k_low: T,
    /// Error mode outside the band.
    pub mode: ErrorMode,
}

impl<T: Real> TorqueDiffParams<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`], [`Error::Negative`] or [`Error::NonPositive`] naming the field;
    /// [`Error::OutOfRange`] naming `"k_high"` (not in [0, 1]) or `"k_low"` (not in
    /// [0, k_high]).
    pub fn validate(&self) -> Result<(), Error> {
        non_negative(self.dead_band, "dead_band")?;
        non_negative(self.kp, "kp")?;
        non_negative(self.kd, "kd")?;
        positive(self.derivative_time_constant, "derivative_time_constant")?;
        non_negative(self.output_limit, "output_limit")?;
        within(self.k_high, T::zero(), T::one(), "k_high", "in [0, 1]")?;
        within(
            self.k_low,
            T::zero(),
            self.k_high,
            "k_low",
            "in [0, k_high]",
        )?;
        Ok(())
    }
}

/// Everything one [`TorqueDiffController::step`] computed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TorqueDiffOutput<T> {
    /// ΔT = T_left − T_right, N·m.
    pub difference: T,
    /// The error e (0 inside the band), N·m.
    pub error: T,
    /// Kp·e, rad/s.
    pub proportional: T,
    /// The filtered derivative term, rad/s (computed in and out of the band).
    pub derivative: T,
    /// u = clamp(P + D, 0, u_max) when active, else 0, rad/s.
    pub output: T,
    /// |ΔT| > δ.
    pub active: bool,
    /// The wheel with more reaction torque.
    pub heavier: Option<Side>,
    /// Reduction of the left wheel's reference speed, rad/s (≥ 0).
    pub left_reduction: T,
    /// Reduction of the right wheel's reference speed, rad/s (≥ 0).
    pub right_reduction: T,
}

impl<T> TorqueDiffOutput<T> {
    /// The heavier wheel while the law acts (|ΔT| > δ), else `None`: the side a
    /// correction is being taken from.
    #[inline(always)]
    pub(crate) fn acting_heavier(&self) -> Option<Side> {
        if self.active { self.heavier } else { None }
    }
}

/// The running state of a [`TorqueDiffController`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TorqueDiffState<T> {
    /// The derivative term D[k−1], rad/s.
    pub derivative: T,
    /// |ΔT| of the last sample, N·m.
    pub previous_magnitude: T,
}

/// The torque-difference controller (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{ErrorMode, TorqueDiffController, TorqueDiffParams};
/// let p = TorqueDiffParams { dead_band: 0.002_f64, kp: 2000.0, kd: 0.0, derivative_time_constant: 0.01,
///     output_limit: 50.0, k_high: 0.8, k_low: 0.2, mode: ErrorMode::Paper };
/// let mut c = TorqueDiffController::new(p, 1e-3)?;
/// // the left wheel (on sand) sees 0.01 N·m more: the right wheel is slowed more
/// let out = c.step(0.012, 0.002)?;
/// approx::assert_relative_eq!(out.output, 20.0, max_relative = 1e-12);
/// approx::assert_relative_eq!(out.right_reduction, 16.0, max_relative = 1e-12);
/// approx::assert_relative_eq!(out.left_reduction, 4.0, max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TorqueDiffController<T> {
    params: TorqueDiffParams<T>,
    pair: WheelPair<T>,
    d_pole: T,
    d_gain: T,
    derivative: T,
    magnitude_prev: T,
}

impl<T: Real> TorqueDiffController<T> {
    /// Validates `params` at `sample_time` Ts (s) and starts at rest (no derivative history).
    ///
    /// # Errors
    /// See [`TorqueDiffParams::validate`]; [`Error::NonPositive`] or [`Error::NonFinite`]
    /// naming `"sample_time"`.
    pub fn new(params: TorqueDiffParams<T>, sample_time: T) -> Result<Self, Error> {
        params.validate()?;
        let den = params.derivative_time_constant + positive(sample_time, "sample_time")?;
        Ok(Self {
            params,
            pair: WheelPair::new(params.dead_band)?,
            d_pole: params.derivative_time_constant / den,
            d_gain: params.kd / den,
            derivative: T::zero(),
            magnitude_prev: T::zero(),
        })
    }

    /// One control period with the two wheels' rolling torques (N·m).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"left_torque"` or `"right_torque"` (or `"difference"` if
    /// ΔT or Kp·e overflows); the state is then unchanged.
    #[inline]
    pub fn step(&mut self, left_torque: T, right_torque: T) -> Result<TorqueDiffOutput<T>, Error> {
        TwoPhase::step(self, &(left_torque, right_torque))
    }

    /// The step's arithmetic without the check; valid to commit only if `derivative` and
    /// `proportional` are finite.
    #[inline(always)]
    pub(crate) fn compute(&self, left_torque: T, right_torque: T) -> TorqueDiffOutput<T> {
        let cmp = self.pair.compare(left_torque, right_torque);
        let m = cmp.magnitude;
        let derivative = self.d_pole * self.derivative + self.d_gain * (m - self.magnitude_prev);
        let p = &self.params;
        let active = cmp.slip_suspected;
        let error = match (active, p.mode) {
            (false, _) => T::zero(),
            (true, ErrorMode::Paper) => m,
            (true, ErrorMode::Continuous) => m - p.dead_band,
        };
        let proportional = p.kp * error;
        let output = if active {
            clamp(proportional + derivative, T::zero(), p.output_limit)
        } else {
            T::zero()
        };
        let (high, low) = (p.k_high * output, p.k_low * output);
        let (left_reduction, right_reduction) = match cmp.heavier {
            Some(Side::Left) => (low, high),
            _ => (high, low),
        };
        TorqueDiffOutput {
            difference: cmp.difference,
            error,
            proportional,
            derivative,
            output,
            active,
            heavier: cmp.heavier,
            left_reduction,
            right_reduction,
        }
    }

    #[inline]
    pub(crate) fn commit(&mut self, out: &TorqueDiffOutput<T>) {
        self.derivative = out.derivative;
        self.magnitude_prev = out.difference.abs();
    }

    /// Back to rest: no derivative history.
    pub fn reset(&mut self) {
        self.derivative = T::zero();
        self.magnitude_prev = T::zero();
    }

    /// The running state.
    pub fn state(&self) -> TorqueDiffState<T> {
        TorqueDiffState {
            derivative: self.derivative,
            previous_magnitude: self.magnitude_prev,
        }
    }

    /// Starts bumplessly at a known torque difference (no derivative from zero to it).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"difference"`.
    pub fn set_difference(&mut self, difference: T) -> Result<(), Error> {
        self.magnitude_prev = finite(difference, "difference")?.abs();
        self.derivative = T::zero();
        Ok(())
    }

    /// The settings.
    pub fn params(&self) -> &TorqueDiffParams<T> {
        &self.params
    }
}

/// The torque-difference law's [`step`](TorqueDiffController::step) in [`TwoPhase`] form:
/// input `(T̂_L, T̂_R)` (N·m), evaluation and output the [`TorqueDiffOutput`].
///
/// ```text
/// u = clamp(Kp·e + D, 0, U_max) when |ΔT| > δ;   check: D + Kp·e finite
/// ```
///
/// ```
/// use terrain_observer::{Error, TorqueDiffController, TorqueDiffParams, TwoPhase};
/// use terrain_observer::ErrorMode;
/// let p = TorqueDiffParams { dead_band: 0.002, kp: 1000.0, kd: 0.0, derivative_time_constant: 0.01, output_limit: 40.0, k_high: 0.7, k_low: 0.3, mode: ErrorMode::Paper };
/// let pd = TorqueDiffController::new(p, 1e-3)?;
/// // below the dead band: no correction
/// assert_eq!(pd.compute(&(0.010, 0.011)).output, 0.0);
/// // 3 mN·m apart: Kp·e = 1000·0.003 = 3 (paper mode: e = |ΔT|)
/// approx::assert_relative_eq!(pd.compute(&(0.013, 0.010)).output, 3.0, max_relative = 1e-9);
/// let bad = (f64::NAN, 0.0);
/// assert_eq!(pd.check(&bad, &pd.compute(&bad)), Err(Error::NonFinite { name: "left_torque" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real> TwoPhase for TorqueDiffController<T> {
    type Input = (T, T);
    type Eval = TorqueDiffOutput<T>;
    type Output = TorqueDiffOutput<T>;
    type State = TorqueDiffState<T>;

    #[inline(always)]
    fn compute(&self, &(left_torque, right_torque): &(T, T)) -> TorqueDiffOutput<T> {
        TorqueDiffController::compute(self, left_torque, right_torque)
    }

    #[inline(always)]
    fn check(
        &self,
        &(left_torque, right_torque): &(T, T),
        out: &TorqueDiffOutput<T>,
    ) -> Result<(), Error> {
        if !finite_fast(out.derivative + out.proportional) {
            finite(left_torque, "left_torque")?;
            finite(right_torque, "right_torque")?;
            return Err(Error::NonFinite { name: "difference" });
        }
        Ok(())
    }

    #[inline(always)]
    fn commit(&mut self, out: &TorqueDiffOutput<T>) {
        TorqueDiffController::commit(self, out);
    }

    #[inline(always)]
    fn output(out: &TorqueDiffOutput<T>) -> TorqueDiffOutput<T> {
        *out
    }

    fn state(&self) -> TorqueDiffState<T> {
        TorqueDiffController::state(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn params() -> TorqueDiffParams<f64> {
        TorqueDiffParams {
            dead_band: 0.002,
            kp: 1000.0,
            kd: 5.0,
            derivative_time_constant: 0.01,
            output_limit: 40.0,
            k_high: 0.7,
            k_low: 0.3,
            mode: ErrorMode::Paper,
        }
    }

    const TS: f64 = 1e-3;

    #[test]
    fn a_proportional_term_that_overflows_is_refused_and_changes_nothing() {
        let mut c = TorqueDiffController::new(
            TorqueDiffParams {
                kd: 0.0,
                ..params()
            },
            TS,
        )
        .unwrap();
        c.step(0.01, 0.0).unwrap();
        let before = c;
        // ΔT is finite, Kp·ΔT = 1000 · 1e306 is not
        assert_eq!(
            c.step(1e306, 0.0),
            Err(Error::NonFinite { name: "difference" })
        );
        assert_eq!(c, before);
    }

    #[test]
    fn the_dead_band_is_exact_at_its_edge() {
        let mut c = TorqueDiffController::new(
            TorqueDiffParams {
                kd: 0.0,
                ..params()
            },
            TS,
        )
        .unwrap();
        let inside = c.step(0.002, 0.0).unwrap();
        assert!(!inside.active);
        assert_eq!(inside.output, 0.0);
        let just_out = c.step(0.002 + 1e-12, 0.0).unwrap();
        assert!(just_out.active);
        assert_relative_eq!(just_out.output, 1000.0 * (0.002 + 1e-12));
    }

    #[test]
    fn the_lighter_wheel_is_slowed_more_on_both_sides() {
        let mut c = TorqueDiffController::new(
            TorqueDiffParams {
                kd: 0.0,
                ..params()
            },
            TS,
        )
        .unwrap();
        let l = c.step(0.02, 0.0).unwrap();
        assert_eq!(l.heavier, Some(Side::Left));
        assert_relative_eq!(l.right_reduction, 0.7 * 20.0);
        assert_relative_eq!(l.left_reduction, 0.3 * 20.0);
        let r = c.step(0.0, 0.02).unwrap();
        assert_eq!(r.heavier, Some(Side::Right));
        assert_relative_eq!(r.left_reduction, 0.7 * 20.0);
        assert_relative_eq!(r.right_reduction, 0.3 * 20.0);
    }

    #[test]
    fn a_step_gives_the_hand_computed_p_and_filtered_d() {
        let p = params();
        let mut c = TorqueDiffController::new(p, TS).unwrap();
        let dt = 0.01;
        let den = p.derivative_time_constant + TS;
        let mut d = 0.0;
        let mut prev = 0.0;
        for k in 0..5 {
            let out = c.step(dt, 0.0).unwrap();
            d = (p.derivative_time_constant * d + p.kd * (dt - prev)) / den;
            prev = dt;
            assert_relative_eq!(out.proportional, p.kp * dt, max_relative = 1e-15);
            assert_relative_eq!(out.derivative, d, max_relative = 1e-12);
            if k == 0 {
                assert_relative_eq!(out.derivative, p.kd * dt / den, max_relative = 1e-12);
            }
            assert_relative_eq!(
                out.output,
                (p.kp * dt + d).min(p.output_limit),
                max_relative = 1e-12
            );
        }
    }

    #[test]
    fn entering_the_band_does_not_kick_the_derivative() {
        let p = params();
        let mut c = TorqueDiffController::new(p, TS).unwrap();
        // |ΔT| ramps at 0.01 N·m/s through the band edge at 0.002 N·m
        let slope = 0.01;
        let steady_d = p.kd * slope; // derivative of the ramp, after the filter settles
        let mut max_d: f64 = 0.0;
        let mut entered = false;
        for k in 0..1000 {
            let m = slope * k as f64 * TS;
            let out = c.step(m, 0.0).unwrap();
            max_d = max_d.max(out.derivative);
            entered |= out.active;
        }
        assert!(entered);
        // a derivative of e would have jumped by Kd·δ/(τ+Ts) ≈ 0.9; the ramp's is 0.05
        assert!(max_d <= steady_d * (1.0 + 1e-9), "max D {max_d}");
    }

    #[test]
    fn the_continuous_mode_has_no_jump_at_the_edge() {
        let p = TorqueDiffParams {
            kd: 0.0,
            mode: ErrorMode::Continuous,
            ..params()
        };
        let mut c = TorqueDiffController::new(p, TS).unwrap();
        let out = c.step(0.002 + 1e-9, 0.0).unwrap();
        assert!(out.active);
        assert!(out.output < 1e-5);
    }

    #[test]
    fn output_is_limited_and_non_negative() {
        let mut c = TorqueDiffController::new(params(), TS).unwrap();
        assert_eq!(c.step(1.0, 0.0).unwrap().output, 40.0);
        // a falling |ΔT| gives a negative derivative: the output never goes below zero
        let out = c.step(0.0025, 0.0).unwrap();
        assert!(out.derivative < 0.0);
        assert_eq!(out.output, 0.0);
    }

    #[test]
    fn shares_and_gains_are_validated_by_name() {
        let bad = |f: fn(&mut TorqueDiffParams<f64>)| {
            let mut p = params();
            f(&mut p);
            TorqueDiffController::new(p, TS).unwrap_err()
        };
        assert_eq!(
            bad(|p| p.k_high = 1.5),
            Error::OutOfRange {
                name: "k_high",
                expected: "in [0, 1]"
            }
        );
        assert_eq!(
            bad(|p| p.k_low = 0.8),
            Error::OutOfRange {
                name: "k_low",
                expected: "in [0, k_high]"
            }
        );
        assert_eq!(bad(|p| p.kp = -1.0), Error::Negative { name: "kp" });
        assert_eq!(
            bad(|p| p.derivative_time_constant = 0.0),
            Error::NonPositive {
                name: "derivative_time_constant"
            }
        );
        assert_eq!(
            bad(|p| p.dead_band = f64::NAN),
            Error::NonFinite { name: "dead_band" }
        );
    }

    #[test]
    fn a_refused_sample_keeps_the_state() {
        let mut c = TorqueDiffController::new(params(), TS).unwrap();
        c.step(0.01, 0.0).unwrap();
        let before = c;
        assert_eq!(
            c.step(f64::NAN, 0.0),
            Err(Error::NonFinite {
                name: "left_torque"
            })
        );
        assert_eq!(
            c.step(0.0, f64::INFINITY),
            Err(Error::NonFinite {
                name: "right_torque"
            })
        );
        assert_eq!(
            c.step(f64::MAX, -f64::MAX),
            Err(Error::NonFinite { name: "difference" })
        );
        assert_eq!(c, before);
    }

    #[test]
    fn the_pair_names_the_heavier_wheel_on_both_sides() {
        let pair = WheelPair::new(0.01).unwrap();
        let l = pair.compare(0.05, 0.01);
        assert_eq!(
            (l.heavier, l.slip_suspected, l.difference),
            (Some(Side::Left), true, 0.05 - 0.01)
        );
        let r = pair.compare(0.01, 0.05);
        assert_eq!((r.heavier, r.slip_suspected), (Some(Side::Right), true));
        assert!(
            !pair.compare(0.02, 0.01).slip_suspected,
            "exactly at the band edge is inside"
        );
        assert_eq!(pair.compare(0.02, 0.02).heavier, None);
        assert_eq!(
            WheelPair::new(-1.0),
            Err(Error::Negative { name: "dead_band" })
        );
        assert!(!pair.compare(f64::NAN, 0.0).slip_suspected);
    }
}
