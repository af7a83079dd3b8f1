//! Per-recording settings for `diagnose` and `batch`: command-line flags, a mapping file and
//! sidecar files.
//!
//! Both commands take the same recording and analysis flags (`RecordingArgs` in `args.rs`,
//! flattened into each; kept apart so that this module needs no CLI parser and the settings
//! fuzz target can compile it alone) and resolve them the same way, so a recording set up with a sidecar for `batch` gets
//! the same settings when it is diagnosed on its own.
//!
//! A recording's settings (columns, time base, angle calibration, bearing, band) come in
//! layers, each of which may leave any setting out:
//! 1. the command-line flags, common to every file;
//! 2. the entries of the mapping file (`--config FILE.toml`) whose `glob` matches the file, in
//!    the order they appear;
//! 3. the recording's sidecar, `rec.csv.toml` or `rec.toml` beside `rec.csv`.
//!
//! A later layer overrides an earlier one, setting by setting: the more specific a layer is to
//! one recording, the more it is trusted. The flags are the fleet's defaults, a mapping entry
//! describes a logger or a line, and a sidecar is written for (or by the logger with) exactly
//! one file. The time base (`time_col` or `sample_rate_hz`) and the bearing (`bearing` or its
//! dimensions) are each one setting: a layer that gives either form replaces the other.
//!
//! Every key is checked: an unknown key, a value of the wrong type and a value out of range are
//! errors that name the file, the line where the parser knows it, the key and what was
//! expected. The format is documented in the README ("Recording settings").
//!
//! Standard input (`-`) has no sidecar, and no mapping entry applies to it: it has no path to
//! match a glob against (even `*`), and guessing one would apply a logger's settings to data
//! that may come from anywhere.
//!
//! The flags that a mapping entry or a sidecar may set are `Option`s here, and their defaults
//! (degrees, offset 0, automatic band, the contact-angle uncertainty of the resolved bearing)
//! are applied only after the layers are resolved (`RecordingArgs::run_settings`): a default
//! filled in by clap would look like a flag and override nothing below it.

use std::path::{Path, PathBuf};

use anyhow::{anyhow, bail, Context, Result};
use serde::de::{self, Deserializer, SeqAccess, Visitor};
use serde::Deserialize;

use angle_diag::angle::{AngleCalibration, AngleUnit};
use angle_diag::bearing::BearingGeometry;
use angle_diag::catalogue;
use angle_diag::diagnose::BandChoice;
use angle_diag::ingest::{ColumnSpec, TimeBase};

/// Where the sample times come from.
#[derive(Debug, Clone, PartialEq)]
pub enum TimeSetting {
    /// A column of times in seconds.
    Column(ColumnSpec),
    /// A fixed sample rate, Hz.
    SampleRate(f64),
}

/// The bearing: a catalogue name or its dimensions.
#[derive(Debug, Clone, PartialEq)]
pub enum BearingSetting {
    /// A name that [`catalogue::lookup`] knows.
    Catalogue(String),
    /// Explicit dimensions (already validated).
    Geometry(BearingGeometry),
}

impl BearingSetting {
    pub fn geometry(&self) -> Result<BearingGeometry> {
        match self {
            BearingSetting::Catalogue(name) => Ok(catalogue::lookup(name)?.geometry()),
            BearingSetting::Geometry(g) => Ok(*g),
        }
    }

    /// True for a catalogue entry whose internal geometry is estimated, not published.
    pub fn is_estimated(&self) -> bool {
        match self {
            BearingSetting::Catalogue(name) => {
                catalogue::lookup(name).is_ok_and(|e| !e.provenance.is_published())
            }
            BearingSetting::Geometry(_) => false,
        }
    }
}

