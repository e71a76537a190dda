//! The simulated platform's settings: the robot the `sim` module models and the examples
//! drive.

use crate::drive::params::DriveParams;
use crate::geometry::Geometry;
use crate::motor::MotorParams;
use crate::real::{Real, c};

impl<T: Real> DriveParams<T> {
    /// Settings for the simulated platform of the `sim` module and the examples:
    /// [`Geometry::platform`], the two Table 1 motors in the documented B reading
    /// ([`MotorParams::platform_motor_1`] and [`platform_motor_2`](MotorParams::platform_motor_2))
    /// as the nominal motors, 1 kHz control, and the default tuning of [`DriveParams::new`].
    ///
    /// How the tuning was derived: the speed difference that makes the wheels' contacts move
    /// together is the sand wheel's slip times its speed, s·ω ≈ 0.148 × 60 = 8.9 rad/s at
    /// 0.3 m/s, for a torque difference r·N·(f_sand − f_cement)/n ≈ 15 mN·m, so
    /// Kp·(k_high − k_low) ≈ 580, Kp ≈ 830 (800 taken). G = 10 rad/s keeps the encoder's
    /// quantisation (J·G·Δω ≈ 2 mN·m at 16384 counts/rev, a torque-difference noise of
    /// 1.7 mN·m RMS on cement in the simulation, `tests/sim.rs`) mostly inside the 3 mN·m dead
    /// band; the estimate then settles in 5/G = 0.5 s. The contact can give at most
    /// c1·N·r/n ≈ 55 mN·m on cement, so T_max = 0.1 N·m is implausible on any ground.
    ///
    /// ```
    /// use terrain_observer::{DriveParams, Side};
    /// let p = DriveParams::<f64>::platform();
    /// assert_eq!(p.sample_time, 1e-3);
    /// assert_eq!(p.observer_params(Side::Left).torque_constant, 0.1196);
    /// ```
    pub fn platform() -> Self {
        // valid by construction (a unit test validates it in both precisions)
        Self::with_default_tuning(
            Geometry::platform(),
            MotorParams::<f64>::platform_motor_1().map(c),
            MotorParams::<f64>::platform_motor_2().map(c),
            c(1e-3),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_platform_preset_is_valid_in_both_precisions() {
        assert!(DriveParams::<f64>::platform().validate().is_ok());
        assert!(DriveParams::<f32>::platform().validate().is_ok());
        assert!(Geometry::<f32>::platform().validate().is_ok());
    }
}
