//! The terrain monitor: per wheel of N axles × 2 sides, f̂ with its standard error, a class
//! from a sequential test, a confidence, and the reference the estimate stands on.
//!
//! ```text
//! per wheel, each period (s = n/(r·N), N·m at the motor shaft → f):
//! 1. the body's own acceleration taken out: the wheel carries the mass m_w = N/g the
//!    geometry implies (g = 9.81 m/s²), so accelerating it takes a force m_w·a at the
//!    contact, a = r·ω̇/n, and a torque at the motor
//!        T_body = m_w·a·r/n = J_b·ω̇,     J_b = (N/g)·(r/n)²
//!    ω̇ is the reference's acceleration when the input gives it, else the measured speed's
//!    filtered derivative Q ω̇ = G (ω − Q ω) (the observer's own Q, so T_body has the lag the
//!    observer gives the same torque):   T_c = T̂ − J_b·Q ω̇
//!    What stays unknown is the error of J_n (and of J_b): δJ·|ω̇| with δJ =
//!    inertia_uncertainty·(J_n + J_b). Verdicts are withheld while s·δJ·|ω̇| exceeds
//!    acceleration_share·min_shift (Hold::Accelerating).
//!    On a skid-steer (`scrub` set, N axles), the yaw's scrub and yaw inertia, which the
//!    right wheels carry more and the left ones less while the body turns left, from the
//!    body's yaw rate ψ̇ (`MonitorInput::yaw_rate`: a gyro's) through the same Q (see
//!    `scrub`):   T_c = T̂ − J_b·Q ω̇ ± Q T_ψ   (+ left, − right),
//!    T_ψ = k_ψ ψ̇/√(1 + (k_ψ ψ̇/T_ψ,max)²) + J_ψ ψ̈
//! 2. the reference:
//!    Identified  f̂ = s·T_c                            (an observer built on identified motors)
//!    Datasheet   f̂ = s·T_c                            (the datasheet's friction: biased by
//!                                                       ±s·tol·(B_n|ω| + C_n); always ambiguous)
//!    Relative    f̂ = f₀ + s·(T_c − φᵀθ) + a          (φᵀθ: the baseline learned on the start
//!                                                       ground, f₀ its f from the user; a: the
//!                                                       anchor, see 5.) Until the baseline is
//!                                                       ready: f̂ = s·T_c, Datasheet, withheld.
//!    The baseline's prior (baseline_prior = k_p): θ = 0 with P0 = k_p·(tol·s·C_n/σ_raw)²,
//!    the datasheet's Coulomb tolerance weighed against one sample's noise σ_raw (see
//!    `noise`): a short learning at one speed fixes the offset at that speed, and the
//!    split between offset and slope that the data cannot tell stays near the datasheet's.
//! 3. the estimate f̄ = S f̂, S = G_f/(s + G_f) (ZOH), and its standard error
//!        σ̂² = σ_f̄² + σ_m²     (σ_f̄ from the noise model, see `noise`; σ_m = model_uncertainty;
//!                              on the datasheet σ_m² + (tol·s·(B_n|ω| + C_n))²/3)
//! 4. the class: the first verdict is the class nearest f̄ once the wheel has been driving,
//!    unwithheld, for settle_time; then the CUSUM tests of `detector` on f̂ move it.
//!    The tests' D carries the model's own variation 2σ_m²/G_f besides the sensors' noise.
//!    confidence = P(f ∈ class range | f ~ N(f̄, σ̂²)), at most confidence_cap while the
//!    start is ambiguous.
//! 5. a start the datasheet cannot resolve (Relative): when the baseline becomes ready, the
//!    datasheet's f̄ ± δ_ds, δ_ds = tol·s·(B_n|ω| + C_n) + tol_K·(|f̄| + s·(B_n|ω| + C_n))
//!    (the friction's and Kt's tolerances), is compared with the classes; if it reaches any
//!    class but the start's, the start is ambiguous. If it does not reach the start's class,
//!    the datasheet rules the start ground out: the wheel stands on the datasheet's f̄
//!    (a = f̄ − f₀), ambiguous. A start is resolved by the first change of ground: up out of
//!    the start class into the top one (the start was the start ground), or f̄ + 3σ̂ below
//!    `floor` (no ground reads that: the start was higher), or, on a wheel that stood on the
//!    datasheet, any class below its start class or f̄ 2Δ_min below the level it stood on;
//!    held for 3/G + 3/G_f, the wheel is then
//!    taken to be on the start ground: a ← a + f₀ − f̄.
//! ```
//!
//! The relative baseline is [`BaselineLearner`] (one per axle, its two wheels), learning for
//! `baseline.learning_time` of driving and frozen once ready (`learn_band` 0 in
//! [`MonitorParams::from_drive`]: the start ground's f is what it is measured against).

use super::GRAVITY;
use crate::discretise::Discretisation;
use crate::error::{Error, finite, non_negative, positive};
use crate::geometry::Wheel;
use crate::ident::baseline::{BaselineLearner, BaselineParams, BaselinePhase};
use crate::ident::regressor::FilteredDerivative;
use crate::motor::MotorParams;
use crate::observer::lowpass::LowPass;
use crate::observer::torque::ObserverParams;
use crate::real::{Real, c, samples};
use crate::terrain::classes::TerrainClasses;
use crate::terrain::detector::CusumDetector;
use crate::terrain::noise::{EstimateNoise, SensorNoise};
use crate::terrain::scrub::ScrubParams;

/// What an estimate stands on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum Reference {
    /// The motors are identified (absolute f).
    Identified,
    /// Relative to the ground the robot started on (learned baselines, the start's f from
    /// the user).
    #[default]
    Relative,
    /// The datasheet's friction (biased by the motors' tolerance).
    Datasheet,
}

/// Why a wheel's verdict is held.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum Hold {
    /// Not held: the detector took this sample.
    #[default]
    None,
    /// The wheel turns slower than `min_speed`.
    Slow,
    /// The relative baseline is still learning.
    Learning,
    /// The unknown part of the inertia torque could move f̂ by more than its share.
    Accelerating,
    /// Waiting `settle_time` before the first verdict.
    Settling,
}

impl Hold {
    /// The hold of a wheel that is `moving` (above `min_speed`), whose baseline is
    /// `learning`, and whose inertia error is over its share (`accelerating`), in that
    /// order.
    fn of(moving: bool, learning: bool, accelerating: bool) -> Self {
        if !moving {
            Hold::Slow
        } else if learning {
            Hold::Learning
        } else if accelerating {
            Hold::Accelerating
        } else {
            Hold::None
        }
    }
}

