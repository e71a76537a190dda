//! The traction slope of one wheel measured online from a speed dither (beyond the paper), so
//! that its slip is read off the ground it is on instead of an assumed traction curve.
//!
//! Two tones are added to the wheel's speed reference, and the wheel's reaction torque (the
//! rolling torque observer's T̂) and its encoder speed are demodulated at both over a window
//! (a lock-in with a Hann window). At a tone Ω the traction answers the rim speed through the
//! contact and the body:
//!
//! ```text
//! contact:   F = N μ(s),  s = 1 − v/(r ω_w)
//!            δF = N μ'(s)(1 − s) (δω_w/ω_w − δv/v)                    (small signals)
//! body:      δv = δF / (jΩ m_e)        m_e: the mass the contact drives (kg)
//! at the motor shaft (T = r F / n, ω = n ω_w):
//!            H(jΩ) = δT/δω = k · jΩM / (k + jΩM)
//!            k = (r/n) N μ'(s)(1 − s) / ω       (N·m·s/rad: the contact's stiffness)
//!            M = m_e r² (1 − s) / n²            (kg·m²: the body reflected to the motor)
//!            Re H = k (ΩM)² / (k² + (ΩM)²),   i.e.  1 / Re H = 1/k + (k/M²) / Ω²
//! ```
//!
//! Only the real part is used: the imaginary part holds the motor's inertia, which the
//! observer removes with its nominal J_n, and a J off by a few percent is as large as the
//! contact's whole response. The measured ratio is corrected for the observer's Q-filter, its
//! discrete derivative and the half-sample lag of a speed counted over a period:
//!
//! ```text
//! lock-in:   X_i = Σ_k h_k x[k] e^(−jΩ_i k Ts)      h_k = ½ − ½ cos(2π k/K), K samples a window
//!            S ← λ S + X at each window's end        (the windows so far, weighted by λ per window)
//! measured:  Ĥ_i = S_T,i / (Q(z_i) S_W,i)            z_i = e^(jΩ_i Ts), Q: the observer's filter
//! corrected: H_i = (Ĥ_i + B_n + J_n D(z_i)) · P(z_i) − B_n − jΩ_i J_n
//!            D = G (1 − Q)/Q  (the observer's derivative),  P = (1 − z⁻¹)/(jΩ Ts)  (ω[k] =
//!            (θ[k] − θ[k−1])/Ts, the speed counted over the last period)
//! fit:       two tones, R_i = Re H_i:
//!            free (no mass given):  1/R_i = a + b/Ω_i²  through both points, k = 1/a, M = √(k/b)
//!            with m_e given:        k minimises Σ_i (R_i − k q_i/(k² + q_i))², q_i = (Ω_i M)²,
//!                                   against k = ∞ (R = 0: firm), M = m_e r² (1 − ŝ)/n²
//!                                   with the slip ŝ of the previous pass
//! slope:     D̂ = μ'(s)(1 − s) = k ω̄ n / (r N)        (ω̄: the window's mean speed)
//! ```
//!
//! With the exponential curve μ(s) = c1 (1 − e^(−c2 s)), μ' = c2 (c1 − μ), so the measured
//! slope and the wheel's traction level μ (its resistance, from the torque) give the slip
//! without c2 (see [`slip_from_slope`]): only the peak c1 is assumed, and it matters much less.
//!
//! A firm contact is far stiffer than the body is heavy at the tones (k ≫ ΩM): its real
//! response falls as (ΩM)²/k, and the fit finds a large k (a slip near 0) or, where k = ∞
//! fits as well, none: the verdict is then [`SlopeVerdict::Firm`]. The free fit needs both responses positive and rising with Ω;
//! where they are not (too little signal), the verdict is [`SlopeVerdict::Unresolved`].
//!
//! What it assumes: the wheel's ground and speed do not change over the window, the other
//! wheel holds the body (the one-mass picture; `contact_mass` is the mass the contact drives,
//! for a two-wheel robot pivoting about its other wheel (I + m L²)/(2L)²), the motor's
//! nominal B_n is right (an error ΔB adds to Re H directly), and the speed loop lets the
//! tones through (a PI with kp V/(rad/s) passes about kp·amplitude volts at the tones: keep
//! that within the voltage headroom; [`SlopeInput::gain`] scales the dither).
//!
//! [`SlopeProbe`] runs the estimator on a two-wheel robust drive: it starts on the wheel the
//! torque controller has shown heavier for a hold time, keeps the dither within that wheel's
//! voltage headroom, injects it through the path's references, hands each window's slope to
//! [`DriveController::set_traction_slope`](crate::DriveController::set_traction_slope) and clears it when the side is no longer the
//! heavier.
//!
//! The rooms: [`SlopeEstimator`] (the lock-in: the dither, the windows' sums and the
//! correction of the measured ratio), the fits of the corrected real parts (free, or with the
//! contact mass given), and [`SlopeProbe`] (the supervisor on a drive).

