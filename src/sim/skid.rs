//! A skid-steer plant: a planar body on N axles of two driven wheels each (2·N geared PMDC
//! motors), with longitudinal slip and lateral scrub at every wheel.
//!
//! Frames and signs: the body frame has x forward and y to the left, its origin at the
//! centre of mass; the world frame has x along the desired line and y to the left, the
//! heading ψ counter-clockwise from the world x axis. Wheel (k, side) sits at the body point
//! (x_k, y_s) with x_k = `axle_x[k]` (front first) and y_s = +L on the left (side 0),
//! −L on the right (side 1).
//!
//! ```text
//! contact velocity   v_x = v_bx − y_s ψ̇,   v_y = v_by + x_k ψ̇                   (m/s)
//! rim speed          u = r_ks ω / n                                            (m/s)
//! longitudinal       s = (u − v_x)/max(|u|, |v_x|, v_ε),  F = μ(s) N_ks         (Burckhardt)
//! resistance         R = f N_ks sgn_ε(v_x)                                      (N)
//! lateral scrub      F_y = −μ_y N_ks v_y / √(v_y² + ε_y²)                       (N)
//! motors             L di/dt = V − R_a i − Kv ω
//!                    J dω/dt = Kt i − B ω − C sgn_ε(ω) − r_ks F / n
//! body               m (dv_bx/dt − v_by ψ̇) = Σ (F − R)
//!                    m (dv_by/dt + v_bx ψ̇) = Σ F_y
//!                    I d²ψ/dt²           = Σ [x_k F_y − y_s (F − R)]
//! pose               dx/dt = v_bx cos ψ − v_by sin ψ,  dy/dt = v_bx sin ψ + v_by cos ψ
//! contact point      (x, y) + R(ψ)·(x_k, y_s)
//! ```
//!
//! Longitudinal contact: the slip ratio, Burckhardt traction and rolling resistance of
//! [`Robot`](super::Robot) at each wheel, the surface looked up in the map at that wheel's
//! own contact point (so a patch can lie under any single wheel).
//!
//! Lateral contact: a regularised Coulomb friction opposing the contact's lateral velocity,
//! the form of the skid-steer dynamic models of Kozłowski & Pazderski (*Modeling and control
//! of a 4-wheel skid-steering mobile robot*, Int. J. Appl. Math. Comput. Sci. 14(4), 2004)
//! and of Yu, Chuy, Collins & Hollis (*Analysis and experimental verification for dynamic
//! modeling of a skid-steered wheeled vehicle*, IEEE Trans. Robotics 26(2), 2010), whose
//! lateral resistance of a wheel is μ·N times the sign of its lateral sliding velocity.
//! √(v_y² + ε_y²) smooths the sign over ε_y (`lateral_epsilon`); unlike the clamped
//! [`SmoothSign`] of the motors' friction its slope is continuous, which the implicit step
//! below linearises. Wong & Chiang (*A general
//! theory for skid steering of tracked vehicles on firm ground*, Proc. IMechE D 215, 2001)
//! derive the same resistance from the shear displacement of the contact; the
//! regularised-Coulomb form is its limit for a contact much shorter than the sliding
//! distance, which holds for these small wheels. μ_y is one coefficient for every surface
//! (`lateral_friction`; 0.5 for the platform, a design value below cement's peak
//! longitudinal μ = 0.77). The longitudinal and lateral forces are not limited jointly to a
//! friction circle: each follows its own curve (a known simplification: in a tight turn the
//! resultant can exceed the larger of the two limits by up to √2).
//!
//! Static normal loads: the body is rigid on equally compliant axles, so the axle loads are
//! linear in x_k, A_k = λ + c·x_k, with λ and c from the two equilibrium equations
//!
//! ```text
//! Σ A_k = m g,   Σ A_k x_k = 0
//! ⇔ [N   Σx ] [λ]   [m g]
//!   [Σx  Σx²] [c] = [ 0 ]        N_k = A_k / 2 on each wheel of axle k
//! ```
//!
//! the least-norm (equal-compliance) solution of the statically indeterminate problem for
//! N ≥ 3, the lever rule for N = 2, and the whole weight on the axle (at x = 0) for N = 1.
//! With axles placed symmetrically about the centre of mass, as on the platform, every wheel
//! carries m g / (2N).
//!
//! Per wheel: wheel (k, s) has the radius r_ks = r · `wheels.radius_scale[k][s]` and the
//! normal load N_ks = N_k · `wheels.normal_load_scale[k][s]` ([`WheelScales`], exactly 1 by
//! default: then r_ks = r and N_ks = N_k bit for bit), each used wherever the wheel's physics
//! has a radius or a load.
//!
//! Integrator, per sub-step h (the linearly implicit traction step of
//! [`Robot`](super::Robot), with the body's three speeds eliminated rather than a 2N × 2N
//! matrix inverted):
//!
//! ```text
//! 1. start-of-step F, R, F_y and the stiffnesses
//!        K_i = max(dμ/ds, 0) N_i / max(|u|, |v_x|, v_ε)    (N·s/m, of z_i = u_i − v_x,i)
//!        G_i = μ_y N_i ε_y² / (v_y² + ε_y²)^(3/2)            (N·s/m, = −dF_y/dv_y ≥ 0)
//!    K lagged by one sub-step as in Robot (the first sub-step is explicit in F); G of this
//!    sub-step (it grows 130-fold from |v_y| = 5 ε_y to v_y = 0, where it is μ_y N/ε_y ≈
//!    370 N·s/m on a platform wheel)
//! 2. motors by their ZOH model: Δu_i = c_i − a_i F_i,  a_i = (r_i/n)² (−Bd₂₂,ᵢ) (≈ h (r_i/n)²/J)
//!    linearised forces in the body's speed change Δb = (Δv_bx, Δv_by, Δψ̇):
//!        F_i⁺  = F_i + K_i (Δu_i − Δv_x,i)  ⇒  F_i⁺ = p_i − q_i (Δv_bx − y_i Δψ̇),
//!                p_i = (F_i + K_i c_i)/(1 + K_i a_i),  q_i = K_i/(1 + K_i a_i)
//!        F_y,i⁺ = F_y,i − G_i (Δv_by + x_i Δψ̇)
//! 3. the body's Euler step with those forces is a 3 × 3 symmetric positive definite system
//!        (M + h A) Δb = h [Σ(p − R) + m v_by ψ̇,  Σ F_y − m v_bx ψ̇,  Σ x F_y − Σ y (p − R)]
//!        M = diag(m, m, I),
//!        A = [[Σq, 0, −Σqy], [0, ΣG, ΣGx], [−Σqy, ΣGx, ΣGx² + Σqy²]]
//!    solved by eliminating Δv_bx and Δv_by (A₁₂ = 0); the F⁺, F_y⁺ follow from Δb
//! 4. motors by their ZOH model with load r_i F⁺/n + C sgn_ε(ω) held; body speeds by Euler with
//!    F⁺ − R, F_y⁺ and the Coriolis terms of the start of the step; pose with the new speeds,
//!    the heading's sin/cos rotated by the turn's series (recomputed every 1024 sub-steps)
//! ```
//!
//! With N = 1 and no lateral motion this is Robot's step exactly: eliminating the body from
//! the wheels' equations (Robot's 2 × 2 (1 + K H)) or the wheels from the body's (here) is
//! the same linear solve. The system stays 3 × 3 whatever N, so `step` needs no bound on N
//! and no allocation. A state with Δz = 0 and F_y balanced is a fixed point whatever K and
//! G are, so the integrator does not move the slip the model settles to.
//!
//! `cargo test --release --test skid_body -- --nocapture` prints the checks' figures: one
//! axle with equal motors follows Robot to 6·10⁻¹⁷ (m/s, m) over 3 s; from rest at 12 V on
//! cement the four-wheel robot's speed after 2 s at h = 1 ms is within 1.0·10⁻⁷ (relative) of
//! h = 0.125 ms, with no overshoot; a six-wheel turn (4 V / 9 V, 3 s) moves by 8·10⁻⁵ m and
//! 4·10⁻⁵ rad between h = 1 ms and 0.25 ms.
//!
//! ```
//! use terrain_observer::sim::{Ground, SkidSteer, SkidSteerParams, Uniform};
//! let mut robot = SkidSteer::new(SkidSteerParams::<2>::platform(0.2), 1e-3)?;
//! let map = Uniform(Ground::CEMENT);
//! for _ in 0..2000 {
//!     robot.step(&[[4.0, 8.0]; 2], &map)?;
//! }
//! let s = robot.state();
//! // a left turn, slower than the wheels' rim speeds alone would give
//! let rn = 0.05 / 10.0;
//! let kinematic = rn * (s.motors[0][1].speed - s.motors[0][0].speed) / (2.0 * 0.1);
//! assert!(s.yaw_rate > 0.0 && s.yaw_rate < 0.8 * kinematic);
//! # Ok::<(), terrain_observer::Error>(())
//! ```

