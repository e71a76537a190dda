//! A correction fitted to the ground it meets: the speed difference that cancels the slip,
//! from the torque difference through a traction model (beyond the paper).
//!
//! The paper's law takes u = Kp·|ΔT| (+ D) off the references: one gain, tuned for one sand
//! and one speed. What cancels the drift is a rim-speed difference equal to the difference of
//! the wheels' slips times the speed, and the slip a wheel needs depends on its ground:
//!
//! ```text
//! resistance:  f_heavy = f_firm + n |ΔT| / (r N),   f_light = f_firm      (ΔT after the baseline)
//! traction:    μ(s) = c1 (1 − e^(−c2 s))  ⇒  s(μ) = −ln(1 − μ/c1) / c2     (μ < c1; c3 = 0)
//!              s_heavy = s_loose(f_heavy),  s_light = s_firm(f_light)       (each class its curve)
//! difference:  Δω = |ω*| (s_heavy − s_light) / (1 − s_light)                (rim speeds, motor rad/s:
//!              the contacts then move together, ω_h (1 − s_h) = ω_l (1 − s_l))
//! output:      u = Δω / (k_high − k_low), split as the paper's law splits it
//! ```
//!
//! The wheel that feels more resistance is taken to be on loose ground (its curve `loose`),
//! the other on firm ground (`firm`). What it assumes: the curves (the user sets them per
//! terrain class, from the robot's own grounds; the library has none of its own, the
//! simulator's sand and cement are `sim::ground::slip_params`), that the firm
//! ground's resistance is `firm_resistance`, and that the whole torque difference is rolling
//! resistance. Where the real sand is stiffer than `loose` says (larger c2), the model asks
//! for more slip than there is and over-corrects; where it is softer, it under-corrects.

use crate::error::{Error, positive, within};
use crate::geometry::Wheel;
use crate::real::{Real, clamp};

/// A traction curve μ(s) = c1 (1 − e^(−c2 s)) for slips up to its peak.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TractionCurve<T> {
    /// Peak level c1.
    pub c1: T,
    /// Initial stiffness c2 (dμ/ds at s = 0 is c1·c2).
    pub c2: T,
}

impl<T: Real> TractionCurve<T> {
    /// Checks both fields.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming `"c1"` or `"c2"`.
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.c1, "c1")?;
        positive(self.c2, "c2")?;
        Ok(())
    }

    /// The slip s at which the curve gives `mu`, capped at `max_slip` (also where μ ≥ c1).
    ///
    /// ```
    /// use terrain_observer::TractionCurve;
    /// let sand = TractionCurve { c1: 0.56_f64, c2: 4.0 };
    /// // f = 0.25 needs 14.8 % slip
    /// approx::assert_relative_eq!(sand.slip_for(0.25, 0.9), 0.1478, max_relative = 1e-3);
    /// ```
    pub fn slip_for(&self, mu: T, max_slip: T) -> T {
        inverse(mu / self.c1, T::one() / self.c2, max_slip)
    }
}

/// s = −ln(1 − x)/c2 for x = μ/c1, in [0, `max_slip`] (`max_slip` for x ≥ 1), given 1/c2.
#[inline(always)]
fn inverse<T: Real>(x: T, inv_c2: T, max_slip: T) -> T {
    if x >= T::one() {
        max_slip
    } else {
        clamp(-(T::one() - x).ln() * inv_c2, T::zero(), max_slip)
    }
}

/// The slip at which the exponential curve with peak `peak` (c1) has traction `mu` and
/// slope `slope` = μ'(s)(1 − s), capped at `max_slip`:
///
/// ```text
/// μ = c1 (1 − e^(−c2 s)),  μ' = c2 (c1 − μ)   ⇒   c2 = D / ((c1 − μ)(1 − s)),  s = −ln(1 − μ/c1)/c2
/// ⇒  s = A / (1 + A),   A = −ln(1 − μ/c1) (c1 − μ) / D
/// ```
///
/// `max_slip` where μ ≥ c1 or D ≤ 0; 0 for μ ≤ 0.
///
/// ```
/// use terrain_observer::drive::slip::slip_from_slope;
/// // sand c1 = 0.56, c2 = 4 at μ = 0.25: s = 0.1478, D = 4 (0.56 − 0.25)(1 − s) = 1.0567
/// let s = slip_from_slope(0.25_f64, 1.0567, 0.56, 0.9);
/// approx::assert_relative_eq!(s, 0.1478, max_relative = 1e-3);
/// ```
pub fn slip_from_slope<T: Real>(mu: T, slope: T, peak: T, max_slip: T) -> T {
    if mu <= T::zero() {
        return T::zero();
    }
    let x = mu / peak;
    if x >= T::one() || slope <= T::zero() {
        return max_slip;
    }
    let a = -(T::one() - x).ln() * (peak - mu) / slope;
    clamp(a / (T::one() + a), T::zero(), max_slip)
}

