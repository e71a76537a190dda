//! The robot's only sensors: a shaft encoder and a current sensor on each motor, with seeded
//! noise so every run is reproducible.
//!
//! ```text
//! encoder:  count = ⌊θ · CPR / 2π⌋,   ω̂[k] = (count[k] − count[k−1]) · 2π / (CPR · Ts)
//! current:  î = gain · i + offset + n,   n ~ N(0, σ²)   (ChaCha8 from `seed`)
//! ```

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::robot::RobotState;

/// Sensor settings.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SensorParams {
    /// Encoder counts per motor revolution (after quadrature decoding).
    pub counts_per_rev: u32,
    /// Standard deviation of the current noise σ, A.
    pub current_noise: f64,
    /// Current offset, A.
    pub current_offset: f64,
    /// Current gain (1 = exact).
    pub current_gain: f64,
    /// Seed of the noise.
    pub seed: u64,
}

impl Default for SensorParams {
    /// A 4096-line optical encoder (16384 counts per revolution), 5 mA of current noise, no
    /// offset or gain error, seed 1.
    fn default() -> Self {
        Self {
            counts_per_rev: 16384,
            current_noise: 5e-3,
            current_offset: 0.0,
            current_gain: 1.0,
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
    per_count: f64,
}

impl Sensors {
    /// Sensors reading a robot whose shafts start at angle 0.
    pub fn new(params: SensorParams) -> Self {
        Self {
            params,
            rng: ChaCha8Rng::seed_from_u64(params.seed),
            noise: (params.current_noise > 0.0)
                .then(|| Normal::new(0.0, params.current_noise).ok())
                .flatten(),
            counts: [0; 2],
            per_count: 2.0 * core::f64::consts::PI / f64::from(params.counts_per_rev.max(1)),
        }
    }

    /// Samples both motors; `period` is the time since the last sample (s).
    pub fn read(&mut self, state: &RobotState, period: f64) -> Measurement {
        let count = |angle: f64| (angle / self.per_count).floor() as i64;
        let now = [count(state.left_angle), count(state.right_angle)];
        let speed = |k: usize| (now[k] - self.counts[k]) as f64 * self.per_count / period;
        let (wl, wr) = (speed(0), speed(1));
        self.counts = now;
        let p = self.params;
        let mut current = |i: f64| {
            let n = self.noise.map_or(0.0, |d| d.sample(&mut self.rng));
            p.current_gain * i + p.current_offset + n
        };
        let il = current(state.left.current);
        let ir = current(state.right.current);
        Measurement {
            left_current: il,
            right_current: ir,
            left_speed: wl,
            right_speed: wr,
        }
    }
}