/// One layer of settings; `None` leaves the setting to the layers below.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Settings {
    /// Time column or sample rate.
    pub time: Option<TimeSetting>,
    /// Acceleration column.
    pub accel_col: Option<ColumnSpec>,
    /// Shaft-angle column.
    pub angle_col: Option<ColumnSpec>,
    /// Unit of the angle column (default degrees).
    pub angle_unit: Option<AngleUnit>,
    /// Potentiometer gain, degrees per volt.
    pub deg_per_volt: Option<f64>,
    /// Offset added to the angle after conversion, degrees (default 0).
    pub angle_offset_deg: Option<f64>,
    /// The bearing.
    pub bearing: Option<BearingSetting>,
    /// The band (default: chosen automatically).
    pub band: Option<BandChoice>,
}

impl Settings {
    /// Lays `higher` over `self`: every setting `higher` gives wins.
    pub fn overlay(&mut self, higher: &Settings) {
        macro_rules! take {
            ($($f:ident),*) => { $( if higher.$f.is_some() { self.$f = higher.$f.clone(); } )* };
        }
        take!(
            time,
            accel_col,
            angle_col,
            angle_unit,
            deg_per_volt,
            angle_offset_deg,
            bearing,
            band
        );
    }

    /// The ingest time base (missing when no layer gave one: ingest then says so).
    pub fn time_base(&self) -> TimeBase {
        match &self.time {
            Some(TimeSetting::Column(c)) => TimeBase::Column(c.clone()),
            Some(TimeSetting::SampleRate(fs)) => TimeBase::SampleRate(*fs),
            None => TimeBase::Missing,
        }
    }

    /// The angle calibration, validated.
    pub fn calibration(&self) -> Result<AngleCalibration> {
        let c = AngleCalibration {
            unit: self.angle_unit.unwrap_or(AngleUnit::Degrees),
            deg_per_volt: self.deg_per_volt,
            offset_deg: self.angle_offset_deg.unwrap_or(0.0),
        };
        c.validate()?;
        Ok(c)
    }
}

/// A column given as a name (TOML string) or a 0-based index (TOML integer).
#[derive(Debug, Clone, PartialEq)]
struct ColumnValue(ColumnSpec);

impl<'de> Deserialize<'de> for ColumnValue {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl Visitor<'_> for V {
            type Value = ColumnValue;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a column name (a string) or a 0-based column index (an integer)")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<ColumnValue, E> {
                if s.trim().is_empty() {
                    return Err(E::invalid_value(de::Unexpected::Str(s), &self));
                }
                Ok(ColumnValue(ColumnSpec::Name(s.trim().to_string())))
            }
            fn visit_i64<E: de::Error>(self, i: i64) -> Result<ColumnValue, E> {
                usize::try_from(i)
                    .map(|i| ColumnValue(ColumnSpec::Index(i)))
                    .map_err(|_| E::invalid_value(de::Unexpected::Signed(i), &self))
            }
            fn visit_u64<E: de::Error>(self, i: u64) -> Result<ColumnValue, E> {
                usize::try_from(i)
                    .map(|i| ColumnValue(ColumnSpec::Index(i)))
                    .map_err(|_| E::invalid_value(de::Unexpected::Unsigned(i), &self))
            }
        }
        d.deserialize_any(V)
    }
}

/// A band given as `[LO, HI]` in Hz, or `"auto"`.
#[derive(Debug, Clone, PartialEq)]
struct BandValue(BandChoice);

impl<'de> Deserialize<'de> for BandValue {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl<'de> Visitor<'de> for V {
            type Value = BandValue;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("[LO, HI] in Hz (e.g. [800, 5000]) or \"auto\"")
            }
            fn visit_str<E: de::Error>(self, s: &str) -> Result<BandValue, E> {
                match s {
                    "auto" => Ok(BandValue(BandChoice::Auto)),
                    _ => Err(E::invalid_value(de::Unexpected::Str(s), &self)),
                }
            }
            fn visit_seq<A: SeqAccess<'de>>(self, mut seq: A) -> Result<BandValue, A::Error> {
                let lo: f64 = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(0, &self))?;
                let hi: f64 = seq
                    .next_element()?
                    .ok_or_else(|| de::Error::invalid_length(1, &self))?;
                if seq.next_element::<f64>()?.is_some() {
                    return Err(de::Error::invalid_length(3, &self));
                }
                Ok(BandValue(BandChoice::Fixed {
                    lo_hz: lo,
                    hi_hz: hi,
                }))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Clone, Copy, Deserialize, PartialEq)]
