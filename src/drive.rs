//! The paper's overall controller (section 2.7, Fig. 6): per wheel a rolling torque observer,
//! a terrain estimator and a PI speed loop, and between the wheels the torque-difference
//! controller that takes speed off both references.
//!
//! ```text
//! path → wheel references (motor rad/s):  ω_L* = n (v* − L ψ̇*) / r,   ω_R* = n (v* + L ψ̇*) / r
//!     v*: forward speed (m/s), ψ̇*: yaw rate (rad/s, counter-clockwise positive),
//!     L: half track (m), r: wheel radius (m), n: gear ratio
//! T̂_L, T̂_R = RTOB(i_L, ω_L), RTOB(i_R, ω_R)
//! (u, Δω_L, Δω_R) = TorqueDiffController(T̂_L, T̂_R)
//! k = |v*|·n/r / ω₀  (speed scheduling, optional; k = 1 without)
//! ω_L,ref = ω_L* − sgn(ω_L*)·min(k·Δω_L, |ω_L*|)     (a reduction slows, never reverses)
//! V_L = PI_L(ω_L,ref, ω_L, T̂_L),  likewise for the right wheel
//! ```
//!
//! The correction can be switched off at run time ([`DriveController::set_correction`]): the
//! observers, estimators and torque controller keep running (so switching it on is
//! bumpless), but the references are passed through unchanged. That is the paper's
//! "without algorithm" run with the same code.
//!
//! A step is all or nothing: if any part refuses the sample (a non-finite current, speed or
//! reference), no state changes and the error names the input.

use crate::Error;
use crate::dob::{ObserverOutput, ObserverParams};
use crate::real::{Real, finite_fast, non_negative, positive};
use crate::rtob::{Friction, RollingTorqueObserver};
use crate::speed::{SpeedController, SpeedOutput, SpeedParams};
use crate::terrain::{TerrainEstimator, TerrainOutput, TerrainParams};
use crate::torque_diff::{TorqueDiffController, TorqueDiffOutput, TorqueDiffParams};

/// One wheel's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WheelParams<T> {
    /// The rolling torque observer's nominal motor and filter.
    pub observer: ObserverParams<T>,
    /// The friction it removes.
    pub friction: Friction<T>,
    /// The PI speed loop.
    pub speed: SpeedParams<T>,
}

/// Settings of a [`DriveController`].
///
/// The wheel radius and gear ratio of the kinematics are those of `terrain`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DriveParams<T> {
    /// Half the distance between the wheels L, m.
    pub half_track: T,
    /// The left wheel.
    pub left: WheelParams<T>,
    /// The right wheel.
    pub right: WheelParams<T>,
    /// Terrain estimation (the same thresholds on both wheels; also r and n).
    pub terrain: TerrainParams<T>,
    /// The torque-difference controller.
    pub torque: TorqueDiffParams<T>,
    /// Speed scheduling of the correction: the motor speed ω₀ (rad/s) at which the torque
    /// controller's gains were tuned, or 0 for none (the paper). The reductions are scaled
    /// by |v*|·n/r / ω₀, because the speed difference that cancels a slip s is s·ω: a fixed
    /// gain tuned at one speed over-corrects below it and under-corrects above it.
    pub correction_reference_speed: T,
}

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
}

/// One wheel's signals in a [`DriveOutput`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct WheelOutput<T> {
    /// The path's reference for this wheel ω*, motor rad/s.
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
    /// Whether the reductions were applied.
    pub correction_enabled: bool,
}

impl<T> DriveOutput<T> {
    /// The voltages to apply, (left, right), V.
    pub fn voltages(&self) -> (T, T)
    where
        T: Copy,
    {
        (self.left.speed.voltage, self.right.speed.voltage)
    }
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
    wheel_speed_gain: T,
    observers: [RollingTorqueObserver<T>; 2],
    terrain: [TerrainEstimator<T>; 2],
    speed: [SpeedController<T>; 2],
    torque: TorqueDiffController<T>,
    correction: bool,
    inv_reference_speed: T,
}