/// Settings of a [`TerrainMonitor`] (see the [module docs](self)).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct MonitorParams<T> {
    /// The control period Ts, s.
    pub sample_time: T,
    /// Each wheel's radius, gear ratio and load.
    pub wheel: Wheel<T>,
    /// The motors the observers believe, (left, right): Kt_n, J_n, B_n and C_n.
    pub motors: [MotorParams<T>; 2],
    /// The observers' cut-off G, rad/s.
    pub observer_cutoff: T,
    /// The observers' discretisation.
    pub observer_method: Discretisation,
    /// The smooth sign's half-width ε of the observers and the baseline, rad/s.
    pub friction_epsilon: T,
    /// The sensors.
    pub sensors: SensorNoise<T>,
    /// The classes.
    pub classes: TerrainClasses<T>,
    /// What f̂ stands on.
    pub reference: Reference,
    /// f₀: the start ground's coefficient (Relative), default 0.015 (firm).
    pub start_coefficient: T,
    /// The relative baseline's identification.
    pub baseline: BaselineParams<T>,
    /// G_f of the reported estimate's smoothing, rad/s.
    pub smoothing_cutoff: T,
    /// The least design shift of the CUSUM tests, f.
    pub min_shift: T,
    /// The CUSUM tests' mean time between false alarms, s.
    pub false_alarm_time: T,
    /// Motor speed below which no verdict is taken, rad/s.
    pub min_speed: T,
    /// The relative error of J_n + J_b left after the reference, δJ/(J_n + J_b).
    pub inertia_uncertainty: T,
    /// Verdicts are withheld while s·δJ·|ω̇| > acceleration_share·min_shift.
    pub acceleration_share: T,
    /// σ_m: the model's own uncertainty in f (load, efficiency, what the reference misses).
    pub model_uncertainty: T,
    /// The datasheet's relative tolerance of B_n and C_n (the ambiguity interval).
    pub datasheet_tolerance: T,
    /// The datasheet's relative tolerance of Kt_n (the ambiguity interval).
    pub torque_constant_tolerance: T,
    /// k_p of the relative baseline's prior (used by `Reference::Relative` only, the one
    /// reference with a baseline): its initial (and largest) covariance is
    /// P0 = k_p·(tol·s·C_n/σ_raw)², the datasheet's Coulomb tolerance weighed against one
    /// sample's noise (the smaller of the two sides). `None`: `baseline.rls` as given.
    pub baseline_prior: Option<T>,
    /// How long a wheel drives unwithheld before its first verdict, s.
    pub settle_time: T,
    /// The lowest f any ground reads (Relative: an f̄ + 3σ̂ below it re-anchors).
    pub floor: T,
    /// The highest confidence an ambiguous estimate reports.
    pub confidence_cap: T,
    /// The scrub of a yawing skid-steer taken out of each wheel's torque, from
    /// [`MonitorInput::yaw_rate`] ([`scrub`](super::scrub); `None`: no scrub term, as on a
    /// two-wheel robot, which does not scrub).
    pub scrub: Option<ScrubParams<T>>,
}

impl<T: Real> MonitorParams<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// The part's error (wheel, motors, sensors, baseline), or [`Error::NonPositive`],
    /// [`Error::Negative`] or [`Error::NonFinite`] naming the field; [`Error::OutOfRange`]
    /// naming `"confidence_cap"` outside [0, 1].
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.sample_time, "sample_time")?;
        self.wheel.validate()?;
        self.motors[0].validate()?;
        self.motors[1].validate()?;
        positive(self.observer_cutoff, "observer_cutoff")?;
        non_negative(self.friction_epsilon, "friction_epsilon")?;
        self.sensors.validate()?;
        finite(self.start_coefficient, "start_coefficient")?;
        self.baseline.validate()?;
        positive(self.smoothing_cutoff, "smoothing_cutoff")?;
        positive(self.min_shift, "min_shift")?;
        positive(self.false_alarm_time, "false_alarm_time")?;
        non_negative(self.min_speed, "min_speed")?;
        non_negative(self.inertia_uncertainty, "inertia_uncertainty")?;
        non_negative(self.acceleration_share, "acceleration_share")?;
        non_negative(self.model_uncertainty, "model_uncertainty")?;
        non_negative(self.datasheet_tolerance, "datasheet_tolerance")?;
        non_negative(self.torque_constant_tolerance, "torque_constant_tolerance")?;
        if let Some(k) = self.baseline_prior {
            positive(k, "baseline_prior")?;
        }
        non_negative(self.settle_time, "settle_time")?;
        finite(self.floor, "floor")?;
        if !(self.confidence_cap >= T::zero() && self.confidence_cap <= T::one()) {
            return Err(Error::OutOfRange {
                name: "confidence_cap",
                expected: "in [0, 1]",
            });
        }
        if let Some(s) = &self.scrub {
            s.validate()?;
        }
        Ok(())
    }

    /// The observer of side `side` (0 left, 1 right).
    fn observer(&self, side: usize) -> ObserverParams<T> {
        ObserverParams::from_motor(
            &self.motors[side],
            self.observer_cutoff,
            self.observer_method,
        )
    }
}

/// One period's measurements of N axles × 2 sides ([axle][0 left, 1 right]), as the drive
/// outputs them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonitorInput<T, const N: usize> {
    /// The rolling torque observers' T̂, N·m at the motor shaft.
    pub torque: [[T; 2]; N],
    /// The measured motor speeds ω, rad/s.
    pub speed: [[T; 2]; N],
    /// The reference's motor acceleration ω̇*, rad/s² (`None`: the measured speed's filtered
    /// derivative).
    pub acceleration: Option<[[T; 2]; N]>,
    /// The body's yaw rate ψ̇, rad/s, positive turning left: a gyro's, or the drive's
    /// heading estimate's (used with [`MonitorParams::scrub`] only; `None`: no sample this
    /// period, and the scrub term holds the last filtered yaw rate, Q ψ̇, with no yaw
    /// acceleration; 0 until the first sample).
    pub yaw_rate: Option<T>,
}

