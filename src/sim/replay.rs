//! Offline replay of a drive log: the [`DriveController`] runs over [`LogRow`]s as it would
//! have on the robot, and each period's estimates and commands come out as a [`ReplayRow`].
//!
//! ```text
//! per row k:  calibrating[k] && !running → start_calibration;  !calibrating[k] && running → finish
//!             out[k] = DriveController::step(v*[k], ψ̇*[k], i_L[k], i_R[k], ω_L[k], ω_R[k], V_s[k])
//! ```
//!
//! The controller's inputs are exactly the log's columns, so replaying a log of a simulated
//! run with the run's controller settings gives the live run's estimates and commands bit for
//! bit; with other settings it shows what they would have made of the same measurements.
//! What the controller commands does not reach the logged plant, the measurements stay those
//! of the log, so with other settings the loop is open:
//! - the torque estimates and terrain classes depend on the measurements alone and are
//!   exact; the torque-difference output and the references follow from them;
//! - the speed loops' voltages drift from the logged ones (their integrators see speed
//!   errors the plant never answered);
//! - the fault detector checks each motor's electrical equation with the logged voltages, the
//!   ones the logged motors were driven with (the previous row's, through
//!   [`DriveController::set_applied_voltages`]), not with the ones this controller commanded,
//!   so other settings do not read as a sensor fault.

use std::io::Read;

use serde::Serialize;

use super::log::{LogError, LogErrorKind, LogReader, LogRow};
use crate::drive::{DriveController, TwoWheelInput, TwoWheelOutput};
use crate::error::Error;
use crate::terrain::Surface;

/// A [`DriveController`] fed from a log (see the [module docs](self)).
///
/// ```
/// use terrain_observer::sim::{LogRow, Replay};
/// use terrain_observer::{DriveController, DriveParams};
/// let mut replay = Replay::new(DriveController::new(DriveParams::<f64>::platform())?);
/// let out = replay.step(&LogRow { t_s: 0.0, speed_reference_m_s: 0.2, ..LogRow::default() })?;
/// // n·v/r = 10 · 0.2 / 0.05 = 40 rad/s, unchanged from rest
/// assert_eq!(out.left.reference, 40.0);
/// # Ok::<(), terrain_observer::Error>(())
/// ```
#[derive(Debug, Clone)]
pub struct Replay {
    drive: DriveController<f64>,
    calibrating: bool,
    applied: Option<[f64; 2]>,
}

impl Replay {
    /// Replays with `drive` as it is (set its correction and offset before).
    pub fn new(drive: DriveController<f64>) -> Self {
        Self {
            drive,
            calibrating: false,
            applied: None,
        }
    }

    /// One row: the calibration started or finished as the row says, then one controller
    /// step on the row's measurements and references.
    ///
    /// # Errors
    /// The controller's refusal ([`Error::NonFinite`] naming the input), that of
    /// [`DriveController::finish_calibration`], or [`Error::NonFinite`] naming
    /// `"left_voltage"` or `"right_voltage"` for a logged voltage that is not finite; no state
    /// changes then.
    pub fn step(&mut self, row: &LogRow) -> Result<TwoWheelOutput<f64>, Error> {
        // the row's voltages are the next row's applied ones: refuse them with this row
        crate::error::finite(row.left_voltage_v, "left_voltage")?;
        crate::error::finite(row.right_voltage_v, "right_voltage")?;
        let input = TwoWheelInput {
            speed_reference: row.speed_reference_m_s,
            yaw_rate_reference: row.yaw_rate_reference_rad_s,
            left_current: row.left_current_a,
            right_current: row.right_current_a,
            left_speed: row.left_speed_rad_s,
            right_speed: row.right_speed_rad_s,
            supply_voltage: row.supply_voltage(),
            yaw_rate: None,
        };
        // the step refuses what the calibration would take: try it on a copy first
        let mut drive = self.drive;
        // the fault check sees the voltages the logged motors received over the last period
        if let Some(v) = self.applied {
            drive.set_applied_voltages([v])?;
        }
        if row.calibrating && !self.calibrating {
            drive.start_calibration();
        } else if !row.calibrating && self.calibrating {
            drive.finish_calibration()?;
        }
        let out = TwoWheelOutput::from(drive.step(&input.into())?);
        self.drive = drive;
        self.calibrating = row.calibrating;
        self.applied = Some([row.left_voltage_v, row.right_voltage_v]);
        Ok(out)
    }

    /// The controller.
    pub fn controller(&self) -> &DriveController<f64> {
        &self.drive
    }
}

