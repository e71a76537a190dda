//! Continuous and discrete linear state-space models and their discretisation.
//!
//! ```text
//! continuous:  ẋ = A x + B u,        y = C x + D u
//! discrete:    x[k+1] = Ad x[k] + Bd u[k],   y[k] = Cd x[k] + Dd u[k]
//! ```
//!
//! The four methods follow `scipy.signal.cont2discrete` exactly (same matrices, including
//! `Cd` and `Dd`), so results can be checked against it:
//!
//! ```text
//! zero-order hold   Ad = e^(A Ts),  Bd = ∫₀^Ts e^(A τ) dτ · B,  Cd = C,  Dd = D
//! generalised bilinear (gbt) with α = ½ (Tustin), 0 (forward Euler), 1 (backward Euler):
//!                   M  = (I − α Ts A)⁻¹
//!                   Ad = M (I + (1 − α) Ts A),  Bd = M Ts B,  Cd = C M,  Dd = D + α C Bd
//! ```
//!
//! For every method, `x[k]` approximates the continuous state at `t = k·Ts` with the input held
//! constant over the sample (so a plant simulated with `Ad, Bd` has a physical state); `Cd, Dd`
//! complete scipy's input-output realisation of the same discrete transfer function.
//!
//! The matrix exponential is computed without `std` (scaling and squaring of a Taylor series
//! of `e^(A h)` and `∫₀^h e^(A τ) dτ` together), so the whole module works on a microcontroller.

use nalgebra::{SMatrix, SVector};

use crate::error::{Error, positive};
use crate::real::{Real, c, is_nan};

/// How a continuous model is turned into a discrete one (the `method` of
/// `scipy.signal.cont2discrete`).
///
/// | variant | scipy name | α (gbt) | stability |
/// |---|---|---|---|
/// | `ZeroOrderHold` | `zoh` | – | exact for piecewise-constant input; always stable |
/// | `Tustin` | `bilinear` | ½ | maps the left half-plane into the unit disc |
/// | `ForwardEuler` | `euler` | 0 | explicit: unstable if `Ts` is too long |
/// | `BackwardEuler` | `backward_diff` | 1 | implicit: always stable |
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Discretisation {
    /// Zero-order hold: exact for an input held constant over each sample.
    #[default]
    ZeroOrderHold,
    /// Tustin (bilinear, trapezoidal) transform, gbt α = ½.
    Tustin,
    /// Forward Euler (explicit), gbt α = 0.
    ForwardEuler,
    /// Backward Euler (implicit), gbt α = 1.
    BackwardEuler,
}

impl Discretisation {
    /// All four methods, for loops in tests and examples.
    pub const ALL: [Discretisation; 4] = [
        Discretisation::ZeroOrderHold,
        Discretisation::Tustin,
        Discretisation::ForwardEuler,
        Discretisation::BackwardEuler,
    ];

    /// The method's name in words, as errors report it.
    ///
    /// ```
    /// use terrain_observer::Discretisation;
    /// assert_eq!(Discretisation::ForwardEuler.name(), "forward Euler");
    /// ```
    pub fn name(self) -> &'static str {
        match self {
            Discretisation::ZeroOrderHold => "zero-order hold",
            Discretisation::Tustin => "Tustin",
            Discretisation::ForwardEuler => "forward Euler",
            Discretisation::BackwardEuler => "backward Euler",
        }
    }

    /// The gbt weight α, or `None` for the zero-order hold.
    ///
    /// ```
    /// use terrain_observer::Discretisation;
    /// assert_eq!(Discretisation::Tustin.alpha(), Some(0.5));
    /// assert_eq!(Discretisation::ZeroOrderHold.alpha(), None);
    /// ```
    pub fn alpha(self) -> Option<f64> {
        match self {
            Discretisation::ZeroOrderHold => None,
            Discretisation::Tustin => Some(0.5),
            Discretisation::ForwardEuler => Some(0.0),
            Discretisation::BackwardEuler => Some(1.0),
        }
    }
}

