//! The fits of a window's corrected real parts R_i = Re H_i at the two tones (see the
//! [module docs](crate::drive::slope)): free through both points, or with the contact mass
//! given.

use super::SlopeVerdict;
use crate::real::{Real, c};

/// The free fit through both points 1/R_i = a + b/Ω_i²: (verdict, k, M).
pub(super) fn free_fit<T: Real>(real: [T; 2], omega: [T; 2]) -> (SlopeVerdict, T, T) {
    let unresolved = (SlopeVerdict::Unresolved, T::zero(), T::zero());
    if !(real[0] > T::zero() && real[1] > T::zero()) {
        return unresolved;
    }
    let (y1, y2) = (T::one() / real[0], T::one() / real[1]);
    let (x1, x2) = (
        T::one() / (omega[0] * omega[0]),
        T::one() / (omega[1] * omega[1]),
    );
    let b = (y1 - y2) / (x1 - x2);
    let a = y1 - b * x1;
    // (finite: both responses are positive and Ω1 < Ω2)
    if b <= T::zero() {
        return unresolved;
    }
    if a <= T::zero() {
        return (SlopeVerdict::Firm, T::zero(), T::zero());
    }
    let k = T::one() / a;
    (SlopeVerdict::Measured, k, (k / b).sqrt())
}

/// The fit of k with the reflected mass `m` known: least squares on the real parts over a
/// grid in ln k from 10⁻³ Ω1 M to 10³ Ω2 M, refined by golden-section search; (verdict, k,
/// M). Firm ground where k = ∞ (no real response) fits at least as well as the grid's best.
pub(super) fn mass_fit<T: Real>(real: [T; 2], omega: [T; 2], m: T) -> (SlopeVerdict, T, T) {
    let q = [(omega[0] * m).powi(2), (omega[1] * m).powi(2)];
    let cost = |u: T| {
        let k = u.exp();
        let mut s = T::zero();
        for i in 0..2 {
            let e = real[i] - k * q[i] / (k * k + q[i]);
            s += e * e;
        }
        s
    };
    // k from 10⁻³ Ω1 M to 10³ Ω2 M
    let ln1000: T = c::<T>(1000.0).ln();
    let lo = (omega[0] * m).ln() - ln1000;
    let hi = (omega[1] * m).ln() + ln1000;
    const GRID: u32 = 96;
    let du = (hi - lo) / c::<T>(f64::from(GRID));
    let mut best = (cost(lo), 0u32);
    for i in 1..=GRID {
        let v = cost(lo + du * c::<T>(f64::from(i)));
        if v < best.0 {
            best = (v, i);
        }
    }
    // k = ∞: no real response at all
    if real[0] * real[0] + real[1] * real[1] <= best.0 {
        return (SlopeVerdict::Firm, T::zero(), m);
    }
    if !best.0.is_finite() {
        return (SlopeVerdict::Unresolved, T::zero(), m);
    }
    let at = |i: u32| lo + du * c::<T>(f64::from(i));
    let (mut a, mut b) = (at(best.1.saturating_sub(1)), at(best.1 + 1));
    let g: T = c(0.618_033_988_749_894_9);
    let (mut x1, mut x2) = (b - g * (b - a), a + g * (b - a));
    let (mut f1, mut f2) = (cost(x1), cost(x2));
    for _ in 0..40 {
        if f1 < f2 {
            b = x2;
            x2 = x1;
            f2 = f1;
            x1 = b - g * (b - a);
            f1 = cost(x1);
        } else {
            a = x1;
            x1 = x2;
            f1 = f2;
            x2 = a + g * (b - a);
            f2 = cost(x2);
        }
    }
    let u = (a + b) * c::<T>(0.5);
    (SlopeVerdict::Measured, u.exp(), m)
}
