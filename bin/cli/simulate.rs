//! `angle-diag simulate`: runs the dynamic bearing model and writes a recording that
//! `angle-diag diagnose` reads as it is.
//!
//! Layering: the flags below are parsed and validated here, turned into the library's
//! [`SimParams`] and [`SpeedProfile`], and only this module touches files, the terminal and
//! the clock. Precedence: defaults, then the `--params` TOML file, then the flags.
//!
//! Output files (both written to a temporary beside them first and renamed, so a reader never
//! sees a half-written file, and a failed run leaves nothing behind):
//! - `--out rec.csv`: `time_s,accel_y_m_s2,shaft_angle_deg,pot_v` (with `--all-channels` also
//!   `accel_x_m_s2,bearing_force_x_n,bearing_force_y_n,ground_force_x_n,ground_force_y_n,
//!   shaft_speed_rad_s,cage_angle_deg`);
//! - `rec.impacts.csv` beside it: the ground-truth spall crossings,
//!   `time_s,shaft_angle_deg,ball,race,site,fault,edge,load_n`.

use std::io::Write;
use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};

use angle_diag::sim::params::{Drive, Fault, FaultSite, SimParams};
use angle_diag::sim::profile::{SpeedProfile, RPM};
use angle_diag::sim::{simulate_into, Impact, Sample, SimSink};

use crate::cliio::AtomicFile;
use crate::progress::{self, Progress, Unit, Verbosity};

pub const EXAMPLES: &str = "\
Examples:
  # The paper's 116 s scenario at 50 kHz, an outer-race spall (a few minutes):
  angle-diag simulate --fault outer_race --out sim.csv
  # Two seconds at a constant 6 RPM with an inner-race spall and noise:
  angle-diag simulate --fault inner_race --profile constant:6 --duration 2 \\
      --noise-rms 0.5 --out inner.csv
  angle-diag diagnose sim.csv --bearing paper --time-col time_s --accel-col accel_y_m_s2 \\
      --angle-col shaft_angle_deg";

/// Flags of `angle-diag simulate`.
#[derive(clap::Args, Debug, Clone)]
pub struct SimulateArgs {
    /// Faults to seed, comma-separated: outer_race, inner_race, ball, none. Each is placed at
    /// its reference position in the load zone. Default: outer_race (or the parameter file's).
    #[arg(long, value_delimiter = ',')]
    pub fault: Option<Vec<String>>,
    /// Speed profile: paper | constant:RPM | trapezoid:PEAK_RPM:RAMP_S:HOLD_S:DWELL_S |
    /// sine:AMPLITUDE_DEG:FREQ_HZ | FILE.csv (columns time_s and one of speed_rpm, speed_rad_s,
    /// angle_deg, angle_rad).
    #[arg(long, default_value = "paper")]
    pub profile: String,
    /// velocity (the profile prescribes the shaft) or torque (torque source c·ω_profile plus
    /// rotational damping c; the speed emerges).
    #[arg(long, default_value = "velocity")]
    pub drive: String,
    /// Simulated duration, s. Default: 116 (two paper cycles) for the paper profile, the last
    /// time of a profile file, 1 s otherwise.
    #[arg(long)]
    pub duration: Option<f64>,
    /// Output sample rate, Hz. Default 50000.
    #[arg(long)]
    pub sample_rate: Option<f64>,
    /// RMS of the Gaussian noise added to the acceleration, m/s². Default 0.
    #[arg(long)]
    pub noise_rms: Option<f64>,
    /// Seed of the noise generator. Default 1.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Parameter file (TOML) overriding any model parameter; see `SimParams` (`-` reads
    /// standard input).
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Also write the x acceleration, forces, shaft speed and cage angle.
    #[arg(long)]
    pub all_channels: bool,
    /// Output CSV.
    #[arg(long)]
    pub out: PathBuf,
}

