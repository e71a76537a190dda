//! A yaw-rate gyro's heading, calibrated at standstill, its bias tracked against odometry, its
//! faults detected (beyond the paper: a MEMS gyro on the controller board measures the yaw
//! rate that the wheels' slip hides from the encoders).
//!
//! ```text
//! inputs per period k:   g[k]   the gyro's yaw rate, rad/s (counter-clockwise positive),
//!                               reported d samples late (it measured the period k − d);
//!                               None: no sample this period
//!                        ω̂[k]   the encoders' yaw rate r/(2 n L)·(ω_R − ω_L), rad/s
//!                        still  the robot is commanded at rest (the true yaw rate is 0)
//!                        firm   odometry is trustworthy: no side on loose ground and no
//!                               correction acting (the caller decides, e.g. from the terrain
//!                               estimate; a drive: see `drive::FIRM_SLIP`)
//! reference rate:        ρ[k] = 0 while still,  ω̂[k − d] otherwise (odometry delayed like the gyro)
//! standstill bias:       while still for the first still_time: b̂ = mean of g over it
//! residual:              e[k] = g[k] − b̂ − ρ[k]  (while still or firm; else 0, shown only)
//! confirmed blocks:      the periods are cut into blocks of T_c = confirm_time; block j's
//!                        mean ε_j of e counts only if every period of it was still or
//!                        firm with a usable sample, and it is taken in only once the
//!                        n_c = confirm_blocks blocks after it counted too (a side that
//!                        meets sand is still read firm until the torque difference or the
//!                        terrain estimate has seen it; the wait keeps that odometry out)
//! per confirmed block j: e_f ← e_f + T_c/(τ_j + T_c) · (ε_j − e_f)
//! (no fault latched, and track_odometry):
//!                        b̂  ← b̂ + T_c/(w + T_c) · ε_j,   w ← min(w + T_c, τ_b)
//!                        (w, s: the data behind b̂, from the standstill's length on: a
//!                        running mean of everything seen until τ_b, then a first-order
//!                        tracker of τ_b)
//!                        ψ_g ← ψ_g − κ · T_c · ε_j   (κ = heading_correction: the heading
//!                        error the block's bias error left is taken back, so on firm
//!                        ground the heading follows odometry's increments)
//! heading:               ψ_g[k] = ψ_g[k−1] + Ts · (g[k] − b̂)     (gyro sample valid)
//!                        ψ_g[k] = ψ_g[k−1] + Ts · ω̂[k − d]       (missing or saturated:
//!                                                                  odometry coasts it)
//!                        ψ̂[k]  = ψ_g[k] + Ts · Σ_{j=0}^{d−1} ω̂[k − j]
//!                        (the d periods the gyro has not reported yet come from odometry)
//! faults (latched until reset; the drive should fall back to its sensorless heading):
//!   stuck:       the raw sample g repeats exactly, and over each stuck_samples of its
//!                repeats' still or firm periods |mean ρ − (g − b̂)| > stuck_rate
//!                (a steady turn read by a noise-free gyro repeats its sample too, and is
//!                not a fault; off firm ground ρ moves with the slip)
//!   bias jump:   |e_f| > jump_threshold after a confirmed block
//! per sample (not latched):  missing (None), saturated (|g| ≥ 0.999 · full_scale)
//! ```
//!
//! During the standstill calibration ψ̂ stays 0 (the robot is at rest). A robot that moves
//! before `still_time` has passed takes the mean of the still samples it had (none: b̂ = 0)
//! and goes on; every later standstill refines b̂ through the confirmed blocks. The gyro's scale
//! error (±1–3 % on MEMS parts) is not estimated: it turns a heading change of Δψ into an
//! error of about that share of Δψ, which a straight run keeps small.
//!
//! ```
//! use terrain_observer::DriveParams;
//! use terrain_observer::gyro::{GyroHeading, GyroInput, GyroParams, GyroStatus};
//! let mut h = GyroHeading::new(DriveParams::<f64>::platform().gyro_default(), 1e-3)?;
//! // 1 s at rest: a gyro with a 0.01 rad/s offset
//! for _ in 0..1000 {
//!     h.step(&GyroInput { rate: Some(0.01), odometry_rate: 0.0, still: true, firm: true })?;
//! }
//! // then 1 s turning at 0.2 rad/s; the gyro reports one period late, so its first
//! // sample is still the standstill's: the offset is taken out, the delay filled in
//! let mut out = h.step(&GyroInput { rate: Some(0.01), odometry_rate: 0.2, still: false, firm: false })?;
//! for _ in 1..1000 {
//!     out = h.step(&GyroInput { rate: Some(0.21), odometry_rate: 0.2, still: false, firm: false })?;
//! }
//! assert!((out.bias - 0.01).abs() < 1e-12);
//! assert!((out.heading - 0.2).abs() < 1e-9);
//! assert_eq!(out.status, GyroStatus::Ok);
//! # Ok::<(), terrain_observer::Error>(())
//! ```

