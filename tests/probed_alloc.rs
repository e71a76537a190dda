//! Zero heap allocation in [`ProbedDrive::step`], on two wheels and on three axles, proven
//! with the counting global allocator of tests/alloc.rs. Run with
//! `cargo test --features count-allocations --test probed_alloc`.
#![cfg(all(feature = "count-allocations", feature = "sim"))]

use allocation_counter::measure;
use terrain_observer::drive::slope::{DitherParams, ProbeParams, ProbePhase};
use terrain_observer::sim::ground::slip_params;
use terrain_observer::{DriveController, DriveInput, DriveParams, ProbedDrive};

/// Samples that visit every path: ordinary, large, zero, NaN and infinite.
fn sample(k: u32) -> f64 {
    match k % 11 {
        0 => f64::NAN,
        1 => f64::INFINITY,
        2 => -1e300,
        3 => 0.0,
        _ => (f64::from(k) * 0.37).sin() * 50.0,
    }
}

/// Runs a probed drive of `N` axles for 20 000 periods inside the counter; (allocations,
/// windows finished, whether it probed).
fn run<const N: usize>() -> (u64, u32, bool) {
    let dp = DriveParams::<f64>::platform().robust(slip_params());
    // short windows, so that several finish inside
    let p = ProbeParams {
        dither: DitherParams {
            frequencies: [100.0, 200.0],
            window: 0.02,
            ..DitherParams::platform()
        },
        hold: 0.0,
        ..ProbeParams::platform()
    };
    let mut d = ProbedDrive::new(DriveController::<f64, N>::new(dp).unwrap(), p).unwrap();
    let (mut finished, mut probing) = (0u32, false);
    let info = measure(|| {
        for k in 0..20_000u32 {
            let (a, b) = (sample(k), sample(k + 3));
            let left = if k > 5_000 { 0.6 } else { 0.3 };
            let input = DriveInput {
                speed_reference: 0.3,
                yaw_rate_reference: 0.0,
                current: [[left, 0.3]; N],
                speed: [[60.0 + if a.is_finite() { a * 0.01 } else { 0.0 }, 60.0]; N],
                supply_voltage: Some(b),
                yaw_rate: None,
            };
            if let Ok(o) = d.step(&input) {
                finished += u32::from(o.probe.finished);
                probing |= o.probe.phase == ProbePhase::Probing;
            }
        }
    });
    (info.count_total, finished, probing)
}

#[test]
fn a_probed_drive_does_not_allocate_per_period_on_one_axle_or_three() {
    // the counter itself works
    assert_eq!(
        measure(|| drop(std::hint::black_box(vec![1u8; 16]))).count_total,
        1
    );
    for (allocations, finished, probing) in [run::<1>(), run::<3>()] {
        assert_eq!(allocations, 0);
        // the samples took the probe through its windows
        assert!(probing && finished > 10, "{finished}");
    }
}
