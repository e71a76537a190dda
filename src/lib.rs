#![doc = include_str!("../README.md")]
//!
//! ## Presets
//!
//! Every ready-made setting is named for where its numbers come from:
//!
//! | name | numbers of | e.g. |
//! |---|---|---|
//! | `platform()`, `platform_*()` | the simulated platform (the robot `sim` models and the examples drive) | `DriveParams::platform()`, `Geometry::platform()`, `MotorParams::platform_motor_1()`, `ProbeParams::platform()` |
//! | `paper()`, `paper_*()` | the paper, as printed | `MotorParams::paper_motor_1()`, `TerrainClasses::paper()` |
//! | `DriveParams::<part>_default(&self)` | an optional part of the drive at its default | `baseline_default`, `heading_default`, `side_default`, `gyro_default` |
//! | the mode's name | a mode built on any settings | `robust(slip)`, `robust_gyro(slip)`, `robust_skid_steer(slip)` |
//! | what it is | a named variant of a type | `Friction::none()`, `TerrainClasses::with_medium()` |
//! | under `sim` | the simulator's own constants | `sim::Ground::SAND`, `sim::ground::slip_params()` |
//!
//! The slip model has no library default: its curves are those of the robot's own loose and
//! firm ground, so the robust modes take it as their argument (the simulator's sand and
//! cement are `sim::ground::slip_params`).
//!
//! ```
//! # #[cfg(feature = "sim")] {
//! use terrain_observer::{DriveParams, sim::ground::slip_params};
//! let p = DriveParams::<f64>::platform();
//! assert_eq!(p.robust(slip_params()).slip, Some(slip_params()));
//! assert_eq!(p.robust_skid_steer(slip_params()).side, Some(p.side_default()));
//! # }
//! ```
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

// unit tests use std (formatting, collections) even when the library is built without it
#[cfg(all(test, not(feature = "std")))]
extern crate std;

// The floors, from the ground up (a module uses only the ones before it in this list):
// real, error, step, friction, rls · discretise, geometry · motor · observer · ident (with the
// drive's baseline), torque_diff, speed, torque_pd, gyro · terrain · drive (with the terrain
// monitor's settings from a drive's, `MonitorParams::from_drive`) · sim
mod real;

mod error;

pub mod step;

pub mod friction;
pub mod rls;

pub mod discretise;
pub mod geometry;

pub mod motor;

pub mod observer;

pub mod ident;

pub mod gyro;
pub mod speed;
pub mod terrain;
pub mod torque_diff;
pub mod torque_pd;

pub mod drive;

#[cfg(feature = "sim")]
pub mod sim;

pub use discretise::{ContinuousStateSpace, DiscreteStateSpace, Discretisation};
pub use drive::calibration::{CalibrationState, OffsetCalibration};
pub use drive::fault::{FaultDetector, FaultParams, FaultSample, FaultState, FaultStatus};
pub use drive::heading::{HeadingHold, HeadingLag, HeadingOutput, HeadingParams, HeadingState};
pub use drive::monitored::{MonitoredDrive, MonitoredOutput};
pub use drive::params::{DriveParams, ObserverTuning, SpeedTuning};
pub use drive::probed::{ProbedDrive, ProbedOutput};
pub use drive::side::{SideMemory, SideParams, SideState, SideStep};
pub use drive::slip::{SlipModel, SlipParams, TractionCurve};
pub use drive::{
    AxleState, DriveController, DriveInput, DriveOutput, DriveState, MAX_AXLES, TwoWheelInput,
    TwoWheelOutput, WheelOutput,
};
pub use error::Error;
pub use friction::{Friction, FrictionCurve, SmoothSign, smooth_sign};
pub use geometry::{Geometry, Side, Wheel};
pub use ident::baseline::{
    BaselineLearner, BaselineOutput, BaselineParams, BaselinePhase, BaselineState,
};
pub use motor::{Motor, MotorParams, MotorState};
pub use observer::{
    AnyForm, DisturbanceObserver, DisturbanceObserverBank, FilterForm, FrictionModel, LowPass,
    LowPassState, NoFriction, ObserverOutput, ObserverParams, OnePole, PoleZero,
    RollingTorqueObserver, TorqueObserver,
};
pub use real::Real;
pub use rls::{Rls, RlsOutput, RlsParams, RlsState};
pub use speed::{SpeedController, SpeedOutput, SpeedParams, SpeedState};
pub use step::TwoPhase;
pub use terrain::{Surface, TerrainEstimator, TerrainOutput, TerrainParams, TerrainState};
pub use torque_diff::{
    ErrorMode, PairOutput, TorqueDiffController, TorqueDiffOutput, TorqueDiffParams,
    TorqueDiffState, WheelPair,
};
pub use torque_pd::{TorquePdController, TorquePdOutput, TorquePdParams, TorquePdState};

// The pages of `docs/`, compiled and run as doctests like the README above (a block that
// needs the simulator is gated on the `sim` feature in the page itself). Only the doctest
// build sees them; the rustdoc stays the API reference.
#[cfg(doctest)]
mod docs_pages {
    #[doc = include_str!("../docs/sand-cement.md")]
    struct SandCement;
    #[doc = include_str!("../docs/robustness.md")]
    struct Robustness;
    #[doc = include_str!("../docs/skid-steer.md")]
    struct SkidSteer;
    #[doc = include_str!("../docs/identification.md")]
    struct Identification;
    #[doc = include_str!("../docs/tuning.md")]
    struct Tuning;
    #[doc = include_str!("../docs/reliability.md")]
    struct Reliability;
    #[doc = include_str!("../docs/speed.md")]
    struct Speed;
    #[doc = include_str!("../docs/models.md")]
    struct Models;
    #[doc = include_str!("../docs/terrain.md")]
    struct Terrain;
    #[doc = include_str!("../docs/commissioning.md")]
    struct Commissioning;
    #[doc = include_str!("../docs/command-line.md")]
    struct CommandLine;
}
