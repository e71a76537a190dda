//! A sequential change detector on f̂: one CUSUM per class boundary and direction.
//!
//! ```text
//! boundary b_j between class j and j + 1, design shift Δ_j (see `classes`): the two
//! hypotheses are f = b_j − Δ_j/2 (below) and f = b_j + Δ_j/2 (above). Per sample of f̂,
//!     ℓ_j = (Δ_j / D)·(f̂ − b_j)·Ts                    (the log-likelihood ratio, above : below)
//!     S↑_j ← max(0, S↑_j + ℓ_j)   while the class is at or below j
//!     S↓_j ← max(0, S↓_j − ℓ_j)   while the class is above j
//! S > h_j moves the class across b_j (the farthest boundary that alarms, in one step).
//!
//! In the diffusion limit (f̂'s noise integrates to a Brownian motion of variance D·t),
//! with θ_j = Δ_j²/(2D), the rate of the log-likelihood ratio (Siegmund):
//!     mean time between false alarms, f at b_j ∓ Δ_j/2:   ARL₀ = (e^h − h − 1)/θ
//!     mean delay after a step to b_j ± Δ_j/2:             τ    = (e^(−h) + h − 1)/θ
//!     for a true f at distance d past b_j:   μ = Δ d/D,  τ(d) = (e^(−2μh/σ²) + 2μh/σ² − 1)σ²/(2μ²),
//!                                             σ² = Δ²/D
//! h_j solves ARL₀ = `false_alarm_time`.
//! D, from the noise model (`noise`): the larger of the current noise's D = s² Kt_n² σ_i² Ts
//! and the raw sample's σ_raw²·Ts (the samples taken as white: the encoder's part is
//! high-pass, so this is the conservative side), and at least 4 Δ B_q / h, so the encoder's
//! bounded ∫δf̂ dt (B_q) moves S by at most h/4. What the noise model leaves out (the
//! loop's own torque ripple, the ground's own variation) can be added as D_m
//! ([`CusumDetector::with_model`]; the monitor takes 2σ_m²/G_f: a variation of σ_m with the
//! estimate's correlation time 1/G_f).
//! ```

use crate::error::{Error, positive};
use crate::real::{Real, c};
use crate::terrain::classes::{MAX_CLASSES, TerrainClasses};
use crate::terrain::noise::EstimateNoise;

/// One boundary's test: its position, weight and threshold, and the figures that follow.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BoundaryTest<T> {
    /// The boundary b_j.
    pub boundary: T,
    /// The design shift Δ_j.
    pub shift: T,
    /// The noise's variance rate D the test assumes, f²·s.
    pub noise_rate: T,
    /// The threshold h_j.
    pub threshold: T,
    /// θ_j = Δ_j²/(2D), 1/s.
    pub information_rate: T,
    /// Mean time between false alarms at b_j ∓ Δ_j/2, s.
    pub false_alarm_time: T,
    /// Mean delay after a step to b_j ± Δ_j/2, s.
    pub delay: T,
    /// Δ_j·Ts/D: the weight of (f̂ − b_j) per sample.
    weight: T,
}

impl<T: Real> BoundaryTest<T> {
    /// The mean delay (s) after a step to a true f at `distance` d > 0 past the boundary
    /// (see the [module docs](self)); +∞ for d ≤ 0.
    ///
    /// ```
    /// use terrain_observer::terrain::{CusumDetector, EstimateNoise, TerrainClasses};
    /// let noise = EstimateNoise { raw: 0.02, smoothed: 0.005, current_rate: 1e-6, encoder_drift: 0.0 };
    /// let d = CusumDetector::new(&TerrainClasses::<f64>::paper(), &noise, 0.02, 3600.0, 1e-3)?;
    /// let t = d.test(0);
    /// // a step half the design shift past the boundary is the design delay
    /// approx::assert_relative_eq!(t.delay_at(0.5 * t.shift), t.delay, max_relative = 1e-9);
    /// // a sand wheel (f = 0.25, 0.16 past b = 0.09) is seen far sooner
    /// assert!(t.delay_at(0.16) < 0.2 * t.delay);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn delay_at(&self, distance: T) -> T {
        if distance <= T::zero() {
            return T::one() / T::zero();
        }
        let mu = self.shift * distance / self.noise_rate;
        let var = self.shift * self.shift / self.noise_rate;
        let x = (mu + mu) * self.threshold / var;
        ((-x).exp() + x - T::one()) * var / ((mu + mu) * mu)
    }
}

/// The running state of a [`CusumDetector`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct CusumState<T> {
    /// The class taken (`None`: no verdict yet).
    pub class: Option<u8>,
    /// S↑ per boundary.
    pub up: [T; MAX_CLASSES - 1],
    /// S↓ per boundary.
    pub down: [T; MAX_CLASSES - 1],
}

