//! The skid-steer plant checked against the two-wheel robot, symmetry, the physics of a
//! skid turn, a patch under one wheel, and its integrator's stability and convergence.
#![cfg(feature = "sim")]

use terrain_observer::MotorParams;
use terrain_observer::sim::{
    Ground, Patches, Region, Robot, RobotParams, SkidContact, SkidSteer, SkidSteerParams,
    SoilParams, TerrainMap, Uniform,
};

/// The two-wheel platform with every wheel driven (no caster) as a one-axle skid steer.
fn one_axle(p: &RobotParams) -> SkidSteerParams<1> {
    SkidSteerParams {
        mass: p.mass,
        yaw_inertia: p.yaw_inertia,
        half_track: p.half_track,
        wheel_radius: p.wheel_radius,
        gear_ratio: p.gear_ratio,
        wheels: p.wheels,
        axle_x: [0.0],
        motors: [[p.left_motor, p.right_motor]],
        lateral_friction: 0.5,
        lateral_epsilon: 0.01,
        coulomb_epsilon: p.coulomb_epsilon,
        slip_epsilon: p.slip_epsilon,
    }
}

/// `steps` sub-steps at constant voltages; the last contacts.
fn drive<const N: usize, M: TerrainMap>(
    robot: &mut SkidSteer<N>,
    voltages: [[f64; 2]; N],
    map: &M,
    steps: usize,
) -> [[SkidContact; 2]; N] {
    let mut c = robot.contacts(map);
    for _ in 0..steps {
        c = robot.step(&voltages, map).unwrap();
    }
    c
}

#[test]
fn one_axle_driving_straight_follows_the_two_wheel_robot() {
    let rp = RobotParams {
        driven_weight_fraction: 1.0,
        ..RobotParams::platform()
    };
    let map = Uniform(Ground::CEMENT);
    let mut robot = Robot::new(rp, 1e-3).unwrap();
    let mut skid = SkidSteer::new(one_axle(&rp), 1e-3).unwrap();
    let (mut dv, mut dpos, mut dpsi, mut dw): (f64, f64, f64, f64) = (0.0, 0.0, 0.0, 0.0);
    let mut vy_max: f64 = 0.0;
    for _ in 0..3000 {
        robot.step(6.0, 6.0, &map).unwrap();
        skid.step(&[[6.0, 6.0]], &map).unwrap();
        let (a, b) = (robot.state(), skid.state());
        dv = dv.max((a.speed - b.speed).abs());
        dpos = dpos.max((a.x - b.x).hypot(a.y - b.y));
        dpsi = dpsi.max((a.heading - b.heading).abs());
        dw = dw
            .max((a.left.speed - b.motors[0][0].speed).abs())
            .max((a.right.speed - b.motors[0][1].speed).abs());
        vy_max = vy_max.max(b.lateral_speed.abs());
    }
    let (a, b) = (robot.state(), skid.state());
    println!(
        "one axle vs Robot over 3 s at 6 V: max |Δv| {dv:.2e} m/s, |Δpos| {dpos:.2e} m, \
         |Δψ| {dpsi:.2e} rad, |Δω| {dw:.2e} rad/s, max |v_y| {vy_max:.2e} m/s; \
         Robot x {:.4} y {:.4e} ψ {:.4e}",
        a.x, a.y, a.heading
    );
    assert!(a.x > 0.4 && b.x > 0.4);
    // the two motors differ, so both robots turn a little; the skid steer's body then slides
    // sideways (v_y ≈ 1e-5 m/s, the scrub that gives the centripetal force), which the
    // two-wheel robot cannot: its path differs by that sliding, its speeds hardly at all
    assert!(dv < 1e-7, "{dv:e}");
    assert!(dw < 1e-4, "{dw:e}");
    assert!(dpsi < 1e-7, "{dpsi:e}");
    assert!(dpos < 1e-4, "{dpos:e}");
}

#[test]
fn one_axle_with_equal_motors_is_the_two_wheel_robot_to_rounding() {
    let m1 = MotorParams::<f64>::platform_motor_1();
    let rp = RobotParams {
        driven_weight_fraction: 1.0,
        left_motor: m1,
        right_motor: m1,
        ..RobotParams::platform()
    };
    let map = Uniform(Ground::CEMENT);
    let mut robot = Robot::new(rp, 1e-3).unwrap();
    let mut skid = SkidSteer::new(one_axle(&rp), 1e-3).unwrap();
    let mut worst: f64 = 0.0;
    for i in 0..3000 {
        let v = if i < 1500 { 12.0 } else { 5.0 };
        robot.step(v, v, &map).unwrap();
        skid.step(&[[v, v]], &map).unwrap();
        let (a, b) = (robot.state(), skid.state());
        worst = worst
            .max((a.speed - b.speed).abs())
            .max((a.x - b.x).abs())
            .max((a.left.speed - b.motors[0][0].speed).abs() * 5e-3);
        assert_eq!(
            (a.y, a.heading, b.y, b.heading, b.lateral_speed),
            (0.0, 0.0, 0.0, 0.0, 0.0)
        );
    }
    println!("one axle, equal motors: worst difference {worst:.2e} (m/s, m)");
    assert!(worst < 1e-12, "{worst:e}");
}

