//! The settings of a [`DriveController`](super::DriveController): one nominal motor per wheel,
//! the robot's geometry, one sample time, and the tuning knobs; every constant the parts need
//! is derived from them.
//!
//! ```text
//! nominal motor (R, L, Kv, Kt, B, C, J)  ──► observer:     Kt_n, J_n          (+ G, method)
//!                                        ──► friction:     B_n, C_n           (+ ε)
//!                                        ──► feedforward:  R_n / Kt_n          (V per N·m)
//!                                        ──► fault model:  R_n, Kv_n
//! geometry (r, n, L, N)                  ──► kinematics, terrain coefficient
//! sample time Ts                         ──► every part
//! ```

use crate::discretise::Discretisation;
use crate::drive::fault::FaultParams;
use crate::drive::heading::{HeadingLag, HeadingParams};
use crate::drive::side::SideParams;
use crate::drive::slip::SlipParams;
use crate::error::{Error, non_negative, positive};
use crate::friction::Friction;
use crate::geometry::Geometry;
use crate::geometry::Side;
use crate::gyro::GyroParams;
use crate::ident::baseline::BaselineParams;
use crate::motor::MotorParams;
use crate::observer::torque::ObserverParams;
use crate::real::{Real, c};
use crate::rls::RlsParams;
use crate::speed::SpeedParams;
use crate::terrain::{MonitorParams, Reference, SensorNoise, TerrainClasses, TerrainParams};
use crate::torque_diff::{ErrorMode, TorqueDiffParams};

/// The rolling torque observers' tuning (the same on both wheels).
///
/// ```
/// use terrain_observer::{Discretisation, ObserverTuning};
/// let t = ObserverTuning { cutoff: 10.0_f64, method: Discretisation::Tustin, friction_epsilon: 0.5, remove_coulomb: true };
/// assert!(t.validate().is_ok());
/// assert!(ObserverTuning { friction_epsilon: -1.0, ..t }.validate().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ObserverTuning<T> {
    /// Cut-off G of the Q-filter, rad/s.
    pub cutoff: T,
    /// How G/(s+G) is discretised.
    pub method: Discretisation,
    /// Half-width ε of the Coulomb term's smooth sign, rad/s.
    pub friction_epsilon: T,
    /// Whether the nominal Coulomb friction C_n is removed (the viscous B_n always is).
    pub remove_coulomb: bool,
}

/// The PI speed loops' tuning (the same on both wheels).
///
/// ```
/// use terrain_observer::SpeedTuning;
/// let t = SpeedTuning { kp: 0.15_f64, ki: 3.0, voltage_min: -12.0, voltage_max: 12.0, load_feedforward: true };
/// assert!(t.validate().is_ok());
/// assert!(SpeedTuning { voltage_max: -12.0, ..t }.validate().is_err());
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SpeedTuning<T> {
    /// Proportional gain Kp, V/(rad/s).
    pub kp: T,
    /// Integral gain Ki, V/rad.
    pub ki: T,
    /// Lowest voltage, V.
    pub voltage_min: T,
    /// Highest voltage, V.
    pub voltage_max: T,
    /// Whether the observed load torque is fed forward with R_n/Kt_n.
    pub load_feedforward: bool,
}

