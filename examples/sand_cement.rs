//! The paper's experiment in simulation (section 3, Figs. 9 to 13): a two-wheel robot drives
//! 3 m along a straight line at 0.3 m/s; from x = 0.5 m to 2.5 m the left wheel runs on sand
//! while the right stays on cement.
//!
//! ```sh
//! cargo run --release --example sand_cement              # writes into target/sand_cement/
//! cargo run --release --example sand_cement -- --out DIR
//! cargo run --release --example sand_cement -- --params FILE       # the controller from FILE
//! cargo run --release --example sand_cement -- --save-params FILE  # writes the default, exits
//! cargo run --release --example sand_cement -- --plant-seed K      # the plant: a perturbed robot
//! ```
//!
//! A parameters file is `DriveParams<f64>` as JSON (serde), e.g. what the commissioning
//! example writes. With `--params` the controller of every run takes it (validated first;
//! the plant stays the simulated robot): the paper's-law runs without its robust-mode parts
//! (`baseline`, `heading`, `slip`, `gyro`), the robust runs with them, or with their defaults
//! (`DriveParams::robust`) where the file has none (`null`) and with the robust mode's speed
//! loops designed on the file's motors (`robust_of`), and the gyro runs as the robust ones
//! with the gyro mode's loops designed on the file's motors (`gyro_of`). `--save-params` writes the
//! default settings (`DriveParams::platform`, the paper's law), a template that
//! `--params` turns back into exactly the default experiment. `--plant-seed K` replaces the
//! plant's motors by those of the commissioning example's robot of seed K
//! (`sim::rig::perturbed_platform`), so that `commission -- --seed K` and then `sand_cement --
//! --plant-seed K --params target/commission/params.json` run the controller on the robot it
//! was commissioned on.
//!
//! Runs: (1) both wheels on cement, (2) left wheel on sand without the algorithm, (3) with it
//! (the paper's law), (4) the mirror case, right wheel on sand, with it, and (5) the mirror
//! without it, for comparison; then (6–8) cement, left sand and right sand with the robust
//! mode (`DriveParams::robust`, beyond the paper), and (9–11) the same in the gyro mode
//! (`DriveParams::robust_gyro`, the robot carrying a MEMS gyro at the worst corner of the
//! datasheet ranges, `GyroModel::worst_corner`). It prints a table of the metrics, a table of each run's
//! ringing and chatter (the speed references' difference through 1–20 Hz and above 20 Hz,
//! see `ringing`) and writes into the output folder:
//!
//! - `cement.csv`, `sand_without.csv`, `sand_with.csv`, `sand_right_with.csv`,
//!   `sand_right_without.csv`, `cement_robust.csv`, `sand_robust.csv`,
//!   `sand_right_robust.csv`, `cement_gyro.csv`, `sand_gyro.csv`, `sand_right_gyro.csv`:
//!   one row per control period (1 ms). Columns: `t_s` time;
//!   `x_m`, `y_m` position (the line is the x axis, left is +y); `heading_rad`;
//!   `left_speed_rad_s`, `right_speed_rad_s` motor speeds; `left_ref_rad_s`,
//!   `right_ref_rad_s` the speed loops' references after the torque-difference reduction;
//!   `left_torque_est_nm`, `right_torque_est_nm` the rolling torque observers' estimates and
//!   `left_torque_true_nm`, `right_torque_true_nm` the simulator's load torques r·F/n, all at
//!   the motor shaft; `left_slip`, `right_slip` slip ratios; `left_slip_est`,
//!   `right_slip_est`, `heading_est_rad` the robust mode's estimated slips and its heading
//!   memory ψ̂ (0 in the paper's mode); `left_voltage_v`,
//!   `right_voltage_v`; `torque_output_rad_s` the torque controller's output u;
//!   `left_surface`, `right_surface` the terrain estimators' verdicts; `left_ground`,
//!   `right_ground` the true surfaces.
//! - `<run>.png`: reaction torques (estimated and true) and reference and actual speed of
//!   each wheel against time, like the paper's Figs. 9 to 11;
//! - `paths.png`: the XY paths of runs 2, 3, 7 and 10 (and the mirror runs), like Figs. 12
//!   and 13.
//!
//! The figures' text is set in DejaVu Sans, embedded in the binary by the `dejavu` crate, so
//! they are written with their text on any machine, with or without system fonts.

mod shared;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shared::{load_params, range, register_font};
use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};
use terrain_observer::sim::ground::slip_params;

