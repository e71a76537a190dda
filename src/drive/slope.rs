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
//! [`DriveController::set_traction_slope`] and clears it when the side is no longer the
//! heavier.

use crate::drive::params::{DriveParams, ObserverTuning};
use crate::drive::slip::slip_from_slope;
use crate::drive::{DriveController, TwoWheelInput, TwoWheelOutput};
use crate::error::{Error, finite, non_negative, positive, within};
use crate::geometry::Side;
use crate::geometry::Wheel;
use crate::motor::MotorParams;
use crate::observer::lowpass::LowPass;
use crate::real::{Real, c, clamp, samples};

/// A complex number (private arithmetic of the lock-in).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Cx<T> {
    re: T,
    im: T,
}

impl<T: Real> Cx<T> {
    fn new(re: T, im: T) -> Self {
        Self { re, im }
    }
    fn add(self, o: Self) -> Self {
        Self::new(self.re + o.re, self.im + o.im)
    }
    fn sub(self, o: Self) -> Self {
        Self::new(self.re - o.re, self.im - o.im)
    }
    fn mul(self, o: Self) -> Self {
        Self::new(
            self.re * o.re - self.im * o.im,
            self.re * o.im + self.im * o.re,
        )
    }
    fn div(self, o: Self) -> Self {
        let d = o.re * o.re + o.im * o.im;
        Self::new(
            (self.re * o.re + self.im * o.im) / d,
            (self.im * o.re - self.re * o.im) / d,
        )
    }
    fn scale(self, s: T) -> Self {
        Self::new(self.re * s, self.im * s)
    }
    fn abs(self) -> T {
        (self.re * self.re + self.im * self.im).sqrt()
    }
}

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
    pub fn platform_default() -> Self {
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
    /// let p = DitherParams { settle: -0.1, ..DitherParams::<f64>::platform_default() };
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

/// One period's measurements of the dithered wheel.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlopeInput<T> {
    /// The wheel's reaction torque T̂ (the rolling torque observer's), N·m at the motor.
    pub torque: T,
    /// The wheel's encoder speed, motor rad/s.
    pub speed: T,
    /// The dither's gain in [0, 1] (clamped), e.g. to keep within the voltage headroom.
    pub gain: T,
}

/// One period's output.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SlopeOutput<T> {
    /// The dither to add to the wheel's speed reference this period, motor rad/s.
    pub dither: T,
    /// Whether a window ended this period (then `estimate` is new).
    pub finished: bool,
    /// The last finished window's result (`Unresolved` before the first).
    pub estimate: SlopeEstimate<T>,
}

/// Per tone, what does not change: the rotation per sample and the corrections.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct ToneConst<T> {
    /// e^(jΩ Ts)
    step: Cx<T>,
    /// Ω, rad/s
    omega: T,
    /// Q(z)
    q: Cx<T>,
    /// B_n + J_n D(z)
    observer_terms: Cx<T>,
    /// P(z) = (1 − z⁻¹)/(jΩ Ts)
    counted: Cx<T>,
    /// B_n + jΩ J_n
    plant_terms: Cx<T>,
}

/// The running state.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct SlopeRun<T> {
    /// samples since the start
    k: u32,
    /// the tones' phasors e^(jΩ k Ts)
    phase: [Cx<T>; 2],
    /// the window's phasor e^(j 2π n/K), n samples into the window
    window_phase: Cx<T>,
    /// this window's Σ h T̂ e^(−jθ), Σ h ω e^(−jθ) per tone; Σ h, Σ h T̂, Σ h ω
    window: Sums<T>,
    /// samples into the window
    n: u32,
    /// the sums of the finished windows, weighted by λ per window
    total: Sums<T>,
    estimate: SlopeEstimate<T>,
}

/// A window's lock-in sums (or the weighted total of several).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct Sums<T> {
    torque: [Cx<T>; 2],
    speed: [Cx<T>; 2],
    weight: T,
    torque_mean: T,
    speed_mean: T,
}

impl<T: Real> Sums<T> {
    /// λ·self + other
    fn blend(self, lambda: T, other: &Sums<T>) -> Self {
        let mix = |a: Cx<T>, b: Cx<T>| a.scale(lambda).add(b);
        Self {
            torque: [
                mix(self.torque[0], other.torque[0]),
                mix(self.torque[1], other.torque[1]),
            ],
            speed: [
                mix(self.speed[0], other.speed[0]),
                mix(self.speed[1], other.speed[1]),
            ],
            weight: self.weight * lambda + other.weight,
            torque_mean: self.torque_mean * lambda + other.torque_mean,
            speed_mean: self.speed_mean * lambda + other.speed_mean,
        }
    }
}

/// The slope estimator of one wheel (see the [module docs](self)).
///
/// ```
/// use terrain_observer::drive::slope::{DitherParams, SlopeEstimator, SlopeInput, SlopeParams, SlopeVerdict};
/// use terrain_observer::{DriveParams, Wheel};
/// let d = DriveParams::<f64>::platform_default();
/// let p = SlopeParams {
///     sample_time: 1e-3,
///     dither: DitherParams { window: 4.0, contact_mass: Some(1.75), ..DitherParams::platform_default() },
///     wheel: Wheel { radius: 0.05, gear_ratio: 10.0, normal_load: 13.24 },
///     motor: d.motors[0],
///     observer: d.observer,
/// };
/// let mut est = SlopeEstimator::new(p)?;
/// let input = SlopeInput { torque: 0.02, speed: 50.0, gain: 1.0 };
/// // the dither ramps in over `settle` (0.1 s): at the 51st period 0.5 of 15 (sin θ1 + sin θ2)
/// let mut out = est.step(&input)?;
/// for _ in 0..50 { out = est.step(&input)?; }
/// let (t1, t2) = (2.0 * core::f64::consts::PI * 6.0 * 0.05, 2.0 * core::f64::consts::PI * 12.0 * 0.05);
/// approx::assert_relative_eq!(out.dither, 7.5 * (t1.sin() + t2.sin()), max_relative = 1e-9);
/// assert_eq!(out.estimate.verdict, SlopeVerdict::Unresolved);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlopeEstimator<T> {
    params: SlopeParams<T>,
    tones: [ToneConst<T>; 2],
    /// e^(j 2π/K)
    window_step: Cx<T>,
    window_samples: u32,
    settle_samples: u32,
    /// n / (r N)
    to_slope: T,
    run: SlopeRun<T>,
}

impl<T: Real> SlopeEstimator<T> {
    /// Validates the settings; the dither starts at the first step.
    ///
    /// # Errors
    /// See [`SlopeParams::validate`]; the observer filter's errors at the sample time.
    pub fn new(params: SlopeParams<T>) -> Result<Self, Error> {
        params.validate()?;
        let ts = params.sample_time;
        let filter = LowPass::new(params.observer.cutoff, ts, params.observer.method)?;
        let (a, b0, b1) = filter.coefficients();
        let g = params.observer.cutoff;
        let (jn, bn) = (params.motor.inertia, params.motor.viscous_friction);
        let two_pi: T = c(core::f64::consts::TAU);
        let one = Cx::new(T::one(), T::zero());
        let tones = params.dither.frequencies.map(|f| {
            let omega = two_pi * f;
            let x = omega * ts;
            let step = Cx::new(x.cos(), x.sin());
            let back = Cx::new(x.cos(), -x.sin()); // z⁻¹
            let q = Cx::new(b0, T::zero())
                .add(back.scale(b1))
                .div(one.sub(back.scale(a)));
            let derivative = one.sub(q).div(q).scale(g);
            ToneConst {
                step,
                omega,
                q,
                observer_terms: Cx::new(bn, T::zero()).add(derivative.scale(jn)),
                counted: one.sub(back).div(Cx::new(T::zero(), x)),
                plant_terms: Cx::new(bn, omega * jn),
            }
        });
        let window_samples = samples(params.dither.window, ts).max(2);
        let k: T = c(f64::from(window_samples));
        let wx = two_pi / k;
        let w = params.wheel;
        let est = Self {
            params,
            tones,
            window_step: Cx::new(wx.cos(), wx.sin()),
            window_samples,
            settle_samples: samples(params.dither.settle, ts),
            to_slope: w.gear_ratio / (w.radius * w.normal_load),
            run: SlopeRun::default(),
        };
        Ok(Self {
            run: est.fresh(),
            ..est
        })
    }

