//! The first-order low-pass Q-filter `G/(s+G)` of the observers, discretised.
//!
//! ```text
//! continuous:  Q(s) = G / (s + G)                     G: cut-off, rad/s
//! discrete:    y[k] = a·y[k−1] + b0·u[k] + b1·u[k−1]
//!
//! method           a                    b0          b1       stable for
//! ZeroOrderHold    e^(−G·Ts)            1 − a       0        every G·Ts > 0
//! ForwardEuler     1 − G·Ts             1 − a       0        0 < G·Ts < 2 (oscillates above 1)
//! BackwardEuler    1 / (1 + G·Ts)       1 − a       0        every G·Ts > 0
//! Tustin           (2 − G·Ts)/(2 + G·Ts) (1 − a)/2  b0       every G·Ts > 0 (a < 0 above 2)
//! ```
//!
//! The coefficients are computed so that `a + b0 + b1 = 1` up to one rounding, which makes the
//! DC gain one: a constant input `u` is a fixed point, `y = u`.
//!
//! Convention: the output at sample k already contains `u[k]` (the filter state after taking
//! in the sample). For the zero-order hold this is scipy's `cont2discrete(..., 'zoh')`
//! realisation with the output read as `x[k+1]`; it saves one sample of delay and is the form
//! disturbance-observer implementations use.

use crate::discretise::Discretisation;
use crate::error::{Error, finite, positive};
use crate::real::{Real, both_finite, c, sub_mul};
use crate::step::TwoPhase;

/// The form of the filter's recurrence, fixed by type so that a step has no runtime branch.
///
/// ```text
/// OnePole    y[k] = b0·u[k] + a·y[k−1]                  (ZOH, forward and backward Euler: b1 = 0)
/// PoleZero   y[k] = b0·u[k] + b1·u[k−1] + a·y[k−1]      (Tustin)
/// AnyForm    either, chosen each step from b1 (the default; one branch per step)
/// ```
///
/// A single observer's step in a loop has its branch hoisted by the compiler, but with two or
/// more observers in one loop the compiler computes both forms and blends them; an observer
/// whose form is fixed ([`TorqueObserver::with_form`](crate::TorqueObserver::with_form))
/// computes only its own. The results are the same bit for bit.
///
/// ```
/// use terrain_observer::{AnyForm, FilterForm, OnePole, PoleZero};
/// assert_eq!(OnePole::PREVIOUS_INPUT, Some(false));
/// assert_eq!(PoleZero::PREVIOUS_INPUT, Some(true));
/// assert_eq!(AnyForm::PREVIOUS_INPUT, None);
/// ```
pub trait FilterForm: Copy + core::fmt::Debug + PartialEq + Default {
    /// `Some(true)`: the recurrence has the `b1·u[k−1]` term; `Some(false)`: it has not;
    /// `None`: decided each step.
    const PREVIOUS_INPUT: Option<bool>;
    /// The form's name, for errors.
    const NAME: &'static str;
}

/// The form chosen each step from the coefficients (see [`FilterForm`]): the default of
/// every observer.
///
/// ```
/// use terrain_observer::{AnyForm, Discretisation, DisturbanceObserver, ObserverParams};
/// let p = ObserverParams { torque_constant: 0.1, inertia: 1e-3, cutoff: 100.0, method: Discretisation::Tustin };
/// let dob: DisturbanceObserver<f64, AnyForm> = DisturbanceObserver::new(p, 1e-3)?;
/// assert_eq!(dob.estimate(0.0), 0.0);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct AnyForm;

/// `y[k] = b0·u[k] + a·y[k−1]`: zero-order hold, forward and backward Euler (see [`FilterForm`]).
///
/// ```
/// use terrain_observer::{Discretisation, DisturbanceObserver, ObserverParams, OnePole};
/// let p = ObserverParams { torque_constant: 0.1, inertia: 1e-3, cutoff: 100.0, method: Discretisation::BackwardEuler };
/// let mut dob: DisturbanceObserver<f64, OnePole> = DisturbanceObserver::new(p, 1e-3)?.with_form()?;
/// // at rest with 0.1 A: u = Kt i = 0.01 N·m, y = b0·u with b0 = 1 − 1/(1 + G·Ts)
/// approx::assert_relative_eq!(dob.step(0.1, 0.0)?.torque, 0.01 * (1.0 - 1.0 / 1.1), max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OnePole;

