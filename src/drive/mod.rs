//! The paper's overall controller (section 2.7, Fig. 6): per wheel a rolling torque observer,
//! a terrain estimator and a PI speed loop, and between the sides the torque-difference
//! controller that takes speed off both references.
//!
//! ```text
//! path → side references (motor rad/s):  ω_L*, ω_R* = Geometry::wheel_references(v*, ψ̇*)
//! T̂_k,L, T̂_k,R = RTOB(i_k,L, ω_k,L), RTOB(i_k,R, ω_k,R)      (axle k = 0 … N−1, front first)
//! T̂_L = (1/N) Σ_k T̂_k,L,  T̂_R = (1/N) Σ_k T̂_k,R             (a side's mean reaction torque)
//! (u, Δω_L, Δω_R) = TorqueDiffController(T̂_L − ΔT_0/2, T̂_R + ΔT_0/2)   (ΔT_0: calibration, 0 by default)
//! k = |v*|·n/r / ω₀  (speed scheduling, optional; k = 1 without)
//! ω_L,ref = ω_L* − sgn(ω_L*)·min(k·Δω_L, |ω_L*|)     (a reduction slows, never reverses)
//! V_k,L = PI_k,L(ω_L,ref, ω_k,L, T̂_k,L),  likewise for every wheel; limits narrowed to ±V_supply
//! standout_k,s = T̂_k,s − T̂_s                          (N·m: the wheel against its side's mean)
//! ```
//!
//! The drive has N axles of two wheels, each wheel with its own motor, current sensor and
//! encoder: `DriveController<T>` is the two-wheel robot of the paper (N = 1, the default),
//! `DriveController<T, 2>` a four-wheel and `DriveController<T, 3>` a six-wheel skid-steer
//! robot, all one code. The comparison acts between the sides (the mean of each side's
//! reaction torques), where the heading is made; each wheel's own reaction torque against
//! its side's mean is reported as its standout ([`DriveOutput::standout`]). The wheels of
//! a rigid side slip alike, so on a side partly on loose ground the loose ground's weaker
//! traction curve gives its wheel less thrust at that slip than the firm wheels get: the
//! wheel on sand stands out *below* its side's mean
//! ([`DriveOutput::weakest_wheel`] names it). Every wheel of a side follows its side's reference: for a
//! side whose wheels share one motor (chained), use that motor as the wheel of an N = 1 drive.
//! The fault detection runs per axle (each motor's electrical equation against its encoder),
//! and any wheel's fault withholds the correction.
//!
//! A skid-steer robot turns by scrubbing its wheels sideways, and the yaw moment that takes
//! is a torque difference between the sides, (F_R − F_L)·L = Σ_k |x_k| |F_y,k|: a turn to the
//! left loads the right side. The paper's law reads that as terrain and slows the lighter
//! side, which turns the robot further the same way; on several axles it runs away. The
//! robust mode on several axles (N ≥ 2) compares the sides by what a turn does not change:
//!
//! ```text
//! r_L, r_R = the sides' residuals over their learned baselines          (N·m, see `baseline`)
//! Σ = LPF_Gd(r_L + r_R)    (the sum through the difference's low-pass)
//! S = max(Σ, 0)            (the extra resistance: scrub adds to one side what it takes off the other)
//! ΔT_eff = +S if d > 0, −S if d < 0, 0 inside the band                  (d: the filtered r_L − r_R)
//!   with the side memory (`DriveParams::side`, see `side`):
//! ΔT_eff = +S if the memory names the left side, −S the right (sgn d until it names one),
//!          0 while S is inside the band
//! mixed ⇔ max_k T̂_k,h − min_k T̂_k,h > |ΔT|    (h: the heavier side; one wheel carries the excess)
//! slips = SlipModel::mixed_slips(ΔT) if mixed, SlipModel::slips(ΔT) otherwise
//! ```
//!
//! A side with some wheels on sand and some on firm ground moves at the speed its firm wheels
//! set, so its slip is the firm curve's at the side's resistance. The sum is filtered like the
//! difference because S is clamped at zero: the raw sum's noise would pass the clamp as a
//! positive bias, a slip the heading memory would count on uniform ground. What it assumes: only one
//! side meets extra resistance at a time (where both sides are partly on sand the lighter
//! side is taken as firm and the slip difference is over-estimated), the wheels of a side
//! on one ground share its resistance equally, and the spread of a side's raw estimates is
//! the ground's (a motor whose friction differs from its datasheet widens it too, and can
//! make a uniform side read as mixed).
//!
//! The house of the drive:
//! - [`params`]: [`DriveParams`], one nominal motor per side, one sample time, the tuning;
//! - [`fault`]: the [`FaultDetector`] and its fall-back;
//! - [`calibration`]: the [`OffsetCalibration`] of the torque difference;
//! - [`presets`]: the simulated platform's settings;
//! - the robust mode (beyond the paper, [`DriveParams::robust`]): [`baseline`] (the torque
//!   baselines learned on uniform ground, compared instead of the raw estimates),
//!   [`heading`] (a heading memory and its loop, added to the path's yaw rate), [`slip`]
//!   (the correction from a traction model instead of the PD gain), [`side`] (several
//!   axles: the side the ground changed under, from the wheels of a side that disagree;
//!   [`DriveParams::robust_skid_steer`] adds a slower heading loop) and, opt-in, [`slope`]
//!   (the heavier wheel's traction slope measured by a speed dither, handed to the slip
//!   model through [`DriveController::set_traction_slope`]);
//! - this module: the composition, [`DriveController`].
//!
//! The correction can be switched off at run time ([`DriveController::set_correction`]): the
//! observers, estimators and torque controller keep running (so switching it on is
//! bumpless), but the references are passed through unchanged. That is the paper's
//! "without algorithm" run with the same code.
//!
//! A step is all or nothing: if any part refuses the sample (a non-finite current, speed or
//! reference), no state changes and the error names the input.

/// The torque baseline the robust mode learns on uniform ground (it lives in `ident`, the
/// online identification it is, and is re-exported here where the drive uses it).
pub use crate::ident::baseline;
pub mod calibration;
pub mod design;
pub mod fault;
pub mod heading;
pub mod monitored;
pub mod params;
pub mod presets;
pub mod probed;
pub mod side;
pub mod slip;
pub mod slope;

use crate::drive::calibration::{CalibrationState, OffsetCalibration};
use crate::drive::fault::{FaultDetector, FaultSample, FaultState, FaultStatus};
use crate::drive::heading::{HeadingHold, HeadingLag, HeadingOutput, HeadingParams, HeadingState};
use crate::drive::params::DriveParams;
use crate::drive::side::{SideMemory, SideStep};
use crate::drive::slip::SlipModel;
use crate::error::{Error, finite};
use crate::geometry::Side;
use crate::gyro::{GyroHeading, GyroInput, GyroOutput, GyroState};
use crate::ident::baseline::{
    BaselineEval, BaselineLearner, BaselineOutput, BaselinePhase, BaselineState,
};
use crate::motor::MotorParams;
use crate::observer::lowpass::LowPassState;
use crate::observer::rolling::RollingTorqueObserver;
use crate::observer::torque::ObserverOutput;
use crate::real::{Real, c, clamp, finite_fast};
use crate::speed::{SpeedController, SpeedOutput, SpeedState};
use crate::step::TwoPhase;
use crate::terrain::{Surface, TerrainEstimator, TerrainOutput, TerrainState};
use crate::torque_diff::{TorqueDiffController, TorqueDiffOutput, TorqueDiffState};
use core::array::from_fn;

/// The most axles a [`DriveController`] takes (eight wheels).
///
/// ```
/// use terrain_observer::{DriveController, DriveParams, Error, MAX_AXLES};
/// assert_eq!(MAX_AXLES, 4);
/// let five = DriveController::<f64, 5>::new(DriveParams::platform());
/// assert!(matches!(five, Err(Error::OutOfRange { name: "axles", .. })));
/// ```
pub const MAX_AXLES: usize = 4;

/// The largest estimated slip at which a drive with a gyro still takes odometry as the
/// reference of the gyro's bias (its `firm` flag, see [`gyro`](crate::gyro)).
///
/// ```text
/// firm = no wheel's terrain estimate Surface::Loose (the verdict before this period;
///        Unknown counts: at low speed the estimate may give no verdict for a whole run)
///        and |ΔT| ≤ δ (the torque-difference law inactive)  and  |ŝ_L|, |ŝ_R| ≤ FIRM_SLIP
///        and no encoder fault on any axle, on a two-wheel drive only (a skid-steer turns
///        by scrubbing its wheels sideways: its encoders' yaw rate is not the body's)
/// ```
///
/// A side that meets sand is read firm until the law or the terrain estimate sees it; the
/// gyro heading takes a period's odometry in only once the block after it was firm too
/// ([`GyroParams::confirm_blocks`](crate::gyro::GyroParams::confirm_blocks)).
///
/// ```
/// assert_eq!(terrain_observer::drive::FIRM_SLIP, 0.01);
/// ```
pub const FIRM_SLIP: f64 = 0.01;

/// The width of the blend between the uniform and the mixed slip model of a several-axle
/// drive's heavier side, as a share of |ΔT| (with the side memory on).
///
/// ```text
/// spread = max_k f_k − min_k f_k   (f_k: the side memory's filtered standout of the heavier
///                                   side's wheel k, its deviation plus its offset, N·m)
/// w      = clamp((spread − |ΔT|) / (MIXED_BLEND·|ΔT|) + 1/2, 0, 1)
/// ŝ      = ŝ_uniform + w·(ŝ_mixed − ŝ_uniform)      (heavier and lighter side alike;
///                                                    w = 0 or 1: that model alone)
/// ```
///
/// Without the side memory (or where MIXED_BLEND·|ΔT| rounds to 0) the spread switches
/// the models at spread = |ΔT|, as w would with MIXED_BLEND → 0; without the side memory
/// the spread is the raw observer torques'.
///
/// ```
/// assert_eq!(terrain_observer::drive::MIXED_BLEND, 0.5);
/// ```
pub const MIXED_BLEND: f64 = 0.5;

/// A two-wheel drive's period in named fields, for a caller that reads its sensors by
/// side; it converts into the drive's [`DriveInput<T, 1>`](DriveInput).
///
/// ```text
/// current = [[left_current, right_current]],  speed = [[left_speed, right_speed]]
/// ```
///
/// ```
/// use terrain_observer::{DriveInput, TwoWheelInput};
/// let two = TwoWheelInput { left_current: 0.3, right_speed: 40.0, ..Default::default() };
/// let input = DriveInput::from(&two);
/// assert_eq!(input.current, [[0.3, 0.0]]);
/// assert_eq!(input.speed, [[0.0, 40.0]]);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TwoWheelInput<T> {
    /// Forward speed reference v*, m/s.
    pub speed_reference: T,
    /// Yaw-rate reference ψ̇*, rad/s (0 for a straight line).
    pub yaw_rate_reference: T,
    /// Left armature current, A.
    pub left_current: T,
    /// Right armature current, A.
    pub right_current: T,
    /// Left motor speed (encoder), rad/s.
    pub left_speed: T,
    /// Right motor speed (encoder), rad/s.
    pub right_speed: T,
    /// The measured supply (battery) voltage, V, or `None` if it is not measured. When given,
    /// the voltages are limited to ±it as well as to the speed loops' limits, so a sagging
    /// supply is neither wound up by the integrators nor taken for a sensor fault (a measured
    /// supply at or below 0 V leaves no voltage to apply).
    pub supply_voltage: Option<T>,
    /// The gyro's measured yaw rate, rad/s (counter-clockwise positive), as it reports it;
    /// `None`: no sample this period, or no gyro (see [`DriveParams::gyro`]).
    pub yaw_rate: Option<T>,
}

/// One control period's measurements and path reference of a drive with `N` axles.
///
/// ```text
/// current[k][s], speed[k][s]: axle k (0 = front), side s (0 = left, 1 = right); A, motor rad/s
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveInput<T, const N: usize = 1> {
    /// Forward speed reference v*, m/s.
    pub speed_reference: T,
    /// Yaw-rate reference ψ̇*, rad/s (0 for a straight line).
    pub yaw_rate_reference: T,
    /// The armature currents, A, `[axle][side]`.
    pub current: [[T; 2]; N],
    /// The motor speeds (encoders), rad/s, `[axle][side]`.
    pub speed: [[T; 2]; N],
    /// The measured supply voltage, V, or `None` if it is not measured (see the field of
    /// [`TwoWheelInput`]).
    pub supply_voltage: Option<T>,
    /// The gyro's measured yaw rate, rad/s, or `None` (see the field of [`TwoWheelInput`]).
    pub yaw_rate: Option<T>,
}

impl<T: Real, const N: usize> Default for DriveInput<T, N> {
    fn default() -> Self {
        Self {
            speed_reference: T::zero(),
            yaw_rate_reference: T::zero(),
            current: [[T::zero(); 2]; N],
            speed: [[T::zero(); 2]; N],
            supply_voltage: None,
            yaw_rate: None,
        }
    }
}

impl<T: Copy> From<TwoWheelInput<T>> for DriveInput<T, 1> {
    #[inline(always)]
    fn from(input: TwoWheelInput<T>) -> Self {
        Self::from(&input)
    }
}

impl<T: Copy> From<&TwoWheelInput<T>> for DriveInput<T, 1> {
    #[inline(always)]
    fn from(input: &TwoWheelInput<T>) -> Self {
        Self {
            speed_reference: input.speed_reference,
            yaw_rate_reference: input.yaw_rate_reference,
            current: [[input.left_current, input.right_current]],
            speed: [[input.left_speed, input.right_speed]],
            supply_voltage: input.supply_voltage,
            yaw_rate: input.yaw_rate,
        }
    }
}

