//! Every combination of the drive's optional parts, on two wheels and on two axles: what
//! `DriveParams::validate` (and building the drive, and the slope probe) accepts does what its
//! docs say, and what they refuse is refused naming a part that would do nothing.
//!
//! ```text
//! parts:     baseline, heading, slip, side, gyro, correction_reference_speed,
//!            heading.lead_lag (with a heading loop), the slope probe (`ProbedDrive`)
//! accepted:  each part's own signals are in the output exactly when it is set, and taking
//!            the part away (with what needs it) changes the voltages the drive commands
//! refused:   Error::OutOfRange naming a part whose requirement the combination breaks
//! run:       1.2 s at rest (the gyro's standstill), 1.8 s at 0.2 m/s on uniform ground (the
//!            baselines learn), 2 s with the left (front-left) wheel on loose ground; each
//!            wheel a first-order motor, the right one 1 % faster, the loose wheel slipping 10 %
//!            (what the gyro sees and the encoders do not)
//! ```

mod common;
use common::sand_and_cement;
use terrain_observer::drive::slope::ProbeParams;
use terrain_observer::{DriveController, DriveInput, DriveParams, Error, HeadingLag, ProbedDrive};

/// The optional parts, in the order of the combination's bits.
const PARTS: [&str; 8] = [
    "baseline",
    "heading",
    "slip",
    "side",
    "gyro",
    "correction_reference_speed",
    "lead_lag",
    "probe",
];
const BASELINE: u32 = 1;
const HEADING: u32 = 2;
const SLIP: u32 = 4;
const SIDE: u32 = 8;
const GYRO: u32 = 16;
const SCHEDULING: u32 = 32;
const LEAD_LAG: u32 = 64;
const PROBE: u32 = 128;

const TS: f64 = 1e-3;
const STEPS: usize = 5000;

/// The platform's settings with the parts of `set`, each at its default, and no fault checks
/// (the synthetic plant does not model the motors' electrical equation).
fn settings(set: u32) -> DriveParams<f64> {
    let mut p = DriveParams::<f64>::platform();
    p.fault.speed_residual_limit = None;
    p.fault.torque_limit = None;
    let on = |part: u32| set & part != 0;
    p.baseline = on(BASELINE).then(|| p.baseline_default());
    p.heading = on(HEADING).then(|| p.heading_default());
    if let Some(h) = &mut p.heading {
        h.lead_lag = on(LEAD_LAG).then_some(HeadingLag::SlipEstimate);
    }
    p.slip = on(SLIP).then(sand_and_cement);
    p.side = on(SIDE).then(|| p.side_default());
    p.gyro = on(GYRO).then(|| p.gyro_default());
    p.correction_reference_speed = on(SCHEDULING).then_some(60.0);
    p
}

/// The names a refusal of `set` on `axles` axles may give: one for each requirement the
/// combination breaks (the docs of `DriveParams::validate` and `SlopeProbe::new`).
fn broken(set: u32, axles: usize) -> Vec<&'static str> {
    let (on, off) = (|p: u32| set & p != 0, |p: u32| set & p == 0);
    let mut names = Vec::new();
    if on(SCHEDULING) && on(SLIP) {
        names.push("correction_reference_speed");
    }
    if on(LEAD_LAG) && off(SLIP) {
        names.push("lead_lag");
    }
    if on(SIDE) && (off(BASELINE) || axles == 1) {
        names.push("side");
    }
    if on(GYRO) && off(HEADING) {
        names.push("gyro");
    }
    if on(PROBE) && off(SLIP) {
        names.push("slip");
    }
    names
}

/// `set` without `part` and the parts that need it.
fn without(set: u32, part: u32) -> u32 {
    let needs = match part {
        BASELINE => SIDE,
        HEADING => GYRO | LEAD_LAG,
        SLIP => LEAD_LAG | PROBE,
        _ => 0,
    };
    set & !(part | needs)
}

/// The synthetic robot: each wheel's motor speed follows its voltage through a first-order
/// lag, the right ones 1 % faster; the loose wheel draws more current and slips 10 %.
struct Plant<const N: usize> {
    speed: [[f64; 2]; N],
}

impl<const N: usize> Plant<N> {
    fn input(&self, k: usize) -> DriveInput<f64, N> {
        let t = k as f64 * TS;
        let (moving, loose) = (t >= 1.2, t >= 3.0);
        let mut current = [[if moving { 0.3 } else { 0.0 }; 2]; N];
        if loose {
            current[0][0] = 0.6;
        }
        // r/(2 n L) times the contacts' speed difference (the loose wheel's contact 10 % slower)
        let slip = if loose { 0.1 } else { 0.0 };
        let left = self.speed[0][0] * (1.0 - slip);
        DriveInput {
            speed_reference: if moving { 0.2 } else { 0.0 },
            current,
            speed: self.speed,
            supply_voltage: Some(12.0),
            yaw_rate: Some(0.05 / (2.0 * 10.0 * 0.1) * (self.speed[0][1] - left)),
            ..DriveInput::default()
        }
    }

    fn advance(&mut self, voltage: [[f64; 2]; N]) {
        for (w, v) in self.speed.iter_mut().zip(voltage) {
            for (s, gain) in [(0, 1.0), (1, 1.01)] {
                w[s] += TS / 0.05 * (gain * v[s] / 0.1196 - w[s]);
            }
        }
    }
}

