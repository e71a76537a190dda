//! Commissioning: identify both motors of a simulated robot whose motors are off their
//! datasheet, from the manoeuvre of `terrain_observer::ident::Manoeuvre` run with the wheels
//! lifted, and write the controller's settings with the identified motors.
//!
//! The plant's motors are drawn as in the robustness study (`sim::rig::perturbed`: R ±10 %,
//! Kt = Kv ±5 %, B and C ±30 %, J ±10 %) from seed `--seed K` (the study's case K has the same
//! motors); the sensors have 16384 counts per revolution and 5 mA of current noise unless
//! `--cpr` and `--noise` say otherwise; the drivers are exact (the log holds the voltage the
//! motor gets).
//!
//! ```sh
//! cargo run --release --example commission                          # seed 0, writes target/commission/params.json
//! cargo run --release --example commission -- --seed 3 --out my.json
//! cargo run --release --example commission -- --study               # the accuracy table over 100 robots
//! cargo run --release --example commission -- --study --robots 100 --first 100000
//! cargo run --release --example commission -- --study --out docs/figures/commission
//! ```
//!
//! With `--study`, `--out DIR` is the folder (default `target/commission`) that receives
//! `accuracy.csv` (per condition and parameter: the fits, the median and 90 % of |error| in %,
//! the median of |error| / standard error) and `errors.png` (the same medians and 90 % per
//! parameter, one colour per condition).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use plotters::prelude::*;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use terrain_observer::ident::{IdentParams, Identified, Manoeuvre, identify};
use terrain_observer::sim::rig::{perturbed_platform, record};
use terrain_observer::sim::{Driver, RobotParams, SensorParams};
use terrain_observer::{DriveParams, Error, Geometry, MotorParams};

mod cli;
mod shared;

/// Commissioning: identify both motors of a simulated robot from the manoeuvre run with the
/// wheels lifted and write the controller's settings; with --study, the identification's
/// accuracy over many robots and sensor qualities.
#[derive(clap::Parser)]
#[command(name = "commission", version)]
struct Args {
    /// The robot: its motors are those of the robustness study's case K
    #[arg(long, value_name = "K", default_value_t = 0)]
    seed: u64,
    /// The encoders' counts per motor revolution
    #[arg(long, value_name = "N", default_value_t = 16384,
          value_parser = clap::value_parser!(u32).range(1..))]
    cpr: u32,
    /// The current sensors' noise (standard deviation), A
    #[arg(long, value_name = "A", default_value_t = 5e-3, value_parser = cli::non_negative,
          allow_negative_numbers = true)]
    noise: f64,
    /// The parameters file to write [default: target/commission/params.json]; with --study
    /// the folder of its table and figure [default: target/commission]
    #[arg(long, value_name = "PATH")]
    out: Option<PathBuf>,
    /// Run the identification-accuracy study instead of commissioning one robot
    #[arg(long)]
    study: bool,
    /// The study's number of robots
    #[arg(long, value_name = "N", default_value_t = 100,
          value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    robots: u64,
    /// The study's first robot (its seed); the robots are K, K+1, …
    #[arg(long, value_name = "K", default_value_t = 0,
          value_parser = clap::value_parser!(u64).range(..=u64::from(u32::MAX)))]
    first: u64,
}

/// The robot of seed `k`: the platform with both motors perturbed (left, then right), and
/// the motor drivers the study's case `k` draws next (gain ±3 %, a drop of 0–0.3 V).
fn robot_and_driver(k: u64) -> (RobotParams, Driver) {
    let mut rng = ChaCha8Rng::seed_from_u64(k);
    let r = perturbed_platform(&mut rng);
    let driver = Driver {
        gain: [rng.random_range(0.97..1.03), rng.random_range(0.97..1.03)],
        drop: [rng.random_range(0.0..0.3), rng.random_range(0.0..0.3)],
    };
    (r, driver)
}

fn robot(k: u64) -> RobotParams {
    robot_and_driver(k).0
}

/// Both motors of `robot` identified from the manoeuvre with sensors of `cpr` counts per
/// revolution and `noise` A of current noise (seed `seed`).
fn commission(
    robot: &RobotParams,
    driver: &Driver,
    cpr: u32,
    noise: f64,
    seed: u64,
) -> [Result<Identified<f64>, Error>; 2] {
    let man = Manoeuvre::platform();
    let params = IdentParams::new(man.sample_time);
    let sensors = SensorParams {
        counts_per_rev: cpr,
        current_noise: noise,
        seed,
        ..SensorParams::default()
    };
    match record(robot, &man, sensors, driver, 1) {
        Ok([l, r]) => [identify(params, l), identify(params, r)],
        Err(e) => [Err(e), Err(e)],
    }
}

