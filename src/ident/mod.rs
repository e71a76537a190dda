//! Motor identification for commissioning (beyond the paper): each motor's R, L, Kv and Kt from
//! the electrical equation and J, B and C from the mechanical one, fitted by batch least
//! squares to a log of voltage, current and encoder speed, with a standard error per
//! parameter, and a named error when the log does not excite what a parameter needs.
//!
//! Both sides of each equation pass through the Q-filter G/(s+G) of the observers (the
//! regressors of the online baseline identification, [`drive::baseline`](crate::drive::baseline),
//! built by the same code), so neither the current nor the speed is ever differentiated:
//!
//! ```text
//! electrical   Q V = R · Q i + L · Q di/dt + Kv · Q ω                 Q di/dt = G (i − Q i)
//! mechanical   Kt · Q i − Q T_load = J · Q ω̇ + B · Q ω + C · Q sgn_ε(ω)   Q ω̇ = G (ω − Q ω)
//! Kt = Kv                    (a PMDC motor in SI units: the fit takes Kt from the electrical Kv)
//! ```
//!
//! - L is estimated ([`IdentParams::inductance`] `None`) or given (`Some(L)`, its term then
//!   moves to the left-hand side).
//! - T_load is the known load of each sample ([`Sample::load`]): 0 with the wheels lifted, or
//!   the rolling torque of a known uniform ground.
//! - Each period's equation is written for the means over the period that ends at sample k
//!   (V̄: the voltage applied from sample k−1 on; ī: the mean of the currents at k−1 and k;
//!   ω̄: the encoder's speed at k, counts over the period). With the Tustin filter the
//!   filtered equations then hold to second order in the sample time:
//!
//! ```text
//! V̄[k] = V[k−1],   ī[k] = (i[k−1] + i[k]) / 2,   ω̄[k] = ω_enc[k]
//! ```
//! - The filters start from zero: the first [`IdentParams::warm_up`] seconds only feed them
//!   (a log that starts at rest needs little; one that starts in motion about 5/G).
//! - Standard errors are σ̂·√(κ·((AᵀA)⁻¹)_jj) from the residual σ̂² = ‖y − Aθ‖²/(n − p), with
//!   κ = 1/Σ h_k² (h: the discrete Q-filter's impulse response) the long-run over the sample
//!   variance of white noise through Q: the filtered residuals are correlated over about 1/G,
//!   and κ ≈ 2/(G·Ts) counts the samples that are independent. Those of J, B and C add the
//!   share of Kt's: Var θ_j += (θ_j at Kt = 1)²·Var Kv. They hold for white measurement
//!   noise; quantisation and model error are not white, so read them as a measure of how well
//!   the log excites each parameter (`docs/identification.md` gives the errors measured in the
//!   simulator).
//!
//! [`Manoeuvre`] is a voltage sequence that excites every parameter.

mod lsq;
mod manoeuvre;
pub(crate) mod regressor;

pub use manoeuvre::Manoeuvre;

use crate::discretise::Discretisation;
use crate::error::{Error, finite, positive};
use crate::friction::SmoothSign;
use crate::motor::MotorParams;
use crate::observer::lowpass::LowPass;
use crate::real::{Real, c, finite_fast, is_nan, samples};
use lsq::LeastSquares;
use regressor::{FilteredDerivative, MotionRegressor};

/// A regressor whose variance inflation is above this is not told apart from the others.
const MAX_INFLATION: f64 = 1e6;

/// The fewest samples a fit takes after the warm-up.
const MIN_SAMPLES: u32 = 100;

