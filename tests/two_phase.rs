//! The two-phase law of every [`TwoPhase`] part, on random inputs finite and not (fixed seed:
//! every run draws the same cases), in f32 and f64 from one generic body:
//!
//! - `compute` changes nothing;
//! - `check` refuses exactly what the part's own `step` refuses, with the same error;
//! - after a passing check, `compute` then `commit` gives the state and output of `step`, bit
//!   for bit;
//! - a refused input leaves the part as it was; an accepted one gives a finite output and
//!   leaves a finite state.

use core::fmt::Debug;

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use terrain_observer::drive::slope::{DitherParams, SlopeEstimator, SlopeInput, SlopeParams};
use terrain_observer::gyro::{GyroHeading, GyroInput, GyroParams};
use terrain_observer::{
    BaselineLearner, BaselineParams, Discretisation, DisturbanceObserver, DisturbanceObserverBank,
    DriveParams, Error, ErrorMode, FaultDetector, FaultParams, FaultSample, Friction, Geometry,
    HeadingHold, HeadingLag, HeadingParams, LowPass, Motor, MotorParams, ObserverParams,
    ObserverTuning, OffsetCalibration, Real, Rls, RlsParams, RollingTorqueObserver, SideMemory,
    SpeedController, SpeedParams, TorqueDiffController, TorqueDiffParams, TorquePdController,
    TorquePdParams, TwoPhase, Wheel,
};

fn config() -> Config {
    Config {
        cases: 128,
        rng_seed: RngSeed::Fixed(0x2fa5e),
        ..Config::default()
    }
}

fn c<T: Real>(x: f64) -> T {
    nalgebra::convert(x)
}

/// Bits, -0 apart from +0 and NaN equal to NaN: the Debug form.
fn bits(x: &impl Debug) -> String {
    format!("{x:?}")
}

/// Whether no number in `x`'s Debug form is NaN or infinite.
fn finite(x: &impl Debug) -> bool {
    let s = bits(x);
    !["NaN", ": inf", "-inf", "[inf", ", inf"]
        .iter()
        .any(|bad| s.contains(bad))
}

/// Runs `inputs` through `part` in two phases and through `step` (the part's own step
/// method) on a twin, checking the law after every input.
fn law<P>(
    name: &str,
    mut part: P,
    inputs: impl IntoIterator<Item = P::Input>,
    step: impl Fn(&mut P, &P::Input) -> Result<P::Output, Error>,
) -> Result<(), TestCaseError>
where
    P: TwoPhase + Clone + Debug,
    P::Output: Debug,
{
    let mut twin = part.clone();
    for input in inputs {
        let (before, whole) = (part.state(), bits(&part));
        let eval = part.compute(&input);
        prop_assert_eq!(part.state(), before, "{}: compute changed the state", name);
        let checked = part.check(&input, &eval);
        let mut via_trait = twin.clone();
        let traited = TwoPhase::step(&mut via_trait, &input);
        let stepped = step(&mut twin, &input);
        prop_assert_eq!(
            bits(&traited),
            bits(&stepped),
            "{}: the trait's step and the part's",
            name
        );
        prop_assert_eq!(bits(&via_trait), bits(&twin), "{}: the trait's step", name);
        match (checked, stepped) {
            (Ok(()), Ok(out)) => {
                part.commit(&eval);
                prop_assert!(
                    finite(&part.state()),
                    "{}: took in {:?}",
                    name,
                    part.state()
                );
                prop_assert!(finite(&out), "{}: gave {:?}", name, out);
                prop_assert_eq!(bits(&P::output(&eval)), bits(&out), "{}: output", name);
                prop_assert_eq!(bits(&part.state()), bits(&twin.state()), "{}: state", name);
                prop_assert_eq!(bits(&part), bits(&twin), "{}: part", name);
            }
            (Err(e), Err(f)) => {
                prop_assert_eq!(e, f, "{}: the check and the step refuse differently", name);
                prop_assert_eq!(
                    bits(&twin),
                    whole,
                    "{}: a refused input changed the part",
                    name
                );
            }
            (checked, stepped) => {
                return Err(TestCaseError::fail(format!(
                    "{name}: check {checked:?} but step {:?}",
                    stepped.map(|o| bits(&o))
                )));
            }
        }
    }
    Ok(())
}