    /// The state at the start: phases at 0, no window.
    fn fresh(&self) -> SlopeRun<T> {
        let one = Cx::new(T::one(), T::zero());
        SlopeRun {
            phase: [one; 2],
            window_phase: one,
            ..SlopeRun::default()
        }
    }

    /// Back to the start (the dither ramps in again; the windows' sums and the last estimate
    /// are dropped): for new ground.
    pub fn reset(&mut self) {
        self.run = self.fresh();
    }

    /// The settings.
    pub fn params(&self) -> &SlopeParams<T> {
        &self.params
    }

    /// One period: the dither for this period's reference, and the lock-in of this period's
    /// torque and speed.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"torque"`, `"speed"` or `"gain"`; no state changes.
    pub fn step(&mut self, input: &SlopeInput<T>) -> Result<SlopeOutput<T>, Error> {
        let torque = finite(input.torque, "torque")?;
        let speed = finite(input.speed, "speed")?;
        let gain = clamp(finite(input.gain, "gain")?, T::zero(), T::one());
        Ok(self.advance(torque, speed, gain))
    }

    /// [`step`](Self::step) with checked inputs (finite, `gain` in [0, 1]): in place, nothing
    /// after the checks can fail.
    #[inline(always)]
    fn advance(&mut self, torque: T, speed: T, gain: T) -> SlopeOutput<T> {
        let settle = self.settle_samples;
        let run = &mut self.run;
        let ramp = if run.k >= settle {
            T::one()
        } else {
            c::<T>(f64::from(run.k)) / c::<T>(f64::from(settle))
        };
        let amplitude = self.params.dither.amplitude * gain * ramp;
        let dither = (run.phase[0].im + run.phase[1].im) * amplitude;
        let mut finished = false;
        if run.k >= settle {
            let half: T = c(0.5);
            let h = half - half * run.window_phase.re;
            let w = &mut run.window;
            for i in 0..2 {
                let e = Cx::new(run.phase[i].re * h, -run.phase[i].im * h);
                w.torque[i] = w.torque[i].add(e.scale(torque));
                w.speed[i] = w.speed[i].add(e.scale(speed));
            }
            w.weight += h;
            w.torque_mean += h * torque;
            w.speed_mean += h * speed;
            run.n += 1;
            run.window_phase = renormalised(run.window_phase.mul(self.window_step));
            finished = run.n >= self.window_samples;
        }
        if finished {
            let total = self
                .run
                .total
                .blend(self.params.dither.forgetting, &self.run.window);
            let estimate = self.finish(&total);
            let (k, phase) = (self.run.k, self.run.phase);
            self.run = SlopeRun {
                k,
                phase,
                total,
                estimate,
                ..self.fresh()
            };
        }
        let run = &mut self.run;
        for (p, t) in run.phase.iter_mut().zip(&self.tones) {
            *p = renormalised(p.mul(t.step));
        }
        run.k = run.k.saturating_add(1);
        SlopeOutput {
            dither,
            finished,
            estimate: run.estimate,
        }
    }

    /// The result of the finished windows' sums.
    fn finish(&self, run: &Sums<T>) -> SlopeEstimate<T> {
        let two: T = c(2.0);
        let inv_weight = T::one() / run.weight;
        let mut response = [[T::zero(); 2]; 2];
        let mut speed_amplitude = [T::zero(); 2];
        let mut real = [T::zero(); 2];
        for i in 0..2 {
            let t = &self.tones[i];
            let measured = run.torque[i].div(t.q.mul(run.speed[i]));
            let h = measured
                .add(t.observer_terms)
                .mul(t.counted)
                .sub(t.plant_terms);
            response[i] = [h.re, h.im];
            real[i] = h.re;
            speed_amplitude[i] = run.speed[i].abs() * two * inv_weight;
        }
        let speed = run.speed_mean * inv_weight;
        let omega = [self.tones[0].omega, self.tones[1].omega];
        let (verdict, stiffness, mass) = match self.params.dither.contact_mass {
            None => free_fit(real, omega),
            Some(m) => {
                // M = m_e r² (1 − s)/n², s from the previous pass (3 passes)
                let w = &self.params.wheel;
                let m0 = m * w.radius * w.radius / (w.gear_ratio * w.gear_ratio);
                let mut s = T::zero();
                let mut out = (SlopeVerdict::Unresolved, T::zero(), m0);
                for _ in 0..3 {
                    let mm = m0 * (T::one() - s);
                    out = mass_fit(real, omega, mm);
                    s = match out.0 {
                        SlopeVerdict::Measured => {
                            let mu = run.torque_mean * inv_weight * self.to_slope;
                            let d = out.1 * speed.abs() * self.to_slope;
                            // the slip of a curve with a generous peak: only (1 − s) is needed
                            slip_from_slope(mu, d, c(0.6), c(0.9))
                        }
                        _ => T::zero(),
                    };
                }
                out
            }
        };
        let slope = if verdict == SlopeVerdict::Measured {
            stiffness * speed.abs() * self.to_slope
        } else {
            T::zero()
        };
        SlopeEstimate {
            response,
            speed_amplitude,
            speed,
            torque: run.torque_mean * inv_weight,
            stiffness,
            reflected_mass: mass,
            slope,
            verdict,
        }
    }
}

/// The phasor `p` brought back to unit length (one Newton step: the rotation's rounding
/// would otherwise grow or shrink it).
#[inline(always)]
fn renormalised<T: Real>(p: Cx<T>) -> Cx<T> {
    let r2 = p.re * p.re + p.im * p.im;
    let s = c::<T>(1.5) - c::<T>(0.5) * r2;
    p.scale(s)
}

/// The free fit through both points 1/R_i = a + b/Ω_i²: (verdict, k, M).
fn free_fit<T: Real>(real: [T; 2], omega: [T; 2]) -> (SlopeVerdict, T, T) {
    let unresolved = (SlopeVerdict::Unresolved, T::zero(), T::zero());
    if !(real[0] > T::zero() && real[1] > T::zero()) {
        return unresolved;
    }
    let (y1, y2) = (T::one() / real[0], T::one() / real[1]);
    let (x1, x2) = (
        T::one() / (omega[0] * omega[0]),
        T::one() / (omega[1] * omega[1]),
    );
    let b = (y1 - y2) / (x1 - x2);
    let a = y1 - b * x1;
    // (finite: both responses are positive and Ω1 < Ω2)
    if b <= T::zero() {
        return unresolved;
    }
    if a <= T::zero() {
        return (SlopeVerdict::Firm, T::zero(), T::zero());
    }
    let k = T::one() / a;
    (SlopeVerdict::Measured, k, (k / b).sqrt())
}