/// Settings of the model-based correction (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SlipParams<T> {
    /// The curve of loose ground (the heavier wheel's).
    pub loose: TractionCurve<T>,
    /// The curve of firm ground (the lighter wheel's).
    pub firm: TractionCurve<T>,
    /// The firm ground's rolling-resistance coefficient f_firm.
    pub firm_resistance: T,
    /// The largest slip the model asks for, in (0, 1).
    pub max_slip: T,
}

impl<T: Real> SlipParams<T> {
    /// Applies `f` to every number, e.g. to convert `f64` curves to `f32`.
    ///
    /// ```
    /// use terrain_observer::{SlipParams, TractionCurve};
    /// let p = SlipParams { loose: TractionCurve { c1: 0.56, c2: 4.0 }, firm: TractionCurve { c1: 0.84, c2: 25.168 }, firm_resistance: 0.015, max_slip: 0.5 };
    /// assert_eq!(p.map(|x| x as f32).loose.c2, 4.0_f32);
    /// ```
    pub fn map<U>(self, mut f: impl FnMut(T) -> U) -> SlipParams<U> {
        SlipParams {
            loose: TractionCurve {
                c1: f(self.loose.c1),
                c2: f(self.loose.c2),
            },
            firm: TractionCurve {
                c1: f(self.firm.c1),
                c2: f(self.firm.c2),
            },
            firm_resistance: f(self.firm_resistance),
            max_slip: f(self.max_slip),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// See [`TractionCurve::validate`]; [`Error::OutOfRange`] naming `"firm_resistance"` (not
    /// in [0, 1]) or `"max_slip"` (≥ 1); [`Error::NonPositive`] naming `"max_slip"` (≤ 0).
    pub fn validate(&self) -> Result<(), Error> {
        self.loose.validate()?;
        self.firm.validate()?;
        within(
            self.firm_resistance,
            T::zero(),
            T::one(),
            "firm_resistance",
            "in [0, 1]",
        )?;
        let s = positive(self.max_slip, "max_slip")?;
        if s >= T::one() {
            return Err(Error::OutOfRange {
                name: "max_slip",
                expected: "in (0, 1)",
            });
        }
        Ok(())
    }
}

/// The model-based correction (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{SlipModel, SlipParams, TractionCurve, Wheel};
/// let p = SlipParams {
///     loose: TractionCurve { c1: 0.56_f64, c2: 4.0 },
///     firm: TractionCurve { c1: 0.84, c2: 25.168 },
///     firm_resistance: 0.015,
///     max_slip: 0.5,
/// };
/// let m = SlipModel::new(p, &Wheel { radius: 0.05, gear_ratio: 10.0, normal_load: 13.0 })?;
/// // sand (f = 0.25) under one wheel at 60 rad/s: ΔT = r N (0.25 − 0.015) / n
/// let dw = m.speed_difference(0.05 * 13.0 * 0.235 / 10.0, 60.0);
/// approx::assert_relative_eq!(dw, 8.83, max_relative = 1e-3);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipModel<T> {
    params: SlipParams<T>,
    /// n / (r N): torque at the motor to resistance coefficient
    to_coefficient: T,
    /// the firm wheel's slip at its own resistance
    firm_slip: T,
    /// 1/c1 and 1/c2 of the loose curve, 1/(1 − firm slip)
    inv_c1: T,
    inv_c2: T,
    /// 1/c1 and 1/c2 of the firm curve
    inv_firm_c1: T,
    inv_firm_c2: T,
    inv_firm_rolling: T,
}

impl<T: Real> SlipModel<T> {
    /// Validates the settings for the robot's `wheel`.
    ///
    /// # Errors
    /// See [`SlipParams::validate`] and [`Wheel::validate`].
    pub fn new(params: SlipParams<T>, wheel: &Wheel<T>) -> Result<Self, Error> {
        params.validate()?;
        wheel.validate()?;
        let firm_slip = params
            .firm
            .slip_for(params.firm_resistance, params.max_slip);
        Ok(Self {
            params,
            to_coefficient: wheel.gear_ratio / (wheel.radius * wheel.normal_load),
            firm_slip,
            inv_c1: T::one() / params.loose.c1,
            inv_c2: T::one() / params.loose.c2,
            inv_firm_c1: T::one() / params.firm.c1,
            inv_firm_c2: T::one() / params.firm.c2,
            inv_firm_rolling: T::one() / (T::one() - firm_slip),
        })
    }