/// Every part of the crate that steps in two phases, on the same raw samples (each value
/// scaled to the part's range; NaN, ±∞ and overflowing values pass through).
fn laws<T: Real>(raw: &[[f64; 8]], m: u8) -> Result<(), TestCaseError> {
    let method = Discretisation::ALL[m as usize % 4];
    let x = |r: &[f64; 8], k: usize, scale: f64| c::<T>(r[k] * scale);
    let motor = MotorParams::<f64>::platform_motor_1().map(c::<T>);
    let ts = c::<T>(1e-3);

    // forward Euler is too coarse for the motor at 1 ms: zero-order hold there
    let part = Motor::new(motor, ts, method)
        .or_else(|_| Motor::new(motor, ts, Discretisation::ZeroOrderHold))
        .unwrap();
    let inputs = raw.iter().map(|r| (x(r, 0, 12.0), x(r, 1, 0.1)));
    law("motor", part, inputs, |p, &(v, l)| p.step(v, l))?;

    let obs = ObserverParams::from_motor(&motor, c(500.0), method);
    let part = DisturbanceObserver::new(obs, ts).unwrap();
    let inputs = raw.iter().map(|r| (x(r, 2, 5.0), x(r, 3, 50.0)));
    law("disturbance observer", part, inputs, |p, &(i, w)| {
        p.step(i, w)
    })?;
    let part = RollingTorqueObserver::new(obs, Friction::viscous(c(2e-4)), ts).unwrap();
    let inputs = raw.iter().map(|r| (x(r, 2, 5.0), x(r, 3, 50.0)));
    law("rolling observer", part, inputs, |p, &(i, w)| p.step(i, w))?;

    let part = LowPass::new(c(500.0), ts, method).unwrap();
    let inputs = raw.iter().map(|r| x(r, 4, 10.0));
    law("low-pass", part, inputs, |p, &u| p.step(u))?;

    let speed = SpeedParams {
        kp: c(0.3),
        ki: c(6.0),
        feedforward: c(67.4),
        voltage_min: c(-12.0),
        voltage_max: c(12.0),
    };
    let part = SpeedController::new(speed, ts).unwrap();
    let inputs = raw
        .iter()
        .map(|r| (x(r, 5, 100.0), x(r, 6, 100.0), x(r, 7, 0.1)));
    law("speed loop", part, inputs, |p, &(r, w, t)| p.step(r, w, t))?;

    let pd = TorquePdParams {
        dead_band: c(0.002),
        kp: c(20.0),
        kd: c(0.01),
        derivative_time_constant: c(0.005),
        output_limit: c(24.0),
    };
    let part = TorquePdController::new(pd, ts).unwrap();
    let inputs = raw.iter().map(|r| (x(r, 0, 0.05), x(r, 5, 0.05)));
    law("torque PD", part, inputs, |p, &(l, r)| p.step(l, r))?;

    let diff = TorqueDiffParams {
        dead_band: c(0.002),
        kp: c(1000.0),
        kd: c(5.0),
        derivative_time_constant: c(0.01),
        output_limit: c(40.0),
        k_high: c(0.7),
        k_low: c(0.3),
        mode: if m % 2 == 0 {
            ErrorMode::Paper
        } else {
            ErrorMode::Continuous
        },
    };
    let part = TorqueDiffController::new(diff, ts).unwrap();
    let inputs = raw.iter().map(|r| (x(r, 1, 0.05), x(r, 6, 0.05)));
    law("torque difference", part, inputs, |p, &(l, r)| p.step(l, r))?;

    let rls = RlsParams {
        forgetting: c(0.99),
        initial_covariance: c(1e3),
        max_covariance: c(1e6),
    };
    let part = Rls::<T, 2>::new(rls).unwrap();
    let inputs = raw
        .iter()
        .map(|r| ([x(r, 2, 1.0), x(r, 4, 1.0)], x(r, 7, 10.0)));
    law("RLS", part, inputs, |p, (phi, y)| p.step(phi, *y))?;

    let fault = FaultParams {
        speed_residual_limit: Some(c(6.0)),
        speed_residual_fraction: c(0.05),
        residual_cutoff: c(5.0),
        torque_limit: Some(c(0.1)),
        hold_time: c(0.01),
    };
    let part = FaultDetector::new(fault, &[motor, motor], ts).unwrap();
    let inputs = raw.iter().map(|r| FaultSample {
        voltage: [x(r, 0, 12.0), x(r, 1, 12.0)],
        current: [x(r, 2, 2.0), x(r, 3, 2.0)],
        speed: [x(r, 4, 50.0), x(r, 5, 50.0)],
        torque: [x(r, 6, 0.15), x(r, 7, 0.15)],
    });
    law("fault detector", part, inputs, |p, s| p.step(s))?;
    drive_parts::<T>(raw, m, &motor, &obs)?;
    Ok(())
}

