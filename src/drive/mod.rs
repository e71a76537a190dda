//! The paper's overall controller (section 2.7, Fig. 6): per wheel a rolling torque observer,
//! a terrain estimator and a PI speed loop, and between the wheels the torque-difference
//! controller that takes speed off both references.
//!
//! ```text
//! path → wheel references (motor rad/s):  ω_L*, ω_R* = Geometry::wheel_references(v*, ψ̇*)
//! T̂_L, T̂_R = RTOB(i_L, ω_L), RTOB(i_R, ω_R)
//! (u, Δω_L, Δω_R) = TorqueDiffController(T̂_L − ΔT_0/2, T̂_R + ΔT_0/2)   (ΔT_0: calibration, 0 by default)
//! k = |v*|·n/r / ω₀  (speed scheduling, optional; k = 1 without)
//! ω_L,ref = ω_L* − sgn(ω_L*)·min(k·Δω_L, |ω_L*|)     (a reduction slows, never reverses)
//! V_L = PI_L(ω_L,ref, ω_L, T̂_L),  likewise for the right wheel; limits narrowed to ±V_supply
//! ```
//!
//! The house of the drive:
//! - [`params`]: [`DriveParams`], one nominal motor per wheel, one sample time, the tuning;
//! - [`fault`]: the [`FaultDetector`] and its fall-back;
//! - [`calibration`]: the [`OffsetCalibration`] of the torque difference;
//! - [`presets`]: the simulated platform's settings;
//! - the robust mode (beyond the paper, [`DriveParams::robust`]): [`baseline`] (the torque
//!   baselines learned on uniform ground, compared instead of the raw estimates),
//!   [`heading`] (a heading memory and its loop, added to the path's yaw rate) and [`slip`]
//!   (the correction from a traction model instead of the PD gain);
//! - this module: the composition, [`DriveController`].
//!
//! The correction can be switched off at run time ([`DriveController::set_correction`]): the
//! observers, estimators and torque controller keep running (so switching it on is
//! bumpless), but the references are passed through unchanged. That is the paper's
//! "without algorithm" run with the same code.
//!
//! A step is all or nothing: if any part refuses the sample (a non-finite current, speed or
//! reference), no state changes and the error names the input.

pub mod baseline;
pub mod calibration;
pub mod fault;
pub mod heading;
pub mod params;
pub mod presets;
pub mod slip;

use crate::drive::baseline::{BaselineLearner, BaselineOutput, BaselinePhase, BaselineState};
use crate::drive::calibration::{CalibrationState, OffsetCalibration};
use crate::drive::fault::{FaultDetector, FaultSample, FaultState, FaultStatus};
use crate::drive::heading::{HeadingHold, HeadingOutput, HeadingState, check_value};
use crate::drive::params::DriveParams;
use crate::drive::slip::SlipModel;
use crate::error::{Error, finite};
use crate::observer::lowpass::LowPassState;
use crate::observer::rolling::RollingTorqueObserver;
use crate::observer::torque::ObserverOutput;
use crate::real::{Real, clamp, finite_fast};
use crate::speed::{SpeedController, SpeedOutput, SpeedState};
use crate::terrain::{TerrainEstimator, TerrainOutput, TerrainState};
use crate::torque_diff::{Side, TorqueDiffController, TorqueDiffOutput, TorqueDiffState};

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
    /// The path's reference for this wheel ω*, motor rad/s (in the robust mode with the
    /// heading loop's yaw rate added to the path's).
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
    /// Whether the reductions were applied (the correction is on, no calibration runs and no
    /// fault holds it back).
    pub correction_enabled: bool,
    /// The fault detection's signals.
    pub faults: FaultStatus<T>,
    /// The baseline identification's signals (robust mode).
    pub baseline: Option<BaselineOutput<T>>,
    /// The heading loop's signals (robust mode).
    pub heading: Option<HeadingOutput<T>>,
}

impl<T> DriveOutput<T> {
    /// The voltages to apply, (left, right), V.
    pub fn voltages(&self) -> (T, T)
    where
        T: Copy,
    {
        (self.left.speed.voltage, self.right.speed.voltage)
    }

    /// One wheel's signals.
    pub fn wheel(&self, side: Side) -> &WheelOutput<T> {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }
}

