//! A yaw-rate gyro's heading, calibrated at standstill, its bias tracked against odometry, its
//! faults detected (beyond the paper: a MEMS gyro on the controller board measures the yaw
//! rate that the wheels' slip hides from the encoders).
//!
//! ```text
//! inputs per period k:   g[k]   the gyro's yaw rate, rad/s (counter-clockwise positive),
//!                               reported d samples late (it measured the period k − d);
//!                               None: no sample this period
//!                        ω̂[k]   the encoders' yaw rate r/(2 n L)·(ω_R − ω_L), rad/s
//!                        u[k]   the encoders' forward rate r/(2 n L)·(ω_R + ω_L), rad/s
//!                        still  the robot is commanded at rest (the true yaw rate is 0)
//!                        firm   odometry is trustworthy: no side on loose ground and no
//!                               correction acting (the caller decides, e.g. from the terrain
//!                               estimate; a drive: see `drive::FIRM_SLIP`)
//! reference rate:        ρ[k] = 0 while still,  ω̂[k − d] otherwise (odometry delayed like the gyro)
//! odometry's own error:  wheels whose radii differ by ε_L, ε_R from the nominal one turn a
//!                        straight run into an odometry yaw rate of (ε_L − ε_R)/2 · u; so
//!                        g − ρ = b + k·u + noise on firm ground, k = (ε_R − ε_L)/2
//!                        (dimensionless; u = 0 while still)
//! standstill bias:       while still for the first still_time T_s: b̂ = mean of g over it
//! confirmed blocks:      the periods are cut into blocks of T_c = confirm_time; block j's
//!                        means z_j of g − ρ and u_j of u count only if every period of it
//!                        was still or firm with a usable sample, and it is taken in only
//!                        once the n_c = confirm_blocks blocks after it counted too (a side
//!                        that meets sand is still read firm until the torque difference or
//!                        the terrain estimate has seen it; the wait keeps that odometry out)
//! bias and radius term:  a Kalman filter of θ = (b, k) on the confirmed blocks, its
//!                        variances in units of N²/2 (N = noise_density; the mean of white
//!                        noise over a time T has the variance N²/(2T)):
//!                        start  θ̂ = (b̂, 0),  P = diag(1/T_s, 2σ_k²/N²)   (σ_k =
//!                               radius_mismatch; T_s the standstill's length)
//!                        every block   P_bb ← P_bb + T_c/τ_b²   (the bias walks; τ_b =
//!                                      bias_time_constant: after about τ_b the walk is as
//!                                      large as the noise averaged over τ_b)
//!                        a block taken in (h = [1, u_j], R = 1/T_c):
//!                               ν = z_j − h·θ̂,  S = h P hᵀ + R,  K = P hᵀ / S,
//!                               θ̂ ← θ̂ + K ν,  P ← P − K S Kᵀ   (if track_odometry)
//!                        σ_k = 0: k̂ stays 0, a scalar tracker of b (exact wheels)
//! residual:              e[k] = g[k] − b̂ − k̂·u[k] − ρ[k]  (while still or firm; else 0,
//!                        shown only)
//! per block taken in:    ε_j = z_j − b̂ − k̂·u_j after the update (the block's error that
//!                        the bias and the radius term leave), e_f ← e_f + T_c/(τ_j + T_c)·(ε_j − e_f)
//!                        (a first moving block's radius term goes into k̂, not into e_f)
//! (no fault latched, and track_odometry):
//!                        ψ_g ← ψ_g − κ · T_c · (z_j − b̂_j − k̂·u_j)   (κ =
//!                        heading_correction, b̂_j the bias the block was integrated with:
//!                        the heading error the block left against odometry with its radius
//!                        term taken out is taken back)
//! heading:               ψ_g[k] = ψ_g[k−1] + Ts · (g[k] − b̂)     (gyro sample valid, no fault)
//!                        ψ_g[k] = ψ_g[k−1] + Ts · ω̂[k − d]       (missing or saturated:
//!                                                                  odometry coasts it)
//!                        ψ̂[k]  = ψ_g[k] + Ts · Σ_{j=0}^{d−1} ω̂[k − j]
//!                        (the d periods the gyro has not reported yet come from odometry)
//! odometry's heading:    ψ_o[k] = ψ_o[k−1] + Ts · (ρ[k] + k̂·u[k]),  and at the end of each
//!                        block taken in within the band below c = ψ_g − ψ_o (after its
//!                        heading correction)
//! faults (latched until reset; the drive should fall back to its sensorless heading):
//!   at the latch Δ = ψ_g − (ψ_o + c): the heading the faulty gyro integrated since the last
//!   block confirmed good, less odometry's over the same time (a bias jump on sand is seen
//!   only once the robot is on firm ground again; the heading error it left is taken back);
//!   after it ψ_g coasts on odometry, ψ_g[k] = ψ_g[k−1] + Ts · ω̂[k − d], and Δ is taken
//!   off ψ_g at no more than takeback_rate:  δ = clamp(Δ, ±takeback_rate·Ts),
//!   ψ_g ← ψ_g − δ,  Δ ← Δ − δ  (a drive hands the heading over to its sensorless one
//!   once Δ = 0)
//!   stuck:       the raw sample g repeats exactly, and over each stuck_samples of its
//!                repeats' still or firm periods |mean (ρ + k̂·u) − (g − b̂)| > stuck_rate
//!                (a steady turn read by a noise-free gyro repeats its sample too, and is
//!                not a fault; off firm ground ρ moves with the slip)
//!   bias jump:   |e_f| > jump_threshold after a confirmed block, or |k̂| > 4 σ_k
//!                (RADIUS_SIGMAS: a jump at a steady speed goes into k̂ as far as the data
//!                go, and no wheels are that far apart)
//! per sample (not latched):  missing (None), saturated (|g| ≥ 0.999 · full_scale)
//! ```
//!
//! During the standstill calibration ψ̂ stays 0 (the robot is at rest). A robot that moves
//! before `still_time` has passed takes the mean of the still samples it had (none: b̂ = 0)
//! and goes on (P_bb = 1/Ts then); every later standstill refines b̂ through the confirmed
//! blocks, and a change of speed on firm ground tells b from k. At a steady speed the two are
//! one sum b + k·u to the data: the standstill's b̂ holds, and k̂ takes the rest. The gyro's scale
//! error (±1–3 % on MEMS parts) is not estimated: it turns a heading change of Δψ into an
//! error of about that share of Δψ, which a straight run keeps small.
//!
//! ```
//! use terrain_observer::DriveParams;
//! use terrain_observer::gyro::{GyroHeading, GyroInput, GyroParams, GyroStatus};
//! let mut h = GyroHeading::new(DriveParams::<f64>::platform().gyro_default(), 1e-3)?;
//! // 1 s at rest: a gyro with a 0.01 rad/s offset
//! for _ in 0..1000 {
//!     h.step(&GyroInput { rate: Some(0.01), odometry_rate: 0.0, forward_rate: 0.0, still: true, firm: true })?;
//! }
//! // then 1 s turning at 0.2 rad/s; the gyro reports one period late, so its first
//! // sample is still the standstill's: the offset is taken out, the delay filled in
//! let turn = GyroInput { rate: Some(0.01), odometry_rate: 0.2, forward_rate: 2.0, still: false, firm: false };
//! let mut out = h.step(&turn)?;
//! for _ in 1..1000 {
//!     out = h.step(&GyroInput { rate: Some(0.21), ..turn })?;
//! }
//! assert!((out.bias - 0.01).abs() < 1e-12);
//! assert!((out.heading - 0.2).abs() < 1e-9);
//! assert_eq!(out.status, GyroStatus::Ok);
//! # Ok::<(), terrain_observer::Error>(())
//! ```

