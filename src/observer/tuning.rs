//! A tuning rule for the observers' cut-off G and the torque-difference dead band δ, from the
//! sensors (sample time, encoder counts per revolution, current noise), the motor (Kt_n,
//! J_n, B_n) and the torque signal to follow (steps ΔT about every T_step), optionally under a
//! settling-time requirement t_s.
//!
//! ```text
//! 1. The sensors (see `sim::sensors`): the encoder counts c[k] = ⌊θ[k]/q⌋, q = 2π·n_e/CPR
//!    (n_e motor revolutions per encoder revolution: 1 on the motor shaft, the gear ratio on
//!    the wheel), and the speed is ω̂[k] = (c[k] − c[k−1])·q/Ts. With θ[k]/q = c[k] + f[k],
//!    f[k] ∈ [0, 1):
//!        ω̂[k] = ω̄[k] − Δω·(f[k] − f[k−1]),     ω̄[k] = (θ[k] − θ[k−1])/Ts,  Δω = q/Ts
//!    ω̄ is the mean speed over the period. Model: f[k] independent, uniform on [0, 1), var 1/12
//!    (the shaft moves many counts per period and its speed wanders by more than a count per
//!    period within the filter's memory 1/G). The speed noise is then differenced white
//!    noise: variance Δω²/6, lag-one correlation −½, none beyond.
//!    The current: î[k] = i[k] + n_i[k], n_i white, variance σ_i².
//!
//! 2. The filter (see `lowpass`): Q(z) = (b0 + b1 z⁻¹)/(1 − a z⁻¹) with a + b0 + b1 = 1, so
//!        1 − Q(z) = (1 − b0)(1 − z⁻¹)/(1 − a z⁻¹).
//!    The observer T̂ = Q(Kt_n î + J_n G ω̂ − B_n ω̂ − C_n sgn_ε ω̂) − J_n G ω̂ is linear in the
//!    noises (sgn_ε is flat away from ω = 0):
//!        δT̂ = Kt_n·Q·n_i − [J_n G (1 − Q) + B_n Q]·n_ω,     n_ω = −Δω (1 − z⁻¹) f
//!    so with c = J_n G (1 − b0), N_c = (b0, b1, 0), N_ω = c·(1, −2, 1) + B_n·(b0, b1 − b0, −b1):
//!        current part   Kt_n σ_i · (N_c(z⁻¹)/(1 − a z⁻¹))                on white noise
//!        encoder part   Δω · (N_ω(z⁻¹)/(1 − a z⁻¹))                      on f, var 1/12
//!
//! 3. Noise gain of (n0 + n1 z⁻¹ + n2 z⁻²)/(1 − a z⁻¹), impulse response h:
//!        h0 = n0,  h1 = a h0 + n1,  h2 = a h1 + n2,  h[k] = a^(k−2) h2 (k ≥ 2)
//!        Σ h² = h0² + h1² + h2²/(1 − a²),      Σ |h| = |h0| + |h1| + |h2|/(1 − |a|)
//!    σ_c² = Kt_n² σ_i² Σ h_c²,   σ_q² = Δω² Σ h_ω² / 12,   σ_T̂² = σ_c² + σ_q²
//!    |encoder part| ≤ Δω Σ |h_ω| / 2                (f − ½ lies in [−½, ½); 1 − z⁻¹ drops the ½)
//!    Closed forms for B_n = 0 (x = G·Ts):
//!        ZOH     Σ h_c² = (1 − a)/(1 + a) = tanh(x/2)     Tustin  Σ h_c² = (1 − a)/2 = x/(2 + x)
//!        both    Σ h_ω² = (J_n G (1 − b0))²·[1 + (2 − a)² + (1 − a)³/(1 + a)]
//!    and for G·Ts ≪ 1 (both forms):   σ_c² ≈ Kt_n² σ_i² G Ts / 2,   σ_q² ≈ (J_n G Δω)²/6,
//!    |encoder part| ≲ J_n G Δω. The encoder part is high-pass (it passes 1 − Q), so a
//!    lower G is the only cure; the current part is averaged by Q.
//!
//! 4. The two wheels' noises are independent: the difference T̂_L − T̂_R has σ_Δ = √2 σ_T̂
//!    (and its encoder part is bounded by twice one wheel's). Dead band δ = k·σ_Δ
//!    (k = `band_factor`): a Gaussian difference leaves ±3σ_Δ 0.27 % of the time; the encoder
//!    part alone is, for G·Ts ≪ 1, J_n G Δω times a sum of four independent uniforms
//!    (Irwin–Hall), which leaves ±3σ only 0.04 % of the time.
//!
//! 5. The torque to follow: steps of ΔT (a terrain transition changes the rolling torque by
//!    r·N·(f₂ − f₁)/n) about every T_step seconds per observer, each settled before the next.
//!    After a step the estimate's error is (1 − Q)·step: e[k] = ΔT (1 − b0) a^k, so
//!        lag² = Ts·Σ e[k]² / T_step = ΔT² Ts (1 − b0)²/((1 − a²) T_step) ≈ ΔT²/(2 G T_step)
//!    Expected mean-square error:  E(G) = σ_T̂²(G) + lag²(G).
//!    For G·Ts ≪ 1:  E ≈ (J_n Δω)² G²/6 + Kt_n² σ_i² Ts G/2 + ΔT²/(2 T_step G), convex, with
//!    the optimum at the root of (J_n Δω)² G³/3 + Kt_n² σ_i² Ts G²/2 = ΔT²/(2 T_step); with the
//!    encoder dominant G* ≈ (3 ΔT²/(2 T_step (J_n Δω)²))^(1/3).
//!
//! 6. Settling: after a step the error has settled to 2 % at the first sample k with
//!    (1 − b0)|a|^k ≤ 0.02 (≈ ln 50 / G = 3.9/G). A required t_s sets G ≥ G_s, the least G
//!    whose discrete filter settles within t_s.
//!
//! The rule: G = max(argmin E, G_s), found on the exact discrete E by a golden-section
//! search over ln G in 10⁻⁴ ≤ G·Ts ≤ 1 (E is convex in G for G·Ts ≪ 1, and a unit test checks
//! the result against a fine grid), and δ = k·√2·σ_T̂(G).
//! ```
//!
//! [`CutoffTuningParams::tune`] applies the rule; [`CutoffTuningParams::predict`] evaluates
//! the model at any cut-off (for comparing cut-offs).

