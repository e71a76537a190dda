//! Log replay: runs the observers, the terrain estimators and the drive controller offline
//! over a drive log (CSV, the columns in `terrain_observer::sim::log`) and shows what they
//! estimated and what the controller would have commanded.
//!
//! ```sh
//! cargo run --release --example replay                         # a simulated log, replayed
//! cargo run --release --example replay -- LOG.csv [--params FILE] [--out DIR] [--cpr N]
//!     [--current-noise A] [--reference identified|relative|datasheet]
//! ```
//!
//! A log without speed columns is read with its encoder counts: `--cpr N` counts per motor
//! revolution (default 16384), at the settings' sample time (`LogReader::with_encoder`).
//!
//! Without a log it first simulates the sand/cement experiment (the left wheel on sand from
//! x = 0.5 m to 2.5 m, the paper's law) and writes that run's log to `OUT/log.csv`, then
//! replays it and checks the replay against the live run. `--params FILE` replays with the
//! controller settings of a parameters file (`DriveParams<f64>` as JSON, validated) instead
//! of the simulated platform's. Written into the output folder (default `target/replay`):
//!
//! - `replay.csv`: one row per log row, the columns of `ReplayRow`: `t_s`;
//!   `left_torque_est_nm`, `right_torque_est_nm` the rolling torque estimates (motor shaft);
//!   `left_coefficient`, `right_coefficient` the rolling-resistance coefficients;
//!   `left_surface`, `right_surface` the terrain classes (`unknown`, `firm`, `loose`);
//!   `torque_output_rad_s` the torque controller's output u; `correction_enabled`;
//!   `fallback`; `left_base_ref_rad_s`, `right_base_ref_rad_s` the path's references and
//!   `left_ref_rad_s`, `right_ref_rad_s` those after the reduction (motor rad/s);
//!   `left_voltage_v`, `right_voltage_v` the voltages the controller commands;
//! - `replay.png`: the estimated torques, the terrain classes, the references and the
//!   commanded voltages (with the logged ones) against time;
//! - `terrain.csv`, `terrain.png`: the terrain monitor (`terrain::TerrainMonitor`, three
//!   classes, on `--reference`, its noise model from `--cpr` and `--current-noise`) over the
//!   replayed torque estimates and the log's speeds: per wheel the class, f̂, its standard
//!   error σ̂, the confidence, whether the estimate is ambiguous and what it stands on; the
//!   figure draws f̂ with its ±2σ̂ band and the class boundaries, and the classes.

mod shared;
use shared::{load_params, range, register_font};
use std::fs;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

use plotters::prelude::*;
use terrain_observer::sim::{
    self, Ground, LogReader, LogRow, Patch, Replay, ReplayRow, RunResult, Scenario,
};
use terrain_observer::terrain::{
    MonitorInput, MonitorOutput, MonitorParams, Reference, SensorNoise, TerrainClasses,
    TerrainMonitor, WheelTerrain,
};
use terrain_observer::{DriveController, DriveParams, Surface};

mod cli;

/// Log replay: runs the observers, the terrain estimators and the drive controller offline
/// over a drive log and shows what they estimated and what the controller would have
/// commanded.
#[derive(clap::Parser)]
#[command(name = "replay", version)]
struct Args {
    /// The drive log (CSV); without it a simulated sand/cement run's log, written to
    /// OUT/log.csv
    #[arg(value_name = "LOG.csv")]
    log: Option<PathBuf>,
    /// Replay with the controller settings of a parameters file (DriveParams<f64> as JSON)
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// Where replay.csv, replay.png (and the simulated log.csv) go
    #[arg(long, value_name = "DIR", default_value = "target/replay")]
    out: PathBuf,
    /// Encoder counts per motor revolution, for a log without speed columns
    #[arg(long = "cpr", value_name = "N", default_value_t = 16384,
          value_parser = clap::value_parser!(u32).range(1..))]
    counts_per_rev: u32,
    /// The current sensor's noise σ_i, A (the terrain monitor's noise model; the encoder's
    /// is --cpr)
    #[arg(long, value_name = "A", default_value_t = 5e-3, value_parser = cli::non_negative)]
    current_noise: f64,
    /// What the terrain monitor's f̂ stands on: the identified motors of the settings
    /// (absolute), the ground the robot starts on, or the datasheet
    #[arg(long, value_enum, default_value_t = RefArg::Relative)]
    reference: RefArg,
}

/// `--reference`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum RefArg {
    Identified,
    Relative,
    Datasheet,
}

