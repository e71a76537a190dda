//! The standard error of a terrain estimate, from the sensors through the rolling torque
//! observer (the noise model of [`observer::tuning`](crate::observer::tuning)).
//!
//! ```text
//! per sample, at the motor shaft (observer::tuning, step 2):
//!     δT̂ = Kt_n·Q·n_i − [J_n G (1 − Q) + B_n Q]·n_ω,    n_ω = −Δω (1 − z⁻¹) u,
//!     n_i white (σ_i²), u white uniform (1/12),  Δω = 2π·n_e/(CPR·Ts)
//! in f (s = n/(r·N)):  δf̂ = s·δT̂;  the reported estimate f̄ = S·f̂,  S = G_f/(s + G_f) (ZOH)
//!     σ_raw²  = s²·[Kt_n² σ_i² Σ(Q δ)² + Δω² Σ(F (1 − z⁻¹) δ)²/12]           F = J_n G (1 − Q) + B_n Q
//!     σ_f̄²    = s²·[Kt_n² σ_i² Σ(S Q δ)² + Δω² Σ(S F (1 − z⁻¹) δ)²/12]
//! over a long time t the current part's sum ∫δf̂ dt is a random walk of variance D·t and the
//! encoder part's is bounded (the difference (1 − z⁻¹) telescopes):
//!     D   = s² Kt_n² σ_i² Ts                     (f²·s; Q has unit gain at DC)
//!     B_q = s Δω Ts Σ|F δ|                        (f·s, the bound on the encoder's ∫δf̂ dt)
//! ```
//!
//! The sums are taken over the impulse responses of the discrete filters until they have
//! decayed (12 time constants of the slower filter).

use crate::discretise::Discretisation;
use crate::error::{Error, finite, non_negative, positive};
use crate::observer::lowpass::LowPass;
use crate::observer::torque::ObserverParams;
use crate::real::{Real, c};

/// The sensors a wheel's observer reads (the model's inputs besides the motor).
///
/// | field | symbol | unit |
/// |---|---|---|
/// | `counts_per_rev` | CPR after quadrature decoding | counts per encoder-shaft revolution |
/// | `encoder_ratio` | n_e (1: on the motor shaft) | motor rev per encoder rev |
/// | `current_noise` | σ_i | A |
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SensorNoise<T> {
    /// Encoder counts per revolution of the encoder's shaft.
    pub counts_per_rev: u32,
    /// Motor revolutions per encoder revolution.
    pub encoder_ratio: T,
    /// Standard deviation of the current sensor's noise σ_i, A.
    pub current_noise: T,
}

impl<T: Real> SensorNoise<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonPositive`] naming `"counts_per_rev"` or `"encoder_ratio"`,
    /// [`Error::Negative`] or [`Error::NonFinite`] naming `"current_noise"`.
    pub fn validate(&self) -> Result<(), Error> {
        if self.counts_per_rev == 0 {
            return Err(Error::NonPositive {
                name: "counts_per_rev",
            });
        }
        positive(self.encoder_ratio, "encoder_ratio")?;
        non_negative(self.current_noise, "current_noise")?;
        Ok(())
    }
}

/// The noise of one wheel's terrain estimate (see the [module docs](self)); all in f
/// (dimensionless) or f·s.
///
/// ```
/// use terrain_observer::{Discretisation, ObserverParams};
/// use terrain_observer::terrain::{EstimateNoise, SensorNoise};
/// let obs = ObserverParams { torque_constant: 0.1196_f64, inertia: 6.1016e-4, cutoff: 10.0, method: Discretisation::Tustin };
/// let sensors = SensorNoise { counts_per_rev: 4096, encoder_ratio: 1.0, current_noise: 0.0 };
/// // s = n/(rN) = 10/(0.05·13)
/// let n = EstimateNoise::new(&obs, 0.0, &sensors, 10.0 / 0.65, 20.0, 1e-3)?;
/// // at 4096 counts one sample of f̂ spreads by ≈ s·J G Δω/√6 = 0.058
/// assert!((n.raw - 0.058).abs() < 0.003, "{}", n.raw);
/// // the reported estimate much less: the encoder's part is high-pass
/// assert!(n.smoothed < 0.2 * n.raw);
/// assert_eq!(n.current_rate, 0.0);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct EstimateNoise<T> {
    /// σ_raw: one sample of f̂.
    pub raw: T,
    /// σ_f̄: the reported (smoothed) estimate.
    pub smoothed: T,
    /// D: the variance rate of the current noise's ∫δf̂ dt, f²·s.
    pub current_rate: T,
    /// B_q: the bound on the encoder noise's ∫δf̂ dt, f·s.
    pub encoder_drift: T,
}