use crate::discretise::Discretisation;
use crate::error::{Error, finite, non_negative, positive};
use crate::observer::lowpass::LowPass;
use crate::observer::torque::ObserverParams;
use crate::real::{Real, c};

/// The settling band of [`CutoffPrediction::settling_time`]: the step error within 2 % of
/// the step.
///
/// ```text
/// settled at the first k with (1 − b0)|a|^k ≤ SETTLING_BAND      (≈ ln(1/0.02)/G = 3.9/G)
/// ```
///
/// ```
/// use terrain_observer::observer::tuning::SETTLING_BAND;
/// assert_eq!(SETTLING_BAND, 0.02);
/// ```
pub const SETTLING_BAND: f64 = 0.02;

/// The smallest and largest G·Ts the rule considers.
const X_MIN: f64 = 1e-4;
const X_MAX: f64 = 1.0;

/// What the tuning rule is told: the sensors, the motor the observer believes, the filter's
/// discretisation, the torque signal and the requirements (see the [module docs](self)).
///
/// | field | symbol | unit |
/// |---|---|---|
/// | `sample_time` | Ts | s |
/// | `counts_per_rev` | CPR (after quadrature decoding) | counts per encoder-shaft revolution |
/// | `encoder_ratio` | n_e (1: on the motor; gear ratio: on the wheel) | motor rev/encoder rev |
/// | `current_noise` | σ_i | A |
/// | `torque_constant` | Kt_n | N·m/A |
/// | `inertia` | J_n | kg·m² |
/// | `viscous_friction` | B_n removed in the filter (0: disturbance observer) | N·m·s/rad |
/// | `method` | discretisation of G/(s+G) | – |
/// | `torque_step` | ΔT | N·m |
/// | `step_interval` | T_step, mean time between steps at one observer | s |
/// | `settling_time` | t_s to 2 % (`None`: as fast as the noise allows, the RMS optimum) | s |
/// | `band_factor` | k in δ = k·σ_Δ | – |
///
/// ```
/// use terrain_observer::Discretisation;
/// use terrain_observer::observer::CutoffTuningParams;
/// let p = CutoffTuningParams {
///     sample_time: 1e-3_f64, counts_per_rev: 16384, encoder_ratio: 1.0, current_noise: 5e-3,
///     torque_constant: 0.1196, inertia: 6.1016e-4, viscous_friction: 0.3711e-3,
///     method: Discretisation::Tustin, torque_step: 0.0156, step_interval: 4.0,
///     settling_time: None, band_factor: 3.0,
/// };
/// assert!(p.validate().is_ok());
/// assert!(CutoffTuningParams { counts_per_rev: 0, ..p }.validate().is_err());
/// // the encoder's speed quantum 2π/(16384 · 1 ms) = 0.383 rad/s
/// assert!((p.predict(10.0)?.speed_quantum - 0.3835).abs() < 1e-4);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CutoffTuningParams<T> {
    /// Sample time Ts, s.
    pub sample_time: T,
    /// Encoder counts per revolution of the encoder's shaft, after quadrature decoding.
    pub counts_per_rev: u32,
    /// Motor revolutions per encoder revolution: 1 for an encoder on the motor shaft, the gear
    /// ratio for one on the wheel.
    pub encoder_ratio: T,
    /// Standard deviation σ_i of the current sensor's noise, A.
    pub current_noise: T,
    /// Nominal torque constant Kt_n, N·m/A.
    pub torque_constant: T,
    /// Nominal inertia J_n, kg·m².
    pub inertia: T,
    /// Viscous friction B_n removed inside the filter, N·m·s/rad (0 for the disturbance
    /// observer, B_n for the rolling torque observer).
    pub viscous_friction: T,
    /// How G/(s+G) is discretised.
    pub method: Discretisation,
    /// Size ΔT of the torque steps to follow, N·m.
    pub torque_step: T,
    /// Mean time T_step between torque steps at one observer, s.
    pub step_interval: T,
    /// Required settling time t_s to 2 % after a step, s; `None` for no requirement.
    pub settling_time: Option<T>,
    /// The dead band in standard deviations of the torque difference's noise, k.
    pub band_factor: T,
}

