//! The terrain monitor under arbitrary and long inputs: it never panics, a refused sample
//! changes nothing, an accepted one gives finite terms with a confidence in [0, 1], and a
//! long run on one ground keeps its verdict; f32 and f64 through one body.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use terrain_observer::terrain::{
    Hold, MonitorInput, MonitorParams, Reference, ScrubParams, SensorNoise, TerrainClasses,
    TerrainMonitor,
};
use terrain_observer::{DriveParams, Real};

fn config() -> Config {
    Config {
        cases: 256,
        rng_seed: RngSeed::Fixed(0x7e44a1),
        ..Config::default()
    }
}

fn monitor<T: Real, const N: usize>(reference: Reference) -> TerrainMonitor<T, N> {
    let sensors = SensorNoise {
        counts_per_rev: 4096,
        encoder_ratio: T::one(),
        current_noise: nalgebra::convert(20e-3),
    };
    let p = MonitorParams {
        classes: TerrainClasses::with_medium(),
        // a skid-steer's scrub (four wheels of the platform, 0.2 m between axles)
        scrub: Some(ScrubParams {
            rate: nalgebra::convert(0.18),
            limit: nalgebra::convert(0.018),
            inertia: nalgebra::convert(5e-4),
        }),
        ..MonitorParams::from_drive(&DriveParams::platform(), sensors, reference)
    };
    TerrainMonitor::new(p).expect("valid settings")
}

/// Mostly physical values, sometimes anything at all.
fn sample() -> impl Strategy<Value = f64> {
    prop_oneof![
        8 => -80.0..80.0_f64,
        1 => prop::num::f64::ANY,
        1 => prop::sample::select(vec![f64::NAN, f64::INFINITY, f64::NEG_INFINITY, f64::MAX, -f64::MAX, 1e-310]),
    ]
}

/// One period of a two-axle robot: torques (scaled to N·m), speeds, maybe accelerations,
/// maybe a yaw rate (scaled to rad/s).
type Period = ([f64; 4], [f64; 4], Option<[f64; 4]>, Option<f64>);

fn period() -> impl Strategy<Value = Period> {
    (
        prop::array::uniform4(sample()),
        prop::array::uniform4(sample()),
        prop::option::of(prop::array::uniform4(sample())),
        prop::option::of(sample()),
    )
        .prop_map(|(t, w, a, y)| (t.map(|x| 1e-3 * x), w, a, y.map(|x| 1e-2 * x)))
}

fn to_input<T: Real>(p: &Period) -> MonitorInput<T, 2> {
    let c = |x: f64| -> T { nalgebra::convert(x) };
    let grid = |v: [f64; 4]| [[c(v[0]), c(v[1])], [c(v[2]), c(v[3])]];
    MonitorInput {
        torque: grid(p.0),
        speed: grid(p.1),
        acceleration: p.2.map(grid),
        yaw_rate: p.3.map(c),
    }
}

fn every_step_is_all_or_nothing<T: Real>(periods: &[Period], reference: Reference) {
    let mut m = monitor::<T, 2>(reference);
    for p in periods {
        let before = m;
        match m.step(&to_input::<T>(p)) {
            Ok(out) => {
                for w in out.wheels.iter().flatten() {
                    assert!(w.coefficient.is_finite() && w.raw.is_finite());
                    assert!(w.standard_error.is_finite() && w.standard_error > T::zero());
                    assert!(w.confidence >= T::zero() && w.confidence <= T::one());
                    assert!(w.class.is_none_or(|k| k < 3));
                }
            }
            Err(_) => assert_eq!(m, before, "a refused sample changed the state"),
        }
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn arbitrary_periods_never_panic_and_refusals_change_nothing(
        periods in prop::collection::vec(period(), 1..60)
    ) {
        for reference in [Reference::Identified, Reference::Relative, Reference::Datasheet] {
            every_step_is_all_or_nothing::<f64>(&periods, reference);
            every_step_is_all_or_nothing::<f32>(&periods, reference);
        }
    }
}

/// 200 s on cement (f = 0.015) with the noise of 4096 counts and 20 mA on the estimate
/// (white, the per-sample spread of the noise model): one verdict, kept.
fn a_long_run_on_one_ground_keeps_its_verdict<T: Real>(reference: Reference) {
    let mut m = monitor::<T, 1>(reference);
    let sigma = m.noise(0).raw;
    let sigma: f64 = nalgebra::try_convert(sigma).expect("finite");
    let noise = Normal::new(0.0, sigma * 0.065).expect("a spread");
    let mut rng = ChaCha8Rng::seed_from_u64(23);
    let mut changes = 0;
    let mut last = None;
    for k in 0..200_000 {
        let t = k as f64 * 1e-3;
        let w = 120.0 * t.min(0.5);
        let tq = 0.015 * 0.065 * (w / 0.5).min(1.0) + noise.sample(&mut rng);
        let c = |x: f64| -> T { nalgebra::convert(x) };
        let out = m
            .step(&MonitorInput {
                torque: [[c(tq), c(tq)]],
                speed: [[c(w), c(w)]],
                acceleration: None,
                yaw_rate: None,
            })
            .expect("finite");
        let l = out.wheels[0][0];
        if t > 2.0 {
            assert_eq!(l.class, Some(0), "at {t} s: {l:?}");
            assert_eq!(l.hold, Hold::None);
        }
        if l.class != last && last.is_some() {
            changes += 1;
        }
        last = l.class;
    }
    assert_eq!(changes, 0);
}

#[test]
fn a_long_run_on_one_ground_keeps_its_verdict_in_both_precisions() {
    for reference in [Reference::Identified, Reference::Relative] {
        a_long_run_on_one_ground_keeps_its_verdict::<f64>(reference);
        a_long_run_on_one_ground_keeps_its_verdict::<f32>(reference);
    }
}
