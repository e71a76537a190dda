//! The probe: the slope estimator run on a two-wheel robust drive, gated on the torque
//! controller's heavier side (see the [module docs](crate::drive::slope)).

use super::{DitherParams, SlopeEstimate, SlopeEstimator, SlopeParams, SlopeState, SlopeVerdict};
use crate::drive::params::DriveParams;
use crate::drive::{DriveController, TwoWheelInput, TwoWheelOutput};
use crate::error::{Error, finite, non_negative, positive, within};
use crate::geometry::Side;
use crate::real::{Real, c, clamp, samples};

/// Settings of a [`SlopeProbe`]: the dither's and the lock-in's (see [`SlopeParams`]), and
/// the supervisor's gating and voltage headroom. The sample time, the wheel, the nominal
/// motors, the observer's filter and the speed loop's Kp come from the drive's
/// [`DriveParams`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ProbeParams<T> {
    /// The dither and the lock-in (each tone's amplitude goes on the probed wheel's speed
    /// reference).
    pub dither: DitherParams<T>,
    /// How long the torque controller must show the same heavier side before the probe
    /// starts on it, and how long that side must be gone before it stops, s (≥ 0).
    pub hold: T,
    /// The share m_v in (0, 1] of the voltage limit the probed wheel may use.
    pub voltage_margin: T,
    /// The time constant τ_v of the wheels' filtered |V|, s (at least the sample time).
    pub voltage_time_constant: T,
    /// The rate ρ at which the dither's gain follows its headroom target, 1/s (ρ·Ts ≤ 1).
    pub gain_rate: T,
}

impl<T: Real> ProbeParams<T> {
    /// The settings for the simulated platform: tones of 6 and 12 Hz at 15 motor rad/s each,
    /// 1 s windows after 0.1 s of ramp-in, no forgetting, the mass fitted, a hold of 0.3 s,
    /// 95 % of the voltage limit, |V| filtered over 1 s and a gain rate of 2 /s.
    ///
    /// ```
    /// use terrain_observer::drive::slope::ProbeParams;
    /// let p = ProbeParams::<f64>::platform();
    /// assert!(p.validate().is_ok());
    /// // the dither's peak through the speed loop's Kp = 0.15 V·s/rad: 4.5 V at full gain
    /// approx::assert_relative_eq!(0.15 * 2.0 * p.dither.amplitude, 4.5, max_relative = 1e-12);
    /// ```
    pub fn platform() -> Self {
        Self {
            dither: DitherParams::platform(),
            hold: c(0.3),
            voltage_margin: c(0.95),
            voltage_time_constant: T::one(),
            gain_rate: c(2.0),
        }
    }

    /// Checks every field that does not depend on the sample time.
    ///
    /// # Errors
    /// The dither's errors ([`DitherParams::validate`]); [`Error::NonFinite`] or
    /// [`Error::NonPositive`] naming `"voltage_margin"`, `"voltage_time_constant"` or
    /// `"gain_rate"`; [`Error::Negative`] naming `"hold"`; [`Error::OutOfRange`] naming
    /// `"voltage_margin"` (above 1).
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::drive::slope::ProbeParams;
    /// let p = ProbeParams { hold: -0.1, ..ProbeParams::<f64>::platform() };
    /// assert_eq!(p.validate(), Err(Error::Negative { name: "hold" }));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        self.dither.validate()?;
        non_negative(self.hold, "hold")?;
        let m = positive(self.voltage_margin, "voltage_margin")?;
        within(m, T::zero(), T::one(), "voltage_margin", "in (0, 1]")?;
        positive(self.voltage_time_constant, "voltage_time_constant")?;
        positive(self.gain_rate, "gain_rate")?;
        Ok(())
    }

    /// The estimator's settings for one wheel of a drive with settings `drive`.
    fn slope_params(&self, drive: &DriveParams<T>, side: Side) -> SlopeParams<T> {
        SlopeParams {
            sample_time: drive.sample_time,
            dither: self.dither,
            wheel: drive.geometry.wheel,
            motor: *drive.motor(side),
            observer: drive.observer,
        }
    }
}

/// What a [`SlopeProbe`] is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ProbePhase {
    /// No side is the heavier: no dither.
    #[default]
    Idle,
    /// A side is the heavier, for less than the hold time: no dither yet.
    Holding,
    /// The heavier side's wheel is dithered and its slope measured.
    Probing,
}

/// What a [`SlopeProbe`] asks of the drive after a period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum SlopeCommand<T> {
    /// Nothing changes.
    #[default]
    Keep,
    /// Set the side's traction slope ([`DriveController::set_traction_slope`]`(side,
    /// Some(slope))`); `slope` is finite and positive.
    Set {
        /// The probed wheel.
        side: Side,
        /// The measured slope D̂ = μ'(s)(1 − s).
        slope: T,
    },
    /// Clear the side's traction slope (`set_traction_slope(side, None)`): its ground read
    /// firm, or the probe stopped.
    Clear {
        /// The probed wheel.
        side: Side,
    },
}

