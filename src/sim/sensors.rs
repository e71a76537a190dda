//! The robot's only sensors: a shaft encoder and a current sensor on each motor, with seeded
//! noise so every run is reproducible.
//!
//! ```text
//! encoder:  count = ⌊θ · CPR / 2π⌋,   ω̂[k] = (count[k] − count[k−1]) · 2π / (CPR · Ts)
//! current:  î = clamp(gain · i + offset + n, ±limit),   n ~ N(0, σ²)   (ChaCha8 from `seed`)
//! ```
//!
//! Faults for the reliability studies: an encoder that sticks (its count freezes) or drops a
//! share of its counts from a given time (whole counts, each period's fraction dropped: see
//! [`EncoderFault::DropCounts`]), and per-wheel current offset, gain error and
//! saturation.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::robot::RobotState;
use crate::error::{Error, finite, non_negative, within};
use crate::geometry::Side;
use crate::real::clamp;

/// An encoder fault on one wheel from time `from_s` on.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum EncoderFault {
    /// No fault.
    #[default]
    None,
    /// The count freezes: the speed reads 0.
    Stuck {
        /// The wheel.
        side: Side,
        /// From this time, s.
        from_s: f64,
    },
    /// Only a share `keep` of the counts arrives, in whole counts: from `from_s` on, each
    /// period's true counts Δ are reported as ⌊keep·Δ⌋, and the fraction is dropped in every
    /// period, not carried to the next:
    ///
    /// ```text
    /// reported[k] = reported[k−1] + ⌊keep · Δ[k]⌋,   Δ[k] = count[k] − count[k−1]   (counts)
    /// ω̂[k] = ⌊keep · Δ[k]⌋ · 2π / (CPR · Ts)                                        (rad/s)
    /// ```
    ///
    /// So the speed reads keep·ω less up to one count per period when the shaft turns
    /// forward, and up to one count more in magnitude when it turns backward (⌊·⌋ rounds
    /// towards −∞): with keep = 0.99 at 10 counts a period it reads 9 counts, 0.90·ω (and −10
    /// counts, 1.0·ω, at −10). The fewer counts a period, the further below keep·ω it reads.
    /// `keep` = 1 reports every count; `keep` = 0 reads as a stuck encoder.
    ///
    /// ```
    /// use terrain_observer::Side;
    /// use terrain_observer::sim::{EncoderFault, RobotState, SensorParams, Sensors};
    /// let fault = EncoderFault::DropCounts { side: Side::Left, from_s: 0.0, keep: 0.99 };
    /// let mut s = Sensors::new(SensorParams { encoder_fault: fault, ..SensorParams::default() })?;
    /// let per_count = 2.0 * core::f64::consts::PI / 16384.0; // rad
    /// let mut state = RobotState::default();
    /// let mut read = |counts: f64| {
    ///     // both shafts half a count past `counts`
    ///     state.left_angle = (counts + 0.5) * per_count;
    ///     state.right_angle = state.left_angle;
    ///     s.read(&state, 1e-3)
    /// };
    /// for k in 1..=3 {
    ///     let m = read(10.0 * k as f64); // 10 counts a period
    ///     // 0.99 · 10 = 9.9 counts, floored to 9: 0.90 ω, not 0.99 ω
    ///     approx::assert_relative_eq!(m.left_speed, 0.9 * m.right_speed, max_relative = 1e-12);
    /// }
    /// let m = read(20.0); // 10 counts back: ⌊−9.9⌋ = −10, the whole speed
    /// approx::assert_relative_eq!(m.left_speed, m.right_speed, max_relative = 1e-12);
    /// assert_eq!(s.counts(), [17, 20]);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    DropCounts {
        /// The wheel.
        side: Side,
        /// From this time, s.
        from_s: f64,
        /// Share of counts kept, in [0, 1].
        keep: f64,
    },
}

/// Sensor settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SensorParams {
    /// Encoder counts per motor revolution (after quadrature decoding).
    pub counts_per_rev: u32,
    /// Standard deviation of the current noise σ, A.
    pub current_noise: f64,
    /// Current offset of the (left, right) sensor, A.
    pub current_offset: [f64; 2],
    /// Current gain of the (left, right) sensor (1 = exact).
    pub current_gain: [f64; 2],
    /// Saturation of the current sensors, A (∞ = none).
    pub current_limit: f64,
    /// An encoder fault.
    pub encoder_fault: EncoderFault,
    /// Seed of the noise.
    pub seed: u64,
}

