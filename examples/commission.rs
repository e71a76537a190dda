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
//! cargo run --release --example commission -- --study               # the identification study: 100 robots per motor class
//! cargo run --release --example commission -- --study --robots 20 --first 10000
//! ```
//!
//! With `--study`, `--out DIR` is the folder (default `target/commission`) that receives
//! `accuracy.csv`, the printed table's cells (one row per motor class, friction and sensors),
//! and `fits.csv`, one row per fit and parameter (the truth, the estimate and its standard
//! error; for a refused fit the error it names).

use std::path::PathBuf;

#[path = "shared/ident_study.rs"]
mod ident_study;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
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
        if let Some(e) = fit.refused {
            println!("L: {e} (the value shown is the largest the log allows)");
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

fn main() {
    let args: Args = cli::parse();
    let done = if args.study {
        let out = args
            .out
            .unwrap_or_else(|| PathBuf::from("target/commission"));
        ident_study::run(args.first, args.robots, &out)
    } else {
        let out = args
            .out
            .unwrap_or_else(|| PathBuf::from("target/commission/params.json"));
        single(args.seed, args.cpr, args.noise, out)
    };
    if let Err(e) = done {
        eprintln!("commission: {e}");
        std::process::exit(1);
    }
}
