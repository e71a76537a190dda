//! The terrain study: how often each estimator names the ground under each wheel, on robots
//! drawn as the robustness study draws them, with a medium ground and starts on sand.
//!
//! Each case draws, from its own seeded stream, in the robustness study's order
//! (`examples/monte_carlo.rs`): both plant motors off their datasheet (R ±10 %, Kt = Kv ±5 %,
//! B and C ±30 %, J ±10 %), the drivers (gain ±3 %, drop 0–0.3 V), the speed (0.15–0.3 m/s),
//! the sensors (4096, 16384 or 65536 counts per revolution, 1–20 mA), the sand (f 0.15–0.35,
//! c1 0.4–0.7, c2 2–8), the cement (f 0.01–0.03) and a sand strip (0.5–2 m from 0.6–1.2 m,
//! either side); then, drawn after those so they stay the same: a medium ground
//! (`Ground::GRASS` with f 0.05–0.1) as a strip of 0.4–1 m from 0.6–2.4 m on either side in
//! half the cases (the sand strip wins where they overlap), and in 10 % of the cases a start
//! with one wheel on sand (from behind the start to 0.3–1 m). Each plant wheel's radius
//! (×0.99–1.01) and normal load (×0.9–1.1) are drawn as the robustness study draws them
//! (`shared::draw_wheels`, from a stream of their own, so every other draw is unchanged); the
//! controller and the monitors keep the nominal ones, and the truth is the ground's f
//! (`--ideal-wheels` takes the wheels nominal).
//!
//! Every case runs twice in the robust drive (`DriveParams::robust`): on the datasheet and on
//! the motors identified by commissioning (`ident`, the manoeuvre run on the same plant with
//! its wheels lifted, logged through the case's sensors and drivers; the datasheet and the
//! relative reference if the fit refuses the log). Three estimators read the drive's
//! per-wheel observer torque and measured speed:
//! - the paper's (`TerrainEstimator` inside the drive, its default thresholds 0.06 / 0.12);
//! - the terrain monitor on the datasheet motors, relative to the start ground (f₀ = 0.015,
//!   firm), with three classes (`TerrainClasses::with_medium`);
//! - the terrain monitor on the identified motors (`Reference::Identified`).
//!
//! Counted: every sample of both wheels from 1 s after the start that turns above 5 rad/s
//! and lies more than 0.5 s from a change of ground under that wheel (no verdict counts as
//! wrong). The paper's estimator has no medium class: its share correct is over the cement
//! and sand samples; the monitors' over all three grounds.
//!
//! ```sh
//! cargo run --release --example terrain_study                          # 400 cases from 0
//! cargo run --release --example terrain_study -- --cases 100 --first 10000
//! cargo run --release --example terrain_study -- --out docs/figures/terrain_study
//! ```
//!
//! Writes `table.csv` (the printed table), `splits.csv` (share correct by encoder and
//! current noise), `cases.csv` (one row per case), `confusion.png` and `f_vs_truth.png` to
//! `--out` (default `target/terrain_study`).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use terrain_observer::sim::ground::slip_params;

mod cli;
mod shared;
use shared::{Conditions, quantile, register_font};

use plotters::prelude::*;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use terrain_observer::sim::rig::perturbed;
use terrain_observer::sim::{Driver, Ground, Patches, Region, RunResult, Scenario};
use terrain_observer::terrain::{
    Hold, MonitorInput, MonitorParams, Reference, SensorNoise, TerrainClasses, TerrainMonitor,
};
use terrain_observer::{DriveParams, Error, Surface};

/// The estimators, in the table's order.
const ESTIMATORS: [&str; 3] = [
    "paper's estimator",
    "monitor, datasheet",
    "monitor, identified",
];
/// The grounds, in class order.
const GROUNDS: [&str; 3] = ["cement", "grass", "sand"];
/// The classes' names, in class order.
const CLASSES: [&str; 3] = ["firm", "medium", "loose"];
/// Control period, s.
const TS: f64 = 1e-3;
/// Samples this close to a change of ground (s) are not counted.
const MARGIN: f64 = 0.5;
/// Nor before this time, s.
const FROM: f64 = 1.0;
/// Nor below this motor speed, rad/s.
const MIN_SPEED: f64 = 5.0;

/// One case's draws.
struct Case {
    scenario: Scenario,
    map: Patches,
    /// f of cement, grass, sand
    f: [f64; 3],
    /// the side starting on sand (0 left, 1 right)
    sand_start: Option<usize>,
    medium_strip: bool,
}

