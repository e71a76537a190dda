//! The closed loop of one run, whichever the robot: the drive controller with `N` axles at
//! its control period, the plant ([`Plant`]: the two-wheel [`RobotParams`] or the
//! skid-steer [`SkidSteerParams<N>`]) in sub-steps, the sensors ([`SkidSensors`]) in
//! between, a trace of every period and the run's metrics. [`Scenario`] is the two-wheel
//! run, [`SkidScenario`] the skid-steer one: one [`Run`] type, one loop.
//!
//! ```text
//! every period Ts:  (î, ω̂)[k][s] = sensors(plant)          (k: axle, s: side)
//!                   v* = v·min(t / t_ramp, 1),  ψ̇* = 0
//!                   V[k][s] = clamp(driver_k,s(drive.step(v*, ψ̇*, î, ω̂, V_supply)), ±V_supply)
//!                   plant: `sub_steps` sub-steps with V held
//! metrics:          max|y|, final y and heading, path, energy Σ V·i·h, the share of
//!                   periods the torque controller is outside its dead band, and the RMS
//!                   error of each side's torque estimates after 1 s (mean over its wheels)
//! ```
//!
//! ```
//! use terrain_observer::sim::{Ground, Patch, SkidScenario, ground::slip_params};
//! let map = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5);
//! let sc = SkidScenario::<2>::platform();
//! let without = SkidScenario { correction: false, ..sc }.run(&map, false)?;
//! let robust = SkidScenario { controller: sc.controller.robust_skid_steer(slip_params()), ..sc }.run(&map, false)?;
//! // both left wheels on sand: without the algorithm the robot turns toward it (+y)
//! assert!(without.metrics.final_lateral_m > 0.05);
//! assert!(robust.metrics.max_lateral_m < without.metrics.max_lateral_m / 2.0);
//! // the paper's law on a skid-steer robot: its own turns scrub the wheels sideways, and the
//! // torque difference that takes reads as terrain; it never arrives
//! let paper = sc.run(&map, false)?;
//! assert!(!paper.metrics.reached);
//! # Ok::<(), terrain_observer::Error>(())
//! ```

use super::gyro::{GyroFault, GyroModel, SimGyro};
use super::log::LogRow;
use super::map::TerrainMap;
use super::plant::{Plant, SkidTraceRow, TraceRow, skid_steer_controller};
use super::robot::RobotParams;
use super::sensors::{SensorParams, SkidSensors};
use super::skid::SkidSteerParams;
use crate::drive::params::DriveParams;
use crate::drive::probed::ProbedDrive;
use crate::drive::slope::{ProbeParams, SlopeProbe};
use crate::drive::{DriveController, DriveInput, DriveOutput};
use crate::error::{Error, finite, non_negative, positive};
use crate::motor::MotorParams;
use crate::real::clamp;

