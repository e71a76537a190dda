//! Property tests of the motor model over random valid parameters and sample times
//! (fixed seed: every run draws the same cases).

use approx::relative_eq;
use nalgebra::{Matrix4, Vector2};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use terrain_observer::{Discretisation, Error, Motor, MotorParams, Real};

fn config() -> Config {
    Config {
        cases: 256,
        rng_seed: RngSeed::Fixed(0x7e11a1),
        ..Config::default()
    }
}

/// Log-uniform around the platform motor: each parameter from ÷10 to ×10 (friction from ×0).
fn params() -> impl Strategy<Value = MotorParams<f64>> {
    let f = || -1.0..1.0_f64;
    (f(), f(), f(), f(), 0.0..1.0_f64, 0.0..1.0_f64, f()).prop_map(|(r, l, kv, kt, b, cf, j)| {
        let base = MotorParams::<f64>::platform_motor_1();
        MotorParams {
            resistance: base.resistance * 10f64.powf(r),
            inductance: base.inductance * 10f64.powf(l),
            back_emf_constant: base.back_emf_constant * 10f64.powf(kv),
            torque_constant: base.torque_constant * 10f64.powf(kt),
            viscous_friction: 1e-2 * b,
            coulomb_friction: 0.05 * cf,
            inertia: base.inertia * 10f64.powf(j),
        }
    })
}

fn sample_time() -> impl Strategy<Value = f64> {
    (-5.0..-2.0_f64).prop_map(|e| 10f64.powf(e))
}

fn method() -> impl Strategy<Value = Discretisation> {
    prop::sample::select(Discretisation::ALL.to_vec())
}

