//! The identification study of `commission -- --study`: motor classes from a coreless winding
//! (τe ≈ 0.03 ms) to the platform's (6.3 ms), mechanical time constants of 20–300 ms, with and
//! without stiction, at three sensor qualities and with the study's drivers (the log holds the
//! commanded voltage, the motor gets the driver's).
//!
//! Robot k (seed k) of a class: the class's datasheet with τm drawn log-uniform in 20–300 ms (J
//! follows), both plant motors drawn from it as in the robustness study (R ±10 %, Kt = Kv ±5 %,
//! B and C ±30 %, J ±10 %), each with a static friction of 1.1–1.5 C and a Stribeck speed of
//! 0.5–2 rad/s when stiction is on; the manoeuvre is `Manoeuvre::for_motor` of the datasheet;
//! the plant runs 10 sub-steps per 1 ms sample.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use terrain_observer::friction::Stribeck;
use terrain_observer::ident::{IdentParams, Identified, Manoeuvre, identify};
use terrain_observer::sim::rig::{perturbed, record_with};
use terrain_observer::sim::{Driver, RobotParams, SensorParams};
use terrain_observer::{Error, MotorParams};

/// A motor class: its name, datasheet (J is set from the drawn τm), rated voltage (V), rated
/// speed (rad/s) and current limit (A).
struct Class {
    name: &'static str,
    motor: MotorParams<f64>,
    rated_voltage: f64,
    current_limit: f64,
}

fn classes() -> [Class; 4] {
    let m = |r: f64, l: f64, k: f64, b: f64, c: f64| MotorParams {
        resistance: r,
        inductance: l,
        back_emf_constant: k,
        torque_constant: k,
        viscous_friction: b,
        coulomb_friction: c,
        inertia: 1.0,
    };
    [
        Class {
            name: "coreless, τe 0.03 ms",
            motor: m(8.0, 0.24e-3, 0.01, 1.7e-7, 0.3e-3),
            rated_voltage: 12.0,
            current_limit: 1.0,
        },
        Class {
            name: "precious-metal, τe 0.1 ms",
            motor: m(2.0, 0.2e-3, 0.02, 1.0e-6, 1.0e-3),
            rated_voltage: 12.0,
            current_limit: 3.0,
        },
        Class {
            name: "gearmotor, τe 0.8 ms",
            motor: m(3.0, 2.4e-3, 0.2, 1.5e-4, 10e-3),
            rated_voltage: 12.0,
            current_limit: 2.0,
        },
        Class {
            name: "platform, τe 6.3 ms",
            motor: MotorParams::platform_motor_1(),
            rated_voltage: 12.0,
            current_limit: 2.0,
        },
    ]
}

/// (counts/rev, current noise A, whether the drivers err as in the robustness study)
const SENSORS: [(u32, f64, bool); 4] = [
    (65536, 1e-3, false),
    (16384, 5e-3, false),
    (4096, 20e-3, false),
    (16384, 5e-3, true),
];

/// (label, field, target |error|) of every fitted parameter.
type Field = fn(&MotorParams<f64>) -> f64;
const FIELDS: [(&str, Field, f64); 6] = [
    ("R", |m| m.resistance, 0.01),
    ("L", |m| m.inductance, 0.2),
    ("Kv", |m| m.back_emf_constant, 0.01),
    ("J", |m| m.inertia, 0.03),
    ("B", |m| m.viscous_friction, 0.1),
    ("C", |m| m.coulomb_friction, 0.1),
];

/// The steady speed of `m` at `v` volts, rad/s.
fn steady_speed(m: &MotorParams<f64>, v: f64) -> f64 {
    (m.torque_constant * v - m.resistance * m.coulomb_friction)
        / (m.resistance * m.viscous_friction + m.torque_constant * m.back_emf_constant)
}

/// The datasheet of robot `k` of `class` (τm drawn), its manoeuvre, the two plant motors,
/// their stick-slip friction and the study's drivers.
struct Draw {
    sheet: MotorParams<f64>,
    manoeuvre: Manoeuvre<f64>,
    plant: [MotorParams<f64>; 2],
    stiction: [Stribeck<f64>; 2],
    driver: Driver,
}

fn draw(class: &Class, k: u64) -> Draw {
    let mut rng = ChaCha8Rng::seed_from_u64(k);
    let tau: f64 = (rng.random_range(20e-3_f64.ln()..300e-3_f64.ln())).exp();
    let mut sheet = class.motor;
    let m = sheet;
    sheet.inertia =
        tau * (m.viscous_friction + m.torque_constant * m.back_emf_constant / m.resistance);
    let rated_speed = steady_speed(&sheet, class.rated_voltage);
    let manoeuvre = Manoeuvre::for_motor(
        &sheet,
        class.rated_voltage,
        rated_speed,
        class.current_limit,
        1e-3,
    )
    .expect("a valid class");
    let plant = [perturbed(sheet, &mut rng), perturbed(sheet, &mut rng)];
    let stiction = plant.map(|p| Stribeck {
        coulomb: p.coulomb_friction,
        static_friction: p.coulomb_friction * rng.random_range(1.1..1.5),
        stribeck_speed: rng.random_range(0.5..2.0),
    });
    let driver = Driver {
        gain: [rng.random_range(0.97..1.03), rng.random_range(0.97..1.03)],
        drop: [rng.random_range(0.0..0.3), rng.random_range(0.0..0.3)],
    };
    Draw {
        sheet,
        manoeuvre,
        plant,
        stiction,
        driver,
    }
}