use super::ground::Ground;
use super::map::TerrainMap;
use super::robot::{
    GRAVITY, KeptHeading, RobotParams, WheelScales, check_body, check_epsilons, longitudinal,
};
pub use super::sensors::{SkidMeasurement, SkidSensors};
use super::terramechanics::{BekkerWong, RigidWheel, SoilParams};
use crate::discretise::Discretisation;
use crate::error::{Error, finite, non_negative, positive};
use crate::friction::SmoothSign;
use crate::motor::{Motor, MotorParams, MotorState};

/// A skid-steer robot's physical parameters (SI units). Arrays are axle-major, front axle
/// first; in `motors[k]` index 0 is the left wheel, 1 the right.
///
/// ```text
/// wheel (k, 0) at (axle_x[k], +L),  wheel (k, 1) at (axle_x[k], −L)   (m, body frame)
/// ```
///
/// ```
/// use terrain_observer::sim::SkidSteerParams;
/// let p = SkidSteerParams::<3>::platform(0.15);
/// assert_eq!(p.axle_x, [0.15, 0.0, -0.15]);
/// assert_eq!(p.mass, 4.5);
/// assert!(p.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkidSteerParams<const N: usize> {
    /// Total mass m, kg.
    pub mass: f64,
    /// Yaw inertia I about the vertical axis through the centre of mass, kg·m².
    pub yaw_inertia: f64,
    /// Half the distance between the left and right wheels L, m.
    pub half_track: f64,
    /// Wheel radius r, m (the nominal one: each wheel's is r times its
    /// [`wheels`](Self::wheels) factor).
    pub wheel_radius: f64,
    /// Gear ratio n (motor turns per wheel turn).
    pub gear_ratio: f64,
    /// Each wheel's radius and normal load as factors of the nominal `wheel_radius` and of
    /// its static load ([`wheel_loads`](Self::wheel_loads)), `[axle][side]`; exactly 1 by
    /// default.
    pub wheels: WheelScales<N>,
    /// The axles' positions along the body's x axis from the centre of mass, front first
    /// (strictly decreasing), m.
    pub axle_x: [f64; N],
    /// The motors (plant), `motors[k][0]` left and `motors[k][1]` right on axle k.
    pub motors: [[MotorParams<f64>; 2]; N],
    /// Lateral friction coefficient μ_y of the scrub force (1).
    pub lateral_friction: f64,
    /// ε_y, the lateral speed over which the scrub force's sign is smoothed, m/s.
    pub lateral_epsilon: f64,
    /// Width of the smooth sign of the motors' Coulomb friction, rad/s.
    pub coulomb_epsilon: f64,
    /// v_ε of the slip ratio and of the rolling resistance's sign, m/s.
    pub slip_epsilon: f64,
}

