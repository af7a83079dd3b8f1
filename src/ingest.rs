//! CSV ingest: a header row plus numeric columns, to raw acceleration, angle and time.
//!
//! The reader takes any [`std::io::Read`]; the caller (the CLI) opens the file and passes its
//! path only so that errors can name it. Columns are chosen by name or by 0-based index
//! ([`ColumnSpec`]); a name that exists in the header wins over its reading as an index.
//!
//! Conventions:
//! - Header names are compared after trimming spaces; a UTF-8 byte-order mark is ignored.
//! - Rows are split on commas in one large buffer (a row with a double quote goes through the
//!   `csv` crate's quoting rules; quoted fields must not contain line breaks), and cells are
//!   parsed with `fast-float2` from bytes (no UTF-8 validation of data rows);
//!   surrounding spaces are allowed. NaN, inf and empty cells are errors, named by line and
//!   column.
//! - Time comes from a column in seconds, or from a given sample rate. With a time column, the
//!   sample rate is (n − 1) / (t_last − t_first), and every interval must lie within
//!   [`IngestConfig::interval_tolerance`] of the median of the first [`MEDIAN_INTERVALS`]
//!   intervals, so that a gap or irregular logging is reported with its line instead of
//!   silently distorting the angle mapping.
//! - [`CsvReader`] reads a file in chunks of rows in bounded memory (the streaming diagnosis
//!   uses it); [`read_csv`] drives it to the end and keeps everything.
//!
//! ```
//! use angle_diag::ingest::{read_csv, ColumnSpec, IngestConfig, TimeBase};
//! let csv = "t,acc,pot\n0.0,0.1,1.0\n0.001,0.2,1.1\n0.002,0.3,1.2\n";
//! let cfg = IngestConfig {
//!     time: TimeBase::Column(ColumnSpec::Name("t".into())),
//!     accel: ColumnSpec::Name("acc".into()),
//!     angle: ColumnSpec::Index(2),
//!     ..IngestConfig::default()
//! };
//! let raw = read_csv(csv.as_bytes(), "example.csv".as_ref(), &cfg).unwrap();
//! assert_eq!(raw.accel, vec![0.1, 0.2, 0.3]);
//! assert!((raw.sample_rate_hz - 1000.0).abs() < 1e-6);
//! ```

use std::io::Read;
use std::path::Path;
use std::str::FromStr;

use crate::error::IngestError;

/// A column chosen by header name or by 0-based index.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum ColumnSpec {
    /// The column whose trimmed header equals this name.
    Name(String),
    /// The column at this 0-based index.
    Index(usize),
}

impl FromStr for ColumnSpec {
    type Err = std::convert::Infallible;
    /// Digits read as an index, anything else as a name. (A header that literally holds the
    /// digits still matches by name first, see [`ColumnSpec::resolve`].)
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Ok(match s.trim().parse::<usize>() {
            Ok(i) => ColumnSpec::Index(i),
            Err(_) => ColumnSpec::Name(s.trim().to_string()),
        })
    }
}

impl std::fmt::Display for ColumnSpec {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ColumnSpec::Name(n) => write!(f, "'{n}'"),
            ColumnSpec::Index(i) => write!(f, "#{i}"),
        }
    }
}

impl ColumnSpec {
    /// Finds the column in a header. `role` names the channel in errors.
    pub fn resolve(
        &self,
        header: &[String],
        path: &Path,
        role: &'static str,
    ) -> Result<usize, IngestError> {
        match self {
            ColumnSpec::Name(name) => {
                header
                    .iter()
                    .position(|h| h == name)
                    .ok_or_else(|| IngestError::UnknownColumn {
                        path: path.to_path_buf(),
                        role,
                        name: name.clone(),
                        header: header.join(", "),
                    })
            }
            ColumnSpec::Index(i) => {
                let as_name = i.to_string();
                if let Some(p) = header.iter().position(|h| *h == as_name) {
                    return Ok(p);
                }
                if *i < header.len() {
                    Ok(*i)
                } else {
                    Err(IngestError::ColumnOutOfRange {
                        path: path.to_path_buf(),
                        role,
                        index: *i,
                        columns: header.len(),
                    })
                }
            }
        }
    }
}