use crate::error::{Error, finite, non_negative, positive, within};
use crate::real::{Real, c, clamp, finite_fast, samples};
use crate::step::TwoPhase;

/// The most samples of delay a [`GyroHeading`] compensates.
pub const MAX_GYRO_DELAY: usize = 4;

/// How many σ_k ([`GyroParams::radius_mismatch`]) the radius term k̂ may reach before the
/// gyro's residual is taken for a bias jump instead (a jump at a steady speed looks like a
/// radius term to the data; wheels are not 4σ apart).
pub const RADIUS_SIGMAS: f64 = 4.0;

/// The most blocks a [`GyroHeading`] waits for before it takes a block in.
pub const MAX_CONFIRM_BLOCKS: usize = 4;

/// Settings of a [`GyroHeading`] (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GyroParams<T> {
    /// How long the robot stands still at the start for the bias, s (> 0).
    pub still_time: T,
    /// Time constant τ_b of the bias's walk, s (> 0): the process noise T_c/τ_b² per block
    /// of the bias tracker (in units of N²/2).
    pub bias_time_constant: T,
    /// The gyro's white-noise density N, rad/s/√Hz (> 0; the datasheet's rate noise
    /// density): it weighs the radius term's prior against the gyro's samples.
    pub noise_density: T,
    /// σ_k, the standard deviation of k = (ε_R − ε_L)/2, half the relative radius
    /// difference of the right and left wheels (≥ 0; 0: exact wheels, k̂ stays 0).
    pub radius_mismatch: T,
    /// Take the bias, the radius term and the heading from odometry over confirmed blocks
    /// (`false`: the standstill's bias alone; the bias jump is still judged there).
    pub track_odometry: bool,
    /// Samples the gyro reports late d, `0..=MAX_GYRO_DELAY`.
    pub delay: usize,
    /// The gyro's full-scale range, rad/s (> 0).
    pub full_scale: T,
    /// Still or firm periods of a repeated raw sample over which ρ is averaged (> 0).
    pub stuck_samples: u32,
    /// How far that mean of ρ must be from the repeated rate g − b̂ for a stuck gyro,
    /// rad/s (> 0).
    pub stuck_rate: T,
    /// Filtered residual |e_f| above which the bias has jumped, rad/s (> 0).
    pub jump_threshold: T,
    /// Time constant τ_j of the residual's low-pass over confirmed blocks, s (> 0).
    pub jump_time: T,
    /// Length T_c of a block of the bias's residual, s (> 0).
    pub confirm_time: T,
    /// Blocks n_c that must follow a block, each still or firm throughout, before it is
    /// taken in, `1..=MAX_CONFIRM_BLOCKS`.
    pub confirm_blocks: usize,
    /// Share κ of a confirmed block's heading error taken back from the gyro's heading,
    /// in [0, 1] (0: the bias alone is corrected).
    pub heading_correction: T,
    /// The rate at which a latched fault's faulty stretch is taken back from the heading,
    /// rad/s (> 0; see the [module docs](self)).
    pub takeback_rate: T,
}

impl<T: Real> GyroParams<T> {
    /// The values of [`DriveParams::gyro_default`](crate::DriveParams::gyro_default).
    pub(crate) fn defaults() -> Self {
        GyroParams {
            still_time: T::one(),
            bias_time_constant: c(10.0),
            noise_density: c(0.01_f64.to_radians()),
            radius_mismatch: c(0.005),
            track_odometry: true,
            delay: 1,
            full_scale: c(250.0_f64.to_radians()),
            stuck_samples: 50,
            stuck_rate: c(0.05),
            jump_threshold: c(0.5_f64.to_radians()),
            jump_time: c(0.5),
            confirm_time: c(0.25),
            confirm_blocks: 1,
            heading_correction: T::one(),
            takeback_rate: c(0.5),
        }
    }

    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming the field; [`Error::OutOfRange`]
    /// naming `"delay"` above [`MAX_GYRO_DELAY`] or `"confirm_blocks"` outside
    /// `1..=MAX_CONFIRM_BLOCKS`.
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.still_time, "still_time")?;
        positive(self.bias_time_constant, "bias_time_constant")?;
        positive(self.noise_density, "noise_density")?;
        non_negative(self.radius_mismatch, "radius_mismatch")?;
        if self.delay > MAX_GYRO_DELAY {
            return Err(Error::OutOfRange {
                name: "delay",
                expected: "at most MAX_GYRO_DELAY (4) samples",
            });
        }
        positive(self.full_scale, "full_scale")?;
        if self.stuck_samples == 0 {
            return Err(Error::NonPositive {
                name: "stuck_samples",
            });
        }
        positive(self.stuck_rate, "stuck_rate")?;
        positive(self.jump_threshold, "jump_threshold")?;
        positive(self.jump_time, "jump_time")?;
        positive(self.confirm_time, "confirm_time")?;
        if self.confirm_blocks == 0 || self.confirm_blocks > MAX_CONFIRM_BLOCKS {
            return Err(Error::OutOfRange {
                name: "confirm_blocks",
                expected: "1 to MAX_CONFIRM_BLOCKS (4) blocks",
            });
        }
        positive(self.takeback_rate, "takeback_rate")?;
        let k = non_negative(self.heading_correction, "heading_correction")?;
        within(k, T::zero(), T::one(), "heading_correction", "in [0, 1]")?;
        Ok(())
    }
}

