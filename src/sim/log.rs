//! The drive log: one row per control period with everything the drive controller consumed,
//! as CSV through `csv` and serde, so a run (simulated or from the robot) can be replayed
//! offline ([`replay`](super::replay)).
//!
//! ```text
//! column                    unit   required  meaning
//! t_s                       s      yes       time of the sample, strictly increasing
//! speed_reference_m_s       m/s    yes       forward speed reference v* (+ forward)
//! yaw_rate_reference_rad_s  rad/s  no (0)    yaw-rate reference ψ̇* (+ counter-clockwise, left)
//! supply_voltage_v          V      no (0)    measured supply voltage, 0 = not measured (`None`)
//! left_voltage_v            V      yes       voltage the controller commanded (+ drives forward)
//! right_voltage_v           V      yes
//! left_current_a            A      yes       measured armature current (+ drives forward)
//! right_current_a           A      yes
//! left_speed_rad_s          rad/s  yes       motor speed as the controller saw it (+ forward)
//! right_speed_rad_s         rad/s  yes
//! left_encoder_count        count  no        encoder count (informational, may be empty)
//! right_encoder_count       count  no
//! calibrating               bool   no (false) a torque-difference calibration runs this period
//! ```
//!
//! Extra columns are ignored; fields may carry surrounding spaces. Every value must be
//! finite, and every line, the last one included, must end with a line break (a last line
//! without one is taken for a truncated file). [`LogReader`] names the line and the column of
//! whatever it refuses ([`LogError`]); it never panics, whatever the bytes.
//!
//! Floats are written with the shortest representation that reads back to the same `f64`
//! (csv writes them that way), so a written log reads back bit for bit.

use std::collections::VecDeque;
use std::fmt;
use std::io::{self, Read, Write};

use serde::{Deserialize, Serialize};

use crate::error::Error;

/// One control period of a drive log (the columns are in the [module docs](self)).
///
/// ```
/// use terrain_observer::sim::{LogReader, LogRow, write_log};
/// let row = LogRow { t_s: 1e-3, speed_reference_m_s: 0.1 + 0.2, left_current_a: 0.25, ..LogRow::default() };
/// let mut csv = Vec::new();
/// write_log(&mut csv, &[row])?;
/// let back: Vec<LogRow> = LogReader::new(csv.as_slice())?.collect::<Result<_, _>>()?;
/// assert_eq!(back, [row]); // 0.30000000000000004 survives the trip
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct LogRow {
    /// Time, s.
    pub t_s: f64,
    /// Forward speed reference v*, m/s.
    pub speed_reference_m_s: f64,
    /// Yaw-rate reference ψ̇*, rad/s (left positive); 0 if the column is absent.
    #[serde(default)]
    pub yaw_rate_reference_rad_s: f64,
    /// Measured supply voltage, V; 0 (the column absent) means not measured.
    #[serde(default)]
    pub supply_voltage_v: f64,
    /// Left voltage the controller commanded, V.
    pub left_voltage_v: f64,
    /// Right voltage the controller commanded, V.
    pub right_voltage_v: f64,
    /// Left measured current, A.
    pub left_current_a: f64,
    /// Right measured current, A.
    pub right_current_a: f64,
    /// Left motor speed as the controller saw it, rad/s (from the counts if the log has no
    /// speed columns, see [`LogReader::with_encoder`]).
    #[serde(default)]
    pub left_speed_rad_s: f64,
    /// Right motor speed as the controller saw it, rad/s.
    #[serde(default)]
    pub right_speed_rad_s: f64,
    /// Left encoder count, if logged.
    #[serde(default)]
    pub left_encoder_count: Option<i64>,
    /// Right encoder count, if logged.
    #[serde(default)]
    pub right_encoder_count: Option<i64>,
    /// Whether a torque-difference calibration runs in this period.
    #[serde(default)]
    pub calibrating: bool,
}

