//! What a [`Run`](super::Run) needs of its robot: the [`Plant`] trait, implemented by the
//! two-wheel [`RobotParams`] (one axle) and the skid-steer [`SkidSteerParams<N>`], with each
//! plant's traced period ([`TraceRow`], [`SkidTraceRow`]).
//!
//! ```text
//! every sub-step h:  contacts = plant.step(V[k][s])        (V held over the period)
//! sensors:           θ[k][s], i[k][s] = plant.shafts()     (encoders and current sensors)
//! trace:             one Row per period from the plant after it, the drive's output,
//!                    its input, the last sub-step's contacts and the voltages applied
//! ```

use super::map::TerrainMap;
use super::replay::surface_name;
use super::robot::{Contact, GRAVITY, Robot, RobotParams};
use super::skid::{SkidContact, SkidSteer, SkidSteerParams};
use crate::drive::params::DriveParams;
use crate::drive::{DriveInput, DriveOutput, TwoWheelOutput};
use crate::error::Error;
use crate::terrain::Surface;

/// A simulated robot on `N` axles that a [`Run`](super::Run) drives: its parameters build
/// the body the run sub-steps; the run reads the body's shafts through its sensors and its
/// pose for the metrics, and traces each period as a [`Row`](Plant::Row).
///
/// ```text
/// (θ, i)[k][s] = shafts(body)          k: axle (0 = front), s: side (0 = left); rad, A
/// (x, y, ψ)    = pose(body),  ψ̇ = yaw_rate(body)                               m, rad, rad/s
/// T_load[k][s] = load_torques(contacts)           r F / n at the motor shaft, N·m
/// ```
///
/// Implemented by [`RobotParams`] (`N` = 1: the two-wheel plant [`Robot`]) and by
/// [`SkidSteerParams<N>`] (the skid-steer plant [`SkidSteer`]).
///
/// ```
/// use terrain_observer::sim::{Plant, RobotParams};
/// let p = RobotParams::platform();
/// let body = p.body(1e-3)?;
/// assert_eq!(RobotParams::pose(&body), (0.0, 0.0, 0.0));
/// assert_eq!(RobotParams::shafts(&body).1, [[0.0, 0.0]]);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
pub trait Plant<const N: usize>: Copy {
    /// The simulated body the run sub-steps.
    type Body;
    /// One sub-step's contacts, one a wheel.
    type Contacts;
    /// One traced control period.
    type Row;

    /// Checks the parameters.
    ///
    /// # Errors
    /// The plant's own refusal.
    fn validate(&self) -> Result<(), Error>;

    /// The body at rest at the origin, heading along x, integrated with sub-step `h` (s).
    ///
    /// # Errors
    /// The plant's refusal of its parameters or of `h`.
    fn body(&self, h: f64) -> Result<Self::Body, Error>;

    /// The body's shaft angles (rad) and true armature currents (A), `[axle][side]`.
    fn shafts(body: &Self::Body) -> ([[f64; 2]; N], [[f64; 2]; N]);

    /// The body's pose (x, y, ψ): m, m, rad.
    fn pose(body: &Self::Body) -> (f64, f64, f64);

    /// The body's yaw rate ψ̇, rad/s (counter-clockwise positive).
    fn yaw_rate(body: &Self::Body) -> f64;

    /// One sub-step with the motor voltages `voltage` (V, `[axle][side]`) held; its contacts.
    ///
    /// # Errors
    /// The plant's refusal of a voltage that is not finite; the body is then unchanged.
    fn step<M: TerrainMap + ?Sized>(
        body: &mut Self::Body,
        voltage: &[[f64; 2]; N],
        map: &M,
    ) -> Result<Self::Contacts, Error>;

    /// The contacts' load torques r F / n, N·m at the motor shaft, `[axle][side]`.
    fn load_torques(contacts: &Self::Contacts) -> [[f64; 2]; N];

    /// A period's trace row at time `t` (s): the body after the period, the drive's output
    /// and input, the last sub-step's contacts and the voltages the motors received (V).
    fn trace_row(
        t: f64,
        body: &Self::Body,
        out: &DriveOutput<f64, N>,
        input: &DriveInput<f64, N>,
        contacts: &Self::Contacts,
        voltage: &[[f64; 2]; N],
    ) -> Self::Row;
}

impl Plant<1> for RobotParams {
    type Body = Robot;
    type Contacts = [Contact; 2];
    type Row = TraceRow;

    fn validate(&self) -> Result<(), Error> {
        RobotParams::validate(self)
    }

    fn body(&self, h: f64) -> Result<Robot, Error> {
        Robot::new(*self, h)
    }

