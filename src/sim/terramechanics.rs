//! A Bekker–Wong ground model: a rigid wheel on deformable soil, beside the Burckhardt curves
//! of [`ground`](super::ground).
//!
//! ```text
//! pressure–sinkage   p = (k_c/b + k_φ)·z^n                            (Pa; Bekker)
//! modulus            k = k_c + b·k_φ                                  (N/m^(n+1))
//! static sinkage     z0 = [3W / ((3 − n)·k·√D)]^(2/(2n+1))            (m; Wong, rigid wheel)
//! compaction         R_c = k·z0^(n+1)/(n+1)                           (N; Bekker)
//!                        = (3W/√D)^((2n+2)/(2n+1))
//!                          / ((3 − n)^((2n+2)/(2n+1))·(n+1)·k^(1/(2n+1)))
//! slip sinkage       z(s) = z0·(1 + k_s·|s|)           (k_s = 0, the default: z = z0)
//! contact            l = √(D·z),  A = b·l                             (m, m²)
//! shear              τ(j) = (c + p·tan φ)·(1 − e^(−j/K))              (Pa; Janosi–Hanamoto)
//! thrust             H(s) = sgn(s)·(A·c + W·tan φ)·[1 − K/(|s| l)·(1 − e^(−|s| l/K))]   (N)
//! longitudinal       F_x(s) = H(s) − R_c(z(s))                        (N, forward travel)
//! coefficients       μ(s) = H(s)/W,   f = R_c/W
//! ```
//!
//! Symbols and units (SI throughout): W the wheel's normal load (N), D its diameter (m), b its
//! width (m); n the sinkage exponent (1), k_c (N/m^(n+1)) and k_φ (N/m^(n+2)) Bekker's
//! moduli of cohesion and friction, c the cohesion (Pa), φ the angle of internal friction
//! (rad), K the shear deformation modulus (m), k_s the slip-sinkage coefficient (1). Slip
//! follows [`slip_ratio`](super::slip_ratio): s = (r ω − v)/max(|r ω|, |v|) in [−1, 1],
//! positive when driving; the thrust H is odd in s and points along the travel when s > 0.
//! The compaction resistance opposes the travel whatever the slip, so F_x is written for
//! forward travel (v > 0); for backward travel every force changes sign.
//!
//! The sinkage and compaction resistance are Bekker's rigid-wheel closed forms as given by
//! Wong (*Theory of Ground Vehicles*, chapter 2, the motion resistance of a rigid wheel): the
//! load W = b·∫p dx over the front half of the contact, with the rim approximated by
//! x² = D·(z0 − z), gives the sinkage; R_c = b·∫₀^z0 p dz is the work of making the rut per
//! unit distance. The two forms of R_c are one formula. The modulus k = k_c + b·k_φ (not
//! k_c/b + k_φ) carries the width of the load integral.
//!
//! The thrust uses Janosi and Hanamoto's shear–displacement law (Janosi & Hanamoto, 1961,
//! *The analytical determination of drawbar pull as a function of slip for tracked vehicles
//! in deformable soils*) over a flat contact patch of length l with the shear displacement
//! growing as j(x) = |s|·x from the front (Wong's form for a uniform normal pressure). It was
//! chosen over Wong and Reece's integral of the stresses round the rim because it is a closed
//! form of the same terrain values (the integral needs the position of the maximum stress,
//! two more empirical constants outside the table), it is exactly monotonic and bounded by
//! the Mohr–Coulomb limit A·c + W·tan φ, and its contact length is the one the sinkage closed
//! form assumes (l = √(D·z0), the parabolic rim). Its initial slope is dH/ds = H_max·l/(2K).
//!
//! Validity: Wong reports Bekker's wheel formulas as reasonable for diameters above 50 cm and
//! moderate sinkage (z0 ≤ D/6) ([`BekkerWong::is_within_bekker_validity`]); for smaller wheels
//! take the numbers as orders of magnitude. Slip sinkage and bulldozing are not in the closed
//! forms; the linear slip-sinkage term is an optional empirical correction (it sinks the
//! wheel deeper than vertical equilibrium would, as a slipping wheel digs in). Against the
//! load integral under the true circular rim the closed-form sinkage is 0.4–2.7 % short for
//! dry sand and 4.6–5.4 % short for the sandy loam, on large and small wheels alike
//! (`tests/bekker_wong.rs`).
//!
//! Beside [`Ground::SAND`] (c1 = 0.56, c2 = 4, f = 0.25, pulling its own resistance at
//! 14.8 % slip), the platform's wheel (D = 0.1 m, W = 13.24 N, outside Bekker's validity)
//! gives, as `cargo test --all-features --test bekker_wong -- --nocapture` prints:
//!
//! ```text
//! soil        b (mm)  z0 (mm)  R_c (N)  f      c1 = H_max/W  c2 = l0/2K  self-propelled slip
//! dry sand    20      21.17    4.580    0.346  0.604         0.920       none
//! dry sand    35      15.05    3.861    0.292  0.638         0.776       0.887
//! dry sand    50      12.08    3.460    0.261  0.668         0.695       0.784
//! sandy loam  20       4.52    2.160    0.163  0.610         0.532       0.620
//! sandy loam  35       2.99    1.758    0.133  0.633         0.433       0.567
//! sandy loam  50       2.28    1.533    0.116  0.652         0.377       0.536
//! ```
//!
//! Sand's f agrees with the preset (tenths); its shear curve does not: over a 35–46 mm
//! contact a K of 25 mm develops little shear, so the wheel needs most of its slip to pull
//! its own resistance. The shear modulus decides it: for dry sand at b = 35 mm the
//! self-propelled slip is 0.177, 0.266, 0.355 and 0.887 for K = 5, 7.5, 10 and 25 mm (c2 =
//! 3.88, 2.59, 1.94, 0.78); the preset's c2 = 4 corresponds to K ≈ 5 mm, a compact sand.
//!
//! Terrain values ([`SoilParams::DRY_SAND`], [`SoilParams::SANDY_LOAM`]): Wong's table of
//! Bekker terrain values (Table 2.3 of the 4th edition), rows "dry sand (Land Locomotion
//! Lab.)" and "sandy loam (Land Locomotion Lab.), 15 % moisture". The table gives no K; the
//! presets take Wong's typical shear moduli (about 2.5 cm for loose sand, 1 cm for compact
//! sand, 0.6 cm for compact clay).
//!
//! ```
//! use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
//! // a large agricultural wheel on dry sand: D = 1 m, b = 0.3 m, W = 10 kN
//! let wheel = RigidWheel { diameter: 1.0, width: 0.3, load: 10e3 };
//! let m = BekkerWong::new(SoilParams::DRY_SAND, wheel)?;
//! assert!((m.sinkage() - 0.1216).abs() < 1e-4); // m
//! assert!((m.compaction_resistance() - 2622.2).abs() < 0.1); // N, f = 0.262
//! assert!(m.is_within_bekker_validity());
//! let at20 = m.forces(0.2)?;
//! assert!(at20.thrust > 0.0 && at20.thrust < m.max_thrust());
//! # Ok::<(), terrain_observer::Error>(())
//! ```