impl<T: Real> SlopeCommand<T> {
    /// Carries the command out on `drive`.
    ///
    /// # Errors
    /// What [`DriveController::set_traction_slope`] refuses (a slope that is not finite and
    /// positive; a [`SlopeProbe`] never commands one); nothing changes then.
    pub fn apply_to<const N: usize>(self, drive: &mut DriveController<T, N>) -> Result<(), Error> {
        match self {
            SlopeCommand::Keep => Ok(()),
            SlopeCommand::Set { side, slope } => drive.set_traction_slope(side, Some(slope)),
            SlopeCommand::Clear { side } => drive.set_traction_slope(side, None),
        }
    }
}

/// One period's output of a [`SlopeProbe`], with its intermediate terms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ProbeOutput<T> {
    /// What the probe is doing after this period.
    pub phase: ProbePhase,
    /// The side held for or probed (`None` when idle).
    pub wheel: Option<Side>,
    /// Holding: how long the side has been the heavier; probing: how long it has not been
    /// (the stop comes at the hold time), s.
    pub held: T,
    /// Each wheel's filtered |V| V̄, (left, right), V.
    pub voltage: [T; 2],
    /// The probed wheel's headroom m_v·V_lim − V̄, V (0 unless probing).
    pub headroom: T,
    /// The dither's gain g in [0, 1] (1 unless probing).
    pub gain: T,
    /// The dither for the next period's references, (left, right), motor rad/s
    /// ([`SlopeProbe::apply`] adds it).
    pub dither: [T; 2],
    /// Whether a window ended this period (then `estimate` is new).
    pub finished: bool,
    /// The probed wheel's last finished window (`Unresolved` before the first).
    pub estimate: SlopeEstimate<T>,
    /// What to set on the drive ([`SlopeCommand::apply_to`]).
    pub command: SlopeCommand<T>,
}

/// The running state of a [`SlopeProbe`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct ProbeRun<T> {
    /// the probed side, if probing
    active: Option<Side>,
    /// periods each side has been the heavier (idle or holding)
    held: [u32; 2],
    /// periods the probed side has not been the heavier
    gone: u32,
    /// the filtered |V| per wheel
    voltage: [T; 2],
    gain: T,
    /// the dither for the next period
    dither: [T; 2],
    estimate: SlopeEstimate<T>,
}

/// The supervisor that measures the traction slope of the heavier wheel of a two-wheel
/// robust drive and hands it to the drive's slip model (see the [module docs](crate::drive::slope) for the
/// estimator).
///
/// ```text
/// gating:     h_k = out.torque.heavier if out.torque.active, else none
///             idle/holding → probing(s) once h = s for `hold` s (≥ 1 period) in a row
///             probing(s) → idle once h ≠ s for `hold` s in a row: the slope is cleared
/// headroom:   V̄_w ← V̄_w + (Ts/τ_v)(|V_w| − V̄_w)                       (both wheels, every period)
///             room = m_v·V_lim − V̄_s,   V_lim = min(V_supply, V_max, −V_min)  (the loop's limits
///             alone when the supply is not measured, `supply_voltage` `None`)
///             g* = clamp(room / (Kp·2A), 0, 1),   g ← g + ρ Ts (g* − g)    (g = 1 at each start)
/// estimate:   SlopeEstimator of wheel s (the drive's wheel, motor s, observer) fed T̂_s[k], ω_s[k]
///             with gain g: its dither d_s for period k + 1, the other wheel's 0
/// injection:  v* += (r/n)(d_L + d_R)/2,   ψ̇* += (r/n)(d_R − d_L)/(2L)
///             ⇒ ω_L* += d_L, ω_R* += d_R          (Geometry::wheel_references)
/// command:    window Measured (D̂ finite, > 0) → Set(s, D̂); Firm → Clear(s); Unresolved → Keep;
///             stop → Clear(s)
/// ```
///
/// Kp·2A is the dither's peak through the speed loop's proportional term: the gain scales it
/// to the wheel's voltage headroom, to keep the dithered loop off its limit. Per period,
/// in this order: [`apply`](Self::apply) the dither to the drive's input, step the drive,
/// [`update`](Self::update) the probe with the drive's output and the same input, and carry
/// out its [`command`](ProbeOutput::command).
///
/// ```
/// # #[cfg(feature = "sim")] {
/// # use terrain_observer::sim::ground::slip_params;
/// use terrain_observer::drive::slope::{ProbeParams, ProbePhase, SlopeProbe};
/// use terrain_observer::{DriveController, TwoWheelInput, DriveParams, Side};
/// let p = DriveParams::<f64>::platform().robust(slip_params());
/// let mut drive = DriveController::new(p)?;
/// let mut probe = SlopeProbe::new(ProbeParams::platform(), &p)?;
/// let (mut holding, mut probing) = (None, None);
/// for k in 0..1000 {
///     // from 0.5 s the left wheel takes more current: its side reads heavier
///     let mut input = TwoWheelInput {
///         speed_reference: 0.3,
///         left_current: if k > 500 { 0.6 } else { 0.3 },
///         right_current: 0.3,
///         left_speed: 60.0,
///         right_speed: 60.0,
///         supply_voltage: Some(12.0),
///         ..TwoWheelInput::default()
///     };
///     probe.apply(&mut input);
///     let out = drive.step(&input.into())?;
///     let o = probe.update(&out.into(), &input)?;
///     o.command.apply_to(&mut drive)?;
///     match o.phase {
///         ProbePhase::Holding => { holding.get_or_insert(k); }
///         ProbePhase::Probing => { probing.get_or_insert(k); }
///         ProbePhase::Idle => {}
///     }
/// }
/// // the probe starts on the left wheel after 0.3 s (300 periods) of it heavier
/// assert_eq!(probing.unwrap() - holding.unwrap(), 299);
/// assert_eq!(probe.wheel(), Some(Side::Left));
/// # }
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlopeProbe<T> {
    params: ProbeParams<T>,
    /// one estimator per wheel (its own nominal motor)
    estimators: [SlopeEstimator<T>; 2],
    sample_time: T,
    hold_samples: u32,
    /// Ts/τ_v
    voltage_alpha: T,
    /// ρ Ts
    gain_alpha: T,
    /// 1/(Kp·2A)
    inv_swing: T,
    /// min(V_max, −V_min)
    loop_limit: T,
    /// r/n
    wheel_per_motor: T,
    half_track: T,
    run: ProbeRun<T>,
}

