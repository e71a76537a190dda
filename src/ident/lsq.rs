//! Batch least squares by a QR factorisation grown one row at a time (Givens rotations), so a
//! log of any length needs only an N×N triangle: no N-row matrix is ever stored.
//!
//! ```text
//! rows [aᵀ | yᵀ] (p regressors, N − p right-hand sides) →  R = [[R11, R12], [0, R22]]
//! with [A | Y] = Q R:   θ = R11⁻¹ R12 c             (the fit of y = Y c)
//!                       ‖y − A θ‖² = ‖R22 c‖²
//!                       Cov θ = σ̂² (R11ᵀ R11)⁻¹,    σ̂² = ‖R22 c‖² / (n − p)
//! ```
//!
//! The solve scales the columns of R11 to unit norm (d_j = ‖a_j‖) and takes nalgebra's SVD
//! of the scaled triangle R̃11 = U Σ Vᵀ (A's singular values are R11's): θ = D⁻¹ V Σ⁻¹ Uᵀ b and
//! each parameter's variance inflation VIF_j = Σ_k V_jk² / σ_k², which is 1 for a regressor
//! orthogonal to the others and grows without bound as it becomes a combination of them.

use nalgebra::{Matrix4, Vector4};

use crate::real::{Real, c, finite_fast};

/// The growing triangle of N columns (regressors first, then right-hand sides).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct LeastSquares<T, const N: usize> {
    r: [[T; N]; N],
    rows: u32,
}

/// A solved fit of up to four regressors.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Solution<T> {
    /// θ (entries past p are 0).
    pub(crate) theta: Vector4<T>,
    /// (R11ᵀ R11)⁻¹'s diagonal: the variance of each θ_j per unit σ̂².
    pub(crate) unit_variance: Vector4<T>,
    /// VIF of each regressor (1 past p).
    pub(crate) inflation: Vector4<T>,
    /// (R11ᵀ R11)⁻¹ = (AᵀA)⁻¹ (zero past p).
    pub(crate) inverse: Matrix4<T>,
    /// ‖y − A θ‖².
    pub(crate) residual: T,
    /// n − p.
    pub(crate) dof: u32,
}

impl<T: Real, const N: usize> LeastSquares<T, N> {
    /// No rows yet.
    pub(crate) fn new() -> Self {
        Self {
            r: [[T::zero(); N]; N],
            rows: 0,
        }
    }

    /// The rows taken in.
    pub(crate) fn rows(&self) -> u32 {
        self.rows
    }

    /// Takes in one row; `false` (and no change) if the update would not be finite.
    pub(crate) fn push(&mut self, row: &[T; N]) -> bool {
        let mut r = self.r;
        let mut x = *row;
        let mut check = T::zero();
        for i in 0..N {
            let xi = x[i];
            if xi == T::zero() {
                continue;
            }
            let rii = r[i][i];
            let h = rii.hypot(xi);
            let (cs, sn) = (rii / h, xi / h);
            r[i][i] = h;
            check += h;
            for j in i + 1..N {
                let (a, b) = (r[i][j], x[j]);
                r[i][j] = cs * a + sn * b;
                x[j] = cs * b - sn * a;
                check += r[i][j];
            }
        }
        if !finite_fast(check) {
            return false;
        }
        self.r = r;
        self.rows = self.rows.saturating_add(1);
        true
    }

    /// ‖a_j‖ of column j.
    pub(crate) fn column_norm(&self, j: usize) -> T {
        let mut s = T::zero();
        for i in 0..=j.min(N - 1) {
            s += self.r[i][j] * self.r[i][j];
        }
        s.sqrt()
    }

    /// The triangle of the columns `Σ_i column_i·w[i][m]` (m < M) of the same rows: the
    /// fit of combined regressors without the log (A W = Q (R W), re-triangularised).
    pub(crate) fn combine<const M: usize>(&self, w: &[[T; M]; N]) -> LeastSquares<T, M> {
        let mut out = LeastSquares::<T, M>::new();
        for row in &self.r {
            let mut x = [T::zero(); M];
            for (m, xm) in x.iter_mut().enumerate() {
                for (i, &ri) in row.iter().enumerate() {
                    *xm += ri * w[i][m];
                }
            }
            out.push(&x);
        }
        out.rows = self.rows;
        out
    }

