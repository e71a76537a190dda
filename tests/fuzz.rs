//! Fuzzing by property tests at scale (the stable toolchain has no `cargo fuzz`): every
//! public constructor and every `step` of the crate with arbitrary `f32` and `f64` (NaN,
//! ±∞, subnormals, huge and tiny values). No panic; every refusal is an error that names a
//! parameter; a refused sample leaves the state exactly as it was.
//!
//! CI runs the default 256 cases per property; for a long run:
//! `PROPTEST_CASES=1000000 cargo test --release --test fuzz`.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use terrain_observer::{
    Discretisation, DisturbanceObserver, DisturbanceObserverBank, DriveParams, Error, ErrorMode,
    FaultDetector, FaultParams, FaultSample, Friction, LowPass, Motor, MotorParams, ObserverParams,
    Real, RollingTorqueObserver, Side, SpeedController, SpeedParams, TerrainEstimator,
    TerrainParams, TorqueDiffController, TorqueDiffParams, Wheel,
};

fn config() -> Config {
    Config {
        rng_seed: RngSeed::Fixed(0xf022),
        ..Config::default()
    }
}

/// The parameter an error names; panics (fails the test) on a nameless one.
fn name_of(e: Error) -> &'static str {
    match e {
        Error::NonFinite { name } | Error::NonPositive { name } | Error::Negative { name } => name,
        Error::OutOfRange { name, .. } | Error::Singular { name } => name,
        Error::Unstable { .. } => "sample_time",
        _ => panic!("unnamed error {e:?}"),
    }
}

fn method(k: u8) -> Discretisation {
    Discretisation::ALL[usize::from(k % 4)]
}

/// Constructors: refused settings name one of the constructor's parameters.
fn constructors<T: Real>(v: [T; 10], m: u8) -> Result<(), TestCaseError> {
    let motor = MotorParams {
        resistance: v[0],
        inductance: v[1],
        back_emf_constant: v[2],
        torque_constant: v[3],
        viscous_friction: v[4],
        coulomb_friction: v[5],
        inertia: v[6],
    };
    let motor_names = [
        "resistance",
        "inductance",
        "back_emf_constant",
        "torque_constant",
        "viscous_friction",
        "coulomb_friction",
        "inertia",
        "sample_time",
        "A",
        "B",
        "C",
        "D",
        "Ad",
        "Bd",
        "I - alpha Ts A",
    ];
    if let Err(e) = Motor::new(motor, v[7], method(m)) {
        prop_assert!(motor_names.contains(&name_of(e)), "{:?}", e);
    }
    let op = ObserverParams {
        torque_constant: v[0],
        inertia: v[1],
        cutoff: v[2],
        method: method(m),
    };
    let obs_names = [
        "torque_constant",
        "inertia",
        "cutoff",
        "sample_time",
        "viscous",
        "coulomb",
        "epsilon",
    ];
    if let Err(e) = DisturbanceObserver::new(op, v[3]) {
        prop_assert!(obs_names.contains(&name_of(e)), "{:?}", e);
    }
    let f = Friction {
        viscous: v[4],
        coulomb: v[5],
        epsilon: v[6],
    };
    if let Err(e) = RollingTorqueObserver::new(op, f, v[3]) {
        prop_assert!(obs_names.contains(&name_of(e)), "{:?}", e);
    }
    if let Err(e) = LowPass::new(v[2], v[3], method(m)) {
        prop_assert!(["cutoff", "sample_time"].contains(&name_of(e)), "{:?}", e);
    }
    let wheel = Wheel {
        radius: v[1],
        gear_ratio: v[0],
        normal_load: v[2],
    };
    let tp = TerrainParams {
        firm_below: v[3],
        loose_above: v[4],
        min_dwell: v[5],
        min_speed: v[6],
    };
    if let Err(e) = TerrainEstimator::new(tp, &wheel, v[7]) {
        prop_assert!(
            [
                "gear_ratio",
                "radius",
                "normal_load",
                "firm_below",
                "loose_above",
                "min_dwell",
                "min_speed",
                "sample_time"
            ]
            .contains(&name_of(e)),
            "{:?}",
            e
        );
    }
    let dp = TorqueDiffParams {
        dead_band: v[0],
        kp: v[1],
        kd: v[2],
        derivative_time_constant: v[3],
        output_limit: v[4],
        k_high: v[5],
        k_low: v[6],
        mode: if m % 2 == 0 {
            ErrorMode::Paper
        } else {
            ErrorMode::Continuous
        },
    };
    if let Err(e) = TorqueDiffController::new(dp, v[7]) {
        prop_assert!(
            [
                "dead_band",
                "kp",
                "kd",
                "derivative_time_constant",
                "output_limit",
                "k_high",
                "k_low",
                "sample_time"
            ]
            .contains(&name_of(e)),
            "{:?}",
            e
        );
    }
    let sp = SpeedParams {
        kp: v[0],
        ki: v[1],
        feedforward: v[2],
        voltage_min: v[3],
        voltage_max: v[4],
    };
    if let Err(e) = SpeedController::new(sp, v[5]) {
        prop_assert!(
            [
                "kp",
                "ki",
                "feedforward",
                "voltage_min",
                "voltage_max",
                "sample_time"
            ]
            .contains(&name_of(e)),
            "{:?}",
            e
        );
    }
    let fp = FaultParams {
        speed_residual_limit: v[0],
        residual_cutoff: v[1],
        torque_limit: v[2],
        hold_time: v[3],
    };
    if let Err(e) = FaultDetector::new(fp, &[motor, motor], v[7]) {
        let name = name_of(e);
        prop_assert!(
            [
                "speed_residual_limit",
                "residual_cutoff",
                "torque_limit",
                "hold_time",
                "sample_time"
            ]
            .contains(&name)
                || motor_names.contains(&name),
            "{:?}",
            e
        );
    }
    Ok(())
}