fn strip(ground: Ground, left: bool, from: f64, to: f64) -> Region {
    if left {
        Region::rect(ground, from, to, 0.0, f64::INFINITY)
    } else {
        Region::rect(ground, from, to, f64::NEG_INFINITY, 0.0)
    }
}

/// Case `k`'s draws (see the module docs); `ideal_wheels`: the plant's wheels nominal.
fn draw(k: u64, ideal_wheels: bool) -> Case {
    let mut rng = ChaCha8Rng::seed_from_u64(k);
    let mut sc = Scenario::platform();
    if !ideal_wheels {
        sc.robot.wheels = shared::draw_wheels(&mut shared::wheel_stream(k));
    }
    sc.robot.left_motor = perturbed(sc.robot.left_motor, &mut rng);
    sc.robot.right_motor = perturbed(sc.robot.right_motor, &mut rng);
    sc.drivers[0] = Driver {
        gain: [rng.random_range(0.97..1.03), rng.random_range(0.97..1.03)],
        drop: [rng.random_range(0.0..0.3), rng.random_range(0.0..0.3)],
    };
    let cond = Conditions::draw(&mut rng, k);
    sc.speed = cond.speed;
    sc.sensors = cond.sensors;
    let from = rng.random_range(0.6..1.2);
    let len = rng.random_range(0.5..2.0);
    let sand_left = rng.random_bool(0.5);
    // the study's own draws, after the robustness study's
    let grass = Ground {
        rolling_resistance: rng.random_range(0.05..0.1),
        ..Ground::GRASS
    };
    let medium_strip = rng.random_bool(0.5);
    let (m_from, m_len, m_left) = (
        rng.random_range(0.6..2.4),
        rng.random_range(0.4..1.0),
        rng.random_bool(0.5),
    );
    let sand_start = rng.random_bool(0.1);
    let (s_to, s_left) = (rng.random_range(0.3..1.0), rng.random_bool(0.5));
    let mut regions = Vec::new();
    if sand_start {
        regions.push(strip(cond.sand, s_left, -1.0, s_to));
    }
    regions.push(strip(cond.sand, sand_left, from, from + len));
    if medium_strip {
        regions.push(strip(grass, m_left, m_from, m_from + m_len));
    }
    sc.controller = sc.controller.robust(slip_params());
    Case {
        scenario: sc,
        map: Patches {
            base: cond.cement,
            patches: regions,
        },
        f: [
            cond.cement.rolling_resistance,
            grass.rolling_resistance,
            cond.sand.rolling_resistance,
        ],
        sand_start: sand_start.then_some(if s_left { 0 } else { 1 }),
        medium_strip,
    }
}

/// One estimator's reading of one wheel at one sample.
#[derive(Debug, Clone, Copy)]
struct Reading {
    /// class index (paper: 0 firm, 2 loose), `None`: no verdict
    class: Option<usize>,
    f: f64,
    sigma: f64,
    /// reported ambiguous (the monitors)
    ambiguous: bool,
    /// this sample's f̂ (before smoothing) and why the verdict was held (the monitors)
    raw: f64,
    hold: &'static str,
}

/// One wheel's truth and readings over a run.
struct WheelTrace {
    t: Vec<f64>,
    speed: Vec<f64>,
    /// ground index per sample
    ground: Vec<usize>,
    readings: Vec<Reading>,
}

fn ground_index(name: &str) -> usize {
    GROUNDS.iter().position(|g| *g == name).unwrap_or(0)
}

/// The monitor on run `r`'s measurements, per wheel.
fn monitor_traces(
    r: &RunResult,
    drive: &DriveParams<f64>,
    case: &Case,
    reference: Reference,
) -> Result<[WheelTrace; 2], Error> {
    let sensors = SensorNoise {
        counts_per_rev: case.scenario.sensors.counts_per_rev,
        encoder_ratio: 1.0,
        current_noise: case.scenario.sensors.current_noise,
    };
    let p = MonitorParams {
        classes: TerrainClasses::with_medium(),
        ..MonitorParams::from_drive(drive, sensors, reference)
    };
    let mut m = TerrainMonitor::<f64, 1>::new(p)?;
    let mut out = [(); 2].map(|_| WheelTrace {
        t: Vec::with_capacity(r.trace.len()),
        speed: Vec::with_capacity(r.trace.len()),
        ground: Vec::with_capacity(r.trace.len()),
        readings: Vec::with_capacity(r.trace.len()),
    });
    for (row, log) in r.trace.iter().zip(&r.log) {
        let speed = [log.left_speed_rad_s, log.right_speed_rad_s];
        let o = m.step(&MonitorInput {
            torque: [[row.left_torque_est_nm, row.right_torque_est_nm]],
            speed: [speed],
            acceleration: None,
            yaw_rate: None,
        })?;
        for side in 0..2 {
            let w = o.wheels[0][side];
            let tr = &mut out[side];
            tr.t.push(row.t_s);
            tr.speed.push(speed[side]);
            tr.ground.push(ground_index(if side == 0 {
                row.left_ground
            } else {
                row.right_ground
            }));
            tr.readings.push(Reading {
                class: w.class.map(usize::from),
                f: w.coefficient,
                sigma: w.standard_error,
                ambiguous: w.ambiguous,
                raw: w.raw,
                hold: hold_name(w.hold),
            });
        }
    }
    Ok(out)
}

