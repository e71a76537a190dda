//! The paper's overall controller (section 2.7, Fig. 6): per wheel a rolling torque observer,
//! a terrain estimator and a PI speed loop, and between the wheels the torque-difference
//! controller that takes speed off both references.
//!
//! ```text
//! path → wheel references (motor rad/s):  ω_L* = n (v* − L ψ̇*) / r,   ω_R* = n (v* + L ψ̇*) / r
//!     v*: forward speed (m/s), ψ̇*: yaw rate (rad/s, counter-clockwise positive),
//!     L: half track (m), r: wheel radius (m), n: gear ratio
//! T̂_L, T̂_R = RTOB(i_L, ω_L), RTOB(i_R, ω_R)
//! (u, Δω_L, Δω_R) = TorqueDiffController(T̂_L, T̂_R)
//! k = |v*|·n/r / ω₀  (speed scheduling, optional; k = 1 without)
//! ω_L,ref = ω_L* − sgn(ω_L*)·min(k·Δω_L, |ω_L*|)     (a reduction slows, never reverses)
//! V_L = PI_L(ω_L,ref, ω_L, T̂_L),  likewise for the right wheel
//! ```
//!
//! The correction can be switched off at run time ([`DriveController::set_correction`]): the
//! observers, estimators and torque controller keep running (so switching it on is
//! bumpless), but the references are passed through unchanged. That is the paper's
//! "without algorithm" run with the same code.
//!
//! A step is all or nothing: if any part refuses the sample (a non-finite current, speed or
//! reference), no state changes and the error names the input.

use crate::Error;
use crate::dob::{ObserverOutput, ObserverParams};
use crate::lowpass::LowPass;
use crate::real::{Real, clamp, finite_fast, non_negative, positive, samples};
use crate::rtob::{Friction, RollingTorqueObserver};
use crate::speed::{SpeedController, SpeedOutput, SpeedParams};
use crate::terrain::{TerrainEstimator, TerrainOutput, TerrainParams};
use crate::torque_diff::{TorqueDiffController, TorqueDiffOutput, TorqueDiffParams};

/// One wheel's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WheelParams<T> {
    /// The rolling torque observer's nominal motor and filter.
    pub observer: ObserverParams<T>,
    /// The friction it removes.
    pub friction: Friction<T>,
    /// The PI speed loop.
    pub speed: SpeedParams<T>,
}

/// Settings of a [`DriveController`].
///
/// The wheel radius and gear ratio of the kinematics are those of `terrain`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DriveParams<T> {
    /// Half the distance between the wheels L, m.
    pub half_track: T,
    /// The left wheel.
    pub left: WheelParams<T>,
    /// The right wheel.
    pub right: WheelParams<T>,
    /// Terrain estimation (the same thresholds on both wheels; also r and n).
    pub terrain: TerrainParams<T>,
    /// The torque-difference controller.
    pub torque: TorqueDiffParams<T>,
    /// Speed scheduling of the correction: the motor speed ω₀ (rad/s) at which the torque
    /// controller's gains were tuned, or 0 for none (the paper). The reductions are scaled
    /// by |v*|·n/r / ω₀, because the speed difference that cancels a slip s is s·ω: a fixed
    /// gain tuned at one speed over-corrects below it and under-corrects above it.
    pub correction_reference_speed: T,
    /// Sensor-fault detection and the fall-back to plain speed control.
    pub fault: FaultParams<T>,
}

