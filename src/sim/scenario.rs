//! The scenario runner: the drive controller at its control period, the plant in sub-steps,
//! sensors in between, a trace of every signal and the run's metrics.

use super::gyro::{GyroFault, GyroModel, SimGyro};
use super::log::LogRow;
use super::map::TerrainMap;
use super::replay::surface_name;
use super::robot::{Contact, Robot, RobotParams, RobotState};
use super::sensors::{Measurement, SensorParams, Sensors};
use crate::drive::params::DriveParams;
use crate::drive::slope::{ProbeParams, SlopeProbe};
use crate::drive::{DriveController, TwoWheelInput, TwoWheelOutput};
use crate::error::{Error, finite, non_negative, positive};
use crate::real::clamp;
use crate::terrain::Surface;

/// A run's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Scenario {
    /// The plant.
    pub robot: RobotParams,
    /// The sensors.
    pub sensors: SensorParams,
    /// The controller (its sample time is the control period).
    pub controller: DriveParams<f64>,
    /// Whether the torque-difference correction is on ("with algorithm").
    pub correction: bool,
    /// Forward speed reference, m/s (reached by a linear ramp).
    pub speed: f64,
    /// Duration of the start-up ramp of the speed reference, s.
    pub ramp_time: f64,
    /// The run ends when x reaches this, m ...
    pub distance: f64,
    /// ... or after this long, s.
    pub max_time: f64,
    /// Plant sub-steps per control period.
    pub sub_steps: u32,
    /// The supply: the motors get the commanded voltage clamped to ±its voltage.
    pub supply: Supply,
    /// A calibration window (start, end) in s, on uniform ground: the controller measures its
    /// torque-difference offset there ([`DriveController::start_calibration`]). `None`: none.
    pub calibration: Option<(f64, f64)>,
    /// The motor drivers' errors: what reaches each motor is not exactly what was commanded.
    pub driver: Driver,
    /// A [`SlopeProbe`] on the controller (built from `controller`), run each period as a
    /// user runs it: its dither added to the input, the drive stepped, the probe updated with
    /// the drive's output and its command carried out. `None`: none. The drive log holds the
    /// dithered references but not the slopes set, so such a run does not replay bit for bit.
    pub slope_probe: Option<ProbeParams<f64>>,
    /// A yaw-rate gyro on the robot and the fault injected into it ([`SimGyro`]): the plant's
    /// yaw rate at the start of each period goes through [`SimGyro::read`] into the drive's
    /// `yaw_rate`. With a gyro and a controller with one ([`DriveParams::gyro`]), the run
    /// begins with the robot at rest for the controller's `still_time` (the drive's
    /// standstill calibration). Time is counted from the end of that standstill: the trace's
    /// and the log's `t_s` are negative during it, and the speed ramp, the calibration
    /// window, the supply's sag, the gyro's fault times (from its first reading, i.e. from
    /// the standstill's start), `max_time` and every metric but `energy_j` start at t = 0.
    /// `None`: no gyro, no standstill. The drive log does not hold the gyro's samples: such a
    /// run does not replay.
    pub gyro: Option<(GyroModel, GyroFault)>,
}

/// The motor drivers (H-bridges) of both wheels, (left, right):
///
/// ```text
/// V_motor = clamp(g·V_cmd − d·sgn(V_cmd), ±V_supply)      g: gain (1 = exact), d: drop (V, ≥ 0)
/// ```
///
/// A real bridge loses a few tenths of a volt across its switches and its PWM gain is off by a
/// few percent; the controller does not know either.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Driver {
    /// Voltage gain g of each driver.
    pub gain: [f64; 2],
    /// Voltage drop d of each driver, V.
    pub drop: [f64; 2],
}

impl Driver {
    /// Exact drivers: gain 1, no drop.
    pub const IDEAL: Driver = Driver {
        gain: [1.0; 2],
        drop: [0.0; 2],
    };

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming `"gain"`; [`Error::NonFinite`]
    /// or [`Error::Negative`] naming `"drop"`.
    pub fn validate(&self) -> Result<(), Error> {
        for k in 0..2 {
            positive(self.gain[k], "gain")?;
            non_negative(self.drop[k], "drop")?;
        }
        Ok(())
    }

