//! The whole closed loop, f64, with the left wheels on sand and the right ones on cement,
//! the correction active:
//!
//! - `closed_loop_f64/control_period`: the two-wheel robot; one control period = sensors
//!   (encoder counts, seeded current noise), `DriveController::step`, and the plant's
//!   sub-step (two geared motors, Burckhardt contacts, planar body);
//! - `closed_loop_six_wheel_f64/control_period`: the six-wheel skid-steer robot
//!   (`SkidScenario::<3>::platform`); one control period = `SkidSensors::read`,
//!   `DriveController::<f64, 3>::step` and `SkidSteer::step` (six motors, contacts
//!   with lateral scrub, planar body);
//! - `scenario/sand_with_3m`: a whole two-wheel scenario run, 3 m at 0.3 m/s with sand under
//!   the left wheel (about 11.8 s simulated), no trace;
//! - `drive_in_loop_{f64,f32}/paper`, `/robust`, `/robust_probe` and `/robust_gyro`:
//!   `DriveController::step` alone (f64 or f32), in the paper's mode, in the robust mode, in
//!   the robust mode with `drive::slope::SlopeProbe` around it (per period its `apply`, the
//!   step, its `update` and its command), and in the gyro mode (`DriveParams::robust_gyro`,
//!   fed a simulated MEMS gyro: 0.3 °/s bias, 0.01 °/s/√Hz, 1 % scale, one sample late), over the measurements of its own closed loop (the f64 plant, sand
//!   under the left wheel from 0.5 m): each mode's loop is run and logged first, and every
//!   iteration replays the 4096 periods from 2 s on from the drive's snapshot at 2 s, so the
//!   drive computes exactly what it computed in the loop (checked, voltage for voltage,
//!   before timing), its correction applied throughout and acting (the probe probing) in
//!   most periods.
//!
//! Both closed-loop groups count one element per control period and run 1000 periods per
//! iteration, from a snapshot taken after 2 s of driving.
//!
//! `cargo bench --bench closed_loop -- --count f64 robust` (or `f32`, and `paper`,
//! `robust_probe` or `robust_gyro`) runs one mode's replay ten times without criterion and prints its
//! checksum, for an instruction count: under `valgrind --tool=callgrind
//! --toggle-collect='*replay*'` on the bench binary, the count over 10 · 4096 is the
//! instructions per control period.

use criterion::{BatchSize, Criterion, Throughput, criterion_group};
use std::hint::black_box;
use terrain_observer::drive::slope::{ProbeOutput, ProbeParams, ProbePhase, SlopeProbe};
use terrain_observer::sim::ground::slip_params;
use terrain_observer::sim::gyro::{GyroFault, GyroModel, SimGyro};
use terrain_observer::sim::{
    Ground, Patch, Robot, Scenario, Sensors, SkidScenario, SkidSensors, SkidSteer,
};
use terrain_observer::{
    DriveController, DriveInput, DriveParams, Real, TwoWheelInput, TwoWheelOutput,
};

const PERIODS: u64 = 1000;

/// Periods the drive-alone group replays per iteration.
const WINDOW: usize = 4096;