use super::ground::Ground;
use crate::error::{Error, non_negative, positive, within};

/// Shear-factor argument below which the series is used (cancellation in 1 − (1 − e^(−x))/x).
const SERIES_BELOW: f64 = 1e-3;

/// The terrain values of one soil (SI units), for Bekker's pressure–sinkage law and the
/// Janosi–Hanamoto shear law.
///
/// ```text
/// p = (k_c/b + k_φ)·z^n                 (Pa; b width, m; z sinkage, m)
/// τ = (c + p·tan φ)·(1 − e^(−j/K))      (Pa; j shear displacement, m)
/// z(s) = z0·(1 + k_s·|s|)               (slip sinkage; k_s = 0 turns it off)
/// ```
///
/// ```
/// use terrain_observer::sim::SoilParams;
/// let s = SoilParams::DRY_SAND;
/// assert_eq!(s.n, 1.1);
/// assert_eq!(s.k_phi, 1528.43e3);
/// assert!((s.friction_angle.to_degrees() - 28.0).abs() < 1e-12);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SoilParams {
    /// A short name for reports.
    pub name: &'static str,
    /// Sinkage exponent n (1), in (0, 3) for the rigid-wheel closed forms.
    pub n: f64,
    /// Cohesive modulus k_c, N/m^(n+1).
    pub k_c: f64,
    /// Frictional modulus k_φ, N/m^(n+2).
    pub k_phi: f64,
    /// Cohesion c, Pa.
    pub cohesion: f64,
    /// Angle of internal friction φ, rad, in [0, π/2).
    pub friction_angle: f64,
    /// Shear deformation modulus K (Janosi–Hanamoto), m.
    pub shear_modulus: f64,
    /// Slip-sinkage coefficient k_s (1): z = z0·(1 + k_s·|s|); 0 turns slip sinkage off.
    pub slip_sinkage: f64,
}