impl<T: Real> DriveController<T> {
    /// Validates every part and starts at rest with the correction on.
    ///
    /// # Errors
    /// The error of the first part that refuses its settings; [`Error::OutOfRange`] naming
    /// `"sample_time"` if the parts do not share one sample time.
    pub fn new(params: DriveParams<T>) -> Result<Self, Error> {
        positive(params.half_track, "half_track")?;
        let ts = params.torque.sample_time;
        let same = [
            params.left.observer.sample_time,
            params.right.observer.sample_time,
            params.left.speed.sample_time,
            params.right.speed.sample_time,
            params.terrain.sample_time,
        ];
        if same.iter().any(|&t| t != ts) {
            return Err(Error::OutOfRange {
                name: "sample_time",
                expected: "the same in every part",
            });
        }
        let terrain = TerrainEstimator::new(params.terrain)?;
        Ok(Self {
            params,
            wheel_speed_gain: params.terrain.gear_ratio / params.terrain.wheel_radius,
            observers: [
                RollingTorqueObserver::new(params.left.observer, params.left.friction)?,
                RollingTorqueObserver::new(params.right.observer, params.right.friction)?,
            ],
            terrain: [terrain, terrain],
            speed: [
                SpeedController::new(params.left.speed)?,
                SpeedController::new(params.right.speed)?,
            ],
            torque: TorqueDiffController::new(params.torque)?,
            correction: true,
            inv_reference_speed: if non_negative(
                params.correction_reference_speed,
                "correction_reference_speed",
            )? > T::zero()
            {
                T::one() / params.correction_reference_speed
            } else {
                T::zero()
            },
        })
    }