impl<const N: usize> SkidSteerParams<N> {
    /// The two-wheel platform ([`RobotParams::platform`]) on N axles `axle_pitch` (m) apart,
    /// centred on the centre of mass: 1.5 kg per axle (so four wheels weigh the two-wheel
    /// robot's 3 kg), the platform's half track, wheels, gearbox and ε's, motor 1 on every
    /// left wheel and motor 2 on every right one, μ_y = 0.5, ε_y = 0.01 m/s. The yaw inertia
    /// adds the axles' spread to the platform's radius of gyration (parallel-axis theorem):
    ///
    /// ```text
    /// x_k = ((N − 1)/2 − k)·pitch,   m = 1.5 N kg
    /// I   = m (k0² + mean_k x_k²),   k0² = 0.04 kg·m² / 3 kg   (the two-wheel platform's)
    /// four wheels, pitch 0.2 m:  m = 3 kg,   I = 0.07 kg·m²
    /// six wheels, pitch 0.15 m:  m = 4.5 kg, I = 0.1275 kg·m²
    /// ```
    ///
    /// `axle_pitch` is checked by [`validate`](Self::validate) (through
    /// [`SkidSteer::new`]); for N = 1 it is not used.
    ///
    /// ```
    /// use terrain_observer::sim::SkidSteerParams;
    /// let p = SkidSteerParams::<2>::platform(0.2);
    /// assert_eq!(p.axle_x, [0.1, -0.1]);
    /// approx::assert_relative_eq!(p.yaw_inertia, 0.07, max_relative = 1e-12);
    /// ```
    pub fn platform(axle_pitch: f64) -> Self {
        let base = RobotParams::platform();
        let axle_x: [f64; N] =
            core::array::from_fn(|k| ((N as f64 - 1.0) * 0.5 - k as f64) * axle_pitch);
        let mass = 1.5 * N as f64;
        let mean_x2 = axle_x.iter().map(|x| x * x).sum::<f64>() / (N as f64).max(1.0);
        Self {
            mass,
            yaw_inertia: mass * (base.yaw_inertia / base.mass + mean_x2),
            half_track: base.half_track,
            wheel_radius: base.wheel_radius,
            gear_ratio: base.gear_ratio,
            wheels: WheelScales::NOMINAL,
            axle_x,
            motors: [[base.left_motor, base.right_motor]; N],
            lateral_friction: 0.5,
            lateral_epsilon: 0.01,
            coulomb_epsilon: base.coulomb_epsilon,
            slip_epsilon: base.slip_epsilon,
        }
    }

    /// The static normal load on each wheel of each axle, N (see the
    /// [module docs](self)): half the axle load A_k = λ + c·x_k (the nominal load: wheel
    /// (k, s) of the plant carries it times `wheels.normal_load_scale[k][s]`).
    ///
    /// ```text
    /// det = N Σx² − (Σx)²,  λ = m g Σx² / det,  c = −m g Σx / det,  N_k = (λ + c x_k)/2
    /// N = 1: N_0 = m g / 2
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::SkidSteerParams;
    /// // a four-wheel robot with the centre of mass 0.05 m behind the front axle: the lever
    /// // rule puts 3/4 of the weight on the front wheels
    /// let p = SkidSteerParams::<2> { axle_x: [0.05, -0.15], ..SkidSteerParams::platform(0.2) };
    /// let n = p.wheel_loads();
    /// approx::assert_relative_eq!(n[0], 0.75 * 3.0 * 9.80665 / 2.0, max_relative = 1e-12);
    /// approx::assert_relative_eq!(n[1], 0.25 * 3.0 * 9.80665 / 2.0, max_relative = 1e-12);
    /// ```
    pub fn wheel_loads(&self) -> [f64; N] {
        let weight = self.mass * GRAVITY;
        if N == 1 {
            return [0.5 * weight; N];
        }
        let s1: f64 = self.axle_x.iter().sum();
        let s2: f64 = self.axle_x.iter().map(|x| x * x).sum();
        let det = N as f64 * s2 - s1 * s1;
        let (lambda, c) = (weight * s2 / det, -weight * s1 / det);
        self.axle_x.map(|x| 0.5 * (lambda + c * x))
    }