impl SoilParams {
    /// Dry sand (Land Locomotion Lab.), Wong's table of terrain values: n = 1.1,
    /// k_c = 0.99 kN/m^(n+1), k_φ = 1528.43 kN/m^(n+2), c = 1.04 kPa, φ = 28°; K = 25 mm
    /// (Wong's typical value for loose sand); no slip sinkage.
    ///
    /// ```text
    /// n = 1.1, k_c = 990 N/m^2.1, k_φ = 1.52843e6 N/m^3.1, c = 1040 Pa, φ = 28°, K = 0.025 m
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::SoilParams;
    /// assert_eq!(SoilParams::DRY_SAND.cohesion, 1040.0);
    /// assert_eq!(SoilParams::DRY_SAND.shear_modulus, 0.025);
    /// ```
    pub const DRY_SAND: SoilParams = SoilParams {
        name: "dry sand",
        n: 1.1,
        k_c: 0.99e3,
        k_phi: 1528.43e3,
        cohesion: 1.04e3,
        friction_angle: 28.0 * core::f64::consts::PI / 180.0,
        shear_modulus: 0.025,
        slip_sinkage: 0.0,
    };

    /// Sandy loam (Land Locomotion Lab., 15 % moisture), Wong's table of terrain values:
    /// n = 0.7, k_c = 5.27 kN/m^(n+1), k_φ = 1515.04 kN/m^(n+2), c = 1.72 kPa, φ = 29°;
    /// K = 20 mm (a choice between Wong's 1 cm for compact and 2.5 cm for loose sandy soil;
    /// the table gives none); no slip sinkage.
    ///
    /// ```text
    /// n = 0.7, k_c = 5270 N/m^1.7, k_φ = 1.51504e6 N/m^2.7, c = 1720 Pa, φ = 29°, K = 0.02 m
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::SoilParams;
    /// assert_eq!(SoilParams::SANDY_LOAM.n, 0.7);
    /// assert!(SoilParams::SANDY_LOAM.validate().is_ok());
    /// ```
    pub const SANDY_LOAM: SoilParams = SoilParams {
        name: "sandy loam",
        n: 0.7,
        k_c: 5.27e3,
        k_phi: 1515.04e3,
        cohesion: 1.72e3,
        friction_angle: 29.0 * core::f64::consts::PI / 180.0,
        shear_modulus: 0.020,
        slip_sinkage: 0.0,
    };

