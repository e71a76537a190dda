//! The robot's geometry and the differential-drive kinematics that turn a path's reference
//! into wheel references.
//!
//! ```text
//! wheel:  r (m) radius, n gear ratio (motor turns per wheel turn), N (N) normal load on it
//! robot:  L (m) half track (half the distance between the wheels' contacts)
//!
//! path → motor speed references (rad/s):
//!     ω_L* = n (v* − L ψ̇*) / r,    ω_R* = n (v* + L ψ̇*) / r
//!     v*: forward speed (m/s), ψ̇*: yaw rate (rad/s, counter-clockwise positive)
//! ```

use crate::error::{Error, positive};
use crate::real::{Real, c};

/// Left or right: a wheel of a two-wheel robot, or a side of a skid-steer one.
///
/// ```text
/// index: Left → 0, Right → 1   (the order of every [left, right] pair in the crate)
/// ```
///
/// ```
/// use terrain_observer::Side;
/// assert_eq!([Side::Left.index(), Side::Right.index()], [0, 1]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Side {
    /// The left wheel.
    Left,
    /// The right wheel.
    Right,
}

impl Side {
    /// The side's index in a `[left, right]` pair: 0 left, 1 right.
    pub const fn index(self) -> usize {
        match self {
            Side::Left => 0,
            Side::Right => 1,
        }
    }
}

/// One driven wheel: its radius, its gearbox and the load it carries.
///
/// ```
/// use terrain_observer::Wheel;
/// let w = Wheel { radius: 0.05_f64, gear_ratio: 10.0, normal_load: 13.0 };
/// assert!(w.validate().is_ok());
/// // 0.3 m/s at the contact is 60 rad/s at the motor
/// assert_eq!(w.motor_speed(0.3), 60.0);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Wheel<T> {
    /// Wheel radius r, m.
    pub radius: T,
    /// Gear ratio n, motor turns per wheel turn (gearbox efficiency taken as 1).
    pub gear_ratio: T,
    /// Normal load N on the wheel, N.
    pub normal_load: T,
}

impl<T: Real> Wheel<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming `"radius"`, `"gear_ratio"` or
    /// `"normal_load"`.
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.radius, "radius")?;
        positive(self.gear_ratio, "gear_ratio")?;
        positive(self.normal_load, "normal_load")?;
        Ok(())
    }

    /// The motor speed n·v/r (rad/s) that rolls the wheel at `speed` v (m/s) without slip.
    pub fn motor_speed(&self, speed: T) -> T {
        speed * (self.gear_ratio / self.radius)
    }
}

/// A differential-drive robot: two equal wheels at ±L from its centre line (see the
/// [module docs](self)).
///
/// ```
/// use terrain_observer::{Geometry, Wheel};
/// let g = Geometry { wheel: Wheel { radius: 0.05_f64, gear_ratio: 10.0, normal_load: 13.0 }, half_track: 0.1 };
/// // 0.2 m/s while turning left at 1 rad/s: the right wheel runs faster
/// let (l, r) = g.wheel_references(0.2, 1.0);
/// approx::assert_relative_eq!(l, 20.0, max_relative = 1e-15);
/// approx::assert_relative_eq!(r, 60.0, max_relative = 1e-15);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Geometry<T> {
    /// Each wheel (both the same).
    pub wheel: Wheel<T>,
    /// Half the distance between the wheels L, m.
    pub half_track: T,
}

impl<T: Real> Geometry<T> {
    /// The simulated platform as its user knows it: wheels of 0.05 m radius behind 10:1
    /// gearboxes, half track 0.1 m, and 13.0 N on each driven wheel. The simulated robot puts
    /// 13.24 N there (`sim::RobotParams::normal_load`: 3 kg, 90 % of it on the driven
    /// wheels); the difference is deliberate: a user knows the load to a few percent, and the
    /// controller of every example and study gets what a user would know, not the plant. The
    /// normal load enters the terrain estimate f̂ = n·T̂/(r·N) and the robust mode's slip
    /// model. Given 13.24 N instead (a parameters file with `"normal_load": 13.24`, see
    /// `docs/sand-cement.md`), the sand/cement example's paper's-law and cement runs stay the
    /// same and its robust runs on sand end 0.028 m and 0.119 m off instead of 0.032 m and
    /// 0.062 m.
    ///
    /// ```
    /// use terrain_observer::Geometry;
    /// let g = Geometry::<f64>::platform();
    /// assert_eq!(g.wheel.motor_speed(0.3), 60.0);
    /// ```
    pub fn platform() -> Self {
        Geometry {
            wheel: Wheel {
                radius: c(0.05),
                gear_ratio: c(10.0),
                normal_load: c(13.0),
            },
            half_track: c(0.1),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// See [`Wheel::validate`]; [`Error::NonPositive`] or [`Error::NonFinite`] naming
    /// `"half_track"`.
    pub fn validate(&self) -> Result<(), Error> {
        self.wheel.validate()?;
        positive(self.half_track, "half_track")?;
        Ok(())
    }

    /// The motor speed references (ω_L*, ω_R*), rad/s, for a forward speed `speed` v* (m/s)
    /// and a yaw rate `yaw_rate` ψ̇* (rad/s).
    #[inline(always)]
    pub fn wheel_references(&self, speed: T, yaw_rate: T) -> (T, T) {
        let k = self.wheel.gear_ratio / self.wheel.radius;
        self.references_with(k, speed, yaw_rate)
    }

    /// [`wheel_references`](Self::wheel_references) with n/r given (precomputed by a
    /// controller).
    #[inline(always)]
    pub(crate) fn references_with(&self, motor_per_wheel: T, speed: T, yaw_rate: T) -> (T, T) {
        let v = speed * motor_per_wheel;
        let turn = yaw_rate * self.half_track * motor_per_wheel;
        (v - turn, v + turn)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const WHEEL: Wheel<f64> = Wheel {
        radius: 0.05,
        gear_ratio: 10.0,
        normal_load: 13.0,
    };

    #[test]
    fn a_straight_path_gives_both_wheels_the_same_reference() {
        let g = Geometry {
            wheel: WHEEL,
            half_track: 0.1,
        };
        assert_eq!(g.wheel_references(0.3, 0.0), (60.0, 60.0));
        let (l, r) = g.wheel_references(0.0, -2.0);
        assert_eq!((l, r), (40.0, -40.0));
    }

    #[test]
    fn every_bad_field_is_named() {
        let w = WHEEL;
        let bad = |g: Geometry<f64>| g.validate().unwrap_err();
        let g = Geometry {
            wheel: w,
            half_track: 0.1,
        };
        assert_eq!(
            bad(Geometry {
                half_track: 0.0,
                ..g
            }),
            Error::NonPositive { name: "half_track" }
        );
        assert_eq!(
            bad(Geometry {
                wheel: Wheel {
                    radius: f64::NAN,
                    ..w
                },
                ..g
            }),
            Error::NonFinite { name: "radius" }
        );
        assert_eq!(
            bad(Geometry {
                wheel: Wheel {
                    normal_load: -1.0,
                    ..w
                },
                ..g
            }),
            Error::NonPositive {
                name: "normal_load"
            }
        );
    }
}
