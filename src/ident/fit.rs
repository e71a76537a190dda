//! The fit of a [`MotorIdentifier`]'s samples: the excitation checks, the electrical fit with
//! its sampled-model factors, the mechanical fit at the electrical Kt, and their standard
//! errors (see the [module docs](super)).

use nalgebra::{Matrix4, Vector4};

use super::hac::Resampled;
use super::{Identified, MIN_SAMPLES, MotorIdentifier};
use crate::error::Error;
use crate::motor::MotorParams;
use crate::real::{Real, c, is_nan};

/// A regressor whose variance inflation is above this is not told apart from the others.
const MAX_INFLATION: f64 = 1e6;

/// The smallest ρ = a/(1 − a) the fit takes L from: a = e^(−2), τe = Ts/2. Below it a step's
/// response has died within the period to less than a seventh, and the sampled model's
/// approximations, not the noise, set the error of ρ: on the study's dev seeds, windings of
/// τe = 0.03 ms showed ρ up to 0.1 with a standard error a tenth of that.
const MIN_RHO: f64 = 0.157;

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
    let positive = rho > T::zero();
    if !positive {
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

/// The electrical fit: R, Kv with their standard errors, and the winding's factors.
struct Electrical<T> {
    resistance: T,
    back_emf: T,
    /// standard errors of R and Kv
    se: [T; 2],
    /// ρ = a/(1 − a) and its standard error (from the fit of all four terms)
    rho: T,
    rho_se: T,
    /// γ and its standard error (0 when it follows from ρ)
    gamma: T,
    gamma_se: T,
    /// whether ρ stands out from twice its standard error (τe from ρ, else from γ)
    resolved: bool,
    residual: T,
    /// the jackknife's fits of [R, Kv, γ] (no blocks where it cannot be formed)
    without: Resampled<T>,
}

/// The mechanical fit at the electrical Kt.
struct Mechanical<T> {
    /// J, B, C
    theta: Vector4<T>,
    se: Vector4<T>,
    residual: T,
}

/// A solved electrical fit, its covariance and its jackknife's fits.
type Solved<T> = (super::lsq::Solution<T>, Matrix4<T>, Resampled<T>);

fn not_told_apart(parameter: &'static str) -> Error {
    Error::NotExcited {
        parameter,
        lacks: "an excitation that tells it from the other terms",
    }
}

fn unconfident(parameter: &'static str) -> Error {
    Error::NotExcited {
        parameter,
        lacks: "the excitation (or a log the model fits) for a standard error within `max_relative_error`",
    }
}

fn check_inflation<T: Real>(inflation: &Vector4<T>, names: &[&'static str]) -> Result<(), Error> {
    let limit: T = c(MAX_INFLATION);
    for (j, name) in names.iter().enumerate() {
        if inflation[j] > limit || is_nan(inflation[j]) {
            return Err(not_told_apart(name));
        }
    }
    Ok(())
}

/// Whether a standard error `se` is within `limit` of the value `x` (false for NaN).
fn within<T: Real>(se: T, limit: T, x: T) -> bool {
    se <= limit * x.abs()
}

fn diagonal_se<T: Real>(cov: &Matrix4<T>) -> Vector4<T> {
    Vector4::from_fn(|j, _| cov[(j, j)].max(T::zero()).sqrt())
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

    /// A fit of the electrical columns combined by `w` (p regressors, then V̄), its
    /// covariance (the jackknife's, or the HAC sandwich's where it cannot be formed) and its
    /// delete-one-block fits.
    fn electrical_solve(&self, w: &[[T; 5]; 5], p: usize) -> Result<Solved<T>, Error> {
        let (one, z) = (T::one(), T::zero());
        let weights = [one, z, z, z];
        let s = self
            .electrical
            .combine(w)
            .solve(p, &weights[..5 - p])
            .ok_or(not_told_apart("resistance"))?;
        let without = self.electrical_scores.resample(w, p);
        let cov = without
            .as_ref()
            .map(Resampled::covariance)
            .or_else(|| {
                self.electrical_scores
                    .covariance(w, p, &s.theta, &s.inverse)
            })
            .ok_or(not_told_apart("resistance"))?;
        let without = without.unwrap_or_else(Resampled::none);
        Ok((s, cov, without))
    }

    /// The electrical fit. L estimated: first all four terms, θ = [R, −Rρ, Kv, Kv γ]; where ρ
    /// is above `MIN_RHO` (a winding slower than Ts/2), again with γ = γ(ρ) (four passes, ρ
    /// from the last); else ρ = 0 and γ free. L given: θ = [R, Kv] with ρ and γ from L and the R of
    /// the last pass.
    fn fit_electrical(&self) -> Result<Electrical<T>, Error> {
        let (mut out, slow) = self.electrical_start()?;
        if self.params.inductance.is_none() && !slow {
            return self.fit_fast_winding(out);
        }
        let p = if self.params.inductance.is_none() {
            3
        } else {
            2
        };
        let ((s, cov, mut without), rho) = self.electrical_passes(p, out.rho)?;
        self.jackknife_terms(&mut without, p);
        out.without = without;
        let two: T = c(2.0);
        let se = diagonal_se(&cov);
        let kv = p - 1;
        out.resistance = s.theta[0];
        out.back_emf = s.theta[kv];
        out.se = [se[0], se[kv]];
        out.rho = rho;
        out.gamma = factors(rho).2;
        // γ's standard error through ρ's (the secant over ±σ_ρ)
        let rho_se = out.rho_se;
        let (lo, hi) = (factors(rho - rho_se).2, factors(rho + rho_se).2);
        out.gamma_se = (hi - lo).abs() / two;
        out.residual = s.residual;
        self.confident_electrical(out)
    }

    /// The electrical fit's first step: all four terms free, R, ρ = −θ₁/R and ρ's standard
    /// error through the covariance of (R, θ₁); whether the winding is slow (ρ above
    /// [`MIN_RHO`], L unknown) and whether ρ is resolved (above twice its standard error).
    fn electrical_start(&self) -> Result<(Electrical<T>, bool), Error> {
        let (one, z) = (T::one(), T::zero());
        let two: T = c(2.0);
        let e = |i: usize, j: usize| if i == j { one } else { z };
        let full: [[T; 5]; 5] = core::array::from_fn(|i| core::array::from_fn(|j| e(i, j)));
        let (s, cov, _) = self.electrical_solve(&full, 4)?;
        check_inflation(
            &s.inflation,
            &["resistance", "inductance", "back_emf_constant"][..],
        )?;
        let r = s.theta[0];
        let (g0, g1) = (s.theta[1] / (r * r), -one / r);
        let rho_var = g0 * g0 * cov[(0, 0)] + two * g0 * g1 * cov[(0, 1)] + g1 * g1 * cov[(1, 1)];
        let (rho, rho_se) = (-s.theta[1] / r, rho_var.max(z).sqrt());
        // a winding slower than Ts/2 keeps ρ in the fit even where ρ is uncertain (forcing
        // ρ = 0 there would be a model error); L is taken only where ρ is resolved
        let slow = self.params.inductance.is_none() && rho > c(MIN_RHO);
        let resolved = slow && rho > two * rho_se;
        let out = Electrical {
            resistance: r,
            back_emf: s.theta[2],
            se: [z, z],
            rho,
            rho_se,
            gamma: z,
            gamma_se: z,
            resolved,
            residual: s.residual,
            without: Resampled::none(),
        };
        Ok((out, slow))
    }

    /// The electrical fit's [`PASSES`] passes over the sampled-model factors from `rho`: with
    /// `p` = 3 terms θ = [R, −Rρ, Kv] (L unknown, ρ refitted each pass), with `p` = 2
    /// θ = [R, Kv] (L given, ρ from R each pass); the last pass's solution and ρ.
    fn electrical_passes(&self, p: usize, mut rho: T) -> Result<(Solved<T>, T), Error> {
        let (one, z) = (T::one(), T::zero());
        let ts = self.params.sample_time;
        let mut last = None;
        for _ in 0..PASSES {
            if let (Some(l), Some((s, _, _))) = (self.params.inductance, &last) {
                let s: &super::lsq::Solution<T> = s;
                let a = (-(s.theta[0] * ts / l)).exp();
                rho = a / (one - a);
            }
            let gamma = factors(rho).2;
            let w = if p == 3 {
                [
                    [one, z, z, z, z],
                    [z, one, z, z, z],
                    [z, z, one, z, z],
                    [z, z, gamma, z, z],
                    [z, z, z, one, z],
                ]
            } else {
                [
                    [one, z, z, z, z],
                    [-rho, z, z, z, z],
                    [z, one, z, z, z],
                    [z, gamma, z, z, z],
                    [z, z, one, z, z],
                ]
            };
            let (s, cov, without) = self.electrical_solve(&w, p)?;
            check_inflation(
                &s.inflation,
                &["resistance", "inductance", "back_emf_constant"][..p],
            )?;
            if p == 3 {
                rho = -s.theta[1] / s.theta[0];
            }
            last = Some((s, cov, without));
        }
        let solved = last.ok_or(not_told_apart("resistance"))?;
        Ok((solved, rho))
    }

    /// Each jackknife fit of the `p`-term passes (and their centre) as [R, Kv, γ, 0], γ from
    /// the fit's own ρ (from its R with L given, else −θ₁/θ₀).
    fn jackknife_terms(&self, without: &mut Resampled<T>, p: usize) {
        let (one, z) = (T::one(), T::zero());
        let ts = self.params.sample_time;
        let of = |t: &Vector4<T>| {
            let rho_b = match self.params.inductance {
                Some(l) => {
                    let a = (-(t[0] * ts / l)).exp();
                    a / (one - a)
                }
                None => -t[1] / t[0],
            };
            Vector4::new(t[0], t[p - 1], factors(rho_b).2, z)
        };
        without.centre = of(&without.centre);
        for t in without.fits.iter_mut().take(without.blocks) {
            *t = of(t);
        }
    }

    /// The electrical fit of a winding faster than the sample time: ρ = 0, θ = [R, Kv, Kv γ].
    fn fit_fast_winding(&self, mut out: Electrical<T>) -> Result<Electrical<T>, Error> {
        let (one, z) = (T::one(), T::zero());
        let two: T = c(2.0);
        let w = [
            [one, z, z, z, z],
            [z, z, z, z, z],
            [z, one, z, z, z],
            [z, z, one, z, z],
            [z, z, z, one, z],
        ];
        let (s, cov, mut without) = self.electrical_solve(&w, 3)?;
        check_inflation(
            &s.inflation,
            &["resistance", "back_emf_constant", "inductance"][..],
        )?;
        let of = |t: &Vector4<T>| Vector4::new(t[0], t[1], t[2] / t[1], z);
        without.centre = of(&without.centre);
        for t in without.fits.iter_mut().take(without.blocks) {
            *t = of(t);
        }
        out.without = without;
        let se = diagonal_se(&cov);
        let (kv, kg) = (s.theta[1], s.theta[2]);
        // γ = (Kv γ)/Kv: gradient [−Kvγ/Kv², 1/Kv]
        let (h0, h1) = (-kg / (kv * kv), one / kv);
        let g_var = h0 * h0 * cov[(1, 1)] + two * h0 * h1 * cov[(1, 2)] + h1 * h1 * cov[(2, 2)];
        out.resistance = s.theta[0];
        out.back_emf = kv;
        out.se = [se[0], se[1]];
        out.rho = z;
        out.gamma = kg / kv;
        out.gamma_se = g_var.max(z).sqrt();
        out.residual = s.residual;
        self.confident_electrical(out)
    }

    fn confident_electrical(&self, e: Electrical<T>) -> Result<Electrical<T>, Error> {
        let limit = self.params.max_relative_error;
        if !within(e.se[0], limit, e.resistance) {
            return Err(unconfident("resistance"));
        }
        if !within(e.se[1], limit, e.back_emf) {
            return Err(unconfident("back_emf_constant"));
        }
        Ok(e)
    }

    /// The mechanical fit θ = [J, B, C] at Kt = Kv, the mean current ī = i + w Δ, and J's
    /// share Kt·Kv·γ·Ts/R of the mean current's back-EMF term.
    fn fit_mechanical(&self, e: &Electrical<T>) -> Result<Mechanical<T>, Error> {
        let (one, z) = (T::one(), T::zero());
        let gamma = e.gamma;
        let w = c::<T>(0.5) - gamma;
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
        // the fit of Kt·Δ alone: how θ moves with w
        let wd = [
            [one, z, z, z],
            [z, one, z, z],
            [z, z, one, z],
            [z, z, z, z],
            [z, z, z, kt],
            [z, z, z, z],
        ];
        let m = self.mechanical.combine(&wm).solve(3, &[one]);
        let m1 = self.mechanical.combine(&w1).solve(3, &[one]);
        let md = self.mechanical.combine(&wd).solve(3, &[one]);
        let ((m, m1), md) = m.zip(m1).zip(md).ok_or(not_told_apart("inertia"))?;
        let names = ["inertia", "viscous_friction", "coulomb_friction"];
        check_inflation(&m.inflation, &names)?;
        let cov = self
            .mechanical_scores
            .jackknife(&wm, 3)
            .or_else(|| {
                self.mechanical_scores
                    .covariance(&wm, 3, &m.theta, &m.inverse)
            })
            .ok_or(not_told_apart("inertia"))?;
        let kv_var = e.se[1] * e.se[1];
        let g_var = e.gamma_se * e.gamma_se;
        // J's share of the mean current's back-EMF term, and its slope in γ
        let ts = self.params.sample_time;
        let share = kt * e.back_emf * ts / e.resistance;
        let se = match self.joint_jackknife(e) {
            Some(joint) => diagonal_se(&joint),
            None => Vector4::from_fn(|j, _| {
                // dθ_j/dγ = −(θ_j of Kt·Δ) (w = ½ − γ), plus J's share
                let slope = if j == 0 { share } else { z } - md.theta[j];
                (cov[(j, j)].max(z) + m1.theta[j] * m1.theta[j] * kv_var + slope * slope * g_var)
                    .sqrt()
            }),
        };
        let mut theta = m.theta;
        theta[0] += share * gamma;
        let limit = self.params.max_relative_error;
        for (j, name) in names.iter().enumerate() {
            if !within(se[j], limit, theta[j]) {
                return Err(unconfident(name));
            }
        }
        Ok(Mechanical {
            theta,
            se,
            residual: m.residual,
        })
    }

    /// The jackknife covariance of [J, B, C] through both equations: the mechanical fit
    /// without block b at the Kt = Kv, γ and R of the electrical fit without the same block,
    /// θ_(−b) = Kt_(−b)·(θ_i + (½ − γ_(−b))·θ_Δ)_(−b) − θ_load,(−b) plus J's share
    /// Kt Kv γ Ts/R, each fit's deviation corrected for its equation's block leverage
    /// ([`BlockScores::resample`](super::hac::BlockScores::resample)). The current noise
    /// enters Kv and the mechanical fit together, so their errors are correlated; adding Kv's
    /// share as if independent overstates the standard errors of B and C. `None` where the
    /// two equations' blocks differ or a fit is singular (the caller then adds the shares).
    fn joint_jackknife(&self, e: &Electrical<T>) -> Option<Matrix4<T>> {
        let (one, z) = (T::one(), T::zero());
        let el = &e.without;
        let blocks = el.blocks;
        if blocks < 3 || self.mechanical_scores.count() != blocks {
            return None;
        }
        // the mechanical fit of one right-hand side: column 3 (i), 4 (Δ) or 5 (T_load)
        let rhs = |r: usize| {
            let mut w = [[z; 4]; 6];
            w[0][0] = one;
            w[1][1] = one;
            w[2][2] = one;
            w[r][3] = one;
            self.mechanical_scores.resample(&w, 3)
        };
        let (current, step, load) = (rhs(3)?, rhs(4)?, rhs(5)?);
        let ts = self.params.sample_time;
        let half: T = c(0.5);
        let joint = |e: &Vector4<T>, i: &Vector4<T>, d: &Vector4<T>, l: &Vector4<T>| {
            let [r, kv, gamma] = [e[0], e[1], e[2]];
            let mut t = (i + d * (half - gamma)) * kv - l;
            t[0] += kv * kv * ts * gamma / r;
            t
        };
        let mut out = Resampled::none();
        out.blocks = blocks;
        out.centre = joint(&el.centre, &current.centre, &step.centre, &load.centre);
        for (b, t) in out.fits.iter_mut().enumerate().take(blocks) {
            *t = joint(&el.fits[b], &current.fits[b], &step.fits[b], &load.fits[b]);
        }
        Some(out.covariance())
    }

    /// L, its standard error and the refusal. Where ρ is resolved (above twice its standard
    /// error and `MIN_RHO`), L = R Ts / ln(1 + 1/ρ), refused if its standard error is above
    /// `max_inductance_error` of it (L and its standard error are then still the estimate's).
    /// A faster winding is refused (the current's lag behind the back-EMF, τe/Ts = ½ − γ, is
    /// fitted, but its error is set by the sampled model's approximations): L is then the
    /// largest value the log allows, at ρ + 2σ_ρ.
    fn inductance(&self, e: &Electrical<T>) -> (T, T, Option<Error>) {
        if let Some(l) = self.params.inductance {
            return (l, T::zero(), None);
        }
        let rts = e.resistance * self.params.sample_time;
        let two: T = c(2.0);
        let max = self.params.max_inductance_error;
        let of = |rho: T| rts * factors(rho).0;
        let refusal = Error::NotExcited {
            parameter: "inductance",
            lacks: "a winding slow enough to show at the sample time (its standard error within `max_inductance_error`)",
        };
        if e.resolved && e.rho > T::zero() {
            // dL/dρ = R Ts / (ln(1 + 1/ρ))² / (ρ (1 + ρ))
            let tau = factors(e.rho).0;
            let slope = rts * tau * tau / (e.rho * (T::one() + e.rho));
            let (l, l_se) = (of(e.rho), (slope * e.rho_se).abs());
            let taken = l > two * l_se && l_se <= max * l;
            return (l, l_se, (!taken).then_some(refusal));
        }
        let bound = of(e.rho.max(T::zero()) + two * e.rho_se);
        let bound = if bound > T::zero() { bound } else { rts };
        (bound, bound, Some(refusal))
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
