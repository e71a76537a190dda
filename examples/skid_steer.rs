//! The sand/cement experiment on skid-steer robots: a four-wheel robot (two axles, 0.2 m
//! apart) and a six-wheel one (three axles, 0.15 m apart) drive 3 m along a straight line at
//! 0.3 m/s (`sim::SkidScenario::platform`), each wheel with its own motor, observer and
//! speed loop, one torque-difference correction for the robot.
//!
//! ```sh
//! cargo run --release --example skid_steer              # writes into target/skid_steer/
//! cargo run --release --example skid_steer -- --out DIR
//! ```
//!
//! Cases:
//!
//! 1. four wheels, both left wheels on sand from x = 0.8 m to 2.3 m
//!    (`Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.8, 2.3)`);
//! 2. four wheels, only the front-left wheel on sand: four sand patches left of the line
//!    (y ≥ 0), each as long as the wheelbase (0.2 m) and a wheelbase apart, from x = 0.9 m.
//!    A wheel's contact is a point, so while the robot keeps the line at most one left wheel
//!    is on sand at any moment: the front-left enters each patch first, and the rear-left
//!    enters it as the front-left leaves. The sand is always under a single wheel, never
//!    under a whole side;
//! 3. six wheels crossing a sand band 0.6 m wide at 45° through (1.5 m, 0)
//!    (`Region::band(Ground::SAND, (1.5, 0.0), 0.6, FRAC_PI_4)` on cement): the wheels meet
//!    it one after the other, the right ones first;
//! 4. both robots on uniform cement: the drift that no mode may make worse;
//! 5. (table only) the four-wheel robot with both left wheels on Wong's dry sand
//!    (`SoilParams::DRY_SAND`) from x = 0.8 m to 2.3 m, the Bekker–Wong model turned into the
//!    ground under a 5 cm wide wheel at its load (`SkidSteerParams::bekker_wong_ground`).
//!
//! Modes, all with `sim::skid_steer_controller` (the platform's tuning with each wheel's
//! load from the robot's mass, what `SkidScenario::platform` uses): without the algorithm
//! (correction off), the paper's law, the robust mode for several axles
//! (`.robust_skid_steer(slip_params())` of it: the side memory, ω_h = 2 rad/s and the heading memory's
//! slip lead through a lag of the slip estimate's own lag), and that mode with the lead
//! unlagged ("unlagged lead", `HeadingParams::lead_lag` = 0, as in the two-wheel robust
//! mode); with a yaw-rate gyro at the worst corner of the datasheet ranges
//! (`sim::gyro::GyroModel::worst_corner`: turn-on bias 0.5 °/s, 0.02 °/s/√Hz, scale +2 %,
//! 16 bits, one sample late, after a 1 s standstill), the robust mode with the two-wheel
//! gyro mode's loops ("robust + gyro": `DriveParams::robust_gyro`'s speed loops and heading
//! bandwidth and its gyro settings, as `skid_study` runs it) and the usual IMU stack on the
//! same loops ("gyro loop alone": the heading loop on the integrated gyro, no
//! torque-difference law, no baselines, side memory, slip model or fault checks). It prints
//! one table (max|y|, final y,
//! whether the robot reached x = 3 m within the scenario's 30 s, the time, the reduction
//! max|y| without / max|y| with, taken as 0 for a run that does not arrive, and the share of
//! periods the torque controller was active, and the terrain monitor's share of counted
//! samples right over all wheels, `terr_rel` relative to the start ground and `terr_own` on
//! the plant's own motors, both with the yaw's scrub taken out (`MonitorParams::scrub` from
//! the robot's own μ_y and ε_y, and the body's yaw rate as a gyro measures it), and
//! `own_noyaw` on the plant's own motors without it; counted: from 1 s, above 5 rad/s, more
//! than 0.5 s from a change of ground under the wheel), each wheel's share in the robust
//! mode, the ringing and chatter of each run's speed references (the RMS of the sides'
//! difference ω*_R − ω*_L, motor rad/s, from 1 s on through a 1–20 Hz band, 2nd-order
//! Butterworth high-pass at 1 Hz then low-pass at 20 Hz, and through a 20 Hz high-pass), and
//! the targets: the
//! two-left-wheels case reduced at least 10x, the single-wheel case at least 5x, and on
//! cement max|y| no larger than without the algorithm. It writes into the output folder:
//!
//! - `paths.png`: one panel per case, the path y(x) of the robot's centre in each mode, the
//!   sand shaded (the map at the plotted point; the left wheels run at y + L, the right ones
//!   at y − L, L the half track). A path that leaves the panel ends in a cross, its max|y|
//!   in the legend;
//! - `torques.png`: case 2 in the robust mode, every wheel's estimated reaction torque
//!   against time (top) and each wheel's standout, its reaction torque minus its side's mean
//!   (bottom), both as means over 10 ms, with the periods the front-left or the rear-left
//!   wheel is on sand shaded.
//!
//! The figures' text is set in DejaVu Sans, embedded in the binary by the `dejavu` crate.