/// One wheel's terrain estimate and its terms.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct WheelTerrain<T> {
    /// The acceleration taken out, Q ω̇ (or Q ω̇*), rad/s².
    pub acceleration: T,
    /// The body's inertia torque J_b·ω̇, N·m.
    pub body_torque: T,
    /// The scrub torque taken out, Q T_ψ for the left wheels and −Q T_ψ for the right, N·m
    /// (added to T̂; 0 without [`MonitorParams::scrub`]).
    pub scrub_torque: T,
    /// The baseline subtracted (Relative, ready), N·m; 0 otherwise.
    pub baseline: T,
    /// This sample's f̂.
    pub raw: T,
    /// The estimate f̄ (smoothed).
    pub coefficient: T,
    /// Its standard error σ̂.
    pub standard_error: T,
    /// The class (index into the classes; `None`: no verdict yet).
    pub class: Option<u8>,
    /// P(f in the class's range), capped while ambiguous; 0 without a class.
    pub confidence: T,
    /// What f̂ stands on this period.
    pub reference: Reference,
    /// Why the detector did not take this sample.
    pub hold: Hold,
    /// Whether the start under this wheel is not resolved (or the reference is the
    /// datasheet).
    pub ambiguous: bool,
    /// The detector's largest statistic over its threshold (a change is taken at 1).
    pub evidence: T,
    /// Whether the class changed at this period.
    pub changed: bool,
}

/// Everything one [`TerrainMonitor::step`] computed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MonitorOutput<T, const N: usize> {
    /// Per wheel, [axle][0 left, 1 right].
    pub wheels: [[WheelTerrain<T>; 2]; N],
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct WheelRun<T> {
    acceleration: FilteredDerivative<T>,
    reference_filter: LowPass<T>,
    smoothing: LowPass<T>,
    detector: CusumDetector<T>,
    /// consecutive samples driving, unwithheld
    settled: u32,
    anchor: T,
    /// consecutive samples with f̄ + 3σ̂ below the floor
    below: u32,
    ambiguous: bool,
    was_ready: bool,
    /// the datasheet ruled the start ground out (the wheel stands on its datasheet f̄)
    off_start: bool,
    /// the class the relative reference started in
    start_class: u8,
}

/// The terrain monitor of N axles × 2 sides (see the [module docs](self)).
///
/// ```
/// use terrain_observer::DriveParams;
/// use terrain_observer::terrain::{MonitorInput, MonitorParams, Reference, SensorNoise, TerrainMonitor};
/// let sensors = SensorNoise { counts_per_rev: 65536, encoder_ratio: 1.0, current_noise: 1e-3 };
/// let p = MonitorParams::from_drive(&DriveParams::<f64>::platform(), sensors, Reference::Identified);
/// let mut m = TerrainMonitor::<f64, 1>::new(p)?;
/// // left on cement (f 0.015), right on sand (0.25): T = f·N·r/n at 60 rad/s
/// let t = |f: f64| f * 13.0 * 0.05 / 10.0;
/// let input = MonitorInput { torque: [[t(0.015), t(0.25)]], speed: [[60.0, 60.0]], acceleration: None , yaw_rate: None };
/// let mut out = m.step(&input)?;
/// for _ in 0..1000 { out = m.step(&input)?; }
/// let [[l, r]] = out.wheels;
/// assert_eq!((l.class, r.class), (Some(0), Some(1)));
/// approx::assert_relative_eq!(r.coefficient, 0.25, max_relative = 1e-3);
/// assert!(r.confidence > 0.99 && r.standard_error < 0.01);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TerrainMonitor<T, const N: usize> {
    params: MonitorParams<T>,
    scale: T,
    body_inertia: T,
    /// s·δJ per side
    inertia_error: [T; 2],
    /// s·B_n, s·C_n per side
    friction_f: [[T; 2]; 2],
    noise: [EstimateNoise<T>; 2],
    settle_samples: u32,
    /// 3/G + 3/G_f in samples: how long f̄ stays below the floor before it re-anchors
    anchor_samples: u32,
    baseline_params: BaselineParams<T>,
    baselines: [BaselineLearner<T>; N],
    wheels: [[WheelRun<T>; 2]; N],
    /// Q ψ̇ and Q ψ̈ of the body's yaw rate (the scrub term)
    yaw: FilteredDerivative<T>,
}

/// Φ(x), the standard normal distribution (Abramowitz and Stegun 7.1.26, |error| < 1.5e-7).
fn normal_cdf<T: Real>(x: T) -> T {
    let z = x.abs() / c::<T>(core::f64::consts::SQRT_2);
    let t = T::one() / (T::one() + c::<T>(0.327_591_1) * z);
    let poly = t
        * (c::<T>(0.254_829_592)
            + t * (c::<T>(-0.284_496_736)
                + t * (c::<T>(1.421_413_741)
                    + t * (c::<T>(-1.453_152_027) + t * c::<T>(1.061_405_429)))));
    let erf = T::one() - poly * (-z * z).exp();
    let half: T = c(0.5);
    if x >= T::zero() {
        half + half * erf
    } else {
        half - half * erf
    }
}

impl<T: Real, const N: usize> TerrainMonitor<T, N> {
    /// Validates `params` and starts every wheel without a verdict.
    ///
    /// # Errors
    /// See [`MonitorParams::validate`], [`EstimateNoise::new`], [`CusumDetector::new`] and
    /// [`BaselineLearner::new`]; [`Error::OutOfRange`] naming `"axles"` for N = 0.
    pub fn new(params: MonitorParams<T>) -> Result<Self, Error> {
        params.validate()?;
        if N == 0 {
            return Err(Error::OutOfRange {
                name: "axles",
                expected: "at least one",
            });
        }
        let ts = params.sample_time;
        let w = &params.wheel;
        let scale = finite(w.gear_ratio / (w.radius * w.normal_load), "normal_load")?;
        let ratio = w.radius / w.gear_ratio;
        let body_inertia = w.normal_load / c(GRAVITY) * ratio * ratio;
        let mut noise = [EstimateNoise::default(); 2];
        let mut runs = [None, None];
        let mut inertia_error = [T::zero(); 2];
        let mut friction_f = [[T::zero(); 2]; 2];
        for side in 0..2 {
            let obs = params.observer(side);
            let m = &params.motors[side];
            noise[side] = EstimateNoise::new(
                &obs,
                m.viscous_friction,
                &params.sensors,
                scale,
                params.smoothing_cutoff,
                ts,
            )?;
            let q = obs.filter(ts)?;
            let model = params.model_uncertainty;
            let detector = CusumDetector::with_model(
                &params.classes,
                &noise[side],
                model * model / params.smoothing_cutoff,
                params.min_shift,
                params.false_alarm_time,
                ts,
            )?;
            runs[side] = Some(WheelRun {
                acceleration: FilteredDerivative::new(q, params.observer_cutoff),
                reference_filter: q,
                smoothing: LowPass::new(
                    params.smoothing_cutoff,
                    ts,
                    Discretisation::ZeroOrderHold,
                )?,
                detector,
                settled: 0,
                anchor: T::zero(),
                below: 0,
                ambiguous: params.reference == Reference::Datasheet,
                was_ready: false,
                off_start: false,
                start_class: 0,
            });
            inertia_error[side] = scale * params.inertia_uncertainty * (m.inertia + body_inertia);
            friction_f[side] = [scale * m.viscous_friction, scale * m.coulomb_friction];
        }
        let (Some(left), Some(right)) = (runs[0], runs[1]) else {
            return Err(Error::NonFinite { name: "noise" });
        };
        let mut baseline = params.baseline;
        if let Some(k) = params.baseline_prior {
            let weight = |side: usize| {
                let m = &params.motors[side];
                let r = params.datasheet_tolerance * scale * m.coulomb_friction / noise[side].raw;
                k * r * r
            };
            let p0 = positive(weight(0).min(weight(1)), "baseline_prior")?;
            baseline.rls.initial_covariance = p0;
            baseline.rls.max_covariance = p0;
        }
        let baseline_settings = baseline;
        let baseline =
            BaselineLearner::new(baseline, &params.observer(0), params.friction_epsilon, ts)?;
        Ok(Self {
            params,
            scale,
            body_inertia,
            inertia_error,
            friction_f,
            noise,
            settle_samples: samples(params.settle_time, ts),
            anchor_samples: samples(
                c::<T>(3.0) / params.observer_cutoff + c::<T>(3.0) / params.smoothing_cutoff,
                ts,
            ),
            baseline_params: baseline_settings,
            baselines: [baseline; N],
            wheels: [[left, right]; N],
            // the observers' own Q, fresh, as each wheel's speed filter
            yaw: left.acceleration,
        })
    }