/// Sensor-fault detection from the signals the controller already has.
///
/// ```text
/// electrical consistency:  ω_emf = (V[k−1] − R_n i) / Kv_n        (the motor's own equation, L di/dt
///                          r = LPF(ω_emf − ω_encoder)              neglected; LPF cut-off G_r)
///                          inconsistent ⇔ |r| > r_max               (a stuck or count-dropping encoder,
///                                                                   a current offset or gain error, a
///                                                                   supply that sags below the command)
/// plausibility:            implausible ⇔ |T̂_roll| > T_max           (no ground can push that hard)
/// fall-back:               while any wheel is inconsistent or implausible, and for `hold_time` after,
///                          the references pass through unchanged: plain speed control
/// ```
///
/// A limit of 0 switches that check off.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct FaultParams<T> {
    /// Nominal armature resistance R_n of the (left, right) motor, Ω.
    pub resistance: [T; 2],
    /// Nominal back-EMF constant Kv_n of the (left, right) motor, V/(rad/s).
    pub back_emf_constant: [T; 2],
    /// Largest filtered speed residual r_max, rad/s (0: no consistency check).
    pub speed_residual_limit: T,
    /// Cut-off G_r of the residual's low-pass, rad/s.
    pub residual_cutoff: T,
    /// Largest plausible rolling torque T_max, N·m (0: no plausibility check).
    pub torque_limit: T,
    /// How long the fall-back lasts after the last faulty sample, s.
    pub hold_time: T,
}

/// What the fault detection saw in one control period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FaultStatus<T> {
    /// The filtered speed residuals r (left, right), rad/s.
    pub residual: [T; 2],
    /// |r| > r_max (left, right).
    pub inconsistent: [bool; 2],
    /// |T̂| > T_max (left, right).
    pub implausible: [bool; 2],
    /// The correction was withheld this period (a fault now or within `hold_time`).
    pub fallback: bool,
}

/// One control period's measurements and path reference.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DriveInput<T> {
    /// Forward speed reference v*, m/s.
    pub speed_reference: T,
    /// Yaw-rate reference ψ̇*, rad/s (0 for a straight line).
    pub yaw_rate_reference: T,
    /// Left armature current, A.
    pub left_current: T,
    /// Right armature current, A.
    pub right_current: T,
    /// Left motor speed (encoder), rad/s.
    pub left_speed: T,
    /// Right motor speed (encoder), rad/s.
    pub right_speed: T,
    /// The measured supply (battery) voltage, V, or 0 if unknown. When given, the voltages
    /// are limited to ±it as well as to the speed loops' limits, so a sagging supply is
    /// neither wound up by the integrators nor taken for a sensor fault.
    pub supply_voltage: T,
}

/// One wheel's signals in a [`DriveOutput`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelOutput<T> {
    /// The path's reference for this wheel ω*, motor rad/s.
    pub base_reference: T,
    /// The reference the speed loop followed, after the reduction, rad/s.
    pub reference: T,
    /// The rolling torque observer's terms (`observer.torque` is T̂).
    pub observer: ObserverOutput<T>,
    /// The terrain estimate.
    pub terrain: TerrainOutput<T>,
    /// The speed loop's terms (`speed.voltage` is the voltage to apply).
    pub speed: SpeedOutput<T>,
}

/// Everything one [`DriveController::step`] computed, for control and logging.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveOutput<T> {
    /// The left wheel.
    pub left: WheelOutput<T>,
    /// The right wheel.
    pub right: WheelOutput<T>,
    /// The torque-difference controller's terms (computed even when the correction is off).
    pub torque: TorqueDiffOutput<T>,
    /// Whether the reductions were applied (the correction is on and no fault holds it back).
    pub correction_enabled: bool,
    /// The fault detection's signals.
    pub faults: FaultStatus<T>,
}

impl<T> DriveOutput<T> {
    /// The voltages to apply, (left, right), V.
    pub fn voltages(&self) -> (T, T)
    where
        T: Copy,
    {
        (self.left.speed.voltage, self.right.speed.voltage)
    }
}