impl<T: Real> SlopeProbe<T> {
    /// The probe for a drive with settings `drive`: idle, no dither.
    ///
    /// # Errors
    /// [`Error::OutOfRange`] naming `"slip"` for a drive without a slip model (the measured
    /// slope sets the slip model's curve, [`DriveController::set_traction_slope`]: without
    /// one it would do nothing); see [`ProbeParams::validate`]; [`SlopeEstimator::new`]'s
    /// errors for either wheel;
    /// [`Error::OutOfRange`] naming `"voltage_time_constant"` (shorter than the sample time)
    /// or `"gain_rate"` (ρ·Ts above 1); [`Error::NonPositive`] naming `"kp"` for a speed loop
    /// without a proportional gain (the headroom gain divides by it).
    pub fn new(params: ProbeParams<T>, drive: &DriveParams<T>) -> Result<Self, Error> {
        if drive.slip.is_none() {
            return Err(Error::OutOfRange {
                name: "slip",
                expected: "a slip model in the drive (the measured slope sets its curve)",
            });
        }
        params.validate()?;
        let estimators = [
            SlopeEstimator::new(params.slope_params(drive, Side::Left))?,
            SlopeEstimator::new(params.slope_params(drive, Side::Right))?,
        ];
        let ts = drive.sample_time;
        let voltage_alpha = ts / params.voltage_time_constant;
        if voltage_alpha > T::one() {
            return Err(Error::OutOfRange {
                name: "voltage_time_constant",
                expected: "at least the sample time",
            });
        }
        let gain_alpha = params.gain_rate * ts;
        if gain_alpha > T::one() {
            return Err(Error::OutOfRange {
                name: "gain_rate",
                expected: "at most 1/Ts",
            });
        }
        drive.geometry.validate()?;
        let kp = positive(drive.speed.kp, "kp")?;
        let w = drive.geometry.wheel;
        let loop_limit = finite(drive.speed.voltage_max, "voltage_max")?
            .min(-finite(drive.speed.voltage_min, "voltage_min")?);
        Ok(Self {
            params,
            estimators,
            sample_time: ts,
            hold_samples: samples(params.hold, ts).max(1),
            voltage_alpha,
            gain_alpha,
            inv_swing: T::one() / (kp * c::<T>(2.0) * params.dither.amplitude),
            loop_limit,
            wheel_per_motor: w.radius / w.gear_ratio,
            half_track: drive.geometry.half_track,
            run: ProbeRun {
                gain: T::one(),
                ..ProbeRun::default()
            },
        })
    }

    /// The settings.
    pub fn params(&self) -> &ProbeParams<T> {
        &self.params
    }

    /// The side being probed, if any.
    pub fn wheel(&self) -> Option<Side> {
        self.run.active
    }

    /// The dither for the next period, (left, right), motor rad/s.
    pub fn dither(&self) -> [T; 2] {
        self.run.dither
    }

    /// Back to idle, without dither (the drive's traction slopes are the caller's to clear).
    pub fn reset(&mut self) {
        self.run = ProbeRun {
            gain: T::one(),
            ..ProbeRun::default()
        };
        for e in &mut self.estimators {
            e.reset();
        }
    }

    /// Adds the dither to the path's references of `input` (see the injection above); no
    /// change while not probing.
    ///
    /// ```
    /// # #[cfg(feature = "sim")] {
    /// # use terrain_observer::sim::ground::slip_params;
    /// use terrain_observer::drive::slope::{ProbeParams, SlopeProbe};
    /// use terrain_observer::{TwoWheelInput, DriveParams};
    /// let p = DriveParams::<f64>::platform().robust(slip_params());
    /// let probe = SlopeProbe::new(ProbeParams::platform(), &p)?;
    /// let mut input = TwoWheelInput { speed_reference: 0.3, ..TwoWheelInput::default() };
    /// probe.apply(&mut input);
    /// assert_eq!(input.speed_reference, 0.3);
    /// # }
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn apply(&self, input: &mut TwoWheelInput<T>) {
        self.dither_references(&mut input.speed_reference, &mut input.yaw_rate_reference);
    }