/// Parsed `--profile`, plus the duration it implies.
fn parse_profile(spec: &str) -> Result<(SpeedProfile, f64)> {
    let parts: Vec<&str> = spec.split(':').collect();
    let nums = |n: usize| -> Result<Vec<f64>> {
        if parts.len() != n + 1 {
            bail!(
                "--profile {spec}: '{}' takes {n} number(s) separated by ':'",
                parts[0]
            );
        }
        parts[1..]
            .iter()
            .map(|p| {
                p.parse::<f64>()
                    .with_context(|| format!("--profile {spec}: '{p}' is not a number"))
            })
            .collect()
    };
    Ok(match parts[0] {
        "paper" if parts.len() == 1 => (SpeedProfile::paper(), 116.0),
        "constant" => {
            let v = nums(1)?;
            (SpeedProfile::Constant { speed_rpm: v[0] }, 1.0)
        }
        "trapezoid" => {
            let v = nums(4)?;
            (
                SpeedProfile::Trapezoid {
                    peak_rpm: v[0],
                    ramp_s: v[1],
                    hold_s: v[2],
                    dwell_s: v[3],
                },
                1.0,
            )
        }
        "sine" => {
            let v = nums(2)?;
            (
                SpeedProfile::Sinusoid {
                    amplitude_deg: v[0],
                    frequency_hz: v[1],
                },
                1.0,
            )
        }
        _ => read_profile_file(Path::new(spec))?,
    })
}

/// Reads a time–speed or time–angle CSV.
fn read_profile_file(path: &Path) -> Result<(SpeedProfile, f64)> {
    if !path.exists() {
        bail!(
            "--profile {}: not a profile name (paper, constant:RPM, trapezoid:..., sine:...) \
             and no such file",
            path.display()
        );
    }
    let mut rdr = csv::ReaderBuilder::new()
        .trim(csv::Trim::All)
        .from_path(path)
        .with_context(|| format!("{}: cannot open the profile file", path.display()))?;
    let header = rdr
        .headers()
        .with_context(|| format!("{}: cannot read the header row", path.display()))?
        .clone();
    let find = |name: &str| header.iter().position(|h| h == name);
    let Some(tcol) = find("time_s") else {
        bail!(
            "{}: no 'time_s' column; the header has: {}",
            path.display(),
            header.iter().collect::<Vec<_>>().join(",")
        );
    };
    let kinds = [
        ("speed_rpm", RPM, true),
        ("speed_rad_s", 1.0, true),
        ("angle_deg", std::f64::consts::PI / 180.0, false),
        ("angle_rad", 1.0, false),
    ];
    let Some((vcol, (vname, scale, is_speed))) =
        kinds.iter().find_map(|k| find(k.0).map(|c| (c, *k)))
    else {
        bail!(
            "{}: needs a column speed_rpm, speed_rad_s, angle_deg or angle_rad beside time_s; \
             the header has: {}",
            path.display(),
            header.iter().collect::<Vec<_>>().join(",")
        );
    };
    let (mut time, mut value) = (Vec::new(), Vec::new());
    for (k, rec) in rdr.records().enumerate() {
        let line = k + 2;
        let rec = rec.with_context(|| format!("{}: line {line}", path.display()))?;
        let cell = |c: usize, name: &str| -> Result<f64> {
            let s = rec.get(c).unwrap_or("");
            let v: f64 = s
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite())
                .with_context(|| {
                    format!(
                        "{}: line {line}, column '{name}': expected a finite number, found '{s}'",
                        path.display()
                    )
                })?;
            Ok(v)
        };
        time.push(cell(tcol, "time_s")?);
        value.push(cell(vcol, vname)? * scale);
    }
    if time.len() < 2 {
        bail!("{}: a profile needs at least two data rows", path.display());
    }
    let end = *time.last().unwrap_or(&1.0);
    let profile = if is_speed {
        SpeedProfile::SpeedTable {
            time_s: time,
            speed_rad_s: value,
        }
    } else {
        SpeedProfile::AngleTable {
            time_s: time,
            angle_rad: value,
        }
    };
    Ok((profile, end))
}