fn main() {
    if let Err(e) = run() {
        eprintln!("replay: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = cli::parse();
    fs::create_dir_all(&args.out)?;
    let params = match &args.params {
        Some(path) => load_params(path)?,
        None => DriveParams::platform(),
    };
    let (log_path, live) = match &args.log {
        Some(path) => (path.clone(), None),
        None => {
            let path = args.out.join("log.csv");
            let live = simulate(&path)?;
            (path, Some(live))
        }
    };
    let file = fs::File::open(&log_path)
        .map_err(|e| format!("cannot open {}: {e}", log_path.display()))?;
    // the speeds from the log, or from its encoder counts if it has no speed columns
    let mut reader = LogReader::with_encoder(
        std::io::BufReader::new(file),
        args.counts_per_rev,
        params.sample_time,
    )
    .map_err(|e| format!("{}: {e}", log_path.display()))?;
    let mut replay = Replay::new(DriveController::new(params)?);
    let (mut logged, mut rows) = (Vec::new(), Vec::new());
    while let Some(row) = reader.next() {
        let row = row.map_err(|e| format!("{}: {e}", log_path.display()))?;
        let out = replay
            .step(&row)
            .map_err(|e| format!("{}: line {}: {e}", log_path.display(), reader.line()))?;
        rows.push(ReplayRow::new(row.t_s, &out));
        logged.push(row);
    }
    if rows.is_empty() {
        return Err(format!("{}: no rows", log_path.display()).into());
    }
    sim::write_csv(
        BufWriter::new(fs::File::create(args.out.join("replay.csv"))?),
        &rows,
    )?;
    let terrain = monitor(&params, &args, &rows, &logged)?;
    write_terrain(&args.out.join("terrain.csv"), &rows, &terrain)?;
    register_font()?;
    plot(&args.out.join("replay.png"), &log_path, &rows, &logged)?;
    plot_terrain(&args.out.join("terrain.png"), &rows, &terrain)?;
    summary(&log_path, &args, &rows, &logged, live.as_ref());
    terrain_summary(&rows, &terrain);
    println!(
        "replay.csv, replay.png, terrain.csv and terrain.png written to {}",
        args.out.display()
    );
    Ok(())
}

/// The terrain monitor (three classes) over the replay's torque estimates and the log's
/// speeds, one output per row.
fn monitor(
    params: &DriveParams<f64>,
    args: &Args,
    rows: &[ReplayRow],
    logged: &[LogRow],
) -> Result<Vec<MonitorOutput<f64, 1>>, Box<dyn std::error::Error>> {
    let sensors = SensorNoise {
        counts_per_rev: args.counts_per_rev,
        encoder_ratio: 1.0,
        current_noise: args.current_noise,
    };
    let reference = match args.reference {
        RefArg::Identified => Reference::Identified,
        RefArg::Relative => Reference::Relative,
        RefArg::Datasheet => Reference::Datasheet,
    };
    let p = MonitorParams {
        classes: TerrainClasses::with_medium(),
        ..MonitorParams::from_drive(params, sensors, reference)
    };
    let mut m = TerrainMonitor::<f64, 1>::new(p)?;
    let mut out = Vec::with_capacity(rows.len());
    for (r, l) in rows.iter().zip(logged) {
        out.push(m.step(&MonitorInput {
            torque: [[r.left_torque_est_nm, r.right_torque_est_nm]],
            speed: [[l.left_speed_rad_s, l.right_speed_rad_s]],
            acceleration: None,
            yaw_rate: None,
        })?);
    }
    Ok(out)
}

/// The class names of `TerrainClasses::with_medium`, "none" without a verdict.
fn class_name(c: Option<u8>) -> &'static str {
    match c {
        None => "none",
        Some(0) => "firm",
        Some(1) => "medium",
        Some(_) => "loose",
    }
}

fn write_terrain(
    path: &Path,
    rows: &[ReplayRow],
    terrain: &[MonitorOutput<f64, 1>],
) -> std::io::Result<()> {
    use std::io::Write;
    let mut f = BufWriter::new(fs::File::create(path)?);
    write!(f, "t_s")?;
    for side in ["left", "right"] {
        write!(
            f,
            ",{side}_class,{side}_f,{side}_sigma,{side}_confidence,{side}_ambiguous,{side}_reference"
        )?;
    }
    writeln!(f)?;
    for (r, o) in rows.iter().zip(terrain) {
        write!(f, "{}", r.t_s)?;
        for w in &o.wheels[0] {
            write!(
                f,
                ",{},{},{},{},{},{:?}",
                class_name(w.class),
                w.coefficient,
                w.standard_error,
                w.confidence,
                w.ambiguous,
                w.reference
            )?;
        }
        writeln!(f)?;
    }
    Ok(())
}

fn terrain_summary(rows: &[ReplayRow], terrain: &[MonitorOutput<f64, 1>]) {
    let n = terrain.len() as f64;
    for (side, name) in ["left", "right"].iter().enumerate() {
        let share = |f: &dyn Fn(&WheelTerrain<f64>) -> bool| {
            100.0 * terrain.iter().filter(|o| f(&o.wheels[0][side])).count() as f64 / n
        };
        let first_loose = terrain
            .iter()
            .zip(rows)
            .find(|(o, _)| o.wheels[0][side].class == Some(2))
            .map_or("never".to_owned(), |(_, r)| format!("{:.3} s", r.t_s));
        println!(
            "  terrain monitor, {name} wheel: firm {:.1} %, medium {:.1} %, loose {:.1} %, no verdict {:.1} %, ambiguous {:.1} % of the rows; first loose: {first_loose}",
            share(&|w| w.class == Some(0)),
            share(&|w| w.class == Some(1)),
            share(&|w| w.class == Some(2)),
            share(&|w| w.class.is_none()),
            share(&|w| w.ambiguous),
        );
    }
}

/// Each wheel's f̂ with its ±2σ̂ band and the class boundaries (top), and the classes
/// (bottom).
fn plot_terrain(path: &Path, rows: &[ReplayRow], terrain: &[MonitorOutput<f64, 1>]) -> Plot {
    let root = BitMapBackend::new(path, (1100, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((2, 1));
    let (t0, t1) = (
        rows[0].t_s,
        rows[rows.len() - 1].t_s.max(rows[0].t_s + 1e-9),
    );
    let wheel = |side: usize| {
        terrain
            .iter()
            .zip(rows)
            .map(move |(o, r)| (r.t_s, o.wheels[0][side]))
    };
    let (lo, hi) = range((0..2).flat_map(|s| wheel(s).map(|(_, w)| w.coefficient)));
    let mut c = ChartBuilder::on(&panels[0])
        .caption("terrain monitor: f̂ ± 2σ̂ per wheel", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(t0..t1, lo.min(-0.05)..hi.max(0.2))?;
    c.configure_mesh().x_desc("t [s]").y_desc("f̂").draw()?;
    for (side, label, color, pale) in [(0, "left", RED, PINK), (1, "right", BLUE, PALE)] {
        let band: Vec<(f64, f64)> = wheel(side)
            .map(|(t, w)| (t, w.coefficient + 2.0 * w.standard_error))
            .chain(
                wheel(side)
                    .collect::<Vec<_>>()
                    .into_iter()
                    .rev()
                    .map(|(t, w)| (t, w.coefficient - 2.0 * w.standard_error)),
            )
            .collect();
        c.draw_series(std::iter::once(Polygon::new(band, pale.mix(0.35).filled())))?;
        c.draw_series(LineSeries::new(
            wheel(side).map(|(t, w)| (t, w.coefficient)),
            color.stroke_width(2),
        ))?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2)));
    }
    let classes = TerrainClasses::<f64>::with_medium();
    for k in 0..classes.len() - 1 {
        let b = classes.boundary(k);
        c.draw_series(DashedLineSeries::new(
            [(t0, b), (t1, b)],
            6,
            4,
            BLACK.mix(0.6).stroke_width(1),
        ))?;
    }
    c.configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    let mut c = ChartBuilder::on(&panels[1])
        .caption(
            "terrain monitor: classes (pale: ambiguous)",
            ("sans-serif", 22),
        )
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(t0..t1, -0.3..3.3)?;
    c.configure_mesh()
        .x_desc("t [s]")
        .y_labels(4)
        .y_label_formatter(&|v: &f64| {
            match v.round() as i64 {
                0 => "none",
                1 => "firm",
                2 => "medium",
                3 => "loose",
                _ => "",
            }
            .to_owned()
        })
        .draw()?;
    for (side, offset, color, pale) in [(0, 0.06, RED, PINK), (1, -0.06, BLUE, PALE)] {
        let level = |w: &WheelTerrain<f64>| w.class.map_or(0.0, |k| f64::from(k) + 1.0) + offset;
        c.draw_series(wheel(side).map(|(t, w)| {
            let col = if w.ambiguous { pale } else { color };
            Circle::new((t, level(&w)), 1, col.filled())
        }))?;
    }
    root.present()?;
    Ok(())
}

/// The sand/cement run with the paper's law; its log written to `path`.
fn simulate(path: &Path) -> Result<RunResult, Box<dyn std::error::Error>> {
    let map = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5);
    let live = Scenario::platform().run(&map, true)?;
    sim::write_log(BufWriter::new(fs::File::create(path)?), &live.log)?;
    println!(
        "simulated the sand/cement run (left wheel on sand from x = 0.5 m to 2.5 m): {} rows written to {}",
        live.log.len(),
        path.display()
    );
    Ok(live)
}