/// One period's measurements for [`GyroHeading::step`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroInput<T> {
    /// The gyro's yaw rate g, rad/s (counter-clockwise positive); `None`: no sample.
    pub rate: Option<T>,
    /// The encoders' yaw rate ω̂ = r/(2 n L)·(ω_R − ω_L), rad/s.
    pub odometry_rate: T,
    /// The encoders' forward rate u = r/(2 n L)·(ω_R + ω_L), rad/s (the forward speed over
    /// the half track: what a radius mismatch k turns into an odometry yaw rate k·u).
    pub forward_rate: T,
    /// The robot is commanded at rest.
    pub still: bool,
    /// Odometry is trustworthy (both sides on firm ground, no correction acting).
    pub firm: bool,
}

/// How a [`GyroHeading`]'s period went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum GyroStatus {
    /// Standing still for the starting bias.
    #[default]
    Calibrating,
    /// The sample was used.
    Ok,
    /// No sample this period: odometry coasted the heading.
    Missing,
    /// The sample was at full scale: odometry coasted the heading.
    Saturated,
    /// The gyro repeats one value while the robot turns (latched).
    Stuck,
    /// The residual against odometry left its band: the bias jumped (latched).
    BiasJump,
}

impl GyroStatus {
    /// A latched fault: the gyro's heading should no longer be used.
    pub fn is_fault(self) -> bool {
        matches!(self, GyroStatus::Stuck | GyroStatus::BiasJump)
    }
}

/// Everything one [`GyroHeading::step`] computed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GyroOutput<T> {
    /// The heading ψ̂ after this period, the delay filled in from odometry, rad.
    pub heading: T,
    /// The yaw rate ψ_g integrated this period, rad/s (g − b̂, or the delayed odometry's).
    pub rate: T,
    /// The bias estimate b̂ after this period, rad/s.
    pub bias: T,
    /// The reference rate ρ the residual compared against (0 at rest), rad/s.
    pub reference_rate: T,
    /// The radius term k̂ after this period (dimensionless).
    pub radius_term: T,
    /// The heading a latched fault still has to take back, rad (0: none, or done).
    pub takeback: T,
    /// The residual e = g − b̂ − k̂·u − ρ (0 where it is not formed), rad/s.
    pub residual: T,
    /// Its low-pass e_f, rad/s.
    pub filtered_residual: T,
    /// How the period went (a latched fault stays until [`GyroHeading::reset`]).
    pub status: GyroStatus,
}

/// The running state of a [`GyroHeading`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GyroState<T> {
    /// ψ_g, the gyro's integrated heading up to the period it reported, rad.
    pub gyro_heading: T,
    /// b̂, rad/s.
    pub bias: T,
    /// e_f, rad/s.
    pub filtered_residual: T,
    /// The sum and count of the still samples of the starting calibration.
    pub still_sum: T,
    /// Still samples taken so far (the calibration ends at `still_time`).
    pub still_count: u32,
    /// The starting calibration is over.
    pub calibrated: bool,
    /// The last raw sample and how often it repeated while the robot turned.
    pub last_raw: Option<T>,
    /// Periods `last_raw` has been read in a row.
    pub repeats: u32,
    /// Σ ρ over the repeats' still or firm periods since the last check, rad/s.
    pub reference_sum: T,
    /// Those periods.
    pub reference_count: u32,
    /// A latched fault ([`GyroStatus::Stuck`] or [`GyroStatus::BiasJump`]), if any.
    pub fault: Option<GyroStatus>,
    /// The last `MAX_GYRO_DELAY + 1` odometry rates, newest at `newest`, rad/s.
    pub odometry: [T; MAX_GYRO_DELAY + 1],
    /// Index of the newest odometry rate in `odometry`.
    pub newest: usize,
    /// The present block: Σ (g − ρ) over it, rad/s.
    pub block_sum: T,
    /// The present block: Σ u over it, rad/s.
    pub block_forward: T,
    /// The present block's periods so far.
    pub block_periods: u32,
    /// Every period of the present block was still or firm with a usable sample.
    pub block_ok: bool,
    /// The last blocks, newest first.
    pub blocks: [GyroBlock<T>; MAX_CONFIRM_BLOCKS + 1],
    /// Which of them count: bit j for `blocks[j]`.
    pub counted: u8,
    /// Blocks completed so far (saturating).
    pub blocks_done: u32,
    /// k̂, the radius term (dimensionless).
    pub radius_term: T,
    /// ψ_o, odometry's heading: Σ Ts · (ρ + k̂·u), rad.
    pub odometry_heading: T,
    /// c, the offset ψ_g − ψ_o at the end of the last block taken in within the jump band, rad.
    pub good_offset: T,
    /// The heading still to take back after a latched fault, rad.
    pub takeback: T,
    /// The covariance P of (b̂, k̂) as [P_bb, P_bk, P_kk], in units of N²/2.
    pub covariance: [T; 3],
}

/// One complete block of a [`GyroHeading`]'s residual, waiting to be taken in.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct GyroBlock<T> {
    /// z, the block's mean of g − ρ, rad/s.
    pub mean: T,
    /// The block's mean of u, rad/s.
    pub forward: T,
    /// The bias b̂ the block's samples were integrated with, rad/s.
    pub bias: T,
    /// The offset ψ_g − ψ_o at the block's end, rad.
    pub offset: T,
}

