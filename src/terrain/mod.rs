//! Terrain estimation from a wheel's rolling torque.
//!
//! Two estimators:
//! - [`paper`]: the paper's per-wheel classifier ([`TerrainEstimator`]): f̂ from the raw
//!   rolling torque, two thresholds with hysteresis and a dwell time. Kept unchanged as the
//!   baseline the terrain study compares against.
//! - [`monitor`]: the [`TerrainMonitor`] of N axles × 2 sides: f̂ with its standard error
//!   ([`noise`]), the body's own acceleration taken out, the reference it stands on
//!   (identified motors, the learned baseline on the start ground, or the datasheet), a
//!   sequential CUSUM test ([`detector`]) between a user-set list of classes ([`classes`]),
//!   and a confidence; on a skid-steer, the scrub of its yaw taken out ([`scrub`]).
//!
//! ```text
//! f̂ = n·T/(r·N)      T: the rolling torque at the motor shaft (N·m), n: gear ratio,
//!                    r: wheel radius (m), N: normal load on the wheel (N)
//! ```

/// g, m/s²: the mass a wheel's normal load implies (the body's inertia at the wheel, the
/// scrub's yaw inertia).
const GRAVITY: f64 = 9.81;

pub mod classes;
pub mod detector;
pub mod monitor;
pub mod noise;
pub mod paper;
pub mod scrub;

pub use classes::{ClassRange, MAX_CLASSES, TerrainClasses};
pub use detector::{BoundaryTest, CusumDetector, CusumState};
pub use monitor::{
    Hold, MonitorInput, MonitorOutput, MonitorParams, Reference, TerrainMonitor, WheelTerrain,
};
pub use noise::{EstimateNoise, SensorNoise};
pub use paper::{Surface, TerrainEstimator, TerrainOutput, TerrainParams, TerrainState};
pub use scrub::ScrubParams;