#[test]
fn four_equal_wheels_on_uniform_cement_drive_straight() {
    let m1 = MotorParams::<f64>::platform_motor_1();
    let p = SkidSteerParams::<2> {
        motors: [[m1; 2]; 2],
        ..SkidSteerParams::platform(0.2)
    };
    let mut robot = SkidSteer::new(p, 1e-3).unwrap();
    drive(&mut robot, [[8.0; 2]; 2], &Uniform(Ground::CEMENT), 3000);
    let s = robot.state();
    println!(
        "four equal wheels, 3 s at 8 V: x {:.4} m, y {:e} m, ψ {:e} rad",
        s.x, s.y, s.heading
    );
    assert!(s.x > 0.5, "{}", s.x);
    assert!(s.y.abs() < 1e-9, "{:e}", s.y);
    assert!(s.heading.abs() < 1e-9, "{:e}", s.heading);
}

#[test]
fn a_skid_turn_is_slower_than_the_rim_speeds_say_and_the_scrub_resists_it() {
    let m1 = MotorParams::<f64>::platform_motor_1();
    let p = SkidSteerParams::<2> {
        motors: [[m1; 2]; 2],
        ..SkidSteerParams::platform(0.2)
    };
    let mut robot = SkidSteer::new(p, 1e-3).unwrap();
    let c = drive(&mut robot, [[4.0, 8.0]; 2], &Uniform(Ground::CEMENT), 2000);
    let s = robot.state();
    let rn = p.wheel_radius / p.gear_ratio;
    let kinematic = rn * (s.motors[0][1].speed - s.motors[0][0].speed) / (2.0 * p.half_track);
    // the lateral forces' moment about the centre of mass
    let scrub: f64 = (0..2)
        .map(|k| p.axle_x[k] * (c[k][0].lateral_force + c[k][1].lateral_force))
        .sum();
    println!(
        "skid turn 4 V / 8 V after 2 s: ψ̇ {:.4} rad/s vs kinematic {kinematic:.4} rad/s \
         (ratio {:.3}), slips L {:.4} R {:.4}, scrub moment {scrub:.4} N·m, v_y front {:.4} m/s",
        s.yaw_rate,
        s.yaw_rate / kinematic,
        c[0][0].slip,
        c[0][1].slip,
        c[0][0].lateral_speed
    );
    assert!(s.yaw_rate > 0.0);
    assert!(
        s.yaw_rate < 0.9 * kinematic,
        "{} vs {kinematic}",
        s.yaw_rate
    );
    // the inner (left) wheels are dragged forward (braking slip), the outer ones slip driving
    for [inner, outer] in &c {
        assert!(inner.slip < -1e-3, "{}", inner.slip);
        assert!(outer.slip > 1e-3, "{}", outer.slip);
    }
    // the scrub moment opposes the yaw rate
    assert!(scrub < -0.1, "{scrub}");
}

#[test]
fn a_sand_patch_under_the_front_left_wheel_loads_that_wheel_alone() {
    let m1 = MotorParams::<f64>::platform_motor_1();
    let p = SkidSteerParams::<2> {
        motors: [[m1; 2]; 2],
        ..SkidSteerParams::platform(0.2)
    };
    // the front-left wheel starts at (0.1, 0.1); the rear-left one reaches x = 0 after 0.1 m
    let map = Patches {
        base: Ground::CEMENT,
        patches: vec![Region::rect(Ground::SAND, 0.0, 1.0, 0.0, 0.3)],
    };
    let mut robot = SkidSteer::new(p, 1e-3).unwrap();
    let c = drive(&mut robot, [[6.0; 2]; 2], &map, 300);
    let s = robot.state();
    println!(
        "front-left on sand after 0.3 s (x = {:.4} m): slip {:.4} {:.4} / {:.4} {:.4}, \
         resistance {:.3} {:.3} / {:.3} {:.3} N",
        s.x,
        c[0][0].slip,
        c[0][1].slip,
        c[1][0].slip,
        c[1][1].slip,
        c[0][0].resistance,
        c[0][1].resistance,
        c[1][0].resistance,
        c[1][1].resistance
    );
    assert!(s.x < 0.09, "{}", s.x);
    assert_eq!(c[0][0].ground, "sand");
    for (k, w) in [(0, 1), (1, 0), (1, 1)] {
        assert_eq!(c[k][w].ground, "cement");
        assert!(c[0][0].resistance > 10.0 * c[k][w].resistance);
        assert!(c[0][0].slip > 2.0 * c[k][w].slip.abs(), "{k} {w}");
    }
}