/// Turns the flags into the library's configuration.
fn build(args: &SimulateArgs) -> Result<(SimParams, SpeedProfile, f64)> {
    let mut p = match &args.params {
        Some(path) => {
            let text = crate::run::read_text(path, "parameter file")?;
            toml::from_str::<SimParams>(&text)
                .with_context(|| format!("{}: invalid parameter file", path.display()))?
        }
        None => SimParams::default(),
    };
    match &args.fault {
        Some(list) => {
            p.faults.clear();
            for f in list {
                let site = match f.trim() {
                    "outer_race" => FaultSite::OuterRace,
                    "inner_race" => FaultSite::InnerRace,
                    "ball" => FaultSite::Ball,
                    "none" => continue,
                    other => {
                        bail!("--fault {other}: expected outer_race, inner_race, ball or none")
                    }
                };
                p.faults.push(Fault::reference(site));
            }
        }
        None if args.params.is_none() => p.faults = vec![Fault::reference(FaultSite::OuterRace)],
        None => {}
    }
    match args.drive.as_str() {
        "velocity" => p.drive = Drive::Velocity,
        "torque" => {
            if !matches!(p.drive, Drive::Torque { .. }) {
                p.drive = Drive::Torque {
                    rotational_damping_n_m_s: 0.05,
                };
            }
        }
        other => bail!("--drive {other}: expected velocity or torque"),
    }
    if let Some(v) = args.sample_rate {
        p.sample_rate_hz = v;
    }
    if let Some(v) = args.noise_rms {
        p.noise_rms_m_s2 = v;
    }
    if let Some(v) = args.seed {
        p.seed = v;
    }
    let (profile, implied) = parse_profile(&args.profile)?;
    let duration = args.duration.unwrap_or(implied);
    Ok((p, profile, duration))
}

/// Runs `angle-diag simulate`.
pub fn run(args: &SimulateArgs, verbosity: Verbosity) -> Result<()> {
    let (params, profile, duration) = build(args)?;
    let started = Instant::now();
    let bar = progress::bar(
        Progress::on_terminal(verbosity),
        1000,
        Unit::PerMille,
        format!("simulating {duration} s"),
    );
    let impacts_path = impacts_path(&args.out);
    // Both files stream into temporary files beside their targets; the guards delete them
    // unless the run finishes and they are renamed into place.
    let mut recording = AtomicFile::create(&args.out)?;
    let mut impacts = AtomicFile::create(&impacts_path)?;
    let mut sink = CsvSink {
        recording: &mut recording,
        impacts: &mut impacts,
        all_channels: args.all_channels,
        failure: None,
    };
    let outcome = match sink.headers() {
        Ok(()) => simulate_into(&params, &profile, duration, &mut sink, |fraction| {
            bar.set_position((fraction.clamp(0.0, 1.0) * 1000.0) as u64);
        })
        .map_err(Some),
        Err(e) => {
            sink.failure = Some((true, e));
            Err(None)
        }
    };
    bar.finish_and_clear();
    let summary = match (outcome, sink.failure.take()) {
        (Ok(s), _) => s,
        // The sink stopped the run because a write failed: report the write error.
        (Err(_), Some((on_recording, e))) => {
            let tmp = if on_recording {
                recording.tmp()
            } else {
                impacts.tmp()
            };
            return Err(e).with_context(|| format!("{}: write failed", tmp.display()));
        }
        (Err(e), None) => {
            let e = e.expect("a failed header write is recorded as a failure");
            return Err(anyhow::Error::new(e)).context("simulation failed");
        }
    };
    let wall = started.elapsed().as_secs_f64();
    recording.commit()?;
    impacts.commit()?;
    let s = summary.stats;
    println!(
        "simulated {duration} s ({} samples at {} Hz, {} spall crossings) in {wall:.2} s: \
         {} steps, {} rejected, {} event rejections, {} rhs, {} jacobians; wrote {} and {}",
        summary.samples,
        params.sample_rate_hz,
        summary.impacts,
        s.steps,
        s.rejected,
        s.event_rejected,
        s.rhs_evals,
        s.jacobian_evals,
        args.out.display(),
        impacts_path.display()
    );
    Ok(())
}

