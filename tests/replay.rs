//! Replay of drive logs: a simulated run's log, written as CSV and read back, replays to the
//! live run's estimates and commands bit for bit, in every mode; bad logs are refused with
//! their line and column, and no input makes the reader panic.
#![cfg(feature = "sim")]

use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use terrain_observer::sim::ground::slip_params;
use terrain_observer::sim::{
    Driver, EncoderFault, Ground, LogErrorKind, LogReader, LogRow, Patch, Replay, ReplayRow,
    RunResult, Scenario, SensorParams, Supply, replay_log, write_log,
};
use terrain_observer::{DriveController, DriveParams, Side, Surface};

fn config() -> Config {
    Config {
        rng_seed: RngSeed::Fixed(0x7e91a),
        ..Config::default()
    }
}

fn sand_left() -> Patch {
    Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5)
}

/// The modes of the study: the paper's law, without it, with a calibration, the robust mode.
fn modes() -> [(&'static str, Scenario); 5] {
    let p = Scenario::platform();
    [
        ("paper", p),
        (
            "without",
            Scenario {
                correction: false,
                ..p
            },
        ),
        (
            "calibrated",
            Scenario {
                calibration: Some((1.0, 1.6)),
                ..p
            },
        ),
        (
            "robust",
            Scenario {
                controller: p.controller.robust(slip_params()),
                ..p
            },
        ),
        // a sagging measured supply, imperfect drivers and an encoder that drops counts:
        // the supply column, the voltage limits and the fault fall-back are replayed too
        (
            "faulty robust",
            Scenario {
                controller: p.controller.robust(slip_params()),
                supply: Supply {
                    sag_from_s: 2.0,
                    sag_to_s: 4.0,
                    sag_voltage: 7.0,
                    ..Supply::steady(12.0)
                },
                drivers: [Driver {
                    gain: [1.03, 0.98],
                    drop: [0.3, 0.2],
                }],
                sensors: SensorParams {
                    encoder_fault: EncoderFault::DropCounts {
                        side: Side::Right,
                        from_s: 5.0,
                        keep: 0.7,
                    },
                    ..SensorParams::default()
                },
                ..p
            },
        ),
    ]
}

fn csv_of(run: &RunResult) -> Vec<u8> {
    let mut csv = Vec::new();
    write_log(&mut csv, &run.log).unwrap();
    csv
}

/// The replay of a run's CSV log with the run's own controller settings.
fn replayed(sc: &Scenario, run: &RunResult) -> Vec<ReplayRow> {
    let mut drive = DriveController::new(sc.controller).unwrap();
    drive.set_correction(sc.correction);
    replay_log(csv_of(run).as_slice(), drive).unwrap()
}

fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

#[test]
fn a_simulated_log_replays_to_the_live_estimates_bit_for_bit_in_every_mode() {
    for (name, sc) in modes() {
        let live = sc.run(&sand_left(), true).unwrap();
        assert!(live.metrics.reached, "{name}");
        let rows = replayed(&sc, &live);
        assert_eq!(rows.len(), live.trace.len(), "{name}");
        assert_eq!(rows.len(), live.log.len(), "{name}");
        for ((r, t), l) in rows.iter().zip(&live.trace).zip(&live.log) {
            let at = format!("{name} at t = {} s", t.t_s);
            assert!(same(r.t_s, t.t_s), "{at}");
            assert!(same(r.left_torque_est_nm, t.left_torque_est_nm), "{at}");
            assert!(same(r.right_torque_est_nm, t.right_torque_est_nm), "{at}");
            assert_eq!(
                (r.left_surface, r.right_surface),
                (t.left_surface, t.right_surface),
                "{at}"
            );
            assert!(same(r.left_ref_rad_s, t.left_ref_rad_s), "{at}");
            assert!(same(r.right_ref_rad_s, t.right_ref_rad_s), "{at}");
            assert!(same(r.torque_output_rad_s, t.torque_output_rad_s), "{at}");
            // the commanded voltages, before the drivers and the supply
            assert!(same(r.left_voltage_v, l.left_voltage_v), "{at}");
            assert!(same(r.right_voltage_v, l.right_voltage_v), "{at}");
        }
        // the run is not trivial: the left wheel was told loose, and the correction acted
        assert!(
            rows.iter().any(|r| r.left_surface == Surface::Loose),
            "{name}"
        );
        if sc.correction {
            assert!(
                rows.iter()
                    .any(|r| r.right_ref_rad_s < r.right_base_ref_rad_s),
                "{name}"
            );
        }
    }
}

/// The CSV text without the named columns (the log's fields are plain numbers: no quoting).
fn without_columns(csv: &[u8], drop: &[&str]) -> String {
    let text = std::str::from_utf8(csv).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<bool> = header.iter().map(|h| !drop.contains(h)).collect();
    let pick = |line: &str| -> String {
        line.split(',')
            .zip(&keep)
            .filter(|(_, k)| **k)
            .map(|(f, _)| f)
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut out = pick(&header.join(","));
    out.push('\n');
    for line in lines {
        out.push_str(&pick(line));
        out.push('\n');
    }
    out
}

#[test]
fn a_log_with_counts_and_no_speeds_replays_bit_for_bit_too() {
    // the paper's law and the faulty robust run (an encoder that drops counts)
    for (name, sc) in [modes()[0], modes()[4]] {
        let live = sc.run(&sand_left(), true).unwrap();
        let counts_only = without_columns(&csv_of(&live), &LogRow::SPEEDS);
        assert!(!counts_only.lines().next().unwrap().contains("speed_rad_s"));
        let reader = LogReader::with_encoder(
            counts_only.as_bytes(),
            sc.sensors.counts_per_rev,
            sc.controller.sample_time,
        )
        .unwrap();
        let mut drive = DriveController::new(sc.controller).unwrap();
        drive.set_correction(sc.correction);
        let mut replay = Replay::new(drive);
        let mut n = 0;
        for (row, (l, t)) in reader.zip(live.log.iter().zip(&live.trace)) {
            let row = row.unwrap();
            let at = format!("{name} at t = {} s", row.t_s);
            assert!(same(row.left_speed_rad_s, l.left_speed_rad_s), "{at}");
            assert!(same(row.right_speed_rad_s, l.right_speed_rad_s), "{at}");
            let out = replay.step(&row).unwrap();
            assert!(same(out.left.observer.torque, t.left_torque_est_nm), "{at}");
            assert!(
                same(out.right.observer.torque, t.right_torque_est_nm),
                "{at}"
            );
            n += 1;
        }
        assert_eq!(n, live.log.len(), "{name}");
    }
}

#[test]
fn a_log_without_speeds_needs_both_counts_and_a_count_in_every_row() {
    let header = "t_s,speed_reference_m_s,left_voltage_v,right_voltage_v,left_current_a,right_current_a,left_encoder_count";
    let e = LogReader::with_encoder(format!("{header}\n").as_bytes(), 16384, 1e-3).unwrap_err();
    // one count column is not enough: the speeds are then required, the first one named
    assert_eq!(e.kind, LogErrorKind::MissingColumn);
    assert_eq!(e.column.as_deref(), Some("left_speed_rad_s"));
    // without the encoder, the speeds are required as ever
    let e = LogReader::new(format!("{header},right_encoder_count\n").as_bytes()).unwrap_err();
    assert_eq!(e.column.as_deref(), Some("left_speed_rad_s"));
    let log =
        format!("{header},right_encoder_count\n0,0.1,1,1,0.2,0.2,5,6\n0.001,0.1,1,1,0.2,0.2,,7\n");
    let mut rows = LogReader::with_encoder(log.as_bytes(), 16384, 1e-3).unwrap();
    assert!(rows.next().unwrap().is_ok());
    let e = rows.next().unwrap().unwrap_err();
    assert_eq!(
        (e.line, e.column.as_deref(), e.kind),
        (3, Some("left_encoder_count"), LogErrorKind::Empty)
    );
    assert!(LogReader::with_encoder(log.as_bytes(), 0, 1e-3).is_err());
    assert!(LogReader::with_encoder(log.as_bytes(), 16384, f64::NAN).is_err());
}

#[test]
fn the_faulty_run_replays_its_fall_back_and_its_supply() {
    let (_, sc) = modes()[4];
    let live = sc.run(&sand_left(), true).unwrap();
    let rows = replayed(&sc, &live);
    assert!(rows.iter().any(|r| r.fallback));
    assert!(live.log.iter().any(|l| l.supply_voltage_v == 7.0));
    assert!(
        live.log
            .iter()
            .any(|l| l.left_voltage_v > 7.0 && l.t_s < 2.0)
    );
    assert!(
        rows.iter()
            .filter(|r| (2.0..4.0).contains(&r.t_s))
            .all(|r| r.left_voltage_v.abs() <= 7.0)
    );
}

#[test]
fn a_written_log_reads_back_to_the_same_rows() {
    let sc = Scenario {
        calibration: Some((1.0, 1.6)),
        ..Scenario::platform()
    };
    let live = sc.run(&sand_left(), true).unwrap();
    let back: Vec<LogRow> = LogReader::new(csv_of(&live).as_slice())
        .unwrap()
        .collect::<Result<_, _>>()
        .unwrap();
    assert_eq!(back, live.log);
    assert!(back.iter().any(|r| r.calibrating));
    assert!(back.last().unwrap().left_encoder_count.unwrap() > 10_000);
}

#[test]
fn replaying_with_other_settings_changes_the_commands_not_the_measurements() {
    let sc = Scenario::platform();
    let live = sc.run(&sand_left(), true).unwrap();
    let mut other = sc.controller;
    other.torque.kp *= 2.0;
    let rows = replay_log(
        csv_of(&live).as_slice(),
        DriveController::new(other).unwrap(),
    )
    .unwrap();
    // the observers see the same measurements: the same estimates
    assert!(
        rows.iter()
            .zip(&live.trace)
            .all(|(r, t)| same(r.left_torque_est_nm, t.left_torque_est_nm))
    );
    assert!(
        rows.iter()
            .zip(&live.trace)
            .any(|(r, t)| r.torque_output_rad_s > t.torque_output_rad_s)
    );
}

/// A short real log as text, its lines.
fn short_log() -> Vec<String> {
    let sc = Scenario {
        max_time: 0.05,
        ..Scenario::platform()
    };
    let run = sc.run(&sand_left(), true).unwrap();
    String::from_utf8(csv_of(&run))
        .unwrap()
        .lines()
        .map(str::to_owned)
        .collect()
}

fn read(text: &str) -> Result<Vec<LogRow>, terrain_observer::sim::LogError> {
    LogReader::new(text.as_bytes())?.collect()
}

/// The log with field `col` of line `line` (1-based) replaced by `value`.
fn with_field(lines: &[String], line: usize, col: &str, value: &str) -> String {
    let k = lines[0].split(',').position(|h| h == col).unwrap();
    let mut out = String::new();
    for (n, l) in lines.iter().enumerate() {
        if n + 1 == line {
            let mut f: Vec<&str> = l.split(',').collect();
            f[k] = value;
            out += &f.join(",");
        } else {
            out += l;
        }
        out += "\n";
    }
    out
}

#[test]
fn bad_values_are_refused_with_their_line_and_column() {
    let lines = short_log();
    for (col, value, kind) in [
        ("left_current_a", "NaN", LogErrorKind::NonFinite),
        ("right_speed_rad_s", "inf", LogErrorKind::NonFinite),
        (
            "supply_voltage_v",
            "12 V",
            LogErrorKind::Unparsable("12 V".into()),
        ),
        (
            "left_encoder_count",
            "1.5",
            LogErrorKind::Unparsable("1.5".into()),
        ),
        ("calibrating", "yes", LogErrorKind::Unparsable("yes".into())),
    ] {
        let e = read(&with_field(&lines, 20, col, value)).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (20, Some(col)), "{col}");
        assert_eq!(e.kind, kind, "{col}");
    }
    let e = read(&with_field(&lines, 30, "t_s", "0.01")).unwrap_err();
    assert_eq!((e.line, e.column.as_deref()), (30, Some("t_s")));
    assert!(matches!(e.kind, LogErrorKind::NonMonotonicTime { .. }));
}

#[test]
fn a_log_without_a_required_column_is_refused_by_its_name() {
    let lines = short_log();
    for col in LogRow::REQUIRED {
        let k = lines[0].split(',').position(|h| h == col).unwrap();
        let text: String = lines
            .iter()
            .map(|l| {
                let mut f: Vec<&str> = l.split(',').collect();
                f.remove(k);
                f.join(",") + "\n"
            })
            .collect();
        let e = read(&text).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (1, Some(col)));
        assert_eq!(e.kind, LogErrorKind::MissingColumn);
    }
}