    /// Checks every field.
    ///
    /// # Errors
    /// The error naming the first bad field: [`Error::NonFinite`] or [`Error::NonPositive`]
    /// for `"mass"`, `"yaw_inertia"`, `"half_track"`, `"wheel_radius"`, `"gear_ratio"`,
    /// the wheels' factors `"radius_scale"` and `"normal_load_scale"` ([`WheelScales`]),
    /// `"lateral_epsilon"`, `"coulomb_epsilon"` and `"slip_epsilon"`, [`Error::Negative`] for
    /// `"lateral_friction"`, a motor's own error, and for `"axle_x"` [`Error::NonFinite`] or
    /// [`Error::OutOfRange`] (no axle, not strictly decreasing, a single axle off x = 0, or
    /// a static wheel load not positive).
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::sim::SkidSteerParams;
    /// let p = SkidSteerParams::<2> { axle_x: [-0.1, 0.1], ..SkidSteerParams::platform(0.2) };
    /// assert_eq!(
    ///     p.validate(),
    ///     Err(Error::OutOfRange { name: "axle_x", expected: "strictly decreasing (front first)" })
    /// );
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        let sizes = [self.mass, self.yaw_inertia, self.half_track];
        check_body(sizes, self.wheel_radius, self.gear_ratio)?;
        self.wheels.validate()?;
        if N == 0 {
            return Err(Error::OutOfRange {
                name: "axle_x",
                expected: "at least one axle",
            });
        }
        for x in &self.axle_x {
            finite(*x, "axle_x")?;
        }
        if self.axle_x.windows(2).any(|w| w[1] >= w[0]) {
            return Err(Error::OutOfRange {
                name: "axle_x",
                expected: "strictly decreasing (front first)",
            });
        }
        if N == 1 && self.axle_x[0] != 0.0 {
            return Err(Error::OutOfRange {
                name: "axle_x",
                expected: "0 for a single axle (under the centre of mass)",
            });
        }
        if !self.wheel_loads().iter().all(|n| *n > 0.0 && n.is_finite()) {
            return Err(Error::OutOfRange {
                name: "axle_x",
                expected: "around the centre of mass (every static wheel load positive)",
            });
        }
        for pair in &self.motors {
            for m in pair {
                m.validate()?;
            }
        }
        non_negative(self.lateral_friction, "lateral_friction")?;
        positive(self.lateral_epsilon, "lateral_epsilon")?;
        check_epsilons(self.coulomb_epsilon, self.slip_epsilon)?;
        Ok(())
    }

    /// A Bekker–Wong soil as the [`Ground`] under a wheel of axle `axle`: the rigid wheel of
    /// diameter 2r and width `wheel_width` (m) carrying that axle's static wheel load
    /// ([`wheel_loads`](Self::wheel_loads)), converted by [`BekkerWong::to_ground`]: the
    /// nominal wheel (the [`wheels`](Self::wheels) factors are not applied).
    ///
    /// ```text
    /// W = N_axle,  D = 2 r,  b = wheel_width  →  c1 = H_max/W,  c2 = l0/(2K),  c3 = 0,  f = R_c/W
    /// ```
    ///
    /// The coefficients depend on W, and a [`TerrainMap`] gives one surface per place, not
    /// per wheel: a map built from axle k's ground is exact for the wheels of axle k. With
    /// the axles placed symmetrically (the platform), all wheels carry the same load and one
    /// ground serves them all.
    ///
    /// # Errors
    /// The parameters' [`validate`](Self::validate) error, [`Error::OutOfRange`] naming
    /// `"axle"`, or the error of [`BekkerWong::new`] (e.g. `"width"`, or `"sinkage"` for a
    /// wheel that would sink past its radius).
    ///
    /// ```
    /// use terrain_observer::sim::{SkidSteerParams, SoilParams};
    /// let p = SkidSteerParams::<2>::platform(0.2);
    /// let sand = p.bekker_wong_ground(SoilParams::DRY_SAND, 0.035, 0)?;
    /// assert_eq!(sand.name, "dry sand");
    /// // 7.35 N per wheel (half the two-wheel robot's 13.24 N): less sinkage, lower f
    /// assert!(sand.rolling_resistance > 0.2 && sand.rolling_resistance < 0.292);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn bekker_wong_ground(
        &self,
        soil: SoilParams,
        wheel_width: f64,
        axle: usize,
    ) -> Result<Ground, Error> {
        self.validate()?;
        let load = *self.wheel_loads().get(axle).ok_or(Error::OutOfRange {
            name: "axle",
            expected: "below the number of axles",
        })?;
        let wheel = RigidWheel {
            diameter: 2.0 * self.wheel_radius,
            width: wheel_width,
            load,
        };
        Ok(BekkerWong::new(soil, wheel)?.to_ground())
    }
}

/// The skid-steer plant's state (arrays axle-major, index 0 left, 1 right).
///
/// ```text
/// body speeds (v_bx, v_by, ψ̇) in the body frame; pose (x, y, ψ) in the world frame
/// ```
///
/// ```
/// use terrain_observer::sim::SkidState;
/// let s = SkidState::<3>::default();
/// assert_eq!(s.motors[2][1].speed, 0.0);
/// assert_eq!(s.heading, 0.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkidState<const N: usize> {
    /// Each motor's current (A) and speed (rad/s).
    pub motors: [[MotorState<f64>; 2]; N],
    /// Each motor's shaft angle, rad (for the encoders).
    pub angles: [[f64; 2]; N],
    /// Forward speed v_bx (body frame), m/s.
    pub speed: f64,
    /// Lateral speed v_by (body frame, left positive), m/s.
    pub lateral_speed: f64,
    /// Yaw rate ψ̇, rad/s (counter-clockwise positive).
    pub yaw_rate: f64,
    /// Position x along the desired line, m.
    pub x: f64,
    /// Lateral position y (left positive), m.
    pub y: f64,
    /// Heading ψ, rad (0 along the line).
    pub heading: f64,
}

impl<const N: usize> Default for SkidState<N> {
    /// At rest at the origin, heading along x.
    fn default() -> Self {
        Self {
            motors: [[MotorState::default(); 2]; N],
            angles: [[0.0; 2]; N],
            speed: 0.0,
            lateral_speed: 0.0,
            yaw_rate: 0.0,
            x: 0.0,
            y: 0.0,
            heading: 0.0,
        }
    }
}

/// One wheel's contact during a sub-step.
///
/// ```text
/// F = μ(s) N (longitudinal, forward +),  F_y = −μ_y N v_y/√(v_y² + ε_y²) (left +),
/// R = f N sgn_ε(v_x),  load torque = r F / n       (N and r the wheel's own)
/// ```
///
/// ```
/// use terrain_observer::sim::{Ground, SkidSteer, SkidSteerParams, Uniform};
/// let robot = SkidSteer::new(SkidSteerParams::<2>::platform(0.2), 1e-3)?;
/// let c = robot.contacts(&Uniform(Ground::CEMENT));
/// assert_eq!(c[1][0].ground, "cement");
/// approx::assert_relative_eq!(c[1][0].normal, 3.0 * 9.80665 / 4.0, max_relative = 1e-12);
/// assert_eq!(c[1][0].traction, 0.0); // at rest
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkidContact {
    /// The surface name.
    pub ground: &'static str,
    /// Slip ratio s at the start of the sub-step.
    pub slip: f64,
    /// The contact's lateral speed v_y at the start of the sub-step (body frame, left +),
    /// m/s.
    pub lateral_speed: f64,
    /// Longitudinal traction F applied over the sub-step (after the implicit correction), N.
    pub traction: f64,
    /// Lateral scrub force F_y applied over the sub-step (after the implicit correction), N.
    pub lateral_force: f64,
    /// Rolling resistance R, N.
    pub resistance: f64,
    /// The load torque at the motor shaft, r F / n with the wheel's own radius r, N·m (what a
    /// torque observer estimates).
    pub load_torque: f64,
    /// The wheel's normal load N (its static load times its factor), N.
    pub normal: f64,
}

