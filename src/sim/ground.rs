//! Surfaces: the wheel–ground contact's traction curve and rolling resistance.
//!
//! ```text
//! slip ratio     s = (r ω_w − v_c) / max(|r ω_w|, |v_c|, v_ε)        (−1 … 1; > 0 driving)
//! traction       μ(s) = sgn(s)·[c1 (1 − e^(−c2 |s|)) − c3 |s|]        (Burckhardt)
//!                F = μ(s)·N                                           (N, at the contact)
//! resistance     R = f·N·sgn_ε(v_c)                                   (N, opposes motion)
//! ```
//!
//! Where the resistance acts decides whether the robot turns: on deformable ground the
//! compaction resistance acts at the contact, on the body, so the wheel has to *produce* a
//! traction F = R to keep rolling, and producing traction on loose ground takes slip. The
//! slipping wheel's contact moves slower than its rim, and the robot turns toward the sand.
//! The motor feels the traction as its load, `T_load = r·F / n` at the shaft.
//!
//! Presets (sources, and what they rest on; [`Ground::GRASS`], the medium ground, is
//! documented at its constant):
//! - cement: Burckhardt's dry-concrete coefficients (c1 = 1.1973, c2 = 25.168, c3 = 0.5373;
//!   Burckhardt, *Fahrwerktechnik: Radschlupf-Regelsysteme*, 1993, as tabulated by Kiencke &
//!   Nielsen, *Automotive Control Systems*) scaled by 0.7 for a small rubber wheel
//!   (c1 = 0.84, c3 = 0.376); rolling resistance f = 0.015 (engineering tables for rubber on
//!   concrete give 0.01–0.02).
//! - sand: c1 = 0.56 is the Mohr–Coulomb limit tan φ + A·c/N of dry sand (φ = 28°,
//!   c = 1.04 kPa; Wong, *Theory of Ground Vehicles*) for a small wheel's contact patch;
//!   c2 = 4.0 and c3 = 0 are the project's design values, with which pulling f = 0.25 takes
//!   14.8 % slip. f = 0.25 is the engineering-table value for loose sand (0.15–0.30), and
//!   Bekker's compaction resistance of a rigid wheel supports it. With Wong's constants for
//!   dry sand (Land Locomotion Lab., in Wong's table of Bekker terrain values, Table 2.3 of
//!   the 4th edition: n = 1.1, k_c = 0.99 kN/m^(n+1), k_φ = 1528.43 kN/m^(n+2)), the
//!   pressure–sinkage law p = (k_c/b + k_φ) z^n and Wong's rigid-wheel closed forms
//!
//!   ```text
//!   sinkage      z0  = [3W / ((3 − n)(k_c + b k_φ) √D)]^(2/(2n+1))
//!   compaction   R_c = b (k_c/b + k_φ) z0^(n+1)/(n+1) = (k_c + b k_φ) z0^(n+1)/(n+1)
//!                    = (3W/√D)^((2n+2)/(2n+1))
//!                      / ((3 − n)^((2n+2)/(2n+1)) (n+1) (k_c + b k_φ)^(1/(2n+1)))
//!   coefficient  f   = R_c / W
//!   ```
//!
//!   give, for the platform's W = 13.24 N per driven wheel and D = 0.1 m:
//!
//!   ```text
//!   width b    sinkage z0    R_c       f
//!   20 mm      21.2 mm       4.58 N    0.346
//!   35 mm      15.1 mm       3.86 N    0.292
//!   50 mm      12.1 mm       3.46 N    0.261
//!   ```
//!
//!   so f ≈ 0.26–0.35 for wheels 50–20 mm wide; the preset's f = 0.25 lies just below that
//!   range, and both lie inside [0.2, 0.4] (`tests/bekker.rs` checks these numbers). Mind the
//!   width: the load is W = b ∫ p dx over the contact, so the sinkage formula holds the law
//!   times b, k_c + b k_φ. Putting k_c/b + k_φ there drops that factor b, sinks the wheel only
//!   1.8 mm and gives a spurious f ≈ 0.002–0.004. Take the result as an order of magnitude,
//!   not a prediction: Bekker's wheel formulas are for large wheels (Wong: diameters above
//!   50 cm, and moderate sinkage, z0 ≤ D/6), while this 10 cm wheel sinks 12–21 % of its
//!   diameter (24–42 % of its radius); slip sinkage and bulldozing, left out, would add to
//!   R_c. What it settles is that sand's f is tenths, not thousandths. A Janosi–Hanamoto
//!   shear curve with K ≈ 7.5 mm over the 33–41 mm contact (initial slope l/(2K) ≈ 2.2–2.7)
//!   would be softer than c2 = 4 (more slip for the same pull). Both numbers move the drift,
//!   not the method; the sweep of the `sand_cement` example varies the conditions.

