//! The Bekker–Wong model of `sim::terramechanics` against Wong's closed forms, against the
//! load its sinkage carries under the true circular rim, and against the Janosi–Hanamoto
//! limits; refusals by name; the platform's wheel beside `Ground::SAND`.
//!
//! `cargo test --all-features --test bekker_wong -- --nocapture` prints the figures.
#![cfg(feature = "sim")]

use approx::assert_relative_eq;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use terrain_observer::Error;
use terrain_observer::sim::{BekkerWong, Ground, RigidWheel, RobotParams, SoilParams};

/// Wheels where Bekker's theory is meant to hold (D ≥ 0.5 m), (D, b, W) in m, m, N.
const LARGE: [(f64, f64, f64); 3] = [(1.0, 0.3, 10e3), (1.2, 0.4, 15e3), (0.6, 0.15, 2e3)];

fn soils() -> [SoilParams; 2] {
    [SoilParams::DRY_SAND, SoilParams::SANDY_LOAM]
}

fn wheel(d: f64, b: f64, w: f64) -> RigidWheel {
    RigidWheel {
        diameter: d,
        width: b,
        load: w,
    }
}

/// The platform's wheel: D = 2 r, W the load on one driven wheel, width `b`.
fn platform_wheel(b: f64) -> RigidWheel {
    let p = RobotParams::platform();
    wheel(2.0 * p.wheel_radius, b, p.normal_load())
}

/// Wong's sinkage, written out here: z0 = [3W / ((3 − n)(k_c + b k_φ) √D)]^(2/(2n+1)).
fn wong_sinkage(s: &SoilParams, w: &RigidWheel) -> f64 {
    let k = s.k_c + w.width * s.k_phi;
    (3.0 * w.load / ((3.0 - s.n) * k * w.diameter.sqrt())).powf(2.0 / (2.0 * s.n + 1.0))
}

/// Wong's compaction resistance in W and D.
fn wong_compaction(s: &SoilParams, w: &RigidWheel) -> f64 {
    let (n, k) = (s.n, s.k_c + w.width * s.k_phi);
    let e = (2.0 * n + 2.0) / (2.0 * n + 1.0);
    (3.0 * w.load / w.diameter.sqrt()).powf(e)
        / ((3.0 - n).powf(e) * (n + 1.0) * k.powf(1.0 / (2.0 * n + 1.0)))
}

/// Composite Simpson's rule of `f` over [a, b] with `m` (even) intervals.
fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, m: usize) -> f64 {
    let h = (b - a) / m as f64;
    let mut sum = f(a) + f(b);
    for i in 1..m {
        let x = a + i as f64 * h;
        sum += if i % 2 == 1 { 4.0 } else { 2.0 } * f(x);
    }
    sum * h / 3.0
}

/// The load a rigid wheel sunk `z` carries on its front half under the circular rim, without
/// the closed form's approximations: W(z) = b ∫₀^x0 p(z − (R − √(R² − x²))) dx,
/// x0 = √(D z − z²). The substitution x = x0 sin t removes the root singularity at x0.
fn load_under_circle(s: &SoilParams, w: &RigidWheel, z: f64) -> f64 {
    let r = 0.5 * w.diameter;
    let x0 = (w.diameter * z - z * z).sqrt();
    let law = s.k_c / w.width + s.k_phi;
    let integrand = |t: f64| {
        let x = x0 * t.sin();
        let depth = (z - (r - (r * r - x * x).sqrt())).max(0.0);
        law * depth.powf(s.n) * x0 * t.cos()
    };
    w.width * simpson(integrand, 0.0, core::f64::consts::FRAC_PI_2, 4000)
}

