//! Online identification of each wheel's torque baseline on uniform ground (beyond the paper).
//!
//! A nominal motor that differs from the real one leaves a bias in the rolling-torque estimate
//! that depends on the speed and the acceleration: a Coulomb error gives an offset, a viscous
//! error a term in ω, an inertia error a term in ω̇. Together with the ground's own rolling
//! resistance, which is the same on both wheels on uniform ground, each wheel's estimate is
//!
//! ```text
//! T̂_i ≈ θ0,i · Q sgn_ε(ω_i) + θ1,i · Q ω_i / ω_s + θ2,i · Q ω̇_i / α_s        (N·m)
//! Q ω̇ = G (ω − Q ω)                (the Q-filter's derivative: ω is never differentiated)
//! ω_s, α_s: scales of the regressors (rad/s, rad/s²), so the θ are all N·m
//! ```
//!
//! with the regressors passed through the observer's own Q-filter (the bias enters before
//! it). A recursive least-squares estimator ([`Rls`]) with forgetting and a bounded
//! covariance fits θ per wheel, and the controller compares the residuals
//! `T̃_i = T̂_i − φ_iᵀ θ_i`: on uniform ground both are near zero whatever the motors' errors,
//! and a ground that differs under one wheel shows as their difference.
//!
//! The controller sees the residuals' difference through one more low-pass, and a dead band
//! that follows the noise it has seen on uniform ground:
//!
//! ```text
//! d = LPF_Gd(T̃_L − T̃_R)                       (ZOH, cut-off G_d)
//! Σ = LPF_Gd(T̃_L + T̃_R)                       (the same filter; a drive with several axles
//!                                               compares its sides by it)
//! m̂[k] = λ m̂[k−1] + (1 − λ) |d|                (mean |d| while learning on uniform ground)
//! σ̂ = 1.2533 m̂                                 (σ of a normal d from its mean |d|: √(π/2))
//! band = k_σ · σ̂                                (the correction acts only where |d| > max(δ, band))
//! ```
//!
//! When it learns:
//! - **learning** (from the start): every sample; the robot must start on uniform ground, and
//!   the start-up ramp excites all three regressors. The correction is withheld.
//! - **ready** after `learning_time` of driving (both motors faster than `min_speed`): θ is
//!   kept (a steady speed excites only one combination of offset and slope, so learning all
//!   three there would let them wander and mis-extrapolate when the correction changes a
//!   wheel's speed), and a slow offset per wheel, `o_i ← o_i + (1 − λ) T̃_i`, follows what
//!   drifts (temperature, wear) while the residuals agree, |d| < `learn_band` (uniform
//!   ground); frozen otherwise. The baseline is then φ_iᵀ θ_i + o_i.
//!
//! What it assumes: the ground under both wheels is the same while it learns, and the biases
//! are those three terms. A ground change that is slower than the memory of the forgetting
//! (about Ts/(1 − λ)) and smaller than `learn_band` is learned as a bias.

use crate::error::{Error, finite, non_negative, positive};
use crate::friction::SmoothSign;
use crate::ident::regressor::{MotionRegressor, MotionSample};
use crate::observer::lowpass::LowPass;
use crate::observer::torque::ObserverParams;
use crate::real::{Real, c, finite_fast, samples};
use crate::rls::{Rls, RlsParams, RlsState, sum};
use crate::step::TwoPhase;

/// Settings of the baseline identification (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BaselineParams<T> {
    /// The estimators' forgetting and covariance bound.
    pub rls: RlsParams<T>,
    /// How long to learn while driving before the correction may act, s.
    pub learning_time: T,
    /// Once ready, learn only while |T̃_L − T̃_R| is below this, N·m.
    pub learn_band: T,
    /// Motor speed below which the robot does not count as driving, rad/s.
    pub min_speed: T,
    /// Scale ω_s of the speed regressor, rad/s.
    pub speed_scale: T,
    /// Scale α_s of the acceleration regressor, rad/s².
    pub acceleration_scale: T,
    /// Cut-off G_d of the residual difference's low-pass, rad/s.
    pub difference_cutoff: T,
    /// k_σ: the dead band is at least this many noise standard deviations.
    pub noise_factor: T,
}