impl LogRow {
    /// The supply voltage as a drive reads it: `None` where the log has 0 (not measured).
    ///
    /// ```
    /// use terrain_observer::sim::log::LogRow;
    /// let row = LogRow { supply_voltage_v: 11.5, ..Default::default() };
    /// assert_eq!(row.supply_voltage(), Some(11.5));
    /// assert_eq!(LogRow::default().supply_voltage(), None);
    /// ```
    pub fn supply_voltage(&self) -> Option<f64> {
        (self.supply_voltage_v != 0.0).then_some(self.supply_voltage_v)
    }

    /// The speed columns, which [`LogReader::with_encoder`] can do without.
    pub const SPEEDS: [&'static str; 2] = ["left_speed_rad_s", "right_speed_rad_s"];

    /// The encoder count columns.
    pub const COUNTS: [&'static str; 2] = ["left_encoder_count", "right_encoder_count"];

    /// The columns a log must have.
    pub const REQUIRED: [&'static str; 8] = [
        "t_s",
        "speed_reference_m_s",
        "left_voltage_v",
        "right_voltage_v",
        "left_current_a",
        "right_current_a",
        "left_speed_rad_s",
        "right_speed_rad_s",
    ];

    /// The float columns with their values, in the header's order.
    fn floats(&self) -> [(&'static str, f64); 10] {
        [
            ("t_s", self.t_s),
            ("speed_reference_m_s", self.speed_reference_m_s),
            ("yaw_rate_reference_rad_s", self.yaw_rate_reference_rad_s),
            ("supply_voltage_v", self.supply_voltage_v),
            ("left_voltage_v", self.left_voltage_v),
            ("right_voltage_v", self.right_voltage_v),
            ("left_current_a", self.left_current_a),
            ("right_current_a", self.right_current_a),
            ("left_speed_rad_s", self.left_speed_rad_s),
            ("right_speed_rad_s", self.right_speed_rad_s),
        ]
    }
}

/// What is wrong with a log, at [`LogError::line`] and [`LogError::column`].
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub enum LogErrorKind {
    /// The header lacks a required column (the column named).
    MissingColumn,
    /// A line has another number of fields than the header.
    FieldCount {
        /// Fields in the header.
        expected: u64,
        /// Fields on the line.
        found: u64,
    },
    /// The field does not parse as its column's type; the text is given (cut to 40
    /// characters).
    Unparsable(String),
    /// The value is NaN or infinite.
    NonFinite,
    /// The time does not increase.
    NonMonotonicTime {
        /// The previous line's time, s.
        previous: f64,
        /// This line's time, s.
        time: f64,
    },
    /// The last line does not end with a line break: the file was cut short.
    Truncated,
    /// The field is empty where a value is needed (an encoder count when the speed comes
    /// from the counts).
    Empty,
    /// Reading failed (the message of the I/O error).
    Io(String),
    /// The drive controller refused the row (in a replay).
    Refused(Error),
}

/// A log refused at a line (1 is the header) and, where one is to blame, a column.
///
/// ```
/// use terrain_observer::sim::{LogErrorKind, LogReader};
/// let log = "t_s,speed_reference_m_s,left_voltage_v,right_voltage_v,left_current_a,right_current_a,left_speed_rad_s,right_speed_rad_s\n\
///            0.001,0.1,1,1,0.2,0.2,3,3\n\
///            0.002,0.1,1,1,NaN,0.2,3,3\n";
/// let e = LogReader::new(log.as_bytes())?.collect::<Result<Vec<_>, _>>().unwrap_err();
/// assert_eq!((e.line, e.column.as_deref()), (3, Some("left_current_a")));
/// assert_eq!(e.kind, LogErrorKind::NonFinite);
/// assert_eq!(e.to_string(), "line 3, column `left_current_a`: the value is not finite");
/// # Ok::<(), terrain_observer::sim::LogError>(())
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct LogError {
    /// The line, counted from 1 (the header).
    pub line: u64,
    /// The column, by its header name, if one is to blame.
    pub column: Option<String>,
    /// What is wrong.
    pub kind: LogErrorKind,
}

impl LogError {
    fn at(line: u64, column: Option<&str>, kind: LogErrorKind) -> Self {
        Self {
            line,
            column: column.map(str::to_owned),
            kind,
        }
    }
}

impl fmt::Display for LogError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "line {}", self.line)?;
        if let Some(c) = &self.column {
            write!(f, ", column `{c}`")?;
        }
        f.write_str(": ")?;
        match &self.kind {
            LogErrorKind::MissingColumn => f.write_str("the header lacks this required column"),
            LogErrorKind::FieldCount { expected, found } => {
                write!(f, "{found} of the header's {expected} fields")
            }
            LogErrorKind::Unparsable(text) => write!(f, "cannot read {text:?}"),
            LogErrorKind::NonFinite => f.write_str("the value is not finite"),
            LogErrorKind::NonMonotonicTime { previous, time } => write!(
                f,
                "time {time} s does not increase (previous line {previous} s)"
            ),
            LogErrorKind::Truncated => {
                f.write_str("the last line ends without a line break (truncated file)")
            }
            LogErrorKind::Empty => f.write_str("the field is empty"),
            LogErrorKind::Io(msg) => write!(f, "read error: {msg}"),
            LogErrorKind::Refused(e) => write!(f, "the drive controller refused the row: {e}"),
        }
    }
}

