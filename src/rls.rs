//! Recursive least squares with exponential forgetting and a bounded covariance.
//!
//! ```text
//! model:      y[k] = φ[k]ᵀ θ + e[k]                       (N regressors φ, N parameters θ)
//! gain:       K = P φ / (λ + φᵀ P φ)
//! update:     θ ← θ + K (y − φᵀ θ)
//!             P ← (P − K (P φ)ᵀ) / λ                       (λ in (0, 1]: forgetting)
//! bound:      if trace P > P_max:  P ← P · P_max / trace P (no wind-up when φ is not exciting)
//! start:      θ = 0, P = p0 · I
//! ```
//!
//! With forgetting, the covariance grows in the directions the regressors do not excite (a
//! constant speed excites only one combination of an offset and a slope); the bound on its
//! trace stops that growth, so an estimator left running for hours on a steady signal does not
//! wind up and jump at the next excitation. The memory is about 1/(1 − λ) samples.

use crate::error::{Error, finite, positive, within};
use crate::real::{Real, finite_fast};
use crate::step::TwoPhase;

/// Settings of an [`Rls`] estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct RlsParams<T> {
    /// Forgetting factor λ, in (0, 1] (1: no forgetting).
    pub forgetting: T,
    /// Initial covariance p0 (P = p0·I), > 0: large for a fast start from θ = 0.
    pub initial_covariance: T,
    /// Largest trace of P, ≥ N·p0 is not required but P starts below it.
    pub max_covariance: T,
}

