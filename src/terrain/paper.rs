//! The paper's terrain estimation from a wheel's rolling torque (paper section 2).
//!
//! ```text
//! rolling-resistance force at the contact:  F_r = n · T̂_roll / r         (N)
//! rolling-resistance coefficient:           f̂  = F_r / N = n · T̂_roll / (r · N)
//!     n: gear ratio (motor turns per wheel turn), r: wheel radius (m), N: normal load (N),
//!     T̂_roll: rolling torque at the motor shaft (N·m), gearbox efficiency taken as 1
//! class:  f̂ < firm_below → Firm (cement-like);  f̂ > loose_above → Loose (sand-like);
//!         in between → the class stays (hysteresis). A new class is taken only after it has
//!         been the candidate for min_dwell seconds without interruption, and only while the
//!         wheel turns faster than min_speed (no verdict near standstill).
//! ```
//!
//! Typical values (engineering tables): f ≈ 0.01–0.02 for rubber on cement, 0.15–0.3 on
//! loose dry sand.
//!
//! The wheel's radius, gear ratio and load come from a [`Wheel`]; the thresholds from
//! [`TerrainParams`]; the sample time is given to [`TerrainEstimator::new`].

use crate::error::{Error, finite, non_negative, positive};
use crate::geometry::Wheel;
use crate::real::{Real, both_finite, samples};

/// What a wheel is rolling on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Surface {
    /// No verdict yet.
    #[default]
    Unknown,
    /// Low rolling resistance: cement-like.
    Firm,
    /// High rolling resistance: sand-like.
    Loose,
}

/// Settings of a [`TerrainEstimator`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TerrainParams<T> {
    /// Below this coefficient the surface is firm.
    pub firm_below: T,
    /// Above this coefficient the surface is loose (≥ `firm_below`).
    pub loose_above: T,
    /// How long a new class must persist before it is taken, s.
    pub min_dwell: T,
    /// Motor speed below which no verdict is made, rad/s.
    pub min_speed: T,
}

