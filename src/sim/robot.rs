//! The plant: a planar differential-drive robot with two geared PMDC motors, longitudinal
//! wheel slip and no lateral slip.
//!
//! ```text
//! contact speeds     v_L = v − L ψ̇,   v_R = v + L ψ̇                 (m/s)
//! rim speeds         u_i = r_i ω_i / n                                (ω_i: motor rad/s)
//! contact forces     F_i = μ_i(s_i) N_i,  R_i = f_i N_i sgn_ε(v_i)    (see `ground`)
//! motors             L di/dt = V − R i − Kv ω
//!                    J dω/dt = Kt i − B ω − C sgn_ε(ω) − r_i F_i / n
//! body               m dv/dt  = (F_L − R_L) + (F_R − R_R)
//!                    I dψ̇/dt  = L [(F_R − R_R) − (F_L − R_L)]
//! pose               dx/dt = v cos ψ,  dy/dt = v sin ψ,  dψ/dt = ψ̇
//! ```
//!
//! Each wheel's radius r_i and normal load N_i are the nominal `wheel_radius` and
//! [`normal_load`](RobotParams::normal_load) times that wheel's factors in
//! [`RobotParams::wheels`] ([`WheelScales`], exactly 1 by default).
//!
//! Integrator, per sub-step h (the control period split in `sub_steps`; one by default):
//!
//! ```text
//! 1. start-of-step traction F = μ(s) N, resistance R, motor friction C sgn_ε(ω), and the
//!    traction's stiffness in the relative speed z = u − v_c (m/s):
//!        k = max(dμ/ds, 0) · N_i / max(|u|, |v_c|, v_ε)                   (N·s/m)
//! 2. with the motors advanced by their exact ZOH model (voltage and load held) and the body
//!    by Euler, the change of z over the sub-step is linear in the two tractions:
//!        Δz = c0 − H F,   H = h [[a_L, b], [b, a_R]]
//!        a_i = (r_i/n)² (−Bd₂₂,ᵢ / h) + 1/m + L²/I,   b = 1/m − L²/I        (1/kg)
//!    (c0: the change without traction; Bd₂₂ ≈ −h/J is the ZOH model's load-to-speed entry)
//! 3. one linearly implicit (Rosenbrock–Euler) step in the tractions, F⁺ = F + K Δz(F⁺):
//!        F⁺ = (1 + K H)⁻¹ (F + K c0),   K = diag(k_L, k_R)
//!    with K of the previous sub-step (a lagged Jacobian, as in W-methods: it keeps the 2×2
//!    solve's division off this sub-step's critical path; the first sub-step is explicit)
//! 4. motors by their ZOH model with load r_i F⁺/n + C sgn_ε(ω) held; body by semi-implicit
//!    Euler with F⁺ − R (speeds first, then the pose with the new speeds); the heading's
//!    sin/cos are rotated by the turn's series and recomputed every 1024 sub-steps.
//! ```
//!
//! Why implicit: near standstill on cement k ≈ c1 c2 N / v_ε ≈ 1.4·10⁴ N·s/m and a ≈ 0.62
//! 1/kg, so h·a·k ≈ 8.6 at h = 1 ms, far past explicit Euler's limit of 2 (an explicit
//! scheme needs 4 sub-steps there and still rings at the start). The step is stable
//! for any h, and a state with Δz = 0 is a fixed point whatever K is, so the slip the model
//! settles to is not changed by the integrator. The cross term b matters: with the diagonal
//! alone the wheels' common mode drifts when h·b·k > 1 (≈ 1.15 here). With 1 sub-step the
//! start-up slip is within 5·10⁻⁵ of a 32-sub-step run, and the sand runs' final lateral
//! deviation moves by less than 1 mm without the algorithm and 5 mm with it over 1 to 32
//! sub-steps (`tests/sim.rs`; in closed loop the quantised encoder turns a finer plant into
//! another noise draw).

