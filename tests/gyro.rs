//! The drive with a yaw-rate gyro in the simulator: the gyro holds the line the encoders
//! cannot see, and each injected gyro fault ends near the sensorless robust mode (fixed
//! seeds).
#![cfg(feature = "sim")]

use terrain_observer::DriveParams;
use terrain_observer::gyro::GyroStatus;
use terrain_observer::sim::ground::slip_params;
use terrain_observer::sim::gyro::{GyroFault, GyroModel};
use terrain_observer::sim::{Ground, Metrics, Patch, Scenario};

/// A consumer gyro: 0.3 °/s of turn-on bias, 0.01 °/s/√Hz, 1 % scale error, its own seed.
fn mems() -> GyroModel {
    GyroModel::consumer(7)
}

/// The left sand strip from 1 m to 2.5 m, a sand that slips more than the slip model's
/// (its traction curve's c2 3.5 instead of the preset's).
fn strip() -> Patch {
    let sand = Ground {
        c2: 3.5,
        ..Ground::SAND
    };
    Patch::left_strip(Ground::CEMENT, sand, 1.0, 2.5)
}

/// The robust mode on `strip()`; with `gyro` the gyro mode (`DriveParams::robust_gyro`) and
/// the gyro with `fault`.
fn robust(gyro: Option<GyroFault>, trace: bool) -> (Metrics, Vec<f64>) {
    let p = Scenario::platform().controller;
    let sc = Scenario {
        controller: match gyro {
            Some(_) => p.robust_gyro(slip_params()),
            None => p.robust(slip_params()),
        },
        gyro: gyro.map(|f| (mems(), f)),
        ..Scenario::platform()
    };
    let r = sc.run(&strip(), trace).unwrap();
    (r.metrics, r.trace.iter().map(|t| t.t_s).collect())
}

#[test]
fn the_gyro_holds_the_line_the_slip_model_misses_and_the_run_starts_after_the_standstill() {
    let (without, _) = robust(None, false);
    let (with, t) = robust(Some(GyroFault::None), true);
    assert!(with.reached && without.reached);
    assert!(
        with.max_lateral_m < 0.5 * without.max_lateral_m,
        "with the gyro {:.4} m, without {:.4} m",
        with.max_lateral_m,
        without.max_lateral_m
    );
    // the trace begins 1 s before the run (the standstill calibration)
    assert_eq!(t[0], -1.0);
    assert!((with.time_s - (t.len() as f64 * 1e-3 - 1.0)).abs() < 1e-9);
}

#[test]
fn each_gyro_fault_ends_no_more_than_5_cm_worse_than_the_sensorless_mode() {
    let (without, _) = robust(None, false);
    // (gyro times count from the standstill's start: 2.5 s is 1.5 s into the run, on the
    // cement before the strip, where a bias jump can be told from odometry)
    for fault in [
        GyroFault::Stuck { from: 2.5 },
        GyroFault::BiasJump {
            at: 2.5,
            size: 3.0_f64.to_radians(),
        },
        GyroFault::Missing { from: 4.0, to: 6.0 },
    ] {
        let (m, _) = robust(Some(fault), false);
        eprintln!(
            "{fault:?}: max|y| {:.4} m (sensorless {:.4} m)",
            m.max_lateral_m, without.max_lateral_m
        );
        assert!(m.reached, "{fault:?}");
        assert!(
            m.max_lateral_m <= without.max_lateral_m + 0.05,
            "{fault:?}: {:.4} m against {:.4} m",
            m.max_lateral_m,
            without.max_lateral_m
        );
    }
    assert!(GyroStatus::BiasJump.is_fault());
}

/// A bias jump on the strip, where odometry is not taken, so the jump check reads it only
/// once the robot is on firm ground again; the latch then takes back the heading the gyro
/// integrated since its last good block (`gyro` module docs). A jump that turns the robot
/// out of the sand ends within the 5 cm; one that turns it into the sand keeps it there
/// (both wheels on it) until the strip ends, and the run ends more than 5 cm worse than the
/// sensorless mode: a failure, held as measured so a fix shows.
#[test]
fn a_bias_jump_on_the_sand_ends_within_5_cm_unless_it_turns_the_robot_into_the_sand() {
    let (without, _) = robust(None, false);
    // 5 s from the standstill's start is 4 s into the run, on the strip
    for size in [3.0_f64, -3.0] {
        let fault = GyroFault::BiasJump {
            at: 5.0,
            size: size.to_radians(),
        };
        let (m, _) = robust(Some(fault), false);
        eprintln!(
            "{fault:?}: max|y| {:.4} m (sensorless {:.4} m)",
            m.max_lateral_m, without.max_lateral_m
        );
        assert!(m.reached);
        if size > 0.0 {
            assert!(m.max_lateral_m <= without.max_lateral_m + 0.05);
        } else {
            assert!(
                m.max_lateral_m > without.max_lateral_m + 0.05,
                "{:.4} m against {:.4} m: the jump into the sand is handled; update docs/robustness.md",
                m.max_lateral_m,
                without.max_lateral_m
            );
        }
    }
}

#[test]
fn a_four_wheel_skid_steer_robot_with_a_gyro_keeps_nearer_its_line_on_a_side_of_sand() {
    use terrain_observer::sim::SkidScenario;
    let map = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5);
    let sc = SkidScenario::<2>::platform();
    let robust = sc.controller.robust_skid_steer(slip_params());
    let without = SkidScenario {
        controller: robust,
        ..sc
    }
    .run(&map, false)
    .unwrap()
    .metrics;
    let with = SkidScenario {
        controller: DriveParams {
            gyro: Some(DriveParams::platform().gyro_default()),
            ..robust
        },
        gyro: Some((mems(), GyroFault::None)),
        ..sc
    }
    .run(&map, false)
    .unwrap()
    .metrics;
    eprintln!(
        "skid-steer, robust: max|y| {:.4} m with the gyro, {:.4} m without",
        with.max_lateral_m, without.max_lateral_m
    );
    assert!(with.reached);
    assert!(with.max_lateral_m < without.max_lateral_m);
}