mod shared;
use shared::{range, register_font};
use std::f64::consts::FRAC_PI_4;
use std::fs;
use std::path::{Path, PathBuf};
use terrain_observer::sim::ground::slip_params;

use plotters::prelude::*;
use terrain_observer::sim::gyro::{GyroFault, GyroModel};
use terrain_observer::sim::{
    Ground, Metrics, Patch, Patches, Region, SkidRunResult, SkidScenario, SkidTraceRow, SoilParams,
    TerrainMap,
};
use terrain_observer::terrain::{
    MonitorInput, MonitorOutput, MonitorParams, Reference, ScrubParams, SensorNoise,
    TerrainClasses, TerrainMonitor,
};
use terrain_observer::{DriveParams, Error};

/// The two-left-wheels case's target reduction of max|y|.
const TARGET_SIDE: f64 = 10.0;
/// The platform wheel's width for the Bekker–Wong ground, m.
const WHEEL_WIDTH: f64 = 0.05;
/// The single-wheel case's target reduction of max|y|.
const TARGET_WHEEL: f64 = 5.0;
/// The paths' y axis never spans more than ±this (m); a path beyond it leaves the panel.
const Y_CAP: f64 = 0.4;

/// A mode: its name, whether the correction is on, the controller, and whether the robot
/// carries the gyro.
type Mode = (&'static str, bool, DriveParams<f64>, bool);

/// The modes, in the order of every row; the robust mode is the third.
fn modes<const N: usize>() -> [Mode; 6] {
    let p = SkidScenario::<N>::platform().controller;
    let robust = p.robust_skid_steer(slip_params());
    let mut unlagged = robust;
    if let Some(h) = unlagged.heading.as_mut() {
        h.lead_lag = None;
    }
    let gyro = shared::with_gyro_loops(robust, None);
    [
        ("without", false, p, false),
        ("paper's law", true, p, false),
        ("robust", true, robust, false),
        ("unlagged lead", true, unlagged, false),
        ("robust + gyro", true, gyro, true),
        (
            "gyro loop alone",
            true,
            shared::gyro_loop_alone(p, gyro.speed, gyro.heading),
            true,
        ),
    ]
}

const COLOURS: [RGBColor; 6] = [
    RGBColor(210, 40, 40),
    RGBColor(40, 70, 210),
    RGBColor(20, 150, 60),
    RGBColor(230, 150, 20),
    RGBColor(140, 50, 170),
    RGBColor(40, 170, 190),
];

/// One run, reduced to what the table and the paths figure need.
struct Run {
    mode: &'static str,
    metrics: Metrics,
    path: Vec<(f64, f64)>,
    /// the terrain monitor's share of counted samples right, per wheel ([axle][side]) and
    /// over all wheels: relative to the start ground, and on the plant's own motors, both
    /// with the scrub taken out; on the plant's own motors without it
    terrain: [(Vec<f64>, f64); 3],
    /// the sides' reference difference's RMS from 1 s on through 1–20 Hz and above 20 Hz,
    /// motor rad/s
    ringing: (f64, f64),
}

/// The ringing and chatter of a run (see the [module docs](self)).
fn ringing<const N: usize>(trace: &[SkidTraceRow<N>], sample_time: f64) -> (f64, f64) {
    let d: Vec<f64> = trace
        .iter()
        .map(|r| r.reference_rad_s[1] - r.reference_rad_s[0])
        .collect();
    let fs = 1.0 / sample_time;
    let from = |k: usize| trace[k].t_s >= 1.0;
    (
        shared::rms_where(&shared::band_1_20(&d, fs), from),
        shared::rms_where(&shared::biquad(&d, fs, 20.0, true), from),
    )
}

/// Samples this close to a change of ground under a wheel (s), before this time (s), or
/// slower than this (rad/s) are not counted in the terrain monitor's share.
const TERRAIN_MARGIN: f64 = 0.5;
const TERRAIN_FROM: f64 = 1.0;
const TERRAIN_MIN_SPEED: f64 = 5.0;

/// The terrain monitor (on `reference`, three classes, the scenario's sensors) over run
/// `r`'s observer torques and measured speeds: the share of counted samples whose class is
/// the true ground's (cement firm, sand loose), per wheel and over all wheels. With
/// `scrub`, the monitor takes the yaw's scrub out (`MonitorParams::scrub` from the robot's
/// own contact, μ_y and ε_y, and the body's yaw rate as a gyro measures it, here the
/// simulated heading's difference per period).
fn terrain_share<const N: usize>(
    scenario: &SkidScenario<N>,
    r: &SkidRunResult<N>,
    reference: Reference,
    scrub: bool,
) -> Result<(Vec<f64>, f64), Error> {
    let sensors = SensorNoise {
        counts_per_rev: scenario.sensors.counts_per_rev,
        encoder_ratio: 1.0,
        current_noise: scenario.sensors.current_noise,
    };
    let p = MonitorParams {
        classes: TerrainClasses::with_medium(),
        ..MonitorParams::from_drive(&scenario.controller, sensors, reference)
    };
    let robot = &scenario.robot;
    let p = MonitorParams {
        scrub: scrub
            .then(|| {
                ScrubParams::from_contact(
                    robot.lateral_friction,
                    robot.lateral_epsilon,
                    &robot.axle_x,
                    p.wheel,
                    robot.half_track,
                    robot.yaw_inertia,
                )
            })
            .transpose()?,
        ..p
    };
    let mut m = TerrainMonitor::<f64, N>::new(p)?;
    let ts = scenario.controller.sample_time;
    let mut heading = r.trace.first().map_or(0.0, |row| row.heading_rad);
    let truth = |g: &str| {
        if g.contains("sand") {
            Some(2u8)
        } else if g == "cement" {
            Some(0)
        } else {
            None
        }
    };
    let outs: Vec<MonitorOutput<f64, N>> = r
        .trace
        .iter()
        .map(|row| {
            let yaw_rate = (row.heading_rad - heading) / ts;
            heading = row.heading_rad;
            m.step(&MonitorInput {
                torque: row.torque_est_nm,
                speed: row.speed_rad_s,
                acceleration: None,
                yaw_rate: Some(yaw_rate),
            })
        })
        .collect::<Result<_, _>>()?;
    let mut shares = Vec::new();
    let (mut all_n, mut all_ok) = (0usize, 0usize);
    for axle in 0..N {
        for side in 0..2 {
            let ground: Vec<&str> = r.trace.iter().map(|row| row.ground[axle][side]).collect();
            let changes: Vec<f64> = (1..ground.len())
                .filter(|&k| ground[k] != ground[k - 1])
                .map(|k| r.trace[k].t_s)
                .collect();
            let (mut n, mut ok) = (0usize, 0usize);
            for (k, row) in r.trace.iter().enumerate() {
                let near = changes
                    .iter()
                    .any(|c| (row.t_s - c).abs() <= TERRAIN_MARGIN);
                let Some(g) = truth(ground[k]) else { continue };
                if row.t_s < TERRAIN_FROM
                    || row.speed_rad_s[axle][side].abs() < TERRAIN_MIN_SPEED
                    || near
                {
                    continue;
                }
                n += 1;
                ok += usize::from(outs[k].wheels[axle][side].class == Some(g));
            }
            shares.push(if n == 0 {
                f64::NAN
            } else {
                100.0 * ok as f64 / n as f64
            });
            all_n += n;
            all_ok += ok;
        }
    }
    let all = if all_n == 0 {
        f64::NAN
    } else {
        100.0 * all_ok as f64 / all_n as f64
    };
    Ok((shares, all))
}

/// A case: its table label, the panel's title, and one list of runs per robot.
struct Case {
    label: &'static str,
    title: &'static str,
    map: Box<dyn TerrainMap>,
    robots: Vec<(&'static str, Vec<Run>)>,
}

impl Case {
    /// A table row's label: the case, with the robot where the case has several.
    fn row_label(&self, robot: &str) -> String {
        if self.robots.len() > 1 {
            format!("{robot} {}", self.label)
        } else {
            self.label.to_string()
        }
    }
}

fn run_modes<const N: usize>(
    map: &dyn TerrainMap,
    mut keep: impl FnMut(&'static str, &SkidRunResult<N>),
) -> Result<Vec<Run>, Box<dyn std::error::Error>> {
    let mut runs = Vec::new();
    for (mode, correction, controller, gyro) in modes::<N>() {
        let scenario = SkidScenario::<N> {
            correction,
            controller,
            gyro: gyro.then(|| (GyroModel::worst_corner(), GyroFault::None)),
            ..SkidScenario::platform()
        };
        let r = scenario.run(map, true)?;
        keep(mode, &r);
        let terrain = [
            terrain_share(&scenario, &r, Reference::Relative, true)?,
            terrain_share(&scenario, &r, Reference::Identified, true)?,
            terrain_share(&scenario, &r, Reference::Identified, false)?,
        ];
        runs.push(Run {
            mode,
            metrics: r.metrics,
            terrain,
            ringing: ringing(&r.trace, controller.sample_time),
            // every 10th period (10 ms) and the last: a smooth line at the figure's resolution
            path: r
                .trace
                .iter()
                .step_by(10)
                .chain(r.trace.last())
                .map(|row| (row.x_m, row.y_m))
                .collect(),
        });
    }
    Ok(runs)
}

/// max|y| without over max|y| with; 0 for a run that does not arrive.
fn reduction(without: &Metrics, with: &Metrics) -> f64 {
    if with.reached {
        without.max_lateral_m / with.max_lateral_m
    } else {
        0.0
    }
}

mod cli;

/// The sand/cement experiment on four- and six-wheel skid-steer robots: the table, the
/// targets and the figures.
#[derive(clap::Parser)]
#[command(name = "skid_steer", version)]
struct Args {
    /// Where the figures go
    #[arg(long, value_name = "DIR", default_value = "target/skid_steer")]
    out: PathBuf,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let Args { out } = cli::parse();
    fs::create_dir_all(&out)?;
    register_font()?;

    let wheelbase = 0.2;
    let single: Vec<Region> = (0..4)
        .map(|j| {
            let x0 = 0.9 + 2.0 * wheelbase * f64::from(j);
            Region::rect(Ground::SAND, x0, x0 + wheelbase, 0.0, f64::INFINITY)
        })
        .collect();
    let band = Region::band(Ground::SAND, (1.5, 0.0), 0.6, FRAC_PI_4)?;
    // Wong's dry sand under a wheel of the four-wheel platform (5 cm wide) at its own load
    let dry_sand = SkidScenario::<2>::platform().robot.bekker_wong_ground(
        SoilParams::DRY_SAND,
        WHEEL_WIDTH,
        0,
    )?;
    let mut cases = vec![
        Case {
            label: "4w left wheels on sand",
            title: "Four wheels: both left wheels on sand (x 0.8–2.3 m)",
            map: Box::new(Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.8, 2.3)),
            robots: Vec::new(),
        },
        Case {
            label: "4w front-left on sand",
            title: "Four wheels: sand under one left wheel at a time",
            map: Box::new(Patches {
                base: Ground::CEMENT,
                patches: single,
            }),
            robots: Vec::new(),
        },
        Case {
            label: "6w diagonal sand band",
            title: "Six wheels: a sand band 0.6 m wide at 45°",
            map: Box::new(Patches {
                base: Ground::CEMENT,
                patches: vec![band],
            }),
            robots: Vec::new(),
        },
        Case {
            label: "cement",
            title: "Uniform cement (four wheels solid, six wheels thin)",
            map: Box::new(Patches {
                base: Ground::CEMENT,
                patches: Vec::new(),
            }),
            robots: Vec::new(),
        },
        Case {
            label: "4w left on B-W dry sand",
            title: "Four wheels: both left wheels on Wong's dry sand",
            map: Box::new(Patch::left_strip(Ground::CEMENT, dry_sand, 0.8, 2.3)),
            robots: Vec::new(),
        },
    ];
    let mut torque_trace: Vec<SkidTraceRow<2>> = Vec::new();
    for (i, case) in cases.iter_mut().enumerate() {
        let map = case.map.as_ref();
        case.robots = match i {
            0 => vec![("4w", run_modes::<2>(map, |_, _| {})?)],
            1 => vec![(
                "4w",
                run_modes::<2>(map, |mode, r| {
                    if mode == "robust" {
                        torque_trace = r.trace.clone();
                    }
                })?,
            )],
            2 => vec![("6w", run_modes::<3>(map, |_, _| {})?)],
            3 => vec![
                ("4w", run_modes::<2>(map, |_, _| {})?),
                ("6w", run_modes::<3>(map, |_, _| {})?),
            ],
            _ => vec![("4w", run_modes::<2>(map, |_, _| {})?)],
        };
    }

    println!(
        "terrain-observer: skid-steer robots, 0.3 m/s for 3 m (at most 30 s), four wheels 0.2 m and six wheels 0.15 m between axles"
    );
    println!(
        "{:<26} {:<15} {:>9} {:>9} {:>7} {:>7} {:>9} {:>7} {:>8} {:>8} {:>9}",
        "case",
        "mode",
        "max|y|_m",
        "y_final",
        "reached",
        "time_s",
        "reduction",
        "active",
        "terr_rel",
        "terr_own",
        "own_noyaw"
    );
    for case in &cases {
        for (robot, runs) in &case.robots {
            let label = case.row_label(robot);
            let without = &runs[0].metrics;
            for run in runs {
                let m = &run.metrics;
                println!(
                    "{:<26} {:<15} {:>9.4} {:>+9.4} {:>7} {:>7.2} {:>8.1}x {:>6.1}% {:>7.1}% {:>7.1}% {:>8.1}%",
                    label,
                    run.mode,
                    m.max_lateral_m,
                    m.final_lateral_m,
                    if m.reached { "yes" } else { "no" },
                    m.time_s,
                    reduction(without, m),
                    100.0 * m.active_fraction,
                    run.terrain[0].1,
                    run.terrain[1].1,
                    run.terrain[2].1
                );
            }
        }
    }

    println!();
    println!(
        "terrain monitor, robust mode, the scrub taken out: share of each wheel's counted samples right, front to rear, left | right (relative to the start ground / on the plant's own motors):"
    );
    for case in &cases {
        for (robot, runs) in &case.robots {
            let wheels = |shares: &[f64]| {
                shares
                    .chunks(2)
                    .map(|w| format!("{:.1} | {:.1}", w[0], w[1]))
                    .collect::<Vec<_>>()
                    .join(" ; ")
            };
            let label = format!(
                "{robot} {}",
                case.label
                    .trim_start_matches("4w ")
                    .trim_start_matches("6w ")
            );
            println!(
                "  {label:<26} {}  /  {}",
                wheels(&runs[2].terrain[0].0),
                wheels(&runs[2].terrain[1].0)
            );
        }
    }
    println!();
    println!(
        "ringing and chatter of the references' difference from 1 s on, motor rad/s: 1-20 Hz / above 20 Hz"
    );
    println!(
        "{:<26} {}",
        "case",
        modes::<1>().map(|m| format!("{:>17}", m.0)).join("")
    );
    for case in &cases {
        for (robot, runs) in &case.robots {
            let label = case.row_label(robot);
            let cells: String = runs
                .iter()
                .map(|r| format!("{:>17}", format!("{:.3} / {:.3}", r.ringing.0, r.ringing.1)))
                .collect();
            println!("{label:<26} {cells}");
        }
    }
    println!();
    println!(
        "targets: left wheels on sand reduced >= {TARGET_SIDE}x, front-left on sand >= {TARGET_WHEEL}x, cement max|y| <= without"
    );
    for k in 1..modes::<1>().len() {
        let mode = modes::<1>()[k].0;
        let check = |case: usize, target: f64| {
            let runs = &cases[case].robots[0].1;
            let r = reduction(&runs[0].metrics, &runs[k].metrics);
            format!("{r:.1}x ({})", if r >= target { "met" } else { "not met" })
        };
        let cement_ok = cases[3].robots.iter().all(|(_, runs)| {
            runs[k].metrics.reached
                && runs[k].metrics.max_lateral_m <= runs[0].metrics.max_lateral_m
        });
        println!(
            "  {mode:<15} left wheels {}, front-left {}, cement {}",
            check(0, TARGET_SIDE),
            check(1, TARGET_WHEEL),
            if cement_ok {
                "not worse (met)"
            } else {
                "worse (not met)"
            }
        );
    }

    let half_track = SkidScenario::<2>::platform().robot.half_track;
    plot_paths(&out.join("paths.png"), &cases, half_track)?;
    plot_torques(&out.join("torques.png"), &torque_trace)?;
    println!("figures written to {}", out.display());
    Ok(())
}

type Plot = Result<(), Box<dyn std::error::Error>>;
type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

const SAND_SHADE: RGBColor = RGBColor(235, 210, 150);

fn plot_paths(path: &Path, cases: &[Case], half_track: f64) -> Plot {
    let root = BitMapBackend::new(path, (1400, 900)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(
        &format!(
            "Paths y(x) of the robot's centre (shaded: sand; the left wheels run at y + {half_track} m)"
        ),
        ("sans-serif", 24),
    )?;
    for (case, area) in cases.iter().zip(root.split_evenly((2, 2))) {
        path_panel(&area, case)?;
    }
    root.present()?;
    Ok(())
}

fn path_panel(area: &Area, case: &Case) -> Plot {
    let max_y = case
        .robots
        .iter()
        .flat_map(|(_, runs)| runs.iter().map(|r| r.metrics.max_lateral_m))
        .fold(0.0, f64::max);
    let span = (1.15 * max_y).clamp(0.05, Y_CAP);
    let (lo, hi) = (-span, span);
    let (x_lo, x_hi) = (-0.1, 3.1);
    let mut c = ChartBuilder::on(area)
        .caption(case.title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(x_lo..x_hi, lo..hi)?;
    c.configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m] (left +)")
        .label_style(("sans-serif", 14))
        .draw()?;
    // the sand, sampled from the map cell by cell
    let (nx, ny) = (640, 320);
    let (dx, dy) = ((x_hi - x_lo) / f64::from(nx), (hi - lo) / f64::from(ny));
    let mut cells = Vec::new();
    for i in 0..nx {
        for j in 0..ny {
            let (x, y) = (x_lo + dx * f64::from(i), lo + dy * f64::from(j));
            if case.map.ground_at(x + 0.5 * dx, y + 0.5 * dy).name == Ground::SAND.name {
                cells.push(Rectangle::new(
                    [(x, y), (x + dx, y + dy)],
                    SAND_SHADE.filled(),
                ));
            }
        }
    }
    c.draw_series(cells)?;
    c.draw_series(LineSeries::new(
        [(0.0, 0.0), (3.0, 0.0)],
        BLACK.stroke_width(1),
    ))?;
    for (robot, runs) in &case.robots {
        let width = if *robot == "6w" && case.robots.len() > 1 {
            1
        } else {
            3
        };
        for (run, colour) in runs.iter().zip(COLOURS) {
            // the path up to where it leaves the panel
            let inside: Vec<(f64, f64)> = run
                .path
                .iter()
                .copied()
                .take_while(|&(x, y)| y > lo && y < hi && x > x_lo && x < x_hi)
                .collect();
            let mut label = if case.robots.len() > 1 {
                format!("{robot} {}", run.mode)
            } else {
                run.mode.to_string()
            };
            label += &format!(", max|y| {:.3} m", run.metrics.max_lateral_m);
            if !run.metrics.reached {
                label += ", not arrived";
            }
            c.draw_series(LineSeries::new(
                inside.iter().copied(),
                colour.stroke_width(width),
            ))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(width))
            });
            if inside.len() < run.path.len()
                && let Some(&end) = inside.last()
            {
                c.draw_series(std::iter::once(Cross::new(end, 8, colour.stroke_width(3))))?;
            }
        }
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .label_font(("sans-serif", 14))
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

/// The periods (1 ms) averaged into one point of the torque figure.
const MEAN_PERIODS: usize = 10;

/// One line of a wheel plot: label, the value taken from a row, colour.
type Series = (&'static str, fn(&SkidTraceRow<2>) -> f64, RGBColor);

const WHEELS: [(&str, usize, usize, RGBColor); 4] = [
    ("front-left", 0, 0, RGBColor(210, 30, 30)),
    ("rear-left", 1, 0, RGBColor(240, 140, 40)),
    ("front-right", 0, 1, RGBColor(30, 60, 200)),
    ("rear-right", 1, 1, RGBColor(40, 170, 200)),
];

fn plot_torques(path: &Path, rows: &[SkidTraceRow<2>]) -> Plot {
    let root = BitMapBackend::new(path, (1200, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(400);
    let torque: [Series; 4] = [
        (WHEELS[0].0, |r| 1e3 * r.torque_est_nm[0][0], WHEELS[0].3),
        (WHEELS[1].0, |r| 1e3 * r.torque_est_nm[1][0], WHEELS[1].3),
        (WHEELS[2].0, |r| 1e3 * r.torque_est_nm[0][1], WHEELS[2].3),
        (WHEELS[3].0, |r| 1e3 * r.torque_est_nm[1][1], WHEELS[3].3),
    ];
    let standout: [Series; 4] = [
        (WHEELS[0].0, |r| 1e3 * r.standout_nm[0][0], WHEELS[0].3),
        (WHEELS[1].0, |r| 1e3 * r.standout_nm[1][0], WHEELS[1].3),
        (WHEELS[2].0, |r| 1e3 * r.standout_nm[0][1], WHEELS[2].3),
        (WHEELS[3].0, |r| 1e3 * r.standout_nm[1][1], WHEELS[3].3),
    ];
    wheel_panel(
        &top,
        "Four wheels, one left wheel at a time on sand, robust mode: estimated reaction torques (10 ms means)",
        "torque at motor [mN·m]",
        rows,
        &torque,
    )?;
    wheel_panel(
        &bottom,
        "each wheel's standout: its reaction torque minus its side's mean (10 ms means)",
        "standout [mN·m]",
        rows,
        &standout,
    )?;
    root.present()?;
    Ok(())
}

fn wheel_panel(
    area: &Area,
    caption: &str,
    y_desc: &str,
    rows: &[SkidTraceRow<2>],
    series: &[Series],
) -> Plot {
    let t_max = rows.last().map_or(1.0, |r| r.t_s);
    // the means over 10 ms: the estimates' quantisation and current noise averaged out
    let mean = |f: fn(&SkidTraceRow<2>) -> f64| -> Vec<(f64, f64)> {
        rows.chunks(MEAN_PERIODS)
            .map(|c| {
                let n = c.len() as f64;
                (
                    c.iter().map(|r| r.t_s).sum::<f64>() / n,
                    c.iter().map(f).sum::<f64>() / n,
                )
            })
            .collect()
    };
    let lines: Vec<Vec<(f64, f64)>> = series.iter().map(|s| mean(s.1)).collect();
    let (lo, hi) = range(lines.iter().flatten().map(|p| p.1));
    let mut c = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 20))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..t_max, lo..hi)?;
    c.configure_mesh().x_desc("t [s]").y_desc(y_desc).draw()?;
    // the periods the front-left (darker) or the rear-left (lighter) wheel is on sand
    for (axle, shade, label) in [
        (0, SAND_SHADE, "front-left on sand"),
        (1, RGBColor(245, 232, 200), "rear-left on sand"),
    ] {
        let on = |r: &SkidTraceRow<2>| r.ground[axle][0] == Ground::SAND.name;
        let mut spans = Vec::new();
        let mut start = None;
        for r in rows {
            match (start, on(r)) {
                (None, true) => start = Some(r.t_s),
                (Some(t0), false) => {
                    spans.push((t0, r.t_s));
                    start = None;
                }
                _ => {}
            }
        }
        if let Some(t0) = start {
            spans.push((t0, t_max));
        }
        c.draw_series(
            spans
                .into_iter()
                .map(|(a, b)| Rectangle::new([(a, lo), (b, hi)], shade.filled())),
        )?
        .label(label)
        .legend(move |(x, y)| Rectangle::new([(x, y - 6), (x + 20, y + 6)], shade.filled()));
    }
    for (&(label, _, colour), line) in series.iter().zip(lines) {
        c.draw_series(LineSeries::new(line, colour.stroke_width(2)))?
            .label(label)
            .legend(move |(x, y)| {
                PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
            });
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}
