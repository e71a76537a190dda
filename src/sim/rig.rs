//! The robot on a test stand, wheels lifted: each motor turns its wheel against its own
//! friction only, read through the robot's sensors. The commissioning manoeuvre of
//! [`ident`](crate::ident) runs here.
//!
//! ```text
//! L di/dt = V − R i − Kv ω,   J dω/dt = Kt i − B ω − C sgn_ε(ω)      (the plant's motors, no ground)
//! ```
//!
//! The motors step by their exact ZOH model with the Coulomb term held over each sub-step and
//! the shaft angles by the trapezoid, as in [`Robot`](super::Robot); the sensors are
//! [`Sensors`] (quantised encoder, seeded current noise), the drivers [`Driver`].

use super::robot::{RobotParams, RobotState};
use super::scenario::Driver;
use super::sensors::{SensorParams, Sensors};
use crate::discretise::Discretisation;
use crate::error::{Error, finite, positive};
use crate::friction::{SmoothSign, Stribeck};
use crate::ident::{Manoeuvre, Sample};
use crate::motor::{Motor, MotorParams};

/// The plant's motor as a real one differs from its datasheet `m`, drawn from `rng`: R ±10 %,
/// Kt = Kv ±5 %, B and C ±30 %, J ±10 % (uniform; L as in `m`). The robustness study
/// (`examples/monte_carlo.rs`) draws its plants with it.
///
/// ```
/// use rand::SeedableRng;
/// use terrain_observer::MotorParams;
/// use terrain_observer::sim::rig::perturbed;
/// let m = MotorParams::<f64>::platform_motor_1();
/// let p = perturbed(m, &mut rand_chacha::ChaCha8Rng::seed_from_u64(7));
/// assert_eq!(p.back_emf_constant, p.torque_constant);
/// assert!((p.resistance / m.resistance - 1.0).abs() <= 0.1);
/// ```
pub fn perturbed<R: rand::Rng + ?Sized>(m: MotorParams<f64>, rng: &mut R) -> MotorParams<f64> {
    let k = rng.random_range(0.95..1.05);
    MotorParams {
        resistance: m.resistance * rng.random_range(0.9..1.1),
        back_emf_constant: m.back_emf_constant * k,
        torque_constant: m.torque_constant * k,
        viscous_friction: m.viscous_friction * rng.random_range(0.7..1.3),
        coulomb_friction: m.coulomb_friction * rng.random_range(0.7..1.3),
        inertia: m.inertia * rng.random_range(0.9..1.1),
        ..m
    }
}

/// The platform robot with both motors drawn by [`perturbed`] (the left, then the right)
/// from `rng`: a robot whose motors differ from their datasheet as a real one's do. The
/// commissioning example's robot of seed `k` is `perturbed_platform(&mut
/// ChaCha8Rng::seed_from_u64(k))`, and the sand/cement example's `--plant-seed k` drives it.
///
/// ```
/// use rand::SeedableRng;
/// use terrain_observer::sim::{RobotParams, rig::perturbed_platform};
/// let r = perturbed_platform(&mut rand_chacha::ChaCha8Rng::seed_from_u64(0));
/// let nominal = RobotParams::platform();
/// assert_ne!(r.left_motor, nominal.left_motor);
/// assert_eq!(r.wheel_radius, nominal.wheel_radius);
/// ```
pub fn perturbed_platform<R: rand::Rng + ?Sized>(rng: &mut R) -> RobotParams {
    let mut r = RobotParams::platform();
    r.left_motor = perturbed(r.left_motor, rng);
    r.right_motor = perturbed(r.right_motor, rng);
    r
}

/// The two motors of a robot with its wheels lifted (see the [module docs](self)).
///
/// ```
/// use terrain_observer::sim::{RobotParams, rig::Rig};
/// let mut rig = Rig::new(&RobotParams::platform(), 1e-3)?;
/// for _ in 0..3000 { rig.step(12.0, 12.0)?; }
/// // free running at 12 V: (Kt V − R C)/(R B + Kt Kv) ≈ 74 rad/s
/// let w = rig.state().left.speed;
/// assert!((w - 74.1).abs() < 0.5, "{w}");
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Rig {
    motors: [Motor<f64>; 2],
    coulomb: [f64; 2],
    sign: SmoothSign<f64>,
    state: RobotState,
    sub_step: f64,
    /// static friction and the Stribeck curve in place of `C sgn_ε(ω)`, with each motor's Kt
    stiction: [Option<(Stribeck<f64>, f64)>; 2],
}