/// A gyro heading with standstill calibration, online bias tracking, delay compensation and
/// fault detection (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GyroHeading<T> {
    params: GyroParams<T>,
    sample_time: T,
    still_samples: u32,
    residual_gain: T,
    block_periods: u32,
    inv_block: T,
    /// κ · Ts · (periods per block)
    heading_gain: T,
    /// 2σ_k²/N², the radius term's prior variance in units of N²/2
    radius_prior: T,
    /// T_c/τ_b², the bias's walk per block
    walk: T,
    /// R = 1/T_c, a block mean's variance
    block_variance: T,
    /// takeback_rate · Ts, the most heading taken back a period
    takeback_step: T,
    saturation: T,
    state: GyroState<T>,
}

impl<T: Real> GyroHeading<T> {
    /// A gyro heading at the control period `sample_time`, s.
    ///
    /// # Errors
    /// As [`GyroParams::validate`]; [`Error::NonPositive`] naming `"sample_time"`.
    pub fn new(params: GyroParams<T>, sample_time: T) -> Result<Self, Error> {
        params.validate()?;
        let ts = positive(sample_time, "sample_time")?;
        let periods = samples(params.confirm_time, ts).max(1);
        let block = ts * c::<T>(f64::from(periods));
        let (n, tau) = (params.noise_density, params.bias_time_constant);
        Ok(GyroHeading {
            params,
            sample_time: ts,
            still_samples: samples(params.still_time, ts).max(1),
            residual_gain: params.confirm_time / (params.jump_time + params.confirm_time),
            block_periods: periods,
            heading_gain: params.heading_correction * block,
            inv_block: T::one() / c::<T>(f64::from(periods)),
            radius_prior: c::<T>(2.0) * (params.radius_mismatch / n) * (params.radius_mismatch / n),
            walk: block / (tau * tau),
            block_variance: T::one() / block,
            takeback_step: params.takeback_rate * ts,
            saturation: c::<T>(0.999) * params.full_scale,
            state: GyroState::default(),
        })
    }

    /// The settings.
    pub fn params(&self) -> &GyroParams<T> {
        &self.params
    }

    /// The running state.
    pub fn state(&self) -> &GyroState<T> {
        &self.state
    }

    /// Back to the state of a new gyro heading (heading 0, uncalibrated, no fault).
    pub fn reset(&mut self) {
        self.state = GyroState::default();
    }

    /// The odometry rate `j` periods ago (0: this period's, already stored).
    #[inline(always)]
    fn odometry_ago(state: &GyroState<T>, j: usize) -> T {
        state.odometry[(state.newest + MAX_GYRO_DELAY + 1 - j) % (MAX_GYRO_DELAY + 1)]
    }

    /// One period: see the [module docs](self).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"yaw_rate"`, `"odometry_rate"` or `"forward_rate"`, or `"heading"` if a
    /// sum they enter overflows; nothing changes then.
    pub fn step(&mut self, input: &GyroInput<T>) -> Result<GyroOutput<T>, Error> {
        TwoPhase::step(self, input)
    }

    /// The period's arithmetic without the input check: the output and the state to commit
    /// with [`commit`](Self::commit). The stages in order: the odometry's delay line, the
    /// starting calibration (which may end the period), the stuck check, the residual's
    /// block, the heading, a complete block taken in, the take-back.
    #[inline]
    pub(crate) fn compute(&self, input: &GyroInput<T>) -> (GyroOutput<T>, GyroState<T>) {
        let mut s = self.state;
        let (delayed, lead) = self.delay_line(&mut s, input.odometry_rate);
        let reference = if input.still { T::zero() } else { delayed };
        if let Some(out) = self.calibrate(&mut s, input) {
            return (out, s);
        }
        let usable = input.rate.filter(|g| g.abs() < self.saturation);
        let mut status = match (input.rate, usable) {
            (None, _) => GyroStatus::Missing,
            (Some(_), None) => GyroStatus::Saturated,
            (Some(_), Some(_)) => GyroStatus::Ok,
        };
        let trusted = input.still || input.firm;
        let forward = if input.still {
            T::zero()
        } else {
            input.forward_rate
        };
        if let Some(g) = input.rate {
            let expected = reference + s.radius_term * forward;
            self.watch_stuck(&mut s, g, expected, trusted);
        }
        let residual = self.add_to_block(&mut s, usable, reference, forward, trusted);
        let ts = self.sample_time;
        let rate = match (usable, s.fault) {
            (Some(g), None) => g - s.bias,
            _ => delayed,
        };
        s.gyro_heading += ts * rate;
        s.odometry_heading += ts * (reference + s.radius_term * forward);
        // a complete block, its last period integrated with the bias it was summed with
        if s.block_periods >= self.block_periods {
            self.take_block(&mut s);
        }
        if s.takeback != T::zero() {
            let limit = self.takeback_step;
            let step = clamp(s.takeback, -limit, limit);
            s.gyro_heading -= step;
            s.takeback -= step;
        }
        if let Some(f) = s.fault {
            status = f;
        }
        let out = GyroOutput {
            heading: s.gyro_heading + ts * lead,
            rate,
            bias: s.bias,
            reference_rate: reference,
            radius_term: s.radius_term,
            takeback: s.takeback,
            residual,
            filtered_residual: s.filtered_residual,
            status,
        };
        (out, s)
    }

    /// The delay line: this period's odometry rate stored in `s`; the rate d periods ago
    /// (the gyro's sample's) and the sum of the d rates the gyro has not reported yet.
    #[inline(always)]
    fn delay_line(&self, s: &mut GyroState<T>, odometry_rate: T) -> (T, T) {
        let delay = self.params.delay;
        s.newest = (s.newest + 1) % (MAX_GYRO_DELAY + 1);
        s.odometry[s.newest] = odometry_rate;
        let delayed = Self::odometry_ago(s, delay);
        let mut lead = T::zero();
        for j in 0..delay {
            lead += Self::odometry_ago(s, j);
        }
        (delayed, lead)
    }