use plotters::prelude::*;
use terrain_observer::DriveParams;
use terrain_observer::sim::gyro::{GyroFault, GyroModel};
use terrain_observer::sim::{
    self, Ground, Metrics, Patch, Scenario, TerrainMap, TraceRow, Uniform, rig::perturbed_platform,
};

const STRIP: (f64, f64) = (0.5, 2.5);

struct Run {
    name: &'static str,
    title: &'static str,
    map: Box<dyn TerrainMap>,
    correction: bool,
    mode: Mode,
}

/// The controller of a run.
#[derive(Clone, Copy, PartialEq)]
enum Mode {
    /// the paper's law
    Paper,
    /// the robust mode (beyond the paper)
    Robust,
    /// the gyro mode (`DriveParams::robust_gyro`), with the datasheet's worst gyro
    Gyro,
}

/// Ringing and chatter of a run: the RMS of the speed references' difference ω*_R − ω*_L
/// (motor rad/s) through a 2nd-order Butterworth high-pass at 1 Hz then a 2nd-order
/// low-pass at 20 Hz (1–20 Hz), from 1 s on and over the strip's interior (x from 0.3 m
/// past its start to its end: the steps at its edges left out), and through a 2nd-order
/// high-pass at 20 Hz (above 20 Hz) from 1 s on; causal biquads (bilinear transform) at the
/// control rate. Last, the 1–20 Hz RMS from 1 s on of the two ideal steps the strip asks
/// for: the difference's mean over the strip's interior, taken at once where the robot's x
/// enters the strip and dropped at once where it leaves it (what a loop that makes the
/// difference the sand needs at the edges without any lag or overshoot shows in that band).
fn ringing(trace: &[TraceRow], sample_time: f64) -> (f64, f64, f64, f64) {
    let d: Vec<f64> = trace
        .iter()
        .map(|r| r.right_ref_rad_s - r.left_ref_rad_s)
        .collect();
    let fs = 1.0 / sample_time;
    let (band, high) = (
        shared::band_1_20(&d, fs),
        shared::biquad(&d, fs, 20.0, true),
    );
    let rms =
        |x: &[f64], keep: &dyn Fn(&TraceRow) -> bool| shared::rms_where(x, |k| keep(&trace[k]));
    let run = |r: &TraceRow| r.t_s >= 1.0;
    let strip = |r: &TraceRow| r.x_m >= STRIP.0 + 0.3 && r.x_m <= STRIP.1;
    let inner: Vec<f64> = d
        .iter()
        .zip(trace)
        .filter(|(_, r)| strip(r))
        .map(|(v, _)| *v)
        .collect();
    let mean = inner.iter().sum::<f64>() / inner.len().max(1) as f64;
    let steps: Vec<f64> = trace
        .iter()
        .map(|r| {
            if r.x_m >= STRIP.0 && r.x_m < STRIP.1 {
                mean
            } else {
                0.0
            }
        })
        .collect();
    let floor = shared::band_1_20(&steps, fs);
    (
        rms(&band, &run),
        rms(&band, &strip),
        rms(&high, &run),
        rms(&floor, &run),
    )
}

mod cli;