impl Rig {
    /// `robot`'s motors (and its Coulomb ε) at rest, integrated with sub-step `sub_step` (s).
    ///
    /// # Errors
    /// The error of [`RobotParams::validate`], or [`Error::NonPositive`] naming `"sub_step"`.
    pub fn new(robot: &RobotParams, sub_step: f64) -> Result<Self, Error> {
        robot.validate()?;
        let h = positive(sub_step, "sub_step")?;
        Ok(Self {
            motors: [
                Motor::new(robot.left_motor, h, Discretisation::ZeroOrderHold)?,
                Motor::new(robot.right_motor, h, Discretisation::ZeroOrderHold)?,
            ],
            coulomb: [
                robot.left_motor.coulomb_friction,
                robot.right_motor.coulomb_friction,
            ],
            sign: SmoothSign::new(robot.coulomb_epsilon),
            state: RobotState::default(),
            sub_step: h,
            stiction: [None, None],
        })
    }

    /// The rig with each motor's friction (left, right) stuck at zero speed up to its static
    /// level and on its Stribeck curve while it turns, in place of `C sgn_ε(ω)` (Karnopp's
    /// stick-slip: a shaft whose speed crosses zero within a sub-step stops there; a stopped
    /// one stays stopped while Kt i is within ±C_s, and breaks away against C_s beyond).
    ///
    /// ```
    /// use terrain_observer::friction::Stribeck;
    /// use terrain_observer::sim::{RobotParams, rig::Rig};
    /// let p = RobotParams::platform();
    /// let c = p.left_motor.coulomb_friction;
    /// let f = Stribeck { coulomb: c, static_friction: 1.3 * c, stribeck_speed: 1.0 };
    /// let mut rig = Rig::new(&p, 1e-4)?.with_stiction([f, f])?;
    /// // 0.5 V drives Kt·V/R ≈ 7 mN·m, within the 25 mN·m that holds the shaft
    /// for _ in 0..5000 { rig.step(0.5, 0.5)?; }
    /// assert_eq!(rig.state().left.speed, 0.0);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    ///
    /// # Errors
    /// The error of [`Stribeck::validate`].
    pub fn with_stiction(mut self, friction: [Stribeck<f64>; 2]) -> Result<Self, Error> {
        for (w, f) in friction.iter().enumerate() {
            f.validate()?;
            let kt = self.motors[w].params().map_or(0.0, |p| p.torque_constant);
            self.stiction[w] = Some((*f, kt));
        }
        Ok(self)
    }

    /// One sub-step with the motor voltages (V) held.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"left_voltage"` or `"right_voltage"`; the state is then
    /// unchanged.
    pub fn step(&mut self, left_voltage: f64, right_voltage: f64) -> Result<&RobotState, Error> {
        finite(left_voltage, "left_voltage")?;
        finite(right_voltage, "right_voltage")?;
        let s = self.state;
        let load = [
            self.coulomb[0] * self.sign.at(s.left.speed),
            self.coulomb[1] * self.sign.at(s.right.speed),
        ];
        let mut motors = self.motors;
        let (l, r) = if self.stiction == [None, None] {
            (
                motors[0].step(left_voltage, load[0])?,
                motors[1].step(right_voltage, load[1])?,
            )
        } else {
            (
                stick_slip(&mut motors[0], self.stiction[0], left_voltage, load[0])?,
                stick_slip(&mut motors[1], self.stiction[1], right_voltage, load[1])?,
            )
        };
        self.motors = motors;
        let h = self.sub_step;
        let st = &mut self.state;
        st.left_angle += 0.5 * h * (st.left.speed + l.speed);
        st.right_angle += 0.5 * h * (st.right.speed + r.speed);
        st.left = l;
        st.right = r;
        Ok(&self.state)
    }

    /// The state (the motors' currents, speeds and shaft angles; the body stays at rest).
    pub fn state(&self) -> &RobotState {
        &self.state
    }

    /// Back to rest.
    pub fn reset(&mut self) {
        self.motors.iter_mut().for_each(Motor::reset);
        self.state = RobotState::default();
    }
}

/// One sub-step of a motor with Karnopp's stick-slip friction (see [`Rig::with_stiction`]), or
/// with the load `coulomb` when it has none.
fn stick_slip(
    motor: &mut Motor<f64>,
    stiction: Option<(Stribeck<f64>, f64)>,
    voltage: f64,
    coulomb: f64,
) -> Result<crate::motor::MotorState<f64>, Error> {
    let Some((f, kt)) = stiction else {
        return motor.step(voltage, coulomb);
    };
    let s = motor.state();
    let (load, stuck) = if s.speed == 0.0 {
        let driving = kt * s.current;
        match f.holding(driving) {
            Some(t) => (t, true),
            None => (f.static_friction.copysign(driving), false),
        }
    } else {
        (f.torque(s.speed), false)
    };
    let mut next = motor.step(voltage, load)?;
    if stuck || (s.speed != 0.0 && next.speed.signum() != s.speed.signum()) {
        next.speed = 0.0;
        motor.set_state(next)?;
    }
    Ok(next)
}

