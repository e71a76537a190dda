//! The paper's experiment in simulation, checked against its claims (fixed seeds).
#![cfg(feature = "sim")]

use terrain_observer::sim::{
    Ground, Metrics, Patch, Robot, RobotParams, RobotState, Scenario, TerrainMap, Uniform,
};

fn run(map: &Patch, correction: bool) -> Metrics {
    Scenario {
        correction,
        ..Scenario::platform()
    }
    .run(map, false)
    .unwrap()
    .metrics
}

fn left() -> Patch {
    Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5)
}

fn right() -> Patch {
    Patch::right_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5)
}

#[test]
fn on_uniform_cement_the_estimates_agree_and_the_controller_rests() {
    let r = Scenario::platform()
        .run(&Uniform(Ground::CEMENT), true)
        .unwrap();
    let m = r.metrics;
    assert!(m.reached);
    // inside the dead band (3 mN·m) for more than 95 % of the run
    assert!(m.active_fraction < 0.05, "active {:.3}", m.active_fraction);
    // after the start-up, the two estimates agree to within the encoder noise (J·G·Δω ≈ 2 mN·m)
    let tail = &r.trace[2000..];
    let diff: Vec<f64> = tail
        .iter()
        .map(|t| t.left_torque_est_nm - t.right_torque_est_nm)
        .collect();
    let mean_diff = diff.iter().sum::<f64>() / diff.len() as f64;
    let sd = (diff.iter().map(|d| (d - mean_diff).powi(2)).sum::<f64>() / diff.len() as f64).sqrt();
    println!("cement: torque difference mean {mean_diff:.2e} N·m, RMS about it {sd:.2e} N·m");
    // the encoder's quantisation (J·G·Δω) dominates: 1.7 mN·m RMS seen, spiky rather than
    // Gaussian, so the controller still rests inside its 3 mN·m band (asserted above)
    assert!(sd < 2.5e-3, "RMS {sd:e} N·m");
    assert!(mean_diff.abs() < 5e-4, "mean difference {mean_diff:e} N·m");
    // the two motors differ, so the start-up leaves a small heading error: under 0.1 m after 3 m
    assert!(m.final_lateral_m.abs() < 0.1, "{}", m.final_lateral_m);
}

#[test]
fn without_the_algorithm_the_robot_turns_toward_the_sand() {
    let l = run(&left(), false);
    assert!(l.reached);
    assert!(
        l.final_lateral_m > 0.2,
        "left sand: y = {}",
        l.final_lateral_m
    );
    let r = run(&right(), false);
    assert!(
        r.final_lateral_m < -0.2,
        "right sand: y = {}",
        r.final_lateral_m
    );
}

#[test]
fn with_the_algorithm_the_deviation_is_at_least_five_times_smaller_on_both_sides() {
    let cement = run(
        &Patch::left_strip(Ground::CEMENT, Ground::CEMENT, 0.0, 0.0),
        true,
    );
    for map in [left(), right()] {
        let without = run(&map, false);
        let with = run(&map, true);
        assert!(with.reached);
        let ratio = without.final_lateral_m.abs() / with.final_lateral_m.abs();
        assert!(
            ratio >= 5.0,
            "reduction {ratio:.2} (without {:.3}, with {:.3})",
            without.final_lateral_m,
            with.final_lateral_m
        );
        assert!(with.max_lateral_m < 0.1, "{}", with.max_lateral_m);
        // the time penalty of slowing down on the sand: under 20 % against all-cement
        assert!(
            with.time_s < 1.2 * cement.time_s,
            "{} s against {} s",
            with.time_s,
            cement.time_s
        );
    }
}

#[test]
fn the_observed_rolling_torque_tracks_the_true_load_torque() {
    let m = run(&left(), true);
    // the sand wheel's load is about 16 mN·m; the estimate's RMS error stays under 2.5 mN·m
    for e in m.torque_rms_error_nm {
        assert!(e < 2.5e-3, "RMS error {e:e} N·m");
    }
}

/// Halving the sub-step (1 → 2 per control period) moves the final lateral deviation by less
/// than 1 mm without the algorithm and less than 5 mm with it, and 1 to 32 sub-steps stay
/// within 1 mm and 10 mm: in closed loop the quantised encoder makes the controller sensitive
/// to the exact sample values, so a finer plant acts like another noise draw.
#[test]
fn refining_the_plant_sub_step_changes_the_result_by_less_than_the_stated_bounds() {
    let map = left();
    for (correction, halving, span) in [(false, 1e-3, 1e-3), (true, 5e-3, 1e-2)] {
        let y = |n: u32| {
            let sc = Scenario {
                correction,
                sub_steps: n,
                ..Scenario::platform()
            };
            sc.run(&map, false).unwrap().metrics.final_lateral_m
        };
        let ys: Vec<f64> = [1, 2, 4, 8, 32].into_iter().map(y).collect();
        assert!(
            (ys[0] - ys[1]).abs() < halving,
            "correction {correction}: {ys:?}"
        );
        let (lo, hi) = ys
            .iter()
            .fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
        println!(
            "correction {correction}: final y over 1..32 sub-steps {ys:?}, span {:.4} m",
            hi - lo
        );
        assert!(hi - lo < span, "correction {correction}: {ys:?}");
    }
}

#[test]
fn runs_are_reproducible_from_their_seed() {
    let a = run(&left(), true);
    let b = run(&left(), true);
    assert_eq!(a, b);
    let mut other = Scenario::platform();
    other.sensors.seed = 99;
    let c = other.run(&left(), false).unwrap().metrics;
    assert_ne!(c, run(&left(), false));
}