/// What a part stepped with the drive ([`DriveController::step_then_terms`]) reads of a
/// period after the drive's check and before its commit: the same terms the period's
/// [`DriveOutput`] then reports.
pub(crate) struct PeriodTerms<'a, T, const N: usize> {
    /// Every wheel's observer, `[axle][side]` (`DriveOutput::wheels[k][s].observer`).
    pub(crate) observers: &'a [[ObserverOutput<T>; 2]; N],
    /// The encoder speeds the drive was given, rad/s, `[axle][side]`.
    pub(crate) speed: &'a [[T; 2]; N],
    /// Each side's mean T̂, N·m (`DriveOutput::side_torque`).
    pub(crate) side_torque: [T; 2],
    /// Each side's mean encoder speed, rad/s.
    pub(crate) side_speed: [T; 2],
    /// The torque-difference law (`DriveOutput::torque`).
    pub(crate) torque: &'a TorqueDiffOutput<T>,
    /// Every wheel's speed loop, `[axle][side]` (`DriveOutput::wheels[k][s].speed`).
    pub(crate) speed_loops: &'a [[SpeedOutput<T>; 2]; N],
}

/// A period's inputs as a step reads them.
trait PeriodInput<T, const N: usize> {
    /// The currents, A, `[axle][side]`.
    fn currents(&self) -> [[T; 2]; N];
    /// The encoder speeds, rad/s, `[axle][side]`.
    fn speeds(&self) -> [[T; 2]; N];
    /// (v*, ψ̇*), m/s and rad/s.
    fn references(&self) -> (T, T);
    /// The measured supply, V, if it is measured.
    fn supply_voltage(&self) -> Option<T>;
    /// The gyro's yaw rate, rad/s, if it sent one.
    fn yaw_rate(&self) -> Option<T>;
}

impl<T: Copy, const N: usize> PeriodInput<T, N> for DriveInput<T, N> {
    #[inline(always)]
    fn currents(&self) -> [[T; 2]; N] {
        self.current
    }
    #[inline(always)]
    fn speeds(&self) -> [[T; 2]; N] {
        self.speed
    }
    #[inline(always)]
    fn references(&self) -> (T, T) {
        (self.speed_reference, self.yaw_rate_reference)
    }
    #[inline(always)]
    fn supply_voltage(&self) -> Option<T> {
        self.supply_voltage
    }
    #[inline(always)]
    fn yaw_rate(&self) -> Option<T> {
        self.yaw_rate
    }
}

/// One wheel's signals in a [`TwoWheelOutput`].
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelOutput<T> {
    /// The path's reference for this wheel ω*, motor rad/s (in the robust mode with the
    /// heading loop's yaw rate added to the path's).
    pub base_reference: T,
    /// The reference the speed loop followed, after the reduction, rad/s.
    pub reference: T,
    /// The rolling torque observer's terms (`observer.torque` is T̂).
    pub observer: ObserverOutput<T>,
    /// The terrain estimate.
    pub terrain: TerrainOutput<T>,
    /// The speed loop's terms (`speed.voltage` is the voltage to apply).
    pub speed: SpeedOutput<T>,
}

/// A two-wheel drive's period in named fields, converted from the drive's
/// [`DriveOutput<T, 1>`](DriveOutput) (`left` = `wheels[0][0]`, `right` = `wheels[0][1]`).
///
/// ```
/// use terrain_observer::{DriveController, DriveInput, DriveParams, TwoWheelOutput};
/// let mut drive = DriveController::new(DriveParams::<f64>::platform())?;
/// let out = drive.step(&DriveInput { speed_reference: 0.2, ..Default::default() })?;
/// let two = TwoWheelOutput::from(out);
/// assert_eq!(two.left.reference, 40.0);
/// assert_eq!(two.voltages().0, out.wheels[0][0].speed.voltage);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwoWheelOutput<T> {
    /// The left wheel.
    pub left: WheelOutput<T>,
    /// The right wheel.
    pub right: WheelOutput<T>,
    /// The torque-difference controller's terms (computed even when the correction is off).
    pub torque: TorqueDiffOutput<T>,
    /// Whether the reductions were applied (the correction is on, no calibration runs and no
    /// fault holds it back).
    pub correction_enabled: bool,
    /// The fault detection's signals.
    pub faults: FaultStatus<T>,
    /// The baseline identification's signals (robust mode).
    pub baseline: Option<BaselineOutput<T>>,
    /// The heading loop's signals (robust mode).
    pub heading: Option<HeadingOutput<T>>,
    /// The gyro heading's signals (with [`DriveParams::gyro`]).
    pub gyro: Option<GyroOutput<T>>,
}

impl<T> TwoWheelOutput<T> {
    /// The voltages to apply, (left, right), V.
    pub fn voltages(&self) -> (T, T)
    where
        T: Copy,
    {
        (self.left.speed.voltage, self.right.speed.voltage)
    }

    /// One wheel's signals.
    pub fn wheel(&self, side: Side) -> &WheelOutput<T> {
        match side {
            Side::Left => &self.left,
            Side::Right => &self.right,
        }
    }
}

impl<T> From<DriveOutput<T, 1>> for TwoWheelOutput<T> {
    #[inline(always)]
    fn from(out: DriveOutput<T, 1>) -> Self {
        let [[left, right]] = out.wheels;
        let [faults] = out.faults;
        Self {
            left,
            right,
            torque: out.torque,
            correction_enabled: out.correction_enabled,
            faults,
            baseline: out.baseline,
            heading: out.heading,
            gyro: out.gyro,
        }
    }
}

/// Everything one [`DriveController::step`] computed, for control and logging.
///
/// ```text
/// side_torque[s] = (1/N) Σ_k T̂_k,s        standout[k][s] = T̂_k,s − side_torque[s]   (N·m)
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveOutput<T, const N: usize = 1> {
    /// Every wheel's signals, `[axle][side]`.
    pub wheels: [[WheelOutput<T>; 2]; N],
    /// Each side's mean reaction torque (left, right), N·m: what the sides' comparison uses.
    pub side_torque: [T; 2],
    /// Each wheel's reaction torque minus its side's mean, N·m, `[axle][side]`.
    pub standout: [[T; 2]; N],
    /// The torque-difference controller's terms, between the sides.
    pub torque: TorqueDiffOutput<T>,
    /// Whether the reductions were applied.
    pub correction_enabled: bool,
    /// The fault detection's signals, per axle.
    pub faults: [FaultStatus<T>; N],
    /// The baseline identification's signals (robust mode).
    pub baseline: Option<BaselineOutput<T>>,
    /// The heading loop's signals (robust mode).
    pub heading: Option<HeadingOutput<T>>,
    /// The gyro heading's signals (with [`DriveParams::gyro`]; see [`DriveController::step`]).
    pub gyro: Option<GyroOutput<T>>,
    /// Several axles, robust mode with the side memory: its period (the deviations and the
    /// side it holds, see [`side`]); `None` otherwise.
    pub side: Option<SideStep<T, N>>,
}

impl<T: Copy, const N: usize> DriveOutput<T, N> {
    /// The voltages to apply, V, `[axle][side]`.
    ///
    /// ```
    /// use terrain_observer::{DriveController, DriveParams, DriveInput};
    /// let mut drive = DriveController::<f64, 2>::new(DriveParams::platform())?;
    /// let out = drive.step(&DriveInput { speed_reference: 0.2, ..Default::default() })?;
    /// // at rest, 40 rad/s short: Kp·e + Ki·Ts·e = (0.1 + 3e-3)·40 V on every wheel
    /// approx::assert_relative_eq!(out.voltages()[1][0], out.wheels[1][0].speed.voltage);
    /// assert_eq!(out.voltages()[0], out.voltages()[1]);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn voltages(&self) -> [[T; 2]; N] {
        self.wheels.map(|a| a.map(|w| w.speed.voltage))
    }

    /// The axle and side of the wheel that carries the least against its side's mean, by more
    /// than `threshold` (N·m), and its standout (negative, N·m); `None` for a two-wheel drive
    /// or when no wheel is that far below. On a rigid side that is the wheel on the looser
    /// ground (see the [module docs](self)).
    ///
    /// ```
    /// use terrain_observer::{DriveController, DriveParams, Side, DriveInput};
    /// let mut drive = DriveController::<f64, 2>::new(DriveParams::platform())?;
    /// let mut input = DriveInput { speed_reference: 0.2, ..Default::default() };
    /// input.current = [[0.1, 0.3], [0.3, 0.3]]; // the front-left draws 0.2 A less
    /// let mut out = drive.step(&input)?;
    /// for _ in 0..2000 { out = drive.step(&input)?; }
    /// let (axle, side, x) = out.weakest_wheel(1e-3).unwrap();
    /// assert_eq!((axle, side), (0, Side::Left));
    /// // half of the 0.2 A · Kt difference below the left side's mean
    /// approx::assert_relative_eq!(x, -0.1 * 0.1196, max_relative = 1e-6);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn weakest_wheel(&self, threshold: T) -> Option<(usize, Side, T)>
    where
        T: Real,
    {
        let mut best: Option<(usize, Side, T)> = None;
        if N < 2 {
            return None;
        }
        for (k, axle) in self.standout.iter().enumerate() {
            for (side, &x) in [Side::Left, Side::Right].into_iter().zip(axle) {
                if x < -threshold && best.is_none_or(|(_, _, b)| x < b) {
                    best = Some((k, side, x));
                }
            }
        }
        best
    }
}

/// The running state of one axle of a [`DriveController`]: its wheels' parts, (left, right).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct AxleState<T> {
    /// The observers' Q-filters.
    pub observers: [LowPassState<T>; 2],
    /// The terrain estimators.
    pub terrain: [TerrainState; 2],
    /// The speed loops.
    pub speed: [SpeedState<T>; 2],
    /// The axle's fault detector.
    pub faults: FaultState<T>,
    /// The voltages of the last period, V: those commanded, or those given to
    /// [`DriveController::set_applied_voltages`] since.
    pub last_voltage: [T; 2],
}

/// The running state of a [`DriveController`] with `N` axles: every axle's wheels, and the
/// parts between the sides.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveState<T, const N: usize = 1> {
    /// Per axle (0 = front): its observers, terrain estimators, speed loops, fault detector
    /// and last voltages.
    pub axles: [AxleState<T>; N],
    /// The torque-difference controller.
    pub torque: TorqueDiffState<T>,
    /// The torque-difference calibration.
    pub calibration: CalibrationState<T>,
    /// Whether the correction is switched on.
    pub correction: bool,
    /// The baseline identification (robust mode).
    pub baseline: Option<BaselineState<T>>,
    /// The heading loop (robust mode).
    pub heading: Option<HeadingState<T>>,
    /// The gyro heading (with [`DriveParams::gyro`]).
    pub gyro: Option<GyroState<T>>,
}

impl<T: Real, const N: usize> Default for DriveState<T, N> {
    fn default() -> Self {
        Self {
            axles: [AxleState::default(); N],
            torque: TorqueDiffState::default(),
            calibration: CalibrationState::default(),
            correction: false,
            baseline: None,
            heading: None,
            gyro: None,
        }
    }
}

/// The Fig. 6 drive controller with `N` axles (see the [module docs](self)).
///
/// ```
/// use terrain_observer::{DriveController, DriveInput, DriveParams};
/// // two wheels: N = 1, the default
/// let mut drive = DriveController::<f64>::new(DriveParams::platform())?;
/// // starting from rest: no torque difference yet
/// let input = DriveInput { speed_reference: 0.2, ..Default::default() };
/// let out = drive.step(&input)?;
/// // the reference n·v/r = 10 · 0.2 / 0.05 = 40 rad/s passes unchanged
/// let [[left, right]] = out.wheels;
/// assert_eq!(left.reference, 40.0);
/// assert_eq!(right.reference, 40.0);
/// assert!(left.speed.voltage > 0.0);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
///
/// A six-wheel robot, each wheel on its side's datasheet motor:
///
/// ```
/// use terrain_observer::{DriveController, DriveParams, DriveInput};
/// let mut drive = DriveController::<f64, 3>::new(DriveParams::platform())?;
/// let input = DriveInput { speed_reference: 0.2, ..Default::default() };
/// let out = drive.step(&input)?;
/// assert_eq!(out.wheels[2][1].reference, 40.0);
/// assert_eq!(out.voltages()[0], out.voltages()[2]);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriveController<T, const N: usize = 1> {
    params: DriveParams<T>,
    /// n/r: motor rad/s per wheel m/s
    motor_per_wheel: T,
    observers: [[RollingTorqueObserver<T>; 2]; N],
    terrain: [[TerrainEstimator<T>; 2]; N],
    speed: [[SpeedController<T>; 2]; N],
    torque: TorqueDiffController<T>,
    faults: [FaultDetector<T>; N],
    calibration: OffsetCalibration<T>,
    correction: bool,
    inv_reference_speed: T,
    last_voltage: [[T; 2]; N],
    baseline: Option<BaselineLearner<T>>,
    heading: Option<HeadingHold<T>>,
    /// the gyro heading (with a heading loop only)
    gyro: Option<GyroHeading<T>>,
    /// r / (2 n L): the robot's yaw rate per motor rad/s of speed difference
    yaw_per_speed: T,
    slip: Option<SlipModel<T>>,
    /// the measured traction slope of each side's wheel (left, right), if set
    traction_slope: [Option<T>; 2],
    /// any of the robust mode's parts is on
    robust: bool,
    /// 1 / (k_high − k_low), for the slip model's output
    inv_split: T,
    /// Kv_n of each motor, for the heading loop's voltage prediction
    back_emf: [[T; 2]; N],
    /// 1/N, for the sides' means
    inv_axles: T,
    /// several axles, robust mode: the side the ground changed under
    side_memory: Option<SideMemory<T, N>>,
}