/// A continuous linear time-invariant model with `N` states, `M` inputs and `P` outputs.
///
/// ```text
/// ẋ = A x + B u,   y = C x + D u          A: N×N, B: N×M, C: P×N, D: P×M
/// ```
///
/// ```
/// use nalgebra::{Matrix1, Vector1};
/// use terrain_observer::{ContinuousStateSpace, Discretisation};
/// // ẋ = −x + u: the ZOH pole is e^(−Ts)
/// let sys = ContinuousStateSpace::new(
///     Matrix1::new(-1.0_f64), Matrix1::new(1.0), Matrix1::new(1.0), Matrix1::new(0.0));
/// let d = sys.discretise(0.1, Discretisation::ZeroOrderHold).unwrap();
/// approx::assert_relative_eq!(d.a[(0, 0)], (-0.1_f64).exp(), max_relative = 1e-15);
/// approx::assert_relative_eq!(d.b[(0, 0)], 1.0 - (-0.1_f64).exp(), max_relative = 1e-14);
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContinuousStateSpace<T: Real, const N: usize, const M: usize, const P: usize> {
    /// State matrix A (N×N).
    pub a: SMatrix<T, N, N>,
    /// Input matrix B (N×M).
    pub b: SMatrix<T, N, M>,
    /// Output matrix C (P×N).
    pub c: SMatrix<T, P, N>,
    /// Feed-through matrix D (P×M).
    pub d: SMatrix<T, P, M>,
}

/// A discrete linear time-invariant model produced by [`ContinuousStateSpace::discretise`].
///
/// ```text
/// x[k+1] = Ad x[k] + Bd u[k],   y[k] = Cd x[k] + Dd u[k]
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DiscreteStateSpace<T: Real, const N: usize, const M: usize, const P: usize> {
    /// State matrix Ad.
    pub a: SMatrix<T, N, N>,
    /// Input matrix Bd.
    pub b: SMatrix<T, N, M>,
    /// Output matrix Cd.
    pub c: SMatrix<T, P, N>,
    /// Feed-through matrix Dd.
    pub d: SMatrix<T, P, M>,
    /// Sample time Ts in seconds.
    pub sample_time: T,
    /// The method that produced it.
    pub method: Discretisation,
}

impl<T: Real, const N: usize, const M: usize, const P: usize> ContinuousStateSpace<T, N, M, P> {
    /// Builds a model from its four matrices.
    pub fn new(
        a: SMatrix<T, N, N>,
        b: SMatrix<T, N, M>,
        c: SMatrix<T, P, N>,
        d: SMatrix<T, P, M>,
    ) -> Self {
        Self { a, b, c, d }
    }

    /// Discretises the model with sample time `sample_time` (s) by `method`, with the
    /// conventions of `scipy.signal.cont2discrete` (see the [module docs](self)).
    ///
    /// # Errors
    /// - [`Error::NonFinite`] / [`Error::NonPositive`] naming `"sample_time"`, or
    ///   [`Error::NonFinite`] naming `"A"`, `"B"`, `"C"` or `"D"` for a non-finite entry;
    /// - [`Error::Singular`] if `I − α·Ts·A` cannot be inverted;
    /// - [`Error::Unstable`] if the continuous model is asymptotically stable but the discrete
    ///   one is not (only the explicit [`Discretisation::ForwardEuler`] can do this).
    pub fn discretise(
        &self,
        sample_time: T,
        method: Discretisation,
    ) -> Result<DiscreteStateSpace<T, N, M, P>, Error> {
        let ts = positive(sample_time, "sample_time")?;
        all_finite(&self.a, "A")?;
        all_finite(&self.b, "B")?;
        all_finite(&self.c, "C")?;
        all_finite(&self.d, "D")?;
        let (ad, integral) = exp_and_integral(&self.a, ts);
        let out = match method.alpha() {
            None => DiscreteStateSpace {
                a: ad,
                b: integral * self.b,
                c: self.c,
                d: self.d,
                sample_time: ts,
                method,
            },
            Some(alpha) => {
                let alpha: T = c(alpha);
                let eye = SMatrix::<T, N, N>::identity();
                let at = self.a * ts;
                let m = (eye - at * alpha).try_inverse().ok_or(Error::Singular {
                    name: "I - alpha Ts A",
                })?;
                let bd = m * self.b * ts;
                let out = DiscreteStateSpace {
                    a: m * (eye + at * (T::one() - alpha)),
                    b: bd,
                    c: self.c * m,
                    d: self.d + self.c * bd * alpha,
                    sample_time: ts,
                    method,
                };
                if !is_schur_stable(&out.a) && is_schur_stable(&ad) {
                    return Err(Error::Unstable {
                        method: method.name(),
                    });
                }
                out
            }
        };
        all_finite(&out.a, "Ad")?;
        all_finite(&out.b, "Bd")?;
        Ok(out)
    }

    /// The steady state `x_ss = −A⁻¹ B u` for a constant input, or `None` if `A` is singular.
    pub fn steady_state(&self, u: &SVector<T, M>) -> Option<SVector<T, N>> {
        self.a.try_inverse().map(|ai| -(ai * self.b * u))
    }

