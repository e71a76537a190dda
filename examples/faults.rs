//! Sensor and actuator faults in the sand experiment (left wheel on sand from x = 0.5 m to
//! 2.5 m, 0.3 m/s, 3 m): for each fault, the largest lateral deviation without the
//! algorithm, with it (fault detection on: the default), and with it but detection off,
//! beside the fault-free run, and how long the detection held the correction back.
//!
//! ```sh
//! cargo run --release --example faults
//! cargo run --release --example faults -- --robust   # the same faults in the robust mode
//! ```
//!
//! Besides the printout it writes the table into the output folder (`--out DIR`, default
//! `target/faults`): `summary.csv` (`summary_robust.csv` with `--robust`), one row per fault:
//! max|y| and the final y (m) without the algorithm, with it and with it but detection off,
//! and the share of the run the detection held the correction back.

use std::fmt::Write as _;
use std::path::PathBuf;
use terrain_observer::sim::ground::slip_params;

use terrain_observer::Side;
use terrain_observer::sim::{EncoderFault, Ground, Metrics, Patch, Scenario, SensorParams, Supply};

/// The fault cases of the README's reliability table: name and scenario.
pub fn cases() -> Vec<(&'static str, Scenario)> {
    let base = Scenario::platform();
    let sensors = |f: fn(&mut SensorParams)| {
        let mut s = base;
        f(&mut s.sensors);
        s
    };
    let model = |k: f64| {
        let mut s = base;
        // every constant of both nominal motors scaled by k (a wrong datasheet)
        for m in &mut s.controller.motors {
            *m = m.map(|x| x * k);
        }
        s
    };
    let sag = |measured| Supply {
        voltage: 12.0,
        sag_from_s: 4.0,
        sag_to_s: 6.0,
        sag_voltage: 9.0,
        measured,
    };
    vec![
        ("fault-free", base),
        (
            "left encoder sticks at 3 s",
            sensors(|s| {
                s.encoder_fault = EncoderFault::Stuck {
                    side: Side::Left,
                    from_s: 3.0,
                }
            }),
        ),
        (
            "right encoder sticks at 3 s",
            sensors(|s| {
                s.encoder_fault = EncoderFault::Stuck {
                    side: Side::Right,
                    from_s: 3.0,
                }
            }),
        ),
        (
            "left encoder drops 30 % from 3 s",
            sensors(|s| {
                s.encoder_fault = EncoderFault::DropCounts {
                    side: Side::Left,
                    from_s: 3.0,
                    keep: 0.7,
                }
            }),
        ),
        (
            "left current offset +0.1 A",
            sensors(|s| s.current_offset = [0.1, 0.0]),
        ),
        (
            "left current gain x1.3",
            sensors(|s| s.current_gain = [1.3, 1.0]),
        ),
        (
            "currents saturate at 0.3 A",
            sensors(|s| s.current_limit = 0.3),
        ),
        (
            "supply sags to 9 V, 4-6 s",
            Scenario {
                supply: sag(true),
                ..base
            },
        ),
        (
            "same sag, supply not measured",
            Scenario {
                supply: sag(false),
                ..base
            },
        ),
        (
            "supply 10.5 V (saturation)",
            Scenario {
                supply: Supply::steady(10.5),
                ..base
            },
        ),
        (
            "10.5 V, not measured",
            Scenario {
                supply: Supply {
                    measured: false,
                    ..Supply::steady(10.5)
                },
                ..base
            },
        ),
        ("nominal model x0.7", model(0.7)),
        ("nominal model x1.3", model(1.3)),
    ]
}

/// Sensor and actuator faults in the sand experiment: each fault without the algorithm, with
/// it and with it but fault detection off.
#[derive(clap::Parser)]
#[command(name = "faults", version)]
struct Args {
    /// Run the controller in the robust mode instead of the paper's law
    #[arg(long)]
    robust: bool,
    /// Where summary.csv (summary_robust.csv with --robust) goes
    #[arg(long, value_name = "DIR", default_value = "target/faults")]
    out: PathBuf,
}

mod cli;

/// `sc` with its controller in the robust mode (`DriveParams::robust`), its motors kept.
pub fn robust(sc: Scenario) -> Scenario {
    Scenario {
        controller: sc.controller.robust(slip_params()),
        ..sc
    }
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Args = cli::parse();
    let in_robust_mode = args.robust;
    let mode = |sc: Scenario| if in_robust_mode { robust(sc) } else { sc };
    let map = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5);
    let free = mode(Scenario::platform()).run(&map, false)?.metrics;
    println!(
        "{}; largest lateral deviation max|y| [m] (final y in brackets); fault-free with the algorithm: {:.3}",
        if in_robust_mode {
            "robust mode"
        } else {
            "paper's law"
        },
        free.max_lateral_m
    );
    println!(
        "{:<34} {:>18} {:>18} {:>18} {:>9}",
        "fault", "without", "with (detection)", "with, no detection", "fallback"
    );
    let mut csv = String::from(
        "fault,without_max_y_m,without_final_y_m,with_max_y_m,with_final_y_m,no_detection_max_y_m,no_detection_final_y_m,fallback_fraction\n",
    );
    let show = |m: &Metrics| format!("{:.3} ({:+.3})", m.max_lateral_m, m.final_lateral_m);
    for (name, sc) in cases() {
        let sc = mode(sc);
        let without = Scenario {
            correction: false,
            ..sc
        }
        .run(&map, false)?
        .metrics;
        let with = sc.run(&map, false)?.metrics;
        let mut blind = sc;
        blind.controller.fault.speed_residual_limit = None;
        blind.controller.fault.torque_limit = None;
        let blind = blind.run(&map, false)?.metrics;
        println!(
            "{:<34} {:>18} {:>18} {:>18} {:>8.1}%",
            name,
            show(&without),
            show(&with),
            show(&blind),
            100.0 * with.fallback_fraction
        );
        let _ = writeln!(
            csv,
            "{},{},{},{},{},{},{},{}",
            cli::csv_field(name),
            without.max_lateral_m,
            without.final_lateral_m,
            with.max_lateral_m,
            with.final_lateral_m,
            blind.max_lateral_m,
            blind.final_lateral_m,
            with.fallback_fraction
        );
    }
    std::fs::create_dir_all(&args.out)?;
    let path = args.out.join(if in_robust_mode {
        "summary_robust.csv"
    } else {
        "summary.csv"
    });
    std::fs::write(&path, csv)?;
    eprintln!("table written to {}", path.display());
    Ok(())
}