/// The fit of k with the reflected mass `m` known: least squares on the real parts over a
/// grid in ln k from 10⁻³ Ω1 M to 10³ Ω2 M, refined by golden-section search; (verdict, k,
/// M). Firm ground where k = ∞ (no real response) fits at least as well as the grid's best.
fn mass_fit<T: Real>(real: [T; 2], omega: [T; 2], m: T) -> (SlopeVerdict, T, T) {
    let q = [(omega[0] * m).powi(2), (omega[1] * m).powi(2)];
    let cost = |u: T| {
        let k = u.exp();
        let mut s = T::zero();
        for i in 0..2 {
            let e = real[i] - k * q[i] / (k * k + q[i]);
            s += e * e;
        }
        s
    };
    // k from 10⁻³ Ω1 M to 10³ Ω2 M
    let ln1000: T = c::<T>(1000.0).ln();
    let lo = (omega[0] * m).ln() - ln1000;
    let hi = (omega[1] * m).ln() + ln1000;
    const GRID: u32 = 96;
    let du = (hi - lo) / c::<T>(f64::from(GRID));
    let mut best = (cost(lo), 0u32);
    for i in 1..=GRID {
        let v = cost(lo + du * c::<T>(f64::from(i)));
        if v < best.0 {
            best = (v, i);
        }
    }
    // k = ∞: no real response at all
    if real[0] * real[0] + real[1] * real[1] <= best.0 {
        return (SlopeVerdict::Firm, T::zero(), m);
    }
    if !best.0.is_finite() {
        return (SlopeVerdict::Unresolved, T::zero(), m);
    }
    let at = |i: u32| lo + du * c::<T>(f64::from(i));
    let (mut a, mut b) = (at(best.1.saturating_sub(1)), at(best.1 + 1));
    let g: T = c(0.618_033_988_749_894_9);
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (cost(x1), cost(x2));
    for _ in 0..40 {
        if f1 < f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = cost(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = cost(x2);
        }
    }
    let u = (a + b) * c::<T>(0.5);
    (SlopeVerdict::Measured, u.exp(), m)
}

/// Settings of a [`SlopeProbe`]: the dither's and the lock-in's (see [`SlopeParams`]), and
/// the supervisor's gating and voltage headroom. The sample time, the wheel, the nominal
/// motors, the observer's filter and the speed loop's Kp come from the drive's
/// [`DriveParams`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ProbeParams<T> {
    /// The dither and the lock-in (each tone's amplitude goes on the probed wheel's speed
    /// reference).
    pub dither: DitherParams<T>,
    /// How long the torque controller must show the same heavier side before the probe
    /// starts on it, and how long that side must be gone before it stops, s (≥ 0).
    pub hold: T,
    /// The share m_v in (0, 1] of the voltage limit the probed wheel may use.
    pub voltage_margin: T,
    /// The time constant τ_v of the wheels' filtered |V|, s (at least the sample time).
    pub voltage_time_constant: T,
    /// The rate ρ at which the dither's gain follows its headroom target, 1/s (ρ·Ts ≤ 1).
    pub gain_rate: T,
}

impl<T: Real> ProbeParams<T> {
    /// The settings for the simulated platform: tones of 6 and 12 Hz at 15 motor rad/s each,
    /// 1 s windows after 0.1 s of ramp-in, no forgetting, the mass fitted, a hold of 0.3 s,
    /// 95 % of the voltage limit, |V| filtered over 1 s and a gain rate of 2 /s.
    ///
    /// ```
    /// use terrain_observer::drive::slope::ProbeParams;
    /// let p = ProbeParams::<f64>::platform_default();
    /// assert!(p.validate().is_ok());
    /// // the dither's peak through the speed loop's Kp = 0.15 V·s/rad: 4.5 V at full gain
    /// approx::assert_relative_eq!(0.15 * 2.0 * p.dither.amplitude, 4.5, max_relative = 1e-12);
    /// ```
    pub fn platform_default() -> Self {
        Self {
            dither: DitherParams::platform_default(),
            hold: c(0.3),
            voltage_margin: c(0.95),
            voltage_time_constant: T::one(),
            gain_rate: c(2.0),
        }
    }

    /// Checks every field that does not depend on the sample time.
    ///
    /// # Errors
    /// The dither's errors ([`DitherParams::validate`]); [`Error::NonFinite`] or
    /// [`Error::NonPositive`] naming `"voltage_margin"`, `"voltage_time_constant"` or
    /// `"gain_rate"`; [`Error::Negative`] naming `"hold"`; [`Error::OutOfRange`] naming
    /// `"voltage_margin"` (above 1).
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::drive::slope::ProbeParams;
    /// let p = ProbeParams { hold: -0.1, ..ProbeParams::<f64>::platform_default() };
    /// assert_eq!(p.validate(), Err(Error::Negative { name: "hold" }));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        self.dither.validate()?;
        non_negative(self.hold, "hold")?;
        let m = positive(self.voltage_margin, "voltage_margin")?;
        within(m, T::zero(), T::one(), "voltage_margin", "in (0, 1]")?;
        positive(self.voltage_time_constant, "voltage_time_constant")?;
        positive(self.gain_rate, "gain_rate")?;
        Ok(())
    }

    /// The estimator's settings for one wheel of a drive with settings `drive`.
    fn slope_params(&self, drive: &DriveParams<T>, side: Side) -> SlopeParams<T> {
        SlopeParams {
            sample_time: drive.sample_time,
            dither: self.dither,
            wheel: drive.geometry.wheel,
            motor: *drive.motor(side),
            observer: drive.observer,
        }
    }
}

/// What a [`SlopeProbe`] is doing.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum ProbePhase {
    /// No side is the heavier: no dither.
    #[default]
    Idle,
    /// A side is the heavier, for less than the hold time: no dither yet.
    Holding,
    /// The heavier side's wheel is dithered and its slope measured.
    Probing,
}

/// What a [`SlopeProbe`] asks of the drive after a period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum SlopeCommand<T> {
    /// Nothing changes.
    #[default]
    Keep,
    /// Set the side's traction slope ([`DriveController::set_traction_slope`]`(side,
    /// Some(slope))`); `slope` is finite and positive.
    Set {
        /// The probed wheel.
        side: Side,
        /// The measured slope D̂ = μ'(s)(1 − s).
        slope: T,
    },
    /// Clear the side's traction slope (`set_traction_slope(side, None)`): its ground read
    /// firm, or the probe stopped.
    Clear {
        /// The probed wheel.
        side: Side,
    },
}

impl<T: Real> SlopeCommand<T> {
    /// Carries the command out on `drive`.
    ///
    /// # Errors
    /// What [`DriveController::set_traction_slope`] refuses (a slope that is not finite and
    /// positive; a [`SlopeProbe`] never commands one); nothing changes then.
    pub fn apply_to(self, drive: &mut DriveController<T>) -> Result<(), Error> {
        match self {
            SlopeCommand::Keep => Ok(()),
            SlopeCommand::Set { side, slope } => drive.set_traction_slope(side, Some(slope)),
            SlopeCommand::Clear { side } => drive.set_traction_slope(side, None),
        }
    }
}

/// One period's output of a [`SlopeProbe`], with its intermediate terms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ProbeOutput<T> {
    /// What the probe is doing after this period.
    pub phase: ProbePhase,
    /// The side held for or probed (`None` when idle).
    pub wheel: Option<Side>,
    /// Holding: how long the side has been the heavier; probing: how long it has not been
    /// (the stop comes at the hold time), s.
    pub held: T,
    /// Each wheel's filtered |V| V̄, (left, right), V.
    pub voltage: [T; 2],
    /// The probed wheel's headroom m_v·V_lim − V̄, V (0 unless probing).
    pub headroom: T,
    /// The dither's gain g in [0, 1] (1 unless probing).
    pub gain: T,
    /// The dither for the next period's references, (left, right), motor rad/s
    /// ([`SlopeProbe::apply`] adds it).
    pub dither: [T; 2],
    /// Whether a window ended this period (then `estimate` is new).
    pub finished: bool,
    /// The probed wheel's last finished window (`Unresolved` before the first).
    pub estimate: SlopeEstimate<T>,
    /// What to set on the drive ([`SlopeCommand::apply_to`]).
    pub command: SlopeCommand<T>,
}

/// The running state of a [`SlopeProbe`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
struct ProbeRun<T> {
    /// the probed side, if probing
    active: Option<Side>,
    /// periods each side has been the heavier (idle or holding)
    held: [u32; 2],
    /// periods the probed side has not been the heavier
    gone: u32,
    /// the filtered |V| per wheel
    voltage: [T; 2],
    gain: T,
    /// the dither for the next period
    dither: [T; 2],
    estimate: SlopeEstimate<T>,
}