/// The CUSUM tests of one wheel (see the [module docs](self)).
///
/// ```
/// use terrain_observer::terrain::{CusumDetector, EstimateNoise, TerrainClasses};
/// let noise = EstimateNoise { raw: 0.06, smoothed: 0.005, current_rate: 1e-6, encoder_drift: 0.0 };
/// let mut d = CusumDetector::new(&TerrainClasses::<f64>::paper(), &noise, 0.02, 3600.0, 1e-3)?;
/// d.start(0);
/// // firm, then sand (f = 0.25) from sample 100
/// let mut switched = None;
/// for k in 0..400 {
///     let f = if k < 100 { 0.015 } else { 0.25 };
///     if d.update(f) && switched.is_none() { switched = Some(k); }
/// }
/// assert_eq!(d.state().class, Some(1));
/// // within 25 ms of the step, as τ(d) with d = 0.16 predicts
/// let k = switched.unwrap() - 100;
/// assert!(k <= 25, "{k}");
/// assert!((d.test(0).delay_at(0.16) - 1e-3 * k as f64).abs() < 3e-3);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CusumDetector<T> {
    tests: [BoundaryTest<T>; MAX_CLASSES - 1],
    boundaries: usize,
    state: CusumState<T>,
}

/// h solving e^h − h − 1 = y (y > 0), by Newton from ln(1 + y) + 1.
fn threshold_for<T: Real>(y: T) -> T {
    let one = T::one();
    let mut h = (one + y).ln() + one;
    for _ in 0..50 {
        let g = h.exp() - h - one - y;
        let dg = h.exp() - one;
        h -= g / dg;
    }
    h
}

impl<T: Real> CusumDetector<T> {
    /// The tests for `classes` with the estimate's `noise`, a least design shift `min_shift`
    /// (f; adjacent classes have no gap to take it from), a mean time between false alarms
    /// `false_alarm_time` (s) and the sample time `sample_time` (s).
    ///
    /// # Errors
    /// [`Error::NonPositive`] or [`Error::NonFinite`] naming `"min_shift"`,
    /// `"false_alarm_time"` or `"sample_time"`; [`Error::NonFinite`] naming `"noise"` for a
    /// model that gives no finite test.
    pub fn new(
        classes: &TerrainClasses<T>,
        noise: &EstimateNoise<T>,
        min_shift: T,
        false_alarm_time: T,
        sample_time: T,
    ) -> Result<Self, Error> {
        Self::with_model(
            classes,
            noise,
            T::zero(),
            min_shift,
            false_alarm_time,
            sample_time,
        )
    }

    /// [`new`](Self::new) with the model's own variation added to D: `model_rate` D_m
    /// (f²·s; the monitor passes 2σ_m²/G_f, a variation of σ_m over the estimate's memory).
    ///
    /// # Errors
    /// See [`new`](Self::new); [`Error::Negative`] or [`Error::NonFinite`] naming
    /// `"model_rate"`.
    pub fn with_model(
        classes: &TerrainClasses<T>,
        noise: &EstimateNoise<T>,
        model_rate: T,
        min_shift: T,
        false_alarm_time: T,
        sample_time: T,
    ) -> Result<Self, Error> {
        crate::error::non_negative(model_rate, "model_rate")?;
        positive(min_shift, "min_shift")?;
        positive(false_alarm_time, "false_alarm_time")?;
        let ts = positive(sample_time, "sample_time")?;
        let boundaries = classes.len() - 1;
        let mut tests = [BoundaryTest::default(); MAX_CLASSES - 1];
        // D at least the white-sample floor; a floor of its own for noiseless sensors
        let floor = (noise.raw * noise.raw * ts)
            .max(noise.current_rate)
            .max(min_shift * min_shift * ts * c(1e-6))
            + model_rate;
        for (j, t) in tests.iter_mut().enumerate().take(boundaries) {
            let shift = classes.gap(j).max(min_shift);
            let mut d = floor;
            let mut h = T::one();
            for _ in 0..4 {
                let theta = shift * shift / (d + d);
                h = threshold_for(theta * false_alarm_time);
                d = floor.max(c::<T>(4.0) * shift * noise.encoder_drift / h);
            }
            let theta = shift * shift / (d + d);
            *t = BoundaryTest {
                boundary: classes.boundary(j),
                shift,
                noise_rate: d,
                threshold: h,
                information_rate: theta,
                false_alarm_time: (h.exp() - h - T::one()) / theta,
                delay: ((-h).exp() + h - T::one()) / theta,
                weight: shift * ts / d,
            };
            if !(t.weight.is_finite() && t.threshold.is_finite() && t.delay.is_finite()) {
                return Err(Error::NonFinite { name: "noise" });
            }
        }
        Ok(Self {
            tests,
            boundaries,
            state: CusumState::default(),
        })
    }

    /// Boundary `j`'s test (the last boundary for a larger `j`).
    pub fn test(&self, j: usize) -> BoundaryTest<T> {
        self.tests[j.min(self.boundaries.saturating_sub(1))]
    }

    /// How many boundaries (classes − 1).
    pub fn boundaries(&self) -> usize {
        self.boundaries
    }

    /// Takes `class` as the verdict and clears the statistics.
    pub fn start(&mut self, class: u8) {
        self.state = CusumState {
            class: Some(class.min(self.boundaries as u8)),
            ..CusumState::default()
        };
    }