use crate::drive::slip::{SlipParams, TractionCurve};
use crate::error::{Error, non_negative};
use crate::friction::SmoothSign;
use crate::real::{Real, c};

/// One surface's contact parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Ground {
    /// A short name for reports.
    pub name: &'static str,
    /// Burckhardt c1 (peak level).
    pub c1: f64,
    /// Burckhardt c2 (initial stiffness), 1.
    pub c2: f64,
    /// Burckhardt c3 (decline after the peak).
    pub c3: f64,
    /// Rolling-resistance coefficient f.
    pub rolling_resistance: f64,
}

impl Ground {
    /// Cement (see the [module docs](self) for the source).
    pub const CEMENT: Ground = Ground {
        name: "cement",
        c1: 0.84,
        c2: 25.168,
        c3: 0.376,
        rolling_resistance: 0.015,
    };

    /// Dry sand (see the [module docs](self) for the source).
    pub const SAND: Ground = Ground {
        name: "sand",
        c1: 0.56,
        c2: 4.0,
        c3: 0.0,
        rolling_resistance: 0.25,
    };

    /// Short grass or loose gravel, the medium ground between cement and sand: rolling
    /// resistance f = 0.075, the middle of the engineering tables' 0.05–0.1 for short grass
    /// and loose gravel; a traction curve between the two presets' (c1 = 0.65, c2 = 10,
    /// c3 = 0.1: the project's design values, softer than the cement, stiffer than the sand).
    ///
    /// ```
    /// use terrain_observer::sim::Ground;
    /// assert!(Ground::GRASS.validate().is_ok());
    /// let s = Ground::GRASS.slip_for(0.075).unwrap();
    /// // it pulls its own resistance with less slip than sand needs for its own
    /// assert!(s < Ground::SAND.slip_for(0.25).unwrap());
    /// approx::assert_relative_eq!(Ground::GRASS.traction(s), 0.075, max_relative = 1e-9);
    /// ```
    pub const GRASS: Ground = Ground {
        name: "grass",
        c1: 0.65,
        c2: 10.0,
        c3: 0.1,
        rolling_resistance: 0.075,
    };