use super::ground::Ground;
use super::map::TerrainMap;
use crate::discretise::Discretisation;
use crate::error::{Error, finite, positive};
use crate::friction::SmoothSign;
use crate::geometry::Geometry;
use crate::motor::{Motor, MotorParams, MotorState};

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
    /// Wheel radius r, m (the nominal one: each wheel's is r times its
    /// [`wheels`](Self::wheels) factor).
    pub wheel_radius: f64,
    /// Gear ratio n (motor turns per wheel turn).
    pub gear_ratio: f64,
    /// Share of the weight on the two driven wheels together (the rest on a caster).
    pub driven_weight_fraction: f64,
    /// Each driven wheel's radius and normal load as factors of the nominal ones
    /// (`[0][0]` left, `[0][1]` right; exactly 1 by default, and read as that where a
    /// serialised robot lacks them).
    #[cfg_attr(feature = "serde", serde(default, with = "one_axle_scales"))]
    pub wheels: WheelScales<1>,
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
    /// The simulated platform: 3 kg, 90 % of it on the driven wheels, half track
    /// 0.1 m, wheels of 0.05 m radius behind a 10:1 gearbox, the two Table 1 motors in the
    /// documented B reading (they differ, so equal voltages do not drive straight).
    pub fn platform() -> Self {
        let g = Geometry::<f64>::platform();
        Self {
            mass: 3.0,
            yaw_inertia: 0.04,
            half_track: g.half_track,
            wheel_radius: g.wheel.radius,
            gear_ratio: g.wheel.gear_ratio,
            driven_weight_fraction: 0.9,
            wheels: WheelScales::NOMINAL,
            left_motor: MotorParams::platform_motor_1(),
            right_motor: MotorParams::platform_motor_2(),
            coulomb_epsilon: 0.5,
            slip_epsilon: 0.02,
        }
    }

    /// The nominal normal load on each driven wheel, N: the plant's, 13.24 N for
    /// [`platform`](Self::platform) (wheel w carries it times
    /// `wheels.normal_load_scale[0][w]`).
    ///
    /// ```text
    /// N = ½ · m · g · driven_weight_fraction
    /// ```
    ///
    /// The simulated controller is not told this value: [`Geometry::platform`] gives it
    /// 13.0 N, a user's few-percent knowledge of the load, deliberately (its docs give the
    /// sand/cement example's sensitivity to the difference).
    ///
    /// ```
    /// use terrain_observer::sim::RobotParams;
    /// let n = RobotParams::platform().normal_load();
    /// approx::assert_relative_eq!(n, 0.5 * 3.0 * 9.80665 * 0.9);
    /// assert!((n - 13.24).abs() < 0.005);
    /// ```
    pub fn normal_load(&self) -> f64 {
        0.5 * self.mass * GRAVITY * self.driven_weight_fraction
    }

    /// Checks every field.
    ///
    /// # Errors
    /// The error naming the first bad field.
    pub fn validate(&self) -> Result<(), Error> {
        let sizes = [self.mass, self.yaw_inertia, self.half_track];
        check_body(sizes, self.wheel_radius, self.gear_ratio)?;
        positive(self.driven_weight_fraction, "driven_weight_fraction")?;
        if self.driven_weight_fraction > 1.0 {
            return Err(Error::OutOfRange {
                name: "driven_weight_fraction",
                expected: "in (0, 1]",
            });
        }
        self.wheels.validate()?;
        self.left_motor.validate()?;
        self.right_motor.validate()?;
        check_epsilons(self.coulomb_epsilon, self.slip_epsilon)
    }
}

/// Each wheel's radius and normal load as factors of the plant's nominal ones, `[axle][side]`
/// (side 0 left, 1 right): what a real robot's wheels differ by (a worn or under-inflated
/// tyre, a load that is not split evenly), which the controller, given the nominal values,
/// does not know.
///
/// ```text
/// r[k][s] = radius_scale[k][s] · r                         (m; the plant's wheel_radius)
/// N[k][s] = normal_load_scale[k][s] · N_k                  (N; the plant's static load)
/// ```
///
/// The plant uses wheel (k, s)'s own radius wherever its physics has one (the rim speed
/// r ω/n, the load torque r F/n at the motor shaft and the traction's coupling to the motor)
/// and its own load wherever it has a load (traction μ(s) N, rolling resistance f N, and on
/// the skid-steer plant the lateral scrub μ_y N). The default, [`NOMINAL`](Self::NOMINAL), is
/// exactly 1 everywhere, and with it the plants compute what they computed without the
/// factors, bit for bit. The loads are not renormalised: factors that do not average 1 change
/// the total weight on the wheels.
///
/// ```
/// use terrain_observer::Error;
/// use terrain_observer::sim::WheelScales;
/// let mut w = WheelScales::<2>::NOMINAL;
/// assert_eq!(w, WheelScales::default());
/// assert!(w.validate().is_ok());
/// w.radius_scale[1][0] = 0.0;
/// assert_eq!(w.validate(), Err(Error::NonPositive { name: "radius_scale" }));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelScales<const N: usize> {
    /// Each wheel's radius over the plant's `wheel_radius` (1).
    pub radius_scale: [[f64; 2]; N],
    /// Each wheel's normal load over the plant's static load of that wheel (1).
    pub normal_load_scale: [[f64; 2]; N],
}

