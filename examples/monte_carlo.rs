//! The robustness study: the sand scenario under what a real robot gets wrong, every case
//! run in every mode, on every core (rayon).
//!
//! Each case draws, from its own seeded stream:
//! - the plant's motors against their datasheet, per wheel: R ±10 %, Kt = Kv ±5 %, B and
//!   Coulomb C ±30 %, J ±10 % (the controller's nominal motors are always the datasheet:
//!   `MotorParams::platform_motor_1/2`);
//! - the motor drivers, per wheel: voltage gain ±3 %, a drop of 0–0.3 V;
//! - the plant's wheels, per wheel: the normal load ×0.9–1.1 and the radius ×0.99–1.01
//!   (`sim::WheelScales`; the controller keeps the nominal load and radius), drawn by
//!   `shared::draw_wheels` from a stream of their own (the case's seed on ChaCha8 stream 1),
//!   so the draws below are those of a run without them;
//! - the ground: sand f 0.15–0.35, c1 0.4–0.7, c2 2–8; cement f 0.01–0.03 (the controller's
//!   gains were tuned on the presets `Ground::SAND` and `Ground::CEMENT`);
//! - a sand strip of 0.5–2 m starting at 0.6–1.2 m, on either side; 0.15–0.3 m/s;
//!   4096, 16384 or 65536 counts per revolution; 1–20 mA of current noise.
//!
//! The modes: no algorithm (plain speed control), the paper's law with the crate's default
//! settings, the paper's law after a calibration of the torque-difference offset on the
//! cement from 1.0 to 1.6 s, the robust mode with the paper's PD gain and with the slip model
//! (nominal motors: the datasheet), and the robust mode with the motors identified by
//! commissioning (`ident`: the manoeuvre run on the same plant with its wheels lifted, read
//! by the case's sensors through the case's drivers, as a user would log it; the datasheet if
//! the fit refuses the log), and both robust modes with the slope probe
//! (`drive::slope::SlopeProbe` at `ProbeParams::platform`, through
//! `Scenario::slope_probe`): once the torque controller has shown the same heavier side for
//! 0.3 s, the heavier wheel's speed reference is dithered at 6 and 12 Hz within its voltage
//! headroom, and each 1 s window's measured traction slope replaces the slip model's assumed
//! c2 for that wheel until the side is no longer the heavier; last the robust mode with the
//! cautious loose curve (`sim::ground::cautious_slip_params`: the curve for a sand known only by its
//! range), without and with the probe; then the modes with a yaw-rate gyro, each case's own
//! (`GyroModel::draw`, drawn after every other draw so the modes above keep their figures;
//! such a run begins with the gyro's 1 s standstill): the crate's gyro mode
//! (`DriveParams::robust_gyro`), the gyro heading loop alone (the usual IMU stack as a peer:
//! the heading loop on the integrated gyro, its bias from the standstill alone, no fault
//! checks, no baselines, no slip model, the torque-difference law's gains 0, its speed loops
//! and heading loop designed as the gyro mode's are, at the best of the same grid on dev
//! seeds), the gyro mode with an ideal gyro (`GyroModel::ideal`), and the gyro mode with
//! one of its terrain-aware parts off: the torque-difference feed-forward, the bias and
//! heading taken from odometry, the cross-coupled voltage limit. Per mode it prints the
//! reduction of the largest
//! lateral deviation (max|y| without the algorithm / max|y| with it; a run that never
//! arrives counts as 0x) at
//! 10 % / 50 % / 90 %, the share of cases better than no algorithm, at least 5x and 10x, the
//! runs that never arrive, and the same plant's drift on uniform cement (median and 90 % of
//! max|y|, and the share of cases no worse than without the algorithm, within 1 mm).
//! Every case's draws (sand, strip, speed, sensors) and its results in every mode (max|y| on
//! the strip, whether it arrived, the reduction, max|y| on uniform cement) are written to
//! `target/monte_carlo/cases.csv`, one row per case, for the cases behind any figure.
//!
//! ```sh
//! cargo run --release --example monte_carlo               # 400 cases
//! cargo run --release --example monte_carlo -- --cases 2000
//! cargo run --release --example monte_carlo -- --ideal-motors --ideal-drivers --ideal-sensors
//! cargo run --release --example monte_carlo -- --ideal-wheels
//! cargo run --release --example monte_carlo -- --ideal-ground
//! cargo run --release --example monte_carlo -- --trace 140
//! cargo run --release --example monte_carlo -- --out docs/figures/monte_carlo
//! ```
//!
//! Beside `cases.csv` the output folder (`--out DIR`, default `target/monte_carlo`) receives
//! the summary table as `summary.csv` (one row per mode: the reduction at 10 % / 50 % /
//! 90 %, the shares in %, the lost runs, cement max|y| median and 90 % in m, the cement share
//! in %), the breakdown by true/assumed slip as `by_slip.csv` (`mode,from,to,median,cases`)
//! and three figures: `reductions.png`, the distribution (CDF) of the reduction per mode
//! without a gyro, `gyro.png`, the same for the modes with a gyro (beside the robust mode),
//! and `by_slip.png`, each case's reduction against its sand's true/assumed slip in the robust
//! mode, with the slope probe and with the cautious curve, with the bands' medians.
//!
//! `--trace K` runs case K alone in every mode, on its strip and on uniform cement, prints
//! each run's metrics and writes their traces (the columns of `sim::TraceRow`, one row per
//! 1 ms period) to `target/monte_carlo/case_K/` (`-- --trace K --ideal-ground` and the
//! other switches apply to it too).
//!
//! `--ideal-motors`, `--ideal-drivers`, `--ideal-sensors` and `--ideal-wheels` take that part
//! exactly (the datasheet, exact drivers, the default 16384 counts and 5 mA, every wheel's
//! nominal radius and load) instead of drawing it, every other draw unchanged: which error
//! holds a mode back. `--ideal-ground` makes the grounds the
//! ones the robust mode's slip model assumes: the sand's traction curve its loose curve (c1,
//! c2 of `Ground::SAND`; the sand's resistance f still drawn, the torque measures it), the
//! cement's curve its firm curve (`Ground::CEMENT` without the decline c3) and the cement's f
//! its `firm_resistance` (0.015).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;
use terrain_observer::sim::ground::slip_params;

