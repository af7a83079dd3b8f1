//! `angle-diag batch`: many recordings, diagnosed in parallel, one JSON line and one summary
//! row each.
//!
//! A pool of `--jobs` worker threads (`std::thread::scope`) takes files from a shared counter;
//! the main thread receives the results and writes them in input order, so the output does not
//! depend on the number of jobs or on timing. A file that fails is reported on standard error
//! (one line naming it), gets a JSON line with its `error`, and never stops the others. Each
//! file's settings are resolved in layers (see [`crate::settings`]).
//!
//! Exit codes: 0 when every file was diagnosed (whatever the verdicts), 1 with
//! `--fail-on-fault` when every file was diagnosed and a fault was found in one, 3 when one or
//! more files could not be diagnosed (this wins over 1: the run is incomplete, and the faults
//! are in the outputs either way), 2 for bad arguments, a bad mapping file, no recordings
//! found, or outputs that cannot be written.

use std::collections::BTreeMap;
use std::io::{self, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::mpsc;
use std::time::Instant;

use anyhow::{anyhow, bail, Result};
use clap::Args;

use angle_diag::diagnose::Diagnosis;
use angle_diag::matching::Verdict;
use angle_diag::report;

use crate::args::RecordingArgs;
use crate::cliio::{self, AtomicFile};
use crate::progress::{self, Progress, Unit, Verbosity};
use crate::run::diagnose_file;
use crate::settings::{self, Mapping, Settings, Sources};

/// Exit code: one or more recordings could not be diagnosed.
pub const EXIT_SOME_FAILED: u8 = 3;

pub const EXAMPLES: &str = "\
Examples:
  # Every CSV in a folder, four at a time; JSON lines to stdout, a summary table to a file.
  angle-diag batch logs/ --bearing paper --time-col time_s --accel-col accel_y_m_s2 \\
      --angle-col shaft_angle_deg --jobs 4 --summary summary.csv
  # Files of several loggers: settings from a mapping file, overridden by sidecars.
  angle-diag batch 'plant/**/*.csv' --config loggers.toml --jsonl reports.jsonl \\
      --summary summary.csv --fail-on-fault

Settings of each recording, later layers winning key by key: the flags below, then the
[[recording]] entries of --config whose glob matches the file, then the sidecar rec.csv.toml
or rec.toml beside rec.csv. The README (\"Recording settings\") documents the keys.

Exit codes: 0 all recordings diagnosed; 1 with --fail-on-fault, all diagnosed and a fault
found; 3 one or more recordings failed (each is reported on stderr and skipped); 2 bad
arguments, bad --config, no recordings found, or an output that cannot be written.";

#[derive(Args, Debug)]
pub struct BatchArgs {
    /// Recordings: files, folders (their *.csv files) or glob patterns (quote them, e.g.
    /// 'plant/**/*.csv').
    #[arg(required = true, value_name = "DIR|GLOB|FILE")]
    inputs: Vec<String>,
    #[command(flatten)]
    recording: RecordingArgs,
    /// Write the JSON lines (one per recording) to PATH instead of standard output.
    #[arg(long, value_name = "PATH")]
    jsonl: Option<PathBuf>,
    /// Write a summary CSV (one row per recording) to PATH.
    #[arg(long, value_name = "PATH")]
    summary: Option<PathBuf>,
    /// Worker threads [default: the number of cores].
    #[arg(long, short = 'j', value_name = "N")]
    jobs: Option<usize>,
    /// Exit with code 1 when a fault is found in any recording (and none failed).
    #[arg(long)]
    fail_on_fault: bool,
}

/// True when `s` looks like a glob pattern rather than a path.
fn is_pattern(s: &str) -> bool {
    s.contains(['*', '?', '['])
}

fn is_csv(p: &Path) -> bool {
    p.is_file()
        && p.extension()
            .is_some_and(|e| e.to_string_lossy().eq_ignore_ascii_case("csv"))
}

/// Expands the inputs into files, in order, without repeats. A name that is neither a
/// folder, a pattern nor an existing file is kept, so that it is reported as a bad file.
fn expand(inputs: &[String], verbosity: Verbosity) -> Result<Vec<PathBuf>> {
    let mut files = Vec::new();
    for input in inputs {
        let p = Path::new(input);
        let found: Vec<PathBuf> = if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .map_err(|e| anyhow!("{input}: cannot list the folder: {e}"))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|p| is_csv(p))
                .collect();
            v.sort();
            v
        } else if !p.exists() && is_pattern(input) {
            let paths =
                glob::glob(input).map_err(|e| anyhow!("{input}: not a valid glob pattern: {e}"))?;
            let mut v: Vec<PathBuf> = paths
                .filter_map(|r| r.ok())
                .filter(|p| p.is_file())
                .collect();
            v.sort();
            v
        } else {
            vec![p.to_path_buf()]
        };
        if found.is_empty() && verbosity != Verbosity::Quiet {
            eprintln!("angle-diag: warning: {input}: no CSV recordings there");
        }
        files.extend(found);
    }
    let mut seen = std::collections::HashSet::new();
    files.retain(|f| seen.insert(f.clone()));
    if files.is_empty() {
        bail!(
            "no recordings found in {}: give CSV files, folders holding *.csv, or glob patterns",
            inputs.join(" ")
        );
    }
    Ok(files)
}

