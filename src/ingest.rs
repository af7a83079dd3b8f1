//! CSV ingest: a header row plus numeric columns, to raw acceleration, angle and time.
//!
//! The reader takes any [`std::io::Read`]; the caller (the CLI) opens the file and passes its
//! path only so that errors can name it. Columns are chosen by name or by 0-based index
//! ([`ColumnSpec`]); a name that exists in the header wins over its reading as an index.
//!
//! Conventions:
//! - Header names are compared after trimming spaces; a UTF-8 byte-order mark is ignored.
//! - The delimiter may be `,`, `;` or a tab, and a `;` or tab file may write decimal commas
//!   (`0,25`), as spreadsheets and loggers set up for most of Europe do. [`CsvDialect::sniff`]
//!   tells which from the header and the rows read with it, and a `;` or tab file is
//!   rewritten byte for byte, as it is read, into the comma-and-point form below (the comma
//!   file's fast path is untouched; lines and fields keep their numbers). In such a file a
//!   comma is a decimal separator; where the first rows showed decimal commas a `.` is refused
//!   (in `1.234,5` it separates thousands, ambiguously), and a bad cell is shown as written.
//! - A units row under the header (line 2: text in some cell and a number in none, as
//!   loggers write `s,m/s²,°`) is skipped, and kept in [`RawRecording::units`]; line numbers
//!   still count it. A row of `NaN` is data, and refused as such.
//! - Lines end at `\n` (a `\r` before it is dropped with the cell's white space; a lone `\r`
//!   is data). Rows are split on commas (a row with a double quote goes through the `csv`
//!   crate's quoting rules; quoted fields must not contain line breaks), and cells are parsed
//!   as numbers from bytes (no UTF-8 validation of data rows; invalid UTF-8 in a cell that is
//!   read is reported as a cell that is not a number); surrounding ASCII white space is
//!   allowed. NaN, inf and empty cells are errors, named by line and column. Cells of columns
//!   that are not used are not parsed at all.
//! - Time comes from a column in seconds, or from a given sample rate. With a time column, the
//!   sample rate is (n − 1) / (t_last − t_first), and every interval must lie within
//!   [`IngestConfig::interval_tolerance`] of the median of the first [`MEDIAN_INTERVALS`]
//!   intervals, so that a gap or irregular logging is reported with its line instead of
//!   silently distorting the angle mapping.
//! - [`CsvReader`] reads a file in chunks of rows in bounded memory (the streaming diagnosis
//!   uses it); [`read_csv`] drives it to the end and keeps everything.
//!
//! # The fast path, and why it is hand-written
//!
//! `diagnose` must turn CSV into verdicts at 500 MB/s on two cores, one of which filters, so
//! the parser gets one core. The `csv` crate's `ByteRecord` reader plus `fast-float2` runs at
//! about half the speed of this reader (`cargo bench --bench ingest`), so the reader splits
//! rows itself. It reads with large `read` calls into
//! one buffer (2 MiB, grown only for a longer line), hands the parser a run of whole lines
//! (the last one found with `memrchr`), and walks each row once, column by column: a used
//! column's number is parsed where it starts and the parse's end must be the delimiter; an
//! unused column's bytes are skipped unread. The common layout, two columns that are both
//! read and no time column, has a loop of its own for rows of two plain decimals
//! (`plain_pair`: 38 % more bytes a second than the general loop on the `diagnose`
//! throughput file); any other row goes to the general loop. There is no per-line
//! allocation, copy or UTF-8 check. Any row that is not plain (a quote, a blank or ragged line, a cell that is not a
//! finite number, a lone `\r`) falls back, that row only, to the slow path, which splits it
//! with `split`/the `csv` crate and parses trimmed cells with `fast_float2::parse`; it gives
//! the same values on every row the fast path accepts, and the errors with their lines and
//! columns. So the fast path need only be exact on what it accepts, and it is tested (unit
//! test and fuzz target) against an independent reference: the `csv` crate on every line plus
//! `str::parse::<f64>`.
//!
//! Numbers: plain decimals (`-?d+(.d+)?`, at most 19 digits, mantissa ≤ 2⁵³, at most 22
//! decimals, which is what loggers write) take Clinger's exact fast path, `m / 10ᵏ` with both
//! operands exact; everything else goes to `fast-float2`. The hand-written path measured 12 %
//! faster than `fast_float2::parse_partial` on the bench file (two columns of 5–6 decimals,
//! CPU time per parse; `fast-float2` also runs this fast path, behind its more general
//! grammar), and it is tested against `str::parse::<f64>` bit for bit on millions of strings.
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
use std::path::{Path, PathBuf};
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
    /// The delimiter and decimal separator the file was read with (see [`CsvDialect`]).
    pub dialect: CsvDialect,
    /// The units row under the header, if the file has one ([`CsvReader::units`]).
    pub units: Option<Vec<String>>,
}

/// How a CSV separates its cells and writes its decimals, as sniffed from the header and the
/// first rows (see [`CsvDialect::sniff`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CsvDialect {
    /// The cell delimiter: `,`, `;` or a tab.
    pub delimiter: u8,
    /// Decimals written with a comma (`0,25`), as spreadsheets and loggers set up for most
    /// of Europe write them; only with a `;` or tab delimiter.
    pub decimal_comma: bool,
}

impl Default for CsvDialect {
    fn default() -> Self {
        Self {
            delimiter: b',',
            decimal_comma: false,
        }
    }
}

/// Stands in for a `.` of the data of a decimal-comma file while it is read: no number
/// contains it, so such a cell is not a number (in `1.234,5` the point is a thousands
/// separator, which is ambiguous and refused), and [`bad_number`] shows it as the `.` it was.
const POINT_IN_DECIMAL_COMMA: u8 = 0x1f;

impl CsvDialect {
    /// The dialect of a file from its header line (without its line break) and the whole
    /// lines that follow it as far as they have been read (`rows`, empty for a file without
    /// data).
    ///
    /// The delimiter is the first of `;`, tab and `,` that splits the header into two or
    /// more fields and the first row into as many (outside double quotes); with no data row,
    /// or none that fits (a ragged first row, whose error then counts its fields against the
    /// header's), the first that splits the header. A comma file whose names hold no `;` or
    /// tab is thus read as before. A `;` or tab file writes decimal commas when any of
    /// `rows` holds a comma, quoted or not (its first rows may well be whole numbers).
    pub fn sniff(header: &[u8], rows: &[u8]) -> Self {
        fn fields(line: &[u8], d: u8) -> usize {
            let mut quoted = false;
            let mut n = 1;
            for &c in line {
                if c == b'"' {
                    quoted = !quoted;
                } else if c == d && !quoted {
                    n += 1;
                }
            }
            n
        }
        let first_row = (!rows.is_empty())
            .then(|| first_line(rows))
            .map(|r| r.strip_suffix(b"\r").unwrap_or(r));
        let order = [b';', b'\t', b','];
        let with_row = first_row.and_then(|row| {
            order
                .into_iter()
                .find(|&d| fields(header, d) >= 2 && fields(row, d) == fields(header, d))
        });
        let d = with_row
            .or_else(|| order.into_iter().find(|&d| fields(header, d) >= 2))
            .unwrap_or(b',');
        Self {
            delimiter: d,
            decimal_comma: d != b',' && rows.contains(&b','),
        }
    }