impl<T: Real, const N: usize> DriveController<T, N> {
    /// Validates the settings, builds every part at the one sample time, and starts at rest
    /// with the correction on; every wheel has its side's nominal motor (`params.motors`:
    /// left, right), as a robot built from one motor type per side is known from its
    /// datasheet (two wheels, N = 1: the left and right motors).
    ///
    /// # Errors
    /// See [`with_wheel_motors`](Self::with_wheel_motors).
    pub fn new(params: DriveParams<T>) -> Result<Self, Error> {
        Self::with_wheel_motors(params, [params.motors; N])
    }

    /// A drive with `N` axles and each wheel's own nominal motor, `[axle][side]` (e.g.
    /// identified one by one); `params.motors` are then validated but not used.
    ///
    /// ```
    /// use terrain_observer::{DriveController, DriveParams, MotorParams};
    /// let p = DriveParams::<f64>::platform();
    /// // the rear-left motor identified with 10 % more resistance than its datasheet
    /// let mut rear_left = p.motors[0];
    /// rear_left.resistance *= 1.1;
    /// let drive = DriveController::<f64, 2>::with_wheel_motors(p, [p.motors, [rear_left, p.motors[1]]])?;
    /// assert_eq!(drive.params().motors, p.motors);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::OutOfRange`] naming `"axles"` unless 1 ≤ N ≤ [`MAX_AXLES`]; see
    /// [`DriveParams::validate`] and each motor's [`MotorParams::validate`]; the error of the
    /// first part that refuses its settings at the sample time (e.g. [`Error::Unstable`] for
    /// a forward-Euler observer).
    pub fn with_wheel_motors(
        params: DriveParams<T>,
        motors: [[MotorParams<T>; 2]; N],
    ) -> Result<Self, Error> {
        Self::check_settings(&params, &motors)?;
        let ts = params.sample_time;
        let wheel = &params.geometry.wheel;
        let observers = each_wheel(&motors, |m| {
            RollingTorqueObserver::new(params.observer_params_for(m), params.friction_for(m), ts)
        })?;
        let speed = each_wheel(&motors, |m| {
            SpeedController::new(params.speed_params_for(m), ts)
        })?;
        let terrain = TerrainEstimator::new(params.terrain, wheel, ts)?;
        let faults = Self::fault_detectors(&params, &motors)?;
        let reference_speed = params.correction_reference_speed;
        let baseline = match params.baseline {
            Some(b) => Some(BaselineLearner::new(
                b,
                &params.observer_params_for(&motors[0][0]),
                params.observer.friction_epsilon,
                ts,
            )?),
            None => None,
        };
        if N == 1 && params.side.is_some() {
            return Err(Error::OutOfRange {
                name: "side",
                expected: "None on a two-wheel drive (the side memory compares the wheels of a side)",
            });
        }
        let heading = Self::heading_hold(&params)?;
        Ok(Self {
            params,
            motor_per_wheel: wheel.gear_ratio / wheel.radius,
            observers,
            terrain: [[terrain; 2]; N],
            speed,
            torque: TorqueDiffController::new(params.torque, ts)?,
            faults,
            calibration: OffsetCalibration::new(),
            correction: true,
            inv_reference_speed: match reference_speed {
                Some(w0) => finite(T::one() / w0, "correction_reference_speed")?,
                None => T::zero(),
            },
            last_voltage: [[T::zero(); 2]; N],
            baseline,
            heading,
            gyro: match params.gyro {
                Some(g) => Some(GyroHeading::new(g, ts)?),
                None => None,
            },
            yaw_per_speed: wheel.radius
                / (c::<T>(2.0) * wheel.gear_ratio * params.geometry.half_track),
            slip: match params.slip {
                Some(s) => Some(SlipModel::new(s, wheel)?),
                None => None,
            },
            traction_slope: [None; 2],
            robust: params.baseline.is_some() || params.heading.is_some() || params.slip.is_some(),
            inv_split: if params.torque.k_high > params.torque.k_low {
                T::one() / (params.torque.k_high - params.torque.k_low)
            } else {
                T::zero()
            },
            back_emf: motors.map(|a| a.map(|m| m.back_emf_constant)),
            // N ≤ 4 is exact in f32 and f64 (1/3 is rounded)
            inv_axles: T::one() / c::<T>(N as f64),
            side_memory: match params.side {
                Some(p) => Some(SideMemory::new(p, ts)?),
                None => None,
            },
        })
    }

    /// The checks before any part is built: 1 ≤ N ≤ [`MAX_AXLES`], the settings, then every
    /// wheel's motor (axle-major, left then right).
    fn check_settings(
        params: &DriveParams<T>,
        motors: &[[MotorParams<T>; 2]; N],
    ) -> Result<(), Error> {
        if N == 0 || N > MAX_AXLES {
            return Err(Error::OutOfRange {
                name: "axles",
                expected: "1 to 4 axles",
            });
        }
        params.validate()?;
        for axle in motors {
            for m in axle {
                m.validate()?;
            }
        }
        Ok(())
    }

    /// One fault detector per axle, each on that axle's (left, right) motors.
    fn fault_detectors(
        params: &DriveParams<T>,
        motors: &[[MotorParams<T>; 2]; N],
    ) -> Result<[FaultDetector<T>; N], Error> {
        let ts = params.sample_time;
        let first = FaultDetector::new(params.fault, &motors[0], ts)?;
        let mut faults = [first; N];
        for (slot, axle) in faults.iter_mut().zip(motors).skip(1) {
            *slot = FaultDetector::new(params.fault, axle, ts)?;
        }
        Ok(faults)
    }

    /// The heading loop, if set, with the lags that follow the other settings derived now:
    /// its slip lag as [`HeadingLag::Seconds`] of [`DriveParams::slip_estimate_lag`].
    fn heading_hold(params: &DriveParams<T>) -> Result<Option<HeadingHold<T>>, Error> {
        let Some(h) = params.heading else {
            return Ok(None);
        };
        let derived = HeadingParams {
            slip_lag: HeadingLag::Seconds(h.slip_lag.seconds(params.slip_estimate_lag())),
            ..h
        };
        Ok(Some(HeadingHold::new(
            derived,
            &params.geometry,
            params.sample_time,
        )?))
    }

    /// One control period of every wheel. With a gyro ([`DriveParams::gyro`]) the heading
    /// loop's memory is the gyro's heading ([`gyro`](crate::gyro)), fed the period's
    /// `yaw_rate` (`None` coasts it on the contacts' yaw rate), `still` while v* = ψ̇* = 0 and
    /// `firm` as [`FIRM_SLIP`] says; once the gyro latches a fault the loop holds the
    /// encoders' heading plus the offset between the two at the switch.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming the input (`"left_current"` for a two-wheel drive,
    /// `"left_current_1"` for axle 1 of a longer one, `"speed_reference"`, `"yaw_rate"`, …)
    /// or the overflowing quantity; no state changes.
    #[inline(always)]
    pub fn step(&mut self, input: &DriveInput<T, N>) -> Result<DriveOutput<T, N>, Error> {
        // the paper's path has none of the robust mode's parts, compiled without them
        self.step_then(input, |_, _| Ok(())).map(|(out, ())| out)
    }

    /// One period with a second part `then` that reads the observers' terms and the
    /// period's speeds (rad/s), run after the drive's check and before its commit: when
    /// `then` refuses, the drive commits nothing (so a drive and a part it feeds step all or
    /// nothing, without a copy of either).
    #[inline(always)]
    pub(crate) fn step_then<R>(
        &mut self,
        input: &DriveInput<T, N>,
        then: impl FnOnce(&[[ObserverOutput<T>; 2]; N], &[[T; 2]; N]) -> Result<R, Error>,
    ) -> Result<(DriveOutput<T, N>, R), Error> {
        self.step_then_terms(input, |t| then(t.observers, t.speed))
    }

    /// [`step_then`](Self::step_then) with `then` reading more of the period's terms (see
    /// [`PeriodTerms`]).
    #[inline(always)]
    pub(crate) fn step_then_terms<R>(
        &mut self,
        input: &DriveInput<T, N>,
        then: impl FnOnce(&PeriodTerms<'_, T, N>) -> Result<R, Error>,
    ) -> Result<(DriveOutput<T, N>, R), Error> {
        // the paper's path has none of the robust mode's parts, compiled without them
        if self.robust {
            self.step_with::<true, _, R>(input, then)
        } else {
            self.step_with::<false, _, R>(input, then)
        }
    }

    /// Every axle's fault status for its sample.
    #[inline(always)]
    fn fault_status(&self, samples: &[FaultSample<T>; N]) -> [FaultStatus<T>; N] {
        let mut out = [FaultStatus::default(); N];
        for ((o, detector), sample) in out.iter_mut().zip(&self.faults).zip(samples) {
            *o = detector.compute(sample);
        }
        out
    }

    /// The mean over the axles of each side, (left, right); exactly the one wheel for N = 1.
    #[inline(always)]
    fn side_mean(&self, x: impl Fn(usize, usize) -> T) -> [T; 2] {
        let mean = |s| {
            let mut sum = x(0, s);
            for k in 1..N {
                sum += x(k, s);
            }
            if N == 1 { sum } else { sum * self.inv_axles }
        };
        [mean(0), mean(1)]
    }

    /// The robust mode's parts this period may use: none on the paper's path (`ROBUST` false).
    #[inline(always)]
    fn robust_parts<const ROBUST: bool>(&self) -> RobustParts<'_, T> {
        if ROBUST {
            RobustParts {
                baseline: self.baseline.as_ref(),
                heading: self.heading.as_ref(),
                slip: self.slip.as_ref(),
            }
        } else {
            RobustParts {
                baseline: None,
                heading: None,
                slip: None,
            }
        }
    }

    /// Whether the reductions apply: the correction on, no fault, no calibration running
    /// and no baseline learning.
    #[inline(always)]
    fn applies(&self, faults: &[FaultStatus<T>; N], learning: bool) -> bool {
        self.correction && !any_fallback(faults) && !self.calibration.is_running() && !learning
    }

