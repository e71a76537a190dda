//! Zero heap allocation in every `step` of the crate, proven with a counting global
//! allocator (`allocation-counter`, thread-local counts). Run with
//! `cargo test --features count-allocations --test alloc` (the README's test command does).
#![cfg(feature = "count-allocations")]

mod common;
use allocation_counter::measure;
use common::sand_and_cement;
use terrain_observer::{
    BaselineLearner, BaselinePhase, Discretisation, DisturbanceObserver, DisturbanceObserverBank,
    DriveController, DriveParams, FaultDetector, FaultSample, HeadingHold, HeadingLag,
    HeadingParams, LowPass, Motor, MotorParams, ObserverParams, OffsetCalibration, OnePole, Rls,
    RollingTorqueObserver, Side, SpeedController, TerrainEstimator, TorqueDiffController,
    TorquePdController, TorquePdParams, TwoWheelInput, WheelPair,
};

/// Samples that visit every path: ordinary, large, zero, NaN and infinite.
fn sample(k: u32) -> f64 {
    match k % 11 {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => -1e300,
        3 => 0.0,
        _ => (f64::from(k) * 0.37).sin() * 50.0,
    }
}

fn assert_no_allocation(name: &str, f: impl FnOnce()) {
    let info = measure(f);
    assert_eq!(
        info.count_total, 0,
        "{name} allocated {} times ({} bytes)",
        info.count_total, info.bytes_total
    );
}

#[test]
fn no_step_of_the_crate_allocates() {
    // the counter itself works
    assert_eq!(
        measure(|| drop(std::hint::black_box(vec![1u8; 16]))).count_total,
        1
    );

    let mp = MotorParams::<f64>::platform_motor_1();
    let op = ObserverParams::from_motor(&mp, 50.0, Discretisation::Tustin);
    let mut motor = Motor::new(mp, 1e-4, Discretisation::ZeroOrderHold).unwrap();
    let mut lp = LowPass::new(50.0, 1e-3, Discretisation::Tustin).unwrap();
    let mut dob = DisturbanceObserver::new(op, 1e-3).unwrap();
    let mut rtob = RollingTorqueObserver::new(op, mp.friction(0.5), 1e-3).unwrap();
    let mut bank = DisturbanceObserverBank::<f64, 64>::new(op, 1e-3).unwrap();
    let dp = DriveParams::<f64>::platform();
    let ts = dp.sample_time;
    let mut terrain = TerrainEstimator::new(dp.terrain, &dp.geometry.wheel, ts).unwrap();
    let pair = WheelPair::new(0.003).unwrap();
    let mut torque = TorqueDiffController::new(dp.torque, ts).unwrap();
    let mut speed = SpeedController::new(dp.speed_params(Side::Left), ts).unwrap();
    // the parts the drive controller gained: fault detection and offset calibration
    let mut faults = FaultDetector::new(dp.fault, &dp.motors, ts).unwrap();
    let mut calibration = OffsetCalibration::<f64>::new();
    calibration.start();
    let mut drive = DriveController::new(dp).unwrap();
    // the robust mode and its parts on their own
    let mut robust = DriveController::new(dp.robust(sand_and_cement())).unwrap();
    let mut gyro = DriveController::new(DriveParams {
        gyro: Some(DriveParams::platform().gyro_default()),
        ..dp.robust(sand_and_cement())
    })
    .unwrap();
    let bp = dp.baseline_default();
    let mut baseline = BaselineLearner::new(
        bp,
        &dp.observer_params(Side::Left),
        dp.observer.friction_epsilon,
        ts,
    )
    .unwrap();
    let alone = HeadingParams {
        slip_lag: HeadingLag::Seconds(dp.slip_estimate_lag()),
        ..dp.heading_default()
    };
    let mut heading = HeadingHold::new(alone, &dp.geometry, ts).unwrap();
    let mut rls = Rls::<f64, 3>::new(bp.rls).unwrap();
    // the parts of a user's own loop
    let mut given = Motor::from_discrete(*motor.model()).unwrap();
    let op = dp.observer_params(Side::Left);
    let op = ObserverParams {
        method: Discretisation::ZeroOrderHold,
        ..op
    };
    let mut formed = DisturbanceObserver::new(op, ts)
        .unwrap()
        .with_form::<OnePole>()
        .unwrap();
    let mut pd = TorquePdController::new(
        TorquePdParams {
            dead_band: 0.003,
            kp: 20.0,
            kd: 0.01,
            derivative_time_constant: 0.0,
            output_limit: 24.0,
        },
        ts,
    )
    .unwrap();
    let (i, w) = ([0.3; 64], [20.0; 64]);
    let mut out = [0.0; 64];

    assert_no_allocation("steps", || {
        for k in 0..20_000u32 {
            let (a, b, c) = (sample(k), sample(k + 3), sample(k + 7));
            let _ = motor.step(a, b * 1e-3);
            let _ = lp.step(a);
            let _ = dob.step(a, b);
            let _ = rtob.step(a, b);
            let _ = bank.step(&i, &w, &mut out);
            let _ = terrain.step(a * 1e-3, b);
            let _ = pair.compare(a, b);
            let _ = torque.step(a * 1e-3, c * 1e-3);
            let _ = speed.step(a, b, c);
            let _ = given.step(a, b * 1e-3);
            let _ = formed.step(a, b);
            let _ = pd.step(a * 1e-3, c * 1e-3);
            let _ = speed.step_with_voltage(a, b, c, a * 0.1);
            let _ = faults.step(&FaultSample {
                current: [a * 0.01, b * 0.01],
                speed: [c, a],
                torque: [a * 1e-3, c * 1e-3],
                voltage: [b, c],
            });
            let _ = calibration.step(a * 1e-3);
            let input = TwoWheelInput {
                speed_reference: 0.3,
                yaw_rate_reference: 0.0,
                left_current: a * 0.01,
                right_current: b * 0.01,
                left_speed: c,
                right_speed: a,
                supply_voltage: Some(b),
                yaw_rate: None,
            };
            let _ = drive.step(&input.into());
            let _ = robust.step(&input.into());
            let _ = gyro.step(
                &TwoWheelInput {
                    yaw_rate: Some(a * 1e-2),
                    ..input
                }
                .into(),
            );
            let _ = baseline.step([a * 1e-3, b * 1e-3], [c, a]);
            let _ = heading.step(a * 1e-3, [b, c], [a * 1e-3, c * 1e-3], b * 1e-2, a > 0.0);
            let _ = rls.step(&[a, b * 1e-2, c * 1e-2], c * 1e-3);
        }
    });
    // the samples took both baselines past their learning: both phases ran inside
    assert_eq!(
        robust.state().baseline.map(|b| b.phase),
        Some(BaselinePhase::Ready)
    );
    assert_eq!(baseline.state().phase, BaselinePhase::Ready);
}