/// Runs `manoeuvre` on both motors of `robot` with its wheels lifted and returns each motor's
/// log as the controller would record it: the commanded voltage, the sensors' current and
/// speed, no load. The motors get the command through `driver`; the plant runs `sub_steps`
/// sub-steps per sample.
///
/// ```
/// use terrain_observer::ident::{IdentParams, Manoeuvre, identify};
/// use terrain_observer::sim::{Driver, RobotParams, SensorParams, rig::record};
/// let robot = RobotParams::platform();
/// let man = Manoeuvre::platform();
/// let [left, _] = record(&robot, &man, SensorParams::default(), &Driver::IDEAL, 1)?;
/// let fit = identify(IdentParams::new(man.sample_time), left)?;
/// let err = fit.motor.resistance / robot.left_motor.resistance - 1.0;
/// assert!(err.abs() < 0.02, "{err}");
/// # Ok::<(), terrain_observer::Error>(())
/// ```
///
/// # Errors
/// The settings' errors ([`RobotParams::validate`], [`Manoeuvre::validate`],
/// [`SensorParams::validate`], [`Driver::validate`]); [`Error::NonPositive`] naming
/// `"sub_steps"`.
pub fn record(
    robot: &RobotParams,
    manoeuvre: &Manoeuvre<f64>,
    sensors: SensorParams,
    driver: &Driver,
    sub_steps: u32,
) -> Result<[Vec<Sample<f64>>; 2], Error> {
    record_with(robot, None, manoeuvre, sensors, driver, sub_steps)
}

/// [`record`] with each motor's stick-slip friction (left, right; see [`Rig::with_stiction`])
/// when `stiction` is `Some`, `record` itself when it is `None`.
///
/// ```
/// use terrain_observer::friction::Stribeck;
/// use terrain_observer::ident::{IdentParams, Manoeuvre, identify};
/// use terrain_observer::sim::{Driver, RobotParams, SensorParams, rig::record_with};
/// let robot = RobotParams::platform();
/// let c = robot.left_motor.coulomb_friction;
/// let f = Stribeck { coulomb: c, static_friction: 1.4 * c, stribeck_speed: 1.0 };
/// let man = Manoeuvre::platform();
/// let [left, _] = record_with(&robot, Some([f, f]), &man, SensorParams::default(), &Driver::IDEAL, 10)?;
/// let fit = identify(IdentParams::new(man.sample_time), left)?;
/// // C is the kinetic level
/// let err = fit.motor.coulomb_friction / c - 1.0;
/// assert!(err.abs() < 0.1, "{err}");
/// # Ok::<(), terrain_observer::Error>(())
/// ```
///
/// # Errors
/// Those of [`record`] and [`Rig::with_stiction`].
pub fn record_with(
    robot: &RobotParams,
    stiction: Option<[Stribeck<f64>; 2]>,
    manoeuvre: &Manoeuvre<f64>,
    sensors: SensorParams,
    driver: &Driver,
    sub_steps: u32,
) -> Result<[Vec<Sample<f64>>; 2], Error> {
    manoeuvre.validate()?;
    driver.validate()?;
    if sub_steps == 0 {
        return Err(Error::NonPositive { name: "sub_steps" });
    }
    let ts = manoeuvre.sample_time;
    let mut rig = Rig::new(robot, ts / f64::from(sub_steps))?;
    if let Some(f) = stiction {
        rig = rig.with_stiction(f)?;
    }
    let mut sensors = Sensors::new(sensors)?;
    let n = manoeuvre.len() as usize;
    let mut log = [Vec::with_capacity(n), Vec::with_capacity(n)];
    for k in 0..manoeuvre.len() {
        let m = sensors.read(rig.state(), ts);
        let v = manoeuvre.voltage(k);
        log[0].push(Sample {
            voltage: v,
            current: m.left_current,
            speed: m.left_speed,
            load: 0.0,
        });
        log[1].push(Sample {
            voltage: v,
            current: m.right_current,
            speed: m.right_speed,
            load: 0.0,
        });
        let (vl, vr) = (driver.apply(0, v), driver.apply(1, v));
        for _ in 0..sub_steps {
            rig.step(vl, vr)?;
        }
    }
    Ok(log)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lifted_motor_settles_where_the_closed_form_says() {
        let p = RobotParams::platform();
        let mut rig = Rig::new(&p, 1e-3).unwrap();
        for _ in 0..8000 {
            rig.step(6.0, -6.0).unwrap();
        }
        let m = p.left_motor;
        let expect = (m.torque_constant * 6.0 - m.resistance * m.coulomb_friction)
            / (m.resistance * m.viscous_friction + m.torque_constant * m.back_emf_constant);
        approx::assert_relative_eq!(rig.state().left.speed, expect, max_relative = 1e-6);
        assert!(rig.state().right.speed < 0.0);
        let before = *rig.state();
        assert_eq!(
            rig.step(f64::NAN, 0.0).unwrap_err(),
            Error::NonFinite {
                name: "left_voltage"
            }
        );
        assert_eq!(*rig.state(), before);
        rig.reset();
        assert_eq!(*rig.state(), RobotState::default());
    }
}