    /// [`step`](Self::step) with (`ROBUST`) or without the robust mode's parts:
    /// the period's stages in order, then the one check and the commit.
    #[inline(always)]
    fn step_with<const ROBUST: bool, I: PeriodInput<T, N>, R>(
        &mut self,
        input: &I,
        then: impl FnOnce(&PeriodTerms<'_, T, N>) -> Result<R, Error>,
    ) -> Result<(DriveOutput<T, N>, R), Error> {
        let period = Period {
            current: input.currents(),
            speed: input.speeds(),
            speed_reference: input.references().0,
            yaw_rate_reference: input.references().1,
            supply_voltage: input.supply_voltage(),
            yaw_rate: input.yaw_rate(),
        };
        let parts = self.robust_parts::<ROBUST>();
        let observed = self.observe(&period);
        let compared = self.compare(&parts, &observed);
        let corrected = self.correct::<ROBUST>(&parts, &period, &observed, &compared);
        let steered = self.steer(&parts, &period, &observed, &corrected);
        let sp = self.regulate(&period, &observed, &steered);
        if !finite_fast(self.check_value(
            &parts, &period, &observed, &compared, &corrected, &steered, &sp,
        )) {
            return Err(self.refusal(input));
        }
        let r = then(&PeriodTerms {
            observers: &observed.obs,
            speed: &period.speed,
            side_torque: observed.side_torque,
            side_speed: observed.speeds,
            torque: &corrected.torque,
            speed_loops: &sp,
        })?;
        let out = self.commit::<ROBUST>(&period, observed, compared, corrected, steered, &sp);
        Ok((out, r))
    }

    /// Observe: every wheel's rolling torque observer, and the sides' mean torques and speeds.
    #[inline(always)]
    fn observe(&self, period: &Period<T, N>) -> Observed<T, N> {
        // (plain loops here, not closures: the compiler keeps large closures out of line)
        let mut obs = [[ObserverOutput::default(); 2]; N];
        for ((o, observer), (i, w)) in obs
            .iter_mut()
            .zip(&self.observers)
            .zip(period.current.iter().zip(&period.speed))
        {
            *o = [
                observer[0].compute(i[0], w[0]),
                observer[1].compute(i[1], w[1]),
            ];
        }
        let side_torque = self.side_mean(|k, s| obs[k][s].torque);
        let speeds = self.side_mean(|k, s| period.speed[k][s]);
        Observed {
            obs,
            side_torque,
            speeds,
        }
    }

    /// Compare: the torques the sides are compared by, the raw side means (paper) or the
    /// residuals over the learned baselines (robust), with the side memory on several axles.
    #[inline(always)]
    fn compare(&self, parts: &RobustParts<'_, T>, observed: &Observed<T, N>) -> Compared<T, N> {
        let (obs, side_torque) = (&observed.obs, observed.side_torque);
        // the robust mode compares the residuals over the learned baselines
        #[allow(
            clippy::manual_map,
            reason = "Option::map's closure would be compiled out of line"
        )]
        let baseline = match parts.baseline {
            Some(b) => Some(b.compute(side_torque, observed.speeds)),
            None => None,
        };
        // several axles: the side memory, from the wheels of a side that disagree (see `side`)
        let side_step = match (&self.side_memory, &baseline) {
            (Some(m), Some(b)) => {
                let mut torque = [[T::zero(); 2]; N];
                for (t, o) in torque.iter_mut().zip(obs) {
                    *t = [o[0].torque, o[1].torque];
                }
                Some(m.compute(&torque, b.out.phase == BaselinePhase::Learning))
            }
            _ => None,
        };
        // (the filtered difference, inside the noise dead band nothing)
        let compared = match &baseline {
            // several axles with the side memory: the sides' excess whenever it is outside the
            // noise band, on the side the memory names (the filtered difference's until a
            // side has stood out): a turn's scrub moves the difference, not the excess
            Some(b) if N > 1 && side_step.is_some() => {
                let left = match side_step.as_ref().and_then(|s| s.side) {
                    Some(side) => side == Side::Left,
                    None => b.out.difference > T::zero(),
                };
                // both sides on loose ground, or the other side dragged: where the side the
                // memory does not hold stands out too (the side memory's weight w), its own
                // residual r_o, whichever its sign, is taken off the excess twice (see `side`)
                let toward = if left {
                    b.out.difference
                } else {
                    -b.out.difference
                };
                // (each halved first: the difference of two finite values may overflow)
                let half: T = c(0.5);
                let other_residual = b.out.sum * half - toward * half;
                let weight = side_step.as_ref().map_or(T::zero(), |s| s.both_weight);
                let excess = b.out.sum - c::<T>(2.0) * weight * other_residual.abs();
                if excess <= b.out.band {
                    (T::zero(), T::zero())
                } else if left {
                    (excess, T::zero())
                } else {
                    (T::zero(), excess)
                }
            }
            // several axles: the sides' excess, which a turn's scrub leaves alone (filtered
            // before the clamp at zero, which would turn the raw sum's noise into a bias)
            Some(b) if N > 1 && b.out.difference.abs() > b.out.band => {
                let excess = b.out.sum;
                let excess = if excess > T::zero() {
                    excess
                } else {
                    T::zero()
                };
                if b.out.difference > T::zero() {
                    (excess, T::zero())
                } else {
                    (T::zero(), excess)
                }
            }
            Some(b) if b.out.difference.abs() > b.out.band => (b.out.difference, T::zero()),
            Some(_) => (T::zero(), T::zero()),
            None => (side_torque[0], side_torque[1]),
        };
        Compared {
            baseline,
            side_step,
            compared,
        }
    }

    /// Correct: the calibration, the torque-difference law, the fault status (before the
    /// references in the robust mode) and, robust with a slip model, the correction from the
    /// traction model in place of the PD gain.
    #[inline(always)]
    fn correct<const ROBUST: bool>(
        &self,
        parts: &RobustParts<'_, T>,
        period: &Period<T, N>,
        observed: &Observed<T, N>,
        compared: &Compared<T, N>,
    ) -> Corrected<T, N> {
        let obs = &observed.obs;
        let (tl, tr) = compared.compared;
        // the torque difference measured on uniform ground (calibration) is not terrain
        let uncalibrated = tl - tr;
        let (tl, tr) = self.calibration.corrected(tl, tr);
        let mut torque = self.torque.compute(tl, tr);
        let learning =
            matches!(&compared.baseline, Some(b) if b.out.phase == BaselinePhase::Learning);
        // fault detection, per axle: the motors' electrical equation against the encoders,
        // and the plausibility of the estimates (the robust mode needs it before the
        // references)
        let mut samples = [FaultSample::default(); N];
        for (k, sample) in samples.iter_mut().enumerate() {
            *sample = FaultSample {
                current: period.current[k],
                speed: period.speed[k],
                torque: [obs[k][0].torque, obs[k][1].torque],
                voltage: self.last_voltage[k],
            };
        }
        let early: Option<[FaultStatus<T>; N]> = if ROBUST {
            Some(self.fault_status(&samples))
        } else {
            None
        };
        // the heading loop acts while the correction is on and no fault holds it back: the
        // robust mode switched off, or falling back, is plain speed control (a stuck or
        // count-dropping encoder would mislead the heading memory)
        let steer = early
            .as_ref()
            .is_some_and(|f| self.correction && !any_fallback(f));
        // the robust mode's correction: the slips the traction model estimates from the
        // torque difference (the heavier side on loose ground), for the heading memory and
        // for the speed difference that cancels them; only where the correction applies
        let mut slips = [T::zero(); 2];
        if let (Some(m), true) = (
            parts.slip,
            torque.active && early.as_ref().is_some_and(|f| self.applies(f, learning)),
        ) {
            slips = self.slip_correction(
                m,
                period.speed_reference,
                obs,
                compared.side_step.as_ref(),
                &mut torque,
            );
        }
        Corrected {
            uncalibrated,
            torque,
            learning,
            samples,
            early,
            steer,
            slips,
        }
    }

    /// The slip model's correction: the slips (left, right) it estimates from the torque
    /// difference, and the reductions that cancel their speed difference written into
    /// `torque`.
    #[inline(always)]
    fn slip_correction(
        &self,
        m: &SlipModel<T>,
        speed_reference: T,
        obs: &[[ObserverOutput<T>; 2]; N],
        side_step: Option<&SideStep<T, N>>,
        torque: &mut TorqueDiffOutput<T>,
    ) -> [T; 2] {
        // several axles: a heavier side whose wheels differ among themselves by more than
        // the sides differ (one wheel carries the excess, not all) is on mixed ground, and
        // its firm wheels set its slip; with the side memory the wheels' spread is that of
        // its filtered standouts (deviation plus offset), and the two models are blended
        // over spreads within ±MIXED_BLEND/2 of |ΔT| (a switch would flicker with the
        // torques' noise where the spread crosses |ΔT|, and each flip steps the references)
        let side = match torque.heavier {
            Some(Side::Left) => 0,
            _ => 1,
        };
        let spread = match side_step {
            Some(st) => spread(
                st.deviation
                    .iter()
                    .zip(&st.offset)
                    .map(|(e, o)| e[side] + o[side]),
            ),
            None => spread(obs.iter().map(|a| a[side].torque)),
        };
        let dt = torque.difference.abs();
        // (the width checked before the division: a subnormal |ΔT| can round it to 0)
        let width = c::<T>(MIXED_BLEND) * dt;
        let weight = if N == 1 {
            T::zero()
        } else if side_step.is_none() || width <= T::zero() {
            if spread > dt { T::one() } else { T::zero() }
        } else {
            clamp((spread - dt) / width + c(0.5), T::zero(), T::one())
        };
        let heavier_slope = match torque.heavier {
            Some(Side::Left) => self.traction_slope[0],
            _ => self.traction_slope[1],
        };
        let uniform = || match heavier_slope {
            Some(d) => m.slips_with_slope(torque.difference, d),
            None => m.slips(torque.difference),
        };
        let (heavy, light) = if weight >= T::one() {
            m.mixed_slips(torque.difference)
        } else if weight <= T::zero() {
            uniform()
        } else {
            let (mh, ml) = m.mixed_slips(torque.difference);
            let (uh, ul) = uniform();
            (uh + weight * (mh - uh), ul + weight * (ml - ul))
        };
        let slips = match torque.heavier {
            Some(Side::Left) => [heavy, light],
            _ => [light, heavy],
        };
        let speed = (speed_reference * self.motor_per_wheel).abs();
        let u = clamp(
            m.speed_difference_for((heavy, light), speed) * self.inv_split,
            T::zero(),
            self.params.torque.output_limit,
        );
        let (high, low) = (self.params.torque.k_high * u, self.params.torque.k_low * u);
        torque.output = u;
        (torque.left_reduction, torque.right_reduction) = match torque.heavier {
            Some(Side::Left) => (low, high),
            _ => (high, low),
        };
        slips
    }

    /// Steer: the path's side references (with the heading loop's yaw rate in the robust
    /// mode), the fault status, the reductions where the correction applies, and the heading
    /// loop's common scale at the voltage limit.
    #[inline(always)]
    fn steer(
        &self,
        parts: &RobustParts<'_, T>,
        period: &Period<T, N>,
        observed: &Observed<T, N>,
        corrected: &Corrected<T, N>,
    ) -> Steered<T, N> {
        let (speed_reference, yaw_rate_reference) =
            (period.speed_reference, period.yaw_rate_reference);
        let torque = &corrected.torque;
        // with a healthy gyro the heading loop acts under an encoder fault's fall-back too:
        // its heading is the gyro's, which the encoders do not mislead
        let gyro_holds = parts.heading.is_some()
            && self
                .gyro
                .as_ref()
                .is_some_and(|g| g.state().fault.is_none());
        let steer = corrected.steer || (self.correction && gyro_holds);
        let yaw_rate = match parts.heading {
            Some(h) if steer => yaw_rate_reference + h.yaw_rate(),
            _ => yaw_rate_reference,
        };
        let (base_l, base_r) =
            self.params
                .geometry
                .references_with(self.motor_per_wheel, speed_reference, yaw_rate);
        let faults = match corrected.early {
            Some(f) => f,
            None => self.fault_status(&corrected.samples),
        };
        let apply = self.applies(&faults, corrected.learning);
        let gyro = self.gyro_heading(parts, period, observed, corrected, &faults);

        let (ref_l, ref_r) = if apply {
            let k = if self.inv_reference_speed > T::zero() && parts.slip.is_none() {
                (speed_reference * self.motor_per_wheel).abs() * self.inv_reference_speed
            } else {
                T::one()
            };
            (
                reduce(base_l, k * torque.left_reduction),
                reduce(base_r, k * torque.right_reduction),
            )
        } else {
            (base_l, base_r)
        };
        // the heading loop: every reference scaled together at the voltage limit, and the
        // speed difference the correction commands left out of the encoder heading
        let (ref_l, ref_r, heading) = match parts.heading {
            Some(h) => {
                let s = if steer {
                    self.common_scale([ref_l, ref_r], &observed.obs, period.supply_voltage)
                } else {
                    T::one()
                };
                // with a slip model ψ̂ counts the estimated slip; without one it leaves out
                // the speed difference the correction commands
                let commanded = if parts.slip.is_some() {
                    T::zero()
                } else {
                    ((ref_r - base_r) - (ref_l - base_l)) * s
                };
                let out = h.compute(
                    yaw_rate_reference,
                    observed.speeds,
                    corrected.slips,
                    commanded,
                    s,
                    steer,
                    // after a fault latched, the gyro's heading while it takes back the
                    // faulty stretch; then the sensorless heading plus the last offset
                    gyro.and_then(|(g, _)| self.gyro_heading_used(&g)),
                );
                (ref_l * s, ref_r * s, Some((out, commanded)))
            }
            None => (ref_l, ref_r, None),
        };
        Steered {
            base: [base_l, base_r],
            references: [ref_l, ref_r],
            faults,
            apply,
            heading,
            gyro,
        }
    }

    /// The gyro heading's period (with a gyro and a heading loop): the contacts' yaw rate
    /// ω̂ = r/(2 n L)·(ω_R (1 − ŝ_R) − ω_L (1 − ŝ_L)) of the sides' mean speeds and the
    /// slip model's slips (0 without one, or where the correction does not apply) as its
    /// odometry (what fills the gyro's delay and coasts a missing sample), and
    /// r/(2 n L)·(ω_R (1 − ŝ_R) + ω_L (1 − ŝ_L)) its forward rate; `still` while both
    /// references are 0 (v* = 0 and ψ̇* = 0); `firm` while no correction acts and odometry
    /// can be trusted:
    /// no wheel's terrain estimate loose (its last verdict), the torque-difference law
    /// inactive (|ΔT| ≤ δ), both estimated slips at most [`FIRM_SLIP`], and no encoder fault
    /// on any axle (the law alone flickers inactive on a sand it crosses; the terrain
    /// verdict, with its dwell, does not).
    #[inline(always)]
    fn gyro_heading(
        &self,
        parts: &RobustParts<'_, T>,
        period: &Period<T, N>,
        observed: &Observed<T, N>,
        corrected: &Corrected<T, N>,
        faults: &[FaultStatus<T>; N],
    ) -> Option<(GyroOutput<T>, GyroState<T>)> {
        let g = match (parts.heading, &self.gyro) {
            (Some(_), Some(g)) => g,
            _ => return None,
        };
        let [ws_l, ws_r] = observed.speeds;
        let slip: T = c(FIRM_SLIP);
        let [s_l, s_r] = corrected.slips;
        let input = GyroInput {
            rate: period.yaw_rate,
            odometry_rate: self.yaw_per_speed * ((ws_r - ws_r * s_r) - (ws_l - ws_l * s_l)),
            forward_rate: self.yaw_per_speed * ((ws_r - ws_r * s_r) + (ws_l - ws_l * s_l)),
            still: period.speed_reference == T::zero() && period.yaw_rate_reference == T::zero(),
            // several axles: a skid-steer turns by scrubbing its wheels sideways, so the
            // encoders' yaw rate is not the body's, and odometry is never the reference
            firm: N == 1
                && self
                    .terrain
                    .iter()
                    .all(|a| a.iter().all(|t| t.surface() != Surface::Loose))
                && !corrected.torque.active
                && s_l.abs() <= slip
                && s_r.abs() <= slip
                && !any_fallback(faults),
        };
        Some(g.compute(&input))
    }

    /// The gyro's heading for the heading loop this period: while it is healthy, and after
    /// a fault latched until the gyro heading has taken back the faulty stretch (`gyro`:
    /// the period that takes the last of it back is the last one passed).
    #[inline(always)]
    fn gyro_heading_used(&self, g: &GyroOutput<T>) -> Option<T> {
        let handing_over = self
            .gyro
            .as_ref()
            .is_some_and(|h| h.state().fault.is_none() || h.state().takeback != T::zero());
        (!g.status.is_fault() || handing_over).then_some(g.heading)
    }

    /// Regulate: every wheel's speed loop toward its side's reference, its limits narrowed
    /// to a measured supply.
    #[inline(always)]
    fn regulate(
        &self,
        period: &Period<T, N>,
        observed: &Observed<T, N>,
        steered: &Steered<T, N>,
    ) -> [[SpeedOutput<T>; 2]; N] {
        let references = steered.references;
        let mut sp = [[SpeedOutput::default(); 2]; N];
        let vs = period.supply_voltage;
        for (k, axle) in sp.iter_mut().enumerate() {
            for (s, out) in axle.iter_mut().enumerate() {
                let pi = &self.speed[k][s];
                let (r, w, t) = (references[s], period.speed[k][s], observed.obs[k][s].torque);
                *out = match vs {
                    Some(vs) => {
                        let (lo, hi) = supply_limits(pi, vs);
                        pi.compute_within(r, w, t, lo, hi)
                    }
                    None => pi.compute(r, w, t),
                };
            }
        }
        sp
    }

    /// Check: one test for the whole period. Every input reaches one of these terms
    /// (currents and speeds through the torques, the references through the base speeds),
    /// and every state to commit is finite when they are. A sum that overflows refuses too.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn check_value(
        &self,
        parts: &RobustParts<'_, T>,
        period: &Period<T, N>,
        observed: &Observed<T, N>,
        compared: &Compared<T, N>,
        corrected: &Corrected<T, N>,
        steered: &Steered<T, N>,
        sp: &[[SpeedOutput<T>; 2]; N],
    ) -> T {
        let (obs, faults, torque) = (&observed.obs, &steered.faults, &corrected.torque);
        let [base_l, base_r] = steered.base;
        let mut wheel_terms = T::zero();
        for k in 0..N {
            wheel_terms += (obs[k][0].torque + obs[k][1].torque)
                + ((sp[k][0].error + sp[k][0].feedforward)
                    + (sp[k][1].error + sp[k][1].feedforward))
                + (faults[k].residual[0] + faults[k].residual[1]);
        }
        wheel_terms
            + ((torque.derivative + torque.proportional) + (base_l + base_r))
            + period.supply_voltage.unwrap_or(T::zero())
            + match (&compared.baseline, parts.baseline) {
                (Some(e), Some(b)) => b.check_value(e),
                _ => T::zero(),
            }
            + steered
                .heading
                .map_or(T::zero(), |(h, _)| heading::check_value(&h))
            + period.yaw_rate.unwrap_or(T::zero())
            + steered.gyro.map_or(T::zero(), |(g, _)| {
                (g.heading + g.bias) + g.filtered_residual
            })
    }

    /// Commit: every part's state from the period's results (after the check passed), then
    /// the terrain estimators, and the period's output.
    #[inline(always)]
    fn commit<const ROBUST: bool>(
        &mut self,
        period: &Period<T, N>,
        observed: Observed<T, N>,
        compared: Compared<T, N>,
        corrected: Corrected<T, N>,
        steered: Steered<T, N>,
        sp: &[[SpeedOutput<T>; 2]; N],
    ) -> DriveOutput<T, N> {
        let (obs, faults) = (&observed.obs, &steered.faults);
        for k in 0..N {
            for s in 0..2 {
                self.observers[k][s].commit(&obs[k][s]);
                self.speed[k][s].commit(&sp[k][s]);
            }
            self.faults[k].commit(&faults[k]);
            self.last_voltage[k] = [sp[k][0].voltage, sp[k][1].voltage];
        }
        self.torque.commit(&corrected.torque);
        let calibration = self.calibration.compute(&corrected.uncalibrated);
        self.calibration.commit(&calibration);
        if ROBUST {
            if let (Some(b), Some(e)) = (&mut self.baseline, &compared.baseline) {
                b.commit(e);
            }
            if let (Some(h), Some((out, commanded))) = (&mut self.heading, &steered.heading) {
                h.commit(*commanded, out);
            }
            if let (Some(g), Some((_, state))) = (&mut self.gyro, &steered.gyro) {
                g.commit(*state);
            }
            if let (Some(m), Some(step)) = (&mut self.side_memory, &compared.side_step) {
                m.commit(step);
            }
        }
        let (base, references) = (steered.base, steered.references);
        let mut wheels = [[WheelOutput::default(); 2]; N];
        let mut standout = [[T::zero(); 2]; N];
        for k in 0..N {
            for s in 0..2 {
                wheels[k][s] = WheelOutput {
                    base_reference: base[s],
                    reference: references[s],
                    observer: obs[k][s],
                    terrain: self.terrain[k][s].update(obs[k][s].torque, period.speed[k][s]),
                    speed: sp[k][s],
                };
                standout[k][s] = obs[k][s].torque - observed.side_torque[s];
            }
        }
        DriveOutput {
            wheels,
            side_torque: observed.side_torque,
            standout,
            torque: corrected.torque,
            correction_enabled: steered.apply,
            faults: steered.faults,
            baseline: compared.baseline.map(|b| b.out),
            heading: steered.heading.map(|(h, _)| h),
            gyro: steered.gyro.map(|(g, _)| g),
            side: compared.side_step,
        }
    }

    /// The factor (≤ 1) every reference is scaled by so that no wheel needs more than the
    /// heading loop's voltage margin of its limit: the voltage a wheel needs is predicted
    /// from its nominal motor, V ≈ Kv_n ω_ref + (R_n/Kt_n) T̂ (see [`heading`]).
    #[inline(always)]
    fn common_scale(
        &self,
        reference: [T; 2],
        obs: &[[ObserverOutput<T>; 2]; N],
        supply_voltage: Option<T>,
    ) -> T {
        let margin = self.params.heading.map_or(T::one(), |h| h.voltage_margin);
        let mut scale = T::one();
        for ((pis, emfs), obs) in self.speed.iter().zip(&self.back_emf).zip(obs) {
            for s in 0..2 {
                let sp = pis[s].params();
                let limit = match supply_voltage {
                    Some(vs) => clamp(vs, T::zero(), sp.voltage_max),
                    None => sp.voltage_max,
                } * margin;
                let need = (emfs[s] * reference[s] + sp.feedforward * obs[s].torque).abs();
                if need > limit && need * scale > limit {
                    scale = limit / need;
                }
            }
        }
        scale
    }

    /// Names the first non-finite input, or the quantity that overflowed.
    #[cold]
    fn refusal<I: PeriodInput<T, N>>(&self, input: &I) -> Error {
        let names = if N == 1 { &NAMES[..1] } else { &NAMES[1..] };
        let (current, speed) = (input.currents(), input.speeds());
        let wheel =
            |quantity: usize| (0..N).flat_map(move |k| (0..2).map(move |s| (k, s, quantity)));
        let first_wheel = wheel(0).chain(wheel(1)).find(|&(k, s, q)| {
            let x = if q == 0 { current[k][s] } else { speed[k][s] };
            !x.is_finite()
        });
        if let Some((k, s, q)) = first_wheel {
            return Error::NonFinite {
                name: names[k][q][s],
            };
        }
        let (speed_reference, yaw_rate_reference) = input.references();
        let named = [
            (speed_reference, "speed_reference"),
            (yaw_rate_reference, "yaw_rate_reference"),
            (
                input.supply_voltage().unwrap_or(T::zero()),
                "supply_voltage",
            ),
            (input.yaw_rate().unwrap_or(T::zero()), "yaw_rate"),
        ];
        named
            .iter()
            .find(|(x, _)| !x.is_finite())
            .map_or(Error::NonFinite { name: "state" }, |&(_, name)| {
                Error::NonFinite { name }
            })
    }

    /// Starts measuring the torque difference on uniform ground (see
    /// [`calibration`]): until
    /// [`finish_calibration`](Self::finish_calibration) the correction is withheld (plain
    /// speed control) and ΔT = T̂_L − T̂_R is averaged (the sides' means on several axles; in
    /// the robust mode on several axles the signed excess ±S the comparison uses, see the
    /// [module docs](self)). Drive straight at the speed you will use, on one surface, after
    /// the observers have settled (5/G).
    pub fn start_calibration(&mut self) {
        self.calibration.start();
    }

    /// Ends a calibration: from now on the averaged ΔT is removed (half from each side's
    /// estimate) before the torque-difference controller. Returns that offset, N·m.
    ///
    /// # Errors
    /// [`Error::OutOfRange`] naming `"calibration"` if it was not started or saw no sample;
    /// the offset is then unchanged.
    pub fn finish_calibration(&mut self) -> Result<T, Error> {
        self.calibration.finish()
    }

    /// The torque-difference offset removed before the controller, N·m.
    pub fn difference_offset(&self) -> T {
        self.calibration.offset()
    }

    /// Sets the torque-difference offset (e.g. a stored calibration), N·m.
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"difference_offset"`.
    pub fn set_difference_offset(&mut self, offset: T) -> Result<(), Error> {
        self.calibration.set_offset(offset)
    }

    /// Switches the torque-difference correction on or off (bumpless: every part keeps
    /// running either way).
    pub fn set_correction(&mut self, enabled: bool) {
        self.correction = enabled;
    }

    /// Whether the correction is on.
    pub fn correction(&self) -> bool {
        self.correction
    }

    /// The measured traction slope D = μ'(s)(1 − s) of side `side`'s wheel (from a
    /// [`SlopeEstimator`](crate::drive::slope::SlopeEstimator)), or `None` (the default): while
    /// it is set and that side is the heavier, the robust mode's slip model reads the heavier
    /// wheel's slip from it instead of its loose curve's c2
    /// ([`SlipModel::slips_with_slope`]); on mixed ground (several axles) it is not used.
    /// Without a slip model it changes nothing. [`reset`](Self::reset) keeps it.
    ///
    /// ```
    /// # #[cfg(feature = "sim")] {
    /// # use terrain_observer::sim::ground::slip_params;
    /// use terrain_observer::{DriveController, DriveParams, Error, Side};
    /// let mut drive = DriveController::<f64>::new(DriveParams::platform().robust(slip_params()))?;
    /// drive.set_traction_slope(Side::Left, Some(1.06))?;
    /// assert_eq!(drive.traction_slope(Side::Left), Some(1.06));
    /// assert_eq!(
    ///     drive.set_traction_slope(Side::Right, Some(0.0)),
    ///     Err(Error::NonPositive { name: "traction_slope" })
    /// );
    /// # }
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming `"traction_slope"`; nothing
    /// changes then.
    pub fn set_traction_slope(&mut self, side: Side, slope: Option<T>) -> Result<(), Error> {
        if let Some(d) = slope {
            crate::error::positive(d, "traction_slope")?;
        }
        self.traction_slope[side.index()] = slope;
        Ok(())
    }

    /// The traction slope set for side `side`'s wheel
    /// ([`set_traction_slope`](Self::set_traction_slope)).
    pub fn traction_slope(&self, side: Side) -> Option<T> {
        self.traction_slope[side.index()]
    }

    /// Tells the controller the voltages every motor really received over the last period,
    /// V, `[axle][side]` (see [`set_applied_voltages`](DriveController::set_applied_voltages)).
    ///
    /// ```
    /// use terrain_observer::{DriveController, DriveParams};
    /// let mut drive = DriveController::<f64, 2>::new(DriveParams::platform())?;
    /// drive.set_applied_voltages([[3.0, 2.5], [3.1, 2.4]])?;
    /// assert_eq!(drive.state().axles[1].last_voltage, [3.1, 2.4]);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"left_voltage"` or `"right_voltage"` (two wheels), or
    /// `"left_voltage_k"` / `"right_voltage_k"` for axle k; nothing changes then.
    pub fn set_applied_voltages(&mut self, voltages: [[T; 2]; N]) -> Result<(), Error> {
        let names = if N == 1 { &NAMES[..1] } else { &NAMES[1..] };
        for (axle, name) in voltages.iter().zip(names) {
            finite(axle[0], name[2][0])?;
            finite(axle[1], name[2][1])?;
        }
        self.last_voltage = voltages;
        Ok(())
    }

    /// Every part back to its initial state (the correction setting and the calibration are
    /// kept).
    pub fn reset(&mut self) {
        for k in 0..N {
            self.observers[k]
                .iter_mut()
                .for_each(RollingTorqueObserver::reset);
            self.terrain[k].iter_mut().for_each(TerrainEstimator::reset);
            self.speed[k].iter_mut().for_each(SpeedController::reset);
            self.faults[k].reset();
        }
        self.torque.reset();
        self.last_voltage = [[T::zero(); 2]; N];
        if let Some(b) = &mut self.baseline {
            b.reset();
        }
        if let Some(h) = &mut self.heading {
            h.reset();
        }
        if let Some(g) = &mut self.gyro {
            g.reset();
        }
        if let Some(m) = &mut self.side_memory {
            m.reset();
        }
    }

    /// The running state of every part, per axle.
    ///
    /// ```
    /// use terrain_observer::{DriveController, DriveParams, DriveInput};
    /// let mut drive = DriveController::<f64, 2>::new(DriveParams::platform())?;
    /// drive.step(&DriveInput { speed_reference: 0.2, ..Default::default() })?;
    /// // every wheel 40 rad/s short: Ki·Ts·e = 3 · 1e-3 · 40 V in each integrator
    /// let s = drive.state();
    /// approx::assert_relative_eq!(s.axles[1].speed[1].integral, 0.12, max_relative = 1e-12);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn state(&self) -> DriveState<T, N> {
        DriveState {
            axles: from_fn(|k| AxleState {
                observers: [self.observers[k][0].state(), self.observers[k][1].state()],
                terrain: [self.terrain[k][0].state(), self.terrain[k][1].state()],
                speed: [self.speed[k][0].state(), self.speed[k][1].state()],
                faults: self.faults[k].state(),
                last_voltage: self.last_voltage[k],
            }),
            torque: self.torque.state(),
            calibration: self.calibration.state(),
            correction: self.correction,
            baseline: self.baseline.as_ref().map(BaselineLearner::state),
            heading: self.heading.as_ref().map(HeadingHold::state),
            gyro: self.gyro.as_ref().map(|g| *g.state()),
        }
    }

    /// The settings.
    pub fn params(&self) -> &DriveParams<T> {
        &self.params
    }
}