fn cast<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// One generic body for f32 and f64: the discrete DC gain of ZOH and Tustin equals the
/// closed-form continuous steady state, to a tolerance scaled by the type's epsilon.
fn dc_gain_is_preserved<T: Real>(
    p: MotorParams<f64>,
    ts: f64,
    tol: f64,
) -> Result<(), TestCaseError> {
    let p: MotorParams<T> = p.map(cast);
    let (v, tl) = (cast::<T>(12.0), cast::<T>(1e-3));
    let ss = p.steady_state(v, tl);
    for method in [Discretisation::ZeroOrderHold, Discretisation::Tustin] {
        let m = Motor::new(p, cast(ts), method).unwrap();
        let x = m.model().steady_state(&Vector2::new(v, tl)).unwrap();
        let scale = ss
            .current
            .abs()
            .max(ss.speed.abs() * p.back_emf_constant / p.resistance);
        prop_assert!(
            relative_eq!(
                x.x,
                ss.current,
                epsilon = scale * cast(tol),
                max_relative = cast(tol)
            ),
            "{method:?} current {:?} vs {:?}",
            x.x,
            ss.current
        );
        prop_assert!(
            relative_eq!(x.y, ss.speed, epsilon = cast(tol), max_relative = cast(tol)),
            "{method:?} speed {:?} vs {:?}",
            x.y,
            ss.speed
        );
    }
    Ok(())
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn zoh_matches_nalgebra_exp_of_the_augmented_matrix(p in params(), ts in sample_time()) {
        let sys = p.continuous();
        let d = sys.discretise(ts, Discretisation::ZeroOrderHold).unwrap();
        let mut aug = Matrix4::<f64>::zeros();
        aug.fixed_view_mut::<2, 2>(0, 0).copy_from(&sys.a);
        aug.fixed_view_mut::<2, 2>(0, 2).copy_from(&sys.b);
        let e = (aug * ts).exp();
        let (ad, bd) = (e.fixed_view::<2, 2>(0, 0).into_owned(), e.fixed_view::<2, 2>(0, 2).into_owned());
        prop_assert!(relative_eq!(d.a, ad, epsilon = 1e-13, max_relative = 1e-10), "{} vs {}", d.a, ad);
        prop_assert!(relative_eq!(d.b, bd, epsilon = 1e-13 * bd.abs().max(), max_relative = 1e-10), "{} vs {}", d.b, bd);
    }

    #[test]
    fn dc_gain_is_preserved_in_f64(p in params(), ts in sample_time()) {
        dc_gain_is_preserved::<f64>(p, ts, 1e-9)?;
    }

    #[test]
    fn dc_gain_is_preserved_in_f32(p in params(), ts in sample_time()) {
        dc_gain_is_preserved::<f32>(p, ts, 2e-2)?;
    }

    /// f32 agrees with f64: the discrete matrices to 1e-4 relative to their largest entry,
    /// and 200 samples of a 12 V step to 1e-3 relative to the steady state.
    #[test]
    fn f32_agrees_with_f64(p in params(), ts in sample_time(), method in method()) {
        let m64 = Motor::new(p, ts, method);
        prop_assume!(m64.is_ok());
        let mut m64 = m64.unwrap();
        let mut m32 = Motor::new(p.map(|x| x as f32), ts as f32, method).unwrap();
        let (a64, a32) = (m64.model().a, m64.model().a.map(|x| x as f32) - m32.model().a);
        prop_assert!(a32.abs().max() <= 1e-4 * a64.abs().max() as f32);
        let ss = p.steady_state(12.0, 0.0);
        for _ in 0..200 {
            let s64 = m64.step(12.0, 0.0).unwrap();
            let s32 = m32.step(12.0, 0.0).unwrap();
            prop_assert!(((s64.speed - f64::from(s32.speed)) / ss.speed).abs() < 1e-3);
            prop_assert!(((s64.current - f64::from(s32.current)) / ss.current.abs().max(1e-3)).abs() < 1e-3
                || (s64.current - f64::from(s32.current)).abs() < 1e-4);
        }
    }

    /// Any one bad field (zero, negative, NaN, ±inf) gives the error that names it, never a panic.
    #[test]
    fn invalid_parameters_are_named(p in params(), field in 0usize..7, bad in prop::sample::select(vec![0.0, -1.0, f64::NAN, f64::INFINITY, f64::NEG_INFINITY]), ts in sample_time()) {
        let names = ["resistance", "inductance", "back_emf_constant", "torque_constant", "viscous_friction", "coulomb_friction", "inertia"];
        let mut q = p;
        let slot = match field {
            0 => &mut q.resistance, 1 => &mut q.inductance, 2 => &mut q.back_emf_constant,
            3 => &mut q.torque_constant, 4 => &mut q.viscous_friction, 5 => &mut q.coulomb_friction,
            _ => &mut q.inertia,
        };
        *slot = bad;
        let friction = field == 4 || field == 5;
        let name = names[field];
        let expected = if !bad.is_finite() {
            Some(Error::NonFinite { name })
        } else if bad < 0.0 && friction {
            Some(Error::Negative { name })
        } else if bad <= 0.0 && !friction {
            Some(Error::NonPositive { name })
        } else {
            None // zero friction is valid
        };
        prop_assert_eq!(q.validate().err(), expected);
        let built = Motor::new(q, ts, Discretisation::Tustin);
        prop_assert_eq!(built.err(), expected);
    }

    /// Bad sample times are named; bad inputs to `step` never panic and never change the state.
    #[test]
    fn bad_sample_times_and_inputs_never_panic(p in params(), ts in prop::num::f64::ANY, v in prop::num::f64::ANY, tl in prop::num::f64::ANY) {
        match Motor::new(p, ts, Discretisation::ZeroOrderHold) {
            Err(e) => {
                let named = matches!(e, Error::NonFinite { name: "sample_time" | "Ad" | "Bd" } | Error::NonPositive { name: "sample_time" });
                prop_assert!(named, "{:?}", e);
            }
            Ok(mut m) => {
                let before = m.state();
                match m.step(v, tl) {
                    Ok(s) => prop_assert!(s.current.is_finite() && s.speed.is_finite()),
                    Err(_) => prop_assert_eq!(m.state(), before),
                }
            }
        }
    }
}
