//! Progress bars and how chatty the command is.
//!
//! One mechanism for every long job (reading and diagnosing a big file, a batch, a simulation):
//! an `indicatif` bar on standard error, drawn only when standard error is a terminal and
//! `--quiet` is not given, so that pipes, logs and CI output never see control characters.

use std::io::IsTerminal;

use indicatif::{ProgressBar, ProgressStyle};

/// How much the command says on standard error besides errors.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verbosity {
    /// Errors only: no progress, no notes, no summary line.
    Quiet,
    /// Errors, warnings, progress bars on a terminal, and a batch's summary line.
    Normal,
    /// Also the settings used and timings.
    Verbose,
}

/// Whether a job draws a progress bar.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Progress {
    /// Draw on standard error.
    Shown,
    /// Draw nothing (piped, `--quiet`, or a job inside a batch that has its own bar).
    Hidden,
}

impl Progress {
    /// Shown when standard error is a terminal and the user did not ask for quiet.
    pub fn on_terminal(verbosity: Verbosity) -> Progress {
        if verbosity != Verbosity::Quiet && std::io::stderr().is_terminal() {
            Progress::Shown
        } else {
            Progress::Hidden
        }
    }
}

/// What a bar counts.
#[derive(Debug, Clone, Copy)]
pub enum Unit {
    /// Bytes of a file read.
    Bytes,
    /// Recordings of a batch.
    Files,
    /// Per mille of a job whose size is known only as a fraction.
    PerMille,
}

/// A bar of `len` units with a message, or a hidden one.
pub fn bar(progress: Progress, len: u64, unit: Unit, message: String) -> ProgressBar {
    if progress == Progress::Hidden {
        return ProgressBar::hidden();
    }
    let template = match unit {
        Unit::Bytes => "{msg} [{bar:30}] {bytes}/{total_bytes} {bytes_per_sec}, eta {eta}",
        Unit::Files => "{msg} [{bar:30}] {pos}/{len} recordings, {elapsed} elapsed, eta {eta}",
        Unit::PerMille => "{msg} [{bar:30}] {percent:>3}%, {elapsed} elapsed, eta {eta}",
    };
    let style = ProgressStyle::with_template(template)
        .expect("the templates are constant and valid")
        .progress_chars("=> ");
    ProgressBar::new(len)
        .with_style(style)
        .with_message(message)
}

/// A spinner for a step of unknown length.
pub fn spinner(progress: Progress, message: String) -> ProgressBar {
    if progress == Progress::Hidden {
        return ProgressBar::hidden();
    }
    let style = ProgressStyle::with_template("{spinner} {msg} ({elapsed})")
        .expect("the template is constant and valid");
    let s = ProgressBar::new_spinner()
        .with_style(style)
        .with_message(message);
    s.enable_steady_tick(std::time::Duration::from_millis(120));
    s
}