/// `rec.csv` → `rec.impacts.csv`.
fn impacts_path(out: &Path) -> PathBuf {
    let stem = out
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "recording".into());
    out.with_file_name(format!("{stem}.impacts.csv"))
}

/// Writes the samples and crossings as CSV rows while the simulator produces them. A failed
/// write is kept in `failure` (true: the recording, false: the impact list) and stops the run.
struct CsvSink<'a> {
    recording: &'a mut AtomicFile,
    impacts: &'a mut AtomicFile,
    all_channels: bool,
    failure: Option<(bool, std::io::Error)>,
}

impl CsvSink<'_> {
    fn headers(&mut self) -> std::io::Result<()> {
        self.recording
            .write_all(b"time_s,accel_y_m_s2,shaft_angle_deg,pot_v")?;
        if self.all_channels {
            self.recording.write_all(
                b",accel_x_m_s2,bearing_force_x_n,bearing_force_y_n,ground_force_x_n,\
                  ground_force_y_n,shaft_speed_rad_s,cage_angle_deg",
            )?;
        }
        self.recording.write_all(b"\n")?;
        self.impacts
            .write_all(b"time_s,shaft_angle_deg,ball,race,site,fault,edge,load_n\n")
    }

    fn write_sample(&mut self, s: &Sample) -> std::io::Result<()> {
        let w = &mut self.recording;
        // Accelerations and forces in exponent notation: `{}` would spell out tiny values with
        // all their leading zeros.
        write!(
            w,
            "{},{:e},{},{}",
            s.time_s, s.accel_y_m_s2, s.shaft_angle_deg, s.pot_v
        )?;
        if self.all_channels {
            write!(
                w,
                ",{:e},{:e},{:e},{:e},{:e},{},{}",
                s.accel_x_m_s2,
                s.bearing_force_n[0],
                s.bearing_force_n[1],
                s.ground_force_n[0],
                s.ground_force_n[1],
                s.shaft_speed_rad_s,
                s.cage_angle_deg
            )?;
        }
        w.write_all(b"\n")
    }

    fn write_impact(&mut self, i: &Impact) -> std::io::Result<()> {
        let site = angle_diag::bearing::FaultKind::from(i.site);
        writeln!(
            self.impacts,
            "{},{},{},{},{},{},{},{}",
            i.time_s,
            i.shaft_angle_deg,
            i.ball,
            i.race.as_str(),
            site,
            i.fault,
            i.edge.as_str(),
            i.load_n
        )
    }
}

impl SimSink for CsvSink<'_> {
    fn sample(&mut self, s: &Sample) -> ControlFlow<()> {
        match self.write_sample(s) {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                self.failure = Some((true, e));
                ControlFlow::Break(())
            }
        }
    }

    fn impact(&mut self, i: &Impact) -> ControlFlow<()> {
        match self.write_impact(i) {
            Ok(()) => ControlFlow::Continue(()),
            Err(e) => {
                self.failure = Some((false, e));
                ControlFlow::Break(())
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profile_specs_parse() {
        assert_eq!(parse_profile("paper").unwrap().1, 116.0);
        assert!(matches!(
            parse_profile("constant:600").unwrap().0,
            SpeedProfile::Constant { speed_rpm } if speed_rpm == 600.0
        ));
        assert!(parse_profile("constant:fast").is_err());
        assert!(parse_profile("trapezoid:1:2").is_err());
        assert!(parse_profile("/no/such/file.csv").is_err());
    }

    #[test]
    fn impacts_file_sits_beside_the_recording() {
        assert_eq!(
            impacts_path(Path::new("/tmp/x/rec.csv")),
            PathBuf::from("/tmp/x/rec.impacts.csv")
        );
    }
}
