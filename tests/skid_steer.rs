//! The skid-steer robots of `examples/skid_steer.rs` in closed loop: what the drive with
//! several axles does on the example's preset grounds, each claim of docs/skid-steer.md checked.

#![cfg(feature = "sim")]

use terrain_observer::sim::ground::slip_params;
use terrain_observer::sim::{Ground, Patch, Patches, Region, SkidScenario, TerrainMap, Uniform};
use terrain_observer::{
    DriveController, DriveInput, DriveParams, Error, TwoWheelInput, TwoWheelOutput,
};

/// max|y| and arrival of the robot with `N` axles over `map`: without the algorithm, with the
/// paper's law, and in the robust mode.
fn three_modes<const N: usize, M: TerrainMap>(map: &M) -> [(f64, bool); 3] {
    let [none, paper, robust, _] = four_modes::<N, M>(map);
    [none, paper, robust]
}

/// [`three_modes`] (the robust mode for several axles, `DriveParams::robust_skid_steer`, as
/// the example runs it) and that mode with the slip's lead unlagged.
fn four_modes<const N: usize, M: TerrainMap>(map: &M) -> [(f64, bool); 4] {
    let sc = SkidScenario::<N>::platform();
    let mut unlagged = sc.controller.robust_skid_steer(slip_params());
    if let Some(h) = unlagged.heading.as_mut() {
        h.lead_lag = None;
    }
    [
        SkidScenario {
            correction: false,
            ..sc
        },
        sc,
        SkidScenario {
            controller: sc.controller.robust_skid_steer(slip_params()),
            ..sc
        },
        SkidScenario {
            controller: unlagged,
            ..sc
        },
    ]
    .map(|s| {
        let m = s.run(map, false).unwrap().metrics;
        (m.max_lateral_m, m.reached)
    })
}

/// Sand as long as the wheelbase, a wheelbase apart, on the left: one left wheel at a time.
fn one_wheel_at_a_time() -> Patches {
    let d = 0.2;
    Patches {
        base: Ground::CEMENT,
        patches: (0..4)
            .map(|j| {
                let x = 0.9 + 2.0 * d * f64::from(j);
                Region::rect(Ground::SAND, x, x + d, 0.0, f64::INFINITY)
            })
            .collect(),
    }
}

#[test]
fn the_robust_mode_reduces_the_four_wheel_drifts_and_the_paper_law_runs_away() {
    let [none, paper, robust, unlagged] =
        four_modes::<2, _>(&Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.8, 2.3));
    // both left wheels on sand: the robot turns toward it without the algorithm
    assert!(none.0 > 0.2 && none.1, "{none:?}");
    // (the example's 4.8x, short of its 10x target; 5.1x with the lead unlagged)
    assert!(robust.1 && none.0 / robust.0 > 4.5, "{robust:?}");
    assert!(
        unlagged.1 && none.0 / unlagged.0 > 4.5,
        "{none:?} {unlagged:?}"
    );
    // the paper's law takes its own turn's scrub for terrain and never arrives
    assert!(!paper.1 && paper.0 > 0.5, "{paper:?}");

    // one left wheel on sand at a time: the side memory names the left side as each wheel
    // meets the sand, whichever way the torque difference points, and the slip models of
    // mixed and uniform ground blend as the wheels change (the example's 10.9x, and 3.2x with
    // the lead unlagged; the study's median on the one-wheel layout is 1.2x, 1.8x with the
    // wheels nominal)
    let [none, _, robust, unlagged] = four_modes::<2, _>(&one_wheel_at_a_time());
    assert!(robust.1 && none.0 / robust.0 > 8.0, "{none:?} {robust:?}");
    assert!(
        unlagged.1 && none.0 / unlagged.0 > 2.5,
        "{none:?} {unlagged:?}"
    );
}

#[test]
fn on_uniform_cement_the_robust_mode_drifts_less_than_no_algorithm() {
    let cement = Uniform(Ground::CEMENT);
    let [none, paper, robust] = three_modes::<2, _>(&cement);
    assert!(robust.1 && robust.0 <= none.0, "{none:?} {robust:?}");
    assert!(!paper.1);
    let [none, _, robust] = three_modes::<3, _>(&cement);
    assert!(robust.1 && robust.0 <= none.0, "{none:?} {robust:?}");
}

