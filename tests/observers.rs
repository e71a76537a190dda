//! The observers against scipy-made golden data, hand-computed recurrences, the documented
//! mismatch formulas, and a seeded noise model.

use approx::assert_relative_eq;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use serde_json::Value;
use terrain_observer::{
    Discretisation, DisturbanceObserver, Friction, Motor, MotorParams, ObserverParams, Real,
    RollingTorqueObserver, Surface, TerrainEstimator, TerrainParams, Wheel, smooth_sign,
};

const G: f64 = 500.0;
const TS: f64 = 1e-4;

fn motor1() -> MotorParams<f64> {
    MotorParams::paper_motor_1()
}

fn obs(method: Discretisation) -> ObserverParams<f64> {
    ObserverParams::from_motor(&motor1(), G, method)
}

/// κ of the `observer::disturbance` module docs: the discrete filter's gain on J_n·G·ω's ramp.
fn kappa(method: Discretisation) -> f64 {
    let x = G * TS;
    match method {
        Discretisation::ZeroOrderHold => (-x).exp() * x / (1.0 - (-x).exp()),
        Discretisation::ForwardEuler => 1.0 - x,
        Discretisation::Tustin | Discretisation::BackwardEuler => 1.0,
    }
}

#[test]
fn dob_and_rtob_match_the_golden_data_along_the_motor_trajectory() {
    let g: Value = serde_json::from_str(include_str!("data/cont2discrete.json")).unwrap();
    let ks: Vec<u64> = g["observers"]["k"]
        .as_array()
        .unwrap()
        .iter()
        .map(|k| k.as_u64().unwrap())
        .collect();
    for (name, p) in [
        ("paper_motor_1", MotorParams::paper_motor_1()),
        ("paper_motor_2", MotorParams::paper_motor_2()),
    ] {
        let op = ObserverParams::from_motor(&p, G, Discretisation::ZeroOrderHold);
        let mut dob = DisturbanceObserver::new(op, TS).unwrap();
        let mut rtob =
            RollingTorqueObserver::new(op, Friction::viscous(p.viscous_friction), TS).unwrap();
        let mut m = Motor::new(p, TS, Discretisation::ZeroOrderHold).unwrap();
        let rows = &g["observers"][name];
        let mut j = 0;
        for k in 0..=*ks.last().unwrap() {
            let s = m.state();
            let d = dob.step(s.current, s.speed).unwrap();
            let r = rtob.step(s.current, s.speed).unwrap();
            if k == ks[j] {
                let f = |key: &str| rows[key][j].as_f64().unwrap();
                assert_relative_eq!(
                    s.speed,
                    rows["x"][j][1].as_f64().unwrap(),
                    epsilon = 1e-15,
                    max_relative = 1e-11
                );
                assert_relative_eq!(d.torque, f("T_dob"), epsilon = 1e-15, max_relative = 1e-10);
                assert_relative_eq!(r.torque, f("T_rtob"), epsilon = 1e-15, max_relative = 1e-10);
                j += 1;
            }
            m.step(12.0, 0.05).unwrap();
        }
        // steady state: the DOB sees T_load + B ω, the RTOB the load alone
        assert_relative_eq!(rtob.estimate(m.state().speed), 0.05, max_relative = 1e-9);
    }
}

#[test]
fn the_dob_output_is_the_hand_computed_recurrence_to_the_last_bit() {
    for method in Discretisation::ALL {
        let mut dob = DisturbanceObserver::new(obs(method), TS).unwrap();
        let (a, b0, b1) = dob.filter().coefficients();
        let (kt, jg) = (motor1().torque_constant, motor1().inertia * G);
        let (mut y, mut up) = (0.0, 0.0);
        for (i, w) in [(0.5, 1.0), (0.7, 1.2), (-0.3, 0.9), (1.1, -2.0), (0.0, 0.0)] {
            let u = kt * i + jg * w;
            // with the `fma` feature a·y is fused into the sum (one rounding fewer)
            #[cfg(not(feature = "fma"))]
            {
                y = a * y + (b0 * u + b1 * up);
            }
            #[cfg(feature = "fma")]
            {
                y = f64::mul_add(a, y, b0 * u + b1 * up);
            }
            up = u;
            let out = dob.step(i, w).unwrap();
            assert_eq!(out.torque, y - jg * w, "{method:?}");
            assert_eq!(out.filter_input, u);
            assert_eq!(out.filtered, y);
        }
    }
}