mod fit;
mod lockin;
mod probe;

pub use lockin::{SlopeEstimator, SlopeInput, SlopeOutput, SlopeState};
pub(crate) use probe::ProbeSample;
pub use probe::{ProbeOutput, ProbeParams, ProbePhase, SlopeCommand, SlopeProbe};

use crate::drive::params::ObserverTuning;
use crate::drive::slip::slip_from_slope;
use crate::error::{Error, non_negative, positive, within};
use crate::geometry::Wheel;
use crate::motor::MotorParams;
use crate::real::{Real, c};

/// The dither's and the lock-in's settings, shared by [`SlopeParams`] (one estimator) and
/// [`ProbeParams`] (the supervisor).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DitherParams<T> {
    /// The two tones f1 < f2, Hz.
    pub frequencies: [T; 2],
    /// Each tone's amplitude on the speed reference, motor rad/s.
    pub amplitude: T,
    /// The lock-in window, s: at least two periods of f1 and of f2 − f1.
    pub window: T,
    /// The dither's ramp-in before the first window, s (≥ 0).
    pub settle: T,
    /// The weight λ in (0, 1] of the earlier windows' sums at each window's end (1: every
    /// window since the start counts alike, so the estimate sharpens while the ground stays).
    pub forgetting: T,
    /// The mass the contact drives m_e, kg, for the fit with a known mass; `None`: the mass
    /// is fitted too.
    pub contact_mass: Option<T>,
}

impl<T: Real> DitherParams<T> {
    /// The settings for the simulated platform: tones of 6 and 12 Hz at 15 motor rad/s each,
    /// 1 s windows after 0.1 s of ramp-in, no forgetting, the mass fitted.
    ///
    /// ```text
    /// first answer:  hold + settle + window after a side reads heavier (0.3 + 0.1 + 1 s with
    ///                the probe's hold): until then the slip model's assumed curve sets the
    ///                correction, while the robot turns toward the loose side
    /// dither at the  kp·2A·g volts, g ≤ 1 the probe's headroom gain: where the headroom is
    /// wheel:         narrow (fast driving) g scales it down and A does not matter; where it is
    ///                wide, A sets it, and with it the tones' share over the current noise
    ///                in the lock-in's sums
    /// ```
    pub fn platform() -> Self {
        Self {
            frequencies: [c(6.0), c(12.0)],
            amplitude: c(15.0),
            window: T::one(),
            settle: c(0.1),
            forgetting: T::one(),
            contact_mass: None,
        }
    }