    /// Checks every terrain value.
    ///
    /// ```text
    /// 0 < n < 3,  k_c ≥ 0,  k_φ > 0,  c ≥ 0,  0 ≤ φ < π/2,  K > 0,  k_s ≥ 0
    /// ```
    ///
    /// # Errors
    /// [`Error::NonFinite`], [`Error::NonPositive`], [`Error::Negative`] or
    /// [`Error::OutOfRange`] naming `"n"`, `"k_c"`, `"k_phi"`, `"cohesion"`,
    /// `"friction_angle"`, `"shear_modulus"` or `"slip_sinkage"`.
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::sim::SoilParams;
    /// assert!(SoilParams::DRY_SAND.validate().is_ok());
    /// let bad = SoilParams { n: 3.0, ..SoilParams::DRY_SAND };
    /// assert_eq!(bad.validate(), Err(Error::OutOfRange { name: "n", expected: "in (0, 3)" }));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        let n = positive(self.n, "n")?;
        if n >= 3.0 {
            return Err(Error::OutOfRange {
                name: "n",
                expected: "in (0, 3)",
            });
        }
        non_negative(self.k_c, "k_c")?;
        positive(self.k_phi, "k_phi")?;
        non_negative(self.cohesion, "cohesion")?;
        let phi = within(
            self.friction_angle,
            0.0,
            core::f64::consts::FRAC_PI_2,
            "friction_angle",
            "in [0, π/2)",
        )?;
        if phi >= core::f64::consts::FRAC_PI_2 {
            return Err(Error::OutOfRange {
                name: "friction_angle",
                expected: "in [0, π/2)",
            });
        }
        positive(self.shear_modulus, "shear_modulus")?;
        non_negative(self.slip_sinkage, "slip_sinkage")?;
        Ok(())
    }

    /// Bekker's pressure under a plate of width `width` (m) sunk `sinkage` (m), Pa.
    ///
    /// ```text
    /// p = (k_c/b + k_φ)·z^n
    /// ```
    ///
    /// # Errors
    /// The soil's [`validate`](Self::validate) errors; [`Error::NonPositive`] naming
    /// `"width"`, or [`Error::Negative`] naming `"sinkage"`.
    ///
    /// ```
    /// use terrain_observer::sim::SoilParams;
    /// // dry sand under a 0.3 m plate sunk 10 cm: (3300 + 1528430)·0.1^1.1 = 121.6 kPa
    /// let p = SoilParams::DRY_SAND.pressure(0.3, 0.1)?;
    /// assert!((p - 121.65e3).abs() < 0.1e3);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn pressure(&self, width: f64, sinkage: f64) -> Result<f64, Error> {
        self.validate()?;
        let b = positive(width, "width")?;
        let z = non_negative(sinkage, "sinkage")?;
        Ok((self.k_c / b + self.k_phi) * z.powf(self.n))
    }

    /// Janosi and Hanamoto's shear stress at normal pressure `pressure` (Pa) after a shear
    /// displacement `displacement` (m, signed), Pa; odd in the displacement.
    ///
    /// ```text
    /// τ = sgn(j)·(c + p·tan φ)·(1 − e^(−|j|/K))
    /// ```
    ///
    /// # Errors
    /// The soil's [`validate`](Self::validate) errors; [`Error::Negative`] naming
    /// `"pressure"`, or [`Error::NonFinite`] naming `"displacement"`.
    ///
    /// ```
    /// use terrain_observer::sim::SoilParams;
    /// let s = SoilParams::DRY_SAND;
    /// let tau_max = s.cohesion + 50e3 * s.friction_angle.tan();
    /// // after one shear modulus of displacement the soil gives 1 − 1/e of its strength
    /// let tau = s.shear_stress(50e3, s.shear_modulus)?;
    /// assert!((tau / tau_max - (1.0 - (-1.0_f64).exp())).abs() < 1e-12);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn shear_stress(&self, pressure: f64, displacement: f64) -> Result<f64, Error> {
        self.validate()?;
        let p = non_negative(pressure, "pressure")?;
        let j = crate::error::finite(displacement, "displacement")?;
        let tau = (self.cohesion + p * self.friction_angle.tan())
            * -(-j.abs() / self.shear_modulus).exp_m1();
        Ok(if j < 0.0 { -tau } else { tau })
    }
}

/// A rigid wheel: its diameter, width and normal load (SI units).
///
/// ```text
/// D (m), b (m), W (N, the share of the weight on this wheel)
/// ```
///
/// ```
/// use terrain_observer::sim::RigidWheel;
/// let w = RigidWheel { diameter: 0.1, width: 0.035, load: 13.24 };
/// assert!(w.validate().is_ok());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RigidWheel {
    /// Diameter D, m.
    pub diameter: f64,
    /// Width b, m.
    pub width: f64,
    /// Normal load W, N.
    pub load: f64,
}

impl RigidWheel {
    /// Checks that D, b and W are finite and positive.
    ///
    /// ```text
    /// D > 0,  b > 0,  W > 0
    /// ```
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming `"diameter"`, `"width"` or
    /// `"load"`.
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::sim::RigidWheel;
    /// let w = RigidWheel { diameter: 1.0, width: 0.0, load: 1e4 };
    /// assert_eq!(w.validate(), Err(Error::NonPositive { name: "width" }));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.diameter, "diameter")?;
        positive(self.width, "width")?;
        positive(self.load, "load")?;
        Ok(())
    }
}

/// A rigid wheel on a soil: the static terms precomputed, the slip-dependent ones by
/// [`forces`](Self::forces).
///
/// ```text
/// k = k_c + b k_φ,  z0 = [3W / ((3 − n) k √D)]^(2/(2n+1)),  l0 = √(D z0)
/// R_c0 = k z0^(n+1)/(n+1),  H_max0 = b l0 c + W tan φ
/// ```
///
/// ```
/// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
/// let wheel = RigidWheel { diameter: 1.0, width: 0.3, load: 10e3 };
/// let m = BekkerWong::new(SoilParams::SANDY_LOAM, wheel)?;
/// assert!((m.sinkage() - 0.05137).abs() < 1e-5);
/// assert!((m.resistance_coefficient() - 0.1739).abs() < 1e-4);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BekkerWong {
    soil: SoilParams,
    wheel: RigidWheel,
    modulus: f64,
    sinkage: f64,
    contact_length: f64,
    compaction_resistance: f64,
    max_thrust: f64,
}