/// Settings of a [`MotorIdentifier`].
///
/// ```
/// use terrain_observer::ident::IdentParams;
/// let p = IdentParams::<f64>::new(1e-3);
/// assert_eq!((p.cutoff, p.reversal_speed), (5.0, 5.0));
/// assert!(p.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct IdentParams<T> {
    /// The log's sample time Ts, s.
    pub sample_time: T,
    /// Cut-off G of the Q-filter, rad/s.
    pub cutoff: T,
    /// How G/(s+G) is discretised (Tustin keeps the filtered equations second-order exact).
    pub method: Discretisation,
    /// The samples of the first `warm_up` seconds only feed the filters, s.
    pub warm_up: T,
    /// Half-width ε of the Coulomb term's smooth sign, rad/s.
    pub friction_epsilon: T,
    /// The inductance L, H: `None` to estimate it, `Some(L)` to take it as known.
    pub inductance: Option<T>,
    /// The filtered speed Q ω must span at least this (max − min), rad/s: Kv and B need it.
    pub min_speed_range: T,
    /// Q ω must pass beyond ± this, rad/s: C needs a reversal.
    pub reversal_speed: T,
    /// |Q ω̇| must peak above this, rad/s²: J needs an acceleration.
    pub min_acceleration: T,
    /// R, Kv, J, B and C are refused if their standard error is above this share of their
    /// value.
    pub max_relative_error: T,
}

impl<T: Real> IdentParams<T> {
    /// The defaults at sample time `sample_time` (s): G = 5 rad/s, Tustin, a warm-up of
    /// 0.5 s (the manoeuvre's rest), ε = 0.5 rad/s, L estimated, a speed range of 20 rad/s, a reversal beyond ±5 rad/s, a
    /// peak acceleration of 20 rad/s², standard errors within 25 %.
    pub fn new(sample_time: T) -> Self {
        Self {
            sample_time,
            cutoff: c(5.0),
            method: Discretisation::Tustin,
            warm_up: c(0.5),
            friction_epsilon: c(0.5),
            inductance: None,
            min_speed_range: c(20.0),
            reversal_speed: c(5.0),
            min_acceleration: c(20.0),
            max_relative_error: c(0.25),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming the field (`"friction_epsilon"`
    /// and the thresholds may be 0 but not negative: [`Error::Negative`]).
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.sample_time, "sample_time")?;
        positive(self.cutoff, "cutoff")?;
        crate::error::non_negative(self.warm_up, "warm_up")?;
        crate::error::non_negative(self.friction_epsilon, "friction_epsilon")?;
        if let Some(l) = self.inductance {
            positive(l, "inductance")?;
        }
        crate::error::non_negative(self.min_speed_range, "min_speed_range")?;
        crate::error::non_negative(self.reversal_speed, "reversal_speed")?;
        crate::error::non_negative(self.min_acceleration, "min_acceleration")?;
        positive(self.max_relative_error, "max_relative_error")?;
        Ok(())
    }
}

/// One logged sample of one motor.
///
/// ```text
/// voltage: the voltage applied from this sample to the next, V
/// current: the current measured at this sample, A
/// speed:   the encoder's speed at this sample (counts over the period just ended / Ts), rad/s
/// load:    the known load torque over the period just ended (0 with the wheel lifted), N·m
/// ```
///
/// ```
/// use terrain_observer::ident::Sample;
/// let s = Sample { voltage: 6.0_f64, current: 0.2, speed: 40.0, load: 0.0 };
/// assert_eq!(s.voltage, 6.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Sample<T> {
    /// Voltage applied from this sample on, V.
    pub voltage: T,
    /// Measured current, A.
    pub current: T,
    /// Encoder speed over the period just ended, rad/s.
    pub speed: T,
    /// Known load torque over the period just ended, N·m (positive opposes positive rotation).
    pub load: T,
}