    /// Checks every field that does not depend on the sample time (the upper bound on f2 is
    /// checked by [`SlopeParams::validate`]).
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming `"frequencies"`,
    /// `"amplitude"`, `"window"`, `"forgetting"` or `"contact_mass"`; [`Error::Negative`]
    /// naming `"settle"`; [`Error::OutOfRange`] naming `"frequencies"` (not f1 < f2),
    /// `"window"` (shorter than two periods of f1 and of f2 − f1) or `"forgetting"` (above 1).
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::drive::slope::DitherParams;
    /// let p = DitherParams { settle: -0.1, ..DitherParams::<f64>::platform() };
    /// assert_eq!(p.validate(), Err(Error::Negative { name: "settle" }));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        let f1 = positive(self.frequencies[0], "frequencies")?;
        let f2 = positive(self.frequencies[1], "frequencies")?;
        if f2 <= f1 {
            return Err(Error::OutOfRange {
                name: "frequencies",
                expected: "f1 < f2 < 1/(4 Ts)",
            });
        }
        positive(self.amplitude, "amplitude")?;
        let w = positive(self.window, "window")?;
        let two: T = c(2.0);
        if w * f1 < two || w * (f2 - f1) < two {
            return Err(Error::OutOfRange {
                name: "window",
                expected: "at least two periods of f1 and of f2 − f1",
            });
        }
        non_negative(self.settle, "settle")?;
        let l = positive(self.forgetting, "forgetting")?;
        within(l, T::zero(), T::one(), "forgetting", "in (0, 1]")?;
        if let Some(m) = self.contact_mass {
            positive(m, "contact_mass")?;
        }
        Ok(())
    }
}

/// Settings of the slope estimator (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SlopeParams<T> {
    /// Sample time Ts, s.
    pub sample_time: T,
    /// The dither and the lock-in.
    pub dither: DitherParams<T>,
    /// The wheel (radius, gear ratio, normal load).
    pub wheel: Wheel<T>,
    /// The wheel's nominal motor (the observer's J_n and B_n).
    pub motor: MotorParams<T>,
    /// The rolling torque observer's tuning (its Q-filter).
    pub observer: ObserverTuning<T>,
}

impl<T: Real> SlopeParams<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming `"sample_time"`; the dither's
    /// errors ([`DitherParams::validate`]) and [`Error::OutOfRange`] naming `"frequencies"`
    /// when f2 ≥ 1/(4 Ts); the wheel's, the motor's and the observer tuning's errors.
    pub fn validate(&self) -> Result<(), Error> {
        let ts = positive(self.sample_time, "sample_time")?;
        self.dither.validate()?;
        if self.dither.frequencies[1] >= c::<T>(0.25) / ts {
            return Err(Error::OutOfRange {
                name: "frequencies",
                expected: "f1 < f2 < 1/(4 Ts)",
            });
        }
        self.wheel.validate()?;
        self.motor.validate()?;
        self.observer.validate()?;
        Ok(())
    }
}

/// What a window found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SlopeVerdict {
    /// A finite stiffness: [`SlopeEstimate::slope`] holds it.
    Measured,
    /// Stiffer than the tones resolve: firm ground (slip ≈ 0).
    Firm,
    /// Too little signal for the fit (no window yet, or responses that do not fit the model).
    #[default]
    Unresolved,
}

/// One window's result, with its intermediate terms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlopeEstimate<T> {
    /// The corrected response H_i = δT/δω at each tone, (real, imaginary), N·m·s/rad.
    pub response: [[T; 2]; 2],
    /// The speed's amplitude at each tone |W_i|, motor rad/s.
    pub speed_amplitude: [T; 2],
    /// The window's mean speed ω̄ (Hann-weighted), motor rad/s.
    pub speed: T,
    /// The window's mean reaction torque (Hann-weighted), N·m at the motor.
    pub torque: T,
    /// The contact's stiffness k, N·m·s/rad (0 unless measured).
    pub stiffness: T,
    /// The reflected body M, kg·m² (fitted, or from `contact_mass`; 0 if not resolved).
    pub reflected_mass: T,
    /// The traction slope D̂ = μ'(s)(1 − s) (0 unless measured).
    pub slope: T,
    /// What the window found.
    pub verdict: SlopeVerdict,
}

impl<T: Real> SlopeEstimate<T> {
    /// The slip for traction level `mu` on a curve with peak `peak` (c1), capped at
    /// `max_slip` ([`slip_from_slope`]): 0 on firm ground, `None` if not resolved.
    pub fn slip(&self, mu: T, peak: T, max_slip: T) -> Option<T> {
        match self.verdict {
            SlopeVerdict::Measured => Some(slip_from_slope(mu, self.slope, peak, max_slip)),
            SlopeVerdict::Firm => Some(T::zero()),
            SlopeVerdict::Unresolved => None,
        }
    }
}