    /// Whether every pole has a negative real part (tested as: `e^(A·1 s)` has spectral
    /// radius below one; no eigen-decomposition needed).
    pub fn is_stable(&self) -> bool {
        is_schur_stable(&exp_and_integral(&self.a, T::one()).0)
    }
}

impl<T: Real, const N: usize, const M: usize, const P: usize> DiscreteStateSpace<T, N, M, P> {
    /// One step of the state equation, `Ad x + Bd u`.
    #[inline]
    pub fn next_state(&self, x: &SVector<T, N>, u: &SVector<T, M>) -> SVector<T, N> {
        self.a * x + self.b * u
    }

    /// The output equation, `Cd x + Dd u`.
    #[inline]
    pub fn output(&self, x: &SVector<T, N>, u: &SVector<T, M>) -> SVector<T, P> {
        self.c * x + self.d * u
    }

    /// The steady state `(I − Ad)⁻¹ Bd u` for a constant input, or `None` if `I − Ad` is
    /// singular (a pole at z = 1).
    pub fn steady_state(&self, u: &SVector<T, M>) -> Option<SVector<T, N>> {
        (SMatrix::<T, N, N>::identity() - self.a)
            .try_inverse()
            .map(|m| m * self.b * u)
    }

    /// Whether every pole lies strictly inside the unit circle.
    pub fn is_stable(&self) -> bool {
        is_schur_stable(&self.a)
    }
}

fn all_finite<T: Real, const R: usize, const C: usize>(
    m: &SMatrix<T, R, C>,
    name: &'static str,
) -> Result<(), Error> {
    if m.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(Error::NonFinite { name })
    }
}

/// Induced 1-norm (largest absolute column sum); NaN if any entry is NaN.
fn norm1<T: Real, const N: usize>(m: &SMatrix<T, N, N>) -> T {
    let mut best = T::zero();
    for col in m.column_iter() {
        let s = col.iter().fold(T::zero(), |acc, x| acc + x.abs());
        if is_nan(s) {
            return s;
        }
        if s > best {
            best = s;
        }
    }
    best
}

/// `ρ(M) < 1`, decided by repeated squaring: `ρ(M) ≤ ‖M^k‖^(1/k)` for every k, so one power
/// of norm below one proves stability; powers that keep a norm of at least one up to
/// k = 2^60 put ρ within about 1e-18 of one or above, which is treated as not stable.
fn is_schur_stable<T: Real, const N: usize>(m: &SMatrix<T, N, N>) -> bool {
    let mut p = *m;
    for _ in 0..60 {
        let n = norm1(&p);
        if !n.is_finite() {
            return false;
        }
        if n < T::one() {
            return true;
        }
        p = p * p;
    }
    false
}