/// What a fit found: the identified motor and a standard error per field.
///
/// ```text
/// motor.f ± std_error.f      for every field f of MotorParams (Kt = Kv; L ± 0 when given)
/// residual_rms = √(‖y − Aθ‖² / n) of each filtered equation
/// ```
///
/// ```
/// use terrain_observer::{Discretisation, Motor, MotorParams};
/// use terrain_observer::ident::{IdentParams, Manoeuvre, Sample, identify};
/// let truth = MotorParams::<f64>::platform_motor_2();
/// let man = Manoeuvre::platform();
/// let mut motor = Motor::new(truth, man.sample_time, Discretisation::ZeroOrderHold)?;
/// let mut last = 0.0;
/// let log: Vec<Sample<f64>> = man.voltages().map(|v| {
///     let s = motor.state();
///     let sample = Sample { voltage: v, current: s.current, speed: 0.5 * (last + s.speed), load: 0.0 };
///     last = s.speed;
///     let _ = motor.step(v, truth.coulomb_friction * (s.speed / 0.5).clamp(-1.0, 1.0));
///     sample
/// }).collect();
/// let fit = identify(IdentParams::new(man.sample_time), log)?;
/// // 10.5 s at 1 kHz less the first sample and the 0.5 s warm-up
/// assert_eq!(fit.samples, 9_999);
/// // a noiseless log: the standard errors are tiny
/// assert!(fit.std_error.inertia < 1e-3 * fit.motor.inertia);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Identified<T> {
    /// The identified motor (Kt = Kv; L as given when it is not estimated).
    pub motor: MotorParams<T>,
    /// The standard error of each field, in its unit (0 for a given L).
    pub std_error: MotorParams<T>,
    /// RMS residual of the filtered equations: electrical (V), mechanical (N·m).
    pub residual_rms: [T; 2],
    /// The samples fitted (after the warm-up).
    pub samples: u32,
}

/// The batch identification of one motor (see the [module docs](self)): take in a log with
/// [`push`](Self::push), then [`fit`](Self::fit). Allocation-free: it keeps two small QR
/// triangles, not the log.
///
/// ```
/// use terrain_observer::{Discretisation, Motor, MotorParams};
/// use terrain_observer::ident::{IdentParams, Manoeuvre, MotorIdentifier, Sample};
/// // a noiseless motor with its Coulomb friction, through the manoeuvre
/// let truth = MotorParams::<f64>::platform_motor_1();
/// let man = Manoeuvre::platform();
/// let mut motor = Motor::new(truth, man.sample_time, Discretisation::ZeroOrderHold)?;
/// let mut id = MotorIdentifier::new(IdentParams::new(man.sample_time))?;
/// let mut last = 0.0;
/// for k in 0..man.len() {
///     let s = motor.state();
///     // the encoder's speed is the mean over the period just ended
///     id.push(Sample { voltage: man.voltage(k), current: s.current, speed: 0.5 * (last + s.speed), load: 0.0 })?;
///     last = s.speed;
///     let coulomb = truth.coulomb_friction * (s.speed / 0.5).clamp(-1.0, 1.0);
///     motor.step(man.voltage(k), coulomb)?;
/// }
/// let fit = id.fit()?;
/// approx::assert_relative_eq!(fit.motor.resistance, truth.resistance, max_relative = 1e-3);
/// approx::assert_relative_eq!(fit.motor.inertia, truth.inertia, max_relative = 1e-3);
/// approx::assert_relative_eq!(fit.motor.coulomb_friction, truth.coulomb_friction, max_relative = 1e-2);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorIdentifier<T> {
    params: IdentParams<T>,
    motion: MotionRegressor<T>,
    current: FilteredDerivative<T>,
    voltage: LowPass<T>,
    load: LowPass<T>,
    /// [Q ī, Q ω, Q dī/dt | Q V̄]
    electrical: LeastSquares<T, 4>,
    /// [Q ω̇, Q ω, Q sgn_ε ω | Q ī, Q T_load]
    mechanical: LeastSquares<T, 5>,
    previous: Option<Sample<T>>,
    /// κ = 1/Σ h_k²
    long_run: T,
    warm_up: u32,
    seen: u32,
    /// min and max of Q ω, and the peak |Q ω̇|, after the warm-up
    speed_range: (T, T),
    peak_acceleration: T,
}