    /// The slips (heavier wheel, lighter wheel) a torque difference `difference` (N·m at the
    /// motor, either sign) implies.
    #[inline]
    pub fn slips(&self, difference: T) -> (T, T) {
        let p = &self.params;
        let heavy = p.firm_resistance + difference.abs() * self.to_coefficient;
        // s_loose(μ) of `TractionCurve::slip_for`, with 1/c1 and 1/c2 computed once
        let s = inverse(heavy * self.inv_c1, self.inv_c2, p.max_slip);
        let s = if s > self.firm_slip {
            s
        } else {
            self.firm_slip
        };
        (s, self.firm_slip)
    }

    /// The slips (heavier wheel, lighter wheel) a torque difference `difference` (N·m at the
    /// motor, either sign) implies when the heavier wheel's traction slope D = μ'(s)(1 − s)
    /// has been measured (`slope`, > 0; see [`slope`](crate::drive::slope)): the loose curve's
    /// c2 is not used, only its peak c1,
    ///
    /// ```text
    /// s_heavy = max(A / (1 + A), s_light),  A = −ln(1 − f_heavy/c1) (c1 − f_heavy) / D
    /// s_light = s_firm(f_firm)
    /// ```
    ///
    /// ```
    /// use terrain_observer::{SlipModel, SlipParams, TractionCurve, Wheel};
    /// let p = SlipParams {
    ///     loose: TractionCurve { c1: 0.56_f64, c2: 4.0 },
    ///     firm: TractionCurve { c1: 0.84, c2: 25.168 },
    ///     firm_resistance: 0.015,
    ///     max_slip: 0.5,
    /// };
    /// let m = SlipModel::new(p, &Wheel { radius: 0.05, gear_ratio: 10.0, normal_load: 13.0 })?;
    /// let dt = 0.05 * 13.0 * 0.235 / 10.0; // f_heavy = 0.25
    /// // the slope of the c2 = 4 curve at f = 0.25 gives back its slip, 14.8 %
    /// let (heavy, _) = m.slips_with_slope(dt, 4.0 * (0.56 - 0.25) * (1.0 - 0.1478));
    /// approx::assert_relative_eq!(heavy, m.slips(dt).0, max_relative = 1e-3);
    /// // a slope twice as steep: about half the slip
    /// let (stiffer, _) = m.slips_with_slope(dt, 2.0 * 4.0 * (0.56 - 0.25) * (1.0 - 0.1478));
    /// approx::assert_relative_eq!(stiffer, 0.0798, max_relative = 1e-3);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    #[inline]
    pub fn slips_with_slope(&self, difference: T, slope: T) -> (T, T) {
        let p = &self.params;
        let heavy = p.firm_resistance + difference.abs() * self.to_coefficient;
        let s = slip_from_slope(heavy, slope, p.loose.c1, p.max_slip);
        let s = if s > self.firm_slip {
            s
        } else {
            self.firm_slip
        };
        (s, self.firm_slip)
    }

    /// The slips (heavier side, lighter side) a torque difference `difference` (N·m at the
    /// motor, per wheel) implies when the heavier side's wheels are on mixed ground, some
    /// loose and some firm: the side's wheels share one contact speed, and its slip is read
    /// off the firm curve at the side's mean resistance per wheel,
    ///
    /// ```text
    /// s_heavy = s_firm(f_firm + n |ΔT| / (r N_w)),   s_light = s_firm(f_firm)
    /// N_w: a wheel's normal load (N)
    /// ```
    ///
    /// ```
    /// use terrain_observer::{SlipModel, SlipParams, TractionCurve, Wheel};
    /// let p = SlipParams {
    ///     loose: TractionCurve { c1: 0.56_f64, c2: 4.0 },
    ///     firm: TractionCurve { c1: 0.84, c2: 25.168 },
    ///     firm_resistance: 0.015,
    ///     max_slip: 0.5,
    /// };
    /// let m = SlipModel::new(p, &Wheel { radius: 0.05, gear_ratio: 10.0, normal_load: 7.0 })?;
    /// let dt = 0.05 * 7.0 * 0.1 / 10.0; // a side's mean resistance 0.1 above the firm ground's
    /// let (heavy, light) = m.mixed_slips(dt);
    /// // s_firm(0.115) = −ln(1 − 0.115/0.84)/25.168 = 0.00585, far below the loose curve's
    /// approx::assert_relative_eq!(heavy, 0.005_85, max_relative = 1e-3);
    /// assert!(heavy < m.slips(dt).0 / 5.0 && light < heavy);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    #[inline]
    pub fn mixed_slips(&self, difference: T) -> (T, T) {
        let p = &self.params;
        let heavy = p.firm_resistance + difference.abs() * self.to_coefficient;
        let s = inverse(heavy * self.inv_firm_c1, self.inv_firm_c2, p.max_slip);
        let s = if s > self.firm_slip {
            s
        } else {
            self.firm_slip
        };
        (s, self.firm_slip)
    }