    /// The settings.
    pub fn params(&self) -> &MonitorParams<T> {
        &self.params
    }

    /// The noise model of side `side` (0 left, 1 right).
    pub fn noise(&self, side: usize) -> &EstimateNoise<T> {
        &self.noise[side.min(1)]
    }

    /// The detector of axle `axle`, side `side` (its tests give the false-alarm times and
    /// delays).
    pub fn detector(&self, axle: usize, side: usize) -> &CusumDetector<T> {
        &self.wheels[axle.min(N - 1)][side.min(1)].detector
    }

    /// The relative baseline's settings as built: `params().baseline` with the prior's
    /// covariance when [`MonitorParams::baseline_prior`] is set.
    ///
    /// ```text
    /// P0 = k_p·(tol·s·C_n/σ_raw)²        (the smaller of the two sides)
    /// ```
    ///
    /// ```
    /// use terrain_observer::DriveParams;
    /// use terrain_observer::terrain::{MonitorParams, Reference, SensorNoise, TerrainMonitor};
    /// let sensors = SensorNoise { counts_per_rev: 4096, encoder_ratio: 1.0, current_noise: 5e-3 };
    /// let p = MonitorParams::from_drive(&DriveParams::<f64>::platform(), sensors, Reference::Relative);
    /// let m = TerrainMonitor::<f64, 1>::new(p)?;
    /// // 4096 counts: one sample's σ_raw is 0.059 in f, the platform's C_n·s about 0.24
    /// let p0 = m.baseline_params().rls.initial_covariance;
    /// assert!((p0 - 0.076).abs() < 0.002, "{p0}");
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn baseline_params(&self) -> BaselineParams<T> {
        self.baseline_params
    }

    /// J_b = (N/g)(r/n)², kg·m² at the motor shaft.
    pub fn body_inertia(&self) -> T {
        self.body_inertia
    }

    /// One period (see the [module docs](self)).
    ///
    /// # Errors
    /// [`Error::NonFinite`] naming `"torque"`, `"speed"` or `"acceleration"` for a
    /// non-finite input, `"sample"` when the arithmetic overflows; the state is then
    /// unchanged.
    pub fn step(&mut self, input: &MonitorInput<T, N>) -> Result<MonitorOutput<T, N>, Error> {
        let all = |a: &[[T; 2]; N]| a.iter().all(|w| w[0].is_finite() && w[1].is_finite());
        if !all(&input.torque) {
            return Err(Error::NonFinite { name: "torque" });
        }
        if !all(&input.speed) {
            return Err(Error::NonFinite { name: "speed" });
        }
        if let Some(a) = &input.acceleration {
            if !all(a) {
                return Err(Error::NonFinite {
                    name: "acceleration",
                });
            }
        }
        if let Some(r) = input.yaw_rate {
            finite(r, "yaw_rate")?;
        }
        let mut next = *self;
        let out = next.advance(input)?;
        *self = next;
        Ok(out)
    }

    fn advance(&mut self, input: &MonitorInput<T, N>) -> Result<MonitorOutput<T, N>, Error> {
        let mut out = MonitorOutput {
            wheels: [[WheelTerrain::default(); 2]; N],
        };
        let mut check = T::zero();
        let scrub = self.scrub(input.yaw_rate);
        for axle in 0..N {
            let compensated = self.take_out_body(axle, input, scrub, &mut out.wheels[axle]);
            let speed = input.speed[axle];
            let (ready, residual) = if self.params.reference == Reference::Relative {
                let b = self.baselines[axle].step(compensated, speed)?;
                (b.phase == BaselinePhase::Ready, b.residual)
            } else {
                (true, compensated)
            };
            for side in 0..2 {
                let sample = WheelSample {
                    compensated: compensated[side],
                    residual: residual[side],
                    speed: speed[side],
                    ready,
                };
                let o = &mut out.wheels[axle][side];
                self.wheel(axle, side, &sample, o)?;
                check += (o.raw + o.coefficient + o.evidence + o.body_torque + o.baseline)
                    + o.scrub_torque
                    + (o.standard_error + o.confidence);
            }
        }
        if !check.is_finite() {
            return Err(Error::NonFinite { name: "sample" });
        }
        Ok(out)
    }

    /// Q T_ψ, the scrub the right wheels carry more and the left less, from the yaw rate
    /// (0 without scrub settings; a missing sample holds the last Q ψ̇, with Q ψ̈ = 0, and
    /// the yaw filter does not advance).
    fn scrub(&mut self, yaw_rate: Option<T>) -> T {
        match (&self.params.scrub, yaw_rate) {
            (Some(p), Some(r)) => {
                let s = self.yaw.peek(r);
                self.yaw.commit(&s);
                p.torque(s.value, s.derivative)
            }
            (Some(p), None) => p.torque(self.yaw.output(), T::zero()),
            (None, _) => T::zero(),
        }
    }

