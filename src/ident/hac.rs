//! Standard errors that hold for correlated residuals, from consecutive blocks of the log,
//! each kept as its moment matrix so a log of any length needs a fixed memory: the
//! delete-one-block jackknife corrected for each block's leverage, and a heteroscedasticity-
//! and autocorrelation-consistent (HAC) sandwich from the blocks' scores where the jackknife
//! cannot be formed.
//!
//! ```text
//! jackknife: θ_(−b) = the fit of the moments without block b,  θ̂ = the fit of all of them
//!            AᵀA = UᵀU,  S_b = U⁻ᵀ A_bᵀA_b U⁻¹  (block b's leverage)
//!            d_b = U⁻¹ (I − S_b)^½ U (θ_(−b) − θ̂),   Cov θ = Σ_b d_b d_bᵀ
//! ```
//!
//! ```text
//! rows z_k (N columns: the filtered regressors and right-hand sides of one equation)
//! a fit: regressors a_k = W_regᵀ z_k, residual e_k = z_kᵀ c,  c = W·[−θ; 1]
//! block b (consecutive samples):  M_b = Σ_{k∈b} z_k z_kᵀ,   s_b = Σ_{k∈b} a_k e_k = W_regᵀ M_b c
//! Ŝ = B/(B − 1) · [ Σ_b s_b s_bᵀ + ½ Σ_b (s_b s_{b+1}ᵀ + s_{b+1} s_bᵀ) ]   (Bartlett, one block lag)
//! Cov θ = (AᵀA)⁻¹ Ŝ (AᵀA)⁻¹
//! ```
//!
//! Blocks start `length` samples long (at least the filter's memory, a few 1/(G·Ts)); when
//! [`MAX_BLOCKS`] are full, neighbours merge in pairs and the length doubles, so a log always
//! has between `MAX_BLOCKS / 2` and `MAX_BLOCKS` blocks once it is long enough. The residuals of
//! the filtered equations are correlated over about 1/G by the filter, and further by
//! quantisation and whatever the model leaves out; the block sums carry every correlation
//! shorter than a block, the one-block lag those that straddle a boundary.

use nalgebra::{Matrix4, Vector4};

use crate::real::{Real, c, finite_fast};

/// The most blocks kept.
pub(crate) const MAX_BLOCKS: usize = 32;

/// The block moments of one equation (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct BlockScores<T, const N: usize> {
    blocks: [[[T; N]; N]; MAX_BLOCKS],
    full: usize,
    current: [[T; N]; N],
    in_current: u32,
    length: u32,
}

impl<T: Real, const N: usize> BlockScores<T, N> {
    /// No samples yet; blocks of `length` (≥ 1) samples to start with.
    pub(crate) fn new(length: u32) -> Self {
        Self {
            blocks: [[[T::zero(); N]; N]; MAX_BLOCKS],
            full: 0,
            current: [[T::zero(); N]; N],
            in_current: 0,
            length: length.max(1),
        }
    }

    /// The block being filled after `z` is added, or `None` if it would not be finite.
    pub(crate) fn peek(&self, z: &[T; N]) -> Option<[[T; N]; N]> {
        let mut m = self.current;
        let mut check = T::zero();
        for i in 0..N {
            for j in 0..N {
                m[i][j] += z[i] * z[j];
            }
            check += m[i][i];
        }
        finite_fast(check).then_some(m)
    }

    /// Takes in the block computed by [`peek`](Self::peek).
    pub(crate) fn commit(&mut self, m: [[T; N]; N]) {
        self.current = m;
        self.in_current += 1;
        if self.in_current < self.length {
            return;
        }
        if self.full == MAX_BLOCKS {
            for b in 0..MAX_BLOCKS / 2 {
                let (x, y) = (self.blocks[2 * b], self.blocks[2 * b + 1]);
                for i in 0..N {
                    for j in 0..N {
                        self.blocks[b][i][j] = x[i][j] + y[i][j];
                    }
                }
            }
            self.full = MAX_BLOCKS / 2;
            self.length = self.length.saturating_mul(2);
            if self.in_current < self.length {
                return;
            }
        }
        self.blocks[self.full] = self.current;
        self.full += 1;
        self.current = [[T::zero(); N]; N];
        self.in_current = 0;
    }

    /// The blocks so far (the one being filled counts if it holds half a block).
    pub(crate) fn count(&self) -> usize {
        self.full + usize::from(2 * self.in_current >= self.length)
    }