/// The supervisor that measures the traction slope of the heavier wheel of a two-wheel
/// robust drive and hands it to the drive's slip model (see the [module docs](self) for the
/// estimator).
///
/// ```text
/// gating:     h_k = out.torque.heavier if out.torque.active, else none
///             idle/holding → probing(s) once h = s for `hold` s (≥ 1 period) in a row
///             probing(s) → idle once h ≠ s for `hold` s in a row: the slope is cleared
/// headroom:   V̄_w ← V̄_w + (Ts/τ_v)(|V_w| − V̄_w)                       (both wheels, every period)
///             room = m_v·V_lim − V̄_s,   V_lim = min(V_supply, V_max, −V_min)  (the loop's limits
///             alone when the supply is not measured, V_supply ≤ 0)
///             g* = clamp(room / (Kp·2A), 0, 1),   g ← g + ρ Ts (g* − g)    (g = 1 at each start)
/// estimate:   SlopeEstimator of wheel s (the drive's wheel, motor s, observer) fed T̂_s[k], ω_s[k]
///             with gain g: its dither d_s for period k + 1, the other wheel's 0
/// injection:  v* += (r/n)(d_L + d_R)/2,   ψ̇* += (r/n)(d_R − d_L)/(2L)
///             ⇒ ω_L* += d_L, ω_R* += d_R          (Geometry::wheel_references)
/// command:    window Measured (D̂ finite, > 0) → Set(s, D̂); Firm → Clear(s); Unresolved → Keep;
///             stop → Clear(s)
/// ```
///
/// Kp·2A is the dither's peak through the speed loop's proportional term: the gain scales it
/// to the wheel's voltage headroom, to keep the dithered loop off its limit. Per period,
/// in this order: [`apply`](Self::apply) the dither to the drive's input, step the drive,
/// [`update`](Self::update) the probe with the drive's output and the same input, and carry
/// out its [`command`](ProbeOutput::command).
///
/// ```
/// use terrain_observer::drive::slope::{ProbeParams, ProbePhase, SlopeProbe};
/// use terrain_observer::{DriveController, TwoWheelInput, DriveParams, Side};
/// let p = DriveParams::<f64>::platform_default().robust();
/// let mut drive = DriveController::new(p)?;
/// let mut probe = SlopeProbe::new(ProbeParams::platform_default(), &p)?;
/// let (mut holding, mut probing) = (None, None);
/// for k in 0..1000 {
///     // from 0.5 s the left wheel takes more current: its side reads heavier
///     let mut input = TwoWheelInput {
///         speed_reference: 0.3,
///         left_current: if k > 500 { 0.6 } else { 0.3 },
///         right_current: 0.3,
///         left_speed: 60.0,
///         right_speed: 60.0,
///         supply_voltage: 12.0,
///         ..TwoWheelInput::default()
///     };
///     probe.apply(&mut input);
///     let out = drive.step(&input.into())?;
///     let o = probe.update(&out.into(), &input)?;
///     o.command.apply_to(&mut drive)?;
///     match o.phase {
///         ProbePhase::Holding => { holding.get_or_insert(k); }
///         ProbePhase::Probing => { probing.get_or_insert(k); }
///         ProbePhase::Idle => {}
///     }
/// }
/// // the probe starts on the left wheel after 0.3 s (300 periods) of it heavier
/// assert_eq!(probing.unwrap() - holding.unwrap(), 299);
/// assert_eq!(probe.wheel(), Some(Side::Left));
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlopeProbe<T> {
    params: ProbeParams<T>,
    /// one estimator per wheel (its own nominal motor)
    estimators: [SlopeEstimator<T>; 2],
    sample_time: T,
    hold_samples: u32,
    /// Ts/τ_v
    voltage_alpha: T,
    /// ρ Ts
    gain_alpha: T,
    /// 1/(Kp·2A)
    inv_swing: T,
    /// min(V_max, −V_min)
    loop_limit: T,
    /// r/n
    wheel_per_motor: T,
    half_track: T,
    run: ProbeRun<T>,
}

impl<T: Real> SlopeProbe<T> {
    /// The probe for a drive with settings `drive`: idle, no dither.
    ///
    /// # Errors
    /// See [`ProbeParams::validate`]; [`SlopeEstimator::new`]'s errors for either wheel;
    /// [`Error::OutOfRange`] naming `"voltage_time_constant"` (shorter than the sample time)
    /// or `"gain_rate"` (ρ·Ts above 1); [`Error::NonPositive`] naming `"kp"` for a speed loop
    /// without a proportional gain (the headroom gain divides by it).
    pub fn new(params: ProbeParams<T>, drive: &DriveParams<T>) -> Result<Self, Error> {
        params.validate()?;
        let estimators = [
            SlopeEstimator::new(params.slope_params(drive, Side::Left))?,
            SlopeEstimator::new(params.slope_params(drive, Side::Right))?,
        ];
        let ts = drive.sample_time;
        let voltage_alpha = ts / params.voltage_time_constant;
        if voltage_alpha > T::one() {
            return Err(Error::OutOfRange {
                name: "voltage_time_constant",
                expected: "at least the sample time",
            });
        }
        let gain_alpha = params.gain_rate * ts;
        if gain_alpha > T::one() {
            return Err(Error::OutOfRange {
                name: "gain_rate",
                expected: "at most 1/Ts",
            });
        }
        drive.geometry.validate()?;
        let kp = positive(drive.speed.kp, "kp")?;
        let w = drive.geometry.wheel;
        let loop_limit = finite(drive.speed.voltage_max, "voltage_max")?
            .min(-finite(drive.speed.voltage_min, "voltage_min")?);
        Ok(Self {
            params,
            estimators,
            sample_time: ts,
            hold_samples: samples(params.hold, ts).max(1),
            voltage_alpha,
            gain_alpha,
            inv_swing: T::one() / (kp * c::<T>(2.0) * params.dither.amplitude),
            loop_limit,
            wheel_per_motor: w.radius / w.gear_ratio,
            half_track: drive.geometry.half_track,
            run: ProbeRun {
                gain: T::one(),
                ..ProbeRun::default()
            },
        })
    }

    /// The settings.
    pub fn params(&self) -> &ProbeParams<T> {
        &self.params
    }

    /// The side being probed, if any.
    pub fn wheel(&self) -> Option<Side> {
        self.run.active
    }

    /// The dither for the next period, (left, right), motor rad/s.
    pub fn dither(&self) -> [T; 2] {
        self.run.dither
    }

    /// Back to idle, without dither (the drive's traction slopes are the caller's to clear).
    pub fn reset(&mut self) {
        self.run = ProbeRun {
            gain: T::one(),
            ..ProbeRun::default()
        };
        for e in &mut self.estimators {
            e.reset();
        }
    }