    /// The injection on the path's references v* (m/s) and ψ̇* (rad/s); no change while
    /// not probing.
    #[inline(always)]
    pub(crate) fn dither_references(&self, speed_reference: &mut T, yaw_rate_reference: &mut T) {
        let [dl, dr] = self.run.dither;
        if dl == T::zero() && dr == T::zero() {
            return;
        }
        let half: T = c(0.5);
        let k = self.wheel_per_motor;
        *speed_reference += k * half * (dl + dr);
        *yaw_rate_reference += k * half * (dr - dl) / self.half_track;
    }

    /// One period, after the drive's step: the gating on the drive's torque controller, the
    /// wheels' voltages, and the probed wheel's lock-in of this period's T̂ and encoder speed
    /// (from `out` and `input`, the input the drive stepped with); the dither for the next
    /// period and what to set on the drive.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"left_speed"`, `"right_speed"` or `"supply_voltage"` (of
    /// `input`), `"left_voltage"`, `"right_voltage"`, `"left_torque"` or `"right_torque"`
    /// (of `out`); no state changes then.
    #[inline(always)]
    pub fn update(
        &mut self,
        out: &TwoWheelOutput<T>,
        input: &TwoWheelInput<T>,
    ) -> Result<ProbeOutput<T>, Error> {
        let sample = ProbeSample {
            speed: [
                finite(input.left_speed, "left_speed")?,
                finite(input.right_speed, "right_speed")?,
            ],
            supply: input
                .supply_voltage
                .map(|v| finite(v, "supply_voltage"))
                .transpose()?,
            voltage: [
                finite(out.left.speed.voltage, "left_voltage")?,
                finite(out.right.speed.voltage, "right_voltage")?,
            ],
            torque: [
                finite(out.left.observer.torque, "left_torque")?,
                finite(out.right.observer.torque, "right_torque")?,
            ],
            heavier: out.torque.acting_heavier(),
        };
        let eval = self.compute(&sample);
        self.check(&eval)?;
        self.commit(&eval);
        Ok(eval.out)
    }

    /// The sample's own check, by the side-level names: `"torque"`, `"speed"`, `"voltage"`
    /// and `"supply_voltage"`.
    #[inline(always)]
    pub(crate) fn check_sample(sample: &ProbeSample<T>) -> Result<(), Error> {
        let [t, w, v] = [sample.torque, sample.speed, sample.voltage];
        for (x, name) in [(t, "torque"), (w, "speed"), (v, "voltage")] {
            finite(x[0], name)?;
            finite(x[1], name)?;
        }
        if let Some(v) = sample.supply {
            finite(v, "supply_voltage")?;
        }
        Ok(())
    }

    /// One period's arithmetic on a checked sample, without a state change.
    #[inline(always)]
    pub(crate) fn compute(&self, sample: &ProbeSample<T>) -> ProbeEval<T> {
        let mut run = self.run;
        for (v, x) in run.voltage.iter_mut().zip(sample.voltage) {
            *v += self.voltage_alpha * (x.abs() - *v);
        }
        let gate = self.gate(&mut run, sample.heavier);
        let (command, headroom, finished, estimator) = self.probe(
            &mut run,
            gate.started,
            gate.command,
            (sample.torque, sample.speed),
            sample.supply,
        );
        let (held, holding) = (gate.held, gate.holding);
        let (phase, wheel) = match (run.active, holding) {
            (Some(s), _) => (ProbePhase::Probing, Some(s)),
            (None, Some(s)) => (ProbePhase::Holding, Some(s)),
            (None, None) => (ProbePhase::Idle, None),
        };
        let out = ProbeOutput {
            phase,
            wheel,
            held,
            voltage: run.voltage,
            headroom,
            gain: run.gain,
            dither: run.dither,
            finished,
            estimate: run.estimate,
            command,
        };
        ProbeEval {
            out,
            run,
            estimator,
        }
    }

    /// Whether `eval` may be committed: the gain the probed wheel's estimator was fed is
    /// finite and its lock-in sums stayed finite (the estimator's own check; the torque
    /// and speed are the sample's, checked by the drive).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"gain"`, `"torque"` or `"speed"`.
    #[inline(always)]
    pub(crate) fn check(&self, eval: &ProbeEval<T>) -> Result<(), Error> {
        if let Some((_, state)) = &eval.estimator {
            finite(eval.run.gain, "gain")?;
            super::lockin::sums_finite(state)?;
        }
        Ok(())
    }

    /// Takes in a checked period.
    #[inline(always)]
    pub(crate) fn commit(&mut self, eval: &ProbeEval<T>) {
        self.run = eval.run;
        if let Some((w, state)) = &eval.estimator {
            self.estimators[*w].commit(state);
        }
    }

