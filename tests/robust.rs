//! The robust drive mode (`DriveParams::robust`: baseline identification, heading loop,
//! traction-model correction) against the paper's law, in simulation and on synthetic
//! samples (fixed seeds throughout).
//!
//! The robustness study's sample here is seeds 5000..5016 (5000..5040 for the cautious
//! curve), and 10000..10020 for the slope probe: not the study's report (0..400,
//! docs/robustness.md) and not the cases the robust mode was tuned on (100000..).
#![cfg(feature = "sim")]

#[path = "../examples/monte_carlo.rs"]
#[allow(dead_code)]
mod monte_carlo;

use approx::{assert_abs_diff_eq, assert_relative_eq};
use monte_carlo::{Ideal, Mode, case, case_with, with_mode};
use terrain_observer::sim::ground::slip_params;
use terrain_observer::sim::{Ground, Metrics, Scenario, Uniform};
use terrain_observer::{
    BaselinePhase, DriveController, DriveParams, Error, TwoWheelInput, TwoWheelOutput,
};

/// The platform's scenario with the robust mode on.
fn robust(sc: Scenario) -> Scenario {
    Scenario {
        controller: sc.controller.robust(slip_params()),
        ..sc
    }
}

fn on_cement(sc: Scenario) -> Metrics {
    sc.run(&Uniform(Ground::CEMENT), false).unwrap().metrics
}

#[test]
fn on_cement_the_robust_mode_ends_within_a_centimetre_of_the_line_and_the_papers_law_does_not() {
    let with = on_cement(robust(Scenario::platform()));
    let paper = on_cement(Scenario::platform());
    println!(
        "cement, 3 m: robust final {:.5} m, max {:.5} m; paper's law final {:.5} m, max {:.5} m",
        with.final_lateral_m, with.max_lateral_m, paper.final_lateral_m, paper.max_lateral_m
    );
    assert!(with.reached && paper.reached);
    // measured: max 0.00075 m
    assert_abs_diff_eq!(with.final_lateral_m, 0.0, epsilon = 0.01);
    assert!(with.max_lateral_m < 0.01, "{}", with.max_lateral_m);
    // measured: final −0.0575 m (the motors' unequal nominal friction, which the paper's law
    // takes for terrain)
    assert!(
        paper.final_lateral_m.abs() > 0.05,
        "{}",
        paper.final_lateral_m
    );
}

#[test]
fn the_trace_shows_the_slip_the_heading_memory_counts_and_on_the_preset_sand_it_is_the_true_one() {
    use terrain_observer::sim::Patch;
    let sand = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5);
    let run = robust(Scenario::platform()).run(&sand, true).unwrap();
    // the steady part of the strip: the left wheel on sand from x = 0.8 m to 2.3 m
    let rows: Vec<_> = run
        .trace
        .iter()
        .filter(|r| r.x_m > 0.8 && r.x_m < 2.3)
        .collect();
    let mean = |f: &dyn Fn(&&terrain_observer::sim::TraceRow) -> f64| {
        rows.iter().map(f).sum::<f64>() / rows.len() as f64
    };
    let (est, truth) = (mean(&|r| r.left_slip_est), mean(&|r| r.left_slip));
    println!("left slip on the strip: estimated {est:.4}, true {truth:.4}");
    // measured: 0.1498 against 0.1478 (the controller's 13.0 N wheel load against the
    // plant's 13.24 N)
    assert_relative_eq!(est, truth, max_relative = 0.05);
    assert_relative_eq!(
        mean(&|r| r.right_slip_est),
        mean(&|r| r.right_slip),
        epsilon = 2e-3
    );
    // ψ̂ follows the heading (it counts the estimated slip) ...
    let last = run.trace.last().unwrap();
    assert_abs_diff_eq!(last.heading_est_rad, last.heading_rad, epsilon = 0.03);
    // ... and in the paper's mode there is neither
    let paper = Scenario::platform().run(&sand, true).unwrap();
    assert!(
        paper
            .trace
            .iter()
            .all(|r| r.left_slip_est == 0.0 && r.right_slip_est == 0.0 && r.heading_est_rad == 0.0)
    );
}

/// max|y| on the strip, whether it arrived, max|y| on uniform cement.
type Outcome = (f64, bool, f64);