/// Where sample times come from.
#[derive(Debug, Clone, PartialEq)]
pub enum TimeBase {
    /// A column of times in seconds.
    Column(ColumnSpec),
    /// A fixed sample rate in Hz; the first sample is at t = 0.
    SampleRate(f64),
    /// Neither was given: ingest fails with [`IngestError::NoTimeBase`] (never guesses).
    Missing,
}

/// What to read.
#[derive(Debug, Clone, PartialEq)]
pub struct IngestConfig {
    /// The time base. Default: [`TimeBase::Missing`].
    pub time: TimeBase,
    /// The acceleration column. Default: index 1.
    pub accel: ColumnSpec,
    /// The shaft-angle column. Default: index 2.
    pub angle: ColumnSpec,
    /// Largest allowed relative departure of one sampling interval from the median interval.
    /// Default 0.5: an interval outside 0.5–1.5 × the median is a gap or a glitch. Loose
    /// enough for time stamps printed with few decimals, tight enough to catch a lost sample.
    pub interval_tolerance: f64,
}

impl Default for IngestConfig {
    fn default() -> Self {
        Self {
            time: TimeBase::Missing,
            accel: ColumnSpec::Index(1),
            angle: ColumnSpec::Index(2),
            interval_tolerance: 0.5,
        }
    }
}

/// The columns as read, before angle calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct RawRecording {
    /// Sample times, seconds.
    pub time_s: Vec<f64>,
    /// Acceleration, as in the file.
    pub accel: Vec<f64>,
    /// Angle channel, as in the file (degrees, radians or volts).
    pub angle_raw: Vec<f64>,
    /// Sample rate, Hz.
    pub sample_rate_hz: f64,
    /// The header names of the columns used: time (if any), acceleration, angle.
    pub columns: [Option<String>; 3],
}

fn csv_error(path: &Path, e: &csv::Error) -> IngestError {
    let line = e.position().map(|p| p.line()).unwrap_or(0);
    let message = match e.kind() {
        csv::ErrorKind::Utf8 { .. } => {
            "the header is not valid UTF-8 text; is this a CSV file?".to_string()
        }
        csv::ErrorKind::Io(io) => format!("read error: {io}"),
        _ => e.to_string(),
    };
    IngestError::Csv {
        path: path.to_path_buf(),
        line,
        message,
    }
}

/// Parses one cell as a finite number.
#[inline]
fn parse_cell(cell: &[u8]) -> Option<f64> {
    let t = cell.trim_ascii();
    let v: f64 = fast_float2::parse(t).ok()?;
    v.is_finite().then_some(v)
}

/// Intervals whose median is the reference of the sampling check (see [`CsvReader`]).
pub const MEDIAN_INTERVALS: usize = 1024;

/// Rows of a CSV as read by [`CsvReader::read_chunk`], before angle calibration.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct RawChunk {
    /// Sample times, seconds; empty without a time column.
    pub time_s: Vec<f64>,
    /// Acceleration, as in the file.
    pub accel: Vec<f64>,
    /// Angle channel, as in the file.
    pub angle_raw: Vec<f64>,
}

impl RawChunk {
    /// Rows held.
    pub fn len(&self) -> usize {
        self.accel.len()
    }

    /// True when no row is held.
    pub fn is_empty(&self) -> bool {
        self.accel.is_empty()
    }

    /// Empties the chunk, keeping its buffers.
    pub fn clear(&mut self) {
        self.time_s.clear();
        self.accel.clear();
        self.angle_raw.clear();
    }
}