/// The sinkage at which the circular rim carries W (bisection on `load_under_circle`).
fn sinkage_under_circle(s: &SoilParams, w: &RigidWheel) -> f64 {
    let (mut lo, mut hi) = (0.0, 0.5 * w.diameter);
    for _ in 0..80 {
        let mid = 0.5 * (lo + hi);
        if load_under_circle(s, w, mid) < w.load {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[test]
fn the_model_gives_wongs_closed_forms_for_both_soils_and_every_wheel() {
    let wheels = LARGE
        .iter()
        .map(|&(d, b, w)| wheel(d, b, w))
        .chain([0.02, 0.035, 0.05].map(platform_wheel));
    for w in wheels {
        for s in soils() {
            let m = BekkerWong::new(s, w).unwrap();
            let (z, rc) = (wong_sinkage(&s, &w), wong_compaction(&s, &w));
            // within 5 % is the brief; the model is the closed form, so it is far closer
            assert_relative_eq!(m.sinkage(), z, max_relative = 0.05);
            assert_relative_eq!(m.compaction_resistance(), rc, max_relative = 0.05);
            assert_relative_eq!(m.sinkage(), z, max_relative = 1e-12);
            assert_relative_eq!(m.compaction_resistance(), rc, max_relative = 1e-12);
            // the two forms of R_c are one formula
            assert_relative_eq!(
                m.compaction_resistance(),
                m.compaction_resistance_closed_form(),
                max_relative = 1e-12
            );
            // R_c is the work of the rut: b ∫₀^z0 p dz
            let work = w.width
                * simpson(
                    |z| s.pressure(w.width, z).unwrap(),
                    0.0,
                    m.sinkage(),
                    20_000,
                );
            assert_relative_eq!(m.compaction_resistance(), work, max_relative = 1e-6);
        }
    }
}

#[test]
fn the_large_wheels_sit_inside_bekkers_validity_and_the_platform_wheel_does_not() {
    for (d, b, w) in LARGE {
        for s in soils() {
            let m = BekkerWong::new(s, wheel(d, b, w)).unwrap();
            assert!(m.is_within_bekker_validity(), "{} {d} {b} {w}", s.name);
        }
    }
    for b in [0.02, 0.035, 0.05] {
        let m = BekkerWong::new(SoilParams::DRY_SAND, platform_wheel(b)).unwrap();
        assert!(!m.is_within_bekker_validity());
    }
}

#[test]
fn the_closed_form_sinkage_carries_the_load_under_the_true_rim_within_a_few_percent() {
    // The closed form approximates the rim by a parabola and truncates a series; the load
    // integral under the circle says how much that costs. Measured: dry sand 0.4–2.7 %,
    // sandy loam 4.6–5.4 % (the closed form sinks the wheel less than the circle needs).
    println!("soil        D (m)   b (m)   W (N)     z0 (mm)  z_circle (mm)  z0/z_circle");
    for (d, b, w) in LARGE.iter().copied().chain([0.02, 0.035, 0.05].map(|b| {
        let p = platform_wheel(b);
        (p.diameter, p.width, p.load)
    })) {
        for s in soils() {
            let wh = wheel(d, b, w);
            let m = BekkerWong::new(s, wh).unwrap();
            let zc = sinkage_under_circle(&s, &wh);
            let ratio = m.sinkage() / zc;
            println!(
                "{:<10}  {d:<6}  {b:<6}  {w:<8}  {:>7.2}  {:>13.2}  {ratio:.4}",
                s.name,
                1e3 * m.sinkage(),
                1e3 * zc
            );
            let limit = if s.n > 1.0 { 0.03 } else { 0.06 };
            assert!((ratio - 1.0).abs() < limit, "{} {d} {b}: {ratio}", s.name);
            assert!(ratio < 1.0);
        }
    }
}

#[test]
fn the_platform_figures_quoted_for_dry_sand_are_reproduced() {
    // (b, z0, f) as quoted in the docs of `sim::ground`, within 5 %
    for (b, z_doc, f_doc) in [
        (0.020, 21.2e-3, 0.346),
        (0.035, 15.1e-3, 0.292),
        (0.050, 12.1e-3, 0.261),
    ] {
        let m = BekkerWong::new(SoilParams::DRY_SAND, platform_wheel(b)).unwrap();
        assert_relative_eq!(m.sinkage(), z_doc, max_relative = 0.05);
        assert_relative_eq!(m.resistance_coefficient(), f_doc, max_relative = 0.05);
    }
}

#[test]
fn thrust_rises_with_slip_and_stays_below_the_mohr_coulomb_limit() {
    for (d, b, w) in LARGE {
        for base in soils() {
            for k_s in [0.0, 0.5] {
                let s = SoilParams {
                    slip_sinkage: k_s,
                    ..base
                };
                let m = BekkerWong::new(s, wheel(d, b, w)).unwrap();
                let mut last = -f64::INFINITY;
                for i in -200..=200 {
                    let f = m.forces(i as f64 / 200.0).unwrap();
                    let area = b * f.contact_length;
                    let limit = area * s.cohesion + w * s.friction_angle.tan();
                    assert_relative_eq!(f.max_thrust, limit, max_relative = 1e-12);
                    assert!(f.thrust.abs() < limit, "{f:?}");
                    assert!(f.thrust > last, "{f:?}");
                    last = f.thrust;
                }
            }
        }
    }
}

#[test]
fn thrust_at_full_slip_is_wongs_closed_form_and_reaches_the_limit_for_a_stiff_soil() {
    for s in soils() {
        let m = BekkerWong::new(s, wheel(1.0, 0.3, 10e3)).unwrap();
        let (l, k) = (m.contact_length(), s.shear_modulus);
        let h = m.max_thrust() * (1.0 - k / l * (1.0 - (-l / k).exp()));
        assert_relative_eq!(m.forces(1.0).unwrap().thrust, h, max_relative = 1e-12);
        // at small slip, the initial slope H_max l/(2K)
        let ds = 1e-6;
        assert_relative_eq!(
            m.forces(ds).unwrap().thrust / ds,
            m.max_thrust() * l / (2.0 * k),
            max_relative = 1e-4
        );
        // Janosi–Hanamoto's limit: when the displacement dwarfs K, τ → c + p tan φ
        let stiff = SoilParams {
            shear_modulus: 1e-6,
            ..s
        };
        let m = BekkerWong::new(stiff, wheel(1.0, 0.3, 10e3)).unwrap();
        let f = m.forces(1.0).unwrap();
        assert!(f.thrust / f.max_thrust > 0.9999, "{f:?}");
        let tau_max = s.cohesion + 50e3 * s.friction_angle.tan();
        let tau = s.shear_stress(50e3, 20.0 * s.shear_modulus).unwrap();
        assert_relative_eq!(tau, tau_max, max_relative = 1e-8);
        assert!(tau < tau_max);
        assert_eq!(
            s.shear_stress(50e3, -0.01).unwrap(),
            -s.shear_stress(50e3, 0.01).unwrap()
        );
    }
}

#[test]
fn the_burckhardt_conversion_keeps_limit_slope_and_resistance() {
    for s in soils() {
        for b in [0.02, 0.035, 0.05] {
            let m = BekkerWong::new(s, platform_wheel(b)).unwrap();
            let g = m.to_ground();
            g.validate().unwrap();
            let w = m.wheel().load;
            assert_relative_eq!(g.c1 * w, m.max_thrust(), max_relative = 1e-12);
            assert_relative_eq!(
                g.rolling_resistance * w,
                m.compaction_resistance(),
                max_relative = 1e-12
            );
            // the Burckhardt curve lies above the shear curve and within 10 % of c1 of it
            // while 2 c2 |s| ≤ 2
            let s_max = (1.0 / g.c2).min(1.0);
            for i in 1..=100 {
                let slip = s_max * i as f64 / 100.0;
                let mu_jh = m.forces(slip).unwrap().thrust / w;
                let mu_b = g.traction(slip);
                assert!(
                    mu_b >= mu_jh && mu_b - mu_jh < 0.1 * g.c1,
                    "{slip}: {mu_b} {mu_jh}"
                );
            }
        }
    }
}

#[test]
fn the_platform_wheel_beside_the_sand_preset() {
    println!(
        "soil        b (mm)  z0 (mm)  l0 (mm)  R_c (N)  f      c1 = H_max/W  c2 = l0/2K  self-propelled slip  F_x(0.15)/W"
    );
    for s in soils() {
        for b in [0.02, 0.035, 0.05] {
            let m = BekkerWong::new(s, platform_wheel(b)).unwrap();
            let g = m.to_ground();
            let s0 = m.slip_for_pull(0.0);
            let fx = m.longitudinal_force(0.15).unwrap() / m.wheel().load;
            println!(
                "{:<10}  {:>6.0}  {:>7.2}  {:>7.2}  {:>7.3}  {:.3}  {:>12.3}  {:>10.3}  {:>19}  {fx:>11.3}",
                s.name,
                1e3 * b,
                1e3 * m.sinkage(),
                1e3 * m.contact_length(),
                m.compaction_resistance(),
                m.resistance_coefficient(),
                g.c1,
                g.c2,
                s0.map_or("none".to_string(), |v| format!("{v:.3}")),
            );
            if s.name == "dry sand" {
                // sand's f is tenths, like the preset's 0.25; the sand preset's Burckhardt
                // curve (c2 = 4) is stiffer than this shear curve (c2 < 1 with K = 25 mm)
                assert!((0.2..=0.4).contains(&m.resistance_coefficient()));
                assert!(g.c2 < Ground::SAND.c2);
                assert!(g.c1 > Ground::SAND.c1);
            }
        }
    }
    // the shear modulus decides the slip: dry sand, b = 35 mm, K from compact to loose sand
    println!("dry sand, b = 35 mm:  K (mm)  c2 = l0/2K  self-propelled slip");
    let mut last = 0.0;
    for k in [0.005, 0.0075, 0.010, 0.025] {
        let soil = SoilParams {
            shear_modulus: k,
            ..SoilParams::DRY_SAND
        };
        let m = BekkerWong::new(soil, platform_wheel(0.035)).unwrap();
        let s0 = m.slip_for_pull(0.0).unwrap();
        println!(
            "                      {:>6.1}  {:>10.3}  {s0:>19.3}",
            1e3 * k,
            m.to_ground().c2
        );
        assert!(s0 > last);
        last = s0;
    }
    let sand = Ground::SAND;
    println!(
        "Ground::SAND: c1 = {}, c2 = {}, f = {}, self-propelled slip {:.3}",
        sand.c1,
        sand.c2,
        sand.rolling_resistance,
        sand.slip_for(sand.rolling_resistance).unwrap()
    );
}

#[test]
fn bad_inputs_are_refused_by_name() {
    let s = SoilParams::DRY_SAND;
    let w = wheel(1.0, 0.3, 10e3);
    let cases: [(SoilParams, Error); 8] = [
        (SoilParams { n: 0.0, ..s }, Error::NonPositive { name: "n" }),
        (
            SoilParams { n: 3.5, ..s },
            Error::OutOfRange {
                name: "n",
                expected: "in (0, 3)",
            },
        ),
        (
            SoilParams { k_c: -1.0, ..s },
            Error::Negative { name: "k_c" },
        ),
        (
            SoilParams { k_phi: 0.0, ..s },
            Error::NonPositive { name: "k_phi" },
        ),
        (
            SoilParams {
                cohesion: f64::NAN,
                ..s
            },
            Error::NonFinite { name: "cohesion" },
        ),
        (
            SoilParams {
                friction_angle: -0.1,
                ..s
            },
            Error::OutOfRange {
                name: "friction_angle",
                expected: "in [0, π/2)",
            },
        ),
        (
            SoilParams {
                shear_modulus: -0.01,
                ..s
            },
            Error::NonPositive {
                name: "shear_modulus",
            },
        ),
        (
            SoilParams {
                slip_sinkage: -0.5,
                ..s
            },
            Error::Negative {
                name: "slip_sinkage",
            },
        ),
    ];
    for (soil, e) in cases {
        assert_eq!(soil.validate(), Err(e));
        assert_eq!(BekkerWong::new(soil, w), Err(e));
    }
    for (bad, name) in [
        (wheel(0.0, 0.3, 1e4), "diameter"),
        (wheel(1.0, -0.3, 1e4), "width"),
        (wheel(1.0, 0.3, 0.0), "load"),
    ] {
        assert_eq!(BekkerWong::new(s, bad), Err(Error::NonPositive { name }));
    }
    assert_eq!(
        BekkerWong::new(s, wheel(1.0, 0.3, f64::INFINITY)),
        Err(Error::NonFinite { name: "load" })
    );
    // slip sinkage that would bury the axle at full slip
    let digging = SoilParams {
        slip_sinkage: 4.0,
        ..s
    };
    assert_eq!(
        BekkerWong::new(digging, w),
        Err(Error::OutOfRange {
            name: "sinkage",
            expected: "below the wheel's radius"
        })
    );
    let m = BekkerWong::new(s, w).unwrap();
    assert_eq!(
        m.forces(-1.01),
        Err(Error::OutOfRange {
            name: "slip",
            expected: "in [-1, 1]"
        })
    );
    assert_eq!(
        s.pressure(0.0, 0.1),
        Err(Error::NonPositive { name: "width" })
    );
    assert_eq!(
        s.pressure(0.3, -0.1),
        Err(Error::Negative { name: "sinkage" })
    );
    assert_eq!(
        s.shear_stress(-1.0, 0.1),
        Err(Error::Negative { name: "pressure" })
    );
    assert_eq!(
        s.shear_stress(1.0, f64::NAN),
        Err(Error::NonFinite {
            name: "displacement"
        })
    );
}

fn config() -> Config {
    Config {
        cases: 256,
        rng_seed: RngSeed::Fixed(0xbe66e7),
        ..Config::default()
    }
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn any_accepted_wheel_gives_finite_bounded_forces(
        n in 0.1..2.0_f64, k_c in 0.0..60e3_f64, k_phi in 40e3..6e6_f64,
        c in 0.0..20e3_f64, phi in 0.0..0.7_f64, k in 0.005..0.05_f64, k_s in 0.0..1.0_f64,
        d in 0.05..2.0_f64, b in 0.01..0.6_f64, w in 1.0..20e3_f64, slip in -1.0..1.0_f64,
    ) {
        let soil = SoilParams { name: "any", n, k_c, k_phi, cohesion: c, friction_angle: phi, shear_modulus: k, slip_sinkage: k_s };
        if let Ok(m) = BekkerWong::new(soil, wheel(d, b, w)) {
            let f = m.forces(slip).unwrap();
            prop_assert!(f.thrust.is_finite() && f.compaction_resistance.is_finite());
            prop_assert!(f.thrust.abs() <= f.max_thrust);
            prop_assert!(f.compaction_resistance >= 0.0);
            prop_assert!(f.sinkage < 0.5 * d);
            prop_assert!(f.thrust * slip >= 0.0);
        }
    }
}