    /// Adds the dither to the path's references of `input` (see the injection above); no
    /// change while not probing.
    ///
    /// ```
    /// use terrain_observer::drive::slope::{ProbeParams, SlopeProbe};
    /// use terrain_observer::{TwoWheelInput, DriveParams};
    /// let p = DriveParams::<f64>::platform_default().robust();
    /// let probe = SlopeProbe::new(ProbeParams::platform_default(), &p)?;
    /// let mut input = TwoWheelInput { speed_reference: 0.3, ..TwoWheelInput::default() };
    /// probe.apply(&mut input);
    /// assert_eq!(input.speed_reference, 0.3);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn apply(&self, input: &mut TwoWheelInput<T>) {
        let [dl, dr] = self.run.dither;
        if dl == T::zero() && dr == T::zero() {
            return;
        }
        let half: T = c(0.5);
        let k = self.wheel_per_motor;
        input.speed_reference += k * half * (dl + dr);
        input.yaw_rate_reference += k * half * (dr - dl) / self.half_track;
    }

    /// One period, after the drive's step: the gating on the drive's torque controller, the
    /// wheels' voltages, and the probed wheel's lock-in of this period's T̂ and encoder speed
    /// (from `out` and `input`, the input the drive stepped with); the dither for the next
    /// period and what to set on the drive.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"left_speed"`, `"right_speed"` or `"supply_voltage"` (of
    /// `input`), `"left_voltage"`, `"right_voltage"`, `"left_torque"` or `"right_torque"`
    /// (of `out`); no state changes then.
    #[inline(always)]
    pub fn update(
        &mut self,
        out: &TwoWheelOutput<T>,
        input: &TwoWheelInput<T>,
    ) -> Result<ProbeOutput<T>, Error> {
        let speed = [
            finite(input.left_speed, "left_speed")?,
            finite(input.right_speed, "right_speed")?,
        ];
        let supply = finite(input.supply_voltage, "supply_voltage")?;
        let volts = [
            finite(out.left.speed.voltage, "left_voltage")?,
            finite(out.right.speed.voltage, "right_voltage")?,
        ];
        let torque = [
            finite(out.left.observer.torque, "left_torque")?,
            finite(out.right.observer.torque, "right_torque")?,
        ];
        let mut run = self.run;
        for (v, x) in run.voltage.iter_mut().zip(volts) {
            *v += self.voltage_alpha * (x.abs() - *v);
        }
        let heavier = if out.torque.active {
            out.torque.heavier
        } else {
            None
        };
        let gate = self.gate(&mut run, heavier);
        let (command, headroom, finished) = self.probe(
            &mut run,
            gate.started,
            gate.command,
            (torque, speed),
            supply,
        )?;
        let (held, holding) = (gate.held, gate.holding);
        self.run = run;
        let (phase, wheel) = match (run.active, holding) {
            (Some(s), _) => (ProbePhase::Probing, Some(s)),
            (None, Some(s)) => (ProbePhase::Holding, Some(s)),
            (None, None) => (ProbePhase::Idle, None),
        };
        Ok(ProbeOutput {
            phase,
            wheel,
            held,
            voltage: run.voltage,
            headroom,
            gain: run.gain,
            dither: run.dither,
            finished,
            estimate: run.estimate,
            command,
        })
    }

    /// The gating of one period on the drive's heavier side `heavier`: a probe starts after
    /// `hold` s of one heavier side and ends after `hold` s without it (in `run`).
    #[inline(always)]
    fn gate(&self, run: &mut ProbeRun<T>, heavier: Option<Side>) -> Gate<T> {
        let mut command = SlopeCommand::Keep;
        let mut held = T::zero();
        let mut holding = None;
        // the estimator a probe starts on this period, reset when the period commits
        let mut started = None;
        match run.active {
            Some(side) => {
                run.gone = if heavier == Some(side) {
                    0
                } else {
                    run.gone.saturating_add(1)
                };
                held = c::<T>(f64::from(run.gone)) * self.sample_time;
                if run.gone >= self.hold_samples {
                    command = SlopeCommand::Clear { side };
                    *run = ProbeRun {
                        voltage: run.voltage,
                        gain: T::one(),
                        ..ProbeRun::default()
                    };
                }
            }
            None => {
                for (w, side) in [Side::Left, Side::Right].into_iter().enumerate() {
                    run.held[w] = if heavier == Some(side) {
                        run.held[w].saturating_add(1)
                    } else {
                        0
                    };
                    if run.held[w] > 0 {
                        holding = Some(side);
                        held = c::<T>(f64::from(run.held[w])) * self.sample_time;
                    }
                    if run.held[w] >= self.hold_samples && run.active.is_none() {
                        run.active = Some(side);
                        run.gone = 0;
                        run.gain = T::one();
                        run.estimate = SlopeEstimate::default();
                        started = Some(w);
                    }
                }
            }
        }
        Gate {
            command,
            held,
            holding,
            started,
        }
    }

    /// The probed wheel's period (in `run`): the headroom gain, the estimator fed this
    /// period's T̂ and ω (`started`: the estimator a probe starts on, reset first), and the
    /// command its finished window gives (`command` otherwise); (command, headroom, finished).
    #[inline(always)]
    fn probe(
        &mut self,
        run: &mut ProbeRun<T>,
        started: Option<usize>,
        mut command: SlopeCommand<T>,
        (torque, speed): ([T; 2], [T; 2]),
        supply: T,
    ) -> Result<(SlopeCommand<T>, T, bool), Error> {
        let mut headroom = T::zero();
        let mut finished = false;
        if let Some(side) = run.active {
            let w = side.index();
            let mut limit = self.loop_limit;
            if supply > T::zero() {
                limit = limit.min(supply);
            }
            headroom = self.params.voltage_margin * limit - run.voltage[w];
            let target = clamp(headroom * self.inv_swing, T::zero(), T::one());
            run.gain += self.gain_alpha * (target - run.gain);
            // the estimator's own check of its input (the torque and speed are checked
            // above); nothing fails after it, so the estimator steps in place
            let gain = clamp(finite(run.gain, "gain")?, T::zero(), T::one());
            let estimator = &mut self.estimators[w];
            if started == Some(w) {
                estimator.reset();
            }
            let o = estimator.advance(torque[w], speed[w], gain);
            run.dither = [T::zero(); 2];
            run.dither[w] = o.dither;
            run.estimate = o.estimate;
            finished = o.finished;
            if o.finished {
                command = match o.estimate.verdict {
                    SlopeVerdict::Measured
                        if o.estimate.slope.is_finite() && o.estimate.slope > T::zero() =>
                    {
                        SlopeCommand::Set {
                            side,
                            slope: o.estimate.slope,
                        }
                    }
                    SlopeVerdict::Firm => SlopeCommand::Clear { side },
                    _ => SlopeCommand::Keep,
                };
            }
        }
        Ok((command, headroom, finished))
    }
}

/// The gating's result for one period.
struct Gate<T> {
    /// what to set on the drive (a probe that ended clears its side)
    command: SlopeCommand<T>,
    /// how long the side being held or probed has been (or not been) the heavier, s
    held: T,
    /// the side being held toward a probe, if any
    holding: Option<Side>,
    /// the wheel whose probe starts this period
    started: Option<usize>,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::drive::params::DriveParams;
    use approx::assert_relative_eq;
    use std::vec::Vec;

    fn params<T: Real>(mass: Option<T>) -> SlopeParams<T> {
        let d = DriveParams::<T>::platform_default();
        SlopeParams {
            sample_time: c(1e-3),
            dither: DitherParams {
                window: c(2.0),
                contact_mass: mass,
                ..DitherParams::platform_default()
            },
            wheel: Wheel {
                radius: c(0.05),
                gear_ratio: c(10.0),
                normal_load: c(13.24),
            },
            motor: d.motors[0],
            observer: d.observer,
        }
    }

    /// The signals a wheel with contact stiffness `k` and reflected body `m` (kg·m²) gives:
    /// per tone the true speed W, the counted speed W·P, and the observer's T̂ =
    /// Q ((H + B + jΩJ) W − (B + J D) W P), with the motor's J and B the nominal ones.
    fn run_synthetic<T: Real>(
        est: &mut SlopeEstimator<T>,
        k: f64,
        m: f64,
        windows: u32,
    ) -> SlopeEstimate<T> {
        let n = est.settle_samples + windows * est.window_samples;
        run_synthetic_log(est, k, m, n, &mut Vec::new())
    }