/// A CSV read in chunks of rows, in memory that does not grow with the file: the header is
/// read and the columns resolved at construction, then [`CsvReader::read_chunk`] hands out
/// rows. Every check of [`read_csv`] is made on the way, with the line that fails.
///
/// Time checks: every time must exceed the one before; every sampling interval must lie
/// within [`IngestConfig::interval_tolerance`] of the median of the first
/// [`MEDIAN_INTERVALS`] intervals (of all of them in a shorter file): a longer interval is a
/// gap ([`IngestError::TimeGap`], with its start, length and number of missing samples), a
/// shorter one irregular sampling ([`IngestError::IrregularSampling`]).
pub struct CsvReader<R: Read> {
    lines: LineReader<R>,
    /// 1-based number of the last line read.
    line: u64,
    record: csv::ByteRecord,
    path: std::path::PathBuf,
    header: Vec<String>,
    accel_col: usize,
    angle_col: usize,
    time_col: Option<usize>,
    fixed_rate_hz: Option<f64>,
    tolerance: f64,
    rows: u64,
    first_t: f64,
    last_t: Option<f64>,
    median_dt: Option<f64>,
    /// The first intervals, (line, time, interval), until their median is known.
    early: Vec<(u64, f64, f64)>,
    done: bool,
}

impl<R: Read> std::fmt::Debug for CsvReader<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CsvReader")
            .field("path", &self.path)
            .field("rows", &self.rows)
            .finish_non_exhaustive()
    }
}

impl<R: Read> CsvReader<R> {
    /// Reads the header and resolves the columns. `path` only names the file in errors.
    ///
    /// # Errors
    ///
    /// [`IngestError::Empty`], [`IngestError::Csv`] (a header that is not text),
    /// [`IngestError::UnknownColumn`], [`IngestError::ColumnOutOfRange`],
    /// [`IngestError::BadSampleRate`], [`IngestError::NoTimeBase`].
    pub fn new(reader: R, path: &Path, cfg: &IngestConfig) -> Result<Self, IngestError> {
        let mut lines = LineReader::new(reader);
        let mut record = csv::ByteRecord::new();
        let got = match lines.next_line().map_err(|e| read_error(path, 1, e))? {
            Some((a, b)) => {
                // The header may quote its names: the csv crate reads it.
                let mut rdr = csv::ReaderBuilder::new()
                    .has_headers(false)
                    .flexible(true)
                    .from_reader(&lines.buf[a..b]);
                rdr.read_byte_record(&mut record)
                    .map_err(|e| csv_error(path, &e))?
            }
            None => false,
        };
        if !got || (record.len() == 1 && record[0].trim_ascii().is_empty()) {
            return Err(IngestError::Empty {
                path: path.to_path_buf(),
            });
        }
        let mut header = Vec::with_capacity(record.len());
        for (i, f) in record.iter().enumerate() {
            let f = if i == 0 {
                f.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(f)
            } else {
                f
            };
            let text = std::str::from_utf8(f).ok().filter(|t| {
                !t.chars()
                    .any(|c| c.is_control() && c != '\t' && c != '\r' && c != '\n')
            });
            let Some(text) = text else {
                return Err(IngestError::Csv {
                    path: path.to_path_buf(),
                    line: 1,
                    message: format!(
                        "header field {} is not text (binary data or invalid UTF-8); expected a \
                         CSV file with a header row naming the columns",
                        i + 1
                    ),
                });
            };
            header.push(text.trim().to_string());
        }
        let accel_col = cfg.accel.resolve(&header, path, "acceleration")?;
        let angle_col = cfg.angle.resolve(&header, path, "shaft angle")?;
        let (time_col, fixed_rate_hz) = match &cfg.time {
            TimeBase::Column(c) => (Some(c.resolve(&header, path, "time")?), None),
            TimeBase::SampleRate(fs) => {
                if !(fs.is_finite() && *fs > 0.0) {
                    return Err(IngestError::BadSampleRate {
                        sample_rate_hz: *fs,
                    });
                }
                (None, Some(*fs))
            }
            TimeBase::Missing => {
                return Err(IngestError::NoTimeBase {
                    path: path.to_path_buf(),
                })
            }
        };
        Ok(Self {
            lines,
            line: 1,
            record,
            path: path.to_path_buf(),
            header,
            accel_col,
            angle_col,
            time_col,
            fixed_rate_hz,
            tolerance: cfg.interval_tolerance,
            rows: 0,
            first_t: 0.0,
            last_t: None,
            median_dt: None,
            early: Vec::new(),
            done: false,
        })
    }