impl<T: Real> BaselineParams<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// See [`RlsParams::validate`]; [`Error::NonFinite`], [`Error::Negative`] or
    /// [`Error::NonPositive`] naming the field.
    pub fn validate(&self) -> Result<(), Error> {
        self.rls.validate()?;
        non_negative(self.learning_time, "learning_time")?;
        non_negative(self.learn_band, "learn_band")?;
        non_negative(self.min_speed, "min_speed")?;
        positive(self.speed_scale, "speed_scale")?;
        positive(self.acceleration_scale, "acceleration_scale")?;
        positive(self.difference_cutoff, "difference_cutoff")?;
        non_negative(self.noise_factor, "noise_factor")?;
        Ok(())
    }
}

/// Whether the baseline is trusted yet.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum BaselinePhase {
    /// Still learning: the correction is withheld.
    #[default]
    Learning,
    /// Learned: the correction acts on the residuals.
    Ready,
}

/// What the baseline identification computed in one period, (left, right).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct BaselineOutput<T> {
    /// The phase after this period.
    pub phase: BaselinePhase,
    /// The baseline φᵀθ of each wheel (before this period's update), N·m.
    pub baseline: [T; 2],
    /// The residuals T̃ = T̂ − φᵀθ − o, N·m.
    pub residual: [T; 2],
    /// Their difference before the low-pass, T̃_L − T̃_R, N·m.
    pub raw_difference: T,
    /// Their difference through the low-pass, d, N·m.
    pub difference: T,
    /// Their sum through the same low-pass, Σ = LP(T̃_L + T̃_R), N·m (on a drive with several
    /// axles, the excess of the side that reads heavier).
    pub sum: T,
    /// The noise σ̂ of d on uniform ground, N·m.
    pub noise: T,
    /// The noise dead band k_σ·σ̂, N·m.
    pub band: T,
    /// Whether the estimators took this sample.
    pub learned: bool,
}

/// The running state of a [`BaselineLearner`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct BaselineState<T> {
    /// θ of each wheel.
    pub theta: [[T; 3]; 2],
    /// The covariance P of each wheel.
    pub covariance: [[[T; 3]; 3]; 2],
    /// The regressor filters' outputs (Q sgn_ε ω, Q ω) of each wheel.
    pub filters: [[T; 2]; 2],
    /// The slow offsets o, N·m.
    pub offset: [T; 2],
    /// The difference filter's output d, N·m.
    pub difference: T,
    /// The sum filter's output Σ, N·m.
    pub sum: T,
    /// m̂, the mean |d| on uniform ground, N·m.
    pub noise_mean: T,
    /// Samples learned while driving.
    pub learned_samples: u32,
    /// The phase.
    pub phase: BaselinePhase,
}

/// The two wheels' baseline identification (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{BaselineLearner, BaselinePhase, DriveParams};
/// let p = DriveParams::<f64>::platform();
/// let mut b = BaselineLearner::new(p.baseline_default(), &p.observer_params(terrain_observer::Side::Left), p.observer.friction_epsilon, p.sample_time)?;
/// // the wheels read 20 and 10 mN·m at a steady 50 rad/s on uniform ground: learned as baseline
/// let mut out = b.step([0.02, 0.01], [50.0, 50.0])?;
/// for _ in 0..3000 { out = b.step([0.02, 0.01], [50.0, 50.0])?; }
/// assert_eq!(out.phase, BaselinePhase::Ready);
/// // within 2 % after 1 s (the bounded covariance is a prior toward θ = 0)
/// assert!(out.residual[0].abs() < 0.02 * 0.02 && out.residual[1].abs() < 0.02 * 0.01);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselineLearner<T> {
    params: BaselineParams<T>,
    inv_speed_scale: T,
    inv_acceleration_scale: T,
    /// Q sgn_ε ω, Q ω and Q ω̇ = G (ω − Q ω) of each wheel (the observer's G)
    regressors: [MotionRegressor<T>; 2],
    rls: [Rls<T, 3>; 2],
    offset: [T; 2],
    difference: LowPass<T>,
    /// the residuals' sum through the difference filter's low-pass
    sum: LowPass<T>,
    noise_mean: T,
    /// k_σ·√(π/2)
    band_per_mean: T,
    /// 1 − λ
    noise_weight: T,
    ready_samples: u32,
    learned_samples: u32,
    phase: BaselinePhase,
}