impl std::error::Error for LogError {}

/// A reader that remembers the last byte it passed on (to tell a cut file) and where the
/// line feeds are that csv has not consumed yet (to tell the line a record ended on: csv's
/// own position is where its parse began, before any blank lines it skipped).
#[derive(Debug)]
struct Tracked<R> {
    inner: R,
    last: Option<u8>,
    /// bytes passed on so far
    offset: u64,
    /// offsets of the line feeds passed on, from the end of the last record on (at most a
    /// read-ahead buffer's worth)
    line_feeds: VecDeque<u64>,
}

impl<R: Read> Read for Tracked<R> {
    fn read(&mut self, buf: &mut [u8]) -> io::Result<usize> {
        let n = self.inner.read(buf)?;
        let got = buf.get(..n).unwrap_or_default();
        if let Some(&b) = got.last() {
            self.last = Some(b);
        }
        for (k, _) in got.iter().enumerate().filter(|(_, b)| **b == b'\n') {
            self.line_feeds.push_back(self.offset + k as u64);
        }
        self.offset += n as u64;
        Ok(n)
    }
}

/// The line on which csv's last record (or the failed attempt at one) ended: its position
/// after the record, less the line feed that ended the record if one did.
fn record_line<R: Read>(csv: &mut csv::Reader<Tracked<R>>) -> u64 {
    let (end, line) = (csv.position().byte(), csv.position().line());
    let feeds = &mut csv.get_mut().line_feeds;
    while feeds.front().is_some_and(|&o| o + 1 < end) {
        feeds.pop_front();
    }
    if end > 0 && feeds.front() == Some(&(end - 1)) {
        line.saturating_sub(1).max(1)
    } else {
        line
    }
}