/// The skid-steer plant on N axles (see the [module docs](self)).
#[derive(Debug, Clone)]
pub struct SkidSteer<const N: usize> {
    params: SkidSteerParams<N>,
    motors: [[Motor<f64>; 2]; N],
    state: SkidState<N>,
    sub_step: f64,
    /// each wheel's normal load N_ks, N
    normal: [[f64; 2]; N],
    /// μ_y N_ks per wheel, N
    lateral_limit: [[f64; 2]; N],
    /// ε_y², (m/s)²
    lateral_eps2: f64,
    /// sin and cos of `state.heading`, kept with it
    heading: KeptHeading,
    slip_sign: SmoothSign<f64>,
    coulomb_sign: SmoothSign<f64>,
    /// each wheel's r_ks/n
    r_over_n: [[f64; 2]; N],
    /// a_i = (r_i/n)²·(−Bd₂₂,ᵢ): minus the change of wheel i's rim speed over a sub-step per
    /// newton of its traction, s/kg
    motor_a: [[f64; 2]; N],
    /// 1/m and 1/I (no division for them on the hot path)
    inv_mass: f64,
    inv_yaw_inertia: f64,
    /// K of the previous sub-step's start (the lagged Jacobian), N·s/m
    stiffness: [[f64; 2]; N],
}

/// One wheel's start-of-step contact and the stiffnesses K (longitudinal) and G (lateral).
struct Wheel {
    contact: SkidContact,
    stiffness: f64,
    lateral_stiffness: f64,
}

/// The body's linearised sub-step (step 2 of the integrator): each wheel's (p_i, q_i) and
/// Coulomb friction, and the sums of A and of the right-hand side.
struct BodySystem<const N: usize> {
    pq: [[(f64, f64); 2]; N],
    coulomb: [[f64; 2]; N],
    /// (Σq, Σq·y, Σq·y²)
    q: (f64, f64, f64),
    /// (ΣG, ΣG·x, ΣG·x²)
    g: (f64, f64, f64),
    /// (Σ(p − R), ΣF_y, Σ[x F_y − y (p − R)])
    net: (f64, f64, f64),
}

/// The body's speed change over the sub-step, (Δv_bx, Δv_by, Δψ̇).
struct BodyChange {
    dvx: f64,
    dvy: f64,
    dr: f64,
}

impl<const N: usize> SkidSteer<N> {
    /// A robot at rest at the origin, heading along x, integrated with sub-step `sub_step` (s).
    ///
    /// # Errors
    /// The error of [`SkidSteerParams::validate`], [`Error::NonPositive`] naming
    /// `"sub_step"`, or a motor's discretisation error.
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::sim::{SkidSteer, SkidSteerParams};
    /// let bad = SkidSteerParams::<2> { lateral_friction: -0.1, ..SkidSteerParams::platform(0.2) };
    /// assert_eq!(SkidSteer::new(bad, 1e-3).unwrap_err(), Error::Negative { name: "lateral_friction" });
    /// ```
    pub fn new(params: SkidSteerParams<N>, sub_step: f64) -> Result<Self, Error> {
        params.validate()?;
        let h = positive(sub_step, "sub_step")?;
        let mut motors = Vec::with_capacity(N);
        for pair in &params.motors {
            motors.push([
                Motor::new(pair[0], h, Discretisation::ZeroOrderHold)?,
                Motor::new(pair[1], h, Discretisation::ZeroOrderHold)?,
            ]);
        }
        let motors: [[Motor<f64>; 2]; N] = motors.try_into().map_err(|_| Error::OutOfRange {
            name: "motors",
            expected: "one pair per axle",
        })?;
        // r·1 and N·1 are r and N exactly: nominal wheels step bit for bit as before the factors
        let rn = params
            .wheels
            .radius_scale
            .map(|pair| pair.map(|s| params.wheel_radius * s / params.gear_ratio));
        let motor_a: [[f64; 2]; N] = core::array::from_fn(|k| {
            core::array::from_fn(|w| -rn[k][w] * rn[k][w] * motors[k][w].model().b.m22)
        });
        let loads = params.wheel_loads();
        let normal: [[f64; 2]; N] =
            core::array::from_fn(|k| params.wheels.normal_load_scale[k].map(|s| loads[k] * s));
        Ok(Self {
            params,
            motors,
            state: SkidState::default(),
            sub_step: h,
            normal,
            lateral_limit: normal.map(|pair| pair.map(|n| params.lateral_friction * n)),
            lateral_eps2: params.lateral_epsilon * params.lateral_epsilon,
            heading: KeptHeading::ZERO,
            slip_sign: SmoothSign::new(params.slip_epsilon),
            coulomb_sign: SmoothSign::new(params.coulomb_epsilon),
            r_over_n: rn,
            motor_a,
            inv_mass: 1.0 / params.mass,
            inv_yaw_inertia: 1.0 / params.yaw_inertia,
            stiffness: [[0.0; 2]; N],
        })
    }

    /// Wheel (k, side)'s body-frame y: +L on the left (0), −L on the right (1).
    #[inline(always)]
    fn side_y(&self, side: usize) -> f64 {
        if side == 0 {
            self.params.half_track
        } else {
            -self.params.half_track
        }
    }

    /// Wheel (k, side)'s start-of-step contact and stiffnesses.
    #[inline(always)]
    fn wheel<M: TerrainMap + ?Sized>(&self, k: usize, side: usize, map: &M) -> Wheel {
        let s = &self.state;
        let (sin, cos) = self.heading.sin_cos;
        let (xk, ys) = (self.params.axle_x[k], self.side_y(side));
        let vx = s.speed - ys * s.yaw_rate;
        let vy = s.lateral_speed + xk * s.yaw_rate;
        let g: &Ground = map.ground_at(s.x + cos * xk - sin * ys, s.y + sin * xk + cos * ys);
        let normal = self.normal[k][side];
        let rim = self.r_over_n[k][side] * s.motors[k][side].speed;
        let l = longitudinal(
            g,
            rim,
            vx,
            normal,
            self.params.slip_epsilon,
            &self.slip_sign,
        );
        let inv_len = 1.0 / (vy * vy + self.lateral_eps2).sqrt();
        let limit = self.lateral_limit[k][side];
        Wheel {
            contact: SkidContact {
                ground: g.name,
                slip: l.slip,
                lateral_speed: vy,
                traction: l.traction,
                lateral_force: -limit * vy * inv_len,
                resistance: l.resistance,
                load_torque: self.r_over_n[k][side] * l.traction,
                normal,
            },
            stiffness: l.stiffness,
            lateral_stiffness: limit * self.lateral_eps2 * inv_len * inv_len * inv_len,
        }
    }