mod cli;
mod shared;
use shared::{Conditions, by_bands, print_exact, quantile};

use plotters::prelude::*;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use terrain_observer::drive::design::{LoopModel, least_damped, speed_tuning};
use terrain_observer::drive::slope::ProbeParams;
use terrain_observer::gyro::GyroParams;
use terrain_observer::sim::gyro::{GyroFault, GyroModel};
use terrain_observer::sim::rig::perturbed;
use terrain_observer::sim::{Driver, Ground, Patch, Scenario, SensorParams, Uniform};
use terrain_observer::{DriveParams, HeadingParams, TorqueDiffParams};

/// The robustness study: the sand scenario under what a real robot gets wrong, every case
/// run in every mode (the example's documentation lists the draws and the modes).
#[derive(clap::Parser)]
#[command(name = "monte_carlo", version)]
struct Args {
    /// The number of cases
    #[arg(long, value_name = "N", default_value_t = 400,
          value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    cases: u64,
    #[command(flatten)]
    draws: shared::StudyDraws,
    /// Run case K alone in every mode, print each run's metrics and write the traces to
    /// DIR/case_K/
    #[arg(long, value_name = "K")]
    trace: Option<u64>,
    /// Make the grounds those the robust mode's slip model assumes (the sand's f drawn)
    #[arg(long)]
    ideal_ground: bool,
    /// Where cases.csv, summary.csv, by_slip.csv, the figures and the traces go
    #[arg(long, value_name = "DIR", default_value = "target/monte_carlo")]
    out: PathBuf,
}

/// How the controller runs.
#[derive(Debug, Clone, Copy)]
pub enum Mode {
    /// No algorithm: plain speed control.
    None,
    /// The paper's law with the crate's default settings.
    Paper,
    /// The paper's law after a calibration of the torque-difference offset.
    Calibrated,
    /// The robust mode with the paper's PD gain instead of the slip model.
    RobustPaperGain,
    /// The robust mode with the slip model.
    Robust,
    /// The robust mode with the slip model and the motors identified by commissioning.
    RobustIdentified,
    /// [`Mode::Robust`] with the slope probe.
    RobustProbe,
    /// [`Mode::RobustIdentified`] with the slope probe.
    RobustIdentifiedProbe,
    /// [`Mode::Robust`] with the cautious loose curve (`sim::ground::cautious_slip_params`).
    RobustCautious,
    /// [`Mode::RobustCautious`] with the slope probe.
    RobustCautiousProbe,
    /// The crate's gyro mode with the case's gyro (`DriveParams::robust_gyro`).
    RobustGyro,
    /// The usual IMU stack, a peer: the heading loop on the integrated gyro (its bias from
    /// the standstill alone, no fault checks), no baseline, no slip model, the
    /// torque-difference law's gains 0; its speed loops `speed_tuning` at
    /// [`PEER_SPEED_BANDWIDTH`], ζ_s 1.5, and its heading loop at ω_h 10 rad/s.
    GyroAlone,
    /// [`Mode::RobustGyro`] with an ideal gyro (`GyroModel::ideal`: one sample late, 16 bits).
    RobustIdealGyro,
    /// [`Mode::RobustGyro`] without the torque-difference correction (no slip model, the
    /// law's gains 0): what the feed-forward at a strip's entry adds.
    GyroNoFeedForward,
    /// [`Mode::RobustGyro`] without taking the bias and the heading from odometry
    /// (`GyroParams::track_odometry` false, the bias jump and stuck checks off as in the
    /// peer): what the terrain-gated odometry adds.
    GyroNoOdometry,
    /// [`Mode::RobustGyro`] without the cross-coupled voltage limit (`voltage_margin` 1):
    /// what the saturation handling adds.
    GyroNoSaturation,
}

