//! A memory of the heading the encoders can see, and a loop that holds it (beyond the paper).
//!
//! ```text
//! encoder heading:  ψ̂[k] = ψ̂[k−1] + Ts · r/(2 n L) · (ω_R (1 − ŝ_R) − ω_L (1 − ŝ_L) − d_f)   (rad)
//!                   ŝ_L, ŝ_R: the slips the traction model estimates from the torque difference
//!                   (see `slip`; 0 without it), so ψ̂ is the heading the contacts turn,
//!                   the encoders' heading minus the heading the estimated slip takes away;
//!                   without a slip model instead
//!                   d_f = LPF_τ(d),  d = (ω_R,ref − ω_R*) − (ω_L,ref − ω_L*)
//!                   (the speed difference the torque-difference correction commands: it is
//!                    meant to cancel the slip, which the encoders cannot see; the low-pass
//!                    with the speed loops' lag τ keeps its transient out of ψ̂)
//!                   the slip estimate comes through a lag τ_s (the observers' 1/G and the
//!                   difference filter's 1/G_d; a cascade of first-order lags delays the
//!                   integral of a step by the sum of their time constants), so the
//!                   heading it takes away is read with that lag undone (1 + τ_s s on the
//!                   integral): ψ̂_s = ψ̂ + λ,  λ = −τ_s · r/(2 n L) · (ω_R ŝ_R − ω_L ŝ_L)
//!                   optionally through a lag τ_λ (`lead_lag`, backward Euler):
//!                   λ_f[k] = λ_f[k−1] + Ts/(τ_λ + Ts) · (λ[k] − λ_f[k−1]),  ψ̂_s = ψ̂ + λ_f
//!                   (a step of ŝ that did not come through the lag, such as a switch
//!                    between two slip models, then reaches ψ̂_s as a ramp instead of a jump;
//!                    once ŝ has settled λ_f = λ; the onset of real slip reaches ψ̂_s later too)
//! with a gyro:      ψ_u = ψ_g (the gyro's heading, see `gyro`), and the offset o = ψ_g − ψ̂_s
//!                   kept; once the gyro is gone (a latched fault) ψ_u = ψ̂_s + o with the last
//!                   o, so the switch moves ψ_u by no more than one period's ψ̂_s;
//!                   without one ψ_u = ψ̂_s
//! reference:        ψ*[k] = ψ*[k−1] + Ts · ψ̇*
//! error:            e = ψ_u − ψ*,   E[k] = E[k−1] + Ts · e      (E·v is the lateral offset)
//! yaw-rate command: ψ̇_c = clamp(−2ζω_h e − ω_h² E, ±ψ̇_max)   (PI; E frozen while clamped)
//! ```
//!
//! At constant speed v the loop is the line-following law ÿ + 2ζω_h ẏ + ω_h² y = 0 on the
//! lateral offset y ≈ v·E: two unequal motors, a start-up that turns the robot, a driver that
//! gives one wheel less voltage are all seen by the encoders and brought back. Slip is not:
//! the torque-difference law is the slip feed-forward, and ψ̂ leaves its speed difference out.
//!
//! Cross-coupled limits: when one wheel would need more voltage than `voltage_margin` of its
//! limit, both references are scaled by the same factor, so their ratio (which holds the
//! heading) is kept instead of one loop saturating alone (the cross-coupling idea of Feng,
//! Koren and Borenstein, *Cross-coupling motion controller for mobile robots*, IEEE Control
//! Systems Magazine 13(6), 1993). The voltage a wheel needs is predicted from its nominal
//! motor: V ≈ Kv_n ω_ref + (R_n/Kt_n) T̂.

use crate::discretise::Discretisation;
use crate::error::{Error, finite, non_negative, positive, within};
use crate::geometry::Geometry;
use crate::observer::lowpass::LowPass;
use crate::real::{Real, c, clamp, finite_fast};
use crate::step::TwoPhase;

/// The sum that is finite exactly when a period's output may be committed.
#[inline(always)]
pub(crate) fn check_value<T: Real>(out: &HeadingOutput<T>) -> T {
    (out.heading + out.integral)
        + (out.error + out.reference)
        + (out.correction_difference + out.sensorless_heading)
}

