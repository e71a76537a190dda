//! Fuzzing by property tests at scale (the stable toolchain has no `cargo fuzz`): every
//! public constructor and every `step` of the crate with arbitrary `f32` and `f64` (NaN,
//! ±∞, subnormals, huge and tiny values). No panic; every refusal is an error that names a
//! parameter; a refused sample leaves the state exactly as it was.
//!
//! CI runs the default 256 cases per property; for a long run:
//! `PROPTEST_CASES=1000000 cargo test --release --test fuzz`.

mod common;
use common::sand_and_cement;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use terrain_observer::{
    BaselineLearner, BaselineParams, Discretisation, DisturbanceObserver, DisturbanceObserverBank,
    DriveController, DriveParams, Error, ErrorMode, FaultDetector, FaultParams, FaultSample,
    Friction, HeadingHold, HeadingLag, HeadingParams, LowPass, Motor, MotorParams, ObserverParams,
    OnePole, Real, Rls, RlsParams, RollingTorqueObserver, Side, SpeedController, SpeedParams,
    TerrainEstimator, TerrainParams, TorqueDiffController, TorqueDiffParams, TorquePdController,
    TorquePdParams, TwoWheelInput, Wheel,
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
        speed_residual_limit: Some(v[0]),
        speed_residual_fraction: v[8],
        residual_cutoff: v[1],
        torque_limit: Some(v[2]),
        hold_time: v[3],
    };
    if let Err(e) = FaultDetector::new(fp, &[motor, motor], v[7]) {
        let name = name_of(e);
        prop_assert!(
            [
                "speed_residual_limit",
                "speed_residual_fraction",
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
    let dp = DriveParams::<T>::platform();
    let (u_max, sp) = (dp.torque.output_limit, dp.speed_params(Side::Left));
    let mut torque = TorqueDiffController::new(dp.torque, dp.sample_time).unwrap();
    let mut speed = SpeedController::new(sp, dp.sample_time).unwrap();
    let mut faults = FaultDetector::new(dp.fault, &dp.motors, dp.sample_time).unwrap();
    // the parts of a user's own loop: a motor from its discrete matrices, an observer whose
    // form is fixed by type, the PD in volts and the PI with its extra voltage term
    let mut given = Motor::from_discrete(*motor.model()).unwrap();
    let mut formed = match method(m) {
        Discretisation::Tustin => None,
        _ => Some(
            DisturbanceObserver::new(op, ts)
                .unwrap()
                .with_form::<OnePole>()
                .unwrap(),
        ),
    };
    let pdp = TorquePdParams {
        dead_band: c(0.003),
        kp: c(20.0),
        kd: c(0.01),
        derivative_time_constant: c(0.0),
        output_limit: c(24.0),
    };
    let mut pd = TorquePdController::new(pdp, ts).unwrap();
    let mut speed_u = SpeedController::new(sp, dp.sample_time).unwrap();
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
        let mut dob_twin = dob;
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
            given,
            given.step(a, b),
            |s: terrain_observer::MotorState<T>| s.current.is_finite() && s.speed.is_finite()
        );
        // an observer with its form fixed by type answers like the one that chooses it
        if let Some(f) = formed.as_mut() {
            let before = *f;
            let (fixed, chosen) = (f.step(a, b), dob_twin.step(a, b));
            prop_assert_eq!(fixed, chosen);
            if fixed.is_err() {
                prop_assert_eq!(*f, before);
            }
        }
        check!(pd, pd.step(a, b), |o: terrain_observer::TorquePdOutput<
            T,
        >| o.output.abs()
            <= pdp.output_limit
            && o.left_voltage == -o.right_voltage);
        check!(
            speed_u,
            speed_u.step_with_voltage(a, b, d, a),
            |o: terrain_observer::SpeedOutput<T>| o.voltage >= sp.voltage_min
                && o.voltage <= sp.voltage_max
                && o.integral.is_finite()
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

/// Whether a value's `Debug` text shows no NaN and no infinity (every float of a state).
fn all_finite(x: &impl core::fmt::Debug) -> bool {
    format!("{x:?}")
        .split(|c: char| !(c.is_alphanumeric() || c == '_'))
        .all(|word| word != "NaN" && word != "inf")
}

/// The drive controller (the paper's law, the robust mode, and the robust mode with a
/// baseline that is ready at once) and the robust mode's parts on their own (the baseline
/// learner, learning and ready; the heading loop; two RLS estimators): any sample is
/// accepted with bounded outputs and a finite state, or refused by name without a change.
fn robust_steps<T: Real>(samples: &[[T; 7]]) -> Result<(), TestCaseError> {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    let dp = DriveParams::<T>::platform();
    let (v_min, v_max) = (dp.speed.voltage_min, dp.speed.voltage_max);
    let bp = dp.baseline_default();
    let ready = BaselineParams {
        learning_time: T::zero(),
        ..bp
    };
    let mut drives = [
        DriveController::new(dp).unwrap(),
        DriveController::new(dp.robust(sand_and_cement())).unwrap(),
        DriveController::new(DriveParams {
            baseline: Some(ready),
            ..dp.robust(sand_and_cement())
        })
        .unwrap(),
        // with a gyro (its sample the speed reference's value, below)
        DriveController::new(DriveParams {
            gyro: Some(DriveParams::platform().gyro_default()),
            ..dp.robust(sand_and_cement())
        })
        .unwrap(),
    ];
    let learner = |b| {
        BaselineLearner::new(
            b,
            &dp.observer_params(Side::Left),
            dp.observer.friction_epsilon,
            dp.sample_time,
        )
        .unwrap()
    };
    let mut baselines = [learner(bp), learner(ready)];
    // the heading loop alone with its slip lead lagged (the drives run it unlagged)
    let lagged = HeadingParams {
        slip_lag: HeadingLag::Seconds(dp.slip_estimate_lag()),
        lead_lag: Some(HeadingLag::SlipEstimate),
        ..dp.heading_default()
    };
    let mut heading = HeadingHold::new(lagged, &dp.geometry, dp.sample_time).unwrap();
    let mut rls = [
        Rls::<T, 3>::new(bp.rls).unwrap(),
        Rls::<T, 3>::new(RlsParams {
            forgetting: c(0.99),
            initial_covariance: c(1e4),
            max_covariance: c(1e5),
        })
        .unwrap(),
    ];
    let drive_names = [
        "left_current",
        "right_current",
        "left_speed",
        "right_speed",
        "speed_reference",
        "yaw_rate_reference",
        "supply_voltage",
        "yaw_rate",
        "state",
    ];
    for &v in samples {
        let input = TwoWheelInput {
            speed_reference: v[0],
            yaw_rate_reference: v[1],
            left_current: v[2],
            right_current: v[3],
            left_speed: v[4],
            right_speed: v[5],
            supply_voltage: Some(v[6]),
            yaw_rate: None,
        };
        for (k, drive) in drives.iter_mut().enumerate() {
            let (before, state) = (*drive, drive.state());
            let input = if k == 3 {
                TwoWheelInput {
                    yaw_rate: Some(v[0]),
                    ..input
                }
            } else {
                input
            };
            match drive.step(&input.into()) {
                Ok(o) => {
                    let [[vl, vr]] = o.voltages();
                    prop_assert!(vl >= v_min && vl <= v_max && vr >= v_min && vr <= v_max);
                    prop_assert!(
                        all_finite(&drive.state()),
                        "{:?} -> {:?}",
                        input,
                        drive.state()
                    );
                }
                Err(e) => {
                    prop_assert!(drive_names.contains(&name_of(e)), "{:?}", e);
                    prop_assert_eq!(drive.state(), state);
                    prop_assert_eq!(*drive, before);
                }
            }
        }
        for b in &mut baselines {
            let before = format!("{b:?}");
            match b.step([v[2], v[3]], [v[4], v[5]]) {
                Ok(o) => {
                    prop_assert!(all_finite(&o.residual) && all_finite(&o.baseline));
                    prop_assert!(all_finite(&b.state()), "{:?}", b.state());
                }
                Err(e) => {
                    prop_assert_eq!(name_of(e), "sample");
                    prop_assert_eq!(format!("{b:?}"), before);
                }
            }
        }
        let before = format!("{heading:?}");
        match heading.step(v[1], [v[4], v[5]], [v[2], v[3]], v[0], v[6] > T::zero()) {
            Ok(o) => {
                prop_assert!(o.yaw_rate.abs() <= dp.heading_default().yaw_rate_limit);
                prop_assert!(o.heading.is_finite() && o.integral.is_finite());
                prop_assert!(all_finite(&heading.state()), "{:?}", heading.state());
            }
            Err(e) => {
                prop_assert_eq!(name_of(e), "sample");
                prop_assert_eq!(format!("{heading:?}"), before);
            }
        }
        for r in &mut rls {
            let before = *r;
            match r.step(&[v[0], v[1], v[2]], v[3]) {
                Ok(o) => {
                    prop_assert!(o.covariance_trace <= r.params().max_covariance);
                    prop_assert!(o.error.is_finite() && all_finite(r.theta()));
                    prop_assert!(all_finite(&r.state()), "{:?}", r.state());
                }
                Err(e) => {
                    prop_assert_eq!(name_of(e), "sample");
                    prop_assert_eq!(*r, before);
                }
            }
        }
    }
    Ok(())
}

// Samples the properties above found that once left a non-finite state behind when accepted.

#[test]
fn a_heading_hold_refuses_a_non_finite_yaw_rate_reference_at_its_limit() {
    let p = DriveParams::<f64>::platform();
    let alone = HeadingParams {
        slip_lag: HeadingLag::Seconds(p.slip_estimate_lag()),
        ..p.heading_default()
    };
    let mut h = HeadingHold::new(alone, &p.geometry, p.sample_time).unwrap();
    // the right wheel 10^5 rad/s faster for one period: 2.5 rad, the command at its limit
    h.step(0.0, [0.0, 1e5], [0.0; 2], 0.0, true).unwrap();
    assert_eq!(h.yaw_rate(), -1.0);
    let before = h;
    assert_eq!(
        h.step(f64::NAN, [0.0; 2], [0.0; 2], 0.0, true),
        Err(Error::NonFinite { name: "sample" })
    );
    assert!(all_finite(&h.state()), "{:?}", h.state());
    assert_eq!(h, before);
}

#[test]
fn a_baseline_learner_refuses_a_residual_difference_that_overflows() {
    let p = DriveParams::<f64>::platform();
    let mut b = BaselineLearner::new(
        p.baseline_default(),
        &p.observer_params(Side::Left),
        p.observer.friction_epsilon,
        p.sample_time,
    )
    .unwrap();
    let before = b;
    // at rest (not driving, so the noise mean does not see d): T̃_L − T̃_R = +∞
    assert_eq!(
        b.step([f64::MAX, -f64::MAX], [0.0; 2]),
        Err(Error::NonFinite { name: "sample" })
    );
    assert!(all_finite(&b.state()), "{:?}", b.state());
    assert_eq!(b, before);
    // and an ordinary sample is still taken
    assert!(b.step([0.01, 0.01], [40.0; 2]).is_ok());
}

#[test]
fn the_robust_drive_keeps_a_finite_heading_reference_under_a_huge_yaw_rate_reference() {
    let mut d =
        DriveController::new(DriveParams::<f64>::platform().robust(sand_and_cement())).unwrap();
    let mut input = TwoWheelInput {
        speed_reference: 0.2,
        yaw_rate_reference: 5e306,
        left_current: 0.2,
        right_current: 0.2,
        left_speed: 40.0,
        right_speed: 40.0,
        supply_voltage: Some(12.0),
        yaw_rate: None,
    };
    // ψ* grows by Ts·ψ̇* = 5e303 rad a period: past f64::MAX after 36 000 periods
    for _ in 0..40_000 {
        let _ = d.step(&input.into());
        assert!(all_finite(&d.state()), "{:?}", d.state().heading);
    }
    input.yaw_rate_reference = 0.0;
    let out = d.step(&input.into()).unwrap();
    assert!(out.heading.unwrap().yaw_rate.abs() < 1.0);
}

#[test]
fn an_rls_estimator_refuses_an_update_whose_covariance_overflows() {
    let p = DriveParams::<f64>::platform().baseline_default().rls;
    let mut rls = Rls::<f64, 3>::new(p).unwrap();
    // huge regressors (found by the property above) leave P with a tiny off-diagonal term
    for phi in [
        [-6.101537824484586e272, 0.0, 0.0],
        [0.0, 3.557645794275299e83, 0.0],
        [6.944162008838553e37, 0.0, -5.3723281029030456e66],
    ] {
        rls.step(&phi, 0.0).unwrap();
    }
    assert!(all_finite(&rls.state()));
    let before = rls;
    // the next one overflows P[0][0]: refused, or taken with a finite P
    match rls.step(&[0.0, 3.0267132561194364e83, -2.519576333160783e281], 0.0) {
        Ok(_) => assert!(all_finite(&rls.state()), "{:?}", rls.state()),
        Err(e) => {
            assert_eq!(e, Error::NonFinite { name: "sample" });
            assert_eq!(rls, before);
        }
    }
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

    #[test]
    fn robust_steps_accept_or_refuse_cleanly_in_f64(s in prop::collection::vec(prop::array::uniform7(f64s()), 1..40)) {
        robust_steps(&s)?;
    }

    #[test]
    fn robust_steps_accept_or_refuse_cleanly_in_f32(s in prop::collection::vec(prop::array::uniform7(f32s()), 1..40)) {
        robust_steps(&s)?;
    }
}

// The drives on several axles (four and six wheels) and the six-wheel plant.

use terrain_observer::DriveInput;

/// The largest drive fuzzed: 3 + 4·3 values a period.
const WHEEL_VALUES: usize = 15;

/// The input of one period of a drive on `N` axles from `[speed_reference,
/// yaw_rate_reference, supply_voltage, current[0][0], current[0][1], current[1][0], …,
/// speed[0][0], …]` (3 + 4N values used).
fn wheel_input<T: Real, const N: usize>(v: &[T; WHEEL_VALUES]) -> DriveInput<T, N> {
    DriveInput {
        speed_reference: v[0],
        yaw_rate_reference: v[1],
        supply_voltage: Some(v[2]),
        current: core::array::from_fn(|k| core::array::from_fn(|s| v[3 + 2 * k + s])),
        speed: core::array::from_fn(|k| core::array::from_fn(|s| v[3 + 2 * N + 2 * k + s])),
        yaw_rate: None,
    }
}

/// The input a refusal of `input` must name: the first non-finite current (axle by axle,
/// left before right), then speed, as `left_current_k`, `right_speed_k`, …; then the
/// references and the supply; `None` if every input is finite.
fn first_non_finite<T: Real, const N: usize>(input: &DriveInput<T, N>) -> Option<String> {
    let sides = ["left", "right"];
    for (quantity, values) in [("current", &input.current), ("speed", &input.speed)] {
        for (k, axle) in values.iter().enumerate() {
            for (s, x) in axle.iter().enumerate() {
                if !x.is_finite() {
                    return Some(format!("{}_{quantity}_{k}", sides[s]));
                }
            }
        }
    }
    [
        (input.speed_reference, "speed_reference"),
        (input.yaw_rate_reference, "yaw_rate_reference"),
        (input.supply_voltage.unwrap_or(T::zero()), "supply_voltage"),
    ]
    .iter()
    .find(|(x, _)| !x.is_finite())
    .map(|&(_, name)| name.to_string())
}

/// The drive on `N` axles (the paper's law, the robust mode, and the robust mode with a
/// baseline that is ready at once) fed the hostile samples of the two-wheel drive in every
/// wheel's current and speed and in the references, and now and then the applied voltages
/// from them: an accepted step has voltages within the speed loops' limits, a finite output
/// and a finite state; a step with a non-finite input is refused naming the first one (an
/// overflow of finite inputs names `"state"`), and leaves the whole controller as it was.
fn wheel_steps<T: Real, const N: usize>(
    samples: &[([T; WHEEL_VALUES], bool)],
) -> Result<(), TestCaseError> {
    let dp = DriveParams::<T>::platform();
    let (v_min, v_max) = (dp.speed.voltage_min, dp.speed.voltage_max);
    let ready = BaselineParams {
        learning_time: T::zero(),
        ..dp.baseline_default()
    };
    let mut drives = [
        DriveController::<T, N>::new(dp).unwrap(),
        DriveController::<T, N>::new(DriveParams {
            side: Some(DriveParams::platform().side_default()),
            ..dp.robust(sand_and_cement())
        })
        .unwrap(),
        DriveController::<T, N>::new(DriveParams {
            baseline: Some(ready),
            side: Some(DriveParams::platform().side_default()),
            ..dp.robust(sand_and_cement())
        })
        .unwrap(),
    ];
    let (mut accepted, mut refused) = (0usize, 0usize);
    for (v, applied) in samples {
        let input = wheel_input::<T, N>(v);
        let expected = first_non_finite(&input);
        for drive in &mut drives {
            if *applied {
                let voltages: [[T; 2]; N] = core::array::from_fn(|k| [v[3 + 2 * k], v[4 + 2 * k]]);
                let before = *drive;
                match drive.set_applied_voltages(voltages) {
                    Ok(()) => {
                        for (axle, given) in drive.state().axles.iter().zip(&voltages) {
                            prop_assert_eq!(axle.last_voltage, *given);
                        }
                    }
                    Err(e) => {
                        let name = name_of(e);
                        prop_assert!(
                            name.starts_with("left_voltage_") || name.starts_with("right_voltage_"),
                            "{:?}",
                            e
                        );
                        prop_assert_eq!(*drive, before);
                    }
                }
            }
            let (before, state) = (*drive, drive.state());
            match drive.step(&input) {
                Ok(o) => {
                    accepted += 1;
                    prop_assert!(expected.is_none(), "{:?} accepted", input);
                    for axle in o.voltages() {
                        for u in axle {
                            prop_assert!(u >= v_min && u <= v_max, "{:?}", u);
                        }
                    }
                    prop_assert!(o.torque.output.is_finite());
                    prop_assert!(all_finite(&o), "{:?} -> {:?}", input, o);
                    prop_assert!(
                        all_finite(&drive.state()),
                        "{:?} -> {:?}",
                        input,
                        drive.state()
                    );
                }
                Err(e) => {
                    refused += 1;
                    let name = name_of(e);
                    prop_assert_eq!(name, expected.as_deref().unwrap_or("state"), "{:?}", input);
                    prop_assert_eq!(drive.state(), state);
                    prop_assert_eq!(*drive, before);
                }
            }
        }
    }
    prop_assert_eq!(accepted + refused, 3 * samples.len());
    Ok(())
}

/// The six-wheel plant fed hostile voltages: finite ones are taken, a non-finite one is
/// refused naming `"voltage"` with the whole plant as it was.
#[cfg(feature = "sim")]
fn plant_steps(samples: &[[f64; 6]]) -> Result<(), TestCaseError> {
    use terrain_observer::sim::{Ground, Patch, SkidSteer, SkidSteerParams};
    let map = Patch::split(Ground::SAND, Ground::CEMENT);
    let mut robot = SkidSteer::new(SkidSteerParams::<3>::platform(0.15), 1e-3).unwrap();
    for v in samples {
        let voltages = [[v[0], v[1]], [v[2], v[3]], [v[4], v[5]]];
        let before = format!("{robot:?}");
        match robot.step(&voltages, &map) {
            Ok(_) => prop_assert!(v.iter().all(|x| x.is_finite()), "{:?} accepted", v),
            Err(e) => {
                prop_assert!(v.iter().any(|x| !x.is_finite()), "{:?}: {:?}", v, e);
                prop_assert_eq!(e, Error::NonFinite { name: "voltage" });
                prop_assert_eq!(format!("{robot:?}"), before);
            }
        }
    }
    Ok(())
}

/// Periods of ordinary values (`finite`) with up to three of them replaced by `hostile`
/// ones, and one period in ten that also sets the applied voltages.
fn wheel_samples<T: Copy + core::fmt::Debug>(
    finite: impl Strategy<Value = T> + Clone,
    hostile: impl Strategy<Value = T>,
) -> impl Strategy<Value = Vec<([T; WHEEL_VALUES], bool)>> {
    let period = (
        prop::array::uniform15(finite),
        prop::collection::vec((0..WHEEL_VALUES, hostile), 0..4),
        prop::bool::weighted(0.1),
    )
        .prop_map(|(mut v, replaced, applied)| {
            for (i, x) in replaced {
                v[i] = x;
            }
            (v, applied)
        });
    prop::collection::vec(period, 1..40)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn four_wheel_steps_accept_or_refuse_cleanly_in_f64(s in wheel_samples(-1e3..1e3_f64, f64s())) {
        wheel_steps::<f64, 2>(&s)?;
    }

    #[test]
    fn four_wheel_steps_accept_or_refuse_cleanly_in_f32(s in wheel_samples(-1e3..1e3_f32, f32s())) {
        wheel_steps::<f32, 2>(&s)?;
    }

    #[test]
    fn six_wheel_steps_accept_or_refuse_cleanly_in_f64(s in wheel_samples(-1e3..1e3_f64, f64s())) {
        wheel_steps::<f64, 3>(&s)?;
    }

    #[test]
    fn six_wheel_steps_accept_or_refuse_cleanly_in_f32(s in wheel_samples(-1e3..1e3_f32, f32s())) {
        wheel_steps::<f32, 3>(&s)?;
    }
}

#[cfg(feature = "sim")]
proptest! {
    #![proptest_config(config())]

    #[test]
    fn the_six_wheel_plant_takes_finite_voltages_and_refuses_the_rest(
        s in prop::collection::vec(
            (prop::array::uniform6(-24.0..24.0_f64), prop::collection::vec((0..6usize, f64s()), 0..3))
                .prop_map(|(mut v, replaced)| {
                    for (i, x) in replaced {
                        v[i] = x;
                    }
                    v
                }),
            1..40,
        )
    ) {
        plant_steps(&s)?;
    }
}

// The slope probe of the robust drive.

use terrain_observer::drive::slope::{DitherParams, ProbeParams, SlopeCommand, SlopeProbe};
use terrain_observer::{TorqueDiffOutput, TwoWheelOutput, WheelOutput};

/// A drive's output from `[left torque, right torque, left voltage, right voltage]`, the
/// heavier side the larger torque's (active unless they are equal or not comparable).
fn probe_output<T: Real>(v: &[T; 7]) -> TwoWheelOutput<T> {
    let wheel = |t: T, u: T| {
        let mut w = WheelOutput::<T>::default();
        w.observer.torque = t;
        w.speed.voltage = u;
        w
    };
    let heavier = if v[0] > v[1] {
        Some(Side::Left)
    } else if v[1] > v[0] {
        Some(Side::Right)
    } else {
        None
    };
    TwoWheelOutput {
        left: wheel(v[0], v[2]),
        right: wheel(v[1], v[3]),
        torque: TorqueDiffOutput {
            active: heavier.is_some(),
            heavier,
            ..TorqueDiffOutput::default()
        },
        correction_enabled: true,
        faults: Default::default(),
        baseline: None,
        heading: None,
        gyro: None,
    }
}

/// Whether a probe's period is sound: a gain in [0, 1], a finite dither, a slope to set
/// finite and positive (so the drive takes it).
fn sound<T: Real>(o: &terrain_observer::drive::slope::ProbeOutput<T>) -> bool {
    let set_ok = match o.command {
        SlopeCommand::Set { slope, .. } => slope.is_finite() && slope > T::zero(),
        _ => true,
    };
    o.gain >= T::zero() && o.gain <= T::one() && o.dither.iter().all(|d| d.is_finite()) && set_ok
}

/// The slope probe fed arbitrary drive outputs and inputs (no panic; a refusal names the
/// value and changes nothing), and the probe on a robust drive as a user runs it (apply,
/// step, update, command): every output the drive accepts, the probe accepts, and its
/// command the drive takes.
fn probe_steps<T: Real>(samples: &[[T; 7]]) -> Result<(), TestCaseError> {
    let dp = DriveParams::<T>::platform().robust(sand_and_cement());
    // windows of 20 periods, so that sequences of a few dozen periods finish some
    let quick = ProbeParams {
        dither: DitherParams {
            frequencies: [nalgebra::convert(100.0), nalgebra::convert(200.0)],
            window: nalgebra::convert(0.02),
            settle: T::zero(),
            ..DitherParams::platform()
        },
        hold: T::zero(),
        ..ProbeParams::platform()
    };
    let mut alone = SlopeProbe::new(quick, &dp).unwrap();
    let mut probe = SlopeProbe::new(quick, &dp).unwrap();
    let mut drive = DriveController::new(dp).unwrap();
    let names = [
        "left_speed",
        "right_speed",
        "supply_voltage",
        "left_voltage",
        "right_voltage",
        "left_torque",
        "right_torque",
    ];
    for v in samples {
        let input = TwoWheelInput {
            speed_reference: nalgebra::convert(0.3),
            yaw_rate_reference: T::zero(),
            left_current: v[0],
            right_current: v[1],
            left_speed: v[4],
            right_speed: v[5],
            supply_voltage: Some(v[6]),
            yaw_rate: None,
        };
        let before = alone;
        match alone.update(&probe_output(v), &input) {
            Ok(o) => prop_assert!(sound(&o), "{:?}", o),
            Err(e) => {
                prop_assert!(names.contains(&name_of(e)), "{:?}", e);
                prop_assert_eq!(alone, before);
            }
        }
        let mut input = input;
        probe.apply(&mut input);
        if let Ok(out) = drive.step(&input.into()) {
            let o = probe.update(&out.into(), &input);
            prop_assert!(o.is_ok(), "{:?} -> {:?}", input, o);
            let o = o.unwrap();
            prop_assert!(sound(&o), "{:?}", o);
            prop_assert!(o.command.apply_to(&mut drive).is_ok());
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn the_slope_probe_accepts_or_refuses_cleanly_in_f64(s in prop::collection::vec(prop::array::uniform7(f64s()), 1..60)) {
        probe_steps(&s)?;
    }

    #[test]
    fn the_slope_probe_accepts_or_refuses_cleanly_in_f32(s in prop::collection::vec(prop::array::uniform7(f32s()), 1..60)) {
        probe_steps(&s)?;
    }
}