    /// The contact of every wheel in the present state, before the sub-step's implicit
    /// correction (axle-major, left then right).
    pub fn contacts<M: TerrainMap + ?Sized>(&self, map: &M) -> [[SkidContact; 2]; N] {
        core::array::from_fn(|k| core::array::from_fn(|w| self.wheel(k, w, map).contact))
    }

    /// Advances one sub-step with the motor voltages (V, `voltages[k][0]` left and
    /// `voltages[k][1]` right on axle k) held, and returns the contacts it used.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"voltage"`; the state is then unchanged.
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::sim::{Ground, SkidSteer, SkidSteerParams, Uniform};
    /// let mut robot = SkidSteer::new(SkidSteerParams::<3>::platform(0.15), 1e-3)?;
    /// let map = Uniform(Ground::CEMENT);
    /// let c = robot.step(&[[6.0; 2]; 3], &map)?;
    /// assert_eq!(c[2][1].ground, "cement");
    /// let before = *robot.state();
    /// let bad = [[6.0, 6.0], [6.0, f64::NAN], [6.0, 6.0]];
    /// assert_eq!(robot.step(&bad, &map), Err(Error::NonFinite { name: "voltage" }));
    /// assert_eq!(*robot.state(), before);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    #[inline]
    pub fn step<M: TerrainMap + ?Sized>(
        &mut self,
        voltages: &[[f64; 2]; N],
        map: &M,
    ) -> Result<[[SkidContact; 2]; N], Error> {
        for pair in voltages {
            finite(pair[0], "voltage")?;
            finite(pair[1], "voltage")?;
        }
        let wheels: [[Wheel; 2]; N] =
            core::array::from_fn(|k| core::array::from_fn(|w| self.wheel(k, w, map)));
        let system = self.body_system(voltages, &wheels);
        let body = self.solve(&system);
        let p = &self.params;
        let rn = self.r_over_n;
        let out: [[SkidContact; 2]; N] = core::array::from_fn(|k| {
            core::array::from_fn(|w| {
                let mut c = wheels[k][w].contact;
                let (pi, qi) = system.pq[k][w];
                c.traction = pi - qi * (body.dvx - self.side_y(w) * body.dr);
                c.lateral_force -=
                    wheels[k][w].lateral_stiffness * (body.dvy + p.axle_x[k] * body.dr);
                c.load_torque = rn[k][w] * c.traction;
                c
            })
        });
        self.stiffness = wheels
            .each_ref()
            .map(|pair| pair.each_ref().map(|w| w.stiffness));
        self.advance(voltages, &out, &system.coulomb);
        Ok(out)
    }

    /// Step 2 of the integrator: each wheel's p_i, q_i and Coulomb friction, and the sums of
    /// the body's 3 × 3 system (M + h A) Δb = h b, from the start-of-step `wheels` with the
    /// `voltages` held.
    #[inline(always)]
    fn body_system(&self, voltages: &[[f64; 2]; N], wheels: &[[Wheel; 2]; N]) -> BodySystem<N> {
        let p = &self.params;
        let rn = self.r_over_n;
        let s = &self.state;
        // per wheel: p_i, q_i of the longitudinal force's dependence on the body's speed
        // change, F_i⁺ = p_i − q_i (Δv_bx − y_i Δψ̇); the motors' Coulomb friction
        let mut pq = [[(0.0, 0.0); 2]; N];
        let mut coulomb = [[0.0; 2]; N];
        // the sums of A and of the right-hand side (see the module docs)
        let (mut sq, mut sqy, mut sqyy) = (0.0, 0.0, 0.0);
        let (mut sg, mut sgx, mut sgxx) = (0.0, 0.0, 0.0);
        let (mut net_x, mut moment, mut net_y) = (0.0, 0.0, 0.0);
        for k in 0..N {
            let xk = p.axle_x[k];
            for w in 0..2 {
                let yw = self.side_y(w);
                let c = &wheels[k][w];
                let kk = self.stiffness[k][w];
                let x = s.motors[k][w];
                let cf = p.motors[k][w].coulomb_friction * self.coulomb_sign.at(x.speed);
                coulomb[k][w] = cf;
                let (a, b) = (&self.motors[k][w].model().a, &self.motors[k][w].model().b);
                // the motor's speed after the sub-step without traction
                let free =
                    (a.m21 * x.current + a.m22 * x.speed) + (b.m21 * voltages[k][w] + b.m22 * cf);
                let inv = 1.0 / (1.0 + kk * self.motor_a[k][w]);
                let pi = (c.contact.traction + kk * rn[k][w] * (free - x.speed)) * inv;
                let qi = kk * inv;
                pq[k][w] = (pi, qi);
                sq += qi;
                sqy += qi * yw;
                sqyy += qi * yw * yw;
                let gi = c.lateral_stiffness;
                sg += gi;
                sgx += gi * xk;
                sgxx += gi * xk * xk;
                let push = pi - c.contact.resistance;
                net_x += push;
                moment += xk * c.contact.lateral_force - yw * push;
                net_y += c.contact.lateral_force;
            }
        }
        BodySystem {
            pq,
            coulomb,
            q: (sq, sqy, sqyy),
            g: (sg, sgx, sgxx),
            net: (net_x, net_y, moment),
        }
    }