#[test]
fn a_replay_names_the_line_the_controller_refuses() {
    // finite but past what the observer can take: its estimate overflows
    let lines = short_log();
    let text = with_field(&lines, 12, "left_current_a", "1e308");
    let drive = DriveController::new(DriveParams::platform()).unwrap();
    let e = replay_log(text.as_bytes(), drive).unwrap_err();
    assert_eq!(e.line, 12);
    assert!(matches!(e.kind, LogErrorKind::Refused(_)), "{e}");
    assert!(
        e.to_string()
            .starts_with("line 12: the drive controller refused the row")
    );
}

proptest! {
    #![proptest_config(config())]

    /// A log cut anywhere reads to a prefix of its rows, and only if the cut falls at the
    /// end of a line (or inside the header); else the error names a line and a column.
    #[test]
    fn a_cut_log_is_a_prefix_or_an_error_that_names_the_place(cut in 0usize..10_000) {
        let lines = short_log();
        let full = lines.join("\n") + "\n";
        let rows = read(&full).unwrap();
        let cut = cut % (full.len() + 1);
        let text = &full[..cut];
        let header_end = lines[0].len() + 1;
        match read(text) {
            Ok(got) => {
                prop_assert_eq!(&got[..], &rows[..got.len()]);
                prop_assert!(cut < header_end || text.ends_with('\n'), "cut at {}", cut);
                prop_assert_eq!(got.len(), text.matches('\n').count().saturating_sub(1));
            }
            Err(e) => {
                prop_assert!(e.line >= 1 && e.line <= lines.len() as u64);
                if cut >= header_end {
                    prop_assert!(e.column.is_some(), "{}", e);
                    prop_assert_eq!(e.line, text.matches('\n').count() as u64 + 1);
                }
            }
        }
    }

    /// Arbitrary bytes after a valid header, or anywhere: an error or rows, never a panic.
    #[test]
    fn arbitrary_bytes_never_make_the_reader_panic(
        bytes in proptest::collection::vec(any::<u8>(), 0..400),
        with_header in any::<bool>(),
    ) {
        let mut input = Vec::new();
        if with_header {
            input.extend_from_slice(short_log()[0].as_bytes());
            input.push(b'\n');
        }
        input.extend_from_slice(&bytes);
        if let Ok(reader) = LogReader::new(input.as_slice()) {
            for row in reader {
                match row {
                    Ok(r) => prop_assert!(r.t_s.is_finite()),
                    Err(e) => prop_assert!(e.line >= 1 && !e.to_string().is_empty()),
                }
            }
        }
        let drive = DriveController::new(DriveParams::platform()).unwrap();
        let _ = replay_log(input.as_slice(), drive);
    }
}