    /// The fit of `p` ≤ 4 regressors (columns 0..p) to y = Σ_m c_m·(column p + m), the
    /// weights `c` (length N − p). `None` if p is out of range, a column is all zeros, or the
    /// SVD fails; a rank-deficient fit gives an infinite VIF.
    pub(crate) fn solve(&self, p: usize, weights: &[T]) -> Option<Solution<T>> {
        if p == 0 || p > 4 || p >= N || weights.len() != N - p {
            return None;
        }
        let mut d = Vector4::from_element(T::one());
        for j in 0..p {
            d[j] = self.column_norm(j);
            if d[j] == T::zero() {
                return None;
            }
        }
        // R̃11 (padded with the identity past p) and b = R12 c
        let mut m = Matrix4::identity();
        let mut b = Vector4::zeros();
        for i in 0..p {
            for j in i..p {
                m[(i, j)] = self.r[i][j] / d[j];
            }
            for (k, &w) in weights.iter().enumerate() {
                b[i] += self.r[i][p + k] * w;
            }
        }
        let svd = m.try_svd(true, true, T::default_epsilon(), 0)?;
        let (u, v_t) = (svd.u?, svd.v_t?);
        let s = svd.singular_values;
        let floor = s.max() * c::<T>(1e3) * T::default_epsilon();
        let ub = u.transpose() * b;
        let mut theta = Vector4::zeros();
        let mut unit_variance = Vector4::zeros();
        let mut inflation = Vector4::zeros();
        let mut inverse = Matrix4::zeros();
        for k in 0..4 {
            let usable = s[k] > floor;
            for j in 0..4 {
                let vjk = v_t[(k, j)];
                if usable {
                    theta[j] += vjk * ub[k] / s[k];
                    inflation[j] += (vjk / s[k]) * (vjk / s[k]);
                    for i in 0..p {
                        inverse[(i, j)] += v_t[(k, i)] * vjk / (s[k] * s[k] * d[i] * d[j]);
                    }
                } else if vjk != T::zero() {
                    inflation[j] = c(f64::INFINITY);
                }
            }
        }
        for i in 0..4 {
            for j in 0..4 {
                if i >= p || j >= p {
                    inverse[(i, j)] = T::zero();
                }
            }
        }
        for j in 0..4 {
            theta[j] /= d[j];
            unit_variance[j] = inflation[j] / (d[j] * d[j]);
            if j >= p {
                theta[j] = T::zero();
                unit_variance[j] = T::zero();
            }
        }
        // ‖R22 c‖²
        let mut residual = T::zero();
        for i in p..N {
            let mut e = T::zero();
            for (k, &w) in weights.iter().enumerate() {
                e += self.r[i][p + k] * w;
            }
            residual += e * e;
        }
        Some(Solution {
            theta,
            unit_variance,
            inflation,
            inverse,
            residual,
            dof: self.rows.saturating_sub(p as u32),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn recovers_an_exact_fit<T: Real>() {
        // y1 = 2 a − 3 b + 0.5 c, y2 = a: y1 − 4 y2 = −2 a − 3 b + 0.5 c
        let mut ls = LeastSquares::<T, 5>::new();
        for k in 0..50 {
            let t: T = c(k as f64 * 0.1);
            let (a, b, cc) = (t.sin(), t * t, T::one());
            let y1 = c::<T>(2.0) * a - c::<T>(3.0) * b + c::<T>(0.5) * cc;
            assert!(ls.push(&[a, b, cc, y1, a]));
        }
        let s = ls.solve(3, &[T::one(), c(-4.0)]).unwrap();
        let eps: T = c(1e-4);
        assert_relative_eq!(s.theta[0], c(-2.0), max_relative = eps);
        assert_relative_eq!(s.theta[1], c(-3.0), max_relative = eps);
        assert_relative_eq!(s.theta[2], c(0.5), max_relative = eps);
        assert!(s.residual < eps);
        assert_eq!(s.dof, 47);
        // the column norms are those of the data
        assert_relative_eq!(ls.column_norm(2), c::<T>(50.0).sqrt(), max_relative = eps);
        // the same fit from combined columns: regressors a, b + c, c; y1 − 4 y2
        let one = T::one();
        let z = T::zero();
        let w = [
            [one, z, z, z],
            [z, one, z, z],
            [z, one, one, z],
            [z, z, z, one],
            [z, z, z, c(-4.0)],
        ];
        let k = ls.combine(&w).solve(3, &[one]).unwrap();
        // −2 a − 3 b + 0.5 c = −2 a − 3 (b + c) + 3.5 c
        assert_relative_eq!(k.theta[1], c(-3.0), max_relative = eps);
        assert_relative_eq!(k.theta[2], c(3.5), max_relative = eps);
        assert_eq!(k.dof, 47);
        // (AᵀA)⁻¹'s diagonal is the unit variance
        for j in 0..3 {
            assert_relative_eq!(s.inverse[(j, j)], s.unit_variance[j], max_relative = eps);
        }
    }

    #[test]
    fn an_exact_fit_is_recovered_in_both_precisions() {
        recovers_an_exact_fit::<f32>();
        recovers_an_exact_fit::<f64>();
    }

    #[test]
    fn a_collinear_regressor_has_an_unbounded_inflation() {
        let mut ls = LeastSquares::<f64, 3>::new();
        for k in 0..20 {
            let a = k as f64;
            ls.push(&[a, 2.0 * a, a]);
        }
        let s = ls.solve(2, &[1.0]).unwrap();
        assert!(
            s.inflation[0] > 1e12 && s.inflation[1] > 1e12,
            "{:?}",
            s.inflation
        );
        // an orthogonal pair inflates nothing
        let mut ls = LeastSquares::<f64, 3>::new();
        for k in 0..20 {
            let (a, b) = if k % 2 == 0 { (1.0, 0.0) } else { (0.0, 1.0) };
            ls.push(&[a, b, a + b]);
        }
        let s = ls.solve(2, &[1.0]).unwrap();
        assert_relative_eq!(s.inflation[0], 1.0, max_relative = 1e-12);
        assert_eq!(ls.solve(0, &[]), None);
        assert_eq!(ls.solve(2, &[1.0, 2.0]), None);
    }

    #[test]
    fn a_non_finite_row_is_refused_and_changes_nothing() {
        let mut ls = LeastSquares::<f64, 2>::new();
        ls.push(&[1.0, 2.0]);
        let before = ls;
        assert!(!ls.push(&[f64::NAN, 1.0]));
        assert!(!ls.push(&[1.0, f64::INFINITY]));
        assert_eq!(ls, before);
        assert_eq!(ls.rows(), 1);
    }
}
