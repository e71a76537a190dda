#![doc = include_str!("../README.md")]
#![cfg_attr(not(feature = "std"), no_std)]
#![forbid(unsafe_code)]
#![deny(missing_docs)]

// unit tests use std (formatting, collections) even when the library is built without it
#[cfg(all(test, not(feature = "std")))]
extern crate std;

pub mod discretise;
mod error;
pub mod motor;
mod real;

pub use discretise::{ContinuousStateSpace, DiscreteStateSpace, Discretisation};
pub use error::Error;
pub use motor::{Motor, MotorParams, MotorState};
pub use real::{Real, smooth_sign};
