//! Long runs: the observers and the drive controller stepped with bounded random inputs,
//! in f32 and f64 side by side. The state stays bounded and f32 stays within a stated bound
//! of f64.
//!
//! CI runs 10^6 steps; the full 10^9 (about a minute in release):
//! `cargo test --release --test long_run -- --ignored`. `LONG_RUN_STEPS` overrides both.

mod common;
use common::sand_and_cement;
use terrain_observer::{
    Discretisation, DisturbanceObserver, DriveController, DriveParams, MotorParams, ObserverParams,
    RollingTorqueObserver, TwoWheelInput, TwoWheelOutput,
};

fn steps(default: u64) -> u64 {
    std::env::var("LONG_RUN_STEPS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(default)
}

/// xorshift64*, uniform in [−1, 1): cheap enough for 10^9 samples.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(2685821657736338717) >> 11) as f64 * (2.0 / 9007199254740992.0) - 1.0
    }
}

/// Currents within ±2 A and speeds within ±100 rad/s (a random walk, like a real shaft):
/// the observers' estimates stay within the bound that the inputs allow (0.5 N·m; 0.458
/// seen over 10^9 steps), and f32 within 1e-4 N·m of f64 (1.5e-6 seen).
fn observers(n: u64) {
    let m = MotorParams::<f64>::platform_motor_1();
    let m32 = m.map(|x| x as f32);
    let p64 = ObserverParams::from_motor(&m, 20.0, Discretisation::Tustin);
    let p32 = ObserverParams::from_motor(&m32, 20.0, Discretisation::Tustin);
    let (mut d64, mut d32) = (
        DisturbanceObserver::new(p64, 1e-3).unwrap(),
        DisturbanceObserver::new(p32, 1e-3).unwrap(),
    );
    let mut r64 = RollingTorqueObserver::new(p64, m.friction(0.5), 1e-3).unwrap();
    let mut r32 = RollingTorqueObserver::new(p32, m32.friction(0.5), 1e-3).unwrap();
    let mut rng = Rng(0x5eed);
    let mut w: f64 = 0.0;
    let (mut worst_drift, mut worst_abs) = (0.0_f64, 0.0_f64);
    for _ in 0..n {
        let i = 2.0 * rng.next();
        w = (w + 2.0 * rng.next()).clamp(-100.0, 100.0);
        let a = d64.step(i, w).unwrap().torque;
        let b = d32.step(i as f32, w as f32).unwrap().torque;
        let c = r64.step(i, w).unwrap().torque;
        let d = r32.step(i as f32, w as f32).unwrap().torque;
        worst_drift = worst_drift
            .max((a - f64::from(b)).abs())
            .max((c - f64::from(d)).abs());
        worst_abs = worst_abs.max(a.abs()).max(c.abs());
    }
    println!(
        "observers, {n} steps: largest |estimate| {worst_abs:.4} N·m, largest f32 − f64 {worst_drift:.3e} N·m"
    );
    // |T̂| ≤ Kt·2 A + 2·J·G·ω_max + friction: 0.24 + 0.12 + 0.06 N·m
    assert!(worst_abs < 0.5, "{worst_abs}");
    assert!(worst_drift < 1e-4, "{worst_drift:e}");
}

/// Whether a value's `Debug` text shows no NaN and no infinity (every float of a state).
fn all_finite(x: &impl std::fmt::Debug) -> bool {
    format!("{x:?}")
        .split(|c: char| !(c.is_alphanumeric() || c == '_'))
        .all(|word| word != "NaN" && word != "inf")
}

