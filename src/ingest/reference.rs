//! A slow, obviously correct reading of the CSV conventions in the docs of the `ingest`
//! module: the reference that [`CsvReader`]'s fast path is tested against, by the unit tests
//! of `ingest` and by the `ingest_reference` fuzz target (which includes this file with
//! `#[path]`, so it uses only the crate's public API, imported by its parent module).
//!
//! Independent of the reader: the whole input in memory, lines from `split(b'\n')`, every
//! line (header and rows) split by the `csv` crate, each used cell checked as UTF-8, trimmed
//! and parsed with `str::parse::<f64>`; line 2 skipped when it is a units row (text in some
//! cell, a number in none). It makes no time checks (they are not parsing); where
//! the reader reports one, [`check`] only asks that the reference read that line.
//!
//! Where the two legitimately differ, [`check`] does not compare: a line longer than 16 MiB
//! (the reader refuses it, to bound memory; the reference reads it), and read errors of the
//! underlying reader (the reference reads from memory).

use std::io::Read;
use std::path::Path;

use super::{ColumnSpec, CsvReader, IngestConfig, IngestError, RawChunk, TimeBase};

/// One data row as the reference reads it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Row {
    /// 1-based line of the file.
    pub line: u64,
    /// Acceleration cell.
    pub accel: f64,
    /// Angle cell.
    pub angle: f64,
    /// Time cell; NaN without a time column.
    pub time: f64,
}

/// What is wrong with a row.
#[derive(Debug, Clone, PartialEq)]
pub enum RowFault {
    /// It has `found` fields, not one per header column.
    Ragged {
        /// Fields in the row.
        found: usize,
    },
    /// A used cell (the first, in column order) is not a finite number.
    NotANumber {
        /// The header name of its column.
        column: String,
    },
}

/// What the reference reads from a file.
#[derive(Debug, Clone, PartialEq)]
pub enum Reading {
    /// The header cannot be used: empty, not text, a column not found, or no usable time base.
    Header,
    /// The first bad data row.
    BadRow {
        /// Its 1-based line.
        line: u64,
        /// What is wrong.
        fault: RowFault,
    },
    /// Every data row, in order.
    Rows(Vec<Row>),
}

/// The fields of one line, by the `csv` crate (records end only at `\n`, of which the line
/// has none); `None` if it reads no record.
fn fields(line: &[u8]) -> Option<Vec<Vec<u8>>> {
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .flexible(true)
        .terminator(csv::Terminator::Any(b'\n'))
        .from_reader(line);
    let mut record = csv::ByteRecord::new();
    match rdr.read_byte_record(&mut record) {
        Ok(true) => Some(record.iter().map(<[u8]>::to_vec).collect()),
        _ => None,
    }
}

/// A cell as a finite number: UTF-8 text, trimmed of ASCII white space, by `str::parse`.
fn number(cell: &[u8]) -> Option<f64> {
    let text = std::str::from_utf8(cell).ok()?;
    let v: f64 = text
        .trim_matches(|c: char| c.is_ascii_whitespace())
        .parse()
        .ok()?;
    v.is_finite().then_some(v)
}

/// Reads `csv` by the documented conventions (see the module docs).
pub fn reference(csv: &[u8], cfg: &IngestConfig) -> Reading {
    let mut lines: Vec<&[u8]> = csv.split(|&b| b == b'\n').collect();
    // `split` yields an empty piece after a final line break: it is no line.
    if csv.ends_with(b"\n") {
        lines.pop();
    }
    let Some(head) = lines.first() else {
        return Reading::Header;
    };
    let Some(names) = fields(head) else {
        return Reading::Header;
    };
    if names.len() == 1 && names[0].trim_ascii().is_empty() {
        return Reading::Header;
    }
    let mut header = Vec::new();
    for (i, name) in names.iter().enumerate() {
        let name = match (i, name.strip_prefix(b"\xEF\xBB\xBF")) {
            (0, Some(rest)) => rest,
            _ => &name[..],
        };
        let Ok(text) = std::str::from_utf8(name) else {
            return Reading::Header;
        };
        if text
            .chars()
            .any(|c| c.is_control() && !matches!(c, '\t' | '\r' | '\n'))
        {
            return Reading::Header;
        }
        header.push(text.trim().to_string());
    }
    let path = Path::new("reference.csv");
    let find = |spec: &ColumnSpec| spec.resolve(&header, path, "column").ok();
    let (Some(accel), Some(angle)) = (find(&cfg.accel), find(&cfg.angle)) else {
        return Reading::Header;
    };
    let time = match &cfg.time {
        TimeBase::Column(spec) => match find(spec) {
            Some(c) => Some(c),
            None => return Reading::Header,
        },
        TimeBase::SampleRate(fs) if fs.is_finite() && *fs > 0.0 => None,
        _ => return Reading::Header,
    };
    // A units row (line 2): text in some cell, and no cell that is a number.
    let units = lines.get(1).and_then(|l| fields(l)).is_some_and(|cells| {
        let cells: Vec<&[u8]> = cells
            .iter()
            .map(|c| c.trim_ascii())
            .filter(|c| !c.is_empty())
            .collect();
        !cells.is_empty()
            && cells
                .iter()
                .all(|c| std::str::from_utf8(c).map_or(true, |t| t.parse::<f64>().is_err()))
    });
    let mut rows = Vec::new();
    for (k, text) in lines.iter().enumerate().skip(1 + usize::from(units)) {
        let line = k as u64 + 1;
        if text.trim_ascii().is_empty() {
            continue;
        }
        let cells = fields(text).unwrap_or_default();
        if cells.len() != header.len() {
            return Reading::BadRow {
                line,
                fault: RowFault::Ragged { found: cells.len() },
            };
        }
        let mut used: Vec<usize> = [Some(accel), Some(angle), time]
            .into_iter()
            .flatten()
            .collect();
        used.sort_unstable();
        for &c in &used {
            if number(&cells[c]).is_none() {
                return Reading::BadRow {
                    line,
                    fault: RowFault::NotANumber {
                        column: header[c].clone(),
                    },
                };
            }
        }
        let value = |c: usize| number(&cells[c]).unwrap_or(f64::NAN);
        rows.push(Row {
            line,
            accel: value(accel),
            angle: value(angle),
            time: time.map_or(f64::NAN, value),
        });
    }
    Reading::Rows(rows)
}

