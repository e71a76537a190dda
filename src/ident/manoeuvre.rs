//! The commissioning manoeuvre: a sequence of voltages that excites every parameter the
//! identification fits.

use crate::error::{Error, positive};
use crate::motor::MotorParams;
use crate::real::{Real, c, is_nan, samples};

/// The voltage levels (in units of the amplitude A) and durations of the manoeuvre's
/// segments: `(from, to, duration)` with the duration in step times (`None`: the ramp time).
const SEGMENTS: [(f64, f64, Option<f64>); 9] = [
    (0.0, 0.0, Some(0.5)),
    (1.0 / 3.0, 1.0 / 3.0, Some(1.0)),
    (2.0 / 3.0, 2.0 / 3.0, Some(1.0)),
    (1.0, 1.0, Some(1.0)),
    (1.0, -1.0, None),
    (-1.0, -1.0, Some(1.0)),
    (-1.0 / 3.0, -1.0 / 3.0, Some(1.0)),
    (1.0 / 3.0, 1.0 / 3.0, Some(1.0)),
    (0.0, 0.0, Some(1.0)),
];

/// A commissioning manoeuvre of voltage steps, a ramp through zero and a reversal step, for a
/// motor whose shaft turns freely (wheels lifted) or against a known load.
///
/// ```text
/// segment              voltage                 duration    excites
/// rest                 0                       S/2         (the filters start from rest)
/// steps up             A/3, 2A/3, A            S each      J (accelerations), R, Kv, B
/// ramp through zero    A → −A                  T_r         C (a slow reversal), B, Kv
/// hold                 −A                      S           B, Kv at the other sign
/// steps                −A/3, then +A/3         S each      J, C (a fast reversal)
/// coast                0 (shorted)             S           J, B, C (deceleration)
///
/// duration = 7.5 S + T_r;  A: amplitude (V), S: step time (s), T_r: ramp time (s)
/// ```
///
/// [`for_motor`](Self::for_motor) chooses A, S and T_r from a motor's rated voltage, rated
/// speed and current limit: A reaches a good share of the working speed (75 % of the rated
/// voltage) within the current limit (the largest current is about 2A/(3R), at the reversal
/// step), and S is at least 3.5 mechanical time constants J/(B + Kt Kv/R) so each step
/// settles. [`platform`](Self::platform) is its instance for the platform motors
/// (J/(B + Kt Kv/R) ≈ 0.28 s, 12 V): A = 9 V, S = 1 s, T_r = 3 s, 10.5 s in all; at 9 V
/// motor 1 settles at (Kt A − R C)/(R B + Kt Kv) ≈ 53 rad/s.
///
/// ```
/// use terrain_observer::ident::Manoeuvre;
/// let m = Manoeuvre::<f64>::platform();
/// assert_eq!(m.duration(), 10.5);
/// assert_eq!(m.len(), 10_500);
/// assert_eq!(m.voltage_at(1.0), 3.0); // the first step
/// assert_eq!(m.voltage_at(5.0), 0.0); // halfway down the ramp from +9 V to −9 V
/// assert_eq!(m.voltage(8_000), -3.0);
/// # assert!(m.validate().is_ok());
/// // the speed motor 1 settles at on the top step
/// let p = terrain_observer::MotorParams::<f64>::platform_motor_1();
/// let top = (p.torque_constant * m.amplitude - p.resistance * p.coulomb_friction)
///     / (p.resistance * p.viscous_friction + p.torque_constant * p.back_emf_constant);
/// assert!((top - 53.4).abs() < 0.1, "{top}");
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Manoeuvre<T> {
    /// The largest voltage A, V.
    pub amplitude: T,
    /// The duration S of each step, s.
    pub step_time: T,
    /// The duration T_r of the ramp from +A to −A, s.
    pub ramp_time: T,
    /// The sample time at which [`voltage`](Self::voltage) is read, s.
    pub sample_time: T,
}