#[serde(rename_all = "lowercase")]
enum UnitValue {
    Deg,
    Rad,
    Volt,
}

/// One table of keys, as written in a sidecar or a mapping entry.
#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct SettingsToml {
    glob: Option<String>,
    time_col: Option<ColumnValue>,
    sample_rate_hz: Option<f64>,
    accel_col: Option<ColumnValue>,
    angle_col: Option<ColumnValue>,
    angle_unit: Option<UnitValue>,
    deg_per_volt: Option<f64>,
    angle_offset_deg: Option<f64>,
    bearing: Option<String>,
    balls: Option<u32>,
    ball_diameter_mm: Option<f64>,
    pitch_diameter_mm: Option<f64>,
    contact_angle_deg: Option<f64>,
    band_hz: Option<BandValue>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MappingToml {
    #[serde(default)]
    recording: Vec<SettingsToml>,
}

/// "line L, key `k`" for a TOML parse error, from its span.
fn toml_error(path: &Path, text: &str, e: &toml::de::Error) -> anyhow::Error {
    let message = e.message().trim_end_matches('.').to_string();
    let Some(span) = e.span() else {
        return anyhow!("{}: {message}", path.display());
    };
    let start = span.start.min(text.len());
    let line = text[..start].matches('\n').count() + 1;
    let line_text = text.lines().nth(line - 1).unwrap_or("");
    match line_text.split_once('=') {
        Some((key, _)) if !key.trim().is_empty() && !key.contains('[') => anyhow!(
            "{}: line {line}, key `{}`: {message}",
            path.display(),
            key.trim()
        ),
        _ => anyhow!("{}: line {line}: {message}", path.display()),
    }
}

fn bad_key(path: &Path, where_: &str, key: &str, expected: &str, got: String) -> anyhow::Error {
    anyhow!(
        "{}: {where_}key `{key}`: expected {expected}, got {got}",
        path.display()
    )
}

