#![doc = include_str!("../README.md")]
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

// unit tests use std (formatting, collections) even when the library is built without it
#[cfg(all(test, not(feature = "std")))]
extern crate std;

pub mod discretise;
pub mod dob;
mod error;
pub mod lowpass;
pub mod motor;
mod real;
pub mod rtob;
pub mod terrain;

pub use discretise::{ContinuousStateSpace, DiscreteStateSpace, Discretisation};
pub use dob::{DisturbanceObserver, DisturbanceObserverBank, ObserverOutput, ObserverParams};
pub use error::Error;
pub use lowpass::LowPass;
pub use motor::{Motor, MotorParams, MotorState};
pub use real::{Real, smooth_sign};
pub use rtob::{Friction, RollingTorqueObserver};
pub use terrain::{
    PairOutput, Side, Surface, TerrainEstimator, TerrainOutput, TerrainParams, WheelPair,
};