/// `y[k] = b0·u[k] + b1·u[k−1] + a·y[k−1]`: Tustin (see [`FilterForm`]).
///
/// ```
/// use terrain_observer::{Discretisation, DisturbanceObserver, ObserverParams, PoleZero};
/// let p = ObserverParams { torque_constant: 0.1, inertia: 1e-3, cutoff: 100.0, method: Discretisation::Tustin };
/// let mut dob: DisturbanceObserver<f64, PoleZero> = DisturbanceObserver::new(p, 1e-3)?.with_form()?;
/// // at rest with 0.1 A: y = b0·u with b0 = G·Ts/(2 + G·Ts)
/// approx::assert_relative_eq!(dob.step(0.1, 0.0)?.torque, 0.01 * 0.1 / 2.1, max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct PoleZero;

impl FilterForm for AnyForm {
    const PREVIOUS_INPUT: Option<bool> = None;
    const NAME: &'static str = "any form";
}

impl FilterForm for OnePole {
    const PREVIOUS_INPUT: Option<bool> = Some(false);
    const NAME: &'static str = "one pole (zero-order hold, forward or backward Euler)";
}

impl FilterForm for PoleZero {
    const PREVIOUS_INPUT: Option<bool> = Some(true);
    const NAME: &'static str = "pole and zero (Tustin)";
}

/// The running state of a [`LowPass`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LowPassState<T> {
    /// The last output y\[k\].
    pub output: T,
    /// The last input u\[k\] (used by the next step only for Tustin).
    pub previous_input: T,
}

/// A discretised first-order low-pass filter with unity DC gain (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{Discretisation, LowPass};
/// let mut f = LowPass::new(100.0_f64, 1e-3, Discretisation::ZeroOrderHold)?;
/// let y0 = f.step(1.0)?;
/// approx::assert_relative_eq!(y0, 1.0 - (-0.1_f64).exp(), max_relative = 1e-15);
/// for _ in 0..400 { f.step(1.0)?; }
/// approx::assert_relative_eq!(f.output(), 1.0, max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LowPass<T> {
    neg_a: T,
    b0: T,
    b1: T,
    y: T,
    u_prev: T,
}

impl<T: Real> LowPass<T> {
    /// A filter with cut-off `cutoff` = G (rad/s) at sample time `sample_time` = Ts (s),
    /// starting from zero.
    ///
    /// # Errors
    /// [`Error::NonFinite`] / [`Error::NonPositive`] naming `"cutoff"` or `"sample_time"`;
    /// [`Error::Unstable`] for [`Discretisation::ForwardEuler`] with `G·Ts ≥ 2`.
    pub fn new(cutoff: T, sample_time: T, method: Discretisation) -> Result<Self, Error> {
        let g = positive(cutoff, "cutoff")?;
        let ts = positive(sample_time, "sample_time")?;
        let x = g * ts;
        finite(x, "cutoff")?;
        let one = T::one();
        let two: T = c(2.0);
        let (a, b0, b1) = match method {
            Discretisation::ZeroOrderHold => {
                let a = (-x).exp();
                (a, one - a, T::zero())
            }
            Discretisation::ForwardEuler => {
                if x >= two {
                    return Err(Error::Unstable {
                        method: method.name(),
                    });
                }
                let a = one - x;
                (a, one - a, T::zero())
            }
            Discretisation::BackwardEuler => {
                let a = one / (one + x);
                (a, one - a, T::zero())
            }
            Discretisation::Tustin => {
                let a = (two - x) / (two + x);
                let b = (one - a) / two;
                (a, b, b)
            }
        };
        if b0 <= T::zero() {
            // G·Ts below the type's resolution: the filter would ignore its input
            return Err(Error::OutOfRange {
                name: "cutoff",
                expected: "large enough that G·Ts is not lost to rounding",
            });
        }
        Ok(Self {
            neg_a: -a,
            b0,
            b1,
            y: T::zero(),
            u_prev: T::zero(),
        })
    }

    /// The coefficients `(a, b0, b1)` of the recurrence.
    pub fn coefficients(&self) -> (T, T, T) {
        (-self.neg_a, self.b0, self.b1)
    }

