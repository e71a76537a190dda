//! A simulated two-wheel robot on sand and cement (feature `sim`, needs `std`): the paper's
//! experiment (section 3, Figs. 9 to 13) with a physically grounded plant.
//!
//! - [`ground`]: surfaces (Burckhardt traction, rolling resistance) with their sources;
//! - [`terramechanics`]: a Bekker–Wong rigid wheel on soil (sinkage, compaction resistance,
//!   Janosi–Hanamoto thrust) with Wong's terrain values, convertible to a [`Ground`];
//! - [`map`]: which surface is where ([`Patch`] strips and splits, [`Patches`] of rectangles
//!   and bands at any angle, or your own [`TerrainMap`]);
//! - [`robot`]: the plant, two geared motors and a planar body with longitudinal slip;
//! - [`rig`]: the robot on a test stand, wheels lifted, for the commissioning manoeuvre;
//! - [`sensors`]: encoder quantisation, encoder faults and current noise from a seeded RNG,
//!   on any number of axles ([`SkidSensors`]; [`Sensors`] is its two-wheel form);
//! - [`gyro`]: a MEMS yaw-rate gyro (bias, noise, scale, quantisation, delay, faults);
//! - [`skid`]: a skid-steer plant on N axles (four, six wheels) with lateral scrub;
//! - [`scenario`]: the closed loop at the control period over any of them ([`Run`]: the
//!   two-wheel [`Scenario`], the skid-steer [`SkidScenario`]), metrics, traces and drive logs;
//! - [`plant`]: what a run needs of its robot ([`Plant`]) and each plant's traced period;
//! - [`log`]: the drive log ([`LogRow`]) as CSV, and its checked reader ([`LogReader`]);
//! - [`replay`]: the drive controller run offline over a log ([`Replay`]).
//!
//! ```
//! use terrain_observer::sim::{Ground, Patch, Scenario};
//! let map = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5);
//! let without = Scenario { correction: false, ..Scenario::platform() }.run(&map, false)?;
//! let with = Scenario::platform().run(&map, false)?;
//! // without the algorithm the robot turns toward the sand (left, +y)
//! assert!(without.metrics.final_lateral_m > 0.1);
//! assert!(with.metrics.final_lateral_m.abs() < without.metrics.final_lateral_m / 5.0);
//! # Ok::<(), terrain_observer::Error>(())
//! ```

pub mod ground;
pub mod gyro;
pub mod log;
pub mod map;
pub mod plant;
pub mod replay;
pub mod rig;
pub mod robot;
pub mod scenario;
pub mod sensors;
pub mod skid;
pub mod terramechanics;

pub use ground::{Ground, slip_ratio};
pub use log::{LogError, LogErrorKind, LogReader, LogRow, write_csv, write_log};
pub use map::{Patch, Patches, Region, TerrainMap, Uniform};
pub use plant::{Plant, SkidTraceRow, TraceRow, skid_steer_controller};
pub use replay::{Replay, ReplayRow, replay_log};
pub use robot::{Contact, Robot, RobotParams, RobotState, WheelScales};
pub use scenario::{
    Driver, Metrics, Run, RunResult, Scenario, SkidRunResult, SkidScenario, Supply,
};
pub use sensors::{EncoderFault, Measurement, SensorParams, Sensors};
pub use skid::{SkidContact, SkidMeasurement, SkidSensors, SkidState, SkidSteer, SkidSteerParams};
pub use terramechanics::{BekkerWong, RigidWheel, SoilParams, WheelForces};