    fn block(&self, b: usize) -> &[[T; N]; N] {
        if b < self.full {
            &self.blocks[b]
        } else {
            &self.current
        }
    }

    /// The HAC covariance of a fit of `p` ≤ 4 regressors: regressor j is `Σ_i z_i·w[i][j]`
    /// (j < p), the right-hand side `Σ_i z_i·w[i][p]`, the solution `theta`, and `inverse` =
    /// (AᵀA)⁻¹. `None` with fewer than two blocks.
    pub(crate) fn covariance<const M: usize>(
        &self,
        w: &[[T; M]; N],
        p: usize,
        theta: &Vector4<T>,
        inverse: &Matrix4<T>,
    ) -> Option<Matrix4<T>> {
        let blocks = self.count();
        if blocks < 2 || p == 0 || p > 4 || p >= M {
            return None;
        }
        // c = W·[−θ; 1]
        let mut cv = [T::zero(); N];
        for (i, ci) in cv.iter_mut().enumerate() {
            *ci = w[i][p];
            for j in 0..p {
                *ci -= w[i][j] * theta[j];
            }
        }
        let score = |b: usize| {
            let m = self.block(b);
            let mut mc = [T::zero(); N];
            for (i, x) in mc.iter_mut().enumerate() {
                for (k, &ck) in cv.iter().enumerate() {
                    *x += m[i][k] * ck;
                }
            }
            let mut s = Vector4::zeros();
            for j in 0..p {
                for (i, &x) in mc.iter().enumerate() {
                    s[j] += w[i][j] * x;
                }
            }
            s
        };
        let half: T = c(0.5);
        let mut meat = Matrix4::zeros();
        let mut last: Option<Vector4<T>> = None;
        for b in 0..blocks {
            let s = score(b);
            meat += s * s.transpose();
            if let Some(l) = last {
                meat += (s * l.transpose() + l * s.transpose()) * half;
            }
            last = Some(s);
        }
        let nb: T = c(blocks as f64);
        meat *= nb / (nb - T::one());
        Some(inverse * meat * inverse)
    }

    /// The block-leverage-corrected delete-one-block jackknife covariance of the same fit
    /// (see [`resample`](Self::resample)). `None` with fewer than three blocks or a singular
    /// fit.
    pub(crate) fn jackknife<const M: usize>(
        &self,
        w: &[[T; M]; N],
        p: usize,
    ) -> Option<Matrix4<T>> {
        Some(self.resample(w, p)?.covariance())
    }

