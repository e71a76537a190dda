//! The scrub of a yawing skid-steer, taken out of each wheel's torque.
//!
//! A robot of N axles turns by sliding its wheels sideways. Each contact's lateral force
//! opposes its lateral speed x_k·ψ̇ (x_k: the axle's position ahead of the yaw centre), and
//! the yaw moment those forces make is carried by the difference of the two sides'
//! longitudinal forces: the right side pushes harder and the left side less while the robot
//! turns left. Per wheel, at the motor shaft (N·m; ψ̇ in rad/s, positive turning left):
//!
//! ```text
//! scrub:    F_y,k = −μ_y N_w (x_k ψ̇)/√((x_k ψ̇)² + ε_y²)     (the regularised Coulomb
//!                                                            contact of `sim::skid`)
//! moment:   M = Σ_k 2·x_k·μ_y N_w x_k ψ̇/√(…)  =  (2L)·N·ΔF    (2N wheels, track 2L)
//! per wheel: T_ψ = (r/n)·ΔF = k_ψ ψ̇ / √(1 + (k_ψ ψ̇ / T_ψ,max)²)  +  J_ψ ψ̈
//!   k_ψ     = μ_y N_w ⟨x²⟩ r / (ε_y L n)      (the linear range, |x_k ψ̇| ≪ ε_y)
//!   T_ψ,max = μ_y N_w ⟨|x|⟩ r / (L n)         (every contact sliding)
//!   J_ψ     = (I_z − m L²) r / (2 L N n)      (the yaw inertia the wheels' own J_b·ω̇
//!                                             terms, m L² in all with m = 2N·N_w/g,
//!                                             do not take out; g = 9.81 m/s²)
//! taken out: T_c,left  = T̂ − J_b Q ω̇ + Q T_ψ
//!            T_c,right = T̂ − J_b Q ω̇ − Q T_ψ
//! ```
//!
//! with ψ̇ and ψ̈ through the observer's Q (Q ψ̇, and Q ψ̈ = G (ψ̇ − Q ψ̇)), as the observer's
//! T̂ is. The yaw rate is the body's: a gyro's, or the drive's heading estimate's. The
//! encoders' own yaw rate, r(ω_R − ω_L)/(2L n), is not the body's on a slipping ground.
//! μ_y and ε_y belong to the ground, not the robot: this takes them as the user states
//! them (or measures them, turning slowly on the spot on the start ground:
//! k_ψ = the right wheels' torque less the left's, halved, over ψ̇).

use super::GRAVITY;
use crate::error::{Error, finite, non_negative, positive};
use crate::geometry::Wheel;
use crate::real::{Real, c};

/// The scrub's share of each wheel's torque (see the [module docs](self)).
///
/// ```
/// use terrain_observer::geometry::Wheel;
/// use terrain_observer::terrain::ScrubParams;
/// // two axles 0.2 m apart, 6.5 N on each wheel, r 0.05 m, n 10, half track 0.1 m
/// let wheel = Wheel { radius: 0.05_f64, gear_ratio: 10.0, normal_load: 6.5 };
/// let s = ScrubParams::from_contact(0.5, 0.01, &[0.1, -0.1], wheel, 0.1, 0.05)?;
/// approx::assert_relative_eq!(s.rate, 0.1625, max_relative = 1e-12);
/// approx::assert_relative_eq!(s.limit, 0.01625, max_relative = 1e-12);
/// // 0.01 rad/s of yaw: 1.6 mN·m on each wheel, 0.05 in f on this wheel of 6.5 N
/// approx::assert_relative_eq!(s.torque(0.01, 0.0), 0.001_616_9, max_relative = 1e-4);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ScrubParams<T> {
    /// k_ψ: each wheel's scrub torque per rad/s of yaw rate in the linear range, N·m·s/rad
    /// at the motor shaft.
    pub rate: T,
    /// T_ψ,max: each wheel's scrub torque with every contact sliding, N·m at the shaft.
    pub limit: T,
    /// J_ψ: each wheel's share of the yaw inertia beyond m L², kg·m² per rad of heading
    /// (N·m·s²/rad at the shaft; negative where I_z < m L²).
    pub inertia: T,
}