impl<T: Real> RlsParams<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonPositive`] or [`Error::OutOfRange`] naming `"forgetting"` (not in
    /// (0, 1]); [`Error::NonPositive`] or [`Error::NonFinite`] naming `"initial_covariance"`
    /// or `"max_covariance"`.
    pub fn validate(&self) -> Result<(), Error> {
        let f = positive(self.forgetting, "forgetting")?;
        within(f, T::zero(), T::one(), "forgetting", "in (0, 1]")?;
        positive(self.initial_covariance, "initial_covariance")?;
        positive(self.max_covariance, "max_covariance")?;
        Ok(())
    }
}

/// Everything one [`Rls::step`] computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RlsOutput<T> {
    /// The prediction φᵀθ before the update.
    pub prediction: T,
    /// The prediction error y − φᵀθ before the update.
    pub error: T,
    /// The trace of P after the update (and the bound).
    pub covariance_trace: T,
}

/// The running state of an [`Rls`] estimator.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RlsState<T, const N: usize> {
    /// The parameter estimate θ.
    pub theta: [T; N],
    /// The covariance P (symmetric).
    pub covariance: [[T; N]; N],
}

/// A recursive least-squares estimator of `N` parameters (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{Rls, RlsParams};
/// let p = RlsParams { forgetting: 1.0_f64, initial_covariance: 1e6, max_covariance: 1e7 };
/// let mut rls = Rls::<f64, 2>::new(p)?;
/// // y = 0.5 + 2 x, sampled at x = 0, 1, 2, 3
/// for x in [0.0, 1.0, 2.0, 3.0] {
///     rls.step(&[1.0, x], 0.5 + 2.0 * x)?;
/// }
/// approx::assert_relative_eq!(rls.theta()[0], 0.5, max_relative = 1e-4);
/// approx::assert_relative_eq!(rls.theta()[1], 2.0, max_relative = 1e-4);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Rls<T, const N: usize> {
    params: RlsParams<T>,
    inv_lambda: T,
    theta: [T; N],
    p: [[T; N]; N],
}

impl<T: Real, const N: usize> Rls<T, N> {
    /// Validates `params` and starts at θ = 0, P = p0·I.
    ///
    /// # Errors
    /// See [`RlsParams::validate`].
    pub fn new(params: RlsParams<T>) -> Result<Self, Error> {
        params.validate()?;
        let mut s = Self {
            params,
            inv_lambda: finite(T::one() / params.forgetting, "forgetting")?,
            theta: [T::zero(); N],
            p: [[T::zero(); N]; N],
        };
        s.reset();
        Ok(s)
    }

    /// The prediction φᵀθ.
    #[inline(always)]
    pub fn predict(&self, phi: &[T; N]) -> T {
        let mut y = T::zero();
        for (t, f) in self.theta.iter().zip(phi) {
            y += *t * *f;
        }
        y
    }

    /// One update with regressors `phi` and measurement `y`.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"sample"` if a regressor or `y` is not finite (or the
    /// update overflows); the state is then unchanged.
    #[inline]
    pub fn step(&mut self, phi: &[T; N], y: T) -> Result<RlsOutput<T>, Error> {
        TwoPhase::step(self, &(*phi, y))
    }

    /// The update's arithmetic without the check: the new state and the output.
    #[inline(always)]
    pub(crate) fn compute(&self, phi: &[T; N], y: T) -> (RlsState<T, N>, RlsOutput<T>) {
        let prediction = self.predict(phi);
        let error = y - prediction;
        // P φ
        let mut pf = [T::zero(); N];
        for (i, row) in self.p.iter().enumerate() {
            let mut s = T::zero();
            for (a, f) in row.iter().zip(phi) {
                s += *a * *f;
            }
            pf[i] = s;
        }
        let mut fpf = T::zero();
        for (a, f) in pf.iter().zip(phi) {
            fpf += *a * *f;
        }
        let inv_den = T::one() / (self.params.forgetting + fpf);
        let mut theta = self.theta;
        let mut k = [T::zero(); N];
        for i in 0..N {
            k[i] = pf[i] * inv_den;
            theta[i] += k[i] * error;
        }
        let mut p = self.p;
        let mut trace = T::zero();
        for i in 0..N {
            for j in i..N {
                let v = (self.p[i][j] - k[i] * pf[j]) * self.inv_lambda;
                p[i][j] = v;
                p[j][i] = v;
            }
            trace += p[i][i];
        }
        // a trace that overflowed is left as it is, so the step is refused
        if trace > self.params.max_covariance && trace.is_finite() {
            let s = self.params.max_covariance / trace;
            for row in p.iter_mut() {
                for v in row.iter_mut() {
                    *v *= s;
                }
            }
            trace = self.params.max_covariance;
        }
        (
            RlsState {
                theta,
                covariance: p,
            },
            RlsOutput {
                prediction,
                error,
                covariance_trace: trace,
            },
        )
    }

    /// Takes in a state from [`compute`](Self::compute) that was checked.
    #[inline(always)]
    pub(crate) fn commit(&mut self, next: &RlsState<T, N>) {
        self.theta = next.theta;
        self.p = next.covariance;
    }

    /// The parameter estimate θ.
    pub fn theta(&self) -> &[T; N] {
        &self.theta
    }

    /// Back to θ = 0, P = p0·I.
    pub fn reset(&mut self) {
        self.theta = [T::zero(); N];
        for (i, row) in self.p.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = if i == j {
                    self.params.initial_covariance
                } else {
                    T::zero()
                };
            }
        }
    }

    /// The running state.
    pub fn state(&self) -> RlsState<T, N> {
        RlsState {
            theta: self.theta,
            covariance: self.p,
        }
    }

    /// The settings.
    pub fn params(&self) -> &RlsParams<T> {
        &self.params
    }
}

/// Σ x, for one finiteness test over an array.
#[inline(always)]
pub(crate) fn sum<T: Real, const N: usize>(x: &[T; N]) -> T {
    x.iter().fold(T::zero(), |a, &b| a + b)
}