/// One period of a [`BaselineLearner`], computed but not yet taken in: the output and the
/// estimators' and filters' next state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BaselineEval<T> {
    /// The period's output.
    pub out: BaselineOutput<T>,
    /// the regressor filters' samples, per wheel
    motion: [MotionSample<T>; 2],
    /// the estimators' next state (only while learning)
    next: Option<[RlsState<T, 3>; 2]>,
    offset: [T; 2],
    driving: bool,
    /// the unfiltered residual difference (the difference filter's input)
    raw: T,
    /// the unfiltered residual sum (the sum filter's input)
    raw_sum: T,
    mean: T,
}

impl<T: Real> BaselineLearner<T> {
    /// Validates the settings with the observer's filter (`observer`: its cut-off and
    /// discretisation; the same for both wheels), the smooth sign's half-width `epsilon`
    /// (rad/s) and `sample_time` (s); starts learning from θ = 0.
    ///
    /// # Errors
    /// See [`BaselineParams::validate`] and [`ObserverParams::validate`]; the filter's errors
    /// at `sample_time`.
    pub fn new(
        params: BaselineParams<T>,
        observer: &ObserverParams<T>,
        epsilon: T,
        sample_time: T,
    ) -> Result<Self, Error> {
        params.validate()?;
        let f = observer.filter(sample_time)?;
        let rls = Rls::new(params.rls)?;
        let difference = LowPass::new(
            params.difference_cutoff,
            sample_time,
            crate::discretise::Discretisation::ZeroOrderHold,
        )
        .map_err(|e| e.renamed("cutoff", "difference_cutoff"))?;
        let sign = SmoothSign::new(non_negative(epsilon, "friction_epsilon")?);
        Ok(Self {
            params,
            inv_speed_scale: finite(T::one() / params.speed_scale, "speed_scale")?,
            inv_acceleration_scale: finite(
                T::one() / params.acceleration_scale,
                "acceleration_scale",
            )?,
            regressors: [MotionRegressor::new(f, observer.cutoff, sign); 2],
            rls: [rls; 2],
            offset: [T::zero(); 2],
            difference,
            sum: difference,
            noise_mean: T::zero(),
            band_per_mean: params.noise_factor * c(1.253_314_137_315_500_3),
            noise_weight: T::one() - params.rls.forgetting,
            ready_samples: samples(params.learning_time, sample_time),
            learned_samples: 0,
            phase: BaselinePhase::Learning,
        })
    }

    /// One period with both wheels' rolling-torque estimates (N·m) and speeds (rad/s).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"sample"`; the state is then unchanged.
    pub fn step(&mut self, torque: [T; 2], speed: [T; 2]) -> Result<BaselineOutput<T>, Error> {
        TwoPhase::step(self, &(torque, speed))
    }

    /// The sum that is finite exactly when the evaluation may be committed.
    #[inline(always)]
    pub(crate) fn check_value(&self, e: &BaselineEval<T>) -> T {
        (e.out.residual[0] + e.out.residual[1] + e.mean)
            + (e.out.raw_difference + e.out.difference)
            + (e.raw_sum + e.out.sum)
            + (e.offset[0] + e.offset[1])
            + e.next.as_ref().map_or(T::zero(), |n| {
                // every entry of θ and P (a P that overflowed is not bounded: see `rls`)
                let p = |s: &RlsState<T, 3>| s.covariance.iter().fold(T::zero(), |a, r| a + sum(r));
                (sum(&n[0].theta) + sum(&n[1].theta)) + (p(&n[0]) + p(&n[1]))
            })
    }