/// One generic body for f32 and f64: a constant load on a motor turning at constant speed is
/// estimated within 1 % after 5/G seconds, and stays within 1 % for 50/G more.
fn constant_load_is_reached_within_one_percent<T: Real>() {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    for method in Discretisation::ALL {
        let p = obs(method);
        let p = ObserverParams {
            torque_constant: c(p.torque_constant),
            inertia: c(p.inertia),
            cutoff: c(p.cutoff),
            method,
        };
        let mut dob = DisturbanceObserver::new(p, c(TS)).unwrap();
        let (load, w) = (c(0.03), c(20.0));
        dob.set_estimate(T::zero(), w).unwrap();
        let i = load / p.torque_constant;
        let settle = (5.0 / (G * TS)).round() as usize;
        for k in 0..settle * 11 {
            let t = dob.step(i, w).unwrap().torque;
            if k + 1 >= settle {
                assert!(
                    ((t - load) / load).abs() < c(0.01),
                    "{method:?} at k = {k}: {t:?}"
                );
            }
        }
    }
}

#[test]
fn constant_load_is_reached_within_one_percent_in_f64() {
    constant_load_is_reached_within_one_percent::<f64>();
}

#[test]
fn constant_load_is_reached_within_one_percent_in_f32() {
    constant_load_is_reached_within_one_percent::<f32>();
}

/// A synthetic constant-acceleration trajectory for the mismatch and ramp tests: speed
/// ω[k] = ω0 + α k Ts, plant current i = (T_load + B ω + C sgn ω + J α) / Kt.
fn ramp(p: &MotorParams<f64>, load: f64, alpha: f64, k: usize, eps: f64) -> (f64, f64) {
    let w = -10.0 + alpha * k as f64 * TS;
    let i = (load
        + p.viscous_friction * w
        + p.coulomb_friction * smooth_sign(w, eps)
        + p.inertia * alpha)
        / p.torque_constant;
    (i, w)
}

#[test]
fn the_rolling_torque_observer_removes_viscous_friction_exactly_on_a_ramp() {
    let plant = MotorParams {
        coulomb_friction: 0.0,
        ..MotorParams::platform_motor_1()
    };
    for method in [Discretisation::Tustin, Discretisation::BackwardEuler] {
        let mut rtob = RollingTorqueObserver::new(
            ObserverParams::from_motor(&plant, G, method),
            Friction::viscous(plant.viscous_friction),
            TS,
        )
        .unwrap();
        let (load, alpha) = (0.02, 200.0);
        rtob.set_estimate(load, ramp(&plant, load, alpha, 0, 0.0).1)
            .unwrap();
        let mut worst: f64 = 0.0;
        for k in 0..2000 {
            let (i, w) = ramp(&plant, load, alpha, k, 0.0);
            let t = rtob.step(i, w).unwrap().torque;
            if k >= 400 {
                // after the start-up transient of the acceleration step (20/G)
                worst = worst.max((t - load).abs());
            }
        }
        // κ = 1: only rounding remains although B·ω grows by B·α·0.2 s = 1.5e-2 N·m; removing
        // B·ω after the filter instead would leave B·α/G = 1.5e-4 N·m
        assert!(worst < 1e-10, "{method:?}: {worst:e}");
        let mut dob =
            DisturbanceObserver::new(ObserverParams::from_motor(&plant, G, method), TS).unwrap();
        dob.set_estimate(load, ramp(&plant, load, alpha, 0, 0.0).1)
            .unwrap();
        let mut after = 0.0;
        for k in 0..2000 {
            let (i, w) = ramp(&plant, load, alpha, k, 0.0);
            after = dob.step(i, w).unwrap().torque - plant.viscous_friction * w - load;
        }
        assert_relative_eq!(
            after,
            -plant.viscous_friction * alpha / G,
            max_relative = 1e-6
        );
    }
}