fn summary(
    log: &Path,
    args: &Args,
    rows: &[ReplayRow],
    logged: &[LogRow],
    live: Option<&RunResult>,
) {
    let n = rows.len();
    let last = rows[n - 1].t_s;
    println!(
        "replayed {} rows ({:.3} s) of {} with {}",
        n,
        last - rows[0].t_s,
        log.display(),
        args.params
            .as_ref()
            .map_or("the simulated platform's settings".to_owned(), |p| format!(
                "the settings of {}",
                p.display()
            ))
    );
    let share = |f: &dyn Fn(&ReplayRow) -> bool| {
        100.0 * rows.iter().filter(|r| f(r)).count() as f64 / n as f64
    };
    for (side, get) in [
        (
            "left",
            (|r: &ReplayRow| r.left_surface) as fn(&ReplayRow) -> Surface,
        ),
        ("right", |r: &ReplayRow| r.right_surface),
    ] {
        let first_loose = rows.iter().find(|r| get(r) == Surface::Loose);
        println!(
            "  {side} wheel: firm {:.1} %, loose {:.1} % of the rows; first loose: {}",
            share(&|r| get(r) == Surface::Firm),
            share(&|r| get(r) == Surface::Loose),
            first_loose.map_or("never".to_owned(), |r| format!("{:.3} s", r.t_s))
        );
    }
    println!(
        "  correction active (u > 0) in {:.1} % of the rows, withheld by a fault in {:.1} %",
        share(&|r| r.torque_output_rad_s > 0.0 && r.correction_enabled),
        share(&|r| r.fallback)
    );
    let equal = rows
        .iter()
        .zip(logged)
        .filter(|(r, l)| {
            r.left_voltage_v.to_bits() == l.left_voltage_v.to_bits()
                && r.right_voltage_v.to_bits() == l.right_voltage_v.to_bits()
        })
        .count();
    let max_dv = rows
        .iter()
        .zip(logged)
        .map(|(r, l)| {
            (r.left_voltage_v - l.left_voltage_v)
                .abs()
                .max((r.right_voltage_v - l.right_voltage_v).abs())
        })
        .fold(0.0, f64::max);
    println!(
        "  commanded voltages equal to the logged ones, bit for bit, in {equal} of {n} rows (largest difference {max_dv:.3e} V)"
    );
    if let Some(live) = live {
        let same = rows
            .iter()
            .zip(&live.trace)
            .filter(|(r, t)| {
                r.left_torque_est_nm.to_bits() == t.left_torque_est_nm.to_bits()
                    && r.right_torque_est_nm.to_bits() == t.right_torque_est_nm.to_bits()
                    && (r.left_surface, r.right_surface) == (t.left_surface, t.right_surface)
                    && r.left_ref_rad_s.to_bits() == t.left_ref_rad_s.to_bits()
                    && r.right_ref_rad_s.to_bits() == t.right_ref_rad_s.to_bits()
            })
            .count();
        println!(
            "  estimates, terrain classes and references equal to the live run's, bit for bit, in {same} of {} rows",
            live.trace.len()
        );
    }
}