impl<T: Real> Manoeuvre<T> {
    /// The manoeuvre for a motor of datasheet `motor`, rated voltage `rated_voltage` (V),
    /// rated speed `rated_speed` (rad/s, the speed it runs at at its rated voltage without
    /// load) and current limit `current_limit` (A), sampled at `sample_time` (s):
    ///
    /// ```text
    /// A   = min(¾·V_rated, ¾·V(ω_rated), 1.5·R·I_max)   V(ω) = (ω (R B + Kt Kv) + R C)/Kt
    /// S   = max(1 s, 3.5 τm rounded up to 0.1 s)        τm = J/(B + Kt Kv/R)
    /// T_r = 3 S
    /// ```
    ///
    /// S is at least 1 s so that even a fast motor's log holds about 10 s of samples (the
    /// standard errors come from blocks of it).
    ///
    /// ```
    /// use terrain_observer::MotorParams;
    /// use terrain_observer::ident::Manoeuvre;
    /// // the platform's motor: its instance
    /// let m = Manoeuvre::for_motor(&MotorParams::<f64>::platform_motor_1(), 12.0, 75.0, 2.0, 1e-3)?;
    /// assert_eq!(m, Manoeuvre::platform());
    /// // a 6 V motor of 2 Ω limited to 1 A: A = 1.5·2·1 = 3 V
    /// let small = MotorParams { resistance: 2.0, ..MotorParams::<f64>::platform_motor_1() };
    /// assert_eq!(Manoeuvre::for_motor(&small, 6.0, 200.0, 1.0, 1e-3)?.amplitude, 3.0);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`MotorParams::validate`]'s; [`Error::NonPositive`] naming `"rated_voltage"`,
    /// `"rated_speed"`, `"current_limit"` or `"sample_time"`.
    pub fn for_motor(
        motor: &MotorParams<T>,
        rated_voltage: T,
        rated_speed: T,
        current_limit: T,
        sample_time: T,
    ) -> Result<Self, Error> {
        motor.validate()?;
        positive(rated_voltage, "rated_voltage")?;
        positive(rated_speed, "rated_speed")?;
        positive(current_limit, "current_limit")?;
        positive(sample_time, "sample_time")?;
        let m = motor;
        let three_quarters: T = c(0.75);
        let at_speed = (rated_speed
            * (m.resistance * m.viscous_friction + m.torque_constant * m.back_emf_constant)
            + m.resistance * m.coulomb_friction)
            / m.torque_constant;
        let amplitude = (three_quarters * rated_voltage)
            .min(three_quarters * at_speed)
            .min(c::<T>(1.5) * m.resistance * current_limit);
        let tau = m.inertia
            / (m.viscous_friction + m.torque_constant * m.back_emf_constant / m.resistance);
        let tenths = (c::<T>(35.0) * tau).ceil() / c(10.0);
        let step_time = tenths.max(T::one());
        let out = Self {
            amplitude,
            step_time,
            ramp_time: c::<T>(3.0) * step_time,
            sample_time,
        };
        out.validate()?;
        Ok(out)
    }

    /// The platform motors' manoeuvre: A = 9 V, S = 1 s, T_r = 3 s, at 1 kHz (the
    /// [`for_motor`](Self::for_motor) of platform motor 1: 12 V, 75 rad/s, 2 A).
    pub fn platform() -> Self {
        Self {
            amplitude: c(9.0),
            step_time: c(1.0),
            ramp_time: c(3.0),
            sample_time: c(1e-3),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming the field.
    ///
    /// ```
    /// use terrain_observer::{Error, ident::Manoeuvre};
    /// let m = Manoeuvre { ramp_time: 0.0, ..Manoeuvre::<f64>::platform() };
    /// assert_eq!(m.validate(), Err(Error::NonPositive { name: "ramp_time" }));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.amplitude, "amplitude")?;
        positive(self.step_time, "step_time")?;
        positive(self.ramp_time, "ramp_time")?;
        positive(self.sample_time, "sample_time")?;
        positive(self.duration(), "step_time")?;
        Ok(())
    }

    fn segment_duration(&self, d: Option<f64>) -> T {
        d.map_or(self.ramp_time, |s| c::<T>(s) * self.step_time)
    }

    /// The manoeuvre's duration 7.5 S + T_r, s.
    pub fn duration(&self) -> T {
        SEGMENTS
            .iter()
            .fold(T::zero(), |a, s| a + self.segment_duration(s.2))
    }

    /// The number of samples, ⌈duration / Ts⌉.
    pub fn len(&self) -> u32 {
        samples(self.duration(), self.sample_time)
    }

    /// Whether it has no samples (never, for a valid manoeuvre).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The voltage at time `t` (s): 0 before 0 and after the end.
    pub fn voltage_at(&self, t: T) -> T {
        if is_nan(t) || t < T::zero() {
            return T::zero();
        }
        let mut start = T::zero();
        for &(from, to, d) in &SEGMENTS {
            let len = self.segment_duration(d);
            if t < start + len {
                let (a, b): (T, T) = (c(from), c(to));
                let level = a + (b - a) * (t - start) / len;
                return level * self.amplitude;
            }
            start += len;
        }
        T::zero()
    }

    /// The voltage of sample `k`, at t = k·Ts.
    pub fn voltage(&self, k: u32) -> T {
        self.voltage_at(c::<T>(f64::from(k)) * self.sample_time)
    }

    /// The whole sequence, one voltage per sample.
    ///
    /// ```
    /// use terrain_observer::ident::Manoeuvre;
    /// let m = Manoeuvre::<f32>::platform();
    /// let peak = m.voltages().fold(0.0_f32, |a, v| a.max(v.abs()));
    /// assert_eq!(peak, 9.0);
    /// assert_eq!(m.voltages().count(), 10_500);
    /// ```
    pub fn voltages(&self) -> impl Iterator<Item = T> + '_ {
        (0..self.len()).map(|k| self.voltage(k))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn reverses_and_steps<T: Real>() {
        let m = Manoeuvre::<T>::platform();
        let v: std::vec::Vec<T> = (0..m.len()).map(|k| m.voltage(k)).collect();
        let top: T = c(9.0);
        assert!(v.contains(&top) && v.contains(&-top));
        // no voltage beyond the amplitude
        assert!(v.iter().all(|&x| x.abs() <= top));
        // the reversal step: −3 V to +3 V between two samples
        let jump = v.windows(2).any(|w| w[0] == c(-3.0) && w[1] == c(3.0));
        assert!(jump);
        assert_eq!(m.voltage_at(m.duration()), T::zero());
    }

    #[test]
    fn the_manoeuvre_reaches_both_signs_and_steps_through_zero_in_both_precisions() {
        reverses_and_steps::<f32>();
        reverses_and_steps::<f64>();
    }
}
