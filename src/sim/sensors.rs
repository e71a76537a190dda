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
use super::skid::SkidState;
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

/// The sensors of a two-wheel robot: [`SkidSensors`] on its one axle, read from a
/// [`RobotState`] (the same draws, so the same readings, as `SkidSensors::<1>` with the same
/// settings), with the encoder faults of [`SensorParams::encoder_fault`].
#[derive(Debug, Clone)]
pub struct Sensors {
    axle: SkidSensors<1>,
}

impl Sensors {
    /// Sensors reading a robot whose shafts start at angle 0.
    ///
    /// # Errors
    /// See [`SensorParams::validate`].
    pub fn new(params: SensorParams) -> Result<Self, Error> {
        params.validate()?;
        Ok(Self {
            axle: SkidSensors::build(params),
        })
    }

    /// Back to the state of [`new`](Self::new): shafts at angle 0, time 0, the noise stream
    /// from its seed again.
    pub fn reset(&mut self) {
        self.axle.reset();
    }

    /// The settings.
    pub fn params(&self) -> &SensorParams {
        self.axle.params()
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
        self.axle.counts()[0]
    }

    /// Samples both motors; `period` is the time since the last sample (s).
    #[inline]
    pub fn read(&mut self, state: &RobotState, period: f64) -> Measurement {
        let m = self.axle.sample(
            &[[state.left_angle, state.right_angle]],
            &[[state.left.current, state.right.current]],
            period,
        );
        Measurement {
            left_current: m.current[0][0],
            right_current: m.current[0][1],
            left_speed: m.speed[0][0],
            right_speed: m.speed[0][1],
        }
    }
}

/// One sample of every motor's sensors (axle-major, index 0 left, 1 right).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkidMeasurement<const N: usize> {
    /// Measured currents, A.
    pub current: [[f64; 2]; N],
    /// Speeds from the encoder counts, rad/s.
    pub speed: [[f64; 2]; N],
}

/// Encoders and current sensors on all 2·N motors: the sensor model of the simulator
/// ([`Sensors`] is its two-wheel form).
///
/// ```text
/// encoder:  count = ⌊θ · CPR / 2π⌋,   ω̂[k] = (count[k] − count[k−1]) · 2π / (CPR · Ts)
/// current:  î = clamp(gain_side · i + offset_side + n, ±limit),   n ~ N(0, σ²)
/// noise:    one ChaCha8 stream seeded from `seed`, drawn axle by axle, left before right
/// ```
///
/// The side's offset and gain (`current_offset[0]`, `current_gain[0]` left, `[1]` right)
/// apply to every axle. For N = 1 the draws, and so the readings, are those of
/// [`Sensors`] with the same settings. [`new`](Self::new) refuses an encoder fault; a
/// closed-loop run (`sim::Run`) builds its sensors with one, acting on axle 0.
///
/// ```
/// use terrain_observer::sim::{SensorParams, SkidSensors, SkidState};
/// let mut sensors = SkidSensors::<2>::new(SensorParams { current_noise: 0.0, ..SensorParams::default() })?;
/// let mut state = SkidState::<2>::default();
/// state.angles[1][0] = 1.0;
/// let m = sensors.read(&state, 1e-3);
/// // ⌊1 rad · 16384 / 2π⌋ counts in 1 ms
/// approx::assert_relative_eq!(m.speed[1][0], 2607.0 * 2.0 * core::f64::consts::PI / 16384.0 / 1e-3);
/// assert_eq!(m.speed[0][0], 0.0);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct SkidSensors<const N: usize> {
    params: SensorParams,
    rng: ChaCha8Rng,
    noise: Option<Normal<f64>>,
    counts: [[i64; 2]; N],
    /// The counts as a faulty encoder reports them (the true counts without a fault).
    reported: [[f64; 2]; N],
    per_count: f64,
    counts_per_rad: f64,
    time: f64,
}

impl<const N: usize> SkidSensors<N> {
    /// Sensors reading a robot whose shafts start at angle 0.
    ///
    /// # Errors
    /// See [`SensorParams::validate`]; [`Error::OutOfRange`] naming `"encoder_fault"` for
    /// any fault but [`EncoderFault::None`].
    pub fn new(params: SensorParams) -> Result<Self, Error> {
        params.validate()?;
        if params.encoder_fault != EncoderFault::None {
            return Err(Error::OutOfRange {
                name: "encoder_fault",
                expected: "EncoderFault::None",
            });
        }
        Ok(Self::build(params))
    }

    /// The sensors of validated settings `params` (an encoder fault acts on axle 0).
    pub(super) fn build(params: SensorParams) -> Self {
        let cpr = f64::from(params.counts_per_rev);
        Self {
            params,
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            noise: (params.current_noise > 0.0)
                .then(|| Normal::new(0.0, params.current_noise).ok())
                .flatten(),
            counts: [[0; 2]; N],
            reported: [[0.0; 2]; N],
            per_count: 2.0 * core::f64::consts::PI / cpr,
            counts_per_rad: cpr / (2.0 * core::f64::consts::PI),
            time: 0.0,
        }
    }

    /// Back to the state of [`new`](Self::new): shafts at angle 0, time 0, the noise stream
    /// from its seed again.
    pub fn reset(&mut self) {
        self.rng = ChaCha8Rng::seed_from_u64(self.params.seed);
        self.counts = [[0; 2]; N];
        self.reported = [[0.0; 2]; N];
        self.time = 0.0;
    }