/// The drive controller with random currents and speeds around a run: voltages stay within
/// ±12 V, integrals within the limits, the observers' estimates bounded (0.5 N·m; 0.184 seen
/// over 10^9 steps) and f32 within 1e-4 N·m of f64 (6e-7 seen).
///
/// With `robust` (`DriveParams::robust`) as well: the baseline's residuals stay bounded
/// (0.2 N·m; 0.054 seen over 10^6 steps, 0.064 over 10^8) and f32 within 1e-3 N·m of f64
/// (4.9e-6 seen over 10^6 steps, 1.0e-4 over 10^8), the heading loop's command within its
/// limit, and both states finite. (The heading memory itself is an integral of the random
/// speed difference: finite, not bounded — 9257 rad after 10^8 steps — and f32 drifts from
/// f64 there, 2.5 rad after 10^8 steps, so it is not compared.)
fn drive(n: u64, robust: bool) {
    let (p64, p32) = (
        DriveParams::<f64>::platform(),
        DriveParams::<f32>::platform(),
    );
    let (p64, p32) = if robust {
        (p64.robust(sand_and_cement()), p32.robust(sand_and_cement()))
    } else {
        (p64, p32)
    };
    let mut d64 = DriveController::new(p64).unwrap();
    let mut d32 = DriveController::new(p32).unwrap();
    let mut rng = Rng(0xd21e);
    let (mut wl, mut wr) = (0.0_f64, 0.0_f64);
    let mut worst_torque: f64 = 0.0;
    let mut worst_drift: f64 = 0.0;
    let (mut worst_residual, mut worst_residual_drift) = (0.0_f64, 0.0_f64);
    for _ in 0..n {
        wl = (wl + rng.next()).clamp(-80.0, 80.0);
        wr = (wr + rng.next()).clamp(-80.0, 80.0);
        let input = TwoWheelInput {
            speed_reference: 0.3,
            yaw_rate_reference: 0.0,
            left_current: rng.next(),
            right_current: rng.next(),
            left_speed: wl,
            right_speed: wr,
            supply_voltage: Some(12.0),
            yaw_rate: None,
        };
        let input32 = TwoWheelInput {
            speed_reference: 0.3_f32,
            yaw_rate_reference: 0.0,
            left_current: input.left_current as f32,
            right_current: input.right_current as f32,
            left_speed: wl as f32,
            right_speed: wr as f32,
            supply_voltage: Some(12.0),
            yaw_rate: None,
        };
        let a = d64.step(&input.into()).map(TwoWheelOutput::from).unwrap();
        let b = d32.step(&input32.into()).map(TwoWheelOutput::from).unwrap();
        for (w, x) in [(&a.left, &b.left), (&a.right, &b.right)] {
            assert!(w.speed.voltage.abs() <= 12.0 && x.speed.voltage.abs() <= 12.0);
            assert!(w.speed.integral.abs() <= 12.0 && x.speed.integral.abs() <= 12.0);
            worst_torque = worst_torque.max(w.observer.torque.abs());
            worst_drift = worst_drift.max((w.observer.torque - f64::from(x.observer.torque)).abs());
        }
        if robust {
            let (ba, bb) = (a.baseline.unwrap(), b.baseline.unwrap());
            for k in 0..2 {
                let (r, r32) = (ba.residual[k], f64::from(bb.residual[k]));
                assert!(r.is_finite() && r32.is_finite());
                worst_residual = worst_residual.max(r.abs()).max(r32.abs());
                worst_residual_drift = worst_residual_drift.max((r - r32).abs());
            }
            let (ha, hb) = (a.heading.unwrap(), b.heading.unwrap());
            assert!(ha.yaw_rate.abs() <= 1.0 && hb.yaw_rate.abs() <= 1.0);
            assert!(ha.heading.is_finite() && hb.heading.is_finite());
        }
    }
    let mode = if robust { "robust drive" } else { "drive" };
    println!(
        "{mode} controller, {n} steps: largest |T̂| {worst_torque:.4} N·m, largest f32 − f64 of T̂ {worst_drift:.3e} N·m"
    );
    assert!(worst_torque < 0.5);
    assert!(worst_drift < 1e-4, "{worst_drift:e}");
    if robust {
        println!(
            "  baseline: largest |T̃| {worst_residual:.4} N·m, largest f32 − f64 of T̃ {worst_residual_drift:.3e} N·m; heading {:.3} rad (f64), {:.3} rad (f32)",
            d64.state().heading.unwrap().heading,
            d32.state().heading.unwrap().heading
        );
        assert!(worst_residual < 0.2, "{worst_residual}");
        assert!(worst_residual_drift < 1e-3, "{worst_residual_drift:e}");
    }
    assert!(all_finite(&d64.state()), "{:?}", d64.state());
    assert!(all_finite(&d32.state()), "{:?}", d32.state());
}