/// The model's prediction for one cut-off (see the [module docs](self)); all torques at the
/// observer's shaft.
///
/// ```text
/// σ_T̂² = σ_q² + σ_c²,   σ_Δ = √2 σ_T̂,   rms_error² = σ_T̂² + lag²            (N·m)
/// ```
///
/// ```
/// use terrain_observer::Discretisation;
/// use terrain_observer::observer::CutoffTuningParams;
/// let p = CutoffTuningParams {
///     sample_time: 1e-3_f64, counts_per_rev: 4096, encoder_ratio: 1.0, current_noise: 20e-3,
///     torque_constant: 0.1196, inertia: 6.1016e-4, viscous_friction: 0.0,
///     method: Discretisation::Tustin, torque_step: 0.0156, step_interval: 10.0,
///     settling_time: None, band_factor: 3.0,
/// };
/// let pr = p.predict(5.0)?;
/// let sum = pr.quantisation_noise.powi(2) + pr.current_noise.powi(2);
/// approx::assert_relative_eq!(pr.estimate_noise, sum.sqrt(), max_relative = 1e-12);
/// let diff = pr.estimate_noise * 2f64.sqrt();
/// approx::assert_relative_eq!(pr.difference_noise, diff, max_relative = 1e-12);
/// // Δω = 2π/(4096 · 1 ms) = 1.534 rad/s; the peak ≈ J G Δω = 4.7 mN·m
/// approx::assert_relative_eq!(pr.speed_quantum, 1.534, max_relative = 1e-3);
/// approx::assert_relative_eq!(pr.quantisation_peak, 4.68e-3, max_relative = 0.01);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CutoffPrediction<T> {
    /// The cut-off G, rad/s.
    pub cutoff: T,
    /// The encoder's speed quantum Δω = 2π·n_e/(CPR·Ts), rad/s.
    pub speed_quantum: T,
    /// σ_q: standard deviation of the estimate's encoder (quantisation) part, N·m.
    pub quantisation_noise: T,
    /// σ_c: standard deviation of the estimate's current-noise part, N·m.
    pub current_noise: T,
    /// σ_T̂ = √(σ_q² + σ_c²), N·m.
    pub estimate_noise: T,
    /// σ_Δ = √2·σ_T̂: the noise of the difference of two wheels' estimates, N·m.
    pub difference_noise: T,
    /// Bound on the encoder part of one estimate, Δω·Σ|h_ω|/2, N·m.
    pub quantisation_peak: T,
    /// RMS tracking error of the step model, N·m.
    pub lag_rms: T,
    /// Predicted RMS error √(σ_T̂² + lag²), N·m.
    pub rms_error: T,
    /// Time after a step until the error stays within 2 % of it, s (a whole number of
    /// samples; 0 is the step's own sample).
    pub settling_time: T,
}

/// The rule's result: the observer's settings, the dead band, and why.
///
/// ```text
/// G = max(optimal_cutoff, settling_cutoff),   δ = k·σ_Δ(G)
/// ```
///
/// ```
/// use terrain_observer::{Discretisation, TorqueObserver, NoFriction};
/// use terrain_observer::observer::CutoffTuningParams;
/// let p = CutoffTuningParams {
///     sample_time: 1e-3_f64, counts_per_rev: 65536, encoder_ratio: 1.0, current_noise: 1e-3,
///     torque_constant: 0.1196, inertia: 6.1016e-4, viscous_friction: 0.0,
///     method: Discretisation::ZeroOrderHold, torque_step: 0.0156, step_interval: 10.0,
///     settling_time: Some(0.5), band_factor: 3.0,
/// };
/// let t = p.tune()?;
/// // a fine encoder: the optimum (≈ 22 rad/s) is faster than the 0.5 s asked for (≈ 7.8 rad/s)
/// assert!(!t.settling_limited);
/// assert!(t.optimal_cutoff > 20.0 && t.settling_cutoff < 8.0);
/// // the settings build an observer directly
/// let obs = TorqueObserver::with_friction(t.observer, NoFriction, 1e-3)?;
/// assert_eq!(obs.filter().coefficients().0, (-t.observer.cutoff * 1e-3).exp());
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CutoffTuning<T> {
    /// The observer's settings with the chosen cut-off G.
    pub observer: ObserverParams<T>,
    /// The torque-difference dead band δ = k·σ_Δ, N·m.
    pub dead_band: T,
    /// The cut-off minimising the predicted RMS error without a settling requirement, rad/s.
    pub optimal_cutoff: T,
    /// The least cut-off meeting the settling time, rad/s (the lower search bound 10⁻⁴/Ts
    /// without a requirement).
    pub settling_cutoff: T,
    /// Whether the settling time, not the RMS optimum, set G.
    pub settling_limited: bool,
    /// The model's prediction at the chosen G.
    pub prediction: CutoffPrediction<T>,
}

/// Σh², Σ|h| of (n0 + n1 z⁻¹ + n2 z⁻²)/(1 − a z⁻¹) for |a| < 1.
fn gains<T: Real>(a: T, n: [T; 3]) -> (T, T) {
    let h0 = n[0];
    let h1 = a * h0 + n[1];
    let h2 = a * h1 + n[2];
    let one = T::one();
    (
        h0 * h0 + h1 * h1 + h2 * h2 / (one - a * a),
        h0.abs() + h1.abs() + h2.abs() / (one - a.abs()),
    )
}