/// The forces on the wheel at one slip, with the intermediate terms.
///
/// ```text
/// z = z0 (1 + k_s |s|),  l = √(D z),  j_max = |s| l,  H_max = b l c + W tan φ
/// H = sgn(s) H_max [1 − K/j_max (1 − e^(−j_max/K))],  R_c = k z^(n+1)/(n+1),  F_x = H − R_c
/// ```
///
/// ```
/// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
/// let wheel = RigidWheel { diameter: 1.0, width: 0.3, load: 10e3 };
/// let m = BekkerWong::new(SoilParams::DRY_SAND, wheel)?;
/// let f = m.forces(0.5)?;
/// assert_eq!(f.longitudinal, f.thrust - f.compaction_resistance);
/// assert_eq!(f.shear_displacement, 0.5 * f.contact_length);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct WheelForces {
    /// The slip s (1), in [−1, 1], positive when driving.
    pub slip: f64,
    /// The sinkage z at this slip, m (z0 without slip sinkage).
    pub sinkage: f64,
    /// The contact length l = √(D z), m.
    pub contact_length: f64,
    /// The shear displacement at the rear of the contact, j_max = |s|·l, m.
    pub shear_displacement: f64,
    /// The Mohr–Coulomb limit H_max = b·l·c + W·tan φ at this sinkage, N.
    pub max_thrust: f64,
    /// The thrust H (N), odd in the slip.
    pub thrust: f64,
    /// The compaction resistance R_c (N, ≥ 0, opposes the travel).
    pub compaction_resistance: f64,
    /// The longitudinal force F_x = H − R_c for forward travel (drawbar pull), N.
    pub longitudinal: f64,
}

impl BekkerWong {
    /// The model of `wheel` on `soil`, with the static sinkage, contact and compaction
    /// resistance computed once.
    ///
    /// ```text
    /// z0 = [3W / ((3 − n)(k_c + b k_φ) √D)]^(2/(2n+1));  refused if z0 (1 + k_s) ≥ D/2
    /// ```
    ///
    /// # Errors
    /// [`SoilParams::validate`] and [`RigidWheel::validate`] errors; [`Error::OutOfRange`]
    /// naming `"sinkage"` if the wheel would sink to its axle at full slip (the contact
    /// geometry ends there).
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let heavy = RigidWheel { diameter: 0.1, width: 0.02, load: 500.0 };
    /// assert_eq!(
    ///     BekkerWong::new(SoilParams::DRY_SAND, heavy),
    ///     Err(Error::OutOfRange { name: "sinkage", expected: "below the wheel's radius" })
    /// );
    /// ```
    pub fn new(soil: SoilParams, wheel: RigidWheel) -> Result<Self, Error> {
        soil.validate()?;
        wheel.validate()?;
        let (n, d, b, w) = (soil.n, wheel.diameter, wheel.width, wheel.load);
        let modulus = soil.k_c + b * soil.k_phi;
        let sinkage = (3.0 * w / ((3.0 - n) * modulus * d.sqrt())).powf(2.0 / (2.0 * n + 1.0));
        let deepest = sinkage * (1.0 + soil.slip_sinkage);
        if !sinkage.is_finite() || !deepest.is_finite() || deepest >= 0.5 * d {
            return Err(Error::OutOfRange {
                name: "sinkage",
                expected: "below the wheel's radius",
            });
        }
        let contact_length = (d * sinkage).sqrt();
        let compaction_resistance = modulus * sinkage.powf(n + 1.0) / (n + 1.0);
        let max_thrust = b * contact_length * soil.cohesion + w * soil.friction_angle.tan();
        Ok(Self {
            soil,
            wheel,
            modulus,
            sinkage,
            contact_length,
            compaction_resistance,
            max_thrust,
        })
    }

