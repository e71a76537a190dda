//! Torque observers: the reaction torque at a motor shaft from its current and speed alone.
//!
//! ```text
//! current i, speed ω ──► Kt_n i + J_n G ω − T_f(ω) ──► Q(s) = G/(s+G) ──► − J_n G ω ──► T̂
//! ```
//!
//! - [`lowpass`]: the Q-filter G/(s+G), discretised four ways;
//! - [`torque`]: the recurrence both observers share, generic over the friction removed;
//! - [`disturbance`]: the disturbance observer (no friction removed: T̂ = T_load + friction);
//! - [`rolling`]: the rolling torque observer (the motor's friction removed: T̂ = T_load);
//! - [`bank`]: many identical disturbance observers stepped in lockstep;
//! - [`tuning`]: a rule for the cut-off G and the torque-difference dead band from the sensors.
//!
//! Every observer is built as `X::new(params, …, sample_time)` and has `step`, `reset` and
//! `state`; the single observers also `estimate` and `set_estimate`.

pub mod bank;
pub mod disturbance;
pub mod lowpass;
pub mod rolling;
pub mod torque;
pub mod tuning;

pub use self::bank::DisturbanceObserverBank;
pub use self::disturbance::DisturbanceObserver;
pub use self::lowpass::{AnyForm, FilterForm, LowPass, LowPassState, OnePole, PoleZero};
pub use self::rolling::RollingTorqueObserver;
pub use self::torque::{FrictionModel, NoFriction, ObserverOutput, ObserverParams, TorqueObserver};
pub use self::tuning::{CutoffPrediction, CutoffTuning, CutoffTuningParams};