/// Every mode with its label.
pub const MODES: [(Mode, &str); 10] = [
    (Mode::None, "no algorithm"),
    (Mode::Paper, "paper's law"),
    (Mode::Calibrated, "paper + calibration"),
    (Mode::RobustPaperGain, "robust, paper's PD"),
    (Mode::Robust, "robust, slip model"),
    (Mode::RobustIdentified, "robust, identified"),
    (Mode::RobustProbe, "robust + slope probe"),
    (Mode::RobustIdentifiedProbe, "identified + slope probe"),
    (Mode::RobustCautious, "robust, cautious curve"),
    (Mode::RobustCautiousProbe, "cautious + slope probe"),
];

/// The peer's speed-loop bandwidth ω_s, rad/s (`drive::design::speed_tuning` at ζ_s 1.5;
/// the heading loop at ω_h 10 rad/s): the best of ω_s 7, 10, 14 and 20 with a closed-loop
/// damping of at least 0.5 on dev seeds 10000–10099 (the crate's gyro mode takes 14).
pub const PEER_SPEED_BANDWIDTH: f64 = 20.0;

/// The modes with a gyro, run after [`MODES`] on the same cases.
pub const GYRO_MODES: [(Mode, &str); 6] = [
    (Mode::RobustGyro, "robust + gyro"),
    (Mode::GyroAlone, "gyro heading loop alone"),
    (Mode::RobustIdealGyro, "robust + ideal gyro"),
    (Mode::GyroNoFeedForward, "gyro, no feed-forward"),
    (Mode::GyroNoOdometry, "gyro, no odometry"),
    (Mode::GyroNoSaturation, "gyro, no voltage margin"),
];

/// What a run of the study takes exactly as the datasheet, the defaults and the slip model
/// say instead of drawing it (to see which error holds a mode back).
#[derive(Debug, Clone, Copy, Default)]
pub struct Ideal {
    /// both motors are their datasheet
    pub motors: bool,
    /// both drivers are exact
    pub drivers: bool,
    /// the default sensors: 16384 counts per revolution, 5 mA
    pub sensors: bool,
    /// both wheels' radius and normal load are the nominal ones
    pub wheels: bool,
    /// the grounds are the slip model's: the sand's curve its loose curve (f drawn), the
    /// cement its firm curve at `firm_resistance`
    pub ground: bool,
}

/// Case `k`: its scenario (correction on, paper's law), strip and uniform cement.
pub fn case(k: u64) -> (Scenario, Patch, Uniform, Ground) {
    case_with(k, Ideal::default())
}

/// [`case`] `k` with the parts `ideal` names taken exactly, every other draw the same.
pub fn case_with(k: u64, ideal: Ideal) -> (Scenario, Patch, Uniform, Ground) {
    let mut rng = ChaCha8Rng::seed_from_u64(k);
    let mut sc = Scenario::platform();
    // drawn either way, so the other draws stay the same
    let left = perturbed(sc.robot.left_motor, &mut rng);
    let right = perturbed(sc.robot.right_motor, &mut rng);
    if !ideal.motors {
        sc.robot.left_motor = left;
        sc.robot.right_motor = right;
    }
    let driver = Driver {
        gain: [rng.random_range(0.97..1.03), rng.random_range(0.97..1.03)],
        drop: [rng.random_range(0.0..0.3), rng.random_range(0.0..0.3)],
    };
    if !ideal.drivers {
        sc.drivers = [driver];
    }
    // from the wheels' own stream: every draw of `rng` stays what it is
    if !ideal.wheels {
        sc.robot.wheels = shared::draw_wheels(&mut shared::wheel_stream(k));
    }
    let Conditions {
        speed,
        sensors,
        mut sand,
        mut cement,
    } = Conditions::draw(&mut rng, k);
    sc.speed = speed;
    sc.sensors = if ideal.sensors {
        SensorParams {
            seed: sensors.seed,
            ..SensorParams::default()
        }
    } else {
        sensors
    };
    if ideal.ground {
        let model = sc
            .controller
            .robust(slip_params())
            .slip
            .expect("the robust mode's slip model");
        sand = Ground {
            c1: model.loose.c1,
            c2: model.loose.c2,
            c3: 0.0,
            ..sand
        };
        cement = Ground {
            c1: model.firm.c1,
            c2: model.firm.c2,
            c3: 0.0,
            rolling_resistance: model.firm_resistance,
            ..cement
        };
    }
    let from = rng.random_range(0.6..1.2);
    let len = rng.random_range(0.5..2.0);
    let map = if rng.random_bool(0.5) {
        Patch::left_strip(cement, sand, from, from + len)
    } else {
        Patch::right_strip(cement, sand, from, from + len)
    };
    // the gyro last, so every draw before it stays what it was; the modes without a gyro
    // run without it (`with_mode`)
    sc.gyro = Some((GyroModel::draw(&mut rng), GyroFault::None));
    (sc, map, Uniform(cement), sand)
}