    /// The rim-speed difference Δω (motor rad/s) that cancels the slips (heavier, lighter) of
    /// [`slips`](Self::slips) at motor speed `speed` (rad/s).
    #[inline]
    pub fn speed_difference_for(&self, slips: (T, T), speed: T) -> T {
        speed.abs() * (slips.0 - slips.1) * self.inv_firm_rolling
    }

    /// The rim-speed difference Δω (motor rad/s) that cancels the slip a torque difference
    /// `difference` (N·m at the motor, either sign) implies at motor speed `speed` (rad/s).
    #[inline]
    pub fn speed_difference(&self, difference: T, speed: T) -> T {
        self.speed_difference_for(self.slips(difference), speed)
    }

    /// The settings.
    pub fn params(&self) -> &SlipParams<T> {
        &self.params
    }
}

/// The simulator's sand and cement curves (`sim::ground::slip_params`), written out for the
/// unit tests, which build without the simulator too.
#[cfg(test)]
pub(crate) fn sand_and_cement<T: Real>() -> SlipParams<T> {
    SlipParams {
        loose: TractionCurve { c1: 0.56, c2: 4.0 },
        firm: TractionCurve {
            c1: 0.84,
            c2: 25.168,
        },
        firm_resistance: 0.015,
        max_slip: 0.5,
    }
    .map(crate::real::c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(feature = "sim")]
    #[test]
    fn the_written_out_sand_and_cement_curves_are_the_simulators() {
        assert_eq!(sand_and_cement::<f64>(), crate::sim::ground::slip_params());
    }

    #[test]
    fn a_larger_torque_difference_asks_for_a_larger_speed_difference() {
        let m = SlipModel::new(
            sand_and_cement::<f64>(),
            &Wheel {
                radius: 0.05,
                gear_ratio: 10.0,
                normal_load: 13.0,
            },
        )
        .unwrap();
        // at no difference the heavier wheel is still taken to be on loose ground at f_firm
        // (the drive uses the model only outside the dead band)
        let p = sand_and_cement::<f64>();
        let zero = 60.0 * (p.loose.slip_for(0.015, 0.5) - m.firm_slip) / (1.0 - m.firm_slip);
        approx::assert_relative_eq!(m.speed_difference(0.0, 60.0), zero, max_relative = 1e-12);
        assert!(zero < 0.5, "{zero}");
        let a = m.speed_difference(0.01, 60.0);
        let b = m.speed_difference(0.02, 60.0);
        assert!(0.0 < a && a < b, "{a} {b}");
        assert_eq!(m.speed_difference(-0.01, 60.0), a);
        // proportional to the speed
        approx::assert_relative_eq!(
            m.speed_difference(0.01, 30.0),
            a / 2.0,
            max_relative = 1e-12
        );
        // beyond the curve's peak: capped
        let capped = m.speed_difference(1.0, 60.0);
        approx::assert_relative_eq!(
            capped,
            60.0 * (0.5 - m.firm_slip) / (1.0 - m.firm_slip),
            max_relative = 1e-12
        );
    }

    #[test]
    fn bad_curves_are_named() {
        let mut p = sand_and_cement::<f64>();
        p.loose.c2 = 0.0;
        assert_eq!(p.validate(), Err(Error::NonPositive { name: "c2" }));
        let mut p = sand_and_cement::<f64>();
        p.max_slip = 1.0;
        assert!(matches!(
            p.validate(),
            Err(Error::OutOfRange {
                name: "max_slip",
                ..
            })
        ));
    }
}
