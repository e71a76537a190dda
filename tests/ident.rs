//! Commissioning in the simulator: the manoeuvre on perturbed robots with their wheels
//! lifted, read by the default sensors (16384 counts per revolution, 5 mA), meets the
//! identification's accuracy targets, and its motors feed the controller's settings.
#![cfg(feature = "sim")]

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use terrain_observer::ident::{IdentParams, Manoeuvre, identify};
use terrain_observer::sim::ground::slip_params;
use terrain_observer::sim::rig::{perturbed, record};
use terrain_observer::sim::{Driver, RobotParams, SensorParams};
use terrain_observer::{DriveParams, Geometry, MotorParams};

fn robot(seed: u64) -> RobotParams {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut r = RobotParams::platform();
    r.left_motor = perturbed(r.left_motor, &mut rng);
    r.right_motor = perturbed(r.right_motor, &mut rng);
    r
}

fn identified(seed: u64) -> [(MotorParams<f64>, MotorParams<f64>); 2] {
    let r = robot(seed);
    let man = Manoeuvre::platform();
    let sensors = SensorParams {
        seed,
        ..SensorParams::default()
    };
    let [l, rr] = record(&r, &man, sensors, &Driver::IDEAL, 1).unwrap();
    let p = IdentParams::new(man.sample_time);
    [
        (r.left_motor, identify(p, l).unwrap().motor),
        (r.right_motor, identify(p, rr).unwrap().motor),
    ]
}

#[test]
fn on_perturbed_robots_every_parameter_is_within_its_target() {
    for seed in 7000..7004 {
        for (truth, fit) in identified(seed) {
            let err = |a: f64, b: f64| (a / b - 1.0).abs();
            let checks = [
                ("R", err(fit.resistance, truth.resistance), 0.02),
                (
                    "Kv",
                    err(fit.back_emf_constant, truth.back_emf_constant),
                    0.02,
                ),
                ("Kt", err(fit.torque_constant, truth.torque_constant), 0.02),
                ("J", err(fit.inertia, truth.inertia), 0.05),
                ("B", err(fit.viscous_friction, truth.viscous_friction), 0.10),
                ("C", err(fit.coulomb_friction, truth.coulomb_friction), 0.10),
            ];
            for (name, e, target) in checks {
                assert!(e < target, "seed {seed} {name}: {:.2} %", 100.0 * e);
            }
        }
    }
}

#[test]
fn the_identified_motors_feed_the_controllers_settings_and_survive_json() {
    let [(_, left), (_, right)] = identified(7100);
    let p = DriveParams::new(Geometry::platform(), left, right, 1e-3).unwrap();
    let json = serde_json::to_string(&p).unwrap();
    let back: DriveParams<f64> = serde_json::from_str(&json).unwrap();
    // serde_json's default float parser may round the last bit
    for (a, b) in [(back.motors[0], left), (back.motors[1], right)] {
        approx::assert_relative_eq!(a.resistance, b.resistance, max_relative = 1e-15);
        approx::assert_relative_eq!(
            a.back_emf_constant,
            b.back_emf_constant,
            max_relative = 1e-15
        );
        approx::assert_relative_eq!(a.inertia, b.inertia, max_relative = 1e-15);
        approx::assert_relative_eq!(a.coulomb_friction, b.coulomb_friction, max_relative = 1e-15);
    }
    assert_eq!(back.observer, p.observer);
}