type Plot = Result<(), Box<dyn std::error::Error>>;
type Area<'a> = DrawingArea<BitMapBackend<'a>, plotters::coord::Shift>;

/// One line of a time plot: label, the value at a row (with the logged row beside it),
/// colour.
type Series = (&'static str, fn(&ReplayRow, &LogRow) -> f64, RGBColor);

const RED: RGBColor = RGBColor(200, 30, 30);
const PINK: RGBColor = RGBColor(240, 160, 160);
const BLUE: RGBColor = RGBColor(30, 60, 200);
const PALE: RGBColor = RGBColor(150, 170, 240);

fn plot(path: &Path, log: &Path, rows: &[ReplayRow], logged: &[LogRow]) -> Plot {
    let root = BitMapBackend::new(path, (1100, 1300)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((4, 1));
    let name = log
        .file_name()
        .map_or(String::new(), |n| format!("{}: ", n.to_string_lossy()));
    let torques: [Series; 2] = [
        ("left", |r, _| 1e3 * r.left_torque_est_nm, RED),
        ("right", |r, _| 1e3 * r.right_torque_est_nm, BLUE),
    ];
    time_panel(
        &panels[0],
        &format!("{name}estimated rolling torques (replay)"),
        "torque at motor [mN·m]",
        rows,
        logged,
        &torques,
        SeriesLabelPosition::UpperRight,
    )?;
    surface_panel(&panels[1], rows)?;
    let refs: [Series; 4] = [
        ("left, path", |r, _| r.left_base_ref_rad_s, PINK),
        ("left, commanded", |r, _| r.left_ref_rad_s, RED),
        ("right, path", |r, _| r.right_base_ref_rad_s, PALE),
        ("right, commanded", |r, _| r.right_ref_rad_s, BLUE),
    ];
    time_panel(
        &panels[2],
        "speed references the controller would command",
        "motor speed [rad/s]",
        rows,
        logged,
        &refs,
        SeriesLabelPosition::LowerRight,
    )?;
    let volts: [Series; 4] = [
        ("left, logged", |_, l| l.left_voltage_v, PINK),
        ("left, replay", |r, _| r.left_voltage_v, RED),
        ("right, logged", |_, l| l.right_voltage_v, PALE),
        ("right, replay", |r, _| r.right_voltage_v, BLUE),
    ];
    time_panel(
        &panels[3],
        "commanded voltages: logged and replayed",
        "voltage [V]",
        rows,
        logged,
        &volts,
        SeriesLabelPosition::LowerRight,
    )?;
    root.present()?;
    Ok(())
}

fn time_panel(
    area: &Area,
    caption: &str,
    y_desc: &str,
    rows: &[ReplayRow],
    logged: &[LogRow],
    series: &[Series],
    legend: SeriesLabelPosition,
) -> Plot {
    let (t0, t1) = (
        rows[0].t_s,
        rows[rows.len() - 1].t_s.max(rows[0].t_s + 1e-9),
    );
    let (lo, hi) = range(
        rows.iter()
            .zip(logged)
            .flat_map(|(r, l)| series.iter().map(move |s| (s.1)(r, l))),
    );
    let mut c = ChartBuilder::on(area)
        .caption(caption, ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(t0..t1, lo..hi)?;
    c.configure_mesh().x_desc("t [s]").y_desc(y_desc).draw()?;
    for &(label, f, color) in series {
        c.draw_series(LineSeries::new(
            rows.iter().zip(logged).map(|(r, l)| (r.t_s, f(r, l))),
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

/// The terrain classes as steps: 0 unknown, 1 firm, 2 loose (the wheels drawn a little
/// apart).
fn surface_panel(area: &Area, rows: &[ReplayRow]) -> Plot {
    let level = |s: Surface| match s {
        Surface::Unknown => 0.0,
        Surface::Firm => 1.0,
        Surface::Loose => 2.0,
    };
    let (t0, t1) = (
        rows[0].t_s,
        rows[rows.len() - 1].t_s.max(rows[0].t_s + 1e-9),
    );
    let mut c = ChartBuilder::on(area)
        .caption("terrain classes (replay)", ("sans-serif", 22))
        .margin(12)
        .x_label_area_size(36)
        .y_label_area_size(64)
        .build_cartesian_2d(t0..t1, -0.3..2.3)?;
    c.configure_mesh()
        .x_desc("t [s]")
        .y_labels(3)
        .y_label_formatter(&|v: &f64| {
            match v.round() as i64 {
                0 => "unknown",
                1 => "firm",
                2 => "loose",
                _ => "",
            }
            .to_owned()
        })
        .draw()?;
    for (label, get, offset, color) in [
        (
            "left",
            (|r: &ReplayRow| r.left_surface) as fn(&ReplayRow) -> Surface,
            0.05,
            RED,
        ),
        ("right", |r: &ReplayRow| r.right_surface, -0.05, BLUE),
    ] {
        c.draw_series(LineSeries::new(
            rows.iter().map(|r| (r.t_s, level(get(r)) + offset)),
            color.stroke_width(3),
        ))?
        .label(label)
        .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(3)));
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .draw()?;
    Ok(())
}