/// Reads a drive log from any [`Read`], one checked [`LogRow`] at a time.
///
/// Each row is checked before it is yielded: every field parses and is finite, the time
/// increases strictly, and the line has as many fields as the header. A row is held back
/// until the next line (or a proper end of file) is seen, so that a cut last line is refused
/// ([`LogErrorKind::Truncated`]) rather than yielded. After an error the reader yields
/// nothing more.
///
/// ```
/// use terrain_observer::sim::{LogErrorKind, LogReader};
/// let header = "t_s,speed_reference_m_s,left_voltage_v,right_voltage_v,left_current_a,right_current_a,left_speed_rad_s,right_speed_rad_s\n";
/// let cut = format!("{header}0.001,0.1,1,1,0.2,0.2,3,3\n0.002,0.1,1,1,0.2,0.2,3,3.1");
/// let mut rows = LogReader::new(cut.as_bytes())?;
/// assert_eq!(rows.next().unwrap()?.t_s, 0.001);
/// let e = rows.next().unwrap().unwrap_err();
/// assert_eq!((e.line, e.kind), (3, LogErrorKind::Truncated));
/// assert!(rows.next().is_none());
/// # Ok::<(), terrain_observer::sim::LogError>(())
/// ```
#[derive(Debug)]
pub struct LogReader<R> {
    csv: csv::Reader<Tracked<R>>,
    /// speeds from the counts: 2π/(CPR·Ts) and the previous row's counts
    from_counts: Option<(f64, Option<[i64; 2]>)>,
    headers: csv::StringRecord,
    record: csv::StringRecord,
    /// the last good row and its line, not yet yielded
    pending: Option<(LogRow, u64)>,
    /// an error to yield after the pending row
    failed: Option<LogError>,
    done: bool,
    /// the line of the row last yielded
    line: u64,
}

impl<R: Read> LogReader<R> {
    /// Reads the header and checks that it has every required column.
    ///
    /// # Errors
    /// [`LogErrorKind::MissingColumn`] at the header's line (1, after any blank lines)
    /// naming the first missing column (an empty input lacks them all); [`LogErrorKind::Unparsable`] or [`LogErrorKind::Io`] if the
    /// header cannot be read.
    pub fn new(reader: R) -> Result<Self, LogError> {
        Self::open(reader, None)
    }

    /// A reader for a log whose speeds may come from its encoder counts: with the speed
    /// columns it reads them as [`new`](Self::new) does; without them it needs both count
    /// columns and turns each row's counts into the speeds the way the simulator's sensors do,
    ///
    /// ```text
    /// ω̂[k] = (count[k] − count[k−1]) · (2π/CPR) / Ts       (rad/s; the first row reads 0)
    /// ```
    ///
    /// with `counts_per_rev` counts per motor revolution (after quadrature decoding) and the
    /// control period `sample_time` (s), not the rows' time stamps (a log's jitter would
    /// otherwise show as speed).
    ///
    /// ```
    /// use terrain_observer::sim::LogReader;
    /// let log = "t_s,speed_reference_m_s,left_voltage_v,right_voltage_v,left_current_a,right_current_a,left_encoder_count,right_encoder_count\n\
    ///            0.000,0.1,1,1,0.2,0.2,100,200\n\
    ///            0.001,0.1,1,1,0.2,0.2,103,202\n";
    /// let mut rows = LogReader::with_encoder(log.as_bytes(), 16384, 1e-3)?;
    /// assert_eq!(rows.next().unwrap()?.left_speed_rad_s, 0.0);
    /// let second = rows.next().unwrap()?;
    /// // 3 counts in 1 ms at 16384 counts/rev
    /// let per_count_per_s = 2.0 * std::f64::consts::PI / 16384.0 / 1e-3;
    /// assert_eq!(second.left_speed_rad_s, 3.0 * per_count_per_s);
    /// assert_eq!(second.right_speed_rad_s, 2.0 * per_count_per_s);
    /// # Ok::<(), terrain_observer::sim::LogError>(())
    /// ```
    ///
    /// # Errors
    /// As [`new`](Self::new), but a log without speed columns must have both count columns
    /// ([`LogErrorKind::MissingColumn`] naming the speed column it lacks otherwise); a
    /// `counts_per_rev` of 0 or a `sample_time` that is not positive and finite is refused
    /// at line 1 as [`LogErrorKind::Refused`]. Each row's count must then be there
    /// ([`LogErrorKind::Empty`] names the column).
    pub fn with_encoder(
        reader: R,
        counts_per_rev: u32,
        sample_time: f64,
    ) -> Result<Self, LogError> {
        let refused = |e| LogError::at(1, None, LogErrorKind::Refused(e));
        if counts_per_rev == 0 {
            return Err(refused(Error::NonPositive {
                name: "counts_per_rev",
            }));
        }
        crate::error::positive(sample_time, "sample_time").map_err(refused)?;
        // the sensors' expression, so a simulated log's speeds come back bit for bit
        let per_count = 2.0 * core::f64::consts::PI / f64::from(counts_per_rev);
        Self::open(reader, Some(per_count / sample_time))
    }

