//! A drive and a terrain monitor stepped together: every wheel's terrain estimate beside the
//! drive's output, for two wheels (N = 1) and skid-steer robots of N axles alike.
//!
//! ```text
//! each period:  out     = drive.step(input)                        (DriveController)
//!               terrain = monitor.step(T̂ = out.wheels[a][s].observer.torque,
//!                                      ω = input.speed[a][s], ω̇ measured,
//!                                      ψ̇ = input.yaw_rate)                 (TerrainMonitor)
//! all or nothing: a period either of them refuses changes neither (the monitor steps
//! between the drive's check and its commit)
//! ```
//!
//! The monitor reads the drive's own rolling-torque observers (N·m at the motor shaft) and
//! the measured speeds (rad/s) the drive was given, and the gyro's yaw rate when the input
//! has one (a skid-steer's scrub, [`MonitorParams::scrub`]); its settings are the user's
//! (usually [`MonitorParams::from_drive`]), at the drive's sample time.

use crate::drive::{DriveController, DriveInput, DriveOutput};
use crate::error::Error;
use crate::real::Real;
use crate::terrain::{MonitorInput, MonitorOutput, MonitorParams, TerrainMonitor};

/// One period of a [`MonitoredDrive`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonitoredOutput<T, const N: usize = 1> {
    /// The drive's output.
    pub drive: DriveOutput<T, N>,
    /// Every wheel's terrain estimate, `[axle][0 left, 1 right]`.
    pub terrain: MonitorOutput<T, N>,
}

/// A [`DriveController`] with a [`TerrainMonitor`] on its observers (see the
/// [module docs](self)).
///
/// ```
/// use terrain_observer::{DriveController, DriveInput, DriveParams, MonitoredDrive};
/// use terrain_observer::terrain::{MonitorParams, Reference, SensorNoise};
/// let p = DriveParams::<f64>::platform();
/// let sensors = SensorNoise { counts_per_rev: 16384, encoder_ratio: 1.0, current_noise: 5e-3 };
/// let monitor = MonitorParams::from_drive(&p, sensors, Reference::Identified);
/// let mut d = MonitoredDrive::new(DriveController::<f64>::new(p)?, monitor)?;
/// let input = DriveInput {
///     speed_reference: 0.3,
///     yaw_rate_reference: 0.0,
///     current: [[0.1, 0.1]],
///     speed: [[60.0, 60.0]],
///     supply_voltage: Some(12.0),
///     yaw_rate: None,
/// };
/// let out = d.step(&input)?;
/// // the monitor read what the drive's observers estimated, less the body's inertia torque
/// let [[l, _]] = out.terrain.wheels;
/// let s = 10.0 / (0.05 * 13.0); // n/(r·N): torque at the shaft to f
/// let t = out.drive.wheels[0][0].observer.torque;
/// approx::assert_relative_eq!(l.raw, s * (t - l.body_torque), max_relative = 1e-9);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonitoredDrive<T, const N: usize = 1> {
    drive: DriveController<T, N>,
    monitor: TerrainMonitor<T, N>,
}

impl<T: Real, const N: usize> MonitoredDrive<T, N> {
    /// The drive `drive` with a monitor of settings `monitor`.
    ///
    /// # Errors
    /// [`TerrainMonitor::new`]'s; [`Error::OutOfRange`] naming `"sample_time"` when the
    /// monitor's period is not the drive's.
    pub fn new(drive: DriveController<T, N>, monitor: MonitorParams<T>) -> Result<Self, Error> {
        if monitor.sample_time != drive.params().sample_time {
            return Err(Error::OutOfRange {
                name: "sample_time",
                expected: "the drive's sample time",
            });
        }
        Ok(Self {
            drive,
            monitor: TerrainMonitor::new(monitor)?,
        })
    }

    /// One period: the drive, then the monitor on its observers.
    ///
    /// # Errors
    /// [`DriveController::step`]'s or [`TerrainMonitor::step`]'s; neither then changes.
    pub fn step(&mut self, input: &DriveInput<T, N>) -> Result<MonitoredOutput<T, N>, Error> {
        let monitor = &mut self.monitor;
        let (drive, terrain) = self.drive.step_then(input, |observers, speed| {
            monitor.step(&MonitorInput {
                torque: observers.map(|a| a.map(|o| o.torque)),
                speed: *speed,
                acceleration: None,
                yaw_rate: input.yaw_rate,
            })
        })?;
        Ok(MonitoredOutput { drive, terrain })
    }

    /// The drive.
    pub fn drive(&self) -> &DriveController<T, N> {
        &self.drive
    }

    /// The monitor.
    pub fn monitor(&self) -> &TerrainMonitor<T, N> {
        &self.monitor
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DriveParams;
    use crate::real::c;
    use crate::terrain::{Reference, SensorNoise};

    fn parts<T: Real>() -> (DriveController<T>, MonitorParams<T>) {
        let p = DriveParams::<T>::platform();
        let sensors = SensorNoise {
            counts_per_rev: 16384,
            encoder_ratio: T::one(),
            current_noise: c(5e-3),
        };
        let m = MonitorParams::from_drive(&p, sensors, Reference::Relative);
        (DriveController::new(p).unwrap(), m)
    }

    fn input<T: Real>(k: usize) -> DriveInput<T> {
        let w = c::<T>(60.0 * (k as f64 * 1e-3).min(0.5) / 0.5);
        DriveInput {
            speed_reference: c(0.3),
            yaw_rate_reference: T::zero(),
            current: [[c(0.12), c(0.15)]],
            speed: [[w, w]],
            supply_voltage: Some(c(12.0)),
            yaw_rate: None,
        }
    }

    fn steps_like_its_parts_in_order<T: Real>() {
        let (drive, monitor) = parts::<T>();
        let mut both = MonitoredDrive::new(drive, monitor).unwrap();
        let (mut d, mut m) = (drive, TerrainMonitor::<T, 1>::new(monitor).unwrap());
        for k in 0..2000 {
            let i = input::<T>(k);
            let out = both.step(&i).unwrap();
            let o = d.step(&i).unwrap();
            let t = m
                .step(&MonitorInput {
                    torque: o.wheels.map(|a| a.map(|w| w.observer.torque)),
                    speed: i.speed,
                    acceleration: None,
                    yaw_rate: i.yaw_rate,
                })
                .unwrap();
            assert_eq!(out.drive, o);
            assert_eq!(out.terrain, t);
        }
        assert_eq!(both.drive(), &d);
        assert_eq!(both.monitor(), &m);
    }

    #[test]
    fn it_steps_exactly_like_the_drive_then_the_monitor_in_both_precisions() {
        steps_like_its_parts_in_order::<f64>();
        steps_like_its_parts_in_order::<f32>();
    }

    #[test]
    fn a_refused_period_changes_neither_part() {
        let (drive, monitor) = parts::<f64>();
        let mut both = MonitoredDrive::new(drive, monitor).unwrap();
        for k in 0..100 {
            both.step(&input(k)).unwrap();
        }
        let before = both;
        let mut bad = input::<f64>(100);
        bad.speed[0][1] = f64::NAN;
        assert!(both.step(&bad).is_err());
        assert_eq!(both, before);
    }

    #[test]
    fn a_monitor_at_another_period_is_refused_by_name() {
        let (drive, monitor) = parts::<f64>();
        let other = MonitorParams {
            sample_time: 2e-3,
            ..monitor
        };
        assert_eq!(
            MonitoredDrive::new(drive, other).unwrap_err(),
            Error::OutOfRange {
                name: "sample_time",
                expected: "the drive's sample time",
            }
        );
    }
}