/// One field of a motor.
type Field = fn(&MotorParams<f64>) -> f64;

/// A plant's motor and its fit.
type Fitted = (MotorParams<f64>, Result<Identified<f64>, Error>);

/// (label, field) of every fitted parameter.
const FIELDS: [(&str, Field); 7] = [
    ("R", |m| m.resistance),
    ("L", |m| m.inductance),
    ("Kv", |m| m.back_emf_constant),
    ("Kt", |m| m.torque_constant),
    ("J", |m| m.inertia),
    ("B", |m| m.viscous_friction),
    ("C", |m| m.coulomb_friction),
];

fn single(seed: u64, cpr: u32, noise: f64, out: PathBuf) -> std::io::Result<()> {
    let robot = robot(seed);
    let sheets = [
        MotorParams::platform_motor_1(),
        MotorParams::platform_motor_2(),
    ];
    let truth = [robot.left_motor, robot.right_motor];
    let man = Manoeuvre::<f64>::platform();
    println!(
        "commissioning: robot of seed {seed}, wheels lifted, {cpr} counts/rev, {:.0} mA current noise",
        noise * 1e3
    );
    println!(
        "manoeuvre: steps of {:.0}, {:.0}, {:.0} V ({:.1} s each), a ramp to {:.0} V over {:.1} s, {:.0} V, {:.0} V, a reversal step to {:.0} V, a coast; {:.1} s at {:.0} Hz",
        man.amplitude / 3.0,
        2.0 * man.amplitude / 3.0,
        man.amplitude,
        man.step_time,
        -man.amplitude,
        man.ramp_time,
        -man.amplitude,
        -man.amplitude / 3.0,
        man.amplitude / 3.0,
        man.duration(),
        1.0 / man.sample_time
    );
    let fits = commission(&robot, &Driver::IDEAL, cpr, noise, seed);
    let mut motors = sheets;
    for (w, (fit, name)) in fits.iter().zip(["left", "right"]).enumerate() {
        let fit = match fit {
            Ok(f) => f,
            Err(e) => {
                eprintln!("{name} motor: {e}");
                std::process::exit(1);
            }
        };
        motors[w] = fit.motor;
        println!(
            "\n{name} motor ({} samples; residual {:.2} mV, {:.3} mN·m)",
            fit.samples,
            fit.residual_rms[0] * 1e3,
            fit.residual_rms[1] * 1e3
        );
        println!(
            "{:<4} {:>12} {:>12} {:>8} {:>12} {:>8} {:>10}",
            "", "true", "datasheet", "error", "identified", "error", "std err"
        );
        for (label, f) in FIELDS {
            let (t, d, i, s) = (
                f(&truth[w]),
                f(&sheets[w]),
                f(&fit.motor),
                f(&fit.std_error),
            );
            println!(
                "{label:<4} {t:>12.5e} {d:>12.5e} {:>+7.2}% {i:>12.5e} {:>+7.2}% {:>9.2}%",
                100.0 * (d / t - 1.0),
                100.0 * (i / t - 1.0),
                100.0 * s / i.abs()
            );
        }
    }
    let params = DriveParams::new(Geometry::platform(), motors[0], motors[1], 1e-3)
        .expect("identified motors are valid");
    let cannot = |e: std::io::Error| {
        std::io::Error::new(e.kind(), format!("cannot write {}: {e}", out.display()))
    };
    if let Some(dir) = out.parent() {
        std::fs::create_dir_all(dir).map_err(cannot)?;
    }
    let json = serde_json::to_string_pretty(&params).map_err(std::io::Error::other)?;
    std::fs::write(&out, json).map_err(cannot)?;
    println!(
        "\nwrote {} (DriveParams<f64> with the identified motors)",
        out.display()
    );
    Ok(())
}

fn quantile(sorted: &[f64], p: f64) -> f64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