/// A lag of the heading loop's, s: a number, or the slip estimate's own lag τ_s, which a
/// drive derives when it is built from its settings
/// ([`DriveParams::slip_estimate_lag`](crate::DriveParams::slip_estimate_lag)).
///
/// ```text
/// SlipEstimate:  τ_s = 1/G + 1/G_d   (the observers' cut-off, the baseline's difference filter)
/// ```
///
/// ```
/// # #[cfg(feature = "sim")] {
/// # use terrain_observer::sim::ground::slip_params;
/// use terrain_observer::{DriveParams, HeadingLag};
/// let p = DriveParams::<f64>::platform().robust(slip_params());
/// assert_eq!(p.heading.unwrap().slip_lag, HeadingLag::SlipEstimate);
/// // G = 10 rad/s, G_d = 3 rad/s
/// approx::assert_relative_eq!(p.slip_estimate_lag(), 0.1 + 1.0 / 3.0);
/// # }
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum HeadingLag<T> {
    /// The slip estimate's own lag, derived when the drive is built.
    SlipEstimate,
    /// A lag of this many seconds.
    Seconds(T),
}

impl<T: Real> HeadingLag<T> {
    /// The lag in seconds, with `slip_estimate` (s) for [`SlipEstimate`](Self::SlipEstimate).
    pub fn seconds(self, slip_estimate: T) -> T {
        match self {
            Self::SlipEstimate => slip_estimate,
            Self::Seconds(x) => x,
        }
    }
}

/// Settings of the heading loop (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HeadingParams<T> {
    /// Bandwidth ω_h of the line-following loop, rad/s.
    pub bandwidth: T,
    /// Damping ζ.
    pub damping: T,
    /// Largest yaw-rate command ψ̇_max, rad/s.
    pub yaw_rate_limit: T,
    /// Time constant τ of the speed loops, for the commanded difference's low-pass, s.
    pub speed_loop_lag: T,
    /// Share of a wheel's voltage limit above which both references are scaled, in (0, 1].
    pub voltage_margin: T,
    /// The lag τ_s of the slip estimate (the observers' 1/G, plus 1/G_d of the difference
    /// filter when the estimate comes through it), s; [`HeadingLag::SlipEstimate`] (the
    /// default) derives it when the drive is built, which a [`HeadingHold`] built alone
    /// cannot.
    pub slip_lag: HeadingLag<T>,
    /// The lag τ_λ the slip's lead passes through (`None`: none; `SlipEstimate`: τ_s). The
    /// lead is the estimated slips' heading: a drive without a slip model refuses a lag
    /// ([`DriveParams::validate`](crate::DriveParams::validate)).
    pub lead_lag: Option<HeadingLag<T>>,
}