impl SensorParams {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonPositive`] naming `"counts_per_rev"` (0) or `"current_limit"` (not above
    /// 0; ∞ is allowed); [`Error::NonFinite`] or [`Error::Negative`] naming
    /// `"current_noise"`, `"current_offset"` or `"current_gain"`; for the encoder fault
    /// `"from_s"` (finite) and `"keep"` (in [0, 1]).
    ///
    /// ```
    /// use terrain_observer::Error;
    /// use terrain_observer::sim::SensorParams;
    /// let p = SensorParams { counts_per_rev: 0, ..SensorParams::default() };
    /// assert_eq!(p.validate(), Err(Error::NonPositive { name: "counts_per_rev" }));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        if self.counts_per_rev == 0 {
            return Err(Error::NonPositive {
                name: "counts_per_rev",
            });
        }
        non_negative(self.current_noise, "current_noise")?;
        for k in 0..2 {
            finite(self.current_offset[k], "current_offset")?;
            finite(self.current_gain[k], "current_gain")?;
        }
        if self.current_limit.is_nan() || self.current_limit <= 0.0 {
            return Err(Error::NonPositive {
                name: "current_limit",
            });
        }
        match self.encoder_fault {
            EncoderFault::None => {}
            EncoderFault::Stuck { from_s, .. } => {
                finite(from_s, "from_s")?;
            }
            EncoderFault::DropCounts { from_s, keep, .. } => {
                finite(from_s, "from_s")?;
                within(keep, 0.0, 1.0, "keep", "in [0, 1]")?;
            }
        }
        Ok(())
    }
}

impl Default for SensorParams {
    /// A 4096-line optical encoder (16384 counts per revolution), 5 mA of current noise, no
    /// offset, gain error, saturation or encoder fault, seed 1.
    fn default() -> Self {
        Self {
            counts_per_rev: 16384,
            current_noise: 5e-3,
            current_offset: [0.0; 2],
            current_gain: [1.0; 2],
            current_limit: f64::INFINITY,
            encoder_fault: EncoderFault::None,
            seed: 1,
        }
    }
}

/// One sample of both motors' sensors.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Measurement {
    /// Measured left current, A.
    pub left_current: f64,
    /// Measured right current, A.
    pub right_current: f64,
    /// Left speed from encoder counts, rad/s.
    pub left_speed: f64,
    /// Right speed from encoder counts, rad/s.
    pub right_speed: f64,
}

/// The sensors with their state (last counts) and random stream.
#[derive(Debug, Clone)]
pub struct Sensors {
    params: SensorParams,
    rng: ChaCha8Rng,
    noise: Option<Normal<f64>>,
    counts: [i64; 2],
    /// The counts as the faulty encoder reports them.
    reported: [f64; 2],
    per_count: f64,
    counts_per_rad: f64,
    time: f64,
}

impl Sensors {
    /// Sensors reading a robot whose shafts start at angle 0.
    ///
    /// # Errors
    /// See [`SensorParams::validate`].
    pub fn new(params: SensorParams) -> Result<Self, Error> {
        params.validate()?;
        let cpr = f64::from(params.counts_per_rev);
        Ok(Self {
            params,
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            noise: (params.current_noise > 0.0)
                .then(|| Normal::new(0.0, params.current_noise).ok())
                .flatten(),
            counts: [0; 2],
            reported: [0.0; 2],
            time: 0.0,
            per_count: 2.0 * core::f64::consts::PI / cpr,
            counts_per_rad: cpr / (2.0 * core::f64::consts::PI),
        })
    }

    /// Back to the state of [`new`](Self::new): shafts at angle 0, time 0, the noise stream
    /// from its seed again.
    pub fn reset(&mut self) {
        self.rng = ChaCha8Rng::seed_from_u64(self.params.seed);
        self.counts = [0; 2];
        self.reported = [0.0; 2];
        self.time = 0.0;
    }

    /// The settings.
    pub fn params(&self) -> &SensorParams {
        &self.params
    }