    /// Step 1: the body's motion taken out of axle `axle`'s torques:
    /// T_c = T̂ − J_b·Q ω̇ ± Q T_ψ (+ left, − right).
    fn take_out_body(
        &mut self,
        axle: usize,
        input: &MonitorInput<T, N>,
        scrub: T,
        out: &mut [WheelTerrain<T>; 2],
    ) -> [T; 2] {
        let mut compensated = [T::zero(); 2];
        for side in 0..2 {
            let run = &mut self.wheels[axle][side];
            let s = run.acceleration.peek(input.speed[axle][side]);
            run.acceleration.commit(&s);
            let acc = match &input.acceleration {
                Some(a) => {
                    let u = a[axle][side];
                    let y = run.reference_filter.peek(u);
                    run.reference_filter.commit(u, y);
                    y
                }
                None => s.derivative,
            };
            let o = &mut out[side];
            o.acceleration = acc;
            o.body_torque = self.body_inertia * acc;
            o.scrub_torque = if side == 0 { scrub } else { -scrub };
            compensated[side] = input.torque[axle][side] - o.body_torque + o.scrub_torque;
        }
        compensated
    }

    /// The datasheet's worst-case error of f̂ at speed `w` with f̂ = `f_ds`:
    /// tol·s·(B_n|ω| + C_n) + tol_K·(|f̂| + s·(B_n|ω| + C_n)).
    fn datasheet_spread(&self, side: usize, w: T, f_ds: T) -> T {
        let [fb, fc] = self.friction_f[side];
        let friction = fb * w.abs() + fc;
        self.params.datasheet_tolerance * friction
            + self.params.torque_constant_tolerance * (f_ds.abs() + friction)
    }

    /// One wheel's steps 2–5 (see the [module docs](self)).
    fn wheel(
        &mut self,
        axle: usize,
        side: usize,
        x: &WheelSample<T>,
        o: &mut WheelTerrain<T>,
    ) -> Result<(), Error> {
        let p = self.params;
        let relative = p.reference == Reference::Relative;
        let datasheet_f = self.scale * x.compensated;
        // the datasheet's error, where f̂ stands on the datasheet this period
        let on_datasheet = p.reference == Reference::Datasheet || (relative && !x.ready);
        let spread = if on_datasheet {
            self.datasheet_spread(side, x.speed, datasheet_f)
        } else {
            T::zero()
        };
        let start = p.classes.nearest(p.start_coefficient) as u8;
        let just_ready = relative && x.ready && !self.wheels[axle][side].was_ready;
        if just_ready {
            let f_ds = self.wheels[axle][side].smoothing.output();
            let spread_ds = self.datasheet_spread(side, x.speed, f_ds);
            self.wheels[axle][side].resolve_start(&p, f_ds, spread_ds);
        }
        let run = &mut self.wheels[axle][side];
        // 2. the reference
        let (raw, reference) = match p.reference {
            Reference::Relative if x.ready => (
                p.start_coefficient + self.scale * x.residual + run.anchor,
                Reference::Relative,
            ),
            Reference::Identified => (datasheet_f, Reference::Identified),
            _ => (datasheet_f, Reference::Datasheet),
        };
        o.raw = raw;
        o.reference = reference;
        o.baseline = if reference == Reference::Relative {
            x.compensated - x.residual
        } else {
            T::zero()
        };
        if just_ready {
            // the start ground reads f₀ (+ a) by construction: the verdict goes on from it
            run.smoothing.set_output(raw)?;
            run.detector.start(run.start_class);
        }
        // 3. the estimate and its standard error
        let f_bar = run.smoothing.peek(raw);
        run.smoothing.commit(raw, f_bar);
        let sm = self.noise[side].smoothed;
        let model = p.model_uncertainty;
        let mut var = sm * sm + model * model;
        if reference == Reference::Datasheet {
            var += spread * spread / c(3.0);
        }
        let sigma = var.sqrt();
        // 4. the class
        let moving = x.speed.abs() >= p.min_speed;
        let accelerating =
            self.inertia_error[side] * o.acceleration.abs() > p.acceleration_share * p.min_shift;
        let hold = Hold::of(moving, relative && !x.ready, accelerating);
        let learning = hold == Hold::Learning;
        let before = run
            .detector
            .state()
            .class
            .or(if learning { Some(start) } else { None });
        let hold = run.classify(&p, hold, raw, f_bar, self.settle_samples);
        // 5. a start resolved by a change of ground
        if relative && x.ready && moving {
            if let Some(shift) = run.reanchor(&p, f_bar, sigma, self.anchor_samples)? {
                o.raw = raw + shift;
            }
        }
        let f_now = run.smoothing.output();
        // while the baseline learns, the class is the start ground's, as assumed
        let class = run
            .detector
            .state()
            .class
            .or(if learning { Some(start) } else { None });
        run.ambiguous |= learning;
        o.coefficient = f_now;
        o.standard_error = sigma;
        o.class = class;
        o.hold = hold;
        o.ambiguous = run.ambiguous;
        o.evidence = run.detector.evidence();
        o.changed = class != before;
        o.confidence = confidence(
            &p.classes,
            class,
            f_now,
            sigma,
            run.ambiguous,
            p.confidence_cap,
        );
        Ok(())
    }
}

/// P(f in class `class`'s range | f ~ N(f̄, σ̂²)), at most `cap` while ambiguous; 0 without
/// a class.
fn confidence<T: Real>(
    classes: &TerrainClasses<T>,
    class: Option<u8>,
    f_bar: T,
    sigma: T,
    ambiguous: bool,
    cap: T,
) -> T {
    let Some(k) = class else {
        return T::zero();
    };
    let r = classes.range(usize::from(k));
    let pk = normal_cdf((r.high - f_bar) / sigma) - normal_cdf((r.low - f_bar) / sigma);
    if ambiguous { pk.min(cap) } else { pk }
}

/// One wheel's inputs to steps 2–5.
struct WheelSample<T> {
    /// T_c, N·m
    compensated: T,
    /// T_c − φᵀθ (Relative, ready), else T_c, N·m
    residual: T,
    /// ω, rad/s
    speed: T,
    /// whether the reference stands (the baseline is ready, or no baseline)
    ready: bool,
}