impl<T: Real> CutoffTuningParams<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonPositive`] naming `"counts_per_rev"` (0), or naming (with
    /// [`Error::NonFinite`]) `"sample_time"`, `"encoder_ratio"`, `"torque_constant"`,
    /// `"inertia"`, `"torque_step"`, `"step_interval"`, `"settling_time"` or `"band_factor"`;
    /// [`Error::Negative`] or [`Error::NonFinite`] naming `"current_noise"` or
    /// `"viscous_friction"`; [`Error::NonFinite`] naming `"counts_per_rev"` when the speed
    /// quantum overflows.
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.sample_time, "sample_time")?;
        if self.counts_per_rev == 0 {
            return Err(Error::NonPositive {
                name: "counts_per_rev",
            });
        }
        positive(self.encoder_ratio, "encoder_ratio")?;
        non_negative(self.current_noise, "current_noise")?;
        positive(self.torque_constant, "torque_constant")?;
        positive(self.inertia, "inertia")?;
        non_negative(self.viscous_friction, "viscous_friction")?;
        positive(self.torque_step, "torque_step")?;
        positive(self.step_interval, "step_interval")?;
        if let Some(ts) = self.settling_time {
            positive(ts, "settling_time")?;
        }
        positive(self.band_factor, "band_factor")?;
        finite(self.speed_quantum(), "counts_per_rev")?;
        Ok(())
    }

    /// Δω = 2π·n_e/(CPR·Ts), rad/s.
    fn speed_quantum(&self) -> T {
        let cpr: T = c(f64::from(self.counts_per_rev));
        T::two_pi() * self.encoder_ratio / (cpr * self.sample_time)
    }

    /// The model at cut-off `cutoff` (rad/s), without the checks.
    fn model(&self, cutoff: T) -> Result<CutoffPrediction<T>, Error> {
        let (a, b0, b1) = LowPass::new(cutoff, self.sample_time, self.method)?.coefficients();
        let dw = self.speed_quantum();
        let one = T::one();
        let jc = self.inertia * cutoff * (one - b0);
        let bv = self.viscous_friction;
        let (hw2, hw1) = gains(a, [jc + bv * b0, -(jc + jc) + bv * (b1 - b0), jc - bv * b1]);
        let (hc2, _) = gains(a, [b0, b1, T::zero()]);
        let (he2, _) = gains(a, [one - b0, T::zero(), T::zero()]);
        let q2 = dw * dw * hw2 / c(12.0);
        let kc = self.torque_constant * self.current_noise;
        let c2 = kc * kc * hc2;
        let n2 = q2 + c2;
        let lag2 =
            self.torque_step * self.torque_step * self.sample_time * he2 / self.step_interval;
        // settling: the first k with (1 − b0)|a|^k ≤ band
        let band: T = c(SETTLING_BAND);
        let e0 = one - b0;
        let k = if e0 <= band {
            T::zero()
        } else if a == T::zero() {
            one
        } else {
            ((band / e0).ln() / a.abs().ln()).ceil()
        };
        let out = CutoffPrediction {
            cutoff,
            speed_quantum: dw,
            quantisation_noise: q2.sqrt(),
            current_noise: c2.sqrt(),
            estimate_noise: n2.sqrt(),
            difference_noise: (n2 + n2).sqrt(),
            quantisation_peak: dw * hw1 / c(2.0),
            lag_rms: lag2.sqrt(),
            rms_error: (n2 + lag2).sqrt(),
            settling_time: k * self.sample_time,
        };
        finite(out.rms_error, "cutoff")?;
        Ok(out)
    }

    /// The model's prediction at cut-off `cutoff` (rad/s): noise, lag, RMS error and settling
    /// time (see the [module docs](self)).
    ///
    /// ```
    /// use terrain_observer::Discretisation;
    /// use terrain_observer::observer::CutoffTuningParams;
    /// let p = CutoffTuningParams {
    ///     sample_time: 1e-3_f64, counts_per_rev: 16384, encoder_ratio: 1.0, current_noise: 5e-3,
    ///     torque_constant: 0.1196, inertia: 6.1016e-4, viscous_friction: 0.0,
    ///     method: Discretisation::ZeroOrderHold, torque_step: 0.0156, step_interval: 4.0,
    ///     settling_time: None, band_factor: 3.0,
    /// };
    /// let at10 = p.predict(10.0)?;
    /// // the encoder dominates: σ_q ≈ J G Δω/√6 = 6.1016e-4 · 10 · 0.3835/√6 = 0.955 mN·m
    /// approx::assert_relative_eq!(at10.quantisation_noise, 0.955e-3, max_relative = 0.01);
    /// // lag ≈ ΔT/√(2 G T_step) = 0.0156/√80 = 1.74 mN·m; settled in ln 50/G ≈ 0.39 s
    /// approx::assert_relative_eq!(at10.lag_rms, 1.74e-3, max_relative = 0.01);
    /// approx::assert_relative_eq!(at10.settling_time, 0.391, epsilon = 1.5e-3);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    ///
    /// # Errors
    /// See [`validate`](Self::validate); the filter's errors for `cutoff` (see
    /// [`LowPass::new`]).
    pub fn predict(&self, cutoff: T) -> Result<CutoffPrediction<T>, Error> {
        self.validate()?;
        self.model(cutoff)
    }

    /// Applies the rule: the cut-off minimising the predicted RMS error, raised to the least
    /// cut-off that settles within `settling_time`, and the dead band k·σ_Δ at that cut-off.
    ///
    /// ```
    /// use terrain_observer::Discretisation;
    /// use terrain_observer::observer::CutoffTuningParams;
    /// let p = CutoffTuningParams {
    ///     sample_time: 1e-3_f64, counts_per_rev: 16384, encoder_ratio: 1.0, current_noise: 5e-3,
    ///     torque_constant: 0.1196, inertia: 6.1016e-4, viscous_friction: 0.3711e-3,
    ///     method: Discretisation::Tustin, torque_step: 0.0156, step_interval: 4.0,
    ///     settling_time: None, band_factor: 3.0,
    /// };
    /// let t = p.tune()?;
    /// // the encoder-dominated optimum (3 ΔT²/(2 T_step (J Δω)²))^(1/3) ≈ 11.9 rad/s
    /// assert!((t.observer.cutoff - 11.9).abs() < 0.2, "{}", t.observer.cutoff);
    /// assert!(!t.settling_limited);
    /// // δ = 3·√2·σ_T̂ ≈ 3·√2·J G Δω/√6 = 4.8 mN·m
    /// assert!((t.dead_band - 4.8e-3).abs() < 0.2e-3, "{}", t.dead_band);
    /// // asking for 0.2 s raises G to about ln 50/0.2 = 19.6 rad/s
    /// let fast = CutoffTuningParams { settling_time: Some(0.2), ..p }.tune()?;
    /// assert!(fast.settling_limited && fast.prediction.settling_time <= 0.2);
    /// assert!((fast.observer.cutoff - 19.6).abs() < 0.3, "{}", fast.observer.cutoff);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    ///
    /// # Errors
    /// See [`validate`](Self::validate); [`Error::OutOfRange`] naming `"settling_time"` when
    /// no cut-off with G·Ts ≤ 1 settles that fast.
    pub fn tune(&self) -> Result<CutoffTuning<T>, Error> {
        self.validate()?;
        let ts = self.sample_time;
        let (lo, hi) = ((c::<T>(X_MIN) / ts).ln(), (c::<T>(X_MAX) / ts).ln());
        let mse = |ln_g: T| -> Result<T, Error> {
            let p = self.model(ln_g.exp())?;
            Ok(p.rms_error * p.rms_error)
        };
        // golden section over ln G
        let r: T = c(0.618_033_988_749_894_9);
        let (mut a, mut b) = (lo, hi);
        let (mut x1, mut x2) = (b - r * (b - a), a + r * (b - a));
        let (mut f1, mut f2) = (mse(x1)?, mse(x2)?);
        for _ in 0..80 {
            if f1 <= f2 {
                b = x2;
                x2 = x1;
                f2 = f1;
                x1 = b - r * (b - a);
                f1 = mse(x1)?;
            } else {
                a = x1;
                x1 = x2;
                f1 = f2;
                x2 = a + r * (b - a);
                f2 = mse(x2)?;
            }
        }
        let optimal = ((a + b) / c(2.0)).exp();
        let settling = match self.settling_time {
            None => lo.exp(),
            Some(t_s) => self.settling_cutoff(t_s, lo, hi)?,
        };
        let settling_limited = settling > optimal;
        let cutoff = if settling_limited { settling } else { optimal };
        let prediction = self.model(cutoff)?;
        Ok(CutoffTuning {
            observer: ObserverParams {
                torque_constant: self.torque_constant,
                inertia: self.inertia,
                cutoff,
                method: self.method,
            },
            dead_band: self.band_factor * prediction.difference_noise,
            optimal_cutoff: optimal,
            settling_cutoff: settling,
            settling_limited,
            prediction,
        })
    }

    /// The least G in [e^lo, e^hi] whose discrete filter settles within `t_s` (bisection on
    /// ln G; the settling time falls with G there).
    fn settling_cutoff(&self, t_s: T, lo: T, hi: T) -> Result<T, Error> {
        let settles =
            |ln_g: T| -> Result<bool, Error> { Ok(self.model(ln_g.exp())?.settling_time <= t_s) };
        if !settles(hi)? {
            return Err(Error::OutOfRange {
                name: "settling_time",
                expected: "long enough to be met with G·Ts ≤ 1 (about 3 samples or more)",
            });
        }
        if settles(lo)? {
            return Ok(lo.exp());
        }
        let (mut a, mut b) = (lo, hi);
        for _ in 0..80 {
            let m = (a + b) / c(2.0);
            if settles(m)? {
                b = m;
            } else {
                a = m;
            }
        }
        Ok(b.exp())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::friction::Friction;
    use crate::observer::rolling::RollingTorqueObserver;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    fn platform<T: Real>(method: Discretisation) -> CutoffTuningParams<T> {
        CutoffTuningParams {
            sample_time: c(1e-3),
            counts_per_rev: 16384,
            encoder_ratio: T::one(),
            current_noise: c(5e-3),
            torque_constant: c(0.1196),
            inertia: c(6.1016e-4),
            viscous_friction: c(0.3711e-3),
            method,
            torque_step: c(0.0156),
            step_interval: c(4.0),
            settling_time: None,
            band_factor: c(3.0),
        }
    }

    fn to_f64<T: Real>(x: T) -> f64 {
        nalgebra::try_convert::<T, f64>(x).unwrap()
    }

    /// The standard deviation of (noisy − clean) estimates of a rolling torque observer fed
    /// a quantised encoder and a noisy current against one fed the mean speed and the true
    /// current; the speed wanders by several counts per period.
    fn monte_carlo<T: Real>(p: &CutoffTuningParams<T>, cutoff: T, seed: u64) -> f64 {
        monte_carlo_with_peak(p, cutoff, seed).0
    }

    /// [`monte_carlo`] and the largest |noisy − clean| seen.
    fn monte_carlo_with_peak<T: Real>(
        p: &CutoffTuningParams<T>,
        cutoff: T,
        seed: u64,
    ) -> (f64, f64) {
        let obs = ObserverParams {
            torque_constant: p.torque_constant,
            inertia: p.inertia,
            cutoff,
            method: p.method,
        };
        let friction = Friction {
            viscous: p.viscous_friction,
            coulomb: T::zero(),
            epsilon: c(0.5),
        };
        let ts = to_f64(p.sample_time);
        let mut noisy = RollingTorqueObserver::new(obs, friction, p.sample_time).unwrap();
        let mut clean = noisy;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let noise = Normal::new(0.0, to_f64(p.current_noise).max(1e-300)).unwrap();
        let q = core::f64::consts::TAU * to_f64(p.encoder_ratio) / f64::from(p.counts_per_rev);
        let (mut theta, mut count_prev) = (0.0_f64, 0.0_f64);
        let (mut s, mut s2, mut n, mut peak) = (0.0, 0.0, 0usize, 0.0_f64);
        let steps = 120_000;
        for k in 0..steps {
            let t = k as f64 * ts;
            let w = 60.0 + 8.0 * (core::f64::consts::TAU * 0.7 * t).sin();
            let theta_prev = theta;
            theta += w * ts;
            let count = (theta / q).floor();
            let w_hat = (count - count_prev) * q / ts;
            let w_bar = (theta - theta_prev) / ts;
            count_prev = count;
            let i = 0.2;
            let e = noise.sample(&mut rng)
                * if p.current_noise > T::zero() {
                    1.0
                } else {
                    0.0
                };
            let a = noisy.step(c(i + e), c(w_hat)).unwrap().torque;
            let b = clean.step(c(i), c(w_bar)).unwrap().torque;
            if k > 5_000 {
                let d = to_f64(a) - to_f64(b);
                s += d;
                s2 += d * d;
                n += 1;
                peak = peak.max(d.abs());
            }
        }
        let m = s / n as f64;
        ((s2 / n as f64 - m * m).sqrt(), peak)
    }

    fn predicted_noise_matches_a_monte_carlo_of_the_discrete_filter<T: Real>(tol: f64) {
        // (CPR, σ_i, G): encoder-dominated, current-dominated and mixed cases
        let cases = [
            (16384, 5e-3, 10.0),
            (4096, 20e-3, 40.0),
            (1 << 20, 20e-3, 200.0),
            (65536, 1e-3, 30.0),
        ];
        for method in [Discretisation::Tustin, Discretisation::ZeroOrderHold] {
            for (k, &(cpr, sigma, g)) in cases.iter().enumerate() {
                let p = CutoffTuningParams {
                    counts_per_rev: cpr,
                    current_noise: c(sigma),
                    ..platform::<T>(method)
                };
                let predicted = to_f64(p.predict(c(g)).unwrap().estimate_noise);
                let measured = monte_carlo(&p, c(g), 7 + k as u64);
                let rel = (measured / predicted - 1.0).abs();
                std::println!(
                    "{method:?} CPR {cpr} σ {sigma} G {g}: measured/predicted − 1 = {:+.4}",
                    measured / predicted - 1.0
                );
                assert!(
                    rel < tol,
                    "{method:?} CPR {cpr} σ {sigma} G {g}: {predicted:e} against {measured:e}"
                );
            }
        }
    }

    #[test]
    fn predicted_noise_matches_a_monte_carlo_of_the_discrete_filter_f64() {
        predicted_noise_matches_a_monte_carlo_of_the_discrete_filter::<f64>(0.04);
    }

    #[test]
    fn predicted_noise_matches_a_monte_carlo_of_the_discrete_filter_f32() {
        predicted_noise_matches_a_monte_carlo_of_the_discrete_filter::<f32>(0.04);
    }
    fn the_closed_forms_hold_without_viscous_friction<T: Real>(tol: f64) {
        for method in [Discretisation::ZeroOrderHold, Discretisation::Tustin] {
            let p = CutoffTuningParams {
                viscous_friction: T::zero(),
                ..platform::<T>(method)
            };
            for g in [1.0, 10.0, 100.0, 900.0] {
                let x: f64 = g * 1e-3;
                let pr = p.predict(c(g)).unwrap();
                let (a, b0, _) = LowPass::new(x, 1.0, method).unwrap().coefficients();
                let hc = match method {
                    Discretisation::ZeroOrderHold => (x / 2.0).tanh(),
                    _ => x / (2.0 + x),
                };
                let kc = 0.1196 * 5e-3;
                let jg = 6.1016e-4 * g * (1.0 - b0);
                let hw = jg * jg * (1.0 + (2.0 - a).powi(2) + (1.0 - a).powi(3) / (1.0 + a));
                let dw = core::f64::consts::TAU / (16384.0 * 1e-3);
                let close = |got: T, want: f64| (to_f64(got) / want - 1.0).abs() < tol;
                assert!(close(pr.current_noise, kc * hc.sqrt()), "{method:?} {g}");
                assert!(
                    close(pr.quantisation_noise, dw * (hw / 12.0).sqrt()),
                    "{method:?} {g}"
                );
                // and the small-G·Ts limits
                if x <= 0.01 {
                    let q = 6.1016e-4 * g * dw / 6f64.sqrt();
                    assert!((to_f64(pr.quantisation_noise) / q - 1.0).abs() < 0.02);
                    let lag = 0.0156 / (2.0 * g * 4.0_f64).sqrt();
                    assert!((to_f64(pr.lag_rms) / lag - 1.0).abs() < 0.02);
                }
            }
        }
    }

    #[test]
    fn the_closed_forms_hold_without_viscous_friction_in_both_precisions() {
        the_closed_forms_hold_without_viscous_friction::<f64>(1e-9);
        the_closed_forms_hold_without_viscous_friction::<f32>(2e-3);
    }

    fn the_quantisation_part_stays_inside_its_peak_bound<T: Real>() {
        // noise-free current: the whole deviation is the encoder's
        let p = CutoffTuningParams {
            current_noise: T::zero(),
            ..platform::<T>(Discretisation::Tustin)
        };
        for g in [5.0, 50.0] {
            let pr = p.predict(c(g)).unwrap();
            let (sd, peak) = monte_carlo_with_peak(&p, c(g), 3);
            assert!(
                peak <= to_f64(pr.quantisation_peak) * 1.001,
                "G {g}: {peak:e}"
            );
            // the bound is not loose: the peak seen reaches most of it
            assert!(peak > 0.7 * to_f64(pr.quantisation_peak), "G {g}: {peak:e}");
            assert!((sd / to_f64(pr.quantisation_noise) - 1.0).abs() < 0.05);
        }
    }

    #[test]
    fn the_quantisation_part_stays_inside_its_peak_bound_in_both_precisions() {
        the_quantisation_part_stays_inside_its_peak_bound::<f64>();
        the_quantisation_part_stays_inside_its_peak_bound::<f32>();
    }

    fn the_rule_minimises_the_predicted_error<T: Real>() {
        for (cpr, sigma) in [(1024, 50e-3), (16384, 5e-3), (1 << 20, 1e-3)] {
            let p = CutoffTuningParams {
                counts_per_rev: cpr,
                current_noise: c(sigma),
                ..platform::<T>(Discretisation::Tustin)
            };
            let t = p.tune().unwrap();
            let best = to_f64(t.prediction.rms_error);
            let g = to_f64(t.observer.cutoff);
            // no cut-off of a fine grid over the search range does better
            for k in 0..=400 {
                let h = 0.1 * 10f64.powf(k as f64 * 4.0 / 400.0);
                let e = to_f64(p.predict(c(h)).unwrap().rms_error);
                assert!(
                    e >= best * (1.0 - 1e-5),
                    "CPR {cpr}: G {h} gives {e:e} < {best:e} at {g}"
                );
            }
            assert_eq!(t.optimal_cutoff, t.observer.cutoff);
            assert!(!t.settling_limited);
            // δ = k·√2·σ_T̂
            let want = 3.0 * 2f64.sqrt() * to_f64(t.prediction.estimate_noise);
            assert!((to_f64(t.dead_band) / want - 1.0).abs() < 1e-5);
        }
    }

    #[test]
    fn the_rule_minimises_the_predicted_error_in_both_precisions() {
        the_rule_minimises_the_predicted_error::<f64>();
        the_rule_minimises_the_predicted_error::<f32>();
    }

    fn the_cutoff_respects_the_settling_time<T: Real>() {
        for method in Discretisation::ALL {
            for t_s in [0.05, 0.2, 1.0] {
                let p = CutoffTuningParams {
                    settling_time: Some(c(t_s)),
                    ..platform::<T>(method)
                };
                let t = p.tune().unwrap();
                let g = t.observer.cutoff;
                assert!(t.prediction.settling_time <= c(t_s), "{method:?} {t_s}");
                // the filter's own step response: within 2 % from t_s on
                let within = |g: T| {
                    let mut f = LowPass::new(g, p.sample_time, method).unwrap();
                    let n = (t_s / 1e-3_f64 + 1e-9).floor() as usize;
                    let mut e = 1.0;
                    for _ in 0..=n {
                        e = 1.0 - to_f64(f.step(T::one()).unwrap());
                    }
                    e.abs() <= SETTLING_BAND * (1.0 + 1e-4)
                };
                assert!(within(g), "{method:?} {t_s}: G {}", to_f64(g));
                if t.settling_limited {
                    // the least such G: 1 % less does not settle
                    assert!(!within(g * c(0.99)), "{method:?} {t_s}");
                    assert!(t.settling_cutoff == g && t.optimal_cutoff < g);
                    // about ln 50 / t_s (the discrete forms settle a few per cent apart)
                    let cont = 50f64.ln() / t_s;
                    assert!((to_f64(g) / cont - 1.0).abs() < 0.1, "{method:?} {t_s}");
                } else {
                    assert!(t.settling_cutoff <= g);
                }
            }
        }
    }

    #[test]
    fn the_cutoff_respects_the_settling_time_in_both_precisions() {
        the_cutoff_respects_the_settling_time::<f64>();
        the_cutoff_respects_the_settling_time::<f32>();
    }

    fn bad_inputs_are_refused_by_name<T: Real>() {
        let p = platform::<T>(Discretisation::Tustin);
        let nan: T = c(f64::NAN);
        let cases: [(CutoffTuningParams<T>, Error); 12] = [
            (
                CutoffTuningParams {
                    sample_time: T::zero(),
                    ..p
                },
                Error::NonPositive {
                    name: "sample_time",
                },
            ),
            (
                CutoffTuningParams {
                    counts_per_rev: 0,
                    ..p
                },
                Error::NonPositive {
                    name: "counts_per_rev",
                },
            ),
            (
                CutoffTuningParams {
                    encoder_ratio: -T::one(),
                    ..p
                },
                Error::NonPositive {
                    name: "encoder_ratio",
                },
            ),
            (
                CutoffTuningParams {
                    current_noise: -T::one(),
                    ..p
                },
                Error::Negative {
                    name: "current_noise",
                },
            ),
            (
                CutoffTuningParams {
                    torque_constant: nan,
                    ..p
                },
                Error::NonFinite {
                    name: "torque_constant",
                },
            ),
            (
                CutoffTuningParams {
                    inertia: T::zero(),
                    ..p
                },
                Error::NonPositive { name: "inertia" },
            ),
            (
                CutoffTuningParams {
                    viscous_friction: -T::one(),
                    ..p
                },
                Error::Negative {
                    name: "viscous_friction",
                },
            ),
            (
                CutoffTuningParams {
                    torque_step: T::zero(),
                    ..p
                },
                Error::NonPositive {
                    name: "torque_step",
                },
            ),
            (
                CutoffTuningParams {
                    step_interval: nan,
                    ..p
                },
                Error::NonFinite {
                    name: "step_interval",
                },
            ),
            (
                CutoffTuningParams {
                    settling_time: Some(T::zero()),
                    ..p
                },
                Error::NonPositive {
                    name: "settling_time",
                },
            ),
            (
                CutoffTuningParams {
                    band_factor: T::zero(),
                    ..p
                },
                Error::NonPositive {
                    name: "band_factor",
                },
            ),
            (
                CutoffTuningParams {
                    encoder_ratio: T::max_value().unwrap(),
                    ..p
                },
                Error::NonFinite {
                    name: "counts_per_rev",
                },
            ),
        ];
        for (bad, err) in cases {
            assert_eq!(bad.validate(), Err(err));
            assert_eq!(bad.tune(), Err(err));
            assert_eq!(bad.predict(c(10.0)), Err(err));
        }
        // a settling time no cut-off up to 1/Ts meets, and a bad cut-off to predict
        let fast = CutoffTuningParams {
            settling_time: Some(c(1.5e-3)),
            ..p
        };
        assert!(matches!(
            fast.tune(),
            Err(Error::OutOfRange {
                name: "settling_time",
                ..
            })
        ));
        assert_eq!(
            p.predict(T::zero()),
            Err(Error::NonPositive { name: "cutoff" })
        );
    }

    #[test]
    fn bad_inputs_are_refused_by_name_in_both_precisions() {
        bad_inputs_are_refused_by_name::<f64>();
        bad_inputs_are_refused_by_name::<f32>();
    }
    proptest::proptest! {
        #![proptest_config(proptest::test_runner::Config {
            cases: 256,
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x7e57),
            ..proptest::test_runner::Config::default()
        })]

        #[test]
        fn for_any_sensible_inputs_the_rule_is_a_local_optimum_and_f32_follows_f64(
            ts_exp in -4.5_f64..-2.0,
            cpr_exp in 8u32..22,
            ratio in proptest::sample::select(std::vec![1.0, 10.0, 50.0]),
            sigma in 0.0_f64..0.1,
            j_exp in -6.0_f64..-2.0,
            b_rel in 0.0_f64..2.0,
            step_exp in -3.0_f64..-0.5,
            interval in 0.5_f64..100.0,
            t_s in proptest::option::of(0.01_f64..5.0),
            method in proptest::sample::select(Discretisation::ALL.to_vec()),
        ) {
            let ts = 10f64.powf(ts_exp);
            let j = 10f64.powf(j_exp);
            let p = CutoffTuningParams {
                sample_time: ts,
                counts_per_rev: 1 << cpr_exp,
                encoder_ratio: ratio,
                current_noise: sigma,
                torque_constant: 0.1,
                inertia: j,
                viscous_friction: b_rel * j,
                method,
                torque_step: 10f64.powf(step_exp),
                step_interval: interval,
                settling_time: t_s,
                band_factor: 3.0,
            };
            let t = match p.tune() {
                Ok(t) => t,
                // only a settling time too short for G·Ts ≤ 1 is refused
                Err(e) => {
                    proptest::prop_assert!(
                        matches!(e, Error::OutOfRange { name: "settling_time", .. }),
                        "{e:?}"
                    );
                    proptest::prop_assert!(t_s.unwrap() < 10.0 * ts);
                    return Ok(());
                }
            };
            let g = t.observer.cutoff;
            proptest::prop_assert!(g * ts >= 0.99e-4 && g * ts <= 1.0 + 1e-9, "G·Ts = {}", g * ts);
            if let Some(t_s) = t_s {
                proptest::prop_assert!(t.prediction.settling_time <= t_s);
            }
            let e = t.prediction.rms_error;
            // no nearby cut-off allowed by the settling time does better
            for f in [0.9, 1.1] {
                let h = g * f;
                if h >= t.settling_cutoff && h * ts <= 1.0 {
                    proptest::prop_assert!(p.predict(h).unwrap().rms_error >= e * (1.0 - 1e-9));
                }
            }
            let want = 3.0 * 2f64.sqrt() * t.prediction.estimate_noise;
            proptest::prop_assert!((t.dead_band / want - 1.0).abs() < 1e-12);
            // the same rule in f32
            let p32 = CutoffTuningParams {
                sample_time: ts as f32,
                counts_per_rev: p.counts_per_rev,
                encoder_ratio: ratio as f32,
                current_noise: sigma as f32,
                torque_constant: 0.1_f32,
                inertia: j as f32,
                viscous_friction: (b_rel * j) as f32,
                method,
                torque_step: p.torque_step as f32,
                step_interval: interval as f32,
                settling_time: t_s.map(|x| x as f32),
                band_factor: 3.0_f32,
            };
            if let Ok(t32) = p32.tune() {
                let g32 = f64::from(t32.observer.cutoff);
                let rms32 = p.predict(g32).unwrap().rms_error;
                proptest::prop_assert!(rms32 <= e * 1.001, "f32 {g32} against f64 {g}");
            }
        }
    }
}