#[test]
fn the_coulomb_option_removes_the_sign_step_at_zero_speed() {
    let plant = MotorParams::platform_motor_1();
    let eps = 0.5;
    let op = ObserverParams::from_motor(&plant, G, Discretisation::Tustin);
    let mut with = RollingTorqueObserver::new(op, plant.friction(eps), TS).unwrap();
    let mut without =
        RollingTorqueObserver::new(op, Friction::viscous(plant.viscous_friction), TS).unwrap();
    let (load, alpha) = (0.01, 100.0); // from −10 rad/s through zero to +10 rad/s in 0.2 s
    let (mut e_with, mut lo, mut hi) = (0.0_f64, f64::MAX, f64::MIN);
    for k in 0..2000 {
        let (i, w) = ramp(&plant, load, alpha, k, eps);
        let tw = with.step(i, w).unwrap().torque;
        let tn = without.step(i, w).unwrap().torque;
        if k >= 400 {
            e_with = e_with.max((tw - load).abs());
            lo = lo.min(tn - load);
            hi = hi.max(tn - load);
        }
    }
    assert!(
        e_with < 1e-3 * plant.coulomb_friction,
        "with Coulomb: {e_with:e}"
    );
    // without: the estimate swings from about −C to +C around the load (−0.92 C at −6 rad/s,
    // +0.95 C at +10 rad/s with ε = 0.5 rad/s)
    assert_relative_eq!(hi - lo, 2.0 * plant.coulomb_friction, max_relative = 0.1);
}

#[test]
fn nominal_mismatch_gives_the_documented_errors() {
    let plant = MotorParams {
        viscous_friction: 0.0,
        coulomb_friction: 0.0,
        ..MotorParams::platform_motor_1()
    };
    let (load, alpha) = (0.03, 300.0);
    for method in Discretisation::ALL {
        for (kt_f, j_f) in [(1.2, 1.0), (0.8, 1.0), (1.0, 1.2), (1.0, 0.8), (1.2, 0.8)] {
            let mut p = ObserverParams::from_motor(&plant, G, method);
            p.torque_constant *= kt_f;
            p.inertia *= j_f;
            let mut dob = DisturbanceObserver::new(p, TS).unwrap();
            // constant speed: T̂ → (Kt_n/Kt) T
            let i = load / plant.torque_constant;
            let mut t = 0.0;
            for _ in 0..2000 {
                t = dob.step(i, 5.0).unwrap().torque;
            }
            assert_relative_eq!(t, kt_f * load, max_relative = 1e-9);
            // transient after a load step from 0: T̂[k] = (Kt_n/Kt)·T·(filter step response)
            dob.reset();
            dob.set_estimate(0.0, 5.0).unwrap();
            let mut filter = terrain_observer::LowPass::new(G, TS, method).unwrap();
            for _ in 0..50 {
                let t = dob.step(i, 5.0).unwrap().torque;
                assert_relative_eq!(
                    t,
                    kt_f * load * filter.step(1.0).unwrap(),
                    epsilon = 1e-15,
                    max_relative = 1e-9
                );
            }
            // constant acceleration: T̂ → (Kt_n/Kt)(T + J α) − κ J_n α
            for k in 0..4000 {
                let (i, w) = ramp(&plant, load, alpha, k, 0.0);
                t = dob.step(i, w).unwrap().torque;
            }
            let expected =
                kt_f * (load + plant.inertia * alpha) - kappa(method) * p.inertia * alpha;
            assert_relative_eq!(t, expected, max_relative = 1e-8);
        }
    }
}

