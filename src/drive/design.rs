//! The drive's closed loop as a linear model: the poles its settings give the speed loops and
//! the heading loop around them, and their damping (for designing the loops, not for running
//! them).
//!
//! ```text
//! each wheel w ∈ {L, R}, its nominal motor (R, L_a, Kv, Kt, B, J) and PI (Kp, Ki):
//!   L_a di_w/dt = V_w − R i_w − Kv ω_w
//!   J dω_w/dt   = Kt i_w − B ω_w                     (load and Coulomb friction constant:
//!                                                     they shift the operating point only)
//!   dI_w/dt     = Ki (ω*_w − ω_w),   V_w = Kp (ω*_w − ω_w) + I_w
//! heading loop (ω_h, ζ; HeadingParams), on firm ground where the encoders see the heading:
//!   dψ/dt = r/(2 n L) (ω_R − ω_L),   dE/dt = ψ
//!   ψ̇_c   = −2ζω_h ψ − ω_h² E,      ω*_R − ω*_L = (2 n L / r) ψ̇_c (split equally)
//! state x = [i_L, ω_L, I_L, i_R, ω_R, I_R, ψ, E],  dx/dt = A x,  poles = eig(A)
//! damping of a pole p: ζ_p = −Re p / |p|
//! ```
//!
//! Left out: the voltage limits and the cross-coupled scaling (the model holds while no
//! wheel saturates), the load feedforward (with exact nominal motors the observed load does
//! not move with the reference), the body's inertia reflected to the motors (m r²/n² per
//! wheel is 3.4·10⁻⁵ kg·m² on the platform, against J = 6.1·10⁻⁴), the slip model's path
//! (on a strip ŝ moves with the torque difference) and the 1 ms period (a phase lag of
//! ω·Ts/2, 0.3° at 10 rad/s).
//!
//! On the platform the model shows why the speed loops are designed with the heading loop
//! around them: the paper's speed PI (Kp = 0.15 V·s/rad, Ki = 3 V/rad) alone has ζ = 0.40
//! at 8.7 rad/s on motor 1; a heading loop at ω_h = 3 rad/s, ζ = 1 around it moves one pair
//! to ζ = 0.06 at 9.0 rad/s (1.43 Hz), and the simulated robot's speed references swing at
//! that frequency with those gains, on uniform cement after the start and for as long as
//! one wheel is on sand. The robust mode ([`DriveParams::robust`]) takes [`speed_tuning`] at
//! ω_s = 14 rad/s, ζ_s = 1.5 around the same heading loop: every pole of the model is then
//! real, the slowest at 2.6 rad/s, and over the datasheet's corners of the plant's motors
//! (R ±10 %, Kt = Kv ±5 %, B ±30 %, J ±10 % per wheel, the gains kept) no mode falls below
//! ζ = 0.83.
//!
//! With a gyro the heading loop sees the heading on any ground, the model holds on sand too,
//! and the loop can be as fast as the speed loops around it allow: the gyro mode
//! ([`DriveParams::robust_gyro`]) takes the same speed loops and ω_h = 10 rad/s, whose least
//! damped mode has ζ = 0.65 at 28 rad/s (the same heading loop around the paper's speed
//! gains is unstable). On the platform, over ω_s of 7–28 rad/s, the model keeps ζ ≥ 0.5
//! while ω_h stays below about half of ω_s with ζ_s = 1, and up to about ω_s with
//! ζ_s = 1.5 (ω_s ≤ 14 rad/s).
//!
//! The robust mode for several axles ([`DriveParams::robust_skid_steer`]) drives each of a
//! side's wheels with the same reference and nominal motor, so its sides' differential mode
//! is this model's; what the model leaves out there is the scrub, the sideways Coulomb
//! friction a skid-steer turns against, and the body's yaw inertia.
//!
//! ```
//! # #[cfg(feature = "sim")] {
//! # use terrain_observer::sim::ground::slip_params;
//! use terrain_observer::DriveParams;
//! use terrain_observer::drive::design::{LoopModel, damping, least_damped};
//! let p = DriveParams::<f64>::platform();
//! let speed = LoopModel::of(&p).speed_poles()?;
//! let (z, pole) = least_damped(&speed);
//! assert!((z - 0.40).abs() < 0.01 && (pole.norm() - 8.7).abs() < 0.05);
//! // the paper's speed gains around the robust mode's heading loop
//! let paper_gains = DriveParams { speed: p.speed, ..p.robust(slip_params()) };
//! let (z, pole) = least_damped(&LoopModel::of(&paper_gains).heading_poles()?);
//! assert!((z - 0.06).abs() < 0.01 && (pole.norm() - 8.96).abs() < 0.05);
//! assert!((damping(pole) - z).abs() < 1e-12);
//! // the robust mode's own: no mode below ζ = 0.5 (every pole real)
//! let (z, _) = least_damped(&LoopModel::of(&p.robust(slip_params())).heading_poles()?);
//! assert!(z > 0.5);
//! # }
//! # Ok::<(), terrain_observer::Error>(())
//! ```

