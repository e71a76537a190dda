//! The terrain monitor's step beside the paper's estimator, per control period (one
//! two-wheel robot: both wheels), f64 and f32.
//!
//! ```sh
//! cargo bench --bench terrain -- --warm-up-time 1 --measurement-time 3
//! ```

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use terrain_observer::terrain::{
    MonitorInput, MonitorParams, Reference, ScrubParams, SensorNoise, TerrainClasses,
    TerrainMonitor,
};
use terrain_observer::{DriveParams, Real, TerrainEstimator};

/// A period's inputs: both wheels at 60 rad/s, the left on cement, the right on sand, with a
/// small deterministic wobble.
fn inputs<T: Real>(n: usize) -> Vec<([T; 2], [T; 2])> {
    (0..n)
        .map(|k| {
            let w = 1e-4 * ((k % 17) as f64 - 8.0);
            let t = [0.015 * 0.065 + w, 0.25 * 0.065 + w];
            let s = [60.0 + w * 100.0, 60.0 - w * 100.0];
            (t.map(nalgebra::convert), s.map(nalgebra::convert))
        })
        .collect()
}

fn bench_precision<T: Real>(c: &mut Criterion, name: &str) {
    let drive = DriveParams::<T>::platform();
    let samples = inputs::<T>(4096);
    let mut paper = [TerrainEstimator::new(drive.terrain, &drive.geometry.wheel, drive.sample_time)
        .expect("valid"); 2];
    let mut k = 0usize;
    c.bench_function(&format!("terrain_paper_{name}"), |b| {
        b.iter(|| {
            let (t, s) = samples[k % samples.len()];
            k += 1;
            let l = paper[0]
                .step(black_box(t[0]), black_box(s[0]))
                .expect("finite");
            let r = paper[1]
                .step(black_box(t[1]), black_box(s[1]))
                .expect("finite");
            black_box((l, r))
        })
    });
    let sensors = SensorNoise {
        counts_per_rev: 16384,
        encoder_ratio: T::one(),
        current_noise: nalgebra::convert(5e-3),
    };
    // a skid-steer's scrub term (four wheels of the platform), with a yaw rate each period
    let scrub = ScrubParams {
        rate: nalgebra::convert(0.18),
        limit: nalgebra::convert(0.018),
        inertia: nalgebra::convert(5e-4),
    };
    for (label, reference, scrub) in [
        ("identified", Reference::Identified, None),
        ("relative", Reference::Relative, None),
        ("identified_scrub", Reference::Identified, Some(scrub)),
    ] {
        let p = MonitorParams {
            classes: TerrainClasses::with_medium(),
            scrub,
            ..MonitorParams::from_drive(&drive, sensors, reference)
        };
        let yaw_rate = scrub.map(|_| nalgebra::convert(0.01));
        let mut m = TerrainMonitor::<T, 1>::new(p).expect("valid");
        // past the baseline's learning
        for &(t, s) in samples.iter().cycle().take(3000) {
            m.step(&MonitorInput {
                torque: [t],
                speed: [s],
                acceleration: None,
                yaw_rate,
            })
            .expect("finite");
        }
        let mut k = 0usize;
        c.bench_function(&format!("terrain_monitor_{label}_{name}"), |b| {
            b.iter(|| {
                let (t, s) = samples[k % samples.len()];
                k += 1;
                let input = MonitorInput {
                    torque: [t],
                    speed: [s],
                    acceleration: None,
                    yaw_rate,
                };
                black_box(m.step(black_box(&input)).expect("finite"))
            })
        });
    }
}

fn benches(c: &mut Criterion) {
    bench_precision::<f64>(c, "f64");
    bench_precision::<f32>(c, "f32");
}

criterion_group!(terrain, benches);
criterion_main!(terrain);