    /// The period's arithmetic without the check.
    #[inline(always)]
    pub(crate) fn compute(&self, torque: [T; 2], speed: [T; 2]) -> BaselineEval<T> {
        let mut out = BaselineOutput {
            phase: self.phase,
            baseline: [T::zero(); 2],
            residual: [T::zero(); 2],
            raw_difference: T::zero(),
            difference: T::zero(),
            sum: T::zero(),
            noise: T::zero(),
            band: T::zero(),
            learned: false,
        };
        let motion = [
            self.regressors[0].peek(speed[0]),
            self.regressors[1].peek(speed[1]),
        ];
        // φ of each wheel: Q sgn_ε ω, Q ω / ω_s, Q ω̇ / α_s
        let mut regressors = [[T::zero(); 3]; 2];
        for k in 0..2 {
            let m = &motion[k];
            let phi = [
                m.filtered_sign,
                m.speed.value * self.inv_speed_scale,
                m.speed.derivative * self.inv_acceleration_scale,
            ];
            regressors[k] = phi;
            out.baseline[k] = self.rls[k].predict(&phi) + self.offset[k];
            out.residual[k] = torque[k] - out.baseline[k];
        }
        let driving =
            speed[0].abs() > self.params.min_speed && speed[1].abs() > self.params.min_speed;
        let raw = out.residual[0] - out.residual[1];
        out.raw_difference = raw;
        out.difference = self.difference.peek(raw);
        let raw_sum = out.residual[0] + out.residual[1];
        out.sum = self.sum.peek(raw_sum);
        let agree = out.difference.abs() < self.params.learn_band;
        let learn = match self.phase {
            BaselinePhase::Learning => true,
            BaselinePhase::Ready => agree,
        };
        let mut next = None;
        let mut offset = self.offset;
        match (self.phase, learn) {
            (BaselinePhase::Learning, _) => {
                next = Some([
                    self.rls[0].compute(&regressors[0], torque[0]).0,
                    self.rls[1].compute(&regressors[1], torque[1]).0,
                ]);
            }
            (BaselinePhase::Ready, true) => {
                for (o, r) in offset.iter_mut().zip(out.residual) {
                    *o += self.noise_weight * r;
                }
            }
            (BaselinePhase::Ready, false) => {}
        }
        out.learned = learn;
        let mean = if learn && driving {
            self.noise_mean + self.noise_weight * (out.difference.abs() - self.noise_mean)
        } else {
            self.noise_mean
        };
        out.noise = mean * c(1.253_314_137_315_500_3);
        out.band = self.band_per_mean * mean;

        let learned = self.learned_samples + u32::from(learn && driving);
        out.phase = if learned >= self.ready_samples {
            BaselinePhase::Ready
        } else {
            self.phase
        };
        BaselineEval {
            out,
            motion,
            next,
            offset,
            driving,
            raw,
            raw_sum,
            mean,
        }
    }

    /// Takes in a checked evaluation.
    #[inline(always)]
    pub(crate) fn commit(&mut self, e: &BaselineEval<T>) {
        for k in 0..2 {
            self.regressors[k].commit(&e.motion[k]);
            if let Some(n) = &e.next {
                self.rls[k].commit(&n[k]);
            }
        }
        self.offset = e.offset;
        self.difference.commit(e.raw, e.out.difference);
        self.sum.commit(e.raw_sum, e.out.sum);
        self.noise_mean = e.mean;
        if e.out.learned && e.driving {
            self.learned_samples = self.learned_samples.saturating_add(1);
        }
        self.phase = e.out.phase;
    }

    /// Back to learning from θ = 0.
    pub fn reset(&mut self) {
        for k in 0..2 {
            self.regressors[k].reset();
            self.rls[k].reset();
        }
        self.difference.reset();
        self.sum.reset();
        self.offset = [T::zero(); 2];
        self.noise_mean = T::zero();
        self.learned_samples = 0;
        self.phase = BaselinePhase::Learning;
    }

    /// The running state.
    pub fn state(&self) -> BaselineState<T> {
        let s = [self.rls[0].state(), self.rls[1].state()];
        BaselineState {
            theta: [s[0].theta, s[1].theta],
            covariance: [s[0].covariance, s[1].covariance],
            filters: [self.regressors[0].outputs(), self.regressors[1].outputs()],
            offset: self.offset,
            difference: self.difference.output(),
            sum: self.sum.output(),
            noise_mean: self.noise_mean,
            learned_samples: self.learned_samples,
            phase: self.phase,
        }
    }