/// Checks one table and turns it into a layer. `where_` says which entry, for messages.
fn layer(path: &Path, where_: &str, t: SettingsToml) -> Result<Settings> {
    let bad = |key: &str, expected: &str, got: String| bad_key(path, where_, key, expected, got);
    let time = match (t.time_col, t.sample_rate_hz) {
        (Some(_), Some(_)) => bail!(
            "{}: {where_}keys `time_col` and `sample_rate_hz` conflict: give one (a time \
             column, or a sample rate for a file without one)",
            path.display()
        ),
        (Some(c), None) => Some(TimeSetting::Column(c.0)),
        (None, Some(fs)) if fs.is_finite() && fs > 0.0 => Some(TimeSetting::SampleRate(fs)),
        (None, Some(fs)) => {
            return Err(bad(
                "sample_rate_hz",
                "a positive number of Hz",
                fs.to_string(),
            ))
        }
        (None, None) => None,
    };
    if let Some(k) = t.deg_per_volt {
        if !(k.is_finite() && k != 0.0) {
            return Err(bad(
                "deg_per_volt",
                "a finite non-zero number of degrees per volt",
                k.to_string(),
            ));
        }
    }
    if let Some(o) = t.angle_offset_deg {
        if !o.is_finite() {
            return Err(bad(
                "angle_offset_deg",
                "a finite number of degrees",
                o.to_string(),
            ));
        }
    }
    let dims = [
        t.balls.is_some(),
        t.ball_diameter_mm.is_some(),
        t.pitch_diameter_mm.is_some(),
        t.contact_angle_deg.is_some(),
    ];
    let bearing = match (t.bearing, dims.iter().any(|&d| d)) {
        (Some(_), true) => bail!(
            "{}: {where_}key `bearing` conflicts with the dimension keys (balls, \
             ball_diameter_mm, pitch_diameter_mm, contact_angle_deg): give a catalogue name or \
             the dimensions",
            path.display()
        ),
        (Some(name), false) => {
            catalogue::lookup(&name).map_err(|e| {
                bad(
                    "bearing",
                    "a catalogue name (see `angle-diag bearings`)",
                    format!("'{name}' ({e})"),
                )
            })?;
            Some(BearingSetting::Catalogue(name))
        }
        (None, true) => match (t.balls, t.ball_diameter_mm, t.pitch_diameter_mm) {
            (Some(n), Some(d), Some(p)) => {
                let g = BearingGeometry::from_mm_deg(n, d, p, t.contact_angle_deg.unwrap_or(0.0))
                    .map_err(|e| {
                    anyhow!("{}: {where_}bearing dimensions: {e}", path.display())
                })?;
                Some(BearingSetting::Geometry(g))
            }
            _ => bail!(
                "{}: {where_}incomplete bearing: expected all of `balls`, `ball_diameter_mm` and \
                 `pitch_diameter_mm` (and optionally `contact_angle_deg`), or `bearing`",
                path.display()
            ),
        },
        (None, false) => None,
    };
    let band = match t.band_hz.map(|b| b.0) {
        Some(BandChoice::Fixed { lo_hz, hi_hz })
            if !(lo_hz.is_finite() && hi_hz.is_finite() && lo_hz > 0.0 && lo_hz < hi_hz) =>
        {
            return Err(bad(
                "band_hz",
                "[LO, HI] with 0 < LO < HI (Hz)",
                format!("[{lo_hz}, {hi_hz}]"),
            ))
        }
        b => b,
    };
    Ok(Settings {
        time,
        accel_col: t.accel_col.map(|c| c.0),
        angle_col: t.angle_col.map(|c| c.0),
        angle_unit: t.angle_unit.map(|u| match u {
            UnitValue::Deg => AngleUnit::Degrees,
            UnitValue::Rad => AngleUnit::Radians,
            UnitValue::Volt => AngleUnit::Volts,
        }),
        deg_per_volt: t.deg_per_volt,
        angle_offset_deg: t.angle_offset_deg,
        bearing,
        band,
    })
}

/// Parses a sidecar's text (one table of keys, no `glob`).
pub fn parse_sidecar(path: &Path, text: &str) -> Result<Settings> {
    let t: SettingsToml = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
    if t.glob.is_some() {
        bail!(
            "{}: key `glob` belongs in a mapping file (--config), not in a sidecar, which \
             applies to its own recording only",
            path.display()
        );
    }
    layer(path, "", t)
}

/// One entry of a mapping file.
#[derive(Debug, Clone)]
pub struct MappingEntry {
    /// The pattern as written.
    pub glob: String,
    pattern: glob::Pattern,
    /// The settings it gives.
    pub settings: Settings,
}

/// A mapping file: entries matched against each recording's path by glob.
#[derive(Debug, Clone)]
pub struct Mapping {
    /// Its directory, absolute: patterns with a `/` are relative to it.
    base: PathBuf,
    /// The entries, in file order.
    pub entries: Vec<MappingEntry>,
}

/// Glob options: `*` stays inside one path component, `**` crosses them.
const MATCH: glob::MatchOptions = glob::MatchOptions {
    case_sensitive: true,
    require_literal_separator: true,
    require_literal_leading_dot: false,
};