    #[inline]
    fn shafts(body: &Robot) -> ([[f64; 2]; 1], [[f64; 2]; 1]) {
        let s = body.state();
        (
            [[s.left_angle, s.right_angle]],
            [[s.left.current, s.right.current]],
        )
    }

    #[inline]
    fn pose(body: &Robot) -> (f64, f64, f64) {
        let s = body.state();
        (s.x, s.y, s.heading)
    }

    #[inline]
    fn yaw_rate(body: &Robot) -> f64 {
        body.state().yaw_rate
    }

    #[inline]
    fn step<M: TerrainMap + ?Sized>(
        body: &mut Robot,
        &[[vl, vr]]: &[[f64; 2]; 1],
        map: &M,
    ) -> Result<[Contact; 2], Error> {
        body.step(vl, vr, map)
    }

    #[inline]
    fn load_torques(contacts: &[Contact; 2]) -> [[f64; 2]; 1] {
        [[contacts[0].load_torque, contacts[1].load_torque]]
    }

    fn trace_row(
        t: f64,
        body: &Robot,
        out: &DriveOutput<f64, 1>,
        _input: &DriveInput<f64, 1>,
        contacts: &[Contact; 2],
        &[[vl, vr]]: &[[f64; 2]; 1],
    ) -> TraceRow {
        let s = body.state();
        let out = TwoWheelOutput::from(*out);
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
}

impl<const N: usize> Plant<N> for SkidSteerParams<N> {
    type Body = SkidSteer<N>;
    type Contacts = [[SkidContact; 2]; N];
    type Row = SkidTraceRow<N>;

    fn validate(&self) -> Result<(), Error> {
        SkidSteerParams::validate(self)
    }

    fn body(&self, h: f64) -> Result<SkidSteer<N>, Error> {
        SkidSteer::new(*self, h)
    }

    #[inline]
    fn shafts(body: &SkidSteer<N>) -> ([[f64; 2]; N], [[f64; 2]; N]) {
        let s = body.state();
        (s.angles, s.motors.map(|axle| axle.map(|m| m.current)))
    }

    #[inline]
    fn pose(body: &SkidSteer<N>) -> (f64, f64, f64) {
        let s = body.state();
        (s.x, s.y, s.heading)
    }

    #[inline]
    fn yaw_rate(body: &SkidSteer<N>) -> f64 {
        body.state().yaw_rate
    }

    #[inline]
    fn step<M: TerrainMap + ?Sized>(
        body: &mut SkidSteer<N>,
        voltage: &[[f64; 2]; N],
        map: &M,
    ) -> Result<[[SkidContact; 2]; N], Error> {
        body.step(voltage, map)
    }

    #[inline]
    fn load_torques(contacts: &[[SkidContact; 2]; N]) -> [[f64; 2]; N] {
        contacts.map(|a| a.map(|c| c.load_torque))
    }

    fn trace_row(
        t: f64,
        body: &SkidSteer<N>,
        out: &DriveOutput<f64, N>,
        input: &DriveInput<f64, N>,
        contacts: &[[SkidContact; 2]; N],
        voltage: &[[f64; 2]; N],
    ) -> SkidTraceRow<N> {
        let s = body.state();
        SkidTraceRow {
            t_s: t,
            x_m: s.x,
            y_m: s.y,
            heading_rad: s.heading,
            torque_est_nm: out.wheels.map(|a| a.map(|w| w.observer.torque)),
            speed_rad_s: input.speed,
            torque_true_nm: Self::load_torques(contacts),
            standout_nm: out.standout,
            slip: contacts.map(|a| a.map(|c| c.slip)),
            reference_rad_s: [out.wheels[0][0].reference, out.wheels[0][1].reference],
            voltage_v: *voltage,
            ground: contacts.map(|a| a.map(|c| c.ground)),
        }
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

/// One control period of a traced two-wheel run. Speeds are motor-shaft speeds; torques are
/// at the motor shaft; slips are ratios. It serialises (csv and serde,
/// [`write_csv`](super::write_csv)) with the field names as the header, floats at full
/// precision and the surfaces as `unknown`, `firm` or `loose`.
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

/// One control period of a traced skid-steer run, `[axle][side]` where per wheel.
///
/// ```text
/// standout[k][s] = T̂[k][s] − (1/N) Σ_j T̂[j][s]      (N·m, the drive's `standout`)
/// ```
///
/// ```
/// use terrain_observer::sim::{Ground, SkidScenario, Uniform};
/// let sc = SkidScenario::<2> { max_time: 0.01, ..SkidScenario::platform() };
/// let run = sc.run(&Uniform(Ground::CEMENT), true)?;
/// assert_eq!(run.trace.len(), 10);
/// assert_eq!(run.trace[0].ground, [["cement"; 2]; 2]);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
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
