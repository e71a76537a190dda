//! Sensor-fault detection from the signals a drive controller already has, and the fall-back
//! to plain speed control.
//!
//! ```text
//! electrical consistency:  ω_emf = (V[k−1] − R_n i) / Kv_n        (the motor's own equation, L di/dt
//!                          r = LPF(ω_emf − ω_encoder)              neglected; LPF G_r/(s+G_r), ZOH)
//!                          inconsistent ⇔ |r| > r_max + ρ|ω|        (a stuck or count-dropping encoder,
//!                                                                   a current offset or gain error, a
//!                                                                   supply that sags below the command)
//! plausibility:            implausible ⇔ |T̂_roll| > T_max           (no ground can push that hard)
//! fall-back:               while any wheel is inconsistent or implausible, and for `hold_time` after,
//!                          the correction is withheld: plain speed control
//! ```
//!
//! R_n and Kv_n are the nominal motors' (one [`MotorParams`] per wheel); the limits are
//! [`FaultParams`]. A limit of 0 switches that check off. The part ρ|ω| of the residual's
//! limit (`speed_residual_fraction`, 0 by default) grows with the encoder speed: a nominal Kv
//! off by ε, or a driver's gain off by ε, leaves a residual of about ε|ω|, which a fixed r_max
//! takes for a sensor fault at speed. The robust mode sets ρ = 0.05
//! ([`DriveParams::robust`](crate::DriveParams::robust)): its learned baselines take in the
//! constant biases (a current offset among them) that the wider limit no longer catches.

use crate::discretise::Discretisation;
use crate::error::{Error, finite, non_negative, positive};
use crate::motor::MotorParams;
use crate::observer::lowpass::{LowPass, LowPassState};
use crate::real::{Real, finite_fast, samples};
use crate::step::TwoPhase;

/// The limits of the fault checks (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FaultParams<T> {
    /// Largest filtered speed residual r_max, rad/s (`None`: no consistency check).
    pub speed_residual_limit: Option<T>,
    /// The part ρ of the encoder speed |ω| added to r_max (≥ 0, dimensionless).
    pub speed_residual_fraction: T,
    /// Cut-off G_r of the residual's low-pass, rad/s.
    pub residual_cutoff: T,
    /// Largest plausible rolling torque T_max, N·m (`None`: no plausibility check).
    pub torque_limit: Option<T>,
    /// How long the fall-back lasts after the last faulty sample, s.
    pub hold_time: T,
}