impl<T: Real> HeadingParams<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`], [`Error::NonPositive`] or [`Error::Negative`] naming the field;
    /// [`Error::NonPositive`] or [`Error::OutOfRange`] naming `"voltage_margin"` (not in
    /// (0, 1]).
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.bandwidth, "bandwidth")?;
        non_negative(self.damping, "damping")?;
        non_negative(self.yaw_rate_limit, "yaw_rate_limit")?;
        positive(self.speed_loop_lag, "speed_loop_lag")?;
        if let HeadingLag::Seconds(x) = self.slip_lag {
            non_negative(x, "slip_lag")?;
        }
        if let Some(HeadingLag::Seconds(x)) = self.lead_lag {
            non_negative(x, "lead_lag")?;
        }
        let m = positive(self.voltage_margin, "voltage_margin")?;
        within(m, T::zero(), T::one(), "voltage_margin", "in (0, 1]")?;
        Ok(())
    }
}

/// What the heading loop computed in one period.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct HeadingOutput<T> {
    /// The yaw-rate command ψ̇_c this period used (from the state before it), rad/s.
    pub yaw_rate: T,
    /// The heading ψ_u the error is formed from after this period, rad: the gyro's, or
    /// ψ̂_s (plus the offset of the last gyro heading once the gyro is gone).
    pub heading: T,
    /// The encoders' heading ψ̂_s after this period (the slip estimate's lag undone), rad.
    pub sensorless_heading: T,
    /// The offset o = ψ_u − ψ̂_s, rad (`None`: no gyro heading was ever given).
    pub offset: Option<T>,
    /// The reference ψ* after this period, rad.
    pub reference: T,
    /// The heading error e = ψ̂ − ψ* after this period, rad.
    pub error: T,
    /// The integral E of the heading error, rad·s.
    pub integral: T,
    /// The commanded difference d_f left out of ψ̂, motor rad/s.
    pub correction_difference: T,
    /// The factor both references were scaled by (1: no limit reached).
    pub scale: T,
    /// The lag correction of the slip's heading, ψ̂_s − ψ̂, rad.
    pub lead: T,
    /// The slips ŝ (left, right) ψ̂ counted this period (0 where the correction does not
    /// apply, and without a slip model).
    pub slips: [T; 2],
}

/// The running state of a [`HeadingHold`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct HeadingState<T> {
    /// ψ̂, rad.
    pub heading: T,
    /// The lag correction of the last period, rad.
    pub lead: T,
    /// ψ*, rad.
    pub reference: T,
    /// E, rad·s.
    pub integral: T,
    /// d_f, motor rad/s.
    pub correction_difference: T,
    /// o = ψ_u − ψ̂_s, rad (`None`: no gyro heading so far).
    pub offset: Option<T>,
}

/// The heading memory and its loop (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{Geometry, HeadingHold, HeadingLag, HeadingParams};
/// let p = HeadingParams { bandwidth: 3.0_f64, damping: 1.0, yaw_rate_limit: 1.0, speed_loop_lag: 0.05, voltage_margin: 0.95, slip_lag: HeadingLag::Seconds(0.1), lead_lag: None };
/// let mut h = HeadingHold::new(p, &Geometry::platform(), 1e-3)?;
/// // the right wheel runs 1 rad/s faster for 0.1 s: the robot turned left by
/// // r/(2nL)·1·0.1 = 0.0025 rad, and the loop asks to turn right
/// let mut out = h.step(0.0, [60.0, 61.0], [0.0; 2], 0.0, true)?;
/// for _ in 1..100 { out = h.step(0.0, [60.0, 61.0], [0.0; 2], 0.0, true)?; }
/// approx::assert_relative_eq!(out.heading, 0.0025, max_relative = 1e-9);
/// assert!(h.yaw_rate() < 0.0);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HeadingHold<T> {
    params: HeadingParams<T>,
    sample_time: T,
    /// Ts · r / (2 n L)
    heading_per_speed: T,
    /// τ_s · r / (2 n L)
    lead_per_speed: T,
    kp: T,
    ki: T,
    lag: LowPass<T>,
    heading: T,
    /// λ_f: −τ_s · r/(2nL) · (ω_R ŝ_R − ω_L ŝ_L) of the last period, through the lead's lag
    lead: T,
    /// Ts / (τ_λ + Ts)
    lead_alpha: T,
    /// τ_λ, s (0: none)
    lead_lag: T,
    reference: T,
    integral: T,
    /// o = ψ_u − ψ̂_s (`None`: no gyro heading so far)
    offset: Option<T>,
}

impl<T: Real> HeadingHold<T> {
    /// Validates the settings for a robot of `geometry` at `sample_time` (s); heading 0.
    ///
    /// # Errors
    /// See [`HeadingParams::validate`] and [`Geometry::validate`]; [`Error::NonPositive`] or
    /// [`Error::NonFinite`] naming `"sample_time"`.; [`Error::OutOfRange`] naming `"slip_lag"` for
    /// [`HeadingLag::SlipEstimate`] (a drive resolves it; alone it has no estimate to
    /// derive it from).
    pub fn new(
        params: HeadingParams<T>,
        geometry: &Geometry<T>,
        sample_time: T,
    ) -> Result<Self, Error> {
        params.validate()?;
        geometry.validate()?;
        let ts = positive(sample_time, "sample_time")?;
        let slip_lag = match params.slip_lag {
            HeadingLag::Seconds(x) => x,
            HeadingLag::SlipEstimate => {
                return Err(Error::OutOfRange {
                    name: "slip_lag",
                    expected: "a lag in s (a drive derives the slip estimate's when it is built)",
                });
            }
        };
        let lead_lag = params.lead_lag.map_or(T::zero(), |l| l.seconds(slip_lag));
        let w = &geometry.wheel;
        let two: T = c(2.0);
        Ok(Self {
            params,
            sample_time: ts,
            heading_per_speed: finite(
                ts * w.radius / (two * w.gear_ratio * geometry.half_track),
                "half_track",
            )?,
            lead_per_speed: finite(
                slip_lag * w.radius / (two * w.gear_ratio * geometry.half_track),
                "slip_lag",
            )?,
            kp: two * params.damping * params.bandwidth,
            ki: finite(params.bandwidth * params.bandwidth, "bandwidth")?,
            lag: LowPass::new(
                T::one() / params.speed_loop_lag,
                ts,
                Discretisation::ZeroOrderHold,
            )
            .map_err(|e| e.renamed("cutoff", "speed_loop_lag"))?,
            heading: T::zero(),
            lead: T::zero(),
            lead_alpha: ts / (lead_lag + ts),
            lead_lag,
            reference: T::zero(),
            integral: T::zero(),
            offset: None,
        })
    }

    /// The yaw-rate command ψ̇_c for the next period (from the present state), rad/s.
    #[inline(always)]
    pub fn yaw_rate(&self) -> T {
        let heading = self.heading + self.lead;
        let heading = match self.offset {
            Some(o) => heading + o,
            None => heading,
        };
        let e = heading - self.reference;
        let lim = self.params.yaw_rate_limit;
        clamp(-(self.kp * e + self.ki * self.integral), -lim, lim)
    }

    /// One period: the path's yaw rate ψ̇* (rad/s), the measured motor speeds (left, right)
    /// (rad/s), the estimated slips (left, right), the speed difference the correction
    /// commanded this period that ψ̂ leaves out, d (motor rad/s; 0 when the slips are given),
    /// and whether the loop acts (`false`: no command, ψ̂ goes on integrating and the reference
    /// follows it, so the loop resumes without a bump).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"sample"`; the state is then unchanged.
    pub fn step(
        &mut self,
        yaw_rate_reference: T,
        speed: [T; 2],
        slip: [T; 2],
        correction_difference: T,
        active: bool,
    ) -> Result<HeadingOutput<T>, Error> {
        TwoPhase::step(
            self,
            &(
                yaw_rate_reference,
                speed,
                slip,
                correction_difference,
                active,
            ),
        )
    }

    /// The period's arithmetic without the check (`scale`: the factor the references were
    /// scaled by, reported only; `active`: see [`step`](Self::step); `gyro`: the gyro's
    /// heading ψ_g this period, `None` without one or once it is gone).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn compute(
        &self,
        yaw_rate_reference: T,
        speed: [T; 2],
        slip: [T; 2],
        correction_difference: T,
        scale: T,
        active: bool,
        gyro: Option<T>,
    ) -> HeadingOutput<T> {
        let yaw_rate = if active { self.yaw_rate() } else { T::zero() };
        let d = self.lag.peek(correction_difference);
        let contact = [speed[0] - speed[0] * slip[0], speed[1] - speed[1] * slip[1]];
        let heading = self.heading + self.heading_per_speed * ((contact[1] - contact[0]) - d);
        let lead = -self.lead_per_speed * (speed[1] * slip[1] - speed[0] * slip[0]);
        // without a lag the lead is taken as computed (exactly, not through α = 1)
        let lead = if self.lead_lag > T::zero() {
            self.lead + self.lead_alpha * (lead - self.lead)
        } else {
            lead
        };
        let sensorless = heading + lead;
        let (used, offset) = match (gyro, self.offset) {
            (Some(g), _) => (g, Some(g - sensorless)),
            (None, Some(o)) => (sensorless + o, Some(o)),
            (None, None) => (sensorless, None),
        };
        // inactive, the reference follows the heading: the loop resumes without a bump
        let reference = if active {
            self.reference + self.sample_time * yaw_rate_reference
        } else {
            used
        };
        let error = used - reference;
        // conditional integration: hold E while the command is at its limit (or inactive)
        let lim = self.params.yaw_rate_limit;
        let saturated = yaw_rate >= lim || yaw_rate <= -lim;
        let integral = if saturated || !active {
            self.integral
        } else {
            self.integral + self.sample_time * error
        };
        HeadingOutput {
            yaw_rate,
            heading: used,
            sensorless_heading: sensorless,
            offset,
            reference,
            error,
            integral,
            correction_difference: d,
            scale,
            lead,
            slips: slip,
        }
    }

    /// Takes in a checked period.
    #[inline(always)]
    pub(crate) fn commit(&mut self, correction_difference: T, out: &HeadingOutput<T>) {
        self.lag
            .commit(correction_difference, out.correction_difference);
        self.lead = out.lead;
        self.heading = out.sensorless_heading - out.lead;
        self.offset = out.offset;
        self.reference = out.reference;
        self.integral = out.integral;
    }

    /// Back to heading 0 with no history.
    pub fn reset(&mut self) {
        self.lag.reset();
        self.heading = T::zero();
        self.lead = T::zero();
        self.reference = T::zero();
        self.integral = T::zero();
        self.offset = None;
    }

    /// The running state.
    pub fn state(&self) -> HeadingState<T> {
        HeadingState {
            heading: self.heading,
            lead: self.lead,
            reference: self.reference,
            integral: self.integral,
            correction_difference: self.lag.output(),
            offset: self.offset,
        }
    }

    /// The settings.
    pub fn params(&self) -> &HeadingParams<T> {
        &self.params
    }
}

