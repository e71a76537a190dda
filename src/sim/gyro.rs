//! A MEMS yaw-rate gyro as a controller board carries it: turn-on bias, bias random walk,
//! white noise, scale error, quantisation, saturation and a sample of delay, each drawn per
//! robot from datasheet ranges; faults injectable like the encoders'.
//!
//! ```text
//! bias:      b[k] = b[k−1] + σ_b · √Ts · w_b[k]          b[0] = turn-on bias
//! sample:    x[k] = (1 + s) · ψ̇(k Ts) + b[k] + N / √(2 Ts) · w[k]
//!            N: noise density, rad/s/√Hz (white over the Nyquist band 1/(2 Ts))
//! reading:   q[k] = clamp(Δ · round(x[k] / Δ), ±full_scale),  Δ = 2 · full_scale / 2^bits
//! reported:  g[k] = q[k − d]                               (d samples late)
//!            w, w_b: independent standard normal draws from the gyro's own seeded stream
//! faults:    Missing { from, to }: None for from ≤ t < to;  Stuck { from }: the reading at
//!            `from` repeats;  BiasJump { at, size }: b jumps by `size` rad/s at t = at
//! ```
//!
//! [`GyroModel::draw`] takes the ranges of consumer parts (TDK ICM-42688-P, ST LSM6DSO, Bosch
//! BMI088 datasheets): turn-on bias up to ±0.5 °/s, noise density 0.005–0.02 °/s/√Hz, bias
//! random walk 0.001–0.005 °/s/√s, scale error ±2 %, 16 bits at ±250 °/s, one sample late.
//!
//! ```
//! use terrain_observer::sim::gyro::{GyroFault, GyroModel, SimGyro};
//! let mut g = SimGyro::new(GyroModel { bias: 0.01, ..GyroModel::ideal() }, GyroFault::None)?;
//! assert_eq!(g.read(0.2, 1e-3), Some(0.0)); // one sample late: the first reading is empty
//! let q = g.read(0.2, 1e-3).unwrap();      // the first sample, quantised
//! assert!((q - 0.21).abs() < 1e-4);
//! # Ok::<(), terrain_observer::Error>(())
//! ```

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::error::{Error, finite, non_negative, positive};

/// The most samples of delay a [`SimGyro`] can add.
pub const MAX_DELAY: usize = 4;

/// One gyro's error model (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GyroModel {
    /// Turn-on bias b₀, rad/s.
    pub bias: f64,
    /// Bias random walk σ_b, rad/s/√s.
    pub bias_walk: f64,
    /// White-noise density N, rad/s/√Hz.
    pub noise_density: f64,
    /// Scale-factor error s (0.02: reads 2 % high).
    pub scale_error: f64,
    /// Full-scale range, rad/s.
    pub full_scale: f64,
    /// Bits of the reading, `1..=32` (`None`: not quantised).
    pub bits: Option<u32>,
    /// Samples of delay d, `0..=MAX_DELAY`.
    pub delay: usize,
    /// Seed of the noise stream.
    pub seed: u64,
}

impl GyroModel {
    /// A gyro without error but one sample of delay, 16 bits at ±250 °/s.
    pub fn ideal() -> Self {
        GyroModel {
            bias: 0.0,
            bias_walk: 0.0,
            noise_density: 0.0,
            scale_error: 0.0,
            full_scale: 250.0_f64.to_radians(),
            bits: Some(16),
            delay: 1,
            seed: 0,
        }
    }

    /// A typical consumer MEMS gyro inside the datasheet ranges of the [module docs](self):
    /// 0.3 °/s of turn-on bias, a bias walk of 0.002 °/s/√s, 0.01 °/s/√Hz of white noise, a
    /// 1 % scale error, 16 bits at ±250 °/s, one sample late, its noise stream seeded with
    /// `seed`.
    ///
    /// ```
    /// use terrain_observer::sim::gyro::GyroModel;
    /// let m = GyroModel::consumer(7);
    /// assert!((m.bias - 0.3_f64.to_radians()).abs() < 1e-15);
    /// assert_eq!((m.scale_error, m.delay, m.bits), (0.01, 1, Some(16)));
    /// ```
    pub fn consumer(seed: u64) -> Self {
        let deg = 1.0_f64.to_radians();
        GyroModel {
            bias: 0.3 * deg,
            bias_walk: 0.002 * deg,
            noise_density: 0.01 * deg,
            scale_error: 0.01,
            seed,
            ..GyroModel::ideal()
        }
    }

    /// The worst corner of the datasheet ranges [`draw`](Self::draw) draws from: turn-on bias
    /// +0.5 °/s, a bias walk of 0.005 °/s/√s, 0.02 °/s/√Hz of white noise, a +2 % scale
    /// error, 16 bits at ±250 °/s, one sample late (the examples' gyro), its noise stream
    /// seeded with 0.
    ///
    /// ```
    /// use terrain_observer::sim::gyro::GyroModel;
    /// let m = GyroModel::worst_corner();
    /// assert!((m.noise_density - 0.02_f64.to_radians()).abs() < 1e-15);
    /// assert_eq!((m.scale_error, m.delay, m.bits), (0.02, 1, Some(16)));
    /// ```
    pub fn worst_corner() -> Self {
        let deg = 1.0_f64.to_radians();
        GyroModel {
            bias: 0.5 * deg,
            bias_walk: 0.005 * deg,
            noise_density: 0.02 * deg,
            scale_error: 0.02,
            ..GyroModel::ideal()
        }
    }