impl<const N: usize> WheelScales<N> {
    /// Every factor exactly 1: the plant's nominal wheels.
    pub const NOMINAL: Self = Self {
        radius_scale: [[1.0; 2]; N],
        normal_load_scale: [[1.0; 2]; N],
    };

    /// Checks every factor: finite and positive.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming `"radius_scale"` or
    /// `"normal_load_scale"`, the radii first.
    pub fn validate(&self) -> Result<(), Error> {
        for s in self.radius_scale.as_flattened() {
            positive(*s, "radius_scale")?;
        }
        for s in self.normal_load_scale.as_flattened() {
            positive(*s, "normal_load_scale")?;
        }
        Ok(())
    }
}

impl<const N: usize> Default for WheelScales<N> {
    /// [`NOMINAL`](Self::NOMINAL).
    fn default() -> Self {
        Self::NOMINAL
    }
}

/// The serde form of a one-axle [`WheelScales`] (serde has no impl for arrays of a generic
/// length): the same two fields.
#[cfg(feature = "serde")]
mod one_axle_scales {
    use super::WheelScales;
    use serde::{Deserialize, Deserializer, Serialize, Serializer};

    #[derive(Serialize, Deserialize)]
    struct Form {
        radius_scale: [[f64; 2]; 1],
        normal_load_scale: [[f64; 2]; 1],
    }

    pub(super) fn serialize<S: Serializer>(w: &WheelScales<1>, s: S) -> Result<S::Ok, S::Error> {
        Form {
            radius_scale: w.radius_scale,
            normal_load_scale: w.normal_load_scale,
        }
        .serialize(s)
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<WheelScales<1>, D::Error> {
        let f = Form::deserialize(d)?;
        Ok(WheelScales {
            radius_scale: f.radius_scale,
            normal_load_scale: f.normal_load_scale,
        })
    }
}

/// The body's sizes (mass, yaw inertia, half track) and the wheels' (radius, gear ratio)
/// each positive and finite, in that order, by name.
pub(super) fn check_body(
    [mass, yaw_inertia, half_track]: [f64; 3],
    wheel_radius: f64,
    gear_ratio: f64,
) -> Result<(), Error> {
    positive(mass, "mass")?;
    positive(yaw_inertia, "yaw_inertia")?;
    positive(half_track, "half_track")?;
    positive(wheel_radius, "wheel_radius")?;
    positive(gear_ratio, "gear_ratio")?;
    Ok(())
}

/// The smooth signs' widths positive and finite: the motors' Coulomb friction's (rad/s),
/// then the slip ratio's and rolling resistance's (m/s).
pub(super) fn check_epsilons(coulomb_epsilon: f64, slip_epsilon: f64) -> Result<(), Error> {
    positive(coulomb_epsilon, "coulomb_epsilon")?;
    positive(slip_epsilon, "slip_epsilon")?;
    Ok(())
}

/// A wheel's longitudinal contact at the start of a sub-step, shared by both plants.
#[derive(Debug, Clone, Copy)]
pub(super) struct Longitudinal {
    /// s = (u − v_c)/max(|u|, |v_c|, v_ε)
    pub(super) slip: f64,
    /// F = μ(s) N, N
    pub(super) traction: f64,
    /// R = f N sgn_ε(v_c), N
    pub(super) resistance: f64,
    /// k = max(dμ/ds, 0)·N / max(|u|, |v_c|, v_ε), N·s/m
    pub(super) stiffness: f64,
}

/// The longitudinal contact of a wheel with rim speed `rim` and contact speed `v_contact`
/// (m/s) on `ground` under the normal load `normal` (N): the slip ratio of
/// [`slip_ratio`](super::slip_ratio) with its reciprocal kept for the stiffness.
#[inline(always)]
pub(super) fn longitudinal(
    ground: &Ground,
    rim: f64,
    v_contact: f64,
    normal: f64,
    slip_epsilon: f64,
    slip_sign: &SmoothSign<f64>,
) -> Longitudinal {
    let inv_den = 1.0 / rim.abs().max(v_contact.abs()).max(slip_epsilon);
    let slip = (rim - v_contact) * inv_den;
    let (force, slope) = ground.force_and_stiffness(slip, normal);
    Longitudinal {
        slip,
        traction: force,
        resistance: ground.resistance(normal, v_contact, slip_sign),
        stiffness: slope.max(0.0) * inv_den,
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
    /// Slip ratio s at the start of the sub-step.
    pub slip: f64,
    /// Traction F applied over the sub-step (after the implicit correction), N.
    pub traction: f64,
    /// Rolling resistance R, N.
    pub resistance: f64,
    /// The load torque at the motor shaft, r_i F / n, N·m with the wheel's own radius r_i
    /// (what the rolling torque observer estimates).
    pub load_torque: f64,
}

/// Heading steps smaller than this (rad) rotate the kept sin/cos by a series; larger ones,
/// and every [`RESYNC`]-th step, recompute them.
const SMALL_TURN: f64 = 1e-2;
const RESYNC: u32 = 1024;

/// The heading's (sin ψ, cos ψ), kept with it by both plants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) struct KeptHeading {
    /// (sin ψ, cos ψ)
    pub(super) sin_cos: (f64, f64),
    /// sub-steps since `sin_cos` was last recomputed from the heading
    since_sync: u32,
}

impl KeptHeading {
    /// Heading 0.
    pub(super) const ZERO: Self = Self {
        sin_cos: (0.0, 1.0),
        since_sync: 0,
    };