#[test]
fn the_slope_probe_and_its_estimator_do_not_allocate_per_period() {
    use terrain_observer::drive::slope::{DitherParams, ProbeParams, ProbePhase, SlopeProbe};
    let dp = DriveParams::<f64>::platform().robust(sand_and_cement());
    let mut drive = DriveController::new(dp).unwrap();
    // short windows, so that several finish inside
    let p = ProbeParams {
        dither: DitherParams {
            frequencies: [100.0, 200.0],
            window: 0.02,
            ..DitherParams::platform()
        },
        hold: 0.0,
        ..ProbeParams::platform()
    };
    let mut probe = SlopeProbe::new(p, &dp).unwrap();
    let mut finished = 0u32;
    let mut probing = false;
    assert_no_allocation("slope probe", || {
        for k in 0..20_000u32 {
            let (a, b) = (sample(k), sample(k + 3));
            let mut input = TwoWheelInput {
                speed_reference: 0.3,
                yaw_rate_reference: 0.0,
                left_current: if k > 5_000 { 0.6 } else { 0.3 },
                right_current: 0.3,
                left_speed: 60.0 + if a.is_finite() { a * 0.01 } else { 0.0 },
                right_speed: 60.0,
                supply_voltage: Some(b),
                yaw_rate: None,
            };
            probe.apply(&mut input);
            if let Ok(out) = drive.step(&input.into()) {
                if let Ok(o) = probe.update(&out.into(), &input) {
                    let _ = o.command.apply_to(&mut drive);
                    finished += u32::from(o.finished);
                    probing |= o.phase == ProbePhase::Probing;
                }
            }
        }
    });
    // the samples took the probe through its windows
    assert!(probing && finished > 10, "{finished}");
}