    /// The header names of the columns used: time (if any), acceleration, angle.
    pub fn columns(&self) -> [Option<String>; 3] {
        let name = |c: usize| Some(self.header[c].clone());
        [
            self.time_col.and_then(name),
            name(self.accel_col),
            name(self.angle_col),
        ]
    }

    /// Data rows read so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The sample rate, Hz: the given one, or (rows − 1) / (last time − first time) over the
    /// rows read so far (final once [`CsvReader::read_chunk`] has returned 0).
    pub fn sample_rate_hz(&self) -> f64 {
        match (self.fixed_rate_hz, self.last_t) {
            (Some(fs), _) => fs,
            (None, Some(t)) if self.rows > 1 => (self.rows - 1) as f64 / (t - self.first_t),
            _ => f64::NAN,
        }
    }

    /// Appends up to `max_rows` rows to `out` and returns how many; 0 at the end of the file.
    ///
    /// # Errors
    ///
    /// [`IngestError::Csv`], [`IngestError::Ragged`], [`IngestError::BadNumber`] (NaN, inf,
    /// empty or non-numeric), [`IngestError::TimeNotIncreasing`], [`IngestError::TimeGap`],
    /// [`IngestError::IrregularSampling`], and at the end [`IngestError::NoData`].
    pub fn read_chunk(
        &mut self,
        max_rows: usize,
        out: &mut RawChunk,
    ) -> Result<usize, IngestError> {
        if self.done {
            return Ok(0);
        }
        let mut got = 0;
        while got < max_rows {
            let range = self
                .lines
                .next_line()
                .map_err(|e| read_error(&self.path, self.line + 1, e))?;
            let Some((start, end)) = range else {
                self.done = true;
                break;
            };
            self.line += 1;
            let line = self.line;
            let text = &self.lines.buf[start..end];
            if text.trim_ascii().is_empty() {
                continue;
            }
            let ncols = self.header.len();
            let cols = [
                self.accel_col,
                self.angle_col,
                self.time_col.unwrap_or(usize::MAX),
            ];
            let mut vals = [0.0f64; 3];
            let mut found = 0;
            let mut bad: Option<usize> = None;
            let mut take = |i: usize, f: &[u8], vals: &mut [f64; 3]| {
                for (slot, &c) in cols.iter().enumerate() {
                    if c == i {
                        match parse_cell(f) {
                            Some(v) => vals[slot] = v,
                            None => {
                                if bad.is_none() {
                                    bad = Some(i);
                                }
                            }
                        }
                    }
                }
            };
            if text.contains(&b'"') {
                // Quoted fields: the csv crate's rules.
                let mut rdr = csv::ReaderBuilder::new()
                    .has_headers(false)
                    .flexible(true)
                    .from_reader(text);
                rdr.read_byte_record(&mut self.record)
                    .map_err(|e| csv_error(&self.path, &e))?;
                for (i, f) in self.record.iter().enumerate() {
                    take(i, f, &mut vals);
                    found += 1;
                }
            } else {
                for (i, f) in text.split(|&c| c == b',').enumerate() {
                    take(i, f, &mut vals);
                    found += 1;
                }
            }
            if found != ncols {
                return Err(IngestError::Ragged {
                    path: self.path.clone(),
                    line,
                    expected: ncols,
                    found,
                });
            }
            if let Some(col) = bad {
                let cell = if text.contains(&b'"') {
                    self.record[col].to_vec()
                } else {
                    text.split(|&c| c == b',').nth(col).unwrap_or(&[]).to_vec()
                };
                return Err(bad_number(&self.path, &self.header, line, col, &cell));
            }
            let [a, g, t] = vals;
            if self.time_col.is_some() {
                self.check_time(line, t)?;
                out.time_s.push(t);
            }
            out.accel.push(a);
            out.angle_raw.push(g);
            self.rows += 1;
            got += 1;
        }
        if self.done {
            if self.rows == 0 || (self.time_col.is_some() && self.rows < 2) {
                return Err(IngestError::NoData {
                    path: self.path.clone(),
                });
            }
            self.settle_median()?;
        }
        Ok(got)
    }