fn hold_name(h: Hold) -> &'static str {
    match h {
        Hold::None => "none",
        Hold::Slow => "slow",
        Hold::Learning => "learning",
        Hold::Accelerating => "accelerating",
        Hold::Settling => "settling",
    }
}

/// The paper's estimator inside the drive of run `r`, per wheel.
fn paper_traces(r: &RunResult, drive: &DriveParams<f64>) -> [WheelTrace; 2] {
    let w = drive.geometry.wheel;
    let to_f = w.gear_ratio / (w.radius * w.normal_load);
    let class = |s: Surface| match s {
        Surface::Unknown => None,
        Surface::Firm => Some(0),
        Surface::Loose => Some(2),
    };
    [0, 1].map(|side| {
        let mut tr = WheelTrace {
            t: Vec::new(),
            speed: Vec::new(),
            ground: Vec::new(),
            readings: Vec::new(),
        };
        for (row, log) in r.trace.iter().zip(&r.log) {
            let (s, g, tq, w) = if side == 0 {
                (
                    row.left_surface,
                    row.left_ground,
                    row.left_torque_est_nm,
                    log.left_speed_rad_s,
                )
            } else {
                (
                    row.right_surface,
                    row.right_ground,
                    row.right_torque_est_nm,
                    log.right_speed_rad_s,
                )
            };
            tr.t.push(row.t_s);
            tr.speed.push(w);
            tr.ground.push(ground_index(g));
            tr.readings.push(Reading {
                class: class(s),
                f: tq * to_f,
                sigma: f64::NAN,
                ambiguous: false,
                raw: tq * to_f,
                hold: "",
            });
        }
        tr
    })
}

/// What one estimator did on one case.
#[derive(Debug, Clone, Default)]
struct Score {
    /// counted samples and correct ones, over cement + sand (paper) or all grounds
    counted: usize,
    correct: usize,
    /// per ground: counted, correct
    by_ground: [(usize, usize); 3],
    /// confusion[truth][class + 1] (0: no verdict)
    confusion: [[usize; 4]; 3],
    /// seconds a cement wheel read sand, per wheel
    false_sand_s: [f64; 2],
    /// sand stretches ≥ 1 s, and those never read sand
    sand_stretches: usize,
    missed_sand: usize,
    /// of those, stretches that begin at the start (a start on sand)
    missed_sand_at_start: usize,
    /// of the missed, stretches with a counted sample not reported ambiguous
    missed_sand_unflagged: usize,
    /// latencies from entering a ground to its class, s; entries never classed
    latencies: Vec<f64>,
    never: usize,
    /// |f̂ − f| per ground (counted samples), and |f̂ − f|/σ̂
    errors: [Vec<f64>; 3],
    coverage: Vec<f64>,
    /// per stretch: (true f, median f̂), for the figure
    stretches: Vec<(f64, f64)>,
    /// the start-on-sand wheel: samples confidently wrong, samples ambiguous or right
    start_wrong: usize,
    start_ok: usize,
}

