//! One recording, from file to [`Diagnosis`]: the step `diagnose` and `batch` share. It
//! streams, so memory does not grow with the file.

use std::fs::File;
use std::io::{self, BufReader, Read};
use std::path::Path;
use std::sync::mpsc;
use std::time::Instant;

use anyhow::{Context, Result};

use angle_diag::angle::AngleCalibration;
use angle_diag::diagnose::{DiagnoseConfig, Diagnosis};
use angle_diag::ingest::{CsvDialect, CsvReader, IngestConfig, RawChunk};
use angle_diag::stream::{StreamConfig, StreamDiagnoser};
use angle_diag::IngestError;

use crate::progress::{self, Progress, Unit};

/// Everything needed to diagnose one file.
#[derive(Debug, Clone)]
pub struct RunSettings {
    /// Columns and time base.
    pub ingest: IngestConfig,
    /// Angle calibration (validated).
    pub calibration: AngleCalibration,
    /// The pipeline's settings.
    pub config: DiagnoseConfig,
}

/// What `--verbose` reports of a run.
#[derive(Debug, Clone)]
pub struct Timings {
    /// Bytes read (0 for standard input, whose size is unknown before).
    pub bytes: u64,
    /// Reading, parsing and the pipeline, which overlap in the stream, seconds.
    pub total_s: f64,
    /// The delimiter and decimal separator the file was read with.
    pub dialect: CsvDialect,
    /// The units row under the header that was skipped, if any.
    pub units: Option<Vec<String>>,
}