impl<T: Real> ObserverTuning<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::NonPositive`] naming `"cutoff"`; [`Error::NonFinite`]
    /// or [`Error::Negative`] naming `"friction_epsilon"`.
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.cutoff, "cutoff")?;
        non_negative(self.friction_epsilon, "friction_epsilon")?;
        Ok(())
    }
}

impl<T: Real> SpeedTuning<T> {
    /// Checks every field.
    ///
    /// # Errors
    /// [`Error::NonFinite`] or [`Error::Negative`] naming `"kp"` or `"ki"`;
    /// [`Error::NonFinite`] naming a limit; [`Error::OutOfRange`] naming `"voltage_max"` if it
    /// is not above `voltage_min`.
    pub fn validate(&self) -> Result<(), Error> {
        SpeedParams {
            kp: self.kp,
            ki: self.ki,
            feedforward: T::zero(),
            voltage_min: self.voltage_min,
            voltage_max: self.voltage_max,
        }
        .validate()
    }
}

/// Settings of a [`DriveController`](super::DriveController) (see the [module docs](self)).
///
/// Build it with [`DriveParams::new`] from the robot's geometry, its two nominal motors and
/// the control period, then change any tuning field;
/// [`platform`](DriveParams::platform) is the simulated platform's.
///
/// ```
/// use terrain_observer::{DriveParams, Geometry, MotorParams, Side, Wheel};
/// let geometry = Geometry { wheel: Wheel { radius: 0.05, gear_ratio: 10.0, normal_load: 13.0 }, half_track: 0.1 };
/// let mut p = DriveParams::new(geometry, MotorParams::<f64>::platform_motor_1(), MotorParams::platform_motor_2(), 1e-3)?;
/// p.observer.cutoff = 20.0;
/// // every derived constant follows the one nominal motor per wheel
/// assert_eq!(p.speed_params(Side::Left).feedforward, 8.062 / 0.1196);
/// assert_eq!(p.observer_params(Side::Right).inertia, 6.0825e-4);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct DriveParams<T> {
    /// The control period Ts, s: every part runs at it.
    pub sample_time: T,
    /// The robot's wheels and track.
    pub geometry: Geometry<T>,
    /// The nominal motor of each wheel, (left, right): what the controller believes it drives.
    pub motors: [MotorParams<T>; 2],
    /// The observers' filter.
    pub observer: ObserverTuning<T>,
    /// The speed loops.
    pub speed: SpeedTuning<T>,
    /// Terrain classification thresholds (the same on both wheels).
    pub terrain: TerrainParams<T>,
    /// The torque-difference controller.
    pub torque: TorqueDiffParams<T>,
    /// Speed scheduling of the correction: the motor speed ω₀ (rad/s) at which the torque
    /// controller's gains were tuned, or `None` for none (the paper). The reductions are scaled
    /// by |v*|·n/r / ω₀, because the speed difference that cancels a slip s is s·ω: a fixed
    /// gain tuned at one speed over-corrects below it and under-corrects above it. `None`
    /// beside a slip model, which sets the correction at every speed
    /// ([`validate`](Self::validate) refuses it there).
    pub correction_reference_speed: Option<T>,
    /// Sensor-fault detection and the fall-back to plain speed control.
    pub fault: FaultParams<T>,
    /// Online identification of each wheel's torque baseline (beyond the paper; `None`: the
    /// paper's law on the raw estimates).
    pub baseline: Option<BaselineParams<T>>,
    /// The heading memory and its loop (beyond the paper; `None`: none).
    pub heading: Option<HeadingParams<T>>,
    /// The correction from a traction model instead of the PD gain (beyond the paper; `None`:
    /// the paper's u = Kp|ΔT| + D with the speed scheduling above).
    pub slip: Option<SlipParams<T>>,
    /// Several axles, robust mode: the side memory that names the side the ground changed
    /// under from the wheels of a side that disagree ([`side`](crate::drive::side); `None`:
    /// the side the filtered difference points to, outside its noise band). It needs a
    /// baseline ([`validate`](Self::validate) refuses it without one) and several axles (a
    /// two-wheel drive refuses it when built). A file without it loads as `None`.
    #[cfg_attr(feature = "serde", serde(default))]
    pub side: Option<SideParams<T>>,
    /// A yaw-rate gyro's heading for the heading loop's memory in place of the encoders'
    /// ([`gyro`](crate::gyro); needs `heading`; `None`: no gyro, the sensorless heading). A
    /// file without it loads as `None`.
    #[cfg_attr(feature = "serde", serde(default))]
    pub gyro: Option<GyroParams<T>>,
}

/// The robust modes' speed-loop design (`drive::design::speed_tuning`): ω_s, rad/s.
const ROBUST_SPEED_BANDWIDTH: f64 = 14.0;
/// The robust modes' speed-loop design: ζ_s.
const ROBUST_SPEED_DAMPING: f64 = 1.5;

impl<T: Real> DriveParams<T> {
    /// Settings for a robot with `geometry`, nominal motors `left_motor` and `right_motor`
    /// and control period `sample_time` (s), with the default tuning below; validated.
    ///
    /// | knob | default |
    /// |---|---|
    /// | observer | G = 10 rad/s, Tustin, Coulomb removed with ε = 0.5 rad/s |
    /// | speed loops | Kp = 0.15 V·s/rad, Ki = 3 V/rad, ±12 V, load feedforward R_n/Kt_n |
    /// | terrain | firm below f̂ = 0.06, loose above 0.12, dwell 0.1 s, no verdict below 5 rad/s |
    /// | torque difference | δ = 3 mN·m, Kp = 800 (rad/s)/(N·m), Kd = 5, τ_d = 20 ms, u_max = 40 rad/s, k_high = 0.85, k_low = 0.15, [`ErrorMode::Paper`] |
    /// | scheduling | ω₀ = 60 rad/s |
    /// | faults | r_max = 6 rad/s (G_r = 5 rad/s), T_max = 0.1 N·m, hold 0.5 s |
    ///
    /// The defaults are the simulated platform's tuning (see
    /// [`platform`](Self::platform) for how they were derived); the
    /// torque-difference gains in particular depend on the ground and the speed, so retune
    /// them for another robot.
    ///
    /// # Errors
    /// See [`validate`](Self::validate).
    pub fn new(
        geometry: Geometry<T>,
        left_motor: MotorParams<T>,
        right_motor: MotorParams<T>,
        sample_time: T,
    ) -> Result<Self, Error> {
        let p = Self::with_default_tuning(geometry, left_motor, right_motor, sample_time);
        p.validate()?;
        Ok(p)
    }