/// A plant's motor, its fit, and for a refused fit whether the refused parameter's
/// unrefused estimate (the fit with no standard-error limit) was within its target.
type Fitted = (
    MotorParams<f64>,
    Result<Identified<f64>, Error>,
    Option<bool>,
);

/// Whether the fit of `log` without standard-error limits puts `parameter` within its target.
fn unrefused_within(
    params: IdentParams<f64>,
    log: &[terrain_observer::ident::Sample<f64>],
    truth: &MotorParams<f64>,
    parameter: &str,
) -> Option<bool> {
    let relaxed = IdentParams {
        max_relative_error: f64::INFINITY,
        ..params
    };
    let fit = identify(relaxed, log.iter().copied()).ok()?;
    let (_, f, target) = FIELDS.iter().find(|(n, _, _)| match parameter {
        "resistance" => *n == "R",
        "back_emf_constant" => *n == "Kv",
        "inertia" => *n == "J",
        "viscous_friction" => *n == "B",
        "coulomb_friction" => *n == "C",
        _ => false,
    })?;
    Some((f(&fit.motor) / f(truth) - 1.0).abs() <= *target)
}

/// Both plant motors of `d` identified through their manoeuvre.
fn fit_both(
    d: &Draw,
    with_stiction: bool,
    (cpr, noise, drivers): (u32, f64, bool),
    seed: u64,
) -> [Fitted; 2] {
    let robot = RobotParams {
        left_motor: d.plant[0],
        right_motor: d.plant[1],
        ..RobotParams::platform()
    };
    let sensors = SensorParams {
        counts_per_rev: cpr,
        current_noise: noise,
        seed,
        ..SensorParams::default()
    };
    let driver = if drivers { d.driver } else { Driver::IDEAL };
    let stiction = with_stiction.then_some(d.stiction);
    let params = IdentParams::new(d.manoeuvre.sample_time);
    match record_with(&robot, stiction, &d.manoeuvre, sensors, &driver, 10) {
        Ok(logs) => core::array::from_fn(|w| {
            let fit = identify(params, logs[w].iter().copied());
            let within = match fit {
                Err(Error::NotExcited { parameter, .. }) => {
                    unrefused_within(params, &logs[w], &d.plant[w], parameter)
                }
                _ => None,
            };
            (d.plant[w], fit, within)
        }),
        Err(e) => [(d.plant[0], Err(e), None), (d.plant[1], Err(e), None)],
    }
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.sort_by(f64::total_cmp);
    (!v.is_empty()).then(|| v[(v.len() - 1) / 2])
}

/// One row of the table: `fits` of one class, stiction setting and sensor quality.
fn row(label: &str, fits: &[Fitted]) -> String {
    let ok: Vec<(&MotorParams<f64>, &Identified<f64>)> = fits
        .iter()
        .filter_map(|(t, f, _)| f.as_ref().ok().map(|f| (t, f)))
        .collect();
    let l_refused = ok.iter().filter(|(_, f)| f.refused.is_some()).count();
    let mut out = format!("| {label} | {}/{} | {l_refused} |", ok.len(), fits.len());
    for (name, f, target) in FIELDS {
        let rows: Vec<_> = ok
            .iter()
            .filter(|(_, fit)| name != "L" || fit.refused.is_none())
            .collect();
        if rows.is_empty() {
            out += " - |";
            continue;
        }
        let err = |t: &MotorParams<f64>, fit: &Identified<f64>| (f(&fit.motor) / f(t) - 1.0).abs();
        let within = rows.iter().filter(|(t, fit)| err(t, fit) <= target).count();
        let ratio = median(
            rows.iter()
                .filter(|(_, fit)| f(&fit.std_error) > 0.0)
                .map(|(t, fit)| (f(&fit.motor) - f(t)).abs() / f(&fit.std_error))
                .collect(),
        );
        out += &format!(
            " {:.0} % · {:.2} |",
            100.0 * within as f64 / rows.len() as f64,
            ratio.unwrap_or(f64::NAN)
        );
    }
    out
}