impl<T: Real> ScrubParams<T> {
    /// From the contact: μ_y `lateral_friction`, ε_y `lateral_creep` (m/s), the axles'
    /// positions ahead of the yaw centre `axle_x` (m), the wheel (radius, gear ratio, its
    /// normal load N_w), the half track L (m) and the body's yaw inertia I_z (kg·m²); the
    /// body's mass is the one its loads imply, m = 2N·N_w/g, as the monitor's J_b takes it.
    ///
    /// # Errors
    /// [`Error::NonPositive`] naming `"lateral_friction"`, `"lateral_creep"` or
    /// `"half_track"`, or `"axle_x"` where every axle stands at the yaw centre (no scrub
    /// to take out: a one-axle robot does not scrub), [`Error::NonFinite`] naming
    /// `"axle_x"` or `"yaw_inertia"`, and the wheel's own.
    pub fn from_contact<const N: usize>(
        lateral_friction: T,
        lateral_creep: T,
        axle_x: &[T; N],
        wheel: Wheel<T>,
        half_track: T,
        yaw_inertia: T,
    ) -> Result<Self, Error> {
        let mu = positive(lateral_friction, "lateral_friction")?;
        let eps = positive(lateral_creep, "lateral_creep")?;
        wheel.validate()?;
        let l = positive(half_track, "half_track")?;
        let iz = finite(yaw_inertia, "yaw_inertia")?;
        let mut x2 = T::zero();
        let mut x1 = T::zero();
        for &x in axle_x {
            finite(x, "axle_x")?;
            x2 += x * x;
            x1 += x.abs();
        }
        if x1 <= T::zero() {
            return Err(Error::NonPositive { name: "axle_x" });
        }
        let n = c::<T>(N as f64);
        let (x2, x1) = (x2 / n, x1 / n);
        let m = c::<T>(2.0) * n * wheel.normal_load / c(GRAVITY);
        let rn = wheel.radius / wheel.gear_ratio;
        let load = mu * wheel.normal_load * rn / l;
        let scrub = Self {
            rate: load * x2 / eps,
            limit: load * x1,
            inertia: (iz - m * l * l) * rn / (c::<T>(2.0) * l * n),
        };
        scrub.validate()?;
        Ok(scrub)
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::Negative`] naming `"rate"`, [`Error::NonPositive`] naming `"limit"`,
    /// [`Error::NonFinite`] naming `"inertia"`.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative(self.rate, "rate")?;
        positive(self.limit, "limit")?;
        finite(self.inertia, "inertia")?;
        Ok(())
    }

    /// T_ψ at yaw rate `yaw_rate` (rad/s) and yaw acceleration `yaw_acceleration`
    /// (rad/s²): what the right wheels carry more, and the left wheels less, N·m at the
    /// shaft.
    #[inline]
    pub fn torque(&self, yaw_rate: T, yaw_acceleration: T) -> T {
        let lin = self.rate * yaw_rate;
        let r = lin / self.limit;
        lin / (T::one() + r * r).sqrt() + self.inertia * yaw_acceleration
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn platform<T: Real>() -> Result<ScrubParams<T>, Error> {
        let wheel = Wheel {
            radius: c(0.05),
            gear_ratio: c(10.0),
            normal_load: c(6.5),
        };
        ScrubParams::from_contact(c(0.5), c(0.01), &[c(0.1), c(-0.1)], wheel, c(0.1), c(0.05))
    }

    fn the_scrub_is_linear_then_saturates<T: Real>() {
        let s = platform::<T>().unwrap();
        let small = s.torque(c(1e-4), T::zero());
        approx::assert_relative_eq!(small, c(0.1625e-4), max_relative = c(1e-4));
        let large = s.torque(c(100.0), T::zero());
        approx::assert_relative_eq!(large, c(0.01625), max_relative = c(1e-4));
        // odd in the yaw rate
        let l = s.torque(c(-0.05), T::zero());
        let r = s.torque(c(0.05), T::zero());
        approx::assert_relative_eq!(l + r, T::zero(), epsilon = c(1e-9));
    }

    #[test]
    fn the_scrub_is_linear_in_the_creep_range_and_saturates_at_the_sliding_limit() {
        the_scrub_is_linear_then_saturates::<f64>();
        the_scrub_is_linear_then_saturates::<f32>();
    }

    #[test]
    fn the_yaw_inertia_beyond_m_l_squared_is_shared_by_the_wheels() {
        let s = platform::<f64>().unwrap();
        // (I_z − m L²) r / (2 L N n), m = 4·6.5/9.81
        let m = 4.0 * 6.5 / 9.81;
        let want = (0.05 - m * 0.01) * 0.005 / 0.4;
        approx::assert_relative_eq!(s.inertia, want, max_relative = 1e-12);
        approx::assert_relative_eq!(s.torque(0.0, 2.0), 2.0 * s.inertia, max_relative = 1e-12);
    }

    #[test]
    fn a_contact_that_cannot_be_refuses_by_name() {
        let w = Wheel {
            radius: 0.05,
            gear_ratio: 10.0,
            normal_load: 6.5,
        };
        let e = |r: Result<ScrubParams<f64>, Error>| r.unwrap_err();
        for mu in [-0.1, 0.0] {
            assert_eq!(
                e(ScrubParams::from_contact(mu, 0.01, &[0.1], w, 0.1, 0.05)),
                Error::NonPositive {
                    name: "lateral_friction"
                }
            );
        }
        // one axle at the yaw centre, or none: nothing scrubs
        assert_eq!(
            e(ScrubParams::from_contact(0.5, 0.01, &[0.0], w, 0.1, 0.05)),
            Error::NonPositive { name: "axle_x" }
        );
        assert_eq!(
            e(ScrubParams::from_contact::<0>(0.5, 0.01, &[], w, 0.1, 0.05)),
            Error::NonPositive { name: "axle_x" }
        );
        assert_eq!(
            e(ScrubParams::from_contact(0.5, 0.0, &[0.1], w, 0.1, 0.05)),
            Error::NonPositive {
                name: "lateral_creep"
            }
        );
        assert_eq!(
            e(ScrubParams::from_contact(
                0.5,
                0.01,
                &[f64::NAN],
                w,
                0.1,
                0.05
            )),
            Error::NonFinite { name: "axle_x" }
        );
        let bad = ScrubParams {
            rate: 0.1,
            limit: 0.0,
            inertia: 0.0,
        };
        assert_eq!(
            bad.validate().unwrap_err(),
            Error::NonPositive { name: "limit" }
        );
    }
}