impl Mapping {
    /// Parses a mapping file's text. `path` is the file (for messages and relative globs).
    pub fn parse(path: &Path, text: &str) -> Result<Mapping> {
        let m: MappingToml = toml::from_str(text).map_err(|e| toml_error(path, text, &e))?;
        if m.recording.is_empty() {
            bail!(
                "{}: no [[recording]] entries: expected one or more tables like\n\
                 [[recording]]\nglob = \"*.csv\"\naccel_col = \"accel\"",
                path.display()
            );
        }
        let mut entries = Vec::with_capacity(m.recording.len());
        for (i, mut t) in m.recording.into_iter().enumerate() {
            let where_ = format!("[[recording]] entry {}, ", i + 1);
            let Some(g) = t.glob.take() else {
                bail!(
                    "{}: {where_}key `glob` is missing: expected a pattern such as \"*.csv\" or \
                     \"line3/**/*.csv\"",
                    path.display()
                );
            };
            let pattern = glob::Pattern::new(&g).map_err(|e| {
                bad_key(
                    path,
                    &where_,
                    "glob",
                    "a glob pattern",
                    format!("'{g}' ({e})"),
                )
            })?;
            entries.push(MappingEntry {
                glob: g,
                pattern,
                settings: layer(path, &where_, t)?,
            });
        }
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let base = std::path::absolute(&dir).unwrap_or(dir);
        Ok(Mapping { base, entries })
    }

    /// The entries that match `file`, in file order. A pattern without `/` matches the file
    /// name; one with `/` matches the path relative to the mapping file's directory (or the
    /// absolute path, for files outside it).
    pub fn matching<'a>(&'a self, file: &Path) -> impl Iterator<Item = &'a MappingEntry> + 'a {
        let abs = std::path::absolute(file).unwrap_or_else(|_| file.to_path_buf());
        let rel = abs.strip_prefix(&self.base).map(Path::to_path_buf).ok();
        let name = file.file_name().map(PathBuf::from);
        self.entries.iter().filter(move |e| {
            if e.glob.contains('/') {
                rel.as_deref()
                    .is_some_and(|r| e.pattern.matches_path_with(r, MATCH))
                    || e.pattern.matches_path_with(&abs, MATCH)
            } else {
                name.as_deref()
                    .is_some_and(|n| e.pattern.matches_path_with(n, MATCH))
            }
        })
    }
}

/// The sidecar of a recording, if there is one: `rec.csv.toml`, or `rec.toml`. Both at once
/// is an error, since neither could be trusted over the other.
pub fn find_sidecar(file: &Path) -> Result<Option<PathBuf>> {
    let mut long = file.as_os_str().to_owned();
    long.push(".toml");
    let long = PathBuf::from(long);
    let short = file.with_extension("toml");
    match (long.is_file(), short.is_file() && short != long) {
        (true, true) => bail!(
            "{}: two sidecars, {} and {}: keep one",
            file.display(),
            long.display(),
            short.display()
        ),
        (true, false) => Ok(Some(long)),
        (false, true) => Ok(Some(short)),
        (false, false) => Ok(None),
    }
}

/// Where each layer of one recording's settings came from, for `--verbose`.
#[derive(Debug, Clone, Default)]
pub struct Sources {
    /// Mapping entries applied, as their globs.
    pub mapping_globs: Vec<String>,
    /// The sidecar applied.
    pub sidecar: Option<PathBuf>,
}

impl Sources {
    /// The layers used, lowest first, e.g. `flags < --config '*.csv' < sidecar rec.toml`.
    pub fn describe(&self) -> String {
        let mut from = vec!["flags".to_string()];
        from.extend(self.mapping_globs.iter().map(|g| format!("--config '{g}'")));
        if let Some(s) = &self.sidecar {
            from.push(format!("sidecar {}", s.display()));
        }
        from.join(" < ")
    }
}

/// True for `-`, standard input.
pub fn is_stdin(file: &Path) -> bool {
    file.as_os_str() == "-"
}

