//! Motor identification for commissioning (beyond the paper): each motor's R, L, Kv and Kt from
//! the electrical equation and J, B and C from the mechanical one, fitted by batch least
//! squares to a log of voltage, current and encoder speed, with a standard error per
//! parameter, and a named error when the log does not excite what a parameter needs.
//!
//! **The sampled model.** The log holds, per period k (from sample k−1 to sample k), the
//! voltage V̄ held over it (zero-order hold), the currents i\[k−1\] and i\[k\] at its ends and the
//! encoder's mean speed ω̄ over it. Integrating L di/dt = V − R i − Kv ω over the period, with
//! the current's exact response to the held voltage and a back-EMF that changes linearly over
//! the period, gives an equation that holds for any ratio of τe = L/R to Ts:
//!
//! ```text
//! a = e^(−Ts/τe),  ρ = a/(1 − a),  Δ[k] = i[k−1] − i[k],  Ts ω̇[k] ≈ ω̄[k] − ω̄[k−1]
//! electrical   V̄ = R·i[k] − (R ρ)·Δ[k] + Kv·(ω̄ + γ Ts ω̇)          (linear in R, Rρ, Kv)
//! mean current ī = i[k] + w·Δ[k] + (Kv/R)·γ Ts ω̇                    (the exact mean over the period)
//! w = τe/Ts − ρ ∈ [0, ½],   γ = (1 + 2ρ)/2 − τe/Ts ∈ (0, ½],   τe/Ts = 1/ln(1 + 1/ρ)
//! mechanical   Kt·ī − T_load = J ω̇ + B ω + C sgn(ω)       (between the centres of two periods)
//! Kt = Kv     (a PMDC motor in SI units: the fit takes Kt from the electrical Kv)
//! ```
//!
//! When τe ≫ Ts, w → ½ and γ → Ts/(12 τe): the mean current is the trapezoid of the samples.
//! When τe ≪ Ts, a → 0: w → 0, γ → ½ (the current follows the back-EMF, and i\[k\] is the
//! current of the speed at sample k, half a period past the period's mean). The fit first
//! takes all four terms [R, −Rρ, Kv, Kv γ]. Where ρ is resolved (see below), γ and w follow
//! from it: the electrical fit is solved again with γ(ρ) (four passes). Elsewhere ρ = 0 and
//! γ stays a fitted term. w = ½ − γ in either case; J takes back the share Kt·Kv·γ·Ts/R that
//! the mean current's back-EMF term moves into the acceleration's column, and the standard
//! errors of J, B and C carry γ's.
//!
//! **What each regime identifies.** R and Kv hold at any τe/Ts (the steady part of the
//! current). L is Rρ's share: it is identified where τe ≥ Ts/2 (ρ ≥ 0.157) and ρ stands
//! out from twice its standard error; for a faster winding (a coreless motor, τe ≈ 0.03 ms,
//! a ≈ e^(−33)) the samples hold no usable trace of L, and the fit refuses L alone
//! ([`Identified::refused`]) and keeps the rest. There R, Kv and J rest on the current's lag
//! behind the back-EMF, γ = ½ − τe/Ts, fitted as its own term Kv·γ. J, B and C come from the
//! mechanical equation and hold at any τe/Ts; they need the accelerations, a range of speeds
//! and a reversal.
//!
//! **Filtering.** Both sides of each equation pass through the Q-filter G/(s+G) of the
//! observers, column by column, so no regressor is a differentiated signal: the acceleration's
//! column is a difference of mean speeds, and its filtered sum telescopes.
//!
//! **Near zero speed** the friction of a real motor is not C·sgn(ω): it sticks (up to the
//! static friction) and follows a Stribeck curve above it ([`friction::Stribeck`]). The
//! mechanical equation's row between the centres of periods k−1 and k is left out
//! (multiplied by 0 before the filter, which keeps the filtered equation exact) unless the
//! mean speeds of the six periods k−3 to k+2 are all beyond [`IdentParams::low_speed_band`]
//! on the same side, so C is the kinetic level the observers use, and B the slope above the
//! band. The band is judged over that window, not from the row's own two speeds alone: an
//! encoder's quantisation error pushes a speed beyond the band as often as the band is
//! crossed, and a row kept on the strength of its own speeds would keep that error at the
//! start and end of every motion (J would come out too large, by a share that grows with the
//! count size and is larger than its standard error); the window's outer speeds share
//! no quantisation step with the row's, and a row whose own speed dithers across the band
//! (a slow crossing) is left out with its neighbours. The window delays each mechanical row
//! by two samples.
//!
//! - L is estimated ([`IdentParams::inductance`] `None`) or given (`Some(L)`: ρ then follows
//!   from the fitted R).
//! - T_load is the known load of each sample ([`Sample::load`]): 0 with the wheels lifted, or
//!   the rolling torque of a known uniform ground.
//! - The filters start from zero: the first [`IdentParams::warm_up`] seconds only feed them
//!   (a log that starts at rest needs little; one that starts in motion about 5/G).
//! - Standard errors come from consecutive blocks of the log of at least 4/(G·Ts) samples
//!   (16 to 32 of them once the log holds 16 such blocks, at least 3): the delete-one-block
//!   jackknife, corrected for each block's leverage (the block form of
//!   Hinkley's weighted jackknife; the HC2 sandwich of the blocks: see `hac`), or the sandwich
//!   (AᵀA)⁻¹ Ŝ (AᵀA)⁻¹ of the blocks' scores where it cannot be formed. The filtered
//!   residuals are correlated over 1/G by the filter and over longer spans by quantisation and
//!   whatever the model leaves out; a block's sum carries both. The plain jackknife
//!   overstates the variance of a parameter that a few blocks carry (J: the steps; C: the
//!   reversals) by 1/(1 − their leverage); the correction takes that back. J, B and C come
//!   from the same jackknife through both equations: the fit without block b takes the
//!   mechanical equation at the Kt = Kv, γ and R of the electrical fit without the same block,
//!   so the shares of Kv's and γ's uncertainty enter with their correlation to the
//!   mechanical fit's (the current noise enters both). Where the two equations' blocks differ,
//!   the shares are added as if independent: Var θ_j += (θ_j at Kt = 1)²·Var Kv +
//!   (∂θ_j/∂γ)²·Var γ. The refusals by [`IdentParams::max_relative_error`] and
//!   [`IdentParams::max_inductance_error`] compare these standard errors with the value.
//!
//! [`Manoeuvre`] is a voltage sequence that excites every parameter, for any motor
//! ([`Manoeuvre::for_motor`]).
//!
//! [`friction::Stribeck`]: crate::friction::Stribeck

