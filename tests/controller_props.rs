//! Property tests of the controllers: arbitrary (finite and non-finite) inputs never panic,
//! refused samples change nothing, and accepted outputs are finite and inside their limits.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use terrain_observer::{
    DriveController, DriveParams, Side, SpeedController, SpeedParams, TorqueDiffController,
    TwoWheelInput, TwoWheelOutput,
};

fn config() -> Config {
    Config {
        cases: 512,
        rng_seed: RngSeed::Fixed(0xc0de),
        ..Config::default()
    }
}

/// Mostly physical values, sometimes anything at all.
fn sample() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -100.0..100.0_f64,
        1 => prop::num::f64::ANY,
        1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX, -f64::MAX, f64::MIN_POSITIVE, 1e-310]),
    ]
}

fn drive_input() -> impl Strategy<Value = TwoWheelInput<f64>> {
    (sample(), sample(), sample(), sample(), sample(), sample()).prop_map(
        |(v, w, il, ir, sl, sr)| TwoWheelInput {
            speed_reference: v,
            yaw_rate_reference: w,
            left_current: il,
            right_current: ir,
            left_speed: sl,
            right_speed: sr,
            supply_voltage: None,
            yaw_rate: None,
        },
    )
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn the_drive_controller_never_panics_and_stays_in_its_limits(inputs in prop::collection::vec(drive_input(), 1..80), correction in any::<bool>()) {
        let p = DriveParams::<f64>::platform();
        let mut d = DriveController::new(p).unwrap();
        d.set_correction(correction);
        for input in inputs {
            let before = d;
            match d.step(&input.into()).map(TwoWheelOutput::from) {
                Ok(out) => {
                    for (w, sp) in [(&out.left, p.speed_params(Side::Left)), (&out.right, p.speed_params(Side::Right))] {
                        prop_assert!(w.speed.voltage.is_finite());
                        prop_assert!(w.speed.voltage >= sp.voltage_min && w.speed.voltage <= sp.voltage_max);
                        prop_assert!(w.reference.abs() <= w.base_reference.abs());
                        prop_assert!(w.reference * w.base_reference >= 0.0, "never reversed");
                        prop_assert!(w.observer.torque.is_finite());
                        prop_assert!(w.speed.integral >= sp.voltage_min && w.speed.integral <= sp.voltage_max);
                    }
                    let t = out.torque;
                    prop_assert!(t.output >= 0.0 && t.output <= p.torque.output_limit);
                    prop_assert!(t.left_reduction >= 0.0 && t.right_reduction >= 0.0);
                    if !correction {
                        prop_assert_eq!(out.left.reference, out.left.base_reference);
                    }
                }
                Err(_) => prop_assert_eq!(d, before),
            }
        }
    }

    #[test]
    fn the_torque_controller_never_panics_and_stays_in_its_limits(samples in prop::collection::vec((sample(), sample()), 1..100)) {
        let dp = DriveParams::<f64>::platform();
        let p = dp.torque;
        let mut c = TorqueDiffController::new(p, dp.sample_time).unwrap();
        for (l, r) in samples {
            let before = c;
            match c.step(l, r) {
                Ok(o) => {
                    prop_assert!(o.output >= 0.0 && o.output <= p.output_limit);
                    prop_assert!(o.derivative.is_finite());
                    prop_assert!((o.left_reduction - p.k_high * o.output).abs() < 1e-9 * o.output.max(1.0)
                        || (o.left_reduction - p.k_low * o.output).abs() < 1e-9 * o.output.max(1.0));
                }
                Err(_) => prop_assert_eq!(c, before),
            }
        }
    }

    #[test]
    fn the_speed_loop_never_panics_and_stays_in_its_limits(samples in prop::collection::vec((sample(), sample(), sample()), 1..100)) {
        let p = SpeedParams { kp: 0.2, ki: 5.0, feedforward: 67.0, voltage_min: -12.0, voltage_max: 12.0 };
        let mut pi = SpeedController::new(p, 1e-3).unwrap();
        for (r, w, t) in samples {
            let before = pi;
            match pi.step(r, w, t) {
                Ok(o) => {
                    prop_assert!(o.voltage >= -12.0 && o.voltage <= 12.0);
                    prop_assert!(o.integral >= -12.0 && o.integral <= 12.0);
                }
                Err(_) => prop_assert_eq!(pi, before),
            }
        }
    }
}