impl<T: Real> WheelRun<T> {
    /// Step 5 (when the baseline becomes ready): the datasheet's f̄ ± spread against the classes:
    /// ambiguous if it reaches any class but the start's; if it does not reach the start's
    /// class, the datasheet rules the start ground out, and the wheel stands on the
    /// datasheet's f̄ (a = f̄ − f₀) until its ground changes.
    fn resolve_start(&mut self, p: &MonitorParams<T>, f_ds: T, spread: T) {
        let start = p.classes.nearest(p.start_coefficient);
        let (lo, hi) = (f_ds - spread, f_ds + spread);
        let reaches = |k: usize| {
            let r = p.classes.range(k);
            r.low < hi && r.high > lo
        };
        self.ambiguous = (0..p.classes.len()).any(|k| k != start && reaches(k));
        self.start_class = start as u8;
        if !reaches(start) {
            self.anchor = f_ds - p.start_coefficient;
            self.ambiguous = true;
            self.off_start = true;
            self.start_class = p.classes.nearest(f_ds) as u8;
        }
        self.was_ready = true;
    }

    /// Step 4: the first verdict after `settle` samples, then the detector; returns the hold.
    fn classify(
        &mut self,
        p: &MonitorParams<T>,
        hold: Hold,
        raw: T,
        f_bar: T,
        settle: u32,
    ) -> Hold {
        if hold == Hold::None {
            self.settled = self.settled.saturating_add(1);
            let Some(before) = self.detector.state().class else {
                if self.settled >= settle {
                    self.detector.start(p.classes.nearest(f_bar) as u8);
                    return Hold::None;
                }
                return Hold::Settling;
            };
            let up = self.detector.update(raw);
            let top = (p.classes.len() - 1) as u8;
            if up
                && p.reference == Reference::Relative
                && self.detector.state().class == Some(top)
                && before != top
            {
                // up into the top class: the start was not that high
                self.ambiguous = false;
            }
        } else if hold != Hold::Slow {
            self.settled = 0;
        }
        hold
    }