/// The forward speed and the front-left slip of each sub-step, from rest at 12 V on cement
/// for `secs` at sub-step `h`.
fn full_voltage_start(h: f64, secs: f64) -> (Vec<f64>, Vec<f64>) {
    let mut robot = SkidSteer::new(SkidSteerParams::<2>::platform(0.2), h).unwrap();
    let map = Uniform(Ground::CEMENT);
    let n = (secs / h).round() as usize;
    let (mut v, mut s) = (Vec::with_capacity(n), Vec::with_capacity(n));
    for _ in 0..n {
        let c = robot.step(&[[12.0; 2]; 2], &map).unwrap();
        v.push(robot.state().speed);
        s.push(c[0][0].slip);
    }
    (v, s)
}

#[test]
fn the_step_is_stable_at_one_millisecond_from_rest_at_full_voltage() {
    let (v1, s1) = full_voltage_start(1e-3, 2.0);
    let (v8, s8) = full_voltage_start(1.25e-4, 2.0);
    let (f1, f8) = (*v1.last().unwrap(), *v8.last().unwrap());
    // ringing: the sub-step-to-sub-step alternation of the slip (second difference) after
    // the first 5 ms, and the overshoot of the speed above its final value
    let alternation = |s: &[f64], skip: usize| {
        s.windows(3)
            .skip(skip)
            .map(|w| (w[0] - 2.0 * w[1] + w[2]).abs())
            .fold(0.0_f64, f64::max)
    };
    let (a1, a8) = (alternation(&s1, 5), alternation(&s8, 40));
    let over = v1.iter().fold(0.0_f64, |m, v| m.max(v - f1));
    // the slip at common instants after 20 ms
    let ds = (20..2000)
        .map(|i| (s1[i] - s8[8 * i + 7]).abs())
        .fold(0.0_f64, f64::max);
    println!(
        "12 V start on cement: final speed {f1:.6} m/s at 1 ms, {f8:.6} m/s at 0.125 ms \
         (rel. {:.2e}); slip 2nd difference max {a1:.2e} (1 ms) {a8:.2e} (0.125 ms); \
         overshoot {over:.2e} m/s; |Δslip| after 20 ms {ds:.2e}",
        (f1 - f8).abs() / f8
    );
    assert!((f1 - f8).abs() < 0.01 * f8);
    assert!(a1 < 1e-3, "{a1:e}");
    assert!(over < 1e-3, "{over:e}");
    assert!(ds < 1e-3, "{ds:e}");
}

/// A six-wheel skid turn (4 V left, 9 V right) on cement for 3 s at sub-step `h`.
fn six_wheel_turn(h: f64) -> (f64, f64, f64, f64) {
    let mut robot = SkidSteer::new(SkidSteerParams::<3>::platform(0.15), h).unwrap();
    let n = (3.0 / h).round() as usize;
    drive(&mut robot, [[4.0, 9.0]; 3], &Uniform(Ground::CEMENT), n);
    let s = robot.state();
    (s.x, s.y, s.heading, s.yaw_rate)
}

#[test]
fn a_six_wheel_turn_converges_in_the_sub_step() {
    let a = six_wheel_turn(1e-3);
    let b = six_wheel_turn(2.5e-4);
    let c = six_wheel_turn(6.25e-5);
    let dpos = (a.0 - b.0).hypot(a.1 - b.1);
    let dpos_fine = (b.0 - c.0).hypot(b.1 - c.1);
    println!(
        "six-wheel turn, 3 s: 1 ms (x {:.4}, y {:.4}, ψ {:.4}, ψ̇ {:.4}); 0.25 ms (x {:.4}, \
         y {:.4}, ψ {:.4}, ψ̇ {:.4}); |Δpos| {dpos:.2e} m, |Δψ| {:.2e} rad (1 vs 0.25 ms), \
         {dpos_fine:.2e} m, {:.2e} rad (0.25 vs 0.0625 ms)",
        a.0,
        a.1,
        a.2,
        a.3,
        b.0,
        b.1,
        b.2,
        b.3,
        (a.2 - b.2).abs(),
        (b.2 - c.2).abs()
    );
    assert!(a.2 > 0.5, "{}", a.2);
    assert!(dpos < 1e-3, "{dpos:e}");
    assert!((a.2 - b.2).abs() < 1e-3);
    assert!((a.3 - b.3).abs() < 1e-3);
}