/// The Fig. 6 drive controller (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{DriveController, DriveInput, DriveParams};
/// let mut drive = DriveController::new(DriveParams::<f64>::platform_default())?;
/// // starting from rest: no torque difference yet
/// let input = DriveInput { speed_reference: 0.2, ..Default::default() };
/// let out = drive.step(&input)?;
/// // the reference n·v/r = 10 · 0.2 / 0.05 = 40 rad/s passes unchanged
/// assert_eq!(out.left.reference, 40.0);
/// assert_eq!(out.right.reference, 40.0);
/// assert!(out.left.speed.voltage > 0.0);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveController<T> {
    params: DriveParams<T>,
    wheel_speed_gain: T,
    observers: [RollingTorqueObserver<T>; 2],
    terrain: [TerrainEstimator<T>; 2],
    speed: [SpeedController<T>; 2],
    torque: TorqueDiffController<T>,
    correction: bool,
    inv_reference_speed: T,
    residual_filters: [LowPass<T>; 2],
    /// 1/Kv_n of each motor, for the consistency check (no division on the hot path)
    inv_back_emf: [T; 2],
    last_voltage: [T; 2],
    hold_samples: u32,
    hold: u32,
    difference_offset: T,
    calibration: Option<(T, u32)>,
}

impl<T: Real> DriveController<T> {
    /// Validates every part and starts at rest with the correction on.
    ///
    /// # Errors
    /// The error of the first part that refuses its settings; [`Error::OutOfRange`] naming
    /// `"sample_time"` if the parts do not share one sample time.
    pub fn new(params: DriveParams<T>) -> Result<Self, Error> {
        positive(params.half_track, "half_track")?;
        let ts = params.torque.sample_time;
        let same = [
            params.left.observer.sample_time,
            params.right.observer.sample_time,
            params.left.speed.sample_time,
            params.right.speed.sample_time,
            params.terrain.sample_time,
        ];
        if same.iter().any(|&t| t != ts) {
            return Err(Error::OutOfRange {
                name: "sample_time",
                expected: "the same in every part",
            });
        }
        let terrain = TerrainEstimator::new(params.terrain)?;
        let f = &params.fault;
        for k in 0..2 {
            positive(f.resistance[k], "fault.resistance")?;
            positive(f.back_emf_constant[k], "fault.back_emf_constant")?;
        }
        non_negative(f.speed_residual_limit, "fault.speed_residual_limit")?;
        non_negative(f.torque_limit, "fault.torque_limit")?;
        let hold_time = non_negative(f.hold_time, "fault.hold_time")?;
        let residual = LowPass::new(f.residual_cutoff, ts, crate::Discretisation::ZeroOrderHold)?;
        Ok(Self {
            params,
            wheel_speed_gain: params.terrain.gear_ratio / params.terrain.wheel_radius,
            observers: [
                RollingTorqueObserver::new(params.left.observer, params.left.friction)?,
                RollingTorqueObserver::new(params.right.observer, params.right.friction)?,
            ],
            terrain: [terrain, terrain],
            speed: [
                SpeedController::new(params.left.speed)?,
                SpeedController::new(params.right.speed)?,
            ],
            torque: TorqueDiffController::new(params.torque)?,
            correction: true,
            inv_reference_speed: if non_negative(
                params.correction_reference_speed,
                "correction_reference_speed",
            )? > T::zero()
            {
                T::one() / params.correction_reference_speed
            } else {
                T::zero()
            },
            residual_filters: [residual, residual],
            inv_back_emf: [
                T::one() / f.back_emf_constant[0],
                T::one() / f.back_emf_constant[1],
            ],
            last_voltage: [T::zero(); 2],
            hold_samples: samples(hold_time, ts),
            hold: 0,
            difference_offset: T::zero(),
            calibration: None,
        })
    }