/// A left nominal motor whose torque constant is 20 % high (and the right one 20 % low) biases
/// the observers and makes the algorithm steer the robot further off than no algorithm;
/// measuring the torque-difference offset on the cement before the strip turns that into a
/// gain again. (The nominal Kt also sets the speed loops' load feedforward R_n/Kt_n.)
#[test]
fn a_calibration_on_uniform_ground_removes_per_wheel_model_bias() {
    let mut sc = Scenario::platform();
    sc.controller.motors[0].torque_constant *= 1.2;
    sc.controller.motors[1].torque_constant *= 0.8;
    let map = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.6, 2.5);
    let without = Scenario {
        correction: false,
        ..sc
    }
    .run(&map, false)
    .unwrap()
    .metrics;
    let biased = sc.run(&map, false).unwrap().metrics;
    let calibrated = Scenario {
        calibration: Some((1.0, 1.6)),
        ..sc
    }
    .run(&map, false)
    .unwrap()
    .metrics;
    // seen: without 1.003 m, biased 2.167 m, calibrated 0.570 m (offset 21 mN·m); the
    // calibration removes the bias, not the ±20 % scale error of the sand signal itself
    assert!(
        biased.max_lateral_m > 1.5 * without.max_lateral_m,
        "{} vs {}",
        biased.max_lateral_m,
        without.max_lateral_m
    );
    assert!(
        calibrated.max_lateral_m < 0.6 * without.max_lateral_m,
        "{} vs {}",
        calibrated.max_lateral_m,
        without.max_lateral_m
    );
    assert!(
        calibrated.difference_offset_nm > 0.01,
        "{}",
        calibrated.difference_offset_nm
    );
}

/// Open loop (voltages held), so the integrator alone is compared: one linearly implicit
/// sub-step of 1 ms against 32 sub-steps. The start from standstill on cement is the slip's
/// stiffest case (h·a·k ≈ 8.6): an explicit step rings there (slip 0.26 instead of 0.001) and
/// a diagonal-only implicit step lets the common mode drift (slip −0.005). On the sand strip
/// the heading the slip builds up must agree too.
#[test]
fn one_implicit_sub_step_follows_a_fine_integration_of_the_slip() {
    fn run(
        n: u32,
        map: &dyn TerrainMap,
        volts: (f64, f64),
        periods: usize,
    ) -> (Vec<[f64; 2]>, RobotState) {
        let mut robot = Robot::new(RobotParams::platform(), 1e-3 / f64::from(n)).unwrap();
        let mut slips = Vec::with_capacity(periods);
        for _ in 0..periods {
            let mut c = robot.step(volts.0, volts.1, map).unwrap();
            for _ in 1..n {
                c = robot.step(volts.0, volts.1, map).unwrap();
            }
            slips.push([c[0].slip, c[1].slip]);
        }
        (slips, *robot.state())
    }
    let cement = Uniform(Ground::CEMENT);
    let (coarse, _) = run(1, &cement, (3.0, 3.0), 400);
    let (fine, _) = run(32, &cement, (3.0, 3.0), 400);
    // the fine run's last sub-step starts 31/32 ms later than the coarse sub-step: compare the
    // slip itself (about 1e-3 here), not its timing, from the 20th period on
    let worst = coarse[20..]
        .iter()
        .zip(&fine[20..])
        .map(|(a, b)| (a[0] - b[0]).abs().max((a[1] - b[1]).abs()))
        .fold(0.0, f64::max);
    println!("start-up slip on cement, 1 vs 32 sub-steps: largest difference {worst:.2e}");
    assert!(worst < 5e-5, "{worst:e}");
    assert!(
        coarse.iter().all(|s| s[0] > -1e-4 && s[0] < 2e-3),
        "slip left its band"
    );

    let sand = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.3, 2.0);
    let (_, a) = run(1, &sand, (6.0, 6.0), 6000);
    let (_, b) = run(32, &sand, (6.0, 6.0), 6000);
    println!(
        "open loop over the strip: y {:.5} m vs {:.5} m, heading {:.5} vs {:.5} rad",
        a.y, b.y, a.heading, b.heading
    );
    assert!(a.y > 0.1, "the robot turns toward the sand: y = {}", a.y);
    assert!((a.y - b.y).abs() < 1e-3, "{} vs {}", a.y, b.y);
    assert!((a.heading - b.heading).abs() < 1e-3);
}

/// Settings outside the physical range are refused by name before the run starts (a NaN,
/// negative or zero supply, a backward calibration window), and never panic the runner.
#[test]
fn odd_settings_are_refused_by_name_before_the_run() {
    let run = |v: f64| {
        let mut sc = Scenario::platform();
        sc.supply.voltage = v;
        sc.max_time = 2.0;
        sc.run(&left(), false)
    };
    assert_eq!(
        run(f64::NAN).unwrap_err(),
        terrain_observer::Error::NonFinite { name: "voltage" }
    );
    for v in [-12.0, 0.0] {
        assert_eq!(
            run(v).unwrap_err(),
            terrain_observer::Error::NonPositive { name: "voltage" }
        );
    }
    let mut sc = Scenario::platform();
    sc.calibration = Some((1.0, f64::NAN));
    assert!(matches!(
        sc.run(&left(), false),
        Err(terrain_observer::Error::OutOfRange {
            name: "calibration",
            ..
        })
    ));
    assert!(run(12.0).unwrap().metrics.x_m > 0.3);
}