    /// Back to no verdict.
    pub fn reset(&mut self) {
        self.state = CusumState::default();
    }

    /// The running state.
    pub fn state(&self) -> CusumState<T> {
        self.state
    }

    /// The largest statistic over its threshold, S/h (0 … 1 before an alarm).
    pub fn evidence(&self) -> T {
        let mut e = T::zero();
        for j in 0..self.boundaries {
            let h = self.tests[j].threshold;
            e = e.max(self.state.up[j] / h).max(self.state.down[j] / h);
        }
        e
    }

    /// One sample `f` of f̂ (finite; the caller checks); returns whether the class changed.
    /// Without a verdict ([`start`](Self::start) not called) nothing is tested.
    #[inline]
    pub fn update(&mut self, f: T) -> bool {
        let Some(class) = self.state.class else {
            return false;
        };
        let class = usize::from(class);
        let zero = T::zero();
        let mut to_up = None;
        let mut to_down = None;
        for j in 0..self.boundaries {
            let t = &self.tests[j];
            let l = t.weight * (f - t.boundary);
            if class <= j {
                let s = (self.state.up[j] + l).max(zero);
                self.state.up[j] = s;
                if s > t.threshold {
                    to_up = Some(j + 1);
                }
            } else {
                let s = (self.state.down[j] - l).max(zero);
                self.state.down[j] = s;
                if s > t.threshold && to_down.is_none() {
                    to_down = Some(j);
                }
            }
        }
        let next = to_up.or(to_down);
        match next {
            Some(n) => {
                // the statistics of the boundaries still ahead in the same direction stay
                for j in 0..self.boundaries {
                    let ahead_up = n <= j && to_up.is_some();
                    let ahead_down = j < n && to_down.is_some() && to_up.is_none();
                    if !ahead_up {
                        self.state.up[j] = zero;
                    }
                    if !ahead_down {
                        self.state.down[j] = zero;
                    }
                }
                self.state.class = Some(n as u8);
                true
            }
            None => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn noise<T: Real>() -> EstimateNoise<T> {
        EstimateNoise {
            raw: c(0.03),
            smoothed: c(0.005),
            current_rate: c(1e-6),
            encoder_drift: c(1e-5),
        }
    }

    fn the_threshold_gives_the_false_alarm_time<T: Real>() {
        let d = CusumDetector::new(
            &TerrainClasses::<T>::with_medium(),
            &noise(),
            c(0.02),
            c(3600.0),
            c(1e-3),
        )
        .unwrap();
        for j in 0..2 {
            let t = d.test(j);
            assert_relative_eq!(
                t.false_alarm_time,
                c::<T>(3600.0),
                max_relative = c::<T>(1e-3)
            );
            assert!(t.delay > T::zero() && t.delay < c(1.0));
        }
    }

    #[test]
    fn the_threshold_gives_the_false_alarm_time_in_both_precisions() {
        the_threshold_gives_the_false_alarm_time::<f64>();
        the_threshold_gives_the_false_alarm_time::<f32>();
    }

    #[test]
    fn a_step_across_two_boundaries_ends_in_the_far_class() {
        let mut d = CusumDetector::new(
            &TerrainClasses::<f64>::with_medium(),
            &noise(),
            0.02,
            3600.0,
            1e-3,
        )
        .unwrap();
        d.start(0);
        for _ in 0..500 {
            d.update(0.3);
        }
        assert_eq!(d.state().class, Some(2));
        for _ in 0..500 {
            d.update(0.015);
        }
        assert_eq!(d.state().class, Some(0));
    }

    #[test]
    fn no_verdict_is_tested_before_a_start() {
        let mut d = CusumDetector::new(
            &TerrainClasses::<f64>::paper(),
            &noise(),
            0.02,
            3600.0,
            1e-3,
        )
        .unwrap();
        assert!(!d.update(1.0));
        assert_eq!(d.state().class, None);
    }

    #[test]
    fn the_measured_delay_follows_the_diffusion_formula_on_white_noise() {
        use rand::{Rng, SeedableRng};
        use rand_chacha::ChaCha8Rng;
        let n = EstimateNoise {
            raw: 0.01,
            smoothed: 0.0,
            current_rate: 0.0,
            encoder_drift: 0.0,
        };
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let classes = TerrainClasses::<f64>::with_medium();
        let base = CusumDetector::new(&classes, &n, 0.02, 3600.0, 1e-3).unwrap();
        let t = base.test(0);
        let (mut total, runs) = (0.0, 200);
        for _ in 0..runs {
            let mut d = base;
            d.start(0);
            let mut k = 0;
            // a uniform noise of σ = 0.01, the true f at b + Δ/2
            while !d.update(
                t.boundary + 0.5 * t.shift + 0.01 * 12f64.sqrt() * (rng.random::<f64>() - 0.5),
            ) {
                k += 1;
            }
            total += 1e-3 * (k + 1) as f64;
        }
        let mean = total / runs as f64;
        assert!(
            (mean - t.delay).abs() < 0.25 * t.delay,
            "{mean} vs {}",
            t.delay
        );
    }
}
