//! The skid-steer robustness study: four- and six-wheel robots under what a real robot gets
//! wrong, every case run in every mode, on every core (rayon).
//!
//! Each case draws, from its own seeded stream:
//! - every wheel's motor against its datasheet (R ±10 %, Kt = Kv ±5 %, B and Coulomb C
//!   ±30 %, J ±10 %; the controller's nominal motors are always the datasheet,
//!   `MotorParams::platform_motor_1` on the left and `_2` on the right), and every wheel's
//!   driver (voltage gain ±3 %, a drop of 0–0.3 V);
//! - every wheel's normal load ×0.9–1.1 and radius ×0.99–1.01 (`sim::WheelScales`; the
//!   controller keeps the nominal load from the robot's mass and the nominal radius), each
//!   layout's robot in turn, drawn by `shared::draw_wheels` from a stream of their own (the
//!   case's seed on ChaCha8 stream 1), so the other draws are those of a run without them;
//! - the ground: sand f 0.15–0.35, c1 0.4–0.7, c2 2–8; cement f 0.01–0.03 (the controller's
//!   traction model assumes the presets `Ground::SAND` and `Ground::CEMENT`);
//! - 0.15–0.3 m/s; 4096, 16384 or 65536 counts per revolution; 1–20 mA of current noise;
//! - three layouts, each on the side (or in the direction) the stream picks:
//!   - **side**: a four-wheel robot with a sand strip of 0.5–2 m from 0.6–1.2 m under both
//!     wheels of one side;
//!   - **one wheel**: a four-wheel robot meeting 2–5 sand patches on one side, each as long as
//!     the wheelbase (0.2 m) and a wheelbase apart, from 0.6–1.2 m: at any moment at most one
//!     wheel is on sand;
//!   - **diagonal**: a six-wheel robot crossing a sand band 0.4–0.8 m wide at 30–60° to its
//!     path, centred at x = 1.2–1.8 m, tilted either way.
//!
//! The modes: no algorithm, the paper's law, the robust mode for several axles
//! (`DriveParams::robust_skid_steer`: the side memory, ω_h = 2 rad/s and the slip's lead
//! through a lag of the slip estimate's own lag), that mode with a yaw-rate gyro and the
//! two-wheel gyro mode's loops ("robust + gyro": `DriveParams::robust_gyro`'s speed loops,
//! designed at 14 rad/s and ζ 1.5, its heading loop at 10 rad/s and its gyro settings; each
//! case's gyro drawn with `sim::gyro::GyroModel::draw` after every other draw, the same on
//! the three layouts), and the usual IMU stack as a peer ("gyro heading loop alone": the same
//! speed and heading loops on the integrated gyro, its bias from the standstill alone, no
//! torque-difference law, no baselines, side memory, slip model or fault checks), and
//! "robust + gyro" with an ideal gyro (`GyroModel::ideal`: one sample late, 16 bits; what
//! the MEMS gyro's own bias, noise and scale error leave out), all with
//! [`skid_steer_controller`] (the platform's tuning with the wheel load from the robot's
//! mass). Per layout and mode it prints the reduction of the largest lateral deviation
//! (max|y| without the algorithm / max|y| with it; a run that never arrives counts as 0x) at
//! 10 % / 50 % / 90 %, the share better than no algorithm, at least 5x and 10x, and the runs
//! that never arrive; and per robot the same plant's drift on uniform cement (median and 90 %
//! of max|y|, and the share no worse than without the algorithm, within 1 mm).
//!
//! ```sh
//! cargo run --release --example skid_study               # 200 cases
//! cargo run --release --example skid_study -- --cases 1000 --first 5000
//! cargo run --release --example skid_study -- --ideal-motors --ideal-drivers --ideal-sensors
//! cargo run --release --example skid_study -- --ideal-wheels
//! cargo run --release --example skid_study -- --out docs/figures/skid_study
//! ```
//!
//! Into the output folder (`--out DIR`, default `target/skid_study`) it writes the summary
//! table as `summary.csv` (per layout and mode the reduction at 10 % / 50 % / 90 %, the
//! shares in %, the lost runs, max|y| median and 90 % in m on the layout and on cement, the
//! cement share in %; the no-algorithm rows without reductions), the side layout's breakdown
//! as `by_slip.csv` and `by_speed.csv` (`from,to,median,cases`), and `reductions.png`, the
//! distribution (CDF) of the reduction per layout and mode.
//!
//! `--ideal-motors`, `--ideal-drivers`, `--ideal-sensors` and `--ideal-wheels` take that part
//! exactly (the datasheet, exact drivers, the default 16384 counts and 5 mA, every wheel's
//! nominal radius and load) instead of drawing it, every other draw unchanged: which error
//! holds a mode back. `--unlagged-lead` runs the robust
//! mode with the heading memory's slip lead unlagged (`HeadingParams::lead_lag` = 0, as in
//! the two-wheel robust mode).