    /// The (left, right) encoder counts as last reported (a faulty encoder's, not the true
    /// ones), 0 before the first [`read`](Self::read).
    ///
    /// ```
    /// use terrain_observer::sim::{RobotState, SensorParams, Sensors};
    /// let mut s = Sensors::new(SensorParams::default())?;
    /// s.read(&RobotState { left_angle: 1.0, ..RobotState::default() }, 1e-3);
    /// // ⌊1 rad · 16384 / 2π⌋
    /// assert_eq!(s.counts(), [2607, 0]);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn counts(&self) -> [i64; 2] {
        // whole counts, far inside i64 (`as` saturates, it cannot panic)
        [self.reported[0] as i64, self.reported[1] as i64]
    }

    /// Samples both motors; `period` is the time since the last sample (s).
    #[inline]
    pub fn read(&mut self, state: &RobotState, period: f64) -> Measurement {
        // floor(angle / per_count), inline (the baseline x86-64 target has no rounding
        // instruction, and `f64::floor` would be a libm call)
        let count = |angle: f64| {
            let x = angle * self.counts_per_rad;
            let c = x as i64;
            if (c as f64) > x { c - 1 } else { c }
        };
        let now = [count(state.left_angle), count(state.right_angle)];
        let p = &self.params;
        let per_count_per_s = self.per_count / period;
        let mut speed = [0.0; 2];
        for (k, side) in [Side::Left, Side::Right].into_iter().enumerate() {
            let delta = (now[k] - self.counts[k]) as f64;
            let keep = match p.encoder_fault {
                EncoderFault::Stuck { side: s, from_s } if s == side && self.time >= from_s => 0.0,
                EncoderFault::DropCounts {
                    side: s,
                    from_s,
                    keep,
                } if s == side && self.time >= from_s => keep,
                _ => 1.0,
            };
            if keep == 1.0 {
                self.reported[k] += delta;
                speed[k] = delta * per_count_per_s;
            } else {
                // whole counts only: a dropping encoder loses counts, it does not report
                // fractions
                let reported = (self.reported[k] + keep * delta).floor();
                speed[k] = (reported - self.reported[k]) * per_count_per_s;
                self.reported[k] = reported;
            }
        }
        self.counts = now;
        self.time += period;
        let mut current = |i: f64, k: usize| {
            let n = self.noise.map_or(0.0, |d| d.sample(&mut self.rng));
            let limit = p.current_limit;
            // the limit is validated positive; `clamp` never panics (unlike `f64::clamp`)
            clamp(
                p.current_gain[k] * i + p.current_offset[k] + n,
                -limit,
                limit,
            )
        };
        let il = current(state.left.current, 0);
        let ir = current(state.right.current, 1);
        Measurement {
            left_current: il,
            right_current: ir,
            left_speed: speed[0],
            right_speed: speed[1],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_saturated_sensor_reads_its_limit() {
        let state = RobotState {
            left: crate::motor::MotorState {
                current: 0.5,
                speed: 1.0,
            },
            ..RobotState::default()
        };
        for (limit, expect) in [(0.2, 0.2), (f64::INFINITY, 0.5), (0.6, 0.5)] {
            let mut sensors = Sensors::new(SensorParams {
                current_noise: 0.0,
                current_limit: limit,
                ..SensorParams::default()
            })
            .unwrap();
            let m = sensors.read(&state, 1e-3);
            assert_eq!(m.left_current, expect, "limit {limit}");
        }
    }

    #[test]
    fn a_reset_sensor_reads_like_a_new_one() {
        let state = RobotState {
            left_angle: 3.0,
            ..RobotState::default()
        };
        let mut used = Sensors::new(SensorParams::default()).unwrap();
        for _ in 0..10 {
            used.read(&state, 1e-3);
        }
        used.reset();
        let mut fresh = Sensors::new(SensorParams::default()).unwrap();
        assert_eq!(used.read(&state, 1e-3), fresh.read(&state, 1e-3));
    }

    #[test]
    fn bad_settings_are_refused_by_name() {
        let bad = |p: SensorParams| Sensors::new(p).unwrap_err();
        let d = SensorParams::default();
        for limit in [-0.2, 0.0, f64::NAN] {
            assert_eq!(
                bad(SensorParams {
                    current_limit: limit,
                    ..d
                }),
                Error::NonPositive {
                    name: "current_limit"
                }
            );
        }
        assert_eq!(
            bad(SensorParams {
                current_noise: -1e-3,
                ..d
            }),
            Error::Negative {
                name: "current_noise"
            }
        );
        assert_eq!(
            bad(SensorParams {
                encoder_fault: EncoderFault::DropCounts {
                    side: Side::Left,
                    from_s: 1.0,
                    keep: 1.5
                },
                ..d
            }),
            Error::OutOfRange {
                name: "keep",
                expected: "in [0, 1]"
            }
        );
    }
}
