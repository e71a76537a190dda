//! The fit of a [`MotorIdentifier`]'s samples: the excitation checks, the electrical fit with
//! its sampled-model factors, the mechanical fit at the electrical Kt, and their standard
//! errors (see the [module docs](super)).

use nalgebra::{Matrix3, Vector3};

use super::{Identified, MIN_SAMPLES, MotorIdentifier};
use crate::error::Error;
use crate::motor::MotorParams;
use crate::real::{Real, c, is_nan};

/// A regressor whose variance inflation is above this is not told apart from the others.
const MAX_INFLATION: f64 = 1e6;

/// The passes of the electrical fit over its sampled-model factors.
const PASSES: usize = 4;

/// The sampled model's factors of ρ = a/(1 − a) (a = e^(−Ts/τe)): (τe/Ts, w, γ).
///
/// ```text
/// τe/Ts = 1/ln(1 + 1/ρ),  w = τe/Ts − ρ,  γ = (1 + 2ρ)/2 − τe/Ts     (ρ ≤ 0: 0, 0, ½)
/// ρ > 20 (x = 1/ρ):  γ = x/12 − x²/24 + 19x³/720 − 3x⁴/160,  w = ½ − γ
/// ```
pub(crate) fn factors<T: Real>(rho: T) -> (T, T, T) {
    let half: T = c(0.5);
    if !(rho > T::zero()) {
        return (T::zero(), T::zero(), half);
    }
    let x = T::one() / rho;
    let tau = T::one() / x.ln_1p();
    if rho > c(20.0) {
        let tail = x / c(12.0) - x * x / c(24.0) + c::<T>(19.0 / 720.0) * x * x * x
            - c::<T>(3.0 / 160.0) * x * x * x * x;
        return (tau, half - tail, tail);
    }
    (tau, tau - rho, half + rho - tau)
}

/// The electrical fit: R, Kv with their covariance, and the winding's ρ.
struct Electrical<T> {
    resistance: T,
    back_emf: T,
    /// standard errors of R and Kv
    se: [T; 2],
    rho: T,
    rho_se: T,
    residual: T,
}

/// The mechanical fit at the electrical Kt.
struct Mechanical<T> {
    /// J, B, C
    theta: Vector3<T>,
    se: Vector3<T>,
    residual: T,
}

fn not_told_apart(parameter: &'static str) -> Error {
    Error::NotExcited {
        parameter,
        lacks: "an excitation that tells it from the other terms",
    }
}

fn unconfident(parameter: &'static str) -> Error {
    Error::NotExcited {
        parameter,
        lacks: "enough excitation for a standard error within `max_relative_error`",
    }
}