fn study(first: u64, robots: u64, out: &Path) -> Result<(), Box<dyn std::error::Error>> {
    // (counts/rev, current noise, whether the drivers err as in the robustness study)
    let conditions: [(u32, f64, bool); 6] = [
        (16384, 5e-3, false),
        (65536, 1e-3, false),
        (4096, 5e-3, false),
        (16384, 20e-3, false),
        (4096, 20e-3, false),
        (16384, 5e-3, true),
    ];
    println!(
        "identification accuracy: {robots} robots (seeds {first} to {}), both motors each, wheels lifted, the platform manoeuvre",
        first + robots - 1
    );
    println!("|error| of each parameter against the plant's: median / 90 %, in %\n");
    let mut header = "| counts/rev, noise | fits |".to_string();
    let mut rule = "|---|---|".to_string();
    for (label, _) in FIELDS {
        header += &format!(" {label} |");
        rule += "---|";
    }
    println!("{header}\n{rule}");
    let mut ratios = Vec::new();
    let bar = cli::progress(conditions.len() as u64 * robots, "robots");
    let mut csv = String::from(
        "counts_per_rev,current_noise_a,drivers_off,fits,motors,parameter,median_abs_error_pct,p90_abs_error_pct,median_error_over_std_err\n",
    );
    let mut errors: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for (cpr, noise, drivers) in conditions {
        let results: Vec<Fitted> = (first..first + robots)
            .into_par_iter()
            .flat_map_iter(|k| {
                let (r, d) = robot_and_driver(k);
                let d = if drivers { d } else { Driver::IDEAL };
                let [a, b] = commission(&r, &d, cpr, noise, k);
                bar.inc(1);
                [(r.left_motor, a), (r.right_motor, b)]
            })
            .collect();
        let ok: Vec<(MotorParams<f64>, Identified<f64>)> = results
            .iter()
            .filter_map(|(t, f)| f.as_ref().ok().map(|f| (*t, *f)))
            .collect();
        let failed: Vec<String> = results
            .iter()
            .filter_map(|(_, f)| f.as_ref().err().map(|e| e.to_string()))
            .collect();
        let mut row = format!(
            "| {cpr}, {:.0} mA{} | {}/{} |",
            noise * 1e3,
            if drivers { ", drivers off" } else { "" },
            ok.len(),
            results.len()
        );
        let mut spread = Vec::new();
        for (label, f) in FIELDS {
            let mut e: Vec<f64> = ok
                .iter()
                .map(|(t, fit)| 100.0 * (f(&fit.motor) / f(t) - 1.0).abs())
                .collect();
            e.sort_by(f64::total_cmp);
            if e.is_empty() {
                row += " - |";
                spread.push((f64::NAN, f64::NAN));
            } else {
                row += &format!(" {:.2} / {:.2} |", quantile(&e, 0.5), quantile(&e, 0.9));
                spread.push((quantile(&e, 0.5), quantile(&e, 0.9)));
            }
            let mut r: Vec<f64> = ok
                .iter()
                .filter(|(_, fit)| f(&fit.std_error) > 0.0)
                .map(|(t, fit)| (f(&fit.motor) - f(t)).abs() / f(&fit.std_error))
                .collect();
            r.sort_by(f64::total_cmp);
            let or_empty = |v: &[f64], p: f64| {
                if v.is_empty() {
                    String::new()
                } else {
                    quantile(v, p).to_string()
                }
            };
            let _ = writeln!(
                csv,
                "{cpr},{noise},{drivers},{},{},{label},{},{},{}",
                ok.len(),
                results.len(),
                or_empty(&e, 0.5),
                or_empty(&e, 0.9),
                or_empty(&r, 0.5)
            );
        }
        errors.push((
            format!(
                "{cpr}, {:.0} mA{}",
                noise * 1e3,
                if drivers { ", drivers off" } else { "" }
            ),
            spread,
        ));
        bar.suspend(|| println!("{row}"));
        // how the standard errors compare with the errors (median of |error| / std err)
        let mut ratio = String::new();
        for (label, f) in FIELDS {
            let mut r: Vec<f64> = ok
                .iter()
                .filter(|(_, fit)| f(&fit.std_error) > 0.0)
                .map(|(t, fit)| (f(&fit.motor) - f(t)).abs() / f(&fit.std_error))
                .collect();
            r.sort_by(f64::total_cmp);
            if !r.is_empty() {
                ratio += &format!(" {label} {:.2}", quantile(&r, 0.5));
            }
        }
        ratios.push(format!(
            "{cpr}, {:.0} mA{}:{ratio}",
            noise * 1e3,
            if drivers { ", drivers off" } else { "" }
        ));
        bar.suspend(|| {
            for f in failed.iter().take(3) {
                eprintln!("  refused: {f}");
            }
        });
    }
    bar.finish_and_clear();
    println!("\n|error| / standard error, median:");
    for r in ratios {
        println!("  {r}");
    }
    std::fs::create_dir_all(out)?;
    std::fs::write(out.join("accuracy.csv"), csv)?;
    plot_errors(&out.join("errors.png"), robots, &errors)?;
    eprintln!("accuracy.csv and errors.png written to {}", out.display());
    Ok(())
}