    /// [`new`](Self::new) without the validation (for presets known to be valid).
    pub(crate) fn with_default_tuning(
        geometry: Geometry<T>,
        left_motor: MotorParams<T>,
        right_motor: MotorParams<T>,
        sample_time: T,
    ) -> Self {
        Self {
            sample_time,
            geometry,
            motors: [left_motor, right_motor],
            observer: ObserverTuning {
                cutoff: c(10.0),
                method: Discretisation::Tustin,
                friction_epsilon: c(0.5),
                remove_coulomb: true,
            },
            speed: SpeedTuning {
                kp: c(0.15),
                ki: c(3.0),
                voltage_min: c(-12.0),
                voltage_max: c(12.0),
                load_feedforward: true,
            },
            terrain: TerrainParams {
                firm_below: c(0.06),
                loose_above: c(0.12),
                min_dwell: c(0.1),
                min_speed: c(5.0),
            },
            torque: TorqueDiffParams {
                dead_band: c(0.003),
                kp: c(800.0),
                kd: c(5.0),
                derivative_time_constant: c(0.02),
                output_limit: c(40.0),
                k_high: c(0.85),
                k_low: c(0.15),
                mode: ErrorMode::Paper,
            },
            correction_reference_speed: Some(c(60.0)),
            fault: FaultParams {
                speed_residual_limit: Some(c(6.0)),
                speed_residual_fraction: T::zero(),
                residual_cutoff: c(5.0),
                torque_limit: Some(c(0.1)),
                hold_time: c(0.5),
            },
            baseline: None,
            heading: None,
            slip: None,
            side: None,
            gyro: None,
        }
    }

    /// The robust mode: these settings with the baseline identification and the heading loop
    /// on at their defaults ([`baseline_default`](Self::baseline_default),
    /// [`heading_default`](Self::heading_default)), the correction from the traction model
    /// `slip` (the curves of the robot's loose and firm ground: the library cannot know them,
    /// so the caller gives them, measured on its grounds; the simulator's are
    /// `sim::ground::slip_params`) in place of the speed scheduling (which the slip model
    /// makes redundant: `correction_reference_speed` `None`), the speed loops designed with the heading loop on the drive's linear
    /// model ([`drive::design`](crate::drive::design), from these settings' nominal motors;
    /// set `speed` after this call for gains of your own), and the fault check's speed
    /// residual allowed to grow by 5 % of the speed (`FaultParams::speed_residual_fraction`:
    /// a datasheet-level Kv or driver error, not a sensor fault). The paper's dead band and
    /// split stay the same inside it.
    ///
    /// ```text
    /// speed loops:   speed_tuning(ω_s = 14 rad/s, ζ_s = 1.5), the gyro mode's
    ///                (platform: Kp = 1.58 V·s/rad, Ki = 8.08 V/rad)
    /// heading loop:  ω_h = 3 rad/s, ζ = 1
    /// closed loop:   every pole real (ζ = 1), the slowest at 2.6 rad/s; ζ ≥ 0.83 over the
    ///                datasheet's corners (R ±10 %, Kt = Kv ±5 %, B ±30 %, J ±10 % per wheel)
    ///                (platform; the paper's speed gains Kp = 0.15, Ki = 3 around the same
    ///                heading loop: ζ = 0.06 at 9.0 rad/s, 1.43 Hz, a swing of the references)
    /// ```
    ///
    /// ```
    /// # #[cfg(feature = "sim")] {
    /// use terrain_observer::{DriveParams, sim::ground::slip_params};
    /// use terrain_observer::drive::design::{LoopModel, least_damped, speed_tuning};
    /// let paper = DriveParams::<f64>::platform();
    /// let p = paper.robust(slip_params());
    /// assert!(p.baseline.is_some() && p.heading.is_some());
    /// assert_eq!(p.fault.speed_residual_fraction, 0.05);
    /// assert!(p.validate().is_ok());
    /// assert_eq!(p.speed, speed_tuning(&paper, 14.0, 1.5));
    /// assert!((p.speed.kp - 1.58).abs() < 0.005 && (p.speed.ki - 8.08).abs() < 0.005);
    /// let poles = LoopModel::of(&p).heading_poles()?;
    /// let (z, _) = least_damped(&poles);
    /// assert!(z > 0.5);
    /// assert!(poles.iter().all(|q| q.im.abs() < 1e-9 && q.re < 0.0)); // every mode real
    /// let slowest = poles.iter().map(|q| -q.re).fold(f64::INFINITY, f64::min);
    /// assert!((slowest - 2.56).abs() < 0.01);
    /// // the paper's speed gains around the same heading loop ring
    /// let ringing = DriveParams { speed: paper.speed, ..p };
    /// let (z, pole) = least_damped(&LoopModel::of(&ringing).heading_poles()?);
    /// assert!((z - 0.06).abs() < 0.01 && (pole.norm() - 8.96).abs() < 0.05);
    /// # }
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn robust(self, slip: SlipParams<T>) -> Self {
        Self {
            speed: crate::drive::design::speed_tuning(
                &self,
                c(ROBUST_SPEED_BANDWIDTH),
                c(ROBUST_SPEED_DAMPING),
            ),
            baseline: Some(self.baseline_default()),
            heading: Some(self.heading_default()),
            slip: Some(slip),
            correction_reference_speed: None,
            fault: FaultParams {
                speed_residual_fraction: c(0.05),
                ..self.fault
            },
            ..self
        }
    }