    /// Checks every coefficient.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::Negative`] naming `"c1"`, `"c2"`, `"c3"` or
    /// `"rolling_resistance"`.
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::sim::Ground;
    /// assert!(Ground::SAND.validate().is_ok());
    /// let bad = Ground { c2: -1.0, ..Ground::SAND };
    /// assert_eq!(bad.validate(), Err(Error::Negative { name: "c2" }));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        non_negative(self.c1, "c1")?;
        non_negative(self.c2, "c2")?;
        non_negative(self.c3, "c3")?;
        non_negative(self.rolling_resistance, "rolling_resistance")?;
        Ok(())
    }

    /// The traction coefficient μ(s).
    ///
    /// ```
    /// use terrain_observer::sim::Ground;
    /// assert_eq!(Ground::SAND.traction(0.0), 0.0);
    /// // on sand the wheel needs 14.8 % slip to pull its own rolling resistance (μ = f = 0.25)
    /// let s = Ground::SAND.slip_for(0.25).unwrap();
    /// approx::assert_relative_eq!(s, -(1.0 - 0.25_f64 / 0.56).ln() / 4.0, max_relative = 1e-9);
    /// approx::assert_relative_eq!(Ground::SAND.traction(s), 0.25, max_relative = 1e-9);
    /// ```
    #[inline]
    pub fn traction(&self, slip: f64) -> f64 {
        self.traction_and_stiffness(slip).0
    }

    /// μ(s) and its slope dμ/ds = c1 c2 e^(−c2 |s|) − c3 (even in s; negative past the peak),
    /// from one exponential.
    ///
    /// ```
    /// use terrain_observer::sim::Ground;
    /// let (mu, slope) = Ground::CEMENT.traction_and_stiffness(0.0);
    /// assert_eq!(mu, 0.0);
    /// approx::assert_relative_eq!(slope, 0.84 * 25.168 - 0.376, max_relative = 1e-12);
    /// ```
    #[inline]
    pub fn traction_and_stiffness(&self, slip: f64) -> (f64, f64) {
        self.force_and_stiffness(slip, 1.0)
    }

    /// The traction force F = μ(s)·N (N) under normal load `normal` (N) and its slope
    /// dF/ds = N·dμ/ds (N), with N folded into the constants (N·c1, N·c3) so that the
    /// exponential is followed by one multiply and two subtractions.
    ///
    /// ```
    /// use terrain_observer::sim::Ground;
    /// let (f, slope) = Ground::SAND.force_and_stiffness(0.1, 13.0);
    /// approx::assert_relative_eq!(f, 13.0 * Ground::SAND.traction(0.1), max_relative = 1e-15);
    /// approx::assert_relative_eq!(slope, 13.0 * 0.56 * 4.0 * (-0.4_f64).exp(), max_relative = 1e-15);
    /// ```
    #[inline]
    pub fn force_and_stiffness(&self, slip: f64, normal: f64) -> (f64, f64) {
        let a = slip.abs();
        let e = (-self.c2 * a).exp();
        let (c1n, c3n) = (self.c1 * normal, self.c3 * normal);
        let f = (1.0 - e) * c1n - c3n * a;
        let slope = (c1n * self.c2) * e - c3n;
        (if slip >= 0.0 { f } else { -f }, slope)
    }

    /// The smallest slip in [0, 1] with μ(s) = `mu`, or `None` if the surface cannot give it
    /// (bisection; for reports and tuning).
    pub fn slip_for(&self, mu: f64) -> Option<f64> {
        let (mut lo, mut hi) = (0.0, 1.0);
        // the peak of μ: s* = ln(c1 c2 / c3) / c2 when c3 > 0, else 1
        if self.c3 > 0.0 && self.c1 * self.c2 > self.c3 {
            hi = ((self.c1 * self.c2 / self.c3).ln() / self.c2).min(1.0);
        }
        if self.traction(hi) < mu {
            return None;
        }
        for _ in 0..200 {
            let mid = 0.5 * (lo + hi);
            if self.traction(mid) < mu {
                lo = mid
            } else {
                hi = mid
            }
        }
        Some(0.5 * (lo + hi))
    }

    /// The rolling resistance f·N·sgn_ε(v_c) (N) for normal load `normal` (N) at contact
    /// speed `v_contact` (m/s), with the smooth sign `sign` of half-width v_ε (m/s).
    ///
    /// ```
    /// use terrain_observer::SmoothSign;
    /// use terrain_observer::sim::Ground;
    /// let sign = SmoothSign::new(0.02);
    /// assert_eq!(Ground::SAND.resistance(13.0, 0.3, &sign), 0.25 * 13.0);
    /// assert_eq!(Ground::SAND.resistance(13.0, 0.01, &sign), 0.25 * 13.0 * 0.5);
    /// ```
    #[inline(always)]
    pub fn resistance(&self, normal: f64, v_contact: f64, sign: &SmoothSign<f64>) -> f64 {
        self.rolling_resistance * normal * sign.at(v_contact)
    }
}

/// The slip ratio `s = (u − v)/max(|u|, |v|, v_ε)` of a rim speed `u` over a contact speed `v`
/// (both m/s).
///
/// ```
/// use terrain_observer::sim::slip_ratio;
/// approx::assert_relative_eq!(slip_ratio(1.0, 0.9, 0.02), 0.1, max_relative = 1e-12);
/// approx::assert_relative_eq!(slip_ratio(0.9, 1.0, 0.02), -0.1, max_relative = 1e-12);
/// assert_eq!(slip_ratio(0.0, 0.0, 0.02), 0.0);
/// assert_eq!(slip_ratio(0.01, 0.0, 0.02), 0.5); // v_ε keeps it finite near standstill
/// ```
#[inline]
pub fn slip_ratio(rim: f64, contact: f64, v_eps: f64) -> f64 {
    (rim - contact) / rim.abs().max(contact.abs()).max(v_eps)
}

/// The robust mode's slip model for the simulated robot
/// ([`DriveParams::robust`](crate::DriveParams::robust)'s `slip`): the loose curve is
/// [`Ground::SAND`]'s (c1 0.56, c2 4), the firm curve [`Ground::CEMENT`]'s without its decline
/// c3 (c1 0.84, c2 25.168), f_firm = the cement's rolling resistance 0.015, slips up to 0.5.
///
/// ```text
/// loose = (c1, c2) of SAND,  firm = (c1, c2) of CEMENT,  f_firm = f of CEMENT,  s_max = 0.5
/// ```
///
/// ```
/// use terrain_observer::sim::ground::slip_params;
/// let p = slip_params::<f64>();
/// // the sand at its resistance f = 0.25 slips 14.8 %
/// approx::assert_relative_eq!(p.loose.slip_for(0.25, p.max_slip), 0.1478, max_relative = 1e-3);
/// ```
pub fn slip_params<T: Real>() -> SlipParams<T> {
    let curve = |g: &Ground| TractionCurve {
        c1: c(g.c1),
        c2: c(g.c2),
    };
    SlipParams {
        loose: curve(&Ground::SAND),
        firm: curve(&Ground::CEMENT),
        firm_resistance: c(Ground::CEMENT.rolling_resistance),
        max_slip: c(0.5),
    }
}