/// The estimator's [`step`](Rls::step) in [`TwoPhase`] form: input `(φ, y)`, evaluation the
/// next [`RlsState`] with the [`RlsOutput`], output the latter.
///
/// ```text
/// e = y − φᵀθ,   K = Pφ/(λ + φᵀPφ),   θ ← θ + K e,   P ← (P − K φᵀP)/λ;   check: tr P + e + Σθ finite
/// ```
///
/// ```
/// use terrain_observer::{Error, Rls, RlsParams, TwoPhase};
/// let p = RlsParams { forgetting: 1.0_f64, initial_covariance: 1e6, max_covariance: 1e9 };
/// let est = Rls::<f64, 1>::new(p)?;
/// // one sample y = 2·φ at φ = 1 from P = 1e6: θ = 2·1e6/(1 + 1e6)
/// let (next, out) = est.compute(&([1.0], 2.0));
/// approx::assert_relative_eq!(next.theta[0], 2e6 / (1.0 + 1e6), max_relative = 1e-12);
/// assert_eq!(out.error, 2.0);
/// let bad = ([f64::NAN], 2.0);
/// assert_eq!(est.check(&bad, &est.compute(&bad)), Err(Error::NonFinite { name: "sample" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real, const N: usize> TwoPhase for Rls<T, N> {
    type Input = ([T; N], T);
    type Eval = (RlsState<T, N>, RlsOutput<T>);
    type Output = RlsOutput<T>;
    type State = RlsState<T, N>;

    #[inline(always)]
    fn compute(&self, (phi, y): &([T; N], T)) -> (RlsState<T, N>, RlsOutput<T>) {
        Rls::compute(self, phi, *y)
    }

    #[inline(always)]
    fn check(
        &self,
        _: &([T; N], T),
        (next, out): &(RlsState<T, N>, RlsOutput<T>),
    ) -> Result<(), Error> {
        if finite_fast(out.covariance_trace + out.error + sum(&next.theta)) {
            Ok(())
        } else {
            Err(Error::NonFinite { name: "sample" })
        }
    }

    #[inline(always)]
    fn commit(&mut self, (next, _): &(RlsState<T, N>, RlsOutput<T>)) {
        Rls::commit(self, next);
    }

    #[inline(always)]
    fn output((_, out): &(RlsState<T, N>, RlsOutput<T>)) -> RlsOutput<T> {
        *out
    }

    fn state(&self) -> RlsState<T, N> {
        Rls::state(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(forgetting: f64) -> RlsParams<f64> {
        RlsParams {
            forgetting,
            initial_covariance: 1e4,
            max_covariance: 1e5,
        }
    }

    #[test]
    fn it_finds_the_parameters_of_an_exact_linear_model() {
        let p = RlsParams {
            initial_covariance: 1e8,
            max_covariance: 1e9,
            ..params(1.0)
        };
        let mut rls = Rls::<f64, 3>::new(p).unwrap();
        for k in 0..200 {
            let x = f64::from(k) * 0.05;
            let phi = [1.0, x.sin(), x * x];
            rls.step(&phi, 0.3 - 1.5 * phi[1] + 0.02 * phi[2]).unwrap();
        }
        let t = rls.theta();
        assert!((t[0] - 0.3).abs() < 1e-6, "{t:?}");
        assert!((t[1] + 1.5).abs() < 1e-6, "{t:?}");
        assert!((t[2] - 0.02).abs() < 1e-8, "{t:?}");
    }

    #[test]
    fn forgetting_follows_a_change_of_the_parameters() {
        let mut rls = Rls::<f64, 1>::new(params(0.99)).unwrap();
        for _ in 0..500 {
            rls.step(&[1.0], 2.0).unwrap();
        }
        for _ in 0..500 {
            rls.step(&[1.0], 3.0).unwrap();
        }
        assert!((rls.theta()[0] - 3.0).abs() < 1e-2);
    }

    #[test]
    fn the_covariance_stays_bounded_without_excitation() {
        // a constant regressor excites one direction of two: P grows in the other until the
        // bound holds it
        let mut rls = Rls::<f64, 2>::new(params(0.99)).unwrap();
        let mut last = 0.0;
        for _ in 0..100_000 {
            last = rls.step(&[1.0, 1.0], 1.0).unwrap().covariance_trace;
        }
        assert!(last <= 1e5 * (1.0 + 1e-12), "{last}");
        let s = rls.state();
        assert!(s.covariance[0][0].is_finite() && s.covariance[0][1].is_finite());
        // and it still fits what it sees
        approx::assert_relative_eq!(rls.predict(&[1.0, 1.0]), 1.0, max_relative = 1e-9);
    }

    #[test]
    fn a_bad_sample_and_bad_settings_are_refused_by_name() {
        let mut rls = Rls::<f64, 2>::new(params(0.999)).unwrap();
        rls.step(&[1.0, 2.0], 3.0).unwrap();
        assert_eq!(
            rls.step(&[f64::NAN, 2.0], 3.0),
            Err(Error::NonFinite { name: "sample" })
        );
        assert_eq!(
            rls.step(&[1.0, 2.0], f64::INFINITY),
            Err(Error::NonFinite { name: "sample" })
        );
        assert_eq!(
            Rls::<f64, 2>::new(params(0.0)),
            Err(Error::NonPositive { name: "forgetting" })
        );
        assert!(matches!(
            Rls::<f64, 2>::new(params(1.5)),
            Err(Error::OutOfRange {
                name: "forgetting",
                ..
            })
        ));
    }
}