    /// The robust mode for a robot with a yaw-rate gyro: [`robust`](Self::robust) with the
    /// gyro's heading as the heading loop's memory ([`gyro_default`](Self::gyro_default)), and the
    /// speed loops and the heading loop designed together on the drive's linear model
    /// ([`drive::design`](crate::drive::design)): the gyro sees the heading on any ground, so
    /// the heading loop can be as fast as the speed loops around it allow.
    ///
    /// ```text
    /// speed loops:   speed_tuning(ω_s = 14 rad/s, ζ_s = 1.5)
    ///                (platform: Kp = 1.58 V·s/rad, Ki = 8.08 V/rad)
    /// heading loop:  ω_h = 10 rad/s, ζ = 1
    /// closed loop:   least damped mode ζ = 0.65 at 28 rad/s (platform; the paper's speed
    ///                gains with ω_h = 3 rad/s: ζ = 0.06)
    /// ```
    ///
    /// ```
    /// # #[cfg(feature = "sim")] {
    /// # use terrain_observer::sim::ground::slip_params;
    /// use terrain_observer::DriveParams;
    /// use terrain_observer::drive::design::{LoopModel, least_damped};
    /// let p = DriveParams::<f64>::platform().robust_gyro(slip_params());
    /// assert!(p.gyro.is_some() && p.baseline.is_some() && p.slip.is_some());
    /// assert_eq!(p.heading.unwrap().bandwidth, 10.0);
    /// let (z, _) = least_damped(&LoopModel::of(&p).heading_poles()?);
    /// assert!(z > 0.6);
    /// # }
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn robust_gyro(self, slip: SlipParams<T>) -> Self {
        let robust = self.robust(slip);
        Self {
            heading: robust.heading.map(|h| HeadingParams {
                bandwidth: c(10.0),
                ..h
            }),
            gyro: Some(self.gyro_default()),
            ..robust
        }
    }

    /// The robust mode for a robot with several axles: [`robust`](Self::robust) with the
    /// heading loop's bandwidth lowered to ω_h = 2 rad/s and the slip's lead through a lag of
    /// the slip estimate's own lag (`lead_lag` = `slip_lag`). A skid-steer turns by scrubbing
    /// its wheels sideways, against a Coulomb friction; at ω_h = 3 rad/s the loop's integral
    /// hunts against it (a limit cycle on uniform cement), and the torque difference that
    /// hunting leaves can be as large as a sand side's excess. As a
    /// side's wheels meet and leave the sand one after the other, its slip estimate moves
    /// between the mixed and the uniform model (through their blend); the lagged lead turns
    /// each such move into a slower ramp of ψ̂.
    ///
    /// The speed loops are the robust mode's. A side's wheels share its reference and its
    /// nominal motor, so the sides' differential mode is the two-wheel linear model's
    /// ([`drive::design`](crate::drive::design)), without the scrub and the body's yaw
    /// inertia, which it leaves out.
    ///
    /// ```text
    /// ω_h = 2 rad/s,  ζ = 1   (kp = 2ζω_h = 4 rad/s per rad,  ki = ω_h² = 4 rad/s² per rad)
    /// τ_λ = τ_s = 1/G + 1/G_d   (0.433 s with the platform's G = 10 rad/s, G_d = 3 rad/s)
    /// speed loops:  speed_tuning(ω_s = 14 rad/s, ζ_s = 1.5), as robust()
    /// closed loop (the model, scrub left out):  every pole real (ζ = 1), the slowest at
    ///               1.7 rad/s (platform; the paper's speed gains with ω_h = 2 rad/s:
    ///               ζ = 0.17 at 8.5 rad/s)
    /// ```
    ///
    /// ```
    /// # #[cfg(feature = "sim")] {
    /// # use terrain_observer::sim::ground::slip_params;
    /// use terrain_observer::{DriveParams, HeadingLag};
    /// use terrain_observer::drive::design::{LoopModel, least_damped};
    /// let p = DriveParams::<f64>::platform().robust_skid_steer(slip_params());
    /// let h = p.heading.unwrap();
    /// assert_eq!(h.bandwidth, 2.0);
    /// let poles = LoopModel::of(&p).heading_poles()?;
    /// let (z, _) = least_damped(&poles);
    /// assert!(z > 0.5);
    /// let slowest = poles.iter().map(|q| -q.re).fold(f64::INFINITY, f64::min);
    /// assert!((slowest - 1.72).abs() < 0.01);
    /// assert_eq!(h.lead_lag, Some(HeadingLag::SlipEstimate));
    /// approx::assert_relative_eq!(p.slip_estimate_lag(), 0.1 + 1.0 / 3.0);
    /// assert!(p.side.is_some() && p.validate().is_ok());
    /// # }
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn robust_skid_steer(self, slip: SlipParams<T>) -> Self {
        let robust = self.robust(slip);
        Self {
            heading: robust.heading.map(|h| HeadingParams {
                bandwidth: c(2.0),
                lead_lag: Some(HeadingLag::SlipEstimate),
                ..h
            }),
            side: Some(self.side_default()),
            ..robust
        }
    }