fn study(k: u64, mode: Mode) -> Outcome {
    let (sc, strip, cement, _) = case(k);
    let s = with_mode(sc, mode);
    let a = s.run(&strip, false).unwrap().metrics;
    let b = s.run(&cement, false).unwrap().metrics;
    (a.max_lateral_m, a.reached, b.max_lateral_m)
}

/// max|y| on the case's uniform cement with the plant's wheels nominal (the case's other
/// draws the same): a radius error turns the robot by an amount the encoders cannot see, the
/// same with and without the algorithm, so the fault detection's fall-back is judged without it.
fn cement_nominal_wheels(k: u64, mode: Mode) -> f64 {
    let ideal = Ideal {
        wheels: true,
        ..Ideal::default()
    };
    let (sc, _, cement, _) = case_with(k, ideal);
    with_mode(sc, mode)
        .run(&cement, false)
        .unwrap()
        .metrics
        .max_lateral_m
}

/// The study's reduction: max|y| without / with, 0 for a run that never arrives.
fn reduction(none: Outcome, with: Outcome) -> f64 {
    if with.1 {
        none.0 / with.0.max(1e-6)
    } else {
        0.0
    }
}

/// The study's median (the element at round((n − 1)/2) of the sorted values).
fn median(mut r: Vec<f64>) -> f64 {
    r.sort_by(f64::total_cmp);
    r[((r.len() - 1) as f64 * 0.5).round() as usize]
}

#[test]
fn on_a_seeded_sample_of_the_study_the_robust_mode_beats_the_papers_law() {
    let seeds = 5000..5016u64;
    let (mut paper_r, mut robust_r) = (Vec::new(), Vec::new());
    let mut worst_cement_excess = f64::NEG_INFINITY;
    let (mut lost, mut cement_worse) = (0, 0);
    for k in seeds.clone() {
        let none = study(k, Mode::None);
        let paper = study(k, Mode::Paper);
        let with = study(k, Mode::Robust);
        println!(
            "case {k}: strip max|y| none {:.4} paper {:.4}{} robust {:.4}{} | cement none {:.4} paper {:.4} robust {:.4}",
            none.0,
            paper.0,
            if paper.1 { "" } else { " (lost)" },
            with.0,
            if with.1 { "" } else { " (lost)" },
            none.2,
            paper.2,
            with.2
        );
        paper_r.push(reduction(none, paper));
        robust_r.push(reduction(none, with));
        let (none_c, with_c) = (
            cement_nominal_wheels(k, Mode::None),
            cement_nominal_wheels(k, Mode::Robust),
        );
        worst_cement_excess = worst_cement_excess.max(with_c - none_c);
        lost += usize::from(!with.1);
        cement_worse += usize::from(with_c > none_c + 1e-3);
    }
    let (paper_m, robust_m) = (median(paper_r), median(robust_r));
    println!(
        "seeds {seeds:?}: median reduction paper's law {paper_m:.2}x, robust {robust_m:.2}x; \
         robust runs lost {lost}; worst robust − none on cement (wheels nominal) \
         {worst_cement_excess:+.4} m"
    );
    assert_eq!(lost, 0, "every robust run arrives");
    // on uniform cement, the wheels nominal, no worse than no algorithm (within 1 mm) but
    // where a datasheet-level mismatch trips the fault detection, whose fall-back is plain
    // speed control (at most one case of 16; the paper's law is worse in most of them)
    println!("robust worse than no algorithm on cement in {cement_worse} of 16 cases");
    assert!(cement_worse <= 1, "{cement_worse}");
    // measured: paper's law 1.21x, robust 2.39x (the wheels drawn)
    assert!(robust_m > paper_m, "{robust_m} vs {paper_m}");
    assert!(robust_m > 2.0, "{robust_m}");
}