    /// The delete-one-block fits of the same combination, corrected for each block's
    /// leverage: with A the regressors, P = (AᵀA)⁻¹, A_b and e_b block b's rows and
    /// residuals, and AᵀA = UᵀU (Cholesky),
    ///
    /// ```text
    /// θ_(−b) − θ̂ = −P (I − A_bᵀA_b P)⁻¹ A_bᵀ e_b        (the fit without block b)
    /// S_b = U⁻ᵀ A_bᵀA_b U⁻¹                             (the block's leverage, eigenvalues in [0, 1))
    /// d_b = U⁻¹ (I − S_b)^½ U (θ_(−b) − θ̂) = −P (I − A_bᵀA_b P)^(−½) A_bᵀ e_b
    /// Cov θ = Σ_b d_b d_bᵀ
    /// ```
    ///
    /// The plain jackknife's Σ_b (θ_(−b) − θ̂)(θ_(−b) − θ̂)ᵀ expects e_b e_bᵀ ≈ (I − H_bb)·Σ_bb
    /// and so overstates the variance by (I − H_bb)⁻¹ where a few blocks carry a parameter
    /// (H_bb = A_b P A_bᵀ); (I − H_bb)^(−½) on each side takes that back (the block form of
    /// Hinkley's weighted jackknife, the HC2 sandwich of the blocks), while each block's sum
    /// still carries the residuals' correlation within it. The fits are θ̂ + d_b. `None`
    /// with fewer than three blocks or a singular fit.
    pub(crate) fn resample<const M: usize>(
        &self,
        w: &[[T; M]; N],
        p: usize,
    ) -> Option<Resampled<T>> {
        let blocks = self.count();
        if blocks < 3 || p == 0 || p > 4 || p >= M {
            return None;
        }
        // the combined moments Wᵀ M W of a block, as (A, g): regressors, cross with the rhs
        let combined = |m: &[[T; N]; N]| {
            let mut a = Matrix4::zeros();
            let mut g = Vector4::zeros();
            for r in 0..p {
                for q in 0..=p {
                    let mut x = T::zero();
                    for i in 0..N {
                        for k in 0..N {
                            x += w[i][r] * m[i][k] * w[k][q];
                        }
                    }
                    if q < p {
                        a[(r, q)] = x;
                    } else {
                        g[r] = x;
                    }
                }
            }
            (a, g)
        };
        let parts: [(Matrix4<T>, Vector4<T>); MAX_BLOCKS + 1] = core::array::from_fn(|b| {
            if b < blocks {
                combined(self.block(b))
            } else {
                (Matrix4::zeros(), Vector4::zeros())
            }
        });
        let (mut at, mut gt) = (Matrix4::zeros(), Vector4::zeros());
        for (a, g) in parts.iter().take(blocks) {
            at += a;
            gt += g;
        }
        // the columns scaled to unit diagonal (padded with the identity past p)
        let mut d = Vector4::from_element(T::one());
        for j in 0..p {
            d[j] = at[(j, j)].sqrt();
            let usable = d[j] > T::zero();
            if !usable {
                return None;
            }
        }
        let scale = |a: &Matrix4<T>, pad: T| {
            Matrix4::from_fn(|r, q| {
                if r < p && q < p {
                    a[(r, q)] / (d[r] * d[q])
                } else if r == q {
                    pad
                } else {
                    T::zero()
                }
            })
        };
        let total = scale(&at, T::one());
        let centre = (total.try_inverse()? * gt.component_div(&d)).component_div(&d);
        // AᵀA = UᵀU in the scaled columns: U = Lᵀ
        let l = total.cholesky()?.l();
        let l_inv = l.try_inverse()?;
        let mut fits = [Vector4::zeros(); MAX_BLOCKS + 1];
        for b in 0..blocks {
            let (a, g) = (at - parts[b].0, gt - parts[b].1);
            let without =
                (scale(&a, T::one()).try_inverse()? * g.component_div(&d)).component_div(&d);
            let s_b = l_inv * scale(&parts[b].0, T::zero()) * l_inv.transpose();
            let s_b = (s_b + s_b.transpose()) * c::<T>(0.5);
            let eig = s_b.symmetric_eigen();
            let root =
                Vector4::from_fn(|j, _| (T::one() - eig.eigenvalues[j]).max(T::zero()).sqrt());
            let shrink =
                eig.eigenvectors * Matrix4::from_diagonal(&root) * eig.eigenvectors.transpose();
            // in the scaled coordinates: U⁻¹ (I − S_b)^½ U (θ_(−b) − θ̂)
            let dev = (without - centre).component_mul(&d);
            let dev = l_inv.transpose() * (shrink * (l.transpose() * dev));
            fits[b] = centre + dev.component_div(&d);
        }
        Some(Resampled {
            fits,
            centre,
            blocks,
        })
    }
}

/// The leverage-corrected delete-one-block fits of a fit (see [`BlockScores::resample`]):
/// `fits[b]` for b < `blocks`, around the full fit `centre`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Resampled<T> {
    /// θ̂ + d_b (0 past `blocks`).
    pub(crate) fits: [Vector4<T>; MAX_BLOCKS + 1],
    /// θ̂, the fit of all the blocks.
    pub(crate) centre: Vector4<T>,
    /// The blocks B.
    pub(crate) blocks: usize,
}

impl<T: Real> Resampled<T> {
    /// No blocks: the jackknife could not be formed.
    pub(crate) fn none() -> Self {
        Self {
            fits: [Vector4::zeros(); MAX_BLOCKS + 1],
            centre: Vector4::zeros(),
            blocks: 0,
        }
    }