    /// The baseline identification's defaults: λ = 0.9999 (a memory of about 10⁴ samples),
    /// P0 = 0.1, trace P ≤ 0.1, learning for 1 s of driving, learning once ready while the
    /// filtered residual difference is within 5 mN·m, driving above 5 rad/s, ω_s = 60 rad/s,
    /// α_s = 100 rad/s², the difference low-passed at G_d = 3 rad/s, a noise dead band of
    /// 3 σ̂.
    pub fn baseline_default(&self) -> BaselineParams<T> {
        BaselineParams {
            rls: RlsParams {
                forgetting: c(0.9999),
                initial_covariance: c(0.1),
                max_covariance: c(0.1),
            },
            learning_time: c(1.0),
            learn_band: c(0.005),
            min_speed: c(5.0),
            speed_scale: c(60.0),
            acceleration_scale: c(100.0),
            difference_cutoff: c(3.0),
            noise_factor: c(3.0),
        }
    }

    /// The heading loop's defaults: ω_h = 3 rad/s, ζ = 1, |ψ̇_c| ≤ 1 rad/s, speed-loop lag
    /// 50 ms, references scaled together above 95 % of a wheel's voltage limit, the slip
    /// estimate's lag that of the observers and the difference filter, 1/G + 1/G_d (derived
    /// when the drive is built: [`HeadingLag::SlipEstimate`]), and no lag on the slip's lead.
    pub fn heading_default(&self) -> HeadingParams<T> {
        HeadingParams {
            bandwidth: c(3.0),
            damping: c(1.0),
            yaw_rate_limit: c(1.0),
            speed_loop_lag: c(0.05),
            voltage_margin: c(0.95),
            slip_lag: HeadingLag::SlipEstimate,
            lead_lag: None,
        }
    }

    /// The side memory's defaults: u_min = 1.6 mN·m, ρ = 2, τ_e = 0.1 s, τ_o = 2 s,
    /// u_b = 0.8 mN·m.
    ///
    /// ```text
    /// u_min = 1.6 mN·m   (a wheel that falls 2.1 mN·m below its side's mean after a steady
    ///                     start names its side within 0.4 s, one 1.7 mN·m below does not:
    ///                     the unit test `a_faint_standout_past_the_threshold_names_its_side`)
    /// u_b = 0.8 mN·m     (chosen on the skid-steer study's development cases,
    ///                     `skid_study -- --first 10000`: across a diagonal band the robust
    ///                     mode reaches 0.4 / 1.0 / 2.1x, better than without the algorithm
    ///                     in 46.0 % of the cases, and loses no run that the robot without
    ///                     the algorithm completes; 1.3x at the median on a side of sand and
    ///                     under one wheel)
    /// ```
    ///
    /// ```
    /// use terrain_observer::DriveParams;
    /// let s = DriveParams::<f64>::platform().side_default();
    /// assert_eq!((s.threshold, s.dominance, s.both_threshold), (1.6e-3, 2.0, Some(8e-4)));
    /// ```
    pub fn side_default(&self) -> SideParams<T> {
        SideParams::defaults()
    }