/// What one recording gave.
struct Outcome {
    file: PathBuf,
    result: std::result::Result<Done, String>,
}

struct Done {
    json: String,
    verdict: Verdict,
    row: Vec<String>,
    seconds: f64,
    sources: Sources,
}

const SUMMARY_HEADER: [&str; 14] = [
    "file",
    "verdict",
    "confidence",
    "band_lo_hz",
    "band_hi_hz",
    "band_source",
    "groups",
    "group_angles_deg",
    "max_z",
    "median_speed_rpm",
    "coverage_deg",
    "samples",
    "duration_s",
    "error",
];

fn summary_row(name: &str, d: &Diagnosis) -> Vec<String> {
    let confidence = d.confidence;
    let groups = &d.peaks.groups;
    let max_z = groups.iter().map(|g| g.z).fold(f64::NAN, f64::max);
    vec![
        name.to_string(),
        d.verdict.as_str().to_string(),
        format!("{confidence:.3}"),
        format!("{:.1}", d.band_hz[0]),
        format!("{:.1}", d.band_hz[1]),
        serde_json::to_value(d.band_source)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default(),
        groups.len().to_string(),
        groups
            .iter()
            .map(|g| format!("{:.1}", g.angle_deg))
            .collect::<Vec<_>>()
            .join(";"),
        if max_z.is_nan() {
            String::new()
        } else {
            format!("{max_z:.2}")
        },
        format!("{:.3}", d.motion.median_speed_rpm),
        format!("{:.1}", d.motion.coverage_deg),
        d.samples.to_string(),
        format!("{:.3}", d.duration_s),
        String::new(),
    ]
}

/// The error as one line, without a leading repeat of the file name.
fn one_line(file: &Path, e: &anyhow::Error) -> String {
    let mut msg = format!("{e}");
    for cause in e.chain().skip(1) {
        msg += &format!(": {cause}");
    }
    let prefix = format!("{}: ", file.display());
    let msg = msg.strip_prefix(&prefix).unwrap_or(&msg).to_string();
    msg.replace('\n', " ")
}

fn run_one(
    file: &Path,
    cli: &Settings,
    mapping: Option<&Mapping>,
    args: &RecordingArgs,
) -> Outcome {
    let started = Instant::now();
    let result = (|| -> Result<Done> {
        let (layers, sources) = settings::resolve(cli, mapping, file)?;
        let s = args.run_settings(&layers)?;
        let (d, _) = diagnose_file(file, &s, Progress::Hidden)?;
        let name = file.display().to_string();
        let json = serde_json::to_string(&report::json_report(&d, Some(&name)))?;
        Ok(Done {
            json,
            verdict: d.verdict,
            row: summary_row(&name, &d),
            seconds: started.elapsed().as_secs_f64(),
            sources,
        })
    })();
    Outcome {
        file: file.to_path_buf(),
        result: result.map_err(|e| one_line(file, &e)),
    }
}

/// Where the JSON lines go.
enum Sink {
    Stdout(io::Stdout),
    File(AtomicFile),
}

impl Sink {
    fn writer(&mut self) -> &mut dyn Write {
        match self {
            Sink::Stdout(s) => s,
            Sink::File(f) => f,
        }
    }
}