    #[inline]
    fn check_time(&mut self, line: u64, t: f64) -> Result<(), IngestError> {
        let Some(prev) = self.last_t else {
            self.first_t = t;
            self.last_t = Some(t);
            return Ok(());
        };
        if t <= prev {
            return Err(IngestError::TimeNotIncreasing {
                path: self.path.clone(),
                line,
                time_s: t,
                previous_s: prev,
            });
        }
        self.last_t = Some(t);
        let dt = t - prev;
        match self.median_dt {
            Some(m) => self.check_interval(line, t, dt, m),
            None => {
                self.early.push((line, t, dt));
                if self.early.len() >= MEDIAN_INTERVALS {
                    self.settle_median()?;
                }
                Ok(())
            }
        }
    }

    /// Fixes the reference interval from the intervals held and checks them.
    fn settle_median(&mut self) -> Result<(), IngestError> {
        if self.median_dt.is_some() || self.early.is_empty() {
            return Ok(());
        }
        let mut dts: Vec<f64> = self.early.iter().map(|e| e.2).collect();
        let mid = dts.len() / 2;
        let m = *dts.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
        self.median_dt = Some(m);
        for (line, t, dt) in std::mem::take(&mut self.early) {
            self.check_interval(line, t, dt, m)?;
        }
        Ok(())
    }

    #[inline]
    fn check_interval(&self, line: u64, t: f64, dt: f64, median: f64) -> Result<(), IngestError> {
        if (dt - median).abs() <= self.tolerance * median {
            return Ok(());
        }
        if dt > median {
            Err(IngestError::TimeGap {
                path: self.path.clone(),
                line,
                from_s: t - dt,
                to_s: t,
                missing: (dt / median).round() as u64 - 1,
                median_s: median,
            })
        } else {
            Err(IngestError::IrregularSampling {
                path: self.path.clone(),
                line,
                time_s: t,
                interval_s: dt,
                median_s: median,
                tolerance_pct: self.tolerance * 100.0,
            })
        }
    }
}

/// The error for a cell that is not a finite number, with the cell's text (cut at 40
/// characters).
fn bad_number(path: &Path, header: &[String], line: u64, col: usize, cell: &[u8]) -> IngestError {
    let value = match std::str::from_utf8(cell) {
        Ok(text) if text.chars().count() > 40 => text.chars().take(40).collect::<String>() + "…",
        Ok(text) => text.to_string(),
        Err(_) => "bytes that are not text (binary data or invalid UTF-8)".into(),
    };
    IngestError::BadNumber {
        path: path.to_path_buf(),
        line,
        column: header[col].clone(),
        value,
    }
}

/// A read error: an over-long line is reported at its line, anything else as I/O.
fn read_error(path: &Path, line: u64, e: std::io::Error) -> IngestError {
    if e.kind() == std::io::ErrorKind::InvalidData {
        IngestError::Csv {
            path: path.to_path_buf(),
            line,
            message: e.to_string(),
        }
    } else {
        IngestError::Io {
            path: path.to_path_buf(),
            source: e,
        }
    }
}

/// Longest line accepted, bytes: a file without line breaks is not a CSV, and must not be read
/// into memory whole.
const MAX_LINE_BYTES: usize = 1 << 24;

/// Lines of a reader, from one large buffer: the fast path of [`CsvReader`] (no per-field
/// copies; one scan for the line end, one split on commas).
struct LineReader<R> {
    inner: R,
    buf: Vec<u8>,
    start: usize,
    end: usize,
    eof: bool,
}

impl<R: Read> LineReader<R> {
    fn new(inner: R) -> Self {
        Self {
            inner,
            buf: vec![0; 1 << 20],
            start: 0,
            end: 0,
            eof: false,
        }
    }