    /// The soil.
    ///
    /// ```text
    /// (the SoilParams given to new)
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let m = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 1.0, width: 0.3, load: 1e4 })?;
    /// assert_eq!(m.soil().n, 1.1);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn soil(&self) -> &SoilParams {
        &self.soil
    }

    /// The wheel.
    ///
    /// ```text
    /// (the RigidWheel given to new)
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let m = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 1.0, width: 0.3, load: 1e4 })?;
    /// assert_eq!(m.wheel().load, 1e4);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn wheel(&self) -> &RigidWheel {
        &self.wheel
    }

    /// The modulus k = k_c + b·k_φ, N/m^(n+1).
    ///
    /// ```text
    /// k = k_c + b k_φ
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let m = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 1.0, width: 0.3, load: 1e4 })?;
    /// assert!((m.modulus() - (990.0 + 0.3 * 1528.43e3)).abs() < 1e-6);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn modulus(&self) -> f64 {
        self.modulus
    }

    /// The static sinkage z0, m (Wong's rigid-wheel closed form).
    ///
    /// ```text
    /// z0 = [3W / ((3 − n)(k_c + b k_φ) √D)]^(2/(2n+1))
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// // the platform's wheel, 50 mm wide, on dry sand sinks 12.1 mm
    /// let m = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 0.1, width: 0.05, load: 13.24 })?;
    /// assert!((m.sinkage() - 12.08e-3).abs() < 0.01e-3);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn sinkage(&self) -> f64 {
        self.sinkage
    }

    /// The static contact length l0 = √(D·z0), m (the rim as a parabola, front half only).
    ///
    /// ```text
    /// l0 = √(D z0)
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let m = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 0.1, width: 0.05, load: 13.24 })?;
    /// assert!((m.contact_length() - (0.1 * m.sinkage()).sqrt()).abs() < 1e-15);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn contact_length(&self) -> f64 {
        self.contact_length
    }

    /// The static compaction resistance R_c = k·z0^(n+1)/(n+1), N (from the sinkage).
    ///
    /// ```text
    /// R_c = (k_c + b k_φ) z0^(n+1)/(n+1)
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let m = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 0.1, width: 0.05, load: 13.24 })?;
    /// assert!((m.compaction_resistance() - 3.46).abs() < 0.01);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn compaction_resistance(&self) -> f64 {
        self.compaction_resistance
    }

    /// The static compaction resistance in Wong's closed form in W and D, N (equal to
    /// [`compaction_resistance`](Self::compaction_resistance) up to rounding; computed afresh).
    ///
    /// ```text
    /// R_c = (3W/√D)^((2n+2)/(2n+1)) / ((3 − n)^((2n+2)/(2n+1)) (n+1) k^(1/(2n+1)))
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let m = BekkerWong::new(SoilParams::SANDY_LOAM, RigidWheel { diameter: 1.0, width: 0.3, load: 1e4 })?;
    /// let (a, b) = (m.compaction_resistance(), m.compaction_resistance_closed_form());
    /// assert!((a - b).abs() < 1e-12 * a);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn compaction_resistance_closed_form(&self) -> f64 {
        let n = self.soil.n;
        let e = (2.0 * n + 2.0) / (2.0 * n + 1.0);
        let load_term = 3.0 * self.wheel.load / self.wheel.diameter.sqrt();
        load_term.powf(e)
            / ((3.0 - n).powf(e) * (n + 1.0) * self.modulus.powf(1.0 / (2.0 * n + 1.0)))
    }

    /// The rolling-resistance coefficient f = R_c/W (1), comparable to
    /// [`Ground::rolling_resistance`].
    ///
    /// ```text
    /// f = R_c / W
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let m = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 0.1, width: 0.02, load: 13.24 })?;
    /// assert!((m.resistance_coefficient() - 0.346).abs() < 1e-3);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn resistance_coefficient(&self) -> f64 {
        self.compaction_resistance / self.wheel.load
    }

    /// The static Mohr–Coulomb limit of the thrust, H_max = A·c + W·tan φ with A = b·l0, N.
    ///
    /// ```text
    /// H_max = b l0 c + W tan φ
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let m = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 1.0, width: 0.3, load: 1e4 })?;
    /// let expected = 0.3 * m.contact_length() * 1040.0 + 1e4 * 28f64.to_radians().tan();
    /// assert!((m.max_thrust() - expected).abs() < 1e-9);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn max_thrust(&self) -> f64 {
        self.max_thrust
    }

    /// Whether the wheel is where Wong reports Bekker's formulas as reasonable: D ≥ 0.5 m
    /// and z0 ≤ D/6.
    ///
    /// ```text
    /// D ≥ 0.5 m  and  z0 ≤ D/6
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let small = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 0.1, width: 0.05, load: 13.24 })?;
    /// assert!(!small.is_within_bekker_validity());
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn is_within_bekker_validity(&self) -> bool {
        self.wheel.diameter >= 0.5 && self.sinkage <= self.wheel.diameter / 6.0
    }

    /// The forces at slip `slip` (in [−1, 1], positive when driving), with the intermediate
    /// terms. No allocation; all inputs but the slip were checked by [`new`](Self::new).
    ///
    /// ```text
    /// z = z0 (1 + k_s |s|),  l = √(D z),  H = sgn(s) (b l c + W tan φ) g(|s| l / K)
    /// g(x) = 1 − (1 − e^(−x))/x  (g(0) = 0, g → 1),  R_c = k z^(n+1)/(n+1),  F_x = H − R_c
    /// ```
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::OutOfRange`] naming `"slip"`.
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let m = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 1.0, width: 0.3, load: 1e4 })?;
    /// let f = m.forces(0.0)?;
    /// assert_eq!(f.thrust, 0.0);
    /// assert_eq!(f.longitudinal, -m.compaction_resistance());
    /// assert_eq!(m.forces(1.5), Err(Error::OutOfRange { name: "slip", expected: "in [-1, 1]" }));
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn forces(&self, slip: f64) -> Result<WheelForces, Error> {
        let s = within(slip, -1.0, 1.0, "slip", "in [-1, 1]")?;
        let a = s.abs();
        let (sinkage, contact_length, compaction_resistance, max_thrust) =
            if self.soil.slip_sinkage == 0.0 {
                (
                    self.sinkage,
                    self.contact_length,
                    self.compaction_resistance,
                    self.max_thrust,
                )
            } else {
                let z = self.sinkage * (1.0 + self.soil.slip_sinkage * a);
                let l = (self.wheel.diameter * z).sqrt();
                let n = self.soil.n;
                (
                    z,
                    l,
                    self.modulus * z.powf(n + 1.0) / (n + 1.0),
                    self.wheel.width * l * self.soil.cohesion
                        + self.wheel.load * self.soil.friction_angle.tan(),
                )
            };
        let shear_displacement = a * contact_length;
        let h = max_thrust * shear_factor(shear_displacement / self.soil.shear_modulus);
        let thrust = if s < 0.0 { -h } else { h };
        Ok(WheelForces {
            slip: s,
            sinkage,
            contact_length,
            shear_displacement,
            max_thrust,
            thrust,
            compaction_resistance,
            longitudinal: thrust - compaction_resistance,
        })
    }

    /// The longitudinal force F_x(s) = H(s) − R_c for forward travel, N: the drawbar pull
    /// the wheel gives the body, to stand beside `μ(s)·N − f·N` of a [`Ground`].
    ///
    /// ```text
    /// F_x(s) = H(s) − R_c(z(s))
    /// ```
    ///
    /// # Errors
    /// As [`forces`](Self::forces).
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let m = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 1.0, width: 0.3, load: 1e4 })?;
    /// // a braked wheel adds its (negative) thrust to the resistance
    /// assert!(m.longitudinal_force(-0.3)? < -m.compaction_resistance());
    /// assert!(m.longitudinal_force(0.3)? > 0.0);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn longitudinal_force(&self, slip: f64) -> Result<f64, Error> {
        Ok(self.forces(slip)?.longitudinal)
    }

    /// A driving slip in [0, 1] at which the longitudinal force is `pull` (N), or `None` if
    /// the wheel cannot give it (bisection; without slip sinkage F_x rises monotonically and
    /// the slip is unique). `pull = 0` is the self-propelled slip.
    ///
    /// ```text
    /// F_x(s) = pull,  s ∈ [0, 1]
    /// ```
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let m = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 1.0, width: 0.3, load: 1e4 })?;
    /// let s = m.slip_for_pull(0.0).unwrap();
    /// assert!(m.longitudinal_force(s)?.abs() < 1e-6);
    /// assert_eq!(m.slip_for_pull(m.max_thrust()), None);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn slip_for_pull(&self, pull: f64) -> Option<f64> {
        let net = |s: f64| self.forces(s).map_or(f64::NAN, |f| f.longitudinal);
        let full = self.forces(1.0).ok()?.longitudinal;
        if !pull.is_finite() || full < pull {
            return None;
        }
        if net(0.0) >= pull {
            return Some(0.0);
        }
        let (mut lo, mut hi) = (0.0, 1.0);
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if net(mid) < pull {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        Some(0.5 * (lo + hi))
    }

    /// A Burckhardt [`Ground`] with the same limit, initial slope and resistance (static
    /// sinkage): c1 = H_max/W, c2 = l0/(2K) (so that dμ/ds at s = 0 is the thrust's
    /// H_max·l0/(2K)/W), c3 = 0, f = R_c/W.
    ///
    /// ```text
    /// μ_B(s) = c1 (1 − e^(−c2 |s|))  vs  μ_JH(s) = c1 [1 − (1 − e^(−2 c2 |s|))/(2 c2 |s|)]
    /// ```
    ///
    /// The two curves share the slope at zero slip and the limit; for 2·c2·|s| ≤ 2 the
    /// Burckhardt curve lies within about 10 % of c1 above the shear curve.
    ///
    /// ```
    /// use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    /// let m = BekkerWong::new(SoilParams::DRY_SAND, RigidWheel { diameter: 0.1, width: 0.05, load: 13.24 })?;
    /// let g = m.to_ground();
    /// assert!(g.validate().is_ok());
    /// assert_eq!(g.name, "dry sand");
    /// assert!((g.rolling_resistance - 0.261).abs() < 1e-3);
    /// assert!((g.c2 - m.contact_length() / 0.05).abs() < 1e-12);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn to_ground(&self) -> Ground {
        Ground {
            name: self.soil.name,
            c1: self.max_thrust / self.wheel.load,
            c2: self.contact_length / (2.0 * self.soil.shear_modulus),
            c3: 0.0,
            rolling_resistance: self.resistance_coefficient(),
        }
    }
}