fn score(traces: &[WheelTrace; 2], case: &Case, paper: bool) -> Score {
    let mut s = Score::default();
    for (side, tr) in traces.iter().enumerate() {
        let n = tr.t.len();
        // the changes of ground under this wheel
        let mut changes = vec![0usize];
        for k in 1..n {
            if tr.ground[k] != tr.ground[k - 1] {
                changes.push(k);
            }
        }
        changes.push(n);
        let near_change = |k: usize| {
            changes[1..changes.len() - 1]
                .iter()
                .any(|&c| (tr.t[k] - tr.t[c.min(n - 1)]).abs() <= MARGIN)
        };
        for k in 0..n {
            let g = tr.ground[k];
            let r = tr.readings[k];
            if tr.t[k] < FROM || tr.speed[k].abs() < MIN_SPEED || near_change(k) {
                continue;
            }
            s.confusion[g][r.class.map_or(0, |c| c + 1)] += 1;
            let right = r.class == Some(g);
            s.by_ground[g].0 += 1;
            s.by_ground[g].1 += usize::from(right);
            if !(paper && g == 1) {
                s.counted += 1;
                s.correct += usize::from(right);
            }
            if g == 0 && r.class == Some(2) {
                s.false_sand_s[side] += TS;
            }
            let e = (r.f - case.f[g]).abs();
            s.errors[g].push(e);
            if r.sigma.is_finite() && r.sigma > 0.0 {
                s.coverage.push(e / r.sigma);
            }
        }
        // stretches of one ground
        for w in changes.windows(2) {
            let (a, b) = (w[0], w[1]);
            if b <= a {
                continue;
            }
            let g = tr.ground[a];
            let len = tr.t[b - 1] - tr.t[a];
            if g == 2 && len >= 1.0 {
                s.sand_stretches += 1;
                if !tr.readings[a..b].iter().any(|r| r.class == Some(2)) {
                    s.missed_sand += 1;
                    s.missed_sand_at_start += usize::from(a == 0);
                    let unflagged = (a..b).any(|k| {
                        tr.t[k] >= FROM
                            && tr.speed[k].abs() >= MIN_SPEED
                            && !tr.readings[k].ambiguous
                    });
                    s.missed_sand_unflagged += usize::from(unflagged);
                }
            }
            // latency after a change (not the start), where this estimator has the class
            if a > 0 && !(paper && g == 1) {
                match tr.readings[a..b].iter().position(|r| r.class == Some(g)) {
                    Some(i) => s.latencies.push(tr.t[a + i] - tr.t[a]),
                    None => s.never += 1,
                }
            }
            // the stretch's median f̂ past its first 0.5 s, for the figure
            let mut fs: Vec<f64> = (a..b)
                .filter(|&k| tr.t[k] - tr.t[a] > MARGIN && tr.t[k] >= FROM)
                .map(|k| tr.readings[k].f)
                .collect();
            if fs.len() > 100 {
                fs.sort_by(f64::total_cmp);
                s.stretches.push((case.f[g], quantile(&fs, 0.5)));
            }
            // the start on sand under this wheel
            if a == 0 && g == 2 && case.sand_start == Some(side) {
                for k in a..b {
                    let r = tr.readings[k];
                    if tr.t[k] < FROM || tr.speed[k].abs() < MIN_SPEED {
                        continue;
                    }
                    if r.class == Some(2) || r.ambiguous {
                        s.start_ok += 1;
                    } else {
                        s.start_wrong += 1;
                    }
                }
            }
        }
    }
    s
}

/// One case's outcome.
struct Outcome {
    seed: u64,
    cpr: u32,
    noise: f64,
    speed: f64,
    f: [f64; 3],
    sand_start: Option<usize>,
    medium_strip: bool,
    refused: bool,
    scores: [Score; 3],
}

/// Case `k`'s per-sample readings of every estimator, for `--trace`.
type CaseTraces = [[WheelTrace; 2]; 3];

fn run_case(k: u64, ideal_wheels: bool) -> Result<Outcome, Error> {
    run_case_traces(k, ideal_wheels).map(|(o, _)| o)
}

fn run_case_traces(k: u64, ideal_wheels: bool) -> Result<(Outcome, CaseTraces), Error> {
    let case = draw(k, ideal_wheels);
    let sc = case.scenario;
    let datasheet = sc.run(&case.map, true)?;
    let ident = shared::identified(&sc);
    let refused = ident.is_err();
    let id_drive = DriveParams {
        motors: ident.unwrap_or(sc.controller.motors),
        ..sc.controller
    };
    let id_run = Scenario {
        controller: id_drive,
        ..sc
    }
    .run(&case.map, true)?;
    let paper_tr = paper_traces(&datasheet, &sc.controller);
    let ds_tr = monitor_traces(&datasheet, &sc.controller, &case, Reference::Relative)?;
    let paper = score(&paper_tr, &case, true);
    let ds = score(&ds_tr, &case, false);
    let reference = if refused {
        Reference::Relative
    } else {
        Reference::Identified
    };
    let id_tr = monitor_traces(&id_run, &id_drive, &case, reference)?;
    let id = score(&id_tr, &case, false);
    let outcome = Outcome {
        seed: k,
        cpr: sc.sensors.counts_per_rev,
        noise: sc.sensors.current_noise,
        speed: sc.speed,
        f: case.f,
        sand_start: case.sand_start,
        medium_strip: case.medium_strip,
        refused,
        scores: [paper, ds, id],
    };
    Ok((outcome, [paper_tr, ds_tr, id_tr]))
}