    /// The gyro heading's defaults, for a consumer MEMS gyro (±250 °/s, one sample late) at a 1 kHz control
    /// period: 1 s of standstill, stuck once a repeated sample's rate is 0.05 rad/s off the
    /// mean odometry of 50 of its firm periods, blocks of 0.25 s taken in once the next one has followed (a
    /// wheel that meets sand turns the robot before the torque difference shows it; the
    /// wait of 0.25–0.5 s keeps that odometry out), a Kalman filter of the bias and the
    /// wheels' radius term over them (the bias walking with τ_b = 10 s, a gyro noise density
    /// of 0.01 °/s/√Hz, the radius term's prior σ_k = 0.005 for wheels within about ±1 % of
    /// each other), a bias jump above 0.5 °/s (8.7 mrad/s) with τ_j = 0.5 s or a radius term
    /// beyond 4 σ_k, and a latched fault's faulty stretch taken back at 0.5 rad/s. Chosen on
    /// the robustness study's dev seeds (`monte_carlo -- --first 10000`): one block of wait
    /// against two, τ_b 10 s against 3 and 30 s.
    ///
    /// ```text
    /// the encoders' heading at 4096 counts/rev, platform geometry: one count of one wheel
    ///   is 2π/4096 · r/(2 n L) = 1.534e-3 · 0.025 = 38 µrad, over a 0.25 s block
    ///   0.15 mrad/s of the block's mean (and it does not add up: the counts telescope);
    ///   after τ_j's low-pass about 0.1 mrad/s ≪ 8.7
    /// the gyro's white noise of 0.02 °/s/√Hz over a 0.25 s block: 0.04 °/s ≪ 0.5 °/s
    /// ```
    ///
    /// ```
    /// use terrain_observer::DriveParams;
    /// let p = DriveParams::<f64>::platform().gyro_default();
    /// assert_eq!(p.delay, 1);
    /// assert!((p.full_scale - 250.0_f64.to_radians()).abs() < 1e-12);
    /// assert_eq!((p.bias_time_constant, p.radius_mismatch), (10.0, 0.005));
    /// ```
    pub fn gyro_default(&self) -> GyroParams<T> {
        GyroParams::defaults()
    }

    /// The slip estimate's lag τ_s these settings give, s: the observers' 1/G plus the
    /// baseline's difference filter's 1/G_d (the default baseline's G_d = 3 rad/s without a
    /// baseline). What [`HeadingLag::SlipEstimate`] stands for, derived when the drive is
    /// built, so a cut-off changed after [`robust`](Self::robust) is followed.
    ///
    /// ```text
    /// τ_s = 1/G + 1/G_d
    /// ```
    ///
    /// ```
    /// # #[cfg(feature = "sim")] {
    /// # use terrain_observer::sim::ground::slip_params;
    /// use terrain_observer::DriveParams;
    /// let mut p = DriveParams::<f64>::platform().robust(slip_params());
    /// p.observer.cutoff = 20.0;
    /// approx::assert_relative_eq!(p.slip_estimate_lag(), 0.05 + 1.0 / 3.0);
    /// # }
    /// ```
    pub fn slip_estimate_lag(&self) -> T {
        let difference_cutoff = match &self.baseline {
            Some(b) => b.difference_cutoff,
            None => self.baseline_default().difference_cutoff,
        };
        T::one() / self.observer.cutoff + T::one() / difference_cutoff
    }

    /// Checks every field (the combinations with the sample time are checked again when the
    /// parts are built).
    ///
    /// # Errors
    /// The first refusal, naming the field: `"sample_time"`, a geometry or motor field, an
    /// observer, speed, terrain, torque, fault, baseline, heading, side-memory, gyro or
    /// slip-model field, or [`Error::OutOfRange`] naming a part that would do nothing:
    /// `"correction_reference_speed"` beside a slip model (which sets the correction at every
    /// speed), `"lead_lag"` of a heading loop without a slip model (the lead is the estimated
    /// slips'), `"side"` without a baseline (the side memory reads the baselines' residuals;
    /// on a two-wheel drive it is refused when the drive is built) and `"gyro"` without a
    /// heading loop (the gyro's heading is the loop's memory).
    ///
    /// ```text
    /// part                        needs                     refused as
    /// correction_reference_speed  slip None                 "correction_reference_speed"
    /// heading.lead_lag            slip                      "lead_lag"
    /// side                        baseline, N > 1 (built)   "side"
    /// gyro                        heading                   "gyro"
    /// baseline, heading, slip     (nothing)
    /// ```
    ///
    /// ```
    /// use terrain_observer::{DriveParams, Error};
    /// let mut p = DriveParams::<f64>::platform();
    /// p.gyro = Some(p.gyro_default());
    /// assert!(matches!(p.validate(), Err(Error::OutOfRange { name: "gyro", .. })));
    /// ```
    pub fn validate(&self) -> Result<(), Error> {
        positive(self.sample_time, "sample_time")?;
        self.geometry.validate()?;
        for m in &self.motors {
            m.validate()?;
        }
        self.observer.validate()?;
        self.speed.validate()?;
        // what the motors add to the tuning (J_n·G, R_n/Kt_n) must be finite too
        for side in [Side::Left, Side::Right] {
            self.observer_params(side).validate()?;
            self.friction(side).validate()?;
            self.speed_params(side).validate()?;
        }
        self.terrain.validate()?;
        self.torque.validate()?;
        if let Some(w0) = self.correction_reference_speed {
            positive(w0, "correction_reference_speed")?;
            if self.slip.is_some() {
                return Err(Error::OutOfRange {
                    name: "correction_reference_speed",
                    expected: "None with a slip model (the traction model sets the correction at every speed)",
                });
            }
        }
        self.fault.validate()?;
        if let Some(b) = &self.baseline {
            b.validate()?;
        }
        if let Some(h) = &self.heading {
            h.validate()?;
            if h.lead_lag.is_some() && self.slip.is_none() {
                return Err(Error::OutOfRange {
                    name: "lead_lag",
                    expected: "None without a slip model (the lead is the estimated slips' heading)",
                });
            }
        }
        if let Some(s) = &self.side {
            s.validate()?;
            if self.baseline.is_none() {
                return Err(Error::OutOfRange {
                    name: "side",
                    expected: "None without a baseline (the side memory reads the baselines' residuals)",
                });
            }
        }
        if let Some(g) = &self.gyro {
            g.validate()?;
            if self.heading.is_none() {
                return Err(Error::OutOfRange {
                    name: "gyro",
                    expected: "used only with a heading loop (`heading`)",
                });
            }
        }
        if let Some(s) = &self.slip {
            s.validate()?;
            if self.torque.k_high <= self.torque.k_low {
                return Err(Error::OutOfRange {
                    name: "k_low",
                    expected: "below k_high when the slip model sets the correction",
                });
            }
        }
        Ok(())
    }

