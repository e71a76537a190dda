//! The plant: a planar differential-drive robot with two geared PMDC motors, longitudinal
//! wheel slip and no lateral slip.
//!
//! ```text
//! contact speeds     v_L = v − L ψ̇,   v_R = v + L ψ̇                 (m/s)
//! rim speeds         u_i = r ω_i / n                                  (ω_i: motor rad/s)
//! contact forces     F_i = μ_i(s_i) N,  R_i = f_i N sgn_ε(v_i)        (see `ground`)
//! motors             L di/dt = V − R i − Kv ω
//!                    J dω/dt = Kt i − B ω − C sgn_ε(ω) − r F / n
//! body               m dv/dt  = (F_L − R_L) + (F_R − R_R)
//!                    I dψ̇/dt  = L [(F_R − R_R) − (F_L − R_L)]
//! pose               dx/dt = v cos ψ,  dy/dt = v sin ψ,  dψ/dt = ψ̇
//! ```
//!
//! Integrator, per sub-step h (the control period split in `sub_steps`): the contact forces
//! are evaluated at the start of the sub-step; each motor is advanced by its exact
//! zero-order-hold model over h with voltage and load (`r F/n + C sgn_ε ω`) held; the body by
//! semi-implicit Euler (speeds first, then the pose with the new speeds). The slip's
//! stiffest mode (λ ≈ dF/ds·(1/m)/v_ε ≈ 5000 1/s at walking pace from standstill) needs
//! h·λ < 2: h = 0.25 ms (4 sub-steps at 1 kHz) gives 1.2. Halving h changes the final
//! lateral deviation of the sand run by less than 1 mm without the algorithm and less than
//! 5 mm with it, and 2 to 32 sub-steps stay within 1 mm and 10 mm of each other
//! (`tests/sim.rs`; in closed loop the quantised encoder turns a finer plant into another
//! noise draw).

use super::ground::{Ground, slip_ratio};
use super::map::TerrainMap;
use crate::real::positive;
use crate::{Discretisation, Error, Motor, MotorParams, MotorState};

/// Standard gravity, m/s².
pub const GRAVITY: f64 = 9.80665;

/// The robot's physical parameters (SI units).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RobotParams {
    /// Total mass m, kg.
    pub mass: f64,
    /// Yaw inertia I about the vertical axis, kg·m².
    pub yaw_inertia: f64,
    /// Half the distance between the wheels L, m.
    pub half_track: f64,
    /// Wheel radius r, m.
    pub wheel_radius: f64,
    /// Gear ratio n (motor turns per wheel turn).
    pub gear_ratio: f64,
    /// Share of the weight on the two driven wheels together (the rest on a caster).
    pub driven_weight_fraction: f64,
    /// The left motor (plant).
    pub left_motor: MotorParams<f64>,
    /// The right motor (plant).
    pub right_motor: MotorParams<f64>,
    /// Width of the smooth sign of the motors' Coulomb friction, rad/s.
    pub coulomb_epsilon: f64,
    /// v_ε of the slip ratio and of the rolling resistance's sign, m/s.
    pub slip_epsilon: f64,
}

impl RobotParams {
    /// The platform of DESIGN.md section 3: 3 kg, 90 % of it on the driven wheels, half track
    /// 0.1 m, wheels of 0.05 m radius behind a 10:1 gearbox, the two Table 1 motors in the
    /// documented B reading (they differ, so equal voltages do not drive straight).
    pub fn platform() -> Self {
        Self {
            mass: 3.0,
            yaw_inertia: 0.04,
            half_track: 0.1,
            wheel_radius: 0.05,
            gear_ratio: 10.0,
            driven_weight_fraction: 0.9,
            left_motor: MotorParams::platform_motor_1(),
            right_motor: MotorParams::platform_motor_2(),
            coulomb_epsilon: 0.5,
            slip_epsilon: 0.02,
        }
    }

    /// The normal load on each driven wheel, N.
    pub fn normal_load(&self) -> f64 {
        0.5 * self.mass * GRAVITY * self.driven_weight_fraction
    }

    /// Checks every field.
    ///
    /// # Errors
    /// The error naming the first bad field.
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.mass, "mass")?;
        positive(self.yaw_inertia, "yaw_inertia")?;
        positive(self.half_track, "half_track")?;
        positive(self.wheel_radius, "wheel_radius")?;
        positive(self.gear_ratio, "gear_ratio")?;
        positive(self.driven_weight_fraction, "driven_weight_fraction")?;
        if self.driven_weight_fraction > 1.0 {
            return Err(Error::OutOfRange {
                name: "driven_weight_fraction",
                expected: "in (0, 1]",
            });
        }
        self.left_motor.validate()?;
        self.right_motor.validate()?;
        positive(self.coulomb_epsilon, "coulomb_epsilon")?;
        positive(self.slip_epsilon, "slip_epsilon")?;
        Ok(())
    }
}

/// The plant's state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RobotState {
    /// Left motor current (A) and speed (rad/s).
    pub left: MotorState<f64>,
    /// Right motor current (A) and speed (rad/s).
    pub right: MotorState<f64>,
    /// Left motor shaft angle, rad (for the encoder).
    pub left_angle: f64,
    /// Right motor shaft angle, rad.
    pub right_angle: f64,
    /// Forward speed v, m/s.
    pub speed: f64,
    /// Yaw rate ψ̇, rad/s (counter-clockwise positive).
    pub yaw_rate: f64,
    /// Position x along the desired line, m.
    pub x: f64,
    /// Lateral position y (left positive), m.
    pub y: f64,
    /// Heading ψ, rad (0 along the line).
    pub heading: f64,
}