/// Writes case `k`'s per-sample readings to `path`: one row per estimator, sample and wheel
/// (the paper's estimator and the datasheet monitor read one run, the identified monitor
/// another).
fn write_trace(path: &Path, k: u64, ideal_wheels: bool) -> Result<(), Box<dyn std::error::Error>> {
    let (_, traces) = run_case_traces(k, ideal_wheels)?;
    let mut f = fs::File::create(path)?;
    writeln!(
        f,
        "estimator,t_s,side,ground,speed_rad_s,class,f,raw,sigma,ambiguous,hold"
    )?;
    for (e, wheels) in traces.iter().enumerate() {
        for (side, tr) in wheels.iter().enumerate() {
            for (k, r) in tr.readings.iter().enumerate() {
                let class = r.class.map_or("none", |c| CLASSES[c]);
                writeln!(
                    f,
                    "{},{:.3},{side},{},{:.3},{class},{:.5},{:.5},{:.5},{},{}",
                    ["paper", "datasheet", "identified"][e],
                    tr.t[k],
                    GROUNDS[tr.ground[k]],
                    tr.speed[k],
                    r.f,
                    r.raw,
                    r.sigma,
                    r.ambiguous,
                    r.hold
                )?;
            }
        }
    }
    Ok(())
}

/// The terrain study: every wheel's class and f̂ over 400 robots drawn as the robustness
/// study draws them, for the paper's estimator and the terrain monitor on the datasheet and
/// on identified motors.
#[derive(clap::Parser)]
#[command(name = "terrain_study", version)]
struct Args {
    /// The number of cases
    #[arg(long, value_name = "N", default_value_t = 400,
          value_parser = clap::value_parser!(u64).range(1..=1_000_000))]
    cases: u64,
    /// The first case (its seed); the cases are K, K+1, …
    #[arg(long, value_name = "K", default_value_t = 0,
          value_parser = clap::value_parser!(u64).range(..=u64::from(u32::MAX)))]
    first: u64,
    /// Where table.csv, splits.csv, cases.csv, confusion.png and f_vs_truth.png go
    #[arg(long, value_name = "DIR", default_value = "target/terrain_study")]
    out: PathBuf,
    /// Write case K's per-sample readings (every estimator, both wheels) to
    /// `trace_K.csv` in the output folder, and stop
    #[arg(long, value_name = "K",
          value_parser = clap::value_parser!(u64).range(..=u64::from(u32::MAX)))]
    trace: Option<u64>,
    /// Take every plant wheel's radius and normal load as nominal instead of drawing them
    #[arg(long)]
    ideal_wheels: bool,
}