/// The running state of a [`DriveController`], (left, right) where there are two.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DriveState<T> {
    /// The observers' Q-filters.
    pub observers: [LowPassState<T>; 2],
    /// The terrain estimators.
    pub terrain: [TerrainState; 2],
    /// The speed loops.
    pub speed: [SpeedState<T>; 2],
    /// The torque-difference controller.
    pub torque: TorqueDiffState<T>,
    /// The fault detector.
    pub faults: FaultState<T>,
    /// The torque-difference calibration.
    pub calibration: CalibrationState<T>,
    /// The voltages of the last period, V: those commanded, or those given to
    /// [`DriveController::set_applied_voltages`] since.
    pub last_voltage: [T; 2],
    /// Whether the correction is switched on.
    pub correction: bool,
    /// The baseline identification (robust mode).
    pub baseline: Option<BaselineState<T>>,
    /// The heading loop (robust mode).
    pub heading: Option<HeadingState<T>>,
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
    /// n/r: motor rad/s per wheel m/s
    motor_per_wheel: T,
    observers: [RollingTorqueObserver<T>; 2],
    terrain: [TerrainEstimator<T>; 2],
    speed: [SpeedController<T>; 2],
    torque: TorqueDiffController<T>,
    faults: FaultDetector<T>,
    calibration: OffsetCalibration<T>,
    correction: bool,
    inv_reference_speed: T,
    last_voltage: [T; 2],
    baseline: Option<BaselineLearner<T>>,
    heading: Option<HeadingHold<T>>,
    slip: Option<SlipModel<T>>,
    /// any of the robust mode's parts is on
    robust: bool,
    /// 1 / (k_high − k_low), for the slip model's output
    inv_split: T,
    /// Kv_n of each motor, for the heading loop's voltage prediction
    back_emf: [T; 2],
}

impl<T: Real> DriveController<T> {
    /// Validates the settings, builds every part at the one sample time, and starts at rest
    /// with the correction on.
    ///
    /// # Errors
    /// See [`DriveParams::validate`]; the error of the first part that refuses its settings
    /// at the sample time (e.g. [`Error::Unstable`] for a forward-Euler observer).
    pub fn new(params: DriveParams<T>) -> Result<Self, Error> {
        params.validate()?;
        let ts = params.sample_time;
        let wheel = &params.geometry.wheel;
        let observer = |side| {
            RollingTorqueObserver::new(params.observer_params(side), params.friction(side), ts)
        };
        let speed = |side| SpeedController::new(params.speed_params(side), ts);
        let terrain = TerrainEstimator::new(params.terrain, wheel, ts)?;
        let reference_speed = params.correction_reference_speed;
        let baseline = match params.baseline {
            Some(b) => Some(BaselineLearner::new(
                b,
                &params.observer_params(Side::Left),
                params.observer.friction_epsilon,
                ts,
            )?),
            None => None,
        };
        let heading = match params.heading {
            Some(h) => Some(HeadingHold::new(h, &params.geometry, ts)?),
            None => None,
        };
        Ok(Self {
            params,
            motor_per_wheel: wheel.gear_ratio / wheel.radius,
            observers: [observer(Side::Left)?, observer(Side::Right)?],
            terrain: [terrain, terrain],
            speed: [speed(Side::Left)?, speed(Side::Right)?],
            torque: TorqueDiffController::new(params.torque, ts)?,
            faults: FaultDetector::new(params.fault, &params.motors, ts)?,
            calibration: OffsetCalibration::new(),
            correction: true,
            inv_reference_speed: if reference_speed > T::zero() {
                finite(T::one() / reference_speed, "correction_reference_speed")?
            } else {
                T::zero()
            },
            last_voltage: [T::zero(); 2],
            baseline,
            heading,
            slip: match params.slip {
                Some(s) => Some(SlipModel::new(s, wheel)?),
                None => None,
            },
            robust: params.baseline.is_some() || params.heading.is_some() || params.slip.is_some(),
            inv_split: if params.torque.k_high > params.torque.k_low {
                T::one() / (params.torque.k_high - params.torque.k_low)
            } else {
                T::zero()
            },
            back_emf: [
                params.motors[0].back_emf_constant,
                params.motors[1].back_emf_constant,
            ],
        })
    }

    /// One control period.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming the input (`"left_current"`, `"right_speed"`,
    /// `"speed_reference"`, …) or the overflowing quantity; no state changes.
    #[inline(always)]
    pub fn step(&mut self, input: &DriveInput<T>) -> Result<DriveOutput<T>, Error> {
        // the paper's path has none of the robust mode's parts, compiled without them
        if self.robust {
            self.step_with::<true>(input)
        } else {
            self.step_with::<false>(input)
        }
    }