/// The input names of a refusal, `[axle][current, speed, voltage][side]`: the two-wheel
/// drive's first, then those of a drive with several axles.
const NAMES: [[[&str; 2]; 3]; MAX_AXLES + 1] = [
    [
        ["left_current", "right_current"],
        ["left_speed", "right_speed"],
        ["left_voltage", "right_voltage"],
    ],
    [
        ["left_current_0", "right_current_0"],
        ["left_speed_0", "right_speed_0"],
        ["left_voltage_0", "right_voltage_0"],
    ],
    [
        ["left_current_1", "right_current_1"],
        ["left_speed_1", "right_speed_1"],
        ["left_voltage_1", "right_voltage_1"],
    ],
    [
        ["left_current_2", "right_current_2"],
        ["left_speed_2", "right_speed_2"],
        ["left_voltage_2", "right_voltage_2"],
    ],
    [
        ["left_current_3", "right_current_3"],
        ["left_speed_3", "right_speed_3"],
        ["left_voltage_3", "right_voltage_3"],
    ],
];

/// Whether any axle falls back to plain speed control.
#[inline(always)]
fn any_fallback<T, const N: usize>(faults: &[FaultStatus<T>; N]) -> bool {
    faults.iter().any(|x| x.fallback)
}

/// The robust mode's parts a period uses (all `None` on the paper's path).
struct RobustParts<'a, T> {
    baseline: Option<&'a BaselineLearner<T>>,
    heading: Option<&'a HeadingHold<T>>,
    slip: Option<&'a SlipModel<T>>,
}