    /// The kept (sin ψ, cos ψ) after a heading step `turn` to `heading` (rad): rotated by
    /// the turn's series (exact to rounding for |turn| < 10⁻²) while the turn is small and
    /// fewer than [`RESYNC`] steps ran since the last recomputation, recomputed from
    /// `heading` otherwise.
    #[inline(always)]
    pub(super) fn advance(&mut self, heading: f64, turn: f64) {
        if turn.abs() < SMALL_TURN && self.since_sync < RESYNC {
            let t2 = turn * turn;
            let sin_t = turn
                * (1.0 - t2 * (1.0 / 6.0) * (1.0 - t2 * (1.0 / 20.0) * (1.0 - t2 * (1.0 / 42.0))));
            let cos_t = 1.0 - 0.5 * t2 * (1.0 - t2 * (1.0 / 12.0) * (1.0 - t2 * (1.0 / 30.0)));
            let (sn, cs) = self.sin_cos;
            self.sin_cos = (sn * cos_t + cs * sin_t, cs * cos_t - sn * sin_t);
            self.since_sync += 1;
        } else {
            self.sin_cos = heading.sin_cos();
            self.since_sync = 0;
        }
    }
}

/// The simulated robot (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct Robot {
    params: RobotParams,
    motors: [Motor<f64>; 2],
    state: RobotState,
    sub_step: f64,
    /// each wheel's normal load N_i, N
    normal: [f64; 2],
    /// sin and cos of `state.heading`, kept with it
    heading: KeptHeading,
    /// the smooth signs of the rolling resistance (v_ε) and the Coulomb friction (ε)
    slip_sign: SmoothSign<f64>,
    coulomb_sign: SmoothSign<f64>,
    /// each wheel's r_i/n, h/m and h·L/I (no division for them on the hot path)
    r_over_n: [f64; 2],
    h_over_m: f64,
    h_l_over_i: f64,
    /// h·a per wheel: minus the change of that wheel's relative speed z over one sub-step per
    /// newton of its own traction, a = (r_i/n)²·(−Bd₂₂/h) + 1/m + L²/I
    h_a: [f64; 2],
    /// h·b: the same for the other wheel's traction, b = 1/m − L²/I
    h_b: f64,
    stiffness: [f64; 2],
}

impl Robot {
    /// A robot at rest at the origin, heading along x, integrated with sub-step `sub_step` (s).
    ///
    /// # Errors
    /// The error of [`RobotParams::validate`] or of the motors' discretisation.
    pub fn new(params: RobotParams, sub_step: f64) -> Result<Self, Error> {
        params.validate()?;
        let h = positive(sub_step, "sub_step")?;
        let motors = [
            Motor::new(params.left_motor, h, Discretisation::ZeroOrderHold)?,
            Motor::new(params.right_motor, h, Discretisation::ZeroOrderHold)?,
        ];
        let [radius, load] = [
            params.wheels.radius_scale[0],
            params.wheels.normal_load_scale[0],
        ];
        // r·1 and N·1 are r and N exactly: nominal wheels step bit for bit as before the factors
        let rn = radius.map(|s| params.wheel_radius * s / params.gear_ratio);
        let body = h * (1.0 / params.mass + params.half_track.powi(2) / params.yaw_inertia);
        let h_a = [0, 1].map(|w| -rn[w] * rn[w] * motors[w].model().b.m22 + body);
        Ok(Self {
            params,
            motors,
            state: RobotState::default(),
            sub_step: h,
            normal: load.map(|s| params.normal_load() * s),
            heading: KeptHeading::ZERO,
            slip_sign: SmoothSign::new(params.slip_epsilon),
            coulomb_sign: SmoothSign::new(params.coulomb_epsilon),
            r_over_n: rn,
            h_over_m: h / params.mass,
            h_l_over_i: h * params.half_track / params.yaw_inertia,
            h_a,
            h_b: h * (1.0 / params.mass - params.half_track.powi(2) / params.yaw_inertia),
            stiffness: [0.0; 2],
        })
    }