    /// The starting calibration, a mean over the still samples: the period's output while
    /// it lasts (the heading held at 0), `None` once it is over (it ends at the first
    /// period that is not still, with the mean of the still samples it had).
    #[inline(always)]
    fn calibrate(&self, s: &mut GyroState<T>, input: &GyroInput<T>) -> Option<GyroOutput<T>> {
        if s.calibrated {
            return None;
        }
        if input.still && s.still_count < self.still_samples {
            if let Some(g) = input.rate {
                s.still_sum += g;
                s.still_count += 1;
            }
            let done = s.still_count >= self.still_samples;
            if done {
                self.start_tracker(s);
            }
            return Some(GyroOutput {
                heading: T::zero(),
                bias: s.bias,
                status: if done {
                    GyroStatus::Ok
                } else {
                    GyroStatus::Calibrating
                },
                ..GyroOutput::default()
            });
        }
        self.start_tracker(s);
        None
    }

    /// The end of the starting calibration: b̂ the mean of its still samples (0 without any),
    /// P_bb = 1/T_s (1/Ts without any), k̂ = 0 with its prior.
    #[inline(always)]
    fn start_tracker(&self, s: &mut GyroState<T>) {
        let ts = self.sample_time;
        let still = T::one().max(c(f64::from(s.still_count)));
        if s.still_count > 0 {
            s.bias = s.still_sum / still;
        }
        s.radius_term = T::zero();
        s.covariance = [T::one() / (ts * still), T::zero(), self.radius_prior];
        s.calibrated = true;
    }

    /// The stuck check of the raw sample `g`: the same raw value again and again while
    /// odometry (`reference`: ρ + k̂·u), where it is trusted, says the robot turns at another rate (a noise-free
    /// gyro on a robot that holds its heading repeats its sample too, while the encoders'
    /// quantised rate jitters about it; on sand ρ moves with the slip).
    #[inline(always)]
    fn watch_stuck(&self, s: &mut GyroState<T>, g: T, reference: T, trusted: bool) {
        let p = &self.params;
        if s.last_raw == Some(g) {
            s.repeats = s.repeats.saturating_add(1);
        } else {
            s.repeats = 1;
            s.reference_sum = T::zero();
            s.reference_count = 0;
        }
        s.last_raw = Some(g);
        if trusted {
            s.reference_sum += reference;
            s.reference_count += 1;
        }
        if s.reference_count >= p.stuck_samples {
            let mean = s.reference_sum / c::<T>(f64::from(s.reference_count));
            if (mean - (g - s.bias)).abs() > p.stuck_rate {
                Self::latch(s, GyroStatus::Stuck);
            }
            s.reference_sum = T::zero();
            s.reference_count = 0;
        }
    }

    /// The residual against the reference and the radius term (returned, 0 where it is not
    /// formed) and the block it adds to (complete after `block_periods`, then taken by
    /// [`take_block`](Self::take_block)).
    #[inline(always)]
    fn add_to_block(
        &self,
        s: &mut GyroState<T>,
        usable: Option<T>,
        reference: T,
        forward: T,
        trusted: bool,
    ) -> T {
        let mut residual = T::zero();
        if s.block_periods == 0 {
            s.block_ok = true;
            s.block_sum = T::zero();
            s.block_forward = T::zero();
        }
        match usable {
            Some(g) if trusted => {
                let z = g - reference;
                residual = (z - s.bias) - s.radius_term * forward;
                s.block_sum += z;
                s.block_forward += forward;
            }
            _ => s.block_ok = false,
        }
        s.block_periods += 1;
        residual
    }

    /// A complete block: it joins the waiting ones, the bias walks, and the oldest of them is
    /// taken in (the Kalman update of b̂ and k̂, the residual's low-pass, the jump check and
    /// the heading) if it and every block after it counted.
    #[inline(always)]
    fn take_block(&self, s: &mut GyroState<T>) {
        let p = &self.params;
        for j in (1..=MAX_CONFIRM_BLOCKS).rev() {
            s.blocks[j] = s.blocks[j - 1];
        }
        s.blocks[0] = GyroBlock {
            mean: s.block_sum * self.inv_block,
            forward: s.block_forward * self.inv_block,
            bias: s.bias,
            // set below, once the older block's heading correction is in
            offset: T::zero(),
        };
        let all: u8 = (1 << (MAX_CONFIRM_BLOCKS + 1)) - 1;
        s.counted = ((s.counted << 1) | u8::from(s.block_ok)) & all;
        s.blocks_done = s.blocks_done.saturating_add(1);
        s.block_periods = 0;
        s.covariance[0] += self.walk;
        let n = p.confirm_blocks;
        let waited = s.blocks_done as usize > n;
        // this block and the n after it all counted
        let needed: u8 = (1 << (n + 1)) - 1;
        if waited && s.counted & needed == needed {
            let b = s.blocks[n];
            let tracking = s.fault.is_none() && p.track_odometry;
            if tracking {
                self.update(s, &b);
            }
            let left = (b.mean - s.bias) - s.radius_term * b.forward;
            s.filtered_residual += self.residual_gain * (left - s.filtered_residual);
            let implausible = s.radius_term.abs() > c::<T>(RADIUS_SIGMAS) * p.radius_mismatch;
            if s.filtered_residual.abs() > p.jump_threshold || implausible {
                Self::latch(s, GyroStatus::BiasJump);
            }
            if s.fault.is_none() {
                let correction = if tracking {
                    self.heading_gain * ((b.mean - b.bias) - s.radius_term * b.forward)
                } else {
                    T::zero()
                };
                s.gyro_heading -= correction;
                s.good_offset = b.offset - correction;
            }
        }
        s.blocks[0].offset = s.gyro_heading - s.odometry_heading;
    }

    /// A fault latched (the first one stays): the gyro's heading since the last block
    /// confirmed within the jump band is to be replaced by odometry's, Δ = ψ_g − (ψ_o + c).
    #[inline(always)]
    fn latch(s: &mut GyroState<T>, fault: GyroStatus) {
        if s.fault.is_none() {
            s.fault = Some(fault);
            s.takeback = s.gyro_heading - (s.odometry_heading + s.good_offset);
        }
    }