fn benches(c: &mut Criterion) {
    let sc = Scenario::platform();
    let map = Patch::split(Ground::SAND, Ground::CEMENT);
    let ts = sc.controller.sample_time;
    let h = ts / f64::from(sc.sub_steps);
    let mut robot = Robot::new(sc.robot, h).unwrap();
    let mut drive = DriveController::new(sc.controller).unwrap();
    let mut sensors = Sensors::new(sc.sensors).unwrap();
    let period = |robot: &mut Robot, drive: &mut DriveController<f64>, sensors: &mut Sensors| {
        let m = sensors.read(robot.state(), ts);
        let input = TwoWheelInput {
            speed_reference: 0.3,
            yaw_rate_reference: 0.0,
            left_current: m.left_current,
            right_current: m.right_current,
            left_speed: m.left_speed,
            right_speed: m.right_speed,
            supply_voltage: Some(12.0),
            yaw_rate: None,
        };
        if let Ok(out) = drive.step(&input.into()) {
            let [[vl, vr]] = out.voltages();
            for _ in 0..sc.sub_steps {
                let _ = robot.step(vl, vr, &map);
            }
        }
    };
    // warm up into steady driving on the split (2 s: at speed, correction active), then every
    // iteration runs the next second from that snapshot: left to run on, the robot would
    // leave the split within minutes of simulated time (the method holds the torque balance,
    // not the heading) and the bench would measure both wheels on sand
    for _ in 0..2000 {
        period(&mut robot, &mut drive, &mut sensors);
    }
    let snapshot = (robot, drive, sensors);
    let mut g = c.benchmark_group("closed_loop_f64");
    g.throughput(Throughput::Elements(PERIODS));
    g.bench_function("control_period", |b| {
        b.iter_batched_ref(
            || snapshot.clone(),
            |(robot, drive, sensors)| {
                for _ in 0..PERIODS {
                    period(robot, drive, sensors);
                }
                black_box(robot.state().x)
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();

    six_wheels(c, &map);
    drive_in_loop::<f64>(c, "f64");
    drive_in_loop::<f32>(c, "f32");

    let strip = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5);
    let mut g = c.benchmark_group("scenario");
    g.sample_size(20);
    g.bench_function("sand_with_3m", |b| {
        b.iter(|| black_box(sc.run(black_box(&strip), false).unwrap().metrics))
    });
    g.finish();
}

/// The six-wheel robot's control period on `map`, as the two-wheel group's.
fn six_wheels(c: &mut Criterion, map: &Patch) {
    let sc = SkidScenario::<3>::platform();
    let ts = sc.controller.sample_time;
    let h = ts / f64::from(sc.sub_steps);
    let vs = sc.supply.voltage;
    let mut robot = SkidSteer::new(sc.robot, h).unwrap();
    let mut drive = sc.drive().unwrap();
    let mut sensors = SkidSensors::new(sc.sensors).unwrap();
    let period = |robot: &mut SkidSteer<3>,
                  drive: &mut DriveController<f64, 3>,
                  sensors: &mut SkidSensors<3>| {
        let m = sensors.read(robot.state(), ts);
        let input = DriveInput {
            speed_reference: sc.speed,
            yaw_rate_reference: 0.0,
            current: m.current,
            speed: m.speed,
            supply_voltage: Some(vs),
            yaw_rate: None,
        };
        if let Ok(out) = drive.step(&input) {
            let v = out.voltages().map(|a| a.map(|v| v.clamp(-vs, vs)));
            for _ in 0..sc.sub_steps {
                let _ = robot.step(&v, map);
            }
        }
    };
    // warm up 2 s as the two-wheel group does, then run the next second from the snapshot
    for _ in 0..2000 {
        period(&mut robot, &mut drive, &mut sensors);
    }
    let snapshot = (robot, drive, sensors);
    let mut g = c.benchmark_group("closed_loop_six_wheel_f64");
    g.throughput(Throughput::Elements(PERIODS));
    g.bench_function("control_period", |b| {
        b.iter_batched_ref(
            || snapshot.clone(),
            |(robot, drive, sensors)| {
                for _ in 0..PERIODS {
                    period(robot, drive, sensors);
                }
                black_box(robot.state().x)
            },
            BatchSize::SmallInput,
        )
    });
    g.finish();
}

/// A drive and, optionally, the slope probe around it.
type Loop<T> = (DriveController<T>, Option<SlopeProbe<T>>);

/// One period of the drive as a user runs it (with the probe: its dither into the input, the
/// drive's step, the probe's update, its command): the drive's output and the probe's.
#[inline(always)]
fn drive_period<T: Real>(
    (d, probe): &mut Loop<T>,
    input: &TwoWheelInput<T>,
) -> Option<(TwoWheelOutput<T>, Option<ProbeOutput<T>>)> {
    match probe {
        None => d.step(&input.into()).ok().map(|out| (out.into(), None)),
        Some(p) => {
            let mut input = *input;
            p.apply(&mut input);
            let out = TwoWheelOutput::from(d.step(&input.into()).ok()?);
            let o = p.update(&out, &input).ok();
            if let Some(o) = &o {
                let _ = o.command.apply_to(d);
            }
            Some((out, o))
        }
    }
}

/// The two-wheel closed loop of `params` in `T` (with the slope probe if `probe`, the gyro's
/// rate in the input if `gyro`) on `map` (the plant in f64), logged: the drive at 2 s, and the measurements it consumed and the
/// voltages it commanded over the next [`WINDOW`] periods.
#[allow(clippy::type_complexity, reason = "the three parts of one log")]
fn record<T: Real>(
    sc: &Scenario,
    params: DriveParams<T>,
    (probe, gyro): (bool, bool),
    map: &Patch,
) -> (Loop<T>, Vec<TwoWheelInput<T>>, Vec<(T, T)>) {
    let ts = sc.controller.sample_time;
    let h = ts / f64::from(sc.sub_steps);
    let t = |x: f64| -> T { nalgebra::convert(x) };
    let mut robot = Robot::new(sc.robot, h).unwrap();
    let mut drive: Loop<T> = (
        DriveController::new(params).unwrap(),
        probe.then(|| SlopeProbe::new(ProbeParams::platform(), &params).unwrap()),
    );
    let mut sensors = Sensors::new(sc.sensors).unwrap();
    let mut rate_gyro =
        gyro.then(|| SimGyro::new(GyroModel::consumer(7), GyroFault::None).unwrap());
    let (mut start, mut inputs, mut voltages) = (drive, Vec::new(), Vec::new());
    for k in 0..2000 + WINDOW {
        if k == 2000 {
            start = drive;
        }
        let m = sensors.read(robot.state(), ts);
        let yaw_rate = rate_gyro
            .as_mut()
            .and_then(|g| g.read(robot.state().yaw_rate, ts));
        let input = TwoWheelInput {
            speed_reference: t(0.3),
            yaw_rate_reference: T::zero(),
            left_current: t(m.left_current),
            right_current: t(m.right_current),
            left_speed: t(m.left_speed),
            right_speed: t(m.right_speed),
            supply_voltage: Some(t(12.0)),
            yaw_rate: yaw_rate.map(t),
        };
        let (vl, vr) = drive_period(&mut drive, &input).unwrap().0.voltages();
        let (vl64, vr64): (f64, f64) = (vl.to_subset().unwrap(), vr.to_subset().unwrap());
        for _ in 0..sc.sub_steps {
            robot.step(vl64, vr64, map).unwrap();
        }
        if k >= 2000 {
            inputs.push(input);
            voltages.push((vl, vr));
        }
    }
    (start, inputs, voltages)
}

#[inline(never)]
fn replay<T: Real>(d: &mut Loop<T>, inputs: &[TwoWheelInput<T>]) -> T {
    let mut cs = T::zero();
    for input in inputs {
        if let Some((out, _)) = drive_period(d, input) {
            let (vl, vr) = out.voltages();
            cs += vl + vr;
        }
    }
    cs
}

/// The modes the drive-alone group replays: name, settings, and whether the slope probe
/// runs around the drive and whether a gyro feeds it.
#[allow(clippy::type_complexity, reason = "a table of four modes")]
fn loop_modes<T: Real>() -> [(&'static str, DriveParams<T>, (bool, bool)); 4] {
    let paper = DriveParams::<T>::platform();
    [
        ("paper", paper, (false, false)),
        ("robust", paper.robust(slip_params()), (false, false)),
        ("robust_probe", paper.robust(slip_params()), (true, false)),
        (
            "robust_gyro",
            paper.robust_gyro(slip_params()),
            (false, true),
        ),
    ]
}

/// A mode's logged loop, checked: the replay is the loop (the same voltages), its
/// correction applied throughout and acting (with the probe: probing on the sand wheel) in
/// most periods.
fn logged<T: Real>(
    mode: &str,
    params: DriveParams<T>,
    (probe, gyro): (bool, bool),
) -> (Loop<T>, Vec<TwoWheelInput<T>>) {
    let sc = Scenario::platform();
    let strip = Patch::left_strip(Ground::CEMENT, Ground::SAND, 0.5, 2.5);
    let (start, inputs, voltages) = record(&sc, params, (probe, gyro), &strip);
    let (mut d, mut applied, mut acting) = (start, 0, 0);
    for (input, v) in inputs.iter().zip(&voltages) {
        let (out, o) = drive_period(&mut d, input).unwrap();
        assert!(out.voltages() == *v);
        assert_eq!(o.is_some(), probe);
        assert_eq!(out.gyro.is_some(), gyro);
        applied += usize::from(out.correction_enabled);
        acting += usize::from(match o {
            None => out.torque.active,
            Some(o) => o.phase == ProbePhase::Probing,
        });
    }
    assert!(
        applied == WINDOW && acting > WINDOW / 2,
        "{mode}: {applied} {acting}"
    );
    (start, inputs)
}

/// `DriveController::step` alone over its own closed loop's measurements, per mode, the
/// drive in `T`.
fn drive_in_loop<T: Real>(c: &mut Criterion, name: &str) {
    let mut g = c.benchmark_group(format!("drive_in_loop_{name}"));
    g.throughput(Throughput::Elements(WINDOW as u64));
    for (mode, params, with) in loop_modes::<T>() {
        let (start, inputs) = logged(mode, params, with);
        g.bench_function(mode, |b| {
            b.iter_batched_ref(
                || start,
                |d| black_box(replay(d, black_box(&inputs))),
                BatchSize::SmallInput,
            )
        });
    }
    g.finish();
}

/// `--count T MODE`: one mode's replay ten times, its checksum printed.
fn count<T: Real + std::fmt::Display>(mode: &str) {
    let Some((_, params, with)) = loop_modes::<T>().into_iter().find(|m| m.0 == mode) else {
        panic!("--count f64|f32 paper|robust|robust_probe|robust_gyro");
    };
    let (start, inputs) = logged(mode, params, with);
    let mut checksum = T::zero();
    for _ in 0..10 {
        let mut d = start;
        checksum += replay(&mut d, black_box(&inputs));
    }
    println!("{mode}: 10 replays of {WINDOW} periods, checksum {checksum}");
}

criterion_group!(benches_group, benches);

fn main() {
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--count") {
        let mode = args.get(i + 2).map_or("", String::as_str);
        match args.get(i + 1).map(String::as_str) {
            Some("f32") => count::<f32>(mode),
            _ => count::<f64>(mode),
        }
        return;
    }
    benches_group();
    Criterion::default().configure_from_args().final_summary();
}