    /// Step 3 of the integrator: the body's speed change Δb from its 3 × 3 system, by
    /// eliminating Δv_bx and Δv_by (A₁₂ = 0) and solving for Δψ̇.
    #[inline(always)]
    fn solve(&self, sys: &BodySystem<N>) -> BodyChange {
        let p = &self.params;
        let h = self.sub_step;
        let s = &self.state;
        let (sq, sqy, sqyy) = sys.q;
        let (sg, sgx, sgxx) = sys.g;
        let (net_x, net_y, moment) = sys.net;
        let (m, inertia) = (p.mass, p.yaw_inertia);
        // (M + h A) Δb = h b, A₁₂ = 0: eliminate Δv_bx and Δv_by, solve for Δψ̇
        let s11 = m + h * sq;
        let s13 = -h * sqy;
        let s22 = m + h * sg;
        let s23 = h * sgx;
        let s33 = inertia + h * (sgxx + sqyy);
        let b1 = h * (net_x + m * s.lateral_speed * s.yaw_rate);
        let b2 = h * (net_y - m * s.speed * s.yaw_rate);
        let b3 = h * moment;
        let (i11, i22) = (1.0 / s11, 1.0 / s22);
        // the Schur complement is ≥ I > 0: M + h A is symmetric positive definite
        let dr = (b3 - s13 * i11 * b1 - s23 * i22 * b2) / (s33 - s13 * s13 * i11 - s23 * s23 * i22);
        let dvx = (b1 - s13 * dr) * i11;
        let dvy = (b2 - s23 * dr) * i22;
        BodyChange { dvx, dvy, dr }
    }

    /// Step 4 of the integrator: the motors by their ZOH model with the `voltages` and the
    /// load of the corrected contacts `out` plus their `coulomb` friction held, the body's
    /// speeds by Euler, the pose with the new speeds.
    #[inline(always)]
    fn advance(
        &mut self,
        voltages: &[[f64; 2]; N],
        out: &[[SkidContact; 2]; N],
        coulomb: &[[f64; 2]; N],
    ) {
        let p = &self.params;
        let h = self.sub_step;
        let s = self.state;
        let st = &mut self.state;
        let (mut fx, mut fy, mut mz) = (0.0, 0.0, 0.0);
        for k in 0..N {
            let xk = p.axle_x[k];
            for w in 0..2 {
                let c = &out[k][w];
                let yw = if w == 0 { p.half_track } else { -p.half_track };
                // the motors' inputs are finite and bounded (forces ≤ c1·N): steps never
                // refuse
                if let Ok(next) =
                    self.motors[k][w].step(voltages[k][w], c.load_torque + coulomb[k][w])
                {
                    st.angles[k][w] += 0.5 * h * (st.motors[k][w].speed + next.speed);
                    st.motors[k][w] = next;
                }
                let push = c.traction - c.resistance;
                fx += push;
                fy += c.lateral_force;
                mz += xk * c.lateral_force - yw * push;
            }
        }
        let (vx, vy, r) = (s.speed, s.lateral_speed, s.yaw_rate);
        st.speed = vx + h * (fx * self.inv_mass + vy * r);
        st.lateral_speed = vy + h * (fy * self.inv_mass - vx * r);
        st.yaw_rate = r + h * mz * self.inv_yaw_inertia;
        let turn = h * st.yaw_rate;
        st.heading += turn;
        self.heading.advance(st.heading, turn);
        let (sin, cos) = self.heading.sin_cos;
        st.x += h * (st.speed * cos - st.lateral_speed * sin);
        st.y += h * (st.speed * sin + st.lateral_speed * cos);
    }

    /// The state.
    pub fn state(&self) -> &SkidState<N> {
        &self.state
    }

    /// Back to rest at the origin, heading along x.
    pub fn reset(&mut self) {
        for pair in &mut self.motors {
            pair.iter_mut().for_each(Motor::reset);
        }
        self.state = SkidState::default();
        self.heading = KeptHeading::ZERO;
        self.stiffness = [[0.0; 2]; N];
    }

    /// The parameters.
    pub fn params(&self) -> &SkidSteerParams<N> {
        &self.params
    }