/// The CSV rows of `fits` (robot k's two motors at positions 2k and 2k + 1, seed `first` + k):
/// one row per motor and parameter with the truth, the estimate and its standard error (empty
/// for a refused fit, whose error is named instead).
fn fit_rows(
    class: &str,
    with_stiction: bool,
    (cpr, noise, drivers): (u32, f64, bool),
    first: u64,
    fits: &[Fitted],
) -> String {
    let mut out = String::new();
    for (j, (truth, fit, _)) in fits.iter().enumerate() {
        let head = format!(
            "{},{},{cpr},{noise},{drivers},{},{}",
            crate::cli::csv_field(class),
            if with_stiction { "stiction" } else { "coulomb" },
            first + j as u64 / 2,
            if j % 2 == 0 { "left" } else { "right" },
        );
        match fit {
            Ok(f) => {
                for (name, field, _) in FIELDS {
                    out += &format!(
                        "{head},{},,{name},{:e},{:e},{:e}\n",
                        f.refused.is_some(),
                        field(truth),
                        field(&f.motor),
                        field(&f.std_error)
                    );
                }
            }
            Err(e) => {
                out += &format!("{head},,{},,,,\n", crate::cli::csv_field(&e.to_string()));
            }
        }
    }
    out
}

/// The study over `robots` robots per class (seeds `first` on), printed as a Markdown table
/// and written as `accuracy.csv` (one row per class, friction and sensors; the same cells)
/// into `out`.
pub fn run(first: u64, robots: u64, out: &std::path::Path) -> std::io::Result<()> {
    println!(
        "identification study: {robots} robots per class (seeds {first} to {}), both motors each, wheels lifted, Manoeuvre::for_motor, 10 sub-steps per 1 ms sample",
        first + robots - 1
    );
    println!(
        "per parameter: share of fits within target (R, Kv 1 %; J 3 %; B, C 10 %; L 20 % where not refused) · median |error| / standard error\n"
    );
    let header =
        "| class, stiction, counts/rev, noise | fits | L refused | R | L | Kv | J | B | C |";
    println!("{header}");
    println!("|---|---|---|---|---|---|---|---|---|");
    let mut table = vec![header.to_string()];
    let bar = crate::cli::progress(4 * 2 * SENSORS.len() as u64, "conditions");
    let mut refusals: Vec<(String, String, usize, usize)> = Vec::new();
    let mut per_fit = String::from(
        "class,friction,counts_per_rev,noise_a,drivers,seed,motor,refused_l,error,parameter,truth,estimate,std_error\n",
    );
    for class in classes() {
        let draws: Vec<Draw> = (first..first + robots).map(|k| draw(&class, k)).collect();
        let top = draws
            .iter()
            .map(|d| steady_speed(&d.sheet, d.manoeuvre.amplitude))
            .fold(0.0_f64, f64::max);
        for with_stiction in [false, true] {
            for sensors in SENSORS {
                let fits: Vec<Fitted> = draws
                    .par_iter()
                    .enumerate()
                    .flat_map_iter(|(j, d)| fit_both(d, with_stiction, sensors, first + j as u64))
                    .collect();
                let (cpr, noise, drivers) = sensors;
                let label = format!(
                    "{}, {}, {cpr}, {:.0} mA{}",
                    class.name,
                    if with_stiction { "stiction" } else { "Coulomb" },
                    noise * 1e3,
                    if drivers { ", drivers off" } else { "" }
                );
                per_fit += &fit_rows(class.name, with_stiction, sensors, first, &fits);
                let line = row(&label, &fits);
                bar.suspend(|| println!("{line}"));
                table.push(line);
                bar.inc(1);
                // refusals grouped by what they name: (count, of which the unrefused
                // estimate was within its target)
                for (_, f, within) in &fits {
                    if let Err(e) = f {
                        let e = e.to_string();
                        let i = refusals.iter().position(|r| r.0 == label && r.1 == e);
                        let i = i.unwrap_or_else(|| {
                            refusals.push((label.clone(), e, 0, 0));
                            refusals.len() - 1
                        });
                        refusals[i].2 += 1;
                        refusals[i].3 += usize::from(*within == Some(true));
                    }
                }
            }
        }
        bar.suspend(|| {
            eprintln!(
                "  {}: top speed of the manoeuvre up to {top:.0} rad/s",
                class.name
            )
        });
    }
    bar.finish_and_clear();
    let total: usize = refusals.iter().map(|r| r.2).sum();
    println!(
        "\nrefused fits: {total} (count, of which the refused parameter's unrefused estimate was within its target)"
    );
    for (label, e, n, within) in &refusals {
        println!("  {label}: {n} ({within}): {e}");
    }
    // the table's cells as CSV
    std::fs::create_dir_all(out)?;
    let mut csv = String::new();
    for line in &table {
        let cells: Vec<String> = line
            .trim_matches('|')
            .split('|')
            .map(|c| crate::cli::csv_field(c.trim()))
            .collect();
        csv += &cells.join(",");
        csv.push('\n');
    }
    std::fs::write(out.join("accuracy.csv"), csv)?;
    std::fs::write(out.join("fits.csv"), per_fit)?;
    eprintln!("wrote accuracy.csv and fits.csv to {}", out.display());
    Ok(())
}