/// The loop's [`step`](HeadingHold::step) in [`TwoPhase`] form: input its arguments
/// (ψ̇*, speeds, slips, d, active), evaluation the output with the d it filtered (the lag's
/// next input), output the [`HeadingOutput`].
///
/// ```text
/// check: (ψ_u + E) + (e + ψ*) + (d_f + ψ̂_s) finite
/// ```
///
/// ```
/// use terrain_observer::{Error, Geometry, HeadingHold, HeadingLag, HeadingParams, TwoPhase};
/// let p = HeadingParams { bandwidth: 3.0_f64, damping: 1.0, yaw_rate_limit: 1.0, speed_loop_lag: 0.05, voltage_margin: 0.95, slip_lag: HeadingLag::Seconds(0.1), lead_lag: None };
/// let h = HeadingHold::new(p, &Geometry::platform(), 1e-3)?;
/// // the right wheel 1 rad/s faster for one period: Ts·r/(2nL)·1 = 1e-3·0.025 rad
/// let (out, _) = h.compute(&(0.0, [60.0, 61.0], [0.0; 2], 0.0, true));
/// approx::assert_relative_eq!(out.heading, 2.5e-5, max_relative = 1e-9);
/// let bad = (0.0, [f64::NAN, 61.0], [0.0; 2], 0.0, true);
/// assert_eq!(h.check(&bad, &h.compute(&bad)), Err(Error::NonFinite { name: "sample" }));
/// # Ok::<(), Error>(())
/// ```
impl<T: Real> TwoPhase for HeadingHold<T> {
    type Input = (T, [T; 2], [T; 2], T, bool);
    type Eval = (HeadingOutput<T>, T);
    type Output = HeadingOutput<T>;
    type State = HeadingState<T>;

