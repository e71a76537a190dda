//! The observers' tuning rule in the simulator: its cut-off's RMS torque error is within 10 %
//! of the best of a coarse grid of cut-offs, for one sensor quality (the full check over four
//! qualities and a 20-point grid is `examples/tune_observer.rs`).
#![cfg(feature = "sim")]

use terrain_observer::observer::CutoffTuningParams;
use terrain_observer::sim::{Ground, Patch, Scenario, SensorParams};

const CPR: u32 = 16384;
const SIGMA: f64 = 5e-3;

/// The RMS of (estimate − true load torque) over both wheels after the first second, pooled
/// over a sand strip under the left wheel and one under the right, noise seed 301.
fn rms(cutoff: f64) -> f64 {
    let maps = [
        Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5),
        Patch::right_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5),
    ];
    let mut sum = 0.0;
    for map in &maps {
        let mut s = Scenario::platform();
        s.sensors = SensorParams {
            counts_per_rev: CPR,
            current_noise: SIGMA,
            seed: 301,
            ..SensorParams::default()
        };
        s.controller.observer.cutoff = cutoff;
        let m = s.run(map, false).unwrap().metrics;
        sum += m.torque_rms_error_nm[0].powi(2) + m.torque_rms_error_nm[1].powi(2);
    }
    (sum / 4.0).sqrt()
}

#[test]
fn the_rules_cutoff_is_within_ten_percent_of_the_best_of_a_grid_in_the_simulator() {
    let s = Scenario::platform();
    let motor = s.controller.motors[0];
    let wheel = s.controller.geometry.wheel;
    // the torque signal from the scenario's physics: one sand transition of
    // r·N·(f_sand − f_cement)/n at each strip edge, two per run over two observers
    let step = wheel.radius
        * s.robot.normal_load()
        * (Ground::SAND.rolling_resistance - Ground::CEMENT.rolling_resistance)
        / wheel.gear_ratio;
    let rule = CutoffTuningParams {
        sample_time: s.controller.sample_time,
        counts_per_rev: CPR,
        encoder_ratio: 1.0,
        current_noise: SIGMA,
        torque_constant: motor.torque_constant,
        inertia: motor.inertia,
        viscous_friction: motor.viscous_friction,
        method: s.controller.observer.method,
        torque_step: step,
        step_interval: s.ramp_time / 2.0 + s.distance / s.speed - 1.0,
        settling_time: None,
        band_factor: 3.0,
    };
    let tuned = rule.tune().unwrap();
    let g = tuned.observer.cutoff;
    assert!(g > 4.0 && g < 16.0, "G = {g}");
    let best = [2.0, 4.0, 8.0, 16.0, 32.0]
        .map(rms)
        .into_iter()
        .fold(f64::INFINITY, f64::min);
    let at_rule = rms(g);
    println!("rule G = {g:.2} rad/s: RMS {at_rule:.3e} N·m, best of the grid {best:.3e} N·m");
    assert!(at_rule <= 1.1 * best, "{at_rule:e} against {best:e}");
    // the model's prediction is within 10 % of the simulator's error at the rule's G
    let predicted = tuned.prediction.rms_error;
    assert!(
        (predicted / at_rule - 1.0).abs() < 0.1,
        "{predicted:e} against {at_rule:e}"
    );
}