#[test]
fn a_noisier_encoder_costs_accuracy_but_is_still_fitted() {
    // 4096 counts per revolution and 20 mA: J, B and C within the targets still
    let r = robot(7200);
    let man = Manoeuvre::platform();
    let sensors = SensorParams {
        counts_per_rev: 4096,
        current_noise: 20e-3,
        seed: 7200,
        ..SensorParams::default()
    };
    let [l, _] = record(&r, &man, sensors, &Driver::IDEAL, 1).unwrap();
    let fit = identify(IdentParams::new(man.sample_time), l).unwrap();
    let t = r.left_motor;
    assert!((fit.motor.inertia / t.inertia - 1.0).abs() < 0.05);
    assert!((fit.motor.viscous_friction / t.viscous_friction - 1.0).abs() < 0.10);
    assert!((fit.motor.coulomb_friction / t.coulomb_friction - 1.0).abs() < 0.10);
    // and the standard errors say it is less certain than at 16384 counts and 5 mA
    let fine = SensorParams {
        seed: 7200,
        ..SensorParams::default()
    };
    let [lf, _] = record(&r, &man, fine, &Driver::IDEAL, 1).unwrap();
    let f = identify(IdentParams::new(man.sample_time), lf).unwrap();
    assert!(fit.std_error.inertia > f.std_error.inertia);
    assert!(fit.std_error.resistance > f.std_error.resistance);
}

#[cfg(feature = "count-allocations")]
#[test]
fn taking_in_a_log_and_fitting_it_never_allocates() {
    use terrain_observer::ident::MotorIdentifier;
    let r = robot(7300);
    let man = Manoeuvre::platform();
    let [l, _] = record(&r, &man, SensorParams::default(), &Driver::IDEAL, 1).unwrap();
    let mut id = MotorIdentifier::new(IdentParams::new(man.sample_time)).unwrap();
    let info = allocation_counter::measure(|| {
        for s in &l {
            id.push(*s).unwrap();
        }
        std::hint::black_box(id.fit().unwrap());
    });
    assert_eq!(info.count_total, 0, "{} bytes", info.bytes_total);
}

#[test]
fn the_robust_mode_with_the_identified_motors_holds_the_line_on_cement() {
    use terrain_observer::sim::{Ground, Scenario, Uniform};
    let seed = 7400;
    let [(_, left), (_, right)] = identified(seed);
    let plant = robot(seed);
    let sc = Scenario {
        robot: plant,
        controller: DriveParams::new(Geometry::platform(), left, right, 1e-3)
            .unwrap()
            .robust(slip_params()),
        ..Scenario::platform()
    };
    let m = sc.run(&Uniform(Ground::CEMENT), false).unwrap().metrics;
    println!(
        "max|y| {:.4} m, final {:.4} m",
        m.max_lateral_m, m.final_lateral_m
    );
    assert!(m.reached);
    assert!(m.max_lateral_m < 0.01, "{}", m.max_lateral_m);
}

#[test]
fn in_f32_the_fit_still_meets_the_targets() {
    let r = robot(7500);
    let man = Manoeuvre::platform();
    let [l, _] = record(&r, &man, SensorParams::default(), &Driver::IDEAL, 1).unwrap();
    let log = l.iter().map(|s| terrain_observer::ident::Sample::<f32> {
        voltage: s.voltage as f32,
        current: s.current as f32,
        speed: s.speed as f32,
        load: 0.0,
    });
    let fit = identify(IdentParams::<f32>::new(1e-3), log).unwrap().motor;
    let t = r.left_motor.map(|x| x as f32);
    let err = |a: f32, b: f32| (a / b - 1.0).abs();
    println!(
        "f32: R {:.3} %, Kv {:.3} %, J {:.3} %, B {:.3} %, C {:.3} %",
        100.0 * err(fit.resistance, t.resistance),
        100.0 * err(fit.back_emf_constant, t.back_emf_constant),
        100.0 * err(fit.inertia, t.inertia),
        100.0 * err(fit.viscous_friction, t.viscous_friction),
        100.0 * err(fit.coulomb_friction, t.coulomb_friction)
    );
    assert!(err(fit.resistance, t.resistance) < 0.02);
    assert!(err(fit.back_emf_constant, t.back_emf_constant) < 0.02);
    assert!(err(fit.inertia, t.inertia) < 0.05);
    assert!(err(fit.viscous_friction, t.viscous_friction) < 0.10);
    assert!(err(fit.coulomb_friction, t.coulomb_friction) < 0.10);
}
