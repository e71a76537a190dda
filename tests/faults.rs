//! Sensor and actuator faults in the sand experiment: with fault detection on (the
//! default), the algorithm never leaves the robot more than 5 cm further off its line than
//! plain speed control does with the same fault, as long as the supply is measured.
#![cfg(feature = "sim")]

#[path = "../examples/faults.rs"]
#[allow(dead_code)]
mod faults;

use terrain_observer::sim::{Ground, Patch, Scenario};

#[test]
fn with_detection_no_fault_makes_the_algorithm_worse_than_speed_control() {
    no_fault_makes_it_worse(|sc| sc);
}

/// The robust mode's fault check lets the residual grow with the speed, and a current offset
/// from the start is then no longer detected: its learned baselines take it in instead.
#[test]
fn in_the_robust_mode_no_fault_makes_the_algorithm_worse_than_speed_control() {
    no_fault_makes_it_worse(faults::robust);
}

fn no_fault_makes_it_worse(mode: fn(Scenario) -> Scenario) {
    let map = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5);
    for (name, sc) in faults::cases() {
        let sc = mode(sc);
        if !sc.supply.measured {
            continue; // an unmeasured sag looks like a sensor fault: see the next test
        }
        let without = Scenario {
            correction: false,
            ..sc
        }
        .run(&map, false)
        .unwrap()
        .metrics;
        let with = sc.run(&map, false).unwrap().metrics;
        assert!(
            with.max_lateral_m <= without.max_lateral_m + 0.05,
            "{name}: with {:.3} m, without {:.3} m",
            with.max_lateral_m,
            without.max_lateral_m
        );
    }
}

/// Sensor faults are detected, and a measured sag or a low supply is not. A wrong datasheet
/// (every nominal constant scaled) is detected too: its R and Kv break the electrical
/// equation, which the detection cannot tell from a sensor fault.
#[test]
fn sensor_faults_are_detected_and_a_measured_sag_is_not_taken_for_one() {
    let map = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5);
    for (name, sc) in faults::cases() {
        let m = sc.run(&map, false).unwrap().metrics;
        let sensor_fault = name.contains("encoder")
            || name.contains("current")
            || name.contains("not measured")
            || name.contains("nominal model");
        if sensor_fault {
            assert!(
                m.fallback_fraction > 0.2,
                "{name}: fallback {:.3}",
                m.fallback_fraction
            );
        } else {
            assert!(
                m.fallback_fraction < 0.01,
                "{name}: fallback {:.3}",
                m.fallback_fraction
            );
        }
    }
}