    /// The gating of one period on the drive's heavier side `heavier`: a probe starts after
    /// `hold` s of one heavier side and ends after `hold` s without it (in `run`).
    #[inline(always)]
    fn gate(&self, run: &mut ProbeRun<T>, heavier: Option<Side>) -> Gate<T> {
        let mut command = SlopeCommand::Keep;
        let mut held = T::zero();
        let mut holding = None;
        // the estimator a probe starts on this period, reset when the period commits
        let mut started = None;
        match run.active {
            Some(side) => {
                run.gone = if heavier == Some(side) {
                    0
                } else {
                    run.gone.saturating_add(1)
                };
                held = c::<T>(f64::from(run.gone)) * self.sample_time;
                if run.gone >= self.hold_samples {
                    command = SlopeCommand::Clear { side };
                    *run = ProbeRun {
                        voltage: run.voltage,
                        gain: T::one(),
                        ..ProbeRun::default()
                    };
                }
            }
            None => {
                for (w, side) in [Side::Left, Side::Right].into_iter().enumerate() {
                    run.held[w] = if heavier == Some(side) {
                        run.held[w].saturating_add(1)
                    } else {
                        0
                    };
                    if run.held[w] > 0 {
                        holding = Some(side);
                        held = c::<T>(f64::from(run.held[w])) * self.sample_time;
                    }
                    if run.held[w] >= self.hold_samples && run.active.is_none() {
                        run.active = Some(side);
                        run.gone = 0;
                        run.gain = T::one();
                        run.estimate = SlopeEstimate::default();
                        started = Some(w);
                    }
                }
            }
        }
        Gate {
            command,
            held,
            holding,
            started,
        }
    }

    /// The probed wheel's period (in `run`): the headroom gain, the estimator fed this
    /// period's T̂ and ω (`started`: the estimator a probe starts on, from its start), and
    /// the command its finished window gives (`command` otherwise); (command, headroom,
    /// finished, the probed estimator and its next state).
    #[inline(always)]
    #[allow(clippy::type_complexity)]
    fn probe(
        &self,
        run: &mut ProbeRun<T>,
        started: Option<usize>,
        mut command: SlopeCommand<T>,
        (torque, speed): ([T; 2], [T; 2]),
        supply: Option<T>,
    ) -> (SlopeCommand<T>, T, bool, Option<(usize, SlopeState<T>)>) {
        let mut headroom = T::zero();
        let mut finished = false;
        let mut next = None;
        if let Some(side) = run.active {
            let w = side.index();
            let mut limit = self.loop_limit;
            if let Some(supply) = supply {
                limit = limit.min(supply);
            }
            headroom = self.params.voltage_margin * limit - run.voltage[w];
            let target = clamp(headroom * self.inv_swing, T::zero(), T::one());
            run.gain += self.gain_alpha * (target - run.gain);
            let estimator = &self.estimators[w];
            let from = if started == Some(w) {
                estimator.fresh()
            } else {
                estimator.state()
            };
            let (o, state) = estimator.compute_on(from, torque[w], speed[w], run.gain);
            next = Some((w, state));
            run.dither = [T::zero(); 2];
            run.dither[w] = o.dither;
            run.estimate = o.estimate;
            finished = o.finished;
            if o.finished {
                command = match o.estimate.verdict {
                    SlopeVerdict::Measured
                        if o.estimate.slope.is_finite() && o.estimate.slope > T::zero() =>
                    {
                        SlopeCommand::Set {
                            side,
                            slope: o.estimate.slope,
                        }
                    }
                    SlopeVerdict::Firm => SlopeCommand::Clear { side },
                    _ => SlopeCommand::Keep,
                };
            }
        }
        (command, headroom, finished, next)
    }
}

/// One period's side-level signals a [`SlopeProbe`] reads, (left, right).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ProbeSample<T> {
    /// The side's reaction torque T̂, N·m at the motor.
    pub(crate) torque: [T; 2],
    /// The side's encoder speed, motor rad/s.
    pub(crate) speed: [T; 2],
    /// The side's voltage (of its wheel at the largest |V|), V.
    pub(crate) voltage: [T; 2],
    /// The measured supply, V (`None` if it is not measured).
    pub(crate) supply: Option<T>,
    /// The side the torque controller reads heavier while active.
    pub(crate) heavier: Option<Side>,
}

/// One period of a [`SlopeProbe`], computed but not yet taken in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct ProbeEval<T> {
    /// The period's output.
    pub(crate) out: ProbeOutput<T>,
    run: ProbeRun<T>,
    /// the probed wheel's estimator and its next state
    estimator: Option<(usize, SlopeState<T>)>,
}

/// The gating's result for one period.
struct Gate<T> {
    /// what to set on the drive (a probe that ended clears its side)
    command: SlopeCommand<T>,
    /// how long the side being held or probed has been (or not been) the heavier, s
    held: T,
    /// the side being held toward a probe, if any
    holding: Option<Side>,
    /// the wheel whose probe starts this period
    started: Option<usize>,
}

#[cfg(test)]
mod tests {
    use super::super::lockin::tests::run_synthetic_log;
    use super::*;
    use crate::drive::params::DriveParams;
    use approx::assert_relative_eq;
    use std::vec::Vec;