/// The paper's sand/cement experiment in simulation: the runs' metrics, CSV traces and
/// figures.
#[derive(clap::Parser)]
#[command(name = "sand_cement", version)]
struct Args {
    /// Where the CSV traces and figures go
    #[arg(long, value_name = "DIR", default_value = "target/sand_cement")]
    out: PathBuf,
    /// Run every controller with the settings of a parameters file (DriveParams<f64> as JSON)
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// Write the default controller settings to FILE (a template for --params) and exit
    #[arg(long, value_name = "FILE")]
    save_params: Option<PathBuf>,
    /// Make the plant's motors those of the commissioning example's robot of seed K
    #[arg(long, value_name = "K")]
    plant_seed: Option<u64>,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = cli::parse();
    if let Some(path) = &args.save_params {
        let template = DriveParams::<f64>::platform();
        fs::write(path, serde_json::to_string_pretty(&template)? + "\n")?;
        println!("default controller settings written to {}", path.display());
        return Ok(());
    }
    let controller = match &args.params {
        Some(path) => Some(load_params(path)?),
        None => None,
    };
    let out = args.out;
    fs::create_dir_all(&out)?;
    let left = || {
        Box::new(Patch::left_strip(
            Ground::CEMENT,
            Ground::SAND,
            STRIP.0,
            STRIP.1,
        ))
    };
    let right = || {
        Box::new(Patch::right_strip(
            Ground::CEMENT,
            Ground::SAND,
            STRIP.0,
            STRIP.1,
        ))
    };
    let runs = [
        Run {
            name: "cement",
            title: "Both wheels on cement",
            map: Box::new(Uniform(Ground::CEMENT)),
            correction: true,
            mode: Mode::Paper,
        },
        Run {
            name: "sand_without",
            title: "Left wheel on sand, without algorithm",
            map: left(),
            correction: false,
            mode: Mode::Paper,
        },
        Run {
            name: "sand_with",
            title: "Left wheel on sand, with algorithm",
            map: left(),
            correction: true,
            mode: Mode::Paper,
        },
        Run {
            name: "sand_right_with",
            title: "Right wheel on sand, with algorithm",
            map: right(),
            correction: true,
            mode: Mode::Paper,
        },
        Run {
            name: "sand_right_without",
            title: "Right wheel on sand, without algorithm",
            map: right(),
            correction: false,
            mode: Mode::Paper,
        },
        Run {
            name: "cement_robust",
            title: "Both wheels on cement, robust mode",
            map: Box::new(Uniform(Ground::CEMENT)),
            correction: true,
            mode: Mode::Robust,
        },
        Run {
            name: "sand_robust",
            title: "Left wheel on sand, robust mode",
            map: left(),
            correction: true,
            mode: Mode::Robust,
        },
        Run {
            name: "sand_right_robust",
            title: "Right wheel on sand, robust mode",
            map: right(),
            correction: true,
            mode: Mode::Robust,
        },
        Run {
            name: "cement_gyro",
            title: "Both wheels on cement, gyro mode",
            map: Box::new(Uniform(Ground::CEMENT)),
            correction: true,
            mode: Mode::Gyro,
        },
        Run {
            name: "sand_gyro",
            title: "Left wheel on sand, gyro mode",
            map: left(),
            correction: true,
            mode: Mode::Gyro,
        },
        Run {
            name: "sand_right_gyro",
            title: "Right wheel on sand, gyro mode",
            map: right(),
            correction: true,
            mode: Mode::Gyro,
        },
    ];
    register_font()?;
    println!(
        "terrain-observer: sand/cement experiment, 0.3 m/s for 3 m, sand from x = {} m to {} m",
        STRIP.0, STRIP.1
    );
    if let Some(path) = &args.params {
        println!("controller settings from {}", path.display());
    }
    if let Some(k) = args.plant_seed {
        println!(
            "plant: the platform with the perturbed motors of seed {k} (sim::rig::perturbed_platform)"
        );
    }
    println!(
        "{:<20} {:>10} {:>10} {:>10} {:>8} {:>8} {:>9} {:>8} {:>14}",
        "run",
        "y_final_m",
        "y_max_m",
        "heading",
        "time_s",
        "path_m",
        "energy_J",
        "active",
        "T_err_rms_mNm"
    );
    let mut traces = Vec::new();
    let mut rings = Vec::new();
    for run in &runs {
        let mut platform = Scenario::platform();
        if let Some(k) = args.plant_seed {
            platform.robot = perturbed_platform(&mut ChaCha8Rng::seed_from_u64(k));
        }
        let scenario = Scenario {
            correction: run.correction,
            controller: match (controller, run.mode) {
                (None, Mode::Paper) => platform.controller,
                (None, Mode::Robust) => platform.controller.robust(slip_params()),
                (None, Mode::Gyro) => platform.controller.robust_gyro(slip_params()),
                (Some(p), Mode::Paper) => DriveParams {
                    baseline: None,
                    heading: None,
                    slip: None,
                    gyro: None,
                    ..p
                },
                (Some(p), Mode::Robust) => DriveParams {
                    gyro: None,
                    ..robust_of(p)
                },
                (Some(p), Mode::Gyro) => gyro_of(p),
            },
            gyro: (run.mode == Mode::Gyro).then(|| (GyroModel::worst_corner(), GyroFault::None)),
            ..platform
        };
        let result = scenario.run(run.map.as_ref(), true)?;
        print_row(run.name, &result.metrics);
        rings.push((
            run.name,
            ringing(&result.trace, scenario.controller.sample_time),
        ));
        write_csv(&out.join(format!("{}.csv", run.name)), &result.trace)?;
        plot_run(
            &out.join(format!("{}.png", run.name)),
            run.title,
            &result.trace,
        )?;
        traces.push((run.name, result));
    }
    let get = |n: &str| {
        traces
            .iter()
            .find(|(name, _)| *name == n)
            .map(|(_, r)| r)
            .unwrap()
    };
    println!();
    println!(
        "{:<20} {:>10} {:>12} {:>12} {:>12}",
        "run", "1-20Hz", "1-20Hz_strip", "above_20Hz", "1-20Hz_steps"
    );
    for (name, (band, strip, high, steps)) in &rings {
        println!("{name:<20} {band:>10.3} {strip:>12.3} {high:>12.3} {steps:>12.3}");
    }
    let (without, with) = (get("sand_without"), get("sand_with"));
    let (rw, rwo) = (get("sand_right_with"), get("sand_right_without"));
    println!();
    println!(
        "left sand: |y_final| {:.3} m without, {:.3} m with the algorithm: {:.1}x smaller; time {:+.2} s against cement",
        without.metrics.final_lateral_m.abs(),
        with.metrics.final_lateral_m.abs(),
        without.metrics.final_lateral_m.abs() / with.metrics.final_lateral_m.abs(),
        with.metrics.time_s - get("cement").metrics.time_s
    );
    println!(
        "right sand (mirror): |y_final| {:.3} m without, {:.3} m with: {:.1}x smaller",
        rwo.metrics.final_lateral_m.abs(),
        rw.metrics.final_lateral_m.abs(),
        rwo.metrics.final_lateral_m.abs() / rw.metrics.final_lateral_m.abs()
    );
    let (robust, rrobust) = (get("sand_robust"), get("sand_right_robust"));
    println!(
        "robust mode: left sand |y_final| {:.3} m ({:.1}x smaller than without), mirror {:.3} m ({:.1}x); cement {:.4} m (paper's law {:.4} m)",
        robust.metrics.final_lateral_m.abs(),
        without.metrics.final_lateral_m.abs() / robust.metrics.final_lateral_m.abs(),
        rrobust.metrics.final_lateral_m.abs(),
        rwo.metrics.final_lateral_m.abs() / rrobust.metrics.final_lateral_m.abs(),
        get("cement_robust").metrics.final_lateral_m.abs(),
        get("cement").metrics.final_lateral_m.abs()
    );
    let (gyro, rgyro) = (get("sand_gyro"), get("sand_right_gyro"));
    println!(
        "gyro mode: left sand |y_final| {:.4} m ({:.0}x smaller than without), mirror {:.4} m ({:.0}x); cement {:.4} m",
        gyro.metrics.final_lateral_m.abs(),
        without.metrics.final_lateral_m.abs() / gyro.metrics.final_lateral_m.abs(),
        rgyro.metrics.final_lateral_m.abs(),
        rwo.metrics.final_lateral_m.abs() / rgyro.metrics.final_lateral_m.abs(),
        get("cement_gyro").metrics.final_lateral_m.abs()
    );
    plot_paths(
        &out.join("paths.png"),
        &[
            ("without algorithm", &without.trace, RED),
            ("paper's law", &with.trace, BLUE),
            ("robust mode", &robust.trace, RGBColor(20, 150, 60)),
            ("gyro mode", &gyro.trace, RGBColor(150, 60, 190)),
            ("mirror, without", &rwo.trace, RGBColor(230, 140, 140)),
            ("mirror, paper's law", &rw.trace, RGBColor(120, 150, 230)),
            ("mirror, robust", &rrobust.trace, RGBColor(120, 200, 140)),
            ("mirror, gyro", &rgyro.trace, RGBColor(200, 150, 230)),
        ],
    )?;
    println!("figures and CSV traces written to {}", out.display());
    Ok(())
}