impl<T: Real> EstimateNoise<T> {
    /// The model for an observer `observer` removing viscous friction `viscous_friction`
    /// (B_n, N·m·s/rad), read through `sensors`, scaled to f by `scale` = n/(r·N) (1/(N·m)),
    /// smoothed at `smoothing_cutoff` G_f (rad/s), at `sample_time` Ts (s).
    ///
    /// # Errors
    /// [`ObserverParams::validate`], [`SensorNoise::validate`]; [`Error::NonPositive`] or
    /// [`Error::NonFinite`] naming `"scale"`, `"smoothing_cutoff"` or `"sample_time"`;
    /// [`Error::Negative`] naming `"viscous_friction"`.
    pub fn new(
        observer: &ObserverParams<T>,
        viscous_friction: T,
        sensors: &SensorNoise<T>,
        scale: T,
        smoothing_cutoff: T,
        sample_time: T,
    ) -> Result<Self, Error> {
        observer.validate()?;
        sensors.validate()?;
        let ts = positive(sample_time, "sample_time")?;
        positive(scale, "scale")?;
        let b = non_negative(viscous_friction, "viscous_friction")?;
        let q = observer.filter(ts)?;
        let sm = LowPass::new(smoothing_cutoff, ts, Discretisation::ZeroOrderHold)
            .map_err(|e| e.renamed("cutoff", "smoothing_cutoff"))?;
        let (a, b0, b1) = q.coefficients();
        let (a_s, b0_s, _) = sm.coefficients();
        let g = observer.cutoff;
        let jg = observer.inertia * g;
        let slow = g.min(smoothing_cutoff);
        let len: T = (c::<T>(12.0) / (slow * ts)).ceil().min(c(2.0e5));
        let len = nalgebra::try_convert::<T, f64>(len).unwrap_or(2.0e5) as u32;
        // impulse responses, run side by side: current Qδ and S Qδ; encoder F(1 − z⁻¹)δ and
        // S F(1 − z⁻¹)δ; F δ for the drift bound
        let (mut qc, mut sc) = (T::zero(), T::zero());
        let (mut qe, mut se, mut qf) = (T::zero(), T::zero(), T::zero());
        let (mut sum_c, mut sum_sc, mut sum_e, mut sum_se, mut sum_f) =
            (T::zero(), T::zero(), T::zero(), T::zero(), T::zero());
        let (mut d_prev, mut x_prev) = (T::zero(), T::zero());
        for k in 0..len {
            let d = if k == 0 { T::one() } else { T::zero() };
            // current path
            qc = a * qc + b0 * d + b1 * d_prev;
            sc = a_s * sc + b0_s * qc;
            sum_c += qc * qc;
            sum_sc += sc * sc;
            // encoder path: x = (1 − z⁻¹)δ through F = J G (1 − Q) + B Q
            let x = d - d_prev;
            qe = a * qe + b0 * x + b1 * x_prev;
            let fe = jg * (x - qe) + b * qe;
            se = a_s * se + b0_s * fe;
            sum_e += fe * fe;
            sum_se += se * se;
            // F δ for the bound
            qf = a * qf + b0 * d + b1 * d_prev;
            sum_f += (jg * (d - qf) + b * qf).abs();
            d_prev = d;
            x_prev = x;
        }
        let cpr: T = c(f64::from(sensors.counts_per_rev));
        let dw = T::two_pi() * sensors.encoder_ratio / (cpr * ts);
        let kc = observer.torque_constant * sensors.current_noise;
        let twelfth: T = c(1.0 / 12.0);
        let raw2 = kc * kc * sum_c + dw * dw * sum_e * twelfth;
        let smooth2 = kc * kc * sum_sc + dw * dw * sum_se * twelfth;
        let out = Self {
            raw: scale * raw2.sqrt(),
            smoothed: scale * smooth2.sqrt(),
            current_rate: scale * scale * kc * kc * ts,
            encoder_drift: scale * dw * ts * sum_f,
        };
        finite(
            out.raw + out.smoothed + out.current_rate + out.encoder_drift,
            "scale",
        )?;
        Ok(out)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn observer<T: Real>() -> ObserverParams<T> {
        ObserverParams {
            torque_constant: c(0.1196),
            inertia: c(6.1016e-4),
            cutoff: c(10.0),
            method: Discretisation::Tustin,
        }
    }

    fn the_raw_noise_matches_the_tuning_rule<T: Real>(tol: f64) {
        use crate::observer::tuning::CutoffTuningParams;
        for (cpr, sigma_i) in [(4096u32, 20e-3), (16384, 5e-3), (65536, 1e-3)] {
            let sensors = SensorNoise {
                counts_per_rev: cpr,
                encoder_ratio: T::one(),
                current_noise: c::<T>(sigma_i),
            };
            let b: T = c(0.3711e-3);
            let n = EstimateNoise::new(&observer::<T>(), b, &sensors, T::one(), c(20.0), c(1e-3))
                .unwrap();
            let p = CutoffTuningParams {
                sample_time: c::<T>(1e-3),
                counts_per_rev: cpr,
                encoder_ratio: T::one(),
                current_noise: c(sigma_i),
                torque_constant: c(0.1196),
                inertia: c(6.1016e-4),
                viscous_friction: b,
                method: Discretisation::Tustin,
                torque_step: c(0.015),
                step_interval: c(4.0),
                settling_time: None,
                band_factor: c(3.0),
            }
            .predict(c(10.0))
            .unwrap();
            assert_relative_eq!(n.raw, p.estimate_noise, max_relative = c::<T>(tol));
            assert!(n.smoothed < n.raw);
            // D = (Kt σ_i)² Ts
            let kc: T = c(0.1196 * sigma_i);
            assert_relative_eq!(
                n.current_rate,
                kc * kc * c(1e-3),
                max_relative = c::<T>(tol)
            );
        }
    }

    #[test]
    fn the_raw_noise_matches_the_tuning_rule_in_both_precisions() {
        the_raw_noise_matches_the_tuning_rule::<f64>(1e-6);
        the_raw_noise_matches_the_tuning_rule::<f32>(1e-3);
    }

    #[test]
    fn a_bad_scale_or_smoothing_is_named() {
        let s = SensorNoise {
            counts_per_rev: 4096,
            encoder_ratio: 1.0,
            current_noise: 0.01,
        };
        let o = observer::<f64>();
        assert_eq!(
            EstimateNoise::new(&o, 0.0, &s, 0.0, 20.0, 1e-3),
            Err(Error::NonPositive { name: "scale" })
        );
        assert_eq!(
            EstimateNoise::new(&o, 0.0, &s, 1.0, -1.0, 1e-3),
            Err(Error::NonPositive {
                name: "smoothing_cutoff"
            })
        );
        let bad = SensorNoise {
            counts_per_rev: 0,
            ..s
        };
        assert_eq!(
            EstimateNoise::new(&o, 0.0, &bad, 1.0, 20.0, 1e-3),
            Err(Error::NonPositive {
                name: "counts_per_rev"
            })
        );
    }
}