/// The scenario `sc` run in `mode` (its gyro only in the gyro modes).
pub fn with_mode(sc: Scenario, mode: Mode) -> Scenario {
    let with_gyro = sc;
    let sc = Scenario { gyro: None, ..sc };
    match mode {
        Mode::None => Scenario {
            correction: false,
            ..sc
        },
        Mode::Paper => sc,
        Mode::Calibrated => Scenario {
            calibration: Some((1.0, 1.6)),
            ..sc
        },
        Mode::RobustPaperGain => Scenario {
            controller: DriveParams {
                // the paper's gain with its speed scheduling, which the slip model replaces
                correction_reference_speed: sc.controller.correction_reference_speed,
                slip: None,
                ..sc.controller.robust(slip_params())
            },
            ..sc
        },
        Mode::Robust => Scenario {
            controller: sc.controller.robust(slip_params()),
            ..sc
        },
        Mode::RobustIdentified => Scenario {
            controller: DriveParams {
                motors: shared::identified(&sc).unwrap_or(sc.controller.motors),
                ..sc.controller
            }
            .robust(slip_params()),
            ..sc
        },
        Mode::RobustProbe => Scenario {
            slope_probe: Some(ProbeParams::platform()),
            ..with_mode(sc, Mode::Robust)
        },
        Mode::RobustIdentifiedProbe => Scenario {
            slope_probe: Some(ProbeParams::platform()),
            ..with_mode(sc, Mode::RobustIdentified)
        },
        Mode::RobustCautious => Scenario {
            controller: sc
                .controller
                .robust(terrain_observer::sim::ground::cautious_slip_params()),
            ..sc
        },
        Mode::RobustCautiousProbe => Scenario {
            slope_probe: Some(ProbeParams::platform()),
            ..with_mode(sc, Mode::RobustCautious)
        },
        Mode::RobustGyro => Scenario {
            controller: sc.controller.robust_gyro(slip_params()),
            ..with_gyro
        },
        Mode::GyroAlone => {
            let p = sc.controller;
            let heading = p.heading_default();
            Scenario {
                // the speed loops and the heading loop designed on the linear model as the
                // crate's gyro mode is, at the best of the same grid on dev seeds
                controller: shared::gyro_loop_alone(
                    p,
                    speed_tuning(&p, PEER_SPEED_BANDWIDTH, 1.5),
                    Some(HeadingParams {
                        bandwidth: 10.0,
                        ..heading
                    }),
                ),
                ..with_gyro
            }
        }
        Mode::GyroNoFeedForward => {
            let s = with_mode(with_gyro, Mode::RobustGyro);
            Scenario {
                controller: DriveParams {
                    slip: None,
                    torque: TorqueDiffParams {
                        kp: 0.0,
                        kd: 0.0,
                        ..s.controller.torque
                    },
                    ..s.controller
                },
                ..s
            }
        }
        Mode::GyroNoOdometry => {
            let s = with_mode(with_gyro, Mode::RobustGyro);
            Scenario {
                controller: DriveParams {
                    gyro: s.controller.gyro.map(|g| GyroParams {
                        track_odometry: false,
                        jump_threshold: 1e9,
                        stuck_samples: u32::MAX,
                        ..g
                    }),
                    ..s.controller
                },
                ..s
            }
        }
        Mode::GyroNoSaturation => {
            let s = with_mode(with_gyro, Mode::RobustGyro);
            Scenario {
                controller: DriveParams {
                    heading: s.controller.heading.map(|h| HeadingParams {
                        voltage_margin: 1.0,
                        ..h
                    }),
                    ..s.controller
                },
                ..s
            }
        }
        Mode::RobustIdealGyro => Scenario {
            gyro: Some((GyroModel::ideal(), GyroFault::None)),
            ..with_mode(with_gyro, Mode::RobustGyro)
        },
    }
}