use nalgebra::{Complex, SMatrix, Schur};

use super::params::{DriveParams, SpeedTuning};
use crate::error::{Error, positive};
use crate::geometry::Geometry;
use crate::motor::MotorParams;
use crate::real::{Real, c};

/// The numbers the linear model takes (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoopModel<T> {
    /// The nominal motors (left, right).
    pub motors: [MotorParams<T>; 2],
    /// The speed loops' proportional gain Kp, V/(rad/s).
    pub speed_kp: T,
    /// The speed loops' integral gain Ki, V/rad.
    pub speed_ki: T,
    /// The wheels and the track.
    pub geometry: Geometry<T>,
    /// The heading loop's bandwidth ω_h (rad/s) and damping ζ, if it is on.
    pub heading: Option<(T, T)>,
}

impl<T: Real> LoopModel<T> {
    /// The model of a drive's settings.
    pub fn of(params: &DriveParams<T>) -> Self {
        LoopModel {
            motors: params.motors,
            speed_kp: params.speed.kp,
            speed_ki: params.speed.ki,
            geometry: params.geometry,
            heading: params.heading.map(|h| (h.bandwidth, h.damping)),
        }
    }

    /// The system matrix A of the eight states (heading loop off: ψ and E still integrate,
    /// nothing feeds them back).
    fn system(&self) -> Result<SMatrix<T, 8, 8>, Error> {
        let w = &self.geometry.wheel;
        let n_l_r = w.gear_ratio * self.geometry.half_track / positive(w.radius, "radius")?;
        let mut a = SMatrix::<T, 8, 8>::zeros();
        let (kp, ki) = (self.speed_kp, self.speed_ki);
        let (kh_p, kh_i) = match self.heading {
            Some((wh, z)) => (c::<T>(2.0) * z * wh, wh * wh),
            None => (T::zero(), T::zero()),
        };
        for (k, m) in self.motors.iter().enumerate() {
            let la = positive(m.inductance, "inductance")?;
            let j = positive(m.inertia, "inertia")?;
            let (i, om, int) = (3 * k, 3 * k + 1, 3 * k + 2);
            // ω*_w = ±(n L / r) ψ̇_c = ∓(n L / r)(kh_p ψ + kh_i E): right +, left −
            let sign = if k == 1 { T::one() } else { -T::one() };
            let ref_psi = -sign * n_l_r * kh_p;
            let ref_e = -sign * n_l_r * kh_i;
            // L_a di/dt = Kp (ω* − ω) + I − R i − Kv ω
            a[(i, i)] = -m.resistance / la;
            a[(i, om)] = -(kp + m.back_emf_constant) / la;
            a[(i, int)] = T::one() / la;
            a[(i, 6)] = kp * ref_psi / la;
            a[(i, 7)] = kp * ref_e / la;
            // J dω/dt = Kt i − B ω
            a[(om, i)] = m.torque_constant / j;
            a[(om, om)] = -m.viscous_friction / j;
            // dI/dt = Ki (ω* − ω)
            a[(int, om)] = -ki;
            a[(int, 6)] = ki * ref_psi;
            a[(int, 7)] = ki * ref_e;
        }
        let k = T::one() / (c::<T>(2.0) * n_l_r);
        a[(6, 4)] = k;
        a[(6, 1)] = -k;
        a[(7, 6)] = T::one();
        Ok(a)
    }