/// A period's inputs, `[axle][side]` where per wheel.
struct Period<T, const N: usize> {
    current: [[T; 2]; N],
    speed: [[T; 2]; N],
    speed_reference: T,
    yaw_rate_reference: T,
    supply_voltage: Option<T>,
    yaw_rate: Option<T>,
}

/// The observe stage's result.
struct Observed<T, const N: usize> {
    /// every wheel's observer terms
    obs: [[ObserverOutput<T>; 2]; N],
    /// the sides' mean torque estimates (left, right), N·m
    side_torque: [T; 2],
    /// the sides' mean speeds (left, right), rad/s
    speeds: [T; 2],
}

/// The compare stage's result.
struct Compared<T, const N: usize> {
    /// the baselines' period (robust mode)
    baseline: Option<BaselineEval<T>>,
    /// the side memory's period (robust mode, several axles)
    side_step: Option<SideStep<T, N>>,
    /// the torques the sides are compared by (left, right), N·m, before the calibration
    compared: (T, T),
}

/// The correct stage's result.
struct Corrected<T, const N: usize> {
    /// the compared difference before the calibration's offset
    uncalibrated: T,
    /// the torque-difference law's terms (the slip model's reductions in them, robust)
    torque: TorqueDiffOutput<T>,
    /// the baselines are learning
    learning: bool,
    /// the fault detection's samples, per axle
    samples: [FaultSample<T>; N],
    /// the fault status, computed here in the robust mode
    early: Option<[FaultStatus<T>; N]>,
    /// the heading loop acts
    steer: bool,
    /// the slip model's slips (left, right)
    slips: [T; 2],
}

/// The steer stage's result.
struct Steered<T, const N: usize> {
    /// the path's side references (left, right), motor rad/s
    base: [T; 2],
    /// the references the speed loops follow (left, right), motor rad/s
    references: [T; 2],
    /// the fault status, per axle
    faults: [FaultStatus<T>; N],
    /// the reductions were applied
    apply: bool,
    /// the heading loop's period and the speed difference the correction commanded
    heading: Option<(HeadingOutput<T>, T)>,
    /// the gyro heading's period and the state to commit
    gyro: Option<(GyroOutput<T>, GyroState<T>)>,
}

/// Builds one part per wheel from its motor, `[axle][side]` (N ≥ 1).
fn each_wheel<T: Real, U: Copy, const N: usize>(
    motors: &[[MotorParams<T>; 2]; N],
    f: impl Fn(&MotorParams<T>) -> Result<U, Error>,
) -> Result<[[U; 2]; N], Error> {
    let first = f(&motors[0][0])?;
    let mut out = [[first; 2]; N];
    for (slot, axle) in out.iter_mut().zip(motors) {
        *slot = [f(&axle[0])?, f(&axle[1])?];
    }
    Ok(out)
}

/// The largest value less the smallest (0 for none).
#[inline(always)]
fn spread<T: Real>(mut values: impl Iterator<Item = T>) -> T {
    let Some(first) = values.next() else {
        return T::zero();
    };
    let (lo, hi) = values.fold((first, first), |(lo, hi), t| {
        (if t < lo { t } else { lo }, if t > hi { t } else { hi })
    });
    hi - lo
}

/// A speed loop's voltage limits narrowed to a measured supply ±`supply` (V); a supply at or
/// below 0 V leaves no voltage (both limits 0 where the loop's own range holds 0).
#[inline(always)]
fn supply_limits<T: Real>(pi: &SpeedController<T>, supply: T) -> (T, T) {
    let sp = pi.params();
    let supply = if supply > T::zero() {
        supply
    } else {
        T::zero()
    };
    (
        clamp(-supply, sp.voltage_min, sp.voltage_max),
        clamp(supply, sp.voltage_min, sp.voltage_max),
    )
}

/// `ω* − sgn(ω*)·min(Δω, |ω*|)`: slows toward zero, never reverses.
#[inline(always)]
fn reduce<T: Real>(base: T, reduction: T) -> T {
    let a = base.abs();
    let r = if reduction < a { reduction } else { a };
    if base >= T::zero() {
        base - r
    } else {
        base + r
    }
}

#[cfg(test)]
mod tests {
    /// The two-wheel drive stepped with the input and output in named fields.
    trait StepTwoWheels {
        fn step2(&mut self, input: &TwoWheelInput<f64>) -> Result<TwoWheelOutput<f64>, Error>;
    }

    impl StepTwoWheels for DriveController<f64> {
        fn step2(&mut self, input: &TwoWheelInput<f64>) -> Result<TwoWheelOutput<f64>, Error> {
            self.step(&input.into()).map(TwoWheelOutput::from)
        }
    }

    use super::*;
    use crate::discretise::Discretisation;
    use crate::friction::smooth_sign;
    use crate::motor::{Motor, MotorParams};

    fn input(il: f64, ir: f64) -> TwoWheelInput<f64> {
        TwoWheelInput {
            speed_reference: 0.2,
            yaw_rate_reference: 0.0,
            left_current: il,
            right_current: ir,
            left_speed: 40.0,
            right_speed: 40.0,
            supply_voltage: None,
            yaw_rate: None,
        }
    }

    /// Currents that give both wheels the same rolling torque `t` at 40 rad/s.
    fn equal_torque_input(t: f64) -> TwoWheelInput<f64> {
        let cur = |m: MotorParams<f64>| {
            (t + m.viscous_friction * 40.0 + m.coulomb_friction * smooth_sign(40.0, 0.5))
                / m.torque_constant
        };
        input(
            cur(MotorParams::platform_motor_1()),
            cur(MotorParams::platform_motor_2()),
        )
    }

    /// Currents that give the wheels the rolling torques `tl` and `tr` at 40 rad/s.
    fn torque_input(tl: f64, tr: f64) -> TwoWheelInput<f64> {
        let cur = |m: MotorParams<f64>, t: f64| {
            (t + m.viscous_friction * 40.0 + m.coulomb_friction * smooth_sign(40.0, 0.5))
                / m.torque_constant
        };
        input(
            cur(MotorParams::platform_motor_1(), tl),
            cur(MotorParams::platform_motor_2(), tr),
        )
    }

    #[test]
    fn a_measured_supply_at_or_below_zero_volts_leaves_no_voltage() {
        let d = DriveController::new(DriveParams::<f64>::platform()).unwrap();
        // at rest, asked for 0.2 m/s
        let at_rest = TwoWheelInput {
            left_speed: 0.0,
            right_speed: 0.0,
            ..input(0.0, 0.0)
        };
        let (vl, vr) = d.clone().step2(&at_rest).unwrap().voltages();
        assert!(vl > 1.0 && vr > 1.0, "{vl} {vr}");
        for supply in [0.0, -3.0] {
            let i = TwoWheelInput {
                supply_voltage: Some(supply),
                ..at_rest
            };
            let (vl, vr) = d.clone().step2(&i).unwrap().voltages();
            assert_eq!((vl, vr), (0.0, 0.0), "supply {supply} V");
        }
    }

    #[test]
    fn a_measured_traction_slope_sets_the_heavier_wheels_slip_and_the_lighter_ones_changes_nothing()
    {
        let mut p = DriveParams::<f64>::platform().robust(crate::drive::slip::sand_and_cement());
        // synthetic samples do not obey the motors' electrical equation
        p.fault.speed_residual_limit = None;
        p.fault.torque_limit = None;
        let mut plain = DriveController::new(p).unwrap();
        let (mut steep, mut other) = (plain, plain);
        steep.set_traction_slope(Side::Left, Some(2.0)).unwrap();
        other.set_traction_slope(Side::Right, Some(2.0)).unwrap();
        assert_eq!(steep.traction_slope(Side::Left), Some(2.0));
        assert_eq!(steep.traction_slope(Side::Right), None);
        // 1.5 s of equal torques (the baseline learns), then 20 mN·m more on the left
        let (mut a, mut b) = (None, None);
        for k in 0..2500 {
            let i = if k < 1500 {
                torque_input(0.01, 0.01)
            } else {
                torque_input(0.03, 0.01)
            };
            let (x, y, z) = (plain.step2(&i), steep.step2(&i), other.step2(&i));
            assert_eq!(x, z, "sample {k}");
            (a, b) = (Some(x.unwrap()), Some(y.unwrap()));
        }
        let (a, b) = (a.unwrap(), b.unwrap());
        assert!(a.torque.active && a.torque.heavier == Some(Side::Left));
        // f_heavy ≈ 0.32: the loose curve (c2 = 4) asks for about 21 % slip, the slope
        // D = 2 for about 9 %, so a smaller speed difference
        assert!(b.torque.output > 0.0, "{}", b.torque.output);
        assert!(
            b.torque.output < 0.6 * a.torque.output,
            "{} {}",
            b.torque.output,
            a.torque.output
        );
        let mut bad = plain;
        assert_eq!(
            bad.set_traction_slope(Side::Left, Some(f64::NAN)),
            Err(Error::NonFinite {
                name: "traction_slope"
            })
        );
        assert_eq!(bad, plain);
    }

    #[test]
    fn equal_torques_pass_the_reference_through() {
        let mut d = DriveController::new(DriveParams::platform()).unwrap();
        for k in 0..4000 {
            let out = d.step2(&equal_torque_input(0.01)).unwrap();
            if k >= 2500 {
                // the observers' start-up transient from a zero estimate is over
                approx::assert_relative_eq!(out.left.observer.torque, 0.01, max_relative = 1e-9);
                assert!(!out.torque.active);
                assert_eq!((out.left.reference, out.right.reference), (40.0, 40.0));
            }
        }
    }

    #[test]
    fn with_the_correction_off_references_never_change() {
        let mut d = DriveController::new(DriveParams::platform()).unwrap();
        d.set_correction(false);
        for k in 0..2000 {
            let il = if k > 500 { 1.0 } else { 0.2 };
            let out = d.step2(&input(il, 0.2)).unwrap();
            assert_eq!(out.left.reference, out.left.base_reference);
            assert_eq!(out.right.reference, out.right.base_reference);
            if k > 1500 {
                assert!(out.torque.active, "the torque controller still runs");
            }
        }
    }

    #[test]
    fn a_heavier_left_wheel_slows_the_right_wheel_more() {
        // synthetic samples do not obey the motor's electrical equation: no fault checks
        let mut p = DriveParams::platform();
        p.fault.speed_residual_limit = None;
        p.fault.torque_limit = None;
        let mut d = DriveController::new(p).unwrap();
        let mut out = d.step2(&input(0.2, 0.2)).unwrap();
        for _ in 0..500 {
            out = d.step2(&input(0.6, 0.2)).unwrap();
        }
        assert!(out.torque.active);
        assert!(out.right.reference < out.left.reference);
        assert!(out.left.reference < out.left.base_reference);
    }