#[cfg(feature = "sim")]
#[test]
fn the_simulated_plant_and_sensors_do_not_allocate_per_step() {
    use terrain_observer::sim::{Ground, Patch, Robot, RobotParams, SensorParams, Sensors};
    let map = Patch::split(Ground::SAND, Ground::CEMENT);
    let mut robot = Robot::new(RobotParams::platform(), 2.5e-4).unwrap();
    let mut sensors = Sensors::new(SensorParams::default()).unwrap();
    assert_no_allocation("plant", || {
        for _ in 0..10_000 {
            let m = sensors.read(robot.state(), 1e-3);
            let v = 6.0 + m.left_current;
            for _ in 0..4 {
                robot.step(v, v, &map).unwrap();
            }
        }
    });
}

#[test]
#[cfg(feature = "sim")]
fn the_terramechanics_model_does_not_allocate_per_force() {
    use terrain_observer::sim::{BekkerWong, RigidWheel, SoilParams};
    let wheel = RigidWheel {
        diameter: 1.0,
        width: 0.3,
        load: 10e3,
    };
    let model = BekkerWong::new(SoilParams::DRY_SAND, wheel).unwrap();
    assert_no_allocation("terramechanics", || {
        for k in 0..10_000u32 {
            let s = f64::from(k) / 5_000.0 - 1.0;
            let _ = model.forces(s);
            let _ = model.forces(f64::NAN);
        }
    });
}

#[test]
fn the_six_wheel_drive_does_not_allocate_per_step() {
    use terrain_observer::DriveInput;
    let dp = DriveParams::<f64>::platform();
    let mut drive = DriveController::<f64, 3>::new(dp).unwrap();
    let side = Some(DriveParams::platform().side_default());
    let mut robust = DriveController::<f64, 3>::new(DriveParams {
        side,
        ..dp.robust(sand_and_cement())
    })
    .unwrap();
    assert_no_allocation("six-wheel steps", || {
        for k in 0..20_000u32 {
            let (a, b, c) = (sample(k), sample(k + 3), sample(k + 7));
            let input = DriveInput {
                speed_reference: 0.3,
                yaw_rate_reference: 0.0,
                current: [
                    [a * 0.01, b * 0.01],
                    [c * 0.01, a * 0.01],
                    [b * 0.01, c * 0.01],
                ],
                speed: [[c, a], [b, c], [a, b]],
                supply_voltage: Some(b),
                yaw_rate: None,
            };
            let _ = drive.step(&input);
            let _ = robust.step(&input);
            let _ = drive.set_applied_voltages([[a, b], [b, c], [c, a]]);
        }
    });
    // the samples took the baseline past its learning: both phases ran inside
    assert_eq!(
        robust.state().baseline.map(|b| b.phase),
        Some(BaselinePhase::Ready)
    );
}

#[cfg(feature = "sim")]
#[test]
fn a_closed_loop_period_of_the_six_wheel_robot_does_not_allocate() {
    use terrain_observer::DriveInput;
    use terrain_observer::sim::{
        Ground, Patch, SensorParams, SkidSensors, SkidSteer, SkidSteerParams, skid_steer_controller,
    };
    let map = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.3, 1.0);
    let params = SkidSteerParams::<3>::platform(0.15);
    let dp = skid_steer_controller(&params);
    let ts = dp.sample_time;
    for controller in [dp, dp.robust(sand_and_cement())] {
        let mut robot = SkidSteer::new(params, ts).unwrap();
        let mut sensors = SkidSensors::<3>::new(SensorParams::default()).unwrap();
        let mut drive = DriveController::<f64, 3>::new(controller).unwrap();
        assert_no_allocation("six-wheel closed loop", || {
            for k in 0..5_000u32 {
                let m = sensors.read(robot.state(), ts);
                let input = DriveInput {
                    speed_reference: 0.3 * (f64::from(k) * ts / 0.5).min(1.0),
                    yaw_rate_reference: 0.0,
                    current: m.current,
                    speed: m.speed,
                    supply_voltage: Some(12.0),
                    yaw_rate: None,
                };
                let out = drive.step(&input).unwrap();
                robot.step(&out.voltages(), &map).unwrap();
            }
        });
        // five seconds at 0.3 m/s: over the sand strip and past it
        assert!(robot.state().x > 1.0, "{}", robot.state().x);
    }
}