use std::f64::consts::PI;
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
use terrain_observer::sim::gyro::{GyroFault, GyroModel};
use terrain_observer::sim::rig::perturbed;
use terrain_observer::sim::{
    Driver, Ground, Patch, Patches, Region, SensorParams, SkidScenario, TerrainMap, Uniform,
    skid_steer_controller,
};

/// The skid-steer robustness study: four- and six-wheel robots under what a real robot gets
/// wrong, three layouts, every case run in every mode.
#[derive(clap::Parser)]
#[command(name = "skid_study", version)]
struct Args {
    /// The number of cases
    #[arg(long, value_name = "N", default_value_t = 200,
          value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    cases: u64,
    #[command(flatten)]
    draws: shared::StudyDraws,
    /// Run the robust mode with the heading memory's slip lead unlagged (lead_lag = 0)
    #[arg(long)]
    unlagged_lead: bool,
    /// Where summary.csv, by_slip.csv, by_speed.csv and reductions.png go
    #[arg(long, value_name = "DIR", default_value = "target/skid_study")]
    out: PathBuf,
}

/// The modes, in the order of every row.
const MODES: [&str; 6] = [
    "no algorithm",
    "paper's law",
    "robust",
    "robust + gyro",
    "gyro heading loop alone",
    "robust + ideal gyro",
];

/// The layouts, in the order of every row.
const LAYOUTS: [&str; 3] = [
    "side (4 wheels)",
    "one wheel (4 wheels)",
    "diagonal (6 wheels)",
];

/// What every case shares: its draws, applied to a robot with `N` axles.
struct Draw {
    rng: ChaCha8Rng,
    /// the wheels' own stream (`shared::wheel_stream`)
    wheels: ChaCha8Rng,
    sensors: SensorParams,
    speed: f64,
    sand: Ground,
    cement: Ground,
}

impl Draw {
    fn new(k: u64) -> Self {
        let mut rng = ChaCha8Rng::seed_from_u64(k);
        let Conditions {
            speed,
            sensors,
            sand,
            cement,
        } = Conditions::draw(&mut rng, k);
        Self {
            rng,
            wheels: shared::wheel_stream(k),
            sensors,
            speed,
            sand,
            cement,
        }
    }