    /// The Kalman update of θ = (b, k) by one block (h = [1, u], see the [module docs](self)).
    #[inline(always)]
    fn update(&self, s: &mut GyroState<T>, b: &GyroBlock<T>) {
        let [pbb, pbk, pkk] = s.covariance;
        let u = b.forward;
        let nu = (b.mean - s.bias) - s.radius_term * u;
        let (hb, hk) = (pbb + u * pbk, pbk + u * pkk);
        let innovation = hb + u * hk + self.block_variance;
        let (kb, kk) = (hb / innovation, hk / innovation);
        s.bias += kb * nu;
        s.radius_term += kk * nu;
        s.covariance = [
            (pbb - kb * hb).max(T::zero()),
            pbk - kb * hk,
            (pkk - kk * hk).max(T::zero()),
        ];
    }

    /// Takes in a period's state from [`compute`](Self::compute).
    #[inline]
    pub(crate) fn commit(&mut self, state: GyroState<T>) {
        self.state = state;
    }
}

/// The gyro heading's [`step`](GyroHeading::step) in [`TwoPhase`] form: input the
/// [`GyroInput`], evaluation the output and the state after the period, output the
/// [`GyroOutput`].
///
/// ```text
/// check: g (if given), ω̂ and u finite, then
///        (ψ̂ + ψ_g) + (b̂ + e_f) + ((ψ_o + c) + Δ) + (Σ still + Σ ρ) + (Σ block + Σ u)
///        + (k̂ + P_bb + P_kk)
///        finite   (else "heading")
/// ```
///
/// ```
/// use terrain_observer::gyro::{GyroHeading, GyroInput, GyroParams};
/// use terrain_observer::{DriveParams, Error, TwoPhase};
/// let h = GyroHeading::new(DriveParams::<f64>::platform().gyro_default(), 1e-3)?;
/// let moving = GyroInput {
///     rate: Some(0.1), odometry_rate: 0.1, forward_rate: 2.0, still: false, firm: false,
/// };
/// // no standstill: b̂ = 0, and one period late the delay is filled from odometry
/// let (out, _) = h.compute(&moving);
/// approx::assert_relative_eq!(out.heading, 2e-4, max_relative = 1e-12);
/// let bad = GyroInput { odometry_rate: f64::NAN, ..moving };
/// assert_eq!(h.check(&bad, &h.compute(&bad)), Err(Error::NonFinite { name: "odometry_rate" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real> TwoPhase for GyroHeading<T> {
    type Input = GyroInput<T>;
    type Eval = (GyroOutput<T>, GyroState<T>);
    type Output = GyroOutput<T>;
    type State = GyroState<T>;

    #[inline(always)]
    fn compute(&self, input: &GyroInput<T>) -> (GyroOutput<T>, GyroState<T>) {
        GyroHeading::compute(self, input)
    }

    #[inline(always)]
    fn check(
        &self,
        input: &GyroInput<T>,
        (out, s): &(GyroOutput<T>, GyroState<T>),
    ) -> Result<(), Error> {
        if let Some(g) = input.rate {
            finite(g, "yaw_rate")?;
        }
        finite(input.odometry_rate, "odometry_rate")?;
        finite(input.forward_rate, "forward_rate")?;
        let sums = ((out.heading + s.gyro_heading) + (s.bias + s.filtered_residual))
            + ((s.odometry_heading + s.good_offset) + s.takeback)
            + ((s.still_sum + s.reference_sum) + (s.block_sum + s.block_forward))
            + (s.radius_term + (s.covariance[0] + s.covariance[2]));
        if finite_fast(sums) {
            Ok(())
        } else {
            Err(Error::NonFinite { name: "heading" })
        }
    }

    #[inline(always)]
    fn commit(&mut self, (_, s): &(GyroOutput<T>, GyroState<T>)) {
        GyroHeading::commit(self, *s);
    }

    #[inline(always)]
    fn output((out, _): &(GyroOutput<T>, GyroState<T>)) -> GyroOutput<T> {
        *out
    }

    fn state(&self) -> GyroState<T> {
        self.state
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    fn input<T: Real>(rate: Option<f64>, odo: f64, still: bool, firm: bool) -> GyroInput<T> {
        GyroInput {
            rate: rate.map(c),
            odometry_rate: c(odo),
            forward_rate: T::zero(),
            still,
            firm,
        }
    }

    fn calibrated<T: Real>(bias: f64) -> GyroHeading<T> {
        let mut h = GyroHeading::new(GyroParams::<T>::defaults(), c(1e-3)).unwrap();
        for _ in 0..1000 {
            h.step(&input(Some(bias), 0.0, true, true)).unwrap();
        }
        h
    }

    fn standstill_takes_the_mean_bias<T: Real>() {
        let mut h = GyroHeading::new(GyroParams::<T>::defaults(), c(1e-3)).unwrap();
        let mut last = GyroOutput::default();
        for k in 0..1000 {
            let g = if k % 2 == 0 { 0.012 } else { 0.008 };
            last = h.step(&input(Some(g), 0.0, true, true)).unwrap();
            if k < 999 {
                assert_eq!(last.status, GyroStatus::Calibrating);
            }
        }
        assert_eq!(last.status, GyroStatus::Ok);
        assert_relative_eq!(last.bias, c(0.01), epsilon = c(1e-6));
        assert_eq!(last.heading, T::zero());
    }

    #[test]
    fn a_standstill_takes_the_mean_of_the_gyro_as_its_bias() {
        standstill_takes_the_mean_bias::<f32>();
        standstill_takes_the_mean_bias::<f64>();
    }

    fn delay_is_filled_from_odometry<T: Real>() {
        // the gyro reports one period late: after a step of the yaw rate the heading still
        // follows it at once, through odometry
        let mut h = calibrated::<T>(0.0);
        let first = h.step(&input(Some(0.0), 0.5, false, false)).unwrap();
        assert_relative_eq!(first.heading, c(0.5e-3), epsilon = c(1e-9));
        let second = h.step(&input(Some(0.5), 0.5, false, false)).unwrap();
        assert_relative_eq!(second.heading, c(1.0e-3), epsilon = c(1e-9));
    }

    #[test]
    fn a_late_gyro_has_its_missing_periods_filled_from_odometry() {
        delay_is_filled_from_odometry::<f32>();
        delay_is_filled_from_odometry::<f64>();
    }

    fn slip_is_seen<T: Real>() {
        // the encoders say straight, the gyro says the robot turns at 0.05 rad/s (slip):
        // off firm ground the gyro's heading is kept, the bias is left alone
        let mut h = calibrated::<T>(0.002);
        let mut out = GyroOutput::default();
        for _ in 0..2000 {
            out = h.step(&input(Some(0.052), 0.0, false, false)).unwrap();
        }
        assert_relative_eq!(out.heading, c(0.1), epsilon = c(1e-4));
        assert_relative_eq!(out.bias, c(0.002), epsilon = c(1e-7));
        assert_eq!(out.status, GyroStatus::Ok);
    }

    #[test]
    fn a_turn_the_encoders_cannot_see_reaches_the_heading() {
        slip_is_seen::<f32>();
        slip_is_seen::<f64>();
    }

    fn bias_tracks_on_firm_ground<T: Real>() {
        // a drifted bias of 2 mrad/s on firm ground, below the jump threshold: tracked
        let mut h = calibrated::<T>(0.0);
        let mut out = GyroOutput::default();
        for k in 0..100_000 {
            // a living gyro: its noise changes the raw value every period
            let g = if k % 2 == 0 { 0.103 } else { 0.101 };
            out = h.step(&input(Some(g), 0.1, false, true)).unwrap();
        }
        // 400 blocks of 0.25 s (the last one still waits), u = 0: a scalar Kalman filter
        // from P = 1/T_s = 1, R = 4, the walk 0.25/10² a block; written out here
        let (mut p, mut b) = (1.0_f64, 0.0_f64);
        for _ in 0..399 {
            p += 0.25 / 100.0;
            let k = p / (p + 4.0);
            b += k * (0.002 - b);
            p -= k * p;
        }
        assert_relative_eq!(out.bias, c(b), epsilon = c(2e-7));
        assert!(b > 0.0019);
        assert_eq!(out.status, GyroStatus::Ok);
    }

    #[test]
    fn a_slow_drift_of_the_bias_is_tracked_on_firm_ground() {
        bias_tracks_on_firm_ground::<f32>();
        bias_tracks_on_firm_ground::<f64>();
    }

    /// 1 s at rest with a bias of 2 mrad/s, then `seconds` straight on firm ground at the
    /// forward rate 3 rad/s on wheels whose odometry reads a turn of −0.015 rad/s
    /// (k = 0.005), the gyro's noise ±1 mrad/s by turns.
    fn straight_on_mismatched_wheels<T: Real>(p: GyroParams<T>, seconds: u32) -> GyroOutput<T> {
        let mut h = GyroHeading::new(p, c(1e-3)).unwrap();
        for _ in 0..1000 {
            h.step(&input(Some(0.002), 0.0, true, true)).unwrap();
        }
        let mut out = GyroOutput::default();
        for k in 0..seconds * 1000 {
            let g = if k % 2 == 0 { 0.003 } else { 0.001 };
            let i = GyroInput {
                forward_rate: c(3.0),
                ..input(Some(g), -0.015, false, true)
            };
            out = h.step(&i).unwrap();
        }
        out
    }

    fn radius_term_learned<T: Real>() {
        let out = straight_on_mismatched_wheels(GyroParams::<T>::defaults(), 20);
        // the odometry's turn goes into k̂ (g − ρ = b + k·u: 0.017 = 0.002 + 3·0.005), the
        // standstill's bias holds, the heading is the gyro's (straight), no fault
        assert_eq!(out.status, GyroStatus::Ok);
        assert_relative_eq!(out.radius_term, c(0.005), epsilon = c(1e-4));
        assert_relative_eq!(out.bias, c(0.002), epsilon = c(3e-4));
        assert!(out.heading.abs() < c(0.01), "{:?}", out.heading);
        // told the wheels are exact, the same run takes odometry's turn as the gyro's bias,
        // and the heading follows odometry's turn (−0.015 rad/s for 20 s)
        let exact = GyroParams {
            radius_mismatch: T::zero(),
            ..GyroParams::defaults()
        };
        let out = straight_on_mismatched_wheels(exact, 20);
        assert_eq!(out.radius_term, T::zero());
        assert_relative_eq!(out.bias, c(0.017), epsilon = c(5e-4));
        assert_relative_eq!(out.heading, c(-0.3), epsilon = c(0.02));
    }

    #[test]
    fn a_wheel_radius_mismatch_goes_into_the_radius_term_and_raises_no_jump() {
        radius_term_learned::<f32>();
        radius_term_learned::<f64>();
    }

    fn faulty_stretch_taken_back<T: Real>() {
        // firm straight for 2 s with a drifted bias of 2 mrad/s (below the jump threshold:
        // every block taken in corrects the heading), then on sand for 2 s (not firm) the
        // bias jumps by 0.05 rad/s while the robot goes straight (odometry 0), then firm
        // again: the jump is seen there, and the heading the gyro integrated since the last
        // block confirmed good is replaced by odometry's
        let mut h = calibrated::<T>(0.0);
        let mut out = GyroOutput::default();
        for k in 0..6000 {
            let (g, firm) = match k {
                0..2000 => (0.002, true),
                2000..2500 => (0.002, false),
                2500..4000 => (0.052, false),
                _ => (0.052, true),
            };
            // a living gyro: its noise moves the raw value every period
            let g = g + if k % 2 == 0 { 1e-3 } else { -1e-3 };
            out = h.step(&input(Some(g), 0.0, false, firm)).unwrap();
            if out.status.is_fault() {
                break;
            }
        }
        assert_eq!(out.status, GyroStatus::BiasJump);
        // odometry says straight since the last good block: what the gyro turned since is
        // to be taken back, at 0.5 rad/s: the heading is what is still owed
        let owed = out.takeback;
        assert!(owed > c(0.05), "{owed:?}");
        assert_relative_eq!(out.heading, owed, epsilon = c(1e-6));
        // from then on it coasts on odometry, the gyro left out, and is back on odometry's
        // heading once the stretch is taken back
        for _ in 0..1000 {
            out = h.step(&input(Some(0.05), 0.01, false, true)).unwrap();
        }
        // (999 periods of 0.01 rad/s integrated, ρ being one period late, and the last one
        // filled in from odometry; the good block's own heading error was corrected, so
        // nothing of the firm stretch is left)
        assert_eq!(out.takeback, T::zero());
        assert_relative_eq!(out.heading, c(0.01), epsilon = c(2e-6));
    }

    #[test]
    fn a_latched_fault_takes_back_the_heading_since_the_last_good_block_and_coasts_on_odometry() {
        faulty_stretch_taken_back::<f32>();
        faulty_stretch_taken_back::<f64>();
    }

    fn unconfirmed_blocks_are_left_out<T: Real>() {
        // a side meets sand: odometry still reads firm for a whole block (0.25 s; the slip
        // turns the robot at 0.05 rad/s, which the encoders do not see), then the sand is
        // seen for 1 s: that block is followed by one that does not count, and is left out
        let mut h = calibrated::<T>(0.0);
        let mut out = GyroOutput::default();
        for k in 0..2000 {
            let firm = !(250..1250).contains(&k);
            let g = if k < 1250 { 0.05 } else { 0.0 };
            out = h.step(&input(Some(g), 0.0, false, firm)).unwrap();
        }
        assert_eq!(out.bias, T::zero());
        assert_eq!(out.status, GyroStatus::Ok);
        // the heading keeps the turn the gyro saw (1.25 s at 0.05 rad/s)
        assert_relative_eq!(out.heading, c(0.0625), epsilon = c(1e-4));
    }

    #[test]
    fn a_block_of_odometry_is_taken_in_only_once_the_next_one_was_firm_too() {
        unconfirmed_blocks_are_left_out::<f32>();
        unconfirmed_blocks_are_left_out::<f64>();
    }

    fn jump_and_stuck_latch<T: Real>() {
        let mut h = calibrated::<T>(0.0);
        let mut out = GyroOutput::default();
        for _ in 0..1000 {
            out = h.step(&input(Some(0.05), 0.0, false, true)).unwrap();
        }
        assert_eq!(out.status, GyroStatus::BiasJump);
        // latched, even once the residual is gone
        out = h.step(&input(Some(0.0), 0.0, false, true)).unwrap();
        assert!(out.status.is_fault());
        h.reset();
        assert_eq!(*h.state(), GyroState::default());
        // a steady turn read without noise repeats its sample: no fault
        let mut h = calibrated::<T>(0.0);
        h.step(&input(Some(0.0), 0.3, false, true)).unwrap();
        for _ in 0..500 {
            out = h.step(&input(Some(0.3), 0.3, false, true)).unwrap();
        }
        assert_eq!(out.status, GyroStatus::Ok);
        // the robot turns faster, the gyro does not follow: stuck once 50 firm periods of
        // odometry average 0.4 rad/s (the first still 0.3: ρ is one period late) against
        // the repeated 0.3
        for _ in 0..49 {
            out = h.step(&input(Some(0.3), 0.4, false, true)).unwrap();
        }
        assert_eq!(out.status, GyroStatus::Ok);
        out = h.step(&input(Some(0.3), 0.4, false, true)).unwrap();
        assert_eq!(out.status, GyroStatus::Stuck);
        // a sample that moves starts a new count
        let mut h = calibrated::<T>(0.0);
        for _ in 0..49 {
            out = h.step(&input(Some(0.3), 0.4, false, true)).unwrap();
        }
        for _ in 0..49 {
            out = h.step(&input(Some(0.31), 0.4, false, true)).unwrap();
        }
        assert_eq!(out.status, GyroStatus::Ok);
        out = h.step(&input(Some(0.31), 0.4, false, true)).unwrap();
        assert_eq!(out.status, GyroStatus::Stuck);
        // the same off firm ground (ρ moves with the slip there): no fault
        let mut h = calibrated::<T>(0.0);
        h.step(&input(Some(0.1), 0.3, false, false)).unwrap();
        for k in 0..100 {
            out = h
                .step(&input(Some(0.3), 0.3 + 0.01 * f64::from(k), false, false))
                .unwrap();
        }
        assert_eq!(out.status, GyroStatus::Ok);
    }

    #[test]
    fn a_bias_jump_and_a_stuck_gyro_are_latched_faults() {
        jump_and_stuck_latch::<f32>();
        jump_and_stuck_latch::<f64>();
    }

    fn coasting<T: Real>() {
        let mut h = calibrated::<T>(0.0);
        h.step(&input(Some(0.0), 0.2, false, false)).unwrap();
        let missing = h.step(&input(None, 0.2, false, false)).unwrap();
        assert_eq!(missing.status, GyroStatus::Missing);
        assert_relative_eq!(missing.rate, c(0.2), epsilon = c(1e-9));
        let saturated = h.step(&input(Some(5.0), 0.2, false, false)).unwrap();
        assert_eq!(saturated.status, GyroStatus::Saturated);
        assert_relative_eq!(saturated.rate, c(0.2), epsilon = c(1e-9));
    }

    #[test]
    fn a_missing_or_saturated_sample_coasts_on_odometry() {
        coasting::<f32>();
        coasting::<f64>();
    }

    fn refusals<T: Real>() {
        let mut h = calibrated::<T>(0.0);
        let bad = GyroInput {
            rate: Some(c(f64::NAN)),
            ..input::<T>(Some(0.0), 0.0, false, false)
        };
        assert_eq!(h.step(&bad), Err(Error::NonFinite { name: "yaw_rate" }));
        let bad = GyroInput {
            odometry_rate: T::max_value().unwrap() * c(2.0),
            ..input::<T>(Some(0.0), 0.0, false, false)
        };
        assert_eq!(
            h.step(&bad),
            Err(Error::NonFinite {
                name: "odometry_rate"
            })
        );
        let mut p = GyroParams::<T>::defaults();
        p.delay = 5;
        assert!(matches!(
            GyroHeading::new(p, c(1e-3)),
            Err(Error::OutOfRange { name: "delay", .. })
        ));
        p = GyroParams::defaults();
        p.stuck_samples = 0;
        assert_eq!(
            GyroHeading::new(p, c(1e-3)).unwrap_err(),
            Error::NonPositive {
                name: "stuck_samples"
            }
        );
    }

    #[test]
    fn a_refused_sample_and_bad_settings_are_named() {
        refusals::<f32>();
        refusals::<f64>();
    }
}