/// The robust drive with a gyro in f64 and f32 over `n` random periods, the first second at
/// rest (the gyro's sample a random walk too, missing one period in 97): the gyro's heading, bias and residual, and the
/// heading loop's command, stay finite and bounded.
fn gyro_drive(n: u64) {
    let p64 = DriveParams::<f64> {
        gyro: Some(DriveParams::platform().gyro_default()),
        ..DriveParams::platform().robust(sand_and_cement())
    };
    let p32 = DriveParams::<f32> {
        gyro: Some(DriveParams::platform().gyro_default()),
        ..DriveParams::platform().robust(sand_and_cement())
    };
    let mut d64 = DriveController::new(p64).unwrap();
    let mut d32 = DriveController::new(p32).unwrap();
    let mut rng = Rng(0x9e0);
    let (mut wl, mut wr, mut g) = (0.0_f64, 0.0_f64, 0.0_f64);
    let mut worst_bias: f64 = 0.0;
    for k in 0..n {
        wl = (wl + rng.next()).clamp(-80.0, 80.0);
        wr = (wr + rng.next()).clamp(-80.0, 80.0);
        g = (g + 0.01 * rng.next()).clamp(-5.0, 5.0);
        let sample = (k % 97 != 0).then_some(g);
        // the first second at rest: the standstill calibration
        let v = if k < 1000 { 0.0 } else { 0.3 };
        let input = TwoWheelInput {
            speed_reference: v,
            yaw_rate_reference: 0.0,
            left_current: rng.next(),
            right_current: rng.next(),
            left_speed: wl,
            right_speed: wr,
            supply_voltage: Some(12.0),
            yaw_rate: sample,
        };
        let input32 = TwoWheelInput {
            speed_reference: v as f32,
            yaw_rate_reference: 0.0,
            left_current: input.left_current as f32,
            right_current: input.right_current as f32,
            left_speed: wl as f32,
            right_speed: wr as f32,
            supply_voltage: Some(12.0),
            yaw_rate: sample.map(|x| x as f32),
        };
        let a = d64.step(&input.into()).map(TwoWheelOutput::from).unwrap();
        let b = d32.step(&input32.into()).map(TwoWheelOutput::from).unwrap();
        let (ga, gb) = (a.gyro.unwrap(), b.gyro.unwrap());
        assert!(ga.heading.is_finite() && gb.heading.is_finite());
        assert!(ga.filtered_residual.is_finite() && gb.filtered_residual.is_finite());
        worst_bias = worst_bias.max(ga.bias.abs()).max(f64::from(gb.bias.abs()));
        let (ha, hb) = (a.heading.unwrap(), b.heading.unwrap());
        assert!(ha.yaw_rate.abs() <= 1.0 && hb.yaw_rate.abs() <= 1.0);
    }
    println!("robust drive with a gyro, {n} steps: largest |b̂| {worst_bias:.3} rad/s");
    assert!(worst_bias <= 5.0);
    assert!(all_finite(&d64.state()), "{:?}", d64.state());
    assert!(all_finite(&d32.state()), "{:?}", d32.state());
}

#[test]
fn the_robust_drive_with_a_gyro_stays_bounded_over_a_million_steps() {
    gyro_drive(steps(1_000_000));
}

#[test]
fn observers_stay_bounded_over_a_million_steps() {
    observers(steps(1_000_000));
}

#[test]
fn the_drive_controller_stays_bounded_over_a_million_steps() {
    drive(steps(1_000_000), false);
}

#[test]
fn the_robust_drive_controller_stays_bounded_over_a_million_steps() {
    drive(steps(1_000_000), true);
}

#[test]
#[ignore = "10^9 steps: run in release with --ignored"]
fn observers_stay_bounded_over_a_billion_steps() {
    observers(steps(1_000_000_000));
}

#[test]
#[ignore = "10^9 steps: run in release with --ignored"]
fn the_drive_controller_stays_bounded_over_a_billion_steps() {
    drive(steps(1_000_000_000), false);
}

#[test]
#[ignore = "10^9 steps: run in release with --ignored"]
fn the_robust_drive_controller_stays_bounded_over_a_billion_steps() {
    drive(steps(1_000_000_000), true);
}