use crate::error::{Error, finite, non_negative, positive, within};
use crate::real::{Real, c, finite_fast, samples};
use crate::step::TwoPhase;

/// The most samples of delay a [`GyroHeading`] compensates.
pub const MAX_GYRO_DELAY: usize = 4;

/// The most blocks a [`GyroHeading`] waits for before it takes a block in.
pub const MAX_CONFIRM_BLOCKS: usize = 4;

/// Settings of a [`GyroHeading`] (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct GyroParams<T> {
    /// How long the robot stands still at the start for the bias, s (> 0).
    pub still_time: T,
    /// Time constant τ_b of the online bias tracker, s (> 0).
    pub bias_time_constant: T,
    /// Take the bias and the heading from odometry over confirmed blocks (`false`: the
    /// standstill's bias alone; the bias jump is still judged there).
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
}

impl<T: Real> GyroParams<T> {
    /// The values of [`DriveParams::gyro_default`](crate::DriveParams::gyro_default).
    pub(crate) fn defaults() -> Self {
        GyroParams {
            still_time: T::one(),
            bias_time_constant: c(3.0),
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
    /// The residual e = g − b̂ − ρ (0 where it is not formed), rad/s.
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
    /// The present block: Σ e over it, rad/s.
    pub block_sum: T,
    /// The present block's periods so far.
    pub block_periods: u32,
    /// Every period of the present block was still or firm with a usable sample.
    pub block_ok: bool,
    /// The last blocks' means, newest first (`None`: that block does not count), rad/s.
    pub blocks: [Option<T>; MAX_CONFIRM_BLOCKS + 1],
    /// Blocks completed so far (saturating).
    pub blocks_done: u32,
    /// w, the length of the data behind b̂ (at most τ_b), s.
    pub bias_weight: T,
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
        Ok(GyroHeading {
            params,
            sample_time: ts,
            still_samples: samples(params.still_time, ts).max(1),
            residual_gain: params.confirm_time / (params.jump_time + params.confirm_time),
            block_periods: samples(params.confirm_time, ts).max(1),
            heading_gain: params.heading_correction
                * ts
                * c::<T>(f64::from(samples(params.confirm_time, ts).max(1))),
            inv_block: T::one() / c::<T>(f64::from(samples(params.confirm_time, ts).max(1))),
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
    /// [`Error::NonFinite`] naming `"yaw_rate"` or `"odometry_rate"`, or `"heading"` if a
    /// sum they enter overflows; nothing changes then.
    pub fn step(&mut self, input: &GyroInput<T>) -> Result<GyroOutput<T>, Error> {
        TwoPhase::step(self, input)
    }

    /// The period's arithmetic without the input check: the output and the state to commit
    /// with [`commit`](Self::commit). The stages in order: the odometry's delay line, the
    /// starting calibration (which may end the period), the stuck check, the residual's
    /// block, the heading.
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
        if let Some(g) = input.rate {
            self.watch_stuck(&mut s, g, reference, trusted);
        }
        let residual = self.add_to_block(&mut s, usable, reference, trusted);
        let ts = self.sample_time;
        let rate = match usable {
            Some(g) => g - s.bias,
            None => delayed,
        };
        s.gyro_heading += ts * rate;
        if let Some(f) = s.fault {
            status = f;
        }
        let out = GyroOutput {
            heading: s.gyro_heading + ts * lead,
            rate,
            bias: s.bias,
            reference_rate: reference,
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
        let p = &self.params;
        let ts = self.sample_time;
        if input.still && s.still_count < self.still_samples {
            if let Some(g) = input.rate {
                s.still_sum += g;
                s.still_count += 1;
            }
            let done = s.still_count >= self.still_samples;
            if done {
                s.bias = s.still_sum / c(f64::from(s.still_count));
                s.bias_weight = (ts * c(f64::from(s.still_count))).min(p.bias_time_constant);
                s.calibrated = true;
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
        if s.still_count > 0 {
            s.bias = s.still_sum / c(f64::from(s.still_count));
            s.bias_weight = (ts * c(f64::from(s.still_count))).min(p.bias_time_constant);
        }
        s.calibrated = true;
        None
    }

    /// The stuck check of the raw sample `g`: the same raw value again and again while
    /// odometry, where it is trusted, says the robot turns at another rate (a noise-free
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
            if (mean - (g - s.bias)).abs() > p.stuck_rate && s.fault.is_none() {
                s.fault = Some(GyroStatus::Stuck);
            }
            s.reference_sum = T::zero();
            s.reference_count = 0;
        }
    }

    /// The residual against the reference (returned, 0 where it is not formed) and the block
    /// it adds to; a complete block joins the waiting ones ([`take_block`](Self::take_block)).
    #[inline(always)]
    fn add_to_block(
        &self,
        s: &mut GyroState<T>,
        usable: Option<T>,
        reference: T,
        trusted: bool,
    ) -> T {
        let mut residual = T::zero();
        if s.block_periods == 0 {
            s.block_ok = true;
            s.block_sum = T::zero();
        }
        match usable {
            Some(g) if trusted => {
                residual = g - s.bias - reference;
                s.block_sum += residual;
            }
            _ => s.block_ok = false,
        }
        s.block_periods += 1;
        if s.block_periods >= self.block_periods {
            self.take_block(s);
        }
        residual
    }

    /// A complete block: it joins the waiting ones, and the oldest of them is taken in (the
    /// residual's low-pass, the jump check, the bias and the heading) if it and every block
    /// after it counted.
    #[inline(always)]
    fn take_block(&self, s: &mut GyroState<T>) {
        let p = &self.params;
        let mean = s.block_sum * self.inv_block;
        for j in (1..=MAX_CONFIRM_BLOCKS).rev() {
            s.blocks[j] = s.blocks[j - 1];
        }
        s.blocks[0] = s.block_ok.then_some(mean);
        s.blocks_done = s.blocks_done.saturating_add(1);
        s.block_periods = 0;
        let n = p.confirm_blocks;
        let waited = s.blocks_done as usize > n;
        if let (true, Some(e)) = (
            waited && s.blocks[..n].iter().all(Option::is_some),
            s.blocks[n],
        ) {
            s.filtered_residual += self.residual_gain * (e - s.filtered_residual);
            if s.filtered_residual.abs() > p.jump_threshold && s.fault.is_none() {
                s.fault = Some(GyroStatus::BiasJump);
            }
            if s.fault.is_none() && p.track_odometry {
                let tc = p.confirm_time;
                s.bias += tc / (s.bias_weight + tc) * e;
                s.bias_weight = (s.bias_weight + tc).min(p.bias_time_constant);
                s.gyro_heading -= self.heading_gain * e;
            }
        }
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
/// check: g (if given) and ω̂ finite, then
///        (ψ̂ + ψ_g) + (b̂ + e_f) + (Σ still + Σ ρ) + Σ block  finite   (else "heading")
/// ```
///
/// ```
/// use terrain_observer::gyro::{GyroHeading, GyroInput, GyroParams};
/// use terrain_observer::{DriveParams, Error, TwoPhase};
/// let h = GyroHeading::new(DriveParams::<f64>::platform().gyro_default(), 1e-3)?;
/// let moving = GyroInput { rate: Some(0.1), odometry_rate: 0.1, still: false, firm: false };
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
        let sums = ((out.heading + s.gyro_heading) + (s.bias + s.filtered_residual))
            + ((s.still_sum + s.reference_sum) + s.block_sum);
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
        // over confirmed blocks, 400 blocks of 0.25 s of which the last one still waits: a
        // running mean from the standstill's 1 s until τ_b = 3 s (8 blocks), then a
        // first-order tracker, b̂ = 0.002·(1 − (1 − 1/5)·…·(1 − 1/12)·(1 − T_c/(τ_b + T_c))^391)
        let mut left = 1.0_f64;
        for n in 4..12 {
            left *= 1.0 - 1.0 / f64::from(n + 1);
        }
        let a: f64 = 0.25 / (3.0 + 0.25);
        let expected = 0.002 * (1.0 - left * (1.0 - a).powi(391));
        assert_relative_eq!(out.bias, c(expected), epsilon = c(2e-7));
        assert_eq!(out.status, GyroStatus::Ok);
    }

    #[test]
    fn a_slow_drift_of_the_bias_is_tracked_on_firm_ground() {
        bias_tracks_on_firm_ground::<f32>();
        bias_tracks_on_firm_ground::<f64>();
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