    /// Reads the header and checks its columns: the speeds are required unless
    /// `per_count_per_s` (2π/(CPR·Ts)) is given and both count columns are there, in which
    /// case the speeds come from the counts.
    fn open(reader: R, per_count_per_s: Option<f64>) -> Result<Self, LogError> {
        let mut csv = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(Tracked {
                inner: reader,
                last: None,
                offset: 0,
                line_feeds: VecDeque::new(),
            });
        let headers = csv.headers().cloned();
        let line = record_line(&mut csv);
        let headers = headers.map_err(|e| csv_error(&e, line, None))?;
        let has = |name: &str| headers.iter().any(|h| h == name);
        let from_counts = per_count_per_s.filter(|_| {
            !LogRow::SPEEDS.iter().all(|n| has(n)) && LogRow::COUNTS.iter().all(|n| has(n))
        });
        if let Some(missing) = LogRow::REQUIRED
            .iter()
            .find(|name| !(has(name) || (from_counts.is_some() && LogRow::SPEEDS.contains(*name))))
        {
            return Err(LogError::at(
                line,
                Some(missing),
                LogErrorKind::MissingColumn,
            ));
        }
        Ok(Self {
            csv,
            from_counts: from_counts.map(|k| (k, None)),
            headers,
            record: csv::StringRecord::new(),
            pending: None,
            failed: None,
            done: false,
            line: 1,
        })
    }

    /// The line of the row last yielded (1 before the first).
    ///
    /// ```
    /// use terrain_observer::sim::LogReader;
    /// let log = "t_s,speed_reference_m_s,left_voltage_v,right_voltage_v,left_current_a,right_current_a,left_speed_rad_s,right_speed_rad_s\n\
    ///            \n\
    ///            0.001,0.1,1,1,0.2,0.2,3,3\n";
    /// let mut rows = LogReader::new(log.as_bytes())?;
    /// assert_eq!(rows.headers().count(), 8);
    /// rows.next().unwrap()?;
    /// assert_eq!(rows.line(), 3); // the empty line 2 is skipped
    /// # Ok::<(), terrain_observer::sim::LogError>(())
    /// ```
    pub fn line(&self) -> u64 {
        self.line
    }

    /// The header's column names.
    pub fn headers(&self) -> impl Iterator<Item = &str> {
        self.headers.iter()
    }

    /// Reads and checks the next line: `Ok(None)` at the end of the input.
    fn read_row(&mut self) -> Result<Option<(LogRow, u64)>, LogError> {
        let read = self.csv.read_record(&mut self.record);
        let line = record_line(&mut self.csv);
        if !read.map_err(|e| csv_error(&e, line, Some(&self.headers)))? {
            return Ok(None);
        }
        let row: LogRow = self.record.deserialize(Some(&self.headers)).map_err(|e| {
            let column = deserialize_column(&e, &self.headers);
            let text = match e.kind() {
                csv::ErrorKind::Deserialize { err, .. } => err
                    .field()
                    .and_then(|i| usize::try_from(i).ok())
                    .and_then(|i| self.record.get(i))
                    .unwrap_or_default()
                    .chars()
                    .take(40)
                    .collect(),
                _ => String::new(),
            };
            LogError::at(line, column, LogErrorKind::Unparsable(text))
        })?;
        if let Some((name, _)) = row.floats().iter().find(|(_, x)| !x.is_finite()) {
            return Err(LogError::at(line, Some(name), LogErrorKind::NonFinite));
        }
        let mut row = row;
        if let Some((per_count_per_s, previous)) = &mut self.from_counts {
            let now = match (row.left_encoder_count, row.right_encoder_count) {
                (Some(l), Some(r)) => [l, r],
                (None, _) => {
                    return Err(LogError::at(
                        line,
                        Some(LogRow::COUNTS[0]),
                        LogErrorKind::Empty,
                    ));
                }
                (_, None) => {
                    return Err(LogError::at(
                        line,
                        Some(LogRow::COUNTS[1]),
                        LogErrorKind::Empty,
                    ));
                }
            };
            let before = previous.unwrap_or(now);
            let speed = |k: usize| now[k].wrapping_sub(before[k]) as f64 * *per_count_per_s;
            row.left_speed_rad_s = speed(0);
            row.right_speed_rad_s = speed(1);
            *previous = Some(now);
        }
        Ok(Some((row, line)))
    }
}