    /// Two motors in closed loop (the plant: `Motor` with a small load), then the left
    /// encoder sticks at 0 rad/s: the residual grows past r_max, the correction is withheld,
    /// and it stays withheld for the hold time after the encoder recovers.
    #[test]
    fn a_stuck_encoder_is_detected_and_falls_back_to_speed_control() {
        let p = DriveParams::<f64>::platform();
        let mut d = DriveController::new(p).unwrap();
        let mut motors = [
            Motor::new(
                MotorParams::platform_motor_1(),
                1e-3,
                Discretisation::ZeroOrderHold,
            )
            .unwrap(),
            Motor::new(
                MotorParams::platform_motor_2(),
                1e-3,
                Discretisation::ZeroOrderHold,
            )
            .unwrap(),
        ];
        let mut run = |d: &mut DriveController<f64>, stuck: bool| {
            let (l, r) = (motors[0].state(), motors[1].state());
            let input = TwoWheelInput {
                speed_reference: 0.2,
                yaw_rate_reference: 0.0,
                left_current: l.current,
                right_current: r.current,
                left_speed: if stuck { 0.0 } else { l.speed },
                right_speed: r.speed,
                supply_voltage: Some(12.0),
                yaw_rate: None,
            };
            let out = d.step2(&input).unwrap();
            let (vl, vr) = out.voltages();
            motors[0].step(vl, 0.03).unwrap();
            motors[1].step(vr, 0.03).unwrap();
            out
        };
        for k in 0..3000 {
            let out = run(&mut d, false);
            if k >= 1500 {
                assert!(!out.faults.fallback, "{k}: {:?}", out.faults);
            }
        }
        let mut detected = None;
        for k in 0..300 {
            let out = run(&mut d, true);
            if out.faults.inconsistent[0] && detected.is_none() {
                detected = Some(k);
            }
        }
        let k = detected.expect("stuck encoder not detected");
        assert!(k < 100, "detected after {k} ms");
        let mut released = None;
        for k in 0..3000 {
            let out = run(&mut d, false);
            if !out.faults.fallback && released.is_none() {
                released = Some(k);
            }
        }
        // the residual decays (τ = 0.2 s) and then the 0.5 s hold runs out
        let k = released.expect("never released");
        assert!((500..2500).contains(&k), "released after {k} ms");
    }

    #[test]
    fn an_implausible_torque_withholds_the_correction() {
        let mut p = DriveParams::<f64>::platform();
        p.fault.speed_residual_limit = None;
        let mut d = DriveController::new(p).unwrap();
        let mut out = d.step2(&input(0.2, 0.2)).unwrap();
        for _ in 0..2000 {
            // 3 A at standstill-free 40 rad/s: 0.36 N·m, beyond what any ground can push
            out = d.step2(&input(3.0, 0.2)).unwrap();
        }
        assert!(out.faults.implausible[0]);
        assert!(out.faults.fallback && !out.correction_enabled);
        assert_eq!(out.left.reference, out.left.base_reference);
    }

    #[test]
    fn calibration_removes_a_constant_torque_difference() {
        let mut p = DriveParams::<f64>::platform();
        p.fault.speed_residual_limit = None;
        p.fault.torque_limit = None;
        let mut d = DriveController::new(p).unwrap();
        assert!(d.finish_calibration().is_err());
        // a left wheel that reads 10 mN·m high on uniform ground
        let biased = equal_torque_input(0.01);
        let biased = TwoWheelInput {
            left_current: biased.left_current + 0.01 / 0.1196,
            ..biased
        };
        for _ in 0..3000 {
            d.step2(&biased).unwrap();
        }
        d.start_calibration();
        for _ in 0..500 {
            let out = d.step2(&biased).unwrap();
            assert!(!out.correction_enabled);
        }
        let offset = d.finish_calibration().unwrap();
        approx::assert_relative_eq!(offset, 0.01, max_relative = 1e-6);
        let out = d.step2(&biased).unwrap();
        assert!(out.correction_enabled && !out.torque.active);
        assert_eq!(out.right.reference, out.right.base_reference);
    }

    #[test]
    fn a_reduction_never_reverses_a_wheel() {
        assert_eq!(reduce(10.0, 25.0), 0.0);
        assert_eq!(reduce(-10.0, 4.0), -6.0);
        assert_eq!(reduce(-10.0, 40.0), 0.0);
    }

    #[test]
    fn a_bad_sample_changes_nothing_and_names_the_input() {
        let mut d = DriveController::new(DriveParams::platform()).unwrap();
        d.step2(&input(0.3, 0.3)).unwrap();
        let before = d;
        let mut bad = input(0.3, 0.3);
        bad.right_current = f64::NAN;
        assert_eq!(
            d.step2(&bad),
            Err(Error::NonFinite {
                name: "right_current"
            })
        );
        let mut bad = input(0.3, 0.3);
        bad.left_speed = f64::INFINITY;
        assert_eq!(d.step2(&bad), Err(Error::NonFinite { name: "left_speed" }));
        let mut bad = input(0.3, 0.3);
        bad.yaw_rate_reference = f64::NAN;
        assert_eq!(
            d.step2(&bad),
            Err(Error::NonFinite {
                name: "yaw_rate_reference"
            })
        );
        assert_eq!(d, before);
    }

    #[test]
    fn the_one_sample_time_reaches_every_part() {
        // forward Euler is stable for G·Ts < 2: 1500 rad/s at 1 ms, not at 2 ms
        let mut p = DriveParams::<f64>::platform();
        p.observer.method = Discretisation::ForwardEuler;
        p.observer.cutoff = 1500.0;
        assert!(DriveController::<f64>::new(p).is_ok());
        p.sample_time = 2e-3;
        assert_eq!(
            DriveController::<f64>::new(p),
            Err(Error::Unstable {
                method: "forward Euler"
            })
        );
    }

    #[test]
    fn state_shows_every_part_and_reset_clears_it() {
        let mut d = DriveController::new(DriveParams::platform()).unwrap();
        let fresh = d.state();
        let slow = TwoWheelInput {
            left_speed: 30.0,
            ..input(0.3, 0.25)
        };
        for _ in 0..50 {
            d.step2(&slow).unwrap();
        }
        let s = d.state();
        assert!(s.axles[0].speed[0].integral > 0.0);
        assert!(s.axles[0].observers[1].output != 0.0);
        assert_ne!(s.axles[0].last_voltage, [0.0; 2]);
        d.reset();
        assert_eq!(d.state(), fresh);
    }

    /// The same input on every axle of an N-axle drive as on the two-wheel drive.
    fn on_every_axle<const N: usize>(input: &TwoWheelInput<f64>) -> DriveInput<f64, N> {
        let one = DriveInput::<f64, 1>::from(input);
        DriveInput {
            current: [one.current[0]; N],
            speed: [one.speed[0]; N],
            ..DriveInput::default()
        }
        .with_references(input)
    }

    impl<const N: usize> DriveInput<f64, N> {
        fn with_references(self, input: &TwoWheelInput<f64>) -> Self {
            Self {
                speed_reference: input.speed_reference,
                yaw_rate_reference: input.yaw_rate_reference,
                supply_voltage: input.supply_voltage,
                ..self
            }
        }
    }

    /// Equal axles: every axle's wheels do exactly what the two-wheel drive's do in the
    /// paper's mode (the means of two and four equal values are exact; the robust mode
    /// compares several axles' sides by their excess instead, see the module docs).
    fn equal_axles_match_the_two_wheel_drive<const N: usize>(params: DriveParams<f64>) {
        let mut two = DriveController::new(params).unwrap();
        let mut many = DriveController::<f64, N>::new(params).unwrap();
        for k in 0..3000 {
            let il = if k > 1000 { 0.6 } else { 0.25 };
            let input = TwoWheelInput {
                speed_reference: 0.2,
                supply_voltage: Some(12.0),
                ..input(il, 0.2)
            };
            let a = two.step2(&input).unwrap();
            let b = many.step(&on_every_axle::<N>(&input)).unwrap();
            for axle in &b.wheels {
                assert_eq!((axle[0], axle[1]), (a.left, a.right), "period {k}");
            }
            assert_eq!(b.torque, a.torque);
            assert_eq!(b.correction_enabled, a.correction_enabled);
            assert_eq!(b.heading, a.heading);
            assert!(b.standout.iter().flatten().all(|&x| x == 0.0));
            assert_eq!(b.weakest_wheel(0.0), None);
        }
    }

    #[test]
    fn a_four_and_an_eight_wheel_drive_with_equal_axles_act_as_the_two_wheel_one() {
        let mut p = DriveParams::<f64>::platform();
        p.fault.speed_residual_limit = None;
        p.fault.torque_limit = None;
        equal_axles_match_the_two_wheel_drive::<2>(p);
        equal_axles_match_the_two_wheel_drive::<4>(p);
    }

    #[test]
    fn one_heavy_wheel_stands_out_of_its_side_and_moves_the_side_by_its_share() {
        let mut p = DriveParams::<f64>::platform();
        p.fault.speed_residual_limit = None;
        p.fault.torque_limit = None;
        let mut d = DriveController::<f64, 3>::new(p).unwrap();
        let mut input = on_every_axle::<3>(&input(0.2, 0.2));
        // the middle-left wheel draws 0.3 A more: 0.3 · Kt more reaction torque
        input.current[1][0] += 0.3;
        let mut out = d.step(&input).unwrap();
        for _ in 0..3000 {
            out = d.step(&input).unwrap();
        }
        let kt = MotorParams::<f64>::platform_motor_1().torque_constant;
        let excess = out.wheels[1][0].observer.torque - out.wheels[0][0].observer.torque;
        approx::assert_relative_eq!(excess, 0.3 * kt, max_relative = 1e-9);
        // a third of it moves the left side's mean, two thirds stand out of it
        approx::assert_relative_eq!(
            out.side_torque[0] - out.wheels[0][0].observer.torque,
            excess / 3.0,
            max_relative = 1e-9
        );
        // the others are a third of it below the mean: none is weakest by more than that
        assert_eq!(out.weakest_wheel(excess / 2.0), None);
        let (axle, side, x) = out.weakest_wheel(excess / 4.0).unwrap();
        assert_eq!(side, Side::Left);
        assert!(axle != 1);
        approx::assert_relative_eq!(x, -excess / 3.0, max_relative = 1e-9);
        // the sides differ by more than the dead band: the lighter right side slows more
        assert!(out.torque.active && out.torque.heavier == Some(Side::Left));
        assert!(out.wheels[2][1].reference < out.wheels[2][0].reference);
        assert_eq!(out.wheels[0][0].reference, out.wheels[2][0].reference);
    }

    #[test]
    fn a_bad_wheel_sample_names_its_axle_and_changes_nothing() {
        let mut d = DriveController::<f64, 3>::new(DriveParams::platform()).unwrap();
        let good = on_every_axle::<3>(&input(0.3, 0.3));
        d.step(&good).unwrap();
        let before = d;
        let mut bad = good;
        bad.current[1][0] = f64::NAN;
        assert_eq!(
            d.step(&bad),
            Err(Error::NonFinite {
                name: "left_current_1"
            })
        );
        let mut bad = good;
        bad.speed[2][1] = f64::INFINITY;
        assert_eq!(
            d.step(&bad),
            Err(Error::NonFinite {
                name: "right_speed_2"
            })
        );
        assert_eq!(d, before);
        assert_eq!(
            d.set_applied_voltages([[1.0, 1.0], [1.0, f64::NAN], [1.0, 1.0]]),
            Err(Error::NonFinite {
                name: "right_voltage_1"
            })
        );
        assert_eq!(d, before);
    }

    #[test]
    fn a_fault_on_any_axle_withholds_the_correction() {
        let mut p = DriveParams::<f64>::platform();
        p.fault.speed_residual_limit = None;
        let mut d = DriveController::<f64, 2>::new(p).unwrap();
        let mut input = on_every_axle::<2>(&input(0.2, 0.2));
        // 3 A on the rear-right wheel at 40 rad/s: beyond what any ground can push
        input.current[1][1] = 3.0;
        let mut out = d.step(&input).unwrap();
        for _ in 0..2000 {
            out = d.step(&input).unwrap();
        }
        assert!(out.faults[1].implausible[1] && !out.faults[0].implausible[1]);
        assert!(!out.correction_enabled);
        assert_eq!(out.wheels[0][0].reference, out.wheels[0][0].base_reference);
    }

    #[test]
    fn the_axle_count_is_checked_and_each_wheel_gets_its_own_motor() {
        let p = DriveParams::<f64>::platform();
        let too_many = Error::OutOfRange {
            name: "axles",
            expected: "1 to 4 axles",
        };
        assert_eq!(DriveController::<f64, 5>::new(p).err(), Some(too_many));
        assert_eq!(DriveController::<f64, 0>::new(p).err(), Some(too_many));
        let mut odd = p.motors[0];
        odd.resistance = -1.0;
        assert!(
            DriveController::<f64, 2>::with_wheel_motors(p, [p.motors, [p.motors[0], odd]])
                .is_err()
        );
        // a heavier rotor on the rear left: its observer's inertia term is larger
        let mut heavy = p.motors[0];
        heavy.inertia *= 2.0;
        let mut d =
            DriveController::<f64, 2>::with_wheel_motors(p, [p.motors, [heavy, p.motors[1]]])
                .unwrap();
        let mut input = on_every_axle::<2>(&input(0.3, 0.3));
        input.speed = [[0.0; 2]; 2];
        d.step(&input).unwrap();
        input.speed = [[10.0; 2]; 2];
        let out = d.step(&input).unwrap();
        assert!(out.wheels[1][0].observer.torque < out.wheels[0][0].observer.torque);
    }

    /// One period at `t` s of a four-wheel drive on the platform's motors, its speeds ramped
    /// to 40 rad/s in 0.5 s, fed `current` ([axle][side], A) with the voltages that fit the
    /// motors' electrical equation (no fault is seen).
    fn ramped_four_wheel_step(
        d: &mut DriveController<f64, 2>,
        t: f64,
        current: [[f64; 2]; 2],
    ) -> DriveOutput<f64, 2> {
        let motors = [
            MotorParams::<f64>::platform_motor_1(),
            MotorParams::platform_motor_2(),
        ];
        let w = 40.0 * (t / 0.5).min(1.0);
        let v = current
            .map(|a| [0, 1].map(|s| motors[s].resistance * a[s] + motors[s].back_emf_constant * w));
        d.set_applied_voltages(v).unwrap();
        d.step(&DriveInput {
            speed_reference: 0.2 * (t / 0.5).min(1.0),
            current,
            speed: [[w; 2]; 2],
            ..Default::default()
        })
        .unwrap()
    }

