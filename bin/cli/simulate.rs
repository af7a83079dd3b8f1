//! `angle-diag simulate`: runs the dynamic bearing model and writes a recording that
//! `angle-diag diagnose` reads as it is.
//!
//! Layering: the flags below are parsed and validated here, turned into the library's
//! [`SimParams`] and [`SpeedProfile`], and only this module touches files, the terminal and
//! the clock. Precedence: defaults, then the `--params` TOML file, then the flags.
//!
//! Output files (both written to `<name>.tmp` first and renamed, so a reader never sees a
//! half-written file):
//! - `--out rec.csv`: `time_s,accel_y_m_s2,shaft_angle_deg,pot_v` (with `--all-channels` also
//!   `accel_x_m_s2,bearing_force_x_n,bearing_force_y_n,ground_force_x_n,ground_force_y_n,
//!   shaft_speed_rad_s,cage_angle_deg`);
//! - `rec.impacts.csv` beside it: the ground-truth spall crossings,
//!   `time_s,shaft_angle_deg,ball,race,site,fault,edge,load_n`.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{bail, Context, Result};

use angle_diag::sim::params::{Drive, Fault, FaultSite, SimParams};
use angle_diag::sim::profile::{SpeedProfile, RPM};
use angle_diag::sim::{simulate, SimOutput};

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
    let out = simulate(&params, &profile, duration, |fraction| {
        bar.set_position((fraction.clamp(0.0, 1.0) * 1000.0) as u64);
    });
    bar.finish_and_clear();
    let out = out.context("simulation failed")?;
    let wall = started.elapsed().as_secs_f64();
    write_atomically(&args.out, |w| write_recording(w, &out, args.all_channels))?;
    let impacts_path = impacts_path(&args.out);
    write_atomically(&impacts_path, |w| write_impacts(w, &out))?;
    let s = out.stats;
    println!(
        "simulated {duration} s ({} samples at {} Hz, {} spall crossings) in {wall:.2} s: \
         {} steps, {} rejected, {} event rejections, {} rhs, {} jacobians; wrote {} and {}",
        out.recording.len(),
        params.sample_rate_hz,
        out.impacts.len(),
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

fn write_atomically(
    path: &Path,
    body: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = PathBuf::from(tmp);
    let file = File::create(&tmp).with_context(|| format!("{}: cannot create", tmp.display()))?;
    let mut w = BufWriter::with_capacity(1 << 20, file);
    body(&mut w)
        .and_then(|_| w.flush())
        .with_context(|| format!("{}: write failed", tmp.display()))?;
    drop(w);
    std::fs::rename(&tmp, path)
        .with_context(|| format!("cannot rename {} to {}", tmp.display(), path.display()))?;
    Ok(())
}

fn write_recording(w: &mut dyn Write, out: &SimOutput, all: bool) -> std::io::Result<()> {
    let r = &out.recording;
    let c = &out.channels;
    w.write_all(b"time_s,accel_y_m_s2,shaft_angle_deg,pot_v")?;
    if all {
        w.write_all(
            b",accel_x_m_s2,bearing_force_x_n,bearing_force_y_n,ground_force_x_n,\
              ground_force_y_n,shaft_speed_rad_s,cage_angle_deg",
        )?;
    }
    w.write_all(b"\n")?;
    for k in 0..r.len() {
        // Accelerations and forces in exponent notation: `{}` would spell out tiny values with
        // all their leading zeros.
        write!(
            w,
            "{},{:e},{},{}",
            r.time_s[k], r.accel[k], r.shaft_angle_deg[k], c.pot_v[k]
        )?;
        if all {
            write!(
                w,
                ",{:e},{:e},{:e},{:e},{:e},{},{}",
                c.pedestal_accel_x_m_s2[k],
                c.bearing_force_x_n[k],
                c.bearing_force_y_n[k],
                c.ground_force_x_n[k],
                c.ground_force_y_n[k],
                c.shaft_speed_rad_s[k],
                c.cage_angle_deg[k]
            )?;
        }
        w.write_all(b"\n")?;
    }
    Ok(())
}

fn write_impacts(w: &mut dyn Write, out: &SimOutput) -> std::io::Result<()> {
    w.write_all(b"time_s,shaft_angle_deg,ball,race,site,fault,edge,load_n\n")?;
    for i in &out.impacts {
        let site = angle_diag::bearing::FaultKind::from(i.site);
        let edge = i.edge.as_str();
        writeln!(
            w,
            "{},{},{},{},{},{},{},{}",
            i.time_s,
            i.shaft_angle_deg,
            i.ball,
            i.race.as_str(),
            site,
            i.fault,
            edge,
            i.load_n
        )?;
    }
    Ok(())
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