    /// The byte range in `buf` of the next line, without its line break; none at the end.
    fn next_line(&mut self) -> std::io::Result<Option<(usize, usize)>> {
        let mut searched = self.start;
        loop {
            if let Some(p) = self.buf[searched..self.end]
                .iter()
                .position(|&b| b == b'\n')
            {
                let a = self.start;
                let b = searched + p;
                self.start = b + 1;
                return Ok(Some((a, b)));
            }
            if self.eof {
                if self.start < self.end {
                    let a = self.start;
                    self.start = self.end;
                    return Ok(Some((a, self.end)));
                }
                return Ok(None);
            }
            // Move the partial line to the front, grow if it fills the buffer, read more.
            let partial = self.end - self.start;
            self.buf.copy_within(self.start..self.end, 0);
            self.start = 0;
            self.end = partial;
            searched = partial;
            if self.end == self.buf.len() {
                if self.buf.len() >= MAX_LINE_BYTES {
                    return Err(std::io::Error::new(
                        std::io::ErrorKind::InvalidData,
                        "a line longer than 16 MiB: this is not a CSV file with one row per line",
                    ));
                }
                self.buf.resize(self.buf.len() * 2, 0);
            }
            let got = loop {
                match self.inner.read(&mut self.buf[self.end..]) {
                    Ok(n) => break n,
                    Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
                    Err(e) => return Err(e),
                }
            };
            if got == 0 {
                self.eof = true;
            }
            self.end += got;
        }
    }
}