    /// Σ_b d_b d_bᵀ, d_b = fits\[b\] − centre.
    pub(crate) fn covariance(&self) -> Matrix4<T> {
        let mut cov = Matrix4::zeros();
        for t in self.fits.iter().take(self.blocks) {
            let e = t - self.centre;
            cov += e * e.transpose();
        }
        cov
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn blocks_merge_in_pairs_and_keep_every_sample() {
        let mut s = BlockScores::<f64, 2>::new(3);
        for _ in 0..(3 * MAX_BLOCKS as u32 + 5) {
            let m = s.peek(&[1.0, 2.0]).unwrap();
            s.commit(m);
        }
        // 101 samples: 32 blocks of 3 merged into 16 of 6, and 5 in the one being filled
        assert_eq!((s.full, s.length, s.in_current), (16, 6, 5));
        let total: f64 = (0..s.count()).map(|b| s.block(b)[0][0]).sum();
        assert_eq!(total, 101.0);
        assert_eq!(s.peek(&[f64::NAN, 0.0]), None);
    }

    #[test]
    fn the_jackknife_of_a_mean_of_independent_noise_is_its_variance_over_n() {
        // y = 2 + e, e uniform in ±√3 (variance 1) from an LCG
        let mut s = BlockScores::<f64, 2>::new(100);
        let n = 3200;
        let mut x: u64 = 12345;
        for _ in 0..n {
            x = x
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let e = ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * 3.0_f64.sqrt();
            let m = s.peek(&[1.0, 2.0 + e]).unwrap();
            s.commit(m);
        }
        let w = [[1.0, 0.0], [0.0, 1.0]];
        let v = s.jackknife(&w, 1).unwrap()[(0, 0)] * n as f64;
        // 32 blocks: the estimate scatters by about ±25 % (χ² of 31 degrees of freedom)
        assert!(v > 0.5 && v < 1.7, "{v}");
    }

    #[test]
    fn the_jackknife_is_not_inflated_by_a_block_that_carries_the_fit() {
        // y = 2 x + e, e uniform of variance 1: x = 10 in block 0 and 1 in the 31 others,
        // so block 0 carries 76 % of Σx² (its leverage); Var θ̂ = 1/Σx²
        let (len, blocks, reps) = (100, 32, 200);
        let sum_x2 = (len * (blocks - 1)) as f64 + (len * 100) as f64;
        let mut x_state: u64 = 987654321;
        let mut mean_var = 0.0;
        for _ in 0..reps {
            let mut s = BlockScores::<f64, 2>::new(len as u32);
            for k in 0..len * blocks {
                x_state = x_state
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                let e = ((x_state >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * 3.0_f64.sqrt();
                let x = if k < len { 10.0 } else { 1.0 };
                let m = s.peek(&[x, 2.0 * x + e]).unwrap();
                s.commit(m);
            }
            let w = [[1.0, 0.0], [0.0, 1.0]];
            mean_var += s.jackknife(&w, 1).unwrap()[(0, 0)] / reps as f64;
        }
        // the plain jackknife would give about 0.24 + 0.76/(1 − 0.76) = 3.4 times the truth
        let ratio = mean_var * sum_x2;
        assert!(ratio > 0.8 && ratio < 1.25, "{ratio}");
    }

    #[test]
    fn the_covariance_of_white_noise_about_a_mean_is_its_variance_over_n() {
        // y = 2 + e, e = ±1 alternating in pairs: Var of the mean from blocks ≈ 1/n or less
        let mut s = BlockScores::<f64, 2>::new(50);
        let n = 4000;
        for k in 0..n {
            let e = if (k / 2) % 2 == 0 { 1.0 } else { -1.0 };
            let m = s.peek(&[1.0, 2.0 + e]).unwrap();
            s.commit(m);
        }
        let w = [[1.0, 0.0], [0.0, 1.0]];
        let mut inv = Matrix4::zeros();
        inv[(0, 0)] = 1.0 / n as f64;
        let cov = s
            .covariance(&w, 1, &Vector4::new(2.0, 0.0, 0.0, 0.0), &inv)
            .unwrap();
        // a pattern that cancels within each block has (almost) no long-run variance
        assert!(cov[(0, 0)] < 1e-3 / n as f64, "{}", cov[(0, 0)]);
        // a constant error is all long-run variance: one block's worth of it per block
        let mut s = BlockScores::<f64, 2>::new(50);
        for k in 0..n {
            let e = if (k / 500) % 2 == 0 { 1.0 } else { -1.0 };
            let m = s.peek(&[1.0, 2.0 + e]).unwrap();
            s.commit(m);
        }
        let cov = s
            .covariance(&w, 1, &Vector4::new(2.0, 0.0, 0.0, 0.0), &inv)
            .unwrap();
        assert!(cov[(0, 0)] > 10.0 / n as f64, "{}", cov[(0, 0)]);
    }
}