/// Encoder-quantised speed and noisy current: the estimate's noise falls as G falls.
#[test]
fn estimate_noise_falls_with_the_cutoff() {
    let ts = 1e-3;
    let counts_per_rad = 4096.0 / (2.0 * core::f64::consts::PI);
    let plant = MotorParams::<f64>::platform_motor_1();
    let mut last = f64::MAX;
    for g in [800.0, 400.0, 200.0, 100.0, 50.0] {
        let mut rng = ChaCha8Rng::seed_from_u64(42);
        let noise = Normal::new(0.0, 5e-3).unwrap();
        let p = ObserverParams::from_motor(&plant, g, Discretisation::Tustin);
        let mut dob = DisturbanceObserver::new(p, ts).unwrap();
        let (w_true, i_true) = (40.0, 0.2);
        let mut angle = rng.random::<f64>();
        let mut prev_count = (angle * counts_per_rad).floor();
        let mut sum = 0.0;
        let mut sum2 = 0.0;
        let n = 20_000;
        for k in 0..n + 2000 {
            angle += w_true * ts;
            let count = (angle * counts_per_rad).floor();
            let w = (count - prev_count) / counts_per_rad / ts;
            prev_count = count;
            let i = i_true + noise.sample(&mut rng);
            let t = dob.step(i, w).unwrap().torque;
            if k >= 2000 {
                sum += t;
                sum2 += t * t;
            }
        }
        let std = (sum2 / n as f64 - (sum / n as f64).powi(2)).sqrt();
        assert!(std < last, "G = {g}: std {std:e} not below {last:e}");
        last = std;
    }
}

/// A load that switches from cement-like (f = 0.015) to sand-like (f = 0.25) flips the class
/// once, within the observer's settling (5/G) plus the dwell time.
#[test]
fn a_switch_from_cement_to_sand_flips_the_class_once_in_time() {
    let ts = 1e-3;
    let plant = MotorParams::<f64>::platform_motor_1();
    let wheel = Wheel {
        radius: 0.05,
        gear_ratio: 10.0,
        normal_load: 14.7,
    };
    let tp = TerrainParams {
        firm_below: 0.06,
        loose_above: 0.12,
        min_dwell: 0.1,
        min_speed: 5.0,
    };
    let g = 100.0;
    let mut rtob = RollingTorqueObserver::new(
        ObserverParams::from_motor(&plant, g, Discretisation::Tustin),
        plant.friction(0.5),
        ts,
    )
    .unwrap();
    let mut est = TerrainEstimator::new(tp, &wheel, ts).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let noise = Normal::new(0.0, 2e-3).unwrap();
    let w = 60.0;
    let to_torque = |f: f64| f * wheel.normal_load * wheel.radius / wheel.gear_ratio;
    let mut flips = Vec::new();
    let switch_at = 2000;
    for k in 0..5000 {
        let f = if k < switch_at { 0.015 } else { 0.25 };
        let i = (to_torque(f) + plant.friction(0.5).torque(w)) / plant.torque_constant
            + noise.sample(&mut rng);
        let t = rtob.step(i, w).unwrap().torque;
        let out = est.step(t, w).unwrap();
        if out.changed {
            flips.push((k, out.surface));
        }
    }
    assert_eq!(flips.len(), 2, "{flips:?}");
    assert_eq!(flips[0].1, Surface::Firm);
    assert_eq!(flips[1].1, Surface::Loose);
    let delay = (flips[1].0 - switch_at) as f64 * ts;
    assert!(delay <= 5.0 / g + tp.min_dwell, "delay {delay} s");
    assert!(delay >= tp.min_dwell, "delay {delay} s");
}