impl<T: Real> MotorIdentifier<T> {
    /// An identifier with no samples yet.
    ///
    /// # Errors
    /// See [`IdentParams::validate`]; the filter's errors at the sample time.
    pub fn new(params: IdentParams<T>) -> Result<Self, Error> {
        params.validate()?;
        let f = LowPass::new(params.cutoff, params.sample_time, params.method)?;
        // h_0 = b0, h_k = (a·b0 + b1)·a^(k−1): Σ h² = b0² + (a·b0 + b1)²/(1 − a²)
        let (a, b0, b1) = f.coefficients();
        let tail = a * b0 + b1;
        let long_run = finite(
            T::one() / (b0 * b0 + tail * tail / (T::one() - a * a)),
            "cutoff",
        )?;
        Ok(Self {
            params,
            motion: MotionRegressor::new(
                f,
                params.cutoff,
                SmoothSign::new(params.friction_epsilon),
            ),
            current: FilteredDerivative::new(f, params.cutoff),
            voltage: f,
            load: f,
            electrical: LeastSquares::new(),
            mechanical: LeastSquares::new(),
            previous: None,
            long_run,
            warm_up: samples(params.warm_up, params.sample_time),
            seen: 0,
            speed_range: (T::zero(), T::zero()),
            peak_acceleration: T::zero(),
        })
    }

    /// The settings.
    pub fn params(&self) -> &IdentParams<T> {
        &self.params
    }

    /// The samples fitted so far (after the warm-up).
    pub fn samples(&self) -> u32 {
        self.electrical.rows()
    }

    /// Back to no samples.
    pub fn reset(&mut self) {
        if let Ok(fresh) = Self::new(self.params) {
            *self = fresh;
        }
    }

    /// Takes in the next sample of the log.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"voltage"`, `"current"`, `"speed"` or `"load"`, or
    /// `"sample"` if it would overflow the fit; the state is then unchanged.
    pub fn push(&mut self, sample: Sample<T>) -> Result<(), Error> {
        finite(sample.voltage, "voltage")?;
        finite(sample.current, "current")?;
        finite(sample.speed, "speed")?;
        finite(sample.load, "load")?;
        let Some(prev) = self.previous else {
            self.previous = Some(sample);
            return Ok(());
        };
        let half: T = c(0.5);
        let m = self.motion.peek(sample.speed);
        let i = self.current.peek(half * (prev.current + sample.current));
        let v = self.voltage.peek(prev.voltage);
        let l = self.load.peek(sample.load);
        let w = m.speed;
        if !finite_fast(
            (w.value + w.derivative + m.filtered_sign) + (i.value + i.derivative) + (v + l),
        ) {
            return Err(Error::NonFinite { name: "sample" });
        }
        let fitted = self.seen >= self.warm_up;
        let (mut el, mut me) = (self.electrical, self.mechanical);
        if fitted
            && !(el.push(&[i.value, w.value, i.derivative, v])
                && me.push(&[w.derivative, w.value, m.filtered_sign, i.value, l]))
        {
            return Err(Error::NonFinite { name: "sample" });
        }
        self.electrical = el;
        self.mechanical = me;
        self.motion.commit(&m);
        self.current.commit(&i);
        self.voltage.commit(prev.voltage, v);
        self.load.commit(sample.load, l);
        if fitted {
            let (lo, hi) = self.speed_range;
            self.speed_range = if el.rows() == 1 {
                (w.value, w.value)
            } else {
                (lo.min(w.value), hi.max(w.value))
            };
            self.peak_acceleration = self.peak_acceleration.max(w.derivative.abs());
        }
        self.seen = self.seen.saturating_add(1);
        self.previous = Some(sample);
        Ok(())
    }