    /// The nominal motor of one wheel.
    pub fn motor(&self, side: Side) -> &MotorParams<T> {
        &self.motors[side.index()]
    }

    /// The rolling torque observer's settings of one wheel: Kt_n and J_n of its motor.
    pub fn observer_params(&self, side: Side) -> ObserverParams<T> {
        self.observer_params_for(self.motor(side))
    }

    /// The rolling torque observer's settings for a wheel driven by `motor`: its Kt_n and J_n
    /// with this tuning's cutoff and discretisation.
    pub fn observer_params_for(&self, motor: &MotorParams<T>) -> ObserverParams<T> {
        ObserverParams::from_motor(motor, self.observer.cutoff, self.observer.method)
    }

    /// The friction one wheel's observer removes: B_n and (if removed) C_n of its motor.
    pub fn friction(&self, side: Side) -> Friction<T> {
        self.friction_for(self.motor(side))
    }

    /// The friction the observer of a wheel driven by `motor` removes: its B_n and (if
    /// removed) C_n.
    pub fn friction_for(&self, motor: &MotorParams<T>) -> Friction<T> {
        let f = motor.friction(self.observer.friction_epsilon);
        if self.observer.remove_coulomb {
            f
        } else {
            Friction {
                coulomb: T::zero(),
                ..f
            }
        }
    }

    /// One wheel's speed-loop settings: the tuning with feedforward R_n/Kt_n of its motor.
    pub fn speed_params(&self, side: Side) -> SpeedParams<T> {
        self.speed_params_for(self.motor(side))
    }

    /// The speed-loop settings of a wheel driven by `m`: the tuning with feedforward
    /// R_n/Kt_n of that motor.
    pub fn speed_params_for(&self, m: &MotorParams<T>) -> SpeedParams<T> {
        let s = &self.speed;
        SpeedParams {
            kp: s.kp,
            ki: s.ki,
            feedforward: if s.load_feedforward {
                m.resistance / m.torque_constant
            } else {
                T::zero()
            },
            voltage_min: s.voltage_min,
            voltage_max: s.voltage_max,
        }
    }
}