    /// The settings.
    pub fn params(&self) -> &SensorParams {
        &self.params
    }

    /// The encoder counts as last reported, 0 before the first [`read`](Self::read).
    pub fn counts(&self) -> [[i64; 2]; N] {
        // whole counts, far inside i64 (`as` saturates, it cannot panic)
        self.reported.map(|axle| axle.map(|c| c as i64))
    }

    /// Samples every motor; `period` is the time since the last sample (s).
    #[inline]
    pub fn read(&mut self, state: &SkidState<N>, period: f64) -> SkidMeasurement<N> {
        let currents = state.motors.map(|axle| axle.map(|m| m.current));
        self.sample(&state.angles, &currents, period)
    }

    /// Samples shafts at `angles` (rad) carrying `currents` (A), wheel by wheel (axle-major,
    /// left then right): the count, the speed over `period` (s) from the counts reported, then
    /// the current with its noise draw.
    #[inline]
    pub(super) fn sample(
        &mut self,
        angles: &[[f64; 2]; N],
        currents: &[[f64; 2]; N],
        period: f64,
    ) -> SkidMeasurement<N> {
        let per_count_per_s = self.per_count / period;
        let p = &self.params;
        let mut out = SkidMeasurement {
            current: [[0.0; 2]; N],
            speed: [[0.0; 2]; N],
        };
        for k in 0..N {
            for (w, side) in [Side::Left, Side::Right].into_iter().enumerate() {
                // floor(angle / per_count), inline (the baseline x86-64 target has no
                // rounding instruction, and `f64::floor` would be a libm call)
                let x = angles[k][w] * self.counts_per_rad;
                let c = x as i64;
                let now = if (c as f64) > x { c - 1 } else { c };
                let delta = (now - self.counts[k][w]) as f64;
                let keep = if k == 0 {
                    kept_share(p.encoder_fault, side, self.time)
                } else {
                    1.0
                };
                if keep == 1.0 {
                    self.reported[k][w] += delta;
                    out.speed[k][w] = delta * per_count_per_s;
                } else {
                    // whole counts only: a dropping encoder loses counts, it does not report
                    // fractions
                    let reported = (self.reported[k][w] + keep * delta).floor();
                    out.speed[k][w] = (reported - self.reported[k][w]) * per_count_per_s;
                    self.reported[k][w] = reported;
                }
                self.counts[k][w] = now;
                let n = self.noise.map_or(0.0, |d| d.sample(&mut self.rng));
                let limit = p.current_limit;
                // the limit is validated positive; `clamp` never panics (unlike `f64::clamp`)
                out.current[k][w] = clamp(
                    p.current_gain[w] * currents[k][w] + p.current_offset[w] + n,
                    -limit,
                    limit,
                );
            }
        }
        self.time += period;
        out
    }
}

/// The share of a period's counts the encoder of `side` reports at time `time` (s) under
/// `fault`: 0 stuck, `keep` dropping, 1 otherwise.
#[inline(always)]
fn kept_share(fault: EncoderFault, side: Side, time: f64) -> f64 {
    match fault {
        EncoderFault::Stuck { side: s, from_s } if s == side && time >= from_s => 0.0,
        EncoderFault::DropCounts {
            side: s,
            from_s,
            keep,
        } if s == side && time >= from_s => keep,
        _ => 1.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::motor::MotorState;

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

    #[test]
    fn one_axle_sensors_read_like_the_two_wheel_sensors() {
        let params = SensorParams {
            current_offset: [0.01, -0.02],
            current_gain: [1.01, 0.98],
            ..SensorParams::default()
        };
        let mut two = Sensors::new(params).unwrap();
        let mut skid = SkidSensors::<1>::new(params).unwrap();
        for t in 1..50 {
            let t = f64::from(t);
            let rs = RobotState {
                left: MotorState {
                    current: 0.3 * t.sin(),
                    speed: 0.0,
                },
                right: MotorState {
                    current: 0.2 * t.cos(),
                    speed: 0.0,
                },
                left_angle: 0.07 * t,
                right_angle: 0.05 * t * t,
                ..RobotState::default()
            };
            let mut ss = SkidState::<1>::default();
            ss.motors[0] = [rs.left, rs.right];
            ss.angles[0] = [rs.left_angle, rs.right_angle];
            let a = two.read(&rs, 1e-3);
            let b = skid.read(&ss, 1e-3);
            assert_eq!(
                [a.left_current, a.right_current, a.left_speed, a.right_speed],
                [
                    b.current[0][0],
                    b.current[0][1],
                    b.speed[0][0],
                    b.speed[0][1]
                ]
            );
        }
    }

    #[test]
    fn encoder_faults_are_refused_by_the_skid_sensors() {
        let p = SensorParams {
            encoder_fault: EncoderFault::Stuck {
                side: crate::geometry::Side::Left,
                from_s: 1.0,
            },
            ..SensorParams::default()
        };
        assert_eq!(
            SkidSensors::<2>::new(p).unwrap_err(),
            Error::OutOfRange {
                name: "encoder_fault",
                expected: "EncoderFault::None"
            }
        );
    }
}