impl<R: Read> Iterator for LogReader<R> {
    type Item = Result<LogRow, LogError>;

    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if let Some(e) = self.failed.take() {
                return Some(Err(e));
            }
            if self.done {
                return None;
            }
            match self.read_row() {
                Ok(Some((row, line))) => {
                    if let Some((previous, _)) = &self.pending {
                        // (both finite: non-finite times are refused above)
                        if row.t_s <= previous.t_s {
                            self.done = true;
                            self.failed = Some(LogError::at(
                                line,
                                Some("t_s"),
                                LogErrorKind::NonMonotonicTime {
                                    previous: previous.t_s,
                                    time: row.t_s,
                                },
                            ));
                            return self.pending.take().map(|p| Ok(self.yielded(p)));
                        }
                    }
                    if let Some(out) = self.pending.replace((row, line)) {
                        return Some(Ok(self.yielded(out)));
                    }
                }
                Ok(None) => {
                    self.done = true;
                    let last = self.csv.get_ref().last;
                    let (row, line) = self.pending.take()?;
                    if matches!(last, Some(b'\n' | b'\r')) {
                        return Some(Ok(self.yielded((row, line))));
                    }
                    // the cut fell in the last field (a line has every field, checked)
                    let column = self.headers.iter().next_back();
                    return Some(Err(LogError::at(line, column, LogErrorKind::Truncated)));
                }
                Err(e) => {
                    self.done = true;
                    self.failed = Some(e);
                    if let Some(p) = self.pending.take() {
                        return Some(Ok(self.yielded(p)));
                    }
                }
            }
        }
    }
}

impl<R> LogReader<R> {
    fn yielded(&mut self, (row, line): (LogRow, u64)) -> LogRow {
        self.line = line;
        row
    }
}

/// The header name of the field a deserialisation error points at.
fn deserialize_column<'h>(e: &csv::Error, headers: &'h csv::StringRecord) -> Option<&'h str> {
    match e.kind() {
        csv::ErrorKind::Deserialize { err, .. } => err
            .field()
            .and_then(|i| usize::try_from(i).ok())
            .and_then(|i| headers.get(i)),
        _ => None,
    }
}

/// A csv reading error as a [`LogError`].
fn csv_error(e: &csv::Error, line: u64, headers: Option<&csv::StringRecord>) -> LogError {
    match e.kind() {
        csv::ErrorKind::UnequalLengths {
            expected_len, len, ..
        } => {
            // a short line: the first column it lacks
            let column = headers.and_then(|h| {
                (len < expected_len)
                    .then(|| usize::try_from(*len).ok())
                    .flatten()
                    .and_then(|i| h.get(i))
            });
            LogError::at(
                line,
                column,
                LogErrorKind::FieldCount {
                    expected: *expected_len,
                    found: *len,
                },
            )
        }
        csv::ErrorKind::Utf8 { err, .. } => {
            let column = headers.and_then(|h| h.get(err.field()));
            LogError::at(
                line,
                column,
                LogErrorKind::Unparsable("(not UTF-8)".to_owned()),
            )
        }
        csv::ErrorKind::Io(io) => LogError::at(line, None, LogErrorKind::Io(io.to_string())),
        other => LogError::at(line, None, LogErrorKind::Unparsable(format!("{other:?}"))),
    }
}

