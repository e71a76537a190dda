//! The Q-filtered regressors of a motor's equations, shared by the batch identification of
//! [`ident`](super) and the online baseline identification of
//! [`drive::baseline`](crate::drive::baseline).
//!
//! Both sides of a motor equation pass through the observer's low-pass Q = G/(s+G); a
//! derivative then never needs a differentiated signal:
//!
//! ```text
//! Q u̇ = s·G/(s+G) u = G (u − Q u)          (exact for the continuous filter; for the
//!                                           Tustin filter the trapezoidal derivative of Q u)
//! motion regressors of a shaft speed ω:  Q sgn_ε(ω),  Q ω,  Q ω̇ = G (ω − Q ω)
//! ```

use crate::friction::SmoothSign;
use crate::observer::lowpass::LowPass;
use crate::real::Real;

/// One signal u through the Q-filter with its filtered derivative (see the
/// [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FilteredDerivative<T> {
    filter: LowPass<T>,
    cutoff: T,
}

/// One sample of a [`FilteredDerivative`], before it is taken in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct FilteredSample<T> {
    /// The input u.
    pub(crate) input: T,
    /// Q u.
    pub(crate) value: T,
    /// Q u̇ = G (u − Q u).
    pub(crate) derivative: T,
}

impl<T: Real> FilteredDerivative<T> {
    /// `filter`: the discretised Q with cut-off `cutoff` = G (rad/s).
    pub(crate) fn new(filter: LowPass<T>, cutoff: T) -> Self {
        Self { filter, cutoff }
    }

    /// The sample `u` would give, without taking it in.
    #[inline(always)]
    pub(crate) fn peek(&self, u: T) -> FilteredSample<T> {
        let q = self.filter.peek(u);
        FilteredSample {
            input: u,
            value: q,
            derivative: self.cutoff * (u - q),
        }
    }

    /// Takes in a sample computed by [`peek`](Self::peek).
    #[inline(always)]
    pub(crate) fn commit(&mut self, s: &FilteredSample<T>) {
        self.filter.commit(s.input, s.value);
    }

    /// Q u of the last sample taken in.
    pub(crate) fn output(&self) -> T {
        self.filter.output()
    }

    /// Back to zero.
    pub(crate) fn reset(&mut self) {
        self.filter.reset();
    }
}

/// The motion regressors of one shaft: Q sgn_ε(ω), Q ω and Q ω̇ (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MotionRegressor<T> {
    sign: SmoothSign<T>,
    sign_filter: LowPass<T>,
    speed: FilteredDerivative<T>,
}

/// One sample of a [`MotionRegressor`], before it is taken in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct MotionSample<T> {
    /// sgn_ε(ω).
    pub(crate) sign: T,
    /// Q sgn_ε(ω).
    pub(crate) filtered_sign: T,
    /// ω, Q ω and Q ω̇.
    pub(crate) speed: FilteredSample<T>,
}

impl<T: Real> MotionRegressor<T> {
    /// `filter`: the discretised Q with cut-off `cutoff` = G (rad/s); `sign`: sgn_ε.
    pub(crate) fn new(filter: LowPass<T>, cutoff: T, sign: SmoothSign<T>) -> Self {
        Self {
            sign,
            sign_filter: filter,
            speed: FilteredDerivative::new(filter, cutoff),
        }
    }

    /// The regressors a speed `speed` (rad/s) would give, without taking it in.
    #[inline(always)]
    pub(crate) fn peek(&self, speed: T) -> MotionSample<T> {
        let s = self.sign.at(speed);
        MotionSample {
            sign: s,
            filtered_sign: self.sign_filter.peek(s),
            speed: self.speed.peek(speed),
        }
    }

    /// Takes in a sample computed by [`peek`](Self::peek).
    #[inline(always)]
    pub(crate) fn commit(&mut self, s: &MotionSample<T>) {
        self.sign_filter.commit(s.sign, s.filtered_sign);
        self.speed.commit(&s.speed);
    }

    /// (Q sgn_ε ω, Q ω) of the last sample taken in.
    pub(crate) fn outputs(&self) -> [T; 2] {
        [self.sign_filter.output(), self.speed.output()]
    }

    /// Back to zero.
    pub(crate) fn reset(&mut self) {
        self.sign_filter.reset();
        self.speed.reset();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::discretise::Discretisation;

    #[test]
    fn the_filtered_derivative_of_a_ramp_settles_to_its_slope() {
        let (g, ts) = (10.0_f64, 1e-3);
        let f = LowPass::new(g, ts, Discretisation::Tustin).unwrap();
        let mut d = FilteredDerivative::new(f, g);
        let mut last = d.peek(0.0);
        for k in 0..5000 {
            last = d.peek(3.0 * k as f64 * ts);
            d.commit(&last);
        }
        approx::assert_relative_eq!(last.derivative, 3.0, max_relative = 1e-9);
        // Q u lags the ramp by 1/G
        approx::assert_relative_eq!(last.input - last.value, 3.0 / g, max_relative = 1e-9);
    }

    #[test]
    fn the_motion_regressors_of_a_steady_speed_are_its_sign_speed_and_no_acceleration() {
        let f = LowPass::new(10.0_f32, 1e-3, Discretisation::ZeroOrderHold).unwrap();
        let mut m = MotionRegressor::new(f, 10.0, SmoothSign::new(0.5));
        let mut s = m.peek(-20.0);
        for _ in 0..3000 {
            s = m.peek(-20.0);
            m.commit(&s);
        }
        approx::assert_relative_eq!(s.filtered_sign, -1.0, max_relative = 1e-5);
        approx::assert_relative_eq!(s.speed.value, -20.0, max_relative = 1e-5);
        assert!(s.speed.derivative.abs() < 1e-3);
        assert_eq!(m.outputs(), [s.filtered_sign, s.speed.value]);
        m.reset();
        assert_eq!(m.outputs(), [0.0, 0.0]);
    }
}