    /// The contact speeds (v − Lψ̇, v + Lψ̇) and contact points of both wheels.
    #[inline]
    fn wheels(&self) -> ([f64; 2], [(f64, f64); 2]) {
        let s = &self.state;
        let (sin, cos) = self.heading.sin_cos;
        let l = self.params.half_track;
        (
            [s.speed - l * s.yaw_rate, s.speed + l * s.yaw_rate],
            [
                (s.x - l * sin, s.y + l * cos),
                (s.x + l * sin, s.y - l * cos),
            ],
        )
    }

    /// The contact of both wheels in the present state (left, right), before the sub-step's
    /// implicit correction.
    pub fn contacts<M: TerrainMap + ?Sized>(&self, map: &M) -> [Contact; 2] {
        let (v, pos) = self.wheels();
        core::array::from_fn(|w| self.contact(w, v[w], pos[w], map).0)
    }

    /// Wheel `w`'s contact at contact speed `v_contact` (m/s) and point `pos` (m), and the
    /// traction's stiffness k = max(dμ/ds, 0)·N / max(|u|, |v_c|, v_ε) (N·s/m).
    #[inline(always)]
    fn contact<M: TerrainMap + ?Sized>(
        &self,
        w: usize,
        v_contact: f64,
        pos: (f64, f64),
        map: &M,
    ) -> (Contact, f64) {
        let g: &Ground = map.ground_at(pos.0, pos.1);
        let speed = [self.state.left.speed, self.state.right.speed][w];
        let rim = self.r_over_n[w] * speed;
        let l = longitudinal(
            g,
            rim,
            v_contact,
            self.normal[w],
            self.params.slip_epsilon,
            &self.slip_sign,
        );
        (
            Contact {
                ground: g.name,
                slip: l.slip,
                traction: l.traction,
                resistance: l.resistance,
                load_torque: self.r_over_n[w] * l.traction,
            },
            l.stiffness,
        )
    }