/// The drive's robust parts and the banks and estimators beside it.
fn drive_parts<T: Real>(
    raw: &[[f64; 8]],
    m: u8,
    motor: &MotorParams<T>,
    obs: &ObserverParams<T>,
) -> Result<(), TestCaseError> {
    let x = |r: &[f64; 8], k: usize, scale: f64| c::<T>(r[k] * scale);
    let ts = c::<T>(1e-3);

    let part = SideMemory::<T, 2>::new(DriveParams::<T>::platform().side_default(), ts).unwrap();
    let inputs = raw.iter().map(|r| {
        let t = |k| x(r, k, 0.02);
        ([[t(0), t(1)], [t(2), t(3)]], r[4] > 0.0)
    });
    law("side memory", part, inputs, |p, (t, l)| p.step(t, *l))?;

    let mut part = OffsetCalibration::<T>::new();
    if m % 2 == 0 {
        part.start();
    }
    let inputs = raw.iter().map(|r| x(r, 5, 0.01));
    law("calibration", part, inputs, |p, &d| p.step(d))?;

    let heading = HeadingParams {
        bandwidth: c(3.0),
        damping: c(1.0),
        yaw_rate_limit: c(1.0),
        speed_loop_lag: c(0.05),
        voltage_margin: c(0.95),
        slip_lag: HeadingLag::Seconds(c(0.3)),
        lead_lag: (m % 2 == 1).then_some(HeadingLag::Seconds(c(0.1))),
    };
    let part = HeadingHold::new(heading, &Geometry::platform(), ts).unwrap();
    let inputs = raw.iter().map(|r| {
        let (speed, slip) = ([x(r, 0, 60.0), x(r, 1, 60.0)], [x(r, 2, 0.2), x(r, 3, 0.2)]);
        (x(r, 6, 0.5), speed, slip, x(r, 7, 5.0), r[4] > -0.5)
    });
    law("heading hold", part, inputs, |p, &(y, w, s, d, a)| {
        p.step(y, w, s, d, a)
    })?;

    let baseline = BaselineParams {
        rls: RlsParams {
            forgetting: c(0.999),
            initial_covariance: c(0.1),
            max_covariance: c(0.1),
        },
        learning_time: c(0.02),
        learn_band: c(0.005),
        min_speed: c(5.0),
        speed_scale: c(60.0),
        acceleration_scale: c(100.0),
        difference_cutoff: c(3.0),
        noise_factor: c(3.0),
    };
    let part = BaselineLearner::new(baseline, obs, c(0.5), ts).unwrap();
    let inputs = raw.iter().map(|r| {
        (
            [x(r, 4, 0.05), x(r, 5, 0.05)],
            [x(r, 6, 60.0), x(r, 7, 60.0)],
        )
    });
    law("baseline", part, inputs, |p, &(t, w)| p.step(t, w))?;

    // short standstill and blocks, so that every stage is reached
    let gyro = GyroParams {
        still_time: c(0.02),
        stuck_samples: 5,
        jump_time: c(0.01),
        confirm_time: c(0.005),
        delay: usize::from(m % 3),
        ..DriveParams::<T>::platform().gyro_default()
    };
    let part = GyroHeading::new(gyro, ts).unwrap();
    let inputs = raw.iter().map(|r| GyroInput {
        rate: (r[0] < 0.8).then(|| x(r, 1, 0.5)),
        odometry_rate: x(r, 2, 0.5),
        forward_rate: x(r, 4, 2.0),
        still: r[3] > 0.0,
        firm: r[5] > -0.3,
    });
    law("gyro heading", part, inputs, |p, i| p.step(i))?;

    // two tones of 50 and 100 Hz, windows of 40 samples, so that windows finish
    let slope = SlopeParams {
        sample_time: ts,
        dither: DitherParams {
            frequencies: [c(50.0), c(100.0)],
            window: c(0.04),
            settle: c(0.005),
            contact_mass: (m % 2 == 0).then(|| c(1.75)),
            ..DitherParams::platform()
        },
        wheel: Wheel {
            radius: c(0.05),
            gear_ratio: c(10.0),
            normal_load: c(13.24),
        },
        motor: *motor,
        observer: ObserverTuning {
            cutoff: obs.cutoff,
            method: obs.method,
            friction_epsilon: c(0.5),
            remove_coulomb: m % 3 == 0,
        },
    };
    let part = SlopeEstimator::new(slope).unwrap();
    let inputs = raw.iter().map(|r| SlopeInput {
        torque: c::<T>(0.02) + x(r, 3, 0.01),
        speed: c::<T>(50.0) + x(r, 4, 1.0),
        gain: x(r, 5, 2.0),
    });
    law("slope estimator", part, inputs, |p, i| p.step(i))?;

    // the bank's own step refuses lane by lane; all or nothing, it is the trait's
    let part = DisturbanceObserverBank::<T, 3>::new(*obs, ts).unwrap();
    let inputs = raw.iter().map(|r| {
        (
            [x(r, 0, 5.0), x(r, 1, 5.0), x(r, 2, 5.0)],
            [x(r, 3, 50.0), x(r, 4, 50.0), x(r, 5, 50.0)],
        )
    });
    law("observer bank", part, inputs, |p, (i, w)| {
        let before = *p;
        let mut torque = [T::zero(); 3];
        if p.step(i, w, &mut torque) {
            Ok(torque)
        } else {
            *p = before;
            Err(Error::NonFinite { name: "sample" })
        }
    })?;
    Ok(())
}

/// Mostly finite values in [−1, 1], sometimes NaN, ±∞, or one whose scaling overflows (in
/// f32 at least).
fn value() -> impl Strategy<Value = f64> {
    prop_oneof![
        24 => -1.0..1.0_f64,
        1 => Just(f64::NAN),
        1 => Just(f64::INFINITY),
        1 => Just(f64::NEG_INFINITY),
        1 => Just(f64::MAX),
        1 => Just(-1e200),
        1 => Just(1e37),
    ]
}

fn samples() -> impl Strategy<Value = Vec<[f64; 8]>> {
    prop::collection::vec(prop::array::uniform8(value()), 1..120)
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn compute_then_commit_equals_step_and_a_refused_sample_changes_nothing(
        raw in samples(),
        m in any::<u8>(),
    ) {
        laws::<f32>(&raw, m)?;
        laws::<f64>(&raw, m)?;
    }
}