#[test]
fn a_six_wheel_pivot_turn_is_stable_and_converges_in_the_sub_step() {
    // opposite voltages: every wheel scrubs sideways, the lateral stiffness switches at the
    // start; 1 ms against 0.125 ms
    let run = |h: f64| {
        let mut robot = SkidSteer::new(SkidSteerParams::<3>::platform(0.15), h).unwrap();
        let n = (2.0 / h).round() as usize;
        drive(&mut robot, [[-9.0, 9.0]; 3], &Uniform(Ground::CEMENT), n);
        *robot.state()
    };
    let (a, b) = (run(1e-3), run(1.25e-4));
    println!(
        "six-wheel pivot turn, 2 s: ψ̇ {:.5} rad/s (1 ms) {:.5} rad/s (0.125 ms); ψ {:.5} {:.5} \
         rad; x, y {:.1e} {:.1e} m",
        a.yaw_rate, b.yaw_rate, a.heading, b.heading, a.x, a.y
    );
    assert!(a.yaw_rate > 0.5, "{}", a.yaw_rate);
    assert!((a.yaw_rate - b.yaw_rate).abs() < 1e-3 * b.yaw_rate);
    assert!((a.heading - b.heading).abs() < 1e-2);
}

#[cfg(feature = "count-allocations")]
#[test]
fn the_skid_steer_step_and_its_sensors_do_not_allocate() {
    use terrain_observer::sim::{SensorParams, SkidSensors};
    let map = Patches {
        base: Ground::CEMENT,
        patches: vec![Region::band(Ground::SAND, (1.0, 0.0), 0.5, 0.7).unwrap()],
    };
    let mut robot = SkidSteer::new(SkidSteerParams::<3>::platform(0.15), 1e-3).unwrap();
    let mut sensors = SkidSensors::<3>::new(SensorParams::default()).unwrap();
    let info = allocation_counter::measure(|| {
        for i in 0..2000 {
            let v = if i % 7 == 0 { f64::NAN } else { 8.0 };
            let _ = robot.step(&[[v, 6.0]; 3], &map);
            std::hint::black_box(sensors.read(robot.state(), 1e-3));
        }
    });
    assert_eq!(info.count_total, 0);
}

#[test]
fn six_wheels_meet_a_diagonal_bekker_wong_patch_one_by_one_from_the_front_left() {
    let m1 = MotorParams::<f64>::platform_motor_1();
    let p = SkidSteerParams::<3> {
        motors: [[m1; 2]; 3],
        ..SkidSteerParams::platform(0.15)
    };
    let sand = p
        .bekker_wong_ground(SoilParams::DRY_SAND, 0.035, 0)
        .unwrap();
    // a 3 m × 0.6 m patch turned 120°: its near edge lies further ahead on the right
    let map = Patches {
        base: Ground::CEMENT,
        patches: vec![Region::rotated(sand, (1.0, 0.0), 3.0, 0.6, 120_f64.to_radians()).unwrap()],
    };
    let mut robot = SkidSteer::new(p, 1e-3).unwrap();
    let mut entered = [[None; 2]; 3];
    let mut peak_left_turn: f64 = 0.0;
    for i in 0..6000 {
        let c = robot.step(&[[8.0; 2]; 3], &map).unwrap();
        for (k, pair) in c.iter().enumerate() {
            for (w, wheel) in pair.iter().enumerate() {
                if wheel.ground == "dry sand" && entered[k][w].is_none() {
                    entered[k][w] = Some(i);
                    approx::assert_relative_eq!(
                        wheel.resistance,
                        sand.rolling_resistance * wheel.normal,
                        max_relative = 1e-9
                    );
                }
            }
        }
        peak_left_turn = peak_left_turn.max(robot.state().heading);
    }
    let order: Vec<usize> = entered.iter().flatten().map(|e| e.unwrap()).collect();
    println!(
        "diagonal Bekker–Wong patch (f = {:.3}, c1 = {:.3}, c2 = {:.3}): sub-step of entry \
         FL FR ML MR RL RR {order:?}; peak heading {peak_left_turn:.4} rad, final ψ {:.4} rad",
        sand.rolling_resistance,
        sand.c1,
        sand.c2,
        robot.state().heading
    );
    let mut sorted = order.clone();
    sorted.sort_unstable();
    assert_eq!(
        order, sorted,
        "the wheels enter front-left first, rear-right last"
    );
    assert!(order[0] < order[1]);
    // the left side is dragged first: the robot turns left, toward the patch
    assert!(peak_left_turn > 1e-3, "{peak_left_turn}");
}