    /// One control period.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming the input (`"left_current"`, `"right_speed"`,
    /// `"speed_reference"`, …) or the overflowing quantity; no state changes.
    #[inline(always)]
    pub fn step(&mut self, input: &DriveInput<T>) -> Result<DriveOutput<T>, Error> {
        let [obs_l, obs_r] = &self.observers;
        let ol = obs_l.compute(input.left_current, input.left_speed);
        let or = obs_r.compute(input.right_current, input.right_speed);
        // the torque difference measured on uniform ground (calibration) is not terrain
        let half = self.difference_offset * nalgebra::convert::<f64, T>(0.5);
        let torque = self.torque.compute(ol.torque - half, or.torque + half);

        let v = input.speed_reference * self.wheel_speed_gain;
        let turn = input.yaw_rate_reference * self.params.half_track * self.wheel_speed_gain;
        let (base_l, base_r) = (v - turn, v + turn);
        // fault detection: the motors' electrical equation against the encoders, and the
        // plausibility of the estimates
        let f = &self.params.fault;
        let mut faults = FaultStatus {
            residual: [T::zero(); 2],
            inconsistent: [false; 2],
            implausible: [false; 2],
            fallback: false,
        };
        let mut residual_u = [T::zero(); 2];
        for (k, (current, speed, estimate)) in [
            (input.left_current, input.left_speed, ol.torque),
            (input.right_current, input.right_speed, or.torque),
        ]
        .into_iter()
        .enumerate()
        {
            let emf_speed =
                (self.last_voltage[k] - f.resistance[k] * current) * self.inv_back_emf[k];
            residual_u[k] = emf_speed - speed;
            faults.residual[k] = self.residual_filters[k].peek(residual_u[k]);
            faults.inconsistent[k] = f.speed_residual_limit > T::zero()
                && faults.residual[k].abs() > f.speed_residual_limit;
            faults.implausible[k] = f.torque_limit > T::zero() && estimate.abs() > f.torque_limit;
        }
        let fault_now = faults.inconsistent[0]
            || faults.inconsistent[1]
            || faults.implausible[0]
            || faults.implausible[1];
        faults.fallback = fault_now || self.hold > 0;
        let apply = self.correction && !faults.fallback && self.calibration.is_none();

        let (ref_l, ref_r) = if apply {
            let k = if self.inv_reference_speed > T::zero() {
                v.abs() * self.inv_reference_speed
            } else {
                T::one()
            };
            (
                reduce(base_l, k * torque.left_reduction),
                reduce(base_r, k * torque.right_reduction),
            )
        } else {
            (base_l, base_r)
        };
        let [pi_l, pi_r] = &self.speed;
        let (sl, sr) = if input.supply_voltage > T::zero() {
            let vs = input.supply_voltage;
            let within = |pi: &SpeedController<T>, r: T, w: T, t: T| {
                let sp = pi.params();
                let (lo, hi) = (
                    clamp(-vs, sp.voltage_min, sp.voltage_max),
                    clamp(vs, sp.voltage_min, sp.voltage_max),
                );
                pi.compute_within(r, w, t, lo, hi)
            };
            (
                within(pi_l, ref_l, input.left_speed, ol.torque),
                within(pi_r, ref_r, input.right_speed, or.torque),
            )
        } else {
            (
                pi_l.compute(ref_l, input.left_speed, ol.torque),
                pi_r.compute(ref_r, input.right_speed, or.torque),
            )
        };

        // One test for the whole period: every input reaches one of these terms (currents and
        // speeds through the torques, the references through the base speeds), and every
        // state to commit is finite when they are. A sum that overflows refuses too.
        let check = (ol.torque + or.torque)
            + (torque.derivative + (base_l + base_r))
            + ((sl.error + sl.feedforward) + (sr.error + sr.feedforward))
            + (faults.residual[0] + faults.residual[1])
            + input.supply_voltage;
        if !finite_fast(check) {
            return Err(self.refusal(input));
        }
        self.observers[0].commit(&ol);
        self.observers[1].commit(&or);
        self.torque.commit(&torque);
        self.speed[0].commit(&sl);
        self.speed[1].commit(&sr);
        for ((filter, u), y) in self
            .residual_filters
            .iter_mut()
            .zip(residual_u)
            .zip(faults.residual)
        {
            filter.commit(u, y);
        }
        self.last_voltage = [sl.voltage, sr.voltage];
        if let Some((sum, n)) = &mut self.calibration {
            *sum += ol.torque - or.torque;
            *n = n.saturating_add(1);
        }
        self.hold = if fault_now {
            self.hold_samples
        } else {
            self.hold.saturating_sub(1)
        };
        let tl = self.terrain[0].update(ol.torque, input.left_speed);
        let tr = self.terrain[1].update(or.torque, input.right_speed);

        Ok(DriveOutput {
            left: WheelOutput {
                base_reference: base_l,
                reference: ref_l,
                observer: ol,
                terrain: tl,
                speed: sl,
            },
            right: WheelOutput {
                base_reference: base_r,
                reference: ref_r,
                observer: or,
                terrain: tr,
                speed: sr,
            },
            torque,
            correction_enabled: apply,
            faults,
        })
    }