    /// The voltage wheel `k` (0 left, 1 right) gets for a command `v` (V), before the supply
    /// limit: g·v − d·sgn(v), never past zero.
    ///
    /// ```
    /// use terrain_observer::sim::Driver;
    /// let d = Driver { gain: [1.02, 1.0], drop: [0.3, 0.0] };
    /// approx::assert_relative_eq!(d.apply(0, 6.0), 1.02 * 6.0 - 0.3);
    /// assert_eq!(d.apply(0, -0.1), 0.0); // below the drop: nothing
    /// ```
    pub fn apply(&self, k: usize, v: f64) -> f64 {
        let a = (self.gain[k] * v.abs() - self.drop[k]).max(0.0);
        if v < 0.0 { -a } else { a }
    }
}

/// The battery: its voltage, and an optional sag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Supply {
    /// Nominal voltage, V.
    pub voltage: f64,
    /// A sag to `sag_voltage` from `sag_from_s` to `sag_to_s` (s); none if `sag_to_s` ≤ `sag_from_s`.
    pub sag_from_s: f64,
    /// End of the sag, s.
    pub sag_to_s: f64,
    /// The voltage during the sag, V.
    pub sag_voltage: f64,
    /// Whether the controller measures the supply (passes it as `supply_voltage`).
    pub measured: bool,
}