/// The settings of one recording: `cli`, then the matching mapping entries, then the sidecar.
/// Standard input (`-`) gets `cli` alone: it has neither a sidecar nor a path to match.
pub fn resolve(
    cli: &Settings,
    mapping: Option<&Mapping>,
    file: &Path,
) -> Result<(Settings, Sources)> {
    let mut s = cli.clone();
    let mut sources = Sources::default();
    if is_stdin(file) {
        return Ok((s, sources));
    }
    if let Some(m) = mapping {
        for e in m.matching(file) {
            s.overlay(&e.settings);
            sources.mapping_globs.push(e.glob.clone());
        }
    }
    if let Some(side) = find_sidecar(file)? {
        let text = std::fs::read_to_string(&side)
            .with_context(|| format!("{}: cannot read the sidecar", side.display()))?;
        s.overlay(&parse_sidecar(&side, &text)?);
        sources.sidecar = Some(side);
    }
    Ok((s, sources))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::args::RecordingArgs;

    fn err(r: Result<impl std::fmt::Debug>) -> String {
        format!("{:#}", r.unwrap_err())
    }

    #[test]
    fn sidecar_keys_parse_into_a_layer() {
        let s = parse_sidecar(
            Path::new("rec.toml"),
            "sample_rate_hz = 5000\naccel_col = 0\nangle_col = \"pot_v\"\nangle_unit = \"volt\"\n\
             deg_per_volt = 36\nangle_offset_deg = -170\nbearing = \"paper\"\nband_hz = [800, 2000.5]\n",
        )
        .unwrap();
        assert_eq!(s.time, Some(TimeSetting::SampleRate(5000.0)));
        assert_eq!(s.accel_col, Some(ColumnSpec::Index(0)));
        assert_eq!(s.angle_col, Some(ColumnSpec::Name("pot_v".into())));
        assert_eq!(s.angle_unit, Some(AngleUnit::Volts));
        assert_eq!(s.deg_per_volt, Some(36.0));
        assert_eq!(s.angle_offset_deg, Some(-170.0));
        assert_eq!(s.bearing, Some(BearingSetting::Catalogue("paper".into())));
        assert_eq!(
            s.band,
            Some(BandChoice::Fixed {
                lo_hz: 800.0,
                hi_hz: 2000.5
            })
        );
        let s = parse_sidecar(
            Path::new("rec.toml"),
            "balls = 8\nball_diameter_mm = 4\npitch_diameter_mm = 34\nband_hz = \"auto\"\n",
        )
        .unwrap();
        let g = BearingGeometry::from_mm_deg(8, 4.0, 34.0, 0.0).unwrap();
        assert_eq!(s.bearing, Some(BearingSetting::Geometry(g)));
        assert_eq!(s.band, Some(BandChoice::Auto));
    }

    #[test]
    fn bad_settings_name_the_file_the_key_and_what_was_expected() {
        let p = Path::new("line3/rec.toml");
        let cases: &[(&str, &[&str])] = &[
            (
                "angle_units = \"deg\"\n",
                &["rec.toml", "line 1", "unknown field `angle_units`"],
            ),
            (
                "\n\nangle_unit = \"degrees\"\n",
                &["line 3", "key `angle_unit`", "`deg`, `rad`, `volt`"],
            ),
            (
                "sample_rate_hz = \"5k\"\n",
                &["key `sample_rate_hz`", "expected f64"],
            ),
            (
                "sample_rate_hz = -5\n",
                &["key `sample_rate_hz`", "positive number of Hz", "-5"],
            ),
            ("accel_col = 1.5\n", &["key `accel_col`", "column name"]),
            (
                "accel_col = -1\n",
                &["key `accel_col`", "0-based column index"],
            ),
            (
                "time_col = 0\nsample_rate_hz = 5000\n",
                &["`time_col` and `sample_rate_hz` conflict"],
            ),
            ("deg_per_volt = 0\n", &["key `deg_per_volt`", "non-zero"]),
            (
                "bearing = \"nosuch\"\n",
                &["key `bearing`", "catalogue name", "nosuch"],
            ),
            (
                "bearing = \"paper\"\nballs = 8\n",
                &["conflicts with the dimension keys"],
            ),
            ("balls = 8\n", &["incomplete bearing", "pitch_diameter_mm"]),
            (
                "balls = 8\nball_diameter_mm = 40\npitch_diameter_mm = 34\n",
                &["bearing dimensions", "pitch diameter"],
            ),
            (
                "band_hz = [5000, 800]\n",
                &["key `band_hz`", "0 < LO < HI", "[5000, 800]"],
            ),
            ("band_hz = [800]\n", &["key `band_hz`", "[LO, HI]"]),
            ("band_hz = \"wide\"\n", &["key `band_hz`", "\"auto\""]),
            ("glob = \"*.csv\"\n", &["`glob` belongs in a mapping file"]),
            ("accel_col = \n", &["rec.toml", "line 1"]),
        ];
        for (text, wants) in cases {
            let e = err(parse_sidecar(p, text));
            assert!(!e.contains('\n'), "one line: {e}");
            for w in *wants {
                assert!(e.contains(w), "{text:?}: {e} lacks {w:?}");
            }
        }
    }

    #[test]
    fn mapping_entries_match_by_name_or_relative_path_in_order() {
        let dir = tempfile::tempdir().unwrap();
        let cfg = dir.path().join("map.toml");
        let m = Mapping::parse(
            &cfg,
            "[[recording]]\nglob = \"*.csv\"\naccel_col = \"a\"\nangle_col = \"g\"\n\
             [[recording]]\nglob = \"pot/**/*.csv\"\nangle_col = \"pot_v\"\nangle_unit = \"volt\"\n",
        )
        .unwrap();
        let a = dir.path().join("enc/x.csv");
        let b = dir.path().join("pot/deep/y.csv");
        let globs = |f: &Path| m.matching(f).map(|e| e.glob.clone()).collect::<Vec<_>>();
        assert_eq!(globs(&a), ["*.csv"]);
        assert_eq!(globs(&b), ["*.csv", "pot/**/*.csv"]);
        assert!(globs(&dir.path().join("x.txt")).is_empty());
        let (s, src) = resolve(&Settings::default(), Some(&m), &b).unwrap();
        assert_eq!(s.accel_col, Some(ColumnSpec::Name("a".into())));
        assert_eq!(s.angle_col, Some(ColumnSpec::Name("pot_v".into())));
        assert_eq!(src.mapping_globs.len(), 2);

        let e = err(Mapping::parse(&cfg, "[[recording]]\naccel_col = 1\n"));
        assert!(
            e.contains("entry 1") && e.contains("`glob` is missing"),
            "{e}"
        );
        let e = err(Mapping::parse(&cfg, "[[recording]]\nglob = \"[\"\n"));
        assert!(e.contains("key `glob`"), "{e}");
        let e = err(Mapping::parse(
            &cfg,
            "[[recording]]\nglob = \"*\"\n[[recording]]\nglob = \"*\"\nballs = 2.5\n",
        ));
        assert!(
            e.contains("map.toml") && e.contains("line 5") && e.contains("`balls`"),
            "{e}"
        );
        let e = err(Mapping::parse(&cfg, "accel_col = 1\n"));
        assert!(e.contains("unknown field `accel_col`"), "{e}");
    }

    /// The shared flags as clap parses them from `args`.
    fn flags(args: &[&str]) -> RecordingArgs {
        #[derive(clap::Parser)]
        struct T {
            #[command(flatten)]
            r: RecordingArgs,
        }
        let all = [&["angle-diag"][..], args].concat();
        <T as clap::Parser>::try_parse_from(all).unwrap().r
    }

    #[test]
    fn defaults_are_applied_after_the_layers() {
        let a = flags(&["--accel-col", "a", "--angle-col", "g"]);
        let cli = a.layer().unwrap();
        // No default hides in the flag layer: a sidecar's value is not overridden by one.
        assert_eq!(cli.angle_unit, None);
        assert_eq!(cli.angle_offset_deg, None);
        assert_eq!(cli.band, None);
        let side = parse_sidecar(
            Path::new("rec.toml"),
            "bearing = \"6200\"\nangle_unit = \"rad\"\n",
        )
        .unwrap();
        let mut s = cli.clone();
        s.overlay(&side);
        let r = a.run_settings(&s).unwrap();
        assert_eq!(r.calibration.unit, AngleUnit::Radians);
        assert_eq!(r.calibration.offset_deg, 0.0);
        assert_eq!(r.config.band, BandChoice::Auto);
        assert_eq!(r.config.filter_order, 4);
        assert_eq!(r.config.histogram.bin_width_deg, 1.0);
        // The contact-angle uncertainty follows the bearing the sidecar chose: 6200's
        // geometry is estimated, so 5°; a published one gets 0; the flag wins over both.
        let est = catalogue::lookup("6200").unwrap();
        assert!(!est.provenance.is_published());
        assert_eq!(r.config.matching.contact_angle_uncertainty_deg, 5.0);
        s.bearing = Some(BearingSetting::Catalogue("paper".into()));
        let r = a.run_settings(&s).unwrap();
        assert_eq!(r.config.matching.contact_angle_uncertainty_deg, 0.0);
        let a = flags(&["--contact-angle-uncertainty", "2"]);
        let r = a.run_settings(&s).unwrap();
        assert_eq!(r.config.matching.contact_angle_uncertainty_deg, 2.0);
        assert!(flags(&["--contact-angle-uncertainty", "50"])
            .check()
            .is_err());
        assert!(flags(&["--filter-order", "11"]).check().is_err());
    }

    #[test]
    fn precedence_is_flags_then_mapping_then_sidecar() {
        let dir = tempfile::tempdir().unwrap();
        let rec = dir.path().join("rec.csv");
        let cfg = dir.path().join("map.toml");
        let m = Mapping::parse(
            &cfg,
            "[[recording]]\nglob = \"rec.csv\"\nsample_rate_hz = 2000\nangle_offset_deg = 5\n",
        )
        .unwrap();
        let cli = Settings {
            time: Some(TimeSetting::Column(ColumnSpec::Index(0))),
            accel_col: Some(ColumnSpec::Index(1)),
            angle_offset_deg: Some(1.0),
            deg_per_volt: Some(10.0),
            ..Settings::default()
        };
        // No sidecar: the mapping's sample rate replaces the flag's time column.
        let (s, src) = resolve(&cli, Some(&m), &rec).unwrap();
        assert_eq!(s.time, Some(TimeSetting::SampleRate(2000.0)));
        assert_eq!(s.angle_offset_deg, Some(5.0));
        assert_eq!(s.accel_col, Some(ColumnSpec::Index(1)));
        assert!(src.sidecar.is_none());
        // A sidecar wins over both, key by key.
        std::fs::write(dir.path().join("rec.toml"), "time_col = \"t\"\n").unwrap();
        let (s, src) = resolve(&cli, Some(&m), &rec).unwrap();
        assert_eq!(
            s.time,
            Some(TimeSetting::Column(ColumnSpec::Name("t".into())))
        );
        assert_eq!(s.angle_offset_deg, Some(5.0));
        assert_eq!(s.deg_per_volt, Some(10.0));
        assert_eq!(
            src.sidecar.as_deref(),
            Some(dir.path().join("rec.toml").as_path())
        );
        // Standard input: the flags alone, though `*` would match the name `-`.
        let all =
            Mapping::parse(&cfg, "[[recording]]\nglob = \"*\"\nangle_offset_deg = 7\n").unwrap();
        let (s, src) = resolve(&cli, Some(&all), Path::new("-")).unwrap();
        assert_eq!(s, cli);
        assert!(src.mapping_globs.is_empty() && src.sidecar.is_none());
        assert_eq!(src.describe(), "flags");
        // Both sidecar spellings at once: refused.
        std::fs::write(dir.path().join("rec.csv.toml"), "time_col = \"t\"\n").unwrap();
        let e = err(resolve(&cli, Some(&m), &rec));
        assert!(e.contains("two sidecars"), "{e}");
    }
}