    /// [`run_synthetic`] over `total` samples, each (torque, speed) pushed to `log`.
    fn run_synthetic_log<T: Real>(
        est: &mut SlopeEstimator<T>,
        k: f64,
        m: f64,
        total: u32,
        log: &mut Vec<(f64, f64)>,
    ) -> SlopeEstimate<T> {
        let tones = est.tones;
        let (w0, t0) = (50.0, 0.02);
        let mut phasors = [(Cx::<f64>::default(), Cx::<f64>::default()); 2];
        for (i, t) in tones.iter().enumerate() {
            let to = |x: Cx<T>| {
                Cx::new(
                    nalgebra::try_convert::<T, f64>(x.re).unwrap(),
                    nalgebra::try_convert::<T, f64>(x.im).unwrap(),
                )
            };
            let omega = nalgebra::try_convert::<T, f64>(t.omega).unwrap();
            let jm = Cx::new(0.0, omega * m);
            let h = Cx::new(k, 0.0).mul(jm).div(Cx::new(k, 0.0).add(jm));
            let w = Cx::new(0.5, 0.0); // true speed amplitude, rad/s
            let wm = w.mul(to(t.counted));
            let torque = to(t.q).mul(
                h.add(to(t.plant_terms))
                    .mul(w)
                    .sub(to(t.observer_terms).mul(wm)),
            );
            phasors[i] = (torque, wm);
        }
        let ts = nalgebra::try_convert::<T, f64>(est.params.sample_time).unwrap();
        let omega = tones.map(|t| nalgebra::try_convert::<T, f64>(t.omega).unwrap());
        let mut out = SlopeOutput::default();
        for n in 0..total {
            let t = f64::from(n) * ts;
            let (mut tq, mut sp) = (t0, w0);
            for i in 0..2 {
                let (cs, sn) = ((omega[i] * t).cos(), (omega[i] * t).sin());
                // Re(X e^{jθ})
                tq += phasors[i].0.re * cs - phasors[i].0.im * sn;
                sp += phasors[i].1.re * cs - phasors[i].1.im * sn;
            }
            log.push((tq, sp));
            out = est
                .step(&SlopeInput {
                    torque: c(tq),
                    speed: c(sp),
                    gain: T::one(),
                })
                .unwrap();
        }
        assert!(out.finished);
        out.estimate
    }

    fn recovers_a_sand_contact<T: Real>(tol: f64) {
        // sand: k = 2·10⁻³ N·m·s/rad, M = 1.75 kg · 0.05² · 0.9 / 10² = 3.94·10⁻⁵ kg·m²
        let m = 1.75 * 0.05 * 0.05 * 0.9 / 100.0;
        let mut free = SlopeEstimator::new(params::<T>(None)).unwrap();
        let e = run_synthetic(&mut free, 2e-3, m, 1);
        assert_eq!(e.verdict, SlopeVerdict::Measured);
        assert_relative_eq!(e.stiffness, c::<T>(2e-3), max_relative = c::<T>(tol));
        assert_relative_eq!(e.reflected_mass, c::<T>(m), max_relative = c::<T>(tol));
        assert_relative_eq!(e.speed, c::<T>(50.0), max_relative = c::<T>(1e-4));
        assert_relative_eq!(
            e.speed_amplitude[0],
            c::<T>(0.5),
            max_relative = c::<T>(0.01)
        );
        // D = k ω n/(r N)
        let d = 2e-3 * 50.0 * 10.0 / (0.05 * 13.24);
        assert_relative_eq!(e.slope, c::<T>(d), max_relative = c::<T>(tol));
        // with the mass given (M from m_e and the estimated slip, here μ = 0.02·10/(0.05·13.24))
        let mut known = SlopeEstimator::new(params::<T>(Some(c(1.75)))).unwrap();
        let e = run_synthetic(&mut known, 2e-3, m, 1);
        assert_eq!(e.verdict, SlopeVerdict::Measured);
        assert_relative_eq!(e.stiffness, c::<T>(2e-3), max_relative = c::<T>(0.15));
    }

    #[test]
    fn a_sand_contact_is_recovered_from_its_response_in_both_precisions() {
        recovers_a_sand_contact::<f64>(1e-3);
        recovers_a_sand_contact::<f32>(2e-2);
    }

    #[test]
    fn a_cement_contact_gives_a_small_slip_and_a_stiffer_one_reads_firm() {
        let m = 1.75 * 0.05 * 0.05 / 100.0;
        let mut known = SlopeEstimator::new(params::<f64>(Some(1.75))).unwrap();
        // cement: k = 0.04 N·m·s/rad, some 12 times Ω2 M
        let e = run_synthetic(&mut known, 0.04, m, 1);
        assert_eq!(e.verdict, SlopeVerdict::Measured);
        assert_relative_eq!(e.stiffness, 0.04, max_relative = 0.05);
        assert!(e.slip(0.03, 0.84, 0.9).unwrap() < 0.01);
        // past 10³ Ω2 M
        known.reset();
        let e = run_synthetic(&mut known, 50.0, m, 1);
        assert_eq!(e.verdict, SlopeVerdict::Firm);
        assert_eq!(e.slip(0.015, 0.56, 0.9), Some(0.0));
    }

    #[test]
    fn later_windows_keep_the_estimate_of_a_steady_response() {
        let m = 1.75 * 0.05 * 0.05 * 0.9 / 100.0;
        let mut one = SlopeEstimator::new(params::<f64>(None)).unwrap();
        let mut three = one;
        let a = run_synthetic(&mut one, 2e-3, m, 1);
        let b = run_synthetic(&mut three, 2e-3, m, 3);
        assert_relative_eq!(a.stiffness, b.stiffness, max_relative = 1e-6);
        assert_relative_eq!(a.speed, b.speed, max_relative = 1e-9);
    }

    #[test]
    fn the_slip_from_the_slope_inverts_the_exponential_curve() {
        for &(c1, c2, s) in &[
            (0.56_f64, 4.0_f64, 0.1_f64),
            (0.4, 8.0, 0.05),
            (0.7, 2.0, 0.3),
        ] {
            let mu: f64 = c1 * (1.0 - (-c2 * s).exp());
            let d = c2 * (c1 - mu) * (1.0 - s);
            assert_relative_eq!(slip_from_slope(mu, d, c1, 0.9), s, max_relative = 1e-12);
        }
        assert_eq!(slip_from_slope(0.6, 1.0, 0.56, 0.9), 0.9);
        assert_eq!(slip_from_slope(0.2, 0.0, 0.56, 0.9), 0.9);
        assert_eq!(slip_from_slope(0.0, 1.0, 0.56, 0.9), 0.0);
    }

    #[test]
    fn a_non_finite_input_is_refused_and_changes_nothing() {
        let mut est = SlopeEstimator::new(params::<f64>(None)).unwrap();
        let good = SlopeInput {
            torque: 0.02,
            speed: 50.0,
            gain: 1.0,
        };
        est.step(&good).unwrap();
        let before = est;
        for (bad, name) in [
            (
                SlopeInput {
                    torque: f64::NAN,
                    ..good
                },
                "torque",
            ),
            (
                SlopeInput {
                    speed: f64::INFINITY,
                    ..good
                },
                "speed",
            ),
            (
                SlopeInput {
                    gain: f64::NAN,
                    ..good
                },
                "gain",
            ),
        ] {
            assert_eq!(est.step(&bad), Err(Error::NonFinite { name }));
            assert_eq!(est, before);
        }
    }

    #[test]
    fn bad_settings_are_named() {
        let p = params::<f64>(None);
        let bad = |q: SlopeParams<f64>| SlopeEstimator::new(q).unwrap_err();
        assert!(matches!(
            bad(SlopeParams {
                dither: DitherParams {
                    frequencies: [12.0, 6.0],
                    ..p.dither
                },
                ..p
            }),
            Error::OutOfRange {
                name: "frequencies",
                ..
            }
        ));
        assert!(matches!(
            bad(SlopeParams {
                dither: DitherParams {
                    frequencies: [6.0, 300.0],
                    ..p.dither
                },
                ..p
            }),
            Error::OutOfRange {
                name: "frequencies",
                ..
            }
        ));
        assert!(matches!(
            bad(SlopeParams {
                dither: DitherParams {
                    window: 0.2,
                    ..p.dither
                },
                ..p
            }),
            Error::OutOfRange { name: "window", .. }
        ));
        assert_eq!(
            bad(SlopeParams {
                dither: DitherParams {
                    amplitude: 0.0,
                    ..p.dither
                },
                ..p
            }),
            Error::NonPositive { name: "amplitude" }
        );
        assert_eq!(
            bad(SlopeParams {
                dither: DitherParams {
                    settle: -1.0,
                    ..p.dither
                },
                ..p
            }),
            Error::Negative { name: "settle" }
        );
        assert!(matches!(
            bad(SlopeParams {
                dither: DitherParams {
                    forgetting: 1.5,
                    ..p.dither
                },
                ..p
            }),
            Error::OutOfRange {
                name: "forgetting",
                ..
            }
        ));
        assert_eq!(
            bad(SlopeParams {
                dither: DitherParams {
                    contact_mass: Some(0.0),
                    ..p.dither
                },
                ..p
            }),
            Error::NonPositive {
                name: "contact_mass"
            }
        );
    }