    use crate::drive::WheelOutput;
    use crate::torque_diff::TorqueDiffOutput;

    /// A drive's output with `heavier` shown (active), the observers' torques and the
    /// voltages.
    fn drive_out<T: Real>(
        heavier: Option<Side>,
        torque: [T; 2],
        volts: [T; 2],
    ) -> TwoWheelOutput<T> {
        let wheel = |t: T, v: T| {
            let mut w = WheelOutput::<T>::default();
            w.observer.torque = t;
            w.speed.voltage = v;
            w
        };
        TwoWheelOutput {
            left: wheel(torque[0], volts[0]),
            right: wheel(torque[1], volts[1]),
            torque: TorqueDiffOutput {
                active: heavier.is_some(),
                heavier,
                ..TorqueDiffOutput::default()
            },
            correction_enabled: true,
            faults: Default::default(),
            baseline: None,
            heading: None,
            gyro: None,
        }
    }

    fn drive_in<T: Real>(speed: [T; 2]) -> TwoWheelInput<T> {
        TwoWheelInput {
            speed_reference: c(0.3),
            left_speed: speed[0],
            right_speed: speed[1],
            supply_voltage: Some(c(12.0)),
            ..TwoWheelInput::default()
        }
    }

    fn probe<T: Real>(p: ProbeParams<T>) -> SlopeProbe<T> {
        SlopeProbe::new(
            p,
            &DriveParams::platform().robust(crate::drive::slip::sand_and_cement()),
        )
        .unwrap()
    }

    fn waits_the_hold_then_dithers_the_heavier_wheel_alone<T: Real>() {
        let mut pr = probe(ProbeParams::<T>::platform());
        let (tq, v) = ([c(0.03), c(0.02)], [c(6.0), c(5.0)]);
        let input = drive_in([c(60.0), c(60.0)]);
        // 0.3 s = 300 periods of the right side heavier
        for k in 1..300 {
            let o = pr
                .update(&drive_out(Some(Side::Right), tq, v), &input)
                .unwrap();
            assert_eq!(o.phase, ProbePhase::Holding);
            assert_eq!(o.wheel, Some(Side::Right));
            assert_relative_eq!(
                o.held,
                c::<T>(f64::from(k) * 1e-3),
                max_relative = c::<T>(1e-5)
            );
            assert_eq!(o.dither, [T::zero(); 2]);
        }
        let mut o = pr
            .update(&drive_out(Some(Side::Right), tq, v), &input)
            .unwrap();
        assert_eq!(o.phase, ProbePhase::Probing);
        assert_eq!(pr.wheel(), Some(Side::Right));
        // past the ramp-in (0.1 s) the right wheel's dither is on, the left's never
        let mut peak = T::zero();
        for _ in 0..800 {
            o = pr
                .update(&drive_out(Some(Side::Right), tq, v), &input)
                .unwrap();
            assert_eq!(o.dither[0], T::zero());
            peak = peak.max(o.dither[1].abs());
            assert_eq!(o.command, SlopeCommand::Keep);
        }
        // two tones of amplitude A at full gain: a peak between A and 2A
        let a = pr.params().dither.amplitude;
        assert!(peak > a && peak <= a + a, "{peak:?}");
        // a period without the side changes nothing yet; another side held alone neither
        let o = pr.update(&drive_out(None, tq, v), &input).unwrap();
        assert_eq!((o.phase, o.wheel), (ProbePhase::Probing, Some(Side::Right)));
    }

    #[test]
    fn the_probe_waits_the_hold_then_dithers_the_heavier_wheel_alone_in_both_precisions() {
        waits_the_hold_then_dithers_the_heavier_wheel_alone::<f64>();
        waits_the_hold_then_dithers_the_heavier_wheel_alone::<f32>();
    }

    fn stops_and_clears_once_the_side_is_gone<T: Real>() {
        let mut pr = probe(ProbeParams {
            hold: c(0.01),
            ..ProbeParams::<T>::platform()
        });
        let (tq, v) = ([c(0.03), c(0.02)], [c(6.0), c(5.0)]);
        let input = drive_in([c(60.0), c(60.0)]);
        for _ in 0..1000 {
            pr.update(&drive_out(Some(Side::Left), tq, v), &input)
                .unwrap();
        }
        assert_eq!(pr.wheel(), Some(Side::Left));
        // the other side heavier for 10 periods: the probe stops and clears the left slope
        for _ in 0..9 {
            let o = pr
                .update(&drive_out(Some(Side::Right), tq, v), &input)
                .unwrap();
            assert_eq!(o.phase, ProbePhase::Probing);
        }
        let o = pr
            .update(&drive_out(Some(Side::Right), tq, v), &input)
            .unwrap();
        assert_eq!(o.command, SlopeCommand::Clear { side: Side::Left });
        assert_eq!((o.phase, o.wheel), (ProbePhase::Idle, None));
        assert_eq!(o.dither, [T::zero(); 2]);
        assert_eq!(o.gain, T::one());
        // and the right side needs its own hold
        let o = pr
            .update(&drive_out(Some(Side::Right), tq, v), &input)
            .unwrap();
        assert_eq!((o.phase, o.wheel), (ProbePhase::Holding, Some(Side::Right)));
        let mut input = drive_in([c(60.0), c(60.0)]);
        pr.apply(&mut input);
        assert_eq!(input.speed_reference, c(0.3));
    }

