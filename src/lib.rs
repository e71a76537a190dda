#![doc = include_str!("../README.md")]
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

// unit tests use std (formatting, collections) even when the library is built without it
#[cfg(all(test, not(feature = "std")))]
extern crate std;

pub mod discretise;
pub mod dob;
pub mod drive;
mod error;
pub mod lowpass;
pub mod motor;
mod real;
pub mod rtob;
#[cfg(feature = "sim")]
pub mod sim;
pub mod speed;
pub mod terrain;
pub mod torque_diff;

pub use discretise::{ContinuousStateSpace, DiscreteStateSpace, Discretisation};
pub use dob::{DisturbanceObserver, DisturbanceObserverBank, ObserverOutput, ObserverParams};
pub use drive::{
    DriveController, DriveInput, DriveOutput, DriveParams, FaultParams, FaultStatus, WheelOutput,
    WheelParams,
};
pub use error::Error;
pub use lowpass::LowPass;
pub use motor::{Motor, MotorParams, MotorState};
pub use real::{Real, smooth_sign};
pub use rtob::{Friction, RollingTorqueObserver};
pub use speed::{SpeedController, SpeedOutput, SpeedParams};
pub use terrain::{
    PairOutput, Side, Surface, TerrainEstimator, TerrainOutput, TerrainParams, WheelPair,
};
pub use torque_diff::{ErrorMode, TorqueDiffController, TorqueDiffOutput, TorqueDiffParams};