    /// The sub-step h, s.
    pub fn sub_step(&self) -> f64 {
        self.sub_step
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::map::Uniform;
    use crate::sim::robot::tests::{assert_kept_heading_follows, assert_reset_steps_like_new};

    #[test]
    fn equally_spaced_axles_share_the_weight_equally() {
        let p = SkidSteerParams::<3>::platform(0.15);
        for n in p.wheel_loads() {
            approx::assert_relative_eq!(n, 4.5 * GRAVITY / 6.0, max_relative = 1e-12);
        }
    }

    #[test]
    fn uneven_axles_get_the_least_norm_loads_that_balance_weight_and_moment() {
        let p = SkidSteerParams::<3> {
            axle_x: [0.2, 0.05, -0.15],
            ..SkidSteerParams::platform(0.15)
        };
        let n = p.wheel_loads();
        let total: f64 = n.iter().sum::<f64>() * 2.0;
        let moment: f64 = n.iter().zip(p.axle_x).map(|(n, x)| 2.0 * n * x).sum();
        approx::assert_relative_eq!(total, p.mass * GRAVITY, max_relative = 1e-12);
        assert!(moment.abs() < 1e-12, "{moment}");
        // linear in x: the middle load lies on the line through the outer two
        let slope = (n[0] - n[2]) / (0.2 + 0.15);
        approx::assert_relative_eq!(n[1], n[2] + slope * 0.2, max_relative = 1e-12);
    }

    #[test]
    fn bad_geometry_is_refused_by_name() {
        let p = SkidSteerParams::<2>::platform(0.2);
        let far = SkidSteerParams::<2> {
            axle_x: [0.5, 0.3],
            ..p
        };
        assert_eq!(
            far.validate(),
            Err(Error::OutOfRange {
                name: "axle_x",
                expected: "around the centre of mass (every static wheel load positive)"
            })
        );
        let single = SkidSteerParams::<1> {
            axle_x: [0.1],
            ..SkidSteerParams::platform(0.0)
        };
        assert_eq!(
            single.validate().unwrap_err(),
            Error::OutOfRange {
                name: "axle_x",
                expected: "0 for a single axle (under the centre of mass)"
            }
        );
        let nan = SkidSteerParams::<2> {
            axle_x: [f64::NAN, 0.0],
            ..p
        };
        assert_eq!(nan.validate(), Err(Error::NonFinite { name: "axle_x" }));
        let eps = SkidSteerParams::<2> {
            lateral_epsilon: 0.0,
            ..p
        };
        assert_eq!(
            eps.validate(),
            Err(Error::NonPositive {
                name: "lateral_epsilon"
            })
        );
        assert_eq!(
            p.bekker_wong_ground(SoilParams::DRY_SAND, 0.035, 2),
            Err(Error::OutOfRange {
                name: "axle",
                expected: "below the number of axles"
            })
        );
    }

    /// The four-wheel platform with every motor the left one (so equal voltages drive
    /// straight) and the wheels `wheels`.
    fn symmetric(wheels: WheelScales<2>) -> SkidSteer<2> {
        let p = SkidSteerParams::<2>::platform(0.2);
        let m = p.motors[0][0];
        let p = SkidSteerParams {
            motors: [[m; 2]; 2],
            wheels,
            ..p
        };
        SkidSteer::new(p, 1e-3).unwrap()
    }

    #[test]
    fn wheels_with_a_larger_radius_drive_the_body_faster_at_the_same_shaft_speed() {
        let map = Uniform(Ground::CEMENT);
        let mut nominal = symmetric(WheelScales::NOMINAL);
        let mut larger = symmetric(WheelScales {
            radius_scale: [[1.05; 2]; 2],
            ..WheelScales::NOMINAL
        });
        for _ in 0..3000 {
            nominal.step(&[[6.0; 2]; 2], &map).unwrap();
            larger.step(&[[6.0; 2]; 2], &map).unwrap();
        }
        let per_shaft = |r: &SkidSteer<2>| r.state().speed / r.state().motors[0][0].speed;
        let ratio = per_shaft(&larger) / per_shaft(&nominal);
        assert!((ratio - 1.05).abs() < 1e-3, "{ratio}");
        // one larger wheel at the same shaft speeds: only its rim slips forward
        let mut a = symmetric(WheelScales::NOMINAL);
        let mut b = symmetric(WheelScales {
            radius_scale: [[1.0, 1.0], [1.0, 1.05]],
            ..WheelScales::NOMINAL
        });
        for r in [&mut a, &mut b] {
            r.state.motors = [[MotorState {
                current: 0.0,
                speed: 40.0,
            }; 2]; 2];
            r.state.speed = 0.2;
        }
        let (ca, cb) = (a.contacts(&map), b.contacts(&map));
        assert!(cb[1][1].slip > ca[1][1].slip && cb[1][1].traction > ca[1][1].traction);
        assert_eq!((cb[0], cb[1][0]), (ca[0], ca[1][0]));
    }

    #[test]
    fn a_wheel_with_more_normal_load_takes_more_rolling_torque() {
        let map = Uniform(Ground::SAND);
        let wheels = WheelScales {
            normal_load_scale: [[1.1, 1.0], [1.0, 1.0]],
            ..WheelScales::NOMINAL
        };
        let mut robot = symmetric(wheels);
        let c = robot.contacts(&map);
        let n = robot.params().wheel_loads();
        assert_eq!(c[0][0].normal, n[0] * 1.1);
        assert_eq!(c[0][1].normal, n[0]);
        let mut contacts = c;
        for _ in 0..4000 {
            contacts = robot.step(&[[6.0; 2]; 2], &map).unwrap();
        }
        // the heavier front-left wheel rolls against more resistance and takes more torque
        // than every other wheel
        let torque = contacts.map(|a| a.map(|c| c.load_torque));
        for (k, w) in [(0, 1), (1, 0), (1, 1)] {
            assert!(torque[0][0] > 1.02 * torque[k][w], "{torque:?}");
        }
        approx::assert_relative_eq!(
            contacts[0][0].resistance / contacts[0][1].resistance,
            1.1,
            max_relative = 1e-3
        );
    }

    #[test]
    fn a_bad_wheel_factor_is_refused_by_name() {
        let p = SkidSteerParams::<3>::platform(0.15);
        let mut wheels = WheelScales::NOMINAL;
        wheels.radius_scale[2][0] = f64::NAN;
        assert_eq!(
            SkidSteer::new(SkidSteerParams { wheels, ..p }, 1e-3).unwrap_err(),
            Error::NonFinite {
                name: "radius_scale"
            }
        );
        let mut wheels = WheelScales::NOMINAL;
        wheels.normal_load_scale[1][1] = 0.0;
        assert_eq!(
            SkidSteerParams { wheels, ..p }.validate(),
            Err(Error::NonPositive {
                name: "normal_load_scale"
            })
        );
    }

    #[test]
    fn a_reset_robot_steps_like_a_new_one() {
        let map = Uniform(Ground::SAND);
        let p = SkidSteerParams::<3>::platform(0.15);
        assert_reset_steps_like_new(
            || SkidSteer::new(p, 1e-3).unwrap(),
            SkidSteer::reset,
            |r| {
                r.step(&[[8.0, 4.0]; 3], &map).unwrap();
            },
            |r| {
                r.step(&[[6.0, 5.0]; 3], &map).unwrap();
            },
            |r| *r.state(),
        );
    }

    #[test]
    fn the_rotated_sin_cos_stay_those_of_the_heading_while_the_robot_turns() {
        let mut robot = SkidSteer::new(SkidSteerParams::<2>::platform(0.2), 1e-3).unwrap();
        let map = Uniform(Ground::CEMENT);
        assert_kept_heading_follows(|| {
            robot.step(&[[2.0, 10.0]; 2], &map).unwrap();
            (robot.state.heading, robot.heading)
        });
    }
}
