//! The closed loop of a skid-steer robot: the [`DriveController`] with `N` axles at its
//! control period, the [`SkidSteer`] plant in sub-steps, [`SkidSensors`] in between.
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
use super::map::TerrainMap;
use super::robot::GRAVITY;
use super::scenario::{
    Driver, Metrics, Scenario, TorqueErrors, check_run, period_time, ramped_speed, sim_gyro,
    standstill_periods, sub_steps,
};
use super::sensors::SensorParams;
use super::skid::{SkidContact, SkidSensors, SkidState, SkidSteer, SkidSteerParams};
use crate::drive::params::DriveParams;
use crate::drive::{DriveController, DriveInput, DriveOutput};
use crate::error::{Error, positive};
use crate::motor::MotorParams;
use crate::real::clamp;

/// A skid-steer run's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkidScenario<const N: usize> {
    /// The plant.
    pub robot: SkidSteerParams<N>,
    /// The sensors.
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
    /// Duration of the start-up ramp, s.
    pub ramp_time: f64,
    /// The run ends when x reaches this, m ...
    pub distance: f64,
    /// ... or after this long, s.
    pub max_time: f64,
    /// Plant sub-steps per control period.
    pub sub_steps: u32,
    /// The supply voltage, V: the motors get the commanded voltage clamped to ±it, and the
    /// controller is told it.
    pub supply_voltage: f64,
    /// Each axle's motor drivers (left, right): what reaches a motor is
    /// clamp(g·V − d·sgn V, ±V_supply) (see [`Driver`]); the controller does not know them.
    pub drivers: [Driver; N],
    /// A yaw-rate gyro on the body and its injected fault, as in
    /// [`Scenario::gyro`](super::Scenario::gyro): the body's yaw rate at the start of each
    /// period through [`SimGyro::read`] into the drive's `yaw_rate`; with a controller gyro
    /// the run begins with the controller's `still_time` at rest (t < 0 in the trace, every
    /// metric but `energy_j` from t = 0). `None`: no gyro, no standstill.
    pub gyro: Option<(GyroModel, GyroFault)>,
}

/// One control period of a traced skid-steer run, `[axle][side]` where per wheel.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkidTraceRow<const N: usize> {
    /// Time, s.
    pub t_s: f64,
    /// Position along the desired line, m.
    pub x_m: f64,
    /// Lateral position (left positive), m.
    pub y_m: f64,
    /// Heading, rad.
    pub heading_rad: f64,
    /// The rolling torque observers' estimates, N·m at the motor shaft.
    pub torque_est_nm: [[f64; 2]; N],
    /// The measured motor speeds the drive read, rad/s.
    pub speed_rad_s: [[f64; 2]; N],
    /// The plant's load torques r·F/n, N·m at the motor shaft.
    pub torque_true_nm: [[f64; 2]; N],
    /// Each wheel's reaction torque minus its side's mean, N·m.
    pub standout_nm: [[f64; 2]; N],
    /// The slip ratios.
    pub slip: [[f64; 2]; N],
    /// The speed loops' references after the reduction, (left, right), rad/s.
    pub reference_rad_s: [f64; 2],
    /// The voltages applied, V.
    pub voltage_v: [[f64; 2]; N],
    /// The true surface under each wheel.
    pub ground: [[&'static str; 2]; N],
}

/// A skid-steer run's result.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SkidRunResult<const N: usize> {
    /// The summary.
    pub metrics: Metrics,
    /// One row per control period (empty unless traced).
    pub trace: Vec<SkidTraceRow<N>>,
}