    /// The fit of the samples taken in so far.
    ///
    /// # Errors
    /// - [`Error::OutOfRange`] naming `"samples"`: fewer than 100 after the warm-up;
    /// - [`Error::NotExcited`] naming `"back_emf_constant"` (Q ω spans less than
    ///   `min_speed_range`), `"coulomb_friction"` (no reversal beyond ±`reversal_speed`),
    ///   `"inertia"` (|Q ω̇| never reaches `min_acceleration`), or any parameter that the log
    ///   does not tell apart from the others (a variance inflation above 10⁶) or whose
    ///   standard error is above `max_relative_error` of its value (L only if it is
    ///   estimated and comes out not positive);
    /// - [`MotorParams::validate`]'s error for a fit that is not physical.
    pub fn fit(&self) -> Result<Identified<T>, Error> {
        let p = &self.params;
        let n = self.electrical.rows();
        if n < MIN_SAMPLES {
            return Err(Error::OutOfRange {
                name: "samples",
                expected: "at least 100 after the warm-up",
            });
        }
        let (lo, hi) = self.speed_range;
        if hi - lo < p.min_speed_range {
            return Err(Error::NotExcited {
                parameter: "back_emf_constant",
                lacks: "a range of speeds (`min_speed_range`)",
            });
        }
        if !(hi > p.reversal_speed && lo < -p.reversal_speed) {
            return Err(Error::NotExcited {
                parameter: "coulomb_friction",
                lacks: "a reversal of the speed (beyond ±`reversal_speed`)",
            });
        }
        if self.peak_acceleration < p.min_acceleration {
            return Err(Error::NotExcited {
                parameter: "inertia",
                lacks: "an acceleration (|Q ω̇| above `min_acceleration`)",
            });
        }
        let not_told_apart = |parameter| Error::NotExcited {
            parameter,
            lacks: "an excitation that tells it from the other terms",
        };
        let unconfident = |parameter| Error::NotExcited {
            parameter,
            lacks: "enough excitation for a standard error within `max_relative_error`",
        };
        // electrical: θ = [R, Kv, L]
        let one = T::one();
        let e = match p.inductance {
            None => self.electrical.solve(3, &[one]),
            Some(l) => self.electrical.solve(2, &[-l, one]),
        }
        .ok_or(not_told_apart("resistance"))?;
        let e_names = ["resistance", "back_emf_constant", "inductance"];
        let e_var = self.long_run * e.residual / c(f64::from(e.dof.max(1)));
        let limit: T = c(MAX_INFLATION);
        for (j, name) in e_names.iter().enumerate() {
            if e.inflation[j] > limit || is_nan(e.inflation[j]) {
                return Err(not_told_apart(name));
            }
        }
        let e_se = e.unit_variance.map(|u| (u * e_var).sqrt());
        let kt = e.theta[1];
        // mechanical: θ = [J, B, C] at Kt, and at Kt = 1 without the load for Kt's share
        let m = self
            .mechanical
            .solve(3, &[kt, -one])
            .ok_or(not_told_apart("inertia"))?;
        let m1 = self
            .mechanical
            .solve(3, &[one, T::zero()])
            .ok_or(not_told_apart("inertia"))?;
        let m_names = ["inertia", "viscous_friction", "coulomb_friction"];
        for (j, name) in m_names.iter().enumerate() {
            if m.inflation[j] > limit || is_nan(m.inflation[j]) {
                return Err(not_told_apart(name));
            }
        }
        let m_var = self.long_run * m.residual / c(f64::from(m.dof.max(1)));
        let kv_var = e_se[1] * e_se[1];
        let m_se: [T; 3] = core::array::from_fn(|j| {
            (m.unit_variance[j] * m_var + m1.theta[j] * m1.theta[j] * kv_var).sqrt()
        });
        let confident = |x: T, se: T| se <= p.max_relative_error * x.abs();
        for (j, name) in e_names.iter().take(2).enumerate() {
            if !confident(e.theta[j], e_se[j]) {
                return Err(unconfident(name));
            }
        }
        for (j, name) in m_names.iter().enumerate() {
            if !confident(m.theta[j], m_se[j]) {
                return Err(unconfident(name));
            }
        }
        let (inductance, inductance_se) = match p.inductance {
            None => {
                if e.theta[2] <= T::zero() || is_nan(e.theta[2]) {
                    return Err(unconfident("inductance"));
                }
                (e.theta[2], e_se[2])
            }
            Some(l) => (l, T::zero()),
        };
        let motor = MotorParams {
            resistance: e.theta[0],
            inductance,
            back_emf_constant: kt,
            torque_constant: kt,
            viscous_friction: m.theta[1],
            coulomb_friction: m.theta[2],
            inertia: m.theta[0],
        };
        motor.validate()?;
        let nf: T = c(f64::from(n));
        Ok(Identified {
            motor,
            std_error: MotorParams {
                resistance: e_se[0],
                inductance: inductance_se,
                back_emf_constant: e_se[1],
                torque_constant: e_se[1],
                viscous_friction: m_se[1],
                coulomb_friction: m_se[2],
                inertia: m_se[0],
            },
            residual_rms: [(e.residual / nf).sqrt(), (m.residual / nf).sqrt()],
            samples: n,
        })
    }
}