/// A closed-loop run's settings: the robot `R` on `N` axles and everything the run does
/// with it (see the [module docs](self) for the loop).
///
/// ```text
/// V[k][s] = clamp(drivers[k].apply(s, V_cmd[k][s]), ±supply.at(t))      (V)
/// v*(t)   = speed · min(t / ramp_time, 1)  (0 before t = 0)              (m/s)
/// ends when x ≥ distance or t ≥ max_time
/// ```
///
/// [`Scenario`] (`Run<RobotParams, 1>`) and [`SkidScenario<N>`]
/// (`Run<SkidSteerParams<N>, N>`) name the two plants' runs; their `platform()` is the
/// sand/cement experiment's run on that robot ([`Run::new`]).
///
/// ```
/// use terrain_observer::sim::{Ground, Run, Scenario, SkidScenario, SkidSteerParams, Uniform};
/// let two = Scenario::platform();
/// let four = SkidScenario::<2>::platform();
/// assert_eq!((two.speed, four.speed, four.supply.voltage), (0.3, 0.3, 12.0));
/// assert_eq!(four.drivers.len(), 2);
/// // any robot under any controller: the platform's run
/// let six = Run::new(SkidSteerParams::<3>::platform(0.15), four.controller);
/// let short = Run { max_time: 0.1, ..six }.run(&Uniform(Ground::CEMENT), false)?;
/// approx::assert_relative_eq!(short.metrics.time_s, 0.1, max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Run<R, const N: usize> {
    /// The plant.
    pub robot: R,
    /// The sensors (every motor's encoder and current sensor; an encoder fault acts on
    /// axle 0).
    pub sensors: SensorParams,
    /// The controller (its sample time is the control period; `motors` are each side's
    /// nominal motor unless `wheel_motors` is given).
    pub controller: DriveParams<f64>,
    /// Each wheel's nominal motor, `[axle][side]`, or `None` for its side's.
    pub wheel_motors: Option<[[MotorParams<f64>; 2]; N]>,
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
    /// Each axle's motor drivers (left, right): what reaches a motor is not exactly what
    /// was commanded; the controller does not know them.
    pub drivers: [Driver; N],
    /// A calibration window (start, end) in s, on uniform ground: the controller measures its
    /// torque-difference offset there ([`DriveController::start_calibration`]). `None`: none.
    pub calibration: Option<(f64, f64)>,
    /// A [`SlopeProbe`] on the controller (built from `controller`), run each period as a
    /// user runs it, by a [`ProbedDrive`]: its dither added to the input, the drive stepped,
    /// the probe updated with the drive's output and its command carried out. `None`: none. The
    /// drive log holds the dithered references but not the slopes set, so such a run does
    /// not replay bit for bit.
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

/// The two-wheel run: [`Run`] on the [`RobotParams`] plant, one axle.
///
/// ```text
/// drivers = [Driver(left, right)],  wheel_motors = Some([[left, right]]) or None
/// ```
///
/// ```
/// use terrain_observer::sim::{Driver, Scenario};
/// let sc = Scenario { drivers: [Driver { gain: [1.02, 1.0], drop: [0.3, 0.0] }], ..Scenario::platform() };
/// assert!(sc.validate().is_ok());
/// assert_eq!(sc.drivers[0].apply(0, 6.0), 1.02 * 6.0 - 0.3);
/// ```
pub type Scenario = Run<RobotParams, 1>;

/// The skid-steer run on `N` axles: [`Run`] on the [`SkidSteerParams<N>`] plant.
///
/// ```text
/// drivers[k] = Driver(left, right) of axle k (0 = front)
/// ```
///
/// ```
/// use terrain_observer::sim::SkidScenario;
/// let sc = SkidScenario::<3>::platform();
/// assert_eq!(sc.robot.axle_x, [0.15, 0.0, -0.15]);
/// ```
pub type SkidScenario<const N: usize> = Run<SkidSteerParams<N>, N>;

/// The motor drivers (H-bridges) of one axle's two wheels, (left, right):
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

impl<R, const N: usize> Run<R, N> {
    /// The sand/cement experiment's run on `robot` under `controller`: 0.3 m/s along the x
    /// axis for 3 m after a 0.5 s ramp (at most 30 s), 1 plant sub-step (the implicit contact
    /// steps of both plants need no more; see their module docs), default sensors, a steady
    /// measured 12 V supply, exact drivers, each side's nominal motor, correction on, no
    /// calibration, slope probe or gyro.
    ///
    /// ```
    /// use terrain_observer::DriveParams;
    /// use terrain_observer::sim::{RobotParams, Run, Scenario};
    /// let sc = Run::new(RobotParams::platform(), DriveParams::platform());
    /// assert_eq!(sc, Scenario::platform());
    /// assert_eq!((sc.distance, sc.max_time, sc.ramp_time), (3.0, 30.0, 0.5));
    /// ```
    pub fn new(robot: R, controller: DriveParams<f64>) -> Self {
        Self {
            robot,
            sensors: SensorParams::default(),
            controller,
            wheel_motors: None,
            correction: true,
            speed: 0.3,
            ramp_time: 0.5,
            distance: 3.0,
            max_time: 30.0,
            sub_steps: 1,
            supply: Supply::steady(12.0),
            drivers: [Driver::IDEAL; N],
            calibration: None,
            slope_probe: None,
            gyro: None,
        }
    }
}