/// One run's voltages, and whether each part's signals were in every output after the
/// standstill (baseline, heading, gyro, side).
type Run<const N: usize> = (Vec<[[f64; 2]; N]>, [bool; 4]);

fn record<const N: usize>(out: &terrain_observer::DriveOutput<f64, N>, seen: &mut [bool; 4]) {
    let present = [
        out.baseline.is_some(),
        out.heading.is_some(),
        out.gyro.is_some(),
        out.side.is_some(),
    ];
    for (s, p) in seen.iter_mut().zip(present) {
        *s &= p;
    }
}

fn run<const N: usize>(p: DriveParams<f64>) -> Result<Run<N>, Error> {
    let mut drive = DriveController::<f64, N>::new(p)?;
    let mut plant = Plant::<N> {
        speed: [[0.0; 2]; N],
    };
    let (mut trace, mut seen) = (Vec::with_capacity(STEPS), [true; 4]);
    for k in 0..STEPS {
        let out = drive.step(&plant.input(k))?;
        record(&out, &mut seen);
        trace.push(out.voltages());
        plant.advance(out.voltages());
    }
    Ok((trace, seen))
}

/// [`run`] with the slope probe on the drive's sides (`ProbedDrive`: its dither, the step,
/// its update and its command, a period).
fn run_probed<const N: usize>(p: DriveParams<f64>) -> Result<Run<N>, Error> {
    let mut drive = ProbedDrive::new(DriveController::<f64, N>::new(p)?, ProbeParams::platform())?;
    let mut plant = Plant::<N> {
        speed: [[0.0; 2]; N],
    };
    let (mut trace, mut seen) = (Vec::with_capacity(STEPS), [true; 4]);
    for k in 0..STEPS {
        let out = drive.step(&plant.input(k))?.drive;
        record(&out, &mut seen);
        trace.push(out.voltages());
        plant.advance(out.voltages());
    }
    Ok((trace, seen))
}

/// The run of `set` on `N` axles, or its refusal.
fn outcome<const N: usize>(set: u32) -> Result<Run<N>, Error> {
    let p = settings(set);
    p.validate()?;
    if set & PROBE == 0 {
        run::<N>(p)
    } else {
        run_probed::<N>(p)
    }
}

fn name_list(set: u32) -> String {
    let names: Vec<&str> = (0..PARTS.len())
        .filter(|b| set & (1 << b) != 0)
        .map(|b| PARTS[b])
        .collect();
    format!("[{}]", names.join(", "))
}

fn every_combination_does_what_its_docs_say<const N: usize>() {
    let combinations: Vec<u32> = (0..1u32 << PARTS.len())
        // a lead lag is a field of the heading loop
        .filter(|&s| s & LEAD_LAG == 0 || s & HEADING != 0)
        .collect();
    let outcomes: Vec<(u32, Result<Run<N>, Error>)> =
        combinations.iter().map(|&s| (s, outcome::<N>(s))).collect();
    let find = |set: u32| outcomes.iter().find(|(s, _)| *s == set).map(|(_, o)| o);
    let mut accepted = 0;
    for (set, result) in &outcomes {
        let (set, names) = (*set, name_list(*set));
        let expected = broken(set, N);
        match result {
            Err(Error::OutOfRange { name, .. }) => {
                assert!(
                    expected.contains(name),
                    "{N} axles, {names}: refused as {name:?}, expected one of {expected:?}"
                );
            }
            Err(e) => panic!("{N} axles, {names}: refused with {e:?}"),
            Ok((trace, seen)) => {
                accepted += 1;
                assert!(
                    expected.is_empty(),
                    "{N} axles, {names}: accepted, but {expected:?} would do nothing"
                );
                // the part's own signals in every output exactly when it is set
                let parts = [BASELINE, HEADING, GYRO, SIDE];
                for (part, &present) in parts.iter().zip(seen) {
                    assert_eq!(
                        present,
                        set & part != 0,
                        "{N} axles, {names}: signals of {}",
                        PARTS[part.trailing_zeros() as usize]
                    );
                }
                // every part changes what the drive commands
                for (b, part_name) in PARTS.iter().enumerate() {
                    let part = 1 << b;
                    if set & part == 0 {
                        continue;
                    }
                    let less = without(set, part);
                    let Some(Ok((other, _))) = find(less) else {
                        panic!("{N} axles, {names} without {part_name}: refused");
                    };
                    assert_ne!(
                        trace,
                        other,
                        "{N} axles, {names}: {part_name} changes no voltage (against {})",
                        name_list(less)
                    );
                }
            }
        }
    }
    // the paper's law, each part alone that needs nothing, and their combinations
    println!("{N} axles: {accepted} accepted");
    assert_eq!(accepted, if N == 1 { 32 } else { 48 }, "{N} axles");
}

#[test]
fn every_combination_on_two_wheels_does_what_its_docs_say_or_names_the_idle_part() {
    every_combination_does_what_its_docs_say::<1>();
}

#[test]
fn every_combination_on_two_axles_does_what_its_docs_say_or_names_the_idle_part() {
    every_combination_does_what_its_docs_say::<2>();
}

#[test]
fn a_side_memory_on_two_wheels_is_refused_when_the_drive_is_built() {
    let p = settings(BASELINE | SIDE);
    assert!(p.validate().is_ok());
    assert!(matches!(
        DriveController::<f64>::new(p),
        Err(Error::OutOfRange { name: "side", .. })
    ));
    assert!(DriveController::<f64, 2>::new(p).is_ok());
}