    /// A robot with `N` axles: every wheel's motor, driver, radius and load drawn.
    fn scenario<const N: usize>(&mut self, ideal: Ideal) -> SkidScenario<N> {
        let mut sc = SkidScenario::<N>::platform();
        let rng = &mut self.rng;
        for axle in &mut sc.robot.motors {
            for m in axle.iter_mut() {
                // drawn either way, so the other draws stay the same
                let drawn = perturbed(*m, rng);
                if !ideal.motors {
                    *m = drawn;
                }
            }
        }
        for d in &mut sc.drivers {
            let drawn = Driver {
                gain: [rng.random_range(0.97..1.03), rng.random_range(0.97..1.03)],
                drop: [rng.random_range(0.0..0.3), rng.random_range(0.0..0.3)],
            };
            if !ideal.drivers {
                *d = drawn;
            }
        }
        // from the wheels' own stream: every draw of `rng` stays what it is
        if !ideal.wheels {
            sc.robot.wheels = shared::draw_wheels(&mut self.wheels);
        }
        // the nominal wheel load from the robot's mass: the wheels' factors stay unknown
        sc.controller = skid_steer_controller(&sc.robot);
        sc.sensors = if ideal.sensors {
            SensorParams {
                seed: self.sensors.seed,
                ..SensorParams::default()
            }
        } else {
            self.sensors
        };
        sc.speed = self.speed;
        sc
    }
}

/// What a run of the study takes exactly as the datasheet and the defaults say instead of
/// drawing it (to see which error holds a mode back).
#[derive(Debug, Clone, Copy)]
struct Ideal {
    /// every motor is its datasheet
    motors: bool,
    /// every driver is exact
    drivers: bool,
    /// the default sensors: 16384 counts per revolution, 5 mA
    sensors: bool,
    /// every wheel's radius and normal load are the nominal ones
    wheels: bool,
}

/// One layout's outcome in every mode: (max|y| on the layout, arrived, max|y| on cement).
type Runs = [(f64, bool, f64); 6];

/// The reduction of layout `l` in mode `m` of a case: max|y| without the algorithm over
/// max|y| with it, 0 for a run that never arrives (the plain run's max|y| is its baseline
/// whether it arrives or not).
fn reduction(c: &[Runs; 3], l: usize, m: usize) -> f64 {
    let (with, arrived, _) = c[l][m];
    if arrived {
        c[l][0].0 / with.max(1e-9)
    } else {
        0.0
    }
}

/// A run that did not arrive within `max_time` where the robot without the algorithm did, run
/// again with [`LONG_TIME`]: (arrived, time, max|y|); `None` for every other run.
type Late = [Option<(bool, f64, f64)>; 6];

/// The time limit a lost run is run again with, s (the scenario's own is 30 s).
const LONG_TIME: f64 = 90.0;

/// `sc` over `map` and over uniform cement in every mode.
fn in_every_mode<const N: usize, M: TerrainMap>(
    sc: SkidScenario<N>,
    map: &M,
    cement: Ground,
    unlagged: bool,
    gyro: GyroModel,
) -> (Runs, Late) {
    let mut robust = sc.controller.robust_skid_steer(slip_params());
    if let (true, Some(h)) = (unlagged, robust.heading.as_mut()) {
        h.lead_lag = None;
    }
    let with_gyro = SkidScenario {
        gyro: Some((gyro, GyroFault::None)),
        ..sc
    };
    let p = sc.controller;
    // the two-wheel gyro mode's loops (`robust_gyro`: speed loops designed at 14 rad/s,
    // ζ 1.5, the heading loop at 10 rad/s) on the robust mode for several axles
    let gyro_mode = shared::with_gyro_loops(robust, None);
    let modes = [
        SkidScenario {
            correction: false,
            ..sc
        },
        sc,
        SkidScenario {
            controller: robust,
            ..sc
        },
        // the robust mode for several axles with the gyro mode's loops and the gyro's heading
        SkidScenario {
            controller: gyro_mode,
            ..with_gyro
        },
        // the usual IMU stack: the same speed and heading loops on the integrated gyro (its
        // bias from the standstill alone), no torque-difference law, no baselines, side
        // memory, slip model or fault checks
        SkidScenario {
            controller: shared::gyro_loop_alone(p, gyro_mode.speed, gyro_mode.heading),
            ..with_gyro
        },
        // "robust + gyro" with an ideal gyro (one sample late, 16 bits): what the gyro's own
        // errors leave to the heading loop
        SkidScenario {
            controller: gyro_mode,
            gyro: Some((GyroModel::ideal(), GyroFault::None)),
            ..sc
        },
    ];
    let runs = modes.map(|s| {
        let on = s.run(map, false).expect("valid scenario").metrics;
        let flat = s
            .run(&Uniform(cement), false)
            .expect("valid scenario")
            .metrics;
        (on.max_lateral_m, on.reached, flat.max_lateral_m)
    });
    // (the paper's law left out: it loses most of its runs, its lost column counts them)
    let mut late: Late = [None; 6];
    for (m, s) in modes.iter().enumerate().skip(2) {
        if runs[0].1 && !runs[m].1 {
            let long = SkidScenario {
                max_time: LONG_TIME,
                ..*s
            };
            let r = long.run(map, false).expect("valid scenario").metrics;
            late[m] = Some((r.reached, r.time_s, r.max_lateral_m));
        }
    }
    (runs, late)
}