#[test]
fn on_a_seeded_sample_the_cautious_curve_leaves_fewer_stiff_sands_worse_than_none_than_the_preset()
{
    let seeds = 5000..5040u64;
    let (mut preset_better, mut cautious_better) = (0, 0);
    let (mut stiff, mut stiff_preset_worse, mut stiff_cautious_worse) = (0, 0, 0);
    for k in seeds.clone() {
        let sand = monte_carlo::case(k).3;
        let f = sand.rolling_resistance;
        let ratio = sand.slip_for(f).unwrap_or(1.0) / Ground::SAND.slip_for(f).unwrap_or(1.0);
        let none = study(k, Mode::None);
        let (preset, cautious) = (
            reduction(none, study(k, Mode::Robust)),
            reduction(none, study(k, Mode::RobustCautious)),
        );
        println!(
            "case {k}: true/preset slip {ratio:.2}: preset {preset:.2}x, cautious {cautious:.2}x"
        );
        preset_better += usize::from(preset > 1.0);
        cautious_better += usize::from(cautious > 1.0);
        if ratio < 0.7 {
            stiff += 1;
            stiff_preset_worse += usize::from(preset <= 1.0);
            stiff_cautious_worse += usize::from(cautious <= 1.0);
        }
    }
    println!(
        "seeds {seeds:?}: better than none, preset {preset_better}, cautious {cautious_better}; \
         of {stiff} sands slipping under 0.7 of the preset's slip, not better than none: \
         preset {stiff_preset_worse}, cautious {stiff_cautious_worse}"
    );
    // measured: better than none in 35 (preset) and 37 (cautious) of 40; of the stiff sands
    // the preset leaves 3 and the cautious curve none not better than none
    assert!(cautious_better >= preset_better);
    assert!(stiff > 0 && stiff_cautious_worse < stiff_preset_worse);
}

/// A synthetic sample: constant currents (the left wheel 0.6 A, the right 0.2 A: about
/// 48 mN·m more torque on the left) at the motor speed `w` on both wheels.
fn sample(w: f64) -> TwoWheelInput<f64> {
    TwoWheelInput {
        speed_reference: 0.2,
        yaw_rate_reference: 0.0,
        left_current: 0.6,
        right_current: 0.2,
        left_speed: w,
        right_speed: w,
        supply_voltage: Some(12.0),
        yaw_rate: None,
    }
}

/// Every input in turn NaN, +∞ and −∞: refused by name, and nothing changes.
fn assert_bad_samples_change_nothing(drive: &mut DriveController<f64>, good: TwoWheelInput<f64>) {
    type Field = fn(&mut TwoWheelInput<f64>) -> &mut f64;
    let fields: [(&str, Field); 7] = [
        ("left_current", |i| &mut i.left_current),
        ("right_current", |i| &mut i.right_current),
        ("left_speed", |i| &mut i.left_speed),
        ("right_speed", |i| &mut i.right_speed),
        ("speed_reference", |i| &mut i.speed_reference),
        ("yaw_rate_reference", |i| &mut i.yaw_rate_reference),
        ("supply_voltage", |i| i.supply_voltage.get_or_insert(0.0)),
    ];
    for (name, field) in fields {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let before = *drive;
            let state = drive.state();
            let mut bad = good;
            *field(&mut bad) = x;
            assert_eq!(
                drive.step(&bad.into()),
                Err(Error::NonFinite { name }),
                "{name} = {x}"
            );
            assert_eq!(drive.state(), state, "{name} = {x}");
            assert_eq!(*drive, before, "{name} = {x}");
        }
    }
}