impl<const N: usize> SkidScenario<N> {
    /// The sand/cement experiment's settings ([`Scenario::platform`]'s run: 0.3 m/s for 3 m
    /// after a 0.5 s ramp, one plant sub-step, default sensors, its 12 V supply, correction
    /// on) on the skid-steer platform ([`SkidSteerParams::platform`] with 0.2 m between axles
    /// for four wheels and 0.15 m for six), 1 kHz control with [`skid_steer_controller`] (the
    /// paper's law; `.robust_skid_steer(slip_params())` of it for the robust mode for several axles).
    ///
    /// ```
    /// use terrain_observer::sim::{Scenario, SkidScenario};
    /// let (two, four) = (Scenario::platform(), SkidScenario::<2>::platform());
    /// assert_eq!((four.speed, four.distance, four.supply_voltage), (two.speed, two.distance, 12.0));
    /// ```
    pub fn platform() -> Self {
        let pitch = if N >= 3 { 0.15 } else { 0.2 };
        let robot = SkidSteerParams::platform(pitch);
        let run = Scenario::platform();
        Self {
            robot,
            sensors: run.sensors,
            controller: skid_steer_controller(&robot),
            wheel_motors: None,
            correction: run.correction,
            speed: run.speed,
            ramp_time: run.ramp_time,
            distance: run.distance,
            max_time: run.max_time,
            sub_steps: run.sub_steps,
            supply_voltage: run.supply.voltage,
            drivers: [run.driver; N],
            gyro: run.gyro,
        }
    }

    /// Checks every setting.
    ///
    /// # Errors
    /// The part's error, or [`Error::NonPositive`] naming `"sub_steps"`, `"speed"`,
    /// `"distance"`, `"max_time"` or `"supply_voltage"`; [`Error::Negative`] naming
    /// `"ramp_time"`.
    pub fn validate(&self) -> Result<(), Error> {
        self.robot.validate()?;
        self.sensors.validate()?;
        self.controller.validate()?;
        check_run(
            self.sub_steps,
            self.speed,
            self.ramp_time,
            self.distance,
            self.max_time,
        )?;
        positive(self.supply_voltage, "supply_voltage")?;
        for d in &self.drivers {
            d.validate()?;
        }
        if let Some((model, fault)) = self.gyro {
            SimGyro::new(model, fault)?;
        }
        Ok(())
    }

    /// The drive controller this scenario runs.
    ///
    /// # Errors
    /// See [`DriveController::with_wheel_motors`].
    pub fn drive(&self) -> Result<DriveController<f64, N>, Error> {
        let motors = self.wheel_motors.unwrap_or([self.controller.motors; N]);
        let mut drive = DriveController::with_wheel_motors(self.controller, motors)?;
        drive.set_correction(self.correction);
        Ok(drive)
    }