    /// A four-wheel robust drive ramped to 40 rad/s in 0.5 s, fed wheel currents: 3 s on
    /// uniform ground, then
    /// the front-left wheel alone draws 0.05 A less (it meets sand at the side's small slip)
    /// while the right side pushes 0.1 A harder, then both left wheels draw their old current
    /// and the right side still pushes: the heavier side the drive settles on.
    fn heavier_after_a_left_entry(
        side: Option<crate::drive::side::SideParams<f64>>,
    ) -> Option<Side> {
        let p = DriveParams {
            side,
            ..DriveParams::<f64>::platform().robust(crate::drive::slip::sand_and_cement())
        };
        let mut d = DriveController::<f64, 2>::new(p).unwrap();
        let mut heavier = None;
        for k in 0..6000 {
            let t = f64::from(k) * 1e-3;
            let (front_left, right) = match t {
                t if t < 3.0 => (0.0, 0.0),
                t if t < 3.6 => (-0.05, 0.1),
                _ => (0.0, 0.1),
            };
            let current = [[0.2 + front_left, 0.2 + right], [0.2, 0.2 + right]];
            let out = ramped_four_wheel_step(&mut d, t, current);
            assert!(
                out.faults.iter().all(|f| !f.fallback),
                "{t} {:?}",
                out.faults
            );
            // the output shows the memory's period exactly when it runs
            assert_eq!(out.side.is_some(), side.is_some());
            heavier = out.torque.heavier;
        }
        heavier
    }

    /// A four-wheel robust drive with its side memory, 3 s on uniform ground, then the left
    /// side heavier: first the front-left wheel alone (mixed ground), then the rear-left one
    /// catching up over 2 s (the whole side on sand), every current with a little noise. The
    /// largest change of the correction's output u from one period to the next.
    fn largest_correction_step_from_mixed_to_uniform() -> f64 {
        let p =
            DriveParams::<f64>::platform().robust_skid_steer(crate::drive::slip::sand_and_cement());
        let mut d = DriveController::<f64, 2>::new(p).unwrap();
        let (mut last, mut largest, mut mixed_seen): (Option<f64>, f64, bool) = (None, 0.0, false);
        for k in 0..7000 {
            let t = f64::from(k) * 1e-3;
            let (front, rear) = match t {
                t if t < 3.0 => (0.0, 0.0),
                t if t < 4.0 => (0.12, 0.0),
                t if t < 6.0 => (0.12, 0.12 * (t - 4.0) / 2.0),
                _ => (0.12, 0.12),
            };
            // a deterministic noise of about ±2 mA on every current
            let noise =
                |j: u32| 0.002 * ((f64::from(k) * 1.618 + f64::from(j) * 0.7).sin() * 97.0).sin();
            let current = [
                [0.2 + front + noise(0), 0.2 + noise(1)],
                [0.2 + rear + noise(2), 0.2 + noise(3)],
            ];
            let out = ramped_four_wheel_step(&mut d, t, current);
            let u = out.torque.output;
            if t > 3.5 && t < 6.5 {
                if let Some(l) = last {
                    largest = largest.max((u - l).abs());
                }
                mixed_seen |= out.side.is_some_and(|s| s.side == Some(Side::Left));
            }
            last = Some(u);
        }
        assert!(mixed_seen);
        largest
    }

    #[test]
    fn the_slip_models_of_mixed_and_uniform_ground_blend_without_a_step() {
        // a switch at spread = |ΔT| steps u by the two models' difference, back and forth
        // with the noise, as the rear wheel catches up; the blend moves u smoothly
        let step = largest_correction_step_from_mixed_to_uniform();
        assert!(step < 0.05, "{step} rad/s in one period");
    }

    #[test]
    fn the_side_memory_keeps_the_side_whose_wheel_stood_out_against_the_torque_difference() {
        // the right side draws more: the filtered difference names the right side
        assert_eq!(heavier_after_a_left_entry(None), Some(Side::Right));
        // the front-left wheel stood out from its neighbour as the excess appeared
        assert_eq!(
            heavier_after_a_left_entry(Some(DriveParams::platform().side_default())),
            Some(Side::Left)
        );
    }

    /// The robust mode without the baselines (the torque difference is the sides' from the
    /// first period), its fault checks off (open-loop inputs), with the default MEMS gyro.
    fn gyro_drive<T: Real>() -> DriveController<T> {
        let mut p = DriveParams::<T>::platform().robust(crate::drive::slip::sand_and_cement());
        p.baseline = None;
        p.fault.speed_residual_limit = None;
        p.fault.torque_limit = None;
        p.gyro = Some(DriveParams::platform().gyro_default());
        DriveController::new(p).unwrap()
    }

    /// A period at v* = `v` (m/s), the wheels' rolling torques `t` (N·m) at the motor
    /// speeds `w` (rad/s), and the gyro's sample `g` (rad/s).
    fn gyro_input<T: Real>(v: f64, t: [f64; 2], w: [f64; 2], g: Option<f64>) -> DriveInput<T> {
        let cur = |m: MotorParams<f64>, t: f64, w: f64| {
            if w == 0.0 {
                0.0
            } else {
                (t + m.viscous_friction * w + m.coulomb_friction * smooth_sign(w, 0.5))
                    / m.torque_constant
            }
        };
        let (m1, m2) = (
            MotorParams::platform_motor_1(),
            MotorParams::platform_motor_2(),
        );
        DriveInput {
            speed_reference: c(v),
            current: [[c(cur(m1, t[0], w[0])), c(cur(m2, t[1], w[1]))]],
            speed: [[c(w[0]), c(w[1])]],
            yaw_rate: g.map(c),
            ..Default::default()
        }
    }

    /// 1 s at rest (the gyro's standstill calibration with a 0.01 rad/s offset), then
    /// `periods` periods at 0.2 m/s with the left wheel 20 mN·m heavier (on sand: the
    /// correction acts, odometry is not firm) and the robot turning left at 0.05 rad/s that
    /// the encoders (both 40 rad/s) do not see.
    fn slip_run<T: Real>(d: &mut DriveController<T>, periods: usize) -> DriveOutput<T> {
        let mut out = d
            .step(&gyro_input(0.0, [0.0; 2], [0.0; 2], Some(0.01)))
            .unwrap();
        for _ in 1..1000 {
            out = d
                .step(&gyro_input(0.0, [0.0; 2], [0.0; 2], Some(0.01)))
                .unwrap();
        }
        for k in 0..periods {
            out = d
                .step(&gyro_input(
                    0.2,
                    [0.03, 0.01],
                    [40.0; 2],
                    Some(noisy(0.06, k)),
                ))
                .unwrap();
        }
        out
    }

    /// `x` ± 10 µrad/s by turns (a gyro whose reading repeats exactly is stuck).
    fn noisy(x: f64, k: usize) -> f64 {
        if k % 2 == 0 { x + 1e-5 } else { x - 1e-5 }
    }

    fn a_slip_the_encoders_cannot_see_reaches_the_heading_loop_through_the_gyro_body<T: Real>() {
        let mut d = gyro_drive::<T>();
        let out = slip_run(&mut d, 1000);
        let (g, h) = (out.gyro.unwrap(), out.heading.unwrap());
        assert_eq!(g.status, crate::gyro::GyroStatus::Ok);
        // (no terrain verdict of firm ground yet: the bias is the standstill's)
        approx::assert_relative_eq!(g.bias, c(0.01), max_relative = c(1e-4));
        // 1 s at 0.05 rad/s (the last period from the slip model's yaw rate, not the gyro's)
        approx::assert_relative_eq!(g.heading, c(0.05), max_relative = c(1e-2));
        assert_eq!(h.heading, g.heading);
        assert!(out.torque.active && h.slips[0] > T::zero());
        // the encoders' heading (minus the slip model's) is another one, and the loop steers
        // right against the gyro's heading
        assert!((h.sensorless_heading - h.heading).abs() > c(0.01));
        assert!(out.wheels[0][0].reference > out.wheels[0][1].reference);
        // the same periods without a gyro sample: the sensorless heading alone
        let mut plain = DriveController::<T>::new(DriveParams {
            gyro: None,
            ..*d.params()
        })
        .unwrap();
        let without = slip_run(&mut plain, 1000);
        assert!(without.gyro.is_none());
        let hw = without.heading.unwrap();
        assert_eq!(hw.offset, None);
        approx::assert_relative_eq!(hw.heading, h.sensorless_heading, max_relative = c(1e-3));
    }

    #[test]
    fn a_slip_the_encoders_cannot_see_reaches_the_heading_loop_through_the_gyro() {
        a_slip_the_encoders_cannot_see_reaches_the_heading_loop_through_the_gyro_body::<f32>();
        a_slip_the_encoders_cannot_see_reaches_the_heading_loop_through_the_gyro_body::<f64>();
    }

    fn a_bias_jump_falls_back_to_the_sensorless_heading_without_a_bump_body<T: Real>() {
        let mut d = gyro_drive::<T>();
        let mut last = slip_run(&mut d, 1000).heading.unwrap();
        // off the sand (equal torques of 2 mN·m, firm ground, odometry firm) the gyro still reads 0.05 rad/s more
        // than the encoders: its bias jumped
        let (mut fault_at, mut handed_over) = (None, false);
        for k in 0..4000 {
            let out = d
                .step(&gyro_input(
                    0.2,
                    [0.002, 0.002],
                    [40.0; 2],
                    Some(noisy(0.06, k)),
                ))
                .unwrap();
            let h = out.heading.unwrap();
            // never more than a period's turn at the loop's limit of 1 rad/s
            assert!((h.heading - last.heading).abs() < c(1.1e-3), "bump at {k}");
            let g = out.gyro.unwrap();
            if fault_at.is_none() && g.status.is_fault() {
                fault_at = Some(k);
                assert_eq!(g.status, crate::gyro::GyroStatus::BiasJump);
                // at a steady speed the jump goes into the radius term, beyond what wheels
                // can be apart: k̂ = 0.05 / u = 0.025 > 4 σ_k = 0.02 (u = 2 rad/s)
                assert!(g.radius_term > c(0.02), "{:?}", g.radius_term);
            }
            if let Some(f) = fault_at
                && g.takeback == T::zero()
                && last.offset == h.offset
            {
                // handed over: the sensorless heading plus the gyro's last offset
                assert!(k > f);
                assert_eq!(h.heading, h.sensorless_heading + h.offset.unwrap());
                handed_over = true;
            }
            last = h;
        }
        assert!(handed_over);
        // the observers' torque difference decays and the terrain estimate turns firm; the
        // first firm blocks taken in latch it (at 999 ms)
        let k = fault_at.expect("no fault");
        assert!((900..2500).contains(&k), "latched after {k} ms");
    }

    #[test]
    fn a_bias_jump_falls_back_to_the_sensorless_heading_without_a_bump() {
        a_bias_jump_falls_back_to_the_sensorless_heading_without_a_bump_body::<f32>();
        a_bias_jump_falls_back_to_the_sensorless_heading_without_a_bump_body::<f64>();
    }

    fn a_missing_gyro_sample_coasts_on_odometry_body<T: Real>() {
        let mut d = gyro_drive::<T>();
        slip_run(&mut d, 0);
        for k in 0..1000 {
            let firm = gyro_input(0.2, [0.002; 2], [40.0; 2], Some(noisy(0.01, k)));
            d.step(&firm).unwrap();
        }
        // on firm ground (no torque difference, no slip) the right wheel 1 rad/s faster:
        // the encoders' yaw rate r/(2nL) · 1 = 0.025 rad/s, and the gyro (its 0.01 rad/s
        // offset) agrees
        let turn = gyro_input(0.2, [0.002; 2], [40.0, 41.0], Some(0.035));
        let mut prev = d.step(&turn).unwrap();
        for _ in 0..2 {
            let out = d
                .step(&DriveInput {
                    yaw_rate: None,
                    ..turn
                })
                .unwrap();
            let g = out.gyro.unwrap();
            assert_eq!(g.status, crate::gyro::GyroStatus::Missing);
            // the late gyro's period comes from the contacts' yaw rate a period back: the
            // encoders' r/(2nL)·(ω_R (1 − ŝ_R) − ω_L (1 − ŝ_L)), the slips the slip model
            // booked (the step to 41 rad/s shows the right wheel lighter)
            let [sl, sr] = prev.heading.unwrap().slips;
            let contacts =
                c::<T>(0.025) * (c::<T>(41.0) * (T::one() - sr) - c::<T>(40.0) * (T::one() - sl));
            approx::assert_relative_eq!(g.rate, contacts, max_relative = c(1e-3));
            assert_eq!(out.heading.unwrap().heading, g.heading);
            prev = out;
        }
    }

    #[test]
    fn a_missing_gyro_sample_coasts_on_odometry() {
        a_missing_gyro_sample_coasts_on_odometry_body::<f32>();
        a_missing_gyro_sample_coasts_on_odometry_body::<f64>();
    }

    #[test]
    fn a_gyro_without_a_heading_loop_and_a_nan_yaw_rate_are_refused_by_name() {
        let p = DriveParams::<f64> {
            gyro: Some(DriveParams::platform().gyro_default()),
            ..DriveParams::platform()
        };
        assert!(matches!(
            DriveController::<f64>::new(p),
            Err(Error::OutOfRange { name: "gyro", .. })
        ));
        let mut d = gyro_drive::<f64>();
        slip_run(&mut d, 10);
        let before = d;
        let bad = gyro_input(0.2, [0.03, 0.01], [40.0; 2], Some(f64::NAN));
        assert_eq!(d.step(&bad), Err(Error::NonFinite { name: "yaw_rate" }));
        assert_eq!(d, before);
    }
}