/// Runs `angle-diag batch`; returns the exit code.
pub fn run(a: &BatchArgs, verbosity: Verbosity) -> Result<u8> {
    // Settings that hold for every file are checked once, before any work.
    let rec = &a.recording;
    rec.check()?;
    let cli = rec.layer()?;
    let mapping = rec.mapping()?;
    for p in [&a.jsonl, &a.summary].into_iter().flatten() {
        cliio::check_writable(p)?;
    }
    let files = expand(&a.inputs, verbosity)?;
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .clamp(1, files.len());

    let mut sink = match &a.jsonl {
        Some(p) => Sink::File(AtomicFile::create(p)?),
        None => Sink::Stdout(io::stdout()),
    };
    let mut summary = a
        .summary
        .as_deref()
        .map(|p| -> Result<csv::Writer<AtomicFile>> {
            let mut w = csv::Writer::from_writer(AtomicFile::create(p)?);
            w.write_record(SUMMARY_HEADER)?;
            Ok(w)
        })
        .transpose()?;

    let started = Instant::now();
    let bar = progress::bar(
        Progress::on_terminal(verbosity),
        files.len() as u64,
        Unit::Files,
        "diagnosing".into(),
    );
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let (tx, rx) = mpsc::channel::<(usize, Outcome)>();
    let (mut failed, mut faults) = (0usize, 0usize);
    let written: Result<()> = std::thread::scope(|scope| {
        for _ in 0..jobs {
            let tx = tx.clone();
            let (files, cli, mapping) = (&files, &cli, mapping.as_ref());
            let (next, stop) = (&next, &stop);
            scope.spawn(move || loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= files.len() || stop.load(Ordering::Relaxed) {
                    break;
                }
                if tx.send((i, run_one(&files[i], cli, mapping, rec))).is_err() {
                    break;
                }
            });
        }
        drop(tx);
        // Results arrive in any order; they are written in input order.
        let mut pending = BTreeMap::new();
        let mut to_write = 0;
        let result = (|| -> Result<()> {
            for (i, out) in &rx {
                bar.inc(1);
                match &out.result {
                    Err(msg) => {
                        failed += 1;
                        bar.suspend(|| {
                            eprintln!("angle-diag: {}: skipped: {msg}", out.file.display())
                        });
                    }
                    Ok(done) => {
                        if done.verdict != Verdict::None {
                            faults += 1;
                        }
                        if verbosity == Verbosity::Verbose {
                            bar.suspend(|| {
                                eprintln!(
                                    "angle-diag: {}: {} in {:.2} s (settings: {})",
                                    out.file.display(),
                                    done.verdict,
                                    done.seconds,
                                    done.sources.describe()
                                )
                            });
                        }
                    }
                }
                pending.insert(i, out);
                while let Some(out) = pending.remove(&to_write) {
                    write_one(&out, sink.writer(), summary.as_mut())?;
                    to_write += 1;
                }
            }
            Ok(())
        })();
        if result.is_err() {
            stop.store(true, Ordering::Relaxed);
        }
        result
    });
    bar.finish_and_clear();
    // On a write error the temporary files are dropped, which removes them.
    written?;
    match sink {
        Sink::File(f) => f.commit()?,
        Sink::Stdout(mut s) => s.flush()?,
    }
    if let Some(w) = summary {
        w.into_inner()
            .map_err(|e| {
                let path = a.summary.as_deref().unwrap_or(Path::new("summary"));
                anyhow!("{}: cannot write: {}", path.display(), e.error())
            })?
            .commit()?;
    }
    if verbosity != Verbosity::Quiet {
        eprintln!(
            "angle-diag batch: {} recordings in {:.1} s with {jobs} jobs: {} diagnosed ({faults} \
             with a fault), {failed} failed",
            files.len(),
            started.elapsed().as_secs_f64(),
            files.len() - failed,
        );
    }
    Ok(if failed > 0 {
        EXIT_SOME_FAILED
    } else if a.fail_on_fault && faults > 0 {
        1
    } else {
        0
    })
}

fn write_one(
    out: &Outcome,
    jsonl: &mut dyn Write,
    summary: Option<&mut csv::Writer<AtomicFile>>,
) -> Result<()> {
    let name = out.file.display().to_string();
    match &out.result {
        Ok(done) => {
            writeln!(jsonl, "{}", done.json)?;
            if let Some(w) = summary {
                w.write_record(&done.row)?;
            }
        }
        Err(msg) => {
            let line = serde_json::json!({ "file": name, "error": msg });
            writeln!(jsonl, "{line}")?;
            if let Some(w) = summary {
                let mut row = vec![String::new(); SUMMARY_HEADER.len()];
                row[0] = name;
                row[1] = "error".into();
                row[SUMMARY_HEADER.len() - 1] = msg.clone();
                w.write_record(&row)?;
            }
        }
    }
    Ok(())
}
