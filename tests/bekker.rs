//! `sim::terramechanics::BekkerWong` against numbers worked out apart from the crate: Wong's
//! closed forms for a rigid wheel (Bekker's pressure–sinkage law, Janosi–Hanamoto shear)
//! evaluated with the soil constants of Wong's table, and the figures the `sim::ground`
//! module docs quote for the platform's wheel on dry sand.
//!
//! ```text
//! z0  = [3W / ((3 − n)(k_c + b k_φ) √D)]^(2/(2n+1))     sinkage, m
//! R_c = (k_c + b k_φ) z0^(n+1) / (n+1)                   compaction resistance, N
//! f   = R_c / W,   l0 = √(D z0),   H_max = b l0 c + W tan φ
//! ```
//!
//! The expected values below were evaluated once in double precision from these formulas
//! and the constants in the comments; the test holds the model to them, not to a second
//! copy of its own code.
#![cfg(feature = "sim")]

use approx::assert_relative_eq;
use terrain_observer::sim::{BekkerWong, Ground, RigidWheel, SoilParams};

/// Every expected value to this relative accuracy (the powers' last bits).
const TIGHT: f64 = 1e-9;

/// One wheel on one soil and the model's five figures for it.
struct Case {
    soil: SoilParams,
    wheel: RigidWheel,
    /// z0, m
    sinkage: f64,
    /// R_c, N
    compaction: f64,
    /// f = R_c / W
    coefficient: f64,
    /// l0, m
    contact: f64,
    /// H_max, N
    max_thrust: f64,
}

/// Dry sand (n = 1.1, k_c = 0.99 kN/m^(n+1), k_φ = 1528.43 kN/m^(n+2), c = 1.04 kPa,
/// φ = 28°) under a 0.1 m wheel carrying 13.24 N, 20, 35 and 50 mm wide; sandy loam
/// (n = 0.7, k_c = 5.27 kN/m^(n+1), k_φ = 1515.04 kN/m^(n+2), c = 1.72 kPa, φ = 29°)
/// under a 1 m, 0.3 m wide wheel carrying 10 kN.
fn cases() -> [Case; 4] {
    let sand = |b, sinkage, compaction, coefficient, contact, max_thrust| Case {
        soil: SoilParams::DRY_SAND,
        wheel: RigidWheel {
            diameter: 0.1,
            width: b,
            load: 13.24,
        },
        sinkage,
        compaction,
        coefficient,
        contact,
        max_thrust,
    };
    [
        sand(
            0.020,
            2.116952891467754e-2,
            4.580279083278051,
            3.459425289484933e-1,
            4.601035635014963e-2,
            7.996848287281091,
        ),
        sand(
            0.035,
            1.504826491842858e-2,
            3.861709123736515,
            2.916698733939966e-1,
            3.879209316140157e-2,
            8.451865066272996,
        ),
        sand(
            0.050,
            1.208248730538612e-2,
            3.460306096381168,
            2.613524241979734e-1,
            3.475987241833048e-2,
            8.847346240951163,
        ),
        Case {
            soil: SoilParams::SANDY_LOAM,
            wheel: RigidWheel {
                diameter: 1.0,
                width: 0.3,
                load: 1e4,
            },
            sinkage: 5.136901182293198e-2,
            compaction: 1.738982065294384e3,
            coefficient: 1.738982065294384e-1,
            contact: 2.266473291767013e-1,
            max_thrust: 5.660040536382868e3,
        },
    ]
}

#[test]
fn the_model_gives_wongs_figures_worked_out_apart_from_it() {
    for case in cases() {
        let m = BekkerWong::new(case.soil, case.wheel).unwrap();
        let name = (case.soil.name, case.wheel.width);
        assert_relative_eq!(m.sinkage(), case.sinkage, max_relative = TIGHT);
        assert_relative_eq!(
            m.compaction_resistance(),
            case.compaction,
            max_relative = TIGHT
        );
        assert_relative_eq!(
            m.compaction_resistance_closed_form(),
            case.compaction,
            max_relative = TIGHT
        );
        assert_relative_eq!(
            m.resistance_coefficient(),
            case.coefficient,
            max_relative = TIGHT
        );
        assert_relative_eq!(m.contact_length(), case.contact, max_relative = TIGHT);
        assert_relative_eq!(m.max_thrust(), case.max_thrust, max_relative = TIGHT);
        // a wheel rolling freely on the soil meets its compaction resistance alone
        let rolling = m.forces(0.0).unwrap();
        assert_relative_eq!(
            rolling.compaction_resistance,
            case.compaction,
            max_relative = TIGHT
        );
        assert!(rolling.thrust.abs() < 1e-12 * case.max_thrust, "{name:?}");
    }
}

#[test]
fn the_platform_wheel_on_dry_sand_has_the_docs_figures_and_brackets_the_sand_preset() {
    // (b, z0, f) as the `sim::ground` docs quote them (three figures)
    let quoted = [
        (0.020, 21.2e-3, 0.346),
        (0.035, 15.1e-3, 0.292),
        (0.050, 12.1e-3, 0.261),
    ];
    let mut f_range = (f64::INFINITY, f64::NEG_INFINITY);
    for (b, z_doc, f_doc) in quoted {
        let wheel = RigidWheel {
            diameter: 0.1,
            width: b,
            load: 13.24,
        };
        let m = BekkerWong::new(SoilParams::DRY_SAND, wheel).unwrap();
        assert_relative_eq!(m.sinkage(), z_doc, max_relative = 5e-3);
        assert_relative_eq!(m.resistance_coefficient(), f_doc, max_relative = 5e-3);
        // the wheel sinks a large fraction of its radius, but less than half of it
        assert!(m.sinkage() < 0.5 * 0.05, "b = {b}: z0 = {}", m.sinkage());
        let f = m.resistance_coefficient();
        f_range = (f_range.0.min(f), f_range.1.max(f));
    }
    // Bekker gives f ≈ 0.26–0.35 for b = 50–20 mm, and the sand preset's f lies with that
    // range inside [0.2, 0.4] (not in the thousandths)
    assert!(f_range.0 > 0.25 && f_range.1 < 0.36, "{f_range:?}");
    let f_sand = Ground::SAND.rolling_resistance;
    for f in [f_range.0, f_range.1, f_sand] {
        assert!((0.2..=0.4).contains(&f), "{f}");
    }
}