/// The figure of the study: per parameter and condition the median |error| (a dot) and its
/// 90 % (the top of the bar), in %, on a log scale.
fn plot_errors(path: &Path, robots: u64, errors: &[(String, Vec<(f64, f64)>)]) -> shared::Plot {
    shared::register_font()?;
    let root = BitMapBackend::new(path, (1200, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let (root, key) = root.split_horizontally(960);
    let values = errors
        .iter()
        .flat_map(|(_, s)| s.iter().flat_map(|&(m, p)| [m, p]))
        .filter(|x| x.is_finite() && *x > 0.0);
    let lo = values.clone().fold(f64::INFINITY, f64::min).max(1e-3);
    let hi = values.fold(0.0, f64::max).max(lo * 10.0);
    let (lo, hi) = (
        10f64.powf(lo.log10().floor()),
        10f64.powf(hi.log10().ceil()),
    );
    let n = FIELDS.len();
    let mut c = ChartBuilder::on(&root)
        .caption(
            format!(
                "Identification error against the plant, {robots} robots × 2 motors: median (dot) to 90 % (bar top)"
            ),
            ("sans-serif", 20),
        )
        .margin(12)
        .x_label_area_size(44)
        .y_label_area_size(72)
        .build_cartesian_2d(-0.5..n as f64 - 0.5, (lo..hi).log_scale())?;
    c.configure_mesh()
        .disable_x_mesh()
        .x_labels(n)
        .x_label_formatter(&|x| {
            let i = x.round();
            if (x - i).abs() < 1e-6 && i >= 0.0 && (i as usize) < n {
                FIELDS[i as usize].0.to_string()
            } else {
                String::new()
            }
        })
        .y_label_formatter(&|y| format!("{y} %"))
        .x_desc("parameter")
        .y_desc("|error| [%] (log scale)")
        .label_style(("sans-serif", 18))
        .draw()?;
    let width = 0.8 / errors.len().max(1) as f64;
    for (j, (label, spread)) in errors.iter().enumerate() {
        let color = shared::PALETTE[j % shared::PALETTE.len()];
        let x = |i: usize| i as f64 - 0.4 + width * (j as f64 + 0.5);
        let shown: Vec<(usize, f64, f64)> = spread
            .iter()
            .enumerate()
            .filter(|(_, (m, p))| m.is_finite() && p.is_finite())
            .map(|(i, &(m, p))| (i, m.max(lo), p.max(lo)))
            .collect();
        c.draw_series(shown.iter().map(|&(i, m, p)| {
            PathElement::new(vec![(x(i), m), (x(i), p)], color.stroke_width(5))
        }))?;
        c.draw_series(
            shown
                .iter()
                .map(|&(i, m, _)| Circle::new((x(i), m), 5, color.filled())),
        )?;
        key.draw(&Circle::new((16, 60 + 28 * j as i32), 6, color.filled()))?;
        key.draw(&Text::new(
            label.as_str(),
            (30, 51 + 28 * j as i32),
            ("sans-serif", 17).into_font(),
        ))?;
    }
    key.draw(&Text::new(
        "counts/rev, noise",
        (8, 20),
        ("sans-serif", 17).into_font(),
    ))?;
    root.present()?;
    Ok(())
}

fn main() {
    let args: Args = cli::parse();
    let done = if args.study {
        let out = args
            .out
            .unwrap_or_else(|| PathBuf::from("target/commission"));
        study(args.first, args.robots, &out)
    } else {
        let out = args
            .out
            .unwrap_or_else(|| PathBuf::from("target/commission/params.json"));
        single(args.seed, args.cpr, args.noise, out).map_err(Into::into)
    };
    if let Err(e) = done {
        eprintln!("commission: {e}");
        std::process::exit(1);
    }
}