    #[test]
    fn the_probe_stops_and_clears_the_slope_once_the_side_is_gone_for_the_hold_in_both_precisions()
    {
        stops_and_clears_once_the_side_is_gone::<f64>();
        stops_and_clears_once_the_side_is_gone::<f32>();
    }

    fn gain_follows_the_headroom<T: Real>() {
        // |V| unfiltered (τ_v = Ts): room = 0.95·12 − 10.4 = 1 V, target 1/(Kp·2·A) with the
        // robust mode's Kp
        let mut pr = probe(ProbeParams {
            hold: T::zero(),
            voltage_time_constant: c(1e-3),
            ..ProbeParams::<T>::platform()
        });
        let input = drive_in([c(60.0), c(60.0)]);
        let out = drive_out(Some(Side::Left), [c(0.03), c(0.02)], [c(-10.4), c(5.0)]);
        let mut o = pr.update(&out, &input).unwrap();
        assert_relative_eq!(o.headroom, c::<T>(1.0), max_relative = c::<T>(1e-5));
        assert_relative_eq!(o.voltage[0], c::<T>(10.4), max_relative = c::<T>(1e-6));
        for _ in 1..500 {
            o = pr.update(&out, &input).unwrap();
        }
        // g = g* + (1 − g*)(1 − 0.002)^500
        let kp = DriveParams::<T>::platform()
            .robust(crate::drive::slip::sand_and_cement())
            .speed
            .kp;
        let target = T::one() / (kp * c(2.0) * pr.params().dither.amplitude);
        assert!(target < T::one(), "{target:?}");
        let g = target + (T::one() - target) * c::<T>(0.998_f64.powi(500));
        assert_relative_eq!(o.gain, g, max_relative = c::<T>(1e-4));
        // a supply sagging below the loop's limit narrows the room: none left at 10 V
        let sag = TwoWheelInput {
            supply_voltage: Some(c(10.0)),
            ..input
        };
        let before = o.gain;
        let o = pr.update(&out, &sag).unwrap();
        assert!(o.headroom < T::zero());
        assert!(o.gain < before);
    }

    #[test]
    fn the_dither_gain_follows_the_voltage_headroom_in_both_precisions() {
        gain_follows_the_headroom::<f64>();
        gain_follows_the_headroom::<f32>();
    }

    #[test]
    fn the_dither_enters_the_references_as_each_wheels_own_speed() {
        let p = DriveParams::<f64>::platform().robust(crate::drive::slip::sand_and_cement());
        let mut pr = probe(ProbeParams::<f64> {
            hold: 0.0,
            dither: DitherParams {
                settle: 0.0,
                ..DitherParams::platform()
            },
            ..ProbeParams::platform()
        });
        let out = drive_out(Some(Side::Left), [0.03, 0.02], [6.0, 5.0]);
        let base = drive_in([60.0, 60.0]);
        for _ in 0..7 {
            pr.update(&out, &base).unwrap();
        }
        let d = pr.dither();
        assert!(d[0].abs() > 1.0 && d[1] == 0.0, "{d:?}");
        let mut input = base;
        pr.apply(&mut input);
        let (l0, r0) = p
            .geometry
            .wheel_references(base.speed_reference, base.yaw_rate_reference);
        let (l, r) = p
            .geometry
            .wheel_references(input.speed_reference, input.yaw_rate_reference);
        assert_relative_eq!(l - l0, d[0], max_relative = 1e-12);
        assert!((r - r0).abs() < 1e-12);
    }

    /// The probe on the left wheel, its measurements those of a contact with stiffness `k`
    /// and reflected body `m` from its start: the command at the first window's end.
    fn probe_synthetic(pr: &mut SlopeProbe<f64>, k: f64, m: f64) -> ProbeOutput<f64> {
        let mut est = pr.estimators[0];
        est.reset();
        // the estimator's own signals, one sample behind the probe's start
        let n = est.settle_samples + est.window_samples;
        let mut log = Vec::new();
        let mut copy = est;
        let _ = run_synthetic_log(&mut copy, k, m, n, &mut log);
        let mut o = ProbeOutput::default();
        for &(t, w) in &log {
            let input = drive_in([w, 60.0]);
            o = pr
                .update(&drive_out(Some(Side::Left), [t, 0.02], [6.0, 5.0]), &input)
                .unwrap();
            if o.finished {
                break;
            }
        }
        o
    }