    /// Names the first non-finite input, or the quantity that overflowed.
    #[cold]
    fn refusal(&self, input: &DriveInput<T>) -> Error {
        let named = [
            (input.left_current, "left_current"),
            (input.right_current, "right_current"),
            (input.left_speed, "left_speed"),
            (input.right_speed, "right_speed"),
            (input.speed_reference, "speed_reference"),
            (input.yaw_rate_reference, "yaw_rate_reference"),
            (input.supply_voltage, "supply_voltage"),
        ];
        named
            .iter()
            .find(|(x, _)| !x.is_finite())
            .map_or(Error::NonFinite { name: "state" }, |&(_, name)| {
                Error::NonFinite { name }
            })
    }

    /// Starts measuring the torque difference on uniform ground: until
    /// [`finish_calibration`](Self::finish_calibration) the correction is withheld (plain
    /// speed control) and ΔT = T̂_L − T̂_R is averaged. Drive straight at the speed you will
    /// use, on one surface, after the observers have settled (5/G).
    ///
    /// Why: a nominal torque constant off by ε on one wheel scales everything that wheel's
    /// observer sees, friction included, so its estimate carries a bias ε·(T_load + Bω + C),
    /// which on small motors can exceed the terrain's own torque difference.
    pub fn start_calibration(&mut self) {
        self.calibration = Some((T::zero(), 0));
    }

    /// Ends a calibration: from now on the averaged ΔT is removed (half from each wheel's
    /// estimate) before the torque-difference controller. Returns that offset, N·m.
    ///
    /// # Errors
    /// [`Error::OutOfRange`] naming `"calibration"` if it was not started or saw no sample;
    /// the offset is then unchanged.
    pub fn finish_calibration(&mut self) -> Result<T, Error> {
        match self.calibration.take() {
            Some((sum, n)) if n > 0 => {
                self.difference_offset = sum / nalgebra::convert::<f64, T>(f64::from(n));
                Ok(self.difference_offset)
            }
            _ => Err(Error::OutOfRange {
                name: "calibration",
                expected: "started and fed at least one sample",
            }),
        }
    }

    /// The torque-difference offset removed before the controller, N·m.
    pub fn difference_offset(&self) -> T {
        self.difference_offset
    }

    /// Sets the torque-difference offset (e.g. a stored calibration), N·m.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"difference_offset"`.
    pub fn set_difference_offset(&mut self, offset: T) -> Result<(), Error> {
        if !offset.is_finite() {
            return Err(Error::NonFinite {
                name: "difference_offset",
            });
        }
        self.difference_offset = offset;
        Ok(())
    }

    /// Switches the torque-difference correction on or off (bumpless: every part keeps
    /// running either way).
    pub fn set_correction(&mut self, enabled: bool) {
        self.correction = enabled;
    }

    /// Whether the correction is on.
    pub fn correction(&self) -> bool {
        self.correction
    }

    /// Every part back to its initial state (the correction setting is kept).
    pub fn reset(&mut self) {
        self.observers
            .iter_mut()
            .for_each(RollingTorqueObserver::reset);
        self.terrain.iter_mut().for_each(TerrainEstimator::reset);
        self.speed.iter_mut().for_each(SpeedController::reset);
        self.torque.reset();
        self.residual_filters.iter_mut().for_each(LowPass::reset);
        self.last_voltage = [T::zero(); 2];
        self.hold = 0;
    }

    /// The settings.
    pub fn params(&self) -> &DriveParams<T> {
        &self.params
    }
}

/// `ω* − sgn(ω*)·min(Δω, |ω*|)`: slows toward zero, never reverses.
#[inline(always)]
fn reduce<T: Real>(base: T, reduction: T) -> T {
    let a = base.abs();
    let r = if reduction < a { reduction } else { a };
    if base >= T::zero() {
        base - r
    } else {
        base + r
    }
}