#[test]
fn the_correction_is_withheld_while_the_baseline_learns_and_bad_samples_change_nothing() {
    let mut p = DriveParams::<f64>::platform().robust(slip_params());
    let learning_time = p.baseline.unwrap().learning_time;
    assert_eq!(learning_time, 1.0);
    // synthetic samples do not obey the motors' electrical equation: without the fault
    // checks only the learning can withhold the correction
    p.fault.speed_residual_limit = None;
    p.fault.torque_limit = None;
    let mut drive = DriveController::new(p).unwrap();
    assert_bad_samples_change_nothing(&mut drive, sample(0.0));

    // at rest (below min_speed = 5 rad/s) the robot is not driving: nothing is learned
    for _ in 0..300 {
        let out = drive.step(&sample(0.0).into()).unwrap();
        assert_eq!(out.baseline.unwrap().phase, BaselinePhase::Learning);
        assert!(!out.correction_enabled);
    }
    assert_eq!(drive.state().baseline.unwrap().learned_samples, 0);

    // the first second of driving: learning, the correction withheld although the torque
    // controller asks for a reduction
    let samples = (learning_time / p.sample_time).round() as usize;
    let mut asked = 0;
    for k in 0..samples - 1 {
        let out = drive
            .step(&sample(40.0).into())
            .map(TwoWheelOutput::from)
            .unwrap();
        let b = out.baseline.unwrap();
        assert_eq!(b.phase, BaselinePhase::Learning, "driving sample {k}");
        assert!(!out.correction_enabled, "driving sample {k}");
        // no reduction reaches the references (only the heading loop's common scale)
        let scale = out.heading.unwrap().scale;
        for w in [out.left, out.right] {
            assert_relative_eq!(w.reference, w.base_reference * scale, max_relative = 1e-12);
        }
        if out.torque.left_reduction + out.torque.right_reduction > 0.0 {
            asked += 1;
        }
        if k == 500 {
            assert_bad_samples_change_nothing(&mut drive, sample(40.0));
        }
    }
    println!(
        "learning: the torque controller asked for a reduction in {asked} of {samples} samples"
    );
    // measured: from the 75th sample on (the observers' start-up)
    assert!(asked > samples / 2, "{asked}");

    // the 1000th sample of driving (1 s) ends the learning; the correction may act
    let out = drive.step(&sample(40.0).into()).unwrap();
    assert_eq!(out.baseline.unwrap().phase, BaselinePhase::Ready);
    assert!(out.correction_enabled);
    assert_eq!(
        drive.state().baseline.unwrap().learned_samples as usize,
        samples
    );
    for _ in 0..100 {
        let out = drive.step(&sample(40.0).into()).unwrap();
        assert_eq!(out.baseline.unwrap().phase, BaselinePhase::Ready);
        assert!(out.correction_enabled);
    }
    assert_bad_samples_change_nothing(&mut drive, sample(40.0));
}

#[test]
fn the_robust_mode_learns_a_constant_per_wheel_bias_on_uniform_ground() {
    // the plant's motors have Coulomb friction 30 % off their datasheet, opposite ways: the
    // controller's nominal motors (the datasheet) leave a constant bias in each estimate
    for (left, right) in [(1.3, 0.7), (0.7, 1.3)] {
        let mut sc = Scenario::platform();
        sc.robot.left_motor.coulomb_friction *= left;
        sc.robot.right_motor.coulomb_friction *= right;
        let paper = on_cement(sc);
        let with = on_cement(robust(sc));
        println!(
            "Coulomb ×{left}/×{right} on cement: active paper's law {:.4}, robust {:.4}; \
             max|y| paper's law {:.4} m, robust {:.4} m",
            paper.active_fraction, with.active_fraction, paper.max_lateral_m, with.max_lateral_m
        );
        assert!(with.reached);
        // measured: paper's law active 0.997 of the run, robust 0.0000
        assert!(paper.active_fraction > 0.9, "{}", paper.active_fraction);
        assert!(with.active_fraction < 0.01, "{}", with.active_fraction);
        // measured: robust max|y| 0.0001 / 0.0017 m
        assert!(with.max_lateral_m < 0.01, "{}", with.max_lateral_m);
    }
}

#[test]
fn on_a_seeded_dev_sample_the_slope_probe_beats_the_robust_mode_and_leaves_uniform_cement_alone() {
    let seeds = 10000..10020u64;
    let (mut robust_r, mut probe_r) = (Vec::new(), Vec::new());
    let mut better = 0;
    for k in seeds.clone() {
        let none = study(k, Mode::None);
        let robust = study(k, Mode::Robust);
        let probe = study(k, Mode::RobustProbe);
        let (r, p) = (reduction(none, robust), reduction(none, probe));
        println!(
            "seed {k}: robust {r:.2}x, + slope probe {p:.2}x; cement max|y| {:.5} / {:.5} m",
            robust.2, probe.2
        );
        // on uniform cement no side reads heavier for long: the probe never starts
        assert_eq!(probe.2, robust.2, "seed {k}");
        better += usize::from(p > r);
        robust_r.push(r);
        probe_r.push(p);
    }
    let (r, p) = (median(robust_r), median(probe_r));
    println!(
        "seeds {seeds:?}: median reduction robust {r:.2}x, + slope probe {p:.2}x; the probe better in {better}"
    );
    // measured: median 1.85x robust, 3.39x with the probe (better in 14 of the 20 cases)
    assert!(p > r, "{p} vs {r}");
}