/// `(e^(A h), ∫₀^h e^(A τ) dτ)` by scaling and squaring.
///
/// With `h' = h / 2^s` chosen so that `‖A h'‖₁ ≤ ½`, both are summed as Taylor series to
/// machine precision:
///
/// ```text
/// E = Σ (A h')^k / k!,   W = h' Σ (A h')^k / (k+1)!
/// ```
///
/// then doubled `s` times with `W(2h) = W(h) + E(h) W(h)` and `E(2h) = E(h)²`.
pub(crate) fn exp_and_integral<T: Real, const N: usize>(
    a: &SMatrix<T, N, N>,
    h: T,
) -> (SMatrix<T, N, N>, SMatrix<T, N, N>) {
    let half: T = c(0.5);
    let mut hs = h;
    let mut squarings = 0u32;
    while norm1(&(a * hs)) > half && squarings < 1100 {
        hs *= half;
        squarings += 1;
    }
    let x = a * hs;
    let eye = SMatrix::<T, N, N>::identity();
    let mut e = eye;
    let mut w = eye; // Σ X^k/(k+1)!, scaled by hs below
    let mut term = eye; // X^k / k!
    for k in 1..40u32 {
        term = term * x * (T::one() / c::<T>(f64::from(k)));
        let term_w = term * (T::one() / c::<T>(f64::from(k + 1)));
        e += term;
        w += term_w;
        if norm1(&term) <= T::default_epsilon() * c(1e-3) * norm1(&e) {
            break;
        }
    }
    let mut w = w * hs;
    for _ in 0..squarings {
        w += e * w;
        e = e * e;
    }
    (e, w)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use nalgebra::{Matrix2, Vector2};

    fn lightly_damped() -> Matrix2<f64> {
        Matrix2::new(0.0, 1.0, -400.0, -2.0)
    }

    #[test]
    fn exponential_matches_nalgebra_exp_for_an_oscillator() {
        let a = lightly_damped();
        for h in [1e-4, 1e-2, 0.3, 5.0] {
            let (e, _) = exp_and_integral(&a, h);
            let r = (a * h).exp();
            assert_relative_eq!(e, r, epsilon = 1e-13, max_relative = 1e-11);
        }
    }

    #[test]
    fn integral_of_the_exponential_solves_a_inverse_formula() {
        let a = lightly_damped();
        let h = 0.05;
        let (e, w) = exp_and_integral(&a, h);
        // A W = e^(A h) − I when A is invertible
        assert_relative_eq!(a * w, e - Matrix2::identity(), epsilon = 1e-13);
    }

    #[test]
    fn forward_euler_with_too_long_a_sample_is_refused() {
        let sys = ContinuousStateSpace::new(
            Matrix2::new(-1000.0, 0.0, 0.0, -1.0),
            Matrix2::identity(),
            Matrix2::identity(),
            Matrix2::zeros(),
        );
        assert!(sys.discretise(1.9e-3, Discretisation::ForwardEuler).is_ok());
        assert_eq!(
            sys.discretise(2.1e-3, Discretisation::ForwardEuler),
            Err(Error::Unstable {
                method: "forward Euler"
            })
        );
        for m in [
            Discretisation::ZeroOrderHold,
            Discretisation::Tustin,
            Discretisation::BackwardEuler,
        ] {
            assert!(sys.discretise(1.0, m).unwrap().is_stable());
        }
    }

    #[test]
    fn a_power_that_overflows_to_nan_is_not_taken_for_stable() {
        // the squares of this matrix reach inf − inf = NaN before they reach inf in norm
        let m = Matrix2::new(
            -9.25528486435187,
            1.960141602202701,
            -0.0233913553686681,
            1.0,
        );
        assert!(!is_schur_stable(&m));
        assert!(norm1(&Matrix2::new(f64::NAN, 0.0, 0.0, 0.0)).is_nan());
    }

    #[test]
    fn an_unstable_continuous_model_may_stay_unstable_under_forward_euler() {
        let sys = ContinuousStateSpace::new(
            Matrix2::new(1.0, 0.0, 0.0, -1.0),
            Matrix2::identity(),
            Matrix2::identity(),
            Matrix2::zeros(),
        );
        assert!(!sys.is_stable());
        let d = sys.discretise(0.1, Discretisation::ForwardEuler).unwrap();
        assert!(!d.is_stable());
    }

    #[test]
    fn bad_sample_times_and_matrices_are_named() {
        let sys = ContinuousStateSpace::new(
            Matrix2::new(-1.0, 0.0, 0.0, -1.0),
            Matrix2::identity(),
            Matrix2::identity(),
            Matrix2::zeros(),
        );
        for ts in [0.0, -1.0] {
            assert_eq!(
                sys.discretise(ts, Discretisation::Tustin),
                Err(Error::NonPositive {
                    name: "sample_time"
                })
            );
        }
        for ts in [f64::NAN, f64::INFINITY] {
            assert_eq!(
                sys.discretise(ts, Discretisation::Tustin),
                Err(Error::NonFinite {
                    name: "sample_time"
                })
            );
        }
        let mut bad = sys;
        bad.b[(1, 0)] = f64::NAN;
        assert_eq!(
            bad.discretise(0.1, Discretisation::ZeroOrderHold),
            Err(Error::NonFinite { name: "B" })
        );
    }

    #[test]
    fn backward_euler_of_a_singular_pencil_is_refused() {
        // I − Ts A singular for A = I/Ts
        let sys = ContinuousStateSpace::new(
            Matrix2::identity() * 10.0,
            Matrix2::identity(),
            Matrix2::identity(),
            Matrix2::zeros(),
        );
        assert_eq!(
            sys.discretise(0.1, Discretisation::BackwardEuler),
            Err(Error::Singular {
                name: "I - alpha Ts A"
            })
        );
    }

    #[test]
    fn discrete_steady_state_equals_continuous_for_zoh() {
        let sys = ContinuousStateSpace::new(
            Matrix2::new(-3.0, 1.0, -2.0, -5.0),
            Matrix2::identity(),
            Matrix2::identity(),
            Matrix2::zeros(),
        );
        let u = Vector2::new(1.0, -2.0);
        let d = sys.discretise(0.2, Discretisation::ZeroOrderHold).unwrap();
        assert_relative_eq!(
            d.steady_state(&u).unwrap(),
            sys.steady_state(&u).unwrap(),
            max_relative = 1e-12
        );
    }
}