impl Supply {
    /// A steady supply of `voltage` volts, measured by the controller.
    pub fn steady(voltage: f64) -> Self {
        Self {
            voltage,
            sag_from_s: 0.0,
            sag_to_s: 0.0,
            sag_voltage: voltage,
            measured: true,
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonPositive`] or [`Error::NonFinite`] naming `"voltage"` or `"sag_voltage"`
    /// (a sag to 0 V is refused: use a small positive voltage); [`Error::NonFinite`] naming
    /// `"sag_from_s"` or `"sag_to_s"`.
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.voltage, "voltage")?;
        positive(self.sag_voltage, "sag_voltage")?;
        finite(self.sag_from_s, "sag_from_s")?;
        finite(self.sag_to_s, "sag_to_s")?;
        Ok(())
    }

    /// The voltage available at time `t` (s).
    pub fn at(&self, t: f64) -> f64 {
        if t >= self.sag_from_s && t < self.sag_to_s {
            self.sag_voltage
        } else {
            self.voltage
        }
    }
}

impl Scenario {
    /// The paper's experiment on the simulated platform: 0.3 m/s along the x axis for 3 m,
    /// 1 kHz control with [`DriveParams::platform`], 1 plant sub-step (the implicit
    /// contact step of [`Robot`] needs no more; see its module docs), default
    /// sensors, correction on.
    pub fn platform() -> Self {
        Self {
            robot: RobotParams::platform(),
            sensors: SensorParams::default(),
            controller: DriveParams::platform(),
            correction: true,
            speed: 0.3,
            ramp_time: 0.5,
            distance: 3.0,
            max_time: 30.0,
            sub_steps: 1,
            supply: Supply::steady(12.0),
            calibration: None,
            driver: Driver::IDEAL,
            slope_probe: None,
            gyro: None,
        }
    }

    /// Checks every setting: the robot, the sensors, the controller, the supply, the slope
    /// probe, and the run's own fields.
    ///
    /// # Errors
    /// The part's error (the slope probe's: [`SlopeProbe::new`]), or [`Error::NonPositive`] naming `"sub_steps"`, `"speed"`,
    /// `"distance"` or `"max_time"`; [`Error::Negative`] naming `"ramp_time"`;
    /// [`Error::OutOfRange`] naming `"calibration"` for a window that does not run forward
    /// from t ≥ 0.
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::sim::Scenario;
    /// assert!(Scenario::platform().validate().is_ok());
    /// let bad = Scenario { calibration: Some((2.0, 1.0)), ..Scenario::platform() };
    /// assert!(matches!(bad.validate(), Err(Error::OutOfRange { name: "calibration", .. })));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        self.robot.validate()?;
        self.sensors.validate()?;
        self.controller.validate()?;
        self.supply.validate()?;
        self.driver.validate()?;
        if let Some(p) = self.slope_probe {
            SlopeProbe::new(p, &self.controller)?;
        }
        if let Some((model, fault)) = self.gyro {
            SimGyro::new(model, fault)?;
        }
        check_run(
            self.sub_steps,
            self.speed,
            self.ramp_time,
            self.distance,
            self.max_time,
        )?;
        if let Some((from, to)) = self.calibration {
            if !(from >= 0.0 && to > from && to.is_finite()) {
                return Err(Error::OutOfRange {
                    name: "calibration",
                    expected: "a window (from, to) with 0 ≤ from < to, finite",
                });
            }
        }
        Ok(())
    }

    /// Runs the scenario over `map`; with `trace`, one [`TraceRow`] and one [`LogRow`] (what
    /// the controller consumed and commanded, for [`replay`](super::replay)) per control
    /// period.
    ///
    /// # Errors
    /// A refused setting (see [`validate`](Self::validate)), or a refusal of the controller
    /// or the plant during the run (which a finite plant does not cause).
    pub fn run<M: TerrainMap + ?Sized>(&self, map: &M, trace: bool) -> Result<RunResult, Error> {
        self.validate()?;
        let ts = self.controller.sample_time;
        let h = ts / f64::from(self.sub_steps);
        let mut robot = Robot::new(self.robot, h)?;
        let mut drive = DriveController::new(self.controller)?;
        drive.set_correction(self.correction);
        let mut probe = match self.slope_probe {
            Some(p) => Some(SlopeProbe::new(p, &self.controller)?),
            None => None,
        };
        let mut sensors = Sensors::new(self.sensors)?;
        let mut gyro = sim_gyro(self.gyro)?;
        // with a gyro, the drive's standstill calibration before the run (t < 0)
        let still = standstill_periods(self.gyro, &self.controller);
        let (mut rows, mut log) = (Vec::new(), Vec::new());
        if trace {
            let n = (self.max_time / ts).min(1e6) as usize;
            rows.reserve(n);
            log.reserve(n);
        }
        let mut calibrating = false;
        let mut m = Metrics::default();
        let mut errors = TorqueErrors::default();
        let steps = (self.max_time / ts).ceil() as u64;
        let mut k = 0u64;
        while k < steps + still && robot.state().x < self.distance {
            let t = period_time(k, still, ts);
            self.calibrate(k, still, &mut drive, &mut calibrating, &mut m)?;
            let mut input = self.drive_input(&sensors.read(robot.state(), ts), t);
            if let Some(g) = &mut gyro {
                input.yaw_rate = g.read(robot.state().yaw_rate, ts);
            }
            if let Some(p) = &probe {
                p.apply(&mut input);
            }
            let out = TwoWheelOutput::from(drive.step(&input.into())?);
            if let Some(p) = &mut probe {
                p.update(&out, &input)?.command.apply_to(&mut drive)?;
            }
            let (vl, vr) = out.voltages();
            if trace {
                log.push(log_row(t, &input, (vl, vr), sensors.counts(), calibrating));
            }
            let vs = self.supply.at(t);
            let (vl, vr) = (
                clamp(self.driver.apply(0, vl), -vs, vs),
                clamp(self.driver.apply(1, vr), -vs, vs),
            );
            let before = *robot.state();
            let contacts = self.sub_steps(&mut robot, (vl, vr), map, &mut m.energy_j)?;
            let s = *robot.state();
            if t > 1.0 {
                errors.add([
                    (out.left.observer.torque - contacts[0].load_torque).powi(2),
                    (out.right.observer.torque - contacts[1].load_torque).powi(2),
                ]);
            }
            if k >= still {
                m.add_period(
                    (before.x, before.y),
                    (s.x, s.y),
                    out.torque.active,
                    out.faults.fallback,
                );
            }
            if trace {
                rows.push(trace_row(t, &s, &out, &contacts, (vl, vr)));
            }
            k += 1;
        }
        let s = robot.state();
        m.finish(
            k - still.min(k),
            ts,
            (s.x, s.y, s.heading),
            self.distance,
            errors,
        );
        Ok(RunResult {
            metrics: m,
            trace: rows,
            log,
        })
    }

    /// The calibration window's ends at period `k` of the run (`still` of them the
    /// standstill): the drive's calibration started at its start, finished at its end with
    /// the offset into `m`; `calibrating` says which.
    fn calibrate(
        &self,
        k: u64,
        still: u64,
        drive: &mut DriveController<f64, 1>,
        calibrating: &mut bool,
        m: &mut Metrics,
    ) -> Result<(), Error> {
        let ts = self.controller.sample_time;
        if let Some((from, to)) = self.calibration {
            if k == still + (from / ts).round() as u64 {
                drive.start_calibration();
                *calibrating = true;
            }
            if k == still + (to / ts).round() as u64 {
                m.difference_offset_nm = drive.finish_calibration()?;
                *calibrating = false;
            }
        }
        Ok(())
    }

    /// The plant's `sub_steps` sub-steps of one control period with the voltages (`vl`, `vr`)
    /// held, the electrical energy Σ V·i·h added to `energy`; the last sub-step's contacts.
    fn sub_steps<M: TerrainMap + ?Sized>(
        &self,
        robot: &mut Robot,
        (vl, vr): (f64, f64),
        map: &M,
        energy: &mut f64,
    ) -> Result<[Contact; 2], Error> {
        let h = robot.sub_step();
        sub_steps(robot, self.sub_steps, |robot: &mut Robot| {
            let s = robot.state();
            *energy += h * (vl * s.left.current + vr * s.right.current);
            robot.step(vl, vr, map)
        })
    }

    /// The drive's input at time `t` (s) from the sensors' reading: the ramped speed
    /// reference (0 before t = 0), straight, and the supply voltage if it is measured.
    fn drive_input(&self, meas: &Measurement, t: f64) -> TwoWheelInput<f64> {
        TwoWheelInput {
            speed_reference: ramped_speed(self.speed, self.ramp_time, t),
            yaw_rate_reference: 0.0,
            left_current: meas.left_current,
            right_current: meas.right_current,
            left_speed: meas.left_speed,
            right_speed: meas.right_speed,
            supply_voltage: self.supply.measured.then(|| self.supply.at(t)),
            yaw_rate: None,
        }
    }
}

/// One period's log row: what the controller consumed (`input`) and commanded (`vl`, `vr`),
/// the encoders' counts and whether a calibration runs.
fn log_row(
    t: f64,
    input: &TwoWheelInput<f64>,
    (vl, vr): (f64, f64),
    counts: [i64; 2],
    calibrating: bool,
) -> LogRow {
    LogRow {
        t_s: t,
        speed_reference_m_s: input.speed_reference,
        yaw_rate_reference_rad_s: input.yaw_rate_reference,
        supply_voltage_v: input.supply_voltage.unwrap_or(0.0),
        left_voltage_v: vl,
        right_voltage_v: vr,
        left_current_a: input.left_current,
        right_current_a: input.right_current,
        left_speed_rad_s: input.left_speed,
        right_speed_rad_s: input.right_speed,
        left_encoder_count: Some(counts[0]),
        right_encoder_count: Some(counts[1]),
        calibrating,
    }
}

/// One period's trace row: the plant's state `s` after the period, the drive's output, the
/// last sub-step's contacts and the voltages the motors received.
fn trace_row(
    t: f64,
    s: &RobotState,
    out: &TwoWheelOutput<f64>,
    contacts: &[Contact; 2],
    (vl, vr): (f64, f64),
) -> TraceRow {
    TraceRow {
        t_s: t,
        x_m: s.x,
        y_m: s.y,
        heading_rad: s.heading,
        left_speed_rad_s: s.left.speed,
        right_speed_rad_s: s.right.speed,
        left_ref_rad_s: out.left.reference,
        right_ref_rad_s: out.right.reference,
        left_torque_est_nm: out.left.observer.torque,
        right_torque_est_nm: out.right.observer.torque,
        left_torque_true_nm: contacts[0].load_torque,
        right_torque_true_nm: contacts[1].load_torque,
        left_slip: contacts[0].slip,
        right_slip: contacts[1].slip,
        left_slip_est: out.heading.map_or(0.0, |h| h.slips[0]),
        right_slip_est: out.heading.map_or(0.0, |h| h.slips[1]),
        heading_est_rad: out.heading.map_or(0.0, |h| h.heading),
        left_voltage_v: vl,
        right_voltage_v: vr,
        torque_output_rad_s: out.torque.output,
        left_surface: out.left.terrain.surface,
        right_surface: out.right.terrain.surface,
        left_ground: contacts[0].ground,
        right_ground: contacts[1].ground,
    }
}

/// A run's own fields checked, in this order: `sub_steps` ≥ 1, `speed` > 0, `ramp_time` ≥ 0,
/// `distance` > 0 and `max_time` > 0 (finite), by name.
pub(super) fn check_run(
    sub_steps: u32,
    speed: f64,
    ramp_time: f64,
    distance: f64,
    max_time: f64,
) -> Result<(), Error> {
    if sub_steps == 0 {
        return Err(Error::NonPositive { name: "sub_steps" });
    }
    positive(speed, "speed")?;
    non_negative(ramp_time, "ramp_time")?;
    positive(distance, "distance")?;
    positive(max_time, "max_time")?;
    Ok(())
}

/// `n` sub-steps of `plant` by `step` (n ≥ 1, checked by [`check_run`]); the contacts of
/// the last, which go into the trace.
pub(super) fn sub_steps<P, C>(
    plant: &mut P,
    n: u32,
    mut step: impl FnMut(&mut P) -> Result<C, Error>,
) -> Result<C, Error> {
    let mut contacts = step(plant)?;
    for _ in 1..n {
        contacts = step(plant)?;
    }
    Ok(contacts)
}

/// The built gyro of a scenario's `gyro` setting, `None` without one.
pub(super) fn sim_gyro(gyro: Option<(GyroModel, GyroFault)>) -> Result<Option<SimGyro>, Error> {
    match gyro {
        Some((model, fault)) => Ok(Some(SimGyro::new(model, fault)?)),
        None => Ok(None),
    }
}

/// The periods of the drive's standstill calibration before a run: the controller gyro's
/// `still_time` over the sample time, rounded, with a gyro on the robot and in the
/// controller; 0 otherwise.
pub(super) fn standstill_periods(
    gyro: Option<(GyroModel, GyroFault)>,
    controller: &DriveParams<f64>,
) -> u64 {
    match (gyro, controller.gyro) {
        (Some(_), Some(g)) => (g.still_time / controller.sample_time).round() as u64,
        _ => 0,
    }
}

/// The time of period `k` of a run whose first `still` periods are the standstill, s:
/// negative during it, 0 at its end.
pub(super) fn period_time(k: u64, still: u64, ts: f64) -> f64 {
    if k >= still {
        (k - still) as f64 * ts
    } else {
        -((still - k) as f64 * ts)
    }
}

/// The speed reference at time `t` (s): 0 before t = 0, then `speed` (m/s) reached by a
/// linear ramp over `ramp_time` (s).
pub(super) fn ramped_speed(speed: f64, ramp_time: f64, t: f64) -> f64 {
    if t < 0.0 {
        0.0
    } else {
        speed * (t / ramp_time).min(1.0)
    }
}

/// The sums of squared torque-estimate errors of each side and the number of periods
/// summed, for [`Metrics::torque_rms_error_nm`].
#[derive(Debug, Clone, Copy, Default)]
pub(super) struct TorqueErrors {
    sum: [f64; 2],
    periods: usize,
}

impl TorqueErrors {
    /// One period's squared errors of the (left, right) side.
    pub(super) fn add(&mut self, squared: [f64; 2]) {
        self.sum[0] += squared[0];
        self.sum[1] += squared[1];
        self.periods += 1;
    }
}

impl Metrics {
    /// One period after the standstill: the body moved from `before` to `after` ((x, y), m),
    /// the torque controller was `active` and a detected fault withheld the correction
    /// (`fallback`) or not.
    pub(super) fn add_period(
        &mut self,
        before: (f64, f64),
        after: (f64, f64),
        active: bool,
        fallback: bool,
    ) {
        self.path_m += ((after.0 - before.0).powi(2) + (after.1 - before.1).powi(2)).sqrt();
        self.max_lateral_m = self.max_lateral_m.max(after.1.abs());
        if active {
            self.active_fraction += 1.0;
        }
        if fallback {
            self.fallback_fraction += 1.0;
        }
    }

    /// The run's last figures: after `k` periods of `ts` (s) at the final pose (x, y, ψ),
    /// the goal `distance` (m) and the torque errors' sums.
    pub(super) fn finish(
        &mut self,
        k: u64,
        ts: f64,
        (x, y, heading): (f64, f64, f64),
        distance: f64,
        errors: TorqueErrors,
    ) {
        self.time_s = k as f64 * ts;
        self.final_lateral_m = y;
        self.final_heading_rad = heading;
        self.x_m = x;
        self.active_fraction /= k.max(1) as f64;
        self.fallback_fraction /= k.max(1) as f64;
        self.reached = x >= distance;
        if errors.periods > 0 {
            self.torque_rms_error_nm = errors.sum.map(|e| (e / errors.periods as f64).sqrt());
        }
    }
}

/// A run's summary.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Metrics {
    /// Largest |y|, m.
    pub max_lateral_m: f64,
    /// y at the end (left positive), m.
    pub final_lateral_m: f64,
    /// Heading at the end, rad.
    pub final_heading_rad: f64,
    /// Path length travelled, m.
    pub path_m: f64,
    /// x at the end, m.
    pub x_m: f64,
    /// Time taken, s.
    pub time_s: f64,
    /// Electrical energy drawn by both motors, J.
    pub energy_j: f64,
    /// Share of control periods with the torque controller outside its dead band.
    pub active_fraction: f64,
    /// Share of control periods in which a detected fault withheld the correction.
    pub fallback_fraction: f64,
    /// RMS of (estimated − true) load torque after the first second, per wheel, N·m.
    pub torque_rms_error_nm: [f64; 2],
    /// Whether the distance was reached before `max_time`.
    pub reached: bool,
    /// The torque-difference offset found by the calibration, N·m (0 without one).
    pub difference_offset_nm: f64,
}

/// A run's result.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunResult {
    /// The summary.
    pub metrics: Metrics,
    /// One row per control period (empty unless traced).
    pub trace: Vec<TraceRow>,
    /// The drive log: one row per control period of what the controller consumed and
    /// commanded (empty unless traced). Written with [`write_log`](super::write_log), it
    /// replays to the same estimates bit for bit.
    pub log: Vec<LogRow>,
}

/// One control period of a traced run. Speeds are motor-shaft speeds; torques are at the
/// motor shaft; slips are ratios. It serialises (csv and serde, [`write_csv`](super::write_csv))
/// with the field names as the header, floats at full precision and the surfaces as
/// `unknown`, `firm` or `loose`.
///
/// ```
/// use terrain_observer::sim::{Ground, Patch, Scenario, write_csv};
/// let map = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5);
/// let run = Scenario { max_time: 0.01, ..Scenario::platform() }.run(&map, true)?;
/// assert_eq!((run.trace.len(), run.log.len()), (10, 10));
/// let mut csv = Vec::new();
/// write_csv(&mut csv, &run.trace)?;
/// let text = String::from_utf8(csv)?;
/// assert!(text.starts_with("t_s,x_m,y_m,heading_rad,"));
/// assert!(text.lines().nth(1).unwrap().ends_with(",unknown,unknown,cement,cement"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TraceRow {
    /// Time, s.
    pub t_s: f64,
    /// Position along the desired line, m.
    pub x_m: f64,
    /// Lateral position (left positive), m.
    pub y_m: f64,
    /// Heading, rad.
    pub heading_rad: f64,
    /// Left motor speed (true), rad/s.
    pub left_speed_rad_s: f64,
    /// Right motor speed (true), rad/s.
    pub right_speed_rad_s: f64,
    /// Left speed loop's reference after the reduction, rad/s.
    pub left_ref_rad_s: f64,
    /// Right speed loop's reference after the reduction, rad/s.
    pub right_ref_rad_s: f64,
    /// Left rolling torque observer's estimate, N·m at the motor shaft.
    pub left_torque_est_nm: f64,
    /// Right rolling torque observer's estimate, N·m at the motor shaft.
    pub right_torque_est_nm: f64,
    /// Left load torque r·F/n of the simulator, N·m at the motor shaft.
    pub left_torque_true_nm: f64,
    /// Right load torque r·F/n of the simulator, N·m at the motor shaft.
    pub right_torque_true_nm: f64,
    /// Left slip ratio.
    pub left_slip: f64,
    /// Right slip ratio.
    pub right_slip: f64,
    /// The left slip the robust mode's heading memory counted (its traction model's estimate;
    /// 0 without a heading memory or where the correction does not apply).
    pub left_slip_est: f64,
    /// The right slip the heading memory counted.
    pub right_slip_est: f64,
    /// The heading memory's ψ̂ (with its lag correction), rad; 0 without one.
    pub heading_est_rad: f64,
    /// Left motor voltage applied, V.
    pub left_voltage_v: f64,
    /// Right motor voltage applied, V.
    pub right_voltage_v: f64,
    /// The torque-difference controller's output u, rad/s.
    pub torque_output_rad_s: f64,
    /// The left terrain estimator's verdict.
    #[serde(serialize_with = "surface_name")]
    pub left_surface: Surface,
    /// The right terrain estimator's verdict.
    #[serde(serialize_with = "surface_name")]
    pub right_surface: Surface,
    /// The true surface under the left wheel.
    pub left_ground: &'static str,
    /// The true surface under the right wheel.
    pub right_ground: &'static str,
}