impl Run<RobotParams, 1> {
    /// The paper's experiment on the simulated platform: [`Run::new`] on
    /// [`RobotParams::platform`] with 1 kHz control by [`DriveParams::platform`].
    ///
    /// ```
    /// use terrain_observer::sim::Scenario;
    /// let sc = Scenario::platform();
    /// assert_eq!((sc.speed, sc.controller.sample_time), (0.3, 1e-3));
    /// ```
    pub fn platform() -> Self {
        Self::new(RobotParams::platform(), DriveParams::platform())
    }
}

impl<const N: usize> Run<SkidSteerParams<N>, N> {
    /// The sand/cement experiment's run ([`Run::new`]) on the skid-steer platform
    /// ([`SkidSteerParams::platform`] with 0.2 m between axles for four wheels and 0.15 m for
    /// six), 1 kHz control with [`skid_steer_controller`] (the paper's law;
    /// `.robust_skid_steer(slip_params())` of it for the robust mode for several axles).
    ///
    /// ```
    /// use terrain_observer::sim::{Scenario, SkidScenario};
    /// let (two, four) = (Scenario::platform(), SkidScenario::<2>::platform());
    /// assert_eq!((four.speed, four.distance, four.supply), (two.speed, two.distance, two.supply));
    /// ```
    pub fn platform() -> Self {
        let pitch = if N >= 3 { 0.15 } else { 0.2 };
        let robot = SkidSteerParams::platform(pitch);
        Self::new(robot, skid_steer_controller(&robot))
    }
}