    /// The settings.
    pub fn params(&self) -> &BaselineParams<T> {
        &self.params
    }
}

/// The learner's [`step`](BaselineLearner::step) in [`TwoPhase`] form: input (torques,
/// speeds), evaluation the [`BaselineEval`], output its [`BaselineOutput`].
///
/// ```text
/// check: (T̃_L + T̃_R + m̂) + (d_raw + d) + (Σ_raw + Σ) + (o_L + o_R) + Σθ + ΣP finite
/// ```
///
/// ```
/// use terrain_observer::{BaselineLearner, DriveParams, Error, Side, TwoPhase};
/// let p = DriveParams::<f64>::platform();
/// let b = BaselineLearner::new(p.baseline_default(), &p.observer_params(Side::Left), p.observer.friction_epsilon, p.sample_time)?;
/// // θ = 0 at the start: the residuals are the torques themselves
/// let e = b.compute(&([0.03, 0.01], [50.0, 50.0]));
/// assert_eq!(e.out.residual, [0.03, 0.01]);
/// // each torque finite, their sum not
/// let bad = ([f64::MAX, f64::MAX], [50.0, 50.0]);
/// assert_eq!(b.check(&bad, &b.compute(&bad)), Err(Error::NonFinite { name: "sample" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real> TwoPhase for BaselineLearner<T> {
    type Input = ([T; 2], [T; 2]);
    type Eval = BaselineEval<T>;
    type Output = BaselineOutput<T>;
    type State = BaselineState<T>;

    #[inline(always)]
    fn compute(&self, &(torque, speed): &([T; 2], [T; 2])) -> BaselineEval<T> {
        BaselineLearner::compute(self, torque, speed)
    }

    #[inline(always)]
    fn check(&self, _: &([T; 2], [T; 2]), e: &BaselineEval<T>) -> Result<(), Error> {
        if finite_fast(self.check_value(e)) {
            Ok(())
        } else {
            Err(Error::NonFinite { name: "sample" })
        }
    }

    #[inline(always)]
    fn commit(&mut self, e: &BaselineEval<T>) {
        BaselineLearner::commit(self, e);
    }

    #[inline(always)]
    fn output(e: &BaselineEval<T>) -> BaselineOutput<T> {
        e.out
    }

    fn state(&self) -> BaselineState<T> {
        BaselineLearner::state(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{DriveParams, Side};

    fn learner<T: Real>() -> BaselineLearner<T> {
        let p = DriveParams::<T>::platform();
        BaselineLearner::new(
            p.baseline_default(),
            &p.observer_params(Side::Left),
            p.observer.friction_epsilon,
            p.sample_time,
        )
        .unwrap()
    }

    fn the_residual_sum_passes_the_difference_filter_body<T: Real>() {
        let mut b = learner::<T>();
        // θ = 0 and no offset at the start: the residuals are the torques themselves, and
        // one period of the ZOH low-pass G_d = 3 rad/s passes (1 − e^(−G_d Ts)) of its input
        let (l, r): (T, T) = (c(0.03), c(0.01));
        let out = b.step([l, r], [c(50.0), c(50.0)]).unwrap();
        let gain: T = T::one() - (c::<T>(-3.0 * 1e-3)).exp();
        approx::assert_relative_eq!(out.sum, gain * (l + r), max_relative = c(1e-4));
        approx::assert_relative_eq!(out.difference, gain * (l - r), max_relative = c(1e-4));
        assert_eq!(b.state().sum, out.sum);
        // a second period moves it on from there, and a reset clears it
        let next = b.step([l, r], [c(50.0), c(50.0)]).unwrap();
        assert!(next.sum > out.sum && next.sum < l + r);
        b.reset();
        assert_eq!(b.state().sum, T::zero());
    }

    #[test]
    fn the_residual_sum_passes_the_difference_filter() {
        the_residual_sum_passes_the_difference_filter_body::<f32>();
        the_residual_sum_passes_the_difference_filter_body::<f64>();
    }
}