impl<T: Real> FaultParams<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`], [`Error::Negative`] or [`Error::NonPositive`] naming the field.
    pub fn validate(&self) -> Result<(), Error> {
        if let Some(r) = self.speed_residual_limit {
            positive(r, "speed_residual_limit")?;
        }
        non_negative(self.speed_residual_fraction, "speed_residual_fraction")?;
        positive(self.residual_cutoff, "residual_cutoff")?;
        if let Some(t) = self.torque_limit {
            positive(t, "torque_limit")?;
        }
        non_negative(self.hold_time, "hold_time")?;
        Ok(())
    }
}

/// One control period's signals of both wheels, (left, right).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultSample<T> {
    /// The measured armature currents i, A.
    pub current: [T; 2],
    /// The encoder speeds ω, rad/s.
    pub speed: [T; 2],
    /// The rolling-torque estimates T̂, N·m.
    pub torque: [T; 2],
    /// The voltages applied over the last period V[k−1], V.
    pub voltage: [T; 2],
}

/// What the fault detection saw in one control period, (left, right).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultStatus<T> {
    /// The unfiltered residuals ω_emf − ω, rad/s.
    pub raw_residual: [T; 2],
    /// The filtered residuals r, rad/s.
    pub residual: [T; 2],
    /// |r| > r_max.
    pub inconsistent: [bool; 2],
    /// |T̂| > T_max.
    pub implausible: [bool; 2],
    /// A fault in this sample (any wheel inconsistent or implausible).
    pub detected: bool,
    /// The correction is withheld this period (a fault now or within `hold_time`).
    pub fallback: bool,
}

/// The running state of a [`FaultDetector`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FaultState<T> {
    /// The residual filters, (left, right).
    pub residual_filters: [LowPassState<T>; 2],
    /// Samples of fall-back left after the last fault.
    pub hold_left: u32,
}

/// The fault detector of a two-wheel drive (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{FaultDetector, FaultParams, FaultSample, MotorParams};
/// let motors = [MotorParams::<f64>::platform_motor_1(), MotorParams::platform_motor_2()];
/// let p = FaultParams { speed_residual_limit: Some(6.0), speed_residual_fraction: 0.0, residual_cutoff: 5.0, torque_limit: Some(0.1), hold_time: 0.5 };
/// let mut faults = FaultDetector::new(p, &motors, 1e-3)?;
/// // 6 V applied, no current, encoder reads 0: the EMF says 50 rad/s, the encoder 0
/// let s = FaultSample { voltage: [6.0, 0.0], ..Default::default() };
/// let mut out = faults.step(&s)?;
/// approx::assert_relative_eq!(out.raw_residual[0], 6.0 / 0.1196, max_relative = 1e-12);
/// for _ in 0..100 { out = faults.step(&s)?; }
/// assert!(out.inconsistent[0] && !out.inconsistent[1] && out.fallback);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultDetector<T> {
    params: FaultParams<T>,
    resistance: [T; 2],
    /// 1/Kv_n of each motor (no division on the hot path)
    inv_back_emf: [T; 2],
    filters: [LowPass<T>; 2],
    hold_samples: u32,
    hold: u32,
}

impl<T: Real> FaultDetector<T> {
    /// Validates `params` and the nominal `motors` (left, right) at `sample_time` (s); no
    /// fault held.
    ///
    /// # Errors
    /// See [`FaultParams::validate`] and [`MotorParams::validate`]; [`Error::NonPositive`] or
    /// [`Error::NonFinite`] naming `"sample_time"`.
    pub fn new(
        params: FaultParams<T>,
        motors: &[MotorParams<T>; 2],
        sample_time: T,
    ) -> Result<Self, Error> {
        params.validate()?;
        for m in motors {
            m.validate()?;
        }
        let filter = LowPass::new(
            params.residual_cutoff,
            sample_time,
            Discretisation::ZeroOrderHold,
        )
        .map_err(|e| e.renamed("cutoff", "residual_cutoff"))?;
        let inv_back_emf =
            |m: &MotorParams<T>| finite(T::one() / m.back_emf_constant, "back_emf_constant");
        Ok(Self {
            params,
            resistance: [motors[0].resistance, motors[1].resistance],
            inv_back_emf: [inv_back_emf(&motors[0])?, inv_back_emf(&motors[1])?],
            filters: [filter, filter],
            hold_samples: samples(params.hold_time, sample_time),
            hold: 0,
        })
    }

    /// Checks one period.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"sample"` if a signal is not finite (or a residual
    /// overflows); the state is then unchanged.
    pub fn step(&mut self, sample: &FaultSample<T>) -> Result<FaultStatus<T>, Error> {
        TwoPhase::step(self, sample)
    }

    /// The step's arithmetic without the check; valid to commit only if the residuals are
    /// finite.
    #[inline(always)]
    pub(crate) fn compute(&self, sample: &FaultSample<T>) -> FaultStatus<T> {
        let p = &self.params;
        let mut out = FaultStatus {
            raw_residual: [T::zero(); 2],
            residual: [T::zero(); 2],
            inconsistent: [false; 2],
            implausible: [false; 2],
            detected: false,
            fallback: false,
        };
        for k in 0..2 {
            let emf_speed =
                (sample.voltage[k] - self.resistance[k] * sample.current[k]) * self.inv_back_emf[k];
            out.raw_residual[k] = emf_speed - sample.speed[k];
            out.residual[k] = self.filters[k].peek(out.raw_residual[k]);
            out.inconsistent[k] = match p.speed_residual_limit {
                Some(r) => {
                    out.residual[k].abs() > r + p.speed_residual_fraction * sample.speed[k].abs()
                }
                None => false,
            };
            out.implausible[k] = match p.torque_limit {
                Some(t) => sample.torque[k].abs() > t,
                None => false,
            };
        }
        out.detected =
            out.inconsistent[0] || out.inconsistent[1] || out.implausible[0] || out.implausible[1];
        out.fallback = out.detected || self.hold > 0;
        out
    }

    /// Takes in a period whose status came from [`compute`](Self::compute) and was checked.
    #[inline(always)]
    pub(crate) fn commit(&mut self, out: &FaultStatus<T>) {
        for k in 0..2 {
            self.filters[k].commit(out.raw_residual[k], out.residual[k]);
        }
        self.hold = if out.detected {
            self.hold_samples
        } else {
            self.hold.saturating_sub(1)
        };
    }

    /// No fault held, residuals back to zero.
    pub fn reset(&mut self) {
        self.filters.iter_mut().for_each(LowPass::reset);
        self.hold = 0;
    }

    /// The running state.
    pub fn state(&self) -> FaultState<T> {
        FaultState {
            residual_filters: [self.filters[0].state(), self.filters[1].state()],
            hold_left: self.hold,
        }
    }

    /// The limits.
    pub fn params(&self) -> &FaultParams<T> {
        &self.params
    }
}