fn check_inflation<T: Real>(inflation: &Vector3<T>, names: &[&'static str]) -> Result<(), Error> {
    let limit: T = c(MAX_INFLATION);
    for (j, name) in names.iter().enumerate() {
        if inflation[j] > limit || is_nan(inflation[j]) {
            return Err(not_told_apart(name));
        }
    }
    Ok(())
}

fn diagonal_se<T: Real>(cov: &Matrix3<T>) -> Vector3<T> {
    Vector3::from_fn(|j, _| cov[(j, j)].max(T::zero()).sqrt())
}

impl<T: Real> MotorIdentifier<T> {
    /// The fit of the samples taken in so far.
    ///
    /// # Errors
    /// - [`Error::OutOfRange`] naming `"samples"`: fewer than 100 after the warm-up;
    /// - [`Error::NotExcited`] naming the parameter and what the log lacks: a range of speeds
    ///   (`"back_emf_constant"`), a reversal (`"coulomb_friction"`), an acceleration or
    ///   motion beyond the low-speed band (`"inertia"`), an excitation that tells a regressor
    ///   from the others, or a standard error within `max_relative_error`;
    /// - the error of [`MotorParams::validate`] if the fit is not a valid motor.
    ///
    /// A log that does not resolve L alone is not an error: see [`Identified::refused`].
    pub fn fit(&self) -> Result<Identified<T>, Error> {
        let n = self.electrical.rows();
        if n < MIN_SAMPLES {
            return Err(Error::OutOfRange {
                name: "samples",
                expected: "at least 100 after the warm-up",
            });
        }
        self.check_excitation()?;
        let e = self.fit_electrical()?;
        let m = self.fit_mechanical(&e)?;
        let (inductance, inductance_se, refused) = self.inductance(&e);
        let kt = e.back_emf;
        let motor = MotorParams {
            resistance: e.resistance,
            inductance,
            back_emf_constant: kt,
            torque_constant: kt,
            viscous_friction: m.theta[1],
            coulomb_friction: m.theta[2],
            inertia: m.theta[0],
        };
        motor.validate()?;
        let nf: T = c(f64::from(n));
        Ok(Identified {
            motor,
            std_error: MotorParams {
                resistance: e.se[0],
                inductance: inductance_se,
                back_emf_constant: e.se[1],
                torque_constant: e.se[1],
                viscous_friction: m.se[1],
                coulomb_friction: m.se[2],
                inertia: m.se[0],
            },
            residual_rms: [(e.residual / nf).sqrt(), (m.residual / nf).sqrt()],
            samples: n,
            refused,
        })
    }

    fn check_excitation(&self) -> Result<(), Error> {
        let p = &self.params;
        let (lo, hi) = self.speed_range;
        if hi - lo < p.min_speed_range {
            return Err(Error::NotExcited {
                parameter: "back_emf_constant",
                lacks: "a range of speeds (`min_speed_range`)",
            });
        }
        if !(hi > p.reversal_speed && lo < -p.reversal_speed) {
            return Err(Error::NotExcited {
                parameter: "coulomb_friction",
                lacks: "a reversal of the speed (beyond ±`reversal_speed`)",
            });
        }
        if self.peak_acceleration < p.min_acceleration {
            return Err(Error::NotExcited {
                parameter: "inertia",
                lacks: "an acceleration (|Q ω̇| above `min_acceleration`)",
            });
        }
        if self.moving < MIN_SAMPLES {
            return Err(Error::NotExcited {
                parameter: "inertia",
                lacks: "motion beyond the low-speed band (`low_speed_band`)",
            });
        }
        Ok(())
    }

    /// The electrical fit: θ = [R, Rρ, Kv] (L estimated) or [R, Kv] (L given), solved again
    /// with the γ (and, for a given L, the ρ) of the last pass.
    fn fit_electrical(&self) -> Result<Electrical<T>, Error> {
        let (one, z) = (T::one(), T::zero());
        let ts = self.params.sample_time;
        let p = if self.params.inductance.is_none() {
            3
        } else {
            2
        };
        let names: &[&'static str] = if p == 3 {
            &["resistance", "inductance", "back_emf_constant"]
        } else {
            &["resistance", "back_emf_constant"]
        };
        let mut rho = z;
        let mut last = None;
        for _ in 0..PASSES {
            if let (Some(l), Some((s, _))) = (self.params.inductance, &last) {
                let s: &super::lsq::Solution<T> = s;
                let a = (-(s.theta[0] * ts / l)).exp();
                rho = a / (one - a);
            }
            let gamma = factors(rho).2;
            let w = if p == 3 {
                [
                    [one, z, z, z],
                    [z, one, z, z],
                    [z, z, one, z],
                    [z, z, gamma, z],
                    [z, z, z, one],
                ]
            } else {
                [
                    [one, z, z, z],
                    [-rho, z, z, z],
                    [z, one, z, z],
                    [z, gamma, z, z],
                    [z, z, one, z],
                ]
            };
            let s = self
                .electrical
                .combine(&w)
                .solve(p, &[one, z][..4 - p])
                .ok_or(not_told_apart("resistance"))?;
            check_inflation(&s.inflation, names)?;
            if p == 3 {
                rho = -s.theta[1] / s.theta[0];
            }
            last = Some((s, w));
        }
        let (s, w) = last.ok_or(not_told_apart("resistance"))?;
        let cov = self
            .electrical_scores
            .covariance(&w, p, &s.theta, &s.inverse)
            .ok_or(not_told_apart("resistance"))?;
        let se = diagonal_se(&cov);
        let (r, kv) = (s.theta[0], p - 1);
        // ρ = −(Rρ)/R: gradient [Rρ/R², −1/R]
        let rho_var = if p == 3 {
            let (g0, g1) = (s.theta[1] / (r * r), -one / r);
            g0 * g0 * cov[(0, 0)] + c::<T>(2.0) * g0 * g1 * cov[(0, 1)] + g1 * g1 * cov[(1, 1)]
        } else {
            z
        };
        self.confident_electrical(Electrical {
            resistance: r,
            back_emf: s.theta[kv],
            se: [se[0], se[kv]],
            rho,
            rho_se: rho_var.max(z).sqrt(),
            residual: s.residual,
        })
    }

    fn confident_electrical(&self, e: Electrical<T>) -> Result<Electrical<T>, Error> {
        let limit = self.params.max_relative_error;
        if !(e.se[0] <= limit * e.resistance.abs()) {
            return Err(unconfident("resistance"));
        }
        if !(e.se[1] <= limit * e.back_emf.abs()) {
            return Err(unconfident("back_emf_constant"));
        }
        Ok(e)
    }

    /// The mechanical fit θ = [J, B, C] at Kt = Kv, the mean current ī = i + w Δ, and J's
    /// share Kt·Kv·γ·Ts/R of the mean current's back-EMF term.
    fn fit_mechanical(&self, e: &Electrical<T>) -> Result<Mechanical<T>, Error> {
        let (one, z) = (T::one(), T::zero());
        let (_, w, gamma) = factors(e.rho);
        let kt = e.back_emf;
        let map = |k: T, load: T| {
            [
                [one, z, z, z],
                [z, one, z, z],
                [z, z, one, z],
                [z, z, z, k],
                [z, z, z, k * w],
                [z, z, z, load],
            ]
        };
        let (wm, w1) = (map(kt, -one), map(one, z));
        let m = self.mechanical.combine(&wm).solve(3, &[one]);
        let m1 = self.mechanical.combine(&w1).solve(3, &[one]);
        let (m, m1) = m.zip(m1).ok_or(not_told_apart("inertia"))?;
        let names = ["inertia", "viscous_friction", "coulomb_friction"];
        check_inflation(&m.inflation, &names)?;
        let cov = self
            .mechanical_scores
            .covariance(&wm, 3, &m.theta, &m.inverse)
            .ok_or(not_told_apart("inertia"))?;
        let kv_var = e.se[1] * e.se[1];
        let se = Vector3::from_fn(|j, _| {
            (cov[(j, j)].max(z) + m1.theta[j] * m1.theta[j] * kv_var).sqrt()
        });
        let mut theta = m.theta;
        theta[0] += kt * e.back_emf * gamma * self.params.sample_time / e.resistance;
        let limit = self.params.max_relative_error;
        for (j, name) in names.iter().enumerate() {
            if !(se[j] <= limit * theta[j].abs()) {
                return Err(unconfident(name));
            }
        }
        Ok(Mechanical {
            theta,
            se,
            residual: m.residual,
        })
    }

    /// L, its standard error and the refusal: L = R Ts / ln(1 + 1/ρ) where ρ stands out
    /// from twice its standard error and L's is within `max_inductance_error`; otherwise the
    /// largest L the log allows (ρ + 2σ_ρ) and the refusal.
    fn inductance(&self, e: &Electrical<T>) -> (T, T, Option<Error>) {
        if let Some(l) = self.params.inductance {
            return (l, T::zero(), None);
        }
        let ts = self.params.sample_time;
        let two: T = c(2.0);
        let of = |rho: T| e.resistance * ts * factors(rho).0;
        let l = of(e.rho);
        // dL/dρ = R Ts / (ln(1 + 1/ρ))² / (ρ (1 + ρ))
        let tau = factors(e.rho).0;
        let slope = e.resistance * ts * tau * tau / (e.rho * (T::one() + e.rho));
        let l_se = (slope * e.rho_se).abs();
        if e.rho > two * e.rho_se && l_se <= self.params.max_inductance_error * l && l > T::zero() {
            return (l, l_se, None);
        }
        let bound = of(e.rho.max(T::zero()) + two * e.rho_se);
        let bound = if bound > T::zero() {
            bound
        } else {
            e.resistance * ts
        };
        (
            bound,
            bound,
            Some(Error::NotExcited {
                parameter: "inductance",
                lacks: "a winding slow enough to show at the sample time (ρ = a/(1 − a) within its error of 0)",
            }),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_factors_run_from_a_fast_winding_to_a_slow_one() {
        assert_eq!(factors(0.0_f64), (0.0, 0.0, 0.5));
        // τe = Ts: a = e^−1
        let a = (-1.0_f64).exp();
        let (tau, w, g) = factors(a / (1.0 - a));
        approx::assert_relative_eq!(tau, 1.0, max_relative = 1e-12);
        assert!(w > 0.0 && w < 0.5 && g > 0.0 && g < 0.5, "{w} {g}");
        // slow: the trapezoid, and the series meets the closed form at ρ = 20
        let (_, w, g) = factors(1e6_f64);
        approx::assert_relative_eq!(w, 0.5, max_relative = 1e-6);
        assert!(g < 1e-7);
        let (_, w_below, g_below) = factors(20.0_f64 - 1e-9);
        let (_, w_above, g_above) = factors(20.0_f64 + 1e-9);
        approx::assert_relative_eq!(w_below, w_above, max_relative = 1e-7);
        approx::assert_relative_eq!(g_below, g_above, max_relative = 1e-5);
    }
}