    /// One control period.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming the input (`"left_current"`, `"right_speed"`,
    /// `"speed_reference"`, …) or the overflowing quantity; no state changes.
    #[inline(always)]
    pub fn step(&mut self, input: &DriveInput<T>) -> Result<DriveOutput<T>, Error> {
        let [obs_l, obs_r] = &self.observers;
        let ol = obs_l.compute(input.left_current, input.left_speed);
        let or = obs_r.compute(input.right_current, input.right_speed);
        let torque = self.torque.compute(ol.torque, or.torque);

        let v = input.speed_reference * self.wheel_speed_gain;
        let turn = input.yaw_rate_reference * self.params.half_track * self.wheel_speed_gain;
        let (base_l, base_r) = (v - turn, v + turn);
        let (ref_l, ref_r) = if self.correction {
            let k = if self.inv_reference_speed > T::zero() {
                v.abs() * self.inv_reference_speed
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
        let [pi_l, pi_r] = &self.speed;
        let sl = pi_l.compute(ref_l, input.left_speed, ol.torque);
        let sr = pi_r.compute(ref_r, input.right_speed, or.torque);

        // One test for the whole period: every input reaches one of these terms (currents and
        // speeds through the torques, the references through the base speeds), and every
        // state to commit is finite when they are. A sum that overflows refuses too.
        let check = (ol.torque + or.torque)
            + (torque.derivative + (base_l + base_r))
            + ((sl.error + sl.feedforward) + (sr.error + sr.feedforward));
        if !finite_fast(check) {
            return Err(self.refusal(input));
        }
        self.observers[0].commit(&ol);
        self.observers[1].commit(&or);
        self.torque.commit(&torque);
        self.speed[0].commit(&sl);
        self.speed[1].commit(&sr);
        let tl = self.terrain[0].update(ol.torque, input.left_speed);
        let tr = self.terrain[1].update(or.torque, input.right_speed);

        Ok(DriveOutput {
            left: WheelOutput {
                base_reference: base_l,
                reference: ref_l,
                observer: ol,
                terrain: tl,
                speed: sl,
            },
            right: WheelOutput {
                base_reference: base_r,
                reference: ref_r,
                observer: or,
                terrain: tr,
                speed: sr,
            },
            torque,
            correction_enabled: self.correction,
        })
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
        ];
        named
            .iter()
            .find(|(x, _)| !x.is_finite())
            .map_or(Error::NonFinite { name: "state" }, |&(_, name)| {
                Error::NonFinite { name }
            })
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

    /// Every part back to its initial state (the correction setting is kept).
    pub fn reset(&mut self) {
        self.observers
            .iter_mut()
            .for_each(RollingTorqueObserver::reset);
        self.terrain.iter_mut().for_each(TerrainEstimator::reset);
        self.speed.iter_mut().for_each(SpeedController::reset);
        self.torque.reset();
    }

    /// The settings.
    pub fn params(&self) -> &DriveParams<T> {
        &self.params
    }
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

impl<T: Real> DriveParams<T> {
    /// Settings for the simulated platform of the `sim` module and the examples: two
    /// Table 1 motors in the documented B reading, gear ratio 10, wheels of 0.05 m radius,
    /// half track 0.1 m, 1 kHz control, RTOB cut-off G = 10 rad/s (Tustin) with Coulomb
    /// removal, PI Kp = 0.15 V·s/rad, Ki = 3 V/rad with R/Kt load feedforward, ±12 V, torque
    /// controller δ = 3 mN·m, Kp = 800 (rad/s)/(N·m), Kd = 5, τ_d = 20 ms, u_max = 40 rad/s,
    /// k_high = 0.85, k_low = 0.15, correction scheduled with speed around ω₀ = 60 rad/s.
    ///
    /// Tuning: the speed difference that makes the wheels' contacts move together is the sand
    /// wheel's slip times its speed, s·ω ≈ 0.148 × 60 = 8.9 rad/s at 0.3 m/s, for a torque
    /// difference r·N·(f_sand − f_cement)/n ≈ 15 mN·m, so Kp·(k_high − k_low) ≈ 580, Kp ≈ 830.
    /// G = 10 rad/s keeps the encoder's quantisation (J·G·Δω ≈ 2 mN·m at 16384 counts/rev,
    /// a torque-difference noise of 0.85 mN·m RMS in the simulation) inside the 3 mN·m dead
    /// band; the estimate then settles in 5/G = 0.5 s.
    pub fn platform_default() -> Self {
        let c = |x: f64| -> T { nalgebra::convert(x) };
        let ts = c(1e-3);
        let wheel = |m: crate::MotorParams<f64>| {
            let m: crate::MotorParams<T> = m.map(c);
            WheelParams {
                observer: ObserverParams::from_motor(
                    &m,
                    c(10.0),
                    ts,
                    crate::Discretisation::Tustin,
                ),
                friction: Friction::from_motor(&m, c(0.5)),
                speed: SpeedParams {
                    kp: c(0.15),
                    ki: c(3.0),
                    feedforward: m.resistance / m.torque_constant,
                    voltage_min: c(-12.0),
                    voltage_max: c(12.0),
                    sample_time: ts,
                },
            }
        };
        DriveParams {
            half_track: c(0.1),
            left: wheel(crate::MotorParams::platform_motor_1()),
            right: wheel(crate::MotorParams::platform_motor_2()),
            terrain: TerrainParams {
                gear_ratio: c(10.0),
                wheel_radius: c(0.05),
                normal_load: c(13.0),
                firm_below: c(0.06),
                loose_above: c(0.12),
                min_dwell: c(0.1),
                min_speed: c(5.0),
                sample_time: ts,
            },
            torque: TorqueDiffParams {
                dead_band: c(0.003),
                kp: c(800.0),
                kd: c(5.0),
                derivative_time_constant: c(0.02),
                output_limit: c(40.0),
                k_high: c(0.85),
                k_low: c(0.15),
                mode: crate::ErrorMode::Paper,
                sample_time: ts,
            },
            correction_reference_speed: c(60.0),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn input(il: f64, ir: f64) -> DriveInput<f64> {
        DriveInput {
            speed_reference: 0.2,
            yaw_rate_reference: 0.0,
            left_current: il,
            right_current: ir,
            left_speed: 40.0,
            right_speed: 40.0,
        }
    }

    /// Currents that give both wheels the same rolling torque `t` at 40 rad/s.
    fn equal_torque_input(t: f64) -> DriveInput<f64> {
        let cur = |m: crate::MotorParams<f64>| {
            (t + m.viscous_friction * 40.0 + m.coulomb_friction * crate::smooth_sign(40.0, 0.5))
                / m.torque_constant
        };
        input(
            cur(crate::MotorParams::platform_motor_1()),
            cur(crate::MotorParams::platform_motor_2()),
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
        let mut d = DriveController::new(DriveParams::platform_default()).unwrap();
        let mut out = d.step(&input(0.2, 0.2)).unwrap();
        for _ in 0..500 {
            out = d.step(&input(0.6, 0.2)).unwrap();
        }
        assert!(out.torque.active);
        assert!(out.right.reference < out.left.reference);
        assert!(out.left.reference < out.left.base_reference);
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
    fn mismatched_sample_times_are_refused() {
        let mut p = DriveParams::<f64>::platform_default();
        p.right.speed.sample_time = 2e-3;
        assert_eq!(
            DriveController::new(p),
            Err(Error::OutOfRange {
                name: "sample_time",
                expected: "the same in every part"
            })
        );
    }
}