    /// One consumer MEMS gyro drawn from the datasheet ranges of the [module docs](self);
    /// its noise stream seeded from the same draws.
    ///
    /// ```
    /// use rand::SeedableRng;
    /// use terrain_observer::sim::gyro::GyroModel;
    /// let m = GyroModel::draw(&mut rand_chacha::ChaCha8Rng::seed_from_u64(1));
    /// assert!(m.bias.abs() <= 0.5_f64.to_radians() && m.scale_error.abs() <= 0.02);
    /// ```
    pub fn draw<R: Rng>(rng: &mut R) -> Self {
        let deg = 1.0_f64.to_radians();
        GyroModel {
            bias: rng.random_range(-0.5..=0.5) * deg,
            bias_walk: rng.random_range(0.001..=0.005) * deg,
            noise_density: rng.random_range(0.005..=0.02) * deg,
            scale_error: rng.random_range(-0.02..=0.02),
            full_scale: 250.0 * deg,
            bits: Some(16),
            delay: 1,
            seed: rng.random(),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`], [`Error::Negative`] or [`Error::NonPositive`] naming the field;
    /// [`Error::OutOfRange`] naming `"scale_error"` (not above −1), `"bits"` (outside 1..=32) or
    /// `"delay"` (over [`MAX_DELAY`]).
    pub fn validate(&self) -> Result<(), Error> {
        finite(self.bias, "bias")?;
        non_negative(self.bias_walk, "bias_walk")?;
        non_negative(self.noise_density, "noise_density")?;
        if finite(self.scale_error, "scale_error")? <= -1.0 {
            return Err(Error::OutOfRange {
                name: "scale_error",
                expected: "above -1",
            });
        }
        positive(self.full_scale, "full_scale")?;
        if self.bits.is_some_and(|b| !(1..=32).contains(&b)) {
            return Err(Error::OutOfRange {
                name: "bits",
                expected: "1 to 32 (None: not quantised)",
            });
        }
        if self.delay > MAX_DELAY {
            return Err(Error::OutOfRange {
                name: "delay",
                expected: "at most 4 samples",
            });
        }
        Ok(())
    }
}

/// A fault injected into a [`SimGyro`] (times in s from its first reading).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub enum GyroFault {
    /// No fault.
    #[default]
    None,
    /// No sample (`None`) for `from ≤ t < to`.
    Missing {
        /// Start, s.
        from: f64,
        /// End, s.
        to: f64,
    },
    /// From `from` on, the reading of that instant repeats.
    Stuck {
        /// Start, s.
        from: f64,
    },
    /// The bias jumps by `size` rad/s at `at`.
    BiasJump {
        /// When, s.
        at: f64,
        /// By how much, rad/s.
        size: f64,
    },
}

/// A simulated gyro with its state (bias, delay line, fault) and its noise stream.
#[derive(Debug, Clone)]
pub struct SimGyro {
    model: GyroModel,
    fault: GyroFault,
    rng: ChaCha8Rng,
    bias: f64,
    time: f64,
    line: [f64; MAX_DELAY + 1],
    filled: usize,
    stuck: Option<f64>,
    jumped: bool,
}

impl SimGyro {
    /// A gyro of `model` with `fault`.
    ///
    /// # Errors
    /// As [`GyroModel::validate`].
    pub fn new(model: GyroModel, fault: GyroFault) -> Result<Self, Error> {
        model.validate()?;
        Ok(SimGyro {
            model,
            fault,
            rng: ChaCha8Rng::seed_from_u64(model.seed),
            bias: model.bias,
            time: 0.0,
            line: [0.0; MAX_DELAY + 1],
            filled: 0,
            stuck: None,
            jumped: false,
        })
    }

    /// The model.
    pub fn model(&self) -> &GyroModel {
        &self.model
    }

    /// The bias b now, rad/s (what a perfect calibration would find).
    pub fn bias(&self) -> f64 {
        self.bias
    }

    /// One reading over a period of `period` s in which the robot turned at `yaw_rate`
    /// rad/s: the sample taken `delay` periods ago (0 before the first is out), or `None`
    /// where a [`GyroFault::Missing`] holds.
    pub fn read(&mut self, yaw_rate: f64, period: f64) -> Option<f64> {
        let m = self.model;
        let t = self.time;
        self.time += period;
        if let GyroFault::BiasJump { at, size } = self.fault {
            if !self.jumped && t >= at {
                self.bias += size;
                self.jumped = true;
            }
        }
        let w_b: f64 = StandardNormal.sample(&mut self.rng);
        let w: f64 = StandardNormal.sample(&mut self.rng);
        self.bias += m.bias_walk * period.sqrt() * w_b;
        let noise = if m.noise_density > 0.0 {
            m.noise_density / (2.0 * period).sqrt() * w
        } else {
            0.0
        };
        let x = (1.0 + m.scale_error) * yaw_rate + self.bias + noise;
        let q = match m.bits {
            Some(bits) => {
                let lsb = 2.0 * m.full_scale / 2f64.powi(bits as i32);
                (x / lsb).round() * lsb
            }
            None => x,
        };
        let mut q = q.clamp(-m.full_scale, m.full_scale);
        if let GyroFault::Stuck { from } = self.fault {
            if t >= from {
                q = *self.stuck.get_or_insert(q);
            }
        }
        // the delay line: newest at the end
        self.line.rotate_left(1);
        self.line[MAX_DELAY] = q;
        self.filled = (self.filled + 1).min(MAX_DELAY + 1);
        let reported = if self.filled > m.delay {
            self.line[MAX_DELAY - m.delay]
        } else {
            0.0
        };
        match self.fault {
            GyroFault::Missing { from, to } if t >= from && t < to => None,
            _ => Some(reported),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_reading_is_late_by_the_delay() {
        let mut g = SimGyro::new(
            GyroModel {
                delay: 2,
                ..GyroModel::ideal()
            },
            GyroFault::None,
        )
        .unwrap();
        let r: Vec<_> = [0.1, 0.2, 0.3, 0.4]
            .iter()
            .map(|&w| g.read(w, 1e-3).unwrap())
            .collect();
        let lsb = 2.0 * 250.0_f64.to_radians() / 65536.0;
        assert_eq!(r[0], 0.0);
        assert_eq!(r[1], 0.0);
        assert!((r[2] - 0.1).abs() <= lsb / 2.0);
        assert!((r[3] - 0.2).abs() <= lsb / 2.0);
    }

    #[test]
    fn the_noise_integrates_to_the_angle_random_walk_of_its_density() {
        // heading error after t: σ_ψ = N · √(t/2) for one-sided density N
        let n = 0.01_f64.to_radians();
        let (runs, steps, ts) = (200, 1000, 1e-3);
        let mut sq = 0.0;
        for seed in 0..runs {
            let mut g = SimGyro::new(
                GyroModel {
                    noise_density: n,
                    bits: None,
                    delay: 0,
                    seed,
                    ..GyroModel::ideal()
                },
                GyroFault::None,
            )
            .unwrap();
            let psi: f64 = (0..steps).map(|_| g.read(0.0, ts).unwrap() * ts).sum();
            sq += psi * psi;
        }
        let sigma = (sq / f64::from(runs as u32)).sqrt();
        let expected = n * (steps as f64 * ts / 2.0).sqrt();
        assert!(
            (sigma / expected - 1.0).abs() < 0.15,
            "{sigma} vs {expected}"
        );
    }

    #[test]
    fn faults_act_at_their_times() {
        let mut g = SimGyro::new(
            GyroModel {
                delay: 0,
                ..GyroModel::ideal()
            },
            GyroFault::Missing {
                from: 0.0005,
                to: 0.0025,
            },
        )
        .unwrap();
        let r: Vec<_> = (0..4).map(|_| g.read(0.1, 1e-3)).collect();
        assert!(r[0].is_some() && r[1].is_none() && r[2].is_none() && r[3].is_some());

        let mut g = SimGyro::new(GyroModel::ideal(), GyroFault::Stuck { from: 0.0 }).unwrap();
        g.read(0.1, 1e-3);
        let a = g.read(0.5, 1e-3);
        let b = g.read(0.9, 1e-3);
        assert_eq!(a, b);

        let mut g = SimGyro::new(
            GyroModel::ideal(),
            GyroFault::BiasJump {
                at: 0.0,
                size: 0.01,
            },
        )
        .unwrap();
        g.read(0.0, 1e-3);
        assert_eq!(g.bias(), 0.01);
    }

    #[test]
    fn a_reading_saturates_at_full_scale() {
        let mut g = SimGyro::new(
            GyroModel {
                delay: 0,
                ..GyroModel::ideal()
            },
            GyroFault::None,
        )
        .unwrap();
        assert_eq!(g.read(100.0, 1e-3), Some(250.0_f64.to_radians()));
    }

    #[test]
    fn bad_models_are_refused_by_name() {
        let bad = [
            (
                GyroModel {
                    noise_density: -1.0,
                    ..GyroModel::ideal()
                },
                "noise_density",
            ),
            (
                GyroModel {
                    delay: 5,
                    ..GyroModel::ideal()
                },
                "delay",
            ),
            (
                GyroModel {
                    scale_error: -1.0,
                    ..GyroModel::ideal()
                },
                "scale_error",
            ),
        ];
        for (m, name) in bad {
            let e = m.validate().unwrap_err();
            assert!(e.to_string().contains(name), "{e}");
        }
    }
}