/// Fits a whole log in one call: [`MotorIdentifier::push`] for each sample, then
/// [`fit`](MotorIdentifier::fit).
///
/// ```
/// use terrain_observer::Error;
/// use terrain_observer::ident::{IdentParams, Sample, identify};
/// // two seconds at rest excite nothing
/// let log = (0..2000).map(|_| Sample::<f64>::default());
/// assert_eq!(
///     identify(IdentParams::new(1e-3), log),
///     Err(Error::NotExcited { parameter: "back_emf_constant", lacks: "a range of speeds (`min_speed_range`)" })
/// );
/// ```
///
/// # Errors
/// Those of [`MotorIdentifier::new`], [`push`](MotorIdentifier::push) and
/// [`fit`](MotorIdentifier::fit).
pub fn identify<T: Real>(
    params: IdentParams<T>,
    log: impl IntoIterator<Item = Sample<T>>,
) -> Result<Identified<T>, Error> {
    let mut id = MotorIdentifier::new(params)?;
    for s in log {
        id.push(s)?;
    }
    id.fit()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor::Motor;
    use std::vec::Vec;

    /// The log of a motor (Coulomb friction as the simulator's, with ε = 0.5 rad/s) driven by
    /// `voltages`, started from `start` rad/s at steady state; `noise(k)` is added to the
    /// current of sample k.
    fn log<T: Real>(
        truth: MotorParams<T>,
        voltages: impl IntoIterator<Item = T>,
        start: T,
        noise: impl Fn(usize) -> T,
    ) -> Vec<Sample<T>> {
        loaded(truth, voltages, start, noise, |_| T::zero())
    }

    /// [`log`] with a known load torque `load(k)` held over the period from sample k (and
    /// logged with sample k + 1, as the mean over the period that ends there).
    fn loaded<T: Real>(
        truth: MotorParams<T>,
        voltages: impl IntoIterator<Item = T>,
        start: T,
        noise: impl Fn(usize) -> T,
        load: impl Fn(usize) -> T,
    ) -> Vec<Sample<T>> {
        let ts: T = c(1e-3);
        let mut motor = Motor::new(truth, ts, Discretisation::ZeroOrderHold).unwrap();
        let sign = SmoothSign::new(c(0.5));
        if start != T::zero() {
            // at rest at `start` (steady state with the Coulomb friction)
            let current =
                (truth.viscous_friction * start + truth.coulomb_friction) / truth.torque_constant;
            motor
                .set_state(crate::motor::MotorState {
                    current,
                    speed: start,
                })
                .unwrap();
        }
        let mut last = motor.state().speed;
        let mut out = Vec::new();
        for (k, v) in voltages.into_iter().enumerate() {
            let s = motor.state();
            out.push(Sample {
                voltage: v,
                current: s.current + noise(k),
                speed: c::<T>(0.5) * (last + s.speed),
                load: if k == 0 { T::zero() } else { load(k - 1) },
            });
            last = s.speed;
            motor
                .step(v, truth.coulomb_friction * sign.at(s.speed) + load(k))
                .unwrap();
        }
        out
    }

    fn manoeuvre<T: Real>() -> Vec<T> {
        let m = Manoeuvre::<T>::platform();
        (0..m.len()).map(|k| m.voltage(k)).collect()
    }

    fn relative<T: Real>(a: T, b: T) -> f64 {
        nalgebra::try_convert::<T, f64>(((a - b) / b).abs()).unwrap()
    }

    fn recovers_a_noiseless_motor<T: Real>(tolerance: f64) {
        let truth = MotorParams::<f64>::platform_motor_2().map(c::<T>);
        let samples = log(truth, manoeuvre::<T>(), T::zero(), |_| T::zero());
        let fit = identify(IdentParams::new(c(1e-3)), samples).unwrap();
        let (f, t) = (fit.motor, truth);
        for (name, a, b) in [
            ("R", f.resistance, t.resistance),
            ("Kv", f.back_emf_constant, t.back_emf_constant),
            ("Kt", f.torque_constant, t.torque_constant),
            ("J", f.inertia, t.inertia),
            ("B", f.viscous_friction, t.viscous_friction),
            ("C", f.coulomb_friction, t.coulomb_friction),
        ] {
            let e = relative(a, b);
            assert!(e < tolerance, "{name}: {e:e}");
        }
        assert!(relative(f.inductance, t.inductance) < 20.0 * tolerance);
    }

    #[test]
    fn a_noiseless_motor_is_recovered_in_both_precisions() {
        recovers_a_noiseless_motor::<f64>(2e-3);
        recovers_a_noiseless_motor::<f32>(2e-2);
    }

    /// A deterministic stand-in for white noise of σ ≈ `sigma` (a sum of uniforms from an LCG).
    fn noise(sigma: f64) -> impl Fn(usize) -> f64 {
        move |k| {
            let mut x = (k as u64)
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let mut sum = 0.0;
            for _ in 0..4 {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                sum += (x >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            }
            sum * sigma * (3.0_f64).sqrt()
        }
    }

    #[test]
    fn standard_errors_shrink_with_more_data() {
        let truth = MotorParams::<f64>::platform_motor_1();
        let once = manoeuvre::<f64>();
        let twice: Vec<f64> = once
            .iter()
            .chain(once.iter())
            .chain(once.iter())
            .chain(once.iter())
            .copied()
            .collect();
        let short = identify(IdentParams::new(1e-3), log(truth, once, 0.0, noise(0.02))).unwrap();
        let long = identify(IdentParams::new(1e-3), log(truth, twice, 0.0, noise(0.02))).unwrap();
        let (s, l) = (short.std_error, long.std_error);
        for (name, a, b) in [
            ("R", s.resistance, l.resistance),
            ("Kv", s.back_emf_constant, l.back_emf_constant),
            ("J", s.inertia, l.inertia),
            ("B", s.viscous_friction, l.viscous_friction),
            ("C", s.coulomb_friction, l.coulomb_friction),
        ] {
            // four times the data: about half the standard error
            assert!(b < 0.7 * a && b > 0.3 * a, "{name}: {a:e} then {b:e}");
        }
        // and the errors are of the size the standard errors say
        assert!((long.motor.resistance - truth.resistance).abs() < 5.0 * l.resistance);
    }

    #[test]
    fn a_known_load_and_a_known_inductance_are_taken_into_account() {
        let truth = MotorParams::<f64>::platform_motor_1();
        // a load that changes with time, as on a known ground
        let load = |k: usize| 0.01 + 0.005 * (k as f64 * 1e-3).sin();
        let samples = loaded(truth, manoeuvre::<f64>(), 0.0, |_| 0.0, load);
        let p = IdentParams {
            inductance: Some(truth.inductance),
            ..IdentParams::new(1e-3)
        };
        let fit = identify(p, samples.iter().copied()).unwrap();
        assert_eq!(fit.motor.inductance, truth.inductance);
        assert_eq!(fit.std_error.inductance, 0.0);
        for (a, b) in [
            (fit.motor.resistance, truth.resistance),
            (fit.motor.inertia, truth.inertia),
            (fit.motor.viscous_friction, truth.viscous_friction),
            (fit.motor.coulomb_friction, truth.coulomb_friction),
        ] {
            assert!(relative(a, b) < 5e-3, "{a} against {b}");
        }
        // the same log fitted as if the shaft were free takes the load for friction
        let free: Vec<Sample<f64>> = samples.iter().map(|s| Sample { load: 0.0, ..*s }).collect();
        let wrong = identify(p, free).map(|f| f.motor.coulomb_friction);
        assert!(wrong.is_err() || relative(wrong.unwrap(), truth.coulomb_friction) > 0.1);
    }

    #[test]
    fn a_log_at_one_speed_does_not_excite_kv() {
        let truth = MotorParams::<f64>::platform_motor_1();
        let v = (0..5000).map(|k| if (k / 500) % 2 == 0 { 6.0 } else { 6.5 });
        let e = identify(IdentParams::new(1e-3), log(truth, v, 33.0, |_| 0.0)).unwrap_err();
        assert_eq!(
            e,
            Error::NotExcited {
                parameter: "back_emf_constant",
                lacks: "a range of speeds (`min_speed_range`)"
            }
        );
    }

    #[test]
    fn a_log_without_a_reversal_does_not_excite_coulomb_friction() {
        let truth = MotorParams::<f64>::platform_motor_1();
        let v = (0..8000).map(|k| [3.0, 6.0, 9.0, 0.0][k / 2000]);
        let e = identify(IdentParams::new(1e-3), log(truth, v, 0.0, |_| 0.0)).unwrap_err();
        assert!(
            matches!(
                e,
                Error::NotExcited {
                    parameter: "coulomb_friction",
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn a_slow_ramp_does_not_excite_the_inertia() {
        let truth = MotorParams::<f64>::platform_motor_1();
        // +9 V to −9 V and back over 40 s: a few rad/s² at most
        let v = (0..40_000).map(|k| {
            let t = k as f64 * 1e-3;
            9.0 - 18.0 * (1.0 - ((t - 20.0) / 20.0).abs())
        });
        let e = identify(IdentParams::new(1e-3), log(truth, v, 74.0, |_| 0.0)).unwrap_err();
        assert!(
            matches!(
                e,
                Error::NotExcited {
                    parameter: "inertia",
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn a_short_log_and_a_bad_sample_are_refused_by_name() {
        let mut id = MotorIdentifier::new(IdentParams::<f64>::new(1e-3)).unwrap();
        assert!(matches!(
            id.fit(),
            Err(Error::OutOfRange {
                name: "samples",
                ..
            })
        ));
        for _ in 0..1000 {
            id.push(Sample {
                voltage: 1.0,
                current: 0.1,
                speed: 3.0,
                load: 0.0,
            })
            .unwrap();
        }
        let before = id;
        assert_eq!(
            id.push(Sample {
                speed: f64::NAN,
                ..Sample::default()
            }),
            Err(Error::NonFinite { name: "speed" })
        );
        assert_eq!(
            id.push(Sample {
                current: f64::MAX,
                ..Sample::default()
            }),
            Err(Error::NonFinite { name: "sample" })
        );
        assert_eq!(id, before);
        // also while the filters warm up (nothing is fitted yet)
        let mut fresh = MotorIdentifier::new(IdentParams::<f64>::new(1e-3)).unwrap();
        fresh.push(Sample::default()).unwrap();
        let before = fresh;
        assert_eq!(
            fresh.push(Sample {
                current: f64::MAX,
                ..Sample::default()
            }),
            Err(Error::NonFinite { name: "sample" })
        );
        assert_eq!(fresh, before);
        assert_eq!(
            IdentParams {
                cutoff: 0.0,
                ..IdentParams::<f64>::new(1e-3)
            }
            .validate(),
            Err(Error::NonPositive { name: "cutoff" })
        );
        id.reset();
        assert_eq!(id.samples(), 0);
    }
}