    /// In words, for reports: "comma-separated", "semicolon-separated, decimal commas", ….
    pub fn describe(&self) -> String {
        let d = match self.delimiter {
            b',' => "comma-separated",
            b';' => "semicolon-separated",
            b'\t' => "tab-separated",
            _ => "separated",
        };
        if self.decimal_comma {
            format!("{d}, decimal commas")
        } else {
            d.to_string()
        }
    }

    /// Whether reading needs [`Transcoder`] (anything but a comma file).
    fn transcodes(&self) -> bool {
        self.delimiter != b','
    }
}

/// Rewrites the data of a `;`- or tab-separated file in place into the comma-and-point form
/// the parser reads, byte for byte and in order (so lines and fields keep their numbers):
/// outside double quotes the delimiter becomes `,`; every `,` becomes `.` (in such a file a
/// comma can only be a decimal comma, even one the first rows did not show); and in a file
/// sniffed as decimal-comma every `.` becomes [`POINT_IN_DECIMAL_COMMA`].
/// Hand-written: it is a byte map with one bit of state, run only on such files, so the comma
/// file's fast path stays as it is.
/// Bytes without a double quote (outside quotes throughout) go through a table.
#[derive(Debug, Clone, Copy)]
struct Transcoder {
    dialect: CsvDialect,
    quoted: bool,
    /// The map outside quotes.
    table: [u8; 256],
}

impl Transcoder {
    fn new(dialect: CsvDialect) -> Self {
        let mut table = [0u8; 256];
        for (i, t) in table.iter_mut().enumerate() {
            *t = i as u8;
        }
        table[usize::from(b',')] = b'.';
        if dialect.decimal_comma {
            table[usize::from(b'.')] = POINT_IN_DECIMAL_COMMA;
        }
        table[usize::from(dialect.delimiter)] = b',';
        Self {
            dialect,
            quoted: false,
            table,
        }
    }