/// [`slip_params`] with a loose curve for a sand that is not known, only its
/// range: c1 0.56, c2 6, the curve whose slip at each resistance is the harmonic mean of
/// the slips of the stiffest and the softest sand of the range c1 0.4–0.7, c2 2–8:
///
/// ```text
/// a correction that assumes the slip ŝ where the sand slips s leaves |1 − ŝ/s| of the drift
/// stiffest sand (s_min: c1 0.7, c2 8):  ŝ/s_min − 1    (over-corrects; > 1: worse than none)
/// softest sand  (s_max: c1 0.4, c2 2):  1 − ŝ/s_max    (under-corrects; never worse than none)
/// equal at      ŝ = 2 / (1/s_min + 1/s_max)           (the worst case of either is then the least)
/// f = 0.25:     s_min 0.055, s_max 0.49  ⇒  ŝ 0.099, at most 0.80 of the drift left
///               (the sand's curve assumes 0.148: 1.68 of the drift left on the stiffest)
/// ```
///
/// c1 0.56 and c2 6 give that slip within 3 % for f from 0.15 to 0.35 (at f = 0.35 the
/// softest sand's slip is taken as 1). Against [`slip_params`] it trades the cases whose sand
/// is [`Ground::SAND`] (it under-corrects them by a third) for the stiffer sands, which the
/// sand's curve over-corrects by more than the drift it cancels.
///
/// ```
/// use terrain_observer::sim::ground::{cautious_slip_params, slip_params};
/// let p = cautious_slip_params::<f64>();
/// approx::assert_relative_eq!(p.loose.slip_for(0.25, p.max_slip), 0.0986, max_relative = 1e-3);
/// assert_eq!(p.firm, slip_params::<f64>().firm);
/// ```
pub fn cautious_slip_params<T: Real>() -> SlipParams<T> {
    SlipParams {
        loose: TractionCurve {
            c1: c(0.56),
            c2: c(6.0),
        },
        ..slip_params()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_cautious_curve_slips_the_harmonic_mean_of_the_ranges_extremes() {
        let cautious = cautious_slip_params::<f64>().loose;
        let (stiffest, softest) = (
            TractionCurve { c1: 0.7, c2: 8.0 },
            TractionCurve { c1: 0.4, c2: 2.0 },
        );
        for f in [0.15, 0.2, 0.25, 0.3, 0.35] {
            let (lo, hi) = (stiffest.slip_for(f, 1.0), softest.slip_for(f, 1.0));
            let harmonic = 2.0 / (1.0 / lo + 1.0 / hi);
            let s = cautious.slip_for(f, 1.0);
            approx::assert_relative_eq!(s, harmonic, max_relative = 0.03);
            // the worst over- and under-correction leave the same share of the drift, under 1
            let (over, under) = (s / lo - 1.0, 1.0 - s / hi);
            assert!(over < 1.0 && under < 1.0, "f {f}: {over} {under}");
            // the preset over-corrects the stiffest sand by more than the drift it cancels
            let preset = slip_params::<f64>().loose.slip_for(f, 1.0);
            assert!(preset / lo - 1.0 > 1.0, "f {f}");
        }
    }

    #[test]
    fn traction_is_odd_and_saturates_at_c1() {
        for g in [Ground::CEMENT, Ground::SAND] {
            assert_eq!(g.traction(0.2), -g.traction(-0.2));
            assert!(g.traction(1.0) <= g.c1);
        }
        // cement peaks at s* = ln(c1 c2 / c3)/c2 = 0.160 with μ = 0.765
        let s_peak = (0.84_f64 * 25.168 / 0.376).ln() / 25.168;
        assert!((s_peak - 0.160).abs() < 1e-3);
        assert!((Ground::CEMENT.traction(s_peak) - 0.765).abs() < 1e-3);
        assert!(Ground::CEMENT.traction(s_peak + 0.05) < Ground::CEMENT.traction(s_peak));
    }

    #[test]
    fn cement_needs_far_less_slip_than_sand_for_its_own_resistance() {
        let sc = Ground::CEMENT
            .slip_for(Ground::CEMENT.rolling_resistance)
            .unwrap();
        let ss = Ground::SAND
            .slip_for(Ground::SAND.rolling_resistance)
            .unwrap();
        assert!(sc < 1e-3, "{sc}");
        assert!(ss > 0.14 && ss < 0.16, "{ss}");
        assert_eq!(Ground::SAND.slip_for(0.6), None);
    }
}