    #[test]
    fn the_gain_scales_the_dither_and_a_reset_starts_it_again() {
        let p = params::<f64>(None);
        let mut est = SlopeEstimator::new(SlopeParams {
            dither: DitherParams {
                settle: 0.0,
                ..p.dither
            },
            ..p
        })
        .unwrap();
        let input = |gain| SlopeInput {
            torque: 0.0,
            speed: 50.0,
            gain,
        };
        est.step(&input(1.0)).unwrap();
        let mut twin = est;
        let full = est.step(&input(1.0)).unwrap().dither;
        let half = twin.step(&input(0.5)).unwrap().dither;
        assert_relative_eq!(half, 0.5 * full, max_relative = 1e-12);
        assert_eq!(
            twin.step(&input(7.0)).unwrap().dither,
            est.step(&input(1.0)).unwrap().dither
        );
        est.reset();
        assert_eq!(est.step(&input(1.0)).unwrap().dither, 0.0);
    }

    // The probe.

    use crate::drive::WheelOutput;
    use crate::torque_diff::TorqueDiffOutput;

    /// A drive's output with `heavier` shown (active), the observers' torques and the
    /// voltages.
    fn drive_out<T: Real>(
        heavier: Option<Side>,
        torque: [T; 2],
        volts: [T; 2],
    ) -> TwoWheelOutput<T> {
        let wheel = |t: T, v: T| {
            let mut w = WheelOutput::<T>::default();
            w.observer.torque = t;
            w.speed.voltage = v;
            w
        };
        TwoWheelOutput {
            left: wheel(torque[0], volts[0]),
            right: wheel(torque[1], volts[1]),
            torque: TorqueDiffOutput {
                active: heavier.is_some(),
                heavier,
                ..TorqueDiffOutput::default()
            },
            correction_enabled: true,
            faults: Default::default(),
            baseline: None,
            heading: None,
            gyro: None,
        }
    }

    fn drive_in<T: Real>(speed: [T; 2]) -> TwoWheelInput<T> {
        TwoWheelInput {
            speed_reference: c(0.3),
            left_speed: speed[0],
            right_speed: speed[1],
            supply_voltage: c(12.0),
            ..TwoWheelInput::default()
        }
    }

    fn probe<T: Real>(p: ProbeParams<T>) -> SlopeProbe<T> {
        SlopeProbe::new(p, &DriveParams::platform_default().robust()).unwrap()
    }

    fn waits_the_hold_then_dithers_the_heavier_wheel_alone<T: Real>() {
        let mut pr = probe(ProbeParams::<T>::platform_default());
        let (tq, v) = ([c(0.03), c(0.02)], [c(6.0), c(5.0)]);
        let input = drive_in([c(60.0), c(60.0)]);
        // 0.3 s = 300 periods of the right side heavier
        for k in 1..300 {
            let o = pr
                .update(&drive_out(Some(Side::Right), tq, v), &input)
                .unwrap();
            assert_eq!(o.phase, ProbePhase::Holding);
            assert_eq!(o.wheel, Some(Side::Right));
            assert_relative_eq!(
                o.held,
                c::<T>(f64::from(k) * 1e-3),
                max_relative = c::<T>(1e-5)
            );
            assert_eq!(o.dither, [T::zero(); 2]);
        }
        let mut o = pr
            .update(&drive_out(Some(Side::Right), tq, v), &input)
            .unwrap();
        assert_eq!(o.phase, ProbePhase::Probing);
        assert_eq!(pr.wheel(), Some(Side::Right));
        // past the ramp-in (0.1 s) the right wheel's dither is on, the left's never
        let mut peak = T::zero();
        for _ in 0..800 {
            o = pr
                .update(&drive_out(Some(Side::Right), tq, v), &input)
                .unwrap();
            assert_eq!(o.dither[0], T::zero());
            peak = peak.max(o.dither[1].abs());
            assert_eq!(o.command, SlopeCommand::Keep);
        }
        // two tones of amplitude A at full gain: a peak between A and 2A
        let a = pr.params().dither.amplitude;
        assert!(peak > a && peak <= a + a, "{peak:?}");
        // a period without the side changes nothing yet; another side held alone neither
        let o = pr.update(&drive_out(None, tq, v), &input).unwrap();
        assert_eq!((o.phase, o.wheel), (ProbePhase::Probing, Some(Side::Right)));
    }

    #[test]
    fn the_probe_waits_the_hold_then_dithers_the_heavier_wheel_alone_in_both_precisions() {
        waits_the_hold_then_dithers_the_heavier_wheel_alone::<f64>();
        waits_the_hold_then_dithers_the_heavier_wheel_alone::<f32>();
    }

    fn stops_and_clears_once_the_side_is_gone<T: Real>() {
        let mut pr = probe(ProbeParams {
            hold: c(0.01),
            ..ProbeParams::<T>::platform_default()
        });
        let (tq, v) = ([c(0.03), c(0.02)], [c(6.0), c(5.0)]);
        let input = drive_in([c(60.0), c(60.0)]);
        for _ in 0..1000 {
            pr.update(&drive_out(Some(Side::Left), tq, v), &input)
                .unwrap();
        }
        assert_eq!(pr.wheel(), Some(Side::Left));
        // the other side heavier for 10 periods: the probe stops and clears the left slope
        for _ in 0..9 {
            let o = pr
                .update(&drive_out(Some(Side::Right), tq, v), &input)
                .unwrap();
            assert_eq!(o.phase, ProbePhase::Probing);
        }
        let o = pr
            .update(&drive_out(Some(Side::Right), tq, v), &input)
            .unwrap();
        assert_eq!(o.command, SlopeCommand::Clear { side: Side::Left });
        assert_eq!((o.phase, o.wheel), (ProbePhase::Idle, None));
        assert_eq!(o.dither, [T::zero(); 2]);
        assert_eq!(o.gain, T::one());
        // and the right side needs its own hold
        let o = pr
            .update(&drive_out(Some(Side::Right), tq, v), &input)
            .unwrap();
        assert_eq!((o.phase, o.wheel), (ProbePhase::Holding, Some(Side::Right)));
        let mut input = drive_in([c(60.0), c(60.0)]);
        pr.apply(&mut input);
        assert_eq!(input.speed_reference, c(0.3));
    }

    #[test]
    fn the_probe_stops_and_clears_the_slope_once_the_side_is_gone_for_the_hold_in_both_precisions()
    {
        stops_and_clears_once_the_side_is_gone::<f64>();
        stops_and_clears_once_the_side_is_gone::<f32>();
    }

    fn gain_follows_the_headroom<T: Real>() {
        // |V| unfiltered (τ_v = Ts): room = 0.95·12 − 10.4 = 1 V, target 1/(0.15·2·A)
        let mut pr = probe(ProbeParams {
            hold: T::zero(),
            voltage_time_constant: c(1e-3),
            ..ProbeParams::<T>::platform_default()
        });
        let input = drive_in([c(60.0), c(60.0)]);
        let out = drive_out(Some(Side::Left), [c(0.03), c(0.02)], [c(-10.4), c(5.0)]);
        let mut o = pr.update(&out, &input).unwrap();
        assert_relative_eq!(o.headroom, c::<T>(1.0), max_relative = c::<T>(1e-5));
        assert_relative_eq!(o.voltage[0], c::<T>(10.4), max_relative = c::<T>(1e-6));
        for _ in 1..500 {
            o = pr.update(&out, &input).unwrap();
        }
        // g = g* + (1 − g*)(1 − 0.002)^500
        let target = T::one() / (c::<T>(0.15 * 2.0) * pr.params().dither.amplitude);
        assert!(target < T::one(), "{target:?}");
        let g = target + (T::one() - target) * c::<T>(0.998_f64.powi(500));
        assert_relative_eq!(o.gain, g, max_relative = c::<T>(1e-4));
        // a supply sagging below the loop's limit narrows the room: none left at 10 V
        let sag = TwoWheelInput {
            supply_voltage: c(10.0),
            ..input
        };
        let before = o.gain;
        let o = pr.update(&out, &sag).unwrap();
        assert!(o.headroom < T::zero());
        assert!(o.gain < before);
    }