    /// The speed loops' poles alone: the three of each wheel (current, speed, integral).
    ///
    /// # Errors
    /// [`Error::NonPositive`] naming `"inductance"`, `"inertia"` or `"radius"`;
    /// [`Error::Singular`] naming `"A"` if the eigenvalues do not converge.
    pub fn speed_poles(&self) -> Result<[Complex<T>; 6], Error> {
        // without the heading loop ψ and E only integrate: two poles at the origin, which
        // are the last two rows' and are dropped
        let open = LoopModel {
            heading: None,
            ..*self
        };
        let mut a = open.system()?;
        a[(6, 1)] = T::zero();
        a[(6, 4)] = T::zero();
        a[(7, 6)] = T::zero();
        let eig = eigenvalues(a)?;
        let mut out = [Complex::new(T::zero(), T::zero()); 6];
        let mut k = 0;
        for p in eig.iter() {
            if modulus(*p) > T::zero() && k < 6 {
                out[k] = *p;
                k += 1;
            }
        }
        Ok(out)
    }

    /// The poles of the whole loop: both speed loops and the heading loop around them.
    ///
    /// # Errors
    /// As [`speed_poles`](Self::speed_poles); [`Error::OutOfRange`] naming `"heading"` if
    /// the heading loop is off.
    pub fn heading_poles(&self) -> Result<[Complex<T>; 8], Error> {
        if self.heading.is_none() {
            return Err(Error::OutOfRange {
                name: "heading",
                expected: "set (the heading loop on)",
            });
        }
        let eig = eigenvalues(self.system()?)?;
        let mut out = [Complex::new(T::zero(), T::zero()); 8];
        out.copy_from_slice(eig.as_slice());
        Ok(out)
    }
}

/// PI gains that place each speed loop's two slow poles at `bandwidth` ω_s (rad/s) with
/// `damping` ζ_s, from the mean of the drive's two nominal motors (its voltage limits and
/// feedforward switch kept):
///
/// ```text
/// with L_a neglected:  s² + (B/J + Kt (Kv + Kp)/(R J)) s + Kt Ki/(R J) = s² + 2ζ_s ω_s s + ω_s²
///   Kp = (2 ζ_s ω_s − B/J) · R J/Kt − Kv   (floored at 0),   Ki = ω_s² · R J/Kt
/// ```
///
/// On the platform ω_s = 7 rad/s, ζ_s = 1 gives Kp = 0.425 V·s/rad and Ki = 2.02 V/rad, and
/// with them the heading loop at its default ω_h = 3 rad/s, ζ = 1 has no mode below
/// ζ = 0.55 (against 0.06 with the paper's gains). The robust and gyro modes take
/// ω_s = 14 rad/s, ζ_s = 1.5 (Kp = 1.58 V·s/rad, Ki = 8.08 V/rad; see
/// [`DriveParams::robust`]).
///
/// ```
/// # #[cfg(feature = "sim")] {
/// # use terrain_observer::sim::ground::slip_params;
/// use terrain_observer::DriveParams;
/// use terrain_observer::drive::design::{LoopModel, least_damped, speed_tuning};
/// let mut p = DriveParams::<f64>::platform().robust(slip_params());
/// p.speed = speed_tuning(&p, 7.0, 1.0);
/// assert!((p.speed.kp - 0.425).abs() < 0.001 && (p.speed.ki - 2.02).abs() < 0.001);
/// let (z, _) = least_damped(&LoopModel::of(&p).heading_poles()?);
/// assert!(z > 0.55);
/// # }
/// # Ok::<(), terrain_observer::Error>(())
/// ```
pub fn speed_tuning<T: Real>(params: &DriveParams<T>, bandwidth: T, damping: T) -> SpeedTuning<T> {
    let half = c::<T>(0.5);
    let [a, b] = params.motors;
    let mean = |x: T, y: T| (x + y) * half;
    let r = mean(a.resistance, b.resistance);
    let j = mean(a.inertia, b.inertia);
    let kt = mean(a.torque_constant, b.torque_constant);
    let kv = mean(a.back_emf_constant, b.back_emf_constant);
    let friction = mean(a.viscous_friction, b.viscous_friction);
    let rj_kt = r * j / kt;
    let kp = (c::<T>(2.0) * damping * bandwidth - friction / j) * rj_kt - kv;
    SpeedTuning {
        kp: if kp > T::zero() { kp } else { T::zero() },
        ki: bandwidth * bandwidth * rj_kt,
        ..params.speed
    }
}

