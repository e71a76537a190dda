//! Property tests of the observers and the terrain estimator: arbitrary samples never panic,
//! a refused sample never changes the state, accepted outputs are finite, f32 follows f64.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use terrain_observer::{
    Discretisation, DisturbanceObserver, MotorParams, ObserverParams, RollingTorqueObserver,
    TerrainEstimator, TerrainParams, Wheel, WheelPair,
};

fn config() -> Config {
    Config {
        cases: 512,
        rng_seed: RngSeed::Fixed(0x0b5e),
        ..Config::default()
    }
}

fn method() -> impl Strategy<Value = Discretisation> {
    prop::sample::select(Discretisation::ALL.to_vec())
}

/// Anything f64 can hold: NaN, ±inf, subnormals, huge, tiny.
fn any_f64() -> impl Strategy<Value = f64> {
    prop::num::f64::ANY
}

fn rtob(method: Discretisation, g: f64) -> RollingTorqueObserver<f64> {
    let m = MotorParams::platform_motor_1();
    RollingTorqueObserver::new(
        ObserverParams::from_motor(&m, g, method),
        m.friction(0.5),
        1e-3,
    )
    .unwrap()
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn arbitrary_samples_never_panic_or_corrupt(method in method(), g in 1.0..1500.0_f64, samples in prop::collection::vec((any_f64(), any_f64()), 1..64)) {
        let mut r = rtob(method, g);
        let mut d = DisturbanceObserver::new(ObserverParams::from_motor(&MotorParams::platform_motor_1(), g, method), 1e-3).unwrap();
        for (i, w) in samples {
            let (rb, db) = (r, d);
            match r.step(i, w) {
                Ok(o) => prop_assert!(o.torque.is_finite() && o.filtered.is_finite()),
                Err(_) => prop_assert_eq!(r, rb),
            }
            match d.step(i, w) {
                Ok(o) => prop_assert!(o.torque.is_finite()),
                Err(_) => prop_assert_eq!(d, db),
            }
        }
        // after any history, a good sample is accepted
        prop_assert!(d.step(0.1, 1.0).is_ok());
    }

    #[test]
    fn bounded_finite_samples_are_always_accepted(method in method(), samples in prop::collection::vec((-1e6..1e6_f64, -1e6..1e6_f64), 1..200)) {
        let mut r = rtob(method, 300.0);
        for (i, w) in samples {
            let o = r.step(i, w);
            prop_assert!(o.is_ok(), "{:?}", o);
        }
    }

    /// f32 follows f64 on bounded inputs: within 1e-4 N·m + 1e-4 relative of the f64 estimate
    /// (observed worst: about 1e-6 N·m for these magnitudes).
    #[test]
    fn f32_agrees_with_f64(method in method(), g in 10.0..900.0_f64, samples in prop::collection::vec((-2.0..2.0_f64, -100.0..100.0_f64), 1..300)) {
        let m = MotorParams::<f64>::platform_motor_1();
        let p64 = ObserverParams::from_motor(&m, g, method);
        let m32 = m.map(|x| x as f32);
        let p32 = ObserverParams::from_motor(&m32, g as f32, method);
        let mut r64 = RollingTorqueObserver::new(p64, m.friction(0.5), 1e-3).unwrap();
        let mut r32 = RollingTorqueObserver::new(p32, m32.friction(0.5), 1e-3).unwrap();
        for (i, w) in samples {
            let a = r64.step(i, w).unwrap().torque;
            let b = f64::from(r32.step(i as f32, w as f32).unwrap().torque);
            prop_assert!((a - b).abs() <= 1e-4 + 1e-4 * a.abs(), "{} vs {}", a, b);
        }
    }

    #[test]
    fn terrain_and_pair_never_panic(samples in prop::collection::vec((any_f64(), any_f64(), any_f64()), 1..64)) {
        let wheel = Wheel { radius: 0.05, gear_ratio: 10.0, normal_load: 14.7 };
        let p = TerrainParams { firm_below: 0.06, loose_above: 0.12, min_dwell: 0.05, min_speed: 5.0 };
        let mut est = TerrainEstimator::new(p, &wheel, 1e-3).unwrap();
        let pair = WheelPair::new(0.005).unwrap();
        for (t, w, t2) in samples {
            let before = est;
            match est.step(t, w) {
                Ok(o) => prop_assert!(!o.coefficient.is_nan()),
                Err(_) => prop_assert_eq!(est, before),
            }
            let c = pair.compare(t, t2);
            if t.is_finite() && t2.is_finite() && (t - t2).is_finite() {
                prop_assert_eq!(c.difference, t - t2);
                prop_assert_eq!(c.slip_suspected, (t - t2).abs() > 0.005);
                prop_assert_eq!(c.heavier.is_none(), t == t2);
            } else if t.is_nan() || t2.is_nan() {
                // no verdict from a non-number
                prop_assert!(!c.slip_suspected && c.heavier.is_none());
            }
        }
    }

    #[test]
    fn invalid_observer_parameters_are_refused_not_panicking(kt in any_f64(), j in any_f64(), g in any_f64(), ts in any_f64(), method in method()) {
        let p = ObserverParams { torque_constant: kt, inertia: j, cutoff: g, method };
        let ok = kt.is_finite() && kt > 0.0 && j.is_finite() && j > 0.0 && g.is_finite() && g > 0.0 && ts.is_finite() && ts > 0.0;
        let built = DisturbanceObserver::new(p, ts);
        if !ok {
            prop_assert!(built.is_err());
        }
    }
}
