//! One recording, from file to [`Diagnosis`]: the step `diagnose` and `batch` share.

use std::fs::File;
use std::io::{self, BufReader, Read};
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};

use angle_diag::angle::AngleCalibration;
use angle_diag::diagnose::{diagnose, DiagnoseConfig, Diagnosis};
use angle_diag::ingest::{read_csv, IngestConfig};
use angle_diag::Recording;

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

/// How long the two steps took, for `--verbose`.
#[derive(Debug, Clone, Copy)]
pub struct Timings {
    /// Bytes read (0 for standard input, whose size is unknown before).
    pub bytes: u64,
    /// Reading and parsing, seconds.
    pub read_s: f64,
    /// The pipeline, seconds.
    pub diagnose_s: f64,
}

/// Opens a file for reading, or standard input for `-`.
pub fn open_input(path: &Path) -> Result<Box<dyn Read + Send>> {
    if path.as_os_str() == "-" {
        return Ok(Box::new(io::stdin()));
    }
    let f = File::open(path).map_err(|e| angle_diag::IngestError::Io {
        path: path.to_path_buf(),
        source: e,
    })?;
    Ok(Box::new(BufReader::with_capacity(1 << 20, f)))
}

/// Reads, calibrates and diagnoses one recording (`-` is standard input).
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
        progress::bar(progress, bytes, Unit::Bytes, format!("reading {name}"))
    } else {
        progress::spinner(progress, format!("reading {name}"))
    };
    let raw = read_csv(bar.wrap_read(open_input(path)?), path, &s.ingest);
    bar.finish_and_clear();
    let raw = raw?;
    let read_s = started.elapsed().as_secs_f64();

    let shaft_angle_deg = s.calibration.apply(&raw.angle_raw)?;
    let rec = Recording {
        sample_rate_hz: raw.sample_rate_hz,
        time_s: raw.time_s,
        accel: raw.accel,
        shaft_angle_deg,
    };
    let spin = progress::spinner(
        progress,
        format!("diagnosing {name} ({} samples)", rec.len()),
    );
    let d = diagnose(&rec, &s.config).with_context(|| name.clone());
    spin.finish_and_clear();
    let timings = Timings {
        bytes,
        read_s,
        diagnose_s: started.elapsed().as_secs_f64() - read_s,
    };
    Ok((d?, timings))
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