/// The gyro mode of loaded settings: [`robust_of`] them, with the gyro mode's loops designed
/// on the file's motors (`DriveParams::robust_gyro`'s speed loops and heading bandwidth) and
/// the file's gyro settings, the default where it has none.
fn gyro_of(p: DriveParams<f64>) -> DriveParams<f64> {
    shared::with_gyro_loops(robust_of(p), p.gyro)
}

/// The robust mode of loaded settings: the file's robust-mode parts, their defaults where it
/// has none, and the robust mode's speed loops designed on the file's motors
/// (`DriveParams::robust`; the file's voltage limits and feedforward switch kept).
fn robust_of(p: DriveParams<f64>) -> DriveParams<f64> {
    let defaults = p.robust(slip_params());
    DriveParams {
        speed: defaults.speed,
        baseline: p.baseline.or(defaults.baseline),
        heading: p.heading.or(defaults.heading),
        slip: p.slip.or(defaults.slip),
        // the slip model sets the correction at every speed: no scheduling beside it
        correction_reference_speed: None,
        ..p
    }
}

fn print_row(name: &str, m: &Metrics) {
    println!(
        "{:<20} {:>+10.4} {:>10.4} {:>+10.4} {:>8.2} {:>8.3} {:>9.1} {:>7.1}% {:>6.2} / {:<5.2}",
        name,
        m.final_lateral_m,
        m.max_lateral_m,
        m.final_heading_rad,
        m.time_s,
        m.path_m,
        m.energy_j,
        100.0 * m.active_fraction,
        1e3 * m.torque_rms_error_nm[0],
        1e3 * m.torque_rms_error_nm[1]
    );
}