/// One case: the true slip of its sand over the slip the robust mode's traction model
/// assumes for it, its speed, and in every mode (max|y| on the strip, whether it arrived,
/// max|y| on cement).
struct Outcome {
    /// The case's index (its seed).
    case: u64,
    /// The strip: its side (`"left"` or `"right"`), start and length, m.
    strip: (&'static str, f64, f64),
    /// The encoder's counts per revolution and the current noise, A.
    sensors: (u32, f64),
    /// Whether commissioning refused the case's log.
    refused: bool,
    slip_ratio: f64,
    speed: f64,
    sand: Ground,
    runs: Vec<(f64, bool, f64)>,
}

impl Outcome {
    /// The reduction of mode `m`: max|y| without the algorithm over max|y| with it, 0 for a
    /// run that never arrives.
    fn reduction(&self, m: usize) -> f64 {
        if self[m].1 {
            self[0].0 / self[m].0.max(1e-6)
        } else {
            0.0
        }
    }
}

impl std::ops::Index<usize> for Outcome {
    type Output = (f64, bool, f64);
    fn index(&self, m: usize) -> &Self::Output {
        &self.runs[m]
    }
}

fn run_case(k: u64, ideal: Ideal) -> Outcome {
    let (sc, strip, cement, sand) = case_with(k, ideal);
    let f = sand.rolling_resistance;
    let model = Ground::SAND.slip_for(f).unwrap_or(1.0);
    let slip_ratio = sand.slip_for(f).unwrap_or(1.0) / model;
    let runs = MODES
        .iter()
        .chain(&GYRO_MODES)
        .map(|&(mode, _)| {
            let s = with_mode(sc, mode);
            let on_strip = s.run(&strip, false).expect("valid scenario").metrics;
            let on_cement = s.run(&cement, false).expect("valid scenario").metrics;
            (
                on_strip.max_lateral_m,
                on_strip.reached,
                on_cement.max_lateral_m,
            )
        })
        .collect();
    Outcome {
        case: k,
        strip: (
            if strip.y_from >= 0.0 { "left" } else { "right" },
            strip.x_from,
            strip.x_to - strip.x_from,
        ),
        sensors: (sc.sensors.counts_per_rev, sc.sensors.current_noise),
        refused: shared::identified(&sc).is_err(),
        slip_ratio,
        speed: sc.speed,
        sand,
        runs,
    }
}

/// Median reduction of mode `m` over the cases that `keep` selects.
fn median_of(out: &[Outcome], m: usize, keep: impl Fn(&Outcome) -> bool) -> (f64, usize) {
    shared::median_count(
        out.iter()
            .filter(|c| keep(c))
            .map(|c| c.reduction(m))
            .collect(),
    )
}

/// Runs case `k` in every mode with traces: prints each run's metrics and writes the traces
/// to `out/case_K/`.
fn trace_case(k: u64, ideal: Ideal, out: &Path) -> std::io::Result<()> {
    let (sc, strip, cement, sand) = case_with(k, ideal);
    let dir = out.join(format!("case_{k}"));
    std::fs::create_dir_all(&dir)?;
    println!(
        "case {k}: {:.3} m/s; sand f {:.3}, c1 {:.3}, c2 {:.2} (slip at its resistance {:.3}; the slip model assumes {:.3}); {} counts/rev, {:.1} mA",
        sc.speed,
        sand.rolling_resistance,
        sand.c1,
        sand.c2,
        sand.slip_for(sand.rolling_resistance).unwrap_or(1.0),
        Ground::SAND
            .slip_for(sand.rolling_resistance)
            .unwrap_or(1.0),
        sc.sensors.counts_per_rev,
        1e3 * sc.sensors.current_noise
    );
    let w = sc.robot.wheels;
    println!(
        "wheels (left, right): radius x{:.4}, x{:.4}; normal load x{:.4}, x{:.4}",
        w.radius_scale[0][0],
        w.radius_scale[0][1],
        w.normal_load_scale[0][0],
        w.normal_load_scale[0][1]
    );
    println!(
        "{:<26} {:<7} {:>9} {:>9} {:>8} {:>8}  file",
        "mode", "ground", "max|y|_m", "y_final", "reached", "time_s"
    );
    for &(mode, label) in MODES.iter().chain(&GYRO_MODES) {
        let s = with_mode(sc, mode);
        // "robust + slope probe" → robust_slope_probe
        let name = label
            .split(|c: char| !c.is_ascii_alphanumeric())
            .filter(|w| !w.is_empty())
            .collect::<Vec<_>>()
            .join("_");
        for (ground, result) in [
            ("strip", s.run(&strip, true)),
            ("cement", s.run(&cement, true)),
        ] {
            let r = result.expect("valid scenario");
            let file = dir.join(format!("{name}_{ground}.csv"));
            terrain_observer::sim::write_csv(std::fs::File::create(&file)?, &r.trace)?;
            let m = r.metrics;
            println!(
                "{label:<26} {ground:<7} {:>9.4} {:>+9.4} {:>8} {:>8.2}  {}",
                m.max_lateral_m,
                m.final_lateral_m,
                if m.reached { "yes" } else { "no" },
                m.time_s,
                file.display()
            );
        }
    }
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = cli::parse();
    let (cases, first, trace) = (args.cases, args.draws.first, args.trace);
    let [motors, drivers, sensors, wheels] = args.draws.exact();
    let ground = args.ideal_ground;
    let ideal = Ideal {
        motors,
        drivers,
        sensors,
        wheels,
        ground,
    };
    print_exact(
        &["motors", "drivers", "sensors", "wheels", "ground"],
        &[motors, drivers, sensors, wheels, ground],
    );
    if let Some(k) = trace {
        return Ok(trace_case(k, ideal, &args.out)?);
    }
    let runs = cases * 2 * (MODES.len() + GYRO_MODES.len()) as u64;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let t = Instant::now();
    let bar = cli::progress(cases, "cases");
    let out: Vec<Outcome> = (first..first + cases)
        .into_par_iter()
        .map(|k| {
            let o = run_case(k, ideal);
            bar.inc(1);
            o
        })
        .collect();
    bar.finish_and_clear();
    let secs = t.elapsed().as_secs_f64();
    println!(
        "{cases} cases, {runs} runs in {secs:.2} s on {cores} threads ({:.0} runs/s)",
        runs as f64 / secs
    );
    println!("{:<24} {}", "mode", shared::ModeStats::header(7, 11));
    let mut summary = String::from(
        "mode,reduction_p10,reduction_median,reduction_p90,better_pct,at_least_5x_pct,at_least_10x_pct,lost,cement_max_y_median_m,cement_max_y_p90_m,cement_ok_pct\n",
    );
    for (m, &(_, label)) in MODES.iter().chain(&GYRO_MODES).enumerate().skip(1) {
        if m == MODES.len() {
            println!("with a gyro (each case's own, drawn from the MEMS datasheet ranges):");
        }
        // a run that never arrives counts as 0x (the plain run's max|y| is its baseline
        // whether it arrives or not)
        let r: Vec<f64> = out.iter().map(|c| c.reduction(m)).collect();
        let lost = out.iter().filter(|c| !c[m].1).count();
        let cement: Vec<f64> = out.iter().map(|c| c[m].2).collect();
        let ok = 100.0 * out.iter().filter(|c| c[m].2 <= c[0].2 + 1e-3).count() as f64
            / out.len() as f64;
        let row = shared::ModeStats::of(r, lost, cement, ok);
        println!("{label:<24} {}", row.columns(7, 11));
        let [cm, c9] = row.cement;
        let _ = writeln!(
            summary,
            "{},{},{lost},{cm},{c9},{ok}",
            cli::csv_field(label),
            row.reduction_fields(),
        );
    }
    println!(
        "{:<24} commissioning refused {} of {} logs (the datasheet stands in)",
        "robust, identified",
        out.iter().filter(|c| c.refused).count(),
        out.len()
    );
    let mut none: Vec<f64> = out.iter().map(|c| c[0].2).collect();
    none.sort_by(f64::total_cmp);
    let lost = out.iter().filter(|c| !c[0].1).count();
    println!(
        "{:<24} cement max|y| median {:.3} m, 90 % {:.3} m; {lost} strip runs never arrive",
        "no algorithm",
        quantile(&none, 0.5),
        quantile(&none, 0.9)
    );
    // the cases whose strip the robot crosses without any algorithm: there a mode can be
    // compared with arriving
    // the closed loop's least damped mode per mode with a heading loop, from its settings
    // on the controller's nominal motors (drive::design)
    let sc0 = Scenario::platform();
    let damping: Vec<String> = [
        (Mode::Robust, "robust, slip model"),
        (Mode::RobustGyro, "robust + gyro"),
        (Mode::GyroAlone, "gyro heading loop alone"),
    ]
    .iter()
    .filter_map(|&(mode, label)| {
        let poles = LoopModel::of(&with_mode(sc0, mode).controller)
            .heading_poles()
            .ok()?;
        let (z, pole) = least_damped(&poles);
        Some(format!("{label} ζ {z:.2} at {:.1} rad/s", pole.norm()))
    })
    .collect();
    println!(
        "closed loop's least damped mode (drive::design): {}",
        damping.join(", ")
    );
    let arrives: Vec<&Outcome> = out.iter().filter(|c| c[0].1).collect();
    let parts: Vec<String> = MODES
        .iter()
        .chain(&GYRO_MODES)
        .enumerate()
        .skip(1)
        .map(|(m, &(_, label))| {
            let better = arrives.iter().filter(|c| c.reduction(m) > 1.0).count();
            let lost = arrives.iter().filter(|c| !c[m].1).count();
            format!(
                "{label} {:.1}% ({lost} lost)",
                100.0 * better as f64 / arrives.len().max(1) as f64
            )
        })
        .collect();
    println!(
        "where the robot without the algorithm arrives ({} cases), better than none: {}",
        arrives.len(),
        parts.join(", ")
    );
    // where the robust mode's traction model is wrong: the sand's true slip at its resistance
    // over the slip the model (the `Ground::SAND` curve) assumes
    let robust = MODES
        .iter()
        .position(|(m, _)| matches!(m, Mode::Robust))
        .unwrap_or(MODES.len() - 1);
    let probe = MODES
        .iter()
        .position(|(m, _)| matches!(m, Mode::RobustProbe))
        .unwrap_or(MODES.len() - 1);
    let bands: [(f64, f64); 4] = [(0.0, 0.6), (0.6, 0.8), (0.8, 1.2), (1.2, 9.0)];
    let cautious = MODES
        .iter()
        .position(|(m, _)| matches!(m, Mode::RobustCautious))
        .unwrap_or(MODES.len() - 1);
    let mut by_slip = String::from("mode,from,to,median,cases\n");
    for (m, name) in [
        (robust, "robust mode"),
        (probe, "robust + slope probe"),
        (cautious, "cautious curve (bands of the preset sand)"),
    ] {
        let parts = by_bands(&bands, 1, "", |lo, hi| {
            let (median, n) = median_of(&out, m, |c| c.slip_ratio >= lo && c.slip_ratio < hi);
            let _ = writeln!(
                by_slip,
                "{},{lo},{hi},{},{n}",
                cli::csv_field(MODES[m].1),
                if n == 0 {
                    String::new()
                } else {
                    median.to_string()
                }
            );
            (median, n)
        });
        println!("{name} by true/assumed slip: median (cases) {parts}");
    }
    let parts = by_bands(
        &[(0.15, 0.2), (0.2, 0.25), (0.25, 0.3)],
        2,
        " m/s",
        |lo, hi| median_of(&out, robust, |c| c.speed >= lo && c.speed < hi),
    );
    println!("robust mode by speed: median (cases) {parts}");
    // the sands under the robust runs that never arrive
    let preset = slip_params().loose;
    for (m, name, curve) in [
        (robust, "robust mode", preset),
        (
            cautious,
            "cautious curve",
            terrain_observer::sim::ground::cautious_slip_params().loose,
        ),
    ] {
        let lost: Vec<&Outcome> = out.iter().filter(|c| !c[m].1).collect();
        if !lost.is_empty() {
            let range = |f: &dyn Fn(&Outcome) -> f64| {
                lost.iter()
                    .map(|c| f(c))
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                        (lo.min(x), hi.max(x))
                    })
            };
            let load = range(&|c| c.sand.rolling_resistance / c.sand.c1);
            let c2 = range(&|c| c.sand.c2);
            let slip = range(&|c| c.sand.slip_for(c.sand.rolling_resistance).unwrap_or(1.0));
            let assumed = range(&|c| curve.slip_for(c.sand.rolling_resistance, 1.0));
            println!(
                "{name}, runs that never arrive: {} on sands with f/c1 {:.2}-{:.2}, c2 {:.1}-{:.1} (slip at their resistance {:.2}-{:.2}, where the slip model assumes {:.2}-{:.2}); without the algorithm {} of them never arrive either",
                lost.len(),
                load.0,
                load.1,
                c2.0,
                c2.1,
                slip.0,
                slip.1,
                assumed.0,
                assumed.1,
                lost.iter().filter(|c| !c[0].1).count()
            );
        }
    }
    let path = write_cases(&out, &args.out)?;
    println!(
        "every case's draws and results written to {}",
        path.display()
    );
    std::fs::write(args.out.join("summary.csv"), summary)?;
    std::fs::write(args.out.join("by_slip.csv"), by_slip)?;
    shared::register_font()?;
    plot_reductions(&args.out.join("reductions.png"), &out)?;
    plot_by_slip(
        &args.out.join("by_slip.png"),
        &out,
        &[robust, probe, cautious],
        &bands,
    )?;
    plot_gyro(&args.out.join("gyro.png"), &out)?;
    eprintln!(
        "summary.csv, by_slip.csv, reductions.png, by_slip.png and gyro.png written to {}",
        args.out.display()
    );
    Ok(())
}