fn median(v: &mut [f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.sort_by(f64::total_cmp);
    quantile(v, 0.5)
}

fn pct(a: usize, b: usize) -> f64 {
    if b == 0 {
        f64::NAN
    } else {
        100.0 * a as f64 / b as f64
    }
}

/// The table's row of estimator `e` over `cases`.
fn row(cases: &[&Outcome], e: usize) -> Vec<(String, String)> {
    let sum = |f: &dyn Fn(&Score) -> usize| cases.iter().map(|c| f(&c.scores[e])).sum::<usize>();
    let (counted, correct) = (sum(&|s| s.counted), sum(&|s| s.correct));
    let false_sand = cases
        .iter()
        .filter(|c| c.scores[e].false_sand_s.iter().any(|&t| t > 1.0))
        .count();
    let mut lat: Vec<f64> = cases
        .iter()
        .flat_map(|c| c.scores[e].latencies.clone())
        .collect();
    lat.sort_by(f64::total_cmp);
    let (l50, l90) = if lat.is_empty() {
        (f64::NAN, f64::NAN)
    } else {
        (quantile(&lat, 0.5), quantile(&lat, 0.9))
    };
    let err = |g: usize| {
        let mut v: Vec<f64> = cases
            .iter()
            .flat_map(|c| c.scores[e].errors[g].clone())
            .collect();
        median(&mut v)
    };
    let (e0, e1, e2) = (err(0), err(1), err(2));
    let mut cov: Vec<f64> = cases
        .iter()
        .flat_map(|c| c.scores[e].coverage.clone())
        .collect();
    let cov = median(&mut cov);
    let medium = pct(sum(&|s| s.by_ground[1].1), sum(&|s| s.by_ground[1].0));
    let starts: Vec<&&Outcome> = cases.iter().filter(|c| c.sand_start.is_some()).collect();
    let start_wrong = starts
        .iter()
        .filter(|c| c.scores[e].start_wrong > 0)
        .count();
    let start_wrong_share = pct(
        starts.iter().map(|c| c.scores[e].start_wrong).sum(),
        starts
            .iter()
            .map(|c| c.scores[e].start_wrong + c.scores[e].start_ok)
            .sum(),
    );
    vec![
        ("estimator".into(), ESTIMATORS[e].into()),
        ("correct_%".into(), format!("{:.2}", pct(correct, counted))),
        ("false_sand_robots".into(), format!("{false_sand}")),
        (
            "missed_sand_stretches".into(),
            format!(
                "{} of {} ({} from the start; {} not reported ambiguous)",
                sum(&|s| s.missed_sand),
                sum(&|s| s.sand_stretches),
                sum(&|s| s.missed_sand_at_start),
                sum(&|s| s.missed_sand_unflagged)
            ),
        ),
        ("latency_median_s".into(), format!("{l50:.3}")),
        ("latency_90_s".into(), format!("{l90:.3}")),
        (
            "entries_never_classed".into(),
            format!("{} of {}", sum(&|s| s.never), sum(&|s| s.never) + lat.len()),
        ),
        ("err_cement".into(), format!("{e0:.4}")),
        ("err_grass".into(), format!("{e1:.4}")),
        ("err_sand".into(), format!("{e2:.4}")),
        ("coverage_median".into(), format!("{cov:.2}")),
        ("medium_told_%".into(), format!("{medium:.1}")),
        (
            "sand_start_confidently_wrong".into(),
            format!(
                "{start_wrong} of {} ({start_wrong_share:.1} % of samples)",
                starts.len()
            ),
        ),
    ]
}

fn write_table(path: &Path, rows: &[Vec<(String, String)>]) -> std::io::Result<()> {
    let mut f = fs::File::create(path)?;
    if let Some(r) = rows.first() {
        writeln!(
            f,
            "{}",
            r.iter()
                .map(|(k, _)| cli::csv_field(k))
                .collect::<Vec<_>>()
                .join(",")
        )?;
    }
    for r in rows {
        writeln!(
            f,
            "{}",
            r.iter()
                .map(|(_, v)| cli::csv_field(v))
                .collect::<Vec<_>>()
                .join(",")
        )?;
    }
    Ok(())
}

fn print_table(rows: &[Vec<(String, String)>]) {
    let Some(first) = rows.first() else { return };
    println!(
        "| {} |",
        first
            .iter()
            .map(|(k, _)| k.as_str())
            .collect::<Vec<_>>()
            .join(" | ")
    );
    println!("|{}", "---|".repeat(first.len()));
    for r in rows {
        println!(
            "| {} |",
            r.iter()
                .map(|(_, v)| v.as_str())
                .collect::<Vec<_>>()
                .join(" | ")
        );
    }
}

type Plot = Result<(), Box<dyn std::error::Error>>;

fn plot_confusion(path: &Path, out: &[Outcome]) -> Plot {
    let root = BitMapBackend::new(path, (1500, 520)).into_drawing_area();
    root.fill(&WHITE)?;
    let panels = root.split_evenly((1, 3));
    let cols = ["none", "firm", "medium", "loose"];
    for (e, area) in panels.iter().enumerate() {
        let mut m = [[0usize; 4]; 3];
        for c in out {
            for (g, row) in c.scores[e].confusion.iter().enumerate() {
                for (k, v) in row.iter().enumerate() {
                    m[g][k] += v;
                }
            }
        }
        let mut chart = ChartBuilder::on(area)
            .caption(ESTIMATORS[e], ("sans-serif", 22))
            .margin(16)
            .x_label_area_size(50)
            .y_label_area_size(70)
            .build_cartesian_2d(0.0..4.0, 0.0..3.0)?;
        // the names at the cells' middles (k + 0.5), nothing at their edges
        let name = |names: &[&str], v: f64| {
            let k = v.floor();
            if (v - k - 0.5).abs() < 1e-6 {
                names.get(k as usize).copied().unwrap_or("").to_string()
            } else {
                String::new()
            }
        };
        chart
            .configure_mesh()
            .disable_mesh()
            .x_labels(9)
            .y_labels(7)
            .x_label_formatter(&|x| name(&cols, *x))
            .y_label_formatter(&|y| name(&GROUNDS, *y))
            .x_desc("verdict")
            .y_desc("true ground")
            .label_style(("sans-serif", 16))
            .draw()?;
        for (g, row) in m.iter().enumerate() {
            let total: usize = row.iter().sum();
            for (k, &v) in row.iter().enumerate() {
                let share = if total == 0 {
                    0.0
                } else {
                    v as f64 / total as f64
                };
                let shade = (255.0 * (1.0 - share)) as u8;
                let (x, y) = (k as f64, g as f64);
                chart.draw_series(std::iter::once(Rectangle::new(
                    [(x, y), (x + 1.0, y + 1.0)],
                    RGBColor(shade, shade, 255).filled(),
                )))?;
                let label = if total == 0 {
                    "-".to_string()
                } else {
                    format!("{:.1} %", 100.0 * share)
                };
                let color = if share > 0.6 { &WHITE } else { &BLACK };
                chart.draw_series(std::iter::once(Text::new(
                    label,
                    (x + 0.22, y + 0.58),
                    ("sans-serif", 18).into_font().color(color),
                )))?;
            }
        }
    }
    root.present()?;
    Ok(())
}

fn plot_f(path: &Path, out: &[Outcome]) -> Plot {
    let root = BitMapBackend::new(path, (1000, 800)).into_drawing_area();
    root.fill(&WHITE)?;
    let mut chart = ChartBuilder::on(&root)
        .caption(
            "median f̂ of each stretch of ground against its true f",
            ("sans-serif", 22),
        )
        .margin(16)
        .x_label_area_size(44)
        .y_label_area_size(60)
        .build_cartesian_2d(0.0..0.4, -0.25..0.6)?;
    chart
        .configure_mesh()
        .x_desc("true f")
        .y_desc("estimated f̂")
        .draw()?;
    chart.draw_series(LineSeries::new(
        [(0.0, 0.0), (0.4, 0.4)],
        BLACK.stroke_width(1),
    ))?;
    let colors = [
        RGBColor(200, 120, 30),
        RGBColor(30, 60, 200),
        RGBColor(30, 160, 60),
    ];
    for (e, color) in colors.iter().enumerate() {
        let pts: Vec<(f64, f64)> = out
            .iter()
            .flat_map(|c| c.scores[e].stretches.clone())
            .map(|(x, y)| (x, y.clamp(-0.25, 0.6)))
            .collect();
        let color = *color;
        chart
            .draw_series(pts.iter().map(|&p| Circle::new(p, 3, color.filled())))?
            .label(ESTIMATORS[e])
            .legend(move |(x, y)| Circle::new((x + 10, y), 4, color.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.9))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperLeft)
        .draw()?;
    root.present()?;
    Ok(())
}

/// The CUSUM tests' design figures of the monitor on the platform's datasheet (left wheel,
/// three classes) for the study's encoders and current noises: D, h, the false-alarm time and
/// the delays at the design shift and for a step to f = 0.075 (grass, across b = 0.04) and to
/// f = 0.25 (sand, across b = 0.125).
fn print_design() {
    println!(
        "the CUSUM tests by sensors (monitor, identified; firm|medium at b = 0.04, medium|loose at b = 0.125, Δ = 0.04):"
    );
    println!(
        "| counts/rev | σ_i mA | σ_raw | σ_f̄ | D f²·s | h | ARL₀ s | delay at b + Δ/2 s | delay to 0.075 s | delay to 0.25 s |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    let drive = DriveParams::<f64>::platform();
    for cpr in [4096u32, 16384, 65536] {
        for sigma in [1e-3, 5e-3, 20e-3] {
            let sensors = SensorNoise {
                counts_per_rev: cpr,
                encoder_ratio: 1.0,
                current_noise: sigma,
            };
            let p = MonitorParams {
                classes: TerrainClasses::with_medium(),
                ..MonitorParams::from_drive(&drive, sensors, Reference::Identified)
            };
            let Ok(m) = TerrainMonitor::<f64, 1>::new(p) else {
                continue;
            };
            let (t0, t1) = (m.detector(0, 0).test(0), m.detector(0, 0).test(1));
            let n = m.noise(0);
            println!(
                "| {cpr} | {:.0} | {:.4} | {:.4} | {:.2e} | {:.1} | {:.0} | {:.3} | {:.3} | {:.3} |",
                1e3 * sigma,
                n.raw,
                n.smoothed,
                t0.noise_rate,
                t0.threshold,
                t0.false_alarm_time,
                t0.delay,
                t0.delay_at(0.075 - t0.boundary),
                t1.delay_at(0.25 - t1.boundary),
            );
        }
    }
    println!();
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = cli::parse();
    register_font()?;
    fs::create_dir_all(&args.out)?;
    if let Some(k) = args.trace {
        let path = args.out.join(format!("trace_{k}.csv"));
        write_trace(&path, k, args.ideal_wheels)?;
        println!("wrote {}", path.display());
        return Ok(());
    }
    print_design();
    let t0 = std::time::Instant::now();
    let bar = cli::progress(args.cases, "cases");
    let results: Vec<Result<Outcome, Error>> = (args.first..args.first + args.cases)
        .into_par_iter()
        .map(|k| {
            let r = run_case(k, args.ideal_wheels);
            bar.inc(1);
            r
        })
        .collect();
    bar.finish_and_clear();
    let mut out = Vec::new();
    for r in results {
        match r {
            Ok(o) => out.push(o),
            Err(e) => eprintln!("a case was refused: {e}"),
        }
    }
    println!(
        "terrain study: {} cases from seed {} ({:.0} s); {} with a medium strip, {} starting with a wheel on sand, {} whose identification refused the log (relative reference there)",
        out.len(),
        args.first,
        t0.elapsed().as_secs_f64(),
        out.iter().filter(|c| c.medium_strip).count(),
        out.iter().filter(|c| c.sand_start.is_some()).count(),
        out.iter().filter(|c| c.refused).count(),
    );
    let all: Vec<&Outcome> = out.iter().collect();
    let rows: Vec<_> = (0..3).map(|e| row(&all, e)).collect();
    print_table(&rows);
    write_table(&args.out.join("table.csv"), &rows)?;
    // splits by encoder and by current noise
    let mut splits = Vec::new();
    let cprs = [4096u32, 16384, 65536];
    let bands = [(1e-3, 5e-3), (5e-3, 10e-3), (10e-3, 20e-3)];
    for e in 0..3 {
        for &cpr in &cprs {
            let sel: Vec<&Outcome> = out.iter().filter(|c| c.cpr == cpr).collect();
            let mut r = row(&sel, e);
            r.insert(
                1,
                (
                    "split".into(),
                    format!("{cpr} counts ({} cases)", sel.len()),
                ),
            );
            splits.push(r);
        }
        for &(lo, hi) in &bands {
            let sel: Vec<&Outcome> = out
                .iter()
                .filter(|c| c.noise >= lo && c.noise < hi)
                .collect();
            let mut r = row(&sel, e);
            r.insert(
                1,
                (
                    "split".into(),
                    format!("{:.0}-{:.0} mA ({} cases)", 1e3 * lo, 1e3 * hi, sel.len()),
                ),
            );
            splits.push(r);
        }
    }
    println!("\nby encoder and current noise:");
    let keep = [0usize, 1, 2, 3, 4, 5, 6, 12];
    let short: Vec<Vec<(String, String)>> = splits
        .iter()
        .map(|r| keep.iter().filter_map(|&i| r.get(i).cloned()).collect())
        .collect();
    print_table(&short);
    write_table(&args.out.join("splits.csv"), &splits)?;
    // one row per case
    let mut f = fs::File::create(args.out.join("cases.csv"))?;
    writeln!(
        f,
        "case,counts_per_rev,current_noise_a,speed_m_s,f_cement,f_grass,f_sand,sand_start,medium_strip,ident_refused,paper_correct,datasheet_correct,identified_correct,paper_false_sand_s,datasheet_false_sand_s,identified_false_sand_s,paper_missed,datasheet_missed,identified_missed"
    )?;
    for c in &out {
        let s = &c.scores;
        let share = |s: &Score| pct(s.correct, s.counted);
        let fs = |s: &Score| s.false_sand_s[0].max(s.false_sand_s[1]);
        writeln!(
            f,
            "{},{},{},{:.4},{:.4},{:.4},{:.4},{},{},{},{:.2},{:.2},{:.2},{:.3},{:.3},{:.3},{},{},{}",
            c.seed,
            c.cpr,
            c.noise,
            c.speed,
            c.f[0],
            c.f[1],
            c.f[2],
            c.sand_start
                .map_or("none", |s| if s == 0 { "left" } else { "right" }),
            c.medium_strip,
            c.refused,
            share(&s[0]),
            share(&s[1]),
            share(&s[2]),
            fs(&s[0]),
            fs(&s[1]),
            fs(&s[2]),
            s[0].missed_sand,
            s[1].missed_sand,
            s[2].missed_sand
        )?;
    }
    plot_confusion(&args.out.join("confusion.png"), &out)?;
    plot_f(&args.out.join("f_vs_truth.png"), &out)?;
    println!(
        "\nwrote table.csv, splits.csv, cases.csv, confusion.png, f_vs_truth.png to {}",
        args.out.display()
    );
    Ok(())
}