    /// Step 5: below every ground (f̄ + 3σ̂ < floor), or a wheel that started off the start
    /// ground now classed below its start or 2Δ_min below the level it stood on
    /// (f₀ + a): once that has held for `settle` samples, the
    /// wheel is on the start ground, a ← a + f₀ − f̄. Returns the shift when it re-anchors.
    fn reanchor(
        &mut self,
        p: &MonitorParams<T>,
        f_bar: T,
        sigma: T,
        settle: u32,
    ) -> Result<Option<T>, Error> {
        let dropped = self.off_start
            && (self
                .detector
                .state()
                .class
                .is_some_and(|k| k < self.start_class)
                || f_bar < p.start_coefficient + self.anchor - c::<T>(2.0) * p.min_shift);
        if f_bar + c::<T>(3.0) * sigma < p.floor || dropped {
            self.below = self.below.saturating_add(1);
        } else {
            self.below = 0;
        }
        if self.below < settle {
            return Ok(None);
        }
        self.below = 0;
        let shift = p.start_coefficient - f_bar;
        self.anchor += shift;
        self.smoothing.set_output(p.start_coefficient)?;
        self.detector
            .start(p.classes.nearest(p.start_coefficient) as u8);
        self.ambiguous = false;
        self.off_start = false;
        Ok(Some(shift))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::DriveParams;
    use approx::assert_relative_eq;

    fn params<T: Real>(reference: Reference) -> MonitorParams<T> {
        let sensors = SensorNoise {
            counts_per_rev: 16384,
            encoder_ratio: T::one(),
            current_noise: c(5e-3),
        };
        MonitorParams::from_drive(&DriveParams::platform(), sensors, reference)
    }

    fn torque<T: Real>(f: f64) -> T {
        c(f * 13.0 * 0.05 / 10.0)
    }

    /// The body's inertia torque J_b·Q ω̇ a rolling torque observer (G = 10 rad/s, Tustin)
    /// shows while the wheel's speed changes.
    struct Body {
        q: LowPass<f64>,
        sign: LowPass<f64>,
        jb: f64,
    }

    impl Body {
        fn new() -> Self {
            Self {
                q: LowPass::new(10.0, 1e-3, Discretisation::Tustin).unwrap(),
                sign: LowPass::new(10.0, 1e-3, Discretisation::Tustin).unwrap(),
                jb: 13.0 / 9.81 * 2.5e-5,
            }
        }

        fn torque(&mut self, w: f64) -> f64 {
            let y = self.q.step(w).unwrap();
            self.jb * 10.0 * (w - y)
        }

        /// Q sgn_ε(ω): how a Coulomb error enters the observer's estimate.
        fn coulomb(&mut self, w: f64) -> f64 {
            let s = crate::friction::SmoothSign::new(0.5).at(w);
            self.sign.step(s).unwrap()
        }
    }

    fn input<T: Real>(fl: f64, fr: f64, w: f64) -> MonitorInput<T, 1> {
        MonitorInput {
            torque: [[torque(fl), torque(fr)]],
            speed: [[c(w), c(w)]],
            acceleration: None,
            yaw_rate: None,
        }
    }

    fn identified_wheels_read_their_ground<T: Real>() {
        let mut m = TerrainMonitor::<T, 1>::new(params(Reference::Identified)).unwrap();
        let mut out = m.step(&input(0.015, 0.015, 60.0)).unwrap();
        for _ in 0..2000 {
            out = m.step(&input(0.015, 0.015, 60.0)).unwrap();
        }
        assert_eq!(out.wheels[0][0].class, Some(0));
        assert_relative_eq!(
            out.wheels[0][0].coefficient,
            c::<T>(0.015),
            max_relative = c::<T>(1e-3)
        );
        let mut at = None;
        for k in 0..1000 {
            out = m.step(&input(0.015, 0.25, 60.0)).unwrap();
            if out.wheels[0][1].changed && at.is_none() {
                at = Some(k);
            }
        }
        let [[l, r]] = out.wheels;
        assert_eq!((l.class, r.class), (Some(0), Some(1)));
        assert!(at.unwrap() < 100, "{at:?}");
        assert_eq!(r.reference, Reference::Identified);
    }

    #[test]
    fn identified_wheels_read_their_ground_in_both_precisions() {
        identified_wheels_read_their_ground::<f64>();
        identified_wheels_read_their_ground::<f32>();
    }

    #[test]
    fn the_body_inertia_is_the_mass_the_load_implies() {
        let m = TerrainMonitor::<f64, 1>::new(params(Reference::Identified)).unwrap();
        // (13/9.81)·(0.005)²
        assert_relative_eq!(m.body_inertia(), 13.0 / 9.81 * 2.5e-5, max_relative = 1e-12);
    }

    #[test]
    fn a_ramp_of_the_body_alone_reads_as_the_ground_under_it() {
        // the observer sees the cement plus the body's inertia torque during a 0.5 s ramp
        let mut m = TerrainMonitor::<f64, 1>::new(params(Reference::Identified)).unwrap();
        let mut body = Body::new();
        let mut worst: f64 = 0.0;
        for k in 0..1500 {
            let t = k as f64 * 1e-3;
            let (w, a) = if t < 0.5 {
                (120.0 * t, 120.0)
            } else {
                (60.0, 0.0)
            };
            let tau = torque::<f64>(0.015) + body.torque(w);
            // the reference's acceleration: the monitor passes it through the observer's Q
            let out = m
                .step(&MonitorInput {
                    torque: [[tau, tau]],
                    speed: [[w, w]],
                    acceleration: Some([[a, a]]),
                    yaw_rate: None,
                })
                .unwrap();
            if t > 0.2 {
                worst = worst.max((out.wheels[0][0].coefficient - 0.015).abs());
            }
        }
        // uncompensated it would read 0.015 + s·J_b·120 = 0.076
        assert!(worst < 0.01, "{worst}");
    }

    #[test]
    fn the_scrub_of_a_yawing_body_is_taken_out_of_both_sides() {
        // a skid-steer on cement (f 0.015) swinging its heading at 0.5 Hz, ±0.02 rad/s: the
        // right wheels carry k_ψ ψ̇ more, the left ones as much less (through the observer's Q)
        let scrub = ScrubParams {
            rate: 0.16,
            limit: 0.016,
            inertia: 0.0,
        };
        let run = |with: bool| {
            let p = MonitorParams {
                scrub: with.then_some(scrub),
                ..params(Reference::Identified)
            };
            let mut m = TerrainMonitor::<f64, 2>::new(p).unwrap();
            let mut q = LowPass::new(10.0, 1e-3, Discretisation::Tustin).unwrap();
            let mut worst: f64 = 0.0;
            let mut right = 0usize;
            for k in 0..4000 {
                let yaw = 0.02 * (core::f64::consts::PI * k as f64 * 1e-3).sin();
                let t = q.step(scrub.torque(yaw, 0.0)).unwrap();
                let base = torque::<f64>(0.015);
                let out = m
                    .step(&MonitorInput {
                        torque: [[base - t, base + t]; 2],
                        speed: [[60.0; 2]; 2],
                        acceleration: None,
                        yaw_rate: Some(yaw),
                    })
                    .unwrap();
                if k > 1000 {
                    for w in out.wheels.iter().flatten() {
                        worst = worst.max((w.coefficient - 0.015).abs());
                        right += usize::from(w.class == Some(0));
                    }
                }
            }
            (worst, right)
        };
        let (with, right) = run(true);
        assert!(with < 2e-3, "{with}");
        assert_eq!(right, 4 * 2999);
        // without it the swing is s·k_ψ·0.02 ≈ 0.05 in f (3.2 mN·m on a wheel of 13 N)
        let (without, _) = run(false);
        assert!(without > 0.04, "{without}");
    }

    #[test]
    fn a_missing_yaw_sample_holds_the_last_filtered_scrub() {
        let scrub = ScrubParams {
            rate: 0.16,
            limit: 0.016,
            inertia: 0.01,
        };
        let p = MonitorParams {
            scrub: Some(scrub),
            ..params(Reference::Identified)
        };
        let mut m = TerrainMonitor::<f64, 2>::new(p).unwrap();
        let mut i = MonitorInput {
            torque: [[torque::<f64>(0.015); 2]; 2],
            speed: [[60.0; 2]; 2],
            acceleration: None,
            yaw_rate: Some(0.0),
        };
        // nothing before the first sample
        i.yaw_rate = None;
        assert_eq!(m.step(&i).unwrap().wheels[0][0].scrub_torque, 0.0);
        i.yaw_rate = Some(0.02);
        for _ in 0..2000 {
            m.step(&i).unwrap();
        }
        let held = m.step(&i).unwrap().wheels[0][0].scrub_torque;
        approx::assert_relative_eq!(held, scrub.torque(0.02, 0.0), max_relative = 1e-6);
        i.yaw_rate = None;
        let first = m.step(&i).unwrap().wheels[0][0].scrub_torque;
        approx::assert_relative_eq!(first, held, max_relative = 1e-6);
        for _ in 0..5 {
            let out = m.step(&i).unwrap();
            assert_eq!(out.wheels[0][0].scrub_torque, first);
            assert_eq!(out.wheels[0][1].scrub_torque, -first);
        }
    }

    #[test]
    fn a_yaw_rate_without_scrub_settings_changes_nothing() {
        let mut plain = TerrainMonitor::<f64, 1>::new(params(Reference::Relative)).unwrap();
        let mut given = plain;
        for k in 0..3000 {
            let w = (k as f64 * 0.05).min(60.0);
            let mut i = input::<f64>(0.015, 0.2, w);
            let a = plain.step(&i).unwrap();
            i.yaw_rate = Some(0.3);
            assert_eq!(given.step(&i).unwrap(), a);
        }
    }

    #[test]
    fn a_refused_sample_changes_nothing() {
        let mut m = TerrainMonitor::<f64, 2>::new(params(Reference::Relative)).unwrap();
        let good = MonitorInput {
            torque: [[0.01; 2]; 2],
            speed: [[50.0; 2]; 2],
            acceleration: None,
            yaw_rate: None,
        };
        for _ in 0..10 {
            m.step(&good).unwrap();
        }
        let before = m;
        let mut bad = good;
        bad.speed[1][0] = f64::NAN;
        assert_eq!(m.step(&bad), Err(Error::NonFinite { name: "speed" }));
        bad = good;
        bad.torque[0][1] = f64::INFINITY;
        assert_eq!(m.step(&bad), Err(Error::NonFinite { name: "torque" }));
        bad = good;
        bad.acceleration = Some([[0.0, f64::NAN], [0.0, 0.0]]);
        assert_eq!(
            m.step(&bad),
            Err(Error::NonFinite {
                name: "acceleration"
            })
        );
        bad = good;
        bad.yaw_rate = Some(f64::NAN);
        assert_eq!(m.step(&bad), Err(Error::NonFinite { name: "yaw_rate" }));
        bad = good;
        bad.torque[0][0] = 1e308;
        assert_eq!(m.step(&bad), Err(Error::NonFinite { name: "sample" }));
        assert_eq!(m, before);
    }

    /// The observer of a motor with more friction than its datasheet reads it on the start
    /// cement as `bias` more; the relative reference takes it out.
    fn drive_relative(bias: [f64; 2], start: [f64; 2], then: [f64; 2]) -> MonitorOutput<f64, 1> {
        let mut m = TerrainMonitor::<f64, 1>::new(params(Reference::Relative)).unwrap();
        let mut body = Body::new();
        let mut out = m.step(&input(0.0, 0.0, 0.0)).unwrap();
        for k in 0..6000 {
            let t = k as f64 * 1e-3;
            let w = 120.0 * t.min(0.5);
            let f = if t < 3.0 { start } else { then };
            // every constant torque enters the estimate as Q sgn_ε(ω) does
            let q = body.coulomb(w);
            let mut i = input(f[0] * q, f[1] * q, w);
            let b = body.torque(w);
            i.torque[0][0] += bias[0] * q + b;
            i.torque[0][1] += bias[1] * q + b;
            out = m.step(&i).unwrap();
        }
        out
    }

    #[test]
    fn the_relative_reference_takes_out_the_motors_bias() {
        // 12 mN·m of friction error on the left: +0.18 in f on the datasheet
        let out = drive_relative([0.012, -0.005], [0.015, 0.015], [0.015, 0.25]);
        let [[l, r]] = out.wheels;
        assert_eq!(l.reference, Reference::Relative);
        assert_eq!((l.class, r.class), (Some(0), Some(1)));
        assert!((l.coefficient - 0.015).abs() < 0.005, "{}", l.coefficient);
        assert!((r.coefficient - 0.25).abs() < 0.01, "{}", r.coefficient);
        // the right wheel went up out of the start class: resolved
        assert!(!r.ambiguous);
    }

    /// The left wheel on sand of `f_sand` from the start to 3 s, then on cement; the right on
    /// cement throughout (f 0.015); `during` sees both wheels from 1.5 s to 3 s. Returns the
    /// left wheel at 6 s.
    fn start_on_sand(
        f_sand: f64,
        mut during: impl FnMut(&WheelTerrain<f64>, &WheelTerrain<f64>),
    ) -> WheelTerrain<f64> {
        let mut m = TerrainMonitor::<f64, 1>::new(params(Reference::Relative)).unwrap();
        let mut body = Body::new();
        let mut out = m.step(&input(0.0, 0.0, 0.0)).unwrap();
        let mut seen = 0;
        for k in 0..6000 {
            let t = k as f64 * 1e-3;
            let w = 120.0 * t.min(0.5);
            let fl = if t < 3.0 { f_sand } else { 0.015 };
            let q = body.coulomb(w);
            let mut i = input(fl * q, 0.015 * q, w);
            let b = body.torque(w);
            i.torque[0][0] += b;
            i.torque[0][1] += b;
            out = m.step(&i).unwrap();
            if t > 1.5 && t < 3.0 {
                let [l, r] = out.wheels[0];
                during(&l, &r);
                seen += 1;
            }
        }
        assert_eq!(seen, 1499);
        out.wheels[0][0]
    }

    #[test]
    fn a_start_on_sand_is_ambiguous_until_the_wheel_leaves_it() {
        // f 0.15: the datasheet's interval (about ±0.23 at 60 rad/s) reaches firm, so the
        // wheel reads as the start ground, flagged ambiguous, never confidently
        let l = start_on_sand(0.15, |l, r| {
            assert_eq!(l.class, Some(0), "{l:?}");
            assert!(l.ambiguous && l.confidence <= 0.5, "{l:?}");
            assert_eq!(r.class, Some(0), "{r:?}");
        });
        // it re-anchored on the start ground when it met cement
        assert_eq!(l.class, Some(0));
        assert!(!l.ambiguous);
        assert!((l.coefficient - 0.015).abs() < 0.01, "{}", l.coefficient);
    }

    #[test]
    fn a_start_the_datasheet_rules_out_stands_on_the_datasheet_until_the_wheel_leaves_it() {
        // f 0.3: the interval does not reach firm, so the wheel reads loose, ambiguous, on
        // the datasheet's f̄; when it drops onto cement it re-anchors on the start ground
        let l = start_on_sand(0.3, |l, r| {
            assert_eq!(l.class, Some(1), "{l:?}");
            assert!(l.ambiguous && l.confidence <= 0.5, "{l:?}");
            assert!((l.coefficient - 0.3).abs() < 0.02, "{l:?}");
            assert_eq!(r.class, Some(0), "{r:?}");
        });
        assert_eq!(l.class, Some(0));
        assert!(!l.ambiguous);
        assert!((l.coefficient - 0.015).abs() < 0.01, "{}", l.coefficient);
    }

    #[test]
    fn the_baseline_prior_weighs_the_datasheet_tolerance_against_one_samples_noise() {
        let p = params::<f64>(Reference::Relative);
        let m = TerrainMonitor::<f64, 1>::new(p).unwrap();
        let s = m.scale;
        let expect = (0..2)
            .map(|i| {
                let r = 0.3 * s * p.motors[i].coulomb_friction / m.noise(i).raw;
                0.05 * r * r
            })
            .fold(f64::INFINITY, f64::min);
        let b = m.baseline_params();
        assert_relative_eq!(b.rls.initial_covariance, expect, max_relative = 1e-12);
        assert_relative_eq!(b.rls.max_covariance, expect, max_relative = 1e-12);
        // None keeps the given covariance; a prior of 0 is refused by name
        let given = MonitorParams {
            baseline_prior: None,
            ..p
        };
        let m = TerrainMonitor::<f64, 1>::new(given).unwrap();
        assert_eq!(m.baseline_params().rls.initial_covariance, 100.0);
        let zero = MonitorParams {
            baseline_prior: Some(0.0),
            ..p
        };
        assert_eq!(
            TerrainMonitor::<f64, 1>::new(zero).unwrap_err(),
            Error::NonPositive {
                name: "baseline_prior"
            }
        );
    }

    #[test]
    fn no_verdict_is_taken_near_standstill() {
        let mut m = TerrainMonitor::<f64, 1>::new(params(Reference::Identified)).unwrap();
        for _ in 0..1000 {
            let out = m.step(&input(0.25, 0.25, 1.0)).unwrap();
            assert_eq!(out.wheels[0][0].hold, Hold::Slow);
            assert_eq!(out.wheels[0][0].class, None);
        }
    }

    #[test]
    fn the_normal_distribution_is_right_to_its_approximation() {
        assert_relative_eq!(normal_cdf(0.0_f64), 0.5, epsilon = 1e-7);
        assert_relative_eq!(normal_cdf(1.959_964_f64), 0.975, epsilon = 1e-6);
        assert_relative_eq!(normal_cdf(-1.0_f64), 0.158_655_25, epsilon = 1e-6);
    }
}