    /// Runs the scenario over `map`; with `trace`, one [`SkidTraceRow`] per control period.
    ///
    /// # Errors
    /// A refused setting (see [`validate`](Self::validate)), or a refusal of the controller
    /// or the plant during the run (which a finite plant does not cause).
    pub fn run<M: TerrainMap + ?Sized>(
        &self,
        map: &M,
        trace: bool,
    ) -> Result<SkidRunResult<N>, Error> {
        self.validate()?;
        let ts = self.controller.sample_time;
        let h = ts / f64::from(self.sub_steps);
        let mut robot = SkidSteer::new(self.robot, h)?;
        let mut drive = self.drive()?;
        let mut sensors = SkidSensors::new(self.sensors)?;
        let mut gyro = sim_gyro(self.gyro)?;
        let still = standstill_periods(self.gyro, &self.controller);
        let mut rows = Vec::new();
        let mut m = Metrics::default();
        let mut errors = TorqueErrors::default();
        let steps = (self.max_time / ts).ceil() as u64;
        let vs = self.supply_voltage;
        let mut k = 0u64;
        while k < steps + still && robot.state().x < self.distance {
            let t = period_time(k, still, ts);
            let meas = sensors.read(robot.state(), ts);
            let yaw_rate = robot.state().yaw_rate;
            let input = DriveInput {
                speed_reference: ramped_speed(self.speed, self.ramp_time, t),
                yaw_rate_reference: 0.0,
                current: meas.current,
                speed: meas.speed,
                supply_voltage: Some(vs),
                yaw_rate: gyro.as_mut().and_then(|g| g.read(yaw_rate, ts)),
            };
            let out = drive.step(&input)?;
            let commanded = out.voltages();
            let voltage: [[f64; 2]; N] = core::array::from_fn(|a| {
                core::array::from_fn(|w| clamp(self.drivers[a].apply(w, commanded[a][w]), -vs, vs))
            });
            let before = *robot.state();
            let contacts = self.sub_steps(&mut robot, &voltage, map, &mut m.energy_j)?;
            let s = *robot.state();
            if t > 1.0 {
                errors.add(core::array::from_fn(|side| {
                    let e2: f64 = (0..N)
                        .map(|a| {
                            (out.wheels[a][side].observer.torque - contacts[a][side].load_torque)
                                .powi(2)
                        })
                        .sum();
                    e2 / N as f64
                }));
            }
            if k >= still {
                let fallback = out.faults.iter().any(|f| f.fallback);
                m.add_period(
                    (before.x, before.y),
                    (s.x, s.y),
                    out.torque.active,
                    fallback,
                );
            }
            if trace {
                rows.push(trace_row(t, &s, &out, meas.speed, &contacts, voltage));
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
        Ok(SkidRunResult {
            metrics: m,
            trace: rows,
        })
    }

    /// The plant's `sub_steps` sub-steps of one control period with the `voltage` held, the
    /// electrical energy Σ V·i·h added to `energy`; the last sub-step's contacts.
    fn sub_steps<M: TerrainMap + ?Sized>(
        &self,
        robot: &mut SkidSteer<N>,
        voltage: &[[f64; 2]; N],
        map: &M,
        energy: &mut f64,
    ) -> Result<[[SkidContact; 2]; N], Error> {
        let h = robot.sub_step();
        sub_steps(robot, self.sub_steps, |robot: &mut SkidSteer<N>| {
            for (va, ma) in voltage.iter().zip(&robot.state().motors) {
                *energy += h * (va[0] * ma[0].current + va[1] * ma[1].current);
            }
            robot.step(voltage, map)
        })
    }
}

/// One period's trace row: the plant's state `s` after the period, the drive's output, the
/// last sub-step's contacts and the voltages the motors received.
fn trace_row<const N: usize>(
    t: f64,
    s: &SkidState<N>,
    out: &DriveOutput<f64, N>,
    speed: [[f64; 2]; N],
    contacts: &[[SkidContact; 2]; N],
    voltage: [[f64; 2]; N],
) -> SkidTraceRow<N> {
    SkidTraceRow {
        t_s: t,
        x_m: s.x,
        y_m: s.y,
        heading_rad: s.heading,
        torque_est_nm: out.wheels.map(|a| a.map(|w| w.observer.torque)),
        speed_rad_s: speed,
        torque_true_nm: contacts.map(|a| a.map(|c| c.load_torque)),
        standout_nm: out.standout,
        slip: contacts.map(|a| a.map(|c| c.slip)),
        reference_rad_s: [out.wheels[0][0].reference, out.wheels[0][1].reference],
        voltage_v: voltage,
        ground: contacts.map(|a| a.map(|c| c.ground)),
    }
}

/// [`DriveParams::platform`] for a skid-steer robot: the same motors, gains and
/// tuning, with the normal load per wheel a user knows from the robot's mass,
///
/// ```text
/// N_wheel = m g / (2 N)          (N; the geometry's `wheel.normal_load`)
/// ```
///
/// which the slip model and the terrain estimate use. Nothing else of the plant (its lateral
/// friction, its axle positions) reaches the controller.
///
/// ```
/// use terrain_observer::sim::{SkidSteerParams, skid_steer_controller};
/// let p = skid_steer_controller(&SkidSteerParams::<2>::platform(0.2));
/// // 3 kg on four wheels
/// approx::assert_relative_eq!(p.geometry.wheel.normal_load, 3.0 * 9.80665 / 4.0);
/// ```
pub fn skid_steer_controller<const N: usize>(robot: &SkidSteerParams<N>) -> DriveParams<f64> {
    let mut p = DriveParams::platform();
    p.geometry.wheel.normal_load = robot.mass * GRAVITY / (2 * N.max(1)) as f64;
    p
}
