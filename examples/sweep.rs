//! Sweep of the sand experiment: how much the algorithm reduces the final lateral deviation
//! over sand-strip lengths, three sands (the preset, a stiffer and a softer one, within the
//! robustness study's ranges), speeds, a ±20 % error of the controller's nominal motor model
//! against the plant (every constant of both nominal motors scaled together: a wrong
//! datasheet), and sensor noise levels. Each case runs with and without the
//! algorithm (same seed); the reduction is max|y| without / max|y| with over the run (the
//! largest lateral deviation: on a whole-run split the robot without the algorithm turns in
//! circles, so its final y says little).
//!
//! ```sh
//! cargo run --release --example sweep
//! cargo run --release --example sweep -- --out DIR
//! ```
//!
//! Besides the printout it writes into the output folder (default `target/sweep`):
//! `cases.csv`, one row per case (its strip, sand, speed, nominal model and sensors, max|y|
//! without and with the algorithm, the reduction, the time with over without and the share
//! of the run the fault detection withheld the correction), and `summary.csv`, the medians
//! and minima of the reduction by each dimension (`dimension,level,median,min`).

use std::fmt::Write as _;
use std::path::PathBuf;

use terrain_observer::sim::{Ground, Patch, Scenario, SensorParams};

mod cli;

/// Sweep of the sand experiment over strip lengths, sands, speeds, a wrong nominal motor
/// model and sensor noise, each case with and without the algorithm.
#[derive(clap::Parser)]
#[command(name = "sweep", version)]
struct Args {
    /// Where cases.csv and summary.csv go
    #[arg(long, value_name = "DIR", default_value = "target/sweep")]
    out: PathBuf,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = cli::parse();
    // the sands: the preset, a stiffer one (it slips less for more resistance: c2 = 8,
    // f = 0.2) and a softer one (c2 = 2, f = 0.3)
    let sands: [(&str, Ground); 3] = [
        ("preset sand", Ground::SAND),
        (
            "stiff sand",
            Ground {
                name: "stiff sand",
                c2: 8.0,
                rolling_resistance: 0.2,
                ..Ground::SAND
            },
        ),
        (
            "soft sand",
            Ground {
                name: "soft sand",
                c2: 2.0,
                rolling_resistance: 0.3,
                ..Ground::SAND
            },
        ),
    ];
    let strips = |sand: Ground| -> [(&'static str, Patch); 4] {
        [
            (
                "strip 0.5 m",
                Patch::left_strip(Ground::CEMENT, sand, 0.5, 1.0),
            ),
            (
                "strip 1 m",
                Patch::left_strip(Ground::CEMENT, sand, 0.5, 1.5),
            ),
            (
                "strip 2 m",
                Patch::left_strip(Ground::CEMENT, sand, 0.5, 2.5),
            ),
            ("whole run", Patch::split(sand, Ground::CEMENT)),
        ]
    };
    let strip_names = strips(Ground::SAND).map(|s| s.0);
    let speeds = [0.15, 0.25, 0.35];
    let mismatches = [0.8, 1.0, 1.2];
    let noises: [(&str, SensorParams); 3] = [
        (
            "low noise",
            SensorParams {
                counts_per_rev: 65536,
                current_noise: 1e-3,
                ..SensorParams::default()
            },
        ),
        ("default noise", SensorParams::default()),
        (
            "high noise",
            SensorParams {
                counts_per_rev: 4096,
                current_noise: 20e-3,
                ..SensorParams::default()
            },
        ),
    ];
    let bar = cli::progress(
        (sands.len() * 4 * speeds.len() * mismatches.len() * noises.len()) as u64,
        "sweep",
    );
    let mut cases = Vec::new();
    for (gi, &(_, sand)) in sands.iter().enumerate() {
        for (si, (_, map)) in strips(sand).iter().enumerate() {
            for (vi, &speed) in speeds.iter().enumerate() {
                for (mi, &k) in mismatches.iter().enumerate() {
                    for (ni, (_, sensors)) in noises.iter().enumerate() {
                        let mut sc = Scenario {
                            speed,
                            sensors: *sensors,
                            ..Scenario::platform()
                        };
                        // every constant of both nominal motors scaled by k
                        for m in &mut sc.controller.motors {
                            *m = m.map(|x| x * k);
                        }
                        let without = Scenario {
                            correction: false,
                            ..sc
                        }
                        .run(map, false)?
                        .metrics;
                        let with = sc.run(map, false)?.metrics;
                        let ratio = without.max_lateral_m / with.max_lateral_m.max(1e-6);
                        cases.push((
                            [si, gi, vi, mi, ni],
                            ratio,
                            without.max_lateral_m,
                            with.max_lateral_m,
                            with.time_s / without.time_s,
                            with.fallback_fraction,
                        ));
                        bar.inc(1);
                    }
                }
            }
        }
    }
    bar.finish_and_clear();
    let mut ratios: Vec<f64> = cases.iter().map(|c| c.1).collect();
    ratios.sort_by(f64::total_cmp);
    let q = |p: f64| ratios[((ratios.len() - 1) as f64 * p).round() as usize];
    println!(
        "{} cases (each with and without the algorithm, 3 m, seed 1)",
        cases.len()
    );
    println!(
        "reduction of the largest lateral deviation: min {:.1}x, 10 % {:.1}x, median {:.1}x, 90 % {:.1}x, max {:.1}x; at least 5x in {:.0} % of cases",
        q(0.0),
        q(0.1),
        q(0.5),
        q(0.9),
        q(1.0),
        100.0 * ratios.iter().filter(|&&r| r >= 5.0).count() as f64 / ratios.len() as f64
    );
    let dims: [(&str, Vec<&str>); 5] = [
        ("strip", strip_names.to_vec()),
        ("ground", sands.iter().map(|s| s.0).collect()),
        ("speed", vec!["0.15 m/s", "0.25 m/s", "0.35 m/s"]),
        ("nominal model", vec!["x0.8", "x1.0", "x1.2"]),
        ("sensors", noises.iter().map(|n| n.0).collect()),
    ];
    let mut summary = String::from("dimension,level,median,min\n");
    for (d, (title, labels)) in dims.iter().enumerate() {
        let parts: Vec<String> = labels
            .iter()
            .enumerate()
            .map(|(i, label)| {
                let mut r: Vec<f64> = cases.iter().filter(|c| c.0[d] == i).map(|c| c.1).collect();
                r.sort_by(f64::total_cmp);
                let _ = writeln!(
                    summary,
                    "{},{},{},{}",
                    cli::csv_field(title),
                    cli::csv_field(label),
                    r[r.len() / 2],
                    r[0]
                );
                format!("{label}: median {:.1}x (min {:.1}x)", r[r.len() / 2], r[0])
            })
            .collect();
        println!("  by {title:<14} {}", parts.join(", "));
    }
    // with the right motor model, by ground: the law's gain fits the preset sand
    let right_model: Vec<String> = sands
        .iter()
        .enumerate()
        .map(|(gi, (label, _))| {
            let mut r: Vec<f64> = cases
                .iter()
                .filter(|c| c.0[1] == gi && c.0[3] == 1)
                .map(|c| c.1)
                .collect();
            r.sort_by(f64::total_cmp);
            format!("{label}: median {:.1}x (min {:.1}x)", r[r.len() / 2], r[0])
        })
        .collect();
    println!("  by ground, model x1.0  {}", right_model.join(", "));
    // a wrong R or Kv makes the motor's electrical equation disagree with the encoder: the
    // fault detection takes it for a sensor fault and withholds the correction
    let withheld: Vec<String> = (0..mismatches.len())
        .map(|i| {
            let mut f: Vec<f64> = cases.iter().filter(|c| c.0[3] == i).map(|c| c.5).collect();
            f.sort_by(f64::total_cmp);
            format!(
                "x{:.1}: median {:.0} %",
                mismatches[i],
                100.0 * f[f.len() / 2]
            )
        })
        .collect();
    println!(
        "  correction withheld by the fault detection, share of the run: {}",
        withheld.join(", ")
    );
    let mut worst = cases.clone();
    worst.sort_by(|a, b| a.1.total_cmp(&b.1));
    println!("worst cases:");
    for c in worst.iter().take(5) {
        let [si, gi, vi, mi, ni] = c.0;
        println!(
            "  {:<12} {:<11} {:.2} m/s  model x{:.1}  {:<13}  max|y| without {:.3} m, with {:.3} m ({:.1}x), time with/without {:.2}",
            strip_names[si],
            sands[gi].0,
            speeds[vi],
            mismatches[mi],
            noises[ni].0,
            c.2,
            c.3,
            c.1,
            c.4
        );
    }
    write_tables(&args.out, &cases, &dims, &speeds, &mismatches, &summary)?;
    Ok(())
}

/// One case: its indices (strip, sand, speed, model, sensors), the reduction, max|y|
/// without and with, the time with over without and the share withheld.
type Case = ([usize; 5], f64, f64, f64, f64, f64);

/// Writes `cases.csv` (one row per case) and `summary.csv` into `dir`.
fn write_tables(
    dir: &std::path::Path,
    cases: &[Case],
    dims: &[(&str, Vec<&str>); 5],
    speeds: &[f64],
    mismatches: &[f64],
    summary: &str,
) -> std::io::Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut csv = String::from(
        "strip,sand,speed_m_s,nominal_model_scale,sensors,without_max_y_m,with_max_y_m,reduction,time_ratio,withheld_fraction\n",
    );
    for c in cases {
        let [si, gi, vi, mi, ni] = c.0;
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{},{},{}",
            dims[0].1[si],
            dims[1].1[gi],
            speeds[vi],
            mismatches[mi],
            dims[4].1[ni],
            c.2,
            c.3,
            c.1,
            c.4,
            c.5
        );
    }
    std::fs::write(dir.join("cases.csv"), csv)?;
    std::fs::write(dir.join("summary.csv"), summary)?;
    eprintln!("cases.csv and summary.csv written to {}", dir.display());
    Ok(())
}