impl<T: Real> DriveParams<T> {
    /// Settings for the simulated platform of the `sim` module and the examples: two
    /// Table 1 motors in the documented B reading, gear ratio 10, wheels of 0.05 m radius,
    /// half track 0.1 m, 1 kHz control, RTOB cut-off G = 10 rad/s (Tustin) with Coulomb
    /// removal, PI Kp = 0.15 V·s/rad, Ki = 3 V/rad with R/Kt load feedforward, ±12 V, torque
    /// controller δ = 3 mN·m, Kp = 800 (rad/s)/(N·m), Kd = 5, τ_d = 20 ms, u_max = 40 rad/s,
    /// k_high = 0.85, k_low = 0.15, correction scheduled with speed around ω₀ = 60 rad/s;
    /// fault detection with r_max = 6 rad/s (G_r = 5 rad/s), T_max = 0.1 N·m (the contact can
    /// give at most c1·N·r/n ≈ 55 mN·m on cement), hold 0.5 s.
    ///
    /// Tuning: the speed difference that makes the wheels' contacts move together is the sand
    /// wheel's slip times its speed, s·ω ≈ 0.148 × 60 = 8.9 rad/s at 0.3 m/s, for a torque
    /// difference r·N·(f_sand − f_cement)/n ≈ 15 mN·m, so Kp·(k_high − k_low) ≈ 580, Kp ≈ 830.
    /// G = 10 rad/s keeps the encoder's quantisation (J·G·Δω ≈ 2 mN·m at 16384 counts/rev,
    /// a torque-difference noise of 1.7 mN·m RMS on cement in the simulation, `tests/sim.rs`)
    /// mostly inside the 3 mN·m dead band; the estimate then settles in 5/G = 0.5 s.
    pub fn platform_default() -> Self {
        let c = |x: f64| -> T { nalgebra::convert(x) };
        let ts = c(1e-3);
        let wheel = |m: crate::MotorParams<f64>| {
            let m: crate::MotorParams<T> = m.map(c);
            WheelParams {
                observer: ObserverParams::from_motor(
                    &m,
                    c(10.0),
                    ts,
                    crate::Discretisation::Tustin,
                ),
                friction: Friction::from_motor(&m, c(0.5)),
                speed: SpeedParams {
                    kp: c(0.15),
                    ki: c(3.0),
                    feedforward: m.resistance / m.torque_constant,
                    voltage_min: c(-12.0),
                    voltage_max: c(12.0),
                    sample_time: ts,
                },
            }
        };
        DriveParams {
            half_track: c(0.1),
            left: wheel(crate::MotorParams::platform_motor_1()),
            right: wheel(crate::MotorParams::platform_motor_2()),
            terrain: TerrainParams {
                gear_ratio: c(10.0),
                wheel_radius: c(0.05),
                normal_load: c(13.0),
                firm_below: c(0.06),
                loose_above: c(0.12),
                min_dwell: c(0.1),
                min_speed: c(5.0),
                sample_time: ts,
            },
            torque: TorqueDiffParams {
                dead_band: c(0.003),
                kp: c(800.0),
                kd: c(5.0),
                derivative_time_constant: c(0.02),
                output_limit: c(40.0),
                k_high: c(0.85),
                k_low: c(0.15),
                mode: crate::ErrorMode::Paper,
                sample_time: ts,
            },
            correction_reference_speed: c(60.0),
            fault: FaultParams {
                resistance: [c(8.062), c(8.099)],
                back_emf_constant: [c(0.1196), c(0.1192)],
                speed_residual_limit: c(6.0),
                residual_cutoff: c(5.0),
                torque_limit: c(0.1),
                hold_time: c(0.5),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(il: f64, ir: f64) -> DriveInput<f64> {
        DriveInput {
            speed_reference: 0.2,
            yaw_rate_reference: 0.0,
            left_current: il,
            right_current: ir,
            left_speed: 40.0,
            right_speed: 40.0,
            supply_voltage: 0.0,
        }
    }

    /// Currents that give both wheels the same rolling torque `t` at 40 rad/s.
    fn equal_torque_input(t: f64) -> DriveInput<f64> {
        let cur = |m: crate::MotorParams<f64>| {
            (t + m.viscous_friction * 40.0 + m.coulomb_friction * crate::smooth_sign(40.0, 0.5))
                / m.torque_constant
        };
        input(
            cur(crate::MotorParams::platform_motor_1()),
            cur(crate::MotorParams::platform_motor_2()),
        )
    }

    #[test]
    fn equal_torques_pass_the_reference_through() {
        let mut d = DriveController::new(DriveParams::platform_default()).unwrap();
        for k in 0..4000 {
            let out = d.step(&equal_torque_input(0.01)).unwrap();
            if k >= 2500 {
                // the observers' start-up transient from a zero estimate is over
                approx::assert_relative_eq!(out.left.observer.torque, 0.01, max_relative = 1e-9);
                assert!(!out.torque.active);
                assert_eq!((out.left.reference, out.right.reference), (40.0, 40.0));
            }
        }
    }

    #[test]
    fn with_the_correction_off_references_never_change() {
        let mut d = DriveController::new(DriveParams::platform_default()).unwrap();
        d.set_correction(false);
        for k in 0..2000 {
            let il = if k > 500 { 1.0 } else { 0.2 };
            let out = d.step(&input(il, 0.2)).unwrap();
            assert_eq!(out.left.reference, out.left.base_reference);
            assert_eq!(out.right.reference, out.right.base_reference);
            if k > 1500 {
                assert!(out.torque.active, "the torque controller still runs");
            }
        }
    }

    #[test]
    fn a_heavier_left_wheel_slows_the_right_wheel_more() {
        // synthetic samples do not obey the motor's electrical equation: no fault checks
        let mut p = DriveParams::platform_default();
        p.fault.speed_residual_limit = 0.0;
        p.fault.torque_limit = 0.0;
        let mut d = DriveController::new(p).unwrap();
        let mut out = d.step(&input(0.2, 0.2)).unwrap();
        for _ in 0..500 {
            out = d.step(&input(0.6, 0.2)).unwrap();
        }
        assert!(out.torque.active);
        assert!(out.right.reference < out.left.reference);
        assert!(out.left.reference < out.left.base_reference);
    }

    /// Two motors in closed loop (the plant: `Motor` with a small load), then the left
    /// encoder sticks at 0 rad/s: the residual grows past r_max, the correction is withheld,
    /// and it stays withheld for the hold time after the encoder recovers.
    #[test]
    fn a_stuck_encoder_is_detected_and_falls_back_to_speed_control() {
        use crate::{Discretisation, Motor, MotorParams};
        let p = DriveParams::<f64>::platform_default();
        let mut d = DriveController::new(p).unwrap();
        let mut motors = [
            Motor::new(
                MotorParams::platform_motor_1(),
                1e-3,
                Discretisation::ZeroOrderHold,
            )
            .unwrap(),
            Motor::new(
                MotorParams::platform_motor_2(),
                1e-3,
                Discretisation::ZeroOrderHold,
            )
            .unwrap(),
        ];
        let mut run = |d: &mut DriveController<f64>, stuck: bool| {
            let (l, r) = (motors[0].state(), motors[1].state());
            let input = DriveInput {
                speed_reference: 0.2,
                yaw_rate_reference: 0.0,
                left_current: l.current,
                right_current: r.current,
                left_speed: if stuck { 0.0 } else { l.speed },
                right_speed: r.speed,
                supply_voltage: 12.0,
            };
            let out = d.step(&input).unwrap();
            let (vl, vr) = out.voltages();
            motors[0].step(vl, 0.03).unwrap();
            motors[1].step(vr, 0.03).unwrap();
            out
        };
        for k in 0..3000 {
            let out = run(&mut d, false);
            if k >= 1500 {
                assert!(!out.faults.fallback, "{k}: {:?}", out.faults);
            }
        }
        let mut detected = None;
        for k in 0..300 {
            let out = run(&mut d, true);
            if out.faults.inconsistent[0] && detected.is_none() {
                detected = Some(k);
            }
        }
        let k = detected.expect("stuck encoder not detected");
        assert!(k < 100, "detected after {k} ms");
        let mut released = None;
        for k in 0..3000 {
            let out = run(&mut d, false);
            if !out.faults.fallback && released.is_none() {
                released = Some(k);
            }
        }
        // the residual decays (τ = 0.2 s) and then the 0.5 s hold runs out
        let k = released.expect("never released");
        assert!((500..2500).contains(&k), "released after {k} ms");
    }

    #[test]
    fn an_implausible_torque_withholds_the_correction() {
        let mut p = DriveParams::<f64>::platform_default();
        p.fault.speed_residual_limit = 0.0;
        let mut d = DriveController::new(p).unwrap();
        let mut out = d.step(&input(0.2, 0.2)).unwrap();
        for _ in 0..2000 {
            // 3 A at standstill-free 40 rad/s: 0.36 N·m, beyond what any ground can push
            out = d.step(&input(3.0, 0.2)).unwrap();
        }
        assert!(out.faults.implausible[0]);
        assert!(out.faults.fallback && !out.correction_enabled);
        assert_eq!(out.left.reference, out.left.base_reference);
    }

    #[test]
    fn calibration_removes_a_constant_torque_difference() {
        let mut p = DriveParams::<f64>::platform_default();
        p.fault.speed_residual_limit = 0.0;
        p.fault.torque_limit = 0.0;
        let mut d = DriveController::new(p).unwrap();
        assert!(d.finish_calibration().is_err());
        // a left wheel that reads 10 mN·m high on uniform ground
        let biased = equal_torque_input(0.01);
        let biased = DriveInput {
            left_current: biased.left_current + 0.01 / 0.1196,
            ..biased
        };
        for _ in 0..3000 {
            d.step(&biased).unwrap();
        }
        d.start_calibration();
        for _ in 0..500 {
            let out = d.step(&biased).unwrap();
            assert!(!out.correction_enabled);
        }
        let offset = d.finish_calibration().unwrap();
        approx::assert_relative_eq!(offset, 0.01, max_relative = 1e-6);
        let out = d.step(&biased).unwrap();
        assert!(out.correction_enabled && !out.torque.active);
        assert_eq!(out.right.reference, out.right.base_reference);
    }

    #[test]
    fn a_reduction_never_reverses_a_wheel() {
        assert_eq!(reduce(10.0, 25.0), 0.0);
        assert_eq!(reduce(-10.0, 4.0), -6.0);
        assert_eq!(reduce(-10.0, 40.0), 0.0);
    }

    #[test]
    fn a_bad_sample_changes_nothing_and_names_the_input() {
        let mut d = DriveController::new(DriveParams::platform_default()).unwrap();
        d.step(&input(0.3, 0.3)).unwrap();
        let before = d;
        let mut bad = input(0.3, 0.3);
        bad.right_current = f64::NAN;
        assert_eq!(
            d.step(&bad),
            Err(Error::NonFinite {
                name: "right_current"
            })
        );
        let mut bad = input(0.3, 0.3);
        bad.left_speed = f64::INFINITY;
        assert_eq!(d.step(&bad), Err(Error::NonFinite { name: "left_speed" }));
        let mut bad = input(0.3, 0.3);
        bad.yaw_rate_reference = f64::NAN;
        assert_eq!(
            d.step(&bad),
            Err(Error::NonFinite {
                name: "yaw_rate_reference"
            })
        );
        assert_eq!(d, before);
    }

    #[test]
    fn mismatched_sample_times_are_refused() {
        let mut p = DriveParams::<f64>::platform_default();
        p.right.speed.sample_time = 2e-3;
        assert_eq!(
            DriveController::new(p),
            Err(Error::OutOfRange {
                name: "sample_time",
                expected: "the same in every part"
            })
        );
    }
}