    /// [`step`](Self::step) with (`ROBUST`) or without the robust mode's parts.
    #[inline(always)]
    fn step_with<const ROBUST: bool>(
        &mut self,
        input: &DriveInput<T>,
    ) -> Result<DriveOutput<T>, Error> {
        let (baseline_part, heading_part, slip_part) = if ROBUST {
            (
                self.baseline.as_ref(),
                self.heading.as_ref(),
                self.slip.as_ref(),
            )
        } else {
            (None, None, None)
        };
        let [obs_l, obs_r] = &self.observers;
        let ol = obs_l.compute(input.left_current, input.left_speed);
        let or = obs_r.compute(input.right_current, input.right_speed);
        let speeds = [input.left_speed, input.right_speed];
        // the robust mode compares the residuals over the learned baselines
        let baseline = baseline_part.map(|b| b.compute([ol.torque, or.torque], speeds));
        // (the filtered difference, inside the noise dead band nothing)
        let (tl, tr) = match &baseline {
            Some(b) if b.out.difference.abs() > b.out.band => (b.out.difference, T::zero()),
            Some(_) => (T::zero(), T::zero()),
            None => (ol.torque, or.torque),
        };
        // the torque difference measured on uniform ground (calibration) is not terrain
        let uncalibrated = tl - tr;
        let (tl, tr) = self.calibration.corrected(tl, tr);
        let mut torque = self.torque.compute(tl, tr);
        let learning = matches!(&baseline, Some(b) if b.out.phase == BaselinePhase::Learning);
        // fault detection: the motors' electrical equation against the encoders, and the
        // plausibility of the estimates (the robust mode needs it before the references)
        let sample = FaultSample {
            current: [input.left_current, input.right_current],
            speed: [input.left_speed, input.right_speed],
            torque: [ol.torque, or.torque],
            voltage: self.last_voltage,
        };
        let early = if ROBUST {
            Some(self.faults.compute(&sample))
        } else {
            None
        };
        // the heading loop acts while the correction is on and no fault holds it back: the
        // robust mode switched off, or falling back, is plain speed control (a stuck or
        // count-dropping encoder would mislead the heading memory)
        let steer = early.is_some_and(|f| self.correction && !f.fallback);
        let applies = |f: &FaultStatus<T>| {
            self.correction && !f.fallback && !self.calibration.is_running() && !learning
        };
        // the robust mode's correction: the slips the traction model estimates from the
        // torque difference (the heavier wheel on loose ground), for the heading memory and
        // for the speed difference that cancels them; only where the correction applies
        let mut slips = [T::zero(); 2];
        if let (Some(m), true) = (
            slip_part,
            torque.active && early.is_some_and(|f| applies(&f)),
        ) {
            let (heavy, light) = m.slips(torque.difference);
            slips = match torque.heavier {
                Some(Side::Left) => [heavy, light],
                _ => [light, heavy],
            };
            let speed = (input.speed_reference * self.motor_per_wheel).abs();
            let u = clamp(
                m.speed_difference_for((heavy, light), speed) * self.inv_split,
                T::zero(),
                self.params.torque.output_limit,
            );
            let (high, low) = (self.params.torque.k_high * u, self.params.torque.k_low * u);
            torque.output = u;
            (torque.left_reduction, torque.right_reduction) = match torque.heavier {
                Some(Side::Left) => (low, high),
                _ => (high, low),
            };
        }

        let yaw_rate = match heading_part {
            Some(h) if steer => input.yaw_rate_reference + h.yaw_rate(),
            _ => input.yaw_rate_reference,
        };
        let (base_l, base_r) = self.params.geometry.references_with(
            self.motor_per_wheel,
            input.speed_reference,
            yaw_rate,
        );
        let faults = match early {
            Some(f) => f,
            None => self.faults.compute(&sample),
        };
        let apply = applies(&faults);

        let (ref_l, ref_r) = if apply {
            let k = if self.inv_reference_speed > T::zero() && slip_part.is_none() {
                (input.speed_reference * self.motor_per_wheel).abs() * self.inv_reference_speed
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
        // the heading loop: both references scaled together at the voltage limit, and the
        // speed difference the correction commands left out of the encoder heading
        let (ref_l, ref_r, heading) = match heading_part {
            Some(h) => {
                let s = if steer {
                    self.common_scale([ref_l, ref_r], [ol.torque, or.torque], input)
                } else {
                    T::one()
                };
                // with a slip model ψ̂ counts the estimated slip; without one it leaves out
                // the speed difference the correction commands
                let commanded = if slip_part.is_some() {
                    T::zero()
                } else {
                    ((ref_r - base_r) - (ref_l - base_l)) * s
                };
                let out = h.compute(input.yaw_rate_reference, speeds, slips, commanded, s, steer);
                (ref_l * s, ref_r * s, Some((out, commanded)))
            }
            None => (ref_l, ref_r, None),
        };
        let [pi_l, pi_r] = &self.speed;
        let (sl, sr) = if input.supply_voltage > T::zero() {
            let vs = input.supply_voltage;
            let within = |pi: &SpeedController<T>, r: T, w: T, t: T| {
                let (lo, hi) = supply_limits(pi, vs);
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
            + input.supply_voltage
            + match (&baseline, baseline_part) {
                (Some(e), Some(b)) => b.check_value(e),
                _ => T::zero(),
            }
            + heading.map_or(T::zero(), |(h, _)| check_value(&h));
        if !finite_fast(check) {
            return Err(self.refusal(input));
        }
        self.observers[0].commit(&ol);
        self.observers[1].commit(&or);
        self.torque.commit(&torque);
        self.speed[0].commit(&sl);
        self.speed[1].commit(&sr);
        self.faults.commit(&faults);
        self.last_voltage = [sl.voltage, sr.voltage];
        self.calibration.step(uncalibrated);
        if ROBUST {
            if let (Some(b), Some(e)) = (&mut self.baseline, &baseline) {
                b.commit(e);
            }
            if let (Some(h), Some((out, commanded))) = (&mut self.heading, &heading) {
                h.commit(*commanded, out);
            }
        }
        let terrain_l = self.terrain[0].update(ol.torque, input.left_speed);
        let terrain_r = self.terrain[1].update(or.torque, input.right_speed);

        Ok(DriveOutput {
            left: WheelOutput {
                base_reference: base_l,
                reference: ref_l,
                observer: ol,
                terrain: terrain_l,
                speed: sl,
            },
            right: WheelOutput {
                base_reference: base_r,
                reference: ref_r,
                observer: or,
                terrain: terrain_r,
                speed: sr,
            },
            torque,
            correction_enabled: apply,
            faults,
            baseline: baseline.map(|b| b.out),
            heading: heading.map(|(h, _)| h),
        })
    }

    /// The factor (≤ 1) both references are scaled by so that neither wheel needs more than
    /// the heading loop's voltage margin of its limit: the voltage a wheel needs is predicted
    /// from its nominal motor, V ≈ Kv_n ω_ref + (R_n/Kt_n) T̂ (see [`heading`]).
    #[inline(always)]
    fn common_scale(&self, reference: [T; 2], torque: [T; 2], input: &DriveInput<T>) -> T {
        let margin = self.params.heading.map_or(T::one(), |h| h.voltage_margin);
        let mut scale = T::one();
        for k in 0..2 {
            let sp = self.speed[k].params();
            let limit = if input.supply_voltage > T::zero() {
                clamp(input.supply_voltage, T::zero(), sp.voltage_max)
            } else {
                sp.voltage_max
            } * margin;
            let need = (self.back_emf[k] * reference[k] + sp.feedforward * torque[k]).abs();
            if need > limit && need * scale > limit {
                scale = limit / need;
            }
        }
        scale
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

    /// Starts measuring the torque difference on uniform ground (see
    /// [`calibration`]): until
    /// [`finish_calibration`](Self::finish_calibration) the correction is withheld (plain
    /// speed control) and ΔT = T̂_L − T̂_R is averaged. Drive straight at the speed you will
    /// use, on one surface, after the observers have settled (5/G).
    pub fn start_calibration(&mut self) {
        self.calibration.start();
    }

    /// Ends a calibration: from now on the averaged ΔT is removed (half from each wheel's
    /// estimate) before the torque-difference controller. Returns that offset, N·m.
    ///
    /// # Errors
    /// [`Error::OutOfRange`] naming `"calibration"` if it was not started or saw no sample;
    /// the offset is then unchanged.
    pub fn finish_calibration(&mut self) -> Result<T, Error> {
        self.calibration.finish()
    }

    /// The torque-difference offset removed before the controller, N·m.
    pub fn difference_offset(&self) -> T {
        self.calibration.offset()
    }

    /// Sets the torque-difference offset (e.g. a stored calibration), N·m.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"difference_offset"`.
    pub fn set_difference_offset(&mut self, offset: T) -> Result<(), Error> {
        self.calibration.set_offset(offset)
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

    /// Tells the controller the voltages the motors really received over the last period
    /// (V, left and right), in place of the ones it commanded: the fault detection checks each
    /// motor's electrical equation, V = R_n i + Kv_n ω, with them at the next step. For a
    /// drive whose driver reports its terminal voltages, and for a replay of a log whose
    /// commands were made by other settings (`sim::Replay` feeds the logged voltages).
    ///
    /// ```
    /// use terrain_observer::{DriveController, DriveInput, DriveParams};
    /// let mut drive = DriveController::new(DriveParams::<f64>::platform_default())?;
    /// drive.step(&DriveInput { speed_reference: 0.2, ..Default::default() })?;
    /// drive.set_applied_voltages([3.0, 2.5])?;
    /// assert_eq!(drive.state().last_voltage, [3.0, 2.5]);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"left_voltage"` or `"right_voltage"`; nothing changes then.
    pub fn set_applied_voltages(&mut self, voltages: [T; 2]) -> Result<(), Error> {
        finite(voltages[0], "left_voltage")?;
        finite(voltages[1], "right_voltage")?;
        self.last_voltage = voltages;
        Ok(())
    }

    /// Every part back to its initial state (the correction setting and the calibration are
    /// kept).
    pub fn reset(&mut self) {
        self.observers
            .iter_mut()
            .for_each(RollingTorqueObserver::reset);
        self.terrain.iter_mut().for_each(TerrainEstimator::reset);
        self.speed.iter_mut().for_each(SpeedController::reset);
        self.torque.reset();
        self.faults.reset();
        self.last_voltage = [T::zero(); 2];
        if let Some(b) = &mut self.baseline {
            b.reset();
        }
        if let Some(h) = &mut self.heading {
            h.reset();
        }
    }

    /// The running state of every part.
    ///
    /// ```
    /// use terrain_observer::{DriveController, DriveInput, DriveParams};
    /// let mut drive = DriveController::new(DriveParams::<f64>::platform_default())?;
    /// drive.step(&DriveInput { speed_reference: 0.2, ..Default::default() })?;
    /// // 40 rad/s short: the integrators took Ki·Ts·e = 3 · 1e-3 · 40 V
    /// approx::assert_relative_eq!(drive.state().speed[0].integral, 0.12, max_relative = 1e-12);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn state(&self) -> DriveState<T> {
        DriveState {
            observers: [self.observers[0].state(), self.observers[1].state()],
            terrain: [self.terrain[0].state(), self.terrain[1].state()],
            speed: [self.speed[0].state(), self.speed[1].state()],
            torque: self.torque.state(),
            faults: self.faults.state(),
            calibration: self.calibration.state(),
            last_voltage: self.last_voltage,
            correction: self.correction,
            baseline: self.baseline.as_ref().map(BaselineLearner::state),
            heading: self.heading.as_ref().map(HeadingHold::state),
        }
    }

    /// The settings.
    pub fn params(&self) -> &DriveParams<T> {
        &self.params
    }
}

/// A speed loop's voltage limits narrowed to a measured supply ±`supply` (V).
#[inline(always)]
fn supply_limits<T: Real>(pi: &SpeedController<T>, supply: T) -> (T, T) {
    let sp = pi.params();
    (
        clamp(-supply, sp.voltage_min, sp.voltage_max),
        clamp(supply, sp.voltage_min, sp.voltage_max),
    )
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretise::Discretisation;
    use crate::friction::smooth_sign;
    use crate::motor::{Motor, MotorParams};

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
        let cur = |m: MotorParams<f64>| {
            (t + m.viscous_friction * 40.0 + m.coulomb_friction * smooth_sign(40.0, 0.5))
                / m.torque_constant
        };
        input(
            cur(MotorParams::platform_motor_1()),
            cur(MotorParams::platform_motor_2()),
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
    fn the_one_sample_time_reaches_every_part() {
        // forward Euler is stable for G·Ts < 2: 1500 rad/s at 1 ms, not at 2 ms
        let mut p = DriveParams::<f64>::platform_default();
        p.observer.method = Discretisation::ForwardEuler;
        p.observer.cutoff = 1500.0;
        assert!(DriveController::new(p).is_ok());
        p.sample_time = 2e-3;
        assert_eq!(
            DriveController::new(p),
            Err(Error::Unstable {
                method: "forward Euler"
            })
        );
    }

    #[test]
    fn state_shows_every_part_and_reset_clears_it() {
        let mut d = DriveController::new(DriveParams::platform_default()).unwrap();
        let fresh = d.state();
        let slow = DriveInput {
            left_speed: 30.0,
            ..input(0.3, 0.25)
        };
        for _ in 0..50 {
            d.step(&slow).unwrap();
        }
        let s = d.state();
        assert!(s.speed[0].integral > 0.0);
        assert!(s.observers[1].output != 0.0);
        assert_ne!(s.last_voltage, [0.0; 2]);
        d.reset();
        assert_eq!(d.state(), fresh);
    }
}