/// The four-wheel robot (`sim::SkidSteer<2>`, its sensors, the robust drive on two axles
/// from `sim::skid_steer_controller`) driving straight at 0.3 m/s on uniform cement for `n`
/// control periods of 1 ms (after a 0.5 s ramp), one plant sub-step a period:
///
/// - the plant and the drive's state stay finite;
/// - the robot stays near its line: |y| < 2 mm + 3.5e-4·x and |ψ| < 0.02 rad. The heading
///   loop holds the encoders' heading, which differs from the true one by a small steady
///   amount on cement, so y grows with the distance: 1.02e-2 m at x = 59.9 m (2·10^5
///   periods), 9.98e-2 m at x = 599.5 m (2·10^6 periods), |y|/x = 1.7e-4 both; |ψ| 5.7e-3
///   rad seen, in the first seconds;
/// - the drive's state stays bounded: every speed integral within ±12 V (11.86 V seen, at
///   the end of the ramp), every observer's estimate within 0.05 N·m (7.7e-3 seen), the
///   heading loop's memory within 0.06 rad of the true heading (2.87e-2 seen) and its
///   integral within 0.05 rad·s (2.8e-3 seen), the baseline's residuals after 1 s within
///   0.05 N·m (8.8e-3 seen). The figures seen are the same over 2·10^5 and 2·10^6 periods.
#[cfg(feature = "sim")]
fn four_wheels_on_cement(n: u64) {
    use terrain_observer::DriveInput;
    use terrain_observer::sim::{
        Ground, SensorParams, SkidSensors, SkidSteer, SkidSteerParams, Uniform,
        skid_steer_controller,
    };
    let map = Uniform(Ground::CEMENT);
    let params = SkidSteerParams::<2>::platform(0.2);
    let robust = skid_steer_controller(&params).robust(sand_and_cement());
    let dp = DriveParams {
        side: Some(DriveParams::platform().side_default()),
        ..robust
    };
    let ts = dp.sample_time;
    let mut robot = SkidSteer::new(params, ts).unwrap();
    let mut sensors = SkidSensors::<2>::new(SensorParams::default()).unwrap();
    let mut drive = DriveController::<f64, 2>::new(dp).unwrap();
    // |y| over its bound 2 mm + 3.5e-4·x
    let (mut worst_y, mut worst_y_share, mut worst_heading) = (0.0_f64, 0.0_f64, 0.0_f64);
    let (mut worst_torque, mut worst_integral) = (0.0_f64, 0.0_f64);
    let (mut worst_memory, mut worst_heading_integral, mut worst_residual) =
        (0.0_f64, 0.0_f64, 0.0_f64);
    for k in 0..n {
        let t = k as f64 * ts;
        let m = sensors.read(robot.state(), ts);
        let input = DriveInput {
            speed_reference: 0.3 * (t / 0.5).min(1.0),
            yaw_rate_reference: 0.0,
            current: m.current,
            speed: m.speed,
            supply_voltage: Some(12.0),
            yaw_rate: None,
        };
        let out = drive.step(&input).unwrap();
        robot.step(&out.voltages(), &map).unwrap();
        let s = robot.state();
        assert!(all_finite(s), "{k}: {s:?}");
        worst_y = worst_y.max(s.y.abs());
        worst_y_share = worst_y_share.max(s.y.abs() / (2e-3 + 3.5e-4 * s.x.abs()));
        worst_heading = worst_heading.max(s.heading.abs());
        for wheel in out.wheels.iter().flatten() {
            worst_torque = worst_torque.max(wheel.observer.torque.abs());
            worst_integral = worst_integral.max(wheel.speed.integral.abs());
        }
        let h = out.heading.unwrap();
        worst_memory = worst_memory.max((h.heading - s.heading).abs());
        worst_heading_integral = worst_heading_integral.max(h.integral.abs());
        if t > 1.0 {
            for r in out.baseline.unwrap().residual {
                worst_residual = worst_residual.max(r.abs());
            }
        }
    }
    let s = robot.state();
    println!(
        "four-wheel robust drive on cement, {n} periods ({:.0} s, x = {:.1} m): largest |y| {worst_y:.3e} m (final {:.3e} m, {worst_y_share:.2} of its bound), |ψ| {worst_heading:.3e} rad, |T̂| {worst_torque:.4} N·m, |speed integral| {worst_integral:.3} V, |ψ̂ − ψ| {worst_memory:.3e} rad, |heading integral| {worst_heading_integral:.3e} rad·s, |T̃| {worst_residual:.3e} N·m",
        n as f64 * ts,
        s.x,
        s.y
    );
    assert!(all_finite(&drive.state()), "{:?}", drive.state());
    assert!(worst_y_share < 1.0, "{worst_y_share}");
    assert!(worst_heading < 0.02, "{worst_heading}");
    assert!(worst_torque < 0.05, "{worst_torque}");
    assert!(worst_integral <= 12.0, "{worst_integral}");
    assert!(worst_memory < 0.06, "{worst_memory}");
    assert!(worst_heading_integral < 0.05, "{worst_heading_integral}");
    assert!(worst_residual < 0.05, "{worst_residual}");
}

#[cfg(feature = "sim")]
#[test]
fn the_four_wheel_robust_robot_keeps_its_line_on_cement_for_200_simulated_seconds() {
    four_wheels_on_cement(steps(200_000));
}

#[cfg(feature = "sim")]
#[test]
#[ignore = "2·10^6 periods (2000 simulated seconds): run in release with --ignored"]
fn the_four_wheel_robust_robot_keeps_its_line_on_cement_for_2000_simulated_seconds() {
    four_wheels_on_cement(steps(2_000_000));
}