    fn apply(&mut self, bytes: &mut [u8]) {
        if !self.quoted && memchr::memchr(b'"', bytes).is_none() {
            for c in bytes {
                *c = self.table[usize::from(*c)];
            }
            return;
        }
        let d = self.dialect.delimiter;
        let dc = self.dialect.decimal_comma;
        for c in bytes {
            match *c {
                b'"' => self.quoted = !self.quoted,
                b',' => *c = b'.',
                b'.' if dc => *c = POINT_IN_DECIMAL_COMMA,
                x if x == d && !self.quoted => *c = b',',
                _ => {}
            }
        }
    }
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

/// Parses one cell as a finite number: the slow path's rule (surrounding ASCII white space
/// allowed), which the fast path ([`fast_row`]) agrees with on every cell it accepts.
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

/// Bits of [`Layout::feeds`]: the values a header column feeds (one column may feed several).
const ACCEL: u8 = 1;
const ANGLE: u8 = 2;
const TIME: u8 = 4;

/// The file's columns, fixed by the header.
#[derive(Debug)]
struct Layout {
    path: PathBuf,
    header: Vec<String>,
    /// Per header column, the values it feeds ([`ACCEL`], [`ANGLE`], [`TIME`] bits); 0 for a
    /// column that is skipped without parsing.
    feeds: Vec<u8>,
    dialect: CsvDialect,
    /// The units row under the header, if the file has one (see [`units_row`]).
    units: Option<Vec<String>>,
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
    input: Input<R>,
    /// 1-based number of the last line read.
    line: u64,
    record: csv::ByteRecord,
    layout: Layout,
    accel_col: usize,
    angle_col: usize,
    time_col: Option<usize>,
    fixed_rate_hz: Option<f64>,
    rows: u64,
    time: TimeCheck,
    done: bool,
}

impl<R: Read> std::fmt::Debug for CsvReader<R> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CsvReader")
            .field("path", &self.layout.path)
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
        let mut input = Input::new(reader);
        let mut record = csv::ByteRecord::new();
        let mut dialect = CsvDialect::default();
        let mut units = None;
        let got = match input.fill().map_err(|e| read_error(path, 1, e))? {
            Some(end) => {
                let header_line = first_line(&input.buf[input.start..end]).to_vec();
                input.start += header_line.len() + 1;
                // The rows read with the header, for the dialect (read on for one at least).
                let rows_end = input.fill().map_err(|e| read_error(path, 2, e))?;
                let rows = rows_end.map_or(&[][..], |end| &input.buf[input.start..end]);
                let header = header_line.strip_suffix(b"\r").unwrap_or(&header_line);
                dialect = CsvDialect::sniff(header, rows);
                if dialect.transcodes() {
                    input.transcode(dialect);
                }
                // A units row under the header, as loggers write one, is skipped.
                if let Some(end) = rows_end {
                    let line = first_line(&input.buf[input.start..end]);
                    let skip = line.len() + 1;
                    units = units_row(line, dialect);
                    if units.is_some() {
                        input.start += skip;
                    }
                }
                // The header may quote its names: the csv crate reads it, with the file's own
                // delimiter (its names are not transcoded: a `.` or `,` in a name stays).
                let mut rdr = line_reader(&header_line, dialect.delimiter);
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
        let mut feeds = vec![0u8; header.len()];
        feeds[accel_col] |= ACCEL;
        feeds[angle_col] |= ANGLE;
        if let Some(t) = time_col {
            feeds[t] |= TIME;
        }
        Ok(Self {
            input,
            line: if units.is_some() { 2 } else { 1 },
            record,
            layout: Layout {
                path: path.to_path_buf(),
                header,
                feeds,
                dialect,
                units,
            },
            accel_col,
            angle_col,
            time_col,
            fixed_rate_hz,
            rows: 0,
            time: TimeCheck {
                tolerance: cfg.interval_tolerance,
                first_t: 0.0,
                last_t: None,
                median_dt: None,
                early: Vec::new(),
            },
            done: false,
        })
    }

    /// The header names of the columns used: time (if any), acceleration, angle.
    pub fn columns(&self) -> [Option<String>; 3] {
        let name = |c: usize| Some(self.layout.header[c].clone());
        [
            self.time_col.and_then(name),
            name(self.accel_col),
            name(self.angle_col),
        ]
    }

    /// The delimiter and decimal separator the file is read with.
    pub fn dialect(&self) -> CsvDialect {
        self.layout.dialect
    }

    /// The cells of the units row under the header (line 2), if the file has one: a line
    /// with text in some cell and no number in any, as loggers write (`s,m/s²,°`). It is
    /// skipped, and line numbers still count it.
    pub fn units(&self) -> Option<&[String]> {
        self.layout.units.as_deref()
    }

    /// Data rows read so far.
    pub fn rows(&self) -> u64 {
        self.rows
    }

    /// The sample rate, Hz: the given one, or (rows − 1) / (last time − first time) over the
    /// rows read so far (final once [`CsvReader::read_chunk`] has returned 0).
    pub fn sample_rate_hz(&self) -> f64 {
        match (self.fixed_rate_hz, self.time.last_t) {
            (Some(fs), _) => fs,
            (None, Some(t)) if self.rows > 1 => (self.rows - 1) as f64 / (t - self.time.first_t),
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
        let with_time = self.time_col.is_some();
        // The common layout, two columns that are both read and no time column: its plain
        // rows go through a loop of their own ([`plain_pair`]), any other row through the
        // general one below.
        let pair = match *self.layout.feeds {
            [a, b] if !with_time && a | b == ACCEL | ANGLE && a != 0 && b != 0 => Some(a == ANGLE),
            _ => None,
        };
        let mut got = 0;
        while got < max_rows {
            let fill = self.input.fill();
            let Some(end) = fill.map_err(|e| read_error(&self.layout.path, self.line + 1, e))?
            else {
                self.done = true;
                break;
            };
            // Whole lines, each ending in a line break, so neither path can run past a line.
            let buf = &self.input.buf[..end];
            let mut pos = self.input.start;
            while got < max_rows && pos < end {
                if let Some(swap) = pair {
                    let before = got;
                    while got < max_rows {
                        let Some((n, [x, y])) = plain_pair(&buf[pos..]) else {
                            break;
                        };
                        pos += n;
                        let (accel, angle) = if swap { (y, x) } else { (x, y) };
                        out.accel.push(accel);
                        out.angle_raw.push(angle);
                        got += 1;
                    }
                    self.line += (got - before) as u64;
                    self.rows += (got - before) as u64;
                    if got == max_rows || pos == end {
                        break;
                    }
                }
                self.line += 1;
                let vals = match fast_row(buf, pos, &self.layout.feeds) {
                    Some((next, vals)) => {
                        pos = next;
                        vals
                    }
                    None => {
                        let stop = memchr::memchr(b'\n', &buf[pos..]).map_or(end, |i| pos + i);
                        let text = &buf[pos..stop];
                        pos = stop + 1;
                        match slow_row(text, self.line, &self.layout, &mut self.record)? {
                            Some(vals) => vals,
                            None => continue,
                        }
                    }
                };
                if with_time {
                    self.time.check(&self.layout.path, self.line, vals[2])?;
                    out.time_s.push(vals[2]);
                }
                out.accel.push(vals[0]);
                out.angle_raw.push(vals[1]);
                self.rows += 1;
                got += 1;
            }
            self.input.start = pos;
        }
        if self.done {
            if self.rows == 0 || (with_time && self.rows < 2) {
                return Err(IngestError::NoData {
                    path: self.layout.path.clone(),
                });
            }
            self.time.settle_median(&self.layout.path)?;
        }
        Ok(got)
    }
}

/// One row on the fast path: starting at `pos` in `buf` (whose last byte is a line break),
/// every column in order, parsing only those that feed a value and skipping the others'
/// bytes unread. Returns the start of the next line and the values (accel, angle, time).
///
/// `None` for any row that is not plain: a quote anywhere in a cell it looks at, white space
/// around a number, a cell that is not a finite number, a blank or ragged line, a lone
/// carriage return. The caller then reads that row on the slow path ([`slow_row`]), which
/// gives the same values or the error naming its line and column: so this path only needs to
/// be exact on what it accepts. It accepts a row only if the slow path would read the same
/// values from it: each parsed cell is exactly the bytes a number took (`fast_float2`'s
/// partial parse, which is its full parse cut where the number ends), followed by the
/// delimiter the slow path splits on.
#[inline]
fn fast_row(buf: &[u8], mut pos: usize, feeds: &[u8]) -> Option<(usize, [f64; 3])> {
    let mut vals = [0.0f64; 3];
    let last = feeds.len() - 1;
    for (c, &feed) in feeds.iter().enumerate() {
        if feed == 0 {
            // The slow path splits on commas unless the line holds a quote.
            loop {
                match *buf.get(pos)? {
                    b',' | b'\n' => break,
                    b'"' => return None,
                    _ => pos += 1,
                }
            }
        } else {
            // Spaces and tabs around a number, as the slow path trims them.
            while matches!(buf.get(pos), Some(b' ' | b'\t')) {
                pos += 1;
            }
            let (v, n) = parse_number(&buf[pos..])?;
            if !v.is_finite() {
                return None;
            }
            pos += n;
            while matches!(buf.get(pos), Some(b' ' | b'\t')) {
                pos += 1;
            }
            if feed & ACCEL != 0 {
                vals[0] = v;
            }
            if feed & ANGLE != 0 {
                vals[1] = v;
            }
            if feed & TIME != 0 {
                vals[2] = v;
            }
        }
        let d = *buf.get(pos)?;
        if c < last {
            if d != b',' {
                return None;
            }
            pos += 1;
        } else if d == b'\n' {
            pos += 1;
        } else if d == b'\r' && buf.get(pos + 1) == Some(&b'\n') {
            pos += 2;
        } else {
            return None;
        }
    }
    Some((pos, vals))
}

/// A row of two plain decimals ([`plain_decimal`]) split by a comma and ended by `\n` or
/// `\r\n`, at the start of `s`: the length of the row with its line break, and the two
/// values. `None` for any other row, which [`fast_row`]'s general loop then reads; on a row
/// this accepts, that loop gives the same values (it too takes a plain decimal followed by a
/// delimiter as [`plain_decimal`] reads it).
#[inline]
fn plain_pair(s: &[u8]) -> Option<(usize, [f64; 2])> {
    let (x, n) = plain_decimal(s)?;
    if s.get(n) != Some(&b',') {
        return None;
    }
    let (y, m) = plain_decimal(s.get(n + 1..)?)?;
    let e = n + 1 + m;
    let next = match s.get(e) {
        Some(b'\n') => e + 1,
        Some(b'\r') if s.get(e + 1) == Some(&b'\n') => e + 2,
        _ => return None,
    };
    Some((next, [x, y]))
}

/// Powers of ten that are exact in an `f64` (10²² < 2⁵³ · 2²², the largest such power).
const EXACT_POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The number at the start of `s` and the bytes it takes, as `fast_float2::parse_partial`
/// gives them, with a shorter path for the plain decimals loggers write.
///
/// Plain decimal: `-?d+(.d+)?` followed by a delimiter, with at most 19 digits, a mantissa
/// `m` (the digits without the point) of at most 2⁵³ and `k` ≤ 22 digits after the point.
/// Then `m` and 10ᵏ are both exact in an `f64`, so the one correctly rounded division
/// `m / 10ᵏ` is the correctly rounded value of the decimal (Clinger's fast path: W. D.
/// Clinger, "How to read floating point numbers accurately", PLDI 1990), bit for bit what
/// `str::parse::<f64>` and `fast_float2` give. Anything else (an exponent, a `+`, more
/// digits, `inf`) goes to `fast_float2`.
#[inline]
fn parse_number(s: &[u8]) -> Option<(f64, usize)> {
    if let Some((v, n)) = plain_decimal(s) {
        if matches!(s.get(n), Some(b',' | b'\n' | b'\r' | b' ' | b'\t')) {
            return Some((v, n));
        }
    }
    fast_float2::parse_partial::<f64, _>(s).ok()
}

/// The plain decimal at the start of `s` (see [`parse_number`]), or `None`.
///
/// A plain loop over the digits: an eight-bytes-at-a-time (SWAR) version measured 12 % slower
/// on logger-style cells (5–6 decimals), whose digit counts the branch predictor learns, and
/// a sixteen-byte one (the number's end found from a mask of non-digits) 35 % slower: its
/// next cell's start depends on the data, where the loop's is predicted, so the CPU cannot
/// run ahead. The sign is set without a branch (7 % faster on random signs).
#[inline]
fn plain_decimal(s: &[u8]) -> Option<(f64, usize)> {
    let negative = s.first() == Some(&b'-');
    let mut i = usize::from(negative);
    let mut m: u64 = 0;
    let int_start = i;
    while let Some(d) = s.get(i).map(|b| b.wrapping_sub(b'0')).filter(|&d| d < 10) {
        // Wraps only past 19 digits, which are refused below.
        m = m.wrapping_mul(10).wrapping_add(u64::from(d));
        i += 1;
    }
    let int_digits = i - int_start;
    if int_digits == 0 {
        return None;
    }
    let mut frac_digits = 0;
    if s.get(i) == Some(&b'.') {
        i += 1;
        let frac_start = i;
        while let Some(d) = s.get(i).map(|b| b.wrapping_sub(b'0')).filter(|&d| d < 10) {
            m = m.wrapping_mul(10).wrapping_add(u64::from(d));
            i += 1;
        }
        frac_digits = i - frac_start;
        if frac_digits == 0 {
            return None;
        }
    }
    if int_digits + frac_digits > 19 || m > 1 << 53 || frac_digits >= EXACT_POW10.len() {
        return None;
    }
    // The quotient is not negative, so the sign is one bit, set without a branch (the sign
    // of noise-like data is random, which a branch would mispredict half the time).
    let v = m as f64 / EXACT_POW10[frac_digits];
    Some((f64::from_bits(v.to_bits() | u64::from(negative) << 63), i))
}

/// One row on the slow path, `text` without its line break: `None` for a blank line, else
/// the values (accel, angle, time), or the error naming the line (and column). A row with a
/// double quote goes through the csv crate's quoting rules, any other is split on commas;
/// cells are trimmed of ASCII white space and parsed with [`parse_cell`].
fn slow_row(
    text: &[u8],
    line: u64,
    layout: &Layout,
    record: &mut csv::ByteRecord,
) -> Result<Option<[f64; 3]>, IngestError> {
    if text.trim_ascii().is_empty() {
        return Ok(None);
    }
    let mut vals = [0.0f64; 3];
    let mut found = 0;
    let mut bad: Option<usize> = None;
    let mut take = |i: usize, f: &[u8]| {
        let feed = layout.feeds.get(i).copied().unwrap_or(0);
        if feed == 0 {
            return;
        }
        match parse_cell(f) {
            Some(v) => {
                for (slot, bit) in [ACCEL, ANGLE, TIME].into_iter().enumerate() {
                    if feed & bit != 0 {
                        vals[slot] = v;
                    }
                }
            }
            None => {
                if bad.is_none() {
                    bad = Some(i);
                }
            }
        }
    };
    let quoted = text.contains(&b'"');
    if quoted {
        let mut rdr = line_reader(text, b',');
        rdr.read_byte_record(record)
            .map_err(|e| csv_error(&layout.path, &e))?;
        for (i, f) in record.iter().enumerate() {
            take(i, f);
            found += 1;
        }
    } else {
        for (i, f) in text.split(|&c| c == b',').enumerate() {
            take(i, f);
            found += 1;
        }
    }
    let ncols = layout.header.len();
    if found != ncols {
        return Err(IngestError::Ragged {
            path: layout.path.clone(),
            line,
            expected: ncols,
            found,
        });
    }
    if let Some(col) = bad {
        let cell = if quoted {
            record[col].to_vec()
        } else {
            text.split(|&c| c == b',').nth(col).unwrap_or(&[]).to_vec()
        };
        let cell = as_written(&cell, layout.dialect);
        return Err(bad_number(&layout.path, &layout.header, line, col, &cell));
    }
    Ok(Some(vals))
}

/// A transcoded cell of a decimal-comma file as the file has it (see [`Transcoder`]); any
/// other file's cell as it is.
fn as_written(cell: &[u8], dialect: CsvDialect) -> Vec<u8> {
    if !dialect.decimal_comma {
        return cell.to_vec();
    }
    cell.iter()
        .map(|&c| match c {
            b'.' => b',',
            POINT_IN_DECIMAL_COMMA => b'.',
            c => c,
        })
        .collect()
}

/// The cells of `line` (the first after the header, transcoded for `dialect`) if it is a
/// units row: some cell holds text and no cell is a number (by `str::parse`, which accepts
/// `NaN` and `inf`, so a row of those is data, and refused as such).
fn units_row(line: &[u8], dialect: CsvDialect) -> Option<Vec<String>> {
    let mut rdr = line_reader(line, b',');
    let mut record = csv::ByteRecord::new();
    rdr.read_byte_record(&mut record).ok()?;
    let mut text = false;
    for cell in record.iter() {
        let cell = cell.trim_ascii();
        if cell.is_empty() {
            continue;
        }
        if std::str::from_utf8(cell).is_ok_and(|t| t.parse::<f64>().is_ok()) {
            return None;
        }
        text = true;
    }
    text.then(|| {
        record
            .iter()
            .map(|cell| {
                String::from_utf8_lossy(&as_written(cell.trim_ascii(), dialect)).into_owned()
            })
            .collect()
    })
}

/// The first line of `bytes`, without its line break (all of `bytes` if it has none).
fn first_line(bytes: &[u8]) -> &[u8] {
    memchr::memchr(b'\n', bytes).map_or(bytes, |i| &bytes[..i])
}

/// The csv crate's reader of one line (header or quoted row), its record ending only at
/// `\n` as every other line does: a lone `\r` is data, not the end of the row (a `\r` before
/// the `\n` stays in the last cell, which trimming drops).
fn line_reader(text: &[u8], delimiter: u8) -> csv::Reader<&[u8]> {
    csv::ReaderBuilder::new()
        .has_headers(false)
        .delimiter(delimiter)
        .flexible(true)
        .terminator(csv::Terminator::Any(b'\n'))
        .from_reader(text)
}

/// The time checks of [`CsvReader`], row by row.
#[derive(Debug)]
struct TimeCheck {
    tolerance: f64,
    first_t: f64,
    last_t: Option<f64>,
    median_dt: Option<f64>,
    /// The first intervals, (line, time, interval), until their median is known.
    early: Vec<(u64, f64, f64)>,
}

impl TimeCheck {
    #[inline]
    fn check(&mut self, path: &Path, line: u64, t: f64) -> Result<(), IngestError> {
        let Some(prev) = self.last_t else {
            self.first_t = t;
            self.last_t = Some(t);
            return Ok(());
        };
        if t <= prev {
            return Err(IngestError::TimeNotIncreasing {
                path: path.to_path_buf(),
                line,
                time_s: t,
                previous_s: prev,
            });
        }
        self.last_t = Some(t);
        let dt = t - prev;
        match self.median_dt {
            Some(m) => self.check_interval(path, line, t, dt, m),
            None => {
                self.early.push((line, t, dt));
                if self.early.len() >= MEDIAN_INTERVALS {
                    self.settle_median(path)?;
                }
                Ok(())
            }
        }
    }

    /// Fixes the reference interval from the intervals held and checks them.
    fn settle_median(&mut self, path: &Path) -> Result<(), IngestError> {
        if self.median_dt.is_some() || self.early.is_empty() {
            return Ok(());
        }
        let mut dts: Vec<f64> = self.early.iter().map(|e| e.2).collect();
        let mid = dts.len() / 2;
        let m = *dts.select_nth_unstable_by(mid, |a, b| a.total_cmp(b)).1;
        self.median_dt = Some(m);
        for (line, t, dt) in std::mem::take(&mut self.early) {
            self.check_interval(path, line, t, dt, m)?;
        }
        Ok(())
    }

    #[inline]
    fn check_interval(
        &self,
        path: &Path,
        line: u64,
        t: f64,
        dt: f64,
        median: f64,
    ) -> Result<(), IngestError> {
        if (dt - median).abs() <= self.tolerance * median {
            return Ok(());
        }
        if dt > median {
            Err(IngestError::TimeGap {
                path: path.to_path_buf(),
                line,
                from_s: t - dt,
                to_s: t,
                missing: (dt / median).round() as u64 - 1,
                median_s: median,
            })
        } else {
            Err(IngestError::IrregularSampling {
                path: path.to_path_buf(),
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

/// Bytes of the input buffer at the start (it grows, up to [`MAX_LINE_BYTES`], only for a
/// longer line). Larger than the CLI's 1 MiB `BufReader`, so that reads bypass its copy.
const INPUT_BUFFER_BYTES: usize = 1 << 21;

/// The input in one large buffer, handed to the parser a run of whole lines at a time.
struct Input<R> {
    inner: R,
    buf: Vec<u8>,
    /// First byte not yet parsed.
    start: usize,
    /// End of the bytes read.
    end: usize,
    /// `buf[start..searched]` holds no line break (so a refill scans only the new bytes).
    searched: usize,
    eof: bool,
    /// Set for a file that is not plain comma-separated: applied to every byte after the
    /// header as it is read.
    transcoder: Option<Transcoder>,
}

impl<R: Read> Input<R> {
    fn new(inner: R) -> Self {
        Self {
            inner,
            buf: vec![0; INPUT_BUFFER_BYTES],
            start: 0,
            end: 0,
            searched: 0,
            eof: false,
            transcoder: None,
        }
    }

    /// From here on, reads `dialect`: the bytes after `start` already read are rewritten now,
    /// the rest as they come in.
    fn transcode(&mut self, dialect: CsvDialect) {
        let mut t = Transcoder::new(dialect);
        t.apply(&mut self.buf[self.start..self.end]);
        self.transcoder = Some(t);
    }

    /// The end (one past its line break) of the last whole line in `buf[start..]`, reading
    /// more when no whole line is left; `None` at the end of the input. A last line without a
    /// line break gets one, so that every line the parser sees ends with `\n`.
    fn fill(&mut self) -> std::io::Result<Option<usize>> {
        loop {
            let from = self.start.max(self.searched);
            if let Some(i) = memchr::memrchr(b'\n', &self.buf[from..self.end]) {
                return Ok(Some(from + i + 1));
            }
            self.searched = self.end;
            if self.eof {
                if self.start == self.end {
                    return Ok(None);
                }
                if self.end == self.buf.len() {
                    self.buf.push(b'\n');
                } else {
                    self.buf[self.end] = b'\n';
                }
                self.end += 1;
                return Ok(Some(self.end));
            }
            // Move the partial line to the front, grow if it fills the buffer, read more.
            self.buf.copy_within(self.start..self.end, 0);
            self.end -= self.start;
            self.searched = self.end;
            self.start = 0;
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
            if let Some(t) = &mut self.transcoder {
                t.apply(&mut self.buf[self.end..self.end + got]);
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
        dialect: rdr.dialect(),
        units: rdr.units().map(<[String]>::to_vec),
    })
}

#[cfg(test)]
mod reference;

#[cfg(test)]
mod tests {
    use super::reference::Dribble;
    use super::*;
    use crate::testutil::uniform_lcg;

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
    fn the_dialect_is_sniffed_from_the_header_and_the_first_rows() {
        let sniff = |h: &str, r: &str| CsvDialect::sniff(h.as_bytes(), r.as_bytes());
        let d = |delimiter: u8, decimal_comma: bool| CsvDialect {
            delimiter,
            decimal_comma,
        };
        assert_eq!(sniff("t,acc,ang", "0.1,2,3\n"), d(b',', false));
        assert_eq!(sniff("t;acc;ang", "0,1;2;3\n"), d(b';', true));
        assert_eq!(sniff("t;acc;ang", "0.1;2;3\r\n"), d(b';', false));
        assert_eq!(sniff("t\tacc\tang", "0.1\t2\t3"), d(b'\t', false));
        assert_eq!(sniff("t\tacc\tang", "0,1\t2\t3\n"), d(b'\t', true));
        // A first row of whole numbers: the rows after it show the decimal commas.
        assert_eq!(sniff("t;acc;ang", "0;0;0\n0,1;2,5;3\n"), d(b';', true));
        // A comma inside a name, quoted or not, does not make a comma file.
        assert_eq!(
            sniff("Zeit [s];Beschl., y;Winkel", "0,1;2,5;3\n"),
            d(b';', true)
        );
        assert_eq!(sniff("\"a;b\",acc,ang", "1,2,3\n"), d(b',', false));
        // Quoted decimal commas count.
        assert_eq!(sniff("t;acc", "\"0,1\";\"2\"\n"), d(b';', true));
        // A header alone decides by itself; one name alone stays a comma file.
        assert_eq!(sniff("t;acc;ang", ""), d(b';', false));
        assert_eq!(sniff("acc", "1\n"), CsvDialect::default());
        // A ragged first row: the header decides (the row then fails as ragged).
        assert_eq!(sniff("t;acc;ang", "1;2\n"), d(b';', false));
    }

    /// A comma file written in every other dialect reads back bit for bit, whatever the size
    /// of the reads (lines, quotes and cells straddle the refills), and a bad cell is shown as
    /// it is in the file.
    #[test]
    fn every_dialect_reads_as_the_comma_file_it_was_made_from() {
        let mut u = uniform_lcg(23);
        let mut csv = String::from("time_s,acc,\"ang, deg\"\n");
        for i in 0..3000 {
            let (a, g) = ((u() - 0.5) * 20.0, i as f64 * 0.0123);
            let t = i as f64 * 0.001;
            match (u() * 10.0) as usize {
                0 => csv += &format!("{t:.3}, {a:.5} ,{g:.6}\n"),
                1 => csv += &format!("{t:.3},{a:.3e},{g:.6}\r\n"),
                2 => csv += &format!("{t:.3},\"{a:.5}\",{g:.6}\n"),
                3 => csv += &format!("{t:.3},{},{g:.6}\n", a.round()),
                _ => csv += &format!("{t:.3},{a:.5},{g:.6}\n"),
            }
        }
        let cfg = IngestConfig {
            time: TimeBase::Column(ColumnSpec::Name("time_s".into())),
            accel: ColumnSpec::Name("acc".into()),
            angle: ColumnSpec::Name("ang, deg".into()),
            ..IngestConfig::default()
        };
        let want = read(&csv, &cfg).unwrap();
        assert_eq!(want.dialect, CsvDialect::default());
        // Header and rows converted alike: the quoted name keeps its comma.
        let convert = |delimiter: char, decimal_comma: bool| -> String {
            let (head, rows) = csv.split_once('\n').unwrap();
            let head = head.replace("acc,", &format!("acc{delimiter}"));
            let head = head.replacen(',', &delimiter.to_string(), 1);
            let rows: String = rows
                .chars()
                .map(|c| match c {
                    ',' => delimiter,
                    '.' if decimal_comma => ',',
                    c => c,
                })
                .collect();
            format!("{head}\n{rows}")
        };
        for (delimiter, decimal_comma) in [(';', true), (';', false), ('\t', false), ('\t', true)] {
            let text = convert(delimiter, decimal_comma);
            for step in [1, 3, 64, 4096, usize::MAX] {
                let rdr = Dribble {
                    data: text.as_bytes(),
                    step,
                };
                let got = read_csv(rdr, Path::new("rec.csv"), &cfg).unwrap();
                let tag = format!("{delimiter:?} {decimal_comma} step {step}");
                assert_eq!(
                    got.dialect,
                    CsvDialect {
                        delimiter: delimiter as u8,
                        decimal_comma
                    },
                    "{tag}"
                );
                for (x, y) in [
                    (&got.accel, &want.accel),
                    (&got.angle_raw, &want.angle_raw),
                    (&got.time_s, &want.time_s),
                ] {
                    assert!(
                        x.len() == y.len()
                            && x.iter().zip(y).all(|(a, b)| a.to_bits() == b.to_bits()),
                        "{tag}"
                    );
                }
            }
        }
        // A thousands separator is refused, and shown as written.
        let bad = "t;acc;ang\n0,000;1,5;2\n0,001;1.234,5;3\n";
        let cfg = IngestConfig {
            time: TimeBase::Column(ColumnSpec::Index(0)),
            accel: ColumnSpec::Index(1),
            ..IngestConfig::default()
        };
        let e = read(bad, &cfg).unwrap_err();
        assert!(
            matches!(e, IngestError::BadNumber { line: 3, ref value, .. } if value == "1.234,5"),
            "{e}"
        );
        // A row with a field too few is ragged, counted in the file's own fields.
        let e = read("t;acc;ang\n0,0;1,5;2\n0,1;1,5\n", &cfg).unwrap_err();
        assert!(
            matches!(
                e,
                IngestError::Ragged {
                    line: 3,
                    expected: 3,
                    found: 2,
                    ..
                }
            ),
            "{e}"
        );
        // Points and commas mixed: refused where the sniff saw the commas …
        let mixed = "t;acc;ang\n0;0;0\n0.1;1.5;2\n0,2;2,5;3\n";
        let e = read(mixed, &cfg).unwrap_err();
        assert!(matches!(e, IngestError::BadNumber { line: 3, .. }), "{e}");
        // … while a comma beyond what it saw (here one row, read a byte at a time) is still
        // a decimal comma.
        let rdr = Dribble {
            data: mixed.as_bytes(),
            step: 1,
        };
        let r = read_csv(rdr, Path::new("rec.csv"), &cfg).unwrap();
        assert_eq!(
            r.dialect,
            CsvDialect {
                delimiter: b';',
                decimal_comma: false
            }
        );
        assert_eq!(r.accel, vec![0.0, 1.5, 2.5]);
    }

    #[test]
    fn a_units_row_under_the_header_is_skipped_and_counted() {
        let cfg = cfg_time();
        let r = read("time_s,acc,ang\ns,m/s²,°\n0,1,2\n0.5,2,3\n", &cfg).unwrap();
        assert_eq!(
            r.units.as_deref(),
            Some(&["s", "m/s²", "°"].map(String::from)[..])
        );
        assert_eq!((r.accel, r.angle_raw), (vec![1.0, 2.0], vec![2.0, 3.0]));
        // Line numbers count it; a second text row is data, and refused.
        let e = read("time_s,acc,ang\ns,m/s²,°\n0,1,2\nx,y,z\n", &cfg).unwrap_err();
        assert!(matches!(e, IngestError::BadNumber { line: 4, .. }), "{e}");
        // Empty unit cells are allowed; a row of NaN or one number is data.
        let r = read("time_s,acc,ang\n\"[s]\",,deg\n0,1,2\n1,2,3\n", &cfg).unwrap();
        assert_eq!(r.units.as_deref().map(<[String]>::len), Some(3));
        for row in ["NaN,NaN,NaN", "s,1,°", ",,"] {
            let csv = format!("time_s,acc,ang\n{row}\n0,1,2\n");
            match read(&csv, &cfg) {
                Ok(r) => panic!("{row}: read {:?} with units {:?}", r.accel, r.units),
                Err(e) => assert!(
                    matches!(e, IngestError::BadNumber { line: 2, .. }),
                    "{row}: {e}"
                ),
            }
        }
        // In a decimal-comma file the units are shown as written.
        let csv = "time_s;acc;ang\ns;m/s²;Grad.\n0,0;1,5;2\n0,5;2,5;3\n";
        let r = read(csv, &cfg).unwrap();
        assert_eq!(r.units.unwrap()[2], "Grad.");
        assert_eq!(r.accel, vec![1.5, 2.5]);
        // A header and a units row only: no data.
        let e = read("time_s,acc,ang\ns,m/s²,°\n", &cfg).unwrap_err();
        assert!(matches!(e, IngestError::NoData { .. }), "{e}");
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

    /// A random decimal: a sign half the time, 1–25 integer digits and 0–25 decimals (few
    /// digits most often), digits uniform (so leading and trailing zeros occur).
    fn random_decimal(u: &mut impl FnMut() -> f64) -> String {
        let mut s = String::new();
        if u() < 0.5 {
            s.push('-');
        }
        let digit = |u: &mut dyn FnMut() -> f64| char::from(b'0' + (u() * 10.0) as u8);
        for _ in 0..1 + (u() * u() * 25.0) as usize {
            s.push(digit(u));
        }
        if u() < 0.8 {
            s.push('.');
            for _ in 0..1 + (u() * u() * 25.0) as usize {
                s.push(digit(u));
            }
        }
        s
    }

    /// `parse_number` on `s` followed by a delimiter must give `str::parse`'s value, bit for
    /// bit, and take all of `s`. Returns whether the plain-decimal path took it.
    fn assert_parses_as_std(s: &str) -> bool {
        let want: f64 = s.parse().unwrap();
        for delim in [",", "\n", "\r\n", " ,"] {
            let cell = format!("{s}{delim}");
            let got = parse_number(cell.as_bytes()).map(|(v, n)| (v.to_bits(), n));
            assert_eq!(got, Some((want.to_bits(), s.len())), "{s:?} then {delim:?}");
        }
        plain_decimal(s.as_bytes()).is_some()
    }

    fn plain_decimals_against_std(n: usize, seed: u64) {
        let edge = [
            "0",
            "-0",
            "0.0",
            "-0.0",
            "1",
            "0.1",
            "0.2",
            "0.3",
            "-0.17713",
            "359.999999",
            "9007199254740992",
            "9007199254740993",
            "900719925474099.3",
            "9007199254740991.5",
            "1234567890123456789",
            "12345678901234567890",
            "9999999999999999999",
            "0.0000000000000000000001",
            "0.00000000000000000000001",
            "1.7976931348623157",
            "4.9406564584124654",
            "2.2250738585072014",
            "00000000000000000001.5",
            "1.",
            ".5",
            "-.5",
            "+1.5",
            "1e5",
            "1.5E-300",
            "1e-400",
        ];
        for s in edge {
            assert_parses_as_std(s);
        }
        let mut u = uniform_lcg(seed);
        let plain = (0..n)
            .filter(|_| assert_parses_as_std(&random_decimal(&mut u)))
            .count();
        // Both paths must be exercised.
        assert!(
            plain > n / 4 && plain < n,
            "{plain} of {n} on the plain path"
        );
    }

    #[test]
    fn plain_decimals_parse_bit_for_bit_as_std() {
        plain_decimals_against_std(500_000, 5);
    }

    /// The same on 20 M strings (CI runs it with `--ignored`).
    #[test]
    #[ignore]
    fn plain_decimals_parse_bit_for_bit_as_std_long() {
        plain_decimals_against_std(20_000_000, 6);
    }

    /// One random cell: mostly plain numbers, then every kind of surprise a logger export
    /// holds (white space, exponents, quotes, junk, NaN and inf, invalid UTF-8, a comma or
    /// a lone carriage return inside).
    fn random_cell(u: &mut impl FnMut() -> f64) -> Vec<u8> {
        const ODD: [&[u8]; 34] = [
            b"",
            b" ",
            b"x",
            b"nan",
            b"NaN",
            b"inf",
            b"-inf",
            b"infinity",
            b"1e400",
            b"-1e-400",
            b"1.5e-3",
            b"2E+10",
            b"+1.5",
            b".5",
            b"5.",
            b"1.2.3",
            b"1e",
            b"-",
            b"+",
            b"0x1f",
            b"1,5",
            b"\xff\xfe",
            b"1\r5",
            b"\xef\xbc\x91",
            b"\x0c1",
            b"\x0b1",
            b"\"1.5\"",
            b"\" 2 \"",
            b"\"x\"",
            b"\"1,5\"",
            b"1\"5",
            b"\t-3\t",
            b"  7  ",
            b"1_000",
        ];
        let r = u();
        if r < 0.75 {
            random_decimal(u).into_bytes()
        } else if r < 0.85 {
            let pad = |u: &mut dyn FnMut() -> f64| if u() < 0.5 { " " } else { "\t" };
            format!("{}{}{}", pad(u), random_decimal(u), pad(u)).into_bytes()
        } else {
            ODD[(u() * ODD.len() as f64) as usize].to_vec()
        }
    }

    /// A random small CSV and a config to read it with: 1–4 columns, times that mostly
    /// increase regularly, rows with a field too few or too many, blank lines, CRLF, a BOM, a
    /// quoted header, a last line without its line break.
    fn random_csv(u: &mut impl FnMut() -> f64) -> (Vec<u8>, IngestConfig) {
        let ncols = 1 + (u() * 4.0) as usize;
        let names = ["time_s", "acc", "ang", "other"];
        let mut csv = Vec::new();
        if u() < 0.1 {
            csv.extend_from_slice(b"\xEF\xBB\xBF");
        }
        let quote_header = u() < 0.2;
        for (c, name) in names.iter().take(ncols).enumerate() {
            if c > 0 {
                csv.push(b',');
            }
            if quote_header {
                csv.extend_from_slice(format!("\"{name}\"").as_bytes());
            } else {
                csv.extend_from_slice(name.as_bytes());
            }
        }
        let crlf = u() < 0.2;
        let eol: &[u8] = if crlf { b"\r\n" } else { b"\n" };
        csv.extend_from_slice(eol);
        let with_time = ncols >= 3 && u() < 0.5;
        let clean = u() < 0.5;
        let rows = (u() * u() * 60.0) as usize;
        for i in 0..rows {
            if u() < 0.03 {
                csv.extend_from_slice(if u() < 0.5 { b"\n" } else { b" \r\n" });
                continue;
            }
            let mut fields = ncols;
            if !clean && u() < 0.03 {
                fields = if u() < 0.5 { ncols - 1 } else { ncols + 1 };
            }
            for c in 0..fields {
                if c > 0 {
                    csv.push(b',');
                }
                if with_time && c == 0 && (clean || u() < 0.95) {
                    csv.extend_from_slice(format!("{:.6}", i as f64 * 1e-3).as_bytes());
                } else if clean {
                    csv.extend_from_slice(random_decimal(u).as_bytes());
                } else {
                    csv.extend_from_slice(&random_cell(u));
                }
            }
            if i + 1 < rows || u() < 0.8 {
                csv.extend_from_slice(if u() < 0.02 { b"\r" } else { eol });
                if csv.ends_with(b"\r") && !csv.ends_with(b"\r\n") {
                    csv.push(b'\n');
                }
            }
        }
        let spec = |u: &mut dyn FnMut() -> f64, c: usize| {
            if u() < 0.5 {
                ColumnSpec::Name(names[c.min(3)].into())
            } else {
                ColumnSpec::Index(c)
            }
        };
        let cfg = IngestConfig {
            time: if with_time {
                TimeBase::Column(spec(u, 0))
            } else {
                TimeBase::SampleRate(1000.0)
            },
            // Either order of two columns (the two-column loop swaps them).
            accel: {
                let c = (ncols > 1 && u() < 0.7) as usize;
                spec(u, c)
            },
            angle: {
                let c = (u() * ncols as f64) as usize;
                spec(u, c)
            },
            interval_tolerance: 0.5,
        };
        (csv, cfg)
    }

    #[test]
    fn fast_path_agrees_with_the_reference_on_random_files() {
        let mut u = uniform_lcg(17);
        let mut accepted = 0;
        for _ in 0..20_000 {
            let (csv, cfg) = random_csv(&mut u);
            let step = if u() < 0.3 {
                usize::MAX
            } else {
                1 + (u() * 40.0) as usize
            };
            let rows = 1 + (u() * 50.0) as usize;
            reference::check(&csv, &cfg, step, rows).unwrap();
            accepted += usize::from(read_csv(&csv[..], Path::new("f.csv"), &cfg).is_ok());
        }
        // Both acceptance and rejection must be exercised.
        assert!((4_000..16_000).contains(&accepted), "{accepted} accepted");
    }

    /// The two-column loop stops at a chunk's last row and at a row it does not take, and
    /// resumes after it: chunks of any size give the rows of one whole read, in either column
    /// order, with odd rows (white space, an exponent, a CRLF, a quote) among plain ones.
    #[test]
    fn two_column_rows_read_the_same_in_chunks_of_any_size() {
        let mut u = uniform_lcg(11);
        for swap in [false, true] {
            let mut csv = String::from("acc,ang\n");
            for i in 0..20_000 {
                let (a, g) = ((u() - 0.5) * 20.0, i as f64 * 0.0123);
                match (u() * 40.0) as usize {
                    0 => csv += &format!(" {a:.5},{g:.6}\n"),
                    1 => csv += &format!("{a:.3e},{g:.6}\n"),
                    2 => csv += &format!("{a:.5},{g:.6}\r\n"),
                    3 => csv += &format!("\"{a:.5}\",{g:.6}\n"),
                    4 => csv += "\n",
                    _ => csv += &format!("{a:.5},{g:.6}\n"),
                }
            }
            let cfg = IngestConfig {
                time: TimeBase::SampleRate(100.0),
                accel: ColumnSpec::Index(usize::from(swap)),
                angle: ColumnSpec::Index(usize::from(!swap)),
                ..IngestConfig::default()
            };
            let whole = read(&csv, &cfg).unwrap();
            for max_rows in [1, 7, 1000, 1 << 16] {
                let mut rdr = CsvReader::new(csv.as_bytes(), Path::new("rec.csv"), &cfg).unwrap();
                let mut all = RawChunk::default();
                while rdr.read_chunk(max_rows, &mut all).unwrap() > 0 {}
                assert_eq!(all.accel, whole.accel, "{max_rows}");
                assert_eq!(all.angle_raw, whole.angle_raw, "{max_rows}");
            }
            // The lines of errors count the rows the loop took.
            let bad = csv.clone() + "1.5,x\n";
            let e = read(&bad, &cfg).unwrap_err();
            assert!(
                matches!(e, IngestError::BadNumber { line: 20_002, .. }),
                "{e}"
            );
        }
    }

    #[test]
    fn a_line_longer_than_the_buffer_is_read_whole() {
        let mut csv = b"acc,note,ang\n1.5,short,2\n-3,".to_vec();
        csv.resize(csv.len() + 3 * INPUT_BUFFER_BYTES / 2, b'z');
        csv.extend_from_slice(b",4.25\n5,x,6\n");
        let cfg = IngestConfig {
            time: TimeBase::SampleRate(10.0),
            accel: ColumnSpec::Index(0),
            angle: ColumnSpec::Index(2),
            ..IngestConfig::default()
        };
        for step in [usize::MAX, 1 << 16, 1000] {
            reference::check(&csv, &cfg, step, 2).unwrap();
        }
        let r = read_csv(&csv[..], Path::new("f.csv"), &cfg).unwrap();
        assert_eq!(r.accel, vec![1.5, -3.0, 5.0]);
        assert_eq!(r.angle_raw, vec![2.0, 4.25, 6.0]);
    }

    #[test]
    fn a_lone_carriage_return_is_data_in_quoted_and_plain_rows_alike() {
        let cfg = IngestConfig {
            time: TimeBase::SampleRate(10.0),
            accel: ColumnSpec::Index(0),
            angle: ColumnSpec::Index(1),
            ..IngestConfig::default()
        };
        // Beside a number it is trimmed as white space; inside one it spoils the number
        // (the csv crate used to end a quoted row there, leaving it one field short).
        for row in ["1\r,2\n", "\"1\"\r,2\n"] {
            let csv = format!("a,g\n{row}");
            let r = read_csv(csv.as_bytes(), Path::new("cr.csv"), &cfg).unwrap();
            assert_eq!((r.accel, r.angle_raw), (vec![1.0], vec![2.0]), "{row:?}");
        }
        for row in ["1\r5,2\n", "\"1\"\r5,2\n"] {
            let csv = format!("a,g\n{row}");
            let e = read_csv(csv.as_bytes(), Path::new("cr.csv"), &cfg).unwrap_err();
            assert!(
                matches!(e, IngestError::BadNumber { line: 2, ref column, .. } if column == "a"),
                "{row:?}: {e}"
            );
        }
    }
}