#[test]
fn a_diagonal_band_under_both_sides_is_the_case_the_robust_mode_makes_worse() {
    // the assumption of the several-axle comparison (only one side meets extra resistance)
    // does not hold here; docs/skid-steer.md reports this case as failing, and this test keeps it
    // honest: when it stops failing, that page's table must change
    let band = Region::band(Ground::SAND, (1.5, 0.0), 0.6, std::f64::consts::FRAC_PI_4).unwrap();
    let [none, _, robust] = three_modes::<3, _>(&Patches {
        base: Ground::CEMENT,
        patches: vec![band],
    });
    assert!(robust.1);
    assert!(robust.0 > none.0, "{none:?} {robust:?}");
    // the rule for both sides on loose ground keeps it near (0.029 m against 0.024 m; the
    // sum's excess alone ends 0.05 m off)
    assert!(robust.0 < 0.04, "{none:?} {robust:?}");
}

/// A two-wheel sample at `t` s: a 0.5 s ramp to 0.3 m/s, the left current swaying, the
/// right speed wobbling.
fn ramp_input(t: f64) -> TwoWheelInput<f64> {
    TwoWheelInput {
        speed_reference: 0.3 * (t / 0.5).min(1.0),
        yaw_rate_reference: 0.0,
        left_current: 0.2 + 0.1 * (t * 3.0).sin(),
        right_current: 0.2,
        left_speed: 60.0 * (t / 0.5).min(1.0),
        right_speed: 60.0 * (t / 0.5).min(1.0) + 0.5 * (t * 7.0).cos(),
        supply_voltage: Some(12.0),
        yaw_rate: None,
    }
}

#[test]
fn a_side_memory_that_would_do_nothing_is_refused_by_name() {
    let p = DriveParams::<f64>::platform().robust(slip_params());
    assert!(p.side.is_none());
    let with_side = DriveParams {
        side: Some(DriveParams::platform().side_default()),
        ..p
    };
    // two wheels: a side has one wheel, there is nothing to compare
    assert!(matches!(
        DriveController::<f64>::new(with_side),
        Err(Error::OutOfRange { name: "side", .. })
    ));
    assert!(DriveController::<f64, 2>::new(with_side).is_ok());
    // without a baseline there are no residuals to read
    let no_baseline = DriveParams {
        baseline: None,
        ..with_side
    };
    assert!(matches!(
        no_baseline.validate(),
        Err(Error::OutOfRange { name: "side", .. })
    ));
}

#[test]
fn the_two_wheel_forms_are_the_one_axle_input_and_output_by_side() {
    let p = DriveParams::<f64>::platform().robust(slip_params());
    let mut drive = DriveController::<f64>::new(p).unwrap();
    for k in 0..3000 {
        let t = f64::from(k) * 1e-3;
        let input = ramp_input(t);
        let one = DriveInput::from(&input);
        assert_eq!(one.current, [[input.left_current, input.right_current]]);
        assert_eq!(one.speed, [[input.left_speed, input.right_speed]]);
        let y = drive.step(&one).unwrap();
        let x = TwoWheelOutput::from(y);
        assert_eq!((x.left, x.right), (y.wheels[0][0], y.wheels[0][1]));
        assert_eq!(x.faults, y.faults[0]);
        assert_eq!(
            (x.torque, x.heading, x.baseline),
            (y.torque, y.heading, y.baseline)
        );
    }
}

#[test]
fn with_coarse_encoders_and_noisy_currents_the_robust_mode_still_drifts_less_on_cement() {
    // 4096 counts per revolution and 20 mA: the wheels' raw torque estimates are noisy, and
    // the sides' excess (clamped at zero) must not turn that noise into a slip the heading
    // memory counts; four noise seeds, the four- and the six-wheel robot
    use terrain_observer::sim::SensorParams;
    fn runs<const N: usize>(seed: u64) -> (f64, f64) {
        let sc = SkidScenario::<N> {
            sensors: SensorParams {
                counts_per_rev: 4096,
                current_noise: 20e-3,
                seed,
                ..SensorParams::default()
            },
            ..SkidScenario::<N>::platform()
        };
        let cement = Uniform(Ground::CEMENT);
        let none = SkidScenario {
            correction: false,
            ..sc
        };
        let robust = SkidScenario {
            controller: sc.controller.robust_skid_steer(slip_params()),
            ..sc
        };
        let [a, b] = [none, robust].map(|s| {
            let m = s.run(&cement, false).unwrap().metrics;
            assert!(m.reached);
            m.max_lateral_m
        });
        (a, b)
    }
    for seed in 0..4 {
        let (none, robust) = runs::<2>(seed);
        assert!(robust <= none, "4 wheels, seed {seed}: {none} {robust}");
        let (none, robust) = runs::<3>(seed);
        assert!(robust <= none, "6 wheels, seed {seed}: {none} {robust}");
    }
}