/// The figure of the modes with a gyro: the distribution (CDF) of their reductions, beside
/// the sensorless robust mode's (all but the row without the voltage margin).
fn plot_gyro(path: &Path, out: &[Outcome]) -> shared::Plot {
    let root = BitMapBackend::new(path, (1300, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let robust = MODES
        .iter()
        .position(|(m, _)| matches!(m, Mode::Robust))
        .unwrap_or(MODES.len() - 1);
    // (the row without the voltage margin is left out: it coincides with the gyro mode's)
    let modes: Vec<usize> = std::iter::once(robust)
        .chain(
            GYRO_MODES
                .iter()
                .enumerate()
                .filter(|(_, (m, _))| !matches!(m, Mode::GyroNoSaturation))
                .map(|(j, _)| MODES.len() + j),
        )
        .collect();
    let label = |m: usize| {
        MODES
            .iter()
            .chain(&GYRO_MODES)
            .nth(m)
            .map_or("", |&(_, l)| l)
    };
    let series: Vec<(&str, Vec<f64>, RGBColor)> = modes
        .iter()
        .enumerate()
        .map(|(j, &m)| {
            (
                label(m),
                out.iter().map(|c| c.reduction(m)).collect(),
                shared::PALETTE[j],
            )
        })
        .collect();
    let hi = shared::decade_above(
        out.iter()
            .flat_map(|c| modes.iter().map(|&m| c.reduction(m))),
    );
    shared::cdf_panel(
        &root,
        &format!("Reduction of max|y| over {} cases: with a gyro", out.len()),
        hi,
        &series,
    )?;
    root.present()?;
    Ok(())
}

/// The figure of the reductions: their distribution (CDF) in every mode with the algorithm,
/// the paper's variants in one panel and the robust ones in the other.
fn plot_reductions(path: &Path, out: &[Outcome]) -> shared::Plot {
    let root = BitMapBackend::new(path, (1300, 1000)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(500);
    let series = |modes: &[usize]| -> Vec<(&str, Vec<f64>, RGBColor)> {
        modes
            .iter()
            .enumerate()
            .map(|(j, &m)| {
                (
                    MODES[m].1,
                    out.iter().map(|c| c.reduction(m)).collect(),
                    shared::PALETTE[j],
                )
            })
            .collect()
    };
    let n = out.len();
    let hi = shared::decade_above(
        out.iter()
            .flat_map(|c| (1..MODES.len()).map(|m| c.reduction(m))),
    );
    shared::cdf_panel(
        &top,
        &format!("Reduction of max|y| over {n} cases: the paper's law"),
        hi,
        &series(&[1, 2, 3]),
    )?;
    shared::cdf_panel(
        &bottom,
        &format!("Reduction of max|y| over {n} cases: the robust mode"),
        hi,
        &series(&(4..MODES.len()).collect::<Vec<_>>()),
    )?;
    root.present()?;
    Ok(())
}

/// The figure of the breakdown: each case's reduction against its sand's true/assumed slip,
/// one panel per mode of `modes`, with the medians of `bands`.
fn plot_by_slip(
    path: &Path,
    out: &[Outcome],
    modes: &[usize],
    bands: &[(f64, f64)],
) -> shared::Plot {
    let root = BitMapBackend::new(path, (1500, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, modes.len()));
    let x_hi = out.iter().map(|c| 1.05 * c.slip_ratio).fold(1.5, f64::max);
    let hi = shared::decade_above(
        out.iter()
            .flat_map(|c| modes.iter().map(|&m| c.reduction(m))),
    );
    for (j, (&m, panel)) in modes.iter().zip(&panels).enumerate() {
        let cases: Vec<(f64, f64)> = out.iter().map(|c| (c.slip_ratio, c.reduction(m))).collect();
        shared::slip_panel(
            panel,
            MODES[m].1,
            (x_hi, hi),
            &cases,
            bands,
            shared::PALETTE[j],
        )?;
    }
    root.present()?;
    Ok(())
}

/// Writes one row per case to `dir/cases.csv`: the case's sand, strip, speed
/// and sensors, and per mode its max|y| on the strip (m), whether it arrived, its reduction
/// (0 for a run that never arrives) and its max|y| on uniform cement (m).
fn write_cases(out: &[Outcome], dir: &Path) -> std::io::Result<std::path::PathBuf> {
    std::fs::create_dir_all(dir)?;
    let column = |label: &str| -> String {
        let mut s = String::new();
        for ch in label.chars() {
            if ch.is_ascii_alphanumeric() {
                s.push(ch.to_ascii_lowercase());
            } else if ch != '\'' && !s.ends_with('_') {
                s.push('_');
            }
        }
        s.trim_end_matches('_').to_string()
    };
    let mut csv = String::from(
        "case,sand_f,sand_c1,sand_c2,true_over_assumed_slip,speed_m_s,strip_side,strip_from_m,strip_length_m,counts_per_rev,current_noise_a",
    );
    for &(_, label) in &MODES {
        let c = column(label);
        let _ = write!(
            csv,
            ",{c}_max_y_m,{c}_arrived,{c}_reduction,{c}_cement_max_y_m"
        );
    }
    csv.push('\n');
    for o in out {
        let _ = write!(
            csv,
            "{},{},{},{},{},{},{},{},{},{},{}",
            o.case,
            o.sand.rolling_resistance,
            o.sand.c1,
            o.sand.c2,
            o.slip_ratio,
            o.speed,
            o.strip.0,
            o.strip.1,
            o.strip.2,
            o.sensors.0,
            o.sensors.1
        );
        for m in 0..MODES.len() {
            let (y, arrived, cement) = o[m];
            let _ = write!(csv, ",{y},{arrived},{},{cement}", o.reduction(m));
        }
        csv.push('\n');
    }
    let path = dir.join("cases.csv");
    std::fs::write(&path, csv)?;
    Ok(path)
}