/// Writes `rows` as CSV with a header from the field names of `S` (floats at full, round-trip
/// precision). For [`LogRow`]s, [`TraceRow`](super::TraceRow)s and
/// [`ReplayRow`](super::ReplayRow)s.
///
/// ```
/// use terrain_observer::sim::{LogRow, write_csv};
/// let mut out = Vec::new();
/// write_csv(&mut out, &[LogRow { t_s: 0.5, ..LogRow::default() }])?;
/// let text = String::from_utf8(out)?;
/// assert!(text.starts_with("t_s,speed_reference_m_s,"));
/// assert!(text.lines().nth(1).unwrap().starts_with("0.5,0.0,"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// The writer's I/O error, or a row that does not serialise as one CSV record.
pub fn write_csv<'a, W: Write, S: Serialize + 'a>(
    writer: W,
    rows: impl IntoIterator<Item = &'a S>,
) -> io::Result<()> {
    let mut w = csv::Writer::from_writer(writer);
    for r in rows {
        w.serialize(r).map_err(io::Error::from)?;
    }
    w.flush()
}

/// Writes a drive log ([`write_csv`] of [`LogRow`]s).
///
/// ```
/// use terrain_observer::sim::{LogRow, write_log};
/// let mut out = Vec::new();
/// write_log(&mut out, &[LogRow { t_s: 0.25, left_encoder_count: Some(-3), ..LogRow::default() }])?;
/// let text = String::from_utf8(out)?;
/// assert_eq!(text.lines().count(), 2);
/// assert!(text.ends_with("0.25,0.0,0.0,0.0,0.0,0.0,0.0,0.0,0.0,0.0,-3,,false\n"));
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
///
/// # Errors
/// The writer's I/O error.
pub fn write_log<W: Write>(writer: W, rows: &[LogRow]) -> io::Result<()> {
    write_csv(writer, rows)
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEADER: &str = "t_s,speed_reference_m_s,left_voltage_v,right_voltage_v,left_current_a,right_current_a,left_speed_rad_s,right_speed_rad_s\n";

    fn read(text: &str) -> Result<Vec<LogRow>, LogError> {
        LogReader::new(text.as_bytes())?.collect()
    }

    #[test]
    fn a_minimal_log_reads_with_the_optional_columns_at_their_defaults() {
        let rows = read(&format!("{HEADER}0.001, 0.1,1,2,0.2,0.3,3,4\n")).unwrap();
        assert_eq!(
            rows,
            [LogRow {
                t_s: 0.001,
                speed_reference_m_s: 0.1,
                left_voltage_v: 1.0,
                right_voltage_v: 2.0,
                left_current_a: 0.2,
                right_current_a: 0.3,
                left_speed_rad_s: 3.0,
                right_speed_rad_s: 4.0,
                ..LogRow::default()
            }]
        );
    }

    #[test]
    fn a_missing_column_is_named_at_line_1() {
        let e = LogReader::new("t_s,speed_reference_m_s\n0,0\n".as_bytes()).unwrap_err();
        assert_eq!(e.line, 1);
        assert_eq!(e.column.as_deref(), Some("left_voltage_v"));
        assert_eq!(e.kind, LogErrorKind::MissingColumn);
        let e = LogReader::new(&b""[..]).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (1, Some("t_s")));
    }

    #[test]
    fn an_unparsable_field_names_its_line_and_column() {
        let e = read(&format!(
            "{HEADER}0.001,0.1,1,1,0.2,0.2,3,3\n0.002,0.1,1,x1,0.2,0.2,3,3\n"
        ))
        .unwrap_err();
        assert_eq!(e.line, 3);
        assert_eq!(e.column.as_deref(), Some("right_voltage_v"));
        assert_eq!(e.kind, LogErrorKind::Unparsable("x1".into()));
    }

    #[test]
    fn infinite_values_are_refused_by_column() {
        let e = read(&format!("{HEADER}0.001,0.1,1,1,0.2,0.2,3,-inf\n")).unwrap_err();
        assert_eq!(
            (e.line, e.column.as_deref()),
            (2, Some("right_speed_rad_s"))
        );
        assert_eq!(e.kind, LogErrorKind::NonFinite);
    }

    #[test]
    fn time_that_stands_still_or_runs_back_is_refused() {
        for t in ["0.002", "0.001"] {
            let text = format!(
                "{HEADER}0.001,0.1,1,1,0.2,0.2,3,3\n0.002,0.1,1,1,0.2,0.2,3,3\n{t},0.1,1,1,0.2,0.2,3,3\n"
            );
            let mut rows = LogReader::new(text.as_bytes()).unwrap();
            assert!(rows.next().unwrap().is_ok());
            assert!(rows.next().unwrap().is_ok());
            let e = rows.next().unwrap().unwrap_err();
            assert_eq!((e.line, e.column.as_deref()), (4, Some("t_s")));
            assert!(
                matches!(e.kind, LogErrorKind::NonMonotonicTime { previous, .. } if previous == 0.002)
            );
            assert!(rows.next().is_none());
        }
    }

    #[test]
    fn a_short_line_names_the_first_missing_column() {
        let e = read(&format!("{HEADER}0.001,0.1,1,1,0.2,0.2\n")).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (2, Some("left_speed_rad_s")));
        assert_eq!(
            e.kind,
            LogErrorKind::FieldCount {
                expected: 8,
                found: 6
            }
        );
    }

    #[test]
    fn a_last_line_without_a_line_break_is_taken_for_a_cut_file() {
        let e = read(&format!("{HEADER}0.001,0.1,1,1,0.2,0.2,3,3")).unwrap_err();
        assert_eq!(e.line, 2);
        assert_eq!(e.column.as_deref(), Some("right_speed_rad_s"));
        assert_eq!(e.kind, LogErrorKind::Truncated);
        // CRLF line ends are whole lines
        assert_eq!(
            read(&format!("{HEADER}0.001,0.1,1,1,0.2,0.2,3,3\r\n"))
                .unwrap()
                .len(),
            1
        );
    }

    #[test]
    fn lines_are_counted_through_blank_lines_and_crlf_line_ends() {
        let good = "0.001,0.1,1,1,0.2,0.2,3,3";
        let bad = "0.002,0.1,1,1,0.2,0.2,NaN,3";
        let e = read(&format!("\n{HEADER}\n{good}\n\n\n{bad}\n")).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (7, Some("left_speed_rad_s")));
        let crlf = HEADER.replace('\n', "\r\n");
        let e = read(&format!("{crlf}{good}\r\n\r\n{bad}\r\n")).unwrap_err();
        assert_eq!(e.line, 4);
        let e = read(&format!("{crlf}{good}\r\n0.002,0.1\r\n")).unwrap_err();
        assert_eq!((e.line, e.column.as_deref()), (3, Some("left_voltage_v")));
        let e = LogReader::new(format!("\n\nt_s\n{good}\n").as_bytes()).unwrap_err();
        assert_eq!((e.line, e.kind), (3, LogErrorKind::MissingColumn));
    }

    #[test]
    fn extra_columns_are_ignored_and_counts_may_be_empty() {
        let text = "note,t_s,speed_reference_m_s,left_voltage_v,right_voltage_v,left_current_a,right_current_a,left_speed_rad_s,right_speed_rad_s,left_encoder_count,right_encoder_count,calibrating\n\
                    a,0.001,0.1,1,1,0.2,0.2,3,3,17,,true\n";
        let rows = read(text).unwrap();
        assert_eq!(rows[0].left_encoder_count, Some(17));
        assert_eq!(rows[0].right_encoder_count, None);
        assert!(rows[0].calibrating);
    }
}
