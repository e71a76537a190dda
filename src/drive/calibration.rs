//! Calibration of the torque difference on uniform ground (beyond the paper).
//!
//! ```text
//! while running:   S += ΔT[k],  n += 1          ΔT = T̂_L − T̂_R (N·m)
//! finish:          ΔT_0 = S / n                 (the offset, N·m)
//! afterwards:      the controller sees T̂_L − ΔT_0/2 and T̂_R + ΔT_0/2
//! ```
//!
//! Why: a nominal torque constant off by ε on one wheel scales everything that wheel's
//! observer sees, friction included, so its estimate carries a bias ε·(T_load + Bω + C),
//! which on small motors can exceed the terrain's own torque difference. Measured on one
//! surface at the speed that will be used, that bias is a constant offset of ΔT.

use crate::error::{Error, finite};
use crate::real::{Real, c, finite_fast};
use crate::step::TwoPhase;

/// The running state of an [`OffsetCalibration`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct CalibrationState<T> {
    /// The offset ΔT_0 in use, N·m.
    pub offset: T,
    /// The sum and count of a calibration in progress (`None`: not running).
    pub running: Option<(T, u32)>,
}

/// Averages the torque difference over a window and holds the result as an offset (see the
/// [module docs](self)).
///
/// ```
/// use terrain_observer::OffsetCalibration;
/// let mut cal = OffsetCalibration::<f64>::new();
/// cal.start();
/// for d in [0.010, 0.012, 0.011] { cal.step(d)?; }
/// approx::assert_relative_eq!(cal.finish()?, 0.011, max_relative = 1e-12);
/// let (l, r) = cal.corrected(0.02, 0.0);
/// approx::assert_relative_eq!(l, 0.0145, max_relative = 1e-12);
/// approx::assert_relative_eq!(r, 0.0055, max_relative = 1e-12);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct OffsetCalibration<T> {
    offset: T,
    running: Option<(T, u32)>,
}

impl<T: Real> OffsetCalibration<T> {
    /// No offset, not running.
    pub fn new() -> Self {
        Self {
            offset: T::zero(),
            running: None,
        }
    }

    /// Starts (or restarts) averaging; the offset in use is kept until
    /// [`finish`](Self::finish).
    pub fn start(&mut self) {
        self.running = Some((T::zero(), 0));
    }

    /// Whether a calibration is running.
    pub fn is_running(&self) -> bool {
        self.running.is_some()
    }

    /// Takes one torque difference ΔT (N·m) while running; does nothing otherwise. Returns
    /// the state after it.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"difference"` (not finite, or the sum overflows; refused
    /// whether running or not); the state is then unchanged.
    #[inline(always)]
    pub fn step(&mut self, difference: T) -> Result<CalibrationState<T>, Error> {
        TwoPhase::step(self, &difference)
    }

    /// Ends the calibration and takes the average as the offset (N·m), which it returns.
    ///
    /// # Errors
    /// [`Error::OutOfRange`] naming `"calibration"` if it was not started or saw no sample;
    /// nothing changes then (a started calibration keeps running).
    pub fn finish(&mut self) -> Result<T, Error> {
        match self.running {
            Some((sum, n)) if n > 0 => {
                self.offset = sum / c::<T>(f64::from(n));
                self.running = None;
                Ok(self.offset)
            }
            _ => Err(Error::OutOfRange {
                name: "calibration",
                expected: "started and fed at least one sample",
            }),
        }
    }

    /// The offset ΔT_0 in use, N·m.
    pub fn offset(&self) -> T {
        self.offset
    }

    /// Sets the offset (e.g. a stored calibration), N·m.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"difference_offset"`.
    pub fn set_offset(&mut self, offset: T) -> Result<(), Error> {
        self.offset = finite(offset, "difference_offset")?;
        Ok(())
    }

    /// The two torques with the offset removed, half from each: (T_L − ΔT_0/2, T_R + ΔT_0/2).
    #[inline(always)]
    pub fn corrected(&self, left: T, right: T) -> (T, T) {
        let half = self.offset * c::<T>(0.5);
        (left - half, right + half)
    }

    /// No offset, not running.
    pub fn reset(&mut self) {
        *self = Self::new();
    }

    /// The running state.
    pub fn state(&self) -> CalibrationState<T> {
        CalibrationState {
            offset: self.offset,
            running: self.running,
        }
    }
}

/// The calibration's [`step`](OffsetCalibration::step) in [`TwoPhase`] form: input ΔT,
/// evaluation and output the state after it.
///
/// ```text
/// running (S, n) → (S + ΔT, n + 1);  not running: unchanged;  check: ΔT and S + ΔT finite
/// ```
///
/// ```
/// use terrain_observer::{Error, OffsetCalibration, TwoPhase};
/// let mut cal = OffsetCalibration::<f64>::new();
/// cal.start();
/// let next = cal.compute(&0.25);
/// assert_eq!(next.running, Some((0.25, 1)));
/// assert_eq!(cal.check(&f64::NAN, &cal.compute(&f64::NAN)), Err(Error::NonFinite { name: "difference" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real> TwoPhase for OffsetCalibration<T> {
    type Input = T;
    type Eval = CalibrationState<T>;
    type Output = CalibrationState<T>;
    type State = CalibrationState<T>;

    #[inline(always)]
    fn compute(&self, difference: &T) -> CalibrationState<T> {
        CalibrationState {
            offset: self.offset,
            running: self
                .running
                .map(|(sum, n)| (sum + *difference, n.saturating_add(1))),
        }
    }

    #[inline(always)]
    fn check(&self, difference: &T, next: &CalibrationState<T>) -> Result<(), Error> {
        let sum = next.running.map_or(T::zero(), |(s, _)| s);
        if finite_fast(*difference + sum) {
            Ok(())
        } else {
            Err(Error::NonFinite { name: "difference" })
        }
    }

    #[inline(always)]
    fn commit(&mut self, next: &CalibrationState<T>) {
        self.running = next.running;
    }

    #[inline(always)]
    fn output(next: &CalibrationState<T>) -> CalibrationState<T> {
        *next
    }

    fn state(&self) -> CalibrationState<T> {
        OffsetCalibration::state(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finishing_without_samples_is_refused_and_keeps_the_offset() {
        let mut cal = OffsetCalibration::<f64>::new();
        cal.set_offset(0.004).unwrap();
        assert!(cal.finish().is_err());
        cal.start();
        let before = cal;
        assert!(matches!(
            cal.finish(),
            Err(Error::OutOfRange {
                name: "calibration",
                ..
            })
        ));
        assert_eq!(cal, before);
        assert!(cal.is_running());
        cal.step(0.002).unwrap();
        assert_eq!(cal.finish(), Ok(0.002));
    }

    #[test]
    fn samples_outside_a_calibration_are_ignored() {
        let mut cal = OffsetCalibration::<f64>::new();
        cal.step(1.0).unwrap();
        cal.start();
        cal.step(0.002).unwrap();
        cal.step(0.004).unwrap();
        assert_eq!(cal.finish(), Ok(0.003));
        cal.step(5.0).unwrap();
        assert_eq!(cal.offset(), 0.003);
        assert!(cal.set_offset(f64::NAN).is_err());
    }
}