impl<T: Real> TerrainParams<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`], [`Error::NonPositive`] or [`Error::Negative`] naming the field;
    /// [`Error::OutOfRange`] naming `"loose_above"` if it is below `firm_below`.
    pub fn validate(&self) -> Result<(), Error> {
        non_negative(self.firm_below, "firm_below")?;
        finite(self.loose_above, "loose_above")?;
        if self.loose_above < self.firm_below {
            return Err(Error::OutOfRange {
                name: "loose_above",
                expected: "at least firm_below",
            });
        }
        non_negative(self.min_dwell, "min_dwell")?;
        non_negative(self.min_speed, "min_speed")?;
        Ok(())
    }
}

/// Everything one [`TerrainEstimator::step`] computed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TerrainOutput<T> {
    /// Estimated rolling-resistance coefficient f̂ (dimensionless).
    pub coefficient: T,
    /// Rolling-resistance force n·T̂/r, N.
    pub force: T,
    /// The class this sample alone suggests (hysteresis applied, dwell not).
    pub candidate: Surface,
    /// The class after hysteresis and dwell.
    pub surface: Surface,
    /// Whether the wheel turned fast enough for a verdict.
    pub moving: bool,
    /// Whether `surface` changed at this sample.
    pub changed: bool,
}

/// The running state of a [`TerrainEstimator`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TerrainState {
    /// The class taken.
    pub surface: Surface,
    /// The candidate class waiting for its dwell time.
    pub pending: Surface,
    /// How many samples the candidate has persisted.
    pub pending_samples: u32,
}

/// Per-wheel terrain classification from the rolling torque (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{Surface, TerrainEstimator, TerrainParams, Wheel};
/// let wheel = Wheel { radius: 0.05_f64, gear_ratio: 10.0, normal_load: 14.7 };
/// let p = TerrainParams { firm_below: 0.06, loose_above: 0.12, min_dwell: 0.1, min_speed: 5.0 };
/// let mut est = TerrainEstimator::new(p, &wheel, 1e-3)?;
/// // sand: f = 0.25 → T_roll = f·N·r/n = 0.018375 N·m at the motor
/// let mut out = est.step(0.018375, 60.0)?;
/// approx::assert_relative_eq!(out.coefficient, 0.25, max_relative = 1e-12);
/// for _ in 0..100 { out = est.step(0.018375, 60.0)?; }
/// assert_eq!(out.surface, Surface::Loose);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerrainEstimator<T> {
    params: TerrainParams<T>,
    normal_load: T,
    to_coefficient: T,
    dwell_samples: u32,
    surface: Surface,
    pending: Surface,
    pending_samples: u32,
}

impl<T: Real> TerrainEstimator<T> {
    /// Validates `params` and `wheel` at `sample_time` (s) and starts with no verdict.
    ///
    /// # Errors
    /// See [`TerrainParams::validate`] and [`Wheel::validate`]; [`Error::NonPositive`] or
    /// [`Error::NonFinite`] naming `"sample_time"`.
    pub fn new(params: TerrainParams<T>, wheel: &Wheel<T>, sample_time: T) -> Result<Self, Error> {
        params.validate()?;
        wheel.validate()?;
        let ts = positive(sample_time, "sample_time")?;
        let dwell_samples = samples(params.min_dwell, ts);
        Ok(Self {
            params,
            normal_load: wheel.normal_load,
            to_coefficient: finite(
                wheel.gear_ratio / (wheel.radius * wheel.normal_load),
                "normal_load",
            )?,
            dwell_samples,
            surface: Surface::Unknown,
            pending: Surface::Unknown,
            pending_samples: 0,
        })
    }

    /// Classifies one sample of rolling torque at the motor shaft `rolling_torque` (N·m)
    /// while the motor turns at `speed` (rad/s).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"rolling_torque"` or `"speed"`; the state is then unchanged.
    pub fn step(&mut self, rolling_torque: T, speed: T) -> Result<TerrainOutput<T>, Error> {
        if !both_finite(rolling_torque, speed) {
            finite(rolling_torque, "rolling_torque")?;
            return Err(Error::NonFinite { name: "speed" });
        }
        Ok(self.update(rolling_torque, speed))
    }

    /// [`step`](Self::step) for inputs known to be finite.
    #[inline(always)]
    pub(crate) fn update(&mut self, rolling_torque: T, speed: T) -> TerrainOutput<T> {
        let coefficient = rolling_torque * self.to_coefficient;
        let p = &self.params;
        let candidate = if coefficient > p.loose_above {
            Surface::Loose
        } else if coefficient < p.firm_below {
            Surface::Firm
        } else {
            self.surface
        };
        let moving = speed.abs() >= p.min_speed;
        let before = self.surface;
        if !moving || candidate == self.surface {
            self.pending = self.surface;
            self.pending_samples = 0;
        } else {
            if candidate != self.pending {
                self.pending = candidate;
                self.pending_samples = 0;
            }
            self.pending_samples = self.pending_samples.saturating_add(1);
            if self.pending_samples >= self.dwell_samples {
                self.surface = candidate;
                self.pending_samples = 0;
            }
        }
        TerrainOutput {
            coefficient,
            force: coefficient * self.normal_load,
            candidate,
            surface: self.surface,
            moving,
            changed: self.surface != before,
        }
    }

    /// The current class.
    pub fn surface(&self) -> Surface {
        self.surface
    }

    /// The settings.
    pub fn params(&self) -> &TerrainParams<T> {
        &self.params
    }

    /// How many samples a new class must persist (⌈min_dwell / Ts⌉).
    pub fn dwell_samples(&self) -> u32 {
        self.dwell_samples
    }

    /// Back to no verdict.
    pub fn reset(&mut self) {
        self.surface = Surface::Unknown;
        self.pending = Surface::Unknown;
        self.pending_samples = 0;
    }

    /// The running state.
    pub fn state(&self) -> TerrainState {
        TerrainState {
            surface: self.surface,
            pending: self.pending,
            pending_samples: self.pending_samples,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> TerrainParams<f64> {
        TerrainParams {
            firm_below: 0.06,
            loose_above: 0.12,
            min_dwell: 0.05,
            min_speed: 5.0,
        }
    }

    const WHEEL: Wheel<f64> = Wheel {
        radius: 0.05,
        gear_ratio: 10.0,
        normal_load: 14.7,
    };

    fn estimator(p: TerrainParams<f64>) -> Result<TerrainEstimator<f64>, Error> {
        TerrainEstimator::new(p, &WHEEL, 1e-3)
    }

    fn torque_for(f: f64) -> f64 {
        f * 14.7 * 0.05 / 10.0
    }

    #[test]
    fn the_first_verdict_waits_for_the_dwell_time() {
        let mut e = estimator(params()).unwrap();
        assert_eq!(e.dwell_samples(), 50);
        for _ in 0..49 {
            assert_eq!(
                e.step(torque_for(0.015), 50.0).unwrap().surface,
                Surface::Unknown
            );
        }
        let out = e.step(torque_for(0.015), 50.0).unwrap();
        assert_eq!(out.surface, Surface::Firm);
        assert!(out.changed);
    }

    #[test]
    fn inside_the_hysteresis_band_the_class_stays() {
        let mut e = estimator(params()).unwrap();
        for _ in 0..60 {
            e.step(torque_for(0.3), 50.0).unwrap();
        }
        assert_eq!(e.surface(), Surface::Loose);
        for _ in 0..500 {
            assert_eq!(
                e.step(torque_for(0.07), 50.0).unwrap().surface,
                Surface::Loose
            );
        }
    }

    #[test]
    fn a_short_excursion_does_not_flip_the_class() {
        let mut e = estimator(params()).unwrap();
        for _ in 0..60 {
            e.step(torque_for(0.015), 50.0).unwrap();
        }
        for k in 0..1000 {
            let f = if k % 40 < 30 { 0.3 } else { 0.015 };
            e.step(torque_for(f), 50.0).unwrap();
        }
        assert_eq!(e.surface(), Surface::Firm);
    }

    #[test]
    fn no_verdict_is_made_near_standstill() {
        let mut e = estimator(params()).unwrap();
        for _ in 0..200 {
            let out = e.step(torque_for(0.3), 1.0).unwrap();
            assert!(!out.moving);
        }
        assert_eq!(e.surface(), Surface::Unknown);
    }

    #[test]
    fn bad_samples_and_parameters_are_named() {
        let mut e = estimator(params()).unwrap();
        assert_eq!(
            e.step(f64::NAN, 1.0),
            Err(Error::NonFinite {
                name: "rolling_torque"
            })
        );
        assert_eq!(
            e.step(0.0, f64::INFINITY),
            Err(Error::NonFinite { name: "speed" })
        );
        let mut p = params();
        p.loose_above = 0.01;
        assert_eq!(
            estimator(p),
            Err(Error::OutOfRange {
                name: "loose_above",
                expected: "at least firm_below"
            })
        );
        let light = Wheel {
            normal_load: 0.0,
            ..WHEEL
        };
        assert_eq!(
            TerrainEstimator::new(params(), &light, 1e-3),
            Err(Error::NonPositive {
                name: "normal_load"
            })
        );
        assert_eq!(
            TerrainEstimator::new(params(), &WHEEL, -1e-3),
            Err(Error::NonPositive {
                name: "sample_time"
            })
        );
    }
}