/// One wheel's contact during a sub-step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact {
    /// The surface name.
    pub ground: &'static str,
    /// Slip ratio s.
    pub slip: f64,
    /// Traction F, N.
    pub traction: f64,
    /// Rolling resistance R, N.
    pub resistance: f64,
    /// The load torque at the motor shaft, r F / n, N·m (what the rolling torque observer
    /// estimates).
    pub load_torque: f64,
}

/// The simulated robot (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct Robot {
    params: RobotParams,
    motors: [Motor<f64>; 2],
    state: RobotState,
    sub_step: f64,
    normal: f64,
    /// sin and cos of `state.heading`, kept with it (one `sin_cos` per sub-step)
    sin_cos: (f64, f64),
    /// 1/v_ε and 1/ε of the smooth signs (no division for them on the hot path)
    inv_slip_eps: f64,
    inv_coulomb_eps: f64,
    /// r/n, h/m and h·L/I (no division for them on the hot path)
    r_over_n: f64,
    h_over_m: f64,
    h_l_over_i: f64,
}

impl Robot {
    /// A robot at rest at the origin, heading along x, integrated with sub-step `sub_step` (s).
    ///
    /// # Errors
    /// The error of [`RobotParams::validate`] or of the motors' discretisation.
    pub fn new(params: RobotParams, sub_step: f64) -> Result<Self, Error> {
        params.validate()?;
        let h = positive(sub_step, "sub_step")?;
        Ok(Self {
            params,
            motors: [
                Motor::new(params.left_motor, h, Discretisation::ZeroOrderHold)?,
                Motor::new(params.right_motor, h, Discretisation::ZeroOrderHold)?,
            ],
            state: RobotState::default(),
            sub_step: h,
            normal: params.normal_load(),
            sin_cos: (0.0, 1.0),
            inv_slip_eps: 1.0 / params.slip_epsilon,
            inv_coulomb_eps: 1.0 / params.coulomb_epsilon,
            r_over_n: params.wheel_radius / params.gear_ratio,
            h_over_m: h / params.mass,
            h_l_over_i: h * params.half_track / params.yaw_inertia,
        })
    }

    /// The contact of both wheels in the present state (left, right).
    pub fn contacts(&self, map: &dyn TerrainMap) -> [Contact; 2] {
        let p = &self.params;
        let s = &self.state;
        let (sin, cos) = self.sin_cos;
        let l = p.half_track;
        let wheel = |motor_speed: f64, v_contact: f64, pos: (f64, f64)| {
            let g: &Ground = map.ground_at(pos.0, pos.1);
            let rim = self.r_over_n * motor_speed;
            let slip = slip_ratio(rim, v_contact, p.slip_epsilon);
            let traction = g.traction(slip) * self.normal;
            Contact {
                ground: g.name,
                slip,
                traction,
                resistance: g.resistance_with(self.normal, v_contact, self.inv_slip_eps),
                load_torque: self.r_over_n * traction,
            }
        };
        [
            wheel(
                s.left.speed,
                s.speed - l * s.yaw_rate,
                (s.x - l * sin, s.y + l * cos),
            ),
            wheel(
                s.right.speed,
                s.speed + l * s.yaw_rate,
                (s.x + l * sin, s.y - l * cos),
            ),
        ]
    }

    /// Advances one sub-step with the motor voltages (V) held, and returns the contacts it
    /// used.
    pub fn step(
        &mut self,
        left_voltage: f64,
        right_voltage: f64,
        map: &dyn TerrainMap,
    ) -> [Contact; 2] {
        let c = self.contacts(map);
        let p = self.params;
        let h = self.sub_step;
        let inv_eps = self.inv_coulomb_eps;
        let s = &mut self.state;
        let load_l = c[0].load_torque + p.left_motor.coulomb_torque_with(s.left.speed, inv_eps);
        let load_r = c[1].load_torque + p.right_motor.coulomb_torque_with(s.right.speed, inv_eps);
        // the motors' inputs are bounded (clamped voltages, forces ≤ c1·N): steps never refuse
        if let (Ok(l), Ok(r)) = (
            self.motors[0].step(left_voltage, load_l),
            self.motors[1].step(right_voltage, load_r),
        ) {
            s.left_angle += 0.5 * h * (s.left.speed + l.speed);
            s.right_angle += 0.5 * h * (s.right.speed + r.speed);
            s.left = l;
            s.right = r;
        }
        let (net_l, net_r) = (
            c[0].traction - c[0].resistance,
            c[1].traction - c[1].resistance,
        );
        s.speed += self.h_over_m * (net_l + net_r);
        s.yaw_rate += self.h_l_over_i * (net_r - net_l);
        s.heading += h * s.yaw_rate;
        self.sin_cos = s.heading.sin_cos();
        let (sin, cos) = self.sin_cos;
        s.x += h * s.speed * cos;
        s.y += h * s.speed * sin;
        c
    }

    /// The state.
    pub fn state(&self) -> &RobotState {
        &self.state
    }

    /// The parameters.
    pub fn params(&self) -> &RobotParams {
        &self.params
    }

    /// The sub-step h, s.
    pub fn sub_step(&self) -> f64 {
        self.sub_step
    }
}