impl<R: Plant<N>, const N: usize> Run<R, N> {
    /// Checks every setting: the robot, the sensors, the controller, the wheels' motors, the
    /// supply, the drivers, the slope probe, the gyro and the run's own fields.
    ///
    /// # Errors
    /// The part's error (the slope probe's: [`SlopeProbe::new`]), or [`Error::NonPositive`]
    /// naming `"sub_steps"`, `"speed"`, `"distance"` or `"max_time"`; [`Error::Negative`]
    /// naming `"ramp_time"`; [`Error::OutOfRange`] naming `"calibration"` for a window that
    /// does not run forward from t ≥ 0.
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
        for m in self.wheel_motors.iter().flatten().flatten() {
            m.validate()?;
        }
        self.supply.validate()?;
        for d in &self.drivers {
            d.validate()?;
        }
        if let Some(p) = self.slope_probe {
            SlopeProbe::new(p, &self.controller)?;
        }
        if let Some((model, fault)) = self.gyro {
            SimGyro::new(model, fault)?;
        }
        self.check_run()
    }

    /// The run's own fields checked, in this order: `sub_steps` ≥ 1, `speed` > 0,
    /// `ramp_time` ≥ 0, `distance` > 0, `max_time` > 0 (finite), by name; the calibration
    /// window.
    fn check_run(&self) -> Result<(), Error> {
        if self.sub_steps == 0 {
            return Err(Error::NonPositive { name: "sub_steps" });
        }
        positive(self.speed, "speed")?;
        non_negative(self.ramp_time, "ramp_time")?;
        positive(self.distance, "distance")?;
        positive(self.max_time, "max_time")?;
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

    /// The drive controller this run steps: `controller` with `wheel_motors` (each side's
    /// nominal motor without), the correction as `correction` says.
    ///
    /// ```
    /// use terrain_observer::sim::SkidScenario;
    /// let drive = SkidScenario::<2> { correction: false, ..SkidScenario::platform() }.drive()?;
    /// assert!(!drive.correction());
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    ///
    /// # Errors
    /// See [`DriveController::with_wheel_motors`].
    pub fn drive(&self) -> Result<DriveController<f64, N>, Error> {
        let motors = self.wheel_motors.unwrap_or([self.controller.motors; N]);
        let mut drive = DriveController::with_wheel_motors(self.controller, motors)?;
        drive.set_correction(self.correction);
        Ok(drive)
    }

    /// Runs the scenario over `map`; with `trace`, one [`Plant::Row`] per control period
    /// and, on one axle, one [`LogRow`] (what the controller consumed and commanded, for
    /// [`replay`](super::replay)).
    ///
    /// # Errors
    /// A refused setting (see [`validate`](Self::validate)), or a refusal of the controller
    /// or the plant during the run (which a finite plant does not cause).
    pub fn run<M: TerrainMap + ?Sized>(
        &self,
        map: &M,
        trace: bool,
    ) -> Result<RunResult<R::Row>, Error> {
        self.validate()?;
        let ts = self.controller.sample_time;
        // with a gyro, the drive's standstill calibration before the run (t < 0)
        let still = standstill_periods(self.gyro, &self.controller);
        let mut run = Running::start(self, trace)?;
        let steps = (self.max_time / ts).ceil() as u64;
        let mut k = 0u64;
        while k < steps + still && R::pose(&run.body).0 < self.distance {
            run.period(self, k, still, map)?;
            k += 1;
        }
        Ok(run.finish(self, k - still.min(k)))
    }

    /// The calibration window's ends at period `k` of the run (`still` of them the
    /// standstill): the drive's calibration started at its start, finished at its end with
    /// the offset into `m`; `calibrating` says which.
    fn calibrate(
        &self,
        k: u64,
        still: u64,
        drive: &mut DriveController<f64, N>,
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
}

/// A run under way: the plant's body, the drive, the sensors, the gyro and slope probe,
/// the metrics so far and the rows traced.
struct Running<R: Plant<N>, const N: usize> {
    body: R::Body,
    drive: Driving<N>,
    sensors: SkidSensors<N>,
    gyro: Option<SimGyro>,
    /// the sub-step h, s
    h: f64,
    trace: bool,
    calibrating: bool,
    metrics: Metrics,
    errors: TorqueErrors,
    rows: Vec<R::Row>,
    log: Vec<LogRow>,
}

impl<R: Plant<N>, const N: usize> Running<R, N> {
    /// Every part of the validated settings `sc` built, at rest.
    fn start(sc: &Run<R, N>, trace: bool) -> Result<Self, Error> {
        let ts = sc.controller.sample_time;
        let h = ts / f64::from(sc.sub_steps);
        let drive = match sc.slope_probe {
            Some(p) => Driving::Probed(ProbedDrive::new(sc.drive()?, p)?),
            None => Driving::Plain(sc.drive()?),
        };
        let gyro = match sc.gyro {
            Some((model, fault)) => Some(SimGyro::new(model, fault)?),
            None => None,
        };
        let (mut rows, mut log) = (Vec::new(), Vec::new());
        if trace {
            let n = (sc.max_time / ts).min(1e6) as usize;
            rows.reserve(n);
            if N == 1 {
                log.reserve(n);
            }
        }
        Ok(Self {
            body: sc.robot.body(h)?,
            drive,
            sensors: SkidSensors::build(sc.sensors),
            gyro,
            h,
            trace,
            calibrating: false,
            metrics: Metrics::default(),
            errors: TorqueErrors::default(),
            rows,
            log,
        })
    }

    /// Control period `k` (`still` of them the standstill): the sensors and the gyro read,
    /// the drive (and the slope probe) stepped, the voltages through the drivers and the
    /// supply, the plant's sub-steps, the metrics and the trace.
    fn period<M: TerrainMap + ?Sized>(
        &mut self,
        sc: &Run<R, N>,
        k: u64,
        still: u64,
        map: &M,
    ) -> Result<(), Error> {
        let ts = sc.controller.sample_time;
        let t = period_time(k, still, ts);
        sc.calibrate(
            k,
            still,
            self.drive.drive_mut(),
            &mut self.calibrating,
            &mut self.metrics,
        )?;
        let input = self.input(sc, t);
        let (input, out) = self.drive.step(&input)?;
        let commanded = out.voltages();
        if self.trace {
            let row = log_row(t, &input, &commanded, &self.sensors, self.calibrating);
            self.log.extend(row);
        }
        let vs = sc.supply.at(t);
        let voltage: [[f64; 2]; N] = core::array::from_fn(|a| {
            core::array::from_fn(|w| clamp(sc.drivers[a].apply(w, commanded[a][w]), -vs, vs))
        });
        let before = R::pose(&self.body);
        let contacts = self.sub_steps(sc.sub_steps, &voltage, map)?;
        let after = R::pose(&self.body);
        if t > 1.0 {
            self.errors
                .add(squared_errors(&out, &R::load_torques(&contacts)));
        }
        if k >= still {
            let fallback = out.faults.iter().any(|f| f.fallback);
            self.metrics.add_period(
                (before.0, before.1),
                (after.0, after.1),
                out.torque.active,
                fallback,
            );
        }
        if self.trace {
            let row = R::trace_row(t, &self.body, &out, &input, &contacts, &voltage);
            self.rows.push(row);
        }
        Ok(())
    }

    /// The drive's input at time `t` (s): the sensors' reading of the body, the ramped
    /// speed reference (0 before t = 0), straight, the supply voltage if it is measured, and
    /// the gyro's reading of the body's yaw rate.
    fn input(&mut self, sc: &Run<R, N>, t: f64) -> DriveInput<f64, N> {
        let ts = sc.controller.sample_time;
        let (angles, currents) = R::shafts(&self.body);
        let meas = self.sensors.sample(&angles, &currents, ts);
        let yaw_rate = R::yaw_rate(&self.body);
        DriveInput {
            speed_reference: ramped_speed(sc.speed, sc.ramp_time, t),
            yaw_rate_reference: 0.0,
            current: meas.current,
            speed: meas.speed,
            supply_voltage: sc.supply.measured.then(|| sc.supply.at(t)),
            yaw_rate: self.gyro.as_mut().and_then(|g| g.read(yaw_rate, ts)),
        }
    }

    /// The plant's `n` sub-steps of one control period with the `voltage` held, the
    /// electrical energy Σ V·i·h added to the metrics; the last sub-step's contacts.
    fn sub_steps<M: TerrainMap + ?Sized>(
        &mut self,
        n: u32,
        voltage: &[[f64; 2]; N],
        map: &M,
    ) -> Result<R::Contacts, Error> {
        let h = self.h;
        let energy = &mut self.metrics.energy_j;
        let mut step = |body: &mut R::Body| {
            let (_, current) = R::shafts(body);
            for (va, ia) in voltage.iter().zip(&current) {
                *energy += h * (va[0] * ia[0] + va[1] * ia[1]);
            }
            R::step(body, voltage, map)
        };
        let mut contacts = step(&mut self.body)?;
        for _ in 1..n {
            contacts = step(&mut self.body)?;
        }
        Ok(contacts)
    }

    /// The run's result after `periods` periods past the standstill.
    fn finish(mut self, sc: &Run<R, N>, periods: u64) -> RunResult<R::Row> {
        let pose = R::pose(&self.body);
        self.metrics.finish(
            periods,
            sc.controller.sample_time,
            pose,
            sc.distance,
            self.errors,
        );
        RunResult {
            metrics: self.metrics,
            trace: self.rows,
            log: self.log,
        }
    }
}

/// Each side's squared torque-estimate error, the mean over its wheels:
/// (1/N) Σ_k (T̂[k][s] − T_load[k][s])².
fn squared_errors<const N: usize>(out: &DriveOutput<f64, N>, load: &[[f64; 2]; N]) -> [f64; 2] {
    core::array::from_fn(|side| {
        let e2: f64 = (0..N)
            .map(|a| (out.wheels[a][side].observer.torque - load[a][side]).powi(2))
            .sum();
        e2 / N as f64
    })
}

/// The run's drive: the controller alone, or with a slope probe around it (one per run,
/// built once and stepped in place: the variants' sizes do not matter).
#[allow(clippy::large_enum_variant)]
enum Driving<const N: usize> {
    Plain(DriveController<f64, N>),
    Probed(ProbedDrive<f64, N>),
}

impl<const N: usize> Driving<N> {
    /// The controller (for the calibration).
    fn drive_mut(&mut self) -> &mut DriveController<f64, N> {
        match self {
            Driving::Plain(d) => d,
            Driving::Probed(p) => p.drive_mut(),
        }
    }

    /// One period: the input the drive stepped with (the probe's dither added to the
    /// references) and its output.
    fn step(
        &mut self,
        input: &DriveInput<f64, N>,
    ) -> Result<(DriveInput<f64, N>, DriveOutput<f64, N>), Error> {
        match self {
            Driving::Plain(d) => Ok((*input, d.step(input)?)),
            Driving::Probed(p) => {
                let out = p.step(input)?;
                Ok((out.input, out.drive))
            }
        }
    }
}

/// One period's log row on one axle (`None` on several: the drive log holds two wheels):
/// what the controller consumed (`input`) and commanded (`commanded`), the encoders' counts
/// and whether a calibration runs.
fn log_row<const N: usize>(
    t: f64,
    input: &DriveInput<f64, N>,
    commanded: &[[f64; 2]; N],
    sensors: &SkidSensors<N>,
    calibrating: bool,
) -> Option<LogRow> {
    let ([i], [w], [v], [c]) = (
        &input.current[..],
        &input.speed[..],
        &commanded[..],
        &sensors.counts()[..],
    ) else {
        return None;
    };
    Some(LogRow {
        t_s: t,
        speed_reference_m_s: input.speed_reference,
        yaw_rate_reference_rad_s: input.yaw_rate_reference,
        supply_voltage_v: input.supply_voltage.unwrap_or(0.0),
        left_voltage_v: v[0],
        right_voltage_v: v[1],
        left_current_a: i[0],
        right_current_a: i[1],
        left_speed_rad_s: w[0],
        right_speed_rad_s: w[1],
        left_encoder_count: Some(c[0]),
        right_encoder_count: Some(c[1]),
        calibrating,
    })
}

/// The periods of the drive's standstill calibration before a run: the controller gyro's
/// `still_time` over the sample time, rounded, with a gyro on the robot and in the
/// controller; 0 otherwise.
fn standstill_periods(gyro: Option<(GyroModel, GyroFault)>, controller: &DriveParams<f64>) -> u64 {
    match (gyro, controller.gyro) {
        (Some(_), Some(g)) => (g.still_time / controller.sample_time).round() as u64,
        _ => 0,
    }
}

/// The time of period `k` of a run whose first `still` periods are the standstill, s:
/// negative during it, 0 at its end.
fn period_time(k: u64, still: u64, ts: f64) -> f64 {
    if k >= still {
        (k - still) as f64 * ts
    } else {
        -((still - k) as f64 * ts)
    }
}

/// The speed reference at time `t` (s): 0 before t = 0, then `speed` (m/s) reached by a
/// linear ramp over `ramp_time` (s).
fn ramped_speed(speed: f64, ramp_time: f64, t: f64) -> f64 {
    if t < 0.0 {
        0.0
    } else {
        speed * (t / ramp_time).min(1.0)
    }
}

/// The sums of squared torque-estimate errors of each side and the number of periods
/// summed, for [`Metrics::torque_rms_error_nm`].
#[derive(Debug, Clone, Copy, Default)]
struct TorqueErrors {
    sum: [f64; 2],
    periods: usize,
}

impl TorqueErrors {
    /// One period's squared errors of the (left, right) side.
    fn add(&mut self, squared: [f64; 2]) {
        self.sum[0] += squared[0];
        self.sum[1] += squared[1];
        self.periods += 1;
    }
}

impl Metrics {
    /// One period after the standstill: the body moved from `before` to `after` ((x, y), m),
    /// the torque controller was `active` and a detected fault withheld the correction
    /// (`fallback`) or not.
    fn add_period(&mut self, before: (f64, f64), after: (f64, f64), active: bool, fallback: bool) {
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
    fn finish(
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

/// A run's result: its metrics, and when traced one `Row` per control period (the plant's
/// [`Plant::Row`]) with the drive log.
///
/// ```text
/// trace.len() = log.len() = periods run        (traced, one axle; the log is empty on several)
/// ```
///
/// ```
/// use terrain_observer::sim::{Ground, Scenario, SkidScenario, Uniform};
/// let map = Uniform(Ground::CEMENT);
/// let two = Scenario { max_time: 0.005, ..Scenario::platform() }.run(&map, true)?;
/// let four = SkidScenario::<2> { max_time: 0.005, ..SkidScenario::platform() }.run(&map, true)?;
/// assert_eq!((two.trace.len(), two.log.len()), (5, 5));
/// assert_eq!((four.trace.len(), four.log.len()), (5, 0));
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult<Row = TraceRow> {
    /// The summary.
    pub metrics: Metrics,
    /// One row per control period (empty unless traced).
    pub trace: Vec<Row>,
    /// The drive log: one row per control period of what the controller consumed and
    /// commanded (empty unless traced, and on several axles). Written with
    /// [`write_log`](super::write_log), it replays to the same estimates bit for bit.
    pub log: Vec<LogRow>,
}

impl<Row> Default for RunResult<Row> {
    fn default() -> Self {
        Self {
            metrics: Metrics::default(),
            trace: Vec::new(),
            log: Vec::new(),
        }
    }
}

/// A skid-steer run's result: [`RunResult`] with a [`SkidTraceRow`] per period.
///
/// ```text
/// trace[j].voltage_v[k][s]: period j, axle k, side s (V)
/// ```
///
/// ```
/// use terrain_observer::sim::SkidRunResult;
/// let r = SkidRunResult::<2>::default();
/// assert_eq!((r.trace.len(), r.metrics.time_s), (0, 0.0));
/// ```
pub type SkidRunResult<const N: usize> = RunResult<SkidTraceRow<N>>;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::{Ground, Patch, Uniform};

    #[test]
    fn a_slope_probe_dithers_a_skid_steer_run_too() {
        let slip = crate::sim::ground::slip_params();
        let sc = SkidScenario::<2> {
            controller: SkidScenario::<2>::platform()
                .controller
                .robust_skid_steer(slip),
            max_time: 4.0,
            ..SkidScenario::platform()
        };
        let probed = Run {
            slope_probe: Some(ProbeParams::platform()),
            ..sc
        };
        assert!(probed.validate().is_ok());
        let map = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.3, 3.0);
        let (plain, dithered) = (sc.run(&map, true).unwrap(), probed.run(&map, true).unwrap());
        // the probe's dither reaches the references it probes with
        let moved = plain
            .trace
            .iter()
            .zip(&dithered.trace)
            .filter(|(a, b)| a.reference_rad_s != b.reference_rad_s)
            .count();
        assert!(moved > 100, "{moved}");
    }

    #[test]
    fn a_calibration_window_measures_a_skid_steer_drives_model_bias_too() {
        // the controller's Kt 20 % high on the left, 20 % low on the right: on uniform
        // cement the left side's estimates read heavier (as the two-wheel test in tests/sim.rs)
        let mut sc = SkidScenario::<2> {
            max_time: 2.0,
            ..SkidScenario::platform()
        };
        sc.controller.motors[0].torque_constant *= 1.2;
        sc.controller.motors[1].torque_constant *= 0.8;
        let none = sc.run(&Uniform(Ground::CEMENT), false).unwrap();
        let calibrated = Run {
            calibration: Some((1.0, 1.6)),
            ..sc
        }
        .run(&Uniform(Ground::CEMENT), false)
        .unwrap();
        assert_eq!(none.metrics.difference_offset_nm, 0.0);
        assert!(
            calibrated.metrics.difference_offset_nm > 0.01,
            "{}",
            calibrated.metrics.difference_offset_nm
        );
    }

    #[test]
    fn a_wrong_wheel_motor_is_refused_before_the_run() {
        let mut sc = SkidScenario::<2>::platform();
        let mut motors = [sc.controller.motors; 2];
        motors[1][0].resistance = -1.0;
        sc.wheel_motors = Some(motors);
        assert!(sc.validate().is_err());
        assert!(sc.run(&Uniform(Ground::CEMENT), false).is_err());
    }

    #[test]
    fn a_sagging_supply_slows_a_skid_steer_run() {
        let map = Patch::left_strip(Ground::CEMENT, Ground::CEMENT, 0.5, 2.5);
        let sc = SkidScenario::<2> {
            correction: false,
            max_time: 3.0,
            ..SkidScenario::platform()
        };
        let steady = sc.run(&map, false).unwrap();
        let sag = Run {
            supply: Supply {
                sag_from_s: 1.0,
                sag_to_s: 3.0,
                sag_voltage: 1.0,
                ..sc.supply
            },
            ..sc
        }
        .run(&map, false)
        .unwrap();
        assert!(sag.metrics.x_m < steady.metrics.x_m - 0.1);
    }
}