/// Reads a CSV with a header row into memory. See the module docs for the conventions and
/// [`CsvReader`] (which this drives to the end) for the checks.
pub fn read_csv<R: Read>(
    reader: R,
    path: &Path,
    cfg: &IngestConfig,
) -> Result<RawRecording, IngestError> {
    let mut rdr = CsvReader::new(reader, path, cfg)?;
    let mut all = RawChunk::default();
    while rdr.read_chunk(1 << 16, &mut all)? > 0 {}
    let sample_rate_hz = rdr.sample_rate_hz();
    if rdr.fixed_rate_hz.is_some() {
        all.time_s = (0..all.accel.len())
            .map(|i| i as f64 / sample_rate_hz)
            .collect();
    }
    Ok(RawRecording {
        time_s: all.time_s,
        accel: all.accel,
        angle_raw: all.angle_raw,
        sample_rate_hz,
        columns: rdr.columns(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg_time() -> IngestConfig {
        IngestConfig {
            time: TimeBase::Column(ColumnSpec::Name("time_s".into())),
            accel: ColumnSpec::Name("acc".into()),
            angle: ColumnSpec::Name("ang".into()),
            ..IngestConfig::default()
        }
    }

    fn read(s: &str, cfg: &IngestConfig) -> Result<RawRecording, IngestError> {
        read_csv(s.as_bytes(), Path::new("rec.csv"), cfg)
    }

    #[test]
    fn reads_by_name_and_index_in_any_order() {
        let s = "\u{feff}ang , time_s,acc\n10,0,1\n11,0.5,2\n12,1.0,3\n";
        let r = read(s, &cfg_time()).unwrap();
        assert_eq!(r.angle_raw, vec![10.0, 11.0, 12.0]);
        assert_eq!(r.accel, vec![1.0, 2.0, 3.0]);
        assert!((r.sample_rate_hz - 2.0).abs() < 1e-12);
        let cfg = IngestConfig {
            time: TimeBase::SampleRate(100.0),
            accel: ColumnSpec::Index(2),
            angle: ColumnSpec::Index(0),
            ..IngestConfig::default()
        };
        let r = read(s, &cfg).unwrap();
        assert_eq!(r.accel, vec![1.0, 2.0, 3.0]);
        assert!((r.time_s[2] - 0.02).abs() < 1e-15);
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = read("time_s,acc,ang\n0,1,2\n1,x,2\n", &cfg_time()).unwrap_err();
        let m = e.to_string();
        assert!(
            m.contains("rec.csv") && m.contains("line 3") && m.contains("'acc'"),
            "{m}"
        );
        let e = read("time_s,acc,ang\n0,1,2\n1,NaN,2\n", &cfg_time()).unwrap_err();
        assert!(matches!(e, IngestError::BadNumber { line: 3, .. }), "{e}");
        let e = read("time_s,acc,ang\n0,1,2\n1,2\n", &cfg_time()).unwrap_err();
        assert!(matches!(
            e,
            IngestError::Ragged {
                line: 3,
                expected: 3,
                found: 2,
                ..
            }
        ));
        let e = read("time_s,acc,ang\n0,1,2\n0,2,3\n", &cfg_time()).unwrap_err();
        assert!(matches!(e, IngestError::TimeNotIncreasing { line: 3, .. }));
        let e = read("time_s,acc,ang\n", &cfg_time()).unwrap_err();
        assert!(matches!(e, IngestError::NoData { .. }));
        let e = read("", &cfg_time()).unwrap_err();
        assert!(matches!(e, IngestError::Empty { .. }));
        let e = read("time_s,acc,angle\n0,1,2\n", &cfg_time()).unwrap_err();
        assert!(e.to_string().contains("time_s, acc, angle"), "{e}");
        let cfg = IngestConfig {
            angle: ColumnSpec::Index(7),
            ..cfg_time()
        };
        let e = read("time_s,acc,ang\n0,1,2\n", &cfg).unwrap_err();
        assert!(matches!(
            e,
            IngestError::ColumnOutOfRange {
                index: 7,
                columns: 3,
                ..
            }
        ));
        let cfg = IngestConfig {
            time: TimeBase::Missing,
            ..cfg_time()
        };
        let e = read("time_s,acc,ang\n0,1,2\n", &cfg).unwrap_err();
        assert!(matches!(e, IngestError::NoTimeBase { .. }));
    }

    #[test]
    fn gap_in_time_is_reported_with_its_line() {
        let mut s = String::from("time_s,acc,ang\n");
        for i in 0..100 {
            let t = if i < 50 { i as f64 } else { i as f64 + 5.0 } * 1e-3;
            s += &format!("{t},0,0\n");
        }
        let e = read(&s, &cfg_time()).unwrap_err();
        assert!(
            matches!(
                e,
                IngestError::TimeGap {
                    line: 52,
                    missing: 5,
                    ..
                }
            ),
            "{e}"
        );
    }

    #[test]
    fn rounded_time_stamps_are_accepted() {
        // 51.2 kHz printed with microsecond resolution: intervals of 19 or 20 µs.
        let mut s = String::from("time_s,acc,ang\n");
        for i in 0..1000 {
            s += &format!("{:.6},0,0\n", i as f64 / 51200.0);
        }
        let r = read(&s, &cfg_time()).unwrap();
        assert!(
            (r.sample_rate_hz - 51200.0).abs() < 60.0,
            "{}",
            r.sample_rate_hz
        );
    }

    #[test]
    fn binary_junk_is_an_error_not_a_panic() {
        let junk: Vec<u8> = (0..2000u32).map(|i| (i * 7919 % 251) as u8).collect();
        assert!(read_csv(&junk[..], Path::new("x.bin"), &cfg_time()).is_err());
    }

    #[test]
    fn quoted_cells_and_crlf_line_ends_read_as_plain_ones() {
        let s = "time_s,acc,ang\r\n\"0\",\"1.5\",2\r\n0.5,2,3\r\n1.0, 3 ,4\r\n\r\n";
        let r = read(s, &cfg_time()).unwrap();
        assert_eq!(r.accel, vec![1.5, 2.0, 3.0]);
        assert_eq!(r.angle_raw, vec![2.0, 3.0, 4.0]);
        let e = read("time_s,acc,ang\n0,1,2\n\"0.5\",\"x\",3\n", &cfg_time()).unwrap_err();
        assert!(
            matches!(e, IngestError::BadNumber { line: 3, ref value, .. } if value == "x"),
            "{e}"
        );
    }

    #[test]
    fn a_file_without_line_breaks_is_refused_in_bounded_memory() {
        let junk = vec![b'7'; MAX_LINE_BYTES + 10];
        let e = read_csv(&junk[..], Path::new("one.csv"), &cfg_time()).unwrap_err();
        assert!(
            e.to_string()
                .contains("one.csv: line 1: a line longer than 16 MiB"),
            "{e}"
        );
    }
}