/// The eigenvalues of the system matrix, by a Schur decomposition of bounded iterations.
fn eigenvalues<T: Real>(m: SMatrix<T, 8, 8>) -> Result<nalgebra::SVector<Complex<T>, 8>, Error> {
    Schur::try_new(m, T::default_epsilon(), 10_000)
        .map(|s| s.complex_eigenvalues())
        .ok_or(Error::Singular { name: "A" })
}

/// |p|.
fn modulus<T: Real>(p: Complex<T>) -> T {
    (p.re * p.re + p.im * p.im).sqrt()
}

/// The damping ζ = −Re p / |p| of a pole (1 for a real stable pole; 0 at the origin).
pub fn damping<T: Real>(p: Complex<T>) -> T {
    let r = modulus(p);
    if r > T::zero() { -p.re / r } else { T::zero() }
}

/// The least damped pole of a set and its damping (poles at the origin left out); of
/// equally damped poles (every real stable pole has ζ = 1) the slowest, the one that sets
/// the settling time. An empty set, or one of poles at the origin only, gives
/// (1, origin).
pub fn least_damped<T: Real>(poles: &[Complex<T>]) -> (T, Complex<T>) {
    // (ζ, |p|, p) of the pole taken so far
    let mut best: Option<(T, T, Complex<T>)> = None;
    for &p in poles {
        let r = modulus(p);
        if r <= T::zero() {
            continue;
        }
        let z = damping(p);
        let take = match best {
            None => true,
            Some((bz, br, _)) => z < bz || (z <= bz && r < br),
        };
        if take {
            best = Some((z, r, p));
        }
    }
    best.map_or(
        (T::one(), Complex::new(T::zero(), T::zero())),
        |(z, _, p)| (z, p),
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    #[test]
    fn of_real_poles_the_least_damped_is_the_slowest() {
        let poles = [
            Complex::new(-30.0_f64, 0.0),
            Complex::new(0.0, 0.0),
            Complex::new(-4.0, 0.0),
            Complex::new(-12.0, 0.0),
        ];
        let (z, p) = least_damped(&poles);
        assert_relative_eq!(z, 1.0);
        assert_relative_eq!(p.re, -4.0);
        // a complex pair is less damped than any real pole, however slow
        let (z, p) = least_damped(&[Complex::new(-1.0, 0.0), Complex::new(-3.0, 4.0)]);
        assert_relative_eq!(z, 0.6);
        assert_relative_eq!(p.im, 4.0);
        // nothing but the origin: (1, origin)
        let (z, p) = least_damped(&[Complex::new(0.0_f64, 0.0)]);
        assert_relative_eq!(z, 1.0);
        assert_relative_eq!(p.re, 0.0);
    }

    fn matches_hand_derived<T: Real>() {
        // with L_a → 0 (here τ_e = 12 µs), equal motors and B = 0 the speed loop is
        //   s² + (K²/(R J) + Kt Kp/(R J)) s + Kt Ki/(R J)
        let mut m = MotorParams::<T>::platform_motor_1();
        m.inductance = c(1e-4);
        m.viscous_friction = T::zero();
        // the paper's speed gains, whose loop has a complex pair to compare ω_n and ζ on
        // (the robust mode's own are overdamped: two real poles)
        let mut p = DriveParams::<T>::platform().robust(crate::drive::slip::sand_and_cement());
        p.speed = DriveParams::<T>::platform().speed;
        p.motors = [m, m];
        let model = LoopModel::of(&p);
        let rj = m.resistance * m.inertia;
        let b1 =
            (m.back_emf_constant * m.torque_constant + m.torque_constant * model.speed_kp) / rj;
        let b0 = m.torque_constant * model.speed_ki / rj;
        let (z, pole) = least_damped(&model.speed_poles().unwrap());
        let wn = b0.sqrt();
        assert_relative_eq!(modulus(pole), wn, max_relative = c(2e-3));
        assert_relative_eq!(z, b1 / (c::<T>(2.0) * wn), max_relative = c(2e-3));

        // and the heading loop around it: s²·(s² + b1 s + b0) + (b1 − K²/(RJ)) … written
        // out: the differential mode's characteristic polynomial
        //   s⁴ + b1 s³ + (b0 + a kp kh_p) s² + (a kp kh_i + a ki kh_p) s + a ki kh_i
        // with a = Kt/(R J)
        let (wh, zh) = model.heading.unwrap();
        let (khp, khi) = (c::<T>(2.0) * zh * wh, wh * wh);
        let a = m.torque_constant / rj;
        let (kp, ki) = (model.speed_kp, model.speed_ki);
        let coeffs = [
            b1,
            b0 + a * kp * khp,
            a * kp * khi + a * ki * khp,
            a * ki * khi,
        ];
        let poles = model.heading_poles().unwrap();
        // every differential-mode pole is a root of the quartic; count the roots found
        let mut roots = 0;
        for p in poles {
            let s2 = p * p;
            let val = s2 * s2
                + p * s2 * coeffs[0]
                + s2 * coeffs[1]
                + p * coeffs[2]
                + Complex::new(coeffs[3], T::zero());
            let scale = modulus(p).powi(4) + coeffs[3];
            if modulus(val) / scale < c(1e-3) {
                roots += 1;
            }
        }
        assert!(roots >= 4, "{roots} of the quartic's roots among {poles:?}");
    }

    #[test]
    fn the_model_matches_the_hand_derived_characteristic_polynomials() {
        matches_hand_derived::<f32>();
        matches_hand_derived::<f64>();
    }

    fn slower_heading_loop_is_better_damped<T: Real>() {
        // around the paper's speed gains (around the robust mode's own every pole is real
        // at both bandwidths: ζ = 1 either way)
        let mut p = DriveParams {
            speed: DriveParams::<T>::platform().speed,
            ..DriveParams::<T>::platform().robust(crate::drive::slip::sand_and_cement())
        };
        let fast = least_damped(&LoopModel::of(&p).heading_poles().unwrap()).0;
        p.heading.as_mut().unwrap().bandwidth = c(1.0);
        let slow = least_damped(&LoopModel::of(&p).heading_poles().unwrap()).0;
        assert!(slow > fast, "{slow} vs {fast}");
    }

    #[test]
    fn a_slower_heading_loop_leaves_the_speed_loops_better_damped() {
        slower_heading_loop_is_better_damped::<f32>();
        slower_heading_loop_is_better_damped::<f64>();
    }

    fn slow_speed_poles<T: Real>(p: &DriveParams<T>) -> std::vec::Vec<Complex<T>> {
        LoopModel::of(p)
            .speed_poles()
            .unwrap()
            .into_iter()
            .filter(|&x| modulus(x) < c(50.0))
            .collect()
    }

    fn designed_gains_place_the_poles<T: Real>() {
        // where the design's model holds (equal motors, L_a → 0) each wheel's loop is
        // s² + 2ζω s + ω² = (s − p1)(s − p2): both wheels' four slow poles sum to −2·2ζω and
        // multiply to ω⁴ (a double root splits under rounding, its sum and product do not)
        let mut m = MotorParams::<T>::platform_motor_1();
        m.inductance = c(1e-4);
        let mut p = DriveParams::<T>::platform();
        p.motors = [m, m];
        p.speed = speed_tuning(&p, c(7.0), T::one());
        let slow = slow_speed_poles(&p);
        assert_eq!(slow.len(), 4);
        let sum = slow.iter().fold(T::zero(), |a, x| a + x.re);
        let product = slow.iter().fold(T::one(), |a, &x| a * modulus(x));
        assert_relative_eq!(sum, c(-28.0), max_relative = c(0.02));
        assert_relative_eq!(product, c(2401.0), max_relative = c(0.02));
        // on the platform's own motors (6.3 ms windings, unequal frictions) they stay real
        let mut p = DriveParams::<T>::platform();
        p.speed = speed_tuning(&p, c(7.0), T::one());
        assert!(slow_speed_poles(&p).iter().all(|&x| damping(x) > c(0.9)));
    }

    #[test]
    fn designed_speed_gains_place_the_speed_loops_poles_where_asked() {
        designed_gains_place_the_poles::<f32>();
        designed_gains_place_the_poles::<f64>();
    }

    fn the_gyro_mode_is_damped<T: Real>() {
        let p = DriveParams::<T>::platform().robust_gyro(crate::drive::slip::sand_and_cement());
        let (z, pole) = least_damped(&LoopModel::of(&p).heading_poles().unwrap());
        assert!(z > c(0.6), "ζ = {z:?} at {pole:?}");
        // the same heading loop around the paper's speed gains rings
        let paper = DriveParams {
            speed: DriveParams::<T>::platform().speed,
            ..p
        };
        let (z, _) = least_damped(&LoopModel::of(&paper).heading_poles().unwrap());
        assert!(z < T::zero(), "ζ = {z:?}");
    }

    #[test]
    fn the_gyro_modes_loop_has_no_mode_below_a_damping_of_one_half() {
        the_gyro_mode_is_damped::<f32>();
        the_gyro_mode_is_damped::<f64>();
    }

    fn the_robust_mode_is_damped_over_the_datasheet<T: Real>() {
        // the gains designed on the datasheet motors, the plant's motors at every corner of
        // the robustness study's draws, each wheel its own
        let p = DriveParams::<T>::platform().robust(crate::drive::slip::sand_and_cement());
        let nominal = LoopModel::of(&p);
        let (z, _) = least_damped(&nominal.heading_poles().unwrap());
        assert!(z > c(0.99), "ζ = {z:?}");
        let mut worst = T::one();
        for corner in 0..256u32 {
            let mut m = nominal;
            for (w, motor) in m.motors.iter_mut().enumerate() {
                let sign = |bit: u32| {
                    if corner >> (4 * w as u32 + bit) & 1 == 1 {
                        T::one()
                    } else {
                        -T::one()
                    }
                };
                motor.resistance *= T::one() + c::<T>(0.1) * sign(0);
                motor.torque_constant *= T::one() + c::<T>(0.05) * sign(1);
                motor.back_emf_constant *= T::one() + c::<T>(0.05) * sign(1);
                motor.viscous_friction *= T::one() + c::<T>(0.3) * sign(2);
                motor.inertia *= T::one() + c::<T>(0.1) * sign(3);
            }
            let (z, _) = least_damped(&m.heading_poles().unwrap());
            if z < worst {
                worst = z;
            }
        }
        assert!(worst > c(0.8), "ζ = {worst:?}");
    }

    #[test]
    fn the_robust_modes_loop_stays_damped_over_the_datasheets_corners() {
        the_robust_mode_is_damped_over_the_datasheet::<f32>();
        the_robust_mode_is_damped_over_the_datasheet::<f64>();
    }

    #[test]
    fn without_a_heading_loop_there_are_no_heading_poles() {
        let p = DriveParams::<f64>::platform();
        assert!(matches!(
            LoopModel::of(&p).heading_poles(),
            Err(Error::OutOfRange {
                name: "heading",
                ..
            })
        ));
        let mut bad = LoopModel::of(&p);
        bad.motors[0].inertia = 0.0;
        assert_eq!(
            bad.speed_poles().unwrap_err(),
            Error::NonPositive { name: "inertia" }
        );
    }
}