    /// Advances one sub-step with the motor voltages (V) held, and returns the contacts it
    /// used.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"left_voltage"` or `"right_voltage"`; the state is then
    /// unchanged.
    #[inline]
    pub fn step<M: TerrainMap + ?Sized>(
        &mut self,
        left_voltage: f64,
        right_voltage: f64,
        map: &M,
    ) -> Result<[Contact; 2], Error> {
        finite(left_voltage, "left_voltage")?;
        finite(right_voltage, "right_voltage")?;
        let p = &self.params;
        let h = self.sub_step;
        let rn = self.r_over_n;
        let (v, pos) = self.wheels();
        let s = self.state;
        let motor = [(&p.left_motor, s.left), (&p.right_motor, s.right)];
        // start-of-step forces, the traction's stiffness k = dF/dz and the motors' friction
        // the implicit step uses the stiffness of the previous sub-step's start (a lagged
        // Jacobian: its division is then off the critical path of this sub-step)
        let k = self.stiffness;
        let (c0, k0) = self.contact(0, v[0], pos[0], map);
        let (c1, k1) = self.contact(1, v[1], pos[1], map);
        let mut c = [c0, c1];
        self.stiffness = [k0, k1];
        let coulomb =
            [0, 1].map(|w| motor[w].0.coulomb_friction * self.coulomb_sign.at(motor[w].1.speed));
        // Δz = c0 − H F: the change of the relative speeds z = r ω/n − v_c over the sub-step
        // (motors by their ZOH model, body by Euler) is linear in the tractions F; c0 is the
        // change without traction. One linearly implicit step F⁺ = F + K Δz⁺ with
        // Δz⁺ = c0 − H F⁺ gives F⁺ = (1 + K H)⁻¹ (F + K c0) (see the module docs).
        let (dv, dyaw) = (
            -self.h_over_m * (c[0].resistance + c[1].resistance),
            self.h_l_over_i * (c[0].resistance - c[1].resistance),
        );
        let l = p.half_track;
        let dvc = [dv - l * dyaw, dv + l * dyaw];
        let voltage = [left_voltage, right_voltage];
        let g: [f64; 2] = core::array::from_fn(|w| {
            let (a, b) = (&self.motors[w].model().a, &self.motors[w].model().b);
            let x = motor[w].1;
            let speed =
                (a.m21 * x.current + a.m22 * x.speed) + (b.m21 * voltage[w] + b.m22 * coulomb[w]);
            c[w].traction + k[w] * (rn[w] * (speed - x.speed) - dvc[w])
        });
        let (m11, m22) = (1.0 + k[0] * self.h_a[0], 1.0 + k[1] * self.h_a[1]);
        let (m12, m21) = (k[0] * self.h_b, k[1] * self.h_b);
        // det ≥ 1: the diagonal is ≥ 1 and a_L a_R > b²
        let inv_det = 1.0 / (m11 * m22 - m12 * m21);
        // the inverse's entries first: they do not wait for this sub-step's forces
        let (i11, i12, i21, i22) = (m22 * inv_det, m12 * inv_det, m21 * inv_det, m11 * inv_det);
        c[0].traction = i11 * g[0] - i12 * g[1];
        c[1].traction = i22 * g[1] - i21 * g[0];
        for (contact, rn) in c.iter_mut().zip(rn) {
            contact.load_torque = rn * contact.traction;
        }
        let st = &mut self.state;
        // the motors' inputs are finite and bounded (forces ≤ c1·N): steps never refuse
        if let (Ok(ml), Ok(mr)) = (
            self.motors[0].step(left_voltage, c[0].load_torque + coulomb[0]),
            self.motors[1].step(right_voltage, c[1].load_torque + coulomb[1]),
        ) {
            st.left_angle += 0.5 * h * (st.left.speed + ml.speed);
            st.right_angle += 0.5 * h * (st.right.speed + mr.speed);
            st.left = ml;
            st.right = mr;
        }
        let (net_l, net_r) = (
            c[0].traction - c[0].resistance,
            c[1].traction - c[1].resistance,
        );
        st.speed += self.h_over_m * (net_l + net_r);
        st.yaw_rate += self.h_l_over_i * (net_r - net_l);
        let turn = h * st.yaw_rate;
        st.heading += turn;
        self.heading.advance(st.heading, turn);
        let (sin, cos) = self.heading.sin_cos;
        st.x += h * st.speed * cos;
        st.y += h * st.speed * sin;
        Ok(c)
    }

    /// The state.
    pub fn state(&self) -> &RobotState {
        &self.state
    }