/// Steps: any sample is either accepted with finite outputs or refused without a change.
fn steps<T: Real>(samples: &[[T; 3]], m: u8) -> Result<(), TestCaseError> {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    let mp: MotorParams<T> = MotorParams::<f64>::platform_motor_1().map(c);
    let ts = c(1e-3);
    let op = ObserverParams::from_motor(&mp, c(40.0), method(m));
    let mut motor = Motor::new(mp, ts, method(m)).unwrap();
    let mut dob = DisturbanceObserver::new(op, ts).unwrap();
    let mut rtob = RollingTorqueObserver::new(op, mp.friction(c(0.5)), ts).unwrap();
    // the platform's controller settings, in T
    let dp = DriveParams::<T>::platform_default();
    let (u_max, sp) = (dp.torque.output_limit, dp.speed_params(Side::Left));
    let mut torque = TorqueDiffController::new(dp.torque, dp.sample_time).unwrap();
    let mut speed = SpeedController::new(sp, dp.sample_time).unwrap();
    let mut faults = FaultDetector::new(dp.fault, &dp.motors, dp.sample_time).unwrap();
    // a bank of 11 lanes (one block of 8 and a rest) beside one observer per lane
    const LANES: usize = 11;
    let mut bank = DisturbanceObserverBank::<T, LANES>::new(op, ts).unwrap();
    let mut twins = [DisturbanceObserver::new(op, ts).unwrap(); LANES];
    for &[a, b, d] in samples {
        let abd = [a, b, d];
        let i: [T; LANES] = core::array::from_fn(|m| abd[m % 3]);
        let w: [T; LANES] = core::array::from_fn(|m| abd[(m / 3 + m + 1) % 3]);
        let before = *bank.state();
        let mut out = [T::zero(); LANES];
        let all_ok = bank.step(&i, &w, &mut out);
        let mut twins_ok = true;
        for m in 0..LANES {
            match twins[m].step(i[m], w[m]) {
                Ok(o) => prop_assert_eq!(out[m], o.torque),
                Err(_) => {
                    twins_ok = false;
                    prop_assert!(!out[m].is_finite());
                    prop_assert_eq!(bank.state()[m], before[m]);
                }
            }
        }
        prop_assert_eq!(all_ok, twins_ok);
        macro_rules! check {
            ($x:ident, $call:expr, $ok:expr) => {{
                let before = $x;
                match $call {
                    Ok(o) => prop_assert!($ok(o)),
                    Err(e) => {
                        let _ = name_of(e);
                        prop_assert_eq!($x, before);
                    }
                }
            }};
        }
        check!(
            motor,
            motor.step(a, b),
            |s: terrain_observer::MotorState<T>| s.current.is_finite() && s.speed.is_finite()
        );
        check!(
            dob,
            dob.step(a, b),
            |o: terrain_observer::ObserverOutput<T>| o.torque.is_finite()
        );
        check!(
            rtob,
            rtob.step(a, b),
            |o: terrain_observer::ObserverOutput<T>| o.torque.is_finite()
        );
        check!(
            torque,
            torque.step(a, b),
            |o: terrain_observer::TorqueDiffOutput<T>| o.output >= T::zero() && o.output <= u_max
        );
        check!(
            speed,
            speed.step(a, b, d),
            |o: terrain_observer::SpeedOutput<T>| o.voltage >= sp.voltage_min
                && o.voltage <= sp.voltage_max
        );
        check!(
            faults,
            faults.step(&FaultSample {
                current: [a, d],
                speed: [b, a],
                torque: [d, b],
                voltage: [b, d],
            }),
            |o: terrain_observer::FaultStatus<T>| o.residual.iter().all(|r| r.is_finite())
                && o.raw_residual.iter().all(|r| r.is_finite())
        );
    }
    Ok(())
}

fn f64s() -> impl Strategy<Value = f64> {
    prop_oneof![3 => prop::num::f64::ANY, 1 => -1e3..1e3_f64, 1 => prop::sample::select(vec![0.0, -0.0, 1e-310, -1e-310, f64::MIN_POSITIVE, f64::MAX, -f64::MAX])]
}

fn f32s() -> impl Strategy<Value = f32> {
    prop_oneof![3 => prop::num::f32::ANY, 1 => -1e3..1e3_f32, 1 => prop::sample::select(vec![0.0, -0.0, 1e-40, -1e-40, f32::MIN_POSITIVE, f32::MAX, -f32::MAX])]
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn constructors_refuse_by_name_in_f64(v in prop::array::uniform10(f64s()), m in any::<u8>()) {
        constructors(v, m)?;
    }

    #[test]
    fn constructors_refuse_by_name_in_f32(v in prop::array::uniform10(f32s()), m in any::<u8>()) {
        constructors(v, m)?;
    }

    #[test]
    fn steps_accept_or_refuse_cleanly_in_f64(s in prop::collection::vec(prop::array::uniform3(f64s()), 1..40), m in any::<u8>()) {
        steps(&s, m)?;
    }

    #[test]
    fn steps_accept_or_refuse_cleanly_in_f32(s in prop::collection::vec(prop::array::uniform3(f32s()), 1..40), m in any::<u8>()) {
        steps(&s, m)?;
    }
}