/// g(x) = 1 − (1 − e^(−x))/x for x ≥ 0 (the mean of 1 − e^(−j/K) over a patch whose
/// displacement rises linearly to x·K), with its series near zero.
fn shear_factor(x: f64) -> f64 {
    if x < SERIES_BELOW {
        x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x / 120.0)))
    } else {
        1.0 + (-x).exp_m1() / x
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn large() -> RigidWheel {
        RigidWheel {
            diameter: 1.0,
            width: 0.3,
            load: 10e3,
        }
    }

    #[test]
    fn the_shear_factor_series_meets_the_closed_form_at_the_switch() {
        let x = SERIES_BELOW;
        let closed = 1.0 + (-x).exp_m1() / x;
        let series = x * (0.5 - x * (1.0 / 6.0 - x * (1.0 / 24.0 - x / 120.0)));
        assert!(
            (closed - series).abs() < 1e-12 * series,
            "{closed} {series}"
        );
        assert_eq!(shear_factor(0.0), 0.0);
        assert!((shear_factor(50.0) - (1.0 - 1.0 / 50.0)).abs() < 1e-15);
    }

    #[test]
    fn thrust_is_odd_in_the_slip_and_resistance_is_not() {
        let m = BekkerWong::new(SoilParams::SANDY_LOAM, large()).unwrap();
        for s in [0.05, 0.3, 1.0] {
            let (fwd, back) = (m.forces(s).unwrap(), m.forces(-s).unwrap());
            assert_eq!(fwd.thrust, -back.thrust);
            assert_eq!(fwd.compaction_resistance, back.compaction_resistance);
        }
    }

    #[test]
    fn slip_sinkage_deepens_the_rut_and_raises_the_resistance() {
        let soil = SoilParams {
            slip_sinkage: 0.5,
            ..SoilParams::DRY_SAND
        };
        let with = BekkerWong::new(soil, large()).unwrap();
        let without = BekkerWong::new(SoilParams::DRY_SAND, large()).unwrap();
        let (a, b) = (with.forces(0.4).unwrap(), without.forces(0.4).unwrap());
        assert!((a.sinkage - 1.2 * b.sinkage).abs() < 1e-12);
        assert!(a.compaction_resistance > b.compaction_resistance);
        assert_eq!(with.forces(0.0).unwrap(), without.forces(0.0).unwrap());
    }

    #[test]
    fn a_refused_model_names_the_bad_input() {
        let bad_soil = SoilParams {
            shear_modulus: 0.0,
            ..SoilParams::DRY_SAND
        };
        assert_eq!(
            BekkerWong::new(bad_soil, large()),
            Err(Error::NonPositive {
                name: "shear_modulus"
            })
        );
        let flat = SoilParams {
            friction_angle: core::f64::consts::FRAC_PI_2,
            ..SoilParams::DRY_SAND
        };
        assert!(matches!(
            flat.validate(),
            Err(Error::OutOfRange {
                name: "friction_angle",
                ..
            })
        ));
        let m = BekkerWong::new(SoilParams::DRY_SAND, large()).unwrap();
        assert_eq!(m.forces(f64::NAN), Err(Error::NonFinite { name: "slip" }));
        assert_eq!(m.slip_for_pull(f64::NAN), None);
    }
}