pub mod baseline;
mod fit;
mod hac;
mod lsq;
mod manoeuvre;
pub(crate) mod regressor;

pub use manoeuvre::Manoeuvre;

use crate::discretise::Discretisation;
use crate::error::{Error, finite, positive};
use crate::friction::SmoothSign;
use crate::motor::MotorParams;
use crate::observer::lowpass::LowPass;
use crate::real::{Real, c, finite_fast, samples};
use hac::BlockScores;
use lsq::LeastSquares;

/// A change of the held voltage beyond this (V) between two periods is a step: the electrical
/// row of the period on either side of it takes its acceleration from the side away from it.
const STEP: f64 = 0.05;

/// The fewest samples a fit takes after the warm-up.
const MIN_SAMPLES: u32 = 100;

/// Settings of a [`MotorIdentifier`].
///
/// ```
/// use terrain_observer::ident::IdentParams;
/// let p = IdentParams::<f64>::new(1e-3);
/// assert_eq!((p.cutoff, p.reversal_speed, p.low_speed_band), (5.0, 5.0, 5.0));
/// assert!(p.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct IdentParams<T> {
    /// The log's sample time Ts, s.
    pub sample_time: T,
    /// Cut-off G of the Q-filter, rad/s.
    pub cutoff: T,
    /// How G/(s+G) is discretised.
    pub method: Discretisation,
    /// The samples of the first `warm_up` seconds only feed the filters, s.
    pub warm_up: T,
    /// Half-width ε of the Coulomb term's smooth sign, rad/s (it matters only below
    /// `low_speed_band`, where the mechanical rows are left out).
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
    /// L alone is refused if its standard error is above this share of its value (or ρ does
    /// not stand out from twice its standard error).
    pub max_inductance_error: T,
    /// The mechanical equation leaves out each row with a mean speed within ± this among
    /// the periods k−3 to k+2 around it (or a reversal there), rad/s (stiction and the
    /// Stribeck curve live there); a few Stribeck speeds.
    pub low_speed_band: T,
}