/// A reader that hands out at most `step` bytes per `read`, so that lines straddle the
/// reader's refills.
pub struct Dribble<'a> {
    /// What is left to read.
    pub data: &'a [u8],
    /// Largest read, bytes.
    pub step: usize,
}

impl Read for Dribble<'_> {
    fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
        let n = self.step.min(buf.len()).min(self.data.len());
        buf[..n].copy_from_slice(&self.data[..n]);
        self.data = &self.data[n..];
        Ok(n)
    }
}

/// Bit-exact equality.
fn same(a: &[f64], b: impl Iterator<Item = f64>) -> bool {
    let b: Vec<f64> = b.collect();
    a.len() == b.len() && a.iter().zip(&b).all(|(x, y)| x.to_bits() == y.to_bits())
}

/// Reads `csv` with [`CsvReader`] (reads of at most `step` bytes, chunks of `rows` rows) and
/// with [`reference`], and says where they disagree: values must be bit-identical, a bad row
/// must be reported at the same line with the same fault, a bad header by both. A time check
/// the reader fails (not parsing) must concern a line the reference read, or come before the
/// reference's first bad row.
pub fn check(csv: &[u8], cfg: &IngestConfig, step: usize, rows: usize) -> Result<(), String> {
    let ours = (|| {
        let mut rdr = CsvReader::new(Dribble { data: csv, step }, Path::new("f.csv"), cfg)?;
        let mut all = RawChunk::default();
        while rdr.read_chunk(rows, &mut all)? > 0 {}
        Ok::<_, IngestError>(all)
    })();
    let want = reference(csv, cfg);
    let with_time = matches!(cfg.time, TimeBase::Column(_));
    let ok = match (&ours, &want) {
        (Ok(got), Reading::Rows(w)) => {
            same(&got.accel, w.iter().map(|r| r.accel))
                && same(&got.angle_raw, w.iter().map(|r| r.angle))
                && (!with_time || same(&got.time_s, w.iter().map(|r| r.time)))
        }
        (Err(e), Reading::Header) => matches!(
            e,
            IngestError::Empty { .. }
                | IngestError::Csv { line: 1, .. }
                | IngestError::UnknownColumn { .. }
                | IngestError::ColumnOutOfRange { .. }
                | IngestError::BadSampleRate { .. }
                | IngestError::NoTimeBase { .. }
        ),
        (Err(IngestError::Ragged { line, found, .. }), Reading::BadRow { line: l, fault }) => {
            line == l && *fault == RowFault::Ragged { found: *found }
        }
        (
            Err(IngestError::BadNumber { line, column, .. }),
            Reading::BadRow {
                line: l,
                fault: RowFault::NotANumber { column: c },
            },
        ) => line == l && column == c,
        (Err(IngestError::NoData { .. }), Reading::Rows(w)) => {
            w.is_empty() || (with_time && w.len() < 2)
        }
        (
            Err(
                IngestError::TimeNotIncreasing { line, .. }
                | IngestError::TimeGap { line, .. }
                | IngestError::IrregularSampling { line, .. },
            ),
            want,
        ) if with_time => match want {
            Reading::Rows(w) => w.iter().any(|r| r.line == *line),
            Reading::BadRow { line: l, .. } => l > line,
            Reading::Header => false,
        },
        _ => false,
    };
    if ok {
        Ok(())
    } else {
        let ours = match ours {
            Ok(c) => format!(
                "rows: accel {:?}, angle {:?}, time {:?}",
                c.accel, c.angle_raw, c.time_s
            ),
            Err(e) => format!("error: {e}"),
        };
        Err(format!(
            "the reader and the reference disagree (step {step}, rows {rows})\n  reader:    \
             {ours}\n  reference: {want:?}\n  input: {:?}",
            String::from_utf8_lossy(csv)
        ))
    }
}
