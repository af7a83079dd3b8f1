//! The recording and analysis flags that `diagnose` and `batch` share, and how a resolved
//! layer stack of [`crate::settings`] becomes the run's settings. Kept apart from
//! `settings.rs`, which has no CLI parser in it, so that the settings fuzz target can compile
//! that module on its own.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Result};
use clap::Args;

use angle_diag::catalogue;
use angle_diag::diagnose::DiagnoseConfig;
use angle_diag::ingest::{ColumnSpec, IngestConfig};

use crate::run::{read_text, RunSettings};
use crate::settings::{BearingSetting, Mapping, Settings, TimeSetting};
use crate::{AmplitudeArg, GeometryArgs, StatisticArg, UnitArg};

/// The recording and analysis flags that `diagnose` and `batch` share.
#[derive(Args, Debug)]
pub struct RecordingArgs {
    #[command(flatten)]
    pub geometry: GeometryArgs,
    /// Time column (name or 0-based index), in seconds.
    #[arg(long, value_name = "NAME|INDEX", conflicts_with = "sample_rate")]
    pub time_col: Option<String>,
    /// Sample rate in Hz, when the file has no time column.
    #[arg(long, value_name = "HZ")]
    pub sample_rate: Option<f64>,
    /// Acceleration column (name or 0-based index).
    #[arg(long, value_name = "NAME|INDEX")]
    pub accel_col: Option<String>,
    /// Shaft-angle column (name or 0-based index).
    #[arg(long, value_name = "NAME|INDEX")]
    pub angle_col: Option<String>,
    /// Unit of the angle column [default: deg].
    #[arg(long, value_enum)]
    pub angle_unit: Option<UnitArg>,
    /// Potentiometer gain, degrees per volt (with --angle-unit volt).
    #[arg(long, value_name = "K", allow_negative_numbers = true)]
    pub deg_per_volt: Option<f64>,
    /// Offset added to the angle after conversion, degrees (write negative values as
    /// --angle-offset=-170 or --angle-offset -170) [default: 0].
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    pub angle_offset: Option<f64>,
    /// Band-pass band in Hz, e.g. 800:5000 (default: chosen from each recording by a kurtogram
    /// search, stated in the report).
    #[arg(long, value_name = "LO:HI")]
    pub band: Option<String>,
    /// Butterworth order of the band-pass (a band-pass of order N has 2N poles).
    #[arg(long, default_value_t = 4)]
    pub filter_order: usize,
    /// Width of the angle bands, degrees (0.1–10; the paper uses 1–5).
    #[arg(long, value_name = "DEG", default_value_t = 1.0)]
    pub bin_width: f64,
    /// Amplitude measure: the envelope of the band-passed signal, or its absolute value.
    #[arg(long, value_enum, default_value = "envelope")]
    pub amplitude: AmplitudeArg,
    /// Band statistic: each pass's peak in the band averaged over passes (finds hits at slow
    /// speed), or the paper's plain mean of all samples in the band, or their RMS.
    #[arg(long, value_enum, default_value = "pass-peak")]
    pub statistic: StatisticArg,
    /// Uncertainty of the contact angle, ± degrees: widens the window of expected hit
    /// spacings (default 5 for a catalogue entry whose geometry is estimated, else 0).
    #[arg(long, value_name = "DEG")]
    pub contact_angle_uncertainty: Option<f64>,
    /// Mapping file (TOML) of per-recording settings, matched by glob (`-` reads standard
    /// input).
    #[arg(long, value_name = "FILE.toml")]
    pub config: Option<PathBuf>,
}

impl RecordingArgs {
    /// Checks the settings that no file can change, before any work.
    pub fn check(&self) -> Result<()> {
        angle_diag::histogram::HistogramConfig {
            bin_width_deg: self.bin_width,
            ..Default::default()
        }
        .validate()?;
        if !(1..=10).contains(&self.filter_order) {
            bail!("--filter-order {}: expected 1 to 10", self.filter_order);
        }
        if let Some(u) = self.contact_angle_uncertainty {
            if !(u.is_finite() && (0.0..=45.0).contains(&u)) {
                bail!("--contact-angle-uncertainty {u}: expected 0 to 45 degrees");
            }
        }
        Ok(())
    }

    /// The flags, as the lowest layer of settings.
    pub fn layer(&self) -> Result<Settings> {
        let g = &self.geometry;
        let bearing = if g.is_given() {
            Some(match &g.bearing {
                Some(name) => {
                    catalogue::lookup(name)?;
                    BearingSetting::Catalogue(name.clone())
                }
                None => BearingSetting::Geometry(g.geometry()?),
            })
        } else {
            None
        };
        let column = |s: &Option<String>| {
            s.as_deref()
                .map(|c| c.parse::<ColumnSpec>().expect("infallible"))
        };
        let time = match (&self.time_col, self.sample_rate) {
            (Some(c), _) => Some(TimeSetting::Column(c.parse().expect("infallible"))),
            (None, Some(fs)) => Some(TimeSetting::SampleRate(fs)),
            (None, None) => None,
        };
        Ok(Settings {
            time,
            accel_col: column(&self.accel_col),
            angle_col: column(&self.angle_col),
            angle_unit: self.angle_unit.map(UnitArg::unit),
            deg_per_volt: self.deg_per_volt,
            angle_offset_deg: self.angle_offset,
            bearing,
            band: self.band.as_deref().map(crate::parse_band).transpose()?,
        })
    }

    /// The `--config` mapping file, parsed (`-` reads standard input).
    pub fn mapping(&self) -> Result<Option<Mapping>> {
        let Some(p) = &self.config else {
            return Ok(None);
        };
        let shown = if p.as_os_str() == "-" {
            Path::new("standard input")
        } else {
            p
        };
        Ok(Some(Mapping::parse(shown, &read_text(p, "mapping file")?)?))
    }

    /// A recording's resolved layers, with the defaults filled in, as [`crate::run`] takes
    /// them. A setting that no layer gave and that has no default is an error saying where
    /// it may be given.
    pub fn run_settings(&self, s: &Settings) -> Result<RunSettings> {
        let missing = |what: &str, flag: &str, key: &str| {
            anyhow!("no {what}: give {flag}, or `{key}` in a --config entry or the sidecar")
        };
        let bearing = s
            .bearing
            .as_ref()
            .ok_or_else(|| missing("bearing", "--bearing NAME (or its dimensions)", "bearing"))?;
        let ingest = IngestConfig {
            time: s.time_base(),
            accel: s
                .accel_col
                .clone()
                .ok_or_else(|| missing("acceleration column", "--accel-col", "accel_col"))?,
            angle: s
                .angle_col
                .clone()
                .ok_or_else(|| missing("shaft-angle column", "--angle-col", "angle_col"))?,
            ..IngestConfig::default()
        };
        let calibration = s.calibration()?;
        let mut config = DiagnoseConfig::new(bearing.geometry()?);
        if let Some(b) = s.band {
            config.band = b;
        }
        config.filter_order = self.filter_order;
        config.histogram.bin_width_deg = self.bin_width;
        config.histogram.statistic = self.statistic.statistic();
        config.amplitude = self.amplitude.kind();
        // The default follows the bearing actually used, which a sidecar may have set.
        config.matching.contact_angle_uncertainty_deg = match self.contact_angle_uncertainty {
            Some(u) => u,
            None if bearing.is_estimated() => 5.0,
            None => 0.0,
        };
        Ok(RunSettings {
            ingest,
            calibration,
            config,
        })
    }
}