    /// The output the next sample `u` would give, without taking it in.
    #[inline(always)]
    pub(crate) fn peek(&self, u: T) -> T {
        // Written as v − (−a)·y (bit-identical to a·y + v): a sum of three products would be
        // turned by LLVM's SLP vectoriser into a packed multiply plus shuffles, which adds
        // two cycles to the loop-carried y chain; the subtraction keeps it at mul + add
        // (one fused multiply-add with the `fma` feature).
        sub_mul(self.b1 * self.u_prev + self.b0 * u, self.neg_a, self.y)
    }

    /// [`peek`](Self::peek) for a filter without a u[k−1] term (b1 = 0: zero-order hold and
    /// the Euler methods), equal to it there. One product less, and no pair of products for
    /// the SLP vectoriser to pack: a loop of single-observer steps that picks this once (the
    /// compiler hoists the choice out of the loop) keeps its y chain at one multiply and one
    /// add.
    #[inline(always)]
    pub(crate) fn peek_without_prev(&self, u: T) -> T {
        sub_mul(self.b0 * u, self.neg_a, self.y)
    }

    /// Whether the filter has a u[k−1] term (b1 ≠ 0: Tustin).
    #[inline(always)]
    pub(crate) fn has_prev(&self) -> bool {
        self.b1 != T::zero()
    }

    /// Whether the filter's coefficients have the form `M`.
    pub(crate) fn fits<M: FilterForm>(&self) -> bool {
        M::PREVIOUS_INPUT.is_none_or(|prev| prev == self.has_prev())
    }

    /// Takes in a sample whose output `y` was computed by [`peek`](Self::peek).
    #[inline(always)]
    pub(crate) fn commit(&mut self, u: T, y: T) {
        self.y = y;
        self.u_prev = u;
    }

    /// Filters one sample and returns the output.
    ///
    /// # Errors
    /// A non-finite input (or one large enough to overflow) is refused with
    /// [`Error::NonFinite`] naming `"input"`; the state is then unchanged.
    #[inline]
    pub fn step(&mut self, u: T) -> Result<T, Error> {
        TwoPhase::step(self, &u)
    }

    /// The last output.
    pub fn output(&self) -> T {
        self.y
    }

    /// The running state (last output and input).
    pub fn state(&self) -> LowPassState<T> {
        LowPassState {
            output: self.y,
            previous_input: self.u_prev,
        }
    }

    /// Sets the state to the steady state of a constant input `value`, so the next output
    /// for that input is `value` (a bumpless start).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"value"`.
    pub fn set_output(&mut self, value: T) -> Result<(), Error> {
        finite(value, "value")?;
        self.y = value;
        self.u_prev = value;
        Ok(())
    }

    /// Back to zero.
    pub fn reset(&mut self) {
        self.y = T::zero();
        self.u_prev = T::zero();
    }
}