    #[test]
    fn the_dither_gain_follows_the_voltage_headroom_in_both_precisions() {
        gain_follows_the_headroom::<f64>();
        gain_follows_the_headroom::<f32>();
    }

    #[test]
    fn the_dither_enters_the_references_as_each_wheels_own_speed() {
        let p = DriveParams::<f64>::platform_default().robust();
        let mut pr = probe(ProbeParams::<f64> {
            hold: 0.0,
            dither: DitherParams {
                settle: 0.0,
                ..DitherParams::platform_default()
            },
            ..ProbeParams::platform_default()
        });
        let out = drive_out(Some(Side::Left), [0.03, 0.02], [6.0, 5.0]);
        let base = drive_in([60.0, 60.0]);
        for _ in 0..7 {
            pr.update(&out, &base).unwrap();
        }
        let d = pr.dither();
        assert!(d[0].abs() > 1.0 && d[1] == 0.0, "{d:?}");
        let mut input = base;
        pr.apply(&mut input);
        let (l0, r0) = p
            .geometry
            .wheel_references(base.speed_reference, base.yaw_rate_reference);
        let (l, r) = p
            .geometry
            .wheel_references(input.speed_reference, input.yaw_rate_reference);
        assert_relative_eq!(l - l0, d[0], max_relative = 1e-12);
        assert!((r - r0).abs() < 1e-12);
    }

    /// The probe on the left wheel, its measurements those of a contact with stiffness `k`
    /// and reflected body `m` from its start: the command at the first window's end.
    fn probe_synthetic(pr: &mut SlopeProbe<f64>, k: f64, m: f64) -> ProbeOutput<f64> {
        let mut est = pr.estimators[0];
        est.reset();
        // the estimator's own signals, one sample behind the probe's start
        let n = est.settle_samples + est.window_samples;
        let mut log = Vec::new();
        let mut copy = est;
        let _ = run_synthetic_log(&mut copy, k, m, n, &mut log);
        let mut o = ProbeOutput::default();
        for &(t, w) in &log {
            let input = drive_in([w, 60.0]);
            o = pr
                .update(&drive_out(Some(Side::Left), [t, 0.02], [6.0, 5.0]), &input)
                .unwrap();
            if o.finished {
                break;
            }
        }
        o
    }

    #[test]
    fn a_measured_window_sets_the_slope_and_a_firm_one_clears_it() {
        let m = 1.75 * 0.05 * 0.05 * 0.9 / 100.0;
        let mut pr = probe(ProbeParams {
            hold: 0.0,
            ..ProbeParams::platform_default()
        });
        let o = probe_synthetic(&mut pr, 2e-3, m);
        assert!(o.finished);
        // D = k ω n/(r N), the drive's N = 13 N
        let d = 2e-3 * 50.0 * 10.0 / (0.05 * 13.0);
        match o.command {
            SlopeCommand::Set { side, slope } => {
                assert_eq!(side, Side::Left);
                assert_relative_eq!(slope, d, max_relative = 1e-3);
            }
            c => panic!("{c:?}"),
        }
        let mut drive = DriveController::new(DriveParams::platform_default().robust()).unwrap();
        o.command.apply_to(&mut drive).unwrap();
        assert_eq!(drive.traction_slope(Side::Left), Some(o.estimate.slope));
        // firm ground (the mass given, the stiffness past the tones' reach)
        let mut pr = probe(ProbeParams {
            hold: 0.0,
            dither: DitherParams {
                contact_mass: Some(1.75),
                ..DitherParams::platform_default()
            },
            ..ProbeParams::platform_default()
        });
        let o = probe_synthetic(&mut pr, 50.0, m / 0.9);
        assert_eq!(o.estimate.verdict, SlopeVerdict::Firm);
        assert_eq!(o.command, SlopeCommand::Clear { side: Side::Left });
        o.command.apply_to(&mut drive).unwrap();
        assert_eq!(drive.traction_slope(Side::Left), None);
    }

    fn refuses_a_non_finite_input<T: Real>() {
        let mut pr = probe(ProbeParams {
            hold: T::zero(),
            ..ProbeParams::<T>::platform_default()
        });
        let out = drive_out(Some(Side::Left), [c(0.03), c(0.02)], [c(6.0), c(5.0)]);
        let input = drive_in([c(60.0), c(60.0)]);
        for _ in 0..600 {
            pr.update(&out, &input).unwrap();
        }
        let before = pr;
        let nan: T = c(f64::NAN);
        let mut bad_out = out;
        bad_out.right.observer.torque = nan;
        assert_eq!(
            pr.update(&bad_out, &input),
            Err(Error::NonFinite {
                name: "right_torque"
            })
        );
        let mut bad_out = out;
        bad_out.left.speed.voltage = c(f64::INFINITY);
        assert_eq!(
            pr.update(&bad_out, &input),
            Err(Error::NonFinite {
                name: "left_voltage"
            })
        );
        for (bad, name) in [
            (
                TwoWheelInput {
                    left_speed: nan,
                    ..input
                },
                "left_speed",
            ),
            (
                TwoWheelInput {
                    supply_voltage: nan,
                    ..input
                },
                "supply_voltage",
            ),
        ] {
            assert_eq!(pr.update(&out, &bad), Err(Error::NonFinite { name }));
        }
        assert_eq!(pr, before);
    }

    #[test]
    fn a_non_finite_input_to_the_probe_is_refused_and_changes_nothing_in_both_precisions() {
        refuses_a_non_finite_input::<f64>();
        refuses_a_non_finite_input::<f32>();
    }

    #[test]
    fn bad_probe_settings_are_named() {
        let p = ProbeParams::<f64>::platform_default();
        let d = DriveParams::<f64>::platform_default().robust();
        let bad = |q: ProbeParams<f64>| SlopeProbe::new(q, &d).unwrap_err();
        // the dither's own checks (DitherParams::validate), and the bound on f2 the drive's
        // sample time sets
        assert!(matches!(
            bad(ProbeParams {
                dither: DitherParams {
                    frequencies: [12.0, 6.0],
                    ..p.dither
                },
                ..p
            }),
            Error::OutOfRange {
                name: "frequencies",
                ..
            }
        ));
        assert!(matches!(
            bad(ProbeParams {
                dither: DitherParams {
                    frequencies: [6.0, 400.0],
                    window: 10.0,
                    ..p.dither
                },
                ..p
            }),
            Error::OutOfRange {
                name: "frequencies",
                ..
            }
        ));
        assert_eq!(
            bad(ProbeParams {
                hold: f64::NAN,
                ..p
            }),
            Error::NonFinite { name: "hold" }
        );
        assert!(matches!(
            bad(ProbeParams {
                voltage_margin: 1.2,
                ..p
            }),
            Error::OutOfRange {
                name: "voltage_margin",
                ..
            }
        ));
        assert!(matches!(
            bad(ProbeParams {
                voltage_time_constant: 1e-4,
                ..p
            }),
            Error::OutOfRange {
                name: "voltage_time_constant",
                ..
            }
        ));
        assert!(matches!(
            bad(ProbeParams {
                gain_rate: 2e3,
                ..p
            }),
            Error::OutOfRange {
                name: "gain_rate",
                ..
            }
        ));
        assert_eq!(
            bad(ProbeParams {
                gain_rate: 0.0,
                ..p
            }),
            Error::NonPositive { name: "gain_rate" }
        );
        let mut no_kp = d;
        no_kp.speed.kp = 0.0;
        assert_eq!(
            SlopeProbe::new(p, &no_kp).unwrap_err(),
            Error::NonPositive { name: "kp" }
        );
    }
}