impl<T: Real> IdentParams<T> {
    /// The defaults at sample time `sample_time` (s): G = 5 rad/s, Tustin, a warm-up of
    /// 0.5 s (the manoeuvre's rest), ε = 0.5 rad/s, L estimated, a speed range of 20 rad/s, a
    /// reversal beyond ±5 rad/s, a peak acceleration of 20 rad/s², standard errors within
    /// 25 % (L: 10 %), a low-speed band of ±5 rad/s.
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
            max_inductance_error: c(0.1),
            low_speed_band: c(5.0),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming the field (`"friction_epsilon"`,
    /// `"low_speed_band"` and the thresholds may be 0 but not negative: [`Error::Negative`]).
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
        positive(self.max_inductance_error, "max_inductance_error")?;
        crate::error::non_negative(self.low_speed_band, "low_speed_band")?;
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
/// refused = Some(NotExcited { parameter: "inductance", .. }): the log does not resolve L;
///           for a winding faster than Ts/2, motor.inductance (= std_error.inductance) is
///           then the largest L it allows, else the estimate with its standard error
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
/// // a noiseless log: the standard errors are tiny, and L (τe = 5.6 ms) is resolved
/// assert!(fit.std_error.inertia < 1e-3 * fit.motor.inertia);
/// assert_eq!(fit.refused, None);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Identified<T> {
    /// The identified motor (Kt = Kv; L as given when it is not estimated; when it is refused,
    /// the largest L the log allows for a winding faster than Ts/2, else the estimate).
    pub motor: MotorParams<T>,
    /// The standard error of each field, in its unit (0 for a given L).
    pub std_error: MotorParams<T>,
    /// RMS residual of the filtered equations: electrical (V), mechanical (N·m).
    pub residual_rms: [T; 2],
    /// The samples fitted (after the warm-up).
    pub samples: u32,
    /// The parameter the log does not identify while the rest of the fit holds (only L is
    /// refused alone: [`Error::NotExcited`] naming `"inductance"`), or `None`.
    #[cfg_attr(feature = "serde", serde(skip))]
    pub refused: Option<Error>,
}

/// The batch identification of one motor (see the [module docs](self)): take in a log with
/// [`push`](Self::push), then [`fit`](Self::fit). Allocation-free: it keeps two small QR
/// triangles and the moments of up to 32 blocks of each equation, not the log.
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
    sign: SmoothSign<T>,
    /// Q of [i[k], Δ[k], ω̄[k], ω̄[k] − ω̄[k−1] | V̄[k]]
    electrical_filters: [LowPass<T>; 5],
    /// Q of m·[Ts ω̇/Ts, ω, sgn ω | i, Δ, T_load] between the centres of periods k−1 and k
    /// (m = 0 within the low-speed band)
    mechanical_filters: [LowPass<T>; 6],
    electrical: LeastSquares<T, 5>,
    mechanical: LeastSquares<T, 6>,
    electrical_scores: BlockScores<T, 5>,
    mechanical_scores: BlockScores<T, 6>,
    previous: Option<Sample<T>>,
    /// the sample before `previous`, and the voltage of the one before it
    older: Option<Sample<T>>,
    oldest_voltage: T,
    /// the three samples before `older`, newest first
    earlier: [Option<Sample<T>>; 3],
    warm_up: u32,
    seen: u32,
    /// the mechanical rows beyond the low-speed band, after the warm-up
    moving: u32,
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
        // blocks of at least 4/(G·Ts) samples: four times the filter's memory
        let block = samples(c::<T>(4.0) / params.cutoff, params.sample_time).max(1);
        Ok(Self {
            params,
            sign: SmoothSign::new(params.friction_epsilon),
            electrical_filters: [f; 5],
            mechanical_filters: [f; 6],
            electrical: LeastSquares::new(),
            mechanical: LeastSquares::new(),
            electrical_scores: BlockScores::new(block),
            mechanical_scores: BlockScores::new(block),
            previous: None,
            older: None,
            oldest_voltage: T::zero(),
            earlier: [None; 3],
            warm_up: samples(params.warm_up, params.sample_time),
            seen: 0,
            moving: 0,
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

    /// The raw (unfiltered) mechanical row between the centres of periods k−1 and k, taken
    /// when sample k + 2 (`next`) arrives: the samples k−3 (`lag`), k−2, k−1 (`prev`), k (`s`)
    /// and k + 2. The row is kept (m = 1) where the mean speeds of periods k−3 and k + 2 are
    /// beyond the low-speed band on the same side, and those of k−1 and k on that side too:
    /// the band is judged from speeds whose encoder quantisation the row's own speeds do not
    /// share, so keeping a row does not select its errors (judged from ω̄[k−1] and ω̄[k], the
    /// first and last rows of each motion would keep the speeds whose quantisation error
    /// pushes them beyond the band, and J would come out too large by a share that grows with
    /// the count size).
    fn mechanical_row(&self, window: [&Sample<T>; 6]) -> [T; 6] {
        let (half, z) = (c::<T>(0.5), T::zero());
        let [_, before, prev, s, _, _] = window;
        let dw = s.speed - prev.speed;
        let band = self.params.low_speed_band;
        let side = s.speed > z;
        let moving = window
            .iter()
            .all(|x| x.speed.abs() >= band && (x.speed > z) == side && x.speed != z);
        let m = if moving { T::one() } else { z };
        let sign = half * (self.sign.at(s.speed) + self.sign.at(prev.speed));
        let (step, previous_step) = (prev.current - s.current, before.current - prev.current);
        [
            m * dw / self.params.sample_time,
            m * half * (s.speed + prev.speed),
            m * sign,
            m * half * (s.current + prev.current),
            m * half * (step + previous_step),
            m * half * (s.load + prev.load),
        ]
    }

    /// The raw electrical row of period k (samples `older` = k−1 and `prev` = k), taken when
    /// sample `next` = k + 1 arrives: Ts ω̇ of period k is the centred difference of the mean
    /// speeds, or the one-sided difference away from a voltage step (where the acceleration
    /// jumps when the winding is fast).
    fn electrical_row(&self, older: &Sample<T>, prev: &Sample<T>, next: &Sample<T>) -> [T; 5] {
        let step: T = c(STEP);
        let before = (older.voltage - self.oldest_voltage).abs() > step;
        let after = (prev.voltage - older.voltage).abs() > step;
        let dw = match (before, after) {
            (true, false) => next.speed - prev.speed,
            (false, true) => prev.speed - older.speed,
            _ => c::<T>(0.5) * (next.speed - older.speed),
        };
        [
            prev.current,
            older.current - prev.current,
            prev.speed,
            dw,
            older.voltage,
        ]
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
        let rm = match (self.older, self.earlier) {
            (Some(k), [Some(k1), Some(k2), Some(k3)]) => {
                Some(self.mechanical_row([&k3, &k2, &k1, &k, &prev, &sample]))
            }
            _ => None,
        };
        let fm: Option<[T; 6]> =
            rm.map(|r| core::array::from_fn(|j| self.mechanical_filters[j].peek(r[j])));
        let re = self.older.map(|o| self.electrical_row(&o, &prev, &sample));
        let fe: Option<[T; 5]> =
            re.map(|r| core::array::from_fn(|j| self.electrical_filters[j].peek(r[j])));
        let step = prev.current - sample.current;
        let sum = (rm.iter().flatten().chain(fm.iter().flatten()))
            .chain(re.iter().flatten().chain(fe.iter().flatten()))
            .fold(T::zero(), |a, &x| a + x.abs())
            // the sample's own values enter the next rows and their moments squared
            + (step * step + sample.current * sample.current)
            + (sample.speed * sample.speed + sample.voltage * sample.voltage);
        if !finite_fast(sum) {
            return Err(Error::NonFinite { name: "sample" });
        }
        let fitted = self.seen >= self.warm_up;
        let (mut el, mut me) = (self.electrical, self.mechanical);
        let (mut es, mut ms) = (None, None);
        if fitted {
            let ok = fm.is_none_or(|f| {
                ms = self.mechanical_scores.peek(&f);
                me.push(&f) && ms.is_some()
            });
            let ok = ok
                && fe.is_none_or(|f| {
                    es = self.electrical_scores.peek(&f);
                    el.push(&f) && es.is_some()
                });
            if !ok {
                return Err(Error::NonFinite { name: "sample" });
            }
        }
        self.electrical = el;
        self.mechanical = me;
        if let (Some(r), Some(f)) = (rm, fm) {
            for j in 0..6 {
                self.mechanical_filters[j].commit(r[j], f[j]);
            }
        }
        if let (Some(r), Some(f)) = (re, fe) {
            for j in 0..5 {
                self.electrical_filters[j].commit(r[j], f[j]);
            }
        }
        if let (Some(m), Some(r)) = (ms, rm) {
            self.mechanical_scores.commit(m);
            if r[1] != T::zero() {
                self.moving = self.moving.saturating_add(1);
            }
        }
        if let (Some(e), Some(f)) = (es, fe) {
            self.electrical_scores.commit(e);
            let (w, acc) = (f[2], f[3] / self.params.sample_time);
            let (lo, hi) = self.speed_range;
            self.speed_range = if el.rows() == 1 {
                (w, w)
            } else {
                (lo.min(w), hi.max(w))
            };
            self.peak_acceleration = self.peak_acceleration.max(acc.abs());
        }
        self.seen = self.seen.saturating_add(1);
        if let Some(o) = self.older {
            self.oldest_voltage = o.voltage;
        }
        self.earlier = [self.older, self.earlier[0], self.earlier[1]];
        self.older = Some(prev);
        self.previous = Some(sample);
        Ok(())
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
            // four times the data: about half the standard error (each estimated from the
            // scores of a dozen to two dozen blocks)
            assert!(b < 0.8 * a && b > 0.3 * a, "{name}: {a:e} then {b:e}");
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

    /// A motor of winding time constant `tau_e` (s) and mechanical one 50 ms, small as the
    /// study's classes, through its own manoeuvre with `sigma` A of current noise.
    fn winding(tau_e: f64, sigma: f64) -> (MotorParams<f64>, Result<Identified<f64>, Error>) {
        let (r, kv) = (8.0, 0.01);
        let mut truth = MotorParams {
            resistance: r,
            inductance: tau_e * r,
            back_emf_constant: kv,
            torque_constant: kv,
            viscous_friction: 1.7e-7,
            coulomb_friction: 3e-4,
            inertia: 1.0,
        };
        truth.inertia = 0.05 * (truth.viscous_friction + kv * kv / r);
        let man = Manoeuvre::for_motor(&truth, 12.0, 1000.0, 1.0, 1e-3).unwrap();
        let v: Vec<f64> = man.voltages().collect();
        let samples = log(truth, v, 0.0, noise(sigma));
        (truth, identify(IdentParams::new(1e-3), samples))
    }

    #[test]
    fn a_winding_faster_than_the_sample_time_keeps_r_kv_and_j_and_refuses_l_alone() {
        // τe = 0.03 ms and 5 mA of noise: the samples at 1 kHz hold too faint a trace of L
        let (truth, fit) = winding(0.03e-3, 0.005);
        let fit = fit.unwrap();
        for (name, a, b, tol) in [
            ("R", fit.motor.resistance, truth.resistance, 1e-2),
            (
                "Kv",
                fit.motor.back_emf_constant,
                truth.back_emf_constant,
                1e-2,
            ),
            ("J", fit.motor.inertia, truth.inertia, 3e-2),
            ("B", fit.motor.viscous_friction, truth.viscous_friction, 0.1),
            ("C", fit.motor.coulomb_friction, truth.coulomb_friction, 0.1),
        ] {
            assert!(relative(a, b) < tol, "{name}: {a:e} against {b:e}");
        }
        assert!(matches!(
            fit.refused,
            Some(Error::NotExcited {
                parameter: "inductance",
                ..
            })
        ));
        // the reported L is a bound above the truth
        assert!(fit.motor.inductance >= truth.inductance);
        // without noise too, and R and J then hold to a few parts in ten thousand
        let (truth, fit) = winding(0.03e-3, 0.0);
        let fit = fit.unwrap();
        assert!(fit.refused.is_some());
        assert!(relative(fit.motor.resistance, truth.resistance) < 3e-4);
        assert!(relative(fit.motor.inertia, truth.inertia) < 3e-4);
        // τe = 0.8 ms: L is resolved from the current's response within the period
        let (truth, fit) = winding(0.8e-3, 0.005);
        let fit = fit.unwrap();
        assert_eq!(fit.refused, None);
        let e = relative(fit.motor.inductance, truth.inductance);
        let se = fit.std_error.inductance / truth.inductance;
        assert!(e < 0.2 && e < 3.0 * se, "{e} {se}");
        assert!(relative(fit.motor.resistance, truth.resistance) < 1e-3);
    }

    #[test]
    fn a_mechanical_row_is_kept_only_where_its_neighbours_are_beyond_the_band() {
        let id = MotorIdentifier::new(IdentParams::<f64>::new(1e-3)).unwrap();
        let at = |speed: f64| Sample {
            voltage: 1.0,
            current: 0.1,
            speed,
            load: 0.0,
        };
        let kept = |speeds: [f64; 6]| {
            let w = speeds.map(at);
            let row = id.mechanical_row([&w[0], &w[1], &w[2], &w[3], &w[4], &w[5]]);
            row[1] != 0.0
        };
        assert!(kept([6.0, 7.0, 8.0, 9.0, 10.0, 11.0]));
        assert!(kept([-6.0, -7.0, -8.0, -9.0, -10.0, -11.0]));
        // the row's own speeds (k − 1 and k) beyond the band, but period k − 3 inside it:
        // the first row of a motion is not kept on the strength of its own quantisation
        assert!(!kept([4.9, 5.5, 6.0, 6.5, 7.0, 7.5]));
        // nor the last one before the band (period k + 2 inside it)
        assert!(!kept([9.0, 8.0, 7.0, 6.0, 5.5, 4.9]));
        // nor one with a reversal in its window
        assert!(!kept([-6.0, 7.0, 8.0, 9.0, 10.0, 11.0]));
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
        // starting at the steady speed of +9 V
        let m = truth;
        let start = (m.torque_constant * 9.0 - m.resistance * m.coulomb_friction)
            / (m.resistance * m.viscous_friction + m.torque_constant * m.back_emf_constant);
        let e = identify(IdentParams::new(1e-3), log(truth, v, start, |_| 0.0)).unwrap_err();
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