    #[test]
    fn a_measured_window_sets_the_slope_and_a_firm_one_clears_it() {
        let m = 1.75 * 0.05 * 0.05 * 0.9 / 100.0;
        let mut pr = probe(ProbeParams {
            hold: 0.0,
            ..ProbeParams::platform()
        });
        let o = probe_synthetic(&mut pr, 2e-3, m);
        assert!(o.finished);
        // D = k ω n/(r N), the drive's N = 13 N
        let d = 2e-3 * 50.0 * 10.0 / (0.05 * 13.0);
        match o.command {
            SlopeCommand::Set { side, slope } => {
                assert_eq!(side, Side::Left);
                assert_relative_eq!(slope, d, max_relative = 1e-3);
            }
            c => panic!("{c:?}"),
        }
        let mut drive = DriveController::<f64>::new(
            DriveParams::platform().robust(crate::drive::slip::sand_and_cement()),
        )
        .unwrap();
        o.command.apply_to(&mut drive).unwrap();
        assert_eq!(drive.traction_slope(Side::Left), Some(o.estimate.slope));
        // firm ground (the mass given, the stiffness past the tones' reach)
        let mut pr = probe(ProbeParams {
            hold: 0.0,
            dither: DitherParams {
                contact_mass: Some(1.75),
                ..DitherParams::platform()
            },
            ..ProbeParams::platform()
        });
        let o = probe_synthetic(&mut pr, 50.0, m / 0.9);
        assert_eq!(o.estimate.verdict, SlopeVerdict::Firm);
        assert_eq!(o.command, SlopeCommand::Clear { side: Side::Left });
        o.command.apply_to(&mut drive).unwrap();
        assert_eq!(drive.traction_slope(Side::Left), None);
    }

    fn refuses_a_non_finite_input<T: Real>() {
        let mut pr = probe(ProbeParams {
            hold: T::zero(),
            ..ProbeParams::<T>::platform()
        });
        let out = drive_out(Some(Side::Left), [c(0.03), c(0.02)], [c(6.0), c(5.0)]);
        let input = drive_in([c(60.0), c(60.0)]);
        for _ in 0..600 {
            pr.update(&out, &input).unwrap();
        }
        let before = pr;
        let nan: T = c(f64::NAN);
        let mut bad_out = out;
        bad_out.right.observer.torque = nan;
        assert_eq!(
            pr.update(&bad_out, &input),
            Err(Error::NonFinite {
                name: "right_torque"
            })
        );
        let mut bad_out = out;
        bad_out.left.speed.voltage = c(f64::INFINITY);
        assert_eq!(
            pr.update(&bad_out, &input),
            Err(Error::NonFinite {
                name: "left_voltage"
            })
        );
        for (bad, name) in [
            (
                TwoWheelInput {
                    left_speed: nan,
                    ..input
                },
                "left_speed",
            ),
            (
                TwoWheelInput {
                    supply_voltage: Some(nan),
                    ..input
                },
                "supply_voltage",
            ),
        ] {
            assert_eq!(pr.update(&out, &bad), Err(Error::NonFinite { name }));
        }
        assert_eq!(pr, before);
    }

    #[test]
    fn a_non_finite_input_to_the_probe_is_refused_and_changes_nothing_in_both_precisions() {
        refuses_a_non_finite_input::<f64>();
        refuses_a_non_finite_input::<f32>();
    }

    #[test]
    fn bad_probe_settings_are_named() {
        let p = ProbeParams::<f64>::platform();
        let d = DriveParams::<f64>::platform().robust(crate::drive::slip::sand_and_cement());
        let bad = |q: ProbeParams<f64>| SlopeProbe::new(q, &d).unwrap_err();
        // the dither's own checks (DitherParams::validate), and the bound on f2 the drive's
        // sample time sets
        assert!(matches!(
            bad(ProbeParams {
                dither: DitherParams {
                    frequencies: [12.0, 6.0],
                    ..p.dither
                },
                ..p
            }),
            Error::OutOfRange {
                name: "frequencies",
                ..
            }
        ));
        assert!(matches!(
            bad(ProbeParams {
                dither: DitherParams {
                    frequencies: [6.0, 400.0],
                    window: 10.0,
                    ..p.dither
                },
                ..p
            }),
            Error::OutOfRange {
                name: "frequencies",
                ..
            }
        ));
        assert_eq!(
            bad(ProbeParams {
                hold: f64::NAN,
                ..p
            }),
            Error::NonFinite { name: "hold" }
        );
        assert!(matches!(
            bad(ProbeParams {
                voltage_margin: 1.2,
                ..p
            }),
            Error::OutOfRange {
                name: "voltage_margin",
                ..
            }
        ));
        assert!(matches!(
            bad(ProbeParams {
                voltage_time_constant: 1e-4,
                ..p
            }),
            Error::OutOfRange {
                name: "voltage_time_constant",
                ..
            }
        ));
        assert!(matches!(
            bad(ProbeParams {
                gain_rate: 2e3,
                ..p
            }),
            Error::OutOfRange {
                name: "gain_rate",
                ..
            }
        ));
        assert_eq!(
            bad(ProbeParams {
                gain_rate: 0.0,
                ..p
            }),
            Error::NonPositive { name: "gain_rate" }
        );
        let mut no_kp = d;
        no_kp.speed.kp = 0.0;
        assert_eq!(
            SlopeProbe::new(p, &no_kp).unwrap_err(),
            Error::NonPositive { name: "kp" }
        );
    }
}