/// One case: the three layouts in every mode, with the true slip of its sand over the slip
/// the robust mode's traction model assumes for it (at the sand's resistance), and its speed.
fn run_case(k: u64, ideal: Ideal, unlagged: bool) -> ([Runs; 3], f64, f64, [Late; 3]) {
    let mut d = Draw::new(k);
    let f = d.sand.rolling_resistance;
    let slip_ratio = d.sand.slip_for(f).unwrap_or(1.0) / Ground::SAND.slip_for(f).unwrap_or(1.0);
    let speed = d.speed;
    let (sand, cement) = (d.sand, d.cement);
    // side: a strip under one side of a four-wheel robot
    let four = d.scenario::<2>(ideal);
    let from = d.rng.random_range(0.6..1.2);
    let len = d.rng.random_range(0.5..2.0);
    let left = d.rng.random_bool(0.5);
    let strip = if left {
        Patch::left_strip(cement, sand, from, from + len)
    } else {
        Patch::right_strip(cement, sand, from, from + len)
    };
    let side_four = four;
    // one wheel: patches as long as the wheelbase, a wheelbase apart
    let four = d.scenario::<2>(ideal);
    let wheelbase = four.robot.axle_x[0] - four.robot.axle_x[1];
    let from = d.rng.random_range(0.6..1.2);
    let count = d.rng.random_range(2..=5);
    let (y_from, y_to) = if d.rng.random_bool(0.5) {
        (0.0, f64::INFINITY)
    } else {
        (f64::NEG_INFINITY, 0.0)
    };
    let patches = (0..count)
        .map(|j| {
            let x = from + 2.0 * wheelbase * f64::from(j);
            Region::rect(sand, x, x + wheelbase, y_from, y_to)
        })
        .collect();
    let one_four = four;
    let one_map = Patches {
        base: cement,
        patches,
    };
    // diagonal: a six-wheel robot across a band
    let six = d.scenario::<3>(ideal);
    let width = d.rng.random_range(0.4..0.8);
    let angle =
        d.rng.random_range(PI / 6.0..PI / 3.0) * if d.rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let centre = d.rng.random_range(1.2..1.8);
    let band = Region::band(sand, (centre, 0.0), width, angle).expect("a valid band");
    // the gyro last, so every draw before it stays what it was
    let gyro = GyroModel::draw(&mut d.rng);
    let side = in_every_mode(side_four, &strip, cement, unlagged, gyro);
    let one = in_every_mode(one_four, &one_map, cement, unlagged, gyro);
    let diagonal = in_every_mode(
        six,
        &Patches {
            base: cement,
            patches: vec![band],
        },
        cement,
        unlagged,
        gyro,
    );
    (
        [side.0, one.0, diagonal.0],
        slip_ratio,
        speed,
        [side.1, one.1, diagonal.1],
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = cli::parse();
    let (cases, first) = (args.cases, args.draws.first);
    let [motors, drivers, sensors, wheels] = args.draws.exact();
    let ideal = Ideal {
        motors,
        drivers,
        sensors,
        wheels,
    };
    print_exact(
        &["motors", "drivers", "sensors", "wheels"],
        &[motors, drivers, sensors, wheels],
    );
    let unlagged = args.unlagged_lead;
    if unlagged {
        println!("robust mode: the slip's lead unlagged (--unlagged-lead)");
    }
    let t = Instant::now();
    let bar = cli::progress(cases, "cases");
    let all: Vec<([Runs; 3], f64, f64, [Late; 3])> = (first..first + cases)
        .into_par_iter()
        .map(|k| {
            let c = run_case(k, ideal, unlagged);
            bar.inc(1);
            c
        })
        .collect();
    bar.finish_and_clear();
    let out: Vec<[Runs; 3]> = all.iter().map(|c| c.0).collect();
    // every layout in every mode, on its map and on uniform cement
    let runs = cases as usize * LAYOUTS.len() * MODES.len() * 2;
    println!(
        "{cases} cases (seeds {first}..{}), {runs} runs in {:.2} s",
        first + cases,
        t.elapsed().as_secs_f64()
    );
    println!(
        "{:<22} {:<23} {}",
        "layout",
        "mode",
        shared::ModeStats::header(5, 8)
    );
    let mut summary = String::from(
        "layout,mode,reduction_p10,reduction_median,reduction_p90,better_pct,at_least_5x_pct,at_least_10x_pct,lost,max_y_median_m,max_y_p90_m,cement_max_y_median_m,cement_max_y_p90_m,cement_ok_pct\n",
    );
    for (l, layout) in LAYOUTS.iter().enumerate() {
        for (m, mode) in MODES.iter().enumerate().skip(1) {
            let r: Vec<f64> = out.iter().map(|c| reduction(c, l, m)).collect();
            let n = r.len() as f64;
            let lost = out.iter().filter(|c| !c[l][m].1).count();
            let flat: Vec<f64> = out.iter().map(|c| c[l][m].2).collect();
            let ok =
                100.0 * out.iter().filter(|c| c[l][m].2 <= c[l][0].2 + 1e-3).count() as f64 / n;
            let row = shared::ModeStats::of(r, lost, flat, ok);
            println!("{layout:<22} {mode:<23} {}", row.columns(5, 8));
            let mut with: Vec<f64> = out.iter().map(|c| c[l][m].0).collect();
            with.sort_by(f64::total_cmp);
            let [cm, c9] = row.cement;
            let _ = writeln!(
                summary,
                "{},{},{},{lost},{},{},{cm},{c9},{ok}",
                cli::csv_field(layout),
                cli::csv_field(mode),
                row.reduction_fields(),
                quantile(&with, 0.5),
                quantile(&with, 0.9),
            );
        }
        let mut none: Vec<f64> = out.iter().map(|c| c[l][0].0).collect();
        none.sort_by(f64::total_cmp);
        let mut flat: Vec<f64> = out.iter().map(|c| c[l][0].2).collect();
        flat.sort_by(f64::total_cmp);
        println!(
            "{layout:<22} {:<23} max|y| median {:.3} m, 90 % {:.3} m; on cement median {:.3} m, 90 % {:.3} m",
            MODES[0],
            quantile(&none, 0.5),
            quantile(&none, 0.9),
            quantile(&flat, 0.5),
            quantile(&flat, 0.9)
        );
        let lost = out.iter().filter(|c| !c[l][0].1).count();
        let _ = writeln!(
            summary,
            "{},{},,,,,,,{lost},{},{},{},{},",
            cli::csv_field(layout),
            cli::csv_field(MODES[0]),
            quantile(&none, 0.5),
            quantile(&none, 0.9),
            quantile(&flat, 0.5),
            quantile(&flat, 0.9),
        );
    }
    // the runs lost where the robot without the algorithm arrives, run again with a longer
    // time limit: a slow crossing that holds the line, or a robot that went astray
    for (l, layout) in LAYOUTS.iter().enumerate() {
        for (m, mode) in MODES.iter().enumerate().skip(1) {
            let late: Vec<String> = all
                .iter()
                .zip(first..)
                .filter_map(|(c, k)| {
                    c.3[l][m].map(|(arrived, t, y)| {
                        if arrived {
                            format!("case {k} arrives at {t:.1} s, max|y| {y:.3} m")
                        } else {
                            format!("case {k} not by {LONG_TIME:.0} s, max|y| {y:.3} m")
                        }
                    })
                })
                .collect();
            if !late.is_empty() {
                println!(
                    "{layout}, {mode}: lost where none arrives, run again for {LONG_TIME:.0} s: {}",
                    late.join("; ")
                );
            }
        }
    }
    // where it holds and where it does not: the robust mode on the side layout by how far
    // the true sand's slip is from the one its traction model assumes, and by speed
    let median = |keep: &dyn Fn(f64, f64) -> bool| {
        let r: Vec<f64> = all
            .iter()
            .filter(|c| keep(c.1, c.2))
            .map(|c| reduction(&c.0, 0, 2))
            .collect();
        shared::median_count(r)
    };
    let bands = [(0.0, 0.6), (0.6, 0.8), (0.8, 1.2), (1.2, 9.0)];
    let row = |csv: &mut String, lo: f64, hi: f64, (m, n): (f64, usize)| {
        let median = if n == 0 { String::new() } else { m.to_string() };
        let _ = writeln!(csv, "{lo},{hi},{median},{n}");
        (m, n)
    };
    let mut by_slip = String::from("from,to,median,cases\n");
    let parts = by_bands(&bands, 1, "", |lo, hi| {
        row(
            &mut by_slip,
            lo,
            hi,
            median(&|ratio, _| ratio >= lo && ratio < hi),
        )
    });
    println!("side layout, robust mode by true/assumed slip: median (cases) {parts}");
    let mut by_speed = String::from("from,to,median,cases\n");
    let parts = by_bands(
        &[(0.15, 0.2), (0.2, 0.25), (0.25, 0.3)],
        2,
        " m/s",
        |lo, hi| row(&mut by_speed, lo, hi, median(&|_, v| v >= lo && v < hi)),
    );
    println!("side layout, robust mode by speed: median (cases) {parts}");
    std::fs::create_dir_all(&args.out)?;
    std::fs::write(args.out.join("summary.csv"), summary)?;
    std::fs::write(args.out.join("by_slip.csv"), by_slip)?;
    std::fs::write(args.out.join("by_speed.csv"), by_speed)?;
    shared::register_font()?;
    plot_reductions(&args.out.join("reductions.png"), &out)?;
    eprintln!(
        "summary.csv, by_slip.csv, by_speed.csv and reductions.png written to {}",
        args.out.display()
    );
    Ok(())
}

/// The figure: per layout the distribution (CDF) of the reduction in the paper's law and
/// the robust mode.
fn plot_reductions(path: &Path, out: &[[Runs; 3]]) -> shared::Plot {
    let root = BitMapBackend::new(path, (1300, 1200)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((LAYOUTS.len(), 1));
    let hi = shared::decade_above(out.iter().flat_map(|c| {
        (0..LAYOUTS.len()).flat_map(move |l| (1..MODES.len()).map(move |m| reduction(c, l, m)))
    }));
    for (l, (layout, panel)) in LAYOUTS.iter().zip(&panels).enumerate() {
        let series: Vec<(&str, Vec<f64>, RGBColor)> = (1..MODES.len())
            .map(|m| {
                let r = out.iter().map(|c| reduction(c, l, m)).collect();
                (MODES[m], r, shared::PALETTE[m - 1])
            })
            .collect();
        shared::cdf_panel(
            panel,
            &format!("{layout}: reduction of max|y| over {} cases", out.len()),
            hi,
            &series,
        )?;
    }
    root.present()?;
    Ok(())
}