/// The detector's [`step`](FaultDetector::step) in [`TwoPhase`] form: input the
/// [`FaultSample`], evaluation and output the [`FaultStatus`].
///
/// ```text
/// r_k = LPF((V_k − R i_k)/Kv − ω_k);   check: (r_L + r_R) + (T̂_L + T̂_R) finite
/// ```
///
/// ```
/// use terrain_observer::{Error, FaultDetector, FaultParams, FaultSample, MotorParams, TwoPhase};
/// let m = MotorParams::<f64>::platform_motor_1();
/// let p = FaultParams { speed_residual_limit: Some(6.0), speed_residual_fraction: 0.0, residual_cutoff: 5.0, torque_limit: Some(0.1), hold_time: 0.5 };
/// let det = FaultDetector::new(p, &[m, m], 1e-3)?;
/// let bad = FaultSample { speed: [f64::NAN, 0.0], ..Default::default() };
/// assert_eq!(det.check(&bad, &det.compute(&bad)), Err(Error::NonFinite { name: "sample" }));
/// // at rest with no voltage: no residual, nothing detected
/// assert!(!det.compute(&FaultSample::default()).detected);
/// # Ok::<(), Error>(())
/// ```
impl<T: Real> TwoPhase for FaultDetector<T> {
    type Input = FaultSample<T>;
    type Eval = FaultStatus<T>;
    type Output = FaultStatus<T>;
    type State = FaultState<T>;

    #[inline(always)]
    fn compute(&self, sample: &FaultSample<T>) -> FaultStatus<T> {
        FaultDetector::compute(self, sample)
    }

    #[inline(always)]
    fn check(&self, sample: &FaultSample<T>, out: &FaultStatus<T>) -> Result<(), Error> {
        let check = (out.residual[0] + out.residual[1]) + (sample.torque[0] + sample.torque[1]);
        if finite_fast(check) {
            Ok(())
        } else {
            Err(Error::NonFinite { name: "sample" })
        }
    }

    #[inline(always)]
    fn commit(&mut self, out: &FaultStatus<T>) {
        FaultDetector::commit(self, out);
    }

    #[inline(always)]
    fn output(out: &FaultStatus<T>) -> FaultStatus<T> {
        *out
    }

