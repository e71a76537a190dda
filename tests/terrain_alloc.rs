//! Zero heap allocation in the terrain monitor's step and the monitored drive's (with the
//! counting allocator of `allocation-counter`):
//! `cargo test --features count-allocations --test terrain_alloc`.
#![cfg(feature = "count-allocations")]

mod common;
use allocation_counter::measure;
use common::sand_and_cement;
use terrain_observer::DriveParams;
use terrain_observer::terrain::{
    MonitorInput, MonitorParams, Reference, ScrubParams, SensorNoise, TerrainMonitor,
};

#[test]
fn the_monitor_step_does_not_allocate() {
    let sensors = SensorNoise {
        counts_per_rev: 4096,
        encoder_ratio: 1.0,
        current_noise: 5e-3,
    };
    for reference in [
        Reference::Identified,
        Reference::Relative,
        Reference::Datasheet,
    ] {
        let p = MonitorParams {
            scrub: Some(ScrubParams {
                rate: 0.16,
                limit: 0.016,
                inertia: 1e-4,
            }),
            ..MonitorParams::from_drive(&DriveParams::<f64>::platform(), sensors, reference)
        };
        let mut m = TerrainMonitor::<f64, 2>::new(p).unwrap();
        let info = measure(|| {
            for k in 0..3000u32 {
                let x = f64::from(k);
                let w = if k % 97 == 0 {
                    f64::NAN
                } else {
                    (x * 1e-3).min(0.5) * 120.0
                };
                let input = MonitorInput {
                    torque: [[1e-3 * (x * 0.37).sin(), 0.016]; 2],
                    speed: [[w, w]; 2],
                    acceleration: if k % 2 == 0 {
                        None
                    } else {
                        Some([[1.0, -1.0]; 2])
                    },
                    yaw_rate: (k % 3 != 0).then(|| 0.05 * (x * 0.01).sin()),
                };
                let _ = std::hint::black_box(m.step(&input));
            }
        });
        assert_eq!(
            info.count_total, 0,
            "{reference:?} allocated {} times",
            info.count_total
        );
    }
}

#[test]
fn the_monitored_drive_step_does_not_allocate() {
    use terrain_observer::{DriveController, DriveInput, MonitoredDrive};
    let sensors = SensorNoise {
        counts_per_rev: 4096,
        encoder_ratio: 1.0,
        current_noise: 5e-3,
    };
    let p = DriveParams::<f64>::platform().robust(sand_and_cement());
    let monitor = MonitorParams::from_drive(&p, sensors, Reference::Relative);
    let mut d = MonitoredDrive::new(DriveController::<f64>::new(p).unwrap(), monitor).unwrap();
    let info = measure(|| {
        for k in 0..3000u32 {
            let x = f64::from(k);
            let w = if k % 97 == 0 {
                f64::NAN
            } else {
                (x * 1e-3).min(0.5) * 120.0
            };
            let input = DriveInput {
                speed_reference: 0.3,
                yaw_rate_reference: 0.0,
                current: [[0.1 + 0.01 * (x * 0.37).sin(), 0.12]],
                speed: [[w, w]],
                supply_voltage: Some(12.0),
                yaw_rate: None,
            };
            let _ = std::hint::black_box(d.step(&input));
        }
    });
    assert_eq!(info.count_total, 0, "allocated {} times", info.count_total);
}
