//! Bekker's compaction resistance of a rigid wheel on dry sand, in Wong's closed forms,
//! against the numbers quoted in the `sim::ground` module docs and the sand preset's f.
#![cfg(feature = "sim")]

use approx::assert_relative_eq;
use terrain_observer::sim::{Ground, RobotParams};

/// Wong's Bekker constants for dry sand (Land Locomotion Lab.), in SI units.
const N: f64 = 1.1;
/// k_c, N/m^(n+1) (0.99 kN/m^(n+1)).
const K_C: f64 = 0.99e3;
/// k_φ, N/m^(n+2) (1528.43 kN/m^(n+2)).
const K_PHI: f64 = 1528.43e3;

/// Sinkage z0 (m) of a rigid wheel of diameter `d` (m) and width `b` (m) under load `w` (N):
/// z0 = [3W / ((3 − n)(k_c + b k_φ) √D)]^(2/(2n+1)).
fn sinkage(w: f64, d: f64, b: f64) -> f64 {
    (3.0 * w / ((3.0 - N) * (K_C + b * K_PHI) * d.sqrt())).powf(2.0 / (2.0 * N + 1.0))
}

/// Compaction resistance from the sinkage: R_c = b (k_c/b + k_φ) z0^(n+1)/(n+1).
fn compaction_from_sinkage(z0: f64, b: f64) -> f64 {
    b * (K_C / b + K_PHI) * z0.powf(N + 1.0) / (N + 1.0)
}

/// Compaction resistance in Wong's combined form:
/// R_c = (3W/√D)^((2n+2)/(2n+1)) / ((3 − n)^((2n+2)/(2n+1)) (n+1) (k_c + b k_φ)^(1/(2n+1))).
fn compaction_combined(w: f64, d: f64, b: f64) -> f64 {
    let e = (2.0 * N + 2.0) / (2.0 * N + 1.0);
    (3.0 * w / d.sqrt()).powf(e)
        / ((3.0 - N).powf(e) * (N + 1.0) * (K_C + b * K_PHI).powf(1.0 / (2.0 * N + 1.0)))
}

#[test]
fn bekker_compaction_resistance_of_dry_sand_supports_the_sand_coefficient() {
    let platform = RobotParams::platform();
    let w = platform.normal_load();
    let d = 2.0 * platform.wheel_radius;
    // the load and diameter the docs use: 13.24 N per driven wheel, D = 0.1 m
    assert_relative_eq!(w, 13.24, max_relative = 1e-3);
    assert_relative_eq!(d, 0.1, max_relative = 1e-12);

    // (b, z0, f) as quoted in the module docs of `sim::ground`
    let quoted = [
        (0.020, 21.2e-3, 0.346),
        (0.035, 15.1e-3, 0.292),
        (0.050, 12.1e-3, 0.261),
    ];
    let mut f_range = (f64::INFINITY, f64::NEG_INFINITY);
    for (b, z_doc, f_doc) in quoted {
        let z0 = sinkage(w, d, b);
        let rc = compaction_from_sinkage(z0, b);
        // the two forms of R_c are one formula
        assert_relative_eq!(rc, compaction_combined(w, d, b), max_relative = 1e-12);
        let f = rc / w;
        assert_relative_eq!(z0, z_doc, max_relative = 0.05);
        assert_relative_eq!(f, f_doc, max_relative = 0.05);
        // the wheel sinks a large fraction of its radius (24–42 %), but less than half of it
        assert!(z0 < 0.5 * platform.wheel_radius, "b = {b}: z0 = {z0}");
        f_range = (f_range.0.min(f), f_range.1.max(f));
    }
    // a wider wheel sinks less and meets less resistance
    assert!(sinkage(w, d, 0.05) < sinkage(w, d, 0.02));

    // the docs' claim: Bekker gives f ≈ 0.26–0.35 for b = 50–20 mm, and the sand preset's
    // f = 0.25 lies with that range inside [0.2, 0.4] (not in the thousandths)
    assert!(f_range.0 > 0.25 && f_range.1 < 0.36, "{f_range:?}");
    let f_sand = Ground::SAND.rolling_resistance;
    for f in [f_range.0, f_range.1, f_sand] {
        assert!((0.2..=0.4).contains(&f), "{f}");
    }
}