    /// Back to rest at the origin, heading along x.
    pub fn reset(&mut self) {
        self.motors.iter_mut().for_each(Motor::reset);
        self.state = RobotState::default();
        self.heading = KeptHeading::ZERO;
        self.stiffness = [0.0; 2];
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

#[cfg(test)]
pub(super) mod tests {
    use super::*;
    use crate::sim::ground::Ground;
    use crate::sim::map::Patch;

    /// A plant `new()` run 300 sub-steps by `turn`, then reset, steps by `straight` 50
    /// sub-steps to the `state` of a new one stepped the same.
    pub(in crate::sim) fn assert_reset_steps_like_new<P, S: PartialEq + core::fmt::Debug>(
        new: impl Fn() -> P,
        reset: impl Fn(&mut P),
        turn: impl Fn(&mut P),
        straight: impl Fn(&mut P),
        state: impl Fn(&P) -> S,
    ) {
        let mut used = new();
        for _ in 0..300 {
            turn(&mut used);
        }
        reset(&mut used);
        let mut fresh = new();
        for _ in 0..50 {
            straight(&mut used);
            straight(&mut fresh);
        }
        assert_eq!(state(&used), state(&fresh));
    }

    /// Over 5000 sub-steps of `step` (several resyncs), the plant's kept (sin ψ, cos ψ)
    /// within 10⁻¹³ of those of its heading ψ, which passes 1 rad; `step` returns (ψ, kept).
    pub(in crate::sim) fn assert_kept_heading_follows(
        mut step: impl FnMut() -> (f64, KeptHeading),
    ) {
        let mut worst: f64 = 0.0;
        let mut heading = 0.0;
        for _ in 0..5000 {
            let kept;
            (heading, kept) = step();
            let (sin, cos) = heading.sin_cos();
            worst = worst
                .max((kept.sin_cos.0 - sin).abs())
                .max((kept.sin_cos.1 - cos).abs());
        }
        assert!(heading.abs() > 1.0, "{heading}");
        assert!(worst < 1e-13, "{worst:e}");
    }

    #[test]
    fn a_reset_robot_steps_like_a_new_one() {
        let map = Patch::split(Ground::SAND, Ground::CEMENT);
        assert_reset_steps_like_new(
            || Robot::new(RobotParams::platform(), 1e-3).unwrap(),
            Robot::reset,
            |r| {
                r.step(8.0, 4.0, &map).unwrap();
            },
            |r| {
                r.step(6.0, 5.0, &map).unwrap();
            },
            |r| *r.state(),
        );
    }

    #[test]
    fn the_rotated_sin_cos_stay_those_of_the_heading_while_the_robot_turns() {
        // unequal voltages over a split: the robot turns
        let mut robot = Robot::new(RobotParams::platform(), 1e-3).unwrap();
        let map = Patch::split(Ground::SAND, Ground::CEMENT);
        assert_kept_heading_follows(|| {
            robot.step(8.0, 4.0, &map).unwrap();
            (robot.state.heading, robot.heading)
        });
    }

    #[test]
    fn the_implicit_coupling_matrix_has_the_body_terms() {
        let p = RobotParams::platform();
        let robot = Robot::new(p, 1e-3).unwrap();
        let body = 1.0 / p.mass + p.half_track.powi(2) / p.yaw_inertia;
        // the motor's share (r/n)²/J, from the ZOH model's −Bd₂₂ ≈ h/J
        let motor = (0.005_f64).powi(2) / p.left_motor.inertia;
        approx::assert_relative_eq!(robot.h_a[0], 1e-3 * (body + motor), max_relative = 1e-2);
        approx::assert_relative_eq!(
            robot.h_b,
            1e-3 * (1.0 / p.mass - p.half_track.powi(2) / p.yaw_inertia),
            max_relative = 1e-12
        );
    }

    /// The platform with both motors the left one (so equal voltages drive straight) and
    /// the wheels `wheels`.
    fn symmetric(wheels: WheelScales<1>) -> Robot {
        let p = RobotParams::platform();
        let p = RobotParams {
            right_motor: p.left_motor,
            wheels,
            ..p
        };
        Robot::new(p, 1e-3).unwrap()
    }

    #[test]
    fn a_wheel_with_a_larger_radius_drives_the_body_faster_at_the_same_shaft_speed() {
        let map = crate::sim::map::Uniform(Ground::CEMENT);
        let mut nominal = symmetric(WheelScales::NOMINAL);
        let mut larger = symmetric(WheelScales {
            radius_scale: [[1.05; 2]],
            ..WheelScales::NOMINAL
        });
        for _ in 0..3000 {
            nominal.step(6.0, 6.0, &map).unwrap();
            larger.step(6.0, 6.0, &map).unwrap();
        }
        // the body's speed per shaft speed, r (1 − s)/n: 5 % more with 5 % more radius
        let per_shaft = |r: &Robot| r.state().speed / r.state().left.speed;
        let ratio = per_shaft(&larger) / per_shaft(&nominal);
        assert!((ratio - 1.05).abs() < 1e-3, "{ratio}");
        // the same shaft speed at the start of a sub-step: the larger rim slips forward
        let mut a = symmetric(WheelScales::NOMINAL);
        let mut b = symmetric(WheelScales {
            radius_scale: [[1.05, 1.0]],
            ..WheelScales::NOMINAL
        });
        for r in [&mut a, &mut b] {
            r.state.left.speed = 40.0;
            r.state.right.speed = 40.0;
            r.state.speed = 0.2;
        }
        let (ca, cb) = (a.contacts(&map), b.contacts(&map));
        assert!(cb[0].slip > ca[0].slip && cb[0].traction > ca[0].traction);
        assert_eq!(cb[1], ca[1]);
        // and over equal voltages a larger left wheel turns the robot to the right
        let mut turning = symmetric(WheelScales {
            radius_scale: [[1.01, 1.0]],
            ..WheelScales::NOMINAL
        });
        let mut straight = symmetric(WheelScales::NOMINAL);
        for _ in 0..3000 {
            turning.step(6.0, 6.0, &map).unwrap();
            straight.step(6.0, 6.0, &map).unwrap();
        }
        assert!(
            turning.state().heading < -1e-3,
            "{}",
            turning.state().heading
        );
        assert!(straight.state().heading.abs() < 1e-12);
    }

    #[test]
    fn a_wheel_with_more_normal_load_takes_more_rolling_torque() {
        let map = crate::sim::map::Uniform(Ground::SAND);
        let mut robot = symmetric(WheelScales {
            normal_load_scale: [[1.1, 1.0]],
            ..WheelScales::NOMINAL
        });
        let mut contacts = robot.step(6.0, 6.0, &map).unwrap();
        for _ in 1..4000 {
            contacts = robot.step(6.0, 6.0, &map).unwrap();
        }
        // at a steady speed and turn each wheel's traction carries its own resistance f N_i,
        // so the load torques r F_i / n stand as the loads
        let [left, right] = contacts.map(|c| c.load_torque);
        assert!(right > 0.0);
        assert!((left / right - 1.1).abs() < 1e-3, "{}", left / right);
        approx::assert_relative_eq!(
            contacts[0].resistance / contacts[1].resistance,
            1.1,
            max_relative = 1e-3
        );
    }

    #[test]
    fn a_bad_wheel_factor_is_refused_by_name() {
        let p = RobotParams::platform();
        for (bad, error) in [
            (
                f64::NAN,
                Error::NonFinite {
                    name: "radius_scale",
                },
            ),
            (
                0.0,
                Error::NonPositive {
                    name: "radius_scale",
                },
            ),
            (
                -1.0,
                Error::NonPositive {
                    name: "radius_scale",
                },
            ),
        ] {
            let wheels = WheelScales {
                radius_scale: [[1.0, bad]],
                ..WheelScales::NOMINAL
            };
            assert_eq!(
                Robot::new(RobotParams { wheels, ..p }, 1e-3).unwrap_err(),
                error
            );
        }
        let wheels = WheelScales {
            normal_load_scale: [[f64::INFINITY, 1.0]],
            ..WheelScales::NOMINAL
        };
        assert_eq!(
            RobotParams { wheels, ..p }.validate(),
            Err(Error::NonFinite {
                name: "normal_load_scale"
            })
        );
        let wheels = WheelScales {
            normal_load_scale: [[1.0, -0.1]],
            ..WheelScales::NOMINAL
        };
        assert_eq!(
            RobotParams { wheels, ..p }.validate(),
            Err(Error::NonPositive {
                name: "normal_load_scale"
            })
        );
    }

    #[cfg(feature = "serde")]
    #[test]
    fn a_serialised_robot_keeps_its_wheel_factors_and_one_without_them_reads_nominal() {
        let p = RobotParams {
            wheels: WheelScales {
                radius_scale: [[1.01, 0.995]],
                normal_load_scale: [[0.92, 1.07]],
            },
            ..RobotParams::platform()
        };
        let text = serde_json::to_string(&p).unwrap();
        assert!(text.contains("\"radius_scale\":[[1.01,0.995]]"), "{text}");
        assert_eq!(serde_json::from_str::<RobotParams>(&text).unwrap(), p);
        let mut value: serde_json::Value = serde_json::from_str(&text).unwrap();
        value.as_object_mut().unwrap().remove("wheels");
        let old: RobotParams = serde_json::from_value(value).unwrap();
        assert_eq!(old.wheels, WheelScales::NOMINAL);
    }

    #[test]
    fn nominal_wheel_factors_are_exactly_one() {
        let w = WheelScales::<3>::default();
        assert_eq!(w, WheelScales::NOMINAL);
        assert!(w.radius_scale.as_flattened().iter().all(|&s| s == 1.0));
        assert!(w.normal_load_scale.as_flattened().iter().all(|&s| s == 1.0));
        assert_eq!(RobotParams::platform().wheels, WheelScales::NOMINAL);
    }

    #[test]
    fn a_non_finite_voltage_is_refused_by_name_and_changes_nothing() {
        let mut robot = Robot::new(RobotParams::platform(), 1e-3).unwrap();
        let map = Patch::split(Ground::SAND, Ground::CEMENT);
        for _ in 0..100 {
            robot.step(6.0, 6.0, &map).unwrap();
        }
        let before = *robot.state();
        assert_eq!(
            robot.step(f64::NAN, 6.0, &map).unwrap_err(),
            Error::NonFinite {
                name: "left_voltage"
            }
        );
        assert_eq!(
            robot.step(6.0, f64::INFINITY, &map).unwrap_err(),
            Error::NonFinite {
                name: "right_voltage"
            }
        );
        assert_eq!(*robot.state(), before);
    }
}