    fn state(&self) -> FaultState<T> {
        FaultDetector::state(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn detector(hold_time: f64) -> FaultDetector<f64> {
        let motors = [
            MotorParams::platform_motor_1(),
            MotorParams::platform_motor_2(),
        ];
        let p = FaultParams {
            speed_residual_limit: Some(6.0),
            speed_residual_fraction: 0.0,
            residual_cutoff: 5.0,
            torque_limit: Some(0.1),
            hold_time,
        };
        FaultDetector::new(p, &motors, 1e-3).unwrap()
    }

    #[test]
    fn a_consistent_motor_raises_nothing() {
        let mut d = detector(0.5);
        let m = MotorParams::<f64>::platform_motor_1();
        // the electrical equation in steady state: V = R i + Kv ω
        let (i, w) = (0.3, 50.0);
        let v = m.resistance * i + m.back_emf_constant * w;
        for _ in 0..2000 {
            let out = d
                .step(&FaultSample {
                    current: [i, 0.0],
                    speed: [w, 0.0],
                    torque: [0.02, 0.0],
                    voltage: [v, 0.0],
                })
                .unwrap();
            assert!(out.raw_residual[0].abs() < 1e-12);
            assert!(!out.detected && !out.fallback);
        }
    }

    #[test]
    fn the_residual_limit_grows_by_its_fraction_of_the_speed() {
        let m = MotorParams::<f64>::platform_motor_1();
        // Kv 9 % low at 100 rad/s: a steady residual of 9 rad/s, above r_max = 6 but below
        // r_max + 0.05·100 = 11
        let (i, w) = (0.3, 100.0);
        let v = m.resistance * i + m.back_emf_constant * (w + 9.0);
        let run = |fraction: f64| {
            let mut d = detector(0.5);
            d.params.speed_residual_fraction = fraction;
            let sample = FaultSample {
                current: [i, 0.0],
                speed: [w, 0.0],
                torque: [0.02, 0.0],
                voltage: [v, 0.0],
            };
            let mut out = d.step(&sample).unwrap();
            for _ in 0..2000 {
                out = d.step(&sample).unwrap();
            }
            approx::assert_relative_eq!(out.residual[0], 9.0, max_relative = 1e-3);
            out.inconsistent[0]
        };
        assert!(run(0.0));
        assert!(!run(0.05));
        // a stuck encoder still reads inconsistent: its own speed is 0
        let mut d = detector(0.5);
        d.params.speed_residual_fraction = 0.05;
        let stuck = FaultSample {
            current: [i, 0.0],
            speed: [0.0, 0.0],
            torque: [0.02, 0.0],
            voltage: [m.resistance * i + m.back_emf_constant * w, 0.0],
        };
        let mut out = d.step(&stuck).unwrap();
        for _ in 0..2000 {
            out = d.step(&stuck).unwrap();
        }
        assert!(out.inconsistent[0]);
    }

    #[test]
    fn a_negative_speed_residual_fraction_is_refused_by_name() {
        let p = FaultParams {
            speed_residual_fraction: -0.01,
            ..crate::DriveParams::<f64>::platform().fault
        };
        assert_eq!(
            p.validate(),
            Err(Error::Negative {
                name: "speed_residual_fraction"
            })
        );
    }

    #[test]
    fn the_fall_back_is_held_for_the_hold_time_after_the_last_fault() {
        let mut d = detector(0.05);
        let faulty = FaultSample {
            torque: [0.5, 0.0],
            ..FaultSample::default()
        };
        assert!(d.step(&faulty).unwrap().implausible[0]);
        let mut held = 0;
        while d.step(&FaultSample::default()).unwrap().fallback {
            held += 1;
            assert!(held < 1000);
        }
        assert_eq!(held, 50);
    }

    #[test]
    fn bad_limits_are_named() {
        let motors = [MotorParams::<f64>::platform_motor_1(); 2];
        let p = FaultParams {
            speed_residual_limit: Some(-1.0),
            speed_residual_fraction: 0.0,
            residual_cutoff: 5.0,
            torque_limit: Some(0.1),
            hold_time: 0.5,
        };
        assert_eq!(
            FaultDetector::new(p, &motors, 1e-3),
            Err(Error::NonPositive {
                name: "speed_residual_limit"
            })
        );
        // a limit of 0 is not "off" (that is None): every residual would be a fault
        let zero = FaultParams {
            torque_limit: Some(0.0),
            speed_residual_limit: None,
            ..p
        };
        assert_eq!(
            FaultDetector::new(zero, &motors, 1e-3),
            Err(Error::NonPositive {
                name: "torque_limit"
            })
        );
        let p = FaultParams {
            speed_residual_limit: Some(1.0),
            residual_cutoff: 0.0,
            ..p
        };
        assert_eq!(
            FaultDetector::new(p, &motors, 1e-3),
            Err(Error::NonPositive {
                name: "residual_cutoff"
            })
        );
        // too small for the filter at this sample time: named as the detector's field
        let p = FaultParams {
            residual_cutoff: 1e-300,
            ..p
        };
        assert!(matches!(
            FaultDetector::new(p, &motors, 1e-3),
            Err(Error::OutOfRange {
                name: "residual_cutoff",
                ..
            })
        ));
    }
}