/// Opens a file for reading, or standard input for `-`.
pub fn open_input(path: &Path) -> Result<Box<dyn Read + Send>> {
    if path.as_os_str() == "-" {
        return Ok(Box::new(BufReader::with_capacity(1 << 20, io::stdin())));
    }
    let f = File::open(path).map_err(|e| angle_diag::IngestError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    Ok(Box::new(BufReader::with_capacity(1 << 20, f)))
}

/// Rows the parser thread hands over at a time.
const CHUNK_ROWS: usize = 1 << 16;

/// Chunks the parser may run ahead of the stages.
const CHANNEL_CHUNKS: usize = 4;

/// Reads, calibrates and diagnoses one recording (`-` is standard input) in bounded memory:
/// one thread parses chunks of rows, the caller's thread runs the stages
/// ([`StreamDiagnoser`]), so parsing and filtering overlap on two cores.
pub fn diagnose_file(
    path: &Path,
    s: &RunSettings,
    progress: Progress,
) -> Result<(Diagnosis, Timings)> {
    let started = Instant::now();
    let bytes = if path.as_os_str() == "-" {
        0
    } else {
        std::fs::metadata(path).map(|m| m.len()).unwrap_or(0)
    };
    let name = path.display().to_string();
    let bar = if bytes > 0 {
        progress::bar(progress, bytes, Unit::Bytes, format!("diagnosing {name}"))
    } else {
        progress::spinner(progress, format!("diagnosing {name}"))
    };
    let input: Box<dyn Read + Send> = Box::new(bar.wrap_read(open_input(path)?));
    let read = stream_file(path, input, s);
    bar.finish_and_clear();
    let (d, dialect, units) = read?;
    let timings = Timings {
        bytes,
        total_s: started.elapsed().as_secs_f64(),
        dialect,
        units,
    };
    Ok((d, timings))
}

/// The diagnosis, and how the file was read: its dialect and units row.
type StreamRead = (Diagnosis, CsvDialect, Option<Vec<String>>);

fn stream_file(path: &Path, input: Box<dyn Read + Send>, s: &RunSettings) -> Result<StreamRead> {
    let mut reader = CsvReader::new(input, path, &s.ingest)?;
    let (dialect, units) = (reader.dialect(), reader.units().map(<[String]>::to_vec));
    let stream = StreamConfig::default();
    let (cfg, calibration) = (&s.config, &s.calibration);
    // The parser runs at most CHANNEL_CHUNKS chunks ahead, so memory stays bounded; the
    // stages hand each chunk back once used, and the parser refills it, so that its buffers
    // are allocated once rather than once per chunk (fresh pages cost faults and copies).
    let (tx, rx) = mpsc::sync_channel::<Result<(RawChunk, f64), IngestError>>(CHANNEL_CHUNKS);
    let (back_tx, back_rx) = mpsc::channel::<RawChunk>();
    let d = std::thread::scope(|scope| -> Result<Diagnosis> {
        scope.spawn(move || loop {
            let mut chunk = back_rx.try_recv().unwrap_or_default();
            chunk.clear();
            match reader.read_chunk(CHUNK_ROWS, &mut chunk) {
                Ok(0) => break,
                Ok(_) => {
                    if tx.send(Ok((chunk, reader.sample_rate_hz()))).is_err() {
                        break;
                    }
                }
                Err(e) => {
                    let _ = tx.send(Err(e));
                    break;
                }
            }
        });
        let mut diag: Option<StreamDiagnoser> = None;
        let mut prefix = RawChunk::default();
        let mut rate = f64::NAN;
        let mut angle = Vec::new();
        let mut push = |d: &mut StreamDiagnoser, accel: &[f64], raw: &[f64]| -> Result<()> {
            calibration.apply_into(raw, &mut angle)?;
            d.push(accel, &angle)
                .with_context(|| path.display().to_string())
        };
        let new = |rate: f64| {
            StreamDiagnoser::new(rate, cfg, &stream).with_context(|| path.display().to_string())
        };
        for msg in rx.iter() {
            let (chunk, fs) = msg?;
            rate = fs;
            match diag.as_mut() {
                Some(d) => push(d, &chunk.accel, &chunk.angle_raw)?,
                None => {
                    // The sample rate is estimated over the first rows (exact when the file
                    // is shorter than the selection prefix).
                    prefix.accel.extend_from_slice(&chunk.accel);
                    prefix.angle_raw.extend_from_slice(&chunk.angle_raw);
                    if prefix.len() >= stream.selection_samples {
                        let mut d = new(rate)?;
                        push_prefix(&mut d, std::mem::take(&mut prefix), &mut push)?;
                        diag = Some(d);
                    }
                }
            }
            // The parser may have finished: then the chunk is simply dropped.
            let _ = back_tx.send(chunk);
        }
        let d = match diag {
            Some(d) => d,
            None => {
                let mut d = new(rate)?;
                push_prefix(&mut d, prefix, &mut push)?;
                d
            }
        };
        d.finish().with_context(|| path.display().to_string())
    })?;
    Ok((d, dialect, units))
}

/// Calibrates a chunk's angles and pushes the chunk: (diagnoser, acceleration, raw angle).
type PushFn<'a> = dyn FnMut(&mut StreamDiagnoser, &[f64], &[f64]) -> Result<()> + 'a;

/// Pushes the selection prefix in chunks, and drops it before its last chunk, which starts
/// the band search: the search's buffers then do not come on top of a second copy of the
/// prefix (and of its calibrated angle).
fn push_prefix(d: &mut StreamDiagnoser, prefix: RawChunk, push: &mut PushFn<'_>) -> Result<()> {
    let n = prefix.len();
    let last = n.saturating_sub(1) / CHUNK_ROWS * CHUNK_ROWS;
    for start in (0..last).step_by(CHUNK_ROWS) {
        let end = start + CHUNK_ROWS;
        push(d, &prefix.accel[start..end], &prefix.angle_raw[start..end])?;
    }
    let tail_accel = prefix.accel[last..].to_vec();
    let tail_raw = prefix.angle_raw[last..].to_vec();
    drop(prefix);
    push(d, &tail_accel, &tail_raw)
}

/// Reads a whole text file (`what` names it in errors), or standard input for `-`.
pub fn read_text(path: &Path, what: &str) -> Result<String> {
    let mut text = String::new();
    if path.as_os_str() == "-" {
        io::stdin()
            .read_to_string(&mut text)
            .with_context(|| format!("standard input: cannot read the {what}"))?;
    } else {
        text = std::fs::read_to_string(path)
            .with_context(|| format!("{}: cannot read the {what}", path.display()))?;
    }
    Ok(text)
}
