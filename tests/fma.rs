//! The `fma` feature against the unfused arithmetic: each step's result differs from the
//! unfused formula only by its rounding (the fused form rounds a·x + c once), and over a long
//! run the two trajectories stay within 500 ε of each other (measured: motor 75 ε in f64,
//! 180 ε in f32, relative to max(|x|, 10⁻³); observer under 5 ε). Without the feature
//! the crate's steps are the unfused formulas to the last bit.

use terrain_observer::{
    Discretisation, DisturbanceObserver, Motor, MotorParams, ObserverParams, Real,
};

const STEPS: usize = 10_000;

/// The motor's unfused step, in the order `Motor::step` uses without the feature.
fn unfused_motor<T: Real>(ad: [T; 4], bd: [T; 4], x: [T; 2], v: T, t: T) -> [T; 2] {
    [
        (ad[0] * x[0] + ad[1] * x[1]) + (bd[0] * v + bd[1] * t),
        (ad[2] * x[0] + ad[3] * x[1]) + (bd[2] * v + bd[3] * t),
    ]
}

/// Largest relative difference between the crate's motor run and the unfused run of the
/// same inputs, each step taken from the crate's own previous state (the per-step rounding),
/// and between the two free-running trajectories (the accumulated difference).
fn motor_differences<T: Real>() -> (T, T) {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    let p: MotorParams<T> = MotorParams::<f64>::paper_motor_1().map(nalgebra::convert);
    let mut m = Motor::new(p, c(1e-4), Discretisation::ZeroOrderHold).unwrap();
    let d = *m.model();
    let ad = [d.a.m11, d.a.m12, d.a.m21, d.a.m22];
    let bd = [d.b.m11, d.b.m12, d.b.m21, d.b.m22];
    let (mut step_max, mut run_max) = (T::zero(), T::zero());
    let mut free = [T::zero(); 2];
    for k in 0..STEPS {
        let v = c(12.0 * ((k as f64) * 1e-3).sin());
        let t = c(0.01);
        let before = m.state();
        let s = m.step(v, t).unwrap();
        let one = unfused_motor(ad, bd, [before.current, before.speed], v, t);
        free = unfused_motor(ad, bd, free, v, t);
        let rel = |a: T, b: T| -> T { (a - b).abs() / b.abs().max(c(1e-3)) };
        step_max = step_max
            .max(rel(s.current, one[0]))
            .max(rel(s.speed, one[1]));
        run_max = run_max
            .max(rel(s.current, free[0]))
            .max(rel(s.speed, free[1]));
    }
    (step_max, run_max)
}

/// The same for the disturbance observer (zero-order hold).
fn dob_differences<T: Real>() -> (T, T) {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    let motor = MotorParams::<f64>::paper_motor_1();
    let p: ObserverParams<T> = ObserverParams::from_motor(
        &motor.map(nalgebra::convert),
        c(500.0),
        Discretisation::ZeroOrderHold,
    );
    let mut dob = DisturbanceObserver::new(p, c(1e-4)).unwrap();
    let (a, b0, _) = dob.filter().coefficients();
    let (kt, jg) = (p.torque_constant, p.inertia * p.cutoff);
    let (mut step_max, mut run_max) = (T::zero(), T::zero());
    let mut y_free = T::zero();
    for k in 0..STEPS {
        let (i, w) = (
            c(0.5 + ((k as f64) * 1e-2).sin()),
            c(20.0 + ((k as f64) * 3e-3).cos()),
        );
        let y_before = dob.state().output;
        let out = dob.step(i, w).unwrap();
        let u = kt * i + jg * w;
        let one = b0 * u - (-a) * y_before;
        y_free = b0 * u - (-a) * y_free;
        let rel = |a: T, b: T| -> T { (a - b).abs() / b.abs().max(c(1e-3)) };
        step_max = step_max.max(rel(out.filtered, one));
        run_max = run_max.max(rel(out.filtered, y_free));
    }
    (step_max, run_max)
}

fn check<T: Real>() {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    let eps = T::default_epsilon();
    let (ms, mr) = motor_differences::<T>();
    let (ds, dr) = dob_differences::<T>();
    eprintln!(
        "fused vs unfused, relative: motor step {ms:?} run {mr:?}; dob step {ds:?} run {dr:?} (eps {eps:?})"
    );
    if cfg!(feature = "fma") {
        // one step: a few roundings of the unfused form at most (each ≤ eps/2 of its term)
        assert!(
            ms <= c(8.0) * eps && ds <= c(4.0) * eps,
            "per step: motor {ms:?}, dob {ds:?}"
        );
        // a long run: the stable recurrences forget old roundings, so the gap stays bounded
        assert!(
            mr <= c(500.0) * eps && dr <= c(500.0) * eps,
            "run: motor {mr:?}, dob {dr:?}"
        );
        // and the feature is really in use: somewhere the fused result differs
        assert!(
            ms > T::zero() && ds > T::zero(),
            "the fused steps never differed: motor {ms:?}, dob {ds:?}"
        );
    } else {
        assert_eq!(
            (ms, mr, ds, dr),
            (T::zero(), T::zero(), T::zero(), T::zero())
        );
    }
}

#[test]
fn fused_and_unfused_steps_differ_only_by_their_rounding_in_f64() {
    check::<f64>();
}

#[test]
fn fused_and_unfused_steps_differ_only_by_their_rounding_in_f32() {
    check::<f32>();
}