/// The filter's [`step`](LowPass::step) in [`TwoPhase`] form: input u, evaluation the next
/// [`LowPassState`] (`y[k]`, `u[k]`), output `y[k]`.
///
/// ```text
/// y[k] = a·y[k−1] + b0·u[k] + b1·u[k−1];   check: u and y finite
/// ```
///
/// ```
/// use terrain_observer::{Discretisation, Error, LowPass, TwoPhase};
/// // forward Euler at G·Ts = 0.5: y[k] = 0.5·y[k−1] + 0.5·u[k]
/// let f = LowPass::new(500.0_f64, 1e-3, Discretisation::ForwardEuler)?;
/// let next = f.compute(&2.0);
/// assert_eq!((next.output, next.previous_input), (1.0, 2.0));
/// assert_eq!(f.check(&f64::NAN, &f.compute(&f64::NAN)), Err(Error::NonFinite { name: "input" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real> TwoPhase for LowPass<T> {
    type Input = T;
    type Eval = LowPassState<T>;
    type Output = T;
    type State = LowPassState<T>;

    #[inline(always)]
    fn compute(&self, &u: &T) -> LowPassState<T> {
        LowPassState {
            output: self.peek(u),
            previous_input: u,
        }
    }

    #[inline(always)]
    fn check(&self, &u: &T, next: &LowPassState<T>) -> Result<(), Error> {
        if both_finite(u, next.output) {
            Ok(())
        } else {
            Err(Error::NonFinite { name: "input" })
        }
    }

    #[inline(always)]
    fn commit(&mut self, next: &LowPassState<T>) {
        LowPass::commit(self, next.previous_input, next.output);
    }

    #[inline(always)]
    fn output(next: &LowPassState<T>) -> T {
        next.output
    }

    fn state(&self) -> LowPassState<T> {
        LowPass::state(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn each_method_has_the_documented_coefficients() {
        let (g, ts) = (500.0_f64, 1e-4);
        let x = g * ts;
        let zoh = LowPass::new(g, ts, Discretisation::ZeroOrderHold)
            .unwrap()
            .coefficients();
        assert_eq!(zoh, ((-x).exp(), 1.0 - (-x).exp(), 0.0));
        let fe = LowPass::new(g, ts, Discretisation::ForwardEuler)
            .unwrap()
            .coefficients();
        assert_eq!(fe, (1.0 - x, 1.0 - (1.0 - x), 0.0));
        let be = LowPass::new(g, ts, Discretisation::BackwardEuler)
            .unwrap()
            .coefficients();
        assert_eq!(be.0, 1.0 / (1.0 + x));
        let tu = LowPass::new(g, ts, Discretisation::Tustin)
            .unwrap()
            .coefficients();
        assert_eq!(tu.0, (2.0 - x) / (2.0 + x));
        assert_eq!(tu.1, tu.2);
        assert_relative_eq!(tu.1, x / (2.0 + x), max_relative = 1e-15);
    }

    #[test]
    fn coefficients_sum_to_one_so_the_dc_gain_is_one() {
        for method in Discretisation::ALL {
            for x in [1e-4, 0.05, 0.5, 1.5] {
                let (a, b0, b1) = LowPass::new(x, 1.0_f64, method).unwrap().coefficients();
                assert_relative_eq!(a + b0 + b1, 1.0, max_relative = 2.0 * f64::EPSILON);
            }
        }
    }

    #[test]
    fn forward_euler_refuses_g_ts_of_two_or_more() {
        assert!(LowPass::new(1.99_f64, 1.0, Discretisation::ForwardEuler).is_ok());
        assert_eq!(
            LowPass::new(2.0_f64, 1.0, Discretisation::ForwardEuler),
            Err(Error::Unstable {
                method: "forward Euler"
            })
        );
        assert!(LowPass::new(2.0e6_f64, 1.0, Discretisation::Tustin).is_ok());
    }

    #[test]
    fn bad_cutoff_and_sample_time_are_named() {
        let m = Discretisation::Tustin;
        assert_eq!(
            LowPass::new(0.0_f64, 1e-3, m),
            Err(Error::NonPositive { name: "cutoff" })
        );
        assert_eq!(
            LowPass::new(f64::NAN, 1e-3, m),
            Err(Error::NonFinite { name: "cutoff" })
        );
        assert_eq!(
            LowPass::new(1.0_f64, -1e-3, m),
            Err(Error::NonPositive {
                name: "sample_time"
            })
        );
        assert_eq!(
            LowPass::new(f64::MAX, 10.0, m),
            Err(Error::NonFinite { name: "cutoff" })
        );
        assert!(matches!(
            LowPass::new(1e-20_f64, 1e-3, Discretisation::ZeroOrderHold),
            Err(Error::OutOfRange { name: "cutoff", .. })
        ));
    }

    #[test]
    fn set_output_is_bumpless_for_a_constant_input() {
        for method in Discretisation::ALL {
            let mut f = LowPass::new(50.0_f64, 1e-3, method).unwrap();
            f.set_output(2.5).unwrap();
            assert_relative_eq!(f.step(2.5).unwrap(), 2.5, max_relative = 4.0 * f64::EPSILON);
        }
    }

    #[test]
    fn tustin_output_is_the_hand_computed_recurrence() {
        let mut f = LowPass::new(300.0_f64, 1e-3, Discretisation::Tustin).unwrap();
        let (a, b0, b1) = f.coefficients();
        let u = [1.0, -2.0, 0.5, 4.0];
        let (mut y, mut up) = (0.0, 0.0);
        for &uk in &u {
            // with the `fma` feature a·y is fused into the sum (one rounding fewer)
            #[cfg(not(feature = "fma"))]
            {
                y = a * y + (b0 * uk + b1 * up);
            }
            #[cfg(feature = "fma")]
            {
                y = a.mul_add(y, b0 * uk + b1 * up);
            }
            up = uk;
            assert_eq!(f.step(uk).unwrap(), y);
        }
    }
}
