//! The `angle-diag` command line. All I/O, messages and exit codes live here; the library
//! never prints or exits.
//!
//! Exit codes (also in `--help` and the README):
//! - 0: the command ran (for `diagnose` and `batch`: whatever the verdicts, unless
//!   `--fail-on-fault`);
//! - 1: `--fail-on-fault` and a fault was found (any verdict but `none`);
//! - 2: bad input, bad arguments or an I/O error; nothing half-written is left behind;
//! - 3: `batch` only: one or more recordings could not be diagnosed (each is reported and
//!   skipped; the others' results are written).

use std::io::{self, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{anyhow, bail, Result};
use clap::{Args, Parser, Subcommand, ValueEnum};

use angle_diag::amplitude::AmplitudeKind;
use angle_diag::angle::AngleUnit;
use angle_diag::bearing::BearingGeometry;
use angle_diag::catalogue;
use angle_diag::diagnose::BandChoice;
use angle_diag::histogram::BandStatistic;
use angle_diag::matching::Verdict;
use angle_diag::plot::{band_png, histogram_png, BandFigure, HistogramFigure};
use angle_diag::report;

#[path = "cli/args.rs"]
mod args;
#[path = "cli/batch.rs"]
mod batch;
#[path = "cli/io.rs"]
mod cliio;
#[path = "cli/progress.rs"]
mod progress;
#[path = "cli/run.rs"]
mod run;
#[path = "cli/settings.rs"]
mod settings;
#[path = "cli/simulate.rs"]
mod simulate;
#[path = "cli/synth.rs"]
mod synth_cmd;

use progress::{Progress, Verbosity};

const DIAGNOSE_EXAMPLES: &str = "\
Examples:
  angle-diag diagnose testdata/outer_race_paper.csv --bearing paper \\
      --time-col time_s --accel-col accel_y_m_s2 --angle-col shaft_angle_deg
  angle-diag diagnose pot.csv --balls 8 --ball-diameter 4 --pitch-diameter 34 \\
      --sample-rate 50000 --accel-col 0 --angle-col 1 --angle-unit volt \\
      --deg-per-volt 36 --angle-offset=-170 --band 800:5000 --json - --png hist.png
  # From standard input, exit code 1 if a fault is found:
  logger-export | angle-diag diagnose - --bearing 6205 --sample-rate 25600 \\
      --accel-col acc --angle-col enc_deg --fail-on-fault --quiet
  # Settings from a mapping file, overridden by the sidecar line3/rec.csv.toml (or rec.toml):
  angle-diag diagnose line3/rec.csv --config loggers.toml --verbose

Settings, later layers winning key by key (as in batch): the flags, then the [[recording]]
entries of --config whose glob matches FILE, then its sidecar (rec.csv.toml or rec.toml beside
rec.csv). Standard input (-) has no sidecar and matches no --config entry. The README
(\"Recording settings\") documents the keys.

Exit codes: 0 diagnosed (whatever the verdict); 1 with --fail-on-fault, a fault was found;
2 bad arguments, bad input or an I/O error (nothing half-written is left).";

const ANGLES_EXAMPLES: &str = "\
Examples:
  angle-diag angles --bearing 6205
  angle-diag angles --balls 8 --ball-diameter 4 --pitch-diameter 34 --speed-rpm 1
  angle-diag angles --bearing cwru-de --speed-rpm 1797 --json -";

const BEARINGS_EXAMPLES: &str = "\
Examples:
  angle-diag bearings
  angle-diag bearings | grep -i estimated";

const TOP_HELP: &str = "\
Examples:
  angle-diag diagnose rec.csv --bearing paper --time-col time_s --accel-col accel_y_m_s2 \\
      --angle-col shaft_angle_deg
  angle-diag batch logs/ --config loggers.toml --summary summary.csv
  angle-diag angles --bearing 6205 --speed-rpm 1797
  angle-diag <COMMAND> --help     (each command has its own examples)

Exit codes:
  0  the command ran (diagnose, batch: whatever the verdicts)
  1  --fail-on-fault was given and a fault was found (any verdict but none)
  2  bad arguments, bad input or an I/O error; nothing half-written is left behind
  3  batch: one or more recordings could not be diagnosed (reported and skipped)
A fault has its own code only on request (--fail-on-fault), so that scripts under set -e do
not stop on a normal diagnosis.";

/// Angle-domain diagnosis of rolling-element bearing faults on slow, oscillating and
/// non-uniformly rotating shafts.
#[derive(Parser)]
#[command(name = "angle-diag", version, about, long_about = None, after_help = TOP_HELP)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Print errors only: no progress bars, warnings or summary lines.
    #[arg(long, short, global = true, conflicts_with = "verbose")]
    quiet: bool,
    /// Also print the settings used and timings, on standard error.
    #[arg(long, short, global = true)]
    verbose: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Diagnose a recording (CSV of acceleration and shaft angle).
    #[command(after_help = DIAGNOSE_EXAMPLES)]
    Diagnose(DiagnoseArgs),
    /// Print characteristic orders, frequencies and angles of a bearing.
    #[command(after_help = ANGLES_EXAMPLES)]
    Angles(AnglesArgs),
    /// Diagnose many recordings in parallel: one JSON line and one summary row each.
    #[command(after_help = batch::EXAMPLES)]
    Batch(batch::BatchArgs),
    /// List the bearing catalogue with the source of every entry.
    #[command(after_help = BEARINGS_EXAMPLES)]
    Bearings,
    /// Write a synthetic recording with known faults (and its ground truth) as CSV.
    #[command(after_help = synth_cmd::EXAMPLES)]
    Synth(synth_cmd::SynthArgs),
    /// Run the paper's multi-body dynamic bearing model and write a recording that
    /// `diagnose` reads, with the ground-truth impacts beside it.
    #[command(after_help = simulate::EXAMPLES)]
    Simulate(simulate::SimulateArgs),
}

/// Bearing geometry: a catalogue name or explicit dimensions.
#[derive(Args, Debug)]
struct GeometryArgs {
    /// Bearing from the catalogue (see `angle-diag bearings`), e.g. 6205, paper, cwru-de.
    #[arg(long, conflicts_with_all = ["balls", "ball_diameter", "pitch_diameter", "contact_angle"])]
    bearing: Option<String>,
    /// Number of rolling elements.
    #[arg(long)]
    balls: Option<u32>,
    /// Rolling-element diameter, mm.
    #[arg(long, value_name = "MM")]
    ball_diameter: Option<f64>,
    /// Pitch diameter, mm.
    #[arg(long, value_name = "MM")]
    pitch_diameter: Option<f64>,
    /// Contact angle, degrees (default 0).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    contact_angle: Option<f64>,
}

impl GeometryArgs {
    /// True when any geometry flag was given.
    fn is_given(&self) -> bool {
        self.bearing.is_some()
            || self.balls.is_some()
            || self.ball_diameter.is_some()
            || self.pitch_diameter.is_some()
            || self.contact_angle.is_some()
    }

    fn geometry(&self) -> Result<BearingGeometry> {
        if let Some(name) = &self.bearing {
            return Ok(catalogue::lookup(name)?.geometry());
        }
        match (self.balls, self.ball_diameter, self.pitch_diameter) {
            (Some(n), Some(d), Some(p)) => Ok(BearingGeometry::from_mm_deg(
                n,
                d,
                p,
                self.contact_angle.unwrap_or(0.0),
            )?),
            _ => bail!(
                "no bearing given: pass --bearing NAME (see `angle-diag bearings`), or all of \
                 --balls N --ball-diameter MM --pitch-diameter MM [--contact-angle DEG]"
            ),
        }
    }
}

#[derive(Clone, Copy, ValueEnum, Debug)]
enum UnitArg {
    Deg,
    Rad,
    Volt,
}

impl UnitArg {
    fn unit(self) -> AngleUnit {
        match self {
            UnitArg::Deg => AngleUnit::Degrees,
            UnitArg::Rad => AngleUnit::Radians,
            UnitArg::Volt => AngleUnit::Volts,
        }
    }
}

#[derive(Clone, Copy, ValueEnum, Debug)]
enum StatisticArg {
    PassPeak,
    Mean,
    Rms,
}

impl StatisticArg {
    fn statistic(self) -> BandStatistic {
        match self {
            StatisticArg::PassPeak => BandStatistic::PassPeak,
            StatisticArg::Mean => BandStatistic::Mean,
            StatisticArg::Rms => BandStatistic::Rms,
        }
    }
}

#[derive(Clone, Copy, ValueEnum, Debug)]
enum AmplitudeArg {
    Abs,
    Envelope,
}

impl AmplitudeArg {
    fn kind(self) -> AmplitudeKind {
        match self {
            AmplitudeArg::Abs => AmplitudeKind::Abs,
            AmplitudeArg::Envelope => AmplitudeKind::Envelope,
        }
    }
}

#[derive(Args, Debug)]
struct DiagnoseArgs {
    /// The recording: a CSV with a header row (`-` reads standard input).
    file: PathBuf,
    #[command(flatten)]
    recording: args::RecordingArgs,
    /// Write the JSON report to PATH (`-` for standard output, instead of the text report).
    #[arg(long, value_name = "PATH|-")]
    json: Option<PathBuf>,
    /// Draw the histogram figure to a PNG file.
    #[arg(long, value_name = "PATH")]
    png: Option<PathBuf>,
    /// Draw the band search (a kurtogram map of the candidate bands) to a PNG file.
    #[arg(long, value_name = "PATH", conflicts_with = "band")]
    band_png: Option<PathBuf>,
    /// Exit with code 1 when a fault is found (any verdict but none).
    #[arg(long)]
    fail_on_fault: bool,
}

#[derive(Args, Debug)]
struct AnglesArgs {
    #[command(flatten)]
    geometry: GeometryArgs,
    /// Shaft speed in RPM, to add frequencies in Hz.
    #[arg(long, value_name = "RPM")]
    speed_rpm: Option<f64>,
    /// Write JSON to PATH (`-` for standard output).
    #[arg(long, value_name = "PATH|-")]
    json: Option<PathBuf>,
}

fn parse_band(s: &str) -> Result<BandChoice> {
    let (lo, hi) = s
        .split_once(':')
        .ok_or_else(|| anyhow!("--band {s}: expected LO:HI in Hz, e.g. --band 800:5000"))?;
    let parse = |v: &str| -> Result<f64> {
        v.trim()
            .parse::<f64>()
            .map_err(|_| anyhow!("--band {s}: '{v}' is not a number of Hz; expected LO:HI"))
    };
    Ok(BandChoice::Fixed {
        lo_hz: parse(lo)?,
        hi_hz: parse(hi)?,
    })
}

fn run_diagnose(a: &DiagnoseArgs, verbosity: Verbosity) -> Result<ExitCode> {
    // The same layers as `batch`: flags < matching --config entries < the file's sidecar.
    let rec = &a.recording;
    rec.check()?;
    let stdin = settings::is_stdin(&a.file);
    if stdin && rec.config.as_deref().is_some_and(settings::is_stdin) {
        bail!(
            "--config -: standard input already holds the recording; give the mapping file's \
             path"
        );
    }
    let cli = rec.layer()?;
    let mapping = rec.mapping()?;
    let (layers, sources) = settings::resolve(&cli, mapping.as_ref(), &a.file)?;
    let settings = rec.run_settings(&layers)?;
    // clap refuses --band with --band-png; a band from a lower layer is caught here.
    if a.band_png.is_some() && matches!(settings.config.band, BandChoice::Fixed { .. }) {
        bail!(
            "--band-png: the band is fixed (settings: {}), so there is no band search to \
             draw; drop --band-png, or set `band_hz = \"auto\"` where the band is given",
            sources.describe()
        );
    }
    if verbosity == Verbosity::Verbose {
        eprintln!(
            "angle-diag: {}: settings: {}{}",
            a.file.display(),
            sources.describe(),
            if stdin {
                " (standard input has no sidecar, and no --config entry applies to it)"
            } else {
                ""
            }
        );
    }
    // Check the output paths before the work, so a typo does not cost a long run.
    for p in [&a.json, &a.png, &a.band_png].into_iter().flatten() {
        if p.as_os_str() != "-" {
            cliio::check_writable(p)?;
        }
    }

    let (d, t) = run::diagnose_file(&a.file, &settings, Progress::on_terminal(verbosity))?;
    let name = a.file.display().to_string();
    if verbosity == Verbosity::Verbose {
        eprintln!(
            "angle-diag: {name}: read and diagnosed {} samples in {:.2} s{}; read as {}",
            d.samples,
            t.total_s,
            if t.bytes > 0 {
                format!(" ({:.0} MB/s)", t.bytes as f64 / 1e6 / t.total_s.max(1e-9))
            } else {
                String::new()
            },
            t.dialect.describe(),
        );
        if let Some(units) = &t.units {
            eprintln!(
                "angle-diag: {name}: line 2 skipped as the units row: {}",
                units.join(", ")
            );
        }
    }

    if let Some(p) = &a.png {
        let fig = HistogramFigure {
            histogram: &d.histogram,
            peaks: &d.peaks,
            matching: &d.matching,
            comb_scan: Some(&d.comb_scan),
            angles: d.angles,
            title: name.clone(),
            subtitle: format!(
                "band {:.0}–{:.0} Hz · {}° bands · {} · {} statistic",
                d.band_hz[0],
                d.band_hz[1],
                d.histogram.bin_width_deg,
                d.amplitude.label(),
                d.histogram.statistic.label()
            ),
        };
        let png = histogram_png(&fig, 1200, 600)?;
        cliio::write_atomic(p, &png)?;
    }
    if let (Some(p), Some(sel)) = (&a.band_png, &d.band_selection) {
        let fig = BandFigure {
            selection: sel,
            title: name.clone(),
            subtitle: format!(
                "{:.0} Hz sampling · {} candidates, {} re-scored · peak test at α = {:.4}",
                d.sample_rate_hz,
                sel.candidates.len(),
                sel.rescored.len(),
                sel.false_alarm_probability
            ),
        };
        cliio::write_atomic(p, &band_png(&fig, 1200, 600)?)?;
    }
    match &a.json {
        Some(p) if p.as_os_str() == "-" => {
            let mut out = io::stdout().lock();
            writeln!(out, "{}", report::json(&d, Some(&name)))?;
        }
        Some(p) => {
            cliio::write_atomic(p, report::json(&d, Some(&name)).as_bytes())?;
            print!("{}", report::text(&d, Some(&name)));
        }
        None => print!("{}", report::text(&d, Some(&name))),
    }
    Ok(if a.fail_on_fault && d.verdict != Verdict::None {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

fn run_angles(a: &AnglesArgs) -> Result<ExitCode> {
    let g = a.geometry.geometry()?;
    let orders = g.orders();
    let angles = g.characteristic_angles_deg();
    if let Some(rpm) = a.speed_rpm {
        if !(rpm.is_finite() && rpm >= 0.0) {
            bail!("--speed-rpm {rpm}: expected a non-negative number of RPM");
        }
    }
    let hz = a.speed_rpm.map(|r| orders.at_speed_rpm(r));
    if let Some(p) = &a.json {
        let doc = serde_json::json!({
            "geometry": {
                "balls": g.balls,
                "ball_diameter_mm": g.ball_diameter_m * 1e3,
                "pitch_diameter_mm": g.pitch_diameter_m * 1e3,
                "contact_angle_deg": g.contact_angle_rad.to_degrees(),
            },
            "orders": orders,
            "characteristic_angles_deg": angles,
            "speed_rpm": a.speed_rpm,
            "frequencies_hz": hz,
        });
        let text = serde_json::to_string_pretty(&doc)? + "\n";
        if p.as_os_str() == "-" {
            io::stdout().lock().write_all(text.as_bytes())?;
        } else {
            cliio::write_atomic(p, text.as_bytes())?;
        }
        return Ok(ExitCode::SUCCESS);
    }
    let mut out = String::new();
    out += &format!(
        "bearing: {} rolling elements, d = {:.3} mm, D = {:.3} mm, contact angle {:.1}°\n\n",
        g.balls,
        g.ball_diameter_m * 1e3,
        g.pitch_diameter_m * 1e3,
        g.contact_angle_rad.to_degrees()
    );
    out += "quantity   order (/rev)   angle between hits (°)";
    if let Some(r) = a.speed_rpm {
        out += &format!("   Hz at {r} RPM");
    }
    out += "\n";
    let rows = [
        ("FTF", orders.ftf, 360.0 / orders.ftf, hz.map(|h| h.ftf)),
        ("BPFO", orders.bpfo, angles.outer_race, hz.map(|h| h.bpfo)),
        ("BPFI", orders.bpfi, angles.inner_race, hz.map(|h| h.bpfi)),
        (
            "BSF",
            orders.bsf,
            angles.ball_once_per_race,
            hz.map(|h| h.bsf),
        ),
        ("2×BSF", orders.two_bsf, angles.ball, hz.map(|h| h.two_bsf)),
    ];
    for (name, o, ang, f) in rows {
        out += &format!("{name:<8} {o:>12.4}   {ang:>22.2}");
        if let Some(f) = f {
            out += &format!("   {f:>12.4}");
        }
        out += "\n";
    }
    out += "\nfault characteristic angles: outer race (BPFO), inner race (BPFI), ball (2×BSF: hits on both races)\n";
    print!("{out}");
    Ok(ExitCode::SUCCESS)
}

fn run_bearings() -> Result<ExitCode> {
    let mut out = String::from("name          N   d mm     D mm   ψ °   description; source\n");
    for e in catalogue::entries() {
        let source = match &e.provenance {
            catalogue::Provenance::Published { source } => format!("published: {source}"),
            catalogue::Provenance::Estimated { method } => format!("ESTIMATED: {method}"),
        };
        out += &format!(
            "{:<12} {:>3} {:>6.3} {:>8.3} {:>5.1}   {}; {}\n",
            e.name,
            e.balls,
            e.ball_diameter_mm,
            e.pitch_diameter_mm,
            e.contact_angle_deg,
            e.description,
            source
        );
    }
    print!("{out}");
    Ok(ExitCode::SUCCESS)
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let verbosity = match (cli.quiet, cli.verbose) {
        (true, _) => Verbosity::Quiet,
        (false, true) => Verbosity::Verbose,
        (false, false) => Verbosity::Normal,
    };
    let result = match &cli.command {
        Command::Diagnose(a) => run_diagnose(a, verbosity),
        Command::Batch(a) => batch::run(a, verbosity).map(ExitCode::from),
        Command::Angles(a) => run_angles(a),
        Command::Bearings => run_bearings(),
        Command::Synth(a) => synth_cmd::run(a).map(|()| ExitCode::SUCCESS),
        Command::Simulate(a) => simulate::run(a, verbosity).map(|()| ExitCode::SUCCESS),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            let mut msg = format!("angle-diag: error: {e}");
            for cause in e.chain().skip(1) {
                msg += &format!(": {cause}");
            }
            eprintln!("{msg}");
            ExitCode::from(2)
        }
    }
}
