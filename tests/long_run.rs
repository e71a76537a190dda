//! Long runs: the observers and the drive controller stepped with bounded random inputs,
//! in f32 and f64 side by side. The state stays bounded and f32 stays within a stated bound
//! of f64.
//!
//! CI runs 10^6 steps; the full 10^9 (about a minute in release):
//! `cargo test --release --test long_run -- --ignored`. `LONG_RUN_STEPS` overrides both.

use terrain_observer::{
    Discretisation, DisturbanceObserver, DriveController, DriveInput, DriveParams, MotorParams,
    ObserverParams, RollingTorqueObserver,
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
        DriveParams::<f64>::platform_default(),
        DriveParams::<f32>::platform_default(),
    );
    let (p64, p32) = if robust {
        (p64.robust(), p32.robust())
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
        let input = DriveInput {
            speed_reference: 0.3,
            yaw_rate_reference: 0.0,
            left_current: rng.next(),
            right_current: rng.next(),
            left_speed: wl,
            right_speed: wr,
            supply_voltage: 12.0,
        };
        let input32 = DriveInput {
            speed_reference: 0.3_f32,
            yaw_rate_reference: 0.0,
            left_current: input.left_current as f32,
            right_current: input.right_current as f32,
            left_speed: wl as f32,
            right_speed: wr as f32,
            supply_voltage: 12.0,
        };
        let a = d64.step(&input).unwrap();
        let b = d32.step(&input32).unwrap();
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