    #[inline(always)]
    fn compute(
        &self,
        &(yaw_rate_reference, speed, slip, correction_difference, active): &Self::Input,
    ) -> (HeadingOutput<T>, T) {
        let out = HeadingHold::compute(
            self,
            yaw_rate_reference,
            speed,
            slip,
            correction_difference,
            T::one(),
            active,
            None,
        );
        (out, correction_difference)
    }

    #[inline(always)]
    fn check(&self, _: &Self::Input, (out, _): &(HeadingOutput<T>, T)) -> Result<(), Error> {
        if finite_fast(check_value(out)) {
            Ok(())
        } else {
            Err(Error::NonFinite { name: "sample" })
        }
    }

    #[inline(always)]
    fn commit(&mut self, (out, correction_difference): &(HeadingOutput<T>, T)) {
        HeadingHold::commit(self, *correction_difference, out);
    }

    #[inline(always)]
    fn output((out, _): &(HeadingOutput<T>, T)) -> HeadingOutput<T> {
        *out
    }

    fn state(&self) -> HeadingState<T> {
        HeadingHold::state(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The platform's heading loop with a slip lag of 0.3 s and the lead's lag `lead_lag`.
    fn params<T: Real>(lead_lag: f64) -> HeadingParams<T> {
        HeadingParams {
            slip_lag: HeadingLag::Seconds(c(0.3)),
            lead_lag: Some(HeadingLag::Seconds(c(lead_lag))),
            ..crate::DriveParams::<T>::platform().heading_default()
        }
    }

    /// Runs `h` for `n` periods at 60 rad/s with a slip estimate of 0.1 on the left wheel
    /// from the first period, and returns the last output.
    fn run<T: Real>(h: &mut HeadingHold<T>, n: usize) -> HeadingOutput<T> {
        let mut out = HeadingOutput::default();
        for _ in 0..n {
            out = h
                .step(
                    T::zero(),
                    [c(60.0), c(60.0)],
                    [c(0.1), T::zero()],
                    T::zero(),
                    true,
                )
                .unwrap();
        }
        out
    }

    fn a_lagged_lead_ramps_to_the_unlagged_lead_body<T: Real>() {
        let g = Geometry::<T>::platform();
        let ts: T = c(1e-3);
        let mut plain = HeadingHold::new(params::<T>(0.0), &g, ts).unwrap();
        let mut lagged = HeadingHold::new(params::<T>(0.3), &g, ts).unwrap();
        // λ = τ_s r/(2nL) ω ŝ = 0.3 · 0.025 · 60 · 0.1 = 0.045 rad at once without the lag,
        // and Ts/(τ_λ + Ts) of it in the first period with the lag
        let (first_plain, first_lagged) = (run(&mut plain, 1), run(&mut lagged, 1));
        let lead: T = c(0.045);
        approx::assert_relative_eq!(first_plain.lead, lead, max_relative = c(1e-5));
        approx::assert_relative_eq!(
            first_lagged.lead,
            lead * ts / (c::<T>(0.3) + ts),
            max_relative = c(1e-5)
        );
        // 5 s on (about 17 lags), the same lead
        let (end_plain, end_lagged) = (run(&mut plain, 5000), run(&mut lagged, 5000));
        approx::assert_relative_eq!(end_lagged.lead, end_plain.lead, max_relative = c(1e-4));
    }

    fn the_output_shows_the_slips_it_counted_body<T: Real>() {
        let g = Geometry::<T>::platform();
        let ts: T = c(1e-3);
        let mut h = HeadingHold::new(params::<T>(0.0), &g, ts).unwrap();
        let out = run(&mut h, 1);
        assert_eq!(out.slips, [c(0.1), T::zero()]);
        // the contacts turn it by Ts r/(2nL) (ω_R − ω_L (1 − ŝ_L)) = 1e-3 · 0.025 · 6 rad,
        // and the lead adds 0.045 rad
        approx::assert_relative_eq!(out.heading - out.lead, c(1.5e-4), max_relative = c(1e-4));
    }

    #[test]
    fn the_output_shows_the_slips_it_counted() {
        the_output_shows_the_slips_it_counted_body::<f32>();
        the_output_shows_the_slips_it_counted_body::<f64>();
    }

    #[test]
    fn a_lagged_lead_ramps_to_the_unlagged_lead() {
        a_lagged_lead_ramps_to_the_unlagged_lead_body::<f32>();
        a_lagged_lead_ramps_to_the_unlagged_lead_body::<f64>();
    }

    #[test]
    fn a_negative_or_nan_lead_lag_is_refused_by_name() {
        let name = "lead_lag";
        for (bad, error) in [
            (-0.1, Error::Negative { name }),
            (f64::NAN, Error::NonFinite { name }),
        ] {
            let mut p = params::<f64>(0.0);
            p.lead_lag = Some(HeadingLag::Seconds(bad));
            assert_eq!(HeadingHold::new(p, &Geometry::platform(), 1e-3), Err(error));
        }
    }
}