/// The terrain monitor's settings from a drive's (in the drive's module, so that the terrain
/// module stays below the drive).
impl<T: Real> MonitorParams<T> {
    /// Settings that match a drive `drive` (its geometry, nominal motors, observer filter and
    /// period) read through `sensors`, on `reference`, with the classes
    /// [`TerrainClasses::paper`] and these defaults:
    ///
    /// | knob | default |
    /// |---|---|
    /// | start ground f₀ | 0.015 (firm) |
    /// | baseline | the drive's [`baseline_default`](DriveParams::baseline_default) (1 s of driving) with P0 = trace P ≤ 100 (the θ are N·m: a weak prior), frozen once ready |
    /// | smoothing G_f | 20 rad/s |
    /// | CUSUM | Δ_min = 0.04, ARL₀ = 36000 s (10 h) |
    /// | verdicts | above 5 rad/s, after 0.1 s, withheld while s·δJ·\|ω̇\| > 0.5·Δ_min, δJ = 3 % (identified; relative, whose baseline has an inertia term) or 10 % (datasheet) |
    /// | σ_m | 0.002 identified, 0.01 relative, 0.01 datasheet |
    /// | datasheet tolerance | 30 % of B_n, C_n; 5 % of Kt_n |
    /// | baseline prior k_p | 0.05 |
    /// | floor | 0, confidence cap 0.5 |
    ///
    /// ```
    /// use terrain_observer::DriveParams;
    /// use terrain_observer::terrain::{MonitorParams, Reference, SensorNoise};
    /// let sensors = SensorNoise { counts_per_rev: 16384, encoder_ratio: 1.0, current_noise: 5e-3 };
    /// let p = MonitorParams::from_drive(&DriveParams::<f64>::platform(), sensors, Reference::Relative);
    /// assert!(p.validate().is_ok());
    /// assert_eq!(p.start_coefficient, 0.015);
    /// ```
    pub fn from_drive(
        drive: &DriveParams<T>,
        sensors: SensorNoise<T>,
        reference: Reference,
    ) -> Self {
        let identified = reference == Reference::Identified;
        Self {
            sample_time: drive.sample_time,
            wheel: drive.geometry.wheel,
            motors: drive.motors,
            observer_cutoff: drive.observer.cutoff,
            observer_method: drive.observer.method,
            friction_epsilon: drive.observer.friction_epsilon,
            sensors,
            classes: TerrainClasses::paper(),
            reference,
            start_coefficient: c(0.015),
            baseline: BaselineParams {
                rls: RlsParams {
                    initial_covariance: c(100.0),
                    max_covariance: c(100.0),
                    ..drive.baseline_default().rls
                },
                learn_band: T::zero(),
                ..drive.baseline_default()
            },
            smoothing_cutoff: c(20.0),
            min_shift: c(0.04),
            false_alarm_time: c(36000.0),
            min_speed: c(5.0),
            inertia_uncertainty: c(if reference == Reference::Datasheet {
                0.1
            } else {
                0.03
            }),
            acceleration_share: c(0.5),
            model_uncertainty: c(if identified { 0.002 } else { 0.01 }),
            datasheet_tolerance: c(0.3),
            torque_constant_tolerance: c(0.05),
            baseline_prior: Some(c(0.05)),
            settle_time: c(0.1),
            floor: T::zero(),
            confidence_cap: c(0.5),
            scrub: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn geometry() -> Geometry<f64> {
        Geometry::platform()
    }

    #[test]
    fn every_derived_constant_follows_the_nominal_motor() {
        let mut left = MotorParams::<f64>::platform_motor_1();
        left.torque_constant *= 1.1;
        left.coulomb_friction = 0.03;
        let p = DriveParams::new(geometry(), left, MotorParams::platform_motor_2(), 1e-3).unwrap();
        assert_eq!(p.observer_params(Side::Left).torque_constant, 0.1196 * 1.1);
        assert_eq!(p.friction(Side::Left).coulomb, 0.03);
        assert_eq!(
            p.speed_params(Side::Left).feedforward,
            8.062 / (0.1196 * 1.1)
        );
        assert_eq!(p.friction(Side::Right).coulomb, 0.01573);
        let no_coulomb = DriveParams {
            observer: ObserverTuning {
                remove_coulomb: false,
                ..p.observer
            },
            ..p
        };
        assert_eq!(no_coulomb.friction(Side::Left).coulomb, 0.0);
        assert_eq!(
            no_coulomb.friction(Side::Left).viscous,
            left.viscous_friction
        );
    }

    #[test]
    fn a_bad_motor_or_period_is_named() {
        let mut bad = MotorParams::<f64>::platform_motor_1();
        bad.inertia = -1.0;
        assert_eq!(
            DriveParams::new(geometry(), MotorParams::platform_motor_2(), bad, 1e-3),
            Err(Error::NonPositive { name: "inertia" })
        );
        assert_eq!(
            DriveParams::new(
                geometry(),
                MotorParams::platform_motor_1(),
                MotorParams::platform_motor_2(),
                0.0
            ),
            Err(Error::NonPositive {
                name: "sample_time"
            })
        );
        let mut p = DriveParams::<f64>::platform();
        p.observer.friction_epsilon = f64::NAN;
        assert_eq!(
            p.validate(),
            Err(Error::NonFinite {
                name: "friction_epsilon"
            })
        );
        let mut p = DriveParams::<f64>::platform();
        // 0 is not "no scheduling" (that is None): refused by name
        for bad in [-1.0, 0.0] {
            p.correction_reference_speed = Some(bad);
            assert_eq!(
                p.validate(),
                Err(Error::NonPositive {
                    name: "correction_reference_speed"
                })
            );
        }
    }
}
