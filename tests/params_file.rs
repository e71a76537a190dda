//! The parameters file: `DriveParams<f64>` as JSON (serde_json) reads back equal, the
//! robust mode's optional parts included, and what a file holds is checked on loading
//! (`DriveParams::validate`) before a controller is built from it.
#![cfg(feature = "serde")]

mod common;
use common::sand_and_cement;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use terrain_observer::{DriveController, DriveParams, Error, Geometry, MotorParams};

fn config() -> Config {
    Config {
        rng_seed: RngSeed::Fixed(0x9a4a),
        ..Config::default()
    }
}

fn round_trip(p: &DriveParams<f64>) -> DriveParams<f64> {
    let json = serde_json::to_string_pretty(p).unwrap();
    serde_json::from_str(&json).unwrap()
}

#[test]
fn the_platform_settings_read_back_equal_in_both_modes() {
    let paper = DriveParams::<f64>::platform();
    assert_eq!(round_trip(&paper), paper);
    assert!(paper.baseline.is_none() && paper.slip.is_none());
    let robust = paper.robust(sand_and_cement());
    let back = round_trip(&robust);
    assert_eq!(back, robust);
    assert!(back.baseline.is_some() && back.heading.is_some() && back.slip.is_some());
}

#[test]
fn a_file_without_the_optional_parts_is_the_paper_mode() {
    let robust = DriveParams::<f64>::platform().robust(sand_and_cement());
    let mut json: serde_json::Value = serde_json::to_value(robust).unwrap();
    for key in ["baseline", "heading", "slip", "side"] {
        json[key] = serde_json::Value::Null;
    }
    // and the part of the fault check's limit that grows with the speed, which the robust
    // mode sets
    json["fault"]["speed_residual_fraction"] = 0.0.into();
    // and the speed scheduling, which the robust mode's slip model replaces, and the speed
    // loops, which the robust mode designs with its heading loop
    json["correction_reference_speed"] = 60.0.into();
    json["speed"] = serde_json::to_value(DriveParams::<f64>::platform().speed).unwrap();
    let p: DriveParams<f64> = serde_json::from_value(json).unwrap();
    assert_eq!(p, DriveParams::platform());
}

#[test]
fn a_file_with_a_bad_value_loads_but_does_not_validate() {
    let mut json = serde_json::to_value(DriveParams::<f64>::platform()).unwrap();
    json["motors"][1]["inductance"] = (-1e-3).into();
    let p: DriveParams<f64> = serde_json::from_value(json).unwrap();
    assert_eq!(p.validate(), Err(Error::NonPositive { name: "inductance" }));
    assert!(DriveController::<f64>::new(p).is_err());
}

#[test]
fn a_file_missing_a_field_is_refused_by_serde_with_its_name() {
    let mut json = serde_json::to_value(DriveParams::<f64>::platform()).unwrap();
    json.as_object_mut().unwrap().remove("sample_time");
    let e = serde_json::from_value::<DriveParams<f64>>(json).unwrap_err();
    assert!(e.to_string().contains("sample_time"), "{e}");
}

proptest! {
    #![proptest_config(config())]

    /// Identified motors (any positive values, as a commissioning run gives them) and any
    /// sample time read back bit for bit.
    #[test]
    fn identified_motors_read_back_bit_for_bit(
        m in proptest::array::uniform7(1e-9f64..1e3),
        n in proptest::array::uniform7(1e-9f64..1e3),
        ts in 1e-5f64..1e-2,
        robust in any::<bool>(),
    ) {
        let motor = |v: [f64; 7]| MotorParams {
            resistance: v[0],
            inductance: v[1],
            back_emf_constant: v[2],
            torque_constant: v[3],
            viscous_friction: v[4],
            coulomb_friction: v[5],
            inertia: v[6],
        };
        let mut p = DriveParams::new(Geometry::platform(), motor(m), motor(n), ts).unwrap();
        if robust {
            p = p.robust(sand_and_cement());
        }
        let back = round_trip(&p);
        prop_assert_eq!(back, p);
        for k in 0..2 {
            prop_assert_eq!(back.motors[k].inertia.to_bits(), p.motors[k].inertia.to_bits());
        }
    }
}

#[cfg(feature = "sim")]
#[test]
fn the_written_out_sand_and_cement_curves_are_the_simulators() {
    assert_eq!(
        sand_and_cement::<f64>(),
        terrain_observer::sim::ground::slip_params()
    );
}