fn write_csv(path: &Path, rows: &[TraceRow]) -> std::io::Result<()> {
    sim::write_csv(BufWriter::new(fs::File::create(path)?), rows)
}

type Plot = Result<(), Box<dyn std::error::Error>>;

/// One line of a time plot: label, the value taken from a row, colour.
type Series = (&'static str, fn(&TraceRow) -> f64, RGBColor);

fn plot_run(path: &Path, title: &str, rows: &[TraceRow]) -> Plot {
    let root = BitMapBackend::new(path, (1100, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, bottom) = root.split_vertically(400);
    let (red, pink, blue, pale) = (
        RGBColor(200, 30, 30),
        RGBColor(240, 160, 160),
        RGBColor(30, 60, 200),
        RGBColor(150, 170, 240),
    );
    let torques: [Series; 4] = [
        ("left, observed", |r| 1e3 * r.left_torque_est_nm, red),
        ("left, true", |r| 1e3 * r.left_torque_true_nm, pink),
        ("right, observed", |r| 1e3 * r.right_torque_est_nm, blue),
        ("right, true", |r| 1e3 * r.right_torque_true_nm, pale),
    ];
    let speeds: [Series; 4] = [
        ("left, actual", |r| r.left_speed_rad_s, red),
        ("left, reference", |r| r.left_ref_rad_s, pink),
        ("right, actual", |r| r.right_speed_rad_s, blue),
        ("right, reference", |r| r.right_ref_rad_s, pale),
    ];
    let caption = format!("{title}: reaction torques");
    time_panel(
        &top,
        &caption,
        "torque at motor [mN·m]",
        rows,
        &torques,
        SeriesLabelPosition::UpperRight,
    )?;
    time_panel(
        &bottom,
        "reference and actual speed of each wheel",
        "motor speed [rad/s]",
        rows,
        &speeds,
        SeriesLabelPosition::LowerRight,
    )?;
    root.present()?;
    Ok(())
}

fn time_panel(
    area: &DrawingArea<BitMapBackend, plotters::coord::Shift>,
    caption: &str,
    y_desc: &str,
    rows: &[TraceRow],
    series: &[Series],
    legend: SeriesLabelPosition,
) -> Plot {
    let t_max = rows.last().map_or(1.0, |r| r.t_s);
    let (lo, hi) = range(
        rows.iter()
            .flat_map(|r| series.iter().map(move |s| (s.1)(r))),
    );
    let mut c = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(0.0..t_max, lo..hi)?;
    c.configure_mesh().x_desc("t [s]").y_desc(y_desc).draw()?;
    for &(label, f, color) in series {
        c.draw_series(LineSeries::new(
            rows.iter().map(|r| (r.t_s, f(r))),
            color.stroke_width(2),
        ))?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    c.configure_series_labels()
        .position(legend)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}

fn plot_paths(path: &Path, runs: &[(&str, &Vec<TraceRow>, RGBColor)]) -> Plot {
    let root = BitMapBackend::new(path, (1100, 600)).into_drawing_area();
    root.fill(&WHITE)?;
    let (lo, hi) = range(
        runs.iter()
            .flat_map(|(_, rows, _)| rows.iter().map(|r| r.y_m)),
    );
    let (lo, hi) = (lo.min(-0.2), hi.max(0.2));
    let mut c = ChartBuilder::on(&root)
        .caption(
            "Paths: sand under one wheel from x = 0.5 m to 2.5 m (shaded: left strip)",
            ("sans-serif", 22),
        )
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(64)
        .build_cartesian_2d(-0.1..3.1, lo..hi)?;
    c.configure_mesh()
        .x_desc("x [m]")
        .y_desc("y [m] (left +)")
        .draw()?;
    c.draw_series(std::iter::once(Rectangle::new(
        [(STRIP.0, 0.0), (STRIP.1, hi)],
        RGBColor(235, 215, 160).mix(0.6).filled(),
    )))?;
    c.draw_series(LineSeries::new(
        [(0.0, 0.0), (3.0, 0.0)],
        BLACK.stroke_width(1),
    ))?
    .label("desired line")
    .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], BLACK));
    for (label, rows, color) in runs {
        let color = *color;
        c.draw_series(LineSeries::new(
            rows.iter().map(|r| (r.x_m, r.y_m)),
            color.stroke_width(3),
        ))?
        .label(*label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3)));
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    root.present()?;
    Ok(())
}