/// One replayed period: the estimates and what the controller commanded.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ReplayRow {
    /// Time, s (the log's).
    pub t_s: f64,
    /// Left rolling torque estimate T̂_L, N·m at the motor shaft.
    pub left_torque_est_nm: f64,
    /// Right rolling torque estimate T̂_R, N·m at the motor shaft.
    pub right_torque_est_nm: f64,
    /// Left rolling-resistance coefficient f̂_L.
    pub left_coefficient: f64,
    /// Right rolling-resistance coefficient f̂_R.
    pub right_coefficient: f64,
    /// The left terrain estimator's verdict.
    #[serde(serialize_with = "surface_name")]
    pub left_surface: Surface,
    /// The right terrain estimator's verdict.
    #[serde(serialize_with = "surface_name")]
    pub right_surface: Surface,
    /// The torque-difference controller's output u, rad/s.
    pub torque_output_rad_s: f64,
    /// Whether the reductions were applied.
    pub correction_enabled: bool,
    /// Whether a detected fault withheld the correction.
    pub fallback: bool,
    /// The left path reference ω_L*, motor rad/s.
    pub left_base_ref_rad_s: f64,
    /// The right path reference ω_R*, motor rad/s.
    pub right_base_ref_rad_s: f64,
    /// The left speed loop's reference after the reduction, rad/s.
    pub left_ref_rad_s: f64,
    /// The right speed loop's reference after the reduction, rad/s.
    pub right_ref_rad_s: f64,
    /// The left voltage commanded, V.
    pub left_voltage_v: f64,
    /// The right voltage commanded, V.
    pub right_voltage_v: f64,
}

impl ReplayRow {
    /// The row of a controller output `out` at time `t_s`.
    ///
    /// ```
    /// use terrain_observer::sim::{LogRow, Replay, ReplayRow};
    /// use terrain_observer::{DriveController, DriveParams, Surface};
    /// let mut replay = Replay::new(DriveController::new(DriveParams::<f64>::platform())?);
    /// let log = LogRow { t_s: 0.5, speed_reference_m_s: 0.1, ..LogRow::default() };
    /// let row = ReplayRow::new(log.t_s, &replay.step(&log)?);
    /// assert_eq!((row.t_s, row.left_base_ref_rad_s), (0.5, 20.0));
    /// assert_eq!(row.left_surface, Surface::Unknown);
    /// # Ok::<(), terrain_observer::Error>(())
    /// ```
    pub fn new(t_s: f64, out: &TwoWheelOutput<f64>) -> Self {
        let (vl, vr) = out.voltages();
        Self {
            t_s,
            left_torque_est_nm: out.left.observer.torque,
            right_torque_est_nm: out.right.observer.torque,
            left_coefficient: out.left.terrain.coefficient,
            right_coefficient: out.right.terrain.coefficient,
            left_surface: out.left.terrain.surface,
            right_surface: out.right.terrain.surface,
            torque_output_rad_s: out.torque.output,
            correction_enabled: out.correction_enabled,
            fallback: out.faults.fallback,
            left_base_ref_rad_s: out.left.base_reference,
            right_base_ref_rad_s: out.right.base_reference,
            left_ref_rad_s: out.left.reference,
            right_ref_rad_s: out.right.reference,
            left_voltage_v: vl,
            right_voltage_v: vr,
        }
    }
}

/// A surface as its lower-case name (`unknown`, `firm`, `loose`), for CSV.
pub(crate) fn surface_name<S: serde::Serializer>(s: &Surface, ser: S) -> Result<S::Ok, S::Error> {
    ser.serialize_str(match s {
        Surface::Unknown => "unknown",
        Surface::Firm => "firm",
        Surface::Loose => "loose",
    })
}

/// Reads a whole log from `reader` and replays it with `drive`: one [`ReplayRow`] per line.
///
/// ```
/// use terrain_observer::sim::replay_log;
/// use terrain_observer::{DriveController, DriveParams};
/// let log = "t_s,speed_reference_m_s,left_voltage_v,right_voltage_v,left_current_a,right_current_a,left_speed_rad_s,right_speed_rad_s\n\
///            0,0.2,0,0,0,0,0,0\n";
/// let rows = replay_log(log.as_bytes(), DriveController::new(DriveParams::<f64>::platform())?)?;
/// assert_eq!(rows[0].left_ref_rad_s, 40.0);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// The [`LogReader`]'s refusal, or [`LogErrorKind::Refused`] at the line the controller
/// refused.
pub fn replay_log<R: Read>(
    reader: R,
    drive: DriveController<f64>,
) -> Result<Vec<ReplayRow>, LogError> {
    let mut replay = Replay::new(drive);
    let mut rows = Vec::new();
    let mut log = LogReader::new(reader)?;
    while let Some(row) = log.next() {
        let row = row?;
        let out = replay.step(&row).map_err(|e| LogError {
            line: log.line(),
            column: None,
            kind: LogErrorKind::Refused(e),
        })?;
        rows.push(ReplayRow::new(row.t_s, &out));
    }
    Ok(rows)
}
